//! Scenes compared with the f64 reference renderer (`pfman-ref`): every standard
//! surface under every light type, a fixed-point shader, a shader with a
//! contraction, a varying matrix inverse and a varying index, and nested varying
//! `if`s with a varying `break`. Each test also checks that its image is not
//! trivially dark, so that a pass means something.

mod common;

use std::path::Path;

use common::{fixture, pipeline, reference};
use pfman_diag::Files;
use pfman_render::RenderOutput;
use pfman_scene::Scene;

fn scene_text(text: &str) -> (Scene, Files) {
    common::scene_named("template.rib", text)
}

/// The largest channel difference off silhouettes, the pixels compared, and the
/// worst pixel.
fn reference_diff(
    image: &pfman_ref::Image,
    frame: &RenderOutput,
) -> (u8, usize, Option<(u32, u32)>) {
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    (c.max_diff, c.compared, c.worst)
}

/// Figures of the reference image over the covered pixels off silhouettes:
/// (mean of each pixel's largest channel, the largest channel anywhere, pixels
/// whose channels are all below 2/255) in 1/255 steps.
fn brightness(image: &pfman_ref::Image) -> (f64, u8, usize) {
    let rgb = image.to_rgb8();
    let (mut sum, mut n, mut top, mut dark) = (0.0, 0usize, 0u8, 0usize);
    for (i, px) in rgb.chunks(3).enumerate() {
        let covered = image.coverage.get(i).copied().unwrap_or(0.0) > 0.0;
        let edge = image.silhouette.get(i).copied().unwrap_or(true);
        if !covered || edge {
            continue;
        }
        let m = px.iter().copied().max().unwrap_or(0);
        sum += f64::from(m);
        n += 1;
        top = top.max(m);
        if m < 2 {
            dark += 1;
        }
    }
    (sum / n.max(1) as f64, top, dark)
}

// ---------- the standard surfaces under each light type ----------

/// The lights of the template, in world space (the camera looks down on it).
const SPOT_FROM: [f64; 3] = [-1.5, 3.0, -1.0];
const SPOT_TO: [f64; 3] = [0.5, -1.0, 0.5];
const SPOT_CONE: f64 = 0.45;
const SPOT_DELTA: f64 = 0.15;

fn light_directive(light: &str) -> String {
    match light {
        "ambientlight" => "LightSource \"ambientlight\" 1 \"intensity\" [0.6]".into(),
        "distantlight" => {
            "LightSource \"distantlight\" 1 \"intensity\" [1] \"from\" [-2 1.5 -1] \"to\" [0 0 0]"
                .into()
        }
        "pointlight" => "LightSource \"pointlight\" 1 \"intensity\" [7] \"from\" [-2 1.5 -1.5] \"lightcolor\" [1 0.9 0.8]".into(),
        _ => format!(
            "LightSource \"spotlight\" 1 \"intensity\" [14] \"from\" [{} {} {}] \"to\" [{} {} {}] \"coneangle\" [{SPOT_CONE}] \"conedeltaangle\" [{SPOT_DELTA}] \"beamdistribution\" [2]",
            SPOT_FROM[0], SPOT_FROM[1], SPOT_FROM[2], SPOT_TO[0], SPOT_TO[1], SPOT_TO[2]
        ),
    }
}

fn surface_directive(surface: &str) -> &'static str {
    match surface {
        "constant" => "Surface \"constant\"",
        "matte" => "Surface \"matte\" \"Ka\" [1] \"Kd\" [0.9]",
        "plastic" => {
            "Surface \"plastic\" \"Ks\" [0.6] \"roughness\" [0.1] \"specularcolor\" [1 1 1]"
        }
        _ => "Surface \"metal\" \"roughness\" [0.15]",
    }
}

/// The template: a sphere on a ground polygon, seen from above and in front,
/// with the surface on both and one light.
fn template(surface: &str, light: &str) -> String {
    format!(
        "Format 96 80 1\n\
         Projection \"perspective\" \"fov\" [40]\n\
         Translate 0 0 7\n\
         Rotate -25 1 0 0\n\
         WorldBegin\n\
         \x20 {}\n\
         \x20 {}\n\
         \x20 AttributeBegin\n\
         \x20   Color [0.8 0.75 0.7]\n\
         \x20   Polygon \"P\" [-3.5 -1 -3  3.5 -1 -3  3.5 -1 4  -3.5 -1 4]\n\
         \x20 AttributeEnd\n\
         \x20 AttributeBegin\n\
         \x20   Color [0.9 0.5 0.25]\n\
         \x20   Sphere 1 -1 1 360\n\
         \x20 AttributeEnd\n\
         WorldEnd\n",
        light_directive(light),
        surface_directive(surface),
    )
}

