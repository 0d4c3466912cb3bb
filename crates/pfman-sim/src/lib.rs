//! `pfman-sim`: the PixelFlow machine. It owns the instruction set (IGStream), the
//! model of one node's SIMD array of pixel processors (pixel memory, enable flags,
//! linear and quadratic expression evaluators, the `pxpl5` backing store), machine
//! presets and cycle accounting. It knows nothing of the shading language: it runs
//! any valid stream.
//!
//! # Example
//!
//! Assemble a stream from its `.pfs` text and run it on a fresh region: every pixel
//! processor evaluates its own screen x, converts it to a float and adds 1.5, and the
//! report counts the cycles.
//!
//! ```
//! use pfman_sim::{Preset, RunOptions, asm, num};
//!
//! let text = "let x = m[0:32] s.fixed<31,0>\nlet y = m[32:32] float<8,23>\n\
//!             lin x, #1, #0, #0\ncvt y, x\nadd y, y, #1.5\n";
//! let preset = Preset::pixelflow();
//! let (assembled, region, report) =
//!     asm::run_text(text, &preset, (0, 0), &RunOptions::default()).expect("a valid stream");
//! assert_eq!(assembled.stream.instrs.len(), 3);
//! let y = assembled.labels["y"];
//! let pe = region.pe_index(3, 0).expect("on screen");
//! assert_eq!(num::to_f64(region.read(pe, y), y.fmt), 4.5);
//! assert!(report.cycles > 0);
//! ```
//!
//! Entry points:
//! - [`isa`]: formats, fields, immediates, [`Instr`] (with exact semantics) and
//!   [`Stream`].
//! - [`Preset`]: `pixelflow`, `pxpl5`, overrides.
//! - [`Region`]: one region's state; [`Region::read`] exposes memory bit for bit.
//!   [`regions_started`]: how many regions this process has started (the
//!   simulator's own count of region runs).
//! - [`validate`]: rejects unsafe or malformed streams with `E08xx` [`StreamError`]s.
//! - [`run`] / [`run_fresh`]: the fast executor; returns a [`RunReport`] (which
//!   counts the instructions run on fused kernels and on the staged slow path);
//!   [`run_staged`]: the same on the staged path only (the differential oracle).
//! - [`cost`]: the cost table.
//! - [`asm`]: the `.pfs` text form (parse, print, assemble, [`asm::run_text`]).
//! - [`Region::color_image`]: the `color` output channel as 8-bit pixels.
//! - [`DIAGNOSTIC_CODES`]: every `E08xx` code.
//! - [`reference`]: the naive per-PE reference interpreter (its own arithmetic), the
//!   oracle of the differential and property tests and the benchmark's baseline.

pub mod asm;
pub mod codes;
pub mod cost;
pub mod exec;
pub mod isa;
pub mod num;
pub mod preset;
pub mod reference;
pub mod region;
pub mod report;
pub mod validate;

pub use codes::DIAGNOSTIC_CODES;
pub use cost::{class_of, cost};
pub use exec::{RunOptions, run, run_fresh, run_staged};
pub use isa::*;
pub use preset::Preset;
pub use region::{ColorImage, Region, regions_started};
pub use report::RunReport;
pub use validate::{StreamError, validate};
