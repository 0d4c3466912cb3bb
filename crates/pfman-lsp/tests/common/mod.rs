//! A small JSON-RPC client that drives the real `pfman-lsp` binary over stdio.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

pub const TIMEOUT: Duration = Duration::from_secs(30);

pub struct Lsp {
    pub child: Child,
    stdin: Option<ChildStdin>,
    rx: Receiver<Value>,
    next_id: i64,
    /// Notifications and server requests received while waiting for something else.
    pub backlog: Vec<Value>,
}

fn read_message(r: &mut impl BufRead) -> Option<Value> {
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(v) = line.strip_prefix("Content-Length:") {
            len = v.trim().parse::<usize>().ok();
        }
    }
    let mut buf = vec![0; len?];
    r.read_exact(&mut buf).ok()?;
    serde_json::from_slice(&buf).ok()
}

impl Lsp {
    pub fn spawn() -> Lsp {
        Lsp::spawn_with(&[])
    }

    pub fn spawn_with(env: &[(&str, &str)]) -> Lsp {
        Lsp::spawn_program(std::path::Path::new(env!("CARGO_BIN_EXE_pfman-lsp")), env)
    }

    /// Another build of the server (the benchmark compares with an older one).
    pub fn spawn_program(program: &std::path::Path, env: &[(&str, &str)]) -> Lsp {
        let mut child = Command::new(program)
            .arg("--stdio")
            .envs(env.iter().copied())
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start pfman-lsp");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            while let Some(v) = read_message(&mut r) {
                if tx.send(v).is_err() {
                    break;
                }
            }
        });
        let stdin = child.stdin.take();
        Lsp {
            child,
            stdin,
            rx,
            next_id: 1,
            backlog: Vec::new(),
        }
    }

    pub fn send_raw(&mut self, bytes: &[u8]) {
        let s = self.stdin.as_mut().expect("stdin open");
        s.write_all(bytes).expect("write");
        s.flush().expect("flush");
    }

    pub fn send(&mut self, v: &Value) {
        let body = serde_json::to_vec(v).unwrap();
        let mut msg = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
        msg.extend(body);
        self.send_raw(&msg);
    }

    pub fn notify(&mut self, method: &str, params: Value) {
        self.send(&json!({"jsonrpc": "2.0", "method": method, "params": params}));
    }

    /// Sends a request; returns its id.
    pub fn request_async(&mut self, method: &str, params: Value) -> i64 {
        let id = self.next_id;
        self.next_id += 1;
        self.send(&json!({"jsonrpc": "2.0", "id": id, "method": method, "params": params}));
        id
    }

    fn recv(&mut self, deadline: Instant) -> Option<Value> {
        let left = deadline.saturating_duration_since(Instant::now());
        match self.rx.recv_timeout(left) {
            Ok(v) => {
                // answer server requests (registerCapability, …) so the server goes on
                if v.get("method").is_some() && v.get("id").is_some() {
                    let id = v["id"].clone();
                    self.send(&json!({"jsonrpc": "2.0", "id": id, "result": null}));
                }
                Some(v)
            }
            Err(RecvTimeoutError::Timeout) | Err(RecvTimeoutError::Disconnected) => None,
        }
    }

    /// The response to request `id` (the whole message: `result` or `error`).
    pub fn response(&mut self, id: i64) -> Value {
        // answers can come out of order: one may have arrived while waiting for another
        if let Some(i) = self
            .backlog
            .iter()
            .position(|v| v.get("id") == Some(&json!(id)) && v.get("method").is_none())
        {
            return self.backlog.remove(i);
        }
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let v = self
                .recv(deadline)
                .unwrap_or_else(|| panic!("no response to request {id}"));
            if v.get("id") == Some(&json!(id)) && v.get("method").is_none() {
                return v;
            }
            self.backlog.push(v);
        }
    }

    /// Sends a request and returns its `result` (panics on an error response).
    pub fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.request_async(method, params);
        let r = self.response(id);
        assert!(r.get("error").is_none(), "{method} failed: {r}");
        r["result"].clone()
    }

    /// The first notification `method` satisfying `pred` (from the backlog first).
    pub fn notification(&mut self, method: &str, pred: impl Fn(&Value) -> bool) -> Option<Value> {
        if let Some(i) = self
            .backlog
            .iter()
            .position(|v| v["method"] == method && pred(&v["params"]))
        {
            return Some(self.backlog.remove(i)["params"].clone());
        }
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let v = self.recv(deadline)?;
            if v["method"] == method && pred(&v["params"]) {
                return Some(v["params"].clone());
            }
            self.backlog.push(v);
        }
    }

    /// Notifications `method` arriving within `wait` (nothing more is expected).
    pub fn drain(&mut self, method: &str, wait: Duration) -> Vec<Value> {
        let deadline = Instant::now() + wait;
        while let Some(v) = self.recv(deadline) {
            self.backlog.push(v);
        }
        let (keep, out): (Vec<_>, Vec<_>) = std::mem::take(&mut self.backlog)
            .into_iter()
            .partition(|v| v["method"] != method);
        self.backlog = keep;
        out.into_iter().map(|v| v["params"].clone()).collect()
    }

    pub fn initialize(&mut self, capabilities: Value, root: Option<&std::path::Path>) -> Value {
        let root_uri = root.map(file_uri);
        let folders = root_uri.as_ref().map(|u| json!([{"uri": u, "name": "ws"}]));
        let r = self.request(
            "initialize",
            json!({"processId": null, "rootUri": root_uri, "capabilities": capabilities, "workspaceFolders": folders}),
        );
        self.notify("initialized", json!({}));
        r
    }

    pub fn open(&mut self, uri: &str, text: &str) {
        self.notify(
            "textDocument/didOpen",
            json!({"textDocument": {"uri": uri, "languageId": "pfman", "version": 1, "text": text}}),
        );
    }

    /// shutdown + exit; returns the exit status.
    pub fn shutdown(mut self) -> std::process::ExitStatus {
        let r = self.request("shutdown", Value::Null);
        assert!(r.is_null());
        self.notify("exit", Value::Null);
        self.wait_exit()
    }

    pub fn close_stdin(&mut self) {
        self.stdin = None;
    }

    pub fn wait_exit(&mut self) -> std::process::ExitStatus {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(s) = self.child.try_wait().expect("wait") {
                return s;
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("pfman-lsp did not exit");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Lsp {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub fn file_uri(p: &std::path::Path) -> String {
    format!("file://{}", p.display())
}

/// Capabilities of a client that pulls diagnostics and speaks UTF-8.
pub fn pull_utf8() -> Value {
    json!({"general": {"positionEncodings": ["utf-8", "utf-16"]},
           "textDocument": {"diagnostic": {"dynamicRegistration": false},
                            "synchronization": {"didSave": false}},
           "workspace": {"didChangeWatchedFiles": {"dynamicRegistration": true},
                         "diagnostics": {"refreshSupport": true}}})
}

/// Capabilities of a client that wants pushed diagnostics, UTF-16 only.
pub fn push_utf16() -> Value {
    json!({"textDocument": {"publishDiagnostics": {"relatedInformation": true}}})
}

/// `(line, character)` of the first occurrence of `needle` in `text`, plus `shift`
/// characters, counted in UTF-16 units or bytes.
pub fn pos_of(text: &str, needle: &str, shift: usize, utf16: bool) -> (u32, u32) {
    let at = text.find(needle).expect("needle");
    let before = &text[..at];
    let line = before.matches('\n').count() as u32;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col_text = &text[line_start..at];
    let shifted: String = needle.chars().take(shift).collect();
    let col_text = format!("{col_text}{shifted}");
    let col = if utf16 {
        col_text.encode_utf16().count()
    } else {
        col_text.len()
    } as u32;
    (line, col)
}

// What `pfman check` says, stated as the server states it (same_as_check, soak).

pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("workspace root")
}

/// The `pfman` binary, built by Cargo if need be.
pub fn pfman_bin() -> PathBuf {
    if let Some(p) = std::env::var_os("PFMAN_BIN") {
        return PathBuf::from(p);
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "build",
            "-p",
            "pfman-cli",
            "--bin",
            "pfman",
            "--message-format",
            "json-render-diagnostics",
        ])
        .current_dir(workspace_root())
        .output()
        .expect("run cargo build");
    assert!(
        out.status.success(),
        "cargo build -p pfman-cli failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|v| v["reason"] == "compiler-artifact" && v["target"]["name"] == "pfman")
        .find_map(|v| v["executable"].as_str().map(PathBuf::from))
        .expect("cargo reports the pfman executable")
}

/// One diagnostic as both sides can state it: code, severity, range as LSP
/// positions (line, UTF-16 character), message as the editor shows it.
pub type Diag = (String, String, (u32, u32), (u32, u32), String);

/// The LSP position (UTF-16) of byte `offset` of `text`.
pub fn utf16_position(text: &str, offset: usize) -> (u32, u32) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() as u32;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].encode_utf16().count() as u32)
}

