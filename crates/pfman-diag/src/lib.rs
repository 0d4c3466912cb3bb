//! `pfman-diag` owns the one diagnostic type that every pfman crate reports in
//! (syntax, semantic model, code generation, scenes, instruction streams, the
//! command line) and its renderings.
//!
//! Entry points:
//! - [`Diagnostic`]: a stable code, a [`Severity`], a message, an optional primary
//!   [`Span`] with its own label, secondary [`Label`]s, notes and a help line.
//! - [`Files`]: the source texts diagnostics point into, with byte offset →
//!   line/column conversion ([`Files::position`], over the `line-index` crate's
//!   table, the one the language server uses).
//! - [`render_human`]: codespan-reporting's terminal rendering, with or without
//!   ANSI colors; [`to_json`]: one JSON object per diagnostic, the shape that
//!   `pfman check --message-format json` prints.
//!
//! Invariants: nothing here panics on a span that does not fit its file (spans are
//! clamped to the text and to character boundaries); lines and columns are
//! 1-based, columns count characters, offsets count bytes.

use std::fmt;
use std::ops::Range;

use codespan_reporting::diagnostic as cs;
use codespan_reporting::term;
use line_index::{LineIndex, TextSize, WideEncoding};
use serde_json::{Value, json};

/// How bad a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    Error,
    Warning,
    Note,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Note => "note",
        }
    }
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Identifies a file in a [`Files`] store.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FileId(pub u32);

/// A byte range in one file.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Span {
    pub file: FileId,
    pub range: Range<usize>,
}

impl Span {
    pub fn new(file: FileId, range: Range<usize>) -> Span {
        Span { file, range }
    }
}

/// A secondary place that helps explain a diagnostic.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// One diagnostic.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Diagnostic {
    /// Stable code: `E0001`, `W0203`, … (ranges per owner in docs/diagnostics.md).
    pub code: String,
    pub severity: Severity,
    /// What is wrong, in one sentence.
    pub message: String,
    /// Where it is wrong; `None` only for diagnostics about no place in any file
    /// (a usage error, a file that cannot be read).
    pub primary: Option<Span>,
    /// Text shown under the primary caret (may be empty).
    pub primary_label: String,
    /// Other places that explain why.
    pub labels: Vec<Label>,
    /// Extra facts (`note: …`).
    pub notes: Vec<String>,
    /// What to do about it.
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn new(severity: Severity, code: impl Into<String>, message: impl Into<String>) -> Self {
        Diagnostic {
            code: code.into(),
            severity,
            message: message.into(),
            primary: None,
            primary_label: String::new(),
            labels: Vec::new(),
            notes: Vec::new(),
            help: None,
        }
    }
    pub fn error(code: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(Severity::Error, code, message)
    }
    pub fn warning(code: impl Into<String>, message: impl Into<String>) -> Self {
        Self::new(Severity::Warning, code, message)
    }
    /// Sets the primary span.
    pub fn at(mut self, span: Span) -> Self {
        self.primary = Some(span);
        self
    }
    /// Sets the primary span and the text under its caret.
    pub fn at_with(mut self, span: Span, label: impl Into<String>) -> Self {
        self.primary = Some(span);
        self.primary_label = label.into();
        self
    }
    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
    /// Sort key: file, then start offset, then code (diagnostics without a place first).
    pub fn sort_key(&self) -> (Option<FileId>, usize, usize, String) {
        match &self.primary {
            Some(s) => (Some(s.file), s.range.start, s.range.end, self.code.clone()),
            None => (None, 0, 0, self.code.clone()),
        }
    }
}

/// A 1-based line and column (in characters) with the byte offset it came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Position {
    pub line: usize,
    pub column: usize,
    pub offset: usize,
}

struct File {
    name: String,
    text: String,
    /// Where the lines start (a line ends after its `\n`). It covers the text up
    /// to [`indexed_len`]; offsets past that are clamped to it.
    index: LineIndex,
}

/// How much of `text` the line index covers: all of it, except the tail of a
/// text of 4 GiB or more (the index counts in `u32` and would panic on more;
/// positions in such a tail are clamped to the end of the indexed part).
fn indexed_len(text: &str) -> usize {
    Files::clamp(text, text.len().min(u32::MAX as usize - 1))
}

