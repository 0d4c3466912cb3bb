//! Latency through the real server over stdio, on a 20 000-line file:
//! edit → diagnostics (pull: didChange then textDocument/diagnostic; push: until the
//! publishDiagnostics of that version arrives, debounce included), hover and
//! completion. With `--bench`, also prints p50/p99 over 200 rounds of each.
//! In process: the "make parameter varying" fix (E0301), which checks the files
//! it affects again before it is offered, in a program of 1 and of 301 files
//! (its cost should not grow with files it does not affect).

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use common::{Lsp, pull_utf8, push_utf16};
use criterion::{Criterion, criterion_group, criterion_main};
use serde_json::json;

const URI: &str = "file:///bench/big.pf";
const FUNCTIONS: usize = 2000;

/// 2000 functions of 10 lines: 20 000 lines.
fn big_file() -> String {
    let mut s = String::new();
    for i in 0..FUNCTIONS {
        s.push_str(&format!(
            "varying float f{i}(varying float x, float k) {{\n    float a = x * k;\n    varying fixed<16,8> w = a;\n    if (a > 1) {{\n        a = a - 1;\n    }}\n    a = a + sqrt(x) + {};\n    return a + w;\n}}\n\n",
            i % 7
        ));
    }
    s
}

struct Session {
    lsp: Lsp,
    version: i64,
    /// Line of the literal that edits change (in the middle function).
    edit_line: u32,
}

fn start(pull: bool) -> Session {
    let mut lsp = Lsp::spawn();
    lsp.initialize(if pull { pull_utf8() } else { push_utf16() }, None);
    let text = big_file();
    assert!(text.lines().count() >= 20_000);
    lsp.open(URI, &text);
    let mid = FUNCTIONS / 2;
    let edit_line = (mid * 10 + 6) as u32;
    let mut s = Session {
        lsp,
        version: 1,
        edit_line,
    };
    if pull {
        s.lsp.request(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": URI}}),
        );
    } else {
        s.lsp
            .notification("textDocument/publishDiagnostics", |p| p["version"] == 1)
            .expect("first push");
    }
    s
}

impl Session {
    /// Changes the literal of the middle function (`+ N;`) and waits for diagnostics.
    fn edit_and_diagnose(&mut self, pull: bool) -> Duration {
        self.version += 1;
        let digit = (self.version % 10).to_string();
        // "    a = a + sqrt(x) + N;": the literal is at column 22
        let range = json!({"start": {"line": self.edit_line, "character": 22}, "end": {"line": self.edit_line, "character": 23}});
        let t = Instant::now();
        self.lsp.notify(
            "textDocument/didChange",
            json!({"textDocument": {"uri": URI, "version": self.version}, "contentChanges": [{"range": range, "text": digit}]}),
        );
        if pull {
            let r = self.lsp.request(
                "textDocument/diagnostic",
                json!({"textDocument": {"uri": URI}}),
            );
            assert_eq!(r["items"], json!([]));
        } else {
            let v = self.version;
            self.lsp
                .notification("textDocument/publishDiagnostics", |p| p["version"] == v)
                .expect("push");
        }
        t.elapsed()
    }

    fn request(&mut self, method: &str, line: u32, character: u32) -> Duration {
        let t = Instant::now();
        let r = self.lsp.request(method, json!({"textDocument": {"uri": URI}, "position": {"line": line, "character": character}}));
        assert!(!r.is_null(), "{method} answered nothing");
        t.elapsed()
    }
}

/// The same edits and diagnostics in process, without the protocol (for the ratio).
fn in_process(rounds: usize) -> Vec<Duration> {
    use salsa::Setter as _;
    let mut db = pfman_ide::Database::default();
    let mut text = big_file();
    let file = pfman_ide::SourceFile::new(&db, URI.to_string(), text.clone());
    let program = pfman_ide::Program::new(&db, vec![file]);
    let config = pfman_ide::Config::default();
    pfman_ide::diagnostics(
        &db,
        program,
        file,
        &config,
        &mut pfman_ide::FileRegistry::new(),
    );
    let at = text
        .lines()
        .take(FUNCTIONS / 2 * 10 + 6)
        .map(|l| l.len() + 1)
        .sum::<usize>()
        + 22;
    (0..rounds)
        .map(|i| {
            text.replace_range(at..at + 1, &((i + 2) % 10).to_string());
            let t = Instant::now();
            file.set_text(&mut db).to(text.clone());
            let d = pfman_ide::diagnostics(
                &db,
                program,
                file,
                &config,
                &mut pfman_ide::FileRegistry::new(),
            );
            assert!(d.is_empty());
            t.elapsed()
        })
        .collect()
}

