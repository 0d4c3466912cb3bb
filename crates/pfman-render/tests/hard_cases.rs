//! Hard numerical cases through the real pipeline (scene, compiler, simulator,
//! image), each checked against the f64 reference renderer or an exact rule:
//! the light-loop functions at the mirror direction, `unit` after a transform,
//! non-finite colours, uniform and varying `printf` of one value, and spheres
//! scaled to extremes.

mod common;

use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::{RenderOptions, RenderOutput, render_with};
use pfman_scene::Scene;

fn scene(text: &str) -> (Scene, Files) {
    common::scene_named("hard.rib", text)
}

fn run(scene: &Scene, s: &ShaderSources, files: &mut Files, opts: &RenderOptions) -> RenderOutput {
    match render_with(scene, s, &common::pixelflow(), files, opts) {
        Ok(f) => f,
        Err(ds) => panic!("render failed: {ds:?}"),
    }
}

// ---------- defect 3: specular and phong never exceed 1 ----------

/// Shows by how much `specular` (or `phong`) exceeds 1, a million-fold: any
/// pixel above 1 turns white, a clamped one stays black.
const EXCESS: &str = "\
surface excess(float which = 0, float px_rc_n[3], float px_rc_i[3], float px_rc_ci[3],
               float px_rc_oi[3]) {
    float s[3];
    if (which == 0) {
        s = specular(px_rc_n, -px_rc_i, 0.002);
    } else {
        s = phong(px_rc_n, -px_rc_i, 500);
    }
    px_rc_ci = {(s[0] - 1) * 1000000, (s[1] - 1) * 1000000, (s[2] - 1) * 1000000};
    px_rc_oi = {1, 1, 1};
}
";

/// A sphere lit by an oblique distant light, seen through a window of 0.004
/// around the point whose normal is the mirror direction (x ≈ 0.14521), so
/// that every pixel is within a milliradian of it and rounding puts some of
/// N·H and R·L above 1.
fn mirror_scene(which: u32) -> (Scene, Files) {
    scene(&format!(
        "Format 48 48 1\nProjection \"orthographic\"\nScreenWindow 0.1432 0.1472 -0.002 0.002\n\
         Translate 0 0 5\nWorldBegin\n\
         LightSource \"distantlight\" 1 \"intensity\" [1] \"from\" [0.3 0 -1] \"to\" [0 0 0]\n\
         Surface \"excess\" \"which\" [{which}]\nSphere 1 -1 1 360\nWorldEnd\n"
    ))
}

#[test]
fn specular_and_phong_stay_at_most_1_at_the_mirror_direction() {
    for which in [0, 1] {
        let (scene, mut files) = mirror_scene(which);
        let s = common::shader_set(&[("excess.pf", EXCESS)]);
        let frame = run(&scene, &s, &mut files, &RenderOptions::default());
        let lit = frame.rgb8.iter().filter(|&&c| c > 0).count();
        assert_eq!(lit, 0, "which {which}: {lit} channels above 1 (pipeline)");
        let image = pfman_ref::render(&scene, &s).expect("the reference renders");
        let lit = image.to_rgb8().iter().filter(|&&c| c > 0).count();
        assert_eq!(lit, 0, "which {which}: {lit} channels above 1 (reference)");
    }
}

// ---------- defect 6: `unit` applies after the transform ----------

/// Shows a quarter of the length of three `unit` parameters, the attribute
/// written before the transform: each must be unit length after it.
const UNITS: &str = "\
surface units(unit transform_as_vector float v[3] = {1, 0, 0},
              unit transform_as_normal float n[3] = {1, 1, 0},
              varying unit transform_as_point float p[3] = {0, 1, 1},
              float px_rc_ci[3], float px_rc_oi[3]) {
    px_rc_ci = {length(v) / 4, length(n) / 4, length(p) / 4};
    px_rc_oi = {1, 1, 1};
}
";

