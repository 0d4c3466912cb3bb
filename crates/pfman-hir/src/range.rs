//! Range analysis: closed intervals of real values for expressions, the base of
//! the fixed-point overflow warning (W0502) and of the automatic `fixed` formats
//! to come.
//!
//! An [`Interval`] bounds every element of a value (an array has one interval for
//! all its elements). Sources: fixed formats (a `signed fixed<s,e>` holds
//! [−2^s, 2^s − 1]·2^−e), constants, and the rendering context's known ranges
//! (a `unit` parameter, `px_rc_n` and the results of `normalize`, `sin`, `cos`
//! lie in [−1, 1]; comparisons in [0, 1]). A float value with none of these has
//! no known range ([`expr_range`] returns `None`), and nothing is claimed about
//! it. A contraction over `n` sums `n` products: its interval is `n` times the
//! products', which is growth by at most ⌈log2 n⌉ bits ([`Interval::sum_of`]).
//! A local's range is the hull of the values stored into it (initializers and
//! `=`, flow-insensitively), or its format's when a store is compound (`+=`,
//! `++`) or depends on the local itself. Parameter defaults are not used as
//! ranges: a scene (or a caller) may pass any value.
//!
//! Entry points: [`Interval`], [`format_range`], [`expr_range`] over a
//! [`RangeEnv`].

use std::cell::RefCell;
use std::collections::BTreeMap;

use crate::consteval::ConstVal;
use crate::hir::{Attr, BinOp, Body, Expr, ExprId, LocalId, UnaryOp};
use crate::literal::parse_number;
use crate::ty::{Base, FixedFmt, Qual, Ty};

/// A closed interval `[lo, hi]` of finite reals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
}

impl Interval {
    /// `[lo, hi]` (swapped if given backwards); `None` unless both are finite.
    pub fn new(lo: f64, hi: f64) -> Option<Interval> {
        if !lo.is_finite() || !hi.is_finite() {
            return None;
        }
        Some(Interval {
            lo: lo.min(hi),
            hi: lo.max(hi),
        })
    }
    pub fn point(v: f64) -> Option<Interval> {
        Interval::new(v, v)
    }
    pub const UNIT: Interval = Interval { lo: -1.0, hi: 1.0 };
    pub const BOOL: Interval = Interval { lo: 0.0, hi: 1.0 };
    /// The smallest interval holding both.
    pub fn hull(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }
    pub fn plus(self, o: Interval) -> Option<Interval> {
        Interval::new(self.lo + o.lo, self.hi + o.hi)
    }
    pub fn minus(self, o: Interval) -> Option<Interval> {
        Interval::new(self.lo - o.hi, self.hi - o.lo)
    }
    pub fn negated(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
    pub fn times(self, o: Interval) -> Option<Interval> {
        let c = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::new(lo, hi)
    }
    /// `self / o`; `None` when `o` contains 0.
    pub fn divided(self, o: Interval) -> Option<Interval> {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return None;
        }
        self.times(Interval::new(1.0 / o.hi, 1.0 / o.lo)?)
    }
    /// The sum of `n` values each in `self` (a contraction over `n`): `n` times
    /// the interval, at most ⌈log2 n⌉ more integer bits.
    pub fn sum_of(self, n: u64) -> Option<Interval> {
        let k = n as f64;
        Interval::new(self.lo * k, self.hi * k)
    }
    /// Whether every value of `self` fits `f` without saturating.
    pub fn fits(self, f: FixedFmt) -> bool {
        let r = format_range(f);
        self.lo >= r.lo && self.hi <= r.hi
    }
    /// The values a store into `f` can produce (stores saturate).
    pub fn saturate(self, f: FixedFmt) -> Interval {
        let r = format_range(f);
        Interval {
            lo: self.lo.clamp(r.lo, r.hi),
            hi: self.hi.clamp(r.lo, r.hi),
        }
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{}, {}]", self.lo, self.hi)
    }
}

