//! What the headless editor tests (`nvim.rs`, `emacs.rs`) share: the shader they
//! open and the checks of what their probe printed for hover and definition.
#![allow(dead_code)] // each test file uses its own part

use pfman_tests::probe_value;
use serde_json::Value;

/// The shader both editors open: a varying `fixed<16,8>` local `w` to hover, and an
/// undefined name after an emoji (UTF-16 columns) for E0101.
pub const SHADER: &str = include_str!("../data/shader.pf");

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
