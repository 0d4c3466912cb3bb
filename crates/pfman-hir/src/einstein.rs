//! Einstein summation (`$1`, `$2`, …), analysed per statement after inference, and
//! the printer that writes expressions back as source (for the rewrite the
//! color-product lint offers).
//!
//! The rules (docs/language.md, R-EIN-1 … R-EIN-6): in an assignment, an index on
//! the left is free (the statement runs once per value); an index not on the left
//! is summed, and must occur at least twice; its occurrences must not be split
//! across the terms of a sum unless each of those terms repeats it (then each term
//! is a sum of its own, as in tensor notation); every dimension an index indexes
//! has one extent; a call whose arguments use no index runs once for the whole
//! statement. [`analyze`] returns an [`EinsteinInfo`] per statement that uses an
//! index (kept in [`crate::infer::InferenceResult::einstein`] for codegen) and its
//! diagnostics (E0502–E0506).

use std::collections::BTreeMap;

use crate::diag::{Anchor, BodyDiag};
use crate::hir::{BinOp, Body, Expr, ExprId, UnaryOp};
use crate::infer::for_each_child;
use crate::ty::{Qual, Ty};

/// The analysis of one statement that uses Einstein indices.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct EinsteinInfo {
    /// Free indices (on the left of the assignment) and their extents, by index
    /// number: the statement runs once per value of each.
    pub free: Vec<(u32, u32)>,
    /// Summed indices and their extents.
    pub summed: Vec<(u32, u32)>,
    /// Calls whose arguments use no index: evaluated once for the statement.
    pub once_calls: Vec<ExprId>,
    /// Calls whose arguments use an index: evaluated per index value.
    pub per_index_calls: Vec<ExprId>,
    /// The type of the summed value: the right side's type, a fixed format grown by
    /// ⌈log2 N⌉ integer bits for the N = product of the summed extents terms it
    /// adds (contraction growth, docs/language.md R-TY-11); the right side's type when nothing is
    /// summed.
    pub value_ty: Ty,
}

impl EinsteinInfo {
    /// The extent of index `n` (free or summed).
    pub fn extent(&self, n: u32) -> Option<u32> {
        self.free
            .iter()
            .chain(&self.summed)
            .find(|(k, _)| *k == n)
            .map(|(_, e)| *e)
    }
}

struct Occ {
    expr: ExprId,
    /// Ancestors from the analysed root down to (and including) the occurrence.
    path: Vec<ExprId>,
    /// The extent of the dimension it indexes, when it is an index.
    extent: Option<u32>,
}

fn collect(
    body: &Body,
    types: &[(Ty, Qual)],
    e: ExprId,
    path: &mut Vec<ExprId>,
    out: &mut BTreeMap<u32, Vec<Occ>>,
) {
    path.push(e);
    match body.expr(e) {
        // an index not directly inside brackets takes no extent from here
        Expr::Einstein(n) => {
            out.entry(*n).or_default().push(Occ {
                expr: e,
                path: path.clone(),
                extent: None,
            });
        }
        // parentheses around an index are transparent for its extent
        Expr::Index { base, index } => {
            collect(body, types, *base, path, out);
            let inner = body.unparen(*index);
            if let Expr::Einstein(n) = body.expr(inner) {
                let extent = types
                    .get(base.index())
                    .and_then(|t| t.0.dims.first().copied());
                path.push(inner);
                out.entry(*n).or_default().push(Occ {
                    expr: inner,
                    path: path.clone(),
                    extent,
                });
                path.pop();
            } else {
                collect(body, types, *index, path, out);
            }
        }
        other => {
            let mut kids = Vec::new();
            for_each_child(other, |c| kids.push(c));
            for c in kids {
                collect(body, types, c, path, out);
            }
        }
    }
    path.pop();
}

/// Whether `e` (or anything under it) uses an Einstein index.
pub fn uses_index(body: &Body, e: ExprId) -> bool {
    if matches!(body.expr(e), Expr::Einstein(_)) {
        return true;
    }
    let mut found = false;
    for_each_child(body.expr(e), |c| found = found || uses_index(body, c));
    found
}

