//! The C math library's functions that have a built-in meaning (`atan2`, `fabs`,
//! `fmod`, `fmin`, `fmax`, `hypot`, `exp2`, `log2`, `log10`, `round`, `trunc`,
//! `copysign`, `sinh`, `cosh`, `tanh`, `cbrt`; docs/builtins.md, "The C math
//! functions"), written once over binary32 element operations ([`Ops`]).
//!
//! The code generator implements [`Ops`] by emitting instructions (or folding a
//! constant operand on the host, in binary32), and [`HostF32`] implements it with
//! Rust's binary32 arithmetic for constant folding ([`crate::consteval`]). Both
//! run the same steps, and every step is an IEEE binary32 operation (or an exact
//! one on the bits), so a constant, a uniform and a varying call give the same
//! bits.

/// A binary operation on binary32 values (IEEE, round to nearest even; `Min` and
/// `Max` give the other operand when one is NaN).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op2 {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
}

/// A unary operation on binary32 values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op1 {
    Neg,
    Abs,
    Floor,
    Sqrt,
}

/// A comparison (false when an operand is NaN).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmp {
    Lt,
    Le,
    Eq,
    Gt,
}

/// An exact operation on the bits of a binary32 value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bits {
    /// The exponent field less the bias, as a float (−127 for zeros and
    /// subnormals): ⌊log2 |x|⌋ for a normal `x`.
    Exponent,
    /// The significand with a zero exponent: the value in [1, 2) with `x`'s
    /// fraction bits.
    Mantissa,
    /// 2^k for an integral `k` in [−126, 127], built in the exponent field.
    Pow2,
    /// `x` with its fraction bits (and sign) cleared: the power of two at or
    /// below |x| for a normal `x`, 0 for a subnormal.
    Pow2Floor,
    /// `x` with the low 12 bits of its significand cleared.
    Hi12,
}

/// The element operations the functions are written over.
pub trait Ops {
    /// A binary32 value (a constant or a per-pixel field).
    type V: Copy;
    /// A comparison's result.
    type M: Copy;
    fn k(&mut self, c: f32) -> Self::V;
    fn bin(&mut self, op: Op2, a: Self::V, b: Self::V) -> Self::V;
    fn un(&mut self, op: Op1, a: Self::V) -> Self::V;
    fn cmp(&mut self, op: Cmp, a: Self::V, b: Self::V) -> Self::M;
    /// `c ? a : b`.
    fn sel(&mut self, c: Self::M, a: Self::V, b: Self::V) -> Self::V;
    fn bits(&mut self, op: Bits, x: Self::V) -> Self::V;
    /// Opens a scope of temporaries (the code generator frees them at
    /// [`Ops::close`]); nothing on the host.
    fn open(&mut self) {}
    /// Closes the innermost scope, keeping `keep`.
    fn close(&mut self, _keep: &[Self::V]) {}
}

/// The functions of this module, with their arity (all take and return float).
pub const FUNCTIONS: [(&str, usize); 16] = [
    ("atan2", 2),
    ("fabs", 1),
    ("fmod", 2),
    ("fmin", 2),
    ("fmax", 2),
    ("hypot", 2),
    ("exp2", 1),
    ("log2", 1),
    ("log10", 1),
    ("round", 1),
    ("trunc", 1),
    ("copysign", 2),
    ("sinh", 1),
    ("cosh", 1),
    ("tanh", 1),
    ("cbrt", 1),
];

/// Whether `name` with `arity` arguments is one of [`FUNCTIONS`].
pub fn handles(name: &str, arity: usize) -> bool {
    FUNCTIONS.iter().any(|&(n, a)| n == name && a == arity)
}

