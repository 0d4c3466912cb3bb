//! Overload resolution (docs/language.md, R-CALL-1): every argument is ranked —
//! exact match, then uniform → varying, then a fixed format change, then
//! fixed ↔ float — and the best candidate must be at least as good on every
//! argument and better on one.

use std::fmt;

use crate::literal::LitValue;
use crate::ty::{Base, FixedFmt, Qual, Ty};

/// A parameter of a candidate signature.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum ParamTy {
    Concrete {
        ty: Ty,
        qual: Qual,
    },
    /// `fixed<s,e>` with the dimensions given, one format shared by every generic
    /// parameter of the signature; the qualifier follows the argument.
    GenericFixed {
        dims: Vec<u32>,
    },
    /// A string literal (`printf`'s format).
    StringLit,
}

/// A candidate's result.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum RetTy {
    Concrete {
        ty: Ty,
        qual: Qual,
    },
    /// The deduced `fixed<s,e>`, varying if any argument is.
    GenericFixed {
        dims: Vec<u32>,
    },
}

/// A candidate's signature.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Sig {
    pub params: Vec<ParamTy>,
    /// Any number of further arguments of any type (`printf`).
    pub variadic: bool,
    /// Parameters from this index on have defaults and may be left out (shading
    /// functions).
    pub required: usize,
    pub ret: RetTy,
}

impl fmt::Display for ParamTy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamTy::Concrete { ty, qual } => write!(f, "{qual} {ty}"),
            ParamTy::GenericFixed { dims } => {
                f.write_str("fixed<s, e>")?;
                dims.iter().try_for_each(|d| write!(f, "[{d}]"))
            }
            ParamTy::StringLit => f.write_str("string"),
        }
    }
}

impl fmt::Display for RetTy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RetTy::Concrete { ty, qual } => write!(f, "{qual} {ty}"),
            RetTy::GenericFixed { dims } => {
                f.write_str("fixed<s, e>")?;
                dims.iter().try_for_each(|d| write!(f, "[{d}]"))
            }
        }
    }
}

/// What is known about one argument of a call.
#[derive(Clone, Debug, PartialEq)]
pub struct ArgInfo {
    pub ty: Ty,
    pub qual: Qual,
    /// The literal values when the argument is a numeric literal (one value) or an
    /// inline array of literals (its elements, in order).
    pub lits: Option<Vec<LitValue>>,
    /// The argument is a string literal.
    pub is_string: bool,
}

impl ArgInfo {
    pub fn new(ty: Ty, qual: Qual) -> ArgInfo {
        ArgInfo {
            ty,
            qual,
            lits: None,
            is_string: false,
        }
    }
}

/// The conversion one argument needs, best first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Rank {
    Exact,
    ToVarying,
    FormatChange,
    FixedFloat,
}

fn lit_fits(lits: &[LitValue], base: Base) -> bool {
    lits.iter().all(|l| match (l.exact, base) {
        (_, Base::Float) => true,
        (Some(d), Base::Fixed(f)) => d.fits_fixed(f),
        _ => false,
    })
}

/// Ranks passing `arg` to a parameter of type `ty` and qualifier `qual`, or says why
/// it cannot be passed.
pub fn rank_arg(arg: &ArgInfo, ty: &Ty, qual: Qual) -> Result<Rank, String> {
    if arg.is_string {
        return Err("a string literal is only allowed as printf's format".into());
    }
    if !arg.ty.is_error() && !ty.is_error() && arg.ty.dims != ty.dims {
        return Err(format!("expects {ty}, the argument is {}", arg.ty));
    }
    let qrank = match (arg.qual, qual) {
        (Qual::Varying, Qual::Uniform) => {
            return Err(format!(
                "the argument is varying, the parameter is uniform {ty}"
            ));
        }
        (Qual::Uniform, Qual::Varying) => Rank::ToVarying,
        _ => Rank::Exact,
    };
    if arg.ty.is_error() || ty.is_error() {
        return Ok(qrank);
    }
    if arg.ty.dims != ty.dims {
        return Err(format!("expects {ty}, the argument is {}", arg.ty));
    }
    let trank = match (arg.ty.base, ty.base) {
        (Base::Void, _) | (_, Base::Void) => {
            return Err("a void value cannot be passed".into());
        }
        (a, b) if !a_is_num(a) || !a_is_num(b) => {
            return Err(format!("expects {ty}, the argument is {}", arg.ty));
        }
        (_, b) if arg.lits.as_deref().is_some_and(|l| lit_fits(l, b)) => Rank::Exact,
        (Base::Float, Base::Float) => Rank::Exact,
        (Base::Fixed(a), Base::Fixed(b)) if a == b => Rank::Exact,
        // a bare `fixed` parameter takes the argument's format (R-AUTO-4)
        (Base::Fixed(_), Base::Fixed(b)) if b.is_auto() => Rank::Exact,
        (Base::Fixed(_), Base::Fixed(_)) => Rank::FormatChange,
        _ if arg.lits.is_some() => Rank::FormatChange,
        _ => Rank::FixedFloat,
    };
    Ok(qrank.max(trank))
}

