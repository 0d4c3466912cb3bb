//! Rendering again after an edit (`pfman_render::Incremental`, what `pfman
//! simulate --watch` runs): only the regions whose inputs changed run again,
//! counted by the simulator itself (`pfman_sim::regions_started`), and the
//! image and figures are those of a fresh render, byte for byte.

mod common;

use std::sync::Mutex;

use common::{pixelflow, scene_named};
use pfman_hir::sources::ShaderSources;
use pfman_render::{Incremental, RenderOptions, RenderOutput, Stats, render};

/// The simulator's count is process-wide: the tests of this file take turns.
static SIMULATOR: Mutex<()> = Mutex::new(());

/// 384 × 128 in 128 × 64 regions (3 × 2): a matte sphere in region 0, a
/// plastic one in region 1, nothing in region 2, and a matte polygon across
/// regions 3, 4 and 5; a spotlight aimed at the first sphere only.
fn three_surfaces(kd: [f64; 3], spot: f64, distant: f64, comment: &str) -> String {
    format!(
        "# three surfaces{comment}
Format 384 128 1
Projection \"orthographic\"
ScreenWindow -3 3 -1 1
Translate 0 0 5
WorldBegin
  LightSource \"ambientlight\" 1 \"intensity\" [0.2]
  LightSource \"distantlight\" 2 \"intensity\" [{distant}] \"from\" [1 1 -2] \"to\" [0 0 0]
  LightSource \"spotlight\" 3 \"intensity\" [{spot}] \"from\" [-2 0.5 -3] \"to\" [-2 0.5 0] \"coneangle\" [0.15]
  AttributeBegin
    Translate -2 0.5 0
    Color [0.9 0.2 0.2]
    Surface \"matte\" \"Kd\" [{}]
    Sphere 0.4 -0.4 0.4 360
  AttributeEnd
  AttributeBegin
    Translate 0 0.5 0
    Color [0.2 0.4 0.9]
    Surface \"plastic\" \"Kd\" [{}]
    Sphere 0.4 -0.4 0.4 360
  AttributeEnd
  AttributeBegin
    Color [0.8 0.8 0.8]
    Surface \"matte\" \"Kd\" [{}]
    Polygon \"P\" [-2.9 -0.9 0  2.9 -0.9 0  2.9 -0.1 0  -2.9 -0.1 0]
  AttributeEnd
WorldEnd
",
        kd[0], kd[1], kd[2]
    )
}

const KD: [f64; 3] = [0.7, 0.5, 0.9];

/// A render by `inc` and the regions the simulator started for it.
fn again(inc: &mut Incremental, text: &str) -> (RenderOutput, u64) {
    let (scene, mut files) = scene_named("three.rib", text);
    let before = pfman_sim::regions_started();
    let out = inc
        .render(
            &scene,
            &ShaderSources::standard(),
            &pixelflow(),
            &mut files,
            &RenderOptions::default(),
        )
        .unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
    (out, pfman_sim::regions_started() - before)
}

fn fresh(text: &str) -> RenderOutput {
    let (scene, mut files) = scene_named("three.rib", text);
    render(&scene, &ShaderSources::standard(), &pixelflow(), &mut files)
        .unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"))
}

/// A frame's figures without the host's time and the reuse figures.
fn figures(s: &Stats) -> Stats {
    Stats {
        host_seconds: 0.0,
        regions_run: 0,
        regions_reused: 0,
        region_reuse: Vec::new(),
        ..s.clone()
    }
}

/// The image and the figures are a fresh render's.
fn same_as_fresh(out: &RenderOutput, text: &str) {
    let f = fresh(text);
    assert_eq!(out.rgb8, f.rgb8);
    assert_eq!(out.rgb16, f.rgb16);
    assert_eq!(figures(&out.stats), figures(&f.stats));
}

