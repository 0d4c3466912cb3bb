//! A reader that goes away (`pfman run x.pfs | head`) ends every subcommand
//! quietly: no panic, no backtrace, the exit status the README's rule gives.
//! Each case spawns the real binary with the pipe it writes to closed before it
//! writes (a panic would be exit status 101).

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pfman_tests::{scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

fn inputs() -> PathBuf {
    let dir = scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "closed-pipe");
    let root = workspace_root();
    fs::copy(root.join("fixtures/shaders/matte.pf"), dir.join("matte.pf")).unwrap();
    fs::copy(root.join("fixtures/sim/sphere.pfs"), dir.join("sphere.pfs")).unwrap();
    fs::write(
        dir.join("broken.pf"),
        (0..2000)
            .map(|i| format!("float f{i}() {{ x = 1 }}\n"))
            .collect::<String>(),
    )
    .unwrap();
    fs::write(
        dir.join("small.rib"),
        "Format 16 16 1\nTranslate 0 0 5\nWorldBegin\nSurface \"matte\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .unwrap();
    dir
}

#[derive(Clone, Copy, Debug)]
enum Closed {
    Stdout,
    Stderr,
}

/// Runs `args` in `dir` with `closed` shut from the start; the status, and what
/// the other stream said.
fn run_closed(dir: &Path, args: &[&str], closed: Closed) -> (Option<i32>, String) {
    let mut child = Command::new(pfman())
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut other = String::new();
    match closed {
        Closed::Stdout => {
            drop(child.stdout.take());
            let _ = child.stderr.take().unwrap().read_to_string(&mut other);
        }
        Closed::Stderr => {
            drop(child.stderr.take());
            let _ = child.stdout.take().unwrap().read_to_string(&mut other);
        }
    }
    (child.wait().unwrap().code(), other)
}

#[test]
fn every_subcommand_ends_quietly_on_a_closed_pipe() {
    let dir = inputs();
    let cases: &[(&[&str], Closed, i32)] = &[
        (&["run", "sphere.pfs"], Closed::Stdout, 0),
        (&["run", "missing.pfs"], Closed::Stderr, 2),
        (
            &["emit", "matte.pf", "--shader", "matte", "--ir"],
            Closed::Stdout,
            0,
        ),
        (
            &["emit", "missing.pf", "--shader", "matte"],
            Closed::Stderr,
            2,
        ),
        (&["simulate", "small.rib", "--stats"], Closed::Stdout, 0),
        (
            &["simulate", "small.rib", "--stats-format", "json"],
            Closed::Stdout,
            0,
        ),
        (&["simulate", "missing.rib"], Closed::Stderr, 2),
        (
            &["check", "--message-format", "json", "broken.pf"],
            Closed::Stdout,
            1,
        ),
        (&["check", "broken.pf"], Closed::Stderr, 1),
        (&["check", "matte.pf"], Closed::Stderr, 0),
        (&["check", "--help"], Closed::Stdout, 0),
        (&["--version"], Closed::Stdout, 0),
        (&["check", "--frobnicate"], Closed::Stderr, 2),
        (
            &["check", "--max-diagnostics", "0", "broken.pf"],
            Closed::Stderr,
            1,
        ),
        (
            &["run", "sphere.pfs", "--debug-pixel", "64,32"],
            Closed::Stdout,
            0,
        ),
        (
            &["run", "sphere.pfs", "-o", "sphere.png"],
            Closed::Stdout,
            0,
        ),
        (
            &["emit", "matte.pf", "--shader", "matte"],
            Closed::Stdout,
            0,
        ),
        (&["emit", "broken.pf", "--shader", "f0"], Closed::Stderr, 1),
        (
            &["simulate", "small.rib", "--debug-pixel", "8,8"],
            Closed::Stdout,
            0,
        ),
        (&["run", "--help"], Closed::Stdout, 0),
        (&["emit", "--help"], Closed::Stdout, 0),
        (&["simulate", "--help"], Closed::Stdout, 0),
        (
            &[
                "tradeoff",
                "small.rib",
                "--variants",
                "e8m23,e8m10",
                "-o",
                "t",
            ],
            Closed::Stdout,
            0,
        ),
        (&["tradeoff", "missing.rib", "-o", "t"], Closed::Stderr, 2),
        (&["tradeoff", "--help"], Closed::Stdout, 0),
        (&["--help"], Closed::Stdout, 0),
        (&[], Closed::Stderr, 2),
    ];
    let mut wrong = Vec::new();
    for (args, closed, status) in cases {
        let (got, other) = run_closed(&dir, args, *closed);
        if got != Some(*status) || other.contains("panicked") || other.contains("RUST_BACKTRACE") {
            wrong.push(format!(
                "{args:?} with {closed:?} closed: expected exit {status}, got {got:?}:\n{other}"
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
}
