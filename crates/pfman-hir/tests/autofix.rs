//! Automatic `fixed` in the semantic model: where a bare `fixed` is legal, how
//! it types, and the range/error analysis' diagnostics (docs/language.md,
//! R-AUTO-*).

use pfman_hir::autofix::{Instance, analyze, auto_values};
use pfman_hir::item_tree::ItemLoc;
use pfman_hir::{Database, Program, SourceFile, check};

fn diags(text: &str) -> Vec<(String, String, Vec<String>)> {
    let db = Database::new();
    let file = SourceFile::new(&db, "t.pf".into(), text.into());
    let program = Program::new(&db, vec![file]);
    check(&db, program)[0]
        .1
        .iter()
        .map(|d| (d.code.clone(), d.message.clone(), d.notes.clone()))
        .collect()
}

fn codes(text: &str) -> Vec<String> {
    diags(text).into_iter().map(|d| d.0).collect()
}

#[test]
fn a_bare_fixed_is_legal_on_locals_and_parameters() {
    let text = "surface s(fixed px_rc_cs[3], float px_rc_ci[3], fixed Kd = 0.5) {\n    fixed c[3] = px_rc_cs * Kd;\n    unsigned fixed k = Kd;\n    px_rc_ci = c * k;\n}\nfixed twice(fixed x) {\n    return x + x;\n}\n";
    assert_eq!(codes(text), Vec::<String>::new());
}

#[test]
fn e0112_means_not_allowed_here() {
    for text in ["typedef fixed scalar;\n", "fixed k = 1;\n"] {
        let d = diags(text);
        let e = d.iter().find(|x| x.0 == "E0112").expect("E0112");
        assert!(e.1.contains("not allowed here"), "{}", e.1);
    }
}

#[test]
fn auto_typing_matches_generic_overloads_and_unifies_bitwise_formats() {
    // max is format-generic: an automatic argument matches exactly; `&` with an
    // explicit format takes that format
    let text = "surface s(float px_rc_ci[3], fixed<8, 0> m = 3) {\n    fixed a = 2;\n    fixed b = max(a, a);\n    fixed<8, 0> c = m & a;\n    px_rc_ci = {b, c, 0};\n}\n";
    assert_eq!(codes(text), Vec::<String>::new());
}

#[test]
fn an_unbounded_value_names_the_chain_and_the_fixes() {
    let text = "surface s(float px_rc_ci[3], varying float x) {\n    float y = x * 2;\n    fixed z = y + 1;\n    px_rc_ci = {z, z, z};\n}\n";
    let d = diags(text);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0].0, "E0510");
    assert!(d[0].1.contains("`z`"), "{}", d[0].1);
    let notes = d[0].2.join("\n");
    assert!(notes.contains("`x` is a varying parameter"), "{notes}");
    assert!(notes.contains("multiplied"), "{notes}");
}

#[test]
fn a_clamp_bounds_it() {
    let text = "surface s(float px_rc_ci[3], varying float x) {\n    fixed z = clamp(x, 0, 4);\n    px_rc_ci = {z, z, z};\n}\n";
    assert_eq!(codes(text), Vec::<String>::new());
}

#[test]
fn ranges_come_from_instance_values_the_context_and_unrolled_loops() {
    let db = Database::new();
    let text = "surface s(float px_rc_cs[3], float px_rc_ci[3], float Kd = 0.5) {\n    fixed c[3] = px_rc_cs * Kd;\n    fixed acc = 0;\n    for (float i = 0; i < 4; i += 1) { acc += Kd; }\n    fixed d = c[0] - c[0];\n    px_rc_ci = c * acc + d;\n}\n";
    let file = SourceFile::new(&db, "t.pf".into(), text.into());
    let index = pfman_hir::queries::defined_functions(&db, file)[0];
    let body = pfman_hir::queries::body(&db, file, index);
    let inf = pfman_hir::queries::infer(&db, file, index);
    assert_eq!(auto_values(body, inf).len(), 3);
    struct Src<'a>(&'a Database);
    impl pfman_hir::autofix::Source for Src<'_> {
        fn function(&self, loc: ItemLoc) -> Option<pfman_hir::autofix::FnData<'_>> {
            let db = self.0;
            Some(pfman_hir::autofix::FnData {
                body: pfman_hir::queries::body(db, loc.file, loc.index),
                inf: pfman_hir::queries::infer(db, loc.file, loc.index),
                env: pfman_hir::queries::file_env(db, loc.file),
                sig: pfman_hir::queries::fn_sig(db, loc.file, loc.index)?,
                defaults: pfman_hir::queries::param_defaults(db, loc.file, loc.index),
            })
        }
    }
    let mut inst = Instance::default();
    inst.uniforms.insert("Kd".into(), vec![0.25]);
    let a = analyze(&Src(&db), ItemLoc { file, index }, &inst, None).expect("a body");
    assert!(a.problems.is_empty(), "{:?}", a.problems);
    let r: Vec<(String, f64, f64)> = a
        .values
        .iter()
        .map(|v| (v.name.clone(), v.lo, v.hi))
        .collect();
    // px_rc_cs in [0, 1] times the instance's Kd; the loop runs 4 times
    assert_eq!(r[0], ("c".into(), 0.0, 0.25));
    assert_eq!(r[1], ("acc".into(), 0.0, 1.0));
    // intervals are loose on x − x (no affine forms yet): [−0.25, 0.25]
    assert_eq!(r[2], ("d".into(), -0.25, 0.25));
}
