//! Issue 17 bug 3 in the language server: a document with thousands of copies of
//! one function gets one E0306 per copy (each pointing at the first definition),
//! through the same `pfman_ide::diagnostics` entry point `pfman check` uses, in
//! bounded memory (the pairwise check gave n(n-1)/2 and killed the server).

mod common;

use common::{Lsp, pull_utf8};
use serde_json::json;

/// The peak resident memory of process `pid`, in bytes (Linux's `VmHWM`).
fn peak_rss(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .map_or(0, |kb| kb * 1024)
}

#[test]
fn copies_of_a_function_get_one_diagnostic_each() {
    let n = 5_000;
    let uri = "file:///virtual/dup.pf";
    let text: String = (0..n).map(|_| "float f(float x) { return x; }\n").collect();
    let mut lsp = Lsp::spawn();
    lsp.initialize(pull_utf8(), None);
    lsp.open(uri, &text);
    let r = lsp.request(
        "textDocument/diagnostic",
        json!({"textDocument": {"uri": uri}}),
    );
    let items = r["items"].as_array().cloned().unwrap_or_default();
    assert_eq!(
        items.len(),
        n - 1,
        "{}",
        &r.to_string()[..500.min(r.to_string().len())]
    );
    for (i, d) in items.iter().enumerate() {
        assert_eq!(d["code"], "E0306", "{d}");
        assert_eq!(d["range"]["start"]["line"], i + 1, "{d}");
        let first = &d["relatedInformation"][0];
        assert_eq!(first["location"]["range"]["start"]["line"], 0, "{d}");
        assert_eq!(first["message"], "first defined here", "{d}");
    }
    let peak = peak_rss(lsp.child.id());
    assert!(peak < 1 << 30, "the server peaked at {peak} bytes");
    assert!(lsp.shutdown().success());
}
