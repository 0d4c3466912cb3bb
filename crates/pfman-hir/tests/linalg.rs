//! Linear algebra on arrays as inference records it for the IDE and codegen:
//! constant inverses folded (checked against inverses computed by hand), the
//! Einstein analysis of statements, the color lint's fix, hover on operators.

use pfman_hir::consteval::ConstVal;
use pfman_hir::hir::{Expr, ExprId};
use pfman_hir::infer::OpInfo;
use pfman_hir::queries::{ast_id_map, body, body_source_map, infer};
use pfman_hir::ty::{Base, Ty};
use pfman_hir::{Database, Program, SourceFile, check};
use pfman_syntax::TextSize;

fn one(text: &str) -> (Database, SourceFile) {
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), text.into());
    (db, f)
}

fn matrix(rows: &[&[f32]]) -> ConstVal {
    ConstVal::Array(
        rows.iter()
            .map(|r| ConstVal::Array(r.iter().map(|x| ConstVal::float(*x)).collect()))
            .collect(),
    )
}

/// The folded inverses of item `item`, in expression order.
fn folded(db: &Database, f: SourceFile, item: u32) -> Vec<ConstVal> {
    infer(db, f, item)
        .ops
        .values()
        .filter_map(|op| match op {
            OpInfo::Inverse { folded, .. } | OpInfo::DivideByMatrix { folded, .. } => {
                folded.clone()
            }
            _ => None,
        })
        .collect()
}

#[test]
fn constant_inverses_fold_to_the_hand_computed_values() {
    let (db, f) = one(
        "uniform float T[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {1, 2, 3, 1}};\n\
         float[3][3] f() {\n\
             float a[3][3] = 1 / {{1, 2, 3}, {0, 1, 4}, {5, 6, 0}};\n\
             return a;\n}\n\
         float[4][4] g() {\n\
             float b[4][4] = 1 / {{0, 0, 0, 2}, {0, 1, 0, 0}, {0, 0, 4, 0}, {1, 0, 0, 0}};\n\
             return b + 1 / T;\n}\n",
    );
    // det 1; the cofactor matrix transposed, by hand
    assert_eq!(
        folded(&db, f, 1),
        vec![matrix(&[
            &[-24.0, 18.0, 5.0],
            &[20.0, -15.0, -4.0],
            &[-5.0, 4.0, 1.0]
        ])]
    );
    // a row swap with scales: swap back, unscale; the translation inverts to −t
    assert_eq!(
        folded(&db, f, 2),
        vec![
            matrix(&[
                &[0.0, 0.0, 0.0, 1.0],
                &[0.0, 1.0, 0.0, 0.0],
                &[0.0, 0.0, 0.25, 0.0],
                &[0.5, 0.0, 0.0, 0.0]
            ]),
            matrix(&[
                &[1.0, 0.0, 0.0, 0.0],
                &[0.0, 1.0, 0.0, 0.0],
                &[0.0, 0.0, 1.0, 0.0],
                &[-1.0, -2.0, -3.0, 1.0]
            ]),
        ]
    );
    let diags = check(&db, Program::new(&db, vec![f]));
    assert!(diags.iter().all(|(_, d)| d.is_empty()), "{diags:?}");
}

#[test]
fn inverse_and_division_types() {
    let (db, f) = one("float[3] f(fixed<8, 4> m[3][3], float b[3]) {\n\
             float i[3][3] = 2 / m;\n\
             return b / m + i * b;\n}\n");
    let inf = infer(&db, f, 0);
    let ops: Vec<&OpInfo> = inf.ops.values().collect();
    let m = Ty::array(
        Base::Fixed(pfman_hir::ty::FixedFmt {
            signed: true,
            size: 8,
            exp: 4,
        }),
        vec![3, 3],
    );
    assert!(ops.contains(&&OpInfo::Inverse {
        of: m.clone(),
        folded: None
    }));
    assert!(ops.contains(&&OpInfo::DivideByMatrix {
        of: m,
        result: Ty::array(Base::Float, vec![3]),
        folded: None
    }));
    assert!(ops.contains(&&OpInfo::Contraction {
        n: 3,
        result: Ty::array(Base::Float, vec![3])
    }));
}

/// The root expression of the `n`-th expression statement of item `item`.
fn stmt_root(db: &Database, f: SourceFile, item: u32, n: usize) -> ExprId {
    let b = body(db, f, item);
    b.stmts
        .iter()
        .filter_map(|s| match s {
            pfman_hir::hir::Stmt::Expr(e) => Some(*e),
            _ => None,
        })
        .nth(n)
        .unwrap()
}

