//! Lights: the light pass that runs each light's code and then the surface's
//! per-light work (fused `diffuse`/`specular`/`phong` sums, `illuminance`
//! bodies), the `illuminance`/`illuminate`/`solar` statements, and `ambient()`.

use std::collections::BTreeMap;

use pfman_hir::env::Callee;
use pfman_hir::hir::{Expr, ExprId, LightStmt, StmtId};
use pfman_hir::intrinsics::Intrinsic;
use pfman_sim::{BinOp, CmpOp, Field, Instr};

use super::{EmitResult, Emitter, Flow, LightCall, LightCone, LightWork};
use crate::E_BINDING;
use crate::value::{Base, Elem, Value, imm};

impl<'u> Emitter<'u> {
    /// Finds the light-loop calls of a statement's expressions, evaluates their
    /// arguments and runs one fused pass over the lights; their results wait in
    /// the memo.
    pub(super) fn prefetch_light_calls(&mut self, roots: &[ExprId]) -> EmitResult<()> {
        let body = &self.func().body;
        let inf = &self.func().inf;
        let mut calls = Vec::new();
        for r in roots {
            collect_light_calls(body, inf, *r, &mut calls);
        }
        if calls.is_empty() {
            return Ok(());
        }
        self.fused_pass(&calls)
    }

    pub(super) fn prefetch_one(&mut self, e: ExprId) -> EmitResult<()> {
        self.fused_pass(&[e])
    }

    pub(super) fn fused_pass(&mut self, calls: &[ExprId]) -> EmitResult<()> {
        let mut work = Vec::new();
        for &c in calls {
            let body = &self.func().body;
            let Expr::Call { args, .. } = body.expr(c).clone() else {
                continue;
            };
            let kind = self.func().inf.calls.get(&c).map(|i| i.callee);
            let mut vals = Vec::new();
            for a in &args {
                vals.push(self.expr(*a)?);
            }
            for v in &vals {
                for f in v.fields() {
                    self.mem.adopt(f.addr, "light-loop arguments");
                }
            }
            let mut it = vals.into_iter();
            let z = || Value::konst(Base::Float, 0.0);
            let lc = match kind {
                Some(Callee::Intrinsic(Intrinsic::Diffuse)) => LightCall::Diffuse {
                    n: it.next().unwrap_or_else(z),
                },
                Some(Callee::Intrinsic(Intrinsic::Specular)) => LightCall::Specular {
                    n: it.next().unwrap_or_else(z),
                    v: it.next().unwrap_or_else(z),
                    rough: it.next().unwrap_or_else(z),
                },
                Some(Callee::Intrinsic(Intrinsic::Phong)) => LightCall::Phong {
                    n: it.next().unwrap_or_else(z),
                    v: it.next().unwrap_or_else(z),
                    size: it.next().unwrap_or_else(z),
                },
                _ => continue,
            };
            // the accumulator starts at zero
            let acc: Vec<Field> = (0..3)
                .map(|_| self.var_field(Base::Float, "light accumulator"))
                .collect();
            for f in &acc {
                self.emit(Instr::Mov {
                    d: *f,
                    a: imm(0.0, Base::Float),
                });
            }
            work.push((
                c,
                lc,
                Value {
                    base: Base::Float,
                    dims: vec![3],
                    elems: acc.into_iter().map(Elem::F).collect(),
                },
            ));
        }
        let lw = LightWork {
            calls: work
                .iter()
                .map(|(_, lc, acc)| (lc.clone(), acc.clone()))
                .collect(),
            body: None,
            cone: None,
        };
        self.light_pass(lw)?;
        for (c, lc, acc) in work {
            let args: Vec<Value> = match lc {
                LightCall::Diffuse { n } => vec![n],
                LightCall::Specular { n, v, rough } => vec![n, v, rough],
                LightCall::Phong { n, v, size } => vec![n, v, size],
            };
            for a in args {
                for f in a.fields() {
                    self.mem.free(f.addr);
                }
            }
            let key = (self.cur_id(), c);
            self.memo.insert(key, acc);
        }
        Ok(())
    }

