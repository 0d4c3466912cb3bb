//! A render parses, checks and compiles only what its scene reaches: errors
//! outside it are warnings (W0737), not failures, whether the broken function
//! shares the shader's file or has its own; only the files that define what
//! the scene names (and what their prototypes link to) are read, however many
//! others the folder holds.

mod common;

use common::{pixelflow, scene_named, shader_set};
use pfman_diag::{Diagnostic, Files};
use pfman_hir::sources::ShaderSources;
use pfman_render::{RenderOutput, check_scene, render};

const STRIPES: &str = "\
surface stripes(float px_rc_s, float px_rc_ci[3], float px_rc_oi[3], float freq = 4) {
    float v = 0;
    if (px_rc_s * freq - floor(px_rc_s * freq) > 0.5) {
        v = 1;
    }
    px_rc_ci = {v, v, v};
    px_rc_oi = {1, 1, 1};
}
";

const BROKEN: &str = "\
surface broken(float px_rc_ci[3]) {
    px_rc_ci = {undefined_name, 0, 0};
}
";

const SCENE: &str = "\
Format 32 32 1
Projection \"perspective\" \"fov\" [40]
Translate 0 0 5
WorldBegin
  Surface \"stripes\"
  Polygon \"P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] \"st\" [0 0  1 0  1 1  0 1]
WorldEnd
";

fn render_with(shaders: &ShaderSources) -> (Result<RenderOutput, Vec<Diagnostic>>, Files) {
    let (scene, mut files) = scene_named("scene.rib", SCENE);
    let out = render(&scene, shaders, &pixelflow(), &mut files);
    (out, files)
}

fn checked(shaders: &ShaderSources) -> Vec<Diagnostic> {
    let (scene, mut files) = scene_named("scene.rib", SCENE);
    check_scene(&scene, shaders, &pixelflow(), &mut files)
}

fn codes(ds: &[Diagnostic]) -> Vec<&str> {
    ds.iter().map(|d| d.code.as_str()).collect()
}

/// The E0101 `pfman check` of the file alone reports.
fn file_errors(text: &str) -> Vec<String> {
    let db = pfman_hir::Database::new();
    let f = pfman_hir::SourceFile::new(&db, "shaders.pf".into(), text.into());
    let program = pfman_hir::Program::new(&db, vec![f]);
    pfman_hir::check(&db, program)
        .into_iter()
        .flat_map(|(_, ds)| ds)
        .filter(|d| d.severity == pfman_diag::Severity::Error)
        .map(|d| d.code)
        .collect()
}

#[test]
fn an_unused_broken_surface_in_the_same_file_is_a_warning() {
    let one = format!("{STRIPES}\n{BROKEN}");
    // the file alone does not check
    assert_eq!(file_errors(&one), ["E0101"]);
    let shaders = shader_set(&[("shaders.pf", &one)]);
    let (out, _) = render_with(&shaders);
    let frame = out.unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    assert_eq!(codes(&frame.warnings), ["W0737"]);
    assert_eq!(
        frame.warnings[0].message,
        "`broken` has errors and is not used by this scene"
    );
    assert_eq!(frame.stats.shaders_compiled, ["stripes"]);
    assert_eq!(frame.stats.functions, ["stripes"]);
    // the one file read, both of its functions checked
    assert_eq!(frame.stats.files_read, ["shaders.pf"]);
    assert_eq!(frame.stats.functions_checked, ["stripes", "broken"]);
    assert!(frame.rgb8.contains(&255) && frame.rgb8.contains(&0));
    // `pfman check scene.rib` says the same, and nothing else
    assert_eq!(codes(&checked(&shaders)), ["W0737"]);
}

#[test]
fn an_unused_broken_surface_in_its_own_file_is_not_read() {
    let shaders = shader_set(&[("broken.pf", BROKEN), ("stripes.pf", STRIPES)]);
    let (out, _) = render_with(&shaders);
    let frame = out.unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    assert!(frame.warnings.is_empty(), "{:?}", frame.warnings);
    assert_eq!(frame.stats.files_read, ["stripes.pf"]);
    assert_eq!(frame.stats.functions_checked, ["stripes"]);
    assert!(checked(&shaders).is_empty());
}

