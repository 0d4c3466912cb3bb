//! Offsets ↔ LSP positions in the negotiated encoding, and links to the docs.

use line_index::{LineCol, LineIndex, WideEncoding, WideLineCol};
use pfman_ide::{TextRange, TextSize};
use tower_lsp_server::ls_types::{Position, Range};

/// The position encoding agreed with the client.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Utf8,
    Utf16,
}

/// A file's text with its line index.
pub struct Lines<'a> {
    pub text: &'a str,
    pub index: &'a LineIndex,
    pub enc: Encoding,
}

fn floor_boundary(text: &str, mut o: usize) -> usize {
    o = o.min(text.len());
    while o > 0 && !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

impl Lines<'_> {
    /// The offset of a position; out-of-range lines and columns are clamped (to the
    /// end of the text, to the end of the line), never an error.
    pub fn offset(&self, p: Position) -> TextSize {
        let len = self.text.len();
        let Some(line) = self.index.line(p.line) else {
            return TextSize::from(len as u32);
        };
        let start = usize::from(line.start());
        let mut end = usize::from(line.end()).min(len);
        let bytes = self.text.as_bytes();
        if end > start && bytes.get(end - 1) == Some(&b'\n') {
            end -= 1;
        }
        if end > start && bytes.get(end - 1) == Some(&b'\r') {
            end -= 1;
        }
        let col = match self.enc {
            Encoding::Utf8 => Some(LineCol {
                line: p.line,
                col: p.character,
            }),
            Encoding::Utf16 => self.index.to_utf8(
                WideEncoding::Utf16,
                WideLineCol {
                    line: p.line,
                    col: p.character,
                },
            ),
        };
        let o = col
            .and_then(|lc| self.index.offset(lc))
            .map_or(end, |o| usize::from(o).min(end));
        TextSize::from(floor_boundary(self.text, o.max(start)) as u32)
    }

    pub fn position(&self, o: TextSize) -> Position {
        let o = TextSize::from(floor_boundary(self.text, usize::from(o)) as u32);
        let Some(lc) = self.index.try_line_col(o) else {
            return Position::new(0, 0);
        };
        match self.enc {
            Encoding::Utf8 => Position::new(lc.line, lc.col),
            Encoding::Utf16 => match self.index.to_wide(WideEncoding::Utf16, lc) {
                Some(w) => Position::new(w.line, w.col),
                None => Position::new(lc.line, lc.col),
            },
        }
    }

    pub fn range(&self, r: TextRange) -> Range {
        Range::new(self.position(r.start()), self.position(r.end()))
    }

    pub fn text_range(&self, r: Range) -> TextRange {
        let a = self.offset(r.start);
        let b = self.offset(r.end);
        TextRange::new(a.min(b), a.max(b))
    }
}

/// Applies one incremental change to `text` (positions in `enc`).
pub fn apply_change(text: &mut String, enc: Encoding, range: Option<Range>, new_text: &str) {
    match range {
        None => *text = new_text.to_string(),
        Some(r) => {
            let index = LineIndex::new(text);
            let lines = Lines {
                text,
                index: &index,
                enc,
            };
            let tr = lines.text_range(r);
            let (a, b) = (usize::from(tr.start()), usize::from(tr.end()));
            text.replace_range(a..b, new_text);
        }
    }
}

const DIAGNOSTICS_MD: &str = include_str!("../../../docs/diagnostics.md");

