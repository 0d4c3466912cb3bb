//! The pipeline against the reference renderer, its statistics and determinism.

mod common;

use common::{fixture, pipeline, pixelflow};
use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::{RenderOutput, render};
use pfman_scene::Scene;

fn scene_text(text: &str) -> (Scene, Files) {
    common::scene_named("test.rib", text)
}

fn reference_diff(scene: &Scene, frame: &RenderOutput) -> (u8, usize) {
    let image = common::reference(scene);
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    (c.max_diff, c.compared)
}

#[test]
fn matte_sphere_under_a_distant_light_matches_the_reference() {
    let (scene, mut files) = fixture("matte-sphere.rib");
    let frame = pipeline(&scene, &mut files);
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 500, "too few pixels compared: {compared}");
    assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
    // the sphere is lit: some pixel is far from black
    assert!(frame.rgb8.iter().any(|&v| v > 100));
}

#[test]
fn colored_sphere_matches_the_reference() {
    let (scene, mut files) = fixture("colored-sphere.rib");
    let frame = pipeline(&scene, &mut files);
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 100, "too few pixels compared: {compared}");
    assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
}

#[test]
fn stats_name_exactly_the_shaders_the_scene_uses() {
    let (scene, mut files) = fixture("matte-sphere.rib");
    let frame = pipeline(&scene, &mut files);
    let mut names = frame.stats.shaders_compiled.clone();
    names.sort();
    assert_eq!(names, ["distantlight", "matte"]);
    assert_eq!(frame.stats.streams_emitted, 1);
    assert!(frame.stats.light_runs > 0);
    assert!(frame.stats.shade_cycles > 0);
    // the distant light's code ran in every shading run: part of the shading
    assert!(frame.stats.light_instructions > 0);
    assert!(frame.stats.light_cycles > 0);
    assert!(frame.stats.light_cycles < frame.stats.shade_cycles);
    assert!(
        frame.stats.select_cycles > 0,
        "instances are selected on the array"
    );
    assert!(frame.stats.simulated_seconds > 0.0);
    assert!(frame.stats.regions_shaded <= frame.stats.regions);
}

#[test]
fn without_lights_there_is_no_light_work() {
    let (scene, mut files) = scene_text(
        "Format 32 32 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nWorldBegin\n  Surface \"matte\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let frame = pipeline(&scene, &mut files);
    assert_eq!(frame.stats.shaders_compiled, ["matte"]);
    assert_eq!(frame.stats.light_runs, 0);
    assert_eq!(frame.stats.light_instructions, 0);
    assert_eq!(frame.stats.light_cycles, 0);
    assert!(frame.stats.shade_cycles > 0);
    let (diff, _) = reference_diff(&scene, &frame);
    assert!(diff <= 2, "largest difference {diff}/255");
}

#[test]
fn two_renders_give_identical_bytes() {
    let (scene, mut files) = fixture("matte-sphere.rib");
    let a = pipeline(&scene, &mut files);
    let b = pipeline(&scene, &mut files);
    assert_eq!(a.rgb8, b.rgb8);
    assert_eq!(a.stats.shade_cycles, b.stats.shade_cycles);
}

#[test]
fn an_unknown_shader_says_where_it_looked() {
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"nosuch\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let ds = render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .expect_err("must fail");
    assert_eq!(ds.len(), 1);
    assert_eq!(ds[0].code, "E0730");
    assert!(ds[0].primary.is_some(), "the error points at the name");
    assert!(ds[0].message.contains("nosuch"), "{}", ds[0].message);
    assert!(
        ds[0].message.contains("<builtin>/matte.pf"),
        "{}",
        ds[0].message
    );
}

#[test]
fn an_undeclared_parameter_lists_the_declared_ones() {
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"matte\" \"Kx\" [1]\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let ds = render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .expect_err("must fail");
    assert_eq!(ds[0].code, "E0731");
    assert!(ds[0].message.contains("Ka, Kd"), "{}", ds[0].message);
}

#[test]
fn an_unknown_shader_suggests_a_close_name_or_lists_the_shaders() {
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"platsic\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let ds = render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .expect_err("must fail");
    assert_eq!(ds[0].code, "E0730");
    assert_eq!(ds[0].help.as_deref(), Some("did you mean `plastic`?"));
    // nothing close: the surface shaders there are (lights are not offered)
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"nosuch\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let ds = render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .expect_err("must fail");
    let notes = ds[0].notes.join(" ");
    assert!(
        notes.contains("the surface shaders found: constant, matte, metal, plastic"),
        "{notes}"
    );
    assert!(!notes.contains("pointlight"), "{notes}");
}

#[test]
fn a_misspelled_parameter_suggests_the_declared_one() {
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"matte\" \"Kdd\" [1]\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let ds = render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .expect_err("must fail");
    assert_eq!(ds[0].code, "E0731");
    assert_eq!(ds[0].help.as_deref(), Some("did you mean `Kd`?"));
}

#[test]
fn the_demo_scene_matches_the_reference() {
    // polygons, three standard surfaces and all four light types, at 128×128
    // (the f64 reference pays per sample; 512×512 took half a minute of it)
    let (mut scene, mut files) = fixture("demo.rib");
    assert_eq!((scene.camera.width, scene.camera.height), (512, 512));
    scene.camera.width = 128;
    scene.camera.height = 128;
    let frame = pipeline(&scene, &mut files);
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 8_000, "too few pixels compared: {compared}");
    assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
    let mut names = frame.stats.shaders_compiled.clone();
    names.sort();
    assert_eq!(
        names,
        [
            "ambientlight",
            "distantlight",
            "matte",
            "metal",
            "plastic",
            "pointlight",
            "spotlight"
        ]
    );
}

