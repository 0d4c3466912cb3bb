//! Execution tests: emitted streams run on pfman-sim, per-pixel results compared
//! with values computed in f64 here.

use pfman_codegen::{
    CompiledUnit, ContextLayout, EmitOptions, Lights, UniformArgs, compile_shader, find_function,
};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::{Field, FloatFmt, Preset, Region, RunOptions, num};

fn unit(db: &Database, src: &str, name: &str) -> CompiledUnit {
    let f = SourceFile::new(db, "t.pf".into(), src.into());
    let p = Program::new(db, vec![f]);
    let i = find_function(db, f, name).expect("function");
    match compile_shader(db, p, f, i) {
        Ok(u) => u,
        Err(ds) => panic!("{:?}", ds.iter().map(|d| &d.message).collect::<Vec<_>>()),
    }
}

/// The unit's stream with default parameters, the standard layout, pixelflow.
#[allow(clippy::result_large_err)] // tests look at the diagnostic
fn emit_default(
    u: &CompiledUnit,
) -> Result<pfman_codegen::Emitted, pfman_hir::checks::FileDiagnostic> {
    u.emit(
        &UniformArgs::new(),
        &ContextLayout::standard(),
        &Preset::pixelflow(),
    )
}

fn fval(r: &Region, pe: usize, f: Field) -> f64 {
    num::to_f64(r.read(pe, f), f.fmt)
}

/// Runs surface `name` with px_rc_s = xs[pe] (and px_rc_t = ys[pe]) and returns
/// px_rc_ci per PE.
fn run_s(src: &str, name: &str, xs: &[f64], ys: &[f64]) -> Vec<[f64; 3]> {
    let db = Database::new();
    let u = unit(&db, src, name);
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = u.emit(&UniformArgs::new(), &layout, &preset).expect("emit");
    let mut r = Region::new(&preset, (0, 0));
    let s = layout.fields["px_rc_s"][0];
    let t = layout.fields["px_rc_t"][0];
    for (pe, x) in xs.iter().enumerate() {
        r.write(pe, s, num::f64_to_float(*x, FloatFmt::SINGLE));
        let y = ys.get(pe).copied().unwrap_or(0.0);
        r.write(pe, t, num::f64_to_float(y, FloatFmt::SINGLE));
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    let ci = &layout.fields["px_rc_ci"];
    (0..xs.len())
        .map(|pe| {
            [
                fval(&r, pe, ci[0]),
                fval(&r, pe, ci[1]),
                fval(&r, pe, ci[2]),
            ]
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs()) || (a.is_nan() && b.is_nan())
}

fn check1(expr: &str, xs: &[f64], f: impl Fn(f64) -> f64, tol: f64) {
    let src = format!(
        "surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {{ float x = px_rc_s; px_rc_ci[0] = {expr}; }}"
    );
    let got = run_s(&src, "t", xs, &[]);
    for (x, g) in xs.iter().zip(got.iter()) {
        let want = f(f64::from(*x as f32));
        assert!(
            close(g[0], want, tol),
            "{expr} at x = {x}: got {}, want {want}",
            g[0]
        );
    }
    // the uniform (host) version agrees bit for bit
    for x in xs {
        let src = format!(
            "surface t(float px_rc_s, float px_rc_ci[3]) {{ uniform float x = {x:e}; px_rc_ci[0] = {expr}; }}"
        );
        let vary = run_s(
            &format!(
                "surface t(float px_rc_s, float px_rc_ci[3]) {{ float x = px_rc_s; px_rc_ci[0] = {expr}; }}"
            ),
            "t",
            &[*x],
            &[],
        );
        let uni = run_s(&src, "t", &[0.0], &[]);
        assert_eq!(
            uni[0][0].to_bits(),
            vary[0][0].to_bits(),
            "{expr} at {x}: uniform {} vs varying {}",
            uni[0][0],
            vary[0][0]
        );
    }
}

const XS: &[f64] = &[-3.5, -1.0, -0.25, 0.0, 0.3, 0.5, 1.0, 2.0, 7.25, 100.0];

#[test]
fn elementary_functions_match_f64() {
    check1(
        "sqrt(x)",
        XS,
        |x| if x < 0.0 { 0.0 } else { x.sqrt() },
        1e-6,
    );
    check1("abs(x)", XS, f64::abs, 0.0);
    check1("floor(x)", XS, f64::floor, 0.0);
    check1("ceil(x)", XS, f64::ceil, 0.0);
    check1(
        "sign(x)",
        XS,
        |x| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }
        },
        0.0,
    );
    check1(
        "exp(x)",
        &[-10.0, -1.0, 0.0, 0.5, 1.0, 10.0, 80.0],
        f64::exp,
        2e-6,
    );
    check1("log(x)", &[0.001, 0.5, 1.0, 2.0, 10.0, 1e6], f64::ln, 2e-6);
    check1("sin(x)", XS, f64::sin, 2e-6);
    check1("cos(x)", XS, f64::cos, 2e-6);
    check1("atan(x)", XS, f64::atan, 2e-6);
    check1(
        "asin(x)",
        &[-2.0, -1.0, -0.5, 0.0, 0.3, 1.0, 5.0],
        |x| x.clamp(-1.0, 1.0).asin(),
        2e-6,
    );
    check1(
        "acos(x)",
        &[-2.0, -1.0, -0.5, 0.0, 0.3, 1.0, 5.0],
        |x| x.clamp(-1.0, 1.0).acos(),
        2e-6,
    );
    check1("pow(x, 2.5)", &[0.0, 0.5, 1.0, 3.0], |x| x.powf(2.5), 1e-5);
    check1("mod(x, 2)", XS, |x| x - 2.0 * (x / 2.0).floor(), 1e-6);
    check1(
        "smoothstep(0, 1, x)",
        XS,
        |x| {
            let t = x.clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        },
        1e-6,
    );
    check1(
        "smoothstep(0.5, 0.5, x)",
        XS,
        |x| if x < 0.5 { 0.0 } else { 1.0 },
        0.0,
    );
    check1("step(0.5, x)", XS, |x| if x < 0.5 { 0.0 } else { 1.0 }, 0.0);
    check1("clamp(x, -1, 1)", XS, |x| x.clamp(-1.0, 1.0), 0.0);
    check1("mix(1, 3, x)", XS, |x| 1.0 * (1.0 - x) + 3.0 * x, 1e-6);
    check1("radians(x)", XS, f64::to_radians, 1e-6);
}

#[test]
fn edge_rules() {
    // pow(0, 0) = 1
    check1("pow(x, 0)", &[0.0, 2.0], |_| 1.0, 0.0);
    // normalize: zero stays zero; tiny and huge vectors come out unit length
    let src = "surface t(float px_rc_s, float px_rc_ci[3]) { float v[3] = {px_rc_s, 2 * px_rc_s, -2 * px_rc_s}; px_rc_ci = normalize(v); }";
    let got = run_s(src, "t", &[0.0, 1e-30, 1.0, 1e30], &[]);
    assert_eq!(got[0], [0.0, 0.0, 0.0]);
    for g in &got[1..] {
        let len = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        assert!(close(len, 1.0, 1e-6), "{g:?}");
        assert!(close(g[0], 1.0 / 3.0, 1e-6), "{g:?}");
    }
    // faceforward with I.N = 0 returns N
    let src = "surface t(float px_rc_s, float px_rc_ci[3]) { float n[3] = {0, 0, px_rc_s}; float i[3] = {1, 0, 0}; px_rc_ci = faceforward(n, i); }";
    assert_eq!(run_s(src, "t", &[1.0], &[])[0], [0.0, 0.0, 1.0]);
    // refract under total internal reflection is zero
    let src = "surface t(float px_rc_s, float px_rc_ci[3]) { float n[3] = {0, 0, 1}; float i[3] = {px_rc_s, 0, -0.1}; px_rc_ci = refract(normalize(i), n, 1.5); }";
    assert_eq!(run_s(src, "t", &[1.0], &[])[0], [0.0, 0.0, 0.0]);
}

#[test]
fn nested_varying_ifs_and_a_varying_break() {
    let src = "surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {
        float acc = 0;
        uniform float i;
        for (i = 0; i < 10; i += 1) {
            if (i >= px_rc_s) {
                if (px_rc_t > 0) { acc += 100; } else { acc += 1000; }
                break;
            }
            acc += 1;
        }
        px_rc_ci[0] = acc;
    }";
    let xs = [0.0, 3.0, 5.0, 20.0];
    let ys = [1.0, -1.0, 1.0, 1.0];
    let got = run_s(src, "t", &xs, &ys);
    for ((x, y), g) in xs.iter().zip(ys.iter()).zip(got.iter()) {
        let mut acc = 0.0;
        for i in 0..10 {
            if f64::from(i) >= *x {
                acc += if *y > 0.0 { 100.0 } else { 1000.0 };
                break;
            }
            acc += 1.0;
        }
        assert_eq!(g[0], acc, "x = {x}, y = {y}");
    }
}

