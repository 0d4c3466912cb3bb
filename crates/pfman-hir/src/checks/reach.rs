//! Which errors matter to what a caller uses: the errors inside a set of
//! reached items (a shading function and what it calls) and inside the
//! typedefs and top-level constants those items name, and, apart, the errors
//! of everything else, grouped by the item they sit in, so that a renderer can
//! stop on the first kind and warn about the second.
//!
//! An error belongs to an item when its primary range lies within the item's
//! node (a syntax error inside a function's body belongs to that function; one
//! between items belongs to none). The dependencies are found by name: a
//! typedef or constant of the item's file whose name is an identifier of the
//! item's text, transitively (a typedef naming another). That can take in an
//! item a local shadows, never leave out one the item uses.

use std::collections::{HashMap, HashSet};

use pfman_syntax::{SyntaxKind, TextRange};

use super::{FileDiagnostic, checked};
use crate::db::{Db, Program, SourceFile};
use crate::item_tree::{Item, ItemLoc};
use crate::queries::{ast_id_map, item_tree};

/// The identifiers of item `index`'s text.
fn idents(db: &dyn Db, file: SourceFile, index: u32) -> HashSet<String> {
    let Some(spans) = ast_id_map(db, file).items.get(index as usize) else {
        return HashSet::new();
    };
    let r = spans.node;
    let text = file
        .text(db)
        .get(usize::from(r.start())..usize::from(r.end()))
        .unwrap_or("");
    let (tokens, _) = pfman_syntax::lexer::tokenize(text);
    let mut at = 0usize;
    let mut out = HashSet::new();
    for t in tokens {
        let len = usize::from(t.len);
        if t.kind == SyntaxKind::IDENT
            && let Some(s) = text.get(at..at + len)
        {
            out.insert(s.to_string());
        }
        at += len;
    }
    out
}

/// The typedefs and top-level variables of a file, by name: the indices of the
/// items that declare each name, in file order (a query, so that finding an
/// item's dependencies does not walk every item of its file).
#[salsa::tracked(returns(ref))]
fn declared_names(db: &dyn Db, file: SourceFile) -> HashMap<String, Vec<u32>> {
    let mut out: HashMap<String, Vec<u32>> = HashMap::new();
    for (i, item) in item_tree(db, file).items.iter().enumerate() {
        if let Item::Typedef(d) | Item::Var(d) = item {
            out.entry(d.name.clone()).or_default().push(i as u32);
        }
    }
    out
}

/// `roots` and the typedefs and top-level constants they depend on (see the
/// module's documentation).
pub fn with_dependencies(db: &dyn Db, roots: &[ItemLoc]) -> Vec<ItemLoc> {
    let mut out: Vec<ItemLoc> = Vec::new();
    let mut seen: HashSet<ItemLoc> = HashSet::new();
    let mut work: Vec<ItemLoc> = roots.to_vec();
    while let Some(loc) = work.pop() {
        if !seen.insert(loc) {
            continue;
        }
        out.push(loc);
        let declared = declared_names(db, loc.file);
        if declared.is_empty() {
            continue;
        }
        let names = idents(db, loc.file, loc.index);
        // the declarations the item names, in file order
        let mut found: Vec<u32> = names
            .iter()
            .filter_map(|n| declared.get(n))
            .flatten()
            .copied()
            .collect();
        found.sort_unstable();
        work.extend(found.into_iter().map(|index| ItemLoc {
            file: loc.file,
            index,
        }));
    }
    out
}

/// The node range of an item.
fn node(db: &dyn Db, loc: ItemLoc) -> Option<TextRange> {
    ast_id_map(db, loc.file)
        .items
        .get(loc.index as usize)
        .map(|s| s.node)
}

/// Whether `d`'s primary range lies within one of `ranges` (of its file).
fn within(d: &FileDiagnostic, ranges: &[(SourceFile, TextRange)]) -> bool {
    ranges
        .iter()
        .any(|(f, r)| *f == d.file && r.start() <= d.range.start() && d.range.end() <= r.end())
}

fn ranges_of(db: &dyn Db, items: &[ItemLoc]) -> Vec<(SourceFile, TextRange)> {
    items
        .iter()
        .filter_map(|&l| node(db, l).map(|r| (l.file, r)))
        .collect()
}

/// The errors of `program` ([`check`]) inside `items` or what they depend on
/// ([`with_dependencies`]), in the check's order.
pub fn reached_errors(db: &dyn Db, program: Program, items: &[ItemLoc]) -> Vec<FileDiagnostic> {
    let ranges = ranges_of(db, &with_dependencies(db, items));
    checked(db, program)
        .iter()
        .flat_map(|(_, ds)| ds)
        .filter(|d| d.severity == pfman_diag::Severity::Error && within(d, &ranges))
        .cloned()
        .collect()
}

/// Errors outside what was reached, by where they sit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unreached {
    pub file: SourceFile,
    /// The item they sit in and its name (`None`: between items, such as a
    /// syntax error the parser made no item of).
    pub item: Option<(u32, String)>,
    /// The errors, in the check's order.
    pub errors: Vec<FileDiagnostic>,
}

/// The errors of `program` outside `reached` and what it depends on, grouped
/// by the item they sit in (in file order, then position).
pub fn unreached_errors(db: &dyn Db, program: Program, reached: &[ItemLoc]) -> Vec<Unreached> {
    let ranges = ranges_of(db, &with_dependencies(db, reached));
    let mut out: Vec<Unreached> = Vec::new();
    for (file, ds) in checked(db, program).iter().cloned() {
        let spans = &ast_id_map(db, file).items;
        let tree = item_tree(db, file);
        for d in ds {
            if d.severity != pfman_diag::Severity::Error || within(&d, &ranges) {
                continue;
            }
            let item = spans
                .iter()
                .position(|s| s.node.start() <= d.range.start() && d.range.end() <= s.node.end())
                .and_then(|i| {
                    let name = tree.items.get(i).and_then(Item::name)?;
                    Some((i as u32, name.to_string()))
                });
            match out.iter_mut().find(|u| u.file == file && u.item == item) {
                Some(u) => u.errors.push(d),
                None => out.push(Unreached {
                    file,
                    item,
                    errors: vec![d],
                }),
            }
        }
    }
    out
}
