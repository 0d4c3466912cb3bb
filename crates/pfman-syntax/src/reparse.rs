//! Incremental reparsing: the parse of an edited text from the parse of the text
//! before the edit, redoing only what the edit can have changed, with the result
//! always equal to a full [`crate::parse`] of the new text (tree and errors; the
//! property test `tests/reparse.rs` checks it on random edits).
//!
//! The edit is found by comparing the two texts (their common prefix and
//! suffix), so callers need not track edits. Then, in order:
//!
//! 1. **One token.** An edit inside one token that leaves it one token of the
//!    same kind (a digit of a literal, a letter of a name that is no typedef'd
//!    type, text inside a comment) keeps the tree's shape: the token is relexed
//!    together with its neighbours (so that it cannot merge with them) and
//!    replaced in the green tree. Refused when an error touches the token
//!    (messages may quote it).
//! 2. **One function body.** An edit strictly inside the `{ … }` of a
//!    top-level function's body relexes and reparses that block alone, in the
//!    state the parser is in there (depth 0, outside any `if` or `do`), with the
//!    file's typedef'd names, and splices the new block into the green tree.
//!    Refused unless the new block's braces balance, the parse of it ends at its
//!    last `}`, and neither the old nor the new block holds a `typedef` (which
//!    changes what names are types in the whole file).
//! 3. Otherwise, a full parse.
//!
//! Why step 2 is exact: the parser's decisions before the body do not look into
//! it (the function header ends at `{`), lookahead inside it stops at a `}`
//! that balances, and after its `}` the parser is in the same state with the
//! same tokens ahead. Errors are spliced in the same way: the body's errors all
//! start strictly inside it, the rest before its `{` or from its `}` on.

use std::collections::HashSet;

use rowan::{GreenToken, NodeOrToken, TextRange, TextSize};

use crate::SyntaxKind::{self, *};
use crate::error::{SyntaxError, codes};
use crate::{Parse, SyntaxNode, builder, grammar, lexer, parser};

/// How a reparse was done.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reparsed {
    /// The texts are equal: the old parse is the new one.
    Unchanged,
    /// One token was relexed and replaced.
    Token,
    /// One function body was reparsed and spliced in.
    Block,
    /// The whole text was parsed.
    Full,
}

/// The edit between two texts: the byte range of `old` that was replaced and
/// the byte range of `new` that replaces it (their common prefix and suffix
/// taken out, on character boundaries of both).
pub fn diff(old: &str, new: &str) -> (TextRange, TextRange) {
    let (a, b) = (old.as_bytes(), new.as_bytes());
    let max = a.len().min(b.len());
    let mut p = a.iter().zip(b).take_while(|(x, y)| x == y).count().min(max);
    while p > 0 && !(old.is_char_boundary(p) && new.is_char_boundary(p)) {
        p -= 1;
    }
    let mut s = a
        .iter()
        .rev()
        .zip(b.iter().rev())
        .take_while(|(x, y)| x == y)
        .count()
        .min(max - p);
    while s > 0 && !(old.is_char_boundary(a.len() - s) && new.is_char_boundary(b.len() - s)) {
        s -= 1;
    }
    let at = |n: usize| TextSize::new(u32::try_from(n).unwrap_or(u32::MAX));
    (
        TextRange::new(at(p), at(a.len() - s)),
        TextRange::new(at(p), at(b.len() - s)),
    )
}

/// A text and its parse, kept up to date across edits: [`IncrementalParse::update`]
/// reparses what an edit changed.
#[derive(Clone, Debug)]
pub struct IncrementalParse {
    text: String,
    parse: Parse,
    /// The names the file typedefs (the parser's pre-scan), found when an
    /// edit first needs them; edits that reuse the tree do not change them.
    type_names: Option<HashSet<String>>,
}