/// Calls the function `name` on `args`; `None` when it is not one of
/// [`FUNCTIONS`] or the arity differs.
pub fn call<O: Ops>(o: &mut O, name: &str, args: &[O::V]) -> Option<O::V> {
    if !handles(name, args.len()) {
        return None;
    }
    let x = args[0];
    let y = args.get(1).copied();
    o.open();
    let r = match (name, y) {
        ("atan2", Some(y2)) => atan2(o, x, y2),
        ("fabs", _) => o.un(Op1::Abs, x),
        ("fmod", Some(b)) => fmod(o, x, b),
        ("fmin", Some(b)) => o.bin(Op2::Min, x, b),
        ("fmax", Some(b)) => o.bin(Op2::Max, x, b),
        ("hypot", Some(b)) => hypot(o, x, b),
        ("exp2", _) => exp2(o, x),
        ("log2", _) => log_base(o, x, Base::Two),
        ("log10", _) => log_base(o, x, Base::Ten),
        ("round", _) => round(o, x),
        ("trunc", _) => trunc(o, x),
        ("copysign", Some(b)) => copysign(o, x, b),
        ("sinh", _) => sinh(o, x),
        ("cosh", _) => cosh(o, x),
        ("tanh", _) => tanh(o, x),
        ("cbrt", _) => cbrt(o, x),
        _ => x,
    };
    o.close(&[r]);
    Some(r)
}

/// Folds a call on binary32 constants (the semantic model's constant folding).
pub fn fold(name: &str, args: &[f32]) -> Option<f32> {
    call(&mut HostF32, name, args)
}

/// `atan(x)` (`y = None`) or `atan(y, x)` folded with the code generator's steps
/// (the built-in `atan`'s), so a constant gets a varying call's bits.
pub fn fold_atan(y: f32, x: Option<f32>) -> f32 {
    let o = &mut HostF32;
    match x {
        Some(x) => atan2(o, y, x),
        None => atan(o, y),
    }
}

/// [`Ops`] in Rust's binary32 arithmetic, for constant folding.
pub struct HostF32;

impl Ops for HostF32 {
    type V = f32;
    type M = bool;
    fn k(&mut self, c: f32) -> f32 {
        c
    }
    fn bin(&mut self, op: Op2, a: f32, b: f32) -> f32 {
        match op {
            Op2::Add => a + b,
            Op2::Sub => a - b,
            Op2::Mul => a * b,
            Op2::Div => a / b,
            // the machine's min/max: a NaN operand gives the other
            Op2::Min => {
                if a.is_nan() {
                    b
                } else if b.is_nan() {
                    a
                } else {
                    a.min(b)
                }
            }
            Op2::Max => {
                if a.is_nan() {
                    b
                } else if b.is_nan() {
                    a
                } else {
                    a.max(b)
                }
            }
        }
    }
    fn un(&mut self, op: Op1, a: f32) -> f32 {
        match op {
            Op1::Neg => -a,
            Op1::Abs => a.abs(),
            Op1::Floor => a.floor(),
            Op1::Sqrt => a.sqrt(),
        }
    }
    fn cmp(&mut self, op: Cmp, a: f32, b: f32) -> bool {
        match op {
            Cmp::Lt => a < b,
            Cmp::Le => a <= b,
            Cmp::Eq => a == b,
            Cmp::Gt => a > b,
        }
    }
    fn sel(&mut self, c: bool, a: f32, b: f32) -> f32 {
        if c { a } else { b }
    }
    fn bits(&mut self, op: Bits, x: f32) -> f32 {
        host_bits(op, x)
    }
}

/// [`Bits`] on a binary32 value (the host side of every implementation).
pub fn host_bits(op: Bits, x: f32) -> f32 {
    let b = x.to_bits();
    match op {
        Bits::Exponent => (((b >> 23) & 0xff) as i32 - 127) as f32,
        Bits::Mantissa => f32::from_bits((b & 0x007f_ffff) | 0x3f80_0000),
        Bits::Pow2 => {
            let e = (x as i32 + 127).clamp(0, 255) as u32;
            f32::from_bits(e << 23)
        }
        Bits::Pow2Floor => f32::from_bits(b & 0x7f80_0000),
        Bits::Hi12 => f32::from_bits(b & 0xffff_f000),
    }
}

// ---------- the steps ----------

