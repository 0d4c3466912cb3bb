//! `pfman-diag` owns the one diagnostic type that every pfman crate reports in
//! (syntax, semantic model, code generation, scenes, instruction streams, the
//! command line), its renderings, and the rule for suggesting a misspelt name.
//!
//! Entry points:
//! - [`Diagnostic`]: a stable code, a [`Severity`], a message, an optional primary
//!   [`Span`] with its own label, secondary [`Label`]s, notes and a help line.
//! - [`Files`]: the source texts diagnostics point into, with byte offset →
//!   line/column conversion ([`Files::position`], over a [`LineTable`]).
//! - [`LineTable`]: line starts and multi-byte characters of a text; offsets ↔
//!   0-based lines and columns in bytes, characters or UTF-16 units
//!   ([`ColumnUnit`]), two binary searches per conversion. The command line's
//!   rendering and the language server's positions both use it.
//! - [`render_human`]: codespan-reporting's terminal rendering, with or without
//!   ANSI colors; [`to_json`]: one JSON object per diagnostic, the shape that
//!   `pfman check --message-format json` prints.
//! - [`suggest`]: the one rule for "did you mean …?" suggestions (which names a
//!   misspelt name is likely meant to be), shared by every crate.
//!
//! Invariants: nothing here panics on a span that does not fit its file (spans are
//! clamped to the text and to character boundaries); lines and columns are
//! 1-based, columns count characters, offsets count bytes.

mod clip;
mod lines;

pub use lines::{ColumnUnit, LineTable};
pub mod suggest;

pub use clip::MAX_SHOWN_LINE;

use std::fmt;
use std::ops::Range;

use codespan_reporting::diagnostic as cs;
use codespan_reporting::term;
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
    /// Line starts and multi-byte characters ([`LineTable`]): a column is two
    /// binary searches, however many such characters a line holds.
    lines: LineTable,
}

impl File {
    /// `offset` clamped into the indexed text and to a character boundary.
    fn clamp(&self, offset: usize) -> u32 {
        let o = Files::clamp(&self.text, offset.min(self.lines.len() as usize));
        // In range: the table covers fewer than u32::MAX bytes.
        u32::try_from(o).unwrap_or(u32::MAX)
    }

    /// The 0-based line holding a byte offset (clamped into the file).
    fn line_of(&self, offset: usize) -> usize {
        self.lines.line_of(self.clamp(offset))
    }

    /// The index of the last line.
    fn last_line(&self) -> usize {
        self.lines.line_count() - 1
    }

    /// Where 0-based line `line` starts, if the text has it.
    fn line_start(&self, line: usize) -> Option<u32> {
        self.lines.line_start(line)
    }

    /// The 0-based line and column (in characters) of an offset already clamped
    /// into the table.
    fn line_col(&self, at: u32) -> (usize, usize) {
        let (line, col) = self.lines.line_col(at, ColumnUnit::Char);
        (line, col as usize)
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
        let lines = LineTable::new(&text);
        let id = FileId(self.files.len() as u32);
        self.files.push(File {
            name: name.into(),
            text,
            lines,
        });
        id
    }

