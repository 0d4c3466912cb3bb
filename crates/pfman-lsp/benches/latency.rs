//! Latency through the real server over stdio, on a 20 000-line file:
//! edit → diagnostics (pull: didChange then textDocument/diagnostic; push: until the
//! publishDiagnostics of that version arrives, the adaptive debounce included), hover and
//! completion; and the same edit → pull in a workspace of 3,000 files against
//! one of a single file (an edit's cost must not grow with files it does not
//! affect). With `--bench`, also prints p50/p99 over 200 rounds of each.
//! With `PFMAN_LSP_BASELINE=/path/to/an/older/pfman-lsp`, each figure is
//! measured for that build too, its rounds interleaved with this build's (the
//! before/after of docs/performance.md).
//! In process: the "make parameter varying" fix (E0301), which checks the files
//! it affects again before it is offered, in a program of 1 and of 301 files
//! (its cost should not grow with files it does not affect).

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{Lsp, file_uri, pull_utf8, push_utf16};
use criterion::{Criterion, criterion_group, criterion_main};
use serde_json::json;

const URI: &str = "file:///bench/big.pf";
const FUNCTIONS: usize = 2000;

/// 2000 functions of 10 lines: 20 000 lines.
fn big_file() -> String {
    shader("", FUNCTIONS)
}

/// `functions` functions of 10 lines, named `f{prefix}{i}`.
fn shader(prefix: &str, functions: usize) -> String {
    let mut s = String::new();
    for i in 0..functions {
        s.push_str(&format!(
            "varying float f{prefix}{i}(varying float x, float k) {{\n    float a = x * k;\n    varying fixed<16,8> w = a;\n    if (a > 1) {{\n        a = a - 1;\n    }}\n    a = a + sqrt(x) + {};\n    return a + w;\n}}\n\n",
            i % 7
        ));
    }
    s
}

/// A workspace folder of `others` shaders of 30 lines and one of 200 lines,
/// `edited.pf`: the folder, the edited file's URI and its text.
fn workspace(others: usize) -> (PathBuf, String, String) {
    let dir = pfman_tests::scratch_dir(
        Path::new(env!("CARGO_TARGET_TMPDIR")),
        &format!("bench-ws-{others}"),
    );
    for k in 0..others {
        std::fs::write(
            dir.join(format!("w{k:04}.pf")),
            shader(&format!("w{k}_"), 3),
        )
        .expect("write a workspace file");
    }
    let text = shader("e", EDITED_FUNCTIONS);
    let path = dir.join("edited.pf");
    std::fs::write(&path, &text).expect("write the edited file");
    (dir, file_uri(&path), text)
}

/// The functions of the file edited in the workspace benchmark.
const EDITED_FUNCTIONS: usize = 20;

/// A pull session on `edited.pf` of [`workspace`]`(others)`.
fn start_workspace(others: usize, baseline: Option<&Path>) -> Session {
    let (dir, uri, text) = workspace(others);
    start_with(true, baseline, Some(&dir), &uri, &text, EDITED_FUNCTIONS)
}

struct Session {
    lsp: Lsp,
    uri: String,
    version: i64,
    /// Line of the literal that edits change (in the middle function).
    edit_line: u32,
}

/// The server this benchmark runs: this build's, or `PFMAN_LSP_BASELINE`'s.
fn spawn(baseline: Option<&Path>) -> Lsp {
    match baseline {
        Some(p) => Lsp::spawn_program(p, &[]),
        None => Lsp::spawn(),
    }
}

fn start(pull: bool, baseline: Option<&Path>) -> Session {
    let text = big_file();
    assert!(text.lines().count() >= 20_000);
    start_with(pull, baseline, None, URI, &text, FUNCTIONS)
}

