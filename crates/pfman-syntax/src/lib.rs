//! `pfman-syntax` owns the syntax of the PixelFlow shading language: the lexer,
//! an error-tolerant event-based recursive-descent parser, the lossless rowan
//! syntax tree (CST), a typed AST layer over it and the formatter's layout. It knows nothing of names,
//! types, salsa or editors.
//!
//! # Example
//!
//! Parse a shader file, list its functions, and see that a broken text still gives
//! a whole tree and a coded error:
//!
//! ```
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/shaders/matte.pf");
//! let text = std::fs::read_to_string(path).unwrap();
//! let parse = pfman_syntax::parse(&text);
//! assert!(parse.errors().is_empty());
//! let names: Vec<String> = parse.tree().functions().filter_map(|f| f.name()).map(|n| n.text()).collect();
//! assert_eq!(names, ["matte"]);
//!
//! let broken = pfman_syntax::parse("float half(float x) { return x / 2 }");
//! assert_eq!(broken.syntax().text().to_string(), "float half(float x) { return x / 2 }");
//! assert_eq!(broken.errors()[0].code, "E0001"); // the missing `;`
//! ```
//!
//! Entry points:
//! - [`parse`]: text → [`Parse`] (a green tree plus its [`SyntaxError`]s). Never
//!   panics; the tree's text is always the input, byte for byte.
//! - [`ast`]: typed views ([`ast::SourceFile`], [`ast::Function`], [`ast::IfStmt`],
//!   [`ast::BinExpr`], …) whose accessors return `Option`, as the tree may be broken.
//! - [`reparse`]: [`reparse::IncrementalParse`], a text and its parse kept up
//!   to date across edits (one token relexed, or one function body reparsed and
//!   spliced into the green tree, else a full parse), always equal to [`parse`]
//!   of the new text.
//! - [`lexer::tokenize`]: the token stream alone.
//! - [`debug_tree`]: a readable dump of a tree (`KIND@start..end`, token text).
//! - [`format`]: the formatter, the one layout of `docs/formatting.md`, as
//!   whitespace edits of a tree without syntax errors.
//!
//! Invariants: the tree is built without semantic knowledge, except that an
//! identifier typedef'd anywhere in the file is a type name (so casts parse);
//! nesting depth is bounded by [`DEPTH_LIMIT`] (deeper input gets an error, not
//! a stack overflow); error codes are stable ([`DIAGNOSTIC_CODES`]).

pub mod ast;
mod builder;
mod error;
pub mod format;
mod grammar;
pub mod lexer;
mod parser;
pub mod reparse;
mod syntax_kind;
mod token_set;

use rowan::GreenNode;

pub use error::{DIAGNOSTIC_CODES, SyntaxError, codes};
pub use parser::DEPTH_LIMIT;
pub use rowan::{TextRange, TextSize};
pub use syntax_kind::{KEYWORDS, PfLanguage, SyntaxElement, SyntaxKind, SyntaxNode, SyntaxToken};

/// The result of parsing one file: an immutable green tree and the syntax
/// errors found, sorted by position. Cheap to clone; `Send + Sync + Eq`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Parse {
    green: GreenNode,
    errors: Vec<SyntaxError>,
}

impl Parse {
    pub fn green(&self) -> &GreenNode {
        &self.green
    }

    /// The root of a fresh red tree over the green one.
    pub fn syntax(&self) -> SyntaxNode {
        SyntaxNode::new_root(self.green.clone())
    }

    pub fn tree(&self) -> ast::SourceFile {
        ast::SourceFile::new_unchecked(self.syntax())
    }

    pub fn errors(&self) -> &[SyntaxError] {
        &self.errors
    }

    /// A readable dump of the tree and, after it, the errors.
    pub fn debug_dump(&self) -> String {
        let mut out = debug_tree(&self.syntax());
        for e in &self.errors {
            out.push_str(&format!("error[{}]@{:?}: {}\n", e.code, e.range, e.message));
        }
        out
    }
}

/// Parses a whole file.
///
/// Offsets are rowan's `u32` [`TextSize`]: `text` must be shorter than 4 GiB
/// (callers reading files must reject larger ones before parsing).
pub fn parse(text: &str) -> Parse {
    let (tokens, mut errors) = lexer::tokenize(text);
    let mut p = parser::Parser::new(parser::Input::new(text, &tokens));
    grammar::source_file(&mut p);
    let (green, parse_errors) = builder::build(text, &tokens, p.finish());
    // An unterminated string swallows its line, so the parser's complaints right
    // where it stops (a missing ')' or ';') are consequences, not news.
    let string_ends: Vec<TextSize> = errors
        .iter()
        .filter(|e| e.code == codes::UNTERMINATED_STRING)
        .map(|e| e.range.end())
        .collect();
    errors.extend(
        parse_errors
            .into_iter()
            .filter(|e| !string_ends.contains(&e.range.start())),
    );
    let root = SyntaxNode::new_root(green.clone());
    check_extern_langs(&root, &mut errors);
    errors.sort_by_key(|e| (e.range.start(), e.range.end()));
    // Several enclosing blocks closed at one spot give one error, not many.
    errors.dedup_by(|a, b| a.code == b.code && a.range == b.range && a.message == b.message);
    Parse { green, errors }
}

