//! Constant evaluation: array sizes, fixed parameters, top-level constants and
//! shading-parameter defaults. Literals stay exact while the arithmetic allows;
//! anything else folds in IEEE binary32, as the pixels and the host compute it.

use std::fmt;

use crate::hir::{BinOp, CExpr, UnaryOp};
use crate::literal::{Dyadic, parse_number};

/// A compile-time value.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ConstVal {
    /// An exact value (literals and exact arithmetic on them).
    Exact(Dyadic),
    /// A binary32 value, by its bits.
    Float(u32),
    Array(Vec<ConstVal>),
}

impl ConstVal {
    pub fn float(v: f32) -> ConstVal {
        ConstVal::Float(v.to_bits())
    }
    /// The scalar value as an f32 (arrays: `None`).
    pub fn as_f32(&self) -> Option<f32> {
        match self {
            ConstVal::Exact(d) => Some(d.to_f64() as f32),
            ConstVal::Float(b) => Some(f32::from_bits(*b)),
            ConstVal::Array(_) => None,
        }
    }
    /// The value as an integer, if it is exactly one.
    pub fn as_integer(&self) -> Option<i64> {
        match self {
            ConstVal::Exact(d) => d.as_integer(),
            ConstVal::Float(b) => {
                let v = f32::from_bits(*b);
                (v.fract() == 0.0 && v.abs() < 9.0e15).then_some(v as i64)
            }
            ConstVal::Array(_) => None,
        }
    }
    /// The value's numbers, row-major (an array's elements in order, nested
    /// arrays flattened): exact values as the nearest f64, floats widened.
    /// Where a constant initializes a value, a default fills a parameter, or a
    /// scene's missing value is filled in, it is these numbers, quantized by the
    /// caller to the destination's format.
    pub fn flatten(&self) -> Vec<f64> {
        let mut out = Vec::new();
        self.flatten_into(&mut out);
        out
    }
    fn flatten_into(&self, out: &mut Vec<f64>) {
        match self {
            ConstVal::Exact(d) => out.push(d.to_f64()),
            ConstVal::Float(b) => out.push(f64::from(f32::from_bits(*b))),
            ConstVal::Array(items) => items.iter().for_each(|i| i.flatten_into(out)),
        }
    }
    fn exact_of_f32(v: f32) -> ConstVal {
        ConstVal::float(v)
    }
}

impl fmt::Display for ConstVal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConstVal::Exact(d) => write!(f, "{}", d.to_f64()),
            ConstVal::Float(b) => write!(f, "{}", f32::from_bits(*b)),
            ConstVal::Array(items) => {
                f.write_str("{")?;
                for (i, it) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{it}")?;
                }
                f.write_str("}")
            }
        }
    }
}

/// Why an expression is not a compile-time constant.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConstError {
    NotConstName(String),
    NotConstForm,
    UnknownFunction(String),
    BadOperands(&'static str),
    DivByZero,
    BadLiteral(String),
    Missing,
}

impl fmt::Display for ConstError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConstError::NotConstName(n) => write!(f, "`{n}` is not a compile-time constant"),
            ConstError::NotConstForm => f.write_str("this kind of expression is never constant"),
            ConstError::UnknownFunction(n) => {
                write!(f, "`{n}` is not a built-in that folds at compile time")
            }
            ConstError::BadOperands(op) => write!(f, "`{op}` cannot fold these operands"),
            ConstError::DivByZero => f.write_str("division by zero"),
            ConstError::BadLiteral(t) => write!(f, "`{t}` is not a number"),
            ConstError::Missing => f.write_str("the expression is missing"),
        }
    }
}

fn dyadic_add(a: Dyadic, b: Dyadic, negate_b: bool) -> Option<Dyadic> {
    let bm = if negate_b {
        b.mant.checked_neg()?
    } else {
        b.mant
    };
    let e = a.exp2.min(b.exp2);
    let sa = u32::try_from(a.exp2 - e).ok()?;
    let sb = u32::try_from(b.exp2 - e).ok()?;
    if sa > 100 || sb > 100 {
        return None;
    }
    let x = a.mant.checked_mul(1i128 << sa)?;
    let y = bm.checked_mul(1i128 << sb)?;
    Some(Dyadic::new(x.checked_add(y)?, e))
}

