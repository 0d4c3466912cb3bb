//! The abstract interpreter of the automatic-`fixed` analysis (see the module
//! above): intervals with error bounds, over the lowered body.

use std::collections::BTreeMap;
use std::rc::Rc;

use super::{FnData, Instance, Source, auto_values};
use crate::consteval::ConstVal;
use crate::env::Callee;
use crate::hir::{BinOp, Expr, ExprId, IncDec, LightStmt, LocalId, Stmt, StmtId, UnaryOp};
use crate::item_tree::ItemLoc;
use crate::literal::parse_number;
use crate::ty::{Base, FixedFmt, Qual};

/// Most iterations a loop is unrolled (its condition decided) before the
/// analysis widens it.
const UNROLL_LIMIT: u32 = 4096;
/// Fixpoint rounds of a loop whose trip count is not known, before widening.
const WIDEN_ROUNDS: u32 = 8;
/// Deepest call nesting the analysis enters.
const CALL_DEPTH: usize = 32;

/// An abstract value: every element of the value lies in `[lo, hi]` (infinite
/// bounds: unbounded); the computed value is within `err` of the baseline's
/// (per element); `norm` bounds the Euclidean length of a vector; `why` says,
/// when the range is unbounded, which steps made it so (innermost first).
#[derive(Clone, Debug)]
pub struct AVal {
    pub lo: f64,
    pub hi: f64,
    pub err: f64,
    pub norm: Option<(f64, f64)>,
    pub why: Option<Rc<Vec<String>>>,
}

impl AVal {
    fn range(lo: f64, hi: f64) -> AVal {
        AVal {
            lo: lo.min(hi),
            hi: lo.max(hi),
            err: 0.0,
            norm: None,
            why: None,
        }
    }
    fn point(v: f64) -> AVal {
        AVal::range(v, v)
    }
    fn unbounded(why: String) -> AVal {
        AVal {
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
            err: 0.0,
            norm: None,
            why: Some(Rc::new(vec![why])),
        }
    }
    fn bounded(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }
    fn mag(&self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
    fn is_point(&self) -> bool {
        self.bounded() && self.lo == self.hi
    }
    fn with_err(mut self, e: f64) -> AVal {
        self.err = if e.is_nan() { f64::INFINITY } else { e };
        self
    }
    /// The chain of an unbounded operand, one step longer.
    fn chain(a: &AVal, b: Option<&AVal>, step: String) -> Option<Rc<Vec<String>>> {
        let from = if !a.bounded() || !a.err.is_finite() {
            a.why.clone()
        } else {
            b.and_then(|b| {
                if !b.bounded() || !b.err.is_finite() {
                    b.why.clone()
                } else {
                    None
                }
            })
        }?;
        let mut v = (*from).clone();
        if v.len() < 12 {
            v.push(step);
        }
        Some(Rc::new(v))
    }
    fn join(&self, o: &AVal) -> AVal {
        AVal {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
            err: self.err.max(o.err),
            norm: match (self.norm, o.norm) {
                (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
                _ => None,
            },
            why: self.why.clone().or_else(|| o.why.clone()),
        }
    }
    fn same(&self, o: &AVal) -> bool {
        self.lo == o.lo && self.hi == o.hi && self.err == o.err
    }
}

/// A problem the analysis found: an automatic value it cannot bound, or an
/// output error it cannot bound; `at` is the root's local or expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    pub code: &'static str,
    pub message: String,
    pub chain: Vec<String>,
    pub local: Option<LocalId>,
    pub expr: Option<ExprId>,
}

/// What the analysis learned about one automatic value of the root.
#[derive(Clone, Debug, PartialEq)]
pub struct ValueReport {
    pub local: LocalId,
    pub name: String,
    pub signed: bool,
    /// The hull of every value stored into it (the baseline's range).
    pub lo: f64,
    pub hi: f64,
    /// What set the range: the operations whose results were stored into it.
    pub sources: Vec<String>,
}

/// The result of one analysis run.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    pub values: Vec<ValueReport>,
    /// The bound on the outputs' distance from the baseline: the largest over
    /// `px_rc_ci` and `px_rc_oi` (0 when the root writes neither).
    pub output_error: f64,
    /// Comparisons, varying conditions and steps whose operands carry an error:
    /// places where a tiny error may flip a result (R-AUTO-7).
    pub discontinuities: u32,
    pub problems: Vec<Problem>,
}

struct Frame<'a> {
    f: FnData<'a>,
    vals: Vec<Option<AVal>>,
    ret: Option<AVal>,
    /// Automatic locals of this frame and the format each is rounded to.
    formats: BTreeMap<LocalId, FixedFmt>,
    auto: Vec<bool>,
    returned: bool,
    /// The values of the enclosing Einstein statement's indices are ranges.
    ein_scale: f64,
}

struct Interp<'a> {
    src: &'a dyn Source,
    inst: &'a Instance,
    frames: Vec<Frame<'a>>,
    /// Root-level hull of the values stored into each automatic local.
    stored: BTreeMap<LocalId, (f64, f64, Vec<String>)>,
    outputs: f64,
    disc: u32,
    problems: Vec<Problem>,
    in_light: Option<(AVal, AVal)>,
}

