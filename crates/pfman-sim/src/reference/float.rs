//! Reference narrow floating point, held as bit patterns.
//!
//! A format `(e, f)` (1 ≤ e ≤ 8 exponent bits, 1 ≤ f ≤ 23 fraction bits) lays a value
//! out IEEE-style in the low `1 + e + f` bits of a field: sign, biased exponent
//! (bias `2^(e−1) − 1`), fraction. Exponent field 0 holds ±0 and subnormals, all ones
//! holds ±∞ (fraction 0) and NaN (fraction ≠ 0). `(8, 23)` is IEEE single.
//!
//! Decoding is exact ([`FlFmt::classify`], into a [`Big`] mantissa and a power of
//! two). Encoding rounds an exact rational once, to nearest with ties to even, with
//! gradual underflow and overflow to ∞ ([`round_exact`]). Conversions between formats
//! and between fixed and float go through those two exact steps and never through a
//! machine float.
//!
//! # Why `+ − × ÷ √` may be computed in `f64` and then rounded
//!
//! The arithmetic operations decode both operands to `f64` (exact: every value of
//! every format here is an `f64`), compute in `f64`, and round that result once to the
//! format. The result is what rounding the *exact* result would give. Let the target
//! have `p = f + 1 ≤ 24` bits of precision. Round-to-nearest-even into the target is a
//! step function whose steps change only at the target's *midpoints* (halfway between
//! neighbouring target values, and the overflow threshold `max + ulp/2`); each midpoint
//! has at most `p + 1 ≤ 25` significant bits and lies far inside `f64`'s normal range,
//! so it is an `f64`. `f64` rounding is monotone, fixes every `f64`, and moves a value
//! by at most a relative `2^−53`. Hence the `f64` result lies between the same two
//! midpoints as the exact result `r` — and so rounds to the same target value — unless
//! `r` is within a relative `2^−53` of a midpoint `m` without being equal to it
//! (equality is fine: then the `f64` result is `m` itself and the tie breaks the same
//! way). That never happens:
//! - `×`: the exact product of two `p`-bit significands has `≤ 2p ≤ 48` bits, so the
//!   `f64` product is exact (no `f64` underflow either: the smallest product,
//!   `2^−149·2^−149`, is far above `2^−1074`).
//! - `+`, `−`: if the exact sum is not an `f64`, the operands' bits span more than 53
//!   places, so the smaller `b` satisfies `|b| < 2^(p+1−53)·|a| ≤ 2^−28·|a|`; the sum is
//!   then within `|b|` of the target value `a`, while every midpoint is at least a
//!   quarter of `ulp(a)` from `a` (a half above it; a quarter below a power of two),
//!   and `ulp(a)/4 ≥ 2^−(p+2)·|a| ≥ 2^−26·|a|` — so `r` stays more than
//!   `(2^−26 − 2^−28)·|a| > 2^−27·|a|` from any midpoint.
//! - `÷`: with `a = A·2^x`, `b = B·2^y`, `m = M·2^z` (`A, B < 2^p`, `M < 2^(p+1)`
//!   integers), `a − m·b` is a nonzero multiple of `2^min(x, y+z)`, which makes
//!   `|a/b − m| / |m| = |a − m·b| / |m·b|` at least `1/(M·B) > 2^−(2p+1) ≥ 2^−49`
//!   (when the minimum is `y + z`) or about `2^−p` (when it is `x`, since then
//!   `|m·b| ≈ |a| < 2^(p+x)`).
//! - `√`: `a − m²` is a nonzero multiple of `2^min(x, 2z)`, and
//!   `|√a − m| / m = |a − m²| / (m(√a + m)) ≈ |a − m²| / 2m²`, at least
//!   `1/(2M²) > 2^−(2p+3) ≥ 2^−51`, or about `2^−(p+1)` in the other case.
//!
//! These are the bounds behind Figueroa's "53 ≥ 2p + 2" rule ("When is double rounding
//! innocuous?", 1995); the argument above needs no "no underflow" assumption because
//! it only uses that midpoints are `f64`s with few bits, which subnormal midpoints are
//! too. The unit tests check it exhaustively on an 8-bit format against exact rational
//! rounding.

