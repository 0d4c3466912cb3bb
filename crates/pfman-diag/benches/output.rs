//! What writing diagnostics costs as their number grows (issue 17): JSON for
//! 10k/20k/40k diagnostics on one line of multi-byte characters (each position is
//! two binary searches, so the time per diagnostic stays flat; the old walk over
//! the line's characters made it grow with the count), and the terminal rendering
//! of one diagnostic on a 128 KB line (clipped: it costs what it shows).
//!
//! `cargo bench -p pfman-diag --bench output -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use pfman_diag::{Diagnostic, Files, Span, render_human, to_json};

/// A file of one line of `n` `é`s separated by spaces, and a diagnostic on each.
fn line_of_errors(n: usize) -> (Files, Vec<Diagnostic>) {
    let text = vec!["é"; n].join(" ");
    let mut files = Files::new();
    let id = files.add("e.rib", text.as_str());
    let diags = text
        .char_indices()
        .filter(|(_, c)| *c == 'é')
        .map(|(i, _)| {
            Diagnostic::error("E0701", "unexpected character").at(Span::new(id, i..i + 2))
        })
        .collect();
    (files, diags)
}

fn json(c: &mut Criterion) {
    let mut g = c.benchmark_group("json_on_one_line");
    for n in [10_000, 20_000, 40_000] {
        let (files, diags) = line_of_errors(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &diags, |b, diags| {
            b.iter(|| {
                for d in diags {
                    black_box(to_json(&files, d).to_string());
                }
            })
        });
    }
    g.finish();
}

fn human(c: &mut Criterion) {
    let (files, diags) = line_of_errors(64_000);
    let d = &diags[diags.len() / 2];
    c.bench_function("human_on_a_128k_line", |b| {
        b.iter(|| black_box(render_human(&files, d, false)))
    });
}

criterion_group!(benches, json, human);
criterion_main!(benches);
