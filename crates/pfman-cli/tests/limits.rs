//! The limits of docs/limits.md, and the bugs of issue 17 that broke them, as
//! tests: each input past a limit gets its coded error (or the documented clipped
//! and capped output) from the real binary, run under `prlimit --as` so that an
//! allocation in proportion to a number in the input fails the test instead of
//! the machine.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use pfman_tests::{Run, run_command, scratch_dir};
use serde_json::Value;

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

/// The address space every child gets: what a check of these inputs needs (a
/// few tens of MB in a debug build) with room for glibc's per-thread malloc
/// arenas (64 MiB of address space each) and the emitter's 64 MiB host stack.
/// Far below what the old behaviours asked for (24 GB for `float a[1000000000]`,
/// 2.3 GB for a uniform array of 10^8, gigabytes of pairwise duplicates).
const ADDRESS_SPACE: u64 = 1 << 30;

fn dir(label: &str) -> PathBuf {
    scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label)
}

/// `pfman ARGS` in `dir` under `prlimit --as=ADDRESS_SPACE`.
fn limited(dir: &Path, args: &[&str]) -> Run {
    let mut cmd = Command::new("prlimit");
    cmd.arg(format!("--as={ADDRESS_SPACE}"))
        .arg(pfman())
        .args(args);
    let run = run_command(&mut cmd, dir);
    assert!(
        !run.stderr.contains("prlimit: "),
        "prlimit (util-linux) must be installed for these tests: {}",
        run.stderr
    );
    assert!(
        !run.stderr.contains("memory allocation of") && !run.stderr.contains("panicked"),
        "pfman {args:?} ran out of its {ADDRESS_SPACE} bytes or panicked:\n{}",
        tail(&run.stderr)
    );
    run
}

/// The last lines of a long output, for failure messages.
fn tail(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(20)..].join("\n")
}

