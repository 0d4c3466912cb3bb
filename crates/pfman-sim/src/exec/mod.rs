//! The fast executor.
//!
//! A validated stream is compiled (immediates encoded into their context formats),
//! then run **chunk-major**: the PEs are split into chunks of [`CHUNK`] lanes and the
//! whole stream runs on one chunk before the next, so the chunk's pixel memory stays
//! in cache. Every instruction on a chunk is a few tight loops over contiguous
//! 32-bit word columns: read the source fields out of their columns, compute, and
//! merge the result into the destination's column under the enable mask. Fields
//! that lie within one 32-bit word (IEEE singles at `addr % 32 == 0`, narrow fixed
//! fields) run fused in `u32`/`f32` lanes, four to an SSE2 register; so do
//! immediates (folded into the lane operation), `mov`, and fields of at most 32
//! bits that straddle two words (gathered into, or merged from, a `u32` buffer;
//! [`RunReport`] counts which instructions ran fused and which staged); whole-word
//! operands skip the shifts and masks, and a chunk whose PEs are all enabled skips
//! the enable merge (a whole-word destination is then a plain store). This is valid
//! because every instruction is independent per PE; the cross-PE instructions are
//! `any`, an OR accumulated over chunks (its value goes to the host and cannot
//! change the stream), and `skip.none`, where the host's decision needs every
//! chunk: the stream runs in segments ending at each `skip.none`, each segment
//! chunk-major over the array, and the host then skips or goes on. Common formats (fixed values of up to 62 bits, IEEE single)
//! have dedicated loops; everything else goes through the exact per-lane routines
//! of [`crate::num`].
//!
//! Layout: `compile.rs` (immediates and coefficients encoded for their contexts),
//! `run.rs` (segments, `any` and `print`, the report), `kernels.rs` (field reads
//! and merges, `exec_chunk`: one instruction on one chunk), `fused.rs`
//! (the single-word `u32`/`f32` paths) and `lanes.rs` (the exact staged-lane
//! routines for every format).

mod compile;
mod fused;
mod kernels;
mod lanes;
mod run;

use std::collections::BTreeMap;

use self::{compile::*, fused::*, kernels::*, lanes::*};
use crate::cost::{class_of, cost};
use crate::isa::*;
use crate::num;
use crate::preset::Preset;
use crate::region::{Region, low_mask};
use crate::report::RunReport;
use crate::validate::{StreamError, validate};

pub use self::run::{run, run_fresh, run_staged};

/// PEs per chunk.
pub const CHUNK: usize = 256;

/// Host-side options of a run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The PE whose fields `print` traces (`--debug-pixel`); `None`: print is silent.
    pub debug_pe: Option<usize>,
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