#[test]
fn regions_the_spotlight_cone_misses_skip_its_work() {
    // one spotlight aimed at the left of a wide ground polygon: the region on
    // the right sees none of its cone, so its code is skipped there
    let (scene, mut files) = scene_text(
        "Format 384 64 1\nProjection \"perspective\" \"fov\" [60]\nTranslate 0 0 6\nRotate -60 1 0 0\n\
         WorldBegin\nLightSource \"spotlight\" 1 \"intensity\" [20] \"from\" [-6 3 0] \"to\" [-6 0 0] \
         \"coneangle\" [0.3]\nSurface \"matte\"\n\
         Polygon \"P\" [-12 0 -3  12 0 -3  12 0 3  -12 0 3]\nWorldEnd\n",
    );
    // every light emitted everywhere: the array skips the cone's body
    let opts = pfman_render::RenderOptions {
        no_light_culling: true,
        ..Default::default()
    };
    let shaders = ShaderSources::for_dirs(&scene.shader_dirs());
    let all = pfman_render::render_with(&scene, &shaders, &pixelflow(), &mut files, &opts)
        .expect("renders");
    assert!(all.stats.skipped_instructions > 0, "{:?}", all.stats);
    assert!(all.stats.skipped_cycles > 0);
    assert!(all.stats.lights_not_emitted.is_empty());
    // decided on the host: the regions the cone misses get a stream without it
    let frame = pipeline(&scene, &mut files);
    let st = &frame.stats;
    let missed: std::collections::BTreeSet<usize> =
        st.lights_not_emitted.iter().map(|k| k.region).collect();
    // 3 × 1 regions of 128 × 64: the cone's spot is near the left one's edge
    // (ground x = −6 projects to raster x ≈ 137), so only the right one is
    // decided
    assert_eq!(st.regions, 3);
    assert_eq!(missed, [2].into(), "{:?}", st.lights_not_emitted);
    for k in &st.lights_not_emitted {
        assert_eq!(
            (k.light, k.shader.as_str(), k.reason.as_str()),
            (0, "spotlight", "cone misses the region")
        );
    }
    // one more stream for the one outcome, shared by both regions
    assert_eq!(st.streams_emitted, all.stats.streams_emitted + 1);
    assert!(st.shade_instructions < all.stats.shade_instructions);
    assert!(st.shade_cycles < all.stats.shade_cycles);
    assert!(st.light_instructions < all.stats.light_instructions);
    // the same image, bit for bit: a light left out lit none of those pixels
    assert_eq!(frame.rgb8, all.rgb8);
    assert_eq!(frame.rgb16, all.rgb16);
    // the cone is in frame: some pixels are lit, and the image is the reference's
    assert!(frame.rgb8.iter().any(|&v| v > 100));
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 10_000, "too few pixels compared: {compared}");
    assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
    // a distant light reaches every pixel: nothing is skipped
    let (scene, mut files) = scene_text(
        "Format 384 64 1\nProjection \"perspective\" \"fov\" [60]\nTranslate 0 0 6\nRotate -60 1 0 0\n\
         WorldBegin\nLightSource \"distantlight\" 1\nSurface \"matte\"\n\
         Polygon \"P\" [-12 0 -3  12 0 -3  12 0 3  -12 0 3]\nWorldEnd\n",
    );
    let frame = pipeline(&scene, &mut files);
    assert_eq!(frame.stats.skipped_instructions, 0);
}

