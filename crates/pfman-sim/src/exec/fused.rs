//! The fused single-pass paths: instructions whose fields each lie in one 32-bit
//! word run per lane in `u32`/`f32` without staging the lanes in buffers.

use super::*;

/// What a fused kernel works on: one chunk's memory columns and enable flags, and
/// `u32` staging buffers for operands that straddle two words.
pub(super) struct Cx<'a> {
    pub(super) mem: &'a mut [u32],
    pub(super) pes: usize,
    pub(super) start: usize,
    pub(super) n: usize,
    /// The chunk's enable flags (`n` of them).
    pub(super) en: &'a [u32],
    pub(super) t: &'a mut Lanes32,
}

/// `u32` lane buffers for two sources and a result, reused by every instruction.
pub(super) struct Lanes32 {
    pub(super) a: Box<[u32; CHUNK]>,
    pub(super) b: Box<[u32; CHUNK]>,
    pub(super) d: Box<[u32; CHUNK]>,
}

impl Lanes32 {
    pub(super) fn new() -> Self {
        Lanes32 {
            a: Box::new([0; CHUNK]),
            b: Box::new([0; CHUNK]),
            d: Box::new([0; CHUNK]),
        }
    }
}

/// Where an operand of at most 32 bits is, for the fused kernels.
#[derive(Clone, Copy, Debug)]
pub(super) enum Place {
    /// Within one 32-bit word: (word column, offset, mask).
    W(usize, u32, u32),
    /// Across two adjacent words (offset ≥ 1): (first word column, offset, mask).
    Two(usize, u32, u32),
    /// A constant: the operand's raw bits.
    K(u32),
}

/// The place of a field of at most 32 bits (wider fields are not fused).
pub(super) fn field_place(f: &Field) -> Option<Place> {
    if f.width > 32 {
        return None;
    }
    let (k, off, m) = (
        (f.addr / 32) as usize,
        f.addr % 32,
        low_mask(f.width) as u32,
    );
    Some(if off + f.width <= 32 {
        Place::W(k, off, m)
    } else {
        Place::Two(k, off, m)
    })
}

/// The place of a compiled source: a field, or a constant whose bits lie within
/// its format's width (as every encoded immediate's do; anything else is left to
/// the staged path, which reads the constant as it is).
pub(super) fn src_place(s: &(Src, Format)) -> Option<Place> {
    match s.0 {
        Src::F(f) => field_place(&f),
        Src::K(k) => {
            (s.1.width() <= 32 && k & !low_mask(s.1.width()) == 0).then_some(Place::K(k as u32))
        }
    }
}

/// Reads a field that straddles two words into `out[..n]` (bits at offset 0).
#[inline]
pub(super) fn gather(
    mem: &[u32],
    pes: usize,
    start: usize,
    n: usize,
    p: Place,
    out: &mut [u32; CHUNK],
) {
    let Place::Two(k, off, m) = p else { return };
    let c0 = &mem[k * pes + start..k * pes + start + n];
    let c1 = &mem[(k + 1) * pes + start..(k + 1) * pes + start + n];
    for ((o, &x), &y) in out[..n].iter_mut().zip(c0).zip(c1) {
        *o = ((x >> off) | (y << (32 - off))) & m;
    }
}

/// Merges `vals` into a destination that straddles two words, under the enable
/// flags (the bits of each value above the field's width are ignored).
#[inline]
pub(super) fn scatter(
    mem: &mut [u32],
    pes: usize,
    start: usize,
    n: usize,
    p: Place,
    vals: &[u32],
    en: &[u32],
) {
    let Place::Two(k, off, m) = p else { return };
    let (m0, m1) = (m << off, m >> (32 - off));
    let (c0, c1) = mem[k * pes..(k + 2) * pes].split_at_mut(pes);
    let (c0, c1) = (&mut c0[start..start + n], &mut c1[start..start + n]);
    if all_on(en) {
        for ((w0, w1), &v) in c0.iter_mut().zip(c1.iter_mut()).zip(vals) {
            *w0 = (*w0 & !m0) | ((v << off) & m0);
            *w1 = (*w1 & !m1) | ((v >> (32 - off)) & m1);
        }
    } else {
        for (((w0, w1), &v), &e) in c0.iter_mut().zip(c1.iter_mut()).zip(vals).zip(en) {
            let (mm0, mm1) = (m0 & e, m1 & e);
            *w0 = (*w0 & !mm0) | ((v << off) & mm0);
            *w1 = (*w1 & !mm1) | ((v >> (32 - off)) & mm1);
        }
    }
}

