//! End to end over stdio: the real `pfman-lsp` binary, driven with JSON-RPC as an
//! editor drives it.

mod common;

use std::time::Duration;

use common::{Lsp, file_uri, pos_of, pull_utf8, push_utf16};
use serde_json::{Value, json};

const SHADER: &str = include_str!("data/shader.pf");
const URI: &str = "file:///virtual/shader.pf";

fn codes(items: &Value) -> Vec<String> {
    items.as_array().map_or(vec![], |a| {
        a.iter()
            .map(|d| d["code"].as_str().unwrap_or("").to_string())
            .collect()
    })
}

fn pull(lsp: &mut Lsp, uri: &str) -> Value {
    let r = lsp.request(
        "textDocument/diagnostic",
        json!({"textDocument": {"uri": uri}}),
    );
    assert_eq!(r["kind"], "full", "{r}");
    r["items"].clone()
}

fn at(uri: &str, (line, character): (u32, u32)) -> Value {
    json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}})
}

#[test]
fn version_and_arguments() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pfman-lsp"))
        .arg("--version")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("pfman-lsp {}", env!("CARGO_PKG_VERSION"))
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_pfman-lsp"))
        .arg("--bogus")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bogus"));
    assert!(out.stdout.is_empty(), "nothing but LSP on stdout");
}

/// initialize → open → diagnostics → edit → fresh diagnostics → hover, definition,
/// completion, signature help → shutdown, with a client that pulls and speaks UTF-8.
#[test]
fn session_pull_utf8() {
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(pull_utf8(), None);
    let caps = &init["capabilities"];
    assert_eq!(caps["positionEncoding"], "utf-8");
    assert!(
        caps["diagnosticProvider"].is_object(),
        "pull offered: {caps}"
    );
    assert_eq!(init["serverInfo"]["name"], "pfman-lsp");
    lsp.open(URI, SHADER);

    let items = pull(&mut lsp, URI);
    assert_eq!(codes(&items), ["E0101"], "{items}");
    let d = &items[0];
    // `nothere` follows a comment with an emoji: columns are bytes in UTF-8
    let (line, col) = pos_of(SHADER, "nothere", 0, false);
    assert_eq!(d["range"]["start"], json!({"line": line, "character": col}));
    assert_eq!(
        d["range"]["end"],
        json!({"line": line, "character": col + 7})
    );
    // no docs URL configured: the code links nowhere (issue 19, bug 8)
    assert!(d.get("codeDescription").is_none(), "{d}");
    assert_eq!(d["severity"], 1);

    // edit: `nothere` → `y`, incrementally
    let end = (line, col + 7);
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": URI, "version": 2}, "contentChanges": [
            {"range": {"start": {"line": line, "character": col}, "end": {"line": end.0, "character": end.1}}, "text": "y"}]}),
    );
    let items = pull(&mut lsp, URI);
    assert_eq!(
        codes(&items),
        Vec::<String>::new(),
        "fresh diagnostics for version 2: {items}"
    );
    let text = SHADER.replacen("nothere", "y", 1);

    // hover on the varying fixed local
    let hover = lsp.request(
        "textDocument/hover",
        at(URI, pos_of(&text, "w = px_rc_s", 0, false)),
    );
    let md = hover["contents"]["value"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    for want in [
        "varying signed fixed<16,8> w",
        "17 bits",
        "step 1/256",
        "exponent 8",
        "range [−256, 255.996]",
    ] {
        assert!(md.contains(want), "hover lacks {want:?}: {md}");
    }
    // hover on a call: the chosen overload, how many were considered
    let hover = lsp.request(
        "textDocument/hover",
        at(URI, pos_of(&text, "gain(px_rc_s", 1, false)),
    );
    let md = hover["contents"]["value"].as_str().unwrap_or_default();
    assert!(
        md.contains("varying float gain(varying float x, uniform float k)"),
        "{md}"
    );
    assert!(md.contains("of 2 candidates considered"), "{md}");

    // definition of the call: the varying overload (px_rc_s is varying)
    let def = lsp.request(
        "textDocument/definition",
        at(URI, pos_of(&text, "gain(px_rc_s", 1, false)),
    );
    let (vline, _) = pos_of(&text, "varying float gain", 0, false);
    assert_eq!(def[0]["uri"], URI);
    assert_eq!(def[0]["range"]["start"]["line"], vline, "{def}");

    // completion in the shader's body
    let (l, _) = pos_of(&text, "px_rc_ci = px_rc_ci", 0, false);
    let comp = lsp.request("textDocument/completion", at(URI, (l, 4)));
    let labels: Vec<&str> = comp
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["label"].as_str())
        .collect();
    for want in ["w", "g", "Kd", "px_rc_s", "gain", "illuminance", "while"] {
        assert!(
            labels.contains(&want),
            "completion lacks {want}: {labels:?}"
        );
    }
    assert!(
        !labels.contains(&"y"),
        "`y` is bad()'s parameter, not in scope here"
    );

    // signature help in the second argument of gain(…)
    let sh = lsp.request(
        "textDocument/signatureHelp",
        at(URI, pos_of(&text, "Kd);", 0, false)),
    );
    assert_eq!(sh["signatures"].as_array().unwrap().len(), 2, "{sh}");
    assert_eq!(sh["activeParameter"], 1);
    let active = sh["activeSignature"].as_u64().unwrap() as usize;
    assert!(
        sh["signatures"][active]["label"]
            .as_str()
            .unwrap()
            .contains("varying float x"),
        "{sh}"
    );

    // pull mode: nothing is ever pushed
    assert!(
        lsp.drain(
            "textDocument/publishDiagnostics",
            Duration::from_millis(300)
        )
        .is_empty()
    );
    let status = lsp.shutdown();
    assert!(status.success(), "{status:?}");
}

/// A client without pull support gets pushed diagnostics, for the latest version,
/// in UTF-16 columns; closing clears them.
#[test]
fn session_push_utf16() {
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(push_utf16(), None);
    assert_eq!(init["capabilities"]["positionEncoding"], "utf-16");
    assert!(
        init["capabilities"]
            .get("diagnosticProvider")
            .is_none_or(Value::is_null)
    );
    lsp.open(URI, SHADER);
    let p = lsp
        .notification("textDocument/publishDiagnostics", |p| p["version"] == 1)
        .expect("pushed for version 1");
    assert_eq!(codes(&p["diagnostics"]), ["E0101"]);
    let (line, col) = pos_of(SHADER, "nothere", 0, true);
    assert_eq!(
        p["diagnostics"][0]["range"]["start"],
        json!({"line": line, "character": col})
    );

    // two quick edits: diagnostics come for version 3 (the text after both)
    for (v, text) in [
        (2, "float f() { return zz; }\n"),
        (3, "float f() { return 1; }\n"),
    ] {
        lsp.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": URI, "version": v}, "contentChanges": [{"text": text}]}),
        );
    }
    let p = lsp
        .notification("textDocument/publishDiagnostics", |p| p["version"] == 3)
        .expect("pushed for version 3");
    assert_eq!(codes(&p["diagnostics"]), Vec::<String>::new());
    let stale = lsp.drain(
        "textDocument/publishDiagnostics",
        Duration::from_millis(300),
    );
    assert!(
        stale.iter().all(|p| p["version"] == 3 || p["version"] == 1),
        "only the latest version: {stale:?}"
    );

    lsp.notify(
        "textDocument/didClose",
        json!({"textDocument": {"uri": URI}}),
    );
    let p = lsp.notification("textDocument/publishDiagnostics", |p| {
        p["uri"] == URI && p.get("version").is_none_or(Value::is_null)
    });
    assert_eq!(p.expect("cleared on close")["diagnostics"], json!([]));
    assert!(lsp.shutdown().success());
}