fn add<O: Ops>(o: &mut O, a: O::V, b: O::V) -> O::V {
    o.bin(Op2::Add, a, b)
}
fn sub<O: Ops>(o: &mut O, a: O::V, b: O::V) -> O::V {
    o.bin(Op2::Sub, a, b)
}
fn mul<O: Ops>(o: &mut O, a: O::V, b: O::V) -> O::V {
    o.bin(Op2::Mul, a, b)
}
fn div<O: Ops>(o: &mut O, a: O::V, b: O::V) -> O::V {
    o.bin(Op2::Div, a, b)
}
fn mulk<O: Ops>(o: &mut O, a: O::V, c: f32) -> O::V {
    let c = o.k(c);
    o.bin(Op2::Mul, a, c)
}
fn addk<O: Ops>(o: &mut O, a: O::V, c: f32) -> O::V {
    let c = o.k(c);
    o.bin(Op2::Add, a, c)
}
fn cmpk<O: Ops>(o: &mut O, op: Cmp, a: O::V, c: f32) -> O::M {
    let c = o.k(c);
    o.cmp(op, a, c)
}
/// `a` negated where `c` holds.
fn neg_if<O: Ops>(o: &mut O, c: O::M, a: O::V) -> O::V {
    let n = o.un(Op1::Neg, a);
    o.sel(c, n, a)
}
/// Horner, highest coefficient first.
fn poly<O: Ops>(o: &mut O, x: O::V, coefs: &[f64]) -> O::V {
    let mut acc = o.k(coefs.first().copied().unwrap_or(0.0) as f32);
    for &c in coefs.iter().skip(1) {
        let m = mul(o, acc, x);
        acc = addk(o, m, c as f32);
    }
    acc
}
/// `v · 2^k` for an integral `k` in [−252, 254], as two factors (so that a
/// subnormal or the largest result rounds once).
fn ldexp<O: Ops>(o: &mut O, v: O::V, kk: O::V) -> O::V {
    let h = mulk(o, kk, 0.5);
    let k1 = o.un(Op1::Floor, h);
    let k2 = sub(o, kk, k1);
    let s1 = o.bits(Bits::Pow2, k1);
    let s2 = o.bits(Bits::Pow2, k2);
    let y = mul(o, v, s1);
    mul(o, y, s2)
}

/// `e^x = 2^k · p` for `x` in [0, 89.5]: `k` = round(x / ln 2), `r = x − k·ln 2`
/// (ln 2 in a part of 9 significant bits, so `k` times it is exact, and the
/// binary32 nearest the rest), `p` the Taylor polynomial of e^r to r⁸
/// (|r| ≤ 0.35: the series' remainder is below 2⁻³⁴).
fn exp_parts<O: Ops>(o: &mut O, x: O::V) -> (O::V, O::V) {
    let t = mulk(o, x, std::f32::consts::LOG2_E);
    let t = addk(o, t, 0.5);
    let kk = o.un(Op1::Floor, t);
    let a = mulk(o, kk, 355.0 / 512.0);
    let r = sub(o, x, a);
    let b = mulk(o, kk, -2.121_944_4e-4);
    let r = sub(o, r, b);
    let p = poly(
        o,
        r,
        &[
            1.0 / 40320.0,
            1.0 / 5040.0,
            1.0 / 720.0,
            1.0 / 120.0,
            1.0 / 24.0,
            1.0 / 6.0,
            0.5,
            1.0,
            1.0,
        ],
    );
    (kk, p)
}

/// 2^x: `x` held to [−151, 128 − 2⁻¹⁷] (below, the result rounds to 0; above,
/// it saturates at 2^(128 − 2⁻¹⁷) = 3.40280e38, finite), `k` = round(x), `f = x −
/// k` exact in [−½, ½], 2^f the Taylor polynomial of e^(f·ln 2) to f⁸ (its
/// remainder below 2⁻³⁰), then `2^k` as two factors.
fn exp2<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let lo = o.k(-151.0);
    let x = o.bin(Op2::Max, x, lo);
    let hi = o.k(128.0 - 1.0 / 131_072.0);
    let x = o.bin(Op2::Min, x, hi);
    let t = addk(o, x, 0.5);
    let kk = o.un(Op1::Floor, t);
    let f = sub(o, x, kk);
    let l = std::f64::consts::LN_2;
    let mut c = [0.0f64; 9];
    let mut term = 1.0;
    for (n, slot) in c.iter_mut().rev().enumerate() {
        *slot = term;
        term *= l / (n + 1) as f64;
    }
    let p = poly(o, f, &c);
    ldexp(o, p, kk)
}

