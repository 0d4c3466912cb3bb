//! A real client: headless Neovim (Debian's 0.7 and PyPI's 0.12, installed by
//! `editors/nvim/install.sh`) drives `pfman-lsp` with the repository's own probe,
//! `editors/nvim/probe.lua`. The probe exits 0 even when nothing came back, so its
//! output is parsed: the negotiated position encoding must be the one that Neovim
//! version offers, the diagnostic's code must appear at the expected line and column
//! (in that encoding), and the hover on a `varying fixed<16,8>` local must show
//! `varying`, the format, its storage bits and step.
//!
//! Runs for every Neovim found: `$PFMAN_NVIM` (paths separated by `:`), else
//! `/usr/bin/nvim`, `nvim` on PATH and `target/nvim/venv/**/nvim`. With none found
//! it says so and passes, unless `PFMAN_REQUIRE_NVIM=1` (what `cargo xtask test` sets
//! after running the installer), when it fails. The probe is always the one in this
//! repository: nothing outside it is looked for.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use pfman_tests::probe_value;
use serde_json::Value;

mod clients;

fn find_nvims(root: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = Vec::new();
    if let Ok(list) = std::env::var("PFMAN_NVIM") {
        out.extend(list.split(':').filter(|s| !s.is_empty()).map(PathBuf::from));
    } else {
        out.push(PathBuf::from("/usr/bin/nvim"));
        if let Some(path) = std::env::var_os("PATH") {
            out.extend(std::env::split_paths(&path).map(|d| d.join("nvim")));
        }
        let mut stack = vec![root.join("target").join("nvim")];
        while let Some(d) = stack.pop() {
            let Ok(rd) = std::fs::read_dir(&d) else {
                continue;
            };
            for e in rd.flatten() {
                let p = e.path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.file_name().is_some_and(|n| n == "nvim") {
                    out.push(p);
                }
            }
        }
    }
    // one of each version (a wrapper script and the binary it runs count once)
    let mut seen: Vec<String> = Vec::new();
    out.retain(|p| {
        let Ok(o) = Command::new(p)
            .arg("--version")
            .stdin(Stdio::null())
            .stderr(Stdio::null())
            .output()
        else {
            return false;
        };
        let v = String::from_utf8_lossy(&o.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .to_string();
        if !o.status.success() || v.is_empty() || seen.contains(&v) {
            return false;
        }
        seen.push(v);
        true
    });
    out
}

/// The probe script, `editors/nvim/probe.lua` in this repository.
fn probe_path(root: &Path) -> PathBuf {
    root.join("editors").join("nvim").join("probe.lua")
}

fn run_probe(nvim: &Path, probe: &Path, file: &Path, line: u32, col: u32) -> String {
    run_probe_for(
        nvim,
        probe,
        file,
        (line, col),
        "hover,definition,completion,semanticTokens",
    )
}

fn run_probe_for(
    nvim: &Path,
    probe: &Path,
    file: &Path,
    (line, col): (u32, u32),
    requests: &str,
) -> String {
    let mut cmd = Command::new(nvim);
    cmd.args(["--headless", "--clean", "-c"])
        .arg(format!("luafile {}", probe.display()))
        .env(
            "PROBE_SERVER",
            format!("{} --stdio", env!("CARGO_BIN_EXE_pfman-lsp")),
        )
        .env("PROBE_FILE", file)
        .env("PROBE_LINE", line.to_string())
        .env("PROBE_COL", col.to_string())
        .env("PROBE_TIMEOUT", "20000")
        .env("PROBE_REQUESTS", requests);
    pfman_tests::run_command(&mut cmd, file.parent().unwrap_or(Path::new("."))).output()
}

/// `(major, minor)` from the probe's `== nvim X.Y.Z` line.
fn version(out: &str) -> Option<(u32, u32)> {
    let v = probe_value(out, "nvim")?;
    let mut it = v.trim().split('.').map(|x| x.parse::<u32>().ok());
    Some((it.next()??, it.next()??))
}

#[test]
fn neovim_probe_sees_diagnostics_and_hover() {
    let root = pfman_tests::workspace_root();
    let required = std::env::var("PFMAN_REQUIRE_NVIM").is_ok_and(|v| v == "1");
    let nvims = find_nvims(&root);
    if nvims.is_empty() {
        assert!(
            !required,
            "PFMAN_REQUIRE_NVIM=1 but no nvim was found (run editors/nvim/install.sh)"
        );
        eprintln!("skipped: no nvim found (editors/nvim/install.sh installs them)");
        return;
    }
    let probe = probe_path(&root);
    assert!(probe.is_file(), "no probe at {}", probe.display());
    let (file, (hline, hcol), (dline, before)) = clients::shader_in_scratch("nvim");
    let mut versions = Vec::new();
    for nvim in &nvims {
        let out = run_probe(nvim, &probe, &file, hline, hcol);
        let ctx = format!("{}:\n{out}", nvim.display());
        let (major, minor) = version(&out).unwrap_or_else(|| panic!("no server line: {ctx}"));
        versions.push(format!("{major}.{minor}"));
        // 0.7 offers UTF-16 only; later versions offer UTF-8, which the server takes
        let utf8 = (major, minor) > (0, 7);
        assert_eq!(
            probe_value(&out, "encoding"),
            Some(if utf8 { "utf-8" } else { "utf-16" }),
            "negotiated encoding: {ctx}"
        );
        let server: Value = serde_json::from_str(probe_value(&out, "server").unwrap_or("null"))
            .unwrap_or(Value::Null);
        assert_eq!(server["name"], "pfman-lsp", "serverInfo: {ctx}");
        let col = if utf8 {
            before.len()
        } else {
            before.encode_utf16().count()
        };
        let diags = probe_value(&out, "diagnostics(pull)")
            .or_else(|| probe_value(&out, "diagnostics(push)"))
            .unwrap_or_else(|| panic!("no diagnostics step: {ctx}"));
        let diags: Vec<String> = serde_json::from_str(diags)
            .unwrap_or_else(|e| panic!("diagnostics not JSON ({e}): {ctx}"));
        let want = format!("{dline}:{col}-{dline}:{} sev=1 E0101:", col + 7);
        assert!(
            diags.iter().any(|d| d.starts_with(&want)),
            "no {want:?} in {diags:?}: {ctx}"
        );
        if (major, minor) > (0, 7) {
            assert!(
                probe_value(&out, "diagnostics(pull)").is_some(),
                "0.8+ should pull: {ctx}"
            );
            assert!(
                probe_value(&out, "diagnostics(push)").is_none(),
                "pull and push both: {ctx}"
            );
        }
        clients::assert_hover_of_w(&out, &ctx);
        clients::assert_definition_line(&out, hline, &ctx);
        let completion: Value = serde_json::from_str(
            probe_value(&out, "completion").unwrap_or_else(|| panic!("no completion: {ctx}")),
        )
        .unwrap_or_else(|e| panic!("completion not JSON ({e}): {ctx}"));
        // the parameters of `tint` are in scope at the hover position
        assert!(
            completion
                .as_array()
                .is_some_and(|labels| labels.iter().any(|l| l == "Kd")),
            "completion lacks `Kd`: {ctx}"
        );
        assert!(
            out.contains("\n== done\n"),
            "the probe did not finish: {ctx}"
        );
        let tokens: Value =
            serde_json::from_str(probe_value(&out, "semanticTokens").unwrap_or("null"))
                .unwrap_or(Value::Null);
        // five numbers per token; the varying modifier (bit 4) is on some of them
        let data: Vec<u64> = tokens["data"]
            .as_array()
            .map_or(vec![], |a| a.iter().filter_map(Value::as_u64).collect());
        assert!(
            data.len() >= 5 && data.len().is_multiple_of(5),
            "semantic tokens: {ctx}"
        );
        assert!(
            data.chunks(5).any(|t| t[4] & (1 << 4) != 0),
            "no varying modifier: {ctx}"
        );
    }
    eprintln!("Neovim versions driven: {versions:?}");
    if required {
        // both clients the install script provides: push diagnostics and UTF-16 on
        // 0.7, pull diagnostics and UTF-8 on 0.12
        assert!(
            versions.iter().any(|v| v == "0.7"),
            "PFMAN_REQUIRE_NVIM=1 but no Neovim 0.7 ran: {versions:?}"
        );
        assert!(
            versions.iter().any(|v| v.starts_with("0.1")),
            "PFMAN_REQUIRE_NVIM=1 but no Neovim 0.10 or later ran (editors/nvim/install.sh): {versions:?}"
        );
    }
}

/// The nvims to drive, or `None` (the test skips) when there are none and none
/// are required.
fn nvims_or_skip(root: &Path) -> Option<Vec<PathBuf>> {
    let required = std::env::var("PFMAN_REQUIRE_NVIM").is_ok_and(|v| v == "1");
    let nvims = find_nvims(root);
    if nvims.is_empty() {
        assert!(
            !required,
            "PFMAN_REQUIRE_NVIM=1 but no nvim was found (run editors/nvim/install.sh)"
        );
        eprintln!("skipped: no nvim found (editors/nvim/install.sh installs them)");
        return None;
    }
    Some(nvims)
}

fn json_step(out: &str, step: &str, ctx: &str) -> Value {
    let raw = probe_value(out, step).unwrap_or_else(|| panic!("no {step} step: {ctx}"));
    serde_json::from_str(raw).unwrap_or_else(|e| panic!("{step} not JSON ({e}): {ctx}"))
}

/// A fix applied as Neovim applies it, and the file checked again: the E0301
/// fix (the parameter and the result made varying) leaves no diagnostic.
#[test]
fn neovim_applies_a_code_action_and_the_file_checks_clean() {
    let root = pfman_tests::workspace_root();
    let Some(nvims) = nvims_or_skip(&root) else {
        return;
    };
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "nvim-fix");
    let text = "uniform float GAIN = 2;\nfloat scale(uniform float k) { return k * GAIN; }\nsurface t(float px_rc_ci[3], float px_rc_s) {\n    px_rc_ci = px_rc_ci * scale(px_rc_s);\n}\n";
    let file = dir.join("fix.pf");
    std::fs::write(&file, text).unwrap();
    for nvim in &nvims {
        let out = run_probe_for(nvim, &probe_path(&root), &file, (0, 0), "codeAction");
        let ctx = format!("{}:\n{out}", nvim.display());
        assert_eq!(
            probe_value(&out, "codeAction"),
            Some("\"Make parameter `k` and the result of `scale` varying\""),
            "{ctx}"
        );
        let buffer = json_step(&out, "buffer", &ctx);
        assert_eq!(
            buffer[1], "varying float scale(varying float k) { return k * GAIN; }",
            "{ctx}"
        );
        let again = probe_value(&out, "recheck(pull)")
            .or_else(|| probe_value(&out, "recheck(push)"))
            .unwrap_or_else(|| panic!("no recheck: {ctx}"));
        assert_eq!(again, "[]", "the fixed file has no diagnostic: {ctx}");
    }
}