/// The regions that ran again.
fn ran(out: &RenderOutput) -> Vec<usize> {
    out.stats
        .region_reuse
        .iter()
        .filter(|k| !k.reused)
        .map(|k| k.region)
        .collect()
}

#[test]
fn editing_one_surfaces_kd_runs_only_its_regions() {
    let _turn = SIMULATOR.lock().unwrap_or_else(|e| e.into_inner());
    let mut inc = Incremental::new();
    let first = three_surfaces(KD, 6.0, 0.8, "");
    let (out, started) = again(&mut inc, &first);
    assert_eq!(started, 5, "regions 0, 1, 3, 4, 5 have work");
    assert_eq!((out.stats.regions_run, out.stats.regions_reused), (5, 0));
    assert!(
        out.stats
            .region_reuse
            .iter()
            .all(|k| k.reason == "not rendered before")
    );
    same_as_fresh(&out, &first);
    // three lit surfaces: the spheres' and the polygon's pixels are lit
    let lit = out
        .rgb8
        .chunks(3)
        .filter(|p| p.iter().any(|&c| c > 40))
        .count();
    assert!(lit > 15_000, "{lit} lit pixels");
    // the polygon's Kd: its three regions, nothing else
    let ground = three_surfaces([0.7, 0.5, 0.4], 6.0, 0.8, "");
    let (out, started) = again(&mut inc, &ground);
    assert_eq!(started, 3);
    assert_eq!(ran(&out), [3, 4, 5]);
    assert_eq!((out.stats.regions_run, out.stats.regions_reused), (3, 2));
    let why = &out.stats.region_reuse;
    assert_eq!(why[0].reason, "unchanged since the last render");
    let r3 = why.iter().find(|k| k.region == 3).expect("region 3");
    assert_eq!(r3.reason, "primitive 2 (`matte`): its stream changed");
    same_as_fresh(&out, &ground);
    // the first sphere's Kd: region 0 alone
    let sphere = three_surfaces([0.3, 0.5, 0.4], 6.0, 0.8, "");
    let (out, started) = again(&mut inc, &sphere);
    assert_eq!((started, ran(&out)), (1, vec![0]));
    same_as_fresh(&out, &sphere);
    // a comment: nothing runs, every region is reused
    let comment = three_surfaces([0.3, 0.5, 0.4], 6.0, 0.8, " (edited)");
    let (out, started) = again(&mut inc, &comment);
    assert_eq!(started, 0);
    assert_eq!((out.stats.regions_run, out.stats.regions_reused), (0, 5));
    same_as_fresh(&out, &comment);
}

#[test]
fn editing_a_light_runs_only_the_regions_it_reaches() {
    let _turn = SIMULATOR.lock().unwrap_or_else(|e| e.into_inner());
    let mut inc = Incremental::new();
    let first = three_surfaces(KD, 6.0, 0.8, "");
    let (out, _) = again(&mut inc, &first);
    // the spotlight is left out of every region but the first sphere's
    let spot: Vec<usize> = out
        .stats
        .lights_not_emitted
        .iter()
        .filter(|k| k.shader == "spotlight")
        .map(|k| k.region)
        .collect();
    assert_eq!(spot, [1, 3, 4, 5], "{:?}", out.stats.lights_not_emitted);
    // the spotlight brighter: region 0 alone runs again
    let brighter = three_surfaces(KD, 9.0, 0.8, "");
    let (out, started) = again(&mut inc, &brighter);
    assert_eq!((started, ran(&out)), (1, vec![0]));
    same_as_fresh(&out, &brighter);
    // the distant light reaches every surface: every region with work
    let distant = three_surfaces(KD, 9.0, 0.5, "");
    let (out, started) = again(&mut inc, &distant);
    assert_eq!((started, ran(&out)), (5, vec![0, 1, 3, 4, 5]));
    same_as_fresh(&out, &distant);
}

