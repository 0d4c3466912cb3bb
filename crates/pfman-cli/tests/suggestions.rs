//! "Did you mean": a mistyped `emit --shader`, `--preset` or `--set` key names the
//! nearest, or lists what exists when nothing is close; all are exit status 2.

use std::fs;
use std::path::Path;

use pfman_tests::{run, scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

/// The `help:` line of the first diagnostic on stderr.
fn help(stderr: &str) -> &str {
    stderr
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("= help: "))
        .unwrap_or("")
}

#[test]
fn emit_names_the_nearest_function_or_lists_them() {
    let dir = scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "suggest-emit");
    fs::copy(
        workspace_root().join("fixtures/shaders/plastic.pf"),
        dir.join("plastic.pf"),
    )
    .unwrap();
    fs::write(
        dir.join("two.pf"),
        "float helper(float x) { return x; }\nsurface matte(float px_rc_ci[3]) { px_rc_ci = {1, 1, 1}; }\n",
    )
    .unwrap();
    let r = run(pfman(), &["emit", "two.pf", "--shader", "mate"], &dir);
    assert_eq!(r.status, Some(2), "{r:?}");
    assert!(
        r.stderr
            .starts_with("error[E0907]: `two.pf` defines no function `mate`"),
        "{r:?}"
    );
    assert_eq!(
        help(&r.stderr),
        "did you mean `matte`? the functions of `two.pf` are: helper, matte",
        "{r:?}"
    );
    // nothing close: the list alone
    let r = run(pfman(), &["emit", "two.pf", "--shader", "spotlight"], &dir);
    assert_eq!(r.status, Some(2), "{r:?}");
    assert_eq!(
        help(&r.stderr),
        "the functions of `two.pf` are: helper, matte",
        "{r:?}"
    );
    // case does not hide a typo
    let r = run(
        pfman(),
        &["emit", "plastic.pf", "--shader", "Plastik"],
        &dir,
    );
    assert!(
        help(&r.stderr).starts_with("did you mean `plastic`?"),
        "{r:?}"
    );
    // a file with no function says so
    fs::write(dir.join("empty.pf"), "// nothing yet\n").unwrap();
    let r = run(pfman(), &["emit", "empty.pf", "--shader", "matte"], &dir);
    assert_eq!(r.status, Some(2), "{r:?}");
    assert!(
        help(&r.stderr).starts_with("`empty.pf` defines no function"),
        "{r:?}"
    );
}

#[test]
fn presets_and_set_keys_name_the_nearest() {
    let root = workspace_root();
    for cmd in [
        &["check", "fixtures/shaders/matte.pf"][..],
        &["run", "fixtures/sim/sphere.pfs"][..],
        &["emit", "fixtures/shaders/matte.pf", "--shader", "matte"][..],
        &["simulate", "fixtures/scenes/matte-sphere.rib"][..],
    ] {
        let mut args = cmd.to_vec();
        args.extend(["--preset", "pxpl6"]);
        let r = run(pfman(), &args, &root);
        assert_eq!(r.status, Some(2), "{args:?}: {r:?}");
        assert!(
            r.stderr.starts_with("error[E0821]: unknown preset `pxpl6`"),
            "{r:?}"
        );
        assert_eq!(
            help(&r.stderr),
            "did you mean `pxpl5`? the presets are: pixelflow, pxpl5",
            "{args:?}"
        );
        let mut args = cmd.to_vec();
        args.extend(["--set", "membits=4096"]);
        let r = run(pfman(), &args, &root);
        assert_eq!(r.status, Some(2), "{args:?}: {r:?}");
        assert!(
            r.stderr.contains("unknown preset figure `membits`"),
            "{r:?}"
        );
        let h = help(&r.stderr);
        assert!(
            h.starts_with("did you mean `mem_bits`? the keys are: cols, rows"),
            "{h}"
        );
    }
    // nothing close: the keys alone
    let r = run(
        pfman(),
        &["check", "fixtures/shaders/matte.pf", "--set", "speed=3"],
        &root,
    );
    assert_eq!(r.status, Some(2), "{r:?}");
    assert!(help(&r.stderr).starts_with("the keys are: cols"), "{r:?}");
}
