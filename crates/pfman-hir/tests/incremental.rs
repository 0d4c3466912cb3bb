//! Execution-count tests: salsa's log of executed queries shows what an edit
//! re-runs.

use std::sync::{Arc, Mutex};

use pfman_hir::queries::{body, infer};
use pfman_hir::{Database, Program, SourceFile, check};
use salsa::Setter;

const TEXT: &str = "\
float f(float x) {
    float y = x * 2;
    return y;
}

varying float g(varying float v) {
    return v + 1;
}

surface s(float px_rc_ci[3], float Kd = 1) {
    px_rc_ci = Kd * {1, 0, 0};
}
";

fn setup() -> (Database, Arc<Mutex<Vec<String>>>, SourceFile, Program) {
    let log = Arc::new(Mutex::new(Vec::new()));
    let db = Database::with_log(log.clone());
    let file = SourceFile::new(&db, "a.pf".into(), TEXT.into());
    let program = Program::new(&db, vec![file]);
    (db, log, file, program)
}

/// Runs everything `pfman check` runs, and returns the executed queries' names
/// (without their ids), draining the log.
fn run(db: &Database, log: &Arc<Mutex<Vec<String>>>, program: Program) -> Vec<String> {
    let out = check(db, program);
    assert!(
        out.iter().all(|(_, ds)| ds.is_empty()),
        "expected a clean file: {out:?}"
    );
    let mut l = log.lock().unwrap_or_else(|e| e.into_inner());
    l.drain(..).collect()
}

fn count(executed: &[String], query: &str) -> usize {
    executed
        .iter()
        .filter(|e| e.starts_with(&format!("{query}(")))
        .count()
}

#[test]
fn first_check_runs_every_body_once() {
    let (db, log, _file, program) = setup();
    let executed = run(&db, &log, program);
    assert_eq!(count(&executed, "infer"), 3, "{executed:#?}");
    assert_eq!(count(&executed, "body"), 3);
    assert_eq!(count(&executed, "program_diagnostics"), 1);
    // a second check with no edit runs nothing
    assert!(run(&db, &log, program).is_empty());
}

#[test]
fn edit_inside_one_body_reruns_only_that_body() {
    let (mut db, log, file, program) = setup();
    run(&db, &log, program);
    let edited = TEXT.replace("return v + 1;", "return v + 2;");
    file.set_text(&mut db).to(edited);
    let executed = run(&db, &log, program);
    // g's body and inference re-ran, nothing else's
    assert_eq!(count(&executed, "infer"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "body"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "fn_diagnostics"), 1, "{executed:#?}");
    // the item tree was recomputed but came out equal: the file environment
    // (signatures, overload sets) was not rebuilt
    assert_eq!(count(&executed, "file_env"), 0, "{executed:#?}");
    assert_eq!(count(&executed, "item_diagnostics"), 0, "{executed:#?}");
    // and the re-run inference is the one of `g` (item 1)
    let g = infer(&db, file, 1);
    assert_eq!(g.calls.len(), 0);
    assert!(body(&db, file, 1).root.is_some());
}

#[test]
fn whitespace_and_comment_edits_rerun_no_inference() {
    let (mut db, log, file, program) = setup();
    run(&db, &log, program);
    // inside a body, between items, and a comment
    let edited = TEXT
        .replace("float y = x * 2;", "float   y =  x * 2; // doubled")
        .replace("\n\nvarying", "\n\n/* g */\n\n\nvarying");
    file.set_text(&mut db).to(edited);
    let executed = run(&db, &log, program);
    assert_eq!(count(&executed, "infer"), 0, "{executed:#?}");
    assert_eq!(count(&executed, "file_env"), 0, "{executed:#?}");
    // the moved bodies were lowered again (their text moved), and came out equal
    assert!(
        count(&executed, "body_with_source_map") >= 1,
        "{executed:#?}"
    );
}

