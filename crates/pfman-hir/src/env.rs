//! A file's resolved top-level environment: typedefs as types, constants with
//! their values, and every function a call in the file can reach (its own items,
//! the prelude, the intrinsics) with resolved signatures.

use std::collections::BTreeMap;

use crate::consteval::{self, ConstError, ConstVal};
use crate::hir::{Attr, BaseRef, CExpr, ShadingKind, TypeRef};
use crate::intrinsics::Intrinsic;
use crate::item_tree::ItemLoc;
use crate::overload::{ParamTy, RetTy, Sig};
use crate::shared::Shared;
use crate::ty::{FixedFmt, FixedFmtError, Qual, Ty};

/// Why a written type is not a type.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum TyError {
    UnknownType(String),
    BareFixed,
    BadFormat(String),
    FormatNotConst(String),
    BadDim(String),
    SignOnFloat,
    /// An array type with more than [`MAX_ARRAY_ELEMENTS`] elements (how many it
    /// would have, saturated).
    TooLarge(u128),
}

/// The most elements an array type may have, whatever its dimensions (a uniform
/// array lives on the host, which folds it element by element; a varying one
/// must also fit the machine's pixel memory, E0601). Larger sizes are E0115,
/// found when the type is resolved, so nothing allocates for them.
pub const MAX_ARRAY_ELEMENTS: u64 = 65_536;

/// E0115 if `dims` make an array of more than [`MAX_ARRAY_ELEMENTS`] elements.
pub fn check_array_size(dims: &[u32]) -> Result<(), TyError> {
    let n = dims
        .iter()
        .fold(1u128, |n, &d| n.saturating_mul(u128::from(d)));
    if n > u128::from(MAX_ARRAY_ELEMENTS) {
        return Err(TyError::TooLarge(n));
    }
    Ok(())
}

impl TyError {
    pub fn code(&self) -> &'static str {
        match self {
            TyError::UnknownType(_) => "E0105",
            TyError::BareFixed => "E0112",
            TyError::BadFormat(_) => "E0110",
            TyError::FormatNotConst(_) => "E0111",
            TyError::BadDim(_) => "E0113",
            TyError::SignOnFloat => "E0114",
            TyError::TooLarge(_) => "E0115",
        }
    }
    pub fn message(&self) -> String {
        match self {
            TyError::UnknownType(n) => format!("unknown type `{n}`"),
            TyError::BareFixed => "a bare `fixed` (an automatic format) is not allowed here: typedefs, top-level constants and casts need an explicit format".into(),
            TyError::BadFormat(why) => format!("invalid fixed format: {why}"),
            TyError::FormatNotConst(why) => {
                format!("a fixed format's size and exponent must be constant integers: {why}")
            }
            TyError::BadDim(why) => format!("invalid array dimension: {why}"),
            TyError::SignOnFloat => "`signed` and `unsigned` apply only to fixed types".into(),
            TyError::TooLarge(n) => format!(
                "this array would have {n} elements; an array has at most {MAX_ARRAY_ELEMENTS}"
            ),
        }
    }
    pub fn help(&self) -> &'static str {
        match self {
            TyError::UnknownType(_) => {
                "declare it with `typedef` in this file, before its use (typedefs are per file), or use float / fixed<size, exponent>"
            }
            TyError::BareFixed => {
                "write the format, for example fixed<16, 8> (16 bits, 8 of them after the binary point); a bare `fixed` may type locals and the parameters and results of functions"
            }
            TyError::BadFormat(_) => {
                "the size is at least 1 bit; storage (size plus the sign bit) is at most 64"
            }
            TyError::FormatNotConst(_) => "write integer literals or top-level uniform constants",
            TyError::BadDim(_) => "array sizes are positive constant integers",
            TyError::SignOnFloat => "remove the qualifier, or make the type fixed<size, exponent>",
            TyError::TooLarge(_) => {
                "make the array smaller, or split the data into several arrays (a varying array must also fit the pixel memory)"
            }
        }
    }
}

/// Looks up top-level constant values by name.
pub type ConstLookup<'a> = &'a dyn Fn(&str) -> Option<ConstVal>;

