//! The fused single-pass paths: instructions whose fields each lie in one 32-bit
//! word run per lane in `u32`/`f32` without staging the lanes in buffers.

use super::*;

/// A field that lies within one 32-bit word: (word column, offset, mask).
pub(super) fn one_word(f: &Field) -> Option<(usize, u32, u32)> {
    let off = f.addr % 32;
    (off + f.width <= 32).then(|| ((f.addr / 32) as usize, off, low_mask(f.width) as u32))
}

/// Whether every lane of a chunk is enabled (then the fused loops merge under the
/// field mask alone and do not read the enable flags).
#[inline]
pub(super) fn all_on(en: &[u32]) -> bool {
    en.iter().fold(u32::MAX, |a, &e| a & e) == u32::MAX
}

/// The fused single-pass path for two-source instructions whose fields each lie in
/// one 32-bit word: per lane, extract both sources, compute, and merge into the
/// destination word under the enable mask, without staging lanes in buffers.
/// Returns false (and does nothing) when the instruction does not qualify.
#[allow(clippy::too_many_arguments)]
pub(super) fn fused_bin(
    mem: &mut [u32],
    pes: usize,
    enable: &[u32],
    start: usize,
    n: usize,
    o: BinOp,
    d: &Field,
    srcs: &[(Src, Format)],
) -> bool {
    let (Some(&(Src::F(fa), _)), Some(&(Src::F(fb), _))) = (srcs.first(), srcs.get(1)) else {
        return false;
    };
    let (Some(da), Some(aa), Some(ba)) = (one_word(d), one_word(&fa), one_word(&fb)) else {
        return false;
    };
    let en = &enable[start..start + n];
    match (fa.fmt, fb.fmt, d.fmt) {
        (Format::Float(FloatFmt::SINGLE), _, _) => {
            match o {
                BinOp::Add => fused2(mem, pes, start, n, en, da, aa, ba, F32Op::<0>),
                BinOp::Sub => fused2(mem, pes, start, n, en, da, aa, ba, F32Op::<1>),
                BinOp::Mul => fused2(mem, pes, start, n, en, da, aa, ba, F32Op::<2>),
                BinOp::Div => fused2(mem, pes, start, n, en, da, aa, ba, F32Op::<3>),
                BinOp::Min => fused2(mem, pes, start, n, en, da, aa, ba, F32Op::<4>),
                BinOp::Max => fused2(mem, pes, start, n, en, da, aa, ba, F32Op::<5>),
                _ => return false,
            }
            true
        }
        (Format::Fixed(x), Format::Fixed(y), Format::Fixed(z))
            if x.width() <= 31 && y.width() <= 31 =>
        {
            // exponent of the exact result, and the right shift into z
            let e_res = if o == BinOp::Mul {
                x.exp + y.exp
            } else {
                x.exp
            };
            let k = e_res - z.exp;
            if !(0..=62).contains(&k) {
                return false;
            }
            let k = k as u32;
            let sh = |f: FixedFmt| if f.signed { 64 - f.width() } else { 0 };
            let p = FixOp {
                sha: sh(x),
                shb: sh(y),
                k,
                half: if k == 0 { 1 } else { 1i64 << (k - 1) },
                rm: (1i64 << k) - 1,
                lo: z.min_stored() as i64,
                hi: z.max_stored() as i64,
                zmask: low_mask(z.width()),
            };
            if !matches!(
                o,
                BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Min | BinOp::Max
            ) {
                return false;
            }
            let narrow = z.width() <= 31
                && k <= 30
                && if o == BinOp::Mul {
                    (x.width() - x.signed as u32) + (y.width() - y.signed as u32) <= 30
                } else {
                    x.width() <= 30 && y.width() <= 30
                };
            if narrow {
                let q = FixOp32 {
                    sha: p.sha.saturating_sub(32),
                    shb: p.shb.saturating_sub(32),
                    k,
                    half: p.half as i32,
                    rm: p.rm as i32,
                    lo: p.lo as i32,
                    hi: p.hi as i32,
                    zmask: p.zmask as u32,
                };
                macro_rules! go {
                    ($r:literal) => {
                        match o {
                            BinOp::Add => {
                                fused2(mem, pes, start, n, en, da, aa, ba, FixBin32::<0, $r>(q))
                            }
                            BinOp::Sub => {
                                fused2(mem, pes, start, n, en, da, aa, ba, FixBin32::<1, $r>(q))
                            }
                            BinOp::Mul => {
                                fused2(mem, pes, start, n, en, da, aa, ba, FixBin32::<2, $r>(q))
                            }
                            BinOp::Min => {
                                fused2(mem, pes, start, n, en, da, aa, ba, FixBin32::<3, $r>(q))
                            }
                            _ => fused2(mem, pes, start, n, en, da, aa, ba, FixBin32::<4, $r>(q)),
                        }
                    };
                }
                if k == 0 {
                    go!(false)
                } else {
                    go!(true)
                }
                return true;
            }
            match o {
                BinOp::Add => fused2(mem, pes, start, n, en, da, aa, ba, FixBin::<0>(p)),
                BinOp::Sub => fused2(mem, pes, start, n, en, da, aa, ba, FixBin::<1>(p)),
                BinOp::Mul => fused2(mem, pes, start, n, en, da, aa, ba, FixBin::<2>(p)),
                BinOp::Min => fused2(mem, pes, start, n, en, da, aa, ba, FixBin::<3>(p)),
                BinOp::Max => fused2(mem, pes, start, n, en, da, aa, ba, FixBin::<4>(p)),
                _ => return false,
            }
            true
        }
        _ => false,
    }
}