#[test]
fn fixed_point_arithmetic_and_varying_indices() {
    let src = "surface t(float px_rc_s, float px_rc_ci[3]) {
        fixed<16,8> a = px_rc_s;
        fixed<16,8> b = a * a + 0.5;
        float m[3] = {10, 20, 30};
        px_rc_ci[0] = b;
        px_rc_ci[1] = m[px_rc_s];
        float v[3] = {1, 2, 3};
        px_rc_ci[2] = v * m;
    }";
    let xs = [0.0, 1.0, 1.5, 2.0, 7.0];
    let got = run_s(src, "t", &xs, &[]);
    for (x, g) in xs.iter().zip(got.iter()) {
        let a = (x * 256.0).round() / 256.0;
        let b = ((a * a + 0.5) * 256.0).round_ties_even() / 256.0;
        assert_eq!(g[0], b.min(32767.0 / 256.0 * 256.0), "x = {x}");
        let idx = (x.floor() as usize).min(2);
        assert_eq!(g[1], [10.0, 20.0, 30.0][idx]);
        assert_eq!(g[2], 140.0);
    }
}

#[test]
fn matte_under_a_distant_light_is_kd_cl_n_dot_l() {
    let db = Database::new();
    let matte = unit(
        &db,
        include_str!("../../../fixtures/shaders/matte.pf"),
        "matte",
    );
    let dist = unit(
        &db,
        include_str!("../../../fixtures/shaders/distantlight.pf"),
        "distantlight",
    );
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut largs = UniformArgs::new();
    largs.insert("from".into(), vec![0.0, 0.0, 0.0]);
    largs.insert("to".into(), vec![0.0, 0.0, 1.0]);
    let mut opts = EmitOptions {
        lights: Lights {
            lights: vec![(&dist, largs)],
        },
        ..EmitOptions::default()
    };
    let mut args = UniformArgs::new();
    args.insert("Kd".into(), vec![0.8]);
    args.insert("Ka".into(), vec![0.0]);
    let e = matte
        .emit_with(&args, &layout, &preset, &mut opts)
        .expect("emit");
    assert_eq!(e.stats.light_runs, 1, "one pass over one light");
    // the light's own code is marked, not the surface's work inside the pass:
    // no marked instruction writes the surface's result
    let marked: usize = e.stats.light_code.iter().map(|r| r.1).sum();
    assert!(marked > 0 && marked < e.stream.instrs.len(), "{marked}");
    let ci = &layout.fields["px_rc_ci"];
    for &(first, n) in &e.stats.light_code {
        for i in &e.stream.instrs[first..first + n] {
            assert!(
                i.dest().is_none_or(|d| ci.iter().all(|c| !c.overlaps(d))),
                "light code writes px_rc_ci: {i:?}"
            );
        }
    }
    let alone = matte
        .emit(&args, &layout, &preset)
        .expect("emit without lights");
    assert!(alone.stats.light_code.is_empty());
    let mut r = Region::new(&preset, (0, 0));
    let normals = [[0.0, 0.0, -1.0], [0.0, 0.6, -0.8], [1.0, 0.0, 0.0]];
    let put = |r: &mut Region, pe: usize, name: &str, v: [f64; 3]| {
        for (k, f) in layout.fields[name].iter().enumerate() {
            r.write(pe, *f, num::f64_to_float(v[k], FloatFmt::SINGLE));
        }
    };
    for (pe, n) in normals.iter().enumerate() {
        put(&mut r, pe, "px_rc_n", *n);
        put(&mut r, pe, "px_rc_i", [0.0, 0.0, 1.0]);
        put(&mut r, pe, "px_rc_p", [0.0, 0.0, 5.0]);
        put(&mut r, pe, "px_rc_cs", [1.0, 0.5, 0.25]);
        put(&mut r, pe, "px_rc_os", [1.0, 1.0, 1.0]);
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    for (pe, n) in normals.iter().enumerate() {
        // L toward the light = −(to − from) = (0,0,−1); Nf faces the viewer
        let ndl = (-n[2]).max(0.0);
        for (k, cs) in [1.0, 0.5, 0.25].iter().enumerate() {
            let want = cs * 0.8 * ndl;
            let got = fval(&r, pe, layout.fields["px_rc_ci"][k]);
            assert!(
                close(got, want, 1e-6),
                "pe {pe} channel {k}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn the_standard_shaders_compile_and_emit() {
    let db = Database::new();
    for (file, name) in [
        ("constant", "constant"),
        ("matte", "matte"),
        ("plastic", "plastic"),
        ("metal", "metal"),
        ("ambientlight", "ambientlight"),
        ("distantlight", "distantlight"),
        ("pointlight", "pointlight"),
        ("spotlight", "spotlight"),
    ] {
        let src =
            std::fs::read_to_string(format!("../../fixtures/shaders/{file}.pf")).expect("read");
        let u = unit(&db, &src, name);
        let e = u
            .emit(
                &UniformArgs::new(),
                &ContextLayout::standard(),
                &Preset::pixelflow(),
            )
            .unwrap_or_else(|d| panic!("{name}: {}", d.message));
        pfman_sim::validate(&e.stream, &Preset::pixelflow()).expect("valid stream");
        assert!(!e.stream.instrs.is_empty(), "{name}");
    }
}

#[test]
fn out_of_memory_and_runaway_loops_are_diagnostics() {
    let db = Database::new();
    let u = unit(
        &db,
        include_str!("../../../fixtures/shaders/plastic.pf"),
        "plastic",
    );
    let d = u
        .emit(
            &UniformArgs::new(),
            &ContextLayout::standard(),
            &Preset::pxpl5(),
        )
        .expect_err("208 bits hold no G-buffer");
    assert_eq!(d.code, "E0601");
    assert!(d.message.contains("208"), "{}", d.message);
    assert!(
        d.notes.iter().any(|n| n.contains("context px_rc")),
        "{:?}",
        d.notes
    );

    let u = unit(
        &db,
        "surface t(float px_rc_ci[3]) { uniform float i = 0; while (1) { i += 1; } }",
        "t",
    );
    let d = emit_default(&u).expect_err("runaway");
    assert_eq!(d.code, "E0602");
    assert!(d.message.contains("while loop"), "{}", d.message);
}

#[test]
fn noise_is_deterministic_continuous_across_zero_and_in_range() {
    let src = "surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {
        float p[3] = {px_rc_s, px_rc_t, 0.5};
        px_rc_ci[0] = noise(px_rc_s);
        px_rc_ci[1] = noise(p);
    }";
    let xs = [
        -1e-4, 1e-4, 0.0, 0.25, 0.25, 3.7, 1e6, -1e9, 1e9, 12345.678, 2.99999, 3.00001, -0.0,
        -2.00001, -1.99999, 1e20, -3e38,
    ];
    let ys = [
        0.0, 0.0, 0.0, 0.5, 0.5, -2.0, 7.0, 1e9, -3.0, 0.1, 0.4, 0.4, 0.0, -5.5, -5.5, 2.0, -1e30,
    ];
    let got = run_s(src, "t", &xs, &ys);
    for g in &got {
        assert!(
            (0.0..1.0).contains(&g[0]) && (0.0..1.0).contains(&g[1]),
            "{g:?}"
        );
    }
    for (a, b) in [(0, 1), (0, 12), (10, 11), (13, 14)] {
        for c in 0..2 {
            assert!(
                (got[a][c] - got[b][c]).abs() < 1e-3,
                "continuous across 0 and cell faces: {:?} {:?}",
                got[a],
                got[b]
            );
        }
    }
    assert_eq!(got[3], got[4], "deterministic");
    // not constant
    assert!((got[3][0] - got[5][0]).abs() > 1e-6 || (got[3][1] - got[5][1]).abs() > 1e-6);
    let again = run_s(src, "t", &xs, &ys);
    assert_eq!(got, again);
    // uniform arguments fold on the host to the same bits
    for (pe, (x, y)) in xs.iter().zip(&ys).enumerate() {
        let uni = run_s(
            &format!(
                "surface t(float px_rc_s, float px_rc_ci[3]) {{
                    uniform float x = {x:e}; uniform float p[3] = {{x, {y:e}, 0.5}};
                    px_rc_ci[0] = noise(x); px_rc_ci[1] = noise(p); }}"
            ),
            "t",
            &[0.0],
            &[],
        )[0];
        assert_eq!(
            [uni[0].to_bits(), uni[1].to_bits()],
            [got[pe][0].to_bits(), got[pe][1].to_bits()],
            "noise at ({x}, {y})"
        );
    }
}

#[test]
fn noise_is_not_flat_at_large_and_negative_coordinates() {
    // issue 13: the sine hash made noise exactly 0 for |x| ≥ 1e8. Along a run of
    // lattice points (or of consecutive binary32 values, where they are farther
    // apart than 1) at every magnitude, the values spread over [0, 1)
    let mut xs = Vec::new();
    for base in [0.5f32, -7.5, 1e4, 1e8, -1e8, 1e9, 1e20, -1e30, 3e38] {
        let mut x = base;
        for _ in 0..16 {
            xs.push(f64::from(x));
            x = if x.abs() < 1e7 {
                x + 1.0
            } else {
                f32::from_bits(x.to_bits() + 1)
            };
        }
    }
    let got = run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) { float p[3] = {px_rc_s, -px_rc_s, 0.25}; px_rc_ci[0] = noise(px_rc_s); px_rc_ci[1] = noise(p); }",
        "t",
        &xs,
        &[],
    );
    for (run, chunk) in got.chunks(16).enumerate() {
        for c in 0..2 {
            let lo = chunk.iter().map(|g| g[c]).fold(1.0, f64::min);
            let hi = chunk.iter().map(|g| g[c]).fold(0.0, f64::max);
            assert!(
                hi - lo > 0.3 && lo >= 0.0 && hi < 1.0,
                "run from {}: channel {c} spans [{lo}, {hi}]",
                xs[run * 16]
            );
        }
    }
}

