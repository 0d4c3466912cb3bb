//! `pfman-tests`: the end-to-end test harness and the tests that drive the project
//! as a user does.
//!
//! Entry points (for the tests here and in the binaries' own packages):
//! - [`workspace_root`], [`scratch_dir`]: where the repository is, and a fresh empty
//!   folder for a test's files.
//! - [`run`] / [`Run`]: runs a binary, captures its exit status and output as text.
//! - [`diagnostics_doc`]: parses `docs/diagnostics.md` into its entries (code, title,
//!   example and the command that runs it).
//!
//! Where the tests live: tests that need a binary live in that binary's package
//! (`crates/pfman-cli/tests/`), because only there does Cargo build the binary
//! before the tests and name it in `CARGO_BIN_EXE_<name>`, for the profile and
//! target folder in use; locating `target/<profile>/pfman` from here could run a
//! stale binary. Those tests use this crate as a dev-dependency. Tests that need no
//! binary (the fixture corpus, the documents' consistency) live in `tests/tests/`.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

pub mod diagnostics_doc;

/// The repository's top folder.
pub fn workspace_root() -> PathBuf {
    // This crate lives in `<root>/tests`.
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.parent().unwrap_or(here).to_path_buf()
}

/// A fresh, empty folder for one test, under `base` (pass `env!("CARGO_TARGET_TMPDIR")`
/// from an integration test, or any folder). `label` names it for whoever looks.
pub fn scratch_dir(base: &Path, label: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let safe: String = label
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let dir = base.join(format!(
        "{safe}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot create scratch folder {}: {e}", dir.display());
    }
    dir
}

/// What a finished process did.
#[derive(Debug)]
pub struct Run {
    /// The exit status; `None` if a signal ended it.
    pub status: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// stdout then stderr.
    pub fn output(&self) -> String {
        format!("{}{}", self.stdout, self.stderr)
    }
}

/// Runs `program` with `args` in `cwd`, with no stdin and no color-forcing
/// environment, and waits for it (at most [`TIMEOUT`]).
pub fn run(program: &Path, args: &[&str], cwd: &Path) -> Run {
    let mut cmd = Command::new(program);
    cmd.args(args);
    finish(&mut cmd, cwd)
}

/// Runs `line` with `sh -c` in `cwd`, with `path_dir` first on `PATH` (so a
/// documented `$ pfman …` line runs the binary under test).
pub fn run_shell(line: &str, cwd: &Path, path_dir: &Path) -> Run {
    let path = match std::env::var_os("PATH") {
        Some(old) => {
            let mut dirs = vec![path_dir.to_path_buf()];
            dirs.extend(std::env::split_paths(&old));
            std::env::join_paths(dirs).unwrap_or(old)
        }
        None => path_dir.as_os_str().to_owned(),
    };
    let mut cmd = Command::new("sh");
    cmd.arg("-c").arg(line).env("PATH", path);
    finish(&mut cmd, cwd)
}

/// Runs a prepared command in `cwd` as [`run`] does (no stdin, output captured,
/// killed after [`TIMEOUT`]): for programs that need environment variables, such
/// as the headless editor probes.
pub fn run_command(cmd: &mut Command, cwd: &Path) -> Run {
    finish(cmd, cwd)
}

/// The value of an editor probe's `== NAME value` line in its output
/// (`editors/nvim/probe.lua`, `editors/emacs/probe.el`).
pub fn probe_value<'a>(out: &'a str, name: &str) -> Option<&'a str> {
    out.lines()
        .find_map(|l| l.strip_prefix("== ")?.strip_prefix(name)?.strip_prefix(' '))
}

/// How long a process under test may run before it is killed and the test fails:
/// a hang is a bug to report, not a reason to stall CI.
pub const TIMEOUT: Duration = Duration::from_secs(120);

fn finish(cmd: &mut Command, cwd: &Path) -> Run {
    cmd.current_dir(cwd)
        .env_remove("CLICOLOR_FORCE")
        .env_remove("FORCE_COLOR")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = match cmd.spawn() {
        Ok(child) => child,
        Err(e) => panic!("cannot run {cmd:?}: {e}"),
    };
    // Drain both pipes while waiting, so a chatty child cannot block on a full pipe.
    let stdout = drain(child.stdout.take());
    let stderr = drain(child.stderr.take());
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() > TIMEOUT => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("{cmd:?} did not finish within {TIMEOUT:?}");
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => panic!("cannot wait for {cmd:?}: {e}"),
        }
    };
    Run {
        status: status.code(),
        stdout: stdout.join().unwrap_or_default(),
        stderr: stderr.join().unwrap_or_default(),
    }
}

fn drain<R: Read + Send + 'static>(pipe: Option<R>) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        if let Some(mut pipe) = pipe {
            let _ = pipe.read_to_end(&mut bytes);
        }
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_captures_status_and_both_streams() {
        let dir = std::env::temp_dir();
        let r = run_shell("echo out; echo err >&2; exit 3", &dir, &dir);
        assert_eq!(r.status, Some(3));
        assert_eq!(r.stdout, "out\n");
        assert_eq!(r.stderr, "err\n");
        assert_eq!(r.output(), "out\nerr\n");
        // More output than a pipe buffer holds does not deadlock.
        let r = run_shell("head -c 1000000 /dev/zero | tr '\\0' x", &dir, &dir);
        assert_eq!((r.status, r.stdout.len()), (Some(0), 1_000_000));
    }

    #[test]
    fn the_workspace_root_is_found() {
        let root = workspace_root();
        assert!(root.join("Cargo.toml").is_file() && root.join("crates").is_dir());
        let a = scratch_dir(&std::env::temp_dir(), "x/y");
        let b = scratch_dir(&std::env::temp_dir(), "x/y");
        assert_ne!(a, b);
        assert!(a.is_dir() && a.file_name().unwrap().to_string_lossy().starts_with("x_y-"));
    }
}
