//! The built-in library in f64, with stable behaviour at the edges:
//!
//! | function | edge rule |
//! |---|---|
//! | `sqrt(x)` | 0 for `x < 0` |
//! | `acos(x)`, `asin(x)` | `x` clamped to [−1, 1] first |
//! | `pow(x, y)` | `pow(0, 0) = 1`; a negative `x` with a non-integer `y` gives 0 |
//! | `log(x)` | f64's `ln`: −∞ at 0, 0 for negative `x` (no NaN) |
//! | `mod(a, b)` | the exact remainder `a − b·⌊a/b⌋`, with the sign of `b`; `mod(a, 0) = a` |
//! | `fmod(a, b)` | C's remainder, with the sign of `a`; `fmod(a, 0) = a` |
//! | `log2(x)`, `log10(x)` | −∞ for `x ≤ 0` |
//! | `exp2`, `sinh`, `cosh` | held to ±f32::MAX, as the code generator saturates |
//! | `copysign(x, y)`, `atan2(y, x)` | a zero `y` counts as positive; `atan2(0, 0) = 0` |
//! | `smoothstep(e0, e1, x)` | `e0 == e1` is a step at `e0` (`x < e0` → 0, else 1) |
//! | `step(e, x)` | 0 when `x < e`, else 1 |
//! | `sign(x)` | −1, 0 or 1 |
//! | `normalize(v)` | the zero vector stays zero; tiny and huge vectors come out unit length |
//! | `faceforward(n, i)` | `n` when `n·i ≤ 0` (so `n·i = 0` returns `n`), else `−n` |
//! | `reflect(i, n)` | `i − 2(n·i)n` |
//! | `refract(i, n, eta)` | `k = 1 − eta²(1 − (n·i)²)`; zero when `k < 0` (total internal reflection), else `eta·i − (eta(n·i) + √k)·n` |
//! | `noise(x)`, `noise(p)` | gradient noise mapped into [0, 1]: deterministic, continuous (also across 0), in range at any coordinate |
//! | `clamp(x, lo, hi)` | `min(max(x, lo), hi)` |
//! | `mix(a, b, t)` | `a(1 − t) + b·t`, elementwise for arrays |

use crate::value::{Val, cross, dot, length, normalize, scale, sub};

pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

pub fn pow(x: f64, y: f64) -> f64 {
    if x == 0.0 && y == 0.0 {
        return 1.0;
    }
    if x < 0.0 && y.fract() != 0.0 {
        return 0.0;
    }
    x.powf(y)
}

