//! Body inference: types, uniform/varying (with the reasons), overload choice per
//! call, and the statement rules that need them. Works on the position-free
//! [`Body`]; diagnostics come out anchored ([`BodyDiag`]).
//!
//! Uniform/varying inference for locals written without a qualifier is a fixpoint:
//! every such local starts uniform and becomes varying when a varying value is
//! stored into it or a store happens under varying control flow. Varying control
//! flow is: inside a varying `if` (or a light statement's body); after a `break`,
//! `continue` or `return` taken under varying control, to the end of the construct it
//! leaves; and the whole body of a loop a varying `break` or `return` leaves (its
//! later iterations run with those pixels disabled). The passes repeat until nothing
//! changes; a last pass reports.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use crate::consteval::{ConstVal, InverseError, fold_inverse};
use crate::diag::{Anchor, BodyDiag};
use crate::einstein::EinsteinInfo;
use crate::env::{Callee, FileEnv, FnSig, TyError, rc_param};
use crate::hir::{
    BinOp, Body, Expr, ExprId, IncDec, LightStmt, LocalId, ShadingKind, Stmt, StmtId, UnaryOp,
};
use crate::intrinsics::Intrinsic;
use crate::literal::{Dyadic, LitValue, parse_number, rounded_fixed};
use crate::overload::{ArgInfo, Resolution, resolve};
use crate::ty::{ArithOp, Base, FixedFmt, Qual, Ty, arith_base, contraction_dims};

/// The chosen overload of one call.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct CallInfo {
    pub callee: Callee,
    /// The signature as shown to users.
    pub display: String,
    /// The call happens under varying control flow.
    pub varying_control: bool,
}

/// Facts the whole-program checks need (call graph, light passes, recursion),
/// so they never re-run inference.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct BodyFacts {
    /// Calls of user (or prelude) functions.
    pub calls: Vec<CallFact>,
    /// `illuminance` statements of this body.
    pub illuminance: Vec<StmtId>,
    /// Calls of `diffuse`, `specular`, `phong`.
    pub light_loop_calls: Vec<ExprId>,
    /// A parameter, local or the result that is varying, if any: (what, where).
    pub varying_value: Option<(String, Anchor)>,
}

/// One call of a user (or prelude) function.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct CallFact {
    pub callee: crate::item_tree::ItemLoc,
    pub expr: ExprId,
    /// Under varying control flow.
    pub varying_control: bool,
    /// Inside a loop or an `illuminance` body.
    pub repeated: bool,
}

/// Everything inference learns about one body.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct InferenceResult {
    pub expr_types: Vec<(Ty, Qual)>,
    pub local_types: Vec<(Ty, Qual)>,
    /// Whether the local's qualifier was inferred (written without one).
    pub local_inferred: Vec<bool>,
    pub calls: BTreeMap<ExprId, CallInfo>,
    pub diagnostics: Vec<BodyDiag>,
    pub facts: BodyFacts,
    /// What each linear-algebra operator computes (contraction, inverse, cross,
    /// wedge, xor), by the operator's expression (a `Binary`, or an `Assign` for
    /// `^=`, `/=`, `*=`).
    pub ops: BTreeMap<ExprId, OpInfo>,
    /// The Einstein analysis of each statement that uses `$n` indices, by the
    /// statement's root expression (an assignment's `Assign`, a declaration's
    /// initializer, or the expression of an expression statement).
    pub einstein: BTreeMap<ExprId, EinsteinInfo>,
}

/// What a linear-algebra operator computes.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum OpInfo {
    /// `a * b` between arrays: the last index of `a` contracted with the first of
    /// `b`, summing `n` products.
    Contraction { n: u32, result: Ty },
    /// `s / m` with `s` a scalar: `s` times the inverse of the square matrix `m`
    /// (`1 / m` is the inverse). `folded`: the inverse of a constant `m`,
    /// computed at compile time (f64 Gauss-Jordan with partial pivoting, rounded
    /// to binary32), row by row.
    Inverse { of: Ty, folded: Option<ConstVal> },
    /// `b / m` with `b` an array: `b * (1 / m)`, a contraction with the inverse.
    DivideByMatrix {
        of: Ty,
        result: Ty,
        folded: Option<ConstVal>,
    },
    /// `u ^ v` of two 3-vectors.
    Cross { result: Ty },
    /// `u ^ v` of two n-vectors (n ≠ 3): `u⊗v − v⊗u`, an n×n antisymmetric matrix.
    Wedge { n: u32, result: Ty },
    /// `a ^ b` of two fixed values of one format.
    Xor { result: Ty },
}

impl OpInfo {
    /// What the operator computes, for hover: `contraction over 3 → float[3]`.
    pub fn describe(&self) -> String {
        match self {
            OpInfo::Contraction { n, result } => format!("contraction over {n} → {result}"),
            OpInfo::Inverse { of, folded } => {
                let f = if folded.is_some() {
                    " (folded at compile time)"
                } else {
                    ""
                };
                format!("inverse of {of}{f}")
            }
            OpInfo::DivideByMatrix { of, result, folded } => {
                let f = if folded.is_some() {
                    " (inverse folded at compile time)"
                } else {
                    ""
                };
                format!("contraction with the inverse of {of} → {result}{f}")
            }
            OpInfo::Cross { result } => format!("cross product → {result}"),
            OpInfo::Wedge { n, result } => format!("wedge product of {n}-vectors → {result}"),
            OpInfo::Xor { result } => format!("bitwise xor → {result}"),
        }
    }
}

impl InferenceResult {
    pub fn expr_type(&self, e: ExprId) -> Option<&(Ty, Qual)> {
        self.expr_types.get(e.index())
    }
    pub fn local_type(&self, l: LocalId) -> Option<&(Ty, Qual)> {
        self.local_types.get(l.index())
    }
    /// What the operator expression `e` computes, if it is a linear-algebra one.
    pub fn op_info(&self, e: ExprId) -> Option<&OpInfo> {
        self.ops.get(&e)
    }
    /// The Einstein analysis of the statement whose root expression is `root`
    /// (see [`InferenceResult::einstein`]): free and summed indices with their
    /// extents, and which calls run once.
    pub fn einstein_at(&self, root: ExprId) -> Option<&EinsteinInfo> {
        self.einstein.get(&root)
    }
}

/// Why something is varying.
#[derive(Clone, Debug, PartialEq)]
enum Why {
    Local(LocalId),
    Call(ExprId, String),
    Ctl(Box<Ctl>),
}

/// A piece of varying control flow.
#[derive(Clone, Debug, PartialEq)]
struct Ctl {
    at: Anchor,
    what: &'static str,
    from: Option<Why>,
}

#[derive(Clone, Debug, PartialEq)]
enum Origin {
    Written,
    Rc,
    Store { value: ExprId, from: Option<Why> },
    Control { value: ExprId, ctl: Ctl },
}

struct LoopCtx {
    id: StmtId,
    /// A varying `continue`/`break` earlier in this iteration.
    taint: Option<Ctl>,
}

struct Infer<'a> {
    body: &'a Body,
    env: &'a FileEnv,
    sig: &'a FnSig,
    emit: bool,
    expr_ty: Vec<(Ty, Qual)>,
    local_ty: Vec<Ty>,
    local_q: Vec<Qual>,
    /// The written qualifier (params: written or the uniform default).
    written: Vec<Option<Qual>>,
    origin: Vec<Option<Origin>>,
    /// Loops whose body a varying `break`/`return` leaves: persistent across passes.
    loop_exit: HashMap<StmtId, Ctl>,
    changed: bool,
    cf: Vec<Ctl>,
    loops: Vec<LoopCtx>,
    fn_taint: Option<Ctl>,
    illuminance_depth: u32,
    /// Depth of `illuminate` / `solar` bodies.
    lit_depth: u32,
    read: Vec<bool>,
    stored: Vec<bool>,
    calls: BTreeMap<ExprId, CallInfo>,
    /// Arguments passed to fixed-format parameters: stores for range analysis.
    arg_stores: Vec<(ExprId, Ty)>,
    facts: BodyFacts,
    diags: Vec<BodyDiag>,
    ops: BTreeMap<ExprId, OpInfo>,
}

/// Infers `body`, the body of the function with signature `sig`, in file `env`.
pub fn infer_body(body: &Body, env: &FileEnv, sig: &FnSig) -> InferenceResult {
    let n = body.locals.len();
    let mut inf = Infer {
        body,
        env,
        sig,
        emit: false,
        expr_ty: Vec::new(),
        local_ty: vec![Ty::ERROR; n],
        local_q: vec![Qual::Uniform; n],
        written: vec![None; n],
        origin: vec![None; n],
        loop_exit: HashMap::new(),
        changed: false,
        cf: Vec::new(),
        loops: Vec::new(),
        fn_taint: None,
        illuminance_depth: 0,
        lit_depth: 0,
        read: vec![false; n],
        stored: vec![false; n],
        calls: BTreeMap::new(),
        arg_stores: Vec::new(),
        facts: BodyFacts::default(),
        diags: Vec::new(),
        ops: BTreeMap::new(),
    };
    // parameters and written qualifiers are fixed before the passes
    for (i, local) in body.locals.iter().enumerate() {
        let is_rc = local.param.is_some() && sig.kind.is_some() && rc_param(&local.name).is_some();
        let q = if is_rc {
            Some(Qual::Varying)
        } else if local.param.is_some() {
            Some(local.ty.qual.unwrap_or(Qual::Uniform))
        } else {
            local.ty.qual
        };
        inf.written[i] = q;
        if let Some(q) = q {
            inf.local_q[i] = q;
            if q == Qual::Varying {
                inf.origin[i] = Some(if is_rc { Origin::Rc } else { Origin::Written });
            }
        }
    }
    let mut passes = 0;
    loop {
        inf.reset();
        inf.run();
        passes += 1;
        if !inf.changed || passes > body.locals.len() + body.stmts.len() + 2 {
            break;
        }
    }
    inf.reset();
    inf.emit = true;
    inf.run();
    inf.finish()
}

impl<'a> Infer<'a> {
    fn reset(&mut self) {
        self.changed = false;
        self.expr_ty = vec![(Ty::ERROR, Qual::Uniform); self.body.exprs.len()];
        self.cf.clear();
        self.loops.clear();
        self.fn_taint = None;
        self.illuminance_depth = 0;
        self.lit_depth = 0;
        self.read = vec![false; self.body.locals.len()];
        self.stored = vec![false; self.body.locals.len()];
        self.calls.clear();
        self.facts = BodyFacts::default();
        self.diags.clear();
        self.ops.clear();
    }

    fn diag(&mut self, d: BodyDiag) {
        if self.emit {
            self.diags.push(d);
        }
    }

    fn local_name(&self, l: LocalId) -> String {
        self.body
            .local(l)
            .map_or_else(|| "?".to_string(), |x| x.name.clone())
    }

    fn run(&mut self) {
        // parameter and local types
        for (i, local) in self.body.locals.iter().enumerate() {
            let lid = LocalId(i as u32);
            let ty = match self.env.lower(&local.ty, &local.name_dims) {
                Ok(t) => t,
                Err(e) => {
                    // parameters' types are reported with the signature
                    if local.param.is_none() {
                        self.type_error(Anchor::LocalType(lid), &e);
                    }
                    Ty::ERROR
                }
            };
            let ty = if ty.base == Base::Void {
                let what = if local.param.is_some() {
                    "parameter"
                } else {
                    "variable"
                };
                self.diag(
                    BodyDiag::error("E0128", Anchor::LocalType(lid), format!("the {what} `{}` cannot be void", local.name))
                        .label("void has no values")
                        .help("void (and the shading kinds) are return types only: give it a value type such as float"),
                );
                Ty::ERROR
            } else {
                ty
            };
            self.local_ty[i] = ty;
        }
        if let Some(root) = self.body.root {
            self.stmt(root);
        }
    }