/// A session with `text` open as `uri` (`functions` of [`big_file`]'s shape),
/// in the workspace `root` if any.
fn start_with(
    pull: bool,
    baseline: Option<&Path>,
    root: Option<&Path>,
    uri: &str,
    text: &str,
    functions: usize,
) -> Session {
    let mut lsp = spawn(baseline);
    lsp.initialize(if pull { pull_utf8() } else { push_utf16() }, root);
    lsp.open(uri, text);
    let mid = functions / 2;
    let edit_line = (mid * 10 + 6) as u32;
    let mut s = Session {
        lsp,
        uri: uri.to_string(),
        version: 1,
        edit_line,
    };
    if pull {
        s.lsp.request(
            "textDocument/diagnostic",
            json!({"textDocument": {"uri": s.uri}}),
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
            json!({"textDocument": {"uri": self.uri, "version": self.version}, "contentChanges": [{"range": range, "text": digit}]}),
        );
        if pull {
            let r = self.lsp.request(
                "textDocument/diagnostic",
                json!({"textDocument": {"uri": self.uri}}),
            );
            assert_eq!(r["items"], json!([]), "{r}");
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
        let r = self.lsp.request(method, json!({"textDocument": {"uri": self.uri}, "position": {"line": line, "character": character}}));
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

fn median(v: &[Duration]) -> Duration {
    let mut v = v.to_vec();
    v.sort();
    v.get(v.len() / 2).copied().unwrap_or_default()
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

/// `rounds` rounds of `f` on each session, interleaved (one round of each in
/// turn), so that the machine's load falls on all of them alike.
fn interleaved(
    sessions: &mut [Session],
    rounds: usize,
    f: impl Fn(&mut Session) -> Duration,
) -> Vec<Vec<Duration>> {
    let mut out = vec![Vec::with_capacity(rounds); sessions.len()];
    for _ in 0..rounds {
        for (s, v) in sessions.iter_mut().zip(out.iter_mut()) {
            v.push(f(s));
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let full = std::env::args().any(|a| a == "--bench");
    let rounds = if full { 200 } else { 3 };
    let baseline = std::env::var_os("PFMAN_LSP_BASELINE").map(PathBuf::from);
    let builds: Vec<(&str, Option<&Path>)> = match &baseline {
        Some(p) => vec![("this build", None), ("baseline", Some(p.as_path()))],
        None => vec![("this build", None)],
    };
    if full {
        percentiles("in process: set_text → diagnostics", in_process(rounds));
        for (pull, what) in [(true, "pull"), (false, "push, adaptive debounce")] {
            let mut sessions: Vec<Session> = builds.iter().map(|(_, b)| start(pull, *b)).collect();
            let times = interleaved(&mut sessions, rounds, |s| s.edit_and_diagnose(pull));
            for ((name, _), t) in builds.iter().zip(times) {
                percentiles(&format!("edit → diagnostics ({what}), {name}"), t);
            }
        }
        // an edit in a workspace of 3,000 files against one of a single file
        for (name, b) in &builds {
            let ws_rounds = if b.is_some() { rounds / 4 } else { rounds };
            let mut sessions = vec![start_workspace(0, *b), start_workspace(3000, *b)];
            let times = interleaved(&mut sessions, ws_rounds, |s| s.edit_and_diagnose(true));
            let ratio = median(&times[1]).as_secs_f64() / median(&times[0]).as_secs_f64();
            let mut times = times.into_iter();
            percentiles(
                &format!("workspace of 1 file: edit → pull, {name}"),
                times.next().unwrap_or_default(),
            );
            percentiles(
                &format!("workspace of 3,001 files: edit → pull, {name}"),
                times.next().unwrap_or_default(),
            );
            println!("3,001 files / 1 file (medians), {name}: {ratio:.2}×");
        }
    }
    let mut pull = start(true, None);
    let mut push = start(false, None);
    let hover_line = pull.edit_line - 4; // `    varying fixed<16,8> w = a;`
    if full {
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
    g.bench_function("edit-diagnostics-push", |b| {
        b.iter_custom(|n| (0..n).map(|_| push.edit_and_diagnose(false)).sum())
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
    let mut g = c.benchmark_group("lsp-workspace-edit-pull");
    g.sample_size(20);
    for others in [0, 3000] {
        let mut s = start_workspace(others, None);
        g.bench_function(format!("{} files", others + 1), |b| {
            b.iter_custom(|n| (0..n).map(|_| s.edit_and_diagnose(true)).sum())
        });
    }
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
