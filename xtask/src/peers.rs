//! `cargo xtask bench-peers`: `pfman check` against naga (WGSL) and glslang (GLSL)
//! on the same program ([`crate::peergen`]), at three sizes. Not part of
//! `cargo xtask test` or CI: it installs tools and takes a few minutes.
//!
//! 1. Installs the peers: `cargo install naga-cli --version 30.0.1 --locked`
//!    into `<target dir>/peers` (skipped when a `naga` of that version is there
//!    or on `PATH`), and Debian's `glslang-tools` with `apt-get` (skipped when
//!    `glslangValidator` is on `PATH`). `/usr/bin/time` (Debian's `time`) measures.
//! 2. Builds `pfman` in the release profile.
//! 3. For each size (12k, 49k and 98k pfman lines by default) writes the program
//!    in the three languages under `<target dir>/peers/programs`, and checks that
//!    each checker accepts its file (exit status 0; `pfman check` with no error).
//! 4. Times the checkers interleaved: each round runs every checker once, in an
//!    order that rotates from round to round, so that all of them see the same
//!    load; each run's CPU time (user + system, children included) and peak
//!    resident set come from `/usr/bin/time`. The figures are the medians over
//!    the rounds.
//! 5. Writes the table (median time, lines per second, peak RSS, growth from the
//!    previous size, and pfman's speed and memory against naga's) into
//!    `docs/performance.md`, between the markers of its "against its peers"
//!    section, with the machine (`lscpu`'s model name), the date, the load
//!    average and the commit; `--no-write` only prints it.
//!
//! `--baseline PATH` adds another `pfman` binary (an older build) as a fourth
//! checker, interleaved with the others, for before/after ratios measured side by
//! side.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

use crate::peergen::{self, Lang};

pub const USAGE: &str = "\
  bench-peers [--rounds N] [--sizes L1,L2,…] [--baseline PFMAN] [--no-write]
                        pfman check against naga and glslang (installs them;
                        writes the table into docs/performance.md)
";

const NAGA_VERSION: &str = "30.0.1";
const START: &str = "<!-- bench-peers: start (written by `cargo xtask bench-peers`) -->";
const END: &str = "<!-- bench-peers: end -->";

/// What to run.
#[derive(Debug, PartialEq)]
pub struct Plan {
    pub rounds: usize,
    /// Program sizes in pfman lines.
    pub sizes: Vec<usize>,
    pub baseline: Option<PathBuf>,
    pub write: bool,
}

/// Reads the arguments after `bench-peers`.
pub fn parse(args: &[&str]) -> Result<Plan, String> {
    let mut plan = Plan {
        rounds: 7,
        sizes: vec![12_000, 49_000, 98_000],
        baseline: None,
        write: true,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match *a {
            "--rounds" => {
                let v = it.next().ok_or("--rounds needs a number")?;
                plan.rounds = v
                    .parse()
                    .ok()
                    .filter(|&n| n > 0)
                    .ok_or(format!("--rounds needs a positive number, not `{v}`"))?;
            }
            "--sizes" => {
                let v = it.next().ok_or("--sizes needs a list like 12000,49000")?;
                plan.sizes = v
                    .split(',')
                    .map(|s| s.trim().parse().ok().filter(|&n: &usize| n > 0))
                    .collect::<Option<Vec<_>>>()
                    .ok_or(format!(
                        "--sizes needs positive line counts separated by commas, not `{v}`"
                    ))?;
            }
            "--baseline" => {
                let v = it
                    .next()
                    .ok_or("--baseline needs the path of a pfman binary")?;
                plan.baseline = Some(PathBuf::from(v));
            }
            "--no-write" => plan.write = false,
            other => return Err(format!("unknown option `{other}`")),
        }
    }
    Ok(plan)
}

pub fn run(root: &Path, args: &[&str]) -> ExitCode {
    let plan = match parse(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("xtask bench-peers: {e}\n\nusage:\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    match bench(root, &plan) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask bench-peers: {e}");
            ExitCode::FAILURE
        }
    }
}

