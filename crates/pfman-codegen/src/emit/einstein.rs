//! Einstein notation: a statement whose left side uses free indices runs once per
//! value of them; indices used only on the right are summed over their range.

use pfman_hir::hir::{BinOp as HBin, Expr, ExprId};

use super::{EmitResult, Emitter, hir_base};
use crate::value::{Base, Value, base_of};

impl<'u> Emitter<'u> {
    pub(super) fn einstein_assign(&mut self, e: ExprId, free: &[u32]) -> EmitResult<()> {
        let body = &self.func().body;
        let Expr::Assign { lhs, .. } = body.expr(body.unparen(e)).clone() else {
            return Ok(());
        };
        let mut ranges = Vec::new();
        for &i in free {
            let n = index_extent(&self.func().body, &self.func().inf, lhs, i).unwrap_or(1);
            ranges.push((i, n));
        }
        let total: u64 = ranges.iter().map(|r| u64::from(r.1)).product();
        for k in 0..total {
            let mut rest = k;
            for &(i, n) in ranges.iter().rev() {
                self.ein.insert(i, (rest % u64::from(n)) as i64);
                rest /= u64::from(n);
            }
            let v = self.expr(e);
            match v {
                Ok(v) => self.release(&v),
                Err(d) => {
                    self.ein.clear();
                    return Err(d);
                }
            }
        }
        self.ein.clear();
        Ok(())
    }

    /// Evaluates `e` summing every Einstein index it uses that is not bound (not
    /// on the statement's left): per term of a top-level sum, over the index's
    /// range.
    pub(super) fn ein_sum(&mut self, e: ExprId) -> EmitResult<Value> {
        let body = &self.func().body;
        let inf = &self.func().inf;
        let mut idx = Vec::new();
        einstein_indices(body, e, &mut idx);
        idx.retain(|i| !self.ein.contains_key(i));
        idx.sort();
        idx.dedup();
        if idx.is_empty() {
            return self.expr(e);
        }
        let u = body.unparen(e);
        if let Expr::Binary {
            op: op @ (HBin::Add | HBin::Sub),
            lhs,
            rhs,
        } = body.expr(u).clone()
        {
            let a = self.ein_sum(lhs)?;
            let b = self.ein_sum(rhs)?;
            let rt = hir_base(inf, u).map(|t| (t.0, t.1));
            let r = self.binary(op, &a, &b, rt, u);
            self.release(&a);
            self.release(&b);
            return r;
        }
        let mut ranges = Vec::new();
        for &i in &idx {
            let n = any_extent(body, inf, e, i).unwrap_or(1);
            ranges.push((i, n));
        }
        let total: u64 = ranges.iter().map(|r| u64::from(r.1)).product();
        let mut acc: Option<Value> = None;
        let mut result = Ok(());
        for k in 0..total {
            let mut rest = k;
            for &(i, n) in ranges.iter().rev() {
                self.ein.insert(i, (rest % u64::from(n)) as i64);
                rest /= u64::from(n);
            }
            let v = match self.expr(e) {
                Ok(v) => v,
                Err(d) => {
                    result = Err(d);
                    break;
                }
            };
            acc = Some(match acc.take() {
                None => v,
                Some(a) => {
                    let rb = match a.base {
                        Base::Fixed(f) => {
                            let h = pfman_hir::ty::FixedFmt {
                                signed: f.signed,
                                size: f.size,
                                exp: f.exp,
                            };
                            base_of(pfman_hir::ty::Base::Fixed(h.sum_of(2))).unwrap_or(a.base)
                        }
                        Base::Float => Base::Float,
                    };
                    let dims = a.dims.clone();
                    let r = self.binary(HBin::Add, &a, &v, Some((rb, dims)), e);
                    self.release(&a);
                    self.release(&v);
                    match r {
                        Ok(r) => r,
                        Err(d) => {
                            result = Err(d);
                            break;
                        }
                    }
                }
            });
        }
        for (i, _) in &ranges {
            self.ein.remove(i);
        }
        result?;
        Ok(acc.unwrap_or(Value::konst(Base::Float, 0.0)))
    }
}

pub(super) fn einstein_indices(body: &pfman_hir::hir::Body, e: ExprId, out: &mut Vec<u32>) {
    if let Expr::Einstein(n) = body.expr(e) {
        out.push(*n);
    }
    pfman_hir::infer::for_each_child(body.expr(e), |c| einstein_indices(body, c, out));
}

pub(super) fn uses_einstein(body: &pfman_hir::hir::Body, e: ExprId) -> bool {
    let mut v = Vec::new();
    einstein_indices(body, e, &mut v);
    !v.is_empty()
}

/// The extent of index `$n` in the left-hand side `e`.
pub(super) fn index_extent(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    e: ExprId,
    n: u32,
) -> Option<u32> {
    match body.expr(e) {
        Expr::Index { base, index } => {
            if matches!(body.expr(body.unparen(*index)), Expr::Einstein(k) if *k == n) {
                let (ty, _) = inf.expr_type(*base)?;
                return ty.dims.first().copied();
            }
            index_extent(body, inf, *base, n).or_else(|| index_extent(body, inf, *index, n))
        }
        Expr::Paren(x) => index_extent(body, inf, *x, n),
        _ => None,
    }
}

/// The extent of index `$n` anywhere in `e`.
pub(super) fn any_extent(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    e: ExprId,
    n: u32,
) -> Option<u32> {
    if let Expr::Index { base, index } = body.expr(e)
        && matches!(body.expr(body.unparen(*index)), Expr::Einstein(k) if *k == n)
    {
        return inf.expr_type(*base).and_then(|t| t.0.dims.first().copied());
    }
    let mut found = None;
    pfman_hir::infer::for_each_child(body.expr(e), |c| {
        if found.is_none() {
            found = any_extent(body, inf, c, n);
        }
    });
    found
}
