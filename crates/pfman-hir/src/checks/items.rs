//! The item-level rules of one file: typedefs, top-level constants, function
//! signatures and their parameters (rendering-context parameters, defaults,
//! `extern` functions), and the overload sets of the file.

use std::collections::{BTreeMap, HashMap};

use pfman_diag::Severity;
use pfman_syntax::TextRange;

use super::FileDiagnostic;
use crate::consteval::{self, ConstVal};
use crate::db::{Db, SourceFile};
use crate::env::{FileEnv, FnSig, RcParam, TyError, rc_param};
use crate::hir::ShadingKind;
use crate::item_tree::{DeclItem, FunctionItem, Item, ItemTree, ParamItem};
use crate::lower::ItemSpans;
use crate::queries::{ast_id_map, file_env, item_tree};
use crate::ty::{Base, Qual, Ty};

/// The item-level diagnostics of one file.
#[salsa::tracked(returns(ref))]
pub fn item_diagnostics(db: &dyn Db, file: SourceFile) -> Vec<FileDiagnostic> {
    let tree = item_tree(db, file);
    let map = ast_id_map(db, file);
    let env = file_env(db, file);
    let mut d = ItemDiags {
        db,
        file,
        out: Vec::new(),
    };
    let typedefs = Typedefs::of(tree);
    let mut seen_typedef: BTreeMap<&str, usize> = BTreeMap::new();
    let mut seen_var: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, item) in tree.items.iter().enumerate() {
        let spans = map.items.get(i);
        let node = spans.map_or(TextRange::default(), |s| s.node);
        let at = ItemAt {
            spans,
            ty: spans.and_then(|s| s.ty).unwrap_or(node),
            name: d.name_range(i),
        };
        match item {
            Item::Error => {}
            Item::Typedef(t) => typedef_rules(&mut d, env, &typedefs, &mut seen_typedef, i, t, &at),
            Item::Var(v) => constant_rules(&mut d, env, &typedefs, &mut seen_var, i, v, &at),
            Item::Function(f) => {
                if let Some(sig) = env.sigs.get(&(i as u32)) {
                    function_rules(&mut d, env, &typedefs, f, sig, &at);
                }
            }
        }
    }
    overload_rules(&mut d, file, tree, env);
    d.out
}

/// Where an item is: its spans, and the ranges of its type and its name.
struct ItemAt<'a> {
    spans: Option<&'a ItemSpans>,
    ty: TextRange,
    name: TextRange,
}

/// Where a parameter is: its name, its type and its default.
struct ParamAt {
    name: TextRange,
    ty: TextRange,
    default: Option<TextRange>,
}

/// The typedefs of a file by name: the index of the first declaration (what a
/// later typedef sees) and of the last (what a clashing name is shown).
struct Typedefs<'a> {
    first: BTreeMap<&'a str, usize>,
    last: BTreeMap<&'a str, usize>,
}

impl<'a> Typedefs<'a> {
    fn of(tree: &'a ItemTree) -> Typedefs<'a> {
        let last: BTreeMap<&str, usize> = tree
            .items
            .iter()
            .enumerate()
            .filter_map(|(i, it)| match it {
                Item::Typedef(t) => Some((t.name.as_str(), i)),
                _ => None,
            })
            .collect();
        let mut first: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, it) in tree.items.iter().enumerate() {
            if let Item::Typedef(t) = it {
                first.entry(t.name.as_str()).or_insert(i);
            }
        }
        Typedefs { first, last }
    }
}

/// A typedef: its type (seeing the typedefs declared before it), and a second
/// typedef of one name (E0104).
fn typedef_rules<'a>(
    d: &mut ItemDiags<'_>,
    env: &FileEnv,
    typedefs: &Typedefs<'_>,
    seen_typedef: &mut BTreeMap<&'a str, usize>,
    i: usize,
    t: &'a DeclItem,
    at: &ItemAt<'_>,
) {
    let file = d.file;
    // a typedef sees the typedefs declared before it
    let earlier = |n: &str| match typedefs.first.get(n) {
        Some(&j) if j < i => env.typedef(n),
        _ => None,
    };
    if let Err(e) = crate::env::lower_type(&t.ty, &t.name_dims, &earlier, &|n| env.const_value(n)) {
        d.ty_err(at.ty, &e);
    }
    if let Some(&first) = seen_typedef.get(t.name.as_str()) {
        let fr = d.name_range(first);
        d.err(
            "E0104",
            at.name,
            format!("the typedef `{}` is declared twice", t.name),
        )
        .label("declared again here")
        .with(file, fr, "first declared here")
        .help("remove one, or rename it");
    } else {
        seen_typedef.insert(&t.name, i);
    }
}

