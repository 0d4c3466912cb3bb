//! `compile_shader` is a salsa query: compiling again after an unrelated edit
//! reuses the unit; an edit to the shader's body compiles it anew.

use std::sync::{Arc, Mutex};

use pfman_hir::{Database, Program, SourceFile};
use salsa::Setter;

const SHADERS: &str = "\
float half(float x) {
    return x / 2;
}

surface grey(float px_rc_ci[3], float Kd = 1) {
    px_rc_ci = {half(Kd), half(Kd), half(Kd)};
}
";

const OTHER: &str = "float unrelated(float x) {\n    return x + 1;\n}\n";

fn compiled(log: &Arc<Mutex<Vec<String>>>) -> usize {
    let mut l = log.lock().unwrap_or_else(|e| e.into_inner());
    let n = l.iter().filter(|e| e.starts_with("compiled_unit(")).count();
    l.clear();
    n
}

#[test]
fn a_unit_is_compiled_once_until_what_it_read_changes() {
    let log = Arc::new(Mutex::new(Vec::new()));
    let mut db = Database::with_log(log.clone());
    let a = SourceFile::new(&db, "a.pf".into(), SHADERS.into());
    let b = SourceFile::new(&db, "b.pf".into(), OTHER.into());
    let program = Program::new(&db, vec![a, b]);
    let index = pfman_codegen::find_function(&db, a, "grey").expect("grey is defined");
    let first = pfman_codegen::compile_shader(&db, program, a, index).expect("compiles");
    assert_eq!(compiled(&log), 1);
    // asked again: the same unit, not compiled again
    let again = pfman_codegen::compile_shader(&db, program, a, index).expect("compiles");
    assert_eq!(compiled(&log), 0);
    assert_eq!(first.functions(), again.functions());
    // an edit to another file's function body changes neither this file's
    // errors nor any signature: the unit is reused
    b.set_text(&mut db)
        .to("float unrelated(float x) {\n    return x + 2;\n}\n".into());
    pfman_codegen::compile_shader(&db, program, a, index).expect("compiles");
    assert_eq!(compiled(&log), 0);
    // an edit to the shader's helper: compiled anew, with the new body
    a.set_text(&mut db).to(SHADERS.replace("x / 2", "x / 4"));
    let edited = pfman_codegen::compile_shader(&db, program, a, index).expect("compiles");
    assert_eq!(compiled(&log), 1);
    assert_eq!(edited.functions(), first.functions());
}
