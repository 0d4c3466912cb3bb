//! The prelude: the built-in library declared in pfman (`prelude.pf`, shipped in
//! the crate and parsed like any other file). What pfman cannot declare lives in
//! [`crate::intrinsics`].

/// The prelude's source text.
pub const PRELUDE: &str = include_str!("prelude.pf");

/// The path the prelude's file reports (hover and goto point here).
pub const PRELUDE_PATH: &str = "<prelude>";
