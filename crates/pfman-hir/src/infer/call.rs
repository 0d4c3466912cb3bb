//! Calls: overload resolution, the rules a callee imposes where it is called
//! (light-loop functions, shading functions), the call facts the whole-program
//! checks read, and self-recursion with unchanged arguments.

use super::{BodyInference, CallFact, CallInfo};
use crate::diag::{Anchor, BodyDiag};
use crate::env::{Callee, rc_param};
use crate::hir::{Body, Expr, ExprId, LocalId, ShadingKind};
use crate::intrinsics::Intrinsic;
use crate::overload::{ArgInfo, Resolution, resolve};
use crate::ty::{Base, Qual, Ty};

impl BodyInference<'_> {
    pub(super) fn call(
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
                lits: self.literals_of(*a),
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
        let control = self.varying_control();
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

    pub(super) fn env_prelude(&self) -> Option<crate::db::SourceFile> {
        self.env.prelude_file
    }

    pub(super) fn after_call(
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
    pub(super) fn self_call(&mut self, e: ExprId, args: &[ExprId]) {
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