/// Edits sent in a burst, without waiting, each inserting one character at the
/// end (non-ASCII ones included): the server's text is the one they make.
#[test]
fn burst_of_incremental_edits() {
    for (caps, utf16) in [(push_utf16(), true), (pull_utf8(), false)] {
        let mut lsp = Lsp::spawn();
        lsp.initialize(caps, None);
        lsp.open(URI, "");
        let target = "// é → 🎨\nfloat first(float a) { return a; }\n/* ü🎨 */ float second(float b) { return first(b); }\n";
        let mut built = String::new();
        for (i, c) in target.chars().enumerate() {
            let line = built.matches('\n').count() as u32;
            let last = &built[built.rfind('\n').map_or(0, |i| i + 1)..];
            let col = if utf16 {
                last.encode_utf16().count()
            } else {
                last.len()
            } as u32;
            let pos = json!({"line": line, "character": col});
            lsp.notify(
                "textDocument/didChange",
                json!({"textDocument": {"uri": URI, "version": i + 2},
                       "contentChanges": [{"range": {"start": pos, "end": pos}, "text": c.to_string()}]}),
            );
            built.push(c);
        }
        let syms = lsp.request(
            "textDocument/documentSymbol",
            json!({"textDocument": {"uri": URI}}),
        );
        let names: Vec<&str> = syms
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|s| s["name"].as_str())
            .collect();
        assert_eq!(names, ["first", "second"], "{syms}");
        let (line, col) = pos_of(target, "second", 0, utf16);
        assert_eq!(
            syms[1]["selectionRange"]["start"],
            json!({"line": line, "character": col})
        );
        // the call in `second` resolves to `first`
        let def = lsp.request(
            "textDocument/definition",
            at(URI, pos_of(target, "first(b)", 1, utf16)),
        );
        assert_eq!(
            def[0]["range"]["start"],
            json!({"line": 1, "character": 6}),
            "{def}"
        );
        assert!(lsp.shutdown().success());
    }
}

/// Garbage, unknown methods and cancelled requests do not kill the server; stdin
/// closing ends it cleanly.
#[test]
fn robustness() {
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, SHADER);
    lsp.send_raw(b"Content-Length: 9\r\n\r\n{not json");
    let id = lsp.request_async("pfman/noSuchMethod", json!({}));
    let r = lsp.response(id);
    assert_eq!(r["error"]["code"], -32601, "{r}");
    // a request cancelled right away: answered (result or RequestCancelled), never lost
    let id = lsp.request_async("textDocument/hover", at(URI, (8, 25)));
    lsp.notify("$/cancelRequest", json!({"id": id}));
    let r = lsp.response(id);
    assert!(
        r.get("result").is_some() || r["error"]["code"] == -32800,
        "{r}"
    );
    // a position far outside the text is clamped, not an error
    let r = lsp.request("textDocument/hover", at(URI, (9999, 9999)));
    assert!(r.is_null() || r.is_object());
    // still alive
    let items = pull(&mut lsp, URI);
    assert_eq!(codes(&items), ["E0101"]);
    lsp.close_stdin();
    let status = lsp.wait_exit();
    assert!(status.success(), "{status:?}");
}

/// Goto definition on a built-in opens the prelude (written to a file for it);
/// opening that file does not add a second copy of the built-ins.
#[test]
fn builtin_definition_opens_the_prelude() {
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    let text = "varying float f(varying float x) {\n    return sqrt(x);\n}\n";
    lsp.open(URI, text);
    let def = lsp.request(
        "textDocument/definition",
        at(URI, pos_of(text, "sqrt", 1, false)),
    );
    let uri = def[0]["uri"].as_str().expect("a location").to_string();
    assert!(uri.ends_with("/prelude.pf"), "{def}");
    let path = uri.strip_prefix("file://").unwrap();
    let prelude = std::fs::read_to_string(path).unwrap();
    let line = def[0]["range"]["start"]["line"].as_u64().unwrap() as usize;
    assert!(
        prelude
            .lines()
            .nth(line)
            .unwrap()
            .contains("varying float sqrt(varying float x)"),
        "{def}"
    );
    lsp.open(&uri, &prelude);
    assert_eq!(
        codes(&pull(&mut lsp, URI)),
        Vec::<String>::new(),
        "no duplicate built-ins"
    );
    assert!(lsp.shutdown().success());
}

/// A panic inside one request is caught: that request gets an internal error, the
/// server goes on.
#[test]
fn a_panicking_request_is_caught() {
    let mut lsp = Lsp::spawn_with(&[("PFMAN_LSP_DEBUG_PANIC", "1")]);
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, SHADER);
    let id = lsp.request_async("pfman/debugPanic", json!({}));
    let r = lsp.response(id);
    assert_eq!(r["error"]["code"], -32603, "{r}");
    assert_eq!(codes(&pull(&mut lsp, URI)), ["E0101"]);
    assert!(lsp.shutdown().success());
    // without the variable the method does not exist
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    let id = lsp.request_async("pfman/debugPanic", json!({}));
    assert_eq!(lsp.response(id)["error"]["code"], -32601);
    assert!(lsp.shutdown().success());
}

/// Workspace files on disk are loaded (a prototype's definition in another file
/// is found) and file-watching notifications are honoured.
#[test]
fn workspace_files_and_watching() {
    let dir = pfman_tests::scratch_dir(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        "lsp-workspace",
    );
    let a = dir.join("a.pf");
    let b = dir.join("sub").join("b.pf");
    std::fs::create_dir_all(b.parent().unwrap()).unwrap();
    let a_text = "float helper(float x);\nfloat user(float y) { return helper(y); }\n";
    std::fs::write(&a, a_text).unwrap();
    std::fs::write(&b, "float helper(float x) {\n    return x * 2;\n}\n").unwrap();
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), Some(&dir));
    let a_uri = file_uri(&a);
    lsp.open(&a_uri, a_text);
    let call = pos_of(a_text, "helper(y)", 1, false);
    let def = lsp.request("textDocument/definition", at(&a_uri, call));
    assert_eq!(
        def[0]["uri"],
        file_uri(&b),
        "definition in the other file: {def}"
    );
    let decl = lsp.request("textDocument/declaration", at(&a_uri, call));
    assert_eq!(decl[0]["uri"], a_uri, "declaration: the prototype: {decl}");
    let refs = lsp.request("textDocument/references", json!({"textDocument": {"uri": a_uri},
        "position": {"line": call.0, "character": call.1}, "context": {"includeDeclaration": true}}));
    assert_eq!(
        refs.as_array().unwrap().len(),
        3,
        "prototype, definition, call: {refs}"
    );

    // a pulling client that accepts refreshes is asked to pull again after disk changes
    let refresh = lsp.drain("workspace/diagnostic/refresh", Duration::from_millis(300));
    assert!(
        !refresh.is_empty(),
        "refresh after the workspace was loaded"
    );

    // the definition moves: the watcher's notification makes the server reread it
    std::fs::write(&b, "\n\nfloat helper(float x) { return x; }\n").unwrap();
    lsp.notify(
        "workspace/didChangeWatchedFiles",
        json!({"changes": [{"uri": file_uri(&b), "type": 2}]}),
    );
    let def = lsp.request("textDocument/definition", at(&a_uri, call));
    assert_eq!(def[0]["range"]["start"]["line"], 2, "{def}");
    // deleted: only the prototype is left
    std::fs::remove_file(&b).unwrap();
    lsp.notify(
        "workspace/didChangeWatchedFiles",
        json!({"changes": [{"uri": file_uri(&b), "type": 3}]}),
    );
    let def = lsp.request("textDocument/definition", at(&a_uri, call));
    assert_eq!(def[0]["uri"], a_uri, "{def}");
    assert!(lsp.shutdown().success());
}

