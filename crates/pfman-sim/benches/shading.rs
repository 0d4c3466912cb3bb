//! The simulator benchmark: a representative shading stream (a few hundred fixed and
//! float instructions) over the 8,192-PE `pixelflow` array, timed three ways in one
//! run: the fast executor, a bare vectorized loop doing the same arithmetic on the
//! same values held in plain typed arrays (the host's limit: no bit fields, no
//! enable masks), and the reference interpreter. After criterion's measurements it
//! prints the three ratios: fast ÷ bare speed, fast ÷ reference speed, and the
//! real-time ratio (simulated time at the preset clock ÷ wall time).

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use pfman_sim::reference::{RefState, run_on};
use pfman_sim::*;

const F32: FloatFmt = FloatFmt::SINGLE;
const FX: FixedFmt = FixedFmt::s(15, 12);

fn ff(i: u32) -> Field {
    Field::float(i * 32, F32)
}
fn fx(i: u32) -> Field {
    Field::fixed(1024 + i * 16, FX)
}

/// A Phong-like mix: float vector arithmetic (mul, add, sub, div, sqrt, min, max),
/// fixed arithmetic at s.fixed<15,12> (add, sub, mul with rounding, max), conversions
/// both ways, compares and selects; ~300 instructions.
fn shading_stream() -> Stream {
    use Instr::*;
    let mut v = Vec::new();
    let bin = |op, d, a: Field, b: Field| Bin {
        op,
        d,
        a: a.into(),
        b: b.into(),
    };
    // varying inputs from the linear evaluator
    for i in 0..8 {
        v.push(Lin {
            d: fx(i),
            coef: [
                Imm::real(0.01 * (i as f64 + 1.0)),
                Imm::real(-0.02 * (i as f64 + 0.5)),
                Imm::real(0.3 * i as f64 - 1.0),
            ],
        });
        v.push(Cvt {
            d: ff(i),
            a: fx(i).into(),
            mode: CvtMode::Round,
        });
    }
    for r in 0..14u32 {
        let o = r % 4;
        // float: normalize-ish and dot products
        v.push(bin(BinOp::Mul, ff(8), ff(o), ff(o + 1)));
        v.push(bin(BinOp::Mul, ff(9), ff(o + 2), ff(o + 3)));
        v.push(bin(BinOp::Add, ff(10), ff(8), ff(9)));
        v.push(bin(BinOp::Mul, ff(11), ff(o + 4), ff(o + 4)));
        v.push(bin(BinOp::Add, ff(11), ff(11), ff(10)));
        v.push(Un {
            op: UnOp::Abs,
            d: ff(12),
            a: ff(11).into(),
        });
        v.push(Un {
            op: UnOp::Sqrt,
            d: ff(12),
            a: ff(12).into(),
        });
        v.push(bin(BinOp::Add, ff(13), ff(12), ff(o)));
        v.push(bin(BinOp::Div, ff(13), ff(10), ff(13)));
        v.push(bin(BinOp::Sub, ff(14), ff(13), ff(o + 1)));
        v.push(bin(BinOp::Max, ff(14), ff(14), ff(o + 2)));
        v.push(bin(BinOp::Min, ff(15), ff(14), ff(o + 3)));
        v.push(Cmp {
            op: CmpOp::Lt,
            d: Field::flag(1500),
            a: ff(15).into(),
            b: ff(o).into(),
        });
        v.push(Sel {
            d: ff(o + 4),
            c: Field::flag(1500).into(),
            a: ff(15).into(),
            b: ff(14).into(),
        });
        // fixed: accumulate in s.fixed<15,12>
        v.push(bin(BinOp::Mul, fx(8), fx(o), fx(o + 1)));
        v.push(bin(BinOp::Add, fx(9), fx(8), fx(o + 2)));
        v.push(bin(BinOp::Sub, fx(10), fx(9), fx(o + 3)));
        v.push(bin(BinOp::Max, fx(11), fx(10), fx(o)));
        v.push(bin(BinOp::Mul, fx(12), fx(11), fx(o + 4)));
        v.push(Cvt {
            d: fx(o + 1),
            a: ff(15).into(),
            mode: CvtMode::Round,
        });
        v.push(Cvt {
            d: ff(o),
            a: fx(12).into(),
            mode: CvtMode::Round,
        });
    }
    Stream::new(v)
}

