//! Element operations: arithmetic, comparison, select, remainder, truncation and
//! shifts on single elements, folded on the host with the machine's rounding when
//! both operands are constants, else emitted with the operands converted and
//! aligned as the machine needs; the cross product built on them.

use pfman_sim::{BinOp, CmpOp, CvtMode, FixedFmt, Instr, Operand, ShiftAmount, ShiftOp, UnOp};

use super::Emitter;
use crate::value::{Base, Elem, Value, float_fmt, operand, quantize};

impl<'u> Emitter<'u> {
    /// Aligns a fixed operand to exponent `exp` (exact, widening up to 64 bits).
    pub(super) fn align(&mut self, e: Elem, b: Base, exp: i32) -> (Elem, Base) {
        match b {
            Base::Fixed(f) if f.exp < exp => {
                let grow = (exp - f.exp) as u32;
                let max = if f.signed { 63 } else { 64 };
                let nf = FixedFmt::new(f.signed, (f.size + grow).min(max), exp);
                let nb = Base::Fixed(nf);
                (self.conv(e, b, nb), nb)
            }
            _ => (e, b),
        }
    }

    /// `x op y` into base `rb` (operands converted as the machine needs). Does not
    /// consume its operands.
    pub(crate) fn arith(
        &mut self,
        op: BinOp,
        x: Elem,
        xb: Base,
        y: Elem,
        yb: Base,
        rb: Base,
    ) -> Elem {
        if let (Elem::K(a), Elem::K(b)) = (x, y) {
            return Elem::K(host_arith(op, a, xb, b, yb, rb));
        }
        let (x2, xb2, y2, yb2) = match rb {
            Base::Float => (
                self.conv(x, xb, Base::Float),
                Base::Float,
                self.conv(y, yb, Base::Float),
                Base::Float,
            ),
            Base::Fixed(_) => {
                let xb0 = if xb == Base::Float { rb } else { xb };
                let yb0 = if yb == Base::Float { rb } else { yb };
                let x1 = self.conv(x, xb, xb0);
                let y1 = self.conv(y, yb, yb0);
                match op {
                    BinOp::Add | BinOp::Sub | BinOp::Rem | BinOp::Min | BinOp::Max => {
                        let ex = exp_of(xb0).max(exp_of(yb0));
                        let (x2, xb2) = self.align(x1, xb0, ex);
                        let (y2, yb2) = self.align(y1, yb0, ex);
                        if x2 != x1 {
                            self.drop_conv(x1, x);
                        }
                        if y2 != y1 {
                            self.drop_conv(y1, y);
                        }
                        (x2, xb2, y2, yb2)
                    }
                    BinOp::And | BinOp::Or | BinOp::Xor => {
                        let x2 = self.conv(x1, xb0, rb);
                        let y2 = self.conv(y1, yb0, rb);
                        if x2 != x1 {
                            self.drop_conv(x1, x);
                        }
                        if y2 != y1 {
                            self.drop_conv(y1, y);
                        }
                        (x2, rb, y2, rb)
                    }
                    _ => (x1, xb0, y1, yb0),
                }
            }
        };
        let d = self.temp(rb);
        // an immediate takes its own format; fixed div needs k in range
        let a = operand(x2, xb2);
        let b = operand(y2, yb2);
        self.emit(Instr::Bin { op, d, a, b });
        self.drop_conv(x2, x);
        self.drop_conv(y2, y);
        Elem::F(d)
    }

    pub(crate) fn neg(&mut self, x: Elem, xb: Base, rb: Base) -> Elem {
        if let Elem::K(a) = x {
            return Elem::K(quantize(-a, rb));
        }
        let x2 = self.conv(x, xb, if rb == Base::Float { Base::Float } else { xb });
        let d = self.temp(rb);
        self.emit(Instr::Un {
            op: UnOp::Neg,
            d,
            a: operand(x2, if rb == Base::Float { Base::Float } else { xb }),
        });
        self.drop_conv(x2, x);
        Elem::F(d)
    }

    pub(crate) fn un(&mut self, op: UnOp, x: Elem, b: Base) -> Elem {
        if let Elem::K(a) = x {
            let r = match op {
                UnOp::Neg => -a,
                UnOp::Abs => a.abs(),
                UnOp::Sqrt => {
                    if b == Base::Float {
                        quantize(quantize(a, b).sqrt(), b)
                    } else if a < 0.0 {
                        0.0
                    } else {
                        a.sqrt()
                    }
                }
                UnOp::Floor => a.floor(),
                UnOp::Not => a,
            };
            return Elem::K(quantize(r, b));
        }
        let d = self.temp(b);
        self.emit(Instr::Un {
            op,
            d,
            a: operand(x, b),
        });
        Elem::F(d)
    }

