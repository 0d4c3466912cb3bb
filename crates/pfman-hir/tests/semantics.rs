//! What inference records for the IDE and the backend: types and qualifiers,
//! inferred locals, chosen overloads; several files connected by prototypes.

use pfman_hir::env::Callee;
use pfman_hir::hir::{Expr, LocalId};
use pfman_hir::queries::{body, file_env, infer, item_tree};
use pfman_hir::ty::{Base, FixedFmt, Qual, Ty};
use pfman_hir::{Database, Db, Program, SourceFile, check};

fn one(text: &str) -> (Database, SourceFile) {
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), text.into());
    (db, f)
}

fn local(db: &Database, f: SourceFile, item: u32, name: &str) -> Option<(Ty, Qual, bool)> {
    let b = body(db, f, item);
    let i = b.locals.iter().position(|l| l.name == name)?;
    let inf = infer(db, f, item);
    let (t, q) = inf.local_type(LocalId(i as u32))?.clone();
    Some((t, q, inf.local_inferred.get(i).copied().unwrap_or(false)))
}

#[test]
fn unqualified_locals_are_inferred() {
    let (db, f) = one("varying float g(varying float v, float u) {\n\
         float a = u * 2;\n\
         float b = v + a;\n\
         float c = 0;\n\
         if (v > 0) c = 1;\n\
         return a + b + c;\n}\n");
    assert_eq!(
        local(&db, f, 0, "a"),
        Some((Ty::FLOAT, Qual::Uniform, true))
    );
    assert_eq!(
        local(&db, f, 0, "b"),
        Some((Ty::FLOAT, Qual::Varying, true))
    );
    // stored a uniform value, but under a varying if
    assert_eq!(
        local(&db, f, 0, "c"),
        Some((Ty::FLOAT, Qual::Varying, true))
    );
    // parameters are not inferred
    assert_eq!(
        local(&db, f, 0, "u"),
        Some((Ty::FLOAT, Qual::Uniform, false))
    );
}

#[test]
fn chosen_overloads_are_recorded() {
    let (db, f) = one("varying float g(varying float v, fixed<16, 8> x) {\n\
         return sin(v) + sin(1) + max(x, 0);\n}\n");
    let inf = infer(&db, f, 0);
    let shown: Vec<String> = inf.calls.values().map(|c| c.display.clone()).collect();
    assert_eq!(shown.len(), 3, "{shown:?}");
    assert!(
        shown
            .iter()
            .any(|s| s == "varying float sin(varying float x)"),
        "{shown:?}"
    );
    assert!(
        shown
            .iter()
            .any(|s| s == "extern \"C\" uniform float sin(uniform float x)"),
        "{shown:?}"
    );
    assert!(
        inf.calls
            .values()
            .any(|c| matches!(c.callee, Callee::Intrinsic(_))
                && c.display.contains("fixed<s, e> max")),
        "{shown:?}"
    );
    // max(x, 0) keeps x's format
    let b = body(&db, f, 0);
    let max_call = b
        .exprs
        .iter()
        .position(|e| matches!(e, Expr::Call { callee, .. } if callee == "max"))
        .map(|i| pfman_hir::hir::ExprId(i as u32));
    let ty = max_call.and_then(|e| inf.expr_type(e).cloned());
    let fmt = FixedFmt {
        signed: true,
        size: 16,
        exp: 8,
    };
    assert_eq!(ty, Some((Ty::fixed(fmt), Qual::Uniform)));
}

