//! Hard cases stay numerically stable (issue 13): small scenes and shaders run
//! through the real pipeline (scene, binding, code generation, the simulator)
//! and compared with the f64 reference renderer, category by category. Each
//! case also checks that its image is not trivially dark, so a pass means
//! something.

mod common;

use pfman_diag::Files;
use pfman_render::{Frame, Shaders, render};
use pfman_scene::Scene;

/// Renders `text` with the extra shaders and the standard ones in both
/// renderers; the frame and the reference image.
fn both(text: &str, extra: &[(&str, &str)]) -> (Frame, pfman_ref::Image) {
    let (scene, mut files): (Scene, Files) = common::scene_named("numerics.rib", text);
    let (s, r): (Shaders, pfman_ref::ShaderSet) = common::shader_sets(extra);
    let frame = match render(&scene, &s, &common::pixelflow(), &mut files) {
        Ok(f) => f,
        Err(ds) => panic!("render failed: {ds:?}"),
    };
    let image = pfman_ref::render(&scene, &r).expect("reference renders");
    (frame, image)
}

/// The largest channel difference off silhouettes, the pixels compared, and the
/// mean of the reference's covered pixels' green channel (in 1/255).
fn compare(frame: &Frame, image: &pfman_ref::Image) -> (u8, usize, f64) {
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
