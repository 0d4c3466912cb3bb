//! Reference fixed-point arithmetic: exact values, one rounding, explicit overflow.
//!
//! A fixed format is `(signed, bits, exp)`: a field of `bits` bits (1–64) holds an
//! integer `raw` (two's complement when signed) and stands for `raw × 2^exp`. Every
//! operation here first computes its result *exactly* — as a [`Big`] numerator and
//! denominator times a power of two, never in a machine integer that could overflow —
//! and then rounds it once into the destination format: to the nearest multiple of
//! `2^dest.exp`, ties to even, then saturating to the destination's range or wrapping
//! modulo `2^bits`.

use super::big::{Big, round_div_rne};
use std::cmp::Ordering;

/// A fixed-point format: `bits`-bit field, value `raw × 2^exp`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FixFmt {
    /// Two's complement (true) or unsigned (false).
    pub signed: bool,
    /// Field width, 1–64.
    pub bits: u32,
    /// Binary exponent of the least significant bit.
    pub exp: i32,
}

/// What to do with a rounded result outside the destination's range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Overflow {
    /// Clamp to the nearest end of the range.
    Saturate,
    /// Keep the low `bits` bits (modulo 2^bits).
    Wrap,
}

/// An exact rational `num / den × 2^exp` with `den > 0`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Exact {
    /// Numerator (carries the sign).
    pub num: Big,
    /// Denominator, strictly positive.
    pub den: Big,
    /// Power of two applied to `num / den`.
    pub exp: i64,
}

/// Shifts beyond this many bits are never needed for fields of ≤ 64 bits with sane
/// exponents; past it the result is decided without doing the shift (see [`to_fixed`]).
const SHIFT_LIMIT: i64 = 4096;

impl Exact {
    /// `n × 2^exp` (a dyadic value).
    pub fn dyadic(num: Big, exp: i64) -> Exact {
        Exact {
            num,
            den: Big::from_u128(1),
            exp,
        }
    }

    /// Whether the value is zero.
    pub fn is_zero(&self) -> bool {
        self.num.is_zero()
    }

    /// Numeric comparison of two exact values.
    pub fn cmp_exact(&self, other: &Exact) -> Ordering {
        // a/b·2^x  vs  c/d·2^y   ⇔   a·d·2^(x−m) vs c·b·2^(y−m), m = min(x, y)
        let m = self.exp.min(other.exp);
        let l = self.num.mul(&other.den).shl((self.exp - m) as u64);
        let r = other.num.mul(&self.den).shl((other.exp - m) as u64);
        l.cmp_big(&r)
    }
}

impl FixFmt {
    /// Smallest raw value.
    pub fn min_raw(&self) -> Big {
        if self.signed {
            Big::pow2(u64::from(self.bits) - 1).neg()
        } else {
            Big::zero()
        }
    }

    /// Largest raw value.
    pub fn max_raw(&self) -> Big {
        let top = if self.signed {
            self.bits - 1
        } else {
            self.bits
        };
        Big::pow2(u64::from(top)).sub(&Big::from_u128(1))
    }

    /// The raw integer a field word holds (only the low `bits` bits of `word` count).
    pub fn decode(&self, word: u64) -> Big {
        let w = word & mask(self.bits);
        if self.signed && (w >> (self.bits - 1)) & 1 == 1 {
            Big::from_u128(u128::from(w)).sub(&Big::pow2(u64::from(self.bits)))
        } else {
            Big::from_u128(u128::from(w))
        }
    }

    /// The exact value a field word stands for.
    pub fn value(&self, word: u64) -> Exact {
        Exact::dyadic(self.decode(word), i64::from(self.exp))
    }

    /// Put a raw integer into the field: saturate or wrap when it is out of range.
    pub fn fit(&self, raw: &Big, ovf: Overflow) -> u64 {
        let raw = match ovf {
            Overflow::Wrap => raw.clone(),
            Overflow::Saturate => {
                if raw.cmp_big(&self.max_raw()) == Ordering::Greater {
                    self.max_raw()
                } else if raw.cmp_big(&self.min_raw()) == Ordering::Less {
                    self.min_raw()
                } else {
                    raw.clone()
                }
            }
        };
        raw.low_u64() & mask(self.bits)
    }
}

/// The low `bits` bits set.
pub fn mask(bits: u32) -> u64 {
    if bits >= 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    }
}

