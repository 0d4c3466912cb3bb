//! The salsa queries, from text to diagnostics.
//!
//! ```text
//! SourceFile.text ─► parse ─► items_with_map ─┬─► item_tree ─► file_env ─┐
//!                                             └─► ast_id_map             │
//!                    parse + ast_id_map ─► fn_green(file, i) ─► body_with_source_map ─► body ─► infer(file, i)
//! ```
//! `item_tree`, `fn_green` and `body` are the firewalls: they re-execute after an
//! edit but come out equal when the edit did not touch them, so what depends on them
//! is reused (salsa backdates equal results). `uniform_reason(file, i, param)`
//! infers body `i` once more with the parameter varying, to say what needs it
//! uniform.

use pfman_syntax::ast::AstNode;
use pfman_syntax::{Parse, SyntaxKind, SyntaxNode, ast};
use rowan::GreenNode;

use crate::db::{Db, SourceFile};
use crate::env::{Callee, Candidate, ConstInfo, FileEnv, FnSig, ParamSig, rc_param};
use crate::hir::{BaseRef, Body, ShadingKind};
use crate::infer::{InferenceResult, infer_body};
use crate::intrinsics;
use crate::item_tree::{Item, ItemLoc, ItemTree};
use crate::lower::{AstIdMap, BodySourceMap, lower_body, lower_items};
use crate::ty::{Qual, Ty};

/// The file's syntax tree and syntax errors (reparsed incrementally from the
/// file's last parse when the database keeps one: [`crate::db::ReparseCache`]).
#[salsa::tracked(returns(ref))]
pub fn parse(db: &dyn Db, file: SourceFile) -> Parse {
    match db.reparse_cache() {
        Some(cache) => cache.parse(file, file.text(db)),
        None => pfman_syntax::parse(file.text(db)),
    }
}

/// The item tree and AST id map, lowering again only the items an edit
/// changed when the database keeps the last lowering
/// ([`crate::incremental`]).
#[salsa::tracked(returns(ref))]
fn items_with_map(db: &dyn Db, file: SourceFile) -> (ItemTree, AstIdMap) {
    let tree = parse(db, file).tree();
    match db.reparse_cache() {
        Some(cache) => cache.lower_items(file, &tree),
        None => lower_items(&tree),
    }
}

/// The file's items, without positions.
#[salsa::tracked(returns(ref))]
pub fn item_tree(db: &dyn Db, file: SourceFile) -> ItemTree {
    items_with_map(db, file).0.clone()
}

/// Where the file's items are.
#[salsa::tracked(returns(ref))]
pub fn ast_id_map(db: &dyn Db, file: SourceFile) -> AstIdMap {
    items_with_map(db, file).1.clone()
}

/// The green nodes of the file's function items, by item index (one pass over
/// the tree).
#[salsa::tracked(returns(ref))]
fn item_greens(db: &dyn Db, file: SourceFile) -> Vec<Option<GreenNode>> {
    let map = ast_id_map(db, file);
    let root = parse(db, file).syntax();
    let mut functions = root
        .children()
        .filter(|n| n.kind() == SyntaxKind::FUNCTION)
        .peekable();
    map.items
        .iter()
        .map(|spans| {
            if spans.kind != SyntaxKind::FUNCTION {
                return None;
            }
            while functions
                .peek()
                .is_some_and(|n| n.text_range().start() < spans.node.start())
            {
                functions.next();
            }
            functions
                .peek()
                .filter(|n| n.text_range() == spans.node)
                .map(|n| n.green().to_owned())
        })
        .collect()
}

/// The green node of function item `index` (positions relative to its start).
#[salsa::tracked(returns(ref))]
pub fn fn_green(db: &dyn Db, file: SourceFile, index: u32) -> Option<GreenNode> {
    item_greens(db, file).get(index as usize).cloned().flatten()
}

/// The lowered body of function item `index` and its source map.
#[salsa::tracked(returns(ref))]
pub fn body_with_source_map(db: &dyn Db, file: SourceFile, index: u32) -> (Body, BodySourceMap) {
    match fn_green(db, file, index) {
        Some(green) => match ast::Function::cast(SyntaxNode::new_root(green.clone())) {
            Some(f) => lower_body(&f),
            None => Default::default(),
        },
        None => Default::default(),
    }
}

/// The lowered body alone (equal across edits that only move text).
#[salsa::tracked(returns(ref))]
pub fn body(db: &dyn Db, file: SourceFile, index: u32) -> Body {
    body_with_source_map(db, file, index).0.clone()
}

/// The body's source map alone.
#[salsa::tracked(returns(ref))]
pub fn body_source_map(db: &dyn Db, file: SourceFile, index: u32) -> BodySourceMap {
    body_with_source_map(db, file, index).1.clone()
}

fn shading_kind(b: &BaseRef) -> Option<ShadingKind> {
    match b {
        BaseRef::Shading(k) => Some(*k),
        _ => None,
    }
}