/// What accepting a completion inserts: a snippet for a Neovim that takes
/// them (0.12), one line of plain text for one that does not (0.7).
#[test]
fn neovim_completion_inserts_what_the_client_takes() {
    let root = pfman_tests::workspace_root();
    let Some(nvims) = nvims_or_skip(&root) else {
        return;
    };
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "nvim-complete");
    let text = "surface s(float px_rc_ci[3], float px_rc_p[3]) {\n    il\n}\n";
    let file = dir.join("complete.pf");
    std::fs::write(&file, text).unwrap();
    for nvim in &nvims {
        let out = run_probe_for(nvim, &probe_path(&root), &file, (1, 6), "completionText");
        let ctx = format!("{}:\n{out}", nvim.display());
        let (major, minor) = version(&out).unwrap_or_else(|| panic!("no version: {ctx}"));
        let items = json_step(&out, "completionText", &ctx);
        let item = items
            .as_array()
            .and_then(|a| a.iter().find(|i| i["label"] == "illuminance"))
            .unwrap_or_else(|| panic!("no illuminance: {ctx}"));
        if (major, minor) > (0, 7) {
            assert_eq!(item["format"], 2, "{ctx}");
            assert_eq!(
                item["text"], "illuminance (${1:px_rc_p}) {\n\t$0\n}",
                "{ctx}"
            );
        } else {
            assert_eq!(item["format"], 1, "{ctx}");
            assert_eq!(item["text"], "illuminance (px_rc_p) { }", "{ctx}");
        }
    }
}