/// The base of a logarithm.
#[derive(Clone, Copy)]
enum Base {
    Two,
    Ten,
}

/// log2 x or log10 x: `x = m · 2^e` with `m` in [√½, √2] (a subnormal scaled by
/// 2²³ first), `t = (m − 1)/(m + 1)`, log m = 2·atanh t, an odd series in `t` to
/// t¹¹ (|t| ≤ 0.172: its remainder is below 2⁻³³) with 1/ln b folded into the
/// coefficients; log2 x = e + t·Q(t²) (e exact), log10 x = e·c_hi + (e·c_lo +
/// t·Q(t²)) with log10 2 = c_hi + c_lo, c_hi of 16 bits (so e·c_hi is exact).
/// log(x ≤ 0) = −∞.
fn log_base<O: Ops>(o: &mut O, x: O::V, base: Base) -> O::V {
    let min = f32::MIN_POSITIVE;
    let sub_n = cmpk(o, Cmp::Lt, x, min);
    let xs = mulk(o, x, 8_388_608.0);
    let xw = o.sel(sub_n, xs, x);
    let a23 = o.k(23.0);
    let z0 = o.k(0.0);
    let adj = o.sel(sub_n, a23, z0);
    let e = o.bits(Bits::Exponent, xw);
    let m = o.bits(Bits::Mantissa, xw);
    let e = sub(o, e, adj);
    let big = cmpk(o, Cmp::Gt, m, std::f32::consts::SQRT_2);
    let mh = mulk(o, m, 0.5);
    let m = o.sel(big, mh, m);
    let e1 = addk(o, e, 1.0);
    let e = o.sel(big, e1, e);
    let num = addk(o, m, -1.0);
    let den = addk(o, m, 1.0);
    let t = div(o, num, den);
    let z = mul(o, t, t);
    let inv_ln = match base {
        Base::Two => 1.0 / std::f64::consts::LN_2,
        Base::Ten => 1.0 / std::f64::consts::LN_10,
    };
    let coefs: Vec<f64> = [11.0, 9.0, 7.0, 5.0, 3.0, 1.0]
        .iter()
        .map(|d| 2.0 / d * inv_ln)
        .collect();
    let q = poly(o, z, &coefs);
    let lm = mul(o, q, t);
    let r = match base {
        Base::Two => add(o, e, lm),
        Base::Ten => {
            // log10 2 = 0.301025390625 (19728 / 2^16) + the rest
            let c_hi: f32 = 19_728.0 / 65_536.0;
            let c_lo = (std::f64::consts::LOG10_2 - f64::from(c_hi)) as f32;
            let a = mulk(o, e, c_hi);
            let b = mulk(o, e, c_lo);
            let b = add(o, b, lm);
            add(o, a, b)
        }
    };
    let le0 = cmpk(o, Cmp::Le, x, 0.0);
    let ninf = o.k(f32::NEG_INFINITY);
    o.sel(le0, ninf, r)
}

/// Round half away from zero: `f = ⌊|x|⌋`, up by one where |x| − f ≥ ½ (exact;
/// |x| + ½ would round 0.49999997 up to 1), the sign put back.
fn round<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = o.un(Op1::Abs, x);
    let f = o.un(Op1::Floor, a);
    let d = sub(o, a, f);
    let up = cmpk(o, Cmp::Lt, d, 0.5);
    let f1 = addk(o, f, 1.0);
    let r = o.sel(up, f, f1);
    let neg = cmpk(o, Cmp::Lt, x, 0.0);
    neg_if(o, neg, r)
}

/// Toward zero: ⌊|x|⌋ with the sign put back.
fn trunc<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = o.un(Op1::Abs, x);
    let f = o.un(Op1::Floor, a);
    let neg = cmpk(o, Cmp::Lt, x, 0.0);
    neg_if(o, neg, f)
}

