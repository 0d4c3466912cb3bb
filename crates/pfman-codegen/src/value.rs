//! Values of the host program: uniform constants (held on the host) and varying
//! fields (in pixel memory), element by element, with their machine formats.

use pfman_sim::{Field, FixedFmt, FloatFmt, Format, Imm, ImmValue, Operand};

thread_local! {
    /// The format the language's `float` lowers to on this thread, for the
    /// emission under way ([`FloatScope`]); IEEE single outside one.
    static FLOAT_FMT: std::cell::Cell<FloatFmt> = const { std::cell::Cell::new(FloatFmt::SINGLE) };
}

thread_local! {
    /// Fraction bits added to (or, negative, taken from) every fractional
    /// fixed format of the emission under way ([`FixedShiftScope`]); 0 outside one.
    static FIXED_SHIFT: std::cell::Cell<i32> = const { std::cell::Cell::new(0) };
}

/// Scales the fixed formats for as long as it lives (`EmitOptions::fixed_shift`):
/// every fixed format with fraction bits (exponent ≥ 1) that the semantic model
/// gives an expression or variable, `fixed<s,e>`, lowers as `fixed<s+k,e+k>`
/// (the same integer range, k more fraction bits; fewer for a negative k), when
/// that is a format the machine has and keeps a fraction bit; integer formats
/// (exponent ≤ 0) stay as they are.
pub struct FixedShiftScope(i32);

impl FixedShiftScope {
    pub fn new(k: i32) -> FixedShiftScope {
        FixedShiftScope(FIXED_SHIFT.with(|c| c.replace(k)))
    }
}

impl Drop for FixedShiftScope {
    fn drop(&mut self) {
        FIXED_SHIFT.with(|c| c.set(self.0));
    }
}

/// `f` with the current [`FixedShiftScope`]'s fraction bits.
pub fn shifted(f: FixedFmt) -> FixedFmt {
    let k = FIXED_SHIFT.with(|c| c.get());
    if k == 0 || f.exp < 1 {
        return f;
    }
    let size = i64::from(f.size) + i64::from(k);
    let exp = f.exp + k;
    if size < 1 || exp < 1 {
        return f;
    }
    let g = FixedFmt::new(f.signed, size as u32, exp);
    if g.is_valid() { g } else { f }
}

/// The format [`Base::Float`] stands for on this thread now.
pub fn float_fmt() -> FloatFmt {
    FLOAT_FMT.with(|c| c.get())
}

/// Sets the format [`Base::Float`] lowers to for as long as the scope lives (an
/// emission with `EmitOptions::float_format`, or the built-in library, which
/// computes in binary32 whatever `float` is); the previous one comes back when
/// it drops. The emitter runs on one thread, so the scope covers all it does.
pub struct FloatScope(FloatFmt);

impl FloatScope {
    pub fn new(fmt: FloatFmt) -> FloatScope {
        FloatScope(FLOAT_FMT.with(|c| c.replace(fmt)))
    }
}

impl Drop for FloatScope {
    fn drop(&mut self) {
        FLOAT_FMT.with(|c| c.set(self.0));
    }
}

/// The machine format of one element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Base {
    /// The language's `float`: IEEE single (`float<8,23>`) unless the emission
    /// asks for another format ([`FloatScope`], [`float_fmt`]).
    Float,
    Fixed(FixedFmt),
}

impl Base {
    pub fn format(self) -> Format {
        match self {
            Base::Float => Format::Float(float_fmt()),
            Base::Fixed(f) => Format::Fixed(f),
        }
    }
    pub fn width(self) -> u32 {
        self.format().width()
    }
    pub fn of_format(f: Format) -> Option<Base> {
        match f {
            Format::Float(x) if x == float_fmt() => Some(Base::Float),
            Format::Float(_) => None,
            Format::Fixed(x) => Some(Base::Fixed(x)),
        }
    }
    /// The one-bit comparison format.
    pub const BOOL: Base = Base::Fixed(FixedFmt::BOOL);
    /// The format of Einstein indices and integer helpers.
    pub const INT: Base = Base::Fixed(FixedFmt::s(31, 0));
}

impl std::fmt::Display for Base {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Base::Float => f.write_str("float"),
            Base::Fixed(x) => write!(f, "{x}"),
        }
    }
}

/// Converts a hir scalar base to a machine format (`None` for void, strings, errors).
pub fn base_of(b: pfman_hir::ty::Base) -> Option<Base> {
    match b {
        pfman_hir::ty::Base::Float => Some(Base::Float),
        // an automatic format has no machine format until it is chosen
        pfman_hir::ty::Base::Fixed(f) if f.is_auto() => None,
        pfman_hir::ty::Base::Fixed(f) => {
            Some(Base::Fixed(shifted(FixedFmt::new(f.signed, f.size, f.exp))))
        }
        _ => None,
    }
}

