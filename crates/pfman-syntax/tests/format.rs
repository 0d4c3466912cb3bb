//! The formatter (`pfman_syntax::format`): over every `.pf` file of the repository
//! it keeps the tree (the same nodes and tokens, comments included, only the
//! whitespace differs), is idempotent, and refuses files with syntax errors; the
//! style itself is pinned by focused cases and by one snapshot
//! (`tests/snapshots/format__style.snap`); and the corpus with its whitespace
//! replaced at random keeps its tree and reaches a fixed point (`relaid`).

use std::path::{Path, PathBuf};

use pfman_syntax::format::{apply_edits, edits_in_range, format, format_edits};
use pfman_syntax::{SyntaxKind, TextRange, TextSize, parse};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every `.pf` file under `fixtures/`, and the prelude.
fn all_sources() -> Vec<PathBuf> {
    let mut found = vec![root().join("crates/pfman-hir/src/prelude.pf")];
    let mut stack = vec![root().join("fixtures")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("readable fixtures") {
            let path = entry.expect("an entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "pf") {
                found.push(path);
            }
        }
    }
    found.sort();
    found
}

/// The tree without its whitespace: node kinds and token texts in preorder (a
/// `//` comment without its trailing blanks, the formatter's one change to a token).
fn shape(text: &str) -> Vec<String> {
    use rowan::{NodeOrToken, WalkEvent};
    let mut out = Vec::new();
    for event in parse(text).syntax().preorder_with_tokens() {
        match event {
            WalkEvent::Enter(NodeOrToken::Node(n)) => out.push(format!("{:?}", n.kind())),
            WalkEvent::Enter(NodeOrToken::Token(t)) if t.kind() != SyntaxKind::WHITESPACE => {
                let text = if t.text().starts_with("//") {
                    t.text().trim_end()
                } else {
                    t.text()
                };
                out.push(format!("{:?} {text}", t.kind()));
            }
            WalkEvent::Leave(NodeOrToken::Node(_)) => out.push("end".into()),
            _ => {}
        }
    }
    out
}

fn name(path: &Path) -> String {
    path.strip_prefix(root())
        .unwrap_or(path)
        .display()
        .to_string()
}

#[test]
fn every_source_keeps_its_tree_and_formats_once() {
    let files = all_sources();
    assert!(files.len() > 100, "the corpus: {} files", files.len());
    let (mut formatted_count, mut refused) = (0, 0);
    for path in &files {
        let text = std::fs::read_to_string(path).expect("readable");
        let errors = parse(&text).errors().to_vec();
        match format(&text) {
            Err(got) => {
                assert!(!errors.is_empty(), "{}: refused without errors", name(path));
                assert_eq!(got, errors, "{}: the errors are the parser's", name(path));
                refused += 1;
            }
            Ok(out) => {
                assert!(
                    errors.is_empty(),
                    "{}: formatted despite errors",
                    name(path)
                );
                assert!(
                    parse(&out).errors().is_empty(),
                    "{}: output has errors:\n{out}",
                    name(path)
                );
                assert_eq!(
                    shape(&out),
                    shape(&text),
                    "{}: the tree changed:\n{out}",
                    name(path)
                );
                assert_eq!(
                    format(&out).as_ref(),
                    Ok(&out),
                    "{}: not idempotent",
                    name(path)
                );
                assert_eq!(format_edits(&out), Ok(Vec::new()), "{}", name(path));
                assert!(out.ends_with('\n') || out.is_empty(), "{}", name(path));
                assert!(
                    out.lines()
                        .all(|l| l == l.trim_end() || l.contains("/*") || l.contains("*/")),
                    "{}: trailing blanks:\n{out}",
                    name(path)
                );
                formatted_count += 1;
            }
        }
    }
    // fixtures/syntax holds the recovery inputs (err-*.pf), each refused
    assert!(refused >= 15, "{refused} refused");
    assert!(formatted_count >= 90, "{formatted_count} formatted");
}

#[track_caller]
fn check(input: &str, expected: &str) {
    let got = format(input).unwrap_or_else(|e| panic!("{input:?}: {e:?}"));
    assert_eq!(got, expected, "formatting {input:?}");
    assert_eq!(format(&got).as_deref(), Ok(expected), "twice: {input:?}");
}