impl IncrementalParse {
    /// A full parse of `text`.
    pub fn new(text: &str) -> IncrementalParse {
        IncrementalParse {
            text: text.to_string(),
            parse: crate::parse(text),
            type_names: None,
        }
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    pub fn parse(&self) -> &Parse {
        &self.parse
    }

    /// Changes the text to `new_text`, reparsing as little as the edit allows;
    /// says how.
    pub fn update(&mut self, new_text: &str) -> Reparsed {
        if self.text == new_text {
            return Reparsed::Unchanged;
        }
        let (old_range, new_range) = diff(&self.text, new_text);
        let how = match self.reparse_token(old_range, new_range, new_text) {
            Some(p) => Some((p, Reparsed::Token)),
            None => self
                .reparse_block(old_range, new_range, new_text)
                .map(|p| (p, Reparsed::Block)),
        };
        let how = match how {
            Some((p, how)) => {
                self.parse = p;
                how
            }
            None => {
                self.parse = crate::parse(new_text);
                self.type_names = None;
                Reparsed::Full
            }
        };
        self.text.clear();
        self.text.push_str(new_text);
        how
    }

    fn type_names(&mut self) -> &HashSet<String> {
        let text = &self.text;
        self.type_names.get_or_insert_with(|| type_names(text))
    }

    /// Step 1: an edit inside one token that stays one token of its kind.
    fn reparse_token(
        &mut self,
        old_range: TextRange,
        new_range: TextRange,
        new_text: &str,
    ) -> Option<Parse> {
        let root = self.parse.syntax();
        let candidates = root.token_at_offset(old_range.start());
        for tok in candidates {
            let r = tok.text_range();
            if r.start() > old_range.start() || old_range.end() > r.end() || r.is_empty() {
                continue;
            }
            let kind = tok.kind();
            if kind == ERROR_TOKEN
                || tok.parent().is_some_and(|p| p.kind() == EXTERN_SPEC)
                || self
                    .parse
                    .errors()
                    .iter()
                    .any(|e| e.range.start() <= r.end() && e.range.end() >= r.start())
            {
                continue;
            }
            // the token's new text: its old text with the edit applied
            let start = usize::from(r.start());
            let end =
                usize::from(r.end()) + usize::from(new_range.end()) - usize::from(old_range.end());
            let new_tok = new_text.get(start..end)?;
            if kind == IDENT {
                let old_tok = tok.text().to_string();
                let names = self.type_names();
                if names.contains(&old_tok) || names.contains(new_tok) {
                    continue;
                }
            }
            // relexed between its neighbours, so that it cannot merge with them
            let prev = tok.prev_token();
            let next = tok.next_token();
            let mut window = String::new();
            let mut want: Vec<(SyntaxKind, usize)> = Vec::new();
            if let Some(p) = &prev {
                window.push_str(p.text());
                want.push((p.kind(), p.text().len()));
            }
            window.push_str(new_tok);
            want.push((kind, new_tok.len()));
            if let Some(n) = &next {
                window.push_str(n.text());
                want.push((n.kind(), n.text().len()));
            }
            let (tokens, errors) = lexer::tokenize(&window);
            let got: Vec<(SyntaxKind, usize)> = tokens
                .iter()
                .map(|t| (t.kind, usize::from(t.len)))
                .collect();
            if !errors.is_empty() || got != want {
                continue;
            }
            let green = tok.replace_with(GreenToken::new(kind.into(), new_tok));
            let delta = Delta::of(old_range, new_range);
            let errors = self
                .parse
                .errors()
                .iter()
                .map(|e| {
                    if e.range.start() >= r.end() {
                        delta.shift(e)
                    } else {
                        e.clone()
                    }
                })
                .collect();
            return Some(Parse { green, errors });
        }
        None
    }

    /// Step 2: an edit strictly inside a top-level function's body.
    fn reparse_block(
        &mut self,
        old_range: TextRange,
        new_range: TextRange,
        new_text: &str,
    ) -> Option<Parse> {
        let root = self.parse.syntax();
        let block = function_body_around(&root, old_range)?;
        let r = block.text_range();
        // the old body: `{ … }` closed by its own `}` (not one that stopped
        // at the next function), without a typedef
        let old_kinds = block
            .descendants_with_tokens()
            .filter_map(|e| e.into_token())
            .map(|t| t.kind());
        if !balanced(old_kinds) {
            return None;
        }
        let delta = Delta::of(old_range, new_range);
        let start = usize::from(r.start());
        let new_end = delta.apply(usize::from(r.end()))?;
        let text = new_text.get(start..new_end)?;
        let (tokens, lex_errors) = lexer::tokenize(text);
        if !balanced(tokens.iter().map(|t| t.kind)) {
            return None;
        }
        let names = self.type_names();
        let mut input = parser::Input::new(text, &tokens);
        input.set_type_names(&|n| names.contains(n));
        let significant = tokens.iter().filter(|t| !t.kind.is_trivia()).count();
        let mut p = parser::Parser::new(input);
        grammar::function_body(&mut p);
        if p.token_pos() != significant {
            return None;
        }
        let (green, parse_errors) = builder::build(text, &tokens, p.finish());
        if green.kind() != BLOCK.into() {
            return None;
        }
        let inner = body_errors(lex_errors, parse_errors);
        let len = TextSize::of(text);
        let offset = r.start();
        if inner
            .iter()
            .any(|e| e.range.start() == TextSize::new(0) || e.range.start() >= len)
        {
            // an error at the `{` or past the `}`: not where a full parse puts it
            return None;
        }
        let mut errors: Vec<SyntaxError> = self
            .parse
            .errors()
            .iter()
            .take_while(|e| e.range.start() <= r.start())
            .cloned()
            .collect();
        errors.extend(inner.into_iter().map(|mut e| {
            e.range += offset;
            e
        }));
        errors.extend(
            self.parse
                .errors()
                .iter()
                .filter(|e| e.range.start() >= r.end())
                .map(|e| delta.shift(e)),
        );
        let green = block.replace_with(green);
        Some(Parse { green, errors })
    }
}

/// How an edit moves the text after it.
#[derive(Clone, Copy)]
struct Delta {
    old_end: usize,
    new_end: usize,
}

impl Delta {
    fn of(old: TextRange, new: TextRange) -> Delta {
        Delta {
            old_end: usize::from(old.end()),
            new_end: usize::from(new.end()),
        }
    }