#[test]
fn fixed_arithmetic_types() {
    let (db, f) = one(
        "float g(fixed<16, 8> x, unsigned fixed<8, 8> y, float v[3], float m[3][3]) {\n\
         float a = x * 2;\n\
         float b = x + y;\n\
         float c = x < y;\n\
         float d[3] = m * v;\n\
         return a + b + c + d[0];\n}\n",
    );
    let b = body(&db, f, 0);
    let inf = infer(&db, f, 0);
    let init = |name: &str| {
        b.stmts.iter().find_map(|s| match s {
            pfman_hir::hir::Stmt::Decl(ds) => ds.iter().find_map(|(l, init)| {
                let local = b.local(*l)?;
                (local.name == name).then_some(*init)?
            }),
            _ => None,
        })
    };
    let ty = |name: &str| {
        init(name)
            .and_then(|e| inf.expr_type(e))
            .map(|(t, _)| t.clone())
    };
    // x * 2: the literal takes unsigned fixed<1,-1>; sizes and exponents add
    assert_eq!(
        ty("a"),
        Some(Ty::fixed(FixedFmt {
            signed: true,
            size: 17,
            exp: 7
        }))
    );
    // x + y: align on exponent 8, integer bits max(8, 0) + 1
    assert_eq!(
        ty("b"),
        Some(Ty::fixed(FixedFmt {
            signed: true,
            size: 17,
            exp: 8
        }))
    );
    assert_eq!(ty("c"), Some(Ty::BOOL));
    assert_eq!(ty("d"), Some(Ty::array(Base::Float, vec![3])));
}

#[test]
fn prototypes_connect_files() {
    let db = Database::new();
    let a = SourceFile::new(
        &db,
        "a.pf".into(),
        "float helper(float x);\nsurface s(float px_rc_ci[3]) {\n    px_rc_ci = helper(2) * {1, 1, 1};\n}\n".into(),
    );
    let b = SourceFile::new(
        &db,
        "b.pf".into(),
        "float helper(float x) {\n    return x / 2;\n}\n".into(),
    );
    let p = Program::new(&db, vec![a, b]);
    let out = check(&db, p);
    assert!(out.iter().all(|(_, ds)| ds.is_empty()), "{out:?}");
    // a prototype that disagrees with the other file's definition
    let c = SourceFile::new(
        &db,
        "c.pf".into(),
        "varying float helper(float x);\n".into(),
    );
    let p = Program::new(&db, vec![b, c]);
    let codes: Vec<String> = check(&db, p)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
        .collect();
    assert_eq!(codes, ["E0305"]);
}

#[test]
fn recursion_across_files_is_seen() {
    let db = Database::new();
    let a = SourceFile::new(
        &db,
        "a.pf".into(),
        "varying float pong(varying float x);\nvarying float ping(varying float x) {\n    return pong(x - 1);\n}\n".into(),
    );
    let b = SourceFile::new(
        &db,
        "b.pf".into(),
        "varying float ping(varying float x);\nvarying float pong(varying float x) {\n    return ping(x);\n}\n".into(),
    );
    let p = Program::new(&db, vec![a, b]);
    let codes: Vec<String> = check(&db, p)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
        .collect();
    assert_eq!(codes, ["E0207", "E0207"]);
}

#[test]
fn the_prelude_has_docs_and_pi() {
    let db = Database::new();
    let prelude = db.prelude();
    assert!(prelude.is_some());
    if let Some(p) = prelude {
        let tree = item_tree(&db, p);
        let sin = tree.items.iter().find_map(|i| match i {
            pfman_hir::item_tree::Item::Function(f) if f.name == "sin" => Some(f.doc.clone()),
            _ => None,
        });
        assert!(sin.is_some_and(|d| d.contains("sine")));
    }
    let (db, f) = one("float g() {\n    return PI;\n}\n");
    let env = file_env(&db, f);
    let pi = env
        .consts
        .get("PI")
        .and_then(|c| c.value.as_ref())
        .and_then(|v| v.as_f32());
    assert_eq!(pi, Some(std::f32::consts::PI));
    for name in [
        "abs",
        "sign",
        "min",
        "max",
        "clamp",
        "mix",
        "step",
        "smoothstep",
        "floor",
        "ceil",
        "mod",
        "sqrt",
        "pow",
        "exp",
        "log",
        "sin",
        "cos",
        "tan",
        "asin",
        "acos",
        "atan",
        "radians",
        "degrees",
        "length",
        "normalize",
        "distance",
        "faceforward",
        "reflect",
        "refract",
        "noise",
        "ambient",
        "diffuse",
        "specular",
        "phong",
        "printf",
    ] {
        assert!(
            env.functions.contains_key(name),
            "{name} missing from the prelude"
        );
    }
    // the C math functions (R-CALL-9): a uniform host function and a varying
    // counterpart each
    for (name, _) in pfman_hir::cmath::FUNCTIONS {
        assert_eq!(
            env.functions.get(name).map(Vec::len),
            Some(2),
            "{name}: a host function and a varying one"
        );
    }
}

