//! Types: `void`, `float` (IEEE binary32), `fixed<size, exponent>` signed or
//! unsigned, arrays of those, string literals (only as `printf`'s first argument),
//! and the fixed-format arithmetic rules of docs/language.md (R-TY-6, R-TY-7, R-TY-11).
//!
//! The uniform/varying qualifier is not part of [`Ty`]: it travels next to it as a
//! [`Qual`], because inference decides it separately.

use std::fmt;

/// Largest storage, in bits, of a fixed-point value (sign bit included).
pub const MAX_STORAGE: u32 = 64;

/// A fixed-point format: real = stored × 2^(−exp).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FixedFmt {
    pub signed: bool,
    /// Bits of magnitude (the sign bit of a signed format is extra).
    pub size: u32,
    pub exp: i32,
}

/// Why a written fixed format is not a valid one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FixedFmtError {
    ZeroSize,
    TooWide { storage: u64 },
    ExponentRange { exp: i64 },
}

/// Largest exponent magnitude a format may have.
pub const MAX_EXPONENT: i64 = 1024;

impl fmt::Display for FixedFmtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FixedFmtError::ZeroSize => write!(f, "a fixed format needs a size of at least 1 bit"),
            FixedFmtError::TooWide { storage } => write!(
                f,
                "this format needs {storage} bits of storage, more than the {MAX_STORAGE} a fixed value may take (size ≤ 63 signed, ≤ 64 unsigned)"
            ),
            FixedFmtError::ExponentRange { exp } => write!(
                f,
                "the exponent {exp} is out of range (it must be between -{MAX_EXPONENT} and {MAX_EXPONENT})"
            ),
        }
    }
}

impl FixedFmt {
    /// A checked format: size ≥ 1 and storage (size + sign bit) ≤ 64.
    pub fn new(signed: bool, size: i64, exp: i64) -> Result<FixedFmt, FixedFmtError> {
        if size < 1 {
            return Err(FixedFmtError::ZeroSize);
        }
        let storage = size as u64 + u64::from(signed);
        if storage > u64::from(MAX_STORAGE) {
            return Err(FixedFmtError::TooWide { storage });
        }
        if exp.abs() > MAX_EXPONENT {
            return Err(FixedFmtError::ExponentRange { exp });
        }
        let exp = exp as i32;
        Ok(FixedFmt {
            signed,
            size: size as u32,
            exp,
        })
    }

    /// The symbolic format of a bare `fixed` (docs/language.md R-AUTO-2): its size
    /// and exponent are chosen per shader instance, after checking. Arithmetic on
    /// it stays automatic; it is marked by a size of 0, which no written format
    /// has.
    pub const fn auto(signed: bool) -> FixedFmt {
        FixedFmt {
            signed,
            size: 0,
            exp: 0,
        }
    }

    /// Whether this is the symbolic format of a bare `fixed` ([`FixedFmt::auto`]).
    pub const fn is_auto(self) -> bool {
        self.size == 0
    }

    /// Bits of storage, sign bit included.
    pub fn storage(self) -> u32 {
        self.size + u32::from(self.signed)
    }

    /// Integer bits: size − exponent (may be negative).
    pub fn int_bits(self) -> i64 {
        i64::from(self.size) - i64::from(self.exp)
    }

    /// The comparison result format, `unsigned fixed<1,0>`.
    pub const BOOL: FixedFmt = FixedFmt {
        signed: false,
        size: 1,
        exp: 0,
    };

    /// Builds a format from (signed, size, exp) that may be wider than 64 bits of
    /// storage: an intermediate keeps its top 64 bits, its exponent dropping to fit.
    fn capped(signed: bool, size: i64, exp: i64) -> FixedFmt {
        let size = size.max(1);
        let storage = size + i64::from(signed);
        let (size, exp) = if storage > i64::from(MAX_STORAGE) {
            let drop = storage - i64::from(MAX_STORAGE);
            (size - drop, exp - drop)
        } else {
            (size, exp)
        };
        FixedFmt {
            signed,
            size: size as u32,
            exp: exp.clamp(i64::from(i32::MIN / 4), i64::from(i32::MAX / 4)) as i32,
        }
    }

