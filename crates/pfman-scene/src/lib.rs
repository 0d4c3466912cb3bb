//! `pfman-scene` owns RenderMan scene files in a RIB subset and the scene model
//! they become: the camera, the transforms, the primitives, the lights, and the
//! shader bindings with their parameter values. It knows nothing of pfman
//! shaders or the simulator: shader names and parameter values stay as written
//! (with their spans), for a later binder to check against the shaders.
//!
//! Entry points:
//! - [`parse_scene`]: text of one file → [`Scene`] or its diagnostics (E07xx).
//! - [`parse_scene_file`]: reads a file into a [`pfman_diag::Files`] store
//!   ([`read_scene_file`]) and parses it, so the diagnostics can be rendered.
//! - [`check_scene_file`]: the diagnostics alone (for `pfman check FILE.rib`).
//! - [`model`]: the scene types; [`math::Matrix`]: transforms.
//! - [`DIAGNOSTIC_CODES`]: every code this crate can emit ([`codes`]).
//!
//! Layers: [`lexer`] (tokens with byte ranges) → `group` (directives and their
//! values) → `interp` (RenderMan's transform and attribute stacks run over the
//! directives). Invariants: nothing panics on any input; every problem is a
//! coded error with a span; the whole file is read (errors do not stop it), so
//! one run reports every problem it can.
//!
//! The format is documented in `docs/scene-format.md`.

pub mod codes;
mod group;
mod interp;
pub mod lexer;
pub mod math;
pub mod model;

use std::path::Path;

use pfman_diag::{Diagnostic, FileId, Files};

pub use codes::DIAGNOSTIC_CODES;
pub use interp::{DIRECTIVES, MAX_PIXEL_SAMPLES, MAX_RESOLUTION};
pub use math::Matrix;
pub use model::*;

/// Parses the text of a scene file. `file` is the id its spans will carry.
/// Diagnostics are sorted by place; any error means no scene.
pub fn parse_scene(file: FileId, text: &str) -> Result<Scene, Vec<Diagnostic>> {
    let (tokens, mut diags) = lexer::lex(text, file);
    let (directives, group_diags) = group::group(&tokens, file);
    diags.extend(group_diags);
    let (scene, run_diags) = interp::run(&directives, file, text.len());
    diags.extend(run_diags);
    if diags.is_empty() {
        Ok(scene)
    } else {
        diags.sort_by_key(Diagnostic::sort_key);
        Err(diags)
    }
}

/// Reads a scene file and adds it to `files` (under the path as given). Bytes
/// that are not UTF-8 are replaced (and reported where they stand, as unexpected
/// characters, when the text is parsed); a file that cannot be read is `E0700`,
/// with no place.
pub fn read_scene_file(path: &Path, files: &mut Files) -> Result<FileId, Box<Diagnostic>> {
    let bytes = std::fs::read(path).map_err(|e| {
        Box::new(
            Diagnostic::error(
                codes::CANNOT_READ,
                format!("cannot read the scene file {}: {e}", path.display()),
            )
            .with_help("check the path and that the file is readable"),
        )
    })?;
    let text = String::from_utf8_lossy(&bytes).into_owned();
    Ok(files.add(path.display().to_string(), text))
}

/// Reads a scene file ([`read_scene_file`]) and parses it; the scene's
/// [`Scene::base_dir`] is the file's folder.
pub fn parse_scene_file(path: &Path, files: &mut Files) -> Result<Scene, Vec<Diagnostic>> {
    let file = read_scene_file(path, files).map_err(|d| vec![*d])?;
    let text = files.text(file).unwrap_or("");
    let mut scene = parse_scene(file, text)?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    scene.base_dir = Some(dir.unwrap_or(Path::new(".")).to_path_buf());
    Ok(scene)
}

/// The diagnostics of a scene file (empty when it parses), for `pfman check`.
pub fn check_scene_file(path: &Path, files: &mut Files) -> Vec<Diagnostic> {
    parse_scene_file(path, files).err().unwrap_or_default()
}
