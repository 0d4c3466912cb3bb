//! Expressions: precedence climbing over the infix table, prefix operators and
//! casts, postfix operators, primaries and inline arrays.

use super::*;

pub(super) const PREC_COMMA: u8 = 1;
pub(super) const PREC_ASSIGN: u8 = 2;
pub(super) const PREC_TERNARY: u8 = 3;
pub(super) const PREC_BITOR: u8 = 9;

/// Tokens that begin an expression (besides a soft keyword used as a name).
const EXPR_START: TokenSet = TokenSet::new(&[
    INT_NUMBER,
    FLOAT_NUMBER,
    STRING,
    EINSTEIN,
    IDENT,
    L_PAREN,
    L_CURLY,
    PLUS2,
    MINUS2,
    MINUS,
    BANG,
]);

/// Prefix operators.
const PREFIX_OPS: TokenSet = TokenSet::new(&[PLUS2, MINUS2, MINUS, BANG]);

/// Postfix operators, and those of them that open a group (an index `[…]`, the
/// arguments `(…)`).
const POSTFIX_OPS: TokenSet = TokenSet::new(&[PLUS2, MINUS2, L_BRACK, L_PAREN]);
const POSTFIX_GROUPS: TokenSet = TokenSet::new(&[L_BRACK, L_PAREN]);

const LITERALS: TokenSet = TokenSet::new(&[INT_NUMBER, FLOAT_NUMBER, STRING]);

/// Inside braces, what makes them a block: a `;` or a statement keyword.
const BLOCK_MARKERS: TokenSet = STMT_KEYWORDS.union(TokenSet::new(&[SEMICOLON]));

/// Keywords that read like ordinary words (`light`, `image`, `unit`, …).
const SOFT_KEYWORDS: TokenSet = SHADING_KEYWORDS.union(ATTRIBUTE_KEYWORDS);

/// What may follow a soft keyword used as a name (besides an infix operator).
const AFTER_NAME_IN_EXPR: TokenSet =
    TokenSet::new(&[SEMICOLON, R_PAREN, R_BRACK, R_CURLY, PLUS2, MINUS2, COLON]);

/// (precedence, right-associative) of an infix operator.
pub(super) fn infix(kind: SyntaxKind) -> Option<(u8, bool)> {
    let r = match kind {
        COMMA => (PREC_COMMA, false),
        k if k.is_assignment_op() => (PREC_ASSIGN, true),
        QUESTION => (PREC_TERNARY, true),
        PIPE2 => (4, false),
        AMP2 => (5, false),
        EQ2 | NEQ => (6, false),
        LT | LTEQ | GT | GTEQ => (7, false),
        SHL | SHR => (8, false),
        PIPE => (PREC_BITOR, false),
        AMP => (10, false),
        PLUS | MINUS => (11, false),
        STAR | SLASH | PERCENT => (12, false),
        CARET => (13, false),
        _ => return None,
    };
    Some(r)
}

pub(super) fn at_expr_start(p: &Parser) -> bool {
    at_soft_keyword_name(p, 0) || p.at_any(EXPR_START)
}

/// A `{` that opens a block rather than an inline array: its braces hold a `;`
/// (or a statement keyword) before they close, and no unmatched `)`. Inline
/// arrays never hold a `;`.
pub(super) fn at_block_brace(p: &Parser) -> bool {
    if !p.at(L_CURLY) {
        return false;
    }
    let mut depth = 0usize;
    let mut parens = 0usize;
    let mut i = 0;
    loop {
        match p.nth(i) {
            L_CURLY => depth += 1,
            R_CURLY => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return false;
                }
            }
            L_PAREN => parens += 1,
            // An unmatched ')' inside: an inline array argument missing its '}'.
            R_PAREN if parens == 0 => return false,
            R_PAREN => parens -= 1,
            k if BLOCK_MARKERS.contains(k) => return true,
            EOF => return false,
            _ => {}
        }
        i += 1;
    }
}

/// A full expression, comma operator included.
pub(super) fn expr(p: &mut Parser) -> Option<CompletedMarker> {
    expr_bp(p, PREC_COMMA)
}

/// An assignment expression: arguments, initializers, defaults, array elements.
pub(super) fn expr_no_comma(p: &mut Parser) -> Option<CompletedMarker> {
    expr_bp(p, PREC_ASSIGN)
}

pub(super) fn expr_bp(p: &mut Parser, min_prec: u8) -> Option<CompletedMarker> {
    if !enter(p) {
        return None;
    }
    let r = expr_bp_inner(p, min_prec);
    leave(p);
    r
}

