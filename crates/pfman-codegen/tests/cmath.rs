//! The C math functions (`atan2`, `fabs`, `fmod`, …; docs/builtins.md, "The C
//! math functions"): random arguments over each function's domain, through the
//! real code generator and the simulator, within the bound docs/builtins.md
//! states against f64; a uniform call and constant folding
//! (`pfman_hir::consteval`) give the varying call's bits; the documented edges
//! hold; `atan2` and `fmod` are `atan(y, x)` and `mod` step for step; a user's
//! `extern "C"` prototype names the same function.
//!
//! `PFMAN_PROPS_MEASURE=1` reports the worst errors without failing and
//! `PFMAN_PROPS_CASES=n` runs n batches per function (3 by default): the figures
//! docs/builtins.md quotes come from
//! `PFMAN_PROPS_MEASURE=1 PFMAN_PROPS_CASES=20 cargo test -p pfman-codegen --test cmath -- --nocapture`.

use std::cell::RefCell;
use std::collections::BTreeMap;

use pfman_codegen::{ContextLayout, Emitted, UniformArgs, compile_shader, find_function};
use pfman_hir::consteval::{ConstVal, fold_call};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::{Field, FloatFmt, Preset, Region, RunOptions, num};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

const BATCH: usize = 256;

fn cases() -> u32 {
    std::env::var("PFMAN_PROPS_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
}

fn measuring() -> bool {
    std::env::var_os("PFMAN_PROPS_MEASURE").is_some()
}

fn preset() -> Preset {
    let mut p = Preset::pixelflow();
    p.cols = 16;
    p.rows = 16;
    p
}

/// The stream of a surface over the context inputs with `prefix` before it.
fn emit_with(prefix: &str, body: &str) -> Emitted {
    let src = format!(
        "{prefix}surface t(float px_rc_p[3], float px_rc_n[3], float px_rc_i[3], float px_rc_ci[3]) {{\n{body}\n}}\n"
    );
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), src.clone());
    let p = Program::new(&db, vec![f]);
    let i = find_function(&db, f, "t").expect("surface t");
    let u = compile_shader(&db, p, f, i).unwrap_or_else(|ds| {
        panic!(
            "{src}: {:?}",
            ds.iter()
                .map(|d| format!("{} {}", d.code, d.message))
                .collect::<Vec<_>>()
        )
    });
    u.emit(&UniformArgs::new(), &ContextLayout::standard(), &preset())
        .unwrap_or_else(|d| panic!("{src}: {} {}", d.code, d.message))
}

fn emit(body: &str) -> Emitted {
    emit_with("", body)
}

fn inputs(layout: &ContextLayout) -> Vec<Field> {
    ["px_rc_p", "px_rc_n"]
        .iter()
        .flat_map(|n| layout.fields[*n].iter().copied())
        .collect()
}

