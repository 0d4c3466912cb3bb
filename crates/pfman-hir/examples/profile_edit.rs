//! Times the phases of a one-character edit in a generated 20k-line file (a
//! development aid behind the criterion benchmark).
use std::time::Instant;

use pfman_hir::{Database, Program, SourceFile, check};
use salsa::Setter;

fn main() {
    let mut s = String::from("typedef float Vec[3];\nuniform float K = 2;\n");
    for i in 0..2000 {
        s.push_str(&format!(
            "varying float f{i}(varying float x, Vec v) {{\n    float y = x * K;\n    float i;\n    for (i = 0; i < 4; i++) {{\n        if (y > i)\n            y = y - max(v * v, 1);\n    }}\n    return y + {i};\n}}\n\n"
        ));
    }
    let median = |mut v: Vec<std::time::Duration>| {
        v.sort();
        v[v.len() / 2]
    };
    let edited = s.replacen("return y + 1000;", "return y + 1001;", 1);
    let (mut parse_t, mut scratch_t, mut edit_t, mut items_t) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let log = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut db = Database::with_log(log.clone());
    let f = SourceFile::new(&db, "mid.pf".into(), s.clone());
    let p = Program::new(&db, vec![f]);
    let _ = check(&db, p);
    for round in 0..7 {
        let t = Instant::now();
        let parse = pfman_syntax::parse(&s);
        parse_t.push(t.elapsed());
        assert!(parse.errors().is_empty());
        let t = Instant::now();
        let (tree, map) = pfman_hir::lower::lower_items(&parse.tree());
        items_t.push(t.elapsed());
        assert_eq!(tree.items.len(), map.items.len());
        let fresh = Database::new();
        let g = SourceFile::new(&fresh, "mid.pf".into(), s.clone());
        let q = Program::new(&fresh, vec![g]);
        let t = Instant::now();
        let n: usize = check(&fresh, q).iter().map(|(_, d)| d.len()).sum();
        scratch_t.push(t.elapsed());
        assert_eq!(n, 0);
        if let Ok(mut l) = log.lock() {
            l.clear();
        }
        f.set_text(&mut db).to(if round % 2 == 0 {
            edited.clone()
        } else {
            s.clone()
        });
        let t = Instant::now();
        let n: usize = check(&db, p).iter().map(|(_, d)| d.len()).sum();
        edit_t.push(t.elapsed());
        assert_eq!(n, 0);
    }
    println!(
        "medians of 7, side by side: parse alone {:?}, item lowering alone {:?}, check from scratch {:?}, recheck after a one-character edit {:?}",
        median(parse_t),
        median(items_t),
        median(scratch_t),
        median(edit_t)
    );
    if let Ok(l) = log.lock() {
        let mut counts = std::collections::BTreeMap::new();
        for e in l.iter() {
            *counts
                .entry(e.split('(').next().unwrap_or("").to_string())
                .or_insert(0) += 1;
        }
        println!("executed by the last recheck: {counts:?}");
    }
}
