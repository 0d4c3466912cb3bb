//! `pfman-codegen`: lowers checked pfman shading functions to *host programs* that
//! emit PixelFlow instruction streams (IGStream, [`pfman_sim::Stream`]).
//!
//! A [`CompiledUnit`] is one shading function and every function it calls, taken
//! from the semantic model (bodies, inferred types and fixed formats,
//! uniform/varying qualifiers, chosen overloads, parameter defaults). That is the
//! host program's IR; [`CompiledUnit::ir_text`] prints it with each statement marked
//! `host` or `emit`. Running it — [`CompiledUnit::emit`] — with the uniform
//! parameter values of one primitive (or light) performs the uniform arithmetic and
//! control flow on the host (loops, calls, recursion, host math, all in IEEE
//! binary32 exactly as the PEs round) and emits the varying work as instructions
//! on virtual fields, which [`alloc::pack`] then places in pixel memory by live
//! range (exact widths, shared where ranges do not overlap, around the G-buffer).
//!
//! # Example
//!
//! Compile a surface shader, emit its stream for the default parameter values, and
//! run the stream on one region of the machine:
//!
//! ```
//! use pfman_codegen::{ContextLayout, UniformArgs, compile_shader, find_function};
//! use pfman_hir::{Database, Program, SourceFile};
//! use pfman_sim::{FloatFmt, Preset, Region, RunOptions, num};
//!
//! let db = Database::new();
//! let text = "surface half(float px_rc_s, float px_rc_ci[3], float k = 0.5) { px_rc_ci[0] = px_rc_s * k; }";
//! let file = SourceFile::new(&db, "half.pf".into(), text.into());
//! let program = Program::new(&db, vec![file]);
//! let index = find_function(&db, file, "half").expect("defined");
//! let unit = compile_shader(&db, program, file, index).expect("no errors");
//!
//! let (layout, preset) = (ContextLayout::standard(), Preset::pixelflow());
//! let emitted = unit.emit(&UniformArgs::new(), &layout, &preset).expect("fits");
//! assert!(!emitted.stream.instrs.is_empty());
//!
//! // px_rc_s = 0.75 on the first pixel; the shader halves it into px_rc_ci[0]
//! let mut region = Region::new(&preset, (0, 0));
//! let (s, ci) = (layout.fields["px_rc_s"][0], layout.fields["px_rc_ci"][0]);
//! region.write(0, s, num::f64_to_float(0.75, FloatFmt::SINGLE));
//! pfman_sim::run(&emitted.stream, &mut region, &RunOptions::default()).expect("valid");
//! assert_eq!(num::to_f64(region.read(0, ci), ci.fmt), 0.375);
//! ```
//!
//! # Entry points (what the pipeline calls)
//! - [`compile_shader`]`(db, program, file, fn_index)` (and [`find_function`] to
//!   get the index from a name): the unit, or the file's errors / E0604 link
//!   errors. Reads only cached salsa queries of `pfman-hir`.
//! - [`CompiledUnit::emit`]`(args, layout, preset)`: no lights; a loop that pixels
//!   leave runs to its uniform bound on the host, and each of its later iterations
//!   starts with a `skip.none` to the loop's end (skipped when the stream runs once
//!   no pixel remains);
//!   [`CompiledUnit::emit_with`]`(args, layout, preset, &mut EmitOptions { lights,
//!   any, loop_limit, call_limit, omit_lights })` for a surface with the scene's
//!   lights (each a light unit with its uniform values, [`Lights`]) and an
//!   [`AnyOracle`] ([`SimAny`] runs the prefix on a copy of one region so the host
//!   stops a loop left by varying `break`s when no pixel of that region remains;
//!   for tests); `omit_lights` names lights whose uniform `illuminate` cones the
//!   caller decided reach none of the stream's pixels (nothing of them is
//!   emitted). The result is an [`Emitted`]: the stream and [`EmitStats`] (peak
//!   bits, light runs, instructions, which instructions are light-shader code,
//!   the uniform cones met, [`LightCone`]) — or one E06xx diagnostic.
//! - [`reach`] / [`unit_errors`]: what a unit reaches, and the errors there that
//!   stop it (errors elsewhere in the program do not).
//! - [`ContextLayout`]: where the G-buffer keeps each `px_rc_*` field and in which
//!   format (`ContextLayout::standard()`: 23 singles from bit 0), plus reserved
//!   ranges (surface id, depth…), and `params`: parameters of the root read from
//!   pixel fields (a varying value the pipeline wrote per pixel) before the
//!   uniform values.
//! - [`UniformArgs`]: parameter values by name (flattened elements); defaults fill
//!   the rest.
//! - [`check_memory`]`(db, program, preset)`: E0601 for every shading function that
//!   does not fit, for `pfman check --preset`.
//! - [`autofix`]: automatic `fixed` formats chosen per instance at least cost on
//!   the preset's cost table and substituted before emission (`emit_with` does it
//!   for a unit with bare `fixed` values; `EmitOptions::max_error` is the bound),
//!   `CompiledUnit::explain_formats` for `pfman emit --explain-formats`, and the
//!   salsa query `autofix::chosen_formats` (no scene) the editor shows.
//! - [`DIAGNOSTIC_CODES`] lists E0601–E0606.
//!
//! The built-in library lowers in `builtins` (docs/builtins.md); the C math
//! functions (`atan2`, `fabs`, `fmod`, `hypot`, `cbrt`, …) in `cmath`, over the
//! steps `pfman_hir::cmath` writes once for constant folding and code
//! generation alike.
//!
//! # Invariants
//! Nothing here panics on user input. The emitted stream is straight-line (uniform
//! control flow ran on the host), balanced in its enable saves and restores, and
//! valid for the preset when `emit` returns it.