#[test]
fn light_defaults_are_carried_to_eye_space() {
    // distantlight's default from/to are points in the light's space: with the
    // camera turned, the light arrives from the side in eye space
    let (scene, mut files) = scene_text(
        "Format 48 48 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nRotate 60 0 1 0\nWorldBegin\n  LightSource \"distantlight\" 1\n  Surface \"matte\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let frame = pipeline(&scene, &mut files);
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 200, "too few pixels compared: {compared}");
    assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
}

#[test]
fn an_empty_world_shades_no_region_and_is_black() {
    let (scene, mut files) =
        scene_text("Format 40 20 1\nWorldBegin\n  LightSource \"distantlight\" 1\nWorldEnd\n");
    let frame = pipeline(&scene, &mut files);
    assert_eq!(frame.stats.regions, 1);
    assert_eq!(frame.stats.regions_shaded, 0);
    assert_eq!(frame.stats.raster_cycles, 0);
    assert_eq!(frame.stats.shade_cycles, 0);
    assert_eq!(frame.stats.streams_emitted, 0);
    assert_eq!(frame.rgb8.len(), 40 * 20 * 3);
    assert!(frame.rgb8.iter().all(|&v| v == 0));
}

#[test]
fn regions_no_primitive_touches_are_skipped() {
    // a small sphere in the top-left corner of a frame wider than one region
    let (scene, mut files) = scene_text(
        "Format 300 140 1\nProjection \"perspective\" \"fov\" [40]\nTranslate -1.5 0.5 5\nWorldBegin\n  Surface \"constant\"\n  Sphere 0.2 -0.2 0.2 360\nWorldEnd\n",
    );
    let frame = pipeline(&scene, &mut files);
    assert!(frame.stats.regions > 1);
    assert!(frame.stats.regions_shaded >= 1);
    assert!(frame.stats.regions_shaded < frame.stats.regions);
    // zero cycles in the regions no primitive touches, some in the others
    let zero = frame
        .stats
        .region_cycles
        .iter()
        .filter(|&&c| c == 0)
        .count();
    assert_eq!(frame.stats.region_cycles.len(), frame.stats.regions);
    assert_eq!(zero, frame.stats.regions - frame.stats.regions_shaded);
    let total: u64 = frame.stats.region_cycles.iter().sum();
    let s = &frame.stats;
    assert_eq!(total, s.raster_cycles + s.select_cycles + s.shade_cycles);
    let (diff, _) = reference_diff(&scene, &frame);
    assert!(diff <= 2, "largest difference {diff}/255");
}

