//! The reference machine: arithmetic and an interpreter written to be obviously
//! correct rather than fast, sharing no arithmetic code with the fast executor. It is
//! the oracle of the differential tests and the baseline of the simulator benchmark.
//!
//! - [`big`]: a small exact integer type.
//! - [`cost`]: an independent reading of the cost table, to check `crate::cost`.
//! - [`fixed`]: fixed-point formats, exact values, one rounding into a format.
//! - [`float`]: narrow IEEE-style floats as bit patterns, correctly rounded.
//! - [`streams`]: random well-formed streams and memory for differential tests.
//! - [`interp`]: the per-PE interpreter, [`run`] / [`run_on`] over a [`RefState`].

pub mod big;
pub mod cost;
pub mod fixed;
pub mod float;
pub mod interp;
pub mod streams;

pub use interp::{InterpError, RefState, run, run_on};
