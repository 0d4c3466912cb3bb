//! Automatic `fixed` (docs/language.md, R-AUTO-*): the range and error analysis of
//! a shading function's bare-`fixed` values for one shader instance, with no
//! machine knowledge. Choosing the formats at least cost needs the preset's cost
//! table and lives in `pfman-codegen`; this module answers, for an assignment of
//! formats to the automatic values (or none: the exact, real-valued baseline),
//! the range of every value and a sound bound on how far the surface's outputs
//! (`px_rc_ci`, `px_rc_oi`) move from the baseline.
//!
//! The analysis is an abstract interpreter over the lowered body ([`interp`]):
//! each value is an interval (one for all elements of an array) with an error
//! bound (how far the computed value may lie from the baseline's), and for
//! vectors a bound on their Euclidean length. Uniform values of the instance are
//! points, so uniform control flow is decided and constant-trip loops are
//! unrolled; a varying `if` runs both branches and joins them; a loop whose
//! trip count is not known is iterated to a fixpoint and widened when it does not
//! settle. Errors propagate to first order with the ranges, plus the
//! second-order remainder (R-AUTO-7).
//!
//! Entry points: [`auto_values`] (which locals are automatic), [`analyze`] over a
//! [`Source`] of bodies (the salsa query [`auto_ranges`] for the editor and the
//! incrementality test; `pfman-codegen` calls [`analyze`] on its unit).

pub mod interp;

use std::collections::BTreeMap;

use crate::consteval::ConstVal;
use crate::env::{FileEnv, FnSig};
use crate::hir::{Body, LocalId};
use crate::infer::InferenceResult;
use crate::item_tree::ItemLoc;
use crate::ty::{Base, FixedFmt};
use crate::{Db, SourceFile};

pub use interp::{Analysis, ValueReport};

/// The range is unbounded: a bare `fixed` whose values cannot be bounded.
pub const E_UNBOUNDED: &str = "E0510";
/// The error bound at an output is unbounded (an automatic value's error meets
/// an unbounded range, or a division or square root near 0).
pub const E_UNBOUNDED_ERROR: &str = "E0511";

/// Scene-less assumption (R-AUTO-9): every coordinate of a surface position
/// (eye space) lies within ±`POSITION_BOX`.
pub const POSITION_BOX: f64 = 1000.0;
/// Scene-less assumption (R-AUTO-9): each light's color at a surface, per
/// channel, lies in [0, `LIGHT_COLOR_MAX`].
pub const LIGHT_COLOR_MAX: f64 = 1.0;
/// Scene-less assumption (R-AUTO-9): the number of non-ambient lights that reach
/// a surface, and of ambient lights.
pub const DEFAULT_LIGHTS: u32 = 2;

/// What the analysis knows about the instance: uniform parameter values (by
/// name, elements flattened; defaults fill the rest), how many lights reach the
/// surface, the bound on their colors, and whether a scene gave these (else the
/// scene-less assumptions stand, and the tools say so).
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    pub uniforms: BTreeMap<String, Vec<f64>>,
    pub lights: u32,
    pub ambient_lights: u32,
    pub light_color_max: f64,
    pub position_box: f64,
    pub from_scene: bool,
}

impl Default for Instance {
    fn default() -> Instance {
        Instance {
            uniforms: BTreeMap::new(),
            lights: DEFAULT_LIGHTS,
            ambient_lights: DEFAULT_LIGHTS,
            light_color_max: LIGHT_COLOR_MAX,
            position_box: POSITION_BOX,
            from_scene: false,
        }
    }
}

impl Instance {
    /// The assumptions the analysis made, in words (for hover and
    /// `--explain-formats`).
    pub fn assumptions(&self) -> Vec<String> {
        let mut v = Vec::new();
        if !self.from_scene {
            v.push("no scene: parameter defaults stand for the instance".to_string());
        }
        v.push(format!(
            "{} light(s) and {} ambient light(s), each light color per channel in [0, {}]",
            self.lights, self.ambient_lights, self.light_color_max
        ));
        v.push(format!(
            "positions (px_rc_p, px_rc_i, px_rc_l) within ±{} per coordinate; colors and opacities in [0, 1]",
            self.position_box
        ));
        v
    }
}