    pub(crate) fn cmp_elem(&mut self, op: CmpOp, x: Elem, xb: Base, y: Elem, yb: Base) -> Elem {
        if let (Elem::K(a), Elem::K(b)) = (x, y) {
            let (a, b) = if xb == Base::Float || yb == Base::Float {
                (quantize(a, Base::Float), quantize(b, Base::Float))
            } else {
                (a, b)
            };
            let r = match op {
                CmpOp::Eq => a == b,
                CmpOp::Ne => a != b,
                CmpOp::Lt => a < b,
                CmpOp::Le => a <= b,
                CmpOp::Gt => a > b,
                CmpOp::Ge => a >= b,
            };
            return Elem::K(if r { 1.0 } else { 0.0 });
        }
        let (x2, xb2, y2, yb2) = if xb == Base::Float || yb == Base::Float {
            (
                self.conv(x, xb, Base::Float),
                Base::Float,
                self.conv(y, yb, Base::Float),
                Base::Float,
            )
        } else {
            let ex = exp_of(xb).max(exp_of(yb));
            let (x2, xb2) = self.align(x, xb, ex);
            let (y2, yb2) = self.align(y, yb, ex);
            // a constant takes the field's format when it is representable
            let yb2 = if let (Elem::K(v), Elem::F(_)) = (y2, x2) {
                if quantize(v, xb2) == v { xb2 } else { yb2 }
            } else {
                yb2
            };
            let xb2 = if let (Elem::K(v), Elem::F(_)) = (x2, y2) {
                if quantize(v, yb2) == v { yb2 } else { xb2 }
            } else {
                xb2
            };
            (x2, xb2, y2, yb2)
        };
        let d = self.temp(Base::BOOL);
        self.emit(Instr::Cmp {
            op,
            d,
            a: operand(x2, xb2),
            b: operand(y2, yb2),
        });
        self.drop_conv(x2, x);
        self.drop_conv(y2, y);
        Elem::F(d)
    }

    /// `c ? x : y` into `rb`.
    pub(crate) fn sel(&mut self, c: Elem, x: Elem, xb: Base, y: Elem, yb: Base, rb: Base) -> Elem {
        if let Elem::K(k) = c {
            let (v, vb) = if k != 0.0 { (x, xb) } else { (y, yb) };
            return match v {
                Elem::K(a) => Elem::K(quantize(a, rb)),
                Elem::F(_) => {
                    let r = self.conv(v, vb, rb);
                    if r == v {
                        Elem::F(self.copy_elem(v, rb))
                    } else {
                        r
                    }
                }
            };
        }
        let (x2, xb2, y2, yb2) = if rb == Base::Float {
            (self.conv(x, xb, rb), rb, self.conv(y, yb, rb), rb)
        } else {
            let ex = exp_of(xb).max(exp_of(yb));
            let (x2, xb2) = self.align(x, xb, ex);
            let (y2, yb2) = self.align(y, yb, ex);
            (x2, xb2, y2, yb2)
        };
        let d = self.temp(rb);
        self.emit(Instr::Sel {
            d,
            c: operand(c, Base::BOOL),
            a: operand(x2, xb2),
            b: operand(y2, yb2),
        });
        self.drop_conv(x2, x);
        self.drop_conv(y2, y);
        Elem::F(d)
    }

    pub(super) fn rem(&mut self, x: Elem, xb: Base, y: Elem, yb: Base, rb: Base) -> Elem {
        if rb == Base::Float {
            // C's fmod: x - y * trunc(x / y)
            let q = self.arith(BinOp::Div, x, xb, y, yb, Base::Float);
            let t = self.trunc(q);
            self.release_elem(q);
            let p = self.arith(BinOp::Mul, y, yb, t, Base::Float, Base::Float);
            self.release_elem(t);
            let r = self.arith(BinOp::Sub, x, xb, p, Base::Float, Base::Float);
            self.release_elem(p);
            r
        } else {
            self.arith(BinOp::Rem, x, xb, y, yb, rb)
        }
    }

