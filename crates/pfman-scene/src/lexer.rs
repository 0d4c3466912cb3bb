//! The RIB lexer: names, strings, numbers, `[` and `]`; `#` starts a comment that
//! runs to the end of the line. Every token keeps its byte range; lines and columns
//! come from [`pfman_diag::Files::position`].

use std::ops::Range;

use pfman_diag::{Diagnostic, FileId, Span};

use crate::codes;

/// What a token is.
#[derive(Clone, Debug, PartialEq)]
pub enum TokenKind {
    /// A bare word: a directive name (`WorldBegin`).
    Name(String),
    /// A quoted string, escapes resolved.
    Str(String),
    /// A number; `integer` when it was written without `.` or exponent.
    Number {
        value: f64,
        integer: bool,
    },
    LBracket,
    RBracket,
    /// Text that is no token (already reported): the directive it sits in is
    /// not interpreted, so one mistake gives one error.
    Error,
}

/// A token and the bytes it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    pub kind: TokenKind,
    pub range: Range<usize>,
}

fn is_name_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_name_continue(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

fn is_number_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '.' || c == '+' || c == '-' || c == '_'
}

/// Whether `s` is a RIB number: an optional sign, digits with at most one `.`
/// (at least one digit), then optionally `e`/`E`, an optional sign and digits.
fn number_shape(s: &str) -> Option<bool> {
    let b = s.as_bytes();
    let mut i = 0;
    if matches!(b.first(), Some(b'+' | b'-')) {
        i += 1;
    }
    let mut digits = 0;
    let mut dot = false;
    while let Some(&c) = b.get(i) {
        if c.is_ascii_digit() {
            digits += 1;
        } else if c == b'.' && !dot {
            dot = true;
        } else {
            break;
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    let mut exponent = false;
    if matches!(b.get(i), Some(b'e' | b'E')) {
        exponent = true;
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let start = i;
        while b.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
        }
        if i == start {
            return None;
        }
    }
    (i == b.len()).then_some(!dot && !exponent)
}

/// The character at byte `pos` (a char boundary), if any.
fn at(text: &str, pos: usize) -> Option<char> {
    text.get(pos..).and_then(|t| t.chars().next())
}

/// Splits `text` into tokens. Never panics; every problem is a diagnostic (and an
/// [`TokenKind::Error`] token) and the lexer goes on after it.
pub fn lex(text: &str, file: FileId) -> (Vec<Token>, Vec<Diagnostic>) {
    let mut tokens = Vec::new();
    let mut diags = Vec::new();
    let mut pos = 0;
    while let Some(c) = at(text, pos) {
        let start = pos;
        pos += c.len_utf8();
        if c.is_whitespace() {
            continue;
        }
        if c == '#' {
            while let Some(c) = at(text, pos) {
                if c == '\n' {
                    break;
                }
                pos += c.len_utf8();
            }
            continue;
        }
        if c == '[' || c == ']' {
            let kind = if c == '[' {
                TokenKind::LBracket
            } else {
                TokenKind::RBracket
            };
            tokens.push(Token {
                kind,
                range: start..pos,
            });
            continue;
        }
        if c == '"' {
            let mut value = String::new();
            let mut closed = false;
            let mut line_end = None;
            while let Some(c) = at(text, pos) {
                pos += c.len_utf8();
                match c {
                    '"' => {
                        closed = true;
                        break;
                    }
                    '\\' => {
                        let Some(e) = at(text, pos) else { break };
                        pos += e.len_utf8();
                        if e == '\n' {
                            line_end.get_or_insert(pos - 1);
                        }
                        value.push(match e {
                            'n' => '\n',
                            't' => '\t',
                            'r' => '\r',
                            'b' => '\u{8}',
                            'f' => '\u{c}',
                            other => other,
                        });
                    }
                    '\n' => {
                        line_end.get_or_insert(pos - 1);
                        value.push(c);
                    }
                    _ => value.push(c),
                }
            }
            if closed {
                tokens.push(Token {
                    kind: TokenKind::Str(value),
                    range: start..pos,
                });
            } else {
                // Read on after the line the string began on.
                let end = line_end.unwrap_or(text.len());
                pos = end;
                tokens.push(Token {
                    kind: TokenKind::Error,
                    range: start..end,
                });
                diags.push(
                    Diagnostic::error(codes::UNTERMINATED_STRING, "unterminated string")
                        .at_with(Span::new(file, start..end), "this string is never closed")
                        .with_help("add the closing '\"'"),
                );
            }
            continue;
        }
        if is_name_start(c) {
            while let Some(c) = at(text, pos) {
                if !is_name_continue(c) {
                    break;
                }
                pos += c.len_utf8();
            }
            let name = text.get(start..pos).unwrap_or("").to_owned();
            tokens.push(Token {
                kind: TokenKind::Name(name),
                range: start..pos,
            });
            continue;
        }
        if c.is_ascii_digit() || c == '.' || c == '+' || c == '-' {
            let mut prev = c;
            while let Some(c) = at(text, pos) {
                // A sign continues a number only right after an exponent letter.
                let continues = if c == '+' || c == '-' {
                    matches!(prev, 'e' | 'E')
                } else {
                    is_number_char(c)
                };
                if !continues {
                    break;
                }
                prev = c;
                pos += c.len_utf8();
            }
            let s = text.get(start..pos).unwrap_or("");
            let shape = number_shape(s);
            let parsed = shape.and_then(|integer| {
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(|value| (value, integer))
            });
            if let Some((value, integer)) = parsed {
                tokens.push(Token {
                    kind: TokenKind::Number { value, integer },
                    range: start..pos,
                });
            } else {
                let why = if shape.is_some() {
                    "it is too large for a 64-bit float"
                } else {
                    "a number is an optional sign, digits with at most one '.', and an optional exponent such as e-3"
                };
                tokens.push(Token {
                    kind: TokenKind::Error,
                    range: start..pos,
                });
                diags.push(
                    Diagnostic::error(codes::MALFORMED_NUMBER, format!("malformed number `{s}`"))
                        .at_with(Span::new(file, start..pos), "not a number")
                        .with_note(why)
                        .with_help("write a number such as 1, -0.5 or 2.5e-3, separated from what follows by a space"),
                );
            }
            continue;
        }
        // A run of characters that start no token: one diagnostic.
        while let Some(c) = at(text, pos) {
            let starts_token = c.is_whitespace()
                || matches!(c, '#' | '[' | ']' | '"' | '.' | '+' | '-')
                || is_name_start(c)
                || c.is_ascii_digit();
            if starts_token {
                break;
            }
            pos += c.len_utf8();
        }
        let s = text.get(start..pos).unwrap_or("");
        let plural = if s.chars().count() > 1 { "s" } else { "" };
        tokens.push(Token {
            kind: TokenKind::Error,
            range: start..pos,
        });
        diags.push(
            Diagnostic::error(codes::UNKNOWN_CHARACTER, format!("unexpected character{plural} `{}`", s.escape_debug()))
                .at_with(Span::new(file, start..pos), "no RIB token starts here")
                .with_help("RIB has directive names, \"strings\", numbers, [ ] arrays and # comments; remove this or quote it"),
        );
    }
    (tokens, diags)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<TokenKind> {
        let (t, d) = lex(text, FileId(0));
        assert!(d.is_empty(), "{d:?}");
        assert!(t.iter().all(|t| t.kind != TokenKind::Error));
        t.into_iter().map(|t| t.kind).collect()
    }

    fn num(value: f64, integer: bool) -> TokenKind {
        TokenKind::Number { value, integer }
    }

    #[test]
    fn names_strings_numbers_brackets_and_comments() {
        assert_eq!(
            kinds("Sphere 1 -1.5 +2 .5e1 # comment [\n\"Kd\" [0.8 1E-2]"),
            vec![
                TokenKind::Name("Sphere".into()),
                num(1.0, true),
                num(-1.5, false),
                num(2.0, true),
                num(5.0, false),
                TokenKind::Str("Kd".into()),
                TokenKind::LBracket,
                num(0.8, false),
                num(0.01, false),
                TokenKind::RBracket,
            ]
        );
    }

    #[test]
    fn escapes_and_ranges() {
        let (t, _) = lex(r#"  "a\"b\n\q" X"#, FileId(0));
        assert_eq!(t[0].kind, TokenKind::Str("a\"b\nq".into()));
        assert_eq!(t[0].range, 2..12);
        assert_eq!(t[1].range, 13..14);
    }

    #[test]
    fn a_sign_after_a_number_starts_a_new_number() {
        assert_eq!(
            kinds("[1-2]"),
            vec![
                TokenKind::LBracket,
                num(1.0, true),
                num(-2.0, true),
                TokenKind::RBracket
            ]
        );
    }

    #[test]
    fn bad_tokens_are_coded() {
        let codes_of =
            |s: &str| -> Vec<String> { lex(s, FileId(0)).1.into_iter().map(|d| d.code).collect() };
        assert_eq!(codes_of("1.2.3"), vec![codes::MALFORMED_NUMBER]);
        assert_eq!(codes_of("1e"), vec![codes::MALFORMED_NUMBER]);
        assert_eq!(codes_of("-"), vec![codes::MALFORMED_NUMBER]);
        assert_eq!(codes_of("1e999"), vec![codes::MALFORMED_NUMBER]);
        assert_eq!(codes_of("3x"), vec![codes::MALFORMED_NUMBER]);
        assert_eq!(
            codes_of("@@ $"),
            vec![codes::UNKNOWN_CHARACTER, codes::UNKNOWN_CHARACTER]
        );
        assert_eq!(codes_of("\"abc\nSphere"), vec![codes::UNTERMINATED_STRING]);
        // An unterminated string ends at its line; lexing goes on after it.
        let (t, d) = lex("X \"abc\nY", FileId(0));
        assert_eq!(d[0].primary.as_ref().map(|s| s.range.clone()), Some(2..6));
        assert_eq!(
            t.last().map(|t| &t.kind),
            Some(&TokenKind::Name("Y".into()))
        );
    }
}