#[test]
fn plastic_runs_each_light_once_and_ambient_sums_ambient_lights() {
    let db = Database::new();
    let plastic = unit(
        &db,
        include_str!("../../../fixtures/shaders/plastic.pf"),
        "plastic",
    );
    let dist = unit(
        &db,
        include_str!("../../../fixtures/shaders/distantlight.pf"),
        "distantlight",
    );
    let point = unit(
        &db,
        include_str!("../../../fixtures/shaders/pointlight.pf"),
        "pointlight",
    );
    let amb = unit(
        &db,
        include_str!("../../../fixtures/shaders/ambientlight.pf"),
        "ambientlight",
    );
    assert!(amb.is_ambient_light() && !dist.is_ambient_light() && !point.is_ambient_light());
    let mut a1 = UniformArgs::new();
    a1.insert("intensity".into(), vec![0.25]);
    let mut a2 = UniformArgs::new();
    a2.insert("lightcolor".into(), vec![0.5, 0.25, 1.0]);
    let mut opts = EmitOptions {
        lights: Lights {
            lights: vec![
                (&dist, UniformArgs::new()),
                (&point, UniformArgs::new()),
                (&amb, a1),
                (&amb, a2),
            ],
        },
        ..EmitOptions::default()
    };
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut args = UniformArgs::new();
    args.insert("Kd".into(), vec![0.0]);
    args.insert("Ks".into(), vec![0.0]);
    let e = plastic
        .emit_with(&args, &layout, &preset, &mut opts)
        .expect("emit");
    // diffuse and specular share one pass: two non-ambient lights run once each,
    // the two ambient lights once each for ambient()
    assert_eq!(e.stats.light_runs, 4);
    let mut r = Region::new(&preset, (0, 0));
    for (name, v) in [
        ("px_rc_n", [0.0, 0.0, -1.0]),
        ("px_rc_i", [0.0, 0.0, 1.0]),
        ("px_rc_cs", [1.0, 1.0, 1.0]),
        ("px_rc_os", [1.0, 1.0, 1.0]),
        ("px_rc_p", [0.0, 0.0, 4.0]),
    ] {
        for (k, f) in layout.fields[name].iter().enumerate() {
            r.write(0, *f, num::f64_to_float(v[k], FloatFmt::SINGLE));
        }
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    // Ka = 1, Kd = Ks = 0: the ambient sum (0.25,0.25,0.25) + (0.5,0.25,1)
    let want = [0.75, 0.5, 1.25];
    for (k, w) in want.iter().enumerate() {
        let got = fval(&r, 0, layout.fields["px_rc_ci"][k]);
        assert!(close(got, *w, 1e-6), "{k}: {got}");
    }
}

#[test]
fn a_loop_left_only_by_varying_breaks_ends_when_no_pixel_remains() {
    let db = Database::new();
    let u = unit(
        &db,
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            float n = 0;
            while (1) { if (n >= px_rc_s) break; n += 1; }
            px_rc_ci[0] = n;
        }",
        "t",
    );
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut r = Region::new(&preset, (0, 0));
    let xs = [0.0, 2.0, 5.0];
    for pe in 0..r.pes() {
        let x = xs.get(pe).copied().unwrap_or(0.0);
        r.write(
            pe,
            layout.fields["px_rc_s"][0],
            num::f64_to_float(x, FloatFmt::SINGLE),
        );
    }
    let mut opts = EmitOptions {
        any: Box::new(pfman_codegen::SimAny { region: r.clone() }),
        ..EmitOptions::default()
    };
    let e = u
        .emit_with(&UniformArgs::new(), &layout, &preset, &mut opts)
        .expect("emit");
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    for (pe, x) in xs.iter().enumerate() {
        assert_eq!(fval(&r, pe, layout.fields["px_rc_ci"][0]), *x);
    }
    // with the default oracle the host cannot know: the loop runs to its limit,
    // and the error says why and what to do
    let d = u
        .emit(&UniformArgs::new(), &layout, &preset)
        .expect_err("no oracle");
    assert_eq!(d.code, "E0602");
    assert!(d.message.contains("only pixels leave it"), "{}", d.message);
    assert!(
        d.help
            .as_deref()
            .is_some_and(|h| h.contains("uniform bound")),
        "{:?}",
        d.help
    );
}

/// A 10-iteration loop that every pixel leaves in its second iteration: the run
/// skips iterations 3–10 (the report counts them), costs fewer cycles than the
/// same stream with its skips disabled, and leaves the same pixels.
#[test]
fn a_loop_every_pixel_leaves_early_skips_its_remaining_iterations() {
    let db = Database::new();
    let u = unit(
        &db,
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            float n = 0;
            uniform float i;
            for (i = 0; i < 10; i += 1) {
                if (n >= px_rc_s) break;
                n += px_rc_s;
            }
            px_rc_ci[0] = n;
        }",
        "t",
    );
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = u.emit(&UniformArgs::new(), &layout, &preset).expect("emit");
    let skips: Vec<u32> = e
        .stream
        .instrs
        .iter()
        .filter_map(|i| match i {
            pfman_sim::Instr::SkipNone { n } => Some(*n),
            _ => None,
        })
        .collect();
    // one before each of iterations 2..=10, each to the loop's end
    assert_eq!(skips.len(), 9);
    assert!(skips.windows(2).all(|w| w[0] > w[1]), "{skips:?}");
    let mut start = Region::new(&preset, (0, 0));
    let s = layout.fields["px_rc_s"][0];
    let xs: Vec<f64> = (0..start.pes()).map(|pe| 0.5 + (pe % 7) as f64).collect();
    for (pe, x) in xs.iter().enumerate() {
        start.write(pe, s, num::f64_to_float(*x, FloatFmt::SINGLE));
    }
    let never = pfman_sim::Stream::new(
        e.stream
            .instrs
            .iter()
            .map(|i| match i {
                pfman_sim::Instr::SkipNone { .. } => pfman_sim::Instr::SkipNone { n: 0 },
                i => i.clone(),
            })
            .collect(),
    );
    let mut with = start.clone();
    let rw = pfman_sim::run(&e.stream, &mut with, &RunOptions::default()).expect("run");
    let mut without = start.clone();
    let ro = pfman_sim::run(&never, &mut without, &RunOptions::default()).expect("run");
    // iteration 2 runs (its skip goes on), every pixel breaks there: the skip
    // before iteration 3 jumps to the end
    assert_eq!(rw.skips.len(), 1);
    assert_eq!(rw.skipped as u32, skips[1]);
    assert!(rw.cycles < ro.cycles, "{} vs {}", rw.cycles, ro.cycles);
    assert_eq!(rw.cycles + rw.skipped_cycles, ro.cycles);
    let ci = layout.fields["px_rc_ci"][0];
    for (pe, x) in xs.iter().enumerate() {
        // n = s after the first iteration, then the break
        assert_eq!(fval(&with, pe, ci), *x, "pe {pe}");
        assert_eq!(with.read(pe, ci), without.read(pe, ci), "pe {pe}");
    }
}