pub(super) fn run(
    src: &dyn Source,
    root: ItemLoc,
    inst: &Instance,
    formats: Option<&BTreeMap<LocalId, FixedFmt>>,
) -> Option<Analysis> {
    let f = src.function(root)?;
    f.body.root?;
    // with chosen formats the root's inference is concrete: the automatic
    // values are the ones given formats
    let autos = match formats {
        Some(fm) => fm
            .iter()
            .map(|(l, fmt)| super::AutoValue {
                local: *l,
                name: f.body.local(*l).map(|x| x.name.clone()).unwrap_or_default(),
                signed: fmt.signed,
                dims: f
                    .inf
                    .local_type(*l)
                    .map(|t| t.0.dims.clone())
                    .unwrap_or_default(),
            })
            .collect(),
        None => auto_values(f.body, f.inf),
    };
    let mut it = Interp {
        src,
        inst,
        frames: Vec::new(),
        stored: BTreeMap::new(),
        outputs: 0.0,
        disc: 0,
        problems: Vec::new(),
        in_light: None,
    };
    let n = f.body.locals.len();
    let mut auto = vec![false; n];
    for a in &autos {
        if let Some(x) = auto.get_mut(a.local.index()) {
            *x = true;
        }
    }
    // the root's parameters: instance values, the rendering context's ranges
    let mut vals: Vec<Option<AVal>> = vec![None; n];
    for (pi, &l) in f.body.params.iter().enumerate() {
        let Some(ps) = f.sig.params.get(pi) else {
            continue;
        };
        let local = f.body.local(l);
        let v = if ps.is_rc {
            rc_value(&ps.name, inst)
        } else if let Some(v) = inst.uniforms.get(&ps.name) {
            hull_of(v)
        } else if let Some(Some(d)) = f.defaults.get(pi) {
            const_aval(d).unwrap_or_else(|| {
                AVal::unbounded(format!("the default of `{}` is not a number", ps.name))
            })
        } else {
            let q = f.inf.local_type(l).map_or(ps.qual, |t| t.1);
            let unit = local.is_some_and(|x| x.ty.attrs.contains(&crate::hir::Attr::Unit));
            match f.inf.local_type(l).map(|t| t.0.base) {
                _ if unit => unit_vec(ps.ty.element_count()),
                Some(Base::Fixed(fm)) if !fm.is_auto() => fmt_aval(fm),
                _ => AVal::unbounded(format!(
                    "`{}` is a {} parameter with no default: a scene may bind any value",
                    ps.name,
                    if q == Qual::Varying {
                        "varying"
                    } else {
                        "uniform"
                    }
                )),
            }
        };
        vals[l.index()] = Some(v);
    }
    let formats = formats.cloned().unwrap_or_default();
    // a parameter that is automatic is rounded into its format on entry
    let mut entry = Vec::new();
    for a in &autos {
        if let Some(p) = f.body.local(a.local).and_then(|l| l.param)
            && let Some(Some(v)) = vals.get(a.local.index())
        {
            entry.push((a.local, p, v.clone()));
        }
    }
    it.frames.push(Frame {
        f,
        vals,
        ret: None,
        formats,
        auto,
        returned: false,
        ein_scale: 1.0,
    });
    for (l, _, v) in entry {
        it.store(l, v, "the value the instance binds".into(), None);
    }
    let body_root = it.frames[0].f.body.root?;
    it.stmt(body_root);
    // outputs at the end
    for (i, local) in it.frames[0].f.body.locals.iter().enumerate() {
        if local.param.is_some()
            && matches!(local.name.as_str(), "px_rc_ci" | "px_rc_oi")
            && let Some(Some(v)) = it.frames[0].vals.get(i)
        {
            it.outputs = it.outputs.max(v.err);
            if !v.err.is_finite() {
                it.problems.push(Problem {
                    code: super::E_UNBOUNDED_ERROR,
                    message: format!(
                        "the error the automatic formats add to `{}` cannot be bounded",
                        local.name
                    ),
                    chain: v.why.as_ref().map(|w| (**w).clone()).unwrap_or_default(),
                    local: None,
                    expr: None,
                });
            }
        }
    }
    let frame = &it.frames[0];
    let mut values = Vec::new();
    for a in &autos {
        let (lo, hi, sources) = it
            .stored
            .get(&a.local)
            .cloned()
            .unwrap_or((0.0, 0.0, vec![]));
        values.push(ValueReport {
            local: a.local,
            name: a.name.clone(),
            signed: a.signed,
            lo,
            hi,
            sources,
        });
    }
    let _ = frame;
    let mut problems = it.problems;
    // an unsigned automatic value must not take negative values
    for v in &values {
        if !v.signed && v.lo < 0.0 && v.lo.is_finite() {
            problems.push(Problem {
                code: super::E_UNBOUNDED,
                message: format!(
                    "the unsigned automatic value `{}` takes negative values (its range is [{}, {}])",
                    v.name,
                    fmt_num(v.lo),
                    fmt_num(v.hi)
                ),
                chain: v.sources.clone(),
                local: Some(v.local),
                expr: None,
            });
        }
    }
    if !it.outputs.is_finite()
        && !problems
            .iter()
            .any(|p| p.code != super::E_UNBOUNDED_ERROR || p.local.is_none())
    {
        problems.push(Problem {
            code: super::E_UNBOUNDED_ERROR,
            message: "the error the automatic formats add to the outputs cannot be bounded".into(),
            chain: Vec::new(),
            local: None,
            expr: None,
        });
    }
    problems.dedup_by(|a, b| a.local == b.local && a.code == b.code && a.local.is_some());
    Some(Analysis {
        values,
        output_error: it.outputs,
        discontinuities: it.disc,
        problems,
    })
}

pub(crate) fn fmt_num(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e9 {
        format!("{v}")
    } else {
        format!("{v:.6}")
    }
}

fn unit_vec(n: u64) -> AVal {
    let mut v = AVal::range(-1.0, 1.0);
    if n > 1 {
        v.norm = Some((1.0, 1.0));
    }
    v
}

/// The rendering context's known ranges (notes: `px_rc_n` unit, colors in
/// [0, 1], positions within the assumed box).
fn rc_value(name: &str, inst: &Instance) -> AVal {
    let b = inst.position_box;
    match name {
        "px_rc_n" => unit_vec(3),
        "px_rc_cs" | "px_rc_os" | "px_rc_ci" | "px_rc_oi" | "px_rc_s" | "px_rc_t" => {
            AVal::range(0.0, 1.0)
        }
        "px_rc_p" | "px_rc_i" => {
            let mut v = AVal::range(-b, b);
            v.norm = Some((0.0, b * 3f64.sqrt()));
            v
        }
        "px_rc_l" => {
            let mut v = AVal::range(-2.0 * b, 2.0 * b);
            v.norm = Some((0.0, 2.0 * b * 3f64.sqrt()));
            v
        }
        "px_rc_cl" => AVal::range(0.0, inst.light_color_max),
        other => AVal::unbounded(format!(
            "`{other}` is a rendering-context value with no known range"
        )),
    }
}

fn hull_of(v: &[f64]) -> AVal {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if v.is_empty() {
        AVal::point(0.0)
    } else {
        AVal::range(lo, hi)
    }
}