fn dyadic_mul(a: Dyadic, b: Dyadic) -> Option<Dyadic> {
    Some(Dyadic::new(
        a.mant.checked_mul(b.mant)?,
        a.exp2.checked_add(b.exp2)?,
    ))
}

fn f32_op(op: BinOp, x: f32, y: f32) -> Result<ConstVal, ConstError> {
    let b = |c: bool| ConstVal::Exact(Dyadic::new(i128::from(c), 0));
    Ok(match op {
        BinOp::Add => ConstVal::float(x + y),
        BinOp::Sub => ConstVal::float(x - y),
        BinOp::Mul => ConstVal::float(x * y),
        BinOp::Div if y == 0.0 => return Err(ConstError::DivByZero),
        BinOp::Div => ConstVal::float(x / y),
        BinOp::Rem if y == 0.0 => return Err(ConstError::DivByZero),
        BinOp::Rem => ConstVal::float(x % y),
        BinOp::Lt => b(x < y),
        BinOp::Le => b(x <= y),
        BinOp::Gt => b(x > y),
        BinOp::Ge => b(x >= y),
        BinOp::Eq => b(x == y),
        BinOp::Ne => b(x != y),
        BinOp::And => b(x != 0.0 && y != 0.0),
        BinOp::Or => b(x != 0.0 || y != 0.0),
        BinOp::Caret | BinOp::BitAnd | BinOp::BitOr | BinOp::Shl | BinOp::Shr => {
            return Err(ConstError::BadOperands(op.as_str()));
        }
    })
}

/// Folds a binary operator on two scalar constants.
pub fn fold_binary(op: BinOp, a: &ConstVal, b: &ConstVal) -> Result<ConstVal, ConstError> {
    if let (ConstVal::Exact(x), ConstVal::Exact(y)) = (a, b) {
        let exact = match op {
            BinOp::Add => dyadic_add(*x, *y, false),
            BinOp::Sub => dyadic_add(*x, *y, true),
            BinOp::Mul => dyadic_mul(*x, *y),
            // dividing by a power of two stays exact
            BinOp::Div if y.mant == 1 || y.mant == -1 => x
                .mant
                .checked_mul(y.mant)
                .map(|m| Dyadic::new(m, x.exp2.saturating_sub(y.exp2))),
            _ => None,
        };
        if let Some(d) = exact {
            return Ok(ConstVal::Exact(d));
        }
    }
    match (a.as_f32(), b.as_f32()) {
        (Some(x), Some(y)) => f32_op(op, x, y),
        _ => Err(ConstError::BadOperands(op.as_str())),
    }
}

fn vec3(v: &ConstVal) -> Option<[f32; 3]> {
    match v {
        ConstVal::Array(items) if items.len() == 3 => {
            Some([items[0].as_f32()?, items[1].as_f32()?, items[2].as_f32()?])
        }
        _ => None,
    }
}

/// `mod(a, b)` in binary32: the remainder with the sign of `b`, exact (the
/// f64 remainder of two binary32 values is exact) and rounded once where the
/// signs differ; `mod(a, 0) = a` (docs/builtins.md).
fn modulo(a: f32, b: f32) -> f32 {
    if b == 0.0 {
        return a;
    }
    let r = f64::from(a) % f64::from(b);
    (if r != 0.0 && (r < 0.0) != (b < 0.0) {
        r + f64::from(b)
    } else {
        r
    }) as f32
}