#[test]
fn printf_lowers_to_print() {
    let db = Database::new();
    let u = unit(
        &db,
        "surface t(float px_rc_s, float px_rc_ci[3]) { uniform float k = 2; printf(\"s=%f k=%f\\n\", px_rc_s, k); px_rc_ci[0] = 1; }",
        "t",
    );
    let e = u
        .emit(
            &UniformArgs::new(),
            &ContextLayout::standard(),
            &Preset::pixelflow(),
        )
        .expect("emit");
    let p = e
        .stream
        .instrs
        .iter()
        .find_map(|i| match i {
            pfman_sim::Instr::Print { text, fields } => Some((text.clone(), fields.clone())),
            _ => None,
        })
        .expect("a print");
    assert!(p.0.contains("k=2"), "{}", p.0);
    assert_eq!(p.1.len(), 1);
    let mut r = Region::new(&Preset::pixelflow(), (0, 0));
    r.write(
        3,
        ContextLayout::standard().fields["px_rc_s"][0],
        num::f64_to_float(0.5, FloatFmt::SINGLE),
    );
    let rep = pfman_sim::run(&e.stream, &mut r, &RunOptions { debug_pe: Some(3) }).expect("run");
    assert!(
        rep.trace.iter().any(|t| t.contains("=0.5")),
        "{:?}",
        rep.trace
    );
}

#[test]
fn context_fields_declared_fixed_are_converted_in_and_out() {
    let src = "surface t(fixed<16,8> px_rc_s, fixed<12,8> px_rc_ci[3]) {
        px_rc_ci[0] = px_rc_s * 2;
        px_rc_ci[1] = 100;
    }";
    let got = run_s(src, "t", &[0.5, 1.25, -3.0, 3.1], &[]);
    for (g, x) in got.iter().zip([0.5f64, 1.25, -3.0, 3.1]) {
        let xs = (x * 256.0).round_ties_even() / 256.0;
        assert_eq!(g[0], xs * 2.0, "{x}");
        // 100 saturates at the largest s.fixed<12,8>: (2^12 - 1) / 256
        assert_eq!(g[1], 4095.0 / 256.0);
    }
}

#[test]
fn illuminance_runs_its_body_per_light_within_its_cone() {
    let db = Database::new();
    let surf = unit(
        &db,
        "surface t(float px_rc_p[3], float px_rc_n[3], float px_rc_l[3], float px_rc_cl[3], float px_rc_ci[3]) {
            float c[3] = {0, 0, 0};
            illuminance(px_rc_p, px_rc_n, PI / 2) { c = c + px_rc_cl; }
            px_rc_ci = c;
        }",
        "t",
    );
    let dist = unit(
        &db,
        include_str!("../../../fixtures/shaders/distantlight.pf"),
        "distantlight",
    );
    let mut front = UniformArgs::new();
    front.insert("intensity".into(), vec![0.25]);
    let mut back = UniformArgs::new();
    back.insert("intensity".into(), vec![0.5]);
    back.insert("to".into(), vec![0.0, 0.0, -1.0]);
    let mut opts = EmitOptions {
        lights: Lights {
            lights: vec![(&dist, front), (&dist, back)],
        },
        ..EmitOptions::default()
    };
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = surf
        .emit_with(&UniformArgs::new(), &layout, &preset, &mut opts)
        .expect("emit");
    assert_eq!(e.stats.light_runs, 2);
    let mut r = Region::new(&preset, (0, 0));
    for (k, f) in layout.fields["px_rc_n"].iter().enumerate() {
        r.write(
            0,
            *f,
            num::f64_to_float([0.0, 0.0, -1.0][k], FloatFmt::SINGLE),
        );
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    let got: Vec<f64> = layout.fields["px_rc_ci"]
        .iter()
        .map(|f| fval(&r, 0, *f))
        .collect();
    assert_eq!(got, vec![0.25, 0.25, 0.25]);
}

#[test]
fn varying_return_continue_recursion_cross_and_indexed_stores() {
    let src = "
        varying float pick(varying float x) {
            if (x < 0)
                return -1;
            if (x > 10)
                return 10;
            return x * 2;
        }
        float fact(float n) {
            if (n <= 1)
                return 1;
            return n * fact(n - 1);
        }
        surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {
            float odd = 0;
            uniform float i;
            for (i = 0; i < 6; i += 1) {
                if (i >= px_rc_t)
                    continue;
                odd += i;
            }
            float a[3] = {1, 0, 0};
            float b[3] = {0, px_rc_s, 0};
            float c[3] = a ^ b;
            float m[3] = {0, 0, 0};
            m[px_rc_t] = 7;
            px_rc_ci[0] = pick(px_rc_s) + fact(5);
            px_rc_ci[1] = odd + c[2];
            px_rc_ci[2] = m[0] + 10 * m[1] + 100 * m[2];
        }";
    let xs = [-3.0, 0.5, 4.0, 12.0];
    let ys = [0.0, 1.0, 2.0, 9.0];
    let got = run_s(src, "t", &xs, &ys);
    for ((x, y), g) in xs.iter().zip(ys.iter()).zip(got.iter()) {
        let pick = if *x < 0.0 {
            -1.0
        } else if *x > 10.0 {
            10.0
        } else {
            x * 2.0
        };
        assert_eq!(g[0], pick + 120.0, "x = {x}");
        let odd: f64 = (0..6).map(f64::from).filter(|i| i < y).sum();
        assert_eq!(g[1], odd + x, "y = {y}: cross product z = a.x * b.y");
        let k = (y.floor() as usize).min(2);
        assert_eq!(g[2], 7.0 * [1.0, 10.0, 100.0][k], "y = {y}");
    }
}

#[test]
fn runaway_recursion_names_the_function() {
    let db = Database::new();
    let u = unit(
        &db,
        "float down(float n) { return down(n - 1); }
         surface t(float px_rc_ci[3]) { px_rc_ci[0] = down(3); }",
        "t",
    );
    let d = emit_default(&u).expect_err("runaway");
    assert_eq!(d.code, "E0602");
    assert!(d.message.contains("`down`"), "{}", d.message);
}

#[test]
fn check_memory_reports_every_shader_that_does_not_fit() {
    let db = Database::new();
    let f = SourceFile::new(
        &db,
        "m.pf".into(),
        include_str!("../../../fixtures/shaders/matte.pf").into(),
    );
    let g = SourceFile::new(
        &db,
        "c.pf".into(),
        include_str!("../../../fixtures/shaders/constant.pf").into(),
    );
    let p = Program::new(&db, vec![f, g]);
    let big = pfman_codegen::check_memory(&db, p, &Preset::pxpl5());
    let names: Vec<String> = big.iter().map(|d| d.message.clone()).collect();
    assert_eq!(big.len(), 2, "{names:?}");
    assert!(big.iter().all(|d| d.code == "E0601"));
    assert!(pfman_codegen::check_memory(&db, p, &Preset::pixelflow()).is_empty());
}

#[test]
fn einstein_sums_dot_products_traces_and_componentwise_products() {
    let src = "surface t(float px_rc_s, float px_rc_ci[3]) {
        float a[3] = {px_rc_s, 2, 3};
        float b[3] = {4, 5, px_rc_s};
        float m[2][2] = {{px_rc_s, 7}, {8, 10}};
        float d = a[$1] * b[$1];
        float tr = m[$1][$1];
        float c[3];
        c[$1] = a[$1] * b[$1];
        px_rc_ci[0] = d;
        px_rc_ci[1] = tr + 1;
        px_rc_ci[2] = c[0] + c[1] + c[2] + a[$1] * b[$1];
    }";
    let xs = [0.0, 1.5, -2.0];
    let got = run_s(src, "t", &xs, &[]);
    for (x, g) in xs.iter().zip(got.iter()) {
        let d = x * 4.0 + 10.0 + 3.0 * x;
        assert_eq!(g[0], d, "dot at {x}");
        assert_eq!(g[1], x + 10.0 + 1.0, "trace at {x}");
        assert_eq!(g[2], 2.0 * d, "componentwise at {x}");
    }
}

