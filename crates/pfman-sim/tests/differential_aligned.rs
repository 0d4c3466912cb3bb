//! Differential tests for the fused kernels of the fast executor: random streams
//! whose fields lie within one 32-bit memory word (IEEE singles at `addr % 32 == 0`,
//! narrow fixed fields at any offset inside a word), as the code generator lays
//! them out. The general generator places fields uniformly, so it rarely produces
//! three aligned IEEE-single operands at once; these streams exercise the fused
//! paths on purpose, with destinations aliasing sources, partly enabled chunks, and
//! an array of 312 PEs (one full chunk of 256 plus a partial one).

use pfman_sim::reference::streams::{Rng, random_memory};
use pfman_sim::reference::{RefState, run_on};
use pfman_sim::{
    BinOp, CmpOp, CvtMode, Field, FixedFmt, FloatFmt, Instr, Preset, Region, RunOptions, Stream,
    UnOp,
};

const MEM_BITS: u32 = 512;
/// The first bit of the 1-bit flags (compare results, enable masks).
const FLAGS: u32 = 448;

fn preset() -> Preset {
    Preset {
        name: "aligned-24x13".into(),
        cols: 24,
        rows: 13,
        mem_bits: MEM_BITS,
        backing_bits: 0,
        alu_width: 8,
        clock_hz: 100_000_000,
    }
}

/// An IEEE single in one of the 14 words below the flags.
fn single(rng: &mut Rng) -> Field {
    Field::float(
        32 * rng.below(u64::from(FLAGS / 32)) as u32,
        FloatFmt::SINGLE,
    )
}

/// A fixed field of `f` inside one 32-bit word (any offset that fits).
fn narrow(rng: &mut Rng, f: FixedFmt) -> Field {
    let w = f.width();
    let word = rng.below(u64::from(FLAGS / 32)) as u32;
    let off = rng.below(u64::from(32 - w) + 1) as u32;
    Field::fixed(32 * word + off, f)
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

fn instr(rng: &mut Rng) -> Instr {
    let bin = |op, d: Field, a: Field, b: Field| Instr::Bin {
        op,
        d,
        a: a.into(),
        b: b.into(),
    };
    match rng.below(10) {
        0 | 1 => {
            let op = rng.pick(&[
                BinOp::Add,
                BinOp::Sub,
                BinOp::Mul,
                BinOp::Div,
                BinOp::Min,
                BinOp::Max,
            ]);
            let (a, b) = (single(rng), single(rng));
            // the destination often aliases a source
            let d = match rng.below(3) {
                0 => a,
                1 => b,
                _ => single(rng),
            };
            bin(op, d, a, b)
        }
        2 => {
            let op = rng.pick(&[UnOp::Neg, UnOp::Abs, UnOp::Sqrt, UnOp::Floor]);
            let a = single(rng);
            let d = if rng.chance(1, 2) { a } else { single(rng) };
            Instr::Un { op, d, a: a.into() }
        }
        3 => {
            let e = rng.range(-4, 20) as i32;
            let f = fixed_fmt(rng, e);
            Instr::Cvt {
                d: narrow(rng, f),
                a: single(rng).into(),
                mode: CvtMode::Round,
            }
        }
        4 => {
            let e = rng.range(-4, 20) as i32;
            let f = fixed_fmt(rng, e);
            Instr::Cvt {
                d: single(rng),
                a: narrow(rng, f).into(),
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
            let (fa, fb) = (fixed_fmt(rng, ea), fixed_fmt(rng, eb));
            // destination exponents at, below and above the exact result's
            let ed = if op == BinOp::Mul { ea + eb } else { ea } - rng.range(-2, 14) as i32;
            let fd = fixed_fmt(rng, ed);
            let (a, b) = (narrow(rng, fa), narrow(rng, fb));
            let d = narrow(rng, fd);
            bin(op, d, a, b)
        }
        7 => Instr::Cmp {
            op: rng.pick(&[CmpOp::Lt, CmpOp::Ge, CmpOp::Eq]),
            d: flag(rng),
            a: single(rng).into(),
            b: single(rng).into(),
        },
        8 => {
            // the destination often aliases the condition's word or a choice
            let (d, a, b) = if rng.chance(1, 2) {
                let (a, b) = (single(rng), single(rng));
                let d = if rng.chance(1, 2) { a } else { single(rng) };
                (d, a, b)
            } else {
                let e = rng.range(-4, 20) as i32;
                let f = fixed_fmt(rng, e);
                let (a, b) = (narrow(rng, f), narrow(rng, f));
                let d = if rng.chance(1, 2) { b } else { narrow(rng, f) };
                (d, a, b)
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
                a: a.into(),
                b: b.into(),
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

#[test]
fn aligned_streams_agree_with_the_reference_bit_for_bit() {
    let preset = preset();
    let mut fused_like = 0usize;
    for seed in 0..150u64 {
        let mut rng = Rng::new(seed);
        let stream = Stream::new((0..40).map(|_| instr(&mut rng)).collect());
        if let Err(e) = pfman_sim::validate(&stream, &preset) {
            panic!(
                "seed {seed}: generated stream is invalid: {}\n{:?}",
                e[0],
                stream.instrs.get(e[0].index)
            );
        }
        fused_like += stream
            .instrs
            .iter()
            .filter(|i| {
                matches!(
                    i,
                    Instr::Bin { .. } | Instr::Un { .. } | Instr::Cvt { .. } | Instr::Sel { .. }
                )
            })
            .count();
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
    assert!(
        fused_like > 3000,
        "only {fused_like} arithmetic instructions"
    );
}
