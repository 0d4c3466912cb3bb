//! The hard-case suite of issue 13, category by category (docs/numerics.md).
//!
//! Each case is a shader and a scene run through the real pipeline and the
//! simulator. A printing case computes its expressions three ways in one
//! shader, from uniform parameters the scene binds, from varying copies of
//! them (made varying by a store under a varying condition) and from local
//! constants, prints all three with `printf` and reads them from
//! `--debug-pixel`'s trace; it is run in float and in two fixed formats
//! (`fixed<16, 8>` and `fixed<32, 20>`). The three must print the same text
//! (the same bits: a float prints as its shortest round-tripping decimal, a
//! fixed value as its exact one), be finite, and be within the tolerance
//! docs/builtins.md states of an f64 evaluation from the same (rounded)
//! inputs. The worst error of each category and format is printed, in ulp
//! (float results) or steps (fixed results): `cargo test -p pfman-render
//! --test hard_suite -- --nocapture --test-threads 1` re-measures the table of
//! docs/numerics.md. The scene cases compare the image with the f64 reference
//! renderer.

mod common;

use pfman_render::{RenderOptions, RenderOutput, render_with};

// ---------- formats, rounding and error units ----------

#[derive(Clone, Copy, Debug, PartialEq)]
enum Fmt {
    Float,
    /// signed `fixed<size, exponent>`
    Fixed(i32, i32),
}

const F: Fmt = Fmt::Float;
const X8: Fmt = Fmt::Fixed(16, 8);
const X20: Fmt = Fmt::Fixed(32, 20);
const FORMATS: [Fmt; 3] = [F, X8, X20];

fn p2(e: i32) -> f64 {
    2f64.powi(e)
}

impl Fmt {
    fn ty(self) -> String {
        match self {
            Fmt::Float => "float".into(),
            Fmt::Fixed(s, e) => format!("fixed<{s}, {e}>"),
        }
    }

    /// The largest value the format holds.
    fn max(self) -> f64 {
        match self {
            Fmt::Float => f64::from(f32::MAX),
            Fmt::Fixed(s, e) => (p2(s) - 1.0) * p2(-e),
        }
    }

    /// The most negative value the format holds.
    fn min(self) -> f64 {
        match self {
            Fmt::Float => -f64::from(f32::MAX),
            Fmt::Fixed(s, e) => -p2(s) * p2(-e),
        }
    }

    /// One step of a fixed format (the float ulp at 1 for float).
    fn step(self) -> f64 {
        match self {
            Fmt::Float => p2(-23),
            Fmt::Fixed(_, e) => p2(-e),
        }
    }

    /// `x` stored into the format: rounded to nearest (ties to even) and, for
    /// fixed, saturated.
    fn repr(self, x: f64) -> f64 {
        match self {
            Fmt::Float => f64::from(x as f32),
            Fmt::Fixed(s, e) => {
                let k = (x * p2(e)).round_ties_even();
                k.clamp(-p2(s), p2(s) - 1.0) * p2(-e)
            }
        }
    }

    /// A literal of the format's value `x` that reads back as it exactly.
    fn lit(self, x: f64) -> String {
        match self {
            Fmt::Float => format!("{:e}", x as f32),
            Fmt::Fixed(_, e) => {
                let s = format!("{:.*}", e.max(0) as usize, x);
                let s = if s.contains('.') {
                    s.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    s
                };
                if s == "-0" { "0".into() } else { s }
            }
        }
    }

    /// The error of `got` against `want`: in ulp of `want` (float), in steps
    /// (fixed).
    fn err(self, got: f64, want: f64) -> f64 {
        if got == want {
            return 0.0;
        }
        match self {
            Fmt::Float => (got - want).abs() / ulp32(want),
            Fmt::Fixed(_, e) => (got - want).abs() * p2(e),
        }
    }
}

/// The spacing of binary32 values at `w` (the subnormal spacing below 2^-126).
fn ulp32(w: f64) -> f64 {
    let a = w.abs();
    if a < p2(-126) {
        return p2(-149);
    }
    let e = a.log2().floor() as i32;
    p2(e.min(127) - 23)
}

// ---------- printing cases ----------

/// A shader parameter: a scalar (one value) or an array of `dims`.
struct Input {
    name: &'static str,
    fmt: Fmt,
    dims: Vec<usize>,
    /// already in the format (`Fmt::repr`)
    vals: Vec<f64>,
}

fn scalar(name: &'static str, fmt: Fmt, v: f64) -> Input {
    Input {
        name,
        fmt,
        dims: vec![],
        vals: vec![fmt.repr(v)],
    }
}

fn array(name: &'static str, fmt: Fmt, dims: &[usize], vs: &[f64]) -> Input {
    Input {
        name,
        fmt,
        dims: dims.to_vec(),
        vals: vs.iter().map(|&v| fmt.repr(v)).collect(),
    }
}

impl Input {
    fn decl_dims(&self) -> String {
        self.dims.iter().map(|d| format!("[{d}]")).collect()
    }

    /// The value as an inline array (or a scalar literal).
    fn literal(&self) -> String {
        fn nest(fmt: Fmt, dims: &[usize], vals: &[f64]) -> String {
            match dims.split_first() {
                None => fmt.lit(vals[0]),
                Some((_, rest)) => {
                    let inner: usize = rest.iter().product();
                    let parts: Vec<String> = vals
                        .chunks(inner.max(1))
                        .map(|c| nest(fmt, rest, c))
                        .collect();
                    format!("{{{}}}", parts.join(", "))
                }
            }
        }
        nest(self.fmt, &self.dims, &self.vals)
    }

    fn zero(&self) -> String {
        let z = Input {
            name: self.name,
            fmt: self.fmt,
            dims: self.dims.clone(),
            vals: vec![0.0; self.vals.len()],
        };
        z.literal()
    }
}

/// How close a result must be to the f64 evaluation.
#[derive(Clone, Copy, Debug)]
enum Tol {
    /// in ulp (float results) or steps (fixed results)
    Units(f64),
    /// `|got − want| ≤ t · (1 + |want|)`, docs/builtins.md's measure
    Rel(f64),
    /// in ulp of each element itself (not of the largest)
    Each(f64),
    /// checked by the test itself
    None,
}

/// One printed result: statements (`#x` is input `x` of the variant, `@` the
/// variant's suffix for its own variables), the result expression, its
/// format, and the f64 value it should have.
struct Probe {
    label: String,
    code: String,
    result: String,
    out: Fmt,
    want: Vec<f64>,
    tol: Tol,
}

