//! Choosing automatic formats is a salsa query per shader: an edit in an
//! unrelated function does not run the choice again; an edit to the shader does.
//! (The analysis' own query, `pfman_hir::autofix::auto_diagnostics`, is not run
//! again even for an edit in the same file.)

use std::sync::{Arc, Mutex};

use pfman_hir::{Database, Program, SourceFile};
use salsa::Setter;

const SHADER: &str = "\
float unrelated_here(float x) {
    return x + 1;
}

surface a(unsigned fixed px_rc_cs[3], float px_rc_ci[3], float Kd = 0.5) {
    unsigned fixed c[3] = px_rc_cs * Kd;
    px_rc_ci = c;
}
";

const OTHER: &str = "float unrelated(float x) {\n    return x + 1;\n}\n";

fn runs(log: &Arc<Mutex<Vec<String>>>, what: &str) -> usize {
    let mut l = log.lock().unwrap_or_else(|e| e.into_inner());
    let n = l.iter().filter(|e| e.starts_with(what)).count();
    l.clear();
    n
}

#[test]
fn the_choice_runs_once_until_the_shader_changes() {
    let log = Arc::new(Mutex::new(Vec::new()));
    let mut db = Database::with_log(log.clone());
    let a = SourceFile::new(&db, "a.pf".into(), SHADER.into());
    let b = SourceFile::new(&db, "b.pf".into(), OTHER.into());
    let program = Program::new(&db, vec![a, b]);
    let index = pfman_codegen::find_function(&db, a, "a").expect("a is defined");
    let first = pfman_codegen::autofix::chosen_formats(&db, program, a, index)
        .clone()
        .expect("chosen");
    assert_eq!(runs(&log, "chosen_formats("), 1);
    // an edit in another file's function: not chosen again
    b.set_text(&mut db)
        .to("float unrelated(float x) {\n    return x + 2;\n}\n".into());
    let again = pfman_codegen::autofix::chosen_formats(&db, program, a, index)
        .clone()
        .expect("chosen");
    assert_eq!(runs(&log, "chosen_formats("), 0);
    assert_eq!(first, again);
    // an edit to the shader: chosen anew, with the new range
    a.set_text(&mut db).to(SHADER.replace("Kd = 0.5", "Kd = 2"));
    let edited = pfman_codegen::autofix::chosen_formats(&db, program, a, index)
        .clone()
        .expect("chosen");
    assert_eq!(runs(&log, "chosen_formats("), 1);
    assert!(
        edited.rows.iter().any(|r| r.name == "c" && r.hi == 2.0),
        "{edited:?}"
    );
}

#[test]
fn the_analysis_is_not_run_again_for_an_edit_in_another_function_of_the_file() {
    let log = Arc::new(Mutex::new(Vec::new()));
    let mut db = Database::with_log(log.clone());
    let a = SourceFile::new(&db, "a.pf".into(), SHADER.into());
    let index = pfman_codegen::find_function(&db, a, "a").expect("a is defined");
    assert!(pfman_hir::autofix::auto_diagnostics(&db, a, index).is_empty());
    assert_eq!(runs(&log, "auto_diagnostics("), 1);
    a.set_text(&mut db).to(SHADER.replace("x + 1", "x + 3"));
    assert!(pfman_hir::autofix::auto_diagnostics(&db, a, index).is_empty());
    assert_eq!(runs(&log, "auto_diagnostics("), 0);
}