#[test]
fn whole_program_checks_do_not_rerun_inference() {
    let (mut db, log, file, program) = setup();
    run(&db, &log, program);
    // an edit that changes f's inference result (a new call) re-runs the
    // whole-program checks, which read the other bodies' cached inference
    let edited = TEXT.replace("return y;", "return y + g(1) * 0;");
    file.set_text(&mut db).to(edited);
    let out = check(&db, program);
    let executed: Vec<String> = log
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .drain(..)
        .collect();
    assert_eq!(count(&executed, "program_diagnostics"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "infer"), 1, "{executed:#?}");
    // f calls g with a uniform argument: fine; the uniform result of f cannot take
    // g's varying result, so exactly one error (E0204) appears
    let codes: Vec<&str> = out
        .iter()
        .flat_map(|(_, ds)| ds.iter().map(|d| d.code.as_str()))
        .collect();
    assert_eq!(codes, ["E0204"], "{out:#?}");
}

#[test]
fn item_ids_are_stable_when_bodies_change() {
    let (mut db, _log, file, _program) = setup();
    let before = pfman_hir::queries::item_tree(&db, file).clone();
    file.set_text(&mut db)
        .to(TEXT.replace("x * 2", "x * 3 + 1"));
    let after = pfman_hir::queries::item_tree(&db, file).clone();
    assert_eq!(before, after);
    assert_eq!(after.items.len(), 3);
}

#[test]
fn an_edit_that_moves_later_functions_reruns_only_its_own_inference() {
    let (mut db, log, file, program) = setup();
    run(&db, &log, program);
    // a new line in f's body moves g and s down
    let edited = TEXT.replace("float y = x * 2;", "float y = x * 2;\n    y = y + 1;");
    file.set_text(&mut db).to(edited);
    let executed = run(&db, &log, program);
    assert_eq!(count(&executed, "infer"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "body"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "file_env"), 0, "{executed:#?}");
    // g's and s's diagnostics moved with them (cheap, from cached inference)
    let out = check(&db, program);
    assert!(out.iter().all(|(_, ds)| ds.is_empty()));
}

#[test]
fn an_edit_in_one_file_rechecks_that_file_alone() {
    let log = Arc::new(Mutex::new(Vec::new()));
    let mut db = Database::with_log(log.clone());
    let others: Vec<SourceFile> = (0..20)
        .map(|i| {
            SourceFile::builder(
                format!("o{i}.pf"),
                format!("float o{i}(float x) {{ return x; }}\n"),
            )
            .durability(salsa::Durability::MEDIUM)
            .new(&db)
        })
        .collect();
    let file = SourceFile::new(&db, "a.pf".into(), TEXT.into());
    let mut files = others.clone();
    files.push(file);
    let program = Program::new(&db, files);
    run(&db, &log, program);
    file.set_text(&mut db)
        .to(TEXT.replace("return v + 1;", "return v + 2;"));
    let executed = run(&db, &log, program);
    // one file's check re-ran; the others answered from their memos
    assert_eq!(count(&executed, "check_file"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "parse"), 1, "{executed:#?}");
    assert_eq!(count(&executed, "infer"), 1, "{executed:#?}");
}

#[test]
fn an_edit_inside_a_body_is_reparsed_incrementally() {
    use pfman_hir::Db as _;
    use pfman_syntax::reparse::Reparsed;
    let (mut db, log, file, program) = setup();
    run(&db, &log, program);
    // a digit (one token), then a statement (one body)
    file.set_text(&mut db)
        .to(TEXT.replace("return v + 1;", "return v + 2;"));
    run(&db, &log, program);
    file.set_text(&mut db)
        .to(TEXT.replace("return v + 1;", "v = v * 3; return v + 2;"));
    run(&db, &log, program);
    let counts = db.reparse_cache().map(|c| c.counts()).unwrap_or_default();
    assert_eq!(counts.get(&Reparsed::Token), Some(&1), "{counts:?}");
    assert_eq!(counts.get(&Reparsed::Block), Some(&1), "{counts:?}");
    // and the parse is the full one's
    assert_eq!(
        pfman_hir::queries::parse(&db, file),
        &pfman_syntax::parse(file.text(&db))
    );
}

