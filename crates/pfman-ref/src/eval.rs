//! The f64 interpreter of checked shader bodies, over `pfman-hir`'s lowered HIR
//! and inference results.
//!
//! - Every number is an f64. A value stored into a `fixed` variable, parameter or
//!   result, or cast to a fixed format, is rounded to its format's step (ties to
//!   even) and saturated ([`crate::value::round_to_fixed`]); arithmetic between stores is
//!   exact f64, so the reference shows what the formats themselves cost.
//! - The rendering context (`px_rc_*`) is one store per shading call chain: a
//!   shading function's `px_rc_*` parameters are references into it, so a surface
//!   called from a surface writes the caller's pixel.
//! - Einstein statements: the indices on the left run over their extents; any
//!   other index in a term (an operand of the top-level `+`/`-` chain, or the
//!   whole right side) is summed over within that term. A call whose arguments
//!   use no index is evaluated once per statement.

use std::collections::{BTreeSet, HashMap};

use pfman_hir::env::{Callee, rc_param};
use pfman_hir::hir::{
    Attr, BinOp, Body, Expr, ExprId, IncDec, LightStmt, LocalId, ShadingKind, Stmt, StmtId, UnaryOp,
};
use pfman_hir::infer::InferenceResult;
use pfman_hir::intrinsics::Intrinsic;
use pfman_hir::item_tree::{Item, ItemLoc};
use pfman_hir::ty::{Base, Ty};
use pfman_hir::{Database, Db, queries};

use crate::builtins;
use crate::value::{Val, convert, dot, from_bits, normalize, round_to_fixed, scale, sub, to_bits};

/// A run-time failure of the interpreter (the checker passed, but the program
/// could not be run: a runaway loop, a function with no definition, …).
#[derive(Clone, Debug, PartialEq)]
pub struct EvalError {
    pub message: String,
}

fn err<T>(message: impl Into<String>) -> Result<T, EvalError> {
    Err(EvalError {
        message: message.into(),
    })
}

/// How many statements one shading call may execute before it is stopped.
pub const STEP_LIMIT: u64 = 5_000_000;
/// How deep calls may nest.
pub const CALL_DEPTH_LIMIT: u32 = 256;

/// One light's contribution at a point: `l` runs from the surface point toward
/// the light (RenderMan's `L` in `illuminance`), `cl` is its color.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emission {
    pub l: [f64; 3],
    pub cl: [f64; 3],
}

/// A light with its parameters bound (in eye space).
#[derive(Clone, Debug)]
pub struct LightInstance {
    pub func: ItemLoc,
    /// One value per parameter of the light function (`px_rc_*` ones unused).
    pub args: Vec<Val>,
    /// Whether the light has no `illuminate` and no `solar(axis, angle)`.
    pub ambient: bool,
}

/// What the interpreter needs of a function, computed once.
pub struct FnInfo {
    /// The file the function is in (its constants are that file's).
    pub file: pfman_hir::SourceFile,
    pub body: Body,
    pub infer: InferenceResult,
    pub kind: Option<ShadingKind>,
    pub name: String,
    /// The Einstein indices used in each expression's subtree.
    einstein: Vec<BTreeSet<u32>>,
    pub param_tys: Vec<Ty>,
    pub param_attrs: Vec<Vec<Attr>>,
    pub ret_ty: Ty,
}

/// The shaders loaded for interpretation: a salsa database, the files holding
/// them, and each function's checked body and facts, found once and cached.
pub struct LoadedShaders<'db> {
    pub db: &'db Database,
    pub files: Vec<pfman_hir::SourceFile>,
    cache: std::cell::RefCell<HashMap<ItemLoc, std::rc::Rc<FnInfo>>>,
}