/// One program checker, as a command line before the file's path.
struct Checker {
    name: String,
    lang: Lang,
    program: PathBuf,
    args: Vec<String>,
}

/// The median figures of one checker on one program.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// Seconds of CPU (user + system).
    pub cpu: f64,
    /// Peak resident set, KiB.
    pub rss_kib: f64,
}

fn bench(root: &Path, plan: &Plan) -> Result<(), String> {
    let target = target_dir(root);
    let cache = target.join("peers");
    let programs = cache.join("programs");
    std::fs::create_dir_all(&programs)
        .map_err(|e| format!("cannot create {}: {e}", programs.display()))?;
    if !Path::new("/usr/bin/time").is_file() {
        apt_install("time")?;
    }
    let naga = install_naga(&cache)?;
    let glslang = install_glslang()?;
    let pfman = build_pfman(root, &target)?;
    let mut checkers = vec![
        Checker {
            name: "pfman check".into(),
            lang: Lang::Pfman,
            program: pfman,
            args: vec!["check".into()],
        },
        Checker {
            name: format!("naga {NAGA_VERSION} (WGSL)"),
            lang: Lang::Wgsl,
            program: naga,
            args: Vec::new(),
        },
        Checker {
            name: format!("glslangValidator {} (GLSL)", glslang.1),
            lang: Lang::Glsl,
            program: glslang.0,
            args: Vec::new(),
        },
    ];
    if let Some(b) = &plan.baseline {
        checkers.push(Checker {
            name: format!("pfman check, baseline `{}`", b.display()),
            lang: Lang::Pfman,
            program: b.clone(),
            args: vec!["check".into()],
        });
    }
    let load_before = load_average();
    let mut results = Vec::new();
    for &size in &plan.sizes {
        let units = peergen::units_for_lines(size);
        let mut files = Vec::new();
        let mut lines = Vec::new();
        for lang in Lang::ALL {
            let text = peergen::program(lang, units);
            let path = programs.join(format!("peers_{size}.{}", lang.extension()));
            std::fs::write(&path, &text)
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            lines.push((lang, text.lines().count()));
            files.push((lang, path));
        }
        let file_of = |lang: Lang| &files.iter().find(|f| f.0 == lang).unwrap_or(&files[0]).1;
        for c in &checkers {
            accept(c, file_of(c.lang))?;
        }
        eprintln!(
            "size {size}: {units} units; timing {} rounds of {} checkers",
            plan.rounds,
            checkers.len()
        );
        let mut samples: Vec<Vec<Figures>> = vec![Vec::new(); checkers.len()];
        for round in 0..plan.rounds {
            for k in 0..checkers.len() {
                let c = (round + k) % checkers.len();
                let f = time(&checkers[c], file_of(checkers[c].lang))?;
                samples[c].push(f);
            }
        }
        let medians: Vec<Figures> = samples.iter().map(|s| median(s)).collect();
        for (c, m) in checkers.iter().zip(&medians) {
            eprintln!(
                "  {:<40} {:>8.3} s  {:>8.1} MiB",
                c.name,
                m.cpu,
                m.rss_kib / 1024.0
            );
        }
        results.push(SizeResult { lines, medians });
    }
    let load_after = load_average();
    let names: Vec<(String, Lang)> = checkers.iter().map(|c| (c.name.clone(), c.lang)).collect();
    let table = table(&names, &results);
    let machine = machine_name();
    let commit = git(root, &["rev-parse", "--short", "HEAD"]).unwrap_or_else(|| "?".into());
    let dirty = git(root, &["status", "--porcelain", "--untracked-files=no"])
        .is_some_and(|s| !s.is_empty());
    let date = command_output("date", &["-u", "+%Y-%m-%d %H:%M UTC"])
        .map(|d| d.trim().to_string())
        .unwrap_or_default();
    let mut section = String::new();
    let _ = writeln!(
        section,
        "Machine: {machine} (`lscpu`), {} cores, shared with other builds (load average {load_before} \
         before the runs, {load_after} after). {date}, commit `{commit}`{}. {} rounds; each round runs \
         every checker once, in an order that rotates from round to round; the figures are medians \
         of CPU time (user + system) and of peak resident set, from `/usr/bin/time`.\n",
        cores(),
        if dirty {
            " with uncommitted changes"
        } else {
            ""
        },
        plan.rounds,
    );
    section.push_str(&table);
    println!("{section}");
    if plan.write {
        let doc = root.join("docs/performance.md");
        let old = std::fs::read_to_string(&doc)
            .map_err(|e| format!("cannot read {}: {e}", doc.display()))?;
        let new = splice(&old, &section);
        std::fs::write(&doc, new).map_err(|e| format!("cannot write {}: {e}", doc.display()))?;
        eprintln!("wrote the table into {}", doc.display());
    }
    Ok(())
}