#[test]
fn the_einstein_analysis_is_recorded_per_statement() {
    let (db, f) = one(
        "surface s(float px_rc_n[3], float px_rc_cs[3], float px_rc_ci[3], float m[3][4], float v[4]) {\n\
             float r[3];\n\
             r[$1] = m[$1][$2] * v[$2];\n\
             px_rc_ci[$1] = px_rc_cs[$1] * diffuse(normalize(px_rc_n))[$1] + r[$1];\n}\n",
    );
    let inf = infer(&db, f, 0);
    let e0 = inf.einstein_at(stmt_root(&db, f, 0, 0)).unwrap();
    assert_eq!(e0.free, vec![(1, 3)]);
    assert_eq!(e0.summed, vec![(2, 4)]);
    assert_eq!(e0.extent(2), Some(4));
    assert!(e0.once_calls.is_empty() && e0.per_index_calls.is_empty());
    assert_eq!(e0.value_ty, Ty::FLOAT);
    let e1 = inf.einstein_at(stmt_root(&db, f, 0, 1)).unwrap();
    assert_eq!(e1.free, vec![(1, 3)]);
    assert!(e1.summed.is_empty());
    // diffuse (and normalize inside it) use no index: they run once
    let b = body(&db, f, 0);
    let names: Vec<&str> = e1
        .once_calls
        .iter()
        .filter_map(|c| match b.expr(*c) {
            Expr::Call { callee, .. } => Some(callee.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(names, vec!["diffuse", "normalize"]);
    let diags = check(&db, Program::new(&db, vec![f]));
    assert!(diags.iter().all(|(_, d)| d.is_empty()), "{diags:?}");
}

#[test]
fn an_einstein_sum_of_fixed_products_grows_by_log2_n_bits() {
    let (db, f) = one("fixed<20, 8> f(fixed<7, 4> a[5], fixed<7, 4> b[5]) {\n\
             fixed<20, 8> s;\n\
             s = a[$1] * b[$1];\n\
             return s;\n}\n");
    let inf = infer(&db, f, 0);
    let e = inf.einstein_at(stmt_root(&db, f, 0, 0)).unwrap();
    assert_eq!(e.summed, vec![(1, 5)]);
    // a product fixed<14, 8>, five of them summed: ⌈log2 5⌉ = 3 more bits
    assert_eq!(
        e.value_ty,
        Ty::fixed(pfman_hir::ty::FixedFmt {
            signed: true,
            size: 17,
            exp: 8
        })
    );
}

#[test]
fn a_user_function_called_per_index_value_repeats_its_light_pass() {
    let (db, f) = one(
        "varying float lit(varying float n) { return diffuse({n, 0, 0})[0]; }\n\
         surface s(float px_rc_n[3], float px_rc_ci[3]) {\n\
             px_rc_ci[$1] = lit(px_rc_n[$1]);\n}\n\
         surface t(float px_rc_n[3], float px_rc_ci[3]) {\n\
             px_rc_ci[$1] = lit(px_rc_n[0]) * px_rc_n[$1];\n}\n",
    );
    let diags = check(&db, Program::new(&db, vec![f]));
    let codes: Vec<&str> = diags
        .iter()
        .flat_map(|(_, d)| d.iter().map(|x| x.code.as_str()))
        .collect();
    // the call in `s` runs per value of `$1`; the one in `t` runs once
    assert_eq!(codes, vec!["E0411"], "{diags:?}");
}

#[test]
fn the_color_lint_carries_the_einstein_rewrite_as_a_fix() {
    let text = "surface matte(float px_rc_n[3], float px_rc_cs[3], float px_rc_os[3], float px_rc_ci[3], float Ka = 1, float Kd = 1) {\n\
             float Nf[3] = normalize(px_rc_n);\n\
             px_rc_ci = px_rc_os * px_rc_cs * (Ka*ambient() + Kd*diffuse(Nf));\n}\n";
    let (db, f) = one(text);
    let diags = check(&db, Program::new(&db, vec![f]));
    let d: Vec<_> = diags.iter().flat_map(|(_, d)| d.iter()).collect();
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0].code, "W0501");
    let (range, replacement) = d[0].fix.clone().unwrap();
    let stmt = "px_rc_ci = px_rc_os * px_rc_cs * (Ka*ambient() + Kd*diffuse(Nf))";
    let start = text.find(stmt).unwrap();
    assert_eq!(
        (usize::from(range.start()), usize::from(range.end())),
        (start, start + stmt.len())
    );
    assert_eq!(
        replacement,
        "px_rc_ci[$1] = px_rc_os[$1] * px_rc_cs[$1] * (Ka * ambient()[$1] + Kd * diffuse(Nf)[$1])"
    );
    // applying the fix leaves a file that checks clean
    let fixed = format!(
        "{}{}{}",
        &text[..start],
        replacement,
        &text[start + stmt.len()..]
    );
    let (db2, f2) = one(&fixed);
    let diags = check(&db2, Program::new(&db2, vec![f2]));
    assert!(
        diags.iter().all(|(_, d)| d.is_empty()),
        "{fixed}\n{diags:?}"
    );
}

/// What the operator expressions say they compute (`OpInfo::describe`, which
/// the editor's hover shows; pfman-ide's tests check the hover itself).
#[test]
fn operators_describe_what_they_compute() {
    let text = "float[3] f(float m[3][3], float w[4][4], float u[3], float v[3], float p[2]) {\n\
         float a[3] = m * u;\n\
         float b[4][4] = 1 / w;\n\
         float c[3] = u ^ v;\n\
         float d[2][2] = p ^ p;\n\
         return a + c + b[0][0] * d[0][1] * u;\n}\n";
    let (db, f) = one(text);
    // the innermost expression at the operator, and what it computes
    let at = |needle: &str, k: usize| {
        let off = text.find(needle).unwrap() + k;
        let start = ast_id_map(&db, f).items[0].node.start();
        let rel = TextSize::from(off as u32) - start;
        let e = body_source_map(&db, f, 0).expr_at(rel)?;
        infer(&db, f, 0).op_info(e).map(OpInfo::describe)
    };
    assert_eq!(
        at("m * u", 2).as_deref(),
        Some("contraction over 3 → float[3]")
    );
    assert_eq!(at("1 / w", 2).as_deref(), Some("inverse of float[4][4]"));
    assert_eq!(at("u ^ v", 2).as_deref(), Some("cross product → float[3]"));
    assert_eq!(
        at("p ^ p", 2).as_deref(),
        Some("wedge product of 2-vectors → float[2][2]")
    );
    // on a name, and on a scalar product: no operator description
    assert_eq!(at("m * u", 0), None);
    assert_eq!(at("* d[0][1]", 0), None);
}
