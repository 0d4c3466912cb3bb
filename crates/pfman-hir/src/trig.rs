//! `sin`, `cos` and `tan` in binary32 exactly as the pixel processors compute
//! them (docs/numerics.md, "sin and cos: range reduction"): the constants the
//! backend emits, and the same steps on the host, so that a constant folded here
//! (`const float c = sin(1e9);`), a uniform value folded by the backend and a
//! varying one computed per pixel are the same bits.
//!
//! Two reductions of `x` to `r = x − j·π/2`, `|r| ≤ π/4`:
//! - |x| < 2^16: Cody-Waite in binary32 ([`reduce_small`]);
//! - finite |x| ≥ 2^16: Payne-Hanek in exact fixed-point integers
//!   ([`reduce_large`]): `x = A · 2^e` with a 31-bit integer `A`, times the 96
//!   bits of 2/π that matter at that `e` (a [`window`]), modulo 4.

/// 2/π rounded to binary32.
pub const TWO_OVER_PI: f64 = 0.636_619_746_685_028_1;
/// π/2 as six parts of at most 8 significant bits (so `j · part` is exact in
/// binary32 for |j| < 2^16), leading part first.
pub const HALF_PI_PARTS: [f64; 6] = [
    1.570_312_5,
    4.825_592_041_015_625e-4,
    1.266_598_701_477_050_8e-6,
    9.895_302_355_289_46e-10,
    2.557_953_848_736_360_7e-12,
    5.384_581_669_432_009e-15,
];
/// The rest of π/2, rounded to binary32 (π/2 − the parts − this ≈ −1.9e-25).
pub const HALF_PI_TAIL: f64 = 5.721_188_916_458_728e-18;
/// The reduced argument is held to ±this (just above π/4).
pub const R_MAX: f64 = 0.8;
/// sin r = r + r·z·P(z), z = r², P highest coefficient first.
pub const SIN_POLY: [f64; 5] = [
    -1.0 / 39_916_800.0,
    1.0 / 362_880.0,
    -1.0 / 5040.0,
    1.0 / 120.0,
    -1.0 / 6.0,
];
/// cos r = 1 + z·Q(z), Q highest coefficient first.
pub const COS_POLY: [f64; 6] = [
    1.0 / 479_001_600.0,
    -1.0 / 3_628_800.0,
    1.0 / 40320.0,
    -1.0 / 720.0,
    1.0 / 24.0,
    -0.5,
];

/// From this magnitude (2^16, biased exponent [`LARGE_EXP`]) on, a finite
/// argument takes the Payne-Hanek reduction.
pub const LARGE: f64 = 65536.0;
/// The biased binary32 exponent of [`LARGE`].
pub const LARGE_EXP: u32 = 143;
/// The exponent groups of the large reduction: 8 exponents each, 14 of them
/// cover the biased exponents 143..=254.
pub const GROUPS: u32 = 14;
/// π/2 · 2^31, rounded: the fixed-point multiplier from turns of π/2 to radians.
pub const HALF_PI_FIXED: u64 = 3_373_259_426;
/// The fraction bits of the reduction's fixed-point sum.
pub const SUM_FRAC: i32 = 60;

/// The first 256 bits of 2/π after the binary point, most significant first.
const TWO_OVER_PI_BITS: [u32; 8] = [
    0xa2f9_836e,
    0x4e44_1529,
    0xfc27_57d1,
    0xf534_ddc0,
    0xdb62_9599,
    0x3c43_9041,
    0xfe51_63ab,
    0xdebb_c561,
];

/// Bit `p` of 2/π (weight 2^-p; 0 for p ≤ 0, 2/π < 1).
fn bit(p: i32) -> u32 {
    if p <= 0 {
        return 0;
    }
    let i = (p - 1) as usize;
    TWO_OVER_PI_BITS
        .get(i / 32)
        .map_or(0, |w| (w >> (31 - i % 32)) & 1)
}

/// The 96 bits of 2/π that group `q` needs, as three 32-bit words, most
/// significant first: `floor(2/π · 2^(e + 94)) mod 2^96` with `e = 8q − 7`.
/// An argument of the group is `A · 2^e` (`A` < 2^31 an integer); the bits of
/// 2/π above the window make multiples of 4 (whole turns) and are dropped, those
/// below it add less than 2^-63 to `x · 2/π`.
pub fn window(q: u32) -> [u32; 3] {
    let e = 8 * q.min(GROUPS - 1) as i32 - 7;
    let mut w = [0u32; 3];
    for (k, word) in w.iter_mut().enumerate() {
        for b in 0..32 {
            // the bit of weight 2^(95 − 32k − b) in the window
            let p = e + 94 - (95 - 32 * k as i32 - b);
            *word = (*word << 1) | bit(p);
        }
    }
    w
}

/// Cody-Waite: `x − j·π/2`, `j = round(x · 2/π)`, every step a binary32
/// operation in the order the backend emits them; the reduced argument held to
/// ±[`R_MAX`], and `j`.
pub fn reduce_small(x: f32) -> (f32, f32) {
    let t = x * TWO_OVER_PI as f32 + 0.5;
    let j = t.floor();
    let mut r = x - j * HALF_PI_PARTS[0] as f32;
    let mut lo = 0.0f32;
    for &c in &HALF_PI_PARTS[1..] {
        let p = j * c as f32;
        let sum = r - p;
        let bb = sum - r;
        let t1 = sum - bb;
        let t2 = r - t1;
        let t3 = p + bb;
        lo += t2 - t3;
        r = sum;
    }
    let lo = lo - j * HALF_PI_TAIL as f32;
    let r = fmin(r + lo, R_MAX as f32);
    (fmax(r, -R_MAX as f32), j)
}

