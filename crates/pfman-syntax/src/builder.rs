//! Events + tokens → rowan green tree. Trivia (whitespace, comments) is attached
//! here: before a node starts, pending trivia goes to the enclosing node; trailing
//! trivia goes to the root. Every token of the input lands in the tree, so the
//! tree's text is the input (any token the events did not consume is appended to
//! the root before it closes).

use rowan::{GreenNode, GreenNodeBuilder};

use crate::SyntaxKind;
use crate::error::SyntaxError;
use crate::lexer::Token;
use crate::parser::Event;

pub(crate) fn build(
    text: &str,
    tokens: &[Token],
    (mut events, mut all_errors): (Vec<Event>, Vec<SyntaxError>),
) -> (GreenNode, Vec<SyntaxError>) {
    let mut sink = Sink {
        text,
        tokens,
        tok: 0,
        offset: 0,
        builder: GreenNodeBuilder::new(),
        depth: 0,
        root_done: false,
        errors: Vec::new(),
    };
    let mut parents: Vec<SyntaxKind> = Vec::new();
    for i in 0..events.len() {
        match std::mem::replace(&mut events[i], Event::Tombstone) {
            Event::Start {
                kind,
                forward_parent,
            } => {
                parents.clear();
                parents.push(kind);
                let mut idx = i;
                let mut fp = forward_parent;
                while let Some(fwd) = fp {
                    idx += fwd as usize;
                    fp = match events
                        .get_mut(idx)
                        .map(|e| std::mem::replace(e, Event::Tombstone))
                    {
                        Some(Event::Start {
                            kind,
                            forward_parent,
                        }) => {
                            parents.push(kind);
                            forward_parent
                        }
                        _ => None,
                    };
                }
                for kind in parents.drain(..).rev() {
                    sink.start_node(kind);
                }
            }
            Event::Finish => sink.finish_node(),
            Event::Token { kind } => sink.token(kind),
            Event::Error { index } => {
                if let Some(e) = all_errors.get_mut(index as usize) {
                    sink.errors
                        .push(std::mem::replace(e, SyntaxError::placeholder()));
                }
            }
            Event::Tombstone => {}
        }
    }
    // A well-formed event stream closes the root itself; this is a safety net.
    while sink.depth > 0 {
        sink.finish_node();
    }
    if !sink.root_done {
        // No events at all: an empty root still holds the whole text.
        sink.start_node(SyntaxKind::SOURCE_FILE);
        sink.finish_node();
    }
    let green = sink.builder.finish();
    (green, sink.errors)
}

struct Sink<'a> {
    text: &'a str,
    tokens: &'a [Token],
    tok: usize,
    offset: usize,
    builder: GreenNodeBuilder<'static>,
    depth: usize,
    /// The root node is closed: later structure events are ignored (a tree has one root).
    root_done: bool,
    errors: Vec<SyntaxError>,
}

impl Sink<'_> {
    fn raw(&mut self, kind: SyntaxKind) {
        let Some(t) = self.tokens.get(self.tok) else {
            return;
        };
        let len = usize::from(t.len);
        let text = self
            .text
            .get(self.offset..self.offset + len)
            .unwrap_or_default();
        self.builder.token(kind.into(), text);
        self.tok += 1;
        self.offset += len;
    }

    fn trivia(&mut self) {
        while let Some(t) = self.tokens.get(self.tok) {
            if !t.kind.is_trivia() {
                break;
            }
            self.raw(t.kind);
        }
    }

    fn start_node(&mut self, kind: SyntaxKind) {
        if self.root_done {
            return;
        }
        if self.depth > 0 {
            self.trivia();
        }
        self.builder.start_node(kind.into());
        self.depth += 1;
    }

    fn finish_node(&mut self) {
        if self.depth == 1 {
            // Closing the root: everything left (trailing trivia, and any token
            // the parser did not consume) belongs to it.
            while let Some(t) = self.tokens.get(self.tok) {
                self.raw(t.kind);
            }
        }
        if self.depth > 0 {
            self.builder.finish_node();
            self.depth -= 1;
            self.root_done = self.depth == 0;
        }
    }

    fn token(&mut self, kind: SyntaxKind) {
        if self.depth == 0 {
            return;
        }
        self.trivia();
        self.raw(kind);
    }
}
