//! The fused kernels against the staged path: random streams run twice from the
//! same random state, once by `pfman_sim::run` (fused kernels wherever an
//! instruction qualifies) and once by `pfman_sim::run_staged` (every instruction
//! on the staged exact lanes). Memory, enable flags and every figure of the report
//! but the kernel counts must be equal, bit for bit and cycle for cycle.
//!
//! The streams are built to reach what the fused kernels took over from the slow
//! path: immediate operands (in either source, or both), `mov` of fields and of
//! immediates, and fields that straddle a 32-bit word (IEEE singles and narrow
//! fixed fields at any offset), with destinations aliasing sources, partly enabled
//! chunks and an array of 312 PEs (one full chunk of 256 plus a partial one). The
//! general generator of `pfman_sim::reference::streams` runs too.

use pfman_sim::reference::streams::{Rng, gen_stream, random_memory, small_preset};
use pfman_sim::reference::{RefState, run_on};
use pfman_sim::{
    BinOp, CmpOp, CvtMode, Field, FixedFmt, FloatFmt, Format, Imm, Instr, Operand, Preset, Region,
    RunOptions, RunReport, Stream, UnOp,
};

const MEM_BITS: u32 = 512;
/// The first bit of the 1-bit flags (compare results, enable masks).
const FLAGS: u32 = 448;

fn preset() -> Preset {
    Preset {
        name: "paths-24x13".into(),
        cols: 24,
        rows: 13,
        mem_bits: MEM_BITS,
        backing_bits: 0,
        alu_width: 8,
        clock_hz: 100_000_000,
    }
}

/// A field of `width` bits below the flags: word-aligned, inside one word, or
/// anywhere (often straddling a word boundary), a third of the time each.
fn place(rng: &mut Rng, width: u32) -> u32 {
    match rng.below(3) {
        0 => 32 * rng.below(u64::from((FLAGS - 32) / 32)) as u32,
        1 => {
            let word = rng.below(u64::from(FLAGS / 32)) as u32;
            32 * word + rng.below(u64::from(32 - width) + 1) as u32
        }
        _ => rng.below(u64::from(FLAGS - width) + 1) as u32,
    }
}

fn single(rng: &mut Rng) -> Field {
    Field::float(place(rng, 32), FloatFmt::SINGLE)
}

fn fixed(rng: &mut Rng, f: FixedFmt) -> Field {
    Field::fixed(place(rng, f.width()), f)
}

fn flag(rng: &mut Rng) -> Field {
    Field::flag(FLAGS + rng.below(u64::from(MEM_BITS - FLAGS)) as u32)
}

/// A fixed format of at most 31 bits with exponent `exp`.
fn fixed_fmt(rng: &mut Rng, exp: i32) -> FixedFmt {
    let signed = rng.chance(1, 2);
    let size = rng.range(1, 30) as u32;
    FixedFmt::new(signed, size, exp)
}

/// An IEEE-single immediate: ordinary values, zeros of both signs, huge and tiny
/// ones, or raw bits (infinities and NaNs among them).
fn single_imm(rng: &mut Rng) -> Imm {
    match rng.below(6) {
        0 => Imm::real(0.0),
        1 => Imm::real(-0.0),
        2 => Imm::bits(rng.next_u64() & 0xffff_ffff),
        3 => Imm::real(rng.range(-1_000_000, 1_000_000) as f64 * 1e-30),
        4 => Imm::real(rng.range(-1_000_000, 1_000_000) as f64 * 1e30),
        _ => Imm::real(rng.range(-4000, 4000) as f64 / 64.0),
    }
}

/// A fixed immediate (rounded and saturated into its context format).
fn fixed_imm(rng: &mut Rng) -> Imm {
    match rng.below(3) {
        0 => Imm::int(rng.range(-70_000, 70_000)),
        1 => Imm::real(rng.range(-100_000, 100_000) as f64 / 1024.0),
        _ => Imm::int(rng.range(-3, 3)),
    }
}

/// A field or, one time in three, an immediate.
fn or_imm(rng: &mut Rng, f: Field, imm: impl FnOnce(&mut Rng) -> Imm) -> Operand {
    if rng.chance(1, 3) {
        imm(rng).into()
    } else {
        f.into()
    }
}

