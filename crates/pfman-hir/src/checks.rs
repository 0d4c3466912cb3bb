//! Diagnostics with positions: per function (from inference and the source map),
//! per file (item-level rules), per program (rules across functions and files:
//! prototypes against definitions, recursion, the one light pass), and
//! [`check`], which gathers them all.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use pfman_diag::{Diagnostic, FileId, Severity, Span};
use pfman_syntax::{TextRange, TextSize};

use crate::consteval::{self, ConstVal};
use crate::db::{Db, Program, SourceFile};
use crate::diag::{Anchor, BodyDiag, LabelAt};
use crate::env::{FnSig, TyError, rc_param};
use crate::hir::ShadingKind;
use crate::item_tree::{Item, ItemLoc};
use crate::lower::BodySourceMap;
use crate::queries::{
    ast_id_map, body, body_source_map, defined_functions, file_env, infer, item_tree, parse,
};
use crate::ty::{Base, Qual, Ty};

/// A diagnostic with byte ranges, ready for [`pfman_diag`].
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FileDiagnostic {
    pub code: String,
    pub severity: Severity,
    pub message: String,
    pub file: SourceFile,
    pub range: TextRange,
    pub label: String,
    pub labels: Vec<(SourceFile, TextRange, String)>,
    pub notes: Vec<String>,
    pub help: Option<String>,
    /// A fix a code action can apply: replace `range` of `file` with the text.
    pub fix: Option<(TextRange, String)>,
}

impl FileDiagnostic {
    /// Converts to a [`pfman_diag::Diagnostic`]; `file_id` names the files the caller
    /// registered in its [`pfman_diag::Files`] (labels in other files, such as the
    /// prelude, become notes).
    pub fn to_diagnostic(
        &self,
        db: &dyn Db,
        file_id: &dyn Fn(SourceFile) -> Option<FileId>,
    ) -> Diagnostic {
        let mut d = Diagnostic::new(self.severity, self.code.clone(), self.message.clone());
        if let Some(id) = file_id(self.file) {
            d = d.at_with(
                Span::new(
                    id,
                    usize::from(self.range.start())..usize::from(self.range.end()),
                ),
                self.label.clone(),
            );
        }
        for (f, r, msg) in &self.labels {
            match file_id(*f) {
                Some(id) => {
                    d = d.with_label(
                        Span::new(id, usize::from(r.start())..usize::from(r.end())),
                        msg.clone(),
                    );
                }
                None => {
                    d = d.with_note(format!(
                        "{} ({}): {msg}",
                        f.path(db),
                        usize::from(r.start())
                    ));
                }
            }
        }
        for n in &self.notes {
            d = d.with_note(n.clone());
        }
        if let Some(h) = &self.help {
            d = d.with_help(h.clone());
        }
        d
    }
}

fn shift(r: TextRange, by: TextSize) -> TextRange {
    r + by
}

/// Start of item `index` in its file.
fn item_offset(db: &dyn Db, file: SourceFile, index: u32) -> TextSize {
    ast_id_map(db, file)
        .items
        .get(index as usize)
        .map_or(TextSize::from(0), |s| s.node.start())
}

fn item_name_range(db: &dyn Db, loc: ItemLoc) -> TextRange {
    ast_id_map(db, loc.file)
        .items
        .get(loc.index as usize)
        .map_or(TextRange::default(), |s| s.name.unwrap_or(s.node))
}

/// Converts a body diagnostic of function `index` in `file`.
fn convert(
    db: &dyn Db,
    file: SourceFile,
    index: u32,
    map: &BodySourceMap,
    d: &BodyDiag,
) -> FileDiagnostic {
    let off = item_offset(db, file, index);
    let at = |a: Anchor| shift(map.anchor(a), off);
    FileDiagnostic {
        code: d.code.to_string(),
        severity: d.severity,
        message: d.message.clone(),
        file,
        range: at(d.at),
        label: d.label.clone(),
        labels: d
            .labels
            .iter()
            .map(|(l, m)| match l {
                LabelAt::Here(a) => (file, at(*a), m.clone()),
                LabelAt::Item(loc) => (loc.file, item_name_range(db, *loc), m.clone()),
            })
            .collect(),
        notes: d.notes.clone(),
        help: d.help.clone(),
        fix: d.fix.as_ref().map(|(a, t)| (at(*a), t.clone())),
    }
}

