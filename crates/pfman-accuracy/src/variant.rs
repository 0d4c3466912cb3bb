//! Precision variants: the knobs a render can turn (each a documented axis of
//! docs/accuracy.md) and the `--variants` spec that lists them.

use pfman_sim::FloatFmt;

/// One precision variant: a name and the knobs it sets. The knobs are what the
/// code generator exposes (through pfman-render's `RenderOptions`), nothing of
/// the language beyond them; [`crate::sweep::render_options`] is the one place
/// that turns them into a render's options.
///
/// - `float_format`: the format the shaders' `float` lowers to
///   (pfman-codegen's `EmitOptions::float_format`; `None` is IEEE single);
/// - `fixed_shift`: fraction bits added to every fractional fixed format the
///   shaders compute in (`fixed<s,e>` → `fixed<s+k,e+k>`; negative: taken away;
///   `EmitOptions::fixed_shift`).
///
/// **Hook for automatic fixed formats** (issue #12, under way in #15): that axis
/// becomes a field here (the error bound in 1/255 steps the format choice must
/// meet), a spelling in [`parse_variants`] (`auto:BOUND`, refused until then)
/// and one line in `render_options`; the sweep, the figures, the Pareto front
/// and the reports take any variant as it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub name: String,
    pub float_format: Option<FloatFmt>,
    pub fixed_shift: i32,
}

impl Variant {
    /// The variant with every knob at its default: IEEE single, as written.
    pub fn binary32() -> Variant {
        Variant::float(FloatFmt::SINGLE)
    }

    pub fn float(f: FloatFmt) -> Variant {
        Variant {
            name: float_name(f),
            float_format: (f != FloatFmt::SINGLE).then_some(f),
            fixed_shift: 0,
        }
    }

    /// The name of a variant with these knobs: its parts joined by `/`
    /// (`e8m16/fixed+2`); `e8m23` for every knob at its default.
    pub fn named(float_format: Option<FloatFmt>, fixed_shift: i32) -> Variant {
        let mut parts = Vec::new();
        if let Some(f) = float_format.filter(|&f| f != FloatFmt::SINGLE) {
            parts.push(float_name(f));
        }
        if fixed_shift != 0 {
            parts.push(format!("fixed{fixed_shift:+}"));
        }
        if parts.is_empty() {
            parts.push(float_name(FloatFmt::SINGLE));
        }
        Variant {
            name: parts.join("/"),
            float_format: float_format.filter(|&f| f != FloatFmt::SINGLE),
            fixed_shift,
        }
    }

    /// The float format this variant's shaders compute in.
    pub fn float_fmt(&self) -> FloatFmt {
        self.float_format.unwrap_or(FloatFmt::SINGLE)
    }
}

/// `e8m23` for IEEE single, `eEmM` in general.
pub fn float_name(f: FloatFmt) -> String {
    format!("e{}m{}", f.exp_bits, f.frac_bits)
}

/// The float formats of the default sweep: binary32 down to half precision.
pub const DEFAULT_FLOATS: &[FloatFmt] = &[
    FloatFmt::SINGLE,
    FloatFmt::new(8, 16),
    FloatFmt::new(8, 12),
    FloatFmt::new(8, 10),
    FloatFmt::new(8, 7),
    FloatFmt::new(5, 10),
];

/// The variants of the default sweep ([`DEFAULT_FLOATS`]).
pub fn default_variants() -> Vec<Variant> {
    DEFAULT_FLOATS.iter().map(|&f| Variant::float(f)).collect()
}

/// Parses a float format `eEmM` (E exponent bits 2–8, M fraction bits 1–23).
pub fn parse_float(s: &str) -> Result<FloatFmt, String> {
    let t = s.trim().to_ascii_lowercase();
    let form = || {
        format!(
            "`{s}` is not a float format eEmM (E exponent bits 2-8, M fraction bits 1-23: \
             e8m23, e8m16, e5m10, …)"
        )
    };
    let (e, m) = t
        .strip_prefix('e')
        .and_then(|r| r.split_once('m'))
        .ok_or_else(form)?;
    let (Ok(e), Ok(m)) = (e.parse::<u32>(), m.parse::<u32>()) else {
        return Err(form());
    };
    let f = FloatFmt::new(e, m);
    if !f.is_valid() {
        return Err(format!(
            "`{s}` is not a float format the machine has (exponent bits 2-8, fraction bits 1-23)"
        ));
    }
    Ok(f)
}

