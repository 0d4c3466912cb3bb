//! Values of the interpreter: every number an f64, arrays flattened row-major,
//! and the fixed-point rounding applied where a value is stored or cast.

use pfman_hir::ty::{Base, FixedFmt, Ty};

/// A value: its array dimensions (outermost first; empty for a scalar) and its
/// elements, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Val {
    pub dims: Vec<u32>,
    pub data: Vec<f64>,
}

impl Val {
    pub fn scalar(v: f64) -> Val {
        Val {
            dims: Vec::new(),
            data: vec![v],
        }
    }
    pub fn vec3(v: [f64; 3]) -> Val {
        Val {
            dims: vec![3],
            data: v.to_vec(),
        }
    }
    pub fn zeros(dims: &[u32]) -> Val {
        let n = dims.iter().map(|&d| d as usize).product::<usize>();
        Val {
            dims: dims.to_vec(),
            data: vec![0.0; n],
        }
    }
    pub fn void() -> Val {
        Val {
            dims: Vec::new(),
            data: Vec::new(),
        }
    }
    pub fn is_scalar(&self) -> bool {
        self.dims.is_empty()
    }
    /// The first element (a scalar's value); 0 for an empty value.
    pub fn num(&self) -> f64 {
        self.data.first().copied().unwrap_or(0.0)
    }
    /// The first three elements.
    pub fn as3(&self) -> [f64; 3] {
        let g = |i: usize| self.data.get(i).copied().unwrap_or(0.0);
        [g(0), g(1), g(2)]
    }
    pub fn map(&self, f: impl Fn(f64) -> f64) -> Val {
        Val {
            dims: self.dims.clone(),
            data: self.data.iter().map(|&x| f(x)).collect(),
        }
    }
}

/// Rounds `x` to the format's step (to nearest, ties to even) and saturates it
/// to the format's range: what a store into, or a cast to, `fmt` does.
pub fn round_to_fixed(x: f64, fmt: FixedFmt) -> f64 {
    if x.is_nan() {
        return 0.0;
    }
    let scale = 2f64.powi(fmt.exp);
    let stored = (x * scale).round_ties_even();
    let size = f64::from(fmt.size);
    let (lo, hi) = if fmt.signed {
        (-(2f64.powf(size)), 2f64.powf(size) - 1.0)
    } else {
        (0.0, 2f64.powf(size) - 1.0)
    };
    stored.clamp(lo, hi) / scale
}

/// Converts a value for a store into (or a cast to) type `ty`: fixed elements
/// are quantized; a scalar stored into an array fills it.
pub fn convert(v: Val, ty: &Ty) -> Val {
    let mut v = v;
    let n = ty.element_count() as usize;
    if !ty.dims.is_empty() && v.data.len() != n {
        let fill = v.num();
        v = Val {
            dims: ty.dims.clone(),
            data: vec![fill; n],
        };
    } else if !ty.dims.is_empty() {
        v.dims = ty.dims.clone();
    }
    if let Base::Fixed(fmt) = ty.base
        && !fmt.is_auto()
    {
        v = v.map(|x| round_to_fixed(x, fmt));
    }
    v
}

/// The stored integer of `x` in `fmt` (two's complement within the storage bits).
pub fn to_bits(x: f64, fmt: FixedFmt) -> i128 {
    (round_to_fixed(x, fmt) * 2f64.powi(fmt.exp)) as i128
}

/// The value of stored bits in `fmt`, wrapping to the storage width (bits shifted
/// out are lost).
pub fn from_bits(bits: i128, fmt: FixedFmt) -> f64 {
    let width = fmt.storage().min(127);
    let mask: i128 = (1i128 << width) - 1;
    let mut b = bits & mask;
    if fmt.signed && width > 0 && (b >> (width - 1)) & 1 == 1 {
        b -= 1i128 << width;
    }
    (b as f64) / 2f64.powi(fmt.exp)
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Unit length, computed after scaling by the largest component so tiny and huge
/// vectors stay unit length; the zero vector (or a non-finite one) is zero.
pub fn normalize(v: [f64; 3]) -> [f64; 3] {
    let m = v[0].abs().max(v[1].abs()).max(v[2].abs());
    if !(m > 0.0 && m.is_finite()) {
        return [0.0; 3];
    }
    let w = scale(v, 1.0 / m);
    let len = dot(w, w).sqrt();
    scale(w, 1.0 / len)
}

pub fn length(v: [f64; 3]) -> f64 {
    let m = v[0].abs().max(v[1].abs()).max(v[2].abs());
    if m.is_nan() || m <= 0.0 {
        return 0.0;
    }
    let w = scale(v, 1.0 / m);
    m * dot(w, w).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantize_rounds_to_even_and_saturates() {
        let f = FixedFmt {
            signed: false,
            size: 8,
            exp: 8,
        };
        assert_eq!(round_to_fixed(0.5, f), 0.5);
        assert_eq!(round_to_fixed(2.0, f), 255.0 / 256.0);
        assert_eq!(round_to_fixed(-1.0, f), 0.0);
        // 1.5 / 256 is a tie: to even (2 / 256)
        assert_eq!(round_to_fixed(1.5 / 256.0, f), 2.0 / 256.0);
        let s = FixedFmt {
            signed: true,
            size: 7,
            exp: 0,
        };
        assert_eq!(round_to_fixed(-500.0, s), -128.0);
        assert_eq!(round_to_fixed(500.0, s), 127.0);
    }

    #[test]
    fn normalize_edges() {
        assert_eq!(normalize([0.0; 3]), [0.0; 3]);
        let t = normalize([1e-300, 0.0, 1e-300]);
        assert!((length(t) - 1.0).abs() < 1e-12);
        let h = normalize([1e300, 1e300, 0.0]);
        assert!((length(h) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bits_wrap() {
        let f = FixedFmt {
            signed: false,
            size: 4,
            exp: 0,
        };
        assert_eq!(from_bits(to_bits(9.0, f) << 1, f), 2.0);
    }
}