#[test]
fn unit_normalizes_after_the_transform_whatever_the_order_written() {
    let (scene, mut files) = scene(
        "Format 32 32 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\n\
         WorldBegin\nRotate 30 0 1 1\nScale 2 0.5 1.5\nSurface \"units\"\n\
         Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let s = common::shader_set(&[("units.pf", UNITS)]);
    let frame = run(&scene, &s, &mut files, &RenderOptions::default());
    let image = pfman_ref::render(&scene, &s).expect("the reference renders");
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    assert!(c.compared > 100, "{} pixels compared", c.compared);
    assert!(c.max_diff <= 1, "{} at {:?}", c.max_diff, c.worst);
    // and the reference's value is a quarter: every covered pixel alike
    let (w, h) = (frame.width as usize, frame.height as usize);
    let centre = 3 * (h / 2 * w + w / 2);
    let quarter = image.to_rgb8()[centre];
    for k in 0..3 {
        assert_eq!(frame.rgb8[centre + k], quarter, "channel {k}");
    }
}

// ---------- defect 9: uniform and varying printf print a float alike ----------

/// Prints the same binary32 values once uniform (formatted on the host) and
/// once varying (a traced field).
const PRINTS: &str = "\
surface prints(float a = 0.6, float c[3] = {0.1, 1e-7, 3.4e38},
               float px_rc_n[3], float px_rc_ci[3]) {
    varying float b = 0;
    varying float d[3] = {0, 0, 0};
    /* a varying condition: b and d are fields, not constants */
    if (px_rc_n[2] < 2) {
        b = a;
        d = c;
    }
    printf(\"%f|%f|%f|%f\\n\", a, b, c, d);
    px_rc_ci = {1, 1, 1};
}
";

#[test]
fn uniform_and_varying_printf_print_a_float_alike() {
    let (scene, mut files) = scene(
        "Format 16 16 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\n\
         WorldBegin\nSurface \"prints\"\nSphere 1 -1 1 360\nWorldEnd\n",
    );
    let s = common::shader_set(&[("prints.pf", PRINTS)]);
    let opts = RenderOptions {
        debug_pixel: Some((8, 8)),
        ..RenderOptions::default()
    };
    let frame = run(&scene, &s, &mut files, &opts);
    assert_eq!(frame.debug_trace.len(), 1, "{:?}", frame.debug_trace);
    let line = &frame.debug_trace[0];
    let printed = line.rsplit(") ").next().unwrap_or(line);
    let parts: Vec<&str> = printed.trim().split('|').collect();
    assert_eq!(parts.len(), 4, "{line}");
    assert_eq!(parts[0], parts[1], "{line}");
    assert_eq!(parts[2], parts[3], "{line}");
    // the shortest spelling that reads back as the binary32
    assert_eq!(parts[0], format!("{}", 0.6f32), "{line}");
    let want: Vec<String> = [0.1f32, 1e-7, 3.4e38]
        .iter()
        .map(|x| format!("{x}"))
        .collect();
    assert_eq!(parts[2], want.join(" "), "{line}");
}

// ---------- defect 7: non-finite colors are counted, warned about, written 0 ----------

/// Divides by zero on the sphere's left half when `bad` is 1: an infinite
/// `px_rc_ci` and a NaN `px_rc_oi` there.
const DIVIDES: &str = "\
surface divides(float bad = 1, float px_rc_n[3], float px_rc_ci[3], float px_rc_oi[3]) {
    varying float d = 1;
    if (px_rc_n[0] < 0) {
        d = 1 - bad;
    }
    px_rc_ci = {0.5 / d, 0.5, 0.5};
    px_rc_oi = {d / d, 1, 1};
}
";

fn divides_scene(bad: u32) -> (Scene, Files) {
    scene(&format!(
        "Format 32 32 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 4\n\
         WorldBegin\nSurface \"divides\" \"bad\" [{bad}]\nSphere 1 -1 1 360\nWorldEnd\n"
    ))
}