    fn type_error(&mut self, at: Anchor, e: &TyError) {
        self.diag(BodyDiag::error(e.code(), at, e.message()).help(e.help()));
    }

    fn finish(mut self) -> InferenceResult {
        let body = self.body;
        // a parameter or local named like a typedef of the file
        for (i, local) in body.locals.iter().enumerate() {
            if self.env.typedefs.contains_key(&local.name) {
                let what = if local.param.is_some() {
                    "parameter"
                } else {
                    "variable"
                };
                self.diags.push(
                    BodyDiag::error("E0103", Anchor::LocalName(LocalId(i as u32)), format!("the {what} `{}` has the name of a typedef", local.name))
                        .label("named like a type")
                        .help("no variable, parameter or function may share a name with a typedef of its file (even one declared later): rename it"),
                );
            }
        }
        // warnings that need the whole body
        if body.root.is_some() {
            for (i, local) in body.locals.iter().enumerate() {
                // no unused warnings for names whose type was already an error
                if local.name.starts_with('_') || self.local_ty.get(i).is_some_and(Ty::is_error) {
                    continue;
                }
                let lid = LocalId(i as u32);
                if local.param.is_some() {
                    if !self.read[i] && !self.stored[i] {
                        self.diags.push(
                            BodyDiag::warning(
                                "W0403",
                                Anchor::LocalName(lid),
                                format!("unused parameter `{}`", local.name),
                            )
                            .label("never used in the body")
                            .help("remove the parameter, or name it with a leading `_` to keep it"),
                        );
                    }
                } else if !self.read[i] {
                    let msg = if self.stored[i] {
                        format!("`{}` is assigned but never read", local.name)
                    } else {
                        format!("unused variable `{}`", local.name)
                    };
                    self.diags.push(
                        BodyDiag::warning("W0402", Anchor::LocalName(lid), msg)
                            .help("remove it, or name it with a leading `_` to keep it"),
                    );
                }
            }
            if let Some(root) = body.root
                && self.sig.kind.is_none()
                && !self.sig.ret_ty.is_void()
                && !self.sig.ret_ty.is_error()
                && completes(body, root)
            {
                self.diags.push(
                    BodyDiag::warning(
                        "W0401",
                        Anchor::FnName,
                        format!(
                            "`{}` can reach the end of its body without returning a value",
                            self.sig.name
                        ),
                    )
                    .label(format!("declared to return {}", self.sig.ret_ty))
                    .help("return a value on every path (the result is undefined otherwise)"),
                );
            }
        }
        // facts: a varying parameter, local or result
        if self.sig.ret_qual == Qual::Varying && !self.sig.ret_ty.is_void() {
            self.facts.varying_value = Some(("its result is varying".into(), Anchor::FnRet));
        } else {
            for (i, q) in self.local_q.iter().enumerate() {
                if *q == Qual::Varying {
                    let name = self.local_name(LocalId(i as u32));
                    let what = match body.locals.get(i).and_then(|l| l.param) {
                        Some(_) => format!("its parameter `{name}` is varying"),
                        None => format!("its local `{name}` is varying"),
                    };
                    self.facts.varying_value = Some((what, Anchor::LocalName(LocalId(i as u32))));
                    break;
                }
            }
        }
        // an extern function with a body is uniform throughout
        if self.sig.extern_abi.is_some()
            && body.root.is_some()
            && let Some((what, at)) = self.facts.varying_value.clone()
        {
            self.diags.push(
                BodyDiag::error("E0206", at, format!("the extern function `{}` must be uniform throughout, but {what}", self.sig.name))
                    .label("varying here")
                    .help("C and C++ callers run on the host: keep every value of an extern function uniform, or drop `extern`"),
            );
        }
        let local_types: Vec<(Ty, Qual)> = self
            .local_ty
            .iter()
            .cloned()
            .zip(self.local_q.iter().copied())
            .collect();
        let einstein = self.statement_rules(&local_types);
        InferenceResult {
            expr_types: self.expr_ty,
            local_types,
            local_inferred: self.written.iter().map(Option::is_none).collect(),
            calls: self.calls,
            diagnostics: self.diags,
            facts: self.facts,
            ops: self.ops,
            einstein,
        }
    }

    /// The statement roots of the body: (target of the assignment, value, root).
    fn statement_roots(&self) -> Vec<(Option<ExprId>, ExprId, ExprId)> {
        let body = self.body;
        let mut out = Vec::new();
        let mut push = |e: ExprId| match body.expr(e) {
            Expr::Assign { lhs, rhs, .. } => out.push((Some(*lhs), *rhs, e)),
            _ => out.push((None, e, e)),
        };
        for st in &body.stmts {
            match st {
                Stmt::Expr(e) | Stmt::Return(Some(e)) => push(*e),
                Stmt::Decl(decls) => decls.iter().filter_map(|(_, i)| *i).for_each(&mut push),
                Stmt::If { cond, .. } | Stmt::While { cond, .. } | Stmt::DoUntil { cond, .. } => {
                    push(*cond)
                }
                Stmt::For { cond, step, .. } => {
                    cond.iter().chain(step.iter()).copied().for_each(&mut push)
                }
                Stmt::Light { args, .. } => args.iter().copied().for_each(&mut push),
                _ => {}
            }
        }
        out
    }

    /// The per-statement rules that need the final types: Einstein summation
    /// (E0502–E0507), the color-product lint (W0501), fixed-point store ranges
    /// (W0502). Returns the Einstein analyses.
    fn statement_rules(&mut self, local_types: &[(Ty, Qual)]) -> BTreeMap<ExprId, EinsteinInfo> {
        let body = self.body;
        let mut out = BTreeMap::new();
        let roots = self.statement_roots();
        for &(lhs, rhs, root) in &roots {
            if let Some((info, diags)) = crate::einstein::analyze(body, &self.expr_ty, lhs, rhs) {
                self.diags.extend(diags);
                for &c in &info.per_index_calls {
                    if let Expr::Call { callee, .. } = body.expr(c)
                        && self.facts.light_loop_calls.contains(&c)
                    {
                        self.diags.push(
                            BodyDiag::error("E0507", Anchor::Expr(c), format!("`{callee}` would run once per value of an Einstein index: a light-loop function runs once per surface"))
                                .label("its arguments use an Einstein index")
                                .help(format!("call `{callee}` on whole arrays and index its result: `{callee}(Nf)[$1]` runs one light pass")),
                        );
                    }
                    for f in &mut self.facts.calls {
                        if f.expr == c {
                            f.repeated = true;
                        }
                    }
                }
                out.insert(root, info);
            }
        }
        // the color-product lint
        for &(lhs, rhs, root) in &roots {
            let mut muls = Vec::new();
            find_color_dots(self, rhs, &mut muls);
            for (m, what) in muls {
                let fix = self.color_fix(lhs, rhs, root);
                let help = match &fix {
                    Some(text) => format!("for the componentwise product write Einstein notation: `{text};`"),
                    None => "for the componentwise product of colors write Einstein notation: `c[$1] = a[$1] * b[$1];`".to_string(),
                };
                let mut d = BodyDiag::warning(
                    "W0501",
                    Anchor::Expr(m),
                    format!("`*` between two arrays is a dot product, and {what} is a color"),
                )
                .label("contracts the colors' channels into one number")
                .help(help);
                if let Some(text) = fix {
                    d = d.fix(Anchor::Expr(root), text);
                }
                self.diags.push(d);
            }
        }
        // fixed-point stores that can overflow
        let consts = |n: &str| self.env.const_value(n);
        let renv = crate::range::RangeEnv::new(
            body,
            &self.expr_ty,
            local_types,
            &consts,
            self.sig.kind.is_some(),
        );
        let mut stores: Vec<(ExprId, ExprId, Ty)> = Vec::new();
        // `+=` / `-=`: the target may hold any value of its format, so only an
        // increment that does not fit the format by itself is sure to overflow
        let mut increments: Vec<ExprId> = Vec::new();
        for &(lhs, rhs, root) in &roots {
            let Some(l) = lhs else { continue };
            let Some((t, _)) = self.expr_ty.get(l.index()) else {
                continue;
            };
            match body.expr(root) {
                Expr::Assign { op: None, .. } => stores.push((root, rhs, t.clone())),
                Expr::Assign {
                    op: Some(BinOp::Add | BinOp::Sub),
                    ..
                } => {
                    stores.push((root, rhs, t.clone()));
                    increments.push(rhs);
                }
                _ => {}
            }
        }
        // an argument is stored into its parameter's format
        for (a, t) in &self.arg_stores {
            stores.push((*a, *a, t.clone()));
        }
        for st in &body.stmts {
            match st {
                Stmt::Decl(decls) => {
                    for (l, init) in decls {
                        if let (Some(i), Some((t, _))) = (init, local_types.get(l.index())) {
                            stores.push((*i, *i, t.clone()));
                        }
                    }
                }
                // a returned value is stored into the result type
                Stmt::Return(Some(v)) if self.sig.kind.is_none() => {
                    stores.push((*v, *v, self.sig.ret_ty.clone()));
                }
                _ => {}
            }
        }
        let mut warns = Vec::new();
        for (at, value, target) in stores {
            let Base::Fixed(f) = target.base else {
                continue;
            };
            // a literal store is checked by the literal rules
            if self.lits_of(value).is_some() {
                continue;
            }
            let Some(mut r) = crate::range::expr_range(&renv, value) else {
                continue;
            };
            if let Some(info) = out.get(&at).or_else(|| {
                roots
                    .iter()
                    .find(|x| x.1 == value)
                    .and_then(|x| out.get(&x.2))
            }) {
                let n: u64 = info.summed.iter().map(|(_, e)| u64::from(*e)).product();
                if n > 1 {
                    match r.sum_of(n) {
                        Some(x) => r = x,
                        None => continue,
                    }
                }
            }
            if !r.fits(f) && increments.contains(&value) {
                let fr = crate::range::format_range(f);
                warns.push(
                    BodyDiag::warning("W0502", Anchor::Expr(value), format!("this increment does not fit {f} by itself: it lies in {r}, the format holds {fr}"))
                        .label(format!("in {r}"))
                        .help("stores saturate: widen the target's format, or scale the increment down"),
                );
            } else if !r.fits(f) && self.arg_stores.iter().any(|(a, _)| *a == value) {
                let fr = crate::range::format_range(f);
                warns.push(
                    BodyDiag::warning("W0502", Anchor::Expr(value), format!("this argument can overflow its {f} parameter: the value lies in {r}, the format holds {fr}"))
                        .label(format!("in {r}"))
                        .help("arguments are stored into the parameter's format and saturate: widen the parameter's format, or clamp the argument first"),
                );
            } else if !r.fits(f) {
                let fr = crate::range::format_range(f);
                warns.push(
                    BodyDiag::warning("W0502", Anchor::Expr(value), format!("this store into {f} can overflow: the value lies in {r}, the format holds {fr}"))
                        .label(format!("in {r}"))
                        .help("stores saturate: widen the format, or clamp the value to the format's range first"),
                );
            }
        }
        self.diags.extend(warns);
        out
    }

