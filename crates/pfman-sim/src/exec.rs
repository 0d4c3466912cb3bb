//! The fast executor.
//!
//! A validated stream is compiled (immediates encoded into their context formats),
//! then run **chunk-major**: the PEs are split into chunks of [`CHUNK`] lanes and the
//! whole stream runs on one chunk before the next, so the chunk's pixel memory stays
//! in cache. Every instruction on a chunk is a few tight loops over contiguous
//! 32-bit word columns: read the source fields out of their columns, compute, and
//! merge the result into the destination's column under the enable mask. Fields
//! that lie within one 32-bit word (IEEE singles at `addr % 32 == 0`, narrow fixed
//! fields) run fused in `u32`/`f32` lanes, four to an SSE2 register; whole-word
//! operands skip the shifts and masks, and a chunk whose PEs are all enabled skips
//! the enable merge (a whole-word destination is then a plain store). This is valid
//! because every instruction is independent per PE; the cross-PE instructions are
//! `any`, an OR accumulated over chunks (its value goes to the host and cannot
//! change the stream), and `skip.none`, where the host's decision needs every
//! chunk: the stream runs in segments ending at each `skip.none`, each segment
//! chunk-major over the array, and the host then skips or goes on. Common formats (fixed values of up to 62 bits, IEEE single)
//! have dedicated loops; everything else goes through the exact per-lane routines
//! of [`crate::num`].

use std::collections::BTreeMap;

use crate::cost::{class_of, cost};
use crate::isa::*;
use crate::num;
use crate::preset::Preset;
use crate::region::{Region, low_mask};
use crate::report::RunReport;
use crate::validate::{StreamError, validate};

/// PEs per chunk.
pub const CHUNK: usize = 256;

/// Host-side options of a run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The PE whose fields `print` traces (`--debug-pixel`); `None`: print is silent.
    pub debug_pe: Option<usize>,
}

/// A source operand after compilation: a field, or constant raw bits.
#[derive(Clone, Copy, Debug)]
enum Src {
    F(Field),
    K(u64),
}

#[derive(Clone, Debug)]
struct Op {
    instr: Instr,
    /// Compiled sources in written order after the destination, with their formats.
    srcs: Vec<(Src, Format)>,
    /// Linear/quadratic coefficients as stored integers.
    coef: Vec<i64>,
}

fn compile_operand(o: &Operand, ctx: Format) -> (Src, Format) {
    match o {
        Operand::Field(f) => (Src::F(*f), f.fmt),
        Operand::Imm(i) => {
            let f = i.fmt.unwrap_or(ctx);
            (Src::K(num::encode_imm(i, f)), f)
        }
    }
}

fn ctx_of(d: &Field, srcs: &[&Operand]) -> Format {
    srcs.iter()
        .find_map(|o| o.field().map(|f| f.fmt))
        .unwrap_or(d.fmt)
}

fn compile(instr: &Instr) -> Op {
    let mut srcs = Vec::new();
    let mut coef = Vec::new();
    match instr {
        Instr::Mov { d, a } | Instr::Cvt { d, a, .. } | Instr::Un { d, a, .. } => {
            srcs.push(compile_operand(a, d.fmt))
        }
        Instr::Bin { d, a, b, .. } | Instr::Cmp { d, a, b, .. } => {
            let ctx = ctx_of(d, &[a, b]);
            srcs.push(compile_operand(a, ctx));
            srcs.push(compile_operand(b, ctx));
        }
        Instr::Shift { d, a, .. } => srcs.push(compile_operand(a, d.fmt)),
        Instr::Sel { d, c, a, b } => {
            srcs.push(compile_operand(c, Format::Fixed(FixedFmt::BOOL)));
            let ctx = ctx_of(d, &[a, b]);
            srcs.push(compile_operand(a, ctx));
            srcs.push(compile_operand(b, ctx));
        }
        Instr::Lin { d, coef: c } => coef = c.iter().map(|i| num::encode_coef(i, exp(d))).collect(),
        Instr::Quad { d, coef: c } => {
            coef = c.iter().map(|i| num::encode_coef(i, exp(d))).collect()
        }
        _ => {}
    }
    Op {
        instr: instr.clone(),
        srcs,
        coef,
    }
}

