//! Deep and long inputs end with an error, not a stack overflow. These run as
//! plain tests, i.e. on threads with the default 2 MiB stack, and include
//! dropping the tree.

use pfman_syntax::{DEPTH_LIMIT, Parse, SyntaxNode, codes, parse};

const N: usize = 100_000;

fn tree_depth(root: &SyntaxNode) -> usize {
    let (mut depth, mut max) = (0usize, 0usize);
    for event in root.preorder() {
        match event {
            rowan::WalkEvent::Enter(_) => {
                depth += 1;
                max = max.max(depth);
            }
            rowan::WalkEvent::Leave(_) => depth -= 1,
        }
    }
    max
}

/// Parses `text`, checks losslessness and a bounded tree, and returns the parse.
fn check(text: &str) -> Parse {
    let p = parse(text);
    let root = p.syntax();
    assert_eq!(root.text().len(), pfman_syntax::TextSize::of(text));
    assert_eq!(root.text().to_string(), text);
    let depth = tree_depth(&root);
    assert!(
        depth <= 4 * DEPTH_LIMIT,
        "tree depth {depth} exceeds the bound"
    );
    p
}

fn too_deep_errors(p: &Parse) -> usize {
    p.errors()
        .iter()
        .filter(|e| e.code == codes::TOO_DEEP)
        .count()
}

fn in_fn(body: &str) -> String {
    format!("void f() {{ {body} }}\nfloat after(float x) {{ return x; }}\n")
}

fn after_still_parsed(p: &Parse) {
    let names: Vec<String> = p
        .tree()
        .functions()
        .filter_map(|f| f.name())
        .map(|n| n.text())
        .collect();
    assert!(names.iter().any(|n| n == "after"), "{names:?}");
}

#[test]
fn long_left_assoc_chain() {
    let chain = vec!["a"; N].join(" + ");
    let p = check(&in_fn(&format!("x = {chain};")));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn chains_below_the_limit_are_fine() {
    let chain = vec!["a"; DEPTH_LIMIT / 2].join(" * ");
    let p = check(&in_fn(&format!("x = {chain};")));
    assert!(p.errors().is_empty(), "{:?}", p.errors());
}

#[test]
fn long_right_assoc_chain() {
    let chain = vec!["a"; N].join(" = ");
    let p = check(&in_fn(&format!("{chain};")));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn long_ternary_chain() {
    let chain = "a ? b : ".repeat(N);
    let p = check(&in_fn(&format!("x = {chain} c;")));
    assert!(too_deep_errors(&p) >= 1);
    after_still_parsed(&p);
}

#[test]
fn nested_parentheses() {
    let text = in_fn(&format!("x = {}a{};", "(".repeat(N), ")".repeat(N)));
    let p = check(&text);
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    assert_eq!(p.errors().len(), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn unclosed_parentheses() {
    let p = check(&in_fn(&format!("x = {}a;", "(".repeat(N))));
    assert!(too_deep_errors(&p) >= 1);
    after_still_parsed(&p);
}

#[test]
fn nested_blocks() {
    let p = check(&in_fn(&format!("{}{}", "{".repeat(N), "}".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    assert_eq!(p.errors().len(), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn nested_ifs() {
    let p = check(&in_fn(&format!("{} x = 1;", "if (x) ".repeat(N))));
    assert!((1..=3).contains(&too_deep_errors(&p)), "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn prefix_operators() {
    let p = check(&in_fn(&format!("x = {}a;", "- ".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn casts() {
    let p = check(&in_fn(&format!("x = {}a;", "(float) ".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn postfix_operators() {
    let p = check(&in_fn(&format!("x = a{};", "[0]".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    let p = check(&in_fn(&format!("a{};", "++".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    let p = check(&in_fn(&format!("f{};", "()".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn nested_inline_arrays() {
    let p = check(&in_fn(&format!("x = {}1{};", "{".repeat(N), "}".repeat(N))));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    after_still_parsed(&p);
}

#[test]
fn nested_fixed_arguments_and_dims() {
    let p = check(&format!("fixed<{}1{}, 0> x;", "(".repeat(N), ")".repeat(N)));
    assert_eq!(too_deep_errors(&p), 1, "{:?}", p.errors());
    let p = check(&format!("float x{};", "[1]".repeat(N)));
    assert!(
        p.errors().is_empty(),
        "dims are a flat list: {:?}",
        p.errors()
    );
}

#[test]
fn long_comma_list_and_many_statements() {
    let list = vec!["a"; N].join(", ");
    let p = check(&in_fn(&format!("f({list}); x = {{{list}}}; float {list};")));
    assert!(p.errors().is_empty(), "{:?}", p.errors());
    let p = check(&in_fn(&"x = 1;\n".repeat(N)));
    assert!(p.errors().is_empty());
}