/// Runs `e` with pixel `k` holding `args[k]` in px_rc_p[0], px_rc_p[1]; the
/// pixels' px_rc_ci[0].
fn run(e: &Emitted, args: &[Vec<f64>]) -> Vec<f64> {
    let layout = ContextLayout::standard();
    let preset = preset();
    let mut r = Region::new(&preset, (0, 0));
    let ins = inputs(&layout);
    for (pe, a) in args.iter().enumerate().take(r.pes()) {
        for (f, v) in ins.iter().zip(a) {
            r.write(pe, *f, num::f64_to_float(*v, FloatFmt::SINGLE));
        }
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    let ci = layout.fields["px_rc_ci"][0];
    (0..args.len())
        .map(|pe| num::to_f64(r.read(pe, ci), ci.fmt))
        .collect()
}

/// |got − want| in ulp of binary32 at `want` (its binade's, at least the
/// smallest normal's); 0 where both are the same infinity or NaN.
fn ulps(got: f64, want: f64) -> f64 {
    if got == want || (got.is_nan() && want.is_nan()) {
        return 0.0;
    }
    let w = want.abs().max(f64::from(f32::MIN_POSITIVE));
    let ulp = 2f64.powi(w.log2().floor() as i32 - 23);
    (got - want).abs() / ulp
}

fn mag(lo: f64, hi: f64, signed: bool) -> BoxedStrategy<f64> {
    let (l, h) = (lo.log2(), hi.log2());
    (0.0..1.0f64, any::<bool>(), 0..64u32)
        .prop_map(move |(u, neg, z)| {
            if z == 0 {
                return 0.0;
            }
            let m = f64::from((2f64.powf(l + (h - l) * u)).min(hi) as f32);
            if signed && neg { -m } else { m }
        })
        .boxed()
}

fn any_float() -> BoxedStrategy<f64> {
    any::<u32>()
        .prop_map(|b| f64::from(f32::from_bits(b & 0xff7f_ffff)))
        .boxed()
}

fn lin(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    (0.0..=1.0f64)
        .prop_map(move |u| f64::from((lo + (hi - lo) * u) as f32))
        .boxed()
}

/// The largest binary32.
const MAX: f64 = f32::MAX as f64;

/// One function under test: its name, arity, the f64 value it documents, its
/// bound in ulp, and its argument strategies.
struct Case {
    name: &'static str,
    arity: usize,
    want: fn(&[f64]) -> f64,
    bound: f64,
    dom: fn() -> Vec<BoxedStrategy<f64>>,
}

fn sgn(neg: bool, v: f64) -> f64 {
    if neg { -v } else { v }
}

/// The documented f64 results (docs/builtins.md, "The C math functions").
fn cases_list() -> Vec<Case> {
    let any2 = || vec![any_float(), any_float()];
    vec![
        Case {
            name: "fabs",
            arity: 1,
            want: |a| a[0].abs(),
            bound: 0.0,
            dom: any2,
        },
        Case {
            name: "fmin",
            arity: 2,
            want: |a| a[0].min(a[1]),
            bound: 0.0,
            dom: any2,
        },
        Case {
            name: "fmax",
            arity: 2,
            want: |a| a[0].max(a[1]),
            bound: 0.0,
            dom: any2,
        },
        Case {
            name: "copysign",
            arity: 2,
            want: |a| sgn(a[1] < 0.0, a[0].abs()),
            bound: 0.0,
            dom: any2,
        },
        Case {
            name: "round",
            arity: 1,
            want: |a| a[0].round(),
            bound: 0.0,
            dom: || vec![prop_oneof![lin(-100.0, 100.0), any_float()].boxed()],
        },
        Case {
            name: "trunc",
            arity: 1,
            want: |a| a[0].trunc(),
            bound: 0.0,
            dom: || vec![prop_oneof![lin(-100.0, 100.0), any_float()].boxed()],
        },
        // exact while |a/b| < 2^47: C's remainder, f64's % of the two binary32s
        Case {
            name: "fmod",
            arity: 2,
            want: |a| if a[1] == 0.0 { a[0] } else { a[0] % a[1] },
            bound: 0.0,
            dom: || vec![mag(1e-6, 1e6, true), mag(1e-6, 1e6, true)],
        },
        Case {
            name: "hypot",
            arity: 2,
            want: |a| a[0].hypot(a[1]),
            bound: 2.0,
            dom: any2,
        },
        Case {
            name: "exp2",
            arity: 1,
            want: |a| a[0].exp2().min((128.0 - 1.0 / 131_072.0f64).exp2()),
            bound: 2.0,
            dom: || vec![prop_oneof![lin(-151.0, 129.0), lin(-1.0, 1.0), any_float()].boxed()],
        },
        Case {
            name: "log2",
            arity: 1,
            want: |a| {
                if a[0] <= 0.0 {
                    f64::NEG_INFINITY
                } else {
                    a[0].log2()
                }
            },
            bound: 3.0,
            dom: || vec![prop_oneof![lin(0.5, 2.0), any_float()].boxed()],
        },
        Case {
            name: "log10",
            arity: 1,
            want: |a| {
                if a[0] <= 0.0 {
                    f64::NEG_INFINITY
                } else {
                    a[0].log10()
                }
            },
            bound: 3.0,
            dom: || vec![prop_oneof![lin(0.5, 2.0), any_float()].boxed()],
        },
        Case {
            name: "sinh",
            arity: 1,
            want: |a| a[0].sinh().clamp(-MAX, MAX),
            bound: 3.0,
            dom: || vec![prop_oneof![lin(-2.0, 2.0), lin(-95.0, 95.0), any_float()].boxed()],
        },
        Case {
            name: "cosh",
            arity: 1,
            want: |a| a[0].cosh().min(MAX),
            bound: 3.0,
            dom: || vec![prop_oneof![lin(-2.0, 2.0), lin(-95.0, 95.0), any_float()].boxed()],
        },
        Case {
            name: "tanh",
            arity: 1,
            want: |a| a[0].tanh(),
            bound: 4.0,
            dom: || vec![prop_oneof![lin(-2.0, 2.0), lin(-12.0, 12.0), any_float()].boxed()],
        },
        Case {
            name: "cbrt",
            arity: 1,
            want: |a| a[0].cbrt(),
            bound: 2.0,
            dom: || vec![any_float()],
        },
        // the sign of a zero y is not looked at; atan2(0, 0) = 0
        Case {
            name: "atan2",
            arity: 2,
            want: |a| {
                if a[0] == 0.0 && a[1] == 0.0 {
                    0.0
                } else {
                    (a[0] + 0.0).atan2(a[1])
                }
            },
            bound: 3.0,
            dom: any2,
        },
    ]
}

/// The worst error seen per function.
struct Worst(RefCell<BTreeMap<String, (f64, String)>>);

impl Worst {
    fn see(&self, label: &str, e: f64, at: &dyn Fn() -> String) {
        let mut m = self.0.borrow_mut();
        let w = m.entry(label.to_string()).or_insert((0.0, String::new()));
        if e > w.0 || e.is_nan() {
            *w = (e, at());
        }
    }
}

fn call_of(c: &Case) -> String {
    let args: Vec<&str> = ["a0", "a1"][..c.arity].to_vec();
    format!("{}({})", c.name, args.join(", "))
}

fn decls(c: &Case, ty: &str, uniform: Option<&[f64]>) -> String {
    (0..c.arity)
        .map(|i| match uniform {
            Some(u) => format!("    uniform {ty} a{i} = {:e};\n", u[i]),
            None => format!("    varying {ty} a{i} = px_rc_p[{i}];\n"),
        })
        .collect()
}

/// The bits constant folding gives `c` on `a` (`None`: it does not fold).
fn folded(c: &Case, a: &[f64]) -> Option<f64> {
    let args: Vec<ConstVal> = a.iter().map(|v| ConstVal::float(*v as f32)).collect();
    fold_call(c.name, &args).ok()?.as_f32().map(f64::from)
}

fn check(c: &Case, ty: &str, dom: Vec<BoxedStrategy<f64>>, worst: &Worst) {
    let label = format!("{} {ty}", c.name);
    let e = emit(&format!(
        "{}    px_rc_ci[0] = {};",
        decls(c, ty, None),
        call_of(c)
    ));
    let strat: Vec<BoxedStrategy<f64>> = (0..c.arity)
        .map(|i| dom.get(i).or(dom.last()).cloned().unwrap_or_else(any_float))
        .collect();
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&proptest::collection::vec(strat, BATCH), |batch| {
        let got = run(&e, &batch);
        for (a, g) in batch.iter().zip(&got) {
            let want = (c.want)(a);
            let err = if g.is_finite() || !want.is_finite() {
                ulps(*g, want)
            } else {
                f64::INFINITY
            };
            worst.see(&label, err, &|| format!("{a:?}: got {g}"));
            if (err > c.bound || err.is_nan()) && !measuring() {
                return Err(TestCaseError::fail(format!(
                    "{label} at {a:?}: got {g}, want {want}: {err} ulp > {}",
                    c.bound
                )));
            }
            // constant folding runs the same steps: the same bits
            if ty == "float"
                && let Some(f) = folded(c, a)
                && f.to_bits() != g.to_bits()
                && !(f.is_nan() && g.is_nan())
            {
                return Err(TestCaseError::fail(format!(
                    "{label} at {a:?}: folded {f} vs varying {g}"
                )));
            }
        }
        // a uniform call folds on the host to the same bits
        for (a, g) in batch.iter().zip(&got).take(1) {
            let u = run(
                &emit(&format!(
                    "{}    px_rc_ci[0] = {};",
                    decls(c, ty, Some(a)),
                    call_of(c)
                )),
                std::slice::from_ref(a),
            );
            if u[0].to_bits() != g.to_bits() && !(u[0].is_nan() && g.is_nan()) {
                return Err(TestCaseError::fail(format!(
                    "{label} at {a:?}: uniform {} vs varying {g}",
                    u[0]
                )));
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn c_math_functions_stay_within_their_bounds_and_fold_to_the_same_bits() {
    let worst = Worst(RefCell::new(BTreeMap::new()));
    for c in cases_list() {
        check(&c, "float", (c.dom)(), &worst);
    }
    // fixed arguments are converted to float first: the float bounds over the
    // formats' whole range (a few integer bits, signed; a pure fraction)
    let fixed = |lo: i64, hi: i64, exp: i32| {
        (lo..=hi)
            .prop_map(move |s| s as f64 * 2f64.powi(-exp))
            .boxed()
    };
    for (ty, lo, hi, exp) in [
        ("fixed<16,8>", -(1i64 << 16), (1i64 << 16) - 1, 8),
        ("unsigned fixed<16,16>", 0, (1i64 << 16) - 1, 16),
    ] {
        for c in cases_list() {
            // fmod's exact bound holds for every quotient of these formats
            check(&c, ty, vec![fixed(lo, hi, exp)], &worst);
        }
    }
    for (k, (v, at)) in worst.0.borrow().iter() {
        eprintln!("worst {k}: {v:.3} at {at}");
    }
}

/// One varying call of `call` on `args` (in px_rc_p[0], px_rc_p[1]).
fn at(call: &str, args: &[f64]) -> f64 {
    let d: String = (0..args.len())
        .map(|i| format!("    varying float a{i} = px_rc_p[{i}];\n"))
        .collect();
    run(
        &emit(&format!("{d}    px_rc_ci[0] = {call};")),
        &[args.to_vec()],
    )[0]
}

#[test]
fn the_documented_edges_hold_varying() {
    let f32v = |x: f64| f64::from(x as f32);
    // exact results
    assert_eq!(at("exp2(a0)", &[10.0]), 1024.0);
    assert_eq!(at("exp2(a0)", &[-149.0]), f64::from(f32::from_bits(1)));
    assert_eq!(at("exp2(a0)", &[-160.0]), 0.0);
    assert_eq!(at("log2(a0)", &[0.125]), -3.0);
    assert_eq!(at("log2(a0)", &[0.0]), f64::NEG_INFINITY);
    assert_eq!(at("log10(a0)", &[-2.0]), f64::NEG_INFINITY);
    assert_eq!(at("round(a0)", &[f32v(0.499_999_97)]), 0.0);
    assert_eq!(at("round(a0)", &[-2.5]), -3.0);
    assert_eq!(at("round(a0)", &[8_388_609.0]), 8_388_609.0);
    assert_eq!(at("trunc(a0)", &[-2.75]), -2.0);
    assert_eq!(at("copysign(a0, a1)", &[3.0, -0.0]), 3.0);
    assert_eq!(at("copysign(a0, a1)", &[3.0, -1e-30]), -3.0);
    assert_eq!(at("fmod(a0, a1)", &[-7.0, 3.0]), -1.0);
    assert_eq!(at("fmod(a0, a1)", &[7.0, -3.0]), 1.0);
    assert_eq!(at("fmod(a0, a1)", &[1e10, 3.0]), 1.0);
    assert_eq!(at("fmod(a0, a1)", &[7.25, 0.0]), 7.25);
    assert_eq!(at("hypot(a0, a1)", &[0.0, 0.0]), 0.0);
    assert_eq!(at("hypot(a0, a1)", &[3e30, 4e30]), f32v(5e30));
    assert_eq!(at("hypot(a0, a1)", &[3e-40, 4e-40]), f32v(5e-40));
    assert_eq!(at("hypot(a0, a1)", &[3e38, 3e38]), f64::INFINITY);
    assert_eq!(at("cbrt(a0)", &[-27.0]), -3.0);
    assert_eq!(at("cbrt(a0)", &[0.0]), 0.0);
    assert_eq!(at("cosh(a0)", &[0.0]), 1.0);
    assert_eq!(at("sinh(a0)", &[1e3]), MAX);
    assert_eq!(at("sinh(a0)", &[-1e3]), -MAX);
    assert_eq!(at("cosh(a0)", &[-1e3]), MAX);
    assert_eq!(at("tanh(a0)", &[-20.0]), -1.0);
    assert_eq!(at("atan2(a0, a1)", &[0.0, 0.0]), 0.0);
    assert_eq!(at("fmin(a0, a1)", &[-0.5, 2.0]), -0.5);
    // near the domain edges, against f64
    for (call, x, bound) in [
        ("exp2(a0)", 127.999_99, 2.0),
        ("exp2(a0)", -126.5, 2.0),
        ("exp2(a0)", -148.7, 2.0),
        ("log2(a0)", 1.4e-45, 3.0),
        ("log2(a0)", 3.4e38, 3.0),
        ("log2(a0)", 1.000_000_1, 3.0),
        ("log10(a0)", 0.999_999_9, 3.0),
        ("log10(a0)", 1e-40, 3.0),
        ("sinh(a0)", 1e-30, 3.0),
        ("sinh(a0)", 0.999_999_9, 3.0),
        ("sinh(a0)", 1.0, 3.0),
        ("sinh(a0)", 89.0, 3.0),
        ("cosh(a0)", 89.0, 3.0),
        ("cosh(a0)", 1e-3, 3.0),
        ("tanh(a0)", 1e-20, 4.0),
        ("tanh(a0)", 0.999_999_9, 4.0),
        ("tanh(a0)", 9.0, 4.0),
        ("cbrt(a0)", 1.4e-45, 2.0),
        ("cbrt(a0)", 3.4e38, 2.0),
        ("cbrt(a0)", -7.999_999, 2.0),
    ] {
        let x = f32v(x);
        let g = at(call, &[x]);
        let want = match call {
            "exp2(a0)" => x.exp2(),
            "log2(a0)" => x.log2(),
            "log10(a0)" => x.log10(),
            "sinh(a0)" => x.sinh(),
            "cosh(a0)" => x.cosh(),
            "tanh(a0)" => x.tanh(),
            _ => x.cbrt(),
        };
        let e = ulps(g, want);
        assert!(e <= bound, "{call} at {x}: got {g}, want {want}: {e} ulp");
    }
    // one-argument atan folds with the built-in's steps too
    for x in [
        0.0,
        1e-30,
        0.25,
        0.267_949_2,
        0.9,
        1.0,
        1.7,
        3.7e4,
        -2.5e30,
        3e38,
    ] {
        let x = f32v(x);
        let f = fold_call("atan", &[ConstVal::float(x as f32)])
            .ok()
            .and_then(|v| v.as_f32())
            .map(f64::from);
        assert_eq!(f, Some(at("atan(a0)", &[x])), "atan({x})");
    }
    // not-finite arguments
    assert_eq!(at("cbrt(a0)", &[f64::INFINITY]), f64::INFINITY);
    assert_eq!(at("cbrt(a0)", &[f64::NEG_INFINITY]), f64::NEG_INFINITY);
    assert_eq!(
        at("hypot(a0, a1)", &[f64::NEG_INFINITY, 1.0]),
        f64::INFINITY
    );
    assert_eq!(at("sinh(a0)", &[f64::NAN]), 0.0);
    assert_eq!(at("cosh(a0)", &[f64::NAN]), 1.0);
    assert_eq!(at("tanh(a0)", &[f64::NAN]), 0.0);
    assert_eq!(at("exp2(a0)", &[f64::NAN]), 0.0);
}

#[test]
fn atan2_and_fmod_are_atan_and_mod_step_for_step() {
    let e = emit(
        "    varying float y = px_rc_p[0];\n    varying float x = px_rc_p[1];\n    px_rc_ci[0] = atan2(y, x);\n    px_rc_ci[1] = atan(y, x);\n    px_rc_ci[2] = fmod(abs(y), x) - mod(abs(y), abs(x));",
    );
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let layout = ContextLayout::standard();
    let result = runner.run(
        &proptest::collection::vec(
            vec![
                prop_oneof![any_float(), mag(1e-6, 1e6, true)].boxed(),
                prop_oneof![any_float(), mag(1e-6, 1e6, true)].boxed(),
            ],
            BATCH,
        ),
        |batch| {
            let mut r = Region::new(&preset(), (0, 0));
            let ins = inputs(&layout);
            for (pe, a) in batch.iter().enumerate() {
                for (f, v) in ins.iter().zip(a) {
                    r.write(pe, *f, num::f64_to_float(*v, FloatFmt::SINGLE));
                }
            }
            pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
            let ci = &layout.fields["px_rc_ci"];
            for (pe, a) in batch.iter().enumerate() {
                let g = [0, 1, 2].map(|c| num::to_f64(r.read(pe, ci[c]), ci[c].fmt));
                // constant folding of atan(y, x) runs the same steps
                let f = fold_call(
                    "atan",
                    &[ConstVal::float(a[0] as f32), ConstVal::float(a[1] as f32)],
                )
                .ok()
                .and_then(|v| v.as_f32())
                .map(f64::from);
                if f.is_none_or(|f| f.to_bits() != g[1].to_bits() && !(f.is_nan() && g[1].is_nan()))
                {
                    return Err(TestCaseError::fail(format!(
                        "atan{a:?}: folded {f:?} vs varying {}",
                        g[1]
                    )));
                }
                if g[0].to_bits() != g[1].to_bits() {
                    return Err(TestCaseError::fail(format!(
                        "atan2{a:?} = {} but atan = {}",
                        g[0], g[1]
                    )));
                }
                // fmod of a non-negative a is mod's remainder (0 difference),
                // unless both are not finite (a NaN quotient)
                if g[2] != 0.0 && !g[2].is_nan() {
                    return Err(TestCaseError::fail(format!(
                        "fmod(|{}|, {}) − mod = {}",
                        a[0], a[1], g[2]
                    )));
                }
            }
            Ok(())
        },
    );
    if let Err(e) = result {
        panic!("{e}");
    }
}

#[test]
fn a_users_extern_prototype_names_the_same_function() {
    // the C declarations a user would write, called uniform and varying
    let protos = "extern \"C\" float atan2(float, float);\nextern \"C\" float fabs(float);\nextern \"C\" float fmod(float, float);\nextern \"C\" float cbrt(float);\n";
    let e = emit_with(
        protos,
        "    varying float a = px_rc_p[0];\n    varying float b = px_rc_p[1];\n    px_rc_ci[0] = atan2(a, b) + fmod(a, b);\n    px_rc_ci[1] = fabs(a) * cbrt(b);",
    );
    let plain = emit(
        "    varying float a = px_rc_p[0];\n    varying float b = px_rc_p[1];\n    px_rc_ci[0] = atan(a, b) + fmod(a, b);\n    px_rc_ci[1] = abs(a) * cbrt(b);",
    );
    let args: Vec<Vec<f64>> = (0..64)
        .map(|i| vec![f64::from(i) * 0.37 - 11.0, 5.5 - f64::from(i) * 0.21])
        .collect();
    assert_eq!(run(&e, &args), run(&plain, &args));
    let g = run(&e, &[vec![-7.0, 3.0]])[0];
    let want = f64::from((-7f32).atan2(3.0) - 1.0);
    assert!((g - want).abs() < 1e-6, "{g} vs {want}");
    // a top-level constant folds with the same steps: the same bits as a
    // uniform call emitted on the host
    for x in [0.3, 2.5, 77.0, -1e-3] {
        let k = run(
            &emit_with(
                &format!("uniform float K = cbrt({x:e}) + tanh({x:e}) + log10(fabs({x:e}));\n"),
                "    px_rc_ci[0] = K;",
            ),
            &[vec![0.0, 0.0]],
        )[0];
        let u = run(
            &emit(&format!(
                "    uniform float x = {x:e};\n    px_rc_ci[0] = cbrt(x) + tanh(x) + log10(fabs(x));"
            )),
            &[vec![0.0, 0.0]],
        )[0];
        assert_eq!(
            k.to_bits(),
            u.to_bits(),
            "at {x}: constant {k}, uniform {u}"
        );
    }
}

/// Instructions, cycles and peak pixel bits of `body` run over one region of
/// the full machine with px_rc_p = (x, y, 0) in every pixel.
fn cost_of(body: &str, x: f64, y: f64) -> (u64, u64, u64) {
    let e = emit(body);
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut r = Region::new(&preset, (0, 0));
    let p = &layout.fields["px_rc_p"];
    for pe in 0..r.pes() {
        r.write(pe, p[0], num::f64_to_float(x, FloatFmt::SINGLE));
        r.write(pe, p[1], num::f64_to_float(y, FloatFmt::SINGLE));
    }
    let rep = pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("run");
    (rep.instructions, rep.cycles, e.stats.peak_bits as u64)
}

#[test]
fn what_the_c_math_functions_cost() {
    // docs/builtins.md quotes these: one varying call beyond storing its argument
    let store = "    varying float a = px_rc_p[0];\n    varying float b = px_rc_p[1];\n";
    let base = cost_of(&format!("{store}    px_rc_ci[0] = a + b;"), 0.7, 0.3);
    let mut seen = BTreeMap::new();
    for c in cases_list() {
        let call = call_of(&c).replace("a0", "a").replace("a1", "b");
        let got = cost_of(&format!("{store}    px_rc_ci[0] = {call} + b;"), 0.7, 0.3);
        let (di, dc) = (got.0 - base.0, got.1 - base.1);
        eprintln!(
            "{call}: {di} instructions, {dc} cycles, peak {} bits",
            got.2
        );
        assert!(dc < 100_000, "{call}: {dc} cycles");
        seen.insert(c.name, (di, dc));
    }
    // the C names of abs, min and max cost what those do: one instruction
    for n in ["fabs", "fmin", "fmax"] {
        assert_eq!(seen[n].0, 1, "{n}");
    }
    // atan2 is atan(y, x) step for step
    let at = cost_of(
        &format!("{store}    px_rc_ci[0] = atan(a, b) + b;"),
        0.7,
        0.3,
    );
    assert_eq!(seen["atan2"], (at.0 - base.0, at.1 - base.1));
}