    /// Truncation toward zero of a float.
    pub(crate) fn trunc(&mut self, q: Elem) -> Elem {
        let a = self.un(UnOp::Abs, q, Base::Float);
        let fl = self.un(UnOp::Floor, a, Base::Float);
        self.release_elem(a);
        let neg = self.cmp_elem(CmpOp::Lt, q, Base::Float, Elem::K(0.0), Base::Float);
        let nf = self.neg(fl, Base::Float, Base::Float);
        let r = self.sel(neg, nf, Base::Float, fl, Base::Float, Base::Float);
        self.release_elem(nf);
        self.release_elem(fl);
        self.release_elem(neg);
        r
    }

    pub(super) fn shift(
        &mut self,
        op: ShiftOp,
        x: Elem,
        xb: Base,
        y: Elem,
        yb: Base,
        rb: Base,
    ) -> Elem {
        let Elem::K(k) = y else {
            return self.varying_shift(op, x, xb, y, yb, rb);
        };
        let k = k.max(0.0) as u32;
        if let Elem::K(a) = x {
            let Base::Fixed(f) = xb else {
                return Elem::K(a);
            };
            let s = (a * 2f64.powi(f.exp)).round() as i128;
            let w = f.width();
            let mask: i128 = if w >= 64 {
                (1i128 << 64) - 1
            } else {
                (1i128 << w) - 1
            };
            let r = match op {
                ShiftOp::Shl => {
                    let v = if k >= w { 0 } else { (s << k) & mask };
                    // reinterpret in the signedness
                    if f.signed && w < 128 && v >> (w - 1) & 1 == 1 {
                        v - (1i128 << w)
                    } else {
                        v
                    }
                }
                ShiftOp::Shr => {
                    if k >= w {
                        if s < 0 { -1 } else { 0 }
                    } else {
                        s >> k
                    }
                }
            };
            return Elem::K(quantize(r as f64 / 2f64.powi(f.exp), rb));
        }
        let x2 = self.conv(x, xb, rb);
        let d = self.temp(rb);
        self.emit(Instr::Shift {
            op,
            d,
            a: operand(x2, rb),
            amount: ShiftAmount::Imm(k),
        });
        self.drop_conv(x2, x);
        Elem::F(d)
    }

    /// `x << y` / `x >> y` with a per-pixel amount: the amount floored, held at
    /// 0 below and at 127 above (every amount past the width acts alike) in a
    /// `u.fixed<7,0>` field, then the machine's shift by a field (a sequence of
    /// conditional shifts by 1, 2, 4, … 64, as its cost says).
    pub(super) fn varying_shift(
        &mut self,
        op: ShiftOp,
        x: Elem,
        xb: Base,
        y: Elem,
        yb: Base,
        rb: Base,
    ) -> Elem {
        let amount_fmt = Base::Fixed(FixedFmt::u(SHIFT_AMOUNT_BITS, 0));
        let floored = match yb {
            Base::Float => self.un(UnOp::Floor, y, Base::Float),
            Base::Fixed(f) if f.exp > 0 => {
                let int = FixedFmt::new(
                    f.signed,
                    (f.size as i64 - i64::from(f.exp)).clamp(1, 63) as u32,
                    0,
                );
                let d = self.temp(Base::Fixed(int));
                self.emit(Instr::Cvt {
                    d,
                    a: operand(y, yb),
                    mode: CvtMode::Wrap,
                });
                Elem::F(d)
            }
            Base::Fixed(_) => y,
        };
        let fb = match yb {
            Base::Fixed(f) if f.exp > 0 => Base::Fixed(FixedFmt::new(
                f.signed,
                (f.size as i64 - i64::from(f.exp)).clamp(1, 63) as u32,
                0,
            )),
            other => other,
        };
        // rounding an integer into u.fixed<7,0> saturates: negative → 0, ≥ 128 → 127
        let amount = self.conv(floored, fb, amount_fmt);
        if floored != y {
            self.drop_conv(floored, amount);
        }
        let amount_field = self.materialize(amount, amount_fmt);
        let x1 = self.conv(x, xb, rb);
        let x2 = self.materialize(x1, rb);
        let d = self.temp(rb);
        self.emit(Instr::Shift {
            op,
            d,
            a: Operand::Field(x2),
            amount: ShiftAmount::Field(amount_field),
        });
        self.drop_conv(Elem::F(x2), x);
        if Elem::F(amount_field) != y {
            self.release_elem(Elem::F(amount_field));
        }
        Elem::F(d)
    }

