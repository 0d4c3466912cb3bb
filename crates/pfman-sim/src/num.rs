//! The fast path's number formats: decoding fields to exact values and rounding exact
//! values into fixed and float formats (round to nearest, ties to even; saturate or
//! wrap; IEEE-style floats of any width up to single, with subnormals).
//!
//! Exact values are passed in sign-magnitude form `(neg, mag, exp2)` meaning
//! `±mag · 2^exp2`, which holds every product of two 64-bit stored values exactly.

use crate::isa::{FixedFmt, FloatFmt, Format, Imm, ImmValue};
use crate::region::low_mask;

/// Sign-extends the low `width` bits (`width` 1..=64).
#[inline(always)]
pub fn sext(bits: u64, width: u32) -> i64 {
    let sh = 64 - width;
    ((bits << sh) as i64) >> sh
}

/// The stored integer of a fixed field's raw bits.
#[inline(always)]
pub fn fixed_stored(bits: u64, f: FixedFmt) -> i128 {
    if f.signed {
        sext(bits, f.width()) as i128
    } else {
        (bits & low_mask(f.width())) as i128
    }
}

/// `mag / 2^s` rounded to nearest, ties to even (any `s`).
#[inline]
pub fn rne_shr(mag: u128, s: u32) -> u128 {
    match s {
        0 => mag,
        1..=127 => {
            let q = mag >> s;
            let r = mag & ((1u128 << s) - 1);
            let half = 1u128 << (s - 1);
            if r > half || (r == half && q & 1 == 1) {
                q + 1
            } else {
                q
            }
        }
        128 => (mag > 1u128 << 127) as u128,
        _ => 0,
    }
}

/// Saturates a sign-magnitude integer into a fixed format; returns its raw bits.
#[inline]
fn saturate(neg: bool, v: u128, f: FixedFmt) -> u64 {
    let max = f.max_stored() as u128;
    let s: i128 = if neg {
        let lim = (-f.min_stored()) as u128;
        -(v.min(lim) as i128)
    } else {
        v.min(max) as i128
    };
    (s as u64) & low_mask(f.width())
}

/// Rounds `±mag · 2^scale` (a stored value at the destination's exponent, before
/// rounding) to nearest even and saturates it into `f`; returns raw bits.
pub fn fixed_round(neg: bool, mag: u128, scale: i32, f: FixedFmt) -> u64 {
    if mag == 0 {
        return 0;
    }
    let v = if scale >= 0 {
        let s = scale as u32;
        if s >= 128 || mag > (u128::MAX >> s) {
            u128::MAX
        } else {
            mag << s
        }
    } else {
        rne_shr(mag, scale.unsigned_abs())
    };
    saturate(neg, v, f)
}

/// Floors `±mag · 2^scale` and wraps it into `f`'s width; returns raw bits.
pub fn fixed_wrap(neg: bool, mag: u128, scale: i32, f: FixedFmt) -> u64 {
    let q: u128 = if scale >= 0 {
        let s = scale as u32;
        if s >= 128 { 0 } else { mag << s }
    } else {
        let s = scale.unsigned_abs();
        if s >= 128 {
            u128::from(neg && mag != 0)
        } else {
            let q = mag >> s;
            let exact = mag & ((1u128 << s) - 1) == 0;
            if neg && !exact { q + 1 } else { q }
        }
    };
    let low = q as u64;
    let v = if neg { low.wrapping_neg() } else { low };
    v & low_mask(f.width())
}

/// A decoded float.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloatVal {
    Nan,
    Inf(bool),
    /// `±mag · 2^exp2` (mag may be 0: a signed zero).
    Fin(bool, u64, i32),
}

/// Decodes a float field's raw bits.
#[inline]
pub fn float_decode(bits: u64, f: FloatFmt) -> FloatVal {
    let fb = f.frac_bits;
    let neg = (bits >> (f.exp_bits + fb)) & 1 == 1;
    let ef = ((bits >> fb) & low_mask(f.exp_bits)) as i32;
    let fr = bits & low_mask(fb);
    let all = (1i32 << f.exp_bits) - 1;
    if ef == all {
        if fr == 0 {
            FloatVal::Inf(neg)
        } else {
            FloatVal::Nan
        }
    } else if ef == 0 {
        FloatVal::Fin(neg, fr, 1 - f.bias() - fb as i32)
    } else {
        FloatVal::Fin(neg, fr | (1 << fb), ef - f.bias() - fb as i32)
    }
}

/// Raw bits of ±infinity.
pub fn float_inf(neg: bool, f: FloatFmt) -> u64 {
    ((neg as u64) << (f.exp_bits + f.frac_bits)) | (low_mask(f.exp_bits) << f.frac_bits)
}

