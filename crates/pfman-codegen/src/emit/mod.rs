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
//!
//! This module holds the emitter's state and its primitives (fields, temporaries,
//! conversions, enable scopes); the rest is one file per job:
//! - `stmt`: statements and varying control flow;
//! - `expr`: expressions and operators on whole values;
//! - `einstein`: Einstein-notation statements and sums;
//! - `place`: assignment and indexing;
//! - `arith`: operations on single elements, host folding;
//! - `call`: calls, parameter binding, intrinsics, `printf`;
//! - `light`: the light pass, light statements, `ambient()`;
//! - `host`: the entry point [`CompiledUnit::emit_with`] and the checks after it.

use std::collections::{BTreeMap, HashMap};

use pfman_hir::checks::FileDiagnostic;
use pfman_hir::hir::{ExprId, StmtId};
use pfman_hir::ty::Qual;
use pfman_sim::{CmpOp, CvtMode, Field, Instr, Operand, Region, RunOptions, Stream};

use crate::alloc::{Alloc, pack};
use crate::value::{Base, Elem, Value, base_of, imm, operand, quantize};
use crate::{CompiledUnit, E_UNSUPPORTED, FuncData, Lights, UniformArgs};

mod arith;
mod call;
mod einstein;
mod expr;
mod host;
mod light;
mod narrow;
pub(crate) use narrow::narrow_now;
mod place;
mod stmt;

/// What an emitting step returns: its result, or the one E06xx diagnostic that
/// stops the emission.
pub(crate) type EmitResult<T> = Result<T, Box<FileDiagnostic>>;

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

/// Options of [`CompiledUnit::emit_with`].
pub struct EmitOptions<'a> {
    pub lights: Lights<'a>,
    pub any: Box<dyn AnyOracle + Send + 'a>,
    /// Iterations of one uniform loop the host runs before E0602.
    pub loop_limit: u64,
    /// Depth of calls (recursion) before E0602.
    pub call_limit: u32,
    /// Lights (indices into `lights.lights`) whose `illuminate` cones the
    /// caller decided miss every pixel the stream will run on: those
    /// statements (with uniform position, axis and angle) emit nothing, not
    /// the light vector, the cone test nor the surface's per-light work.
    pub omit_lights: Vec<usize>,
    /// The format the language's `float` lowers to (IEEE single by default;
    /// any valid [`FloatFmt`](pfman_sim::FloatFmt), docs/numerics.md, "Narrower
    /// floats"): every float variable, temporary and operation, and the host's
    /// folding, round to it; the built-in library computes in binary32 and the
    /// rendering context stays binary32 (both converted where they meet).
    pub float_format: pfman_sim::FloatFmt,
    /// Fraction bits added to every fractional fixed format the shader computes
    /// in (negative: taken away); 0 by default (`value::FixedShiftScope`).
    pub fixed_shift: i32,
    /// The bound on the outputs' error that automatic `fixed` formats must
    /// meet (absolute, in the outputs' units); `None`: half a step of an 8-bit
    /// image (R-AUTO-7).
    pub max_error: Option<f64>,
}

impl Default for EmitOptions<'_> {
    fn default() -> Self {
        EmitOptions {
            lights: Lights::default(),
            any: Box::new(AssumeAny),
            loop_limit: 100_000,
            call_limit: 200,
            omit_lights: Vec::new(),
            float_format: pfman_sim::FloatFmt::SINGLE,
            fixed_shift: 0,
            max_error: None,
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
    /// The cone of each `illuminate(from, axis, angle)` whose three values were
    /// uniform (known on the host), once per light and statement: what a
    /// caller needs to decide from a region's bounds that a light cannot reach
    /// it ([`EmitOptions::omit_lights`]).
    pub cones: Vec<LightCone>,
    /// The lights whose `illuminate` statements were omitted
    /// ([`EmitOptions::omit_lights`]).
    pub omitted: Vec<usize>,
}

/// A light's cone as its `illuminate` gave it, in eye space: a point is lit
/// when the angle between `point − from` and `axis` is at most `angle`
/// (radians).
#[derive(Clone, Debug, PartialEq)]
pub struct LightCone {
    /// Index into the emission's `lights.lights`.
    pub light: usize,
    pub from: [f64; 3],
    pub axis: [f64; 3],
    pub angle: f64,
}

impl Eq for LightCone {}

/// An emitted stream with its figures.
#[derive(Clone, Debug)]
pub struct Emitted {
    pub stream: Stream,
    pub stats: EmitStats,
}

/// How a statement run on the host ended: normally, or by a uniform `break`,
/// `continue` or `return` (varying ones clear flags and end normally).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flow {
    Normal,
    Break,
    Continue,
    Return,
}

/// An open loop of the current call: its varying `break` / `continue` flags.
#[derive(Debug)]
struct LoopFrame {
    brk: Option<Field>,
    cont: Option<Field>,
    /// `vdepth` when the loop started.
    vdepth0: u32,
}

/// One call of a function on the host: its unit and function, the values of
/// its locals, its result so far and its open loops.
struct CallFrame<'u> {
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

/// The host program's interpreter while it runs: the instructions emitted so
/// far, the pixel memory, the call stack and the open enable scopes.
pub(crate) struct Emitter<'u> {
    pub out: Vec<Instr>,
    /// Per emitted instruction: whether it is light-shader code.
    light_code: Vec<bool>,
    /// Whether the host is running a light's own code now.
    in_light: bool,
    pub mem: Alloc,
    frames: Vec<CallFrame<'u>>,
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
    /// The preset's pixel memory: a varying local larger than this alone is
    /// E0601 at its declaration, before a field of it is allocated.
    mem_bits: u32,
    pub light_work: Option<LightWork>,
    pub light_runs: u32,
    light_surface: Option<usize>,
    /// The light the light pass runs now (index into `lights`).
    cur_light: Option<usize>,
    omit_lights: Vec<usize>,
    pub(crate) cones: Vec<LightCone>,
    pub(crate) omitted: Vec<usize>,
    reserved: Vec<(u32, u32, String)>,
    /// The root function's parameters bound to pixel fields
    /// ([`ContextLayout::params`]).
    param_fields: BTreeMap<String, Vec<Field>>,
    /// Context fields in binary32 under a narrower `float` (`narrow.rs`).
    wide: narrow::WideContext,
}

/// The codegen base, dimensions and qualifier of expression `e`'s inferred type.
pub(super) fn hir_base(
    inf: &pfman_hir::infer::InferenceResult,
    e: ExprId,
) -> Option<(Base, Vec<u32>, Qual)> {
    let (ty, q) = inf.expr_type(e)?;
    Some((base_of(ty.base)?, ty.dims.clone(), *q))
}

impl<'u> Emitter<'u> {
    /// The current call's frame.
    fn frame(&self) -> &CallFrame<'u> {
        &self.frames[self.cur]
    }
    fn frame_mut(&mut self) -> &mut CallFrame<'u> {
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
        let f = self.frame();
        self.vdepth > f.vdepth0
    }
}
