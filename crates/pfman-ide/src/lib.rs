//! `pfman-ide` owns the analysis the editor and the command line share: what is
//! wrong with a file or a scene, and what is under the cursor, as plain functions
//! over the semantic model ([`pfman_hir::Database`]). Positions are byte offsets ([`TextSize`]) and
//! byte ranges ([`TextRange`]) in a [`SourceFile`]'s text; no LSP type appears here
//! (the protocol layer, `pfman-lsp`, converts).
//!
//! Entry points (each a function of the database, the [`Program`] the file is
//! checked in, the file and an offset):
//! - [`hover::hover`]: the type with uniform/varying and the fixed format spelled
//!   out, the chosen overload of a call, the doc of built-ins, and on a
//!   linear-algebra operator what it computes (`contraction over 3 → float[3]`,
//!   `inverse of float[4][4]`, cross and wedge products, xor).
//! - [`nav::goto_definition`], [`nav::goto_declaration`], [`nav::references`],
//!   [`nav::highlight`], [`nav::rename`].
//! - [`completion::completions`], [`signature::signature_help`].
//! - [`calls`]: call hierarchy (incoming and outgoing calls), per overload.
//! - [`symbols`]: document and workspace symbols, folding and selection ranges.
//! - [`tokens`]: semantic tokens (uniform/varying modifiers) and inlay hints.
//! - [`autofix`]: hover text and `<size,exp>` inlay hints of automatic `fixed`
//!   values (the formats chosen without a scene).
//! - [`actions::code_actions`]: fixes that are certain.
//! - [`scene`]: a scene's (`.rib`) shader names and parameter names: goto the
//!   shader it binds, hover, completion of the parameters.
//! - [`format::format`]: the edits that format a shader, whole or in a range.
//! - [`diagnostics()`]`(db, program, file, &Config, &mut FileRegistry)`: the one
//!   diagnostics entry point, for `pfman check` and the language server alike: a
//!   shader's syntax, semantic and pixel-memory (E0601) diagnostics, or a scene's
//!   (`.rib`), as [`pfman_diag::Diagnostic`]s with spans in the registry.
//!
//! Name resolution at an offset ([`classify`]) works over pfman-hir's public API:
//! the body source maps, inference results (types, chosen overloads) and the file
//! environment.

pub mod actions;
pub mod autofix;
pub mod calls;
pub mod completion;
pub mod diagnostics;
pub mod fixed;
pub mod format;
pub mod hover;
pub mod nav;
pub mod scene;
pub mod signature;
pub mod symbols;
pub mod tokens;

pub use diagnostics::{Config, FileRegistry, diagnostics};

#[cfg(test)]
mod fixture;
#[cfg(test)]
mod tests;

use pfman_hir::env::Callee;
use pfman_hir::hir::{Body, Expr, ExprId, LocalId};
use pfman_hir::infer::InferenceResult;
use pfman_hir::intrinsics::Intrinsic;
use pfman_hir::item_tree::{Item, ItemLoc};
use pfman_hir::lower::BodySourceMap;
use pfman_hir::queries::{ast_id_map, body_with_source_map, file_env, fn_sig, infer, item_tree};
use pfman_hir::ty::{Qual, Ty};
pub use pfman_hir::{Database, Db, Program, SourceFile};
use pfman_syntax::{SyntaxKind, SyntaxToken};
pub use pfman_syntax::{TextRange, TextSize};

/// A place in a file, for navigation results.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NavTarget {
    pub file: SourceFile,
    /// The whole declaration.
    pub full_range: TextRange,
    /// The declared name.
    pub focus_range: TextRange,
}

/// What a name at some offset refers to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Definition {
    /// A parameter or local of function item `item` of `file`.
    Local {
        file: SourceFile,
        item: u32,
        local: LocalId,
    },
    /// One overload of a user (or prelude) function: the item that declares it.
    Function(ItemLoc),
    /// A built-in whose typing rules live in code.
    Intrinsic(Intrinsic),
    /// A top-level constant.
    Const(ItemLoc),
    /// A typedef.
    Typedef(ItemLoc),
    /// A call that did not resolve (no viable or an ambiguous overload).
    UnresolvedCall { name: String },
}

/// A function item of a file, with its lowered body, source map and inference.
pub(crate) struct FnCtx<'db> {
    pub index: u32,
    /// Start of the function's node (the source map's ranges are relative to it).
    pub start: TextSize,
    pub body: &'db Body,
    pub map: &'db BodySourceMap,
    pub infer: &'db InferenceResult,
}

