//! Types: qualifiers, base types, `fixed<size, exponent>`, array dimensions,
//! and the lookahead that tells a type from an expression.

use super::*;

/// What closes `fixed<…>`: `>`, or `>>` and `>=` with the `>` glued on.
pub(super) const FIXED_CLOSERS: TokenSet = TokenSet::new(&[GT, SHR, GTEQ]);
const GLUED_CLOSERS: TokenSet = TokenSet::new(&[SHR, GTEQ]);

pub(super) const R_BRACK_SET: TokenSet = TokenSet::new(&[R_BRACK]);

/// Where a bounded lookahead gives up: the end of a statement or a block.
const LOOKAHEAD_STOP: TokenSet = TokenSet::new(&[SEMICOLON, L_CURLY, R_CURLY, EOF]);

/// Whether the `n`th token ahead can begin a type.
pub(super) fn at_type_start(p: &Parser, n: usize) -> bool {
    let k = p.nth(n);
    if at_soft_keyword_name(p, n) {
        return false;
    }
    k.is_type_qualifier()
        || k.is_base_type_keyword()
        || k == FIXED_KW
        || (k == IDENT && p.nth_is_type_name(n))
}

/// qualifiers* base dims*. Returns false (consuming nothing) if no type starts here.
pub(super) fn type_ref(p: &mut Parser) -> bool {
    if !at_type_start(p, 0) && !at_unknown_type(p, 0) {
        return false;
    }
    let m = p.start();
    while p.current().is_type_qualifier() {
        p.bump();
    }
    match p.current() {
        FIXED_KW => fixed_type(p),
        k if k.is_base_type_keyword() => p.bump(),
        IDENT if p.nth_is_type_name(0) => {
            let n = p.start();
            p.bump();
            n.complete(p, NAME_REF);
        }
        IDENT if at_unknown_type(p, 0) => unknown_type(p),
        _ => p.error_here(
            codes::EXPECTED_TYPE,
            format!("expected a type after the qualifiers, found {}", p.found()),
            "write the base type, as in 'uniform float x'",
        ),
    }
    while p.at(L_BRACK) {
        array_dim(p);
    }
    m.complete(p, TYPE_REF);
    true
}

/// An identifier that no typedef declares, where a type belongs: followed by the
/// declared name (`color c`).
pub(super) fn at_unknown_type(p: &Parser, n: usize) -> bool {
    p.nth(n) == IDENT && !p.nth_is_type_name(n) && p.nth(n + 1) == IDENT
}

/// Keeps the unknown name as the type (a `NAME_REF`) with one error.
pub(super) fn unknown_type(p: &mut Parser) {
    let name = p.nth_text(0);
    let help = match name {
        "color" | "point" | "vector" | "normal" => format!(
            "pfman has no '{name}' type (RenderMan's): write 'float[3]' instead, or declare 'typedef float {name}[3];'"
        ),
        "matrix" => "pfman has no 'matrix' type: write 'float[4][4]' instead, or declare 'typedef float matrix[4][4];'".to_string(),
        "string" => "pfman has no string variables: string literals appear only as printf's first argument".to_string(),
        "int" | "double" | "bool" | "char" | "long" | "short" => format!(
            "pfman has no '{name}': use float, or fixed<size, exponent> (fixed<31, 0> for integers)"
        ),
        _ => format!("declare it with 'typedef … {name};' or use float or fixed<size, exponent>"),
    };
    p.error_here(
        codes::EXPECTED_TYPE,
        format!("unknown type '{name}': no typedef in this file declares it"),
        &help,
    );
    let n = p.start();
    p.bump();
    n.complete(p, NAME_REF);
}

/// `fixed` or `fixed<size, exponent>`; the arguments parse above the shifts and
/// comparisons, so `>` closes the list (parenthesize to compare inside).
pub(super) fn fixed_type(p: &mut Parser) {
    let m = p.start();
    p.bump(); // fixed
    if p.eat(LT) {
        fixed_arg(p, "size");
        if !p.eat(COMMA) {
            p.error_after(
                codes::EXPECTED_TOKEN,
                format!(
                    "expected ',' between the size and the exponent of 'fixed', found {}",
                    p.found()
                ),
                "write both, as in 'fixed<16, 8>'",
            );
        }
        if !p.at_any(FIXED_CLOSERS) {
            fixed_arg(p, "exponent");
        }
        if !p.eat(GT) {
            p.error_after(
                codes::EXPECTED_TOKEN,
                format!("expected '>' to close 'fixed<…>', found {}", p.found()),
                "close the size and exponent with '>', as in 'fixed<16, 8>'",
            );
            if p.at_any(GLUED_CLOSERS) {
                p.bump();
            }
        }
    }
    m.complete(p, FIXED_TYPE);
}

pub(super) fn fixed_arg(p: &mut Parser, what: &str) {
    if at_expr_start(p) {
        // A ',' inside parentheses here most likely separates the arguments
        // (with the ')' missing), not a comma operator.
        let saved = std::mem::replace(&mut p.parens_without_comma, true);
        expr_bp(p, PREC_BITOR);
        p.parens_without_comma = saved;
    } else {
        p.error_here(
            codes::EXPECTED_EXPR,
            format!(
                "expected the {what} of 'fixed<size, exponent>', found {}",
                p.found()
            ),
            "write constant expressions, as in 'fixed<16, 8>'",
        );
    }
}

pub(super) fn array_dim(p: &mut Parser) {
    let m = p.start();
    p.bump(); // [
    if !p.at(R_BRACK) && at_expr_start(p) {
        expr(p);
    }
    if !p.eat(R_BRACK) {
        p.error_after(
            codes::EXPECTED_R_BRACK,
            format!(
                "expected ']' to close the array dimension, found {}",
                p.found()
            ),
            "add ']' after the dimension",
        );
    }
    m.complete(p, ARRAY_DIM);
}

/// From `open` at lookahead `i`, the index after its closer (bounded scan).
pub(super) fn skip_ahead(p: &Parser, mut i: usize, open: SyntaxKind, close: TokenSet) -> usize {
    let mut depth = 0usize;
    let limit = i + 64;
    while i < limit {
        let k = p.nth(i);
        if k == open {
            depth += 1;
        } else if close.contains(k) {
            depth = depth.saturating_sub(1);
            if depth == 0 {
                return i + 1;
            }
        } else if LOOKAHEAD_STOP.contains(k) {
            return i;
        }
        i += 1;
    }
    i
}