/// Resolves the signatures of a file's functions, given the typedefs and constants
/// in `env`.
fn signatures(file: SourceFile, tree: &ItemTree, env: &FileEnv) -> Vec<FnSig> {
    let mut out = Vec::new();
    for (i, item) in tree.items.iter().enumerate() {
        let Item::Function(f) = item else { continue };
        let kind = shading_kind(&f.ret.base);
        let ret_ty = env.lower_auto(&f.ret, &[]).unwrap_or(Ty::ERROR);
        let params = f
            .params
            .iter()
            .map(|p| {
                let is_rc = kind.is_some() && rc_param(&p.name).is_some();
                ParamSig {
                    name: p.name.clone(),
                    ty: env.lower_auto(&p.ty, &p.name_dims).unwrap_or(Ty::ERROR),
                    qual: if is_rc {
                        Qual::Varying
                    } else {
                        p.ty.qual.unwrap_or(Qual::Uniform)
                    },
                    is_rc,
                    has_default: p.default.is_some(),
                    attrs: p.ty.attrs.clone(),
                }
            })
            .collect();
        out.push(FnSig {
            loc: ItemLoc {
                file,
                index: i as u32,
            },
            name: f.name.clone(),
            ret_ty,
            ret_qual: f.ret.qual.unwrap_or(Qual::Uniform),
            kind,
            params,
            extern_abi: f.extern_abi.clone(),
            has_body: f.has_body,
            doc: f.doc.clone(),
        });
    }
    out
}

/// Typedefs and constants of one file (the prelude declares no typedefs).
fn types_and_consts(file: SourceFile, tree: &ItemTree, env: &mut FileEnv) {
    for item in &tree.items {
        if let Item::Typedef(d) = item {
            if env.typedefs.contains_key(&d.name) {
                continue;
            }
            // typedefs may use earlier typedefs
            let t = env.lower(&d.ty, &d.name_dims).map_err(|_| ());
            env.typedefs.insert(d.name.clone(), t);
        }
    }
    for (i, item) in tree.items.iter().enumerate() {
        if let Item::Var(d) = item {
            if env.consts.contains_key(&d.name) {
                continue;
            }
            let ty = env.lower(&d.ty, &d.name_dims).unwrap_or(Ty::ERROR);
            let value = d
                .init
                .as_ref()
                .and_then(|e| crate::consteval::eval(e, &|n| env.const_value(n)).ok());
            env.consts.insert(
                d.name.clone(),
                ConstInfo {
                    loc: ItemLoc {
                        file,
                        index: i as u32,
                    },
                    ty,
                    value,
                },
            );
        }
    }
}

/// The resolved environment of `file`: its typedefs and constants, and the
/// overload sets of every function a call can reach (the file's own functions,
/// the prelude's, the intrinsics).
#[salsa::tracked(returns(ref))]
pub fn file_env(db: &dyn Db, file: SourceFile) -> FileEnv {
    let mut env = FileEnv {
        prelude_file: db.prelude(),
        ..FileEnv::default()
    };
    let prelude = db.prelude().filter(|p| *p != file);
    // the prelude's constants (PI) first, then the file's own
    if let Some(p) = prelude {
        let mut penv = FileEnv::default();
        types_and_consts(p, item_tree(db, p), &mut penv);
        env.consts = penv.consts;
    }
    let tree = item_tree(db, file);
    let mut own = FileEnv::default();
    types_and_consts(file, tree, &mut own);
    env.typedefs = own.typedefs;
    for (k, v) in own.consts.iter() {
        env.consts.insert(k.clone(), v.clone());
    }
    let own_sigs = signatures(file, tree, &env);
    let prelude_sigs = match prelude {
        Some(p) => {
            let penv = FileEnv {
                consts: env.consts.clone(),
                ..FileEnv::default()
            };
            signatures(p, item_tree(db, p), &penv)
        }
        None => Vec::new(),
    };
    // overload sets: the file's declarations (a prototype and its definition are
    // one candidate, the definition preferred), then the prelude's (a user
    // declaration with the same parameters names the same function), then the
    // intrinsics
    let add = |env: &mut FileEnv, s: &FnSig| {
        let set = env.functions.entry(s.name.clone()).or_default();
        let existing = set.iter().position(|c| {
            c.sig.params == s.call_sig().params
                && matches!(c.callee, Callee::Fn(_))
                && c.kind.is_none() == s.kind.is_none()
        });
        let cand = Candidate {
            callee: Callee::Fn(s.loc),
            sig: s.call_sig(),
            display: s.display(),
            kind: s.kind,
        };
        match existing {
            Some(i) => {
                if s.has_body
                    && s.loc.file == file
                    && let Some(slot) = set.get_mut(i)
                {
                    *slot = cand;
                }
            }
            None => set.push(cand),
        }
    };
    for s in &own_sigs {
        add(&mut env, s);
    }
    for s in &prelude_sigs {
        add(&mut env, s);
    }
    for i in intrinsics::ALL {
        let sig = i.sig();
        let set = env.functions.entry(i.name().to_string()).or_default();
        // a declaration with the same parameters shadows the intrinsic
        if set.iter().any(|c| c.sig.params == sig.params) {
            continue;
        }
        set.push(Candidate {
            callee: Callee::Intrinsic(*i),
            sig,
            display: i.signature_text(),
            kind: None,
        });
    }
    for s in own_sigs {
        env.sigs.insert(s.loc.index, s);
    }
    env
}

