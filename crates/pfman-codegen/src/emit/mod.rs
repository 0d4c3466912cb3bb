//! The host program's interpreter: runs a unit's functions with uniform values on
//! the host and emits the varying work.
//!
//! Every expression evaluates to a [`Value`]: uniform elements are host constants
//! (binary32 for float, exact fixed values rounded to their format), varying ones
//! are pixel fields. An operation whose operands are all constants folds on the
//! host with the machine's rounding, so uniform and varying computations agree.
//! Temporaries are freed as soon as their value is consumed; variables at the end
//! of their function.
//!
//! Varying control flow uses the enable flag: a varying `if` saves it into a 1-bit
//! field, ANDs the condition, runs the branch, restores; a varying `break`,
//! `continue` or `return` clears a per-construct 1-bit "still running" flag in the
//! enabled pixels and ANDs it into the enable; every later restore re-applies the
//! open flags, so the pixels that left stay disabled until the construct ends.

use std::collections::{BTreeMap, HashMap};

use pfman_hir::checks::FileDiagnostic;
use pfman_hir::consteval::ConstVal;
use pfman_hir::env::Callee;
use pfman_hir::hir::{
    BinOp as HBin, Expr, ExprId, IncDec, LightStmt, LocalId, Stmt, StmtId, UnaryOp,
};
use pfman_hir::intrinsics::Intrinsic;
use pfman_hir::ty::Qual;
use pfman_sim::{
    BinOp, CmpOp, CvtMode, Field, FixedFmt, Instr, Operand, Preset, Region, RunOptions,
    ShiftAmount, ShiftOp, Stream, UnOp,
};

use crate::alloc::{Alloc, pack};
use crate::layout::ContextLayout;
use crate::value::{Base, Elem, Value, base_of, imm, operand, quantize};
use crate::{
    CompiledUnit, E_BINDING, E_MEMORY, E_RUNAWAY, E_UNSUPPORTED, FnKey, FuncData, Lights,
    UniformArgs,
};

pub(crate) type R<T> = Result<T, Box<FileDiagnostic>>;

/// Answers the host's question "is any pixel still enabled?" at an `any`.
pub trait AnyOracle {
    /// `stream` is everything emitted so far, closed (an `any` last, then the open
    /// enable scopes restored); the answer is that `any`'s value.
    fn any(&mut self, stream: &Stream) -> bool;
    /// Whether [`AnyOracle::any`] reads its stream (building it costs time).
    fn wants_stream(&self) -> bool {
        true
    }
}

/// Always answers yes: the host runs a loop until its uniform condition ends it,
/// and the `skip.none` at the start of each later iteration skips the rest when
/// the stream runs once no pixel remains (PixelFlow's host asking `any`).
#[derive(Clone, Copy, Debug, Default)]
pub struct AssumeAny;

impl AnyOracle for AssumeAny {
    fn any(&mut self, _: &Stream) -> bool {
        true
    }
    fn wants_stream(&self) -> bool {
        false
    }
}

/// Asks the simulator: runs the closed prefix on a copy of `region` (the region's
/// state before the shader's stream) and returns its last `any`, so the host stops
/// emitting a loop's iterations once no pixel remains in that region. Costly
/// (each question re-runs the prefix) and tied to one region's state: for tests
/// and single-region runs; the pipeline relies on `skip.none`.
#[derive(Clone, Debug)]
pub struct SimAny {
    pub region: Region,
}

impl AnyOracle for SimAny {
    fn any(&mut self, stream: &Stream) -> bool {
        let mut r = self.region.clone();
        match pfman_sim::run(stream, &mut r, &RunOptions::default()) {
            Ok(rep) => rep.any.last().copied().unwrap_or(true),
            Err(_) => true,
        }
    }
}

/// Stack of the host program's thread.
const HOST_STACK: usize = 64 << 20;

/// How many expressions a varying `if` branch holds (a call or a loop counts
/// this much alone) before it gets a `skip.none`: the question costs 4 cycles
/// on every run, a skipped branch of this size saves far more.
const SKIP_WORTH: usize = 16;

/// Options of [`CompiledUnit::emit_with`].
pub struct EmitOptions<'a> {
    pub lights: Lights<'a>,
    pub any: Box<dyn AnyOracle + Send + 'a>,
    /// Iterations of one uniform loop the host runs before E0602.
    pub loop_limit: u64,
    /// Depth of calls (recursion) before E0602.
    pub call_limit: u32,
}

impl Default for EmitOptions<'_> {
    fn default() -> Self {
        EmitOptions {
            lights: Lights::default(),
            any: Box::new(AssumeAny),
            loop_limit: 100_000,
            call_limit: 200,
        }
    }
}

/// Figures of one emission.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EmitStats {
    /// Highest pixel-memory bit used + 1 (context included).
    pub peak_bits: u32,
    /// Lights whose code ran (once per light pass).
    pub light_runs: u32,
    pub instructions: usize,
    /// The instructions that are light-shader code, as (first index, count)
    /// ranges in stream order: the bodies of the lights' functions (their cone
    /// tests, `Cl`, `L`), inlined by the light pass and by `ambient()`, but not
    /// the surface's per-light work run inside them (the `illuminance` body, the
    /// fused `diffuse`/`specular`/`phong` sums) nor `ambient()`'s own sums.
    /// Indices are the final stream's: packing keeps the instruction order.
    pub light_code: Vec<(usize, usize)>,
}

/// An emitted stream with its figures.
#[derive(Clone, Debug)]
pub struct Emitted {
    pub stream: Stream,
    pub stats: EmitStats,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flow {
    Normal,
    Break,
    Continue,
    Return,
}

#[derive(Debug)]
struct LoopFrame {
    brk: Option<Field>,
    cont: Option<Field>,
    /// `vdepth` when the loop started.
    vdepth0: u32,
}

struct Frame<'u> {
    unit: &'u CompiledUnit,
    f: &'u FuncData,
    locals: Vec<Option<Value>>,
    /// Locals whose fields this frame owns (freed at its end).
    owned: Vec<bool>,
    ret: Option<Value>,
    alive: Option<Field>,
    vdepth0: u32,
    loops: Vec<LoopFrame>,
}

/// Per-light work a surface asked for: fused light-loop calls and illuminance
/// bodies.
#[derive(Clone, Debug)]
pub(crate) enum LightCall {
    Diffuse { n: Value },
    Specular { n: Value, v: Value, rough: Value },
    Phong { n: Value, v: Value, size: Value },
}

pub(crate) struct LightWork {
    pub calls: Vec<(LightCall, Value)>,
    /// (surface frame index, illuminance statement).
    pub body: Option<(usize, StmtId)>,
    /// `illuminance(P, axis, angle)`: only lights whose direction lies within
    /// `angle` of `axis`.
    pub cone: Option<(Value, Elem, Base)>,
}

pub(crate) struct Em<'u> {
    pub out: Vec<Instr>,
    /// Per emitted instruction: whether it is light-shader code.
    light_code: Vec<bool>,
    /// Whether the host is running a light's own code now.
    in_light: bool,
    pub mem: Alloc,
    frames: Vec<Frame<'u>>,
    cur: usize,
    /// Enable scopes open now (for closing prefixes at `any`).
    open: Vec<Field>,
    exits: Vec<Field>,
    vdepth: u32,
    ein: BTreeMap<u32, i64>,
    memo: HashMap<(usize, ExprId), Value>,
    ctx: BTreeMap<String, Value>,
    lights: Vec<(&'u CompiledUnit, UniformArgs)>,
    any: Box<dyn AnyOracle + Send + 'u>,
    loop_limit: u64,
    call_limit: u32,
    pub light_work: Option<LightWork>,
    pub light_runs: u32,
    light_surface: Option<usize>,
    reserved: Vec<(u32, u32, String)>,
    /// The root function's parameters bound to pixel fields
    /// ([`ContextLayout::params`]).
    param_fields: BTreeMap<String, Vec<Field>>,
}

fn hir_base(inf: &pfman_hir::infer::InferenceResult, e: ExprId) -> Option<(Base, Vec<u32>, Qual)> {
    let (ty, q) = inf.expr_type(e)?;
    Some((base_of(ty.base)?, ty.dims.clone(), *q))
}

