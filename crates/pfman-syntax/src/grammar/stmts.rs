//! Statements: blocks, declarations, expression statements, control flow and
//! the shading statements, with their recovery at a missing `;`.

use super::*;

/// Tokens that begin a statement by themselves (besides types and expressions).
const STMT_START: TokenSet = STMT_KEYWORDS.union(TokenSet::new(&[L_CURLY, SEMICOLON]));

/// Keywords that begin a statement or a clause of one (`else`, `until`).
const STMT_OR_CLAUSE_KEYWORDS: TokenSet = STMT_KEYWORDS.union(TokenSet::new(&[ELSE_KW, UNTIL_KW]));

/// Where a required statement is missing: the end of its block, or the next clause.
const NO_BODY: TokenSet = TokenSet::new(&[R_CURLY, EOF, ELSE_KW, UNTIL_KW]);

const BLOCK_END: TokenSet = TokenSet::new(&[R_CURLY, EOF]);

/// Where skipping after a missing `;` stops.
const SEMI_RECOVERY: TokenSet = TokenSet::new(&[SEMICOLON, R_CURLY, L_CURLY, EOF]);

pub(super) fn block(p: &mut Parser) {
    let m = p.start();
    p.bump(); // {
    if enter(p) {
        loop {
            if p.at(R_CURLY) || p.at(EOF) {
                break;
            }
            if at_function_start(p) {
                p.error_after(
                    codes::EXPECTED_R_CURLY,
                    "expected '}' before the next function".to_string(),
                    "function definitions cannot be nested: close the block of this function with '}'",
                );
                m.complete(p, BLOCK);
                leave(p);
                return;
            }
            if (p.at(ELSE_KW) && p.then_depth > 0) || (p.at(UNTIL_KW) && p.do_depth > 0) {
                p.error_after(
                    codes::EXPECTED_R_CURLY,
                    format!("expected '}}' before {}", p.found()),
                    "close the block with '}'",
                );
                m.complete(p, BLOCK);
                leave(p);
                return;
            }
            let before = p.token_pos();
            stmt(p);
            if p.token_pos() == before {
                let e = p.start();
                p.bump();
                e.complete(p, ERROR);
            }
        }
        leave(p);
    }
    if !p.eat(R_CURLY) {
        p.error_after(
            codes::EXPECTED_R_CURLY,
            format!("expected '}}' to close the block, found {}", p.found()),
            "add '}' at the end of the block",
        );
    }
    m.complete(p, BLOCK);
}

pub(super) fn at_stmt_start(p: &Parser) -> bool {
    p.at_any(STMT_START) || at_type_start(p, 0) || at_expr_start(p)
}

pub(super) fn stmt(p: &mut Parser) {
    if !enter(p) {
        if p.at(SEMICOLON) {
            p.bump();
        }
        return;
    }
    match p.current() {
        L_CURLY => block(p),
        IF_KW => if_stmt(p),
        WHILE_KW => while_stmt(p),
        DO_KW => do_stmt(p),
        FOR_KW => for_stmt(p),
        BREAK_KW => jump_stmt(p, BREAK_STMT, "'break'"),
        CONTINUE_KW => jump_stmt(p, CONTINUE_STMT, "'continue'"),
        RETURN_KW => return_stmt(p),
        ILLUMINANCE_KW => shading_stmt(p, ILLUMINANCE_STMT),
        ILLUMINATE_KW => shading_stmt(p, ILLUMINATE_STMT),
        SOLAR_KW => shading_stmt(p, SOLAR_STMT),
        TYPEDEF_KW => typedef(p),
        SEMICOLON => {
            let m = p.start();
            p.bump();
            m.complete(p, EMPTY_STMT);
        }
        ELSE_KW | UNTIL_KW => {
            let (kw, owner) = if p.at(ELSE_KW) {
                ("else", "if")
            } else {
                ("until", "do")
            };
            p.error_here(
                codes::DANGLING_KEYWORD,
                format!("'{kw}' without a matching '{owner}'"),
                "remove it, or check the braces of the statement before it",
            );
            let m = p.start();
            p.bump();
            m.complete(p, ERROR);
        }
        _ if at_type_start(p, 0) || at_unknown_type(p, 0) => {
            let m = p.start();
            type_ref(p);
            let named = declarators(p, true, "declaration");
            expect_semi_or_recover(p, "after the declaration", named);
            m.complete(p, VAR_DECL);
        }
        _ if at_expr_start(p) => {
            let m = p.start();
            expr(p);
            expect_semi(p, "after the expression");
            m.complete(p, EXPR_STMT);
        }
        _ => {
            p.error_here(
                codes::EXPECTED_STMT,
                format!("expected a statement, found {}", p.found()),
                "remove it, or check for a missing '(' or '{' before it",
            );
            let m = p.start();
            p.bump();
            m.complete(p, ERROR);
        }
    }
    leave(p);
}