pub fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    if e0 == e1 {
        return if x < e0 { 0.0 } else { 1.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A matrix with a pivot below this (2^-20) once its rows are equilibrated
/// (partial pivoting) counts as singular (docs/builtins.md, "Matrix inverse"):
/// the language's rule, from the semantic model.
pub use pfman_hir::consteval::INVERSE_TOLERANCE;

/// The inverse of the `n × n` matrix `m` (row-major) by the scale-invariant
/// rule: each row of `[m | I]` divided by the largest magnitude in `m`'s row, then
/// Gauss-Jordan elimination with partial pivoting (the first row of the largest
/// magnitude); the zero matrix when `m` is singular by the [`INVERSE_TOLERANCE`]
/// rule (a pivot below it, a zero row, or an entry not finite).
pub fn inverse(m: &[f64], n: usize) -> Vec<f64> {
    let zero = vec![0.0; n * n];
    if m.len() != n * n || m.iter().any(|x| !x.is_finite()) {
        return zero;
    }
    let w = 2 * n;
    let mut a = vec![0.0f64; n * w];
    for r in 0..n {
        let d = m[r * n..r * n + n]
            .iter()
            .fold(0.0f64, |a, x| a.max(x.abs()));
        if d == 0.0 {
            return zero;
        }
        for c in 0..n {
            a[r * w + c] = m[r * n + c] / d;
        }
        a[r * w + n + r] = 1.0 / d;
    }
    for col in 0..n {
        let mut best = col;
        for r in col + 1..n {
            if a[r * w + col].abs() > a[best * w + col].abs() {
                best = r;
            }
        }
        if a[best * w + col].abs() < INVERSE_TOLERANCE {
            return zero;
        }
        for c in 0..w {
            a.swap(best * w + c, col * w + c);
        }
        let p = a[col * w + col];
        for c in 0..w {
            a[col * w + c] /= p;
        }
        for r in (0..n).filter(|&r| r != col) {
            let f = a[r * w + col];
            for c in 0..w {
                a[r * w + c] -= f * a[col * w + c];
            }
        }
    }
    (0..n)
        .flat_map(|r| a[r * w + n..r * w + w].to_vec())
        .collect()
}

pub fn reflect(i: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    sub(i, scale(n, 2.0 * dot(n, i)))
}

pub fn refract(i: [f64; 3], n: [f64; 3], eta: f64) -> [f64; 3] {
    let ni = dot(n, i);
    let k = 1.0 - eta * eta * (1.0 - ni * ni);
    if k < 0.0 {
        return [0.0; 3];
    }
    sub(scale(i, eta), scale(n, eta * ni + k.sqrt()))
}

pub fn faceforward(n: [f64; 3], i: [f64; 3]) -> [f64; 3] {
    if dot(n, i) > 0.0 { scale(n, -1.0) } else { n }
}

fn hash(i: i64, salt: u64) -> f64 {
    // splitmix64 of the lattice coordinate: a gradient in [-1, 1]
    let mut z = (i as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(salt);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

fn lattice(x: f64) -> (i64, f64) {
    // coordinates are wrapped to a period of 2^20 cells so large ones stay exact
    let period = 1_048_576.0;
    let w = x - period * (x / period).floor();
    let c = w.floor();
    (c as i64, w - c)
}

fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// 1-D gradient noise in [0, 1].
pub fn noise1(x: f64) -> f64 {
    if !x.is_finite() {
        return 0.5;
    }
    let (c, t) = lattice(x);
    let g0 = hash(c, 1) * t;
    let g1 = hash(c.wrapping_add(1) & 0xF_FFFF, 1) * (t - 1.0);
    let v = g0 + (g1 - g0) * fade(t);
    (0.5 + v).clamp(0.0, 1.0)
}

/// 3-D gradient noise in [0, 1].
pub fn noise3(p: [f64; 3]) -> f64 {
    if !p.iter().all(|v| v.is_finite()) {
        return 0.5;
    }
    let (cx, tx) = lattice(p[0]);
    let (cy, ty) = lattice(p[1]);
    let (cz, tz) = lattice(p[2]);
    let corner = |dx: i64, dy: i64, dz: i64| {
        let (x, y, z) = (
            (cx + dx) & 0xF_FFFF,
            (cy + dy) & 0xF_FFFF,
            (cz + dz) & 0xF_FFFF,
        );
        let id = (x << 40) ^ (y << 20) ^ z;
        let g = normalize([hash(id, 11), hash(id, 23), hash(id, 37)]);
        dot(g, [tx - dx as f64, ty - dy as f64, tz - dz as f64])
    };
    let (u, v, w) = (fade(tx), fade(ty), fade(tz));
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), u);
    let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), u);
    let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), u);
    let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), u);
    let r = lerp(lerp(x00, x10, v), lerp(x01, x11, v), w);
    (0.5 + 0.5 * r).clamp(0.0, 1.0)
}

/// The C math functions in f64 with the code generator's edges: `fmod` is C's
/// truncated remainder (the sign of `a`) with `fmod(a, 0) = a`; `log2` and
/// `log10` are −∞ for `x ≤ 0`; `copysign` takes a zero `y` as positive;
/// `exp2`, `sinh` and `cosh` saturate at ±f32::MAX; `atan2(0, 0) = 0` and the
/// sign of a zero `y` is not looked at, as `atan(y, x)`.
pub fn c_math(name: &str, x: f64, y: Option<f64>) -> Option<f64> {
    let big = f64::from(f32::MAX);
    let log = |v: f64, f: fn(f64) -> f64| if v <= 0.0 { f64::NEG_INFINITY } else { f(v) };
    Some(match (name, y) {
        ("atan2", Some(x2)) => {
            if x == 0.0 && x2 == 0.0 {
                0.0
            } else {
                (x + 0.0).atan2(x2)
            }
        }
        ("fmod", Some(b)) => {
            if b == 0.0 {
                x
            } else {
                x % b
            }
        }
        ("fmin", Some(b)) => x.min(b),
        ("fmax", Some(b)) => x.max(b),
        ("hypot", Some(b)) => x.hypot(b),
        ("copysign", Some(b)) => {
            if b < 0.0 {
                -x.abs()
            } else {
                x.abs()
            }
        }
        ("exp2", None) => x.exp2().min(big),
        ("log2", None) => log(x, f64::log2),
        ("log10", None) => log(x, f64::log10),
        ("round", None) => x.round(),
        ("trunc", None) => x.trunc(),
        ("sinh", None) => x.sinh().clamp(-big, big),
        ("cosh", None) => x.cosh().min(big),
        ("tanh", None) => x.tanh(),
        ("cbrt", None) => x.cbrt(),
        _ => return None,
    })
}

