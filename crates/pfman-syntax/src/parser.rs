//! The parser machinery: a cursor over the non-trivia tokens that records
//! events (`Start`, `Token`, `Finish`, `Error`), rust-analyzer style. The grammar
//! lives in [`crate::grammar`]; [`crate::builder`] turns the events into a tree.

use std::collections::HashSet;

use rowan::{TextRange, TextSize};

use crate::SyntaxKind::{self, *};
use crate::error::SyntaxError;
use crate::lexer::Token;
use crate::token_set::TokenSet;

/// How deep statements, blocks and expressions may nest (operator chains
/// included) before the parser reports an error and stops nesting.
pub const DEPTH_LIMIT: usize = 256;

#[derive(Debug)]
pub(crate) enum Event {
    /// Starts a node. `forward_parent` points (as an offset forward) to a
    /// `Start` that must become this node's parent (see `CompletedMarker::precede`).
    Start {
        kind: SyntaxKind,
        forward_parent: Option<u32>,
    },
    Finish,
    Token {
        kind: SyntaxKind,
    },
    /// An error, by index into the parser's error list (keeps events small).
    Error {
        index: u32,
    },
    Tombstone,
}

/// The parser's view of the input: the non-trivia tokens with their ranges,
/// and which identifiers name typedef'd types anywhere in the file.
pub(crate) struct Input<'t> {
    text: &'t str,
    kinds: Vec<SyntaxKind>,
    ranges: Vec<TextRange>,
    type_name: Vec<bool>,
    eof: TextSize,
}

impl<'t> Input<'t> {
    pub(crate) fn new(text: &'t str, tokens: &[Token]) -> Input<'t> {
        let (kinds, ranges, pos) = significant(tokens);
        let text_of = |i: usize| token_text(text, &ranges, i);
        let names = typedef_names(&kinds, &text_of);
        let type_name: Vec<bool> = (0..kinds.len())
            .map(|i| kinds.get(i) == Some(&IDENT) && names.contains(text_of(i)))
            .collect();
        Input {
            text,
            kinds,
            ranges,
            type_name,
            eof: pos,
        }
    }

    /// Marks as typedef'd names the identifiers `is_type` accepts, in place of
    /// those this text declares itself (a function body reparsed alone: the
    /// file's typedefs are outside it; see `crate::reparse`).
    pub(crate) fn set_type_names(&mut self, is_type: &dyn Fn(&str) -> bool) {
        for (i, (kind, range)) in self.kinds.iter().zip(&self.ranges).enumerate() {
            let text = self
                .text
                .get(std::ops::Range::<usize>::from(*range))
                .unwrap_or_default();
            if let Some(slot) = self.type_name.get_mut(i) {
                *slot = *kind == IDENT && is_type(text);
            }
        }
    }
}

/// Pre-scan: every name declared by a `typedef` anywhere in the file.
/// `typedef` qualifiers* base (`<…>`)? (`[…]`)* name (`[…]`)* (, name (`[…]`)*)* ;
/// The kinds and ranges of `tokens`' non-trivia tokens, in order, and where
/// the text ends.
pub(crate) fn significant(tokens: &[Token]) -> (Vec<SyntaxKind>, Vec<TextRange>, TextSize) {
    let mut kinds = Vec::with_capacity(tokens.len());
    let mut ranges = Vec::with_capacity(tokens.len());
    let mut pos = TextSize::new(0);
    for t in tokens {
        let r = TextRange::at(pos, t.len);
        pos += t.len;
        if !t.kind.is_trivia() {
            kinds.push(t.kind);
            ranges.push(r);
        }
    }
    (kinds, ranges, pos)
}

/// The text of the `i`th significant token (`ranges` from [`significant`]);
/// empty past the end.
pub(crate) fn token_text<'t>(text: &'t str, ranges: &[TextRange], i: usize) -> &'t str {
    ranges
        .get(i)
        .and_then(|r| text.get(std::ops::Range::<usize>::from(*r)))
        .unwrap_or_default()
}

