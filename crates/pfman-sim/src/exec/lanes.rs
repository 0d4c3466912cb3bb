//! The staged-lane routines: every format and operation on lane buffers, exact
//! (common formats on fast paths, everything else through [`crate::num`]).

use super::*;

pub(super) fn fmin64(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else if b.is_nan() || a < b {
        a
    } else if b < a {
        b
    } else if a.is_sign_negative() {
        a
    } else {
        b
    }
}

pub(super) fn fmax64(a: f64, b: f64) -> f64 {
    if a.is_nan() {
        b
    } else if b.is_nan() || a > b {
        a
    } else if b > a {
        b
    } else if a.is_sign_positive() {
        a
    } else {
        b
    }
}

/// Exact stored value of a fixed operand as sign-magnitude.
#[inline]
pub(super) fn sm(bits: u64, f: FixedFmt) -> (bool, u128) {
    let s = num::fixed_stored(bits, f);
    (s < 0, s.unsigned_abs())
}

pub(super) fn isqrt_round(x: u128) -> u128 {
    if x == 0 {
        return 0;
    }
    // Newton from an over-estimate.
    let bits = 128 - x.leading_zeros();
    let mut r: u128 = 1u128 << bits.div_ceil(2);
    loop {
        let nr = (r + x / r) >> 1;
        if nr >= r {
            break;
        }
        r = nr;
    }
    while r * r > x {
        r -= 1;
    }
    while (r + 1).checked_mul(r + 1).is_some_and(|v| v <= x) {
        r += 1;
    }
    // round: x > r² + r  ⇔  √x > r + ½ (no ties for integers)
    if x - r * r > r { r + 1 } else { r }
}

pub(super) fn cvt_lanes(a: &mut Buf, n: usize, from: Format, to: Format, mode: CvtMode) {
    // fixed → the same fixed format is the identity; a float → the same float
    // format still canonicalizes NaNs (below).
    if from == to && !from.is_float() {
        return;
    }
    match (from, to, mode) {
        (Format::Fixed(x), Format::Fixed(d), CvtMode::Wrap) => {
            for v in &mut a[..n] {
                *v = num::convert_wrap(*v, x, d);
            }
        }
        (Format::Fixed(x), Format::Fixed(d), _) if fits62(from) && d.width() <= 63 => {
            to_stored_i64(a, n, x);
            i64_to_fixed(a, n, d.exp - x.exp, d);
        }
        (Format::Float(FloatFmt::SINGLE), Format::Fixed(d), _) if d.width() <= 50 => {
            let scale = pow2f(d.exp);
            let lo = d.min_stored() as f64;
            let hi = d.max_stored() as f64;
            let mask = low_mask(d.width());
            // Adding and subtracting 1.5·2^52 rounds any |x| < 2^51 to an integer
            // with ties to even (the FPU's mode) and vectorizes, unlike a call to
            // round_ties_even on this target. Clamping first keeps |x| small.
            const MAGIC: f64 = 6755399441055744.0;
            for v in &mut a[..n] {
                let x = f32::from_bits(*v as u32) as f64 * scale;
                let c = if x < lo - 1.0 {
                    lo - 1.0
                } else if x > hi + 1.0 {
                    hi + 1.0
                } else {
                    x
                };
                let r = (c + MAGIC) - MAGIC;
                let r = if r < lo {
                    lo
                } else if r > hi {
                    hi
                } else {
                    r
                };
                let r = if x.is_nan() { 0.0 } else { r };
                *v = ((r as i64) as u64) & mask;
            }
        }
        (Format::Fixed(x), Format::Float(FloatFmt::SINGLE), _) if x.width() <= 53 => {
            let scale = pow2f(-x.exp);
            to_stored_i64(a, n, x);
            for v in &mut a[..n] {
                let y = (*v as i64) as f64 * scale;
                *v = (y as f32).to_bits() as u64;
            }
        }
        _ => {
            for v in &mut a[..n] {
                *v = num::convert(*v, from, to);
            }
        }
    }
}

