//! The pipeline against the reference renderer, its statistics and determinism.

use std::path::Path;

use pfman_diag::Files;
use pfman_render::{Frame, Shaders, render};
use pfman_scene::{Scene, parse_scene, parse_scene_file};
use pfman_sim::Preset;

fn fixture(name: &str) -> (Scene, Files) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/scenes")
        .join(name);
    let mut files = Files::new();
    let scene = parse_scene_file(&path, &mut files).expect("fixture scene parses");
    (scene, files)
}

fn scene_text(text: &str) -> (Scene, Files) {
    let mut files = Files::new();
    let id = files.add("test.rib", text);
    let scene = parse_scene(id, text).expect("test scene parses");
    (scene, files)
}

fn pixelflow() -> Preset {
    Preset::by_name("pixelflow").expect("the pixelflow preset exists")
}

fn pipeline(scene: &Scene, files: &mut Files) -> Frame {
    match render(scene, &Shaders::standard(), &pixelflow(), files) {
        Ok(f) => f,
        Err(ds) => panic!("render failed: {ds:?}"),
    }
}

fn reference_diff(scene: &Scene, frame: &Frame) -> (u8, usize) {
    let image =
        pfman_ref::render(scene, &pfman_ref::ShaderSet::standard()).expect("reference renders");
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
    let ds = render(&scene, &Shaders::standard(), &pixelflow(), &mut files).expect_err("must fail");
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
    let ds = render(&scene, &Shaders::standard(), &pixelflow(), &mut files).expect_err("must fail");
    assert_eq!(ds[0].code, "E0731");
    assert!(ds[0].message.contains("Ka, Kd"), "{}", ds[0].message);
}

#[test]
fn the_demo_scene_matches_the_reference() {
    // polygons, three standard surfaces and all four light types
    let (scene, mut files) = fixture("demo.rib");
    let frame = pipeline(&scene, &mut files);
    let (diff, compared) = reference_diff(&scene, &frame);
    assert!(compared > 10_000, "too few pixels compared: {compared}");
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
fn a_varying_shader_parameter_is_not_bound_yet() {
    let (scene, mut files) = scene_text(
        "Format 8 8 1\nWorldBegin\n  Surface \"matte\"\n  Polygon \"P\" [0 0 5  1 0 5  0 1 5] \"varying float Kd\" [1 0.5 0.2]\nWorldEnd\n",
    );
    let ds = render(&scene, &Shaders::standard(), &pixelflow(), &mut files).expect_err("must fail");
    assert_eq!(ds.len(), 1);
    assert_eq!(ds[0].code, "E0734");
    assert!(ds[0].message.contains("`Kd`"), "{}", ds[0].message);
}

#[test]
fn a_broken_unused_shader_in_the_library_does_not_stop_the_render() {
    let mut shaders = Shaders::new();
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
    let frames: Vec<Frame> = std::thread::scope(|s| {
        let a = s.spawn(|| pipeline(&scene, &mut Files::new()));
        let b = s.spawn(|| pipeline(&scene, &mut Files::new()));
        vec![a.join().expect("first"), b.join().expect("second")]
    });
    assert_eq!(frames[0].rgb8, frames[1].rgb8);
    assert_eq!(frames[0].stats.region_cycles, frames[1].stats.region_cycles);
}
