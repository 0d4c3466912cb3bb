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
    let t = Instant::now();
    let parse = pfman_syntax::parse(&s);
    println!(
        "parse alone: {:?} ({} errors)",
        t.elapsed(),
        parse.errors().len()
    );
    let log = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let mut db = Database::with_log(log.clone());
    let f = SourceFile::new(&db, "mid.pf".into(), s.clone());
    let p = Program::new(&db, vec![f]);
    let t = Instant::now();
    let n: usize = check(&db, p).iter().map(|(_, d)| d.len()).sum();
    println!("first check: {:?} ({n} diagnostics)", t.elapsed());
    let edited = s.replacen("return y + 1000;", "return y + 1001;", 1);
    if let Ok(mut l) = log.lock() {
        l.clear();
    }
    f.set_text(&mut db).to(edited);
    let t = Instant::now();
    let n: usize = check(&db, p).iter().map(|(_, d)| d.len()).sum();
    println!("recheck after edit: {:?} ({n} diagnostics)", t.elapsed());
    if let Ok(l) = log.lock() {
        let mut counts = std::collections::BTreeMap::new();
        for e in l.iter() {
            *counts
                .entry(e.split('(').next().unwrap_or("").to_string())
                .or_insert(0) += 1;
        }
        println!("executed: {counts:?}");
    }
}