impl File {
    /// `offset` clamped into the indexed text and to a character boundary.
    fn clamp(&self, offset: usize) -> TextSize {
        let o = Files::clamp(&self.text, offset.min(usize::from(self.index.len())));
        // In range: the index covers fewer than u32::MAX bytes.
        TextSize::new(u32::try_from(o).unwrap_or(u32::MAX))
    }

    /// The 0-based line holding a byte offset (clamped into the file).
    fn line_of(&self, offset: usize) -> usize {
        let o = self.clamp(offset);
        self.index.try_line_col(o).map_or(0, |lc| lc.line as usize)
    }

    /// The index of the last line.
    fn last_line(&self) -> usize {
        self.line_of(self.text.len())
    }
}

/// The source texts that diagnostics point into.
#[derive(Default)]
pub struct Files {
    files: Vec<File>,
}

impl Files {
    pub fn new() -> Files {
        Files::default()
    }

    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>) -> FileId {
        let text: String = text.into();
        let index = LineIndex::new(&text[..indexed_len(&text)]);
        let id = FileId(self.files.len() as u32);
        self.files.push(File {
            name: name.into(),
            text,
            index,
        });
        id
    }

    fn get(&self, id: FileId) -> Option<&File> {
        self.files.get(id.0 as usize)
    }

    pub fn name(&self, id: FileId) -> Option<&str> {
        self.get(id).map(|f| f.name.as_str())
    }

    pub fn text(&self, id: FileId) -> Option<&str> {
        self.get(id).map(|f| f.text.as_str())
    }

    /// Clamps `offset` to the file and back to a character boundary.
    fn clamp(text: &str, offset: usize) -> usize {
        let mut o = offset.min(text.len());
        while !text.is_char_boundary(o) {
            o -= 1;
        }
        o
    }

    /// The line and column of a byte offset (clamped into the file).
    pub fn position(&self, id: FileId, offset: usize) -> Position {
        let Some(f) = self.get(id) else {
            return Position {
                line: 1,
                column: 1,
                offset,
            };
        };
        let at = f.clamp(offset);
        // `at` is on a character boundary inside the index: both answers exist.
        let (line, column) = f
            .index
            .try_line_col(at)
            .and_then(|lc| f.index.to_wide(WideEncoding::Utf32, lc))
            .map_or((0, 0), |wide| (wide.line as usize, wide.col as usize));
        Position {
            line: line + 1,
            column: column + 1,
            offset: usize::from(at),
        }
    }

    fn clamp_range(&self, span: &Span) -> Range<usize> {
        match self.get(span.file) {
            Some(f) => {
                let s = Self::clamp(&f.text, span.range.start);
                let e = Self::clamp(&f.text, span.range.end.max(span.range.start));
                s..e
            }
            None => 0..0,
        }
    }
}

impl<'a> codespan_reporting::files::Files<'a> for Files {
    type FileId = FileId;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<&'a str, codespan_reporting::files::Error> {
        Files::name(self, id).ok_or(codespan_reporting::files::Error::FileMissing)
    }

    fn source(&'a self, id: FileId) -> Result<&'a str, codespan_reporting::files::Error> {
        self.text(id)
            .ok_or(codespan_reporting::files::Error::FileMissing)
    }

    fn line_index(
        &'a self,
        id: FileId,
        byte_index: usize,
    ) -> Result<usize, codespan_reporting::files::Error> {
        let f = self
            .get(id)
            .ok_or(codespan_reporting::files::Error::FileMissing)?;
        Ok(f.line_of(byte_index))
    }

    fn line_range(
        &'a self,
        id: FileId,
        line_index: usize,
    ) -> Result<Range<usize>, codespan_reporting::files::Error> {
        let f = self
            .get(id)
            .ok_or(codespan_reporting::files::Error::FileMissing)?;
        // The range of a line includes its `\n`; the last line runs to the end.
        let range = u32::try_from(line_index)
            .ok()
            .and_then(|line| f.index.line(line))
            .ok_or(codespan_reporting::files::Error::LineTooLarge {
                given: line_index,
                max: f.last_line(),
            })?;
        let end = if line_index == f.last_line() {
            f.text.len()
        } else {
            usize::from(range.end())
        };
        Ok(usize::from(range.start())..end)
    }
}

