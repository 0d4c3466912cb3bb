//! Semantic tokens (with `uniform` / `varying` modifiers on variables, parameters
//! and calls) and inlay hints (inferred uniform/varying of locals, fixed formats
//! behind typedef names, parameter names at calls).

use std::collections::HashMap;

use pfman_hir::env::Callee;
use pfman_hir::hir::{BaseRef, Expr, ExprId, LocalId};
use pfman_hir::item_tree::Item;
use pfman_hir::queries::{ast_id_map, file_env, fn_sig, item_tree};
use pfman_hir::ty::{Base, Qual};
use pfman_syntax::SyntaxKind;

use crate::fixed::{base_text, type_text};
use crate::{Db, SourceFile, TextRange, all_fns};

/// Token types, in the order of [`TOKEN_TYPES`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TokenType {
    Keyword,
    Type,
    Function,
    Parameter,
    Variable,
    Number,
    String,
    Comment,
    Operator,
}

/// The legend: token type names (LSP's standard names).
pub const TOKEN_TYPES: &[&str] = &[
    "keyword",
    "type",
    "function",
    "parameter",
    "variable",
    "number",
    "string",
    "comment",
    "operator",
];

/// The legend: modifier names; bit `i` of a token's modifiers is `TOKEN_MODIFIERS[i]`.
pub const TOKEN_MODIFIERS: &[&str] = &[
    "declaration",
    "readonly",
    "defaultLibrary",
    "uniform",
    "varying",
];

pub const MOD_DECLARATION: u32 = 1;
pub const MOD_READONLY: u32 = 1 << 1;
pub const MOD_DEFAULT_LIBRARY: u32 = 1 << 2;
pub const MOD_UNIFORM: u32 = 1 << 3;
pub const MOD_VARYING: u32 = 1 << 4;

/// One semantic token.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SemanticToken {
    pub range: TextRange,
    pub ty: TokenType,
    pub modifiers: u32,
}

fn qual_mod(q: Qual) -> u32 {
    match q {
        Qual::Uniform => MOD_UNIFORM,
        Qual::Varying => MOD_VARYING,
    }
}

/// The semantic tokens of `file`, in text order, never overlapping.
pub fn semantic_tokens(db: &dyn Db, file: SourceFile) -> Vec<SemanticToken> {
    // identifiers resolved through the bodies
    let mut names: HashMap<TextRange, (TokenType, u32)> = HashMap::new();
    let prelude = db.prelude();
    let env = file_env(db, file);
    for f in all_fns(db, file) {
        for (i, local) in f.body.locals.iter().enumerate() {
            let l = LocalId(i as u32);
            let q = f.infer.local_type(l).map_or(0, |(_, q)| qual_mod(*q));
            let ty = if local.param.is_some() {
                TokenType::Parameter
            } else {
                TokenType::Variable
            };
            if let Some(r) = f.local_name_range(l) {
                names.insert(r, (ty, q | MOD_DECLARATION));
            }
        }
        for (i, e) in f.body.exprs.iter().enumerate() {
            let id = ExprId(i as u32);
            let q = f.infer.expr_type(id).map_or(0, |(_, q)| qual_mod(*q));
            match e {
                Expr::Local(l) => {
                    let is_param = f.body.local(*l).is_some_and(|x| x.param.is_some());
                    let ty = if is_param {
                        TokenType::Parameter
                    } else {
                        TokenType::Variable
                    };
                    if let Some(r) = f.expr_range(id) {
                        names.insert(r, (ty, q));
                    }
                }
                // a constant; a name that is not one (undeclared) gets no token
                Expr::Global(name) if env.consts.contains_key(name) => {
                    if let Some(r) = f.expr_range(id) {
                        names.insert(r, (TokenType::Variable, MOD_READONLY | MOD_UNIFORM));
                    }
                }
                Expr::Call { .. } => {
                    let lib = match f.infer.calls.get(&id).map(|c| c.callee) {
                        Some(Callee::Intrinsic(_)) => MOD_DEFAULT_LIBRARY,
                        Some(Callee::Fn(loc)) if Some(loc.file) == prelude => MOD_DEFAULT_LIBRARY,
                        _ => 0,
                    };
                    if let Some(r) = f.callee_range(id) {
                        names.insert(r, (TokenType::Function, q | lib));
                    }
                }
                _ => {}
            }
        }
    }
    let map = ast_id_map(db, file);
    for (i, it) in item_tree(db, file).items.iter().enumerate() {
        let Some(r) = map.items.get(i).and_then(|s| s.name) else {
            continue;
        };
        let v = match it {
            Item::Function(f) => (
                TokenType::Function,
                MOD_DECLARATION | f.ret.qual.map_or(0, qual_mod),
            ),
            Item::Typedef(_) => (TokenType::Type, MOD_DECLARATION),
            Item::Var(_) => (
                TokenType::Variable,
                MOD_DECLARATION | MOD_READONLY | MOD_UNIFORM,
            ),
            Item::Error => continue,
        };
        names.insert(r, v);
    }
    let root = pfman_hir::queries::parse(db, file).syntax();
    let mut out = Vec::new();
    for tok in root
        .descendants_with_tokens()
        .filter_map(|e| e.into_token())
    {
        let k = tok.kind();
        let r = tok.text_range();
        let t = match k {
            SyntaxKind::COMMENT => Some((TokenType::Comment, 0)),
            SyntaxKind::INT_NUMBER | SyntaxKind::FLOAT_NUMBER => Some((TokenType::Number, 0)),
            SyntaxKind::STRING => Some((TokenType::String, 0)),
            SyntaxKind::EINSTEIN => Some((TokenType::Variable, MOD_READONLY)),
            SyntaxKind::VOID_KW | SyntaxKind::FLOAT_KW | SyntaxKind::FIXED_KW => {
                Some((TokenType::Type, 0))
            }
            SyntaxKind::UNIFORM_KW => Some((TokenType::Keyword, MOD_UNIFORM)),
            SyntaxKind::VARYING_KW => Some((TokenType::Keyword, MOD_VARYING)),
            SyntaxKind::IDENT => names.get(&r).copied().or_else(|| {
                tok.parent()
                    .filter(|p| p.kind() == SyntaxKind::NAME_REF)
                    .and_then(|p| p.parent())
                    .filter(|p| p.kind() == SyntaxKind::TYPE_REF)
                    .map(|_| (TokenType::Type, 0))
            }),
            _ if k.is_keyword() => Some((TokenType::Keyword, 0)),
            _ => None,
        };
        if let Some((ty, modifiers)) = t
            && !r.is_empty()
        {
            out.push(SemanticToken {
                range: r,
                ty,
                modifiers,
            });
        }
    }
    out
}