impl FnCtx<'_> {
    pub fn abs(&self, r: TextRange) -> TextRange {
        r + self.start
    }
    pub fn expr_range(&self, e: ExprId) -> Option<TextRange> {
        self.map.exprs.get(e.index()).map(|r| self.abs(*r))
    }
    pub fn local_name_range(&self, l: LocalId) -> Option<TextRange> {
        self.map.local_names.get(l.index()).map(|r| self.abs(*r))
    }
    /// The callee name's range of call expression `e`.
    pub fn callee_range(&self, e: ExprId) -> Option<TextRange> {
        let Expr::Call { callee, .. } = self.body.expr(e) else {
            return None;
        };
        let r = self.expr_range(e)?;
        let len = TextSize::try_from(callee.len()).ok()?;
        Some(TextRange::at(r.start(), len.min(r.len())))
    }
}

pub(crate) fn fn_ctx(db: &dyn Db, file: SourceFile, index: u32) -> Option<FnCtx<'_>> {
    let spans = ast_id_map(db, file).items.get(index as usize)?;
    if spans.kind != SyntaxKind::FUNCTION {
        return None;
    }
    let (body, map) = body_with_source_map(db, file, index);
    Some(FnCtx {
        index,
        start: spans.node.start(),
        body,
        map,
        infer: infer(db, file, index),
    })
}

/// The function item whose node contains `offset`.
pub(crate) fn fn_at(db: &dyn Db, file: SourceFile, offset: TextSize) -> Option<FnCtx<'_>> {
    let map = ast_id_map(db, file);
    let index = map
        .items
        .iter()
        .position(|s| s.kind == SyntaxKind::FUNCTION && s.node.contains_inclusive(offset))?;
    fn_ctx(db, file, u32::try_from(index).ok()?)
}

/// Every function item of `file` (with or without a body).
pub(crate) fn all_fns(db: &dyn Db, file: SourceFile) -> Vec<FnCtx<'_>> {
    let n = ast_id_map(db, file).items.len();
    (0..n)
        .filter_map(|i| fn_ctx(db, file, u32::try_from(i).ok()?))
        .collect()
}

/// The identifier token at `offset` (either side of it).
pub(crate) fn ident_at(db: &dyn Db, file: SourceFile, offset: TextSize) -> Option<SyntaxToken> {
    let root = pfman_hir::queries::parse(db, file).syntax();
    if offset > root.text_range().end() {
        return None;
    }
    root.token_at_offset(offset)
        .filter(|t| t.kind() == SyntaxKind::IDENT)
        .max_by_key(|t| t.text_range().start())
}

/// The files of `program`, with `file` added when the program lacks it.
pub(crate) fn program_files(db: &dyn Db, program: Program, file: SourceFile) -> Vec<SourceFile> {
    let mut files = program.files(db).clone();
    if !files.contains(&file) {
        files.push(file);
    }
    files
}

/// What the identifier at `offset` names, and the identifier's range.
pub fn classify(
    db: &dyn Db,
    file: SourceFile,
    offset: TextSize,
) -> Option<(TextRange, Definition)> {
    let tok = ident_at(db, file, offset)?;
    let range = tok.text_range();
    let text = tok.text().to_string();
    if let Some(f) = fn_at(db, file, offset) {
        let rel = range - f.start;
        if let Some(l) = f.map.local_names.iter().position(|r| *r == rel) {
            return Some((
                range,
                Definition::Local {
                    file,
                    item: f.index,
                    local: LocalId(u32::try_from(l).ok()?),
                },
            ));
        }
        for (i, r) in f.map.exprs.iter().enumerate() {
            let e = ExprId(u32::try_from(i).ok()?);
            match f.body.expr(e) {
                Expr::Local(l) if *r == rel => {
                    return Some((
                        range,
                        Definition::Local {
                            file,
                            item: f.index,
                            local: *l,
                        },
                    ));
                }
                Expr::Global(name) if *r == rel => {
                    let c = file_env(db, file).consts.get(name)?;
                    return Some((range, Definition::Const(c.loc)));
                }
                Expr::Call {
                    callee,
                    shadowed_by,
                    ..
                } if r.start() == rel.start() && *callee == text => {
                    if let Some(l) = shadowed_by {
                        return Some((
                            range,
                            Definition::Local {
                                file,
                                item: f.index,
                                local: *l,
                            },
                        ));
                    }
                    let def = match f.infer.calls.get(&e).map(|c| c.callee) {
                        Some(Callee::Fn(loc)) => Definition::Function(loc),
                        Some(Callee::Intrinsic(i)) => Definition::Intrinsic(i),
                        None => Definition::UnresolvedCall { name: text },
                    };
                    return Some((range, def));
                }
                _ => {}
            }
        }
    }
    let map = ast_id_map(db, file);
    if let Some(i) = map.items.iter().position(|s| s.name == Some(range)) {
        let loc = ItemLoc {
            file,
            index: u32::try_from(i).ok()?,
        };
        let def = match item_tree(db, file).items.get(i)? {
            Item::Function(_) => Definition::Function(loc),
            Item::Typedef(_) => Definition::Typedef(loc),
            Item::Var(_) => Definition::Const(loc),
            Item::Error => return None,
        };
        return Some((range, def));
    }
    if tok
        .parent()
        .is_some_and(|p| p.kind() == SyntaxKind::NAME_REF)
    {
        let loc = typedef_named(db, file, &text)?;
        return Some((range, Definition::Typedef(loc)));
    }
    None
}

