//! The whole-program rules, across functions and files: definitions repeated
//! in two files (E0306, E0307), prototypes against their definitions (E0305),
//! extern prototypes against the host functions (E0310), and the rules over the
//! call graph: light passes made in loops and the one light pass of a surface
//! (E0411), recursion (E0207, E0208).

use std::collections::{BTreeMap, BTreeSet, HashMap};

use pfman_diag::Severity;
use pfman_syntax::TextRange;

use super::{FileDiagnostic, item_name_range, item_offset, shift};
use crate::db::{Db, Program, SourceFile};
use crate::diag::Anchor;
use crate::env::FnSig;
use crate::hir::{ExprId, ShadingKind};
use crate::item_tree::ItemLoc;
use crate::queries::{body_source_map, defined_functions, file_env, infer};
use crate::ty::{Qual, Ty};

/// Whole-program rules: prototypes against definitions in other files, recursion,
/// the one light pass. Reads inference results; never re-runs them after an edit
/// that leaves them equal.
#[salsa::tracked(returns(ref))]
pub fn program_diagnostics(db: &dyn Db, program: Program) -> Vec<FileDiagnostic> {
    let files = program.files(db).clone();
    let mut out = Vec::new();
    let Definitions { defs, protos } = Definitions::of(db, &files);
    duplicate_definitions(db, &defs, &mut out);
    duplicate_shading_functions(db, &files, &defs, &mut out);
    prototype_mismatches(db, &defs, &protos, &mut out);
    extern_links(db, &defs, &protos, &mut out);
    let graph = CallGraph::of(db, &files, &defs);
    light_passes_in_loops(db, &graph, &mut out);
    recursion_rules(db, &graph, &mut out);
    one_light_pass(db, &graph, &mut out);
    let file_pos = |f: SourceFile| files.iter().position(|x| *x == f).unwrap_or(usize::MAX);
    out.sort_by(|a, b| {
        (file_pos(a.file), a.range.start(), a.range.end(), &a.code).cmp(&(
            file_pos(b.file),
            b.range.start(),
            b.range.end(),
            &b.code,
        ))
    });
    out
}

/// A function by name and parameter types.
type Key = (String, Vec<(Ty, Qual)>);

/// The program's functions: every definition by (name, parameters), and the
/// prototypes.
struct Definitions {
    defs: HashMap<Key, Vec<FnSig>>,
    protos: Vec<FnSig>,
}

impl Definitions {
    fn of(db: &dyn Db, files: &[SourceFile]) -> Definitions {
        let mut defs: HashMap<Key, Vec<FnSig>> = HashMap::new();
        let mut protos: Vec<FnSig> = Vec::new();
        for &f in files {
            for s in file_env(db, f).sigs.values() {
                if s.has_body {
                    defs.entry((s.name.clone(), s.param_key()))
                        .or_default()
                        .push(s.clone());
                } else {
                    protos.push(s.clone());
                }
            }
        }
        Definitions { defs, protos }
    }
}

/// An error of the whole program, without labels yet.
fn program_error(file: SourceFile, range: TextRange, code: &str, msg: String) -> FileDiagnostic {
    FileDiagnostic {
        code: code.to_string(),
        severity: Severity::Error,
        message: msg,
        file,
        range,
        label: String::new(),
        labels: Vec::new(),
        notes: Vec::new(),
        help: None,
        fix: None,
    }
}

