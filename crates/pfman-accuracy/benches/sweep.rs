//! Host time of a 5-variant `pfman tradeoff` sweep of the demo scene at 256×256
//! (one sample per pixel, where the demo has 2×2: the f64 reference renders
//! every sample in an interpreter, and four of them per pixel made one sweep
//! take minutes) against five separate renders of the same variants (what five `pfman
//! simulate --float-format …` runs do in process: parse the scene, plan and
//! render), side by side in one run; and the f64 reference render alone, which
//! the sweep does once on top (so the comparison is not flattering it).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use pfman_accuracy::{SweepOptions, Variant, sweep, sweep::render_options};
use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_scene::parse_scene;
use pfman_sim::{FloatFmt, Preset};

const DEMO: &str = include_str!("../../../fixtures/scenes/demo.rib");

fn text() -> String {
    DEMO.replace("Format 512 512 1", "Format 256 256 1")
        .replace("PixelSamples 2 2", "PixelSamples 1 1")
}

fn variants() -> Vec<Variant> {
    [(8, 23), (8, 16), (8, 12), (8, 10), (5, 10)]
        .map(|(e, m)| Variant::float(FloatFmt::new(e, m)))
        .to_vec()
}

fn sweeps(c: &mut Criterion) {
    let preset = Preset::by_name("pixelflow").expect("the pixelflow preset");
    let shaders = ShaderSources::standard();
    let text = text();
    let vs = variants();
    let mut group = c.benchmark_group("tradeoff demo 256x256");
    group.sample_size(10);
    group.bench_function("sweep of 5 variants, with the f64 reference", |b| {
        b.iter(|| {
            let mut files = Files::new();
            let id = files.add("demo.rib", text.clone());
            let scene = parse_scene(id, &text).expect("parses");
            let s = sweep(
                &scene,
                &shaders,
                &preset,
                &mut files,
                &vs,
                &SweepOptions::default(),
            )
            .expect("sweeps");
            black_box(s.results.len())
        })
    });
    group.bench_function("5 separate renders", |b| {
        b.iter(|| {
            for v in &vs {
                let mut files = Files::new();
                let id = files.add("demo.rib", text.clone());
                let scene = parse_scene(id, &text).expect("parses");
                let r = pfman_render::render_with(
                    &scene,
                    &shaders,
                    &preset,
                    &mut files,
                    &render_options(v, &[]),
                );
                black_box(r.map(|o| o.rgb8.len()).unwrap_or(0));
            }
        })
    });
    group.bench_function("the f64 reference alone", |b| {
        b.iter(|| {
            let mut files = Files::new();
            let id = files.add("demo.rib", text.clone());
            let scene = parse_scene(id, &text).expect("parses");
            black_box(
                pfman_ref::render(&scene, &shaders)
                    .map(|i| i.width)
                    .unwrap_or(0),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, sweeps);
criterion_main!(benches);
