//! A tiny sign-magnitude arbitrary-precision integer for the reference arithmetic.
//!
//! Everything here is schoolbook and slow on purpose: the reference interpreter wants
//! values that are exact whatever the operand widths and exponents (a 64-bit by 64-bit
//! unsigned product does not fit an `i128`; aligning binary points can need more), and
//! an implementation whose correctness is evident by reading it. Magnitudes are
//! little-endian `u32` limbs with no high zero limb; zero is never negative.

use std::cmp::Ordering;

/// An exact integer of any size.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Big {
    neg: bool,
    mag: Vec<u32>,
}

fn trim(mag: &mut Vec<u32>) {
    while mag.last() == Some(&0) {
        mag.pop();
    }
}

fn mag_cmp(a: &[u32], b: &[u32]) -> Ordering {
    if a.len() != b.len() {
        return a.len().cmp(&b.len());
    }
    for (x, y) in a.iter().rev().zip(b.iter().rev()) {
        if x != y {
            return x.cmp(y);
        }
    }
    Ordering::Equal
}

fn mag_add(a: &[u32], b: &[u32]) -> Vec<u32> {
    let n = a.len().max(b.len());
    let mut out = Vec::with_capacity(n + 1);
    let mut carry = 0u64;
    for i in 0..n {
        let s = u64::from(a.get(i).copied().unwrap_or(0))
            + u64::from(b.get(i).copied().unwrap_or(0))
            + carry;
        out.push(s as u32);
        carry = s >> 32;
    }
    out.push(carry as u32);
    trim(&mut out);
    out
}

/// `a - b` for `a >= b`.
fn mag_sub(a: &[u32], b: &[u32]) -> Vec<u32> {
    debug_assert!(mag_cmp(a, b) != Ordering::Less);
    let mut out = Vec::with_capacity(a.len());
    let mut borrow = 0i64;
    for (i, &x) in a.iter().enumerate() {
        let mut d = i64::from(x) - i64::from(b.get(i).copied().unwrap_or(0)) - borrow;
        if d < 0 {
            d += 1 << 32;
            borrow = 1;
        } else {
            borrow = 0;
        }
        out.push(d as u32);
    }
    trim(&mut out);
    out
}

fn mag_mul(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = vec![0u32; a.len() + b.len()];
    for (i, &x) in a.iter().enumerate() {
        let mut carry = 0u64;
        for (j, &y) in b.iter().enumerate() {
            let t = u64::from(x) * u64::from(y) + u64::from(out[i + j]) + carry;
            out[i + j] = t as u32;
            carry = t >> 32;
        }
        let mut k = i + b.len();
        while carry != 0 {
            let t = u64::from(out[k]) + carry;
            out[k] = t as u32;
            carry = t >> 32;
            k += 1;
        }
    }
    trim(&mut out);
    out
}

fn mag_bit_len(a: &[u32]) -> u64 {
    match a.last() {
        None => 0,
        Some(&top) => (a.len() as u64 - 1) * 32 + u64::from(32 - top.leading_zeros()),
    }
}

fn mag_bit(a: &[u32], i: u64) -> bool {
    let limb = (i / 32) as usize;
    a.get(limb).is_some_and(|&l| (l >> (i % 32)) & 1 == 1)
}

fn mag_shl(a: &[u32], k: u64) -> Vec<u32> {
    if a.is_empty() {
        return Vec::new();
    }
    let limbs = (k / 32) as usize;
    let bits = (k % 32) as u32;
    let mut out = vec![0u32; limbs];
    let mut carry = 0u32;
    for &x in a {
        if bits == 0 {
            out.push(x);
        } else {
            out.push((x << bits) | carry);
            carry = x >> (32 - bits);
        }
    }
    out.push(carry);
    trim(&mut out);
    out
}

/// `floor(a / 2^k)` of a magnitude.
fn mag_shr(a: &[u32], k: u64) -> Vec<u32> {
    let limbs = (k / 32) as usize;
    if limbs >= a.len() {
        return Vec::new();
    }
    let bits = (k % 32) as u32;
    let src = &a[limbs..];
    let mut out = Vec::with_capacity(src.len());
    for i in 0..src.len() {
        let lo = src[i];
        let hi = src.get(i + 1).copied().unwrap_or(0);
        out.push(if bits == 0 {
            lo
        } else {
            (lo >> bits) | (hi << (32 - bits))
        });
    }
    trim(&mut out);
    out
}