/// A scene's shader name goes to the shader the scene binds.
#[test]
fn neovim_goes_from_a_scene_to_its_shader() {
    let root = pfman_tests::workspace_root();
    let Some(nvims) = nvims_or_skip(&root) else {
        return;
    };
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "nvim-scene");
    // the standard matte under a name of its own (a copy named `matte` would
    // shadow the standard one: a note)
    let dull = include_str!("../../../fixtures/shaders/matte.pf").replace("matte(", "dull(");
    std::fs::write(dir.join("dull.pf"), &dull).unwrap();
    let text = "Format 4 4 1\nWorldBegin\n  Surface \"dull\" \"Kd\" [0.5]\n  Sphere 1 -1 1 360\nWorldEnd\n";
    let file = dir.join("scene.rib");
    std::fs::write(&file, text).unwrap();
    let shader_line = dull
        .lines()
        .position(|l| l.starts_with("surface dull("))
        .unwrap();
    for nvim in &nvims {
        let out = run_probe_for(nvim, &probe_path(&root), &file, (2, 12), "definition");
        let ctx = format!("{}:\n{out}", nvim.display());
        let diags = probe_value(&out, "diagnostics(pull)")
            .or_else(|| probe_value(&out, "diagnostics(push)"))
            .unwrap_or_else(|| panic!("no diagnostics: {ctx}"));
        assert_eq!(diags, "[]", "the scene checks clean: {ctx}");
        let def = json_step(&out, "definition", &ctx);
        let loc = if def.is_array() { &def[0] } else { &def };
        assert!(
            loc["uri"].as_str().is_some_and(|u| u.ends_with("/dull.pf")),
            "{ctx}"
        );
        assert_eq!(loc["range"]["start"]["line"], shader_line, "{ctx}");
    }
}

