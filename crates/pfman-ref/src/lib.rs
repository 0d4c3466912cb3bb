//! `pfman-ref` owns the reference renderer: a scene evaluated in f64 straight
//! from the semantic model (`pfman-hir`), one sample at a time. It shares no code
//! with the code generator or the simulator, so it is the oracle the pipeline's
//! tests compare against and the baseline for accuracy figures.
//!
//! # Entry points
//! - [`render`]`(scene, shaders) -> Result<Image, RenderError>`: the whole image,
//!   box-filtered, with a coverage and a silhouette mask per pixel.
//! - The shader sources are `pfman_hir::sources::ShaderSources` (`standard()`,
//!   `for_dirs(&scene.shader_dirs())`, `add(path, text)`), the same type the
//!   pipeline takes; shaders are found by name in file order.
//! - [`Image`]: `pixel(x, y)`, `is_silhouette`, `to_rgb8`, `to_rgb16`,
//!   `write_png`, and `compare_rgb8(other, skip_silhouettes)`: the largest
//!   channel difference (in 1/255) from another renderer's 8-bit image.
//! - [`sample_hit`]: what one raster point sees (for analytic tests).
//! - [`eval`]: the interpreter ([`eval::Machine`], [`eval::LoadedShaders`]) and
//!   [`builtins`]: the built-in library in f64, with its edge rules.
//!
//! The rasterization, binding and shading rules are in `docs/rendering.md`;
//! the pipeline (`pfman-render`) must follow the same rules.
//!
//! # Invariants
//! Nothing panics on a scene or a shader: a shader that does not check, a
//! shader not found, a parameter the shader does not declare, a value count
//! that does not fit, or a runaway loop is a [`RenderError`].

pub mod builtins;
pub mod eval;
mod render;
pub mod value;

pub use render::{Comparison, Hit, Image, RenderError, render, sample_hit};