fn exp(f: &Field) -> i32 {
    f.fmt.fixed().map_or(0, |x| x.exp)
}

/// Validates `stream` for the region's preset and runs it on the region's state
/// (memory, enable flags and outputs persist across streams of one session).
pub fn run(
    stream: &Stream,
    region: &mut Region,
    opts: &RunOptions,
) -> Result<RunReport, Vec<StreamError>> {
    validate(stream, &region.preset)?;
    let ops: Vec<Op> = stream.instrs.iter().map(compile).collect();
    // slot of each `any` (none is ever skipped: skipped ranges hold no `any`)
    let mut any_slot = vec![usize::MAX; ops.len()];
    let mut any_acc: Vec<bool> = Vec::new();
    for (i, o) in ops.iter().enumerate() {
        if matches!(o.instr, Instr::Any) {
            any_slot[i] = any_acc.len();
            any_acc.push(false);
        }
    }
    let mut trace = Vec::new();
    let mut scratch = Scratch {
        a: Box::new([0; CHUNK]),
        b: Box::new([0; CHUNK]),
        c: Box::new([0; CHUNK]),
    };
    let pes = region.pes;
    // The stream runs in segments that end at a `skip.none`: each segment runs
    // chunk-major over the whole array, then the host asks whether any PE is
    // enabled and skips or goes on. Without skips the stream is one segment.
    let mut executed = vec![false; ops.len()];
    let mut skips: Vec<(usize, usize)> = Vec::new();
    let mut pc = 0;
    while pc < ops.len() {
        let seg_end = (pc..ops.len())
            .find(|&i| matches!(ops[i].instr, Instr::SkipNone { .. }))
            .unwrap_or(ops.len());
        let mut start = 0;
        while start < pes {
            let n = CHUNK.min(pes - start);
            for (idx, op) in ops.iter().enumerate().take(seg_end).skip(pc) {
                match &op.instr {
                    Instr::Any => {
                        let e = &region.enable[start..start + n];
                        if let Some(slot) = any_acc.get_mut(any_slot[idx]) {
                            *slot |= e.iter().any(|&x| x != 0);
                        }
                    }
                    Instr::Print { text, fields } => {
                        if let Some(pe) = opts.debug_pe
                            && (start..start + n).contains(&pe)
                            && region.enabled(pe)
                        {
                            trace.push(format_trace(region, idx, pe, text, fields));
                        }
                    }
                    Instr::Out { .. } | Instr::SkipNone { .. } => {}
                    _ => exec_chunk(region, op, start, n, &mut scratch),
                }
            }
            start += n;
        }
        executed[pc..seg_end].fill(true);
        pc = seg_end;
        if let Some(Instr::SkipNone { n }) = ops.get(pc).map(|o| &o.instr) {
            executed[pc] = true;
            let none = region.enable.iter().all(|&e| e == 0);
            pc += 1;
            if none && *n > 0 {
                skips.push((pc, *n as usize));
                pc += *n as usize;
            }
        }
    }
    // region-level effects, in stream order
    let mut by_class: BTreeMap<&'static str, (u64, u64)> = BTreeMap::new();
    let mut cycles = 0u64;
    let mut instructions = 0u64;
    let mut skipped = 0u64;
    let mut skipped_cycles = 0u64;
    for (instr, &ran) in stream.instrs.iter().zip(&executed) {
        if let Instr::Out { name, fields } = instr {
            match region.outputs.iter_mut().find(|(n, _)| n == name) {
                Some(slot) => slot.1 = fields.clone(),
                None => region.outputs.push((name.clone(), fields.clone())),
            }
        }
        // the stream's footprint, skipped or not
        if let Some(d) = instr.dest() {
            region.mark_used(d.addr, d.width);
        }
        for f in instr.reads() {
            region.mark_used(f.addr, f.width);
        }
        let c = cost(instr, &region.preset);
        if !ran {
            skipped += 1;
            skipped_cycles += c;
            continue;
        }
        instructions += 1;
        cycles += c;
        let e = by_class.entry(class_of(instr)).or_default();
        e.0 += 1;
        e.1 += c;
    }
    Ok(RunReport {
        preset: region.preset.clone(),
        origin: region.origin,
        instructions,
        cycles,
        by_class,
        bits_in_use: region.bits_in_use(),
        any: any_acc,
        skipped,
        skipped_cycles,
        skips,
        trace,
    })
}

