//! `pfman fmt` through the real binary: it formats in place, `--check` lists what
//! would change, files with syntax errors are reported and left alone; formatting
//! keeps what `pfman check` says of every shader (the standard shaders, the
//! scenes' shaders, every fixture without syntax errors), positions aside; and the
//! shaders of `fixtures/shaders` and `fixtures/scenes` are formatted.

use std::fs;
use std::path::{Path, PathBuf};

use pfman_tests::{Run, run, scratch_dir, workspace_root};
use serde_json::Value;

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

fn scratch(label: &str) -> PathBuf {
    scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label)
}

fn no_panic(r: &Run) {
    assert!(!r.stderr.contains("panicked"), "{r:?}");
}

#[test]
fn the_shaders_and_scenes_are_formatted() {
    let root = workspace_root();
    let r = run(
        pfman(),
        &["fmt", "--check", "fixtures/shaders", "fixtures/scenes"],
        &root,
    );
    no_panic(&r);
    assert_eq!(
        r.status,
        Some(0),
        "run `pfman fmt fixtures/shaders fixtures/scenes`:\n{}",
        r.output()
    );
    assert_eq!(r.stdout, "", "no file to list");
    assert!(
        r.stderr.contains("13 files checked: all formatted"),
        "{}",
        r.stderr
    );
}

#[test]
fn fmt_writes_check_lists_and_broken_files_stay() {
    let dir = scratch("fmt-cli");
    let messy = "surface s(float px_rc_ci[3]){px_rc_ci={1,0,0};}\n";
    let tidy = "surface s(float px_rc_ci[3])\n{\n    px_rc_ci = {1, 0, 0};\n}\n";
    let broken = "surface b(float px_rc_ci[3]) { px_rc_ci = {1, 0, 0} }\n";
    fs::create_dir_all(dir.join("sub")).unwrap();
    fs::write(dir.join("sub/messy.pf"), messy).unwrap();
    fs::write(dir.join("tidy.pf"), tidy).unwrap();
    fs::write(dir.join("broken.pf"), broken).unwrap();

    let r = run(pfman(), &["fmt", "--check", "."], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{}", r.output());
    assert_eq!(
        r.stdout, "./sub/messy.pf\n",
        "only the file that would change"
    );
    assert!(r.stderr.contains("error[E0001]"), "{}", r.stderr);
    assert!(r.stderr.contains("broken.pf:1:"), "{}", r.stderr);
    assert!(
        r.stderr.contains("1 of 3 files is not formatted"),
        "{}",
        r.stderr
    );
    assert_eq!(fs::read_to_string(dir.join("sub/messy.pf")).unwrap(), messy);

    // the clean files alone: --check fails on the messy one, passes on the tidy one
    let r = run(pfman(), &["fmt", "--check", "tidy.pf"], &dir);
    assert_eq!(r.status, Some(0), "{}", r.output());
    let r = run(pfman(), &["fmt", "--check", "sub"], &dir);
    assert_eq!((r.status, r.stdout.as_str()), (Some(1), "sub/messy.pf\n"));

    // formatting writes the messy file, leaves the broken one, exits 1 for it
    let r = run(pfman(), &["fmt", "."], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{}", r.output());
    assert_eq!(fs::read_to_string(dir.join("sub/messy.pf")).unwrap(), tidy);
    assert_eq!(fs::read_to_string(dir.join("broken.pf")).unwrap(), broken);
    assert!(r.stderr.contains("formatted 1 of 3 files"), "{}", r.stderr);

    // JSON: the syntax errors as objects on stdout, the same as `pfman check`'s
    let r = run(
        pfman(),
        &["fmt", "--check", "--message-format", "json", "broken.pf"],
        &dir,
    );
    let c = run(
        pfman(),
        &["check", "--message-format", "json", "broken.pf"],
        &dir,
    );
    assert_eq!(r.status, Some(1));
    assert_eq!(r.stdout, c.stdout);
    fs::remove_file(dir.join("broken.pf")).unwrap();
    let r = run(pfman(), &["fmt", "--check", "."], &dir);
    assert_eq!(r.status, Some(0), "{}", r.output());
}

/// What `pfman check --message-format json` says, without positions: the
/// diagnostics' code, severity, message, labels' messages, notes and help.
fn check_modulo_positions(dir: &Path, rel: &str) -> Vec<Value> {
    let r = run(pfman(), &["check", "--message-format", "json", rel], dir);
    no_panic(&r);
    r.stdout
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}"));
            let o = v.as_object_mut().expect("an object");
            for k in ["start", "end"] {
                o.remove(k);
            }
            if let Some(Value::Array(labels)) = o.get_mut("labels") {
                for l in labels {
                    if let Some(l) = l.as_object_mut() {
                        l.remove("start");
                        l.remove("end");
                    }
                }
            }
            v
        })
        .collect()
}

