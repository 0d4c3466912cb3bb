//! The language-server soak: the real `pfman-lsp` binary gets random incremental
//! edits and random requests (hover, completion, definition, references,
//! signature help, semantic tokens, inlay hints, symbols, folding, diagnostics
//! pull) on several documents for a bounded time, from a seeded generator. Then
//! the last diagnostics of each document must equal what `pfman check` says of
//! the final texts (no stale diagnostics), every request must have been answered
//! (a result, or ContentModified for a read overtaken by an edit), and the
//! server must still be running. The server's RSS is sampled from /proc and
//! reported with the counts.
//!
//! `PFMAN_SOAK_SECS` sets the duration (20 s by default), `PFMAN_SOAK_SEED` the
//! seed. Run it by hand with `--nocapture` to see the figures.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::*;
use serde_json::{Value, json};

/// xorshift64*: a small seeded generator (the run is reproducible from its seed).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// What edits insert: pieces of the language, whole and broken, and non-ASCII.
const SNIPPETS: &[&str] = &[
    " ",
    "\n",
    ";",
    "{",
    "}",
    "(",
    ")",
    "x",
    " + 1",
    " * Kd",
    "float t = 0.5;\n",
    "varying float v = px_rc_s;\n",
    "uniform float u = 2;\n",
    "fixed<16,8> w = 1;\n",
    "if (t > 0) { t = t - 1; }\n",
    "while (t < 4) t += 1;\n",
    "return x;",
    "sqrt(",
    "max(1, 2)",
    "nothere",
    "// é → 🎨\n",
    "/* 🎨 */",
    "float helper(float a) { return a * 2; }\n",
    "surface extra(float px_rc_ci[3]) { px_rc_ci = {1, 0, 0}; }\n",
    "px_rc_ci = px_rc_ci * 0.5;\n",
    "float a[4];\n",
    "\"str\"",
    "typedef fixed<8,8> f8;\n",
];

const REQUESTS: &[&str] = &[
    "textDocument/hover",
    "textDocument/completion",
    "textDocument/definition",
    "textDocument/references",
    "textDocument/signatureHelp",
    "textDocument/documentHighlight",
    "textDocument/semanticTokens/full",
    "textDocument/inlayHint",
    "textDocument/documentSymbol",
    "textDocument/foldingRange",
    "textDocument/diagnostic",
];

const CONTENT_MODIFIED: i64 = -32801;

/// The largest a document may grow to (edits then delete more than they add).
const MAX_DOC: usize = 12_000;

struct Doc {
    path: PathBuf,
    uri: String,
    text: String,
    version: i64,
}

/// A char boundary of `text` near `at`.
fn boundary(text: &str, mut at: usize) -> usize {
    at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn position(text: &str, offset: usize) -> Value {
    let (line, character) = utf16_position(text, offset);
    json!({"line": line, "character": character})
}

/// One random incremental edit of `doc`, sent and applied to the local copy.
fn edit(lsp: &mut Lsp, rng: &mut Rng, doc: &mut Doc) {
    let len = doc.text.len();
    let start = boundary(&doc.text, rng.below(len + 1));
    let grow = len < MAX_DOC;
    let (end, insert) = match rng.below(if grow { 4 } else { 2 }) {
        // delete a short stretch
        0 => (boundary(&doc.text, start + rng.below(24)), String::new()),
        // replace a stretch
        1 => (
            boundary(&doc.text, start + rng.below(8)),
            rng.pick(SNIPPETS).to_string(),
        ),
        // insert
        _ => (start, rng.pick(SNIPPETS).to_string()),
    };
    let end = end.max(start);
    let range = json!({"start": position(&doc.text, start), "end": position(&doc.text, end)});
    doc.text.replace_range(start..end, &insert);
    doc.version += 1;
    lsp.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": doc.uri, "version": doc.version},
               "contentChanges": [{"range": range, "text": insert}]}),
    );
}

fn request_params(method: &str, rng: &mut Rng, doc: &Doc) -> Value {
    let td = json!({"uri": doc.uri});
    let at = position(
        &doc.text,
        boundary(&doc.text, rng.below(doc.text.len() + 1)),
    );
    match method {
        "textDocument/references" => {
            json!({"textDocument": td, "position": at, "context": {"includeDeclaration": true}})
        }
        "textDocument/semanticTokens/full"
        | "textDocument/documentSymbol"
        | "textDocument/foldingRange"
        | "textDocument/diagnostic" => json!({"textDocument": td}),
        "textDocument/inlayHint" => json!({"textDocument": td, "range": {
            "start": {"line": 0, "character": 0}, "end": position(&doc.text, doc.text.len())}}),
        _ => json!({"textDocument": td, "position": at}),
    }
}