    /// Runs every non-ambient light once with `work` to do under its mask.
    pub(crate) fn light_pass(&mut self, work: LightWork) -> EmitResult<()> {
        let lights = self.lights.clone();
        let saved = self.light_work.replace(work);
        let surface = self.cur;
        let mut result = Ok(());
        for (li, (unit, args)) in lights.into_iter().enumerate() {
            if unit.is_ambient_light() {
                continue;
            }
            self.cur_light = Some(li);
            let Some(fd) = unit.funcs.get(&unit.root) else {
                continue;
            };
            self.light_runs += 1;
            self.light_surface = Some(surface);
            let cl: Vec<Field> = (0..3)
                .map(|_| self.var_field(Base::Float, "px_rc_cl"))
                .collect();
            let l: Vec<Field> = (0..3)
                .map(|_| self.var_field(Base::Float, "px_rc_l (light)"))
                .collect();
            let old_l = self.ctx.insert(
                "px_rc_l".into(),
                Value {
                    base: Base::Float,
                    dims: vec![3],
                    elems: l.iter().map(|f| Elem::F(*f)).collect(),
                },
            );
            let old_cl = self.ctx.insert(
                "px_rc_cl".into(),
                Value {
                    base: Base::Float,
                    dims: vec![3],
                    elems: cl.iter().map(|f| Elem::F(*f)).collect(),
                },
            );
            let was = std::mem::replace(&mut self.in_light, true);
            let r = self.run_function(unit, fd, Vec::new(), &args);
            self.in_light = was;
            restore_ctx(&mut self.ctx, "px_rc_l", old_l);
            restore_ctx(&mut self.ctx, "px_rc_cl", old_cl);
            for f in cl.iter().chain(l.iter()) {
                self.mem.free(f.addr);
            }
            match r {
                Ok(v) => self.release(&v),
                Err(d) => {
                    result = Err(d);
                    break;
                }
            }
        }
        self.light_surface = None;
        self.cur_light = None;
        self.light_work = saved;
        result
    }

    /// At the end of a light's `illuminate`/`solar` body (its cone mask on): the
    /// surface's per-light work, with L toward the light and Cl bound.
    pub(super) fn per_light_work(&mut self) -> EmitResult<()> {
        // the surface's work, not the light's code
        let was = std::mem::replace(&mut self.in_light, false);
        let r = self.per_light_work_in();
        self.in_light = was;
        r
    }

    pub(super) fn per_light_work_in(&mut self) -> EmitResult<()> {
        let Some(work) = self.light_work.take() else {
            return Ok(());
        };
        let l_light = self.ctx.get("px_rc_l").cloned();
        let cl = self.ctx.get("px_rc_cl").cloned();
        let (Some(l_light), Some(cl)) = (l_light, cl) else {
            self.light_work = Some(work);
            return Ok(());
        };
        // surface L = −(light's L)
        let l = self.map1(&l_light, Base::Float, |em, x, b| em.neg(x, b, Base::Float));
        let ln = self.normalize(&l);
        for (call, acc) in &work.calls {
            let contrib = self.light_term(call, &ln)?;
            // acc += Cl * contrib (componentwise)
            for k in 0..3 {
                let p = self.arith(
                    BinOp::Mul,
                    cl.elems.get(k).copied().unwrap_or(Elem::K(0.0)),
                    cl.base,
                    contrib,
                    Base::Float,
                    Base::Float,
                );
                let Some(Elem::F(a)) = acc.elems.get(k).copied() else {
                    continue;
                };
                let s = self.arith(
                    BinOp::Add,
                    Elem::F(a),
                    Base::Float,
                    p,
                    Base::Float,
                    Base::Float,
                );
                self.store_elem(a, s, Base::Float);
                self.release_elem(s);
                self.release_elem(p);
            }
            self.release_elem(contrib);
        }
        if let Some((sf, stmt)) = work.body {
            let cone_save = match &work.cone {
                Some((axis, ang, ab)) => {
                    let save = self.en_save("saved enable (illuminance cone)");
                    let an = self.normalize(axis);
                    let d = self.dot(&ln, &an);
                    let c = self.cos_elem(*ang, *ab);
                    let inside = self.cmp_elem(CmpOp::Ge, d, Base::Float, c, Base::Float);
                    let t = self.materialize(inside, Base::BOOL);
                    self.emit(Instr::EnAnd { f: t });
                    for x in [d, c, inside] {
                        self.release_elem(x);
                    }
                    self.release(&an);
                    Some(save)
                }
                None => None,
            };
            // the illuminance body, in the surface's frame, with L and Cl bound
            let here = self.cur;
            self.cur = sf;
            let fd = self.func();
            let mut saved = Vec::new();
            for (pi, &lid) in fd.body.params.iter().enumerate() {
                let name = fd.sig.params.get(pi).map(|p| p.name.as_str());
                let v = match name {
                    Some("px_rc_l") => Some(l.clone()),
                    Some("px_rc_cl") => Some(cl.clone()),
                    _ => None,
                };
                if let Some(v) = v {
                    saved.push((lid, self.frame().locals.get(lid.index()).cloned().flatten()));
                    self.set_local(lid, v, false);
                }
            }
            self.vdepth += 1;
            let r = self.stmt(stmt);
            self.vdepth -= 1;
            for (lid, old) in saved {
                if let Some(slot) = self.frame_mut().locals.get_mut(lid.index()) {
                    *slot = old;
                }
            }
            self.cur = here;
            if let Some(save) = cone_save {
                self.en_restore(save);
            }
            r?;
        }
        self.release(&ln);
        self.release(&l);
        self.light_work = Some(work);
        Ok(())
    }