/// `extern` must name `"C"` or `"C++"`.
fn check_extern_langs(root: &SyntaxNode, errors: &mut Vec<SyntaxError>) {
    // `extern` only starts items (inside a block it ends the block), so the
    // specs are children of top-level items.
    for node in root.children().flat_map(|item| item.children()) {
        if node.kind() != SyntaxKind::EXTERN_SPEC {
            continue;
        }
        let Some(lang) = node
            .children_with_tokens()
            .filter_map(|e| e.into_token())
            .find(|t| t.kind() == SyntaxKind::STRING)
        else {
            continue;
        };
        if !matches!(lang.text(), "\"C\"" | "\"C++\"") {
            errors.push(
                SyntaxError::new(
                    codes::BAD_EXTERN_LANG,
                    format!(
                        "unknown linkage {}: 'extern' takes \"C\" or \"C++\"",
                        lang.text()
                    ),
                    lang.text_range(),
                )
                .with_help("write 'extern \"C\"' or 'extern \"C++\"'"),
            );
        }
    }
}

/// A readable, indented dump: one line per node (`KIND@start..end`) and per
/// token (`KIND@start..end "text"`). Iterative, so any depth is fine.
pub fn debug_tree(node: &SyntaxNode) -> String {
    use rowan::WalkEvent;
    let mut out = String::new();
    let mut indent = 0usize;
    for event in node.preorder_with_tokens() {
        match event {
            WalkEvent::Enter(element) => {
                for _ in 0..indent {
                    out.push_str("  ");
                }
                match element {
                    rowan::NodeOrToken::Node(n) => {
                        out.push_str(&format!("{:?}@{:?}\n", n.kind(), n.text_range()));
                        indent += 1;
                    }
                    rowan::NodeOrToken::Token(t) => {
                        out.push_str(&format!(
                            "{:?}@{:?} {:?}\n",
                            t.kind(),
                            t.text_range(),
                            t.text()
                        ));
                    }
                }
            }
            WalkEvent::Leave(rowan::NodeOrToken::Node(_)) => indent = indent.saturating_sub(1),
            WalkEvent::Leave(rowan::NodeOrToken::Token(_)) => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_send_sync<T: Send + Sync + Clone + Eq>() {}

    #[test]
    fn parse_is_send_sync_eq() {
        assert_send_sync::<Parse>();
    }

    #[test]
    fn lossless_on_simple_input() {
        let text = "float f(float x) { return x * 2; } // done\n";
        let parse = parse(text);
        assert_eq!(parse.syntax().text().to_string(), text);
        assert!(parse.errors().is_empty(), "{:?}", parse.errors());
    }

    #[test]
    fn unfinished_input_gets_one_error_at_the_end() {
        for text in [
            "surface s() { if (",
            "typedef",
            "surface s() { diffuse(",
            "float f() { x = 1;",
        ] {
            let parse = parse(text);
            assert_eq!(parse.errors().len(), 1, "{text}: {:?}", parse.errors());
            assert_eq!(parse.syntax().text().to_string(), text);
        }
        let parse = parse("float f() { x = 1;");
        assert_eq!(parse.errors()[0].code, codes::EXPECTED_R_CURLY);
    }

    #[test]
    fn unterminated_string_does_not_cascade() {
        let parse = parse("void f() { printf(\"open);\n x = 1; }");
        let codes: Vec<_> = parse.errors().iter().map(|e| e.code).collect();
        assert_eq!(codes, [codes::UNTERMINATED_STRING]);
    }

    #[test]
    fn errors_display_code_range_and_message() {
        let parse = parse("void f() { x = 1 }");
        let shown: Vec<String> = parse.errors().iter().map(ToString::to_string).collect();
        assert_eq!(
            shown,
            ["error[E0001] at 16..16: expected ';' after the expression, found '}'"]
        );
    }

    #[test]
    fn bad_extern_language() {
        let parse = parse("extern \"Fortran\" float f(float);");
        let codes: Vec<_> = parse.errors().iter().map(|e| e.code).collect();
        assert_eq!(codes, [codes::BAD_EXTERN_LANG]);
    }
}