pub mod alloc;
pub mod autofix;
mod builtins;
pub use builtins::atan_approx;
mod cmath;
mod emit;
pub mod layout;
mod print;
pub mod value;

use std::collections::BTreeMap;

use pfman_hir::checks::FileDiagnostic;
use pfman_hir::consteval::ConstVal;
use pfman_hir::env::{Callee, FileEnv, FnSig};
use pfman_hir::hir::{Body, ShadingKind};
use pfman_hir::infer::InferenceResult;
use pfman_hir::item_tree::{Item, ItemLoc};
use pfman_hir::lower::BodySourceMap;
use pfman_hir::{Db, Program, SourceFile};
use pfman_sim::{Preset, Stream};
use pfman_syntax::{TextRange, TextSize};

pub use emit::{AnyOracle, AssumeAny, EmitOptions, EmitStats, Emitted, LightCone, SimAny};
pub use layout::ContextLayout;

/// Out of pixel memory.
pub const E_MEMORY: &str = "E0601";
/// A uniform loop or recursion ran past the host's limit.
pub const E_RUNAWAY: &str = "E0602";
/// A construct the machine cannot run (a fixed exponent beyond ±256) or the
/// backend does not lower.
pub const E_UNSUPPORTED: &str = "E0603";
/// A host function that does not exist (link error).
pub const E_LINK: &str = "E0604";
/// The rendering context or the shader's arguments do not fit the shader.
pub const E_BINDING: &str = "E0605";

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    E_MEMORY,
    E_RUNAWAY,
    E_UNSUPPORTED,
    E_LINK,
    E_BINDING,
    autofix::E_AUTO,
];

/// Uniform argument values by parameter name, elements flattened in row-major
/// order (a `float[3]` takes three numbers). Parameters not named take their
/// defaults.
pub type UniformArgs = BTreeMap<String, Vec<f64>>;

/// One function of a unit: its body and what the semantic model decided about it.
#[derive(Clone, Debug)]
pub(crate) struct FuncData {
    pub name: String,
    pub file: usize,
    pub sig: FnSig,
    pub body: Body,
    pub inf: InferenceResult,
    pub map: BodySourceMap,
    pub offset: TextSize,
    /// Parameter defaults (constants).
    pub defaults: Vec<Option<ConstVal>>,
}

/// A key of a function in a unit: (file slot, item index).
pub(crate) type FnKey = (usize, u32);

