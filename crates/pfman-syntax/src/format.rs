//! The formatter: one layout for pfman source, computed on the lossless tree.
//!
//! Only the whitespace between tokens changes (and trailing blanks at the end of
//! `//` comments): the tokens, comments included, come out in the same order with
//! the same text, so the formatted file parses to the same tree shape and means the
//! same. The style (`docs/formatting.md`):
//!
//! - indentation is four spaces per block; the body of an `if`, `else`, loop or
//!   shading statement written without braces on its own line is indented one more;
//! - a function's body brace stands on its own line, a statement's brace ends the
//!   line of its header (`if (c) {`, `} else {`, `} until (c);`);
//! - each statement and each top-level item starts a line; a block's `}` starts a
//!   line; an empty block is `{}`;
//! - the author's other line breaks are kept, with at most one blank line in a row
//!   and none after `{` or before `}`; a line that continues a statement lines up
//!   after the innermost open bracket when that bracket is followed by text on its
//!   line, and is indented one step past the statement (or the bracket's line)
//!   otherwise; a closing bracket starting a line lines up with its opener's line;
//! - binary, assignment and conditional operators have a space on each side; a
//!   comma or `;` is followed by a space and preceded by none; brackets have no
//!   space inside; calls, parameter lists, indexing, dimensions, `fixed<16,8>` and
//!   unary operators take no spaces; `if`, `while`, `for` and `until` take one
//!   before their `(`; a cast's `)` sticks to its operand;
//! - comments stay where they are: a trailing comment gets one space before it, a
//!   comment on its own line the indentation of the line after it.
//!
//! A file with syntax errors is not formatted: [`format_edits`] returns the errors.

use rowan::{TextRange, TextSize};

use crate::SyntaxKind::{self, *};
use crate::{Parse, SyntaxError, SyntaxNode, SyntaxToken, lexer, parse};

/// Four spaces per level.
const INDENT: usize = 4;

/// One replacement the formatter makes: the text in `range` becomes `text`.
/// Ranges do not overlap and come in text order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FormatEdit {
    pub range: TextRange,
    pub text: String,
}

/// The whole file formatted, or the syntax errors that prevent it.
pub fn format(text: &str) -> Result<String, Vec<SyntaxError>> {
    let edits = format_edits(text)?;
    Ok(apply_edits(text, &edits))
}

/// The edits that format `text` (none when it is formatted already), or its syntax
/// errors. Every edit replaces whitespace between tokens (or the end of a `//`
/// comment), so an editor can apply any subset of them, such as the ones a range
/// touches ([`edits_in_range`]).
pub fn format_edits(text: &str) -> Result<Vec<FormatEdit>, Vec<SyntaxError>> {
    format_parsed(&parse(text))
}

/// [`format_edits`] of a file already parsed (the text is the tree's).
pub fn format_parsed(parse: &Parse) -> Result<Vec<FormatEdit>, Vec<SyntaxError>> {
    if !parse.errors().is_empty() {
        return Err(parse.errors().to_vec());
    }
    let root = parse.syntax();
    let text = root.text().to_string();
    Ok(Formatter::new(&root).run(&text))
}

/// The edits of `edits` that touch `range` (an edit ending where the range starts,
/// or starting where it ends, touches it).
pub fn edits_in_range(edits: Vec<FormatEdit>, range: TextRange) -> Vec<FormatEdit> {
    edits
        .into_iter()
        .filter(|e| e.range.start() <= range.end() && e.range.end() >= range.start())
        .collect()
}

/// `text` with `edits` (in text order, not overlapping) applied.
pub fn apply_edits(text: &str, edits: &[FormatEdit]) -> String {
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    let mut at = 0usize;
    for e in edits {
        let (start, end) = (usize::from(e.range.start()), usize::from(e.range.end()));
        out.push_str(text.get(at..start).unwrap_or_default());
        out.push_str(&e.text);
        at = end;
    }
    out.push_str(text.get(at..).unwrap_or_default());
    out
}

/// A token the layout places, with what the source had before it.
struct Piece {
    token: SyntaxToken,
    /// Where the whitespace before the token starts (the previous piece's end).
    gap_start: TextSize,
    /// Newlines in that whitespace.
    newlines: usize,
}

/// An open bracket: where lines inside it line up.
struct Open {
    /// The indentation of the line the bracket is on.
    line_indent: usize,
    /// The column continuation lines take, once the token after the bracket is placed.
    align: Option<usize>,
}

/// How a token starts its line, when it does.
enum Head {
    /// A structural line start: its block level alone sets the indentation.
    Level(usize),
    /// The continuation of a statement.
    Continuation,
}

struct Formatter {
    pieces: Vec<Piece>,
}