impl<'db> LoadedShaders<'db> {
    pub fn new(db: &'db Database, files: Vec<pfman_hir::SourceFile>) -> LoadedShaders<'db> {
        LoadedShaders {
            db,
            files,
            cache: Default::default(),
        }
    }

    /// The function info of `loc` (a function with a body).
    pub fn info(&self, loc: ItemLoc) -> Result<std::rc::Rc<FnInfo>, EvalError> {
        let key = loc;
        if let Some(i) = self.cache.borrow().get(&key) {
            return Ok(i.clone());
        }
        let Some(sig) = queries::fn_sig(self.db, loc.file, loc.index) else {
            return err("a call names an item that is not a function");
        };
        let body = queries::body(self.db, loc.file, loc.index).clone();
        let infer = queries::infer(self.db, loc.file, loc.index).clone();
        if let Some(d) = infer
            .diagnostics
            .iter()
            .find(|d| d.severity == pfman_diag::Severity::Error)
        {
            return err(format!(
                "`{}` does not check ({}: {}); run `pfman check` on its file",
                sig.name, d.code, d.message
            ));
        }
        let mut einstein = vec![BTreeSet::new(); body.exprs.len()];
        for i in 0..body.exprs.len() {
            collect_einstein(&body, ExprId(i as u32), &mut einstein);
        }
        let info = std::rc::Rc::new(FnInfo {
            file: loc.file,
            kind: sig.kind,
            name: sig.name.clone(),
            param_tys: sig.params.iter().map(|p| p.ty.clone()).collect(),
            param_attrs: sig.params.iter().map(|p| p.attrs.clone()).collect(),
            ret_ty: sig.ret_ty.clone(),
            body,
            infer,
            einstein,
        });
        self.cache.borrow_mut().insert(key, info.clone());
        Ok(info)
    }

    /// Finds the shading function `name` (with a body), in file order.
    pub fn shading_function(&self, name: &str) -> Option<(ItemLoc, ShadingKind)> {
        for &f in &self.files {
            let env = queries::file_env(self.db, f);
            for s in env.sigs.values() {
                if s.name == name
                    && s.has_body
                    && let Some(k) = s.kind
                {
                    return Some((s.loc, k));
                }
            }
        }
        None
    }

    /// A definition (with a body) of a function declared at `loc` without one:
    /// the same name and parameter types, in any file of the program.
    fn definition_of(&self, loc: ItemLoc) -> Option<ItemLoc> {
        let sig = queries::fn_sig(self.db, loc.file, loc.index)?;
        let key = sig.param_key();
        for &f in &self.files {
            for s in queries::file_env(self.db, f).sigs.values() {
                if s.has_body && s.name == sig.name && s.param_key() == key {
                    return Some(s.loc);
                }
            }
        }
        None
    }

    fn is_prelude(&self, loc: ItemLoc) -> bool {
        self.db.prelude() == Some(loc.file)
    }

    /// Whether light `loc` is an ambient light: no `illuminate` and no
    /// `solar` with arguments anywhere in its body.
    pub fn is_ambient_light(&self, loc: ItemLoc) -> Result<bool, EvalError> {
        let info = self.info(loc)?;
        Ok(!info.body.stmts.iter().any(|s| {
            matches!(
                s,
                Stmt::Light {
                    kind: LightStmt::Illuminate,
                    ..
                }
            ) || matches!(s, Stmt::Light { kind: LightStmt::Solar, args, .. } if !args.is_empty())
        }))
    }

    /// The folded default of each parameter of `loc`, as values of the
    /// parameter's type (`None` where there is none).
    pub fn defaults(&self, loc: ItemLoc) -> Result<Vec<Option<Val>>, EvalError> {
        let info = self.info(loc)?;
        let d = queries::param_defaults(self.db, loc.file, loc.index);
        Ok(info
            .param_tys
            .iter()
            .enumerate()
            .map(|(i, ty)| {
                d.get(i)
                    .cloned()
                    .flatten()
                    .map(|c| convert(const_val(&c, ty), ty))
            })
            .collect())
    }

    /// The item tree's parameter names of `loc`.
    pub fn param_names(&self, loc: ItemLoc) -> Vec<String> {
        match queries::item_tree(self.db, loc.file)
            .items
            .get(loc.index as usize)
        {
            Some(Item::Function(f)) => f.params.iter().map(|p| p.name.clone()).collect(),
            _ => Vec::new(),
        }
    }
}

/// A folded constant as a value of type `ty`.
pub fn const_val(c: &pfman_hir::consteval::ConstVal, ty: &Ty) -> Val {
    let data = c.flatten();
    Val {
        dims: if data.len() == 1 && ty.dims.is_empty() {
            Vec::new()
        } else {
            ty.dims.clone()
        },
        data,
    }
}

fn collect_einstein(body: &Body, e: ExprId, out: &mut [BTreeSet<u32>]) {
    if out.get(e.index()).is_some_and(|s| !s.is_empty()) {
        return;
    }
    let mut set = BTreeSet::new();
    if let Expr::Einstein(n) = body.expr(e) {
        set.insert(*n);
    }
    pfman_hir::infer::for_each_child(body.expr(e), |c| {
        if c.index() < e.index() || c.index() > e.index() {
            collect_einstein(body, c, out);
            if let Some(s) = out.get(c.index()) {
                set.extend(s.iter().copied());
            }
        }
    });
    if let Some(slot) = out.get_mut(e.index()) {
        *slot = set;
    }
}

enum Flow {
    Normal,
    Break,
    Continue,
    Return(Option<Val>),
}

/// Where an lvalue lives: a local (or a rendering-context field) and a range of
/// its elements.
struct Place {
    target: Target,
    start: usize,
    dims: Vec<u32>,
}

#[derive(Clone, Copy)]
enum Target {
    Local(LocalId),
    Rc(&'static str),
    /// A temporary holding an rvalue that is indexed (a call's result).
    Temp(usize),
}

struct CallFrame {
    info: std::rc::Rc<FnInfo>,
    locals: Vec<Val>,
    /// Locals that are `px_rc_*` parameters of a shading function.
    rc: Vec<Option<&'static str>>,
    einstein: HashMap<u32, i64>,
    memo: Option<HashMap<ExprId, Val>>,
}

/// The interpreter for one shading call chain at one sample.
pub struct Machine<'p, 'db> {
    prog: &'p LoadedShaders<'db>,
    /// The rendering context: `px_rc_*` name → value.
    pub rc: HashMap<&'static str, Val>,
    lights: &'p [LightInstance],
    /// Emissions of the non-ambient lights at the last position asked for.
    emission_cache: Option<([u64; 3], Vec<Emission>)>,
    ambient_cache: Option<([u64; 3], [f64; 3])>,
    /// Collected by a light's `illuminate` / `solar` statements.
    emissions: Vec<Emission>,
    /// Indexed rvalues of the statements being evaluated (a stack).
    temps: Vec<Val>,
    steps: u64,
    depth: u32,
}

impl<'p, 'db> Machine<'p, 'db> {
    pub fn new(prog: &'p LoadedShaders<'db>, lights: &'p [LightInstance]) -> Machine<'p, 'db> {
        Machine {
            prog,
            rc: HashMap::new(),
            lights,
            emission_cache: None,
            ambient_cache: None,
            emissions: Vec::new(),
            temps: Vec::new(),
            steps: 0,
            depth: 0,
        }
    }

    /// Runs the shading function `loc` with its ordinary parameters `args` (one
    /// per parameter, `px_rc_*` entries ignored) on the current rendering context.
    pub fn run_shading(&mut self, loc: ItemLoc, args: &[Val]) -> Result<(), EvalError> {
        self.call_fn(loc, args.to_vec()).map(|_| ())
    }

