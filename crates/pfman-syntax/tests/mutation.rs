//! Recovery under mutation: deleting any one `;`, `)` or `}` token from any valid
//! fixture (`fixtures/syntax/*.pf` except `err-*`, plus `fixtures/shaders/*.pf`
//! when present) must give
//! - at most two errors;
//! - a first error that starts no earlier than the end of the last token before
//!   the deletion, and no later than the end of the construct that lost it: for a
//!   deleted `;` or `)`, the innermost statement (other than a block) or item that
//!   held the token; for a deleted `}`, the start of the next top-level function
//!   (or the end of the file when none follows);
//! - every top-level function that starts after the deletion still present, by name,
//!   at the top level.

use std::path::PathBuf;

use pfman_syntax::{SyntaxKind, TextSize, lexer::tokenize, parse};

fn valid_fixtures() -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
    let mut files = Vec::new();
    for dir in ["syntax", "shaders"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
            if p.extension().is_some_and(|x| x == "pf") && !stem.starts_with("err-") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

struct Tok {
    kind: SyntaxKind,
    start: usize,
    end: usize,
}

fn tokens(text: &str) -> Vec<Tok> {
    let (toks, _) = tokenize(text);
    let mut pos = 0;
    let mut out = Vec::new();
    for t in toks {
        let end = pos + usize::from(t.len);
        if !t.kind.is_trivia() {
            out.push(Tok {
                kind: t.kind,
                start: pos,
                end,
            });
        }
        pos = end;
    }
    out
}

/// End offset of the innermost non-block statement or item around `offset`.
fn enclosing_stmt_end(parse: &pfman_syntax::Parse, offset: usize) -> Option<usize> {
    use SyntaxKind::*;
    let root = parse.syntax();
    let token = root
        .token_at_offset(TextSize::new(u32::try_from(offset).ok()?))
        .right_biased()?;
    token
        .parent_ancestors()
        .find(|n| {
            matches!(
                n.kind(),
                EXPR_STMT
                    | VAR_DECL
                    | TYPEDEF
                    | RETURN_STMT
                    | BREAK_STMT
                    | CONTINUE_STMT
                    | EMPTY_STMT
                    | IF_STMT
                    | WHILE_STMT
                    | DO_STMT
                    | FOR_STMT
                    | ILLUMINANCE_STMT
                    | ILLUMINATE_STMT
                    | SOLAR_STMT
                    | FUNCTION
            )
        })
        .map(|n| usize::from(n.text_range().end()))
}

#[test]
fn deleting_one_closer_costs_at_most_two_errors() {
    let files = valid_fixtures();
    assert!(files.len() >= 10, "fixtures missing: {files:?}");
    let mut failures = Vec::new();
    let mut mutants = 0;
    for path in files {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(&path).expect("readable");
        let original = parse(&text);
        assert!(original.errors().is_empty(), "{name} is not valid");
        let functions: Vec<(usize, String)> = original
            .tree()
            .functions()
            .filter_map(|f| {
                use pfman_syntax::ast::AstNode;
                let start = usize::from(f.syntax().text_range().start());
                f.name().map(|n| (start, n.text()))
            })
            .collect();
        let toks = tokens(&text);
        for (i, tok) in toks.iter().enumerate() {
            if !matches!(
                tok.kind,
                SyntaxKind::SEMICOLON | SyntaxKind::R_PAREN | SyntaxKind::R_CURLY
            ) {
                continue;
            }
            mutants += 1;
            let mut mutated = text.clone();
            mutated.replace_range(tok.start..tok.end, "");
            let p = parse(&mutated);
            let line = text[..tok.start].lines().count().max(1);
            let what = format!("{name}:{line}: deleting {:?} at {}", tok.kind, tok.start);
            assert_eq!(
                p.syntax().text().to_string(),
                mutated,
                "{what}: not lossless"
            );

            if p.errors().len() > 2 {
                failures.push(format!(
                    "{what}: {} errors: {:#?}",
                    p.errors().len(),
                    p.errors()
                ));
                continue;
            }
            if let Some(first) = p.errors().first() {
                let prev_end = i.checked_sub(1).map_or(0, |j| toks[j].end);
                let bound = if tok.kind == SyntaxKind::R_CURLY {
                    functions
                        .iter()
                        .find(|(start, _)| *start > tok.start)
                        .map_or(mutated.len(), |(start, _)| start - 1)
                } else {
                    // The end of the innermost statement or item holding the token
                    // (shifted by the deleted byte).
                    enclosing_stmt_end(&original, tok.start).map_or(mutated.len(), |e| e - 1)
                };
                let start = usize::from(first.range.start());
                if start < prev_end || start > bound {
                    failures.push(format!(
                        "{what}: first error at {start}, outside {prev_end}..={bound}: {first:?}"
                    ));
                }
            }
            let names: Vec<String> = p
                .tree()
                .functions()
                .filter_map(|f| f.name())
                .map(|n| n.text())
                .collect();
            for (start, fname) in &functions {
                if *start > tok.start && !names.contains(fname) {
                    failures.push(format!("{what}: function {fname} lost; got {names:?}"));
                }
            }
        }
    }
    assert!(mutants > 300, "only {mutants} mutants");
    assert!(
        failures.is_empty(),
        "{} failures of {mutants}:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
