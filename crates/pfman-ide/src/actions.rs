//! Code actions, offered only where the fix is certain.
//!
//! - A call of a function with one overload fails only because varying arguments
//!   go to uniform parameters: make those parameters `varying` (in the definition
//!   and every prototype).
//! - A diagnostic that carries its own fix (the semantic model's `fix`: W0501's
//!   Einstein rewrite of a color product): apply it.

use pfman_hir::env::Callee;
use pfman_hir::hir::{Expr, ExprId};
use pfman_hir::overload::{ArgInfo, ParamTy, check_candidate, rank_arg};
use pfman_hir::queries::{ast_id_map, file_env, fn_sig};
use pfman_hir::ty::Qual;

use crate::nav::TextEdit;
use crate::{Db, Program, SourceFile, TextRange, TextSize, all_fns, same_function};

/// A code action: a title, the edits, and the diagnostic code it fixes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CodeAction {
    pub title: String,
    pub edits: Vec<TextEdit>,
    pub fixes: Option<String>,
    /// The range of the problem it fixes.
    pub range: TextRange,
}

/// The actions for the problems intersecting `range`.
pub fn code_actions(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    range: TextRange,
) -> Vec<CodeAction> {
    let mut out = fixes_of_diagnostics(db, program, file, range);
    let prelude = db.prelude();
    for f in all_fns(db, file) {
        for (i, e) in f.body.exprs.iter().enumerate() {
            let id = ExprId(i as u32);
            let Expr::Call {
                callee,
                args,
                shadowed_by: None,
            } = e
            else {
                continue;
            };
            if f.infer.calls.contains_key(&id) {
                continue;
            }
            let Some(call_range) = f.expr_range(id) else {
                continue;
            };
            if call_range.intersect(range).is_none() {
                continue;
            }
            let Some([cand]) = file_env(db, file).functions.get(callee).map(Vec::as_slice) else {
                continue;
            };
            let Callee::Fn(loc) = cand.callee else {
                continue;
            };
            if Some(loc.file) == prelude {
                continue;
            }
            let Some(sig) = fn_sig(db, loc.file, loc.index) else {
                continue;
            };
            let infos: Option<Vec<ArgInfo>> = args
                .iter()
                .map(|a| {
                    f.infer
                        .expr_type(*a)
                        .map(|(t, q)| ArgInfo::new(t.clone(), *q))
                })
                .collect();
            let Some(infos) = infos else { continue };
            // which parameters block the call only by their qualifier
            let mut fixed_sig = cand.sig.clone();
            let mut to_change = Vec::new();
            let mut certain = true;
            for (k, (p, a)) in cand.sig.params.iter().zip(&infos).enumerate() {
                let ParamTy::Concrete { ty, qual } = p else {
                    continue;
                };
                let literal = matches!(f.body.expr(f.body.unparen(args[k])), Expr::Number(_));
                match rank_arg(a, ty, *qual) {
                    Ok(_) => {}
                    Err(_)
                        if !literal
                            && a.qual == Qual::Varying
                            && *qual == Qual::Uniform
                            && rank_arg(a, ty, Qual::Varying).is_ok() =>
                    {
                        to_change.push(k);
                        if let Some(ParamTy::Concrete { qual, .. }) = fixed_sig.params.get_mut(k) {
                            *qual = Qual::Varying;
                        }
                    }
                    Err(_) => certain = false,
                }
            }
            if !certain || to_change.is_empty() || check_candidate(&fixed_sig, &infos).is_err() {
                continue;
            }
            // call-signature index → declared parameter index (px_rc_* are not passed)
            let declared: Vec<usize> = sig
                .params
                .iter()
                .enumerate()
                .filter(|(_, p)| !p.is_rc)
                .map(|(i, _)| i)
                .collect();
            let names: Vec<String> = to_change
                .iter()
                .filter_map(|k| {
                    declared
                        .get(*k)
                        .and_then(|d| sig.params.get(*d))
                        .map(|p| format!("`{}`", p.name))
                })
                .collect();
            let mut edits = Vec::new();
            for d in same_function(db, program, loc) {
                let spans = ast_id_map(db, d.file);
                let Some(item) = spans.items.get(d.index as usize) else {
                    continue;
                };
                let text = d.file.text(db);
                for k in &to_change {
                    let Some(Some(ty_range)) = declared
                        .get(*k)
                        .and_then(|i| item.params.get(*i))
                        .map(|p| p.1)
                    else {
                        continue;
                    };
                    let written = text
                        .get(usize::from(ty_range.start())..usize::from(ty_range.end()))
                        .unwrap_or("");
                    let edit = if written.starts_with("uniform")
                        && written[7..].starts_with(|c: char| c.is_whitespace())
                    {
                        TextEdit {
                            file: d.file,
                            range: TextRange::at(ty_range.start(), TextSize::from(7)),
                            new_text: "varying".into(),
                        }
                    } else {
                        TextEdit {
                            file: d.file,
                            range: TextRange::empty(ty_range.start()),
                            new_text: "varying ".into(),
                        }
                    };
                    edits.push(edit);
                }
            }
            if edits.is_empty() {
                continue;
            }
            out.push(CodeAction {
                title: format!(
                    "Make parameter{} {} of `{callee}` varying",
                    if names.len() == 1 { "" } else { "s" },
                    names.join(", ")
                ),
                edits,
                fixes: Some("E0301".into()),
                range: call_range,
            });
        }
    }
    out
}

/// The fixes the diagnostics of `file` carry, for those intersecting `range`.
fn fixes_of_diagnostics(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    range: TextRange,
) -> Vec<CodeAction> {
    pfman_hir::check(db, program)
        .into_iter()
        .filter(|(f, _)| *f == file)
        .flat_map(|(_, ds)| ds)
        .filter(|d| d.range.intersect(range).is_some())
        .filter_map(|d| {
            let (at, text) = d.fix.clone()?;
            Some(CodeAction {
                title: format!("Rewrite as `{}`", one_line(&text)),
                edits: vec![TextEdit {
                    file,
                    range: at,
                    new_text: text,
                }],
                fixes: Some(d.code.clone()),
                range: d.range,
            })
        })
        .collect()
}

/// A replacement as a title shows it: one line, at most 60 characters.
fn one_line(text: &str) -> String {
    let flat: String = text.split_whitespace().collect::<Vec<_>>().join(" ");
    if flat.chars().count() > 60 {
        let cut: String = flat.chars().take(57).collect();
        format!("{cut}...")
    } else {
        flat
    }
}
