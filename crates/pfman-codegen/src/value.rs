//! Values of the host program: uniform constants (held on the host) and varying
//! fields (in pixel memory), element by element, with their machine formats.

use pfman_sim::{Field, FixedFmt, FloatFmt, Format, Imm, ImmValue, Operand};

/// The machine format of one element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Base {
    /// IEEE single (`float<8,23>`), the only float format the language has.
    Float,
    Fixed(FixedFmt),
}

impl Base {
    pub fn format(self) -> Format {
        match self {
            Base::Float => Format::Float(FloatFmt::SINGLE),
            Base::Fixed(f) => Format::Fixed(f),
        }
    }
    pub fn width(self) -> u32 {
        self.format().width()
    }
    pub fn of_format(f: Format) -> Option<Base> {
        match f {
            Format::Float(x) if x == FloatFmt::SINGLE => Some(Base::Float),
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
        pfman_hir::ty::Base::Fixed(f) => Some(Base::Fixed(FixedFmt::new(f.signed, f.size, f.exp))),
        _ => None,
    }
}

/// Rounds a host value into a format: binary32 for float; for fixed, round to
/// nearest (ties to even) at the format's exponent and saturate (exact for formats
/// up to 53 bits, the precision of the host's f64).
pub fn quantize(v: f64, b: Base) -> f64 {
    match b {
        Base::Float => f64::from(v as f32),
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
