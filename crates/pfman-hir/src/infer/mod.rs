//! Body inference: types, uniform/varying (with the reasons), overload choice per
//! call, and the statement rules that need them. Works on the position-free
//! [`Body`]; diagnostics come out anchored ([`BodyDiag`]).
//!
//! Uniform/varying inference for locals written without a qualifier is a fixpoint:
//! every such local starts uniform and becomes varying when a varying value is
//! stored into it or a store happens under varying control flow. Varying control
//! flow is: inside a varying `if` (or a light statement's body); after a `break`,
//! `continue` or `return` taken under varying control, to the end of the construct it
//! leaves; and the whole body of a loop a varying `break` or `return` leaves (its
//! later iterations run with those pixels disabled). The passes repeat until nothing
//! changes; a last pass reports.
//!
//! This module holds the results ([`InferenceResult`] and what it is made of),
//! the walker's state and the fixpoint driver ([`infer_body`]); the walk itself
//! is split by job: `stmt` (statements and control flow), `expr`
//! (expressions, names, assignment), `ops` (binary operators and linear
//! algebra), `call` (calls and overloads), `literals` (literal and constant
//! values), `explain` (stores, and why a value is varying) and `finish` (the
//! rules that need the whole body typed).

mod call;
mod explain;
mod expr;
mod finish;
mod literals;
mod ops;
mod stmt;

pub use stmt::completes;

use std::collections::{BTreeMap, HashMap};

use crate::consteval::ConstVal;
use crate::diag::{Anchor, BodyDiag};
use crate::einstein::EinsteinInfo;
use crate::env::{Callee, FileEnv, FnSig, TyError, rc_param};
use crate::hir::{Body, Expr, ExprId, LocalId, StmtId};
use crate::ty::{Base, Qual, Ty};

/// The chosen overload of one call.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct CallInfo {
    pub callee: Callee,
    /// The signature as shown to users.
    pub display: String,
    /// The call happens under varying control flow.
    pub varying_control: bool,
}

/// Facts the whole-program checks need (call graph, light passes, recursion),
/// so they never re-run inference.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct BodyFacts {
    /// Calls of user (or prelude) functions.
    pub calls: Vec<CallFact>,
    /// `illuminance` statements of this body.
    pub illuminance: Vec<StmtId>,
    /// Calls of `diffuse`, `specular`, `phong`.
    pub light_loop_calls: Vec<ExprId>,
    /// A parameter, local or the result that is varying, if any: (what, where).
    pub varying_value: Option<(String, Anchor)>,
}

/// One call of a user (or prelude) function.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct CallFact {
    pub callee: crate::item_tree::ItemLoc,
    pub expr: ExprId,
    /// Under varying control flow.
    pub varying_control: bool,
    /// Inside a loop or an `illuminance` body.
    pub repeated: bool,
}

/// Everything inference learns about one body.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct InferenceResult {
    pub expr_types: Vec<(Ty, Qual)>,
    pub local_types: Vec<(Ty, Qual)>,
    /// Whether the local's qualifier was inferred (written without one).
    pub local_inferred: Vec<bool>,
    pub calls: BTreeMap<ExprId, CallInfo>,
    pub diagnostics: Vec<BodyDiag>,
    pub facts: BodyFacts,
    /// What each linear-algebra operator computes (contraction, inverse, cross,
    /// wedge, xor), by the operator's expression (a `Binary`, or an `Assign` for
    /// `^=`, `/=`, `*=`).
    pub ops: BTreeMap<ExprId, OpInfo>,
    /// The Einstein analysis of each statement that uses `$n` indices, by the
    /// statement's root expression (an assignment's `Assign`, a declaration's
    /// initializer, or the expression of an expression statement).
    pub einstein: BTreeMap<ExprId, EinsteinInfo>,
}