/// IEEE single compares eq, ne, lt, le, gt, ge (by `OP` 0..=5) into a 1-bit result.
#[derive(Clone, Copy)]
pub(super) struct F32Cmp<const OP: u8>;

impl<const OP: u8> Lane2 for F32Cmp<OP> {
    #[inline(always)]
    fn f(self, x: u32, y: u32) -> u32 {
        let (x, y) = (f32::from_bits(x), f32::from_bits(y));
        (match OP {
            0 => x == y,
            1 => x != y,
            2 => x < y,
            3 => x <= y,
            4 => x > y,
            _ => x >= y,
        }) as u32
    }
}

/// The fused path of IEEE-single compares whose fields each lie in one 32-bit
/// word. Returns false (and does nothing) when the instruction does not qualify.
#[allow(clippy::too_many_arguments)]
pub(super) fn fused_cmp(
    mem: &mut [u32],
    pes: usize,
    enable: &[u32],
    start: usize,
    n: usize,
    o: CmpOp,
    d: &Field,
    srcs: &[(Src, Format)],
) -> bool {
    let (Some(&(Src::F(fa), _)), Some(&(Src::F(fb), _))) = (srcs.first(), srcs.get(1)) else {
        return false;
    };
    if fa.fmt != Format::Float(FloatFmt::SINGLE) || fb.fmt != fa.fmt {
        return false;
    }
    let (Some(da), Some(aa), Some(ba)) = (one_word(d), one_word(&fa), one_word(&fb)) else {
        return false;
    };
    let en = &enable[start..start + n];
    match o {
        CmpOp::Eq => fused2(mem, pes, start, n, en, da, aa, ba, F32Cmp::<0>),
        CmpOp::Ne => fused2(mem, pes, start, n, en, da, aa, ba, F32Cmp::<1>),
        CmpOp::Lt => fused2(mem, pes, start, n, en, da, aa, ba, F32Cmp::<2>),
        CmpOp::Le => fused2(mem, pes, start, n, en, da, aa, ba, F32Cmp::<3>),
        CmpOp::Gt => fused2(mem, pes, start, n, en, da, aa, ba, F32Cmp::<4>),
        CmpOp::Ge => fused2(mem, pes, start, n, en, da, aa, ba, F32Cmp::<5>),
    }
    true
}