/// A compiled shading function and everything it calls: the host program.
#[derive(Clone, Debug)]
pub struct CompiledUnit {
    /// The shading function's name.
    pub name: String,
    /// `surface`, `light`, … (`None` for an ordinary function compiled alone).
    pub kind: Option<ShadingKind>,
    pub(crate) root: FnKey,
    pub(crate) root_file: SourceFile,
    pub(crate) files: Vec<(SourceFile, String, FileEnv)>,
    pub(crate) prelude: Option<SourceFile>,
    pub(crate) funcs: BTreeMap<FnKey, FuncData>,
    /// Calls of prototypes resolved to their definitions elsewhere in the program.
    pub(crate) links: BTreeMap<FnKey, FnKey>,
    /// Automatic formats chosen per instance ([`autofix`]).
    pub(crate) auto_cache: autofix::ChoiceCache,
}

impl CompiledUnit {
    /// The unit's functions, root first: (name, file path).
    pub fn functions(&self) -> Vec<(String, String)> {
        let mut v: Vec<(String, String)> = Vec::new();
        if let Some(f) = self.funcs.get(&self.root) {
            v.push((f.name.clone(), self.file_path(f.file)));
        }
        for (k, f) in &self.funcs {
            if *k != self.root {
                v.push((f.name.clone(), self.file_path(f.file)));
            }
        }
        v
    }

    pub(crate) fn file_path(&self, slot: usize) -> String {
        self.files
            .get(slot)
            .map(|f| f.1.clone())
            .unwrap_or_default()
    }

    /// The root function's signature.
    pub fn signature(&self) -> Option<&FnSig> {
        self.funcs.get(&self.root).map(|f| &f.sig)
    }

    /// Whether the root is a light with neither `illuminate` nor `solar` (an
    /// ambient light, which `ambient()` sums).
    pub fn is_ambient_light(&self) -> bool {
        self.kind == Some(ShadingKind::Light)
            && self.funcs.values().all(|f| {
                !f.body.stmts.iter().any(|s| match s {
                    pfman_hir::hir::Stmt::Light { kind, args, .. } => match kind {
                        pfman_hir::hir::LightStmt::Illuminate => true,
                        pfman_hir::hir::LightStmt::Solar => !args.is_empty(),
                        pfman_hir::hir::LightStmt::Illuminance => false,
                    },
                    _ => false,
                })
            })
    }

    pub(crate) fn diag(
        &self,
        f: &FuncData,
        code: &str,
        message: String,
        range: Option<TextRange>,
    ) -> FileDiagnostic {
        let file = self.files.get(f.file).map(|x| x.0);
        let r = range.unwrap_or(f.map.fn_name.unwrap_or(f.map.fn_range));
        let r = TextRange::new(r.start() + f.offset, r.end() + f.offset);
        FileDiagnostic {
            code: code.to_string(),
            severity: pfman_diag::Severity::Error,
            message,
            file: file.unwrap_or(self.root_file),
            range: r,
            label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
            fix: None,
        }
    }
}

/// A scene's lights for one surface instance: each light's unit with its uniform
/// values. Ambient lights (neither `illuminate` nor `solar`) are summed by
/// `ambient()`; the others make the surface's one pass over the lights.
#[derive(Clone, Debug, Default)]
pub struct Lights<'a> {
    pub lights: Vec<(&'a CompiledUnit, UniformArgs)>,
}

/// What a shading function reaches: the functions it calls, transitively
/// (prelude functions aside), each once, in the order the walk found them; the
/// prototypes it calls with the definition each links to; the calls of
/// prototypes defined nowhere; and the files in the order the walk met them
/// (the unit's file slots).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Reach {
    pub files: Vec<SourceFile>,
    pub functions: Vec<ItemLoc>,
    /// (prototype, definition).
    pub links: Vec<(ItemLoc, ItemLoc)>,
    /// (calling function, call expression, prototype's name).
    pub unlinked: Vec<(ItemLoc, pfman_hir::hir::ExprId, String)>,
}

impl Reach {
    /// The items whose errors stop the unit: its functions and the prototypes
    /// they call.
    pub fn items(&self) -> Vec<ItemLoc> {
        let mut v = self.functions.clone();
        v.extend(self.links.iter().map(|l| l.0));
        v
    }
}

