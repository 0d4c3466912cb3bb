//! Parsing speed: the demo scene, and a large generated one (a 200×200-point
//! mesh with per-point colors and 2,000 spheres in attribute blocks).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pfman_diag::FileId;
use pfman_scene::parse_scene;
use std::hint::black_box;

fn large_scene() -> String {
    let n = 200;
    let mut s = String::from(
        "Format 512 512 1\nProjection \"perspective\" \"fov\" [45]\nTranslate 0 0 10\nWorldBegin\n",
    );
    s.push_str(
        "LightSource \"distantlight\" 1 \"from\" [0 1 -1] \"to\" [0 0 0]\nSurface \"matte\"\n",
    );
    let (mut nverts, mut verts, mut p, mut cs) =
        (String::new(), String::new(), String::new(), String::new());
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            let a = j * n + i;
            nverts.push_str("4 ");
            verts.push_str(&format!("{} {} {} {} ", a, a + 1, a + n + 1, a + n));
        }
    }
    for j in 0..n {
        for i in 0..n {
            p.push_str(&format!("{} {} 0 ", i as f64 * 0.05, j as f64 * 0.05));
            cs.push_str(&format!(
                "{} {} 0.5 ",
                i as f64 / n as f64,
                j as f64 / n as f64
            ));
        }
    }
    s.push_str(&format!(
        "PointsPolygons [{nverts}] [{verts}] \"P\" [{p}] \"Cs\" [{cs}]\n"
    ));
    for k in 0..2000 {
        s.push_str(&format!(
            "AttributeBegin\n  Translate {} {} 1\n  Color [1 0.5 0.25]\n  Surface \"plastic\" \"Ks\" [0.5]\n  Sphere 0.1 -0.1 0.1 360\nAttributeEnd\n",
            k % 50,
            k / 50
        ));
    }
    s.push_str("WorldEnd\n");
    s
}

fn bench(c: &mut Criterion) {
    let demo = include_str!("../../../fixtures/scenes/demo.rib");
    let large = large_scene();
    assert!(parse_scene(FileId(0), &large).is_ok());
    let mut g = c.benchmark_group("parse_scene");
    g.throughput(Throughput::Bytes(demo.len() as u64));
    g.bench_function("demo", |b| {
        b.iter(|| parse_scene(FileId(0), black_box(demo)))
    });
    g.throughput(Throughput::Bytes(large.len() as u64));
    g.bench_function("large", |b| {
        b.iter(|| parse_scene(FileId(0), black_box(&large)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