#[test]
fn per_vertex_colors_normals_and_st_match_the_reference() {
    let (scene, mut files) = fixture("per-vertex.rib");
    let frame = pipeline(&scene, &mut files);
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 300, "too few pixels compared: {compared}");
    assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
}

#[test]
fn a_varying_primitive_variable_for_a_uniform_parameter_is_e0734() {
    // matte declares `float Kd` without a qualifier: uniform, as every shader
    // parameter is unless declared `varying`
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"matte\"\n  Polygon \"P\" [0 0 5  1 0 5  0 1 5] \"varying float Kd\" [1 0.5 0.2]\nWorldEnd\n",
    );
    let ds = render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .expect_err("must fail");
    assert_eq!(ds.len(), 1);
    assert_eq!(ds[0].code, "E0734");
    assert!(
        ds[0].message.contains("`Kd` must be uniform"),
        "{}",
        ds[0].message
    );
    assert!(
        ds[0].message.contains("without a qualifier"),
        "{}",
        ds[0].message
    );
    assert!(
        ds[0]
            .help
            .as_deref()
            .is_some_and(|h| h.contains("declare it `varying`")),
        "{:?}",
        ds[0].help
    );
    assert!(ds[0].primary.is_some());
}

#[test]
fn a_parameter_the_shader_needs_uniform_says_why() {
    // loopmatte's Kd bounds a uniform loop: declared varying, the shader
    // would not check, and the diagnostic says so
    let shaders = common::fixture_shaders();
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"loopmatte\"\n  Polygon \"P\" [0 0 5  1 0 5  0 1 5] \"vertex float Kd\" [1 2 3]\nWorldEnd\n",
    );
    let ds = render(&scene, &shaders, &pixelflow(), &mut files).expect_err("must fail");
    assert_eq!(ds[0].code, "E0734");
    let note = ds[0].notes.join(" ");
    assert!(note.contains("would not check"), "{note}");
    assert!(note.contains("loop"), "{note}");
}

#[test]
fn a_varying_parameter_with_the_wrong_count_is_e0732() {
    let shaders = common::fixture_shaders();
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"vmatte\"\n  Polygon \"P\" [0 0 5  1 0 5  0 1 5] \"varying float tint\" [1 2 3]\nWorldEnd\n",
    );
    let ds = render(&scene, &shaders, &pixelflow(), &mut files).expect_err("must fail");
    assert_eq!(ds[0].code, "E0732");
    assert!(ds[0].message.contains("`tint`"), "{}", ds[0].message);
}

