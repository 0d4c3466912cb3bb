//! Every diagnostic code the simulator's assembler and validator can emit: the
//! `E08xx` range. Each is documented with an example in `docs/diagnostics.md`.
//! (`E0820`–`E0823`, about `pfman run`'s arguments and files, belong to
//! `pfman-cli`.)

pub use crate::asm::{
    E_ARITY, E_CHAR, E_KIND, E_LABEL, E_MNEMONIC, E_NUMBER, E_SYNTAX, E_UNDEFINED,
};
pub use crate::validate::{
    E_BACKING, E_BAD_FORMAT, E_CLOBBER, E_ENABLE, E_FMT_MISMATCH, E_IMM, E_SKIP, E_WIDTH,
    E_WIDTH_FMT,
};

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
];

pub use crate::validate::E_BEYOND;
