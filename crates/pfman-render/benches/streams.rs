//! The simulator on the demo's own streams: every surface instance's stream of
//! `fixtures/scenes/demo.rib` (matte, plastic and metal with the ambient,
//! distant, point and spot lights inlined, as a region runs them when no light is
//! left out), each on a fresh 8,192-PE `pixelflow` region with every PE enabled,
//! timed three ways:
//! - **fast**: `pfman_sim::run` (validation, compilation, execution);
//! - **staged**: `pfman_sim::run_staged` (every instruction on the slow path);
//! - **bare**: a bare loop per instruction over plain typed lanes (one `u32`
//!   array of 8,192 lanes per field: `f32` bits or an `i32` stored value), doing
//!   the instruction's operation with no bit fields, no enable masks and only a
//!   clamp for the fixed formats' rounding and saturation: the host's floor for
//!   the same instructions. It runs the instructions the fast run ran (not the
//!   ones `skip.none` skipped).
//!
//! After criterion's measurements it times the three alternately (so that they
//! see the same load) and prints, per stream and in all, the medians per run and
//! per executed instruction, the bare ÷ fast ratio and the share of instructions
//! on fused kernels.

#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::Criterion;
use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_scene::parse_scene;
use pfman_sim::*;

const DEMO: &str = include_str!("../../../fixtures/scenes/demo.rib");

/// One instruction of the bare loop, its fields resolved to lane arrays.
enum Bare {
    F2(BinOp, usize, Lane, Lane),
    X2(BinOp, usize, Lane, Lane, (i32, i32), u32),
    F1(UnOp, usize, Lane),
    X1(UnOp, usize, Lane, (i32, i32)),
    /// float → fixed (scale, range), fixed → float (scale), fixed → fixed (shift).
    ToFix(usize, Lane, f32, (i32, i32)),
    ToFloat(usize, Lane, f32),
    Rescale(usize, Lane, i32, (i32, i32)),
    CmpF(CmpOp, usize, Lane, Lane),
    CmpX(CmpOp, usize, Lane, Lane),
    Sel(usize, Lane, Lane, Lane),
    Mov(usize, Lane),
    Shift(ShiftOp, usize, Lane, u32),
    Lin(usize, [i64; 3], (i32, i32)),
    Quad(usize, [i64; 6], (i32, i32)),
    /// An enable-flag operation: and, set, else (on the bare enable lanes).
    En(u8, usize),
    Nop,
}

/// A source: the index of its lane array (a constant has its own, broadcast when
/// the bare loop is built: `f32` bits or an `i32` stored value).
type Lane = usize;

struct BareRun {
    ops: Vec<Bare>,
    lanes: Vec<Vec<u32>>,
    en: Vec<u32>,
    /// The lanes of the next result (swapped with the destination's).
    scratch: Vec<u32>,
    cols: usize,
}

fn range(f: Format) -> (i32, i32) {
    match f {
        Format::Fixed(x) => (
            x.min_stored().max(i32::MIN as i128) as i32,
            x.max_stored().min(i32::MAX as i128) as i32,
        ),
        Format::Float(_) => (i32::MIN, i32::MAX),
    }
}

fn exp(f: Format) -> i32 {
    f.fixed().map_or(0, |x| x.exp)
}

