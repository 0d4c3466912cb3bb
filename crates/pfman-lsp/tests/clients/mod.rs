//! What the headless editor tests (`nvim.rs`, `emacs.rs`) share: the shader they
//! open and the checks of what their probe printed for hover and definition.
#![allow(dead_code)] // each test file uses its own part

use pfman_tests::probe_value;
use serde_json::Value;

/// The shader both editors open: a varying `fixed<16,8>` local `w` to hover, and an
/// undefined name after an emoji (UTF-16 columns) for E0101.
pub const SHADER: &str = include_str!("../data/shader.pf");

/// Writes [`SHADER`] into a fresh scratch folder named after `label`; returns its
/// path, the hover position `(line, column)` on the local `w` (ASCII before it),
/// and the line of the undefined `nothere` with the text before it on that line
/// (an emoji: its column differs between UTF-8 and UTF-16).
pub fn shader_in_scratch(label: &str) -> (std::path::PathBuf, (u32, u32), (usize, &'static str)) {
    let dir = pfman_tests::scratch_dir(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")), label);
    let file = dir.join("shader.pf");
    std::fs::write(&file, SHADER).expect("scratch folder writable");
    let hover = SHADER
        .lines()
        .enumerate()
        .find_map(|(i, l)| l.find(" w = ").map(|c| (i as u32, c as u32 + 1)))
        .expect("the shader has `w = `");
    let (line, text) = SHADER
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains("nothere"))
        .expect("the shader has `nothere`");
    let before = &text[..text.find("nothere").unwrap_or(0)];
    (file, hover, (line, before))
}

/// The hover over `w` shows its qualifier, format, width and step.
pub fn assert_hover_of_w(out: &str, ctx: &str) {
    let hover: Value = serde_json::from_str(
        probe_value(out, "hover").unwrap_or_else(|| panic!("no hover: {ctx}")),
    )
    .unwrap_or_else(|e| panic!("hover not JSON ({e}): {ctx}"));
    let text = hover["contents"]["value"]
        .as_str()
        .unwrap_or_else(|| panic!("empty hover: {ctx}"));
    for w in [
        "varying signed fixed<16,8> w",
        "17 bits",
        "step 1/256",
        "size 16 · exponent 8",
    ] {
        assert!(text.contains(w), "hover lacks {w:?}: {ctx}");
    }
}

/// The definition the probe got points at line `line` (a location or a list).
pub fn assert_definition_line(out: &str, line: u32, ctx: &str) {
    let def: Value = serde_json::from_str(probe_value(out, "definition").unwrap_or("null"))
        .unwrap_or(Value::Null);
    let start = if def.is_array() {
        &def[0]["range"]["start"]["line"]
    } else {
        &def["range"]["start"]["line"]
    };
    assert_eq!(*start, line, "definition of `w`: {ctx}");
}

/// A shader laid out carelessly, for the formatting step of the editor tests, and
/// what `pfman fmt` makes of it (the server must give the client the same).
pub const MESSY: &str = "// a comment kept\nsurface messy(float px_rc_ci[3],\n  float Kd=0.5){\npx_rc_ci={Kd,Kd,Kd}; // trailing\n}\n";
pub const TIDY: &str = "// a comment kept\nsurface messy(float px_rc_ci[3],\n              float Kd = 0.5)\n{\n    px_rc_ci = {Kd, Kd, Kd}; // trailing\n}\n";

/// Writes [`MESSY`] into a fresh scratch folder named after `label`; returns its path.
pub fn messy_in_scratch(label: &str) -> std::path::PathBuf {
    let dir = pfman_tests::scratch_dir(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")), label);
    let file = dir.join("messy.pf");
    std::fs::write(&file, MESSY).expect("scratch folder writable");
    file
}

/// The buffer text the probe printed after formatting is [`TIDY`].
pub fn assert_formatted(out: &str, ctx: &str) {
    let text: Value = serde_json::from_str(
        probe_value(out, "formatting").unwrap_or_else(|| panic!("no formatting step: {ctx}")),
    )
    .unwrap_or_else(|e| panic!("formatting not JSON ({e}): {ctx}"));
    assert_eq!(text.as_str(), Some(TIDY), "the formatted buffer: {ctx}");
}