#[test]
fn non_finite_colors_are_counted_warned_about_and_written_as_0() {
    let s = common::shader_set(&[("divides.pf", DIVIDES)]);
    let opts = RenderOptions::default();
    let (control, mut files) = divides_scene(0);
    let control = run(&control, &s, &mut files, &opts);
    let covered = |f: &RenderOutput| f.rgb8.chunks(3).filter(|p| p[1] > 0).count();
    let all = covered(&control);
    assert!(all > 200, "{all} pixels on the sphere");
    assert_eq!(control.stats.nonfinite_pixels, 0);
    assert!(control.warnings.is_empty(), "{:?}", control.warnings);

    let (scene, mut files) = divides_scene(1);
    let frame = run(&scene, &s, &mut files, &opts);
    let n = frame.stats.nonfinite_pixels as usize;
    let good = covered(&frame);
    assert!(
        n > all / 4 && good > all / 4,
        "{n} bad, {good} good of {all}"
    );
    // every pixel of the sphere is either finite or counted, and a counted one
    // is black
    assert_eq!(n + good, all, "{n} bad + {good} good vs {all}");
    let first = frame.stats.first_nonfinite.clone().expect("a first pixel");
    assert_eq!(first.shader, "divides");
    let k = 3 * (first.y * frame.width + first.x) as usize;
    assert_eq!(&frame.rgb8[k..k + 3], &[0, 0, 0], "{first:?}");
    assert!(control.rgb8[k + 1] > 0, "{first:?} is on the sphere");
    assert!(first.x < frame.width / 2, "{first:?} is on the left half");
    // and one warning says so, naming the pixel and the shader
    assert_eq!(frame.warnings.len(), 1, "{:?}", frame.warnings);
    let w = &frame.warnings[0];
    assert_eq!(w.code, pfman_render::codes::NONFINITE_COLOR);
    assert!(!w.is_error());
    assert!(w.message.contains(&format!("{n} pixels")), "{}", w.message);
    assert!(
        w.message
            .contains(&format!("pixel {},{}", first.x, first.y)),
        "{}",
        w.message
    );
    assert!(w.message.contains("`divides`"), "{}", w.message);
}

// ---------- defect 5: spheres scaled to extremes keep their normals ----------

/// A matte sphere of radius `k` at distance `5k` under a distant light (which
/// has no scale), `flatten` its z scale: the image does not depend on `k`.
/// The radius is `1k` itself, or (`by_transform`) 1 under `Scale k k k`.
fn scaled_scene(k: &str, flatten: &str, by_transform: bool) -> (Scene, Files) {
    let (scale, r) = if by_transform {
        (format!("Scale 1{k} 1{k} 1{k}\n"), String::new())
    } else {
        (String::new(), k.to_string())
    };
    scene(&format!(
        "Format 32 32 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5{k}\n\
         WorldBegin\n\
         LightSource \"distantlight\" 1 \"intensity\" [1] \"from\" [-1 1 -2] \"to\" [0 0 0]\n\
         Surface \"matte\"\n{scale}Scale 1 1 {flatten}\nSphere 1{r} -1{r} 1{r} 360\nWorldEnd\n"
    ))
}

/// The largest channel difference between the pipeline and the reference off
/// silhouettes, after checking that the image is not dark.
fn against_reference(scene: &Scene, files: &mut Files) -> (u8, Option<(u32, u32)>) {
    let frame = common::pipeline(scene, files);
    let image = common::reference(scene);
    let lit = image.to_rgb8().iter().filter(|&&c| c > 40).count();
    assert!(lit > 100, "the reference image is dark: {lit} channels lit");
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    assert!(c.compared > 100, "{} pixels compared", c.compared);
    (c.max_diff, c.worst)
}

#[test]
fn spheres_scaled_by_1e_minus_18_and_1e20_shade_as_at_scale_1() {
    for by_transform in [false, true] {
        for k in ["", "e-18", "e20"] {
            let (scene, mut files) = scaled_scene(k, "1", by_transform);
            let (diff, worst) = against_reference(&scene, &mut files);
            assert!(
                diff <= 2,
                "scale 1{k} (by transform: {by_transform}): {diff}/255 at {worst:?}"
            );
        }
    }
}

#[test]
fn spheres_flattened_to_1e_minus_3_and_1e_minus_6_shade_as_the_reference() {
    for flat in ["1e-3", "1e-6"] {
        let (scene, mut files) = scaled_scene("", flat, false);
        let (diff, worst) = against_reference(&scene, &mut files);
        assert!(diff <= 2, "Scale 1 1 {flat}: {diff}/255 at {worst:?}");
    }
}
