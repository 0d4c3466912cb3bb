//! The pfman grammar, as recursive descent over [`Parser`].
//!
//! Items: typedefs, functions (definitions and prototypes, `extern "C"`), and
//! global declarations. Statements: blocks, declarations, expression statements,
//! `if`/`else`, `while`, `do … until (…);`, `for`, `break`, `continue`, `return`,
//! `illuminance`, `illuminate`, `solar`. Expressions: Figure 1 with the
//! precedence fixed by the project notes (tightest first):
//! postfix `++ -- [] ()`; prefix `++ -- - !` and casts (one right-associative
//! level); `^`; `* / %`; `+ -`; `&`; `|`; `<< >>`; `< <= >= >`; `== !=`; `&&`;
//! `||`; `?:` (right); `= += -= *= /= ^= %=` (right); `,`.
//!
//! Recovery: a missing `;`, `)`, `]` or `}` is reported once where it belongs and
//! parsing goes on; a block stops at the start of the next function (functions do
//! not nest); garbage between items becomes an `ERROR` node. Nesting (operator
//! chains included) is capped at [`DEPTH_LIMIT`]: past it, the rest of the
//! construct is kept flat in an `ERROR` node with one error.

use crate::SyntaxKind::{self, *};
use crate::error::codes;
use crate::parser::{CompletedMarker, DEPTH_LIMIT, Parser};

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

// ---------------------------------------------------------------- items

fn at_item_start(p: &Parser) -> bool {
    matches!(p.current(), TYPEDEF_KW | EXTERN_KW) || at_type_start(p, 0)
}

fn item(p: &mut Parser) {
    p.then_depth = 0;
    p.do_depth = 0;
    match p.current() {
        TYPEDEF_KW => typedef(p),
        EXTERN_KW => function_or_decl(p),
        _ if at_type_start(p, 0) || at_unknown_type(p, 0) => function_or_decl(p),
        _ => garbage_items(p),
    }
}

/// Tokens that start no item: one error, one `ERROR` node, up to the next item
/// start outside braces (or a function start anywhere).
fn garbage_items(p: &mut Parser) {
    p.error_here(
        codes::EXPECTED_ITEM,
        format!(
            "expected a function, prototype, typedef or declaration, found {}",
            p.found()
        ),
        "only typedefs, functions, prototypes and global declarations may appear at the top level",
    );
    let m = p.start();
    let mut braces = 0usize;
    let mut first = true;
    while !p.at(EOF) {
        if !first && (braces == 0 && at_item_start(p) || at_function_start(p)) {
            break;
        }
        first = false;
        match p.current() {
            L_CURLY => braces += 1,
            R_CURLY => braces = braces.saturating_sub(1),
            _ => {}
        }
        p.bump();
    }
    m.complete(p, ERROR);
}

fn typedef(p: &mut Parser) {
    let m = p.start();
    p.bump(); // typedef
    if !type_ref(p) {
        p.error_here(
            codes::EXPECTED_TYPE,
            format!("expected a type after 'typedef', found {}", p.found()),
            "write the aliased type and then the new names, as in 'typedef float Point[3];'",
        );
    }
    let named = declarators(p, false, "typedef");
    expect_semi_or_recover(p, "after the typedef", named);
    m.complete(p, TYPEDEF);
}

/// `[extern "C"] type name ( params ) { body } | ;` or `type declarators ;`.
fn function_or_decl(p: &mut Parser) {
    let m = p.start();
    if p.at(EXTERN_KW) {
        extern_spec(p);
    }
    if !type_ref(p) {
        p.error_here(
            codes::EXPECTED_TYPE,
            format!("expected a type, found {}", p.found()),
            "a declaration starts with its type, as in 'float f(float x);'",
        );
    }
    if (p.at(IDENT) || at_keyword_as_name(p)) && p.nth(1) == L_PAREN {
        name(p);
        function_rest(p);
        m.complete(p, FUNCTION);
        return;
    }
    let named = declarators(p, true, "declaration");
    expect_semi_or_recover(p, "after the declaration", named);
    m.complete(p, VAR_DECL);
}