    /// The Einstein rewrite of an assignment whose value multiplies colors.
    fn color_fix(&self, lhs: Option<ExprId>, rhs: ExprId, root: ExprId) -> Option<String> {
        let body = self.body;
        let l = lhs?;
        let Expr::Assign { op, .. } = body.expr(root) else {
            return None;
        };
        let dims = &self.expr_ty.get(l.index())?.0.dims;
        let [n] = dims.as_slice() else { return None };
        let mut k = 1;
        while crate::einstein::uses_index_n(body, root, k) {
            k += 1;
        }
        let (text, is_array) = crate::einstein::componentwise(body, &self.expr_ty, rhs, *n, k)?;
        if !is_array {
            return None;
        }
        let target = crate::einstein::print_expr(body, l)?;
        let o = op.map_or(String::new(), |b| b.as_str().to_string());
        Some(format!("{target}[${k}] {o}= {text}"))
    }

    // ---- control flow ----

    fn control(&self) -> Option<Ctl> {
        if let Some(c) = self.cf.last() {
            return Some(c.clone());
        }
        if let Some(c) = self.loops.iter().rev().find_map(|l| l.taint.clone()) {
            return Some(c);
        }
        self.fn_taint.clone()
    }

    fn in_loop(&self) -> bool {
        !self.loops.is_empty()
    }

    // ---- statements ----

    fn stmt(&mut self, s: StmtId) {
        let body = self.body;
        match body.stmt(s).clone() {
            Stmt::Expr(e) => {
                self.expr(e);
            }
            Stmt::Decl(decls) => {
                for (l, init) in decls {
                    if let Some(init) = init {
                        let target = self.local_ty[l.index()].clone();
                        let (vt, vq) = self.expr_expect(init, Some(&target));
                        self.check_assignable(init, &vt, &target);
                        self.store(l, init, vq, Some(init));
                    }
                }
            }
            Stmt::Block(stmts) => {
                let mut reported = false;
                let mut reachable = true;
                for st in stmts {
                    if !reachable && !reported && !matches!(body.stmt(st), Stmt::Empty) {
                        reported = true;
                        self.diag(
                            BodyDiag::warning("W0404", Anchor::Stmt(st), "unreachable code")
                                .label("no path reaches this statement")
                                .help("remove it, or move it before the `return`, `break` or `continue` that ends the path"),
                        );
                    }
                    self.stmt(st);
                    if reachable && !completes(body, st) {
                        reachable = false;
                    }
                }
            }
            Stmt::If { cond, then, els } => {
                let (ct, cq) = self.expr(cond);
                self.check_condition(cond, &ct, "an `if`");
                let pushed = if cq == Qual::Varying {
                    let from = self.why(cond);
                    self.cf.push(Ctl {
                        at: Anchor::Expr(cond),
                        what: "this `if` condition is varying",
                        from,
                    });
                    true
                } else {
                    false
                };
                self.stmt(then);
                if let Some(e) = els {
                    self.stmt(e);
                }
                if pushed {
                    self.cf.pop();
                }
            }
            Stmt::While { cond, body: b } => {
                self.loop_cond(cond);
                self.loop_body(s, b, None);
            }
            Stmt::DoUntil { body: b, cond } => {
                self.loop_body(s, b, None);
                self.loop_cond(cond);
            }
            Stmt::For {
                init,
                cond,
                step,
                body: b,
            } => {
                if let Some(i) = init {
                    self.stmt(i);
                }
                if let Some(c) = cond {
                    self.loop_cond(c);
                }
                self.loop_body(s, b, step);
            }
            Stmt::Break | Stmt::Continue => {
                let word = if matches!(body.stmt(s), Stmt::Break) {
                    "break"
                } else {
                    "continue"
                };
                if !self.in_loop() {
                    self.diag(
                        BodyDiag::error("E0401", Anchor::Stmt(s), format!("`{word}` outside of a loop"))
                            .label(format!("there is no loop for this `{word}` to leave"))
                            .help("`break` and `continue` may appear only inside while, do-until and for loops"),
                    );
                } else if let Some(ctl) = self.control() {
                    let c = Ctl {
                        at: Anchor::Stmt(s),
                        what: if word == "break" {
                            "this `break` is taken under varying control"
                        } else {
                            "this `continue` is taken under varying control"
                        },
                        from: Some(Why::Ctl(Box::new(ctl))),
                    };
                    if word == "break"
                        && let Some(l) = self.loops.last()
                    {
                        let id = l.id;
                        if let std::collections::hash_map::Entry::Vacant(v) =
                            self.loop_exit.entry(id)
                        {
                            v.insert(c.clone());
                            self.changed = true;
                        }
                    }
                    if let Some(l) = self.loops.last_mut() {
                        l.taint.get_or_insert(c);
                    }
                }
            }
            Stmt::Return(value) => self.ret(s, value),
            Stmt::Light {
                kind,
                args,
                body: b,
            } => self.light(s, kind, &args, b),
            Stmt::Typedef => {
                self.diag(
                    BodyDiag::error("E0404", Anchor::Stmt(s), "`typedef` inside a function")
                        .label("typedefs are only legal at the top level")
                        .help("move the typedef outside the function"),
                );
            }
            Stmt::Empty => {}
        }
    }