/// Restoring long division of magnitudes, one bit at a time: `(a / b, a % b)`, `b ≠ 0`.
fn mag_div_rem(a: &[u32], b: &[u32]) -> (Vec<u32>, Vec<u32>) {
    assert!(!b.is_empty(), "division of magnitudes by zero");
    let n = mag_bit_len(a);
    let mut q = vec![0u32; a.len()];
    let mut r: Vec<u32> = Vec::new();
    for i in (0..n).rev() {
        r = mag_shl(&r, 1);
        if mag_bit(a, i) {
            if r.is_empty() {
                r.push(1);
            } else {
                r[0] |= 1;
            }
        }
        if mag_cmp(&r, b) != Ordering::Less {
            r = mag_sub(&r, b);
            q[(i / 32) as usize] |= 1 << (i % 32);
        }
    }
    trim(&mut q);
    (q, r)
}

impl Big {
    /// Zero.
    pub fn zero() -> Big {
        Big::default()
    }

    fn from_parts(neg: bool, mut mag: Vec<u32>) -> Big {
        trim(&mut mag);
        let neg = neg && !mag.is_empty();
        Big { neg, mag }
    }

    /// The value of an unsigned 128-bit integer.
    pub fn from_u128(v: u128) -> Big {
        let mag = (0..4).map(|i| (v >> (32 * i)) as u32).collect();
        Big::from_parts(false, mag)
    }

    /// The value of a signed 128-bit integer.
    pub fn from_i128(v: i128) -> Big {
        Big::from_parts(v < 0, Big::from_u128(v.unsigned_abs()).mag)
    }

    /// 2^k.
    pub fn pow2(k: u64) -> Big {
        Big::from_u128(1).shl(k)
    }

    /// Whether this is zero.
    pub fn is_zero(&self) -> bool {
        self.mag.is_empty()
    }

    /// Whether this is strictly negative.
    pub fn is_negative(&self) -> bool {
        self.neg
    }

    /// −self.
    pub fn neg(&self) -> Big {
        Big::from_parts(!self.neg, self.mag.clone())
    }

    /// |self|.
    pub fn abs(&self) -> Big {
        Big::from_parts(false, self.mag.clone())
    }

    /// self + other.
    pub fn add(&self, other: &Big) -> Big {
        if self.neg == other.neg {
            return Big::from_parts(self.neg, mag_add(&self.mag, &other.mag));
        }
        match mag_cmp(&self.mag, &other.mag) {
            Ordering::Equal => Big::zero(),
            Ordering::Greater => Big::from_parts(self.neg, mag_sub(&self.mag, &other.mag)),
            Ordering::Less => Big::from_parts(other.neg, mag_sub(&other.mag, &self.mag)),
        }
    }

    /// self − other.
    pub fn sub(&self, other: &Big) -> Big {
        self.add(&other.neg())
    }

    /// self × other.
    pub fn mul(&self, other: &Big) -> Big {
        Big::from_parts(self.neg != other.neg, mag_mul(&self.mag, &other.mag))
    }

    /// self × 2^k.
    pub fn shl(&self, k: u64) -> Big {
        Big::from_parts(self.neg, mag_shl(&self.mag, k))
    }

    /// floor(self / 2^k) (rounds towards −∞, like an arithmetic shift).
    pub fn shr_floor(&self, k: u64) -> Big {
        let q = Big::from_parts(self.neg, mag_shr(&self.mag, k));
        if self.neg && q.shl(k) != *self {
            q.sub(&Big::from_u128(1))
        } else {
            q
        }
    }

    /// Number of bits of |self| (0 for zero).
    pub fn bit_len(&self) -> u64 {
        mag_bit_len(&self.mag)
    }

    /// Quotient truncated towards zero and the remainder with the sign of `self`
    /// (as Rust's `/` and `%` on integers); `None` when `d` is zero.
    pub fn div_rem_trunc(&self, d: &Big) -> Option<(Big, Big)> {
        if d.is_zero() {
            return None;
        }
        let (q, r) = mag_div_rem(&self.mag, &d.mag);
        Some((
            Big::from_parts(self.neg != d.neg, q),
            Big::from_parts(self.neg, r),
        ))
    }

    /// floor(√self) for self ≥ 0, bit by bit; `None` for a negative value.
    pub fn isqrt(&self) -> Option<Big> {
        if self.neg {
            return None;
        }
        let mut r = Big::zero();
        let top = self.bit_len() / 2 + 1;
        for i in (0..=top).rev() {
            let cand = r.add(&Big::pow2(i));
            if cand.mul(&cand).cmp_big(self) != Ordering::Greater {
                r = cand;
            }
        }
        Some(r)
    }

    /// Numeric comparison.
    pub fn cmp_big(&self, other: &Big) -> Ordering {
        match (self.neg, other.neg) {
            (false, true) => Ordering::Greater,
            (true, false) => Ordering::Less,
            (false, false) => mag_cmp(&self.mag, &other.mag),
            (true, true) => mag_cmp(&other.mag, &self.mag),
        }
    }