fn to_codespan(files: &Files, d: &Diagnostic) -> cs::Diagnostic<FileId> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
        Severity::Note => cs::Severity::Note,
    };
    let mut labels = Vec::new();
    if let Some(p) = &d.primary {
        labels
            .push(cs::Label::primary(p.file, files.clamp_range(p)).with_message(&d.primary_label));
    }
    for l in &d.labels {
        labels.push(
            cs::Label::secondary(l.span.file, files.clamp_range(&l.span)).with_message(&l.message),
        );
    }
    let mut notes = d.notes.clone();
    if let Some(h) = &d.help {
        notes.push(format!("help: {h}"));
    }
    cs::Diagnostic::new(severity)
        .with_code(&d.code)
        .with_message(&d.message)
        .with_labels(labels)
        .with_notes(notes)
}

/// Renders one diagnostic for a terminal, in codespan-reporting's rich style:
/// `error[E0001]: …`, `┌─ file:line:col`, the source line with a caret, notes and
/// help. With `color`, ANSI escapes are included.
pub fn render_human(files: &Files, d: &Diagnostic, color: bool) -> String {
    let config = term::Config::default();
    let diag = to_codespan(files, d);
    let rendered = if color {
        let mut buf = term::termcolor::Buffer::ansi();
        let styles = term::Styles::default();
        let mut w = term::StylesWriter::new(&mut buf, &styles);
        term::emit_to_write_style(&mut w, &config, files, &diag)
            .ok()
            .map(|()| String::from_utf8_lossy(buf.as_slice()).into_owned())
    } else {
        term::emit_into_string(&config, files, &diag).ok()
    };
    // codespan only fails on a missing file; fall back to a one-line form.
    rendered.unwrap_or_else(|| format!("{}[{}]: {}\n", d.severity, d.code, d.message))
}

fn position_json(p: Position) -> Value {
    json!({"line": p.line, "column": p.column, "offset": p.offset})
}

