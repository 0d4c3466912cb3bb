//! Filetests: every `fixtures/codegen/NAME.pf` compiles (function `NAME`) to the
//! stream written in `NAME.pfs` beside it. `PFMAN_BLESS=1` rewrites them.

use std::path::Path;

use pfman_codegen::{ContextLayout, UniformArgs, compile_shader, find_function};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::Preset;

fn emit_text(path: &Path) -> String {
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or_default()
        .to_string();
    let db = Database::new();
    let text = std::fs::read_to_string(path).expect("read fixture");
    let f = SourceFile::new(&db, path.display().to_string(), text);
    let p = Program::new(&db, vec![f]);
    let i = find_function(&db, f, &name).unwrap_or_else(|| panic!("{name}: no function {name}"));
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

fn diff(want: &str, got: &str) -> String {
    let (w, g): (Vec<&str>, Vec<&str>) = (want.lines().collect(), got.lines().collect());
    let mut out = String::new();
    for i in 0..w.len().max(g.len()) {
        match (w.get(i), g.get(i)) {
            (Some(a), Some(b)) if a == b => {}
            (a, b) => {
                out.push_str(&format!(
                    "line {}:\n  - {}\n  + {}\n",
                    i + 1,
                    a.unwrap_or(&""),
                    b.unwrap_or(&"")
                ));
            }
        }
    }
    out
}

#[test]
fn codegen_filetests() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/codegen");
    let bless = std::env::var_os("PFMAN_BLESS").is_some();
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixtures/codegen")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pf"))
        .collect();
    entries.sort();
    assert!(entries.len() >= 5, "the filetests are missing");
    let mut failures = Vec::new();
    for pf in entries {
        let got = emit_text(&pf);
        let expected = pf.with_extension("pfs");
        if bless {
            std::fs::write(&expected, &got).expect("write");
            continue;
        }
        let want = std::fs::read_to_string(&expected).unwrap_or_default();
        if want != got {
            failures.push(format!("{}:\n{}", pf.display(), diff(&want, &got)));
        }
    }
    assert!(
        failures.is_empty(),
        "streams differ (PFMAN_BLESS=1 to accept):\n{}",
        failures.join("\n")
    );
}