/// Merges the constant `v` into a destination under the enable flags.
fn fill(cx: &mut Cx, d: Place, v: u32) {
    let (pes, start, n) = (cx.pes, cx.start, cx.n);
    match d {
        Place::W(k, o, m) => {
            let col = &mut cx.mem[k * pes + start..k * pes + start + n];
            let dm = m << o;
            let part = (v << o) & dm;
            if all_on(cx.en) {
                for w in col {
                    *w = (*w & !dm) | part;
                }
            } else {
                for (w, &e) in col.iter_mut().zip(cx.en) {
                    let mm = dm & e;
                    *w = (*w & !mm) | (part & mm);
                }
            }
        }
        Place::Two(..) => {
            cx.t.d[..n].fill(v);
            scatter(cx.mem, pes, start, n, d, &cx.t.d[..n], cx.en);
        }
        Place::K(_) => {}
    }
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
pub(super) fn fused_bin(cx: &mut Cx, o: BinOp, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sa, sb] = srcs else {
        return false;
    };
    let (Some(da), Some(aa), Some(ba)) = (field_place(d), src_place(sa), src_place(sb)) else {
        return false;
    };
    match (sa.1, sb.1, d.fmt) {
        (Format::Float(FloatFmt::SINGLE), _, _) => {
            match o {
                BinOp::Add => fused2(cx, da, aa, ba, F32Op::<0>),
                BinOp::Sub => fused2(cx, da, aa, ba, F32Op::<1>),
                BinOp::Mul => fused2(cx, da, aa, ba, F32Op::<2>),
                BinOp::Div => fused2(cx, da, aa, ba, F32Op::<3>),
                BinOp::Min => fused2(cx, da, aa, ba, F32Op::<4>),
                BinOp::Max => fused2(cx, da, aa, ba, F32Op::<5>),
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
                            BinOp::Add => fused2(cx, da, aa, ba, FixBin32::<0, $r>(q)),
                            BinOp::Sub => fused2(cx, da, aa, ba, FixBin32::<1, $r>(q)),
                            BinOp::Mul => fused2(cx, da, aa, ba, FixBin32::<2, $r>(q)),
                            BinOp::Min => fused2(cx, da, aa, ba, FixBin32::<3, $r>(q)),
                            _ => fused2(cx, da, aa, ba, FixBin32::<4, $r>(q)),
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
                BinOp::Add => fused2(cx, da, aa, ba, FixBin::<0>(p)),
                BinOp::Sub => fused2(cx, da, aa, ba, FixBin::<1>(p)),
                BinOp::Mul => fused2(cx, da, aa, ba, FixBin::<2>(p)),
                BinOp::Min => fused2(cx, da, aa, ba, FixBin::<3>(p)),
                BinOp::Max => fused2(cx, da, aa, ba, FixBin::<4>(p)),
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
pub(super) fn fused_cmp(cx: &mut Cx, o: CmpOp, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sa, sb] = srcs else {
        return false;
    };
    if sa.1 != Format::Float(FloatFmt::SINGLE) || sb.1 != sa.1 {
        return false;
    }
    let (Some(da), Some(aa), Some(ba)) = (field_place(d), src_place(sa), src_place(sb)) else {
        return false;
    };
    match o {
        CmpOp::Eq => fused2(cx, da, aa, ba, F32Cmp::<0>),
        CmpOp::Ne => fused2(cx, da, aa, ba, F32Cmp::<1>),
        CmpOp::Lt => fused2(cx, da, aa, ba, F32Cmp::<2>),
        CmpOp::Le => fused2(cx, da, aa, ba, F32Cmp::<3>),
        CmpOp::Gt => fused2(cx, da, aa, ba, F32Cmp::<4>),
        CmpOp::Ge => fused2(cx, da, aa, ba, F32Cmp::<5>),
    }
    true
}

/// The fused path of `sel` when both choices have the destination's format (a
/// float, or a fixed format of at most 31 bits, where `sel` copies bits) and every
/// operand is a constant or a field of at most 32 bits: the source lanes are staged
/// in `u32` buffers (so that the destination may alias any of them), then merged
/// in one pass (into a staging buffer first when the destination straddles two
/// words).
pub(super) fn fused_sel(cx: &mut Cx, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sc, sa, sb] = srcs else {
        return false;
    };
    if sa.1 != d.fmt || sb.1 != d.fmt || !(d.fmt.is_float() || d.fmt.width() <= 31) {
        return false;
    }
    let (Some(dd), Some(cc), Some(aa), Some(bb)) =
        (field_place(d), src_place(sc), src_place(sa), src_place(sb))
    else {
        return false;
    };
    let (pes, start, n) = (cx.pes, cx.start, cx.n);
    let mut x = [[0u32; CHUNK]; 3];
    // each staged source with the (offset, mask) still to apply to its lanes
    let mut om = [(0u32, u32::MAX); 3];
    for ((buf, p), om) in x.iter_mut().zip([cc, aa, bb]).zip(&mut om) {
        match p {
            Place::W(k, o, m) => {
                buf[..n].copy_from_slice(&cx.mem[k * pes + start..k * pes + start + n]);
                *om = (o, m);
            }
            Place::Two(..) => gather(cx.mem, pes, start, n, p, buf),
            Place::K(k) => buf[..n].fill(k),
        }
    }
    let en = cx.en;
    let [oc, oa, ob] = om;
    let (cc, aa, bb) = ((0, oc.0, oc.1), (0, oa.0, oa.1), (0, ob.0, ob.1));
    let Place::W(kd, od, md) = dd else {
        // a straddling destination: select into a staging buffer, then merge
        let t = &mut cx.t.d;
        let full = [aa, bb].iter().all(|&(_, o, m)| o == 0 && m == u32::MAX);
        let dt = (0, 0, u32::MAX);
        if full {
            sel_in::<true, true>(&mut t[..n], en, &x, dt, cc, aa, bb);
        } else {
            sel_in::<true, false>(&mut t[..n], en, &x, dt, cc, aa, bb);
        }
        scatter(cx.mem, pes, start, n, dd, &t[..n], en);
        return true;
    };
    let dd = (kd, od, md);
    let full = [dd, aa, bb]
        .iter()
        .all(|&(_, o, m)| o == 0 && m == u32::MAX);
    let dcol = &mut cx.mem[kd * pes + start..kd * pes + start + n];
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
pub(super) fn fused_un(cx: &mut Cx, u: Option<UnOp>, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sa] = srcs else {
        return false;
    };
    let (Some(da), Some(aa)) = (field_place(d), src_place(sa)) else {
        return false;
    };
    match (u, sa.1, d.fmt) {
        (Some(u), Format::Float(FloatFmt::SINGLE), Format::Float(FloatFmt::SINGLE)) => {
            match u {
                UnOp::Neg => fused1(cx, da, aa, F32Un::<0>),
                UnOp::Abs => fused1(cx, da, aa, F32Un::<1>),
                UnOp::Sqrt => fused1(cx, da, aa, F32Un::<2>),
                UnOp::Floor => fused1(cx, da, aa, F32Un::<3>),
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
            fused1(cx, da, aa, op);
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
                fused1(cx, da, aa, op);
            } else {
                let op = F32ToFix::<false> {
                    scale,
                    lo,
                    hi,
                    mask,
                };
                fused1(cx, da, aa, op);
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
            fused1(cx, da, aa, op);
            true
        }
        (None, Format::Fixed(x), Format::Float(FloatFmt::SINGLE)) if x.width() <= 53 => {
            let op = FixToF32 {
                sh: if x.signed { 64 - x.width() } else { 0 },
                scale: pow2f(-x.exp),
            };
            fused1(cx, da, aa, op);
            true
        }
        _ => false,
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

/// `mov`: the source's bits (a raw copy; the destination keeps its own width).
#[derive(Clone, Copy)]
pub(super) struct Ident;

impl Lane1 for Ident {
    #[inline(always)]
    fn f(self, x: u32) -> u32 {
        x
    }
}

/// A two-source operation whose first source is the constant `.1`.
#[derive(Clone, Copy)]
pub(super) struct KLeft<L>(L, u32);

impl<L: Lane2> Lane1 for KLeft<L> {
    #[inline(always)]
    fn f(self, y: u32) -> u32 {
        self.0.f(self.1, y)
    }
}

/// A two-source operation whose second source is the constant `.1`.
#[derive(Clone, Copy)]
pub(super) struct KRight<L>(L, u32);

impl<L: Lane2> Lane1 for KRight<L> {
    #[inline(always)]
    fn f(self, x: u32) -> u32 {
        self.0.f(x, self.1)
    }
}

/// The fused path of `mov` between fields of at most 32 bits, or of a constant
/// broadcast: a bit copy under the enable flags.
pub(super) fn fused_mov(cx: &mut Cx, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sa] = srcs else {
        return false;
    };
    let (Some(da), Some(aa)) = (field_place(d), src_place(sa)) else {
        return false;
    };
    fused1(cx, da, aa, Ident);
    true
}

/// The columns of a chunk with the destination's column split off (mutable).
struct Cols<'m> {
    lo: &'m [u32],
    rest: &'m [u32],
    kd: usize,
    pes: usize,
    start: usize,
    n: usize,
}

impl<'m> Cols<'m> {
    fn split(
        mem: &'m mut [u32],
        pes: usize,
        start: usize,
        n: usize,
        kd: usize,
    ) -> (&'m mut [u32], Self) {
        let (lo, hi) = mem.split_at_mut(kd * pes);
        let (dcol, rest) = hi.split_at_mut(pes);
        let cols = Cols {
            lo,
            rest,
            kd,
            pes,
            start,
            n,
        };
        (&mut dcol[start..start + n], cols)
    }

    /// Column `k`'s chunk, or `None` for the destination's own column.
    fn col(&self, k: usize) -> Option<&'m [u32]> {
        use std::cmp::Ordering::*;
        let (pes, s, n) = (self.pes, self.start, self.n);
        match k.cmp(&self.kd) {
            Less => Some(&self.lo[k * pes + s..k * pes + s + n]),
            Greater => {
                let j = k - self.kd - 1;
                Some(&self.rest[j * pes + s..j * pes + s + n])
            }
            Equal => None,
        }
    }
}

/// A source for a one-word destination: its lanes (`None`: the destination's own
/// word) and the (offset, mask) to apply; a straddling source was gathered into
/// `buf` already.
fn resolve<'a>(p: Place, cols: &Cols<'a>, buf: &'a [u32]) -> (Option<&'a [u32]>, u32, u32) {
    match p {
        Place::W(k, o, m) => (cols.col(k), o, m),
        _ => (Some(buf), 0, u32::MAX),
    }
}

/// A source read from memory or from its gathered lanes, for a straddling
/// destination (computed into a staging buffer first).
fn lanes<'a>(
    p: Place,
    mem: &'a [u32],
    pes: usize,
    start: usize,
    n: usize,
    buf: &'a [u32],
) -> (&'a [u32], u32, u32) {
    match p {
        Place::W(k, o, m) => (&mem[k * pes + start..k * pes + start + n], o, m),
        _ => (buf, 0, u32::MAX),
    }
}

