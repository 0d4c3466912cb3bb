//! The `## E07xx` section of `docs/diagnostics.md` documents every code this crate
//! emits, and each `rib` example, parsed as `example.rib`, yields exactly its code.
//! (The CLI's own doc test runs the same examples through `pfman check
//! example.rib` once that command reads scenes.)

use std::path::PathBuf;

use pfman_diag::Files;
use pfman_scene::{DIAGNOSTIC_CODES, parse_scene, parse_scene_file};
use pfman_tests::diagnostics_doc::{self, Entry, Runner};

fn entries() -> Vec<Entry> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/diagnostics.md");
    let text = std::fs::read_to_string(&path).unwrap();
    diagnostics_doc::parse(&text)
        .into_iter()
        // E0700–E0729 are this crate's; E073x are the pipeline's binding codes
        // (pfman-render), checked by the CLI's doc test.
        .filter(|e| e.code.starts_with("E07") && e.code.as_str() < "E0730")
        .collect()
}

#[test]
fn every_code_is_documented_once_and_every_entry_is_a_code() {
    let entries = entries();
    let documented: Vec<&str> = entries.iter().map(|e| e.code.as_str()).collect();
    let mut sorted = documented.clone();
    sorted.dedup();
    assert_eq!(
        sorted, documented,
        "a code has two entries, or they are out of order"
    );
    assert_eq!(
        documented, DIAGNOSTIC_CODES,
        "docs/diagnostics.md's E07xx entries and DIAGNOSTIC_CODES differ"
    );
    for e in &entries {
        assert!(!e.explanation.is_empty(), "{} explains nothing", e.code);
    }
}

#[test]
fn every_rib_example_yields_its_code_and_nothing_else() {
    let mut checked = 0;
    for e in entries() {
        let Some(ex) = &e.example else {
            panic!("{} has no example", e.code)
        };
        match &ex.runner {
            Runner::CheckScene => {
                let mut files = Files::new();
                let id = files.add("example.rib", ex.body.as_str());
                let diags = parse_scene(id, &ex.body).err().unwrap_or_default();
                let codes: Vec<&str> = diags.iter().map(|d| d.code.as_str()).collect();
                assert!(
                    !codes.is_empty() && codes.iter().all(|c| *c == e.code),
                    "{}: the example gives {codes:?}",
                    e.code
                );
                checked += 1;
            }
            Runner::Console => {
                // E0700: a scene file that does not exist.
                assert_eq!(e.code, "E0700", "only E0700 has a console example");
                assert_eq!(ex.commands(), ["pfman check missing.rib"]);
                let dir = std::env::temp_dir()
                    .join(format!("pfman-scene-doc-{}-none", std::process::id()));
                let mut files = Files::new();
                let diags = parse_scene_file(&dir.join("missing.rib"), &mut files).unwrap_err();
                assert_eq!(diags.len(), 1);
                assert_eq!(diags[0].code, "E0700");
                let shown = ex.body.lines().nth(1).unwrap_or("");
                let expected = format!(
                    "error[E0700]: {}",
                    diags[0].message.replace(&format!("{}/", dir.display()), "")
                );
                assert_eq!(shown, expected);
                checked += 1;
            }
            other => panic!("{}: unexpected runner {other:?}", e.code),
        }
    }
    assert_eq!(checked, DIAGNOSTIC_CODES.len());
}
