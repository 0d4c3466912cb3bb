//! The binding errors of the pipeline (E0730–E0735, and the note N0736; E0738–E0739
//! are free; the rest of E07xx belongs to `pfman-scene`), the warning W0737 (errors
//! in a shader file outside what the scene uses) and the render's warning W0740
//! (non-finite colors). A stream the simulator rejects (a code generator bug) is
//! reported with the simulator's own E08xx code.

/// A shader name found in no file or folder searched.
pub const UNKNOWN_SHADER: &str = "E0730";
/// A parameter the shader does not declare.
pub const UNDECLARED_PARAMETER: &str = "E0731";
/// A value whose count (or kind) does not fit its parameter.
pub const BAD_VALUE: &str = "E0732";
/// A surface shader named where a light is wanted, or the reverse.
pub const WRONG_KIND: &str = "E0733";
/// A primitive variable that varies over the primitive names a parameter the
/// shader has uniform (declared `uniform`, or with no qualifier).
pub const VARYING_PRIMVAR: &str = "E0734";
/// A shader name the scene uses is defined by two or more user files on the
/// scene's shader search path: which one binds would depend on file order.
pub const DUPLICATE_SHADER: &str = "E0735";
/// A note: a user file defines a shader the scene uses that is also a standard
/// shader; the user's file binds (allowed).
pub const SHADOWS_STANDARD: &str = "N0736";

/// Warning: a function (or another item) of a shader file the scene reads has
/// errors, but the scene does not use it, so they do not stop the render.
pub const UNUSED_WITH_ERRORS: &str = "W0737";

/// Warning: some pixels' `px_rc_ci` or `px_rc_oi` were NaN or infinite after
/// shading; they were written as 0.
pub const NONFINITE_COLOR: &str = "W0740";

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    UNKNOWN_SHADER,
    UNDECLARED_PARAMETER,
    BAD_VALUE,
    WRONG_KIND,
    VARYING_PRIMVAR,
    DUPLICATE_SHADER,
    SHADOWS_STANDARD,
    UNUSED_WITH_ERRORS,
    NONFINITE_COLOR,
];
