//! Long source lines clipped around the span for the terminal rendering.
//!
//! codespan-reporting prints every source line a label touches in full; a
//! diagnostic on a 128 KB line would print 128 KB. [`Clipped`] is the view of a
//! [`Files`] store that [`crate::render_human`] hands codespan when a line it
//! would show is longer than [`MAX_SHOWN_LINE`] characters: its source holds only
//! the lines codespan may show, each such line replaced by a window of it around
//! the labels on it, with `…` where text was left out, and the labels moved into
//! it. Line numbers and the `file:line:column` header stay those of the real
//! text. Only the text shown is new; the diagnostic itself is unchanged (the JSON
//! form keeps every offset). Building it costs what it shows, not the file.

use std::ops::Range;

use codespan_reporting::files::{Error, Files as _, Location};

use crate::{FileId, Files};

/// The longest source line (in characters) the terminal rendering shows whole.
pub const MAX_SHOWN_LINE: usize = 120;

/// How many characters a clipped line keeps before the first label on it.
const CONTEXT_BEFORE: usize = 40;

/// The mark for text left out.
const ELLIPSIS: &str = "…";

/// One line of a view: its real line index, where its text sits in the view's
/// source, and the real bytes it shows (all of them unless it is clipped).
struct Segment {
    line: usize,
    /// The segment in [`View::source`] (with its marks and `\n`).
    range: Range<usize>,
    /// Where the real text `lo..hi` starts in [`View::source`].
    text_start: usize,
    lo: usize,
    hi: usize,
}

impl Segment {
    /// A real offset on this line, clamped into the window, in the view.
    fn map(&self, offset: usize) -> usize {
        self.text_start + offset.clamp(self.lo, self.hi) - self.lo
    }
}

/// The lines of one file that codespan may show, each whole or clipped, one
/// after the other. Its size is bounded by the number of labels, not by the
/// file: a line codespan asks about but never shows (the middle of a long
/// multi-line label) gets an empty placeholder.
struct View {
    file: FileId,
    /// A `\n` placeholder, then the segments.
    source: String,
    /// Sorted by line (and so by position in `source`).
    segments: Vec<Segment>,
}

/// The placeholder line of every [`View`].
const PLACEHOLDER: Range<usize> = 0..1;

impl View {
    fn segment_of_line(&self, line: usize) -> Option<&Segment> {
        self.segments
            .binary_search_by_key(&line, |s| s.line)
            .ok()
            .map(|i| &self.segments[i])
    }

    fn segment_at(&self, offset: usize) -> Option<&Segment> {
        let i = self
            .segments
            .partition_point(|s| s.range.start <= offset)
            .checked_sub(1)?;
        Some(&self.segments[i])
    }
}

/// The [`Files`] store as codespan sees it for one diagnostic.
pub(crate) struct Clipped<'a> {
    files: &'a Files,
    views: Vec<View>,
}

/// What a label covers: its file and clamped byte range.
pub(crate) type LabelSpan = (FileId, Range<usize>);