#[test]
fn plastic_resolves_to_the_varying_library() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/shaders/plastic.pf");
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let (db, f) = one(&text);
    let inf = infer(&db, f, 0);
    let mut shown: Vec<String> = inf.calls.values().map(|c| c.display.clone()).collect();
    shown.sort();
    shown.dedup();
    assert_eq!(
        shown,
        [
            "varying float[3] ambient()",
            "varying float[3] diffuse(varying float N[3])",
            "varying float[3] faceforward(varying float[3] n, varying float[3] i)",
            "varying float[3] normalize(varying float[3] v)",
            "varying float[3] specular(varying float N[3], varying float V[3], varying float roughness)",
        ]
    );
    assert_eq!(inf.facts.light_loop_calls.len(), 2);
    assert!(inf.facts.illuminance.is_empty());
    let float3 = Ty::array(Base::Float, vec![3]);
    assert_eq!(
        local(&db, f, 0, "Nf"),
        Some((float3.clone(), Qual::Varying, true))
    );
    assert_eq!(
        local(&db, f, 0, "Ka"),
        Some((Ty::FLOAT, Qual::Uniform, false))
    );
    assert_eq!(
        local(&db, f, 0, "px_rc_ci"),
        Some((float3, Qual::Varying, false))
    );
}

#[test]
fn spotlight_uses_the_uniform_host_functions() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/shaders/spotlight.pf");
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let (db, f) = one(&text);
    let inf = infer(&db, f, 0);
    let shown: Vec<String> = inf.calls.values().map(|c| c.display.clone()).collect();
    // axis and the cone cosines are uniform: computed once, on the host
    assert!(
        shown.contains(&"extern \"C\" uniform float[3] normalize(uniform float[3] v)".to_string()),
        "{shown:?}"
    );
    assert!(
        shown.contains(&"extern \"C\" uniform float cos(uniform float x)".to_string()),
        "{shown:?}"
    );
    // per pixel: the beam and the soft edge
    assert!(
        shown.contains(&"varying float pow(varying float x, varying float y)".to_string()),
        "{shown:?}"
    );
    assert!(
        shown
            .iter()
            .any(|s| s.starts_with("varying float smoothstep(")),
        "{shown:?}"
    );
    assert_eq!(
        local(&db, f, 0, "cosangle").map(|x| x.1),
        Some(Qual::Varying)
    );
    assert_eq!(local(&db, f, 0, "axis").map(|x| x.1), Some(Qual::Uniform));
}

#[test]
fn shading_function_names_are_unique_across_files() {
    let db = Database::new();
    let a = SourceFile::new(
        &db,
        "a.pf".into(),
        "surface s(float px_rc_ci[3]) {\n    px_rc_ci = {1, 0, 0};\n}\n".into(),
    );
    let b = SourceFile::new(
        &db,
        "b.pf".into(),
        "surface s(float px_rc_ci[3], float k = 1) {\n    px_rc_ci = k * {0, 1, 0};\n}\n".into(),
    );
    let p = Program::new(&db, vec![a, b]);
    let out = check(&db, p);
    let codes: Vec<(String, String)> = out
        .iter()
        .flat_map(|(f, ds)| {
            let path = f.path(&db).clone();
            ds.iter().map(move |d| (path.clone(), d.code.clone()))
        })
        .collect();
    assert_eq!(codes, [("b.pf".to_string(), "E0307".to_string())]);
}