/// The bare baseline: every field as a plain `Vec<f32>` or `Vec<i32>` (stored
/// values of the 16-bit fixed format; their exact products fit an `i32`), every
/// instruction one simple loop over slices with the same rounding and saturation;
/// no bit fields, no enable masks, no copies.
struct Bare {
    f: Vec<Vec<f32>>,
    x: Vec<Vec<i32>>,
    flag: Vec<bool>,
    cols: usize,
}

#[inline(always)]
fn rnd_sat(v: i32, k: u32) -> i32 {
    // round v / 2^k to nearest even, saturate to s.fixed<15,·>
    let q = v >> k;
    let rem = v & ((1 << k) - 1);
    let half = 1 << (k - 1);
    let up = (rem > half) | ((rem == half) & (q & 1 == 1));
    (q + up as i32).clamp(-32768, 32767)
}

fn fidx(f: &Field) -> usize {
    (f.addr / 32) as usize
}
fn xidx(f: &Field) -> usize {
    ((f.addr - 1024) / 16) as usize
}

/// `v[d][i] = f(v[a][i], v[b][i])` over slices, whatever the aliasing.
fn apply2<T: Copy + Default>(
    v: &mut [Vec<T>],
    d: usize,
    a: usize,
    b: usize,
    f: impl Fn(T, T) -> T,
) {
    let mut out = std::mem::take(&mut v[d]);
    match (d == a, d == b) {
        (false, false) => {
            for ((o, &p), &q) in out.iter_mut().zip(&v[a]).zip(&v[b]) {
                *o = f(p, q);
            }
        }
        (true, false) => {
            for (o, &q) in out.iter_mut().zip(&v[b]) {
                *o = f(*o, q);
            }
        }
        (false, true) => {
            for (o, &p) in out.iter_mut().zip(&v[a]) {
                *o = f(p, *o);
            }
        }
        (true, true) => {
            for o in out.iter_mut() {
                *o = f(*o, *o);
            }
        }
    }
    v[d] = out;
}

fn fmin(p: f32, q: f32) -> f32 {
    if p.is_nan() {
        q
    } else if q.is_nan() || p < q {
        p
    } else if q < p {
        q
    } else if p.is_sign_negative() {
        p
    } else {
        q
    }
}

fn fmax(p: f32, q: f32) -> f32 {
    if p.is_nan() {
        q
    } else if q.is_nan() || p > q {
        p
    } else if q > p {
        q
    } else if p.is_sign_positive() {
        p
    } else {
        q
    }
}

