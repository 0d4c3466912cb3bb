//! Checks the files named on the command line and prints the diagnostics
//! (a development aid; `pfman check` is the user-facing command).
use pfman_hir::{Database, Program, SourceFile};

fn main() {
    let db = Database::new();
    let mut files = Vec::new();
    let mut store = pfman_diag::Files::new();
    let mut ids = Vec::new();
    for path in std::env::args().skip(1) {
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("{path}: {e}");
                continue;
            }
        };
        ids.push(store.add(path.clone(), text.clone()));
        files.push(SourceFile::new(&db, path, text));
    }
    if std::env::var_os("PF_PRELUDE").is_some()
        && let Some(p) = pfman_hir::Db::prelude(&db)
    {
        ids.push(store.add("<prelude>", p.text(&db).clone()));
        files.push(p);
    }
    let program = Program::new(&db, files.clone());
    let map: Vec<(SourceFile, pfman_diag::FileId)> =
        files.iter().copied().zip(ids.iter().copied()).collect();
    let lookup = |f: SourceFile| map.iter().find(|(s, _)| *s == f).map(|(_, id)| *id);
    for (_, ds) in pfman_hir::check(&db, program) {
        for d in ds {
            print!(
                "{}",
                pfman_diag::render_human(&store, &d.to_diagnostic(&db, &lookup), false)
            );
        }
    }
}
