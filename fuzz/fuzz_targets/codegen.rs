//! Codegen and simulation of checked shaders: a shader that checks clean has
//! each of its shading functions compiled, emitted with its default parameters
//! over the standard context layout, and run on a small region of the
//! simulator. No panic; every emitted stream passes the validator (codegen's
//! invariant); a shader with errors is refused by `compile_shader` with
//! diagnostics, never compiled.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pfman_codegen::{ContextLayout, UniformArgs, compile_shader};
use pfman_hir::{Database, Program, SourceFile, check};
use pfman_sim::{Preset, Region, RunOptions};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let db = Database::new();
    let file = SourceFile::new(&db, "fuzz.pf".into(), text.to_string());
    let program = Program::new(&db, vec![file]);
    let has_errors = check(&db, program)
        .iter()
        .flat_map(|(_, ds)| ds.iter())
        .any(|d| d.severity == pfman_diag::Severity::Error);
    let mut preset = Preset::pixelflow();
    preset.cols = 4;
    preset.rows = 2;
    let layout = ContextLayout::standard();
    for (_, _, loc) in pfman_hir::queries::shading_functions(&db, program) {
        match compile_shader(&db, program, loc.file, loc.index) {
            Ok(unit) => {
                assert!(!has_errors, "a shader with errors compiled");
                // E06xx (memory, host loops) is a diagnostic, not a failure
                if let Ok(e) = unit.emit(&UniformArgs::new(), &layout, &preset) {
                    if let Err(errs) = pfman_sim::validate(&e.stream, &preset) {
                        panic!("an emitted stream is invalid: {errs:?}");
                    }
                    let mut region = Region::new(&preset, (0, 0));
                    pfman_sim::run(&e.stream, &mut region, &RunOptions::default())
                        .expect("a validated stream runs");
                }
            }
            Err(ds) => assert!(!ds.is_empty(), "refused without a diagnostic"),
        }
    }
});
