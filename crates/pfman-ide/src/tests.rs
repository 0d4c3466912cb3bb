//! Fixture tests: `$0` marks the cursor; answers are rendered as text and
//! snapshotted (each snapshot reviewed).

use insta::assert_snapshot;

use crate::fixture::{Fixture, fixture};
use crate::{TextRange, actions, completion, hover, nav, signature, symbols, tokens};

fn show(f: &Fixture, file: crate::SourceFile, r: TextRange) -> String {
    format!("{} `{}`", f.place(file, r.start()), f.slice(file, r))
}

fn hover_at(text: &str) -> String {
    let f = fixture(text);
    match hover::hover(&f.db, f.program, f.file, f.offset) {
        Some(h) => format!("{}\n{}", show(&f, f.file, h.range), h.markdown),
        None => "no hover".into(),
    }
}

const SHADER: &str = r#"
/// Scales by `k`.
float gain(float x, float k) { return x * k; }
varying float gain(varying float x, float k) { return x * k; }
typedef fixed<7,4> small;
surface tint(float px_rc_ci[3], float px_rc_s, float Kd = 0.5) {
    varying fixed<16,8> w = px_rc_s;
    small q = 1;
    float g = gain(px_rc_s, Kd);
    px_rc_ci = px_rc_ci * (g + w + q);
}
"#;

fn with_cursor(src: &str, needle: &str, shift: usize) -> String {
    let at = src.find(needle).expect("needle") + shift;
    format!("{}$0{}", &src[..at], &src[at..])
}