    /// Where offset `o` (at or after the edit's end) is after the edit.
    fn apply(self, o: usize) -> Option<usize> {
        (o + self.new_end).checked_sub(self.old_end)
    }

    fn shift(self, e: &SyntaxError) -> SyntaxError {
        let at = |o: TextSize| {
            let o = self.apply(usize::from(o)).unwrap_or(0);
            TextSize::new(u32::try_from(o).unwrap_or(u32::MAX))
        };
        let mut e = e.clone();
        e.range = TextRange::new(at(e.range.start()), at(e.range.end()));
        e
    }
}

/// The body block of the top-level function whose braces hold `range`
/// strictly inside.
fn function_body_around(root: &SyntaxNode, range: TextRange) -> Option<SyntaxNode> {
    let mut node = match root.covering_element(range) {
        NodeOrToken::Node(n) => n,
        NodeOrToken::Token(t) => t.parent()?,
    };
    loop {
        let parent = node.parent()?;
        if node.kind() == BLOCK
            && parent.kind() == FUNCTION
            && parent.parent().is_some_and(|g| g.kind() == SOURCE_FILE)
        {
            let r = node.text_range();
            let inside = r.start() < range.start() && range.end() < r.end();
            return inside.then_some(node);
        }
        node = parent;
    }
}

/// `{ … }` whose braces balance, the first `{` closed by the last `}` only,
/// with no `typedef` inside.
fn balanced(kinds: impl Iterator<Item = SyntaxKind>) -> bool {
    let mut significant = kinds.filter(|k| !k.is_trivia()).peekable();
    if significant.peek() != Some(&L_CURLY) {
        return false;
    }
    let mut depth = 0usize;
    let mut closed = false;
    for k in significant {
        if closed || k == TYPEDEF_KW {
            return false;
        }
        match k {
            L_CURLY => depth += 1,
            R_CURLY => {
                depth = depth.saturating_sub(1);
                closed = depth == 0;
            }
            _ => {}
        }
    }
    closed
}

/// A reparsed body's errors as [`crate::parse`] orders them: lexical, then
/// syntactic (less those where an unterminated string stops), by position.
fn body_errors(mut lex: Vec<SyntaxError>, parse: Vec<SyntaxError>) -> Vec<SyntaxError> {
    let string_ends: Vec<TextSize> = lex
        .iter()
        .filter(|e| e.code == codes::UNTERMINATED_STRING)
        .map(|e| e.range.end())
        .collect();
    lex.extend(
        parse
            .into_iter()
            .filter(|e| !string_ends.contains(&e.range.start())),
    );
    lex.sort_by_key(|e| (e.range.start(), e.range.end()));
    lex.dedup_by(|a, b| a.code == b.code && a.range == b.range && a.message == b.message);
    lex
}

/// The names `text` typedefs, as the parser's pre-scan finds them.
fn type_names(text: &str) -> HashSet<String> {
    let (tokens, _) = lexer::tokenize(text);
    let (kinds, ranges, _) = parser::significant(&tokens);
    let text_of = |i: usize| parser::token_text(text, &ranges, i);
    parser::typedef_names(&kinds, &text_of)
        .into_iter()
        .map(str::to_string)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(old: &str, new: &str, how: Reparsed) {
        let mut inc = IncrementalParse::new(old);
        assert_eq!(inc.update(new), how, "{old:?} → {new:?}");
        assert_eq!(inc.parse(), &crate::parse(new), "{old:?} → {new:?}");
        assert_eq!(inc.text(), new);
    }

    #[test]
    fn diff_takes_out_prefix_and_suffix() {
        let (o, n) = diff("float a = 1;", "float a = 12;");
        assert_eq!(
            (o, n),
            (
                TextRange::new(11.into(), 11.into()),
                TextRange::new(11.into(), 12.into())
            )
        );
        // on character boundaries of both texts
        let (o, n) = diff("x = \"é\";", "x = \"è\";");
        assert_eq!((o.len(), n.len()), (2.into(), 2.into()));
        let (o, n) = diff("aaa", "aa");
        assert_eq!((o.len(), n.len()), (1.into(), 0.into()));
    }

    #[test]
    fn a_digit_is_relexed() {
        let f = "float f(float x) { return x + 1; }\nfloat g() { return 2; }\n";
        check(f, &f.replace("+ 1", "+ 7"), Reparsed::Token);
        check(f, &f.replace("+ 1", "+ 17"), Reparsed::Token);
        check(f, &f.replace("return x", "return xy"), Reparsed::Token);
    }

    #[test]
    fn a_new_statement_reparses_the_body() {
        let f = "float f(float x) { return x + 1; }\nfloat g() { return 2; }\n";
        check(
            f,
            &f.replace("{ return x", "{ x = 2; return x"),
            Reparsed::Block,
        );
        // a broken body: its errors, spliced among the others
        let broken = "float f(float x) { return x + 1; }\nfloat g() { return 2 }\nfloat h( { }\n";
        check(broken, &broken.replace("x + 1;", "x + ;"), Reparsed::Block);
    }

    #[test]
    fn what_changes_more_than_a_body_parses_all() {
        let f = "typedef float T;\nfloat f(float x) { return x + 1; }\n";
        // a brace that no longer balances
        check(f, &f.replace("1; }", "1; { }"), Reparsed::Full);
        // a typedef'd name
        check(
            f,
            &f.replace("{ return", "{ typedef float U; return"),
            Reparsed::Full,
        );
        check(
            f,
            &f.replace("typedef float T", "typedef float Tx"),
            Reparsed::Full,
        );
        // the header
        check(f, &f.replace("float x", "float y"), Reparsed::Token);
        check(f, &f.replace("float x", "float, x"), Reparsed::Full);
    }

    #[test]
    fn a_token_that_would_merge_is_not_relexed() {
        // `a` → `a=` next to `=`: becomes `==`
        let f = "float f() { float a; a= 1; }\n";
        check(f, &f.replace("a= 1", "a== 1"), Reparsed::Block);
        // a comment that swallows the rest of the line
        let f = "float f() { x = 1; /* c */ y = 2; }\n";
        check(f, &f.replace("/* c */", "/* c "), Reparsed::Full);
    }
}