/// One size's line counts and medians (in the checkers' order).
pub struct SizeResult {
    pub lines: Vec<(Lang, usize)>,
    pub medians: Vec<Figures>,
}

/// The markdown table of the results: one row per size and checker.
pub fn table(checkers: &[(String, Lang)], results: &[SizeResult]) -> String {
    let mut s = String::from(
        "| pfman lines | checker | lines | CPU time | lines/s | peak RSS | time growth | RSS growth |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for (r, res) in results.iter().enumerate() {
        let pf_lines = lines_of(res, Lang::Pfman);
        for (c, (name, lang)) in checkers.iter().enumerate() {
            let m = res.medians[c];
            let lines = lines_of(res, *lang);
            let growth = |f: fn(&Figures) -> f64| match r.checked_sub(1) {
                Some(p) => format!("{:.2}×", f(&m) / f(&results[p].medians[c])),
                None => "—".to_string(),
            };
            let _ = writeln!(
                s,
                "| {} | {name} | {} | {:.3} s | {} | {:.1} MiB | {} | {} |",
                thousands(pf_lines),
                thousands(lines),
                m.cpu,
                thousands((lines as f64 / m.cpu).round() as usize),
                m.rss_kib / 1024.0,
                growth(|f| f.cpu),
                growth(|f| f.rss_kib),
            );
        }
    }
    s.push_str("\npfman check against naga, in the same run (lines per second, so that the \
                programs' slightly different lengths do not count; peak RSS):\n\n\
                | pfman lines | pfman's speed ÷ naga's | pfman's peak RSS ÷ naga's |\n|---|---|---|\n");
    for res in results {
        let (Some(p), Some(n)) = (
            checkers.iter().position(|c| c.1 == Lang::Pfman),
            checkers.iter().position(|c| c.1 == Lang::Wgsl),
        ) else {
            break;
        };
        let speed = |c: usize, lang: Lang| lines_of(res, lang) as f64 / res.medians[c].cpu;
        let _ = writeln!(
            s,
            "| {} | {:.2}× | {:.2}× |",
            thousands(lines_of(res, Lang::Pfman)),
            speed(p, Lang::Pfman) / speed(n, Lang::Wgsl),
            res.medians[p].rss_kib / res.medians[n].rss_kib,
        );
    }
    if let Some(b) = checkers.iter().skip(1).position(|c| c.1 == Lang::Pfman) {
        let b = b + 1;
        s.push_str(&format!(
            "\n`{}` against `{}`, in the same run:\n\n\
             | pfman lines | speed-up (baseline time ÷ time) | peak RSS ÷ baseline's |\n|---|---|---|\n",
            checkers[0].0, checkers[b].0
        ));
        for res in results {
            let _ = writeln!(
                s,
                "| {} | {:.2}× | {:.2}× |",
                thousands(lines_of(res, Lang::Pfman)),
                res.medians[b].cpu / res.medians[0].cpu,
                res.medians[0].rss_kib / res.medians[b].rss_kib,
            );
        }
    }
    s
}