impl Bare {
    fn new(pes: usize, cols: usize) -> Bare {
        Bare {
            f: vec![vec![0.0; pes]; 16],
            x: vec![vec![0; pes]; 16],
            flag: vec![false; pes],
            cols,
        }
    }
    fn run(&mut self, s: &Stream) {
        for ins in &s.instrs {
            self.step(ins);
        }
    }
    fn step(&mut self, ins: &Instr) {
        let fa = |o: &Operand| o.field().map_or(0, fidx);
        let xa = |o: &Operand| o.field().map_or(0, xidx);
        match ins {
            Instr::Lin { d, coef } => {
                let k: Vec<i64> = coef
                    .iter()
                    .map(|c| match c.value {
                        ImmValue::Real(r) => (r * 4096.0).round_ties_even() as i64,
                        _ => 0,
                    })
                    .collect();
                let cols = self.cols;
                for (pe, o) in self.x[xidx(d)].iter_mut().enumerate() {
                    let (x, y) = ((pe % cols) as i64, (pe / cols) as i64);
                    *o = (k[0] * x + k[1] * y + k[2]).clamp(-32768, 32767) as i32;
                }
            }
            Instr::Cvt { d, a, .. } => {
                if d.fmt.is_float() {
                    let (out, src) = (&mut self.f[fidx(d)], &self.x[xa(a)]);
                    for (o, &v) in out.iter_mut().zip(src) {
                        *o = v as f32 * (1.0 / 4096.0);
                    }
                } else {
                    let (out, src) = (&mut self.x[xidx(d)], &self.f[fa(a)]);
                    for (o, &v) in out.iter_mut().zip(src) {
                        *o = (v as f64 * 4096.0)
                            .round_ties_even()
                            .clamp(-32768.0, 32767.0) as i32;
                    }
                }
            }
            Instr::Un { op, d, a } => {
                let sqrt = *op == UnOp::Sqrt;
                let (d, a) = (fidx(d), fa(a));
                apply2(
                    &mut self.f,
                    d,
                    a,
                    a,
                    |v, _| if sqrt { v.sqrt() } else { v.abs() },
                );
            }
            Instr::Bin { op, d, a, b } if d.fmt.is_float() => {
                let (d, a, b) = (fidx(d), fa(a), fa(b));
                match op {
                    BinOp::Add => apply2(&mut self.f, d, a, b, |p, q| p + q),
                    BinOp::Sub => apply2(&mut self.f, d, a, b, |p, q| p - q),
                    BinOp::Mul => apply2(&mut self.f, d, a, b, |p, q| p * q),
                    BinOp::Div => apply2(&mut self.f, d, a, b, |p, q| p / q),
                    BinOp::Min => apply2(&mut self.f, d, a, b, fmin),
                    _ => apply2(&mut self.f, d, a, b, fmax),
                }
            }
            Instr::Bin { op, d, a, b } => {
                let (d, a, b) = (xidx(d), xa(a), xa(b));
                match op {
                    BinOp::Mul => apply2(&mut self.x, d, a, b, |p, q| rnd_sat(p * q, 12)),
                    BinOp::Add => apply2(&mut self.x, d, a, b, |p, q| (p + q).clamp(-32768, 32767)),
                    BinOp::Sub => apply2(&mut self.x, d, a, b, |p, q| (p - q).clamp(-32768, 32767)),
                    _ => apply2(&mut self.x, d, a, b, |p, q| p.max(q)),
                }
            }
            Instr::Cmp { a, b, .. } => {
                let (a, b) = (&self.f[fa(a)], &self.f[fa(b)]);
                for ((o, &p), &q) in self.flag.iter_mut().zip(a).zip(b) {
                    *o = p < q;
                }
            }
            Instr::Sel { d, a, b, .. } => {
                let (d, a, b) = (fidx(d), fa(a), fa(b));
                let mut out = std::mem::take(&mut self.f[d]);
                for (i, o) in out.iter_mut().enumerate() {
                    let (p, q) = (
                        if a == d { *o } else { self.f[a][i] },
                        if b == d { *o } else { self.f[b][i] },
                    );
                    *o = if self.flag[i] { p } else { q };
                }
                self.f[d] = out;
            }
            _ => {}
        }
    }
}

fn canon(x: f32) -> u64 {
    if x.is_nan() {
        0x7fc0_0000
    } else {
        x.to_bits() as u64
    }
}

/// The bare loop computes exactly what the simulator computes.
fn check_same(stream: &Stream, preset: &Preset) {
    let (region, _) = run_fresh(stream, preset, (0, 0), &RunOptions::default()).unwrap();
    let mut bare = Bare::new(preset.pes(), preset.cols as usize);
    bare.run(stream);
    for i in 0..16 {
        for pe in 0..preset.pes() {
            assert_eq!(
                region.read(pe, ff(i)),
                canon(bare.f[i as usize][pe]),
                "float field {i} pe {pe}"
            );
            let want = (bare.x[i as usize][pe] as u64) & 0xffff;
            assert_eq!(region.read(pe, fx(i)), want, "fixed field {i} pe {pe}");
        }
    }
}