/// `2^e` for `e` in −256..=256 (exact).
#[inline]
pub(super) fn pow2f(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

pub(super) fn float_un(u: UnOp, x: f64) -> f64 {
    match u {
        UnOp::Neg => -x,
        UnOp::Abs => x.abs(),
        UnOp::Sqrt => x.sqrt(),
        UnOp::Floor => x.floor(),
        UnOp::Not => x,
    }
}

pub(super) fn un_lanes(u: UnOp, a: &mut Buf, n: usize, fa: Format, fd: Format) {
    match (fa, fd) {
        (Format::Float(f), _) => {
            if f == FloatFmt::SINGLE {
                macro_rules! go {
                    ($f:expr) => {
                        for v in &mut a[..n] {
                            *v = canon32($f(f32::from_bits(*v as u32))) as u64;
                        }
                    };
                }
                match u {
                    UnOp::Neg => go!(|x: f32| -x),
                    UnOp::Abs => go!(|x: f32| x.abs()),
                    UnOp::Sqrt => go!(|x: f32| x.sqrt()),
                    UnOp::Floor => go!(|x: f32| x.floor()),
                    UnOp::Not => {}
                }
            } else {
                for v in &mut a[..n] {
                    let x = num::float_to_f64(*v, f);
                    *v = num::f64_to_float(float_un(u, x), f);
                }
            }
        }
        (Format::Fixed(x), Format::Fixed(d)) => match u {
            UnOp::Not => {
                let m = low_mask(x.width());
                for v in &mut a[..n] {
                    *v = !*v & m;
                }
            }
            UnOp::Neg | UnOp::Abs if fits62(fa) && d.width() <= 63 => {
                to_stored_i64(a, n, x);
                if u == UnOp::Neg {
                    for v in &mut a[..n] {
                        *v = (*v as i64).wrapping_neg() as u64;
                    }
                } else {
                    for v in &mut a[..n] {
                        *v = (*v as i64).wrapping_abs() as u64;
                    }
                }
                i64_to_fixed(a, n, d.exp - x.exp, d);
            }
            UnOp::Neg | UnOp::Abs => {
                for v in &mut a[..n] {
                    let (neg, m) = sm(*v, x);
                    let neg = if u == UnOp::Neg { !neg } else { false };
                    *v = num::fixed_round(neg, m, d.exp - x.exp, d);
                }
            }
            UnOp::Sqrt => {
                let k = (2 * d.exp - x.exp) as u32; // validated 0..=64
                for v in &mut a[..n] {
                    let (neg, m) = sm(*v, x);
                    *v = if neg || m == 0 {
                        0
                    } else {
                        // m < 2^64 and k ≤ 64: m·2^k < 2^128
                        let r = isqrt_round(m << k);
                        num::fixed_round(false, r, 0, d)
                    };
                }
            }
            UnOp::Floor => {}
        },
        (Format::Fixed(_), Format::Float(_)) => {}
    }
}

pub(super) fn float_bin(o: BinOp, x: f64, y: f64) -> f64 {
    match o {
        BinOp::Add => x + y,
        BinOp::Sub => x - y,
        BinOp::Mul => x * y,
        BinOp::Div => x / y,
        BinOp::Min => fmin64(x, y),
        BinOp::Max => fmax64(x, y),
        _ => f64::NAN,
    }
}

pub(super) fn bin_lanes(
    o: BinOp,
    a: &mut Buf,
    b: &mut Buf,
    n: usize,
    fa: Format,
    fb: Format,
    fd: Format,
) {
    match (fa, fb, fd) {
        (Format::Float(f), _, _) => {
            if f == FloatFmt::SINGLE {
                macro_rules! lanes {
                    ($e:expr) => {
                        for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                            let x = f32::from_bits(*v as u32);
                            let y = f32::from_bits(w as u32);
                            *v = canon32($e(x, y)) as u64;
                        }
                    };
                }
                match o {
                    BinOp::Add => lanes!(|x: f32, y: f32| x + y),
                    BinOp::Sub => lanes!(|x: f32, y: f32| x - y),
                    BinOp::Mul => lanes!(|x: f32, y: f32| x * y),
                    BinOp::Div => lanes!(|x: f32, y: f32| x / y),
                    BinOp::Min => lanes!(fmin32),
                    BinOp::Max => lanes!(fmax32),
                    _ => {}
                }
            } else {
                for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                    let x = num::float_to_f64(*v, f);
                    let y = num::float_to_f64(w, f);
                    *v = num::f64_to_float(float_bin(o, x, y), f);
                }
            }
        }
        (Format::Fixed(x), Format::Fixed(y), Format::Fixed(d)) => match o {
            BinOp::And => {
                for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                    *v &= w;
                }
            }
            BinOp::Or => {
                for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                    *v |= w;
                }
            }
            BinOp::Xor => {
                for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                    *v ^= w;
                }
            }
            BinOp::Add | BinOp::Sub | BinOp::Min | BinOp::Max
                if fits62(fa) && fits62(fb) && d.width() <= 63 =>
            {
                let bb = b;
                to_stored_i64(a, n, x);
                to_stored_i64(bb, n, y);
                macro_rules! go {
                    ($f:expr) => {
                        for (v, &w) in a[..n].iter_mut().zip(&bb[..n]) {
                            *v = $f(*v as i64, w as i64) as u64;
                        }
                    };
                }
                match o {
                    BinOp::Add => go!(|p: i64, q: i64| p + q),
                    BinOp::Sub => go!(|p: i64, q: i64| p - q),
                    BinOp::Min => go!(|p: i64, q: i64| p.min(q)),
                    _ => go!(|p: i64, q: i64| p.max(q)),
                }
                i64_to_fixed(a, n, d.exp - x.exp, d);
            }
            BinOp::Mul if x.width() + y.width() <= 63 && d.width() <= 63 => {
                let bb = b;
                to_stored_i64(a, n, x);
                to_stored_i64(bb, n, y);
                for (v, &w) in a[..n].iter_mut().zip(&bb[..n]) {
                    *v = (*v as i64).wrapping_mul(w as i64) as u64;
                }
                i64_to_fixed(a, n, d.exp - x.exp - y.exp, d);
            }
            _ => {
                for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                    *v = fixed_bin_exact(o, *v, w, x, y, d);
                }
            }
        },
        _ => {}
    }
}