    fn check_condition(&mut self, cond: ExprId, ty: &Ty, what: &str) {
        if !ty.is_error() && !ty.is_numeric_scalar() {
            self.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(cond),
                    format!("the condition of {what} must be a number, not {ty}"),
                )
                .label(format!("this is {ty}"))
                .help("compare it (`==`, `<`, …) to get a 0-or-1 value"),
            );
        }
    }

    fn loop_cond(&mut self, cond: ExprId) {
        // the condition and increment run for the whole loop: iteration taint does
        // not reach them
        let saved: Vec<Option<Ctl>> = self.loops.iter_mut().map(|l| l.taint.take()).collect();
        let (ct, cq) = self.expr(cond);
        for (l, t) in self.loops.iter_mut().zip(saved) {
            l.taint = t;
        }
        self.check_condition(cond, &ct, "a loop");
        if cq == Qual::Varying {
            let why = self.why(cond);
            let mut d = BodyDiag::error("E0203", Anchor::Expr(cond), "a loop condition must be uniform")
                .label("this condition is varying")
                .help("loop conditions decide for all pixels at once: compute them from uniform values, and test the varying value with an `if` (and `break`) inside the loop");
            d = self.explain(d, why.as_ref());
            self.diag(d);
        }
    }

    fn loop_body(&mut self, id: StmtId, b: StmtId, step: Option<ExprId>) {
        let exit = self.loop_exit.get(&id).cloned();
        let pushed = if let Some(c) = exit {
            self.cf.push(c);
            true
        } else {
            false
        };
        self.loops.push(LoopCtx { id, taint: None });
        self.stmt(b);
        if let Some(l) = self.loops.last_mut() {
            l.taint = None;
        }
        if pushed {
            self.cf.pop();
        }
        if let Some(st) = step {
            self.expr(st);
        }
        self.loops.pop();
    }

    fn ret(&mut self, s: StmtId, value: Option<ExprId>) {
        let ret_ty = self.sig.ret_ty.clone();
        let shading = self.sig.kind.is_some();
        match value {
            Some(v) => {
                let (vt, vq) = self.expr_expect(v, Some(&ret_ty));
                if ret_ty.is_void() || shading {
                    self.diag(
                        BodyDiag::error(
                            "E0402",
                            Anchor::Expr(v),
                            format!("`{}` returns no value", self.sig.name),
                        )
                        .label("this value has nowhere to go")
                        .with(Anchor::FnRet, "declared here")
                        .help("write `return;`, or declare the function's return type"),
                    );
                } else {
                    self.check_assignable_code(v, &vt, &ret_ty, "E0403", "the returned value");
                    if vq == Qual::Varying && self.sig.ret_qual == Qual::Uniform {
                        let why = self.why(v);
                        let mut d = BodyDiag::error(
                            "E0204",
                            Anchor::Expr(v),
                            format!(
                                "`{}` returns a uniform value, but this value is varying",
                                self.sig.name
                            ),
                        )
                        .label("this value is varying")
                        .with(Anchor::FnRet, "the return type is uniform (the default)")
                        .help("declare the result `varying`, or return a uniform value");
                        d = self.explain(d, why.as_ref());
                        self.diag(d);
                    } else if let Some(ctl) = self.control()
                        && self.sig.ret_qual == Qual::Uniform
                    {
                        let mut d = BodyDiag::error(
                            "E0205",
                            Anchor::Stmt(s),
                            format!("`{}` returns a uniform value, but this `return` is under varying control flow", self.sig.name),
                        )
                        .label("pixels may return different values here")
                        .with(Anchor::FnRet, "the return type is uniform (the default)")
                        .help("declare the result `varying`, or return under uniform control only");
                        d = self.explain(d, Some(&Why::Ctl(Box::new(ctl))));
                        self.diag(d);
                    }
                }
            }
            None => {
                if !ret_ty.is_void() && !shading && !ret_ty.is_error() {
                    self.diag(
                        BodyDiag::error(
                            "E0402",
                            Anchor::Stmt(s),
                            format!("`{}` must return a value of type {ret_ty}", self.sig.name),
                        )
                        .label("`return` without a value")
                        .with(Anchor::FnRet, "declared here")
                        .help("write `return value;`"),
                    );
                }
            }
        }
        if let Some(ctl) = self.control() {
            let c = Ctl {
                at: Anchor::Stmt(s),
                what: "this `return` is taken under varying control",
                from: Some(Why::Ctl(Box::new(ctl))),
            };
            let ids: Vec<StmtId> = self.loops.iter().map(|l| l.id).collect();
            for id in ids {
                if let std::collections::hash_map::Entry::Vacant(v) = self.loop_exit.entry(id) {
                    v.insert(c.clone());
                    self.changed = true;
                }
            }
            self.fn_taint.get_or_insert(c);
        }
    }

    fn light(&mut self, s: StmtId, kind: LightStmt, args: &[ExprId], b: StmtId) {
        let fkind = self.sig.kind;
        let allowed = match kind {
            LightStmt::Illuminance => fkind == Some(ShadingKind::Surface),
            LightStmt::Illuminate | LightStmt::Solar => fkind == Some(ShadingKind::Light),
        };
        if !allowed {
            let (where_, help) = match kind {
                LightStmt::Illuminance => (
                    "surface",
                    "`illuminance` loops over the lights reaching a surface point: use it in a surface function",
                ),
                _ => (
                    "light",
                    "`illuminate` and `solar` say where a light shines: use them in a light function",
                ),
            };
            let code = if kind == LightStmt::Illuminance {
                "E0410"
            } else {
                "E0409"
            };
            self.diag(
                BodyDiag::error(
                    code,
                    Anchor::Stmt(s),
                    format!("`{}` is only allowed in a {where_} function", kind.as_str()),
                )
                .label(match fkind {
                    Some(k) => format!("inside the {} function `{}`", k.as_str(), self.sig.name),
                    None => format!("inside the ordinary function `{}`", self.sig.name),
                })
                .help(help),
            );
        }
        // arity and argument types: (position[, axis, angle]) / (axis, angle)
        let forms: &[&[&str]] = match kind {
            LightStmt::Illuminance => &[&[], &["position"], &["position", "axis", "angle"]],
            LightStmt::Illuminate => &[&["position"], &["position", "axis", "angle"]],
            LightStmt::Solar => &[&[], &["axis", "angle"]],
        };
        let mut arg_tys = Vec::new();
        for a in args {
            arg_tys.push(self.expr(*a).0);
        }
        // the number of arguments is the parser's rule (E0019); the types are ours
        match forms.iter().find(|f| f.len() == args.len()) {
            None => {}
            Some(form) => {
                for ((name, a), t) in form.iter().zip(args).zip(&arg_tys) {
                    let want_vec = *name != "angle";
                    let ok = t.is_error()
                        || if want_vec {
                            t.is_numeric() && t.dims == [3]
                        } else {
                            t.is_numeric_scalar()
                        };
                    if !ok {
                        self.diag(
                            BodyDiag::error(
                                "E0413",
                                Anchor::Expr(*a),
                                format!(
                                    "the {name} of `{}` must be {}, not {t}",
                                    kind.as_str(),
                                    if want_vec { "float[3]" } else { "float" }
                                ),
                            )
                            .help("positions and axes are float[3] points or vectors; angles are numbers (radians)")
                            .label(format!("this is {t}")),
                        );
                    }
                }
            }
        }
        let is_illum = kind == LightStmt::Illuminance;
        if is_illum {
            self.facts.illuminance.push(s);
            if self.in_loop() || self.illuminance_depth > 0 {
                self.diag(
                    BodyDiag::error("E0411", Anchor::Stmt(s), "`illuminance` inside a loop or another `illuminance`")
                        .label("this would make more than one pass over the lights")
                        .help("a surface evaluates each light once: move the `illuminance` out of the loop"),
                );
            }
            self.illuminance_depth += 1;
        }
        self.cf.push(Ctl {
            at: Anchor::Stmt(s),
            what: match kind {
                LightStmt::Illuminance => {
                    "the body of `illuminance` runs per light for the pixels it reaches"
                }
                LightStmt::Illuminate => {
                    "the body of `illuminate` runs for the pixels the light reaches"
                }
                LightStmt::Solar => "the body of `solar` runs for the pixels the light reaches",
            },
            from: None,
        });
        if !is_illum {
            self.lit_depth += 1;
        }
        self.stmt(b);
        self.cf.pop();
        if is_illum {
            self.illuminance_depth -= 1;
        } else {
            self.lit_depth -= 1;
        }
    }

    // ---- uniform/varying explanations ----

    /// Where the varying-ness of expression `e` comes from.
    fn why(&self, e: ExprId) -> Option<Why> {
        let (_, q) = self.expr_ty.get(e.index())?;
        if *q != Qual::Varying {
            return None;
        }
        match self.body.expr(e) {
            Expr::Local(l) => Some(Why::Local(*l)),
            Expr::Call { callee, args, .. } => {
                if let Some(info) = self.calls.get(&e)
                    && let Callee::Intrinsic(i) = info.callee
                    && i.is_light_loop()
                {
                    return Some(Why::Call(e, callee.clone()));
                }
                args.iter()
                    .find_map(|a| self.why(*a))
                    .or_else(|| Some(Why::Call(e, callee.clone())))
            }
            other => {
                let mut found = None;
                for_each_child(other, |c| {
                    if found.is_none() {
                        found = self.why(c);
                    }
                });
                found
            }
        }
    }

    /// Adds the chain of reasons to `d`: labels, and a note naming the chain.
    fn explain(&self, mut d: BodyDiag, why: Option<&Why>) -> BodyDiag {
        let mut chain: Vec<String> = Vec::new();
        let mut seen = BTreeSet::new();
        let mut cur = why.cloned();
        let mut steps = 0;
        while let Some(w) = cur.take() {
            steps += 1;
            if steps > 12 {
                break;
            }
            match w {
                Why::Call(e, name) => {
                    d = d.with(
                        Anchor::Expr(e),
                        format!("`{name}` returns a varying value here"),
                    );
                    chain.push(format!("the call of `{name}`"));
                }
                Why::Ctl(c) => {
                    d = d.with(c.at, c.what);
                    chain.push(c.what.trim_start_matches("this ").to_string());
                    cur = c.from.clone();
                }
                Why::Local(l) => {
                    if !seen.insert(l) {
                        break;
                    }
                    let name = self.local_name(l);
                    let is_param = self.body.local(l).is_some_and(|x| x.param.is_some());
                    match self.origin.get(l.index()).cloned().flatten() {
                        Some(Origin::Written) => {
                            let what = if is_param { "parameter" } else { "variable" };
                            d = d.with(
                                Anchor::LocalName(l),
                                format!("`{name}` is a varying {what}"),
                            );
                            chain.push(format!("varying {what} `{name}`"));
                        }
                        Some(Origin::Rc) => {
                            d = d.with(
                                Anchor::LocalName(l),
                                format!("`{name}` is part of the pixel's rendering context: always varying"),
                            );
                            chain.push(format!("rendering-context parameter `{name}`"));
                        }
                        Some(Origin::Store { value, from }) => {
                            d = d.with(
                                Anchor::Expr(value),
                                format!("`{name}` (declared without a qualifier) becomes varying here: it is given a varying value"),
                            );
                            chain.push(format!("`{name}`"));
                            cur = from;
                        }
                        Some(Origin::Control { value, ctl: c }) => {
                            d = d.with(
                                Anchor::Expr(value),
                                format!("`{name}` (declared without a qualifier) becomes varying here: it is assigned under varying control flow"),
                            );
                            chain.push(format!("`{name}`"));
                            cur = Some(Why::Ctl(Box::new(c)));
                        }
                        None => {
                            chain.push(format!("`{name}`"));
                        }
                    }
                }
            }
        }
        if !chain.is_empty() {
            chain.reverse();
            d = d.note(format!(
                "how it became varying: {} → here",
                chain.join(" → ")
            ));
        }
        d
    }

    // ---- stores ----

    fn store(&mut self, l: LocalId, value: ExprId, vq: Qual, value_for_origin: Option<ExprId>) {
        let i = l.index();
        self.stored[i] = true;
        let control = self.control();
        match self.written.get(i).copied().flatten() {
            Some(Qual::Varying) => {}
            Some(Qual::Uniform) => {
                let name = self.local_name(l);
                if vq == Qual::Varying {
                    let why = self.why(value);
                    let mut d = BodyDiag::error("E0201", Anchor::Expr(value), format!("cannot store a varying value in uniform `{name}`"))
                        .label("this value is varying")
                        .with(Anchor::LocalName(l), format!("`{name}` is uniform"))
                        .help(format!(
                            "declare `{name}` varying (or without a qualifier, to let it be inferred), or compute the value from uniform values only"
                        ));
                    d = self.explain(d, why.as_ref());
                    self.diag(d);
                } else if let Some(c) = control {
                    let mut d = BodyDiag::error(
                        "E0202",
                        Anchor::Expr(value),
                        format!("uniform `{name}` is assigned under varying control flow"),
                    )
                    .label("some pixels would skip this store")
                    .with(Anchor::LocalName(l), format!("`{name}` is uniform"))
                    .help(format!(
                        "declare `{name}` varying, or move the store out of the varying construct"
                    ));
                    d = self.explain(d, Some(&Why::Ctl(Box::new(c))));
                    self.diag(d);
                }
            }
            None => {
                if self.local_q[i] == Qual::Varying {
                    return;
                }
                if vq == Qual::Varying {
                    self.local_q[i] = Qual::Varying;
                    self.origin[i] = Some(Origin::Store {
                        value: value_for_origin.unwrap_or(value),
                        from: self.why(value),
                    });
                    self.changed = true;
                } else if let Some(c) = control {
                    self.local_q[i] = Qual::Varying;
                    self.origin[i] = Some(Origin::Control {
                        value: value_for_origin.unwrap_or(value),
                        ctl: c,
                    });
                    self.changed = true;
                }
            }
        }
    }

    fn check_assignable(&mut self, at: ExprId, vt: &Ty, target: &Ty) {
        self.check_assignable_code(at, vt, target, "E0121", "the value");
    }

    fn check_assignable_code(
        &mut self,
        at: ExprId,
        vt: &Ty,
        target: &Ty,
        code: &'static str,
        what: &str,
    ) {
        if vt.is_error() || target.is_error() {
            return;
        }
        if vt.base == Base::Void {
            self.diag(
                BodyDiag::error("E0128", Anchor::Expr(at), "a void value cannot be used")
                    .label("this has no value")
                    .help("call the function as a statement of its own"),
            );
            return;
        }
        if vt.base == Base::String {
            self.string_misuse(at);
            return;
        }
        if vt.dims != target.dims || !target.is_numeric() {
            self.diag(
                BodyDiag::error(code, Anchor::Expr(at), format!("mismatched types: expected {target}, found {vt}"))
                    .label(format!("{what} is {vt}"))
                    .help(if vt.dims.is_empty() && !target.dims.is_empty() {
                        "an array receives an array of the same shape: write an inline array `{…}`, or assign elements with an index".to_string()
                    } else {
                        "arrays are assigned whole only between equal shapes".to_string()
                    }),
            );
        }
    }

    fn string_misuse(&mut self, at: ExprId) {
        self.diag(
            BodyDiag::error(
                "E0130",
                Anchor::Expr(at),
                "a string literal is only allowed as printf's first argument",
            )
            .label("string literal")
            .help("strings exist only as printf's format"),
        );
    }

    // ---- literals ----

    fn lit_of(&self, e: ExprId) -> Option<LitValue> {
        match self.body.expr(e) {
            Expr::Number(t) => parse_number(t),
            Expr::Paren(i) => self.lit_of(*i),
            Expr::Unary {
                op: UnaryOp::Neg,
                expr,
            } => {
                let v = self.lit_of(*expr)?;
                Some(LitValue {
                    approx: -v.approx,
                    exact: v
                        .exact
                        .and_then(|d| Some(Dyadic::new(d.mant.checked_neg()?, d.exp2))),
                })
            }
            Expr::Unary {
                op: UnaryOp::Plus,
                expr,
            } => self.lit_of(*expr),
            _ => None,
        }
    }

    /// The value of a constant scalar expression (literals, top-level constants,
    /// arithmetic on them).
    fn const_of(&self, e: ExprId) -> Option<f64> {
        match self.body.expr(e) {
            Expr::Number(t) => parse_number(t).map(|l| l.approx),
            Expr::Global(n) => self
                .env
                .const_value(n)
                .and_then(|v| v.as_f32())
                .map(f64::from),
            Expr::Paren(i) => self.const_of(*i),
            Expr::Unary {
                op: UnaryOp::Neg,
                expr,
            } => self.const_of(*expr).map(|v| -v),
            Expr::Binary { op, lhs, rhs } => {
                let (a, b) = (self.const_of(*lhs)?, self.const_of(*rhs)?);
                match op {
                    BinOp::Add => Some(a + b),
                    BinOp::Sub => Some(a - b),
                    BinOp::Mul => Some(a * b),
                    BinOp::Div if b != 0.0 => Some(a / b),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    fn lits_of(&self, e: ExprId) -> Option<Vec<LitValue>> {
        if let Some(v) = self.lit_of(e) {
            return Some(vec![v]);
        }
        match self.body.expr(e) {
            Expr::InlineArray(items) => {
                let mut out = Vec::new();
                for it in items {
                    out.extend(self.lits_of(*it)?);
                }
                Some(out)
            }
            Expr::Paren(i) => self.lits_of(*i),
            _ => None,
        }
    }

    /// Types a literal (or inline array of literals) `e` as `target`'s base, warning
    /// when a fixed format cannot hold it exactly.
    fn coerce_literal(&mut self, e: ExprId, target: &Ty) {
        let Base::Fixed(f) = target.base else {
            return;
        };
        let Some(lits) = self.lits_of(e) else {
            return;
        };
        for l in &lits {
            let exact = l.exact.is_some_and(|d| d.fits_fixed(f));
            if !exact {
                let stored = (l.approx * 2f64.powi(f.exp)).round_ties_even();
                let max = 2f64.powi(f.size as i32) - 1.0;
                let min = if f.signed {
                    -(2f64.powi(f.size as i32))
                } else {
                    0.0
                };
                let became = stored.clamp(min, max) * 2f64.powi(-f.exp);
                self.diag(
                    BodyDiag::warning(
                        "W0101",
                        Anchor::Expr(e),
                        format!("{f} cannot hold {} exactly", l.approx),
                    )
                    .label(format!("becomes {became}"))
                    .help("pick a format with enough bits, or write the value the format holds"),
                );
            }
        }
        if let Some(slot) = self.expr_ty.get_mut(e.index()) {
            slot.0 = slot.0.with_base(Base::Fixed(f));
        }
    }

    /// Next to a fixed operand of format `other`, a literal takes the smallest format
    /// holding it exactly (or `other`'s size, rounded, with a warning).
    fn literal_next_to_fixed(&mut self, e: ExprId, other: FixedFmt) -> Option<Base> {
        let l = self.lit_of(e)?;
        let base = match l.exact.and_then(|d| d.smallest_fixed()) {
            Some(f) => Base::Fixed(f),
            None => {
                let (f, became) = rounded_fixed(l.approx, other)?;
                self.diag(
                    BodyDiag::warning(
                        "W0102",
                        Anchor::Expr(e),
                        format!("no fixed format holds {} exactly; next to {other} it becomes {became}", l.approx),
                    )
                    .label(format!("rounded to {f}"))
                    .help("write a value with a short binary fraction (0.125, 0.5, …), or convert the other operand to float"),
                );
                Base::Fixed(f)
            }
        };
        if let Some(slot) = self.expr_ty.get_mut(e.index()) {
            slot.0 = slot.0.with_base(base);
        }
        Some(base)
    }

    // ---- expressions ----

    fn set(&mut self, e: ExprId, t: Ty, q: Qual) -> (Ty, Qual) {
        if let Some(slot) = self.expr_ty.get_mut(e.index()) {
            *slot = (t.clone(), q);
        }
        (t, q)
    }

    fn expr_expect(&mut self, e: ExprId, expected: Option<&Ty>) -> (Ty, Qual) {
        let r = self.expr(e);
        if let Some(t) = expected {
            self.coerce_literal(e, t);
        }
        let t = self.expr_ty.get(e.index()).map_or(r.0, |x| x.0.clone());
        (t, r.1)
    }

    fn expr(&mut self, e: ExprId) -> (Ty, Qual) {
        let body = self.body;
        let (t, q) = match body.expr(e).clone() {
            Expr::Missing => (Ty::ERROR, Qual::Uniform),
            Expr::Number(text) => {
                if parse_number(&text).is_none() {
                    self.diag(
                        BodyDiag::error(
                            "E0120",
                            Anchor::Expr(e),
                            format!("`{text}` is not a number this toolkit can represent"),
                        )
                        .help("write a decimal number within the range of a 32-bit float"),
                    );
                }
                (Ty::FLOAT, Qual::Uniform)
            }
            Expr::String(_) => (Ty::scalar(Base::String), Qual::Uniform),
            Expr::Local(l) => {
                if let Some(r) = self.read.get_mut(l.index()) {
                    *r = true;
                }
                self.check_rc_read(e, l);
                (
                    self.local_ty.get(l.index()).cloned().unwrap_or(Ty::ERROR),
                    self.local_q
                        .get(l.index())
                        .copied()
                        .unwrap_or(Qual::Uniform),
                )
            }
            Expr::Global(name) => self.global(e, &name),
            Expr::Einstein(_) => (
                Ty::fixed(FixedFmt {
                    signed: true,
                    size: 31,
                    exp: 0,
                }),
                Qual::Uniform,
            ),
            Expr::Paren(i) => self.expr(i),
            Expr::Unary { op, expr } => self.unary(e, op, expr),
            Expr::IncDec {
                op,
                prefix: _,
                expr,
            } => {
                let (t, q) = self.lvalue(expr);
                if !t.is_error() && !t.is_numeric() {
                    self.diag(BodyDiag::error(
                        "E0120",
                        Anchor::Expr(e),
                        format!(
                            "`{}` needs a number, not {t}",
                            if op == IncDec::Inc { "++" } else { "--" }
                        ),
                    )
                    .help("increment and decrement apply to numbers; for arrays, add an array of the same shape"));
                }
                if let Some(root) = self.lvalue_root(expr) {
                    if let Some(r) = self.read.get_mut(root.index()) {
                        *r = true;
                    }
                    self.store(root, expr, q, None);
                }
                (t, q)
            }
            Expr::Binary { op, lhs, rhs } => self.binary(e, op, lhs, rhs),
            Expr::Assign { op, lhs, rhs } => self.assign(e, op, lhs, rhs),
            Expr::Comma { lhs, rhs } => {
                self.expr(lhs);
                self.expr(rhs)
            }
            Expr::Ternary { cond, then, els } => {
                let (ct, cq) = self.expr(cond);
                self.check_condition(cond, &ct, "`?:`");
                let pushed = if cq == Qual::Varying {
                    let from = self.why(cond);
                    self.cf.push(Ctl {
                        at: Anchor::Expr(cond),
                        what: "this `?:` condition is varying",
                        from,
                    });
                    true
                } else {
                    false
                };
                let (mut a, aq) = self.expr(then);
                let (mut b, bq) = self.expr(els);
                if pushed {
                    self.cf.pop();
                }
                if let (Base::Fixed(f), true) = (a.base, self.lit_of(els).is_some()) {
                    b = b.with_base(self.literal_next_to_fixed(els, f).unwrap_or(b.base));
                } else if let (Base::Fixed(f), true) = (b.base, self.lit_of(then).is_some()) {
                    a = a.with_base(self.literal_next_to_fixed(then, f).unwrap_or(a.base));
                }
                let t = if a.is_error() || b.is_error() {
                    Ty::ERROR
                } else if a.dims != b.dims {
                    self.diag(
                        BodyDiag::error(
                            "E0120",
                            Anchor::Expr(e),
                            format!("the branches of `?:` differ: {a} and {b}"),
                        )
                        .with(Anchor::Expr(then), format!("{a}"))
                        .with(Anchor::Expr(els), format!("{b}"))
                        .help("both branches of `?:` must have one shape"),
                    );
                    Ty::ERROR
                } else {
                    let base = match (a.base, b.base) {
                        (Base::Fixed(x), Base::Fixed(y)) => Base::Fixed(x.union(y)),
                        (Base::Float | Base::Fixed(_), Base::Float | Base::Fixed(_)) => Base::Float,
                        (x, y) if x == y => x,
                        _ => {
                            self.diag(
                                BodyDiag::error(
                                    "E0120",
                                    Anchor::Expr(e),
                                    format!("the branches of `?:` differ: {a} and {b}"),
                                )
                                .help("both branches of `?:` must be numbers"),
                            );
                            Base::Error
                        }
                    };
                    Ty::array(base, a.dims.clone())
                };
                (t, cq.join(aq).join(bq))
            }
            Expr::Cast { ty, expr } => {
                let (vt, vq) = self.expr(expr);
                match self.env.lower(&ty, &[]) {
                    Err(err) => {
                        self.type_error(Anchor::Expr(e), &err);
                        (Ty::ERROR, vq)
                    }
                    Ok(target) => {
                        if !vt.is_error()
                            && (!vt.is_numeric()
                                || !target.is_numeric()
                                || (vt.dims != target.dims && !target.dims.is_empty()))
                        {
                            self.diag(
                                BodyDiag::error("E0129", Anchor::Expr(e), format!("cannot cast {vt} to {target}"))
                                    .help("casts convert between float and fixed formats of the same shape"),
                            );
                            (Ty::ERROR, vq)
                        } else {
                            let t = Ty::array(target.base, vt.dims.clone());
                            (t, vq)
                        }
                    }
                }
            }
            Expr::Call {
                callee,
                args,
                shadowed_by,
            } => self.call(e, &callee, &args, shadowed_by),
            Expr::BadCall { callee, args } => {
                self.expr(callee);
                for a in args {
                    self.expr(a);
                }
                self.diag(
                    BodyDiag::error(
                        "E0308",
                        Anchor::Expr(callee),
                        "only functions can be called",
                    )
                    .label("this is not a function name")
                    .help("call a function by its name: `name(arguments)`"),
                );
                (Ty::ERROR, Qual::Uniform)
            }
            Expr::Index { base, index } => self.index(e, base, index),
            Expr::InlineArray(items) => self.inline_array(e, &items),
        };
        self.set(e, t, q)
    }

    fn check_rc_read(&mut self, e: ExprId, l: LocalId) {
        let Some(local) = self.body.local(l) else {
            return;
        };
        if local.param.is_none() {
            return;
        }
        if self.sig.kind == Some(ShadingKind::Light)
            && local.name == "px_rc_l"
            && self.lit_depth == 0
        {
            self.diag(
                BodyDiag::error("E0408", Anchor::Expr(e), "`px_rc_l` is read outside `illuminate` and `solar`")
                    .label("the light direction is not known here")
                    .with(Anchor::LocalName(l), "declared here")
                    .help("in a light, the direction toward the surface point exists inside an `illuminate` or `solar` body"),
            );
            return;
        }
        if self.sig.kind != Some(ShadingKind::Surface) {
            return;
        }
        if (local.name == "px_rc_l" || local.name == "px_rc_cl") && self.illuminance_depth == 0 {
            let name = local.name.clone();
            self.diag(
                BodyDiag::error("E0408", Anchor::Expr(e), format!("`{name}` is read outside `illuminance`"))
                    .label("there is no current light here")
                    .with(Anchor::LocalName(l), "declared here")
                    .help("in a surface, the light direction and color exist only inside an `illuminance` body"),
            );
        }
    }

    fn global(&mut self, e: ExprId, name: &str) -> (Ty, Qual) {
        if let Some(c) = self.env.consts.get(name) {
            return (c.ty.clone(), Qual::Uniform);
        }
        if self.env.functions.contains_key(name) {
            self.diag(
                BodyDiag::error(
                    "E0308",
                    Anchor::Expr(e),
                    format!("`{name}` is a function, not a value"),
                )
                .label("used as a value")
                .help(format!("call it: `{name}(…)`")),
            );
            return (Ty::ERROR, Qual::Uniform);
        }
        let mut d = BodyDiag::error(
            "E0101",
            Anchor::Expr(e),
            format!("cannot find `{name}` in this scope"),
        )
        .label("not declared");
        if self.env.typedefs.contains_key(name) {
            d = d.help(format!("`{name}` is a type (a typedef), not a value"));
        } else if rc_param(name).is_some() {
            d = d.help(format!("rendering-context values are parameters: declare `{name}` in the shading function's parameter list"));
        } else {
            d = d.help("declare it before use (locals, parameters and top-level uniform constants are values)");
        }
        self.diag(d);
        (Ty::ERROR, Qual::Uniform)
    }

    fn lvalue_root(&self, e: ExprId) -> Option<LocalId> {
        match self.body.expr(e) {
            Expr::Local(l) => Some(*l),
            Expr::Index { base, .. } => self.lvalue_root(*base),
            Expr::Paren(i) => self.lvalue_root(*i),
            _ => None,
        }
    }

    /// Types an assignment target without counting its variable as read. The
    /// qualifier returned is that of the indices (a varying index stores per pixel).
    fn lvalue(&mut self, e: ExprId) -> (Ty, Qual) {
        let body = self.body;
        match body.expr(e).clone() {
            Expr::Local(l) => {
                let t = self.local_ty.get(l.index()).cloned().unwrap_or(Ty::ERROR);
                let q = self
                    .local_q
                    .get(l.index())
                    .copied()
                    .unwrap_or(Qual::Uniform);
                self.set(e, t.clone(), q);
                (t, Qual::Uniform)
            }
            Expr::Paren(i) => {
                let r = self.lvalue(i);
                let full = self
                    .expr_ty
                    .get(i.index())
                    .cloned()
                    .unwrap_or((Ty::ERROR, Qual::Uniform));
                self.set(e, full.0, full.1);
                r
            }
            Expr::Index { base, index } => {
                let (bt, iq0) = self.lvalue(base);
                let bq = self
                    .expr_ty
                    .get(base.index())
                    .map_or(Qual::Uniform, |x| x.1);
                let (it, iq) = self.expr(index);
                let t = self.index_type(e, &bt, index, &it);
                self.set(e, t.clone(), bq.join(iq));
                (t, iq0.join(iq))
            }
            _ => {
                let r = self.expr(e);
                if !r.0.is_error() {
                    self.diag(
                        BodyDiag::error(
                            "E0122",
                            Anchor::Expr(e),
                            "this expression cannot be assigned to",
                        )
                        .label("not a variable or an element of one")
                        .help("assign to a variable, a parameter, or an indexed element of one"),
                    );
                }
                (Ty::ERROR, Qual::Uniform)
            }
        }
    }

    fn assign(&mut self, e: ExprId, op: Option<BinOp>, lhs: ExprId, rhs: ExprId) -> (Ty, Qual) {
        let (lt, idx_q) = self.lvalue(lhs);
        let root = self.lvalue_root(lhs);
        let lq = self.expr_ty.get(lhs.index()).map_or(Qual::Uniform, |x| x.1);
        let (vt, vq) = match op {
            None => self.expr_expect(rhs, Some(&lt)),
            Some(bop) => {
                if let Some(r) = root
                    && let Some(x) = self.read.get_mut(r.index())
                {
                    *x = true;
                }
                let (rt, rq) = self.expr(rhs);
                let rt = match (lt.base, self.lit_of(rhs).is_some()) {
                    (Base::Fixed(f), true) => {
                        rt.with_base(self.literal_next_to_fixed(rhs, f).unwrap_or(rt.base))
                    }
                    _ => rt,
                };
                let t = self.binary_type(e, bop, &lt, &rt, lhs, rhs);
                (t, rq.join(lq))
            }
        };
        if op.is_none() || !vt.is_error() {
            self.check_assignable(rhs, &vt, &lt);
        }
        let value_q = vq.join(idx_q);
        if let Some(r) = root {
            // the value's reason: the right side, or a varying index
            self.store(r, rhs, value_q, Some(rhs));
        }
        (lt, lq.join(value_q))
    }

    fn unary(&mut self, e: ExprId, op: UnaryOp, inner: ExprId) -> (Ty, Qual) {
        let (t, q) = self.expr(inner);
        if t.is_error() {
            return (Ty::ERROR, q);
        }
        if !t.is_numeric() {
            let sym = match op {
                UnaryOp::Neg => "-",
                UnaryOp::Plus => "+",
                UnaryOp::Not => "!",
            };
            self.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(e),
                    format!("`{sym}` cannot be applied to {t}"),
                )
                .label(format!("this is {t}"))
                .help("unary operators apply to numbers (and `-` to arrays of numbers)"),
            );
            return (Ty::ERROR, q);
        }
        match op {
            UnaryOp::Plus => (t, q),
            UnaryOp::Neg => {
                let base = match t.base {
                    Base::Fixed(f) => Base::Fixed(f.negated()),
                    b => b,
                };
                (t.with_base(base), q)
            }
            UnaryOp::Not => {
                if t.is_array() {
                    self.diag(
                        BodyDiag::error(
                            "E0120",
                            Anchor::Expr(e),
                            format!("`!` needs a scalar, not {t}"),
                        )
                        .help("compare the arrays with `==` or `!=` to get one 0-or-1 value"),
                    );
                    return (Ty::ERROR, q);
                }
                (Ty::BOOL, q)
            }
        }
    }

    fn binary(&mut self, e: ExprId, op: BinOp, lhs: ExprId, rhs: ExprId) -> (Ty, Qual) {
        let (mut lt, lq) = self.expr(lhs);
        let (mut rt, rq) = self.expr(rhs);
        let l_lit = self.lit_of(lhs).is_some();
        let r_lit = self.lit_of(rhs).is_some();
        // a literal next to a fixed operand takes a fixed format
        if !matches!(op, BinOp::Shl | BinOp::Shr) {
            if let (Base::Fixed(f), true, false) = (lt.base, r_lit, l_lit) {
                rt = rt.with_base(self.literal_next_to_fixed(rhs, f).unwrap_or(rt.base));
            } else if let (Base::Fixed(f), true, false) = (rt.base, l_lit, r_lit) {
                lt = lt.with_base(self.literal_next_to_fixed(lhs, f).unwrap_or(lt.base));
            }
        }
        let t = self.binary_type(e, op, &lt, &rt, lhs, rhs);
        (t, lq.join(rq))
    }

    /// Whether `e` is a color: a color-valued rendering-context parameter, or the
    /// result of `ambient`, `diffuse`, `specular` or `phong`.
    fn color_source(&self, e: ExprId) -> Option<String> {
        match self.body.expr(self.body.unparen(e)) {
            Expr::Local(l) => {
                let local = self.body.local(*l)?;
                let colors = ["px_rc_cs", "px_rc_os", "px_rc_ci", "px_rc_oi", "px_rc_cl"];
                (local.param.is_some()
                    && self.sig.kind.is_some()
                    && colors.contains(&local.name.as_str()))
                .then(|| format!("`{}`", local.name))
            }
            Expr::Call { callee, .. } => ["ambient", "diffuse", "specular", "phong"]
                .contains(&callee.as_str())
                .then(|| format!("the result of `{callee}`")),
            _ => None,
        }
    }

    fn binary_type(
        &mut self,
        e: ExprId,
        op: BinOp,
        lt: &Ty,
        rt: &Ty,
        lhs: ExprId,
        rhs: ExprId,
    ) -> Ty {
        if lt.is_error() || rt.is_error() {
            return Ty::ERROR;
        }
        let sym = op.as_str();
        for (t, side) in [(lt, lhs), (rt, rhs)] {
            if t.base == Base::String {
                self.string_misuse(side);
                return Ty::ERROR;
            }
            if t.base == Base::Void {
                self.diag(
                    BodyDiag::error("E0128", Anchor::Expr(side), "a void value cannot be used")
                        .label("this has no value")
                        .help("call the function as a statement of its own"),
                );
                return Ty::ERROR;
            }
        }
        let mismatch = |this: &mut Self, why: String| {
            this.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(e),
                    format!("`{sym}` cannot combine {lt} and {rt}"),
                )
                .label(why)
                .with(Anchor::Expr(lhs), format!("{lt}"))
                .with(Anchor::Expr(rhs), format!("{rt}"))
                .help("see docs/language.md, R-TY-6, for the operators on numbers and arrays"),
            );
            Ty::ERROR
        };
        let arith = |op: BinOp| match op {
            BinOp::Add => ArithOp::Add,
            BinOp::Sub => ArithOp::Sub,
            BinOp::Mul => ArithOp::Mul,
            BinOp::Div => ArithOp::Div,
            _ => ArithOp::Rem,
        };
        match op {
            BinOp::Add | BinOp::Sub => {
                if lt.dims != rt.dims {
                    return mismatch(
                        self,
                        if lt.dims.is_empty() || rt.dims.is_empty() {
                            format!(
                                "`{sym}` between a scalar and an array is not defined: arrays add elementwise with arrays of the same shape"
                            )
                        } else {
                            "arrays add and subtract elementwise only when their shapes are equal"
                                .into()
                        },
                    );
                }
                Ty::array(arith_base(arith(op), lt.base, rt.base), lt.dims.clone())
            }
            BinOp::Mul => {
                if lt.dims.is_empty() || rt.dims.is_empty() {
                    let dims = if lt.dims.is_empty() {
                        rt.dims.clone()
                    } else {
                        lt.dims.clone()
                    };
                    return Ty::array(arith_base(ArithOp::Mul, lt.base, rt.base), dims);
                }
                match contraction_dims(&lt.dims, &rt.dims) {
                    Some((dims, n)) => {
                        let base = match arith_base(ArithOp::Mul, lt.base, rt.base) {
                            Base::Fixed(f) => Base::Fixed(f.sum_of(u64::from(n))),
                            b => b,
                        };
                        let t = Ty::array(base, dims);
                        self.ops.insert(
                            e,
                            OpInfo::Contraction {
                                n,
                                result: t.clone(),
                            },
                        );
                        t
                    }
                    None => {
                        self.diag(
                            BodyDiag::error(
                                "E0127",
                                Anchor::Expr(e),
                                format!("`*` contracts the last index of {lt} with the first of {rt}, but their extents differ"),
                            )
                            .with(Anchor::Expr(lhs), format!("last extent {}", lt.dims.last().copied().unwrap_or(0)))
                            .with(Anchor::Expr(rhs), format!("first extent {}", rt.dims.first().copied().unwrap_or(0)))
                            .help("for a componentwise product use Einstein notation: `c[$1] = a[$1] * b[$1];`"),
                        );
                        Ty::ERROR
                    }
                }
            }
            BinOp::Div => {
                if !rt.dims.is_empty() {
                    return self.divide_by_matrix(e, lt, rt, lhs, rhs);
                }
                Ty::array(arith_base(ArithOp::Div, lt.base, rt.base), lt.dims.clone())
            }
            BinOp::Rem => {
                if lt.is_array() || rt.is_array() {
                    return mismatch(self, "`%` works on scalars".into());
                }
                Ty::scalar(arith_base(ArithOp::Rem, lt.base, rt.base))
            }
            BinOp::BitAnd | BinOp::BitOr | BinOp::Caret => {
                if op == BinOp::Caret && (lt.is_array() || rt.is_array()) {
                    return self.caret_arrays(e, lt, rt, lhs, rhs);
                }
                match (lt.base, rt.base) {
                    (Base::Fixed(a), Base::Fixed(b)) if a == b && lt.dims == rt.dims => {
                        if op == BinOp::Caret {
                            self.ops.insert(e, OpInfo::Xor { result: lt.clone() });
                        }
                        lt.clone()
                    }
                    _ => {
                        let d = BodyDiag::error(
                            "E0126",
                            Anchor::Expr(e),
                            format!(
                                "`{sym}` needs two operands of one fixed format, not {lt} and {rt}"
                            ),
                        )
                        .with(Anchor::Expr(lhs), format!("{lt}"))
                        .with(Anchor::Expr(rhs), format!("{rt}"))
                        .help("cast one operand to the other's format: `(fixed<16, 8>) x`");
                        self.diag(d);
                        Ty::ERROR
                    }
                }
            }
            BinOp::Shl | BinOp::Shr => {
                let amount_ok = rt.is_numeric_scalar()
                    && (matches!(rt.base, Base::Fixed(_))
                        || self
                            .lit_of(rhs)
                            .and_then(|l| l.exact)
                            .and_then(|d| d.as_integer())
                            .is_some());
                match lt.base {
                    Base::Fixed(_) if amount_ok => lt.clone(),
                    _ => mismatch(self, "shifts take a fixed value and a fixed (integer) amount, and keep the value's format".into()),
                }
            }
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::And | BinOp::Or => {
                if lt.is_array() || rt.is_array() {
                    return mismatch(
                        self,
                        format!(
                            "`{sym}` compares scalars (only `==` and `!=` compare whole arrays)"
                        ),
                    );
                }
                Ty::BOOL
            }
            BinOp::Eq | BinOp::Ne => {
                if lt.dims != rt.dims {
                    return mismatch(self, "`==` and `!=` compare arrays of equal shape".into());
                }
                Ty::BOOL
            }
        }
    }

    /// A constant array value of `e` (inline arrays of constants, top-level
    /// constants), for compile-time inversion.
    fn const_array(&self, e: ExprId) -> Option<ConstVal> {
        match self.body.expr(e) {
            Expr::InlineArray(items) => Some(ConstVal::Array(
                items
                    .iter()
                    .map(|i| self.const_array(*i))
                    .collect::<Option<Vec<_>>>()?,
            )),
            Expr::Global(n) => self.env.const_value(n),
            Expr::Paren(i) => self.const_array(*i),
            _ => self.const_of(e).map(|v| ConstVal::float(v as f32)),
        }
    }

    /// `s / m` (the inverse of `m`, scaled) and `b / m` (`b * (1 / m)`).
    fn divide_by_matrix(&mut self, e: ExprId, lt: &Ty, rt: &Ty, lhs: ExprId, rhs: ExprId) -> Ty {
        let n = match rt.dims.as_slice() {
            [a, b] if a == b => *a,
            _ => {
                let what = if rt.dims.len() == 2 {
                    "it is not square"
                } else {
                    "only a matrix (a two-dimensional array) has an inverse"
                };
                self.diag(
                    BodyDiag::error("E0501", Anchor::Expr(rhs), format!("cannot invert {rt}: {what}"))
                        .label(format!("this is {rt}"))
                        .with(Anchor::Expr(e), "`/` by an array multiplies by its inverse")
                        .help("`1 / m` inverts a square matrix `float[n][n]`; to divide elementwise write Einstein notation: `c[$1] = a[$1] / b[$1];`"),
                );
                return Ty::ERROR;
            }
        };
        // the inverse is computed in float
        let inv = Ty::array(Base::Float, vec![n, n]);
        let folded = match self.const_array(rhs).map(|m| fold_inverse(&m)) {
            Some(Ok(v)) => Some(v),
            Some(Err(InverseError::Singular)) => {
                self.diag(
                    BodyDiag::error("E0505", Anchor::Expr(rhs), format!("this constant {rt} is singular (or too nearly so to invert in float): it has no inverse"))
                        .label("its rows are linearly dependent, or nearly")
                        .help("a pivot below 1e-5 times the largest entry has no inverse worth computing in binary32 (docs/builtins.md): fix the constant, or do not divide by it"),
                );
                return Ty::ERROR;
            }
            _ => None,
        };
        if lt.dims.is_empty() {
            self.ops.insert(
                e,
                OpInfo::Inverse {
                    of: rt.clone(),
                    folded,
                },
            );
            return inv;
        }
        match contraction_dims(&lt.dims, &inv.dims) {
            Some((dims, _)) => {
                let t = Ty::array(Base::Float, dims);
                self.ops.insert(
                    e,
                    OpInfo::DivideByMatrix {
                        of: rt.clone(),
                        result: t.clone(),
                        folded,
                    },
                );
                t
            }
            None => {
                self.diag(
                    BodyDiag::error(
                        "E0127",
                        Anchor::Expr(e),
                        format!("`b / m` is `b * (1 / m)`: it contracts the last index of {lt} with the inverse of {rt}, but their extents differ"),
                    )
                    .with(Anchor::Expr(lhs), format!("last extent {}", lt.dims.last().copied().unwrap_or(0)))
                    .with(Anchor::Expr(rhs), format!("{n} rows"))
                    .help("the left operand's last extent must equal the matrix's size"),
                );
                Ty::ERROR
            }
        }
    }

    /// `^` with an array operand: the cross product of 3-vectors, the wedge
    /// product of other vectors of one length.
    fn caret_arrays(&mut self, e: ExprId, lt: &Ty, rt: &Ty, lhs: ExprId, rhs: ExprId) -> Ty {
        let prod = |a: Base, b: Base| match (a, b) {
            (Base::Fixed(x), Base::Fixed(y)) => Base::Fixed(x.product(y).sum(x.product(y), true)),
            _ => Base::Float,
        };
        match (lt.dims.as_slice(), rt.dims.as_slice()) {
            ([3], [3]) => {
                let t = Ty::array(prod(lt.base, rt.base), vec![3]);
                self.ops.insert(e, OpInfo::Cross { result: t.clone() });
                t
            }
            ([a], [b]) if a == b => {
                let t = Ty::array(prod(lt.base, rt.base), vec![*a, *a]);
                self.ops.insert(
                    e,
                    OpInfo::Wedge {
                        n: *a,
                        result: t.clone(),
                    },
                );
                t
            }
            _ => {
                let why = if lt.dims.len() == 1 && rt.dims.len() == 1 {
                    "the vectors' lengths differ".to_string()
                } else if lt.dims.is_empty() || rt.dims.is_empty() {
                    "`^` of a scalar and an array is not defined".to_string()
                } else {
                    "the wedge product is defined for vectors (one-dimensional arrays) only"
                        .to_string()
                };
                self.diag(
                    BodyDiag::error("E0508", Anchor::Expr(e), format!("`^` cannot combine {lt} and {rt}: {why}"))
                        .with(Anchor::Expr(lhs), format!("{lt}"))
                        .with(Anchor::Expr(rhs), format!("{rt}"))
                        .help("`^` is the cross product of two 3-vectors, the wedge product of two n-vectors (an n×n matrix), or the xor of two fixed values of one format"),
                );
                Ty::ERROR
            }
        }
    }

    fn index_type(&mut self, e: ExprId, bt: &Ty, index: ExprId, it: &Ty) -> Ty {
        if bt.is_error() {
            return Ty::ERROR;
        }
        if !it.is_error() && !it.is_numeric_scalar() {
            self.diag(
                BodyDiag::error(
                    "E0125",
                    Anchor::Expr(index),
                    format!("an index must be a number, not {it}"),
                )
                .label(format!("this is {it}"))
                .help("index with one number per dimension: `m[i][j]`"),
            );
        }
        let Some(elem) = bt.element() else {
            self.diag(
                BodyDiag::error("E0123", Anchor::Expr(e), format!("{bt} is not an array"))
                    .label("indexed here")
                    .help("only arrays can be indexed"),
            );
            return Ty::ERROR;
        };
        let extent = bt.dims.first().copied().unwrap_or(0);
        if let Some(value) = self.const_of(index) {
            let v = value.floor();
            if v < 0.0 || v >= f64::from(extent) {
                self.diag(
                    BodyDiag::error(
                        "E0124",
                        Anchor::Expr(index),
                        format!("index {value} is out of range for {bt}"),
                    )
                    .label(format!(
                        "valid indices are 0 to {}",
                        extent.saturating_sub(1)
                    ))
                    .help("a float index is floored; a constant index must name an element"),
                );
            }
        }
        elem
    }

    fn index(&mut self, e: ExprId, base: ExprId, index: ExprId) -> (Ty, Qual) {
        let (bt, bq) = self.expr(base);
        let (it, iq) = self.expr(index);
        let t = self.index_type(e, &bt, index, &it);
        (t, bq.join(iq))
    }

    fn inline_array(&mut self, e: ExprId, items: &[ExprId]) -> (Ty, Qual) {
        let mut q = Qual::Uniform;
        let mut tys = Vec::new();
        for it in items {
            let (t, iq) = self.expr(*it);
            q = q.join(iq);
            tys.push(t);
        }
        if tys.iter().any(Ty::is_error) {
            return (Ty::ERROR, q);
        }
        let Some(first) = tys.first().cloned() else {
            self.diag(
                BodyDiag::error(
                    "E0120",
                    Anchor::Expr(e),
                    "an inline array needs at least one element",
                )
                .help("write the elements between the braces: `{1, 0, 0}`"),
            );
            return (Ty::ERROR, q);
        };
        let all_lit = items.iter().all(|i| self.lits_of(*i).is_some());
        let mut base = first.base;
        for (t, it) in tys.iter().zip(items) {
            if t.dims != first.dims || !t.is_numeric() {
                self.diag(
                    BodyDiag::error(
                        "E0120",
                        Anchor::Expr(*it),
                        format!(
                            "the elements of an inline array must have one shape: {first} and {t}"
                        ),
                    )
                    .label(format!("this element is {t}"))
                    .help("every element of an inline array is a number, or an array of one shape"),
                );
                return (Ty::ERROR, q);
            }
            base = match (base, t.base) {
                (Base::Fixed(a), Base::Fixed(b)) => Base::Fixed(a.union(b)),
                _ => Base::Float,
            };
        }
        if all_lit {
            base = Base::Float;
        }
        let mut dims = vec![items.len() as u32];
        dims.extend(first.dims.iter().copied());
        (Ty::array(base, dims), q)
    }

    fn call(
        &mut self,
        e: ExprId,
        name: &str,
        args: &[ExprId],
        shadowed_by: Option<LocalId>,
    ) -> (Ty, Qual) {
        let mut infos = Vec::new();
        for a in args {
            let (t, q) = self.expr(*a);
            let is_string = matches!(self.body.expr(self.body.unparen(*a)), Expr::String(_));
            infos.push(ArgInfo {
                ty: t,
                qual: q,
                lits: self.lits_of(*a),
                is_string,
            });
        }
        if let Some(l) = shadowed_by {
            self.diag(
                BodyDiag::error(
                    "E0308",
                    Anchor::Expr(e),
                    format!("`{name}` is a variable here, not a function"),
                )
                .with(
                    Anchor::LocalName(l),
                    format!("this `{name}` hides the function"),
                )
                .help("rename the parameter or local"),
            );
            return (Ty::ERROR, Qual::Uniform);
        }
        let Some(cands) = self.env.functions.get(name) else {
            let mut d = BodyDiag::error(
                "E0303",
                Anchor::Expr(e),
                format!("cannot find a function named `{name}`"),
            )
            .label("not declared");
            d = d.help(if self.env.consts.contains_key(name) {
                format!("`{name}` is a constant, not a function")
            } else {
                "declare it (a prototype is enough when it is defined later or in another file)"
                    .to_string()
            });
            self.diag(d);
            return (Ty::ERROR, Qual::Uniform);
        };
        let sigs: Vec<&crate::overload::Sig> = cands.iter().map(|c| &c.sig).collect();
        let control = self.control();
        let arg_list: Vec<String> = infos
            .iter()
            .map(|a| {
                if a.is_string {
                    "string".into()
                } else {
                    format!("{} {}", a.qual, a.ty)
                }
            })
            .collect();
        match resolve(&sigs, &infos) {
            Resolution::Chosen(i, v) => {
                let Some(c) = cands.get(i) else {
                    return (Ty::ERROR, Qual::Uniform);
                };
                // literal arguments take the parameter's type
                for (p, a) in c.sig.params.iter().zip(args) {
                    if let crate::overload::ParamTy::Concrete { ty, .. } = p {
                        self.coerce_literal(*a, ty);
                        if matches!(ty.base, Base::Fixed(_)) {
                            self.arg_stores.push((*a, ty.clone()));
                        }
                    } else if let (crate::overload::ParamTy::GenericFixed { .. }, Some(g)) =
                        (p, v.generic)
                    {
                        self.coerce_literal(*a, &Ty::fixed(g));
                    }
                }
                self.calls.insert(
                    e,
                    CallInfo {
                        callee: c.callee,
                        display: c.display.clone(),
                        varying_control: control.is_some(),
                    },
                );
                self.after_call(e, name, args, c, control.is_some());
                (v.ret_ty, v.ret_qual)
            }
            Resolution::NoViable(fails) => {
                let mut d = BodyDiag::error(
                    "E0301",
                    Anchor::Expr(e),
                    format!("no overload of `{name}` takes ({})", arg_list.join(", ")),
                )
                .label(format!("{} candidate(s), none viable", cands.len()));
                for (i, why) in fails {
                    if let Some(c) = cands.get(i) {
                        if let Callee::Fn(loc) = c.callee
                            && Some(loc.file) != self.env_prelude()
                        {
                            d = d.with_item(loc, format!("candidate: {why}"));
                        }
                        d = d.note(format!("candidate `{}`: {why}", c.display));
                    }
                }
                d = d.help("change the arguments to match one candidate (a cast converts between float and fixed formats)");
                self.diag(d);
                // an unknown result: no uniform/varying errors follow from it
                (Ty::ERROR, Qual::Uniform)
            }
            Resolution::Ambiguous(tied) => {
                let mut d = BodyDiag::error(
                    "E0302",
                    Anchor::Expr(e),
                    format!("the call of `{name}` is ambiguous"),
                )
                .label(format!(
                    "{} candidates fit equally well for ({})",
                    tied.len(),
                    arg_list.join(", ")
                ));
                for i in tied {
                    if let Some(c) = cands.get(i) {
                        if let Callee::Fn(loc) = c.callee
                            && Some(loc.file) != self.env_prelude()
                        {
                            d = d.with_item(loc, "one of the tied candidates");
                        }
                        d = d.note(format!("tied: `{}`", c.display));
                    }
                }
                d = d.help("cast an argument so that one candidate fits better on it");
                self.diag(d);
                // an unknown result: no uniform/varying errors follow from it
                (Ty::ERROR, Qual::Uniform)
            }
        }
    }

    fn env_prelude(&self) -> Option<crate::db::SourceFile> {
        self.env.prelude_file
    }

    fn after_call(
        &mut self,
        e: ExprId,
        name: &str,
        args: &[ExprId],
        c: &crate::env::Candidate,
        varying_control: bool,
    ) {
        match c.callee {
            Callee::Intrinsic(i) if i.is_light_loop() => {
                self.facts.light_loop_calls.push(e);
                if let Some(k) = self.sig.kind
                    && k != ShadingKind::Surface
                {
                    self.diag(
                        BodyDiag::error("E0412", Anchor::Expr(e), format!("`{name}` is not available in a {} function", k.as_str()))
                            .label("a light-loop function")
                            .help("diffuse, specular and phong sum over the lights reaching a surface point: call them in surfaces (or functions surfaces call)"),
                    );
                } else if self.illuminance_depth > 0 || self.in_loop() {
                    let place = if self.illuminance_depth > 0 {
                        "an `illuminance` body"
                    } else {
                        "a loop"
                    };
                    self.diag(
                        BodyDiag::error("E0412", Anchor::Expr(e), format!("`{name}` inside {place}"))
                            .label("this would make another pass over the lights")
                            .help("light-loop functions join the surface's one pass over the lights: call them outside loops and `illuminance`"),
                    );
                }
            }
            Callee::Intrinsic(Intrinsic::Printf) | Callee::Intrinsic(_) => {}
            Callee::Fn(loc) => {
                if let Some(k) = c.kind {
                    let ok =
                        k == ShadingKind::Surface && self.sig.kind == Some(ShadingKind::Surface);
                    if !ok {
                        self.diag(
                            BodyDiag::error("E0309", Anchor::Expr(e), format!("the {} function `{name}` cannot be called here", k.as_str()))
                                .with_item(loc, "declared here")
                                .help("shading functions are called by the pipeline; only a surface may call another surface"),
                        );
                    }
                }
                self.facts.calls.push(CallFact {
                    callee: loc,
                    expr: e,
                    varying_control,
                    repeated: self.in_loop() || self.illuminance_depth > 0,
                });
                if loc == self.sig.loc {
                    self.self_call(e, args);
                }
            }
        }
    }

    /// Warns for self-recursion with unchanged arguments (the language text's
    /// factorial).
    fn self_call(&mut self, e: ExprId, args: &[ExprId]) {
        let body = self.body;
        let params: Vec<LocalId> = body
            .params
            .iter()
            .copied()
            .filter(|p| {
                !(self.sig.kind.is_some()
                    && body.local(*p).is_some_and(|l| rc_param(&l.name).is_some()))
            })
            .collect();
        if args.len() != params.len() || args.is_empty() {
            return;
        }
        let unchanged = args.iter().zip(&params).all(|(a, p)| {
            matches!(body.expr(body.unparen(*a)), Expr::Local(l) if l == p)
                && !assigned_anywhere(body, *p)
        });
        if unchanged {
            self.diag(
                BodyDiag::warning(
                    "W0405",
                    Anchor::Expr(e),
                    format!("`{}` calls itself with the same arguments", self.sig.name),
                )
                .label("this call repeats the current one: if it is reached, it never ends")
                .help("pass changed arguments (e.g. `n - 1`)"),
            );
        }
    }
}