impl Formatter {
    fn new(root: &SyntaxNode) -> Formatter {
        let mut pieces = Vec::new();
        let mut gap_start = TextSize::new(0);
        let mut newlines = 0;
        for token in root
            .descendants_with_tokens()
            .filter_map(rowan::NodeOrToken::into_token)
        {
            if token.kind() == WHITESPACE {
                newlines += token.text().matches('\n').count();
                continue;
            }
            let end = token.text_range().end();
            pieces.push(Piece {
                token,
                gap_start,
                newlines,
            });
            gap_start = end;
            newlines = 0;
        }
        Formatter { pieces }
    }

    fn run(&self, text: &str) -> Vec<FormatEdit> {
        let mut edits = Vec::new();
        let mut stack: Vec<Open> = Vec::new();
        let mut col = 0usize;
        let mut line_indent = 0usize;
        for (i, piece) in self.pieces.iter().enumerate() {
            let t = &piece.token;
            let prev = i.checked_sub(1).map(|j| &self.pieces[j].token);
            let newlines = match prev {
                None => 0,
                Some(p) => self.newlines_before(p, t, piece.newlines),
            };
            let gap = if prev.is_none() {
                String::new()
            } else if newlines > 0 {
                let indent = self.line_indent(i, &mut stack);
                line_indent = indent;
                col = indent;
                let mut s = "\n".repeat(newlines);
                s.push_str(&" ".repeat(indent));
                s
            } else {
                if prev.is_some_and(|p| space_between(p, t)) {
                    col += 1;
                    " ".to_string()
                } else {
                    String::new()
                }
            };
            if let Some(top) = stack.last_mut()
                && top.align.is_none()
            {
                top.align = Some(if newlines > 0 {
                    top.line_indent + INDENT
                } else {
                    col
                });
            }
            push_edit(
                &mut edits,
                piece.gap_start,
                t.text_range().start(),
                &gap,
                text,
            );

            let mut tok_text = t.text();
            if is_line_comment(t) {
                let trimmed = tok_text.trim_end();
                if trimmed.len() < tok_text.len() {
                    let start = t.text_range().start() + TextSize::of(trimmed);
                    push_edit(&mut edits, start, t.text_range().end(), "", text);
                }
                tok_text = trimmed;
            }
            match tok_text.rfind('\n') {
                Some(nl) => col = tok_text[nl + 1..].chars().count(),
                None => col += tok_text.chars().count(),
            }
            if is_open_bracket(t) {
                stack.push(Open {
                    line_indent,
                    align: None,
                });
            } else if is_close_bracket(t) {
                stack.pop();
            }
        }
        let end = TextSize::of(text);
        let last = self
            .pieces
            .last()
            .map_or(TextSize::new(0), |p| p.token.text_range().end());
        let tail = if self.pieces.is_empty() { "" } else { "\n" };
        push_edit(&mut edits, last, end, tail, text);
        edits
    }

    /// How many line breaks go before `t` (0: it stays on the line of `p`).
    fn newlines_before(&self, p: &SyntaxToken, t: &SyntaxToken, source: usize) -> usize {
        if is_line_comment(p) {
            return source.clamp(1, 2);
        }
        if p.kind() != COMMENT && joins_previous(p, t) {
            return 0;
        }
        let cap = if is_block_brace(p, L_CURLY) || is_block_brace(t, R_CURLY) {
            1
        } else {
            2
        };
        if source > 0 {
            return source.min(cap);
        }
        if starts_line(t) { 1 } else { 0 }
    }

    /// The indentation of the line piece `i` starts.
    fn line_indent(&self, i: usize, stack: &mut [Open]) -> usize {
        let t = &self.pieces[i].token;
        if t.kind() == COMMENT {
            // A comment on its own line takes the indentation of the line after it
            // (inside a block that a `}` then closes, the block's).
            let next = self.pieces[i + 1..]
                .iter()
                .find(|p| p.token.kind() != COMMENT);
            return match next {
                None => 0,
                Some(next) => {
                    let n = &next.token;
                    if is_block_brace(n, R_CURLY) {
                        (level(n) + 1) * INDENT
                    } else if is_close_bracket(n) {
                        continuation(stack, n)
                    } else {
                        match head(n) {
                            Head::Level(l) => l * INDENT,
                            Head::Continuation => continuation(stack, n),
                        }
                    }
                }
            };
        }
        if is_close_bracket(t) {
            return stack.last().map_or(0, |o| o.line_indent);
        }
        match head(t) {
            Head::Level(l) => l * INDENT,
            Head::Continuation => continuation(stack, t),
        }
    }
}

/// The indentation of a line continuing a statement: after the innermost open
/// bracket, or one step past the statement.
fn continuation(stack: &mut [Open], t: &SyntaxToken) -> usize {
    match stack.last_mut() {
        Some(top) => *top.align.get_or_insert(top.line_indent + INDENT),
        None => (level(t) + 1) * INDENT,
    }
}

