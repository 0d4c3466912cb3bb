//! Items: typedefs, functions and prototypes, global declarations, and the
//! names and declarators they declare.

use super::*;

const ITEM_KEYWORDS: TokenSet = TokenSet::new(&[TYPEDEF_KW, EXTERN_KW]);

/// Where a parameter list ends (its `)`, or the body or `;` after a missing one).
const PARAM_LIST_END: TokenSet = TokenSet::new(&[R_PAREN, L_CURLY, SEMICOLON, EOF]);

/// Where a broken parameter ends.
const PARAM_RECOVERY: TokenSet = PARAM_LIST_END.union(TokenSet::new(&[COMMA]));

/// What follows a declared name.
const AFTER_DECLARED_NAME: TokenSet =
    TokenSet::new(&[EQ, SEMICOLON, COMMA, L_BRACK, L_PAREN, R_PAREN]);

pub(super) fn at_item_start(p: &Parser) -> bool {
    p.at_any(ITEM_KEYWORDS) || at_type_start(p, 0)
}

pub(super) fn item(p: &mut Parser) {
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
pub(super) fn garbage_items(p: &mut Parser) {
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

pub(super) fn typedef(p: &mut Parser) {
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
pub(super) fn function_or_decl(p: &mut Parser) {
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

pub(super) fn extern_spec(p: &mut Parser) {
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

pub(super) fn function_rest(p: &mut Parser) {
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

pub(super) fn param_list(p: &mut Parser) {
    let m = p.start();
    p.bump(); // (
    loop {
        if p.at_any(PARAM_LIST_END) {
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
            while !p.at_any(PARAM_RECOVERY) {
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

pub(super) fn param(p: &mut Parser) {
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
pub(super) fn name(p: &mut Parser) {
    if p.current().is_keyword() {
        keyword_as_name_error(p);
    }
    let m = p.start();
    p.bump();
    m.complete(p, NAME);
}

pub(super) fn keyword_as_name_error(p: &mut Parser) {
    let kw = p.current().text().unwrap_or_default();
    p.error_here(
        codes::EXPECTED_NAME,
        format!("expected a name, found keyword '{kw}'"),
        &format!("'{kw}' is a keyword and cannot be used as a name: rename it (e.g. '{kw}_')"),
    );
}

/// A keyword where a declared name belongs: followed by what follows a name.
pub(super) fn at_keyword_as_name(p: &Parser) -> bool {
    p.current().is_keyword() && AFTER_DECLARED_NAME.contains(p.nth(1))
}

/// `name dims* (= init)?` separated by commas. `inits`: initializers allowed.
/// Returns false if a name was missing (that error has been reported).
pub(super) fn declarators(p: &mut Parser, inits: bool, what: &str) -> bool {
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

/// Lookahead: `[extern] type name (` — the start of a function. Inside a block
/// this means the block's `}` is missing (functions do not nest).
pub(super) fn at_function_start(p: &Parser) -> bool {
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
                i = skip_ahead(p, i, LT, FIXED_CLOSERS);
            }
        }
        k if k.is_base_type_keyword() => i += 1,
        IDENT if p.nth_is_type_name(i) => i += 1,
        _ => return false,
    }
    while p.nth(i) == L_BRACK {
        i = skip_ahead(p, i, L_BRACK, R_BRACK_SET);
    }
    p.nth(i) == IDENT && p.nth(i + 1) == L_PAREN
}
