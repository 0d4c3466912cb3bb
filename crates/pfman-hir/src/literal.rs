//! Numeric literals as exact values, and how they take the type their context
//! asks for (docs/language.md, R-TY-15: numeric literals are exact uniform constants).

use crate::ty::FixedFmt;

/// An exact dyadic rational `mant × 2^exp2`, `mant` odd (or zero, with `exp2 = 0`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Dyadic {
    pub mant: i128,
    pub exp2: i32,
}

impl Dyadic {
    pub fn new(mant: i128, exp2: i32) -> Dyadic {
        if mant == 0 {
            return Dyadic { mant: 0, exp2: 0 };
        }
        let tz = mant.trailing_zeros();
        Dyadic {
            mant: mant >> tz,
            exp2: exp2.saturating_add(tz as i32),
        }
    }

    pub fn to_f64(self) -> f64 {
        (self.mant as f64) * 2f64.powi(self.exp2)
    }

    /// The integer value, if it is one that fits an `i64`.
    pub fn as_integer(self) -> Option<i64> {
        if self.exp2 < 0 {
            return None;
        }
        let shifted = self
            .mant
            .checked_mul(1i128.checked_shl(self.exp2 as u32)?)?;
        i64::try_from(shifted).ok()
    }

    /// The smallest fixed format that holds this value exactly; `None` when even 64
    /// bits of storage cannot.
    pub fn smallest_fixed(self) -> Option<FixedFmt> {
        let exp = -i64::from(self.exp2);
        if self.mant == 0 {
            return FixedFmt::new(false, 1, 0).ok();
        }
        if self.mant > 0 {
            let bits = 128 - self.mant.leading_zeros();
            FixedFmt::new(false, i64::from(bits.max(1)), exp).ok()
        } else {
            let mag = self.mant.unsigned_abs() - 1;
            let bits = 128 - mag.leading_zeros();
            FixedFmt::new(true, i64::from(bits.max(1)), exp).ok()
        }
    }

    /// Whether `fmt` holds this value exactly.
    pub fn fits_fixed(self, fmt: FixedFmt) -> bool {
        // an automatic format is chosen to hold what it is given (R-AUTO-6)
        if self.mant == 0 || fmt.is_auto() {
            return true;
        }
        // stored = mant × 2^(exp2 + exp) must be an integer in range
        let shift = i64::from(self.exp2) + i64::from(fmt.exp);
        if !(0..=127).contains(&shift) {
            return false;
        }
        let Some(stored) = self.mant.checked_mul(1i128 << shift) else {
            return false;
        };
        let max = (1i128 << fmt.size) - 1;
        let min = if fmt.signed { -(1i128 << fmt.size) } else { 0 };
        stored >= min && stored <= max
    }

    /// Whether an IEEE binary32 holds this value exactly.
    pub fn fits_f32(self) -> bool {
        if self.mant == 0 {
            return true;
        }
        let bits = 128 - self.mant.unsigned_abs().leading_zeros();
        let top = i64::from(self.exp2) + i64::from(bits) - 1;
        bits <= 24 && top <= 127 && i64::from(self.exp2) >= -149
    }
}

/// A numeric literal's value: exact when it is a dyadic rational (`0.5`, `3`),
/// otherwise only its nearest `f64` (`0.1`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LitValue {
    pub approx: f64,
    pub exact: Option<Dyadic>,
}

/// Parses a numeric literal's text: digits, an optional fraction, an optional
/// exponent (`1`, `1.5`, `.5`, `2e-3`), an optional `f`/`F` suffix. `None` when the
/// text is not a number.
pub fn parse_number(text: &str) -> Option<LitValue> {
    let t = text.trim_end_matches(['f', 'F']);
    let approx: f64 = t.parse().ok()?;
    if !approx.is_finite() {
        return None;
    }
    let (mantissa, exp10) = match t.find(['e', 'E']) {
        Some(i) => (&t[..i], t[i + 1..].parse::<i64>().ok()?),
        None => (t, 0),
    };
    let (int, frac) = match mantissa.find('.') {
        Some(i) => (&mantissa[..i], &mantissa[i + 1..]),
        None => (mantissa, ""),
    };
    let digits: String = format!("{int}{frac}");
    let exp10 = exp10 - frac.len() as i64;
    Some(LitValue {
        approx,
        exact: exact_decimal(&digits, exp10),
    })
}

/// digits × 10^exp10 as a dyadic, if it is one representable in 127 bits.
fn exact_decimal(digits: &str, exp10: i64) -> Option<Dyadic> {
    let digits = digits.trim_start_matches('0');
    if digits.is_empty() {
        return Some(Dyadic::new(0, 0));
    }
    if digits.len() > 38 || exp10.abs() > 60 {
        return None;
    }
    let mut n: i128 = digits.parse().ok()?;
    if exp10 >= 0 {
        // n × 10^k = n × 5^k × 2^k
        let five = 5i128.checked_pow(exp10 as u32)?;
        n = n.checked_mul(five)?;
        Some(Dyadic::new(n, exp10 as i32))
    } else {
        // n / 10^k = (n / 5^k) × 2^−k: exact only when 5^k divides n
        let k = (-exp10) as u32;
        let five = 5i128.checked_pow(k)?;
        if n % five != 0 {
            return None;
        }
        Some(Dyadic::new(n / five, -(k as i32)))
    }
}

