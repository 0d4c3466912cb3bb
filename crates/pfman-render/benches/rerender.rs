//! What a re-render after a one-parameter edit of the demo costs against a
//! full render: the demo (`fixtures/scenes/demo.rib`, 512 × 512, 2 × 2
//! samples) with the plastic sphere's `Ks` moved between 0.6 and 0.61 on each
//! iteration, rendered by one `pfman_render::Incremental` (which re-runs only
//! the regions that sphere may cover, and plans — binds, compiles, emits — the
//! whole scene again), against `pfman_render::render` of the same scene. The
//! goal (`docs/performance.md`): the ratio no more than the share of the
//! demo's regions the sphere covers, plus 10 %.

use criterion::{Criterion, criterion_group, criterion_main};
use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::{Incremental, RenderOptions, render};
use pfman_scene::{Scene, parse_scene};
use pfman_sim::Preset;
use std::hint::black_box;

const DEMO: &str = include_str!("../../../fixtures/scenes/demo.rib");

fn demo_with_ks(ks: &str) -> Scene {
    let text = DEMO.replace("\"Ks\" [0.6]", &format!("\"Ks\" [{ks}]"));
    assert_ne!(text, DEMO.replace("\"Ks\" [0.6]", "\"Ks\" [x]"));
    let mut files = Files::new();
    let id = files.add("demo.rib", &text);
    parse_scene(id, &text).expect("the demo parses")
}

fn rerender(c: &mut Criterion) {
    let preset = Preset::by_name("pixelflow").expect("the pixelflow preset");
    let shaders = ShaderSources::standard();
    let scenes = [demo_with_ks("0.6"), demo_with_ks("0.61")];
    let options = RenderOptions::default();
    // the share of regions the edit re-runs, from the simulator's own count
    let mut inc = Incremental::new();
    let mut files = Files::new();
    let first = inc
        .render(&scenes[0], &shaders, &preset, &mut files, &options)
        .expect("renders");
    let before = pfman_sim::regions_started();
    let again = inc
        .render(&scenes[1], &shaders, &preset, &mut files, &options)
        .expect("renders");
    let ran = pfman_sim::regions_started() - before;
    let with_work = first.stats.regions_run;
    eprintln!(
        "the edit re-runs {ran} of {with_work} regions with work ({:.1} %); {} regions in all",
        100.0 * ran as f64 / with_work.max(1) as f64,
        again.stats.regions
    );
    let mut group = c.benchmark_group("demo 512x512");
    group.sample_size(10);
    group.bench_function("full render", |b| {
        b.iter(|| {
            let mut files = Files::new();
            black_box(render(&scenes[0], &shaders, &preset, &mut files).expect("renders"))
        })
    });
    let mut k = 0;
    group.bench_function("re-render after a Ks edit", |b| {
        b.iter(|| {
            k = 1 - k;
            let mut files = Files::new();
            black_box(
                inc.render(&scenes[k], &shaders, &preset, &mut files, &options)
                    .expect("renders"),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, rerender);
criterion_main!(benches);