fn probe(
    label: impl Into<String>,
    result: impl Into<String>,
    out: Fmt,
    want: Vec<f64>,
    tol: Tol,
) -> Probe {
    Probe {
        label: label.into(),
        code: String::new(),
        result: result.into(),
        out,
        want,
        tol,
    }
}

/// The variants: uniform parameters, varying copies, local constants.
const VARIANTS: [(&str, &str); 3] = [("u", ""), ("v", "v_"), ("c", "c_")];

/// `text` with each `#name` made `{prefix}name` and each `@` `suffix`.
fn substitute(text: &str, prefix: &str, suffix: &str) -> String {
    text.replace('@', suffix).replace('#', prefix)
}

/// The inputs `text` reads (`#name`, the name running to the first character
/// that cannot be in one).
fn mentioned<'i>(text: &str, inputs: &'i [Input]) -> Vec<&'i Input> {
    let names: Vec<String> = text
        .split('#')
        .skip(1)
        .map(|t| {
            t.chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect()
        })
        .collect();
    inputs
        .iter()
        .filter(|i| names.iter().any(|n| n == i.name))
        .collect()
}

/// The shader of a printing case.
fn probe_shader(inputs: &[Input], probes: &[Probe], functions: &str) -> String {
    let mut params =
        String::from("float px_rc_s, float px_rc_ci[3], float px_rc_oi[3], float px_rc_os[3]");
    let mut body = String::new();
    for i in inputs {
        params.push_str(&format!(
            ",\n    {} {}{} = {}",
            i.fmt.ty(),
            i.name,
            i.decl_dims(),
            i.zero()
        ));
        body.push_str(&format!(
            "    {} c_{}{} = {};\n",
            i.fmt.ty(),
            i.name,
            i.decl_dims(),
            i.literal()
        ));
    }
    for (k, p) in probes.iter().enumerate() {
        // the probe's own varying copies of the inputs it reads (so that
        // they die with it and a long case fits the pixel memory)
        let used = mentioned(&format!("{} {}", p.code, p.result), inputs);
        for i in &used {
            body.push_str(&format!(
                "    varying {} v{k}_{}{} = {};\n",
                i.fmt.ty(),
                i.name,
                i.decl_dims(),
                i.zero()
            ));
        }
        body.push_str("    if (px_rc_s > -1) {\n");
        for i in &used {
            body.push_str(&format!("        v{k}_{0} = {0};\n", i.name));
        }
        body.push_str("    }\n");
        let mut results = Vec::new();
        for (variant, prefix) in VARIANTS {
            let prefix = if prefix == "v_" {
                format!("v{k}_")
            } else {
                prefix.to_string()
            };
            let prefix = prefix.as_str();
            let suffix = format!("_{variant}{k}");
            if !p.code.is_empty() {
                body.push_str("    ");
                body.push_str(&substitute(&p.code, prefix, &suffix));
                body.push('\n');
            }
            results.push(substitute(&p.result, prefix, &suffix));
        }
        body.push_str(&format!(
            "    printf(\"{k}|%f|%f|%f\\n\", {});\n",
            results.join(", ")
        ));
    }
    format!(
        "{functions}\nsurface probe({params}) {{\n{body}    px_rc_oi = px_rc_os;\n    px_rc_ci = {{0.5, 0.5, 0.5}};\n}}\n"
    )
}

fn scene_value(i: &Input) -> String {
    let vs: Vec<String> = i.vals.iter().map(|&v| i.fmt.lit(v)).collect();
    format!(" \"{}\" [{}]", i.name, vs.join(" "))
}

/// A scene of one small polygon covering the frame, shaded by `probe`.
fn probe_scene(inputs: &[Input]) -> String {
    let bound: String = inputs.iter().map(scene_value).collect();
    format!(
        "Format 4 4 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nWorldBegin\n\
         Surface \"probe\"{bound}\n\
         Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0] \"st\" [0 0  1 0  1 1  0 1]\nWorldEnd\n"
    )
}

/// Renders `scene` with `shaders` and `--debug-pixel`'s trace of pixel (x, y).
fn traced(scene_text: &str, shaders: &[(&str, &str)], at: (u32, u32)) -> RenderOutput {
    let (scene, mut files) = common::scene_named("suite.rib", scene_text);
    let s = common::shader_set(shaders);
    let opts = RenderOptions {
        debug_pixel: Some(at),
        ..RenderOptions::default()
    };
    render_with(&scene, &s, &common::pixelflow(), &mut files, &opts)
        .unwrap_or_else(|ds| panic!("render failed: {ds:?}\n{scene_text}"))
}

fn parse_values(text: &str) -> Vec<f64> {
    text.split_whitespace()
        .map(|w| {
            w.parse::<f64>()
                .unwrap_or_else(|_| panic!("not a number: {w:?}"))
        })
        .collect()
}

/// The printed lines `k|u|v|c` of a trace, by `k`.
fn printed(trace: &[String]) -> std::collections::BTreeMap<usize, Vec<String>> {
    let mut out = std::collections::BTreeMap::new();
    for line in trace {
        let text = line.split_once(") ").map_or(line.as_str(), |(_, t)| t);
        let parts: Vec<&str> = text.trim().split('|').collect();
        if let [k, rest @ ..] = parts.as_slice()
            && let Ok(k) = k.parse::<usize>()
        {
            out.insert(k, rest.iter().map(|s| s.trim().to_string()).collect());
        }
    }
    out
}

/// The worst error of one category in one format, and what it was measured on.
struct Worst {
    units: f64,
    unit: &'static str,
    at: String,
}

