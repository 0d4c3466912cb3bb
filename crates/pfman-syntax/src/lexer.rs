//! The lexer: text → tokens (every byte lands in exactly one token).
//!
//! Hand-written so that every malformed input has a precise error: unknown
//! characters become [`ERROR_TOKEN`]s, an unterminated block comment runs to the
//! end of the file, an unterminated string stops at the end of its line.

use rowan::{TextRange, TextSize};

use crate::SyntaxKind::{self, *};
use crate::error::{SyntaxError, codes};

/// One token: its kind and its length in bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Token {
    pub kind: SyntaxKind,
    pub len: TextSize,
}

/// Splits `text` into tokens (trivia included) and reports lexical errors.
/// The token lengths always add up to `text.len()`.
pub fn tokenize(text: &str) -> (Vec<Token>, Vec<SyntaxError>) {
    let mut lx = Lexer {
        text,
        bytes: text.as_bytes(),
        pos: 0,
        tokens: Vec::with_capacity(text.len() / 3 + 1),
        errors: Vec::new(),
    };
    while lx.pos < lx.bytes.len() {
        let start = lx.pos;
        let kind = lx.next_kind();
        if lx.pos <= start {
            // Cannot happen (every branch advances), but never loop forever.
            lx.pos = start + char_len(text, start);
        }
        lx.push(kind, start);
    }
    (lx.tokens, lx.errors)
}

struct Lexer<'a> {
    text: &'a str,
    bytes: &'a [u8],
    pos: usize,
    tokens: Vec<Token>,
    errors: Vec<SyntaxError>,
}

fn char_len(text: &str, at: usize) -> usize {
    text.get(at..)
        .and_then(|rest| rest.chars().next())
        .map_or(1, char::len_utf8)
}

fn range(start: usize, end: usize) -> TextRange {
    TextRange::new(size(start), size(end))
}

fn size(n: usize) -> TextSize {
    TextSize::new(u32::try_from(n).unwrap_or(u32::MAX))
}

fn is_ident_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_'
}

