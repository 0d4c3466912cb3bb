//! Parse throughput on a generated 100k-line file of shader-like code: surface
//! and light shaders, helpers with loops and fixed-point arithmetic, Einstein
//! products, typedefs and prototypes, comments.
//!
//! `cargo bench -p pfman-syntax --bench parse -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn unit(i: usize) -> String {
    format!(
        r#"// ---- unit {i} ----
typedef float Color{i}[3];
float helper{i}(float x, float y);
extern "C" float host{i}(float a);

/* Blinn-style specular term, written out. */
float helper{i}(float x, float y) {{
    float acc = 0, k;
    for (k = 0; k < 4; k++) {{
        acc += (x * k + y) / (k + 1);
        if (acc > 10 && !(x < 0)) acc = acc - 1; else acc = acc * 0.5;
    }}
    do acc = acc / 2; until (acc < 1e-3);
    return acc > 0 ? acc : -acc;
}}

surface plastic{i}(float Ka = 1, float Kd = .5, float Ks = .5, float roughness = .1,
                   float specularcolor[3] = {{1, 1, 1}},
                   float px_rc_n[3], float px_rc_i[3], float px_rc_cs[3],
                   float px_rc_os[3], float px_rc_ci[3], float px_rc_oi[3]) {{
    float Nf[3] = faceforward(normalize(px_rc_n), px_rc_i);
    float V[3] = -normalize(px_rc_i);
    fixed<16, 15> w = (fixed<16, 15>) (Kd * 0.25);
    float amb[3] = ambient(), dif[3] = diffuse(Nf), spe[3] = specular(Nf, V, roughness);
    px_rc_oi = px_rc_os;
    px_rc_ci[$1] = px_rc_os[$1] * (px_rc_cs[$1] * (Ka * amb[$1] + Kd * dif[$1])
                 + specularcolor[$1] * Ks * spe[$1]);
    w = w ^ w | w & w << 1;
}}

light spotlight{i}(float intensity = 1, float lightcolor[3] = {{1, 1, 1}},
                   float from[3] = {{0, 0, 0}}, float to[3] = {{0, 0, 1}},
                   float coneangle = 0.5, float px_rc_l[3], float px_rc_cl[3]) {{
    uniform float A[3] = (to - from) / length(to - from);
    illuminate (from, A, coneangle) {{
        float d = px_rc_l * px_rc_l;
        px_rc_cl[$1] = intensity * lightcolor[$1] / d;
    }}
}}
"#
    )
}

/// Whole units until the file has at least `lines` lines.
fn generate(lines: usize) -> String {
    let mut text = String::new();
    let mut count = 0;
    let mut i = 0;
    while count < lines {
        let u = unit(i);
        count += u.lines().count();
        text.push_str(&u);
        i += 1;
    }
    text
}

fn bench(c: &mut Criterion) {
    let text = generate(100_000);
    let lines = text.lines().count();
    let parse = pfman_syntax::parse(&text);
    assert!(
        parse.errors().is_empty(),
        "generated code must be valid: {:?}",
        &parse.errors()[..parse.errors().len().min(3)]
    );
    eprintln!("input: {lines} lines, {} bytes", text.len());
    let mut group = c.benchmark_group("parse");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("100k_lines", |b| {
        b.iter(|| pfman_syntax::parse(black_box(&text)))
    });
    group.finish();
    let mut group = c.benchmark_group("lex");
    group.sample_size(10);
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("100k_lines", |b| {
        b.iter(|| pfman_syntax::lexer::tokenize(black_box(&text)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