#[test]
fn errors_in_what_the_scene_reaches_stop_it() {
    // a helper the shader calls, broken: in the same file and in another
    let calls = STRIPES.replace("float v = 0;", "float v = helper(0);");
    let helper = "float helper(float x) {\n    return x + undefined_name;\n}\n";
    let proto = format!("float helper(float x);\n{calls}");
    for shaders in [
        shader_set(&[("shaders.pf", &format!("{helper}{calls}"))]),
        shader_set(&[("helper.pf", helper), ("stripes.pf", &proto)]),
    ] {
        let (out, _) = render_with(&shaders);
        let ds = out.expect_err("the reached helper's error stops the render");
        assert_eq!(codes(&ds), ["E0101"], "{ds:?}");
        assert_eq!(codes(&checked(&shaders)), ["E0101"]);
    }
    // a typedef the shader uses, broken; one it does not use is a warning
    let typed = STRIPES.replace("float v = 0;", "shade v = 0;");
    let used = format!("typedef nosuchtype shade;\n{typed}");
    let (out, _) = render_with(&shader_set(&[("shaders.pf", &used)]));
    let ds = out.expect_err("the used typedef's error stops the render");
    assert!(
        ds.iter().all(Diagnostic::is_error) && !ds.is_empty(),
        "{ds:?}"
    );
    let unused = format!("typedef nosuchtype other;\n{STRIPES}");
    let (out, _) = render_with(&shader_set(&[("shaders.pf", &unused)]));
    let frame = out.unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    assert_eq!(codes(&frame.warnings), ["W0737"]);
    assert!(frame.warnings[0].message.starts_with("`other` has errors"));
}

#[test]
fn a_syntax_error_stops_the_render_only_inside_what_it_reaches() {
    // inside the shader's body
    let inside = STRIPES.replace("v = 1;", "v = 1 +;");
    let (out, _) = render_with(&shader_set(&[("shaders.pf", &inside)]));
    let ds = out.expect_err("a syntax error in the shader stops the render");
    assert!(ds.iter().any(|d| d.code.starts_with("E00")), "{ds:?}");
    // inside an unused function of the same file
    let elsewhere = format!("{STRIPES}\n{}", BROKEN.replace("0, 0}", "0, 0 +}"));
    let (out, _) = render_with(&shader_set(&[("shaders.pf", &elsewhere)]));
    let frame = out.unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    assert_eq!(codes(&frame.warnings), ["W0737"]);
}

#[test]
fn a_crowded_folder_reads_only_the_file_that_defines_the_shader() {
    let big = common::crowd::unrelated_shaders(2_000);
    let shaders = shader_set(&[("big.pf", &big), ("stripes.pf", STRIPES)]);
    let (out, _) = render_with(&shaders);
    let frame = out.unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    assert_eq!(frame.stats.files_read, ["stripes.pf"]);
    assert_eq!(frame.stats.functions_checked, ["stripes"]);
    assert_eq!(frame.stats.files_indexed, shaders.sources.len());
    // the same image as with the shader alone
    let (alone, _) = render_with(&shader_set(&[("stripes.pf", STRIPES)]));
    assert_eq!(alone.expect("renders").rgb8, frame.rgb8);
}

#[test]
fn a_prototype_reads_the_file_that_defines_it() {
    let calls = STRIPES.replace("float v = 0;", "float v = helper(0);");
    let proto = format!("float helper(float x);\n{calls}");
    let helper = "float helper(float x) {\n    return x * 0;\n}\n";
    let big = common::crowd::unrelated_shaders(500);
    let shaders = shader_set(&[
        ("a-big.pf", &big),
        ("helper.pf", helper),
        ("stripes.pf", &proto),
    ]);
    let (out, _) = render_with(&shaders);
    let frame = out.unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    assert_eq!(frame.stats.files_read, ["helper.pf", "stripes.pf"]);
    assert_eq!(frame.stats.functions, ["stripes", "helper"]);
}