/// What function item `fn_index` of `file` reaches in `program` (a salsa query:
/// it reads the inference of the reached functions only, so an edit elsewhere
/// leaves it as it was).
#[salsa::tracked(returns(ref))]
pub fn reach(db: &dyn Db, program: Program, file: SourceFile, fn_index: u32) -> Reach {
    let mut r = Reach::default();
    let slot = |r: &mut Reach, f: SourceFile| {
        if !r.files.contains(&f) {
            r.files.push(f);
        }
    };
    slot(&mut r, file);
    let mut seen: Vec<ItemLoc> = Vec::new();
    let mut work = vec![(file, fn_index)];
    while let Some((f, index)) = work.pop() {
        slot(&mut r, f);
        let loc = ItemLoc { file: f, index };
        if seen.contains(&loc) {
            continue;
        }
        seen.push(loc);
        if pfman_hir::queries::fn_sig(db, f, index).is_none() {
            continue;
        }
        let inf = pfman_hir::queries::infer(db, f, index);
        for (call_expr, call) in &inf.calls {
            let Callee::Fn(callee) = call.callee else {
                continue;
            };
            if Some(callee.file) == db.prelude() {
                continue;
            }
            let Some(proto) = pfman_hir::queries::fn_sig(db, callee.file, callee.index) else {
                continue;
            };
            if proto.has_body {
                work.push((callee.file, callee.index));
                continue;
            }
            // a prototype: its definition elsewhere in the program, or a host function
            if proto.extern_abi.is_some() {
                continue;
            }
            let def = program.files(db).iter().find_map(|&pf| {
                pfman_hir::queries::file_env(db, pf)
                    .sigs
                    .values()
                    .find(|s| {
                        s.has_body && s.name == proto.name && s.param_key() == proto.param_key()
                    })
                    .map(|s| ItemLoc {
                        file: pf,
                        index: s.loc.index,
                    })
            });
            match def {
                Some(d) => {
                    slot(&mut r, callee.file);
                    slot(&mut r, d.file);
                    if !r.links.iter().any(|l| l.0 == callee) {
                        r.links.push((callee, d));
                    }
                    work.push((d.file, d.index));
                }
                None => r.unlinked.push((loc, *call_expr, proto.name.clone())),
            }
        }
        r.functions.push(loc);
    }
    r
}

/// The errors that stop unit `fn_index` of `file`: those in what it reaches
/// ([`reach`]) and what that depends on
/// ([`pfman_hir::checks::reached_errors`]). A query, so that a unit depends on
/// their value, not on everything the check read: an edit elsewhere that leaves
/// them as they were does not recompile it.
#[salsa::tracked(returns(ref))]
pub fn unit_errors(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    fn_index: u32,
) -> Vec<FileDiagnostic> {
    let items = reach(db, program, file, fn_index).items();
    pfman_hir::checks::reached_errors(db, program, &items)
}

/// Compiles function item `fn_index` of `file` (one of `program`'s files) and
/// everything it calls into a host program. Errors: those of the functions it
/// reaches and what they depend on (typedefs, constants; [`unit_errors`]:
/// errors elsewhere in the program do not stop it), or E06xx link errors.
///
/// A salsa query: the unit is rebuilt only when a query it read changed (the
/// language server's memory check and repeated renders reuse it).
pub fn compile_shader(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    fn_index: u32,
) -> Result<CompiledUnit, Vec<FileDiagnostic>> {
    compiled_unit(db, program, file, fn_index).clone()
}

#[salsa::tracked(returns(ref), no_eq)]
pub(crate) fn compiled_unit(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    fn_index: u32,
) -> Result<CompiledUnit, Vec<FileDiagnostic>> {
    compile_uncached(db, program, file, fn_index)
}