    /// `a + b` / `a - b`: the binary points align on the larger exponent, the result
    /// grows by one integer bit and is signed if either operand is signed or it is a
    /// subtraction.
    pub fn sum(self, other: FixedFmt, subtract: bool) -> FixedFmt {
        if self.is_auto() || other.is_auto() {
            return FixedFmt::auto(self.signed || other.signed || subtract);
        }
        let exp = i64::from(self.exp.max(other.exp));
        let int = self.int_bits().max(other.int_bits()) + 1;
        FixedFmt::capped(self.signed || other.signed || subtract, int + exp, exp)
    }

    /// `a * b`: sizes and exponents add.
    pub fn product(self, other: FixedFmt) -> FixedFmt {
        if self.is_auto() || other.is_auto() {
            return FixedFmt::auto(self.signed || other.signed);
        }
        FixedFmt::capped(
            self.signed || other.signed,
            i64::from(self.size) + i64::from(other.size),
            i64::from(self.exp) + i64::from(other.exp),
        )
    }

    /// `a / b` keeps precision: fixed<a,ea> / fixed<b,eb> computes (A·2^b)/B, a
    /// fixed<a+b, ea−eb+b>.
    pub fn quotient(self, other: FixedFmt) -> FixedFmt {
        if self.is_auto() || other.is_auto() {
            return FixedFmt::auto(self.signed || other.signed);
        }
        FixedFmt::capped(
            self.signed || other.signed,
            i64::from(self.size) + i64::from(other.size),
            i64::from(self.exp) - i64::from(other.exp) + i64::from(other.size),
        )
    }

    /// `a % b`: the remainder is smaller than `b` in magnitude, so it takes `b`'s
    /// magnitude bits on the common binary point, with the sign of `a`.
    pub fn remainder(self, other: FixedFmt) -> FixedFmt {
        if self.is_auto() || other.is_auto() {
            return FixedFmt::auto(self.signed);
        }
        let exp = i64::from(self.exp.max(other.exp));
        FixedFmt::capped(self.signed, other.int_bits() + exp, exp)
    }

    /// A sum of `n` values of this format grows by ⌈log2 n⌉ bits.
    pub fn sum_of(self, n: u64) -> FixedFmt {
        if self.is_auto() {
            return self;
        }
        let grow = ceil_log2(n);
        FixedFmt::capped(
            self.signed,
            i64::from(self.size) + i64::from(grow),
            i64::from(self.exp),
        )
    }

    /// Unary minus: the result is signed with the same magnitude bits.
    pub fn negated(self) -> FixedFmt {
        FixedFmt {
            signed: true,
            ..self
        }
    }

    /// The smallest format holding both (for `?:` and generic built-ins): common
    /// binary point, the larger integer part, signed if either is.
    pub fn union(self, other: FixedFmt) -> FixedFmt {
        if self.is_auto() || other.is_auto() {
            return FixedFmt::auto(self.signed || other.signed);
        }
        let exp = i64::from(self.exp.max(other.exp));
        let int = self.int_bits().max(other.int_bits());
        FixedFmt::capped(self.signed || other.signed, int + exp, exp)
    }

    /// Whether every value of `self` is a value of `other`.
    pub fn fits_in(self, other: FixedFmt) -> bool {
        if self.is_auto() || other.is_auto() {
            return self.is_auto() && other.is_auto() && (!self.signed || other.signed);
        }
        (!self.signed || other.signed)
            && self.exp <= other.exp
            && self.int_bits() <= other.int_bits()
    }
}

impl fmt::Display for FixedFmt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !self.signed {
            f.write_str("unsigned ")?;
        }
        if self.is_auto() {
            return f.write_str("fixed");
        }
        write!(f, "fixed<{}, {}>", self.size, self.exp)
    }
}

/// ⌈log2 n⌉, with ⌈log2 0⌉ = ⌈log2 1⌉ = 0.
pub fn ceil_log2(n: u64) -> u32 {
    if n <= 1 {
        0
    } else {
        64 - (n - 1).leading_zeros()
    }
}