fn push_edit(edits: &mut Vec<FormatEdit>, start: TextSize, end: TextSize, new: &str, text: &str) {
    let old = text
        .get(usize::from(start)..usize::from(end))
        .unwrap_or_default();
    if old != new {
        edits.push(FormatEdit {
            range: TextRange::new(start, end),
            text: new.to_string(),
        });
    }
}

fn is_line_comment(t: &SyntaxToken) -> bool {
    t.kind() == COMMENT && t.text().starts_with("//")
}

fn parent_kind(t: &SyntaxToken) -> Option<SyntaxKind> {
    t.parent().map(|p| p.kind())
}

/// `t` is the brace `kind` of a statement block.
fn is_block_brace(t: &SyntaxToken, kind: SyntaxKind) -> bool {
    t.kind() == kind && parent_kind(t) == Some(BLOCK)
}

fn is_open_bracket(t: &SyntaxToken) -> bool {
    matches!(t.kind(), L_PAREN | L_BRACK) || (t.kind() == L_CURLY && parent_kind(t) != Some(BLOCK))
}

fn is_close_bracket(t: &SyntaxToken) -> bool {
    matches!(t.kind(), R_PAREN | R_BRACK) || (t.kind() == R_CURLY && parent_kind(t) != Some(BLOCK))
}

fn is_statement(kind: SyntaxKind) -> bool {
    matches!(
        kind,
        BLOCK
            | EXPR_STMT
            | EMPTY_STMT
            | IF_STMT
            | WHILE_STMT
            | DO_STMT
            | FOR_STMT
            | BREAK_STMT
            | CONTINUE_STMT
            | RETURN_STMT
            | ILLUMINANCE_STMT
            | ILLUMINATE_STMT
            | SOLAR_STMT
            | VAR_DECL
            | TYPEDEF
    )
}

fn is_control(kind: SyntaxKind) -> bool {
    matches!(
        kind,
        IF_STMT | WHILE_STMT | DO_STMT | FOR_STMT | ILLUMINANCE_STMT | ILLUMINATE_STMT | SOLAR_STMT
    )
}

/// The body of a control statement (not its braces-block, not an `else if`).
fn is_unbraced_body(node: &SyntaxNode) -> bool {
    let Some(parent) = node.parent() else {
        return false;
    };
    if !is_control(parent.kind()) || !is_statement(node.kind()) || node.kind() == BLOCK {
        return false;
    }
    !(node.kind() == IF_STMT && after_else(node))
}

/// `node` follows an `else` keyword.
fn after_else(node: &SyntaxNode) -> bool {
    let mut prev = node.prev_sibling_or_token();
    while let Some(el) = prev {
        match el.kind() {
            WHITESPACE | COMMENT => prev = el.prev_sibling_or_token(),
            kind => return kind == ELSE_KW,
        }
    }
    false
}

/// The block level of `t`: the blocks around it (a block's own braces are outside
/// it) and the unbraced bodies it is in.
fn level(t: &SyntaxToken) -> usize {
    let mut n = 0;
    let own_brace = matches!(t.kind(), L_CURLY | R_CURLY);
    let mut node = t.parent();
    let mut first = true;
    while let Some(cur) = node {
        if cur.kind() == BLOCK && !(first && own_brace) {
            n += 1;
        }
        if is_unbraced_body(&cur) {
            n += 1;
        }
        first = false;
        node = cur.parent();
    }
    n
}

/// The nodes `t` is the first token of, innermost first.
fn nodes_started_by(t: &SyntaxToken) -> impl Iterator<Item = SyntaxNode> + '_ {
    std::iter::successors(t.parent(), |n| n.parent())
        .take_while(move |n| n.first_token().as_ref() == Some(t))
}

/// Whether `t` at the start of a line is a structural start (a statement, an
/// item, a brace, `else`, `until`) or a continuation.
fn head(t: &SyntaxToken) -> Head {
    if matches!(t.kind(), ELSE_KW | UNTIL_KW)
        || is_block_brace(t, L_CURLY)
        || is_block_brace(t, R_CURLY)
    {
        return Head::Level(level(t));
    }
    let structural = nodes_started_by(t).any(|n| {
        let parent = n.parent().map(|p| p.kind());
        matches!(parent, Some(BLOCK | SOURCE_FILE)) || is_unbraced_body(&n)
    });
    if structural {
        Head::Level(level(t))
    } else {
        Head::Continuation
    }
}