    fn call_fn(&mut self, loc: ItemLoc, args: Vec<Val>) -> Result<Val, EvalError> {
        let info = self.prog.info(loc)?;
        if self.depth >= CALL_DEPTH_LIMIT {
            return err(format!(
                "calls nest deeper than {CALL_DEPTH_LIMIT} at `{}`",
                info.name
            ));
        }
        let mut locals = Vec::with_capacity(info.body.locals.len());
        let mut rc = Vec::with_capacity(info.body.locals.len());
        for (i, l) in info.body.locals.iter().enumerate() {
            let ty = info
                .infer
                .local_type(LocalId(i as u32))
                .map(|t| t.0.clone())
                .unwrap_or(Ty::FLOAT);
            let rc_name = match (l.param, info.kind) {
                (Some(_), Some(_)) => rc_param(&l.name).map(|r| r.name),
                _ => None,
            };
            let v = match l.param {
                Some(p) if rc_name.is_none() => match args.get(p) {
                    Some(a) => convert(a.clone(), &ty),
                    None => Val::zeros(&ty.dims),
                },
                _ => Val::zeros(&ty.dims),
            };
            if let Some(n) = rc_name {
                self.rc.entry(n).or_insert_with(|| Val::zeros(&ty.dims));
            }
            locals.push(v);
            rc.push(rc_name);
        }
        let mut frame = CallFrame {
            info: info.clone(),
            locals,
            rc,
            einstein: HashMap::new(),
            memo: None,
        };
        let Some(root) = info.body.root else {
            return err(format!("`{}` has no body", info.name));
        };
        self.depth += 1;
        let flow = self.exec(&mut frame, root);
        self.depth -= 1;
        match flow? {
            Flow::Return(Some(v)) => Ok(convert(v, &info.ret_ty)),
            _ => Ok(Val::zeros(&info.ret_ty.dims)),
        }
    }

    fn tick(&mut self) -> Result<(), EvalError> {
        self.steps += 1;
        if self.steps > STEP_LIMIT {
            return err(format!(
                "a shader ran more than {STEP_LIMIT} statements at one sample (a runaway loop?)"
            ));
        }
        Ok(())
    }

    fn exec(&mut self, f: &mut CallFrame, s: StmtId) -> Result<Flow, EvalError> {
        self.tick()?;
        let info = f.info.clone();
        match info.body.stmt(s) {
            Stmt::Expr(e) => {
                self.eval_top(f, *e)?;
                Ok(Flow::Normal)
            }
            Stmt::Decl(items) => {
                for (l, init) in items {
                    let ty = local_ty(&info, *l);
                    let v = match init {
                        Some(e) => convert(self.eval_top(f, *e)?, &ty),
                        None => Val::zeros(&ty.dims),
                    };
                    self.write_place(
                        f,
                        &Place {
                            target: Target::Local(*l),
                            start: 0,
                            dims: ty.dims.clone(),
                        },
                        v,
                    )?;
                }
                Ok(Flow::Normal)
            }
            Stmt::Block(items) => {
                for st in items {
                    match self.exec(f, *st)? {
                        Flow::Normal => {}
                        other => return Ok(other),
                    }
                }
                Ok(Flow::Normal)
            }
            Stmt::If { cond, then, els } => {
                if truthy(&self.eval_top(f, *cond)?) {
                    self.exec(f, *then)
                } else if let Some(e) = els {
                    self.exec(f, *e)
                } else {
                    Ok(Flow::Normal)
                }
            }
            Stmt::While { cond, body } => {
                while truthy(&self.eval_top(f, *cond)?) {
                    self.tick()?;
                    match self.exec(f, *body)? {
                        Flow::Break => break,
                        Flow::Return(v) => return Ok(Flow::Return(v)),
                        _ => {}
                    }
                }
                Ok(Flow::Normal)
            }
            Stmt::DoUntil { body, cond } => {
                loop {
                    self.tick()?;
                    match self.exec(f, *body)? {
                        Flow::Break => break,
                        Flow::Return(v) => return Ok(Flow::Return(v)),
                        _ => {}
                    }
                    if truthy(&self.eval_top(f, *cond)?) {
                        break;
                    }
                }
                Ok(Flow::Normal)
            }
            Stmt::For {
                init,
                cond,
                step,
                body,
            } => {
                if let Some(i) = init {
                    self.exec(f, *i)?;
                }
                loop {
                    self.tick()?;
                    if let Some(c) = cond
                        && !truthy(&self.eval_top(f, *c)?)
                    {
                        break;
                    }
                    match self.exec(f, *body)? {
                        Flow::Break => break,
                        Flow::Return(v) => return Ok(Flow::Return(v)),
                        _ => {}
                    }
                    if let Some(st) = step {
                        self.eval_top(f, *st)?;
                    }
                }
                Ok(Flow::Normal)
            }
            Stmt::Break => Ok(Flow::Break),
            Stmt::Continue => Ok(Flow::Continue),
            Stmt::Return(e) => match e {
                Some(e) => Ok(Flow::Return(Some(self.eval_top(f, *e)?))),
                None => Ok(Flow::Return(None)),
            },
            Stmt::Light { kind, args, body } => self.light_stmt(f, *kind, args, *body),
            Stmt::Typedef | Stmt::Empty => Ok(Flow::Normal),
        }
    }

    fn light_stmt(
        &mut self,
        f: &mut CallFrame,
        kind: LightStmt,
        args: &[ExprId],
        body: StmtId,
    ) -> Result<Flow, EvalError> {
        let mut vals = Vec::new();
        for a in args {
            vals.push(self.eval_top(f, *a)?);
        }
        match kind {
            LightStmt::Illuminance => {
                let p = match vals.first() {
                    Some(v) => v.as3(),
                    None => self.rc_vec("px_rc_p"),
                };
                let cone = match (vals.get(1), vals.get(2)) {
                    (Some(a), Some(ang)) => Some((normalize(a.as3()), ang.num())),
                    _ => None,
                };
                let ems = self.emissions_at(p)?;
                let saved_l = self.rc.get("px_rc_l").cloned();
                let saved_cl = self.rc.get("px_rc_cl").cloned();
                let mut out = Flow::Normal;
                for em in ems {
                    if let Some((axis, angle)) = cone
                        && !in_cone(em.l, axis, angle)
                    {
                        continue;
                    }
                    self.rc.insert("px_rc_l", Val::vec3(em.l));
                    self.rc.insert("px_rc_cl", Val::vec3(em.cl));
                    match self.exec(f, body)? {
                        Flow::Break => break,
                        Flow::Return(v) => {
                            out = Flow::Return(v);
                            break;
                        }
                        _ => {}
                    }
                }
                restore(&mut self.rc, "px_rc_l", saved_l);
                restore(&mut self.rc, "px_rc_cl", saved_cl);
                Ok(out)
            }
            LightStmt::Illuminate => {
                let from = vals.first().map(|v| v.as3()).unwrap_or([0.0; 3]);
                let p = self.rc_vec("px_rc_p");
                let l = sub(p, from);
                if let (Some(a), Some(ang)) = (vals.get(1), vals.get(2))
                    && !in_cone(l, normalize(a.as3()), ang.num())
                {
                    return Ok(Flow::Normal);
                }
                self.rc.insert("px_rc_l", Val::vec3(l));
                let flow = self.exec(f, body)?;
                let cl = self.rc_vec("px_rc_cl");
                self.emissions.push(Emission {
                    l: scale(l, -1.0),
                    cl,
                });
                Ok(match flow {
                    Flow::Return(v) => Flow::Return(v),
                    _ => Flow::Normal,
                })
            }
            LightStmt::Solar => {
                let flow = match vals.first() {
                    Some(axis) => {
                        let a = axis.as3();
                        self.rc.insert("px_rc_l", Val::vec3(a));
                        let flow = self.exec(f, body)?;
                        let cl = self.rc_vec("px_rc_cl");
                        self.emissions.push(Emission {
                            l: scale(normalize(a), -1.0),
                            cl,
                        });
                        flow
                    }
                    None => self.exec(f, body)?,
                };
                Ok(match flow {
                    Flow::Return(v) => Flow::Return(v),
                    _ => Flow::Normal,
                })
            }
        }
    }