/// One function the analysis may enter: its body, inference, file environment,
/// signature and folded parameter defaults.
pub struct FnData<'a> {
    pub body: &'a Body,
    pub inf: &'a InferenceResult,
    pub env: &'a FileEnv,
    pub sig: &'a FnSig,
    pub defaults: Vec<Option<ConstVal>>,
}

/// Where the analysis finds the functions a body calls.
pub trait Source {
    fn function(&self, loc: ItemLoc) -> Option<FnData<'_>>;
}

/// An automatic value of a body: a local or parameter typed with a bare `fixed`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AutoValue {
    pub local: LocalId,
    pub name: String,
    pub signed: bool,
    pub dims: Vec<u32>,
}

/// The automatic values of a body (locals whose inferred type has the automatic
/// format).
pub fn auto_values(body: &Body, inf: &InferenceResult) -> Vec<AutoValue> {
    let mut out = Vec::new();
    for (i, (ty, _)) in inf.local_types.iter().enumerate() {
        if let Base::Fixed(f) = ty.base
            && f.is_auto()
        {
            out.push(AutoValue {
                local: LocalId(i as u32),
                name: body
                    .local(LocalId(i as u32))
                    .map(|l| l.name.clone())
                    .unwrap_or_default(),
                signed: f.signed,
                dims: ty.dims.clone(),
            });
        }
    }
    out
}

/// Analyzes function `root` for `instance`: with `formats` (a format per
/// automatic local of the root), the error bound at the outputs; with none, the
/// baseline's ranges. See [`Analysis`].
pub fn analyze(
    src: &dyn Source,
    root: ItemLoc,
    instance: &Instance,
    formats: Option<&BTreeMap<LocalId, FixedFmt>>,
) -> Option<Analysis> {
    interp::run(src, root, instance, formats)
}

/// The integer bits and signedness a value with range `[lo, hi]` needs so that a
/// format with `frac` fraction bits holds it (with room for its own error):
/// `(signed, size, exp)`, or `None` when no format of at most 64 bits does.
pub fn format_for(lo: f64, hi: f64, signed: bool, frac: i32) -> Option<FixedFmt> {
    let step = 2f64.powi(-frac);
    let m = lo.abs().max(hi.abs()) * (1.0 + 1e-9) + step;
    if !m.is_finite() {
        return None;
    }
    // smallest `int` with 2^int > m
    let mut int = m.log2().floor() as i64 + 1;
    while 2f64.powi(int as i32 - 1) > m && int > -1000 {
        int -= 1;
    }
    let size = int + i64::from(frac);
    FixedFmt::new(signed, size.max(1), i64::from(frac)).ok()
}

struct DbSource<'a> {
    db: &'a dyn Db,
}

impl Source for DbSource<'_> {
    fn function(&self, loc: ItemLoc) -> Option<FnData<'_>> {
        let sig = crate::queries::fn_sig(self.db, loc.file, loc.index)?;
        let env = crate::queries::file_env(self.db, loc.file);
        let defaults = crate::queries::param_defaults(self.db, loc.file, loc.index);
        Some(FnData {
            body: crate::queries::body(self.db, loc.file, loc.index),
            inf: crate::queries::infer(self.db, loc.file, loc.index),
            env,
            sig,
            defaults,
        })
    }
}

/// The baseline ranges of the automatic values of function `index` of `file`
/// with its parameter defaults and the scene-less assumptions (the editor's
/// view): `(name, lo, hi)` per automatic value, or the analysis' error
/// message. A salsa query: it reads only the bodies and inference of what the
/// function reaches, so an edit elsewhere leaves it cached.
#[salsa::tracked(returns(ref))]
pub fn auto_ranges(
    db: &dyn Db,
    file: SourceFile,
    index: u32,
) -> Result<Vec<(String, u64, u64)>, String> {
    let src = DbSource { db };
    let root = ItemLoc { file, index };
    let a = analyze(&src, root, &Instance::default(), None)
        .ok_or_else(|| "not a function with a body".to_string())?;
    if let Some(d) = a.problems.first() {
        return Err(d.message.clone());
    }
    Ok(a.values
        .iter()
        .map(|v| (v.name.clone(), v.lo.to_bits(), v.hi.to_bits()))
        .collect())
}