/// |x| with the sign of `y`; a zero `y` counts as positive (its sign is not
/// looked at, as `atan(y, x)` does not).
fn copysign<O: Ops>(o: &mut O, x: O::V, y: O::V) -> O::V {
    let a = o.un(Op1::Abs, x);
    let neg = cmpk(o, Cmp::Lt, y, 0.0);
    neg_if(o, neg, a)
}

/// √(x² + y²) as p·√(u² + v²) with `p` the power of two at or below
/// max(|x|, |y|) (at least 2⁻¹²⁶), u = x/p and v = y/p exact: no overflow or
/// underflow for finite arguments (a result past the largest binary32 is +∞);
/// `hypot(0, 0) = 0`, `hypot(±∞, y) = +∞`.
fn hypot<O: Ops>(o: &mut O, x: O::V, y: O::V) -> O::V {
    let ax = o.un(Op1::Abs, x);
    let ay = o.un(Op1::Abs, y);
    let m = o.bin(Op2::Max, ax, ay);
    let p = o.bits(Bits::Pow2Floor, m);
    let pmin = o.k(f32::MIN_POSITIVE);
    let p = o.bin(Op2::Max, p, pmin);
    let one = o.k(1.0);
    let inv = div(o, one, p);
    let u = mul(o, x, inv);
    let v = mul(o, y, inv);
    let uu = mul(o, u, u);
    let vv = mul(o, v, v);
    let d = add(o, uu, vv);
    let r = o.un(Op1::Sqrt, d);
    let r = mul(o, p, r);
    let zero = cmpk(o, Cmp::Eq, m, 0.0);
    let z = o.k(0.0);
    let r = o.sel(zero, z, r);
    let inf = cmpk(o, Cmp::Gt, m, f32::MAX);
    let pinf = o.k(f32::INFINITY);
    o.sel(inf, pinf, r)
}

/// sinh a for a in [0, 1): a + a·(z·Q(z)), z = a², the Taylor series to a¹³
/// (its remainder below 2⁻⁴⁰).
fn sinh_series<O: Ops>(o: &mut O, a: O::V) -> O::V {
    let z = mul(o, a, a);
    let q = poly(
        o,
        z,
        &[
            1.0 / 6_227_020_800.0,
            1.0 / 39_916_800.0,
            1.0 / 362_880.0,
            1.0 / 5040.0,
            1.0 / 120.0,
            1.0 / 6.0,
        ],
    );
    let zq = mul(o, z, q);
    let c = mul(o, a, zq);
    add(o, a, c)
}

/// |x| held to [0, `cap`] (a NaN gives 0).
fn held<O: Ops>(o: &mut O, x: O::V, cap: f32) -> O::V {
    let a = o.un(Op1::Abs, x);
    let z = o.k(0.0);
    let a = o.bin(Op2::Max, a, z);
    let c = o.k(cap);
    o.bin(Op2::Min, a, c)
}

/// `(e^a / 2, e^−a / 2)` for `a` in [0, 89.5], each scaled by two factors.
fn half_exps<O: Ops>(o: &mut O, a: O::V) -> (O::V, O::V) {
    let (kk, p) = exp_parts(o, a);
    let ph = mulk(o, p, 0.5);
    let hi = ldexp(o, ph, kk);
    let h = o.k(0.5);
    let ip = div(o, h, p);
    let nk = o.un(Op1::Neg, kk);
    let lo = ldexp(o, ip, nk);
    (hi, lo)
}

/// sinh x: the series below |x| = 1, e^|x|/2 − e^−|x|/2 above; |x| held to
/// 89.5 and the result to ±3.4028235e38 (it saturates, never ±∞); odd; a NaN
/// gives 0.
fn sinh<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = held(o, x, 89.5);
    o.open();
    let s = sinh_series(o, a);
    o.close(&[s]);
    o.open();
    let (hi, lo) = half_exps(o, a);
    let b = sub(o, hi, lo);
    o.close(&[b]);
    let small = cmpk(o, Cmp::Lt, a, 1.0);
    let r = o.sel(small, s, b);
    let mx = o.k(f32::MAX);
    let r = o.bin(Op2::Min, r, mx);
    let neg = cmpk(o, Cmp::Lt, x, 0.0);
    neg_if(o, neg, r)
}