/// Runs the printing case; checks bit equality of the three variants, finite
/// values and each probe's tolerance; returns every probe's values and the
/// worst error (in the unit of the results' format).
fn run_probes(
    category: &str,
    fmt: Fmt,
    inputs: &[Input],
    probes: &[Probe],
    functions: &str,
) -> (Vec<Vec<f64>>, Worst) {
    let shader = probe_shader(inputs, probes, functions);
    let frame = traced(&probe_scene(inputs), &[("probe.pf", &shader)], (2, 2));
    let lines = printed(&frame.debug_trace);
    let mut worst = Worst {
        units: 0.0,
        unit: "",
        at: String::new(),
    };
    let mut all = Vec::new();
    for (k, p) in probes.iter().enumerate() {
        let ctx = format!("{category}, {}: {}", fmt.ty(), p.label);
        let got = lines.get(&k).unwrap_or_else(|| {
            panic!(
                "{ctx}: not printed; trace {:?}\n{shader}",
                frame.debug_trace
            )
        });
        assert_eq!(got.len(), 3, "{ctx}: {got:?}");
        assert_eq!(got[0], got[1], "{ctx}: uniform and varying differ");
        assert_eq!(got[0], got[2], "{ctx}: uniform and constant differ");
        let mut vals = parse_values(&got[0]);
        if p.out == F {
            // the shortest decimal reads back as the binary32 it was
            vals = vals.iter().map(|&v| f64::from(v as f32)).collect();
        }
        assert!(vals.iter().all(|v| v.is_finite()), "{ctx}: {vals:?}");
        if !matches!(p.tol, Tol::None) {
            assert_eq!(vals.len(), p.want.len(), "{ctx}: {vals:?}");
        }
        // a vector's components are measured in ulp of its largest one
        let mag = p.want.iter().fold(0.0f64, |a, w| a.max(w.abs()));
        for (i, (&g, &w)) in vals.iter().zip(p.want.iter()).enumerate() {
            let e = match (p.out, p.tol) {
                (Fmt::Float, Tol::Each(_)) => p.out.err(g, w),
                (Fmt::Float, _) if g != w => (g - w).abs() / ulp32(w.abs().max(mag)),
                _ => p.out.err(g, w),
            };
            let ok = match p.tol {
                Tol::Units(t) | Tol::Each(t) => e <= t,
                Tol::Rel(t) => (g - w).abs() <= t * (1.0 + w.abs()),
                Tol::None => true,
            };
            assert!(ok, "{ctx}[{i}]: {g} vs {w} ({e:.2} units; {:?})", p.tol);
            if !matches!(p.tol, Tol::None) && e > worst.units {
                worst = Worst {
                    units: e,
                    unit: if p.out == F { "ulp" } else { "steps" },
                    at: p.label.clone(),
                };
            }
        }
        if worst.unit.is_empty() {
            worst.unit = if p.out == F { "ulp" } else { "steps" };
        }
        all.push(vals);
    }
    eprintln!(
        "MEASURED | {category} | {} | worst {:.2} {} ({})",
        fmt.ty(),
        worst.units,
        worst.unit,
        worst.at
    );
    (all, worst)
}

fn names() -> [&'static str; 12] {
    ["a", "b", "c", "d", "e", "g", "h", "k", "m", "q", "r", "w"]
}

// ---------- normalize and length of zero, tiny, huge and subnormal vectors ----------

/// normalize(v) and length(v) in f64, by the largest component first.
fn unit_and_length(v: &[f64]) -> (Vec<f64>, f64) {
    let m = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if m == 0.0 {
        return (vec![0.0; v.len()], 0.0);
    }
    let w: Vec<f64> = v.iter().map(|x| x / m).collect();
    let l = w.iter().map(|x| x * x).sum::<f64>().sqrt();
    (w.iter().map(|x| x / l).collect(), m * l)
}

#[test]
fn normalize_and_length_of_zero_tiny_huge_and_subnormal_vectors() {
    for fmt in FORMATS {
        let (s, m) = (fmt.step(), fmt.max());
        let vecs: Vec<(&str, [f64; 3])> = if fmt == F {
            vec![
                ("zero", [0.0, 0.0, 0.0]),
                ("tiny 1e-30", [1e-30, -2e-30, 2e-30]),
                ("huge 1e30", [1e30, -2e30, 2e30]),
                ("largest 2e38", [1e38, -2e38, 2e38]),
                ("subnormal 1e-40", [1e-40, -2e-40, 2e-40]),
                ("smallest subnormal", [1.4e-45, 0.0, 0.0]),
                ("1e-30 next to 1", [1e-30, 1.0, 0.0]),
            ]
        } else {
            // v·v of one step is below the format's step (it underflows),
            // of the largest values above its range (it overflows)
            vec![
                ("zero", [0.0, 0.0, 0.0]),
                ("one step", [s, 0.0, 0.0]),
                ("one step each", [s, -s, s]),
                ("steps 1, 2, -2", [s, 2.0 * s, -2.0 * s]),
                ("largest", [m, -m, m]),
                ("largest next to one step", [m, s, 0.0]),
            ]
        };
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, (label, v)) in vecs.iter().enumerate() {
            let name = names()[k];
            let input = array(name, fmt, &[3], v);
            let (u, l) = unit_and_length(&input.vals);
            probes.push(probe(
                format!("normalize {label}"),
                format!("normalize(#{name})"),
                F,
                u,
                Tol::Units(2.0),
            ));
            probes.push(probe(
                format!("length {label}"),
                format!("length(#{name})"),
                F,
                vec![l],
                Tol::Units(2.0),
            ));
            inputs.push(input);
        }
        run_probes("normalize/length", fmt, &inputs, &probes, "");
    }
}

// ---------- fixed saturation: stores, compound assignment, casts, accumulation ----------

