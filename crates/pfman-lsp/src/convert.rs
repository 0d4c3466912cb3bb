//! Offsets ↔ LSP positions in the negotiated encoding, and links to the docs.
//!
//! Positions go through pfman-diag's [`LineTable`] (the one the command line
//! renders with): two binary searches per conversion, however long the line
//! and however many multi-byte characters it holds.

use pfman_diag::{ColumnUnit, LineTable};
use pfman_ide::{TextRange, TextSize};
use tower_lsp_server::ls_types::{Position, Range};

/// The position encoding agreed with the client.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Utf8,
    Utf16,
}

impl Encoding {
    fn unit(self) -> ColumnUnit {
        match self {
            Encoding::Utf8 => ColumnUnit::Utf8,
            Encoding::Utf16 => ColumnUnit::Utf16,
        }
    }
}

/// A file's text with its line table.
pub struct Lines<'a> {
    pub text: &'a str,
    pub index: &'a LineTable,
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
        let o = self
            .index
            .offset(self.text, p.line as usize, p.character, self.enc.unit());
        TextSize::from(floor_boundary(self.text, o as usize) as u32)
    }

    pub fn position(&self, o: TextSize) -> Position {
        let o = floor_boundary(self.text, usize::from(o)) as u32;
        let (line, col) = self.index.line_col(o, self.enc.unit());
        Position::new(u32::try_from(line).unwrap_or(u32::MAX), col)
    }

    pub fn range(&self, r: TextRange) -> Range {
        Range::new(self.position(r.start()), self.position(r.end()))
    }

    pub fn text_range(&self, r: Range) -> TextRange {
        let a = self.offset(r.start);
        let b = self.offset(r.end);
        TextRange::new(a.min(b), a.max(b))
    }

    /// `r` cut at line starts: one piece per line it covers (a piece keeps
    /// its line's `\n`).
    pub fn pieces(&self, r: TextRange) -> Vec<TextRange> {
        let (start, end) = (u32::from(r.start()), u32::from(r.end()));
        let first = self.index.line_of(start);
        let last = self.index.line_of(end);
        (first..=last)
            .filter_map(|line| {
                let a = self.index.line_start(line)?.max(start);
                let b = self.index.line_end(line)?.min(end);
                (a < b).then(|| TextRange::new(a.into(), b.into()))
            })
            .collect()
    }
}

/// Applies one incremental change to `text` (positions in `enc`).
pub fn apply_change(text: &mut String, enc: Encoding, range: Option<Range>, new_text: &str) {
    match range {
        None => *text = new_text.to_string(),
        Some(r) => {
            let index = LineTable::new(text);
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

    fn lines(text: &str, enc: Encoding) -> (LineTable, Encoding) {
        (LineTable::new(text), enc)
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
        let index = LineTable::new(text);
        let l = Lines {
            text,
            index: &index,
            enc: Encoding::Utf16,
        };
        assert_eq!(l.offset(Position::new(0, 99)), TextSize::from(2));
        assert_eq!(l.offset(Position::new(7, 0)), TextSize::from(5));
        // the middle of a multi-byte character rounds down
        let text = "é";
        let index = LineTable::new(text);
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
    fn a_long_line_of_multibyte_characters() {
        // one line of 60,000 characters, half of them two UTF-16 units: every
        // position there and back, in both encodings
        let text: String = "é🎨".repeat(30_000) + "\nx";
        let index = LineTable::new(&text);
        for enc in [Encoding::Utf16, Encoding::Utf8] {
            let l = Lines {
                text: &text,
                index: &index,
                enc,
            };
            let (mut col, mut n) = (0u32, 0usize);
            for (o, c) in text.char_indices().take_while(|(_, c)| *c != '\n') {
                let p = l.position(TextSize::from(o as u32));
                assert_eq!(p, Position::new(0, col), "{o}");
                assert_eq!(usize::from(l.offset(p)), o);
                col += match enc {
                    Encoding::Utf16 => c.len_utf16(),
                    Encoding::Utf8 => c.len_utf8(),
                } as u32;
                n += 1;
            }
            assert_eq!(n, 60_000);
            // the line's end, and the next line
            let end = TextSize::from((text.len() - 2) as u32);
            assert_eq!(l.position(end), Position::new(0, col));
            assert_eq!(l.offset(Position::new(0, col + 5)), end);
            assert_eq!(l.position(TextSize::of(text.as_str())), Position::new(1, 1));
        }
    }

    #[test]
    fn ranges_cut_at_line_starts() {
        let text = "a/* b\nc\r\nd */e";
        let index = LineTable::new(text);
        let l = Lines {
            text,
            index: &index,
            enc: Encoding::Utf16,
        };
        let all = TextRange::new(1.into(), 13.into());
        let pieces: Vec<&str> = l
            .pieces(all)
            .iter()
            .map(|r| &text[usize::from(r.start())..usize::from(r.end())])
            .collect();
        assert_eq!(pieces, ["/* b\n", "c\r\n", "d */"]);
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