fn assigned_anywhere(body: &Body, l: LocalId) -> bool {
    fn root(body: &Body, e: ExprId) -> Option<LocalId> {
        match body.expr(e) {
            Expr::Local(x) => Some(*x),
            Expr::Index { base, .. } => root(body, *base),
            Expr::Paren(i) => root(body, *i),
            _ => None,
        }
    }
    body.exprs.iter().any(|e| match e {
        Expr::Assign { lhs, .. } | Expr::IncDec { expr: lhs, .. } => root(body, *lhs) == Some(l),
        _ => false,
    })
}

/// Calls `f` on every direct child expression.
pub fn for_each_child(e: &Expr, mut f: impl FnMut(ExprId)) {
    match e {
        Expr::Missing
        | Expr::Number(_)
        | Expr::String(_)
        | Expr::Local(_)
        | Expr::Global(_)
        | Expr::Einstein(_) => {}
        Expr::Unary { expr, .. }
        | Expr::IncDec { expr, .. }
        | Expr::Cast { expr, .. }
        | Expr::Paren(expr) => f(*expr),
        Expr::Binary { lhs, rhs, .. }
        | Expr::Assign { lhs, rhs, .. }
        | Expr::Comma { lhs, rhs } => {
            f(*lhs);
            f(*rhs);
        }
        Expr::Ternary { cond, then, els } => {
            f(*cond);
            f(*then);
            f(*els);
        }
        Expr::Call { args, .. } => args.iter().for_each(|a| f(*a)),
        Expr::BadCall { callee, args } => {
            f(*callee);
            args.iter().for_each(|a| f(*a));
        }
        Expr::Index { base, index } => {
            f(*base);
            f(*index);
        }
        Expr::InlineArray(items) => items.iter().for_each(|a| f(*a)),
    }
}