/// Calls the built-in `name` (declared in the prelude) on `args`; `None` when no
/// built-in of that name takes such arguments.
pub fn call(name: &str, args: &[Val]) -> Option<Val> {
    let n = |i: usize| args.get(i).map(Val::num);
    let v = |i: usize| args.get(i).filter(|a| a.dims == [3]).map(Val::as3);
    let s = |x: f64| Some(Val::scalar(x));
    let v3 = |x: [f64; 3]| Some(Val::vec3(x));
    match (name, args.len()) {
        ("abs" | "fabs", 1) => s(n(0)?.abs()),
        // the C math functions (docs/builtins.md, "The C math functions")
        (
            "atan2" | "fmod" | "fmin" | "fmax" | "hypot" | "exp2" | "log2" | "log10" | "round"
            | "trunc" | "copysign" | "sinh" | "cosh" | "tanh" | "cbrt",
            _,
        ) => s(c_math(name, n(0)?, n(1))?),
        ("sign", 1) => s(sign(n(0)?)),
        ("floor", 1) => s(n(0)?.floor()),
        ("ceil", 1) => s(n(0)?.ceil()),
        ("sqrt", 1) => s(n(0)?.max(0.0).sqrt()),
        ("exp", 1) => s(n(0)?.exp()),
        ("log", 1) => {
            let x = n(0)?;
            s(if x < 0.0 { 0.0 } else { x.ln() })
        }
        ("sin", 1) => s(n(0)?.sin()),
        ("cos", 1) => s(n(0)?.cos()),
        ("tan", 1) => s(n(0)?.tan()),
        ("asin", 1) => s(n(0)?.clamp(-1.0, 1.0).asin()),
        ("acos", 1) => s(n(0)?.clamp(-1.0, 1.0).acos()),
        ("atan", 1) => s(n(0)?.atan()),
        ("atan", 2) => s(n(0)?.atan2(n(1)?)),
        ("radians", 1) => s(n(0)?.to_radians()),
        ("degrees", 1) => s(n(0)?.to_degrees()),
        ("noise", 1) => match v(0) {
            Some(p) => s(noise3(p)),
            None => s(noise1(n(0)?)),
        },
        ("min", 2) => s(n(0)?.min(n(1)?)),
        ("max", 2) => s(n(0)?.max(n(1)?)),
        ("pow", 2) => s(pow(n(0)?, n(1)?)),
        ("mod", 2) => {
            // the exact remainder with the sign of b, as the code generator
            // computes it (a − b·⌊a/b⌋ rounds: 1e10 mod 3 gave 0); mod(a, 0) = a
            let (a, b) = (n(0)?, n(1)?);
            let r = a % b;
            s(if b == 0.0 {
                a
            } else if r != 0.0 && (r < 0.0) != (b < 0.0) {
                r + b
            } else {
                r
            })
        }
        ("step", 2) => s(if n(1)? < n(0)? { 0.0 } else { 1.0 }),
        ("clamp", 3) => s(n(0)?.max(n(1)?).min(n(2)?)),
        ("mix", 3) => {
            let t = n(2)?;
            let (a, b) = (args.first()?, args.get(1)?);
            Some(Val {
                dims: a.dims.clone(),
                data: a
                    .data
                    .iter()
                    .zip(&b.data)
                    .map(|(x, y)| x * (1.0 - t) + y * t)
                    .collect(),
            })
        }
        ("smoothstep", 3) => s(smoothstep(n(0)?, n(1)?, n(2)?)),
        ("length", 1) => s(length(v(0)?)),
        ("normalize", 1) => v3(normalize(v(0)?)),
        ("distance", 2) => s(length(sub(v(0)?, v(1)?))),
        ("faceforward", 2) => v3(faceforward(v(0)?, v(1)?)),
        ("reflect", 2) => v3(reflect(v(0)?, v(1)?)),
        ("refract", 3) => v3(refract(v(0)?, v(1)?, n(2)?)),
        ("cross", 2) => v3(cross(v(0)?, v(1)?)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges() {
        let c = |name: &str, a: &[f64]| {
            call(name, &a.iter().map(|&x| Val::scalar(x)).collect::<Vec<_>>()).map(|v| v.num())
        };
        assert_eq!(c("sqrt", &[-4.0]), Some(0.0));
        assert_eq!(c("acos", &[2.0]), Some(0.0));
        assert_eq!(c("asin", &[-3.0]), Some(-std::f64::consts::FRAC_PI_2));
        assert_eq!(c("pow", &[0.0, 0.0]), Some(1.0));
        assert_eq!(c("mod", &[-1.0, 3.0]), Some(2.0));
        // the exact remainder, and mod(a, 0) = a as in the code generator
        assert_eq!(c("mod", &[1e10, 3.0]), Some(1.0));
        assert_eq!(c("mod", &[5.0, -3.0]), Some(-1.0));
        assert_eq!(c("mod", &[7.25, 0.0]), Some(7.25));
        // C's fmod takes the sign of a; the C math functions' edges
        assert_eq!(c("fmod", &[-7.0, 3.0]), Some(-1.0));
        assert_eq!(c("fmod", &[7.0, -3.0]), Some(1.0));
        assert_eq!(c("fmod", &[7.25, 0.0]), Some(7.25));
        assert_eq!(c("log2", &[0.0]), Some(f64::NEG_INFINITY));
        assert_eq!(c("log10", &[-1.0]), Some(f64::NEG_INFINITY));
        assert_eq!(c("copysign", &[2.0, -0.0]), Some(2.0));
        assert_eq!(c("round", &[-2.5]), Some(-3.0));
        assert_eq!(c("sinh", &[1e3]), Some(f64::from(f32::MAX)));
        assert_eq!(c("atan2", &[-0.0, -1.0]), Some(std::f64::consts::PI));
        assert_eq!(c("cbrt", &[-27.0]), Some(-3.0));
        assert_eq!(c("exp2", &[1.0, 2.0]), None);
        assert_eq!(c("smoothstep", &[0.5, 0.5, 0.4]), Some(0.0));
        assert_eq!(c("smoothstep", &[0.5, 0.5, 0.5]), Some(1.0));
        assert_eq!(c("smoothstep", &[0.0, 1.0, 0.5]), Some(0.5));
        assert_eq!(
            faceforward([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
            [0.0, 0.0, 1.0]
        );
        assert_eq!(
            faceforward([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]),
            [0.0, 0.0, -1.0]
        );
        // total internal reflection
        let i = normalize([1.0, 0.0, -0.1]);
        assert_eq!(refract(i, [0.0, 0.0, 1.0], 1.5), [0.0; 3]);
    }

    #[test]
    fn noise_is_continuous_and_in_range() {
        for k in -50..50 {
            let x = f64::from(k) * 0.37;
            let a = noise1(x);
            assert!((0.0..=1.0).contains(&a));
            assert!((noise1(x + 1e-9) - a).abs() < 1e-6);
        }
        assert!((noise1(-1e-12) - noise1(1e-12)).abs() < 1e-9);
        assert!((noise3([-1e-12, 0.5, 0.5]) - noise3([1e-12, 0.5, 0.5])).abs() < 1e-9);
        for big in [1e9, -3e12, 7.5e15] {
            assert!((0.0..=1.0).contains(&noise1(big)));
            assert!((0.0..=1.0).contains(&noise3([big, -big, big])));
        }
        assert_eq!(noise3([0.3, 0.2, 0.1]), noise3([0.3, 0.2, 0.1]));
    }
}
