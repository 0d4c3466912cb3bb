//! The standard shaders in `fixtures/shaders/`: all eight are there, documented,
//! parse without errors, and declare every rendering-context parameter they use.

use std::collections::BTreeSet;
use std::fs;

use pfman_tests::workspace_root;

const SHADERS: [&str; 8] = [
    "constant",
    "matte",
    "metal",
    "plastic",
    "ambientlight",
    "distantlight",
    "pointlight",
    "spotlight",
];

fn source(name: &str) -> String {
    let path = workspace_root().join(format!("fixtures/shaders/{name}.pf"));
    fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

/// The text with `//` and `/* */` comments removed.
fn strip_comments(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("//") {
            rest = r.find('\n').map_or("", |i| &r[i..]);
        } else if let Some(r) = rest.strip_prefix("/*") {
            rest = r.find("*/").map_or("", |i| &r[i + 2..]);
        } else {
            let c = rest.chars().next().unwrap_or(' ');
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// The `px_rc_*` names in `text`.
fn context_names(text: &str) -> BTreeSet<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .filter(|w| w.starts_with("px_rc_"))
        .map(str::to_owned)
        .collect()
}

#[test]
fn the_eight_standard_shaders_are_there_and_nothing_else() {
    let dir = workspace_root().join("fixtures/shaders");
    let mut found: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".pf"))
        .collect();
    found.sort();
    let mut expected: Vec<String> = SHADERS.iter().map(|s| format!("{s}.pf")).collect();
    expected.sort();
    assert_eq!(found, expected);
    let readme = fs::read_to_string(dir.join("README.md")).unwrap();
    for s in SHADERS {
        assert!(
            readme.contains(&format!("`{s}.pf`")),
            "fixtures/shaders/README.md omits {s}"
        );
    }
}

#[test]
fn each_shader_parses_without_errors() {
    for name in SHADERS {
        let text = source(name);
        let parse = pfman_syntax::parse(&text);
        let errors: Vec<String> = parse
            .errors()
            .iter()
            .map(|e| format!("{} at {:?}: {}", e.code, e.range, e.message))
            .collect();
        assert!(errors.is_empty(), "{name}.pf: {errors:#?}");
    }
}

#[test]
fn each_shader_is_one_shading_function_declaring_the_context_it_uses() {
    for name in SHADERS {
        let text = strip_comments(&source(name));
        let kind = if name.ends_with("light") {
            "light"
        } else {
            "surface"
        };
        let signature_start = text
            .find(&format!("{kind} {name}("))
            .unwrap_or_else(|| panic!("{name}.pf does not define `{kind} {name}(…)`"));
        let body_start = text[signature_start..]
            .find('{')
            .map(|i| signature_start + i)
            .unwrap_or_else(|| panic!("{name}.pf has no body"));
        let declared = context_names(&text[signature_start..body_start]);
        let used = context_names(&text[body_start..]);
        let undeclared: Vec<&String> = used.difference(&declared).collect();
        assert!(
            undeclared.is_empty(),
            "{name}.pf uses {undeclared:?} without declaring them"
        );
        let unused: Vec<&String> = declared.difference(&used).collect();
        assert!(
            unused.is_empty(),
            "{name}.pf declares {unused:?} and never uses them"
        );
        assert!(!used.is_empty(), "{name}.pf uses no rendering context");
        // Lights write the light color; surfaces write the shaded color and opacity.
        let writes: &[&str] = if kind == "light" {
            &["px_rc_cl"]
        } else {
            &["px_rc_ci", "px_rc_oi"]
        };
        for w in writes {
            assert!(used.contains(*w), "{name}.pf never sets {w}");
        }
    }
}