    fn rc_vec(&self, name: &str) -> [f64; 3] {
        self.rc.get(name).map(|v| v.as3()).unwrap_or([0.0; 3])
    }

    /// The emissions of the non-ambient lights toward the point `p`.
    pub fn emissions_at(&mut self, p: [f64; 3]) -> Result<Vec<Emission>, EvalError> {
        let key = p.map(f64::to_bits);
        if let Some((k, e)) = &self.emission_cache
            && *k == key
        {
            return Ok(e.clone());
        }
        let mut all = Vec::new();
        for light in self.lights.iter().filter(|l| !l.ambient) {
            let mut m = Machine::new(self.prog, &[]);
            m.rc.insert("px_rc_p", Val::vec3(p));
            m.run_shading(light.func, &light.args)?;
            all.extend(m.emissions);
        }
        self.emission_cache = Some((key, all.clone()));
        Ok(all)
    }

    /// The sum of the ambient lights' colors.
    pub fn ambient(&mut self) -> Result<[f64; 3], EvalError> {
        let p = self.rc_vec("px_rc_p");
        let key = p.map(f64::to_bits);
        if let Some((k, a)) = self.ambient_cache
            && k == key
        {
            return Ok(a);
        }
        let mut sum = [0.0; 3];
        for light in self.lights.iter().filter(|l| l.ambient) {
            let mut m = Machine::new(self.prog, &[]);
            m.rc.insert("px_rc_p", Val::vec3(p));
            m.run_shading(light.func, &light.args)?;
            sum = crate::value::add(sum, m.rc_vec("px_rc_cl"));
        }
        self.ambient_cache = Some((key, sum));
        Ok(sum)
    }

    /// Evaluates a statement-level expression: Einstein statements loop over
    /// their free indices, and indices in a term are summed.
    fn eval_top(&mut self, f: &mut CallFrame, e: ExprId) -> Result<Val, EvalError> {
        let info = f.info.clone();
        let uses = info.einstein.get(e.index()).is_some_and(|s| !s.is_empty());
        let temps = self.temps.len();
        let out = if uses {
            let saved_memo = f.memo.replace(HashMap::new());
            let out = self.eval_einstein_stmt(f, e);
            f.memo = saved_memo;
            out
        } else {
            self.eval(f, e)
        };
        self.temps.truncate(temps);
        out
    }

    fn eval_einstein_stmt(&mut self, f: &mut CallFrame, e: ExprId) -> Result<Val, EvalError> {
        let info = f.info.clone();
        let body = &info.body;
        let ex = body.unparen(e);
        if let Expr::Assign { op, lhs, rhs } = body.expr(ex) {
            let free: Vec<u32> = info
                .einstein
                .get(lhs.index())
                .map(|s| s.iter().copied().collect())
                .unwrap_or_default();
            if !free.is_empty() {
                let ranges = free
                    .iter()
                    .map(|n| index_range(&info, *n))
                    .collect::<Result<Vec<_>, _>>()?;
                let mut counter = vec![0i64; free.len()];
                loop {
                    for (n, v) in free.iter().zip(&counter) {
                        f.einstein.insert(*n, *v);
                    }
                    let v = self.eval_term(f, *rhs)?;
                    self.assign(f, *op, *lhs, v)?;
                    if !advance(&mut counter, &ranges) {
                        break;
                    }
                }
                for n in &free {
                    f.einstein.remove(n);
                }
                return Ok(Val::void());
            }
            let v = self.eval_term(f, *rhs)?;
            return self.assign(f, *op, *lhs, v);
        }
        self.eval_term(f, e)
    }

    /// A term: sums over the Einstein indices it uses that nothing binds; an
    /// additive chain is split into its terms first.
    fn eval_term(&mut self, f: &mut CallFrame, e: ExprId) -> Result<Val, EvalError> {
        let info = f.info.clone();
        let body = &info.body;
        let ex = body.unparen(e);
        if let Expr::Binary {
            op: op @ (BinOp::Add | BinOp::Sub),
            lhs,
            rhs,
        } = body.expr(ex)
        {
            let a = self.eval_term(f, *lhs)?;
            let b = self.eval_term(f, *rhs)?;
            return arith(*op, a, b);
        }
        let unbound: Vec<u32> = info
            .einstein
            .get(ex.index())
            .map(|s| {
                s.iter()
                    .copied()
                    .filter(|n| !f.einstein.contains_key(n))
                    .collect()
            })
            .unwrap_or_default();
        if unbound.is_empty() {
            return self.eval(f, ex);
        }
        let ranges = unbound
            .iter()
            .map(|n| index_range(&info, *n))
            .collect::<Result<Vec<_>, _>>()?;
        let mut counter = vec![0i64; unbound.len()];
        let mut sum: Option<Val> = None;
        loop {
            for (n, v) in unbound.iter().zip(&counter) {
                f.einstein.insert(*n, *v);
            }
            let v = self.eval(f, ex)?;
            sum = Some(match sum {
                None => v,
                Some(s) => arith(BinOp::Add, s, v)?,
            });
            if !advance(&mut counter, &ranges) {
                break;
            }
        }
        for n in &unbound {
            f.einstein.remove(n);
        }
        Ok(sum.unwrap_or_else(|| Val::scalar(0.0)))
    }