/// The fused path of `sel` when both choices have the destination's format (a
/// float, or a fixed format of at most 31 bits, where `sel` copies bits) and every
/// field lies in one 32-bit word: the source lanes are staged in `u32` buffers
/// (so that the destination may alias any of them), then merged in one pass.
pub(super) fn fused_sel(
    mem: &mut [u32],
    pes: usize,
    enable: &[u32],
    start: usize,
    n: usize,
    d: &Field,
    srcs: &[(Src, Format)],
) -> bool {
    let [(Src::F(fc), _), (Src::F(fa), _), (Src::F(fb), _)] = srcs else {
        return false;
    };
    if fa.fmt != d.fmt || fb.fmt != d.fmt || !(d.fmt.is_float() || d.fmt.width() <= 31) {
        return false;
    }
    let (Some(dd), Some(cc), Some(aa), Some(bb)) =
        (one_word(d), one_word(fc), one_word(fa), one_word(fb))
    else {
        return false;
    };
    let mut x = [[0u32; CHUNK]; 3];
    for (buf, &(k, _, _)) in x.iter_mut().zip(&[cc, aa, bb]) {
        buf[..n].copy_from_slice(&mem[k * pes + start..k * pes + start + n]);
    }
    let en = &enable[start..start + n];
    let full = [dd, aa, bb]
        .iter()
        .all(|&(_, o, m)| o == 0 && m == u32::MAX);
    let dcol = &mut mem[dd.0 * pes + start..dd.0 * pes + start + n];
    match (all_on(en), full) {
        (true, true) => sel_in::<true, true>(dcol, en, &x, dd, cc, aa, bb),
        (false, true) => sel_in::<false, true>(dcol, en, &x, dd, cc, aa, bb),
        (true, false) => sel_in::<true, false>(dcol, en, &x, dd, cc, aa, bb),
        (false, false) => sel_in::<false, false>(dcol, en, &x, dd, cc, aa, bb),
    }
    true
}

/// The merge loop of [`fused_sel`] (`ALL`: every lane enabled; `FULL`: the
/// destination and both choices are whole words).
#[inline(always)]
pub(super) fn sel_in<const ALL: bool, const FULL: bool>(
    d: &mut [u32],
    en: &[u32],
    [xc, xa, xb]: &[[u32; CHUNK]; 3],
    (_, od, md): (usize, u32, u32),
    (_, oc, _): (usize, u32, u32),
    (_, oa, ma): (usize, u32, u32),
    (_, ob, mb): (usize, u32, u32),
) {
    let dm = md << od;
    for ((((w, &e), &c), &a), &b) in d.iter_mut().zip(en).zip(xc).zip(xa).zip(xb) {
        let (a, b) = if FULL {
            (a, b)
        } else {
            ((a >> oa) & ma, (b >> ob) & mb)
        };
        let v = if (c >> oc) & 1 == 1 { a } else { b };
        *w = if ALL && FULL {
            v
        } else if FULL {
            (*w & !e) | (v & e)
        } else {
            let mm = if ALL { dm } else { dm & e };
            (*w & !mm) | ((v << od) & mm)
        };
    }
}

/// A per-lane one-source operation on raw bits (monomorphized into [`fused1`]).
pub(super) trait Lane1: Copy {
    fn f(self, x: u32) -> u32;
}

/// IEEE single neg, abs, sqrt, floor (by `OP` 0..=3), NaNs canonical.
#[derive(Clone, Copy)]
pub(super) struct F32Un<const OP: u8>;

impl<const OP: u8> Lane1 for F32Un<OP> {
    #[inline(always)]
    fn f(self, x: u32) -> u32 {
        let x = f32::from_bits(x);
        canon32(match OP {
            0 => -x,
            1 => x.abs(),
            2 => x.sqrt(),
            _ => x.floor(),
        })
    }
}

/// IEEE single → fixed of at most 50 bits (round to nearest even, saturate, NaN → 0);
/// `W32` when the destination's range fits an `i32` (a packed conversion on SSE2).
#[derive(Clone, Copy)]
pub(super) struct F32ToFix<const W32: bool> {
    scale: f64,
    lo: f64,
    hi: f64,
    mask: u64,
}

