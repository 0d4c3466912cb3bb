//! What lets an edit cost what it changes rather than the size of its file,
//! outside salsa's memos (each result equals the from-scratch one, so the
//! queries that use it stay functions of their inputs):
//!
//! - the last parse of each file, which [`pfman_syntax::reparse`] updates
//!   (one token relexed, or one function body reparsed);
//! - the last lowering of each top-level item ([`crate::lower::lower_items`]
//!   applied to it alone), found again by its green node: an edit inside one
//!   function leaves every other item's green node shared with the old tree, so
//!   only the edited item is lowered again and the others' signatures and spans
//!   are reused (spans kept relative to the item, shifted to where it is now).
//!
//! An item's lowering reads the item's node and, for its doc comment, the
//! comments and whitespace just before it, so the key is both. After a full
//! reparse (new green nodes everywhere) items are matched by comparing their
//! nodes with the next few of the last lowering, which costs far less than
//! lowering them.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use pfman_syntax::ast::{self, AstNode};
use pfman_syntax::reparse::{IncrementalParse, Reparsed};
use pfman_syntax::{SyntaxKind, SyntaxNode, TextRange, TextSize};
use rowan::{GreenNode, GreenToken, NodeOrToken};

use crate::db::SourceFile;
use crate::item_tree::{Item, ItemTree};
use crate::lower::{AstIdMap, ItemSpans, lower_items};

/// One top-level item's lowering.
#[derive(Clone)]
struct Lowered {
    /// The item's node, kept so that its address stays its identity.
    green: GreenNode,
    /// The comments and whitespace just before it.
    trivia: String,
    items: Vec<Item>,
    /// Relative to the item's start.
    spans: Vec<ItemSpans>,
}

/// The caches, shared by a database's snapshots.
#[derive(Clone, Default)]
pub struct ReparseCache {
    parses: Arc<Mutex<HashMap<SourceFile, IncrementalParse>>>,
    items: Arc<Mutex<HashMap<SourceFile, Vec<Lowered>>>>,
    /// How each parse was done, counted (for tests and benchmarks).
    counts: Arc<Mutex<HashMap<Reparsed, usize>>>,
    /// Items lowered again, and items reused.
    lowered: Arc<Mutex<(usize, usize)>>,
}

impl ReparseCache {
    /// The parse of `text` as `file`'s new text.
    pub fn parse(&self, file: SourceFile, text: &str) -> pfman_syntax::Parse {
        // taken out while it is worked on, so that other files parse in parallel
        let last = self.parses.lock().ok().and_then(|mut m| m.remove(&file));
        let (inc, how) = match last {
            Some(mut inc) => {
                let how = inc.update(text);
                (inc, how)
            }
            None => (IncrementalParse::new(text), Reparsed::Full),
        };
        let parse = inc.parse().clone();
        if let Ok(mut m) = self.parses.lock() {
            m.insert(file, inc);
        }
        if let Ok(mut c) = self.counts.lock() {
            *c.entry(how).or_default() += 1;
        }
        parse
    }

    /// How many parses were done each way since the database was made.
    pub fn counts(&self) -> HashMap<Reparsed, usize> {
        self.counts.lock().map(|c| c.clone()).unwrap_or_default()
    }

    /// How many top-level items were lowered, and how many reused, since the
    /// database was made.
    pub fn lowered(&self) -> (usize, usize) {
        self.lowered.lock().map(|c| *c).unwrap_or_default()
    }

    /// Forgets `file` (removed from the workspace).
    pub fn forget(&self, file: SourceFile) {
        if let Ok(mut m) = self.parses.lock() {
            m.remove(&file);
        }
        if let Ok(mut m) = self.items.lock() {
            m.remove(&file);
        }
    }