#[test]
fn a_broken_unused_shader_in_the_library_does_not_stop_the_render() {
    let mut shaders = ShaderSources::new();
    shaders.add(
        "lib/broken.pf",
        "surface broken(float px_rc_ci[3]) { px_rc_ci = undefined_name; }\n",
    );
    shaders.add(
        "lib/two.pf",
        "surface flat(float px_rc_ci[3], float px_rc_oi[3]) { px_rc_ci = {0.5, 0.25, 1}; px_rc_oi = {1, 1, 1}; }\n\
         surface unused(float px_rc_ci[3]) { px_rc_ci = {1, 1, 1}; }\n",
    );
    let (scene, mut files) = scene_text(
        "Format 16 16 1\nTranslate 0 0 5\nWorldBegin\n  Surface \"flat\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let frame = render(&scene, &shaders, &pixelflow(), &mut files).expect("renders");
    assert_eq!(frame.stats.shaders_compiled, ["flat"]);
    assert_eq!(frame.stats.functions_compiled, 1);
    assert_eq!(frame.stats.light_runs, 0);
    // the centre pixel is the flat color
    let c = (8 * 16 + 8) * 3;
    assert_eq!(frame.rgb8.get(c..c + 3), Some(&[128u8, 64, 255][..]));
    // naming the broken one reports its errors, in its file
    let (scene, mut files) = scene_text(
        "Format 4 4 1\nWorldBegin\n  Surface \"broken\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let ds = render(&scene, &shaders, &pixelflow(), &mut files).expect_err("must fail");
    assert!(!ds.is_empty());
    let span = ds[0].primary.as_ref().expect("a place");
    assert_eq!(files.name(span.file), Some("lib/broken.pf"));
}

#[test]
fn renders_running_at_once_give_identical_bytes() {
    let (scene, _) = fixture("demo.rib");
    let frames: Vec<RenderOutput> = std::thread::scope(|s| {
        let a = s.spawn(|| pipeline(&scene, &mut Files::new()));
        let b = s.spawn(|| pipeline(&scene, &mut Files::new()));
        vec![a.join().expect("first"), b.join().expect("second")]
    });
    assert_eq!(frames[0].rgb8, frames[1].rgb8);
    assert_eq!(frames[0].stats.region_cycles, frames[1].stats.region_cycles);
}

/// Pixels whose first sample sees another primitive on the array than in the
/// reference: `(off a silhouette, on one)`.
fn coverage_diff(scene: &Scene) -> (usize, usize, usize) {
    let shaders = ShaderSources::standard();
    let image = pfman_ref::render(scene, &shaders).expect("reference renders");
    let ours = pfman_render::coverage(scene, &pixelflow()).expect("rasterizes");
    let cam = &scene.camera;
    let [sx, sy] = cam.pixel_samples;
    let (mut off, mut on, mut covered) = (0, 0, 0);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let r = [
                f64::from(x) + 0.5 / f64::from(sx.max(1)),
                f64::from(y) + 0.5 / f64::from(sy.max(1)),
            ];
            let want = pfman_ref::sample_hit(scene, &shaders, r)
                .expect("reference sample")
                .map(|h| h.prim);
            let got = ours[(y * cam.width + x) as usize];
            covered += usize::from(got.is_some());
            if want != got {
                if image.is_silhouette(x, y) {
                    on += 1;
                } else {
                    off += 1;
                }
            }
        }
    }
    (off, on, covered)
}

#[test]
fn coverage_on_the_array_matches_the_reference_pixel_for_pixel() {
    // a perspective triangle and sphere, overlapping
    let (scene, _) = scene_text(
        "Format 96 64 1\nProjection \"perspective\" \"fov\" [40]\nWorldBegin\n  Translate 0 0 6\n  Polygon \"P\" [-2.3 -1.1 0.5  1.7 -0.4 -0.7  0.2 1.9 1.1]\n  Translate 0.8 0.3 -0.5\n  Sphere 0.9 -0.9 0.9 360\nWorldEnd\n",
    );
    let (off, on, covered) = coverage_diff(&scene);
    assert!(covered > 1000, "too few pixels covered: {covered}");
    assert_eq!(off, 0, "pixels off silhouettes that differ");
    // on silhouettes the two may round a sample that lies on an edge differently
    eprintln!("perspective: {on} silhouette pixels differ of {covered} covered");
    assert!(on <= 2, "{on} silhouette pixels differ");
}

#[test]
fn edges_through_sample_centres_follow_the_tie_rule_exactly() {
    // orthographic, with the square's edges and diagonal through pixel centres:
    // every tie is exact in f64 and on the array, so every pixel agrees
    let (scene, _) = scene_text(
        "Format 32 32 1\nProjection \"orthographic\"\nScreenWindow -16 16 -16 16\nWorldBegin\n  Translate 0 0 5\n  Polygon \"P\" [-8.5 -6.5 0  7.5 -6.5 0  7.5 9.5 0  -8.5 9.5 0]\n  Polygon \"P\" [7.5 -6.5 -1  12.5 -6.5 -1  12.5 0.5 -1]\n  Translate -9 -9 -2\n  Sphere 4.5 -4.5 4.5 360\nWorldEnd\n",
    );
    let (off, on, covered) = coverage_diff(&scene);
    assert!(covered > 300, "too few pixels covered: {covered}");
    assert_eq!(
        (off, on),
        (0, 0),
        "pixels that differ (off, on silhouettes)"
    );
}

