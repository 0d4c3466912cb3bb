//! The workspace as a whole, through the real server: diagnostics of files no
//! editor has open (`workspace/diagnostic`, and pushed for files with errors),
//! `$/progress` while the workspace loads, settings changed with
//! `workspace/didChangeConfiguration`, and files changed on disk seen after a
//! `didSave` by a client that cannot watch files.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::{Lsp, file_uri, pull_utf8, push_utf16};
use serde_json::{Value, json};

const MATTE: &str = include_str!("../../../fixtures/shaders/matte.pf");
const BROKEN: &str = "float twice(float x)\n{\n    return x * nothere;\n}\n";

/// A workspace folder with a clean shader and one with an undefined name (E0101).
fn workspace(label: &str) -> PathBuf {
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label);
    std::fs::write(dir.join("matte.pf"), MATTE).unwrap();
    std::fs::write(dir.join("broken.pf"), BROKEN).unwrap();
    dir
}

fn codes(items: &Value) -> Vec<String> {
    items.as_array().map_or(vec![], |a| {
        a.iter()
            .map(|d| d["code"].as_str().unwrap_or("").to_string())
            .collect()
    })
}

/// `workspace/diagnostic`'s items by URI.
fn workspace_pull(lsp: &mut Lsp) -> Vec<(String, Vec<String>)> {
    let r = lsp.request("workspace/diagnostic", json!({"previousResultIds": []}));
    let mut out: Vec<(String, Vec<String>)> = r["items"]
        .as_array()
        .unwrap_or_else(|| panic!("no items: {r}"))
        .iter()
        .map(|i| {
            assert_eq!(i["kind"], "full", "{i}");
            (
                i["uri"].as_str().unwrap_or("").to_string(),
                codes(&i["items"]),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn pulled_workspace_diagnostics_cover_closed_files() {
    let dir = workspace("ws-pull");
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(pull_utf8(), Some(&dir));
    assert_eq!(
        init["capabilities"]["diagnosticProvider"]["workspaceDiagnostics"], true,
        "{init}"
    );
    let (broken, matte) = (
        file_uri(&dir.join("broken.pf")),
        file_uri(&dir.join("matte.pf")),
    );
    assert_eq!(
        workspace_pull(&mut lsp),
        [
            (broken.clone(), vec!["E0101".to_string()]),
            (matte.clone(), vec![])
        ]
    );
    // an open document's text is the editor's, with its version
    lsp.open(&broken, "float twice(float x)\n{\n    return x * 2;\n}\n");
    let r = lsp.request("workspace/diagnostic", json!({"previousResultIds": []}));
    let item = r["items"]
        .as_array()
        .and_then(|a| a.iter().find(|i| i["uri"] == broken.as_str()))
        .unwrap_or_else(|| panic!("no report for {broken}: {r}"));
    assert_eq!(
        (codes(&item["items"]), &item["version"]),
        (vec![], &json!(1)),
        "{r}"
    );
    assert!(lsp.shutdown().success());
}

#[test]
fn closed_files_with_errors_are_pushed_and_disk_changes_seen_on_save() {
    let dir = workspace("ws-push");
    let mut lsp = Lsp::spawn();
    // push_utf16: no file watching, so the server reads the folder again on didSave
    lsp.initialize(push_utf16(), Some(&dir));
    let broken = file_uri(&dir.join("broken.pf"));
    let pushed = lsp
        .notification("textDocument/publishDiagnostics", |p| {
            p["uri"] == broken.as_str() && !codes(&p["diagnostics"]).is_empty()
        })
        .unwrap_or_else(|| panic!("no diagnostics pushed for the closed {broken}"));
    assert_eq!(codes(&pushed["diagnostics"]), ["E0101"], "{pushed}");
    assert!(
        pushed["version"].is_null(),
        "a closed file has no version: {pushed}"
    );
    // the clean file is not published for
    let matte = file_uri(&dir.join("matte.pf"));
    let others = lsp.drain(
        "textDocument/publishDiagnostics",
        Duration::from_millis(300),
    );
    assert!(
        others.iter().all(|p| p["uri"] != matte.as_str()),
        "{others:?}"
    );
    // fixed outside the editor, a new broken file added; the editor saves another file
    std::fs::write(
        dir.join("broken.pf"),
        "float twice(float x) { return 2 * x; }\n",
    )
    .unwrap();
    std::fs::write(dir.join("new.pf"), "float g() { return missing; }\n").unwrap();
    lsp.open(&matte, MATTE);
    lsp.notify(
        "textDocument/didSave",
        json!({"textDocument": {"uri": matte}}),
    );
    let cleared = lsp.notification("textDocument/publishDiagnostics", |p| {
        p["uri"] == broken.as_str() && codes(&p["diagnostics"]).is_empty()
    });
    assert!(
        cleared.is_some(),
        "the fixed file's diagnostics were not cleared"
    );
    let new = file_uri(&dir.join("new.pf"));
    let pushed = lsp
        .notification("textDocument/publishDiagnostics", |p| {
            p["uri"] == new.as_str()
        })
        .unwrap_or_else(|| panic!("nothing pushed for the new {new}"));
    assert_eq!(codes(&pushed["diagnostics"]), ["E0101"], "{pushed}");
    assert!(lsp.shutdown().success());
}

#[test]
fn loading_the_workspace_reports_progress() {
    let dir = workspace("ws-progress");
    let mut lsp = Lsp::spawn();
    let mut caps = pull_utf8();
    caps["window"] = json!({"workDoneProgress": true});
    lsp.initialize(caps, Some(&dir));
    let begin = lsp
        .notification("$/progress", |p| p["value"]["kind"] == "begin")
        .expect("a progress begin");
    assert_eq!(begin["value"]["title"], "Loading the workspace", "{begin}");
    let end = lsp
        .notification("$/progress", |p| {
            p["value"]["kind"] == "end" && p["token"] == begin["token"]
        })
        .expect("a progress end");
    assert_eq!(end["value"]["message"], "2 file(s) loaded", "{end}");
    // without the capability: no progress
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), Some(&dir));
    let progress = lsp.drain("$/progress", Duration::from_millis(300));
    assert!(progress.is_empty(), "{progress:?}");
    assert!(lsp.shutdown().success());
}

#[test]
fn changed_settings_take_effect_without_a_restart() {
    let uri = "file:///virtual/matte.pf";
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(uri, MATTE);
    let pull = |lsp: &mut Lsp| {
        let r = lsp.request(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": uri}}),
        );
        codes(&r["items"])
    };
    assert_eq!(pull(&mut lsp), Vec::<String>::new());
    // pxpl5's 208 bits hold no G-buffer
    lsp.notify(
        "workspace/didChangeConfiguration",
        json!({"settings": {"pfman": {"preset": "pxpl5"}}}),
    );
    assert_eq!(pull(&mut lsp), ["E0601"]);
    // with more memory, as `--set mem_bits=4096` gives it
    lsp.notify(
        "workspace/didChangeConfiguration",
        json!({"settings": {"pfman": {"preset": "pxpl5", "set": ["mem_bits=4096"]}}}),
    );
    assert_eq!(pull(&mut lsp), Vec::<String>::new());
    // a bad setting is said, and the default machine used
    lsp.notify(
        "workspace/didChangeConfiguration",
        json!({"settings": {"pfman": {"preset": "cray"}}}),
    );
    let shown = lsp
        .notification("window/showMessage", |p| {
            p["message"].as_str().is_some_and(|m| m.contains("cray"))
        })
        .expect("a warning about the preset");
    assert_eq!(shown["type"], 2, "{shown}");
    assert_eq!(pull(&mut lsp), Vec::<String>::new());
    assert!(lsp.shutdown().success());
}

/// The initialization options the VS Code extension sends (`preset`, a `file:`
/// `docsUrl` of its bundled docs, `maxError`) are taken without a warning, and a
/// `maxError` that is no error bound is said (at start and when changed), the
/// default kept.
#[test]
fn the_extension_s_initialization_options_are_taken_and_a_bad_max_error_is_said() {
    let uri = "file:///virtual/broken.pf";
    let init = |lsp: &mut Lsp, options: Value| {
        lsp.request(
            "initialize",
            json!({"processId": null, "rootUri": null, "capabilities": pull_utf8(),
                   "initializationOptions": options}),
        );
        lsp.notify("initialized", json!({}));
    };
    let pull = |lsp: &mut Lsp| {
        let r = lsp.request(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": uri}}),
        );
        r["items"].clone()
    };
    let mut lsp = Lsp::spawn();
    init(
        &mut lsp,
        json!({"preset": "pixelflow", "docsUrl": "file:///opt/ext/docs", "maxError": 0.001}),
    );
    lsp.open(uri, BROKEN);
    let items = pull(&mut lsp);
    assert_eq!(codes(&items), ["E0101"], "{items}");
    assert_eq!(
        items[0]["codeDescription"]["href"],
        "file:///opt/ext/docs/diagnostics.md#e0101-cannot-find-a-name",
        "{items}"
    );
    // a bound given as a whole number, and none (null: the default), are fine too
    for max in [json!(1), Value::Null] {
        lsp.notify(
            "workspace/didChangeConfiguration",
            json!({"settings": {"pfman": {"maxError": max}}}),
        );
        assert_eq!(codes(&pull(&mut lsp)), ["E0101"]);
    }
    let shown = lsp.drain("window/showMessage", Duration::from_millis(300));
    assert!(shown.is_empty(), "no warning for good options: {shown:?}");
    // not a positive number: said, and checking goes on
    lsp.notify(
        "workspace/didChangeConfiguration",
        json!({"settings": {"pfman": {"maxError": "tiny"}}}),
    );
    let shown = lsp
        .notification("window/showMessage", |p| {
            p["message"]
                .as_str()
                .is_some_and(|m| m.contains("maxError") && m.contains("\"tiny\""))
        })
        .expect("a warning about maxError");
    assert_eq!(shown["type"], 2, "{shown}");
    assert!(
        shown["message"]
            .as_str()
            .is_some_and(|m| m.contains("didChangeConfiguration") && m.contains("positive")),
        "{shown}"
    );
    assert_eq!(codes(&pull(&mut lsp)), ["E0101"]);
    assert!(lsp.shutdown().success());

    let mut lsp = Lsp::spawn();
    init(&mut lsp, json!({"maxError": -0.5}));
    let shown = lsp
        .notification("window/showMessage", |p| {
            p["message"]
                .as_str()
                .is_some_and(|m| m.contains("maxError"))
        })
        .expect("a warning about maxError");
    assert!(
        shown["message"]
            .as_str()
            .is_some_and(|m| m.contains("initializationOptions") && m.contains("-0.5")),
        "{shown}"
    );
    lsp.open(uri, BROKEN);
    let items = pull(&mut lsp);
    assert_eq!(codes(&items), ["E0101"], "{items}");
    // no docsUrl: no link
    assert!(items[0].get("codeDescription").is_none(), "{items}");
    assert!(lsp.shutdown().success());
}