/// What the server's message is for a diagnostic of `pfman check`'s JSON: the
/// message, the primary label when it says more, each note and the help.
pub fn editor_message(d: &Value) -> String {
    let mut m = d["message"].as_str().unwrap_or_default().to_string();
    let label = d["label"].as_str().unwrap_or_default();
    if !label.is_empty() && label != m {
        m.push_str(&format!(" ({label})"));
    }
    for n in d["notes"].as_array().into_iter().flatten() {
        m.push_str(&format!("\nnote: {}", n.as_str().unwrap_or_default()));
    }
    if let Some(h) = d["help"].as_str() {
        m.push_str(&format!("\nhelp: {h}"));
    }
    m
}

pub fn severity_name(n: &Value) -> String {
    match n.as_u64() {
        Some(1) => "error",
        Some(2) => "warning",
        Some(3) => "note",
        _ => "?",
    }
    .into()
}

/// What `pfman check FOLDER --message-format json` says, by file.
pub fn check_folder(pfman: &Path, root: &Path, folder: &Path) -> BTreeMap<PathBuf, Vec<Diag>> {
    let out = Command::new(pfman)
        .arg("check")
        .arg(folder)
        .args(["--message-format", "json"])
        .current_dir(root)
        .output()
        .expect("run pfman check");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(0 | 1)),
        "pfman check {} exited with {:?}: {stderr}",
        folder.display(),
        out.status
    );
    let mut by_file: BTreeMap<PathBuf, Vec<Diag>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let d: Value = serde_json::from_str(line).expect("a JSON line");
        let file = d["file"]
            .as_str()
            .unwrap_or_else(|| panic!("a diagnostic about no file: {d}"));
        let path = root.join(file);
        let text = std::fs::read_to_string(&path).expect("the file a diagnostic names");
        let at = |end: &str| {
            let o = d[end]["offset"].as_u64().expect("offset") as usize;
            utf16_position(&text, o)
        };
        by_file.entry(path).or_default().push((
            d["code"].as_str().unwrap_or_default().into(),
            d["severity"].as_str().unwrap_or_default().into(),
            at("start"),
            at("end"),
            editor_message(&d),
        ));
    }
    by_file
}