/// How many ground samples (pixel centres seeing the polygon) lie inside the
/// spotlight's full beam, in its smoothstep falloff band, and outside its cone.
fn spot_bands(scene: &Scene) -> (usize, usize, usize) {
    let shaders = pfman_hir::sources::ShaderSources::for_dirs(&scene.shader_dirs());
    let w2e = scene.camera.world_to_camera;
    let from = w2e.transform_point(SPOT_FROM);
    let to = w2e.transform_point(SPOT_TO);
    let axis = unit(sub(to, from));
    let (cos_out, cos_in) = (SPOT_CONE.cos(), (SPOT_CONE - SPOT_DELTA).cos());
    let (mut inside, mut band, mut outside) = (0, 0, 0);
    for y in 0..scene.camera.height {
        for x in 0..scene.camera.width {
            let r = [f64::from(x) + 0.5, f64::from(y) + 0.5];
            let Ok(Some(hit)) = pfman_ref::sample_hit(scene, &shaders, r) else {
                continue;
            };
            if hit.prim != 0 {
                continue; // the sphere
            }
            let c = dot(unit(sub(hit.p, from)), axis);
            if c >= cos_in {
                inside += 1;
            } else if c > cos_out {
                band += 1;
            } else {
                outside += 1;
            }
        }
    }
    (inside, band, outside)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

fn standard_case(surface: &str, light: &str) {
    let (scene, mut files) = scene_text(&template(surface, light));
    let frame = pipeline(&scene, &mut files);
    let image = reference(&scene);
    let (diff, compared, worst) = reference_diff(&image, &frame);
    let (mean, top, dark) = brightness(&image);
    eprintln!(
        "{surface} under {light}: max diff {diff}/255 over {compared} pixels (worst {worst:?}); \
         reference mean {mean:.1}/255, brightest {top}/255, {dark} dark pixels"
    );
    assert!(compared > 4000, "too few pixels compared: {compared}");
    assert!(
        diff <= 2,
        "{surface} under {light}: largest difference {diff}/255 off silhouettes at {worst:?}"
    );
    // not trivially dark: a bright part, and a mean well above black
    assert!(top >= 120, "{surface} under {light}: brightest {top}/255");
    assert!(mean >= 8.0, "{surface} under {light}: mean {mean:.1}/255");
    // a light with a direction leaves an unlit part (constant ignores lights;
    // under an ambient light nothing is unlit)
    if surface != "constant" && light != "ambientlight" {
        assert!(
            dark > 50,
            "{surface} under {light}: only {dark} unlit pixels in frame"
        );
    }
    if light == "spotlight" {
        let (inside, band, outside) = spot_bands(&scene);
        assert!(
            inside > 200 && band > 100 && outside > 200,
            "the spot's beam ({inside}), falloff ({band}) and outside ({outside}) are all in frame"
        );
    }
}

macro_rules! standard_cases {
    ($($name:ident: $surface:literal under $light:literal;)*) => {
        $(
            #[test]
            fn $name() {
                standard_case($surface, $light);
            }
        )*
    };
}

standard_cases! {
    constant_under_ambientlight: "constant" under "ambientlight";
    constant_under_distantlight: "constant" under "distantlight";
    constant_under_pointlight: "constant" under "pointlight";
    constant_under_spotlight: "constant" under "spotlight";
    matte_under_ambientlight: "matte" under "ambientlight";
    matte_under_distantlight: "matte" under "distantlight";
    matte_under_pointlight: "matte" under "pointlight";
    matte_under_spotlight: "matte" under "spotlight";
    plastic_under_ambientlight: "plastic" under "ambientlight";
    plastic_under_distantlight: "plastic" under "distantlight";
    plastic_under_pointlight: "plastic" under "pointlight";
    plastic_under_spotlight: "plastic" under "spotlight";
    metal_under_ambientlight: "metal" under "ambientlight";
    metal_under_distantlight: "metal" under "distantlight";
    metal_under_pointlight: "metal" under "pointlight";
    metal_under_spotlight: "metal" under "spotlight";
}

// ---------- fixed-point shaders ----------

/// The largest 8-bit difference `fixedmatte`/`coarsematte`
/// (`fixtures/scenes/shaders/fixedmatte.pf`) may show against the reference,
/// with unit vectors in steps of `qn`, N·L in steps of `qd` and light colors and
/// sums in steps of `qs`, for lights whose colors reach at most `cl` (largest
/// channel) and a final factor `Os·Cs·Kd` of at most `k`.
///
/// The reference rounds each stored fixed value to its format as the pipeline
/// does, but from f64 inputs where the pipeline's come from binary32 (relative
/// error below `EPS`): two values that differ by `d` before a store to a step
/// `q` differ by at most `d + q` after it (each rounds by up to q/2, possibly in
/// opposite directions). So, per store:
/// - `Nf`, `Ln` (each component): `dv = qn + EPS`;
/// - `Nf·Ln` is exact in both (a fixed contraction does not round), and
///   |Σ a_i b_i − Σ a'_i b'_i| ≤ (‖a‖₁ + ‖b‖₁)·dv + 3dv² ≤ 2√3·dv + 3dv² for
///   unit vectors; `clamp` does not widen a difference; stored: `+ qd`;
/// - `cl`: `qs + EPS·cl`;
/// - each light adds `cl·dndl + dcl + dcl·dndl` (N·L ≤ 1) and the store `qs`;
/// - the float color `Os·Cs·Kd·sum` scales the sum's difference by `k`;
/// - two colors `d` apart give 8-bit values at most `⌊255·d⌋ + 1` apart.
fn fixed_error_bound(qn: f64, qd: f64, qs: f64, cl: &[f64], k: f64) -> u8 {
    const EPS: f64 = 1e-5;
    let dv = qn + EPS;
    let dndl = 2.0 * 3f64.sqrt() * dv + 3.0 * dv * dv + qd;
    let mut dsum = 0.0;
    for &c in cl {
        let dcl = qs + EPS * c;
        dsum += (c + qs) * dndl + dcl + dcl * dndl + qs;
    }
    let d = k * dsum + EPS;
    (255.0 * d).floor().min(254.0) as u8 + 1
}

/// The light colors' largest channel in `fixed-matte.rib` / `coarse-matte.rib`:
/// the distant light's intensity, and the point light's intensity over the
/// squared distance to the nearest lit point (the sphere's, |from| − 1, is
/// nearer than the ground's, from.y + 1).
fn fixed_scene_light_colors() -> [f64; 2] {
    let from: [f64; 3] = [2.0, 2.0, -1.5];
    let d = dot(from, from).sqrt() - 1.0;
    [0.8, 5.0 / (d * d)]
}

fn fixed_case(file: &str, bound: u8) {
    let (scene, mut files) = fixture(file);
    let frame = pipeline(&scene, &mut files);
    let image = reference(&scene);
    let (diff, compared, worst) = reference_diff(&image, &frame);
    let (mean, top, dark) = brightness(&image);
    eprintln!(
        "{file}: max diff {diff}/255 (bound {bound}/255) over {compared} pixels (worst {worst:?}); \
         reference mean {mean:.1}/255, brightest {top}/255, {dark} dark pixels"
    );
    assert!(compared > 4000, "too few pixels compared: {compared}");
    assert!(
        diff <= bound,
        "{file}: largest difference {diff}/255 at {worst:?}, bound {bound}/255"
    );
    assert!(
        top >= 120 && mean >= 20.0,
        "brightest {top}, mean {mean:.1}"
    );
}

#[test]
fn fixed_point_matte_is_within_its_formats_error() {
    // fixed<16,15> unit vectors, fixed<16,14> N·L, colors and sums
    let p = |e: i32| 2f64.powi(-e);
    let bound = fixed_error_bound(p(15), p(14), p(14), &fixed_scene_light_colors(), 0.81);
    assert_eq!(bound, 1, "these formats are finer than 8-bit output");
    fixed_case("fixed-matte.rib", bound);
}

#[test]
fn coarse_fixed_point_matte_is_within_its_formats_error() {
    // fixed<8,7> unit vectors and N·L, fixed<8,6> colors and sums
    let p = |e: i32| 2f64.powi(-e);
    let bound = fixed_error_bound(p(7), p(7), p(6), &fixed_scene_light_colors(), 0.81);
    fixed_case("coarse-matte.rib", bound);
    // the coarse formats really do differ from a float matte: the image is not
    // the float shader's
    let (scene, mut files) = fixture("coarse-matte.rib");
    let coarse = pipeline(&scene, &mut files);
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes/coarse-matte.rib"),
    )
    .expect("fixture reads")
    .replace("\"coarsematte\"", "\"matte\" \"Ka\" [0]");
    let (fscene, mut ffiles) = scene_text(&text);
    let float = pipeline(&fscene, &mut ffiles);
    let differ = coarse
        .rgb8
        .iter()
        .zip(&float.rgb8)
        .filter(|(a, b)| a.abs_diff(**b) > 1)
        .count();
    assert!(
        differ > 100,
        "only {differ} channels differ from float matte"
    );
}