fn a_is_num(b: Base) -> bool {
    matches!(b, Base::Float | Base::Fixed(_) | Base::Error)
}

/// A candidate that can take the arguments: its per-argument ranks and result.
#[derive(Clone, Debug, PartialEq)]
pub struct Viable {
    pub ranks: Vec<Rank>,
    pub ret_ty: Ty,
    pub ret_qual: Qual,
    /// The format a generic candidate was instantiated at.
    pub generic: Option<FixedFmt>,
    /// Literal arguments this candidate takes as fixed values (the tie-break:
    /// where nothing else decides, literals are float).
    pub lits_as_fixed: usize,
    /// Per argument: passing it needs uniform → varying. A uniform argument prefers
    /// the uniform overload of an otherwise equal pair, even where a format change
    /// outranks (and so hides) the qualifier conversion in `ranks`.
    pub to_varying: Vec<bool>,
}

/// Checks one candidate against the arguments.
pub fn check_candidate(sig: &Sig, args: &[ArgInfo]) -> Result<Viable, String> {
    if args.len() < sig.required || (!sig.variadic && args.len() > sig.params.len()) {
        let n = sig.params.len();
        let want = if sig.variadic {
            format!("at least {}", sig.required)
        } else if sig.required == n {
            format!("{n}")
        } else {
            format!("{} to {n}", sig.required)
        };
        return Err(format!(
            "takes {want} argument{}, the call passes {}",
            if n == 1 { "" } else { "s" },
            args.len()
        ));
    }
    // the generic format: the union of the formats of the fixed arguments that are
    // not literals
    let mut generic: Option<FixedFmt> = None;
    for (p, a) in sig.params.iter().zip(args) {
        if let (ParamTy::GenericFixed { .. }, Base::Fixed(f), None) = (p, a.ty.base, &a.lits) {
            generic = Some(generic.map_or(f, |g| g.union(f)));
        }
    }
    let mut ranks = Vec::with_capacity(args.len());
    let mut any_varying = false;
    let mut lits_as_fixed = 0;
    let mut to_varying = Vec::with_capacity(args.len());
    for (i, a) in args.iter().enumerate() {
        any_varying |= a.qual == Qual::Varying;
        to_varying.push(
            a.qual == Qual::Uniform
                && matches!(
                    sig.params.get(i),
                    Some(ParamTy::Concrete {
                        qual: Qual::Varying,
                        ..
                    })
                ),
        );
        let r = match sig.params.get(i) {
            Some(ParamTy::Concrete { ty, qual }) => rank_arg(a, ty, *qual),
            Some(ParamTy::GenericFixed { dims }) => match generic {
                None => Err(
                    "the fixed format cannot be told from these arguments (none is a fixed value)"
                        .to_string(),
                ),
                Some(g) => {
                    let ty = Ty::array(Base::Fixed(g), dims.clone());
                    rank_arg(a, &ty, a.qual)
                }
            },
            Some(ParamTy::StringLit) if a.is_string => Ok(Rank::Exact),
            Some(ParamTy::StringLit) => Err("the first argument must be a string literal".into()),
            None if a.is_string => {
                Err("a string literal is only allowed as printf's format".into())
            }
            None if a.ty.is_void() => Err("a void value cannot be passed".into()),
            None => Ok(Rank::Exact),
        };
        let takes_fixed = match sig.params.get(i) {
            Some(ParamTy::Concrete { ty, .. }) => matches!(ty.base, Base::Fixed(_)),
            Some(ParamTy::GenericFixed { .. }) => true,
            _ => false,
        };
        if takes_fixed && a.lits.is_some() {
            lits_as_fixed += 1;
        }
        ranks.push(r.map_err(|e| format!("argument {}: {e}", i + 1))?);
    }
    let (ret_ty, ret_qual) = match &sig.ret {
        RetTy::Concrete { ty, qual } => (ty.clone(), *qual),
        RetTy::GenericFixed { dims } => {
            let base = generic.map_or(Base::Error, Base::Fixed);
            let q = if any_varying {
                Qual::Varying
            } else {
                Qual::Uniform
            };
            (Ty::array(base, dims.clone()), q)
        }
    };
    Ok(Viable {
        ranks,
        ret_ty,
        ret_qual,
        generic,
        lits_as_fixed,
        to_varying,
    })
}