/// A read running while a newer edit arrives is cancelled and answered with
/// ContentModified (−32801); `$/cancelRequest` on a running read answers
/// RequestCancelled (−32800). Either way the next answers are right.
#[test]
fn newer_edits_cancel_running_reads() {
    // each function with a doc comment: an edit of a comment changes the item
    // tree (docs are in the signatures), so every body is inferred again and
    // the read after it is slow enough to be overtaken (an edit inside a body
    // re-checks that body alone, too fast to race)
    let mut text = String::new();
    for i in 0..1500 {
        text.push_str(&format!("// doc 1\nvarying float f{i}(varying float x, float k) {{\n    float a = x * k;\n    if (a > 1) {{ a = a - 1; }}\n    return a + sqrt(x) + 1;\n}}\n"));
    }
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, &text);
    pull(&mut lsp, URI);
    let (mut modified, mut answered) = (0, 0);
    let edit = |lsp: &mut Lsp, v: i64| {
        // the edit changes one function's doc, so the next check has work to do
        let line = (v * 37 % 1500) * 6;
        lsp.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": URI, "version": v}, "contentChanges": [
                {"range": {"start": {"line": line, "character": 7}, "end": {"line": line, "character": 8}}, "text": (v % 9 + 1).to_string()}]}),
        );
    };
    // the race is real: the second edit may land before the read takes its
    // snapshot, or after it answered (then the read answers normally), so try
    // until one read was cancelled
    for v in (2..400).step_by(2) {
        if modified > 0 && v > 12 {
            break;
        }
        // an edit, a read of it (which has the whole file to infer again), and
        // a newer edit while it runs
        edit(&mut lsp, v);
        let id = lsp.request_async(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": URI}}),
        );
        edit(&mut lsp, v + 1);
        let r = lsp.response(id);
        match r["error"]["code"].as_i64() {
            Some(-32801) => modified += 1,
            None => {
                assert_eq!(r["result"]["kind"], "full", "{r}");
                answered += 1;
            }
            Some(other) => panic!("unexpected error {other}: {r}"),
        }
        assert_eq!(codes(&pull(&mut lsp, URI)), Vec::<String>::new());
    }
    eprintln!("{modified} reads cancelled by a newer edit, {answered} answered");
    assert!(
        modified > 0,
        "no read was ever cancelled by an edit ({answered} answered)"
    );

    // $/cancelRequest while the check runs
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": URI, "version": 100}, "contentChanges": [
            {"range": {"start": {"line": 0, "character": 7}, "end": {"line": 0, "character": 8}}, "text": "7"}]}),
    );
    let id = lsp.request_async(
        "textDocument/diagnostic",
        json!({"textDocument": {"uri": URI}}),
    );
    lsp.notify("$/cancelRequest", json!({"id": id}));
    let r = lsp.response(id);
    assert!(
        r["error"]["code"] == -32800 || r["result"]["kind"] == "full",
        "{r}"
    );
    assert_eq!(codes(&pull(&mut lsp, URI)), Vec::<String>::new());
    assert!(lsp.shutdown().success());
}

#[test]
fn the_code_leads_the_message_only_for_clients_that_do_not_link_codes() {
    // A client that shows only the message (Neovim, eglot: no
    // `codeDescriptionSupport`) gets the code in front of it; one that links codes
    // (VS Code) shows the code itself and gets the bare message.
    for (links_codes, expected) in [(false, true), (true, false)] {
        let mut caps = pull_utf8();
        if links_codes {
            caps["textDocument"]["publishDiagnostics"] = json!({"codeDescriptionSupport": true});
        }
        let mut lsp = Lsp::spawn();
        lsp.initialize(caps, None);
        lsp.open(URI, SHADER);
        let items = pull(&mut lsp, URI);
        assert_eq!(codes(&items), ["E0101"], "{items}");
        let message = items[0]["message"].as_str().unwrap_or("");
        assert_eq!(message.starts_with("E0101: "), expected, "{message}");
        assert!(message.contains("nothere"), "{message}");
        assert!(lsp.shutdown().success());
    }
}

/// The standard matte: about 900 bits of pixel memory with the G-buffer.
const MATTE: &str = include_str!("../../../fixtures/shaders/matte.pf");

#[test]
fn pixel_memory_is_checked_for_the_preset_the_client_names() {
    let uri = "file:///virtual/matte.pf";
    // pixelflow (the default): matte fits
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(uri, MATTE);
    assert_eq!(codes(&pull(&mut lsp, uri)), Vec::<String>::new());
    assert!(lsp.shutdown().success());
    // pxpl5's 208 bits hold no G-buffer: E0601, with the figures
    let mut lsp = Lsp::spawn();
    let r = lsp.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": pull_utf8(),
               "initializationOptions": {"preset": "pxpl5"}}),
    );
    assert!(r["capabilities"].is_object(), "{r}");
    lsp.notify("initialized", json!({}));
    lsp.open(uri, MATTE);
    let items = pull(&mut lsp, uri);
    assert_eq!(codes(&items), ["E0601"], "{items}");
    let msg = items[0]["message"].as_str().unwrap_or("");
    assert!(msg.contains("pxpl5") && msg.contains("208"), "{msg}");
    // a file with a semantic error gets that error, not a memory check
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2},
               "contentChanges": [{"text": format!("{MATTE}\nfloat broken() {{ return nowhere; }}\n")}]}),
    );
    let items = pull(&mut lsp, uri);
    assert!(!codes(&items).contains(&"E0601".to_string()), "{items}");
    assert!(codes(&items).contains(&"E0101".to_string()), "{items}");
    assert!(lsp.shutdown().success());
    // pxpl5 with more memory, as `--set mem_bits=4096` gives it: matte fits
    let mut lsp = Lsp::spawn();
    lsp.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": pull_utf8(),
               "initializationOptions": {"preset": "pxpl5", "set": ["mem_bits=4096"]}}),
    );
    lsp.notify("initialized", json!({}));
    lsp.open(uri, MATTE);
    assert_eq!(codes(&pull(&mut lsp, uri)), Vec::<String>::new());
    assert!(lsp.shutdown().success());
    // an unknown preset: a warning to the user, and the default machine
    let mut lsp = Lsp::spawn();
    lsp.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": pull_utf8(),
               "initializationOptions": {"preset": "cray"}}),
    );
    lsp.notify("initialized", json!({}));
    let shown = lsp
        .notification("window/showMessage", |p| {
            p["message"].as_str().is_some_and(|m| m.contains("cray"))
        })
        .expect("a warning about the preset");
    assert_eq!(shown["type"], 2, "{shown}");
    lsp.open(uri, MATTE);
    assert_eq!(codes(&pull(&mut lsp, uri)), Vec::<String>::new());
    assert!(lsp.shutdown().success());
}

