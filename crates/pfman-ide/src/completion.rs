//! Completion: the names in scope at the cursor (locals and parameters declared
//! before it in an enclosing block, constants, functions with their overloads,
//! typedef names), keywords, snippets for the shading statements, and the
//! `px_rc_*` parameters in a shader's parameter list.

use std::collections::HashMap;

use pfman_hir::env::{Callee, RC_PARAMS};
use pfman_hir::hir::{LocalId, ShadingKind, Stmt, StmtId};
use pfman_hir::item_tree::Item;
use pfman_hir::queries::{ast_id_map, file_env, fn_sig, item_tree};
use pfman_syntax::SyntaxKind;

use crate::fixed::{candidate_text, type_text};
use crate::{Db, FnCtx, KEYWORDS, Program, SourceFile, TextRange, TextSize, fn_at};

/// The kind of a completion item.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CompletionKind {
    Local,
    Parameter,
    Constant,
    Function,
    Typedef,
    Keyword,
    Snippet,
}

/// One completion item. Accepting it replaces [`CompletionItem::range`] (the
/// identifier typed before the cursor) with the snippet, for clients that take
/// snippets, or else the plain text; with neither, the label.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CompletionItem {
    pub label: String,
    pub kind: CompletionKind,
    pub detail: String,
    /// The text to insert for clients that take snippets (`${1:name}`, `$0`).
    pub snippet: Option<String>,
    /// The text to insert for clients that do not: one line, no placeholders
    /// (`None`: the label).
    pub plain: Option<String>,
    pub documentation: Option<String>,
    /// What accepting the item replaces: the identifier before the cursor.
    pub range: TextRange,
}

impl CompletionItem {
    pub(crate) fn new(
        label: impl Into<String>,
        kind: CompletionKind,
        detail: impl Into<String>,
    ) -> Self {
        CompletionItem {
            label: label.into(),
            kind,
            detail: detail.into(),
            snippet: None,
            plain: None,
            documentation: None,
            range: TextRange::default(),
        }
    }

    /// What a client inserts: `(text, is_snippet)`, the snippet when the client
    /// takes them and the item has one, else the plain text, else the label.
    pub fn insert(&self, snippets: bool) -> (String, bool) {
        match (&self.snippet, &self.plain) {
            (Some(s), _) if snippets => (s.clone(), true),
            (_, Some(p)) => (p.clone(), false),
            _ => (self.label.clone(), false),
        }
    }
}

/// The parent of every statement of a body.
fn parents(f: &FnCtx<'_>) -> HashMap<StmtId, StmtId> {
    let mut out = HashMap::new();
    for (i, s) in f.body.stmts.iter().enumerate() {
        let p = StmtId(i as u32);
        let mut kids: Vec<StmtId> = Vec::new();
        match s {
            Stmt::Block(list) => kids.extend(list),
            Stmt::If { then, els, .. } => {
                kids.push(*then);
                kids.extend(els);
            }
            Stmt::While { body, .. } | Stmt::DoUntil { body, .. } | Stmt::Light { body, .. } => {
                kids.push(*body)
            }
            Stmt::For { init, body, .. } => {
                kids.extend(init);
                kids.push(*body);
            }
            _ => {}
        }
        for k in kids {
            out.insert(k, p);
        }
    }
    out
}

/// The parameters and locals visible at `offset` (absolute) in function `f`.
pub(crate) fn visible_locals(f: &FnCtx<'_>, offset: TextSize) -> Vec<LocalId> {
    let rel = offset - f.start;
    let parent = parents(f);
    let mut decl_of: HashMap<LocalId, StmtId> = HashMap::new();
    for (i, s) in f.body.stmts.iter().enumerate() {
        if let Stmt::Decl(list) = s {
            for (l, _) in list {
                decl_of.insert(*l, StmtId(i as u32));
            }
        }
    }
    let mut out = Vec::new();
    let mut seen: HashMap<&str, ()> = HashMap::new();
    // innermost declarations first, so a shadowing local wins
    let mut ids: Vec<LocalId> = (0..f.body.locals.len() as u32).map(LocalId).collect();
    ids.reverse();
    for l in ids {
        let Some(local) = f.body.local(l) else {
            continue;
        };
        let visible = if local.param.is_some() {
            true
        } else {
            let declared = f
                .map
                .local_names
                .get(l.index())
                .is_some_and(|r| r.end() <= rel);
            let scope = decl_of
                .get(&l)
                .map(|d| parent.get(d).copied().unwrap_or(*d))
                .and_then(|s| f.map.stmts.get(s.index()));
            declared && scope.is_some_and(|r| r.contains_inclusive(rel))
        };
        if visible && !local.name.is_empty() && seen.insert(&local.name, ()).is_none() {
            out.push(l);
        }
    }
    out
}