/// Runs a stream on a fresh region (zeroed memory, all PEs enabled) at `origin`
/// and returns the final state with the report.
pub fn run_fresh(
    stream: &Stream,
    preset: &Preset,
    origin: (i64, i64),
    opts: &RunOptions,
) -> Result<(Region, RunReport), Vec<StreamError>> {
    let mut region = Region::new(preset, origin);
    let report = run(stream, &mut region, opts)?;
    Ok((region, report))
}

fn format_trace(region: &Region, idx: usize, pe: usize, text: &str, fields: &[Field]) -> String {
    let (x, y) = region.screen_pos(pe);
    // each field fills the first `<m[ADDR]>` placeholder for its address after
    // the previous one; fields without a placeholder are listed after the text
    let mut out = String::new();
    let mut rest = text;
    let mut extra = String::new();
    for f in fields {
        let bits = region.read(pe, *f);
        let v = num::to_f64(bits, f.fmt);
        let shown = match f.fmt {
            // floats are at most single: the shortest spelling that reads back
            Format::Float(_) => format!("{}", v as f32),
            _ => format!("{v}"),
        };
        let mark = format!("<m[{}]>", f.addr);
        match rest.find(&mark) {
            Some(at) => {
                out.push_str(&rest[..at]);
                out.push_str(&shown);
                rest = &rest[at + mark.len()..];
            }
            None => extra.push_str(&format!(" m[{}:{}]={shown} ({bits:#x})", f.addr, f.width)),
        }
    }
    out.push_str(rest);
    format!("[{idx}] pe({x},{y}) {out}{extra}")
}

type Buf = [u64; CHUNK];

/// Lane buffers reused by every instruction of a run (never re-zeroed: every
/// instruction fills the lanes it reads).
struct Scratch {
    a: Box<Buf>,
    b: Box<Buf>,
    c: Box<Buf>,
}

/// Reads the raw bits of a source into `out[..n]`.
#[inline]
fn read_src(mem: &[u32], pes: usize, src: Src, start: usize, n: usize, out: &mut Buf) {
    match src {
        Src::K(k) => out[..n].fill(k),
        Src::F(f) => read_field(mem, pes, f.addr, f.width, start, n, out),
    }
}