#[test]
fn cut_spheres_and_their_parameters_match_the_reference() {
    // zmin/zmax/thetamax cuts show the inside; s, t are the sphere's (u, v)
    let source = "surface showst(float px_rc_s, float px_rc_t, float px_rc_ci[3], float px_rc_oi[3]) {\n  px_rc_ci[0] = px_rc_s; px_rc_ci[1] = px_rc_t; px_rc_ci[2] = 0.5;\n  px_rc_oi = {1, 1, 1};\n}\n";
    let text = "Format 64 48 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 6\nWorldBegin\n  Surface \"showst\"\n  AttributeBegin\n    Translate -1.1 0 0\n    Rotate 70 1 0 0\n    Sphere 1 -0.6 0.8 270\n  AttributeEnd\n  AttributeBegin\n    Translate 1.1 0 0\n    Rotate -30 0 1 0\n    Sphere 0.9 -0.9 0.9 360\n  AttributeEnd\nWorldEnd\n";
    let (scene, mut files) = scene_text(text);
    let mut shaders = ShaderSources::new();
    shaders.add("showst.pf", source);
    let frame = render(&scene, &shaders, &pixelflow(), &mut files).expect("renders");
    let image = pfman_ref::render(&scene, &shaders).expect("reference renders");
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    assert!(c.compared > 1000, "too few pixels compared: {}", c.compared);
    assert!(
        c.max_diff <= 2,
        "largest difference {}/255 at {:?}",
        c.max_diff,
        c.worst
    );
}

#[test]
fn composition_by_depth_does_not_depend_on_drawing_order() {
    let far = "  AttributeBegin\n    Color [0.2 0.9 0.3]\n    Surface \"matte\"\n    Polygon \"P\" [-2 -1.5 7  2.5 -1 6.5  0.5 2 7.5]\n  AttributeEnd\n";
    let near = "  AttributeBegin\n    Color [0.9 0.3 0.2]\n    Surface \"plastic\"\n    Translate 0.4 0.2 5.5\n    Sphere 0.8 -0.8 0.8 360\n  AttributeEnd\n";
    let head = "Format 64 48 1\nProjection \"perspective\" \"fov\" [45]\nWorldBegin\n  LightSource \"distantlight\" 1 \"from\" [0 1 -1] \"to\" [0 0 0]\n  LightSource \"ambientlight\" 2 \"intensity\" [0.2]\n";
    let (a, mut fa) = scene_text(&format!("{head}{far}{near}WorldEnd\n"));
    let (b, mut fb) = scene_text(&format!("{head}{near}{far}WorldEnd\n"));
    let (ia, ib) = (pipeline(&a, &mut fa), pipeline(&b, &mut fb));
    assert_eq!(ia.rgb8, ib.rgb8, "the image depends on the drawing order");
    for (scene, frame) in [(&a, &ia), (&b, &ib)] {
        let (diff, compared) = reference_diff(scene, frame);
        assert!(compared > 1000, "too few pixels compared: {compared}");
        assert!(diff <= 2, "largest difference {diff}/255 off silhouettes");
    }
    // both are visible: the sphere in front, the triangle around it
    let ids = pfman_render::coverage(&a, &pixelflow()).expect("rasterizes");
    assert!(ids.contains(&Some(0)) && ids.contains(&Some(1)));
}

#[test]
fn raster_cycles_are_counted_and_grow_with_the_primitives_of_a_region() {
    let scene_of = |n: usize| {
        let sphere = "  Sphere 1 -1 1 360\n";
        scene_text(&format!(
            "Format 32 32 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nWorldBegin\n  Surface \"constant\"\n  Polygon \"P\" [-3 -3 2  3 -3 2  0 3 2]\n{}WorldEnd\n",
            sphere.repeat(n)
        ))
    };
    let cycles: Vec<u64> = (0..4)
        .map(|n| {
            let (scene, mut files) = scene_of(n);
            let frame = pipeline(&scene, &mut files);
            let s = &frame.stats;
            assert_eq!(s.regions, 1);
            assert!(s.raster_cycles > 0);
            assert_eq!(
                s.region_cycles,
                [s.raster_cycles + s.select_cycles + s.shade_cycles]
            );
            s.raster_cycles
        })
        .collect();
    // every sphere adds the same stream: the cycles grow by the same step
    let step = cycles[1] - cycles[0];
    assert!(step > 0);
    assert_eq!(cycles[2] - cycles[1], step);
    assert_eq!(cycles[3] - cycles[2], step);
}