#[test]
fn fixed_stores_compound_assignments_casts_and_sums_saturate_never_wrap() {
    for fmt in [X8, X20] {
        let ty = fmt.ty();
        let (hi, lo) = (fmt.max(), fmt.min());
        let big = fmt.repr(0.75 * hi);
        let inputs = vec![
            scalar("a", fmt, big),
            scalar("b", fmt, -big),
            scalar("k", fmt, 3.0),
            scalar("q", fmt, 0.25),
            scalar("m", fmt, hi),
            scalar("e", fmt, lo),
            scalar("c", fmt, fmt.repr(hi / 50.0)),
            scalar("f", F, 1e10),
            scalar("g", F, -1e10),
        ];
        let sat = |label: &str, code: &str, want: f64| Probe {
            label: label.into(),
            code: code.into(),
            result: "r@".into(),
            out: fmt,
            want: vec![want],
            tol: Tol::Units(0.0),
        };
        let probes = vec![
            sat("store of a product", &format!("{ty} r@ = #a * #k;"), hi),
            sat(
                "store of a negative product",
                &format!("{ty} r@ = #b * #k;"),
                lo,
            ),
            sat("store of a sum", &format!("{ty} r@ = #a + #a;"), hi),
            sat("store of a difference", &format!("{ty} r@ = #b - #a;"), lo),
            sat("+=", &format!("{ty} r@ = #a; r@ += #a;"), hi),
            sat("-=", &format!("{ty} r@ = #b; r@ -= #a;"), lo),
            sat("*=", &format!("{ty} r@ = #a; r@ *= #k;"), hi),
            sat("*= negative", &format!("{ty} r@ = #a; r@ *= -#k;"), lo),
            sat("/=", &format!("{ty} r@ = #a; r@ /= #q;"), hi),
            sat("++ at the largest", &format!("{ty} r@ = #m; r@++;"), hi),
            sat(
                "-- at the most negative",
                &format!("{ty} r@ = #e; r@--;"),
                lo,
            ),
            sat(
                "cast of a float 1e10",
                &format!("{ty} r@ = ({ty})(#f);"),
                hi,
            ),
            sat(
                "cast of a float -1e10",
                &format!("{ty} r@ = ({ty})(#g);"),
                lo,
            ),
            sat(
                "cast of a wide fixed product",
                &format!("{ty} r@ = ({ty})(#a * #a * #a);"),
                hi,
            ),
            sat(
                "cast of a fixed times a float",
                &format!("{ty} r@ = ({ty})(#a * 1000.0);"),
                hi,
            ),
            sat(
                "sum of 100 in a loop",
                &format!(
                    "{ty} r@ = 0; uniform float i@; for (i@ = 0; i@ < 100; i@ += 1) {{ r@ += #c; }}"
                ),
                hi,
            ),
            sat(
                "difference of 100 in a loop",
                &format!(
                    "{ty} r@ = 0; uniform float i@; for (i@ = 0; i@ < 100; i@ += 1) {{ r@ -= #c; }}"
                ),
                lo,
            ),
            sat("argument and return", &format!("{ty} r@ = triple(#a);"), hi),
        ];
        let functions = format!(
            "{ty} triple({ty} x) {{ return x * 3; }}\n\
             varying {ty} triple(varying {ty} x) {{ return x * 3; }}"
        );
        run_probes("fixed saturation", fmt, &inputs, &probes, &functions);
    }
}

// ---------- long products drift ----------

/// a^1000 by a thousand stores into the format (each rounds to nearest), and
/// exactly.
fn product_of_stores(fmt: Fmt, a: f64, n: usize) -> (f64, f64) {
    let mut p = 1.0f64;
    let mut pf = 1.0f32;
    for _ in 0..n {
        p = fmt.repr(p * a);
        pf *= a as f32;
    }
    let stored = if fmt == F { f64::from(pf) } else { p };
    (stored, a.powi(n as i32))
}

#[test]
fn a_thousand_multiplies_drift_as_their_roundings_say() {
    for fmt in FORMATS {
        let ty = fmt.ty();
        let ups = if fmt == X8 { 1.0 + 1.0 / 256.0 } else { 1.0001 };
        let downs = if fmt == X8 { 1.0 - 1.0 / 256.0 } else { 0.999 };
        let inputs = vec![scalar("a", fmt, ups), scalar("b", fmt, downs)];
        let mut probes = Vec::new();
        let mut drift = Vec::new();
        for (label, name) in [("growing", "a"), ("decaying", "b")] {
            let a = inputs
                .iter()
                .find(|i| i.name == name)
                .map_or(0.0, |i| i.vals[0]);
            let (stored, exact) = product_of_stores(fmt, a, 1000);
            // the pipeline rounds every store as IEEE binary32 or the fixed
            // format does: exactly the rounded sequence
            probes.push(Probe {
                label: format!("{label} a = {a}, a^1000"),
                code: format!(
                    "{ty} p@ = 1; uniform float i@; for (i@ = 0; i@ < 1000; i@ += 1) {{ p@ *= #{name}; }}"
                ),
                result: "p@".into(),
                out: fmt,
                want: vec![stored],
                tol: Tol::Units(0.0),
            });
            drift.push((label, stored, exact));
        }
        run_probes(
            "long products (rounded sequence)",
            fmt,
            &inputs,
            &probes,
            "",
        );
        for (label, stored, exact) in drift {
            let rel = (stored - exact).abs() / exact;
            eprintln!(
                "MEASURED | long products drift | {ty} | {label}: {stored} vs exact {exact} ({:.2} {}, relative {rel:.2e})",
                fmt.err(stored, exact),
                if fmt == F { "ulp" } else { "steps" }
            );
            if fmt == F {
                // a thousand roundings of half an ulp each at most
                assert!(rel <= 1000.0 * p2(-24), "{label}: {rel}");
            }
        }
    }
}

// ---------- pow with large exponents and bases rounded above 1 ----------

#[test]
fn pow_with_large_exponents_and_bases_just_above_1() {
    for fmt in FORMATS {
        let cases: Vec<(f64, f64)> = match fmt {
            F => vec![
                (1.0 + p2(-23), 1e7),
                (1.0 + p2(-23), 5e8),
                (1.0 - p2(-24), 1e8),
                (1.0 + p2(-23), -5e8),
                (1.5, 200.0),
                (2.0, 127.0),
                (2.0, -126.0),
                (10.0, 38.0),
                (0.5, 120.0),
            ],
            X8 => vec![
                (1.0 + 1.0 / 256.0, 255.0),
                (1.0 + 1.0 / 256.0, -255.0),
                (255.99609375, 15.0),
                (1.0 / 256.0, 15.0),
                (2.0, 100.0),
            ],
            _ => vec![
                (1.0 + p2(-20), 4095.0),
                (1.0 + p2(-20), -4095.0),
                (4095.0, 10.0),
                (p2(-20), 6.0),
                (1.5, 200.0),
            ],
        };
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, &(x, y)) in cases.iter().enumerate() {
            let xi = scalar(leak(format!("x{k}")), fmt, x);
            let yi = scalar(leak(format!("y{k}")), fmt, y);
            let want = xi.vals[0].powf(yi.vals[0]);
            probes.push(probe(
                format!("pow({}, {})", xi.vals[0], yi.vals[0]),
                format!("pow(#x{k}, #y{k})"),
                F,
                vec![want],
                Tol::Rel(1e-5),
            ));
            inputs.push(xi);
            inputs.push(yi);
        }
        run_probes("pow", fmt, &inputs, &probes, "");
    }
}

