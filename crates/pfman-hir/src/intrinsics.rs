//! Built-ins the prelude cannot declare in pfman: those generic over fixed formats,
//! `printf`, and the light-loop functions. Their typing rules live here.

use crate::overload::{ParamTy, RetTy, Sig};
use crate::ty::{Base, Qual, Ty};

/// An intrinsic built-in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Intrinsic {
    FixedAbs,
    FixedSign,
    FixedFloor,
    FixedCeil,
    FixedMin,
    FixedMax,
    FixedClamp,
    Printf,
    Diffuse,
    Specular,
    Phong,
}

pub const ALL: &[Intrinsic] = &[
    Intrinsic::FixedAbs,
    Intrinsic::FixedSign,
    Intrinsic::FixedFloor,
    Intrinsic::FixedCeil,
    Intrinsic::FixedMin,
    Intrinsic::FixedMax,
    Intrinsic::FixedClamp,
    Intrinsic::Printf,
    Intrinsic::Diffuse,
    Intrinsic::Specular,
    Intrinsic::Phong,
];

fn vec3(qual: Qual) -> ParamTy {
    ParamTy::Concrete {
        ty: Ty::array(Base::Float, vec![3]),
        qual,
    }
}

impl Intrinsic {
    pub fn name(self) -> &'static str {
        match self {
            Intrinsic::FixedAbs => "abs",
            Intrinsic::FixedSign => "sign",
            Intrinsic::FixedFloor => "floor",
            Intrinsic::FixedCeil => "ceil",
            Intrinsic::FixedMin => "min",
            Intrinsic::FixedMax => "max",
            Intrinsic::FixedClamp => "clamp",
            Intrinsic::Printf => "printf",
            Intrinsic::Diffuse => "diffuse",
            Intrinsic::Specular => "specular",
            Intrinsic::Phong => "phong",
        }
    }

    /// The intrinsics named `name`.
    pub fn named(name: &str) -> impl Iterator<Item = Intrinsic> + '_ {
        ALL.iter().copied().filter(move |i| i.name() == name)
    }

    /// The light-loop functions: they join the surface's one pass over the lights.
    pub fn is_light_loop(self) -> bool {
        matches!(
            self,
            Intrinsic::Diffuse | Intrinsic::Specular | Intrinsic::Phong
        )
    }

    pub fn sig(self) -> Sig {
        let g = || ParamTy::GenericFixed { dims: vec![] };
        let generic = |n: usize| Sig {
            params: (0..n).map(|_| g()).collect(),
            variadic: false,
            required: n,
            ret: RetTy::GenericFixed { dims: vec![] },
        };
        let light = |params: Vec<ParamTy>| Sig {
            required: params.len(),
            params,
            variadic: false,
            ret: RetTy::Concrete {
                ty: Ty::array(Base::Float, vec![3]),
                qual: Qual::Varying,
            },
        };
        let vf = ParamTy::Concrete {
            ty: Ty::FLOAT,
            qual: Qual::Varying,
        };
        match self {
            Intrinsic::FixedAbs
            | Intrinsic::FixedSign
            | Intrinsic::FixedFloor
            | Intrinsic::FixedCeil => generic(1),
            Intrinsic::FixedMin | Intrinsic::FixedMax => generic(2),
            Intrinsic::FixedClamp => generic(3),
            Intrinsic::Printf => Sig {
                params: vec![ParamTy::StringLit],
                variadic: true,
                required: 1,
                ret: RetTy::Concrete {
                    ty: Ty::VOID,
                    qual: Qual::Uniform,
                },
            },
            Intrinsic::Diffuse => light(vec![vec3(Qual::Varying)]),
            Intrinsic::Specular | Intrinsic::Phong => {
                light(vec![vec3(Qual::Varying), vec3(Qual::Varying), vf])
            }
        }
    }

    /// The signature as hover shows it, in the generic notation.
    pub fn signature_text(self) -> String {
        let sig = self.sig();
        let params: Vec<String> = match self {
            Intrinsic::Printf => vec!["string format".into(), "...".into()],
            Intrinsic::Diffuse => vec!["varying float N[3]".into()],
            Intrinsic::Specular => vec![
                "varying float N[3]".into(),
                "varying float V[3]".into(),
                "varying float roughness".into(),
            ],
            Intrinsic::Phong => vec![
                "varying float N[3]".into(),
                "varying float V[3]".into(),
                "varying float size".into(),
            ],
            _ => ["x", "y", "z"]
                .iter()
                .take(sig.params.len())
                .map(|n| format!("fixed<s, e> {n}"))
                .collect(),
        };
        format!("{} {}({})", sig.ret, self.name(), params.join(", "))
    }

    pub fn doc(self) -> &'static str {
        match self {
            Intrinsic::FixedAbs => "The absolute value of `x`, in `x`'s own fixed format.",
            Intrinsic::FixedSign => "-1, 0 or 1: the sign of `x`, in `x`'s fixed format.",
            Intrinsic::FixedFloor => "`x` rounded down to an integer, in `x`'s fixed format.",
            Intrinsic::FixedCeil => "`x` rounded up to an integer, in `x`'s fixed format.",
            Intrinsic::FixedMin => {
                "The smaller of two fixed values, in the format that holds both (an exact match when the formats agree)."
            }
            Intrinsic::FixedMax => {
                "The larger of two fixed values, in the format that holds both (an exact match when the formats agree)."
            }
            Intrinsic::FixedClamp => {
                "`x` limited to [`y`, `z`], in the format that holds all three."
            }
            Intrinsic::Printf => {
                "Prints the values after the format string, C-style. The format must be a string literal."
            }
            Intrinsic::Diffuse => {
                "The Lambertian light arriving at the surface with normal `N`: the sum over the lights of Cl · max(0, N · normalize(L)). Joins the surface's one pass over the lights."
            }
            Intrinsic::Specular => {
                "The glossy highlight for normal `N`, view direction `V` and `roughness`, summed over the lights (RenderMan's specular). Joins the surface's one pass over the lights."
            }
            Intrinsic::Phong => {
                "The Phong highlight for normal `N`, view direction `V` and exponent `size`, summed over the lights. Joins the surface's one pass over the lights."
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::overload::{ArgInfo, Resolution, resolve};
    use crate::ty::FixedFmt;

    #[test]
    fn generic_max_deduces_the_union_format() {
        let a = FixedFmt {
            signed: false,
            size: 8,
            exp: 8,
        };
        let b = FixedFmt {
            signed: true,
            size: 8,
            exp: 4,
        };
        let sig = Intrinsic::FixedMax.sig();
        let args = [
            ArgInfo::new(Ty::fixed(a), Qual::Uniform),
            ArgInfo::new(Ty::fixed(b), Qual::Varying),
        ];
        match resolve(&[&sig], &args) {
            Resolution::Chosen(0, v) => {
                assert_eq!(v.ret_ty, Ty::fixed(a.union(b)));
                assert_eq!(v.ret_qual, Qual::Varying);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn printf_takes_a_string_then_anything() {
        let sig = Intrinsic::Printf.sig();
        let s = ArgInfo {
            is_string: true,
            ..ArgInfo::new(Ty::scalar(Base::String), Qual::Uniform)
        };
        let x = ArgInfo::new(Ty::FLOAT, Qual::Varying);
        assert!(matches!(
            resolve(&[&sig], &[s.clone(), x.clone(), x.clone()]),
            Resolution::Chosen(0, _)
        ));
        assert!(matches!(resolve(&[&sig], &[x]), Resolution::NoViable(_)));
    }

    #[test]
    fn hover_text_is_generic() {
        assert_eq!(
            Intrinsic::FixedMax.signature_text(),
            "fixed<s, e> max(fixed<s, e> x, fixed<s, e> y)"
        );
        assert!(Intrinsic::Diffuse.is_light_loop());
        assert!(!Intrinsic::FixedAbs.is_light_loop());
        assert_eq!(Intrinsic::named("max").count(), 1);
    }
}