    /// [`lower_items`] of `root`, `file`'s tree, lowering again only the items
    /// that are not those of its last lowering.
    pub fn lower_items(&self, file: SourceFile, root: &ast::SourceFile) -> (ItemTree, AstIdMap) {
        let last = self
            .items
            .lock()
            .ok()
            .and_then(|mut m| m.remove(&file))
            .unwrap_or_default();
        let by_address: HashMap<usize, usize> = last
            .iter()
            .enumerate()
            .map(|(i, l)| (address(&l.green), i))
            .collect();
        // where in the last lowering the next item is looked for, when its node
        // is a new one (a full reparse): the next few there, compared whole
        let mut next = 0usize;
        let mut tree = ItemTree::default();
        let mut map = AstIdMap::default();
        let mut now = Vec::new();
        let (mut fresh, mut reused) = (0, 0);
        let mut trivia = String::new();
        for el in root.syntax().children_with_tokens() {
            let node = match el {
                NodeOrToken::Token(t) => {
                    if t.kind().is_trivia() {
                        trivia.push_str(t.text());
                    } else {
                        trivia.clear();
                    }
                    continue;
                }
                NodeOrToken::Node(n) => n,
            };
            let before = std::mem::take(&mut trivia);
            if ast::Item::cast(node.clone()).is_none() {
                continue;
            }
            let green = node.green().to_owned();
            let found = by_address
                .get(&address(&green))
                .copied()
                .or_else(|| (next..(next + 4).min(last.len())).find(|&i| last[i].green == green));
            let lowered = match found.and_then(|i| Some((i, last.get(i)?))) {
                Some((i, l)) if l.trivia == before => {
                    reused += 1;
                    next = i + 1;
                    l.clone()
                }
                _ => {
                    fresh += 1;
                    lower_one(green, before)
                }
            };
            let at = node.text_range().start();
            tree.items.extend(lowered.items.iter().cloned());
            map.items
                .extend(lowered.spans.iter().map(|s| shift(s, |r| r + at)));
            now.push(lowered);
        }
        if let Ok(mut m) = self.items.lock() {
            m.insert(file, now);
        }
        if let Ok(mut c) = self.lowered.lock() {
            c.0 += fresh;
            c.1 += reused;
        }
        (tree, map)
    }
}

fn address(g: &GreenNode) -> usize {
    let data: &rowan::GreenNodeData = g;
    data as *const rowan::GreenNodeData as usize
}

/// One item lowered alone: a root of its preceding trivia (what its doc
/// comment reads) and its node.
fn lower_one(green: GreenNode, trivia: String) -> Lowered {
    let mut children: Vec<NodeOrToken<GreenNode, GreenToken>> = Vec::new();
    // the trivia as the lexer splits it: comments and whitespace apart
    let (tokens, _) = pfman_syntax::lexer::tokenize(&trivia);
    let mut pos = 0usize;
    for t in &tokens {
        let len = usize::from(t.len);
        let text = trivia.get(pos..pos + len).unwrap_or_default();
        children.push(NodeOrToken::Token(GreenToken::new(t.kind.into(), text)));
        pos += len;
    }
    children.push(NodeOrToken::Node(green.clone()));
    let root = SyntaxNode::new_root(GreenNode::new(SyntaxKind::SOURCE_FILE.into(), children));
    let offset = TextSize::of(trivia.as_str());
    let (tree, map) = match ast::SourceFile::cast(root) {
        Some(f) => lower_items(&f),
        None => Default::default(),
    };
    Lowered {
        green,
        trivia,
        items: tree.items.to_vec(),
        spans: map
            .items
            .iter()
            .map(|s| shift(s, |r| r.checked_sub(offset).unwrap_or(r)))
            .collect(),
    }
}

fn shift(s: &ItemSpans, f: impl Fn(TextRange) -> TextRange) -> ItemSpans {
    ItemSpans {
        node: f(s.node),
        kind: s.kind,
        name: s.name.map(&f),
        ty: s.ty.map(&f),
        params: s
            .params
            .iter()
            .map(|(a, b, c)| (a.map(&f), b.map(&f), c.map(&f)))
            .collect(),
        init: s.init.map(&f),
    }
}