/// Whether `e` (or anything under it) uses the index `$n`.
pub fn uses_index_n(body: &Body, e: ExprId, n: u32) -> bool {
    if matches!(body.expr(e), Expr::Einstein(k) if *k == n) {
        return true;
    }
    let mut found = false;
    for_each_child(body.expr(e), |c| found = found || uses_index_n(body, c, n));
    found
}

/// The terms of a sum: `a + b - (c + d)` gives `a`, `b`, `c`, `d`.
fn terms(body: &Body, e: ExprId, out: &mut Vec<ExprId>) {
    match body.expr(e) {
        Expr::Paren(i) => terms(body, *i, out),
        Expr::Unary {
            op: UnaryOp::Neg | UnaryOp::Plus,
            expr,
        } => terms(body, *expr, out),
        Expr::Binary {
            op: BinOp::Add | BinOp::Sub,
            lhs,
            rhs,
        } => {
            terms(body, *lhs, out);
            terms(body, *rhs, out);
        }
        _ => out.push(e),
    }
}

fn calls(body: &Body, e: ExprId, out: &mut Vec<ExprId>) {
    if matches!(body.expr(e), Expr::Call { .. }) {
        out.push(e);
    }
    for_each_child(body.expr(e), |c| calls(body, c, out));
}

/// Analyses one statement: `lhs` is the target of its assignment (if any), `rhs`
/// the value (or the whole expression). `None` when it uses no index.
pub fn analyze(
    body: &Body,
    types: &[(Ty, Qual)],
    lhs: Option<ExprId>,
    rhs: ExprId,
) -> Option<(EinsteinInfo, Vec<BodyDiag>)> {
    let mut left = BTreeMap::new();
    if let Some(l) = lhs {
        collect(body, types, l, &mut Vec::new(), &mut left);
    }
    let mut right = BTreeMap::new();
    collect(body, types, rhs, &mut Vec::new(), &mut right);
    if left.is_empty() && right.is_empty() {
        return None;
    }
    let mut info = EinsteinInfo {
        free: Vec::new(),
        summed: Vec::new(),
        once_calls: Vec::new(),
        per_index_calls: Vec::new(),
        value_ty: types.get(rhs.index()).map_or(Ty::ERROR, |t| t.0.clone()),
    };
    let mut diags = Vec::new();
    let mut all: Vec<u32> = left.keys().chain(right.keys()).copied().collect();
    all.sort_unstable();
    all.dedup();
    for n in all {
        let occs: Vec<&Occ> = left
            .get(&n)
            .into_iter()
            .flatten()
            .chain(right.get(&n).into_iter().flatten())
            .collect();
        // one extent for every dimension the index indexes
        let mut extent: Option<(u32, ExprId)> = None;
        let mut agree = true;
        for o in &occs {
            if let Some(x) = o.extent {
                match extent {
                    None => extent = Some((x, o.expr)),
                    Some((y, at)) if y != x => {
                        diags.push(
                            BodyDiag::error("E0502", Anchor::Expr(o.expr), format!("`${n}` ranges over {y} and over {x}: the extents of the dimensions it indexes differ"))
                                .label(format!("this dimension has extent {x}"))
                                .with(Anchor::Expr(at), format!("this one has extent {y}"))
                                .help("an Einstein index runs over one range: index dimensions of one extent with it, or use another index"),
                        );
                        agree = false;
                        break;
                    }
                    Some(_) => {}
                }
            }
        }
        let Some((ext, _)) = extent else {
            if let Some(o) = occs.first() {
                diags.push(
                    BodyDiag::error("E0506", Anchor::Expr(o.expr), format!("`${n}` indexes no array, so it has no range"))
                        .label("not used as an index")
                        .help(format!("use `${n}` inside brackets, e.g. `a[${n}]`, so it takes that dimension's extent")),
                );
            }
            continue;
        };
        if !agree {
            continue;
        }
        if left.contains_key(&n) {
            info.free.push((n, ext));
            continue;
        }
        let rocc = right.get(&n).map(Vec::as_slice).unwrap_or_default();
        if rocc.len() < 2 {
            if let Some(o) = rocc.first() {
                let help = if lhs.is_some() {
                    format!(
                        "put `${n}` on the left as well to run the statement once per value, or repeat it in a product to sum over it (`a[${n}] * b[${n}]`)"
                    )
                } else {
                    format!(
                        "repeat `${n}` in a product to sum over it (`a[${n}] * b[${n}]`), or assign the value to an element indexed by `${n}`"
                    )
                };
                diags.push(
                    BodyDiag::error(
                        "E0503",
                        Anchor::Expr(o.expr),
                        format!("`${n}` appears once and not on the left of an assignment"),
                    )
                    .label("neither free nor summed")
                    .help(help),
                );
            }
            continue;
        }
        // the lowest common ancestor of the occurrences
        let mut lca = None;
        let first = &rocc[0].path;
        for (i, id) in first.iter().enumerate() {
            if rocc.iter().all(|o| o.path.get(i) == Some(id)) {
                lca = Some(*id);
            } else {
                break;
            }
        }
        let lca = lca.map(|x| body.unparen(x));
        if let Some(l) = lca
            && matches!(
                body.expr(l),
                Expr::Binary {
                    op: BinOp::Add | BinOp::Sub,
                    ..
                }
            )
        {
            let mut ts = Vec::new();
            terms(body, l, &mut ts);
            let lonely = ts.iter().find_map(|t| {
                let inside: Vec<&Occ> = rocc.iter().filter(|o| o.path.contains(t)).collect();
                (inside.len() == 1).then(|| inside[0].expr)
            });
            if let Some(at) = lonely {
                let mut d = BodyDiag::error(
                    "E0504",
                    Anchor::Expr(at),
                    format!("the summed index `${n}` is split across the terms of a sum"),
                )
                .label(format!("`${n}` occurs once in this term"));
                for o in rocc.iter().filter(|o| o.expr != at) {
                    d = d.with(Anchor::Expr(o.expr), "and in another term here");
                }
                diags.push(d.help(format!("a summed index must be repeated within one product or term; to add arrays elementwise put `${n}` on the left: `c[${n}] = a[${n}] + b[${n}];`")));
                continue;
            }
        }
        info.summed.push((n, ext));
    }
    let n: u64 = info.summed.iter().map(|(_, e)| u64::from(*e)).product();
    if let crate::ty::Base::Fixed(f) = info.value_ty.base
        && n > 1
    {
        info.value_ty = info.value_ty.with_base(crate::ty::Base::Fixed(f.sum_of(n)));
    }
    // calls: once, or per index value
    let mut cs = Vec::new();
    if let Some(l) = lhs {
        calls(body, l, &mut cs);
    }
    calls(body, rhs, &mut cs);
    for c in cs {
        let mut used = false;
        if let Expr::Call { args, .. } = body.expr(c) {
            for a in args {
                used = used || uses_index(body, *a);
            }
        }
        if used {
            info.per_index_calls.push(c);
        } else {
            info.once_calls.push(c);
        }
    }
    Some((info, diags))
}