/// cosh x = e^|x|/2 + e^−|x|/2; |x| held to 89.5, the result to 3.4028235e38;
/// `cosh(0) = 1`; a NaN gives 1.
fn cosh<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = held(o, x, 89.5);
    let (hi, lo) = half_exps(o, a);
    let r = add(o, hi, lo);
    let mx = o.k(f32::MAX);
    o.bin(Op2::Min, r, mx)
}

/// tanh x = (E − 1/E)/(E + 1/E), E = e^|x|, with 2·(the sinh series) as the
/// numerator below |x| = 1; |x| held to 10 (tanh rounds to ±1 from 9.01);
/// odd; a NaN gives 0.
fn tanh<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = held(o, x, 10.0);
    o.open();
    let s = sinh_series(o, a);
    let s2 = mulk(o, s, 2.0);
    o.close(&[s2]);
    let (kk, p) = exp_parts(o, a);
    let sc = o.bits(Bits::Pow2, kk);
    let e = mul(o, p, sc);
    let one = o.k(1.0);
    let ie = div(o, one, e);
    let den = add(o, e, ie);
    let nb = sub(o, e, ie);
    let small = cmpk(o, Cmp::Lt, a, 1.0);
    let num = o.sel(small, s2, nb);
    let r = div(o, num, den);
    let neg = cmpk(o, Cmp::Lt, x, 0.0);
    neg_if(o, neg, r)
}

/// ∛x: |x| = w · 2^(3q) with w in [1, 8) (a subnormal scaled by 2²⁴ first), a
/// quadratic first guess (3.7 % off), three Newton steps y ← y − (y − w/y²)/3,
/// then 2^q; odd; `cbrt(0) = 0`, ±∞ and NaN come back as they are.
fn cbrt<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = o.un(Op1::Abs, x);
    let sub_n = cmpk(o, Cmp::Lt, a, f32::MIN_POSITIVE);
    let as_ = mulk(o, a, 16_777_216.0);
    let aw = o.sel(sub_n, as_, a);
    let a8 = o.k(8.0);
    let z0 = o.k(0.0);
    let adj = o.sel(sub_n, a8, z0);
    let e = o.bits(Bits::Exponent, aw);
    let m = o.bits(Bits::Mantissa, aw);
    let three = o.k(3.0);
    let q = div(o, e, three);
    let q = o.un(Op1::Floor, q);
    let q3 = mulk(o, q, 3.0);
    let r = sub(o, e, q3);
    let s = o.bits(Bits::Pow2, r);
    let w = mul(o, m, s);
    let mut y = poly(
        o,
        w,
        &[
            -0.012_729_197_962_960_435,
            0.247_820_417_753_641_8,
            0.801_608_960_214_806_7,
        ],
    );
    for _ in 0..3 {
        o.open();
        let y2 = mul(o, y, y);
        let qv = div(o, w, y2);
        let d = sub(o, y, qv);
        let d3 = mulk(o, d, 1.0 / 3.0);
        y = sub(o, y, d3);
        o.close(&[y]);
    }
    let qa = sub(o, q, adj);
    let sc = o.bits(Bits::Pow2, qa);
    let res = mul(o, y, sc);
    let neg = cmpk(o, Cmp::Lt, x, 0.0);
    let res = neg_if(o, neg, res);
    let zero = cmpk(o, Cmp::Eq, a, 0.0);
    let z = o.k(0.0);
    let res = o.sel(zero, z, res);
    let fin = cmpk(o, Cmp::Le, a, f32::MAX);
    o.sel(fin, res, x)
}

// ---------- atan2 and fmod: the steps of `atan(y, x)` and `mod` ----------