#[test]
fn the_inverse_of_a_varying_matrix_is_computed_per_pixel() {
    // [[4x, 2], [2, 2]]: x = 1: det 4, inverse [[1/2, −1/2], [−1/2, 1]];
    // x = 0: [[0, 2], [2, 2]] needs a row exchange, det −4, inverse
    // [[−1/2, 1/2], [1/2, 0]]; x = 1/2: singular, the zero matrix (by hand)
    let got = run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            float m[2][2] = {{4 * px_rc_s, 2}, {2, 2}};
            float i[2][2] = 1 / m;
            px_rc_ci = {i[0][0], i[0][1], i[1][1]};
        }",
        "t",
        &[1.0, 0.0, 0.5],
        &[],
    );
    let want = [[0.5, -0.5, 1.0], [-0.5, 0.5, 0.0], [0.0, 0.0, 0.0]];
    for (g, w) in got.iter().zip(want) {
        for (a, b) in g.iter().zip(w) {
            assert!(close(*a, b, 1e-6), "{got:?} vs {want:?}");
        }
    }
    // 3×3 with two exchanges, 4×4, and b / m = b * (1 / m): [[0, 4, 0], [2, 0, 0],
    // [1, 0, 1]] has inverse [[0, 1/2, 0], [1/4, 0, 0], [0, −1/2, 1]];
    // [[0, 0, 0, 2], [0, 1, 0, 0], [0, 0, 4, 0], [1, 0, 0, 0]] has inverse
    // [[0, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1/4, 0], [1/2, 0, 0, 0]];
    // {1, 2} / [[4, 7], [2, 6]] = {1, 2} · [[0.6, −0.7], [−0.2, 0.4]] = {0.2, 0.1}
    let got = run_s(
        "surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {
            float z = px_rc_s;
            float one = 1 + px_rc_s;
            float m3[3][3] = {{z, 4, 0}, {2, 0, 0}, {1, 0, 1}};
            float m4[4][4] = {{z, 0, 0, 2 * one}, {0, one, 0, 0}, {0, 0, 4, 0}, {1, 0, 0, z}};
            float m2[2][2] = {{4 * one, 7}, {2, 6}};
            float i3[3][3] = 1 / m3;
            float i4[4][4] = 1 / m4;
            float v[2] = {1, 2} / m2;
            if (px_rc_t < 0.5) {
                px_rc_ci = {i3[0][1], i3[1][0], i3[2][1]};
            } else if (px_rc_t < 1.5) {
                px_rc_ci = {i4[0][3], i4[2][2], i4[3][0]};
            } else {
                px_rc_ci = {v[0], v[1], 0};
            }
        }",
        "t",
        &[0.0, 0.0, 0.0],
        &[0.0, 1.0, 2.0],
    );
    let want = [[0.5, 0.25, -0.5], [1.0, 0.25, 0.5], [0.2, 0.1, 0.0]];
    for (g, w) in got.iter().zip(want) {
        for (a, b) in g.iter().zip(w) {
            assert!(close(*a, b, 1e-6), "{got:?} vs {want:?}");
        }
    }
    // a uniform matrix folds on the host to the same bits
    let uni = run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            uniform float m[2][2] = {{0, 2}, {2, 2}};
            float i[2][2] = 1 / m;
            px_rc_ci = {i[0][0], i[0][1], i[1][1]};
        }",
        "t",
        &[0.0],
        &[],
    );
    let vary = run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            float m[2][2] = {{px_rc_s, 2}, {2, 2}};
            float i[2][2] = 1 / m;
            px_rc_ci = {i[0][0], i[0][1], i[1][1]};
        }",
        "t",
        &[0.0],
        &[],
    );
    assert_eq!(uni[0].map(f64::to_bits), vary[0].map(f64::to_bits));
}

#[test]
fn shifts_by_a_varying_amount() {
    // signed fixed<8,0> holds 9 bits: 100 << 2 = 400 wraps to 400 − 512 = −112;
    // −5 >> 1 = −3 (arithmetic); a negative amount shifts by 0; an amount past the
    // width gives 0 (shl) and −1 for a negative value (shr); a fractional amount
    // is floored (1.75 → 1). All by hand.
    let src = "surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {
        fixed<8,0> a = px_rc_s;
        fixed<8,0> n = px_rc_t;
        fixed<8,2> q = px_rc_t;
        px_rc_ci = {a << n, a >> n, a << q};
    }";
    let a = [3.0, -5.0, 100.0, 7.0, -7.0, 6.0];
    let n = [2.0, 1.0, 2.0, -1.0, 20.0, 1.75];
    let got = run_s(src, "t", &a, &n);
    // the third column shifts by the floored fixed<8,2> amount
    let want = [
        [12.0, 0.0, 12.0],
        [-10.0, -3.0, -10.0],
        [-112.0, 25.0, -112.0],
        [7.0, 7.0, 7.0],
        [0.0, -1.0, 0.0],
        // n = 1.75 rounds to 2 in fixed<8,0>, floors to 1 in fixed<8,2>
        [24.0, 1.0, 12.0],
    ];
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(*g, w, "pixel {i}: a = {}, n = {}", a[i], n[i]);
    }
}

#[test]
fn the_wedge_product_of_two_vectors() {
    // u = (s, 1), v = (2, s): (u ∧ v)[0][1] = s·s − 1·2, [1][0] its negative, the
    // diagonal 0. s = 3: 7; 4-vectors (s, 1, 0, 0) ∧ (2, s, 1, 1): [0][1] = s² − 2,
    // [0][2] = s·1 − 0·2 = s, [3][1] = 0·s − 1·1 = −1 (by hand)
    let got = run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            float u[2] = {px_rc_s, 1};
            float v[2] = {2, px_rc_s};
            float w[2][2] = u ^ v;
            px_rc_ci = {w[0][1], w[1][0], w[1][1]};
        }",
        "t",
        &[3.0],
        &[],
    );
    assert_eq!(got, [[7.0, -7.0, 0.0]]);
    let got = run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            fixed<8,4> u[4] = {px_rc_s, 1, 0, 0};
            fixed<8,4> v[4] = {2, px_rc_s, 1, 1};
            px_rc_ci = {(u ^ v)[0][1], (u ^ v)[0][2], (u ^ v)[3][1]};
        }",
        "t",
        &[3.0],
        &[],
    );
    assert_eq!(got, [[7.0, 3.0, -1.0]]);
}

#[test]
fn arrays_compare_equal_when_every_element_does() {
    // (s, 2, 3) against (s, t, 3): equal only where t = 2
    let got = run_s(
        "surface t(float px_rc_s, float px_rc_t, float px_rc_ci[3]) {
            float a[3] = {px_rc_s, 2, 3};
            float b[3] = {px_rc_s, px_rc_t, 3};
            px_rc_ci = {a == b, a != b, {1, 2} == {1, 2}};
        }",
        "t",
        &[0.5, 0.5],
        &[2.0, 5.0],
    );
    assert_eq!(got, [[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]]);
}

#[test]
fn a_fixed_exponent_beyond_the_machine_is_e0603() {
    let db = Database::new();
    let u = unit(
        &db,
        "surface t(float px_rc_s, float px_rc_ci[3]) { fixed<8,200> a = px_rc_s; px_rc_ci[0] = a * a; }",
        "t",
    );
    let d = emit_default(&u).expect_err("exponent 400 does not exist on the machine");
    assert_eq!(d.code, "E0603");
    assert!(d.message.contains("exponent 400"), "{}", d.message);
}

#[test]
fn a_branch_no_pixel_takes_is_skipped_with_the_same_result() {
    let db = Database::new();
    let src = include_str!("../../../fixtures/codegen/if_skip.pf");
    let u = unit(&db, src, "if_skip");
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = u.emit(&UniformArgs::new(), &layout, &preset).expect("emit");
    let skips: Vec<(usize, u32)> = e
        .stream
        .instrs
        .iter()
        .enumerate()
        .filter_map(|(k, i)| match i {
            pfman_sim::Instr::SkipNone { n } => Some((k, *n)),
            _ => None,
        })
        .collect();
    // one skip, over the big branch only
    assert_eq!(skips.len(), 1, "{skips:?}");
    let s = layout.fields["px_rc_s"][0];
    let ci = layout.fields["px_rc_ci"][0];
    for (xs_of, taken) in [(0.2f64, false), (0.9, true)] {
        let mut r = Region::new(&preset, (0, 0));
        // every pixel on one side, except the mixed case's first pixel
        for pe in 0..r.pes() {
            let x = if taken && pe > 0 { 0.1 } else { xs_of };
            r.write(pe, s, num::f64_to_float(x, FloatFmt::SINGLE));
        }
        let rep = pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
        if taken {
            // one pixel takes the branch: nothing is skipped, and it is shaded
            assert_eq!(rep.skipped, 0);
            assert!(close(fval(&r, 0, ci), 0.9f64.powf(2.2), 1e-5));
            assert_eq!(fval(&r, 1, ci), 0.0);
        } else {
            // no pixel does: the branch is skipped, every pixel takes the else
            assert_eq!(rep.skipped as u32, skips[0].1);
            assert!(rep.skipped_cycles > 0);
            assert!((0..r.pes()).all(|pe| fval(&r, pe, ci) == 0.0));
        }
    }
}