/// A program of `others` unrelated shaders and one with an E0301 call whose fix
/// is offered; returns the database, the program and that file.
fn fix_workspace(
    others: usize,
) -> (
    pfman_ide::Database,
    pfman_ide::Program,
    pfman_ide::SourceFile,
) {
    let db = pfman_ide::Database::default();
    let plastic = include_str!("../../../fixtures/shaders/plastic.pf");
    let mut files: Vec<pfman_ide::SourceFile> = (0..others)
        .map(|i| {
            pfman_ide::SourceFile::new(
                &db,
                format!("s{i}.pf"),
                plastic.replace("plastic(", &format!("plastic{i}(")),
            )
        })
        .collect();
    let fix = pfman_ide::SourceFile::new(
        &db,
        "fix.pf".into(),
        "uniform float GAIN = 2;\nfloat scale(uniform float k) { return k * GAIN; }\nsurface t(float px_rc_ci[3], float px_rc_s) {\n    px_rc_ci = px_rc_ci * scale(px_rc_s);\n}\n".into(),
    );
    files.push(fix);
    let program = pfman_ide::Program::new(&db, files);
    // the program's own check is cached, as in the server
    pfman_hir::check(&db, program);
    (db, program, fix)
}

/// The code actions over the whole of `fix.pf` (one: the E0301 fix).
fn fix_actions(db: &pfman_ide::Database, program: pfman_ide::Program, file: pfman_ide::SourceFile) {
    let all = pfman_ide::TextRange::up_to(pfman_ide::TextSize::of(file.text(db).as_str()));
    let acts = pfman_ide::actions::code_actions(db, program, file, all);
    assert_eq!(acts.len(), 1, "{acts:?}");
}

fn percentiles(name: &str, mut v: Vec<Duration>) {
    v.sort();
    let at = |q: f64| v[((v.len() as f64 - 1.0) * q).round() as usize];
    println!(
        "{name}: p50 {:.2} ms, p99 {:.2} ms ({} rounds)",
        at(0.5).as_secs_f64() * 1e3,
        at(0.99).as_secs_f64() * 1e3,
        v.len()
    );
}

fn bench(c: &mut Criterion) {
    let full = std::env::args().any(|a| a == "--bench");
    let rounds = if full { 200 } else { 3 };
    let mut pull = start(true);
    let mut push = start(false);
    let hover_line = pull.edit_line - 4; // `    varying fixed<16,8> w = a;`
    if full {
        percentiles("in process: set_text → diagnostics", in_process(rounds));
        percentiles(
            "edit → diagnostics (pull)",
            (0..rounds).map(|_| pull.edit_and_diagnose(true)).collect(),
        );
        percentiles(
            "edit → diagnostics (push, 40 ms debounce)",
            (0..rounds).map(|_| push.edit_and_diagnose(false)).collect(),
        );
        percentiles(
            "hover",
            (0..rounds)
                .map(|_| pull.request("textDocument/hover", hover_line, 24))
                .collect(),
        );
        percentiles(
            "completion",
            (0..rounds)
                .map(|_| pull.request("textDocument/completion", hover_line + 1, 4))
                .collect(),
        );
    }
    let mut g = c.benchmark_group("lsp-20k-lines");
    g.sample_size(20);
    g.bench_function("edit-diagnostics-pull", |b| {
        b.iter_custom(|n| (0..n).map(|_| pull.edit_and_diagnose(true)).sum())
    });
    g.bench_function("hover", |b| {
        b.iter_custom(|n| {
            (0..n)
                .map(|_| pull.request("textDocument/hover", hover_line, 24))
                .sum()
        })
    });
    g.bench_function("completion", |b| {
        b.iter_custom(|n| {
            (0..n)
                .map(|_| pull.request("textDocument/completion", hover_line + 1, 4))
                .sum()
        })
    });
    g.finish();
    let mut g = c.benchmark_group("code-action-e0301");
    g.sample_size(10);
    for others in [0, 300] {
        let (db, program, fix) = fix_workspace(others);
        g.bench_function(format!("{} files", others + 1), |b| {
            b.iter(|| fix_actions(&db, program, fix))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