/// The values a fixed format holds: signed `[−2^s, 2^s − 1]·2^−e`, unsigned
/// `[0, 2^s − 1]·2^−e`.
pub fn format_range(f: FixedFmt) -> Interval {
    let step = 2f64.powi(-f.exp);
    let top = 2f64.powi(f.size as i32);
    let hi = (top - 1.0) * step;
    let lo = if f.signed { -top * step } else { 0.0 };
    Interval { lo, hi }
}

/// What [`expr_range`] reads: the body, its inferred types, top-level constants,
/// and the values stored into each local.
pub struct RangeEnv<'a> {
    pub body: &'a Body,
    pub expr_types: &'a [(Ty, Qual)],
    pub local_types: &'a [(Ty, Qual)],
    pub constant: &'a dyn Fn(&str) -> Option<ConstVal>,
    /// Whether the body is a shading function (its `px_rc_*` parameters are the
    /// rendering context).
    pub shading: bool,
    /// Every value stored into a local (initializer, `=` to it or to an element),
    /// or `None` when some store is not a plain one (`+=`, `++`) or it is a
    /// parameter: then its range is its format's.
    pub stored_values: BTreeMap<LocalId, Option<Vec<ExprId>>>,
    memo: RefCell<BTreeMap<LocalId, Option<Interval>>>,
}

impl<'a> RangeEnv<'a> {
    pub fn new(
        body: &'a Body,
        expr_types: &'a [(Ty, Qual)],
        local_types: &'a [(Ty, Qual)],
        constant: &'a dyn Fn(&str) -> Option<ConstVal>,
        shading: bool,
    ) -> RangeEnv<'a> {
        RangeEnv {
            body,
            expr_types,
            local_types,
            constant,
            shading,
            stored_values: stored_values(body),
            memo: RefCell::new(BTreeMap::new()),
        }
    }
}

fn root_local(body: &Body, e: ExprId) -> Option<LocalId> {
    match body.expr(e) {
        Expr::Local(l) => Some(*l),
        Expr::Index { base, .. } | Expr::Paren(base) => root_local(body, *base),
        _ => None,
    }
}

/// The values stored into each local of `body` (see [`RangeEnv::stored_values`]).
pub fn stored_values(body: &Body) -> BTreeMap<LocalId, Option<Vec<ExprId>>> {
    let mut out: BTreeMap<LocalId, Option<Vec<ExprId>>> = BTreeMap::new();
    for (i, l) in body.locals.iter().enumerate() {
        let id = LocalId(i as u32);
        out.insert(
            id,
            if l.param.is_some() {
                None
            } else {
                Some(Vec::new())
            },
        );
    }
    for st in &body.stmts {
        if let crate::hir::Stmt::Decl(decls) = st {
            for (l, init) in decls {
                if let (Some(i), Some(slot)) = (init, out.get_mut(l)) {
                    match slot.as_mut() {
                        Some(v) if !crate::einstein::uses_index(body, *i) => v.push(*i),
                        _ => *slot = None,
                    }
                }
            }
        }
    }
    for e in &body.exprs {
        let (target, value) = match e {
            Expr::Assign { op: None, lhs, rhs } => (root_local(body, *lhs), Some(*rhs)),
            Expr::Assign { lhs, .. } | Expr::IncDec { expr: lhs, .. } => {
                (root_local(body, *lhs), None)
            }
            _ => continue,
        };
        if let Some(t) = target
            && let Some(slot) = out.get_mut(&t)
        {
            // an Einstein statement's value is summed or spread over indices:
            // its range is not the expression's
            match (value, slot.as_mut()) {
                (Some(v), Some(list)) if !crate::einstein::uses_index(body, v) => list.push(v),
                _ => *slot = None,
            }
        }
    }
    out
}

fn const_range(v: &ConstVal) -> Option<Interval> {
    match v {
        ConstVal::Array(items) => {
            let mut it = items.iter().map(const_range);
            let first = it.next()??;
            it.try_fold(first, |acc, x| Some(acc.hull(x?)))
        }
        other => Interval::point(f64::from(other.as_f32()?)),
    }
}