    pub(super) fn stmt_light(
        &mut self,
        s: StmtId,
        kind: LightStmt,
        args: &[ExprId],
        body: StmtId,
    ) -> EmitResult<Flow> {
        let mut vals = Vec::new();
        for a in args {
            vals.push(self.expr(*a)?);
        }
        match kind {
            LightStmt::Illuminance => {
                // the surface side: one pass over the lights with this body
                let cone = if vals.len() == 3 {
                    let axis = self.broadcast(vals[1].clone(), 3);
                    let ang = vals[2].elems.first().copied().unwrap_or(Elem::K(0.0));
                    Some((axis, ang, vals[2].base))
                } else {
                    None
                };
                let lw = LightWork {
                    calls: Vec::new(),
                    body: Some((self.cur, body)),
                    cone,
                };
                let r = self.light_pass(lw);
                for v in &vals {
                    self.release(v);
                }
                r?;
                let _ = s;
                Ok(Flow::Normal)
            }
            LightStmt::Illuminate | LightStmt::Solar => {
                let is_solar = kind == LightStmt::Solar;
                if is_solar && vals.is_empty() {
                    // an ambient light: the body runs everywhere
                    return self.stmt(body);
                }
                let Some(lv) = self.ctx.get("px_rc_l").cloned() else {
                    return self.stmt(body);
                };
                // a cone known on the host: recorded, and omitted whole when
                // the caller decided it reaches none of the stream's pixels
                if !is_solar && vals.len() == 3 && self.host_cone(&vals) {
                    for v in &vals {
                        self.release(v);
                    }
                    return Ok(Flow::Normal);
                }
                // px_rc_l: from the light to the point (illuminate) or the axis
                // (solar, which needs no position)
                let dir = if is_solar {
                    vals.first()
                        .cloned()
                        .unwrap_or(Value::konst(Base::Float, 0.0))
                } else {
                    let Some(p) = self.ctx_value("px_rc_p") else {
                        return Err(self.err_stmt(
                            E_BINDING,
                            "a light needs the surface position px_rc_p in the rendering context"
                                .into(),
                            s,
                        ));
                    };
                    let from = vals
                        .first()
                        .cloned()
                        .unwrap_or(Value::konst(Base::Float, 0.0));
                    let from = self.broadcast(from, 3);
                    let mut el = Vec::new();
                    for k in 0..3 {
                        el.push(self.arith(
                            BinOp::Sub,
                            p.elems.get(k).copied().unwrap_or(Elem::K(0.0)),
                            p.base,
                            from.elems.get(k).copied().unwrap_or(Elem::K(0.0)),
                            from.base,
                            Base::Float,
                        ));
                    }
                    Value {
                        base: Base::Float,
                        dims: vec![3],
                        elems: el,
                    }
                };
                let dir = self.broadcast(dir, 3);
                for (d, x) in lv.fields().zip(dir.elems.iter()) {
                    self.store_elem(d, *x, dir.base);
                }
                self.release(&dir);
                // the cone test becomes an enable mask
                let save = self.en_save("saved enable (light cone)");
                if !is_solar && vals.len() == 3 {
                    let axis = self.broadcast(vals[1].clone(), 3);
                    let ang = vals[2].elems.first().copied().unwrap_or(Elem::K(0.0));
                    let an = self.normalize(&axis);
                    let ln = self.normalize(&lv);
                    let d = self.dot(&ln, &an);
                    let c = self.cos_elem(ang, vals[2].base);
                    let inside = self.cmp_elem(CmpOp::Ge, d, Base::Float, c, Base::Float);
                    let t = self.materialize(inside, Base::BOOL);
                    self.emit(Instr::EnAnd { f: t });
                    for x in [d, c, inside] {
                        self.release_elem(x);
                    }
                    self.release(&an);
                    self.release(&ln);
                }
                for v in &vals {
                    self.release(v);
                }
                // the host asks whether any pixel is in the cone: a region the
                // cone misses skips the light's body and the surface's work
                let skip = (!is_solar && vals.len() == 3).then(|| {
                    self.emit(Instr::SkipNone { n: 0 });
                    self.out.len() - 1
                });
                self.vdepth += 1;
                let r = self.stmt(body);
                let r = r.and_then(|f| {
                    self.per_light_work()?;
                    Ok(f)
                });
                self.vdepth -= 1;
                self.patch_skip(skip);
                self.en_restore(save);
                r?;
                Ok(Flow::Normal)
            }
        }
    }