/// A function defined in two files with the same parameters (E0306).
fn duplicate_definitions(
    db: &dyn Db,
    defs: &HashMap<Key, Vec<FnSig>>,
    out: &mut Vec<FileDiagnostic>,
) {
    for list in defs.values() {
        let mut by_file: BTreeSet<u32> = BTreeSet::new();
        for s in list.iter().skip(1) {
            if s.loc.file == list[0].loc.file {
                continue; // reported by the file's own checks
            }
            if s.kind.is_some() && list[0].kind.is_some() {
                continue; // two shading functions: one E0307 below
            }
            if !by_file.insert(s.loc.index) {
                continue;
            }
            let mut d = program_error(
                s.loc.file,
                item_name_range(db, s.loc),
                "E0306",
                format!(
                    "`{}` is defined in two files with the same parameters",
                    s.name
                ),
            );
            d.label = "defined again here".into();
            d.labels.push((
                list[0].loc.file,
                item_name_range(db, list[0].loc),
                "first defined here".into(),
            ));
            d.help = Some("remove one definition, or change its parameters".into());
            out.push(d);
        }
    }
}

/// A shading function defined in two files (E0307): scenes bind them by name.
fn duplicate_shading_functions(
    db: &dyn Db,
    files: &[SourceFile],
    defs: &HashMap<Key, Vec<FnSig>>,
    out: &mut Vec<FileDiagnostic>,
) {
    // shading functions are bound by name across the whole program
    let mut shading: BTreeMap<String, Vec<FnSig>> = BTreeMap::new();
    for list in defs.values() {
        for s in list {
            if s.kind.is_some() {
                shading.entry(s.name.clone()).or_default().push(s.clone());
            }
        }
    }
    let file_pos = |f: SourceFile| files.iter().position(|x| *x == f).unwrap_or(usize::MAX);
    for list in shading.values_mut() {
        list.sort_by_key(|s| (file_pos(s.loc.file), s.loc.index));
    }
    for list in shading.values() {
        let Some(first) = list.first() else { continue };
        for other in list.iter().skip(1) {
            if other.loc.file == first.loc.file {
                continue; // reported by the file's own checks
            }
            let mut d = program_error(
                other.loc.file,
                item_name_range(db, other.loc),
                "E0307",
                format!(
                    "the shading function `{}` is defined in two files",
                    other.name
                ),
            );
            d.label = "another definition of that name".into();
            d.labels.push((
                first.loc.file,
                item_name_range(db, first.loc),
                "the first definition".into(),
            ));
            d.help = Some("scenes bind shading functions by name: give each its own name".into());
            out.push(d);
        }
    }
}

/// A prototype whose result or kind differs from its definition in another
/// file (E0305).
fn prototype_mismatches(
    db: &dyn Db,
    defs: &HashMap<Key, Vec<FnSig>>,
    protos: &[FnSig],
    out: &mut Vec<FileDiagnostic>,
) {
    for p in protos {
        if let Some(list) = defs.get(&(p.name.clone(), p.param_key()))
            && let Some(def) = list.iter().find(|d| d.loc.file != p.loc.file)
            && (def.ret_ty != p.ret_ty || def.ret_qual != p.ret_qual || def.kind != p.kind)
        {
            let mut d = program_error(
                p.loc.file,
                item_name_range(db, p.loc),
                "E0305",
                format!(
                    "the prototype of `{}` disagrees with its definition",
                    p.name
                ),
            );
            d.label = format!("declared to return {} {}", p.ret_qual, p.ret_ty);
            d.labels.push((
                def.loc.file,
                item_name_range(db, def.loc),
                format!("defined to return {} {}", def.ret_qual, def.ret_ty),
            ));
            d.help = Some("a prototype must match its definition".into());
            out.push(d);
        }
    }
}

