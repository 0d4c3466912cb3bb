//! Formatting a shader of the database: the one layout of `pfman_syntax::format`
//! (described in `docs/formatting.md`), as edits of the file, for the whole file or
//! the part of it a range touches. `pfman fmt` and the language server's document
//! and range formatting both come here or to `pfman_syntax::format` directly.

use pfman_diag::{Diagnostic, FileId, Span};
use pfman_hir::queries::parse;
use pfman_syntax::SyntaxError;
use pfman_syntax::format::{edits_in_range, format_parsed};

use crate::diagnostics::is_scene;
use crate::nav::TextEdit;
use crate::{Db, SourceFile, TextRange};

/// The edits that format `file` (or, with `range`, those touching it), or the
/// syntax errors that keep it from being formatted. A scene (`.rib`) has no
/// layout of ours: no edits.
pub fn format(
    db: &dyn Db,
    file: SourceFile,
    range: Option<TextRange>,
) -> Result<Vec<TextEdit>, Vec<SyntaxError>> {
    if is_scene(db, file) {
        return Ok(Vec::new());
    }
    let mut edits = format_parsed(parse(db, file))?;
    if let Some(range) = range {
        edits = edits_in_range(edits, range);
    }
    Ok(edits
        .into_iter()
        .map(|e| TextEdit {
            file,
            range: e.range,
            new_text: e.text,
        })
        .collect())
}

/// A syntax error of a file that is not formatted, as the diagnostic `pfman check`
/// reports for it.
pub fn syntax_diagnostic(e: &SyntaxError, file: FileId) -> Diagnostic {
    let span = Span::new(
        file,
        usize::from(e.range.start())..usize::from(e.range.end()),
    );
    let d = Diagnostic::error(e.code, e.message.clone()).at_with(span, "");
    match &e.help {
        Some(h) => d.with_help(h.clone()),
        None => d,
    }
}

/// Why `errors` keep a file from being formatted, in one line for an editor:
/// the first error and how many there are.
pub fn not_formatted_message(errors: &[SyntaxError]) -> String {
    match errors.first() {
        None => "the file was not formatted".to_string(),
        Some(e) => format!(
            "not formatted: the file has {} (first: {} {}); fix {} first",
            if errors.len() == 1 {
                "a syntax error".to_string()
            } else {
                format!("{} syntax errors", errors.len())
            },
            e.code,
            e.message,
            if errors.len() == 1 { "it" } else { "them" }
        ),
    }
}
