//! Expressions: the type and uniform/varying qualifier of each expression,
//! names, assignment targets, assignments, unary operators, indexing, inline
//! arrays, and whether a value fits its target.

use super::{BodyInference, VaryingControl};
use crate::diag::{Anchor, BodyDiag};
use crate::env::rc_param;
use crate::hir::{BinOp, Expr, ExprId, IncDec, LocalId, ShadingKind, UnaryOp};
use crate::literal::parse_number;
use crate::ty::{Base, FixedFmt, Qual, Ty};

impl BodyInference<'_> {
    pub(super) fn check_assignable(&mut self, at: ExprId, vt: &Ty, target: &Ty) {
        self.check_assignable_code(at, vt, target, "E0121", "the value");
    }

    pub(super) fn check_assignable_code(
        &mut self,
        at: ExprId,
        vt: &Ty,
        target: &Ty,
        code: &'static str,
        what: &str,
    ) {
        if vt.is_error() || target.is_error() {
            return;
        }
        if vt.base == Base::Void {
            self.diag(
                BodyDiag::error("E0128", Anchor::Expr(at), "a void value cannot be used")
                    .label("this has no value")
                    .help("call the function as a statement of its own"),
            );
            return;
        }
        if vt.base == Base::String {
            self.string_misuse(at);
            return;
        }
        if vt.dims != target.dims || !target.is_numeric() {
            self.diag(
                BodyDiag::error(code, Anchor::Expr(at), format!("mismatched types: expected {target}, found {vt}"))
                    .label(format!("{what} is {vt}"))
                    .help(if vt.dims.is_empty() && !target.dims.is_empty() {
                        "an array receives an array of the same shape: write an inline array `{…}`, or assign elements with an index".to_string()
                    } else {
                        "arrays are assigned whole only between equal shapes".to_string()
                    }),
            );
        }
    }

    pub(super) fn string_misuse(&mut self, at: ExprId) {
        self.diag(
            BodyDiag::error(
                "E0130",
                Anchor::Expr(at),
                "a string literal is only allowed as printf's first argument",
            )
            .label("string literal")
            .help("strings exist only as printf's format"),
        );
    }

    // ---- expressions ----

    pub(super) fn set_type(&mut self, e: ExprId, t: Ty, q: Qual) -> (Ty, Qual) {
        if let Some(slot) = self.expr_ty.get_mut(e.index()) {
            *slot = (t.clone(), q);
        }
        (t, q)
    }

    pub(super) fn expr_expect(&mut self, e: ExprId, expected: Option<&Ty>) -> (Ty, Qual) {
        let r = self.expr(e);
        if let Some(t) = expected {
            self.coerce_literal(e, t);
        }
        let t = self.expr_ty.get(e.index()).map_or(r.0, |x| x.0.clone());
        (t, r.1)
    }

    pub(super) fn expr(&mut self, e: ExprId) -> (Ty, Qual) {
        let body = self.body;
        let (t, q) = match body.expr(e).clone() {
            Expr::Missing => (Ty::ERROR, Qual::Uniform),
            Expr::Number(text) => {
                if parse_number(&text).is_none() {
                    self.diag(
                        BodyDiag::error(
                            "E0120",
                            Anchor::Expr(e),
                            format!("`{text}` is not a number this toolkit can represent"),
                        )
                        .help("write a decimal number within the range of a 32-bit float"),
                    );
                }
                (Ty::FLOAT, Qual::Uniform)
            }
            Expr::String(_) => (Ty::scalar(Base::String), Qual::Uniform),
            Expr::Local(l) => {
                if let Some(r) = self.read.get_mut(l.index()) {
                    *r = true;
                }
                self.check_rc_read(e, l);
                (
                    self.local_ty.get(l.index()).cloned().unwrap_or(Ty::ERROR),
                    self.local_qual
                        .get(l.index())
                        .copied()
                        .unwrap_or(Qual::Uniform),
                )
            }
            Expr::Global(name) => self.global(e, &name),
            Expr::Einstein(_) => (
                Ty::fixed(FixedFmt {
                    signed: true,
                    size: 31,
                    exp: 0,
                }),
                Qual::Uniform,
            ),
            Expr::Paren(i) => self.expr(i),
            Expr::Unary { op, expr } => self.unary(e, op, expr),
            Expr::IncDec {
                op,
                prefix: _,
                expr,
            } => {
                let (t, q) = self.lvalue(expr);
                if !t.is_error() && !t.is_numeric() {
                    self.diag(BodyDiag::error(
                        "E0120",
                        Anchor::Expr(e),
                        format!(
                            "`{}` needs a number, not {t}",
                            if op == IncDec::Inc { "++" } else { "--" }
                        ),
                    )
                    .help("increment and decrement apply to numbers; for arrays, add an array of the same shape"));
                }
                if let Some(root) = self.lvalue_root(expr) {
                    if let Some(r) = self.read.get_mut(root.index()) {
                        *r = true;
                    }
                    self.store(root, expr, q, None);
                }
                (t, q)
            }
            Expr::Binary { op, lhs, rhs } => self.binary(e, op, lhs, rhs),
            Expr::Assign { op, lhs, rhs } => self.assign(e, op, lhs, rhs),
            Expr::Comma { lhs, rhs } => {
                self.expr(lhs);
                self.expr(rhs)
            }
            Expr::Ternary { cond, then, els } => {
                let (ct, cq) = self.expr(cond);
                self.check_condition(cond, &ct, "`?:`");
                let pushed = if cq == Qual::Varying {
                    let from = self.varying_reason(cond);
                    self.control_stack.push(VaryingControl {
                        at: Anchor::Expr(cond),
                        what: "this `?:` condition is varying",
                        from,
                    });
                    true
                } else {
                    false
                };
                let (mut a, aq) = self.expr(then);
                let (mut b, bq) = self.expr(els);
                if pushed {
                    self.control_stack.pop();
                }
                if let (Base::Fixed(f), true) = (a.base, self.literal_of(els).is_some()) {
                    b = b.with_base(self.literal_next_to_fixed(els, f).unwrap_or(b.base));
                } else if let (Base::Fixed(f), true) = (b.base, self.literal_of(then).is_some()) {
                    a = a.with_base(self.literal_next_to_fixed(then, f).unwrap_or(a.base));
                }
                let t = if a.is_error() || b.is_error() {
                    Ty::ERROR
                } else if a.dims != b.dims {
                    self.diag(
                        BodyDiag::error(
                            "E0120",
                            Anchor::Expr(e),
                            format!("the branches of `?:` differ: {a} and {b}"),
                        )
                        .with(Anchor::Expr(then), format!("{a}"))
                        .with(Anchor::Expr(els), format!("{b}"))
                        .help("both branches of `?:` must have one shape"),
                    );
                    Ty::ERROR
                } else {
                    let base = match (a.base, b.base) {
                        (Base::Fixed(x), Base::Fixed(y)) => Base::Fixed(x.union(y)),
                        (Base::Float | Base::Fixed(_), Base::Float | Base::Fixed(_)) => Base::Float,
                        (x, y) if x == y => x,
                        _ => {
                            self.diag(
                                BodyDiag::error(
                                    "E0120",
                                    Anchor::Expr(e),
                                    format!("the branches of `?:` differ: {a} and {b}"),
                                )
                                .help("both branches of `?:` must be numbers"),
                            );
                            Base::Error
                        }
                    };
                    Ty::array(base, a.dims.clone())
                };
                (t, cq.join(aq).join(bq))
            }
            Expr::Cast { ty, expr } => {
                let (vt, vq) = self.expr(expr);
                match self.env.lower(&ty, &[]) {
                    Err(err) => {
                        self.type_error(Anchor::Expr(e), &err);
                        (Ty::ERROR, vq)
                    }
                    Ok(target) => {
                        if !vt.is_error()
                            && (!vt.is_numeric()
                                || !target.is_numeric()
                                || (vt.dims != target.dims && !target.dims.is_empty()))
                        {
                            self.diag(
                                BodyDiag::error("E0129", Anchor::Expr(e), format!("cannot cast {vt} to {target}"))
                                    .help("casts convert between float and fixed formats of the same shape"),
                            );
                            (Ty::ERROR, vq)
                        } else {
                            let t = Ty::array(target.base, vt.dims.clone());
                            (t, vq)
                        }
                    }
                }
            }
            Expr::Call {
                callee,
                args,
                shadowed_by,
            } => self.call(e, &callee, &args, shadowed_by),
            Expr::BadCall { callee, args } => {
                self.expr(callee);
                for a in args {
                    self.expr(a);
                }
                self.diag(
                    BodyDiag::error(
                        "E0308",
                        Anchor::Expr(callee),
                        "only functions can be called",
                    )
                    .label("this is not a function name")
                    .help("call a function by its name: `name(arguments)`"),
                );
                (Ty::ERROR, Qual::Uniform)
            }
            Expr::Index { base, index } => self.index(e, base, index),
            Expr::InlineArray(items) => self.inline_array(e, &items),
        };
        self.set_type(e, t, q)
    }

    pub(super) fn check_rc_read(&mut self, e: ExprId, l: LocalId) {
        let Some(local) = self.body.local(l) else {
            return;
        };
        if local.param.is_none() {
            return;
        }
        if self.sig.kind == Some(ShadingKind::Light)
            && local.name == "px_rc_l"
            && self.illuminate_depth == 0
        {
            self.diag(
                BodyDiag::error("E0408", Anchor::Expr(e), "`px_rc_l` is read outside `illuminate` and `solar`")
                    .label("the light direction is not known here")
                    .with(Anchor::LocalName(l), "declared here")
                    .help("in a light, the direction toward the surface point exists inside an `illuminate` or `solar` body"),
            );
            return;
        }
        if self.sig.kind != Some(ShadingKind::Surface) {
            return;
        }
        if (local.name == "px_rc_l" || local.name == "px_rc_cl") && self.illuminance_depth == 0 {
            let name = local.name.clone();
            self.diag(
                BodyDiag::error("E0408", Anchor::Expr(e), format!("`{name}` is read outside `illuminance`"))
                    .label("there is no current light here")
                    .with(Anchor::LocalName(l), "declared here")
                    .help("in a surface, the light direction and color exist only inside an `illuminance` body"),
            );
        }
    }

    pub(super) fn global(&mut self, e: ExprId, name: &str) -> (Ty, Qual) {
        if let Some(c) = self.env.consts.get(name) {
            return (c.ty.clone(), Qual::Uniform);
        }
        if self.env.functions.contains_key(name) {
            self.diag(
                BodyDiag::error(
                    "E0308",
                    Anchor::Expr(e),
                    format!("`{name}` is a function, not a value"),
                )
                .label("used as a value")
                .help(format!("call it: `{name}(…)`")),
            );
            return (Ty::ERROR, Qual::Uniform);
        }
        let mut d = BodyDiag::error(
            "E0101",
            Anchor::Expr(e),
            format!("cannot find `{name}` in this scope"),
        )
        .label("not declared");
        if self.env.typedefs.contains_key(name) {
            d = d.help(format!("`{name}` is a type (a typedef), not a value"));
        } else if rc_param(name).is_some() {
            d = d.help(format!("rendering-context values are parameters: declare `{name}` in the shading function's parameter list"));
        } else if let Some((close, what)) = self.closest_in_scope(name) {
            d = d
                .help(format!(
                    "did you mean `{close}`, {what} in scope? Otherwise declare `{name}` before use"
                ))
                .fix(Anchor::Expr(e), close);
        } else {
            d = d.help("declare it before use (locals, parameters and top-level uniform constants are values)");
        }
        self.diag(d);
        (Ty::ERROR, Qual::Uniform)
    }

    /// The name in scope that `name` is most likely a misspelling of, and what
    /// it is: the parameters and locals in scope (innermost first), then the
    /// top-level constants. Close means at most one edit (insertion, deletion,
    /// substitution, transposition, case aside) per three characters, and fewer
    /// edits than `name` has characters (`pfman_diag::suggest`).
    fn closest_in_scope(&self, name: &str) -> Option<(String, &'static str)> {
        let locals = self.in_scope.iter().rev().filter_map(|l| {
            let local = self.body.local(*l)?;
            let what = if local.param.is_some() {
                "a parameter"
            } else {
                "a variable"
            };
            Some((local.name.as_str(), what))
        });
        let consts = self.env.consts.keys().map(|c| (c.as_str(), "a constant"));
        closest_name(name, locals.chain(consts)).map(|(n, what)| (n.to_string(), what))
    }

    pub(super) fn lvalue_root(&self, e: ExprId) -> Option<LocalId> {
        match self.body.expr(e) {
            Expr::Local(l) => Some(*l),
            Expr::Index { base, .. } => self.lvalue_root(*base),
            Expr::Paren(i) => self.lvalue_root(*i),
            _ => None,
        }
    }

    /// Types an assignment target without counting its variable as read. The
    /// qualifier returned is that of the indices (a varying index stores per pixel).
    pub(super) fn lvalue(&mut self, e: ExprId) -> (Ty, Qual) {
        let body = self.body;
        match body.expr(e).clone() {
            Expr::Local(l) => {
                let t = self.local_ty.get(l.index()).cloned().unwrap_or(Ty::ERROR);
                let q = self
                    .local_qual
                    .get(l.index())
                    .copied()
                    .unwrap_or(Qual::Uniform);
                self.set_type(e, t.clone(), q);
                (t, Qual::Uniform)
            }
            Expr::Paren(i) => {
                let r = self.lvalue(i);
                let full = self
                    .expr_ty
                    .get(i.index())
                    .cloned()
                    .unwrap_or((Ty::ERROR, Qual::Uniform));
                self.set_type(e, full.0, full.1);
                r
            }
            Expr::Index { base, index } => {
                let (bt, iq0) = self.lvalue(base);
                let bq = self
                    .expr_ty
                    .get(base.index())
                    .map_or(Qual::Uniform, |x| x.1);
                let (it, iq) = self.expr(index);
                let t = self.index_type(e, &bt, index, &it);
                self.set_type(e, t.clone(), bq.join(iq));
                (t, iq0.join(iq))
            }
            _ => {
                let r = self.expr(e);
                if !r.0.is_error() {
                    self.diag(
                        BodyDiag::error(
                            "E0122",
                            Anchor::Expr(e),
                            "this expression cannot be assigned to",
                        )
                        .label("not a variable or an element of one")
                        .help("assign to a variable, a parameter, or an indexed element of one"),
                    );
                }
                (Ty::ERROR, Qual::Uniform)
            }
        }
    }

    pub(super) fn assign(
        &mut self,
        e: ExprId,
        op: Option<BinOp>,
        lhs: ExprId,
        rhs: ExprId,
    ) -> (Ty, Qual) {
        let (lt, idx_q) = self.lvalue(lhs);
        let root = self.lvalue_root(lhs);
        let lq = self.expr_ty.get(lhs.index()).map_or(Qual::Uniform, |x| x.1);
        let (vt, vq) = match op {
            None => self.expr_expect(rhs, Some(&lt)),
            Some(bop) => {
                if let Some(r) = root
                    && let Some(x) = self.read.get_mut(r.index())
                {
                    *x = true;
                }
                let (rt, rq) = self.expr(rhs);
                let rt = match (lt.base, self.literal_of(rhs).is_some()) {
                    (Base::Fixed(f), true) => {
                        rt.with_base(self.literal_next_to_fixed(rhs, f).unwrap_or(rt.base))
                    }
                    _ => rt,
                };
                let t = self.binary_type(e, bop, &lt, &rt, lhs, rhs);
                (t, rq.join(lq))
            }
        };
        if op.is_none() || !vt.is_error() {
            self.check_assignable(rhs, &vt, &lt);
        }
        let value_q = vq.join(idx_q);
        if let Some(r) = root {
            // the value's reason: the right side, or a varying index
            self.store(r, rhs, value_q, Some(rhs));
        }
        (lt, lq.join(value_q))
    }

    pub(super) fn unary(&mut self, e: ExprId, op: UnaryOp, inner: ExprId) -> (Ty, Qual) {
        let (t, q) = self.expr(inner);
        if t.is_error() {
            return (Ty::ERROR, q);
        }
        if !t.is_numeric() {
            let sym = match op {
                UnaryOp::Neg => "-",
                UnaryOp::Plus => "+",
                UnaryOp::Not => "!",
            };
            self.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(e),
                    format!("`{sym}` cannot be applied to {t}"),
                )
                .label(format!("this is {t}"))
                .help("unary operators apply to numbers (and `-` to arrays of numbers)"),
            );
            return (Ty::ERROR, q);
        }
        match op {
            UnaryOp::Plus => (t, q),
            UnaryOp::Neg => {
                let base = match t.base {
                    Base::Fixed(f) => Base::Fixed(f.negated()),
                    b => b,
                };
                (t.with_base(base), q)
            }
            UnaryOp::Not => {
                if t.is_array() {
                    self.diag(
                        BodyDiag::error(
                            "E0120",
                            Anchor::Expr(e),
                            format!("`!` needs a scalar, not {t}"),
                        )
                        .help("compare the arrays with `==` or `!=` to get one 0-or-1 value"),
                    );
                    return (Ty::ERROR, q);
                }
                (Ty::BOOL, q)
            }
        }
    }

    pub(super) fn index_type(&mut self, e: ExprId, bt: &Ty, index: ExprId, it: &Ty) -> Ty {
        if bt.is_error() {
            return Ty::ERROR;
        }
        if !it.is_error() && !it.is_numeric_scalar() {
            self.diag(
                BodyDiag::error(
                    "E0125",
                    Anchor::Expr(index),
                    format!("an index must be a number, not {it}"),
                )
                .label(format!("this is {it}"))
                .help("index with one number per dimension: `m[i][j]`"),
            );
        }
        let Some(elem) = bt.element() else {
            self.diag(
                BodyDiag::error("E0123", Anchor::Expr(e), format!("{bt} is not an array"))
                    .label("indexed here")
                    .help("only arrays can be indexed"),
            );
            return Ty::ERROR;
        };
        let extent = bt.dims.first().copied().unwrap_or(0);
        if let Some(value) = self.const_scalar(index) {
            let v = value.floor();
            if v < 0.0 || v >= f64::from(extent) {
                self.diag(
                    BodyDiag::error(
                        "E0124",
                        Anchor::Expr(index),
                        format!("index {value} is out of range for {bt}"),
                    )
                    .label(format!(
                        "valid indices are 0 to {}",
                        extent.saturating_sub(1)
                    ))
                    .help("a float index is floored; a constant index must name an element"),
                );
            }
        }
        elem
    }

    pub(super) fn index(&mut self, e: ExprId, base: ExprId, index: ExprId) -> (Ty, Qual) {
        let (bt, bq) = self.expr(base);
        let (it, iq) = self.expr(index);
        let t = self.index_type(e, &bt, index, &it);
        (t, bq.join(iq))
    }

    pub(super) fn inline_array(&mut self, e: ExprId, items: &[ExprId]) -> (Ty, Qual) {
        let mut q = Qual::Uniform;
        let mut tys = Vec::new();
        for it in items {
            let (t, iq) = self.expr(*it);
            q = q.join(iq);
            tys.push(t);
        }
        if tys.iter().any(Ty::is_error) {
            return (Ty::ERROR, q);
        }
        let Some(first) = tys.first().cloned() else {
            self.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(e),
                    "an inline array needs at least one element",
                )
                .help("write the elements between the braces: `{1, 0, 0}`"),
            );
            return (Ty::ERROR, q);
        };
        let all_lit = items.iter().all(|i| self.literals_of(*i).is_some());
        let mut base = first.base;
        for (t, it) in tys.iter().zip(items) {
            if t.dims != first.dims || !t.is_numeric() {
                self.diag(
                    BodyDiag::error(
                        "E0120",
                        Anchor::Expr(*it),
                        format!(
                            "the elements of an inline array must have one shape: {first} and {t}"
                        ),
                    )
                    .label(format!("this element is {t}"))
                    .help("every element of an inline array is a number, or an array of one shape"),
                );
                return (Ty::ERROR, q);
            }
            base = match (base, t.base) {
                (Base::Fixed(a), Base::Fixed(b)) => Base::Fixed(a.union(b)),
                _ => Base::Float,
            };
        }
        if all_lit {
            base = Base::Float;
        }
        let mut dims = vec![items.len() as u32];
        dims.extend(first.dims.iter().copied());
        (Ty::array(base, dims), q)
    }
}

