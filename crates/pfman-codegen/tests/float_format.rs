//! `EmitOptions::float_format`: a `float` narrower than binary32. The host's
//! folding rounds to the same format as the pixels, so a uniform computation and
//! the same computation on varying values agree bit for bit; results are values
//! of the narrow format; the stream costs fewer cycles.

use pfman_codegen::value::round_float;
use pfman_codegen::{ContextLayout, EmitOptions, UniformArgs, compile_shader, find_function};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::{FloatFmt, Preset, Region, RunOptions, num};

/// Runs `src`'s surface `t` with `float_format` and px_rc_s = xs[pe]; returns
/// px_rc_ci[0] per PE and the run's cycles.
fn run(src: &str, fmt: FloatFmt, xs: &[f64]) -> (Vec<f64>, u64) {
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), src.into());
    let p = Program::new(&db, vec![f]);
    let i = find_function(&db, f, "t").expect("function t");
    let u = compile_shader(&db, p, f, i).expect("compiles");
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut opts = EmitOptions {
        float_format: fmt,
        ..EmitOptions::default()
    };
    let e = u
        .emit_with(&UniformArgs::new(), &layout, &preset, &mut opts)
        .expect("emit");
    pfman_sim::validate(&e.stream, &preset).expect("a valid stream");
    let mut r = Region::new(&preset, (0, 0));
    let s = layout.fields["px_rc_s"][0];
    for (pe, x) in xs.iter().enumerate() {
        r.write(pe, s, num::f64_to_float(*x, FloatFmt::SINGLE));
    }
    let rep = pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    let ci = layout.fields["px_rc_ci"][0];
    let out = (0..xs.len())
        .map(|pe| num::to_f64(r.read(pe, ci), ci.fmt))
        .collect();
    (out, rep.cycles)
}

const EXPRS: &[&str] = &[
    "(x * 0.3 + 0.1) / (x + 1.7)",
    "sqrt(x * x + 2.0) - x",
    "x * x * x - 3.0 * x",
    "sin(x) * cos(x * 0.5)",
    "pow(x * 0.25 + 0.5, 2.5)",
    "exp(-x) + log(x + 3.0)",
    "length(normalize(v)) + v[1]",
    "mod(x * 7.3, 1.1)",
    "atan(x, 0.7) + floor(x * 3.3)",
];

/// A vector of `x` for the vector built-ins.
const VEC: &str = "float v[3]; v[0] = x; v[1] = 1.0 - x; v[2] = 0.5;";

const XS: &[f64] = &[-1.37, -0.5, 0.0, 0.1, 0.3333, 0.9, 1.5, 2.75];

const FORMATS: &[FloatFmt] = &[
    FloatFmt::new(8, 16),
    FloatFmt::new(8, 10),
    FloatFmt::new(5, 10),
    FloatFmt::new(6, 7),
];

#[test]
fn uniform_and_varying_agree_bit_for_bit_in_narrow_formats() {
    for &fmt in FORMATS {
        for expr in EXPRS {
            let varying = format!(
                "surface t(float px_rc_s, float px_rc_ci[3]) {{ float x = px_rc_s; {VEC} px_rc_ci[0] = {expr}; }}"
            );
            let (v, _) = run(&varying, fmt, XS);
            for (pe, &x) in XS.iter().enumerate() {
                // the same value, known on the host: folded there
                let uniform = format!(
                    "surface t(float px_rc_s, float px_rc_ci[3]) {{ uniform float x = {x:?}; {VEC} px_rc_ci[0] = {expr}; }}"
                );
                let (u, _) = run(&uniform, fmt, &[0.0]);
                let (a, b) = (u[0], v[pe]);
                assert!(
                    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                    "{fmt}: {expr} at x = {x}: uniform {a:e}, varying {b:e}"
                );
                // the result went through the narrow format
                assert!(
                    a.is_nan() || round_float(a, fmt) == a,
                    "{fmt}: {expr} at x = {x}: {a:e} is not a value of the format"
                );
            }
        }
    }
}

#[test]
fn a_narrow_float_rounds_where_binary32_does_not_and_costs_fewer_cycles() {
    // arithmetic enough that its savings outweigh the conversions of the
    // binary32 context fields it reads and writes (px_rc_s in, px_rc_ci in
    // and out)
    let src = "surface t(float px_rc_s, float px_rc_ci[3]) { float x = px_rc_s; float y = x; \
               uniform float i; for (i = 0; i < 12; i += 1) { y = (y * 0.3 + x) / (y * y + 1.7); } \
               px_rc_ci[0] = y; }";
    let (single, c32) = run(src, FloatFmt::SINGLE, XS);
    let mut last = c32;
    for fmt in [
        FloatFmt::new(8, 16),
        FloatFmt::new(8, 10),
        FloatFmt::new(8, 4),
    ] {
        let (narrow, c) = run(src, fmt, XS);
        assert!(c < last, "{fmt}: {c} cycles, the wider format {last}");
        last = c;
        // the error is what the format's precision allows: a few units of its
        // last place (at |y| ≥ 1/4: the values here), not more, and not zero
        // everywhere
        let ulp =
            |v: f64| 2f64.powi(v.abs().max(0.25).log2().floor() as i32 - fmt.frac_bits as i32);
        let mut differs = false;
        for (a, b) in narrow.iter().zip(&single) {
            assert!((a - b).abs() <= 8.0 * ulp(*b), "{fmt}: {a} vs {b}");
            differs |= a != b;
        }
        assert!(differs, "{fmt}: every value equals binary32's");
    }
}

#[test]
fn round_float_is_the_simulators_rounding() {
    for &fmt in FORMATS {
        for i in 0..2000 {
            let v = ((i as f64) * 0.618_033_988_7).sin() * 10f64.powi(i % 13 - 8);
            let sim = num::to_f64(num::f64_to_float(v, fmt), pfman_sim::Format::Float(fmt));
            assert_eq!(round_float(v, fmt).to_bits(), sim.to_bits(), "{fmt} {v:e}");
        }
        let big = 1e30;
        let sim = num::to_f64(num::f64_to_float(big, fmt), pfman_sim::Format::Float(fmt));
        assert_eq!(round_float(big, fmt), sim, "{fmt}: overflow");
    }
}