#[test]
fn a_varying_local_without_an_initializer_is_zero_even_after_a_skip() {
    // the uninitialized local's field could land on a flag saved inside the
    // skipped branch: it is zeroed, so the stream is valid and reads 0
    let src = "surface u(float px_rc_s, float px_rc_ci[3]) {
        if (px_rc_s > 0.5) {
            float a = pow(px_rc_s, 2.2);
            if (a > 0.7) { a = a * 2; }
            px_rc_ci = {a, a, a};
        }
        varying fixed<7,0> z;
        if (z) px_rc_ci[1] = 1;
    }";
    for x in [0.2, 0.9] {
        let out = run_s(src, "u", &[x; 64], &[]);
        for c in &out {
            let a = if x > 0.5 {
                let p = x.powf(2.2);
                if p > 0.7 { 2.0 * p } else { p }
            } else {
                0.0
            };
            assert!(close(c[0], a, 1e-5), "{x}: {c:?}");
            // z is 0: the second `if` never sets the green channel
            assert!(close(c[1], a, 1e-5), "{x}: {c:?}");
        }
    }
}

/// Runs `fixtures/codegen/NAME.pf` (function `NAME`, the stream its filetest
/// snapshots) with one pixel per input, each input naming context fields and
/// their elements, and returns px_rc_ci per pixel.
fn run_filetest(name: &str, inputs: &[Vec<(&str, Vec<f64>)>]) -> Vec<[f64; 3]> {
    let path = format!(
        "{}/../../fixtures/codegen/{name}.pf",
        env!("CARGO_MANIFEST_DIR")
    );
    let src = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let db = Database::new();
    let u = unit(&db, &src, name);
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = emit_default(&u).unwrap_or_else(|d| panic!("{name}: {}", d.message));
    let mut r = Region::new(&preset, (0, 0));
    for (pe, fields) in inputs.iter().enumerate() {
        for (field, xs) in fields {
            for (f, x) in layout.fields[*field].iter().zip(xs) {
                r.write(pe, *f, num::f64_to_float(*x, FloatFmt::SINGLE));
            }
        }
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    let ci = &layout.fields["px_rc_ci"];
    (0..inputs.len())
        .map(|pe| [0, 1, 2].map(|k| fval(&r, pe, ci[k])))
        .collect()
}

/// One pixel per `(s, t)`: px_rc_s and px_rc_t.
fn st(pairs: &[(f64, f64)]) -> Vec<Vec<(&'static str, Vec<f64>)>> {
    pairs
        .iter()
        .map(|&(s, t)| vec![("px_rc_s", vec![s]), ("px_rc_t", vec![t])])
        .collect()
}

/// Binary32, as the machine computes.
fn f32of(x: f64) -> f32 {
    x as f32
}

/// The filetests (`tests/filetests.rs`) only detect that a stream changed; this
/// checks what each filetest's stream computes, on the simulator, against values
/// worked out here. Every `fixtures/codegen/*.pf` must have a case.
#[test]
fn every_filetest_stream_computes_its_values() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/codegen");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .expect("fixtures/codegen")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "pf"))
        .filter_map(|p| p.file_stem().and_then(|s| s.to_str()).map(String::from))
        .collect();
    names.sort();
    assert!(names.len() >= 13, "the filetests are missing: {names:?}");
    let mut missing = Vec::new();
    for name in &names {
        match name.as_str() {
            "array_equal" => filetest_array_equal(),
            "einstein" => filetest_einstein(),
            "fixed_add" => filetest_fixed_add(),
            "if_else" => filetest_if_else(),
            "if_skip" => filetest_if_skip(),
            "inverse" => filetest_inverse(),
            "loop_continue" => filetest_loop_continue(),
            "nested_break" => filetest_nested_break(),
            "uniform_loop" => filetest_uniform_loop(),
            "varying_break" => filetest_varying_break(),
            "varying_return" => filetest_varying_return(),
            "varying_shift" => filetest_varying_shift(),
            "wedge" => filetest_wedge(),
            other => missing.push(other.to_string()),
        }
    }
    assert!(
        missing.is_empty(),
        "fixtures/codegen files without an execution case here: {missing:?}"
    );
}

/// Checks channel `k` of every pixel against `want(pixel index)`.
fn expect_channel(name: &str, got: &[[f64; 3]], k: usize, want: impl Fn(usize) -> f64, tol: f64) {
    for (i, g) in got.iter().enumerate() {
        let w = want(i);
        assert!(
            close(g[k], w, tol),
            "{name}, pixel {i}, channel {k}: got {}, want {w}",
            g[k]
        );
    }
}

fn filetest_array_equal() {
    // a = (s, 2, 3), b = (s, t, t): equal only where t is both 2 and 3, never
    let pairs = [(0.5, 2.0), (0.5, 3.0), (-1.0, 7.0)];
    let got = run_filetest("array_equal", &st(&pairs));
    let eq = |i: usize| {
        let (s, t) = pairs[i];
        let a = [s, 2.0, 3.0];
        let b = [s, t, t];
        if a == b { 1.0 } else { 0.0 }
    };
    expect_channel("array_equal", &got, 0, eq, 0.0);
    expect_channel("array_equal", &got, 1, |i| 1.0 - eq(i), 0.0);
}

fn filetest_einstein() {
    // ci[k] = cs[k] · os[k], one binary32 product per element
    let inputs = [
        ([0.5, 2.0, -3.0], [4.0, 0.25, 1.5]),
        ([1.1, 2.2, 3.3], [0.7, -0.3, 10.0]),
    ];
    let got = run_filetest(
        "einstein",
        &inputs
            .iter()
            .map(|(cs, os)| vec![("px_rc_cs", cs.to_vec()), ("px_rc_os", os.to_vec())])
            .collect::<Vec<_>>(),
    );
    for k in 0..3 {
        expect_channel(
            "einstein",
            &got,
            k,
            |i| f64::from(f32of(inputs[i].0[k]) * f32of(inputs[i].1[k])),
            0.0,
        );
    }
}

fn filetest_fixed_add() {
    // values exact in fixed<8,4>: c = a + 3 exact in fixed<12,4>, c · a exact
    let xs = [0.5, 1.25, -2.0625, 3.0, 7.5];
    let got = run_filetest("fixed_add", &st(&xs.map(|s| (s, 0.0))));
    expect_channel("fixed_add", &got, 0, |i| (xs[i] + 3.0) * xs[i], 0.0);
}

fn filetest_if_else() {
    let xs = [-1.0, 0.5, 0.500_01, 2.0];
    let got = run_filetest("if_else", &st(&xs.map(|s| (s, 0.0))));
    expect_channel(
        "if_else",
        &got,
        0,
        |i| if f32of(xs[i]) > 0.5 { 1.0 } else { 2.0 },
        0.0,
    );
}

fn filetest_if_skip() {
    // the pixels mixed in one region: the skipped and shaded cases are
    // `a_branch_no_pixel_takes_is_skipped_with_the_same_result`
    let xs = [0.2, 0.5, 0.9, 3.0];
    let got = run_filetest("if_skip", &st(&xs.map(|s| (s, 0.0))));
    for k in 0..3 {
        expect_channel(
            "if_skip",
            &got,
            k,
            |i| if xs[i] > 0.5 { xs[i].powf(2.2) } else { 0.0 },
            1e-5,
        );
    }
}

fn filetest_inverse() {
    // m = [[s, 2], [t, 1]], det = s − 2t, m⁻¹ = [[1, −2], [−t, s]] / det; s = 0
    // needs the row exchange; det = 0 gives the zero matrix
    let pairs = [(1.0, 0.0), (0.0, 1.0), (3.0, 0.5), (2.0, 1.0)];
    let got = run_filetest("inverse", &st(&pairs));
    let inv = |i: usize| {
        let (s, t) = pairs[i];
        let det = s - 2.0 * t;
        if det == 0.0 {
            [0.0; 3]
        } else {
            [1.0 / det, -2.0 / det, (s - t) / det]
        }
    };
    for k in 0..3 {
        expect_channel("inverse", &got, k, |i| inv(i)[k], 1e-6);
    }
}

fn filetest_loop_continue() {
    // iteration i counts the pixels with s ≥ i (the others continue)
    let xs = [-1.0, 0.0, 0.5, 1.0, 2.0];
    let got = run_filetest("loop_continue", &st(&xs.map(|s| (s, 0.0))));
    expect_channel(
        "loop_continue",
        &got,
        0,
        |i| f64::from(u8::from(xs[i] >= 0.0) + u8::from(xs[i] >= 1.0)),
        0.0,
    );
}

/// `n` counted up from 0 while `n < s`, at most twice (the loops of
/// `varying_break` and of `nested_break`'s `steps`).
fn steps(s: f64) -> f64 {
    let mut n = 0.0;
    for _ in 0..2 {
        if n >= s {
            break;
        }
        n += 1.0;
    }
    n
}

fn filetest_nested_break() {
    // the outer loop adds steps(s) twice (its break at n ≥ 3 comes after both)
    let xs = [-1.0, 0.0, 0.5, 1.0, 1.5, 5.0];
    let got = run_filetest("nested_break", &st(&xs.map(|s| (s, 0.0))));
    expect_channel(
        "nested_break",
        &got,
        0,
        |i| {
            let mut n = 0.0;
            for _ in 0..2 {
                n += steps(xs[i]);
                if n >= 3.0 {
                    break;
                }
            }
            n
        },
        0.0,
    );
}