/// Link time (E0310).
fn extern_links(
    db: &dyn Db,
    defs: &HashMap<Key, Vec<FnSig>>,
    protos: &[FnSig],
    out: &mut Vec<FileDiagnostic>,
) {
    // link time: an extern prototype names a host function (one of the
    // prelude's) or an extern function the program defines
    let prelude = db.prelude();
    let types = |s: &FnSig| s.params.iter().map(|p| p.ty.clone()).collect::<Vec<_>>();
    let hosts: Vec<FnSig> = prelude
        .map(|pf| {
            file_env(db, pf)
                .sigs
                .values()
                .filter(|h| h.extern_abi.is_some())
                .cloned()
                .collect()
        })
        .unwrap_or_default();
    for p in protos
        .iter()
        .filter(|p| p.extern_abi.is_some() && Some(p.loc.file) != prelude)
    {
        let defined = defs
            .values()
            .flatten()
            .any(|d| d.extern_abi.is_some() && d.name == p.name && types(d) == types(p));
        if defined {
            continue;
        }
        let same_name: Vec<&FnSig> = hosts.iter().filter(|h| h.name == p.name).collect();
        let at = item_name_range(db, p.loc);
        match same_name.iter().find(|h| types(h) == types(p)) {
            Some(h) if h.ret_ty == p.ret_ty => {}
            Some(h) => {
                let mut d = program_error(
                    p.loc.file,
                    at,
                    "E0310",
                    format!(
                        "the host function `{}` returns {}, not {}",
                        p.name, h.ret_ty, p.ret_ty
                    ),
                );
                d.label = format!("declared to return {}", p.ret_ty);
                d.help = Some(format!("declare it as the host has it: {}", h.display()));
                out.push(d);
            }
            None => {
                let mut names: Vec<&str> = hosts.iter().map(|h| h.name.as_str()).collect();
                names.sort_unstable();
                names.dedup();
                let (message, help) = if same_name.is_empty() {
                    (
                        format!("no host function is named `{}`", p.name),
                        format!(
                            "an extern prototype must name a host function the toolkit links ({}) or an extern function defined in the program; define `{}` in pfman instead",
                            names.join(", "),
                            p.name
                        ),
                    )
                } else {
                    (
                        format!("no host function `{}` takes these parameters", p.name),
                        format!(
                            "the host has {}",
                            same_name
                                .iter()
                                .map(|h| h.display())
                                .collect::<Vec<_>>()
                                .join(" and ")
                        ),
                    )
                };
                let mut d = program_error(p.loc.file, at, "E0310", message);
                d.label = "declared extern here".into();
                d.help = Some(help);
                out.push(d);
            }
        }
    }
}

/// The call graph over the program's definitions.
struct CallGraph {
    /// The defined functions.
    nodes: Vec<ItemLoc>,
    /// Per node, its calls: (callee's node, the call, under varying control).
    edges: Vec<Vec<(usize, ExprId, bool)>>,
    /// Per node, its calls inside a loop or an `illuminance` body: (callee's
    /// node, the call).
    repeated: Vec<Vec<(usize, ExprId)>>,
}

impl CallGraph {
    fn of(db: &dyn Db, files: &[SourceFile], defs: &HashMap<Key, Vec<FnSig>>) -> CallGraph {
        let resolve = |loc: ItemLoc| -> Option<ItemLoc> {
            let s = file_env(db, loc.file).sigs.get(&loc.index)?;
            if s.has_body {
                return Some(loc);
            }
            defs.get(&(s.name.clone(), s.param_key()))
                .and_then(|l| l.first())
                .map(|d| d.loc)
        };
        let mut nodes: Vec<ItemLoc> = Vec::new();
        for &f in files {
            for i in defined_functions(db, f) {
                nodes.push(ItemLoc { file: f, index: i });
            }
        }
        let index_of: HashMap<ItemLoc, usize> =
            nodes.iter().enumerate().map(|(i, l)| (*l, i)).collect();
        let mut edges: Vec<Vec<(usize, crate::hir::ExprId, bool)>> = vec![Vec::new(); nodes.len()];
        let mut repeated: Vec<Vec<(usize, crate::hir::ExprId)>> = vec![Vec::new(); nodes.len()];
        for (n, loc) in nodes.iter().enumerate() {
            db.unwind_if_revision_cancelled();
            for c in &infer(db, loc.file, loc.index).facts.calls {
                if let Some(&t) = resolve(c.callee).and_then(|c| index_of.get(&c)) {
                    edges[n].push((t, c.expr, c.varying_control));
                    if c.repeated {
                        repeated[n].push((t, c.expr));
                    }
                }
            }
        }
        CallGraph {
            nodes,
            edges,
            repeated,
        }
    }
}

