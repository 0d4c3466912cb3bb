//! Uniform/varying at stores, and why: how a local written without a
//! qualifier becomes varying, the errors for stores into uniform locals, and the
//! chain of reasons a diagnostic shows for a varying value.

use std::collections::BTreeSet;

use super::{BodyInference, VaryingOrigin, VaryingReason, for_each_child};
use crate::diag::{Anchor, BodyDiag};
use crate::env::Callee;
use crate::hir::{Expr, ExprId, LocalId};
use crate::ty::Qual;

impl BodyInference<'_> {
    /// Where the varying-ness of expression `e` comes from.
    pub(super) fn varying_reason(&self, e: ExprId) -> Option<VaryingReason> {
        let (_, q) = self.expr_ty.get(e.index())?;
        if *q != Qual::Varying {
            return None;
        }
        match self.body.expr(e) {
            Expr::Local(l) => Some(VaryingReason::Local(*l)),
            Expr::Call { callee, args, .. } => {
                if let Some(info) = self.calls.get(&e)
                    && let Callee::Intrinsic(i) = info.callee
                    && i.is_light_loop()
                {
                    return Some(VaryingReason::Call(e, callee.clone()));
                }
                args.iter()
                    .find_map(|a| self.varying_reason(*a))
                    .or_else(|| Some(VaryingReason::Call(e, callee.clone())))
            }
            other => {
                let mut found = None;
                for_each_child(other, |c| {
                    if found.is_none() {
                        found = self.varying_reason(c);
                    }
                });
                found
            }
        }
    }

    /// Adds the chain of reasons to `d`: labels, and a note naming the chain.
    pub(super) fn explain_varying(&self, mut d: BodyDiag, why: Option<&VaryingReason>) -> BodyDiag {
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
                VaryingReason::Call(e, name) => {
                    d = d.with(
                        Anchor::Expr(e),
                        format!("`{name}` returns a varying value here"),
                    );
                    chain.push(format!("the call of `{name}`"));
                }
                VaryingReason::Control(c) => {
                    d = d.with(c.at, c.what);
                    chain.push(c.what.trim_start_matches("this ").to_string());
                    cur = c.from.clone();
                }
                VaryingReason::Local(l) => {
                    if !seen.insert(l) {
                        break;
                    }
                    let name = self.local_name(l);
                    let is_param = self.body.local(l).is_some_and(|x| x.param.is_some());
                    match self.varying_origin.get(l.index()).cloned().flatten() {
                        Some(VaryingOrigin::Written) => {
                            let what = if is_param { "parameter" } else { "variable" };
                            d = d.with(
                                Anchor::LocalName(l),
                                format!("`{name}` is a varying {what}"),
                            );
                            chain.push(format!("varying {what} `{name}`"));
                        }
                        Some(VaryingOrigin::RenderingContext) => {
                            d = d.with(
                                Anchor::LocalName(l),
                                format!("`{name}` is part of the pixel's rendering context: always varying"),
                            );
                            chain.push(format!("rendering-context parameter `{name}`"));
                        }
                        Some(VaryingOrigin::Store { value, from }) => {
                            d = d.with(
                                Anchor::Expr(value),
                                format!("`{name}` (declared without a qualifier) becomes varying here: it is given a varying value"),
                            );
                            chain.push(format!("`{name}`"));
                            cur = from;
                        }
                        Some(VaryingOrigin::Control { value, ctl: c }) => {
                            d = d.with(
                                Anchor::Expr(value),
                                format!("`{name}` (declared without a qualifier) becomes varying here: it is assigned under varying control flow"),
                            );
                            chain.push(format!("`{name}`"));
                            cur = Some(VaryingReason::Control(Box::new(c)));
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

    pub(super) fn store(
        &mut self,
        l: LocalId,
        value: ExprId,
        vq: Qual,
        value_for_origin: Option<ExprId>,
    ) {
        let i = l.index();
        self.stored[i] = true;
        let control = self.varying_control();
        match self.written_qual.get(i).copied().flatten() {
            Some(Qual::Varying) => {}
            Some(Qual::Uniform) => {
                let name = self.local_name(l);
                if vq == Qual::Varying {
                    let why = self.varying_reason(value);
                    let mut d = BodyDiag::error("E0201", Anchor::Expr(value), format!("cannot store a varying value in uniform `{name}`"))
                        .label("this value is varying")
                        .with(Anchor::LocalName(l), format!("`{name}` is uniform"))
                        .help(format!(
                            "declare `{name}` varying (or without a qualifier, to let it be inferred), or compute the value from uniform values only"
                        ));
                    d = self.explain_varying(d, why.as_ref());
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
                    d = self.explain_varying(d, Some(&VaryingReason::Control(Box::new(c))));
                    self.diag(d);
                }
            }
            None => {
                if self.local_qual[i] == Qual::Varying {
                    return;
                }
                if vq == Qual::Varying {
                    self.local_qual[i] = Qual::Varying;
                    self.varying_origin[i] = Some(VaryingOrigin::Store {
                        value: value_for_origin.unwrap_or(value),
                        from: self.varying_reason(value),
                    });
                    self.changed = true;
                } else if let Some(c) = control {
                    self.local_qual[i] = Qual::Varying;
                    self.varying_origin[i] = Some(VaryingOrigin::Control {
                        value: value_for_origin.unwrap_or(value),
                        ctl: c,
                    });
                    self.changed = true;
                }
            }
        }
    }
}