/// The candidate `name` is most likely a misspelling of
/// ([`pfman_diag::suggest`]'s rule, see `closest_in_scope`); the first of
/// equally close ones.
fn closest_name<'a, T>(
    name: &str,
    candidates: impl Iterator<Item = (&'a str, T)>,
) -> Option<(&'a str, T)> {
    pfman_diag::suggest::close_by(name, candidates, |(c, _)| c)
        .into_iter()
        .next()
}

#[cfg(test)]
mod tests {
    use super::closest_name;

    fn closest<'a>(name: &str, names: &[&'a str]) -> Option<&'a str> {
        closest_name(name, names.iter().map(|n| (*n, ()))).map(|(n, ())| n)
    }

    #[test]
    fn a_misspelling_finds_the_name_it_is_close_to() {
        assert_eq!(closest("Kdd", &["Ks", "Kd", "roughness"]), Some("Kd"));
        // a missing letter, and a transposition, are one edit each
        assert_eq!(closest("rougness", &["Kd", "roughness"]), Some("roughness"));
        assert_eq!(closest("dK", &["Kd"]), Some("Kd"));
        // the first of equally close names (innermost scope first)
        assert_eq!(closest("ab", &["xb", "ax"]), Some("xb"));
    }

    #[test]
    fn names_that_are_not_close_find_nothing() {
        // one letter differs in every letter
        assert_eq!(closest("y", &["x"]), None);
        assert_eq!(closest("Kdd", &["Ks", "roughness"]), None);
        assert_eq!(closest("abcdef", &["abxyzf"]), None);
        assert_eq!(closest("x", &[""]), None);
        assert_eq!(closest("nothere", &[]), None);
    }
}