fn extern_spec(p: &mut Parser) {
    let m = p.start();
    p.bump(); // extern
    if p.at(STRING) {
        // Which language the string names is checked on the tree (see `crate::parse`).
        p.bump();
        m.complete(p, EXTERN_SPEC);
    } else {
        p.error_here(
            codes::EXPECTED_TOKEN,
            format!(
                "expected \"C\" or \"C++\" after 'extern', found {}",
                p.found()
            ),
            "write 'extern \"C\"' or 'extern \"C++\"' before the prototype",
        );
        m.complete(p, EXTERN_SPEC);
    }
}

fn function_rest(p: &mut Parser) {
    param_list(p);
    if p.at(L_CURLY) {
        block(p);
    } else if !p.eat(SEMICOLON) {
        p.error_after(
            codes::EXPECTED_SEMICOLON,
            format!(
                "expected ';' or a function body after the parameter list, found {}",
                p.found()
            ),
            "end a prototype with ';', or give the function a body in '{ }'",
        );
    }
}

fn param_list(p: &mut Parser) {
    let m = p.start();
    p.bump(); // (
    loop {
        if matches!(p.current(), R_PAREN | L_CURLY | SEMICOLON | EOF) {
            break;
        }
        if at_type_start(p, 0) || at_unknown_type(p, 0) {
            param(p);
        } else {
            p.error_here(
                codes::EXPECTED_TYPE,
                format!("expected a parameter type, found {}", p.found()),
                "each parameter is a type and a name, as in 'float Ka = 1'",
            );
            let e = p.start();
            while !matches!(p.current(), COMMA | R_PAREN | L_CURLY | SEMICOLON | EOF) {
                p.bump();
            }
            e.complete(p, ERROR);
        }
        if !p.eat(COMMA) {
            if at_type_start(p, 0) {
                p.error_after(
                    codes::EXPECTED_TOKEN,
                    format!("expected ',' between parameters, found {}", p.found()),
                    "separate the parameters with ','",
                );
                continue;
            }
            break;
        }
    }
    if !p.eat(R_PAREN) {
        p.error_after(
            codes::EXPECTED_R_PAREN,
            format!(
                "expected ')' to close the parameter list, found {}",
                p.found()
            ),
            "add ')' after the last parameter",
        );
    }
    m.complete(p, PARAM_LIST);
}

fn param(p: &mut Parser) {
    let m = p.start();
    type_ref(p);
    if p.at(IDENT) || at_keyword_as_name(p) {
        name(p);
    }
    while p.at(L_BRACK) {
        array_dim(p);
    }
    if p.eat(EQ) {
        if at_expr_start(p) {
            expr_no_comma(p);
        } else {
            p.error_here(
                codes::EXPECTED_EXPR,
                format!("expected a default value after '=', found {}", p.found()),
                "write a constant, as in 'float Ka = 1'",
            );
        }
    }
    m.complete(p, PARAM);
}

/// The declared name (an identifier; a keyword standing where the name belongs
/// is kept as the name, with an error, so the rest of the declaration parses).
fn name(p: &mut Parser) {
    if p.current().is_keyword() {
        keyword_as_name_error(p);
    }
    let m = p.start();
    p.bump();
    m.complete(p, NAME);
}

fn keyword_as_name_error(p: &mut Parser) {
    let kw = p.current().text().unwrap_or_default();
    p.error_here(
        codes::EXPECTED_NAME,
        format!("expected a name, found keyword '{kw}'"),
        &format!("'{kw}' is a keyword and cannot be used as a name: rename it (e.g. '{kw}_')"),
    );
}

/// A keyword where a declared name belongs: followed by what follows a name.
fn at_keyword_as_name(p: &Parser) -> bool {
    p.current().is_keyword()
        && matches!(
            p.nth(1),
            EQ | SEMICOLON | COMMA | L_BRACK | L_PAREN | R_PAREN
        )
}