/// The signature of function item `index` of `file`.
pub fn fn_sig(db: &dyn Db, file: SourceFile, index: u32) -> Option<&FnSig> {
    file_env(db, file).sigs.get(&index)
}

/// Inference of function item `index`.
#[salsa::tracked(returns(ref))]
pub fn infer(db: &dyn Db, file: SourceFile, index: u32) -> InferenceResult {
    let env = file_env(db, file);
    let Some(sig) = env.sigs.get(&index) else {
        return InferenceResult::default();
    };
    infer_body(body(db, file, index), env, sig)
}

/// Indices of the function items of `file` that have bodies.
pub fn defined_functions(db: &dyn Db, file: SourceFile) -> Vec<u32> {
    item_tree(db, file)
        .items
        .iter()
        .enumerate()
        .filter_map(|(i, it)| match it {
            Item::Function(f) if f.has_body => Some(i as u32),
            _ => None,
        })
        .collect()
}

/// The values of function item `index`'s parameter defaults (`None` where a
/// parameter has none, or it is not a constant: that is reported as E0406).
/// Scenes bind shading parameters by name; these fill the ones a scene leaves out.
pub fn param_defaults(
    db: &dyn Db,
    file: SourceFile,
    index: u32,
) -> Vec<Option<crate::consteval::ConstVal>> {
    let env = file_env(db, file);
    match item_tree(db, file).items.get(index as usize) {
        Some(Item::Function(f)) => f
            .params
            .iter()
            .map(|p| {
                p.default
                    .as_ref()
                    .and_then(|d| crate::consteval::eval(d, &|n| env.const_value(n)).ok())
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// The shading functions of a program that have bodies, by name: what a scene can
/// bind.
pub fn shading_functions(
    db: &dyn Db,
    program: crate::db::Program,
) -> Vec<(String, ShadingKind, ItemLoc)> {
    let mut out = Vec::new();
    for &f in program.files(db) {
        for s in file_env(db, f).sigs.values() {
            if let (Some(k), true) = (s.kind, s.has_body) {
                out.push((s.name.clone(), k, s.loc));
            }
        }
    }
    out
}

/// Why a parameter of a shading function is uniform, for a scene that gives it
/// per-face or per-vertex values (E0734).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UniformReason {
    /// The qualifier written on the parameter: `Some(Uniform)`, or `None` when it
    /// has none (shader parameters are uniform unless declared `varying`).
    pub written: Option<Qual>,
    /// What the function would not check with the parameter declared
    /// `varying`: the first error inference reports then and not as written
    /// (a use that needs the parameter uniform). `None`: declaring it
    /// `varying` is enough.
    pub blocking: Option<String>,
}

/// Why parameter `param` of function item `index` must be uniform: how it is
/// declared, and what declaring it `varying` would break (the body inferred
/// again with the parameter varying, compared with [`infer`]). `None` when the
/// item is not a function with such a parameter, or the parameter is varying.
#[salsa::tracked(returns(ref))]
pub fn uniform_reason(
    db: &dyn Db,
    file: SourceFile,
    index: u32,
    param: u32,
) -> Option<UniformReason> {
    let sig = fn_sig(db, file, index)?;
    let p = sig.params.get(param as usize)?;
    if p.qual != Qual::Uniform {
        return None;
    }
    let body = body(db, file, index);
    let Some(local) = body
        .params
        .get(param as usize)
        .and_then(|l| body.locals.get(l.index()))
    else {
        return Some(UniformReason {
            written: None,
            blocking: None,
        });
    };
    let written = local.ty.qual;
    let mut vbody = body.clone();
    let mut vsig = sig.clone();
    if let Some(l) = vbody
        .params
        .get(param as usize)
        .copied()
        .and_then(|l| vbody.locals.get_mut(l.index()))
    {
        l.ty.qual = Some(Qual::Varying);
    }
    if let Some(x) = vsig.params.get_mut(param as usize) {
        x.qual = Qual::Varying;
    }
    let before = infer(db, file, index);
    let after = infer_body(&vbody, file_env(db, file), &vsig);
    let blocking = after
        .diagnostics
        .iter()
        .filter(|d| d.severity == pfman_diag::Severity::Error)
        .find(|d| !before.diagnostics.iter().any(|b| b.message == d.message))
        .map(|d| d.message.clone());
    Some(UniformReason { written, blocking })
}