/// Call hierarchy from Neovim: the callers of one overload of `gain`.
#[test]
fn neovim_lists_the_callers_of_an_overload() {
    let root = pfman_tests::workspace_root();
    let Some(nvims) = nvims_or_skip(&root) else {
        return;
    };
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "nvim-calls");
    let text = "float gain(float x, float k) { return x * k; }\nvarying float gain(varying float x, float k) { return x * k; }\nfloat twice(float a) { return gain(a, 2) + gain(a, 3); }\nsurface tint(float px_rc_ci[3], float px_rc_s) {\n    px_rc_ci = px_rc_ci * gain(px_rc_s, 0.5);\n}\n";
    let file = dir.join("calls.pf");
    std::fs::write(&file, text).unwrap();
    for nvim in &nvims {
        // on the uniform overload's name (ASCII: the column is the same in both encodings)
        let out = run_probe_for(nvim, &probe_path(&root), &file, (0, 7), "incomingCalls");
        let ctx = format!("{}:\n{out}", nvim.display());
        let calls = json_step(&out, "incomingCalls", &ctx);
        assert_eq!(
            calls,
            serde_json::json!([{"name": "twice", "line": 2, "calls": 2}]),
            "{ctx}"
        );
    }
}

/// Each Neovim formats a shader through the server (`vim.lsp.buf.format`, or
/// `formatting_sync` on 0.7) and ends with the text `pfman fmt` gives.
#[test]
fn neovim_formats_a_shader() {
    let root = pfman_tests::workspace_root();
    let nvims = find_nvims(&root);
    if nvims.is_empty() {
        assert!(
            !std::env::var("PFMAN_REQUIRE_NVIM").is_ok_and(|v| v == "1"),
            "PFMAN_REQUIRE_NVIM=1 but no nvim was found (run editors/nvim/install.sh)"
        );
        eprintln!("skipped: no nvim found (editors/nvim/install.sh installs them)");
        return;
    }
    let file = clients::messy_in_scratch("nvim-fmt");
    for nvim in &nvims {
        let out = run_probe_for(nvim, &probe_path(&root), &file, (0, 0), "formatting");
        let ctx = format!("{}:\n{out}", nvim.display());
        clients::assert_formatted(&out, &ctx);
        assert!(
            out.contains("\n== done\n"),
            "the probe did not finish: {ctx}"
        );
    }
}

