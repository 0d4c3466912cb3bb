//! Automatic `fixed` formats (docs/language.md, R-AUTO-*): on test scenes the
//! simulated outputs of the `auto*` shaders stay within the analysis' bound of
//! the baseline (the same shader with every bare `fixed` read as `float`), the
//! bound meets the requested one, and the chosen formats cost no more cycles than
//! the cheapest single explicit format that meets the same bound (found by
//! search; `--nocapture` prints the table of docs/accuracy.md).

use std::collections::BTreeMap;

use pfman_codegen::{
    CompiledUnit, ContextLayout, EmitOptions, Lights, UniformArgs, compile_shader, find_function,
};
use pfman_hir::{Database, Program, SourceFile};
use pfman_sim::{FloatFmt, Preset, Region, RunOptions, num};

fn unit(db: &Database, src: &str, name: &str) -> CompiledUnit {
    let f = SourceFile::new(db, format!("{name}.pf"), src.into());
    let p = Program::new(db, vec![f]);
    let i = find_function(db, f, name).expect("function");
    match compile_shader(db, p, f, i) {
        Ok(u) => u,
        Err(ds) => panic!("{:?}", ds.iter().map(|d| &d.message).collect::<Vec<_>>()),
    }
}

/// The baseline: every bare `fixed` read as `float`.
fn baseline(src: &str) -> String {
    let mut out = String::new();
    let mut rest = src;
    while let Some(i) = rest.find("fixed") {
        let after = &rest[i + 5..];
        let word_start = i == 0 || !rest.as_bytes()[i - 1].is_ascii_alphanumeric();
        if word_start && !after.trim_start().starts_with('<') {
            let before = &rest[..i];
            // `unsigned fixed` / `signed fixed` read as float drop the sign
            let before = before
                .strip_suffix("unsigned ")
                .or_else(|| before.strip_suffix("signed "))
                .unwrap_or(before);
            out.push_str(before);
            out.push_str("float");
        } else {
            out.push_str(&rest[..i + 5]);
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

/// A small deterministic generator (xorshift).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

const PES: usize = 256;

/// Runs `u`'s stream under `lights` on PES pixels of random normals, view
/// directions and colors; returns px_rc_ci and px_rc_oi per pixel.
fn shade(u: &CompiledUnit, args: &UniformArgs, lights: &Lights<'_>, seed: u64) -> Vec<[f64; 6]> {
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut opts = EmitOptions {
        lights: lights.clone(),
        ..EmitOptions::default()
    };
    let e = u
        .emit_with(args, &layout, &preset, &mut opts)
        .expect("emits");
    let mut r = Region::new(&preset, (0, 0));
    let mut rng = Rng(seed);
    let put = |r: &mut Region, pe: usize, name: &str, v: [f64; 3]| {
        for (k, f) in layout.fields[name].iter().enumerate() {
            r.write(pe, *f, num::f64_to_float(v[k], FloatFmt::SINGLE));
        }
    };
    for pe in 0..PES {
        let mut n = [rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-3);
        n.iter_mut().for_each(|x| *x /= l);
        put(&mut r, pe, "px_rc_n", n);
        put(
            &mut r,
            pe,
            "px_rc_i",
            [rng.next() - 0.5, rng.next() - 0.5, 1.0],
        );
        put(&mut r, pe, "px_rc_p", [0.0, 0.0, 5.0]);
        put(&mut r, pe, "px_rc_cs", [rng.next(), rng.next(), rng.next()]);
        put(&mut r, pe, "px_rc_os", [rng.next(), rng.next(), 1.0]);
    }
    pfman_sim::run(&e.stream, &mut r, &RunOptions::default()).expect("runs");
    (0..PES)
        .map(|pe| {
            let mut o = [0.0; 6];
            for k in 0..3 {
                let ci = layout.fields["px_rc_ci"][k];
                let oi = layout.fields["px_rc_oi"][k];
                o[k] = num::to_f64(r.read(pe, ci), ci.fmt);
                o[3 + k] = num::to_f64(r.read(pe, oi), oi.fmt);
            }
            o
        })
        .collect()
}

fn cycles(u: &CompiledUnit, args: &UniformArgs, lights: &Lights<'_>) -> (u64, u32) {
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let mut opts = EmitOptions {
        lights: lights.clone(),
        ..EmitOptions::default()
    };
    let e = u
        .emit_with(args, &layout, &preset, &mut opts)
        .expect("emits");
    let c = e
        .stream
        .instrs
        .iter()
        .map(|i| pfman_sim::cost::cost(i, &preset))
        .sum();
    (c, e.stats.peak_bits)
}

struct Case {
    file: &'static str,
    name: &'static str,
    src: &'static str,
}

const CASES: &[Case] = &[
    Case {
        file: "automatte",
        name: "automatte",
        src: include_str!("../../../fixtures/autofix/automatte.pf"),
    },
    Case {
        file: "autoplastic",
        name: "autoplastic",
        src: include_str!("../../../fixtures/autofix/autoplastic.pf"),
    },
    Case {
        file: "autometal",
        name: "autometal",
        src: include_str!("../../../fixtures/autofix/autometal.pf"),
    },
];

fn scenes() -> Vec<UniformArgs> {
    let mut a = UniformArgs::new();
    a.insert("from".into(), vec![0.0, 0.0, 0.0]);
    a.insert("to".into(), vec![0.0, 0.0, 1.0]);
    let mut b = UniformArgs::new();
    b.insert("from".into(), vec![1.0, 1.0, 0.0]);
    b.insert("to".into(), vec![0.0, 0.0, 1.0]);
    b.insert("intensity".into(), vec![0.7]);
    vec![a, b]
}

#[test]
fn simulated_outputs_stay_within_the_bound_of_the_float_baseline() {
    let db = Database::new();
    let dist = unit(
        &db,
        include_str!("../../../fixtures/shaders/distantlight.pf"),
        "distantlight",
    );
    let amb = unit(
        &db,
        include_str!("../../../fixtures/shaders/ambientlight.pf"),
        "ambientlight",
    );
    let mut amb_args = UniformArgs::new();
    amb_args.insert("intensity".into(), vec![0.2]);
    for case in CASES {
        let auto = unit(&db, case.src, case.name);
        assert!(auto.has_auto(), "{}", case.file);
        let base_src = baseline(case.src);
        let base = unit(&db, &base_src, case.name);
        assert!(!base.has_auto());
        for (si, largs) in scenes().into_iter().enumerate() {
            let lights = Lights {
                lights: vec![(&dist, largs.clone()), (&amb, amb_args.clone())],
            };
            let args = UniformArgs::new();
            let inst = auto.instance_of(&args, &lights, true);
            let layout = ContextLayout::standard();
            let preset = Preset::pixelflow();
            let bound = pfman_codegen::autofix::DEFAULT_MAX_ERROR;
            let chosen = auto
                .choose_formats(&inst, &args, &layout, &preset, &lights, bound)
                .expect("formats are chosen");
            assert!(
                chosen.error <= bound,
                "{}: {} > {bound}",
                case.file,
                chosen.error
            );
            let got = shade(&auto, &args, &lights, 7 + si as u64);
            let want = shade(&base, &args, &lights, 7 + si as u64);
            let mut worst = 0f64;
            for (g, w) in got.iter().zip(&want) {
                for k in 0..6 {
                    worst = worst.max((g[k] - w[k]).abs());
                }
            }
            println!(
                "{} scene {si}: largest simulated difference {worst:.3e}, the analysis' bound {:.3e}",
                case.file, chosen.error
            );
            assert!(
                worst <= chosen.error,
                "{} scene {si}: simulated difference {worst} exceeds the analysis' bound {}",
                case.file,
                chosen.error
            );
        }
    }
}

#[test]
fn per_value_formats_cost_no_more_than_the_best_single_format() {
    let db = Database::new();
    let dist = unit(
        &db,
        include_str!("../../../fixtures/shaders/distantlight.pf"),
        "distantlight",
    );
    let largs = scenes().remove(0);
    let lights = Lights {
        lights: vec![(&dist, largs)],
    };
    let args = UniformArgs::new();
    let layout = ContextLayout::standard();
    let preset = Preset::pixelflow();
    let bound = pfman_codegen::autofix::DEFAULT_MAX_ERROR;
    for case in CASES {
        let auto = unit(&db, case.src, case.name);
        let inst = auto.instance_of(&args, &lights, true);
        let chosen = auto
            .choose_formats(&inst, &args, &layout, &preset, &lights, bound)
            .expect("chosen");
        // the cheapest single format (one size and exponent for every value)
        // that holds every range and meets the bound, by search
        let ranges = auto.auto_ranges(&inst);
        let signed = ranges.iter().any(|v| v.signed);
        let mut single = None;
        'search: for frac in 0..48 {
            let Some(widest) = ranges
                .iter()
                .filter_map(|v| pfman_hir::autofix::format_for(v.lo, v.hi, signed, frac))
                .max_by_key(|f| f.size)
            else {
                continue;
            };
            let formats: BTreeMap<_, _> = ranges.iter().map(|v| (v.local, widest)).collect();
            if auto.error_with(&inst, &formats) <= bound {
                single = Some((widest, auto.with_formats(&formats)));
                break 'search;
            }
        }
        let (fmt, single) = single.expect("some single format meets the bound");
        let (sc, sb) = cycles(&single, &args, &lights);
        let (float_c, float_b) = cycles(&unit(&db, &baseline(case.src), case.name), &args, &lights);
        println!(
            "| `{}` | {} / {} | {} / {} ({fmt}) | {} / {} |",
            case.file, float_c, float_b, sc, sb, chosen.cycles, chosen.peak_bits
        );
        for r in &chosen.rows {
            println!(
                "  {} [{}, {}] {} share {:.2}",
                r.name, r.lo, r.hi, r.format, r.share
            );
        }
        assert!(
            chosen.cycles <= sc,
            "{}: {} cycles > {sc}",
            case.file,
            chosen.cycles
        );
        assert!(
            chosen.peak_bits <= sb,
            "{}: {} bits > {sb}",
            case.file,
            chosen.peak_bits
        );
        let _ = float_b;
    }
}
