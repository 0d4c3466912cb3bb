//! `queries::uniform_reason`: why a shading parameter must be uniform (what a
//! scene's per-vertex value for it, E0734, is told).

use pfman_hir::queries::{UniformReason, uniform_reason};
use pfman_hir::ty::Qual;
use pfman_hir::{Database, SourceFile};

const SHADERS: &str = "\
surface loopmatte(float px_rc_cs[3], float px_rc_ci[3], float Kd = 1)
{
    float k = 0;
    float j;
    for (j = 0; j < Kd; j += 1) {
        k += 0.25;
    }
    px_rc_ci = k * px_rc_cs;
}

surface tinted(float px_rc_cs[3], float px_rc_ci[3], uniform float Kd = 1, varying float tint = 1)
{
    px_rc_ci = Kd * tint * px_rc_cs;
}
";

fn reason(param: u32, item: u32) -> Option<UniformReason> {
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), SHADERS.into());
    uniform_reason(&db, f, item, param).clone()
}

#[test]
fn a_parameter_bounding_a_uniform_loop_is_blocked_by_that_loop() {
    let r = reason(2, 0).expect("Kd is a uniform parameter");
    assert_eq!(r.written, None, "Kd has no qualifier");
    let why = r
        .blocking
        .expect("declared varying, loopmatte would not check");
    assert!(why.contains("loop"), "{why}");
}

#[test]
fn a_parameter_declared_uniform_but_used_freely_needs_no_more_than_a_qualifier() {
    let r = reason(2, 1).expect("Kd is a uniform parameter");
    assert_eq!(r.written, Some(Qual::Uniform));
    assert_eq!(r.blocking, None, "Kd varying would still check");
}

#[test]
fn varying_parameters_and_non_parameters_have_no_reason() {
    // tint is varying; px_rc_ci is a context parameter (varying); 9 is no parameter
    assert_eq!(reason(3, 1), None);
    assert_eq!(reason(1, 1), None);
    assert_eq!(reason(9, 1), None);
    // item 7 does not exist
    assert_eq!(reason(0, 7), None);
}