pub(super) fn expr_bp_inner(p: &mut Parser, min_prec: u8) -> Option<CompletedMarker> {
    let mut lhs = unary(p)?;
    let mut chain = 0usize;
    while let Some((prec, right)) = infix(p.current()) {
        if prec < min_prec {
            break;
        }
        chain += 1;
        if p.depth + chain > DEPTH_LIMIT {
            flat_rest(p, lhs, min_prec);
            return Some(lhs);
        }
        let m = lhs.precede(p);
        p.bump(); // operator
        if prec == PREC_TERNARY {
            if at_expr_start(p) {
                expr(p);
            } else {
                p.error_here(
                    codes::EXPECTED_EXPR,
                    format!("expected an expression after '?', found {}", p.found()),
                    "a conditional is written 'condition ? a : b'",
                );
            }
            if p.eat(COLON) {
                operand(p, prec, right);
            } else {
                p.error_after(
                    codes::EXPECTED_TOKEN,
                    format!(
                        "expected ':' in the conditional expression, found {}",
                        p.found()
                    ),
                    "a conditional is written 'condition ? a : b'",
                );
            }
            lhs = m.complete(p, CONDITIONAL_EXPR);
        } else {
            operand(p, prec, right);
            lhs = m.complete(p, BIN_EXPR);
        }
    }
    Some(lhs)
}

pub(super) fn operand(p: &mut Parser, prec: u8, right: bool) {
    let next = if right { prec } else { prec + 1 };
    if at_expr_start(p) {
        expr_bp(p, next);
    } else {
        p.error_here(
            codes::EXPECTED_EXPR,
            format!(
                "expected an expression after the operator, found {}",
                p.found()
            ),
            "write the missing operand",
        );
    }
}

/// Past the depth limit in an operator chain: one error, and the rest of the
/// chain as flat operators and operands in an `ERROR` node.
pub(super) fn flat_rest(p: &mut Parser, lhs: CompletedMarker, min_prec: u8) {
    p.error_here(
        codes::TOO_DEEP,
        format!("expression too long: more than {DEPTH_LIMIT} nested operators"),
        "split the expression into parts stored in local variables",
    );
    let m = lhs.precede(p);
    loop {
        let cont = match infix(p.current()) {
            Some((prec, _)) => prec >= min_prec,
            None => p.at(COLON),
        };
        if !cont {
            break;
        }
        p.bump();
        if at_expr_start(p) {
            let before = p.token_pos();
            // Operands at prefix level: bounded by the depth limit themselves.
            unary(p);
            if p.token_pos() == before {
                break;
            }
        }
    }
    m.complete(p, ERROR);
}

pub(super) fn at_cast(p: &Parser) -> bool {
    p.at(L_PAREN) && at_type_start(p, 1)
}

/// Prefix operators and casts (one right-associative level), then postfix.
pub(super) fn unary(p: &mut Parser) -> Option<CompletedMarker> {
    if !enter(p) {
        return None;
    }
    let r = match p.current() {
        k if PREFIX_OPS.contains(k) => {
            let m = p.start();
            p.bump();
            prefix_operand(p);
            Some(m.complete(p, PREFIX_EXPR))
        }
        L_PAREN if at_cast(p) => {
            let m = p.start();
            p.bump(); // (
            type_ref(p);
            if !p.eat(R_PAREN) {
                p.error_after(
                    codes::EXPECTED_R_PAREN,
                    format!(
                        "expected ')' after the type of the cast, found {}",
                        p.found()
                    ),
                    "a cast is written '(type) expression'",
                );
            }
            prefix_operand(p);
            Some(m.complete(p, CAST_EXPR))
        }
        _ => postfix(p),
    };
    leave(p);
    r
}

pub(super) fn prefix_operand(p: &mut Parser) {
    if at_expr_start(p) {
        unary(p);
    } else {
        p.error_here(
            codes::EXPECTED_EXPR,
            format!("expected an expression, found {}", p.found()),
            "write the operand",
        );
    }
}

pub(super) fn postfix(p: &mut Parser) -> Option<CompletedMarker> {
    let mut lhs = primary(p)?;
    let mut chain = 0usize;
    loop {
        let kind = p.current();
        if !POSTFIX_OPS.contains(kind) {
            break;
        }
        chain += 1;
        if p.depth + chain > DEPTH_LIMIT {
            p.error_here(
                codes::TOO_DEEP,
                format!("expression too long: more than {DEPTH_LIMIT} nested postfix operators"),
                "split the expression into parts stored in local variables",
            );
            let m = lhs.precede(p);
            while p.at_any(POSTFIX_OPS) {
                if p.at_any(POSTFIX_GROUPS) {
                    skip_group_flat(p);
                } else {
                    p.bump();
                }
            }
            m.complete(p, ERROR);
            return Some(lhs);
        }
        let m = lhs.precede(p);
        match kind {
            PLUS2 | MINUS2 => {
                p.bump();
                lhs = m.complete(p, POSTFIX_EXPR);
            }
            L_BRACK => {
                p.bump();
                if at_expr_start(p) {
                    expr(p);
                } else {
                    p.error_here(
                        codes::EXPECTED_EXPR,
                        format!("expected an index, found {}", p.found()),
                        "write the index between '[' and ']'",
                    );
                }
                if !p.eat(R_BRACK) {
                    p.error_after(
                        codes::EXPECTED_R_BRACK,
                        format!("expected ']' to close the index, found {}", p.found()),
                        "add ']' after the index",
                    );
                }
                lhs = m.complete(p, INDEX_EXPR);
            }
            _ => {
                arg_list(p);
                lhs = m.complete(p, CALL_EXPR);
            }
        }
    }
    Some(lhs)
}

