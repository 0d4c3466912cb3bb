//! The per-chunk kernels: reading and merging fields in their 32-bit word
//! columns, and [`exec_chunk`], which runs one instruction on one chunk (on the
//! fused paths where the fields allow, through staged lanes otherwise).

use super::*;

pub(super) type Buf = [u64; CHUNK];

/// Lane buffers reused by every instruction of a run (never re-zeroed: every
/// instruction fills the lanes it reads).
pub(super) struct Scratch {
    pub(super) a: Box<Buf>,
    pub(super) b: Box<Buf>,
    pub(super) c: Box<Buf>,
    /// The fused kernels' `u32` lanes.
    pub(super) w: Lanes32,
}

/// Which kernel ran an instruction on a chunk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Path {
    /// A fused `u32`/`f32` lane kernel ([`super::fused`]).
    Fused,
    /// The staged exact lanes ([`super::lanes`]): the slow path.
    Staged,
    /// Neither: the linear and quadratic evaluators, the enable-flag operations,
    /// `load`/`store` and the host's instructions have kernels of their own.
    Other,
}

/// Reads the raw bits of a source into `out[..n]`.
#[inline]
pub(super) fn read_src(mem: &[u32], pes: usize, src: Src, start: usize, n: usize, out: &mut Buf) {
    match src {
        Src::K(k) => out[..n].fill(k),
        Src::F(f) => read_field(mem, pes, f.addr, f.width, start, n, out),
    }
}

#[inline]
pub(super) fn read_field(
    mem: &[u32],
    pes: usize,
    addr: u32,
    width: u32,
    start: usize,
    n: usize,
    out: &mut Buf,
) {
    let k = (addr / 32) as usize;
    let off = addr % 32;
    let mask = low_mask(width);
    let col = |j: usize| &mem[(k + j) * pes + start..(k + j) * pes + start + n];
    match (off + width).div_ceil(32) {
        1 => {
            let m = mask as u32;
            for (o, &w) in out[..n].iter_mut().zip(col(0)) {
                *o = ((w >> off) & m) as u64;
            }
        }
        2 => {
            for ((o, &a), &b) in out[..n].iter_mut().zip(col(0)).zip(col(1)) {
                *o = ((a as u64 | (b as u64) << 32) >> off) & mask;
            }
        }
        _ => {
            // off >= 1 here: the field crosses two word boundaries
            for (((o, &a), &b), &c) in out[..n].iter_mut().zip(col(0)).zip(col(1)).zip(col(2)) {
                *o = (((a as u64 | (b as u64) << 32) >> off) | ((c as u64) << (64 - off))) & mask;
            }
        }
    }
}

/// Merges `vals[..n]` into a field under the enable mask `en`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(super) fn write_field(
    mem: &mut [u32],
    pes: usize,
    addr: u32,
    width: u32,
    start: usize,
    n: usize,
    vals: &Buf,
    en: &[u32],
) {
    let k = (addr / 32) as usize;
    let off = addr % 32;
    let mask = low_mask(width);
    for j in 0..(off + width).div_ceil(32) as usize {
        // word j holds field bits from 32j - off on
        let (m, sh_left, sh) = if j == 0 {
            ((mask << off) as u32, true, off)
        } else {
            let sh = 32 * j as u32 - off;
            ((mask >> sh) as u32, false, sh)
        };
        let w = &mut mem[(k + j) * pes + start..(k + j) * pes + start + n];
        for ((w, &v), &e) in w.iter_mut().zip(&vals[..n]).zip(en) {
            let part = if sh_left {
                (v << sh) as u32
            } else {
                (v >> sh) as u32
            };
            let mm = m & e;
            *w = (*w & !mm) | (part & mm);
        }
    }
}

/// Sign-extends raw bits in place when the format is signed (fixed).
#[inline]
pub(super) fn to_stored_i64(buf: &mut Buf, n: usize, f: FixedFmt) {
    if f.signed {
        let sh = 64 - f.width();
        for x in &mut buf[..n] {
            *x = (((*x << sh) as i64) >> sh) as u64;
        }
    }
}