/// The server's resident set, in KiB (`VmRSS` of /proc/PID/status).
fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn soak_random_edits_and_requests_then_diagnostics_match_check() {
    let secs: u64 = env_or("PFMAN_SOAK_SECS", 20);
    let seed: u64 = env_or("PFMAN_SOAK_SEED", 0x5eed_2026);
    let root = workspace_root();
    let pfman = pfman_bin();
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "soak");
    let dir = dir.canonicalize().expect("scratch folder");
    // four documents: standard shaders and a broken fixture
    let sources = [
        "fixtures/shaders/plastic.pf",
        "fixtures/shaders/matte.pf",
        "fixtures/shaders/spotlight.pf",
        "crates/pfman-lsp/tests/data/shader.pf",
    ];
    let mut docs: Vec<Doc> = sources
        .iter()
        .enumerate()
        .map(|(i, src)| {
            let text = std::fs::read_to_string(root.join(src)).expect("a source");
            let path = dir.join(format!("doc{i}.pf"));
            Doc {
                uri: file_uri(&path),
                path,
                text,
                version: 1,
            }
        })
        .collect();
    let mut rng = Rng(seed | 1);
    let mut lsp = Lsp::spawn();
    let pid = lsp.child.id();
    // UTF-16 positions, pulled diagnostics (as same_as_check's client)
    let caps = json!({"textDocument": {"diagnostic": {"dynamicRegistration": false},
                                       "publishDiagnostics": {"codeDescriptionSupport": true}}});
    lsp.initialize(caps, None);
    for d in &docs {
        lsp.open(&d.uri, &d.text);
    }
    let rss_start = rss_kib(pid).expect("the server's RSS");
    let mut rss_peak = rss_start;
    let mut samples = 1;
    let mut last_sample = Instant::now();
    // the RSS at each tenth of the run, to see whether it levels off
    let mut series: Vec<(u64, u64)> = Vec::new();
    let (mut edits, mut requests, mut modified) = (0usize, 0usize, 0usize);
    let mut by_method: BTreeMap<&str, usize> = BTreeMap::new();
    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(secs) {
        // a burst of edits on one document, then a few requests on any, answered
        // before the next burst (so the queue stays bounded)
        let i = rng.below(docs.len());
        for _ in 0..1 + rng.below(4) {
            edit(&mut lsp, &mut rng, &mut docs[i]);
            edits += 1;
        }
        let mut ids = Vec::new();
        for _ in 0..1 + rng.below(3) {
            let d = &docs[rng.below(docs.len())];
            let method = *rng.pick(REQUESTS);
            let id = lsp.request_async(method, request_params(method, &mut rng, d));
            ids.push((id, method));
        }
        for (id, method) in ids {
            let r = lsp.response(id);
            requests += 1;
            *by_method.entry(method).or_default() += 1;
            if r["error"]["code"] == CONTENT_MODIFIED {
                modified += 1;
            } else {
                assert!(r.get("result").is_some(), "{method} failed: {r}");
            }
        }
        // pushed notifications are not asked for: keep the backlog small
        lsp.backlog.clear();
        if last_sample.elapsed() >= Duration::from_millis(500) {
            let rss = rss_kib(pid).expect("the server is running");
            rss_peak = rss_peak.max(rss);
            samples += 1;
            last_sample = Instant::now();
            let tenth = started.elapsed().as_secs_f64() * 10.0 / secs as f64;
            if tenth as usize > series.len() {
                series.push((started.elapsed().as_secs(), rss));
            }
        }
    }
    assert!(
        lsp.child.try_wait().expect("wait").is_none(),
        "the server died"
    );
    // the last diagnostics of each document against `pfman check` of the texts
    for d in &docs {
        std::fs::write(&d.path, &d.text).expect("write the final text");
    }
    let cli = check_folder(&pfman, &root, &dir);
    let mut served = BTreeMap::new();
    for d in &docs {
        let r = lsp.request(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": d.uri}}),
        );
        server_diags(&r, &d.uri, &d.path, &mut served);
    }
    let rss_end = rss_kib(pid).expect("the server is running");
    rss_peak = rss_peak.max(rss_end);
    let mut with_errors = 0;
    for d in &docs {
        let mut want = cli.get(&d.path).cloned().unwrap_or_default();
        let mut got = served.get(&d.path).cloned().unwrap_or_default();
        want.sort_by_key(|x| (x.2, x.3, x.0.clone(), x.4.clone()));
        got.sort_by_key(|x| (x.2, x.3, x.0.clone(), x.4.clone()));
        assert_eq!(
            got,
            want,
            "{}: the server's last diagnostics (left) and pfman check (right) disagree",
            d.path.display()
        );
        with_errors += usize::from(want.iter().any(|x| x.1 == "error"));
    }
    eprintln!(
        "soak: {secs} s, seed {seed:#x}: {edits} edits, {requests} requests ({modified} ContentModified), \
         {with_errors}/{} documents end with errors; RSS start {} KiB, peak {} KiB, end {} KiB ({samples} samples), \
         (s, KiB) by tenths {series:?}; final sizes {:?} bytes; requests {by_method:?}",
        docs.len(),
        rss_start,
        rss_peak,
        rss_end,
        docs.iter().map(|d| d.text.len()).collect::<Vec<_>>(),
    );
    assert!(edits > 0 && requests > 0);
    // a leak shows as growth without bound; the documents stay under MAX_DOC
    assert!(
        rss_peak < 1 << 20,
        "the server's RSS reached {rss_peak} KiB"
    );
    assert!(lsp.shutdown().success());
}
