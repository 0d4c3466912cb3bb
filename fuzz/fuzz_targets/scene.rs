//! The RIB parser and scene binding: any text through `pfman_scene::parse_scene`
//! and, when it parses, `pfman_render::check_scene` with the standard shaders
//! (binding, compiling and emitting each shader the scene names, validating
//! every stream; nothing runs). No panic; every diagnostic is coded and lies in
//! its file.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pfman_diag::{Diagnostic, Files};

fn in_bounds(files: &Files, ds: &[Diagnostic]) {
    for d in ds {
        assert!(!d.code.is_empty(), "{d:?}");
        if let Some(s) = &d.primary {
            let len = files.text(s.file).map_or(usize::MAX, str::len);
            assert!(s.range.start <= s.range.end && s.range.end <= len, "{d:?}");
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut files = Files::new();
    let id = files.add("fuzz.rib", text);
    match pfman_scene::parse_scene(id, text) {
        Ok(scene) => {
            // the standard shaders only: a fuzzed scene's folders are not read
            let shaders = pfman_hir::sources::ShaderSources::standard();
            let preset = pfman_sim::Preset::pixelflow();
            let ds = pfman_render::check_scene(&scene, &shaders, &preset, &mut files);
            in_bounds(&files, &ds);
        }
        Err(ds) => {
            assert!(!ds.is_empty(), "a scene refused without a diagnostic");
            in_bounds(&files, &ds);
        }
    }
});