/// Runs a one-source lane operation from `a` into `d` on the chunk: a constant
/// source is computed once and broadcast; a straddling source is gathered and a
/// straddling destination staged, then merged.
#[inline(always)]
pub(super) fn fused1(cx: &mut Cx, d: Place, a: Place, op: impl Lane1) {
    let (pes, start, n) = (cx.pes, cx.start, cx.n);
    if let Place::K(k) = a {
        return fill(cx, d, op.f(k));
    }
    gather(cx.mem, pes, start, n, a, &mut cx.t.a);
    let en = cx.en;
    match d {
        Place::W(kd, od, md) => {
            let (dcol, cols) = Cols::split(cx.mem, pes, start, n, kd);
            let (sa, oa, ma) = resolve(a, &cols, &cx.t.a[..n]);
            let full = |o: u32, m: u32| o == 0 && m == u32::MAX;
            let (d, a) = ((od, md), (sa, oa, ma));
            match (all_on(en), full(oa, ma), full(od, md)) {
                (true, true, true) => fused1_in::<true, true, true>(dcol, en, d, a, op),
                (true, true, false) => fused1_in::<true, true, false>(dcol, en, d, a, op),
                (true, false, true) => fused1_in::<true, false, true>(dcol, en, d, a, op),
                (true, false, false) => fused1_in::<true, false, false>(dcol, en, d, a, op),
                (false, true, true) => fused1_in::<false, true, true>(dcol, en, d, a, op),
                (false, true, false) => fused1_in::<false, true, false>(dcol, en, d, a, op),
                (false, false, true) => fused1_in::<false, false, true>(dcol, en, d, a, op),
                (false, false, false) => fused1_in::<false, false, false>(dcol, en, d, a, op),
            }
        }
        Place::Two(..) => {
            let (sa, oa, ma) = lanes(a, cx.mem, pes, start, n, &cx.t.a[..n]);
            for (v, &x) in cx.t.d[..n].iter_mut().zip(sa) {
                *v = op.f((x >> oa) & ma);
            }
            scatter(cx.mem, pes, start, n, d, &cx.t.d[..n], en);
        }
        Place::K(_) => {}
    }
}