/// Renders fixture scene `file` with both renderers and asserts they agree
/// within `bound`/255 off silhouettes over more than `min_compared` pixels, on
/// a reference image whose brightest channel and mean reach `floor` (in 1/255);
/// returns both images for the test's own checks.
fn fixture_against_reference(
    file: &str,
    bound: u8,
    min_compared: usize,
    floor: (u8, f64),
) -> (RenderOutput, pfman_ref::Image) {
    let (scene, mut files) = fixture(file);
    let frame = pipeline(&scene, &mut files);
    let image = reference(&scene);
    let (diff, compared, worst) = reference_diff(&image, &frame);
    let (mean, top, dark) = brightness(&image);
    eprintln!(
        "{file}: max diff {diff}/255 (bound {bound}/255) over {compared} pixels (worst {worst:?}); \
         reference mean {mean:.1}/255, brightest {top}/255, {dark} dark pixels"
    );
    assert!(
        compared > min_compared,
        "{file}: too few pixels compared: {compared}"
    );
    assert!(
        diff <= bound,
        "{file}: largest difference {diff}/255 at {worst:?}, bound {bound}/255"
    );
    assert!(
        top >= floor.0 && mean >= floor.1,
        "{file}: brightest {top}, mean {mean:.1}"
    );
    (frame, image)
}