/// The `*` products between two arrays with a color operand under `e`.
fn find_color_dots(inf: &Infer<'_>, e: ExprId, out: &mut Vec<(ExprId, String)>) {
    let body = inf.body;
    if let Expr::Binary {
        op: BinOp::Mul,
        lhs,
        rhs,
    } = body.expr(e)
    {
        let arr = |x: ExprId| inf.expr_ty.get(x.index()).is_some_and(|t| t.0.is_array());
        if arr(*lhs)
            && arr(*rhs)
            && inf.expr_ty.get(e.index()).is_some_and(|t| !t.0.is_error())
            && let Some(what) = [*lhs, *rhs].into_iter().find_map(|x| inf.color_source(x))
        {
            out.push((e, what));
        }
    }
    for_each_child(body.expr(e), |c| find_color_dots(inf, c, out));
}

/// Whether control can reach the end of `s` (fall through to what follows).
pub fn completes(body: &Body, s: StmtId) -> bool {
    match body.stmt(s) {
        Stmt::Return(_) | Stmt::Break | Stmt::Continue => false,
        Stmt::Block(stmts) => stmts.iter().all(|st| completes(body, *st)),
        Stmt::If {
            then, els: Some(e), ..
        } => completes(body, *then) || completes(body, *e),
        // a loop whose condition is a nonzero constant ends only by a `break`
        // of its own (a `return` inside leaves the function)
        Stmt::While { cond, body: b } if constant_truth(body, *cond) == Some(true) => {
            breaks_out(body, *b)
        }
        Stmt::For { cond, body: b, .. }
            if cond.is_none_or(|c| constant_truth(body, c) == Some(true)) =>
        {
            breaks_out(body, *b)
        }
        // `do … until (0)` never stops by its condition
        Stmt::DoUntil { body: b, cond } if constant_truth(body, *cond) == Some(false) => {
            breaks_out(body, *b)
        }
        // the body runs at least once: if it always leaves the function, so does
        // the loop
        Stmt::DoUntil { body: b, .. } => {
            completes(body, *b) || breaks_out(body, *b) || continues(body, *b)
        }
        _ => true,
    }
}