#[test]
fn hover_varying_fixed_local() {
    assert_snapshot!(hover_at(&with_cursor(SHADER, "w = px_rc_s", 0)), @r"
    main.pf:7:25 `w`
    ```pf
    varying signed fixed<16,8> w
    ```

    size 16 · exponent 8 · signed · 17 bits · range [−256, 255.996] · step 1/256

    local variable
    ");
}

#[test]
fn hover_inferred_local_and_typedef_format() {
    assert_snapshot!(hover_at(&with_cursor(SHADER, "g = gain", 0)), @r"
    main.pf:9:11 `g`
    ```pf
    varying float g
    ```

    local variable · `varying` inferred (no qualifier written)
    ");
    assert_snapshot!(hover_at(&with_cursor(SHADER, "q = 1", 0)), @r"
    main.pf:8:11 `q`
    ```pf
    uniform signed fixed<7,4> q
    ```

    size 7 · exponent 4 · signed · 8 bits · range [−8, 7.9375] · step 1/16

    local variable · `uniform` inferred (no qualifier written)
    ");
}

#[test]
fn hover_call_shows_chosen_overload() {
    assert_snapshot!(hover_at(&with_cursor(SHADER, "gain(px_rc_s", 2)), @r"
    main.pf:9:15 `gain`
    ```pf
    varying float gain(varying float x, uniform float k)
    ```

    chosen overload, of 2 candidates considered
    ");
    // the declaration's doc comment comes along
    assert_snapshot!(hover_at(&with_cursor(SHADER, "gain(float x", 1)), @r"
    main.pf:3:7 `gain`
    ```pf
    uniform float gain(uniform float x, uniform float k)
    ```

    Scales by `k`.

    one of 2 overloads named `gain`
    ");
}

#[test]
fn hover_builtins_and_expressions() {
    let src = "varying float f(varying float x, fixed<8,0> a) {\n    return sqrt(x) + max(a, a) + (x * 2);\n}\n";
    assert_snapshot!(hover_at(&with_cursor(src, "sqrt", 1)), @r"
    main.pf:2:12 `sqrt`
    ```pf
    varying float sqrt(varying float x)
    ```

    The square root of `x` (0 for negative `x`) (varying, computed per pixel).

    chosen overload, of 2 candidates considered
    ");
    assert_snapshot!(hover_at(&with_cursor(src, "max", 1)));
    assert_snapshot!(hover_at(&with_cursor(src, "* 2", 0)));
}

#[test]
fn hover_ambiguous_call_lists_candidates() {
    let src = "float g(fixed<8, 0> a, float b) { return a + b; }\nfloat g(float a, fixed<8, 0> b) { return a + b; }\nfloat f(fixed<8, 0> x) { return g$0(x, x); }\n";
    assert_snapshot!(hover_at(src));
}

const LINALG: &str = "float[3] f(float m[3][3], float w[4][4], float u[3], float v[3], float p[2], fixed<8, 0> i, fixed<8, 0> j) {
    float a[3] = m * u;
    float b[4][4] = 1 / w;
    float c[3] = u ^ v;
    float d[2][2] = p ^ p;
    fixed<8, 0> k = i ^ j;
    return a + c + b[0][0] * d[0][1] * u * k;
}
";

#[test]
fn hover_on_operators_says_what_they_compute() {
    assert_eq!(
        hover_at(&with_cursor(LINALG, "* u;", 0)),
        "main.pf:2:18 `m * u`\n```pf\nuniform float[3]\n```\n\ncontraction over 3 → float[3]"
    );
    assert_eq!(
        hover_at(&with_cursor(LINALG, "/ w", 0)),
        "main.pf:3:21 `1 / w`\n```pf\nuniform float[4][4]\n```\n\ninverse of float[4][4]"
    );
    assert_eq!(
        hover_at(&with_cursor(LINALG, "^ v", 0)),
        "main.pf:4:18 `u ^ v`\n```pf\nuniform float[3]\n```\n\ncross product → float[3]"
    );
    assert_eq!(
        hover_at(&with_cursor(LINALG, "^ p", 0)),
        "main.pf:5:21 `p ^ p`\n```pf\nuniform float[2][2]\n```\n\nwedge product of 2-vectors → float[2][2]"
    );
    let xor = hover_at(&with_cursor(LINALG, "^ j", 0));
    assert!(xor.starts_with("main.pf:6:21 `i ^ j`"), "{xor}");
    assert!(xor.ends_with("\n\nbitwise xor → fixed<8, 0>"), "{xor}");
    // an operand is a name: its own hover, not the operator's
    let m = hover_at(&with_cursor(LINALG, "m * u", 0));
    assert!(m.contains("float[3][3] m"), "{m}");
    assert!(!m.contains("contraction"), "{m}");
    // a scalar product is no linear-algebra operator: the type alone
    let scalar = hover_at(&with_cursor(LINALG, "* d[0][1]", 0));
    assert!(!scalar.contains("\n\n"), "{scalar}");
}

#[test]
fn hover_on_a_folded_inverse_says_so() {
    let src =
        "float f(float v[2]) {\n    float r[2] = v / {{2, 0}, {0, 4}};\n    return r[0];\n}\n";
    let h = hover_at(&with_cursor(src, "/ {", 0));
    assert!(h.contains("contraction with the inverse of"), "{h}");
    assert!(h.ends_with("(inverse folded at compile time)"), "{h}");
}

#[test]
fn goto_definition_follows_the_chosen_overload() {
    let f = fixture(&with_cursor(SHADER, "gain(px_rc_s", 1));
    let t = nav::goto_definition(&f.db, f.program, f.file, f.offset);
    let out: Vec<String> = t.iter().map(|t| show(&f, t.file, t.focus_range)).collect();
    assert_eq!(out, ["main.pf:4:15 `gain`"]);
    // a local
    let f = fixture(&with_cursor(SHADER, "w + q", 0));
    let t = nav::goto_definition(&f.db, f.program, f.file, f.offset);
    assert_eq!(
        t.iter()
            .map(|t| show(&f, t.file, t.focus_range))
            .collect::<Vec<_>>(),
        ["main.pf:7:25 `w`"]
    );
    // a typedef name
    let f = fixture(&with_cursor(SHADER, "small q", 1));
    let t = nav::goto_definition(&f.db, f.program, f.file, f.offset);
    assert_eq!(
        t.iter()
            .map(|t| show(&f, t.file, t.focus_range))
            .collect::<Vec<_>>(),
        ["main.pf:5:20 `small`"]
    );
}

const TWO_FILES: &str = "//- a.pf
float helper(float x);
float user(float y) { return help$0er(y) + helper(y * 2); }
//- b.pf
float helper(float x) { return x * 2; }
float other(float z) { return helper(z); }
";

#[test]
fn definition_declaration_references_across_files() {
    let f = fixture(TWO_FILES);
    let def = nav::goto_definition(&f.db, f.program, f.file, f.offset);
    assert_eq!(
        def.iter()
            .map(|t| show(&f, t.file, t.focus_range))
            .collect::<Vec<_>>(),
        ["b.pf:1:7 `helper`"]
    );
    let decl = nav::goto_declaration(&f.db, f.program, f.file, f.offset);
    assert_eq!(
        decl.iter()
            .map(|t| show(&f, t.file, t.focus_range))
            .collect::<Vec<_>>(),
        ["a.pf:1:7 `helper`"]
    );
    let refs = nav::references(&f.db, f.program, f.file, f.offset, true);
    let out: Vec<String> = refs
        .iter()
        .map(|r| {
            format!(
                "{}{}",
                show(&f, r.file, r.range),
                if r.is_declaration {
                    " (declaration)"
                } else {
                    ""
                }
            )
        })
        .collect();
    assert_snapshot!(out.join("\n"));
    let without = nav::references(&f.db, f.program, f.file, f.offset, false);
    assert_eq!(without.len(), 3);
}

#[test]
fn highlight_a_local() {
    let f = fixture(&with_cursor(SHADER, "px_rc_s;", 0));
    let h = nav::highlight(&f.db, f.program, f.file, f.offset);
    let out: Vec<String> = h.iter().map(|r| show(&f, r.file, r.range)).collect();
    assert_snapshot!(out.join("\n"));
}

#[test]
fn rename_local_and_refusals() {
    let f = fixture(&with_cursor(SHADER, "w = px_rc_s", 0));
    let edits = nav::rename(&f.db, f.program, f.file, f.offset, "weight").unwrap();
    let out: Vec<String> = edits
        .iter()
        .map(|e| format!("{} → {}", show(&f, e.file, e.range), e.new_text))
        .collect();
    assert_snapshot!(out.join("\n"));
    assert_snapshot!(
        nav::rename(&f.db, f.program, f.file, f.offset, "small")
            .unwrap_err()
            .0
    );
    assert_snapshot!(
        nav::rename(&f.db, f.program, f.file, f.offset, "g")
            .unwrap_err()
            .0
    );
    assert_snapshot!(
        nav::rename(&f.db, f.program, f.file, f.offset, "while")
            .unwrap_err()
            .0
    );
    assert_snapshot!(
        nav::rename(&f.db, f.program, f.file, f.offset, "sqrt")
            .unwrap_err()
            .0
    );
}

#[test]
fn rename_function_everywhere() {
    let f = fixture(TWO_FILES);
    let edits = nav::rename(&f.db, f.program, f.file, f.offset, "assist").unwrap();
    let out: Vec<String> = edits.iter().map(|e| show(&f, e.file, e.range)).collect();
    assert_snapshot!(out.join("\n"));
    assert!(
        nav::rename(&f.db, f.program, f.file, f.offset, "other").is_err(),
        "clash with a function in b.pf"
    );
}

fn labels(text: &str) -> Vec<String> {
    let f = fixture(text);
    completion::completions(&f.db, f.program, f.file, f.offset)
        .into_iter()
        .filter(|c| c.kind != completion::CompletionKind::Keyword)
        .map(|c| format!("{:?} {} — {}", c.kind, c.label, c.detail))
        .collect()
}

#[test]
fn completion_is_scope_aware() {
    let src = "float top(float a) {\n    float b = 1;\n    if (a > 0) {\n        float inner = 2;\n    }\n    $0\n    float later = 3;\n    return b;\n}\n";
    let names: Vec<String> = labels(src)
        .into_iter()
        .filter(|l| l.starts_with("Local") || l.starts_with("Parameter"))
        .collect();
    assert_snapshot!(names.join("\n"));
    let src = "float top(float a) {\n    float b = 1;\n    {\n        float inner = 2;\n        in$0\n    }\n    return b;\n}\n";
    assert_snapshot!(labels(src).join("\n"));
}

#[test]
fn completion_functions_snippets_typedefs() {
    let src = with_cursor(SHADER, "    px_rc_ci = px_rc_ci", 4).replacen(
        "$0px_rc_ci = px_rc_ci",
        "ga$0\n    px_rc_ci = px_rc_ci",
        1,
    );
    assert_snapshot!(labels(&src).join("\n"));
    let src = with_cursor(SHADER, "    px_rc_ci = px_rc_ci", 4).replacen(
        "$0px_rc_ci = px_rc_ci",
        "il$0\n    px_rc_ci = px_rc_ci",
        1,
    );
    let f = fixture(&src);
    let c = completion::completions(&f.db, f.program, f.file, f.offset);
    let snip = c.iter().find(|c| c.label == "illuminance").unwrap();
    assert_eq!(
        snip.insert(false),
        ("illuminance (px_rc_p) { }".into(), false)
    );
    assert_snapshot!(snip.snippet.clone().unwrap());
    let src = with_cursor(SHADER, "{\n    varying", 2).replacen("$0", "sm$0", 1);
    assert_snapshot!(labels(&src).join("\n"));
}

#[test]
fn completion_rc_params_in_a_shader_parameter_list() {
    let src = "light spot(float px_rc_l[3], px_$0) { }\n";
    assert_snapshot!(labels(src).join("\n"));
}

#[test]
fn signature_help_lists_overloads() {
    let f = fixture(&with_cursor(SHADER, "Kd);", 0));
    let h = signature::signature_help(&f.db, f.program, f.file, f.offset).unwrap();
    let out: Vec<String> = h
        .signatures
        .iter()
        .map(|s| {
            let ps: Vec<&str> = s
                .parameters
                .iter()
                .map(|(a, b)| &s.label[*a as usize..*b as usize])
                .collect();
            format!("{} [{}]", s.label, ps.join(" | "))
        })
        .collect();
    assert_snapshot!(format!(
        "{}\nactive signature {} parameter {}",
        out.join("\n"),
        h.active_signature,
        h.active_parameter
    ));
}

#[test]
fn symbols_folding_selection() {
    let f = fixture(SHADER);
    let syms = symbols::document_symbols(&f.db, f.file);
    let out: Vec<String> = syms
        .iter()
        .map(|s| {
            format!(
                "{:?} {} — {} [{}]",
                s.kind,
                s.name,
                s.detail,
                s.children
                    .iter()
                    .map(|c| format!("{} {}", c.name, c.detail))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    assert_snapshot!(out.join("\n"));
    let ws = symbols::workspace_symbols(&f.db, f.program, "GA");
    assert_eq!(
        ws.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
        ["gain", "gain"]
    );
    let folds = symbols::folding_ranges(&f.db, f.file);
    let out: Vec<String> = folds
        .iter()
        .map(|(r, k)| {
            format!(
                "{k:?} {}..{}",
                f.place(f.file, r.start()),
                f.place(f.file, r.end())
            )
        })
        .collect();
    assert_snapshot!(out.join("\n"));
    let f = fixture(&with_cursor(SHADER, "g + w", 0));
    let sel = symbols::selection_ranges(&f.db, f.file, &[f.offset]);
    let out: Vec<String> = sel[0].iter().take(5).map(|r| f.slice(f.file, *r)).collect();
    assert_snapshot!(out.join("\n"));
}

#[test]
fn semantic_tokens_carry_uniform_varying() {
    let f = fixture(SHADER);
    let toks = tokens::semantic_tokens(&f.db, f.file);
    let out: Vec<String> = toks
        .iter()
        .filter(|t| {
            matches!(
                t.ty,
                tokens::TokenType::Variable
                    | tokens::TokenType::Parameter
                    | tokens::TokenType::Function
            )
        })
        .map(|t| {
            let mods: Vec<&str> = tokens::TOKEN_MODIFIERS
                .iter()
                .enumerate()
                .filter(|(i, _)| t.modifiers & (1 << i) != 0)
                .map(|(_, m)| *m)
                .collect();
            format!(
                "{} {:?} {}",
                show(&f, f.file, t.range),
                t.ty,
                mods.join(",")
            )
        })
        .collect();
    assert_snapshot!(out.join("\n"));
    // never overlapping, in order
    assert!(
        toks.windows(2)
            .all(|w| w[0].range.end() <= w[1].range.start())
    );
}

#[test]
fn inlay_hints() {
    let f = fixture(SHADER);
    let all = TextRange::up_to(crate::TextSize::of(f.file.text(&f.db).as_str()));
    let hints = tokens::inlay_hints(&f.db, f.file, all);
    let out: Vec<String> = hints
        .iter()
        .map(|h| format!("{} {:?} {:?}", f.place(f.file, h.offset), h.kind, h.label))
        .collect();
    assert_snapshot!(out.join("\n"));
}

#[test]
fn code_action_makes_a_parameter_varying() {
    let src = "//- a.pf
float scale(uniform float x, float k);
surface s(float px_rc_ci[3], float px_rc_s) {
    float v = sc$0ale(px_rc_s, 2);
    px_rc_ci = v * px_rc_ci;
}
//- b.pf
float scale(uniform float x, float k) { return x * k; }
";
    let f = fixture(src);
    let all = TextRange::up_to(crate::TextSize::of(f.file.text(&f.db).as_str()));
    let acts = actions::code_actions(&f.db, f.program, f.file, all);
    let out: Vec<String> = acts
        .iter()
        .map(|a| {
            let edits: Vec<String> = a
                .edits
                .iter()
                .map(|e| format!("{} → {:?}", show(&f, e.file, e.range), e.new_text))
                .collect();
            format!("{} ({:?})\n{}", a.title, a.fixes, edits.join("\n"))
        })
        .collect();
    assert_snapshot!(out.join("\n"));
    // no action when the fix is not certain (two overloads)
    let src = "float h(float x) { return x; }\nfloat h(float x, float y) { return x; }\nsurface s(float px_rc_ci[3], float px_rc_s) { px_rc_ci = h(px_rc_s) * px_rc_ci; }\n";
    let f = fixture(src);
    let all = TextRange::up_to(crate::TextSize::of(f.file.text(&f.db).as_str()));
    assert!(actions::code_actions(&f.db, f.program, f.file, all).is_empty());
}

#[test]
fn code_action_applies_the_einstein_rewrite_of_a_color_product() {
    let src = "surface s(float px_rc_cs[3], float px_rc_os[3], float px_rc_ci[3]) {
    px_rc_ci = px_rc_cs * px_rc_os * 0.5;
}
";
    let f = fixture(src);
    let all = TextRange::up_to(crate::TextSize::of(f.file.text(&f.db).as_str()));
    let acts = actions::code_actions(&f.db, f.program, f.file, all);
    assert_eq!(acts.len(), 1, "{acts:?}");
    let a = &acts[0];
    assert_eq!(a.fixes.as_deref(), Some("W0501"));
    // applying the edits gives a file with no diagnostics at all
    let fixed = apply(f.file.text(&f.db), &a.edits);
    assert!(fixed.contains("px_rc_ci[$1] = "), "{fixed}");
    let g = fixture(&fixed);
    let left: Vec<String> = pfman_hir::check(&g.db, g.program)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| format!("{} {}", d.code, d.message)))
        .collect();
    assert!(left.is_empty(), "{fixed}\n{left:?}");
    assert!(
        a.title.starts_with("Rewrite as `px_rc_ci[$1]"),
        "{}",
        a.title
    );
}

/// `text` with `edits` applied (from the last).
fn apply(text: &str, edits: &[nav::TextEdit]) -> String {
    let mut out = text.to_string();
    let mut sorted: Vec<&nav::TextEdit> = edits.iter().collect();
    sorted.sort_by_key(|e| std::cmp::Reverse(e.range.start()));
    for e in sorted {
        out.replace_range(
            usize::from(e.range.start())..usize::from(e.range.end()),
            &e.new_text,
        );
    }
    out
}

#[test]
fn the_einstein_rewrite_edits_only_what_it_changes() {
    // a statement over three lines with comments: they stay
    let src = "surface s(float px_rc_cs[3], float px_rc_os[3], float px_rc_ci[3]) {
    px_rc_ci = px_rc_cs // the surface color
        * px_rc_os /* opacity */
        * 0.5;
}
";
    let f = fixture(src);
    let all = TextRange::up_to(crate::TextSize::of(f.file.text(&f.db).as_str()));
    let acts = actions::code_actions(&f.db, f.program, f.file, all);
    assert_eq!(acts.len(), 1, "{acts:?}");
    let edits: Vec<(String, String)> = acts[0]
        .edits
        .iter()
        .map(|e| (f.slice(f.file, e.range).to_string(), e.new_text.clone()))
        .collect();
    // three insertions of `[$1]`, nothing replaced
    assert_eq!(edits, vec![("".to_string(), "[$1]".to_string()); 3]);
    let fixed = apply(f.file.text(&f.db), &acts[0].edits);
    assert_eq!(
        fixed,
        src.replace("px_rc_ci =", "px_rc_ci[$1] =")
            .replace("px_rc_cs //", "px_rc_cs[$1] //")
            .replace("px_rc_os /*", "px_rc_os[$1] /*")
    );
}

#[test]
fn token_edits_keep_what_is_shared() {
    let old = "a  *b /* c */";
    let edits = actions::token_edits(old, crate::TextSize::from(10), "(a * b)[$1]");
    let r = |a: u32, b: u32| TextRange::new(a.into(), b.into());
    assert_eq!(
        edits,
        vec![(r(10, 10), "(".into()), (r(15, 15), ")[$1]".into())]
    );
    // a replaced name
    assert_eq!(
        actions::token_edits("return nothre;", 0.into(), "return nothere;"),
        vec![(r(7, 13), "nothere".into())]
    );
    // nothing shared: the whole text
    assert_eq!(
        actions::token_edits("x", 0.into(), "y + 1"),
        vec![(r(0, 1), "y + 1".into())]
    );
}

#[test]
fn making_a_parameter_varying_is_offered_only_when_it_checks() {
    let actions_of = |src: &str| {
        let f = fixture(src);
        let all = TextRange::up_to(crate::TextSize::of(f.file.text(&f.db).as_str()));
        let acts = actions::code_actions(&f.db, f.program, f.file, all);
        let text = f.file.text(&f.db).clone();
        acts.into_iter()
            .map(|a| (a.title, apply(&text, &a.edits)))
            .collect::<Vec<_>>()
    };
    // a loop bound: a varying parameter makes it varying (E0203), no fix
    let looped = "float steps(uniform float n) {
    float s = 0;
    while (s < n) { s = s + 1; }
    return s;
}
surface t(float px_rc_ci[3], float px_rc_s) {
    px_rc_ci = px_rc_ci * steps(px_rc_s);
}
";
    assert_eq!(actions_of(looped), vec![]);
    // a uniform result: the result becomes varying too, and the file checks
    let src = "uniform float GAIN = 2;
float scale(uniform float k) { return k * GAIN; }
surface t(float px_rc_ci[3], float px_rc_s) {
    px_rc_ci = px_rc_ci * scale(px_rc_s);
}
";
    let acts = actions_of(src);
    assert_eq!(acts.len(), 1, "{acts:?}");
    assert_eq!(
        acts[0].0,
        "Make parameter `k` and the result of `scale` varying"
    );
    assert!(
        acts[0].1.contains("varying float scale(varying float k)"),
        "{}",
        acts[0].1
    );
    let g = fixture(&acts[0].1);
    let left: Vec<_> = pfman_hir::check(&g.db, g.program)
        .into_iter()
        .flat_map(|(_, ds)| ds)
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// The scene features at every offset of scenes being typed (unterminated
/// strings, arrays left open, non-ASCII text): no panic, ranges inside the text.
#[test]
fn scene_features_never_panic() {
    use crate::scene;
    let scenes = [
        "WorldBegin\n  Surface \"matte\" \"Kd\" [0.5] \"K\"\n  LightSource \"spotlight\" 1 \"intensity\" [2 \n",
        "Surface \"ma",
        "Surface \"matte\" \"uniform float Kd\" \"é→\" [\"x\" \"y\"] \"Ka",
        "LightSource \"pointlight\" \"from\" [0 0 0] # \"Kd\"\nImager \"",
        "\"matte\" Surface",
    ];
    let db = crate::Database::default();
    for text in scenes {
        let file = crate::SourceFile::new(&db, "nowhere/s.rib".into(), text.into());
        let len = crate::TextSize::of(text);
        let inside = |r: TextRange| r.end() <= len;
        for o in 0..=text.len() + 2 {
            let o = crate::TextSize::try_from(o).unwrap();
            if let Some(h) = scene::hover(&db, file, o) {
                assert!(inside(h.range), "{text:?} at {o:?}");
            }
            for c in scene::completions(&db, file, o) {
                assert!(inside(c.range), "{text:?} at {o:?}");
            }
            scene::goto_shader(&db, file, o);
        }
    }
    // the standard matte answers in the first scene: its parameters
    let text = scenes[0];
    let file = crate::SourceFile::new(&db, "nowhere/s.rib".into(), text.into());
    let at = crate::TextSize::try_from(text.find("K\"\n").unwrap() + 1).unwrap();
    let labels: Vec<String> = scene::completions(&db, file, at)
        .into_iter()
        .map(|c| c.label)
        .collect();
    assert_eq!(labels, ["Ka", "Kd"]);
    // the shader's name: the light shaders (the standard ones here)
    let text = "LightSource \"po\" 1\n";
    let file = crate::SourceFile::new(&db, "nowhere/s.rib".into(), text.into());
    let at = crate::TextSize::try_from(text.find("po").unwrap() + 2).unwrap();
    let labels: Vec<String> = scene::completions(&db, file, at)
        .into_iter()
        .map(|c| c.label)
        .collect();
    assert_eq!(labels, ["pointlight"]);
}

mod never_panics {
    //! Every feature, at every offset, on arbitrary shader-like text: no panic, and
    //! ranges inside the text.
    use proptest::prelude::*;
    use salsa::Setter as _;

    use crate::fixture::fixture;
    use crate::{TextRange, TextSize, actions, completion, hover, nav, signature, symbols, tokens};

    const PIECES: &[&str] = &[
        "float ",
        "varying ",
        "uniform ",
        "fixed<16,8> ",
        "fixed<",
        "surface ",
        "light ",
        "typedef ",
        "x",
        "y",
        "f",
        "g",
        "px_rc_ci",
        "px_rc_s",
        "(",
        ")",
        "{",
        "}",
        "[3]",
        "[",
        "]",
        ";",
        ",",
        " = ",
        " + ",
        " * ",
        "1",
        "0.5",
        "return ",
        "if ",
        "else ",
        "while ",
        "illuminance(",
        "sqrt(",
        "max(",
        "$1",
        "\n",
        "// é → 🎨\n",
        "/* ü */",
        "\"s\"",
        "extern \"C\" ",
    ];

    fn source() -> impl Strategy<Value = String> {
        prop::collection::vec(prop::sample::select(PIECES), 0..60).prop_map(|v| v.concat())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]
        #[test]
        fn features_never_panic(text in source(), extra in source()) {
            let mut f = fixture(&text);
            // a second version of the file too (incremental paths)
            for round in 0..2 {
                if round == 1 {
                    f.file.set_text(&mut f.db).to(format!("{text}{extra}"));
                }
                let t = f.file.text(&f.db).clone();
                let len = TextSize::of(t.as_str());
                let all = TextRange::up_to(len);
                let inside = |r: TextRange| r.end() <= len;
                let mut offsets: Vec<TextSize> = t.char_indices().map(|(i, _)| TextSize::from(i as u32)).collect();
                offsets.push(len);
                for &o in offsets.iter().step_by(3) {
                    if let Some(h) = hover::hover(&f.db, f.program, f.file, o) {
                        prop_assert!(inside(h.range));
                    }
                    for d in nav::goto_definition(&f.db, f.program, f.file, o) {
                        prop_assert!(d.file != f.file || inside(d.focus_range));
                    }
                    nav::goto_declaration(&f.db, f.program, f.file, o);
                    for r in nav::references(&f.db, f.program, f.file, o, true) {
                        prop_assert!(r.file != f.file || inside(r.range));
                    }
                    let _ = nav::rename(&f.db, f.program, f.file, o, "renamed");
                    completion::completions(&f.db, f.program, f.file, o);
                    signature::signature_help(&f.db, f.program, f.file, o);
                }
                symbols::document_symbols(&f.db, f.file);
                symbols::folding_ranges(&f.db, f.file);
                symbols::selection_ranges(&f.db, f.file, &offsets);
                let toks = tokens::semantic_tokens(&f.db, f.file);
                prop_assert!(toks.windows(2).all(|w| w[0].range.end() <= w[1].range.start()));
                tokens::inlay_hints(&f.db, f.file, all);
                for a in actions::code_actions(&f.db, f.program, f.file, all) {
                    prop_assert!(a.edits.iter().all(|e| e.file != f.file || inside(e.range)));
                }
                crate::diagnostics(
                    &f.db,
                    f.program,
                    f.file,
                    &crate::Config::default(),
                    &mut crate::FileRegistry::new(),
                );
            }
        }
    }
}