/// The element (scalar) part of a type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Base {
    Void,
    Float,
    Fixed(FixedFmt),
    /// A string literal; only `printf`'s first argument may be one.
    String,
    /// A type that could not be determined (already reported): silences follow-ups.
    Error,
}

/// A type: a base with array dimensions, outermost first. `float a[2][3]` has
/// dims `[2, 3]`; `a[0]` is a `float[3]`.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Ty {
    pub base: Base,
    pub dims: Vec<u32>,
}

impl Ty {
    pub const fn scalar(base: Base) -> Ty {
        Ty {
            base,
            dims: Vec::new(),
        }
    }
    pub const VOID: Ty = Ty::scalar(Base::Void);
    pub const FLOAT: Ty = Ty::scalar(Base::Float);
    pub const ERROR: Ty = Ty::scalar(Base::Error);
    pub const BOOL: Ty = Ty::scalar(Base::Fixed(FixedFmt::BOOL));

    pub fn fixed(f: FixedFmt) -> Ty {
        Ty::scalar(Base::Fixed(f))
    }
    pub fn array(base: Base, dims: Vec<u32>) -> Ty {
        Ty { base, dims }
    }
    pub fn is_error(&self) -> bool {
        self.base == Base::Error
    }
    pub fn is_void(&self) -> bool {
        self.base == Base::Void && self.dims.is_empty()
    }
    pub fn is_array(&self) -> bool {
        !self.dims.is_empty()
    }
    /// A scalar number (float or fixed).
    pub fn is_numeric_scalar(&self) -> bool {
        self.dims.is_empty() && matches!(self.base, Base::Float | Base::Fixed(_))
    }
    pub fn is_numeric(&self) -> bool {
        matches!(self.base, Base::Float | Base::Fixed(_))
    }
    /// The type of `self[i]`.
    pub fn element(&self) -> Option<Ty> {
        let (_, rest) = self.dims.split_first()?;
        Some(Ty {
            base: self.base,
            dims: rest.to_vec(),
        })
    }
    pub fn with_base(&self, base: Base) -> Ty {
        Ty {
            base,
            dims: self.dims.clone(),
        }
    }
    pub fn element_count(&self) -> u64 {
        self.dims.iter().map(|&d| u64::from(d)).product()
    }
}

impl fmt::Display for Base {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Base::Void => f.write_str("void"),
            Base::Float => f.write_str("float"),
            Base::Fixed(x) => write!(f, "{x}"),
            Base::String => f.write_str("string"),
            Base::Error => f.write_str("{unknown}"),
        }
    }
}

impl fmt::Display for Ty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.base)?;
        for d in &self.dims {
            write!(f, "[{d}]")?;
        }
        Ok(())
    }
}

/// The uniform/varying qualifier. `Uniform < Varying`: joining takes the max.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Qual {
    Uniform,
    Varying,
}

impl Qual {
    pub fn join(self, other: Qual) -> Qual {
        self.max(other)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Qual::Uniform => "uniform",
            Qual::Varying => "varying",
        }
    }
}