/// GitHub's anchor of a Markdown heading.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The link to a code's entry in docs/diagnostics.md, under `docs` (the URL of
/// the docs folder, the `docsUrl` setting).
pub fn code_link(docs: &str, code: &str) -> String {
    let anchor = DIAGNOSTICS_MD
        .lines()
        .filter_map(|l| l.strip_prefix("### "))
        .find(|h| h.split(':').next().is_some_and(|c| c.trim() == code))
        .map_or_else(|| code.to_lowercase(), slug);
    format!("{}/diagnostics.md#{anchor}", docs.trim_end_matches('/'))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &str, enc: Encoding) -> (LineIndex, Encoding) {
        (LineIndex::new(text), enc)
    }

    #[test]
    fn non_ascii_round_trip() {
        let text = "// é → 🎨\nfloat x;\n";
        for (enc, col) in [(Encoding::Utf16, 9), (Encoding::Utf8, 14)] {
            let (index, enc) = lines(text, enc);
            let l = Lines {
                text,
                index: &index,
                enc,
            };
            // the emoji's end: 2 UTF-16 units, 4 bytes
            let o = l.offset(Position::new(0, col));
            assert_eq!(usize::from(o), "// é → 🎨".len(), "{enc:?}");
            assert_eq!(l.position(o), Position::new(0, col));
            assert_eq!(
                l.position(TextSize::from(text.find('x').unwrap() as u32)),
                Position::new(1, 6)
            );
        }
    }

    #[test]
    fn clamps_out_of_range() {
        let text = "ab\ncd";
        let index = LineIndex::new(text);
        let l = Lines {
            text,
            index: &index,
            enc: Encoding::Utf16,
        };
        assert_eq!(l.offset(Position::new(0, 99)), TextSize::from(2));
        assert_eq!(l.offset(Position::new(7, 0)), TextSize::from(5));
        // the middle of a multi-byte character rounds down
        let text = "é";
        let index = LineIndex::new(text);
        let l = Lines {
            text,
            index: &index,
            enc: Encoding::Utf8,
        };
        assert_eq!(l.offset(Position::new(0, 1)), TextSize::from(0));
    }

    #[test]
    fn incremental_changes() {
        let mut t = "float é = 1;\n".to_string();
        apply_change(
            &mut t,
            Encoding::Utf16,
            Some(Range::new(Position::new(0, 6), Position::new(0, 7))),
            "→x",
        );
        assert_eq!(t, "float →x = 1;\n");
        apply_change(
            &mut t,
            Encoding::Utf8,
            Some(Range::new(Position::new(0, 6), Position::new(0, 9))),
            "y",
        );
        assert_eq!(t, "float yx = 1;\n");
        apply_change(&mut t, Encoding::Utf8, None, "z");
        assert_eq!(t, "z");
    }

    #[test]
    fn links_point_at_headings() {
        assert_eq!(
            code_link("https://docs.example/pfman/", "E0001"),
            "https://docs.example/pfman/diagnostics.md#e0001-expected-"
        );
    }

    proptest::proptest! {
        /// Any change, at any position (out of range, inside a character), in
        /// either encoding: no panic; within the text, the change lands where a
        /// reference implementation puts it.
        #[test]
        fn changes_never_panic(
            text in "[a-zé→🎨\n]{0,40}",
            (l1, c1, l2, c2) in (0u32..6, 0u32..20, 0u32..6, 0u32..20),
            new in "[xé🎨\n]{0,4}",
            utf8 in proptest::bool::ANY,
        ) {
            let enc = if utf8 { Encoding::Utf8 } else { Encoding::Utf16 };
            let mut t = text.clone();
            let range = Range::new(Position::new(l1, c1), Position::new(l2, c2));
            apply_change(&mut t, enc, Some(range), &new);
            // reference: walk the characters
            let offset = |p: Position| -> usize {
                let mut line = 0;
                let mut col = 0;
                for (i, ch) in text.char_indices() {
                    if line == p.line && col >= p.character {
                        return i;
                    }
                    if ch == '\n' {
                        if line == p.line {
                            return i;
                        }
                        line += 1;
                        col = 0;
                    } else if line == p.line {
                        let w = if utf8 { ch.len_utf8() } else { ch.len_utf16() } as u32;
                        if col + w > p.character {
                            return i; // inside a character: before it
                        }
                        col += w;
                    }
                }
                text.len()
            };
            let (a, b) = (offset(range.start), offset(range.end));
            let (a, b) = (a.min(b), a.max(b));
            let want = format!("{}{new}{}", &text[..a], &text[b..]);
            proptest::prop_assert_eq!(t, want);
        }
    }
}
