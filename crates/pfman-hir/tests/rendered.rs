//! The rendered text of the diagnostics whose explanations matter most: where
//! varying-ness came from, the candidates of a failed call, the tied candidates.

use pfman_hir::{Database, Program, SourceFile, check};

fn render(text: &str) -> String {
    let db = Database::new();
    let file = SourceFile::new(&db, "example.pf".into(), text.into());
    let program = Program::new(&db, vec![file]);
    let mut files = pfman_diag::Files::new();
    let id = files.add("example.pf", text);
    let lookup = |f: SourceFile| (f == file).then_some(id);
    check(&db, program)
        .into_iter()
        .flat_map(|(_, ds)| ds)
        .map(|d| pfman_diag::render_human(&files, &d.to_diagnostic(&db, &lookup), false))
        .collect()
}

#[test]
fn varying_chain() {
    insta::assert_snapshot!(render(
        "float f(varying float x, float k) {\n    float y = x * k;\n    float z = y + 1;\n    uniform float u = z;\n    return u;\n}\n"
    ));
}

#[test]
fn varying_loop_condition_after_a_varying_if() {
    insta::assert_snapshot!(render(
        "varying float f(varying float x) {\n    float n = 4;\n    if (x > 0)\n        n = 8;\n    float i;\n    float s = 0;\n    for (i = 0; i < n; i++)\n        s = s + x;\n    return s;\n}\n"
    ));
}

#[test]
fn no_viable_overload_lists_candidates() {
    insta::assert_snapshot!(render(
        "float g(float a, float b) {\n    return a + b;\n}\nfloat g(float v[3]) {\n    return v[0];\n}\nfloat f(varying float x) {\n    return g(x);\n}\n"
    ));
}

#[test]
fn unknown_name_suggests_the_closest_in_scope() {
    insta::assert_snapshot!(render(
        "surface matte(float px_rc_cs[3], float px_rc_ci[3], float Ka = 1, float Kd = 1) {\n    px_rc_ci[$1] = px_rc_cs[$1] * (Ka * ambient()[$1] + Kdd * diffuse(px_rc_cs)[$1]);\n}\n"
    ));
}
