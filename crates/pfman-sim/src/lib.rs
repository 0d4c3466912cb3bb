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
//! - [`Region`]: one region's state; [`Region::read`] exposes memory bit for bit.
//! - [`validate`]: rejects unsafe or malformed streams with `E08xx` [`StreamError`]s.
//! - [`run`] / [`run_fresh`]: the fast executor; returns a [`RunReport`].
//! - [`cost`]: the cost table.
//! - [`asm`]: the `.pfs` text form (parse, print, assemble, [`asm::run_text`]).
//! - [`Region::color_image`]: the `color` output channel as 8-bit pixels.
//! - [`DIAGNOSTIC_CODES`]: every `E08xx` code.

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
pub use exec::{RunOptions, run, run_fresh};
pub use isa::*;
pub use preset::Preset;
pub use region::{ColorImage, Region};
pub use report::RunReport;
pub use validate::{StreamError, validate};
