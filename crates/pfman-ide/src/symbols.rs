//! Document and workspace symbols, folding ranges and selection ranges.

use pfman_hir::item_tree::Item;
use pfman_hir::queries::{ast_id_map, fn_sig, item_tree};
use pfman_syntax::{SyntaxKind, SyntaxNode};

use crate::fixed::{signature_text, type_text};
use crate::{Db, Program, SourceFile, TextRange, TextSize, fn_ctx};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SymbolKind {
    Function,
    Shader,
    Typedef,
    Constant,
    Parameter,
    Local,
}

/// A symbol of a file; functions hold their parameters and locals.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Symbol {
    pub name: String,
    pub kind: SymbolKind,
    pub detail: String,
    pub file: SourceFile,
    pub full_range: TextRange,
    pub focus_range: TextRange,
    pub children: Vec<Symbol>,
}

/// The file's items, with each function's parameters and locals as children.
pub fn document_symbols(db: &dyn Db, file: SourceFile) -> Vec<Symbol> {
    let map = ast_id_map(db, file);
    let mut out = Vec::new();
    for (i, it) in item_tree(db, file).items.iter().enumerate() {
        let Some(spans) = map.items.get(i) else {
            continue;
        };
        let Some(name) = it.name().filter(|n| !n.is_empty()) else {
            continue;
        };
        let focus = spans.name.unwrap_or(spans.node);
        let index = i as u32;
        let (kind, detail, children) = match it {
            Item::Function(_) => {
                let sig = fn_sig(db, file, index);
                let kind = if sig.is_some_and(|s| s.kind.is_some()) {
                    SymbolKind::Shader
                } else {
                    SymbolKind::Function
                };
                let detail = sig.map(signature_text).unwrap_or_default();
                let mut kids = Vec::new();
                if let Some(f) = fn_ctx(db, file, index) {
                    for (l, local) in f.body.locals.iter().enumerate() {
                        let lid = pfman_hir::hir::LocalId(l as u32);
                        let Some(r) = f.local_name_range(lid) else {
                            continue;
                        };
                        let ty = f
                            .infer
                            .local_type(lid)
                            .map(|(t, q)| type_text(t, *q))
                            .unwrap_or_default();
                        kids.push(Symbol {
                            name: local.name.clone(),
                            kind: if local.param.is_some() {
                                SymbolKind::Parameter
                            } else {
                                SymbolKind::Local
                            },
                            detail: ty,
                            file,
                            full_range: r,
                            focus_range: r,
                            children: Vec::new(),
                        });
                    }
                }
                (kind, detail, kids)
            }
            Item::Typedef(_) => (SymbolKind::Typedef, "typedef".to_string(), Vec::new()),
            Item::Var(_) => (SymbolKind::Constant, "constant".to_string(), Vec::new()),
            Item::Error => continue,
        };
        out.push(Symbol {
            name: name.to_string(),
            kind,
            detail,
            file,
            full_range: spans.node,
            focus_range: focus,
            children,
        });
    }
    out
}

/// Top-level symbols of every file of the program that `query` matches
/// ([`fuzzy_score`]: its characters in order, case-insensitive, so `hf` finds
/// `half_float`), best matches first.
pub fn workspace_symbols(db: &dyn Db, program: Program, query: &str) -> Vec<Symbol> {
    let mut out: Vec<((u32, usize), Symbol)> = Vec::new();
    for f in program.files(db) {
        for mut s in document_symbols(db, *f) {
            if let Some(score) = fuzzy_score(query, &s.name) {
                s.children.clear();
                out.push((score, s));
            }
        }
    }
    // stable: equal scores keep the files' order
    out.sort_by_key(|(score, _)| *score);
    out.into_iter().map(|(_, s)| s).collect()
}