#[test]
fn items_an_edit_did_not_touch_are_not_lowered_again() {
    use pfman_hir::Db as _;
    use pfman_hir::queries::{ast_id_map, item_tree, parse};
    let (mut db, log, file, program) = setup();
    run(&db, &log, program);
    let lowered = |db: &Database| db.reparse_cache().map(|c| c.lowered()).unwrap_or_default();
    // the file's three items and the prelude's, each lowered once
    let (first, _) = lowered(&db);
    assert!(first > 3, "{first}");
    // edits inside a body, of a doc comment, of a header, a new item, a removed one
    let edits = [
        TEXT.replace("return v + 1;", "return v + 2;"),
        TEXT.replace("varying float g", "// twice\nvarying float g"),
        TEXT.replace("varying float g", "// twice, and more\nvarying float g"),
        TEXT.replace("float f(float x)", "float f(float x, float z)"),
        TEXT.replace("surface s", "uniform float K = 2, L;\nsurface s"),
        TEXT.replace(
            "float f(float x) {\n    float y = x * 2;\n    return y;\n}\n",
            "",
        ),
    ];
    // each edit, then back to the text before it
    for text in edits.iter().flat_map(|t| [t.clone(), TEXT.to_string()]) {
        let before = lowered(&db);
        file.set_text(&mut db).to(text.clone());
        let (tree, map) = pfman_hir::lower::lower_items(&parse(&db, file).tree());
        assert_eq!(item_tree(&db, file), &tree, "{text}");
        assert_eq!(ast_id_map(&db, file), &map, "{text}");
        let after = lowered(&db);
        // at most the edited item (and the one after it, whose doc comment
        // may have changed) lowered again
        assert!(after.0 - before.0 <= 2, "{before:?} → {after:?}: {text}");
        assert!(after.1 > before.1, "nothing reused: {text}");
        log.lock().unwrap_or_else(|e| e.into_inner()).clear();
    }
}

/// What the random edits insert.
const PIECES: &[&str] = &[
    "",
    "x",
    "7",
    " ",
    "\n",
    ";",
    "{",
    "}",
    "// note\n",
    "/*",
    "float q(float a) { return a; }\n",
    "typedef float T;",
    "uniform float K = 2;",
    ", float z",
];

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 150, ..Default::default() })]

    /// After any sequence of edits, the incrementally built item tree and AST
    /// id map are those of lowering the whole file again.
    #[test]
    fn incremental_items_equal_a_full_lowering(
        edits in proptest::collection::vec(
            (0.0..1.0f64, 0usize..8, proptest::sample::select(PIECES)),
            1..8,
        )
    ) {
        use pfman_hir::queries::{ast_id_map, item_tree, parse};
        let (mut db, _log, file, _program) = setup();
        let mut text = TEXT.to_string();
        let _ = item_tree(&db, file);
        for (at, len, piece) in edits {
            let mut a = ((text.len() as f64) * at) as usize;
            while !text.is_char_boundary(a) {
                a -= 1;
            }
            let mut b = (a + len).min(text.len());
            while !text.is_char_boundary(b) {
                b += 1;
            }
            text.replace_range(a..b, piece);
            file.set_text(&mut db).to(text.clone());
            let (tree, map) = pfman_hir::lower::lower_items(&pfman_syntax::parse(&text).tree());
            proptest::prop_assert_eq!(parse(&db, file), &pfman_syntax::parse(&text));
            proptest::prop_assert_eq!(item_tree(&db, file), &tree);
            proptest::prop_assert_eq!(ast_id_map(&db, file), &map);
        }
    }
}
