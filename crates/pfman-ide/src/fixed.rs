//! Types as editors show them: `varying signed fixed<15,8>`, and a fixed format
//! spelled out (size, exponent, signedness, storage bits, range, step).

use pfman_hir::env::{Callee, Candidate, FnSig};
use pfman_hir::ty::{Base, FixedFmt, Qual, Ty};

use crate::Db;

/// `varying signed fixed<15,8>[3]`, `uniform float`.
pub fn type_text(ty: &Ty, qual: Qual) -> String {
    let mut s = format!("{qual} {}", base_text(&ty.base));
    for d in &ty.dims {
        s.push_str(&format!("[{d}]"));
    }
    s
}

/// `varying float f(uniform signed fixed<16,8> x)`: a function's signature with
/// its types spelled as [`type_text`] spells them, the one spelling hover,
/// signature help, symbols and completion share.
pub fn signature_text(sig: &FnSig) -> String {
    let ret = match sig.kind {
        Some(k) => k.as_str().to_string(),
        None => type_text(&sig.ret_ty, sig.ret_qual),
    };
    let params: Vec<String> = sig.params.iter().map(param_text).collect();
    let ext = match &sig.extern_abi {
        Some(a) => format!("extern \"{a}\" "),
        None => String::new(),
    };
    format!("{ext}{ret} {}({})", sig.name, params.join(", "))
}

/// `uniform signed fixed<16,8> x`.
pub fn param_text(p: &pfman_hir::env::ParamSig) -> String {
    format!("{} {}", type_text(&p.ty, p.qual), p.name)
}

/// An overload as the editor shows it: a user function's [`signature_text`], a
/// built-in's own display.
pub fn candidate_text(db: &dyn Db, c: &Candidate) -> String {
    match c.callee {
        Callee::Fn(loc) => pfman_hir::queries::fn_sig(db, loc.file, loc.index)
            .map_or_else(|| c.display.clone(), signature_text),
        Callee::Intrinsic(_) => c.display.clone(),
    }
}

/// `signed fixed<15,8>`, `float`.
pub fn base_text(base: &Base) -> String {
    match base {
        Base::Fixed(f) if f.is_auto() => {
            format!("{} fixed", if f.signed { "signed" } else { "unsigned" })
        }
        Base::Fixed(f) => format!(
            "{} fixed<{},{}>",
            if f.signed { "signed" } else { "unsigned" },
            f.size,
            f.exp
        ),
        other => other.to_string(),
    }
}

/// `size 15 · exponent 8 · signed · 16 bits · range [−128, 127.996] · step 1/256`.
pub fn describe(f: FixedFmt) -> String {
    let (lo, hi) = range(f);
    format!(
        "size {} · exponent {} · {} · {} bits · range [{}, {}] · step {}",
        f.size,
        minus(f.exp.to_string()),
        if f.signed { "signed" } else { "unsigned" },
        f.storage(),
        number(lo),
        number(hi),
        step(f.exp)
    )
}

/// The smallest and largest real values of a format.
pub fn range(f: FixedFmt) -> (f64, f64) {
    let scale = 2f64.powi(-f.exp);
    let max_stored = 2f64.powi(i32::try_from(f.size).unwrap_or(64)) - 1.0;
    let lo = if f.signed {
        -(max_stored + 1.0) * scale
    } else {
        0.0
    };
    (lo, max_stored * scale)
}

/// `1/256` for exponent 8, `2^−40` for exponent 40, `4` for exponent −2.
pub fn step(exp: i32) -> String {
    if exp == 0 {
        "1".to_string()
    } else if (1..=30).contains(&exp) {
        format!("1/{}", 1u64 << exp)
    } else if (-62..0).contains(&exp) {
        format!("{}", 1u64 << (-exp))
    } else {
        format!("2^{}", minus((-i64::from(exp)).to_string()))
    }
}

/// Six significant digits, trailing zeros trimmed, a real minus sign.
pub fn number(x: f64) -> String {
    if x == 0.0 {
        return "0".to_string();
    }
    let a = x.abs();
    let s = if !(1e-6..1e15).contains(&a) {
        format!("{x:.5e}")
    } else {
        let digits = 6 - (a.log10().floor() as i32 + 1);
        let digits = usize::try_from(digits.max(0)).unwrap_or(0);
        let s = format!("{x:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    minus(s)
}

fn minus(s: String) -> String {
    s.replace('-', "−")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(signed: bool, size: i64, exp: i64) -> FixedFmt {
        FixedFmt::new(signed, size, exp).unwrap()
    }

    #[test]
    fn the_issue_example() {
        assert_eq!(
            describe(fmt(true, 15, 8)),
            "size 15 · exponent 8 · signed · 16 bits · range [−128, 127.996] · step 1/256"
        );
    }

    #[test]
    fn unsigned_and_negative_exponent() {
        assert_eq!(
            describe(fmt(false, 8, -2)),
            "size 8 · exponent −2 · unsigned · 8 bits · range [0, 1020] · step 4"
        );
        assert_eq!(range(fmt(false, 1, 0)), (0.0, 1.0));
    }

    #[test]
    fn extremes() {
        let f = fmt(true, 63, 0);
        assert_eq!(f.storage(), 64);
        assert_eq!(number(range(f).0), "−9.22337e18");
        assert_eq!(step(40), "2^−40");
        assert_eq!(step(-70), "2^70");
        assert_eq!(number(0.000244140625), "0.000244141");
    }

    #[test]
    fn type_texts() {
        let t = Ty::array(Base::Fixed(fmt(true, 15, 8)), vec![3]);
        assert_eq!(
            type_text(&t, Qual::Varying),
            "varying signed fixed<15,8>[3]"
        );
        assert_eq!(type_text(&Ty::FLOAT, Qual::Uniform), "uniform float");
    }
}
