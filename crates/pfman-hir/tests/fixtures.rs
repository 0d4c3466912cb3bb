//! UI fixtures: `fixtures/check/*.pf`, each naming the rules it exercises
//! (`// rule: R-UV-3`) and carrying its expected diagnostics inline, rustc-style:
//!
//! ```text
//!     while (x > 0) { }
//! //         ^^^^^ error[E0203]
//! ```
//!
//! An annotation line is `//` then spaces then carets: the carets mark columns of
//! the nearest line above that is not an annotation, and a diagnostic with that
//! code and severity must start at the first caret. Every diagnostic a fixture
//! produces must be annotated, and every annotation matched. A fixture without
//! annotations is a passing fixture for its rules, one with annotations a failing
//! one; every rule id of `docs/language.md` needs both. The standard shaders of
//! `fixtures/shaders/` and the prelude must check clean.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use pfman_hir::{Database, Db, Program, SourceFile, check};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[derive(Debug, PartialEq, Eq, PartialOrd, Ord, Clone)]
struct Expect {
    line: usize,
    col: usize,
    severity: String,
    code: String,
}

struct Fixture {
    rules: Vec<String>,
    expects: Vec<Expect>,
}

fn parse_fixture(text: &str) -> Fixture {
    let mut rules = Vec::new();
    let mut expects = Vec::new();
    let mut last_code_line = 0usize;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if let Some(r) = t.strip_prefix("// rule:") {
            rules.extend(
                r.split(',')
                    .map(|x| x.trim().to_string())
                    .filter(|x| !x.is_empty()),
            );
            continue;
        }
        if let Some(rest) = line.strip_prefix("//")
            && rest.trim_start().starts_with('^')
        {
            let col = 2 + rest.find('^').unwrap_or(0);
            let after = rest.trim_start().trim_start_matches('^').trim();
            for part in after.split(',') {
                let part = part.trim();
                if let Some((sev, code)) = part.split_once('[') {
                    expects.push(Expect {
                        line: last_code_line,
                        col,
                        severity: sev.trim().to_string(),
                        code: code.trim_end_matches(']').to_string(),
                    });
                }
            }
            continue;
        }
        last_code_line = i;
    }
    Fixture { rules, expects }
}

/// The diagnostics of `text` as (line, column, severity, code), 0-based lines
/// and columns in bytes.
fn actual(text: &str) -> (Vec<Expect>, Vec<String>) {
    let db = Database::new();
    let file = SourceFile::new(&db, "fixture.pf".into(), text.to_string());
    let program = Program::new(&db, vec![file]);
    let mut out = Vec::new();
    let mut rendered = Vec::new();
    for (_, ds) in check(&db, program) {
        for d in ds {
            let start = usize::from(d.range.start());
            let line = text[..start.min(text.len())].matches('\n').count();
            let line_start = text[..start.min(text.len())]
                .rfind('\n')
                .map_or(0, |p| p + 1);
            out.push(Expect {
                line,
                col: start - line_start,
                severity: d.severity.as_str().to_string(),
                code: d.code.clone(),
            });
            rendered.push(format!(
                "{}:{}: {}[{}] {}",
                line + 1,
                start - line_start + 1,
                d.severity,
                d.code,
                d.message
            ));
            // every semantic diagnostic says what to do
            if d.help.is_none() && !d.code.starts_with("E00") {
                rendered.push(format!("  ^ {} has no help line", d.code));
                out.push(Expect {
                    line,
                    col: start - line_start,
                    severity: "missing-help".into(),
                    code: d.code.clone(),
                });
            }
        }
    }
    (out, rendered)
}

fn rule_ids() -> BTreeSet<String> {
    let doc = std::fs::read_to_string(root().join("docs/language.md")).unwrap_or_default();
    let mut ids = BTreeSet::new();
    for line in doc.lines() {
        if let Some(rest) = line.trim_start().strip_prefix("- **")
            && let Some((id, _)) = rest.split_once("**")
            && id.starts_with("R-")
        {
            ids.insert(id.trim_end_matches(':').to_string());
        }
    }
    ids
}

#[test]
fn fixtures_match_their_annotations_and_cover_every_rule() {
    let dir = root().join("fixtures/check");
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    entries.retain(|p| p.extension().is_some_and(|e| e == "pf"));
    entries.sort();
    assert!(entries.len() > 20, "fixtures missing in {}", dir.display());
    let ids = rule_ids();
    assert!(ids.len() > 20, "rule ids missing in docs/language.md");
    let mut passing: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut failing: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut problems = Vec::new();
    for path in &entries {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let fx = parse_fixture(&text);
        if fx.rules.is_empty() {
            problems.push(format!("{name}: names no rule (`// rule: R-…`)"));
        }
        for r in &fx.rules {
            if !ids.contains(r) {
                problems.push(format!("{name}: unknown rule {r}"));
            }
            let slot = if fx.expects.is_empty() {
                &mut passing
            } else {
                &mut failing
            };
            slot.entry(r.clone()).or_default().push(name.clone());
        }
        let (mut got, rendered) = actual(&text);
        let mut want = fx.expects.clone();
        got.sort();
        want.sort();
        if got != want {
            let missing: Vec<_> = want.iter().filter(|w| !got.contains(w)).collect();
            let extra: Vec<_> = got.iter().filter(|g| !want.contains(g)).collect();
            problems.push(format!(
                "{name}: diagnostics differ\n  missing (line, col 0-based): {missing:?}\n  unexpected: {extra:?}\n  all:\n    {}",
                rendered.join("\n    ")
            ));
        }
    }
    for id in &ids {
        if !passing.contains_key(id) {
            problems.push(format!("rule {id} has no passing fixture"));
        }
        if !failing.contains_key(id) {
            problems.push(format!("rule {id} has no failing fixture"));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn standard_shaders_check_clean() {
    let dir = root().join("fixtures/shaders");
    let db = Database::new();
    let mut files = Vec::new();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.retain(|p| p.extension().is_some_and(|e| e == "pf"));
    paths.sort();
    assert_eq!(paths.len(), 8, "the eight standard shaders");
    for p in &paths {
        let text = std::fs::read_to_string(p).unwrap_or_default();
        files.push(SourceFile::new(&db, p.display().to_string(), text));
    }
    let program = Program::new(&db, files);
    let out = check(&db, program);
    let all: Vec<String> = out
        .iter()
        .flat_map(|(f, ds)| {
            let path = f.path(&db).clone();
            ds.iter()
                .map(move |d| format!("{path}: {}[{}] {}", d.severity, d.code, d.message))
        })
        .collect();
    assert!(all.is_empty(), "{}", all.join("\n"));
}

#[test]
fn prelude_checks_clean() {
    let db = Database::new();
    let prelude = db.prelude();
    assert!(prelude.is_some());
    let files: Vec<SourceFile> = prelude.into_iter().collect();
    let program = Program::new(&db, files);
    let out = check(&db, program);
    let all: Vec<String> = out
        .iter()
        .flat_map(|(_, ds)| {
            ds.iter()
                .map(|d| format!("{}[{}] {}", d.severity, d.code, d.message))
        })
        .collect();
    assert!(all.is_empty(), "{}", all.join("\n"));
}