/// What a linear-algebra operator computes.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum OpInfo {
    /// `a * b` between arrays: the last index of `a` contracted with the first of
    /// `b`, summing `n` products.
    Contraction { n: u32, result: Ty },
    /// `s / m` with `s` a scalar: `s` times the inverse of the square matrix `m`
    /// (`1 / m` is the inverse). `folded`: the inverse of a constant `m`,
    /// computed at compile time (f64 Gauss-Jordan with partial pivoting, rounded
    /// to binary32), row by row.
    Inverse { of: Ty, folded: Option<ConstVal> },
    /// `b / m` with `b` an array: `b * (1 / m)`, a contraction with the inverse.
    DivideByMatrix {
        of: Ty,
        result: Ty,
        folded: Option<ConstVal>,
    },
    /// `u ^ v` of two 3-vectors.
    Cross { result: Ty },
    /// `u ^ v` of two n-vectors (n ≠ 3): `u⊗v − v⊗u`, an n×n antisymmetric matrix.
    Wedge { n: u32, result: Ty },
    /// `a ^ b` of two fixed values of one format.
    Xor { result: Ty },
}

impl OpInfo {
    /// What the operator computes, for hover: `contraction over 3 → float[3]`.
    pub fn describe(&self) -> String {
        match self {
            OpInfo::Contraction { n, result } => format!("contraction over {n} → {result}"),
            OpInfo::Inverse { of, folded } => {
                let f = if folded.is_some() {
                    " (folded at compile time)"
                } else {
                    ""
                };
                format!("inverse of {of}{f}")
            }
            OpInfo::DivideByMatrix { of, result, folded } => {
                let f = if folded.is_some() {
                    " (inverse folded at compile time)"
                } else {
                    ""
                };
                format!("contraction with the inverse of {of} → {result}{f}")
            }
            OpInfo::Cross { result } => format!("cross product → {result}"),
            OpInfo::Wedge { n, result } => format!("wedge product of {n}-vectors → {result}"),
            OpInfo::Xor { result } => format!("bitwise xor → {result}"),
        }
    }
}

impl InferenceResult {
    pub fn expr_type(&self, e: ExprId) -> Option<&(Ty, Qual)> {
        self.expr_types.get(e.index())
    }
    pub fn local_type(&self, l: LocalId) -> Option<&(Ty, Qual)> {
        self.local_types.get(l.index())
    }
    /// What the operator expression `e` computes, if it is a linear-algebra one.
    pub fn op_info(&self, e: ExprId) -> Option<&OpInfo> {
        self.ops.get(&e)
    }
    /// The Einstein analysis of the statement whose root expression is `root`
    /// (see [`InferenceResult::einstein`]): free and summed indices with their
    /// extents, and which calls run once.
    pub fn einstein_at(&self, root: ExprId) -> Option<&EinsteinInfo> {
        self.einstein.get(&root)
    }
}

/// Why a value is varying: one step of the chain a diagnostic explains.
#[derive(Clone, Debug, PartialEq)]
enum VaryingReason {
    /// The value of a varying local (its [`VaryingOrigin`] says why).
    Local(LocalId),
    /// The result of a call that returns a varying value (the callee's name).
    Call(ExprId, String),
    /// The value is computed under varying control flow.
    Control(Box<VaryingControl>),
}

/// A piece of varying control flow: where it is, what it is (a label text), and
/// why it is varying.
#[derive(Clone, Debug, PartialEq)]
struct VaryingControl {
    at: Anchor,
    what: &'static str,
    from: Option<VaryingReason>,
}

/// Why a local is varying.
#[derive(Clone, Debug, PartialEq)]
enum VaryingOrigin {
    /// Declared `varying`.
    Written,
    /// A rendering-context parameter (`px_rc_*`): always varying.
    RenderingContext,
    /// Written without a qualifier, and given a varying value at `value`.
    Store {
        value: ExprId,
        from: Option<VaryingReason>,
    },
    /// Written without a qualifier, and assigned at `value` under varying
    /// control flow.
    Control { value: ExprId, ctl: VaryingControl },
}

/// A loop the walk is inside.
struct LoopFrame {
    id: StmtId,
    /// A varying `continue`/`break` earlier in this iteration.
    taint: Option<VaryingControl>,
}