/// A value as a float built-in receives it (fixed arguments are converted).
fn arg(x: f64) -> f64 {
    f64::from(x as f32)
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

// ---------- acos and asin just outside [−1, 1]; sqrt(1 − c²) ----------

#[test]
fn acos_asin_and_sqrt_of_one_minus_c_squared_a_hair_past_1() {
    for fmt in FORMATS {
        let s = if fmt == F { p2(-23) } else { fmt.step() };
        let cs = [
            1.0 + s,
            -1.0 - s,
            1.0,
            -1.0,
            1.0 - s / 2.0_f64.max(if fmt == F { 2.0 } else { 1.0 }),
            1.5,
            -1.5,
        ];
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, &c) in cs.iter().enumerate() {
            let input = scalar(leak(format!("c{k}")), fmt, c);
            let c = input.vals[0];
            let cl = c.clamp(-1.0, 1.0);
            // 2e-6 (1 + |want|): atan's bound, which asin is built on
            probes.push(probe(
                format!("asin({c})"),
                format!("asin(#c{k})"),
                F,
                vec![cl.asin()],
                Tol::Rel(2e-6),
            ));
            probes.push(probe(
                format!("acos({c})"),
                format!("acos(#c{k})"),
                F,
                vec![cl.acos()],
                Tol::Rel(2e-6),
            ));
            // and relative to the result, which is small next to 1
            probes.push(probe(
                format!("acos({c}) in ulp"),
                format!("acos(#c{k})"),
                F,
                vec![cl.acos()],
                Tol::Units(8.0),
            ));
            // 1 − c² is exact in fixed (the product grows the format) and
            // rounds twice in float: √ of an error of an ulp of 1 is 2.5e-4
            probes.push(probe(
                format!("sqrt(1 - c*c), c = {c}"),
                format!("sqrt(1 - #c{k} * #c{k})"),
                F,
                vec![(1.0 - c * c).max(0.0).sqrt()],
                Tol::Rel(if fmt == F { 2.5e-4 } else { 2e-7 }),
            ));
            inputs.push(input);
        }
        run_probes("acos/asin/sqrt(1-c^2)", fmt, &inputs, &probes, "");
    }
}

// ---------- smoothstep with equal and reversed edges ----------

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    if e0 == e1 {
        return if x < e0 { 0.0 } else { 1.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[test]
fn smoothstep_with_equal_and_reversed_edges() {
    for fmt in FORMATS {
        let s = fmt.step();
        let cases = [
            (0.5, 0.5, 0.5 - s),
            (0.5, 0.5, 0.5),
            (0.5, 0.5, 0.5 + s),
            (1.0, 0.0, 0.25),
            (1.0, 0.0, 2.0),
            (1.0, 0.0, -1.0),
            (0.5, 0.5 + s, 0.5 + s / 2.0),
            (0.0, 1.0, 0.5),
        ];
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, &(e0, e1, x)) in cases.iter().enumerate() {
            let (a, b, c) = (
                scalar(leak(format!("a{k}")), fmt, e0),
                scalar(leak(format!("b{k}")), fmt, e1),
                scalar(leak(format!("x{k}")), fmt, x),
            );
            let want = smoothstep(a.vals[0], b.vals[0], c.vals[0]);
            probes.push(probe(
                format!("smoothstep({}, {}, {})", a.vals[0], b.vals[0], c.vals[0]),
                format!("smoothstep(#a{k}, #b{k}, #x{k})"),
                F,
                vec![want],
                Tol::Units(4.0),
            ));
            inputs.extend([a, b, c]);
        }
        run_probes("smoothstep", fmt, &inputs, &probes, "");
    }
}

// ---------- reflect, refract, faceforward at their edges ----------

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn reflect(i: &[f64], n: &[f64]) -> Vec<f64> {
    let d = dot(n, i);
    i.iter().zip(n).map(|(a, b)| a - 2.0 * d * b).collect()
}

fn refract(i: &[f64], n: &[f64], eta: f64) -> Vec<f64> {
    let d = dot(n, i);
    let k = 1.0 - eta * eta * (1.0 - d * d);
    if k < 0.0 {
        return vec![0.0; 3];
    }
    i.iter()
        .zip(n)
        .map(|(a, b)| eta * a - (eta * d + k.sqrt()) * b)
        .collect()
}

#[test]
fn reflect_refract_and_faceforward_at_grazing_critical_and_perpendicular() {
    for fmt in FORMATS {
        let s = fmt.step();
        // (label, i, n, eta): grazing by one step, exactly grazing (there with
        // eta = 1 k = 0 exactly: the critical angle), total internal reflection
        // and the two sides of the critical angle of eta = 1.25 (sin θc = 0.8)
        let cases: Vec<(&str, [f64; 3], [f64; 3], f64)> = vec![
            ("grazing by a step", [1.0, -s, 0.0], [0.0, 1.0, 0.0], 1.0),
            (
                "exactly grazing, eta 1: critical",
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                1.0,
            ),
            (
                "total internal reflection",
                [0.875, -0.25, 0.0],
                [0.0, 1.0, 0.0],
                1.5,
            ),
            (
                "inside the critical angle",
                [0.75, -0.625, 0.0],
                [0.0, 1.0, 0.0],
                1.25,
            ),
            (
                "outside the critical angle",
                [0.8125, -0.5625, 0.0],
                [0.0, 1.0, 0.0],
                1.25,
            ),
        ];
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, (label, i, n, eta)) in cases.iter().enumerate() {
            let ii = array(leak(format!("i{k}")), fmt, &[3], i);
            let ni = array(leak(format!("n{k}")), fmt, &[3], n);
            let ei = scalar(leak(format!("e{k}")), fmt, *eta);
            let (iv, nv, ev) = (ii.vals.clone(), ni.vals.clone(), ei.vals[0]);
            // a few roundings of products of unit-sized terms: 4 ulp of 1
            let tol = Tol::Rel(4.0 * p2(-24));
            probes.push(probe(
                format!("reflect {label}"),
                format!("reflect(#i{k}, #n{k})"),
                F,
                reflect(&iv, &nv),
                tol,
            ));
            probes.push(probe(
                format!("refract {label}"),
                format!("refract(#i{k}, #n{k}, #e{k})"),
                F,
                refract(&iv, &nv, ev),
                tol,
            ));
            inputs.extend([ii, ni, ei]);
        }
        // faceforward with N·I = 0 keeps N; a step either way flips or keeps it
        for (k, (label, i)) in [
            ("I.N = 0", [1.0, 0.0, 0.0]),
            ("I.N = step", [1.0, s, 0.0]),
            ("I.N = -step", [1.0, -s, 0.0]),
        ]
        .iter()
        .enumerate()
        {
            let fi = array(leak(format!("fi{k}")), fmt, &[3], i);
            let n = [0.0, 1.0, 0.0];
            let d = dot(&n, &fi.vals);
            let want: Vec<f64> = n.iter().map(|x| if d > 0.0 { -x } else { *x }).collect();
            probes.push(probe(
                format!("faceforward {label}"),
                format!("faceforward(#fn, #fi{k})"),
                F,
                want,
                Tol::Units(0.0),
            ));
            inputs.push(fi);
        }
        inputs.push(array("fn", fmt, &[3], &[0.0, 1.0, 0.0]));
        run_probes("reflect/refract/faceforward", fmt, &inputs, &probes, "");
    }
}