/// The general fixed two-source path (any widths), exact.
pub(super) fn fixed_bin_exact(
    o: BinOp,
    va: u64,
    vb: u64,
    x: FixedFmt,
    y: FixedFmt,
    d: FixedFmt,
) -> u64 {
    let sa = num::fixed_stored(va, x);
    let sb = num::fixed_stored(vb, y);
    let to_d = |s: i128, e: i32| num::fixed_round(s < 0, s.unsigned_abs(), d.exp - e, d);
    match o {
        BinOp::Add => to_d(sa + sb, x.exp),
        BinOp::Sub => to_d(sa - sb, x.exp),
        BinOp::Min => to_d(sa.min(sb), x.exp),
        BinOp::Max => to_d(sa.max(sb), x.exp),
        BinOp::Mul => {
            let neg = (sa < 0) != (sb < 0);
            let m = sa.unsigned_abs() * sb.unsigned_abs();
            num::fixed_round(neg && m != 0, m, d.exp - x.exp - y.exp, d)
        }
        BinOp::Div => {
            if sb == 0 {
                return match sa.signum() {
                    1 => num::fixed_round(false, u128::MAX, 0, d),
                    -1 => num::fixed_round(true, u128::MAX, 0, d),
                    _ => 0,
                };
            }
            let k = d.exp + y.exp - x.exp; // validated −64..=64
            let neg = (sa < 0) != (sb < 0);
            let (mut nn, mut dd) = (sa.unsigned_abs(), sb.unsigned_abs());
            if k >= 0 {
                nn <<= k as u32;
            } else {
                dd <<= k.unsigned_abs();
            }
            let q = nn / dd;
            let r = nn % dd;
            let up = r > dd - r || (r == dd - r && q & 1 == 1);
            let q = q + up as u128;
            num::fixed_round(neg && q != 0, q, 0, d)
        }
        BinOp::Rem => {
            if sb == 0 {
                to_d(sa, x.exp)
            } else {
                to_d(sa % sb, x.exp)
            }
        }
        BinOp::And | BinOp::Or | BinOp::Xor => 0,
    }
}

pub(super) fn shift_lanes(s: ShiftOp, a: &mut Buf, k: &Buf, n: usize, fd: Format) {
    let Format::Fixed(f) = fd else { return };
    let w = f.width() as u64;
    let mask = low_mask(f.width());
    match (s, f.signed) {
        (ShiftOp::Shl, _) => {
            for (v, &k) in a[..n].iter_mut().zip(&k[..n]) {
                *v = if k >= w { 0 } else { (*v << k) & mask };
            }
        }
        (ShiftOp::Shr, false) => {
            for (v, &k) in a[..n].iter_mut().zip(&k[..n]) {
                *v = if k >= w { 0 } else { *v >> k };
            }
        }
        (ShiftOp::Shr, true) => {
            let sh = 64 - f.width();
            for (v, &k) in a[..n].iter_mut().zip(&k[..n]) {
                let x = ((*v << sh) as i64) >> sh;
                *v = ((x >> k.min(63)) as u64) & mask;
            }
        }
    }
}

pub(super) fn cmp_lanes(o: CmpOp, a: &mut Buf, b: &mut Buf, n: usize, fa: Format, fb: Format) {
    macro_rules! per_op {
        ($conv_a:expr, $conv_b:expr) => {{
            macro_rules! go {
                ($r:tt) => {
                    for (v, &w) in a[..n].iter_mut().zip(&b[..n]) {
                        let (x, y) = ($conv_a(*v), $conv_b(w));
                        *v = (x $r y) as u64;
                    }
                };
            }
            match o {
                CmpOp::Eq => go!(==),
                CmpOp::Ne => go!(!=),
                CmpOp::Lt => go!(<),
                CmpOp::Le => go!(<=),
                CmpOp::Gt => go!(>),
                CmpOp::Ge => go!(>=),
            }
        }};
    }
    match (fa, fb) {
        (Format::Float(FloatFmt::SINGLE), _) => {
            per_op!(|v: u64| f32::from_bits(v as u32), |v: u64| f32::from_bits(
                v as u32
            ))
        }
        (Format::Float(f), _) => {
            per_op!(
                |v: u64| num::float_to_f64(v, f),
                |v: u64| num::float_to_f64(v, f)
            )
        }
        (Format::Fixed(x), Format::Fixed(y)) if x.width() <= 63 && y.width() <= 63 => {
            to_stored_i64(a, n, x);
            to_stored_i64(b, n, y);
            per_op!(|v: u64| v as i64, |v: u64| v as i64)
        }
        (Format::Fixed(x), Format::Fixed(y)) => {
            per_op!(
                |v: u64| num::fixed_stored(v, x),
                |v: u64| num::fixed_stored(v, y)
            )
        }
        _ => {}
    }
}
