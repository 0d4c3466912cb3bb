//! The built-in library (docs/builtins.md), written once over element operations:
//! with constant arguments every step folds on the host in binary32, with varying
//! ones it emits the same steps as instructions, so uniform and varying results
//! agree bit for bit.

use pfman_hir::hir::ExprId;
use pfman_hir::ty::Qual;
use pfman_sim::{
    BinOp, CmpOp, CvtMode, Field, FixedFmt, Imm, Instr, Operand, ShiftAmount, ShiftOp, UnOp,
};

use crate::E_UNSUPPORTED;
use crate::emit::{EmitResult, Emitter, LightCall, narrow_now};
use crate::value::{Base, Elem, Value};

const F: Base = Base::Float;
/// ln 2 in a part of 16 significant bits (e · part is exact for |e| < 2^8)
/// and the binary32 nearest the rest.
const LN2_HI: f64 = 0.693_145_751_953_125;
const LN2_LO: f64 = 1.428_606_820_286_226_8e-6;
/// The largest binary32 below ln(f32::MAX): `exp` saturates there.
const EXP_MAX: f64 = 88.722_831_726_074_22;
const PI: f64 = std::f32::consts::PI as f64;
const HALF_PI: f64 = std::f32::consts::FRAC_PI_2 as f64;

/// A matrix with a pivot below this (2^-20), after its rows are equilibrated and
/// with partial pivoting, counts as singular (docs/builtins.md): the language's
/// rule, as the semantic model folds constants with it.
pub(crate) use pfman_hir::consteval::INVERSE_TOLERANCE;

/// The constants and the host model of sin and cos (docs/numerics.md): the
/// semantic model folds constants with the same steps.
use pfman_hir::trig;

fn k(v: f64) -> Elem {
    Elem::K(f64::from(v as f32))
}