/// The state of one inference pass over a body (see [`infer_body`] for the
/// passes).
struct BodyInference<'a> {
    /// Chosen formats of automatic locals ([`infer_body_with`]).
    formats: &'a BTreeMap<LocalId, crate::ty::FixedFmt>,
    body: &'a Body,
    env: &'a FileEnv,
    sig: &'a FnSig,
    /// Diagnostics are kept (the last pass, after the fixpoint).
    report: bool,
    expr_ty: Vec<(Ty, Qual)>,
    local_ty: Vec<Ty>,
    local_qual: Vec<Qual>,
    /// The written qualifier (params: written or the uniform default).
    written_qual: Vec<Option<Qual>>,
    /// Why each varying local is varying.
    varying_origin: Vec<Option<VaryingOrigin>>,
    /// Loops whose body a varying `break`/`return` leaves: persistent across passes.
    loop_exit: HashMap<StmtId, VaryingControl>,
    /// A local became varying in this pass: another pass follows.
    changed: bool,
    /// The varying constructs (`if`, `?:`, light bodies) the walk is inside.
    control_stack: Vec<VaryingControl>,
    loops: Vec<LoopFrame>,
    /// A `return` taken under varying control earlier in the body.
    function_taint: Option<VaryingControl>,
    illuminance_depth: u32,
    /// Depth of `illuminate` / `solar` bodies.
    illuminate_depth: u32,
    read: Vec<bool>,
    stored: Vec<bool>,
    /// The parameters and locals in scope at this point of the walk, innermost
    /// last (for the names an unknown one may be a misspelling of).
    in_scope: Vec<LocalId>,
    calls: BTreeMap<ExprId, CallInfo>,
    /// Arguments passed to fixed-format parameters: stores for range analysis.
    arg_stores: Vec<(ExprId, Ty)>,
    facts: BodyFacts,
    diags: Vec<BodyDiag>,
    ops: BTreeMap<ExprId, OpInfo>,
}

/// Infers `body`, the body of the function with signature `sig`, in file `env`.
pub fn infer_body(body: &Body, env: &FileEnv, sig: &FnSig) -> InferenceResult {
    infer_body_with(body, env, sig, &BTreeMap::new())
}

/// [`infer_body`] with chosen formats for the body's bare-`fixed` locals and
/// parameters (`formats`, by local): every intermediate format derives from
/// them by the usual rules (R-AUTO-2). A bare `fixed` not in `formats` keeps
/// the automatic format.
pub fn infer_body_with(
    body: &Body,
    env: &FileEnv,
    sig: &FnSig,
    formats: &BTreeMap<LocalId, crate::ty::FixedFmt>,
) -> InferenceResult {
    let n = body.locals.len();
    let mut inf = BodyInference {
        formats,
        body,
        env,
        sig,
        report: false,
        expr_ty: Vec::new(),
        local_ty: vec![Ty::ERROR; n],
        local_qual: vec![Qual::Uniform; n],
        written_qual: vec![None; n],
        varying_origin: vec![None; n],
        loop_exit: HashMap::new(),
        changed: false,
        control_stack: Vec::new(),
        loops: Vec::new(),
        function_taint: None,
        illuminance_depth: 0,
        illuminate_depth: 0,
        read: vec![false; n],
        stored: vec![false; n],
        in_scope: body.params.clone(),
        calls: BTreeMap::new(),
        arg_stores: Vec::new(),
        facts: BodyFacts::default(),
        diags: Vec::new(),
        ops: BTreeMap::new(),
    };
    // parameters and written qualifiers are fixed before the passes
    for (i, local) in body.locals.iter().enumerate() {
        let is_rc = local.param.is_some() && sig.kind.is_some() && rc_param(&local.name).is_some();
        let q = if is_rc {
            Some(Qual::Varying)
        } else if local.param.is_some() {
            Some(local.ty.qual.unwrap_or(Qual::Uniform))
        } else {
            local.ty.qual
        };
        inf.written_qual[i] = q;
        if let Some(q) = q {
            inf.local_qual[i] = q;
            if q == Qual::Varying {
                inf.varying_origin[i] = Some(if is_rc {
                    VaryingOrigin::RenderingContext
                } else {
                    VaryingOrigin::Written
                });
            }
        }
    }
    let mut passes = 0;
    loop {
        inf.reset();
        inf.run();
        passes += 1;
        if !inf.changed || passes > body.locals.len() + body.stmts.len() + 2 {
            break;
        }
    }
    inf.reset();
    inf.report = true;
    inf.run();
    inf.finish()
}

