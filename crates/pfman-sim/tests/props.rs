//! Property tests: every instruction and format class against values computed here,
//! independently, in `i128` (fixed point) and in host `f32`/`f64` (floats) — the
//! reference interpreter must give exactly those values, and so must the fast
//! executor (`common::check_fast` runs it on the same state and compares).
//!
//! The oracles restrict operand ranges where `i128` or `f64` could not hold the exact
//! result (stated at each strategy); the differential tests cover the full ranges.

mod common;

use common::{A, B, C, D, exec, exec_region, fixed_field, float_field};
use pfman_sim::isa::*;
use proptest::prelude::*;

// ---- i128 oracles ----------------------------------------------------------------

/// The stored integer of a fixed word.
fn s_of(f: FixedFmt, w: u64) -> i128 {
    let width = f.width();
    let w = if width == 64 {
        w
    } else {
        w & ((1u64 << width) - 1)
    };
    if f.signed && width < 64 && (w >> (width - 1)) & 1 == 1 {
        i128::from(w) - (1i128 << width)
    } else if f.signed && width == 64 {
        i128::from(w as i64)
    } else {
        i128::from(w)
    }
}

/// Encode a stored integer (already in range).
fn word(f: FixedFmt, s: i128) -> u64 {
    let w = f.width();
    (s as u64) & if w == 64 { u64::MAX } else { (1u64 << w) - 1 }
}

/// Saturate a stored integer into `f`.
fn sat(f: FixedFmt, s: i128) -> u64 {
    word(f, s.clamp(f.min_stored(), f.max_stored()))
}

/// round(x / 2^k), ties to even, for 0 ≤ k ≤ 120.
fn rne_shr(x: i128, k: u32) -> i128 {
    assert!(k <= 120);
    if k == 0 {
        return x;
    }
    let fl = x >> k; // floor
    let rem = x - (fl << k);
    let half = 1i128 << (k - 1);
    if rem > half || (rem == half && fl & 1 == 1) {
        fl + 1
    } else {
        fl
    }
}

/// Store `x · 2^k` (rounded to nearest even) into `d`, saturating; |x| < 2^127.
fn store_scaled(d: FixedFmt, x: i128, k: i32) -> u64 {
    if x == 0 {
        return 0;
    }
    if k >= 0 {
        let bits = 128 - x.unsigned_abs().leading_zeros() as i32;
        if bits + k > 125 {
            return if x < 0 {
                sat(d, i128::MIN / 2)
            } else {
                sat(d, i128::MAX / 2)
            };
        }
        sat(d, x << k)
    } else if -k > 120 {
        0 // |x| < 2^127 and k < −120 … only reachable with huge x; strategies avoid it
    } else {
        sat(d, rne_shr(x, (-k) as u32))
    }
}

/// A fixed format of any class, exponent in `lo..=hi`, width in `wlo..=whi`.
fn fixed_fmt(wlo: u32, whi: u32, lo: i32, hi: i32) -> impl Strategy<Value = FixedFmt> {
    (any::<bool>(), wlo..=whi, lo..=hi).prop_map(|(signed, w, e)| {
        if signed {
            FixedFmt::s(w - 1, e)
        } else {
            FixedFmt::u(w, e)
        }
    })
}

/// Raw field words biased towards the ends of the range.
fn raw() -> impl Strategy<Value = u64> {
    prop_oneof![
        any::<u64>(),
        Just(0u64),
        Just(u64::MAX),
        Just(1u64 << 63),
        Just((1u64 << 63) - 1),
        any::<u8>().prop_map(u64::from),
        any::<i8>().prop_map(|v| v as i64 as u64),
    ]
}

