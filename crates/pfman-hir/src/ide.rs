//! Position-based questions the editor asks (pfman-ide builds its features on
//! these): what is at an offset, where it is defined, and what hover shows —
//! including the prelude's functions and the intrinsics.

use pfman_syntax::{TextRange, TextSize};

use crate::db::{Db, SourceFile};
use crate::env::Callee;
use crate::hir::{Expr, ExprId, LocalId};
use crate::intrinsics::Intrinsic;
use crate::item_tree::{Item, ItemLoc};
use crate::queries::{ast_id_map, body, body_source_map, file_env, infer, item_tree};

/// What a name refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Definition {
    /// A parameter or local of function item `item`.
    Local {
        file: SourceFile,
        item: u32,
        local: LocalId,
    },
    /// A function, prototype, typedef or top-level constant (possibly in the prelude).
    Item(ItemLoc),
    Intrinsic(Intrinsic),
}

/// The item of `file` whose text contains `offset`.
pub fn item_at(db: &dyn Db, file: SourceFile, offset: TextSize) -> Option<u32> {
    ast_id_map(db, file)
        .items
        .iter()
        .position(|s| s.node.contains_inclusive(offset))
        .map(|i| i as u32)
}

/// The innermost expression of a function body at `offset`, with its range.
pub fn expr_at(
    db: &dyn Db,
    file: SourceFile,
    offset: TextSize,
) -> Option<(u32, ExprId, TextRange)> {
    let item = item_at(db, file, offset)?;
    let start = ast_id_map(db, file).items.get(item as usize)?.node.start();
    let map = body_source_map(db, file, item);
    let e = map.expr_at(offset.checked_sub(start)?)?;
    let r = map.exprs.get(e.index())? + start;
    Some((item, e, r))
}

/// What the name at `offset` refers to, and the range of the name there.
pub fn definition_at(
    db: &dyn Db,
    file: SourceFile,
    offset: TextSize,
) -> Option<(Definition, TextRange)> {
    let item = item_at(db, file, offset)?;
    let start = ast_id_map(db, file).items.get(item as usize)?.node.start();
    let map = body_source_map(db, file, item);
    // a declaration's own name
    if let Some(rel) = offset.checked_sub(start)
        && let Some(i) = map
            .local_names
            .iter()
            .position(|r| r.contains_inclusive(rel))
    {
        let r = map.local_names.get(i)? + start;
        return Some((
            Definition::Local {
                file,
                item,
                local: LocalId(i as u32),
            },
            r,
        ));
    }
    let (item, e, range) = expr_at(db, file, offset)?;
    let b = body(db, file, item);
    let def = match b.expr(e) {
        Expr::Local(l) => Definition::Local {
            file,
            item,
            local: *l,
        },
        Expr::Global(name) => Definition::Item(file_env(db, file).consts.get(name)?.loc),
        Expr::Call { .. } => match infer(db, file, item).calls.get(&e)?.callee {
            Callee::Fn(loc) => Definition::Item(loc),
            Callee::Intrinsic(i) => Definition::Intrinsic(i),
        },
        _ => return None,
    };
    Some((def, range))
}

/// Where a definition is: its file and the range of its name (`None` for
/// intrinsics, which live in code).
pub fn definition_range(db: &dyn Db, def: Definition) -> Option<(SourceFile, TextRange)> {
    match def {
        Definition::Local { file, item, local } => {
            let start = ast_id_map(db, file).items.get(item as usize)?.node.start();
            let r = body_source_map(db, file, item)
                .local_names
                .get(local.index())?
                + start;
            Some((file, r))
        }
        Definition::Item(loc) => {
            let s = ast_id_map(db, loc.file).items.get(loc.index as usize)?;
            Some((loc.file, s.name.unwrap_or(s.node)))
        }
        Definition::Intrinsic(_) => None,
    }
}