impl<'a> BodyInference<'a> {
    fn reset(&mut self) {
        self.changed = false;
        self.expr_ty = vec![(Ty::ERROR, Qual::Uniform); self.body.exprs.len()];
        self.control_stack.clear();
        self.loops.clear();
        self.function_taint = None;
        self.illuminance_depth = 0;
        self.illuminate_depth = 0;
        self.read = vec![false; self.body.locals.len()];
        self.stored = vec![false; self.body.locals.len()];
        self.in_scope = self.body.params.clone();
        self.calls.clear();
        self.facts = BodyFacts::default();
        self.diags.clear();
        self.ops.clear();
    }

    fn diag(&mut self, d: BodyDiag) {
        if self.report {
            self.diags.push(d);
        }
    }

    fn local_name(&self, l: LocalId) -> String {
        self.body
            .local(l)
            .map_or_else(|| "?".to_string(), |x| x.name.clone())
    }

    fn run(&mut self) {
        // parameter and local types
        for (i, local) in self.body.locals.iter().enumerate() {
            let lid = LocalId(i as u32);
            let ty = match self.env.lower_auto(&local.ty, &local.name_dims) {
                Ok(t) => t,
                Err(e) => {
                    // parameters' types are reported with the signature
                    if local.param.is_none() {
                        self.type_error(Anchor::LocalType(lid), &e);
                    }
                    Ty::ERROR
                }
            };
            let ty = match (ty.base, self.formats.get(&lid)) {
                (Base::Fixed(f), Some(c)) if f.is_auto() => ty.with_base(Base::Fixed(*c)),
                _ => ty,
            };
            let ty = if ty.base == Base::Void {
                let what = if local.param.is_some() {
                    "parameter"
                } else {
                    "variable"
                };
                self.diag(
                    BodyDiag::error("E0128", Anchor::LocalType(lid), format!("the {what} `{}` cannot be void", local.name))
                        .label("void has no values")
                        .help("void (and the shading kinds) are return types only: give it a value type such as float"),
                );
                Ty::ERROR
            } else {
                ty
            };
            self.local_ty[i] = ty;
        }
        if let Some(root) = self.body.root {
            self.stmt(root);
        }
    }

    fn type_error(&mut self, at: Anchor, e: &TyError) {
        self.diag(BodyDiag::error(e.code(), at, e.message()).help(e.help()));
    }
}

/// Calls `f` on every direct child expression.
pub fn for_each_child(e: &Expr, mut f: impl FnMut(ExprId)) {
    match e {
        Expr::Missing
        | Expr::Number(_)
        | Expr::String(_)
        | Expr::Local(_)
        | Expr::Global(_)
        | Expr::Einstein(_) => {}
        Expr::Unary { expr, .. }
        | Expr::IncDec { expr, .. }
        | Expr::Cast { expr, .. }
        | Expr::Paren(expr) => f(*expr),
        Expr::Binary { lhs, rhs, .. }
        | Expr::Assign { lhs, rhs, .. }
        | Expr::Comma { lhs, rhs } => {
            f(*lhs);
            f(*rhs);
        }
        Expr::Ternary { cond, then, els } => {
            f(*cond);
            f(*then);
            f(*els);
        }
        Expr::Call { args, .. } => args.iter().for_each(|a| f(*a)),
        Expr::BadCall { callee, args } => {
            f(*callee);
            args.iter().for_each(|a| f(*a));
        }
        Expr::Index { base, index } => {
            f(*base);
            f(*index);
        }
        Expr::InlineArray(items) => items.iter().for_each(|a| f(*a)),
    }
}
