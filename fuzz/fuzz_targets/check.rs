//! The checker on parsed files: one shader through the salsa database and
//! `pfman_ide::diagnostics` (what `pfman check` and the language server run),
//! then a one-character edit through a setter and the diagnostics again (the
//! incremental path). No panic; every diagnostic is coded and points inside its
//! file's text; every diagnostic renders.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pfman_ide::{Config, Database, FileRegistry, Program, SourceFile};
use salsa::Setter;

fn check(db: &Database, program: Program, file: SourceFile, text: &str) {
    let mut reg = FileRegistry::new();
    let diags = pfman_ide::diagnostics(db, program, file, &Config::default(), &mut reg);
    let files = reg.files();
    for d in &diags {
        assert!(!d.code.is_empty(), "{d:?}");
        if let Some(s) = &d.primary {
            let len = files.text(s.file).map_or(text.len(), str::len);
            assert!(s.range.start <= s.range.end && s.range.end <= len, "{d:?}");
        }
        let _ = pfman_diag::render_human(files, d, false);
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut db = Database::new();
    let file = SourceFile::new(&db, "fuzz.pf".into(), text.to_string());
    let program = Program::new(&db, vec![file]);
    check(&db, program, file, text);
    // an edit in the middle, through a setter: the incremental path
    let mid = (0..=text.len() / 2)
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0);
    let edited = format!("{} {}", &text[..mid], &text[mid..]);
    file.set_text(&mut db).to(edited.clone());
    check(&db, program, file, &edited);
});
