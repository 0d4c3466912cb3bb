//! Binary operators on numbers and arrays: arithmetic and its fixed formats,
//! contraction (`*` between arrays), `/` by a matrix (the inverse), `^` (cross
//! and wedge products, xor), shifts and comparisons.

use super::{BodyInference, OpInfo};
use crate::consteval::{InverseError, fold_inverse};
use crate::diag::{Anchor, BodyDiag};
use crate::hir::{BinOp, ExprId};
use crate::ty::{ArithOp, Base, Qual, Ty, arith_base, contraction_dims};

impl BodyInference<'_> {
    pub(super) fn binary(&mut self, e: ExprId, op: BinOp, lhs: ExprId, rhs: ExprId) -> (Ty, Qual) {
        let (mut lt, lq) = self.expr(lhs);
        let (mut rt, rq) = self.expr(rhs);
        let l_lit = self.literal_of(lhs).is_some();
        let r_lit = self.literal_of(rhs).is_some();
        // a literal next to a fixed operand takes a fixed format
        if !matches!(op, BinOp::Shl | BinOp::Shr) {
            if let (Base::Fixed(f), true, false) = (lt.base, r_lit, l_lit) {
                rt = rt.with_base(self.literal_next_to_fixed(rhs, f).unwrap_or(rt.base));
            } else if let (Base::Fixed(f), true, false) = (rt.base, l_lit, r_lit) {
                lt = lt.with_base(self.literal_next_to_fixed(lhs, f).unwrap_or(lt.base));
            }
        }
        let t = self.binary_type(e, op, &lt, &rt, lhs, rhs);
        (t, lq.join(rq))
    }

    pub(super) fn binary_type(
        &mut self,
        e: ExprId,
        op: BinOp,
        lt: &Ty,
        rt: &Ty,
        lhs: ExprId,
        rhs: ExprId,
    ) -> Ty {
        if lt.is_error() || rt.is_error() {
            return Ty::ERROR;
        }
        let sym = op.as_str();
        for (t, side) in [(lt, lhs), (rt, rhs)] {
            if t.base == Base::String {
                self.string_misuse(side);
                return Ty::ERROR;
            }
            if t.base == Base::Void {
                self.diag(
                    BodyDiag::error("E0128", Anchor::Expr(side), "a void value cannot be used")
                        .label("this has no value")
                        .help("call the function as a statement of its own"),
                );
                return Ty::ERROR;
            }
        }
        let mismatch = |this: &mut Self, why: String| {
            this.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(e),
                    format!("`{sym}` cannot combine {lt} and {rt}"),
                )
                .label(why)
                .with(Anchor::Expr(lhs), format!("{lt}"))
                .with(Anchor::Expr(rhs), format!("{rt}"))
                .help("see docs/language.md, R-TY-6, for the operators on numbers and arrays"),
            );
            Ty::ERROR
        };
        let arith = |op: BinOp| match op {
            BinOp::Add => ArithOp::Add,
            BinOp::Sub => ArithOp::Sub,
            BinOp::Mul => ArithOp::Mul,
            BinOp::Div => ArithOp::Div,
            _ => ArithOp::Rem,
        };
        match op {
            BinOp::Add | BinOp::Sub => {
                if lt.dims != rt.dims {
                    return mismatch(
                        self,
                        if lt.dims.is_empty() || rt.dims.is_empty() {
                            format!(
                                "`{sym}` between a scalar and an array is not defined: arrays add elementwise with arrays of the same shape"
                            )
                        } else {
                            "arrays add and subtract elementwise only when their shapes are equal"
                                .into()
                        },
                    );
                }
                Ty::array(arith_base(arith(op), lt.base, rt.base), lt.dims.clone())
            }
            BinOp::Mul => {
                if lt.dims.is_empty() || rt.dims.is_empty() {
                    let dims = if lt.dims.is_empty() {
                        rt.dims.clone()
                    } else {
                        lt.dims.clone()
                    };
                    return Ty::array(arith_base(ArithOp::Mul, lt.base, rt.base), dims);
                }
                match contraction_dims(&lt.dims, &rt.dims) {
                    Some((dims, _)) if let Err(err) = crate::env::check_array_size(&dims) => {
                        // a[n][1] * b[1][m] has n * m elements
                        self.type_error(Anchor::Expr(e), &err);
                        Ty::ERROR
                    }
                    Some((dims, n)) => {
                        let base = match arith_base(ArithOp::Mul, lt.base, rt.base) {
                            Base::Fixed(f) => Base::Fixed(f.sum_of(u64::from(n))),
                            b => b,
                        };
                        let t = Ty::array(base, dims);
                        self.ops.insert(
                            e,
                            OpInfo::Contraction {
                                n,
                                result: t.clone(),
                            },
                        );
                        t
                    }
                    None => {
                        self.diag(
                            BodyDiag::error(
                                "E0127",
                                Anchor::Expr(e),
                                format!("`*` contracts the last index of {lt} with the first of {rt}, but their extents differ"),
                            )
                            .with(Anchor::Expr(lhs), format!("last extent {}", lt.dims.last().copied().unwrap_or(0)))
                            .with(Anchor::Expr(rhs), format!("first extent {}", rt.dims.first().copied().unwrap_or(0)))
                            .help("for a componentwise product use Einstein notation: `c[$1] = a[$1] * b[$1];`"),
                        );
                        Ty::ERROR
                    }
                }
            }
            BinOp::Div => {
                if !rt.dims.is_empty() {
                    return self.divide_by_matrix(e, lt, rt, lhs, rhs);
                }
                Ty::array(arith_base(ArithOp::Div, lt.base, rt.base), lt.dims.clone())
            }
            BinOp::Rem => {
                if lt.is_array() || rt.is_array() {
                    return mismatch(self, "`%` works on scalars".into());
                }
                Ty::scalar(arith_base(ArithOp::Rem, lt.base, rt.base))
            }
            BinOp::BitAnd | BinOp::BitOr | BinOp::Caret => {
                if op == BinOp::Caret && (lt.is_array() || rt.is_array()) {
                    return self.caret_arrays(e, lt, rt, lhs, rhs);
                }
                match (lt.base, rt.base) {
                    (Base::Fixed(a), Base::Fixed(b)) if a == b && lt.dims == rt.dims => {
                        if op == BinOp::Caret {
                            self.ops.insert(e, OpInfo::Xor { result: lt.clone() });
                        }
                        lt.clone()
                    }
                    // an automatic operand takes the other's format (R-AUTO-3)
                    (Base::Fixed(a), Base::Fixed(b))
                        if (a.is_auto() || b.is_auto()) && lt.dims == rt.dims =>
                    {
                        let t = if a.is_auto() { rt.clone() } else { lt.clone() };
                        if op == BinOp::Caret {
                            self.ops.insert(e, OpInfo::Xor { result: t.clone() });
                        }
                        t
                    }
                    _ => {
                        let d = BodyDiag::error(
                            "E0126",
                            Anchor::Expr(e),
                            format!(
                                "`{sym}` needs two operands of one fixed format, not {lt} and {rt}"
                            ),
                        )
                        .with(Anchor::Expr(lhs), format!("{lt}"))
                        .with(Anchor::Expr(rhs), format!("{rt}"))
                        .help("cast one operand to the other's format: `(fixed<16, 8>) x`");
                        self.diag(d);
                        Ty::ERROR
                    }
                }
            }
            BinOp::Shl | BinOp::Shr => {
                let amount_ok = rt.is_numeric_scalar()
                    && (matches!(rt.base, Base::Fixed(_))
                        || self
                            .literal_of(rhs)
                            .and_then(|l| l.exact)
                            .and_then(|d| d.as_integer())
                            .is_some());
                match lt.base {
                    Base::Fixed(_) if amount_ok => lt.clone(),
                    _ => mismatch(self, "shifts take a fixed value and a fixed (integer) amount, and keep the value's format".into()),
                }
            }
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::And | BinOp::Or => {
                if lt.is_array() || rt.is_array() {
                    return mismatch(
                        self,
                        format!(
                            "`{sym}` compares scalars (only `==` and `!=` compare whole arrays)"
                        ),
                    );
                }
                Ty::BOOL
            }
            BinOp::Eq | BinOp::Ne => {
                if lt.dims != rt.dims {
                    return mismatch(self, "`==` and `!=` compare arrays of equal shape".into());
                }
                Ty::BOOL
            }
        }
    }

    /// `s / m` (the inverse of `m`, scaled) and `b / m` (`b * (1 / m)`).
    pub(super) fn divide_by_matrix(
        &mut self,
        e: ExprId,
        lt: &Ty,
        rt: &Ty,
        lhs: ExprId,
        rhs: ExprId,
    ) -> Ty {
        let n = match rt.dims.as_slice() {
            [a, b] if a == b => *a,
            _ => {
                let what = if rt.dims.len() == 2 {
                    "it is not square"
                } else {
                    "only a matrix (a two-dimensional array) has an inverse"
                };
                self.diag(
                    BodyDiag::error("E0501", Anchor::Expr(rhs), format!("cannot invert {rt}: {what}"))
                        .label(format!("this is {rt}"))
                        .with(Anchor::Expr(e), "`/` by an array multiplies by its inverse")
                        .help("`1 / m` inverts a square matrix `float[n][n]`; to divide elementwise write Einstein notation: `c[$1] = a[$1] / b[$1];`"),
                );
                return Ty::ERROR;
            }
        };
        // the inverse is computed in float
        let inv = Ty::array(Base::Float, vec![n, n]);
        let folded = match self.const_array(rhs).map(|m| fold_inverse(&m)) {
            Some(Ok(v)) => Some(v),
            Some(Err(InverseError::Singular)) => {
                self.diag(
                    BodyDiag::error("E0505", Anchor::Expr(rhs), format!("this constant {rt} is singular (or too nearly so to invert in float): it has no inverse"))
                        .label("its rows are linearly dependent, or nearly")
                        .help("with each row divided by its largest magnitude, a pivot below 2^-20 leaves no inverse worth computing in binary32 (docs/builtins.md): fix the constant, or do not divide by it"),
                );
                return Ty::ERROR;
            }
            _ => None,
        };
        if lt.dims.is_empty() {
            self.ops.insert(
                e,
                OpInfo::Inverse {
                    of: rt.clone(),
                    folded,
                },
            );
            return inv;
        }
        match contraction_dims(&lt.dims, &inv.dims) {
            Some((dims, _)) => {
                let t = Ty::array(Base::Float, dims);
                self.ops.insert(
                    e,
                    OpInfo::DivideByMatrix {
                        of: rt.clone(),
                        result: t.clone(),
                        folded,
                    },
                );
                t
            }
            None => {
                self.diag(
                    BodyDiag::error(
                        "E0127",
                        Anchor::Expr(e),
                        format!("`b / m` is `b * (1 / m)`: it contracts the last index of {lt} with the inverse of {rt}, but their extents differ"),
                    )
                    .with(Anchor::Expr(lhs), format!("last extent {}", lt.dims.last().copied().unwrap_or(0)))
                    .with(Anchor::Expr(rhs), format!("{n} rows"))
                    .help("the left operand's last extent must equal the matrix's size"),
                );
                Ty::ERROR
            }
        }
    }

    /// `^` with an array operand: the cross product of 3-vectors, the wedge
    /// product of other vectors of one length.
    pub(super) fn caret_arrays(
        &mut self,
        e: ExprId,
        lt: &Ty,
        rt: &Ty,
        lhs: ExprId,
        rhs: ExprId,
    ) -> Ty {
        let prod = |a: Base, b: Base| match (a, b) {
            (Base::Fixed(x), Base::Fixed(y)) => Base::Fixed(x.product(y).sum(x.product(y), true)),
            _ => Base::Float,
        };
        match (lt.dims.as_slice(), rt.dims.as_slice()) {
            ([3], [3]) => {
                let t = Ty::array(prod(lt.base, rt.base), vec![3]);
                self.ops.insert(e, OpInfo::Cross { result: t.clone() });
                t
            }
            ([a], [b]) if a == b => {
                let t = Ty::array(prod(lt.base, rt.base), vec![*a, *a]);
                self.ops.insert(
                    e,
                    OpInfo::Wedge {
                        n: *a,
                        result: t.clone(),
                    },
                );
                t
            }
            _ => {
                let why = if lt.dims.len() == 1 && rt.dims.len() == 1 {
                    "the vectors' lengths differ".to_string()
                } else if lt.dims.is_empty() || rt.dims.is_empty() {
                    "`^` of a scalar and an array is not defined".to_string()
                } else {
                    "the wedge product is defined for vectors (one-dimensional arrays) only"
                        .to_string()
                };
                self.diag(
                    BodyDiag::error("E0508", Anchor::Expr(e), format!("`^` cannot combine {lt} and {rt}: {why}"))
                        .with(Anchor::Expr(lhs), format!("{lt}"))
                        .with(Anchor::Expr(rhs), format!("{rt}"))
                        .help("`^` is the cross product of two 3-vectors, the wedge product of two n-vectors (an n×n matrix), or the xor of two fixed values of one format"),
                );
                Ty::ERROR
            }
        }
    }
}
