//! Full check of a generated 50k-line program, and a one-character edit inside one
//! function of a 20k-line file rechecked incrementally versus from scratch.

use criterion::{Criterion, criterion_group, criterion_main};
use pfman_hir::{Database, Program, SourceFile, check};
use salsa::Setter;

/// A program of `n` functions, 10 lines each.
fn program(n: usize) -> String {
    let mut s = String::from("typedef float Vec[3];\nuniform float K = 2;\n");
    for i in 0..n {
        s.push_str(&format!(
            "varying float f{i}(varying float x, Vec v) {{\n    float y = x * K;\n    float i;\n    for (i = 0; i < 4; i++) {{\n        if (y > i)\n            y = y - max(v * v, 1);\n    }}\n    return y + {i};\n}}\n\n"
        ));
    }
    s
}

fn count_errors(db: &Database, p: Program) -> usize {
    check(db, p).iter().map(|(_, ds)| ds.len()).sum()
}

fn bench(c: &mut Criterion) {
    let big = program(5000);
    assert!(big.lines().count() >= 50_000);
    let mut g = c.benchmark_group("check");
    g.sample_size(10);
    g.bench_function("full check, 50k lines", |b| {
        b.iter(|| {
            let db = Database::new();
            let f = SourceFile::new(&db, "big.pf".into(), big.clone());
            let p = Program::new(&db, vec![f]);
            assert_eq!(count_errors(&db, p), 0);
        })
    });
    let mid = program(2000);
    assert!(mid.lines().count() >= 20_000);
    g.bench_function("from scratch, 20k lines", |b| {
        b.iter(|| {
            let db = Database::new();
            let f = SourceFile::new(&db, "mid.pf".into(), mid.clone());
            let p = Program::new(&db, vec![f]);
            assert_eq!(count_errors(&db, p), 0);
        })
    });
    // one character inside function f1000: `+ 1000;` ↔ `+ 1001;`
    let edited = mid.replacen("return y + 1000;", "return y + 1001;", 1);
    assert_ne!(edited, mid);
    let mut db = Database::new();
    let f = SourceFile::new(&db, "mid.pf".into(), mid.clone());
    let p = Program::new(&db, vec![f]);
    assert_eq!(count_errors(&db, p), 0);
    let mut flip = false;
    g.bench_function("one-character edit, 20k lines", |b| {
        b.iter(|| {
            flip = !flip;
            let text = if flip { edited.clone() } else { mid.clone() };
            f.set_text(&mut db).to(text);
            assert_eq!(count_errors(&db, p), 0);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
