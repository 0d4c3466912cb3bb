//! The documents tell the truth about the repository: the code map names every
//! crate, the README's commands and map point at things that exist, and CI runs the
//! README's test command.

use std::fs;

use pfman_tests::workspace_root;

fn read(rel: &str) -> String {
    let path = workspace_root().join(rel);
    fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

#[test]
fn the_code_map_has_an_entry_for_every_crate_and_no_stale_ones() {
    let map = read("docs/architecture.md");
    let mut problems = Vec::new();
    let crates = workspace_root().join("crates");
    let mut present = Vec::new();
    for entry in fs::read_dir(&crates).unwrap() {
        let path = entry.unwrap().path();
        if path.join("Cargo.toml").is_file() {
            present.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    assert!(present.len() >= 3, "{present:?}");
    for name in &present {
        let heading = format!("### crates/{name}");
        match map.lines().find(|l| l.starts_with(&heading)) {
            None => problems.push(format!("crates/{name} has no `{heading}` entry")),
            Some(l) if l.contains("(planned)") => {
                problems.push(format!("crates/{name} exists but its entry says planned"))
            }
            Some(_) => {}
        }
    }
    for line in map.lines() {
        if let Some(rest) = line.strip_prefix("### crates/") {
            let name = rest.split_whitespace().next().unwrap_or("");
            let planned = rest.contains("(planned)");
            if !planned && !present.iter().any(|p| p == name) {
                problems.push(format!("`{line}` describes a crate that does not exist"));
            }
        }
    }
    assert!(
        problems.is_empty(),
        "docs/architecture.md:\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_readme_gives_the_two_commands_and_a_true_map() {
    let readme = read("README.md");
    for command in [
        "cargo run --release -p pfman-cli -- simulate --stats",
        "cargo xtask test",
    ] {
        assert!(
            readme.lines().any(|l| l.trim() == command),
            "README.md lacks the line `{command}`"
        );
    }
    // Every path in the map's first column exists.
    let mut rows = 0;
    for line in readme.lines() {
        if let Some(cell) = line.strip_prefix("| `")
            && let Some((path, _)) = cell.split_once('`')
        {
            rows += 1;
            assert!(
                workspace_root().join(path).exists(),
                "README.md maps `{path}`, which does not exist"
            );
        }
    }
    assert!(rows >= 5, "the README's map has {rows} rows");
    for link in [
        "docs/architecture.md",
        "docs/diagnostics.md",
        "LICENSE-MIT",
        "LICENSE-APACHE",
    ] {
        assert!(readme.contains(link), "README.md does not link {link}");
        assert!(workspace_root().join(link).is_file(), "{link} is missing");
    }
}

#[test]
fn ci_runs_the_readme_test_command_and_the_lints() {
    let ci = read(".ci/run");
    assert!(
        ci.starts_with("#!/usr/bin/env bash\n"),
        ".ci/run is a bash script"
    );
    assert!(ci.contains("set -euo pipefail"));
    let commands: Vec<&str> = ci
        .lines()
        .map(str::trim)
        .filter(|l| !l.starts_with('#') && !l.starts_with("echo"))
        .collect();
    for needed in ["cargo fmt --all -- --check", "cargo xtask test"] {
        assert!(
            commands.contains(&needed),
            ".ci/run does not run `{needed}`"
        );
    }
    assert!(
        commands
            .iter()
            .any(|c| c.starts_with("cargo clippy --workspace --all-targets")
                && c.ends_with("-- -D warnings")),
        ".ci/run does not run clippy on every target with -D warnings"
    );
    assert_eq!(
        commands.last(),
        Some(&"cargo xtask test"),
        "cargo's test summary ends the log"
    );
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = fs::metadata(workspace_root().join(".ci/run"))
            .unwrap()
            .permissions()
            .mode();
        assert!(mode & 0o111 != 0, ".ci/run is not executable");
    }
    let alias = read(".cargo/config.toml");
    assert!(
        alias
            .lines()
            .any(|l| l.trim().starts_with("xtask =") && l.contains("--package xtask")),
        ".cargo/config.toml does not define the xtask alias"
    );
}