/// Hover text for the name or expression at `offset`: a signature or type, what
/// was inferred, and the doc comment.
pub fn hover_at(db: &dyn Db, file: SourceFile, offset: TextSize) -> Option<(String, TextRange)> {
    if let Some((def, range)) = definition_at(db, file, offset) {
        let text = match def {
            Definition::Local { file, item, local } => {
                let b = body(db, file, item);
                let inf = infer(db, file, item);
                let l = b.local(local)?;
                let (t, q) = inf.local_type(local)?;
                let how = if inf
                    .local_inferred
                    .get(local.index())
                    .copied()
                    .unwrap_or(false)
                {
                    " (qualifier inferred)"
                } else {
                    ""
                };
                let what = if l.param.is_some() {
                    "parameter"
                } else {
                    "local"
                };
                format!("{what} `{q} {t} {}`{how}", l.name)
            }
            Definition::Item(loc) => {
                let tree = item_tree(db, loc.file);
                match tree.items.get(loc.index as usize)? {
                    Item::Function(f) => {
                        let env = file_env(db, loc.file);
                        let sig = env
                            .sigs
                            .get(&loc.index)
                            .map(|s| s.display())
                            .unwrap_or_else(|| f.name.clone());
                        if f.doc.is_empty() {
                            sig
                        } else {
                            format!("{sig}\n\n{}", f.doc)
                        }
                    }
                    Item::Var(v) => {
                        let env = file_env(db, file);
                        let c = env.consts.get(&v.name)?;
                        let value = c
                            .value
                            .as_ref()
                            .map(|v| format!(" = {v}"))
                            .unwrap_or_default();
                        let head = format!("uniform {} {}{value}", c.ty, v.name);
                        if v.doc.is_empty() {
                            head
                        } else {
                            format!("{head}\n\n{}", v.doc)
                        }
                    }
                    Item::Typedef(t) => format!("typedef {}", t.name),
                    Item::Error => return None,
                }
            }
            Definition::Intrinsic(i) => format!("{}\n\n{}", i.signature_text(), i.doc()),
        };
        return Some((text, range));
    }
    let (item, e, range) = expr_at(db, file, offset)?;
    let inf = infer(db, file, item);
    let (t, q) = inf.expr_type(e)?.clone();
    match inf.op_info(e) {
        Some(op) => Some((format!("{q} {t}\n\n{}", op.describe()), range)),
        None => Some((format!("{q} {t}"), range)),
    }
}

/// What the linear-algebra operator at `offset` computes (`contraction over 3 →
/// float[3]`, `inverse of float[4][4]`, `cross product → float[3]`, the wedge
/// product, xor), with the range of its expression: the innermost expression
/// there that is such an operator (a `*`, `/`, `^` or `^=`).
pub fn operator_at(db: &dyn Db, file: SourceFile, offset: TextSize) -> Option<(String, TextRange)> {
    let (item, e, range) = expr_at(db, file, offset)?;
    let op = infer(db, file, item).op_info(e)?;
    Some((op.describe(), range))
}