/// Where an inlay hint goes, relative to the position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HintKind {
    /// A type or qualifier, shown after a name or before a type.
    Type,
    /// A parameter name, shown before an argument.
    Parameter,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InlayHint {
    pub offset: pfman_syntax::TextSize,
    pub label: String,
    pub kind: HintKind,
}

/// Inlay hints of `file` within `range`.
pub fn inlay_hints(db: &dyn Db, file: SourceFile, range: TextRange) -> Vec<InlayHint> {
    let mut out = Vec::new();
    for f in all_fns(db, file) {
        for (i, local) in f.body.locals.iter().enumerate() {
            let l = LocalId(i as u32);
            let Some((ty, q)) = f.infer.local_type(l) else {
                continue;
            };
            let inferred = f.infer.local_inferred.get(i).copied().unwrap_or(false);
            if local.param.is_some() || ty.is_error() {
                continue;
            }
            if inferred && let Some(t) = f.map.local_types.get(i).map(|r| f.abs(*r)) {
                out.push(InlayHint {
                    offset: t.start(),
                    label: format!("{q} "),
                    kind: HintKind::Type,
                });
            }
            // a fixed format hidden behind a typedef name
            if let (BaseRef::Named(_), Base::Fixed(_)) = (&local.ty.base, &ty.base)
                && let Some(n) = f.local_name_range(l)
            {
                out.push(InlayHint {
                    offset: n.end(),
                    label: format!(": {}", base_text(&ty.base)),
                    kind: HintKind::Type,
                });
            }
        }
        for (e, call) in &f.infer.calls {
            let Callee::Fn(loc) = call.callee else {
                continue;
            };
            let Some(sig) = fn_sig(db, loc.file, loc.index) else {
                continue;
            };
            let Expr::Call { args, .. } = f.body.expr(*e) else {
                continue;
            };
            let params: Vec<&String> = sig
                .params
                .iter()
                .filter(|p| !p.is_rc)
                .map(|p| &p.name)
                .collect();
            if args.len() < 2 && sig.params.len() < 2 {
                continue; // one argument: its name adds nothing
            }
            for (a, p) in args.iter().zip(params) {
                let same_name = matches!(f.body.expr(f.body.unparen(*a)), Expr::Local(l) if f.body.local(*l).is_some_and(|x| &x.name == p));
                if same_name || p.is_empty() {
                    continue;
                }
                if let Some(r) = f.expr_range(*a) {
                    out.push(InlayHint {
                        offset: r.start(),
                        label: format!("{p}:"),
                        kind: HintKind::Parameter,
                    });
                }
            }
        }
    }
    out.retain(|h| range.contains_inclusive(h.offset));
    out.sort_by(|a, b| (a.offset, &a.label).cmp(&(b.offset, &b.label)));
    let _ = type_text;
    out
}