    /// The value as an `i128` when it fits.
    pub fn to_i128(&self) -> Option<i128> {
        if self.bit_len() > 127 {
            return None;
        }
        let mut m: i128 = 0;
        for (i, &l) in self.mag.iter().enumerate() {
            m |= i128::from(l) << (32 * i);
        }
        Some(if self.neg { -m } else { m })
    }

    /// self mod 2^64 as the low 64 bits of its two's complement.
    pub fn low_u64(&self) -> u64 {
        let lo = u64::from(self.mag.first().copied().unwrap_or(0))
            | (u64::from(self.mag.get(1).copied().unwrap_or(0)) << 32);
        if self.neg { lo.wrapping_neg() } else { lo }
    }

    /// Whether bit `i` of |self| is set.
    pub fn mag_bit(&self, i: u64) -> bool {
        mag_bit(&self.mag, i)
    }
}

/// Round `n / d` to the nearest integer, ties to even; `d ≠ 0`.
pub fn round_div_rne(n: &Big, d: &Big) -> Big {
    let (n, d) = if d.is_negative() {
        (n.neg(), d.neg())
    } else {
        (n.clone(), d.clone())
    };
    // floor division: q = floor(n/d), 0 ≤ r < d.
    let (mut q, mut r) = n.div_rem_trunc(&d).unwrap_or_default();
    if r.is_negative() {
        q = q.sub(&Big::from_u128(1));
        r = r.add(&d);
    }
    let twice = r.shl(1);
    match twice.cmp_big(&d) {
        Ordering::Less => q,
        Ordering::Greater => q.add(&Big::from_u128(1)),
        Ordering::Equal => {
            if q.mag_bit(0) {
                q.add(&Big::from_u128(1))
            } else {
                q
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(v: i128) -> Big {
        Big::from_i128(v)
    }

    #[test]
    fn ring_operations_agree_with_i128() {
        let vals: [i128; 12] = [
            0,
            1,
            -1,
            7,
            -13,
            (1 << 32) - 1,
            1 << 32,
            -(1 << 40) + 3,
            i64::MAX as i128,
            i64::MIN as i128,
            u64::MAX as i128,
            123_456_789_012_345,
        ];
        for &x in &vals {
            for &y in &vals {
                assert_eq!(b(x).add(&b(y)).to_i128(), Some(x + y), "{x}+{y}");
                assert_eq!(b(x).sub(&b(y)).to_i128(), Some(x - y), "{x}-{y}");
                if let Some(p) = x.checked_mul(y) {
                    assert_eq!(b(x).mul(&b(y)).to_i128(), Some(p), "{x}*{y}");
                }
                assert_eq!(b(x).cmp_big(&b(y)), x.cmp(&y), "{x} cmp {y}");
                if y != 0 {
                    let (q, r) = b(x).div_rem_trunc(&b(y)).unwrap();
                    assert_eq!((q.to_i128(), r.to_i128()), (Some(x / y), Some(x % y)));
                }
            }
            for k in [0u64, 1, 5, 31, 32, 33, 63] {
                assert_eq!(b(x).shl(k).shr_floor(k), b(x));
                assert_eq!(b(x).shr_floor(k).to_i128(), Some(x >> k), "{x}>>{k}");
            }
            assert_eq!(b(x).low_u64(), x as u64);
        }
        assert!(b(3).div_rem_trunc(&Big::zero()).is_none());
    }

    #[test]
    fn full_width_unsigned_product_is_exact() {
        let m = Big::from_u128(u64::MAX.into());
        let p = m.mul(&m);
        // (2^64 − 1)^2 = 2^128 − 2^65 + 1
        let want = Big::pow2(128).sub(&Big::pow2(65)).add(&b(1));
        assert_eq!(p, want);
        assert_eq!(p.bit_len(), 128);
        assert!(p.to_i128().is_none());
    }

    #[test]
    fn isqrt_brackets_the_root() {
        for v in [
            0i128,
            1,
            2,
            3,
            4,
            15,
            16,
            17,
            99,
            1 << 62,
            (1 << 90) + 12345,
        ] {
            let r = b(v).isqrt().unwrap();
            assert!(r.mul(&r).cmp_big(&b(v)) != Ordering::Greater);
            let r1 = r.add(&b(1));
            assert_eq!(r1.mul(&r1).cmp_big(&b(v)), Ordering::Greater);
        }
        assert!(b(-4).isqrt().is_none());
    }

    #[test]
    fn rounding_division_ties_to_even() {
        let cases: [(i128, i128, i128); 10] = [
            (5, 2, 2),
            (7, 2, 4),
            (-5, 2, -2),
            (-7, 2, -4),
            (1, 3, 0),
            (2, 3, 1),
            (-2, 3, -1),
            (9, -2, -4),
            (11, 4, 3),
            (10, 4, 2),
        ];
        for (n, d, want) in cases {
            assert_eq!(round_div_rne(&b(n), &b(d)), b(want), "{n}/{d}");
        }
    }
}