/// A token that must start a line: the first of a statement in a block or of a
/// top-level item, a non-empty block's `}`, a function body's `{`, an `else` or
/// `until` after a body without braces.
fn starts_line(t: &SyntaxToken) -> bool {
    if is_block_brace(t, R_CURLY) {
        return !block_is_empty(t.parent().as_ref());
    }
    if is_block_brace(t, L_CURLY) {
        return t.parent().and_then(|b| b.parent()).map(|f| f.kind()) == Some(FUNCTION);
    }
    if matches!(t.kind(), ELSE_KW | UNTIL_KW) {
        // after a body without braces (`if (c) x = 1; else …`)
        let body = t.prev_sibling_or_token();
        let body = std::iter::successors(body, |el| el.prev_sibling_or_token())
            .find(|el| !el.kind().is_trivia());
        return body.is_some_and(|b| b.kind() != BLOCK);
    }
    nodes_started_by(t).any(|n| matches!(n.parent().map(|p| p.kind()), Some(BLOCK | SOURCE_FILE)))
}

fn block_is_empty(block: Option<&SyntaxNode>) -> bool {
    block.is_some_and(|b| {
        b.children_with_tokens()
            .all(|el| matches!(el.kind(), L_CURLY | R_CURLY | WHITESPACE))
    })
}

/// `t` goes on the line of `p`, whatever the source had: a statement's `{` after
/// its header, `else` and `until` after a `}`, `if` after `else`, the `}` of an
/// empty block.
fn joins_previous(p: &SyntaxToken, t: &SyntaxToken) -> bool {
    if is_block_brace(t, L_CURLY) {
        // A control statement's body block; a function's body or a block standing
        // as a statement starts its line.
        let owner = t.parent().and_then(|b| b.parent()).map(|f| f.kind());
        return owner.is_some_and(is_control);
    }
    if is_block_brace(t, R_CURLY) {
        return block_is_empty(t.parent().as_ref());
    }
    if matches!(t.kind(), ELSE_KW | UNTIL_KW) {
        return is_block_brace(p, R_CURLY);
    }
    if t.kind() == IF_KW && p.kind() == ELSE_KW {
        return true;
    }
    false
}

/// The direct operator token of an operator node (`BIN_EXPR`, `CONDITIONAL_EXPR`,
/// `PREFIX_EXPR`, `POSTFIX_EXPR`), as that node's kind.
fn operator_of(t: &SyntaxToken) -> Option<SyntaxKind> {
    let kind = parent_kind(t)?;
    matches!(
        kind,
        BIN_EXPR | CONDITIONAL_EXPR | PREFIX_EXPR | POSTFIX_EXPR
    )
    .then_some(kind)
}

/// Whether a space separates `p` and `t` on one line.
fn space_between(p: &SyntaxToken, t: &SyntaxToken) -> bool {
    let wanted = wants_space(p, t);
    // Never glue two tokens into a different one (`- -x` is not `--x`).
    wanted || glues(p.text(), t.text())
}

fn wants_space(p: &SyntaxToken, t: &SyntaxToken) -> bool {
    if p.kind() == COMMENT || t.kind() == COMMENT {
        return true;
    }
    let in_fixed = |x: &SyntaxToken| parent_kind(x) == Some(FIXED_TYPE);
    if in_fixed(t) && matches!(t.kind(), LT | GT | COMMA) {
        return false;
    }
    if in_fixed(p) && matches!(p.kind(), LT | COMMA) {
        return false;
    }
    if matches!(t.kind(), R_PAREN | R_BRACK | COMMA | SEMICOLON) {
        return false;
    }
    if matches!(p.kind(), L_PAREN | L_BRACK) {
        return false;
    }
    if p.kind() == L_CURLY && parent_kind(p) == Some(INLINE_ARRAY) {
        return false;
    }
    if t.kind() == R_CURLY && parent_kind(t) == Some(INLINE_ARRAY) {
        return false;
    }
    if t.kind() == L_BRACK {
        return false;
    }
    if operator_of(p) == Some(PREFIX_EXPR) {
        return false;
    }
    if is_block_brace(p, L_CURLY) && is_block_brace(t, R_CURLY) {
        return false;
    }
    if t.kind() == L_PAREN {
        return !matches!(parent_kind(t), Some(ARG_LIST | PARAM_LIST));
    }
    if matches!(p.kind(), COMMA | SEMICOLON) {
        return true;
    }
    match operator_of(p) {
        Some(PREFIX_EXPR) => return false,
        Some(BIN_EXPR | CONDITIONAL_EXPR) => return true,
        _ => {}
    }
    match operator_of(t) {
        Some(POSTFIX_EXPR) => return false,
        Some(BIN_EXPR | CONDITIONAL_EXPR) => return true,
        _ => {}
    }
    if p.kind() == R_PAREN && parent_kind(p) == Some(CAST_EXPR) {
        return false;
    }
    true
}

/// Whether `a` written right before `b` lexes as something other than those two tokens.
fn glues(a: &str, b: &str) -> bool {
    let joined = format!("{a}{b}");
    let (tokens, _) = lexer::tokenize(&joined);
    !(tokens.len() == 2 && usize::from(tokens[0].len) == a.len())
}
