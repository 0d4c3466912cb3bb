//! Diagnostics with positions: per function (from inference and the source map),
//! per file (item-level rules, in `items`), per program (rules across functions
//! and files: prototypes against definitions, recursion, the one light pass, in
//! `program`), and [`check`], which gathers them all.

mod items;
mod program;
pub mod reach;

pub use items::item_diagnostics;
pub use program::program_diagnostics;
pub use reach::{Unreached, reached_errors, unreached_errors};

use pfman_diag::{Diagnostic, FileId, Severity, Span};
use pfman_syntax::{TextRange, TextSize};

use crate::db::{Db, Program, SourceFile};
use crate::diag::{Anchor, BodyDiag, LabelAt};
use crate::item_tree::ItemLoc;
use crate::lower::BodySourceMap;
use crate::queries::{ast_id_map, body, body_source_map, defined_functions, infer, parse};

/// A diagnostic with byte ranges, ready for [`pfman_diag`].
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct FileDiagnostic {
    pub code: String,
    pub severity: Severity,
    pub message: String,
    pub file: SourceFile,
    pub range: TextRange,
    pub label: String,
    pub labels: Vec<(SourceFile, TextRange, String)>,
    pub notes: Vec<String>,
    pub help: Option<String>,
    /// A fix a code action can apply: replace `range` of `file` with the text.
    pub fix: Option<(TextRange, String)>,
}

impl FileDiagnostic {
    /// Converts to a [`pfman_diag::Diagnostic`]; `file_id` names the files the caller
    /// registered in its [`pfman_diag::Files`] (labels in other files, such as the
    /// prelude, become notes).
    pub fn to_diagnostic(
        &self,
        db: &dyn Db,
        file_id: &dyn Fn(SourceFile) -> Option<FileId>,
    ) -> Diagnostic {
        let mut d = Diagnostic::new(self.severity, self.code.clone(), self.message.clone());
        if let Some(id) = file_id(self.file) {
            d = d.at_with(
                Span::new(
                    id,
                    usize::from(self.range.start())..usize::from(self.range.end()),
                ),
                self.label.clone(),
            );
        }
        for (f, r, msg) in &self.labels {
            match file_id(*f) {
                Some(id) => {
                    d = d.with_label(
                        Span::new(id, usize::from(r.start())..usize::from(r.end())),
                        msg.clone(),
                    );
                }
                None => {
                    d = d.with_note(format!(
                        "{} ({}): {msg}",
                        f.path(db),
                        usize::from(r.start())
                    ));
                }
            }
        }
        for n in &self.notes {
            d = d.with_note(n.clone());
        }
        if let Some(h) = &self.help {
            d = d.with_help(h.clone());
        }
        d
    }
}

fn shift(r: TextRange, by: TextSize) -> TextRange {
    r + by
}

/// Start of item `index` in its file.
fn item_offset(db: &dyn Db, file: SourceFile, index: u32) -> TextSize {
    ast_id_map(db, file)
        .items
        .get(index as usize)
        .map_or(TextSize::from(0), |s| s.node.start())
}

fn item_name_range(db: &dyn Db, loc: ItemLoc) -> TextRange {
    ast_id_map(db, loc.file)
        .items
        .get(loc.index as usize)
        .map_or(TextRange::default(), |s| s.name.unwrap_or(s.node))
}

/// Converts a body diagnostic of function `index` in `file`.
fn convert(
    db: &dyn Db,
    file: SourceFile,
    index: u32,
    map: &BodySourceMap,
    d: &BodyDiag,
) -> FileDiagnostic {
    let off = item_offset(db, file, index);
    let at = |a: Anchor| shift(map.anchor(a), off);
    FileDiagnostic {
        code: d.code.to_string(),
        severity: d.severity,
        message: d.message.clone(),
        file,
        range: at(d.at),
        label: d.label.clone(),
        labels: d
            .labels
            .iter()
            .map(|(l, m)| match l {
                LabelAt::Here(a) => (file, at(*a), m.clone()),
                LabelAt::Item(loc) => (loc.file, item_name_range(db, *loc), m.clone()),
            })
            .collect(),
        notes: d.notes.clone(),
        help: d.help.clone(),
        fix: d.fix.as_ref().map(|(a, t)| (at(*a), t.clone())),
    }
}

/// The diagnostics of one function body (lowering and inference).
#[salsa::tracked(returns(ref))]
pub fn fn_diagnostics(db: &dyn Db, file: SourceFile, index: u32) -> Vec<FileDiagnostic> {
    let map = body_source_map(db, file, index);
    let b = body(db, file, index);
    let inf = infer(db, file, index);
    b.lower_diags
        .iter()
        .chain(inf.diagnostics.iter())
        .chain(crate::autofix::auto_diagnostics(db, file, index).iter())
        .map(|d| convert(db, file, index, map, d))
        .collect()
}

