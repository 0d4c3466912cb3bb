//! Navigation: definition (the chosen overload), declaration (the prototype),
//! references, document highlight and rename.

use pfman_hir::env::Callee;
use pfman_hir::hir::{Expr, ExprId};
use pfman_hir::item_tree::{Item, ItemLoc};
use pfman_hir::queries::{ast_id_map, file_env, item_tree};
use pfman_syntax::SyntaxKind;

use crate::{
    Db, Definition, NavTarget, Program, SourceFile, TextRange, TextSize, all_fns, classify, fn_ctx,
    has_body, is_identifier, item_target, program_files, same_function,
};

fn local_target(
    db: &dyn Db,
    file: SourceFile,
    item: u32,
    l: pfman_hir::hir::LocalId,
) -> Option<NavTarget> {
    let f = fn_ctx(db, file, item)?;
    let name = f.local_name_range(l)?;
    let ty = f.map.local_types.get(l.index()).map(|r| f.abs(*r));
    Some(NavTarget {
        file,
        full_range: ty.map_or(name, |t| t.cover(name)),
        focus_range: name,
    })
}

/// Goto definition: a local's declaration, the body of the overload a call chose
/// (in whichever file of the program defines it), a constant or typedef.
pub fn goto_definition(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Vec<NavTarget> {
    let Some((_, def)) = classify(db, file, offset) else {
        return Vec::new();
    };
    match def {
        Definition::Local { file, item, local } => {
            local_target(db, file, item, local).into_iter().collect()
        }
        Definition::Function(loc) => {
            let all = same_function(db, program, loc);
            let defs: Vec<ItemLoc> = all.iter().copied().filter(|l| has_body(db, *l)).collect();
            let chosen = if defs.is_empty() { all } else { defs };
            chosen
                .into_iter()
                .filter_map(|l| item_target(db, l))
                .collect()
        }
        Definition::Const(loc) | Definition::Typedef(loc) => {
            item_target(db, loc).into_iter().collect()
        }
        Definition::Intrinsic(_) => Vec::new(),
        Definition::UnresolvedCall { name } => candidates_of(db, file, &name),
    }
}

/// The user-declared candidates of an overload set (for calls that did not resolve).
fn candidates_of(db: &dyn Db, file: SourceFile, name: &str) -> Vec<NavTarget> {
    let Some(cands) = file_env(db, file).functions.get(name) else {
        return Vec::new();
    };
    cands
        .iter()
        .filter_map(|c| match c.callee {
            Callee::Fn(loc) => item_target(db, loc),
            Callee::Intrinsic(_) => None,
        })
        .collect()
}

/// Goto declaration: the prototypes of the function (any file of the program);
/// where there is none, the definition.
pub fn goto_declaration(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Vec<NavTarget> {
    if let Some((_, Definition::Function(loc))) = classify(db, file, offset) {
        let all = same_function(db, program, loc);
        let protos: Vec<ItemLoc> = all.iter().copied().filter(|l| !has_body(db, *l)).collect();
        let chosen = if protos.is_empty() { all } else { protos };
        return chosen
            .into_iter()
            .filter_map(|l| item_target(db, l))
            .collect();
    }
    goto_definition(db, program, file, offset)
}

/// A reference: where, and whether it is a declaration.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reference {
    pub file: SourceFile,
    pub range: TextRange,
    pub is_declaration: bool,
}

fn references_of(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    def: &Definition,
) -> Vec<Reference> {
    let mut out = Vec::new();
    match def {
        Definition::Local { file, item, local } => {
            let Some(f) = fn_ctx(db, *file, *item) else {
                return out;
            };
            if let Some(r) = f.local_name_range(*local) {
                out.push(Reference {
                    file: *file,
                    range: r,
                    is_declaration: true,
                });
            }
            for (i, e) in f.body.exprs.iter().enumerate() {
                let id = ExprId(i as u32);
                let r = match e {
                    Expr::Local(l) if l == local => f.expr_range(id),
                    Expr::Call {
                        shadowed_by: Some(l),
                        ..
                    } if l == local => f.callee_range(id),
                    _ => None,
                };
                if let Some(r) = r {
                    out.push(Reference {
                        file: *file,
                        range: r,
                        is_declaration: false,
                    });
                }
            }
        }
        Definition::Function(loc) => {
            let decls = same_function(db, program, *loc);
            for d in &decls {
                if let Some(t) = item_target(db, *d) {
                    out.push(Reference {
                        file: d.file,
                        range: t.focus_range,
                        is_declaration: true,
                    });
                }
            }
            for f in program_files(db, program, file) {
                for ctx in all_fns(db, f) {
                    for (e, call) in &ctx.infer.calls {
                        if let Callee::Fn(target) = call.callee
                            && decls.contains(&target)
                            && let Some(r) = ctx.callee_range(*e)
                        {
                            out.push(Reference {
                                file: f,
                                range: r,
                                is_declaration: false,
                            });
                        }
                    }
                }
            }
        }
        Definition::Intrinsic(i) => {
            for f in program_files(db, program, file) {
                for ctx in all_fns(db, f) {
                    for (e, call) in &ctx.infer.calls {
                        if call.callee == Callee::Intrinsic(*i)
                            && let Some(r) = ctx.callee_range(*e)
                        {
                            out.push(Reference {
                                file: f,
                                range: r,
                                is_declaration: false,
                            });
                        }
                    }
                }
            }
        }
        Definition::Const(loc) => {
            let Some(Item::Var(d)) = item_tree(db, loc.file).items.get(loc.index as usize) else {
                return out;
            };
            if let Some(t) = item_target(db, *loc) {
                out.push(Reference {
                    file: loc.file,
                    range: t.focus_range,
                    is_declaration: true,
                });
            }
            for ctx in all_fns(db, loc.file) {
                for (i, e) in ctx.body.exprs.iter().enumerate() {
                    if matches!(e, Expr::Global(n) if *n == d.name)
                        && let Some(r) = ctx.expr_range(ExprId(i as u32))
                    {
                        out.push(Reference {
                            file: loc.file,
                            range: r,
                            is_declaration: false,
                        });
                    }
                }
            }
        }
        Definition::Typedef(loc) => {
            let Some(Item::Typedef(d)) = item_tree(db, loc.file).items.get(loc.index as usize)
            else {
                return out;
            };
            if let Some(t) = item_target(db, *loc) {
                out.push(Reference {
                    file: loc.file,
                    range: t.focus_range,
                    is_declaration: true,
                });
            }
            let root = pfman_hir::queries::parse(db, loc.file).syntax();
            for tok in root
                .descendants_with_tokens()
                .filter_map(|e| e.into_token())
            {
                if tok.kind() == SyntaxKind::IDENT
                    && tok.text() == d.name
                    && tok
                        .parent()
                        .is_some_and(|p| p.kind() == SyntaxKind::NAME_REF)
                {
                    out.push(Reference {
                        file: loc.file,
                        range: tok.text_range(),
                        is_declaration: false,
                    });
                }
            }
        }
        Definition::UnresolvedCall { .. } => {}
    }
    out.sort_by_key(|r| (r.file.path(db).clone(), r.range.start()));
    out.dedup();
    out
}

/// Find references (with or without the declarations).
pub fn references(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
    include_declaration: bool,
) -> Vec<Reference> {
    let Some((_, def)) = classify(db, file, offset) else {
        return Vec::new();
    };
    references_of(db, program, file, &def)
        .into_iter()
        .filter(|r| include_declaration || !r.is_declaration)
        .collect()
}

/// Document highlight: the references in this file.
pub fn highlight(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Vec<Reference> {
    references(db, program, file, offset, true)
        .into_iter()
        .filter(|r| r.file == file)
        .collect()
}

/// One text edit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TextEdit {
    pub file: SourceFile,
    pub range: TextRange,
    pub new_text: String,
}

/// Why a rename was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RenameError(pub String);

/// The range of the name rename would change at `offset`, if it can be renamed.
pub fn prepare_rename(
    db: &dyn Db,
    file: SourceFile,
    offset: TextSize,
) -> Result<TextRange, RenameError> {
    match classify(db, file, offset) {
        Some((_, Definition::Intrinsic(_))) => {
            Err(RenameError("built-ins cannot be renamed".into()))
        }
        Some((_, Definition::Function(loc))) if Some(loc.file) == db.prelude() => {
            Err(RenameError("built-ins cannot be renamed".into()))
        }
        Some((_, Definition::Const(loc))) if Some(loc.file) == db.prelude() => {
            Err(RenameError("built-ins cannot be renamed".into()))
        }
        Some((_, Definition::UnresolvedCall { .. })) => Err(RenameError(
            "this call does not resolve to one function: fix it first".into(),
        )),
        Some((r, _)) => Ok(r),
        None => Err(RenameError("nothing to rename here".into())),
    }
}

/// Rename: every reference, in every file of the program (nothing to do when
/// the new name is the current one). Refused when the new name is not an identifier, or would clash with (or be captured by) another name:
/// a typedef, a constant, a function, or another parameter or local of the
/// function.
pub fn rename(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
    new_name: &str,
) -> Result<Vec<TextEdit>, RenameError> {
    prepare_rename(db, file, offset)?;
    let Some((range, def)) = classify(db, file, offset) else {
        return Err(RenameError("nothing to rename here".into()));
    };
    // renaming to the name it already has changes nothing (and clashes with nothing)
    let current = file
        .text(db)
        .get(usize::from(range.start())..usize::from(range.end()));
    if current == Some(new_name) {
        return Ok(Vec::new());
    }
    if !is_identifier(new_name) {
        return Err(RenameError(format!(
            "`{new_name}` is not an identifier (or is a keyword)"
        )));
    }
    if new_name.starts_with("px_rc_") {
        return Err(RenameError(
            "names starting with `px_rc_` are rendering-context parameters".into(),
        ));
    }
    let refs = references_of(db, program, file, &def);
    // clashes with names visible in the files the rename touches
    let mut files: Vec<SourceFile> = refs.iter().map(|r| r.file).collect();
    files.dedup();
    for f in &files {
        for it in &item_tree(db, *f).items {
            let (clash, what) = match it {
                Item::Typedef(d) => (d.name == new_name, "a typedef"),
                Item::Var(d) => (d.name == new_name, "a constant"),
                Item::Function(func) => (func.name == new_name, "a function"),
                Item::Error => (false, ""),
            };
            if clash {
                return Err(RenameError(format!(
                    "`{new_name}` is already {what} in {}",
                    f.path(db)
                )));
            }
        }
        if file_env(db, *f).functions.contains_key(new_name) {
            return Err(RenameError(format!(
                "`{new_name}` is already a built-in function"
            )));
        }
        if file_env(db, *f).consts.contains_key(new_name) {
            return Err(RenameError(format!("`{new_name}` is already a constant")));
        }
    }
    let check_locals = |f: &crate::FnCtx<'_>| -> Result<(), RenameError> {
        if f.body.locals.iter().any(|l| l.name == new_name) {
            return Err(RenameError(format!(
                "`{new_name}` is already a parameter or local of this function"
            )));
        }
        Ok(())
    };
    match &def {
        Definition::Local { file, item, .. } => {
            if let Some(f) = fn_ctx(db, *file, *item) {
                check_locals(&f)?;
            }
        }
        _ => {
            // a parameter or local of that name would capture the renamed name
            for f in &files {
                for ctx in all_fns(db, *f) {
                    let touched = refs.iter().any(|r| {
                        r.file == *f
                            && ast_id_map(db, *f)
                                .items
                                .get(ctx.index as usize)
                                .is_some_and(|s| s.node.contains_range(r.range))
                    });
                    if touched {
                        check_locals(&ctx)?;
                    }
                }
            }
        }
    }
    Ok(refs
        .into_iter()
        .map(|r| TextEdit {
            file: r.file,
            range: r.range,
            new_text: new_name.to_string(),
        })
        .collect())
}

