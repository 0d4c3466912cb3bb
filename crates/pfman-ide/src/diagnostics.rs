//! The checker's diagnostics of one file of a program.

use pfman_diag::Severity;
use pfman_hir::FileDiagnostic;

use crate::{Db, Program, SourceFile, TextRange};

/// A diagnostic of one file: byte ranges, labels in any file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IdeDiagnostic {
    pub code: String,
    pub severity: Severity,
    /// The message, with the help line appended.
    pub message: String,
    pub range: TextRange,
    /// Secondary labels: where and what.
    pub related: Vec<(SourceFile, TextRange, String)>,
}

/// A semantic model (or code generator) diagnostic in the editor's form.
pub fn convert(d: &FileDiagnostic) -> IdeDiagnostic {
    let mut message = d.message.clone();
    if !d.label.is_empty() && d.label != d.message {
        message.push_str(&format!(" ({})", d.label));
    }
    for n in &d.notes {
        message.push_str(&format!("\nnote: {n}"));
    }
    if let Some(h) = &d.help {
        message.push_str(&format!("\nhelp: {h}"));
    }
    IdeDiagnostic {
        code: d.code.clone(),
        severity: d.severity,
        message,
        range: d.range,
        related: d.labels.clone(),
    }
}

/// The diagnostics of `file`, checked with the rest of `program` (prototypes and
/// definitions in other files count).
pub fn file_diagnostics(db: &dyn Db, program: Program, file: SourceFile) -> Vec<IdeDiagnostic> {
    pfman_hir::check(db, program)
        .into_iter()
        .filter(|(f, _)| *f == file)
        .flat_map(|(_, ds)| ds.into_iter().map(|d| convert(&d)).collect::<Vec<_>>())
        .collect()
}