/// Rounds stored values `r` (i64, at exponent `d.exp - s`) into `d`: raw bits.
/// Requires `d.width() <= 63`.
#[inline]
pub(super) fn i64_to_fixed(r: &mut Buf, n: usize, s: i32, d: FixedFmt) {
    let lo = d.min_stored() as i64;
    let hi = d.max_stored() as i64;
    let mask = low_mask(d.width());
    if s == 0 {
        for x in &mut r[..n] {
            *x = ((*x as i64).max(lo).min(hi) as u64) & mask;
        }
    } else if s < 0 {
        let k = s.unsigned_abs();
        if k >= 64 {
            r[..n].fill(0);
            return;
        }
        let half = 1i64 << (k - 1);
        let rm = (1i64 << k).wrapping_sub(1);
        for x in &mut r[..n] {
            let v = *x as i64;
            let q = v >> k;
            let rem = v & rm;
            let up = (rem > half) | ((rem == half) & (q & 1 == 1));
            *x = ((q + up as i64).max(lo).min(hi) as u64) & mask;
        }
    } else {
        let s = s as u32;
        for x in &mut r[..n] {
            let v = *x as i64;
            let w = if s >= 64 {
                v.signum() as i128 * i128::MAX
            } else {
                (v as i128) << s
            };
            *x = (w.max(lo as i128).min(hi as i128) as u64) & mask;
        }
    }
}

#[inline]
pub(super) fn fits62(f: Format) -> bool {
    f.width() <= 62
}

#[inline]
pub(super) fn canon32(x: f32) -> u32 {
    if x.is_nan() { 0x7fc0_0000 } else { x.to_bits() }
}

/// `min` as documented (NaN yields the other source; `min(−0, +0) = −0`), written
/// as selects so that it vectorizes.
#[inline(always)]
pub(super) fn fmin32(a: f32, b: f32) -> f32 {
    // equal values differ at most in the sign of zero: OR keeps a negative sign
    let eq = f32::from_bits(a.to_bits() | b.to_bits());
    let r = if a < b {
        a
    } else if b < a {
        b
    } else {
        eq
    };
    if a.is_nan() {
        b
    } else if b.is_nan() {
        a
    } else {
        r
    }
}

/// `max` as documented (`max(−0, +0) = +0`), as selects.
#[inline(always)]
pub(super) fn fmax32(a: f32, b: f32) -> f32 {
    // equal values differ at most in the sign of zero: AND keeps a positive sign
    let eq = f32::from_bits(a.to_bits() & b.to_bits());
    let r = if a > b {
        a
    } else if b > a {
        b
    } else {
        eq
    };
    if a.is_nan() {
        b
    } else if b.is_nan() {
        a
    } else {
        r
    }
}

