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
    assert!(
        d["codeDescription"]["href"]
            .as_str()
            .unwrap()
            .contains("docs/diagnostics.md#e0101"),
        "{d}"
    );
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
    let mut text = String::new();
    for i in 0..1500 {
        text.push_str(&format!("varying float f{i}(varying float x, float k) {{\n    float a = x * k;\n    if (a > 1) {{ a = a - 1; }}\n    return a + sqrt(x) + 1;\n}}\n"));
    }
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(URI, &text);
    pull(&mut lsp, URI);
    let (mut modified, mut answered) = (0, 0);
    // the race is real: the edit may land before the read takes its snapshot (then
    // the read answers normally), so try until one read was cancelled
    for v in 2..200 {
        if modified > 0 && v > 6 {
            break;
        }
        // the edit changes one function, so the next check has work to do
        let line = (v * 37 % 1500) * 5 + 3;
        let id = lsp.request_async(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": URI}}),
        );
        lsp.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": URI, "version": v}, "contentChanges": [
                {"range": {"start": {"line": line, "character": 25}, "end": {"line": line, "character": 26}}, "text": (v % 9 + 1).to_string()}]}),
        );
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
            {"range": {"start": {"line": 3, "character": 25}, "end": {"line": 3, "character": 26}}, "text": "7"}]}),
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
    // no shader features on a scene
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

/// Applies LSP `TextEdit`s (UTF-8 columns) to `text`.
fn apply_utf8_edits(text: &str, edits: &Value) -> String {
    let starts: Vec<usize> = std::iter::once(0)
        .chain(text.match_indices('\n').map(|(i, _)| i + 1))
        .collect();
    let offset = |p: &Value| {
        let line = p["line"].as_u64().unwrap() as usize;
        starts[line] + p["character"].as_u64().unwrap() as usize
    };
    let mut edits: Vec<(usize, usize, String)> = edits
        .as_array()
        .expect("a list of edits")
        .iter()
        .map(|e| {
            (
                offset(&e["range"]["start"]),
                offset(&e["range"]["end"]),
                e["newText"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (start, end, new) in edits {
        out.replace_range(start..end, &new);
    }
    out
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
    assert_eq!(apply_utf8_edits(text, &edits), formatted, "{edits}");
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
    let partly = apply_utf8_edits(text, &edits);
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