fn copy_tree(from: &Path, to: &Path) {
    fs::create_dir_all(to).unwrap();
    for entry in fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_tree(&path, &target);
        } else {
            fs::copy(&path, &target).unwrap();
        }
    }
}

fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files_under(&path, ext, out);
        } else if path.extension().is_some_and(|e| e == ext) {
            out.push(path);
        }
    }
}

#[test]
fn formatting_keeps_what_check_says() {
    let dir = scratch("fmt-same-check");
    let (before, after) = (dir.join("before"), dir.join("after"));
    copy_tree(&workspace_root().join("fixtures"), &before.join("fixtures"));
    fs::create_dir_all(before.join("standard")).unwrap();
    for (name, text) in pfman_hir::sources::STANDARD_SHADERS {
        fs::write(before.join("standard").join(name), text).unwrap();
    }
    copy_tree(&before, &after);

    let mut shaders = Vec::new();
    files_under(&after, "pf", &mut shaders);
    shaders.sort();
    let mut scenes = Vec::new();
    files_under(&after.join("fixtures/scenes"), "rib", &mut scenes);
    scenes.sort();
    // every file without syntax errors is formatted; the others are refused
    let mut formatted = Vec::new();
    for path in &shaders {
        let rel = path
            .strip_prefix(&after)
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        let r = run(pfman(), &["fmt", &rel], &after);
        no_panic(&r);
        let text = fs::read_to_string(path).unwrap();
        if pfman_syntax::parse(&text).errors().is_empty() {
            assert_eq!(r.status, Some(0), "{rel}: {}", r.output());
            formatted.push(rel);
        } else {
            assert_eq!(r.status, Some(1), "{rel}: {}", r.output());
            assert_eq!(
                text,
                fs::read_to_string(before.join(&rel)).unwrap(),
                "{rel}"
            );
        }
    }
    assert!(formatted.len() >= 100, "{} formatted", formatted.len());
    let (mut changed, mut compared) = (0, 0);
    let mut wrong = Vec::new();
    let scene_rels = scenes.iter().map(|p| {
        p.strip_prefix(&after)
            .unwrap()
            .to_str()
            .unwrap()
            .to_string()
    });
    for rel in formatted.iter().cloned().chain(scene_rels) {
        if fs::read(before.join(&rel)).unwrap() != fs::read(after.join(&rel)).unwrap() {
            changed += 1;
        }
        let (b, a) = (
            check_modulo_positions(&before, &rel),
            check_modulo_positions(&after, &rel),
        );
        compared += b.len();
        if a != b {
            wrong.push(format!("{rel}:\nbefore {b:#?}\nafter {a:#?}"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // the fixtures of fixtures/check and fixtures/syntax are not laid out this
    // way, so the comparison did compare changed files
    assert!(changed >= 50, "{changed} files changed");
    assert!(compared >= 100, "{compared} diagnostics compared");
}

/// The VS Code end-to-end run (editors/vscode/e2e) checks that Format Document
/// turns its workspace's `ugly.pf` into `expected/ugly.pf`: that is what `pfman
/// fmt` gives, and formatting it again changes nothing.
#[test]
fn the_editor_e2e_expects_what_fmt_gives() {
    let e2e = workspace_root().join("editors/vscode/e2e");
    let dir = scratch("fmt-e2e");
    fs::copy(e2e.join("workspace/ugly.pf"), dir.join("ugly.pf")).unwrap();
    let before = fs::read_to_string(dir.join("ugly.pf")).unwrap();
    let r = run(pfman(), &["fmt", "ugly.pf"], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(0), "{}", r.output());
    let formatted = fs::read_to_string(dir.join("ugly.pf")).unwrap();
    assert_ne!(formatted, before, "ugly.pf is to need formatting");
    let expected = fs::read_to_string(e2e.join("expected/ugly.pf")).unwrap();
    assert_eq!(
        formatted, expected,
        "update editors/vscode/e2e/expected/ugly.pf to what `pfman fmt` gives"
    );
    let r = run(pfman(), &["fmt", "--check", "ugly.pf"], &dir);
    assert_eq!(r.status, Some(0), "{}", r.output());
}
