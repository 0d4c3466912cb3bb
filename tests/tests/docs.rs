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

/// Every backticked path and code item that `docs/architecture.md` names exists:
/// a path (`src/check.rs`, `fixtures/shaders/`) relative to the section's crate or
/// to the repository, an item (`Database`, `parse(text)`, `pfman_hir::queries`,
/// `Parse::syntax()`) defined in some crate's sources.
#[test]
fn the_code_map_names_only_paths_and_items_that_exist() {
    let map = read("docs/architecture.md");
    let root = workspace_root();
    let sources = rust_sources(&root);
    let mut problems = Vec::new();
    let mut checked = (0, 0);
    let mut section_dir = root.clone();
    let mut in_code_block = false;
    for (n, line) in map.lines().enumerate() {
        if line.starts_with("```") {
            in_code_block = !in_code_block;
            continue;
        }
        if in_code_block {
            continue;
        }
        if let Some(rest) = line.strip_prefix("### ") {
            let first = rest.split_whitespace().next().unwrap_or("");
            let dir = root.join(first.trim_end_matches(['/', ',']));
            section_dir = if dir.is_dir() { dir } else { root.clone() };
            continue;
        }
        for token in backticked(line) {
            match classify(token) {
                Named::Path(p) => {
                    checked.0 += 1;
                    let p = p.trim_end_matches('/');
                    let found = [&section_dir, &section_dir.join("src"), &root]
                        .iter()
                        .any(|base| base.join(p).exists());
                    if !found {
                        problems.push(format!("line {}: path `{token}` does not exist", n + 1));
                    }
                }
                Named::Glob(g) => {
                    checked.0 += 1;
                    let found = [&section_dir, &section_dir.join("src"), &root]
                        .iter()
                        .any(|base| glob_matches(base, g));
                    if !found {
                        problems.push(format!("line {}: `{token}` matches no file", n + 1));
                    }
                }
                Named::Item(name) => {
                    checked.1 += 1;
                    if !defines(&sources, name) {
                        problems.push(format!(
                            "line {}: `{token}` names `{name}`, defined nowhere in the sources",
                            n + 1
                        ));
                    }
                }
                Named::Other => {}
            }
        }
    }
    assert!(
        checked.0 >= 20 && checked.1 >= 40,
        "too little checked: {checked:?}"
    );
    assert!(
        problems.is_empty(),
        "docs/architecture.md:\n{}",
        problems.join("\n")
    );
}

/// Whether some file under `base` matches `glob`, a path whose last part holds one `*`.
fn glob_matches(base: &std::path::Path, glob: &str) -> bool {
    let (dir, pattern) = glob.rsplit_once('/').unwrap_or(("", glob));
    let Some((prefix, suffix)) = pattern.split_once('*') else {
        return false;
    };
    if dir.contains('*') || suffix.contains('*') {
        return false;
    }
    let Ok(rd) = fs::read_dir(base.join(dir)) else {
        return false;
    };
    rd.filter_map(|e| e.ok()).any(|e| {
        let name = e.file_name().to_string_lossy().into_owned();
        name.len() >= prefix.len() + suffix.len()
            && name.starts_with(prefix)
            && name.ends_with(suffix)
    })
}

/// The spans between backticks on one line.
fn backticked(line: &str) -> Vec<&str> {
    line.split('`').skip(1).step_by(2).collect()
}

enum Named<'a> {
    Path(&'a str),
    Glob(&'a str),
    Item(&'a str),
    Other,
}

/// Names from other projects that the map may mention as code.
const EXTERNAL: &[&str] = &[
    "Option",
    "Result",
    "Vec",
    "String",
    "Box",
    "ContentModified",
    "CARGO_BIN_EXE_",
    "Cli",
    "try_parse",
    "TextRange",
    "TextSize",
];

fn classify(token: &str) -> Named<'_> {
    let t = token.trim();
    if t.is_empty()
        || t.starts_with(['-', '$', '.', '<', '#', '"', '\''])
        || t.starts_with("E0")
        || t.starts_with("W0")
        || t.starts_with("px_rc_")
        || t.starts_with("cargo ")
        || t.starts_with("npm ")
        || t.starts_with("pfman ")
        || t.contains("://")
    {
        return Named::Other;
    }
    const EXTS: &[&str] = &[
        ".rs", ".md", ".pf", ".rib", ".pfs", ".toml", ".lua", ".el", ".sh", ".ts", ".json",
        ".snap", ".js",
    ];
    if t.contains('*') && !t.contains(' ') && !t.contains("::") && !t.contains('(') {
        // a path with a glob (`fixtures/sim/*.pfs`) is a pattern: some file matches it
        return Named::Glob(t);
    }
    let pathlike = !t.contains(' ')
        && !t.contains("::")
        && !t.contains('(')
        && (t.ends_with('/') || t.contains('/') || EXTS.iter().any(|e| t.ends_with(e)));
    if pathlike {
        return Named::Path(t);
    }
    // an item: `a::b::c`, `f(args)`, `Type`, `Type::method()`, `Type { .. }`
    let head = t.split(['(', ' ', '<', '{', '[']).next().unwrap_or("");
    let last = head.rsplit("::").next().unwrap_or("").trim_end_matches('!');
    let qualified = head.contains("::");
    let called = t[head.len()..].starts_with('(');
    let camel = last.chars().next().is_some_and(|c| c.is_ascii_uppercase())
        && last.chars().nth(1).is_some_and(|c| c.is_ascii_lowercase());
    let ident = !last.is_empty()
        && last.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !last.chars().next().is_some_and(|c| c.is_ascii_digit());
    if !ident || EXTERNAL.iter().any(|e| last.starts_with(e)) {
        return Named::Other;
    }
    if qualified || called || camel {
        Named::Item(last)
    } else {
        Named::Other
    }
}

/// The text of every `.rs` file of the workspace's crates, tests and xtask.
fn rust_sources(root: &std::path::Path) -> String {
    fn walk(dir: &std::path::Path, out: &mut String) {
        let Ok(rd) = fs::read_dir(dir) else { return };
        let mut paths: Vec<_> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.sort();
        for p in paths {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if p.is_dir() && name != "target" && name != "node_modules" {
                walk(&p, out);
            } else if name.ends_with(".rs") {
                out.push_str(&fs::read_to_string(&p).unwrap_or_default());
                out.push('\n');
            }
        }
    }
    let mut out = String::new();
    for d in ["crates", "tests", "xtask"] {
        walk(&root.join(d), &mut out);
    }
    out
}

/// Whether the sources define `name`: an item (`fn`, `struct`, `enum`, `trait`,
/// `type`, `const`, `static`, `mod`, `macro_rules!`), a public field, or an enum
/// variant (a line that starts with the name).
fn defines(sources: &str, name: &str) -> bool {
    let item = |kw: &str| {
        sources
            .match_indices(&format!("{kw} {name}"))
            .any(|(i, m)| {
                let after = sources[i + m.len()..].chars().next();
                let before = sources[..i].chars().next_back();
                !after.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
                    && !before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
            })
    };
    if [
        "fn",
        "struct",
        "enum",
        "trait",
        "type",
        "const",
        "static",
        "mod",
        "macro_rules!",
    ]
    .iter()
    .any(|kw| item(kw))
    {
        return true;
    }
    sources.lines().any(|l| {
        let l = l.trim_start();
        let l = l.strip_prefix("pub ").unwrap_or(l);
        l.strip_prefix(name).is_some_and(|rest| {
            rest.starts_with(':')
                || rest.starts_with(',')
                || rest.starts_with(" {")
                || rest.starts_with('(')
        }) && !l.contains(';')
    })
}
