//! The C math functions (`atan2`, `fmod`, `cbrt`, …, docs/builtins.md) through
//! the real pipeline (scene, binding, code generation, the simulator) match the
//! f64 reference renderer, declared by a user's `extern "C"` prototypes and
//! called with varying and uniform arguments.

mod common;

use pfman_render::render;

const C_MATH: &str = "extern \"C\" float atan2(float y, float x);
extern \"C\" float fmod(float a, float b);
extern \"C\" float fabs(float x);
surface c_math(varying float px_rc_s, varying float px_rc_t, float px_rc_ci[3],
               float px_rc_oi[3], float px_rc_os[3], float k = 2.5) {
    float y = px_rc_t - 0.5;
    float x = px_rc_s - 0.5;
    uniform float u = tanh(k) * cbrt(k) / round(k + 0.5);
    px_rc_oi = px_rc_os;
    px_rc_ci = {0.5 + atan2(y, x) / 8 + 0.1 * sinh(x) * cosh(y),
                fabs(fmod(8 * x, 1.0)) * 0.5 + 0.25 * u,
                0.1 * log2(1 + hypot(x, y)) + 0.1 * exp2(y) + 0.2 * log10(1 + fabs(y) * 9)
                  + 0.1 * trunc(4 * px_rc_s) + 0.1 * copysign(0.5, x)};
}
";

#[test]
fn c_math_functions_render_like_the_reference() {
    let text = "Format 32 24 1\n\
                Projection \"perspective\" \"fov\" [40]\n\
                Translate 0 0 5\n\
                WorldBegin\n\
                \x20 Surface \"c_math\" \"k\" [1.75]\n\
                \x20 Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0] \"st\" [0 0  1 0  1 1  0 1]\n\
                WorldEnd\n";
    let (scene, mut files) = common::scene_named("c_math.rib", text);
    let s = common::shader_set(&[("c_math.pf", C_MATH)]);
    let frame = match render(&scene, &s, &common::pixelflow(), &mut files) {
        Ok(f) => f,
        Err(ds) => panic!("render failed: {ds:?}"),
    };
    let image = pfman_ref::render(&scene, &s).expect("reference renders");
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    assert!(c.compared > 500, "{}", c.compared);
    assert!(
        c.max_diff <= 2,
        "largest difference {}/255 at {:?}",
        c.max_diff,
        c.worst
    );
    // the image is not flat: the fmod stripes and the angle vary
    let rgb = image.to_rgb8();
    let greens: Vec<u8> = rgb.chunks(3).map(|p| p[1]).collect();
    let (lo, hi) = (greens.iter().min(), greens.iter().max());
    assert!(hi.zip(lo).is_some_and(|(h, l)| h - l > 60), "{lo:?} {hi:?}");
}