/// Rounds `±mag · 2^exp2` into a float format (nearest even, subnormals,
/// overflow to infinity); returns raw bits.
pub fn float_round(neg: bool, mag: u128, exp2: i32, f: FloatFmt) -> u64 {
    let sign = (neg as u64) << (f.exp_bits + f.frac_bits);
    if mag == 0 {
        return sign;
    }
    let fb = f.frac_bits as i32;
    let nb = 128 - mag.leading_zeros() as i32;
    let e = exp2 as i64 + nb as i64 - 1;
    let emin = 1 - f.bias() as i64;
    let emax = f.bias() as i64;
    if e > emax + 1 {
        return sign | float_inf(false, f);
    }
    // exponent of one unit in the last place
    let mut q = e.max(emin) - fb as i64;
    let shift = q - exp2 as i64;
    let mut n = if shift >= 0 {
        rne_shr(mag, shift.min(200) as u32)
    } else {
        mag << ((-shift) as u32) // nb ≤ f + 1 here: exact, fits
    };
    if n == 1u128 << (fb + 1) {
        n >>= 1;
        q += 1;
    }
    if n < 1u128 << fb {
        // subnormal (or zero after rounding)
        return sign | n as u64;
    }
    let ef = q + fb as i64 + f.bias() as i64;
    if ef >= (1i64 << f.exp_bits) - 1 {
        return sign | float_inf(false, f);
    }
    sign | ((ef as u64) << fb) | (n as u64 & low_mask(f.frac_bits))
}

/// `2^n` as an f64 for `n` in −1022..=1023.
#[inline]
fn pow2(n: i32) -> f64 {
    f64::from_bits(((n + 1023) as u64) << 52)
}

/// A float field's exact value as an f64 (NaN is some NaN).
#[inline]
pub fn float_to_f64(bits: u64, f: FloatFmt) -> f64 {
    match float_decode(bits, f) {
        FloatVal::Nan => f64::NAN,
        FloatVal::Inf(n) => {
            if n {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            }
        }
        FloatVal::Fin(n, m, e) => {
            // m < 2^24 and e ≥ −149: both factors exact, product exact.
            let v = m as f64 * pow2(e);
            if n { -v } else { v }
        }
    }
}

/// Rounds an f64 into a float format (NaN → canonical NaN).
#[inline]
pub fn f64_to_float(x: f64, f: FloatFmt) -> u64 {
    if x.is_nan() {
        return f.canonical_nan();
    }
    if x.is_infinite() {
        return float_inf(x < 0.0, f);
    }
    let (neg, mag, e) = f64_parts(x);
    float_round(neg, mag as u128, e, f)
}

/// `x = ±mag · 2^exp2` exactly, for finite `x`.
pub fn f64_parts(x: f64) -> (bool, u64, i32) {
    let b = x.to_bits();
    let neg = b >> 63 == 1;
    let ef = ((b >> 52) & 0x7ff) as i32;
    let fr = b & ((1 << 52) - 1);
    if ef == 0 {
        (neg, fr, -1074)
    } else {
        (neg, fr | (1 << 52), ef - 1075)
    }
}

/// Converts raw bits of format `from` into format `to` (`cvt`, round mode).
pub fn convert(bits: u64, from: Format, to: Format) -> u64 {
    match (from, to) {
        (Format::Fixed(a), Format::Fixed(d)) => {
            let s = fixed_stored(bits, a);
            fixed_round(s < 0, s.unsigned_abs(), d.exp - a.exp, d)
        }
        (Format::Fixed(a), Format::Float(d)) => {
            let s = fixed_stored(bits, a);
            float_round(s < 0, s.unsigned_abs(), -a.exp, d)
        }
        (Format::Float(a), Format::Fixed(d)) => match float_decode(bits, a) {
            FloatVal::Nan => 0,
            FloatVal::Inf(neg) => saturate(neg, u128::MAX, d),
            FloatVal::Fin(neg, m, e) => fixed_round(neg, m as u128, e + d.exp, d),
        },
        (Format::Float(a), Format::Float(d)) => match float_decode(bits, a) {
            FloatVal::Nan => d.canonical_nan(),
            FloatVal::Inf(neg) => float_inf(neg, d),
            FloatVal::Fin(neg, m, e) => float_round(neg, m as u128, e, d),
        },
    }
}

/// Wrapping fixed → fixed conversion (`cvt.wrap`).
pub fn convert_wrap(bits: u64, a: FixedFmt, d: FixedFmt) -> u64 {
    let s = fixed_stored(bits, a);
    fixed_wrap(s < 0, s.unsigned_abs(), d.exp - a.exp, d)
}

/// Encodes an immediate into a format (validated: `Bits` fit, reals finite).
pub fn encode_imm(imm: &Imm, f: Format) -> u64 {
    match (imm.value, f) {
        (ImmValue::Bits(b), _) => b & low_mask(f.width()),
        (ImmValue::Int(v), Format::Fixed(d)) => {
            fixed_round(v < 0, v.unsigned_abs() as u128, d.exp, d)
        }
        (ImmValue::Int(v), Format::Float(d)) => float_round(v < 0, v.unsigned_abs() as u128, 0, d),
        (ImmValue::Real(x), Format::Fixed(d)) => {
            if !x.is_finite() {
                return 0;
            }
            let (neg, m, e) = f64_parts(x);
            fixed_round(neg, m as u128, e + d.exp, d)
        }
        (ImmValue::Real(x), Format::Float(d)) => f64_to_float(x, d),
    }
}