/// A top-level variable: a uniform constant (E0405) with a constant initializer
/// of its type's shape, a name of its own (E0102, E0103), a value its fixed
/// format holds (W0101).
fn constant_rules<'a>(
    d: &mut ItemDiags<'_>,
    env: &FileEnv,
    typedefs: &Typedefs<'_>,
    seen_var: &mut BTreeMap<&'a str, usize>,
    i: usize,
    v: &'a DeclItem,
    at: &ItemAt<'_>,
) {
    let file = d.file;
    let ty = env.lower(&v.ty, &v.name_dims);
    if let Err(e) = &ty {
        d.ty_err(at.ty, e);
    }
    if let Some(&ti) = typedefs.last.get(v.name.as_str()) {
        let tr = d.name_range(ti);
        d.err(
            "E0103",
            at.name,
            format!("the variable `{}` has the name of a typedef", v.name),
        )
        .label("named like a type")
        .with(file, tr, "the typedef")
        .help("rename the variable or the typedef");
    }
    if let Some(&first) = seen_var.get(v.name.as_str()) {
        let fr = d.name_range(first);
        d.err(
            "E0102",
            at.name,
            format!("`{}` is declared twice at the top level", v.name),
        )
        .label("declared again here")
        .with(file, fr, "first declared here")
        .help("rename one of them: top-level names are one scope");
    } else {
        seen_var.insert(&v.name, i);
    }
    let init_range = at.spans.and_then(|s| s.init).unwrap_or(at.name);
    if v.ty.qual != Some(Qual::Uniform) {
        d.err("E0405", at.name, format!("the top-level variable `{}` must be a `uniform` constant", v.name))
            .label("top-level variable")
            .help("the top level holds typedefs, functions, prototypes and uniform constants with constant initializers: write `uniform`, or move the variable into a function");
    }
    match &v.init {
        None => {
            d.err(
                "E0405",
                at.name,
                format!(
                    "the top-level constant `{}` needs a constant initializer",
                    v.name
                ),
            )
            .label("no initializer")
            .help("write `= value` with a compile-time constant");
        }
        Some(e) => match consteval::eval(e, &|n| env.const_value(n)) {
            Err(why) => {
                d.err(
                    "E0405",
                    init_range,
                    format!(
                        "the initializer of `{}` is not a compile-time constant: {why}",
                        v.name
                    ),
                )
                .label("not constant")
                .help("use literals, other top-level constants and built-in calls on them");
            }
            Ok(val) => {
                if let Ok(t) = &ty
                    && !t.is_error()
                {
                    if const_shape_ok(&val, t) {
                        warn_inexact(d, init_range, &val, t);
                    } else {
                        d.err("E0121", init_range, format!("mismatched types: `{}` is {t}, the initializer is {val}", v.name))
                                .label("wrong shape")
                                .help("the initializer has the shape of the declared type: an inline array `{…}` for an array");
                    }
                }
            }
        },
    }
}

/// A function's signature: its return type, its name, its parameters, and the
/// uniform-only rule of `extern` functions (E0206).
fn function_rules(
    d: &mut ItemDiags<'_>,
    env: &FileEnv,
    typedefs: &Typedefs<'_>,
    f: &FunctionItem,
    sig: &FnSig,
    at: &ItemAt<'_>,
) {
    let file = d.file;
    let kind = sig.kind;
    if let Err(e) = env.lower_auto(&f.ret, &[]) {
        d.ty_err(at.ty, &e);
    }
    if let Some(&ti) = typedefs.last.get(f.name.as_str()) {
        let tr = d.name_range(ti);
        d.err(
            "E0103",
            at.name,
            format!("the function `{}` has the name of a typedef", f.name),
        )
        .label("named like a type")
        .with(file, tr, "the typedef")
        .help("rename the function or the typedef");
    }
    for (pi, p) in f.params.iter().enumerate() {
        let (name, ty, default) = at
            .spans
            .and_then(|s| s.params.get(pi))
            .copied()
            .unwrap_or((None, None, None));
        let name = name.unwrap_or(at.name);
        let ty = ty.unwrap_or(name);
        param_rules(d, env, typedefs, f, kind, p, &ParamAt { name, ty, default });
    }
    // extern "C" functions are uniform only
    if f.extern_abi.is_some() {
        let varying_param = sig.params.iter().position(|p| p.qual == Qual::Varying);
        if sig.ret_qual == Qual::Varying || varying_param.is_some() {
            let r = match varying_param {
                Some(pi) => at
                    .spans
                    .and_then(|s| s.params.get(pi))
                    .and_then(|p| p.1)
                    .unwrap_or(at.name),
                None => at.ty,
            };
            d.err(
                "E0206",
                r,
                format!(
                    "the extern function `{}` takes and returns uniform values only",
                    f.name
                ),
            )
            .label("varying here")
            .help("C and C++ functions run on the host: remove `varying`, or drop `extern`");
        }
    }
}