/// Hover on a linear-algebra operator says what it computes.
#[test]
fn hover_on_an_operator_says_what_it_computes() {
    let uri = "file:///virtual/linalg.pf";
    let text = "float[3] f(float m[3][3], float w[4][4], float u[3]) {\n    float a[3] = m * u;\n    float b[4][4] = 1 / w;\n    return a + b[0][0] * u;\n}\n";
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(uri, text);
    let hover = |lsp: &mut Lsp, needle: &str| -> String {
        let h = lsp.request(
            "textDocument/hover",
            at(uri, pos_of(text, needle, 0, false)),
        );
        h["contents"]["value"]
            .as_str()
            .unwrap_or_default()
            .to_string()
    };
    let md = hover(&mut lsp, "* u;");
    assert!(md.contains("contraction over 3 → float[3]"), "{md}");
    let md = hover(&mut lsp, "/ w");
    assert!(md.contains("float[4][4]"), "the type: {md}");
    assert!(md.contains("inverse of float[4][4]"), "{md}");
    assert!(lsp.shutdown().success());
}

/// A scene opened in the editor gets the diagnostics `pfman check scene.rib`
/// prints, from the editor's text (not the file on disk), and nothing else.
#[test]
fn a_scene_gets_its_diagnostics_from_the_open_buffer() {
    let dir = pfman_tests::scratch_dir(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        "lsp-scene",
    );
    let good = "Format 4 4 1\nWorldBegin\n  Surface \"matte\"\n  Sphere 1 -1 1 360\nWorldEnd\n";
    let scene = dir.join("scene.rib");
    std::fs::write(&scene, good).unwrap();
    let uri = file_uri(&scene);
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), Some(&dir));
    // on disk it is clean
    assert_eq!(codes(&pull(&mut lsp, &uri)), Vec::<String>::new());
    // the buffer names a shader nobody has
    let bad = good.replace("\"matte\"", "\"nosuch\"");
    lsp.open(&uri, &bad);
    let items = pull(&mut lsp, &uri);
    assert_eq!(codes(&items), ["E0730"], "{items}");
    let (line, _) = pos_of(&bad, "\"nosuch\"", 0, false);
    assert_eq!(items[0]["range"]["start"]["line"], line, "{items}");
    assert!(
        items[0]["message"]
            .as_str()
            .unwrap_or("")
            .contains("nosuch"),
        "{items}"
    );
    // a shader that is not found has no hover
    let h = lsp.request("textDocument/hover", at(&uri, (2, 12)));
    assert!(h.is_null(), "{h}");
    // fixed in the buffer: clean again
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2},
               "contentChanges": [{"text": good}]}),
    );
    assert_eq!(codes(&pull(&mut lsp, &uri)), Vec::<String>::new());
    assert!(lsp.shutdown().success());
}

// ---- issue 19: the bugs a real-client audit found, each through the real server

/// `text` with LSP text edits applied (positions in UTF-8 bytes).
fn apply_edits(text: &str, edits: &Value) -> String {
    let offset = |p: &Value| -> usize {
        let line = p["line"].as_u64().unwrap() as usize;
        let col = p["character"].as_u64().unwrap() as usize;
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        start + col
    };
    let mut list: Vec<(usize, usize, String)> = edits
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                offset(&e["range"]["start"]),
                offset(&e["range"]["end"]),
                e["newText"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    list.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (a, b, t) in list {
        out.replace_range(a..b, &t);
    }
    out
}

/// The code actions over the whole of `text`, for the diagnostics pulled.
fn actions(lsp: &mut Lsp, uri: &str, text: &str, diags: &Value) -> Value {
    let lines = text.lines().count() as u32 + 1;
    lsp.request(
        "textDocument/codeAction",
        json!({"textDocument": {"uri": uri},
               "range": {"start": {"line": 0, "character": 0}, "end": {"line": lines, "character": 0}},
               "context": {"diagnostics": diags}}),
    )
}

fn replace_all(lsp: &mut Lsp, uri: &str, version: i32, text: &str) {
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": version},
               "contentChanges": [{"text": text}]}),
    );
}

/// Bug 1: "make parameter varying" is offered only when the file re-checks
/// clean with it: never for a loop bound (E0203); with the result for a
/// uniform result (E0204), and then applying it leaves no error.
#[test]
fn making_a_parameter_varying_leaves_the_file_clean() {
    let looped = "float steps(uniform float n) {\n    float s = 0;\n    while (s < n) { s = s + 1; }\n    return s;\n}\nsurface t(float px_rc_ci[3], float px_rc_s) {\n    px_rc_ci = px_rc_ci * steps(px_rc_s);\n}\n";
    let gain = "uniform float GAIN = 2;\nfloat scale(uniform float k) { return k * GAIN; }\nsurface t(float px_rc_ci[3], float px_rc_s) {\n    px_rc_ci = px_rc_ci * scale(px_rc_s);\n}\n";
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, looped);
    let diags = pull(&mut lsp, URI);
    assert_eq!(codes(&diags), ["E0301"], "{diags}");
    let acts = actions(&mut lsp, URI, looped, &diags);
    assert_eq!(acts, json!([]), "a varying loop bound has no such fix");

    replace_all(&mut lsp, URI, 2, gain);
    let diags = pull(&mut lsp, URI);
    assert_eq!(codes(&diags), ["E0301"], "{diags}");
    let acts = actions(&mut lsp, URI, gain, &diags);
    assert_eq!(acts.as_array().unwrap().len(), 1, "{acts}");
    assert_eq!(
        acts[0]["title"],
        "Make parameter `k` and the result of `scale` varying"
    );
    assert_eq!(acts[0]["diagnostics"][0]["code"], "E0301", "{acts}");
    let fixed = apply_edits(gain, &acts[0]["edit"]["changes"][URI]);
    replace_all(&mut lsp, URI, 3, &fixed);
    assert_eq!(codes(&pull(&mut lsp, URI)), Vec::<String>::new(), "{fixed}");
    assert!(lsp.shutdown().success());
}

const SCENE_SHADER: &str = "surface s(float px_rc_ci[3], float px_rc_p[3]) {\n    il\n}\n";

fn completion_item(lsp: &mut Lsp, uri: &str, pos: (u32, u32), label: &str) -> Value {
    let comp = lsp.request("textDocument/completion", at(uri, pos));
    comp.as_array()
        .unwrap()
        .iter()
        .find(|c| c["label"] == label)
        .cloned()
        .unwrap_or_else(|| panic!("no {label} in {comp}"))
}

