//! Test fixtures: source text with a `$0` cursor marker, optionally several files
//! (`//- name.pf` lines start a file).

use salsa::Setter as _;

use crate::{Database, Program, SourceFile, TextSize};

pub struct Fixture {
    pub db: Database,
    pub program: Program,
    /// The file holding the cursor, and the cursor.
    pub file: SourceFile,
    pub offset: TextSize,
}

pub fn fixture(text: &str) -> Fixture {
    let mut parts: Vec<(String, String)> = Vec::new();
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("//- ") {
            parts.push((name.trim().to_string(), String::new()));
        } else {
            if parts.is_empty() {
                parts.push(("main.pf".to_string(), String::new()));
            }
            let last = parts.last_mut().unwrap();
            last.1.push_str(line);
            last.1.push('\n');
        }
    }
    if parts.is_empty() {
        parts.push(("main.pf".to_string(), String::new()));
    }
    let mut db = Database::default();
    let mut files = Vec::new();
    let mut cursor = None;
    for (name, mut src) in parts {
        if let Some(at) = src.find("$0") {
            src.replace_range(at..at + 2, "");
            cursor = Some((files.len(), TextSize::from(at as u32)));
        }
        files.push(SourceFile::new(&db, name, src));
    }
    let program = Program::new(&db, Vec::new());
    program.set_files(&mut db).to(files.clone());
    let (i, offset) = cursor.unwrap_or((0, TextSize::from(0)));
    Fixture {
        file: files[i],
        db,
        program,
        offset,
    }
}

impl Fixture {
    /// The text of `range` in the cursor's file.
    pub fn slice(&self, file: SourceFile, r: crate::TextRange) -> String {
        file.text(&self.db)[usize::from(r.start())..usize::from(r.end())].to_string()
    }
    /// `name.pf:line:col` of an offset (1-based), for readable snapshots.
    pub fn place(&self, file: SourceFile, o: TextSize) -> String {
        let text = file.text(&self.db);
        let before = &text[..usize::from(o)];
        let line = before.matches('\n').count() + 1;
        let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        format!("{}:{line}:{col}", file.path(&self.db))
    }
}