    fn expr_ty(f: &CallFrame, e: ExprId) -> Ty {
        f.info
            .infer
            .expr_type(e)
            .map(|t| t.0.clone())
            .unwrap_or(Ty::FLOAT)
    }

    fn eval(&mut self, f: &mut CallFrame, e: ExprId) -> Result<Val, EvalError> {
        let info = f.info.clone();
        let body = &info.body;
        match body.expr(e) {
            Expr::Missing | Expr::String(_) => Ok(Val::void()),
            Expr::Number(t) => {
                let v = pfman_hir::literal::parse_number(t)
                    .map(|l| l.approx)
                    .unwrap_or(0.0);
                Ok(convert(Val::scalar(v), &Self::expr_ty(f, e)))
            }
            Expr::Local(_) | Expr::Index { .. } => {
                let place = self.place(f, e)?;
                Ok(self.read_place(f, &place))
            }
            Expr::Global(name) => {
                let env = queries::file_env(self.prog.db, info.file);
                match env.consts.get(name).and_then(|c| c.value.clone()) {
                    Some(c) => Ok(const_val(&c, &Self::expr_ty(f, e))),
                    None => err(format!("`{name}` has no constant value")),
                }
            }
            Expr::Einstein(n) => match f.einstein.get(n) {
                Some(v) => Ok(Val::scalar(*v as f64)),
                None => err(format!("the index ${n} is not bound here")),
            },
            Expr::Unary { op, expr } => {
                let v = self.eval(f, *expr)?;
                Ok(match op {
                    UnaryOp::Neg => v.map(|x| -x),
                    UnaryOp::Plus => v,
                    UnaryOp::Not => Val::scalar(if truthy(&v) { 0.0 } else { 1.0 }),
                })
            }
            Expr::IncDec { op, prefix, expr } => {
                let place = self.place(f, *expr)?;
                let old = self.read_place(f, &place);
                let d = if *op == IncDec::Inc { 1.0 } else { -1.0 };
                let new = old.map(|x| x + d);
                self.write_place(f, &place, new.clone())?;
                Ok(if *prefix {
                    self.read_place(f, &place)
                } else {
                    old
                })
            }
            Expr::Binary { op, lhs, rhs } => {
                let (op, lhs, rhs) = (*op, *lhs, *rhs);
                match op {
                    BinOp::And => {
                        let a = truthy(&self.eval(f, lhs)?);
                        Ok(Val::scalar(f64::from(a && truthy(&self.eval(f, rhs)?))))
                    }
                    BinOp::Or => {
                        let a = truthy(&self.eval(f, lhs)?);
                        Ok(Val::scalar(f64::from(a || truthy(&self.eval(f, rhs)?))))
                    }
                    _ => {
                        let a = self.eval(f, lhs)?;
                        let b = self.eval(f, rhs)?;
                        match op {
                            BinOp::Shl | BinOp::Shr | BinOp::BitAnd | BinOp::BitOr => {
                                bit_op(op, &a, &b, &Self::expr_ty(f, lhs))
                            }
                            BinOp::Caret if a.dims == [3] && b.dims == [3] => {
                                Ok(Val::vec3(crate::value::cross(a.as3(), b.as3())))
                            }
                            BinOp::Caret if !a.is_scalar() && !b.is_scalar() => wedge(&a, &b),
                            BinOp::Caret => bit_op(op, &a, &b, &Self::expr_ty(f, lhs)),
                            BinOp::Div if !b.is_scalar() => divide_by_matrix(a, &b),
                            _ => arith(op, a, b),
                        }
                    }
                }
            }
            Expr::Assign { op, lhs, rhs } => {
                let v = self.eval(f, *rhs)?;
                self.assign(f, *op, *lhs, v)
            }
            Expr::Comma { lhs, rhs } => {
                self.eval(f, *lhs)?;
                self.eval(f, *rhs)
            }
            Expr::Ternary { cond, then, els } => {
                if truthy(&self.eval(f, *cond)?) {
                    self.eval(f, *then)
                } else {
                    self.eval(f, *els)
                }
            }
            Expr::Cast { expr, .. } => {
                let v = self.eval(f, *expr)?;
                Ok(convert(v, &Self::expr_ty(f, e)))
            }
            Expr::Paren(i) => self.eval(f, *i),
            Expr::InlineArray(items) => {
                let mut data = Vec::new();
                let mut inner = Vec::new();
                for it in items {
                    let v = self.eval(f, *it)?;
                    inner = v.dims.clone();
                    data.extend(v.data);
                }
                let mut dims = vec![items.len() as u32];
                dims.extend(inner);
                Ok(convert(Val { dims, data }, &Self::expr_ty(f, e)))
            }
            Expr::Call { callee, args, .. } => self.call(f, e, callee, args),
            Expr::BadCall { .. } => err("a call of something that is not a function"),
        }
    }