    /// The line table of a file.
    pub fn lines(&self, id: FileId) -> Option<&LineTable> {
        self.get(id).map(|f| &f.lines)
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
        // `at` is on a character boundary inside the table
        let (line, column) = f.line_col(at);
        Position {
            line: line + 1,
            column: column + 1,
            offset: at as usize,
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
        let start =
            f.line_start(line_index)
                .ok_or(codespan_reporting::files::Error::LineTooLarge {
                    given: line_index,
                    max: f.last_line(),
                })?;
        let end = match f.lines.line_end(line_index) {
            Some(e) if line_index < f.last_line() => e as usize,
            _ => f.text.len(),
        };
        Ok(start as usize..end)
    }

    fn location(
        &'a self,
        id: FileId,
        byte_index: usize,
    ) -> Result<codespan_reporting::files::Location, codespan_reporting::files::Error> {
        // the line table's answer, not a walk over the line's characters
        let p = self.position(id, byte_index);
        Ok(codespan_reporting::files::Location {
            line_number: p.line,
            column_number: p.column,
        })
    }
}

fn to_codespan(
    d: &Diagnostic,
    spans: &[(FileId, Range<usize>)],
    map: &dyn Fn(FileId, Range<usize>) -> Range<usize>,
) -> cs::Diagnostic<FileId> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
        Severity::Note => cs::Severity::Note,
    };
    // `spans`: the primary span (if any), then the secondary labels, clamped
    let mut spans = spans.iter().cloned();
    let mut labels = Vec::new();
    if d.primary.is_some()
        && let Some((file, r)) = spans.next()
    {
        labels
            .push(cs::Label::primary(file, map(file, r)).with_message(clip_text(&d.primary_label)));
    }
    for (l, (file, r)) in d.labels.iter().zip(spans) {
        labels.push(cs::Label::secondary(file, map(file, r)).with_message(clip_text(&l.message)));
    }
    let mut notes: Vec<String> = d.notes.iter().map(|n| clip_text(n)).collect();
    if let Some(h) = &d.help {
        notes.push(format!("help: {}", clip_text(h)));
    }
    cs::Diagnostic::new(severity)
        .with_code(&d.code)
        .with_message(clip_text(&d.message))
        .with_labels(labels)
        .with_notes(notes)
}

/// The longest message, label or note (in characters) the terminal rendering
/// prints whole; longer ones (a message quoting a huge token) end in `…`.
pub const MAX_SHOWN_TEXT: usize = 500;

/// `text` cut to [`MAX_SHOWN_TEXT`] characters, with `…` if anything was cut.
fn clip_text(text: &str) -> String {
    match text.char_indices().nth(MAX_SHOWN_TEXT) {
        Some((i, _)) => format!("{}…", &text[..i]),
        None => text.to_string(),
    }
}

/// Renders one diagnostic for a terminal, in codespan-reporting's rich style:
/// `error[E0001]: …`, `┌─ file:line:col`, the source line with a caret, notes and
/// help. With `color`, ANSI escapes are included.
///
/// The output is bounded whatever the input: a source line longer than
/// [`MAX_SHOWN_LINE`] characters is shown clipped around the span, with `…`
/// where text was left out (the header keeps the real line and column), and
/// messages, labels and notes are cut at [`MAX_SHOWN_TEXT`] characters.
pub fn render_human(files: &Files, d: &Diagnostic, color: bool) -> String {
    let spans: Vec<(FileId, Range<usize>)> = d
        .primary
        .iter()
        .chain(d.labels.iter().map(|l| &l.span))
        .map(|s| (s.file, files.clamp_range(s)))
        .collect();
    let rendered = match clip::Clipped::new(files, &spans) {
        Some(view) => emit(
            &view,
            &to_codespan(d, &spans, &|f, r| view.map_range(f, r)),
            color,
        ),
        None => emit(files, &to_codespan(d, &spans, &|_, r| r), color),
    };
    // codespan only fails on a missing file; fall back to a one-line form.
    rendered.unwrap_or_else(|| format!("{}[{}]: {}\n", d.severity, d.code, clip_text(&d.message)))
}

