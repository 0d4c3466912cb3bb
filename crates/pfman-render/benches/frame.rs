//! Frame time of the pipeline on the host: the built-in demo scene
//! (`fixtures/scenes/demo.rib`: three spheres and a ground polygon, matte,
//! plastic and metal, ambient, distant, point and spot lights, 2×2 samples) at
//! 128×128 and at its own 512×512. Each run also prints the simulated PixelFlow
//! frame time of the same render, so the host/simulated ratio comes from one run.

use criterion::{Criterion, criterion_group, criterion_main};
use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::render;
use pfman_scene::parse_scene;
use pfman_sim::Preset;
use std::hint::black_box;

const DEMO: &str = include_str!("../../../fixtures/scenes/demo.rib");

fn scene_at(size: u32) -> (pfman_scene::Scene, Files) {
    let text = DEMO.replace("Format 512 512 1", &format!("Format {size} {size} 1"));
    let mut files = Files::new();
    let id = files.add("demo.rib", text.clone());
    let scene = parse_scene(id, &text).expect("the demo scene parses");
    (scene, files)
}

fn frames(c: &mut Criterion) {
    let preset = Preset::by_name("pixelflow").expect("the pixelflow preset");
    let shaders = ShaderSources::standard();
    let mut group = c.benchmark_group("demo frame");
    group.sample_size(10);
    for size in [128u32, 512] {
        let (scene, mut files) = scene_at(size);
        let frame = render(&scene, &shaders, &preset, &mut files).expect("the demo renders");
        eprintln!(
            "demo {size}x{size}: simulated frame time {:.6} s at {} Hz; {} instructions",
            frame.stats.simulated_seconds, preset.clock_hz, frame.stats.instructions
        );
        group.bench_function(format!("{size}x{size}"), |b| {
            b.iter(|| black_box(render(&scene, &shaders, &preset, &mut files).expect("renders")))
        });
    }
    group.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
