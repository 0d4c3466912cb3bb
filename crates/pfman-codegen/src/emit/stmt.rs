//! Statements: blocks, declarations, `if` (uniform on the host, varying under the
//! enable flag with an optional `skip.none`), loops with their varying exits,
//! `break`, `continue` and `return`.

use pfman_hir::checks::FileDiagnostic;
use pfman_hir::hir::{Expr, ExprId, LocalId, Stmt, StmtId};
use pfman_hir::ty::{Qual, Ty};
use pfman_sim::{Field, Instr, Operand, UnOp};

use super::einstein::einstein_indices;
use super::{EmitResult, Emitter, Flow, LoopFrame};
use crate::value::{Base, Elem, Value, base_of, imm};
use crate::{E_MEMORY, E_RUNAWAY, E_UNSUPPORTED};

impl<'u> Emitter<'u> {
    pub(super) fn stmt(&mut self, s: StmtId) -> EmitResult<Flow> {
        let body = &self.func().body;
        let st = body.stmt(s).clone();
        match st {
            Stmt::Expr(e) => {
                self.prefetch_light_calls(&[e])?;
                let r = self.statement_expr(e);
                self.clear_memo();
                r?;
                Ok(Flow::Normal)
            }
            Stmt::Decl(decls) => {
                let inits: Vec<ExprId> = decls.iter().filter_map(|d| d.1).collect();
                self.prefetch_light_calls(&inits)?;
                for (l, init) in decls {
                    let r = self.declare(l, init);
                    if r.is_err() {
                        self.clear_memo();
                    }
                    r?;
                }
                self.clear_memo();
                Ok(Flow::Normal)
            }
            Stmt::Block(items) => {
                for i in items {
                    let f = self.stmt(i)?;
                    if f != Flow::Normal {
                        return Ok(f);
                    }
                }
                Ok(Flow::Normal)
            }
            Stmt::If { cond, then, els } => self.stmt_if(cond, then, els),
            Stmt::While { cond, body } => self.stmt_loop(s, None, Some(cond), None, body, false),
            Stmt::DoUntil { body, cond } => self.stmt_loop(s, None, Some(cond), None, body, true),
            Stmt::For {
                init,
                cond,
                step,
                body,
            } => self.stmt_loop(s, init, cond, step, body, false),
            Stmt::Break => self.stmt_exit(true),
            Stmt::Continue => self.stmt_exit(false),
            Stmt::Return(e) => self.stmt_return(e),
            Stmt::Light { kind, args, body } => self.stmt_light(s, kind, &args, body),
            Stmt::Typedef | Stmt::Empty => Ok(Flow::Normal),
        }
    }

    /// Frees the memo entries of the current frame's statement.
    pub(super) fn clear_memo(&mut self) {
        let cur = self.cur;
        let keys: Vec<(usize, ExprId)> = self.memo.keys().filter(|k| k.0 == cur).copied().collect();
        let memo: Vec<Value> = keys.iter().filter_map(|k| self.memo.remove(k)).collect();
        for v in memo {
            for f in v.fields() {
                self.mem.free(f.addr);
            }
        }
    }

    /// E0601 at the declaration of a varying local that alone needs more bits
    /// than the preset's pixel memory has: found before any field of it exists.
    fn local_too_large(&self, l: LocalId, name: &str, ty: &Ty, bits: u64) -> Box<FileDiagnostic> {
        let f = self.func();
        let range = f
            .map
            .local_names
            .get(l.index())
            .copied()
            .or_else(|| f.map.local_types.get(l.index()).copied());
        let mut d = Box::new(self.unit().diag(
            f,
            E_MEMORY,
            format!(
                "the varying `{name}` ({ty}) needs {bits} bits of pixel memory; the preset has {}",
                self.mem_bits
            ),
            range,
        ));
        d.label = "does not fit".into();
        d.help = Some(
            "make it uniform, smaller or of a narrower fixed format, or choose a preset with more memory (--set mem_bits=N)"
                .into(),
        );
        d
    }