/// [`fused1`] into a one-word destination for a chunk whose lanes are all enabled
/// (`ALL`) or not, with a source (`FA`) and a destination (`FD`) that are whole
/// 32-bit words or not; the source `None` is the destination's own word.
#[inline(always)]
fn fused1_in<const ALL: bool, const FA: bool, const FD: bool>(
    d: &mut [u32],
    en: &[u32],
    (od, md): (u32, u32),
    (a, oa, ma): (Option<&[u32]>, u32, u32),
    op: impl Lane1,
) {
    let dm = md << od;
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
    match a {
        None => {
            for (w, &e) in d.iter_mut().zip(en) {
                *w = merge(*w, op.f(get(*w)), e);
            }
        }
        Some(a) => {
            for ((w, &x), &e) in d.iter_mut().zip(a).zip(en) {
                *w = merge(*w, op.f(get(x)), e);
            }
        }
    }
}

/// Runs a two-source lane operation on the chunk: with a constant source it is a
/// one-source operation ([`KLeft`], [`KRight`]); straddling sources are gathered,
/// a straddling destination is staged and then merged; otherwise one pass that
/// handles a destination word shared with either source (read before write, per
/// lane).
#[inline(always)]
pub(super) fn fused2<L: Lane2>(cx: &mut Cx, d: Place, a: Place, b: Place, op: L) {
    match (a, b) {
        (Place::K(x), Place::K(y)) => return fill(cx, d, op.f(x, y)),
        (Place::K(x), _) => return fused1(cx, d, b, KLeft(op, x)),
        (_, Place::K(y)) => return fused1(cx, d, a, KRight(op, y)),
        _ => {}
    }
    let (pes, start, n) = (cx.pes, cx.start, cx.n);
    gather(cx.mem, pes, start, n, a, &mut cx.t.a);
    gather(cx.mem, pes, start, n, b, &mut cx.t.b);
    let en = cx.en;
    match d {
        Place::W(kd, od, md) => {
            let (dcol, cols) = Cols::split(cx.mem, pes, start, n, kd);
            let sa = resolve(a, &cols, &cx.t.a[..n]);
            let sb = resolve(b, &cols, &cx.t.b[..n]);
            // whole-word operands (IEEE singles at addr % 32 == 0) need no shifts or masks
            let full = [(od, md), (sa.1, sa.2), (sb.1, sb.2)]
                .iter()
                .all(|&(o, m)| o == 0 && m == u32::MAX);
            let d = (od, md);
            match (all_on(en), full) {
                (true, true) => fused2_in::<true, true>(dcol, en, d, sa, sb, op),
                (false, true) => fused2_in::<false, true>(dcol, en, d, sa, sb, op),
                (true, false) => fused2_in::<true, false>(dcol, en, d, sa, sb, op),
                (false, false) => fused2_in::<false, false>(dcol, en, d, sa, sb, op),
            }
        }
        Place::Two(..) => {
            let (xa, oa, ma) = lanes(a, cx.mem, pes, start, n, &cx.t.a[..n]);
            let (xb, ob, mb) = lanes(b, cx.mem, pes, start, n, &cx.t.b[..n]);
            for ((v, &x), &y) in cx.t.d[..n].iter_mut().zip(xa).zip(xb) {
                *v = op.f((x >> oa) & ma, (y >> ob) & mb);
            }
            scatter(cx.mem, pes, start, n, d, &cx.t.d[..n], en);
        }
        Place::K(_) => {}
    }
}