fn run_bin(op: BinOp, fa: FixedFmt, fb: FixedFmt, fd: FixedFmt, a: u64, b: u64) -> u64 {
    let (fa_, fb_, fd_) = (fixed_field(A, fa), fixed_field(B, fb), fixed_field(D, fd));
    exec(
        Instr::Bin {
            op,
            d: fd_,
            a: fa_.into(),
            b: fb_.into(),
        },
        &[(fa_, a), (fb_, b)],
        fd_,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn fixed_add_sub(fa in fixed_fmt(1, 64, -10, 10), fbw in 1u32..=64, fbs: bool,
                     fd in fixed_fmt(1, 64, -30, 30), a in raw(), b in raw(), sub: bool) {
        let fb = if fbs { FixedFmt::s(fbw - 1, fa.exp) } else { FixedFmt::u(fbw, fa.exp) };
        let fd = FixedFmt { exp: fd.exp + fa.exp, ..fd };
        let (sa, sb) = (s_of(fa, a), s_of(fb, b));
        let x = if sub { sa - sb } else { sa + sb };
        let want = store_scaled(fd, x, fd.exp - fa.exp);
        let op = if sub { BinOp::Sub } else { BinOp::Add };
        prop_assert_eq!(run_bin(op, fa, fb, fd, a, b), want);
    }

    // widths ≤ 62 so the exact product fits i128 with room to scale
    #[test]
    fn fixed_mul(fa in fixed_fmt(1, 62, -12, 12), fb in fixed_fmt(1, 62, -12, 12),
                 fd in fixed_fmt(1, 64, -20, 20), a in raw(), b in raw()) {
        let x = s_of(fa, a) * s_of(fb, b);
        let want = store_scaled(fd, x, fd.exp - fa.exp - fb.exp);
        prop_assert_eq!(run_bin(BinOp::Mul, fa, fb, fd, a, b), want);
    }

    // widths ≤ 60 and k ≤ 60 so S_A · 2^k fits i128
    #[test]
    fn fixed_div(fa in fixed_fmt(1, 60, -10, 10), fb in fixed_fmt(1, 60, -10, 10),
                 k in -60i32..=60, dw in 1u32..=64, ds: bool, a in raw(), b in raw()) {
        let ed = k - fb.exp + fa.exp;
        let fd = if ds { FixedFmt::s(dw - 1, ed) } else { FixedFmt::u(dw, ed) };
        let (sa, sb) = (s_of(fa, a), s_of(fb, b));
        let want = if sb == 0 {
            match sa.signum() { 1 => sat(fd, i128::MAX), -1 => sat(fd, i128::MIN), _ => 0 }
        } else {
            let (n, dv) = if k >= 0 { (sa << k, sb) } else { (sa, sb << (-k)) };
            let (n, dv) = if dv < 0 { (-n, -dv) } else { (n, dv) };
            let q = n.div_euclid(dv);
            let r = n.rem_euclid(dv);
            let q = if 2 * r > dv || (2 * r == dv && q & 1 == 1) { q + 1 } else { q };
            sat(fd, q)
        };
        prop_assert_eq!(run_bin(BinOp::Div, fa, fb, fd, a, b), want);
    }

    #[test]
    fn fixed_rem_min_max(fa in fixed_fmt(1, 64, -10, 10), fbw in 1u32..=64, fbs: bool,
                         fd in fixed_fmt(1, 64, -10, 10), a in raw(), b in raw(), which in 0u8..3) {
        let fb = if fbs { FixedFmt::s(fbw - 1, fa.exp) } else { FixedFmt::u(fbw, fa.exp) };
        let (sa, sb) = (s_of(fa, a), s_of(fb, b));
        let (op, x) = match which {
            0 => (BinOp::Rem, if sb == 0 { sa } else { sa % sb }),
            1 => (BinOp::Min, sa.min(sb)),
            _ => (BinOp::Max, sa.max(sb)),
        };
        let want = store_scaled(fd, x, fd.exp - fa.exp);
        prop_assert_eq!(run_bin(op, fa, fb, fd, a, b), want);
    }

    #[test]
    fn fixed_bitwise(f in fixed_fmt(1, 64, -8, 8), a in raw(), b in raw(), which in 0u8..4) {
        let m = if f.width() == 64 { u64::MAX } else { (1u64 << f.width()) - 1 };
        let (fa_, fd_) = (fixed_field(A, f), fixed_field(D, f));
        let (got, want) = if which == 3 {
            let g = exec(Instr::Un { op: UnOp::Not, d: fd_, a: fa_.into() }, &[(fa_, a)], fd_);
            (g, !a & m)
        } else {
            let op = [BinOp::And, BinOp::Or, BinOp::Xor][which as usize];
            let w = match op { BinOp::And => a & b, BinOp::Or => a | b, _ => a ^ b } & m;
            (run_bin(op, f, f, f, a, b), w)
        };
        prop_assert_eq!(got, want);
    }

    #[test]
    fn fixed_neg_abs(fa in fixed_fmt(1, 64, -10, 10), fd in fixed_fmt(1, 64, -20, 20),
                     a in raw(), abs: bool) {
        let fd = FixedFmt { exp: fd.exp + fa.exp, ..fd };
        let s = s_of(fa, a);
        let x = if abs { s.abs() } else { -s };
        let want = store_scaled(fd, x, fd.exp - fa.exp);
        let (fa_, fd_) = (fixed_field(A, fa), fixed_field(D, fd));
        let op = if abs { UnOp::Abs } else { UnOp::Neg };
        prop_assert_eq!(exec(Instr::Un { op, d: fd_, a: fa_.into() }, &[(fa_, a)], fd_), want);
    }

    #[test]
    fn fixed_sqrt(fa in fixed_fmt(1, 64, -20, 20), k in 0i32..=64, dw in 1u32..=64, ds: bool,
                  a in raw()) {
        // 2·e_D − e_A = k ⇒ e_A ≡ k (mod 2)
        let ea = if (fa.exp - k).rem_euclid(2) == 0 { fa.exp } else { fa.exp + 1 };
        let fa = FixedFmt { exp: ea, ..fa };
        let ed = (k + ea) / 2;
        let fd = if ds { FixedFmt::s(dw - 1, ed) } else { FixedFmt::u(dw, ed) };
        let s = s_of(fa, a);
        let want = if s <= 0 {
            0
        } else {
            // nearest integer to √(S·2^k): X < 2^128 fits u128
            let x = (s as u128) << k;
            let mut n: u128 = 0;
            for bit in (0..64).rev() {
                let c = n | (1u128 << bit);
                if c.checked_mul(c).is_some_and(|c2| c2 <= x) {
                    n = c;
                }
            }
            // √X ≥ n + 1/2 ⇔ X ≥ n² + n + 1/4 ⇔ X > n² + n (integers)
            let n = if x - n * n > n { n + 1 } else { n };
            sat(fd, n as i128)
        };
        let (fa_, fd_) = (fixed_field(A, fa), fixed_field(D, fd));
        prop_assert_eq!(
            exec(Instr::Un { op: UnOp::Sqrt, d: fd_, a: fa_.into() }, &[(fa_, a)], fd_),
            want
        );
    }

    #[test]
    fn fixed_shifts(f in fixed_fmt(1, 64, -8, 8), a in raw(),
                    k in prop_oneof![0u32..70, 60u32..140, Just(u32::MAX)], left: bool,
                    by_field: bool) {
        let w = f.width();
        let m = if w == 64 { u64::MAX } else { (1u64 << w) - 1 };
        let s = s_of(f, a);
        let want = if left {
            if k >= w { 0 } else { (((a & m) as u128) << k) as u64 & m }
        } else {
            word(f, if f.signed { s >> k.min(127) } else { ((a & m) as u128 >> k.min(127)) as i128 })
        };
        let (fa_, fd_) = (fixed_field(A, f), fixed_field(D, f));
        let op = if left { ShiftOp::Shl } else { ShiftOp::Shr };
        let got = if by_field {
            // an 8-bit per-pixel amount
            let kf = fixed_field(C, FixedFmt::u(8, 0));
            let k8 = k.min(255);
            let want8 = if left {
                if k8 >= w { 0 } else { (((a & m) as u128) << k8) as u64 & m }
            } else {
                word(f, if f.signed { s >> k8.min(127) } else { ((a & m) as u128 >> k8.min(127)) as i128 })
            };
            let g = exec(Instr::Shift { op, d: fd_, a: fa_.into(), amount: ShiftAmount::Field(kf) },
                         &[(fa_, a), (kf, u64::from(k8))], fd_);
            prop_assert_eq!(g, want8);
            return Ok(());
        } else {
            exec(Instr::Shift { op, d: fd_, a: fa_.into(), amount: ShiftAmount::Imm(k) },
                 &[(fa_, a)], fd_)
        };
        prop_assert_eq!(got, want);
    }

    #[test]
    fn fixed_compare_and_select(fa in fixed_fmt(1, 64, -10, 10), fbw in 1u32..=64, fbs: bool,
                                fd in fixed_fmt(1, 64, -10, 10), a in raw(), b in raw(),
                                op in 0usize..6, c: bool) {
        let fb = if fbs { FixedFmt::s(fbw - 1, fa.exp) } else { FixedFmt::u(fbw, fa.exp) };
        let (sa, sb) = (s_of(fa, a), s_of(fb, b));
        let cop = CmpOp::ALL[op];
        let want = match cop {
            CmpOp::Eq => sa == sb, CmpOp::Ne => sa != sb, CmpOp::Lt => sa < sb,
            CmpOp::Le => sa <= sb, CmpOp::Gt => sa > sb, CmpOp::Ge => sa >= sb,
        };
        let (fa_, fb_) = (fixed_field(A, fa), fixed_field(B, fb));
        let flag = Field::flag(D);
        let got = exec(Instr::Cmp { op: cop, d: flag, a: fa_.into(), b: fb_.into() },
                       &[(fa_, a), (fb_, b)], flag);
        prop_assert_eq!(got, u64::from(want));
        // sel: the chosen source rounded into D
        let fd_ = fixed_field(D, fd);
        let cf = Field::flag(C);
        let got = exec(Instr::Sel { d: fd_, c: cf.into(), a: fa_.into(), b: fb_.into() },
                       &[(fa_, a), (fb_, b), (cf, u64::from(c))], fd_);
        let want = store_scaled(fd, if c { sa } else { sb }, fd.exp - fa.exp);
        prop_assert_eq!(got, want);
    }

    #[test]
    fn fixed_convert(fa in fixed_fmt(1, 64, -40, 40), fd in fixed_fmt(1, 64, -40, 40),
                     a in raw(), wrap: bool) {
        let s = s_of(fa, a);
        let k = fd.exp - fa.exp; // stored_D = S · 2^k
        let want = if wrap {
            // floor, then the low bits
            let fl = if k >= 0 {
                if k >= 64 { 0 } else { s << k }
            } else {
                s >> (-k).min(127)
            };
            word(fd, fl)
        } else {
            store_scaled(fd, s, k)
        };
        let (fa_, fd_) = (fixed_field(A, fa), fixed_field(D, fd));
        let mode = if wrap { CvtMode::Wrap } else { CvtMode::Round };
        prop_assert_eq!(exec(Instr::Cvt { d: fd_, a: fa_.into(), mode }, &[(fa_, a)], fd_), want);
    }

    // small integer coefficients and positions: the exact value fits i128 easily
    #[test]
    fn linear_and_quadratic(fd in fixed_fmt(1, 64, -4, 8), co in prop::array::uniform6(-100i64..100),
                            real in -50.0f64..50.0, ox in -300i64..300, oy in -300i64..300) {
        let fd_ = fixed_field(D, fd);
        let unit = |v: i64| rne_shr(i128::from(v) << fd.exp.max(0), (-fd.exp).max(0) as u32);
        let creal = (real * 2f64.powi(fd.exp)).round_ties_even() as i128;
        let lin = Instr::Lin { d: fd_, coef: [Imm::int(co[0]), Imm::int(co[1]), Imm::real(real)] };
        let quad = Instr::Quad { d: fd_, coef: co.map(Imm::int) };
        for (instr, is_lin) in [(lin, true), (quad, false)] {
            let vals = exec_region(instr, &[], fd_, (ox, oy));
            for (pe, (x, y), got) in vals {
                let (x, y) = (i128::from(x), i128::from(y));
                let want = if is_lin {
                    unit(co[0]) * x + unit(co[1]) * y + creal
                } else {
                    unit(co[0]) * x * x + unit(co[1]) * x * y + unit(co[2]) * y * y
                        + unit(co[3]) * x + unit(co[4]) * y + unit(co[5])
                };
                prop_assert_eq!(got, sat(fd, want), "PE {}", pe);
            }
        }
    }
}

// ---- float oracles ----------------------------------------------------------------

fn nan_of(e: u32, f: u32) -> u64 {
    (((1u64 << e) - 1) << f) | (1u64 << (f - 1))
}

/// Round an `f64` into `float<e,f>`, to nearest even, with subnormals and overflow
/// to infinity — in `f64` arithmetic (scaling by powers of two is exact).
fn round_narrow(x: f64, e: u32, f: u32) -> u64 {
    if x.is_nan() {
        return nan_of(e, f);
    }
    let sign = if x.is_sign_negative() {
        1u64 << (e + f)
    } else {
        0
    };
    let a = x.abs();
    let bias = (1i32 << (e - 1)) - 1;
    let inf = sign | (((1u64 << e) - 1) << f);
    if a.is_infinite() {
        return inf;
    }
    if a == 0.0 {
        return sign;
    }
    let ex = ((a.to_bits() >> 52) as i32) - 1023; // a is a normal f64 here
    let q = ex.max(1 - bias) - f as i32;
    let mut m = (a * 2f64.powi(-q)).round_ties_even() as u64;
    let mut q = q;
    if m == 1u64 << (f + 1) {
        m >>= 1;
        q += 1;
    }
    if m == 0 {
        return sign;
    }
    if m < 1u64 << f {
        return sign | m;
    }
    let be = q + f as i32 + bias;
    if be >= (1 << e) - 1 {
        return inf;
    }
    sign | ((be as u64) << f) | (m - (1u64 << f))
}

/// The value of a `float<e,f>` word as `f64` (independently of the crate).
fn value_narrow(w: u64, e: u32, f: u32) -> f64 {
    let neg = (w >> (e + f)) & 1 == 1;
    let be = (w >> f) & ((1u64 << e) - 1);
    let frac = w & ((1u64 << f) - 1);
    let bias = (1i32 << (e - 1)) - 1;
    let v = if be == (1u64 << e) - 1 {
        if frac == 0 { f64::INFINITY } else { f64::NAN }
    } else if be == 0 {
        frac as f64 * 2f64.powi(1 - bias - f as i32)
    } else {
        (frac | (1u64 << f)) as f64 * 2f64.powi(be as i32 - bias - f as i32)
    };
    if neg { -v } else { v }
}

/// A float format: IEEE single, half, or any narrow one.
fn float_fmt() -> impl Strategy<Value = FloatFmt> {
    prop_oneof![
        Just(FloatFmt::SINGLE),
        Just(FloatFmt::new(5, 10)),
        (2u32..=8, 1u32..=23).prop_map(|(e, f)| FloatFmt::new(e, f)),
    ]
}

/// Float words biased to the special values.
fn fword(fm: FloatFmt) -> impl Strategy<Value = u64> {
    let (e, f) = (fm.exp_bits, fm.frac_bits);
    let w = fm.width();
    let m = (1u64 << w) - 1;
    let sign = 1u64 << (e + f);
    let inf = ((1u64 << e) - 1) << f;
    prop_oneof![
        4 => any::<u64>().prop_map(move |v| v & m),
        1 => Just(0u64),
        1 => Just(sign),
        1 => Just(inf),
        1 => Just(inf | sign),
        1 => Just(nan_of(e, f)),
        1 => any::<u64>().prop_map(move |v| v & ((1u64 << f) - 1) | (v & sign)), // subnormal
        1 => Just(inf - 1),                                                      // max
        1 => Just(1u64 << f),                                                    // min normal
        1 => (0i64..6).prop_map(move |k| round_narrow(k as f64 - 2.5, e, f)),   // ties for floor
    ]
}

fn fmt_and_words() -> impl Strategy<Value = (FloatFmt, u64, u64)> {
    float_fmt().prop_flat_map(|fm| (Just(fm), fword(fm), fword(fm)))
}

fn canon(fm: FloatFmt, bits: u64, is_nan: bool) -> u64 {
    if is_nan {
        nan_of(fm.exp_bits, fm.frac_bits)
    } else {
        bits
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, .. ProptestConfig::default() })]

    #[test]
    fn float_arithmetic((fm, a, b) in fmt_and_words(), op in 0usize..4) {
        let (e, f) = (fm.exp_bits, fm.frac_bits);
        let bop = [BinOp::Add, BinOp::Sub, BinOp::Mul, BinOp::Div][op];
        let want = if fm == FloatFmt::SINGLE {
            // the host's IEEE single arithmetic, NaNs made canonical
            let (x, y) = (f32::from_bits(a as u32), f32::from_bits(b as u32));
            let r = match op { 0 => x + y, 1 => x - y, 2 => x * y, _ => x / y };
            canon(fm, u64::from(r.to_bits()), r.is_nan())
        } else {
            let (x, y) = (value_narrow(a, e, f), value_narrow(b, e, f));
            let r = match op { 0 => x + y, 1 => x - y, 2 => x * y, _ => x / y };
            round_narrow(r, e, f)
        };
        let (fa_, fb_, fd_) = (float_field(A, fm), float_field(B, fm), float_field(D, fm));
        let got = exec(Instr::Bin { op: bop, d: fd_, a: fa_.into(), b: fb_.into() },
                       &[(fa_, a), (fb_, b)], fd_);
        prop_assert_eq!(got, want, "{:?} {:#x} {:#x} in {}", bop, a, b, fm);
    }

    #[test]
    fn float_unary((fm, a, _b) in fmt_and_words(), op in 0usize..4) {
        let (e, f) = (fm.exp_bits, fm.frac_bits);
        let sign = 1u64 << (e + f);
        let x = value_narrow(a, e, f);
        let uop = [UnOp::Neg, UnOp::Abs, UnOp::Sqrt, UnOp::Floor][op];
        let want = match uop {
            UnOp::Neg => canon(fm, a ^ sign, x.is_nan()),
            UnOp::Abs => canon(fm, a & !sign, x.is_nan()),
            UnOp::Sqrt if fm == FloatFmt::SINGLE => {
                let r = f32::from_bits(a as u32).sqrt();
                canon(fm, u64::from(r.to_bits()), r.is_nan())
            }
            UnOp::Sqrt => round_narrow(x.sqrt(), e, f),
            _ => round_narrow(x.floor(), e, f),
        };
        let (fa_, fd_) = (float_field(A, fm), float_field(D, fm));
        let got = exec(Instr::Un { op: uop, d: fd_, a: fa_.into() }, &[(fa_, a)], fd_);
        prop_assert_eq!(got, want, "{:?} {:#x} in {}", uop, a, fm);
    }

    #[test]
    fn float_compare_min_max_select((fm, a, b) in fmt_and_words(), op in 0usize..6, c: bool) {
        let (e, f) = (fm.exp_bits, fm.frac_bits);
        let (x, y) = (value_narrow(a, e, f), value_narrow(b, e, f));
        let (fa_, fb_) = (float_field(A, fm), float_field(B, fm));
        let flag = Field::flag(D);
        let cop = CmpOp::ALL[op];
        let want = match cop {
            CmpOp::Eq => x == y, CmpOp::Ne => x != y, CmpOp::Lt => x < y,
            CmpOp::Le => x <= y, CmpOp::Gt => x > y, CmpOp::Ge => x >= y,
        };
        let got = exec(Instr::Cmp { op: cop, d: flag, a: fa_.into(), b: fb_.into() },
                       &[(fa_, a), (fb_, b)], flag);
        prop_assert_eq!(got, u64::from(want), "{:?} {} {}", cop, x, y);
        let fd_ = float_field(D, fm);
        for (bop, is_min) in [(BinOp::Min, true), (BinOp::Max, false)] {
            let want = match (x.is_nan(), y.is_nan()) {
                (true, true) => nan_of(e, f),
                (true, false) => b,
                (false, true) => a,
                _ if x == y && x == 0.0 => {
                    // min prefers −0, max +0
                    let neg = if is_min { x.is_sign_negative() || y.is_sign_negative() }
                              else { x.is_sign_negative() && y.is_sign_negative() };
                    if neg { 1u64 << (e + f) } else { 0 }
                }
                _ => if (x < y) == is_min { a } else { b },
            };
            let got = exec(Instr::Bin { op: bop, d: fd_, a: fa_.into(), b: fb_.into() },
                           &[(fa_, a), (fb_, b)], fd_);
            prop_assert_eq!(got, want, "{:?} {:#x} {:#x} in {}", bop, a, b, fm);
        }
        let cf = Field::flag(C);
        let got = exec(Instr::Sel { d: fd_, c: cf.into(), a: fa_.into(), b: fb_.into() },
                       &[(fa_, a), (fb_, b), (cf, u64::from(c))], fd_);
        prop_assert_eq!(got, if c { a } else { b });
    }

    #[test]
    fn float_to_float(fa in float_fmt(), fd in float_fmt(), seed: u64) {
        let (ea, fra) = (fa.exp_bits, fa.frac_bits);
        let a = seed & ((1u64 << fa.width()) - 1);
        let x = value_narrow(a, ea, fra);
        let want = round_narrow(x, fd.exp_bits, fd.frac_bits);
        let (fa_, fd_) = (float_field(A, fa), float_field(D, fd));
        let got = exec(Instr::Cvt { d: fd_, a: fa_.into(), mode: CvtMode::Round }, &[(fa_, a)], fd_);
        prop_assert_eq!(got, want, "{:#x} {} → {}", a, fa, fd);
        if fd == FloatFmt::SINGLE && !x.is_nan() {
            prop_assert_eq!(got, u64::from((x as f32).to_bits()));
        }
    }

    // fixed → float: |S·2^−e| stays above the normal range's bottom (e ≤ 100), and
    // for narrow targets S has ≤ 53 bits so that S is an exact f64
    #[test]
    fn fixed_to_float(ff in fixed_fmt(1, 64, -200, 100), fd in float_fmt(), a in raw()) {
        let s = s_of(ff, a);
        let want = if fd == FloatFmt::SINGLE {
            let r = (s as f32) * 2f32.powi(-ff.exp.clamp(-127, 127)) * 2f32.powi(-(ff.exp - ff.exp.clamp(-127, 127)));
            if s == 0 { 0 } else { u64::from(r.to_bits()) }
        } else if ff.width() <= 53 {
            let r = (s as f64) * 2f64.powi(-ff.exp);
            if s == 0 { 0 } else { round_narrow(r, fd.exp_bits, fd.frac_bits) }
        } else {
            return Ok(());
        };
        let (fa_, fd_) = (fixed_field(A, ff), float_field(D, fd));
        let got = exec(Instr::Cvt { d: fd_, a: fa_.into(), mode: CvtMode::Round }, &[(fa_, a)], fd_);
        prop_assert_eq!(got, want, "{} ({}) → {}", s, ff, fd);
    }

    #[test]
    fn float_to_fixed((fm, a, _b) in fmt_and_words(), fd in fixed_fmt(1, 64, -60, 60)) {
        let x = value_narrow(a, fm.exp_bits, fm.frac_bits);
        let want = if x.is_nan() {
            0
        } else if x == f64::INFINITY {
            sat(fd, i128::MAX)
        } else if x == f64::NEG_INFINITY {
            sat(fd, i128::MIN)
        } else {
            let r = (x * 2f64.powi(fd.exp)).round_ties_even(); // exact: ≤ 24 significant bits
            if r >= 2f64.powi(100) { sat(fd, i128::MAX) }
            else if r <= -2f64.powi(100) { sat(fd, i128::MIN) }
            else { sat(fd, r as i128) }
        };
        let (fa_, fd_) = (float_field(A, fm), fixed_field(D, fd));
        let got = exec(Instr::Cvt { d: fd_, a: fa_.into(), mode: CvtMode::Round }, &[(fa_, a)], fd_);
        prop_assert_eq!(got, want, "{} ({:#x} in {}) → {}", x, a, fm, fd);
    }
}

