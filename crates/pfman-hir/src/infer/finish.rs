//! The end of inference: the rules that need the whole body typed (names of
//! typedefs, unused values, a missing result, uniform extern functions, Einstein
//! summation, the color-product lint, fixed-point store ranges), and the
//! [`InferenceResult`] they complete.

use std::collections::BTreeMap;

use super::{BodyInference, InferenceResult, completes, for_each_child};
use crate::diag::{Anchor, BodyDiag};
use crate::einstein::EinsteinInfo;
use crate::hir::{BinOp, Expr, ExprId, LocalId, Stmt};
use crate::ty::{Base, Qual, Ty};

impl BodyInference<'_> {
    pub(super) fn finish(mut self) -> InferenceResult {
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
            for (i, q) in self.local_qual.iter().enumerate() {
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
            .zip(self.local_qual.iter().copied())
            .collect();
        let einstein = self.statement_rules(&local_types);
        InferenceResult {
            expr_types: self.expr_ty,
            local_types,
            local_inferred: self.written_qual.iter().map(Option::is_none).collect(),
            calls: self.calls,
            diagnostics: self.diags,
            facts: self.facts,
            ops: self.ops,
            einstein,
        }
    }

    /// The statement roots of the body: (target of the assignment, value, root).
    pub(super) fn statement_roots(&self) -> Vec<(Option<ExprId>, ExprId, ExprId)> {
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
    pub(super) fn statement_rules(
        &mut self,
        local_types: &[(Ty, Qual)],
    ) -> BTreeMap<ExprId, EinsteinInfo> {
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
            // an automatic format is chosen to hold its range (R-AUTO-5)
            if f.is_auto() {
                continue;
            }
            // a literal store is checked by the literal rules
            if self.literals_of(value).is_some() {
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
                let holds = crate::range::format_range(f);
                warns.push(
                    BodyDiag::warning("W0502", Anchor::Expr(value), format!("this increment does not fit {f} by itself: it lies in {r}, the format holds {holds}"))
                        .label(format!("in {r}"))
                        .help("stores saturate: widen the target's format, or scale the increment down"),
                );
            } else if !r.fits(f) && self.arg_stores.iter().any(|(a, _)| *a == value) {
                let holds = crate::range::format_range(f);
                warns.push(
                    BodyDiag::warning("W0502", Anchor::Expr(value), format!("this argument can overflow its {f} parameter: the value lies in {r}, the format holds {holds}"))
                        .label(format!("in {r}"))
                        .help("arguments are stored into the parameter's format and saturate: widen the parameter's format, or clamp the argument first"),
                );
            } else if !r.fits(f) {
                let holds = crate::range::format_range(f);
                warns.push(
                    BodyDiag::warning("W0502", Anchor::Expr(value), format!("this store into {f} can overflow: the value lies in {r}, the format holds {holds}"))
                        .label(format!("in {r}"))
                        .help("stores saturate: widen the format, or clamp the value to the format's range first"),
                );
            }
        }
        self.diags.extend(warns);
        out
    }

    /// The Einstein rewrite of an assignment whose value multiplies colors.
    pub(super) fn color_fix(
        &self,
        lhs: Option<ExprId>,
        rhs: ExprId,
        root: ExprId,
    ) -> Option<String> {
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

    /// Whether `e` is a color: a color-valued rendering-context parameter, or the
    /// result of `ambient`, `diffuse`, `specular` or `phong`.
    pub(super) fn color_source(&self, e: ExprId) -> Option<String> {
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
}

/// The `*` products between two arrays with a color operand under `e`.
fn find_color_dots(inf: &BodyInference<'_>, e: ExprId, out: &mut Vec<(ExprId, String)>) {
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