    fn call(
        &mut self,
        f: &mut CallFrame,
        e: ExprId,
        name: &str,
        args: &[ExprId],
    ) -> Result<Val, EvalError> {
        let memoize = f.memo.is_some()
            && args
                .iter()
                .all(|a| f.info.einstein.get(a.index()).is_none_or(|s| s.is_empty()));
        if memoize && let Some(v) = f.memo.as_ref().and_then(|m| m.get(&e)) {
            return Ok(v.clone());
        }
        let Some(ci) = f.info.infer.calls.get(&e).cloned() else {
            return err(format!("the call of `{name}` was not resolved"));
        };
        let mut vals = Vec::with_capacity(args.len());
        for a in args {
            if matches!(f.info.body.expr(*a), Expr::String(_)) {
                vals.push(Val::void());
            } else {
                vals.push(self.eval(f, *a)?);
            }
        }
        let out = match ci.callee {
            Callee::Intrinsic(i) => {
                let v = self.intrinsic(i, &vals)?;
                convert(v, &Self::expr_ty(f, e))
            }
            Callee::Fn(loc) => {
                let has_body =
                    queries::fn_sig(self.prog.db, loc.file, loc.index).is_some_and(|s| s.has_body);
                if has_body && !self.prog.is_prelude(loc) {
                    self.call_user(loc, vals)?
                } else if let Some(def) = (!self.prog.is_prelude(loc))
                    .then(|| self.prog.definition_of(loc))
                    .flatten()
                {
                    self.call_user(def, vals)?
                } else if name == "ambient" {
                    Val::vec3(self.ambient()?)
                } else {
                    match builtins::call(name, &vals) {
                        Some(v) => v,
                        None => {
                            return err(format!(
                                "`{name}` is declared but has no definition and is not a built-in"
                            ));
                        }
                    }
                }
            }
        };
        if memoize && let Some(m) = f.memo.as_mut() {
            m.insert(e, out.clone());
        }
        Ok(out)
    }

    fn call_user(&mut self, loc: ItemLoc, mut vals: Vec<Val>) -> Result<Val, EvalError> {
        let defaults = self.prog.defaults(loc)?;
        let info = self.prog.info(loc)?;
        // fill missing arguments with defaults; px_rc_* params of a shading
        // callee bind to the shared context instead
        let mut full = Vec::with_capacity(info.param_tys.len());
        let mut given = vals.drain(..);
        for (i, ty) in info.param_tys.iter().enumerate() {
            let name_is_rc = info.kind.is_some()
                && info
                    .body
                    .params
                    .get(i)
                    .and_then(|l| info.body.local(*l))
                    .is_some_and(|l| rc_param(&l.name).is_some());
            if name_is_rc {
                full.push(Val::zeros(&ty.dims));
                continue;
            }
            match given.next() {
                Some(v) => full.push(v),
                None => full.push(
                    defaults
                        .get(i)
                        .cloned()
                        .flatten()
                        .unwrap_or_else(|| Val::zeros(&ty.dims)),
                ),
            }
        }
        self.call_fn(loc, full)
    }

    fn intrinsic(&mut self, i: Intrinsic, v: &[Val]) -> Result<Val, EvalError> {
        let a = |k: usize| v.get(k).map(Val::num).unwrap_or(0.0);
        let v3 = |k: usize| v.get(k).map(Val::as3).unwrap_or([0.0; 3]);
        Ok(match i {
            Intrinsic::FixedAbs => Val::scalar(a(0).abs()),
            Intrinsic::FixedSign => Val::scalar(builtins::sign(a(0))),
            Intrinsic::FixedFloor => Val::scalar(a(0).floor()),
            Intrinsic::FixedCeil => Val::scalar(a(0).ceil()),
            Intrinsic::FixedMin => Val::scalar(a(0).min(a(1))),
            Intrinsic::FixedMax => Val::scalar(a(0).max(a(1))),
            Intrinsic::FixedClamp => Val::scalar(a(0).max(a(1)).min(a(2))),
            Intrinsic::Printf => Val::void(),
            Intrinsic::Diffuse => Val::vec3(self.diffuse(v3(0))?),
            Intrinsic::Specular => Val::vec3(self.specular(v3(0), v3(1), a(2))?),
            Intrinsic::Phong => Val::vec3(self.phong(v3(0), v3(1), a(2))?),
        })
    }

    /// The lights in the hemisphere around `n` (`illuminance(P, n, π/2)`).
    fn hemisphere(&mut self, n: [f64; 3]) -> Result<Vec<Emission>, EvalError> {
        let p = self.rc_vec("px_rc_p");
        Ok(self
            .emissions_at(p)?
            .into_iter()
            .filter(|e| in_cone(e.l, n, std::f64::consts::FRAC_PI_2))
            .collect())
    }

    /// `diffuse(N) = Σ Cl · max(0, N̂·L̂)`.
    pub fn diffuse(&mut self, n: [f64; 3]) -> Result<[f64; 3], EvalError> {
        let nn = normalize(n);
        let mut c = [0.0; 3];
        for em in self.hemisphere(nn)? {
            let k = dot(nn, normalize(em.l)).max(0.0);
            c = crate::value::add(c, scale(em.cl, k));
        }
        Ok(c)
    }

    /// `specular(N, V, r) = Σ Cl · clamp(N̂·Ĥ, 0, 1)^(1/r)`, `Ĥ = normalize(L̂ + V̂)`.
    pub fn specular(
        &mut self,
        n: [f64; 3],
        v: [f64; 3],
        roughness: f64,
    ) -> Result<[f64; 3], EvalError> {
        let nn = normalize(n);
        let vn = normalize(v);
        let mut c = [0.0; 3];
        for em in self.hemisphere(nn)? {
            let h = normalize(crate::value::add(normalize(em.l), vn));
            let k = builtins::pow(dot(nn, h).clamp(0.0, 1.0), 1.0 / roughness);
            c = crate::value::add(c, scale(em.cl, k));
        }
        Ok(c)
    }

    /// `phong(N, V, size) = Σ Cl · clamp(R̂·L̂, 0, 1)^size`, `R̂ = reflect(−V̂, N̂)`.
    pub fn phong(&mut self, n: [f64; 3], v: [f64; 3], size: f64) -> Result<[f64; 3], EvalError> {
        let nn = normalize(n);
        let vn = normalize(v);
        let r = builtins::reflect(scale(vn, -1.0), nn);
        let mut c = [0.0; 3];
        for em in self.hemisphere(nn)? {
            let k = builtins::pow(dot(r, normalize(em.l)).clamp(0.0, 1.0), size);
            c = crate::value::add(c, scale(em.cl, k));
        }
        Ok(c)
    }

