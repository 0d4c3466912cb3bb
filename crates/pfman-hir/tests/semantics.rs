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
}