/// The diagnostics of one function body (lowering and inference).
#[salsa::tracked(returns(ref))]
pub fn fn_diagnostics(db: &dyn Db, file: SourceFile, index: u32) -> Vec<FileDiagnostic> {
    let map = body_source_map(db, file, index);
    let b = body(db, file, index);
    let inf = infer(db, file, index);
    b.lower_diags
        .iter()
        .chain(inf.diagnostics.iter())
        .map(|d| convert(db, file, index, map, d))
        .collect()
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
    let typedef_names: BTreeMap<&str, usize> = tree
        .items
        .iter()
        .enumerate()
        .filter_map(|(i, it)| match it {
            Item::Typedef(t) => Some((t.name.as_str(), i)),
            _ => None,
        })
        .collect();
    let mut typedef_first: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, it) in tree.items.iter().enumerate() {
        if let Item::Typedef(t) = it {
            typedef_first.entry(t.name.as_str()).or_insert(i);
        }
    }
    let mut seen_typedef: BTreeMap<&str, usize> = BTreeMap::new();
    let mut seen_var: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, item) in tree.items.iter().enumerate() {
        let spans = map.items.get(i);
        let node = spans.map_or(TextRange::default(), |s| s.node);
        let ty_range = spans.and_then(|s| s.ty).unwrap_or(node);
        let name_range = d.name_range(i);
        match item {
            Item::Error => {}
            Item::Typedef(t) => {
                // a typedef sees the typedefs declared before it
                let earlier = |n: &str| match typedef_first.get(n) {
                    Some(&j) if j < i => env.typedef(n),
                    _ => None,
                };
                if let Err(e) =
                    crate::env::lower_type(&t.ty, &t.name_dims, &earlier, &|n| env.const_value(n))
                {
                    d.ty_err(ty_range, &e);
                }
                if let Some(&first) = seen_typedef.get(t.name.as_str()) {
                    let fr = d.name_range(first);
                    d.err(
                        "E0104",
                        name_range,
                        format!("the typedef `{}` is declared twice", t.name),
                    )
                    .label("declared again here")
                    .with(file, fr, "first declared here")
                    .help("remove one, or rename it");
                } else {
                    seen_typedef.insert(&t.name, i);
                }
            }
            Item::Var(v) => {
                let ty = env.lower(&v.ty, &v.name_dims);
                if let Err(e) = &ty {
                    d.ty_err(ty_range, e);
                }
                if let Some(&ti) = typedef_names.get(v.name.as_str()) {
                    let tr = d.name_range(ti);
                    d.err(
                        "E0103",
                        name_range,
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
                        name_range,
                        format!("`{}` is declared twice at the top level", v.name),
                    )
                    .label("declared again here")
                    .with(file, fr, "first declared here")
                    .help("rename one of them: top-level names are one scope");
                } else {
                    seen_var.insert(&v.name, i);
                }
                let init_range = spans.and_then(|s| s.init).unwrap_or(name_range);
                if v.ty.qual != Some(Qual::Uniform) {
                    d.err("E0405", name_range, format!("the top-level variable `{}` must be a `uniform` constant", v.name))
                        .label("top-level variable")
                        .help("the top level holds typedefs, functions, prototypes and uniform constants with constant initializers: write `uniform`, or move the variable into a function");
                }
                match &v.init {
                    None => {
                        d.err(
                            "E0405",
                            name_range,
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
                            d.err("E0405", init_range, format!("the initializer of `{}` is not a compile-time constant: {why}", v.name))
                                .label("not constant")
                                .help("use literals, other top-level constants and built-in calls on them");
                        }
                        Ok(val) => {
                            if let Ok(t) = &ty
                                && !t.is_error()
                            {
                                if const_shape_ok(&val, t) {
                                    warn_inexact(&mut d, init_range, &val, t);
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
            Item::Function(f) => {
                let Some(sig) = env.sigs.get(&(i as u32)) else {
                    continue;
                };
                let kind = sig.kind;
                if let Err(e) = env.lower(&f.ret, &[]) {
                    d.ty_err(ty_range, &e);
                }
                if let Some(&ti) = typedef_names.get(f.name.as_str()) {
                    let tr = d.name_range(ti);
                    d.err(
                        "E0103",
                        name_range,
                        format!("the function `{}` has the name of a typedef", f.name),
                    )
                    .label("named like a type")
                    .with(file, tr, "the typedef")
                    .help("rename the function or the typedef");
                }
                for (pi, p) in f.params.iter().enumerate() {
                    let (pname, pty, pdef) = spans
                        .and_then(|s| s.params.get(pi))
                        .copied()
                        .unwrap_or((None, None, None));
                    let pname = pname.unwrap_or(name_range);
                    let pty = pty.unwrap_or(pname);
                    let lowered = env.lower(&p.ty, &p.name_dims);
                    if let Err(e) = &lowered {
                        d.ty_err(pty, e);
                    }
                    if let Some(&ti) = typedef_names.get(p.name.as_str())
                        && !f.has_body
                    {
                        let tr = d.name_range(ti);
                        d.err(
                            "E0103",
                            pname,
                            format!("the parameter `{}` has the name of a typedef", p.name),
                        )
                        .label("named like a type")
                        .with(file, tr, "the typedef")
                        .help("rename the parameter or the typedef");
                    }
                    // rendering-context parameters
                    if let (Some(k), Some(rc)) = (kind, rc_param(&p.name)) {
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
                                pname,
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
                                pty,
                                format!("`{}` is varying: it cannot be declared uniform", p.name),
                            )
                            .label("written uniform")
                            .help("write it without a qualifier (it is always varying)");
                        }
                        if let Ok(t) = &lowered
                            && !t.is_error()
                            && (t.dims.as_slice() != rc.dims
                                || !matches!(t.base, Base::Float | Base::Fixed(_)))
                        {
                            let want = Ty::array(Base::Float, rc.dims.to_vec());
                            d.err("E0407", pty, format!("`{}` has type {want} (or a fixed element type of that shape), not {t}", p.name))
                                .label("wrong type")
                                .help("declare it with the shape of the table in docs/language.md (R-SH-2)");
                        }
                        if p.default.is_some() {
                            let dr = pdef.unwrap_or(pname);
                            d.err(
                                "E0406",
                                dr,
                                format!(
                                    "`{}` is bound by the pipeline and takes no default",
                                    p.name
                                ),
                            )
                            .label("default given")
                            .help("remove the default: the pipeline binds rendering-context parameters");
                        }
                        continue;
                    }
                    if let Some(def) = &p.default {
                        let dr = pdef.unwrap_or(pname);
                        if kind.is_none() {
                            d.err("E0406", dr, format!("only shading functions take parameter defaults; `{}` is an ordinary function", f.name))
                                .label("default given")
                                .help("remove the default, and pass the value at every call");
                            continue;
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
                                    warn_inexact(&mut d, dr, &val, t);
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
                }
                // extern "C" functions are uniform only
                if f.extern_abi.is_some() {
                    let varying_param = sig.params.iter().position(|p| p.qual == Qual::Varying);
                    if sig.ret_qual == Qual::Varying || varying_param.is_some() {
                        let r = match varying_param {
                            Some(pi) => spans
                                .and_then(|s| s.params.get(pi))
                                .and_then(|p| p.1)
                                .unwrap_or(name_range),
                            None => ty_range,
                        };
                        d.err("E0206", r, format!("the extern function `{}` takes and returns uniform values only", f.name))
                            .label("varying here")
                            .help("C and C++ functions run on the host: remove `varying`, or drop `extern`");
                    }
                }
            }
        }
    }
    overload_rules(&mut d, file, tree, env);
    d.out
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
        for (a_i, a) in sigs.iter().enumerate() {
            for b in sigs.iter().skip(a_i + 1) {
                if a.param_key() != b.param_key() {
                    continue;
                }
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

/// Whole-program rules: prototypes against definitions in other files, recursion,
/// the one light pass. Reads inference results; never re-runs them after an edit
/// that leaves them equal.
#[salsa::tracked(returns(ref))]
pub fn program_diagnostics(db: &dyn Db, program: Program) -> Vec<FileDiagnostic> {
    let files = program.files(db).clone();
    let mut out = Vec::new();
    // every definition by (name, parameters)
    type Key = (String, Vec<(Ty, Qual)>);
    let mut defs: HashMap<Key, Vec<FnSig>> = HashMap::new();
    let mut protos: Vec<FnSig> = Vec::new();
    for &f in &files {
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
    let mk = |file: SourceFile, range: TextRange, code: &str, msg: String| FileDiagnostic {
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
    };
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
            let mut d = mk(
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
            let mut d = mk(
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
    for p in &protos {
        if let Some(list) = defs.get(&(p.name.clone(), p.param_key()))
            && let Some(def) = list.iter().find(|d| d.loc.file != p.loc.file)
            && (def.ret_ty != p.ret_ty || def.ret_qual != p.ret_qual || def.kind != p.kind)
        {
            let mut d = mk(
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
                let mut d = mk(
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
                let mut d = mk(p.loc.file, at, "E0310", message);
                d.label = "declared extern here".into();
                d.help = Some(help);
                out.push(d);
            }
        }
    }
    // the call graph over definitions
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
    for &f in &files {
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
            let mut d = mk(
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
    let scc = tarjan(&edges);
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
                let mut d = mk(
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
                let mut d = mk(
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
    // the one light pass: at most one illuminance reachable from a surface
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
            let mut d = mk(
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

/// A file's syntax errors as [`FileDiagnostic`]s.
fn syntax_diagnostics(db: &dyn Db, file: SourceFile) -> Vec<FileDiagnostic> {
    parse(db, file)
        .errors()
        .iter()
        .map(|e| FileDiagnostic {
            code: e.code.to_string(),
            severity: Severity::Error,
            message: e.message.clone(),
            file,
            range: e.range,
            label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: e.help.clone(),
            fix: None,
        })
        .collect()
}

/// The semantic diagnostics of one file alone (items and bodies; not the
/// whole-program rules).
pub fn file_diagnostics(db: &dyn Db, file: SourceFile) -> Vec<FileDiagnostic> {
    let mut out = item_diagnostics(db, file).clone();
    for i in defined_functions(db, file) {
        out.extend(fn_diagnostics(db, file, i).iter().cloned());
    }
    out
}

/// Checks a program: syntax and semantic diagnostics of every file, sorted by
/// location within each file, files in the program's order.
pub fn check(db: &dyn Db, program: Program) -> Vec<(SourceFile, Vec<FileDiagnostic>)> {
    let files = program.files(db).clone();
    let prog = program_diagnostics(db, program);
    files
        .iter()
        .map(|&f| {
            db.unwind_if_revision_cancelled();
            let mut ds = syntax_diagnostics(db, f);
            ds.extend(file_diagnostics(db, f));
            ds.extend(prog.iter().filter(|d| d.file == f).cloned());
            ds.sort_by(|a, b| {
                (a.range.start(), a.range.end(), &a.code).cmp(&(
                    b.range.start(),
                    b.range.end(),
                    &b.code,
                ))
            });
            ds.dedup();
            (f, ds)
        })
        .collect()
}

/// Checks the files of `files` named by `ids` as one program, in a fresh
/// database, and returns [`pfman_diag::Diagnostic`]s (syntax and semantic) in
/// those files' ids. The one-call form for the command line.
pub fn diagnose_files(files: &pfman_diag::Files, ids: &[FileId]) -> Vec<Diagnostic> {
    diagnose_files_with(files, ids, |_, _| Vec::new())
}

/// [`diagnose_files`], plus what `more` finds in the same database and program
/// after the semantic checks (the command line adds the code generator's
/// pixel-memory check this way, without building a second database).
pub fn diagnose_files_with(
    files: &pfman_diag::Files,
    ids: &[FileId],
    more: impl FnOnce(&crate::db::Database, Program) -> Vec<FileDiagnostic>,
) -> Vec<Diagnostic> {
    let db = crate::db::Database::new();
    let sources: Vec<(SourceFile, FileId)> = ids
        .iter()
        .map(|&id| {
            let path = files.name(id).unwrap_or_default().to_string();
            let text = files.text(id).unwrap_or_default().to_string();
            (SourceFile::new(&db, path, text), id)
        })
        .collect();
    let program = Program::new(&db, sources.iter().map(|(s, _)| *s).collect());
    let lookup = |f: SourceFile| sources.iter().find(|(s, _)| *s == f).map(|(_, id)| *id);
    let mut found: Vec<FileDiagnostic> = check(&db, program)
        .into_iter()
        .flat_map(|(_, ds)| ds)
        .collect();
    found.extend(more(&db, program));
    found
        .into_iter()
        .map(|d| d.to_diagnostic(&db, &lookup))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnose_files_maps_spans_to_the_callers_ids() {
        let mut files = pfman_diag::Files::new();
        let a = files.add("a.pf", "float f(float x) {\n    return x + y;\n}\n");
        let b = files.add("b.pf", "float g(float x) {\n    return x;\n}\n");
        let ds = diagnose_files(&files, &[a, b]);
        assert_eq!(ds.len(), 1, "{ds:?}");
        let d = &ds[0];
        assert_eq!(d.code, "E0101");
        let span = d.primary.clone().map(|s| (s.file, s.range));
        // `y` is at byte 34 of a.pf
        assert_eq!(span, Some((a, 34..35)));
        assert!(d.help.is_some());
    }
}