fn const_aval(v: &ConstVal) -> Option<AVal> {
    match v {
        ConstVal::Array(items) => {
            let mut it = items.iter().map(const_aval);
            let first = it.next()??;
            it.try_fold(first, |acc, x| Some(acc.join(&x?)))
        }
        other => Some(AVal::point(f64::from(other.as_f32()?))),
    }
}

fn fmt_aval(f: FixedFmt) -> AVal {
    let r = crate::range::format_range(f);
    AVal::range(r.lo, r.hi)
}

fn step_of(f: FixedFmt) -> f64 {
    2f64.powi(-f.exp)
}

fn times(a: &AVal, b: &AVal) -> AVal {
    let c = [a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi];
    let (lo, hi) = if a.bounded() && b.bounded() {
        (
            c.iter().copied().fold(f64::INFINITY, f64::min),
            c.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    } else if (a.is_point() && a.lo == 0.0) || (b.is_point() && b.lo == 0.0) {
        (0.0, 0.0)
    } else {
        (f64::NEG_INFINITY, f64::INFINITY)
    };
    let mut r = AVal::range(lo, hi);
    r.err = err_times(a, b);
    r.why = AVal::chain(a, Some(b), "multiplied".into());
    r
}

/// |ãb̃ − ab| ≤ |a|·e_b + |b|·e_a + e_a·e_b.
fn err_times(a: &AVal, b: &AVal) -> f64 {
    let t = |m: f64, e: f64| if e == 0.0 { 0.0 } else { m * e };
    let e = t(a.mag(), b.err) + t(b.mag(), a.err) + t(a.err, b.err);
    if e.is_nan() { f64::INFINITY } else { e }
}

fn plus(a: &AVal, b: &AVal, sub: bool) -> AVal {
    let (lo, hi) = if sub {
        (a.lo - b.hi, a.hi - b.lo)
    } else {
        (a.lo + b.lo, a.hi + b.hi)
    };
    let lo = if lo.is_nan() { f64::NEG_INFINITY } else { lo };
    let hi = if hi.is_nan() { f64::INFINITY } else { hi };
    let mut r = AVal::range(lo, hi).with_err(a.err + b.err);
    r.why = AVal::chain(a, Some(b), if sub { "subtracted" } else { "added" }.into());
    r
}

/// `n` times an interval (a sum of `n` such values), the origin kept.
fn scaled(a: &AVal, n: f64) -> AVal {
    let mut r = a.clone();
    r.lo = (a.lo * n).min(a.lo);
    r.hi = (a.hi * n).max(a.hi);
    r.err = a.err * n;
    r.norm = None;
    r
}

impl<'a> Interp<'a> {
    fn fr(&self) -> &Frame<'a> {
        self.frames.last().expect("a frame")
    }
    fn fr_mut(&mut self) -> &mut Frame<'a> {
        self.frames.last_mut().expect("a frame")
    }
    fn is_root(&self) -> bool {
        self.frames.len() == 1
    }

    fn name_of(&self, l: LocalId) -> String {
        self.fr()
            .f
            .body
            .local(l)
            .map_or_else(|| "?".into(), |x| x.name.clone())
    }

    fn fixed_of(&self, e: ExprId) -> Option<FixedFmt> {
        match self.fr().f.inf.expr_type(e).map(|t| t.0.base) {
            Some(Base::Fixed(f)) if !f.is_auto() => Some(f),
            _ => None,
        }
    }

    fn expr_dims(&self, e: ExprId) -> Vec<u32> {
        self.fr()
            .f
            .inf
            .expr_type(e)
            .map(|t| t.0.dims.clone())
            .unwrap_or_default()
    }

    /// Stores `v` into local `l` (the whole value, or an element when
    /// `partial`): an automatic local rounds it into its format.
    fn store(&mut self, l: LocalId, mut v: AVal, what: String, partial: Option<()>) {
        let is_auto = self.fr().auto.get(l.index()).copied().unwrap_or(false);
        if is_auto {
            if self.is_root() {
                let name = self.name_of(l);
                if !v.bounded() {
                    let chain = v.why.as_ref().map(|w| (**w).clone()).unwrap_or_default();
                    let local = Some(l);
                    if !self.problems.iter().any(|p| p.local == local) {
                        self.problems.push(Problem {
                            code: super::E_UNBOUNDED,
                            message: format!(
                                "the automatic value `{name}` has no bounded range, so no format can be chosen for it"
                            ),
                            chain,
                            local,
                            expr: None,
                        });
                    }
                }
                let e = self.stored.entry(l).or_insert((v.lo, v.hi, Vec::new()));
                e.0 = e.0.min(v.lo);
                e.1 = e.1.max(v.hi);
                if !e.2.contains(&what) && e.2.len() < 6 {
                    e.2.push(what);
                }
            }
            if let Some(f) = self.fr().formats.get(&l).copied() {
                v.err += step_of(f) / 2.0;
                // the rounded value may lie half a step outside the range
                if v.norm.is_some() {
                    v.norm = v.norm.map(|(a, b)| {
                        let d = step_of(f) / 2.0 * 8f64.sqrt();
                        ((a - d).max(0.0), b + d)
                    });
                }
            }
        } else if let Some(Base::Fixed(f)) = self
            .fr()
            .f
            .inf
            .local_type(l)
            .map(|t| t.0.base)
            .filter(|b| matches!(b, Base::Fixed(f) if !f.is_auto()))
        {
            // an explicit format saturates both runs alike: a flip of its
            // rounding is a discontinuity
            let r = crate::range::format_range(f);
            v.lo = v.lo.clamp(r.lo, r.hi);
            v.hi = v.hi.clamp(r.lo, r.hi);
            if v.err > 0.0 {
                self.disc += 1;
            }
        }
        let slot = &mut self.fr_mut().vals[l.index()];
        *slot = Some(match (partial, slot.take()) {
            (Some(()), Some(old)) => old.join(&v),
            _ => v,
        });
    }

    fn root_local(&self, e: ExprId) -> Option<(LocalId, bool)> {
        let body = self.fr().f.body;
        match body.expr(e) {
            Expr::Local(l) => Some((*l, false)),
            Expr::Index { base, .. } => self.root_local(*base).map(|(l, _)| (l, true)),
            Expr::Paren(b) => self.root_local(*b),
            _ => None,
        }
    }

    fn describe(&self, e: ExprId) -> String {
        let body = self.fr().f.body;
        crate::einstein::print_expr(body, e).unwrap_or_else(|| "this expression".into())
    }

    // ---------- statements ----------

    fn stmt(&mut self, s: StmtId) {
        if self.fr().returned {
            return;
        }
        let body = self.fr().f.body;
        match body.stmt(s).clone() {
            Stmt::Expr(e) => {
                self.ein_statement(e);
            }
            Stmt::Decl(decls) => {
                for (l, init) in decls {
                    let v = match init {
                        Some(i) => self.ein_statement(i),
                        None => AVal::point(0.0),
                    };
                    let what = match init {
                        Some(i) => format!("`{}`", self.describe(i)),
                        None => "zero (no initializer)".into(),
                    };
                    self.store(l, v, what, None);
                }
            }
            Stmt::Block(ss) => {
                for s in ss {
                    self.stmt(s);
                }
            }
            Stmt::If { cond, then, els } => {
                let c = self.expr(cond);
                if c.is_point() {
                    if c.lo != 0.0 {
                        self.stmt(then);
                    } else if let Some(e) = els {
                        self.stmt(e);
                    }
                    return;
                }
                if c.err > 0.0 {
                    self.disc += 1;
                }
                let before = self.fr().vals.clone();
                let ret0 = self.fr().returned;
                self.stmt(then);
                let after_then = std::mem::replace(&mut self.fr_mut().vals, before);
                let ret_then = std::mem::replace(&mut self.fr_mut().returned, ret0);
                if let Some(e) = els {
                    self.stmt(e);
                }
                let joined: Vec<Option<AVal>> = after_then
                    .iter()
                    .zip(self.fr().vals.iter())
                    .map(|(a, b)| match (a, b) {
                        (Some(a), Some(b)) => Some(a.join(b)),
                        (a, b) => a.clone().or_else(|| b.clone()),
                    })
                    .collect();
                self.fr_mut().vals = joined;
                let r = self.fr().returned && ret_then;
                self.fr_mut().returned = r;
            }
            Stmt::While { cond, body } => self.looping(None, Some(cond), None, body, false),
            Stmt::DoUntil { body, cond } => self.looping(None, Some(cond), None, body, true),
            Stmt::For {
                init,
                cond,
                step,
                body,
            } => self.looping(init, cond, step, body, false),
            Stmt::Break | Stmt::Continue => {}
            Stmt::Return(v) => {
                if let Some(v) = v {
                    let r = self.expr(v);
                    let joined = match self.fr().ret.clone() {
                        Some(old) => old.join(&r),
                        None => r,
                    };
                    self.fr_mut().ret = Some(joined);
                }
                self.fr_mut().returned = true;
            }
            Stmt::Light { kind, args, body } => {
                for a in &args {
                    self.expr(*a);
                }
                if kind == LightStmt::Illuminance {
                    // once per light: a constant trip count, unrolled
                    let n = self.inst.lights.max(1);
                    let saved = self.in_light.take();
                    self.in_light = Some((
                        rc_value("px_rc_l", self.inst),
                        rc_value("px_rc_cl", self.inst),
                    ));
                    for _ in 0..n {
                        self.stmt(body);
                    }
                    self.in_light = saved;
                } else {
                    self.stmt(body);
                }
            }
            Stmt::Typedef | Stmt::Empty => {}
        }
    }

    /// A loop: unrolled while its condition is decided (a point), else
    /// iterated to a fixpoint and widened.
    fn looping(
        &mut self,
        init: Option<StmtId>,
        cond: Option<ExprId>,
        step: Option<ExprId>,
        body: StmtId,
        body_first: bool,
    ) {
        if let Some(i) = init {
            self.stmt(i);
        }
        let mut n = 0;
        let mut first = body_first;
        loop {
            if !first {
                let c = cond.map(|c| self.expr(c)).unwrap_or(AVal::point(1.0));
                if !c.is_point() {
                    break;
                }
                if c.lo == 0.0 {
                    return;
                }
            }
            first = false;
            if self.loop_has_break(body) {
                break;
            }
            self.stmt(body);
            if let Some(s) = step {
                self.expr(s);
            }
            n += 1;
            if n >= UNROLL_LIMIT || self.fr().returned {
                break;
            }
        }
        if self.fr().returned {
            return;
        }
        // not decided: iterate, joining, until nothing changes; then widen
        for _ in 0..WIDEN_ROUNDS {
            let before = self.fr().vals.clone();
            if let Some(c) = cond {
                let cv = self.expr(c);
                if cv.err > 0.0 {
                    self.disc += 1;
                }
            }
            self.stmt(body);
            if let Some(s) = step {
                self.expr(s);
            }
            self.fr_mut().returned = false;
            let after = self.fr().vals.clone();
            let joined: Vec<Option<AVal>> = before
                .iter()
                .zip(after.iter())
                .map(|(a, b)| match (a, b) {
                    (Some(a), Some(b)) => Some(a.join(b)),
                    (a, b) => a.clone().or_else(|| b.clone()),
                })
                .collect();
            let stable = joined.iter().zip(before.iter()).all(|(j, b)| match (j, b) {
                (Some(j), Some(b)) => j.same(b),
                (None, None) => true,
                _ => false,
            });
            self.fr_mut().vals = joined;
            if stable {
                return;
            }
        }
        // widen what still changes
        let before = self.fr().vals.clone();
        self.stmt(body);
        let after = self.fr().vals.clone();
        let mut widened = Vec::new();
        for (i, (a, b)) in before.iter().zip(after.iter()).enumerate() {
            if let (Some(a), Some(b)) = (a, b)
                && !a.same(b)
            {
                widened.push(i);
            }
        }
        for i in widened {
            let name = self.name_of(LocalId(i as u32));
            let mut w = AVal::unbounded(format!(
                "`{name}` changes on every iteration of a loop whose trip count is not known, so the analysis widens it"
            ));
            w.err = f64::INFINITY;
            let l = LocalId(i as u32);
            self.fr_mut().vals[i] = None;
            self.store(l, w, "a loop that accumulates".into(), None);
        }
    }

    fn loop_has_break(&self, body: StmtId) -> bool {
        // a `break` or `continue` inside makes unrolling unsound here: widen
        fn walk(b: &crate::hir::Body, s: StmtId) -> bool {
            match b.stmt(s) {
                Stmt::Break | Stmt::Continue => true,
                Stmt::Block(ss) => ss.iter().any(|x| walk(b, *x)),
                Stmt::If { then, els, .. } => walk(b, *then) || els.is_some_and(|e| walk(b, e)),
                _ => false,
            }
        }
        walk(self.fr().f.body, body)
    }

    /// The value of a statement's root expression, with its Einstein sums
    /// counted: a summed index of extent `n` sums `n` terms.
    fn ein_statement(&mut self, e: ExprId) -> AVal {
        let n: f64 = self
            .fr()
            .f
            .inf
            .einstein_at(e)
            .map(|info| info.summed.iter().map(|(_, x)| f64::from(*x)).product())
            .unwrap_or(1.0);
        let old = self.fr().ein_scale;
        self.fr_mut().ein_scale = n;
        let v = self.expr(e);
        self.fr_mut().ein_scale = old;
        v
    }

    // ---------- expressions ----------

    fn expr(&mut self, e: ExprId) -> AVal {
        let body = self.fr().f.body;
        let v = match body.expr(e).clone() {
            Expr::Missing | Expr::String(_) | Expr::BadCall { .. } => {
                AVal::unbounded("an expression the analysis does not know".into())
            }
            Expr::Number(t) => {
                let x = parse_number(&t).map_or(0.0, |l| l.approx);
                let mut v = AVal::point(x);
                // a literal typed with a chosen format is rounded into it
                if let Some(f) = self.fixed_of(e) {
                    let s = step_of(f);
                    let r = (x / s).round_ties_even() * s;
                    v.err = (r - x).abs();
                }
                v
            }
            Expr::Global(n) => match self
                .fr()
                .f
                .env
                .const_value(&n)
                .as_ref()
                .and_then(const_aval)
            {
                Some(v) => v,
                None => AVal::unbounded(format!("`{n}` is not a constant the analysis knows")),
            },
            // an index takes the values 0 … extent − 1 (at most an array's size)
            Expr::Einstein(_) => AVal::range(0.0, crate::env::MAX_ARRAY_ELEMENTS as f64),
            Expr::Local(l) => self.read_local(l),
            Expr::Paren(i) => self.expr(i),
            Expr::Index { base, index } => {
                self.expr(index);
                let mut v = self.expr(base);
                v.norm = None;
                v
            }
            Expr::Unary { op, expr } => {
                let a = self.expr(expr);
                match op {
                    UnaryOp::Plus => a,
                    UnaryOp::Neg => {
                        let mut r = a.clone();
                        r.lo = -a.hi;
                        r.hi = -a.lo;
                        r
                    }
                    UnaryOp::Not => {
                        if a.err > 0.0 {
                            self.disc += 1;
                        }
                        if a.is_point() {
                            AVal::point(if a.lo == 0.0 { 1.0 } else { 0.0 })
                        } else {
                            AVal::range(0.0, 1.0)
                        }
                    }
                }
            }
            Expr::IncDec { op, prefix, expr } => {
                let a = self.expr(expr);
                let d = if op == IncDec::Inc { 1.0 } else { -1.0 };
                let r = plus(&a, &AVal::point(d), false);
                if let Some((l, partial)) = self.root_local(expr) {
                    self.store(
                        l,
                        r.clone(),
                        format!("`{}`", self.describe(e)),
                        partial.then_some(()),
                    );
                }
                if prefix { r } else { a }
            }
            Expr::Binary { op, lhs, rhs } => {
                let a = self.expr(lhs);
                let b = self.expr(rhs);
                self.binary(e, op, lhs, rhs, &a, &b)
            }
            Expr::Assign { op, lhs, rhs } => {
                let b = self.expr(rhs);
                let v = match op {
                    None => b,
                    Some(op) => {
                        let a = self.expr(lhs);
                        self.binary(e, op, lhs, rhs, &a, &b)
                    }
                };
                let scale = self.fr().ein_scale;
                let v = if scale > 1.0 { scaled(&v, scale) } else { v };
                if let Some((l, partial)) = self.root_local(lhs) {
                    let what = format!("`{}`", self.describe(e));
                    self.store(l, v.clone(), what, partial.then_some(()));
                }
                v
            }
            Expr::Comma { lhs, rhs } => {
                self.expr(lhs);
                self.expr(rhs)
            }
            Expr::Ternary { cond, then, els } => {
                let c = self.expr(cond);
                if c.is_point() {
                    let a = self.expr(then);
                    let b = self.expr(els);
                    if c.lo != 0.0 { a } else { b }
                } else {
                    if c.err > 0.0 {
                        self.disc += 1;
                    }
                    let a = self.expr(then);
                    let b = self.expr(els);
                    a.join(&b)
                }
            }
            Expr::InlineArray(items) => {
                let mut acc: Option<AVal> = None;
                let mut sq = 0.0;
                let mut sq_lo = 0.0;
                for i in items {
                    let v = self.expr(i);
                    sq += v.mag() * v.mag();
                    let m = if v.lo > 0.0 {
                        v.lo
                    } else if v.hi < 0.0 {
                        -v.hi
                    } else {
                        0.0
                    };
                    sq_lo += m * m;
                    acc = Some(match acc {
                        Some(a) => a.join(&v),
                        None => v,
                    });
                }
                let mut v = acc.unwrap_or_else(|| AVal::point(0.0));
                if v.bounded() {
                    v.norm = Some((f64::sqrt(sq_lo), f64::sqrt(sq)));
                }
                v
            }
            Expr::Cast { expr, .. } => {
                let mut v = self.expr(expr);
                if let Some(f) = self.fixed_of(e) {
                    let r = crate::range::format_range(f);
                    v.lo = v.lo.clamp(r.lo, r.hi);
                    v.hi = v.hi.clamp(r.lo, r.hi);
                }
                v
            }
            Expr::Call { callee, args, .. } => self.call(e, &callee, &args),
        };
        // a result in a chosen fixed format that rounds (quotients, built-ins,
        // products wider than 64 bits) is charged one step of it
        if let Some(f) = self.fixed_of(e)
            && self.result_rounds(e)
        {
            let mut v = v;
            v.err += step_of(f);
            return v;
        }
        v
    }

    fn result_rounds(&self, e: ExprId) -> bool {
        let body = self.fr().f.body;
        match body.expr(e) {
            Expr::Binary { op, .. } => {
                matches!(op, BinOp::Mul | BinOp::Div | BinOp::Rem | BinOp::Shr)
            }
            Expr::Call { .. } => true,
            Expr::Assign { op: Some(op), .. } => matches!(op, BinOp::Mul | BinOp::Div),
            _ => false,
        }
    }

    fn read_local(&mut self, l: LocalId) -> AVal {
        // inside illuminance, the light's direction and color
        let name = self.name_of(l);
        let is_param = self.fr().f.body.local(l).is_some_and(|x| x.param.is_some());
        if is_param
            && self.fr().f.sig.kind.is_some()
            && let Some((ll, cl)) = &self.in_light
        {
            match name.as_str() {
                "px_rc_l" => return ll.clone(),
                "px_rc_cl" => return cl.clone(),
                _ => {}
            }
        }
        match self.fr().vals.get(l.index()).cloned().flatten() {
            Some(v) => v,
            None => AVal::point(0.0),
        }
    }

    fn binary(
        &mut self,
        e: ExprId,
        op: BinOp,
        lhs: ExprId,
        rhs: ExprId,
        a: &AVal,
        b: &AVal,
    ) -> AVal {
        let ld = self.expr_dims(lhs);
        let rd = self.expr_dims(rhs);
        match op {
            BinOp::Add => plus(a, b, false),
            BinOp::Sub => plus(a, b, true),
            BinOp::Mul => {
                let p = times(a, b);
                if !ld.is_empty() && !rd.is_empty() {
                    // a contraction sums `n` products
                    let n = f64::from(ld.last().copied().unwrap_or(1));
                    let mut s = scaled(&p, n);
                    // two vectors of known length: |u·v| ≤ |u||v|
                    if let (Some(na), Some(nb)) = (a.norm, b.norm)
                        && ld.len() == 1
                        && rd.len() == 1
                    {
                        let m = na.1 * nb.1;
                        s.lo = s.lo.max(-m);
                        s.hi = s.hi.min(m);
                        let ea = a.err * n.sqrt();
                        let eb = b.err * n.sqrt();
                        s.err = s.err.min(na.1 * eb + nb.1 * ea + ea * eb);
                    }
                    s
                } else {
                    let mut p = p;
                    // a scalar times a vector of known length
                    if let Some(n) = a.norm.or(b.norm) {
                        let k = if a.norm.is_some() { b } else { a };
                        if ld.is_empty() != rd.is_empty() {
                            let m = k.mag();
                            let kl = if k.lo > 0.0 {
                                k.lo
                            } else if k.hi < 0.0 {
                                -k.hi
                            } else {
                                0.0
                            };
                            p.norm = Some((n.0 * kl, n.1 * m));
                        }
                    }
                    p
                }
            }
            BinOp::Div => {
                if !rd.is_empty() {
                    return AVal::unbounded("a division by a matrix".into());
                }
                if !b.bounded() || (b.lo <= 0.0 && b.hi >= 0.0) {
                    let mut r = AVal::unbounded(format!(
                        "`{}` divides by a value whose range [{}, {}] holds 0",
                        self.describe(e),
                        fmt_num(b.lo),
                        fmt_num(b.hi)
                    ));
                    r.err = if a.err > 0.0 || b.err > 0.0 {
                        f64::INFINITY
                    } else {
                        0.0
                    };
                    return r;
                }
                let inv = AVal::range(1.0 / b.hi, 1.0 / b.lo);
                let mut r = times(a, &inv);
                let bmin = b.lo.abs().min(b.hi.abs());
                r.err = if b.err >= bmin {
                    f64::INFINITY
                } else {
                    (a.err * b.mag() + a.mag() * b.err) / (bmin * (bmin - b.err))
                };
                if a.err == 0.0 && b.err == 0.0 {
                    r.err = 0.0;
                }
                r.why = AVal::chain(a, Some(b), "divided".into());
                r
            }
            BinOp::Rem => {
                if a.err > 0.0 || b.err > 0.0 {
                    self.disc += 1;
                }
                let m = b.mag();
                let mut r = AVal::range(if a.lo < 0.0 { -m } else { 0.0 }, m);
                r.err = a.err + b.err;
                r
            }
            op if op.is_comparison() || matches!(op, BinOp::And | BinOp::Or) => {
                if a.err > 0.0 || b.err > 0.0 {
                    self.disc += 1;
                }
                if a.is_point() && b.is_point() {
                    let (x, y) = (a.lo, b.lo);
                    let t = match op {
                        BinOp::Lt => x < y,
                        BinOp::Le => x <= y,
                        BinOp::Gt => x > y,
                        BinOp::Ge => x >= y,
                        BinOp::Eq => x == y,
                        BinOp::Ne => x != y,
                        BinOp::And => x != 0.0 && y != 0.0,
                        _ => x != 0.0 || y != 0.0,
                    };
                    AVal::point(if t { 1.0 } else { 0.0 })
                } else {
                    AVal::range(0.0, 1.0)
                }
            }
            BinOp::Caret if !ld.is_empty() => {
                // cross or wedge products: sums of two products
                let p = times(a, b);
                scaled(&p, 2.0)
            }
            _ => {
                // bit operations and shifts: the value's range is its format's
                match self.fixed_of(e) {
                    Some(f) => {
                        let mut v = fmt_aval(f);
                        v.err = if a.err > 0.0 || b.err > 0.0 {
                            f64::INFINITY
                        } else {
                            0.0
                        };
                        v
                    }
                    None => AVal::unbounded(format!(
                        "the bit operation `{}` on automatic values",
                        self.describe(e)
                    )),
                }
            }
        }
    }

    // ---------- calls ----------

    fn call(&mut self, e: ExprId, callee: &str, args: &[ExprId]) -> AVal {
        let info = self.fr().f.inf.calls.get(&e).cloned();
        let vals: Vec<AVal> = args.iter().map(|a| self.expr(*a)).collect();
        if let Some(info) = &info
            && let Callee::Fn(loc) = info.callee
            && self
                .src
                .function(loc)
                .is_some_and(|f| f.body.root.is_some() && f.sig.extern_abi.is_none())
            && !self.is_prelude(loc)
        {
            return self.call_user(loc, callee, &vals);
        }
        self.builtin(e, callee, args, &vals)
    }

    fn is_prelude(&self, loc: ItemLoc) -> bool {
        self.src
            .function(loc)
            .is_some_and(|f| f.sig.extern_abi.is_some())
    }

    fn call_user(&mut self, loc: ItemLoc, name: &str, vals: &[AVal]) -> AVal {
        if self.frames.len() >= CALL_DEPTH {
            let mut v = AVal::unbounded(format!("the calls of `{name}` nest too deep to analyze"));
            v.err = f64::INFINITY;
            return v;
        }
        let Some(f) = self.src.function(loc) else {
            return AVal::unbounded(format!("`{name}` has no body the analysis can read"));
        };
        let n = f.body.locals.len();
        let auto = vec![false; n];
        let mut frame_vals: Vec<Option<AVal>> = vec![None; n];
        for (pi, &l) in f.body.params.iter().enumerate() {
            let v = match vals.get(pi) {
                Some(v) => v.clone(),
                None => match f.defaults.get(pi) {
                    Some(Some(d)) => const_aval(d).unwrap_or_else(|| AVal::point(0.0)),
                    _ => AVal::unbounded(format!("`{name}`'s parameter {} has no value", pi + 1)),
                },
            };
            frame_vals[l.index()] = Some(v);
        }
        let root = f.body.root;
        self.frames.push(Frame {
            f,
            vals: frame_vals,
            ret: None,
            formats: BTreeMap::new(),
            auto,
            returned: false,
            ein_scale: 1.0,
        });
        if let Some(r) = root {
            self.stmt(r);
        }
        let fr = self.frames.pop().expect("pushed");
        let mut r = fr.ret.unwrap_or_else(|| AVal::point(0.0));
        if !r.bounded() {
            let mut w = r.why.as_ref().map(|w| (**w).clone()).unwrap_or_default();
            w.push(format!("returned by `{name}`"));
            r.why = Some(Rc::new(w));
        }
        r
    }

    fn builtin(&mut self, e: ExprId, callee: &str, args: &[ExprId], v: &[AVal]) -> AVal {
        let a = v.first().cloned().unwrap_or_else(|| AVal::point(0.0));
        let b = v.get(1).cloned().unwrap_or_else(|| AVal::point(0.0));
        let c = v.get(2).cloned().unwrap_or_else(|| AVal::point(0.0));
        let n_of = |s: &Self, i: usize| -> f64 {
            args.get(i)
                .map(|x| {
                    s.expr_dims(*x)
                        .iter()
                        .map(|d| f64::from(*d))
                        .product::<f64>()
                })
                .unwrap_or(1.0)
                .max(1.0)
        };
        let inst = self.inst;
        let lights = f64::from(inst.lights);
        let cmax = inst.light_color_max;
        let unknown = |why: String, err_in: f64| {
            let mut r = AVal::unbounded(why);
            r.err = if err_in > 0.0 { f64::INFINITY } else { 0.0 };
            r
        };
        let err_in = v.iter().map(|x| x.err).fold(0.0, f64::max);
        let r = match callee {
            "sin" | "cos" => {
                if a.is_point() {
                    let x = if callee == "sin" {
                        a.lo.sin()
                    } else {
                        a.lo.cos()
                    };
                    AVal::point(x)
                } else {
                    AVal::range(-1.0, 1.0).with_err(a.err)
                }
            }
            "abs" => {
                let lo = if a.lo <= 0.0 && a.hi >= 0.0 {
                    0.0
                } else {
                    a.lo.abs().min(a.hi.abs())
                };
                AVal::range(lo, a.mag()).with_err(a.err)
            }
            "sign" => {
                if a.err > 0.0 {
                    self.disc += 1;
                }
                AVal::range(-1.0, 1.0)
            }
            "floor" | "ceil" | "step" | "mod" => {
                if err_in > 0.0 {
                    self.disc += 1;
                }
                match callee {
                    "floor" => AVal::range(a.lo.floor(), a.hi.floor()),
                    "ceil" => AVal::range(a.lo.ceil(), a.hi.ceil()),
                    "step" => AVal::range(0.0, 1.0),
                    _ => AVal::range(if a.lo < 0.0 { -b.mag() } else { 0.0 }, b.mag())
                        .with_err(a.err),
                }
            }
            "min" | "max" => {
                let (lo, hi) = if callee == "min" {
                    (a.lo.min(b.lo), a.hi.min(b.hi))
                } else {
                    (a.lo.max(b.lo), a.hi.max(b.hi))
                };
                AVal::range(lo, hi).with_err(a.err.max(b.err))
            }
            "clamp" => {
                let lo = a.lo.max(b.lo).min(c.hi);
                let hi = a.hi.min(c.hi).max(b.lo);
                let mut r = AVal::range(lo.min(hi), hi.max(lo)).with_err(err_in);
                if !a.bounded() && b.bounded() && c.bounded() {
                    r = AVal::range(b.lo, c.hi).with_err(err_in);
                }
                r
            }
            "mix" => {
                // a + t (b − a)
                let one = AVal::point(1.0);
                let omt = plus(&one, &c, true);
                plus(&times(&a, &omt), &times(&b, &c), false)
            }
            "smoothstep" => {
                let w = (c.err).max(0.0);
                let span = b.lo - a.hi;
                let err = if w == 0.0 && a.err == 0.0 && b.err == 0.0 {
                    0.0
                } else if span > 0.0 && a.is_point() && b.is_point() {
                    1.5 / span * (w + a.err + b.err)
                } else {
                    f64::INFINITY
                };
                AVal::range(0.0, 1.0).with_err(err)
            }
            "sqrt" => {
                let lo = a.lo.max(0.0);
                let r = AVal::range(lo.sqrt(), a.hi.max(0.0).sqrt());
                let e = if a.err == 0.0 {
                    0.0
                } else {
                    let lin = a.err / (lo.sqrt() + (lo - a.err).max(0.0).sqrt());
                    if lin.is_finite() {
                        lin.min(a.err.sqrt())
                    } else {
                        a.err.sqrt()
                    }
                };
                r.with_err(e)
            }
            "exp" => {
                let r = AVal::range(a.lo.exp(), a.hi.exp());
                let e = if a.err == 0.0 {
                    0.0
                } else {
                    (a.hi + a.err).exp() * a.err
                };
                r.with_err(e)
            }
            "log" => {
                if a.lo - a.err <= 0.0 {
                    unknown(
                        format!(
                            "`{}` takes the log of a range that reaches 0",
                            self.describe(e)
                        ),
                        1.0,
                    )
                } else {
                    let e = if a.err == 0.0 {
                        0.0
                    } else {
                        a.err / (a.lo - a.err)
                    };
                    AVal::range(a.lo.ln(), a.hi.ln()).with_err(e)
                }
            }
            "pow" => {
                if !b.is_point() || b.err > 0.0 {
                    unknown(
                        format!(
                            "`{}` has an exponent that is not a known constant",
                            self.describe(e)
                        ),
                        err_in,
                    )
                } else {
                    let k = b.lo;
                    if a.lo < 0.0 && k != k.trunc() {
                        unknown(
                            format!(
                                "`{}` raises a range below 0 to a fractional power",
                                self.describe(e)
                            ),
                            err_in,
                        )
                    } else {
                        let m = a.mag() + a.err;
                        let hi = m.powf(k.max(0.0));
                        let lo = if a.lo >= 0.0 { a.lo.powf(k) } else { -hi };
                        let e = if a.err == 0.0 {
                            0.0
                        } else if k >= 1.0 {
                            k * m.powf(k - 1.0) * a.err
                        } else if k > 0.0 {
                            a.err.powf(k)
                        } else {
                            f64::INFINITY
                        };
                        AVal::range(lo.min(hi), hi.max(lo)).with_err(e)
                    }
                }
            }
            "radians" => AVal::range(a.lo.to_radians(), a.hi.to_radians())
                .with_err(a.err * std::f64::consts::PI / 180.0),
            "degrees" => AVal::range(a.lo.to_degrees(), a.hi.to_degrees())
                .with_err(a.err * 180.0 / std::f64::consts::PI),
            "length" => {
                let n = n_of(self, 0);
                let (lo, hi) = a.norm.unwrap_or((0.0, a.mag() * n.sqrt()));
                AVal::range(lo, hi).with_err(a.err * n.sqrt())
            }
            "normalize" => {
                let n = n_of(self, 0);
                let mut r = unit_vec(n as u64);
                if a.err > 0.0 {
                    match a.norm {
                        Some((lo, _)) if lo > 2.0 * a.err * n.sqrt() => {
                            // |u/|u| − w/|w|| ≤ 2|u − w| / |u|
                            r.err = 2.0 * a.err * n.sqrt() / lo;
                        }
                        _ => {
                            r.err = f64::INFINITY;
                            r.why = Some(Rc::new(vec![format!(
                                "`{}` normalizes a vector whose length may be near 0",
                                self.describe(e)
                            )]));
                        }
                    }
                }
                r
            }
            "faceforward" => {
                if err_in > 0.0 {
                    self.disc += 1;
                }
                let mut r = a.clone();
                r.lo = -a.mag();
                r.hi = a.mag();
                r
            }
            "ambient" => AVal::range(0.0, f64::from(inst.ambient_lights) * cmax),
            "diffuse" => {
                // Σ Cl · max(0, N·L̂): |Δ| ≤ Σ Cl · |ΔN| (L̂ unit)
                let nn = a.norm.map_or(3f64.sqrt() * a.mag(), |x| x.1);
                let dn = a.err * 3f64.sqrt();
                AVal::range(0.0, lights * cmax * (nn + dn)).with_err(lights * cmax * dn)
            }
            "specular" | "phong" => {
                // Σ Cl · max(0, N·H)^(1/roughness): Lipschitz in N with the
                // exponent; an error in V moves H without a bound near L = −V
                let k = if callee == "specular" {
                    if c.is_point() && c.lo > 0.0 {
                        1.0 / c.lo
                    } else {
                        f64::INFINITY
                    }
                } else if c.is_point() {
                    c.lo
                } else {
                    f64::INFINITY
                };
                let nn = a.norm.map_or(3f64.sqrt() * a.mag(), |x| x.1);
                let top = lights * cmax * nn.max(1.0).powf(k.max(1.0));
                let mut r = AVal::range(0.0, if top.is_finite() { top } else { f64::INFINITY });
                let dn = a.err * 3f64.sqrt();
                r.err = if b.err > 0.0 || c.err > 0.0 {
                    f64::INFINITY
                } else if dn == 0.0 {
                    0.0
                } else {
                    lights * cmax * k.max(1.0) * dn * nn.max(1.0).powf((k - 1.0).max(0.0))
                };
                if !r.bounded() {
                    r.why = Some(Rc::new(vec![format!(
                        "`{}` has a roughness that is not a known constant",
                        self.describe(e)
                    )]));
                }
                if b.err > 0.0 {
                    r.why = Some(Rc::new(vec![format!(
                        "`{}`: an error in its view direction has no bound where the light is opposite the view",
                        self.describe(e)
                    )]));
                }
                r
            }
            "noise" => {
                AVal::range(0.0, 1.0).with_err(if err_in > 0.0 { f64::INFINITY } else { 0.0 })
            }
            "printf" => AVal::point(0.0),
            _ if v.iter().all(|x| x.is_point()) && err_in == 0.0 => {
                // a uniform host computation of known values: its result is not
                // known to the analysis, but carries no error
                AVal::unbounded(format!(
                    "the result of `{callee}`, which the analysis does not model"
                ))
            }
            _ => unknown(
                format!("the result of `{callee}`, which the analysis does not model"),
                err_in,
            ),
        };
        let mut r = r;
        if r.why.is_none() && (!r.bounded() || !r.err.is_finite()) {
            r.why = v.iter().find_map(|x| x.why.clone());
        }
        if r.why.is_some() && (!r.bounded() || !r.err.is_finite()) {
            let mut w = r.why.as_ref().map(|w| (**w).clone()).unwrap_or_default();
            let s = format!("`{}`", self.describe(e));
            if !w.last().is_some_and(|l| l.contains(&s)) && w.len() < 12 {
                w.push(s);
            }
            r.why = Some(Rc::new(w));
        }
        r
    }
}
