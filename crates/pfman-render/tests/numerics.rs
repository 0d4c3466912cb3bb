//! Hard cases stay numerically stable (issue 13): small scenes and shaders run
//! through the real pipeline (scene, binding, code generation, the simulator)
//! and compared with the f64 reference renderer, category by category. Each
//! case also checks that its image is not trivially dark, so a pass means
//! something.

mod common;

use pfman_diag::Files;
use pfman_render::{RenderOutput, render};
use pfman_scene::Scene;

/// Renders `text` with the extra shaders and the standard ones in both
/// renderers; the frame and the reference image.
fn both(text: &str, extra: &[(&str, &str)]) -> (RenderOutput, pfman_ref::Image) {
    let (scene, mut files): (Scene, Files) = common::scene_named("numerics.rib", text);
    let s = common::shader_set(extra);
    let frame = match render(&scene, &s, &common::pixelflow(), &mut files) {
        Ok(f) => f,
        Err(ds) => panic!("render failed: {ds:?}"),
    };
    let image = pfman_ref::render(&scene, &s).expect("reference renders");
    (frame, image)
}

/// The largest channel difference off silhouettes, the pixels compared, and the
/// mean of the reference's covered pixels' green channel (in 1/255).
fn compare(frame: &RenderOutput, image: &pfman_ref::Image) -> (u8, usize, f64) {
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    let rgb = image.to_rgb8();
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, px) in rgb.chunks(3).enumerate() {
        if image.coverage.get(i).copied().unwrap_or(0.0) > 0.0 {
            sum += f64::from(px[1]);
            n += 1;
        }
    }
    (c.max_diff, c.compared, sum / n.max(1) as f64)
}

// ---------- matrix inverses: badly scaled, singular ----------

/// `d` comes in as the scene's (0, 0, 1) through the current transform, so a
/// `Scale 1 1 s` makes it (0, 0, s); the shader inverts diag(1, 1, d[2], 1)
/// (varying through px_rc_s) and multiplies back: green is d[2] · (1/m)[2][2],
/// 1 for every invertible scale, and red (1/m)[0][0], 1 too. A singular matrix
/// (s = 0) gives the zero matrix: green 0.
const SCALED: &str = "surface scaled(varying float px_rc_s, float px_rc_ci[3], float px_rc_oi[3],
                         float px_rc_os[3], transform_as_vector float d[3] = {0, 0, 1}) {
    float one = 1 + 0 * px_rc_s;
    float m[4][4] = {{one, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, d[2] * one, 0}, {0, 0, 0, 1}};
    float i[4][4] = 1 / m;
    px_rc_oi = px_rc_os;
    px_rc_ci = {0.8 * i[0][0], 0.8 * d[2] * i[2][2], 0.25 + 0.5 * px_rc_s};
}
";

fn scaled_scene(s: &str) -> String {
    format!(
        "Format 32 24 1\n\
         Projection \"perspective\" \"fov\" [40]\n\
         Translate 0 0 5\n\
         WorldBegin\n\
         \x20 AttributeBegin\n\
         \x20   Scale 1 1 {s}\n\
         \x20   Surface \"scaled\" \"d\" [0 0 1]\n\
         \x20   Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0] \"st\" [0 0  1 0  1 1  0 1]\n\
         \x20 AttributeEnd\n\
         WorldEnd\n"
    )
}

#[test]
fn a_scene_scaled_by_a_tiny_factor_inverts_its_matrix_like_the_reference() {
    // issue 13, defect 4: with the old rule (pivot ≤ 1e-5 × largest entry)
    // diag(1, 1, 1e-6, 1) and diag(1, 1, 1e-7, 1) were singular: black
    for s in ["1", "1e-3", "1e-6", "1e-7", "1e-12"] {
        let (frame, image) = both(&scaled_scene(s), &[("scaled.pf", SCALED)]);
        let (diff, compared, green) = compare(&frame, &image);
        eprintln!(
            "Scale 1 1 {s}: max diff {diff}/255 over {compared} pixels, green {green:.1}/255"
        );
        assert!(compared > 500, "{s}: {compared}");
        assert!(diff <= 1, "Scale 1 1 {s}: largest difference {diff}/255");
        // 0.8 · 255 = 204: the inverse is right, not zero
        assert!((green - 204.0).abs() <= 1.0, "Scale 1 1 {s}: green {green}");
    }
    // scale(1, 1, 0) is singular in both: zero, so green is 0
    let (frame, image) = both(&scaled_scene("0"), &[("scaled.pf", SCALED)]);
    let (diff, compared, green) = compare(&frame, &image);
    assert!(compared > 500 && diff <= 1, "{diff} over {compared}");
    assert_eq!(green, 0.0);
}

// ---------- sin and cos: range reduction ----------

