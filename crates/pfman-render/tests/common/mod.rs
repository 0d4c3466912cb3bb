//! What the pipeline's test files share: scenes from fixtures or text, the
//! preset, a render that must succeed, and shader sets for both renderers.
#![allow(dead_code)] // each test file uses its own part

pub mod crowd;

use std::path::Path;

use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::{RenderOutput, render};
use pfman_scene::{Scene, parse_scene, parse_scene_file};
use pfman_sim::Preset;

pub fn pixelflow() -> Preset {
    Preset::by_name("pixelflow").expect("the pixelflow preset exists")
}

/// A scene of `fixtures/scenes`, with its shader folder.
pub fn fixture(name: &str) -> (Scene, Files) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/scenes")
        .join(name);
    let mut files = Files::new();
    let scene = parse_scene_file(&path, &mut files).expect("fixture scene parses");
    (scene, files)
}

/// A scene from text, named `name` in diagnostics.
pub fn scene_named(name: &str, text: &str) -> (Scene, Files) {
    let mut files = Files::new();
    let id = files.add(name, text);
    let scene = parse_scene(id, text).expect("test scene parses");
    (scene, files)
}

/// The pipeline's frame with the shaders the scene can name; panics on errors.
pub fn pipeline(scene: &Scene, files: &mut Files) -> RenderOutput {
    match render(
        scene,
        &ShaderSources::for_dirs(&scene.shader_dirs()),
        &pixelflow(),
        files,
    ) {
        Ok(f) => f,
        Err(ds) => panic!("render failed: {ds:?}"),
    }
}

/// The reference image with the shaders the scene can name.
pub fn reference(scene: &Scene) -> pfman_ref::Image {
    pfman_ref::render(scene, &ShaderSources::for_dirs(&scene.shader_dirs()))
        .expect("reference renders")
}

/// The extra sources, then the standard shaders (for both renderers).
pub fn shader_set(extra: &[(&str, &str)]) -> ShaderSources {
    let mut s = ShaderSources::new();
    for (path, text) in extra {
        s.add(*path, *text);
    }
    s.add_standard();
    s
}

/// The fixture scenes' own shaders (`fixtures/scenes/shaders`), then the
/// standard ones.
pub fn fixture_shaders() -> ShaderSources {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes/shaders");
    let mut shaders = ShaderSources::new();
    shaders.add_dir(&dir);
    shaders.add_standard();
    shaders
}