/// tan(π/12): above it the argument is shifted by π/6.
const TAN_PI_12: f64 = 0.267_949_192_431_122_7;
/// tan(π/6).
const TAN_PI_6: f64 = 0.577_350_269_189_625_8;
/// The series' coefficients, highest power first: −1/11, 1/9, …, 1 (times t).
const ATAN_POLY: [f64; 6] = [
    -1.0 / 11.0,
    1.0 / 9.0,
    -1.0 / 7.0,
    1.0 / 5.0,
    -1.0 / 3.0,
    1.0,
];
const PI: f64 = std::f32::consts::PI as f64;

/// atan x (the code generator's `atan`, step for step): 1/|x| above 1, a shift
/// by π/6 above tan(π/12), a degree-11 odd series.
fn atan<O: Ops>(o: &mut O, x: O::V) -> O::V {
    let a = o.un(Op1::Abs, x);
    let inv = cmpk(o, Cmp::Gt, a, 1.0);
    let one = o.k(1.0);
    let r = div(o, one, a);
    let t = o.sel(inv, r, a);
    let big = cmpk(o, Cmp::Gt, t, TAN_PI_12 as f32);
    let c = TAN_PI_6 as f32;
    let ck = o.k(c);
    let num = sub(o, t, ck);
    let m = mulk(o, t, c);
    let den = addk(o, m, 1.0);
    let q = div(o, num, den);
    let t = o.sel(big, q, t);
    let z = mul(o, t, t);
    let p = poly(o, z, &ATAN_POLY);
    let p = mul(o, p, t);
    let p6 = addk(o, p, (PI / 6.0) as f32);
    let p = o.sel(big, p6, p);
    let hp = o.k(std::f32::consts::FRAC_PI_2);
    let pi2 = sub(o, hp, p);
    let p = o.sel(inv, pi2, p);
    let neg = cmpk(o, Cmp::Lt, x, 0.0);
    neg_if(o, neg, p)
}

/// `atan2(y, x)`: the steps of the built-in `atan(y, x)` (docs/builtins.md), so
/// the two give the same bits: atan(y/x) moved to the right quadrant,
/// `atan2(0, 0) = 0`, the sign of a zero `y` not looked at.
fn atan2<O: Ops>(o: &mut O, y: O::V, x: O::V) -> O::V {
    let q = div(o, y, x);
    o.open();
    let a = atan(o, q);
    o.close(&[a]);
    let yneg = cmpk(o, Cmp::Lt, y, 0.0);
    let mpi = o.k(-PI as f32);
    let ppi = o.k(PI as f32);
    let off = o.sel(yneg, mpi, ppi);
    let ao = add(o, a, off);
    let xneg = cmpk(o, Cmp::Lt, x, 0.0);
    let r = o.sel(xneg, ao, a);
    let x0 = cmpk(o, Cmp::Eq, x, 0.0);
    let y0 = cmpk(o, Cmp::Eq, y, 0.0);
    let z = o.k(0.0);
    let r0 = o.sel(y0, z, r);
    o.sel(x0, r0, r)
}

/// One exact remainder step of `mod` for `r ≥ 0`, `d > 0` (docs/numerics.md):
/// `r − q·d`, `q = min(⌊r/d⌋, 2²⁴)`, the product held as `hi + lo` (Dekker's,
/// the factors split by masking), a `q` one too large put back by adding `d`.
fn mod_step<O: Ops>(o: &mut O, r: O::V, d: O::V) -> O::V {
    let q = div(o, r, d);
    let q = o.un(Op1::Floor, q);
    let cap = o.k(16_777_216.0);
    let q = o.bin(Op2::Min, q, cap);
    let qs = mulk(o, q, 1.0 / 4096.0);
    let qs = o.un(Op1::Floor, qs);
    let qh = mulk(o, qs, 4096.0);
    let ql = sub(o, q, qh);
    let dh = o.bits(Bits::Hi12, d);
    let dl = sub(o, d, dh);
    let hi = mul(o, q, d);
    let hh = mul(o, qh, dh);
    let lo = sub(o, hh, hi);
    let t1 = mul(o, qh, dl);
    let lo = add(o, lo, t1);
    let t2 = mul(o, ql, dh);
    let lo = add(o, lo, t2);
    let t3 = mul(o, ql, dl);
    let lo = add(o, lo, t3);
    let t = sub(o, r, hi);
    let t = sub(o, t, lo);
    let neg = cmpk(o, Cmp::Lt, t, 0.0);
    let up = add(o, t, d);
    o.sel(neg, up, t)
}