fn lines_of(res: &SizeResult, lang: Lang) -> usize {
    res.lines.iter().find(|l| l.0 == lang).map_or(0, |l| l.1)
}

/// `12345` → `12,345`.
pub fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, ch) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

/// The medians of CPU time and peak RSS (each on its own).
pub fn median(samples: &[Figures]) -> Figures {
    let pick = |f: fn(&Figures) -> f64| {
        let mut v: Vec<f64> = samples.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => f64::NAN,
            n if !n.is_multiple_of(2) => v[n / 2],
            n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
        }
    };
    Figures {
        cpu: pick(|f| f.cpu),
        rss_kib: pick(|f| f.rss_kib),
    }
}

/// Replaces the text between the markers with `section`, or appends a new
/// section at the end when the markers are not there.
pub fn splice(doc: &str, section: &str) -> String {
    let block = format!("{START}\n{section}{END}");
    match (doc.find(START), doc.find(END)) {
        (Some(a), Some(b)) if a < b => format!("{}{block}{}", &doc[..a], &doc[b + END.len()..]),
        _ => format!(
            "{}\n## pfman check against its peers\n\n\
             `cargo xtask bench-peers` (`xtask/src/peers.rs`; not part of CI).\n\n{block}\n",
            doc.trim_end()
        ),
    }
}

/// Runs `c` on `file` once, untimed, and fails unless it accepts the file.
fn accept(c: &Checker, file: &Path) -> Result<(), String> {
    let out = Command::new(&c.program)
        .args(&c.args)
        .arg(file)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", c.program.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} rejects {} ({}):\n{}{}",
            c.name,
            file.display(),
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(())
}

/// One timed run of `c` on `file` under `/usr/bin/time`.
fn time(c: &Checker, file: &Path) -> Result<Figures, String> {
    let report =
        std::env::temp_dir().join(format!("xtask-bench-peers-{}.time", std::process::id()));
    let status = Command::new("/usr/bin/time")
        .arg("-f")
        .arg("%U %S %M")
        .arg("-o")
        .arg(&report)
        .arg(&c.program)
        .args(&c.args)
        .arg(file)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map_err(|e| format!("cannot run /usr/bin/time: {e}"))?;
    if !status.success() {
        return Err(format!(
            "{} failed on {} ({status})",
            c.name,
            file.display()
        ));
    }
    let text = std::fs::read_to_string(&report)
        .map_err(|e| format!("cannot read {}: {e}", report.display()))?;
    parse_time(&text).ok_or(format!(
        "cannot read /usr/bin/time's report `{}`",
        text.trim()
    ))
}

/// `/usr/bin/time -f "%U %S %M"`'s last line: user and system seconds, KiB.
pub fn parse_time(text: &str) -> Option<Figures> {
    let line = text.lines().rev().find(|l| !l.trim().is_empty())?;
    let v: Vec<f64> = line
        .split_whitespace()
        .map(str::parse)
        .collect::<Result<_, _>>()
        .ok()?;
    match v.as_slice() {
        [user, sys, rss] => Some(Figures {
            cpu: user + sys,
            rss_kib: *rss,
        }),
        _ => None,
    }
}

/// The target folder cargo builds into.
fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
}

/// naga at the pinned version: the cache's, `PATH`'s, or newly installed.
fn install_naga(cache: &Path) -> Result<PathBuf, String> {
    let cached = cache.join("bin/naga");
    for candidate in [cached.clone(), PathBuf::from("naga")] {
        if command_output(&candidate.to_string_lossy(), &["--version"])
            .is_some_and(|v| v.trim() == NAGA_VERSION)
        {
            return Ok(candidate);
        }
    }
    eprintln!(
        "installing naga-cli {NAGA_VERSION} into {}",
        cache.display()
    );
    let status = Command::new(crate::cargo())
        .args([
            "install",
            "naga-cli",
            "--version",
            NAGA_VERSION,
            "--locked",
            "--root",
        ])
        .arg(cache)
        .status()
        .map_err(|e| format!("cannot run cargo install: {e}"))?;
    if !status.success() {
        return Err(format!(
            "`cargo install naga-cli --version {NAGA_VERSION}` failed ({status})"
        ));
    }
    Ok(cached)
}