/// codespan's rendering of `diag` over `files`.
fn emit<'f, F>(files: &'f F, diag: &cs::Diagnostic<FileId>, color: bool) -> Option<String>
where
    F: codespan_reporting::files::Files<'f, FileId = FileId>,
{
    let config = term::Config::default();
    if color {
        let mut buf = term::termcolor::Buffer::ansi();
        let styles = term::Styles::default();
        let mut w = term::StylesWriter::new(&mut buf, &styles);
        term::emit_to_write_style(&mut w, &config, files, diag)
            .ok()
            .map(|()| String::from_utf8_lossy(buf.as_slice()).into_owned())
    } else {
        term::emit_into_string(&config, files, diag).ok()
    }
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

    /// A line of `n` copies of `unit` with `mark` at character `at`.
    fn long_line(n: usize, unit: &str, at: usize, mark: &str) -> String {
        let mut line: Vec<&str> = vec![unit; n];
        line[at] = mark;
        line.concat()
    }

    #[test]
    fn long_lines_are_clipped_around_the_span() {
        for unit in ["x", "é"] {
            let text = format!("short\n{}\nend\n", long_line(100_000, unit, 50_000, "@"));
            let mut f = Files::new();
            let id = f.add("long.pf", text.as_str());
            let at = text.find('@').unwrap();
            let d = Diagnostic::error("E0001", "unexpected `@`")
                .at_with(Span::new(id, at..at + 1), "here")
                .with_label(Span::new(id, 0..5), "the first line");
            let s = render_human(&f, &d, false);
            assert!(s.len() < 2_000, "{} bytes:\n{s}", s.len());
            assert!(s.contains("long.pf:2:50001"), "{s}");
            let shown = s.lines().find(|l| l.starts_with("2 │")).unwrap();
            assert!(shown.contains("…") && shown.ends_with('…'), "{shown}");
            // the caret sits under the `@`
            let caret = s.lines().find(|l| l.contains("^ here")).unwrap();
            let col = |l: &str, c: char| l.chars().position(|x| x == c).unwrap();
            assert_eq!(col(shown, '@'), col(caret, '^'), "{s}");
            assert!(s.contains("1 │ short"), "{s}");
            // the same diagnostic in JSON keeps the real place
            assert_eq!(to_json(&f, &d)["start"]["column"], 50_001);
        }
    }

    #[test]
    fn clipping_keeps_the_ends_of_a_line_and_multi_line_labels() {
        let line = long_line(10_000, "y", 3, "@");
        let mut f = Files::new();
        let text = format!("{line}\n{line}\n{line}\n");
        let id = f.add("m.pf", text.as_str());
        // near the start: no leading mark
        let d = Diagnostic::error("E0001", "x").at(Span::new(id, 3..4));
        let s = render_human(&f, &d, false);
        let shown = s.lines().find(|l| l.starts_with("1 │")).unwrap();
        assert!(shown.starts_with("1 │ yyy@") && shown.ends_with('…'), "{s}");
        // at the very end: no trailing mark
        let end = line.len();
        let d = Diagnostic::error("E0001", "x").at(Span::new(id, end - 1..end));
        let s = render_human(&f, &d, false);
        let shown = s.lines().find(|l| l.starts_with("1 │")).unwrap();
        assert!(shown.contains("│ …y") && shown.ends_with('y'), "{s}");
        // over three long lines
        let d =
            Diagnostic::error("E0001", "x").at_with(Span::new(id, 3..text.len() - 5), "all this");
        let s = render_human(&f, &d, false);
        assert!(s.len() < 3_000, "{s}");
        assert!(s.contains("all this") && s.contains("m.pf:1:4"), "{s}");
        // labels two lines apart show the line between them, clipped too
        let third = 2 * (line.len() + 1) + 3;
        let d = Diagnostic::error("E0001", "x")
            .at(Span::new(id, 3..4))
            .with_label(Span::new(id, third..third + 1), "and here");
        let s = render_human(&f, &d, false);
        assert!(
            s.lines()
                .any(|l| l.starts_with("2 │ yyy") && l.ends_with('…')),
            "{s}"
        );
        assert!(s.contains("and here") && s.len() < 3_000, "{s}");
    }

    #[test]
    fn a_label_over_many_long_lines_costs_what_it_shows() {
        let line = "z".repeat(5_000);
        let text = format!("{line}\n").repeat(2_000);
        let mut f = Files::new();
        let id = f.add("many.pf", text.as_str());
        let d = Diagnostic::error("E0001", "x").at_with(Span::new(id, 10..text.len() - 10), "all");
        let s = render_human(&f, &d, false);
        assert!(s.len() < 3_000, "{} bytes:\n{s}", s.len());
        assert!(s.contains("many.pf:1:11") && s.contains("2000 │"), "{s}");
    }

    #[test]
    fn long_messages_are_cut() {
        let (f, id) = files();
        let name = "n".repeat(100_000);
        let d = Diagnostic::error("E0101", format!("unknown name `{name}`"))
            .at_with(Span::new(id, 0..5), name.clone())
            .with_note(name.clone())
            .with_help(name.clone());
        let s = render_human(&f, &d, false);
        assert!(s.len() < 4 * MAX_SHOWN_TEXT + 1_000, "{}", s.len());
        assert_eq!(s.matches('…').count(), 4, "{s}");
        // JSON stays complete
        assert_eq!(
            to_json(&f, &d)["help"].as_str().map(str::len),
            Some(100_000)
        );
    }
}