    pub(crate) fn cross(&mut self, a: &Value, b: &Value, rb: Base) -> Value {
        let idx = [(1, 2), (2, 0), (0, 1)];
        let mut elems = Vec::new();
        for (i, j) in idx {
            let p = self.arith(
                BinOp::Mul,
                a.elems.get(i).copied().unwrap_or(Elem::K(0.0)),
                a.base,
                b.elems.get(j).copied().unwrap_or(Elem::K(0.0)),
                b.base,
                rb,
            );
            let q = self.arith(
                BinOp::Mul,
                a.elems.get(j).copied().unwrap_or(Elem::K(0.0)),
                a.base,
                b.elems.get(i).copied().unwrap_or(Elem::K(0.0)),
                b.base,
                rb,
            );
            let r = self.arith(BinOp::Sub, p, rb, q, rb, rb);
            self.release_elem(p);
            self.release_elem(q);
            elems.push(r);
        }
        Value {
            base: rb,
            dims: vec![3],
            elems,
        }
    }
}

/// Bits of a per-pixel shift amount (`u.fixed<7,0>`: 0–127, past every width).
pub(super) const SHIFT_AMOUNT_BITS: u32 = 7;

pub(super) fn exp_of(b: Base) -> i32 {
    match b {
        Base::Fixed(f) => f.exp,
        Base::Float => 0,
    }
}

/// Host arithmetic with the machine's rounding.
pub(crate) fn host_arith(op: BinOp, a: f64, ab: Base, b: f64, bb: Base, rb: Base) -> f64 {
    if rb == Base::Float && float_fmt() != pfman_sim::FloatFmt::SINGLE {
        // a narrower float: the f64 result of two values of at most 24 bits,
        // rounded once more, is the correctly rounded one (53 ≥ 2·24 + 2)
        let (x, y) = (quantize(a, ab), quantize(b, bb));
        let r = match op {
            BinOp::Add => x + y,
            BinOp::Sub => x - y,
            BinOp::Mul => x * y,
            BinOp::Div => x / y,
            BinOp::Rem => x % y,
            BinOp::Min if x.is_nan() => y,
            BinOp::Min if y.is_nan() => x,
            BinOp::Min => x.min(y),
            BinOp::Max if x.is_nan() => y,
            BinOp::Max if y.is_nan() => x,
            BinOp::Max => x.max(y),
            BinOp::And | BinOp::Or | BinOp::Xor => x,
        };
        return quantize(r, rb);
    }
    if rb == Base::Float {
        let (x, y) = (quantize(a, ab) as f32, quantize(b, bb) as f32);
        let r = match op {
            BinOp::Add => x + y,
            BinOp::Sub => x - y,
            BinOp::Mul => x * y,
            BinOp::Div => x / y,
            BinOp::Rem => x % y,
            BinOp::Min => {
                if x.is_nan() {
                    y
                } else if y.is_nan() {
                    x
                } else {
                    x.min(y)
                }
            }
            BinOp::Max => {
                if x.is_nan() {
                    y
                } else if y.is_nan() {
                    x
                } else {
                    x.max(y)
                }
            }
            BinOp::And | BinOp::Or | BinOp::Xor => x,
        };
        return f64::from(r);
    }
    let r = match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => {
            if b == 0.0 {
                if a > 0.0 {
                    f64::INFINITY
                } else if a < 0.0 {
                    f64::NEG_INFINITY
                } else {
                    0.0
                }
            } else {
                a / b
            }
        }
        BinOp::Rem => {
            if b == 0.0 {
                a
            } else {
                a % b
            }
        }
        BinOp::Min => a.min(b),
        BinOp::Max => a.max(b),
        BinOp::And | BinOp::Or | BinOp::Xor => {
            let Base::Fixed(f) = rb else { return a };
            let s =
                |v: f64| ((v * 2f64.powi(f.exp)).round() as i128) & (((1i128) << f.width()) - 1);
            let (x, y) = (s(a), s(b));
            let r = match op {
                BinOp::And => x & y,
                BinOp::Or => x | y,
                _ => x ^ y,
            };
            let r = if f.signed && (r >> (f.width() - 1)) & 1 == 1 {
                r - (1i128 << f.width())
            } else {
                r
            };
            r as f64 / 2f64.powi(f.exp)
        }
    };
    let r = if r.is_infinite() {
        if r > 0.0 { 1e300 } else { -1e300 }
    } else {
        r
    };
    quantize(r, rb)
}