#[test]
fn spacing_of_operators_lists_and_brackets() {
    check(
        "float f(float a,float b){return a+b*-a;}",
        "float f(float a, float b)\n{\n    return a + b * -a;\n}\n",
    );
    check(
        "void f(float v[3]){v[ $1 ]=v [$1]*2;v=-v;a=b?c:d;i++;--i;}",
        "void f(float v[3])\n{\n    v[$1] = v[$1] * 2;\n    v = -v;\n    a = b ? c : d;\n    i++;\n    --i;\n}\n",
    );
    // tokens that would run together keep a space: `- -x` is not `--x`
    check(
        "void f(){y=- -x;y=a- -b;y=- --b;}",
        "void f()\n{\n    y = - -x;\n    y = a - -b;\n    y = - --b;\n}\n",
    );
    check(
        "typedef fixed < 16 , 8 > H;H h = ( H ) x;float m[2][2] = { {1,0} , {0,1} };",
        "typedef fixed<16,8> H;\nH h = (H)x;\nfloat m[2][2] = {{1, 0}, {0, 1}};\n",
    );
    check(
        "extern \"C\" float g ( float x ) ;",
        "extern \"C\" float g(float x);\n",
    );
}

#[test]
fn blocks_and_control_statements() {
    check(
        "void f(float x)\n{\nif(x){x=0;}\nelse if (x<0)\n{ x=1; }\nelse { x=2; }\ndo{x=x-1;}\nuntil(x<0);\nwhile (x) { }\nfor(x=0;x<3;x++) x+=1;\n{ x = 1; }\n}\n",
        "void f(float x)\n{\n    if (x) {\n        x = 0;\n    } else if (x < 0) {\n        x = 1;\n    } else {\n        x = 2;\n    }\n    do {\n        x = x - 1;\n    } until (x < 0);\n    while (x) {}\n    for (x = 0; x < 3; x++) x += 1;\n    {\n        x = 1;\n    }\n}\n",
    );
    // an unbraced body on its own line is indented one more
    check(
        "surface s() {\nif (a)\nbreak;\nelse\nx = 1;\nilluminance(p)\nc += 1;\n}",
        "surface s()\n{\n    if (a)\n        break;\n    else\n        x = 1;\n    illuminance(p)\n        c += 1;\n}\n",
    );
    check("surface s() {}", "surface s()\n{}\n");
}

#[test]
fn line_breaks_comments_and_continuations() {
    // blank lines: at most one; none after `{` or before `}`; none at the start
    check(
        "\n\n// head\n\n\n\nfloat a;\nfloat b; float c;\nvoid f() {\n\n    a = 1;\n\n\n    b = 2;\n\n}\n\n\n",
        "// head\n\nfloat a;\nfloat b;\nfloat c;\nvoid f()\n{\n    a = 1;\n\n    b = 2;\n}\n",
    );
    // comments stay, trailing ones one space after the code, own-line ones at the
    // indentation of what follows; trailing blanks of `//` comments go
    check(
        "void f() {   // opens\n\t\t// first   \n  a = 1;   /* why */  b = 2;\n      /* block\n   kept as written */\n// last\n}",
        "void f()\n{ // opens\n    // first\n    a = 1; /* why */\n    b = 2;\n    /* block\n   kept as written */\n    // last\n}\n",
    );
    // continuation lines: after an open bracket with text after it, else one step
    check(
        "surface s(float a,\n  float b) {\n  x = f(a,\n  b) +\n  g(\n  c,\n  d\n  );\n  y = a\n  * b;\n}\n",
        "surface s(float a,\n          float b)\n{\n    x = f(a,\n          b) +\n        g(\n            c,\n            d\n        );\n    y = a\n        * b;\n}\n",
    );
    // Windows line ends become `\n`; a missing final newline is added
    check("float a;\r\nfloat b;", "float a;\nfloat b;\n");
    check("", "");
    check("  \n\n", "");
}

