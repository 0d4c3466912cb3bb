//! Snapshot tests over `fixtures/syntax/*.pf`: the tree dump (and errors) of each
//! file. Files named `spec-*.pf` (repaired examples of the language text) and the
//! construct files must parse without errors; `err-*.pf` must report at least one.
//! Every file must round-trip byte for byte.

use std::path::PathBuf;

fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/syntax")
}

fn fixture_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(fixtures_dir())
        .expect("fixtures/syntax exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pf"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_fixture_snapshot() {
    let files = fixture_files();
    assert!(
        files.len() >= 20,
        "expected the fixture corpus, found {}",
        files.len()
    );
    for path in files {
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("utf-8 file name")
            .to_string();
        let text = std::fs::read_to_string(&path).expect("readable fixture");
        let parse = pfman_syntax::parse(&text);
        assert_eq!(
            parse.syntax().text().to_string(),
            text,
            "{name}: not lossless"
        );
        if name.starts_with("err-") {
            assert!(
                !parse.errors().is_empty(),
                "{name}: expected errors, got none"
            );
        } else {
            assert!(
                parse.errors().is_empty(),
                "{name}: expected no errors, got {:#?}",
                parse.errors()
            );
        }
        insta::with_settings!({ snapshot_suffix => name.clone(), prepend_module_to_snapshot => false, omit_expression => true }, {
            insta::assert_snapshot!("tree", parse.debug_dump());
        });
    }
}

#[test]
fn error_fixtures_cover_every_code() {
    let mut seen = std::collections::BTreeSet::new();
    for path in fixture_files() {
        let text = std::fs::read_to_string(&path).expect("readable fixture");
        for e in pfman_syntax::parse(&text).errors() {
            seen.insert(e.code);
        }
    }
    let missing: Vec<_> = pfman_syntax::DIAGNOSTIC_CODES
        .iter()
        .filter(|c| !seen.contains(*c))
        .collect();
    assert!(missing.is_empty(), "codes no fixture produces: {missing:?}");
    let unknown: Vec<_> = seen
        .iter()
        .filter(|c| !pfman_syntax::DIAGNOSTIC_CODES.contains(c))
        .collect();
    assert!(
        unknown.is_empty(),
        "codes missing from DIAGNOSTIC_CODES: {unknown:?}"
    );
}

#[test]
fn fixtures_use_every_node_kind() {
    use pfman_syntax::SyntaxKind;
    let mut seen = std::collections::BTreeSet::new();
    for path in fixture_files() {
        let text = std::fs::read_to_string(&path).expect("readable fixture");
        for node in pfman_syntax::parse(&text)
            .syntax()
            .descendants_with_tokens()
        {
            seen.insert(node.kind());
        }
    }
    // Every node kind and every token kind except the parser-only EOF.
    let mut missing = Vec::new();
    for raw in 0..(SyntaxKind::ERROR as u16 + 1) {
        let kind =
            <pfman_syntax::PfLanguage as rowan::Language>::kind_from_raw(rowan::SyntaxKind(raw));
        if kind != SyntaxKind::EOF && !seen.contains(&kind) {
            missing.push(kind);
        }
    }
    assert!(missing.is_empty(), "no fixture has {missing:?}");
}
