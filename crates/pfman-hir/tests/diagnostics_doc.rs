//! Every code of `DIAGNOSTIC_CODES` has an entry in `docs/diagnostics.md`, and each
//! entry's example, checked, reports its code.

use std::path::Path;

use pfman_hir::{DIAGNOSTIC_CODES, Database, Program, SourceFile, check};

/// (code, first fenced block after the heading, its info string)
fn entries(doc: &str) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    let mut lines = doc.lines().peekable();
    while let Some(line) = lines.next() {
        let Some(rest) = line.strip_prefix("### ") else {
            continue;
        };
        let code = rest.split(':').next().unwrap_or("").trim().to_string();
        let mut info = String::new();
        let mut block = String::new();
        for l in lines.by_ref() {
            if l.starts_with("### ") || l.starts_with("## ") {
                break;
            }
            if let Some(i) = l.strip_prefix("```") {
                info = i.trim().to_string();
                for b in lines.by_ref() {
                    if b.starts_with("```") {
                        break;
                    }
                    block.push_str(b);
                    block.push('\n');
                }
                break;
            }
        }
        out.push((code, block, info));
    }
    out
}

#[test]
fn every_code_is_documented_and_its_example_reports_it() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/diagnostics.md");
    let doc = std::fs::read_to_string(&path).unwrap_or_default();
    let entries = entries(&doc);
    let mut problems = Vec::new();
    for code in DIAGNOSTIC_CODES {
        let Some((_, example, info)) = entries.iter().find(|(c, _, _)| c == code) else {
            problems.push(format!("{code}: no entry in docs/diagnostics.md"));
            continue;
        };
        if info != "pf" {
            problems.push(format!("{code}: the example is not a `pf` block"));
            continue;
        }
        let db = Database::new();
        let file = SourceFile::new(&db, "example.pf".into(), example.clone());
        let program = Program::new(&db, vec![file]);
        let got: Vec<String> = check(&db, program)
            .into_iter()
            .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
            .collect();
        if !got.iter().any(|c| c == code) {
            problems.push(format!("{code}: the example reports {got:?}"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
