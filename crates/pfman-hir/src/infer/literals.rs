//! Literals and constants inside a body: their values, the fixed format a
//! literal takes next to a fixed operand or parameter (with the warnings when it
//! cannot hold it exactly), and constant scalars and arrays.

use super::BodyInference;
use crate::consteval::ConstVal;
use crate::diag::{Anchor, BodyDiag};
use crate::hir::{BinOp, Expr, ExprId, UnaryOp};
use crate::literal::{Dyadic, LitValue, parse_number, rounded_fixed};
use crate::ty::{Base, FixedFmt, Ty};

impl BodyInference<'_> {
    pub(super) fn literal_of(&self, e: ExprId) -> Option<LitValue> {
        match self.body.expr(e) {
            Expr::Number(t) => parse_number(t),
            Expr::Paren(i) => self.literal_of(*i),
            Expr::Unary {
                op: UnaryOp::Neg,
                expr,
            } => {
                let v = self.literal_of(*expr)?;
                Some(LitValue {
                    approx: -v.approx,
                    exact: v
                        .exact
                        .and_then(|d| Some(Dyadic::new(d.mant.checked_neg()?, d.exp2))),
                })
            }
            Expr::Unary {
                op: UnaryOp::Plus,
                expr,
            } => self.literal_of(*expr),
            _ => None,
        }
    }

    /// The value of a constant scalar expression (literals, top-level constants,
    /// arithmetic on them).
    pub(super) fn const_scalar(&self, e: ExprId) -> Option<f64> {
        match self.body.expr(e) {
            Expr::Number(t) => parse_number(t).map(|l| l.approx),
            Expr::Global(n) => self
                .env
                .const_value(n)
                .and_then(|v| v.as_f32())
                .map(f64::from),
            Expr::Paren(i) => self.const_scalar(*i),
            Expr::Unary {
                op: UnaryOp::Neg,
                expr,
            } => self.const_scalar(*expr).map(|v| -v),
            Expr::Binary { op, lhs, rhs } => {
                let (a, b) = (self.const_scalar(*lhs)?, self.const_scalar(*rhs)?);
                match op {
                    BinOp::Add => Some(a + b),
                    BinOp::Sub => Some(a - b),
                    BinOp::Mul => Some(a * b),
                    BinOp::Div if b != 0.0 => Some(a / b),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    pub(super) fn literals_of(&self, e: ExprId) -> Option<Vec<LitValue>> {
        if let Some(v) = self.literal_of(e) {
            return Some(vec![v]);
        }
        match self.body.expr(e) {
            Expr::InlineArray(items) => {
                let mut out = Vec::new();
                for it in items {
                    out.extend(self.literals_of(*it)?);
                }
                Some(out)
            }
            Expr::Paren(i) => self.literals_of(*i),
            _ => None,
        }
    }

    /// Types a literal (or inline array of literals) `e` as `target`'s base, warning
    /// when a fixed format cannot hold it exactly.
    pub(super) fn coerce_literal(&mut self, e: ExprId, target: &Ty) {
        let Base::Fixed(f) = target.base else {
            return;
        };
        if f.is_auto() {
            if let Some(slot) = self.expr_ty.get_mut(e.index()) {
                slot.0 = slot.0.with_base(Base::Fixed(f));
            }
            return;
        }
        let Some(lits) = self.literals_of(e) else {
            return;
        };
        for l in &lits {
            let exact = l.exact.is_some_and(|d| d.fits_fixed(f));
            if !exact {
                let stored = (l.approx * 2f64.powi(f.exp)).round_ties_even();
                let max = 2f64.powi(f.size as i32) - 1.0;
                let min = if f.signed {
                    -(2f64.powi(f.size as i32))
                } else {
                    0.0
                };
                let became = stored.clamp(min, max) * 2f64.powi(-f.exp);
                self.diag(
                    BodyDiag::warning(
                        "W0101",
                        Anchor::Expr(e),
                        format!("{f} cannot hold {} exactly", l.approx),
                    )
                    .label(format!("becomes {became}"))
                    .help("pick a format with enough bits, or write the value the format holds"),
                );
            }
        }
        if let Some(slot) = self.expr_ty.get_mut(e.index()) {
            slot.0 = slot.0.with_base(Base::Fixed(f));
        }
    }

    /// Next to a fixed operand of format `other`, a literal takes the smallest format
    /// holding it exactly (or `other`'s size, rounded, with a warning).
    pub(super) fn literal_next_to_fixed(&mut self, e: ExprId, other: FixedFmt) -> Option<Base> {
        let l = self.literal_of(e)?;
        let base = match l.exact.and_then(|d| d.smallest_fixed()) {
            Some(f) => Base::Fixed(f),
            // next to an automatic value the literal is rounded once its size is
            // chosen, and the analysis charges the rounding (R-AUTO-6)
            None if other.is_auto() => Base::Fixed(FixedFmt::auto(l.approx < 0.0)),
            None => {
                let (f, became) = rounded_fixed(l.approx, other)?;
                self.diag(
                    BodyDiag::warning(
                        "W0102",
                        Anchor::Expr(e),
                        format!("no fixed format holds {} exactly; next to {other} it becomes {became}", l.approx),
                    )
                    .label(format!("rounded to {f}"))
                    .help("write a value with a short binary fraction (0.125, 0.5, …), or convert the other operand to float"),
                );
                Base::Fixed(f)
            }
        };
        if let Some(slot) = self.expr_ty.get_mut(e.index()) {
            slot.0 = slot.0.with_base(base);
        }
        Some(base)
    }

    /// A constant array value of `e` (inline arrays of constants, top-level
    /// constants), for compile-time inversion.
    pub(super) fn const_array(&self, e: ExprId) -> Option<ConstVal> {
        match self.body.expr(e) {
            Expr::InlineArray(items) => Some(ConstVal::Array(
                items
                    .iter()
                    .map(|i| self.const_array(*i))
                    .collect::<Option<Vec<_>>>()?,
            )),
            Expr::Global(n) => self.env.const_value(n),
            Expr::Paren(i) => self.const_array(*i),
            _ => self.const_scalar(e).map(|v| ConstVal::float(v as f32)),
        }
    }
}