/// Keywords that read like ordinary words (`light`, `image`, `unit`, …), used
/// as a name in an expression: followed by an operator or a closer rather than
/// by a declared name.
fn at_soft_keyword_name(p: &Parser, n: usize) -> bool {
    let k = p.nth(n);
    let soft = k.is_shading_keyword()
        || matches!(
            k,
            UNIT_KW
                | TRANSFORM_AS_VECTOR_KW
                | TRANSFORM_AS_NORMAL_KW
                | TRANSFORM_AS_POINT_KW
                | TRANSFORM_AS_PLANE_KW
                | TRANSFORM_AS_TEXTURE_KW
        );
    if !soft {
        return false;
    }
    let mut next = p.nth(n + 1);
    if next == L_BRACK {
        // `image[0] = …` indexes a name; `image[3] x` would be a type.
        let mut i = n + 1;
        while p.nth(i) == L_BRACK {
            i = skip_ahead(p, i, L_BRACK, &[R_BRACK]);
        }
        next = p.nth(i);
        return !matches!(next, IDENT) && !next.is_keyword();
    }
    infix(next).is_some()
        || matches!(
            next,
            SEMICOLON | R_PAREN | R_BRACK | R_CURLY | PLUS2 | MINUS2 | COLON
        )
}

/// `name dims* (= init)?` separated by commas. `inits`: initializers allowed.
/// Returns false if a name was missing (that error has been reported).
fn declarators(p: &mut Parser, inits: bool, what: &str) -> bool {
    loop {
        if !p.at(IDENT) && !at_keyword_as_name(p) {
            let help = match p.prev_type_name() {
                Some(name) => format!(
                    "'{name}' is typedef'd in this file, so it names a type everywhere: \
                     it cannot also be a variable; rename one of them"
                ),
                None => "write the name being declared after its type".to_string(),
            };
            p.error_here(
                codes::EXPECTED_NAME,
                format!("expected a name in this {what}, found {}", p.found()),
                &help,
            );
            return false;
        }
        let d = p.start();
        name(p);
        while p.at(L_BRACK) {
            array_dim(p);
        }
        if p.at(EQ) {
            if !inits {
                p.error_here(
                    codes::EXPECTED_SEMICOLON,
                    format!("expected ';' after the {what}, found '='"),
                    "a typedef names a type; it cannot have an initial value",
                );
            }
            p.bump();
            if at_expr_start(p) {
                expr_no_comma(p);
            } else {
                p.error_here(
                    codes::EXPECTED_EXPR,
                    format!("expected an initial value after '=', found {}", p.found()),
                    "write an expression after '=', or remove the '='",
                );
            }
        }
        d.complete(p, DECLARATOR);
        if !p.eat(COMMA) {
            return true;
        }
    }
}

// ---------------------------------------------------------------- types

