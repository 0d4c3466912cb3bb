//! The typed AST over parsed code: precedence and associativity (through a fully
//! parenthesized rendering), and the accessors of every construct.

use pfman_syntax::ast::{self, AstNode, BinOp, Expr, Item, Qualifier, Stmt};
use pfman_syntax::parse;

/// Renders an expression fully parenthesized, through the AST accessors only.
fn show(e: &Expr) -> String {
    let opt = |e: Option<Expr>| e.map_or("?".to_string(), |e| show(&e));
    match e {
        Expr::Literal(l) => l.token().map(|t| t.text().to_string()).unwrap_or_default(),
        Expr::NameRef(n) => n.text(),
        Expr::EinsteinIndex(i) => format!("${}", i.index().unwrap_or(0)),
        Expr::ParenExpr(p) => opt(p.expr()),
        Expr::PrefixExpr(p) => format!(
            "({}{})",
            p.op_token()
                .map(|t| t.text().to_string())
                .unwrap_or_default(),
            opt(p.operand())
        ),
        Expr::PostfixExpr(p) => format!(
            "({}{})",
            opt(p.operand()),
            p.op_token()
                .map(|t| t.text().to_string())
                .unwrap_or_default()
        ),
        Expr::BinExpr(b) => format!(
            "({} {} {})",
            opt(b.lhs()),
            b.op_token()
                .map(|t| t.text().to_string())
                .unwrap_or_default(),
            opt(b.rhs())
        ),
        Expr::ConditionalExpr(c) => format!(
            "({} ? {} : {})",
            opt(c.condition()),
            opt(c.then_expr()),
            opt(c.else_expr())
        ),
        Expr::CastExpr(c) => format!(
            "(cast<{}> {})",
            c.ty()
                .map(|t| t.syntax().text().to_string())
                .unwrap_or_default(),
            opt(c.expr())
        ),
        Expr::CallExpr(c) => format!(
            "{}({})",
            opt(c.callee()),
            c.args().map(|a| show(&a)).collect::<Vec<_>>().join(", ")
        ),
        Expr::IndexExpr(i) => format!("{}[{}]", opt(i.base()), opt(i.index())),
        Expr::InlineArray(a) => format!(
            "{{{}}}",
            a.elements()
                .map(|a| show(&a))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Expr::ErrorNode(_) => "<error>".to_string(),
    }
}

/// Parses `text` as the expression of an expression statement.
fn expr(text: &str) -> String {
    let src = format!("typedef float Vec[3];\nvoid f() {{ {text}; }}");
    let p = parse(&src);
    assert!(p.errors().is_empty(), "{text}: {:?}", p.errors());
    let f = p.tree().functions().next().expect("function");
    let stmt = f.body().and_then(|b| b.stmts().next()).expect("statement");
    let Stmt::ExprStmt(s) = stmt else {
        panic!("{text}: not an expression statement: {stmt:?}")
    };
    show(&s.expr().expect("expression"))
}

#[test]
fn precedence_follows_figure_1_as_the_notes_fix_it() {
    let cases = [
        ("a ^ b * c", "((a ^ b) * c)"),
        ("a * b ^ c", "(a * (b ^ c))"),
        ("a + b * c", "(a + (b * c))"),
        ("a * b % c / d", "(((a * b) % c) / d)"),
        ("a & b + c", "(a & (b + c))"),
        ("a | b & c", "(a | (b & c))"),
        ("a << b | c", "(a << (b | c))"),
        ("a < b << c", "(a < (b << c))"),
        ("a == b < c", "(a == (b < c))"),
        ("a && b == c", "(a && (b == c))"),
        ("a || b && c", "(a || (b && c))"),
        ("a ? b : c || d", "(a ? b : (c || d))"),
        ("a = b ? c : d", "(a = (b ? c : d))"),
        ("a = b, c = d", "((a = b) , (c = d))"),
        ("a - b - c", "((a - b) - c)"),
        ("a ^ b ^ c", "((a ^ b) ^ c)"),
        ("a >> b >> c", "((a >> b) >> c)"),
        ("a = b = c", "(a = (b = c))"),
        ("a += b -= c", "(a += (b -= c))"),
        ("a *= b /= c ^= d %= e", "(a *= (b /= (c ^= (d %= e))))"),
        ("a ? b : c ? d : e", "(a ? b : (c ? d : e))"),
        ("a ? b, c : d", "(a ? (b , c) : d)"),
        ("-a ^ b", "((-a) ^ b)"),
        ("!a++", "(!(a++))"),
        ("- -a", "(-(-a))"),
        ("--a + ++b", "((--a) + (++b))"),
        ("-(float) x", "(-(cast<float> x))"),
        ("(float) -x", "(cast<float> (-x))"),
        ("(Vec) v * w", "((cast<Vec> v) * w)"),
        ("(float) x ^ y", "((cast<float> x) ^ y)"),
        ("(x) - y", "(x - y)"),
        ("a[1][2]++", "(a[1][2]++)"),
        ("f(a, b)[0]", "f(a, b)[0]"),
        ("x = {{1, 0}, {0, 1}}", "(x = {{1, 0}, {0, 1}})"),
        ("c[$1] = a[$1] * b[$1]", "(c[$1] = (a[$1] * b[$1]))"),
        ("a <= b >= c > d < e", "((((a <= b) >= c) > d) < e)"),
        ("a != b == c", "((a != b) == c)"),
    ];
    let mut failures = Vec::new();
    for (src, want) in cases {
        let got = expr(src);
        if got != want {
            failures.push(format!("{src}: got {got}, want {want}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn bin_op_kinds_and_token_ranges() {
    let p = parse("void f() { a ^= b; }");
    let bin = p
        .syntax()
        .descendants()
        .find_map(ast::BinExpr::cast)
        .expect("bin expr");
    assert_eq!(bin.op_kind(), Some(BinOp::CaretAssign));
    assert!(BinOp::CaretAssign.is_assignment());
    assert_eq!(BinOp::CaretAssign.compound_op(), Some(BinOp::Caret));
    let op = bin.op_token().expect("op token");
    assert_eq!(u32::from(op.text_range().start()), 13);
    assert_eq!(op.text(), "^=");
}

#[test]
fn items_and_declarations() {
    let src = "typedef float Point[3], Normal[3];\n\
               uniform float PI = 3.14;\n\
               extern \"C\" float sin(float);\n\
               surface s(uniform fixed<16, 15> k[2] = {1, 0}, Point p) { float a[3], b = 2 * PI, c; }\n\
               @";
    let p = parse(src);
    let items: Vec<Item> = p.tree().items().collect();
    assert_eq!(items.len(), 5, "{items:#?}");
    let Item::Typedef(td) = &items[0] else {
        panic!("typedef expected")
    };
    let names: Vec<String> = td
        .declarators()
        .filter_map(|d| d.name())
        .map(|n| n.text())
        .collect();
    assert_eq!(names, ["Point", "Normal"]);
    assert_eq!(td.declarators().next().map(|d| d.dims().count()), Some(1));
    let Item::VarDecl(pi) = &items[1] else {
        panic!("var decl expected")
    };
    assert!(pi.ty().is_some_and(|t| t.has_qualifier(Qualifier::Uniform)));
    let init = pi.declarators().next().and_then(|d| d.initializer());
    assert_eq!(
        init.map(|e| e.syntax().text().to_string()),
        Some("3.14".into())
    );

    let Item::Function(sin) = &items[2] else {
        panic!("function expected")
    };
    assert!(sin.is_prototype());
    assert_eq!(
        sin.extern_spec().and_then(|e| e.linkage()),
        Some(ast::Linkage::C)
    );
    assert_eq!(sin.params().count(), 1);
    assert!(sin.params().next().is_some_and(|p| p.name().is_none()));

    let Item::Function(s) = &items[3] else {
        panic!("function expected")
    };
    assert_eq!(s.shading_kind(), Some(ast::ShadingKind::Surface));
    let k = s.params().next().expect("param k");
    let fixed = k.ty().and_then(|t| t.fixed_type()).expect("fixed");
    assert!(fixed.has_args());
    assert_eq!(fixed.size().map(|e| show(&e)), Some("16".into()));
    assert_eq!(fixed.exponent().map(|e| show(&e)), Some("15".into()));
    assert_eq!(k.dims().count(), 1);
    assert_eq!(k.default_value().map(|e| show(&e)), Some("{1, 0}".into()));
    let point = s
        .params()
        .nth(1)
        .and_then(|p| p.ty())
        .and_then(|t| t.type_name());
    assert_eq!(point.map(|n| n.text()), Some("Point".into()));
    let body = s.body().expect("body");
    let Some(Stmt::VarDecl(decl)) = body.stmts().next() else {
        panic!("declaration expected")
    };
    let ds: Vec<_> = decl.declarators().collect();
    assert_eq!(ds.len(), 3);
    assert_eq!(ds[0].dims().count(), 1);
    assert_eq!(
        ds[1].initializer().map(|e| show(&e)),
        Some("(2 * PI)".into())
    );
    assert!(ds[2].initializer().is_none());

    assert!(matches!(items[4], Item::ErrorNode(_)));
}

fn body_stmts(src: &str) -> Vec<Stmt> {
    let p = parse(src);
    assert!(p.errors().is_empty(), "{:?}", p.errors());
    p.tree()
        .functions()
        .next()
        .and_then(|f| f.body())
        .map(|b| b.stmts().collect())
        .unwrap_or_default()
}

#[test]
fn statements_accessors() {
    let stmts = body_stmts(
        "void f() {\n\
         if (a) b; else c;\n\
         if (a) b;\n\
         while (a) b;\n\
         do b; until (a);\n\
         for (i = 0; i < 3; i++) b;\n\
         for (;;) break;\n\
         for (; c;) continue;\n\
         return a;\n\
         return;\n\
         ;\n\
         }",
    );
    assert_eq!(stmts.len(), 10);
    let Stmt::IfStmt(i) = &stmts[0] else { panic!() };
    assert_eq!(i.condition().map(|e| show(&e)), Some("a".into()));
    assert!(i.then_branch().is_some());
    assert!(i.else_branch().is_some());
    let Stmt::IfStmt(i) = &stmts[1] else { panic!() };
    assert!(i.else_branch().is_none() && i.else_token().is_none());
    let Stmt::WhileStmt(w) = &stmts[2] else {
        panic!()
    };
    assert!(w.condition().is_some() && w.body().is_some());
    let Stmt::DoStmt(d) = &stmts[3] else { panic!() };
    assert_eq!(d.condition().map(|e| show(&e)), Some("a".into()));
    assert!(matches!(d.body(), Some(Stmt::ExprStmt(_))));
    let Stmt::ForStmt(f) = &stmts[4] else {
        panic!()
    };
    assert_eq!(f.init().map(|e| show(&e)), Some("(i = 0)".into()));
    assert_eq!(f.condition().map(|e| show(&e)), Some("(i < 3)".into()));
    assert_eq!(f.step().map(|e| show(&e)), Some("(i++)".into()));
    let Stmt::ForStmt(f) = &stmts[5] else {
        panic!()
    };
    assert!(f.init().is_none() && f.condition().is_none() && f.step().is_none());
    assert!(matches!(f.body(), Some(Stmt::BreakStmt(_))));
    let Stmt::ForStmt(f) = &stmts[6] else {
        panic!()
    };
    assert!(f.init().is_none() && f.step().is_none());
    assert_eq!(f.condition().map(|e| show(&e)), Some("c".into()));
    let Stmt::ReturnStmt(r) = &stmts[7] else {
        panic!()
    };
    assert!(r.expr().is_some());
    let Stmt::ReturnStmt(r) = &stmts[8] else {
        panic!()
    };
    assert!(r.expr().is_none());
    assert!(matches!(stmts[9], Stmt::EmptyStmt(_)));
}

#[test]
fn shading_statement_accessors() {
    let stmts = body_stmts(
        "surface s() {\n\
         illuminance () x;\n\
         illuminance (P) x;\n\
         illuminance (P, N, a) x;\n\
         illuminate (P) x;\n\
         illuminate (P, A, a) x;\n\
         solar () x;\n\
         solar (A, a) { x; }\n\
         }",
    );
    assert_eq!(stmts.len(), 7);
    let Stmt::IlluminanceStmt(s) = &stmts[0] else {
        panic!()
    };
    assert_eq!(s.args().count(), 0);
    assert!(s.position().is_none() && s.body().is_some());
    let Stmt::IlluminanceStmt(s) = &stmts[2] else {
        panic!()
    };
    assert_eq!(s.position().map(|e| show(&e)), Some("P".into()));
    assert_eq!(s.axis().map(|e| show(&e)), Some("N".into()));
    assert_eq!(s.angle().map(|e| show(&e)), Some("a".into()));
    let Stmt::IlluminateStmt(s) = &stmts[4] else {
        panic!()
    };
    assert_eq!(s.args().count(), 3);
    let Stmt::SolarStmt(s) = &stmts[5] else {
        panic!()
    };
    assert!(s.axis().is_none());
    let Stmt::SolarStmt(s) = &stmts[6] else {
        panic!()
    };
    assert_eq!(s.axis().map(|e| show(&e)), Some("A".into()));
    assert_eq!(s.angle().map(|e| show(&e)), Some("a".into()));
    assert!(matches!(s.body(), Some(Stmt::Block(_))));
}

#[test]
fn literal_values() {
    let p = parse("void f() { x = 1 + .5 + 1. + 1e-3 + $2; printf(\"a\\tb\"); }");
    let lits: Vec<ast::Literal> = p
        .syntax()
        .descendants()
        .filter_map(ast::Literal::cast)
        .collect();
    let values: Vec<Option<f64>> = lits.iter().map(|l| l.number_value()).collect();
    assert_eq!(values, [Some(1.0), Some(0.5), Some(1.0), Some(0.001), None]);
    assert_eq!(lits[0].int_value(), Some(1));
    assert_eq!(lits[1].kind(), Some(ast::LiteralKind::Float));
    assert_eq!(lits[4].string_value(), Some("a\tb".into()));
    let idx = p
        .syntax()
        .descendants()
        .find_map(ast::EinsteinIndex::cast)
        .and_then(|i| i.index());
    assert_eq!(idx, Some(2));
}

#[test]
fn broken_trees_give_none_not_panics() {
    let p = parse("float f(float x { if ( return x +");
    let f = p.tree().functions().next().expect("function");
    assert_eq!(f.name().map(|n| n.text()), Some("f".into()));
    for node in p.syntax().descendants() {
        if let Some(e) = Expr::cast(node.clone()) {
            let _ = show(&e);
        }
        if let Some(i) = ast::IfStmt::cast(node) {
            assert!(i.else_branch().is_none());
        }
    }
    assert!(!p.errors().is_empty());
}
