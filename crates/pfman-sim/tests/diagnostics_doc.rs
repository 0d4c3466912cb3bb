//! `docs/diagnostics.md` lists every `E08xx` code this crate can emit, and each
//! `pfs` example is rejected with its code (the `console` examples are `pfman run`
//! command lines, checked by the CLI's tests).

use pfman_diag::FileId;
use pfman_sim::asm::assemble;
use pfman_sim::{DIAGNOSTIC_CODES, Preset};

#[test]
fn every_code_is_documented_and_every_pfs_example_emits_it() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/diagnostics.md");
    let doc = std::fs::read_to_string(path).expect("docs/diagnostics.md");
    let mut seen = Vec::new();
    let mut sections = doc.split("\n### ").skip(1);
    for s in &mut sections {
        let code = &s[..5];
        // E0820–E0823 sit in the range but are the command line's (pfman-cli),
        // checked by its tests
        if !code.starts_with("E08") || ("E0820"..="E0823").contains(&code) {
            continue;
        }
        seen.push(code.to_string());
        let (info, body) = {
            let start = s.find("```").expect("an example");
            let rest = &s[start + 3..];
            let nl = rest.find('\n').expect("info string");
            let end = rest[nl + 1..].find("```").expect("closed example");
            (&rest[..nl], &rest[nl + 1..nl + 1 + end])
        };
        match info {
            "pfs" => {
                let diags = assemble(body, FileId(0), &Preset::pixelflow())
                    .err()
                    .unwrap_or_else(|| panic!("{code}: example assembles"));
                assert!(
                    diags.iter().any(|d| d.code == code),
                    "{code}: example gives {:?}",
                    diags.iter().map(|d| &d.code).collect::<Vec<_>>()
                );
            }
            "console" => assert!(body.contains("$ pfman run"), "{code}"),
            other => panic!("{code}: example kind {other}"),
        }
    }
    for c in DIAGNOSTIC_CODES {
        assert!(seen.iter().any(|s| s == c), "{c} is not documented");
    }
    assert_eq!(
        seen.len(),
        DIAGNOSTIC_CODES.len(),
        "documented codes: {seen:?}"
    );
}