/// The diagnostics of a `textDocument/diagnostic` answer `r` for `path` (at
/// `uri`), by file, as [`check_folder`] states them.
pub fn server_diags(r: &Value, uri: &str, path: &Path, by_file: &mut BTreeMap<PathBuf, Vec<Diag>>) {
    let items = r["items"].as_array().cloned().unwrap_or_default();
    let pos = |p: &Value| {
        (
            p["line"].as_u64().unwrap_or(u64::MAX) as u32,
            p["character"].as_u64().unwrap_or(u64::MAX) as u32,
        )
    };
    for d in &items {
        // a scene's diagnostic about another file (a shader it binds) sits at
        // the scene's start; its first related location is where it is
        let first = &d["relatedInformation"][0]["location"];
        let (file, range) = if first["uri"].as_str().is_some_and(|u| u != uri)
            && d["range"]["start"] == json!({"line": 0, "character": 0})
            && d["range"]["end"] == d["range"]["start"]
        {
            let u = first["uri"].as_str().unwrap_or_default();
            let p = PathBuf::from(u.strip_prefix("file://").unwrap_or(u));
            (p, &first["range"])
        } else {
            (path.to_path_buf(), &d["range"])
        };
        by_file.entry(file).or_default().push((
            d["code"].as_str().unwrap_or_default().into(),
            severity_name(&d["severity"]),
            pos(&range["start"]),
            pos(&range["end"]),
            d["message"].as_str().unwrap_or_default().into(),
        ));
    }
}
