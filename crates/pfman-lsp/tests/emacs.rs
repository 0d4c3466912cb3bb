//! A real client: headless Emacs with eglot (Debian's `emacs-nox` and `elpa-eglot`,
//! installed by `editors/emacs/install.sh`) drives `pfman-lsp` with the repository's
//! own probe, `editors/emacs/probe.el`. The probe's output is parsed: the server
//! names itself, the pushed diagnostic's code appears at the expected line and UTF-16
//! column (eglot 1.9 offers no other encoding), and the hover on a `varying
//! fixed<16,8>` local shows `varying`, the format, its storage bits and step.
//!
//! Runs with `$PFMAN_EMACS`, else `emacs` on PATH. Without one it says so and passes,
//! unless `PFMAN_REQUIRE_EMACS=1` (what `cargo xtask test` sets after running the
//! installer), when it fails. Nothing outside the repository is looked for.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pfman_tests::probe_value;

mod clients;

fn find_emacs() -> Option<PathBuf> {
    let candidates: Vec<PathBuf> = match std::env::var_os("PFMAN_EMACS") {
        Some(p) => vec![PathBuf::from(p)],
        None => std::env::var_os("PATH")
            .map(|path| {
                std::env::split_paths(&path)
                    .map(|d| d.join("emacs"))
                    .collect()
            })
            .unwrap_or_default(),
    };
    candidates.into_iter().find(|p| {
        Command::new(p)
            .arg("--version")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

fn run_probe(emacs: &Path, probe: &Path, file: &Path, line: u32, col: u32) -> String {
    run_probe_with(emacs, probe, file, (line, col), &[])
}

fn run_probe_with(
    emacs: &Path,
    probe: &Path,
    file: &Path,
    (line, col): (u32, u32),
    env: &[(&str, &str)],
) -> String {
    let mut cmd = Command::new(emacs);
    cmd.envs(env.iter().copied());
    cmd.args(["--batch", "-q", "-l"])
        .arg(probe)
        .env(
            "PROBE_SERVER",
            format!("{} --stdio", env!("CARGO_BIN_EXE_pfman-lsp")),
        )
        .env("PROBE_FILE", file)
        .env("PROBE_LINE", line.to_string())
        .env("PROBE_COL", col.to_string())
        .env("PROBE_TIMEOUT", "20");
    pfman_tests::run_command(&mut cmd, file.parent().unwrap_or(Path::new("."))).output()
}

#[test]
fn emacs_eglot_probe_sees_diagnostics_and_hover() {
    let root = pfman_tests::workspace_root();
    let required = std::env::var("PFMAN_REQUIRE_EMACS").is_ok_and(|v| v == "1");
    let Some(emacs) = find_emacs() else {
        assert!(
            !required,
            "PFMAN_REQUIRE_EMACS=1 but no emacs was found (run editors/emacs/install.sh)"
        );
        eprintln!("skipped: no emacs found (editors/emacs/install.sh installs it)");
        return;
    };
    let probe = root.join("editors").join("emacs").join("probe.el");
    assert!(probe.is_file(), "no probe at {}", probe.display());
    let (file, (hline, hcol), (dline, before)) = clients::shader_in_scratch("emacs");
    // the diagnostic: E0101 at `nothere`, after an emoji on its line (UTF-16 columns)
    let col = before.encode_utf16().count();
    let out = run_probe(&emacs, &probe, &file, hline, hcol);
    let ctx = format!("{}:\n{out}", emacs.display());
    assert_eq!(probe_value(&out, "server"), Some("\"pfman-lsp\""), "{ctx}");
    let diags: Vec<String> = serde_json::from_str(
        probe_value(&out, "diagnostics(push)").unwrap_or_else(|| panic!("no diagnostics: {ctx}")),
    )
    .unwrap_or_else(|e| panic!("diagnostics not JSON ({e}): {ctx}"));
    let want = format!("{dline}:{col}-{dline}:{} sev=1 E0101:", col + 7);
    assert!(
        diags.iter().any(|d| d.starts_with(&want)),
        "no {want:?} in {diags:?}: {ctx}"
    );
    clients::assert_hover_of_w(&out, &ctx);
    clients::assert_definition_line(&out, hline, &ctx);
    assert!(
        out.contains("\n== done\n"),
        "the probe did not finish: {ctx}"
    );
    let emacs_version = probe_value(&out, "emacs").unwrap_or("?");
    let eglot_version = probe_value(&out, "eglot").unwrap_or("?");
    eprintln!("Emacs driven: {emacs_version}, eglot {eglot_version}");
}

/// eglot formats a shader through the server (`eglot-format-buffer`) and ends with
/// the text `pfman fmt` gives.
#[test]
fn emacs_eglot_formats_a_shader() {
    let root = pfman_tests::workspace_root();
    let Some(emacs) = find_emacs() else {
        assert!(
            !std::env::var("PFMAN_REQUIRE_EMACS").is_ok_and(|v| v == "1"),
            "PFMAN_REQUIRE_EMACS=1 but no emacs was found (run editors/emacs/install.sh)"
        );
        eprintln!("skipped: no emacs found (editors/emacs/install.sh installs it)");
        return;
    };
    let probe = root.join("editors").join("emacs").join("probe.el");
    let file = clients::messy_in_scratch("emacs-fmt");
    let out = run_probe_with(&emacs, &probe, &file, (0, 0), &[("PROBE_FORMAT", "1")]);
    let ctx = format!("{}:\n{out}", emacs.display());
    clients::assert_formatted(&out, &ctx);
    assert!(
        out.contains("\n== done\n"),
        "the probe did not finish: {ctx}"
    );
}