fn json(stdout: &str) -> Vec<Value> {
    stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn codes(ds: &[Value]) -> Vec<&str> {
    ds.iter().filter_map(|d| d["code"].as_str()).collect()
}

/// Bug 1: a huge array is E0115 with its place, in `check` and `emit`, before
/// anything is allocated for it (today: "memory allocation of 24000000000 bytes
/// failed", an abort).
#[test]
fn huge_arrays_are_a_coded_error_before_anything_allocates() {
    let d = dir("limits-arrays");
    fs::write(
        d.join("big.pf"),
        "surface s() { float a[1000000000]; }\n\
         surface u() { uniform float b[100000000]; }\n\
         typedef float row[1000];\n\
         surface t() { row m[1000]; }\n\
         float k(float x[65536][1], float y[1][65536]) { return (x * y)[0][0]; }\n",
    )
    .unwrap();
    let run = limited(&d, &["check", "--message-format", "json", "big.pf"]);
    assert_eq!(run.status, Some(1), "{}", tail(&run.stderr));
    let ds = json(&run.stdout);
    assert_eq!(codes(&ds), ["E0115"; 4], "{ds:#?}");
    let lines: Vec<u64> = ds
        .iter()
        .filter_map(|d| d["start"]["line"].as_u64())
        .collect();
    assert_eq!(lines, [1, 2, 4, 5]);
    assert!(ds[0]["message"].as_str().unwrap().contains("1000000000"));
    for shader in ["s", "u"] {
        let run = limited(&d, &["emit", "big.pf", "--shader", shader]);
        assert_eq!(run.status, Some(1), "{}", tail(&run.stderr));
        assert!(run.stderr.contains("error[E0115]"), "{}", run.stderr);
    }
    // a varying array within that bound but past the pixel memory: E0601 at its
    // declaration, found before a field of it is allocated
    fs::write(
        d.join("varying.pf"),
        "surface s(float px_rc_ci[3], float px_rc_s) {\n    float a[60000];\n    a[1] = px_rc_s;\n    px_rc_ci = {a[1], 0, 0};\n}\n",
    )
    .unwrap();
    let run = limited(&d, &["check", "--message-format", "json", "varying.pf"]);
    let ds = json(&run.stdout);
    assert_eq!(codes(&ds), ["E0601"], "{ds:#?}");
    assert_eq!(ds[0]["start"]["line"], 2);
    assert_eq!(ds[0]["start"]["column"], 11);
    assert!(
        ds[0]["message"].as_str().unwrap().contains("1920000 bits"),
        "{ds:#?}"
    );
    // the largest array that is allowed checks, within the same bound
    fs::write(
        d.join("ok.pf"),
        "surface s(float px_rc_ci[3]) { uniform float a[65536]; a[1] = 1; px_rc_ci = {a[1], 0, 0}; }\n",
    )
    .unwrap();
    let run = limited(&d, &["check", "ok.pf"]);
    assert_eq!(run.status, Some(0), "{}", run.stderr);
}

/// A line of `n` unknown characters `c` in a shader, each an E0016.
fn bad_line(c: char, n: usize) -> String {
    let mut s = String::from("float f() { return 1; }\n");
    for _ in 0..n {
        s.push(c);
        s.push(' ');
    }
    s.push('\n');
    s
}

/// Bug 2, terminal side: a 40 KB line with 20k diagnostics prints the first 100,
/// each with its line clipped around the span, then how many it left out (today:
/// every diagnostic reprints the whole line, hundreds of MB).
#[test]
fn long_lines_are_clipped_and_diagnostics_capped_per_file() {
    let d = dir("limits-output");
    let n = 20_000;
    fs::write(d.join("long.pf"), bad_line('@', n)).unwrap();
    let run = limited(&d, &["check", "--color", "never", "long.pf"]);
    assert_eq!(run.status, Some(1));
    let err = &run.stderr;
    assert!(err.len() < 100 * 1_000, "{} bytes of output", err.len());
    assert_eq!(err.matches("error[E0016]").count(), 100, "{}", tail(err));
    assert!(
        err.contains(&format!(
            "note: {} more diagnostics about `long.pf` not shown",
            n - 100
        )),
        "{}",
        tail(err)
    );
    assert!(
        err.contains(&format!("error: found {n} errors; 1 file checked")),
        "{}",
        tail(err)
    );
    // the 100th is at column 199 of line 2: its line is shown from a little before
    assert!(err.contains("long.pf:2:199"), "{}", tail(err));
    let shown = err.lines().rfind(|l| l.starts_with("2 │")).unwrap();
    assert!(
        shown.starts_with("2 │ …") && shown.ends_with('…'),
        "{shown}"
    );
    // --max-diagnostics N shows N; 0 shows all, each line still clipped
    let run = limited(&d, &["check", "--max-diagnostics", "7", "long.pf"]);
    assert_eq!(run.stderr.matches("error[E0016]").count(), 7);
    let n = 5_000;
    fs::write(d.join("long.pf"), bad_line('@', n)).unwrap();
    let run = limited(&d, &["check", "--max-diagnostics", "0", "long.pf"]);
    assert_eq!(run.stderr.matches("error[E0016]").count(), n);
    assert!(!run.stderr.contains("not shown"));
    assert!(run.stderr.len() < n * 1_000, "{} bytes", run.stderr.len());
}

/// Bug 2, JSON side: complete, one object per diagnostic, whatever the count.
/// 40k errors on one line of `é`s: each position used to walk every multi-byte
/// character of its line (quadratic: 87 s for half as many in a debug build,
/// so this one runs past the harness's 120 s timeout); now each takes two
/// binary searches.
#[test]
fn json_output_is_complete_on_a_line_of_multibyte_errors() {
    let d = dir("limits-json");
    let n = 40_000;
    let mut rib = String::from("Format 16 16 1\n");
    rib.push_str(&vec!["é"; n].join(" "));
    rib.push('\n');
    fs::write(d.join("e.rib"), rib).unwrap();
    let run = limited(&d, &["check", "--message-format", "json", "e.rib"]);
    assert_eq!(run.status, Some(1));
    let ds = json(&run.stdout);
    let bad: Vec<&Value> = ds.iter().filter(|d| d["code"] == "E0701").collect();
    assert_eq!(bad.len(), n);
    // columns count characters: the k-th `é` is at column 2k + 1
    for (k, d) in bad.iter().enumerate().step_by(997) {
        assert_eq!(d["start"]["line"], 2);
        assert_eq!(d["start"]["column"].as_u64(), Some(2 * k as u64 + 1), "{d}");
    }
    // the terminal rendering of the same file is capped
    let run = limited(&d, &["check", "e.rib"]);
    assert_eq!(run.stderr.matches("error[E0701]").count(), 100);
}

/// Bug 3: n copies of a function give n - 1 E0306, each pointing at the first
/// definition (today: one per pair, n(n-1)/2: 12.5 million for these 5,000).
#[test]
fn each_duplicate_definition_is_one_diagnostic_pointing_at_the_first() {
    let d = dir("limits-duplicates");
    let n = 5_000;
    let text: String = (0..n).map(|_| "float f(float x) { return x; }\n").collect();
    fs::write(d.join("dup.pf"), text).unwrap();
    let run = limited(&d, &["check", "--message-format", "json", "dup.pf"]);
    assert_eq!(run.status, Some(1), "{}", tail(&run.stderr));
    let ds = json(&run.stdout);
    assert_eq!(ds.len(), n - 1);
    for (i, d) in ds.iter().enumerate() {
        assert_eq!(d["code"], "E0306");
        assert_eq!(d["start"]["line"].as_u64(), Some(i as u64 + 2));
        assert_eq!(d["labels"][0]["start"]["line"], 1, "{d}");
        assert_eq!(d["labels"][0]["message"], "first defined here");
    }
}

/// The largest file: a shader past 16 MiB is E0908 (exit 2), not read whole.
#[test]
fn a_source_file_past_the_largest_size_is_e0908() {
    let d = dir("limits-file");
    fs::write(d.join("big.pf"), vec![b' '; (16 << 20) + 1]).unwrap();
    fs::write(d.join("fits.pf"), vec![b' '; 16 << 20]).unwrap();
    let run = limited(&d, &["check", "--message-format", "json", "big.pf"]);
    assert_eq!(run.status, Some(2));
    assert_eq!(codes(&json(&run.stdout)), ["E0908"]);
    let run = limited(&d, &["check", "fits.pf"]);
    assert_eq!(run.status, Some(0), "{}", run.stderr);
}

/// The deepest nesting: past the parser's depth limit, E0012 once, no stack
/// overflow, however deep the input goes.
#[test]
fn nesting_past_the_depth_limit_is_e0012() {
    let d = dir("limits-depth");
    let depth = 50_000;
    let text = format!(
        "float f() {{ return {}1{}; }}\n{}",
        "(".repeat(depth),
        ")".repeat(depth),
        "float g() {\n".repeat(depth / 10)
    );
    fs::write(d.join("deep.pf"), text).unwrap();
    let run = limited(&d, &["check", "--message-format", "json", "deep.pf"]);
    assert_eq!(run.status, Some(1), "{}", tail(&run.stderr));
    let ds = json(&run.stdout);
    assert!(codes(&ds).contains(&"E0012"), "{:?}", codes(&ds));
    let run = limited(&d, &["check", "deep.pf"]);
    assert!(run.stderr.len() < 200_000, "{} bytes", run.stderr.len());
}

/// `--max-diagnostics` is on every subcommand that prints diagnostics: a stream
/// with many bad lines prints the first N for `pfman run`.
#[test]
fn max_diagnostics_applies_to_run_emit_and_simulate() {
    let d = dir("limits-run");
    let pfs: String = (0..500).map(|i| format!("bogus{i} 1, 2\n")).collect();
    fs::write(d.join("bad.pfs"), pfs).unwrap();
    let run = limited(&d, &["run", "bad.pfs", "--max-diagnostics", "3"]);
    assert_eq!(run.status, Some(1), "{}", tail(&run.stderr));
    let shown = run.stderr.matches("error[").count();
    assert_eq!(shown, 3, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("more diagnostics about `bad.pfs` not shown")
    );
    fs::write(d.join("bad.pf"), bad_line('@', 300)).unwrap();
    let run = limited(&d, &["check", "bad.pf"]);
    assert_eq!(run.status, Some(1));
    assert_eq!(run.stderr.matches("error[E0016]").count(), 100);
    // `emit` of `f` is not stopped by errors outside `f` (issue 14): they are
    // one warning, however many there are
    let run = limited(&d, &["emit", "bad.pf", "--shader", "f"]);
    assert_eq!(run.status, Some(0), "{}", tail(&run.stderr));
    assert_eq!(
        run.stderr.matches("warning[W0737]").count(),
        1,
        "{}",
        run.stderr
    );
    assert!(run.stderr.contains("(and 299 more)"), "{}", run.stderr);
    let run = limited(&d, &["simulate", "missing.rib", "--max-diagnostics", "1"]);
    assert_eq!(run.status, Some(2));
}
