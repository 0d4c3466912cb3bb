//! Property tests: on random token soups (drawn from every kind of token, well-
//! and ill-formed) and on random strings and bytes, parsing terminates without
//! panicking, the tree's text is the input, the tree's depth stays bounded, and
//! every error range lies inside the text on character boundaries.

use pfman_syntax::{DEPTH_LIMIT, SyntaxKind, TextSize, parse};
use proptest::prelude::*;

/// One spelling of every token kind, plus malformed ones.
const VOCABULARY: &[&str] = &[
    // keywords
    "void",
    "float",
    "fixed",
    "signed",
    "unsigned",
    "uniform",
    "varying",
    "typedef",
    "extern",
    "return",
    "if",
    "else",
    "while",
    "do",
    "until",
    "for",
    "break",
    "continue",
    "illuminance",
    "illuminate",
    "solar",
    "surface",
    "light",
    "primitive",
    "interpolator",
    "image",
    "unit",
    "transform_as_vector",
    "transform_as_normal",
    "transform_as_point",
    "transform_as_plane",
    "transform_as_texture",
    // names (T is typedef'd in some soups)
    "x",
    "y",
    "T",
    "px_rc_cl",
    "f",
    // literals
    "0",
    "42",
    ".5",
    "1.",
    "1e-3",
    "2.5E+10",
    "1e",
    "\"s\"",
    "\"a\\n\"",
    "\"open",
    "\"bad\\q\"",
    "$1",
    "$2",
    "$",
    // punctuation and operators
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ";",
    ",",
    "?",
    ":",
    "++",
    "--",
    "+",
    "-",
    "*",
    "/",
    "%",
    "^",
    "!",
    "&",
    "|",
    "&&",
    "||",
    "<<",
    ">>",
    "<",
    "<=",
    ">",
    ">=",
    "==",
    "!=",
    "=",
    "+=",
    "-=",
    "*=",
    "/=",
    "^=",
    "%=",
    // trivia and junk
    " ",
    "\n",
    "\t",
    "// c\n",
    "/* c */",
    "/* open",
    "@",
    "#",
    "é",
    "\u{0}",
    ".",
    "\"C\"",
];

fn soup() -> impl Strategy<Value = String> {
    let token = proptest::sample::select(VOCABULARY);
    let sep = proptest::sample::select(&[" ", "", "\n"][..]);
    (
        proptest::collection::vec((token, sep), 0..300),
        any::<bool>(),
    )
        .prop_map(|(parts, typedef)| {
            let mut s = String::new();
            if typedef {
                s.push_str("typedef float T[3];\n");
            }
            for (t, sep) in parts {
                s.push_str(t);
                s.push_str(sep);
            }
            s
        })
}

/// A soup that looks more like code: a function around statement-ish pieces.
fn shaped_soup() -> impl Strategy<Value = String> {
    soup().prop_map(|body| format!("surface s(float x) {{ {body} }}\nfloat g() {{ return 1; }}"))
}

fn check(text: &str) -> Result<(), TestCaseError> {
    let p = parse(text);
    let root = p.syntax();
    prop_assert_eq!(root.text().to_string(), text);
    let (mut depth, mut max) = (0usize, 0usize);
    for event in root.preorder_with_tokens() {
        match event {
            rowan::WalkEvent::Enter(_) => {
                depth += 1;
                max = max.max(depth);
            }
            rowan::WalkEvent::Leave(_) => depth -= 1,
        }
    }
    prop_assert!(max <= 4 * DEPTH_LIMIT, "depth {}", max);
    let len = TextSize::of(text);
    for e in p.errors() {
        prop_assert!(e.range.end() <= len, "{:?} beyond {:?}", e, len);
        prop_assert!(text.is_char_boundary(usize::from(e.range.start())));
        prop_assert!(text.is_char_boundary(usize::from(e.range.end())));
        prop_assert!(e.code.starts_with("E00"));
        prop_assert!(pfman_syntax::DIAGNOSTIC_CODES.contains(&e.code));
    }
    // Errors come sorted by position.
    prop_assert!(
        p.errors()
            .windows(2)
            .all(|w| w[0].range.start() <= w[1].range.start())
    );
    // No trivia is ever left out of the tree and no EOF token is in it.
    prop_assert!(
        root.descendants_with_tokens()
            .all(|e| e.kind() != SyntaxKind::EOF)
    );
    // The typed layer never panics on the result.
    for f in p.tree().functions() {
        let _ = (f.name(), f.ret_type(), f.body(), f.params().count());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn token_soups(text in soup()) {
        check(&text)?;
    }

    #[test]
    fn shaped_token_soups(text in shaped_soup()) {
        check(&text)?;
    }

    #[test]
    fn arbitrary_strings(text in ".{0,400}") {
        check(&text)?;
    }

    #[test]
    fn arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        check(&text)?;
    }

    #[test]
    fn ascii_punctuation_storms(text in "[-+*/%^!&|<>=(){}\\[\\];,?:$.\"a1 \n]{0,400}") {
        check(&text)?;
    }
}

#[test]
fn parse_is_deterministic() {
    let text = "surface s(float x) { if (x) { y = (T) x; } }";
    assert_eq!(parse(text), parse(text));
}