    pub(super) fn declare(&mut self, l: LocalId, init: Option<ExprId>) -> EmitResult<()> {
        let f = self.func();
        let Some((ty, q)) = f.inf.local_type(l).cloned() else {
            return Ok(());
        };
        let name = f.body.local(l).map(|x| x.name.clone()).unwrap_or_default();
        let Some(base) = base_of(ty.base) else {
            return Err(self.unsupported(&format!("the type of `{name}`"), None));
        };
        let n = ty.element_count() as usize;
        let value = match init {
            Some(e) => Some(self.ein_sum(e)?),
            None => None,
        };
        let v = if q == Qual::Uniform {
            let mut v = match value {
                Some(v) => self.convert(v, base),
                None => Value {
                    base,
                    dims: ty.dims.clone(),
                    elems: vec![Elem::K(0.0); n],
                },
            };
            v.dims = ty.dims.clone();
            v
        } else {
            let bits = n as u64 * u64::from(base.width());
            if bits > u64::from(self.mem_bits) {
                return Err(self.local_too_large(l, &name, &ty, bits));
            }
            // adopt a temporary of the right format, else fresh fields
            match value {
                Some(v)
                    if v.base == base
                        && v.elems.len() == n
                        && v.elems
                            .iter()
                            .all(|e| matches!(e, Elem::F(f) if self.mem.is_temp(f.addr))) =>
                {
                    for fl in v.fields() {
                        self.mem.adopt(fl.addr, &name);
                    }
                    Value {
                        base,
                        dims: ty.dims.clone(),
                        elems: v.elems,
                    }
                }
                other => {
                    let fields: Vec<Field> = (0..n).map(|_| self.var_field(base, &name)).collect();
                    if let Some(v) = other {
                        let v = self.broadcast(v, n);
                        for (d, s) in fields.iter().zip(v.elems.iter()) {
                            self.store_elem(*d, *s, v.base);
                        }
                        self.release(&v);
                    } else {
                        // no initializer: zero, as a uniform local is, never
                        // whatever the memory held
                        for d in &fields {
                            self.emit(Instr::Mov {
                                d: *d,
                                a: imm(0.0, base),
                            });
                        }
                    }
                    Value {
                        base,
                        dims: ty.dims.clone(),
                        elems: fields.into_iter().map(Elem::F).collect(),
                    }
                }
            }
        };
        self.set_local(l, v, q != Qual::Uniform);
        Ok(())
    }

    pub(super) fn set_local(&mut self, l: LocalId, v: Value, owned: bool) {
        let frame = self.frame_mut();
        let i = l.index();
        if frame.locals.len() <= i {
            frame.locals.resize(i + 1, None);
            frame.owned.resize(i + 1, false);
        }
        frame.locals[i] = Some(v);
        frame.owned[i] = owned;
    }

    /// A scalar broadcast to `n` elements (arrays pass unchanged).
    pub(super) fn broadcast(&mut self, v: Value, n: usize) -> Value {
        if v.elems.len() == 1 && n > 1 {
            let e = v.elems[0];
            return Value {
                base: v.base,
                dims: vec![n as u32],
                elems: vec![e; n],
            };
        }
        v
    }

    pub(super) fn stmt_if(
        &mut self,
        cond: ExprId,
        then: StmtId,
        els: Option<StmtId>,
    ) -> EmitResult<Flow> {
        let c = self.expr(cond)?;
        if let Some(k) = c.as_const() {
            return if k != 0.0 {
                self.stmt(then)
            } else if let Some(e) = els {
                self.stmt(e)
            } else {
                Ok(Flow::Normal)
            };
        }
        let t = self.truth(&c);
        self.mem.adopt(t.addr, "if condition");
        self.release(&c);
        let save = self.en_save("saved enable (if)");
        self.emit(Instr::EnAnd { f: t });
        self.vdepth += 1;
        let skip = self.skip_if_worth(then);
        let r = self.stmt(then);
        if let Err(e) = r {
            self.vdepth -= 1;
            return Err(e);
        }
        self.patch_skip(skip);
        if let Some(e) = els {
            self.en_restore(save);
            let nt = t;
            self.emit(Instr::Un {
                op: UnOp::Not,
                d: nt,
                a: Operand::Field(t),
            });
            let save2 = self.en_save("saved enable (else)");
            self.emit(Instr::EnAnd { f: nt });
            let skip = self.skip_if_worth(e);
            let r = self.stmt(e);
            self.vdepth -= 1;
            r?;
            self.patch_skip(skip);
            self.en_restore(save2);
        } else {
            self.vdepth -= 1;
            self.en_restore(save);
        }
        self.mem.free(t.addr);
        Ok(Flow::Normal)
    }