/// One diagnostic as a JSON object:
/// `{"file", "severity", "code", "message", "label", "start", "end", "labels", "notes", "help"}`
/// (`label`: what the primary span's caret says, often empty).
/// `file`, `start` and `end` are `null` for a diagnostic with no place.
pub fn to_json(files: &Files, d: &Diagnostic) -> Value {
    let (file, start, end) = match &d.primary {
        Some(s) => {
            let r = files.clamp_range(s);
            (
                Value::from(files.name(s.file).unwrap_or("")),
                position_json(files.position(s.file, r.start)),
                position_json(files.position(s.file, r.end)),
            )
        }
        None => (Value::Null, Value::Null, Value::Null),
    };
    let labels: Vec<Value> = d
        .labels
        .iter()
        .map(|l| {
            let r = files.clamp_range(&l.span);
            json!({
                "file": files.name(l.span.file).unwrap_or(""),
                "start": position_json(files.position(l.span.file, r.start)),
                "end": position_json(files.position(l.span.file, r.end)),
                "message": l.message,
            })
        })
        .collect();
    json!({
        "file": file,
        "severity": d.severity.as_str(),
        "code": d.code,
        "message": d.message,
        "label": d.primary_label,
        "start": start,
        "end": end,
        "labels": labels,
        "notes": d.notes,
        "help": d.help,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> (Files, FileId) {
        let mut f = Files::new();
        let id = f.add("a.pf", "float x;\n// é → 🙂\nfloat y = 1\n");
        (f, id)
    }

    #[test]
    fn positions_are_one_based_and_count_characters() {
        let (f, id) = files();
        assert_eq!(
            f.position(id, 0),
            Position {
                line: 1,
                column: 1,
                offset: 0
            }
        );
        // "// é → 🙂": the emoji is the eighth character of its line.
        let text = f.text(id).unwrap();
        let emoji = text.find('🙂').unwrap();
        assert_eq!(f.position(id, emoji).column, 8);
        assert_eq!(f.position(id, emoji).line, 2);
        // inside a multi-byte char: clamped back to its start
        assert_eq!(f.position(id, emoji + 1).offset, emoji);
        // past the end: clamped
        assert_eq!(f.position(id, 10_000).offset, text.len());
    }

    /// The line table as it was before the `line-index` crate: a line starts at 0
    /// and after every `\n`.
    fn naive_line_starts(text: &str) -> Vec<usize> {
        std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect()
    }

    #[test]
    fn lines_columns_and_line_ranges_match_the_naive_table() {
        use codespan_reporting::files::Files as _;
        let texts = [
            "",
            "\n",
            "a",
            "a\n",
            "a\nb",
            "\n\n\n",
            "x\r\ny\r\n",
            "float x;\n// é → 🙂\nfloat y = 1\n",
            "🙂\n\né\r\n→",
        ];
        for text in texts {
            let mut f = Files::new();
            let id = f.add("t.pf", text);
            let starts = naive_line_starts(text);
            for offset in 0..=text.len() + 2 {
                let clamped = Files::clamp(text, offset);
                let line = starts.partition_point(|&s| s <= clamped) - 1;
                let column = text[starts[line]..clamped].chars().count() + 1;
                let p = f.position(id, offset);
                assert_eq!(
                    (p.line, p.column, p.offset),
                    (line + 1, column, clamped),
                    "{text:?} @{offset}"
                );
                let raw_line = starts.partition_point(|&s| s <= offset) - 1;
                assert_eq!(
                    f.line_index(id, offset).ok(),
                    Some(raw_line),
                    "{text:?} @{offset}"
                );
            }
            for line in 0..starts.len() + 2 {
                let expected = starts
                    .get(line)
                    .map(|&s| s..starts.get(line + 1).copied().unwrap_or(text.len()));
                assert_eq!(
                    f.line_range(id, line).ok(),
                    expected,
                    "{text:?} line {line}"
                );
            }
            match f.line_range(id, starts.len()) {
                Err(codespan_reporting::files::Error::LineTooLarge { given, max }) => {
                    assert_eq!((given, max), (starts.len(), starts.len() - 1));
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }

    #[test]
    fn json_has_the_documented_shape() {
        let (f, id) = files();
        let d = Diagnostic::error("E0001", "expected ';' after declaration")
            .at_with(Span::new(id, 30..30), "add ';' here")
            .with_label(Span::new(id, 0..5), "declared here")
            .with_help("end the declaration with ';'");
        let v = to_json(&f, &d);
        assert_eq!(v["file"], "a.pf");
        assert_eq!(v["severity"], "error");
        assert_eq!(v["code"], "E0001");
        assert_eq!(v["start"]["line"], 3);
        assert_eq!(v["labels"][0]["message"], "declared here");
        assert_eq!(v["labels"][0]["end"]["column"], 6);
        assert_eq!(v["help"], "end the declaration with ';'");
    }

    #[test]
    fn human_rendering_shows_code_place_and_help() {
        let (f, id) = files();
        let d = Diagnostic::error("E0001", "expected ';'")
            .at_with(Span::new(id, 30..31), "here")
            .with_help("add it");
        let s = render_human(&f, &d, false);
        assert!(s.starts_with("error[E0001]: expected ';'"), "{s}");
        assert!(s.contains("a.pf:3:"), "{s}");
        assert!(s.contains("help: add it"), "{s}");
        assert!(!s.contains('\u{1b}'));
        assert!(render_human(&f, &d, true).contains('\u{1b}'));
    }

    #[test]
    fn bad_spans_and_files_never_panic() {
        let (f, id) = files();
        #[allow(clippy::reversed_empty_ranges)]
        let reversed = 50..3;
        let d = Diagnostic::error("E0001", "x").at(Span::new(id, reversed));
        let _ = render_human(&f, &d, false);
        let _ = to_json(&f, &d);
        let d = Diagnostic::error("E0001", "x").at(Span::new(FileId(9), 0..1));
        assert!(render_human(&f, &d, false).contains("E0001"));
        let _ = to_json(&f, &d);
        let d = Diagnostic::error("E0901", "no such file");
        assert_eq!(to_json(&f, &d)["file"], Value::Null);
    }
}