/// The format a literal that no fixed format holds exactly (`0.1`) takes next to a
/// fixed operand of format `other`: `other`'s size, the exponent chosen so the value
/// fits with the most fraction bits. Returns the format and the value it became.
pub fn rounded_fixed(value: f64, other: FixedFmt) -> Option<(FixedFmt, f64)> {
    let signed = value < 0.0;
    let mag = value.abs();
    let size = other.size.min(if signed { 63 } else { 64 });
    let limit = 2f64.powi(size as i32);
    // the largest exponent with round(mag × 2^e) < 2^size
    let mut exp = if mag > 0.0 {
        size as i32 - mag.log2().floor() as i32 - 1
    } else {
        0
    };
    while exp > -1100 && (mag * 2f64.powi(exp)).round() >= limit {
        exp -= 1;
    }
    let fmt = FixedFmt::new(signed, i64::from(size), i64::from(exp)).ok()?;
    let stored = (value * 2f64.powi(exp)).round_ties_even();
    Some((fmt, stored * 2f64.powi(-exp)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(signed: bool, size: u32, exp: i32) -> FixedFmt {
        FixedFmt { signed, size, exp }
    }

    #[test]
    fn parses_exactly() {
        let v = parse_number("0.5").and_then(|v| v.exact);
        assert_eq!(v, Some(Dyadic { mant: 1, exp2: -1 }));
        let v = parse_number("12").and_then(|v| v.exact);
        assert_eq!(v, Some(Dyadic { mant: 3, exp2: 2 }));
        assert_eq!(parse_number("0.1").map(|v| v.exact), Some(None));
        assert_eq!(
            parse_number("2.5e-1").and_then(|v| v.exact),
            Some(Dyadic { mant: 1, exp2: -2 })
        );
        assert_eq!(
            parse_number("1e3").and_then(|v| v.exact),
            Some(Dyadic::new(1000, 0))
        );
        assert_eq!(
            parse_number(".75").and_then(|v| v.exact),
            Some(Dyadic { mant: 3, exp2: -2 })
        );
        assert!(parse_number("abc").is_none());
        assert!(parse_number("1e999").is_none());
    }

    #[test]
    fn smallest_formats() {
        assert_eq!(Dyadic::new(2, 0).smallest_fixed(), Some(fx(false, 1, -1)));
        assert_eq!(Dyadic::new(0, 0).smallest_fixed(), Some(fx(false, 1, 0)));
        assert_eq!(Dyadic::new(3, -2).smallest_fixed(), Some(fx(false, 2, 2)));
        assert_eq!(Dyadic::new(-1, 0).smallest_fixed(), Some(fx(true, 1, 0)));
        assert_eq!(Dyadic::new(-4, 0).smallest_fixed(), Some(fx(true, 1, -2)));
        assert_eq!(Dyadic::new(-3, 0).smallest_fixed(), Some(fx(true, 2, 0)));
    }

    #[test]
    fn fits() {
        let half = Dyadic::new(1, -1);
        assert!(half.fits_fixed(fx(false, 8, 8)));
        assert!(!half.fits_fixed(fx(false, 8, 0)));
        assert!(Dyadic::new(255, 0).fits_fixed(fx(false, 8, 0)));
        assert!(!Dyadic::new(256, 0).fits_fixed(fx(false, 8, 0)));
        assert!(Dyadic::new(-256, 0).fits_fixed(fx(true, 8, 0)));
        assert!(!Dyadic::new(-1, 0).fits_fixed(fx(false, 8, 0)));
        // fixed<8,-4> steps by 16
        assert!(Dyadic::new(32, 0).fits_fixed(fx(false, 8, -4)));
        assert!(!Dyadic::new(8, 0).fits_fixed(fx(false, 8, -4)));
        assert!(Dyadic::new(16_777_215, 0).fits_f32());
        assert!(!Dyadic::new(16_777_217, 0).fits_f32());
        assert!(Dyadic::new(1, -149).fits_f32());
        assert!(!Dyadic::new(1, -150).fits_f32());
    }

    #[test]
    fn rounding_non_dyadic() {
        let (fmt, v) = rounded_fixed(0.1, fx(false, 8, 8)).unwrap_or((fx(false, 1, 0), 0.0));
        assert_eq!(fmt, fx(false, 8, 11));
        assert_eq!(v, 205.0 / 2048.0);
        let (fmt, v) = rounded_fixed(-0.1, fx(true, 8, 4)).unwrap_or((fx(false, 1, 0), 0.0));
        assert!(fmt.signed);
        assert!((v + 0.1).abs() < 1e-3);
    }

    proptest::proptest! {
        #[test]
        fn smallest_fixed_holds_the_value(m in -1_000_000i128..1_000_000, e in -40i32..40) {
            let d = Dyadic::new(m, e);
            if let Some(f) = d.smallest_fixed() {
                proptest::prop_assert!(d.fits_fixed(f));
                if f.size > 1 {
                    let smaller = FixedFmt { size: f.size - 1, ..f };
                    proptest::prop_assert!(!d.fits_fixed(smaller));
                }
            }
        }
    }
}
