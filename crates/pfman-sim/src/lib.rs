//! `pfman-sim`: the PixelFlow machine. It owns the instruction set (IGStream), the
//! model of one node's SIMD array of pixel processors (pixel memory, enable flags,
//! linear and quadratic expression evaluators, the `pxpl5` backing store), machine
//! presets and cycle accounting. It knows nothing of the shading language: it runs
//! any valid stream.
//!
//! Entry points:
//! - [`isa`]: formats, fields, immediates, [`Instr`] (with exact semantics) and
//!   [`Stream`].
//! - [`Preset`]: `pixelflow`, `pxpl5`, overrides.
//! - [`Region`]: one region's state; `Region::read(pe, field)` exposes memory.

pub mod isa;
pub mod preset;
pub mod reference;
pub mod region;

pub use isa::*;
pub use preset::Preset;
pub use region::Region;

// Executor shape (landing in the next commits, for the reference interpreter to mirror):
// - `validate(&Stream, &Preset) -> Result<(), Vec<StreamError>>`, where a
//   `StreamError` has the instruction index, an `E08xx` code and a message;
// - `run(&Stream, &mut Region, &RunOptions) -> Result<RunReport, Vec<StreamError>>`
//   validates and runs a stream on a region's state (several streams per session);
// - `run_fresh(&Stream, &Preset, origin, &RunOptions)` runs on a fresh region and
//   returns `(Region, RunReport)`;
// - `cost(&Instr, &Preset) -> u64` the cycles of one instruction (formats only).