/// `;` ends the statement. If it is missing: one error; then, if what follows
/// cannot go on parsing (a stray `)` or `]`), it is skipped up to the next `;`.
pub(super) fn expect_semi(p: &mut Parser, after: &str) {
    expect_semi_or_recover(p, after, true);
}

/// As [`expect_semi`]; with `report` false (an error was just reported in this
/// statement) a missing `;` only recovers, silently.
pub(super) fn expect_semi_or_recover(p: &mut Parser, after: &str, report: bool) {
    if p.eat(SEMICOLON) {
        return;
    }
    if report {
        p.error_after(
            codes::EXPECTED_SEMICOLON,
            format!("expected ';' {after}, found {}", p.found()),
            "add ';' here to end the statement",
        );
    }
    if !at_stmt_start(p) && !at_stmt_keyword(p) && !p.at_any(BLOCK_END) {
        let m = p.start();
        while !p.at_any(SEMI_RECOVERY) && !at_stmt_keyword(p) {
            p.bump();
        }
        p.eat(SEMICOLON);
        m.complete(p, ERROR);
    }
}

pub(super) fn at_stmt_keyword(p: &Parser) -> bool {
    p.at_any(STMT_OR_CLAUSE_KEYWORDS) || at_item_start(p)
}

/// A statement is required here (the body of `if`, `while`, …).
pub(super) fn body_stmt(p: &mut Parser, after: &str) {
    if p.at_any(NO_BODY) {
        p.error_after(
            codes::EXPECTED_STMT,
            format!("expected a statement {after}, found {}", p.found()),
            "write the statement, or ';' for an empty one",
        );
        return;
    }
    if at_function_start(p) {
        p.error_after(
            codes::EXPECTED_STMT,
            format!("expected a statement {after}, found the start of a function"),
            "write the statement, or ';' for an empty one",
        );
        return;
    }
    stmt(p);
}

/// `( expr )` after `if`, `while`, `until`.
pub(super) fn paren_condition(p: &mut Parser, after: &str) {
    let open = p.eat(L_PAREN);
    if !open {
        p.error_after(
            codes::EXPECTED_L_PAREN,
            format!("expected '(' after {after}, found {}", p.found()),
            "put the condition in parentheses",
        );
    }
    if at_expr_start(p) && !at_block_brace(p) {
        expr(p);
    } else {
        p.error_here(
            codes::EXPECTED_EXPR,
            format!("expected a condition after {after}, found {}", p.found()),
            "write the condition in parentheses, as in 'if (x > 0)'",
        );
    }
    if open && !p.eat(R_PAREN) {
        p.error_after(
            codes::EXPECTED_R_PAREN,
            format!("expected ')' after the condition, found {}", p.found()),
            "add ')' to close the condition",
        );
    }
}

pub(super) fn if_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // if
    paren_condition(p, "'if'");
    p.then_depth += 1;
    body_stmt(p, "after 'if (…)'");
    p.then_depth -= 1;
    if p.eat(ELSE_KW) {
        body_stmt(p, "after 'else'");
    }
    m.complete(p, IF_STMT);
}

pub(super) fn while_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // while
    paren_condition(p, "'while'");
    body_stmt(p, "after 'while (…)'");
    m.complete(p, WHILE_STMT);
}

pub(super) fn do_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // do
    p.do_depth += 1;
    body_stmt(p, "after 'do'");
    p.do_depth -= 1;
    if p.eat(UNTIL_KW) {
        paren_condition(p, "'until'");
        expect_semi(p, "after 'do … until (…)'");
    } else {
        p.error_after(
            codes::EXPECTED_TOKEN,
            format!(
                "expected 'until' after the body of 'do', found {}",
                p.found()
            ),
            "a do loop is written 'do statement until (condition);'",
        );
    }
    m.complete(p, DO_STMT);
}