fn prec(body: &Body, e: ExprId) -> u8 {
    match body.expr(e) {
        Expr::Comma { .. } => 0,
        Expr::Assign { .. } => 1,
        Expr::Ternary { .. } => 2,
        Expr::Binary { op, .. } => match op {
            BinOp::Or => 3,
            BinOp::And => 4,
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => 5,
            BinOp::Shl | BinOp::Shr => 6,
            BinOp::BitOr => 7,
            BinOp::BitAnd => 8,
            BinOp::Add | BinOp::Sub => 9,
            BinOp::Mul | BinOp::Div | BinOp::Rem => 10,
            BinOp::Caret => 11,
        },
        Expr::Unary { .. } | Expr::Cast { .. } => 12,
        _ => 13,
    }
}

/// Writes `e` back as pfman source (parenthesised where precedence needs it;
/// casts lose their written type and yield `None`).
pub fn print_expr(body: &Body, e: ExprId) -> Option<String> {
    let sub = |x: ExprId, min: u8| -> Option<String> {
        let s = print_expr(body, x)?;
        Some(if prec(body, x) < min {
            format!("({s})")
        } else {
            s
        })
    };
    Some(match body.expr(e) {
        Expr::Number(t) => t.clone(),
        Expr::String(s) => format!("\"{s}\""),
        Expr::Local(l) => body.local(*l)?.name.clone(),
        Expr::Global(n) => n.clone(),
        Expr::Einstein(n) => format!("${n}"),
        Expr::Paren(i) => format!("({})", print_expr(body, *i)?),
        Expr::Unary { op, expr } => {
            let s = match op {
                UnaryOp::Neg => "-",
                UnaryOp::Plus => "+",
                UnaryOp::Not => "!",
            };
            format!("{s}{}", sub(*expr, 12)?)
        }
        Expr::Binary { op, lhs, rhs } => {
            let p = prec(body, e);
            format!("{} {} {}", sub(*lhs, p)?, op.as_str(), sub(*rhs, p + 1)?)
        }
        Expr::Assign { op, lhs, rhs } => {
            let o = op.map_or(String::new(), |b| b.as_str().to_string());
            format!("{} {o}= {}", sub(*lhs, 2)?, sub(*rhs, 1)?)
        }
        Expr::Call { callee, args, .. } => {
            let a: Option<Vec<String>> = args.iter().map(|x| sub(*x, 1)).collect();
            format!("{callee}({})", a?.join(", "))
        }
        Expr::Index { base, index } => {
            format!("{}[{}]", sub(*base, 13)?, print_expr(body, *index)?)
        }
        Expr::InlineArray(items) => {
            let a: Option<Vec<String>> = items.iter().map(|x| sub(*x, 1)).collect();
            format!("{{{}}}", a?.join(", "))
        }
        Expr::Ternary { cond, then, els } => {
            format!(
                "{} ? {} : {}",
                sub(*cond, 3)?,
                sub(*then, 1)?,
                sub(*els, 2)?
            )
        }
        _ => return None,
    })
}