fn const_int(e: &CExpr, consts: ConstLookup<'_>) -> Result<i64, String> {
    match consteval::eval(e, consts) {
        Ok(v) => v
            .as_integer()
            .ok_or_else(|| format!("{v} is not an integer (or does not fit 64 bits)")),
        Err(ConstError::Missing) => Err("it is missing".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// Evaluates array dimensions, outermost first.
pub fn eval_dims(dims: &[CExpr], consts: ConstLookup<'_>) -> Result<Vec<u32>, TyError> {
    dims.iter()
        .map(|d| {
            let n = const_int(d, consts).map_err(TyError::BadDim)?;
            if n < 1 {
                return Err(TyError::BadDim(format!("{n} is not a positive size")));
            }
            u32::try_from(n).map_err(|_| TyError::BadDim(format!("{n} is too large")))
        })
        .collect()
}

/// Resolves a written type with the dimensions written after the declared name
/// (`name_dims`, outer) to a [`Ty`].
pub fn lower_type(
    tr: &TypeRef,
    name_dims: &[CExpr],
    typedefs: &dyn Fn(&str) -> Option<Result<Ty, ()>>,
    consts: ConstLookup<'_>,
) -> Result<Ty, TyError> {
    lower_type_with(tr, name_dims, typedefs, consts, false)
}

/// [`lower_type`], with a bare `fixed` lowered to the automatic format
/// ([`FixedFmt::auto`]) when `auto` is set (locals, parameters and results:
/// R-AUTO-1), E0112 otherwise.
pub fn lower_type_with(
    tr: &TypeRef,
    name_dims: &[CExpr],
    typedefs: &dyn Fn(&str) -> Option<Result<Ty, ()>>,
    consts: ConstLookup<'_>,
    auto: bool,
) -> Result<Ty, TyError> {
    let base_ty = match &tr.base {
        BaseRef::Void | BaseRef::Shading(_) => Ty::VOID,
        BaseRef::Float => Ty::FLOAT,
        BaseRef::Missing => Ty::ERROR,
        BaseRef::BareFixed if auto => Ty::fixed(FixedFmt::auto(tr.signed.unwrap_or(true))),
        BaseRef::BareFixed => return Err(TyError::BareFixed),
        BaseRef::Fixed { size, exp } => {
            let s = const_int(size, consts).map_err(TyError::FormatNotConst)?;
            let e = const_int(exp, consts).map_err(TyError::FormatNotConst)?;
            let f = FixedFmt::new(tr.signed.unwrap_or(true), s, e)
                .map_err(|e: FixedFmtError| TyError::BadFormat(e.to_string()))?;
            Ty::fixed(f)
        }
        BaseRef::Named(n) => match typedefs(n) {
            Some(Ok(t)) => t,
            Some(Err(())) => Ty::ERROR,
            None => return Err(TyError::UnknownType(n.clone())),
        },
    };
    if tr.signed.is_some() && !matches!(tr.base, BaseRef::Fixed { .. } | BaseRef::BareFixed) {
        return Err(TyError::SignOnFloat);
    }
    let mut dims = eval_dims(name_dims, consts)?;
    dims.extend(eval_dims(&tr.dims, consts)?);
    dims.extend(base_ty.dims.iter().copied());
    check_array_size(&dims)?;
    Ok(Ty::array(base_ty.base, dims))
}

/// The name of a rendering-context parameter (`px_rc_*`) and the functions it may
/// appear in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RcParam {
    pub name: &'static str,
    pub dims: &'static [u32],
    pub surface: bool,
    pub light: bool,
    /// Bound in `image` functions (the imager stage): `px_rc_p` is the pixel's
    /// raster position, `px_rc_ci` / `px_rc_oi` its filtered color and coverage.
    pub image: bool,
}

/// The rendering-context parameters of docs/language.md's table (R-SH-2).
pub const RC_PARAMS: &[RcParam] = &[
    RcParam {
        name: "px_rc_p",
        dims: &[3],
        surface: true,
        light: true,
        image: true,
    },
    RcParam {
        name: "px_rc_n",
        dims: &[3],
        surface: true,
        light: false,
        image: false,
    },
    RcParam {
        name: "px_rc_i",
        dims: &[3],
        surface: true,
        light: false,
        image: false,
    },
    RcParam {
        name: "px_rc_s",
        dims: &[],
        surface: true,
        light: false,
        image: false,
    },
    RcParam {
        name: "px_rc_t",
        dims: &[],
        surface: true,
        light: false,
        image: false,
    },
    RcParam {
        name: "px_rc_cs",
        dims: &[3],
        surface: true,
        light: false,
        image: false,
    },
    RcParam {
        name: "px_rc_os",
        dims: &[3],
        surface: true,
        light: false,
        image: false,
    },
    RcParam {
        name: "px_rc_l",
        dims: &[3],
        surface: true,
        light: true,
        image: false,
    },
    RcParam {
        name: "px_rc_cl",
        dims: &[3],
        surface: true,
        light: true,
        image: false,
    },
    RcParam {
        name: "px_rc_ci",
        dims: &[3],
        surface: true,
        light: false,
        image: true,
    },
    RcParam {
        name: "px_rc_oi",
        dims: &[3],
        surface: true,
        light: false,
        image: true,
    },
];

pub fn rc_param(name: &str) -> Option<&'static RcParam> {
    RC_PARAMS.iter().find(|r| r.name == name)
}

/// A resolved parameter.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ParamSig {
    pub name: String,
    pub ty: Ty,
    pub qual: Qual,
    /// A `px_rc_*` parameter of a shading function (bound by the pipeline).
    pub is_rc: bool,
    pub has_default: bool,
    pub attrs: Vec<Attr>,
}