/// A file's syntax errors as [`FileDiagnostic`]s.
fn syntax_diagnostics(db: &dyn Db, file: SourceFile) -> Vec<FileDiagnostic> {
    parse(db, file)
        .errors()
        .iter()
        .map(|e| FileDiagnostic {
            code: e.code.to_string(),
            severity: Severity::Error,
            message: e.message.clone(),
            file,
            range: e.range,
            label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: e.help.clone(),
            fix: None,
        })
        .collect()
}

/// The semantic diagnostics of one file alone (items and bodies; not the
/// whole-program rules).
pub fn file_diagnostics(db: &dyn Db, file: SourceFile) -> Vec<FileDiagnostic> {
    let mut out = item_diagnostics(db, file).clone();
    for i in defined_functions(db, file) {
        out.extend(fn_diagnostics(db, file, i).iter().cloned());
    }
    out
}

/// Checks a program: syntax and semantic diagnostics of every file, sorted by
/// location within each file, files in the program's order.
pub fn check(db: &dyn Db, program: Program) -> Vec<(SourceFile, Vec<FileDiagnostic>)> {
    checked(db, program).clone()
}

/// [`check`]'s result, kept: the code generator asks for the errors a unit
/// reaches once per shading function, which would otherwise gather and sort a
/// program's diagnostics each time (quadratic in the number of functions).
#[salsa::tracked(returns(ref))]
pub(crate) fn checked(db: &dyn Db, program: Program) -> Vec<(SourceFile, Vec<FileDiagnostic>)> {
    let files = program.files(db).clone();
    files
        .iter()
        .map(|&f| {
            db.unwind_if_revision_cancelled();
            (f, check_file(db, program, f).clone())
        })
        .collect()
}

/// The syntax and semantic diagnostics of one file of `program` (its part of
/// [`check`]), sorted by location. Memoized per file: after an edit, a file the
/// edit does not affect answers from its memo (the whole-program rules are
/// re-verified, not re-run, unless what they read changed).
#[salsa::tracked(returns(ref))]
pub fn check_file(db: &dyn Db, program: Program, file: SourceFile) -> Vec<FileDiagnostic> {
    let prog = program_diagnostics(db, program);
    let mut ds = syntax_diagnostics(db, file);
    ds.extend(file_diagnostics(db, file));
    ds.extend(prog.iter().filter(|d| d.file == file).cloned());
    ds.sort_by(|a, b| {
        (a.range.start(), a.range.end(), &a.code).cmp(&(b.range.start(), b.range.end(), &b.code))
    });
    ds.dedup();
    ds
}

/// Checks the files of `files` named by `ids` as one program, in a fresh
/// database, and returns [`pfman_diag::Diagnostic`]s (syntax and semantic) in
/// those files' ids. The one-call form for the command line.
pub fn diagnose_files(files: &pfman_diag::Files, ids: &[FileId]) -> Vec<Diagnostic> {
    diagnose_files_with(files, ids, |_, _| Vec::new())
}

/// [`diagnose_files`], plus what `more` finds in the same database and program
/// after the semantic checks (the command line adds the code generator's
/// pixel-memory check this way, without building a second database).
pub fn diagnose_files_with(
    files: &pfman_diag::Files,
    ids: &[FileId],
    more: impl FnOnce(&crate::db::Database, Program) -> Vec<FileDiagnostic>,
) -> Vec<Diagnostic> {
    let db = crate::db::Database::new();
    let sources: Vec<(SourceFile, FileId)> = ids
        .iter()
        .map(|&id| {
            let path = files.name(id).unwrap_or_default().to_string();
            let text = files.text(id).unwrap_or_default().to_string();
            (SourceFile::new(&db, path, text), id)
        })
        .collect();
    let program = Program::new(&db, sources.iter().map(|(s, _)| *s).collect());
    let lookup = |f: SourceFile| sources.iter().find(|(s, _)| *s == f).map(|(_, id)| *id);
    let mut found: Vec<FileDiagnostic> = check(&db, program)
        .into_iter()
        .flat_map(|(_, ds)| ds)
        .collect();
    found.extend(more(&db, program));
    found
        .into_iter()
        .map(|d| d.to_diagnostic(&db, &lookup))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnose_files_maps_spans_to_the_callers_ids() {
        let mut files = pfman_diag::Files::new();
        let a = files.add("a.pf", "float f(float x) {\n    return x + y;\n}\n");
        let b = files.add("b.pf", "float g(float x) {\n    return x;\n}\n");
        let ds = diagnose_files(&files, &[a, b]);
        assert_eq!(ds.len(), 1, "{ds:?}");
        let d = &ds[0];
        assert_eq!(d.code, "E0101");
        let span = d.primary.clone().map(|s| (s.file, s.range));
        // `y` is at byte 34 of a.pf
        assert_eq!(span, Some((a, 34..35)));
        assert!(d.help.is_some());
    }
}
