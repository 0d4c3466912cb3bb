//! End-to-end tests of `pfman check`: the real binary, run as a user runs it.
//!
//! They live in this package (not in `tests/`) so that Cargo builds the binary first
//! and names it in `CARGO_BIN_EXE_pfman`; see `pfman_tests`'s crate doc.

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

fn check(args: &[&str], cwd: &Path) -> Run {
    let mut all = vec!["check"];
    all.extend_from_slice(args);
    run(pfman(), &all, cwd)
}

/// A shader with one missing `;`, after a comment with non-ASCII characters on the
/// same line as the error, so columns (characters) and offsets (bytes) differ.
const BROKEN: &str = "surface s(float px_rc_ci[3])\n{\n    px_rc_ci = {1, 0, 0} /* é → 🙂 */ }\n";

fn no_panic(r: &Run) {
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("RUST_BACKTRACE"),
        "{r:?}"
    );
}

fn json_lines(r: &Run) -> Vec<Value> {
    r.stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l:?}\n{r:?}")))
        .collect()
}

#[test]
fn the_standard_shaders_check_clean() {
    let r = check(&["fixtures/shaders/"], &workspace_root());
    assert_eq!(r.status, Some(0), "{r:?}");
    assert_eq!(r.stdout, "");
    assert_eq!(r.stderr, "checked 8 files: no problems found\n");
}

#[test]
fn the_readme_main_command_renders_the_demo() {
    let readme = fs::read_to_string(workspace_root().join("README.md")).unwrap();
    let prefix = "cargo run --release -p pfman-cli -- ";
    let line = readme
        .lines()
        .find_map(|l| l.trim().trim_matches('`').strip_prefix(prefix))
        .unwrap_or_else(|| panic!("README.md has no `{prefix}…` command"));
    let args: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(args.first(), Some(&"simulate"), "{line}");
    // run where the image may be written, not in the checkout
    let dir = scratch("readme-main");
    let r = run(pfman(), &args, &dir);
    assert_eq!(r.status, Some(0), "README's main command failed: {r:?}");
    assert!(dir.join("pfman.png").is_file(), "{r:?}");
    assert!(r.stdout.contains("simulated frame time"), "{}", r.stdout);
}

