//! `docs/diagnostics.md` cannot drift: every code `pfman` can emit has an entry,
//! every entry names a real code, and every entry's example, run through the real
//! binary, yields its code.
//!
//! Examples are dispatched by their fenced block's info string: `pf` runs
//! `pfman check example.pf`, `pfs` runs `pfman run example.pfs`, `rib` runs
//! `pfman check example.rib`, `console` runs each
//! `$ ` line with `sh -c` in an empty folder, with this build's `pfman` first on
//! `PATH`; the output lines a console example shows must be among the lines it
//! prints.

use std::collections::BTreeSet;
use std::fs;
use std::path::Path;

use pfman_tests::diagnostics_doc::{self, Entry, Runner};
use pfman_tests::{Run, run, run_shell, scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

fn entries() -> Vec<Entry> {
    let path = workspace_root().join("docs/diagnostics.md");
    let text =
        fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    diagnostics_doc::parse(&text)
}

#[test]
fn every_code_has_exactly_one_entry_and_every_entry_a_real_code() {
    let entries = entries();
    let known: BTreeSet<&str> = pfman_cli::all_diagnostic_codes().into_iter().collect();
    let mut documented = BTreeSet::new();
    let mut problems = Vec::new();
    for e in &entries {
        if !documented.insert(e.code.as_str()) {
            problems.push(format!("line {}: {} has a second entry", e.line, e.code));
        }
        if !known.contains(e.code.as_str()) {
            problems.push(format!(
                "line {}: {} is documented but no crate lists it in DIAGNOSTIC_CODES \
                 (or pfman_cli::all_diagnostic_codes does not include that crate)",
                e.line, e.code
            ));
        }
        if e.explanation.is_empty() {
            problems.push(format!("line {}: {} explains nothing", e.line, e.code));
        }
        if e.example.is_none() {
            problems.push(format!("line {}: {} has no example", e.line, e.code));
        }
    }
    for code in &known {
        if !documented.contains(code) {
            problems.push(format!(
                "{code} can be emitted but docs/diagnostics.md has no entry"
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "docs/diagnostics.md:\n{}",
        problems.join("\n")
    );
    assert!(
        known.len() >= 6,
        "the lists of codes are wired in: {known:?}"
    );
}

/// Runs one entry's example; `Err` says why it does not show its code.
fn run_example(e: &Entry) -> Result<(), String> {
    let Some(ex) = &e.example else {
        return Err("no example".into());
    };
    let dir = scratch_dir(
        Path::new(env!("CARGO_TARGET_TMPDIR")),
        &format!("doc-{}", e.code),
    );
    let runs: Vec<Run> = match &ex.runner {
        Runner::Check => {
            fs::write(dir.join("example.pf"), &ex.body).map_err(|e| e.to_string())?;
            vec![run(pfman(), &["check", "example.pf"], &dir)]
        }
        Runner::Run => {
            fs::write(dir.join("example.pfs"), &ex.body).map_err(|e| e.to_string())?;
            vec![run(pfman(), &["run", "example.pfs"], &dir)]
        }
        Runner::CheckScene => {
            fs::write(dir.join("example.rib"), &ex.body).map_err(|e| e.to_string())?;
            vec![run(pfman(), &["check", "example.rib"], &dir)]
        }
        Runner::Console => {
            let commands = ex.commands();
            if !commands.iter().any(|c| c.starts_with("pfman ")) {
                return Err("a console example must run `$ pfman …`".into());
            }
            let bin_dir = pfman().parent().unwrap_or(Path::new("."));
            commands
                .iter()
                .map(|c| run_shell(c, &dir, bin_dir))
                .collect()
        }
        Runner::Unknown(info) => {
            return Err(format!(
                "unknown info string `{info}` (use pf, pfs, rib or console)"
            ));
        }
    };
    let last = runs.last().ok_or("no command")?;
    let output: String = runs.iter().map(Run::output).collect();
    if output.contains("panicked") {
        return Err(format!("the command panicked:\n{output}"));
    }
    let tag = format!("[{}]", e.code);
    if !output.contains(&tag) {
        return Err(format!("the output does not show {tag}:\n{output}"));
    }
    if ex.runner == Runner::Console {
        // What the document shows a reader is what the command prints.
        let actual: Vec<&str> = output.lines().map(str::trim_end).collect();
        for line in ex.shown_output() {
            if !actual.contains(&line) {
                return Err(format!(
                    "the example shows `{line}`, which the command does not print:\n{output}"
                ));
            }
        }
    }
    if e.code.starts_with('E') && last.status == Some(0) {
        return Err(format!("an error example exited 0:\n{output}"));
    }
    Ok(())
}

#[test]
fn every_example_yields_its_code() {
    let entries = entries();
    assert!(!entries.is_empty(), "docs/diagnostics.md has no entries");
    let failures: Vec<String> = entries
        .iter()
        .filter_map(|e| {
            run_example(e)
                .err()
                .map(|why| format!("docs/diagnostics.md:{}: {}: {why}", e.line, e.code))
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
