//! The checker never panics, whatever the text: random token soup and fixtures
//! with random cuts and splices go through the whole pipeline.

use pfman_hir::{Database, Program, SourceFile, check};
use proptest::prelude::*;

const TOKENS: &[&str] = &[
    "float",
    "fixed",
    "<",
    ">",
    "16",
    "8",
    "0.5",
    "0.1",
    "1e3",
    "void",
    "uniform",
    "varying",
    "unsigned",
    "surface",
    "light",
    "typedef",
    "extern",
    "\"C\"",
    "if",
    "else",
    "while",
    "do",
    "until",
    "for",
    "break",
    "continue",
    "return",
    "illuminance",
    "illuminate",
    "solar",
    "px_rc_l",
    "px_rc_cl",
    "px_rc_ci",
    "x",
    "y",
    "f",
    "sin",
    "max",
    "diffuse",
    "printf",
    "\"%f\"",
    "$1",
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ";",
    ",",
    "=",
    "+=",
    "+",
    "-",
    "*",
    "/",
    "%",
    "^",
    "&",
    "|",
    "<<",
    ">>",
    "==",
    "!=",
    "&&",
    "||",
    "!",
    "?",
    ":",
    "++",
    "--",
    "3",
    "-1",
    "PI",
    "Point",
    "\n",
];

fn run(text: &str) -> usize {
    let db = Database::new();
    let f = SourceFile::new(&db, "fuzz.pf".into(), text.to_string());
    let p = Program::new(&db, vec![f]);
    check(&db, p).iter().map(|(_, d)| d.len()).sum()
}

fn fixtures() -> Vec<String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let mut out = Vec::new();
    for sub in ["check", "shaders"] {
        if let Ok(rd) = std::fs::read_dir(dir.join(sub)) {
            for e in rd.flatten() {
                if e.path().extension().is_some_and(|x| x == "pf")
                    && let Ok(t) = std::fs::read_to_string(e.path())
                {
                    out.push(t);
                }
            }
        }
    }
    out.sort();
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn token_soup(toks in proptest::collection::vec(0..TOKENS.len(), 0..120)) {
        let text: Vec<&str> = toks.iter().map(|&i| TOKENS[i]).collect();
        let _ = run(&text.join(" "));
    }

    #[test]
    fn cut_and_spliced_fixtures(which in 0usize..1000, a in 0usize..4000, b in 0usize..4000, c in 0usize..4000) {
        let all = fixtures();
        prop_assume!(!all.is_empty());
        let text = &all[which % all.len()];
        let n = text.len();
        let (a, b, c) = (a % (n + 1), b % (n + 1), c % (n + 1));
        let (lo, hi) = (a.min(b), a.max(b));
        if text.is_char_boundary(lo) && text.is_char_boundary(hi) && text.is_char_boundary(c) {
            // remove [lo, hi) and insert it again at c
            let cut = format!("{}{}", &text[..lo], &text[hi..]);
            let c = c.min(cut.len());
            if cut.is_char_boundary(c) {
                let spliced = format!("{}{}{}", &cut[..c], &text[lo..hi], &cut[c..]);
                let _ = run(&cut);
                let _ = run(&spliced);
            }
        }
    }
}

fn codes(text: &str) -> Vec<String> {
    let db = Database::new();
    let f = SourceFile::new(&db, "p.pf".into(), text.to_string());
    let p = Program::new(&db, vec![f]);
    check(&db, p)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
        .collect()
}

/// Extreme values and shapes get diagnostics, not panics or silent nonsense.
#[test]
fn pathological_inputs() {
    let cases: &[(&str, &[&str])] = &[
        ("", &[]),
        (
            "fixed<99999999999999999999, 0> x;",
            &["E0111", "E0405", "E0405"],
        ),
        ("uniform float a[99999999999] = {1};", &["E0113"]),
        ("float f(float x) { return x[1e30]; }", &["E0123"]),
        ("float f(float x[2]) { return x[1e30]; }", &["E0124"]),
        (
            "typedef float A[3]; typedef A B[2]; typedef B A[4];",
            &["E0104"],
        ),
        (
            "uniform float N = N + 1; float g(float a[N]) { return a[0]; }",
            &["E0405", "E0113"],
        ),
        (
            "float f(fixed<8, -100000000000> x) { return x; }",
            &["E0110"],
        ),
        ("float f(float x) { return f(f(f(x))); }", &["W0405"]),
        (
            "float f() { return 170141183460469231731687303715884105727 * -170141183460469231731687303715884105727; }",
            &[],
        ),
    ];
    for (text, want) in cases {
        assert_eq!(codes(text), *want, "{text}");
    }
}

/// Very long operator chains and deep nesting stop at the parser's depth limit
/// (E0012); the checker does not overflow its stack on what is left.
#[test]
fn deep_input_is_cut_off_not_crashed() {
    let sum = vec!["x"; 50_000].join(" + ");
    let got = codes(&format!("float f(float x) {{\n    return {sum};\n}}\n"));
    assert!(got.iter().any(|c| c == "E0012"), "{got:?}");
    let nested = format!(
        "float f(float x) {{\n{}x = 1;{}\nreturn x;\n}}\n",
        "{".repeat(5000),
        "}".repeat(5000)
    );
    let got = codes(&nested);
    assert!(got.iter().any(|c| c == "E0012"), "{got:?}");
}