/// The names visible at `offset`, innermost first: parameters and locals declared
/// before it in enclosing scopes (a hidden outer name is left out), then the
/// file's top-level constants (and the prelude's), then every function a call
/// there can reach. For completion.
pub fn visible_names(
    db: &dyn Db,
    file: SourceFile,
    offset: TextSize,
) -> Vec<(String, Option<Definition>)> {
    let mut out: Vec<(String, Option<Definition>)> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    if let Some(item) = item_at(db, file, offset)
        && let Some(spans) = ast_id_map(db, file).items.get(item as usize)
    {
        let start = spans.node.start();
        let map = body_source_map(db, file, item);
        let b = body(db, file, item);
        if let Some(rel) = offset.checked_sub(start) {
            let mut locals: Vec<(usize, TextRange)> = map
                .local_scopes
                .iter()
                .enumerate()
                .filter(|(i, scope)| {
                    scope.contains_inclusive(rel)
                        && map.local_names.get(*i).is_some_and(|n| n.end() <= rel)
                })
                .map(|(i, scope)| (i, *scope))
                .collect();
            // innermost (latest) declarations first
            locals.sort_by_key(|(i, _)| std::cmp::Reverse(*i));
            for (i, _) in locals {
                if let Some(l) = b.locals.get(i)
                    && seen.insert(l.name.clone())
                {
                    out.push((
                        l.name.clone(),
                        Some(Definition::Local {
                            file,
                            item,
                            local: LocalId(i as u32),
                        }),
                    ));
                }
            }
        }
    }
    let env = file_env(db, file);
    for (name, c) in &env.consts {
        if seen.insert(name.clone()) {
            out.push((name.clone(), Some(Definition::Item(c.loc))));
        }
    }
    for (name, cands) in &env.functions {
        if seen.insert(name.clone()) {
            let def = cands.first().map(|c| match c.callee {
                Callee::Fn(loc) => Definition::Item(loc),
                Callee::Intrinsic(i) => Definition::Intrinsic(i),
            });
            out.push((name.clone(), def));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::db::Database;

    fn at(text: &str, needle: &str) -> TextSize {
        TextSize::from(text.find(needle).unwrap_or(0) as u32)
    }

    #[test]
    fn names_in_scope() {
        let text = "uniform float K = 2;\nfloat f(float a) {\n    float b = a;\n    {\n        float a = b;\n        b = a; // here\n    }\n    return b; // after\n}\n";
        let db = Database::new();
        let file = SourceFile::new(&db, "t.pf".into(), text.into());
        let names = |needle: &str| -> Vec<String> {
            visible_names(&db, file, at(text, needle))
                .into_iter()
                .map(|(n, _)| n)
                .collect()
        };
        let here = names("// here");
        assert_eq!(&here[..2], ["a", "b"]);
        // the inner `a` hides the parameter: it is listed once, and it is the local
        let inner = visible_names(&db, file, at(text, "// here"));
        assert!(
            matches!(
                inner[0].1,
                Some(Definition::Local {
                    local: LocalId(2),
                    ..
                })
            ),
            "{inner:?}"
        );
        assert!(here.contains(&"K".to_string()) && here.contains(&"PI".to_string()));
        assert!(here.contains(&"sin".to_string()) && here.contains(&"diffuse".to_string()));
        let after = names("// after");
        assert_eq!(&after[..2], ["b", "a"]);
        assert!(matches!(
            visible_names(&db, file, at(text, "// after"))[1].1,
            Some(Definition::Local {
                local: LocalId(0),
                ..
            })
        ));
    }

    #[test]
    fn hover_and_goto() {
        let text = "uniform float K = 2;\nvarying float f(varying float v) {\n    float y = v * K;\n    return sin(y) + max(y, 1);\n}\n";
        let db = Database::new();
        let file = SourceFile::new(&db, "t.pf".into(), text.into());
        // a local: its inferred qualifier
        let (h, _) = hover_at(&db, file, at(text, "y = v")).unwrap_or_default();
        assert_eq!(h, "local `varying float y` (qualifier inferred)");
        // goto on a use of `y` lands on its declaration
        let use_y = at(text, "y) +");
        let (def, _) = definition_at(&db, file, use_y).expect("definition");
        let (f, r) = definition_range(&db, def).expect("range");
        assert_eq!(f, file);
        assert_eq!(&text[usize::from(r.start())..usize::from(r.end())], "y");
        assert_eq!(r.start(), at(text, "y = v"));
        // a prelude function: the chosen overload and its doc, defined in the prelude
        let (h, _) = hover_at(&db, file, at(text, "sin")).expect("hover");
        assert!(h.starts_with("varying float sin(varying float x)"), "{h}");
        assert!(h.contains("sine"), "{h}");
        let (def, _) = definition_at(&db, file, at(text, "sin")).expect("definition");
        let (pf, _) = definition_range(&db, def).expect("range");
        assert_eq!(Some(pf), db.prelude());
        // a constant
        let (h, _) = hover_at(&db, file, at(text, "K;")).expect("hover");
        assert_eq!(h, "uniform float K = 2");
        // max(varying float, literal): the float overload, not an intrinsic
        let (h, _) = hover_at(&db, file, at(text, "max")).expect("hover");
        assert!(h.starts_with("varying float max("), "{h}");
    }
}