/// A function that makes a pass over the lights (itself or through a call),
/// called inside a loop or an `illuminance` body (E0411).
fn light_passes_in_loops(db: &dyn Db, graph: &CallGraph, out: &mut Vec<FileDiagnostic>) {
    let CallGraph {
        nodes,
        edges,
        repeated,
    } = graph;
    // functions that make a pass over the lights, themselves or through a call
    let mut passes: Vec<bool> = nodes
        .iter()
        .map(|l| {
            let f = &infer(db, l.file, l.index).facts;
            !f.illuminance.is_empty() || !f.light_loop_calls.is_empty()
        })
        .collect();
    let mut changed = true;
    while changed {
        changed = false;
        for n in 0..nodes.len() {
            if !passes[n] && edges[n].iter().any(|&(t, _, _)| passes[t]) {
                passes[n] = true;
                changed = true;
            }
        }
    }
    for (n, loc) in nodes.iter().enumerate() {
        for &(t, e) in &repeated[n] {
            if !passes[t] {
                continue;
            }
            let callee = nodes
                .get(t)
                .and_then(|l| file_env(db, l.file).sigs.get(&l.index))
                .map(|s| s.name.clone())
                .unwrap_or_default();
            let m = body_source_map(db, loc.file, loc.index);
            let range = shift(
                m.anchor(Anchor::Expr(e)),
                item_offset(db, loc.file, loc.index),
            );
            let mut d = program_error(
                loc.file,
                range,
                "E0411",
                format!(
                    "`{callee}` makes a pass over the lights, and is called inside a loop or an `illuminance` body"
                ),
            );
            d.label = "each call would be another pass over the lights".into();
            if let Some(l) = nodes.get(t) {
                d.labels.push((
                    l.file,
                    item_name_range(db, *l),
                    "uses illuminance or a light-loop function".into(),
                ));
            }
            d.help = Some("a surface evaluates each light once: call it once, outside loops and `illuminance`".into());
            out.push(d);
        }
    }
}

/// Recursion: a recursive function is uniform throughout (E0207), and recurses
/// under uniform control only (E0208).
fn recursion_rules(db: &dyn Db, graph: &CallGraph, out: &mut Vec<FileDiagnostic>) {
    let CallGraph { nodes, edges, .. } = graph;
    let scc = tarjan(edges);
    let expr_range = |loc: ItemLoc, e: crate::hir::ExprId| -> TextRange {
        let m = body_source_map(db, loc.file, loc.index);
        shift(
            m.anchor(Anchor::Expr(e)),
            item_offset(db, loc.file, loc.index),
        )
    };
    for (n, loc) in nodes.iter().enumerate() {
        for &(t, e, vc) in &edges[n] {
            if scc[t] != scc[n] {
                continue;
            }
            let caller = infer(db, loc.file, loc.index);
            let name = file_env(db, loc.file)
                .sigs
                .get(&loc.index)
                .map(|s| s.name.clone())
                .unwrap_or_default();
            if let Some((what, anchor)) = &caller.facts.varying_value {
                let m = body_source_map(db, loc.file, loc.index);
                let mut d = program_error(
                    loc.file,
                    expr_range(*loc, e),
                    "E0207",
                    format!("the recursive function `{name}` has varying values: {what}"),
                );
                d.label = "recursive call".into();
                d.labels.push((
                    loc.file,
                    shift(m.anchor(*anchor), item_offset(db, loc.file, loc.index)),
                    "varying here".into(),
                ));
                d.help = Some("recursion runs on the host, so a recursive function must be uniform throughout: make it uniform, or write a uniform loop".into());
                out.push(d);
            } else if vc {
                let mut d = program_error(
                    loc.file,
                    expr_range(*loc, e),
                    "E0208",
                    format!(
                        "the recursive call of `{}` is under varying control flow",
                        nodes
                            .get(t)
                            .and_then(|l| file_env(db, l.file).sigs.get(&l.index))
                            .map(|s| s.name.clone())
                            .unwrap_or_default()
                    ),
                );
                d.label = "called under a varying condition".into();
                d.help = Some(
                    "recursive calls must happen under uniform control: test a uniform condition"
                        .into(),
                );
                out.push(d);
            }
        }
    }
}

