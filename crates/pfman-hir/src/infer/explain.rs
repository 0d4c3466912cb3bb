//! Uniform/varying at stores, and why: how a local written without a
//! qualifier becomes varying, the errors for stores into uniform locals, and the
//! chain of reasons a diagnostic shows for a varying value.

use std::collections::BTreeSet;

use super::{Infer, Origin, Why, for_each_child};
use crate::diag::{Anchor, BodyDiag};
use crate::env::Callee;
use crate::hir::{Expr, ExprId, LocalId};
use crate::ty::Qual;

impl Infer<'_> {
    /// Where the varying-ness of expression `e` comes from.
    pub(super) fn why(&self, e: ExprId) -> Option<Why> {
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
    pub(super) fn explain(&self, mut d: BodyDiag, why: Option<&Why>) -> BodyDiag {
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

    pub(super) fn store(
        &mut self,
        l: LocalId,
        value: ExprId,
        vq: Qual,
        value_for_origin: Option<ExprId>,
    ) {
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
}