/// Folds a call of a built-in on constants (`radians(30)`, `cos(0.5)`).
pub fn fold_call(name: &str, args: &[ConstVal]) -> Result<ConstVal, ConstError> {
    let unknown = || ConstError::UnknownFunction(name.to_string());
    let scalars: Option<Vec<f32>> = args.iter().map(ConstVal::as_f32).collect();
    if let Some(s) = &scalars {
        // the C math functions: the code generator's own steps (crate::cmath)
        if let Some(v) = crate::cmath::fold(name, s) {
            return Ok(ConstVal::exact_of_f32(v));
        }
        let v = match (name, s.as_slice()) {
            ("radians", [x]) => x.to_radians(),
            ("degrees", [x]) => x.to_degrees(),
            // the backend's own steps (the same bits as a uniform or varying call)
            ("sin", [x]) => crate::trig::sin(*x),
            ("cos", [x]) => crate::trig::cos(*x),
            ("tan", [x]) => crate::trig::tan(*x),
            // the edge rules of docs/builtins.md, as the code generator has
            // them: arguments clamped, no NaN from a finite argument
            ("asin", [x]) => x.clamp(-1.0, 1.0).asin(),
            ("acos", [x]) => x.clamp(-1.0, 1.0).acos(),
            // the code generator's steps too (crate::cmath)
            ("atan", [x]) => crate::cmath::fold_atan(*x, None),
            ("atan", [y, x]) => crate::cmath::fold_atan(*y, Some(*x)),
            ("sqrt", [x]) => x.max(0.0).sqrt(),
            // saturates at the largest finite value, as the code generator does
            ("exp", [x]) => x.exp().min(f32::MAX),
            ("log", [x]) => {
                if *x <= 0.0 {
                    f32::NEG_INFINITY
                } else {
                    x.ln()
                }
            }
            ("abs", [x]) => x.abs(),
            ("floor", [x]) => x.floor(),
            ("ceil", [x]) => x.ceil(),
            ("sign", [x]) => {
                if *x > 0.0 {
                    1.0
                } else if *x < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            ("pow", [x, y]) => {
                if *y == 0.0 {
                    1.0
                } else if *x <= 0.0 {
                    0.0
                } else {
                    x.powf(*y)
                }
            }
            ("min", [x, y]) => x.min(*y),
            ("max", [x, y]) => x.max(*y),
            ("mod", [a, b]) => modulo(*a, *b),
            ("step", [e, x]) => f32::from(u8::from(x >= e)),
            ("clamp", [x, lo, hi]) => x.max(*lo).min(*hi),
            ("mix", [a, b, t]) => a * (1.0 - t) + b * t,
            ("smoothstep", [e0, e1, x]) => {
                if e0 == e1 {
                    f32::from(u8::from(x >= e0))
                } else {
                    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
                    t * t * (3.0 - 2.0 * t)
                }
            }
            _ => return Err(unknown()),
        };
        return Ok(ConstVal::exact_of_f32(v));
    }
    let vs: Option<Vec<[f32; 3]>> = args.iter().map(vec3).collect();
    let vs = vs.ok_or_else(unknown)?;
    let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let arr = |v: [f32; 3]| ConstVal::Array(v.iter().map(|x| ConstVal::float(*x)).collect());
    // by the largest magnitude first, in the code generator's order, so
    // that nothing overflows or underflows and the bits are its bits
    let scaled = |v: [f32; 3]| {
        let m = v.iter().fold(0.0f32, |a, x| a.max(x.abs()));
        let w = v.map(|x| x / m);
        (m, w, dot(w, w).sqrt())
    };
    let length = |v: [f32; 3]| {
        let (m, _, r) = scaled(v);
        if m == 0.0 { 0.0 } else { m * r }
    };
    match (name, vs.as_slice()) {
        ("length", [v]) => Ok(ConstVal::float(length(*v))),
        ("normalize", [v]) => {
            let (m, w, r) = scaled(*v);
            Ok(arr(if m == 0.0 { [0.0; 3] } else { w.map(|x| x / r) }))
        }
        ("distance", [p, q]) => {
            let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
            Ok(ConstVal::float(length(d)))
        }
        _ => Err(unknown()),
    }
}

/// Evaluates `e`; `lookup` gives the value of a top-level constant by name.
pub fn eval(e: &CExpr, lookup: &dyn Fn(&str) -> Option<ConstVal>) -> Result<ConstVal, ConstError> {
    match e {
        CExpr::Number(text) => {
            let lit = parse_number(text).ok_or_else(|| ConstError::BadLiteral(text.clone()))?;
            Ok(match lit.exact {
                Some(d) => ConstVal::Exact(d),
                None => ConstVal::float(lit.approx as f32),
            })
        }
        CExpr::Name(n) => lookup(n).ok_or_else(|| ConstError::NotConstName(n.clone())),
        CExpr::Paren(inner) => eval(inner, lookup),
        CExpr::Cast(_, inner) => eval(inner, lookup),
        CExpr::Unary(op, inner) => {
            let v = eval(inner, lookup)?;
            match (op, v) {
                (UnaryOp::Plus, v) => Ok(v),
                (UnaryOp::Neg, ConstVal::Exact(d)) => Ok(match d.mant.checked_neg() {
                    Some(m) => ConstVal::Exact(Dyadic::new(m, d.exp2)),
                    None => ConstVal::float(-(d.to_f64() as f32)),
                }),
                (UnaryOp::Neg, ConstVal::Float(b)) => Ok(ConstVal::float(-f32::from_bits(b))),
                (UnaryOp::Neg, ConstVal::Array(items)) => Ok(ConstVal::Array(
                    items
                        .iter()
                        .map(|it| fold_binary(BinOp::Sub, &ConstVal::Exact(Dyadic::new(0, 0)), it))
                        .collect::<Result<_, _>>()?,
                )),
                (UnaryOp::Not, v) => {
                    let x = v.as_f32().ok_or(ConstError::BadOperands("!"))?;
                    Ok(ConstVal::Exact(Dyadic::new(i128::from(x == 0.0), 0)))
                }
            }
        }
        CExpr::Binary(op, a, b) => {
            let a = eval(a, lookup)?;
            let b = eval(b, lookup)?;
            match (&a, &b) {
                (ConstVal::Array(xs), ConstVal::Array(ys))
                    if matches!(op, BinOp::Add | BinOp::Sub) && xs.len() == ys.len() =>
                {
                    Ok(ConstVal::Array(
                        xs.iter()
                            .zip(ys)
                            .map(|(x, y)| fold_binary(*op, x, y))
                            .collect::<Result<_, _>>()?,
                    ))
                }
                (ConstVal::Array(xs), s)
                    if matches!(op, BinOp::Mul | BinOp::Div) && s.as_f32().is_some() =>
                {
                    Ok(ConstVal::Array(
                        xs.iter()
                            .map(|x| fold_binary(*op, x, s))
                            .collect::<Result<_, _>>()?,
                    ))
                }
                (s, ConstVal::Array(ys)) if *op == BinOp::Mul && s.as_f32().is_some() => {
                    Ok(ConstVal::Array(
                        ys.iter()
                            .map(|y| fold_binary(*op, s, y))
                            .collect::<Result<_, _>>()?,
                    ))
                }
                (ConstVal::Array(_), _) | (_, ConstVal::Array(_)) => {
                    Err(ConstError::BadOperands(op.as_str()))
                }
                _ => fold_binary(*op, &a, &b),
            }
        }
        CExpr::Call(name, args) => {
            let vals: Vec<ConstVal> = args
                .iter()
                .map(|a| eval(a, lookup))
                .collect::<Result<_, _>>()?;
            fold_call(name, &vals)
        }
        CExpr::Array(items) => Ok(ConstVal::Array(
            items
                .iter()
                .map(|a| eval(a, lookup))
                .collect::<Result<_, _>>()?,
        )),
        CExpr::NotConst => Err(ConstError::NotConstForm),
        CExpr::Missing => Err(ConstError::Missing),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num(s: &str) -> CExpr {
        CExpr::Number(s.into())
    }
    fn none(_: &str) -> Option<ConstVal> {
        None
    }

    #[test]
    fn folded_built_ins_keep_the_library_s_edge_rules() {
        let f = |name: &str, args: &[f32]| {
            let a: Vec<ConstVal> = args.iter().map(|&x| ConstVal::float(x)).collect();
            fold_call(name, &a).ok().and_then(|v| v.as_f32())
        };
        // were NaN: acos/asin of a hair past 1, smoothstep with equal edges,
        // mod(a, 0), log of 0 and pow of a negative base
        assert_eq!(f("acos", &[1.000_000_1]), Some(0.0));
        assert_eq!(
            f("asin", &[-1.000_000_1]),
            Some(-std::f32::consts::FRAC_PI_2)
        );
        assert_eq!(f("smoothstep", &[0.5, 0.5, 0.5]), Some(1.0));
        assert_eq!(f("smoothstep", &[0.5, 0.5, 0.25]), Some(0.0));
        assert_eq!(f("mod", &[7.25, 0.0]), Some(7.25));
        assert_eq!(f("log", &[0.0]), Some(f32::NEG_INFINITY));
        assert_eq!(f("pow", &[-2.0, 0.5]), Some(0.0));
        // mod is the exact remainder (a − b·⌊a/b⌋ in binary32 gave 0)
        assert_eq!(f("mod", &[1e10, 3.0]), Some(1.0));
        assert_eq!(f("mod", &[-1.0, 3.0]), Some(2.0));
        assert_eq!(f("mod", &[5.0, -3.0]), Some(-1.0));
        // tiny and huge vectors: by the largest component first
        let v = |x: [f32; 3]| ConstVal::Array(x.iter().map(|&c| ConstVal::float(c)).collect());
        let tiny = fold_call("normalize", &[v([3e-30, 0.0, 4e-30])]).expect("folds");
        assert_eq!(tiny.flatten(), [f64::from(0.6f32), 0.0, f64::from(0.8f32)]);
        let huge = fold_call("length", &[v([3e30, 0.0, 4e30])]).expect("folds");
        assert_eq!(huge.as_f32(), Some(5e30));
        let zero = fold_call("normalize", &[v([0.0, 0.0, 0.0])]).expect("folds");
        assert_eq!(zero.flatten(), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn flatten_gives_the_numbers_row_major() {
        let row = |a: &str, b: &str| CExpr::Array(vec![num(a), num(b)]);
        let e = CExpr::Array(vec![row("0.75", "2"), row("3", "4")]);
        let v = eval(&e, &none).expect("constant");
        assert_eq!(v.flatten(), [0.75, 2.0, 3.0, 4.0]);
        // a float is widened, not re-rounded
        assert_eq!(ConstVal::float(0.1).flatten(), [f64::from(0.1f32)]);
        assert_eq!(ConstVal::Array(Vec::new()).flatten(), Vec::<f64>::new());
    }

    #[test]
    fn exact_integer_arithmetic() {
        let e = CExpr::Binary(BinOp::Mul, Box::new(num("3")), Box::new(num("4")));
        assert_eq!(eval(&e, &none).ok().and_then(|v| v.as_integer()), Some(12));
        let e = CExpr::Binary(BinOp::Sub, Box::new(num("0.5")), Box::new(num("0.25")));
        assert_eq!(eval(&e, &none), Ok(ConstVal::Exact(Dyadic::new(1, -2))));
        let e = CExpr::Binary(BinOp::Div, Box::new(num("1")), Box::new(num("3")));
        assert_eq!(eval(&e, &none), Ok(ConstVal::float(1.0f32 / 3.0)));
        let e = CExpr::Binary(BinOp::Div, Box::new(num("1")), Box::new(num("0")));
        assert_eq!(eval(&e, &none), Err(ConstError::DivByZero));
    }

    #[test]
    fn builtins_fold_in_binary32() {
        let e = CExpr::Call("radians".into(), vec![num("30")]);
        assert_eq!(eval(&e, &none), Ok(ConstVal::float(30f32.to_radians())));
        let e = CExpr::Call("cos".into(), vec![num("0.5")]);
        assert_eq!(eval(&e, &none), Ok(ConstVal::float(0.5f32.cos())));
        let e = CExpr::Call(
            "normalize".into(),
            vec![CExpr::Array(vec![num("3"), num("0"), num("4")])],
        );
        assert_eq!(
            eval(&e, &none).map(|v| v.to_string()),
            Ok("{0.6, 0, 0.8}".to_string())
        );
        let e = CExpr::Call("frobnicate".into(), vec![num("1")]);
        assert_eq!(
            eval(&e, &none),
            Err(ConstError::UnknownFunction("frobnicate".into()))
        );
    }

    #[test]
    fn names_and_arrays() {
        let look = |n: &str| (n == "N").then(|| ConstVal::Exact(Dyadic::new(3, 0)));
        let e = CExpr::Binary(
            BinOp::Add,
            Box::new(CExpr::Name("N".into())),
            Box::new(num("1")),
        );
        assert_eq!(eval(&e, &look).ok().and_then(|v| v.as_integer()), Some(4));
        assert_eq!(
            eval(&CExpr::Name("x".into()), &look),
            Err(ConstError::NotConstName("x".into()))
        );
        let a = CExpr::Array(vec![num("0"), num("0"), num("1")]);
        let b = CExpr::Array(vec![num("1"), num("2"), num("3")]);
        let e = CExpr::Binary(BinOp::Sub, Box::new(a), Box::new(b));
        assert_eq!(
            eval(&e, &none).map(|v| v.to_string()),
            Ok("{-1, -2, -2}".to_string())
        );
        assert_eq!(eval(&CExpr::NotConst, &none), Err(ConstError::NotConstForm));
    }
}

/// Why a constant matrix has no inverse.
#[derive(Clone, Debug, PartialEq)]
pub enum InverseError {
    /// Not an `n × n` matrix of numbers: the shape found.
    NotSquare(Vec<u32>),
    /// The matrix is singular: a pivot of the row-equilibrated matrix below
    /// [`INVERSE_TOLERANCE`] (or a zero row, or an entry not finite).
    Singular,
}

/// The language's rule for a singular matrix (docs/builtins.md, "Matrix
/// inverse"), scale-invariant: the rows are equilibrated (each divided by its
/// largest magnitude), and a pivot of that matrix (after partial pivoting) below
/// 2^-20 makes it singular. A constant matrix that singular is the error E0505;
/// the code generator and the reference renderer give zero for any other.
pub const INVERSE_TOLERANCE: f64 = 1.0 / 1_048_576.0;

/// Inverts the `n × n` matrix `m` (row-major) by the scale-invariant rule in f64,
/// the method compile-time inversion uses: each row of `[m | I]` is divided by the
/// largest magnitude in `m`'s row, then Gauss-Jordan elimination with partial
/// pivoting (at each column the first row with the largest magnitude becomes the
/// pivot) runs on it. A pivot whose magnitude is below [`INVERSE_TOLERANCE`], a
/// zero row or an entry that is not finite makes the matrix singular. Scaling a
/// row or a column of `m` by any finite nonzero factor does not change whether it
/// is singular. Callers round the f64 result to binary32, the type the program
/// computes in.
pub fn invert_f64(m: &[f64], n: usize) -> Result<Vec<f64>, InverseError> {
    if n == 0 || m.len() != n * n {
        return Err(InverseError::NotSquare(vec![
            n as u32,
            (m.len() / n.max(1)) as u32,
        ]));
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(InverseError::Singular);
    }
    let w = 2 * n;
    // the augmented matrix [m | I], each row divided by its largest magnitude in m
    let mut a = vec![0.0f64; n * w];
    for r in 0..n {
        let d = m[r * n..r * n + n]
            .iter()
            .fold(0.0f64, |a, x| a.max(x.abs()));
        if d == 0.0 {
            return Err(InverseError::Singular);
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
            return Err(InverseError::Singular);
        }
        if best != col {
            for c in 0..w {
                a.swap(best * w + c, col * w + c);
            }
        }
        let p = a[col * w + col];
        for c in 0..w {
            a[col * w + c] /= p;
        }
        for r in 0..n {
            if r != col {
                let f = a[r * w + col];
                if f != 0.0 {
                    for c in 0..w {
                        a[r * w + c] -= f * a[col * w + c];
                    }
                }
            }
        }
    }
    let mut out = Vec::with_capacity(n * n);
    for r in 0..n {
        out.extend_from_slice(&a[r * w + n..r * w + w]);
    }
    Ok(out)
}

/// The inverse of a constant matrix (a `ConstVal::Array` of `n` rows of `n`
/// numbers), rounded to binary32.
pub fn fold_inverse(m: &ConstVal) -> Result<ConstVal, InverseError> {
    let ConstVal::Array(rows) = m else {
        return Err(InverseError::NotSquare(Vec::new()));
    };
    let n = rows.len();
    let mut flat = Vec::with_capacity(n * n);
    for row in rows {
        match row {
            ConstVal::Array(items) if items.len() == n => {
                for x in items {
                    flat.push(f64::from(x.as_f32().ok_or_else(|| {
                        InverseError::NotSquare(vec![n as u32, n as u32, 0])
                    })?));
                }
            }
            ConstVal::Array(items) => {
                return Err(InverseError::NotSquare(vec![n as u32, items.len() as u32]));
            }
            _ => return Err(InverseError::NotSquare(vec![n as u32])),
        }
    }
    let inv = invert_f64(&flat, n)?;
    Ok(ConstVal::Array(
        inv.chunks(n)
            .map(|r| ConstVal::Array(r.iter().map(|x| ConstVal::float(*x as f32)).collect()))
            .collect(),
    ))
}

#[cfg(test)]
mod inverse_tests {
    use super::*;

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn inverse_3x3_by_hand() {
        // m = [[2,0,1],[1,3,2],[1,1,1]]:
        // det = 2·(3·1 − 2·1) − 0·(1·1 − 2·1) + 1·(1·1 − 3·1) = 2 − 2 = 0, singular.
        assert_eq!(
            invert_f64(&[2.0, 0.0, 1.0, 1.0, 3.0, 2.0, 1.0, 1.0, 1.0], 3),
            Err(InverseError::Singular)
        );
        // m = [[2,0,0],[0,4,0],[1,0,1]]: det 8; the adjugate over 8, by hand:
        // inverse = [[1/2, 0, 0], [0, 1/4, 0], [−1/2, 0, 1]].
        let inv = invert_f64(&[2.0, 0.0, 0.0, 0.0, 4.0, 0.0, 1.0, 0.0, 1.0], 3).unwrap();
        assert!(
            close(&inv, &[0.5, 0.0, 0.0, 0.0, 0.25, 0.0, -0.5, 0.0, 1.0]),
            "{inv:?}"
        );
        // m = [[1,2,3],[0,1,4],[5,6,0]]: det = 1; inverse (cofactors, by hand)
        // = [[−24, 18, 5], [20, −15, −4], [−5, 4, 1]]; the first pivot needs a swap.
        let inv = invert_f64(&[1.0, 2.0, 3.0, 0.0, 1.0, 4.0, 5.0, 6.0, 0.0], 3).unwrap();
        assert!(
            close(&inv, &[-24.0, 18.0, 5.0, 20.0, -15.0, -4.0, -5.0, 4.0, 1.0]),
            "{inv:?}"
        );
    }

    #[test]
    fn inverse_4x4_by_hand() {
        // a translation by (1, 2, 3) in homogeneous coordinates (row-vector form):
        // its inverse translates by (−1, −2, −3).
        let m = [
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 2.0, 3.0, 1.0,
        ];
        let inv = invert_f64(&m, 4).unwrap();
        let want = [
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, -2.0, -3.0, 1.0,
        ];
        assert!(close(&inv, &want), "{inv:?}");
        // a swap of rows 0 and 3 with a scale: [[0,0,0,2],[0,1,0,0],[0,0,4,0],[1,0,0,0]];
        // inverse by hand: [[0,0,0,1],[0,1,0,0],[0,0,1/4,0],[1/2,0,0,0]].
        let m = [
            0.0, 0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ];
        let inv = invert_f64(&m, 4).unwrap();
        let want = [
            0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.5, 0.0, 0.0, 0.0,
        ];
        assert!(close(&inv, &want), "{inv:?}");
        // rank 3: the last row is the sum of the first two
        let m = [
            1.0, 2.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0, 1.0, 1.0, 3.0, 1.0, 1.0,
        ];
        assert_eq!(invert_f64(&m, 4), Err(InverseError::Singular));
    }

    #[test]
    fn fold_inverse_rounds_to_f32() {
        let row = |v: [f32; 2]| ConstVal::Array(v.iter().map(|x| ConstVal::float(*x)).collect());
        // [[4,7],[2,6]]: det 10, inverse [[0.6,−0.7],[−0.2,0.4]]
        let inv = fold_inverse(&ConstVal::Array(vec![row([4.0, 7.0]), row([2.0, 6.0])])).unwrap();
        assert_eq!(
            inv,
            ConstVal::Array(vec![row([0.6, -0.7]), row([-0.2, 0.4])])
        );
        assert!(matches!(
            fold_inverse(&ConstVal::Array(vec![row([1.0, 2.0])])),
            Err(InverseError::NotSquare(_))
        ));
    }
}

#[cfg(test)]
mod scale_invariant_inverse_tests {
    use super::*;

    fn diag(d: [f64; 4]) -> Vec<f64> {
        let mut m = vec![0.0; 16];
        for (i, x) in d.iter().enumerate() {
            m[i * 4 + i] = *x;
        }
        m
    }

    fn rel_close(a: &[f64], b: &[f64], tol: f64) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= tol * y.abs().max(1e-300) || x == y)
    }

    #[test]
    fn badly_scaled_diagonals_invert() {
        // issue 13, defect 4: the old rule (pivot ≤ 1e-5 × largest entry) called
        // these singular
        let inv = invert_f64(&diag([1.0, 1.0, 1e-7, 1.0]), 4).unwrap();
        assert!(
            rel_close(&inv, &diag([1.0, 1.0, 1e7, 1.0]), 1e-15),
            "{inv:?}"
        );
        let inv = invert_f64(&diag([2e5, 1.0, 1.0, 1.0]), 4).unwrap();
        assert!(
            rel_close(&inv, &diag([5e-6, 1.0, 1.0, 1.0]), 1e-15),
            "{inv:?}"
        );
        let inv = invert_f64(&diag([1.0, 1.0, 1e-30, 1.0]), 4).unwrap();
        assert!(
            rel_close(&inv, &diag([1.0, 1.0, 1e30, 1.0]), 1e-15),
            "{inv:?}"
        );
    }

    #[test]
    fn singular_matrices_are_singular_at_any_scale() {
        // scale(1, 1, 0)
        assert_eq!(
            invert_f64(&diag([1.0, 1.0, 0.0, 1.0]), 4),
            Err(InverseError::Singular)
        );
        // rank 2 at scale 1e-20 and 1e20
        for f in [1e-20, 1.0, 1e20] {
            let m: Vec<f64> = [1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0]
                .iter()
                .map(|x| x * f)
                .collect();
            assert_eq!(invert_f64(&m, 3), Err(InverseError::Singular), "{f}");
        }
        // a nearly singular matrix: [[1, 1], [1, 1 + e]]; the second pivot of the
        // equilibrated matrix is about e, singular below 2^-20 and regular above
        let e = 2f64.powi(-21);
        assert_eq!(
            invert_f64(&[1.0, 1.0, 1.0, 1.0 + e], 2),
            Err(InverseError::Singular)
        );
        let e = 2f64.powi(-18);
        let inv = invert_f64(&[1.0, 1.0, 1.0, 1.0 + e], 2).unwrap();
        // inverse: [[1 + 1/e, −1/e], [−1/e, 1/e]]
        assert!(
            rel_close(&inv, &[1.0 + 1.0 / e, -1.0 / e, -1.0 / e, 1.0 / e], 1e-9),
            "{inv:?}"
        );
        assert_eq!(
            invert_f64(&[1.0, f64::INFINITY, 0.0, 1.0], 2),
            Err(InverseError::Singular)
        );
    }

    #[test]
    fn folding_a_badly_scaled_constant_matrix_rounds_to_f32() {
        let row = |v: [f32; 2]| ConstVal::Array(v.iter().map(|x| ConstVal::float(*x)).collect());
        let inv = fold_inverse(&ConstVal::Array(vec![row([1e-7, 0.0]), row([0.0, 2e5])])).unwrap();
        assert_eq!(
            inv,
            ConstVal::Array(vec![
                row([(1.0 / f64::from(1e-7f32)) as f32, 0.0]),
                row([0.0, 5e-6]),
            ])
        );
        assert_eq!(
            fold_inverse(&ConstVal::Array(vec![row([1.0, 0.0]), row([0.0, 0.0])])),
            Err(InverseError::Singular)
        );
    }
}

#[cfg(test)]
mod inverse_props {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// A strictly diagonally dominant matrix is invertible, and m · m⁻¹ = I.
        #[test]
        fn inverse_times_matrix_is_identity(
            n in 1usize..6,
            cells in proptest::collection::vec(-1.0f64..1.0, 36),
        ) {
            let mut m: Vec<f64> = cells[..n * n].to_vec();
            for i in 0..n {
                m[i * n + i] += if m[i * n + i] >= 0.0 { n as f64 } else { -(n as f64) };
            }
            let inv = invert_f64(&m, n).unwrap();
            for r in 0..n {
                for c in 0..n {
                    let v: f64 = (0..n).map(|k| m[r * n + k] * inv[k * n + c]).sum();
                    let want = if r == c { 1.0 } else { 0.0 };
                    prop_assert!((v - want).abs() < 1e-9, "({r},{c}) = {v}");
                }
            }
        }
    }
}