/// How well `query` matches `name` (lower is better), or `None` when it does
/// not: every character of the query must appear in the name in order,
/// ignoring case. A name containing the query whole ranks first, then matches
/// whose characters start words (`h`alf_`f`loat), then any other; within a
/// rank, shorter names first.
pub fn fuzzy_score(query: &str, name: &str) -> Option<(u32, usize)> {
    let q: Vec<char> = query.chars().flat_map(char::to_lowercase).collect();
    let n: Vec<char> = name.chars().flat_map(char::to_lowercase).collect();
    if q.is_empty() {
        return Some((0, n.len()));
    }
    if name.to_lowercase().contains(&query.to_lowercase()) {
        return Some((0, n.len()));
    }
    // the start of a word: the first character, or one after `_`
    let word_start = |i: usize| i == 0 || n.get(i - 1) == Some(&'_');
    // every query character at a word start, in order
    let mut at = 0;
    let on_words = q.iter().all(
        |c| match (at..n.len()).find(|&i| n[i] == *c && word_start(i)) {
            Some(i) => {
                at = i + 1;
                true
            }
            None => false,
        },
    );
    if on_words {
        return Some((1, n.len()));
    }
    // anywhere, in order
    let mut at = 0;
    for c in &q {
        at = (at..n.len()).find(|&i| n[i] == *c)? + 1;
    }
    Some((2, n.len()))
}

#[cfg(test)]
mod tests {
    use super::fuzzy_score;

    #[test]
    fn fuzzy_matching_ranks_words_first() {
        assert_eq!(fuzzy_score("hf", "half_float"), Some((1, 10)));
        assert_eq!(fuzzy_score("HF", "half_float"), Some((1, 10)));
        assert_eq!(fuzzy_score("float", "half_float"), Some((0, 10)));
        assert_eq!(fuzzy_score("alo", "half_float"), Some((2, 10)));
        assert_eq!(fuzzy_score("fh", "half_float"), None);
        // a word-start match that leads nowhere falls back to any match
        assert_eq!(fuzzy_score("axb", "zaxyb_a"), Some((2, 7)));
        assert_eq!(fuzzy_score("", "x"), Some((0, 1)));
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FoldKind {
    Region,
    Comment,
}

/// Folding: blocks and parameter lists over several lines, runs of comment lines.
pub fn folding_ranges(db: &dyn Db, file: SourceFile) -> Vec<(TextRange, FoldKind)> {
    let text = file.text(db);
    let multiline = |r: TextRange| {
        text.get(usize::from(r.start())..usize::from(r.end()))
            .is_some_and(|s| s.contains('\n'))
    };
    let root = pfman_hir::queries::parse(db, file).syntax();
    let mut out = Vec::new();
    for n in root.descendants() {
        if matches!(
            n.kind(),
            SyntaxKind::BLOCK | SyntaxKind::PARAM_LIST | SyntaxKind::INLINE_ARRAY
        ) && multiline(n.text_range())
        {
            out.push((n.text_range(), FoldKind::Region));
        }
    }
    // consecutive comment lines
    let mut run: Option<(TextRange, usize)> = None;
    for tok in root
        .descendants_with_tokens()
        .filter_map(|e| e.into_token())
    {
        match tok.kind() {
            SyntaxKind::COMMENT => {
                run = Some(match run {
                    Some((r, n)) => (r.cover(tok.text_range()), n + 1),
                    None => (tok.text_range(), 1),
                });
            }
            SyntaxKind::WHITESPACE if tok.text().matches('\n').count() <= 1 => {}
            _ => {
                if let Some((r, n)) = run.take()
                    && (n > 1 || multiline(r))
                {
                    out.push((r, FoldKind::Comment));
                }
            }
        }
    }
    if let Some((r, n)) = run
        && (n > 1 || multiline(r))
    {
        out.push((r, FoldKind::Comment));
    }
    out.sort_by_key(|(r, _)| (r.start(), r.end()));
    out
}

/// Selection ranges: for each offset, the ranges of the token and its ancestors,
/// innermost first.
pub fn selection_ranges(
    db: &dyn Db,
    file: SourceFile,
    offsets: &[TextSize],
) -> Vec<Vec<TextRange>> {
    let root: SyntaxNode = pfman_hir::queries::parse(db, file).syntax();
    offsets
        .iter()
        .map(|&o| {
            let mut out: Vec<TextRange> = Vec::new();
            if o > root.text_range().end() {
                return out;
            }
            let Some(tok) = root.token_at_offset(o).right_biased() else {
                return vec![root.text_range()];
            };
            if tok.kind() != SyntaxKind::WHITESPACE {
                out.push(tok.text_range());
            }
            for n in tok.parent_ancestors() {
                let r = n.text_range();
                if out.last() != Some(&r) {
                    out.push(r);
                }
            }
            out
        })
        .collect()
}