    /// Before a varying `if`'s branch: a `skip.none` over it when the branch is
    /// big enough to pay for the host's question (`SKIP_WORTH` expressions, or
    /// any call or light statement); its count is patched by [`Self::patch_skip`].
    pub(super) fn skip_if_worth(&mut self, branch: StmtId) -> Option<usize> {
        let body = &self.func().body;
        let mut weight = 0usize;
        let mut stack = vec![branch];
        let mut exprs: Vec<ExprId> = Vec::new();
        while let Some(st) = stack.pop() {
            match body.stmt(st) {
                Stmt::Expr(e) | Stmt::Return(Some(e)) => exprs.push(*e),
                Stmt::Decl(ds) => exprs.extend(ds.iter().filter_map(|(_, i)| *i)),
                Stmt::Block(ss) => stack.extend(ss.iter().copied()),
                Stmt::If { cond, then, els } => {
                    exprs.push(*cond);
                    stack.push(*then);
                    stack.extend(*els);
                }
                Stmt::While { cond, body: b } | Stmt::DoUntil { body: b, cond } => {
                    exprs.push(*cond);
                    stack.push(*b);
                    weight += SKIP_WORTH;
                }
                Stmt::For { body: b, .. } => {
                    stack.push(*b);
                    weight += SKIP_WORTH;
                }
                Stmt::Light { .. } => weight += SKIP_WORTH,
                _ => {}
            }
        }
        while let Some(e) = exprs.pop() {
            weight += 1;
            let x = body.expr(e);
            if matches!(x, Expr::Call { .. }) {
                weight += SKIP_WORTH;
            }
            pfman_hir::infer::for_each_child(x, |c| exprs.push(c));
        }
        (weight >= SKIP_WORTH).then(|| {
            self.emit(Instr::SkipNone { n: 0 });
            self.out.len() - 1
        })
    }

    /// Points a `skip.none` placed at `at` past everything emitted since.
    pub(super) fn patch_skip(&mut self, at: Option<usize>) {
        if let Some(at) = at {
            let n = self.out.len() - at - 1;
            if let Some(slot) = self.out.get_mut(at) {
                *slot = Instr::SkipNone { n: n as u32 };
            }
        }
    }

    pub(super) fn stmt_exit(&mut self, brk: bool) -> EmitResult<Flow> {
        let vd = self.vdepth;
        let Some(lp) = self.frame().loops.last() else {
            return Ok(Flow::Normal);
        };
        if vd == lp.vdepth0 {
            return Ok(if brk { Flow::Break } else { Flow::Continue });
        }
        let f = if brk { lp.brk } else { lp.cont };
        if let Some(f) = f {
            self.emit(Instr::Mov {
                d: f,
                a: imm(0.0, Base::BOOL),
            });
            self.emit(Instr::EnAnd { f });
        }
        Ok(Flow::Normal)
    }

    pub(super) fn stmt_return(&mut self, e: Option<ExprId>) -> EmitResult<Flow> {
        let value = match e {
            Some(e) => Some(self.expr(e)?),
            None => None,
        };
        let f = self.func();
        let ret_base = base_of(f.sig.ret_ty.base);
        let varying =
            self.under_varying() || self.frame().alive.is_some() && self.frame().ret.is_some();
        if let (Some(v), Some(rb)) = (value, ret_base) {
            let n = f.sig.ret_ty.element_count().max(1) as usize;
            let v = self.convert(v, rb);
            let v = self.broadcast(v, n);
            if !varying
                && self.frame().ret.is_none()
                && (v.is_uniform() || self.frame().alive.is_none())
            {
                self.frame_mut().ret = Some(Value {
                    base: rb,
                    dims: f.sig.ret_ty.dims.clone(),
                    elems: v.elems,
                });
                return Ok(Flow::Return);
            }
            // a result slot in pixel memory
            let slot = match self.frame().ret.clone() {
                Some(s) if s.elems.iter().all(|e| matches!(e, Elem::F(_))) => s,
                other => {
                    let fields: Vec<Field> = (0..n).map(|_| self.temp(rb)).collect();
                    let s = Value {
                        base: rb,
                        dims: f.sig.ret_ty.dims.clone(),
                        elems: fields.iter().map(|x| Elem::F(*x)).collect(),
                    };
                    if let Some(o) = other {
                        // an earlier uniform result (cannot happen after a host return)
                        for (d, src) in fields.iter().zip(o.elems.iter()) {
                            self.store_elem(*d, *src, rb);
                        }
                    }
                    for x in &fields {
                        self.mem.adopt(x.addr, &format!("result of `{}`", f.name));
                    }
                    s
                }
            };
            for (d, src) in slot.fields().zip(v.elems.iter()) {
                self.store_elem(d, *src, rb);
            }
            self.release(&v);
            self.frame_mut().ret = Some(slot);
        }
        if varying {
            if let Some(a) = self.frame().alive {
                self.emit(Instr::Mov {
                    d: a,
                    a: imm(0.0, Base::BOOL),
                });
                self.emit(Instr::EnAnd { f: a });
            }
            Ok(Flow::Normal)
        } else {
            Ok(Flow::Return)
        }
    }

