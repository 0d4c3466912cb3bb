//! Two user shader files that define the same shading function: E0735 in `check
//! scene.rib` and `simulate`, naming both files; one E0307 in a folder check; a
//! user file that shadows a standard shader binds, with note N0736.

use std::fs;
use std::path::{Path, PathBuf};

use pfman_tests::{run, scratch_dir};
use serde_json::Value;

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

const SCENE: &str =
    "Format 16 16 1\nTranslate 0 0 5\nWorldBegin\nSurface \"glow\"\nSphere 1 -1 1 360\nWorldEnd\n";

/// A scene naming `glow`, with two shader files that both define it: `first.pf`,
/// whose copy does not check, and `second.pf`, whose copy does.
fn two_copies(label: &str) -> PathBuf {
    let dir = scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label);
    fs::write(
        dir.join("first.pf"),
        "surface glow(float px_rc_ci[3]) { px_rc_ci = {1, 1, 0} }\n",
    )
    .unwrap();
    fs::write(
        dir.join("second.pf"),
        "surface glow(float px_rc_ci[3]) { px_rc_ci = {0, 1, 1}; }\n",
    )
    .unwrap();
    fs::write(dir.join("scene.rib"), SCENE).unwrap();
    dir
}

fn json(stdout: &str) -> Vec<Value> {
    stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn check_scene_names_both_files() {
    for (label, broken_first) in [("dup-broken-first", true), ("dup-broken-last", false)] {
        let dir = two_copies(label);
        if !broken_first {
            // the broken copy sorts last: once "no problems found"
            fs::rename(dir.join("first.pf"), dir.join("third.pf")).unwrap();
        }
        let r = run(
            pfman(),
            &["check", "scene.rib", "--message-format", "json"],
            &dir,
        );
        assert_eq!(r.status, Some(1), "{r:?}");
        let ds = json(&r.stdout);
        assert_eq!(ds.len(), 1, "one error, not the broken copy's: {r:?}");
        let d = &ds[0];
        assert_eq!(d["code"], "E0735", "{d}");
        assert!(d["file"].as_str().unwrap().ends_with("scene.rib"), "{d}");
        assert_eq!(d["start"]["line"], 4, "at the name in the scene: {d}");
        let message = d["message"].as_str().unwrap();
        let broken = if broken_first { "first.pf" } else { "third.pf" };
        assert!(
            message.contains(broken) && message.contains("second.pf"),
            "{message}"
        );
        let labelled: Vec<&str> = d["labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l["file"].as_str().unwrap())
            .collect();
        assert_eq!(labelled.len(), 2, "{d}");
        assert!(labelled.iter().any(|f| f.ends_with(broken)), "{labelled:?}");
        assert!(
            labelled.iter().any(|f| f.ends_with("second.pf")),
            "{labelled:?}"
        );
    }
}

#[test]
fn simulate_refuses_to_guess() {
    let dir = two_copies("dup-simulate");
    let r = run(pfman(), &["simulate", "scene.rib"], &dir);
    assert_eq!(r.status, Some(1), "{r:?}");
    assert!(r.stderr.contains("error[E0735]"), "{r:?}");
    assert!(
        r.stderr.contains("first.pf") && r.stderr.contains("second.pf"),
        "{r:?}"
    );
    assert!(!dir.join("scene.png").exists());
    // one copy gone: the other binds and the scene renders
    fs::remove_file(dir.join("first.pf")).unwrap();
    let r = run(pfman(), &["simulate", "scene.rib"], &dir);
    assert_eq!(r.status, Some(0), "{r:?}");
    assert!(!r.stderr.contains("E0735"), "{r:?}");
}

#[test]
fn a_search_path_naming_one_folder_twice_is_no_conflict() {
    let dir = two_copies("dup-searchpath");
    fs::remove_file(dir.join("first.pf")).unwrap();
    fs::write(
        dir.join("scene.rib"),
        format!("Option \"searchpath\" \"shader\" [\".:.\"]\n{SCENE}"),
    )
    .unwrap();
    let r = run(pfman(), &["check", "scene.rib"], &dir);
    assert_eq!(r.status, Some(0), "{r:?}");
}

#[test]
fn a_folder_check_reports_one_error_for_one_problem() {
    let dir = two_copies("dup-folder");
    // the same definition twice: E0306 and E0307 would be one problem twice
    fs::write(
        dir.join("first.pf"),
        "surface glow(float px_rc_ci[3]) { px_rc_ci = {0, 1, 1}; }\n",
    )
    .unwrap();
    fs::remove_file(dir.join("scene.rib")).unwrap();
    let r = run(pfman(), &["check", ".", "--message-format", "json"], &dir);
    assert_eq!(r.status, Some(1), "{r:?}");
    let ds = json(&r.stdout);
    let codes: Vec<&str> = ds.iter().map(|d| d["code"].as_str().unwrap()).collect();
    assert_eq!(codes, ["E0307"], "{r:?}");
    // it names both files
    assert!(
        ds[0]["file"].as_str().unwrap().ends_with("second.pf"),
        "{r:?}"
    );
    assert!(
        ds[0]["labels"][0]["file"]
            .as_str()
            .unwrap()
            .ends_with("first.pf"),
        "{r:?}"
    );
}

#[test]
fn a_user_file_may_shadow_a_standard_shader_with_a_note() {
    let dir = scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "dup-shadow");
    fs::write(
        dir.join("mine.pf"),
        "surface matte(float px_rc_ci[3]) { px_rc_ci = {1, 0, 1}; }\n",
    )
    .unwrap();
    fs::write(dir.join("scene.rib"), SCENE.replace("glow", "matte")).unwrap();
    let r = run(pfman(), &["check", "scene.rib"], &dir);
    assert_eq!(r.status, Some(0), "{r:?}");
    assert!(r.stderr.contains("note[N0736]"), "{r:?}");
    assert!(
        r.stderr.contains("mine.pf") && r.stderr.contains("<builtin>/matte.pf"),
        "{r:?}"
    );
    let r = run(pfman(), &["simulate", "scene.rib"], &dir);
    assert_eq!(r.status, Some(0), "{r:?}");
    assert!(r.stderr.contains("note[N0736]"), "{r:?}");
    // the user's magenta, not the standard matte's grey: the centre pixel
    let f = fs::File::open(dir.join("scene.png")).unwrap();
    let mut reader = png::Decoder::new(std::io::BufReader::new(f))
        .read_info()
        .unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut buf).unwrap();
    let at = (8 * 16 + 8) * 3;
    let c = &buf[at..at + 3];
    assert!(c[0] >= 250 && c[1] <= 5 && c[2] >= 250, "{c:?}");
}