impl BareRun {
    fn new(stream: &Stream, ran: impl Fn(usize) -> bool, pes: usize, cols: usize) -> BareRun {
        let mut index: HashMap<(u32, u32), usize> = HashMap::new();
        let mut consts: HashMap<u32, usize> = HashMap::new();
        let mut lanes: Vec<Vec<u32>> = Vec::new();
        let mut lane = |key: Result<&Field, u32>| -> usize {
            let fresh = |lanes: &mut Vec<Vec<u32>>, v: u32| {
                lanes.push(vec![v; pes]);
                lanes.len() - 1
            };
            match key {
                Ok(f) => *index
                    .entry((f.addr, f.width))
                    .or_insert_with(|| fresh(&mut lanes, 0)),
                Err(k) => *consts.entry(k).or_insert_with(|| fresh(&mut lanes, k)),
            }
        };
        let mut ops = Vec::new();
        for (i, ins) in stream.instrs.iter().enumerate() {
            if !ran(i) {
                continue;
            }
            let src = |lane: &mut dyn FnMut(Result<&Field, u32>) -> usize,
                       o: &Operand,
                       ctx: Format|
             -> Lane {
                match o {
                    Operand::Field(f) => lane(Ok(f)),
                    Operand::Imm(k) => {
                        let f = k.fmt.unwrap_or(ctx);
                        let v = pfman_sim::num::to_f64(pfman_sim::num::encode_imm(k, f), f);
                        lane(Err(match f {
                            Format::Float(_) => (v as f32).to_bits(),
                            Format::Fixed(x) => (v * 2f64.powi(x.exp)) as i32 as u32,
                        }))
                    }
                }
            };
            let ctx2 = |d: &Field, a: &Operand, b: &Operand| {
                a.field().or(b.field()).map_or(d.fmt, |f| f.fmt)
            };
            let op = match ins {
                Instr::Bin { op, d, a, b } => {
                    let c = ctx2(d, a, b);
                    let (la, lb) = (src(&mut lane, a, c), src(&mut lane, b, c));
                    let dd = lane(Ok(d));
                    if c.is_float() {
                        Bare::F2(*op, dd, la, lb)
                    } else {
                        let k = if *op == BinOp::Mul {
                            2 * exp(c)
                        } else {
                            exp(c)
                        } - exp(d.fmt);
                        Bare::X2(*op, dd, la, lb, range(d.fmt), k.clamp(0, 31) as u32)
                    }
                }
                Instr::Un { op, d, a } => {
                    let la = src(&mut lane, a, d.fmt);
                    if d.fmt.is_float() {
                        Bare::F1(*op, lane(Ok(d)), la)
                    } else {
                        Bare::X1(*op, lane(Ok(d)), la, range(d.fmt))
                    }
                }
                Instr::Cvt { d, a, .. } => {
                    let fa = a.field().map_or(d.fmt, |f| f.fmt);
                    let la = src(&mut lane, a, d.fmt);
                    let dd = lane(Ok(d));
                    match (fa.is_float(), d.fmt.is_float()) {
                        (true, false) => Bare::ToFix(dd, la, 2f32.powi(exp(d.fmt)), range(d.fmt)),
                        (false, true) => Bare::ToFloat(dd, la, 2f32.powi(-exp(fa))),
                        (false, false) => Bare::Rescale(dd, la, exp(d.fmt) - exp(fa), range(d.fmt)),
                        (true, true) => Bare::Mov(dd, la),
                    }
                }
                Instr::Cmp { op, d, a, b } => {
                    let c = ctx2(d, a, b);
                    let (la, lb) = (src(&mut lane, a, c), src(&mut lane, b, c));
                    if c.is_float() {
                        Bare::CmpF(*op, lane(Ok(d)), la, lb)
                    } else {
                        Bare::CmpX(*op, lane(Ok(d)), la, lb)
                    }
                }
                Instr::Sel { d, c, a, b } => {
                    let ctx = ctx2(d, a, b);
                    let lc = src(&mut lane, c, Format::Fixed(FixedFmt::BOOL));
                    let (la, lb) = (src(&mut lane, a, ctx), src(&mut lane, b, ctx));
                    Bare::Sel(lane(Ok(d)), lc, la, lb)
                }
                Instr::Mov { d, a } => {
                    let la = src(&mut lane, a, d.fmt);
                    Bare::Mov(lane(Ok(d)), la)
                }
                Instr::Shift { op, d, a, amount } => {
                    let la = src(&mut lane, a, d.fmt);
                    let k = match amount {
                        ShiftAmount::Imm(k) => *k,
                        ShiftAmount::Field(_) => 1,
                    };
                    Bare::Shift(*op, lane(Ok(d)), la, k.min(31))
                }
                Instr::Lin { d, coef } => {
                    let c = coef.map(|k| pfman_sim::num::encode_coef(&k, exp(d.fmt)));
                    Bare::Lin(lane(Ok(d)), c, range(d.fmt))
                }
                Instr::Quad { d, coef } => {
                    let c = coef.map(|k| pfman_sim::num::encode_coef(&k, exp(d.fmt)));
                    Bare::Quad(lane(Ok(d)), c, range(d.fmt))
                }
                Instr::EnAnd { f } => Bare::En(0, lane(Ok(f))),
                Instr::EnAll => Bare::En(1, 0),
                Instr::EnElse { f } | Instr::EnRestore { f } => Bare::En(2, lane(Ok(f))),
                Instr::EnSave { f } => Bare::Mov(lane(Ok(f)), lane(Err(1))),
                Instr::Load { d, .. } => Bare::Mov(lane(Ok(d)), lane(Err(0))),
                Instr::Store { a, .. } => {
                    let l = lane(Ok(a));
                    Bare::Mov(l, l)
                }
                _ => Bare::Nop,
            };
            ops.push(op);
        }
        BareRun {
            ops,
            lanes,
            en: vec![u32::MAX; pes],
            scratch: vec![0; pes],
            cols,
        }
    }

