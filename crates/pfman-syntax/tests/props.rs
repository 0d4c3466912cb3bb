//! Property tests: on random token soups (drawn from every kind of token, well-
//! and ill-formed) and on random strings and bytes, parsing terminates without
//! panicking, the tree's text is the input, the tree's depth stays bounded, and
//! every error range lies inside the text on character boundaries.

use pfman_syntax::{DEPTH_LIMIT, KEYWORDS, SyntaxKind, TextSize, parse};
use proptest::prelude::*;

/// Names and literals, well- and ill-formed (the keywords and the fixed-text
/// tokens come from the syntax's own table, see [`vocabulary`]).
const NAMES_AND_LITERALS: &[&str] = &[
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
];

/// Trivia and junk.
const TRIVIA_AND_JUNK: &[&str] = &[
    " ", "\n", "\t", "// c\n", "/* c */", "/* open", "@", "#", "é", "\u{0}", ".", "\"C\"",
];

/// One spelling of every token kind, plus malformed ones: every keyword, then
/// names and literals, then every punctuation token, then trivia and junk.
fn vocabulary() -> Vec<&'static str> {
    let punctuation = SyntaxKind::FIXED_TEXT_TOKENS
        .iter()
        .filter(|k| !k.is_keyword())
        .filter_map(|k| k.text());
    KEYWORDS
        .iter()
        .copied()
        .chain(NAMES_AND_LITERALS.iter().copied())
        .chain(punctuation)
        .chain(TRIVIA_AND_JUNK.iter().copied())
        .collect()
}

#[test]
fn vocabulary_spells_every_token_kind() {
    let vocabulary = vocabulary();
    for k in SyntaxKind::FIXED_TEXT_TOKENS {
        assert!(vocabulary.contains(&k.text().unwrap_or("?")), "{k:?}");
    }
    assert!(vocabulary.contains(&"transform_as_texture"));
    assert!(vocabulary.contains(&"%="));
    assert!(vocabulary.contains(&"/* open"));
}

fn soup() -> impl Strategy<Value = String> {
    let token = proptest::sample::select(vocabulary());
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

/// The valid fixtures, to cut and splice.
fn corpus() -> Vec<String> {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/syntax");
    let mut texts: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "pf"))
                .filter_map(|p| std::fs::read_to_string(p).ok())
                .collect()
        })
        .unwrap_or_default();
    texts.sort();
    texts
}

/// A fixture with a random byte range deleted and a random vocabulary token inserted.
fn edited_fixture() -> impl Strategy<Value = String> {
    let texts = corpus();
    let n = texts.len().max(1);
    (
        0..n,
        any::<usize>(),
        0usize..40,
        proptest::sample::select(vocabulary()),
    )
        .prop_map(move |(i, at, len, insert)| {
            let text = texts.get(i).cloned().unwrap_or_default();
            let mut start = if text.is_empty() { 0 } else { at % text.len() };
            while !text.is_char_boundary(start) {
                start -= 1;
            }
            let mut end = (start + len).min(text.len());
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            let mut out = text;
            out.replace_range(start..end, insert);
            out
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn edited_fixtures(text in edited_fixture()) {
        check(&text)?;
    }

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