#[test]
fn two_files_with_the_same_shading_function_are_one_error() {
    // the same parameters too: still one problem, E0307, not E0306 besides
    let db = Database::new();
    let text = "surface s(float px_rc_ci[3]) {\n    px_rc_ci = {1, 0, 0};\n}\n";
    let a = SourceFile::new(&db, "a.pf".into(), text.into());
    let b = SourceFile::new(&db, "b.pf".into(), text.into());
    let out = check(&db, Program::new(&db, vec![a, b]));
    let found: Vec<(String, String, usize)> = out
        .iter()
        .flat_map(|(f, ds)| {
            let path = f.path(&db).clone();
            ds.iter()
                .map(move |d| (path.clone(), d.code.clone(), d.labels.len()))
        })
        .collect();
    assert_eq!(found, [("b.pf".to_string(), "E0307".to_string(), 1)]);
    // plain functions defined twice across files are still E0306
    let f = "float f() {\n    return 1;\n}\n";
    let a = SourceFile::new(&db, "c.pf".into(), f.into());
    let b = SourceFile::new(&db, "d.pf".into(), f.into());
    let out = check(&db, Program::new(&db, vec![a, b]));
    let codes: Vec<&str> = out
        .iter()
        .flat_map(|(_, ds)| ds.iter().map(|d| d.code.as_str()))
        .collect();
    assert_eq!(codes, ["E0306"]);
}

#[test]
fn the_database_is_a_send_snapshot_handle() {
    fn send<T: Send + Clone + 'static>() {}
    send::<Database>();
    // a snapshot on another thread sees the same answers
    let (db, f) = one("float g(float x) {\n    return x;\n}\n");
    let snapshot = db.clone();
    let handle = std::thread::spawn(move || infer(&snapshot, f, 0).local_types.len());
    assert_eq!(handle.join().ok(), Some(1));
}

/// notes.md: code after a `break`, `continue` or `return` taken under varying
/// control, up to the end of the construct it leaves, is varying control flow;
/// a varying `break` also makes the loop's later iterations varying.
#[test]
fn varying_exits_taint_what_follows_them() {
    let q = |text: &str, names: &[&str]| -> Vec<Qual> {
        let (db, f) = one(text);
        names
            .iter()
            .map(|n| local(&db, f, 0, n).map_or(Qual::Uniform, |x| x.1))
            .collect()
    };
    use Qual::{Uniform as U, Varying as V};
    let cont = "varying float g(varying float v) {\n float i;\n float a = 0;\n float b = 0;\n float c = 0;\n\
                for (i = 0; i < 4; i++) {\n a = 1;\n if (v > i) continue;\n b = 1;\n }\n c = 1;\n return a + b + c;\n}\n";
    assert_eq!(q(cont, &["i", "a", "b", "c"]), [U, U, V, U]);
    let brk = cont.replace("continue", "break");
    assert_eq!(q(&brk, &["i", "a", "b", "c"]), [U, V, V, U]);
    let ret = "varying float h(varying float v) {\n float a = 0;\n float b = 0;\n a = 1;\n if (v > 0) return 0;\n b = 1;\n return a + b;\n}\n";
    assert_eq!(q(ret, &["a", "b"]), [U, V]);
    // a uniform break leaves everything uniform
    let ubrk = brk.replace("if (v > i)", "if (i > 2)");
    assert_eq!(q(&ubrk, &["i", "a", "b", "c"]), [U, U, U, U]);
}

