//! The line table: byte offsets ↔ lines and columns, with columns counted in
//! bytes, characters or UTF-16 code units. One table serves the command line's
//! rendering ([`crate::Files`]) and the language server's positions (UTF-16 or
//! UTF-8, as negotiated).
//!
//! Every conversion is two binary searches, however long the line and however
//! many multi-byte characters it holds: the table keeps, for each multi-byte
//! character, the extra bytes (over one per character, and over the UTF-16
//! units) of it and of every one before it. (The `line-index` crate walks a
//! line's multi-byte characters for each position, which made thousands of
//! positions on one long line of `é`s quadratic.)

/// What a column counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnUnit {
    /// Bytes of UTF-8.
    Utf8,
    /// UTF-16 code units (LSP's default).
    Utf16,
    /// Unicode scalar values (the command line's columns).
    Char,
}

/// Line starts and multi-byte characters of a text.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LineTable {
    /// Where the lines after the first start (just after each `\n`).
    newlines: Vec<u32>,
    /// The length of the indexed text (all of it, but for the tail of a text
    /// of 4 GiB or more: offsets there are clamped to this).
    indexed: u32,
    /// Each multi-byte character: its offset, then the extra bytes (length − 1)
    /// and the extra bytes over its UTF-16 units, each summed over it and every
    /// such character before it.
    wide: Vec<(u32, u32, u32)>,
}

impl LineTable {
    pub fn new(text: &str) -> LineTable {
        let mut end = text.len().min(u32::MAX as usize - 1);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let indexed = &text[..end];
        // offsets fit: the indexed text is shorter than u32::MAX bytes
        let newlines = newline_starts(indexed);
        let (mut x8, mut x16) = (0u32, 0u32);
        let mut wide = Vec::new();
        if !indexed.is_ascii() {
            // the lead byte of each multi-byte character gives its length
            for (i, &b) in indexed.as_bytes().iter().enumerate() {
                let len = match b {
                    0xC0..=0xDF => 2,
                    0xE0..=0xEF => 3,
                    0xF0..=0xFF => 4,
                    _ => continue,
                };
                x8 += len - 1;
                // four bytes are two UTF-16 units, fewer one
                x16 += if len == 4 { 2 } else { len - 1 };
                wide.push((i as u32, x8, x16));
            }
        }
        LineTable {
            newlines,
            indexed: end as u32,
            wide,
        }
    }

    /// The length of the text the table covers.
    pub fn len(&self) -> u32 {
        self.indexed
    }

    pub fn is_empty(&self) -> bool {
        self.indexed == 0
    }

    /// How many lines the text has (a text ending in `\n` has an empty last
    /// line).
    pub fn line_count(&self) -> usize {
        self.newlines.len() + 1
    }

    /// The 0-based line holding byte offset `at` (clamped to the text).
    pub fn line_of(&self, at: u32) -> usize {
        let at = at.min(self.indexed);
        self.newlines.partition_point(|&s| s <= at)
    }

    /// Where 0-based line `line` starts, if the text has it.
    pub fn line_start(&self, line: usize) -> Option<u32> {
        match line.checked_sub(1) {
            None => Some(0),
            Some(i) => self.newlines.get(i).copied(),
        }
    }

    /// Where line `line` ends, its `\n` included (the end of the text for the
    /// last line).
    pub fn line_end(&self, line: usize) -> Option<u32> {
        self.line_start(line)?;
        Some(self.newlines.get(line).copied().unwrap_or(self.indexed))
    }

    /// The sums of the wide table for the characters that start before `at`.
    fn extra_before(&self, at: u32) -> (u32, u32) {
        match self.wide.partition_point(|&(o, _, _)| o < at) {
            0 => (0, 0),
            k => {
                let (_, a, b) = self.wide[k - 1];
                (a, b)
            }
        }
    }

    /// The column of `at` on a line that starts at `start`.
    fn column(&self, start: u32, at: u32, unit: ColumnUnit) -> u32 {
        let bytes = at - start;
        match unit {
            ColumnUnit::Utf8 => bytes,
            ColumnUnit::Char => bytes - (self.extra_before(at).0 - self.extra_before(start).0),
            ColumnUnit::Utf16 => bytes - (self.extra_before(at).1 - self.extra_before(start).1),
        }
    }

    /// The 0-based line and column of byte offset `at`, which must be on a
    /// character boundary of the text (it is clamped to the text's length).
    pub fn line_col(&self, at: u32, unit: ColumnUnit) -> (usize, u32) {
        let at = at.min(self.indexed);
        let line = self.line_of(at);
        let start = self.line_start(line).unwrap_or(0);
        (line, self.column(start, at, unit))
    }

