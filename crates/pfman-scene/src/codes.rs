//! The scene crate's diagnostic codes (E07xx). `E0700`–`E0729` are this crate's;
//! `E0730` and up are left for whoever binds a scene's shaders (unknown shader,
//! undeclared parameter), which `pfman-scene` cannot know about.

/// A scene file cannot be read.
pub const CANNOT_READ: &str = "E0700";
/// A character that starts no RIB token.
pub const UNKNOWN_CHARACTER: &str = "E0701";
/// A string with no closing `"`.
pub const UNTERMINATED_STRING: &str = "E0702";
/// A number that is not a RIB number, or does not fit an `f64`.
pub const MALFORMED_NUMBER: &str = "E0703";
/// `]` without `[`, `[` never closed, an array inside an array, numbers and strings mixed.
pub const MALFORMED_ARRAY: &str = "E0704";
/// Values where a directive name should be.
pub const EXPECTED_DIRECTIVE: &str = "E0705";
/// A directive name this subset does not know.
pub const UNKNOWN_DIRECTIVE: &str = "E0706";
/// A directive's positional arguments have the wrong count or type.
pub const WRONG_ARGUMENTS: &str = "E0707";
/// A malformed parameter list: a name that is not a string, a name without a value,
/// a bad inline declaration, a value that does not fit its declaration.
pub const MALFORMED_PARAMETER: &str = "E0708";
/// `…End` without its `…Begin`, the wrong `…End`, or a block still open at the end.
pub const UNBALANCED_BLOCK: &str = "E0709";
/// A primitive or light outside `WorldBegin`/`WorldEnd`, a second world, no world.
pub const OUTSIDE_WORLD: &str = "E0710";
/// A camera or frame option (`Format`, `Projection`, …) inside the world.
pub const OPTION_INSIDE_WORLD: &str = "E0711";
/// An unknown projection, or a bad field of view.
pub const BAD_PROJECTION: &str = "E0712";
/// `Format` with a non-positive or too large resolution, or a bad pixel aspect.
pub const BAD_FORMAT: &str = "E0713";
/// `PixelSamples` below 1, fractional, or too many.
pub const BAD_PIXEL_SAMPLES: &str = "E0714";
/// A per-vertex (or per-face) array whose length does not match the primitive.
pub const VERTEX_COUNT_MISMATCH: &str = "E0715";
/// Geometry that cannot be built: a polygon with fewer than 3 vertices, a vertex
/// index out of range, a sphere of radius 0, a polygon without `"P"`.
pub const BAD_GEOMETRY: &str = "E0716";
/// A number out of its directive's range: a zero rotation axis, a non-positive
/// gamma, an empty screen window.
pub const BAD_VALUE: &str = "E0717";
/// An `Option` this subset does not know.
pub const UNKNOWN_OPTION: &str = "E0718";
/// The same parameter twice in one parameter list.
pub const DUPLICATE_PARAMETER: &str = "E0719";
/// A transformation before `Projection` (a screen transform, not supported).
pub const TRANSFORM_BEFORE_PROJECTION: &str = "E0720";

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    CANNOT_READ,
    UNKNOWN_CHARACTER,
    UNTERMINATED_STRING,
    MALFORMED_NUMBER,
    MALFORMED_ARRAY,
    EXPECTED_DIRECTIVE,
    UNKNOWN_DIRECTIVE,
    WRONG_ARGUMENTS,
    MALFORMED_PARAMETER,
    UNBALANCED_BLOCK,
    OUTSIDE_WORLD,
    OPTION_INSIDE_WORLD,
    BAD_PROJECTION,
    BAD_FORMAT,
    BAD_PIXEL_SAMPLES,
    VERTEX_COUNT_MISMATCH,
    BAD_GEOMETRY,
    BAD_VALUE,
    UNKNOWN_OPTION,
    DUPLICATE_PARAMETER,
    TRANSFORM_BEFORE_PROJECTION,
];