#[test]
fn defaults_and_shading_functions_for_scene_binding() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/shaders/spotlight.pf");
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let (db, f) = one(&text);
    let defaults = pfman_hir::queries::param_defaults(&db, f, 0);
    // px_rc_l, px_rc_cl, intensity, lightcolor, from, to, coneangle, conedeltaangle, beamdistribution
    assert_eq!(defaults.len(), 9);
    assert!(defaults[0].is_none() && defaults[1].is_none());
    let shown: Vec<String> = defaults
        .iter()
        .skip(2)
        .map(|d| d.as_ref().map(|v| v.to_string()).unwrap_or_default())
        .collect();
    assert_eq!(shown[0], "1");
    assert_eq!(shown[1], "{1, 1, 1}");
    assert_eq!(shown[3], "{0, 0, 1}");
    // radians(30), folded in binary32
    assert_eq!(
        defaults[6].as_ref().and_then(|v| v.as_f32()),
        Some(30f32.to_radians())
    );
    let p = Program::new(&db, vec![f]);
    let shaders = pfman_hir::queries::shading_functions(&db, p);
    assert_eq!(shaders.len(), 1);
    assert_eq!(shaders[0].0, "spotlight");
    assert_eq!(shaders[0].1, pfman_hir::hir::ShadingKind::Light);
}

#[test]
fn a_user_function_shadows_the_intrinsic_with_its_parameters() {
    let (db, f) = one(
        "varying float[3] diffuse(varying float n[3]) {\n    return n;\n}\n\
         surface s(float px_rc_n[3], float px_rc_ci[3]) {\n    px_rc_ci = diffuse(px_rc_n);\n}\n",
    );
    let p = Program::new(&db, vec![f]);
    let out = check(&db, p);
    assert!(out.iter().all(|(_, ds)| ds.is_empty()), "{out:?}");
    let inf = infer(&db, f, 1);
    assert!(
        inf.calls
            .values()
            .all(|c| matches!(c.callee, Callee::Fn(_)))
    );
    assert!(inf.facts.light_loop_calls.is_empty());
}

#[test]
fn a_declaration_in_a_for_is_one_error_and_scoped_to_the_loop() {
    let db = Database::new();
    let a = SourceFile::new(
        &db,
        "a.pf".into(),
        "float f(float n) {\n    float s = 0;\n    for (float i = 0; i < n; i++)\n        s = s + i;\n    \
         for (float i = 0; i < n; i++) {\n        s = s * i;\n    }\n    return s;\n}\n"
            .into(),
    );
    let p = Program::new(&db, vec![a]);
    let codes: Vec<String> = check(&db, p)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
        .collect();
    // the syntax error only: no unknown `i`, no unused `i`, no duplicate `i`
    assert_eq!(codes, ["E0005", "E0005"]);
    // outside the loop the name is gone
    let b = SourceFile::new(
        &db,
        "b.pf".into(),
        "float g(float n) {\n    for (float i = 0; i < n; i++)\n        n = n - 1;\n    return i;\n}\n"
            .into(),
    );
    let p = Program::new(&db, vec![b]);
    let codes: Vec<String> = check(&db, p)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
        .collect();
    assert_eq!(codes, ["E0005", "E0101"]);
}

/// The diagnostics of a one-file program: (code, help, fix text).
fn diagnostics(text: &str) -> Vec<(String, Option<String>, Option<String>)> {
    let (db, f) = one(text);
    let program = Program::new(&db, vec![f]);
    check(&db, program)
        .into_iter()
        .flat_map(|(_, ds)| ds)
        .map(|d| (d.code, d.help, d.fix.map(|(_, t)| t)))
        .collect()
}

const MATTE_KDD: &str = "surface matte(float px_rc_n[3], float px_rc_i[3],\n\
     float px_rc_cs[3], float px_rc_os[3],\n\
     float px_rc_ci[3], float px_rc_oi[3],\n\
     float Ka = 1, float Kd = 1)\n\
     {\n\
     float Nf[3] = faceforward(normalize(px_rc_n), px_rc_i);\n\
     px_rc_oi = px_rc_os;\n\
     px_rc_ci[$1] = px_rc_os[$1] * px_rc_cs[$1] * (Ka * ambient()[$1] + Kdd * diffuse(Nf)[$1]);\n\
     }\n";