#[test]
fn files_with_syntax_errors_are_refused() {
    let text = "void f() { x = 1 }\n";
    let errors = format(text).expect_err("a missing ';'");
    assert_eq!(errors, parse(text).errors());
    assert_eq!(errors[0].code, "E0001");
}

#[test]
fn range_edits_touch_only_the_range() {
    let text = "float  a=1;\nvoid f(){\nb=2;\n}\nfloat  c=3;\n";
    let all = format_edits(text).unwrap();
    assert_eq!(apply_edits(text, &all), format(text).unwrap());
    // the range of the function's body line `b=2;`
    let start = text.find("b=2").unwrap();
    let range = TextRange::at(TextSize::new(start as u32), TextSize::new(4));
    let some = edits_in_range(all, range);
    assert!(!some.is_empty());
    let partly = apply_edits(text, &some);
    assert!(partly.starts_with("float  a=1;\n"), "{partly}");
    assert!(partly.ends_with("float  c=3;\n"), "{partly}");
    assert!(partly.contains("    b = 2;\n"), "{partly}");
}

#[test]
fn style_snapshot() {
    let text = "// A shader written carelessly, to show the whole style at once.\n\
typedef   fixed<16, 8>   Half ;\n\
float  Gain=2 ;  // a global\n\
surface   demo ( float px_rc_n[3],float px_rc_ci [ 3 ],\n\
     float Kd=0.5 , float tint[3]={1,0.5,0.25} )\n\
{\n\
  float n[3]=normalize( px_rc_n ) ;\n\
\tuniform float i ;\n\
   Half h = (Half) Kd;\n\
  for(i=0;i<3;i+=1){ if (n[i]<0) n[i]=-n[i] ; else { continue; } }\n\
  illuminance( px_rc_n ) {\n\
    px_rc_ci[$1] = px_rc_ci[$1] + tint[$1]\n\
          * Kd ;   /* diffuse */\n\
  }\n\
  do { h = h / 2 ; } until ( h < 0.1 ) ;\n\
  px_rc_ci = {n[0] , n[1] ,\n\
      n[2]};\n\
}\n";
    insta::assert_snapshot!("style", format(text).expect("no syntax errors"));
}

mod relaid {
    //! The corpus with its whitespace replaced at random (line breaks anywhere,
    //! blank lines, tabs): formatting still keeps the tree and reaches a fixed point.
    use super::*;
    use proptest::prelude::*;

    /// The clean files of the corpus (read once).
    fn clean_sources() -> &'static [String] {
        static SOURCES: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
        SOURCES.get_or_init(|| {
            all_sources()
                .iter()
                .map(|p| std::fs::read_to_string(p).expect("readable"))
                .filter(|t| parse(t).errors().is_empty())
                .collect()
        })
    }

    /// `text` with whitespace token `i` replaced by `choices[picks[i % len]]`
    /// (a `//` comment keeps a line break after it).
    fn relay(text: &str, picks: &[usize]) -> String {
        const CHOICES: &[&str] = &[" ", "\n", "\n\n\n", "\t ", " \n  \t", "\r\n"];
        let mut out = String::new();
        let mut after_line_comment = false;
        for (i, t) in parse(text)
            .syntax()
            .descendants_with_tokens()
            .filter_map(rowan::NodeOrToken::into_token)
            .enumerate()
        {
            if t.kind() == SyntaxKind::WHITESPACE {
                let mut ws = CHOICES[picks[i % picks.len()] % CHOICES.len()].to_string();
                if after_line_comment && !ws.contains('\n') {
                    ws.push('\n');
                }
                out.push_str(&ws);
            } else {
                out.push_str(t.text());
            }
            after_line_comment = t.kind() == SyntaxKind::COMMENT && t.text().starts_with("//");
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn relaid_sources_keep_their_tree(
            index in 0usize..1000,
            picks in proptest::collection::vec(0usize..6, 1..40),
        ) {
            let sources = clean_sources();
            let text = relay(&sources[index % sources.len()], &picks);
            prop_assume!(parse(&text).errors().is_empty());
            let out = format(&text).expect("no syntax errors");
            prop_assert_eq!(shape(&out), shape(&text));
            let again = format(&out).expect("still no syntax errors");
            prop_assert_eq!(again, out);
        }
    }
}
