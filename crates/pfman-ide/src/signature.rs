//! Signature help: every overload of the function being called, the one the
//! checker chose (or the first that takes enough arguments), and the argument the
//! cursor is in.

use pfman_hir::env::Callee;
use pfman_hir::hir::{Expr, ExprId};
use pfman_hir::overload::ParamTy;
use pfman_hir::queries::{file_env, fn_sig};
use pfman_syntax::{SyntaxKind, SyntaxNode};

use crate::fixed::{param_text, type_text};
use crate::{Db, Program, SourceFile, TextSize, fn_at};

/// One overload, with the byte ranges of its parameters inside `label`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignatureInfo {
    pub label: String,
    pub parameters: Vec<(u32, u32)>,
    pub documentation: Option<String>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignatureHelp {
    pub signatures: Vec<SignatureInfo>,
    pub active_signature: u32,
    pub active_parameter: u32,
}

fn build(ret: String, name: &str, params: Vec<String>, doc: Option<String>) -> SignatureInfo {
    let mut label = format!("{ret} {name}(");
    let mut ranges = Vec::new();
    for (i, p) in params.iter().enumerate() {
        if i > 0 {
            label.push_str(", ");
        }
        let start = label.len() as u32;
        label.push_str(p);
        ranges.push((start, label.len() as u32));
    }
    label.push(')');
    SignatureInfo {
        label,
        parameters: ranges,
        documentation: doc.filter(|d| !d.is_empty()),
    }
}

/// Signature help at `offset`.
pub fn signature_help(
    db: &dyn Db,
    _program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Option<SignatureHelp> {
    let root = pfman_hir::queries::parse(db, file).syntax();
    if offset > root.text_range().end() {
        return None;
    }
    let tok = root.token_at_offset(offset).left_biased()?;
    // the innermost call whose argument list holds the cursor (after its '(')
    let call: SyntaxNode = tok.parent_ancestors().find(|n| {
        n.kind() == SyntaxKind::CALL_EXPR
            && n.children()
                .find(|c| c.kind() == SyntaxKind::ARG_LIST)
                .is_some_and(|a| {
                    let r = a.text_range();
                    offset > r.start() && (offset < r.end() || !a.text().to_string().ends_with(')'))
                })
    })?;
    let args = call.children().find(|c| c.kind() == SyntaxKind::ARG_LIST)?;
    let name_tok = call
        .first_child_or_token()
        .and_then(|c| match c {
            rowan::NodeOrToken::Node(n) => n.first_token(),
            rowan::NodeOrToken::Token(t) => Some(t),
        })
        .filter(|t| t.kind() == SyntaxKind::IDENT)?;
    let name = name_tok.text().to_string();
    // the argument the cursor is in: commas of this list before the cursor
    let active_parameter = args
        .children_with_tokens()
        .filter(|e| e.kind() == SyntaxKind::COMMA && e.text_range().end() <= offset)
        .count() as u32;
    let cands = file_env(db, file).functions.get(&name)?;
    let sigs: Vec<SignatureInfo> = cands
        .iter()
        .map(|c| match c.callee {
            Callee::Fn(loc) => match fn_sig(db, loc.file, loc.index) {
                Some(s) => {
                    let ret = match s.kind {
                        Some(k) => k.as_str().to_string(),
                        None => type_text(&s.ret_ty, s.ret_qual),
                    };
                    let ps = s
                        .params
                        .iter()
                        .filter(|p| !p.is_rc)
                        .map(param_text)
                        .collect();
                    build(ret, &name, ps, Some(s.doc.clone()))
                }
                None => SignatureInfo {
                    label: c.display.clone(),
                    parameters: vec![],
                    documentation: None,
                },
            },
            Callee::Intrinsic(i) => {
                let ps = c
                    .sig
                    .params
                    .iter()
                    .enumerate()
                    .map(|(k, p)| match p {
                        ParamTy::GenericFixed { .. } => {
                            format!("{p} {}", ["x", "y", "z"].get(k).unwrap_or(&"v"))
                        }
                        _ => p.to_string(),
                    })
                    .collect();
                build(c.sig.ret.to_string(), &name, ps, Some(i.doc().to_string()))
            }
        })
        .collect();
    // the chosen overload, from inference
    let call_start = call.text_range().start();
    let chosen = fn_at(db, file, offset).and_then(|f| {
        f.body.exprs.iter().enumerate().find_map(|(i, e)| {
            let id = ExprId(i as u32);
            match e {
                Expr::Call { .. } if f.expr_range(id).is_some_and(|r| r.start() == call_start) => {
                    let info = f.infer.calls.get(&id)?;
                    cands.iter().position(|c| c.callee == info.callee)
                }
                _ => None,
            }
        })
    });
    let active_signature = chosen
        .or_else(|| {
            cands
                .iter()
                .position(|c| c.sig.variadic || c.sig.params.len() > active_parameter as usize)
        })
        .unwrap_or(0) as u32;
    Some(SignatureHelp {
        signatures: sigs,
        active_signature,
        active_parameter,
    })
}