    /// Records the cone of an `illuminate(from, axis, angle)` whose values are
    /// all host constants (once per light and cone); whether the caller asked
    /// for this light to be omitted.
    fn host_cone(&mut self, vals: &[Value]) -> bool {
        let Some(light) = self.cur_light else {
            return false;
        };
        let three = |v: &Value| -> Option<[f64; 3]> {
            let k: Vec<f64> = v.elems.iter().map(|e| e.konst()).collect::<Option<_>>()?;
            match k.as_slice() {
                [x] => Some([*x; 3]),
                [x, y, z] => Some([*x, *y, *z]),
                _ => None,
            }
        };
        let (Some(from), Some(axis), Some(angle)) = (
            three(&vals[0]),
            three(&vals[1]),
            vals[2].elems.first().and_then(|e| e.konst()),
        ) else {
            return false;
        };
        let cone = LightCone {
            light,
            from,
            axis,
            angle,
        };
        if !self.cones.contains(&cone) {
            self.cones.push(cone);
        }
        let omit = self.omit_lights.contains(&light);
        if omit && !self.omitted.contains(&light) {
            self.omitted.push(light);
        }
        omit
    }

    /// `ambient()`: the sum of the ambient lights' colors.
    pub(crate) fn ambient(&mut self) -> EmitResult<Value> {
        let lights = self.lights.clone();
        let mut acc: Option<Value> = None;
        for (unit, args) in lights {
            if !unit.is_ambient_light() {
                continue;
            }
            let Some(fd) = unit.funcs.get(&unit.root) else {
                continue;
            };
            self.light_runs += 1;
            let cl: Vec<Field> = (0..3)
                .map(|_| self.var_field(Base::Float, "px_rc_cl (ambient)"))
                .collect();
            for f in &cl {
                self.emit(Instr::Mov {
                    d: *f,
                    a: imm(0.0, Base::Float),
                });
            }
            let old = self.ctx.insert(
                "px_rc_cl".into(),
                Value {
                    base: Base::Float,
                    dims: vec![3],
                    elems: cl.iter().map(|f| Elem::F(*f)).collect(),
                },
            );
            let saved_work = self.light_work.take();
            let was = std::mem::replace(&mut self.in_light, true);
            let r = self.run_function(unit, fd, Vec::new(), &args);
            self.in_light = was;
            self.light_work = saved_work;
            restore_ctx(&mut self.ctx, "px_rc_cl", old);
            let r = r?;
            self.release(&r);
            let clv = Value {
                base: Base::Float,
                dims: vec![3],
                elems: cl.iter().map(|f| Elem::F(*f)).collect(),
            };
            acc = Some(match acc {
                None => {
                    for f in &cl {
                        self.mem.make_temp(f.addr);
                    }
                    clv
                }
                Some(a) => {
                    let mut el = Vec::new();
                    for k in 0..3 {
                        el.push(self.arith(
                            BinOp::Add,
                            a.elems.get(k).copied().unwrap_or(Elem::K(0.0)),
                            Base::Float,
                            clv.elems.get(k).copied().unwrap_or(Elem::K(0.0)),
                            Base::Float,
                            Base::Float,
                        ));
                    }
                    self.release(&a);
                    for f in &cl {
                        self.mem.free(f.addr);
                    }
                    Value {
                        base: Base::Float,
                        dims: vec![3],
                        elems: el,
                    }
                }
            });
        }
        Ok(acc.unwrap_or(Value {
            base: Base::Float,
            dims: vec![3],
            elems: vec![Elem::K(0.0); 3],
        }))
    }
}

pub(super) fn restore_ctx(ctx: &mut BTreeMap<String, Value>, name: &str, old: Option<Value>) {
    match old {
        Some(v) => {
            ctx.insert(name.into(), v);
        }
        None => {
            ctx.remove(name);
        }
    }
}

pub(super) fn collect_light_calls(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    e: ExprId,
    out: &mut Vec<ExprId>,
) {
    if let Expr::Call { .. } = body.expr(e)
        && let Some(ci) = inf.calls.get(&e)
        && matches!(ci.callee, Callee::Intrinsic(i) if i.is_light_loop())
    {
        out.push(e);
        return;
    }
    pfman_hir::infer::for_each_child(body.expr(e), |c| collect_light_calls(body, inf, c, out));
}