use super::big::Big;
use super::fixed::{Exact, FixFmt, Overflow, to_fixed};
use std::cmp::Ordering;

/// A float format: `e` exponent bits, `f` fraction bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FlFmt {
    /// Exponent bits, 1–8.
    pub e: u32,
    /// Fraction bits, 1–23.
    pub f: u32,
}

/// IEEE single precision.
pub const F32: FlFmt = FlFmt { e: 8, f: 23 };

/// What a bit pattern holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Class {
    /// Not a number.
    Nan,
    /// ±∞ (`true` = negative).
    Inf(bool),
    /// `(−1)^neg · mant · 2^exp`; `mant = 0` is a signed zero.
    Finite {
        /// Sign.
        neg: bool,
        /// Integer significand (hidden bit included for normals).
        mant: u64,
        /// Power of two of the significand's unit.
        exp: i64,
    },
}

impl FlFmt {
    /// Total width `1 + e + f`.
    pub fn width(&self) -> u32 {
        1 + self.e + self.f
    }
    /// Exponent bias `2^(e−1) − 1`.
    pub fn bias(&self) -> i64 {
        (1i64 << (self.e - 1)) - 1
    }
    /// Largest biased exponent field (all ones): ∞ and NaN.
    fn exp_all_ones(&self) -> u64 {
        (1u64 << self.e) - 1
    }
    /// The exponent of a normal value's unit in the last place, for biased field 1
    /// (also the subnormals' unit): `1 − bias − f`.
    fn min_quantum(&self) -> i64 {
        1 - self.bias() - i64::from(self.f)
    }
    fn sign_bit(&self) -> u64 {
        1u64 << (self.e + self.f)
    }
    /// The canonical NaN this module produces: sign 0, exponent all ones, only the
    /// fraction's top bit set (a quiet NaN; IEEE single's is `0x7FC0_0000`).
    pub fn nan(&self) -> u64 {
        (self.exp_all_ones() << self.f) | (1u64 << (self.f - 1))
    }
    /// ±∞.
    pub fn inf(&self, neg: bool) -> u64 {
        (self.exp_all_ones() << self.f) | if neg { self.sign_bit() } else { 0 }
    }
    /// ±0.
    pub fn zero(&self, neg: bool) -> u64 {
        if neg { self.sign_bit() } else { 0 }
    }
    /// The largest finite value.
    pub fn max_finite(&self, neg: bool) -> u64 {
        (((self.exp_all_ones() - 1) << self.f) | ((1u64 << self.f) - 1))
            | if neg { self.sign_bit() } else { 0 }
    }

    /// Decode the low `1 + e + f` bits of a word.
    pub fn classify(&self, word: u64) -> Class {
        let neg = (word >> (self.e + self.f)) & 1 == 1;
        let be = (word >> self.f) & self.exp_all_ones();
        let frac = word & ((1u64 << self.f) - 1);
        if be == self.exp_all_ones() {
            if frac == 0 {
                Class::Inf(neg)
            } else {
                Class::Nan
            }
        } else if be == 0 {
            Class::Finite {
                neg,
                mant: frac,
                exp: self.min_quantum(),
            }
        } else {
            Class::Finite {
                neg,
                mant: frac | (1u64 << self.f),
                exp: self.min_quantum() + be as i64 - 1,
            }
        }
    }

    /// Whether the word is a NaN.
    pub fn is_nan(&self, word: u64) -> bool {
        self.classify(word) == Class::Nan
    }