#[test]
fn after_random_edits_the_image_is_a_fresh_renders() {
    let _turn = SIMULATOR.lock().unwrap_or_else(|e| e.into_inner());
    let mut inc = Incremental::new();
    let (mut kd, mut spot, mut distant, mut comment) = (KD, 6.0, 0.8, String::new());
    // a fixed linear congruential sequence: the same edits every run
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = |n: u64| {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 33) % n
    };
    let mut runs = Vec::new();
    for _ in 0..8 {
        match next(4) {
            0 => kd[next(3) as usize] = 0.1 + next(9) as f64 / 10.0,
            1 => spot = 1.0 + next(12) as f64,
            2 => distant = 0.1 + next(9) as f64 / 10.0,
            _ => comment.push_str(" x"),
        }
        let text = three_surfaces(kd, spot, distant, &comment);
        let (out, started) = again(&mut inc, &text);
        assert_eq!(started, out.stats.regions_run);
        assert_eq!(out.stats.regions_run + out.stats.regions_reused, 5);
        same_as_fresh(&out, &text);
        runs.push(started);
    }
    // the first render ran everything; some later ones reused regions
    assert_eq!(runs[0], 5);
    assert!(runs.iter().any(|&n| n < 5), "{runs:?}");
}

/// Two spheres, one per 128 × 64 region: `glow` (a shader file of the
/// scene's) on the left, `matte` on the right.
const TWO: &str = "\
Format 256 64 1
Projection \"orthographic\"
ScreenWindow -4 4 -1 1
Translate 0 0 5
WorldBegin
  LightSource \"ambientlight\" 1 \"intensity\" [0.5]
  AttributeBegin
    Translate -2 0 0
    Surface \"glow\"
    Sphere 0.8 -0.8 0.8 360
  AttributeEnd
  AttributeBegin
    Translate 2 0 0
    Surface \"matte\"
    Sphere 0.8 -0.8 0.8 360
  AttributeEnd
WorldEnd
";

fn glow(comment: &str, level: f64) -> String {
    format!(
        "// glow{comment}\nsurface glow(float px_rc_n[3], float px_rc_ci[3], float px_rc_oi[3]) {{\n\
         \x20   px_rc_oi = {{1, 1, 1}};\n\
         \x20   px_rc_ci = {{{level} * px_rc_n[2] * px_rc_n[2], 0.2, 0.1}};\n}}\n"
    )
}

#[test]
fn a_shader_file_edit_runs_only_the_regions_of_the_instances_it_changes() {
    let _turn = SIMULATOR.lock().unwrap_or_else(|e| e.into_inner());
    let mut inc = Incremental::new();
    let mut run = |text: &str| {
        let (scene, mut files) = scene_named("two.rib", TWO);
        let shaders = common::shader_set(&[("glow.pf", text)]);
        let before = pfman_sim::regions_started();
        let out = inc
            .render(
                &scene,
                &shaders,
                &pixelflow(),
                &mut files,
                &RenderOptions::default(),
            )
            .unwrap_or_else(|ds| panic!("the render stopped: {ds:?}"));
        let started = pfman_sim::regions_started() - before;
        let (scene, mut files) = scene_named("two.rib", TWO);
        let f = render(&scene, &shaders, &pixelflow(), &mut files).expect("renders");
        assert_eq!(out.rgb8, f.rgb8);
        assert_eq!(figures(&out.stats), figures(&f.stats));
        (out, started)
    };
    let (_, started) = run(&glow("", 0.9));
    assert_eq!(started, 2);
    // a comment in the shader file: the same streams, nothing runs
    let (out, started) = run(&glow(" (a comment)", 0.9));
    assert_eq!((started, out.stats.regions_reused), (0, 2));
    // its body: the glowing sphere's region only
    let (out, started) = run(&glow(" (a comment)", 0.5));
    assert_eq!((started, ran(&out)), (1, vec![0]));
    assert_eq!(
        out.stats.region_reuse[0].reason,
        "primitive 0 (`glow`): its stream changed"
    );
}