pub(super) fn for_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // for
    let open = p.eat(L_PAREN);
    if !open {
        p.error_after(
            codes::EXPECTED_L_PAREN,
            format!("expected '(' after 'for', found {}", p.found()),
            "write 'for (init; condition; step)'",
        );
    }
    for (i, part) in ["initialization", "condition"].iter().enumerate() {
        if i == 0 && at_type_start(p, 0) {
            for_init_decl(p);
        } else if !p.at(SEMICOLON) && at_expr_start(p) && !at_block_brace(p) {
            expr(p);
        }
        if !p.eat(SEMICOLON) {
            p.error_after(
                codes::EXPECTED_SEMICOLON,
                format!(
                    "expected ';' after the {part} of 'for', found {}",
                    p.found()
                ),
                "a for loop is written 'for (init; condition; step)'",
            );
            if i == 1 || !at_expr_start(p) {
                break;
            }
        }
    }
    if !p.at(R_PAREN) && at_expr_start(p) && !at_block_brace(p) {
        expr(p);
    }
    if open && !p.eat(R_PAREN) {
        p.error_after(
            codes::EXPECTED_R_PAREN,
            format!("expected ')' after the step of 'for', found {}", p.found()),
            "add ')' to close 'for (…)'",
        );
    }
    body_stmt(p, "after 'for (…)'");
    m.complete(p, FOR_STMT);
}

/// `for (float i = 0; …)`: C99 style, not pfman (the initialization is an
/// expression). Parsed as a declaration (without its `;`) with one error, so the
/// rest of the loop parses.
pub(super) fn for_init_decl(p: &mut Parser) {
    let start = p.current_range().start();
    let m = p.start();
    type_ref(p);
    let _named = declarators(p, true, "declaration");
    m.complete(p, VAR_DECL);
    let end = p.after_prev().end().max(start);
    p.push_error(
        crate::SyntaxError::new(
            codes::EXPECTED_EXPR,
            "expected an expression as the initialization of 'for', found a declaration",
            rowan::TextRange::new(start, end),
        )
        .with_help("declare the variable before the loop: 'float i; for (i = 0; …)'"),
    );
}

pub(super) fn jump_stmt(p: &mut Parser, kind: SyntaxKind, what: &str) {
    let m = p.start();
    p.bump();
    expect_semi(p, &format!("after {what}"));
    m.complete(p, kind);
}

pub(super) fn return_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // return
    if !p.at(SEMICOLON) && at_expr_start(p) {
        expr(p);
    }
    expect_semi(p, "after 'return'");
    m.complete(p, RETURN_STMT);
}

/// `illuminance (…) stmt`, `illuminate (…) stmt`, `solar (…) stmt`.
pub(super) fn shading_stmt(p: &mut Parser, kind: SyntaxKind) {
    let m = p.start();
    p.bump();
    let (name, allowed, forms): (&str, &[usize], &str) = match kind {
        ILLUMINANCE_STMT => (
            "illuminance",
            &[0, 1, 3],
            "'illuminance ()', 'illuminance (position)' or 'illuminance (position, axis, angle)'",
        ),
        ILLUMINATE_STMT => (
            "illuminate",
            &[1, 3],
            "'illuminate (position)' or 'illuminate (position, axis, angle)'",
        ),
        _ => ("solar", &[0, 2], "'solar ()' or 'solar (axis, angle)'"),
    };
    if p.at(L_PAREN) {
        let start = p.current_range().start();
        let (n, closed) = arg_list(p);
        // Without its `)` the count is unknown: one error about the `)` is enough.
        if closed && !allowed.contains(&n) {
            let end = p.after_prev().end();
            let range = rowan::TextRange::new(start, end.max(start));
            p.push_error(
                crate::SyntaxError::new(
                    codes::SHADING_STMT_ARITY,
                    format!(
                        "'{name}' takes {} arguments, but {n} {} given",
                        list_counts(allowed),
                        if n == 1 { "was" } else { "were" }
                    ),
                    range,
                )
                .with_help(format!("write {forms}")),
            );
        }
    } else {
        p.error_after(
            codes::EXPECTED_L_PAREN,
            format!("expected '(' after '{name}', found {}", p.found()),
            &format!("write {forms}"),
        );
    }
    body_stmt(p, &format!("after '{name} (…)'"));
    m.complete(p, kind);
}

pub(super) fn list_counts(allowed: &[usize]) -> String {
    let words: Vec<String> = allowed.iter().map(usize::to_string).collect();
    match words.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        Some((last, _)) => last.clone(),
        None => String::new(),
    }
}