/// A resolved function signature.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FnSig {
    pub loc: ItemLoc,
    pub name: String,
    pub ret_ty: Ty,
    pub ret_qual: Qual,
    pub kind: Option<ShadingKind>,
    pub params: Vec<ParamSig>,
    pub extern_abi: Option<String>,
    pub has_body: bool,
    pub doc: String,
}

impl FnSig {
    /// The signature calls see: shading functions' `px_rc_*` parameters are bound by
    /// the pipeline, not passed.
    pub fn call_sig(&self) -> Sig {
        let params: Vec<&ParamSig> = self.params.iter().filter(|p| !p.is_rc).collect();
        let required = params
            .iter()
            .position(|p| p.has_default)
            .unwrap_or(params.len());
        Sig {
            params: params
                .iter()
                .map(|p| ParamTy::Concrete {
                    ty: p.ty.clone(),
                    qual: p.qual,
                })
                .collect(),
            variadic: false,
            required,
            ret: RetTy::Concrete {
                ty: self.ret_ty.clone(),
                qual: self.ret_qual,
            },
        }
    }

    /// `varying float f(uniform float x)`, for messages and hover.
    pub fn display(&self) -> String {
        let ret = match self.kind {
            Some(k) => k.as_str().to_string(),
            None => format!("{} {}", self.ret_qual, self.ret_ty),
        };
        let params: Vec<String> = self
            .params
            .iter()
            .map(|p| format!("{} {} {}", p.qual, p.ty, p.name))
            .collect();
        let ext = match &self.extern_abi {
            Some(a) => format!("extern \"{a}\" "),
            None => String::new(),
        };
        format!("{ext}{ret} {}({})", self.name, params.join(", "))
    }

    /// The parameter types and qualifiers that tell overloads apart.
    pub fn param_key(&self) -> Vec<(Ty, Qual)> {
        self.params.iter().map(|p| (p.ty.clone(), p.qual)).collect()
    }
}

/// What a call resolved to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Callee {
    Fn(ItemLoc),
    Intrinsic(Intrinsic),
}

/// A candidate of an overload set.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Candidate {
    pub callee: Callee,
    pub sig: Sig,
    pub display: String,
    pub kind: Option<ShadingKind>,
}

/// A top-level constant.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ConstInfo {
    pub loc: ItemLoc,
    pub ty: Ty,
    pub value: Option<ConstVal>,
}

