//! What a crowded shader folder costs a render: a 64×64 matte sphere under a
//! distant light, its shaders found in a folder holding nothing else, and the
//! same scene beside a generated ~49,000-line shader file it does not use. The
//! shader folder is read from disk each time, as `pfman simulate` does, and the
//! render includes the search for duplicate definitions. The goal
//! (`docs/performance.md`): the crowded render within 1.5× of the one alone,
//! since the big file is scanned for names, never parsed or checked.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::render;
use pfman_scene::parse_scene;
use pfman_sim::Preset;
use std::hint::black_box;

#[path = "../tests/common/crowd.rs"]
mod crowd;

const SCENE: &str = "\
Format 64 64 1
Projection \"perspective\" \"fov\" [30]
Translate 0 0 5
WorldBegin
  LightSource \"distantlight\" 1 \"intensity\" [1] \"from\" [1 1 -1] \"to\" [0 0 0]
  Surface \"matte\"
  Sphere 1 -1 1 360
WorldEnd
";

fn folder(name: &str, big: Option<&str>) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pfman-bench-reach-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    if let Some(text) = big {
        std::fs::write(dir.join("unrelated.pf"), text).expect("the big file is written");
    }
    dir
}

fn crowded(c: &mut Criterion) {
    let preset = Preset::by_name("pixelflow").expect("the pixelflow preset");
    let big = crowd::unrelated_shaders(49_000);
    eprintln!("unrelated file: {} lines", big.lines().count());
    let dirs = [
        ("alone", folder("alone", None)),
        ("crowded", folder("crowded", Some(&big))),
    ];
    let mut files = Files::new();
    let id = files.add("scene.rib", SCENE);
    let scene = parse_scene(id, SCENE).expect("the scene parses");
    let mut group = c.benchmark_group("matte 64x64");
    group.sample_size(20);
    for (name, dir) in &dirs {
        let shaders = ShaderSources::for_dirs(std::slice::from_ref(dir));
        let frame = render(&scene, &shaders, &preset, &mut files).expect("renders");
        eprintln!(
            "{name}: {} files searched, read: {:?}",
            frame.stats.files_indexed, frame.stats.files_read
        );
        group.bench_function(*name, |b| {
            b.iter(|| {
                let shaders = ShaderSources::for_dirs(std::slice::from_ref(dir));
                let mut files = Files::new();
                black_box(render(&scene, &shaders, &preset, &mut files).expect("renders"))
            })
        });
    }
    group.finish();
    for (_, dir) in &dirs {
        let _ = std::fs::remove_dir_all(dir);
    }
}

criterion_group!(benches, crowded);
criterion_main!(benches);