impl<const W32: bool> Lane1 for F32ToFix<W32> {
    #[inline(always)]
    fn f(self, v: u32) -> u32 {
        // Adding and subtracting 1.5·2^52 rounds |x| < 2^51 to an integer with ties
        // to even (the FPU's mode); clamping first keeps |x| that small.
        const MAGIC: f64 = 6755399441055744.0;
        let x = f32::from_bits(v) as f64 * self.scale;
        let c = if x < self.lo - 1.0 {
            self.lo - 1.0
        } else if x > self.hi + 1.0 {
            self.hi + 1.0
        } else {
            x
        };
        let r = (c + MAGIC) - MAGIC;
        let r = if r < self.lo {
            self.lo
        } else if r > self.hi {
            self.hi
        } else {
            r
        };
        let r = if x.is_nan() { 0.0 } else { r };
        let i = if W32 { r as i32 as i64 } else { r as i64 };
        ((i as u64) & self.mask) as u32
    }
}

/// IEEE single → fixed of at most 22 bits at an exponent in 0..=100, in `f32`
/// lanes (four to an SSE2 register): the product by `2^exp` is exact or overflows
/// to a saturating infinity, the bounds ± 1 are exact singles, and adding
/// 1.5·2^23 rounds |x| ≤ 2^22 + 1 to an integer with ties to even.
#[derive(Clone, Copy)]
pub(super) struct F32ToFixNarrow {
    scale: f32,
    lo: f32,
    hi: f32,
    ilo: i32,
    ihi: i32,
    mask: u32,
}

impl Lane1 for F32ToFixNarrow {
    #[inline(always)]
    fn f(self, v: u32) -> u32 {
        // t = c + 1.5·2^23 lies in [2^23, 2^24], where consecutive singles differ by
        // one: its bits minus those of 1.5·2^23 are the rounded integer. (This
        // replaces a saturating `as i32`, which SSE2 cannot do four lanes at a time.)
        const MAGIC: f32 = 12582912.0;
        let x = f32::from_bits(v) * self.scale;
        let c = if x < self.lo - 1.0 {
            self.lo - 1.0
        } else if x > self.hi + 1.0 {
            self.hi + 1.0
        } else {
            x
        };
        let i = ((c + MAGIC).to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32);
        let i = i.max(self.ilo).min(self.ihi);
        let i = if x.is_nan() { 0 } else { i };
        (i as u32) & self.mask
    }
}

/// Fixed of at most 24 bits at an exponent in -127..=126 → IEEE single, in `f32`
/// lanes: the integer converts exactly and the product by the normal power of two
/// `2^-exp` is the one rounding.
#[derive(Clone, Copy)]
pub(super) struct FixToF32Narrow {
    sh: u32,
    scale: f32,
}

impl Lane1 for FixToF32Narrow {
    #[inline(always)]
    fn f(self, v: u32) -> u32 {
        let s = (v << self.sh) as i32 >> self.sh;
        (s as f32 * self.scale).to_bits()
    }
}

/// Fixed of at most 53 bits → IEEE single (one rounding, in `as f32`).
#[derive(Clone, Copy)]
pub(super) struct FixToF32 {
    sh: u32,
    scale: f64,
}

impl Lane1 for FixToF32 {
    #[inline(always)]
    fn f(self, v: u32) -> u32 {
        let s = (((v as u64) << self.sh) as i64) >> self.sh;
        ((s as f64 * self.scale) as f32).to_bits()
    }
}