/// A float-shader fixture scene (`NAME.rib`): within 2/255 over more than 4,000
/// pixels, not dark; the reference image.
fn float_fixture_matches_the_reference(name: &str) -> pfman_ref::Image {
    fixture_against_reference(&format!("{name}.rib"), 2, 4000, (120, 20.0)).1
}

// ---------- linear algebra: contraction, a varying inverse, a varying index ----------

#[test]
fn contraction_varying_inverse_and_varying_index_match_the_reference() {
    let image = float_fixture_matches_the_reference("linalg");
    // the varying index picks all four palette entries: each channel is the
    // largest somewhere and the red-green one (index 3) shows too
    let rgb = image.to_rgb8();
    let picks = |f: &dyn Fn(&[u16]) -> bool| {
        rgb.chunks(3)
            .filter(|p| f(&[u16::from(p[0]), u16::from(p[1]), u16::from(p[2])]))
            .count()
    };
    assert!(picks(&|p| p[0] > 2 * p[1] && p[0] > 2 * p[2]) > 100, "red");
    assert!(
        picks(&|p| p[1] > 2 * p[0] && p[1] > 2 * p[2]) > 100,
        "green"
    );
    assert!(picks(&|p| p[2] > 2 * p[0] && p[2] > 2 * p[1]) > 100, "blue");
    assert!(
        picks(&|p| p[0] > 2 * p[2] && p[1] > 2 * p[2]) > 100,
        "yellow"
    );
}

// ---------- varying control flow ----------

#[test]
fn nested_varying_ifs_with_a_varying_break_match_the_reference() {
    let image = float_fixture_matches_the_reference("branches");
    // every iteration adds 0.1 to one channel: a pixel that ran all ten sums to
    // 1 (255), one that broke out sums to less; both kinds are in frame, and
    // each branch ran somewhere
    let rgb = image.to_rgb8();
    let sums: Vec<u32> = rgb
        .chunks(3)
        .zip(&image.coverage)
        .filter(|(_, c)| **c > 0.0)
        .map(|(p, _)| p.iter().map(|&v| u32::from(v)).sum())
        .collect();
    let full = sums.iter().filter(|&&s| s.abs_diff(255) <= 2).count();
    let broke = sums.iter().filter(|&&s| s < 240).count();
    assert!(
        full > 300 && broke > 300,
        "ran all: {full}, broke out: {broke}"
    );
    for ch in 0..3 {
        assert!(
            rgb.chunks(3).any(|p| p[ch] >= 25),
            "channel {ch} never counted"
        );
    }
}