#[test]
fn a_spotlight_aimed_away_from_most_of_the_image_is_emitted_only_where_it_reaches() {
    // 256 × 192 in 128 × 64 regions: 2 × 3; the spot (center near raster
    // (69, 52), radius ≈ 18 pixels) lies in regions 0 and 2
    let text = "\
Format 256 192 1
Projection \"perspective\" \"fov\" [50]
Translate 0 0 6
WorldBegin
  LightSource \"ambientlight\" 1 \"intensity\" [0.1]
  LightSource \"spotlight\" 2 \"intensity\" [8] \"from\" [-2 1.5 -1] \"to\" [-2 1.5 1] \"coneangle\" [0.3]
  Surface \"matte\"
  Polygon \"P\" [-4 -3 1  4 -3 1  4 3 1  -4 3 1]
WorldEnd
";
    let (scene, mut files) = scene_named("spot.rib", text);
    let shaders = ShaderSources::standard();
    let preset = pixelflow();
    let all = pfman_render::render_with(
        &scene,
        &shaders,
        &preset,
        &mut files,
        &pfman_render::RenderOptions {
            no_light_culling: true,
            ..Default::default()
        },
    )
    .expect("renders");
    let culled = render(&scene, &shaders, &preset, &mut files).expect("renders");
    let st = &culled.stats;
    assert_eq!(st.regions, 6);
    let missed: Vec<usize> = st.lights_not_emitted.iter().map(|k| k.region).collect();
    assert_eq!(missed, [1, 3, 4, 5], "{:?}", st.lights_not_emitted);
    assert!(
        st.lights_not_emitted.iter().all(|k| k.light == 1
            && k.shader == "spotlight"
            && k.reason == "cone misses the region")
    );
    // one stream for the one outcome, reused by the four regions
    assert_eq!(all.stats.streams_emitted, 1);
    assert_eq!(st.streams_emitted, 2);
    assert!(st.shade_instructions < all.stats.shade_instructions);
    assert!(st.light_instructions < all.stats.light_instructions);
    // what the array skipped before is not issued now
    assert!(st.skipped_instructions < all.stats.skipped_instructions);
    // region by region: the regions the cone misses cost less, those it
    // reaches the same, cycle for cycle
    assert_eq!(st.region_cycles.len(), 6);
    for (r, (culled, every)) in st
        .region_cycles
        .iter()
        .zip(&all.stats.region_cycles)
        .enumerate()
    {
        if missed.contains(&r) {
            assert!(culled < every, "region {r}: {culled} vs {every}");
        } else {
            assert_eq!(culled, every, "region {r}");
        }
    }
    // the same image, bit for bit
    assert_eq!(culled.rgb8, all.rgb8);
    assert_eq!(culled.rgb16, all.rgb16);
    // and the spot is there: brighter pixels in region 0 than the ambient level
    let lit = culled.rgb8.chunks(3).filter(|p| p[0] > 120).count();
    assert!(lit > 100, "{lit} lit pixels");
}

/// `folds`: its `if` on `mode` and its loop to `reps` are uniform, so they run
/// on the host when the stream is emitted; with `mode = 0` and `reps = 0`
/// nothing reads `px_rc_t` or the varying `w`.
const FOLDS: &str = "\
surface folds(float px_rc_s, float px_rc_t, float px_rc_cs[3],
              float px_rc_ci[3], float px_rc_oi[3],
              varying float w = 1, float mode = 0, float reps = 0) {
    float v = px_rc_s;
    if (mode > 0.5) {
        v = v * px_rc_t * w;
    }
    uniform float k;
    for (k = 0; k < reps; k += 1) {
        v = v + 0.25 * px_rc_t;
    }
    px_rc_ci = {v, v, v};
    px_rc_oi = {1, 1, 1};
}
";

/// The same shader with only the side `mode = 0, reps = 0` takes.
const LIVE: &str = "\
surface live(float px_rc_s, float px_rc_t, float px_rc_cs[3],
             float px_rc_ci[3], float px_rc_oi[3],
             varying float w = 1, float mode = 0, float reps = 0) {
    float v = px_rc_s;
    px_rc_ci = {v, v, v};
    px_rc_oi = {1, 1, 1};
}
";

/// A 160 × 96 quad (2 × 2 regions of the 128 × 64 array, each touched), its
/// `w` given per vertex, shaded by `surface` with `params`.
fn folding_scene(surface: &str, params: &str) -> String {
    format!(
        "Format 160 96 1
Projection \"perspective\" \"fov\" [40]
Translate 0 0 4
WorldBegin
  Surface \"{surface}\" {params}
  Polygon \"P\" [-2 -1.2 0  2 -1.2 0  2 1.2 0  -2 1.2 0] \"st\" [0 0  1 0  1 1  0 1]
    \"varying float w\" [0.2 0.4 0.6 0.8]
WorldEnd
"
    )
}