/// glslangValidator (Debian's `glslang-tools`) and its version.
fn install_glslang() -> Result<(PathBuf, String), String> {
    let version = || {
        command_output("glslangValidator", &["--version"]).and_then(|v| {
            // `Glslang Version: 11:12.0.0`
            let line = v.lines().next()?.to_string();
            Some(line.rsplit(':').next().unwrap_or(&line).trim().to_string())
        })
    };
    if version().is_none() {
        apt_install("glslang-tools")?;
    }
    let v = version().ok_or("glslangValidator is not on PATH after installing glslang-tools")?;
    Ok((PathBuf::from("glslangValidator"), v))
}

fn apt_install(package: &str) -> Result<(), String> {
    eprintln!("installing Debian's {package}");
    let status = Command::new("apt-get")
        .args(["-o", "DPkg::Lock::Timeout=600", "install", "-y", package])
        .status()
        .map_err(|e| format!("cannot run apt-get: {e}"))?;
    if !status.success() {
        return Err(format!(
            "`apt-get install -y {package}` failed ({status}); install it and run again"
        ));
    }
    Ok(())
}

/// Builds `pfman` in the release profile; its path.
fn build_pfman(root: &Path, target: &Path) -> Result<PathBuf, String> {
    let status = Command::new(crate::cargo())
        .args(["build", "--release", "-p", "pfman-cli", "--bin", "pfman"])
        .current_dir(root)
        .status()
        .map_err(|e| format!("cannot run cargo build: {e}"))?;
    if !status.success() {
        return Err(format!("building pfman failed ({status})"));
    }
    Ok(target.join("release/pfman"))
}

fn command_output(program: &str, args: &[&str]) -> Option<String> {
    let out = Command::new(program).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(root)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// `lscpu`'s model name.
fn machine_name() -> String {
    command_output("lscpu", &[])
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Model name:").map(|m| m.trim().to_string()))
        })
        .unwrap_or_else(|| "unknown (no lscpu)".into())
}

fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The one-minute load average.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_parse() {
        assert_eq!(
            parse(&["--rounds", "3", "--sizes", "100,200", "--no-write"]),
            Ok(Plan {
                rounds: 3,
                sizes: vec![100, 200],
                baseline: None,
                write: false,
            })
        );
        assert!(parse(&["--rounds", "0"]).is_err());
        assert!(parse(&["--sizes", "1,x"]).is_err());
        assert!(parse(&["--frob"]).is_err());
    }

    #[test]
    fn time_reports_and_medians() {
        let f = parse_time("Command exited with non-zero status 1\n0.50 0.25 2048\n");
        assert_eq!(
            f,
            Some(Figures {
                cpu: 0.75,
                rss_kib: 2048.0
            })
        );
        assert_eq!(parse_time("garbage"), None);
        let m = median(&[
            Figures {
                cpu: 3.0,
                rss_kib: 1.0,
            },
            Figures {
                cpu: 1.0,
                rss_kib: 5.0,
            },
            Figures {
                cpu: 2.0,
                rss_kib: 3.0,
            },
        ]);
        assert_eq!(
            m,
            Figures {
                cpu: 2.0,
                rss_kib: 3.0
            }
        );
        assert_eq!(thousands(1234567), "1,234,567");
        assert_eq!(thousands(999), "999");
    }

    #[test]
    fn the_section_is_replaced_between_its_markers() {
        let first = splice("# Performance\n\ntext\n", "table 1\n");
        assert!(first.contains("## pfman check against its peers"));
        assert!(first.contains("table 1"));
        let second = splice(&first, "table 2\n");
        assert!(second.contains("table 2"));
        assert!(!second.contains("table 1"));
        assert_eq!(second.matches(START).count(), 1);
        assert!(second.starts_with("# Performance\n\ntext\n"));
    }
}