// ---------- varying shader parameters ----------

/// A scene's image against the reference, within `bound` off silhouettes.
fn reference_case(file: &str, bound: u8, min_compared: usize) -> RenderOutput {
    fixture_against_reference(file, bound, min_compared, (100, 15.0)).0
}

#[test]
fn varying_facevarying_uniform_and_vertex_parameters_match_the_reference() {
    // a polygon with per-vertex `varying float Kd` and `varying color tint`, a
    // PointsPolygons with a facevarying tint and a per-face Kd, a sphere with
    // per-corner values (shaders/varying.pf `vmatte`)
    let frame = reference_case("varying-params.rib", 2, 3000);
    // the per-pixel values are really used: the image has strongly colored
    // pixels of each primary (the tints), which one uniform tint cannot give
    let mut seen = [false; 3];
    for px in frame.rgb8.chunks(3) {
        for (k, s) in seen.iter_mut().enumerate() {
            let others = (0..3).filter(|&j| j != k).map(|j| px[j]).max().unwrap_or(0);
            if px[k] > 60 && u16::from(px[k]) > 2 * u16::from(others) {
                *s = true;
            }
        }
    }
    assert_eq!(seen, [true; 3], "red, green and blue tints all show");
}

#[test]
fn a_per_vertex_unit_normal_parameter_matches_the_reference() {
    // `bentmatte`'s `varying unit transform_as_normal fixed<16,15> bent[3]`:
    // each corner carried to eye space on the host, interpolated and
    // normalized per pixel, then stored in steps of 2^-15 (the reference rounds
    // it to the same format); the lighting is float, so the float bound holds:
    // a 2^-15 step moves N·L by at most √3·2^-15 ≪ 1/255
    reference_case("bent-normals.rib", 2, 1500);
}

// ---------- a shader's own G-buffer formats ----------

#[test]
fn a_fixed_point_context_matches_the_reference_and_takes_less_memory() {
    // narrowmatte declares px_rc_n as fixed<16,15> and Cs, Os, Ci, Oi as
    // unsigned fixed<16,15>; the rasterizer converts into them (round to
    // nearest, saturate). The error it adds to float matte's: each color and
    // opacity within 2^-16, the normal's components within 2^-16 (so the
    // renormalized normal within √3·2^-16, N·L within 2√3·2^-16), the stored
    // Ci within 2^-16; with light sums up to `cl` and Cs·Os ≤ 1:
    let q = 2f64.powi(-16);
    let cl: f64 = fixed_scene_light_colors().iter().sum();
    let d = 2.0 * q * cl + 2.0 * 3f64.sqrt() * q * cl + q;
    let bound = 2 + (255.0 * d).floor() as u8;
    assert_eq!(bound, 2, "the fixed context adds less than 1/255");
    let narrow = reference_case("narrow-matte.rib", bound, 4000);
    // the same scene with float matte: the narrow G-buffer needs fewer bits
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes/narrow-matte.rib"),
    )
    .expect("fixture reads")
    .replace("\"narrowmatte\"", "\"matte\"");
    let (fscene, mut ffiles) = scene_text(&text);
    let float = pipeline(&fscene, &mut ffiles);
    eprintln!(
        "peak bits: narrowmatte {}, matte {}",
        narrow.stats.peak_bits, float.stats.peak_bits
    );
    // after the 32-bit surface id, matte's part of the G-buffer is 7 groups of
    // 3 singles (P, N, I, Cs, Os, Ci, Oi: 672 bits, to bit 704); narrowmatte's
    // is P and I as singles (192) and its 15 fixed fields (3 of 17 bits, 12 of
    // 16) packed so none straddles a 32-bit word: 9 words, 288 bits, to bit
    // 512. The rasterizer's scratch starts at the next multiple of 64 and is
    // the peak: it falls by 704 − 512 = 192 bits
    assert_eq!(float.stats.peak_bits - narrow.stats.peak_bits, 192);
}
