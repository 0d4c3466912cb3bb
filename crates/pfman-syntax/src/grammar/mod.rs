//! The pfman grammar, as recursive descent over [`Parser`].
//!
//! Items: typedefs, functions (definitions and prototypes, `extern "C"`), and
//! global declarations. Statements: blocks, declarations, expression statements,
//! `if`/`else`, `while`, `do … until (…);`, `for`, `break`, `continue`, `return`,
//! `illuminance`, `illuminate`, `solar`. Expressions: Figure 1 with the
//! precedence of docs/language.md's operator table (tightest first):
//! postfix `++ -- [] ()`; prefix `++ -- - !` and casts (one right-associative
//! level); `^`; `* / %`; `+ -`; `&`; `|`; `<< >>`; `< <= >= >`; `== !=`; `&&`;
//! `||`; `?:` (right); `= += -= *= /= ^= %=` (right); `,`.
//!
//! Recovery: a missing `;`, `)`, `]` or `}` is reported once where it belongs and
//! parsing goes on; a block stops at the start of the next function (functions do
//! not nest); garbage between items becomes an `ERROR` node. Nesting (operator
//! chains included) is capped at [`DEPTH_LIMIT`]: past it, the rest of the
//! construct is kept flat in an `ERROR` node with one error.
//!
//! Layout: `items.rs`, `types.rs`, `stmts.rs`, `exprs.rs`, one function per
//! construct; the token sets they test are [`TokenSet`] constants, named once.

mod exprs;
mod items;
mod stmts;
mod types;

use self::{exprs::*, items::*, stmts::*, types::*};
use crate::SyntaxKind::{self, *};
use crate::error::codes;
use crate::parser::{CompletedMarker, DEPTH_LIMIT, Parser};
use crate::syntax_kind::{ATTRIBUTE_KEYWORDS, SHADING_KEYWORDS};
use crate::token_set::TokenSet;

/// The keywords that start a statement (other than a declaration).
const STMT_KEYWORDS: TokenSet = TokenSet::new(&[
    IF_KW,
    WHILE_KW,
    DO_KW,
    FOR_KW,
    BREAK_KW,
    CONTINUE_KW,
    RETURN_KW,
    ILLUMINANCE_KW,
    ILLUMINATE_KW,
    SOLAR_KW,
    TYPEDEF_KW,
]);

pub(crate) fn source_file(p: &mut Parser) {
    let m = p.start();
    while !p.at(EOF) {
        let before = p.token_pos();
        item(p);
        if p.token_pos() == before {
            // Nothing consumed: never loop; keep the token in an error node.
            let e = p.start();
            p.bump();
            e.complete(p, ERROR);
        }
    }
    m.complete(p, SOURCE_FILE);
}

/// A top-level function's body block alone (the parser at its `{`, in the
/// state `item` leaves it in there), for `crate::reparse`.
pub(crate) fn function_body(p: &mut Parser) {
    block(p);
}

/// Enters one nesting level; past the limit, reports it, keeps the rest of the
/// construct flat in an `ERROR` node and returns false.
fn enter(p: &mut Parser) -> bool {
    p.depth += 1;
    if p.depth <= DEPTH_LIMIT {
        return true;
    }
    p.depth -= 1;
    p.error_here(
        codes::TOO_DEEP,
        format!(
            "nesting too deep: more than {DEPTH_LIMIT} levels of statements, blocks or expressions"
        ),
        "split the expression or statement into smaller parts with local variables or functions",
    );
    skip_nested(p);
    false
}

fn leave(p: &mut Parser) {
    p.depth = p.depth.saturating_sub(1);
}

/// Consumes, flat, everything up to the end of the enclosing construct: the next
/// unmatched closing bracket, or a `;` outside braces (a `;` inside parentheses
/// is taken as the end of a statement whose `)` is missing).
fn skip_nested(p: &mut Parser) {
    let m = p.start();
    let mut parens = 0usize;
    let mut braces = 0usize;
    loop {
        match p.current() {
            EOF => break,
            L_PAREN | L_BRACK => parens += 1,
            L_CURLY => braces += 1,
            R_PAREN | R_BRACK => {
                if parens == 0 {
                    break;
                }
                parens -= 1;
            }
            R_CURLY => {
                if braces == 0 {
                    break;
                }
                braces -= 1;
            }
            SEMICOLON if braces == 0 => break,
            _ => {}
        }
        p.bump();
    }
    m.complete(p, ERROR);
}