/// The resolved environment of one file. Its maps are [`Shared`]: a clone costs
/// four reference counts.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct FileEnv {
    /// `Err(())`: the typedef's own type is wrong (reported at the typedef).
    pub typedefs: Shared<BTreeMap<String, Result<Ty, ()>>>,
    pub consts: Shared<BTreeMap<String, ConstInfo>>,
    pub functions: Shared<BTreeMap<String, Vec<Candidate>>>,
    /// The signatures of this file's own functions, by item index.
    pub sigs: Shared<BTreeMap<u32, FnSig>>,
    /// The prelude's file (its candidates get no labels in user files).
    pub prelude_file: Option<crate::db::SourceFile>,
}

impl FileEnv {
    pub fn typedef(&self, name: &str) -> Option<Result<Ty, ()>> {
        self.typedefs.get(name).cloned()
    }
    pub fn const_value(&self, name: &str) -> Option<ConstVal> {
        self.consts.get(name).and_then(|c| c.value.clone())
    }
    pub fn lower(&self, tr: &TypeRef, name_dims: &[CExpr]) -> Result<Ty, TyError> {
        lower_type(tr, name_dims, &|n| self.typedef(n), &|n| {
            self.const_value(n)
        })
    }

    /// [`FileEnv::lower`] where a bare `fixed` is allowed (a local, a
    /// parameter or a result): it lowers to the automatic format.
    pub fn lower_auto(&self, tr: &TypeRef, name_dims: &[CExpr]) -> Result<Ty, TyError> {
        lower_type_with(
            tr,
            name_dims,
            &|n| self.typedef(n),
            &|n| self.const_value(n),
            true,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ty::Base;

    fn num(s: &str) -> CExpr {
        CExpr::Number(s.into())
    }

    #[test]
    fn dims_after_the_name_are_outer() {
        // float[3] a[2] is float[2][3]
        let tr = TypeRef {
            base: BaseRef::Float,
            dims: vec![num("3")],
            ..TypeRef::default()
        };
        let env = FileEnv::default();
        assert_eq!(
            env.lower(&tr, &[num("2")]),
            Ok(Ty::array(Base::Float, vec![2, 3]))
        );
        // a typedef'd float[3] with [2] after the name
        let mut env = FileEnv::default();
        env.typedefs
            .insert("Point".into(), Ok(Ty::array(Base::Float, vec![3])));
        let tr = TypeRef {
            base: BaseRef::Named("Point".into()),
            ..TypeRef::default()
        };
        assert_eq!(
            env.lower(&tr, &[num("2")]),
            Ok(Ty::array(Base::Float, vec![2, 3]))
        );
    }

    #[test]
    fn type_errors() {
        let env = FileEnv::default();
        let fixed = |s: &str, e: &str, signed: Option<bool>| TypeRef {
            signed,
            base: BaseRef::Fixed {
                size: num(s),
                exp: num(e),
            },
            ..TypeRef::default()
        };
        assert!(matches!(
            env.lower(&fixed("64", "0", None), &[]),
            Err(TyError::BadFormat(_))
        ));
        assert!(env.lower(&fixed("64", "0", Some(false)), &[]).is_ok());
        assert!(matches!(
            env.lower(&fixed("1.5", "0", None), &[]),
            Err(TyError::FormatNotConst(_))
        ));
        let bare = TypeRef {
            base: BaseRef::BareFixed,
            ..TypeRef::default()
        };
        assert_eq!(env.lower(&bare, &[]), Err(TyError::BareFixed));
        let zero = TypeRef {
            base: BaseRef::Float,
            dims: vec![num("0")],
            ..TypeRef::default()
        };
        assert!(matches!(env.lower(&zero, &[]), Err(TyError::BadDim(_))));
        let named = TypeRef {
            base: BaseRef::Named("Color".into()),
            ..TypeRef::default()
        };
        assert_eq!(
            env.lower(&named, &[]),
            Err(TyError::UnknownType("Color".into()))
        );
        let signed_float = TypeRef {
            signed: Some(true),
            base: BaseRef::Float,
            ..TypeRef::default()
        };
        assert_eq!(env.lower(&signed_float, &[]), Err(TyError::SignOnFloat));
    }
}