/// The typedef of `file` named `name`.
pub(crate) fn typedef_named(db: &dyn Db, file: SourceFile, name: &str) -> Option<ItemLoc> {
    let i = item_tree(db, file)
        .items
        .iter()
        .position(|it| matches!(it, Item::Typedef(d) if d.name == name))?;
    Some(ItemLoc {
        file,
        index: u32::try_from(i).ok()?,
    })
}

/// The type and qualifier of a local.
pub(crate) fn local_type(
    db: &dyn Db,
    file: SourceFile,
    item: u32,
    l: LocalId,
) -> Option<(Ty, Qual, bool)> {
    let inf = infer(db, file, item);
    let (t, q) = inf.local_type(l)?.clone();
    let inferred = inf.local_inferred.get(l.index()).copied().unwrap_or(false);
    Some((t, q, inferred))
}

/// A function's name, parameter types and whether it is a shading function.
pub(crate) type FnIdentity = (String, Vec<(Ty, Qual)>, bool);

/// Which function an overload is: its name and parameter types, so that a
/// prototype in one file and the definition in another are the same function.
pub(crate) fn fn_identity(db: &dyn Db, loc: ItemLoc) -> Option<FnIdentity> {
    let sig = fn_sig(db, loc.file, loc.index)?;
    Some((sig.name.clone(), sig.param_key(), sig.kind.is_some()))
}

/// Every item of the program's files declaring the same function as `loc`.
pub(crate) fn same_function(db: &dyn Db, program: Program, loc: ItemLoc) -> Vec<ItemLoc> {
    let Some(id) = fn_identity(db, loc) else {
        return vec![loc];
    };
    let mut files = program_files(db, program, loc.file);
    if let Some(p) = db.prelude()
        && loc.file == p
        && !files.contains(&p)
    {
        files.push(p);
    }
    let mut out = Vec::new();
    for f in files {
        for (i, it) in item_tree(db, f).items.iter().enumerate() {
            let Item::Function(func) = it else { continue };
            if func.name != id.0 {
                continue;
            }
            let Ok(index) = u32::try_from(i) else {
                continue;
            };
            let other = ItemLoc { file: f, index };
            if fn_identity(db, other).as_ref() == Some(&id) {
                out.push(other);
            }
        }
    }
    if out.is_empty() {
        out.push(loc);
    }
    out
}

/// The declaration of item `loc` as a navigation target.
pub(crate) fn item_target(db: &dyn Db, loc: ItemLoc) -> Option<NavTarget> {
    let s = ast_id_map(db, loc.file).items.get(loc.index as usize)?;
    Some(NavTarget {
        file: loc.file,
        full_range: s.node,
        focus_range: s.name.unwrap_or(s.node),
    })
}

/// Whether item `loc` is a function with a body.
pub(crate) fn has_body(db: &dyn Db, loc: ItemLoc) -> bool {
    matches!(
        item_tree(db, loc.file).items.get(loc.index as usize),
        Some(Item::Function(f)) if f.has_body
    )
}

/// The keywords of the language.
pub use pfman_syntax::KEYWORDS;

/// Whether `name` is a valid identifier that is not a keyword.
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    (first.is_ascii_alphabetic() || first == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !KEYWORDS.contains(&name)
}