fn compile_uncached(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    fn_index: u32,
) -> Result<CompiledUnit, Vec<FileDiagnostic>> {
    let errs = unit_errors(db, program, file, fn_index);
    if !errs.is_empty() {
        return Err(errs.clone());
    }
    let r = reach(db, program, file, fn_index);
    let mut unit = CompiledUnit {
        name: String::new(),
        kind: None,
        root: (0, fn_index),
        root_file: file,
        files: r
            .files
            .iter()
            .map(|&f| {
                (
                    f,
                    f.path(db).clone(),
                    pfman_hir::queries::file_env(db, f).clone(),
                )
            })
            .collect(),
        prelude: db.prelude(),
        funcs: BTreeMap::new(),
        links: BTreeMap::new(),
        auto_cache: Default::default(),
    };
    let slot_of = |f: SourceFile| r.files.iter().position(|x| *x == f).unwrap_or(0);
    for &loc in &r.functions {
        let (f, index) = (loc.file, loc.index);
        let Some(sig) = pfman_hir::queries::fn_sig(db, f, index).cloned() else {
            continue;
        };
        let body = pfman_hir::queries::body(db, f, index).clone();
        let inf = pfman_hir::queries::infer(db, f, index).clone();
        let map = pfman_hir::queries::body_source_map(db, f, index).clone();
        let offset = pfman_hir::queries::ast_id_map(db, f)
            .items
            .get(index as usize)
            .map_or(TextSize::from(0), |s| s.node.start());
        let env = pfman_hir::queries::file_env(db, f);
        let defaults = match pfman_hir::queries::item_tree(db, f)
            .items
            .get(index as usize)
        {
            Some(Item::Function(fi)) => fi
                .params
                .iter()
                .map(|p| {
                    p.default
                        .as_ref()
                        .and_then(|d| pfman_hir::consteval::eval(d, &|n| env.const_value(n)).ok())
                })
                .collect(),
            _ => Vec::new(),
        };
        let s = slot_of(f);
        unit.funcs.insert(
            (s, index),
            FuncData {
                name: sig.name.clone(),
                file: s,
                sig,
                body,
                inf,
                map,
                offset,
                defaults,
            },
        );
    }
    for (proto, def) in &r.links {
        unit.links.insert(
            (slot_of(proto.file), proto.index),
            (slot_of(def.file), def.index),
        );
    }
    let mut errors = Vec::new();
    for (caller, call_expr, name) in &r.unlinked {
        if let Some(fd) = unit.funcs.get(&(slot_of(caller.file), caller.index)) {
            errors.push(unit.diag(
                fd,
                E_LINK,
                format!("`{name}` is declared but defined in no file of the program"),
                fd.map.exprs.get(call_expr.index()).copied(),
            ));
        }
    }
    if let Some(root) = unit.funcs.get(&unit.root) {
        unit.name = root.name.clone();
        unit.kind = root.sig.kind;
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(unit)
}

/// Finds the function item named `name` with a body in `file`.
pub fn find_function(db: &dyn Db, file: SourceFile, name: &str) -> Option<u32> {
    pfman_hir::queries::defined_functions(db, file)
        .into_iter()
        .find(|&i| pfman_hir::queries::fn_sig(db, file, i).is_some_and(|s| s.name == name))
}

/// The E0601 diagnostics of every shading function of `program` that does not fit
/// `preset`'s pixel memory with its default parameter values and the standard
/// G-buffer ([`ContextLayout::standard`]); what `pfman check --preset` reports.
/// Functions with semantic errors are skipped (check reports those).
pub fn check_memory(db: &dyn Db, program: Program, preset: &Preset) -> Vec<FileDiagnostic> {
    program
        .files(db)
        .iter()
        .flat_map(|&file| memory_diagnostics(db, program, file, preset))
        .collect()
}

/// [`check_memory`] for the shading functions of one file of `program` (what the
/// language server adds to a file's diagnostics).
pub fn memory_diagnostics(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    preset: &Preset,
) -> Vec<FileDiagnostic> {
    let mut out = Vec::new();
    {
        for index in pfman_hir::queries::defined_functions(db, file) {
            let Some(sig) = pfman_hir::queries::fn_sig(db, file, index) else {
                continue;
            };
            if sig.kind.is_none() {
                continue;
            }
            let Ok(unit) = compiled_unit(db, program, file, index) else {
                continue;
            };
            let layout = ContextLayout::standard();
            if let Err(d) = unit.emit(&UniformArgs::new(), &layout, preset)
                && (d.code == E_MEMORY || d.code == autofix::E_AUTO)
            {
                out.push(d);
            }
        }
    }
    out
}

impl CompiledUnit {
    /// Runs the host program with `args` and emits the stream (no lights; the host
    /// assumes some pixel remains in a loop, and the stream's `skip.none`s answer
    /// that when it runs).
    #[allow(clippy::result_large_err)] // one diagnostic per emission, on the error path
    pub fn emit(
        &self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
    ) -> Result<Emitted, FileDiagnostic> {
        self.emit_with(args, layout, preset, &mut EmitOptions::default())
    }
}

/// The stream alone, for callers that need no statistics.
pub fn stream_of(e: Emitted) -> Stream {
    e.stream
}