/// Bug 2: a client without snippet support gets plain text (one line, no
/// placeholders); one with it gets the snippet.
#[test]
fn snippets_only_for_clients_that_take_them() {
    for snippets in [false, true] {
        let mut caps = pull_utf8();
        caps["textDocument"]["completion"] =
            json!({"completionItem": {"snippetSupport": snippets}});
        let mut lsp = Lsp::spawn();
        lsp.initialize(caps, None);
        lsp.open(URI, SCENE_SHADER);
        let pos = pos_of(SCENE_SHADER, "il\n", 2, false);
        let item = completion_item(&mut lsp, URI, pos, "illuminance");
        let text = item["textEdit"]["newText"].as_str().unwrap_or("");
        // the edit replaces the typed `il`
        assert_eq!(
            item["textEdit"]["range"]["start"],
            json!({"line": pos.0, "character": pos.1 - 2}),
            "{item}"
        );
        if snippets {
            assert_eq!(item["insertTextFormat"], 2, "{item}");
            assert!(text.contains("${1:px_rc_p}"), "{item}");
        } else {
            assert_eq!(item["insertTextFormat"], 1, "{item}");
            assert_eq!(text, "illuminance (px_rc_p) { }", "{item}");
        }
        assert!(lsp.shutdown().success());
    }
}

/// Bug 3: `px_rc_*` in a parameter list replaces the typed name with a text
/// edit, adding the type only when it is not written.
#[test]
fn rc_parameter_completion_edits_the_typed_name() {
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    for (text, want) in [
        (
            "surface s(float px_rc_ci[3], float px_) {\n}\n",
            "px_rc_p[3]",
        ),
        (
            "surface s(float px_rc_ci[3], px_) {\n}\n",
            "float px_rc_p[3]",
        ),
    ] {
        lsp.open(URI, text);
        let pos = pos_of(text, "px_)", 3, false);
        let item = completion_item(&mut lsp, URI, pos, "px_rc_p");
        assert_eq!(item["textEdit"]["newText"], want, "{item}");
        assert_eq!(
            item["textEdit"]["range"],
            json!({"start": {"line": 0, "character": pos.1 - 3}, "end": {"line": 0, "character": pos.1}}),
            "{item}"
        );
        assert!(item.get("insertText").is_none_or(Value::is_null), "{item}");
        lsp.notify(
            "textDocument/didClose",
            json!({"textDocument": {"uri": URI}}),
        );
    }
    assert!(lsp.shutdown().success());
}

/// Bug 4: an undeclared name is no read-only uniform constant.
#[test]
fn an_undeclared_name_has_no_constant_token() {
    let text = "uniform float K = 1;\nfloat f() { return nothere + K; }\n";
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(pull_utf8(), None);
    let legend = &init["capabilities"]["semanticTokensProvider"]["legend"]["tokenModifiers"];
    let readonly = legend
        .as_array()
        .unwrap()
        .iter()
        .position(|m| m == "readonly")
        .unwrap();
    lsp.open(URI, text);
    let toks = lsp.request(
        "textDocument/semanticTokens/full",
        json!({"textDocument": {"uri": URI}}),
    );
    let data: Vec<u64> = toks["data"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    // absolute positions and modifiers
    let (mut line, mut col) = (0, 0);
    let mut at: Vec<((u64, u64), u64)> = Vec::new();
    for t in data.chunks(5) {
        if t[0] > 0 {
            line += t[0];
            col = t[1];
        } else {
            col += t[1];
        }
        at.push(((line, col), t[4]));
    }
    let find = |needle: &str| {
        let (l, c) = pos_of(text, needle, 0, false);
        at.iter()
            .find(|(p, _)| *p == (l as u64, c as u64))
            .map(|(_, m)| *m)
    };
    assert_eq!(find("nothere"), None, "no token: {at:?}");
    let k = find("K; }").expect("the constant has a token");
    assert_ne!(k & (1 << readonly), 0, "the constant is read-only");
    assert!(lsp.shutdown().success());
}

/// Bug 5: the W0501 fix inserts the Einstein indices and keeps the statement's
/// lines and comments; the file then has no warning.
#[test]
fn the_einstein_fix_keeps_comments_and_lines() {
    let text = "surface s(float px_rc_cs[3], float px_rc_os[3], float px_rc_ci[3]) {\n    px_rc_ci = px_rc_cs // the surface color\n        * px_rc_os /* opacity */\n        * 0.5;\n}\n";
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, text);
    let diags = pull(&mut lsp, URI);
    // the dot product is a float stored into a color: E0121 too
    assert_eq!(codes(&diags), ["W0501", "E0121"], "{diags}");
    let acts = actions(&mut lsp, URI, text, &diags);
    let fix = acts
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["diagnostics"][0]["code"] == "W0501")
        .unwrap_or_else(|| panic!("no W0501 fix: {acts}"));
    let edits = &fix["edit"]["changes"][URI];
    for e in edits.as_array().unwrap() {
        assert_eq!(
            e["range"]["start"], e["range"]["end"],
            "insertions only: {edits}"
        );
    }
    let fixed = apply_edits(text, edits);
    assert_eq!(
        fixed,
        "surface s(float px_rc_cs[3], float px_rc_os[3], float px_rc_ci[3]) {\n    px_rc_ci[$1] = px_rc_cs[$1] // the surface color\n        * px_rc_os[$1] /* opacity */\n        * 0.5;\n}\n"
    );
    replace_all(&mut lsp, URI, 2, &fixed);
    assert_eq!(codes(&pull(&mut lsp, URI)), Vec::<String>::new());
    assert!(lsp.shutdown().success());
}

/// Bug 6: a change whose bytes are not UTF-8 is applied with U+FFFD in place of
/// them, and the user is told; later edits apply to the right text.
#[test]
fn a_change_that_is_not_utf8_is_kept_and_reported() {
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, "float a() { return 1; }\n");
    // a full replacement holding a Latin-1 `é` (0xE9) in a comment
    let mut body = br#"{"jsonrpc":"2.0","method":"textDocument/didChange","params":{"textDocument":{"uri":"file:///virtual/shader.pf","version":2},"contentChanges":[{"text":"// caf"#.to_vec();
    body.push(0xE9);
    body.extend_from_slice(br#"\nfloat b() { return 1; }\n"}]}}"#);
    let mut msg = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    msg.extend(body);
    lsp.send_raw(&msg);
    let shown = lsp
        .notification("window/showMessage", |p| {
            p["message"].as_str().is_some_and(|m| m.contains("UTF-8"))
        })
        .expect("the user is told");
    assert_eq!(shown["type"], 2, "{shown}");
    // an incremental edit on line 1 (after the repaired comment): `b` → `c`
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": URI, "version": 3}, "contentChanges": [
            {"range": {"start": {"line": 1, "character": 6}, "end": {"line": 1, "character": 7}}, "text": "c"}]}),
    );
    let syms = lsp.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": URI}}),
    );
    let names: Vec<&str> = syms
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["name"].as_str())
        .collect();
    assert_eq!(names, ["c"], "{syms}");
    assert!(lsp.shutdown().success());
}