/// [`fused2`] into a one-word destination for a chunk whose lanes are all enabled
/// (`ALL`) or not, on operands that are all whole 32-bit words (`FULL`) or not; a
/// source `None` is the destination's own word.
#[inline(always)]
fn fused2_in<const ALL: bool, const FULL: bool>(
    d: &mut [u32],
    en: &[u32],
    (od, md): (u32, u32),
    (a, oa, ma): (Option<&[u32]>, u32, u32),
    (b, ob, mb): (Option<&[u32]>, u32, u32),
    op: impl Lane2,
) {
    let dm = md << od;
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
    match (a, b) {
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

/// Rounds a stored value `v` (at exponent `d.exp - s`) into the fixed format of
/// `p` as [`i64_to_fixed`] does: ties to even, saturated, masked.
#[inline(always)]
fn fix_round(v: i64, p: &FixRound) -> u32 {
    let r = if p.s == 0 {
        v.max(p.lo).min(p.hi)
    } else if p.s < 0 {
        let k = p.s.unsigned_abs();
        if k >= 64 {
            return 0;
        }
        let q = v >> k;
        let rem = v & p.rm;
        let up = (rem > p.half) | ((rem == p.half) & (q & 1 == 1));
        (q + up as i64).max(p.lo).min(p.hi)
    } else {
        let s = p.s as u32;
        let w = if s >= 64 {
            v.signum() as i128 * i128::MAX
        } else {
            (v as i128) << s
        };
        w.max(p.lo as i128).min(p.hi as i128) as i64
    };
    (r as u64 & p.mask) as u32
}

/// The parameters of [`fix_round`] into a fixed format of at most 32 bits, from
/// a source of at most 32 bits (`sh`: its sign-extension shift, 0 if unsigned).
#[derive(Clone, Copy)]
pub(super) struct FixRound {
    sh: u32,
    s: i32,
    half: i64,
    rm: i64,
    lo: i64,
    hi: i64,
    mask: u64,
}

impl FixRound {
    fn new(x: FixedFmt, s: i32, d: FixedFmt) -> FixRound {
        let k = if s < 0 { s.unsigned_abs().min(63) } else { 0 };
        FixRound {
            sh: if x.signed { 64 - x.width() } else { 0 },
            s,
            half: if k == 0 { 0 } else { 1i64 << (k - 1) },
            rm: (1i64 << k).wrapping_sub(1),
            lo: d.min_stored() as i64,
            hi: d.max_stored() as i64,
            mask: low_mask(d.width()),
        }
    }

    #[inline(always)]
    fn stored(&self, x: u32) -> i64 {
        (((x as u64) << self.sh) as i64) >> self.sh
    }
}

/// Fixed → fixed `cvt` (round), `neg` and `abs` (by `OP` 0..=2) in `i64` lanes.
#[derive(Clone, Copy)]
pub(super) struct FixUn<const OP: u8>(FixRound);

impl<const OP: u8> Lane1 for FixUn<OP> {
    #[inline(always)]
    fn f(self, x: u32) -> u32 {
        let v = self.0.stored(x);
        let v = match OP {
            0 => v,
            1 => v.wrapping_neg(),
            _ => v.wrapping_abs(),
        };
        fix_round(v, &self.0)
    }
}

/// Bitwise `not` of a fixed field (`.0`: the source's mask).
#[derive(Clone, Copy)]
pub(super) struct FixNot(u32);

impl Lane1 for FixNot {
    #[inline(always)]
    fn f(self, x: u32) -> u32 {
        !x & self.0
    }
}

/// Bitwise and, or, xor (by `OP` 0..=2) of raw bits.
#[derive(Clone, Copy)]
pub(super) struct Bits<const OP: u8>;

impl<const OP: u8> Lane2 for Bits<OP> {
    #[inline(always)]
    fn f(self, x: u32, y: u32) -> u32 {
        match OP {
            0 => x & y,
            1 => x | y,
            _ => x ^ y,
        }
    }
}

/// Fixed compares eq, ne, lt, le, gt, ge (by `OP` 0..=5) of stored values
/// (`.0`, `.1`: the sources' sign-extension shifts).
#[derive(Clone, Copy)]
pub(super) struct FixCmp<const OP: u8>(u32, u32);

impl<const OP: u8> Lane2 for FixCmp<OP> {
    #[inline(always)]
    fn f(self, x: u32, y: u32) -> u32 {
        let a = (((x as u64) << self.0) as i64) >> self.0;
        let b = (((y as u64) << self.1) as i64) >> self.1;
        (match OP {
            0 => a == b,
            1 => a != b,
            2 => a < b,
            3 => a <= b,
            4 => a > b,
            _ => a >= b,
        }) as u32
    }
}

/// Shifts by a constant amount in the destination's format (by `OP`: 0 `shl`,
/// 1 `shr` unsigned, 2 `shr` signed), as [`shift_lanes`] does.
#[derive(Clone, Copy)]
pub(super) struct ShiftK<const OP: u8> {
    k: u64,
    w: u64,
    sh: u32,
    mask: u64,
}

impl<const OP: u8> Lane1 for ShiftK<OP> {
    #[inline(always)]
    fn f(self, x: u32) -> u32 {
        let v = x as u64;
        (match OP {
            0 => {
                if self.k >= self.w {
                    0
                } else {
                    (v << self.k) & self.mask
                }
            }
            1 => {
                if self.k >= self.w {
                    0
                } else {
                    v >> self.k
                }
            }
            _ => {
                let s = ((v << self.sh) as i64) >> self.sh;
                ((s >> self.k.min(63)) as u64) & self.mask
            }
        }) as u32
    }
}

/// The fused path of fixed compares on operands of at most 32 bits.
pub(super) fn fused_cmp_fixed(cx: &mut Cx, o: CmpOp, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sa, sb] = srcs else {
        return false;
    };
    let (Format::Fixed(x), Format::Fixed(y)) = (sa.1, sb.1) else {
        return false;
    };
    let (Some(da), Some(aa), Some(ba)) = (field_place(d), src_place(sa), src_place(sb)) else {
        return false;
    };
    let sh = |f: FixedFmt| if f.signed { 64 - f.width() } else { 0 };
    let (p, q) = (sh(x), sh(y));
    match o {
        CmpOp::Eq => fused2(cx, da, aa, ba, FixCmp::<0>(p, q)),
        CmpOp::Ne => fused2(cx, da, aa, ba, FixCmp::<1>(p, q)),
        CmpOp::Lt => fused2(cx, da, aa, ba, FixCmp::<2>(p, q)),
        CmpOp::Le => fused2(cx, da, aa, ba, FixCmp::<3>(p, q)),
        CmpOp::Gt => fused2(cx, da, aa, ba, FixCmp::<4>(p, q)),
        CmpOp::Ge => fused2(cx, da, aa, ba, FixCmp::<5>(p, q)),
    }
    true
}

/// The fused path of fixed bitwise and, or, xor on operands of at most 32 bits.
pub(super) fn fused_bits(cx: &mut Cx, o: BinOp, d: &Field, srcs: &[(Src, Format)]) -> bool {
    let [sa, sb] = srcs else {
        return false;
    };
    if !matches!(
        (sa.1, sb.1, d.fmt),
        (Format::Fixed(_), Format::Fixed(_), Format::Fixed(_))
    ) {
        return false;
    }
    let (Some(da), Some(aa), Some(ba)) = (field_place(d), src_place(sa), src_place(sb)) else {
        return false;
    };
    match o {
        BinOp::And => fused2(cx, da, aa, ba, Bits::<0>),
        BinOp::Or => fused2(cx, da, aa, ba, Bits::<1>),
        BinOp::Xor => fused2(cx, da, aa, ba, Bits::<2>),
        _ => return false,
    }
    true
}

/// The fused path of fixed → fixed `cvt` (round) and fixed `neg`, `abs`, `not`
/// on operands of at most 32 bits (`u`: `None` for `cvt`).
pub(super) fn fused_fix_un(
    cx: &mut Cx,
    u: Option<UnOp>,
    d: &Field,
    srcs: &[(Src, Format)],
) -> bool {
    let [sa] = srcs else {
        return false;
    };
    let (Format::Fixed(x), Format::Fixed(z)) = (sa.1, d.fmt) else {
        return false;
    };
    let (Some(da), Some(aa)) = (field_place(d), src_place(sa)) else {
        return false;
    };
    let p = FixRound::new(x, z.exp - x.exp, z);
    match u {
        // the same format: the identity (as the staged path)
        None if x == z => fused1(cx, da, aa, Ident),
        None => fused1(cx, da, aa, FixUn::<0>(p)),
        Some(UnOp::Neg) => fused1(cx, da, aa, FixUn::<1>(p)),
        Some(UnOp::Abs) => fused1(cx, da, aa, FixUn::<2>(p)),
        Some(UnOp::Not) => fused1(cx, da, aa, FixNot(low_mask(x.width()) as u32)),
        Some(_) => return false,
    }
    true
}

/// The fused path of shifts by a constant amount on fields of at most 32 bits.
pub(super) fn fused_shift(
    cx: &mut Cx,
    s: ShiftOp,
    d: &Field,
    k: u64,
    srcs: &[(Src, Format)],
) -> bool {
    let [sa] = srcs else {
        return false;
    };
    let Format::Fixed(f) = d.fmt else {
        return false;
    };
    let (Some(da), Some(aa)) = (field_place(d), src_place(sa)) else {
        return false;
    };
    let (w, mask) = (f.width() as u64, low_mask(f.width()));
    let sh = 64 - f.width();
    match (s, f.signed) {
        (ShiftOp::Shl, _) => fused1(cx, da, aa, ShiftK::<0> { k, w, sh, mask }),
        (ShiftOp::Shr, false) => fused1(cx, da, aa, ShiftK::<1> { k, w, sh, mask }),
        (ShiftOp::Shr, true) => fused1(cx, da, aa, ShiftK::<2> { k, w, sh, mask }),
    }
    true
}