    /// The exact value as an `f64` (every value of every format is one).
    pub fn to_f64(&self, word: u64) -> f64 {
        match self.classify(word) {
            Class::Nan => f64::NAN,
            Class::Inf(neg) => {
                if neg {
                    f64::NEG_INFINITY
                } else {
                    f64::INFINITY
                }
            }
            Class::Finite { neg, mant, exp } => {
                // mant < 2^24 and 2^exp are both exact f64s, so is their product.
                let v = mant as f64 * pow2_f64(exp);
                if neg { -v } else { v }
            }
        }
    }

    /// The exact value of a finite word; `None` for ∞ and NaN. Zero's sign is lost.
    pub fn exact(&self, word: u64) -> Option<Exact> {
        match self.classify(word) {
            Class::Finite { neg, mant, exp } => {
                let m = Big::from_u128(u128::from(mant));
                Some(Exact::dyadic(if neg { m.neg() } else { m }, exp))
            }
            _ => None,
        }
    }
}

/// 2^k as an `f64` for the small range float formats need (|k| ≤ 1000).
fn pow2_f64(k: i64) -> f64 {
    let mut v = 1.0f64;
    if k >= 0 {
        for _ in 0..k {
            v *= 2.0;
        }
    } else {
        for _ in 0..(-k) {
            v *= 0.5;
        }
    }
    v
}

/// Round an exact value into a float format, to nearest with ties to even.
/// `neg_zero` gives the sign of a zero result (the exact value carries no sign when
/// it is zero); a nonzero value that rounds to zero keeps its own sign.
pub fn round_exact(v: &Exact, fmt: FlFmt, neg_zero: bool) -> u64 {
    if v.is_zero() {
        return fmt.zero(neg_zero);
    }
    let neg = v.num.is_negative();
    let mag = Exact {
        num: v.num.abs(),
        den: v.den.clone(),
        exp: v.exp,
    };
    // E = floor(log2 |v|), found from bit lengths and fixed up by exact comparison.
    let mut e_floor = mag.num.bit_len() as i64 - mag.den.bit_len() as i64 + mag.exp;
    let ge_pow2 = |k: i64| mag.cmp_exact(&Exact::dyadic(Big::from_u128(1), k)) != Ordering::Less;
    while !ge_pow2(e_floor) {
        e_floor -= 1;
    }
    while ge_pow2(e_floor + 1) {
        e_floor += 1;
    }
    let f = i64::from(fmt.f);
    // Overflow: anything ≥ 2^(emax+1) is beyond max + ulp/2 ... handled below by the
    // rounded significand; here only cap absurd magnitudes before shifting.
    if e_floor > fmt.bias() + 2 {
        return fmt.inf(neg);
    }
    // Unit in the last place of the result: normal binade or the subnormal spacing.
    let q = (e_floor - f).max(fmt.min_quantum());
    let unit = FixFmt {
        signed: false,
        bits: 64,
        exp: 0,
    };
    let scaled = Exact {
        num: mag.num.clone(),
        den: mag.den.clone(),
        exp: mag.exp - q,
    };
    // round(|v| / 2^q): at most 2^(f+1), far inside 64 bits.
    let mut r = to_fixed(&scaled, unit, Overflow::Saturate);
    let mut q = q;
    if r == 1u64 << (f + 1) {
        r >>= 1;
        q += 1;
    }
    if r == 0 {
        return fmt.zero(neg);
    }
    let sign = if neg { fmt.sign_bit() } else { 0 };
    if r < (1u64 << f) {
        // subnormal (only possible at the smallest quantum)
        return sign | r;
    }
    let be = q - fmt.min_quantum() + 1;
    if be >= fmt.exp_all_ones() as i64 {
        return fmt.inf(neg);
    }
    sign | ((be as u64) << fmt.f) | (r - (1u64 << f))
}