/// Rounds a host value into a format: for float, to the nearest value of the
/// current float format (binary32 by default) with ties to even; for fixed, round
/// to nearest (ties to even) at the format's exponent and saturate (exact for
/// formats up to 53 bits, the precision of the host's f64).
pub fn quantize(v: f64, b: Base) -> f64 {
    match b {
        Base::Float => round_float(v, float_fmt()),
        Base::Fixed(f) => {
            if v.is_nan() {
                return 0.0;
            }
            let scale = 2f64.powi(f.exp);
            let s = (v * scale).round_ties_even();
            let lo = f.min_stored() as f64;
            let hi = f.max_stored() as f64;
            s.clamp(lo, hi) / scale
        }
    }
}

/// `v` rounded to the nearest value of `fmt` (ties to even), as the machine
/// rounds a float result: gradual underflow, overflow to ±infinity, NaN kept.
/// Binary32 goes through the host's `f32`; a narrower format is rounded at its
/// quantum, exact since the quantum is a power of two within f64's range.
pub fn round_float(v: f64, fmt: FloatFmt) -> f64 {
    if fmt == FloatFmt::SINGLE {
        return f64::from(v as f32);
    }
    if !v.is_finite() || v == 0.0 {
        return v;
    }
    let bias = fmt.bias();
    let emin = 1 - bias;
    // the exponent of v's leading bit (exact: f64's own exponent field, v normal
    // in f64 for every float format the machine has)
    let e = (((v.abs().to_bits() >> 52) & 0x7ff) as i32 - 1023).max(emin);
    let quantum = 2f64.powi(e - fmt.frac_bits as i32);
    let r = (v / quantum).round_ties_even() * quantum;
    let max = (2.0 - 2f64.powi(-(fmt.frac_bits as i32))) * 2f64.powi(bias);
    if r.abs() > max {
        if r > 0.0 {
            f64::INFINITY
        } else {
            f64::NEG_INFINITY
        }
    } else if r == 0.0 {
        0.0f64.copysign(v)
    } else {
        r
    }
}

/// One element: a host constant or a pixel field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Elem {
    K(f64),
    F(Field),
}

impl Elem {
    pub fn konst(self) -> Option<f64> {
        match self {
            Elem::K(v) => Some(v),
            Elem::F(_) => None,
        }
    }
}

/// A value: a base format, array dimensions (outermost first) and its elements in
/// row-major order.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub base: Base,
    pub dims: Vec<u32>,
    pub elems: Vec<Elem>,
}

impl Value {
    pub fn scalar(base: Base, e: Elem) -> Value {
        Value {
            base,
            dims: Vec::new(),
            elems: vec![e],
        }
    }
    pub fn konst(base: Base, v: f64) -> Value {
        Value::scalar(base, Elem::K(quantize(v, base)))
    }
    pub fn is_uniform(&self) -> bool {
        self.elems.iter().all(|e| matches!(e, Elem::K(_)))
    }
    pub fn is_scalar(&self) -> bool {
        self.dims.is_empty()
    }
    /// The first element's constant, if the value is a uniform scalar.
    pub fn as_const(&self) -> Option<f64> {
        if self.elems.len() == 1 {
            self.elems.first().and_then(|e| e.konst())
        } else {
            None
        }
    }
    pub fn fields(&self) -> impl Iterator<Item = Field> + '_ {
        self.elems.iter().filter_map(|e| match e {
            Elem::F(f) => Some(*f),
            Elem::K(_) => None,
        })
    }
}

/// An immediate for a host constant in a format.
pub fn imm(v: f64, b: Base) -> Operand {
    let fmt = b.format();
    let value = if v.is_finite() {
        ImmValue::Real(v)
    } else if v.is_nan() {
        match fmt {
            Format::Float(f) => ImmValue::Bits(f.canonical_nan()),
            Format::Fixed(_) => ImmValue::Int(0),
        }
    } else {
        match fmt {
            Format::Float(f) => {
                let inf = ((1u64 << f.exp_bits) - 1) << f.frac_bits;
                let sign = if v < 0.0 {
                    1u64 << (f.exp_bits + f.frac_bits)
                } else {
                    0
                };
                ImmValue::Bits(inf | sign)
            }
            Format::Fixed(_) => ImmValue::Real(if v < 0.0 { -1e300 } else { 1e300 }),
        }
    };
    Operand::Imm(Imm {
        value,
        fmt: Some(fmt),
    })
}

pub fn operand(e: Elem, b: Base) -> Operand {
    match e {
        Elem::K(v) => imm(v, b),
        Elem::F(f) => Operand::Field(f),
    }
}