fn median_ns(group: &str, id: &str) -> Option<f64> {
    // `cargo bench` runs this from the package directory; the workspace target
    // directory is two levels up (or wherever CARGO_TARGET_DIR says).
    let roots = [
        std::env::var("CARGO_TARGET_DIR")
            .map(|d| format!("{d}/criterion"))
            .unwrap_or_default(),
        "../../target/criterion".into(),
        "target/criterion".into(),
    ];
    for r in roots.iter().filter(|r| !r.is_empty()) {
        let p = format!("{r}/{group}/{id}/new/estimates.json");
        if let Ok(t) = std::fs::read_to_string(&p) {
            let v: serde_json::Value = serde_json::from_str(&t).ok()?;
            return v["median"]["point_estimate"].as_f64();
        }
    }
    None
}

fn main() {
    let preset = Preset::pixelflow();
    let stream = shading_stream();
    check_same(&stream, &preset);
    let cycles: u64 = stream.instrs.iter().map(|i| cost(i, &preset)).sum();
    let fixed = stream
        .instrs
        .iter()
        .filter(|i| i.dest().is_some_and(|d| !d.fmt.is_float()))
        .count();
    println!(
        "stream: {} instructions ({} into fixed fields), {} cycles = {:.1} us simulated on {}",
        stream.instrs.len(),
        fixed,
        cycles,
        cycles as f64 / preset.clock_hz as f64 * 1e6,
        preset
    );
    let mut c = Criterion::default()
        .configure_from_args()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    {
        let mut g = c.benchmark_group("shading");
        g.sample_size(20);
        let mut region = Region::new(&preset, (0, 0));
        g.bench_function("fast", |b| {
            b.iter(|| run(black_box(&stream), &mut region, &RunOptions::default()).unwrap())
        });
        let mut bare = Bare::new(preset.pes(), preset.cols as usize);
        g.bench_function("bare", |b| b.iter(|| bare.run(black_box(&stream))));
        g.sample_size(10);
        let mut st = RefState::new(&preset, (0, 0));
        g.bench_function("reference", |b| {
            b.iter(|| run_on(black_box(&stream), &mut st).unwrap())
        });
        g.finish();
    }
    c.final_summary();
    // The machine may be shared: also time fast and bare alternately, so that both
    // see the same load, and report that ratio too.
    let mut region = Region::new(&preset, (0, 0));
    let mut bare = Bare::new(preset.pes(), preset.cols as usize);
    let (mut tf, mut tb) = (Vec::new(), Vec::new());
    for _ in 0..40 {
        let t = std::time::Instant::now();
        run(black_box(&stream), &mut region, &RunOptions::default()).unwrap();
        tf.push(t.elapsed().as_secs_f64());
        let t = std::time::Instant::now();
        bare.run(black_box(&stream));
        tb.push(t.elapsed().as_secs_f64());
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (mf, mb) = (med(&mut tf), med(&mut tb));
    println!(
        "interleaved medians (40 runs each): fast {:.3} ms, bare {:.3} ms, speed vs bare {:.2}",
        mf * 1e3,
        mb * 1e3,
        mb / mf
    );
    match (
        median_ns("shading", "fast"),
        median_ns("shading", "bare"),
        median_ns("shading", "reference"),
    ) {
        (Some(f), Some(b), Some(r)) => {
            println!(
                "median wall time per stream: fast {:.3} ms, bare {:.3} ms, reference {:.1} ms",
                f / 1e6,
                b / 1e6,
                r / 1e6
            );
            println!("speed vs bare vectorized loop: {:.2} (goal >= 0.5)", b / f);
            println!(
                "speed vs reference interpreter: {:.1}x (goal >= 20x)",
                r / f
            );
            let sim_ns = cycles as f64 / preset.clock_hz as f64 * 1e9;
            println!("real-time ratio (simulated / wall): {:.3}", sim_ns / f);
        }
        _ => println!("(ratios need criterion's estimates.json; run with `cargo bench`)"),
    }
}