// ---------- mod of negatives and of values past 2^24 ----------

/// mod in f64: a − b·⌊a/b⌋ with the exact remainder (in [0, b) for b > 0,
/// (b, 0] for b < 0); `mod(a, 0) = a`.
fn modulo(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        return a;
    }
    let r = a % b;
    if r != 0.0 && (r < 0.0) != (b < 0.0) {
        r + b
    } else {
        r
    }
}

#[test]
fn mod_of_negatives_and_of_values_past_2_to_the_24() {
    for fmt in FORMATS {
        let mut cases: Vec<(f64, f64)> = vec![
            (-1.0, 3.0),
            (-3.5, 2.0),
            (5.0, -3.0),
            (-7.0, -3.0),
            (-6.0, 3.0),
            (7.25, 0.0),
            (-fmt.step(), 3.0),
            (fmt.step(), -3.0),
        ];
        if fmt == F {
            // past 2^24 binary32 holds only integers (and coarser)
            cases.extend([
                (16777218.0, 7.0),
                (-16777218.0, 7.0),
                (1e10, 3.0),
                (1e10, 1000.5),
                (1.5e14, 0.75),
            ]);
        } else {
            cases.extend([(fmt.max(), 3.0), (fmt.min(), 7.0)]);
        }
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, &(a, b)) in cases.iter().enumerate() {
            let (ai, bi) = (
                scalar(leak(format!("a{k}")), fmt, a),
                scalar(leak(format!("b{k}")), fmt, b),
            );
            // a fixed argument is converted to float first
            let want = modulo(arg(ai.vals[0]), arg(bi.vals[0]));
            probes.push(probe(
                format!("mod({}, {})", ai.vals[0], bi.vals[0]),
                format!("mod(#a{k}, #b{k})"),
                F,
                vec![want],
                // correctly rounded: mod(−tiny, 3) rounds to 3 itself
                Tol::Units(0.5),
            ));
            inputs.extend([ai, bi]);
        }
        // past |a/b| = 2^47 the result is only held in [0, |b|]
        let far = if fmt == F {
            [(-3e38, 7.0), (1e30, 0.1)]
        } else {
            [(fmt.max(), fmt.step()), (fmt.min(), fmt.step())]
        };
        let first = probes.len();
        for (k, &(a, b)) in far.iter().enumerate() {
            let (ai, bi) = (
                scalar(leak(format!("fa{k}")), fmt, a),
                scalar(leak(format!("fb{k}")), fmt, b),
            );
            probes.push(probe(
                format!("mod({}, {}) held in range", ai.vals[0], bi.vals[0]),
                format!("mod(#fa{k}, #fb{k})"),
                F,
                vec![],
                Tol::None,
            ));
            inputs.extend([ai, bi]);
        }
        let (got, _) = run_probes("mod", fmt, &inputs, &probes, "");
        for (k, &(_, b)) in far.iter().enumerate() {
            let r = got[first + k][0];
            let b = f64::from(fmt.repr(b) as f32);
            assert!((0.0..=b).contains(&r), "{}: {r}", probes[first + k].label);
        }
    }
}

// ---------- noise at large and negative coordinates and across 0 ----------

#[test]
fn noise_at_large_and_negative_coordinates_and_across_0_is_in_range_and_varies() {
    for fmt in FORMATS {
        // (where, the spacing of the samples around it)
        let places: Vec<(f64, f64)> = if fmt == F {
            vec![
                (0.0, 1e-3),
                (-0.5, 0.3),
                (1e3, 0.3),
                (-1e3, 0.3),
                (1e7, 1.0),
                (-1e7, 1.0),
                (1e9, 64.0),
                (-1e9, 64.0),
            ]
        } else {
            // the fade f²(3 − 2f) is flat at lattice points: samples a
            // 256th apart (one step of fixed<16, 8>) still differ
            vec![
                (0.0, 1.0 / 256.0),
                (-0.5, 0.25),
                (fmt.max() - 4.0, 0.75),
                (fmt.min() + 4.0, 0.75),
            ]
        };
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        for (k, &(x0, d)) in places.iter().enumerate() {
            for j in 0..5 {
                let x = x0 + (f64::from(j) - 2.0) * d;
                let name = leak(format!("x{k}_{j}"));
                // each axis in turn (a diagonal where the lattice index's
                // weighted sum cancels is docs/numerics.md's open case)
                let pv = match k % 3 {
                    0 => [x, 0.5, 0.25],
                    1 => [0.5, x, 0.25],
                    _ => [0.25, 0.5, x],
                };
                let p = array(leak(format!("p{k}_{j}")), fmt, &[3], &pv);
                probes.push(probe(
                    format!("noise({x})"),
                    format!("noise(#{name})"),
                    F,
                    vec![],
                    Tol::None,
                ));
                probes.push(probe(
                    format!("noise({pv:?})"),
                    format!("noise(#p{k}_{j})"),
                    F,
                    vec![],
                    Tol::None,
                ));
                inputs.push(scalar(name, fmt, x));
                inputs.push(p);
            }
        }
        let (got, _) = run_probes("noise", fmt, &inputs, &probes, "");
        for (k, &(x0, _)) in places.iter().enumerate() {
            for dim in 0..2 {
                let vals: Vec<f64> = (0..5).map(|j| got[(k * 5 + j) * 2 + dim][0]).collect();
                assert!(
                    vals.iter().all(|v| (0.0..=1.0).contains(v)),
                    "noise around {x0} ({}D): {vals:?}",
                    if dim == 0 { 1 } else { 3 }
                );
                // the lattice hash is an integer hash of the cell coordinates'
                // bits, so noise varies at every magnitude (docs/builtins.md)
                assert!(
                    vals.iter().any(|v| *v != vals[0]),
                    "noise around {x0} ({}D) is constant: {vals:?}",
                    if dim == 0 { 1 } else { 3 }
                );
                if k == 0 {
                    // continuous across 0: neighbouring samples close
                    let jump = vals
                        .windows(2)
                        .map(|w| (w[1] - w[0]).abs())
                        .fold(0.0, f64::max);
                    assert!(jump < 0.05, "noise across 0 jumps by {jump}: {vals:?}");
                }
            }
        }
    }
}

