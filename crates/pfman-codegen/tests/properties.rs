//! Property tests of the built-in library (issue 13): random arguments over each
//! built-in's whole domain, in float and in fixed formats of every class (few and
//! many integer bits, signed and unsigned), run through the real code generator
//! and the simulator: a batch of arguments fills one region's pixels, so a case is
//! one run. Every result must be finite where the function is, and within the
//! bound docs/builtins.md states for it of an f64 evaluation: ulp of binary32 for
//! float results (measured as |got − want| / ulp(want), the ulp of the exact
//! result's binade, at least that of the smallest normal), steps of the result
//! format for fixed results. A uniform call of the same arguments gives the same
//! bits (checked on the first pixel of each batch).
//!
//! `PFMAN_PROPS_MEASURE=1` reports the worst errors without failing and
//! `PFMAN_PROPS_CASES=n` runs n batches per property (3 by default): the figures
//! docs/builtins.md quotes come from
//! `PFMAN_PROPS_MEASURE=1 PFMAN_PROPS_CASES=40 cargo test -p pfman-codegen --test properties -- --nocapture`.

use std::cell::RefCell;
use std::collections::BTreeMap;

use pfman_codegen::{ContextLayout, Emitted, UniformArgs, compile_shader, find_function};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::{Field, FloatFmt, Preset, Region, RunOptions, num};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