pub(crate) fn typedef_names<'t>(
    kinds: &[SyntaxKind],
    text_of: &dyn Fn(usize) -> &'t str,
) -> HashSet<&'t str> {
    let mut names = HashSet::new();
    let at = |i: usize| kinds.get(i).copied().unwrap_or(EOF);
    let skip_group = |mut i: usize, open: SyntaxKind, close: &[SyntaxKind]| -> usize {
        // `i` is at `open`; returns the index after the matching closer.
        let mut depth = 0usize;
        while i < kinds.len() {
            let k = at(i);
            if k == open {
                depth += 1;
            } else if close.contains(&k) {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return i + 1;
                }
            } else if matches!(k, SEMICOLON | L_CURLY | R_CURLY) {
                return i;
            }
            i += 1;
        }
        i
    };
    let mut i = 0;
    while i < kinds.len() {
        if at(i) != TYPEDEF_KW {
            i += 1;
            continue;
        }
        i += 1;
        while at(i).is_type_qualifier() {
            i += 1;
        }
        match at(i) {
            FIXED_KW => {
                i += 1;
                if at(i) == LT {
                    i = skip_group(i, LT, &[GT, SHR, GTEQ]);
                }
            }
            k if k.is_base_type_keyword() || k == IDENT => i += 1,
            _ => continue,
        }
        while at(i) == L_BRACK {
            i = skip_group(i, L_BRACK, &[R_BRACK]);
        }
        while at(i) == IDENT {
            names.insert(text_of(i));
            i += 1;
            while at(i) == L_BRACK {
                i = skip_group(i, L_BRACK, &[R_BRACK]);
            }
            if at(i) != COMMA {
                break;
            }
            i += 1;
        }
    }
    names
}

pub(crate) struct Parser<'t> {
    input: Input<'t>,
    pos: usize,
    events: Vec<Event>,
    errors: Vec<SyntaxError>,
    /// Current nesting of statements, blocks and expressions.
    pub(crate) depth: usize,
    /// How many `if` then-branches enclose the current point (an `else` inside a
    /// block then means a `}` is missing).
    pub(crate) then_depth: usize,
    /// How many `do` bodies enclose the current point (likewise for `until`).
    pub(crate) do_depth: usize,
    /// Inside `fixed<…>` arguments: parenthesized expressions take no comma operator.
    pub(crate) parens_without_comma: bool,
    /// An error has been reported at the end of the file.
    eof_error_reported: bool,
}

impl<'t> Parser<'t> {
    pub(crate) fn new(input: Input<'t>) -> Parser<'t> {
        Parser {
            events: Vec::with_capacity(input.kinds.len() * 2 + 2),
            input,
            errors: Vec::new(),
            pos: 0,
            depth: 0,
            then_depth: 0,
            do_depth: 0,
            parens_without_comma: false,
            eof_error_reported: false,
        }
    }

    pub(crate) fn finish(self) -> (Vec<Event>, Vec<SyntaxError>) {
        (self.events, self.errors)
    }

    pub(crate) fn nth(&self, n: usize) -> SyntaxKind {
        self.input.kinds.get(self.pos + n).copied().unwrap_or(EOF)
    }

    pub(crate) fn current(&self) -> SyntaxKind {
        self.nth(0)
    }

    pub(crate) fn at(&self, kind: SyntaxKind) -> bool {
        self.current() == kind
    }

    /// Whether the current token is one of `set`.
    pub(crate) fn at_any(&self, set: TokenSet) -> bool {
        set.contains(self.current())
    }

    /// Whether the `n`th token ahead is an identifier typedef'd in this file.
    pub(crate) fn nth_is_type_name(&self, n: usize) -> bool {
        self.input
            .type_name
            .get(self.pos + n)
            .copied()
            .unwrap_or(false)
    }

    /// The previous token's text when it is a typedef'd name (for messages).
    pub(crate) fn prev_type_name(&self) -> Option<&'t str> {
        let i = self.pos.checked_sub(1)?;
        if !self.input.type_name.get(i).copied().unwrap_or(false) {
            return None;
        }
        self.token_text(i)
    }