// ---------- matrix inverses: ill-conditioned, badly scaled, singular ----------

/// The inverse by Gauss-Jordan with partial pivoting in f64 (the matrix is
/// row-major, n × n); `None` when singular.
fn inverse(m: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row = m[i * n..(i + 1) * n].to_vec();
            row.extend((0..n).map(|j| if i == j { 1.0 } else { 0.0 }));
            row
        })
        .collect();
    for c in 0..n {
        let p = (c..n).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        if a[p][c] == 0.0 {
            return None;
        }
        a.swap(c, p);
        let pv = a[c][c];
        for v in a[c].iter_mut() {
            *v /= pv;
        }
        for r in 0..n {
            if r != c {
                let f = a[r][c];
                let pivot_row = a[c].clone();
                for (v, pr) in a[r].iter_mut().zip(pivot_row) {
                    *v -= f * pr;
                }
            }
        }
    }
    Some(a.iter().flat_map(|row| row[n..].to_vec()).collect())
}

/// The ∞-norm condition number.
fn condition(m: &[f64], inv: &[f64], n: usize) -> f64 {
    let norm = |a: &[f64]| {
        (0..n)
            .map(|i| a[i * n..(i + 1) * n].iter().map(|x| x.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    norm(m) * norm(inv)
}

#[test]
fn inverses_of_ill_conditioned_badly_scaled_and_singular_matrices() {
    for fmt in FORMATS {
        let hilbert: Vec<f64> = (0..16)
            .map(|k| 1.0 / f64::from(k / 4 + k % 4 + 1))
            .collect();
        let s = if fmt == F { 1e-20 } else { fmt.step() };
        let big = if fmt == F { 1e20 } else { fmt.max() };
        let mut cases: Vec<(&str, usize, Vec<f64>)> = vec![
            ("Hilbert 4x4", 4, hilbert),
            // rows and columns of very different scales, well conditioned
            // once the rows are equilibrated
            (
                "badly scaled",
                3,
                vec![s, 2.0 * s, 0.0, 3.0, 4.0, 0.0, 0.0, 0.0, big],
            ),
            // exactly singular: the third row is the sum of the first two
            (
                "singular (rank 2)",
                3,
                vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 5.0, 7.0, 9.0],
            ),
            (
                "singular (a zero row)",
                3,
                vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 7.0, 8.0, 9.0],
            ),
        ];
        if fmt == F {
            cases.push((
                "a rotation scaled by 1e-30",
                2,
                vec![0.6e-30, -0.8e-30, 0.8e-30, 0.6e-30],
            ));
        }
        let mut inputs = Vec::new();
        let mut probes = Vec::new();
        let mut conds = Vec::new();
        for (k, (label, n, m)) in cases.iter().enumerate() {
            let input = array(leak(format!("m{k}")), fmt, &[*n, *n], m);
            let entries: Vec<f64> = input.vals.iter().map(|&v| arg(v)).collect();
            let singular = label.starts_with("singular");
            let (want, tol) = if singular {
                (vec![0.0; n * n], Tol::Units(0.0))
            } else {
                let inv = inverse(&entries, *n).expect("invertible");
                // the rows equilibrated, as the inverse does: the condition
                // that bounds its error, whatever the rows' scales
                let eq: Vec<f64> = entries
                    .chunks(*n)
                    .flat_map(|row| {
                        let m = row.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                        row.iter().map(move |x| x / m).collect::<Vec<_>>()
                    })
                    .collect();
                let c = condition(&eq, &inverse(&eq, *n).expect("invertible"), *n);
                conds.push((label, c));
                // binary32 elimination: about n·κ roundings of each entry
                (inv, Tol::Each(4.0 * *n as f64 * c))
            };
            probes.push(probe(
                format!("{label}: 1 / m"),
                format!("1 / #m{k}"),
                F,
                want,
                tol,
            ));
            inputs.push(input);
        }
        run_probes("matrix inverses", fmt, &inputs, &probes, "");
        for (label, c) in conds {
            eprintln!(
                "MEASURED | matrix inverses | {} | {label}: condition number {c:.3e}",
                fmt.ty()
            );
        }
    }
}

// ---------- scenes: the light horizon, a spotlight without a soft edge ----------

/// Renders `text` in the pipeline (tracing pixel `at`) and in the reference.
fn scene_both(
    text: &str,
    shaders: &[(&str, &str)],
    at: (u32, u32),
) -> (RenderOutput, pfman_ref::Image) {
    let frame = traced(text, shaders, at);
    let (scene, _) = common::scene_named("suite.rib", text);
    let image = pfman_ref::render(&scene, &common::shader_set(shaders)).expect("reference renders");
    (frame, image)
}

/// Inside `illuminance` with the inclusive cone (N, π/2), lights exactly at
/// the horizon: L·N = 0, the cosine divided by |L| and by L·L, with the
/// normal and the light direction held in format `T`. Prints the number of
/// lights counted, the sums, and diffuse, specular and phong's red.
fn horizon_shader(ty: &str) -> String {
    format!(
        "surface horizon(float px_rc_n[3], float px_rc_i[3], float px_rc_p[3],
                 float px_rc_l[3], float px_rc_ci[3], float px_rc_oi[3]) {{
    float count = 0;
    float c = 0;
    float q = 0;
    {ty} nn[3] = px_rc_n;
    illuminance(px_rc_p, px_rc_n, 1.5707963267948966) {{
        {ty} ll[3] = normalize(px_rc_l);
        float d = nn * ll;
        count += 1;
        c += d;
        q += d / length(px_rc_l) + d / (px_rc_l * px_rc_l);
    }}
    float df[3] = diffuse(nn);
    float sp[3] = specular(nn, -px_rc_i, 0.1);
    float ph[3] = phong(nn, -px_rc_i, 20);
    printf(\"%f|%f|%f|%f|%f|%f\\n\", count, c, q, df[0], sp[0], ph[0]);
    px_rc_oi = {{1, 1, 1}};
    px_rc_ci = {{count / 2, 0.5 + df[0] + c, 0.5 * sp[0] + 0.5 * ph[0]}};
}}
"
    )
}

#[test]
fn lights_exactly_at_the_horizon_count_and_give_zero_not_nan() {
    // a distant light along +x and a point light in the polygon's plane:
    // L·N = 0 exactly at every pixel, inside the inclusive cone
    let text = "Format 16 16 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nWorldBegin\n\
                LightSource \"distantlight\" 1 \"from\" [0 0 0] \"to\" [1 0 0]\n\
                LightSource \"pointlight\" 2 \"from\" [10 0 0] \"intensity\" [100]\n\
                Surface \"horizon\"\n\
                Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0]\nWorldEnd\n";
    for fmt in FORMATS {
        let shader = horizon_shader(&fmt.ty());
        let (frame, image) = scene_both(text, &[("horizon.pf", &shader)], (8, 8));
        let line = frame
            .debug_trace
            .first()
            .map(|l| {
                l.split_once(") ")
                    .map_or(l.as_str(), |(_, t)| t)
                    .to_string()
            })
            .unwrap_or_else(|| panic!("{}: no trace", fmt.ty()));
        let v: Vec<f64> = line
            .split('|')
            .map(|w| w.trim().parse().expect("a number"))
            .collect();
        assert_eq!(v.len(), 6, "{line}");
        assert_eq!(
            v[0],
            2.0,
            "{}: both lights count at the horizon: {line}",
            fmt.ty()
        );
        assert_eq!(&v[1..4], &[0.0, 0.0, 0.0], "{}: {line}", fmt.ty());
        assert!(v.iter().all(|x| x.is_finite()), "{line}");
        assert!(
            (0.0..=1.0).contains(&v[4]) && (0.0..=1.0).contains(&v[5]),
            "{line}"
        );
        assert_eq!(frame.stats.nonfinite_pixels, 0);
        let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
        eprintln!(
            "MEASURED | light horizon | {} | count {} d {} q {} diffuse {} specular {} phong {}; image {}/255 from the reference over {} pixels",
            fmt.ty(),
            v[0],
            v[1],
            v[2],
            v[3],
            v[4],
            v[5],
            c.max_diff,
            c.compared
        );
        assert!(c.compared > 100, "{}", c.compared);
        assert!(
            c.max_diff <= 1,
            "{}: {}/255 at {:?}",
            fmt.ty(),
            c.max_diff,
            c.worst
        );
    }
}

#[test]
fn a_spotlight_with_a_zero_cone_delta_has_a_hard_edge_like_the_reference() {
    // the spotlight's smoothstep(cos outside, cos inside, cos) has equal
    // edges: a step at the cone
    let text = "Format 32 32 1\nProjection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\nWorldBegin\n\
                LightSource \"spotlight\" 1 \"from\" [0 0 -3] \"to\" [0 0 0] \"intensity\" [9]\n\
                \x20 \"coneangle\" [0.3] \"conedeltaangle\" [0]\n\
                Surface \"matte\"\n\
                Polygon \"P\" [-3 -3 0  3 -3 0  3 3 0  -3 3 0]\nWorldEnd\n";
    let (frame, image) = scene_both(text, &[], (16, 16));
    assert_eq!(frame.stats.nonfinite_pixels, 0);
    let rgb = image.to_rgb8();
    let lit = rgb.chunks(3).filter(|p| p[0] > 100).count();
    let dark = rgb.chunks(3).filter(|p| p[0] == 0).count();
    assert!(lit > 50 && dark > 50, "{lit} lit, {dark} dark");
    // the edge is hard: no pixel between (beyond the edge's own pixels,
    // where the pipeline and the reference may fall either side)
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    let differing = rgb
        .chunks(3)
        .zip(frame.rgb8.chunks(3))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 1))
        .count();
    eprintln!(
        "MEASURED | spotlight, zero cone delta | float | {differing} of 1024 pixels differ by more than 1/255 (the edge), largest {}/255; {lit} lit, {dark} dark",
        c.max_diff
    );
    // the edge is a circle of radius 3·tan(0.3) ≈ 0.93 units, about 30
    // pixels around: at most those may fall the other way
    assert!(differing <= 12, "{differing} pixels differ");
}

