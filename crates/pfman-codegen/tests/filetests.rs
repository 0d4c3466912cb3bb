//! Filetests: every `fixtures/codegen/NAME.pf` compiles (function `NAME`, default
//! parameter values, the standard G-buffer layout, the `pixelflow` preset) to the
//! stream in the insta snapshot `tests/snapshots/stream@NAME.snap`, in the `.pfs`
//! text form of `pfman run` after a first comment line with the instruction count
//! and peak pixel memory.
//!
//! These are change detectors, not a proof that the streams are right: each
//! snapshot is what this same code emitted once, reviewed by hand. A change in
//! emission shows as a snapshot diff; review it (`cargo insta review`, or
//! `INSTA_UPDATE=always` and `git diff`) and commit it only if it is intended.
//! What the streams compute is checked by `every_filetest_stream_computes_its_values`
//! in `tests/exec.rs`, which runs every fixture here on the simulator.

use std::path::{Path, PathBuf};

use pfman_codegen::{ContextLayout, UniformArgs, compile_shader, find_function};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::Preset;

fn emit_text(path: &Path, name: &str) -> String {
    let db = Database::new();
    let text = std::fs::read_to_string(path).expect("read fixture");
    let f = SourceFile::new(&db, path.display().to_string(), text);
    let p = Program::new(&db, vec![f]);
    let i = find_function(&db, f, name).unwrap_or_else(|| panic!("{name}: no function {name}"));
    let u = compile_shader(&db, p, f, i).unwrap_or_else(|d| {
        panic!(
            "{name}: {:?}",
            d.iter().map(|x| &x.message).collect::<Vec<_>>()
        )
    });
    let preset = Preset::pixelflow();
    let e = u
        .emit(&UniformArgs::new(), &ContextLayout::standard(), &preset)
        .unwrap_or_else(|d| panic!("{name}: {}", d.message));
    pfman_sim::validate(&e.stream, &preset).expect("a valid stream");
    format!(
        "; {} instructions, peak pixel memory {} bits\n{}",
        e.stats.instructions,
        e.stats.peak_bits,
        pfman_sim::asm::print_stream(&e.stream)
    )
}

fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/codegen");
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixtures/codegen")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pf"))
        .collect();
    entries.sort();
    entries
}

#[test]
fn codegen_filetests() {
    let entries = fixtures();
    assert!(entries.len() >= 5, "the filetests are missing");
    for pf in entries {
        let name = pf
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("utf-8 file name")
            .to_string();
        let got = emit_text(&pf, &name);
        insta::with_settings!({
            snapshot_suffix => name.clone(),
            prepend_module_to_snapshot => false,
            omit_expression => true,
            input_file => &pf,
        }, {
            insta::assert_snapshot!("stream", got);
        });
    }
}

/// Every snapshot belongs to a fixture (a deleted or renamed fixture leaves none
/// behind).
#[test]
fn every_snapshot_has_its_fixture() {
    let names: Vec<String> = fixtures()
        .iter()
        .filter_map(|p| p.file_stem().and_then(|s| s.to_str()).map(String::from))
        .collect();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let stale: Vec<String> = std::fs::read_dir(&dir)
        .expect("tests/snapshots")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter_map(|f| {
            let name = f
                .strip_prefix("stream@")?
                .strip_suffix(".snap")?
                .to_string();
            (!names.contains(&name)).then_some(f)
        })
        .collect();
    assert!(stale.is_empty(), "snapshots without a fixture: {stale:?}");
}