fn instr(rng: &mut Rng) -> Instr {
    match rng.below(12) {
        0 | 1 => {
            let op = rng.pick(&[
                BinOp::Add,
                BinOp::Sub,
                BinOp::Mul,
                BinOp::Div,
                BinOp::Min,
                BinOp::Max,
            ]);
            let (fa, fb) = (single(rng), single(rng));
            // the destination often aliases a source
            let d = match rng.below(3) {
                0 => fa,
                1 => fb,
                _ => single(rng),
            };
            let a = or_imm(rng, fa, single_imm);
            let b = or_imm(rng, fb, single_imm);
            Instr::Bin { op, d, a, b }
        }
        2 => {
            let op = rng.pick(&[UnOp::Neg, UnOp::Abs, UnOp::Sqrt, UnOp::Floor]);
            let fa = single(rng);
            let d = if rng.chance(1, 2) { fa } else { single(rng) };
            let a = or_imm(rng, fa, single_imm);
            Instr::Un { op, d, a }
        }
        3 => {
            let e = rng.range(-4, 20) as i32;
            let f = fixed_fmt(rng, e);
            let fa = single(rng);
            // an immediate in its own format (the destination is fixed)
            let single_own =
                |rng: &mut Rng| single_imm(rng).with_fmt(Format::Float(FloatFmt::SINGLE));
            Instr::Cvt {
                d: fixed(rng, f),
                a: or_imm(rng, fa, single_own),
                mode: CvtMode::Round,
            }
        }
        4 => {
            let e = rng.range(-4, 20) as i32;
            let f = fixed_fmt(rng, e);
            let fa = fixed(rng, f);
            let a = if rng.chance(1, 4) {
                // an immediate in its own format (the destination is a single)
                fixed_imm(rng).with_fmt(Format::Fixed(f)).into()
            } else {
                fa.into()
            };
            Instr::Cvt {
                d: single(rng),
                a,
                mode: CvtMode::Round,
            }
        }
        5 | 6 => {
            let op = rng.pick(&[BinOp::Add, BinOp::Sub, BinOp::Mul, BinOp::Min, BinOp::Max]);
            let ea = rng.range(0, 12) as i32;
            let eb = if op == BinOp::Mul {
                rng.range(0, 12) as i32
            } else {
                ea
            };
            let (xa, xb) = (fixed_fmt(rng, ea), fixed_fmt(rng, eb));
            let ed = if op == BinOp::Mul { ea + eb } else { ea } - rng.range(-2, 14) as i32;
            let fd = fixed_fmt(rng, ed);
            let (fa, fb) = (fixed(rng, xa), fixed(rng, xb));
            let d = if rng.chance(1, 4) && fd == xa {
                fa
            } else {
                fixed(rng, fd)
            };
            // at most one immediate: its context is the other source's format
            let (a, b): (Operand, Operand) = match rng.below(4) {
                0 => (fixed_imm(rng).into(), fb.into()),
                1 => (fa.into(), fixed_imm(rng).into()),
                _ => (fa.into(), fb.into()),
            };
            Instr::Bin { op, d, a, b }
        }
        7 => {
            let (fa, fb) = (single(rng), single(rng));
            Instr::Cmp {
                op: rng.pick(&[
                    CmpOp::Lt,
                    CmpOp::Ge,
                    CmpOp::Eq,
                    CmpOp::Ne,
                    CmpOp::Le,
                    CmpOp::Gt,
                ]),
                d: flag(rng),
                a: fa.into(),
                b: or_imm(rng, fb, single_imm),
            }
        }
        8 => {
            let (d, a, b): (Field, Operand, Operand) = if rng.chance(1, 2) {
                let (fa, fb) = (single(rng), single(rng));
                let d = if rng.chance(1, 2) { fa } else { single(rng) };
                let a = or_imm(rng, fa, single_imm);
                let b = or_imm(rng, fb, single_imm);
                (d, a, b)
            } else {
                let e = rng.range(-4, 20) as i32;
                let f = fixed_fmt(rng, e);
                let (fa, fb) = (fixed(rng, f), fixed(rng, f));
                let d = if rng.chance(1, 2) { fb } else { fixed(rng, f) };
                let a = or_imm(rng, fa, fixed_imm);
                (d, a, fb.into())
            };
            // the condition now and then in the destination's own word
            let c = if rng.chance(1, 4) {
                Field::flag(32 * (d.addr / 32) + rng.below(32) as u32)
            } else {
                flag(rng)
            };
            Instr::Sel {
                d,
                c: c.into(),
                a,
                b,
            }
        }
        9 | 10 => {
            if rng.chance(1, 2) {
                let (d, a) = (single(rng), single(rng));
                Instr::Mov {
                    d,
                    a: or_imm(rng, a, single_imm),
                }
            } else {
                let e = rng.range(-4, 20) as i32;
                let f = fixed_fmt(rng, e);
                let (d, a) = (fixed(rng, f), fixed(rng, f));
                Instr::Mov {
                    d,
                    a: or_imm(rng, a, fixed_imm),
                }
            }
        }
        _ => {
            if rng.chance(1, 3) {
                Instr::EnAll
            } else {
                Instr::EnAnd { f: flag(rng) }
            }
        }
    }
}

