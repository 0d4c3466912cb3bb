//! Statements: control flow and which of it is varying, loops, `return`, the
//! light statements (`illuminance`, `illuminate`, `solar`), and whether a
//! statement can complete.

use super::{BodyInference, LoopFrame, VaryingControl, VaryingReason};
use crate::diag::{Anchor, BodyDiag};
use crate::hir::{Body, Expr, ExprId, LightStmt, ShadingKind, Stmt, StmtId};
use crate::ty::{Qual, Ty};

impl BodyInference<'_> {
    pub(super) fn varying_control(&self) -> Option<VaryingControl> {
        if let Some(c) = self.control_stack.last() {
            return Some(c.clone());
        }
        if let Some(c) = self.loops.iter().rev().find_map(|l| l.taint.clone()) {
            return Some(c);
        }
        self.function_taint.clone()
    }

    pub(super) fn in_loop(&self) -> bool {
        !self.loops.is_empty()
    }

    // ---- statements ----

    /// Walks statement `s`. The names it declares go out of scope after it, as
    /// lowering scopes them: a branch or a loop body is a scope of its own, a
    /// `for` loop's initializer is in scope to the end of the loop.
    pub(super) fn stmt(&mut self, s: StmtId) {
        let in_scope = self.in_scope.len();
        self.stmt_in_scope(s);
        self.in_scope.truncate(in_scope);
    }

    /// Walks statement `s`, leaving the names it declares in scope (for the
    /// statements of a block, and a `for` loop's initializer).
    fn stmt_in_scope(&mut self, s: StmtId) {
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
                    // a name is in scope after its own initializer
                    self.in_scope.push(l);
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
                    if matches!(body.stmt(st), Stmt::Decl(_)) {
                        self.stmt_in_scope(st);
                    } else {
                        self.stmt(st);
                    }
                    if reachable && !completes(body, st) {
                        reachable = false;
                    }
                }
            }
            Stmt::If { cond, then, els } => {
                let (ct, cq) = self.expr(cond);
                self.check_condition(cond, &ct, "an `if`");
                let pushed = if cq == Qual::Varying {
                    let from = self.varying_reason(cond);
                    self.control_stack.push(VaryingControl {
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
                    self.control_stack.pop();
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
                    self.stmt_in_scope(i);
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
                } else if let Some(ctl) = self.varying_control() {
                    let c = VaryingControl {
                        at: Anchor::Stmt(s),
                        what: if word == "break" {
                            "this `break` is taken under varying control"
                        } else {
                            "this `continue` is taken under varying control"
                        },
                        from: Some(VaryingReason::Control(Box::new(ctl))),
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
            Stmt::Return(value) => self.return_stmt(s, value),
            Stmt::Light {
                kind,
                args,
                body: b,
            } => self.light_stmt(s, kind, &args, b),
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

    pub(super) fn check_condition(&mut self, cond: ExprId, ty: &Ty, what: &str) {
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

    pub(super) fn loop_cond(&mut self, cond: ExprId) {
        // the condition and increment run for the whole loop: iteration taint does
        // not reach them
        let saved: Vec<Option<VaryingControl>> =
            self.loops.iter_mut().map(|l| l.taint.take()).collect();
        let (ct, cq) = self.expr(cond);
        for (l, t) in self.loops.iter_mut().zip(saved) {
            l.taint = t;
        }
        self.check_condition(cond, &ct, "a loop");
        if cq == Qual::Varying {
            let why = self.varying_reason(cond);
            let mut d = BodyDiag::error("E0203", Anchor::Expr(cond), "a loop condition must be uniform")
                .label("this condition is varying")
                .help("loop conditions decide for all pixels at once: compute them from uniform values, and test the varying value with an `if` (and `break`) inside the loop");
            d = self.explain_varying(d, why.as_ref());
            self.diag(d);
        }
    }

    pub(super) fn loop_body(&mut self, id: StmtId, b: StmtId, step: Option<ExprId>) {
        let exit = self.loop_exit.get(&id).cloned();
        let pushed = if let Some(c) = exit {
            self.control_stack.push(c);
            true
        } else {
            false
        };
        self.loops.push(LoopFrame { id, taint: None });
        self.stmt(b);
        if let Some(l) = self.loops.last_mut() {
            l.taint = None;
        }
        if pushed {
            self.control_stack.pop();
        }
        if let Some(st) = step {
            self.expr(st);
        }
        self.loops.pop();
    }

    pub(super) fn return_stmt(&mut self, s: StmtId, value: Option<ExprId>) {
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
                        let why = self.varying_reason(v);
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
                        d = self.explain_varying(d, why.as_ref());
                        self.diag(d);
                    } else if let Some(ctl) = self.varying_control()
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
                        d = self.explain_varying(d, Some(&VaryingReason::Control(Box::new(ctl))));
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
        if let Some(ctl) = self.varying_control() {
            let c = VaryingControl {
                at: Anchor::Stmt(s),
                what: "this `return` is taken under varying control",
                from: Some(VaryingReason::Control(Box::new(ctl))),
            };
            let ids: Vec<StmtId> = self.loops.iter().map(|l| l.id).collect();
            for id in ids {
                if let std::collections::hash_map::Entry::Vacant(v) = self.loop_exit.entry(id) {
                    v.insert(c.clone());
                    self.changed = true;
                }
            }
            self.function_taint.get_or_insert(c);
        }
    }

    pub(super) fn light_stmt(&mut self, s: StmtId, kind: LightStmt, args: &[ExprId], b: StmtId) {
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
        self.control_stack.push(VaryingControl {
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
            self.illuminate_depth += 1;
        }
        self.stmt(b);
        self.control_stack.pop();
        if is_illum {
            self.illuminance_depth -= 1;
        } else {
            self.illuminate_depth -= 1;
        }
    }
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