fn render_folding(surface: &str, params: &str, every_field: bool) -> RenderOutput {
    let (scene, mut files) = scene_named("folds.rib", &folding_scene(surface, params));
    let shaders = shader_set(&[("folds.pf", FOLDS), ("live.pf", LIVE)]);
    pfman_render::render_with(
        &scene,
        &shaders,
        &pixelflow(),
        &mut files,
        &pfman_render::RenderOptions {
            rasterize_every_field: every_field,
            ..Default::default()
        },
    )
    .unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"))
}

/// The values not rasterized, per region: `(region, field)`, with their
/// reason checked.
fn not_rasterized(frame: &RenderOutput) -> Vec<(usize, String)> {
    frame
        .stats
        .fields_not_rasterized
        .iter()
        .map(|k| {
            assert_eq!(k.reason, format!("no reached shader reads `{}`", k.field));
            assert_eq!(k.primitive, 0);
            (k.region, k.field.clone())
        })
        .collect()
}

#[test]
fn a_field_no_reached_shader_reads_is_neither_rasterized_nor_interpolated() {
    let culled = render_folding("folds", "", false);
    let every = render_folding("folds", "", true);
    let st = &culled.stats;
    assert_eq!((st.regions, st.regions_shaded), (4, 4));
    // in every region: only `px_rc_s` is written of what the rasterizer computes
    let expected: Vec<(usize, String)> = (0..4)
        .flat_map(|r| {
            [
                "px_rc_p", "px_rc_n", "px_rc_i", "px_rc_t", "px_rc_cs", "px_rc_os", "w",
            ]
            .map(|f| (r, f.to_string()))
        })
        .collect();
    assert_eq!(not_rasterized(&culled), expected);
    assert!(every.stats.fields_not_rasterized.is_empty());
    // the simulator's own counts: fewer raster instructions and cycles (the
    // declared `px_rc_t` and `px_rc_cs`, and `w`, are not written)
    assert!(
        st.raster_instructions < every.stats.raster_instructions,
        "{} vs {}",
        st.raster_instructions,
        every.stats.raster_instructions
    );
    assert!(st.raster_cycles < every.stats.raster_cycles);
    // `w` has no G-buffer field: the G-buffer (and the scratch after it) is
    // smaller or the same, never larger
    assert!(st.peak_bits <= every.stats.peak_bits);
    // the shading is the same, and so is the image, bit for bit
    assert_eq!(st.shade_instructions, every.stats.shade_instructions);
    assert_eq!(culled.rgb8, every.rgb8);
    assert_eq!(culled.rgb16, every.rgb16);
    assert!(culled.rgb8.iter().any(|&c| c > 100));
}

#[test]
fn uniform_branches_and_loops_fold_on_the_host() {
    // the dead side of the `if` and the loop run zero times: the stream, the
    // G-buffer and the pixel memory are those of the shader without them
    let folded = render_folding("folds", "", false);
    let live = render_folding("live", "", false);
    let (a, b) = (&folded.stats, &live.stats);
    assert_eq!(a.shade_instructions, b.shade_instructions);
    assert_eq!(a.shade_cycles, b.shade_cycles);
    assert_eq!(a.raster_instructions, b.raster_instructions);
    assert_eq!(a.raster_cycles, b.raster_cycles);
    assert_eq!(a.peak_bits, b.peak_bits);
    assert_eq!(not_rasterized(&folded), not_rasterized(&live));
    assert_eq!(folded.rgb8, live.rgb8);
    // taking the `if`: `px_rc_t` and `w` are read, so rasterized, and the
    // image changes
    let taken = render_folding("folds", "\"mode\" [1]", false);
    let missing = not_rasterized(&taken);
    assert!(!missing.iter().any(|(_, f)| f == "px_rc_t" || f == "w"));
    assert!(taken.stats.raster_instructions > a.raster_instructions);
    assert!(taken.stats.shade_instructions > a.shade_instructions);
    assert_ne!(taken.rgb8, folded.rgb8);
    // the loop twice: `px_rc_t` is read, `w` still is not
    let looped = render_folding("folds", "\"reps\" [2]", false);
    let missing = not_rasterized(&looped);
    assert!(!missing.iter().any(|(_, f)| f == "px_rc_t"));
    assert!(missing.iter().any(|(_, f)| f == "w"));
    assert_ne!(looped.rgb8, folded.rgb8);
}
