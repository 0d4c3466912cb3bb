//! Incremental reparsing equals a full parse: random edits (a few bytes
//! deleted, a piece of code or junk inserted, at any character boundary) on the
//! syntax fixtures and the standard shaders, each edit applied to an
//! [`IncrementalParse`] and its tree and errors compared with `parse` of the
//! new text. A fixed edit script also checks that the cheap paths are taken.

use pfman_syntax::parse;
use pfman_syntax::reparse::{IncrementalParse, Reparsed};
use proptest::prelude::*;

/// What an edit inserts: code, pieces of code, and what breaks the lexer.
const PIECES: &[&str] = &[
    "",
    "x",
    "y1",
    "T",
    "7",
    "0.5",
    "1e",
    " ",
    "\n",
    ";",
    "{",
    "}",
    "{ }",
    "(",
    ")",
    "=",
    "==",
    "+",
    ".",
    ",",
    "é",
    "\"",
    "\"s\"",
    "//",
    "/*",
    "*/",
    "if (x) ",
    "else ",
    "do { } until (x);",
    "float y = 2;",
    "return 1;",
    "typedef float T;",
    "extern \"C\" float h(float);",
    "float f2(float a) { return a; }",
    "illuminance (P) { }",
    "fixed<16, 8>",
    "varying",
];

fn corpus() -> Vec<String> {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let mut texts = Vec::new();
    for sub in ["syntax", "shaders"] {
        let mut paths: Vec<_> = std::fs::read_dir(root.join(sub))
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "pf"))
            .collect();
        paths.sort();
        texts.extend(paths.iter().filter_map(|p| std::fs::read_to_string(p).ok()));
    }
    assert!(texts.len() > 20, "{} fixtures", texts.len());
    texts
}

/// An edit: where (a fraction of the text), how many bytes go, what comes in.
type Edit = (f64, usize, &'static str);

fn apply(text: &str, (at, len, piece): Edit) -> String {
    let mut start = ((text.len() as f64) * at) as usize;
    start = start.min(text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let mut end = (start + len).min(text.len());
    while !text.is_char_boundary(end) {
        end += 1;
    }
    let mut out = String::with_capacity(text.len() + piece.len());
    out.push_str(&text[..start]);
    out.push_str(piece);
    out.push_str(&text[end..]);
    out
}

fn edit() -> impl Strategy<Value = Edit> {
    (0.0..1.0f64, 0usize..6, proptest::sample::select(PIECES))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn incremental_equals_full(which in any::<prop::sample::Index>(), edits in proptest::collection::vec(edit(), 1..8)) {
        let corpus = corpus();
        let mut text = corpus[which.index(corpus.len())].clone();
        let mut inc = IncrementalParse::new(&text);
        for e in edits {
            text = apply(&text, e);
            let how = inc.update(&text);
            let full = parse(&text);
            prop_assert_eq!(inc.text(), text.as_str());
            prop_assert_eq!(inc.parse().errors(), full.errors(), "{:?} after {:?}", how, e);
            prop_assert_eq!(inc.parse().green(), full.green(), "{:?} after {:?}", how, e);
        }
    }
}

#[test]
fn typing_in_a_body_takes_the_cheap_paths() {
    let matte = include_str!("../../../fixtures/shaders/plastic.pf");
    let mut text = matte.to_string();
    let mut inc = IncrementalParse::new(&text);
    // type a statement into the body, one character at a time, then delete it
    let at = text.rfind('}').expect("a body");
    let line = "    float k = 1.5 * Ka;\n";
    let mut counts = std::collections::HashMap::new();
    for (i, c) in line.char_indices() {
        text.insert(at + i, c);
        *counts.entry(inc.update(&text)).or_insert(0) += 1;
        assert_eq!(inc.parse(), &parse(&text), "after {:?}", &line[..=i]);
    }
    for _ in 0..line.len() {
        text.remove(at);
        *counts.entry(inc.update(&text)).or_insert(0) += 1;
        assert_eq!(inc.parse(), &parse(&text));
    }
    assert_eq!(text, matte);
    let full = counts.get(&Reparsed::Full).copied().unwrap_or(0);
    let token = counts.get(&Reparsed::Token).copied().unwrap_or(0);
    let block = counts.get(&Reparsed::Block).copied().unwrap_or(0);
    assert_eq!(full, 0, "{counts:?}");
    assert!(token > 10 && block > 10, "{counts:?}");
}