    /// The byte offset of 0-based `line` and `col` in `text` (the text the
    /// table was made of). Never fails: a line past the end gives the end of
    /// the text, a column past the end of its line gives the end of the line
    /// (before its `\r\n` or `\n`), a column inside a character (between the
    /// two UTF-16 units of one) gives where that character starts.
    pub fn offset(&self, text: &str, line: usize, col: u32, unit: ColumnUnit) -> u32 {
        let Some(start) = self.line_start(line) else {
            return self.indexed;
        };
        let mut end = self.line_end(line).unwrap_or(self.indexed);
        let bytes = text.as_bytes();
        if end > start && bytes.get(end as usize - 1) == Some(&b'\n') {
            end -= 1;
        }
        if end > start && bytes.get(end as usize - 1) == Some(&b'\r') {
            end -= 1;
        }
        let o = match unit {
            ColumnUnit::Utf8 => {
                let mut o = start.saturating_add(col).min(end) as usize;
                while o > start as usize && !text.is_char_boundary(o) {
                    o -= 1;
                }
                o as u32
            }
            ColumnUnit::Char | ColumnUnit::Utf16 => {
                // the multi-byte characters of the line, and the last one at or
                // before the column
                let lo = self.wide.partition_point(|&(o, _, _)| o < start);
                let hi = self.wide.partition_point(|&(o, _, _)| o < end);
                let line_wide = &self.wide[lo..hi];
                let k = line_wide.partition_point(|&(o, _, _)| self.column(start, o, unit) <= col);
                match k.checked_sub(1).map(|j| (lo + j, line_wide[j])) {
                    None => start.saturating_add(col),
                    Some((j, (o, x8, x16))) => {
                        let c = self.column(start, o, unit);
                        let (p8, p16) = match j.checked_sub(1) {
                            Some(i) => (self.wide[i].1, self.wide[i].2),
                            None => (0, 0),
                        };
                        let len = x8 - p8 + 1;
                        let units = match unit {
                            ColumnUnit::Utf16 => len - (x16 - p16),
                            _ => 1,
                        };
                        if col == c || col < c + units {
                            o
                        } else {
                            (o + len).saturating_add(col - c - units)
                        }
                    }
                }
            }
        };
        o.min(end)
    }
}

/// The offsets just after each `\n`.
fn newline_starts(text: &str) -> Vec<u32> {
    let mut out = Vec::with_capacity(text.len() / 32);
    for (i, &b) in text.as_bytes().iter().enumerate() {
        if b == b'\n' {
            out.push(i as u32 + 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Line and column by walking the text (the definition).
    fn naive(text: &str, at: usize, unit: ColumnUnit) -> (usize, u32) {
        let before = &text[..at];
        let line = before.matches('\n').count();
        let start = before.rfind('\n').map_or(0, |i| i + 1);
        let s = &text[start..at];
        let col = match unit {
            ColumnUnit::Utf8 => s.len(),
            ColumnUnit::Char => s.chars().count(),
            ColumnUnit::Utf16 => s.encode_utf16().count(),
        };
        (line, col as u32)
    }

    const UNITS: [ColumnUnit; 3] = [ColumnUnit::Utf8, ColumnUnit::Utf16, ColumnUnit::Char];

    #[test]
    fn every_boundary_round_trips() {
        let text = "a é😀b\r\nx\n\nçà😀😀 end\n😀";
        let t = LineTable::new(text);
        assert_eq!(t.line_count(), 5);
        for (at, _) in text.char_indices().chain([(text.len(), ' ')]) {
            for unit in UNITS {
                let (line, col) = t.line_col(at as u32, unit);
                assert_eq!((line, col), naive(text, at, unit), "{at} {unit:?}");
                // between `\r` and `\n` is no place a position can name: the
                // end of the line is before its `\r\n`
                let back = if text[..at].ends_with('\r') {
                    at - 1
                } else {
                    at
                };
                assert_eq!(
                    t.offset(text, line, col, unit),
                    back as u32,
                    "{at} {unit:?}"
                );
            }
        }
    }

    #[test]
    fn positions_out_of_range_are_clamped() {
        let text = "ab😀\r\ncd\n";
        let t = LineTable::new(text);
        // past the end of a line: before its \r\n
        assert_eq!(t.offset(text, 0, 99, ColumnUnit::Utf16), 6);
        assert_eq!(t.offset(text, 0, 99, ColumnUnit::Utf8), 6);
        // between the two UTF-16 units of 😀: where it starts
        assert_eq!(t.offset(text, 0, 3, ColumnUnit::Utf16), 2);
        // inside its bytes: where it starts
        assert_eq!(t.offset(text, 0, 4, ColumnUnit::Utf8), 2);
        // past the last line
        assert_eq!(t.offset(text, 7, 0, ColumnUnit::Char), text.len() as u32);
        assert_eq!(t.offset(text, 2, 5, ColumnUnit::Char), text.len() as u32);
        assert_eq!(t.line_col(999, ColumnUnit::Char), (2, 0));
    }

    #[test]
    fn a_long_line_of_multibyte_characters() {
        // 200,000 characters on one line: each conversion stays a binary search
        let text: String = "é😀".repeat(100_000);
        let t = LineTable::new(&text);
        let mut at = 0usize;
        for (i, c) in text.chars().enumerate().step_by(997) {
            let _ = c;
            at = text.char_indices().nth(i).map_or(at, |(o, _)| o);
            let (_, col16) = t.line_col(at as u32, ColumnUnit::Utf16);
            // é is 1 unit, 😀 2
            assert_eq!(col16 as usize, (i / 2) * 3 + (i % 2));
            assert_eq!(t.offset(&text, 0, col16, ColumnUnit::Utf16), at as u32);
        }
    }
}