fn snippets() -> Vec<CompletionItem> {
    let s = |label: &str, body: &str, plain: &str, doc: &str| CompletionItem {
        snippet: Some(body.to_string()),
        plain: Some(plain.to_string()),
        documentation: Some(doc.to_string()),
        ..CompletionItem::new(label, CompletionKind::Snippet, "shading statement")
    };
    vec![
        s(
            "illuminance",
            "illuminance (${1:px_rc_p}) {\n\t$0\n}",
            "illuminance (px_rc_p) { }",
            "Runs its body once per light reaching the surface point.",
        ),
        s(
            "illuminate",
            "illuminate (${1:from}) {\n\t$0\n}",
            "illuminate (from) { }",
            "A point light at a position (add an axis and an angle for a spot light).",
        ),
        s(
            "solar",
            "solar (${1:axis}, ${2:angle}) {\n\t$0\n}",
            "solar (axis, angle) { }",
            "A directional light (with no arguments: an ambient light).",
        ),
    ]
}

/// A snippet placeholder's text: `$` and `}` and `\\` escaped.
fn placeholder(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        if matches!(c, '$' | '}' | '\\') {
            out.push('\\');
        }
        out.push(c);
    }
    out
}

/// The call snippet of a function: `gain(${1:x}, ${2:k})$0` for one overload of a
/// user function (its parameters the pipeline does not bind), `name($0)` when
/// there are several or for a built-in.
fn call_snippet(db: &dyn Db, name: &str, cands: &[pfman_hir::env::Candidate]) -> String {
    if let [one] = cands
        && let Callee::Fn(loc) = one.callee
        && let Some(sig) = fn_sig(db, loc.file, loc.index)
    {
        let params: Vec<String> = sig
            .params
            .iter()
            .filter(|p| !p.is_rc && !p.has_default)
            .enumerate()
            .map(|(i, p)| format!("${{{}:{}}}", i + 1, placeholder(&p.name)))
            .collect();
        return format!("{name}({})$0", params.join(", "));
    }
    format!("{name}($0)")
}

/// Whether `offset` is inside a comment or a string (nothing is completed there).
fn in_comment_or_string(db: &dyn Db, file: SourceFile, offset: TextSize) -> bool {
    let root = pfman_hir::queries::parse(db, file).syntax();
    if offset > root.text_range().end() {
        return false;
    }
    root.token_at_offset(offset).any(|t| {
        let r = t.text_range();
        match t.kind() {
            // a line comment runs to the end of its line: its end is still in it
            SyntaxKind::COMMENT if t.text().starts_with("//") => {
                r.start() < offset && offset <= r.end()
            }
            SyntaxKind::COMMENT => r.start() < offset && offset < r.end(),
            // an unterminated string runs to the end of its line
            SyntaxKind::STRING => {
                r.start() < offset
                    && (offset < r.end() || t.text().len() < 2 || !t.text().ends_with('"'))
            }
            _ => false,
        }
    })
}

/// Whether `offset` is inside the parameter list of function item `index`.
fn in_param_list(db: &dyn Db, file: SourceFile, offset: TextSize) -> bool {
    let root = pfman_hir::queries::parse(db, file).syntax();
    if offset > root.text_range().end() {
        return false;
    }
    let tok = root.token_at_offset(offset).left_biased();
    tok.is_some_and(|t| {
        t.parent_ancestors()
            .take_while(|n| n.kind() != SyntaxKind::BLOCK)
            .any(|n| n.kind() == SyntaxKind::PARAM_LIST)
    })
}