    /// The text of the `n`th token ahead (for messages).
    pub(crate) fn nth_text(&self, n: usize) -> &'t str {
        self.token_text(self.pos + n).unwrap_or_default()
    }

    fn token_text(&self, i: usize) -> Option<&'t str> {
        let r = self.input.ranges.get(i)?;
        self.input.text.get(std::ops::Range::<usize>::from(*r))
    }

    /// Position among the non-trivia tokens (for progress checks).
    pub(crate) fn token_pos(&self) -> usize {
        self.pos
    }

    pub(crate) fn bump(&mut self) {
        if self.pos < self.input.kinds.len() {
            let kind = self.current();
            self.events.push(Event::Token { kind });
            self.pos += 1;
        }
    }

    pub(crate) fn eat(&mut self, kind: SyntaxKind) -> bool {
        if self.at(kind) {
            self.bump();
            true
        } else {
            false
        }
    }

    pub(crate) fn start(&mut self) -> Marker {
        let pos = self.events.len() as u32;
        self.events.push(Event::Start {
            kind: TOMBSTONE_KIND,
            forward_parent: None,
        });
        Marker { pos }
    }

    /// The range of the current token (empty at the end of the file).
    pub(crate) fn current_range(&self) -> TextRange {
        self.input
            .ranges
            .get(self.pos)
            .copied()
            .unwrap_or_else(|| TextRange::empty(self.input.eof))
    }

    /// An empty range just after the previous non-trivia token: where a missing
    /// token would go.
    pub(crate) fn after_prev(&self) -> TextRange {
        let end = self
            .pos
            .checked_sub(1)
            .and_then(|i| self.input.ranges.get(i))
            .map_or(TextSize::new(0), |r| r.end());
        TextRange::empty(end)
    }

    pub(crate) fn push_error(&mut self, error: SyntaxError) {
        // At an unknown character the lexer has already reported the problem;
        // a second error about the same spot would only be noise.
        if self.at(ERROR_TOKEN) {
            return;
        }
        // At the end of the file everything still open is missing; the first
        // complaint says it, the rest (usually `;`, `)`, `}` in a row) are noise.
        if self.at(EOF) {
            if self.eof_error_reported {
                return;
            }
            self.eof_error_reported = true;
        }
        let index = u32::try_from(self.errors.len()).unwrap_or(u32::MAX);
        self.errors.push(error);
        self.events.push(Event::Error { index });
    }

    /// Reports `message` at the current token.
    pub(crate) fn error_here(&mut self, code: &'static str, message: String, help: &str) {
        let range = self.current_range();
        self.push_error(SyntaxError::new(code, message, range).with_help(help));
    }

    /// Reports `message` just after the previous token.
    pub(crate) fn error_after(&mut self, code: &'static str, message: String, help: &str) {
        let range = self.after_prev();
        self.push_error(SyntaxError::new(code, message, range).with_help(help));
    }

    /// Text of the current token's kind for messages: "found ';'".
    pub(crate) fn found(&self) -> String {
        self.current().describe()
    }
}

/// Placeholder kind of a started node that is not completed yet.
const TOMBSTONE_KIND: SyntaxKind = ERROR;

pub(crate) struct Marker {
    pos: u32,
}

impl Marker {
    pub(crate) fn complete(self, p: &mut Parser, kind: SyntaxKind) -> CompletedMarker {
        if let Some(Event::Start { kind: slot, .. }) = p.events.get_mut(self.pos as usize) {
            *slot = kind;
        }
        p.events.push(Event::Finish);
        CompletedMarker { pos: self.pos }
    }
}

#[derive(Clone, Copy)]
pub(crate) struct CompletedMarker {
    pos: u32,
}

impl CompletedMarker {
    /// Starts a node that will become the parent of this completed one.
    pub(crate) fn precede(self, p: &mut Parser) -> Marker {
        let new = p.start();
        if let Some(Event::Start { forward_parent, .. }) = p.events.get_mut(self.pos as usize) {
            *forward_parent = Some(new.pos - self.pos);
        }
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_stay_small() {
        // Parsing a large file records millions of events: keep them compact.
        assert!(
            std::mem::size_of::<Event>() <= 12,
            "{}",
            std::mem::size_of::<Event>()
        );
    }

    #[test]
    fn typedef_prescan_finds_every_declarator() {
        let text = "void f() { (A) x; } typedef fixed<8, 4> A, B[2]; typedef A C[3][2], D;";
        let (tokens, _) = crate::lexer::tokenize(text);
        let input = Input::new(text, &tokens);
        let mut names: Vec<&str> = input
            .kinds
            .iter()
            .zip(&input.ranges)
            .zip(&input.type_name)
            .filter(|(_, is)| **is)
            .filter_map(|((_, r), _)| text.get(std::ops::Range::<usize>::from(*r)))
            .collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names, ["A", "B", "C", "D"]);
    }
}