#[test]
fn rasterizing_beyond_pixel_memory_is_out_of_memory() {
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"constant\"\n  Sphere 1 -1 1 360\nWorldEnd\n",
    );
    let mut preset = pixelflow();
    // room for the constant shader and its G-buffer, not for the rasterizer's
    // scratch: the surface id (32 bits), constant's Cs, Os, Ci, Oi as
    // singles (384), then from bit 448 the z-buffer, flags, a 64-bit field and
    // 22 singles: 448 + 32 + 32 + 64 + 704 = 1280
    preset.apply_override("mem_bits=1200").expect("override");
    let ds =
        render(&scene, &ShaderSources::standard(), &preset, &mut files).expect_err("must fail");
    assert_eq!(ds[0].code, "E0601");
    assert!(
        ds[0].message.contains("rasterizing needs 1280 bits"),
        "{}",
        ds[0].message
    );
    assert!(ds[0].message.contains("has 1200"), "{}", ds[0].message);
    assert!(ds[0].primary.is_some());
}

/// A surface with a small G-buffer part and 30 nested varying `if`s (each
/// `en.save` writes its flag in every pixel, so the flags reach far above the
/// part), and one that declares a context parameter it never reads.
fn small_parts() -> String {
    let depth = 30;
    let mut s =
        String::from("surface branchy(float px_rc_s, float px_rc_ci[3]) {\n    float c = 0;\n");
    for k in 0..depth {
        s.push_str(&format!("if (px_rc_s > -{}) {{\n", k + 1));
    }
    s.push_str("c = 0.5;\n");
    for _ in 0..depth {
        s.push_str("}\n");
    }
    s.push_str("    px_rc_ci = {c, c, c};\n}\n");
    s.push_str("surface unread(float px_rc_t, float px_rc_ci[3]) {\n    px_rc_ci = {0.25, 0.5, 0.75};\n}\n");
    s
}

#[test]
fn one_surfaces_scratch_never_touches_anothers_g_buffer() {
    // the small-part surface runs first in each region; the matte ground after
    // it must still read its own normal and color
    for first in ["branchy", "unread"] {
        let text = format!(
            "Format 64 64 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 7\nRotate -25 1 0 0\n\
             WorldBegin\nLightSource \"distantlight\" 1 \"from\" [1 3 -2] \"to\" [0 0 0]\n\
             AttributeBegin\nSurface \"{first}\"\nSphere 0.5 -0.5 0.5 360\nAttributeEnd\n\
             AttributeBegin\nColor [0.8 0.75 0.7]\nSurface \"matte\"\n\
             Polygon \"P\" [-3.5 -1 -3  3.5 -1 -3  3.5 -1 4  -3.5 -1 4]\nAttributeEnd\nWorldEnd\n"
        );
        let (scene, mut files) = scene_text(&text);
        let small = small_parts();
        let s = common::shader_set(&[("small.pf", &small)]);
        let frame = render(&scene, &s, &pixelflow(), &mut files)
            .unwrap_or_else(|ds| panic!("{first}: {ds:?}"));
        let image = pfman_ref::render(&scene, &s).expect("the reference renders");
        let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
        assert!(c.compared > 2000, "{first}: {} compared", c.compared);
        assert!(
            c.max_diff <= 2,
            "{first}: {}/255 at {:?}",
            c.max_diff,
            c.worst
        );
    }
}