/// Pixels per batch: the region of a 16 × 16 machine.
const BATCH: usize = 256;
/// Batches per built-in and argument class (`PFMAN_PROPS_CASES` for more).
fn cases() -> u32 {
    std::env::var("PFMAN_PROPS_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
}

fn preset() -> Preset {
    let mut p = Preset::pixelflow();
    p.cols = 16;
    p.rows = 16;
    p
}

/// The nine scalar inputs: px_rc_p, px_rc_n, px_rc_i (three each).
fn inputs(layout: &ContextLayout) -> Vec<Field> {
    ["px_rc_p", "px_rc_n", "px_rc_i"]
        .iter()
        .flat_map(|n| layout.fields[*n].iter().copied())
        .collect()
}

/// The stream of `body` (a surface over the context inputs, writing px_rc_ci).
fn emit(body: &str) -> Emitted {
    let src = format!(
        "surface t(float px_rc_p[3], float px_rc_n[3], float px_rc_i[3], float px_rc_ci[3]) {{\n{body}\n}}\n"
    );
    let db = Database::new();
    let f = SourceFile::new(&db, "t.pf".into(), src.clone());
    let p = Program::new(&db, vec![f]);
    let i = find_function(&db, f, "t").expect("surface t");
    let u = compile_shader(&db, p, f, i).unwrap_or_else(|ds| {
        panic!(
            "{src}: {:?}",
            ds.iter().map(|d| &d.message).collect::<Vec<_>>()
        )
    });
    u.emit(&UniformArgs::new(), &ContextLayout::standard(), &preset())
        .unwrap_or_else(|d| panic!("{src}: {} {}", d.code, d.message))
}

/// Runs `e` with pixel `k` holding `args[k]` in its inputs; px_rc_ci per pixel.
fn run(e: &Emitted, args: &[Vec<f64>]) -> Vec<[f64; 3]> {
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
    let ci = &layout.fields["px_rc_ci"];
    (0..args.len())
        .map(|pe| [0, 1, 2].map(|c| num::to_f64(r.read(pe, ci[c]), ci[c].fmt)))
        .collect()
}

/// The input names of argument slots: scalars take one input each, a vector
/// argument three (slot 0: px_rc_p, slot 1: px_rc_n, slot 2: px_rc_i).
fn input_expr(slot: usize, comp: usize) -> String {
    let n = ["px_rc_p", "px_rc_n", "px_rc_i"][slot];
    format!("{n}[{comp}]")
}

/// |got − want| in ulp of binary32 at `want` (the ulp of its binade, at least the
/// smallest normal's).
fn ulps(got: f64, want: f64) -> f64 {
    if got == want || (got.is_nan() && want.is_nan()) {
        return 0.0;
    }
    // an exact result past binary32's largest rounds to ±∞
    if want.abs() > f64::from(f32::MAX) && got == want.signum() * f64::INFINITY {
        return 0.0;
    }
    let w = want.abs().max(f64::from(f32::MIN_POSITIVE));
    let ulp = 2f64.powi(w.log2().floor() as i32 - 23);
    (got - want).abs() / ulp
}

/// A binary32 value drawn over a range of magnitudes: log-uniform in
/// [`lo`, `hi`] (with a random sign if `signed`), plus zero now and then.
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

/// Any finite binary32 (random bits: every binade equally likely, subnormals
/// and zeros included).
fn any_float() -> BoxedStrategy<f64> {
    any::<u32>()
        .prop_map(|b| f64::from(f32::from_bits(b & 0xff7f_ffff)))
        .boxed()
}

/// A value of linear spread in [lo, hi], rounded to binary32.
fn lin(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    (0.0..=1.0f64)
        .prop_map(move |u| f64::from((lo + (hi - lo) * u) as f32))
        .boxed()
}

/// A fixed-point format class of the tests: its type, signedness, size and
/// exponent (all at most 24 bits wide, so binary32 holds every value exactly).
#[derive(Clone, Copy, Debug)]
struct Fixed {
    ty: &'static str,
    signed: bool,
    size: u32,
    exp: i32,
}

const FIXED: [Fixed; 5] = [
    // few integer bits, signed
    Fixed {
        ty: "fixed<15,12>",
        signed: true,
        size: 15,
        exp: 12,
    },
    // the common one
    Fixed {
        ty: "fixed<16,8>",
        signed: true,
        size: 16,
        exp: 8,
    },
    // many integer bits, signed (an integer)
    Fixed {
        ty: "fixed<23,0>",
        signed: true,
        size: 23,
        exp: 0,
    },
    // a pure fraction, unsigned
    Fixed {
        ty: "unsigned fixed<16,16>",
        signed: false,
        size: 16,
        exp: 16,
    },
    // a wide unsigned integer
    Fixed {
        ty: "unsigned fixed<24,0>",
        signed: false,
        size: 24,
        exp: 0,
    },
];

impl Fixed {
    fn step(self) -> f64 {
        2f64.powi(-self.exp)
    }
    fn lo(self) -> i64 {
        if self.signed { -(1i64 << self.size) } else { 0 }
    }
    fn hi(self) -> i64 {
        (1i64 << self.size) - 1
    }
    /// Any value of the format (every stored integer equally likely, the ends
    /// now and then).
    fn any(self) -> BoxedStrategy<f64> {
        let (lo, hi, st) = (self.lo(), self.hi(), self.step());
        prop_oneof![
            8 => (lo..=hi).prop_map(move |s| s as f64 * st),
            1 => prop_oneof![Just(lo as f64 * st), Just(hi as f64 * st), Just(0.0)],
        ]
        .boxed()
    }
}

/// `PFMAN_PROPS_MEASURE=1` records the worst errors without failing (to
/// measure the figures docs/builtins.md quotes).
fn measuring() -> bool {
    std::env::var_os("PFMAN_PROPS_MEASURE").is_some()
}

/// The worst error seen per label, printed at the end of each test.
struct Worst(RefCell<BTreeMap<String, (f64, String)>>);

impl Worst {
    fn new() -> Worst {
        Worst(RefCell::new(BTreeMap::new()))
    }
    fn see(&self, label: &str, e: f64, at: &dyn Fn() -> String) {
        let mut m = self.0.borrow_mut();
        let w = m.entry(label.to_string()).or_insert((0.0, String::new()));
        if e > w.0 || e.is_nan() {
            *w = (e, at());
        }
    }
    fn report(&self) {
        for (k, (v, at)) in self.0.borrow().iter() {
            eprintln!("worst {k}: {v:.3} at {at}");
        }
    }
}

/// A result's error against f64, from the arguments and the result's
/// components; `None` when the result is not finite where it must be.
type ErrFn = fn(&[f64], &[f64; 3]) -> Option<f64>;

/// One built-in under test: its call over `a0`, `a1`, … (`true`: a 3-vector
/// argument), its error measure and the bound docs/builtins.md states.
struct Builtin {
    name: &'static str,
    call: &'static str,
    vecs: &'static [bool],
    comps: usize,
    err: ErrFn,
    bound: f64,
}

/// ulp error of a scalar result against `want` (a finite result required when
/// `want` is finite).
fn scalar_ulps(g: &[f64; 3], want: f64) -> Option<f64> {
    (g[0].is_finite() || want.abs() > f64::from(f32::MAX)).then(|| ulps(g[0], want))
}

/// Component errors of a vector result in ulp of `scale` (the magnitude the
/// computation works at: its inputs' or its terms' largest).
fn vec_ulps(g: &[f64; 3], want: [f64; 3], scale: f64) -> Option<f64> {
    if g.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let e = (0..3)
        .map(|c| ulps(g[c] - want[c] + scale, scale))
        .fold(0.0, f64::max);
    Some(if scale == 0.0 {
        (0..3).map(|c| g[c].abs()).fold(0.0, f64::max)
    } else {
        e
    })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// e^EXP_MAX: where `exp` (and so `pow`) saturates.
fn exp_max() -> f64 {
    f64::from(88.722_83_f32).exp()
}

/// The documented results of the float built-ins in f64 (docs/builtins.md):
/// the functions themselves, with the library's choices at the edges.
fn pow_ref(x: f64, y: f64) -> f64 {
    if y == 0.0 {
        1.0
    } else if x <= 0.0 {
        0.0
    } else {
        x.powf(y).min(exp_max())
    }
}

fn float_builtins() -> Vec<Builtin> {
    let s = &[false][..];
    let s2 = &[false, false][..];
    let s3 = &[false, false, false][..];
    vec![
        Builtin {
            name: "abs",
            call: "abs(a0)",
            vecs: s,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, a[0].abs()),
        },
        Builtin {
            name: "sign",
            call: "sign(a0)",
            vecs: s,
            comps: 1,
            bound: 0.0,
            err: |a, g| {
                scalar_ulps(
                    g,
                    if a[0] > 0.0 {
                        1.0
                    } else if a[0] < 0.0 {
                        -1.0
                    } else {
                        0.0
                    },
                )
            },
        },
        Builtin {
            name: "floor",
            call: "floor(a0)",
            vecs: s,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, a[0].floor()),
        },
        Builtin {
            name: "ceil",
            call: "ceil(a0)",
            vecs: s,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, a[0].ceil()),
        },
        Builtin {
            name: "sqrt",
            call: "sqrt(a0)",
            vecs: s,
            comps: 1,
            bound: 0.5,
            err: |a, g| scalar_ulps(g, a[0].max(0.0).sqrt()),
        },
        Builtin {
            name: "exp",
            call: "exp(a0)",
            vecs: s,
            comps: 1,
            bound: 2.0,
            err: |a, g| scalar_ulps(g, a[0].exp().min(exp_max())),
        },
        Builtin {
            name: "log",
            call: "log(a0)",
            vecs: s,
            comps: 1,
            bound: 2.0,
            err: |a, g| {
                scalar_ulps(
                    g,
                    if a[0] <= 0.0 {
                        f64::NEG_INFINITY
                    } else {
                        a[0].ln()
                    },
                )
            },
        },
        Builtin {
            name: "sin",
            call: "sin(a0)",
            vecs: s,
            comps: 1,
            bound: 2.0,
            err: |a, g| scalar_ulps(g, a[0].sin()),
        },
        Builtin {
            name: "cos",
            call: "cos(a0)",
            vecs: s,
            comps: 1,
            bound: 2.0,
            err: |a, g| scalar_ulps(g, a[0].cos()),
        },
        Builtin {
            name: "tan",
            call: "tan(a0)",
            vecs: s,
            comps: 1,
            bound: 4.0,
            err: |a, g| scalar_ulps(g, a[0].tan()),
        },
        Builtin {
            name: "asin",
            call: "asin(a0)",
            vecs: s,
            comps: 1,
            bound: 4.0,
            err: |a, g| scalar_ulps(g, a[0].clamp(-1.0, 1.0).asin()),
        },
        Builtin {
            name: "acos",
            call: "acos(a0)",
            vecs: s,
            comps: 1,
            bound: 4.0,
            err: |a, g| scalar_ulps(g, a[0].clamp(-1.0, 1.0).acos()),
        },
        Builtin {
            name: "atan",
            call: "atan(a0)",
            vecs: s,
            comps: 1,
            bound: 3.0,
            err: |a, g| scalar_ulps(g, a[0].atan()),
        },
        Builtin {
            name: "atan2",
            call: "atan(a0, a1)",
            vecs: s2,
            comps: 1,
            bound: 3.0,
            // the sign of a zero y is not looked at; atan(0, 0) = 0
            err: |a, g| {
                scalar_ulps(
                    g,
                    if a[0] == 0.0 && a[1] == 0.0 {
                        0.0
                    } else {
                        (a[0] + 0.0).atan2(a[1])
                    },
                )
            },
        },
        Builtin {
            name: "radians",
            call: "radians(a0)",
            vecs: s,
            comps: 1,
            bound: 1.0,
            err: |a, g| scalar_ulps(g, a[0].to_radians()),
        },
        Builtin {
            name: "degrees",
            call: "degrees(a0)",
            vecs: s,
            comps: 1,
            bound: 2.0,
            err: |a, g| scalar_ulps(g, a[0].to_degrees()),
        },
        Builtin {
            name: "min",
            call: "min(a0, a1)",
            vecs: s2,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, a[0].min(a[1])),
        },
        Builtin {
            name: "max",
            call: "max(a0, a1)",
            vecs: s2,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, a[0].max(a[1])),
        },
        Builtin {
            name: "pow",
            call: "pow(a0, a1)",
            vecs: s2,
            comps: 1,
            bound: 4.0,
            err: |a, g| scalar_ulps(g, pow_ref(a[0], a[1])),
        },
        Builtin {
            name: "mod",
            call: "mod(a0, a1)",
            vecs: s2,
            comps: 1,
            bound: 2.0,
            // mod(a, 0) = a; otherwise the distance to the exact value modulo b,
            // in ulp of |a| (a − b·floor(a/b) loses a's low bits past |a/b| = 2^24)
            err: |a, g| {
                if !g[0].is_finite() {
                    return None;
                }
                if a[1] == 0.0 {
                    return Some(ulps(g[0], a[0]));
                }
                let want = a[0] - a[1] * (a[0] / a[1]).floor();
                let d = (g[0] - want).abs() % a[1].abs();
                let d = d.min(a[1].abs() - d);
                Some(d / ulp_of(a[0].abs().max(want.abs())))
            },
        },
        Builtin {
            name: "step",
            call: "step(a0, a1)",
            vecs: s2,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, if a[1] < a[0] { 0.0 } else { 1.0 }),
        },
        Builtin {
            name: "clamp",
            call: "clamp(a0, a1, a2)",
            vecs: s3,
            comps: 1,
            bound: 0.0,
            err: |a, g| scalar_ulps(g, a[0].max(a[1]).min(a[2])),
        },
        Builtin {
            name: "mix",
            call: "mix(a0, a1, a2)",
            vecs: s3,
            comps: 1,
            bound: 3.0,
            // in ulp of the larger term: a·(1 − t) + b·t cancels
            err: |a, g| {
                let (p, q) = (a[0] * (1.0 - a[2]), a[1] * a[2]);
                g[0].is_finite().then(|| {
                    let sc = p.abs().max(q.abs());
                    if sc == 0.0 {
                        g[0].abs()
                    } else {
                        (g[0] - (p + q)).abs() / ulp_of(sc)
                    }
                })
            },
        },
        Builtin {
            name: "smoothstep",
            call: "smoothstep(a0, a1, a2)",
            vecs: s3,
            comps: 1,
            bound: 2.0,
            // smoothstep(e, e, x) = step(e, x); in ulp of 1 (t is a rounded
            // quotient in [0, 1])
            err: |a, g| {
                let want = if a[0] == a[1] {
                    if a[2] < a[0] { 0.0 } else { 1.0 }
                } else {
                    let t = ((a[2] - a[0]) / (a[1] - a[0])).clamp(0.0, 1.0);
                    t * t * (3.0 - 2.0 * t)
                };
                g[0].is_finite().then(|| (g[0] - want).abs() / ulp_of(1.0))
            },
        },
        Builtin {
            name: "noise",
            call: "noise(a0)",
            vecs: s,
            comps: 1,
            bound: 0.0,
            // no f64 counterpart: in [0, 1) and finite at every coordinate
            err: |_, g| {
                Some(if (0.0..1.0).contains(&g[0]) {
                    0.0
                } else {
                    f64::INFINITY
                })
            },
        },
        Builtin {
            name: "noise3",
            call: "noise(a0)",
            vecs: &[true],
            comps: 1,
            bound: 0.0,
            err: |_, g| {
                Some(if (0.0..1.0).contains(&g[0]) {
                    0.0
                } else {
                    f64::INFINITY
                })
            },
        },
        Builtin {
            name: "length",
            call: "length(a0)",
            vecs: &[true],
            comps: 1,
            bound: 2.0,
            err: |a, g| scalar_ulps(g, dot(&a[..3], &a[..3]).sqrt()),
        },
        Builtin {
            name: "distance",
            call: "distance(a0, a1)",
            vecs: &[true, true],
            comps: 1,
            bound: 2.0,
            err: |a, g| {
                let d: Vec<f64> = (0..3)
                    .map(|c| f64::from(a[c] as f32 - a[c + 3] as f32))
                    .collect();
                scalar_ulps(g, dot(&d, &d).sqrt())
            },
        },
        Builtin {
            name: "normalize",
            call: "normalize(a0)",
            vecs: &[true],
            comps: 3,
            bound: 2.0,
            // normalize(0) = 0; otherwise each component in ulp of 1
            err: |a, g| {
                let l = dot(&a[..3], &a[..3]).sqrt();
                let want = if l == 0.0 {
                    [0.0; 3]
                } else {
                    [a[0] / l, a[1] / l, a[2] / l]
                };
                vec_ulps(g, want, if l == 0.0 { 0.0 } else { 1.0 })
            },
        },
        Builtin {
            name: "faceforward",
            call: "faceforward(a0, a1)",
            vecs: &[true, true],
            comps: 3,
            bound: 0.0,
            // n or −n, the sign from n·i's (exactly where |n·i| is clear of its
            // rounding: 2^-20 of |n||i|)
            err: |a, g| {
                let (n, i) = (&a[..3], &a[3..6]);
                let d = dot(n, i);
                let sc = dot(n, n).sqrt() * dot(i, i).sqrt();
                let is = |s: f64| (0..3).all(|c| g[c] == s * n[c]);
                if d.abs() <= sc * 2f64.powi(-20) {
                    return Some(if is(1.0) || is(-1.0) {
                        0.0
                    } else {
                        f64::INFINITY
                    });
                }
                Some(if is(if d > 0.0 { -1.0 } else { 1.0 }) {
                    0.0
                } else {
                    f64::INFINITY
                })
            },
        },
        Builtin {
            name: "reflect",
            call: "reflect(a0, a1)",
            vecs: &[true, true],
            comps: 3,
            bound: 3.0,
            // in ulp of the larger of |i| and 2|n|²|i| (n·i, a dot product,
            // cancels: its terms reach |n||i|)
            err: |a, g| {
                let (i, n) = (&a[..3], &a[3..6]);
                let d = dot(n, i);
                let want = [0, 1, 2].map(|c| i[c] - 2.0 * d * n[c]);
                let li = dot(i, i).sqrt();
                let sc = li.max(2.0 * dot(n, n) * li);
                vec_ulps(g, want, sc)
            },
        },
        Builtin {
            name: "mix3",
            call: "mix(a0, a1, a2[0])",
            vecs: &[true, true, true],
            comps: 3,
            bound: 3.0,
            err: |a, g| {
                let t = a[6];
                let want = [0, 1, 2].map(|c| a[c] * (1.0 - t) + a[c + 3] * t);
                let sc = (0..3)
                    .map(|c| (a[c] * (1.0 - t)).abs().max((a[c + 3] * t).abs()))
                    .fold(0.0, f64::max);
                vec_ulps(g, want, sc)
            },
        },
    ]
}