/// Whether the `n`th token ahead can begin a type.
fn at_type_start(p: &Parser, n: usize) -> bool {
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
fn type_ref(p: &mut Parser) -> bool {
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
fn at_unknown_type(p: &Parser, n: usize) -> bool {
    p.nth(n) == IDENT && !p.nth_is_type_name(n) && p.nth(n + 1) == IDENT
}

/// Keeps the unknown name as the type (a `NAME_REF`) with one error.
fn unknown_type(p: &mut Parser) {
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
fn fixed_type(p: &mut Parser) {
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
        if !matches!(p.current(), GT | SHR | GTEQ) {
            fixed_arg(p, "exponent");
        }
        if !p.eat(GT) {
            p.error_after(
                codes::EXPECTED_TOKEN,
                format!("expected '>' to close 'fixed<…>', found {}", p.found()),
                "close the size and exponent with '>', as in 'fixed<16, 8>'",
            );
            if matches!(p.current(), SHR | GTEQ) {
                p.bump();
            }
        }
    }
    m.complete(p, FIXED_TYPE);
}

fn fixed_arg(p: &mut Parser, what: &str) {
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

fn array_dim(p: &mut Parser) {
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

/// Lookahead: `[extern] type name (` — the start of a function. Inside a block
/// this means the block's `}` is missing (functions do not nest).
fn at_function_start(p: &Parser) -> bool {
    if p.at(EXTERN_KW) {
        return true;
    }
    if !at_type_start(p, 0) {
        return false;
    }
    let mut i = 0;
    while p.nth(i).is_type_qualifier() {
        i += 1;
    }
    match p.nth(i) {
        FIXED_KW => {
            i += 1;
            if p.nth(i) == LT {
                i = skip_ahead(p, i, LT, &[GT, SHR, GTEQ]);
            }
        }
        k if k.is_base_type_keyword() => i += 1,
        IDENT if p.nth_is_type_name(i) => i += 1,
        _ => return false,
    }
    while p.nth(i) == L_BRACK {
        i = skip_ahead(p, i, L_BRACK, &[R_BRACK]);
    }
    p.nth(i) == IDENT && p.nth(i + 1) == L_PAREN
}

/// From `open` at lookahead `i`, the index after its closer (bounded scan).
fn skip_ahead(p: &Parser, mut i: usize, open: SyntaxKind, close: &[SyntaxKind]) -> usize {
    let mut depth = 0usize;
    let limit = i + 64;
    while i < limit {
        let k = p.nth(i);
        if k == open {
            depth += 1;
        } else if close.contains(&k) {
            depth = depth.saturating_sub(1);
            if depth == 0 {
                return i + 1;
            }
        } else if matches!(k, SEMICOLON | L_CURLY | R_CURLY | EOF) {
            return i;
        }
        i += 1;
    }
    i
}

// ---------------------------------------------------------------- statements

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

fn block(p: &mut Parser) {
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

fn at_stmt_start(p: &Parser) -> bool {
    matches!(
        p.current(),
        L_CURLY
            | IF_KW
            | WHILE_KW
            | DO_KW
            | FOR_KW
            | BREAK_KW
            | CONTINUE_KW
            | RETURN_KW
            | ILLUMINANCE_KW
            | ILLUMINATE_KW
            | SOLAR_KW
            | TYPEDEF_KW
            | SEMICOLON
    ) || at_type_start(p, 0)
        || at_expr_start(p)
}

fn stmt(p: &mut Parser) {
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
fn expect_semi(p: &mut Parser, after: &str) {
    expect_semi_or_recover(p, after, true);
}

/// As [`expect_semi`]; with `report` false (an error was just reported in this
/// statement) a missing `;` only recovers, silently.
fn expect_semi_or_recover(p: &mut Parser, after: &str, report: bool) {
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
    if !at_stmt_start(p) && !at_stmt_keyword(p) && !matches!(p.current(), R_CURLY | EOF) {
        let m = p.start();
        while !matches!(p.current(), SEMICOLON | R_CURLY | L_CURLY | EOF) && !at_stmt_keyword(p) {
            p.bump();
        }
        p.eat(SEMICOLON);
        m.complete(p, ERROR);
    }
}

fn at_stmt_keyword(p: &Parser) -> bool {
    matches!(
        p.current(),
        IF_KW
            | WHILE_KW
            | DO_KW
            | FOR_KW
            | BREAK_KW
            | CONTINUE_KW
            | RETURN_KW
            | ILLUMINANCE_KW
            | ILLUMINATE_KW
            | SOLAR_KW
            | TYPEDEF_KW
            | ELSE_KW
            | UNTIL_KW
    ) || at_item_start(p)
}

/// A statement is required here (the body of `if`, `while`, …).
fn body_stmt(p: &mut Parser, after: &str) {
    if matches!(p.current(), R_CURLY | EOF | ELSE_KW | UNTIL_KW) {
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
fn paren_condition(p: &mut Parser, after: &str) {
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

fn if_stmt(p: &mut Parser) {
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

fn while_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // while
    paren_condition(p, "'while'");
    body_stmt(p, "after 'while (…)'");
    m.complete(p, WHILE_STMT);
}

fn do_stmt(p: &mut Parser) {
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

fn for_stmt(p: &mut Parser) {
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
fn for_init_decl(p: &mut Parser) {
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

fn jump_stmt(p: &mut Parser, kind: SyntaxKind, what: &str) {
    let m = p.start();
    p.bump();
    expect_semi(p, &format!("after {what}"));
    m.complete(p, kind);
}

fn return_stmt(p: &mut Parser) {
    let m = p.start();
    p.bump(); // return
    if !p.at(SEMICOLON) && at_expr_start(p) {
        expr(p);
    }
    expect_semi(p, "after 'return'");
    m.complete(p, RETURN_STMT);
}

/// `illuminance (…) stmt`, `illuminate (…) stmt`, `solar (…) stmt`.
fn shading_stmt(p: &mut Parser, kind: SyntaxKind) {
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

fn list_counts(allowed: &[usize]) -> String {
    let words: Vec<String> = allowed.iter().map(usize::to_string).collect();
    match words.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        Some((last, _)) => last.clone(),
        None => String::new(),
    }
}

// ---------------------------------------------------------------- expressions

const PREC_COMMA: u8 = 1;
const PREC_ASSIGN: u8 = 2;
const PREC_TERNARY: u8 = 3;
const PREC_BITOR: u8 = 9;

/// (precedence, right-associative) of an infix operator.
fn infix(kind: SyntaxKind) -> Option<(u8, bool)> {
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

pub(crate) fn at_expr_start(p: &Parser) -> bool {
    at_soft_keyword_name(p, 0)
        || matches!(
            p.current(),
            INT_NUMBER
                | FLOAT_NUMBER
                | STRING
                | EINSTEIN
                | IDENT
                | L_PAREN
                | L_CURLY
                | PLUS2
                | MINUS2
                | MINUS
                | BANG
        )
}

/// A `{` that opens a block rather than an inline array: its braces hold a `;`
/// (or a statement keyword) before they close, and no unmatched `)`. Inline
/// arrays never hold a `;`.
fn at_block_brace(p: &Parser) -> bool {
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
            SEMICOLON | IF_KW | WHILE_KW | DO_KW | FOR_KW | RETURN_KW | BREAK_KW | CONTINUE_KW
            | ILLUMINANCE_KW | ILLUMINATE_KW | SOLAR_KW | TYPEDEF_KW => return true,
            EOF => return false,
            _ => {}
        }
        i += 1;
    }
}

/// A full expression, comma operator included.
fn expr(p: &mut Parser) -> Option<CompletedMarker> {
    expr_bp(p, PREC_COMMA)
}

/// An assignment expression: arguments, initializers, defaults, array elements.
fn expr_no_comma(p: &mut Parser) -> Option<CompletedMarker> {
    expr_bp(p, PREC_ASSIGN)
}

fn expr_bp(p: &mut Parser, min_prec: u8) -> Option<CompletedMarker> {
    if !enter(p) {
        return None;
    }
    let r = expr_bp_inner(p, min_prec);
    leave(p);
    r
}

fn expr_bp_inner(p: &mut Parser, min_prec: u8) -> Option<CompletedMarker> {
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

fn operand(p: &mut Parser, prec: u8, right: bool) {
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
fn flat_rest(p: &mut Parser, lhs: CompletedMarker, min_prec: u8) {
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

fn at_cast(p: &Parser) -> bool {
    p.at(L_PAREN) && at_type_start(p, 1)
}

/// Prefix operators and casts (one right-associative level), then postfix.
fn unary(p: &mut Parser) -> Option<CompletedMarker> {
    if !enter(p) {
        return None;
    }
    let r = match p.current() {
        PLUS2 | MINUS2 | MINUS | BANG => {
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

fn prefix_operand(p: &mut Parser) {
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

fn postfix(p: &mut Parser) -> Option<CompletedMarker> {
    let mut lhs = primary(p)?;
    let mut chain = 0usize;
    loop {
        let kind = p.current();
        if !matches!(kind, PLUS2 | MINUS2 | L_BRACK | L_PAREN) {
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
            while matches!(p.current(), PLUS2 | MINUS2 | L_BRACK | L_PAREN) {
                if matches!(p.current(), L_BRACK | L_PAREN) {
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
fn skip_group_flat(p: &mut Parser) {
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
fn arg_list(p: &mut Parser) -> (usize, bool) {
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

fn primary(p: &mut Parser) -> Option<CompletedMarker> {
    let kind = match p.current() {
        INT_NUMBER | FLOAT_NUMBER | STRING => LITERAL,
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

fn inline_array(p: &mut Parser) -> CompletedMarker {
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