impl Emitter<'_> {
    // float helpers; every temporary they make is freed by `builtin` at the end
    fn keep(&mut self, e: Elem, scr: &mut Vec<Elem>) -> Elem {
        scr.push(e);
        e
    }
    fn fb(&mut self, op: BinOp, a: Elem, b: Elem, s: &mut Vec<Elem>) -> Elem {
        let r = self.arith(op, a, F, b, F, F);
        self.keep(r, s)
    }
    fn fu(&mut self, op: UnOp, a: Elem, s: &mut Vec<Elem>) -> Elem {
        let r = self.un(op, a, F);
        self.keep(r, s)
    }
    fn fc(&mut self, op: CmpOp, a: Elem, b: Elem, s: &mut Vec<Elem>) -> Elem {
        let r = self.cmp_elem(op, a, F, b, F);
        self.keep(r, s)
    }
    fn fsel(&mut self, c: Elem, a: Elem, b: Elem, s: &mut Vec<Elem>) -> Elem {
        let r = self.sel(c, a, F, b, F, F);
        self.keep(r, s)
    }
    fn poly(&mut self, x: Elem, coefs: &[f64], s: &mut Vec<Elem>) -> Elem {
        // Horner, highest coefficient first
        let mut acc = k(coefs.first().copied().unwrap_or(0.0));
        for &c in coefs.iter().skip(1) {
            let m = self.fb(BinOp::Mul, acc, x, s);
            acc = self.fb(BinOp::Add, m, k(c), s);
        }
        acc
    }

    fn f_exp(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_exp_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    /// exp x = 2^k · p(r): `x` held to [−104, [`EXP_MAX`]] (below, the result
    /// rounds to 0 anyway; above, it saturates at e^EXP_MAX ≈ 3.40280e38, finite);
    /// 2^k applied as 2^k₁ · 2^k₂ (k₁ = ⌊k/2⌋) so that the subnormal results
    /// below e^−87.34 and the largest ones come out of one final rounding.
    fn f_exp_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let lo = self.fb(BinOp::Max, x, k(-104.0), s);
        let xc = self.fb(BinOp::Min, lo, k(EXP_MAX), s);
        let t = self.fb(BinOp::Mul, xc, k(std::f64::consts::LOG2_E), s);
        let t = self.fb(BinOp::Add, t, k(0.5), s);
        let kk = self.fu(UnOp::Floor, t, s);
        let a = self.fb(BinOp::Mul, kk, k(0.693_359_375), s);
        let r = self.fb(BinOp::Sub, xc, a, s);
        let b = self.fb(BinOp::Mul, kk, k(-2.121_944_4e-4), s);
        let r = self.fb(BinOp::Sub, r, b, s);
        let p = self.poly(
            r,
            &[
                1.0 / 5040.0,
                1.0 / 720.0,
                1.0 / 120.0,
                1.0 / 24.0,
                1.0 / 6.0,
                0.5,
                1.0,
                1.0,
            ],
            s,
        );
        let h = self.fb(BinOp::Mul, kk, k(0.5), s);
        let k1 = self.fu(UnOp::Floor, h, s);
        let k2 = self.fb(BinOp::Sub, kk, k1, s);
        let s1 = self.pow2(k1, s);
        let s2 = self.pow2(k2, s);
        let y = self.fb(BinOp::Mul, p, s1, s);
        self.fb(BinOp::Mul, y, s2, s)
    }

    /// 2^k for an integral float k in [−126, 127], built in the exponent bits.
    fn pow2(&mut self, kk: Elem, s: &mut Vec<Elem>) -> Elem {
        if let Elem::K(v) = kk {
            return Elem::K(2f64.powi(v as i32));
        }
        let u32f = Base::Fixed(FixedFmt::u(32, 0));
        let b = self.fb(BinOp::Add, kk, k(127.0), s);
        let e = self.conv(b, F, u32f);
        let e = self.keep(e, s);
        let Elem::F(ef) = e else { return k(1.0) };
        let d = self.temp(u32f);
        self.emit(Instr::Shift {
            op: ShiftOp::Shl,
            d,
            a: Operand::Field(ef),
            amount: ShiftAmount::Imm(23),
        });
        self.keep(Elem::F(d), s);
        Elem::F(Field::float(d.addr, pfman_sim::FloatFmt::SINGLE))
    }

    fn f_log(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_log_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn f_log_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let (m, e) = self.log_parts(x, s);
        let num = self.fb(BinOp::Sub, m, k(1.0), s);
        let den = self.fb(BinOp::Add, m, k(1.0), s);
        let t = self.fb(BinOp::Div, num, den, s);
        let z = self.fb(BinOp::Mul, t, t, s);
        let p = self.poly(
            z,
            &[2.0 / 11.0, 2.0 / 9.0, 2.0 / 7.0, 2.0 / 5.0, 2.0 / 3.0, 2.0],
            s,
        );
        let lm = self.fb(BinOp::Mul, p, t, s);
        let el = self.fb(BinOp::Mul, e, k(std::f64::consts::LN_2), s);
        let r = self.fb(BinOp::Add, el, lm, s);
        let zero = self.fc(CmpOp::Le, x, k(0.0), s);
        self.fsel(zero, Elem::K(f64::NEG_INFINITY), r, s)
    }

    /// `x = m · 2^e` with m in [√½, √2] and an integral float `e` (for x > 0;
    /// subnormals too).
    fn log_parts(&mut self, x: Elem, s: &mut Vec<Elem>) -> (Elem, Elem) {
        // a subnormal x is scaled by 2^23 first (exact), its exponent lowered by 23
        let sub = self.fc(CmpOp::Lt, x, k(f64::from(f32::MIN_POSITIVE)), s);
        let xs = self.fb(BinOp::Mul, x, k(8_388_608.0), s);
        let xw = self.fsel(sub, xs, x, s);
        let adj = self.fsel(sub, k(23.0), k(0.0), s);
        // xw = m · 2^E with m in [1, 2)
        let e = self.float_exponent(xw, s);
        let (m, e) = match xw {
            Elem::K(v) => {
                let bits = (v as f32).to_bits();
                let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
                (Elem::K(f64::from(m)), e)
            }
            Elem::F(f) => {
                let u32f = FixedFmt::u(32, 0);
                let view = Field::fixed(f.addr, u32f);
                let mb = self.temp(Base::Fixed(u32f));
                self.keep(Elem::F(mb), s);
                self.emit(Instr::Bin {
                    op: BinOp::And,
                    d: mb,
                    a: Operand::Field(view),
                    b: Operand::Imm(
                        Imm::bits(0x007f_ffff).with_fmt(pfman_sim::Format::Fixed(u32f)),
                    ),
                });
                self.emit(Instr::Bin {
                    op: BinOp::Or,
                    d: mb,
                    a: Operand::Field(mb),
                    b: Operand::Imm(
                        Imm::bits(0x3f80_0000).with_fmt(pfman_sim::Format::Fixed(u32f)),
                    ),
                });
                (
                    Elem::F(Field::float(mb.addr, pfman_sim::FloatFmt::SINGLE)),
                    e,
                )
            }
        };
        let e = self.fb(BinOp::Sub, e, adj, s);
        let big = self.fc(CmpOp::Gt, m, k(std::f64::consts::SQRT_2), s);
        let mh = self.fb(BinOp::Mul, m, k(0.5), s);
        let m = self.fsel(big, mh, m, s);
        let e1 = self.fb(BinOp::Add, e, k(1.0), s);
        let e = self.fsel(big, e1, e, s);
        (m, e)
    }

    /// `(a + b` rounded, its rounding error`)` (Knuth's two-sum, exact).
    fn two_sum(&mut self, a: Elem, b: Elem, s: &mut Vec<Elem>) -> (Elem, Elem) {
        let sum = self.fb(BinOp::Add, a, b, s);
        let bb = self.fb(BinOp::Sub, sum, a, s);
        let ab = self.fb(BinOp::Sub, sum, bb, s);
        let da = self.fb(BinOp::Sub, a, ab, s);
        let db = self.fb(BinOp::Sub, b, bb, s);
        let err = self.fb(BinOp::Add, da, db, s);
        (sum, err)
    }

    /// `a` as two halves of at most 12 significant bits (Veltkamp, exact for
    /// |a| < 8e34).
    fn split12(&mut self, a: Elem, s: &mut Vec<Elem>) -> (Elem, Elem) {
        let c = self.fb(BinOp::Mul, a, k(4097.0), s);
        let d = self.fb(BinOp::Sub, c, a, s);
        let hi = self.fb(BinOp::Sub, c, d, s);
        let lo = self.fb(BinOp::Sub, a, hi, s);
        (hi, lo)
    }

    /// `(a · b` rounded, its rounding error`)` (Dekker's product, exact without a
    /// fused multiply-add).
    fn two_prod(&mut self, a: Elem, b: Elem, s: &mut Vec<Elem>) -> (Elem, Elem) {
        let p = self.fb(BinOp::Mul, a, b, s);
        let (ah, al) = self.split12(a, s);
        let (bh, bl) = self.split12(b, s);
        let hh = self.fb(BinOp::Mul, ah, bh, s);
        let e = self.fb(BinOp::Sub, hh, p, s);
        let hl = self.fb(BinOp::Mul, ah, bl, s);
        let e = self.fb(BinOp::Add, e, hl, s);
        let lh = self.fb(BinOp::Mul, al, bh, s);
        let e = self.fb(BinOp::Add, e, lh, s);
        let ll = self.fb(BinOp::Mul, al, bl, s);
        let e = self.fb(BinOp::Add, e, ll, s);
        (p, e)
    }

    /// The exponent field of binary32 `x` less the bias, as a float: ⌊log2 |x|⌋
    /// for a normal `x` (−127 for 0 and subnormals).
    fn float_exponent(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let f = match x {
            Elem::K(v) => {
                let bits = (v as f32).to_bits();
                return Elem::K(f64::from(((bits >> 23) & 0xff) as i32 - 127));
            }
            Elem::F(f) => f,
        };
        let u32f = FixedFmt::u(32, 0);
        let view = Field::fixed(f.addr, u32f);
        let eb = self.temp(Base::Fixed(u32f));
        self.keep(Elem::F(eb), s);
        self.emit(Instr::Shift {
            op: ShiftOp::Shr,
            d: eb,
            a: Operand::Field(view),
            amount: ShiftAmount::Imm(23),
        });
        self.emit(Instr::Bin {
            op: BinOp::And,
            d: eb,
            a: Operand::Field(eb),
            b: Operand::Imm(Imm::bits(0xff).with_fmt(pfman_sim::Format::Fixed(u32f))),
        });
        let ef = self.conv(Elem::F(eb), Base::Fixed(u32f), F);
        let ef = self.keep(ef, s);
        self.fb(BinOp::Sub, ef, k(127.0), s)
    }

    /// Binary32 `x` with the low 12 bits of its significand cleared: its top
    /// 12 significant bits (`x − hi12(x)` holds the other 12, exactly).
    fn hi12(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let f = match x {
            Elem::K(v) => {
                return Elem::K(f64::from(f32::from_bits(
                    (v as f32).to_bits() & 0xffff_f000,
                )));
            }
            Elem::F(f) => f,
        };
        let u32f = FixedFmt::u(32, 0);
        let d = self.temp(Base::Fixed(u32f));
        self.keep(Elem::F(d), s);
        self.emit(Instr::Bin {
            op: BinOp::And,
            d,
            a: Operand::Field(Field::fixed(f.addr, u32f)),
            b: Operand::Imm(Imm::bits(0xffff_f000).with_fmt(pfman_sim::Format::Fixed(u32f))),
        });
        Elem::F(Field::float(d.addr, pfman_sim::FloatFmt::SINGLE))
    }

    /// One exact remainder step for `r ≥ 0`, `d > 0`, `r/d < 2^24`: `r − q·d`
    /// with `q = ⌊r/d⌋`, in [0, d). The product `q·d` is held exactly as
    /// `hi + lo` (Dekker's product, the factors split into 12-bit halves by
    /// masking, so nothing overflows); `r − hi` is exact (Sterbenz), and so
    /// is `(r − hi) − lo`, the exact remainder being a binary32. A `q` one too
    /// large (the quotient rounded up to an integer) gives a remainder in
    /// [−d, 0), put back by adding `d` (exact too). Past 2^24 `q` is held
    /// at 2^24 and the step only brings `r` closer.
    fn mod_step(&mut self, r: Elem, d: Elem, s: &mut Vec<Elem>) -> Elem {
        let q = self.fb(BinOp::Div, r, d, s);
        let q = self.fu(UnOp::Floor, q, s);
        let q = self.fb(BinOp::Min, q, k(16_777_216.0), s);
        let qs = self.fb(BinOp::Mul, q, k(1.0 / 4096.0), s);
        let qs = self.fu(UnOp::Floor, qs, s);
        let qh = self.fb(BinOp::Mul, qs, k(4096.0), s);
        let ql = self.fb(BinOp::Sub, q, qh, s);
        let dh = self.hi12(d, s);
        let dl = self.fb(BinOp::Sub, d, dh, s);
        let hi = self.fb(BinOp::Mul, q, d, s);
        let hh = self.fb(BinOp::Mul, qh, dh, s);
        let lo = self.fb(BinOp::Sub, hh, hi, s);
        let t1 = self.fb(BinOp::Mul, qh, dl, s);
        let lo = self.fb(BinOp::Add, lo, t1, s);
        let t2 = self.fb(BinOp::Mul, ql, dh, s);
        let lo = self.fb(BinOp::Add, lo, t2, s);
        let t3 = self.fb(BinOp::Mul, ql, dl, s);
        let lo = self.fb(BinOp::Add, lo, t3, s);
        let t = self.fb(BinOp::Sub, r, hi, s);
        let t = self.fb(BinOp::Sub, t, lo, s);
        let neg = self.fc(CmpOp::Lt, t, k(0.0), s);
        let up = self.fb(BinOp::Add, t, d, s);
        self.fsel(neg, up, t, s)
    }

    /// `mod(a, b)`: the remainder of `a` by `b` with the sign of `b`, exact
    /// (then rounded once, when the sign of `a` differs from `b`'s) while
    /// |a/b| < 2^47; `mod(a, 0) = a`. |a| is first reduced by `|b|·2^m`, `m`
    /// chosen so that the quotient stays below 2^24, then by `|b|`.
    fn f_mod(&mut self, a: Elem, b: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let bb = self.fu(UnOp::Abs, b, &mut l);
        let r = self.fu(UnOp::Abs, a, &mut l);
        let q0 = self.fb(BinOp::Div, r, bb, &mut l);
        let q0 = self.fb(BinOp::Min, q0, k(f64::from(f32::MAX)), &mut l);
        let e = self.float_exponent(q0, &mut l);
        let m = self.fb(BinOp::Sub, e, k(23.0), &mut l);
        let m = self.fb(BinOp::Max, m, k(0.0), &mut l);
        let mh = self.fb(BinOp::Mul, m, k(0.5), &mut l);
        let m1 = self.fu(UnOp::Floor, mh, &mut l);
        let m2 = self.fb(BinOp::Sub, m, m1, &mut l);
        let s1 = self.pow2(m1, &mut l);
        let s2 = self.pow2(m2, &mut l);
        let d = self.fb(BinOp::Mul, bb, s1, &mut l);
        let d = self.fb(BinOp::Mul, d, s2, &mut l);
        let r = self.mod_step(r, d, &mut l);
        let r = self.mod_step(r, bb, &mut l);
        let r = self.fb(BinOp::Max, r, k(0.0), &mut l);
        let r = self.fb(BinOp::Min, r, bb, &mut l);
        // the sign of b: |b| − r where a's sign differs (and r ≠ 0), negated
        // for a negative b
        let an = self.fc(CmpOp::Lt, a, k(0.0), &mut l);
        let bn = self.fc(CmpOp::Lt, b, k(0.0), &mut l);
        let sa = self.fsel(an, k(-1.0), k(1.0), &mut l);
        let sb = self.fsel(bn, k(-1.0), k(1.0), &mut l);
        let sg = self.fb(BinOp::Mul, sa, sb, &mut l);
        let differ = self.fc(CmpOp::Lt, sg, k(0.0), &mut l);
        let flip = self.fb(BinOp::Sub, bb, r, &mut l);
        let f = self.fsel(differ, flip, r, &mut l);
        let rz = self.fc(CmpOp::Eq, r, k(0.0), &mut l);
        let f = self.fsel(rz, k(0.0), f, &mut l);
        let nf = self.fu(UnOp::Neg, f, &mut l);
        let f = self.fsel(bn, nf, f, &mut l);
        let z = self.fc(CmpOp::Eq, b, k(0.0), &mut l);
        let out = self.fsel(z, a, f, &mut l);
        self.finish(&mut l, &[out]);
        s.push(out);
        out
    }

    fn f_pow(&mut self, x: Elem, y: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_pow_in(x, y, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    /// x^y = e^(y · log x), with log x and the product carried in two binary32
    /// words (about 40 bits): one word loses |y · log x| · 2^-24 of the
    /// exponent, up to 150 ulp of the result when it is near 1e±38.
    fn f_pow_in(&mut self, x: Elem, y: Elem, s: &mut Vec<Elem>) -> Elem {
        let (m, e) = self.log_parts(x, s);
        // log m = 2t + t³·Q(t²), t = (m − 1)/(m + 1) = t_hi + t_lo
        let f = self.fb(BinOp::Sub, m, k(1.0), s);
        let (d, dl) = self.two_sum(m, k(1.0), s);
        let th = self.fb(BinOp::Div, f, d, s);
        // f − t_hi·(m + 1), exactly up to its last roundings: f − p_hi is exact
        // (p_hi ≈ f), p_lo and t_hi·d_lo are small
        let (ph, pl) = self.two_prod(th, d, s);
        let r = self.fb(BinOp::Sub, f, ph, s);
        let r = self.fb(BinOp::Sub, r, pl, s);
        let tdl = self.fb(BinOp::Mul, th, dl, s);
        let r = self.fb(BinOp::Sub, r, tdl, s);
        let tl = self.fb(BinOp::Div, r, d, s);
        let z = self.fb(BinOp::Mul, th, th, s);
        let q = self.poly(
            z,
            &[2.0 / 11.0, 2.0 / 9.0, 2.0 / 7.0, 2.0 / 5.0, 2.0 / 3.0],
            s,
        );
        let t3 = self.fb(BinOp::Mul, z, th, s);
        let tail = self.fb(BinOp::Mul, t3, q, s);
        let lm_hi = self.fb(BinOp::Mul, th, k(2.0), s);
        let tl2 = self.fb(BinOp::Mul, tl, k(2.0), s);
        let lm_lo = self.fb(BinOp::Add, tl2, tail, s);
        // e · ln 2 with ln 2 in a 16-bit part (e · part exact) and a rest
        let eh = self.fb(BinOp::Mul, e, k(LN2_HI), s);
        let el = self.fb(BinOp::Mul, e, k(LN2_LO), s);
        let (sh, sl) = self.two_sum(eh, lm_hi, s);
        let sl = self.fb(BinOp::Add, sl, lm_lo, s);
        let sl = self.fb(BinOp::Add, sl, el, s);
        let lh = self.fb(BinOp::Add, sh, sl, s);
        let lb = self.fb(BinOp::Sub, lh, sh, s);
        let ll = self.fb(BinOp::Sub, sl, lb, s);
        // y · log x = m_hi + m_lo
        let (mh, ml) = self.two_prod(y, lh, s);
        let yl = self.fb(BinOp::Mul, y, ll, s);
        let ml = self.fb(BinOp::Add, ml, yl, s);
        // e^(m_hi + m_lo) = e^m_hi · (1 + m_lo); where e^m_hi saturates (or
        // the split of a |y| past 1e34 overflowed) m_lo is dropped
        let inr = self.fc(CmpOp::Le, mh, k(EXP_MAX), s);
        let ml = self.fsel(inr, ml, k(0.0), s);
        let ay = self.fu(UnOp::Abs, y, s);
        let oky = self.fc(CmpOp::Le, ay, k(1e34), s);
        let ml = self.fsel(oky, ml, k(0.0), s);
        let ex = self.f_exp(mh, s);
        let corr = self.fb(BinOp::Mul, ex, ml, s);
        let p = self.fb(BinOp::Add, ex, corr, s);
        let nonpos = self.fc(CmpOp::Le, x, k(0.0), s);
        let r = self.fsel(nonpos, k(0.0), p, s);
        let y0 = self.fc(CmpOp::Eq, y, k(0.0), s);
        self.fsel(y0, k(1.0), r, s)
    }

    fn f_sin(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_sin_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn f_sin_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        self.trig_in(x, false, s)
    }

    /// `x − j·π/2` with `j` = round(x · 2/π) (Cody-Waite, docs/numerics.md): π/2
    /// is split into six 8-bit parts and a binary32 tail, so for |j| < 2^16 every
    /// product `j · Cₖ` is exact; the first difference is exact (Sterbenz), the
    /// next ones are two-sums whose errors are kept, so the reduced argument is
    /// accurate to about 2^-70 · |x| before its one final rounding. The reduced
    /// argument and `j`.
    fn reduce_half_pi(&mut self, x: Elem, s: &mut Vec<Elem>) -> (Elem, Elem) {
        let t = self.fb(BinOp::Mul, x, k(trig::TWO_OVER_PI), s);
        let t = self.fb(BinOp::Add, t, k(0.5), s);
        let j = self.fu(UnOp::Floor, t, s);
        let p = self.fb(BinOp::Mul, j, k(trig::HALF_PI_PARTS[0]), s);
        let mut r = self.fb(BinOp::Sub, x, p, s);
        let mut lo = k(0.0);
        for &c in &trig::HALF_PI_PARTS[1..] {
            // (r, err) = two-sum(r, −j·c), exact
            let p = self.fb(BinOp::Mul, j, k(c), s);
            let sum = self.fb(BinOp::Sub, r, p, s);
            let bb = self.fb(BinOp::Sub, sum, r, s);
            let t1 = self.fb(BinOp::Sub, sum, bb, s);
            let t2 = self.fb(BinOp::Sub, r, t1, s);
            let t3 = self.fb(BinOp::Add, p, bb, s);
            let err = self.fb(BinOp::Sub, t2, t3, s);
            lo = self.fb(BinOp::Add, lo, err, s);
            r = sum;
        }
        let p = self.fb(BinOp::Mul, j, k(trig::HALF_PI_TAIL), s);
        let lo = self.fb(BinOp::Sub, lo, p, s);
        let r = self.fb(BinOp::Add, r, lo, s);
        // held to the polynomials' interval (NaN and infinite arguments too)
        let r = self.fb(BinOp::Min, r, k(trig::R_MAX), s);
        let r = self.fb(BinOp::Max, r, k(-trig::R_MAX), s);
        // past |j| = 2^16 the products stop being exact: Payne-Hanek instead
        match (x, r, j) {
            (Elem::K(v), _, _) => {
                let v = v as f32;
                if f64::from(v.abs()) >= trig::LARGE && v.abs() <= f32::MAX {
                    let (r, j) = trig::reduce_large(v);
                    return (Elem::K(f64::from(r)), Elem::K(f64::from(j)));
                }
            }
            (Elem::F(xf), Elem::F(rf), Elem::F(jf)) => self.reduce_large(xf, rf, jf),
            _ => {}
        }
        (r, j)
    }

    /// Payne-Hanek (docs/numerics.md), in the pixels whose finite |x| is at
    /// least 2^16 and behind a `skip.none`, so a region with none of them pays only
    /// the test: overwrites `r` and `j` there with [`trig::reduce_large`]'s
    /// results, computed by the same integer steps.
    fn reduce_large(&mut self, x: Field, r: Field, j: Field) {
        let mut s = Vec::new();
        let fx = |size: u32, exp: i32| Base::Fixed(FixedFmt::u(size, exp));
        let ax = self.fu(UnOp::Abs, Elem::F(x), &mut s);
        let big = self.fc(CmpOp::Ge, ax, k(trig::LARGE), &mut s);
        let finite = self.fc(CmpOp::Le, ax, Elem::K(f64::from(f32::MAX)), &mut s);
        let save = self.en_save("saved enable (sin of a large argument)");
        for f in [big, finite] {
            if let Elem::F(f) = f {
                self.emit(Instr::EnAnd { f });
            }
        }
        self.emit(Instr::SkipNone { n: 0 });
        let skip_at = self.out.len() - 1;
        let u32f = FixedFmt::u(32, 0);
        let bits = Field::fixed(x.addr, u32f);
        let shift =
            |me: &mut Self, op: ShiftOp, a: Field, amount: ShiftAmount, s: &mut Vec<Elem>| {
                let d = me.temp(Base::Fixed(match a.fmt {
                    pfman_sim::Format::Fixed(f) => f,
                    pfman_sim::Format::Float(_) => u32f,
                }));
                s.push(Elem::F(d));
                me.emit(Instr::Shift {
                    op,
                    d,
                    a: Operand::Field(a),
                    amount,
                });
                d
            };
        let bin = |me: &mut Self, op: BinOp, a: Field, b: Operand, d: Base, s: &mut Vec<Elem>| {
            let d = me.temp(d);
            s.push(Elem::F(d));
            me.emit(Instr::Bin {
                op,
                d,
                a: Operand::Field(a),
                b,
            });
            d
        };
        let cvt = |me: &mut Self, a: Field, d: Base, mode: CvtMode, s: &mut Vec<Elem>| {
            let d = me.temp(d);
            s.push(Elem::F(d));
            me.emit(Instr::Cvt {
                d,
                a: Operand::Field(a),
                mode,
            });
            d
        };
        let uimm =
            |v: u64, f: FixedFmt| Operand::Imm(Imm::bits(v).with_fmt(pfman_sim::Format::Fixed(f)));
        // x = A · 2^(8q − 7): biased exponent 143 + 8q + t, A = mantissa << t
        let e = shift(self, ShiftOp::Shr, bits, ShiftAmount::Imm(23), &mut s);
        let e = bin(
            self,
            BinOp::And,
            e,
            uimm(0xff, u32f),
            Base::Fixed(u32f),
            &mut s,
        );
        let u8f = FixedFmt::u(8, 0);
        let d = bin(
            self,
            BinOp::Sub,
            e,
            uimm(u64::from(trig::LARGE_EXP), u32f),
            Base::Fixed(u8f),
            &mut s,
        );
        let q = shift(self, ShiftOp::Shr, d, ShiftAmount::Imm(3), &mut s);
        let t = cvt(self, d, fx(3, 0), CvtMode::Wrap, &mut s);
        let m = bin(
            self,
            BinOp::And,
            bits,
            uimm(0x007f_ffff, u32f),
            Base::Fixed(u32f),
            &mut s,
        );
        let m = bin(
            self,
            BinOp::Or,
            m,
            uimm(0x0080_0000, u32f),
            Base::Fixed(u32f),
            &mut s,
        );
        let a = shift(self, ShiftOp::Shl, m, ShiftAmount::Field(t), &mut s);
        // the window of 2/π for group q: one select per group and word
        let wins: Vec<[u32; 3]> = (0..trig::GROUPS).map(trig::window).collect();
        let is_q: Vec<Field> = (0..trig::GROUPS - 1)
            .map(|g| {
                let c = self.temp(Base::BOOL);
                s.push(Elem::F(c));
                self.emit(Instr::Cmp {
                    op: CmpOp::Eq,
                    d: c,
                    a: Operand::Field(q),
                    b: uimm(u64::from(g), u8f),
                });
                c
            })
            .collect();
        // the words weigh 2^-30, 2^-62 and 2^-94 turns of π/2 per unit of A
        let word_exp = [30, 62, 94];
        let mut parts = Vec::new();
        for (wi, &we) in word_exp.iter().enumerate() {
            let wf = FixedFmt::u(32, we);
            let last = wins.last().map_or(0, |w| w[wi]);
            let w = self.temp(Base::Fixed(wf));
            s.push(Elem::F(w));
            self.emit(Instr::Mov {
                d: w,
                a: uimm(u64::from(last), wf),
            });
            for (g, c) in is_q.iter().enumerate().rev() {
                let v = wins.get(g).map_or(0, |w| w[wi]);
                self.emit(Instr::Sel {
                    d: w,
                    c: Operand::Field(*c),
                    a: uimm(u64::from(v), wf),
                    b: Operand::Field(w),
                });
            }
            // A · word, exact in 64 bits, floored to 2^-60 and taken mod 4 turns
            let p = bin(self, BinOp::Mul, a, Operand::Field(w), fx(64, we), &mut s);
            parts.push(cvt(self, p, fx(62, trig::SUM_FRAC), CvtMode::Wrap, &mut s));
        }
        let sum = fx(64, trig::SUM_FRAC);
        let h = bin(
            self,
            BinOp::Add,
            parts[0],
            Operand::Field(parts[1]),
            sum,
            &mut s,
        );
        let h = bin(self, BinOp::Add, h, Operand::Field(parts[2]), sum, &mut s);
        let h = cvt(self, h, fx(62, trig::SUM_FRAC), CvtMode::Wrap, &mut s);
        // j = round(h) (0..=4), f = h − j in [−1/2, 1/2) turns
        let half = uimm(1 << (trig::SUM_FRAC - 1), FixedFmt::u(62, trig::SUM_FRAC));
        let h5 = bin(self, BinOp::Add, h, half, fx(63, trig::SUM_FRAC), &mut s);
        let jw = cvt(self, h5, fx(3, 0), CvtMode::Wrap, &mut s);
        let j60 = cvt(self, jw, fx(63, trig::SUM_FRAC), CvtMode::Round, &mut s);
        let sf = Base::Fixed(FixedFmt::s(63, trig::SUM_FRAC));
        let f = bin(self, BinOp::Sub, h, Operand::Field(j60), sf, &mut s);
        // radians: f · π/2 at 2^-63, then one rounding to binary32
        let rr = bin(
            self,
            BinOp::Mul,
            f,
            uimm(trig::HALF_PI_FIXED, FixedFmt::u(32, 31)),
            Base::Fixed(FixedFmt::s(63, 63)),
            &mut s,
        );
        let rf = cvt(self, rr, F, CvtMode::Round, &mut s);
        let jf = cvt(self, jw, F, CvtMode::Round, &mut s);
        let neg = self.fc(CmpOp::Lt, Elem::F(x), k(0.0), &mut s);
        for (dst, v) in [(r, rf), (j, jf)] {
            let nv = self.fu(UnOp::Neg, Elem::F(v), &mut s);
            let sv = self.fsel(neg, nv, Elem::F(v), &mut s);
            self.store_elem(dst, sv, F);
        }
        let n = self.out.len() - skip_at - 1;
        if let Some(slot) = self.out.get_mut(skip_at) {
            *slot = Instr::SkipNone { n: n as u32 };
        }
        self.en_restore(save);
        self.finish(&mut s, &[]);
    }

    /// sin (or cos) of `x`: reduced to `r` in [−π/4, π/4] and the quadrant
    /// `j mod 4`, then ±sin r or ±cos r by the quadrant (cos x = sin(x + π/2):
    /// the quadrant of `j + 1`).
    fn trig_in(&mut self, x: Elem, cos: bool, s: &mut Vec<Elem>) -> Elem {
        let (r, j) = self.reduce_half_pi(x, s);
        let z = self.fb(BinOp::Mul, r, r, s);
        // sin r = r + r·z·P(z), cos r = 1 + z·Q(z) (Taylor, to r^11 and r^12)
        let ps = self.poly(z, &trig::SIN_POLY, s);
        let rz = self.fb(BinOp::Mul, r, z, s);
        let ps = self.fb(BinOp::Mul, rz, ps, s);
        let sn = self.fb(BinOp::Add, r, ps, s);
        let pc = self.poly(z, &trig::COS_POLY, s);
        let pc = self.fb(BinOp::Mul, z, pc, s);
        let cs = self.fb(BinOp::Add, k(1.0), pc, s);
        let jq = if cos {
            self.fb(BinOp::Add, j, k(1.0), s)
        } else {
            j
        };
        // q = jq mod 4 in {0, 1, 2, 3}; odd quadrants take cos r, the upper two
        // negate
        let q4 = self.fb(BinOp::Mul, jq, k(0.25), s);
        let q4 = self.fu(UnOp::Floor, q4, s);
        let q4 = self.fb(BinOp::Mul, q4, k(4.0), s);
        let q = self.fb(BinOp::Sub, jq, q4, s);
        let h = self.fb(BinOp::Mul, q, k(0.5), s);
        let h = self.fu(UnOp::Floor, h, s);
        let h2 = self.fb(BinOp::Mul, h, k(2.0), s);
        let odd = self.fb(BinOp::Sub, q, h2, s);
        let odd = self.fc(CmpOp::Gt, odd, k(0.5), s);
        let v = self.fsel(odd, cs, sn, s);
        let neg = self.fc(CmpOp::Gt, q, k(1.5), s);
        let nv = self.fu(UnOp::Neg, v, s);
        self.fsel(neg, nv, v, s)
    }

    fn f_cos(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_cos_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn f_cos_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        self.trig_in(x, true, s)
    }

    fn f_atan(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_atan_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn f_atan_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let a = self.fu(UnOp::Abs, x, s);
        let inv = self.fc(CmpOp::Gt, a, k(1.0), s);
        let r = self.fb(BinOp::Div, k(1.0), a, s);
        let t = self.fsel(inv, r, a, s);
        let big = self.fc(CmpOp::Gt, t, k(atan_approx::TAN_PI_12), s);
        let c = atan_approx::TAN_PI_6;
        let num = self.fb(BinOp::Sub, t, k(c), s);
        let m = self.fb(BinOp::Mul, t, k(c), s);
        let den = self.fb(BinOp::Add, m, k(1.0), s);
        let q = self.fb(BinOp::Div, num, den, s);
        let t = self.fsel(big, q, t, s);
        let z = self.fb(BinOp::Mul, t, t, s);
        let p = self.poly(z, &atan_approx::POLY, s);
        let p = self.fb(BinOp::Mul, p, t, s);
        let p6 = self.fb(BinOp::Add, p, k(PI / 6.0), s);
        let p = self.fsel(big, p6, p, s);
        let pi2 = self.fb(BinOp::Sub, k(HALF_PI), p, s);
        let p = self.fsel(inv, pi2, p, s);
        let neg = self.fc(CmpOp::Lt, x, k(0.0), s);
        let np = self.fu(UnOp::Neg, p, s);
        self.fsel(neg, np, p, s)
    }

    fn f_atan2(&mut self, y: Elem, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_atan2_in(y, x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn f_atan2_in(&mut self, y: Elem, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let q = self.fb(BinOp::Div, y, x, s);
        let a = self.f_atan(q, s);
        let yneg = self.fc(CmpOp::Lt, y, k(0.0), s);
        let off = self.fsel(yneg, k(-PI), k(PI), s);
        let ao = self.fb(BinOp::Add, a, off, s);
        let xneg = self.fc(CmpOp::Lt, x, k(0.0), s);
        let r = self.fsel(xneg, ao, a, s);
        // atan(0, 0) = 0: two float selects (a select between the two flags
        // would need fixed sources, E0811)
        let x0 = self.fc(CmpOp::Eq, x, k(0.0), s);
        let y0 = self.fc(CmpOp::Eq, y, k(0.0), s);
        let r0 = self.fsel(y0, k(0.0), r, s);
        self.fsel(x0, r0, r, s)
    }

    fn f_asin(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_asin_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn f_asin_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let lo = self.fb(BinOp::Max, x, k(-1.0), s);
        let x = self.fb(BinOp::Min, lo, k(1.0), s);
        // 1 − x² as (1 − x)(1 + x): no cancellation next to ±1
        let a = self.fb(BinOp::Sub, k(1.0), x, s);
        let b = self.fb(BinOp::Add, k(1.0), x, s);
        let om = self.fb(BinOp::Mul, a, b, s);
        let r = self.fu(UnOp::Sqrt, om, s);
        let q = self.fb(BinOp::Div, x, r, s);
        self.f_atan(q, s)
    }

    fn f_acos(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.f_acos_in(x, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    /// acos x = 2·atan(√((1 − x)/(1 + x))): no π/2 − asin x, which cancels
    /// next to 1 (69 ulp at x = 0.99892 that way).
    fn f_acos_in(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        let lo = self.fb(BinOp::Max, x, k(-1.0), s);
        let x = self.fb(BinOp::Min, lo, k(1.0), s);
        let a = self.fb(BinOp::Sub, k(1.0), x, s);
        let b = self.fb(BinOp::Add, k(1.0), x, s);
        let t = self.fb(BinOp::Div, a, b, s);
        let r = self.fu(UnOp::Sqrt, t, s);
        let h = self.f_atan(r, s);
        self.fb(BinOp::Mul, h, k(2.0), s)
    }

    // 32-bit integer helpers of the lattice hash: a constant folds on the host
    // (exactly: every value is below 2^32), a field emits
    fn u_op(&mut self, op: BinOp, a: Elem, b: Elem, s: &mut Vec<Elem>) -> Elem {
        let u32f = FixedFmt::u(32, 0);
        if let (Elem::K(x), Elem::K(y)) = (a, b) {
            let (x, y) = (x as u32, y as u32);
            return Elem::K(f64::from(match op {
                BinOp::Xor => x ^ y,
                _ => x.wrapping_mul(y),
            }));
        }
        let uimm =
            |v: f64| Operand::Imm(Imm::bits(v as u64).with_fmt(pfman_sim::Format::Fixed(u32f)));
        let opd = |e: Elem| match e {
            Elem::F(f) => Operand::Field(f),
            Elem::K(v) => uimm(v),
        };
        let (fa, ob) = match (a, b) {
            (Elem::F(f), o) | (o, Elem::F(f)) => (f, opd(o)),
            _ => return k(0.0),
        };
        if op == BinOp::Xor {
            let d = self.temp(Base::Fixed(u32f));
            s.push(Elem::F(d));
            self.emit(Instr::Bin {
                op,
                d,
                a: Operand::Field(fa),
                b: ob,
            });
            return Elem::F(d);
        }
        // the product modulo 2^32: exact in 64 bits, then its low word
        let p = self.temp(Base::Fixed(FixedFmt::u(64, 0)));
        s.push(Elem::F(p));
        self.emit(Instr::Bin {
            op: BinOp::Mul,
            d: p,
            a: Operand::Field(fa),
            b: ob,
        });
        let d = self.temp(Base::Fixed(u32f));
        s.push(Elem::F(d));
        self.emit(Instr::Cvt {
            d,
            a: Operand::Field(p),
            mode: CvtMode::Wrap,
        });
        Elem::F(d)
    }

    /// `a ^ (a >> n)` on 32 bits.
    fn u_xorshift(&mut self, a: Elem, n: u32, s: &mut Vec<Elem>) -> Elem {
        match a {
            Elem::K(v) => {
                let x = v as u32;
                Elem::K(f64::from(x ^ (x >> n)))
            }
            Elem::F(f) => {
                let d = self.temp(Base::Fixed(FixedFmt::u(32, 0)));
                s.push(Elem::F(d));
                self.emit(Instr::Shift {
                    op: ShiftOp::Shr,
                    d,
                    a: Operand::Field(f),
                    amount: ShiftAmount::Imm(n),
                });
                self.u_op(BinOp::Xor, a, Elem::F(d), s)
            }
        }
    }

    /// The hash of one lattice coordinate `c` (an integral float) on axis `axis`:
    /// its binary32 bits (−0 made +0 first), mixed and multiplied by the axis's
    /// odd constant, modulo 2^32.
    fn lattice_axis(&mut self, c: Elem, axis: usize, s: &mut Vec<Elem>) -> Elem {
        let c = self.fb(BinOp::Add, c, k(0.0), s);
        let bits = match c {
            Elem::K(v) => Elem::K(f64::from((v as f32).to_bits())),
            Elem::F(f) => Elem::F(Field::fixed(f.addr, FixedFmt::u(32, 0))),
        };
        let m = self.u_xorshift(bits, 16, s);
        let kk = noise_hash::AXIS[axis % noise_hash::AXIS.len()];
        self.u_op(BinOp::Mul, m, Elem::K(f64::from(kk)), s)
    }

    /// A lattice value in [0, 1) from the xor of a corner's axis hashes: a final
    /// xorshift-multiply-xorshift, its top 24 bits read as a fraction.
    fn lattice_value(&mut self, h: Elem, s: &mut Vec<Elem>) -> Elem {
        let h = self.u_xorshift(h, 15, s);
        let h = self.u_op(BinOp::Mul, h, Elem::K(f64::from(noise_hash::MIX)), s);
        let h = self.u_xorshift(h, 13, s);
        match h {
            Elem::K(v) => Elem::K(f64::from(v as u32 >> 8) / 16_777_216.0),
            Elem::F(f) => {
                let d = self.temp(Base::Fixed(FixedFmt::u(32, 0)));
                s.push(Elem::F(d));
                self.emit(Instr::Shift {
                    op: ShiftOp::Shr,
                    d,
                    a: Operand::Field(f),
                    amount: ShiftAmount::Imm(8),
                });
                // the same bits read with 24 fraction bits: exact in binary32
                let frac = Field::fixed(d.addr, FixedFmt::u(32, 24));
                let r = self.conv(Elem::F(frac), Base::Fixed(FixedFmt::u(32, 24)), F);
                self.keep(r, s)
            }
        }
    }

    /// Value noise: lattice values at the integer points (an integer hash of
    /// their coordinates' bits, [`noise_hash`]), blended with the smoothstep
    /// weight f²(3 − 2f) along each axis.
    fn noise_in(&mut self, p: &[Elem], s: &mut Vec<Elem>) -> Elem {
        let mut hashes = Vec::new();
        let mut wts = Vec::new();
        for (a, &x) in p.iter().enumerate() {
            let i = self.fu(UnOp::Floor, x, s);
            let f = self.fb(BinOp::Sub, x, i, s);
            let f2 = self.fb(BinOp::Mul, f, f, s);
            let t = self.fb(BinOp::Mul, f, k(2.0), s);
            let u = self.fb(BinOp::Sub, k(3.0), t, s);
            let w = self.fb(BinOp::Mul, f2, u, s);
            let i1 = self.fb(BinOp::Add, i, k(1.0), s);
            let h0 = self.lattice_axis(i, a, s);
            let h1 = self.lattice_axis(i1, a, s);
            hashes.push([h0, h1]);
            wts.push(w);
        }
        let n = p.len();
        // corner values, then blend axis by axis (last axis first)
        let mut vals = Vec::new();
        for corner in 0..(1usize << n) {
            let mut acc: Option<Elem> = None;
            for (a, h) in hashes.iter().enumerate() {
                let ha = h[corner >> a & 1];
                acc = Some(match acc {
                    None => ha,
                    Some(x) => self.u_op(BinOp::Xor, x, ha, s),
                });
            }
            let v = self.lattice_value(acc.unwrap_or(k(0.0)), s);
            vals.push(v);
        }
        for a in (0..n).rev() {
            let half = vals.len() / 2;
            let mut next = Vec::new();
            for j in 0..half {
                let (Some(&lo), Some(&hi)) = (vals.get(j), vals.get(j + half)) else {
                    continue;
                };
                let d = self.fb(BinOp::Sub, hi, lo, s);
                let m = self.fb(BinOp::Mul, d, wts[a], s);
                next.push(self.fb(BinOp::Add, lo, m, s));
            }
            // corners are indexed with axis a as bit a: pair j with j + 2^a
            vals = next;
        }
        vals.first().copied().unwrap_or(k(0.0))
    }

    fn f_floor(&mut self, x: Elem, s: &mut Vec<Elem>) -> Elem {
        self.fu(UnOp::Floor, x, s)
    }

    fn dot_s(&mut self, a: &[Elem], b: &[Elem], s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.dot_s_in(a, b, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn dot_s_in(&mut self, a: &[Elem], b: &[Elem], s: &mut Vec<Elem>) -> Elem {
        let mut acc: Option<Elem> = None;
        for (x, y) in a.iter().zip(b.iter()) {
            let p = self.fb(BinOp::Mul, *x, *y, s);
            acc = Some(match acc {
                None => p,
                Some(q) => self.fb(BinOp::Add, q, p, s),
            });
        }
        acc.unwrap_or(k(0.0))
    }

    /// The dot product of two float vectors (a fresh temporary).
    pub(crate) fn dot(&mut self, a: &Value, b: &Value) -> Elem {
        if narrow_now() {
            return self.dot32(a, b);
        }
        let mut s = Vec::new();
        let a = self.as_float_elems(a, &mut s);
        let b = self.as_float_elems(b, &mut s);
        let r = self.dot_s(&a, &b, &mut s);
        self.finish(&mut s, &[r]);
        r
    }

    fn as_float_elems(&mut self, v: &Value, s: &mut Vec<Elem>) -> Vec<Elem> {
        v.elems
            .iter()
            .map(|&e| {
                let c = self.conv(e, v.base, F);
                if c != e {
                    s.push(c);
                }
                c
            })
            .collect()
    }

    /// Frees the scratch temporaries except `keep`.
    fn finish(&mut self, s: &mut Vec<Elem>, keep: &[Elem]) {
        for e in s.drain(..) {
            if !keep.contains(&e) {
                self.release_elem(e);
            }
        }
    }

    /// Max |component|, the vector scaled by it, and whether it was zero.
    /// `(p, v / p, v = 0)` with `p` the power of two at or below the largest
    /// |vᵢ|: no overflow or underflow in `w · w`, and no rounding.
    fn scaled(&mut self, v: &[Elem], s: &mut Vec<Elem>) -> (Elem, Vec<Elem>, Elem) {
        let mut m = k(0.0);
        for &x in v {
            let a = self.fu(UnOp::Abs, x, s);
            m = self.fb(BinOp::Max, m, a, s);
        }
        let zero = self.fc(CmpOp::Eq, m, k(0.0), s);
        // scaled by the power of two at or below m (its exponent bits, at least
        // 2^-126), so the scaling rounds nothing: dividing by m itself added a
        // rounding per component (length reached 2.1 ulp that way)
        let p = match m {
            Elem::K(v) => Elem::K(f64::from(f32::from_bits(
                (v as f32).to_bits() & 0x7f80_0000,
            ))),
            Elem::F(f) => {
                let u32f = FixedFmt::u(32, 0);
                let d = self.temp(Base::Fixed(u32f));
                s.push(Elem::F(d));
                self.emit(Instr::Bin {
                    op: BinOp::And,
                    d,
                    a: Operand::Field(Field::fixed(f.addr, u32f)),
                    b: Operand::Imm(
                        Imm::bits(0x7f80_0000).with_fmt(pfman_sim::Format::Fixed(u32f)),
                    ),
                });
                Elem::F(Field::float(d.addr, pfman_sim::FloatFmt::SINGLE))
            }
        };
        let p = self.fb(BinOp::Max, p, k(f64::from(f32::MIN_POSITIVE)), s);
        let inv = self.fb(BinOp::Div, k(1.0), p, s);
        let w: Vec<Elem> = v.iter().map(|&x| self.fb(BinOp::Mul, x, inv, s)).collect();
        (p, w, zero)
    }

    fn length_s(&mut self, v: &[Elem], s: &mut Vec<Elem>) -> Elem {
        let mut l = Vec::new();
        let r = self.length_s_in(v, &mut l);
        self.finish(&mut l, &[r]);
        s.push(r);
        r
    }

    fn length_s_in(&mut self, v: &[Elem], s: &mut Vec<Elem>) -> Elem {
        let (m, w, zero) = self.scaled(v, s);
        let d = self.dot_s(&w, &w, s);
        let r = self.fu(UnOp::Sqrt, d, s);
        let l = self.fb(BinOp::Mul, m, r, s);
        self.fsel(zero, k(0.0), l, s)
    }

    fn normalize_s(&mut self, v: &[Elem], s: &mut Vec<Elem>) -> Vec<Elem> {
        let mut l = Vec::new();
        let r = self.normalize_s_in(v, &mut l);
        self.finish(&mut l, &r);
        s.extend(r.iter().copied());
        r
    }

    fn normalize_s_in(&mut self, v: &[Elem], s: &mut Vec<Elem>) -> Vec<Elem> {
        let (_, w, zero) = self.scaled(v, s);
        let d = self.dot_s(&w, &w, s);
        let r = self.fu(UnOp::Sqrt, d, s);
        w.iter()
            .map(|&x| {
                let q = self.fb(BinOp::Div, x, r, s);
                self.fsel(zero, k(0.0), q, s)
            })
            .collect()
    }

    /// `normalize(v)` (a fresh value).
    pub(crate) fn normalize(&mut self, v: &Value) -> Value {
        if narrow_now() {
            return self.normalize32(v);
        }
        let mut s = Vec::new();
        let e = self.as_float_elems(v, &mut s);
        let r = self.normalize_s(&e, &mut s);
        self.finish(&mut s, &r);
        Value {
            base: F,
            dims: vec![r.len() as u32],
            elems: r,
        }
    }

    pub(crate) fn cos_elem(&mut self, x: Elem, b: Base) -> Elem {
        if narrow_now() {
            return self.cos_elem32(x, b);
        }
        let mut s = Vec::new();
        let x = self.conv(x, b, F);
        s.push(x);
        let r = self.f_cos(x, &mut s);
        self.finish(&mut s, &[r]);
        r
    }

    /// The contribution of one light to a light-loop call (the factor Cl is
    /// multiplied by), with `ln` the unit direction toward the light.
    pub(crate) fn light_term(&mut self, call: &LightCall, ln: &Value) -> EmitResult<Elem> {
        if narrow_now() {
            return self.light_term32(call, ln);
        }
        let mut s = Vec::new();
        let l = ln.elems.clone();
        let r = match call {
            LightCall::Diffuse { n } => {
                let n = self.as_float_elems(n, &mut s);
                let nn = self.normalize_s(&n, &mut s);
                let d = self.dot_s(&nn, &l, &mut s);
                self.fb(BinOp::Max, d, k(0.0), &mut s)
            }
            LightCall::Specular { n, v, rough } => {
                let n = self.as_float_elems(n, &mut s);
                let v = self.as_float_elems(v, &mut s);
                let nn = self.normalize_s(&n, &mut s);
                let vn = self.normalize_s(&v, &mut s);
                let h: Vec<Elem> = l
                    .iter()
                    .zip(vn.iter())
                    .map(|(a, b)| self.fb(BinOp::Add, *a, *b, &mut s))
                    .collect();
                let h = self.normalize_s(&h, &mut s);
                let d = self.dot_s(&nn, &h, &mut s);
                let d = self.fb(BinOp::Max, d, k(0.0), &mut s);
                // rounding can put a dot of unit vectors above 1 (docs/builtins.md)
                let d = self.fb(BinOp::Min, d, k(1.0), &mut s);
                let r = self.as_float_elems(rough, &mut s);
                let e = self.fb(
                    BinOp::Div,
                    k(1.0),
                    r.first().copied().unwrap_or(k(1.0)),
                    &mut s,
                );
                let p = self.f_pow(d, e, &mut s);
                self.facing_light(&nn, &l, p, &mut s)
            }
            LightCall::Phong { n, v, size } => {
                let n = self.as_float_elems(n, &mut s);
                let v = self.as_float_elems(v, &mut s);
                let nn = self.normalize_s(&n, &mut s);
                let vn = self.normalize_s(&v, &mut s);
                // R = reflect(−V, N)
                let iv: Vec<Elem> = vn.iter().map(|&x| self.fu(UnOp::Neg, x, &mut s)).collect();
                let rr = self.reflect_s(&iv, &nn, &mut s);
                let d = self.dot_s(&rr, &l, &mut s);
                let d = self.fb(BinOp::Max, d, k(0.0), &mut s);
                // rounding can put a dot of unit vectors above 1 (docs/builtins.md)
                let d = self.fb(BinOp::Min, d, k(1.0), &mut s);
                let sz = self.as_float_elems(size, &mut s);
                let p = self.f_pow(d, sz.first().copied().unwrap_or(k(1.0)), &mut s);
                self.facing_light(&nn, &l, p, &mut s)
            }
        };
        self.finish(&mut s, &[r]);
        Ok(r)
    }

    /// The inverse of the square float matrix `m` (`n × n`, elements row-major),
    /// `1 / m` (docs/builtins.md, "Matrix inverse"): the scale-invariant rule.
    /// Each row of `[m | I]` is divided by the largest magnitude in `m`'s row
    /// (equilibration), then Gauss-Jordan elimination with partial pivoting runs
    /// in binary32, element by element, so a uniform matrix folds on the host and a
    /// varying one is computed per pixel with compares and selects. Where a pivot
    /// of the equilibrated matrix is below [`INVERSE_TOLERANCE`] (2^-20; so also
    /// for a zero row) the matrix counts as singular and the result is the zero
    /// matrix. A fresh value; `m` is not consumed.
    pub(crate) fn inverse(&mut self, m: &Value, n: usize) -> Value {
        if narrow_now() {
            return self.inverse32(m, n);
        }
        let mut s = Vec::new();
        let me = self.as_float_elems(m, &mut s);
        let w = 2 * n;
        // the augmented matrix [m | I], each row divided by its largest magnitude
        // in m (a zero row by 1: it stays zero and gives a zero pivot); columns
        // left of the current one are the identity's and are not computed
        let mut a = vec![k(0.0); n * w];
        for r in 0..n {
            let mut t = Vec::new();
            let mut d: Option<Elem> = None;
            for c in 0..n {
                let x = me.get(r * n + c).copied().unwrap_or(k(0.0));
                let ax = self.fu(UnOp::Abs, x, &mut t);
                d = Some(match d {
                    None => ax,
                    Some(d0) => self.fb(BinOp::Max, d0, ax, &mut t),
                });
            }
            let d = d.unwrap_or(k(0.0));
            let pos = self.fc(CmpOp::Gt, d, k(0.0), &mut t);
            let d = self.fsel(pos, d, k(1.0), &mut t);
            for c in 0..n {
                let x = me.get(r * n + c).copied().unwrap_or(k(0.0));
                a[r * w + c] = if x == k(0.0) {
                    x
                } else {
                    self.fb(BinOp::Div, x, d, &mut s)
                };
            }
            a[r * w + n + r] = self.fb(BinOp::Div, k(1.0), d, &mut s);
            // the row's maximum is no longer needed: free it before the next row
            self.finish(&mut t, &[]);
        }
        let mut pmin: Option<Elem> = None;
        for col in 0..n {
            // partial pivoting: the largest |a[r][col]| (r ≥ col) moves to row col
            for r in col + 1..n {
                let x = self.fu(UnOp::Abs, a[r * w + col], &mut s);
                let y = self.fu(UnOp::Abs, a[col * w + col], &mut s);
                let c = self.fc(CmpOp::Gt, x, y, &mut s);
                for j in col..w {
                    let (p, q) = (a[col * w + j], a[r * w + j]);
                    if p == q {
                        continue;
                    }
                    a[col * w + j] = self.fsel(c, q, p, &mut s);
                    a[r * w + j] = self.fsel(c, p, q, &mut s);
                }
            }
            let p = a[col * w + col];
            let ap = self.fu(UnOp::Abs, p, &mut s);
            pmin = Some(match pmin {
                None => ap,
                Some(m0) => self.fb(BinOp::Min, m0, ap, &mut s),
            });
            for j in col + 1..w {
                let x = a[col * w + j];
                if x != k(0.0) {
                    a[col * w + j] = self.fb(BinOp::Div, x, p, &mut s);
                }
            }
            a[col * w + col] = k(1.0);
            for r in 0..n {
                if r == col {
                    continue;
                }
                let f = a[r * w + col];
                if f == k(0.0) {
                    continue;
                }
                for j in col + 1..w {
                    let y = a[col * w + j];
                    if y == k(0.0) {
                        continue;
                    }
                    let fy = self.fb(BinOp::Mul, f, y, &mut s);
                    a[r * w + j] = self.fb(BinOp::Sub, a[r * w + j], fy, &mut s);
                }
                a[r * w + col] = k(0.0);
            }
        }
        // regular when every pivot is at least the tolerance (a NaN pivot is not)
        let regular = self.fc(
            CmpOp::Ge,
            pmin.unwrap_or(k(0.0)),
            k(INVERSE_TOLERANCE),
            &mut s,
        );
        let mut elems = Vec::with_capacity(n * n);
        for r in 0..n {
            for c in 0..n {
                let x = a[r * w + n + c];
                elems.push(self.fsel(regular, x, k(0.0), &mut s));
            }
        }
        self.finish(&mut s, &elems);
        Value {
            base: F,
            dims: vec![n as u32, n as u32],
            elems,
        }
    }

    /// `term` where the light is on the normal's side (`N̂·L̂ ≥ 0`, with the cone
    /// tolerance of docs/rendering.md), else 0: the light-loop functions use only
    /// the emissions in the cone `(N̂, π/2)`. (`diffuse` needs no test: its
    /// `max(0, N̂·L̂)` is already 0 outside.)
    fn facing_light(&mut self, nn: &[Elem], l: &[Elem], term: Elem, s: &mut Vec<Elem>) -> Elem {
        let d = self.dot_s(nn, l, s);
        let facing = self.fc(CmpOp::Ge, d, k(-1e-12), s);
        self.fsel(facing, term, k(0.0), s)
    }

    fn reflect_s(&mut self, i: &[Elem], n: &[Elem], s: &mut Vec<Elem>) -> Vec<Elem> {
        let mut l = Vec::new();
        let r = self.reflect_s_in(i, n, &mut l);
        self.finish(&mut l, &r);
        s.extend(r.iter().copied());
        r
    }

    fn reflect_s_in(&mut self, i: &[Elem], n: &[Elem], s: &mut Vec<Elem>) -> Vec<Elem> {
        let d = self.dot_s(n, i, s);
        let d2 = self.fb(BinOp::Mul, d, k(2.0), s);
        i.iter()
            .zip(n.iter())
            .map(|(&a, &b)| {
                let p = self.fb(BinOp::Mul, d2, b, s);
                self.fb(BinOp::Sub, a, p, s)
            })
            .collect()
    }

    /// A call of the built-in library (prelude functions and the fixed-generic
    /// intrinsics), on evaluated arguments (not consumed).
    pub(crate) fn builtin(
        &mut self,
        name: &str,
        args: &[Value],
        rt: Option<(Base, Vec<u32>, Qual)>,
        e: ExprId,
    ) -> EmitResult<Value> {
        if name == "ambient" {
            return self.ambient();
        }
        if narrow_now() {
            return self.builtin32(name, args, rt, e);
        }
        let rb = rt.as_ref().map_or(F, |t| t.0);
        let rdims = rt.as_ref().map_or(Vec::new(), |t| t.1.clone());
        let mut s = Vec::new();
        // fixed-generic intrinsics keep their format
        if let Base::Fixed(rf) = rb
            && args.iter().all(|a| matches!(a.base, Base::Fixed(_)))
        {
            let x = args
                .first()
                .and_then(|a| a.elems.first().copied())
                .unwrap_or(k(0.0));
            let xb = args.first().map_or(rb, |a| a.base);
            let y = args.get(1).and_then(|a| a.elems.first().copied());
            let yb = args.get(1).map_or(rb, |a| a.base);
            let r = match (name, y) {
                ("abs", _) => {
                    let r = self.conv(x, xb, rb);
                    let a = self.un(UnOp::Abs, r, rb);
                    self.drop_conv(r, x);
                    a
                }
                ("min", Some(y)) => self.arith(BinOp::Min, x, xb, y, yb, rb),
                ("max", Some(y)) => self.arith(BinOp::Max, x, xb, y, yb, rb),
                ("clamp", Some(y)) => {
                    let z = args
                        .get(2)
                        .and_then(|a| a.elems.first().copied())
                        .unwrap_or(k(0.0));
                    let zb = args.get(2).map_or(rb, |a| a.base);
                    let m = self.arith(BinOp::Max, x, xb, y, yb, rb);
                    let r = self.arith(BinOp::Min, m, rb, z, zb, rb);
                    self.release_elem(m);
                    r
                }
                ("sign", _) => {
                    let pos = self.cmp_elem(CmpOp::Gt, x, xb, Elem::K(0.0), xb);
                    let neg = self.cmp_elem(CmpOp::Lt, x, xb, Elem::K(0.0), xb);
                    let a = self.sel(neg, Elem::K(-1.0), rb, Elem::K(0.0), rb, rb);
                    let r = self.sel(pos, Elem::K(1.0), rb, a, rb, rb);
                    for t in [pos, neg, a] {
                        self.release_elem(t);
                    }
                    r
                }
                ("floor", _) | ("ceil", _) => self.fixed_floor(x, xb, rf, name == "ceil"),
                _ => return Err(self.unsupported(&format!("`{name}` on fixed values"), Some(e))),
            };
            return Ok(Value::scalar(rb, r));
        }
        // float built-ins: arguments converted to float
        let fa: Vec<Vec<Elem>> = args
            .iter()
            .map(|a| self.as_float_elems(a, &mut s))
            .collect();
        let a0 = |i: usize| fa.get(i).and_then(|v| v.first().copied()).unwrap_or(k(0.0));
        let vec_arg = |i: usize| fa.get(i).cloned().unwrap_or_default();
        let scalar = |r: Elem| vec![r];
        let out: Vec<Elem> = match (name, fa.len()) {
            ("abs", 1) => scalar(self.fu(UnOp::Abs, a0(0), &mut s)),
            ("sign", 1) => {
                let pos = self.fc(CmpOp::Gt, a0(0), k(0.0), &mut s);
                let neg = self.fc(CmpOp::Lt, a0(0), k(0.0), &mut s);
                let a = self.fsel(neg, k(-1.0), k(0.0), &mut s);
                scalar(self.fsel(pos, k(1.0), a, &mut s))
            }
            ("floor", 1) => scalar(self.f_floor(a0(0), &mut s)),
            ("ceil", 1) => {
                let n = self.fu(UnOp::Neg, a0(0), &mut s);
                let f = self.fu(UnOp::Floor, n, &mut s);
                scalar(self.fu(UnOp::Neg, f, &mut s))
            }
            ("sqrt", 1) => {
                let m = self.fb(BinOp::Max, a0(0), k(0.0), &mut s);
                scalar(self.fu(UnOp::Sqrt, m, &mut s))
            }
            ("exp", 1) => scalar(self.f_exp(a0(0), &mut s)),
            ("log", 1) => scalar(self.f_log(a0(0), &mut s)),
            ("sin", 1) => scalar(self.f_sin(a0(0), &mut s)),
            ("cos", 1) => scalar(self.f_cos(a0(0), &mut s)),
            ("tan", 1) => {
                let a = self.f_sin(a0(0), &mut s);
                let b = self.f_cos(a0(0), &mut s);
                scalar(self.fb(BinOp::Div, a, b, &mut s))
            }
            ("asin", 1) => scalar(self.f_asin(a0(0), &mut s)),
            ("acos", 1) => scalar(self.f_acos(a0(0), &mut s)),
            ("atan", 1) => scalar(self.f_atan(a0(0), &mut s)),
            ("atan", 2) => scalar(self.f_atan2(a0(0), a0(1), &mut s)),
            ("radians", 1) => scalar(self.fb(BinOp::Mul, a0(0), k(PI / 180.0), &mut s)),
            ("degrees", 1) => scalar(self.fb(BinOp::Mul, a0(0), k(180.0 / PI), &mut s)),
            ("min", 2) => scalar(self.fb(BinOp::Min, a0(0), a0(1), &mut s)),
            ("max", 2) => scalar(self.fb(BinOp::Max, a0(0), a0(1), &mut s)),
            ("pow", 2) => scalar(self.f_pow(a0(0), a0(1), &mut s)),
            ("mod", 2) => scalar(self.f_mod(a0(0), a0(1), &mut s)),
            ("step", 2) => {
                let lt = self.fc(CmpOp::Lt, a0(1), a0(0), &mut s);
                scalar(self.fsel(lt, k(0.0), k(1.0), &mut s))
            }
            ("clamp", 3) => {
                let m = self.fb(BinOp::Max, a0(0), a0(1), &mut s);
                scalar(self.fb(BinOp::Min, m, a0(2), &mut s))
            }
            ("mix", 3) => {
                let t = *fa.get(2).and_then(|v| v.first()).unwrap_or(&k(0.0));
                let a = vec_arg(0);
                let b = vec_arg(1);
                let om = self.fb(BinOp::Sub, k(1.0), t, &mut s);
                a.iter()
                    .zip(b.iter())
                    .map(|(&x, &y)| {
                        let p = self.fb(BinOp::Mul, x, om, &mut s);
                        let q = self.fb(BinOp::Mul, y, t, &mut s);
                        self.fb(BinOp::Add, p, q, &mut s)
                    })
                    .collect()
            }
            ("smoothstep", 3) => {
                let (e0, e1, x) = (a0(0), a0(1), a0(2));
                // edges past 2^125 are scaled by 1/4 first (exact), so that
                // e1 − e0 cannot overflow
                let m0 = self.fu(UnOp::Abs, e0, &mut s);
                let m1 = self.fu(UnOp::Abs, e1, &mut s);
                let m = self.fb(BinOp::Max, m0, m1, &mut s);
                let big = self.fc(CmpOp::Ge, m, k(2f64.powi(125)), &mut s);
                let sc = self.fsel(big, k(0.25), k(1.0), &mut s);
                let (e0s, e1s, xs) = (
                    self.fb(BinOp::Mul, e0, sc, &mut s),
                    self.fb(BinOp::Mul, e1, sc, &mut s),
                    self.fb(BinOp::Mul, x, sc, &mut s),
                );
                let num = self.fb(BinOp::Sub, xs, e0s, &mut s);
                let den = self.fb(BinOp::Sub, e1s, e0s, &mut s);
                let t = self.fb(BinOp::Div, num, den, &mut s);
                let t = self.fb(BinOp::Max, t, k(0.0), &mut s);
                let t = self.fb(BinOp::Min, t, k(1.0), &mut s);
                let t2 = self.fb(BinOp::Mul, t, t, &mut s);
                let tt = self.fb(BinOp::Mul, t, k(2.0), &mut s);
                let m = self.fb(BinOp::Sub, k(3.0), tt, &mut s);
                let h = self.fb(BinOp::Mul, t2, m, &mut s);
                let lt = self.fc(CmpOp::Lt, x, e0, &mut s);
                let st = self.fsel(lt, k(0.0), k(1.0), &mut s);
                let same = self.fc(CmpOp::Eq, e0, e1, &mut s);
                scalar(self.fsel(same, st, h, &mut s))
            }
            ("noise", 1) => {
                let p = vec_arg(0);
                let mut l = Vec::new();
                let r = self.noise_in(&p, &mut l);
                self.finish(&mut l, &[r]);
                s.push(r);
                scalar(r)
            }
            ("length", 1) => scalar(self.length_s(&vec_arg(0), &mut s)),
            ("distance", 2) => {
                let d: Vec<Elem> = vec_arg(0)
                    .iter()
                    .zip(vec_arg(1).iter())
                    .map(|(&a, &b)| self.fb(BinOp::Sub, a, b, &mut s))
                    .collect();
                scalar(self.length_s(&d, &mut s))
            }
            ("normalize", 1) => self.normalize_s(&vec_arg(0), &mut s),
            ("faceforward", 2) => {
                let n = vec_arg(0);
                let d = self.dot_s(&n, &vec_arg(1), &mut s);
                let pos = self.fc(CmpOp::Gt, d, k(0.0), &mut s);
                n.iter()
                    .map(|&x| {
                        let nx = self.fu(UnOp::Neg, x, &mut s);
                        self.fsel(pos, nx, x, &mut s)
                    })
                    .collect()
            }
            ("reflect", 2) => self.reflect_s(&vec_arg(0), &vec_arg(1), &mut s),
            ("refract", 3) => {
                let (i, n, eta) = (vec_arg(0), vec_arg(1), a0(2));
                // k = 1 − eta²(1 − d²) as (1 − eta)(1 + eta) + (eta·d)²: no
                // cancellation at grazing incidence (with eta = 1, k = d²
                // exactly, so a ray grazing by a hair keeps its direction)
                let d = self.dot_s(&n, &i, &mut s);
                let ed = self.fb(BinOp::Mul, eta, d, &mut s);
                let ed2 = self.fb(BinOp::Mul, ed, ed, &mut s);
                let om = self.fb(BinOp::Sub, k(1.0), eta, &mut s);
                let op = self.fb(BinOp::Add, k(1.0), eta, &mut s);
                let p = self.fb(BinOp::Mul, om, op, &mut s);
                let kk = self.fb(BinOp::Add, p, ed2, &mut s);
                let tir = self.fc(CmpOp::Lt, kk, k(0.0), &mut s);
                let km = self.fb(BinOp::Max, kk, k(0.0), &mut s);
                let sq = self.fu(UnOp::Sqrt, km, &mut s);
                let c = self.fb(BinOp::Add, ed, sq, &mut s);
                i.iter()
                    .zip(n.iter())
                    .map(|(&a, &b)| {
                        let x = self.fb(BinOp::Mul, eta, a, &mut s);
                        let y = self.fb(BinOp::Mul, c, b, &mut s);
                        let r = self.fb(BinOp::Sub, x, y, &mut s);
                        self.fsel(tir, k(0.0), r, &mut s)
                    })
                    .collect()
            }
            // the C math functions (crate::cmath)
            (n, len) if crate::cmath::handles(n, len) => {
                let xs: Vec<Elem> = (0..len).map(a0).collect();
                self.cmath(n, &xs)
            }
            _ => {
                self.finish(&mut s, &[]);
                let mut d = self.err(
                    E_UNSUPPORTED,
                    format!("the backend does not implement the built-in `{name}` yet"),
                    Some(e),
                );
                d.help = Some("docs/builtins.md lists the built-ins that lower".into());
                return Err(d);
            }
        };
        self.finish(&mut s, &out);
        // into the result format
        let out: Vec<Elem> = out
            .into_iter()
            .map(|x| {
                let c = self.conv(x, F, rb);
                if c != x {
                    self.release_elem(x);
                }
                c
            })
            .collect();
        Ok(Value {
            base: rb,
            dims: if out.len() > 1 { rdims } else { Vec::new() },
            elems: out,
        })
    }

    /// Floor (or ceiling) of a fixed value into format `f`.
    fn fixed_floor(&mut self, x: Elem, xb: Base, f: FixedFmt, ceil: bool) -> Elem {
        let rb = Base::Fixed(f);
        if let Elem::K(v) = x {
            return Elem::K(crate::value::quantize(
                if ceil { v.ceil() } else { v.floor() },
                rb,
            ));
        }
        let Base::Fixed(xf) = xb else { return x };
        // the integer part (one bit more for −x, see below)
        let int_size = (xf.size as i64 - i64::from(xf.exp) + i64::from(ceil))
            .clamp(1, if xf.signed || ceil { 62 } else { 64 }) as u32;
        let ib = Base::Fixed(FixedFmt::new(xf.signed || ceil, int_size, 0));
        // −x needs one more bit than x: −(−2^s) = 2^s (ceil(−8) was −7 in a
        // fixed<15,12> when the negation saturated)
        let nb = Base::Fixed(FixedFmt::new(true, (xf.size + 1).min(62), xf.exp));
        let src = if ceil { self.neg(x, xb, nb) } else { x };
        let sb = if ceil { nb } else { xb };
        let d = self.temp(ib);
        self.emit(Instr::Cvt {
            d,
            a: crate::value::operand(src, sb),
            mode: CvtMode::Wrap,
        });
        if src != x {
            self.release_elem(src);
        }
        let r = if ceil {
            self.neg(Elem::F(d), ib, rb)
        } else {
            self.conv(Elem::F(d), ib, rb)
        };
        if r != Elem::F(d) {
            self.release_elem(Elem::F(d));
        }
        r
    }
}

/// The constants of `noise`'s lattice hash (docs/builtins.md): a coordinate's
/// binary32 bits `b` become `(b ^ b >> 16) · AXIS[axis]` modulo 2^32; a corner's
/// axis hashes are xored, then `h ^= h >> 15; h *= MIX; h ^= h >> 13` and the top
/// 24 bits are the value in [0, 1). Integer steps, the same on the host and the
/// array, and as varied at 1e30 as at 1.
pub mod noise_hash {
    /// Odd multipliers, one per axis.
    pub const AXIS: [u32; 3] = [0x9e37_79b1, 0x85eb_ca77, 0xc2b2_ae3d];
    /// The final mix's multiplier.
    pub const MIX: u32 = 0x27d4_eb2f;
}

/// The arctangent the built-ins and the rasterizer (a sphere's `s` from
/// `atan2`) both lower: |x| ≤ 1 by `1/x`; above tan(π/12), the argument is
/// moved by π/6 (`(t − tan π/6) / (1 + t·tan π/6)`, adding π/6 after); then
/// the odd series to x¹¹, in Horner form over z = t², highest power first.
pub mod atan_approx {
    /// tan(π/12): above it the argument is shifted by π/6.
    pub const TAN_PI_12: f64 = 0.267_949_192_431_122_7;
    /// tan(π/6).
    pub const TAN_PI_6: f64 = 0.577_350_269_189_625_8;
    /// The series' coefficients, highest power first: −1/11, 1/9, …, 1 (times t).
    pub const POLY: [f64; 6] = [
        -1.0 / 11.0,
        1.0 / 9.0,
        -1.0 / 7.0,
        1.0 / 5.0,
        -1.0 / 3.0,
        1.0,
    ];
}