/// One parameter: its type, its name, and the rules of rendering-context
/// parameters or of defaults.
fn param_rules(
    d: &mut ItemDiags<'_>,
    env: &FileEnv,
    typedefs: &Typedefs<'_>,
    f: &FunctionItem,
    kind: Option<ShadingKind>,
    p: &ParamItem,
    at: &ParamAt,
) {
    let file = d.file;
    let lowered = env.lower_auto(&p.ty, &p.name_dims);
    if let Err(e) = &lowered {
        d.ty_err(at.ty, e);
    }
    if let Some(&ti) = typedefs.last.get(p.name.as_str())
        && !f.has_body
    {
        let tr = d.name_range(ti);
        d.err(
            "E0103",
            at.name,
            format!("the parameter `{}` has the name of a typedef", p.name),
        )
        .label("named like a type")
        .with(file, tr, "the typedef")
        .help("rename the parameter or the typedef");
    }
    if let (Some(k), Some(rc)) = (kind, rc_param(&p.name)) {
        rc_param_rules(d, k, rc, p, &lowered, at);
        return;
    }
    default_rules(d, env, f, kind, p, &lowered, at);
}

/// A rendering-context parameter (`px_rc_*`): part of this kind's context, varying,
/// of the table's shape, without a default (E0406, E0407).
fn rc_param_rules(
    d: &mut ItemDiags<'_>,
    k: ShadingKind,
    rc: &RcParam,
    p: &ParamItem,
    lowered: &Result<Ty, TyError>,
    at: &ParamAt,
) {
    let allowed = match k {
        ShadingKind::Surface => rc.surface,
        ShadingKind::Light => rc.light,
        ShadingKind::Image => rc.image,
        _ => false,
    };
    if !allowed {
        let uses: Vec<&str> = [
            ("surface", rc.surface),
            ("light", rc.light),
            ("image", rc.image),
        ]
        .iter()
        .filter(|(_, b)| *b)
        .map(|(n, _)| *n)
        .collect();
        d.err(
            "E0407",
            at.name,
            format!(
                "`{}` is not part of {} {} function's rendering context",
                p.name,
                if k == ShadingKind::Image { "an" } else { "a" },
                k.as_str()
            ),
        )
        .label("not bound here")
        .help(format!(
            "`{}` exists in {} functions",
            p.name,
            uses.join(" and ")
        ));
    }
    if p.ty.qual == Some(Qual::Uniform) {
        d.err(
            "E0407",
            at.ty,
            format!("`{}` is varying: it cannot be declared uniform", p.name),
        )
        .label("written uniform")
        .help("write it without a qualifier (it is always varying)");
    }
    if let Ok(t) = &lowered
        && !t.is_error()
        && (t.dims.as_slice() != rc.dims || !matches!(t.base, Base::Float | Base::Fixed(_)))
    {
        let want = Ty::array(Base::Float, rc.dims.to_vec());
        d.err(
            "E0407",
            at.ty,
            format!(
                "`{}` has type {want} (or a fixed element type of that shape), not {t}",
                p.name
            ),
        )
        .label("wrong type")
        .help("declare it with the shape of the table in docs/language.md (R-SH-2)");
    }
    if p.default.is_some() {
        let dr = at.default.unwrap_or(at.name);
        d.err(
            "E0406",
            dr,
            format!("`{}` is bound by the pipeline and takes no default", p.name),
        )
        .label("default given")
        .help("remove the default: the pipeline binds rendering-context parameters");
    }
}