/// The completions at `offset`, filtered by the identifier prefix before it.
pub fn completions(
    db: &dyn Db,
    _program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Vec<CompletionItem> {
    let text = file.text(db);
    let end = usize::from(offset).min(text.len());
    let before = text.get(..end).unwrap_or("");
    let prefix: String = before
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect::<String>()
        .chars()
        .rev()
        .collect();
    let mut out = Vec::new();
    if in_comment_or_string(db, file, offset) {
        return out;
    }
    // the prefix is ASCII and ends `before`
    let start = before.len() - prefix.len();
    let typed = TextRange::new(
        TextSize::try_from(start).unwrap_or_default(),
        TextSize::try_from(before.len()).unwrap_or_default(),
    );
    // in a parameter list, whether the type is already written (`float px_`)
    let typed_type = before[..start]
        .trim_end()
        .rsplit(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .next()
        .is_some_and(|w| w == "float");
    let func = fn_at(db, file, offset);
    let in_body = func.as_ref().is_some_and(|f| {
        let rel = offset - f.start;
        f.body
            .root
            .and_then(|r| f.map.stmts.get(r.index()))
            .is_some_and(|r| r.contains(rel))
    });
    if let Some(f) = &func {
        if in_body {
            for l in visible_locals(f, offset) {
                let Some(local) = f.body.local(l) else {
                    continue;
                };
                let Some((ty, q)) = f.infer.local_type(l) else {
                    continue;
                };
                let kind = if local.param.is_some() {
                    CompletionKind::Parameter
                } else {
                    CompletionKind::Local
                };
                out.push(CompletionItem::new(&local.name, kind, type_text(ty, *q)));
            }
            out.extend(snippets());
        }
        // px_rc_* in a shader's parameter list
        let kind = fn_sig(db, file, f.index).and_then(|s| s.kind);
        if let Some(k) = kind
            && in_param_list(db, file, offset)
        {
            for rc in RC_PARAMS {
                let allowed = match k {
                    ShadingKind::Surface => rc.surface,
                    ShadingKind::Light => rc.light,
                    _ => rc.surface || rc.light,
                };
                let declared = f.body.locals.iter().any(|l| l.name == rc.name);
                if allowed && !declared {
                    let dims: String = rc.dims.iter().map(|d| format!("[{d}]")).collect();
                    let decl = format!("float {}{dims}", rc.name);
                    // the typed name is replaced; the type is added unless written
                    let text = if typed_type {
                        format!("{}{dims}", rc.name)
                    } else {
                        decl.clone()
                    };
                    out.push(CompletionItem {
                        plain: Some(text),
                        documentation: Some(
                            "A rendering-context parameter: the pipeline binds it, callers do not pass it."
                                .into(),
                        ),
                        ..CompletionItem::new(rc.name, CompletionKind::Parameter, decl)
                    });
                }
            }
        }
    }
    let env = file_env(db, file);
    if in_body {
        for (name, c) in &env.consts {
            out.push(CompletionItem::new(
                name,
                CompletionKind::Constant,
                type_text(&c.ty, pfman_hir::ty::Qual::Uniform),
            ));
        }
        for (name, cands) in &env.functions {
            // filtered here too: building an item costs more than the test
            if !name.starts_with(&prefix) {
                continue;
            }
            let labels: Vec<String> = cands.iter().map(|c| candidate_text(db, c)).collect();
            let detail = match labels.as_slice() {
                [one] => one.clone(),
                many => format!("{} overloads", many.len()),
            };
            let doc = cands
                .iter()
                .zip(&labels)
                .map(|(c, label)| {
                    let d = match c.callee {
                        Callee::Intrinsic(i) => i.doc().to_string(),
                        Callee::Fn(loc) => fn_sig(db, loc.file, loc.index)
                            .map(|s| s.doc.clone())
                            .unwrap_or_default(),
                    };
                    if d.is_empty() {
                        format!("`{label}`")
                    } else {
                        format!("`{label}` — {d}")
                    }
                })
                .collect::<Vec<_>>()
                .join("\n\n");
            out.push(CompletionItem {
                documentation: Some(doc),
                snippet: Some(call_snippet(db, name, cands)),
                ..CompletionItem::new(name, CompletionKind::Function, detail)
            });
        }
    }
    for (i, it) in item_tree(db, file).items.iter().enumerate() {
        if let Item::Typedef(d) = it
            && !d.name.is_empty()
            && ast_id_map(db, file).items.get(i).is_some()
        {
            let detail = match env.typedef(&d.name) {
                Some(Ok(t)) => type_text(&t, d.ty.qual.unwrap_or(pfman_hir::ty::Qual::Uniform)),
                _ => "typedef".to_string(),
            };
            out.push(CompletionItem::new(
                &d.name,
                CompletionKind::Typedef,
                detail,
            ));
        }
    }
    for k in KEYWORDS {
        out.push(CompletionItem::new(*k, CompletionKind::Keyword, "keyword"));
    }
    out.retain(|c| c.label.starts_with(&prefix));
    let mut seen = std::collections::HashSet::new();
    out.retain(|c| seen.insert((c.label.clone(), c.kind)));
    for c in &mut out {
        c.range = typed;
    }
    out
}