/// Bumps a bracketed group `( … )` / `[ … ]` without nesting nodes.
pub(super) fn skip_group_flat(p: &mut Parser) {
    let mut balance = 0usize;
    loop {
        match p.current() {
            EOF => return,
            L_PAREN | L_BRACK | L_CURLY => balance += 1,
            R_PAREN | R_BRACK | R_CURLY => {
                balance = balance.saturating_sub(1);
                if balance == 0 {
                    p.bump();
                    return;
                }
            }
            _ => {}
        }
        p.bump();
    }
}

/// `( expr, … )`: returns the number of arguments and whether the `)` was there.
pub(super) fn arg_list(p: &mut Parser) -> (usize, bool) {
    let m = p.start();
    p.bump(); // (
    let mut n = 0;
    loop {
        if p.at(R_PAREN) || !at_expr_start(p) || at_block_brace(p) {
            break;
        }
        expr_no_comma(p);
        n += 1;
        if !p.eat(COMMA) {
            break;
        }
    }
    let closed = p.eat(R_PAREN);
    if !closed {
        p.error_after(
            codes::EXPECTED_R_PAREN,
            format!(
                "expected ')' to close the argument list, found {}",
                p.found()
            ),
            "add ')' after the last argument",
        );
    }
    m.complete(p, ARG_LIST);
    (n, closed)
}

pub(super) fn primary(p: &mut Parser) -> Option<CompletedMarker> {
    let kind = match p.current() {
        k if LITERALS.contains(k) => LITERAL,
        EINSTEIN => EINSTEIN_INDEX,
        IDENT => NAME_REF,
        _ if at_soft_keyword_name(p, 0) => {
            keyword_as_name_error(p);
            NAME_REF
        }
        L_PAREN => {
            let m = p.start();
            p.bump();
            if at_expr_start(p) {
                if p.parens_without_comma {
                    expr_no_comma(p);
                } else {
                    expr(p);
                }
            } else {
                p.error_here(
                    codes::EXPECTED_EXPR,
                    format!("expected an expression after '(', found {}", p.found()),
                    "write an expression between the parentheses",
                );
            }
            if !p.eat(R_PAREN) {
                p.error_after(
                    codes::EXPECTED_R_PAREN,
                    format!("expected ')' to close '(', found {}", p.found()),
                    "add ')' to close the parenthesis",
                );
            }
            return Some(m.complete(p, PAREN_EXPR));
        }
        L_CURLY => return Some(inline_array(p)),
        _ => {
            p.error_here(
                codes::EXPECTED_EXPR,
                format!("expected an expression, found {}", p.found()),
                "write an expression here",
            );
            return None;
        }
    };
    let m = p.start();
    p.bump();
    Some(m.complete(p, kind))
}

pub(super) fn inline_array(p: &mut Parser) -> CompletedMarker {
    let m = p.start();
    p.bump(); // {
    loop {
        if p.at(R_CURLY) || !at_expr_start(p) {
            break;
        }
        expr_no_comma(p);
        if !p.eat(COMMA) {
            break;
        }
    }
    if !p.eat(R_CURLY) {
        p.error_after(
            codes::EXPECTED_R_CURLY,
            format!(
                "expected '}}' to close the inline array, found {}",
                p.found()
            ),
            "add '}' after the last element",
        );
    }
    m.complete(p, INLINE_ARRAY)
}

/// Keywords that read like ordinary words (`light`, `image`, `unit`, …), used
/// as a name in an expression: followed by an operator or a closer rather than
/// by a declared name.
pub(super) fn at_soft_keyword_name(p: &Parser, n: usize) -> bool {
    if !SOFT_KEYWORDS.contains(p.nth(n)) {
        return false;
    }
    let mut next = p.nth(n + 1);
    if next == L_BRACK {
        // `image[0] = …` indexes a name; `image[3] x` would be a type.
        let mut i = n + 1;
        while p.nth(i) == L_BRACK {
            i = skip_ahead(p, i, L_BRACK, R_BRACK_SET);
        }
        next = p.nth(i);
        return next != IDENT && !next.is_keyword();
    }
    infix(next).is_some() || AFTER_NAME_IN_EXPR.contains(next)
}