/// Bug 7: an untitled buffer is checked alone, not with the workspace: a
/// scratch copy of a workspace file defines nothing twice.
#[test]
fn an_untitled_buffer_is_checked_alone() {
    let dir = pfman_tests::scratch_dir(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        "lsp-untitled",
    );
    let text = "float helper(float x) {\n    return x * 2;\n}\n";
    std::fs::write(dir.join("a.pf"), text).unwrap();
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), Some(&dir));
    let untitled = "untitled:Untitled-1";
    lsp.open(untitled, text);
    assert_eq!(codes(&pull(&mut lsp, untitled)), Vec::<String>::new());
    let a = file_uri(&dir.join("a.pf"));
    lsp.open(&a, text);
    assert_eq!(codes(&pull(&mut lsp, &a)), Vec::<String>::new());
    // and it is still a document: its own definitions are found
    let untitled_text = format!("{text}float user(float y) {{ return helper(y); }}\n");
    replace_all(&mut lsp, untitled, 2, &untitled_text);
    let def = lsp.request(
        "textDocument/definition",
        at(untitled, pos_of(&untitled_text, "helper(y)", 1, false)),
    );
    assert_eq!(def.as_array().map(Vec::len), Some(1), "{def}");
    assert_eq!(def[0]["uri"], untitled, "{def}");
    assert!(lsp.shutdown().success());
}

/// Bug 8: renaming to the same name is no error; no keywords in comments; codes
/// link only to configured docs; one spelling of types in every label.
#[test]
fn rename_comments_links_and_labels() {
    let text = "float g(fixed<16, 8> a, float b) { return b; }\nfloat f(float x) {\n    // wh\n    return g(x, x);\n}\nfloat h() { return nothere; }\n";
    let mut caps = pull_utf8();
    caps["textDocument"]["publishDiagnostics"] = json!({"codeDescriptionSupport": true});
    let mut lsp = Lsp::spawn();
    lsp.request(
        "initialize",
        json!({"processId": null, "rootUri": null, "capabilities": caps,
               "initializationOptions": {"docsUrl": "https://docs.example/pfman/docs"}}),
    );
    lsp.notify("initialized", json!({}));
    lsp.open(URI, text);
    // rename `x` to `x`
    let r = lsp.request(
        "textDocument/rename",
        json!({"textDocument": {"uri": URI}, "position": {"line": 1, "character": 14}, "newName": "x"}),
    );
    let edits: usize = r["changes"].as_object().map_or(0, |m| {
        m.values().map(|v| v.as_array().map_or(0, Vec::len)).sum()
    });
    assert_eq!(edits, 0, "{r}");
    // nothing to complete in a comment
    let comp = lsp.request(
        "textDocument/completion",
        at(URI, pos_of(text, "wh\n", 2, false)),
    );
    assert!(
        comp.is_null() || comp.as_array().is_some_and(Vec::is_empty),
        "{comp}"
    );
    // the docs URL the client configured
    let items = pull(&mut lsp, URI);
    // `a` is unused (W0403), `nothere` undeclared
    assert_eq!(codes(&items), ["W0403", "E0101"], "{items}");
    assert_eq!(
        items[1]["codeDescription"]["href"],
        "https://docs.example/pfman/docs/diagnostics.md#e0101-cannot-find-a-name",
        "{items}"
    );
    // signature help and hover spell `g`'s parameters alike
    let sh = lsp.request(
        "textDocument/signatureHelp",
        at(URI, pos_of(text, "x, x)", 0, false)),
    );
    let label = sh["signatures"][0]["label"]
        .as_str()
        .unwrap_or("")
        .to_string();
    assert_eq!(
        label,
        "uniform float g(uniform signed fixed<16,8> a, uniform float b)"
    );
    let hover = lsp.request("textDocument/hover", at(URI, pos_of(text, "g(x", 0, false)));
    let md = hover["contents"]["value"].as_str().unwrap_or("");
    assert!(md.contains(&label), "{md}");
    let syms = lsp.request(
        "textDocument/documentSymbol",
        json!({"textDocument": {"uri": URI}}),
    );
    assert_eq!(syms[0]["detail"], label.as_str(), "{syms}");
    assert!(lsp.shutdown().success());
}

/// A scene in the editor: goto definition from `Surface "matte"` to the shader
/// the scene binds (a file of its folder) and from `LightSource "spotlight"` to
/// the standard one; hover on a parameter's name gives its type and default;
/// completion in a parameter list offers the shader's parameters.
#[test]
fn a_scene_navigates_to_its_shaders() {
    let dir = pfman_tests::scratch_dir(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        "lsp-scene-nav",
    );
    std::fs::write(dir.join("matte.pf"), MATTE).unwrap();
    let text = "Format 4 4 1\nWorldBegin\n  LightSource \"spotlight\" 1 \"intensity\" [2]\n  Surface \"matte\" \"Kd\" [0.5] \"K\"\n  Sphere 1 -1 1 360\nWorldEnd\n";
    let scene = dir.join("scene.rib");
    std::fs::write(&scene, text).unwrap();
    let uri = file_uri(&scene);
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), Some(&dir));
    lsp.open(&uri, text);

    let def = lsp.request(
        "textDocument/definition",
        at(&uri, pos_of(text, "matte\"", 1, false)),
    );
    assert_eq!(def[0]["uri"], file_uri(&dir.join("matte.pf")), "{def}");
    let (line, col) = pos_of(MATTE, "matte(", 0, false);
    assert_eq!(
        def[0]["range"]["start"],
        json!({"line": line, "character": col}),
        "{def}"
    );
    // a parameter's name: that parameter
    let def = lsp.request(
        "textDocument/definition",
        at(&uri, pos_of(text, "Kd\"", 1, false)),
    );
    let (line, col) = pos_of(MATTE, "Kd = 1", 0, false);
    assert_eq!(
        def[0]["range"]["start"],
        json!({"line": line, "character": col}),
        "{def}"
    );
    // the standard spotlight: a copy the server wrote
    let def = lsp.request(
        "textDocument/definition",
        at(&uri, pos_of(text, "spotlight\"", 1, false)),
    );
    let spot = def[0]["uri"].as_str().expect("a location").to_string();
    assert!(spot.ends_with("/standard/spotlight.pf"), "{def}");
    let written = std::fs::read_to_string(spot.strip_prefix("file://").unwrap()).unwrap();
    let line = def[0]["range"]["start"]["line"].as_u64().unwrap() as usize;
    assert!(
        written
            .lines()
            .nth(line)
            .unwrap()
            .contains("light spotlight("),
        "{def}"
    );

    let hover = lsp.request(
        "textDocument/hover",
        at(&uri, pos_of(text, "intensity\"", 1, false)),
    );
    let md = hover["contents"]["value"].as_str().unwrap_or("");
    assert!(md.contains("uniform float intensity = 1"), "{md}");
    assert!(md.contains("parameter of light `spotlight`"), "{md}");

    let comp = lsp.request(
        "textDocument/completion",
        at(&uri, pos_of(text, "K\"\n", 1, false)),
    );
    let labels: Vec<&str> = comp
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["label"].as_str())
        .collect();
    assert_eq!(labels, ["Ka", "Kd"], "{comp}");
    let (l, c) = pos_of(text, "K\"\n", 0, false);
    assert_eq!(
        comp[0]["textEdit"],
        json!({"range": {"start": {"line": l, "character": c}, "end": {"line": l, "character": c + 1}}, "newText": "Ka"}),
        "{comp}"
    );
    assert!(lsp.shutdown().success());
}

