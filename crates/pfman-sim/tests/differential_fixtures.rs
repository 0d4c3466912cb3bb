//! Every demo stream in `fixtures/sim/*.pfs` runs on the fast executor and on the
//! reference interpreter with the same result: every PE's whole memory and enable
//! flag, and so every pixel of every output channel.

use pfman_diag::FileId;
use pfman_sim::asm::assemble;
use pfman_sim::reference::{RefState, run_on};
use pfman_sim::{Preset, Region, RunOptions};
use std::path::PathBuf;

fn fixtures() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/sim");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "pfs"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn every_fixture_renders_the_same_on_both_machines() {
    let files = fixtures();
    let names: Vec<String> = files
        .iter()
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    for demo in ["triangle", "sphere"] {
        assert!(
            names.iter().any(|n| n == demo),
            "fixtures/sim/{demo}.pfs is missing"
        );
    }
    let preset = Preset::pixelflow();
    for path in files {
        let text = std::fs::read_to_string(&path).expect("fixture is readable");
        let asm = assemble(&text, FileId(0), &preset).unwrap_or_else(|d| {
            panic!(
                "{} does not assemble: {}",
                path.display(),
                d.iter()
                    .map(|d| format!("{} {}", d.code, d.message))
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        });
        let mut region = Region::new(&preset, (0, 0));
        let mut st = RefState::from_region(&region);
        run_on(&asm.stream, &mut st)
            .unwrap_or_else(|e| panic!("{}: reference: {e}", path.display()));
        let report = pfman_sim::run(&asm.stream, &mut region, &RunOptions::default())
            .unwrap_or_else(|e| panic!("{}: fast path: {}", path.display(), e[0]));
        if let Some(d) = st.diff(&region) {
            panic!("{}: {d}", path.display());
        }
        assert_eq!(report.any, st.any, "{}: any", path.display());
        // and, explicitly, every pixel of every output channel
        for (name, fields) in &st.outputs {
            for pe in 0..st.pes() {
                for f in fields {
                    assert_eq!(
                        region.read(pe, *f),
                        st.read(pe, f),
                        "{}: channel {name} at PE {pe}",
                        path.display()
                    );
                }
            }
        }
    }
}
