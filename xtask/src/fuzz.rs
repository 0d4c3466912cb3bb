//! `cargo xtask fuzz`: runs the cargo-fuzz targets of `fuzz/` (docs/fuzzing.md),
//! each for a bounded time or number of runs, with libFuzzer's instrumentation but
//! no sanitizer (`--sanitizer none` works on the pinned stable toolchain), and
//! reports each target's executions and speed from libFuzzer's last line
//! (`Done N runs in S second(s)`). Not part of `cargo xtask test` or CI.
//!
//! Each target's corpus grows in `<target dir>/fuzz-corpus/TARGET` (libFuzzer
//! writes new inputs to the first folder it is given), seeded read-only from the
//! committed `fuzz/seeds/TARGET`; a crash is written to `fuzz/artifacts/TARGET/`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

pub const USAGE: &str = "\
  fuzz --smoke          every fuzz target for 60 s (needs `cargo install cargo-fuzz --locked`)
  fuzz [--secs S | --runs N] [TARGET…]
                        the targets named (all by default) for S seconds or N runs each
";

/// What to run.
#[derive(Debug, PartialEq)]
pub struct Plan {
    pub targets: Vec<String>,
    /// libFuzzer's limit: `-max_total_time=S` or `-runs=N`.
    pub limit: String,
}

/// Reads the arguments after `fuzz`.
pub fn parse(args: &[&str]) -> Result<Plan, String> {
    let mut targets = Vec::new();
    let mut limit = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match *a {
            "--smoke" => limit = Some("-max_total_time=60".to_string()),
            "--secs" | "--runs" => {
                let v = it.next().ok_or(format!("{a} needs a number"))?;
                let n: u64 = v
                    .parse()
                    .map_err(|_| format!("{a} needs a number, not `{v}`"))?;
                let flag = if *a == "--secs" {
                    "max_total_time"
                } else {
                    "runs"
                };
                limit = Some(format!("-{flag}={n}"));
            }
            t if !t.starts_with('-') => targets.push(t.to_string()),
            other => return Err(format!("unknown option `{other}`")),
        }
    }
    let limit = limit.ok_or("say how long: --smoke, --secs S or --runs N")?;
    Ok(Plan { targets, limit })
}

/// The fuzz targets: the `[[bin]]` names of `fuzz/Cargo.toml`.
pub fn targets(manifest: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_bin = false;
    for line in manifest.lines().map(str::trim) {
        if line.starts_with('[') {
            in_bin = line == "[[bin]]";
        } else if in_bin && let Some(v) = line.strip_prefix("name = ") {
            out.push(v.trim_matches('"').to_string());
        }
    }
    out
}

/// `(runs, seconds)` from libFuzzer's `Done 1000000 runs in 5 second(s)`.
pub fn done_line(line: &str) -> Option<(u64, u64)> {
    let rest = line.trim().strip_prefix("Done ")?;
    let mut w = rest.split_whitespace();
    let runs = w.next()?.parse().ok()?;
    (w.next()? == "runs" && w.next()? == "in").then_some(())?;
    let secs = w.next()?.parse().ok()?;
    Some((runs, secs))
}

fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("fuzz/target"))
}

pub fn run(root: &Path, args: &[&str]) -> ExitCode {
    let plan = match parse(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("xtask fuzz: {e}\n\nusage:\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let manifest = std::fs::read_to_string(root.join("fuzz/Cargo.toml")).unwrap_or_default();
    let all = targets(&manifest);
    let chosen = if plan.targets.is_empty() {
        all.clone()
    } else {
        plan.targets.clone()
    };
    if let Some(t) = chosen.iter().find(|t| !all.contains(t)) {
        eprintln!(
            "xtask fuzz: no target `{t}` in fuzz/Cargo.toml (there are: {})",
            all.join(", ")
        );
        return ExitCode::from(2);
    }
    let probe = Command::new("cargo").args(["fuzz", "--version"]).output();
    if !probe.is_ok_and(|o| o.status.success()) {
        eprintln!(
            "xtask fuzz: cargo-fuzz is not installed; run `cargo install cargo-fuzz --locked`"
        );
        return ExitCode::from(2);
    }
    let mut results = Vec::new();
    for t in &chosen {
        let corpus = target_dir(root).join("fuzz-corpus").join(t);
        let _ = std::fs::create_dir_all(&corpus);
        let seeds = root.join("fuzz/seeds").join(t);
        println!("== fuzz {t} ({})", plan.limit);
        let mut cmd = Command::new("cargo");
        cmd.args(["fuzz", "run", "--sanitizer", "none", t])
            .arg(&corpus)
            .arg(&seeds)
            .args(["--", &plan.limit])
            .current_dir(root)
            .stdout(Stdio::inherit())
            .stderr(Stdio::piped());
        let mut done = None;
        let status = cmd.spawn().and_then(|mut child| {
            if let Some(err) = child.stderr.take() {
                for line in BufReader::new(err).lines().map_while(Result::ok) {
                    eprintln!("{line}");
                    done = done_line(&line).or(done);
                }
            }
            child.wait()
        });
        let ok = status.is_ok_and(|s| s.success());
        results.push((t.clone(), ok, done));
    }
    println!("== fuzz summary");
    for (t, ok, done) in &results {
        let figures = match done {
            Some((runs, secs)) => {
                format!("{runs} runs in {secs} s ({} exec/s)", runs / (*secs).max(1))
            }
            None => "no run count".to_string(),
        };
        println!("{t}: {} — {figures}", if *ok { "ok" } else { "FAILED" });
    }
    if results.iter().all(|r| r.1) {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments() {
        assert_eq!(
            parse(&["--smoke"]),
            Ok(Plan {
                targets: vec![],
                limit: "-max_total_time=60".into()
            })
        );
        assert_eq!(
            parse(&["--runs", "1000000", "syntax", "asm"]),
            Ok(Plan {
                targets: vec!["syntax".into(), "asm".into()],
                limit: "-runs=1000000".into()
            })
        );
        assert!(parse(&[]).is_err());
        assert!(parse(&["--secs", "x"]).is_err());
        assert!(parse(&["--bogus"]).is_err());
    }

    #[test]
    fn the_fuzz_manifest_names_the_targets() {
        let m = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/Cargo.toml"),
        )
        .expect("fuzz/Cargo.toml");
        let t = targets(&m);
        assert_eq!(t, ["syntax", "check", "lsp", "scene", "asm", "codegen"]);
        for name in &t {
            let seeds = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../fuzz/seeds")
                .join(name);
            let n = std::fs::read_dir(&seeds).map_or(0, |d| d.count());
            assert!(n > 0, "no seeds in {}", seeds.display());
        }
    }

    #[test]
    fn libfuzzer_done_line() {
        assert_eq!(
            done_line("Done 1000000 runs in 5 second(s)"),
            Some((1_000_000, 5))
        );
        assert_eq!(done_line("#2 INITED cov: 10"), None);
    }
}