/// Runs one instruction on one chunk and says which kernel ran it; `fused: false`
/// keeps every instruction on the staged path (for differential tests).
pub(super) fn exec_chunk(
    region: &mut Region,
    op: &Op,
    start: usize,
    n: usize,
    s: &mut Scratch,
    fused: bool,
) -> Path {
    let pes = region.pes;
    let a: &mut Buf = &mut s.a;
    let b: &mut Buf = &mut s.b;
    let c: &mut Buf = &mut s.c;
    let mem = &mut region.mem;
    macro_rules! try_fused {
        ($f:ident ( $($arg:expr),* )) => {
            if fused {
                let mut cx = Cx {
                    mem: &mut *mem,
                    pes,
                    start,
                    n,
                    en: &region.enable[start..start + n],
                    t: &mut s.w,
                };
                if $f(&mut cx, $($arg),*) {
                    return Path::Fused;
                }
            }
        };
    }
    macro_rules! src {
        ($i:expr, $buf:expr) => {
            read_src(mem, pes, op.srcs[$i].0, start, n, $buf)
        };
    }
    macro_rules! put {
        ($d:expr, $buf:expr) => {
            write_field(
                mem,
                pes,
                $d.addr,
                $d.width,
                start,
                n,
                &$buf,
                &region.enable[start..start + n],
            )
        };
    }
    let staged = matches!(
        op.instr,
        Instr::Mov { .. }
            | Instr::Cvt { .. }
            | Instr::Un { .. }
            | Instr::Bin { .. }
            | Instr::Shift { .. }
            | Instr::Cmp { .. }
            | Instr::Sel { .. }
    );
    match &op.instr {
        Instr::Mov { d, .. } => {
            try_fused!(fused_mov(d, &op.srcs));
            src!(0, a);
            put!(d, a);
        }
        Instr::Cvt { d, mode, .. } => {
            if *mode == CvtMode::Round {
                try_fused!(fused_un(None, d, &op.srcs));
                try_fused!(fused_fix_un(None, d, &op.srcs));
            }
            src!(0, a);
            let from = op.srcs[0].1;
            cvt_lanes(a, n, from, d.fmt, *mode);
            put!(d, a);
        }
        Instr::Un { op: u, d, .. } => {
            try_fused!(fused_un(Some(*u), d, &op.srcs));
            try_fused!(fused_fix_un(Some(*u), d, &op.srcs));
            src!(0, a);
            let fa = op.srcs[0].1;
            un_lanes(*u, a, n, fa, d.fmt);
            put!(d, a);
        }
        Instr::Bin { op: o, d, .. } => {
            try_fused!(fused_bin(*o, d, &op.srcs));
            try_fused!(fused_bits(*o, d, &op.srcs));
            src!(0, a);
            src!(1, b);
            bin_lanes(*o, a, b, n, op.srcs[0].1, op.srcs[1].1, d.fmt);
            put!(d, a);
        }
        Instr::Shift {
            op: s, d, amount, ..
        } => {
            if let ShiftAmount::Imm(k) = amount {
                try_fused!(fused_shift(*s, d, *k as u64, &op.srcs));
            }
            src!(0, a);
            match amount {
                ShiftAmount::Imm(k) => b[..n].fill(*k as u64),
                ShiftAmount::Field(f) => read_field(mem, pes, f.addr, f.width, start, n, b),
            }
            shift_lanes(*s, a, b, n, d.fmt);
            put!(d, a);
        }
        Instr::Cmp { op: o, d, .. } => {
            try_fused!(fused_cmp(*o, d, &op.srcs));
            try_fused!(fused_cmp_fixed(*o, d, &op.srcs));
            src!(0, a);
            src!(1, b);
            cmp_lanes(*o, a, b, n, op.srcs[0].1, op.srcs[1].1);
            put!(d, a);
        }
        Instr::Sel { d, .. } => {
            try_fused!(fused_sel(d, &op.srcs));
            src!(0, c);
            src!(1, a);
            src!(2, b);
            let (fa, fb) = (op.srcs[1].1, op.srcs[2].1);
            match (fa, fb, d.fmt) {
                (Format::Fixed(xa), Format::Fixed(xb), Format::Fixed(xd))
                    if fits62(fa) && fits62(fb) && xd.width() <= 63 =>
                {
                    to_stored_i64(a, n, xa);
                    to_stored_i64(b, n, xb);
                    for i in 0..n {
                        a[i] = if c[i] & 1 == 1 { a[i] } else { b[i] };
                    }
                    i64_to_fixed(a, n, xd.exp - xa.exp, xd);
                }
                (Format::Fixed(_), Format::Fixed(_), Format::Fixed(_)) => {
                    for i in 0..n {
                        a[i] = if c[i] & 1 == 1 {
                            num::convert(a[i], fa, d.fmt)
                        } else {
                            num::convert(b[i], fb, d.fmt)
                        };
                    }
                }
                _ => {
                    for i in 0..n {
                        a[i] = if c[i] & 1 == 1 { a[i] } else { b[i] };
                    }
                }
            }
            put!(d, a);
        }
        Instr::Lin { d, .. } | Instr::Quad { d, .. } => {
            let Some(xd) = d.fmt.fixed() else {
                return Path::Other;
            };
            let cols = region.preset.cols as usize;
            let (ox, oy) = region.origin;
            let lo = xd.min_stored();
            let hi = xd.max_stored();
            let mask = low_mask(xd.width());
            let k: Vec<i128> = op.coef.iter().map(|&v| v as i128).collect();
            let quad = k.len() == 6;
            // The chunk's largest |x| and |y|: when the largest possible |value|
            // fits an i64, exact i64 arithmetic equals the saturating i128 one.
            let (x0, x1) = (ox as i128, ox as i128 + cols as i128 - 1);
            let (y0, y1) = (
                (oy + (start / cols) as i64) as i128,
                (oy + ((start + n - 1) / cols) as i64) as i128,
            );
            let mx = x0.abs().max(x1.abs());
            let my = y0.abs().max(y1.abs());
            let term = |c: i128, v: i128| c.abs().saturating_mul(v);
            let bound = if quad {
                term(k[0], mx * mx)
                    .saturating_add(term(k[1], mx * my))
                    .saturating_add(term(k[2], my * my))
                    .saturating_add(term(k[3], mx))
                    .saturating_add(term(k[4], my))
                    .saturating_add(k[5].abs())
            } else {
                term(k[0], mx)
                    .saturating_add(term(k[1], my))
                    .saturating_add(k[2].abs())
            };
            if bound <= i64::MAX as i128 && hi <= i64::MAX as i128 && lo >= i64::MIN as i128 {
                let k: Vec<i64> = op.coef.clone();
                let (lo, hi) = (lo as i64, hi as i64);
                let (mut col, mut row) = (start % cols, start / cols);
                if !quad {
                    // row by row: each next lane adds k[0] (every value is exact and
                    // within the bound, so no step overflows)
                    let mut i = 0;
                    while i < n {
                        let len = (cols - col).min(n - i);
                        let mut v = k[0] * (ox + col as i64) + k[1] * (oy + row as i64) + k[2];
                        for (j, out) in a[i..i + len].iter_mut().enumerate() {
                            if j > 0 {
                                v += k[0];
                            }
                            *out = (v.max(lo).min(hi) as u64) & mask;
                        }
                        i += len;
                        col = 0;
                        row += 1;
                    }
                    put!(d, a);
                    return Path::Other;
                }
                for out in &mut a[..n] {
                    let x = ox + col as i64;
                    let y = oy + row as i64;
                    let v = if quad {
                        k[0] * (x * x)
                            + k[1] * (x * y)
                            + k[2] * (y * y)
                            + k[3] * x
                            + k[4] * y
                            + k[5]
                    } else {
                        k[0] * x + k[1] * y + k[2]
                    };
                    *out = (v.max(lo).min(hi) as u64) & mask;
                    col += 1;
                    if col == cols {
                        col = 0;
                        row += 1;
                    }
                }
                put!(d, a);
                return Path::Other;
            }
            for (i, out) in a[..n].iter_mut().enumerate() {
                let pe = start + i;
                let x = (ox + (pe % cols) as i64) as i128;
                let y = (oy + (pe / cols) as i64) as i128;
                let v = if quad {
                    k[0].saturating_mul(x * x)
                        .saturating_add(k[1].saturating_mul(x * y))
                        .saturating_add(k[2].saturating_mul(y * y))
                        .saturating_add(k[3].saturating_mul(x))
                        .saturating_add(k[4].saturating_mul(y))
                        .saturating_add(k[5])
                } else {
                    k[0].saturating_mul(x)
                        .saturating_add(k[1].saturating_mul(y))
                        .saturating_add(k[2])
                };
                *out = (v.max(lo).min(hi) as u64) & mask;
            }
            put!(d, a);
        }
        Instr::EnAnd { f } => {
            read_field(mem, pes, f.addr, 1, start, n, a);
            for (e, &x) in region.enable[start..start + n].iter_mut().zip(&a[..n]) {
                *e &= (x as u32).wrapping_neg();
            }
        }
        Instr::EnSave { f } => {
            for (x, &e) in a[..n].iter_mut().zip(&region.enable[start..start + n]) {
                *x = e as u64;
            }
            let all = [u32::MAX; CHUNK];
            write_field(mem, pes, f.addr, 1, start, n, a, &all[..n]);
        }
        Instr::EnRestore { f } => {
            read_field(mem, pes, f.addr, 1, start, n, a);
            for (e, &x) in region.enable[start..start + n].iter_mut().zip(&a[..n]) {
                *e = (x as u32).wrapping_neg();
            }
        }
        Instr::EnElse { f } => {
            read_field(mem, pes, f.addr, 1, start, n, a);
            for (e, &x) in region.enable[start..start + n].iter_mut().zip(&a[..n]) {
                *e = (x as u32).wrapping_neg() & !*e;
            }
        }
        Instr::EnAll => region.enable[start..start + n].fill(u32::MAX),
        Instr::Load { d, src } => {
            read_field(&region.backing, pes, src.addr, src.width, start, n, a);
            put!(d, a);
        }
        Instr::Store { dst, a: f } => {
            read_field(mem, pes, f.addr, f.width, start, n, a);
            write_field(
                &mut region.backing,
                pes,
                dst.addr,
                dst.width,
                start,
                n,
                a,
                &region.enable[start..start + n],
            );
        }
        Instr::Any | Instr::SkipNone { .. } | Instr::Out { .. } | Instr::Print { .. } => {}
    }
    if staged { Path::Staged } else { Path::Other }
}