/// The fused single-pass path for one-source float operations and float ↔ fixed
/// conversions on fields within one word. `u` is `None` for `cvt`.
#[allow(clippy::too_many_arguments)]
pub(super) fn fused_un(
    mem: &mut [u32],
    pes: usize,
    enable: &[u32],
    start: usize,
    n: usize,
    u: Option<UnOp>,
    d: &Field,
    srcs: &[(Src, Format)],
) -> bool {
    let Some(&(Src::F(fa), _)) = srcs.first() else {
        return false;
    };
    let (Some(da), Some(aa)) = (one_word(d), one_word(&fa)) else {
        return false;
    };
    let en = &enable[start..start + n];
    match (u, fa.fmt, d.fmt) {
        (Some(u), Format::Float(FloatFmt::SINGLE), Format::Float(FloatFmt::SINGLE)) => {
            match u {
                UnOp::Neg => fused1(mem, pes, start, n, en, da, aa, F32Un::<0>),
                UnOp::Abs => fused1(mem, pes, start, n, en, da, aa, F32Un::<1>),
                UnOp::Sqrt => fused1(mem, pes, start, n, en, da, aa, F32Un::<2>),
                UnOp::Floor => fused1(mem, pes, start, n, en, da, aa, F32Un::<3>),
                UnOp::Not => return false,
            }
            true
        }
        (None, Format::Float(FloatFmt::SINGLE), Format::Fixed(z))
            if z.width() <= 22 && (0..=100).contains(&z.exp) =>
        {
            let op = F32ToFixNarrow {
                scale: pow2f(z.exp) as f32,
                lo: z.min_stored() as f32,
                hi: z.max_stored() as f32,
                ilo: z.min_stored() as i32,
                ihi: z.max_stored() as i32,
                mask: low_mask(z.width()) as u32,
            };
            fused1(mem, pes, start, n, en, da, aa, op);
            true
        }
        (None, Format::Float(FloatFmt::SINGLE), Format::Fixed(z)) if z.width() <= 50 => {
            let (scale, lo, hi) = (pow2f(z.exp), z.min_stored() as f64, z.max_stored() as f64);
            let mask = low_mask(z.width());
            if z.width() <= 31 {
                let op = F32ToFix::<true> {
                    scale,
                    lo,
                    hi,
                    mask,
                };
                fused1(mem, pes, start, n, en, da, aa, op);
            } else {
                let op = F32ToFix::<false> {
                    scale,
                    lo,
                    hi,
                    mask,
                };
                fused1(mem, pes, start, n, en, da, aa, op);
            }
            true
        }
        (None, Format::Fixed(x), Format::Float(FloatFmt::SINGLE))
            if x.width() <= 24 && (-127..=126).contains(&x.exp) =>
        {
            let op = FixToF32Narrow {
                sh: if x.signed { 32 - x.width() } else { 0 },
                scale: pow2f(-x.exp) as f32,
            };
            fused1(mem, pes, start, n, en, da, aa, op);
            true
        }
        (None, Format::Fixed(x), Format::Float(FloatFmt::SINGLE)) if x.width() <= 53 => {
            let op = FixToF32 {
                sh: if x.signed { 64 - x.width() } else { 0 },
                scale: pow2f(-x.exp),
            };
            fused1(mem, pes, start, n, en, da, aa, op);
            true
        }
        _ => false,
    }
}

/// The single-pass lane loop of [`fused_un`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn fused1(
    mem: &mut [u32],
    pes: usize,
    start: usize,
    n: usize,
    en: &[u32],
    d: (usize, u32, u32),
    a: (usize, u32, u32),
    op: impl Lane1,
) {
    let full = |(_, o, m): (usize, u32, u32)| o == 0 && m == u32::MAX;
    match (all_on(en), full(a), full(d)) {
        (true, true, true) => fused1_in::<true, true, true>(mem, pes, start, n, en, d, a, op),
        (true, true, false) => fused1_in::<true, true, false>(mem, pes, start, n, en, d, a, op),
        (true, false, true) => fused1_in::<true, false, true>(mem, pes, start, n, en, d, a, op),
        (true, false, false) => fused1_in::<true, false, false>(mem, pes, start, n, en, d, a, op),
        (false, true, true) => fused1_in::<false, true, true>(mem, pes, start, n, en, d, a, op),
        (false, true, false) => fused1_in::<false, true, false>(mem, pes, start, n, en, d, a, op),
        (false, false, true) => fused1_in::<false, false, true>(mem, pes, start, n, en, d, a, op),
        (false, false, false) => fused1_in::<false, false, false>(mem, pes, start, n, en, d, a, op),
    }
}