/// Renaming a shader renames it in the scenes that bind it, and only there.
#[test]
fn renaming_a_shader_updates_the_scenes_that_name_it() {
    let dir = pfman_tests::scratch_dir(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")),
        "lsp-scene-rename",
    );
    let shader = MATTE.replace("matte(", "dull(");
    let shader_path = dir.join("dull.pf");
    std::fs::write(&shader_path, &shader).unwrap();
    let scene = "WorldBegin\n  Surface \"dull\" \"Kd\" [0.5]\n  Sphere 1 -1 1 360\nWorldEnd\n";
    std::fs::write(dir.join("scene.rib"), scene).unwrap();
    // a scene elsewhere, whose `dull` is not this one (not found): untouched
    std::fs::create_dir_all(dir.join("other")).unwrap();
    std::fs::write(dir.join("other/far.rib"), scene).unwrap();
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), Some(&dir));
    let uri = file_uri(&shader_path);
    lsp.open(&uri, &shader);
    let r = lsp.request(
        "textDocument/rename",
        json!({"textDocument": {"uri": uri},
               "position": {"line": 1, "character": 9}, "newName": "dim"}),
    );
    let changes = r["changes"].as_object().expect("changes");
    assert_eq!(changes.len(), 2, "the shader and one scene: {r}");
    let in_scene = &changes[&file_uri(&dir.join("scene.rib"))];
    assert_eq!(
        apply_edits(scene, in_scene),
        scene.replace("\"dull\"", "\"dim\""),
        "{r}"
    );
    assert!(lsp.shutdown().success());
}

/// Call hierarchy per overload: each `gain` has its own callers; a shader's
/// outgoing calls name the overload each call chose.
#[test]
fn call_hierarchy_per_overload() {
    let text = "float gain(float x, float k) { return x * k; }\nvarying float gain(varying float x, float k) { return x * k; }\nfloat twice(float a) { return gain(a, 2) + gain(a, 3); }\nsurface tint(float px_rc_ci[3], float px_rc_s) {\n    float g = gain(px_rc_s, 0.5) + twice(1);\n    px_rc_ci = px_rc_ci * g;\n}\n";
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(pull_utf8(), None);
    assert_eq!(init["capabilities"]["callHierarchyProvider"], true);
    lsp.open(URI, text);
    let prepare = |lsp: &mut Lsp, line: u32, col: u32| -> Value {
        let r = lsp.request("textDocument/prepareCallHierarchy", at(URI, (line, col)));
        r[0].clone()
    };
    let names = |calls: &Value, key: &str| -> Vec<(String, u64, usize)> {
        calls
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c[key]["name"].as_str().unwrap().to_string(),
                    c[key]["selectionRange"]["start"]["line"].as_u64().unwrap(),
                    c["fromRanges"].as_array().unwrap().len(),
                )
            })
            .collect()
    };
    // the uniform overload: called twice by `twice`
    let uniform = prepare(&mut lsp, 0, 7);
    assert_eq!(
        uniform["detail"],
        "uniform float gain(uniform float x, uniform float k)"
    );
    let inc = lsp.request("callHierarchy/incomingCalls", json!({"item": uniform}));
    assert_eq!(names(&inc, "from"), [("twice".to_string(), 2, 2)], "{inc}");
    // the varying one: once, by the shader
    let varying = prepare(&mut lsp, 1, 15);
    let inc = lsp.request("callHierarchy/incomingCalls", json!({"item": varying}));
    assert_eq!(names(&inc, "from"), [("tint".to_string(), 3, 1)], "{inc}");
    // from a call: the overload it chose; outgoing of the shader
    let (l, c) = pos_of(text, "twice(1)", 1, false);
    let twice = prepare(&mut lsp, l, c);
    assert_eq!(twice["selectionRange"]["start"]["line"], 2, "{twice}");
    let tint = prepare(&mut lsp, 3, 9);
    assert_eq!(tint["kind"], 6, "a shader is a method: {tint}");
    let out = lsp.request("callHierarchy/outgoingCalls", json!({"item": tint}));
    assert_eq!(
        names(&out, "to"),
        [("gain".to_string(), 1, 1), ("twice".to_string(), 2, 1)],
        "{out}"
    );
    assert!(lsp.shutdown().success());
}

/// Workspace symbols match fuzzily: `hf` finds `half_float`, whole-name
/// matches first.
#[test]
fn workspace_symbols_match_fuzzily() {
    let text = "float half_float(float x) { return x / 2; }\nfloat hf_gain(float x) { return x; }\nfloat other(float x) { return x; }\n";
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, text);
    let syms = lsp.request("workspace/symbol", json!({"query": "hf"}));
    let names: Vec<&str> = syms
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["name"].as_str())
        .collect();
    assert_eq!(names, ["hf_gain", "half_float"], "{syms}");
    assert!(lsp.shutdown().success());
}

/// Goto type definition: a variable's typedef; nothing for a written-out type.
#[test]
fn type_definition_goes_to_the_typedef() {
    let text = "typedef fixed<7,4> small;\nsmall f(small a, float b) {\n    small c = a;\n    return c;\n}\n";
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(pull_utf8(), None);
    assert_eq!(init["capabilities"]["typeDefinitionProvider"], true);
    lsp.open(URI, text);
    let (l, c) = pos_of(text, "small;", 0, false);
    for needle in ["c;", "a, float", "c = a", "f(small"] {
        let r = lsp.request(
            "textDocument/typeDefinition",
            at(URI, pos_of(text, needle, 0, false)),
        );
        assert_eq!(
            r[0]["range"]["start"],
            json!({"line": l, "character": c}),
            "{needle}: {r}"
        );
    }
    let r = lsp.request(
        "textDocument/typeDefinition",
        at(URI, pos_of(text, "b) {", 0, false)),
    );
    assert!(r.is_null(), "{r}");
    assert!(lsp.shutdown().success());
}

/// Document and range formatting: the layout of `pfman fmt`, as edits in the
/// client's encoding; a file with syntax errors is refused with the reason; a
/// scene is not formatted.
#[test]
fn formatting_the_document_and_a_range() {
    let uri = "file:///virtual/messy.pf";
    let text = "float  gain=2; // café, ünïcode\nvoid f(float x){\nx=gain*x;\n  if(x>1){x=1;}\n}\n";
    let formatted = "float gain = 2; // café, ünïcode\nvoid f(float x)\n{\n    x = gain * x;\n    if (x > 1) {\n        x = 1;\n    }\n}\n";
    let mut lsp = Lsp::spawn();
    let init = lsp.initialize(pull_utf8(), None);
    assert_eq!(
        init["capabilities"]["documentFormattingProvider"], true,
        "{init}"
    );
    assert_eq!(
        init["capabilities"]["documentRangeFormattingProvider"], true,
        "{init}"
    );
    lsp.open(uri, text);
    let options = json!({"tabSize": 4, "insertSpaces": true});
    let edits = lsp.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": uri}, "options": options}),
    );
    assert_eq!(apply_edits(text, &edits), formatted, "{edits}");
    // formatted text needs no edit
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 2},
               "contentChanges": [{"text": formatted}]}),
    );
    let edits = lsp.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": uri}, "options": options}),
    );
    assert_eq!(edits, json!([]), "{edits}");

    // a range: only the statement `x=gain*x;` on line 2 is touched
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": uri, "version": 3},
               "contentChanges": [{"text": text}]}),
    );
    let edits = lsp.request(
        "textDocument/rangeFormatting",
        json!({"textDocument": {"uri": uri}, "options": options,
               "range": {"start": {"line": 2, "character": 1}, "end": {"line": 2, "character": 8}}}),
    );
    let partly = apply_edits(text, &edits);
    assert_eq!(
        partly,
        "float  gain=2; // café, ünïcode\nvoid f(float x){\nx = gain * x;\n  if(x>1){x=1;}\n}\n",
        "{edits}"
    );

    // syntax errors: refused, with the first error named
    let broken_uri = "file:///virtual/broken.pf";
    lsp.open(broken_uri, "void f() { x = 1 }\n");
    let id = lsp.request_async(
        "textDocument/formatting",
        json!({"textDocument": {"uri": broken_uri}, "options": options}),
    );
    let r = lsp.response(id);
    assert_eq!(r["error"]["code"], -32803, "{r}");
    let message = r["error"]["message"].as_str().unwrap_or_default();
    assert!(
        message.contains("E0001") && message.contains("syntax error"),
        "{r}"
    );

    // a scene has no layout of ours
    let scene_uri = "file:///virtual/scene.rib";
    lsp.open(scene_uri, "WorldBegin\n   Sphere 1 -1 1 360\nWorldEnd\n");
    let r = lsp.request(
        "textDocument/formatting",
        json!({"textDocument": {"uri": scene_uri}, "options": options}),
    );
    assert!(r.is_null(), "{r}");
    assert!(lsp.shutdown().success());
}