/// C's `fmod(a, b)`: the remainder of |a| by |b| (the steps of the built-in
/// `mod` on non-negative arguments: exact while |a/b| < 2⁴⁷, held in [0, |b|]
/// beyond) with the sign of `a` (C's truncated remainder, where `mod` takes
/// `b`'s); `fmod(a, 0) = a`, as `mod(a, 0) = a`.
fn fmod<O: Ops>(o: &mut O, a: O::V, b: O::V) -> O::V {
    let bb = o.un(Op1::Abs, b);
    let r = o.un(Op1::Abs, a);
    let q0 = div(o, r, bb);
    let mx = o.k(f32::MAX);
    let q0 = o.bin(Op2::Min, q0, mx);
    let e = o.bits(Bits::Exponent, q0);
    let m = addk(o, e, -23.0);
    let z = o.k(0.0);
    let m = o.bin(Op2::Max, m, z);
    let mh = mulk(o, m, 0.5);
    let m1 = o.un(Op1::Floor, mh);
    let m2 = sub(o, m, m1);
    let s1 = o.bits(Bits::Pow2, m1);
    let s2 = o.bits(Bits::Pow2, m2);
    let d = mul(o, bb, s1);
    let d = mul(o, d, s2);
    o.open();
    let r = mod_step(o, r, d);
    o.close(&[r]);
    o.open();
    let r = mod_step(o, r, bb);
    o.close(&[r]);
    let r = o.bin(Op2::Max, r, z);
    let r = o.bin(Op2::Min, r, bb);
    let neg = cmpk(o, Cmp::Lt, a, 0.0);
    let r = neg_if(o, neg, r);
    let b0 = cmpk(o, Cmp::Eq, b, 0.0);
    o.sel(b0, a, r)
}

#[cfg(test)]
mod tests {
    use super::fold;

    #[test]
    fn exact_cases_fold_exactly() {
        let f = |n: &str, a: &[f32]| fold(n, a).expect("folds");
        assert_eq!(f("exp2", &[10.0]), 1024.0);
        assert_eq!(f("exp2", &[-149.0]), f32::from_bits(1));
        assert_eq!(f("log2", &[0.125]), -3.0);
        assert_eq!(f("log2", &[0.0]), f32::NEG_INFINITY);
        assert_eq!(f("log10", &[-1.0]), f32::NEG_INFINITY);
        assert_eq!(f("round", &[0.499_999_97]), 0.0);
        assert_eq!(f("round", &[-2.5]), -3.0);
        assert_eq!(f("round", &[8_388_609.0]), 8_388_609.0);
        assert_eq!(f("trunc", &[-2.7]), -2.0);
        assert_eq!(f("copysign", &[3.0, -0.5]), -3.0);
        assert_eq!(f("fmod", &[-7.0, 3.0]), -1.0);
        assert_eq!(f("fmod", &[7.0, -3.0]), 1.0);
        assert_eq!(f("fmod", &[1e10, 3.0]), 1.0);
        assert_eq!(f("fmod", &[7.25, 0.0]), 7.25);
        assert_eq!(f("hypot", &[3e30, 4e30]), 5e30);
        assert_eq!(f("hypot", &[0.0, 0.0]), 0.0);
        assert_eq!(f("cbrt", &[-27.0]), -3.0);
        assert_eq!(f("cbrt", &[0.0]), 0.0);
        assert_eq!(f("cosh", &[0.0]), 1.0);
        assert_eq!(f("sinh", &[1e3]), f32::MAX);
        assert_eq!(f("tanh", &[-20.0]), -1.0);
        assert_eq!(f("atan2", &[0.0, 0.0]), 0.0);
        assert_eq!(f("fmin", &[f32::NAN, 2.0]), 2.0);
        assert!(fold("exp2", &[1.0, 2.0]).is_none());
        assert!(fold("frobnicate", &[1.0]).is_none());
    }
}