// ---- moves, enables, any, backing store -------------------------------------------

use common::exec_per_pe;
use pfman_sim::reference::RefState;

/// A field value for every PE of the tiny region.
fn per_pe() -> impl Strategy<Value = [u64; 8]> {
    prop::array::uniform8(any::<u64>())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]

    #[test]
    fn mov_copies_bits_and_encodes_immediates(f in fixed_fmt(1, 64, -20, 20), fl in float_fmt(),
                                              a in raw(), v in any::<i32>(), r in -1e6f64..1e6) {
        let (fa_, fd_) = (fixed_field(A, f), fixed_field(D, f));
        let m = if f.width() == 64 { u64::MAX } else { (1u64 << f.width()) - 1 };
        prop_assert_eq!(exec(Instr::Mov { d: fd_, a: fa_.into() }, &[(fa_, a)], fd_), a & m);
        // an integer immediate in a fixed destination: v · 2^e rounded, saturated
        let want = store_scaled(f, i128::from(v), f.exp);
        prop_assert_eq!(exec(Instr::Mov { d: fd_, a: Operand::Imm(Imm::int(i64::from(v))) }, &[], fd_), want);
        // a real immediate in a float destination: rounded once
        let ff = float_field(D, fl);
        let want = round_narrow(r, fl.exp_bits, fl.frac_bits);
        prop_assert_eq!(exec(Instr::Mov { d: ff, a: Operand::Imm(Imm::real(r)) }, &[], ff), want);
        prop_assert_eq!(exec(Instr::Mov { d: ff, a: Operand::Imm(Imm::real(-0.0)) }, &[], ff),
                        1u64 << (fl.exp_bits + fl.frac_bits));
    }

    /// if (c1) { v = 1; if (c2) v = 2; else v = 3; } else { v = 4; } — with random
    /// conditions and random starting enables, checked against plain booleans.
    #[test]
    fn nested_enable_scopes(c1 in any::<u8>(), c2 in any::<u8>(), en in any::<u8>(), old in per_pe()) {
        let (f1, f2) = (Field::flag(A), Field::flag(A + 1));
        let (s1, s2) = (Field::flag(B), Field::flag(B + 1));
        let v = fixed_field(D, FixedFmt::u(8, 0));
        let mov = |n: i64| Instr::Mov { d: v, a: Operand::Imm(Imm::int(n)) };
        let stream = Stream::new(vec![
            Instr::Any,
            Instr::EnSave { f: s1 },
            Instr::EnAnd { f: f1 },
            mov(1),
            Instr::EnSave { f: s2 },
            Instr::EnAnd { f: f2 },
            mov(2),
            Instr::EnElse { f: s2 },
            mov(3),
            Instr::Any,
            Instr::EnRestore { f: s2 },
            Instr::EnElse { f: s1 },
            mov(4),
            Instr::EnRestore { f: s1 },
        ]);
        let bit = |x: u8, pe: usize| (x >> pe) & 1 == 1;
        let st: RefState = exec_per_pe(
            &stream,
            |pe| vec![(f1, u64::from(bit(c1, pe))), (f2, u64::from(bit(c2, pe))), (v, old[pe] & 0xFF)],
            |pe| bit(en, pe),
        );
        let mut inner_any = false;
        #[allow(clippy::needless_range_loop)]
        for pe in 0..8 {
            let want = if !bit(en, pe) {
                old[pe] & 0xFF
            } else if bit(c1, pe) {
                // the second `any` runs in the inner else branch
                inner_any |= !bit(c2, pe);
                if bit(c2, pe) { 2 } else { 3 }
            } else {
                4
            };
            prop_assert_eq!(st.read(pe, &v), want, "PE {}", pe);
            prop_assert_eq!(st.enable[pe], bit(en, pe));
            prop_assert_eq!(st.read(pe, &s1), u64::from(bit(en, pe)));
        }
        prop_assert_eq!(st.any.clone(), vec![en != 0, inner_any]);
    }

    #[test]
    fn enable_all_and_any(en in any::<u8>(), c in any::<u8>()) {
        let f = Field::flag(A);
        let stream = Stream::new(vec![Instr::EnAnd { f }, Instr::Any, Instr::EnAll, Instr::Any]);
        let st = exec_per_pe(&stream, |pe| vec![(f, u64::from((c >> pe) & 1))], |pe| (en >> pe) & 1 == 1);
        prop_assert_eq!(st.any.clone(), vec![en & c != 0, true]);
        prop_assert!(st.enable.iter().all(|&e| e));
    }

    #[test]
    fn backing_store_load_and_store(w in 1u32..=64, vals in per_pe(), en in any::<u8>()) {
        let m = if w == 64 { u64::MAX } else { (1u64 << w) - 1 };
        let f = fixed_field(A, FixedFmt::u(w, 0));
        let d = fixed_field(D, FixedFmt::u(w, 0));
        let bf = BackingField { addr: 0, width: w };
        // store A to the backing store, then load it into D: enabled PEs get A back,
        // disabled PEs keep D's old value (0)
        let stream = Stream::new(vec![Instr::Store { dst: bf, a: f }, Instr::Load { d, src: bf }]);
        let st = exec_per_pe(&stream, |pe| vec![(f, vals[pe])], |pe| (en >> pe) & 1 == 1);
        #[allow(clippy::needless_range_loop)]
        for pe in 0..8 {
            let on = (en >> pe) & 1 == 1;
            prop_assert_eq!(st.read(pe, &d), if on { vals[pe] & m } else { 0 });
        }
    }
}