/// A call completes with its parameters as placeholders for a client that
/// takes snippets (the name alone otherwise); a client that resolves items gets
/// the documentation from `completionItem/resolve`, not in the list.
#[test]
fn call_placeholders_and_resolved_docs() {
    let text = "/// Scales `x` by `k`.\nfloat gain(float x, float k) { return x * k; }\nfloat f(float y) {\n    return ga\n}\n";
    let pos = pos_of(text, "ga\n", 2, false);
    for snippets in [true, false] {
        let mut caps = pull_utf8();
        caps["textDocument"]["completion"] = json!({"completionItem": {
            "snippetSupport": snippets,
            "resolveSupport": {"properties": ["documentation"]}}});
        let mut lsp = Lsp::spawn();
        let init = lsp.initialize(caps, None);
        assert_eq!(
            init["capabilities"]["completionProvider"]["resolveProvider"],
            true
        );
        lsp.open(URI, text);
        let item = completion_item(&mut lsp, URI, pos, "gain");
        if snippets {
            assert_eq!(
                item["textEdit"]["newText"], "gain(${1:x}, ${2:k})$0",
                "{item}"
            );
            assert_eq!(item["insertTextFormat"], 2, "{item}");
        } else {
            assert!(item.get("textEdit").is_none_or(Value::is_null), "{item}");
            assert_eq!(item["insertTextFormat"], 1, "{item}");
        }
        assert!(
            item.get("documentation").is_none_or(Value::is_null),
            "{item}"
        );
        let resolved = lsp.request("completionItem/resolve", item);
        let doc = resolved["documentation"]["value"].as_str().unwrap_or("");
        assert!(doc.contains("Scales `x` by `k`."), "{resolved}");
        assert!(lsp.shutdown().success());
    }
}

/// One bad frame of each kind, then 10 hovers and a shutdown: the server skips
/// the bad frame up to the next `Content-Length` header (and says so in a
/// `window/logMessage`), answers every hover, and answers the shutdown. A body
/// that is not JSON, or not a JSON-RPC request, in a well-framed message is
/// answered with the JSON-RPC error for it and the session goes on.
#[test]
fn a_bad_frame_does_not_stop_the_server() {
    // a hover request of the same size as the requests that follow, whole
    let hover_body = serde_json::to_vec(
        &json!({"jsonrpc": "2.0", "id": 999, "method": "textDocument/hover",
        "params": at(URI, (8, 25))}),
    )
    .unwrap();
    let framed = |head: &str| [head.as_bytes(), &hover_body].concat();
    // (what, bytes, the error answered with id null, if any)
    let cases: Vec<(&str, Vec<u8>, Option<i64>)> = vec![
        (
            "Content-Length: abc",
            framed("Content-Length: abc\r\n\r\n"),
            None,
        ),
        (
            "a negative length",
            framed("Content-Length: -12\r\n\r\n"),
            None,
        ),
        (
            "an overflowing length",
            framed("Content-Length: 184467440737095516160\r\n\r\n"),
            None,
        ),
        (
            "a length past the limit",
            framed("Content-Length: 999999999999\r\n\r\n"),
            None,
        ),
        (
            "a missing Content-Length",
            framed("Content-Type: application/vscode-jsonrpc; charset=utf-8\r\n\r\n"),
            None,
        ),
        (
            "a header with no colon",
            framed("Content-Length 120\r\n\r\n"),
            None,
        ),
        ("a body without headers", framed(""), None),
        (
            "a length too small",
            framed("Content-Length: 12\r\n\r\n"),
            Some(-32700),
        ),
        (
            "a body that is not JSON",
            b"Content-Length: 9\r\n\r\n{not json".to_vec(),
            Some(-32700),
        ),
        (
            "JSON that is not a request",
            b"Content-Length: 16\r\n\r\n{\"params\":[1,2]}".to_vec(),
            Some(-32600),
        ),
    ];
    for (what, bad, error) in cases {
        let mut lsp = Lsp::spawn();
        lsp.initialize(pull_utf8(), None);
        lsp.open(URI, SHADER);
        lsp.send_raw(&bad);
        let ids: Vec<i64> = (0..10)
            .map(|_| lsp.request_async("textDocument/hover", at(URI, (8, 25))))
            .collect();
        for id in ids {
            let r = lsp.response(id);
            let md = r["result"]["contents"]["value"]
                .as_str()
                .unwrap_or_default();
            assert!(md.contains("fixed<16,8>"), "{what}: hover {id}: {r}");
        }
        let id = lsp.request_async("shutdown", Value::Null);
        let r = lsp.response(id);
        assert!(r.get("result").is_some_and(Value::is_null), "{what}: {r}");
        // the bad frame was logged, or answered with the error its body deserves
        match error {
            None => {
                let log = lsp.notification("window/logMessage", |p| {
                    p["message"].as_str().is_some_and(|m| m.contains("skipped"))
                });
                assert!(log.is_some(), "{what}: no log of the skipped frame");
            }
            Some(code) => {
                let i = lsp
                    .backlog
                    .iter()
                    .position(|v| v["id"].is_null() && v["error"]["code"] == code);
                assert!(i.is_some(), "{what}: no {code} answer in {:?}", lsp.backlog);
            }
        }
        lsp.notify("exit", Value::Null);
        assert!(lsp.wait_exit().success(), "{what}");
    }
}

/// `pfman-lsp --help | head -1` and the like: the binary's own output survives a
/// reader that went away (no panic, exit 0), and a bad argument with stderr
/// closed still exits 2.
#[test]
fn the_command_line_ends_quietly_on_a_closed_pipe() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    for (arg, code) in [("--help", 0), ("--version", 0), ("--bogus", 2)] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_pfman-lsp"))
            .arg(arg)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut other = String::new();
        if code == 0 {
            drop(child.stdout.take());
            let _ = child.stderr.take().unwrap().read_to_string(&mut other);
        } else {
            drop(child.stderr.take());
            let _ = child.stdout.take().unwrap().read_to_string(&mut other);
        }
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "{arg}: {other}");
        assert!(!other.contains("panicked"), "{arg}: {other}");
    }
}