#[test]
fn an_unknown_name_suggests_the_closest_name_in_scope() {
    let ds = diagnostics(MATTE_KDD);
    // `Kd` is unused once `Kdd` stands in its place
    let codes: Vec<&str> = ds.iter().map(|d| d.0.as_str()).collect();
    assert_eq!(codes, ["W0403", "E0101"], "{ds:?}");
    let (_, help, fix) = &ds[1];
    let help = help.as_deref().unwrap_or_default();
    assert!(
        help.contains("did you mean `Kd`, a parameter in scope?"),
        "{help}"
    );
    assert_eq!(fix.as_deref(), Some("Kd"));
    // the fix applied: no errors left
    let fixed = MATTE_KDD.replace("Kdd", "Kd");
    assert!(diagnostics(&fixed).is_empty());
}

#[test]
fn suggestions_are_the_names_in_scope_only() {
    // a local of a block that has ended, one declared later, one of another
    // branch: none is in scope, so none is suggested
    let out_of_scope = "float f(float x) {\n\
         if (x > 0) {\n        float total = x;\n    } else {\n        total = 1;\n    }\n\
         float y = totl;\n\
         float totl2 = 2;\n\
         return y;\n}\n";
    let ds = diagnostics(out_of_scope);
    let e0101: Vec<_> = ds.iter().filter(|d| d.0 == "E0101").collect();
    assert_eq!(e0101.len(), 2, "{ds:?}");
    for (_, help, fix) in &e0101 {
        assert_eq!(*fix, None, "{ds:?}");
        assert!(
            help.as_deref()
                .unwrap_or_default()
                .starts_with("declare it before use")
        );
    }
    // in scope: a local of an enclosing block, a `for` loop's variable, a
    // top-level constant; the innermost of equally close names wins
    let in_scope = "uniform float scale = 2;\n\
         float f(float x) {\n\
         float acc = 0;\n\
         for (float i = 0; i < 3; i += 1) {\n\
         acc += ii * scal;\n\
         }\n\
         return acc + x;\n}\n";
    let fixes: Vec<Option<String>> = diagnostics(in_scope)
        .into_iter()
        .filter(|d| d.0 == "E0101")
        .map(|d| d.2)
        .collect();
    assert_eq!(fixes, [Some("i".to_string()), Some("scale".to_string())]);
    // a name too far from every other is not guessed at
    let far = "float f(float x) {\n    return x + y;\n}\n";
    let ds = diagnostics(far);
    assert_eq!(ds.len(), 1);
    assert_eq!(ds[0].2, None);
}

#[test]
fn uniform_fixed_arguments_pick_the_uniform_overloads() {
    // issue 13, defect 8: sqrt / normalize of a uniform fixed value were E0302
    let (db, f) = one(
        "surface s(fixed<16, 8> u = 0.5, fixed<16, 8> w[3] = {1, 2, 2}) {\n\
         float a = sqrt(u);\n\
         float n[3] = normalize(w);\n\
         printf(\"%f %f\\n\", a, n[0]);\n}\n",
    );
    let program = Program::new(&db, vec![f]);
    let codes: Vec<String> = check(&db, program)
        .into_iter()
        .flat_map(|(_, ds)| ds.into_iter().map(|d| d.code))
        .collect();
    assert!(codes.is_empty(), "{codes:?}");
    let inf = infer(&db, f, 0);
    let shown: Vec<String> = inf.calls.values().map(|c| c.display.clone()).collect();
    assert!(
        shown
            .iter()
            .any(|s| s == "extern \"C\" uniform float sqrt(uniform float x)"),
        "{shown:?}"
    );
    assert!(
        shown
            .iter()
            .any(|s| s.starts_with("extern \"C\" uniform float[3] normalize")),
        "{shown:?}"
    );
    assert_eq!(
        local(&db, f, 0, "a"),
        Some((Ty::FLOAT, Qual::Uniform, true))
    );
}