/// Payne-Hanek for a finite |x| ≥ [`LARGE`]: the reduced argument (radians,
/// one rounding from a fixed-point value within 2^-58 turns) and `j` mod 4 as a
/// float in 0..=4 (signed like `x`). The integer steps are those the backend
/// emits, so the results are the same bits.
pub fn reduce_large(x: f32) -> (f32, f32) {
    let bits = x.to_bits();
    let eb = (bits >> 23) & 0xff;
    let d = eb.saturating_sub(LARGE_EXP);
    let (q, t) = (d >> 3, d & 7);
    let a = u128::from(((bits & 0x007f_ffff) | 0x0080_0000) << t);
    let [w0, w1, w2] = window(q);
    let m62 = (1u128 << 62) - 1;
    // the three products at 2^-30, 2^-62 and 2^-94 turns, floored to 2^-60 and
    // taken modulo 4 turns
    let p0 = ((a * u128::from(w0)) << 30) & m62;
    let p1 = ((a * u128::from(w1)) >> 2) & m62;
    let p2 = ((a * u128::from(w2)) >> 34) & m62;
    let h = (p0 + p1 + p2) & m62;
    let jw = ((h + (1 << 59)) >> 60) & 7;
    let f = h as i128 - ((jw as i128) << 60);
    // f · π/2 at 2^-63, rounded to nearest even, then to binary32
    let mag = f.unsigned_abs() * u128::from(HALF_PI_FIXED);
    let rr = round_shift(mag, 28) as i64;
    let rr = if f < 0 { -rr } else { rr };
    let r = rr as f32 * f32::from_bits((127 - 63) << 23);
    let j = jw as f32;
    if x < 0.0 { (-r, -j) } else { (r, j) }
}

/// `m / 2^s` rounded to nearest, ties to even.
fn round_shift(m: u128, s: u32) -> u128 {
    let q = m >> s;
    let rem = m & ((1u128 << s) - 1);
    let half = 1u128 << (s - 1);
    if rem > half || (rem == half && q & 1 == 1) {
        q + 1
    } else {
        q
    }
}

/// The reduction the backend applies: Cody-Waite, replaced by Payne-Hanek for a
/// finite |x| ≥ [`LARGE`].
pub fn reduce(x: f32) -> (f32, f32) {
    let small = reduce_small(x);
    if f64::from(x.abs()) >= LARGE && x.abs() <= f32::MAX {
        reduce_large(x)
    } else {
        small
    }
}

fn fmin(a: f32, b: f32) -> f32 {
    if a.is_nan() { b } else { a.min(b) }
}
fn fmax(a: f32, b: f32) -> f32 {
    if a.is_nan() { b } else { a.max(b) }
}

fn poly(z: f32, coefs: &[f64]) -> f32 {
    let mut acc = coefs.first().copied().unwrap_or(0.0) as f32;
    for &c in coefs.iter().skip(1) {
        acc = acc * z + c as f32;
    }
    acc
}

/// sin (`cos == false`) or cos of `x`, as the pixel processors compute it.
fn trig(x: f32, cos: bool) -> f32 {
    let (r, j) = reduce(x);
    let z = r * r;
    let sn = r + r * z * poly(z, &SIN_POLY);
    let cs = 1.0 + z * poly(z, &COS_POLY);
    let jq = if cos { j + 1.0 } else { j };
    let q = jq - (jq * 0.25).floor() * 4.0;
    let odd = q - (q * 0.5).floor() * 2.0 > 0.5;
    let v = if odd { cs } else { sn };
    if q > 1.5 { -v } else { v }
}

/// `sin(x)` as the backend computes it.
pub fn sin(x: f32) -> f32 {
    trig(x, false)
}
/// `cos(x)` as the backend computes it.
pub fn cos(x: f32) -> f32 {
    trig(x, true)
}
/// `tan(x) = sin(x) / cos(x)` as the backend computes it.
pub fn tan(x: f32) -> f32 {
    sin(x) / cos(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(got: f32, want: f64) -> f64 {
        let w = want.abs().max(f64::from(f32::MIN_POSITIVE));
        let ulp = 2f64.powi(w.log2().floor() as i32 - 23);
        (f64::from(got) - want).abs() / ulp
    }

    #[test]
    fn the_windows_hold_two_over_pi() {
        // group 0 (e = −7): 2/π · 2^87 mod 2^96, i.e. bits 1..=87 of 2/π at the
        // bottom: the first word holds 2/π's leading 23 bits (0xa2f983 >> 1)
        assert_eq!(window(0)[0], 0xa2f9_836e >> 9);
        // group 1 (e = 1): bits 0..=95, the first of them (weight 1) zero
        assert_eq!(window(1), [0xa2f9_836e >> 1, 0x2722_0a94, 0xfe13_abe8]);
        // the last group reaches bit 191 (e = 97)
        assert_eq!(window(13)[2], 0x9e21_c820);
    }

    #[test]
    fn large_arguments_reduce_within_two_ulp() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut xs: Vec<f32> = vec![65536.0, 1e6, 1e9, 1e20, 3e38, f32::MAX, -1e9, -f32::MAX];
        while xs.len() < 4000 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let b = (seed as u32 & 0x7fff_ffff).max(0x4780_0000);
            let x = f32::from_bits(b.min(0x7f7f_ffff));
            xs.push(if seed >> 40 & 1 == 0 { x } else { -x });
        }
        for x in xs {
            let xd = f64::from(x);
            for (got, want) in [(sin(x), xd.sin()), (cos(x), xd.cos())] {
                assert!(
                    ulps(got, want) <= 2.0,
                    "{x:e}: {got} want {want} ({} ulp)",
                    ulps(got, want)
                );
            }
        }
    }
}