impl fmt::Display for Qual {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A binary arithmetic operator, for [`arith_base`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ArithOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
}

/// The scalar result of `a op b` for two numeric bases: mixing fixed and float
/// computes in float; two fixed operands follow the exact, widening rules.
pub fn arith_base(op: ArithOp, a: Base, b: Base) -> Base {
    match (a, b) {
        (Base::Error, _) | (_, Base::Error) => Base::Error,
        (Base::Fixed(x), Base::Fixed(y)) => Base::Fixed(match op {
            ArithOp::Add => x.sum(y, false),
            ArithOp::Sub => x.sum(y, true),
            ArithOp::Mul => x.product(y),
            ArithOp::Div => x.quotient(y),
            ArithOp::Rem => x.remainder(y),
        }),
        (Base::Float | Base::Fixed(_), Base::Float | Base::Fixed(_)) => Base::Float,
        _ => Base::Error,
    }
}

/// The result shape of `a * b` between two arrays: the contraction of the last
/// index of `a` with the first of `b`. `None` when those extents differ.
pub fn contraction_dims(a: &[u32], b: &[u32]) -> Option<(Vec<u32>, u32)> {
    let (&la, a_rest) = a.split_last()?;
    let (&fb, b_rest) = b.split_first()?;
    if la != fb {
        return None;
    }
    let mut dims = a_rest.to_vec();
    dims.extend_from_slice(b_rest);
    Some((dims, la))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(signed: bool, size: u32, exp: i32) -> FixedFmt {
        FixedFmt { signed, size, exp }
    }

    #[test]
    fn storage_limits() {
        assert!(FixedFmt::new(true, 63, 0).is_ok());
        assert_eq!(
            FixedFmt::new(true, 64, 0),
            Err(FixedFmtError::TooWide { storage: 65 })
        );
        assert!(FixedFmt::new(false, 64, 0).is_ok());
        assert_eq!(FixedFmt::new(false, 0, 0), Err(FixedFmtError::ZeroSize));
        assert_eq!(FixedFmt::new(true, 15, 0).map(|f| f.storage()), Ok(16));
        // exponents above the size or below zero are legal
        assert!(FixedFmt::new(false, 8, 12).is_ok());
        assert!(FixedFmt::new(false, 8, -4).is_ok());
        assert_eq!(
            FixedFmt::new(false, 8, -2000),
            Err(FixedFmtError::ExponentRange { exp: -2000 })
        );
    }

    #[test]
    fn add_aligns_and_grows() {
        // fixed<8,4> + fixed<8,8>: integer bits 4 and 0 → 5; exponent 8 → size 13
        let r = fx(true, 8, 4).sum(fx(true, 8, 8), false);
        assert_eq!(r, fx(true, 13, 8));
        // unsigned + unsigned stays unsigned; subtraction is signed
        assert_eq!(fx(false, 8, 0).sum(fx(false, 8, 0), false), fx(false, 9, 0));
        assert_eq!(fx(false, 8, 0).sum(fx(false, 8, 0), true), fx(true, 9, 0));
        assert_eq!(fx(false, 8, 0).sum(fx(true, 4, 0), false), fx(true, 9, 0));
    }

    #[test]
    fn mul_div_rules() {
        assert_eq!(fx(true, 8, 4).product(fx(false, 16, 8)), fx(true, 24, 12));
        assert_eq!(fx(false, 8, 8).product(fx(false, 8, 8)), fx(false, 16, 16));
        // fixed<a,ea> / fixed<b,eb> → fixed<a+b, ea−eb+b>
        assert_eq!(
            fx(false, 16, 8).quotient(fx(false, 8, 4)),
            fx(false, 24, 12)
        );
        assert_eq!(fx(true, 8, 0).quotient(fx(false, 8, 8)), fx(true, 16, 0));
    }

    #[test]
    fn capped_at_64_bits_by_dropping_low_bits() {
        // 40 + 40 bits = 80 bits → keep top 64, exponent drops by 16
        let r = fx(false, 40, 20).product(fx(false, 40, 20));
        assert_eq!(r, fx(false, 64, 24));
        let r = fx(true, 40, 20).product(fx(true, 40, 20));
        assert_eq!(r, fx(true, 63, 23));
        assert_eq!(r.storage(), 64);
        // integer part is kept exactly: size − exp is unchanged
        assert_eq!(r.int_bits(), 40);
    }

    #[test]
    fn contraction_growth() {
        assert_eq!(ceil_log2(1), 0);
        assert_eq!(ceil_log2(2), 1);
        assert_eq!(ceil_log2(3), 2);
        assert_eq!(ceil_log2(4), 2);
        assert_eq!(ceil_log2(5), 3);
        // a 3-element dot product of fixed<8,8> grows 16 → 18 bits
        let p = fx(false, 8, 8).product(fx(false, 8, 8));
        assert_eq!(p.sum_of(3), fx(false, 18, 16));
        assert_eq!(
            contraction_dims(&[3, 4], &[4, 2]),
            Some((vec![3, 2], 4)),
            "matrix · matrix"
        );
        assert_eq!(contraction_dims(&[3], &[3]), Some((vec![], 3)), "dot");
        assert_eq!(contraction_dims(&[3], &[4]), None);
    }

    #[test]
    fn mixed_is_float() {
        assert_eq!(
            arith_base(ArithOp::Add, Base::Float, Base::Fixed(fx(true, 8, 0))),
            Base::Float
        );
        assert_eq!(
            arith_base(ArithOp::Mul, Base::Void, Base::Float),
            Base::Error
        );
    }

    #[test]
    fn display() {
        assert_eq!(
            Ty::array(Base::Float, vec![2, 3]).to_string(),
            "float[2][3]"
        );
        assert_eq!(Ty::BOOL.to_string(), "unsigned fixed<1, 0>");
        assert_eq!(Ty::fixed(fx(true, 16, 8)).to_string(), "fixed<16, 8>");
    }

    fn in_range(stored: i128, f: FixedFmt) -> bool {
        let max = (1i128 << f.size) - 1;
        let min = if f.signed { -(1i128 << f.size) } else { 0 };
        stored >= min && stored <= max
    }

    fn value_in(f: FixedFmt, pick: u64) -> i128 {
        let max = (1i128 << f.size) - 1;
        let min = if f.signed { -(1i128 << f.size) } else { 0 };
        min + (i128::from(pick) % (max - min + 1))
    }

    proptest::proptest! {
        /// Where the result fits 64 bits, + − × ÷ are exact: the exact result of any
        /// two values of the operand formats is a value of the result format.
        #[test]
        fn arithmetic_is_exact_where_it_fits(
            s1 in proptest::bool::ANY, a in 1u32..=24, e1 in -8i32..16, p1 in proptest::num::u64::ANY,
            s2 in proptest::bool::ANY, b in 1u32..=24, e2 in -8i32..16, p2 in proptest::num::u64::ANY,
        ) {
            let x = fx(s1, a, e1);
            let y = fx(s2, b, e2);
            let (va, vb) = (value_in(x, p1), value_in(y, p2));
            // sum and difference on the common binary point
            let sum = x.sum(y, false);
            let e = i64::from(x.exp.max(y.exp));
            let al = |v: i128, ex: i32| v << (e - i64::from(ex));
            proptest::prop_assert_eq!(i64::from(sum.exp), e);
            proptest::prop_assert!(in_range(al(va, x.exp) + al(vb, y.exp), sum), "{x} + {y} = {sum}");
            let diff = x.sum(y, true);
            proptest::prop_assert!(in_range(al(va, x.exp) - al(vb, y.exp), diff), "{x} - {y} = {diff}");
            // product: stored values multiply, exponents add
            let prod = x.product(y);
            proptest::prop_assert_eq!(prod.exp, x.exp + y.exp);
            if !(va == -(1i128 << x.size) && vb == -(1i128 << y.size)) {
                proptest::prop_assert!(in_range(va * vb, prod), "{x} * {y} = {prod}");
            }
            // quotient (A·2^b)/B, for a nonzero divisor
            // (the one quotient that does not fit, the most negative value divided
            // by −1 in stored units, saturates like the product above)
            if vb != 0 && !(va == -(1i128 << x.size) && vb == -1) {
                let q = x.quotient(y);
                proptest::prop_assert_eq!(q.exp, x.exp - y.exp + y.size as i32);
                proptest::prop_assert!(in_range((va << y.size) / vb, q), "{x} / {y} = {q}");
            }
        }

        #[test]
        fn results_always_fit_64_bits(
            s1 in proptest::bool::ANY, a in 1u32..=63, e1 in -70i32..70,
            s2 in proptest::bool::ANY, b in 1u32..=63, e2 in -70i32..70,
        ) {
            let x = fx(s1, a, e1);
            let y = fx(s2, b, e2);
            for r in [x.sum(y, false), x.sum(y, true), x.product(y), x.quotient(y), x.remainder(y), x.union(y), x.sum_of(1000)] {
                proptest::prop_assert!(r.storage() <= 64 && r.size >= 1, "{r:?}");
            }
            // exact where it fits: a sum keeps both integer parts
            let s = x.sum(y, false);
            if s.storage() < 64 {
                proptest::prop_assert!(x.fits_in(s) && y.fits_in(s));
            }
            let u = x.union(y);
            if u.storage() < 64 {
                proptest::prop_assert!(x.fits_in(u) && y.fits_in(u));
            }
        }
    }
}