    pub(super) fn stmt_loop(
        &mut self,
        s: StmtId,
        init: Option<StmtId>,
        cond: Option<ExprId>,
        step: Option<ExprId>,
        body: StmtId,
        until: bool,
    ) -> EmitResult<Flow> {
        if let Some(i) = init {
            self.stmt(i)?;
        }
        let (vb, vc) = varying_exits(&self.func().body, &self.func().inf, body);
        // Pixels leave the loop for good by a varying `break` (and `return` inside a
        // function with a varying return): the loop's scope restores those that
        // broke at its end, and from the second iteration on each one starts with
        // a `skip.none` to that end, so once no pixel remains the rest costs
        // nothing. A `continue` only leaves the iteration: an iteration scope
        // brings its pixels back at the iteration's end.
        let leaves = vb || self.frame().alive.is_some();
        let save = if vb {
            Some(self.en_save("saved enable (loop)"))
        } else {
            None
        };
        let brk = if vb {
            let f = self.flag("loop break flag");
            self.emit(Instr::Mov {
                d: f,
                a: imm(1.0, Base::BOOL),
            });
            self.exits.push(f);
            Some(f)
        } else {
            None
        };
        let cont = if vc {
            Some(self.flag("loop continue flag"))
        } else {
            None
        };
        let vdepth0 = self.vdepth;
        self.frame_mut()
            .loops
            .push(LoopFrame { brk, cont, vdepth0 });
        // the `skip.none`s of this loop, patched at its end
        let mut skips: Vec<usize> = Vec::new();
        let mut iters = 0u64;
        let result = (|| -> EmitResult<Flow> {
            loop {
                if !until
                    && let Some(c) = cond
                    && !self.loop_condition(c)?
                {
                    return Ok(Flow::Normal);
                }
                iters += 1;
                if iters > self.loop_limit {
                    return Err(self.runaway_loop(s, leaves));
                }
                if leaves && iters > 1 {
                    skips.push(self.out.len());
                    self.emit(Instr::SkipNone { n: 0 });
                }
                let it = if vc {
                    Some(self.en_save("saved enable (iteration)"))
                } else {
                    None
                };
                if let Some(c) = cont {
                    self.emit(Instr::Mov {
                        d: c,
                        a: imm(1.0, Base::BOOL),
                    });
                    self.exits.push(c);
                }
                let flow = self.stmt(body);
                if cont.is_some() {
                    self.exits.pop();
                }
                let flow = flow?;
                if let Some(it) = it {
                    // re-enable the pixels that continued
                    self.en_restore(it);
                }
                match flow {
                    Flow::Break => return Ok(Flow::Normal),
                    Flow::Return => return Ok(Flow::Return),
                    _ => {}
                }
                if leaves && !self.ask_any() {
                    return Ok(Flow::Normal);
                }
                if let Some(st) = step {
                    let v = self.expr(st)?;
                    self.release(&v);
                }
                if until
                    && let Some(c) = cond
                    && self.loop_condition(c)?
                {
                    return Ok(Flow::Normal);
                }
            }
        })();
        self.frame_mut().loops.pop();
        if brk.is_some() {
            self.exits.pop();
        }
        // every skip jumps to the loop's end: the restore of its scope
        let end = self.out.len();
        for at in skips {
            self.out[at] = Instr::SkipNone {
                n: (end - at - 1) as u32,
            };
        }
        if let Some(sv) = save {
            self.en_restore(sv);
        }
        for f in [brk, cont].into_iter().flatten() {
            self.mem.free(f.addr);
        }
        result
    }

    /// A loop's uniform condition, evaluated on the host (E0603 when it is
    /// varying).
    fn loop_condition(&mut self, c: ExprId) -> EmitResult<bool> {
        let v = self.expr(c)?;
        let Some(k) = v.as_const() else {
            return Err(self.err(
                E_UNSUPPORTED,
                "a loop condition must be uniform".into(),
                Some(c),
            ));
        };
        Ok(k != 0.0)
    }

