//! Every diagnostic code the simulator (and `pfman run`) can emit: the `E08xx`
//! range. Each is documented with an example in `docs/diagnostics.md`.

pub use crate::asm::{
    E_ARITY, E_CHAR, E_KIND, E_LABEL, E_MNEMONIC, E_NUMBER, E_SYNTAX, E_UNDEFINED,
};
pub use crate::validate::{
    E_BACKING, E_BAD_FORMAT, E_CLOBBER, E_ENABLE, E_FMT_MISMATCH, E_IMM, E_SKIP, E_WIDTH,
    E_WIDTH_FMT,
};

/// `pfman run`: the stream file cannot be read.
pub const E_READ: &str = "E0820";
/// `pfman run`: unknown preset or bad preset override.
pub const E_PRESET: &str = "E0821";
/// `pfman run`: a bad `--region` or `--debug-pixel` value.
pub const E_ARG: &str = "E0822";
/// `pfman run -o`: no `color` channel to write, or the image cannot be written.
pub const E_OUTPUT: &str = "E0823";

/// Every code in this crate's range, in order.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    E_CHAR,
    E_MNEMONIC,
    E_SYNTAX,
    E_UNDEFINED,
    E_LABEL,
    E_NUMBER,
    E_BAD_FORMAT,
    E_WIDTH,
    E_BEYOND,
    E_WIDTH_FMT,
    E_FMT_MISMATCH,
    E_IMM,
    E_ENABLE,
    E_CLOBBER,
    E_BACKING,
    E_ARITY,
    E_KIND,
    E_SKIP,
    E_READ,
    E_PRESET,
    E_ARG,
    E_OUTPUT,
];

pub use crate::validate::E_BEYOND;