/// Red and green: 0.5 + 0.5·sin and cos of a varying `x` (plus 0·s), blue the
/// uniform sin of the same `x`; the varying values are also printed.
const TRIG: &str = "surface trig(varying float px_rc_s, float px_rc_ci[3], float px_rc_oi[3],
                       float px_rc_os[3], float x = 0) {
    float v = x + 0 * px_rc_s;
    float s = sin(v);
    float c = cos(v);
    printf(\"s = %f, c = %f\\n\", s, c);
    px_rc_oi = px_rc_os;
    px_rc_ci = {0.5 + 0.5 * s, 0.5 + 0.5 * c, 0.5 + 0.5 * sin(x)};
}
";

fn trig_scene(x: f64) -> String {
    format!(
        "Format 16 12 1\n\
         Projection \"perspective\" \"fov\" [40]\n\
         Translate 0 0 5\n\
         WorldBegin\n\
         \x20 Surface \"trig\" \"x\" [{x:e}]\n\
         \x20 Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0] \"st\" [0 0  1 0  1 1  0 1]\n\
         WorldEnd\n"
    )
}

#[test]
fn sin_and_cos_stay_in_range_and_match_the_reference() {
    // issue 13, defect 2: sin(1e9) ≈ −9688, sin(1e20) = −inf, cos(0) = 0.99999988
    for x in [
        0.0,
        std::f64::consts::FRAC_PI_2,
        -3.7,
        1e4,
        98765.4,
        1e9,
        1e20,
    ] {
        let text = trig_scene(x);
        let (scene, mut files): (Scene, Files) = common::scene_named("trig.rib", &text);
        let s = common::shader_set(&[("trig.pf", TRIG)]);
        let opts = pfman_render::RenderOptions {
            debug_pixel: Some((8, 6)),
            ..pfman_render::RenderOptions::default()
        };
        let frame = pfman_render::render_with(&scene, &s, &common::pixelflow(), &mut files, &opts)
            .unwrap_or_else(|ds| panic!("render failed: {ds:?}"));
        let printed: Vec<f64> = frame
            .debug_trace
            .iter()
            .find(|l| l.starts_with("s = "))
            .unwrap_or_else(|| panic!("{x}: no trace: {:?}", frame.debug_trace))
            .split([' ', ',', '='])
            .filter_map(|w| w.parse::<f64>().ok())
            .collect();
        assert_eq!(printed.len(), 2, "{printed:?}");
        let xf = f64::from(x as f32);
        for (v, want) in printed.iter().zip([xf.sin(), xf.cos()]) {
            assert!((-1.0..=1.0).contains(v), "{x}: {v}");
            if x.abs() <= 1e5 {
                assert!((v - want).abs() <= 2.5e-7, "{x}: {v} vs {want}");
            }
        }
        if x == 0.0 {
            assert_eq!(printed, [0.0, 1.0]);
        }
        if x.abs() <= 1e5 {
            let image = pfman_ref::render(&scene, &s).expect("reference renders");
            let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
            assert!(
                c.compared > 100 && c.max_diff <= 1,
                "{x}: {} over {}",
                c.max_diff,
                c.compared
            );
        }
        // the uniform sin (blue) is the varying one (red), bit for bit and so
        // in the image
        let px = &frame.rgb8[(6 * 16 + 8) * 3..(6 * 16 + 8) * 3 + 3];
        assert_eq!(px[0], px[2], "{x}: {px:?}");
    }
}

// ---------- overloads the backend must lower: atan(y, x), sqrt of uniform fixed ----------

/// Red: sqrt and normalize of uniform fixed parameters (the uniform overloads,
/// issue 13 defect 8); green: atan(y, 0) with y varying; blue: atan(y, x) with
/// both varying, through 0 at the polygon's centre (defect 1).
const ANGLES: &str =
    "surface angles(varying float px_rc_s, varying float px_rc_t, float px_rc_ci[3],
                         float px_rc_oi[3], float px_rc_os[3],
                         fixed<16, 8> a = 0.25, fixed<16, 8> w[3] = {0, 3, 4}) {
    float y = px_rc_t - 0.5;
    float x = px_rc_s - 0.5;
    px_rc_oi = px_rc_os;
    px_rc_ci = {sqrt(a) + 0.25 * normalize(w)[1],
                0.5 + atan(y, 0) / 4,
                0.5 + atan(y, x) / 8};
}
";

#[test]
fn two_argument_atan_and_uniform_fixed_overloads_render_like_the_reference() {
    let text = "Format 32 24 1\n\
                Projection \"perspective\" \"fov\" [40]\n\
                Translate 0 0 5\n\
                WorldBegin\n\
                \x20 Surface \"angles\"\n\
                \x20 Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0] \"st\" [0 0  1 0  1 1  0 1]\n\
                WorldEnd\n";
    let (frame, image) = both(text, &[("angles.pf", ANGLES)]);
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    assert!(c.compared > 500, "{}", c.compared);
    assert!(
        c.max_diff <= 1,
        "largest difference {}/255 at {:?}",
        c.max_diff,
        c.worst
    );
    // red is sqrt(0.25) + 0.25 · 0.6 = 0.65 everywhere on the polygon
    let rgb = image.to_rgb8();
    let covered: Vec<&[u8]> = rgb
        .chunks(3)
        .enumerate()
        .filter(|(i, _)| image.coverage.get(*i).copied().unwrap_or(0.0) > 0.0)
        .map(|(_, p)| p)
        .collect();
    assert!(
        covered.iter().all(|p| (i32::from(p[0]) - 166).abs() <= 1),
        "{:?}",
        covered.first()
    );
    // green spans both sides of atan(y, 0) = ±π/2: 0.5 ± 0.39
    assert!(covered.iter().any(|p| p[1] < 40) && covered.iter().any(|p| p[1] > 215));
}