    fn assign(
        &mut self,
        f: &mut CallFrame,
        op: Option<BinOp>,
        lhs: ExprId,
        v: Val,
    ) -> Result<Val, EvalError> {
        let place = self.place(f, lhs)?;
        let v = match op {
            None => v,
            Some(op) => {
                let old = self.read_place(f, &place);
                match op {
                    BinOp::Shl | BinOp::Shr | BinOp::BitAnd | BinOp::BitOr => {
                        bit_op(op, &old, &v, &Self::expr_ty(f, lhs))?
                    }
                    BinOp::Caret if old.dims == [3] && v.dims == [3] => {
                        Val::vec3(crate::value::cross(old.as3(), v.as3()))
                    }
                    BinOp::Caret => bit_op(op, &old, &v, &Self::expr_ty(f, lhs))?,
                    _ => arith(op, old, v)?,
                }
            }
        };
        self.write_place(f, &place, v)?;
        Ok(self.read_place(f, &place))
    }

    fn place(&mut self, f: &mut CallFrame, e: ExprId) -> Result<Place, EvalError> {
        let info = f.info.clone();
        match info.body.expr(e) {
            Expr::Paren(i) => self.place(f, *i),
            Expr::Local(l) => {
                let ty = local_ty(&info, *l);
                let target = match f.rc.get(l.index()).copied().flatten() {
                    Some(n) => Target::Rc(n),
                    None => Target::Local(*l),
                };
                Ok(Place {
                    target,
                    start: 0,
                    dims: ty.dims,
                })
            }
            Expr::Index { base, index } => {
                let inner = self.place_or_temp(f, *base)?;
                let i = self.eval(f, *index)?.num();
                let Some((&n, rest)) = inner.dims.split_first() else {
                    return err("indexing a value that is not an array");
                };
                let i = if i.is_nan() { 0.0 } else { i.floor() };
                let i = i.clamp(0.0, f64::from(n.max(1) - 1)) as usize;
                let stride = rest.iter().map(|&d| d as usize).product::<usize>();
                Ok(Place {
                    target: inner.target,
                    start: inner.start + i * stride,
                    dims: rest.to_vec(),
                })
            }
            _ => err("assignment to something that is not a variable"),
        }
    }

    /// A place for an indexed rvalue whose base is not a variable (a call's
    /// result): the value goes into a temporary rendering-context slot.
    fn place_or_temp(&mut self, f: &mut CallFrame, e: ExprId) -> Result<Place, EvalError> {
        let ex = f.info.body.unparen(e);
        match f.info.body.expr(ex) {
            Expr::Local(_) | Expr::Index { .. } => self.place(f, ex),
            _ => {
                let v = self.eval(f, ex)?;
                let dims = v.dims.clone();
                self.temps.push(v);
                Ok(Place {
                    target: Target::Temp(self.temps.len() - 1),
                    start: 0,
                    dims,
                })
            }
        }
    }

    fn read_place(&self, f: &CallFrame, p: &Place) -> Val {
        let n = p.dims.iter().map(|&d| d as usize).product::<usize>();
        let src = match p.target {
            Target::Local(l) => f.locals.get(l.index()),
            Target::Rc(name) => self.rc.get(name),
            Target::Temp(i) => self.temps.get(i),
        };
        let data = src
            .and_then(|v| v.data.get(p.start..p.start + n))
            .map(<[f64]>::to_vec)
            .unwrap_or_else(|| vec![0.0; n]);
        let mut v = Val {
            dims: p.dims.clone(),
            data,
        };
        if let Target::Rc(_) = p.target {
            // a fixed-typed px_rc_* parameter reads its format's value
            if let Some(fmt) = self.rc_fixed(f, p) {
                v = v.map(|x| round_to_fixed(x, fmt));
            }
        }
        v
    }

    fn rc_fixed(&self, f: &CallFrame, p: &Place) -> Option<pfman_hir::ty::FixedFmt> {
        let Target::Rc(name) = p.target else {
            return None;
        };
        let i = f.rc.iter().position(|r| *r == Some(name))?;
        match local_ty(&f.info, LocalId(i as u32)).base {
            // an automatic format is read as exact (R-AUTO-8)
            Base::Fixed(fmt) if !fmt.is_auto() => Some(fmt),
            _ => None,
        }
    }

    fn write_place(&mut self, f: &mut CallFrame, p: &Place, v: Val) -> Result<(), EvalError> {
        let fixed = match p.target {
            Target::Local(l) => match local_ty(&f.info, l).base {
                Base::Fixed(fmt) if !fmt.is_auto() => Some(fmt),
                _ => None,
            },
            Target::Rc(_) => self.rc_fixed(f, p),
            Target::Temp(_) => None,
        };
        let n = p.dims.iter().map(|&d| d as usize).product::<usize>();
        let mut data = v.data;
        if data.len() != n {
            let fill = data.first().copied().unwrap_or(0.0);
            data = vec![fill; n];
        }
        if let Some(fmt) = fixed {
            data.iter_mut().for_each(|x| *x = round_to_fixed(*x, fmt));
        }
        let dst = match p.target {
            Target::Local(l) => f.locals.get_mut(l.index()),
            Target::Rc(name) => self.rc.get_mut(name),
            Target::Temp(i) => self.temps.get_mut(i),
        };
        let Some(dst) = dst else {
            return err("a store into a variable that does not exist");
        };
        match dst.data.get_mut(p.start..p.start + n) {
            Some(slot) => {
                slot.copy_from_slice(&data);
                Ok(())
            }
            None => err("a store outside its variable"),
        }
    }
}

fn restore(rc: &mut HashMap<&'static str, Val>, key: &'static str, v: Option<Val>) {
    match v {
        Some(v) => {
            rc.insert(key, v);
        }
        None => {
            rc.remove(key);
        }
    }
}

fn local_ty(info: &FnInfo, l: LocalId) -> Ty {
    info.infer
        .local_type(l)
        .map(|t| t.0.clone())
        .unwrap_or(Ty::FLOAT)
}

/// Whether direction `l` lies within `angle` of `axis` (`l̂·axis ≥ cos angle`);
/// a zero `l` is inside.
pub fn in_cone(l: [f64; 3], axis: [f64; 3], angle: f64) -> bool {
    let ln = normalize(l);
    if ln == [0.0; 3] {
        return true;
    }
    dot(ln, normalize(axis)) >= angle.cos() - 1e-12
}

fn truthy(v: &Val) -> bool {
    v.data.iter().any(|&x| x != 0.0)
}

fn advance(counter: &mut [i64], ranges: &[i64]) -> bool {
    for (c, r) in counter.iter_mut().zip(ranges) {
        *c += 1;
        if *c < *r {
            return true;
        }
        *c = 0;
    }
    false
}

/// The extent of Einstein index `n` in a body: the extent of the first dimension
/// it indexes.
fn index_range(info: &FnInfo, n: u32) -> Result<i64, EvalError> {
    for (i, ex) in info.body.exprs.iter().enumerate() {
        if let Expr::Index { base, index } = ex
            && matches!(info.body.expr(info.body.unparen(*index)), Expr::Einstein(m) if *m == n)
        {
            let _ = i;
            if let Some((ty, _)) = info.infer.expr_type(*base)
                && let Some(&d) = ty.dims.first()
            {
                return Ok(i64::from(d));
            }
        }
    }
    err(format!("the extent of the index ${n} is unknown"))
}

/// `u ^ v` of two n-vectors, n ≠ 3 (R-LA-4 of docs/language.md): the wedge
/// product, the n×n matrix `w[i][j] = u[i]·v[j] − u[j]·v[i]`.
pub fn wedge(u: &Val, v: &Val) -> Result<Val, EvalError> {
    if u.dims.len() != 1 || u.dims != v.dims {
        return err("a wedge product of values that are not two vectors of one length");
    }
    let n = u.data.len();
    let mut data = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            data[i * n + j] = u.data[i] * v.data[j] - u.data[j] * v.data[i];
        }
    }
    Ok(Val {
        dims: vec![n as u32, n as u32],
        data,
    })
}