    fn run(&mut self) {
        let cols = self.cols;
        let mut out = std::mem::take(&mut self.scratch);
        for op in &self.ops {
            let lanes = &mut self.lanes;
            macro_rules! two {
                ($d:expr, $a:expr, $b:expr, $f:expr) => {{
                    for ((o, &p), &q) in out.iter_mut().zip(&lanes[*$a]).zip(&lanes[*$b]) {
                        *o = $f(p, q);
                    }
                    std::mem::swap(&mut lanes[*$d], &mut out);
                }};
            }
            macro_rules! one {
                ($d:expr, $a:expr, $f:expr) => {{
                    for (o, &p) in out.iter_mut().zip(&lanes[*$a]) {
                        *o = $f(p);
                    }
                    std::mem::swap(&mut lanes[*$d], &mut out);
                }};
            }
            let f = f32::from_bits;
            match op {
                Bare::F2(o, d, a, b) => match o {
                    BinOp::Add => two!(d, a, b, |p, q| (f(p) + f(q)).to_bits()),
                    BinOp::Sub => two!(d, a, b, |p, q| (f(p) - f(q)).to_bits()),
                    BinOp::Mul => two!(d, a, b, |p, q| (f(p) * f(q)).to_bits()),
                    BinOp::Div => two!(d, a, b, |p, q| (f(p) / f(q)).to_bits()),
                    BinOp::Min => two!(d, a, b, |p, q| f(p).min(f(q)).to_bits()),
                    _ => two!(d, a, b, |p, q| f(p).max(f(q)).to_bits()),
                },
                Bare::X2(o, d, a, b, (lo, hi), k) => {
                    let (lo, hi, k) = (*lo, *hi, *k);
                    match o {
                        BinOp::Add => two!(d, a, b, |p: u32, q: u32| (p as i32)
                            .saturating_add(q as i32)
                            .clamp(lo, hi)
                            as u32),
                        BinOp::Sub => two!(d, a, b, |p: u32, q: u32| (p as i32)
                            .saturating_sub(q as i32)
                            .clamp(lo, hi)
                            as u32),
                        BinOp::Mul => two!(d, a, b, |p: u32, q: u32| ((p as i32 as i64
                            * q as i32 as i64)
                            >> k)
                            .clamp(lo as i64, hi as i64)
                            as u32),
                        BinOp::Min => {
                            two!(d, a, b, |p: u32, q: u32| (p as i32).min(q as i32) as u32)
                        }
                        BinOp::Max => {
                            two!(d, a, b, |p: u32, q: u32| (p as i32).max(q as i32) as u32)
                        }
                        BinOp::And => two!(d, a, b, |p, q| p & q),
                        BinOp::Or => two!(d, a, b, |p, q| p | q),
                        BinOp::Xor => two!(d, a, b, |p, q| p ^ q),
                        BinOp::Div => two!(d, a, b, |p: u32, q: u32| (p as i32)
                            .checked_div(q as i32)
                            .unwrap_or(hi)
                            as u32),
                        BinOp::Rem => two!(d, a, b, |p: u32, q: u32| (p as i32)
                            .checked_rem(q as i32)
                            .unwrap_or(0)
                            as u32),
                    }
                }
                Bare::F1(o, d, a) => match o {
                    UnOp::Neg => one!(d, a, |p| (-f(p)).to_bits()),
                    UnOp::Abs => one!(d, a, |p| f(p).abs().to_bits()),
                    UnOp::Sqrt => one!(d, a, |p| f(p).sqrt().to_bits()),
                    _ => one!(d, a, |p| f(p).floor().to_bits()),
                },
                Bare::X1(o, d, a, (lo, hi)) => {
                    let (lo, hi) = (*lo, *hi);
                    match o {
                        UnOp::Not => one!(d, a, |p: u32| !p),
                        UnOp::Abs => one!(d, a, |p: u32| (p as i32).saturating_abs().clamp(lo, hi)
                            as u32),
                        _ => one!(d, a, |p: u32| (p as i32).saturating_neg().clamp(lo, hi)
                            as u32),
                    }
                }
                Bare::ToFix(d, a, s, (lo, hi)) => {
                    let (s, lo, hi) = (*s, *lo, *hi);
                    one!(d, a, |p| ((f(p) * s) as i32).clamp(lo, hi) as u32)
                }
                Bare::ToFloat(d, a, s) => {
                    let s = *s;
                    one!(d, a, |p: u32| (p as i32 as f32 * s).to_bits())
                }
                Bare::Rescale(d, a, k, (lo, hi)) => {
                    let (k, lo, hi) = (*k, *lo, *hi);
                    if k >= 0 {
                        let k = k.min(31) as u32;
                        one!(
                            d,
                            a,
                            |p: u32| ((p as i32 as i64) << k).clamp(lo as i64, hi as i64) as u32
                        )
                    } else {
                        let k = (-k).min(31) as u32;
                        one!(d, a, |p: u32| ((p as i32) >> k).clamp(lo, hi) as u32)
                    }
                }
                Bare::CmpF(o, d, a, b) => match o {
                    CmpOp::Eq => two!(d, a, b, |p, q| (f(p) == f(q)) as u32),
                    CmpOp::Ne => two!(d, a, b, |p, q| (f(p) != f(q)) as u32),
                    CmpOp::Lt => two!(d, a, b, |p, q| (f(p) < f(q)) as u32),
                    CmpOp::Le => two!(d, a, b, |p, q| (f(p) <= f(q)) as u32),
                    CmpOp::Gt => two!(d, a, b, |p, q| (f(p) > f(q)) as u32),
                    CmpOp::Ge => two!(d, a, b, |p, q| (f(p) >= f(q)) as u32),
                },
                Bare::CmpX(o, d, a, b) => {
                    let i = |p: u32| p as i32;
                    match o {
                        CmpOp::Eq => two!(d, a, b, |p, q| (i(p) == i(q)) as u32),
                        CmpOp::Ne => two!(d, a, b, |p, q| (i(p) != i(q)) as u32),
                        CmpOp::Lt => two!(d, a, b, |p, q| (i(p) < i(q)) as u32),
                        CmpOp::Le => two!(d, a, b, |p, q| (i(p) <= i(q)) as u32),
                        CmpOp::Gt => two!(d, a, b, |p, q| (i(p) > i(q)) as u32),
                        CmpOp::Ge => two!(d, a, b, |p, q| (i(p) >= i(q)) as u32),
                    }
                }
                Bare::Sel(d, c, a, b) => {
                    let (x, y, z) = (&lanes[*c], &lanes[*a], &lanes[*b]);
                    for (((o, &c), &p), &q) in out.iter_mut().zip(x).zip(y).zip(z) {
                        *o = if c & 1 == 1 { p } else { q };
                    }
                    std::mem::swap(&mut lanes[*d], &mut out);
                }
                Bare::Mov(d, a) => one!(d, a, |p| p),
                Bare::Shift(o, d, a, k) => {
                    let k = *k;
                    match o {
                        ShiftOp::Shl => one!(d, a, |p: u32| p << k),
                        ShiftOp::Shr => one!(d, a, |p: u32| ((p as i32) >> k) as u32),
                    }
                }
                Bare::Lin(d, c, (lo, hi)) => {
                    let out = &mut lanes[*d];
                    for (pe, o) in out.iter_mut().enumerate() {
                        let (x, y) = ((pe % cols) as i64, (pe / cols) as i64);
                        *o = (c[0] * x + c[1] * y + c[2]).clamp(*lo as i64, *hi as i64) as u32;
                    }
                }
                Bare::Quad(d, c, (lo, hi)) => {
                    let out = &mut lanes[*d];
                    for (pe, o) in out.iter_mut().enumerate() {
                        let (x, y) = ((pe % cols) as i64, (pe / cols) as i64);
                        let v =
                            c[0] * x * x + c[1] * x * y + c[2] * y * y + c[3] * x + c[4] * y + c[5];
                        *o = v.clamp(*lo as i64, *hi as i64) as u32;
                    }
                }
                Bare::En(k, fl) => {
                    let flags = &lanes[*fl];
                    match k {
                        0 => {
                            for (e, &x) in self.en.iter_mut().zip(flags) {
                                *e &= (x & 1).wrapping_neg();
                            }
                        }
                        1 => self.en.fill(u32::MAX),
                        _ => {
                            for (e, &x) in self.en.iter_mut().zip(flags) {
                                *e = (x & 1).wrapping_neg() & !*e;
                            }
                        }
                    }
                }
                Bare::Nop => {}
            }
        }
        self.scratch = out;
        black_box(&self.lanes);
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let preset = Preset::by_name("pixelflow").expect("the pixelflow preset");
    let shaders = ShaderSources::standard();
    let mut files = Files::new();
    let id = files.add("demo.rib", DEMO.to_string());
    let scene = parse_scene(id, DEMO).expect("the demo scene parses");
    let plan = pfman_render::plan(&scene, &shaders, &preset, &mut files).expect("the demo plans");
    let streams: Vec<Stream> = plan.surface_streams().into_iter().cloned().collect();
    let fresh = Region::new(&preset, (0, 0));
    let opts = RunOptions::default();
    let run_fast = |s: &Stream| {
        let mut r = fresh.clone();
        let t = Instant::now();
        let rep = run(s, &mut r, &opts).expect("a valid stream");
        (t.elapsed().as_secs_f64(), rep)
    };
    let run_slow = |s: &Stream| {
        let mut r = fresh.clone();
        let t = Instant::now();
        let rep = run_staged(s, &mut r, &opts).expect("a valid stream");
        (t.elapsed().as_secs_f64(), rep)
    };
    let reports: Vec<RunReport> = streams.iter().map(|s| run_fast(s).1).collect();
    let mut bares: Vec<BareRun> = streams
        .iter()
        .zip(&reports)
        .map(|(s, r)| BareRun::new(s, |i| r.ran(i), fresh.pes(), preset.cols as usize))
        .collect();

    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(10)
        .configure_from_args();
    let mut g = c.benchmark_group("demo streams");
    g.bench_function("fast", |b| {
        b.iter(|| {
            for s in &streams {
                black_box(run_fast(s));
            }
        })
    });
    g.bench_function("staged", |b| {
        b.iter(|| {
            for s in &streams {
                black_box(run_slow(s));
            }
        })
    });
    g.bench_function("bare", |b| {
        b.iter(|| {
            for bare in &mut bares {
                bare.run();
            }
        })
    });
    g.finish();

    // alternating runs: fast, staged, bare, per stream
    const ROUNDS: usize = 15;
    let k = streams.len();
    let mut tf = vec![Vec::new(); k];
    let mut ts = vec![Vec::new(); k];
    let mut tb = vec![Vec::new(); k];
    for _ in 0..ROUNDS {
        for i in 0..k {
            tf[i].push(run_fast(&streams[i]).0);
            ts[i].push(run_slow(&streams[i]).0);
            let t = Instant::now();
            bares[i].run();
            tb[i].push(t.elapsed().as_secs_f64());
        }
    }
    eprintln!(
        "demo streams on {} PEs, alternating, medians of {ROUNDS}:",
        fresh.pes()
    );
    eprintln!(
        "{:<10} {:>6} {:>6} {:>10} {:>10} {:>10} {:>9} {:>9} {:>9} {:>8} {:>8}",
        "stream",
        "instr",
        "fused",
        "fast ms",
        "staged ms",
        "bare ms",
        "fast µs/i",
        "stg µs/i",
        "bare µs/i",
        "bare÷fast",
        "stg÷fast"
    );
    let (mut sf, mut ss, mut sb, mut si, mut su) = (0.0, 0.0, 0.0, 0u64, 0u64);
    for i in 0..k {
        let (f, s, b) = (median(&mut tf[i]), median(&mut ts[i]), median(&mut tb[i]));
        let r = &reports[i];
        let n = r.instructions.max(1) as f64;
        eprintln!(
            "{:<10} {:>6} {:>6} {:>10.3} {:>10.3} {:>10.3} {:>9.2} {:>9.2} {:>9.2} {:>8.2} {:>8.2}",
            format!("#{i}"),
            r.instructions,
            r.fused,
            f * 1e3,
            s * 1e3,
            b * 1e3,
            f / n * 1e6,
            s / n * 1e6,
            b / n * 1e6,
            b / f,
            s / f
        );
        sf += f;
        ss += s;
        sb += b;
        si += r.instructions;
        su += r.fused;
    }
    let n = si.max(1) as f64;
    eprintln!(
        "{:<10} {:>6} {:>6} {:>10.3} {:>10.3} {:>10.3} {:>9.2} {:>9.2} {:>9.2} {:>8.2} {:>8.2}",
        "all",
        si,
        su,
        sf * 1e3,
        ss * 1e3,
        sb * 1e3,
        sf / n * 1e6,
        ss / n * 1e6,
        sb / n * 1e6,
        sb / sf,
        ss / sf
    );
}