/// The ulp of binary32 at magnitude `m` (at least the smallest normal's).
fn ulp_of(m: f64) -> f64 {
    let w = m.abs().max(f64::from(f32::MIN_POSITIVE));
    2f64.powi(w.log2().floor() as i32 - 23)
}

/// The whole domain of each float built-in over binary32 (where its binary32
/// result is defined; vectors and blends short of overflowing binary32).
fn float_domain(name: &str) -> Vec<BoxedStrategy<f64>> {
    let any3 = || vec![any_float(), any_float(), any_float()];
    match name {
        "exp" => vec![prop_oneof![lin(-104.0, 89.0), any_float()].boxed()],
        "asin" | "acos" => vec![prop_oneof![3 => lin(-1.0, 1.0), 1 => any_float()].boxed()],
        "pow" => vec![
            prop_oneof![mag(1e-30, 1e30, false), lin(0.5, 2.0), any_float()].boxed(),
            prop_oneof![lin(-4.0, 4.0), lin(-200.0, 200.0), mag(1e-3, 1e3, true)].boxed(),
        ],
        "mod" => vec![mag(1e-30, 1e30, true), mag(1e-20, 1e20, true)],
        "mix" => vec![
            mag(1e-30, 1e37, true),
            mag(1e-30, 1e37, true),
            lin(-0.5, 1.5),
        ],
        "mix3" => vec![
            mag(1e-30, 1e37, true),
            mag(1e-30, 1e37, true),
            lin(-0.5, 1.5),
        ],
        "smoothstep" | "clamp" => any3(),
        "reflect" | "faceforward" => vec![mag(1e-18, 1e18, true), mag(1e-3, 1e3, true)],
        "distance" => vec![mag(1e-30, 1e37, true), mag(1e-30, 1e37, true)],
        "radians" | "degrees" => vec![mag(1e-36, 1e36, true)],
        _ => vec![any_float(), any_float(), any_float()],
    }
}