/// Round an `f64` into a float format (NaN → the canonical NaN).
pub fn from_f64(x: f64, fmt: FlFmt) -> u64 {
    if x.is_nan() {
        return fmt.nan();
    }
    if x.is_infinite() {
        return fmt.inf(x < 0.0);
    }
    let bits = x.to_bits();
    let neg = bits >> 63 == 1;
    let be = ((bits >> 52) & 0x7FF) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let (mant, exp) = if be == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), be - 1075)
    };
    let m = Big::from_u128(u128::from(mant));
    round_exact(&Exact::dyadic(if neg { m.neg() } else { m }, exp), fmt, neg)
}

/// Binary operations computed in `f64` and rounded once (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FBin {
    /// a + b
    Add,
    /// a − b
    Sub,
    /// a × b
    Mul,
    /// a ÷ b
    Div,
}

/// `a op b` in format `fmt`. NaN results are the canonical NaN.
pub fn binop(op: FBin, a: u64, b: u64, fmt: FlFmt) -> u64 {
    let (x, y) = (fmt.to_f64(a), fmt.to_f64(b));
    let r = match op {
        FBin::Add => x + y,
        FBin::Sub => x - y,
        FBin::Mul => x * y,
        FBin::Div => x / y,
    };
    from_f64(r, fmt)
}

/// √a (√−0 = −0, √ of a negative number is NaN).
pub fn sqrt(a: u64, fmt: FlFmt) -> u64 {
    from_f64(fmt.to_f64(a).sqrt(), fmt)
}

/// ⌊a⌋ (−0 stays −0, −0.5 → −1, NaN → NaN, ±∞ stay).
pub fn floor(a: u64, fmt: FlFmt) -> u64 {
    from_f64(fmt.to_f64(a).floor(), fmt)
}

/// −a: flips the sign bit (of NaNs too).
pub fn neg(a: u64, fmt: FlFmt) -> u64 {
    (a ^ fmt.sign_bit()) & super::fixed::mask(fmt.width())
}

/// |a|: clears the sign bit.
pub fn abs(a: u64, fmt: FlFmt) -> u64 {
    a & !fmt.sign_bit() & super::fixed::mask(fmt.width())
}

/// IEEE comparison: `None` when either is NaN (unordered), else the order
/// (−0 = +0).
pub fn compare(a: u64, b: u64, fmt: FlFmt) -> Option<Ordering> {
    fmt.to_f64(a).partial_cmp(&fmt.to_f64(b))
}

/// Convert a float to another float format (NaN → the target's canonical NaN).
pub fn to_float(a: u64, from: FlFmt, to: FlFmt) -> u64 {
    match from.classify(a) {
        Class::Nan => to.nan(),
        Class::Inf(neg) => to.inf(neg),
        Class::Finite { neg, mant, exp } => {
            let m = Big::from_u128(u128::from(mant));
            round_exact(&Exact::dyadic(if neg { m.neg() } else { m }, exp), to, neg)
        }
    }
}

/// Convert a fixed field to a float (exact value, one rounding; zero is +0).
pub fn fixed_to_float(word: u64, from: FixFmt, to: FlFmt) -> u64 {
    round_exact(&from.value(word), to, false)
}