/// The one light pass: at most one `illuminance` reachable from a surface
/// (E0411).
fn one_light_pass(db: &dyn Db, graph: &CallGraph, out: &mut Vec<FileDiagnostic>) {
    let CallGraph { nodes, edges, .. } = graph;
    for (n, loc) in nodes.iter().enumerate() {
        let is_surface = file_env(db, loc.file)
            .sigs
            .get(&loc.index)
            .is_some_and(|s| s.kind == Some(ShadingKind::Surface));
        if !is_surface {
            continue;
        }
        let mut seen = vec![false; nodes.len()];
        let mut stack = vec![n];
        let mut order = Vec::new();
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut seen[x], true) {
                continue;
            }
            order.push(x);
            for &(t, _, _) in &edges[x] {
                stack.push(t);
            }
        }
        let mut found: Vec<(ItemLoc, TextRange)> = Vec::new();
        for x in order {
            let l = nodes[x];
            let m = body_source_map(db, l.file, l.index);
            let off = item_offset(db, l.file, l.index);
            for s in &infer(db, l.file, l.index).facts.illuminance {
                found.push((l, shift(m.anchor(Anchor::Stmt(*s)), off)));
            }
        }
        if found.len() > 1 {
            let name = file_env(db, loc.file)
                .sigs
                .get(&loc.index)
                .map(|s| s.name.clone())
                .unwrap_or_default();
            let (_, first) = found[0];
            let mut d = program_error(
                found[1].0.file,
                found[1].1,
                "E0411",
                format!(
                    "the surface `{name}` reaches {} `illuminance` statements; a surface makes one pass over the lights",
                    found.len()
                ),
            );
            d.label = "another pass over the lights".into();
            d.labels
                .push((found[0].0.file, first, "the first `illuminance`".into()));
            d.labels
                .push((loc.file, item_name_range(db, *loc), "the surface".into()));
            d.help = Some("merge the bodies into one `illuminance`, or use diffuse/specular/phong, which join the one pass".into());
            out.push(d);
        }
    }
}

/// Strongly connected components: the component number of each node.
fn tarjan(edges: &[Vec<(usize, crate::hir::ExprId, bool)>]) -> Vec<usize> {
    let n = edges.len();
    let mut index = vec![usize::MAX; n];
    let mut low = vec![0; n];
    let mut on = vec![false; n];
    let mut comp = vec![usize::MAX; n];
    let mut stack = Vec::new();
    let mut next = 0;
    let mut ncomp = 0;
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        // iterative DFS: (node, next edge)
        let mut work = vec![(root, 0usize)];
        while let Some(&mut (v, ref mut ei)) = work.last_mut() {
            if *ei == 0 && index[v] == usize::MAX {
                index[v] = next;
                low[v] = next;
                next += 1;
                stack.push(v);
                on[v] = true;
            }
            if let Some(&(w, _, _)) = edges[v].get(*ei) {
                *ei += 1;
                if index[w] == usize::MAX {
                    work.push((w, 0));
                } else if on[w] {
                    low[v] = low[v].min(index[w]);
                }
            } else {
                work.pop();
                if let Some(&(p, _)) = work.last() {
                    low[p] = low[p].min(low[v]);
                }
                if low[v] == index[v] {
                    while let Some(w) = stack.pop() {
                        on[w] = false;
                        comp[w] = ncomp;
                        if w == v {
                            break;
                        }
                    }
                    ncomp += 1;
                }
            }
        }
    }
    comp
}