#[test]
fn a_syntax_error_is_shown_with_code_place_caret_and_help() {
    let dir = scratch("human");
    fs::write(dir.join("broken.pf"), BROKEN).unwrap();
    let r = check(&["broken.pf", "--color", "never"], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{r:?}");
    assert_eq!(r.stdout, "");
    let err = &r.stderr;
    assert!(err.starts_with("error[E00"), "{err}");
    assert!(err.contains("┌─ broken.pf:3:"), "{err}");
    assert!(
        err.lines()
            .any(|l| l.trim_start().starts_with('│') && l.contains('^')),
        "{err}"
    );
    assert!(
        err.contains("px_rc_ci = {1, 0, 0}"),
        "the source line is shown: {err}"
    );
    assert!(!err.contains('\u{1b}'), "--color never: {err}");
    assert!(err.trim_end().ends_with("; 1 file checked"), "{err}");
    assert!(err.contains("error: found 1 error;"), "{err}");
}

#[test]
fn json_lines_have_the_documented_shape_and_true_positions() {
    let dir = scratch("json");
    fs::write(dir.join("broken.pf"), BROKEN).unwrap();
    let r = check(&["--message-format", "json", "broken.pf"], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{r:?}");
    assert_eq!(r.stderr, "", "no summary in JSON mode");
    let lines = json_lines(&r);
    assert_eq!(lines.len(), 1, "{r:?}");
    let d = &lines[0];
    for field in [
        "file", "severity", "code", "message", "start", "end", "labels", "help",
    ] {
        assert!(d.get(field).is_some(), "missing {field}: {d}");
    }
    assert_eq!(d["file"], "broken.pf");
    assert_eq!(d["severity"], "error");
    assert!(
        d["code"].as_str().is_some_and(|c| c.starts_with("E00")),
        "{d}"
    );
    assert!(d["message"].as_str().is_some_and(|m| !m.is_empty()), "{d}");
    assert!(d["labels"].is_array(), "{d}");
    // line and column (characters, 1-based) agree with the byte offset.
    for end in ["start", "end"] {
        let p = &d[end];
        let offset = p["offset"].as_u64().unwrap() as usize;
        let before = &BROKEN[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().unwrap().chars().count() + 1;
        assert_eq!(p["line"].as_u64(), Some(line as u64), "{d}");
        assert_eq!(p["column"].as_u64(), Some(column as u64), "{d}");
    }
    assert_eq!(d["start"]["line"], 3, "{d}");
}

/// [`BROKEN`] with its shader named `name` (shaders cannot share a name, even in
/// different files).
fn broken(name: &str) -> String {
    BROKEN.replacen("surface s(", &format!("surface {name}("), 1)
}

#[test]
fn diagnostics_are_sorted_across_files() {
    let dir = scratch("sorted");
    fs::create_dir_all(dir.join("sub")).unwrap();
    fs::write(dir.join("sub/b.pf"), broken("b")).unwrap();
    fs::write(
        dir.join("a.pf"),
        format!("{}{}", broken("a1"), broken("a2")),
    )
    .unwrap();
    fs::write(dir.join("ok.pf"), "surface ok() {}\n").unwrap();
    let r = check(&["--message-format=json", "sub", "."], &dir);
    assert_eq!(r.status, Some(1), "{r:?}");
    let diags = json_lines(&r);
    let places: Vec<(String, u64)> = diags
        .iter()
        .map(|d| {
            (
                d["file"].as_str().unwrap().to_owned(),
                d["start"]["offset"].as_u64().unwrap(),
            )
        })
        .collect();
    let mut sorted = places.clone();
    sorted.sort();
    assert_eq!(places, sorted);
    // One syntax error per broken shader; `sub/b.pf` is named twice (directly and
    // through `.`) but read and reported once.
    let syntax_in = |file: &str| {
        diags
            .iter()
            .filter(|d| d["file"].as_str().is_some_and(|f| f.ends_with(file)))
            .filter(|d| d["code"].as_str().is_some_and(|c| c.starts_with("E00")))
            .count()
    };
    assert_eq!((syntax_in("a.pf"), syntax_in("b.pf")), (2, 1), "{places:?}");
    assert_eq!(syntax_in("ok.pf"), 0);
}

#[test]
fn file_problems_are_coded_and_exit_2() {
    let dir = scratch("files");
    fs::create_dir_all(dir.join("empty")).unwrap();
    fs::write(dir.join("notes.txt"), "").unwrap();
    fs::write(dir.join("latin1.pf"), b"// caf\xe9\nsurface s() {}\n").unwrap();
    let cases: &[(&str, &str)] = &[
        ("missing.pf", "E0902"),
        ("empty", "E0905"),
        ("notes.txt", "E0906"),
        ("latin1.pf", "E0904"),
    ];
    for (path, code) in cases {
        let r = check(&[path], &dir);
        no_panic(&r);
        assert_eq!(r.status, Some(2), "{path}: {r:?}");
        assert!(
            r.stderr.starts_with(&format!("error[{code}]")),
            "{path}: {r:?}"
        );
        assert!(r.stderr.contains(path), "the message names the path: {r:?}");
        let r = check(&["--message-format", "json", path], &dir);
        assert_eq!(r.status, Some(2), "{path}: {r:?}");
        let lines = json_lines(&r);
        assert_eq!(lines.len(), 1, "{r:?}");
        assert_eq!(lines[0]["code"], *code);
    }
    // The non-UTF-8 file's diagnostic points at the bad byte.
    let r = check(&["latin1.pf"], &dir);
    assert!(r.stderr.contains("latin1.pf:1:7"), "{r:?}");
    // An I/O problem does not stop the other files from being checked.
    fs::write(dir.join("broken.pf"), BROKEN).unwrap();
    let r = check(&["--message-format=json", "missing.pf", "broken.pf"], &dir);
    assert_eq!(r.status, Some(2), "{r:?}");
    let codes: Vec<String> = json_lines(&r)
        .iter()
        .map(|d| d["code"].as_str().unwrap().to_owned())
        .collect();
    assert_eq!(codes[0], "E0902");
    assert!(
        codes[1..].iter().all(|c| c.starts_with("E00")) && codes.len() >= 2,
        "{codes:?}"
    );
}

#[test]
fn usage_errors_are_e0901_and_exit_2() {
    let root = workspace_root();
    for args in [
        &["check", "--frobnicate", "x.pf"][..],
        &["check"][..],
        &[][..],
        &["frobnicate"][..],
        &["check", "--message-format", "yaml", "x.pf"][..],
    ] {
        let r = run(pfman(), args, &root);
        no_panic(&r);
        assert_eq!(r.status, Some(2), "{args:?}: {r:?}");
        assert!(r.stderr.starts_with("error[E0901]: "), "{args:?}: {r:?}");
        assert_eq!(r.stdout, "", "{args:?}");
    }
    let r = run(
        pfman(),
        &["check", "--bogus", "--message-format", "json"],
        &root,
    );
    assert_eq!(r.status, Some(2), "{r:?}");
    assert_eq!(json_lines(&r)[0]["code"], "E0901");
}

#[test]
fn help_and_version_exit_0_on_stdout() {
    let root = workspace_root();
    for (args, expect) in [
        (&["--help"][..], "Usage: pfman"),
        (&["check", "--help"][..], "--message-format"),
        (&["--version"][..], env!("CARGO_PKG_VERSION")),
    ] {
        let r = run(pfman(), args, &root);
        assert_eq!(r.status, Some(0), "{args:?}: {r:?}");
        assert!(r.stdout.contains(expect), "{args:?}: {r:?}");
    }
    // check reads scenes too, and its help says so, in the command list and its own
    let r = run(pfman(), &["--help"], &root);
    let line = r
        .stdout
        .lines()
        .find(|l| l.trim_start().starts_with("check"))
        .unwrap_or("");
    assert!(line.contains(".pf") && line.contains(".rib"), "{line}");
    let r = run(pfman(), &["check", "--help"], &root);
    assert!(r.stdout.contains(".rib` scenes"), "{}", r.stdout);
}

#[test]
fn colors_only_when_asked_or_on_a_terminal() {
    let dir = scratch("color");
    fs::write(dir.join("broken.pf"), BROKEN).unwrap();
    let r = check(&["--color", "always", "broken.pf"], &dir);
    assert!(r.stderr.contains('\u{1b}'), "{r:?}");
    // Captured stderr is a pipe, not a terminal: auto means no color.
    let r = check(&["broken.pf"], &dir);
    assert!(!r.stderr.contains('\u{1b}'), "{r:?}");
    let r = check(
        &["--color", "always", "--message-format", "json", "broken.pf"],
        &dir,
    );
    assert!(!r.stdout.contains('\u{1b}'), "JSON never has colors: {r:?}");
}

#[test]
fn the_syntax_corpus_checks_as_its_names_say() {
    // fixtures/syntax: `err-*.pf` hold syntax errors, every other file (the language
    // text's repaired examples `spec-*.pf` included) is valid syntax.
    let root = workspace_root();
    let dir = root.join("fixtures/syntax");
    let mut names: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".pf"))
        .collect();
    names.sort();
    assert!(names.iter().any(|n| n.starts_with("spec-")), "{names:?}");
    assert!(names.iter().any(|n| n.starts_with("err-")), "{names:?}");
    for name in &names {
        let path = format!("fixtures/syntax/{name}");
        let r = check(&["--message-format", "json", &path], &root);
        no_panic(&r);
        let lines = json_lines(&r);
        assert!(
            lines.iter().all(|d| d["file"] == path.as_str()),
            "{name}: {r:?}"
        );
        // Syntax codes only: these files exercise the parser, and semantic
        // diagnostics may join them.
        let syntax: Vec<&Value> = lines
            .iter()
            .filter(|d| d["code"].as_str().is_some_and(|c| c.starts_with("E00")))
            .collect();
        if name.starts_with("err-") {
            assert_eq!(r.status, Some(1), "{name}: {r:?}");
            assert!(!syntax.is_empty(), "{name}: {r:?}");
            // The human rendering shows the same diagnostics.
            let human = check(&[&path], &root);
            let shown = human.stderr.matches("error[E00").count();
            assert_eq!(shown, syntax.len(), "{name}: {human:?}");
        } else {
            assert!(syntax.is_empty(), "{name}: {r:?}");
            assert_ne!(r.status, Some(2), "{name}: {r:?}");
        }
    }
}

#[test]
fn a_reader_that_stops_early_does_not_make_pfman_panic() {
    use std::io::{BufRead, BufReader, Read};
    use std::process::{Command, Stdio};
    let dir = scratch("pipe");
    let many: String = (0..5000)
        .map(|i| format!("float f{i}() {{ x = 1 }}\n"))
        .collect();
    fs::write(dir.join("many.pf"), many).unwrap();
    let mut child = Command::new(pfman())
        .args(["check", "--message-format", "json", "many.pf"])
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    {
        let mut out = BufReader::new(child.stdout.take().unwrap());
        out.read_line(&mut first).unwrap();
        // `out` is dropped here: the pipe closes with most of the output unread.
    }
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(first.starts_with('{'), "{first}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(status.code(), Some(1), "{stderr}");
}

#[test]
fn scenes_are_checked_with_their_e07xx_codes() {
    let r = check(
        &[
            "fixtures/scenes/demo.rib",
            "fixtures/scenes/matte-sphere.rib",
            "fixtures/shaders/",
        ],
        &workspace_root(),
    );
    assert_eq!(r.status, Some(0), "{r:?}");
    assert_eq!(r.stderr, "checked 10 files: no problems found\n");
    let dir = scratch("scene-errors");
    fs::write(dir.join("bad.rib"), "WorldBegin\nSpher 1 -1 1 360\n").unwrap();
    let r = check(&["bad.rib", "--message-format", "json"], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{r:?}");
    let lines = json_lines(&r);
    let found: Vec<(&str, i64, i64)> = lines
        .iter()
        .map(|l| {
            (
                l["code"].as_str().unwrap_or(""),
                l["start"]["line"].as_i64().unwrap_or(0),
                l["start"]["column"].as_i64().unwrap_or(0),
            )
        })
        .collect();
    assert_eq!(found, [("E0709", 1, 1), ("E0706", 2, 1)]);
    let r = check(&["missing.rib"], &dir);
    assert_ne!(r.status, Some(0), "{r:?}");
    assert!(r.stderr.contains("[E0700]"), "{r:?}");
}

#[test]
fn the_preset_decides_whether_shaders_fit_pixel_memory() {
    let root = workspace_root();
    // pixelflow's 2,048 bits per pixel hold every standard shader.
    let r = check(&["--preset", "pixelflow", "fixtures/shaders/"], &root);
    assert_eq!(r.status, Some(0), "{r:?}");
    // pxpl5's 208 bits hold no G-buffer: each shading function is out of memory,
    // and the message says how much it needs and how much there is.
    let r = check(
        &[
            "--preset",
            "pxpl5",
            "--message-format",
            "json",
            "fixtures/shaders/matte.pf",
        ],
        &root,
    );
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{r:?}");
    let lines = json_lines(&r);
    let oom: Vec<&Value> = lines.iter().filter(|d| d["code"] == "E0601").collect();
    assert_eq!(oom.len(), 1, "{r:?}");
    let message = oom[0]["message"].as_str().unwrap_or("");
    assert!(message.contains("208"), "{message}");
    assert_eq!(oom[0]["file"], "fixtures/shaders/matte.pf");
    // An unknown machine is a usage error.
    let r = check(&["--preset", "cray", "fixtures/shaders/"], &root);
    no_panic(&r);
    assert_eq!(r.status, Some(2), "{r:?}");
    assert!(r.stderr.contains("[E0821]"), "{r:?}");
    assert!(r.stderr.contains("pixelflow"), "{r:?}");
}

#[test]
fn the_repaired_tensor_example_checks_clean() {
    // §3.2's contraction, inverse (`1 / a`, `b / a`) and cross product (`u ^ v`).
    let root = workspace_root();
    let path = "fixtures/syntax/spec-3.2-tensor.pf";
    let r = check(&["--message-format", "json", path], &root);
    no_panic(&r);
    assert_eq!(r.status, Some(0), "{r:?}");
    assert!(json_lines(&r).is_empty(), "{r:?}");
}

#[test]
fn checking_a_scene_reports_its_binding_errors_without_rendering() {
    let dir = scratch("scene-binding");
    fs::write(
        dir.join("s.rib"),
        "Format 64 64 1\nWorldBegin\nSurface \"nosuch\"\nSphere 1 -1 1 360\n\
         Surface \"matte\" \"Kq\" [1]\nSphere 1 -1 1 360\nLightSource \"matte\" 1\nWorldEnd\n",
    )
    .unwrap();
    let r = check(&["s.rib", "--message-format", "json"], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{r:?}");
    let codes: Vec<String> = json_lines(&r)
        .iter()
        .map(|d| d["code"].as_str().unwrap_or("").to_string())
        .collect();
    // sorted by position in the scene
    assert_eq!(codes, ["E0730", "E0731", "E0733"], "{r:?}");
    assert!(!dir.join("s.png").exists());
    // a scene that binds is clean, and nothing is written
    fs::write(
        dir.join("ok.rib"),
        "Format 64 64 1\nWorldBegin\nLightSource \"distantlight\" 1\nSurface \"matte\" \"Kd\" [0.5]\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .unwrap();
    let r = check(&["ok.rib"], &dir);
    assert_eq!(r.status, Some(0), "{r:?}");
    assert!(!dir.join("ok.png").exists());
}

#[test]
fn checking_a_folder_checks_its_scenes_too() {
    let dir = scratch("folder-scenes");
    fs::create_dir_all(dir.join("scenes")).unwrap();
    fs::write(
        dir.join("scenes/bad.rib"),
        "WorldBegin\nSurface \"nosuch\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .unwrap();
    fs::write(
        dir.join("scenes/good.rib"),
        "WorldBegin\nSurface \"matte\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .unwrap();
    // a folder of scenes alone
    let r = check(&["scenes", "--message-format", "json"], &dir);
    no_panic(&r);
    assert_eq!(r.status, Some(1), "{r:?}");
    let found: Vec<(String, String)> = json_lines(&r)
        .iter()
        .map(|d| {
            (
                d["code"].as_str().unwrap_or("").to_string(),
                d["file"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect();
    assert_eq!(found.len(), 1, "{r:?}");
    assert_eq!(found[0].0, "E0730");
    assert!(found[0].1.ends_with("bad.rib"), "{r:?}");
    // shaders and scenes side by side: both checked
    fs::write(dir.join("scenes/ok.pf"), "float one() { return 1; }\n").unwrap();
    let r = check(&["scenes"], &dir);
    assert_eq!(r.status, Some(1), "{r:?}");
    assert!(r.stderr.contains("3 files checked"), "{}", r.stderr);
}