/// The strategies of `b`'s inputs (a vector argument takes three), from `dom`.
fn strategies(b: &Builtin, dom: &[BoxedStrategy<f64>]) -> Vec<BoxedStrategy<f64>> {
    let mut out = Vec::new();
    for (i, v) in b.vecs.iter().enumerate() {
        let s = dom.get(i).or(dom.last()).cloned().unwrap_or_else(any_float);
        out.extend(std::iter::repeat_n(s, if *v { 3 } else { 1 }));
    }
    out
}

/// The declarations of `b`'s arguments as `ty`, from the inputs (varying) or
/// from the values `uniform` (uniform).
fn body(b: &Builtin, ty: &str, uniform: Option<&[f64]>) -> String {
    let mut s = String::new();
    let mut k = 0usize;
    let q = if uniform.is_some() {
        "uniform"
    } else {
        "varying"
    };
    for (i, v) in b.vecs.iter().enumerate() {
        let n = if *v { 3 } else { 1 };
        let vals: Vec<String> = (k..k + n)
            .map(|j| match uniform {
                Some(u) => format!("{:e}", u[j]),
                None => input_expr(j / 3, j % 3),
            })
            .collect();
        if *v {
            s += &format!("    {q} {ty} a{i}[3] = {{{}}};\n", vals.join(", "));
        } else {
            s += &format!("    {q} {ty} a{i} = {};\n", vals[0]);
        }
        k += n;
    }
    if b.comps == 3 {
        s + &format!("    px_rc_ci = {};", b.call)
    } else {
        s + &format!("    px_rc_ci[0] = {};", b.call)
    }
}