fn filetest_uniform_loop() {
    // acc = ((1·s) + 2·s) + 3·s in binary32, in the host's order
    let xs = [0.1, -2.5, 3.3];
    let got = run_filetest("uniform_loop", &st(&xs.map(|s| (s, 0.0))));
    expect_channel(
        "uniform_loop",
        &got,
        0,
        |i| {
            let s = f32of(xs[i]);
            let mut acc = 0.0f32;
            for k in 1..=3 {
                acc += k as f32 * s;
            }
            f64::from(acc)
        },
        0.0,
    );
}

fn filetest_varying_break() {
    let xs = [-1.0, 0.0, 0.5, 1.0, 1.5, 3.0];
    let got = run_filetest("varying_break", &st(&xs.map(|s| (s, 0.0))));
    expect_channel("varying_break", &got, 0, |i| steps(xs[i]), 0.0);
}

fn filetest_varying_return() {
    let xs = [-2.0, 0.0, 1.5, 3.25];
    let got = run_filetest("varying_return", &st(&xs.map(|s| (s, 0.0))));
    expect_channel(
        "varying_return",
        &got,
        0,
        |i| if xs[i] < 0.0 { 0.0 } else { 2.0 * xs[i] },
        0.0,
    );
}

fn filetest_varying_shift() {
    // a = s in fixed<8,0>, the amount t in fixed<8,2> floored; no value here
    // leaves the 9 bits, so << is a·2^k and >> is ⌊a / 2^k⌋
    let pairs = [
        (3.0, 2.0),
        (-5.0, 1.0),
        (6.0, 1.75),
        (7.0, 0.0),
        (-7.0, 0.5),
    ];
    let got = run_filetest("varying_shift", &st(&pairs));
    let k = |i: usize| 2f64.powf(pairs[i].1.floor());
    expect_channel("varying_shift", &got, 0, |i| pairs[i].0 * k(i), 0.0);
    expect_channel(
        "varying_shift",
        &got,
        1,
        |i| (pairs[i].0 / k(i)).floor(),
        0.0,
    );
}

fn filetest_wedge() {
    // u = (s, 1), v = (2, t): w[0][1] = s·t − 2 (binary32), w[1][0] = −w[0][1],
    // w[0][0] = 0
    let pairs = [(3.0, 3.0), (0.5, 4.0), (1.5, -2.0), (0.1, 0.3)];
    let got = run_filetest("wedge", &st(&pairs));
    let w01 = |i: usize| f64::from(f32of(pairs[i].0) * f32of(pairs[i].1) - 2.0);
    expect_channel("wedge", &got, 0, w01, 0.0);
    expect_channel("wedge", &got, 1, |i| -w01(i), 0.0);
    expect_channel("wedge", &got, 2, |_| 0.0, 0.0);
}

/// The diagonal of the inverse of diag(d) built per pixel (`px_rc_s` = 1 scales
/// it), by a uniform matrix and by a constant one; all three as bits.
fn diag_inverse_three_ways(d: [f64; 4]) -> [[f64; 3]; 3] {
    let entries = |f: &dyn Fn(usize) -> String| {
        (0..4)
            .map(|r| {
                let row: Vec<String> = (0..4)
                    .map(|c| if r == c { f(r) } else { "0".into() })
                    .collect();
                format!("{{{}}}", row.join(", "))
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let body = |decl: &str, m: String| {
        format!(
            "surface t(float px_rc_s, float px_rc_ci[3]) {{
                {decl} m[4][4] = {{{m}}};
                float i[4][4] = 1 / m;
                px_rc_ci = {{i[0][0], i[2][2], i[3][3]}};
            }}"
        )
    };
    let vary = body("float", entries(&|r| format!("{:e} * px_rc_s", d[r])));
    let uni = body("uniform float", entries(&|r| format!("{:e}", d[r])));
    let cons = format!(
        "uniform float M[4][4] = {{{}}};\n{}",
        entries(&|r| format!("{:e}", d[r])),
        "surface t(float px_rc_s, float px_rc_ci[3]) {
            float i[4][4] = 1 / M;
            px_rc_ci = {i[0][0], i[2][2], i[3][3]};
        }"
    );
    [
        run_s(&vary, "t", &[1.0], &[])[0],
        run_s(&uni, "t", &[1.0], &[])[0],
        run_s(&cons, "t", &[1.0], &[])[0],
    ]
}

#[test]
fn badly_scaled_matrices_invert_by_the_scale_invariant_rule() {
    // issue 13, defect 4: diag(1, 1, 1e-7, 1) and diag(2e5, 1, 1, 1) are well
    // conditioned; the old rule (pivot ≤ 1e-5 × largest entry) gave zero
    for d in [
        [1.0, 1.0, 1e-7, 1.0],
        [2e5, 1.0, 1.0, 1.0],
        [1.0, 1.0, 1e-30, 3.0],
    ] {
        let [vary, uni, cons] = diag_inverse_three_ways(d);
        let want = [0usize, 2, 3].map(|i| 1.0 / f64::from(d[i] as f32));
        for (g, w) in vary.iter().zip(want) {
            assert!(close(*g, w, 1e-6), "{d:?}: {vary:?} vs {want:?}");
        }
        // uniform and varying agree bit for bit; the constant folds in f64 and
        // rounds once, within an ulp
        assert_eq!(uni.map(f64::to_bits), vary.map(f64::to_bits), "{d:?}");
        for (g, w) in cons.iter().zip(want) {
            assert!(close(*g, w, 1e-7), "{d:?}: {cons:?} vs {want:?}");
        }
    }
    // scale(1, 1, 0) is singular: zero, varying and uniform
    let src = |decl: &str, z: &str| {
        format!(
            "surface t(float px_rc_s, float px_rc_ci[3]) {{
                {decl} m[3][3] = {{{{1, 0, 0}}, {{0, 1, 0}}, {{0, 0, {z}}}}};
                float i[3][3] = 1 / m;
                px_rc_ci = {{i[0][0], i[1][1], i[2][2]}};
            }}"
        )
    };
    assert_eq!(
        run_s(&src("float", "0 * px_rc_s"), "t", &[1.0], &[])[0],
        [0.0; 3]
    );
    assert_eq!(
        run_s(&src("uniform float", "0"), "t", &[1.0], &[])[0],
        [0.0; 3]
    );
    // near-singular by rows: [[1, 1], [1, 1 + e]] with e = 2^-18 inverts (its
    // equilibrated second pivot is about e), e = 2^-22 is singular
    let near = |e: f64| {
        run_s(
            &format!(
                "surface t(float px_rc_s, float px_rc_ci[3]) {{
                    float m[2][2] = {{{{px_rc_s, 1}}, {{1, 1 + {e:e} * px_rc_s}}}};
                    float i[2][2] = 1 / m;
                    px_rc_ci = {{i[0][0], i[0][1], i[1][1]}};
                }}"
            ),
            "t",
            &[1.0],
            &[],
        )[0]
    };
    let e = 2f64.powi(-18);
    let got = near(e);
    let want = [1.0 + 1.0 / e, -1.0 / e, 1.0 / e];
    for (g, w) in got.iter().zip(want) {
        assert!(close(*g, w, 1e-4), "{got:?} vs {want:?}");
    }
    assert_eq!(near(2f64.powi(-22)), [0.0; 3]);
}

/// The distance from `got` to `want` in units of the last place of the binary32
/// nearest `want`.
fn ulps(got: f64, want: f64) -> f64 {
    let w = want.abs().max(f64::from(f32::MIN_POSITIVE));
    let ulp = 2f64.powi(w.log2().floor() as i32 - 23);
    (got - want).abs() / ulp
}

/// sin and cos of `xs` (one per pixel), varying: [sin, cos] per x.
fn sin_cos_varying(xs: &[f64]) -> Vec<[f64; 2]> {
    run_s(
        "surface t(float px_rc_s, float px_rc_ci[3]) { float x = px_rc_s; px_rc_ci = {sin(x), cos(x), 0}; }",
        "t",
        xs,
        &[],
    )
    .iter()
    .map(|c| [c[0], c[1]])
    .collect()
}