impl<'a> Clipped<'a> {
    /// The view for `labels`, or `None` when no line codespan would show is longer
    /// than [`MAX_SHOWN_LINE`] (then the store is shown as it is).
    pub(crate) fn new(files: &'a Files, labels: &[LabelSpan]) -> Option<Clipped<'a>> {
        // The lines codespan may show, with the parts of labels on each: a
        // label's first and last line; for one over several lines, the four
        // after its start and the two before its end; and after each of those
        // the next line (codespan shows a one-line gap between shown lines).
        let mut shown: Vec<(FileId, usize, Option<Range<usize>>)> = Vec::new();
        for (file, r) in labels {
            let Some(f) = files.get(*file) else { continue };
            let (ls, le) = (f.line_of(r.start), f.line_of(r.end));
            if ls == le {
                shown.push((*file, ls, Some(r.clone())));
            } else {
                shown.push((*file, ls, Some(r.start..r.start)));
                shown.push((*file, le, Some(r.end..r.end)));
                for l in (ls + 1..le).take(4).chain((ls + 1..le).rev().take(2)) {
                    shown.push((*file, l, None));
                }
            }
        }
        let next: Vec<(FileId, usize, Option<Range<usize>>)> = shown
            .iter()
            .filter(|(f, l, _)| files.get(*f).is_some_and(|x| *l < x.last_line()))
            .map(|(f, l, _)| (*f, l + 1, None))
            .collect();
        shown.extend(next);
        shown.sort_by_key(|(f, l, _)| (*f, *l));
        // is any of them too long?
        let long = |f: FileId, l: usize| {
            content_of_line(files, f, l).is_some_and(|(cs, ce)| {
                ce - cs > MAX_SHOWN_LINE
                    && files
                        .text(f)
                        .is_some_and(|t| t[cs..ce].chars().nth(MAX_SHOWN_LINE).is_some())
            })
        };
        if !shown.iter().any(|(f, l, _)| long(*f, *l)) {
            return None;
        }
        let mut views: Vec<View> = Vec::new();
        let mut i = 0;
        while i < shown.len() {
            let (file, line) = (shown[i].0, shown[i].1);
            let mut parts: Vec<Range<usize>> = Vec::new();
            while i < shown.len() && shown[i].0 == file && shown[i].1 == line {
                parts.extend(shown[i].2.clone());
                i += 1;
            }
            let Some(f) = files.get(file) else { continue };
            let Some((cs, ce)) = content_of_line(files, file, line) else {
                continue;
            };
            let (lo, hi) = if long(file, line) {
                let first = parts.iter().map(|p| p.start).min().unwrap_or(cs);
                window(&f.text, cs, ce, first.clamp(cs, ce))
            } else {
                (cs, ce)
            };
            if views.last().is_none_or(|v| v.file != file) {
                views.push(View {
                    file,
                    source: "\n".to_string(),
                    segments: Vec::new(),
                });
            }
            let view = views.last_mut()?;
            let start = view.source.len();
            if lo > cs {
                view.source.push_str(ELLIPSIS);
            }
            let text_start = view.source.len();
            view.source.push_str(&f.text[lo..hi]);
            if hi < ce {
                view.source.push_str(ELLIPSIS);
            }
            view.source.push('\n');
            view.segments.push(Segment {
                line,
                range: start..view.source.len(),
                text_start,
                lo,
                hi,
            });
        }
        Some(Clipped { files, views })
    }

    fn view(&self, file: FileId) -> Option<&View> {
        self.views.iter().find(|v| v.file == file)
    }

    /// A label's range in the view's source.
    pub(crate) fn map_range(&self, file: FileId, r: Range<usize>) -> Range<usize> {
        let (Some(v), Some(f)) = (self.view(file), self.files.get(file)) else {
            return r;
        };
        let map = |o: usize| match v.segment_of_line(f.line_of(o)) {
            Some(s) => s.map(o),
            None => PLACEHOLDER.start,
        };
        let (s, e) = (map(r.start), map(r.end));
        s..e.max(s)
    }
}

/// The bytes of line `line` without its line ending.
fn content_of_line(files: &Files, file: FileId, line: usize) -> Option<(usize, usize)> {
    let r = files.line_range(file, line).ok()?;
    let text = files.text(file)?;
    let line_text = &text[r.clone()];
    let content = line_text.trim_end_matches(['\n', '\r']);
    Some((r.start, r.start + content.len()))
}

/// The window `lo..hi` (byte offsets on character boundaries) of the line
/// `cs..ce` of `text` that shows [`MAX_SHOWN_LINE`] characters from a little
/// before `first`, or the line's last ones when `first` is near its end.
fn window(text: &str, cs: usize, ce: usize, first: usize) -> (usize, usize) {
    let back = |from: usize, n: usize| {
        text[cs..from]
            .char_indices()
            .rev()
            .take(n)
            .last()
            .map_or(from, |(i, _)| cs + i)
    };
    let forward = |from: usize, n: usize| {
        text[from..ce]
            .char_indices()
            .nth(n)
            .map_or(ce, |(i, _)| from + i)
    };
    let lo = back(first, CONTEXT_BEFORE);
    let hi = forward(lo, MAX_SHOWN_LINE);
    if hi < ce {
        return (lo, hi);
    }
    // the window reaches the end: show the line's last characters instead
    (back(ce, MAX_SHOWN_LINE).min(lo), ce)
}

impl<'a> codespan_reporting::files::Files<'a> for Clipped<'_> {
    type FileId = FileId;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<&'a str, Error> {
        Files::name(self.files, id).ok_or(Error::FileMissing)
    }

    fn source(&'a self, id: FileId) -> Result<&'a str, Error> {
        match self.view(id) {
            Some(v) => Ok(&v.source),
            None => self.files.text(id).ok_or(Error::FileMissing),
        }
    }

    fn line_index(&'a self, id: FileId, byte_index: usize) -> Result<usize, Error> {
        match self.view(id) {
            Some(v) => Ok(v.segment_at(byte_index).map_or(0, |s| s.line)),
            None => self.files.line_index(id, byte_index),
        }
    }

    fn line_range(&'a self, id: FileId, line_index: usize) -> Result<Range<usize>, Error> {
        match self.view(id) {
            Some(v) => match v.segment_of_line(line_index) {
                Some(s) => Ok(s.range.clone()),
                // a line of the file that is not shown, or past its end
                None => {
                    self.files.line_range(id, line_index)?;
                    Ok(PLACEHOLDER)
                }
            },
            None => self.files.line_range(id, line_index),
        }
    }

    fn location(&'a self, id: FileId, byte_index: usize) -> Result<Location, Error> {
        // the real place, whatever the view shows
        let real = match self.view(id) {
            Some(v) => v.segment_at(byte_index).map_or(0, |s| {
                (s.lo + byte_index.saturating_sub(s.text_start)).min(s.hi)
            }),
            None => byte_index,
        };
        self.files.location(id, real)
    }
}