fn is_ident_continue(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Characters that start some token (everything else is an unknown character).
fn starts_token(text: &str, at: usize) -> bool {
    let Some(&b) = text.as_bytes().get(at) else {
        return false;
    };
    if b.is_ascii_whitespace() || is_ident_start(b) || b.is_ascii_digit() {
        return true;
    }
    match b {
        b'(' | b')' | b'[' | b']' | b'{' | b'}' | b';' | b',' | b'?' | b':' | b'+' | b'-'
        | b'*' | b'/' | b'%' | b'^' | b'!' | b'&' | b'|' | b'<' | b'>' | b'=' | b'"' | b'$' => true,
        b'.' => text.as_bytes().get(at + 1).is_some_and(u8::is_ascii_digit),
        _ => false,
    }
}

impl Lexer<'_> {
    fn peek(&self, n: usize) -> u8 {
        self.bytes.get(self.pos + n).copied().unwrap_or(0)
    }

    fn push(&mut self, kind: SyntaxKind, start: usize) {
        self.tokens.push(Token {
            kind,
            len: size(self.pos - start),
        });
    }

    fn error(&mut self, code: &'static str, msg: &str, r: TextRange, help: &str) {
        self.errors
            .push(SyntaxError::new(code, msg, r).with_help(help));
    }

    fn next_kind(&mut self) -> SyntaxKind {
        let start = self.pos;
        let b = self.peek(0);
        if b.is_ascii_whitespace() {
            while self.peek(0).is_ascii_whitespace() && self.pos < self.bytes.len() {
                self.pos += 1;
            }
            return WHITESPACE;
        }
        if is_ident_start(b) {
            while is_ident_continue(self.peek(0)) && self.pos < self.bytes.len() {
                self.pos += 1;
            }
            let word = self.text.get(start..self.pos).unwrap_or_default();
            return SyntaxKind::from_keyword(word).unwrap_or(IDENT);
        }
        if b.is_ascii_digit() || (b == b'.' && self.peek(1).is_ascii_digit()) {
            return self.number();
        }
        match b {
            b'/' if self.peek(1) == b'/' => {
                while self.pos < self.bytes.len() && self.peek(0) != b'\n' {
                    self.pos += 1;
                }
                COMMENT
            }
            b'/' if self.peek(1) == b'*' => {
                self.pos += 2;
                loop {
                    if self.pos >= self.bytes.len() {
                        self.error(
                            codes::UNTERMINATED_COMMENT,
                            "unterminated block comment",
                            range(start, start + 2),
                            "close the comment with '*/'",
                        );
                        break;
                    }
                    if self.peek(0) == b'*' && self.peek(1) == b'/' {
                        self.pos += 2;
                        break;
                    }
                    self.pos += 1;
                }
                COMMENT
            }
            b'"' => self.string(),
            b'$' => {
                self.pos += 1;
                if !self.peek(0).is_ascii_digit() {
                    self.error(
                        codes::BAD_EINSTEIN,
                        "expected the number of an Einstein index after '$'",
                        range(start, self.pos),
                        "Einstein indices are written '$1', '$2', ...",
                    );
                    return ERROR_TOKEN;
                }
                while self.peek(0).is_ascii_digit() && self.pos < self.bytes.len() {
                    self.pos += 1;
                }
                EINSTEIN
            }
            _ => self.punct(),
        }
    }

    fn number(&mut self) -> SyntaxKind {
        let start = self.pos;
        let mut kind = INT_NUMBER;
        self.digits();
        if self.peek(0) == b'.' {
            kind = FLOAT_NUMBER;
            self.pos += 1;
            self.digits();
        }
        if matches!(self.peek(0), b'e' | b'E') {
            let sign = usize::from(matches!(self.peek(1), b'+' | b'-'));
            if self.peek(1 + sign).is_ascii_digit() {
                self.pos += 1 + sign;
                self.digits();
                kind = FLOAT_NUMBER;
            } else if !is_ident_continue(self.peek(1)) {
                // `1e`, `1e+`: an exponent marker with no digits.
                self.pos += 1 + sign;
                self.error(
                    codes::BAD_NUMBER,
                    "expected exponent digits in this number",
                    range(start, self.pos),
                    "write the exponent, as in '1e-3', or remove the 'e'",
                );
                kind = FLOAT_NUMBER;
            }
        }
        kind
    }

    fn digits(&mut self) {
        while self.peek(0).is_ascii_digit() && self.pos < self.bytes.len() {
            self.pos += 1;
        }
    }

    fn string(&mut self) -> SyntaxKind {
        let start = self.pos;
        self.pos += 1;
        loop {
            match self.bytes.get(self.pos).copied() {
                None | Some(b'\n') => {
                    self.error(
                        codes::UNTERMINATED_STRING,
                        "unterminated string literal",
                        range(start, self.pos),
                        "close the string with '\"' on the same line",
                    );
                    break;
                }
                Some(b'"') => {
                    self.pos += 1;
                    break;
                }
                Some(b'\\') => {
                    let esc = self.pos;
                    self.pos += 1;
                    match self.bytes.get(self.pos).copied() {
                        Some(
                            b'n' | b't' | b'r' | b'a' | b'b' | b'f' | b'v' | b'\\' | b'"' | b'\''
                            | b'?',
                        ) => self.pos += 1,
                        Some(b'0'..=b'7') => {
                            let mut n = 0;
                            while n < 3 && matches!(self.peek(0), b'0'..=b'7') {
                                self.pos += 1;
                                n += 1;
                            }
                        }
                        Some(b'x') if self.peek(1).is_ascii_hexdigit() => {
                            self.pos += 1;
                            while self.peek(0).is_ascii_hexdigit() && self.pos < self.bytes.len() {
                                self.pos += 1;
                            }
                        }
                        None | Some(b'\n') => {}
                        Some(_) => {
                            let end = self.pos + char_len(self.text, self.pos);
                            self.pos = end;
                            self.error(
                                codes::BAD_ESCAPE,
                                "unknown escape sequence in string literal",
                                range(esc, end),
                                "use one of \\n \\t \\r \\\\ \\\" \\' \\0, or write '\\\\' for a backslash",
                            );
                        }
                    }
                }
                Some(_) => self.pos += char_len(self.text, self.pos),
            }
        }
        STRING
    }

    fn punct(&mut self) -> SyntaxKind {
        let (kind, len) = match (self.peek(0), self.peek(1)) {
            (b'+', b'+') => (PLUS2, 2),
            (b'-', b'-') => (MINUS2, 2),
            (b'+', b'=') => (PLUSEQ, 2),
            (b'-', b'=') => (MINUSEQ, 2),
            (b'*', b'=') => (STAREQ, 2),
            (b'/', b'=') => (SLASHEQ, 2),
            (b'^', b'=') => (CARETEQ, 2),
            (b'%', b'=') => (PERCENTEQ, 2),
            (b'&', b'&') => (AMP2, 2),
            (b'|', b'|') => (PIPE2, 2),
            (b'<', b'<') => (SHL, 2),
            (b'>', b'>') => (SHR, 2),
            (b'<', b'=') => (LTEQ, 2),
            (b'>', b'=') => (GTEQ, 2),
            (b'=', b'=') => (EQ2, 2),
            (b'!', b'=') => (NEQ, 2),
            (b'(', _) => (L_PAREN, 1),
            (b')', _) => (R_PAREN, 1),
            (b'[', _) => (L_BRACK, 1),
            (b']', _) => (R_BRACK, 1),
            (b'{', _) => (L_CURLY, 1),
            (b'}', _) => (R_CURLY, 1),
            (b';', _) => (SEMICOLON, 1),
            (b',', _) => (COMMA, 1),
            (b'?', _) => (QUESTION, 1),
            (b':', _) => (COLON, 1),
            (b'+', _) => (PLUS, 1),
            (b'-', _) => (MINUS, 1),
            (b'*', _) => (STAR, 1),
            (b'/', _) => (SLASH, 1),
            (b'%', _) => (PERCENT, 1),
            (b'^', _) => (CARET, 1),
            (b'!', _) => (BANG, 1),
            (b'&', _) => (AMP, 1),
            (b'|', _) => (PIPE, 1),
            (b'<', _) => (LT, 1),
            (b'>', _) => (GT, 1),
            (b'=', _) => (EQ, 1),
            _ => {
                // A run of characters that start no token: one error token, one error.
                let start = self.pos;
                while self.pos < self.bytes.len() && !starts_token(self.text, self.pos) {
                    self.pos += char_len(self.text, self.pos);
                }
                let what = self.text.get(start..self.pos).unwrap_or_default();
                let msg = if what.chars().count() == 1 {
                    format!("unknown character {what:?}")
                } else {
                    format!("unknown characters {what:?}")
                };
                let help = if what.starts_with('#') {
                    "pfman has no preprocessor: remove '#include' and '#define' lines"
                } else if what.starts_with('.') {
                    "pfman has no '.' operator: index arrays with '[ ]'"
                } else {
                    "remove it; pfman has no token that starts with it"
                };
                self.errors.push(
                    SyntaxError::new(codes::UNKNOWN_CHAR, msg, range(start, self.pos))
                        .with_help(help),
                );
                return ERROR_TOKEN;
            }
        };
        self.pos += len;
        kind
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<(SyntaxKind, String)> {
        let (tokens, _) = tokenize(text);
        let mut pos = 0usize;
        let mut out = Vec::new();
        for t in tokens {
            let end = pos + usize::from(t.len);
            if t.kind != WHITESPACE {
                out.push((t.kind, text[pos..end].to_string()));
            }
            pos = end;
        }
        out
    }

    #[test]
    fn numbers() {
        let got = kinds("1 .5 1. 1e-3 2.5E+10 07 1e x");
        let k: Vec<_> = got.iter().map(|(k, _)| *k).collect();
        assert_eq!(
            k,
            [
                INT_NUMBER,
                FLOAT_NUMBER,
                FLOAT_NUMBER,
                FLOAT_NUMBER,
                FLOAT_NUMBER,
                INT_NUMBER,
                FLOAT_NUMBER,
                IDENT
            ]
        );
        let (_, errors) = tokenize("1e x");
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].code, codes::BAD_NUMBER);
    }

    #[test]
    fn operators_longest_match() {
        let got = kinds("^= ^ ++ + += >> >= > << <= < == = != ! && & || | %= -- -=");
        let k: Vec<_> = got.iter().map(|(k, _)| *k).collect();
        assert_eq!(
            k,
            [
                CARETEQ, CARET, PLUS2, PLUS, PLUSEQ, SHR, GTEQ, GT, SHL, LTEQ, LT, EQ2, EQ, NEQ,
                BANG, AMP2, AMP, PIPE2, PIPE, PERCENTEQ, MINUS2, MINUSEQ
            ]
        );
    }

    #[test]
    fn keywords_idents_einstein() {
        let got = kinds("transform_as_normal unitx unit $12 $ x");
        assert_eq!(
            got.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
            [
                TRANSFORM_AS_NORMAL_KW,
                IDENT,
                UNIT_KW,
                EINSTEIN,
                ERROR_TOKEN,
                IDENT
            ]
        );
    }

    #[test]
    fn comments_and_unterminated() {
        let got = kinds("a // x\n/* y */ b /* z");
        assert_eq!(
            got.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
            [IDENT, COMMENT, COMMENT, IDENT, COMMENT]
        );
        let (_, errors) = tokenize("b /* z");
        assert_eq!(errors.len(), 1);
        assert_eq!(errors[0].code, codes::UNTERMINATED_COMMENT);
    }

    #[test]
    fn strings() {
        let got = kinds(
            r#""a\n\"b\x41\101" "bad\q" "open
x"#,
        );
        assert_eq!(
            got.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
            [STRING, STRING, STRING, IDENT]
        );
        let (_, errors) = tokenize("\"bad\\q\" \"open\nx");
        let codes: Vec<_> = errors.iter().map(|e| e.code).collect();
        assert_eq!(codes, [codes::BAD_ESCAPE, codes::UNTERMINATED_STRING]);
    }

    #[test]
    fn unknown_characters_group_into_one_error() {
        let (tokens, errors) = tokenize("a @#é b . c");
        assert_eq!(errors.len(), 2);
        assert!(tokens.iter().any(|t| t.kind == ERROR_TOKEN));
        let total: u32 = tokens.iter().map(|t| u32::from(t.len)).sum();
        assert_eq!(total as usize, "a @#é b . c".len());
    }
}