/// Each Neovim sees the errors of a workspace file it has not opened: pushed
/// (0.7) or from `workspace/diagnostic` (0.8+, which pull).
#[test]
fn neovim_sees_errors_of_closed_files() {
    let root = pfman_tests::workspace_root();
    let nvims = find_nvims(&root);
    if nvims.is_empty() {
        assert!(
            !std::env::var("PFMAN_REQUIRE_NVIM").is_ok_and(|v| v == "1"),
            "PFMAN_REQUIRE_NVIM=1 but no nvim was found (run editors/nvim/install.sh)"
        );
        eprintln!("skipped: no nvim found (editors/nvim/install.sh installs them)");
        return;
    }
    let file = clients::messy_in_scratch("nvim-workspace");
    let closed = file.with_file_name("closed.pf");
    std::fs::write(&closed, "float g()\n{\n    return nothere;\n}\n").unwrap();
    let closed_uri = format!("file://{}", closed.display());
    for nvim in &nvims {
        let out = run_probe_for(nvim, &probe_path(&root), &file, (0, 0), "workspace");
        let ctx = format!("{}:\n{out}", nvim.display());
        let found: Value = serde_json::from_str(probe_value(&out, "workspace").unwrap_or("null"))
            .unwrap_or(Value::Null);
        assert_eq!(found[&closed_uri], serde_json::json!(["E0101"]), "{ctx}");
        assert_eq!(
            found.as_object().map(|o| o.len()),
            Some(1),
            "only the closed file with an error: {ctx}"
        );
    }
}

/// Hover on an automatic (bare `fixed`) value in Neovim shows the format chosen
/// for it without a scene, its range and what was assumed.
#[test]
fn neovim_hover_shows_a_chosen_automatic_format() {
    let root = pfman_tests::workspace_root();
    let required = std::env::var("PFMAN_REQUIRE_NVIM").is_ok_and(|v| v == "1");
    let nvims = find_nvims(&root);
    if nvims.is_empty() {
        assert!(!required, "PFMAN_REQUIRE_NVIM=1 but no nvim was found");
        eprintln!("skipped: no nvim found (editors/nvim/install.sh installs them)");
        return;
    }
    let probe = probe_path(&root);
    let dir = pfman_tests::scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), "nvim-auto");
    let file = dir.join("auto.pf");
    let text = "surface a(unsigned fixed px_rc_cs[3], float px_rc_ci[3], float Kd = 0.5) {\n    unsigned fixed c[3] = px_rc_cs * Kd;\n    px_rc_ci = c;\n}\n";
    std::fs::write(&file, text).expect("scratch folder writable");
    let col = text.lines().nth(1).and_then(|l| l.find("c[3]")).expect("c") as u32;
    for nvim in &nvims {
        let out = run_probe_for(nvim, &probe, &file, (1, col), "hover");
        let ctx = format!("{}:\n{out}", nvim.display());
        let hover: Value = serde_json::from_str(
            probe_value(&out, "hover").unwrap_or_else(|| panic!("no hover: {ctx}")),
        )
        .unwrap_or_else(|e| panic!("hover not JSON ({e}): {ctx}"));
        let md = hover["contents"]["value"]
            .as_str()
            .unwrap_or_else(|| panic!("empty hover: {ctx}"));
        for w in [
            "unsigned fixed[3] c",
            "automatic format: chosen **unsigned fixed<",
            "range [0, 0.5]",
            "assumed (no scene)",
        ] {
            assert!(md.contains(w), "hover lacks {w:?}: {ctx}");
        }
    }
}