/// Round an exact value into a fixed format: nearest multiple of `2^fmt.exp` (ties to
/// even), then saturate or wrap. Returns the field word.
pub fn to_fixed(v: &Exact, fmt: FixFmt, ovf: Overflow) -> u64 {
    if v.is_zero() {
        return 0;
    }
    // raw = round(num / den × 2^s)
    let s = v.exp - i64::from(fmt.exp);
    let raw = if s > SHIFT_LIMIT {
        // |value| ≥ 2^4096 / den: far outside any 64-bit range; the low 64 bits of such
        // a multiple are taken as zero for wrapping (true whenever den is a power of 2).
        match ovf {
            Overflow::Saturate => {
                if v.num.is_negative() {
                    fmt.min_raw()
                } else {
                    fmt.max_raw()
                }
            }
            Overflow::Wrap => Big::zero(),
        }
    } else if s < -SHIFT_LIMIT {
        // |value / 2^fmt.exp| ≤ |num| / 2^4096 < 1/2 for any numerator we build.
        Big::zero()
    } else if s >= 0 {
        round_div_rne(&v.num.shl(s as u64), &v.den)
    } else {
        round_div_rne(&v.num, &v.den.shl((-s) as u64))
    };
    fmt.fit(&raw, ovf)
}

/// Round `√v` (v ≥ 0) into a fixed format; `None` when `v < 0`.
pub fn sqrt_to_fixed(v: &Exact, fmt: FixFmt, ovf: Overflow) -> Option<u64> {
    if v.num.is_negative() {
        return None;
    }
    // √v / 2^e = √(v / 4^e): make W = v · 2^(−2e) = num · 2^k / den and round √W.
    let k = v.exp - 2 * i64::from(fmt.exp);
    // Work with 4W = num·2^(k+2)/den: h = floor(√floor(4W)) = floor(2√W).
    let (n4, d4) = if k + 2 >= 0 {
        (v.num.shl((k + 2) as u64), v.den.clone())
    } else {
        (v.num.clone(), v.den.shl((-(k + 2)) as u64))
    };
    let (fl, rem) = n4.div_rem_trunc(&d4)?;
    let h = fl.isqrt()?;
    let n0 = h.shr_floor(1);
    let one = Big::from_u128(1);
    let raw = if !h.mag_bit(0) {
        n0 // √W < n0 + 1/2
    } else {
        // √W ≥ n0 + 1/2, equal only when 4W is the integer h².
        let tie = rem.is_zero() && h.mul(&h) == fl;
        if tie && !n0.mag_bit(0) {
            n0
        } else {
            n0.add(&one)
        }
    };
    Some(fmt.fit(&raw, ovf))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(signed: bool, bits: u32, exp: i32) -> FixFmt {
        FixFmt { signed, bits, exp }
    }
    fn ex(num: i128, exp: i64) -> Exact {
        Exact::dyadic(Big::from_i128(num), exp)
    }
    fn rat(num: i128, den: i128, exp: i64) -> Exact {
        Exact {
            num: Big::from_i128(num),
            den: Big::from_i128(den),
            exp,
        }
    }
    const S: Overflow = Overflow::Saturate;
    const W: Overflow = Overflow::Wrap;

    #[test]
    fn decode_signed_and_unsigned() {
        assert_eq!(fx(true, 8, 0).decode(0xFF).to_i128(), Some(-1));
        assert_eq!(fx(false, 8, 0).decode(0xFF).to_i128(), Some(255));
        assert_eq!(fx(true, 1, 0).decode(1).to_i128(), Some(-1));
        assert_eq!(
            fx(true, 64, 0).decode(1 << 63).to_i128(),
            Some(i64::MIN.into())
        );
        assert_eq!(
            fx(false, 64, 0).decode(u64::MAX).to_i128(),
            Some(u64::MAX.into())
        );
        // bits above the width are ignored
        assert_eq!(fx(false, 4, 0).decode(0xF3).to_i128(), Some(3));
    }

    #[test]
    fn saturation_at_both_ends() {
        let s8 = fx(true, 8, 0);
        assert_eq!(to_fixed(&ex(300, 0), s8, S), 0x7F);
        assert_eq!(to_fixed(&ex(-300, 0), s8, S), 0x80);
        assert_eq!(to_fixed(&ex(-1, 0), fx(false, 8, 0), S), 0);
        assert_eq!(to_fixed(&ex(256, 0), fx(false, 8, 0), S), 0xFF);
        assert_eq!(
            to_fixed(&ex(i128::from(u64::MAX) + 1, 0), fx(false, 64, 0), S),
            u64::MAX
        );
        assert_eq!(
            to_fixed(&ex(1 << 70, 0), fx(true, 64, 0), S),
            i64::MAX as u64
        );
        assert_eq!(to_fixed(&ex(-(1 << 70), 0), fx(true, 64, 0), S), 1 << 63);
        // rounding can push a value past the end: 127.5 → 128 → 127 in s8
        assert_eq!(to_fixed(&ex(255, -1), s8, S), 0x7F);
    }

    #[test]
    fn wrapping_keeps_low_bits() {
        assert_eq!(to_fixed(&ex(300, 0), fx(true, 8, 0), W), 300 & 0xFF);
        assert_eq!(to_fixed(&ex(-1, 0), fx(false, 8, 0), W), 0xFF);
        assert_eq!(to_fixed(&ex(-129, 0), fx(true, 8, 0), W), 0x7F);
        assert_eq!(to_fixed(&ex(1, 70), fx(true, 64, 0), W), 0);
    }

    #[test]
    fn binary_point_alignment_and_ties_to_even() {
        let u8i = fx(false, 8, 0);
        // 2.5 → 2, 3.5 → 4, 2.25 → 2, 2.75 → 3 (values as raw·2^−2)
        assert_eq!(to_fixed(&ex(10, -2), u8i, S), 2);
        assert_eq!(to_fixed(&ex(14, -2), u8i, S), 4);
        assert_eq!(to_fixed(&ex(9, -2), u8i, S), 2);
        assert_eq!(to_fixed(&ex(11, -2), u8i, S), 3);
        let s8 = fx(true, 8, 0);
        // −2.5 → −2, −3.5 → −4, −2.75 → −3
        assert_eq!(to_fixed(&ex(-10, -2), s8, S), (-2i64) as u64 & 0xFF);
        assert_eq!(to_fixed(&ex(-14, -2), s8, S), (-4i64) as u64 & 0xFF);
        assert_eq!(to_fixed(&ex(-11, -2), s8, S), (-3i64) as u64 & 0xFF);
        // towards finer formats the value shifts left exactly: 3 → 3·2^4 in exp −4
        assert_eq!(to_fixed(&ex(3, 0), fx(false, 16, -4), S), 48);
        // coarser destination exponent: 100 in units of 2^3 = 12.5 → 12
        assert_eq!(to_fixed(&ex(100, 0), fx(false, 8, 3), S), 12);
        // huge exponent gaps
        assert_eq!(to_fixed(&ex(1, -5000), s8, S), 0);
        assert_eq!(to_fixed(&ex(1, 5000), s8, S), 0x7F);
        assert_eq!(to_fixed(&ex(-1, 5000), s8, S), 0x80);
    }

    #[test]
    fn rationals_round_once() {
        let s16 = fx(true, 16, -8);
        // 1/3 in units of 2^−8: 85.33 → 85
        assert_eq!(to_fixed(&rat(1, 3, 0), s16, S), 85);
        // −2/3: −170.67 → −171
        assert_eq!(to_fixed(&rat(-2, 3, 0), s16, S), (-171i64) as u64 & 0xFFFF);
        // exactly half an lsb: 1/512 → tie between 0 and 1 → 0; 3/512 → 2
        assert_eq!(to_fixed(&rat(1, 512, 0), s16, S), 0);
        assert_eq!(to_fixed(&rat(3, 512, 0), s16, S), 2);
    }

    #[test]
    fn exact_comparison() {
        assert_eq!(ex(1, 0).cmp_exact(&ex(2, -1)), Ordering::Equal);
        assert_eq!(rat(1, 3, 0).cmp_exact(&ex(85, -8)), Ordering::Greater);
        assert_eq!(ex(-1, 10).cmp_exact(&ex(1, -10)), Ordering::Less);
    }

    #[test]
    fn square_roots_round_to_nearest() {
        let u16i = fx(false, 16, 0);
        assert_eq!(sqrt_to_fixed(&ex(16, 0), u16i, S), Some(4));
        assert_eq!(sqrt_to_fixed(&ex(20, 0), u16i, S), Some(4)); // 4.47
        assert_eq!(sqrt_to_fixed(&ex(21, 0), u16i, S), Some(5)); // 4.58
        assert_eq!(sqrt_to_fixed(&ex(0, 0), u16i, S), Some(0));
        // √2 in units of 2^−8: 362.04 → 362
        assert_eq!(sqrt_to_fixed(&ex(2, 0), fx(false, 16, -8), S), Some(362));
        // √(6.25) = 2.5 exactly: a tie, → 2; √(12.25) = 3.5 → 4
        assert_eq!(sqrt_to_fixed(&ex(25, -2), u16i, S), Some(2));
        assert_eq!(sqrt_to_fixed(&ex(49, -2), u16i, S), Some(4));
        // a rational under the root: √(1/3)·2^8 = 147.8 → 148
        assert_eq!(
            sqrt_to_fixed(&rat(1, 3, 0), fx(false, 16, -8), S),
            Some(148)
        );
        assert_eq!(sqrt_to_fixed(&ex(-1, 0), u16i, S), None);
        // odd exponent: √(2^−1) = 0.7071 → in 2^−4 units 11.31 → 11
        assert_eq!(sqrt_to_fixed(&ex(1, -1), fx(false, 8, -4), S), Some(11));
        // saturates: √(2^40) = 2^20 into u8
        assert_eq!(sqrt_to_fixed(&ex(1, 40), fx(false, 8, 0), S), Some(255));
    }
}