/// A parameter default: only in shading functions, a compile-time constant of
/// the parameter's shape, a value its fixed format holds (E0406, E0121, W0101).
fn default_rules(
    d: &mut ItemDiags<'_>,
    env: &FileEnv,
    f: &FunctionItem,
    kind: Option<ShadingKind>,
    p: &ParamItem,
    lowered: &Result<Ty, TyError>,
    at: &ParamAt,
) {
    let Some(def) = &p.default else { return };
    let dr = at.default.unwrap_or(at.name);
    if kind.is_none() {
        d.err(
            "E0406",
            dr,
            format!(
                "only shading functions take parameter defaults; `{}` is an ordinary function",
                f.name
            ),
        )
        .label("default given")
        .help("remove the default, and pass the value at every call");
        return;
    }
    match consteval::eval(def, &|n| env.const_value(n)) {
        Err(why) => {
            d.err("E0406", dr, format!("the default of `{}` is not a compile-time constant: {why}", p.name))
                .label("not constant")
                .help("use literals, top-level constants and built-in calls on them (radians(30), cos(0.5))");
        }
        Ok(val) => {
            if let Ok(t) = &lowered
                && !t.is_error()
                && const_shape_ok(&val, t)
            {
                warn_inexact(d, dr, &val, t);
            } else if let Ok(t) = &lowered
                && !t.is_error()
            {
                d.err(
                    "E0121",
                    dr,
                    format!(
                        "mismatched types: `{}` is {t}, the default is {val}",
                        p.name
                    ),
                )
                .label("wrong shape")
                .help("the default has the shape of the parameter: an inline array `{…}` for an array");
            }
        }
    }
}

struct ItemDiags<'a> {
    db: &'a dyn Db,
    file: SourceFile,
    out: Vec<FileDiagnostic>,
}

impl ItemDiags<'_> {
    fn push(
        &mut self,
        code: &str,
        sev: Severity,
        range: TextRange,
        message: String,
    ) -> &mut FileDiagnostic {
        self.out.push(FileDiagnostic {
            code: code.to_string(),
            severity: sev,
            message,
            file: self.file,
            range,
            label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
            fix: None,
        });
        let n = self.out.len() - 1;
        &mut self.out[n]
    }
    fn err(&mut self, code: &str, range: TextRange, message: String) -> &mut FileDiagnostic {
        self.push(code, Severity::Error, range, message)
    }
    fn ty_err(&mut self, range: TextRange, e: &TyError) {
        let d = self.err(e.code(), range, e.message());
        d.help = Some(e.help().to_string());
    }
    fn name_range(&self, index: usize) -> TextRange {
        ast_id_map(self.db, self.file)
            .items
            .get(index)
            .map_or(TextRange::default(), |s| s.name.unwrap_or(s.node))
    }
}

impl FileDiagnostic {
    fn label(&mut self, l: impl Into<String>) -> &mut Self {
        self.label = l.into();
        self
    }
    fn help(&mut self, h: impl Into<String>) -> &mut Self {
        self.help = Some(h.into());
        self
    }
    fn with(&mut self, file: SourceFile, r: TextRange, m: impl Into<String>) -> &mut Self {
        self.labels.push((file, r, m.into()));
        self
    }
}

/// The scalars of a constant that `fmt` cannot hold exactly, with the values
/// they become (rounded to nearest even, saturated).
fn inexact_in(v: &ConstVal, fmt: crate::ty::FixedFmt, out: &mut Vec<(f64, f64)>) {
    let x = match v {
        ConstVal::Array(items) => {
            items.iter().for_each(|i| inexact_in(i, fmt, out));
            return;
        }
        ConstVal::Exact(d) if d.fits_fixed(fmt) => return,
        ConstVal::Exact(d) => d.to_f64(),
        ConstVal::Float(b) => f64::from(f32::from_bits(*b)),
    };
    let stored = x * 2f64.powi(fmt.exp);
    let max = 2f64.powi(fmt.size as i32) - 1.0;
    let min = if fmt.signed {
        -(2f64.powi(fmt.size as i32))
    } else {
        0.0
    };
    if stored.fract() == 0.0 && stored >= min && stored <= max {
        return;
    }
    out.push((
        x,
        stored.round_ties_even().clamp(min, max) * 2f64.powi(-fmt.exp),
    ));
}

fn warn_inexact(d: &mut ItemDiags<'_>, range: TextRange, val: &ConstVal, ty: &Ty) {
    let Base::Fixed(fmt) = ty.base else { return };
    let mut bad = Vec::new();
    inexact_in(val, fmt, &mut bad);
    if let Some((x, became)) = bad.first() {
        d.push(
            "W0101",
            Severity::Warning,
            range,
            format!("{fmt} cannot hold {x} exactly"),
        )
        .label(format!("becomes {became}"))
        .help("pick a format with enough bits, or write the value the format holds");
    }
}

