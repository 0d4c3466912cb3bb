//! Call hierarchy, per overload: an overload is its own item (a call resolves to
//! one overload, so `gain(varying float, …)` and `gain(float, …)` have callers
//! of their own), one item for a function's definition and its prototypes.
//!
//! - [`prepare`]: the overload named at the cursor (its declaration, or a call).
//! - [`incoming`]: the functions whose bodies call it, with the calls' ranges.
//! - [`outgoing`]: the user and prelude functions its body calls (built-ins
//!   whose rules live in code have no declaration to show).

use pfman_hir::env::Callee;
use pfman_hir::item_tree::ItemLoc;
use pfman_hir::queries::fn_sig;

use crate::fixed::signature_text;
use crate::{
    Db, Definition, Program, SourceFile, TextRange, TextSize, all_fns, classify, fn_ctx, has_body,
    item_target, program_files, same_function,
};

/// One overload, as the hierarchy shows it: where it is declared (the
/// definition when there is one) and its signature.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CallItem {
    pub name: String,
    pub detail: String,
    /// A shading function (`surface`, `light`, …) rather than a plain function.
    pub is_shader: bool,
    pub file: SourceFile,
    pub full_range: TextRange,
    pub focus_range: TextRange,
}

/// A caller or callee with the ranges of the calls (in the caller's file).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Call {
    pub item: CallItem,
    /// The callee names of the calls, in the caller's file.
    pub file: SourceFile,
    pub ranges: Vec<TextRange>,
}

/// The declaration that stands for an overload: its definition, else its first
/// declaration.
fn representative(db: &dyn Db, program: Program, loc: ItemLoc) -> ItemLoc {
    let all = same_function(db, program, loc);
    all.iter()
        .copied()
        .find(|l| has_body(db, *l))
        .or_else(|| all.first().copied())
        .unwrap_or(loc)
}

fn item(db: &dyn Db, loc: ItemLoc) -> Option<CallItem> {
    let sig = fn_sig(db, loc.file, loc.index)?;
    let t = item_target(db, loc)?;
    Some(CallItem {
        name: sig.name.clone(),
        detail: signature_text(sig),
        is_shader: sig.kind.is_some(),
        file: loc.file,
        full_range: t.full_range,
        focus_range: t.focus_range,
    })
}

/// The overload at `offset`: a function's name where it is declared or called.
pub fn prepare(
    db: &dyn Db,
    program: Program,
    file: SourceFile,
    offset: TextSize,
) -> Option<CallItem> {
    let (_, Definition::Function(loc)) = classify(db, file, offset)? else {
        return None;
    };
    item(db, representative(db, program, loc))
}

/// The overload an item stands for (the function named at its focus range).
fn overload_of(db: &dyn Db, program: Program, it: &CallItem) -> Option<ItemLoc> {
    let (_, Definition::Function(loc)) = classify(db, it.file, it.focus_range.start())? else {
        return None;
    };
    Some(representative(db, program, loc))
}

/// Groups calls by the overload they belong to, in first-seen order.
fn group(
    out: &mut Vec<(ItemLoc, SourceFile, Vec<TextRange>)>,
    key: ItemLoc,
    file: SourceFile,
    r: TextRange,
) {
    match out.iter_mut().find(|(k, f, _)| *k == key && *f == file) {
        Some((_, _, rs)) => rs.push(r),
        None => out.push((key, file, vec![r])),
    }
}

fn calls(db: &dyn Db, grouped: Vec<(ItemLoc, SourceFile, Vec<TextRange>)>) -> Vec<Call> {
    grouped
        .into_iter()
        .filter_map(|(loc, file, mut ranges)| {
            ranges.sort_by_key(|r| r.start());
            Some(Call {
                item: item(db, loc)?,
                file,
                ranges,
            })
        })
        .collect()
}

/// The functions of the program whose bodies call the overload `it`.
pub fn incoming(db: &dyn Db, program: Program, it: &CallItem) -> Vec<Call> {
    let Some(target) = overload_of(db, program, it) else {
        return Vec::new();
    };
    let decls = same_function(db, program, target);
    let mut grouped = Vec::new();
    for f in program_files(db, program, it.file) {
        for ctx in all_fns(db, f) {
            let caller = ItemLoc {
                file: f,
                index: ctx.index,
            };
            for (e, call) in &ctx.infer.calls {
                if let Callee::Fn(loc) = call.callee
                    && decls.contains(&loc)
                    && let Some(r) = ctx.callee_range(*e)
                {
                    group(&mut grouped, caller, f, r);
                }
            }
        }
    }
    calls(db, grouped)
}

/// The functions the body of the overload `it` calls.
pub fn outgoing(db: &dyn Db, program: Program, it: &CallItem) -> Vec<Call> {
    let Some(target) = overload_of(db, program, it) else {
        return Vec::new();
    };
    let Some(ctx) = fn_ctx(db, target.file, target.index) else {
        return Vec::new();
    };
    let mut grouped = Vec::new();
    let mut found: Vec<_> = ctx.infer.calls.iter().collect();
    found.sort_by_key(|(e, _)| ctx.expr_range(**e).map(|r| r.start()));
    for (e, call) in found {
        if let Callee::Fn(loc) = call.callee
            && let Some(r) = ctx.callee_range(*e)
        {
            group(
                &mut grouped,
                representative(db, program, loc),
                target.file,
                r,
            );
        }
    }
    calls(db, grouped)
}