/// Runs `stream` fused and staged from one random state and checks that the two
/// end in the same state with the same report; returns the fused run's report.
fn both(stream: &Stream, preset: &Preset, rng: &mut Rng, what: &str) -> RunReport {
    let mut fused = Region::new(preset, (rng.below(50) as i64, rng.below(50) as i64));
    random_memory(rng, &mut fused);
    let mut staged = fused.clone();
    let opts = RunOptions::default();
    let rf = pfman_sim::run(stream, &mut fused, &opts)
        .unwrap_or_else(|e| panic!("{what}: fused run: {}", e[0]));
    let rs = pfman_sim::run_staged(stream, &mut staged, &opts)
        .unwrap_or_else(|e| panic!("{what}: staged run: {}", e[0]));
    for pe in 0..fused.pes() {
        let (a, b) = (fused.memory_image(pe), staged.memory_image(pe));
        if a != b {
            let w = a.iter().zip(&b).position(|(x, y)| x != y).unwrap_or(0);
            panic!(
                "{what}: PE {pe}: memory differs in bits {}..{}: fused {:#018x}, staged {:#018x}\n{:?}",
                64 * w,
                64 * w + 64,
                a[w],
                b[w],
                stream.instrs
            );
        }
        assert_eq!(
            fused.enabled(pe),
            staged.enabled(pe),
            "{what}: PE {pe}: enable flag differs"
        );
    }
    // every figure but the kernel counts
    assert_eq!(rs.fused, 0, "{what}: the staged run used a fused kernel");
    let mut same = rf.clone();
    same.fused = rs.fused;
    same.staged = rs.staged;
    assert_eq!(
        same, rs,
        "{what}: the reports differ beyond the kernel counts"
    );
    assert_eq!(rf.fused + rf.staged, rs.staged, "{what}: kernel counts");
    rf
}

#[test]
fn fused_and_staged_paths_agree_bit_for_bit_and_cycle_for_cycle() {
    let preset = preset();
    let (mut fused, mut total) = (0u64, 0u64);
    for seed in 0..200u64 {
        let mut rng = Rng::new(0x5eed_0000 + seed);
        let stream = Stream::new((0..40).map(|_| instr(&mut rng)).collect());
        if let Err(e) = pfman_sim::validate(&stream, &preset) {
            panic!(
                "seed {seed}: generated stream is invalid: {}\n{:?}",
                e[0],
                stream.instrs.get(e[0].index)
            );
        }
        let r = both(&stream, &preset, &mut rng, &format!("seed {seed}"));
        fused += r.fused;
        total += r.fused + r.staged;
    }
    // the streams reach the fused kernels (straddling fields, immediates, mov)
    // for most of their arithmetic, so the comparison tests them
    assert!(
        fused * 4 >= total * 3,
        "only {fused} of {total} arithmetic instructions ran fused"
    );
}

#[test]
fn general_streams_agree_fused_and_staged() {
    // the test preset's formats on a bigger array (a full chunk and a partial one)
    let preset = Preset {
        cols: 24,
        rows: 13,
        ..small_preset()
    };
    for seed in 0..150u64 {
        let mut rng = Rng::new(0xfa57_0000 + seed);
        let stream = gen_stream(&mut rng, &preset, 40);
        both(&stream, &preset, &mut rng, &format!("general seed {seed}"));
    }
}

/// The new kernels against the reference interpreter too (a few streams: it is
/// slow), so that a shared mistake of both executor paths cannot hide.
#[test]
fn straddling_and_immediate_streams_agree_with_the_reference() {
    let preset = preset();
    for seed in 0..25u64 {
        let mut rng = Rng::new(0x0ac1_e000 + seed);
        let stream = Stream::new((0..30).map(|_| instr(&mut rng)).collect());
        let mut region = Region::new(&preset, (rng.below(50) as i64, rng.below(50) as i64));
        random_memory(&mut rng, &mut region);
        let mut st = RefState::from_region(&region);
        run_on(&stream, &mut st).unwrap_or_else(|e| panic!("seed {seed}: reference: {e}"));
        pfman_sim::run(&stream, &mut region, &RunOptions::default())
            .unwrap_or_else(|e| panic!("seed {seed}: fast: {}", e[0]));
        if let Some(d) = st.diff(&region) {
            panic!("seed {seed}: states differ: {d}\n{:?}", stream.instrs);
        }
    }
}