/// `a / m` with a matrix divisor (R-LA-1 of docs/language.md): `s / m` is `s`
/// times the inverse of `m`, `b / m` with an array `b` is `b * (1 / m)`.
pub fn divide_by_matrix(a: Val, m: &Val) -> Result<Val, EvalError> {
    let n = match m.dims.as_slice() {
        [r, c] if r == c => *r as usize,
        _ => return err("a division by an array that is not a square matrix"),
    };
    let inv = Val {
        dims: m.dims.clone(),
        data: crate::builtins::inverse(&m.data, n),
    };
    if a.is_scalar() {
        let s = a.num();
        return Ok(inv.map(|x| s * x));
    }
    arith(BinOp::Mul, a, inv)
}

/// `+ - * / %` on values: elementwise for equal shapes, scalar broadcast, and
/// `*` between two arrays a contraction (last index of `a` with the first of `b`).
pub fn arith(op: BinOp, a: Val, b: Val) -> Result<Val, EvalError> {
    let f = |x: f64, y: f64| -> f64 {
        match op {
            BinOp::Add => x + y,
            BinOp::Sub => x - y,
            BinOp::Mul => x * y,
            BinOp::Div => x / y,
            BinOp::Rem => {
                if y == 0.0 {
                    0.0
                } else {
                    x % y
                }
            }
            BinOp::Lt => f64::from(x < y),
            BinOp::Le => f64::from(x <= y),
            BinOp::Gt => f64::from(x > y),
            BinOp::Ge => f64::from(x >= y),
            BinOp::Eq => f64::from(x == y),
            BinOp::Ne => f64::from(x != y),
            _ => 0.0,
        }
    };
    if matches!(op, BinOp::Eq | BinOp::Ne) && (!a.is_scalar() || !b.is_scalar()) {
        let eq = a.data == b.data;
        return Ok(Val::scalar(f64::from(if op == BinOp::Eq {
            eq
        } else {
            !eq
        })));
    }
    if a.is_scalar() && b.is_scalar() {
        return Ok(Val::scalar(f(a.num(), b.num())));
    }
    if b.is_scalar() {
        let y = b.num();
        return Ok(a.map(|x| f(x, y)));
    }
    if a.is_scalar() {
        let x = a.num();
        return Ok(b.map(|y| f(x, y)));
    }
    if op == BinOp::Mul {
        let Some((dims, k)) = pfman_hir::ty::contraction_dims(&a.dims, &b.dims) else {
            return err("a contraction of arrays whose extents differ");
        };
        let k = k as usize;
        let rows = a.data.len() / k.max(1);
        let cols = b.data.len() / k.max(1);
        let mut data = vec![0.0; rows * cols];
        for i in 0..rows {
            for j in 0..cols {
                let mut s = 0.0;
                for q in 0..k {
                    s += a.data.get(i * k + q).copied().unwrap_or(0.0)
                        * b.data.get(q * cols + j).copied().unwrap_or(0.0);
                }
                if let Some(slot) = data.get_mut(i * cols + j) {
                    *slot = s;
                }
            }
        }
        return Ok(Val { dims, data });
    }
    if a.dims != b.dims {
        return err("an elementwise operation on arrays of different shapes");
    }
    Ok(Val {
        dims: a.dims.clone(),
        data: a.data.iter().zip(&b.data).map(|(&x, &y)| f(x, y)).collect(),
    })
}

fn bit_op(op: BinOp, a: &Val, b: &Val, ty: &Ty) -> Result<Val, EvalError> {
    let Base::Fixed(fmt) = ty.base else {
        return err("a bitwise operation on a value that is not fixed");
    };
    let amount = b.num().floor() as i64;
    let out = a
        .data
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let xa = to_bits(x, fmt);
            let xb = to_bits(b.data.get(i).copied().unwrap_or(0.0), fmt);
            let r = match op {
                BinOp::Shl => xa.checked_shl(amount.clamp(0, 127) as u32).unwrap_or(0),
                BinOp::Shr => xa >> amount.clamp(0, 127),
                BinOp::BitAnd => xa & xb,
                BinOp::BitOr => xa | xb,
                _ => xa ^ xb,
            };
            from_bits(r, fmt)
        })
        .collect();
    Ok(Val {
        dims: a.dims.clone(),
        data: out,
    })
}