/// Convert a float to a fixed format: round to nearest even, saturate (or wrap);
/// ±∞ saturate to the ends of the range, NaN becomes `nan_word`.
pub fn float_to_fixed(a: u64, from: FlFmt, to: FixFmt, ovf: Overflow, nan_word: u64) -> u64 {
    match from.classify(a) {
        Class::Nan => nan_word,
        Class::Inf(neg) => {
            if neg {
                to.fit(&to.min_raw(), Overflow::Saturate)
            } else {
                to.fit(&to.max_raw(), Overflow::Saturate)
            }
        }
        Class::Finite { .. } => match from.exact(a) {
            Some(v) => to_fixed(&v, to, ovf),
            None => nan_word,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f32w(x: f32) -> u64 {
        u64::from(x.to_bits())
    }

    const HALF: FlFmt = FlFmt { e: 5, f: 10 };
    const E4M3: FlFmt = FlFmt { e: 4, f: 3 };

    #[test]
    fn ieee_single_matches_the_host() {
        let vals = [
            0.0f32,
            -0.0,
            1.0,
            -1.5,
            3.0,
            1e-40,
            -1e-45,
            f32::MAX,
            f32::MIN_POSITIVE,
            7.25e9,
            0.1,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for &a in &vals {
            assert_eq!(F32.to_f64(f32w(a)).to_bits(), f64::from(a).to_bits());
            assert_eq!(from_f64(f64::from(a), F32), f32w(a));
            for &b in &vals {
                let pairs = [
                    (FBin::Add, a + b),
                    (FBin::Sub, a - b),
                    (FBin::Mul, a * b),
                    (FBin::Div, a / b),
                ];
                for (op, want) in pairs {
                    let got = binop(op, f32w(a), f32w(b), F32);
                    if want.is_nan() {
                        assert_eq!(got, F32.nan(), "{op:?} {a} {b}");
                    } else {
                        assert_eq!(got, f32w(want), "{op:?} {a} {b}");
                    }
                }
            }
            let s = a.sqrt();
            let got = sqrt(f32w(a), F32);
            assert_eq!(
                got,
                if s.is_nan() { F32.nan() } else { f32w(s) },
                "sqrt {a}"
            );
        }
    }

    #[test]
    fn f64_to_single_rounding_matches_the_host_cast() {
        let xs = [
            1.0 + f64::EPSILON,
            1.0 + 2f64.powi(-24),       // tie → even (1.0)
            1.0 + 3.0 * 2f64.powi(-24), // tie → up
            1.0 + 2f64.powi(-24) + 2f64.powi(-60),
            2f64.powi(-149),                              // smallest subnormal
            2f64.powi(-150),                              // tie → 0
            3.0 * 2f64.powi(-151),                        // → smallest subnormal
            -2f64.powi(-151),                             // → −0
            f64::from(f32::MAX) * (1.0 + 2f64.powi(-25)), // tie at the top → ∞
            f64::from(f32::MAX) * (1.0 + 2f64.powi(-26)), // → MAX
            1e300,
            -1e-300,
            2f64.powi(-126) * (1.0 - 2f64.powi(-25)),
        ];
        for x in xs {
            assert_eq!(from_f64(x, F32), f32w(x as f32), "{x:e}");
        }
    }

    #[test]
    fn half_precision_encodings() {
        assert_eq!(from_f64(1.0, HALF), 0x3C00);
        assert_eq!(from_f64(-2.0, HALF), 0xC000);
        assert_eq!(from_f64(65504.0, HALF), 0x7BFF);
        assert_eq!(from_f64(65520.0, HALF), 0x7C00); // tie at the top rounds to ∞
        assert_eq!(from_f64(65519.0, HALF), 0x7BFF);
        assert_eq!(from_f64(2f64.powi(-24), HALF), 0x0001); // smallest subnormal
        assert_eq!(from_f64(2f64.powi(-25), HALF), 0x0000); // tie → 0
        assert_eq!(from_f64(-2f64.powi(-25), HALF), 0x8000); // → −0
        assert_eq!(from_f64(f64::NAN, HALF), 0x7E00);
        assert_eq!(HALF.to_f64(0x0001), 2f64.powi(-24));
        assert!(HALF.to_f64(0x7C01).is_nan());
        assert_eq!(HALF.to_f64(0xFC00), f64::NEG_INFINITY);
    }

    #[test]
    fn specials_and_signed_zero() {
        let z = F32.zero(false);
        let nz = F32.zero(true);
        assert_eq!(binop(FBin::Add, nz, nz, F32), nz);
        assert_eq!(binop(FBin::Add, z, nz, F32), z);
        assert_eq!(binop(FBin::Sub, z, z, F32), z);
        assert_eq!(binop(FBin::Mul, nz, f32w(3.0), F32), nz);
        assert_eq!(binop(FBin::Div, f32w(1.0), z, F32), F32.inf(false));
        assert_eq!(binop(FBin::Div, f32w(-1.0), z, F32), F32.inf(true));
        assert_eq!(binop(FBin::Div, z, z, F32), F32.nan());
        assert_eq!(
            binop(FBin::Sub, F32.inf(false), F32.inf(false), F32),
            F32.nan()
        );
        assert_eq!(binop(FBin::Mul, F32.inf(false), z, F32), F32.nan());
        assert_eq!(sqrt(nz, F32), nz);
        assert_eq!(sqrt(f32w(-4.0), F32), F32.nan());
        assert_eq!(floor(f32w(-0.5), F32), f32w(-1.0));
        assert_eq!(floor(nz, F32), nz);
        assert_eq!(floor(f32w(0.5), F32), z);
        assert_eq!(floor(f32w(2.0), F32), f32w(2.0));
        assert_eq!(floor(f32w(-2.5), F32), f32w(-3.0));
        assert_eq!(floor(F32.inf(true), F32), F32.inf(true));
        assert_eq!(neg(z, F32), nz);
        assert_eq!(abs(nz, F32), z);
        assert_eq!(compare(z, nz, F32), Some(Ordering::Equal));
        assert_eq!(compare(F32.nan(), z, F32), None);
        assert_eq!(compare(F32.inf(true), nz, F32), Some(Ordering::Less));
        // overflow of a product and subnormal results
        assert_eq!(
            binop(FBin::Mul, f32w(f32::MAX), f32w(2.0), F32),
            F32.inf(false)
        );
        assert_eq!(
            binop(FBin::Mul, f32w(f32::MIN_POSITIVE), f32w(0.5), F32),
            f32w(f32::MIN_POSITIVE * 0.5)
        );
    }

    #[test]
    fn conversions_between_formats_and_fixed() {
        // f32 → half rounds: 1 + 2^−11 is a tie → 1.0; 1 + 3·2^−11 → up
        assert_eq!(to_float(f32w(1.0 + 2f32.powi(-11)), F32, HALF), 0x3C00);
        assert_eq!(
            to_float(f32w(1.0 + 3.0 * 2f32.powi(-11)), F32, HALF),
            0x3C02
        );
        assert_eq!(to_float(f32w(1e6), F32, HALF), 0x7C00);
        assert_eq!(to_float(f32w(-0.0), F32, HALF), 0x8000);
        assert_eq!(to_float(0x7C01, HALF, F32), F32.nan());
        assert_eq!(to_float(0x0001, HALF, F32), f32w(2f32.powi(-24)));
        // fixed → float
        let s16 = FixFmt {
            signed: true,
            bits: 16,
            exp: -8,
        };
        assert_eq!(fixed_to_float(0xFF80, s16, F32), f32w(-0.5));
        assert_eq!(fixed_to_float(0, s16, F32), 0);
        let u64i = FixFmt {
            signed: false,
            bits: 64,
            exp: 0,
        };
        // 2^64 − 1 → 2^64 (rounds up), exact RNE
        assert_eq!(
            fixed_to_float(u64::MAX, u64i, F32),
            f32w(18446744073709551616.0)
        );
        assert_eq!(fixed_to_float(u64::MAX, u64i, HALF), 0x7C00);
        // float → fixed
        let s8 = FixFmt {
            signed: true,
            bits: 8,
            exp: 0,
        };
        let sat = Overflow::Saturate;
        assert_eq!(float_to_fixed(f32w(2.5), F32, s8, sat, 0), 2);
        assert_eq!(float_to_fixed(f32w(-3.5), F32, s8, sat, 0), 0xFC);
        assert_eq!(float_to_fixed(f32w(1000.0), F32, s8, sat, 0), 0x7F);
        assert_eq!(float_to_fixed(F32.inf(true), F32, s8, sat, 0), 0x80);
        assert_eq!(float_to_fixed(F32.nan(), F32, s8, sat, 0x55), 0x55);
        assert_eq!(float_to_fixed(f32w(0.375), F32, s16, sat, 0), 96);
        assert_eq!(
            float_to_fixed(f32w(1000.0), F32, s8, Overflow::Wrap, 0),
            1000 & 0xFF
        );
    }

    /// All finite values of a format as words.
    fn words(fmt: FlFmt) -> Vec<u64> {
        (0..(1u64 << fmt.width())).collect()
    }

    /// The exactly rounded result of an operation on two words, computed without any
    /// machine float: exact rationals through `round_exact`.
    fn exact_op(op: FBin, a: u64, b: u64, fmt: FlFmt) -> Option<u64> {
        let (x, y) = (fmt.exact(a)?, fmt.exact(b)?);

        let v = match op {
            FBin::Add | FBin::Sub => {
                let y = if op == FBin::Sub {
                    Exact::dyadic(y.num.neg(), y.exp)
                } else {
                    y
                };
                let m = x.exp.min(y.exp);
                Exact::dyadic(
                    x.num
                        .shl((x.exp - m) as u64)
                        .add(&y.num.shl((y.exp - m) as u64)),
                    m,
                )
            }
            FBin::Mul => Exact::dyadic(x.num.mul(&y.num), x.exp + y.exp),
            FBin::Div => {
                if y.is_zero() {
                    return None;
                }
                let (n, d) = if y.num.is_negative() {
                    (x.num.neg(), y.num.neg())
                } else {
                    (x.num.clone(), y.num.clone())
                };

                Exact {
                    num: n,
                    den: d,
                    exp: x.exp - y.exp,
                }
            }
        };
        if v.is_zero() {
            return None; // zero signs are IEEE rules, checked elsewhere
        }
        Some(round_exact(&v, fmt, false))
    }

    #[test]
    fn f64_then_round_is_exactly_rounded_on_a_whole_format() {
        for fmt in [E4M3, FlFmt { e: 3, f: 4 }] {
            let ws = words(fmt);
            for &a in &ws {
                for &b in &ws {
                    for op in [FBin::Add, FBin::Sub, FBin::Mul, FBin::Div] {
                        if let Some(want) = exact_op(op, a, b, fmt) {
                            assert_eq!(binop(op, a, b, fmt), want, "{op:?} {a:#x} {b:#x} {fmt:?}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn f64_sqrt_then_round_is_exactly_rounded_on_a_whole_format() {
        // check r = sqrt(a) rounded by bracketing: the midpoints on either side of r
        // must bracket √a (compared by squaring, exactly).
        for fmt in [E4M3, HALF] {
            for a in words(fmt) {
                let Some(x) = fmt.exact(a) else { continue };
                if x.num.is_negative() || x.is_zero() {
                    continue;
                }
                let r = sqrt(a, fmt);
                let Class::Finite { mant, exp, .. } = fmt.classify(r) else {
                    panic!("sqrt of a positive finite value is finite");
                };
                // lo/hi midpoints: (2·mant ∓ 1)·2^(exp−1), squared vs x
                let sq = |m: i128| {
                    let b = Big::from_i128(m);
                    Exact::dyadic(b.mul(&b), 2 * (exp - 1))
                };
                let lo = sq(2 * i128::from(mant) - 1);
                let hi = sq(2 * i128::from(mant) + 1);
                let even = mant % 2 == 0;
                let lo_ok = match x.cmp_exact(&lo) {
                    Ordering::Greater => true,
                    Ordering::Equal => even,
                    Ordering::Less => false,
                };
                let hi_ok = match x.cmp_exact(&hi) {
                    Ordering::Less => true,
                    Ordering::Equal => even,
                    Ordering::Greater => false,
                };
                assert!(lo_ok && hi_ok, "sqrt {a:#x} in {fmt:?} gave {r:#x}");
            }
        }
    }
}