/// [`fused1`] for a chunk whose lanes are all enabled (`ALL`) or not, with a
/// source (`FA`) and a destination (`FD`) that are whole 32-bit words or not.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn fused1_in<const ALL: bool, const FA: bool, const FD: bool>(
    mem: &mut [u32],
    pes: usize,
    start: usize,
    n: usize,
    en: &[u32],
    (kd, od, md): (usize, u32, u32),
    (ka, oa, ma): (usize, u32, u32),
    op: impl Lane1,
) {
    let (lo, hi) = mem.split_at_mut(kd * pes);
    let (dcol, rest) = hi.split_at_mut(pes);
    let dm = md << od;
    let d = &mut dcol[start..start + n];
    let merge = |w: u32, v: u32, e: u32| {
        if ALL && FD {
            v
        } else if FD {
            (w & !e) | (v & e)
        } else {
            let mm = if ALL { dm } else { dm & e };
            (w & !mm) | ((v << od) & mm)
        }
    };
    let get = |x: u32| if FA { x } else { (x >> oa) & ma };
    use std::cmp::Ordering::*;
    match ka.cmp(&kd) {
        Equal => {
            for (w, &e) in d.iter_mut().zip(en) {
                *w = merge(*w, op.f(get(*w)), e);
            }
        }
        o => {
            let a = if o == Less {
                &lo[ka * pes + start..ka * pes + start + n]
            } else {
                &rest[(ka - kd - 1) * pes + start..(ka - kd - 1) * pes + start + n]
            };
            for ((w, &x), &e) in d.iter_mut().zip(a).zip(en) {
                *w = merge(*w, op.f(get(x)), e);
            }
        }
    }
}

/// A per-lane two-source operation on raw bits (monomorphized into [`fused2`]).
pub(super) trait Lane2: Copy {
    fn f(self, x: u32, y: u32) -> u32;
}

/// IEEE single add, sub, mul, div, min, max (by `OP` 0..=5), NaNs canonical.
#[derive(Clone, Copy)]
pub(super) struct F32Op<const OP: u8>;

impl<const OP: u8> Lane2 for F32Op<OP> {
    #[inline(always)]
    fn f(self, x: u32, y: u32) -> u32 {
        let (x, y) = (f32::from_bits(x), f32::from_bits(y));
        canon32(match OP {
            0 => x + y,
            1 => x - y,
            2 => x * y,
            3 => x / y,
            4 => fmin32(x, y),
            _ => fmax32(x, y),
        })
    }
}

/// Narrow fixed operands: sign-extension shifts, rounding right shift `k` (ties to
/// even) and saturation into the destination.
#[derive(Clone, Copy)]
pub(super) struct FixOp {
    sha: u32,
    shb: u32,
    k: u32,
    half: i64,
    rm: i64,
    lo: i64,
    hi: i64,
    zmask: u64,
}

/// Fixed add, sub, mul, min, max (by `OP` 0..=4) on [`FixOp`] operands.
#[derive(Clone, Copy)]
pub(super) struct FixBin<const OP: u8>(FixOp);

impl<const OP: u8> Lane2 for FixBin<OP> {
    #[inline(always)]
    fn f(self, x: u32, y: u32) -> u32 {
        let p = self.0;
        let a = (((x as u64) << p.sha) as i64) >> p.sha;
        let b = (((y as u64) << p.shb) as i64) >> p.shb;
        let v = match OP {
            0 => a + b,
            1 => a - b,
            2 => a * b,
            3 => a.min(b),
            _ => a.max(b),
        };
        let q = v >> p.k;
        let rem = v & p.rm;
        let up = (rem > p.half) | ((rem == p.half) & (q & 1 == 1));
        (((q + up as i64).max(p.lo).min(p.hi) as u64) & p.zmask) as u32
    }
}

/// [`FixOp`] in 32-bit lanes, for operands and results that fit them (these
/// vectorize on SSE2, whose 64-bit arithmetic shifts and compares do not exist).
#[derive(Clone, Copy)]
pub(super) struct FixOp32 {
    sha: u32,
    shb: u32,
    k: u32,
    half: i32,
    rm: i32,
    lo: i32,
    hi: i32,
    zmask: u32,
}

/// Fixed add, sub, mul, min, max (by `OP` 0..=4) in 32-bit lanes; `ROUND` when the
/// result needs a rounding right shift (`k > 0`).
#[derive(Clone, Copy)]
pub(super) struct FixBin32<const OP: u8, const ROUND: bool>(FixOp32);