/// `a` and `b` rank alike and `a` converts fewer uniform arguments to varying: it
/// needs uniform → varying on a subset of the arguments `b` does.
fn better_qual(a: &Viable, b: &Viable) -> bool {
    a.ranks == b.ranks
        && a.to_varying
            .iter()
            .zip(&b.to_varying)
            .all(|(x, y)| !x || *y)
        && a.to_varying
            .iter()
            .zip(&b.to_varying)
            .any(|(x, y)| !x && *y)
}

/// `a` is at least as good as `b` on every argument and better on one.
pub fn better(a: &[Rank], b: &[Rank]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

/// The outcome of resolving a call against its candidates (indices into them).
#[derive(Clone, Debug, PartialEq)]
pub enum Resolution {
    Chosen(usize, Viable),
    /// No candidate takes the arguments: why each fails.
    NoViable(Vec<(usize, String)>),
    /// The best candidates are tied.
    Ambiguous(Vec<usize>),
}

/// Resolves a call.
pub fn resolve(sigs: &[&Sig], args: &[ArgInfo]) -> Resolution {
    let mut viable = Vec::new();
    let mut failures = Vec::new();
    for (i, s) in sigs.iter().enumerate() {
        match check_candidate(s, args) {
            Ok(v) => viable.push((i, v)),
            Err(e) => failures.push((i, e)),
        }
    }
    if viable.is_empty() {
        return Resolution::NoViable(failures);
    }
    let best_of = |set: &[(usize, Viable)]| {
        set.iter().position(|(i, v)| {
            set.iter()
                .all(|(j, w)| i == j || better(&v.ranks, &w.ranks))
        })
    };
    match best_of(&viable) {
        Some(b) => {
            let (i, v) = viable.swap_remove(b);
            Resolution::Chosen(i, v)
        }
        None => {
            // among the candidates no other beats, and no otherwise equal one beats
            // by keeping uniform arguments uniform, the one taking the fewest
            // literals as fixed values wins (literals are float where nothing asks)
            let undominated: Vec<(usize, Viable)> = viable
                .iter()
                .filter(|(i, v)| {
                    !viable
                        .iter()
                        .any(|(j, w)| i != j && (better(&w.ranks, &v.ranks) || better_qual(w, v)))
                })
                .cloned()
                .collect();
            let fewest = undominated
                .iter()
                .map(|(_, v)| v.lits_as_fixed)
                .min()
                .unwrap_or(0);
            let mut least: Vec<(usize, Viable)> = undominated
                .into_iter()
                .filter(|(_, v)| v.lits_as_fixed == fewest)
                .collect();
            if least.len() == 1
                && let Some((i, v)) = least.pop()
            {
                return Resolution::Chosen(i, v);
            }
            // the tied ones: those no other viable candidate beats
            let tied = viable
                .iter()
                .filter(|(i, v)| {
                    !viable
                        .iter()
                        .any(|(j, w)| i != j && (better(&w.ranks, &v.ranks) || better_qual(w, v)))
                })
                .map(|(i, _)| *i)
                .collect();
            Resolution::Ambiguous(tied)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::literal::parse_number;

    fn fx(size: u32, exp: i32) -> Ty {
        Ty::fixed(FixedFmt {
            signed: true,
            size,
            exp,
        })
    }
    fn conc(ty: Ty, qual: Qual) -> ParamTy {
        ParamTy::Concrete { ty, qual }
    }
    fn sig(params: Vec<ParamTy>, ret: Ty, qual: Qual) -> Sig {
        Sig {
            required: params.len(),
            params,
            variadic: false,
            ret: RetTy::Concrete { ty: ret, qual },
        }
    }
    fn lit(text: &str) -> ArgInfo {
        ArgInfo {
            lits: parse_number(text).map(|l| vec![l]),
            ..ArgInfo::new(Ty::FLOAT, Qual::Uniform)
        }
    }

    /// `max`: uniform float, varying float, generic fixed.
    fn max_set() -> Vec<Sig> {
        let u = Qual::Uniform;
        let v = Qual::Varying;
        vec![
            sig(vec![conc(Ty::FLOAT, u), conc(Ty::FLOAT, u)], Ty::FLOAT, u),
            sig(vec![conc(Ty::FLOAT, v), conc(Ty::FLOAT, v)], Ty::FLOAT, v),
            Sig {
                params: vec![
                    ParamTy::GenericFixed { dims: vec![] },
                    ParamTy::GenericFixed { dims: vec![] },
                ],
                variadic: false,
                required: 2,
                ret: RetTy::GenericFixed { dims: vec![] },
            },
        ]
    }

    #[test]
    fn uniform_and_varying_overloads() {
        let set = max_set();
        let refs: Vec<&Sig> = set.iter().collect();
        let uf = ArgInfo::new(Ty::FLOAT, Qual::Uniform);
        let vf = ArgInfo::new(Ty::FLOAT, Qual::Varying);
        assert!(matches!(
            resolve(&refs, &[uf.clone(), uf.clone()]),
            Resolution::Chosen(0, _)
        ));
        assert!(matches!(
            resolve(&refs, &[vf.clone(), uf.clone()]),
            Resolution::Chosen(1, _)
        ));
        // literals alone: the float overload (the generic one cannot tell a format)
        assert!(matches!(
            resolve(&refs, &[lit("1"), lit("2")]),
            Resolution::Chosen(0, _)
        ));
    }

    #[test]
    fn literal_next_to_fixed_picks_the_fixed_overload() {
        let set = max_set();
        let refs: Vec<&Sig> = set.iter().collect();
        let x = ArgInfo::new(fx(16, 8), Qual::Varying);
        match resolve(&refs, &[x, lit("0")]) {
            Resolution::Chosen(2, v) => {
                assert_eq!(v.ret_ty, fx(16, 8));
                assert_eq!(v.ret_qual, Qual::Varying);
                assert_eq!(v.ranks, vec![Rank::Exact, Rank::Exact]);
            }
            other => panic!("expected the generic max, got {other:?}"),
        }
    }

    #[test]
    fn ambiguity_lists_the_ties() {
        let u = Qual::Uniform;
        // f(fixed<8,0>, float) and f(float, fixed<8,0>) called with (fixed<8,0>, fixed<8,0>)
        let a = sig(vec![conc(fx(8, 0), u), conc(Ty::FLOAT, u)], Ty::VOID, u);
        let b = sig(vec![conc(Ty::FLOAT, u), conc(fx(8, 0), u)], Ty::VOID, u);
        let c = sig(vec![conc(Ty::FLOAT, u), conc(Ty::FLOAT, u)], Ty::VOID, u);
        let x = ArgInfo::new(fx(8, 0), u);
        assert_eq!(
            resolve(&[&a, &b, &c], &[x.clone(), x]),
            Resolution::Ambiguous(vec![0, 1])
        );
    }

    #[test]
    fn literals_alone_prefer_float() {
        let u = Qual::Uniform;
        let a = sig(vec![conc(Ty::FLOAT, u)], Ty::FLOAT, u);
        let b = sig(vec![conc(fx(16, 8), u)], fx(16, 8), u);
        assert!(matches!(
            resolve(&[&b, &a], &[lit("0.5")]),
            Resolution::Chosen(1, _)
        ));
        // a fixed argument still picks the fixed overload
        let x = ArgInfo::new(fx(16, 8), u);
        assert!(matches!(resolve(&[&b, &a], &[x]), Resolution::Chosen(0, _)));
    }

    #[test]
    fn no_viable_gives_reasons() {
        let u = Qual::Uniform;
        let a = sig(vec![conc(Ty::FLOAT, u)], Ty::VOID, u);
        let b = sig(
            vec![conc(Ty::array(Base::Float, vec![3]), Qual::Varying)],
            Ty::VOID,
            u,
        );
        let vf = ArgInfo::new(Ty::FLOAT, Qual::Varying);
        match resolve(&[&a, &b], &[vf]) {
            Resolution::NoViable(r) => {
                assert_eq!(r.len(), 2);
                assert!(r[0].1.contains("varying"), "{}", r[0].1);
                assert!(r[1].1.contains("float[3]"), "{}", r[1].1);
            }
            other => panic!("{other:?}"),
        }
        match resolve(&[&a], &[]) {
            Resolution::NoViable(r) => assert!(r[0].1.contains("takes 1 argument"), "{}", r[0].1),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn uniform_fixed_argument_prefers_the_uniform_overload() {
        // sqrt(uniform float) and sqrt(varying float) called with a uniform fixed
        // value: both convert fixed → float, only the varying one also converts
        // uniform → varying, so the uniform one wins (notes.md, "Overloading")
        let u = Qual::Uniform;
        let v = Qual::Varying;
        let su = sig(vec![conc(Ty::FLOAT, u)], Ty::FLOAT, u);
        let sv = sig(vec![conc(Ty::FLOAT, v)], Ty::FLOAT, v);
        let x = ArgInfo::new(fx(16, 8), u);
        assert!(matches!(
            resolve(&[&sv, &su], std::slice::from_ref(&x)),
            Resolution::Chosen(1, _)
        ));
        assert!(matches!(
            resolve(&[&su, &sv], std::slice::from_ref(&x)),
            Resolution::Chosen(0, _)
        ));
        // a varying fixed argument still takes the varying one
        let y = ArgInfo::new(fx(16, 8), v);
        assert!(matches!(
            resolve(&[&su, &sv], &[y]),
            Resolution::Chosen(1, _)
        ));
        // a genuine tie stays ambiguous
        let a = sig(vec![conc(fx(8, 0), u), conc(Ty::FLOAT, v)], Ty::VOID, u);
        let b = sig(vec![conc(Ty::FLOAT, v), conc(fx(8, 0), u)], Ty::VOID, u);
        assert_eq!(
            resolve(&[&a, &b], &[x.clone(), x]),
            Resolution::Ambiguous(vec![0, 1])
        );
    }

    #[test]
    fn ranking_order() {
        let u = Qual::Uniform;
        let v = Qual::Varying;
        let a = ArgInfo::new(fx(8, 0), u);
        assert_eq!(rank_arg(&a, &fx(8, 0), u), Ok(Rank::Exact));
        assert_eq!(rank_arg(&a, &fx(8, 0), v), Ok(Rank::ToVarying));
        assert_eq!(rank_arg(&a, &fx(9, 0), u), Ok(Rank::FormatChange));
        assert_eq!(rank_arg(&a, &Ty::FLOAT, v), Ok(Rank::FixedFloat));
        assert_eq!(rank_arg(&lit("0.5"), &fx(8, 8), u), Ok(Rank::Exact));
        assert_eq!(rank_arg(&lit("0.5"), &fx(8, 0), u), Ok(Rank::FormatChange));
        assert!(rank_arg(&ArgInfo::new(Ty::VOID, u), &Ty::FLOAT, u).is_err());
    }
}