/// Runs `CASES` batches of random arguments through `b` declared as `ty`.
fn check(b: &Builtin, ty: &str, label: &str, dom: &[BoxedStrategy<f64>], worst: &Worst) {
    let e = emit(&body(b, ty, None));
    let strat = strategies(b, dom);
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&proptest::collection::vec(strat, BATCH), |batch| {
        let got = run(&e, &batch);
        for (a, g) in batch.iter().zip(&got) {
            let err = (b.err)(a, g).unwrap_or(f64::INFINITY);
            worst.see(label, err, &|| format!("{a:?}: got {:?}", &g[..b.comps]));
            if (err > b.bound || err.is_nan()) && !measuring() {
                return Err(TestCaseError::fail(format!(
                    "{label}: {} at {a:?}: got {:?}: error {err} > {}",
                    b.call,
                    &g[..b.comps],
                    b.bound
                )));
            }
        }
        // a uniform call of the same arguments folds on the host to the same bits
        for (a, g) in batch.iter().zip(&got).take(1) {
            let u = run(&emit(&body(b, ty, Some(a))), std::slice::from_ref(a));
            if (0..b.comps).any(|c| u[0][c].to_bits() != g[c].to_bits()) {
                return Err(TestCaseError::fail(format!(
                    "{label}: {} at {a:?}: uniform {:?} vs varying {:?}",
                    b.call,
                    &u[0][..b.comps],
                    &g[..b.comps]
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
fn float_builtins_stay_within_their_bounds() {
    let worst = Worst::new();
    for b in float_builtins() {
        check(
            &b,
            "float",
            &format!("{} float", b.name),
            &float_domain(b.name),
            &worst,
        );
    }
    worst.report();
}

/// The fixed-generic built-ins on a fixed format: results in the format
/// (saturated, as every fixed result is), exact: 0 steps from f64.
/// A fixed-generic built-in: its name, its call, its arity and its f64 value.
type Intrinsic = (&'static str, &'static str, usize, fn(&[f64]) -> f64);

fn fixed_intrinsics() -> Vec<Intrinsic> {
    vec![
        ("abs", "abs(a0)", 1, |a| a[0].abs()),
        ("sign", "sign(a0)", 1, |a| {
            if a[0] > 0.0 {
                1.0
            } else if a[0] < 0.0 {
                -1.0
            } else {
                0.0
            }
        }),
        ("floor", "floor(a0)", 1, |a| a[0].floor()),
        ("ceil", "ceil(a0)", 1, |a| a[0].ceil()),
        ("min", "min(a0, a1)", 2, |a| a[0].min(a[1])),
        ("max", "max(a0, a1)", 2, |a| a[0].max(a[1])),
        ("clamp", "clamp(a0, a1, a2)", 3, |a| {
            a[0].max(a[1]).min(a[2])
        }),
    ]
}

#[test]
fn fixed_builtins_stay_within_their_bounds() {
    let worst = Worst::new();
    for fx in FIXED {
        let dom = vec![fx.any()];
        // the fixed-generic built-ins keep the format: exact up to saturation
        for (name, call, n, f) in fixed_intrinsics() {
            let b = Builtin {
                name,
                call,
                vecs: &[false, false, false][..n],
                comps: 1,
                bound: 0.0,
                err: |_, _| None,
            };
            let label = format!("{name} {}", fx.ty);
            let e = emit(&body(&b, fx.ty, None));
            let mut runner = TestRunner::new(Config {
                cases: cases(),
                failure_persistence: None,
                ..Config::default()
            });
            let (lo, hi) = (fx.lo() as f64 * fx.step(), fx.hi() as f64 * fx.step());
            let result = runner.run(
                &proptest::collection::vec(strategies(&b, &dom), BATCH),
                |batch| {
                    let got = run(&e, &batch);
                    for (a, g) in batch.iter().zip(&got) {
                        let want = f(a).clamp(lo, hi);
                        let err = (g[0] - want).abs() / fx.step();
                        worst.see(&label, err, &|| format!("{a:?}: got {}", g[0]));
                        if (err > 0.0 || err.is_nan()) && !measuring() {
                            return Err(TestCaseError::fail(format!(
                                "{label}: {call} at {a:?}: got {}, want {want}",
                                g[0]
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
        // the float built-ins of fixed arguments (converted to float first): the
        // float bounds, over the format's whole range
        for b in float_builtins() {
            if fixed_intrinsics().iter().any(|i| i.0 == b.name) || b.name == "mix3" {
                continue;
            }
            check(&b, fx.ty, &format!("{} {}", b.name, fx.ty), &dom, &worst);
        }
    }
    worst.report();
}

/// One varying call of `call` over `a0`, `a1`, … (floats) with the given values.
fn call_at(call: &str, args: &[f64], ty: &str) -> f64 {
    let decls: String = (0..args.len())
        .map(|i| format!("    varying {ty} a{i} = {};\n", input_expr(i / 3, i % 3)))
        .collect();
    let e = emit(&format!("{decls}    px_rc_ci[0] = {call};"));
    run(&e, &[args.to_vec()])[0][0]
}

#[test]
fn the_defects_the_properties_found_stay_fixed() {
    // ceil of a fixed format's most negative value negated it into the same
    // format, which saturated: ceil(−8) was −7.99976 in a fixed<15,12>
    assert_eq!(call_at("ceil(a0)", &[-8.0], "fixed<15,12>"), -8.0);
    assert_eq!(call_at("ceil(a0)", &[-256.0], "fixed<16,8>"), -256.0);
    assert_eq!(
        call_at("ceil(a0)", &[-8_388_608.0], "fixed<23,0>"),
        -8_388_608.0
    );
    // acos was π/2 − asin, 69 ulp off next to 1
    let x = f64::from(0.998_921_8_f32);
    assert!(ulps(call_at("acos(a0)", &[x], "float"), x.acos()) <= 4.0);
    // exp was held to [−87, 88]: exp(88.5) gave exp(88), exp(−87.3) gave 0
    for x in [88.5, 88.7228, -87.3, -95.0, -103.0] {
        let x = f64::from(x as f32);
        let g = call_at("exp(a0)", &[x], "float");
        assert!(ulps(g, x.exp()) <= 2.0, "exp({x}) = {g}");
    }
    // log of a subnormal read its exponent field as if normal
    for x in [1e-39, 1.4e-45, 3e-42] {
        let x = f64::from(x as f32);
        let g = call_at("log(a0)", &[x], "float");
        assert!(ulps(g, x.ln()) <= 2.0, "log({x}) = {g}");
    }
    // smoothstep with edges 3.8e38 apart divided by an overflowed −∞: 0, not 0.85
    let g = call_at(
        "smoothstep(a0, a1, a2)",
        &[3.220_485e38, -5.887_878_5e37, -996.96],
        "float",
    );
    let t: f64 = (-996.96 - 3.220_485e38) / (-5.887_878_5e37 - 3.220_485e38);
    assert!((g - t * t * (3.0 - 2.0 * t)).abs() < 1e-6, "{g}");
    // mod of a quotient past binary32 gave −∞
    let g = call_at("mod(a0, a1)", &[2.9e28, -1.5e-17], "float");
    assert_eq!(g, 0.0);
    // pow lost |y·log x| · 2^-24 of its exponent: 156 ulp at (1.0976, 927)
    for (x, y) in [
        (1.097_550_5, 926.985_7),
        (1.375, -256.0),
        (1.130_552_8, -158.633_47),
    ] {
        let (x, y) = (f64::from(x as f32), f64::from(y as f32));
        let g = call_at("pow(a0, a1)", &[x, y], "float");
        assert!(
            ulps(g, x.powf(y)) <= 4.0,
            "pow({x}, {y}) = {g}, want {}",
            x.powf(y)
        );
    }
}
