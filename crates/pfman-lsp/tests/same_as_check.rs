//! `pfman check` and the language server report the same diagnostics: for every
//! folder of `fixtures/`, `pfman check FOLDER --message-format json` and a server
//! whose workspace is that folder agree, file by file (every `.pf` shader and
//! every `.rib` scene), on each diagnostic's code, range, severity and message.
//!
//! Both real binaries run. `pfman-lsp` is this package's; `pfman` belongs to
//! pfman-cli, and Cargo gives a test only its own package's binaries
//! (`CARGO_BIN_EXE_*`), so the test asks Cargo to build it (`cargo build -p
//! pfman-cli --bin pfman`, a no-op when it is current, into the same target
//! folder) and takes the path Cargo reports; `PFMAN_BIN` names a binary to use
//! instead.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use common::*;
use serde_json::json;

/// Every `.pf` and `.rib` file under `dir` (as the server loads them).
fn files_under(dir: &Path, out: &mut BTreeSet<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files_under(&p, out);
        } else if p
            .extension()
            .is_some_and(|x| x.eq_ignore_ascii_case("pf") || x.eq_ignore_ascii_case("rib"))
        {
            out.insert(p);
        }
    }
}

/// The diagnostics the server, with `folder` as its workspace, pulls for each
/// of `files` (none opened: their text comes from disk).
fn serve_folder(folder: &Path, files: &BTreeSet<PathBuf>) -> BTreeMap<PathBuf, Vec<Diag>> {
    let mut lsp = Lsp::spawn();
    // UTF-16 positions (no encoding offered), pulled diagnostics, codes linked
    // (so messages do not start with the code)
    let caps = json!({"textDocument": {"diagnostic": {"dynamicRegistration": false},
                                       "publishDiagnostics": {"codeDescriptionSupport": true}}});
    lsp.initialize(caps, Some(folder));
    let mut by_file = BTreeMap::new();
    for path in files {
        let uri = file_uri(path);
        let r = lsp.request(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": uri}}),
        );
        server_diags(&r, &uri, path, &mut by_file);
    }
    assert!(lsp.shutdown().success());
    by_file
}

/// Compares `pfman check FOLDER` with the server on every file of `folder`;
/// returns how many files were compared and how many had diagnostics.
fn compare_folder(pfman: &Path, root: &Path, folder: &Path) -> (usize, usize) {
    let mut files = BTreeSet::new();
    files_under(folder, &mut files);
    if files.is_empty() {
        return (0, 0);
    }
    let cli = check_folder(pfman, root, folder);
    // every file either side names, and every file of the folder
    let mut all = files.clone();
    all.extend(cli.keys().cloned());
    let lsp = serve_folder(folder, &all);
    let mut with_diagnostics = 0;
    for path in &all {
        // the same diagnostics, in any order (a scene's copy of a shader's error
        // comes with the scene on the server)
        let mut want = cli.get(path).cloned().unwrap_or_default();
        let mut got = lsp.get(path).cloned().unwrap_or_default();
        want.sort_by_key(|d| (d.2, d.3, d.0.clone(), d.4.clone()));
        got.sort_by_key(|d| (d.2, d.3, d.0.clone(), d.4.clone()));
        // `pfman check` prints a shader's problem once though a scene binding the
        // shader reports it too; the server publishes each document's own
        got.dedup();
        want.dedup();
        assert_eq!(
            got,
            want,
            "{}: the server (left) and pfman check (right) disagree",
            path.display()
        );
        with_diagnostics += usize::from(!want.is_empty());
    }
    (all.len(), with_diagnostics)
}

#[test]
fn check_and_the_server_agree_on_every_fixture_and_scene() {
    let root = workspace_root();
    let pfman = pfman_bin();
    let mut folders: Vec<PathBuf> = std::fs::read_dir(root.join("fixtures"))
        .expect("fixtures/")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    folders.sort();
    let mut compared = 0;
    let mut with_diagnostics = 0;
    for folder in &folders {
        let (n, d) = compare_folder(&pfman, &root, folder);
        compared += n;
        with_diagnostics += d;
    }
    let mut all = BTreeSet::new();
    files_under(&root.join("fixtures"), &mut all);
    let scenes = all
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "rib"))
        .count();
    // the comparison covered the fixtures: many files, some scenes, and files
    // with diagnostics (the check/ fixtures are broken on purpose)
    assert!(compared >= 50, "{compared} files compared");
    assert!(scenes >= 5, "{scenes} scenes compared");
    assert!(
        with_diagnostics >= 10,
        "{with_diagnostics} files with diagnostics"
    );
}

/// Scenes with mistakes (the fixtures' scenes are all clean): unknown shaders,
/// parameters and values, a syntax error, non-ASCII text before a mistake on
/// its line (UTF-16 columns differ from bytes), a varying primitive variable
/// for a uniform parameter, and a shader of the scene's folder with an error.
#[test]
fn check_and_the_server_agree_on_scenes_with_mistakes() {
    let root = workspace_root();
    let pfman = pfman_bin();
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "same-scenes");
    let dir = dir.canonicalize().expect("scratch folder");
    let head =
        "Format 8 8 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nWorldBegin\n";
    let tail = "  Sphere 1 -1 1 360\nWorldEnd\n";
    let scenes = [
        ("unknown.rib", "  Surface \"shiny\"\n"),
        ("param.rib", "  Surface \"matte\" \"Kx\" [1]\n"),
        ("value.rib", "  Surface \"matte\" \"Kd\" [1 2]\n"),
        ("kind.rib", "  Surface \"distantlight\"\n"),
        ("wide.rib", "  Surface \"é→🎨\" \"Kd\" [0.5]\n"),
        ("syntax.rib", "  Surface \"matte\" \"Kd\" [0.5\n"),
        ("unterminated.rib", "  Surface \"matte\n"),
        (
            "varying.rib",
            "  Surface \"matte\"\n  Polygon \"P\" [0 0 5  1 0 5  0 1 5] \"varying float Kd\" [1 0.5 0.2]\n",
        ),
        ("broken-shader.rib", "  Surface \"broken\"\n"),
    ];
    for (name, body) in scenes {
        std::fs::write(dir.join(name), format!("{head}{body}{tail}")).unwrap();
    }
    std::fs::write(
        dir.join("broken.pf"),
        "// é → 🎨\nsurface broken(float px_rc_ci[3]) {\n    px_rc_ci = {1, 0, nowhere};\n}\n",
    )
    .unwrap();
    let (compared, with_diagnostics) = compare_folder(&pfman, &root, &dir);
    assert_eq!(compared, scenes.len() + 1);
    // every file has a mistake, but the scene binding the broken shader has it
    // in that shader
    assert_eq!(with_diagnostics, scenes.len(), "every file but one");
}
