//! `pfman check` of the peer benchmark's program (`cargo xtask bench-peers`,
//! `xtask/src/peergen.rs`) at about 12,000 lines: in process (a fresh database,
//! `pfman_ide::diagnostics` as `pfman check` calls it; freeing the database is
//! left out of the timing, as the command line leaves it to the operating
//! system) and as the real binary (process start and exit included).

use std::path::PathBuf;
use std::process::Command;

use criterion::{Criterion, criterion_group, criterion_main};

// the generator's other helpers (and its tests, which `cargo xtask` runs) serve
// `cargo xtask`
#[allow(dead_code, unused_imports)]
#[path = "../../../xtask/src/peergen.rs"]
mod peergen;

fn bench(c: &mut Criterion) {
    let units = peergen::units_for_lines(12_000);
    let text = peergen::program(peergen::Lang::Pfman, units);
    let lines = text.lines().count();
    let dir = std::env::temp_dir().join(format!("pfman-bench-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    let path: PathBuf = dir.join("peers.pf");
    std::fs::write(&path, &text).expect("the program written");

    let mut g = c.benchmark_group("pfman check");
    g.sample_size(10);
    g.bench_function(format!("peer program, {lines} lines, in process"), |b| {
        b.iter_with_large_drop(|| {
            let db = pfman_ide::Database::new();
            let mut registry = pfman_ide::FileRegistry::new();
            let id = registry.files_mut().add("peers.pf", text.clone());
            let file = pfman_ide::SourceFile::new(&db, "peers.pf".into(), text.clone());
            registry.bind(file, id);
            let program = pfman_ide::Program::new(&db, vec![file]);
            let found = pfman_ide::diagnostics(
                &db,
                program,
                file,
                &pfman_ide::Config::default(),
                &mut registry,
            );
            assert!(found.is_empty(), "{found:?}");
            (db, registry)
        })
    });
    let exe = env!("CARGO_BIN_EXE_pfman");
    g.bench_function(format!("peer program, {lines} lines, the binary"), |b| {
        b.iter(|| {
            let out = Command::new(exe)
                .arg("check")
                .arg(&path)
                .output()
                .expect("pfman runs");
            assert!(out.status.success(), "{out:?}");
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