fn local_range(env: &RangeEnv<'_>, l: LocalId) -> Option<Interval> {
    // the hull of the values stored into it, when every store is known (a cycle
    // through the local itself, as in `x = x + 1`, falls back to the format)
    if let Some(Some(values)) = env.stored_values.get(&l)
        && !values.is_empty()
    {
        let cached = env.memo.borrow().get(&l).copied();
        let r = match cached {
            Some(r) => r,
            None => {
                env.memo.borrow_mut().insert(l, None);
                let mut acc: Option<Interval> = None;
                let mut all = true;
                for v in values {
                    match expr_range(env, *v) {
                        Some(x) => acc = Some(acc.map_or(x, |a| a.hull(x))),
                        None => all = false,
                    }
                }
                let r = if all { acc } else { None };
                env.memo.borrow_mut().insert(l, r);
                r
            }
        };
        if let Some(r) = r {
            // stores saturate
            return Some(match env.local_types.get(l.index()).map(|t| t.0.base) {
                Some(Base::Fixed(f)) => r.saturate(f),
                _ => r,
            });
        }
    }
    let (ty, _) = env.local_types.get(l.index())?;
    if let Base::Fixed(f) = ty.base {
        return Some(format_range(f));
    }
    let local = env.body.local(l)?;
    let unit = local.ty.attrs.contains(&Attr::Unit)
        || (env.shading && local.param.is_some() && local.name == "px_rc_n");
    unit.then_some(Interval::UNIT)
}