fn const_shape_ok(v: &ConstVal, ty: &Ty) -> bool {
    match (v, ty.dims.split_first()) {
        (ConstVal::Array(items), Some((&n, _))) => {
            items.len() == n as usize
                && ty
                    .element()
                    .is_some_and(|e| items.iter().all(|i| const_shape_ok(i, &e)))
        }
        (ConstVal::Array(_), None) => false,
        (_, Some(_)) => false,
        (_, None) => true,
    }
}

/// Overload sets within a file: return-type-only differences, prototypes that
/// disagree with their definitions, double definitions, overloaded shading
/// functions.
fn overload_rules(
    d: &mut ItemDiags<'_>,
    file: SourceFile,
    tree: &crate::item_tree::ItemTree,
    env: &crate::env::FileEnv,
) {
    let mut by_name: BTreeMap<&str, Vec<&FnSig>> = BTreeMap::new();
    for (i, it) in tree.items.iter().enumerate() {
        if let (Item::Function(f), Some(s)) = (it, env.sigs.get(&(i as u32))) {
            by_name.entry(f.name.as_str()).or_default().push(s);
        }
    }
    for (name, sigs) in by_name {
        if name.is_empty() {
            continue;
        }
        // shading functions: one per name
        if let Some(first) = sigs.iter().find(|s| s.kind.is_some()) {
            for other in sigs.iter().filter(|s| s.loc != first.loc) {
                let same_proto = other.kind == first.kind
                    && other.param_key() == first.param_key()
                    && (other.has_body != first.has_body);
                if same_proto {
                    continue;
                }
                let fr = d.name_range(first.loc.index as usize);
                let or = d.name_range(other.loc.index as usize);
                d.err(
                    "E0307",
                    or,
                    format!("the shading function `{name}` cannot be overloaded"),
                )
                .label("another function of that name")
                .with(file, fr, "the shading function")
                .help("scenes bind shading functions by name: give each function its own name");
            }
            continue;
        }
        // Overloads with the same parameters, in source order. Each declaration is
        // compared with one representative (the first definition, else the first
        // prototype), so n copies give n - 1 diagnostics, not one per pair.
        let mut groups: Vec<Vec<&FnSig>> = Vec::new();
        let mut group_of: HashMap<Vec<(Ty, Qual)>, usize> = HashMap::new();
        for s in sigs {
            let g = *group_of.entry(s.param_key()).or_insert_with(|| {
                groups.push(Vec::new());
                groups.len() - 1
            });
            groups[g].push(s);
        }
        for group in &groups {
            let Some(&rep) = group.iter().find(|s| s.has_body).or(group.first()) else {
                continue;
            };
            for &other in group.iter().filter(|s| s.loc != rep.loc) {
                // the diagnostic goes on the later of the two, the label on the earlier
                let (a, b) = if other.loc.index < rep.loc.index {
                    (other, rep)
                } else {
                    (rep, other)
                };
                let ar = d.name_range(a.loc.index as usize);
                let br = d.name_range(b.loc.index as usize);
                let same_ret = a.ret_ty == b.ret_ty && a.ret_qual == b.ret_qual;
                if a.has_body && b.has_body {
                    d.err(
                        "E0306",
                        br,
                        format!("`{name}` is defined twice with the same parameters"),
                    )
                    .label("defined again here")
                    .with(file, ar, "first defined here")
                    .help("remove one definition, or change its parameters");
                } else if !same_ret && (a.has_body || b.has_body) {
                    d.err(
                        "E0305",
                        br,
                        format!(
                            "the declarations of `{name}` disagree on the result: {} {} and {} {}",
                            a.ret_qual, a.ret_ty, b.ret_qual, b.ret_ty
                        ),
                    )
                    .label("this one")
                    .with(file, ar, "the other")
                    .help("a prototype must match its definition");
                } else if !same_ret {
                    d.err(
                        "E0304",
                        br,
                        format!(
                            "overloads of `{name}` differ only in their result ({} {} and {} {})",
                            a.ret_qual, a.ret_ty, b.ret_qual, b.ret_ty
                        ),
                    )
                    .label("this overload")
                    .with(file, ar, "the other")
                    .help("overloads are told apart by their parameters only");
                } else if a.extern_abi != b.extern_abi && (a.has_body || b.has_body) {
                    d.err(
                        "E0305",
                        br,
                        format!("the declarations of `{name}` disagree on `extern`"),
                    )
                    .label("this one")
                    .with(file, ar, "the other")
                    .help("a prototype must match its definition");
                }
            }
        }
    }
}