#[test]
fn sin_and_cos_reduce_their_argument_properly() {
    // issue 13, defect 2: sin(1e9) was about −9688 and cos(0) 0.99999988; past
    // |x| = 102,943 the Cody-Waite reduction was only held to [−1, 1]
    let half_pi = f64::from(std::f32::consts::FRAC_PI_2);
    let max = f64::from(f32::MAX);
    let mut xs: Vec<f64> = vec![
        0.0, half_pi, -half_pi, 1e4, 1e9, 1e10, 1e20, -1e20, 3e38, 1e6, 65536.0, max, -max,
    ];
    // a spread over |x| ≤ 1e5, random huge arguments (every exponent from 2^16
    // to the largest), and the binary32 values next to multiples of π/2
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    while xs.len() < 60 {
        let r = next();
        let u = (r >> 11) as f64 / (1u64 << 53) as f64;
        let mag = 10f64.powf(-3.0 + 8.0 * u);
        xs.push(f64::from((if r & 1 == 0 { mag } else { -mag }) as f32));
    }
    while xs.len() < 160 {
        let r = next();
        let b = 0x4780_0000 + (r >> 20) as u32 % (0x7f80_0000 - 0x4780_0000);
        let x = f64::from(f32::from_bits(b));
        xs.push(if r & 1 == 0 { x } else { -x });
    }
    for m in [1.0, 7.0, 100.0, 6366.0, 63661.0, 1e7, 1e12] {
        let near = (m * std::f64::consts::FRAC_PI_2) as f32;
        xs.push(f64::from(near));
        xs.push(f64::from(f32::from_bits(near.to_bits() + 1)));
    }
    // the arguments the pixels hold
    let xs: Vec<f64> = xs.iter().map(|&x| f64::from(x as f32)).collect();
    let got = sin_cos_varying(&xs);
    let (mut worst_small, mut worst_large) = (0.0f64, 0.0f64);
    for (x, g) in xs.iter().zip(&got) {
        // f64's sin reduces its argument correctly at every magnitude
        for (v, want) in g.iter().zip([x.sin(), x.cos()]) {
            assert!((-1.0..=1.0).contains(v), "sin/cos({x}) = {v}");
            let e = ulps(*v, want);
            if x.abs() <= 1e5 {
                worst_small = worst_small.max(e);
            } else {
                worst_large = worst_large.max(e);
            }
            assert!(e <= 2.0, "sin/cos({x}) = {v}, want {want}: {e} ulp");
        }
    }
    eprintln!(
        "sin/cos worst error: {worst_small:.2} ulp for |x| ≤ 1e5, {worst_large:.2} ulp above"
    );
    assert_eq!(got[0], [0.0, 1.0], "sin and cos of 0");
    assert_eq!(got[1][0], 1.0, "sin of the binary32 nearest π/2");
    assert_eq!(got[2][0], -1.0);
    // the semantic model's constant folding takes the same steps
    for (x, g) in xs.iter().zip(&got) {
        let c = [pfman_hir::consteval::ConstVal::float(*x as f32)];
        let folded = ["sin", "cos"].map(|f| {
            pfman_hir::consteval::fold_call(f, &c)
                .ok()
                .and_then(|v| v.as_f32())
                .map(f32::to_bits)
        });
        assert_eq!(
            folded,
            [Some((g[0] as f32).to_bits()), Some((g[1] as f32).to_bits())],
            "folded sin/cos({x})"
        );
    }
    // the uniform (host-folded) results are the same bits, small and large
    for (x, g) in xs.iter().zip(&got).take(24) {
        let uni = run_s(
            &format!(
                "surface t(float px_rc_s, float px_rc_ci[3]) {{ uniform float x = {x:e}; px_rc_ci = {{sin(x), cos(x), 0}}; }}"
            ),
            "t",
            &[0.0],
            &[],
        )[0];
        assert_eq!(
            [uni[0].to_bits(), uni[1].to_bits()],
            [g[0].to_bits(), g[1].to_bits()],
            "{x}"
        );
    }
}

/// Instructions and cycles of one run of `body` (px_rc_s = `x` on every pixel),
/// and the stream's peak pixel memory in bits.
fn cost_of(body: &str, x: f64) -> (u64, u64, u32) {
    let db = Database::new();
    let src = format!("surface t(float px_rc_s, float px_rc_ci[3]) {{ {body} }}");
    let u = unit(&db, &src, "t");
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let e = u.emit(&UniformArgs::new(), &layout, &preset).expect("emit");
    let mut r = Region::new(&preset, (0, 0));
    let s = layout.fields["px_rc_s"][0];
    for pe in 0..r.pes() {
        r.write(pe, s, num::f64_to_float(x, FloatFmt::SINGLE));
    }
    let rep = pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    (rep.instructions, rep.cycles, e.stats.peak_bits as u32)
}

#[test]
fn what_the_careful_elementary_functions_cost() {
    // docs/builtins.md quotes these: one varying call beyond storing its argument
    let base = cost_of("px_rc_ci[0] = px_rc_s;", 0.5);
    for call in [
        "exp(px_rc_s)",
        "log(px_rc_s)",
        "pow(px_rc_s, 2.2)",
        "acos(px_rc_s)",
        "length({px_rc_s, 0.25, -2})",
        "normalize({px_rc_s, 0.25, -2})[0]",
        "smoothstep(0.2, 0.8, px_rc_s)",
        "mod(px_rc_s, 0.3)",
    ] {
        let c = cost_of(&format!("px_rc_ci[0] = {call};"), 0.5);
        eprintln!(
            "{call}: {} instructions, {} cycles, peak {} bits",
            c.0 - base.0,
            c.1 - base.1,
            c.2
        );
        assert!(c.1 > base.1 && c.1 - base.1 < 100_000, "{call}");
    }
}

#[test]
fn what_the_range_reduction_costs() {
    // docs/numerics.md quotes these figures: the cost of one varying sin, beyond
    // storing its argument, at a small and a large argument. The stream is the
    // same; its Payne-Hanek part (|x| ≥ 2^16) sits behind a `skip.none`, so a
    // region with no large argument skips it
    let base = cost_of("px_rc_ci[0] = px_rc_s;", 0.5);
    let mut cycles = Vec::new();
    for x in [0.5, 1e9] {
        let sin = cost_of("px_rc_ci[0] = sin(px_rc_s);", x);
        let cos = cost_of("px_rc_ci[0] = cos(px_rc_s);", x);
        let (ds, dc) = (sin.1 - base.1, cos.1 - base.1);
        eprintln!(
            "x = {x:e}: sin {} instructions, {ds} cycles, peak {} bits; cos {} instructions, {dc} cycles, peak {} bits",
            sin.0 - base.0,
            sin.2,
            cos.0 - base.0,
            cos.2
        );
        assert!(
            ds > 0 && dc > 0 && ds < 100_000 && dc < 100_000,
            "{ds} {dc}"
        );
        cycles.push(ds);
    }
    // the large path runs only where it is needed, and costs less than the
    // Cody-Waite reduction itself
    assert!(
        cycles[0] < cycles[1] && cycles[1] < 2 * cycles[0],
        "{cycles:?}"
    );
    assert_eq!(
        cost_of("px_rc_ci[0] = sin(px_rc_s);", 0.5),
        cost_of("px_rc_ci[0] = sin(px_rc_s);", 1e4)
    );
    // noise hashes its 8 lattice corners with integer steps
    let n = cost_of(
        "px_rc_ci[0] = noise({px_rc_s, 2 * px_rc_s, 0.5 + px_rc_s});",
        0.5,
    );
    eprintln!(
        "noise(p[3]): {} instructions, {} cycles, peak {} bits",
        n.0 - base.0,
        n.1 - base.1,
        n.2
    );
}

#[test]
fn what_the_careful_edges_cost() {
    // docs/numerics.md quotes these figures: one varying call beyond storing
    // its argument (exp over the whole binary32 range, the exact mod, acos and
    // asin without cancellation next to ±1, refract's k without it at grazing
    // incidence)
    let base = cost_of("px_rc_ci[0] = px_rc_s;", 0.5);
    let calls = [
        ("exp(x)", "px_rc_ci[0] = exp(px_rc_s);"),
        ("pow(x, 2.5)", "px_rc_ci[0] = pow(px_rc_s, 2.5);"),
        ("mod(x, 0.3)", "px_rc_ci[0] = mod(px_rc_s, 0.3);"),
        // what mod was (less its select for a zero b)
        (
            "x - 0.3 * floor(x / 0.3)",
            "px_rc_ci[0] = px_rc_s - 0.3 * floor(px_rc_s / 0.3);",
        ),
        ("asin(x)", "px_rc_ci[0] = asin(px_rc_s);"),
        ("acos(x)", "px_rc_ci[0] = acos(px_rc_s);"),
        (
            "refract(i, n, x)",
            "px_rc_ci = refract({0.6, -0.8, 0}, {0, 1, 0}, px_rc_s);",
        ),
    ];
    for (name, body) in calls {
        let (i, c, peak) = cost_of(body, 0.5);
        eprintln!(
            "{name}: {} instructions, {} cycles, peak {peak} bits",
            i - base.0,
            c - base.1
        );
        assert!(i > base.0 && c > base.1 && c - base.1 < 100_000, "{name}");
    }
}