/// The value of a condition that is a number literal (in parentheses or not):
/// `Some(true)` for nonzero.
fn constant_truth(body: &Body, e: ExprId) -> Option<bool> {
    match body.expr(body.unparen(e)) {
        Expr::Number(n) => n
            .trim_end_matches(['f', 'F'])
            .parse::<f64>()
            .ok()
            .map(|v| v != 0.0),
        _ => None,
    }
}

/// Whether a `break` in `s` leaves the loop `s` is the body of (not one of a
/// nested loop).
fn breaks_out(body: &Body, s: StmtId) -> bool {
    loop_exit(body, s, &|st| matches!(st, Stmt::Break))
}

/// Whether a `continue` in `s` belongs to the loop `s` is the body of.
fn continues(body: &Body, s: StmtId) -> bool {
    loop_exit(body, s, &|st| matches!(st, Stmt::Continue))
}

fn loop_exit(body: &Body, s: StmtId, is_exit: &dyn Fn(&Stmt) -> bool) -> bool {
    let st = body.stmt(s);
    if is_exit(st) {
        return true;
    }
    match st {
        Stmt::Block(stmts) => stmts.iter().any(|x| loop_exit(body, *x, is_exit)),
        Stmt::If { then, els, .. } => {
            loop_exit(body, *then, is_exit) || els.is_some_and(|e| loop_exit(body, e, is_exit))
        }
        Stmt::Light { body: b, .. } => loop_exit(body, *b, is_exit),
        // a nested loop's own `break` and `continue` are its own
        _ => false,
    }
}