/// Parses `--variants SPEC`: a comma-separated list of variants, each `floats`
/// (the variants of [`DEFAULT_FLOATS`]) or knobs joined by `/`: a float format
/// `eEmM`, `fixed+K` or `fixed-K` (K fraction bits more or fewer in every
/// fractional fixed format, 1–32), e.g. `e8m16/fixed+2`. Duplicates are dropped
/// (the first kept). `auto:BOUND` (automatic fixed formats) is refused until the
/// code generator chooses formats.
pub fn parse_variants(spec: &str) -> Result<Vec<Variant>, String> {
    let mut out: Vec<Variant> = Vec::new();
    for item in spec.split(',').map(str::trim) {
        if item.is_empty() {
            return Err(format!(
                "`{spec}` has an empty variant (two commas, or one at an end)"
            ));
        }
        let new: Vec<Variant> = if item.eq_ignore_ascii_case("floats") {
            default_variants()
        } else if item.to_ascii_lowercase().starts_with("auto") {
            return Err(format!(
                "`{item}`: automatic fixed formats are not an axis yet (the code generator \
                 does not choose formats); use float formats eEmM"
            ));
        } else {
            let (mut float, mut shift) = (None, None);
            for part in item.split('/').map(str::trim) {
                let lower = part.to_ascii_lowercase();
                if let Some(k) = lower.strip_prefix("fixed") {
                    let k: i32 = k.strip_prefix('+').unwrap_or(k).parse().map_err(|_| {
                        format!("`{part}` is not fixed+K or fixed-K with a whole number K")
                    })?;
                    if k == 0 || k.abs() > 32 || shift.replace(k).is_some() {
                        return Err(format!(
                            "`{item}`: give one fixed+K or fixed-K with K from 1 to 32"
                        ));
                    }
                } else if float.replace(parse_float(part)?).is_some() {
                    return Err(format!("`{item}` names two float formats"));
                }
            }
            vec![Variant::named(float, shift.unwrap_or(0))]
        };
        for v in new {
            if !out.iter().any(|o| o.name == v.name) {
                out.push(v);
            }
        }
    }
    if out.is_empty() {
        return Err("no variant given".into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_into_named_variants() {
        let v = parse_variants("e8m23, e8m16,E5M10,e8m16").expect("parses");
        let names: Vec<&str> = v.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["e8m23", "e8m16", "e5m10"]);
        assert_eq!(v[0].float_format, None);
        assert_eq!(v[1].float_format, Some(FloatFmt::new(8, 16)));
        assert_eq!(
            parse_variants("floats").map(|v| v.len()),
            Ok(DEFAULT_FLOATS.len())
        );
        let v = parse_variants("fixed+2,e8m16/fixed-3,FIXED-3/e8m23").expect("parses");
        let names: Vec<&str> = v.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["fixed+2", "e8m16/fixed-3", "fixed-3"]);
        assert_eq!(
            (v[1].float_format, v[1].fixed_shift),
            (Some(FloatFmt::new(8, 16)), -3)
        );
    }

    #[test]
    fn bad_specs_say_why() {
        for (spec, says) in [
            ("e9m3", "machine has"),
            ("e8m24", "machine has"),
            ("fp16", "not a float format"),
            ("e8m10,,e8m7", "empty variant"),
            ("auto:1", "automatic fixed"),
            ("fixed+0", "from 1 to 32"),
            ("fixed+x", "whole number"),
            ("e8m10/e8m7", "two float formats"),
        ] {
            let e = parse_variants(spec).expect_err(spec);
            assert!(e.contains(says), "{spec}: {e}");
        }
    }
}