/// The stored integer of a linear/quadratic coefficient at exponent `exp`
/// (`s.fixed<63, exp>`, saturated to 64 bits; `Bits` are a two's complement i64).
pub fn encode_coef(imm: &Imm, exp: i32) -> i64 {
    let reg = FixedFmt::s(63, exp);
    match imm.value {
        ImmValue::Bits(b) => b as i64,
        _ => encode_imm(
            &Imm {
                value: imm.value,
                fmt: None,
            },
            Format::Fixed(reg),
        ) as i64,
    }
}

/// A fixed value as f64 (nearest; for reports and images).
pub fn fixed_to_f64(bits: u64, f: FixedFmt) -> f64 {
    let s = fixed_stored(bits, f) as f64;
    s * 2f64.powi(-f.exp)
}

/// Any field value as f64 (for reports, traces and images).
pub fn to_f64(bits: u64, f: Format) -> f64 {
    match f {
        Format::Fixed(x) => fixed_to_f64(bits, x),
        Format::Float(x) => float_to_f64(bits, x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: FloatFmt = FloatFmt::new(5, 10);

    #[test]
    fn rounding_shifts() {
        assert_eq!(rne_shr(5, 1), 2); // 2.5 → 2
        assert_eq!(rne_shr(7, 1), 4); // 3.5 → 4
        assert_eq!(rne_shr(6, 2), 2); // 1.5 → 2
        assert_eq!(rne_shr(u128::MAX, 128), 1);
        assert_eq!(rne_shr(1 << 127, 128), 0);
        assert_eq!(rne_shr(3, 200), 0);
    }

    #[test]
    fn fixed_conversions() {
        let s8 = FixedFmt::s(7, 0);
        let u8f = FixedFmt::u(8, 8);
        // 0.5 in u.fixed<8,8> is 128
        assert_eq!(encode_imm(&Imm::real(0.5), Format::Fixed(u8f)), 128);
        // saturation both ends
        assert_eq!(fixed_round(false, 1000, 0, s8), 127);
        assert_eq!(fixed_round(true, 1000, 0, s8), 0x80);
        assert_eq!(fixed_round(true, 5, 0, u8f), 0);
        // -2.5 → -2 (ties to even)
        assert_eq!(sext(fixed_round(true, 5, -1, s8), 8), -2);
        // wrap: 300 into 8 bits signed = 44; -1.5 floors to -2
        assert_eq!(fixed_wrap(false, 300, 0, s8), 44);
        assert_eq!(sext(fixed_wrap(true, 3, -1, s8), 8), -2);
    }

    #[test]
    fn floats_match_f32() {
        for &x in &[
            0.0f32,
            -0.0,
            1.0,
            -1.5,
            1e-40,
            3.4e38,
            f32::MIN_POSITIVE,
            1.0e-45,
            123.456,
        ] {
            let b = x.to_bits() as u64;
            assert_eq!(float_to_f64(b, FloatFmt::SINGLE), x as f64);
            assert_eq!(f64_to_float(x as f64, FloatFmt::SINGLE), b);
        }
        // f64 → f32 rounding agrees with Rust's `as f32` (round to nearest even)
        for &x in &[
            0.1f64,
            1.0 / 3.0,
            1e39,
            -1e-46,
            3.4028235677973366e38,
            7e-46,
        ] {
            assert_eq!(
                f64_to_float(x, FloatFmt::SINGLE),
                (x as f32).to_bits() as u64,
                "{x}"
            );
        }
        assert_eq!(f64_to_float(f64::NAN, FloatFmt::SINGLE), 0x7fc0_0000);
    }

    #[test]
    fn half_precision_edges() {
        // 65504 is the largest half; 65520 rounds to infinity
        assert_eq!(f64_to_float(65504.0, H), 0x7bff);
        assert_eq!(f64_to_float(65520.0, H), 0x7c00);
        // smallest subnormal 2^-24, half of it ties to even → 0
        assert_eq!(f64_to_float(2f64.powi(-24), H), 1);
        assert_eq!(f64_to_float(2f64.powi(-25), H), 0);
        assert_eq!(f64_to_float(-3.0 * 2f64.powi(-25), H), 0x8002);
        assert_eq!(float_to_f64(0x0001, H), 2f64.powi(-24));
        assert_eq!(H.canonical_nan(), 0x7e00);
    }

    #[test]
    fn fixed_float_conversions() {
        let s16 = Format::Fixed(FixedFmt::s(15, 8));
        let f = Format::Float(FloatFmt::SINGLE);
        // -1.5 in s.fixed<15,8> is -384
        let b = (-384i64 as u64) & 0xffff;
        assert_eq!(convert(b, s16, f), (-1.5f32).to_bits() as u64);
        assert_eq!(convert((-1.5f32).to_bits() as u64, f, s16), b);
        assert_eq!(convert(f32::INFINITY.to_bits() as u64, f, s16), 0x7fff);
        assert_eq!(convert(f32::NAN.to_bits() as u64, f, s16), 0);
    }
}