#[inline]
fn read_field(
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
fn write_field(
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
fn to_stored_i64(buf: &mut Buf, n: usize, f: FixedFmt) {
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
fn i64_to_fixed(r: &mut Buf, n: usize, s: i32, d: FixedFmt) {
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
fn fits62(f: Format) -> bool {
    f.width() <= 62
}

#[inline]
fn canon32(x: f32) -> u32 {
    if x.is_nan() { 0x7fc0_0000 } else { x.to_bits() }
}

fn fmin64(a: f64, b: f64) -> f64 {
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

fn fmax64(a: f64, b: f64) -> f64 {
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

/// `min` as documented (NaN yields the other source; `min(−0, +0) = −0`), written
/// as selects so that it vectorizes.
#[inline(always)]
fn fmin32(a: f32, b: f32) -> f32 {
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
fn fmax32(a: f32, b: f32) -> f32 {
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

/// Exact stored value of a fixed operand as sign-magnitude.
#[inline]
fn sm(bits: u64, f: FixedFmt) -> (bool, u128) {
    let s = num::fixed_stored(bits, f);
    (s < 0, s.unsigned_abs())
}

fn isqrt_round(x: u128) -> u128 {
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

fn exec_chunk(region: &mut Region, op: &Op, start: usize, n: usize, s: &mut Scratch) {
    let pes = region.pes;
    let a: &mut Buf = &mut s.a;
    let b: &mut Buf = &mut s.b;
    let c: &mut Buf = &mut s.c;
    let mem = &mut region.mem;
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
    match &op.instr {
        Instr::Mov { d, .. } => {
            src!(0, a);
            put!(d, a);
        }
        Instr::Cvt { d, mode, .. } => {
            if *mode == CvtMode::Round
                && fused_un(mem, pes, &region.enable, start, n, None, d, &op.srcs)
            {
                return;
            }
            src!(0, a);
            let from = op.srcs[0].1;
            cvt_lanes(a, n, from, d.fmt, *mode);
            put!(d, a);
        }
        Instr::Un { op: u, d, .. } => {
            if fused_un(mem, pes, &region.enable, start, n, Some(*u), d, &op.srcs) {
                return;
            }
            src!(0, a);
            let fa = op.srcs[0].1;
            un_lanes(*u, a, n, fa, d.fmt);
            put!(d, a);
        }
        Instr::Bin { op: o, d, .. } => {
            if fused_bin(mem, pes, &region.enable, start, n, *o, d, &op.srcs) {
                return;
            }
            src!(0, a);
            src!(1, b);
            bin_lanes(*o, a, b, n, op.srcs[0].1, op.srcs[1].1, d.fmt);
            put!(d, a);
        }
        Instr::Shift {
            op: s, d, amount, ..
        } => {
            src!(0, a);
            match amount {
                ShiftAmount::Imm(k) => b[..n].fill(*k as u64),
                ShiftAmount::Field(f) => read_field(mem, pes, f.addr, f.width, start, n, b),
            }
            shift_lanes(*s, a, b, n, d.fmt);
            put!(d, a);
        }
        Instr::Cmp { op: o, d, .. } => {
            if fused_cmp(mem, pes, &region.enable, start, n, *o, d, &op.srcs) {
                return;
            }
            src!(0, a);
            src!(1, b);
            cmp_lanes(*o, a, b, n, op.srcs[0].1, op.srcs[1].1);
            put!(d, a);
        }
        Instr::Sel { d, .. } => {
            if fused_sel(mem, pes, &region.enable, start, n, d, &op.srcs) {
                return;
            }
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
            let Some(xd) = d.fmt.fixed() else { return };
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
                    return;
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
                return;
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
}

/// A field that lies within one 32-bit word: (word column, offset, mask).
fn one_word(f: &Field) -> Option<(usize, u32, u32)> {
    let off = f.addr % 32;
    (off + f.width <= 32).then(|| ((f.addr / 32) as usize, off, low_mask(f.width) as u32))
}

/// Whether every lane of a chunk is enabled (then the fused loops merge under the
/// field mask alone and do not read the enable flags).
#[inline]
fn all_on(en: &[u32]) -> bool {
    en.iter().fold(u32::MAX, |a, &e| a & e) == u32::MAX
}

/// The fused single-pass path for two-source instructions whose fields each lie in
/// one 32-bit word: per lane, extract both sources, compute, and merge into the
/// destination word under the enable mask, without staging lanes in buffers.
/// Returns false (and does nothing) when the instruction does not qualify.
#[allow(clippy::too_many_arguments)]
fn fused_bin(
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
struct F32Cmp<const OP: u8>;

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
fn fused_cmp(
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
fn fused_sel(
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
fn sel_in<const ALL: bool, const FULL: bool>(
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
trait Lane1: Copy {
    fn f(self, x: u32) -> u32;
}

/// IEEE single neg, abs, sqrt, floor (by `OP` 0..=3), NaNs canonical.
#[derive(Clone, Copy)]
struct F32Un<const OP: u8>;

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
struct F32ToFix<const W32: bool> {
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
struct F32ToFixNarrow {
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
struct FixToF32Narrow {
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
struct FixToF32 {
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
fn fused_un(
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
fn fused1(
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
fn fused1_in<const ALL: bool, const FA: bool, const FD: bool>(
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
trait Lane2: Copy {
    fn f(self, x: u32, y: u32) -> u32;
}

/// IEEE single add, sub, mul, div, min, max (by `OP` 0..=5), NaNs canonical.
#[derive(Clone, Copy)]
struct F32Op<const OP: u8>;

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
struct FixOp {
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
struct FixBin<const OP: u8>(FixOp);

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
struct FixOp32 {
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
struct FixBin32<const OP: u8, const ROUND: bool>(FixOp32);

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
fn fused2(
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
fn fused2_in<const ALL: bool, const FULL: bool>(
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

fn cvt_lanes(a: &mut Buf, n: usize, from: Format, to: Format, mode: CvtMode) {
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
fn pow2f(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

fn float_un(u: UnOp, x: f64) -> f64 {
    match u {
        UnOp::Neg => -x,
        UnOp::Abs => x.abs(),
        UnOp::Sqrt => x.sqrt(),
        UnOp::Floor => x.floor(),
        UnOp::Not => x,
    }
}

fn un_lanes(u: UnOp, a: &mut Buf, n: usize, fa: Format, fd: Format) {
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

fn float_bin(o: BinOp, x: f64, y: f64) -> f64 {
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

fn bin_lanes(o: BinOp, a: &mut Buf, b: &mut Buf, n: usize, fa: Format, fb: Format, fd: Format) {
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
fn fixed_bin_exact(o: BinOp, va: u64, vb: u64, x: FixedFmt, y: FixedFmt, d: FixedFmt) -> u64 {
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

fn shift_lanes(s: ShiftOp, a: &mut Buf, k: &Buf, n: usize, fd: Format) {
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

fn cmp_lanes(o: CmpOp, a: &mut Buf, b: &mut Buf, n: usize, fa: Format, fb: Format) {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn one(instrs: Vec<Instr>) -> Region {
        let s = Stream::new(instrs);
        run_fresh(&s, &Preset::pixelflow(), (0, 0), &RunOptions::default())
            .unwrap()
            .0
    }

    #[test]
    fn fixed_add_saturates_and_enable_masks() {
        let a = Field::fixed(0, FixedFmt::s(7, 0));
        let x = Field::fixed(100, FixedFmt::s(15, 0));
        let flag = Field::flag(200);
        let r = one(vec![
            Instr::Mov {
                d: a,
                a: Imm::int(100).into(),
            },
            Instr::Bin {
                op: BinOp::Add,
                d: a,
                a: a.into(),
                b: Imm::int(100).into(),
            },
            // x = screen x; enable only x < 10
            Instr::Lin {
                d: x,
                coef: [Imm::int(1), Imm::int(0), Imm::int(0)],
            },
            Instr::Cmp {
                op: CmpOp::Lt,
                d: flag,
                a: x.into(),
                b: Imm::int(10).into(),
            },
            Instr::EnAnd { f: flag },
            Instr::Mov {
                d: a,
                a: Imm::int(-5).into(),
            },
            Instr::EnAll,
        ]);
        assert_eq!(r.read(20, a), 127);
        assert_eq!(r.read(3, a), 0xfb);
        assert_eq!(r.read(129, x), 1);
        assert!(r.enabled(20));
    }

    #[test]
    fn float_single_and_narrow() {
        let f = Field::float(0, FloatFmt::SINGLE);
        let h = Field::float(64, FloatFmt::new(5, 10));
        let r = one(vec![
            Instr::Mov {
                d: f,
                a: Imm::real(0.1).into(),
            },
            Instr::Bin {
                op: BinOp::Mul,
                d: f,
                a: f.into(),
                b: Imm::real(3.0).into(),
            },
            Instr::Cvt {
                d: h,
                a: f.into(),
                mode: CvtMode::Round,
            },
            Instr::Un {
                op: UnOp::Sqrt,
                d: h,
                a: h.into(),
            },
        ]);
        assert_eq!(r.read(7, f), (0.1f32 * 3.0).to_bits() as u64);
        let expect = num::f64_to_float(
            num::float_to_f64(
                num::f64_to_float((0.1f32 * 3.0) as f64, FloatFmt::new(5, 10)),
                FloatFmt::new(5, 10),
            )
            .sqrt(),
            FloatFmt::new(5, 10),
        );
        assert_eq!(r.read(7, h), expect);
    }

    #[test]
    fn cvt_to_the_same_float_format_canonicalizes_nan() {
        let a = Field::float(0, FloatFmt::SINGLE);
        let b = Field::float(32, FloatFmt::SINGLE);
        let h = Field::float(64, FloatFmt::new(5, 10));
        let r = one(vec![
            Instr::Mov {
                d: a,
                a: Imm::bits(0xffff_0000).into(),
            },
            Instr::Cvt {
                d: b,
                a: a.into(),
                mode: CvtMode::Round,
            },
            Instr::Mov {
                d: h,
                a: Imm::bits(0xfc29).into(),
            },
            Instr::Cvt {
                d: h,
                a: h.into(),
                mode: CvtMode::Round,
            },
        ]);
        assert_eq!(r.read(0, b), 0x7fc0_0000);
        assert_eq!(r.read(0, h), 0x7e00);
    }

    #[test]
    fn float_min_max_edges() {
        let nan = f32::from_bits(0x7fc0_0001);
        for (a, b) in [(0.0f32, -0.0f32), (-0.0, 0.0)] {
            assert_eq!(fmin32(a, b).to_bits(), 0x8000_0000);
            assert_eq!(fmax32(a, b).to_bits(), 0);
        }
        assert_eq!(fmin32(nan, 2.0), 2.0);
        assert_eq!(fmax32(3.0, nan), 3.0);
        assert!(fmin32(nan, nan).is_nan());
        assert_eq!(fmin32(-1.0, 1.0), -1.0);
        assert_eq!(fmax32(f32::NEG_INFINITY, -5.0), -5.0);
    }

    #[test]
    fn division_by_zero_and_sqrt() {
        let a = Field::fixed(0, FixedFmt::s(15, 8));
        let q = Field::fixed(16, FixedFmt::s(15, 8));
        let s = Field::fixed(32, FixedFmt::u(16, 4));
        let r = one(vec![
            Instr::Mov {
                d: a,
                a: Imm::real(-2.0).into(),
            },
            Instr::Bin {
                op: BinOp::Div,
                d: q,
                a: a.into(),
                b: Imm::int(0).into(),
            },
            Instr::Un {
                op: UnOp::Sqrt,
                d: s,
                a: Imm::real(2.0)
                    .with_fmt(Format::Fixed(FixedFmt::u(16, 8)))
                    .into(),
            },
        ]);
        assert_eq!(r.read(0, q), 0x8000);
        // √2 = 1.414… → round(1.414·16) = 23
        assert_eq!(r.read(0, s), 23);
    }

    #[test]
    fn save_restore_else() {
        let x = Field::fixed(0, FixedFmt::s(15, 0));
        let c = Field::flag(16);
        let saved = Field::flag(17);
        let out = Field::fixed(20, FixedFmt::u(8, 0));
        let r = one(vec![
            Instr::Lin {
                d: x,
                coef: [Imm::int(1), Imm::int(0), Imm::int(0)],
            },
            Instr::Cmp {
                op: CmpOp::Lt,
                d: c,
                a: x.into(),
                b: Imm::int(64).into(),
            },
            Instr::EnSave { f: saved },
            Instr::EnAnd { f: c },
            Instr::Mov {
                d: out,
                a: Imm::int(1).into(),
            },
            Instr::EnElse { f: saved },
            Instr::Mov {
                d: out,
                a: Imm::int(2).into(),
            },
            Instr::EnRestore { f: saved },
            Instr::Any,
        ]);
        assert_eq!(r.read(10, out), 1);
        assert_eq!(r.read(100, out), 2);
        assert!(r.enabled(100) && r.enabled(10));
    }

    #[test]
    fn unbalanced_is_rejected() {
        let s = Stream::new(vec![Instr::EnSave { f: Field::flag(0) }]);
        let e = validate(&s, &Preset::pixelflow()).unwrap_err();
        assert_eq!(e[0].code, "E0813");
        let s = Stream::new(vec![Instr::Mov {
            d: Field::fixed(2040, FixedFmt::u(16, 0)),
            a: Imm::int(0).into(),
        }]);
        assert_eq!(
            validate(&s, &Preset::pixelflow()).unwrap_err()[0].code,
            "E0809"
        );
    }
}