/// The interval of every element of `e`'s value, when one is known.
pub fn expr_range(env: &RangeEnv<'_>, e: ExprId) -> Option<Interval> {
    let ty = |x: ExprId| env.expr_types.get(x.index()).map(|t| &t.0);
    // a fixed value whose range is not computed is bounded by its format
    let by_format = match ty(e).map(|t| t.base) {
        Some(Base::Fixed(f)) => Some(format_range(f)),
        _ => None,
    };
    let computed = match env.body.expr(e) {
        Expr::Number(t) => parse_number(t).and_then(|l| Interval::point(l.approx)),
        Expr::Global(n) => (env.constant)(n).as_ref().and_then(const_range),
        Expr::Local(l) => local_range(env, *l),
        Expr::Paren(i) => expr_range(env, *i),
        Expr::Index { base, .. } => expr_range(env, *base),
        Expr::Unary { op, expr } => match op {
            UnaryOp::Neg => expr_range(env, *expr).map(Interval::negated),
            UnaryOp::Plus => expr_range(env, *expr),
            UnaryOp::Not => Some(Interval::BOOL),
        },
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (expr_range(env, *lhs), expr_range(env, *rhs));
            match op {
                BinOp::Add => a?.plus(b?),
                BinOp::Sub => a?.minus(b?),
                BinOp::Mul => {
                    let p = a?.times(b?)?;
                    match (ty(*lhs), ty(*rhs)) {
                        // a contraction sums `n` products
                        (Some(l), Some(r)) if l.is_array() && r.is_array() => {
                            p.sum_of(u64::from(l.dims.last().copied().unwrap_or(1)))
                        }
                        _ => Some(p),
                    }
                }
                BinOp::Div => match ty(*rhs) {
                    Some(r) if r.is_array() => None,
                    _ => a?.divided(b?),
                },
                op if op.is_comparison() => Some(Interval::BOOL),
                BinOp::And | BinOp::Or => Some(Interval::BOOL),
                _ => None,
            }
        }
        Expr::Ternary { then, els, .. } => {
            Some(expr_range(env, *then)?.hull(expr_range(env, *els)?))
        }
        Expr::InlineArray(items) => {
            let mut it = items.iter().map(|i| expr_range(env, *i));
            let first = it.next()??;
            it.try_fold(first, |acc, x| Some(acc.hull(x?)))
        }
        Expr::Cast { expr, .. } => {
            let inner = expr_range(env, *expr);
            match (inner, ty(e).map(|t| t.base)) {
                (Some(i), Some(Base::Fixed(f))) => Some(i.saturate(f)),
                (i, _) => i,
            }
        }
        Expr::Call { callee, args, .. } => {
            let arg = |i: usize| args.get(i).and_then(|a| expr_range(env, *a));
            match callee.as_str() {
                "normalize" | "sin" | "cos" | "tanh" => Some(Interval::UNIT),
                "abs" | "fabs" => {
                    let a = arg(0)?;
                    Interval::new(
                        if a.lo <= 0.0 && a.hi >= 0.0 {
                            0.0
                        } else {
                            a.lo.abs().min(a.hi.abs())
                        },
                        a.lo.abs().max(a.hi.abs()),
                    )
                }
                "clamp" => Some(arg(1)?.hull(arg(2)?)),
                "min" | "max" | "mix" | "fmin" | "fmax" => Some(arg(0)?.hull(arg(1)?)),
                "step" | "smoothstep" => Some(Interval::BOOL),
                _ => None,
            }
        }
        Expr::Assign { rhs, .. } => expr_range(env, *rhs),
        Expr::Comma { rhs, .. } => expr_range(env, *rhs),
        _ => None,
    };
    computed.or(by_format)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi).unwrap()
    }

    #[test]
    fn formats() {
        let f = |signed, size, exp| FixedFmt { signed, size, exp };
        // docs/language.md (Types): fixed<16,16> is a pure fraction in [0,1)
        assert_eq!(
            format_range(f(false, 16, 16)),
            iv(0.0, 1.0 - 2f64.powi(-16))
        );
        // signed fixed<15,0> holds [−2^15, 2^15 − 1]
        assert_eq!(format_range(f(true, 15, 0)), iv(-32768.0, 32767.0));
        // fixed<8,-4> steps by 16
        assert_eq!(format_range(f(false, 8, -4)), iv(0.0, 255.0 * 16.0));
        assert!(iv(0.0, 1.0).fits(f(true, 1, 0)));
        assert!(!iv(0.0, 2.0).fits(f(true, 1, 0)));
        assert_eq!(iv(-5.0, 300.0).saturate(f(false, 8, 0)), iv(0.0, 255.0));
    }

    #[test]
    fn arithmetic() {
        assert_eq!(iv(1.0, 2.0).plus(iv(-3.0, 4.0)), Some(iv(-2.0, 6.0)));
        assert_eq!(iv(1.0, 2.0).minus(iv(-3.0, 4.0)), Some(iv(-3.0, 5.0)));
        assert_eq!(iv(-1.0, 2.0).times(iv(-3.0, 4.0)), Some(iv(-6.0, 8.0)));
        assert_eq!(iv(1.0, 2.0).divided(iv(-1.0, 1.0)), None);
        assert_eq!(iv(1.0, 2.0).divided(iv(2.0, 4.0)), Some(iv(0.25, 1.0)));
        assert_eq!(iv(-1.0, 2.0).negated(), iv(-2.0, 1.0));
        assert_eq!(Interval::new(0.0, f64::INFINITY), None);
    }

    #[test]
    fn contraction_growth_is_log2_bits() {
        // a dot product of two unit 3-vectors: each product in [−1, 1], the sum of
        // three in [−3, 3]: ⌈log2 3⌉ = 2 more integer bits
        let p = Interval::UNIT.times(Interval::UNIT).unwrap();
        let s = p.sum_of(3).unwrap();
        assert_eq!(s, iv(-3.0, 3.0));
        let two_bits = FixedFmt {
            signed: true,
            size: 2,
            exp: 0,
        };
        let one_bit = FixedFmt {
            signed: true,
            size: 1,
            exp: 0,
        };
        assert!(s.fits(two_bits));
        assert!(!s.fits(one_bit));
        assert_eq!(crate::ty::ceil_log2(3), 2);
    }
}