/// The componentwise rewrite of `e` for the color-product lint: every array
/// operand of extent `n` (the colors' shape) gets `[$k]`, so products and sums
/// between them become componentwise. `(text, is_array)`; `None` when a part has
/// another shape or cannot be printed.
pub fn componentwise(
    body: &Body,
    types: &[(Ty, Qual)],
    e: ExprId,
    n: u32,
    k: u32,
) -> Option<(String, bool)> {
    let dims = &types.get(e.index())?.0.dims;
    match body.expr(e) {
        Expr::Paren(i) => {
            let (s, a) = componentwise(body, types, *i, n, k)?;
            Some((format!("({s})"), a))
        }
        Expr::Unary {
            op: UnaryOp::Neg,
            expr,
        } => {
            let (s, a) = componentwise(body, types, *expr, n, k)?;
            Some((format!("-{s}"), a))
        }
        Expr::Binary {
            op: op @ (BinOp::Mul | BinOp::Add | BinOp::Sub),
            lhs,
            rhs,
        } => {
            let (l, la) = componentwise(body, types, *lhs, n, k)?;
            let (r, ra) = componentwise(body, types, *rhs, n, k)?;
            if *op != BinOp::Mul && la != ra {
                return None;
            }
            Some((format!("{l} {} {r}", op.as_str()), la || ra))
        }
        _ if dims.is_empty() => {
            let s = print_expr(body, e)?;
            let s = if prec(body, e) < 10 {
                format!("({s})")
            } else {
                s
            };
            Some((s, false))
        }
        _ if dims.as_slice() == [n] => {
            let s = print_expr(body, e)?;
            let s = if prec(body, e) < 13 {
                format!("({s})")
            } else {
                s
            };
            Some((format!("{s}[${k}]"), true))
        }
        _ => None,
    }
}