impl<'u> Em<'u> {
    fn fr(&self) -> &Frame<'u> {
        &self.frames[self.cur]
    }
    fn frm(&mut self) -> &mut Frame<'u> {
        &mut self.frames[self.cur]
    }
    fn func(&self) -> &'u FuncData {
        self.frames[self.cur].f
    }
    fn unit(&self) -> &'u CompiledUnit {
        self.frames[self.cur].unit
    }

    pub(crate) fn err(&self, code: &str, msg: String, e: Option<ExprId>) -> Box<FileDiagnostic> {
        let f = self.func();
        let range = e.and_then(|e| f.map.exprs.get(e.index()).copied());
        Box::new(self.unit().diag(f, code, msg, range))
    }

    fn err_stmt(&self, code: &str, msg: String, s: StmtId) -> Box<FileDiagnostic> {
        let f = self.func();
        let range = f.map.stmts.get(s.index()).copied();
        Box::new(self.unit().diag(f, code, msg, range))
    }

    pub(crate) fn unsupported(&self, what: &str, e: Option<ExprId>) -> Box<FileDiagnostic> {
        let mut d = self.err(
            E_UNSUPPORTED,
            format!("the backend does not lower {what} yet"),
            e,
        );
        d.help = Some("rewrite it with the constructs listed in docs/builtins.md".into());
        d
    }

    // ---------- memory and instructions ----------

    pub(crate) fn emit(&mut self, i: Instr) {
        self.out.push(i);
        self.light_code.push(self.in_light);
    }

    pub(crate) fn temp(&mut self, b: Base) -> Field {
        let w = b.width();
        let owner = format!("temporaries of `{}`", self.func().name);
        let a = self.mem.alloc(w, &owner, true);
        Field::new(a, b.format())
    }

    fn var_field(&mut self, b: Base, owner: &str) -> Field {
        let a = self.mem.alloc(b.width(), owner, false);
        Field::new(a, b.format())
    }

    pub(crate) fn flag(&mut self, owner: &str) -> Field {
        let a = self.mem.alloc(1, owner, false);
        Field::flag(a)
    }

    pub(crate) fn release(&mut self, v: &Value) {
        for e in &v.elems {
            if let Elem::F(f) = e {
                self.mem.free_temp(f.addr);
            }
        }
    }
    pub(crate) fn release_elem(&mut self, e: Elem) {
        if let Elem::F(f) = e {
            self.mem.free_temp(f.addr);
        }
    }

    /// `e` (of format `from`) in format `to`; a new temporary when it converts.
    /// Does not consume `e`.
    pub(crate) fn conv(&mut self, e: Elem, from: Base, to: Base) -> Elem {
        match e {
            Elem::K(v) => Elem::K(quantize(v, to)),
            Elem::F(f) if from == to => Elem::F(f),
            Elem::F(f) => {
                let d = self.temp(to);
                self.emit(Instr::Cvt {
                    d,
                    a: Operand::Field(f),
                    mode: CvtMode::Round,
                });
                Elem::F(d)
            }
        }
    }

    /// Releases `e` unless it is `orig` (a conversion's input).
    pub(crate) fn drop_conv(&mut self, e: Elem, orig: Elem) {
        if e != orig {
            self.release_elem(e);
        }
    }

    /// Converts a whole value, consuming it.
    pub(crate) fn convert(&mut self, v: Value, to: Base) -> Value {
        if v.base == to {
            return v;
        }
        let elems = v.elems.iter().map(|&e| self.conv(e, v.base, to)).collect();
        self.release(&v);
        Value {
            base: to,
            dims: v.dims,
            elems,
        }
    }

    /// Writes element `src` (format `sb`) into field `d`.
    pub(crate) fn store_elem(&mut self, d: Field, src: Elem, sb: Base) {
        let db = Base::of_format(d.fmt).unwrap_or(sb);
        match src {
            Elem::K(v) => {
                let v = quantize(v, sb);
                self.emit(Instr::Mov {
                    d,
                    a: imm(quantize(v, db), db),
                })
            }
            Elem::F(f) if f == d => {}
            Elem::F(f) if f.fmt == d.fmt => self.emit(Instr::Mov {
                d,
                a: Operand::Field(f),
            }),
            Elem::F(f) => self.emit(Instr::Cvt {
                d,
                a: Operand::Field(f),
                mode: CvtMode::Round,
            }),
        }
    }

    /// An element as a field (a new temporary for a constant).
    pub(crate) fn materialize(&mut self, e: Elem, b: Base) -> Field {
        match e {
            Elem::F(f) => f,
            Elem::K(v) => {
                let d = self.temp(b);
                self.emit(Instr::Mov { d, a: imm(v, b) });
                d
            }
        }
    }

    // ---------- enable ----------

    pub(crate) fn en_save(&mut self, owner: &str) -> Field {
        let s = self.flag(owner);
        self.emit(Instr::EnSave { f: s });
        self.open.push(s);
        s
    }

    pub(crate) fn en_restore(&mut self, s: Field) {
        self.emit(Instr::EnRestore { f: s });
        if let Some(p) = self.open.iter().rposition(|x| *x == s) {
            self.open.remove(p);
        }
        self.mem.free(s.addr);
        let exits = self.exits.clone();
        for f in exits {
            self.emit(Instr::EnAnd { f });
        }
    }

    /// A 1-bit field that is 1 where the scalar `c` is non-zero.
    pub(crate) fn truth(&mut self, c: &Value) -> Field {
        let e = c.elems.first().copied().unwrap_or(Elem::K(0.0));
        if let Elem::F(f) = e
            && f.fmt == Base::BOOL.format()
        {
            return f;
        }
        let d = self.temp(Base::BOOL);
        let zero = imm(0.0, c.base);
        self.emit(Instr::Cmp {
            op: CmpOp::Ne,
            d,
            a: operand(e, c.base),
            b: zero,
        });
        d
    }

    /// The host's question "is any pixel still in this loop?" at emission time.
    /// The default oracle cannot know and says yes: the stream's `skip.none`s
    /// answer it when the stream runs. An oracle that simulates ([`SimAny`]) gets
    /// the closed prefix, with an `any` last; nothing is emitted for it.
    fn ask_any(&mut self) -> bool {
        if !self.any.wants_stream() {
            return self.any.any(&Stream::default());
        }
        let mut s = self.out.clone();
        s.push(Instr::Any);
        for f in self.open.iter().rev() {
            s.push(Instr::EnRestore { f: *f });
        }
        pack(&mut s, &self.mem, &self.reserved);
        self.any.any(&Stream::new(s))
    }

    fn under_varying(&self) -> bool {
        let f = self.fr();
        self.vdepth > f.vdepth0
    }

    // ---------- statements ----------

    fn stmt(&mut self, s: StmtId) -> R<Flow> {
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
    fn clear_memo(&mut self) {
        let cur = self.cur;
        let keys: Vec<(usize, ExprId)> = self.memo.keys().filter(|k| k.0 == cur).copied().collect();
        let memo: Vec<Value> = keys.iter().filter_map(|k| self.memo.remove(k)).collect();
        for v in memo {
            for f in v.fields() {
                self.mem.free(f.addr);
            }
        }
    }

    fn declare(&mut self, l: LocalId, init: Option<ExprId>) -> R<()> {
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

    fn set_local(&mut self, l: LocalId, v: Value, owned: bool) {
        let fr = self.frm();
        let i = l.index();
        if fr.locals.len() <= i {
            fr.locals.resize(i + 1, None);
            fr.owned.resize(i + 1, false);
        }
        fr.locals[i] = Some(v);
        fr.owned[i] = owned;
    }

    /// A scalar broadcast to `n` elements (arrays pass unchanged).
    fn broadcast(&mut self, v: Value, n: usize) -> Value {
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

    fn stmt_if(&mut self, cond: ExprId, then: StmtId, els: Option<StmtId>) -> R<Flow> {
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
    fn skip_if_worth(&mut self, branch: StmtId) -> Option<usize> {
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
    fn patch_skip(&mut self, at: Option<usize>) {
        if let Some(at) = at {
            let n = self.out.len() - at - 1;
            if let Some(slot) = self.out.get_mut(at) {
                *slot = Instr::SkipNone { n: n as u32 };
            }
        }
    }

    fn stmt_exit(&mut self, brk: bool) -> R<Flow> {
        let vd = self.vdepth;
        let Some(lp) = self.fr().loops.last() else {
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

    fn stmt_return(&mut self, e: Option<ExprId>) -> R<Flow> {
        let value = match e {
            Some(e) => Some(self.expr(e)?),
            None => None,
        };
        let f = self.func();
        let ret_base = base_of(f.sig.ret_ty.base);
        let varying = self.under_varying() || self.fr().alive.is_some() && self.fr().ret.is_some();
        if let (Some(v), Some(rb)) = (value, ret_base) {
            let n = f.sig.ret_ty.element_count().max(1) as usize;
            let v = self.convert(v, rb);
            let v = self.broadcast(v, n);
            if !varying && self.fr().ret.is_none() && (v.is_uniform() || self.fr().alive.is_none())
            {
                self.frm().ret = Some(Value {
                    base: rb,
                    dims: f.sig.ret_ty.dims.clone(),
                    elems: v.elems,
                });
                return Ok(Flow::Return);
            }
            // a result slot in pixel memory
            let slot = match self.fr().ret.clone() {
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
            self.frm().ret = Some(slot);
        }
        if varying {
            if let Some(a) = self.fr().alive {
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

    fn stmt_loop(
        &mut self,
        s: StmtId,
        init: Option<StmtId>,
        cond: Option<ExprId>,
        step: Option<ExprId>,
        body: StmtId,
        until: bool,
    ) -> R<Flow> {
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
        let leaves = vb || self.fr().alive.is_some();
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
        self.frm().loops.push(LoopFrame { brk, cont, vdepth0 });
        // the `skip.none`s of this loop, patched at its end
        let mut skips: Vec<usize> = Vec::new();
        let mut iters = 0u64;
        let result = (|| -> R<Flow> {
            loop {
                if !until && let Some(c) = cond {
                    let v = self.expr(c)?;
                    let Some(k) = v.as_const() else {
                        return Err(self.err(
                            E_UNSUPPORTED,
                            "a loop condition must be uniform".into(),
                            Some(c),
                        ));
                    };
                    if k == 0.0 {
                        return Ok(Flow::Normal);
                    }
                }
                iters += 1;
                if iters > self.loop_limit {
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
                    return Err(d);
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
                if until && let Some(c) = cond {
                    let v = self.expr(c)?;
                    let Some(k) = v.as_const() else {
                        return Err(self.err(
                            E_UNSUPPORTED,
                            "a loop condition must be uniform".into(),
                            Some(c),
                        ));
                    };
                    if k != 0.0 {
                        return Ok(Flow::Normal);
                    }
                }
            }
        })();
        self.frm().loops.pop();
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

    // ---------- expressions ----------

    fn statement_expr(&mut self, e: ExprId) -> R<()> {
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

    fn einstein_assign(&mut self, e: ExprId, free: &[u32]) -> R<()> {
        let body = &self.func().body;
        let Expr::Assign { lhs, .. } = body.expr(body.unparen(e)).clone() else {
            return Ok(());
        };
        let mut ranges = Vec::new();
        for &i in free {
            let n = index_extent(&self.func().body, &self.func().inf, lhs, i).unwrap_or(1);
            ranges.push((i, n));
        }
        let total: u64 = ranges.iter().map(|r| u64::from(r.1)).product();
        for k in 0..total {
            let mut rest = k;
            for &(i, n) in ranges.iter().rev() {
                self.ein.insert(i, (rest % u64::from(n)) as i64);
                rest /= u64::from(n);
            }
            let v = self.expr(e);
            match v {
                Ok(v) => self.release(&v),
                Err(d) => {
                    self.ein.clear();
                    return Err(d);
                }
            }
        }
        self.ein.clear();
        Ok(())
    }

    pub(crate) fn expr(&mut self, e: ExprId) -> R<Value> {
        let f = self.func();
        let ex = f.body.expr(e).clone();
        let ty = hir_base(&f.inf, e);
        match ex {
            Expr::Missing | Expr::BadCall { .. } | Expr::String(_) => {
                Err(self.unsupported("this expression", Some(e)))
            }
            Expr::Number(t) => {
                let v = pfman_hir::literal::parse_number(&t).map_or(0.0, |l| l.approx);
                let b = ty.map_or(Base::Float, |t| t.0);
                Ok(Value::konst(b, v))
            }
            Expr::Paren(x) => self.expr(x),
            Expr::Local(l) => self.read_local(l, e),
            Expr::Global(name) => {
                let env = &self.unit().files[f.file].2;
                let Some(cv) = env.const_value(&name) else {
                    return Err(self.unsupported(&format!("`{name}`"), Some(e)));
                };
                let (b, dims, _) = ty.unwrap_or((Base::Float, vec![], Qual::Uniform));
                let mut elems = Vec::new();
                flatten_const(&cv, &mut elems);
                Ok(Value {
                    base: b,
                    dims,
                    elems: elems.into_iter().map(|x| Elem::K(quantize(x, b))).collect(),
                })
            }
            Expr::Einstein(n) => {
                let v = self.ein.get(&n).copied().unwrap_or(0);
                Ok(Value::konst(Base::INT, v as f64))
            }
            Expr::Unary { op, expr } => {
                let v = self.expr(expr)?;
                let (rb, _, _) = ty.unwrap_or((v.base, vec![], Qual::Uniform));
                match op {
                    UnaryOp::Plus => Ok(v),
                    UnaryOp::Neg => {
                        let r = self.map1(&v, rb, |em, x, b| em.neg(x, b, rb));
                        self.release(&v);
                        Ok(r)
                    }
                    UnaryOp::Not => {
                        let x = v.elems.first().copied().unwrap_or(Elem::K(0.0));
                        let r = self.cmp_elem(CmpOp::Eq, x, v.base, Elem::K(0.0), v.base);
                        self.release(&v);
                        Ok(Value::scalar(Base::BOOL, r))
                    }
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                if matches!(op, HBin::And | HBin::Or) {
                    return self.logical(op, lhs, rhs);
                }
                let a = self.expr(lhs)?;
                let b = self.expr(rhs)?;
                let rt = ty.map(|t| (t.0, t.1));
                let r = self.binary(op, &a, &b, rt, e);
                self.release(&a);
                self.release(&b);
                r
            }
            Expr::Assign { op, lhs, rhs } => self.assign(op, lhs, rhs, e),
            Expr::IncDec { op, prefix, expr } => {
                let old = self.expr(expr)?;
                let one = Value::konst(old.base, 1.0);
                let bop = if op == IncDec::Inc {
                    HBin::Add
                } else {
                    HBin::Sub
                };
                let new = self.binary(bop, &old, &one, Some((old.base, old.dims.clone())), e)?;
                let keep = if prefix {
                    None
                } else {
                    Some(self.copy_value(&old))
                };
                self.store_to(expr, new.clone())?;
                Ok(keep.unwrap_or(new))
            }
            Expr::Comma { lhs, rhs } => {
                let a = self.expr(lhs)?;
                self.release(&a);
                self.expr(rhs)
            }
            Expr::Ternary { cond, then, els } => {
                let c = self.expr(cond)?;
                if let Some(k) = c.as_const() {
                    let v = if k != 0.0 {
                        self.expr(then)?
                    } else {
                        self.expr(els)?
                    };
                    let rb = ty.map_or(v.base, |t| t.0);
                    return Ok(self.convert(v, rb));
                }
                let t = self.truth(&c);
                let a = self.expr(then)?;
                let b = self.expr(els)?;
                let rb = ty.map_or(a.base, |t| t.0);
                let n = a.elems.len().max(b.elems.len());
                let a = self.broadcast(a, n);
                let b = self.broadcast(b, n);
                let mut elems = Vec::new();
                for i in 0..n {
                    let x = a.elems.get(i).copied().unwrap_or(Elem::K(0.0));
                    let y = b.elems.get(i).copied().unwrap_or(Elem::K(0.0));
                    elems.push(self.sel(Elem::F(t), x, a.base, y, b.base, rb));
                }
                self.release(&a);
                self.release(&b);
                if t != c.fields().next().unwrap_or(t) || !self.mem.is_temp(t.addr) {
                    self.mem.free_temp(t.addr);
                }
                self.release(&c);
                Ok(Value {
                    base: rb,
                    dims: if a.dims.is_empty() { b.dims } else { a.dims },
                    elems,
                })
            }
            Expr::Cast { expr, .. } => {
                let v = self.expr(expr)?;
                let rb = ty.map_or(v.base, |t| t.0);
                Ok(self.convert(v, rb))
            }
            Expr::Call { callee, args, .. } => {
                let memo_ok =
                    !self.ein.is_empty() && !args.iter().any(|a| uses_einstein(&f.body, *a));
                let key = (self.cur_id(), e);
                if let Some(v) = self.memo.get(&key) {
                    return Ok(v.clone());
                }
                let v = self.call(e, &callee, &args)?;
                if memo_ok {
                    for fl in v.fields() {
                        self.mem.adopt(fl.addr, &format!("result of `{callee}`"));
                    }
                    self.memo.insert(key, v.clone());
                }
                Ok(v)
            }
            Expr::Index { base, index } => self.index(base, index, e),
            Expr::InlineArray(items) => {
                let mut elems = Vec::new();
                let mut dims_in: Vec<u32> = Vec::new();
                let rb = ty.as_ref().map_or(Base::Float, |t| t.0);
                for it in &items {
                    let v = self.expr(*it)?;
                    dims_in = v.dims.clone();
                    let v = self.convert(v, rb);
                    elems.extend(v.elems);
                }
                let mut dims = vec![items.len() as u32];
                dims.extend(dims_in);
                Ok(Value {
                    base: rb,
                    dims,
                    elems,
                })
            }
        }
    }

    /// Evaluates `e` summing every Einstein index it uses that is not bound (not
    /// on the statement's left): per term of a top-level sum, over the index's
    /// range.
    fn ein_sum(&mut self, e: ExprId) -> R<Value> {
        let body = &self.func().body;
        let inf = &self.func().inf;
        let mut idx = Vec::new();
        einstein_indices(body, e, &mut idx);
        idx.retain(|i| !self.ein.contains_key(i));
        idx.sort();
        idx.dedup();
        if idx.is_empty() {
            return self.expr(e);
        }
        let u = body.unparen(e);
        if let Expr::Binary {
            op: op @ (HBin::Add | HBin::Sub),
            lhs,
            rhs,
        } = body.expr(u).clone()
        {
            let a = self.ein_sum(lhs)?;
            let b = self.ein_sum(rhs)?;
            let rt = hir_base(inf, u).map(|t| (t.0, t.1));
            let r = self.binary(op, &a, &b, rt, u);
            self.release(&a);
            self.release(&b);
            return r;
        }
        let mut ranges = Vec::new();
        for &i in &idx {
            let n = any_extent(body, inf, e, i).unwrap_or(1);
            ranges.push((i, n));
        }
        let total: u64 = ranges.iter().map(|r| u64::from(r.1)).product();
        let mut acc: Option<Value> = None;
        let mut result = Ok(());
        for k in 0..total {
            let mut rest = k;
            for &(i, n) in ranges.iter().rev() {
                self.ein.insert(i, (rest % u64::from(n)) as i64);
                rest /= u64::from(n);
            }
            let v = match self.expr(e) {
                Ok(v) => v,
                Err(d) => {
                    result = Err(d);
                    break;
                }
            };
            acc = Some(match acc.take() {
                None => v,
                Some(a) => {
                    let rb = match a.base {
                        Base::Fixed(f) => {
                            let h = pfman_hir::ty::FixedFmt {
                                signed: f.signed,
                                size: f.size,
                                exp: f.exp,
                            };
                            base_of(pfman_hir::ty::Base::Fixed(h.sum_of(2))).unwrap_or(a.base)
                        }
                        Base::Float => Base::Float,
                    };
                    let dims = a.dims.clone();
                    let r = self.binary(HBin::Add, &a, &v, Some((rb, dims)), e);
                    self.release(&a);
                    self.release(&v);
                    match r {
                        Ok(r) => r,
                        Err(d) => {
                            result = Err(d);
                            break;
                        }
                    }
                }
            });
        }
        for (i, _) in &ranges {
            self.ein.remove(i);
        }
        result?;
        Ok(acc.unwrap_or(Value::konst(Base::Float, 0.0)))
    }

    fn cur_id(&self) -> usize {
        self.cur
    }

    fn copy_value(&mut self, v: &Value) -> Value {
        let elems = v
            .elems
            .iter()
            .map(|&e| match e {
                Elem::K(k) => Elem::K(k),
                Elem::F(f) => {
                    let d = self.temp(v.base);
                    self.emit(Instr::Mov {
                        d,
                        a: Operand::Field(f),
                    });
                    Elem::F(d)
                }
            })
            .collect();
        Value {
            base: v.base,
            dims: v.dims.clone(),
            elems,
        }
    }

    fn read_local(&mut self, l: LocalId, e: ExprId) -> R<Value> {
        match self.fr().locals.get(l.index()).cloned().flatten() {
            Some(v) => Ok(v),
            None => {
                let name = self
                    .func()
                    .body
                    .local(l)
                    .map(|x| x.name.clone())
                    .unwrap_or_default();
                Err(self.err(
                    E_BINDING,
                    format!("`{name}` is read before it has a value here"),
                    Some(e),
                ))
            }
        }
    }

    fn logical(&mut self, op: HBin, lhs: ExprId, rhs: ExprId) -> R<Value> {
        let a = self.expr(lhs)?;
        if let Some(k) = a.as_const() {
            // uniform: short-circuit on the host
            if (op == HBin::And && k == 0.0) || (op == HBin::Or && k != 0.0) {
                return Ok(Value::konst(Base::BOOL, if k != 0.0 { 1.0 } else { 0.0 }));
            }
            let b = self.expr(rhs)?;
            let x = b.elems.first().copied().unwrap_or(Elem::K(0.0));
            let r = self.cmp_elem(CmpOp::Ne, x, b.base, Elem::K(0.0), b.base);
            self.release(&b);
            return Ok(Value::scalar(Base::BOOL, r));
        }
        let b = self.expr(rhs)?;
        let ta = self.truth(&a);
        let tb = if let Some(k) = b.as_const() {
            Elem::K(if k != 0.0 { 1.0 } else { 0.0 })
        } else {
            Elem::F(self.truth(&b))
        };
        let d = self.temp(Base::BOOL);
        let bop = if op == HBin::And {
            BinOp::And
        } else {
            BinOp::Or
        };
        self.emit(Instr::Bin {
            op: bop,
            d,
            a: Operand::Field(ta),
            b: operand(tb, Base::BOOL),
        });
        if a.fields().next() != Some(ta) {
            self.mem.free_temp(ta.addr);
        }
        if let Elem::F(t) = tb
            && b.fields().next() != Some(t)
        {
            self.mem.free_temp(t.addr);
        }
        self.release(&a);
        self.release(&b);
        Ok(Value::scalar(Base::BOOL, Elem::F(d)))
    }

    /// Elementwise map of a value to base `rb`.
    pub(crate) fn map1(
        &mut self,
        v: &Value,
        rb: Base,
        mut f: impl FnMut(&mut Self, Elem, Base) -> Elem,
    ) -> Value {
        let elems = v.elems.iter().map(|&x| f(self, x, v.base)).collect();
        Value {
            base: rb,
            dims: v.dims.clone(),
            elems,
        }
    }

    fn binary(
        &mut self,
        op: HBin,
        a: &Value,
        b: &Value,
        rt: Option<(Base, Vec<u32>)>,
        e: ExprId,
    ) -> R<Value> {
        let (rb, rdims) = rt.unwrap_or((a.base, a.dims.clone()));
        if matches!(op, HBin::Eq | HBin::Ne) && (a.elems.len() > 1 || b.elems.len() > 1) {
            // arrays are equal when every element is
            let n = a.elems.len().max(b.elems.len());
            let mut all = Elem::K(1.0);
            for i in 0..n {
                let x = *a.elems.get(i).or(a.elems.first()).unwrap_or(&Elem::K(0.0));
                let y = *b.elems.get(i).or(b.elems.first()).unwrap_or(&Elem::K(0.0));
                let c = self.cmp_elem(CmpOp::Eq, x, a.base, y, b.base);
                all = match (all, c) {
                    (Elem::K(k), c) if k != 0.0 => c,
                    (Elem::K(_), _) | (_, Elem::K(0.0)) => Elem::K(0.0),
                    (x, Elem::K(_)) => x,
                    (x, c) => {
                        let r = self.arith(BinOp::And, x, Base::BOOL, c, Base::BOOL, Base::BOOL);
                        self.release_elem(x);
                        self.release_elem(c);
                        r
                    }
                };
            }
            if op == HBin::Ne {
                let r = self.cmp_elem(CmpOp::Eq, all, Base::BOOL, Elem::K(0.0), Base::BOOL);
                self.release_elem(all);
                all = r;
            }
            return Ok(Value::scalar(Base::BOOL, all));
        }
        if op.is_comparison() {
            let x = a.elems.first().copied().unwrap_or(Elem::K(0.0));
            let y = b.elems.first().copied().unwrap_or(Elem::K(0.0));
            let c = match op {
                HBin::Lt => CmpOp::Lt,
                HBin::Le => CmpOp::Le,
                HBin::Gt => CmpOp::Gt,
                HBin::Ge => CmpOp::Ge,
                HBin::Eq => CmpOp::Eq,
                _ => CmpOp::Ne,
            };
            let r = self.cmp_elem(c, x, a.base, y, b.base);
            return Ok(Value::scalar(Base::BOOL, r));
        }
        match op {
            HBin::Mul if !a.dims.is_empty() && !b.dims.is_empty() => {
                // contraction: the last dimension of a with the first of b
                let (Some(&n), Some(&m)) = (a.dims.last(), b.dims.first()) else {
                    return Err(self.unsupported("this product", Some(e)));
                };
                if n != m {
                    return Err(self.unsupported("this product", Some(e)));
                }
                let n = n as usize;
                let outer = a.elems.len() / n.max(1);
                let inner = b.elems.len() / n.max(1);
                let mut elems = Vec::new();
                for i in 0..outer {
                    for j in 0..inner {
                        let mut acc: Option<Elem> = None;
                        for k in 0..n {
                            let x = a.elems.get(i * n + k).copied().unwrap_or(Elem::K(0.0));
                            let y = b.elems.get(k * inner + j).copied().unwrap_or(Elem::K(0.0));
                            let p = self.arith(BinOp::Mul, x, a.base, y, b.base, rb);
                            acc = Some(match acc {
                                None => p,
                                Some(s) => {
                                    let r = self.arith(BinOp::Add, s, rb, p, rb, rb);
                                    self.release_elem(s);
                                    self.release_elem(p);
                                    r
                                }
                            });
                        }
                        elems.push(acc.unwrap_or(Elem::K(0.0)));
                    }
                }
                Ok(Value {
                    base: rb,
                    dims: rdims,
                    elems,
                })
            }
            HBin::Caret if a.elems.len() == 3 && b.elems.len() == 3 => {
                let c = self.cross(a, b, rb);
                Ok(c)
            }
            HBin::Caret if !a.dims.is_empty() && !b.dims.is_empty() => {
                // the wedge product (R-LA-4): w[i][j] = a[i]·b[j] − a[j]·b[i]
                let n = a.elems.len().min(b.elems.len());
                let mut elems = vec![Elem::K(0.0); n * n];
                for i in 0..n {
                    for j in i + 1..n {
                        let p = self.arith(BinOp::Mul, a.elems[i], a.base, b.elems[j], b.base, rb);
                        let q = self.arith(BinOp::Mul, a.elems[j], a.base, b.elems[i], b.base, rb);
                        let d = self.arith(BinOp::Sub, p, rb, q, rb, rb);
                        let nd = self.neg(d, rb, rb);
                        self.release_elem(p);
                        self.release_elem(q);
                        elems[i * n + j] = d;
                        elems[j * n + i] = nd;
                    }
                }
                Ok(Value {
                    base: rb,
                    dims: rdims,
                    elems,
                })
            }
            HBin::Div if !b.dims.is_empty() => {
                // s / m is s times the inverse of m; b / m is b * (1 / m)
                let n = match b.dims.as_slice() {
                    [r, c] if r == c => *r as usize,
                    _ => {
                        return Err(self.unsupported(
                            "division by an array that is not a square matrix",
                            Some(e),
                        ));
                    }
                };
                let inv = self.inverse(b, n);
                if !a.dims.is_empty() {
                    let r = self.binary(HBin::Mul, a, &inv, Some((rb, rdims)), e);
                    self.release(&inv);
                    return r;
                }
                let x = a.elems.first().copied().unwrap_or(Elem::K(1.0));
                if x == Elem::K(1.0) {
                    return Ok(inv);
                }
                let elems = inv
                    .elems
                    .iter()
                    .map(|&y| self.arith(BinOp::Mul, x, a.base, y, Base::Float, Base::Float))
                    .collect();
                self.release(&inv);
                Ok(Value {
                    base: Base::Float,
                    dims: inv.dims,
                    elems,
                })
            }
            _ => {
                let n = a.elems.len().max(b.elems.len());
                let mut elems = Vec::new();
                for i in 0..n {
                    let x = *a.elems.get(i).or(a.elems.first()).unwrap_or(&Elem::K(0.0));
                    let y = *b.elems.get(i).or(b.elems.first()).unwrap_or(&Elem::K(0.0));
                    let r = match op {
                        HBin::Add => self.arith(BinOp::Add, x, a.base, y, b.base, rb),
                        HBin::Sub => self.arith(BinOp::Sub, x, a.base, y, b.base, rb),
                        HBin::Mul => self.arith(BinOp::Mul, x, a.base, y, b.base, rb),
                        HBin::Div => self.arith(BinOp::Div, x, a.base, y, b.base, rb),
                        HBin::Rem => self.rem(x, a.base, y, b.base, rb),
                        HBin::BitAnd => self.arith(BinOp::And, x, a.base, y, b.base, rb),
                        HBin::BitOr => self.arith(BinOp::Or, x, a.base, y, b.base, rb),
                        HBin::Caret => self.arith(BinOp::Xor, x, a.base, y, b.base, rb),
                        HBin::Shl | HBin::Shr => {
                            let sop = if op == HBin::Shl {
                                ShiftOp::Shl
                            } else {
                                ShiftOp::Shr
                            };
                            self.shift(sop, x, a.base, y, b.base, rb)
                        }
                        _ => return Err(self.unsupported("this operator", Some(e))),
                    };
                    elems.push(r);
                }
                let dims = if n > 1 {
                    if a.dims.is_empty() {
                        b.dims.clone()
                    } else {
                        a.dims.clone()
                    }
                } else {
                    Vec::new()
                };
                Ok(Value {
                    base: rb,
                    dims,
                    elems,
                })
            }
        }
    }

    fn assign(&mut self, op: Option<HBin>, lhs: ExprId, rhs: ExprId, e: ExprId) -> R<Value> {
        let v = self.ein_sum(rhs)?;
        let v = match op {
            None => v,
            Some(bop) => {
                let old = self.expr(lhs)?;
                let f = self.func();
                let rb = match (old.base, v.base) {
                    (Base::Fixed(x), Base::Fixed(y)) => {
                        let hx = pfman_hir::ty::FixedFmt {
                            signed: x.signed,
                            size: x.size,
                            exp: x.exp,
                        };
                        let hy = pfman_hir::ty::FixedFmt {
                            signed: y.signed,
                            size: y.size,
                            exp: y.exp,
                        };
                        let aop = match bop {
                            HBin::Add => Some(pfman_hir::ty::ArithOp::Add),
                            HBin::Sub => Some(pfman_hir::ty::ArithOp::Sub),
                            HBin::Mul => Some(pfman_hir::ty::ArithOp::Mul),
                            HBin::Div => Some(pfman_hir::ty::ArithOp::Div),
                            HBin::Rem => Some(pfman_hir::ty::ArithOp::Rem),
                            _ => None,
                        };
                        match aop {
                            Some(aop) => base_of(pfman_hir::ty::arith_base(
                                aop,
                                pfman_hir::ty::Base::Fixed(hx),
                                pfman_hir::ty::Base::Fixed(hy),
                            ))
                            .unwrap_or(old.base),
                            None => old.base,
                        }
                    }
                    (Base::Float, _) | (_, Base::Float) => Base::Float,
                };
                let _ = f;
                let dims = if old.dims.is_empty() && bop == HBin::Mul && !v.dims.is_empty() {
                    v.dims.clone()
                } else {
                    old.dims.clone()
                };
                let r = self.binary(bop, &old, &v, Some((rb, dims)), e)?;
                self.release(&v);
                r
            }
        };
        self.store_to(lhs, v)?;
        self.expr_after_store(lhs)
    }

    fn expr_after_store(&mut self, lhs: ExprId) -> R<Value> {
        // the value of an assignment: the stored place, re-read (cheap: no copy)
        let body = &self.func().body;
        match body.expr(body.unparen(lhs)) {
            Expr::Local(l) => {
                let l = *l;
                self.read_local(l, lhs)
            }
            _ => Ok(Value {
                base: Base::Float,
                dims: vec![],
                elems: vec![Elem::K(0.0)],
            }),
        }
    }

    /// Resolves a place: the local and, per choice of a varying index, the
    /// condition flag and the element indices.
    fn place(&mut self, e: ExprId) -> R<Place> {
        let body = &self.func().body;
        match body.expr(body.unparen(e)).clone() {
            Expr::Local(l) => {
                let v = self.read_local(l, e)?;
                Ok((l, vec![(None, (0..v.elems.len()).collect())], v.dims))
            }
            Expr::Index { base, index } => {
                let (l, choices, dims) = self.place(base)?;
                let Some((&n, rest)) = dims.split_first() else {
                    return Err(self.unsupported("indexing a scalar", Some(e)));
                };
                let stride: usize = rest.iter().map(|&d| d as usize).product();
                let iv = self.expr(index)?;
                let mut out = Vec::new();
                if let Some(k) = iv.as_const() {
                    let k = clamp_index(k, n);
                    for (c, idx) in choices {
                        out.push((c, idx[k * stride..(k + 1) * stride].to_vec()));
                    }
                } else {
                    let flags = self.index_flags(&iv, n);
                    for (c, idx) in &choices {
                        for (k, fl) in flags.iter().enumerate() {
                            let cond = match c {
                                None => *fl,
                                Some(cf) => {
                                    let d = self.flag("index condition");
                                    self.emit(Instr::Bin {
                                        op: BinOp::And,
                                        d,
                                        a: Operand::Field(*cf),
                                        b: Operand::Field(*fl),
                                    });
                                    d
                                }
                            };
                            out.push((Some(cond), idx[k * stride..(k + 1) * stride].to_vec()));
                        }
                    }
                }
                self.release(&iv);
                Ok((l, out, rest.to_vec()))
            }
            _ => Err(self.unsupported("assignment to this expression", Some(e))),
        }
    }

    /// One flag per index value: 1 where the (clamped, floored) index equals it.
    fn index_flags(&mut self, iv: &Value, n: u32) -> Vec<Field> {
        let x = iv.elems.first().copied().unwrap_or(Elem::K(0.0));
        let ib = iv.base;
        // floor a float index
        let (x, xb) = if ib == Base::Float {
            let f = self.materialize(x, ib);
            let d = self.temp(Base::Float);
            self.emit(Instr::Un {
                op: UnOp::Floor,
                d,
                a: Operand::Field(f),
            });
            (Elem::F(d), Base::Float)
        } else {
            (x, ib)
        };
        let mut flags = Vec::new();
        for k in 0..n {
            let d = self.flag("index condition");
            let (op, kv) = if k == 0 && n > 1 {
                (CmpOp::Le, 0.0)
            } else if k + 1 == n && n > 1 {
                (CmpOp::Ge, f64::from(k))
            } else if n == 1 {
                (CmpOp::Ne, f64::NAN)
            } else {
                (CmpOp::Eq, f64::from(k))
            };
            if n == 1 {
                self.emit(Instr::Mov {
                    d,
                    a: imm(1.0, Base::BOOL),
                });
            } else {
                let r = self.cmp_elem(op, x, xb, Elem::K(kv), Base::INT);
                self.store_elem(d, r, Base::BOOL);
                self.release_elem(r);
            }
            flags.push(d);
        }
        if xb == Base::Float && ib == Base::Float {
            self.release_elem(x);
        }
        flags
    }

    fn store_to(&mut self, lhs: ExprId, v: Value) -> R<()> {
        let (l, choices, _) = self.place(lhs)?;
        let Some(cur) = self.fr().locals.get(l.index()).cloned().flatten() else {
            return Err(self.err(
                E_BINDING,
                "assignment to a variable without storage".into(),
                Some(lhs),
            ));
        };
        let mut cur = cur;
        let total: usize = choices.first().map_or(0, |c| c.1.len());
        let v = self.broadcast(v, total);
        for (cond, idx) in &choices {
            for (j, &i) in idx.iter().enumerate() {
                let src = *v.elems.get(j).or(v.elems.first()).unwrap_or(&Elem::K(0.0));
                let Some(slot) = cur.elems.get(i).copied() else {
                    continue;
                };
                match (slot, cond) {
                    (Elem::K(_), None) => {
                        if let Elem::K(x) = src {
                            let conv = quantize(quantize(x, v.base), cur.base);
                            cur.elems[i] = Elem::K(conv);
                        } else {
                            return Err(self.err(
                                E_BINDING,
                                "a varying value stored into a uniform variable".into(),
                                Some(lhs),
                            ));
                        }
                    }
                    (Elem::F(d), None) => self.store_elem(d, src, v.base),
                    (Elem::F(d), Some(c)) => {
                        let r = self.sel(Elem::F(*c), src, v.base, Elem::F(d), cur.base, cur.base);
                        self.store_elem(d, r, cur.base);
                        self.release_elem(r);
                    }
                    (Elem::K(_), Some(_)) => {
                        return Err(self.err(
                            E_BINDING,
                            "a varying index into a uniform array".into(),
                            Some(lhs),
                        ));
                    }
                }
            }
        }
        for (c, _) in &choices {
            if let Some(c) = c {
                self.mem.free(c.addr);
            }
        }
        self.release(&v);
        self.set_local_keep(l, cur);
        Ok(())
    }

    fn set_local_keep(&mut self, l: LocalId, v: Value) {
        if let Some(slot) = self.frm().locals.get_mut(l.index()) {
            *slot = Some(v);
        }
    }

    fn index(&mut self, base: ExprId, index: ExprId, e: ExprId) -> R<Value> {
        let bv = self.expr(base)?;
        let Some((&n, rest)) = bv.dims.split_first() else {
            return Err(self.unsupported("indexing a scalar", Some(e)));
        };
        let rest = rest.to_vec();
        let stride: usize = rest.iter().map(|&d| d as usize).product();
        let iv = self.expr(index)?;
        if let Some(k) = iv.as_const() {
            let k = clamp_index(k, n);
            let elems = bv
                .elems
                .get(k * stride..(k + 1) * stride)
                .map(<[Elem]>::to_vec)
                .unwrap_or_default();
            // release the parts of a temporary base that are not taken
            for (i, el) in bv.elems.iter().enumerate() {
                if i < k * stride || i >= (k + 1) * stride {
                    self.release_elem(*el);
                }
            }
            return Ok(Value {
                base: bv.base,
                dims: rest,
                elems,
            });
        }
        let flags = self.index_flags(&iv, n);
        self.release(&iv);
        let mut elems = Vec::new();
        for j in 0..stride {
            let mut acc = bv.elems.get(j).copied().unwrap_or(Elem::K(0.0));
            let mut acc_new = false;
            for (k, fl) in flags.iter().enumerate().skip(1) {
                let x = bv
                    .elems
                    .get(k * stride + j)
                    .copied()
                    .unwrap_or(Elem::K(0.0));
                let r = self.sel(Elem::F(*fl), x, bv.base, acc, bv.base, bv.base);
                if acc_new {
                    self.release_elem(acc);
                }
                acc = r;
                acc_new = true;
            }
            if !acc_new {
                acc = Elem::F(self.copy_elem(acc, bv.base));
            }
            elems.push(acc);
        }
        for f in flags {
            self.mem.free(f.addr);
        }
        self.release(&bv);
        Ok(Value {
            base: bv.base,
            dims: rest,
            elems,
        })
    }

    fn copy_elem(&mut self, e: Elem, b: Base) -> Field {
        let d = self.temp(b);
        self.store_elem(d, e, b);
        d
    }

    // ---------- element operations ----------

    /// Aligns a fixed operand to exponent `exp` (exact, widening up to 64 bits).
    fn align(&mut self, e: Elem, b: Base, exp: i32) -> (Elem, Base) {
        match b {
            Base::Fixed(f) if f.exp < exp => {
                let grow = (exp - f.exp) as u32;
                let max = if f.signed { 63 } else { 64 };
                let nf = FixedFmt::new(f.signed, (f.size + grow).min(max), exp);
                let nb = Base::Fixed(nf);
                (self.conv(e, b, nb), nb)
            }
            _ => (e, b),
        }
    }

    /// `x op y` into base `rb` (operands converted as the machine needs). Does not
    /// consume its operands.
    pub(crate) fn arith(
        &mut self,
        op: BinOp,
        x: Elem,
        xb: Base,
        y: Elem,
        yb: Base,
        rb: Base,
    ) -> Elem {
        if let (Elem::K(a), Elem::K(b)) = (x, y) {
            return Elem::K(host_arith(op, a, xb, b, yb, rb));
        }
        let (x2, xb2, y2, yb2) = match rb {
            Base::Float => (
                self.conv(x, xb, Base::Float),
                Base::Float,
                self.conv(y, yb, Base::Float),
                Base::Float,
            ),
            Base::Fixed(_) => {
                let xb0 = if xb == Base::Float { rb } else { xb };
                let yb0 = if yb == Base::Float { rb } else { yb };
                let x1 = self.conv(x, xb, xb0);
                let y1 = self.conv(y, yb, yb0);
                match op {
                    BinOp::Add | BinOp::Sub | BinOp::Rem | BinOp::Min | BinOp::Max => {
                        let ex = exp_of(xb0).max(exp_of(yb0));
                        let (x2, xb2) = self.align(x1, xb0, ex);
                        let (y2, yb2) = self.align(y1, yb0, ex);
                        if x2 != x1 {
                            self.drop_conv(x1, x);
                        }
                        if y2 != y1 {
                            self.drop_conv(y1, y);
                        }
                        (x2, xb2, y2, yb2)
                    }
                    BinOp::And | BinOp::Or | BinOp::Xor => {
                        let x2 = self.conv(x1, xb0, rb);
                        let y2 = self.conv(y1, yb0, rb);
                        if x2 != x1 {
                            self.drop_conv(x1, x);
                        }
                        if y2 != y1 {
                            self.drop_conv(y1, y);
                        }
                        (x2, rb, y2, rb)
                    }
                    _ => (x1, xb0, y1, yb0),
                }
            }
        };
        let d = self.temp(rb);
        // an immediate takes its own format; fixed div needs k in range
        let a = operand(x2, xb2);
        let b = operand(y2, yb2);
        self.emit(Instr::Bin { op, d, a, b });
        self.drop_conv(x2, x);
        self.drop_conv(y2, y);
        Elem::F(d)
    }

    pub(crate) fn neg(&mut self, x: Elem, xb: Base, rb: Base) -> Elem {
        if let Elem::K(a) = x {
            return Elem::K(quantize(-a, rb));
        }
        let x2 = self.conv(x, xb, if rb == Base::Float { Base::Float } else { xb });
        let d = self.temp(rb);
        self.emit(Instr::Un {
            op: UnOp::Neg,
            d,
            a: operand(x2, if rb == Base::Float { Base::Float } else { xb }),
        });
        self.drop_conv(x2, x);
        Elem::F(d)
    }

    pub(crate) fn un(&mut self, op: UnOp, x: Elem, b: Base) -> Elem {
        if let Elem::K(a) = x {
            let r = match op {
                UnOp::Neg => -a,
                UnOp::Abs => a.abs(),
                UnOp::Sqrt => {
                    if b == Base::Float {
                        f64::from((a as f32).sqrt())
                    } else if a < 0.0 {
                        0.0
                    } else {
                        a.sqrt()
                    }
                }
                UnOp::Floor => a.floor(),
                UnOp::Not => a,
            };
            return Elem::K(quantize(r, b));
        }
        let d = self.temp(b);
        self.emit(Instr::Un {
            op,
            d,
            a: operand(x, b),
        });
        Elem::F(d)
    }

    pub(crate) fn cmp_elem(&mut self, op: CmpOp, x: Elem, xb: Base, y: Elem, yb: Base) -> Elem {
        if let (Elem::K(a), Elem::K(b)) = (x, y) {
            let (a, b) = if xb == Base::Float || yb == Base::Float {
                (f64::from(a as f32), f64::from(b as f32))
            } else {
                (a, b)
            };
            let r = match op {
                CmpOp::Eq => a == b,
                CmpOp::Ne => a != b,
                CmpOp::Lt => a < b,
                CmpOp::Le => a <= b,
                CmpOp::Gt => a > b,
                CmpOp::Ge => a >= b,
            };
            return Elem::K(if r { 1.0 } else { 0.0 });
        }
        let (x2, xb2, y2, yb2) = if xb == Base::Float || yb == Base::Float {
            (
                self.conv(x, xb, Base::Float),
                Base::Float,
                self.conv(y, yb, Base::Float),
                Base::Float,
            )
        } else {
            let ex = exp_of(xb).max(exp_of(yb));
            let (x2, xb2) = self.align(x, xb, ex);
            let (y2, yb2) = self.align(y, yb, ex);
            // a constant takes the field's format when it is representable
            let yb2 = if let (Elem::K(v), Elem::F(_)) = (y2, x2) {
                if quantize(v, xb2) == v { xb2 } else { yb2 }
            } else {
                yb2
            };
            let xb2 = if let (Elem::K(v), Elem::F(_)) = (x2, y2) {
                if quantize(v, yb2) == v { yb2 } else { xb2 }
            } else {
                xb2
            };
            (x2, xb2, y2, yb2)
        };
        let d = self.temp(Base::BOOL);
        self.emit(Instr::Cmp {
            op,
            d,
            a: operand(x2, xb2),
            b: operand(y2, yb2),
        });
        self.drop_conv(x2, x);
        self.drop_conv(y2, y);
        Elem::F(d)
    }

    /// `c ? x : y` into `rb`.
    pub(crate) fn sel(&mut self, c: Elem, x: Elem, xb: Base, y: Elem, yb: Base, rb: Base) -> Elem {
        if let Elem::K(k) = c {
            let (v, vb) = if k != 0.0 { (x, xb) } else { (y, yb) };
            return match v {
                Elem::K(a) => Elem::K(quantize(a, rb)),
                Elem::F(_) => {
                    let r = self.conv(v, vb, rb);
                    if r == v {
                        Elem::F(self.copy_elem(v, rb))
                    } else {
                        r
                    }
                }
            };
        }
        let (x2, xb2, y2, yb2) = if rb == Base::Float {
            (self.conv(x, xb, rb), rb, self.conv(y, yb, rb), rb)
        } else {
            let ex = exp_of(xb).max(exp_of(yb));
            let (x2, xb2) = self.align(x, xb, ex);
            let (y2, yb2) = self.align(y, yb, ex);
            (x2, xb2, y2, yb2)
        };
        let d = self.temp(rb);
        self.emit(Instr::Sel {
            d,
            c: operand(c, Base::BOOL),
            a: operand(x2, xb2),
            b: operand(y2, yb2),
        });
        self.drop_conv(x2, x);
        self.drop_conv(y2, y);
        Elem::F(d)
    }

    fn rem(&mut self, x: Elem, xb: Base, y: Elem, yb: Base, rb: Base) -> Elem {
        if rb == Base::Float {
            // C's fmod: x - y * trunc(x / y)
            let q = self.arith(BinOp::Div, x, xb, y, yb, Base::Float);
            let t = self.trunc(q);
            self.release_elem(q);
            let p = self.arith(BinOp::Mul, y, yb, t, Base::Float, Base::Float);
            self.release_elem(t);
            let r = self.arith(BinOp::Sub, x, xb, p, Base::Float, Base::Float);
            self.release_elem(p);
            r
        } else {
            self.arith(BinOp::Rem, x, xb, y, yb, rb)
        }
    }

    /// Truncation toward zero of a float.
    pub(crate) fn trunc(&mut self, q: Elem) -> Elem {
        let a = self.un(UnOp::Abs, q, Base::Float);
        let fl = self.un(UnOp::Floor, a, Base::Float);
        self.release_elem(a);
        let neg = self.cmp_elem(CmpOp::Lt, q, Base::Float, Elem::K(0.0), Base::Float);
        let nf = self.neg(fl, Base::Float, Base::Float);
        let r = self.sel(neg, nf, Base::Float, fl, Base::Float, Base::Float);
        self.release_elem(nf);
        self.release_elem(fl);
        self.release_elem(neg);
        r
    }

    fn shift(&mut self, op: ShiftOp, x: Elem, xb: Base, y: Elem, yb: Base, rb: Base) -> Elem {
        let Elem::K(k) = y else {
            return self.varying_shift(op, x, xb, y, yb, rb);
        };
        let k = k.max(0.0) as u32;
        if let Elem::K(a) = x {
            let Base::Fixed(f) = xb else {
                return Elem::K(a);
            };
            let s = (a * 2f64.powi(f.exp)).round() as i128;
            let w = f.width();
            let mask: i128 = if w >= 64 {
                (1i128 << 64) - 1
            } else {
                (1i128 << w) - 1
            };
            let r = match op {
                ShiftOp::Shl => {
                    let v = if k >= w { 0 } else { (s << k) & mask };
                    // reinterpret in the signedness
                    if f.signed && w < 128 && v >> (w - 1) & 1 == 1 {
                        v - (1i128 << w)
                    } else {
                        v
                    }
                }
                ShiftOp::Shr => {
                    if k >= w {
                        if s < 0 { -1 } else { 0 }
                    } else {
                        s >> k
                    }
                }
            };
            return Elem::K(quantize(r as f64 / 2f64.powi(f.exp), rb));
        }
        let x2 = self.conv(x, xb, rb);
        let d = self.temp(rb);
        self.emit(Instr::Shift {
            op,
            d,
            a: operand(x2, rb),
            amount: ShiftAmount::Imm(k),
        });
        self.drop_conv(x2, x);
        Elem::F(d)
    }

    /// `x << y` / `x >> y` with a per-pixel amount: the amount floored, held at
    /// 0 below and at 127 above (every amount past the width acts alike) in a
    /// `u.fixed<7,0>` field, then the machine's shift by a field (a sequence of
    /// conditional shifts by 1, 2, 4, … 64, as its cost says).
    fn varying_shift(
        &mut self,
        op: ShiftOp,
        x: Elem,
        xb: Base,
        y: Elem,
        yb: Base,
        rb: Base,
    ) -> Elem {
        let amount_fmt = Base::Fixed(FixedFmt::u(SHIFT_AMOUNT_BITS, 0));
        let floored = match yb {
            Base::Float => self.un(UnOp::Floor, y, Base::Float),
            Base::Fixed(f) if f.exp > 0 => {
                let int = FixedFmt::new(
                    f.signed,
                    (f.size as i64 - i64::from(f.exp)).clamp(1, 63) as u32,
                    0,
                );
                let d = self.temp(Base::Fixed(int));
                self.emit(Instr::Cvt {
                    d,
                    a: operand(y, yb),
                    mode: CvtMode::Wrap,
                });
                Elem::F(d)
            }
            Base::Fixed(_) => y,
        };
        let fb = match yb {
            Base::Fixed(f) if f.exp > 0 => Base::Fixed(FixedFmt::new(
                f.signed,
                (f.size as i64 - i64::from(f.exp)).clamp(1, 63) as u32,
                0,
            )),
            other => other,
        };
        // rounding an integer into u.fixed<7,0> saturates: negative → 0, ≥ 128 → 127
        let amount = self.conv(floored, fb, amount_fmt);
        if floored != y {
            self.drop_conv(floored, amount);
        }
        let amount_field = self.materialize(amount, amount_fmt);
        let x1 = self.conv(x, xb, rb);
        let x2 = self.materialize(x1, rb);
        let d = self.temp(rb);
        self.emit(Instr::Shift {
            op,
            d,
            a: Operand::Field(x2),
            amount: ShiftAmount::Field(amount_field),
        });
        self.drop_conv(Elem::F(x2), x);
        if Elem::F(amount_field) != y {
            self.release_elem(Elem::F(amount_field));
        }
        Elem::F(d)
    }

    pub(crate) fn cross(&mut self, a: &Value, b: &Value, rb: Base) -> Value {
        let idx = [(1, 2), (2, 0), (0, 1)];
        let mut elems = Vec::new();
        for (i, j) in idx {
            let p = self.arith(
                BinOp::Mul,
                a.elems.get(i).copied().unwrap_or(Elem::K(0.0)),
                a.base,
                b.elems.get(j).copied().unwrap_or(Elem::K(0.0)),
                b.base,
                rb,
            );
            let q = self.arith(
                BinOp::Mul,
                a.elems.get(j).copied().unwrap_or(Elem::K(0.0)),
                a.base,
                b.elems.get(i).copied().unwrap_or(Elem::K(0.0)),
                b.base,
                rb,
            );
            let r = self.arith(BinOp::Sub, p, rb, q, rb, rb);
            self.release_elem(p);
            self.release_elem(q);
            elems.push(r);
        }
        Value {
            base: rb,
            dims: vec![3],
            elems,
        }
    }

    // ---------- calls ----------

    fn call(&mut self, e: ExprId, callee: &str, args: &[ExprId]) -> R<Value> {
        let f = self.func();
        let info = f.inf.calls.get(&e).cloned();
        let rt = hir_base(&f.inf, e);
        let Some(info) = info else {
            return Err(self.unsupported(&format!("the call of `{callee}`"), Some(e)));
        };
        match info.callee {
            Callee::Intrinsic(i) => self.intrinsic(i, e, args, rt),
            Callee::Fn(loc) => {
                let unit = self.unit();
                let is_prelude = Some(loc.file) == unit.prelude;
                let slot = unit.files.iter().position(|x| x.0 == loc.file);
                let key: Option<FnKey> = slot.map(|s| (s, loc.index));
                let key = key.map(|k| unit.links.get(&k).copied().unwrap_or(k));
                let target = key.and_then(|k| unit.funcs.get(&k).map(|fd| (k, fd)));
                match target {
                    Some((k, fd)) if fd.sig.has_body && !is_prelude => self.call_user(k, e, args),
                    _ => {
                        let mut vals = Vec::new();
                        for a in args {
                            vals.push(self.expr(*a)?);
                        }
                        let r = self.builtin(callee, &vals, rt.clone(), e);
                        for v in &vals {
                            self.release(v);
                        }
                        r
                    }
                }
            }
        }
    }

    fn call_user(&mut self, key: FnKey, e: ExprId, args: &[ExprId]) -> R<Value> {
        let unit = self.unit();
        let Some(fd) = unit.funcs.get(&key) else {
            return Err(self.unsupported("this call", Some(e)));
        };
        if self.frames.len() as u32 >= self.call_limit {
            let mut d = self.err(
                E_RUNAWAY,
                format!(
                    "the calls of `{}` nest more than {} deep on the host",
                    fd.name, self.call_limit
                ),
                Some(e),
            );
            d.help = Some("a uniform recursion must reach a case that does not recurse".into());
            return Err(d);
        }
        let mut vals = Vec::new();
        for a in args {
            vals.push(self.expr(*a)?);
        }
        self.run_function(unit, fd, vals, &UniformArgs::new())
    }

    /// Runs function `fd` with positional argument values (then `named` uniform
    /// values, then defaults) and returns its result.
    pub(crate) fn run_function(
        &mut self,
        unit: &'u CompiledUnit,
        fd: &'u FuncData,
        mut vals: Vec<Value>,
        named: &UniformArgs,
    ) -> R<Value> {
        let nloc = fd.body.locals.len();
        let caller = self.cur;
        self.frames.push(Frame {
            unit,
            f: fd,
            locals: vec![None; nloc],
            owned: vec![false; nloc],
            ret: None,
            alive: None,
            vdepth0: self.vdepth,
            loops: Vec::new(),
        });
        self.cur = self.frames.len() - 1;
        vals.reverse();
        let result = (|| -> R<Value> {
            for (pi, &l) in fd.body.params.iter().enumerate() {
                let Some(ps) = fd.sig.params.get(pi) else {
                    continue;
                };
                let Some(pb) = base_of(ps.ty.base) else {
                    continue;
                };
                let n = ps.ty.element_count() as usize;
                if ps.is_rc {
                    let v = match self.ctx.get(&ps.name).cloned() {
                        Some(v) => v,
                        // a surface reads these only inside illuminance, which binds them
                        None if matches!(ps.name.as_str(), "px_rc_l" | "px_rc_cl") => Value {
                            base: pb,
                            dims: ps.ty.dims.clone(),
                            elems: vec![Elem::K(0.0); n],
                        },
                        None => {
                            return Err(self.err(
                                E_BINDING,
                                format!(
                                    "the rendering context does not provide `{}` here",
                                    ps.name
                                ),
                                None,
                            ));
                        }
                    };
                    let v = if v.base == pb {
                        v
                    } else {
                        // a shader declaring another format: a converted copy
                        let fields: Vec<Field> =
                            (0..n).map(|_| self.var_field(pb, &ps.name)).collect();
                        for (d, s) in fields.iter().zip(v.elems.iter()) {
                            self.store_elem(*d, *s, v.base);
                        }
                        self.frm().owned.resize(nloc, false);
                        Value {
                            base: pb,
                            dims: ps.ty.dims.clone(),
                            elems: fields.into_iter().map(Elem::F).collect(),
                        }
                    };
                    let owned = self.ctx.get(&ps.name).is_some_and(|c| c.base != v.base);
                    self.set_local(l, v, owned);
                    continue;
                }
                // a parameter of the root the pipeline wrote per pixel: its fields
                let pixel = if self.frames.len() == 1 {
                    self.param_fields.get(&ps.name).cloned()
                } else {
                    None
                };
                if let Some(fs) = pixel.filter(|_| vals.is_empty()) {
                    let fb = fs
                        .first()
                        .and_then(|f| Base::of_format(f.fmt))
                        .unwrap_or(pb);
                    let q = fd.inf.local_type(l).map_or(ps.qual, |t| t.1);
                    if fs.len() != n || q == Qual::Uniform {
                        return Err(self.err(
                            E_BINDING,
                            if q == Qual::Uniform {
                                format!("uniform parameter `{}` bound to pixel fields", ps.name)
                            } else {
                                format!(
                                    "parameter `{}` takes {n} value(s); {} pixel fields were bound",
                                    ps.name,
                                    fs.len()
                                )
                            },
                            None,
                        ));
                    }
                    let v = Value {
                        base: fb,
                        dims: ps.ty.dims.clone(),
                        elems: fs.iter().map(|f| Elem::F(*f)).collect(),
                    };
                    if fb == pb {
                        // read in place: the G-buffer's copy is this pixel's own
                        self.set_local(l, v, false);
                    } else {
                        // another format: a converted copy
                        let fields: Vec<Field> =
                            (0..n).map(|_| self.var_field(pb, &ps.name)).collect();
                        for (d, s) in fields.iter().zip(v.elems.iter()) {
                            self.store_elem(*d, *s, fb);
                        }
                        let c = Value {
                            base: pb,
                            dims: ps.ty.dims.clone(),
                            elems: fields.into_iter().map(Elem::F).collect(),
                        };
                        self.set_local(l, c, true);
                    }
                    continue;
                }
                let arg = if let Some(v) = vals.pop() {
                    v
                } else if let Some(xs) = named.get(&ps.name) {
                    if xs.len() != n && xs.len() != 1 {
                        return Err(self.err(
                            E_BINDING,
                            format!(
                                "parameter `{}` takes {n} value(s); {} were given",
                                ps.name,
                                xs.len()
                            ),
                            None,
                        ));
                    }
                    Value {
                        base: pb,
                        dims: ps.ty.dims.clone(),
                        elems: (0..n)
                            .map(|i| {
                                Elem::K(quantize(*xs.get(i).or(xs.first()).unwrap_or(&0.0), pb))
                            })
                            .collect(),
                    }
                } else if let Some(Some(cv)) = fd.defaults.get(pi) {
                    let mut el = Vec::new();
                    flatten_const(cv, &mut el);
                    Value {
                        base: pb,
                        dims: ps.ty.dims.clone(),
                        elems: (0..n)
                            .map(|i| {
                                Elem::K(quantize(*el.get(i).or(el.first()).unwrap_or(&0.0), pb))
                            })
                            .collect(),
                    }
                } else {
                    return Err(self.err(
                        E_BINDING,
                        format!("parameter `{}` has no value and no default", ps.name),
                        None,
                    ));
                };
                let arg = self.convert(arg, pb);
                let arg = self.broadcast(arg, n);
                let q = fd.inf.local_type(l).map_or(ps.qual, |t| t.1);
                if arg.is_uniform() {
                    let mut a = arg;
                    a.dims = ps.ty.dims.clone();
                    self.set_local(l, a, false);
                } else if q == Qual::Uniform {
                    return Err(self.err(
                        E_BINDING,
                        format!("a varying value passed to uniform parameter `{}`", ps.name),
                        None,
                    ));
                } else {
                    // pass by value: a copy the callee may write
                    let fields: Vec<Field> = (0..n).map(|_| self.var_field(pb, &ps.name)).collect();
                    for (d, s) in fields.iter().zip(arg.elems.iter()) {
                        self.store_elem(*d, *s, pb);
                    }
                    self.release(&arg);
                    let v = Value {
                        base: pb,
                        dims: ps.ty.dims.clone(),
                        elems: fields.into_iter().map(Elem::F).collect(),
                    };
                    self.set_local(l, v, true);
                }
            }
            let has_vret = fd
                .body
                .root
                .is_some_and(|r| varying_return(&fd.body, &fd.inf, r, false));
            let save = if has_vret {
                let s = self.en_save("saved enable (function)");
                let a = self.flag(&format!("`{}` still running", fd.name));
                self.emit(Instr::Mov {
                    d: a,
                    a: imm(1.0, Base::BOOL),
                });
                self.exits.push(a);
                self.frm().alive = Some(a);
                Some(s)
            } else {
                None
            };
            let r = match fd.body.root {
                Some(root) => self.stmt(root),
                None => Ok(Flow::Normal),
            };
            if let Some(s) = save {
                self.exits.pop();
                if let Some(a) = self.fr().alive {
                    self.mem.free(a.addr);
                }
                self.en_restore(s);
            }
            r?;
            // outputs the shader declared in another format than the context's:
            // converted back into the context's fields
            for (pi, &l) in fd.body.params.iter().enumerate() {
                let Some(ps) = fd.sig.params.get(pi) else {
                    continue;
                };
                if !ps.is_rc
                    || !matches!(
                        ps.name.as_str(),
                        "px_rc_ci" | "px_rc_oi" | "px_rc_cl" | "px_rc_l"
                    )
                {
                    continue;
                }
                let (Some(ctxv), Some(Some(v))) = (
                    self.ctx.get(&ps.name).cloned(),
                    self.fr().locals.get(l.index()).cloned(),
                ) else {
                    continue;
                };
                if ctxv.base != v.base {
                    for (d, src) in ctxv.fields().zip(v.elems.iter()) {
                        self.store_elem(d, *src, v.base);
                    }
                }
            }
            let ret = self.frm().ret.take();
            Ok(ret.unwrap_or(Value {
                base: Base::Float,
                dims: vec![],
                elems: vec![],
            }))
        })();
        // free the frame's variables
        let fr = self.frames.pop();
        self.cur = caller;
        if let Some(fr) = fr {
            for (v, owned) in fr.locals.iter().zip(fr.owned.iter()) {
                if let (Some(v), true) = (v, owned) {
                    for f in v.fields() {
                        self.mem.free(f.addr);
                    }
                }
            }
        }
        let r = result?;
        // the result slot becomes the caller's temporary
        for f in r.fields() {
            self.mem.make_temp(f.addr);
        }
        Ok(r)
    }

    fn intrinsic(
        &mut self,
        i: Intrinsic,
        e: ExprId,
        args: &[ExprId],
        rt: Option<(Base, Vec<u32>, Qual)>,
    ) -> R<Value> {
        match i {
            Intrinsic::Printf => self.printf(e, args),
            Intrinsic::Diffuse | Intrinsic::Specular | Intrinsic::Phong => {
                // not prefetched (inside an illuminance body or a nested call): its own pass
                self.prefetch_one(e)?;
                let key = (self.cur_id(), e);
                match self.memo.remove(&key) {
                    Some(v) => {
                        for f in v.fields() {
                            self.mem.make_temp(f.addr);
                        }
                        Ok(v)
                    }
                    None => Err(self.unsupported("this light-loop call", Some(e))),
                }
            }
            _ => {
                let mut vals = Vec::new();
                for a in args {
                    vals.push(self.expr(*a)?);
                }
                let name = i.name();
                let r = self.builtin(name, &vals, rt, e);
                for v in &vals {
                    self.release(v);
                }
                r
            }
        }
    }

    fn printf(&mut self, _e: ExprId, args: &[ExprId]) -> R<Value> {
        let body = &self.func().body;
        let fmt = match args.first().map(|a| body.expr(body.unparen(*a))) {
            Some(Expr::String(s)) => s.trim_matches('"').to_string(),
            _ => String::new(),
        };
        let mut vals = Vec::new();
        for a in args.iter().skip(1) {
            vals.push(self.expr(*a)?);
        }
        // uniform values are formatted on the host; varying ones are traced fields
        let mut text = String::new();
        let mut fields = Vec::new();
        let mut it = vals.iter();
        let mut chars = fmt.chars().peekable();
        while let Some(c) = chars.next() {
            if c == '%' {
                if chars.peek() == Some(&'%') {
                    chars.next();
                    text.push('%');
                    continue;
                }
                while let Some(&d) = chars.peek() {
                    chars.next();
                    if d.is_ascii_alphabetic() {
                        break;
                    }
                }
                if let Some(v) = it.next() {
                    for (k, el) in v.elems.iter().enumerate() {
                        if k > 0 {
                            text.push(' ');
                        }
                        match el {
                            Elem::K(x) => text.push_str(&format!("{x}")),
                            Elem::F(f) => {
                                text.push_str(&format!("<m[{}]>", f.addr));
                                fields.push(*f);
                            }
                        }
                    }
                }
            } else if c == '\\' && chars.peek() == Some(&'n') {
                chars.next();
            } else {
                text.push(c);
            }
        }
        self.emit(Instr::Print { text, fields });
        for v in &vals {
            self.release(v);
        }
        Ok(Value {
            base: Base::Float,
            dims: vec![],
            elems: vec![],
        })
    }

    // ---------- lights ----------

    /// Finds the light-loop calls of a statement's expressions, evaluates their
    /// arguments and runs one fused pass over the lights; their results wait in
    /// the memo.
    fn prefetch_light_calls(&mut self, roots: &[ExprId]) -> R<()> {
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

    fn prefetch_one(&mut self, e: ExprId) -> R<()> {
        self.fused_pass(&[e])
    }

    fn fused_pass(&mut self, calls: &[ExprId]) -> R<()> {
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
    pub(crate) fn light_pass(&mut self, work: LightWork) -> R<()> {
        let lights = self.lights.clone();
        let saved = self.light_work.replace(work);
        let surface = self.cur;
        let mut result = Ok(());
        for (unit, args) in lights {
            if unit.is_ambient_light() {
                continue;
            }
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
        self.light_work = saved;
        result
    }

    /// At the end of a light's `illuminate`/`solar` body (its cone mask on): the
    /// surface's per-light work, with L toward the light and Cl bound.
    fn per_light_work(&mut self) -> R<()> {
        // the surface's work, not the light's code
        let was = std::mem::replace(&mut self.in_light, false);
        let r = self.per_light_work_in();
        self.in_light = was;
        r
    }

    fn per_light_work_in(&mut self) -> R<()> {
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
                    saved.push((lid, self.fr().locals.get(lid.index()).cloned().flatten()));
                    self.set_local(lid, v, false);
                }
            }
            self.vdepth += 1;
            let r = self.stmt(stmt);
            self.vdepth -= 1;
            for (lid, old) in saved {
                if let Some(slot) = self.frm().locals.get_mut(lid.index()) {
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

    fn stmt_light(&mut self, s: StmtId, kind: LightStmt, args: &[ExprId], body: StmtId) -> R<Flow> {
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
                // px_rc_l: from the light to the point (illuminate) or the axis
                // (solar, which needs no position)
                let dir = if is_solar {
                    vals.first()
                        .cloned()
                        .unwrap_or(Value::konst(Base::Float, 0.0))
                } else {
                    let Some(p) = self.ctx.get("px_rc_p").cloned() else {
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

    /// `ambient()`: the sum of the ambient lights' colors.
    pub(crate) fn ambient(&mut self) -> R<Value> {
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

/// A place: the local, per choice of a varying index its condition flag and
/// element indices, and the remaining dimensions.
type Place = (LocalId, Vec<(Option<Field>, Vec<usize>)>, Vec<u32>);

fn restore_ctx(ctx: &mut BTreeMap<String, Value>, name: &str, old: Option<Value>) {
    match old {
        Some(v) => {
            ctx.insert(name.into(), v);
        }
        None => {
            ctx.remove(name);
        }
    }
}

/// The largest fixed-point exponent magnitude the machine's formats take.
const MAX_EXPONENT: i32 = 256;

/// Bits of a per-pixel shift amount (`u.fixed<7,0>`: 0–127, past every width).
const SHIFT_AMOUNT_BITS: u32 = 7;

fn exp_of(b: Base) -> i32 {
    match b {
        Base::Fixed(f) => f.exp,
        Base::Float => 0,
    }
}

fn clamp_index(k: f64, n: u32) -> usize {
    let k = k.floor();
    if k.is_nan() || k < 0.0 {
        0
    } else {
        (k as u64).min(u64::from(n.saturating_sub(1))) as usize
    }
}

/// Host arithmetic with the machine's rounding.
pub(crate) fn host_arith(op: BinOp, a: f64, ab: Base, b: f64, bb: Base, rb: Base) -> f64 {
    if rb == Base::Float {
        let (x, y) = (quantize(a, ab) as f32, quantize(b, bb) as f32);
        let r = match op {
            BinOp::Add => x + y,
            BinOp::Sub => x - y,
            BinOp::Mul => x * y,
            BinOp::Div => x / y,
            BinOp::Rem => x % y,
            BinOp::Min => {
                if x.is_nan() {
                    y
                } else if y.is_nan() {
                    x
                } else {
                    x.min(y)
                }
            }
            BinOp::Max => {
                if x.is_nan() {
                    y
                } else if y.is_nan() {
                    x
                } else {
                    x.max(y)
                }
            }
            BinOp::And | BinOp::Or | BinOp::Xor => x,
        };
        return f64::from(r);
    }
    let r = match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => {
            if b == 0.0 {
                if a > 0.0 {
                    f64::INFINITY
                } else if a < 0.0 {
                    f64::NEG_INFINITY
                } else {
                    0.0
                }
            } else {
                a / b
            }
        }
        BinOp::Rem => {
            if b == 0.0 {
                a
            } else {
                a % b
            }
        }
        BinOp::Min => a.min(b),
        BinOp::Max => a.max(b),
        BinOp::And | BinOp::Or | BinOp::Xor => {
            let Base::Fixed(f) = rb else { return a };
            let s =
                |v: f64| ((v * 2f64.powi(f.exp)).round() as i128) & (((1i128) << f.width()) - 1);
            let (x, y) = (s(a), s(b));
            let r = match op {
                BinOp::And => x & y,
                BinOp::Or => x | y,
                _ => x ^ y,
            };
            let r = if f.signed && (r >> (f.width() - 1)) & 1 == 1 {
                r - (1i128 << f.width())
            } else {
                r
            };
            r as f64 / 2f64.powi(f.exp)
        }
    };
    let r = if r.is_infinite() {
        if r > 0.0 { 1e300 } else { -1e300 }
    } else {
        r
    };
    quantize(r, rb)
}

pub(crate) fn flatten_const(c: &ConstVal, out: &mut Vec<f64>) {
    match c {
        ConstVal::Array(items) => {
            for i in items {
                flatten_const(i, out);
            }
        }
        ConstVal::Exact(d) => out.push(d.to_f64()),
        ConstVal::Float(b) => out.push(f64::from(f32::from_bits(*b))),
    }
}

fn einstein_indices(body: &pfman_hir::hir::Body, e: ExprId, out: &mut Vec<u32>) {
    if let Expr::Einstein(n) = body.expr(e) {
        out.push(*n);
    }
    pfman_hir::infer::for_each_child(body.expr(e), |c| einstein_indices(body, c, out));
}

fn uses_einstein(body: &pfman_hir::hir::Body, e: ExprId) -> bool {
    let mut v = Vec::new();
    einstein_indices(body, e, &mut v);
    !v.is_empty()
}

/// The extent of index `$n` in the left-hand side `e`.
fn index_extent(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    e: ExprId,
    n: u32,
) -> Option<u32> {
    match body.expr(e) {
        Expr::Index { base, index } => {
            if matches!(body.expr(body.unparen(*index)), Expr::Einstein(k) if *k == n) {
                let (ty, _) = inf.expr_type(*base)?;
                return ty.dims.first().copied();
            }
            index_extent(body, inf, *base, n).or_else(|| index_extent(body, inf, *index, n))
        }
        Expr::Paren(x) => index_extent(body, inf, *x, n),
        _ => None,
    }
}

/// The extent of index `$n` anywhere in `e`.
fn any_extent(
    body: &pfman_hir::hir::Body,
    inf: &pfman_hir::infer::InferenceResult,
    e: ExprId,
    n: u32,
) -> Option<u32> {
    if let Expr::Index { base, index } = body.expr(e)
        && matches!(body.expr(body.unparen(*index)), Expr::Einstein(k) if *k == n)
    {
        return inf.expr_type(*base).and_then(|t| t.0.dims.first().copied());
    }
    let mut found = None;
    pfman_hir::infer::for_each_child(body.expr(e), |c| {
        if found.is_none() {
            found = any_extent(body, inf, c, n);
        }
    });
    found
}

fn collect_light_calls(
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

fn is_varying_cond(inf: &pfman_hir::infer::InferenceResult, c: ExprId) -> bool {
    inf.expr_type(c).is_some_and(|t| t.1 == Qual::Varying)
}

/// Whether a loop body has `break` / `continue` under a varying `if` (not in a
/// nested loop).
fn varying_exits(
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
fn varying_return(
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

fn loop_name(body: &pfman_hir::hir::Body, s: StmtId) -> &'static str {
    match body.stmt(s) {
        Stmt::While { .. } => "while loop",
        Stmt::DoUntil { .. } => "do-until loop",
        _ => "for loop",
    }
}

impl CompiledUnit {
    /// Runs the host program: binds the context, the uniform arguments and the
    /// lights, runs the root function and returns the stream, or the first E06xx
    /// error (out of memory, runaway loop, unsupported construct, binding).
    ///
    /// The host program runs on a helper thread with a large stack, so deep
    /// uniform recursion stops at the call limit (E0602), not at the host's stack.
    #[allow(clippy::result_large_err)] // one diagnostic per emission, on the error path
    pub fn emit_with<'a>(
        &'a self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        opts: &mut EmitOptions<'a>,
    ) -> Result<Emitted, FileDiagnostic> {
        let run = std::thread::scope(|sc| {
            std::thread::Builder::new()
                .stack_size(HOST_STACK)
                .spawn_scoped(sc, || self.emit_on_this_thread(args, layout, preset, opts))
                .ok()
                .map(|h| h.join())
        });
        match run {
            Some(Ok(r)) => r,
            // no thread could be made (or it failed): run here
            _ => self.emit_on_this_thread(args, layout, preset, opts),
        }
    }

    #[allow(clippy::result_large_err)]
    fn emit_on_this_thread<'a>(
        &'a self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        opts: &mut EmitOptions<'a>,
    ) -> Result<Emitted, FileDiagnostic> {
        let Some(fd) = self.funcs.get(&self.root) else {
            return Err(FileDiagnostic {
                code: E_BINDING.into(),
                severity: pfman_diag::Severity::Error,
                message: "the unit has no root function".into(),
                file: self.root_file,
                range: rowan::TextRange::default(),
                label: String::new(),
                labels: vec![],
                notes: vec![],
                help: None,
                fix: None,
            });
        };
        let any = std::mem::replace(&mut opts.any, Box::new(AssumeAny));
        let mut em = Em {
            out: Vec::new(),
            light_code: Vec::new(),
            in_light: false,
            mem: Alloc::new(),
            reserved: layout.ranges(),
            frames: Vec::new(),
            cur: 0,
            open: Vec::new(),
            exits: Vec::new(),
            vdepth: 0,
            ein: BTreeMap::new(),
            memo: HashMap::new(),
            ctx: BTreeMap::new(),
            lights: opts.lights.lights.clone(),
            any,
            loop_limit: opts.loop_limit,
            call_limit: opts.call_limit,
            light_work: None,
            light_runs: 0,
            light_surface: None,
            param_fields: layout.params.clone(),
        };
        for (name, fields) in &layout.fields {
            let Some(b) = fields.first().and_then(|f| Base::of_format(f.fmt)) else {
                continue;
            };
            em.ctx.insert(
                name.clone(),
                Value {
                    base: b,
                    dims: if fields.len() > 1 {
                        vec![fields.len() as u32]
                    } else {
                        vec![]
                    },
                    elems: fields.iter().map(|f| Elem::F(*f)).collect(),
                },
            );
        }
        // a shader run outside the light pass still has px_rc_l / px_rc_cl storage
        if fd.sig.kind == Some(pfman_hir::hir::ShadingKind::Light) {
            for n in ["px_rc_l", "px_rc_cl"] {
                if !em.ctx.contains_key(n) {
                    let fs: Vec<Field> = (0..3).map(|_| em.var_field(Base::Float, n)).collect();
                    em.ctx.insert(
                        n.into(),
                        Value {
                            base: Base::Float,
                            dims: vec![3],
                            elems: fs.into_iter().map(Elem::F).collect(),
                        },
                    );
                }
            }
        }
        // check the named arguments exist
        for k in args.keys() {
            if !fd.sig.params.iter().any(|p| &p.name == k && !p.is_rc) {
                let mut d = self.diag(
                    fd,
                    E_BINDING,
                    format!("`{}` has no parameter `{k}`", fd.name),
                    None,
                );
                d.help = Some(format!(
                    "its parameters are: {}",
                    fd.sig
                        .params
                        .iter()
                        .filter(|p| !p.is_rc)
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                return Err(d);
            }
        }
        let r = em.run_function(self, fd, Vec::new(), args);
        opts.any = std::mem::replace(&mut em.any, Box::new(AssumeAny));
        let v = r.map_err(|b| *b)?;
        em.release(&v);
        // context fields the shader wrote in another format were converted at entry:
        // nothing to write back for float layouts (the common case)
        let mut out = std::mem::take(&mut em.out);
        let packing = pack(&mut out, &em.mem, &em.reserved);
        // the machine's fixed formats have exponents in −256..=256; a format the
        // language allows (or a product of two) can pass that
        let mut far: Option<i32> = None;
        for ins in out.iter_mut() {
            crate::alloc::fields_mut(ins, &mut |f: &mut Field| {
                if let Some(x) = f.fmt.fixed()
                    && !(-MAX_EXPONENT..=MAX_EXPONENT).contains(&x.exp)
                    && far.is_none_or(|e| x.exp.abs() > e.abs())
                {
                    far = Some(x.exp);
                }
            });
        }
        if let Some(exp) = far {
            let mut d = self.diag(
                fd,
                E_UNSUPPORTED,
                format!(
                    "`{}` computes in a fixed format with exponent {exp}, beyond the machine's −{MAX_EXPONENT}..={MAX_EXPONENT}",
                    fd.name
                ),
                None,
            );
            d.help = Some("use fixed formats whose exponents (and those of their products) stay within ±256, or float".into());
            return Err(d);
        }
        let peak = packing.peak;
        if peak > preset.mem_bits {
            let mut d = self.diag(
                fd,
                E_MEMORY,
                format!(
                    "`{}` needs {peak} bits of pixel memory; the `{}` preset has {}",
                    fd.name, preset.name, preset.mem_bits
                ),
                None,
            );
            let largest: Vec<String> = packing
                .at_peak
                .iter()
                .take(6)
                .map(|(n, w)| format!("{n}: {w} bits"))
                .collect();
            d.label = "does not fit".into();
            d.notes
                .push(format!("largest at the peak: {}", largest.join(", ")));
            d.help = Some("use narrower fixed formats, fewer live arrays, or a preset with more memory (--set mem_bits=N)".into());
            return Err(d);
        }
        let mut light_code: Vec<(usize, usize)> = Vec::new();
        for (i, _) in em.light_code.iter().enumerate().filter(|(_, l)| **l) {
            match light_code.last_mut() {
                Some((s, n)) if *s + *n == i => *n += 1,
                _ => light_code.push((i, 1)),
            }
        }
        let stats = EmitStats {
            peak_bits: peak,
            light_runs: em.light_runs,
            instructions: out.len(),
            light_code,
        };
        Ok(Emitted {
            stream: Stream::new(out),
            stats,
        })
    }
}