/// The automatic-`fixed` errors of shading function `index` of `file` with its
/// defaults and the scene-less assumptions (what `pfman check` and the editor
/// report): E0510 for a value whose range cannot be bounded (naming the chain
/// that left it unbounded), E0511 when the outputs' error cannot be bounded.
/// Ordinary functions are analyzed where a shading function calls them.
#[salsa::tracked(returns(ref))]
pub fn auto_diagnostics(db: &dyn Db, file: SourceFile, index: u32) -> Vec<crate::diag::BodyDiag> {
    use crate::diag::{Anchor, BodyDiag};
    let Some(sig) = crate::queries::fn_sig(db, file, index) else {
        return Vec::new();
    };
    let inf = crate::queries::infer(db, file, index);
    let body = crate::queries::body(db, file, index);
    if sig.kind.is_none()
        || auto_values(body, inf).is_empty()
        || inf
            .diagnostics
            .iter()
            .any(|d| d.severity == pfman_diag::Severity::Error)
    {
        return Vec::new();
    }
    let src = DbSource { db };
    let root = ItemLoc { file, index };
    let Some(mut a) = analyze(&src, root, &Instance::default(), None) else {
        return Vec::new();
    };
    if a.problems.is_empty() {
        // a probe: every value at 24 fraction bits; an unbounded error there
        // is unbounded at every choice
        let formats: BTreeMap<LocalId, FixedFmt> = a
            .values
            .iter()
            .filter_map(|v| Some((v.local, format_for(v.lo, v.hi, v.signed, 24)?)))
            .collect();
        if let Some(p) = probe(db, file, index, &formats) {
            a = p;
        }
    }
    problem_diags(&a.problems)
        .into_iter()
        .map(|(p, at)| {
            let at = at.unwrap_or(Anchor::FnName);
            let mut d = BodyDiag::error(p.code, at, p.message.clone());
            d.label = "its range is unbounded".into();
            if p.code == E_UNBOUNDED_ERROR {
                d.label = "the error at this shader's outputs has no bound".into();
            }
            for (i, step) in p.chain.iter().enumerate() {
                d.notes.push(format!(
                    "{} {step}",
                    if i == 0 { "because" } else { "then" }
                ));
            }
            d.notes.push(
                "no scene: the parameter defaults and the scene-less assumptions stand for the instance (docs/language.md, R-AUTO-9)"
                    .into(),
            );
            d.help(
                "clamp the value (clamp(x, lo, hi)) so its range is bounded, or give it an explicit format such as fixed<16, 8>",
            )
        })
        .collect()
}

/// Each problem with the anchor it points at.
pub fn problem_diags(
    problems: &[interp::Problem],
) -> Vec<(&interp::Problem, Option<crate::diag::Anchor>)> {
    problems
        .iter()
        .map(|p| {
            let at = p
                .local
                .map(crate::diag::Anchor::LocalName)
                .or(p.expr.map(crate::diag::Anchor::Expr));
            (p, at)
        })
        .collect()
}

/// The analysis of function `index` of `file` with `formats` for its automatic
/// values: its inference is re-run with them (so intermediate formats derive
/// from them), the callees' is the cached one.
pub fn probe(
    db: &dyn Db,
    file: SourceFile,
    index: u32,
    formats: &BTreeMap<LocalId, FixedFmt>,
) -> Option<Analysis> {
    let root = ItemLoc { file, index };
    let sig = crate::queries::fn_sig(db, file, index)?;
    let env = crate::queries::file_env(db, file);
    let body = crate::queries::body(db, file, index);
    let inf = crate::infer::infer_body_with(body, env, sig, formats);
    let src = Substituted {
        inner: DbSource { db },
        root,
        inf: &inf,
    };
    analyze(&src, root, &Instance::default(), Some(formats))
}

/// A source whose root function uses another inference (chosen formats).
pub struct Substituted<'a, S: Source> {
    pub inner: S,
    pub root: ItemLoc,
    pub inf: &'a InferenceResult,
}

impl<S: Source> Source for Substituted<'_, S> {
    fn function(&self, loc: ItemLoc) -> Option<FnData<'_>> {
        let mut f = self.inner.function(loc)?;
        if loc == self.root {
            f.inf = self.inf;
        }
        Some(f)
    }
}
