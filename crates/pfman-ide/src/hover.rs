//! Hover: what the thing under the cursor is, in Markdown: a name's type, the
//! chosen overload of a call, a constant's value, and on a linear-algebra
//! operator (`*`, `/`, `^`) what it computes.

use pfman_hir::consteval::ConstVal;
use pfman_hir::env::Callee;
use pfman_hir::hir::Expr;
use pfman_hir::item_tree::{Item, ItemLoc};
use pfman_hir::queries::{file_env, fn_sig, item_tree};
use pfman_hir::ty::{Base, Qual, Ty};

use crate::fixed::{candidate_text, describe, signature_text, type_text};
use crate::{
    Db, Definition, Program, SourceFile, TextRange, TextSize, classify, fn_at, local_type,
};

/// A hover answer: Markdown and the range it is about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct HoverResult {
    pub range: TextRange,
    pub markdown: String,
}

fn code(s: &str) -> String {
    format!("```pf\n{s}\n```")
}

/// The type block and, for fixed types, the spelled-out format.
fn typed(ty: &Ty, qual: Qual, name: Option<&str>) -> String {
    let mut s = type_text(ty, qual);
    if let Some(n) = name {
        s = format!("{s} {n}");
    }
    let mut out = code(&s);
    if let Base::Fixed(f) = ty.base {
        out.push_str("\n\n");
        if f.is_auto() {
            out.push_str("automatic format (R-AUTO-1): chosen per shader instance");
        } else {
            out.push_str(&describe(f));
        }
    }
    out
}

/// The signature and doc of a function item.
fn function_doc(db: &dyn Db, loc: ItemLoc) -> Option<String> {
    let sig = fn_sig(db, loc.file, loc.index)?;
    let mut s = code(&signature_text(sig));
    if !sig.doc.is_empty() {
        s.push_str("\n\n");
        s.push_str(&sig.doc);
    }
    Some(s)
}

fn overload_count(db: &dyn Db, file: SourceFile, name: &str) -> usize {
    file_env(db, file).functions.get(name).map_or(0, Vec::len)
}

fn plural(n: usize, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}

/// Hover at `offset` of `file`.
pub fn hover(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Option<HoverResult> {
    if let Some((range, def)) = classify(db, file, offset) {
        let is_call = fn_at(db, file, offset).is_some_and(|f| {
            f.body.exprs.iter().enumerate().any(|(i, e)| {
                matches!(e, Expr::Call { .. })
                    && f.callee_range(pfman_hir::hir::ExprId(i as u32)) == Some(range)
            })
        });
        if let Some(mut markdown) = describe_def(db, file, &def, is_call) {
            // an automatic value: the format chosen for it, and why
            if let Definition::Local { file, item, local } = &def
                && let Some(t) = crate::autofix::hover_text(db, program, *file, *item, *local)
            {
                markdown.push_str("\n\n");
                markdown.push_str(&t);
            }
            return Some(HoverResult { range, markdown });
        }
    }
    // any other expression: its type, and on a linear-algebra operator what it
    // computes (`contraction over 3 → float[3]`, `inverse of float[4][4]`, the
    // cross and wedge products, xor)
    let f = fn_at(db, file, offset)?;
    let e = f.map.expr_at(offset.checked_sub(f.start)?)?;
    let (ty, qual) = f.infer.expr_type(e)?;
    if ty.is_error() {
        return None;
    }
    let mut markdown = typed(ty, *qual, None);
    if let Some(op) = f.infer.op_info(e) {
        markdown.push_str("\n\n");
        markdown.push_str(&op.describe());
    }
    Some(HoverResult {
        range: f.expr_range(e)?,
        markdown,
    })
}

fn describe_def(db: &dyn Db, file: SourceFile, def: &Definition, is_call: bool) -> Option<String> {
    match def {
        Definition::Local { file, item, local } => {
            let f = crate::fn_ctx(db, *file, *item)?;
            let l = f.body.local(*local)?;
            let (ty, qual, inferred) = local_type(db, *file, *item, *local)?;
            let mut s = typed(&ty, qual, Some(&l.name));
            let what = match l.param {
                Some(_) if pfman_hir::env::rc_param(&l.name).is_some() => {
                    "rendering-context parameter (bound by the pipeline)"
                }
                Some(_) => "parameter",
                None => "local variable",
            };
            s.push_str(&format!("\n\n{what}"));
            if inferred {
                s.push_str(&format!(" · `{qual}` inferred (no qualifier written)"));
            }
            Some(s)
        }
        Definition::Function(loc) => {
            let sig = fn_sig(db, loc.file, loc.index)?;
            let n = overload_count(db, file, &sig.name);
            let mut s = function_doc(db, *loc)?;
            if is_call {
                s.push_str(&format!(
                    "\n\nchosen overload, of {} considered",
                    plural(n, "candidate")
                ));
            } else if n > 1 {
                s.push_str(&format!(
                    "\n\none of {} named `{}`",
                    plural(n, "overload"),
                    sig.name
                ));
            }
            Some(s)
        }
        Definition::Intrinsic(i) => {
            let n = overload_count(db, file, i.name());
            let mut s = code(&i.signature_text());
            s.push_str("\n\n");
            s.push_str(i.doc());
            s.push_str("\n\nbuilt-in");
            if is_call {
                s.push_str(&format!(
                    " · chosen overload, of {} considered",
                    plural(n, "candidate")
                ));
            }
            Some(s)
        }
        Definition::Const(loc) => {
            let Item::Var(d) = item_tree(db, loc.file).items.get(loc.index as usize)? else {
                return None;
            };
            let env = file_env(db, file);
            let info = env.consts.get(&d.name)?;
            let mut s = typed(&info.ty, Qual::Uniform, Some(&d.name));
            if let Some(v) = &info.value {
                s.push_str(&format!("\n\nvalue: `{}`", const_text(v)));
            }
            if !d.doc.is_empty() {
                s.push_str("\n\n");
                s.push_str(&d.doc);
            }
            Some(s)
        }
        Definition::Typedef(loc) => {
            let Item::Typedef(d) = item_tree(db, loc.file).items.get(loc.index as usize)? else {
                return None;
            };
            let env = file_env(db, loc.file);
            let mut s = format!("typedef `{}`", d.name);
            if let Some(Ok(ty)) = env.typedef(&d.name) {
                let q = d.ty.qual.unwrap_or(Qual::Uniform);
                s.push_str("\n\n");
                s.push_str(&typed(&ty, q, None));
            }
            if !d.doc.is_empty() {
                s.push_str("\n\n");
                s.push_str(&d.doc);
            }
            Some(s)
        }
        Definition::UnresolvedCall { name } => {
            let cands = file_env(db, file).functions.get(name)?;
            let mut s = format!(
                "`{name}`: no single overload fits this call; {}:\n",
                plural(cands.len(), "candidate")
            );
            for c in cands {
                s.push_str(&format!("\n- `{}`", candidate_text(db, c)));
                if let Callee::Intrinsic(_) = c.callee {
                    s.push_str(" (built-in)");
                }
            }
            Some(s)
        }
    }
}

fn const_text(v: &ConstVal) -> String {
    v.to_string()
}
