//! The exit-code rule of the README's "Exit codes", for every subcommand, with the
//! real binary: 0 done (warnings allowed), 1 the input has errors, 2 the command
//! could not run (bad usage, unknown preset, bad `--set` or option value, missing or
//! unreadable file, missing `--shader`, unwritable output).

use std::fs;
use std::path::{Path, PathBuf};

use pfman_tests::{Run, run, scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

/// A folder holding a clean shader, a broken one, a small scene, a broken scene,
/// a stream that runs and one that does not assemble.
fn inputs(label: &str) -> PathBuf {
    let dir = scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label);
    let root = workspace_root();
    fs::copy(root.join("fixtures/shaders/matte.pf"), dir.join("matte.pf")).unwrap();
    fs::copy(root.join("fixtures/sim/sphere.pfs"), dir.join("sphere.pfs")).unwrap();
    fs::copy(
        root.join("fixtures/sim/no_color.pfs"),
        dir.join("no_color.pfs"),
    )
    .unwrap();
    fs::write(
        dir.join("broken.pf"),
        "surface broken(float px_rc_ci[3]) { px_rc_ci = {1, 0, 0} }\n",
    )
    .unwrap();
    fs::write(
        dir.join("nodefault.pf"),
        "surface nodefault(float Kd, float px_rc_ci[3]) { px_rc_ci[0] = Kd; }\n",
    )
    .unwrap();
    fs::write(
        dir.join("small.rib"),
        "Format 16 16 1\nTranslate 0 0 5\nWorldBegin\nSurface \"matte\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .unwrap();
    fs::write(
        dir.join("bad.rib"),
        "WorldBegin\nSurface \"matte\" \"Kq\" [1]\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .unwrap();
    fs::write(dir.join("bad.pfs"), "frobnicate m[0:8] u.fixed<8,0>\n").unwrap();
    dir
}

fn no_panic(args: &[&str], r: &Run) {
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("RUST_BACKTRACE"),
        "{args:?}: {r:?}"
    );
}

/// Runs every case in `dir` and checks its status and, for an error, that the
/// first diagnostic carries `code`.
fn expect(dir: &Path, cases: &[(&[&str], i32, &str)]) {
    let mut wrong = Vec::new();
    for (args, status, code) in cases {
        let r = run(pfman(), args, dir);
        no_panic(args, &r);
        let tag = format!("[{code}]");
        if r.status != Some(*status) || (!code.is_empty() && !r.stderr.contains(&tag)) {
            wrong.push(format!(
                "{args:?}: expected exit {status} with {tag}, got {:?}:\n{}{}",
                r.status, r.stdout, r.stderr
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
}

#[test]
fn check_follows_the_rule() {
    let dir = inputs("exit-check");
    expect(
        &dir,
        &[
            (&["check", "matte.pf"], 0, ""),
            (&["check", "small.rib"], 0, ""),
            (&["check", "broken.pf"], 1, "E0001"),
            (&["check", "bad.rib"], 1, "E0731"),
            (&["check", "missing.pf"], 2, "E0902"),
            (&["check", "missing.rib"], 2, "E0700"),
            (&["check", "sphere.pfs"], 2, "E0906"),
            (&["check", "--preset", "foo", "matte.pf"], 2, "E0821"),
            (&["check", "--set", "mem_bits=abc", "matte.pf"], 2, "E0821"),
            (&["check", "--set", "bogus=1", "matte.pf"], 2, "E0821"),
            (&["check", "--frobnicate", "matte.pf"], 2, "E0901"),
            (&["check"], 2, "E0901"),
            // the input's errors and a missing file: the command could not do all
            // of its job
            (&["check", "broken.pf", "missing.pf"], 2, "E0902"),
        ],
    );
}

#[test]
fn fmt_follows_the_rule() {
    let dir = inputs("exit-fmt");
    fs::write(dir.join("messy.pf"), "float  half(float x){return x/2;}\n").unwrap();
    expect(
        &dir,
        &[
            (&["fmt", "--check", "matte.pf"], 0, ""),
            // would change: the input's fault
            (&["fmt", "--check", "messy.pf"], 1, ""),
            (&["fmt", "broken.pf"], 1, "E0001"),
            (&["fmt", "--check", "broken.pf"], 1, "E0001"),
            (&["fmt", "missing.pf"], 2, "E0902"),
            (&["fmt", "sphere.pfs"], 2, "E0906"),
            (&["fmt", "--frobnicate", "matte.pf"], 2, "E0901"),
            (&["fmt"], 2, "E0901"),
            (&["fmt", "messy.pf", "missing.pf"], 2, "E0902"),
            // formatted by the case before: clean now
            (&["fmt", "--check", "messy.pf"], 0, ""),
        ],
    );
}

#[test]
fn run_follows_the_rule() {
    let dir = inputs("exit-run");
    expect(
        &dir,
        &[
            (&["run", "sphere.pfs"], 0, ""),
            (&["run", "sphere.pfs", "-o", "sphere.png"], 0, ""),
            (&["run", "bad.pfs"], 1, "E0802"),
            // the stream does not fit pxpl5's pixel memory: the input's fault
            (&["run", "sphere.pfs", "--preset", "pxpl5"], 1, "E0809"),
            (&["run", "missing.pfs"], 2, "E0820"),
            (&["run", "sphere.pfs", "--preset", "foo"], 2, "E0821"),
            (&["run", "sphere.pfs", "--set", "mem_bits=abc"], 2, "E0821"),
            (&["run", "sphere.pfs", "--region", "a,b"], 2, "E0822"),
            (&["run", "sphere.pfs", "--debug-pixel", "x"], 2, "E0822"),
            (
                &["run", "sphere.pfs", "-o", "no/such/folder.png"],
                2,
                "E0823",
            ),
            (&["run", "no_color.pfs", "-o", "no_color.png"], 2, "E0823"),
            (&["run"], 2, "E0901"),
        ],
    );
}

#[test]
fn emit_follows_the_rule() {
    let dir = inputs("exit-emit");
    expect(
        &dir,
        &[
            (&["emit", "matte.pf", "--shader", "matte"], 0, ""),
            (
                &["emit", "nodefault.pf", "--shader", "nodefault"],
                1,
                "E0605",
            ),
            (&["emit", "broken.pf", "--shader", "broken"], 1, "E0001"),
            (&["emit", "matte.pf"], 2, "E0901"),
            (&["emit", "missing.pf", "--shader", "matte"], 2, "E0902"),
            (
                &["emit", "matte.pf", "--shader", "matte", "--preset", "foo"],
                2,
                "E0821",
            ),
            (
                &[
                    "emit",
                    "matte.pf",
                    "--shader",
                    "matte",
                    "--set",
                    "mem_bits=abc",
                ],
                2,
                "E0821",
            ),
        ],
    );
}

#[test]
fn simulate_follows_the_rule() {
    let dir = inputs("exit-simulate");
    expect(
        &dir,
        &[
            (&["simulate", "small.rib"], 0, ""),
            (&["simulate", "bad.rib"], 1, "E0731"),
            (&["simulate", "small.rib", "--preset", "pxpl5"], 1, "E0601"),
            (&["simulate", "missing.rib"], 2, "E0700"),
            (&["simulate", "small.rib", "--preset", "foo"], 2, "E0821"),
            (
                &["simulate", "small.rib", "--set", "mem_bits=abc"],
                2,
                "E0821",
            ),
            (&["simulate", "small.rib", "--bit-depth", "12"], 2, "E0822"),
            (
                &["simulate", "small.rib", "--debug-pixel", "99,0"],
                2,
                "E0822",
            ),
            (
                &["simulate", "small.rib", "-o", "no/such/folder.png"],
                2,
                "E0823",
            ),
            (&["simulate", "--frobnicate"], 2, "E0901"),
        ],
    );
    assert!(dir.join("small.png").is_file());
}