/// When the name at `offset` is a shading function's: its name and the files
/// that declare it (scenes name shaders: a rename changes them too, see
/// [`crate::scene::rename_in_scenes`]).
pub fn shader_at(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Option<(String, Vec<SourceFile>)> {
    let (_, Definition::Function(loc)) = classify(db, file, offset)? else {
        return None;
    };
    let sig = pfman_hir::queries::fn_sig(db, loc.file, loc.index)?;
    sig.kind?;
    let files = same_function(db, program, loc)
        .into_iter()
        .map(|l| l.file)
        .collect();
    Some((sig.name.clone(), files))
}

/// Goto type definition: the typedef a name's written type names (a
/// parameter's or local's, a constant's, a function's result), or, on a
/// typedef's name, that typedef. Nothing for a type written out (`float`).
pub fn goto_type_definition(db: &dyn Db, file: SourceFile, offset: TextSize) -> Vec<NavTarget> {
    let Some((_, def)) = classify(db, file, offset) else {
        return Vec::new();
    };
    let named = |loc_file: SourceFile, ty: &pfman_hir::hir::TypeRef| match &ty.base {
        pfman_hir::hir::BaseRef::Named(n) => crate::typedef_named(db, loc_file, n),
        _ => None,
    };
    let loc = match def {
        Definition::Local { file, item, local } => fn_ctx(db, file, item)
            .and_then(|f| f.body.local(local).and_then(|l| named(file, &l.ty))),
        Definition::Typedef(loc) => Some(loc),
        Definition::Const(loc) | Definition::Function(loc) => {
            match item_tree(db, loc.file).items.get(loc.index as usize) {
                Some(Item::Var(d)) => named(loc.file, &d.ty),
                Some(Item::Function(f)) => named(loc.file, &f.ret),
                _ => None,
            }
        }
        Definition::Intrinsic(_) | Definition::UnresolvedCall { .. } => None,
    };
    loc.and_then(|l| item_target(db, l)).into_iter().collect()
}