// ---------- scenes: far from the eye, scaled by 1e20 and 1e-20 ----------

/// A plastic sphere over a matte floor under a distant light, everything
/// (the eye's distance and the light's `from` and `to` too: points 5e20 away
/// cannot hold offsets of 1) scaled by `k`; the image does not depend on `k`.
fn scaled_world(k: &str, distance: &str, fov: &str) -> String {
    format!(
        "Format 32 32 1\nProjection \"perspective\" \"fov\" [{fov}]\nTranslate 0 0 {distance}\nWorldBegin\n\
         Scale {k} {k} {k}\n\
         LightSource \"distantlight\" 1 \"from\" [-1 1 -2] \"to\" [0 0 0]\n\
         LightSource \"ambientlight\" 2 \"intensity\" [0.1]\n\
         Surface \"plastic\"\nSphere 1 -1 1 360\n\
         Surface \"matte\"\nPolygon \"P\" [-3 -1 -3  3 -1 -3  3 -1 3  -3 -1 3]\nWorldEnd\n"
    )
}

#[test]
fn scenes_far_from_the_eye_and_scaled_by_1e20_and_1e_minus_20_shade_like_the_reference() {
    let unit = {
        let (frame, _) = scene_both(&scaled_world("1", "5", "40"), &[], (16, 16));
        frame.rgb8
    };
    for (label, k, distance, fov) in [
        ("scale 1e20", "1e20", "5e20", "40"),
        ("scale 1e-20", "1e-20", "5e-20", "40"),
        ("a sphere 1e6 from the eye", "1", "1e6", "0.0002"),
        ("a sphere 1e7 from the eye", "1", "1e7", "0.00002"),
    ] {
        let (frame, image) = scene_both(&scaled_world(k, distance, fov), &[], (16, 16));
        assert_eq!(frame.stats.nonfinite_pixels, 0, "{label}");
        let lit = frame.rgb8.iter().filter(|&&c| c > 40).count();
        assert!(lit > 100, "{label}: dark ({lit} channels lit)");
        let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
        // and, at 1e±20, against the unscaled scene's image
        let same = frame
            .rgb8
            .iter()
            .zip(unit.iter())
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap_or(0);
        eprintln!(
            "MEASURED | {label} | float | {}/255 from the reference over {} pixels; {same}/255 from the unscaled scene",
            c.max_diff, c.compared
        );
        assert!(c.compared > 300, "{label}: {}", c.compared);
        assert!(
            c.max_diff <= 2,
            "{label}: {}/255 at {:?}",
            c.max_diff,
            c.worst
        );
        if k != "1" {
            assert!(same <= 2, "{label}: {same}/255 from the unscaled image");
        }
    }
}
