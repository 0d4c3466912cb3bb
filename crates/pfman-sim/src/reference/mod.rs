//! The reference machine: arithmetic and an interpreter written to be obviously
//! correct rather than fast, sharing no arithmetic code with the fast executor.
//!
//! - [`big`]: a small exact integer type.
//! - [`fixed`]: fixed-point formats, exact values, one rounding into a format.
//! - [`float`]: narrow IEEE-style floats as bit patterns, correctly rounded.

pub mod big;
pub mod fixed;
pub mod float;