impl<const OP: u8, const ROUND: bool> Lane2 for FixBin32<OP, ROUND> {
    #[inline(always)]
    fn f(self, x: u32, y: u32) -> u32 {
        let p = self.0;
        let a = (x << p.sha) as i32 >> p.sha;
        let b = (y << p.shb) as i32 >> p.shb;
        let v = match OP {
            0 => a + b,
            1 => a - b,
            2 => a * b,
            3 => a.min(b),
            _ => a.max(b),
        };
        let r = if ROUND {
            let q = v >> p.k;
            let rem = v & p.rm;
            let up = (rem > p.half) | ((rem == p.half) & (q & 1 == 1));
            q + up as i32
        } else {
            v
        };
        r.max(p.lo).min(p.hi) as u32 & p.zmask
    }
}

/// The single-pass lane loop of [`fused_bin`]; handles a destination word column
/// shared with either source (read before write, per lane).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn fused2(
    mem: &mut [u32],
    pes: usize,
    start: usize,
    n: usize,
    en: &[u32],
    d: (usize, u32, u32),
    a: (usize, u32, u32),
    b: (usize, u32, u32),
    op: impl Lane2,
) {
    // whole-word operands (IEEE singles at addr % 32 == 0) need no shifts or masks
    let full = [d, a, b].iter().all(|&(_, o, m)| o == 0 && m == u32::MAX);
    match (all_on(en), full) {
        (true, true) => fused2_in::<true, true>(mem, pes, start, n, en, d, a, b, op),
        (false, true) => fused2_in::<false, true>(mem, pes, start, n, en, d, a, b, op),
        (true, false) => fused2_in::<true, false>(mem, pes, start, n, en, d, a, b, op),
        (false, false) => fused2_in::<false, false>(mem, pes, start, n, en, d, a, b, op),
    }
}

/// [`fused2`] for a chunk whose lanes are all enabled (`ALL`) or not, on operands
/// that are all whole 32-bit words (`FULL`) or not.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn fused2_in<const ALL: bool, const FULL: bool>(
    mem: &mut [u32],
    pes: usize,
    start: usize,
    n: usize,
    en: &[u32],
    (kd, od, md): (usize, u32, u32),
    (ka, oa, ma): (usize, u32, u32),
    (kb, ob, mb): (usize, u32, u32),
    op: impl Lane2,
) {
    let (lo, hi) = mem.split_at_mut(kd * pes);
    let (dcol, rest) = hi.split_at_mut(pes);
    let col = |k: usize| -> Option<&[u32]> {
        use std::cmp::Ordering::*;
        match k.cmp(&kd) {
            Less => Some(&lo[k * pes + start..k * pes + start + n]),
            Greater => Some(&rest[(k - kd - 1) * pes + start..(k - kd - 1) * pes + start + n]),
            Equal => None,
        }
    };
    let dm = md << od;
    let d = &mut dcol[start..start + n];
    macro_rules! merge {
        ($w:expr, $v:expr, $e:expr) => {{
            if ALL && FULL {
                $v
            } else if FULL {
                ($w & !$e) | ($v & $e)
            } else {
                let mm = if ALL { dm } else { dm & $e };
                ($w & !mm) | (($v << od) & mm)
            }
        }};
    }
    macro_rules! get {
        ($x:expr, $o:expr, $m:expr) => {
            if FULL { $x } else { ($x >> $o) & $m }
        };
    }
    match (col(ka), col(kb)) {
        (Some(a), Some(b)) => {
            for (((w, &x), &y), &e) in d.iter_mut().zip(a).zip(b).zip(en) {
                let v = op.f(get!(x, oa, ma), get!(y, ob, mb));
                *w = merge!(*w, v, e);
            }
        }
        (None, Some(b)) => {
            for ((w, &y), &e) in d.iter_mut().zip(b).zip(en) {
                let v = op.f(get!(*w, oa, ma), get!(y, ob, mb));
                *w = merge!(*w, v, e);
            }
        }
        (Some(a), None) => {
            for ((w, &x), &e) in d.iter_mut().zip(a).zip(en) {
                let v = op.f(get!(x, oa, ma), get!(*w, ob, mb));
                *w = merge!(*w, v, e);
            }
        }
        (None, None) => {
            for (w, &e) in d.iter_mut().zip(en) {
                let v = op.f(get!(*w, oa, ma), get!(*w, ob, mb));
                *w = merge!(*w, v, e);
            }
        }
    }
}
