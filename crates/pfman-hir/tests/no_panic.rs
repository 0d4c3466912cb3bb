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

#[test]
fn pathological_inputs() {
    for text in [
        "",
        "float",
        "float f(",
        "fixed<99999999999999999999, 0> x;",
        "uniform float a[99999999999] = {1};",
        "float f(float x) { return x[1e30]; }",
        "float f() { return 1e38 * 1e38 - -170141183460469231731687303715884105727; }",
        "typedef float A[3]; typedef A B[2]; typedef B A[4]; A x;",
        "surface s(float px_rc_ci[3]) { illuminance() { illuminance() { } } }",
        "float f(float x) { return f(f(f(x))); }",
        "uniform float N = N + 1; float g(float a[N]) { return a[0]; }",
        "float f(fixed<8, -100000000000> x) { return x * x * x; }",
    ] {
        let _ = run(text);
    }
}