    /// E0602 for loop `s` that ran past the loop limit; `leaves`: pixels leave it
    /// by varying exits.
    fn runaway_loop(&self, s: StmtId, leaves: bool) -> Box<FileDiagnostic> {
        let what = loop_name(&self.func().body, s);
        let mut d = self.err_stmt(
            E_RUNAWAY,
            if leaves {
                format!(
                    "this {what} ran {} iterations on the host without its uniform condition ending it: only pixels leave it, and when the last one leaves is known only when the stream runs, not while the host emits it",
                    self.loop_limit
                )
            } else {
                format!(
                    "this {what} ran {} iterations on the host without ending",
                    self.loop_limit
                )
            },
            s,
        );
        d.help = Some(if leaves {
            "give it a uniform bound (for example `for (i = 0; i < 64; i += 1)` around the varying `break`): the iterations after the last pixel leaves are skipped when the stream runs".into()
        } else {
            "make sure its uniform condition becomes false".into()
        });
        d
    }

    pub(super) fn statement_expr(&mut self, e: ExprId) -> EmitResult<()> {
        let body = &self.func().body;
        // an Einstein statement runs once per value of its free indices
        if let Expr::Assign { lhs, .. } = body.expr(body.unparen(e)) {
            let mut free = Vec::new();
            einstein_indices(body, *lhs, &mut free);
            if !free.is_empty() {
                free.sort();
                free.dedup();
                return self.einstein_assign(e, &free);
            }
        }
        let v = self.expr(e)?;
        self.release(&v);
        Ok(())
    }
}

/// How many expressions a varying `if` branch holds (a call or a loop counts
/// this much alone) before it gets a `skip.none`: the question costs 4 cycles
/// on every run, a skipped branch of this size saves far more.
pub(super) const SKIP_WORTH: usize = 16;

pub(super) fn is_varying_cond(inf: &pfman_hir::infer::InferenceResult, c: ExprId) -> bool {
    inf.expr_type(c).is_some_and(|t| t.1 == Qual::Varying)
}

/// Whether a loop body has `break` / `continue` under a varying `if` (not in a
/// nested loop).
pub(super) fn varying_exits(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    s: StmtId,
) -> (bool, bool) {
    fn walk(
        body: &pfman_hir::hir::Body,
        inf: &pfman_hir::infer::InferenceResult,
        s: StmtId,
        v: bool,
        out: &mut (bool, bool),
    ) {
        match body.stmt(s) {
            Stmt::Break if v => out.0 = true,
            Stmt::Continue if v => out.1 = true,
            Stmt::Block(items) => {
                for i in items {
                    walk(body, inf, *i, v, out);
                }
            }
            Stmt::If { cond, then, els } => {
                let vv = v || is_varying_cond(inf, *cond);
                walk(body, inf, *then, vv, out);
                if let Some(e) = els {
                    walk(body, inf, *e, vv, out);
                }
            }
            Stmt::Light { body: b, .. } => walk(body, inf, *b, true, out),
            _ => {}
        }
    }
    let mut out = (false, false);
    walk(body, inf, s, false, &mut out);
    out
}

/// Whether a function has a `return` under varying control.
pub(super) fn varying_return(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    s: StmtId,
    v: bool,
) -> bool {
    match body.stmt(s) {
        Stmt::Return(_) => v,
        Stmt::Block(items) => items.iter().any(|i| varying_return(body, inf, *i, v)),
        Stmt::If { cond, then, els } => {
            let vv = v || is_varying_cond(inf, *cond);
            varying_return(body, inf, *then, vv)
                || els.is_some_and(|e| varying_return(body, inf, e, vv))
        }
        Stmt::While { body: b, .. } | Stmt::DoUntil { body: b, .. } | Stmt::For { body: b, .. } => {
            let (vb, vc) = varying_exits(body, inf, *b);
            varying_return(body, inf, *b, v || vb || vc)
        }
        Stmt::Light { body: b, .. } => varying_return(body, inf, *b, true),
        _ => false,
    }
}

pub(super) fn loop_name(body: &pfman_hir::hir::Body, s: StmtId) -> &'static str {
    match body.stmt(s) {
        Stmt::While { .. } => "while loop",
        Stmt::DoUntil { .. } => "do-until loop",
        _ => "for loop",
    }
}
