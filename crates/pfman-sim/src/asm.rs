//! The textual form of streams (`.pfs`): parser, printer and lowering to a
//! [`Stream`], with `E08xx` diagnostics that carry spans.
//!
//! ```text
//! ; a comment
//! let n_dot_l = m[96:16] s.fixed<15,15>   ; a label for a field
//! lin n_dot_l, #0.5, #0, #-1
//! add m[0:32] float<8,23>, m[32:32] float<8,23>, #1.5
//! print "n.l", n_dot_l
//! ```
//!
//! One statement per line; `;` starts a comment. Operands: fields
//! `m[addr:width] FORMAT` or labels, backing fields `b[addr:width]`, immediates
//! `#-3`, `#0.25`, `#0x3f80:u.fixed<16,0>`, strings `"…"`, channel names. The
//! printer writes the canonical form (single spaces, `, ` between operands, ` ; `
//! before a trailing comment), so `print(parse(text)) == text` for canonical text
//! and `lower(parse(print_stream(s))) == s` for every stream.
//!
//! Nothing here panics on any input: every problem is a [`Diagnostic`].

// Diagnostics are large but parse errors are rare and end the line: keep them unboxed.
#![allow(clippy::result_large_err)]

use std::collections::HashMap;
use std::ops::Range;

use pfman_diag::{Diagnostic, FileId, Span};

use crate::isa::*;
use crate::preset::Preset;
use crate::validate::{StreamError, validate};

/// Unexpected character.
pub const E_CHAR: &str = "E0801";
/// Unknown instruction.
pub const E_MNEMONIC: &str = "E0802";
/// Syntax error (expected something else).
pub const E_SYNTAX: &str = "E0803";
/// Undefined label.
pub const E_UNDEFINED: &str = "E0804";
/// Duplicate label.
pub const E_LABEL: &str = "E0805";
/// Number literal out of range or malformed.
pub const E_NUMBER: &str = "E0806";
/// Wrong number of operands.
pub const E_ARITY: &str = "E0816";
/// Wrong kind of operand.
pub const E_KIND: &str = "E0817";

/// A parsed operand.
#[derive(Clone, Debug, PartialEq)]
pub enum SynOperand {
    Field(Field),
    Backing(BackingField),
    /// A label, or the channel name of `out`.
    Name(String),
    Imm(Imm),
    Str(String),
}

/// A statement of one line.
#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    Let {
        name: String,
        name_range: Range<usize>,
        field: Field,
    },
    Instr {
        mnemonic: String,
        mnemonic_range: Range<usize>,
        operands: Vec<(SynOperand, Range<usize>)>,
    },
}

/// One line of a `.pfs` file.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    pub stmt: Option<Stmt>,
    /// The text after `;`, if any.
    pub comment: Option<String>,
    /// Byte range of the line (without its newline).
    pub range: Range<usize>,
}

/// A parsed `.pfs` file (lines that failed to parse are kept as blank lines with
/// their comment, if one could be found).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AsmFile {
    pub lines: Vec<Line>,
}

/// A program lowered to a stream, with the line range of every instruction.
#[derive(Clone, Debug)]
pub struct Assembled {
    /// The parsed file it was lowered from.
    pub parsed: AsmFile,
    pub stream: Stream,
    /// `spans[i]`: source range of `stream.instrs[i]`; `operand_spans[i][k]` its
    /// `k`-th operand.
    pub spans: Vec<Range<usize>>,
    pub operand_spans: Vec<Vec<Range<usize>>>,
    pub labels: HashMap<String, Field>,
}

struct Cur<'a> {
    s: &'a str,
    /// absolute offset of s[0]
    base: usize,
    i: usize,
    file: FileId,
}

type PResult<T> = Result<T, Diagnostic>;

fn is_word(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_' || c == b'.'
}

impl Cur<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.as_bytes().get(self.i).copied()
    }
    fn ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\r')) {
            self.i += 1;
        }
    }
    fn at_end(&self) -> bool {
        matches!(self.peek(), None | Some(b';'))
    }
    fn span(&self, a: usize, b: usize) -> Span {
        let n = self.s.len();
        Span::new(
            self.file,
            self.base + a.min(n)..self.base + b.min(n).max(a.min(n)),
        )
    }
    fn abs(&self, a: usize, b: usize) -> Range<usize> {
        self.base + a..self.base + b
    }
    /// Error at the current position (one character wide).
    fn err_here(&self, code: &str, msg: impl Into<String>, label: &str) -> Diagnostic {
        let len = self.s[self.i.min(self.s.len())..]
            .chars()
            .next()
            .map_or(0, |c| c.len_utf8());
        let code = if self
            .peek()
            .is_some_and(|c| !c.is_ascii() || c.is_ascii_control())
        {
            E_CHAR
        } else {
            code
        };
        Diagnostic::error(code, msg).at_with(self.span(self.i, self.i + len), label)
    }
    fn expect(&mut self, c: u8, what: &str) -> PResult<()> {
        self.ws();
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(self.err_here(
                E_SYNTAX,
                format!("expected {what}{}", self.found()),
                &format!("expected {what}"),
            ))
        }
    }
    fn found(&self) -> String {
        match self.s[self.i.min(self.s.len())..].chars().next() {
            None => ", found the end of the line".into(),
            Some(';') => ", found a comment".into(),
            Some(c) => format!(", found `{c}`"),
        }
    }
    fn word(&mut self) -> (usize, &str) {
        self.ws();
        let a = self.i;
        while self.peek().is_some_and(is_word) {
            self.i += 1;
        }
        (a, &self.s[a..self.i])
    }
    fn uint(&mut self, what: &str) -> PResult<u32> {
        self.ws();
        let a = self.i;
        while self.peek().is_some_and(|c| c.is_ascii_digit()) {
            self.i += 1;
        }
        if a == self.i {
            return Err(self.err_here(
                E_SYNTAX,
                format!("expected {what}{}", self.found()),
                "expected a number",
            ));
        }
        self.s[a..self.i].parse().map_err(|_| {
            Diagnostic::error(
                E_NUMBER,
                format!("{what} `{}` is too large", &self.s[a..self.i]),
            )
            .at_with(self.span(a, self.i), "too large")
            .with_help("addresses, widths and format sizes fit in 32 bits")
        })
    }
    fn int(&mut self, what: &str) -> PResult<i32> {
        self.ws();
        let a = self.i;
        if self.peek() == Some(b'-') {
            self.i += 1;
        }
        let neg = self.i > a;
        let v = self.uint(what)?;
        let v = i64::from(v);
        let v = if neg { -v } else { v };
        i32::try_from(v).map_err(|_| {
            Diagnostic::error(
                E_NUMBER,
                format!("{what} `{}` is out of range", &self.s[a..self.i]),
            )
            .at_with(self.span(a, self.i), "out of range")
        })
    }

    fn format(&mut self) -> PResult<Format> {
        let (a, w) = self.word();
        let w = w.to_string();
        let kind = match w.as_str() {
            "s.fixed" => 0,
            "u.fixed" => 1,
            "float" => 2,
            _ => {
                let msg = if w.is_empty() {
                    format!("expected a format{}", self.found())
                } else {
                    format!("`{w}` is not a format")
                };
                return Err(Diagnostic::error(E_SYNTAX, msg)
                    .at_with(self.span(a, self.i.max(a + 1)), "expected a format")
                    .with_help("formats are s.fixed<size,exp>, u.fixed<size,exp> and float<exp_bits,frac_bits>"));
            }
        };
        self.expect(b'<', "`<`")?;
        let x = self.int("a format size")?;
        self.expect(b',', "`,`")?;
        let y = self.int("a format exponent")?;
        self.expect(b'>', "`>`")?;
        let size = u32::try_from(x).unwrap_or(u32::MAX);
        Ok(match kind {
            0 => Format::Fixed(FixedFmt::s(size, y)),
            1 => Format::Fixed(FixedFmt::u(size, y)),
            _ => Format::Float(FloatFmt::new(size, u32::try_from(y).unwrap_or(u32::MAX))),
        })
    }

    /// After the `m`/`b` word: `[addr:width]`.
    fn bracket(&mut self) -> PResult<(u32, u32)> {
        self.expect(b'[', "`[`")?;
        let addr = self.uint("a bit address")?;
        self.expect(b':', "`:`")?;
        let width = self.uint("a width")?;
        self.expect(b']', "`]`")?;
        Ok((addr, width))
    }

    fn immediate(&mut self) -> PResult<Imm> {
        // at '#'
        self.i += 1;
        let a = self.i;
        if self.peek() == Some(b'-') {
            self.i += 1;
        }
        let neg = self.i > a;
        let value = if self.s[self.i..].starts_with("0x") || self.s[self.i..].starts_with("0X") {
            if neg {
                return Err(
                    Diagnostic::error(E_NUMBER, "raw-bit immediates cannot be negative")
                        .at_with(self.span(a, self.i), "here")
                        .with_help("write the two's complement bits, or a decimal number"),
                );
            }
            self.i += 2;
            let h = self.i;
            while self
                .peek()
                .is_some_and(|c| c.is_ascii_hexdigit() || c == b'_')
            {
                self.i += 1;
            }
            let digits: String = self.s[h..self.i].chars().filter(|&c| c != '_').collect();
            let v = u64::from_str_radix(&digits, 16).map_err(|_| {
                Diagnostic::error(
                    E_NUMBER,
                    format!(
                        "`{}` is not a 64-bit hexadecimal number",
                        &self.s[a..self.i]
                    ),
                )
                .at_with(self.span(a - 1, self.i), "bad raw bits")
            })?;
            ImmValue::Bits(v)
        } else {
            let d = self.i;
            let mut real = false;
            while let Some(c) = self.peek() {
                if c.is_ascii_digit() || c == b'_' {
                    self.i += 1;
                } else if c == b'.' {
                    real = true;
                    self.i += 1;
                } else if (c == b'e' || c == b'E') && self.i > d {
                    real = true;
                    self.i += 1;
                    if matches!(self.peek(), Some(b'-' | b'+')) {
                        self.i += 1;
                    }
                } else {
                    break;
                }
            }
            let text: String = self.s[a..self.i].chars().filter(|&c| c != '_').collect();
            if self.i == d {
                return Err(self.err_here(
                    E_SYNTAX,
                    format!("expected a number after `#`{}", self.found()),
                    "expected a number",
                ));
            }
            let bad = || {
                Diagnostic::error(E_NUMBER, format!("`{text}` is not a valid number"))
                    .at_with(self.span(a - 1, self.i), "bad number")
                    .with_help(
                        "immediates are integers (#-3), reals (#0.25, #1e-3) or raw bits (#0x3f80)",
                    )
            };
            if real {
                let x: f64 = text.parse().map_err(|_| bad())?;
                if !x.is_finite() {
                    return Err(bad());
                }
                ImmValue::Real(x)
            } else {
                let v: i64 = text.parse().map_err(|_| {
                    Diagnostic::error(E_NUMBER, format!("integer `{text}` does not fit 64 bits"))
                        .at_with(self.span(a - 1, self.i), "out of range")
                        .with_help("write larger values as reals (#1e20) or raw bits")
                })?;
                ImmValue::Int(v)
            }
        };
        let fmt = if self.peek() == Some(b':') {
            self.i += 1;
            Some(self.format()?)
        } else {
            None
        };
        Ok(Imm { value, fmt })
    }

    fn string(&mut self) -> PResult<String> {
        let a = self.i;
        self.i += 1;
        let mut out = String::new();
        loop {
            let Some(c) = self.s[self.i..].chars().next() else {
                return Err(Diagnostic::error(E_SYNTAX, "unterminated string")
                    .at_with(self.span(a, self.i), "this string has no closing `\"`"));
            };
            self.i += c.len_utf8();
            match c {
                '"' => return Ok(out),
                '\\' => {
                    let Some(e) = self.s[self.i..].chars().next() else {
                        continue;
                    };
                    self.i += e.len_utf8();
                    match e {
                        'n' => out.push('\n'),
                        't' => out.push('\t'),
                        '\\' => out.push('\\'),
                        '"' => out.push('"'),
                        _ => {
                            return Err(Diagnostic::error(
                                E_SYNTAX,
                                format!("unknown escape `\\{e}`"),
                            )
                            .at_with(
                                self.span(self.i - 1 - e.len_utf8(), self.i),
                                "unknown escape",
                            )
                            .with_help("escapes are \\n \\t \\\\ \\\""));
                        }
                    }
                }
                c => out.push(c),
            }
        }
    }

    fn operand(&mut self) -> PResult<(SynOperand, Range<usize>)> {
        self.ws();
        let a = self.i;
        let op = match self.peek() {
            Some(b'#') => SynOperand::Imm(self.immediate()?),
            Some(b'"') => SynOperand::Str(self.string()?),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let (wa, w) = self.word();
                let w = w.to_string();
                self.ws();
                if (w == "m" || w == "b") && self.peek() == Some(b'[') {
                    let (addr, width) = self.bracket()?;
                    if w == "m" {
                        let fmt = self.format()?;
                        SynOperand::Field(Field { addr, width, fmt })
                    } else {
                        SynOperand::Backing(BackingField { addr, width })
                    }
                } else if w.contains('.') {
                    return Err(Diagnostic::error(
                        E_SYNTAX,
                        format!("`{w}` is not a label or operand"),
                    )
                    .at_with(self.span(wa, wa + w.len()), "labels have no dots")
                    .with_help("a field is written m[addr:width] FORMAT"));
                } else {
                    SynOperand::Name(w)
                }
            }
            _ => {
                return Err(self.err_here(
                    E_SYNTAX,
                    format!("expected an operand{}", self.found()),
                    "expected a field, label, immediate or string",
                ));
            }
        };
        Ok((op, self.abs(a, self.i)))
    }

    fn stmt(&mut self) -> PResult<Option<Stmt>> {
        self.ws();
        if self.at_end() {
            return Ok(None);
        }
        let (a, w) = self.word();
        let w = w.to_string();
        if w.is_empty() {
            return Err(self.err_here(
                E_SYNTAX,
                format!("expected an instruction{}", self.found()),
                "expected an instruction",
            ));
        }
        if w == "let" {
            let (na, name) = self.word();
            let name = name.to_string();
            let ne = self.i;
            if name.is_empty()
                || name.contains('.')
                || name.as_bytes().first().is_some_and(|c| c.is_ascii_digit())
            {
                return Err(Diagnostic::error(E_SYNTAX, "expected a label name after `let`")
                    .at_with(self.span(na, self.i.max(na + 1)), "expected a name")
                    .with_help("labels are letters, digits and `_`, starting with a letter: let n_dot_l = m[96:16] s.fixed<15,15>"));
            }
            self.expect(b'=', "`=`")?;
            let (fa, m) = self.word();
            if m != "m" {
                return Err(Diagnostic::error(
                    E_SYNTAX,
                    "a label names a pixel field `m[addr:width] FORMAT`",
                )
                .at_with(self.span(fa, self.i.max(fa + 1)), "expected `m[`"));
            }
            let (addr, width) = self.bracket()?;
            let fmt = self.format()?;
            self.ws();
            return Ok(Some(Stmt::Let {
                name,
                name_range: self.abs(na, ne),
                field: Field { addr, width, fmt },
            }));
        }
        let mnemonic_range = self.abs(a, self.i);
        let mut operands = Vec::new();
        self.ws();
        if !self.at_end() {
            loop {
                operands.push(self.operand()?);
                self.ws();
                if self.peek() == Some(b',') {
                    self.i += 1;
                    continue;
                }
                break;
            }
        }
        Ok(Some(Stmt::Instr {
            mnemonic: w,
            mnemonic_range,
            operands,
        }))
    }
}

/// Parses `.pfs` text. Always returns a program (failed lines are kept without a
/// statement) and the syntax diagnostics.
pub fn parse(text: &str, file: FileId) -> (AsmFile, Vec<Diagnostic>) {
    let mut lines = Vec::new();
    let mut diags = Vec::new();
    let mut base = 0;
    for raw in text.split('\n') {
        let range = base..base + raw.len();
        let mut cur = Cur {
            s: raw,
            base,
            i: 0,
            file,
        };
        let (stmt, comment) = match cur.stmt() {
            Ok(stmt) => {
                cur.ws();
                match cur.peek() {
                    None => (stmt, None),
                    Some(b';') => (stmt, Some(raw[cur.i + 1..].to_string())),
                    Some(_) => {
                        diags.push(cur.err_here(
                            E_SYNTAX,
                            format!(
                                "expected `,`, a comment or the end of the line{}",
                                cur.found()
                            ),
                            "unexpected",
                        ));
                        (None, comment_of(raw))
                    }
                }
            }
            Err(d) => {
                diags.push(d);
                (None, comment_of(raw))
            }
        };
        lines.push(Line {
            stmt,
            comment,
            range,
        });
        base += raw.len() + 1;
    }
    (AsmFile { lines }, diags)
}

/// The comment of a line that failed to parse: after the first `;` outside a string.
fn comment_of(raw: &str) -> Option<String> {
    let mut in_str = false;
    let mut esc = false;
    for (i, c) in raw.char_indices() {
        match c {
            _ if esc => esc = false,
            '\\' if in_str => esc = true,
            '"' => in_str = !in_str,
            ';' if !in_str => return Some(raw[i + 1..].to_string()),
            _ => {}
        }
    }
    None
}

/// Operand kinds in instruction signatures.
#[derive(Clone, Copy, PartialEq)]
enum K {
    /// a pixel field (inline or label)
    F,
    /// a source: field or immediate
    S,
    /// an immediate
    I,
    /// a shift amount: integer immediate or field
    A,
    /// a backing field
    B,
    /// a string
    Str,
    /// a channel name
    Chan,
    /// an instruction count: a plain integer immediate `#N`
    N,
}

fn signature(m: &str) -> Option<(&'static [K], Option<K>)> {
    use K::*;
    Some(match m {
        "mov" | "cvt" | "cvt.wrap" | "neg" | "abs" | "not" | "sqrt" | "floor" => (&[F, S], None),
        "add" | "sub" | "mul" | "div" | "rem" | "min" | "max" | "and" | "or" | "xor" | "eq"
        | "ne" | "lt" | "le" | "gt" | "ge" => (&[F, S, S], None),
        "shl" | "shr" => (&[F, S, A], None),
        "sel" => (&[F, S, S, S], None),
        "lin" => (&[F, I, I, I], None),
        "quad" => (&[F, I, I, I, I, I, I], None),
        "en.and" | "en.save" | "en.restore" | "en.else" => (&[F], None),
        "en.all" | "any" => (&[], None),
        "skip.none" => (&[N], None),
        "out" => (&[Chan, F], Some(F)),
        "print" => (&[Str], Some(F)),
        "load" => (&[F, B], None),
        "store" => (&[B, F], None),
        _ => return None,
    })
}

/// Every mnemonic the assembler knows.
pub const MNEMONICS: &[&str] = &[
    "mov",
    "cvt",
    "cvt.wrap",
    "neg",
    "abs",
    "not",
    "sqrt",
    "floor",
    "add",
    "sub",
    "mul",
    "div",
    "rem",
    "min",
    "max",
    "and",
    "or",
    "xor",
    "eq",
    "ne",
    "lt",
    "le",
    "gt",
    "ge",
    "shl",
    "shr",
    "sel",
    "lin",
    "quad",
    "en.and",
    "en.save",
    "en.restore",
    "en.else",
    "en.all",
    "any",
    "skip.none",
    "out",
    "print",
    "load",
    "store",
];

fn kind_name(k: K) -> &'static str {
    match k {
        K::F => "a field",
        K::S => "a field or immediate",
        K::I => "an immediate",
        K::A => "a shift amount (#k or a field)",
        K::B => "a backing-store field b[addr:width]",
        K::Str => "a string",
        K::Chan => "a channel name",
        K::N => "an instruction count #N",
    }
}

enum Lowered {
    F(Field),
    S(Operand),
    I(Imm),
    A(ShiftAmount),
    B(BackingField),
    Str(String),
    Chan(String),
    N(u32),
}

/// Lowers a parsed program to a stream: resolves labels, checks mnemonics, operand
/// counts and kinds. Does not validate against a preset (see [`assemble`]).
pub fn lower(program: &AsmFile, file: FileId) -> Result<Assembled, Vec<Diagnostic>> {
    let mut labels: HashMap<String, Field> = HashMap::new();
    let mut label_at: HashMap<String, Range<usize>> = HashMap::new();
    let mut diags = Vec::new();
    let mut instrs = Vec::new();
    let mut spans = Vec::new();
    let mut operand_spans = Vec::new();
    for line in &program.lines {
        match &line.stmt {
            None => {}
            Some(Stmt::Let {
                name,
                name_range,
                field,
            }) => {
                if let Some(prev) = label_at.get(name) {
                    diags.push(
                        Diagnostic::error(E_LABEL, format!("label `{name}` is defined twice"))
                            .at_with(Span::new(file, name_range.clone()), "defined again here")
                            .with_label(Span::new(file, prev.clone()), "first defined here")
                            .with_help("give each field its own label"),
                    );
                } else {
                    labels.insert(name.clone(), *field);
                    label_at.insert(name.clone(), name_range.clone());
                }
            }
            Some(Stmt::Instr {
                mnemonic,
                mnemonic_range,
                operands,
            }) => {
                let mspan = Span::new(file, mnemonic_range.clone());
                let Some((fixed, rest)) = signature(mnemonic) else {
                    let mut d =
                        Diagnostic::error(E_MNEMONIC, format!("unknown instruction `{mnemonic}`"))
                            .at_with(mspan, "not an instruction");
                    if let Some(s) = closest(mnemonic) {
                        d = d.with_help(format!("did you mean `{s}`?"));
                    } else {
                        d = d.with_help("see docs/igstream.md for the instruction set");
                    }
                    diags.push(d);
                    continue;
                };
                let n = operands.len();
                let ok_count = if rest.is_some() {
                    n >= fixed.len()
                } else {
                    n == fixed.len()
                };
                if !ok_count {
                    let want = if rest.is_some() {
                        format!("at least {}", fixed.len())
                    } else {
                        fixed.len().to_string()
                    };
                    let sig: Vec<&str> = fixed.iter().map(|k| kind_name(*k)).collect();
                    diags.push(
                        Diagnostic::error(
                            E_ARITY,
                            format!("`{mnemonic}` takes {want} operand(s), found {n}"),
                        )
                        .at_with(
                            Span::new(file, line_stmt_range(line, mnemonic_range)),
                            "wrong operand count",
                        )
                        .with_help(format!(
                            "`{mnemonic}` takes: {}",
                            if sig.is_empty() {
                                "nothing".to_string()
                            } else {
                                sig.join(", ")
                            }
                        )),
                    );
                    continue;
                }
                let mut low = Vec::new();
                let mut bad = false;
                for (i, (op, r)) in operands.iter().enumerate() {
                    let k = fixed.get(i).copied().or(rest).unwrap_or(K::F);
                    match lower_operand(k, op, &labels) {
                        Ok(l) => low.push(l),
                        Err(msg) => {
                            let code = if msg.starts_with("undefined") {
                                E_UNDEFINED
                            } else {
                                E_KIND
                            };
                            let mut d = Diagnostic::error(code, msg).at_with(
                                Span::new(file, r.clone()),
                                format!("expected {}", kind_name(k)),
                            );
                            if code == E_UNDEFINED {
                                d = d.with_help(
                                    "define it earlier: let NAME = m[addr:width] FORMAT",
                                );
                            }
                            diags.push(d);
                            bad = true;
                        }
                    }
                }
                if bad {
                    continue;
                }
                let Some(instr) = build(mnemonic, &low) else {
                    diags.push(
                        Diagnostic::error(E_KIND, format!("operands do not fit `{mnemonic}`"))
                            .at_with(mspan, "here"),
                    );
                    continue;
                };
                instrs.push(instr);
                spans.push(line_stmt_range(line, mnemonic_range));
                operand_spans.push(operands.iter().map(|(_, r)| r.clone()).collect());
            }
        }
    }
    if diags.is_empty() {
        Ok(Assembled {
            parsed: program.clone(),
            stream: Stream::new(instrs),
            spans,
            operand_spans,
            labels,
        })
    } else {
        Err(diags)
    }
}

fn line_stmt_range(line: &Line, m: &Range<usize>) -> Range<usize> {
    let end = match &line.comment {
        Some(c) => line.range.end.saturating_sub(c.len() + 1),
        None => line.range.end,
    };
    m.start..end.max(m.end)
}

/// The mnemonic `m` is most likely a misspelling of ([`pfman_diag::suggest`]'s
/// rule), the nearest and, at one distance, the first in alphabetical order.
fn closest(m: &str) -> Option<&'static str> {
    let mut sorted = MNEMONICS.to_vec();
    sorted.sort_unstable();
    pfman_diag::suggest::nearest(m, sorted)
}

fn lower_operand(
    k: K,
    op: &SynOperand,
    labels: &HashMap<String, Field>,
) -> Result<Lowered, String> {
    let field = |op: &SynOperand| -> Result<Option<Field>, String> {
        match op {
            SynOperand::Field(f) => Ok(Some(*f)),
            SynOperand::Name(n) => labels
                .get(n)
                .copied()
                .map(Some)
                .ok_or_else(|| format!("undefined label `{n}`")),
            _ => Ok(None),
        }
    };
    let what = |op: &SynOperand| match op {
        SynOperand::Field(_) => "a field",
        SynOperand::Backing(_) => "a backing-store field",
        SynOperand::Name(_) => "a label",
        SynOperand::Imm(_) => "an immediate",
        SynOperand::Str(_) => "a string",
    };
    let wrong = |op: &SynOperand| format!("expected {}, found {}", kind_name(k), what(op));
    match k {
        K::F => field(op)?.map(Lowered::F).ok_or_else(|| wrong(op)),
        K::S => match op {
            SynOperand::Imm(i) => Ok(Lowered::S(Operand::Imm(*i))),
            _ => field(op)?
                .map(|f| Lowered::S(Operand::Field(f)))
                .ok_or_else(|| wrong(op)),
        },
        K::I => match op {
            SynOperand::Imm(i) => Ok(Lowered::I(*i)),
            _ => Err(wrong(op)),
        },
        K::A => match op {
            SynOperand::Imm(Imm {
                value: ImmValue::Int(v),
                fmt: None,
            }) => u32::try_from(*v)
                .map(|v| Lowered::A(ShiftAmount::Imm(v)))
                .map_err(|_| format!("shift amount {v} is not a count 0..=4294967295")),
            SynOperand::Imm(_) => Err("a shift amount immediate is a plain count like #3".into()),
            _ => field(op)?
                .map(|f| Lowered::A(ShiftAmount::Field(f)))
                .ok_or_else(|| wrong(op)),
        },
        K::B => match op {
            SynOperand::Backing(b) => Ok(Lowered::B(*b)),
            _ => Err(wrong(op)),
        },
        K::Str => match op {
            SynOperand::Str(s) => Ok(Lowered::Str(s.clone())),
            _ => Err(wrong(op)),
        },
        K::Chan => match op {
            SynOperand::Name(s) => Ok(Lowered::Chan(s.clone())),
            _ => Err(wrong(op)),
        },
        K::N => match op {
            SynOperand::Imm(Imm {
                value: ImmValue::Int(v),
                fmt: None,
            }) => u32::try_from(*v)
                .map(Lowered::N)
                .map_err(|_| format!("instruction count {v} is not a count 0..=4294967295")),
            SynOperand::Imm(_) => Err("an instruction count is a plain integer like #12".into()),
            _ => Err(wrong(op)),
        },
    }
}

/// Builds an instruction from operands already checked against its signature.
fn build(m: &str, ops: &[Lowered]) -> Option<Instr> {
    use Lowered as L;
    let un = |op| match ops {
        [L::F(d), L::S(a)] => Some(Instr::Un { op, d: *d, a: *a }),
        _ => None,
    };
    let bin = |op| match ops {
        [L::F(d), L::S(a), L::S(b)] => Some(Instr::Bin {
            op,
            d: *d,
            a: *a,
            b: *b,
        }),
        _ => None,
    };
    let cmp = |op| match ops {
        [L::F(d), L::S(a), L::S(b)] => Some(Instr::Cmp {
            op,
            d: *d,
            a: *a,
            b: *b,
        }),
        _ => None,
    };
    let shift = |op| match ops {
        [L::F(d), L::S(a), L::A(k)] => Some(Instr::Shift {
            op,
            d: *d,
            a: *a,
            amount: *k,
        }),
        _ => None,
    };
    let flag = |mk: fn(Field) -> Instr| match ops {
        [L::F(f)] => Some(mk(*f)),
        _ => None,
    };
    let fields = |rest: &[Lowered]| -> Option<Vec<Field>> {
        rest.iter()
            .map(|l| match l {
                L::F(f) => Some(*f),
                _ => None,
            })
            .collect()
    };
    match m {
        "mov" => match ops {
            [L::F(d), L::S(a)] => Some(Instr::Mov { d: *d, a: *a }),
            _ => None,
        },
        "cvt" | "cvt.wrap" => match ops {
            [L::F(d), L::S(a)] => Some(Instr::Cvt {
                d: *d,
                a: *a,
                mode: if m == "cvt" {
                    CvtMode::Round
                } else {
                    CvtMode::Wrap
                },
            }),
            _ => None,
        },
        "neg" => un(UnOp::Neg),
        "abs" => un(UnOp::Abs),
        "not" => un(UnOp::Not),
        "sqrt" => un(UnOp::Sqrt),
        "floor" => un(UnOp::Floor),
        "add" => bin(BinOp::Add),
        "sub" => bin(BinOp::Sub),
        "mul" => bin(BinOp::Mul),
        "div" => bin(BinOp::Div),
        "rem" => bin(BinOp::Rem),
        "min" => bin(BinOp::Min),
        "max" => bin(BinOp::Max),
        "and" => bin(BinOp::And),
        "or" => bin(BinOp::Or),
        "xor" => bin(BinOp::Xor),
        "eq" => cmp(CmpOp::Eq),
        "ne" => cmp(CmpOp::Ne),
        "lt" => cmp(CmpOp::Lt),
        "le" => cmp(CmpOp::Le),
        "gt" => cmp(CmpOp::Gt),
        "ge" => cmp(CmpOp::Ge),
        "shl" => shift(ShiftOp::Shl),
        "shr" => shift(ShiftOp::Shr),
        "sel" => match ops {
            [L::F(d), L::S(c), L::S(a), L::S(b)] => Some(Instr::Sel {
                d: *d,
                c: *c,
                a: *a,
                b: *b,
            }),
            _ => None,
        },
        "lin" => match ops {
            [L::F(d), L::I(a), L::I(b), L::I(c)] => Some(Instr::Lin {
                d: *d,
                coef: [*a, *b, *c],
            }),
            _ => None,
        },
        "quad" => match ops {
            [
                L::F(d),
                L::I(a),
                L::I(b),
                L::I(c),
                L::I(e),
                L::I(f),
                L::I(g),
            ] => Some(Instr::Quad {
                d: *d,
                coef: [*a, *b, *c, *e, *f, *g],
            }),
            _ => None,
        },
        "en.and" => flag(|f| Instr::EnAnd { f }),
        "en.save" => flag(|f| Instr::EnSave { f }),
        "en.restore" => flag(|f| Instr::EnRestore { f }),
        "en.else" => flag(|f| Instr::EnElse { f }),
        "en.all" => ops.is_empty().then_some(Instr::EnAll),
        "any" => ops.is_empty().then_some(Instr::Any),
        "skip.none" => match ops {
            [L::N(n)] => Some(Instr::SkipNone { n: *n }),
            _ => None,
        },
        "out" => match ops {
            [L::Chan(name), rest @ ..] => Some(Instr::Out {
                name: name.clone(),
                fields: fields(rest)?,
            }),
            _ => None,
        },
        "print" => match ops {
            [L::Str(text), rest @ ..] => Some(Instr::Print {
                text: text.clone(),
                fields: fields(rest)?,
            }),
            _ => None,
        },
        "load" => match ops {
            [L::F(d), L::B(src)] => Some(Instr::Load { d: *d, src: *src }),
            _ => None,
        },
        "store" => match ops {
            [L::B(dst), L::F(a)] => Some(Instr::Store { dst: *dst, a: *a }),
            _ => None,
        },
        _ => None,
    }
}

/// Parses and lowers text, then validates the stream against a preset.
pub fn assemble(text: &str, file: FileId, preset: &Preset) -> Result<Assembled, Vec<Diagnostic>> {
    let (program, mut diags) = parse(text, file);
    if !diags.is_empty() {
        return Err(diags);
    }
    let asm = lower(&program, file)?;
    if let Err(errs) = validate(&asm.stream, preset) {
        diags.extend(
            errs.iter()
                .map(|e| stream_error_diagnostic(e, &asm, file, text.len())),
        );
        return Err(diags);
    }
    Ok(asm)
}

/// A validation error as a diagnostic pointing at its instruction (or operand).
pub fn stream_error_diagnostic(
    e: &StreamError,
    asm: &Assembled,
    file: FileId,
    text_len: usize,
) -> Diagnostic {
    let range = match (asm.spans.get(e.index), e.operand) {
        (Some(r), Some(k)) => asm
            .operand_spans
            .get(e.index)
            .and_then(|o| o.get(k))
            .cloned()
            .unwrap_or_else(|| r.clone()),
        (Some(r), None) => r.clone(),
        (None, _) => text_len..text_len,
    };
    let mut d = Diagnostic::error(e.code, e.message.clone()).at_with(Span::new(file, range), "");
    if let Some(h) = &e.help {
        d = d.with_help(h.clone());
    }
    d
}

/// The canonical text of an immediate.
pub fn imm_text(i: &Imm) -> String {
    let mut s = match i.value {
        ImmValue::Int(v) => format!("#{v}"),
        ImmValue::Real(x) => format!("#{x:?}"),
        ImmValue::Bits(b) => format!("#{b:#x}"),
    };
    if let Some(f) = i.fmt {
        s.push(':');
        s.push_str(&f.to_string());
    }
    s
}

/// The canonical text of a field.
pub fn field_text(f: &Field) -> String {
    format!("m[{}:{}] {}", f.addr, f.width, f.fmt)
}

fn str_text(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

fn syn_text(o: &SynOperand) -> String {
    match o {
        SynOperand::Field(f) => field_text(f),
        SynOperand::Backing(b) => format!("b[{}:{}]", b.addr, b.width),
        SynOperand::Name(n) => n.clone(),
        SynOperand::Imm(i) => imm_text(i),
        SynOperand::Str(s) => str_text(s),
    }
}

/// Prints a parsed program in canonical form (labels and comments kept).
pub fn print_asm_file(p: &AsmFile) -> String {
    let mut out = Vec::with_capacity(p.lines.len());
    for line in &p.lines {
        let mut s = match &line.stmt {
            None => String::new(),
            Some(Stmt::Let { name, field, .. }) => format!("let {name} = {}", field_text(field)),
            Some(Stmt::Instr {
                mnemonic, operands, ..
            }) => {
                let ops: Vec<String> = operands.iter().map(|(o, _)| syn_text(o)).collect();
                if ops.is_empty() {
                    mnemonic.clone()
                } else {
                    format!("{mnemonic} {}", ops.join(", "))
                }
            }
        };
        if let Some(c) = &line.comment {
            if !s.is_empty() {
                s.push(' ');
            }
            s.push(';');
            s.push_str(c);
        }
        out.push(s);
    }
    out.join("\n")
}

fn operand_text(o: &Operand) -> String {
    match o {
        Operand::Field(f) => field_text(f),
        Operand::Imm(i) => imm_text(i),
    }
}

/// The canonical text of one instruction (fields written inline).
pub fn instr_text(i: &Instr) -> String {
    let m = i.mnemonic();
    let ops: Vec<String> = match i {
        Instr::Mov { d, a } | Instr::Cvt { d, a, .. } | Instr::Un { d, a, .. } => {
            vec![field_text(d), operand_text(a)]
        }
        Instr::Bin { d, a, b, .. } | Instr::Cmp { d, a, b, .. } => {
            vec![field_text(d), operand_text(a), operand_text(b)]
        }
        Instr::Shift { d, a, amount, .. } => vec![
            field_text(d),
            operand_text(a),
            match amount {
                ShiftAmount::Imm(k) => format!("#{k}"),
                ShiftAmount::Field(f) => field_text(f),
            },
        ],
        Instr::Sel { d, c, a, b } => vec![
            field_text(d),
            operand_text(c),
            operand_text(a),
            operand_text(b),
        ],
        Instr::Lin { d, coef } => std::iter::once(field_text(d))
            .chain(coef.iter().map(imm_text))
            .collect(),
        Instr::Quad { d, coef } => std::iter::once(field_text(d))
            .chain(coef.iter().map(imm_text))
            .collect(),
        Instr::EnAnd { f } | Instr::EnSave { f } | Instr::EnRestore { f } | Instr::EnElse { f } => {
            vec![field_text(f)]
        }
        Instr::EnAll | Instr::Any => vec![],
        Instr::SkipNone { n } => vec![format!("#{n}")],
        Instr::Out { name, fields } => std::iter::once(name.clone())
            .chain(fields.iter().map(field_text))
            .collect(),
        Instr::Print { text, fields } => std::iter::once(str_text(text))
            .chain(fields.iter().map(field_text))
            .collect(),
        Instr::Load { d, src } => vec![field_text(d), format!("b[{}:{}]", src.addr, src.width)],
        Instr::Store { dst, a } => vec![format!("b[{}:{}]", dst.addr, dst.width), field_text(a)],
    };
    if ops.is_empty() {
        m.to_string()
    } else {
        format!("{m} {}", ops.join(", "))
    }
}

/// Prints a stream, one instruction per line.
pub fn print_stream(s: &Stream) -> String {
    s.instrs
        .iter()
        .map(instr_text)
        .collect::<Vec<_>>()
        .join("\n")
}

/// Parses a field written `m[addr:width] FORMAT` (for expectations and tools).
pub fn parse_field(text: &str) -> Option<Field> {
    let mut cur = Cur {
        s: text,
        base: 0,
        i: 0,
        file: FileId(0),
    };
    match cur.operand().ok()? {
        (SynOperand::Field(f), _) => {
            cur.ws();
            cur.peek().is_none().then_some(f)
        }
        _ => None,
    }
}

/// Assembles `.pfs` text and runs it on a fresh region at `origin`: the state and
/// report, or the diagnostics (file id 0).
pub fn run_text(
    text: &str,
    preset: &Preset,
    origin: (i64, i64),
    opts: &crate::exec::RunOptions,
) -> Result<(Assembled, crate::Region, crate::RunReport), Vec<Diagnostic>> {
    let asm = assemble(text, FileId(0), preset)?;
    match crate::exec::run_fresh(&asm.stream, preset, origin, opts) {
        Ok((region, report)) => Ok((asm, region, report)),
        Err(errs) => Err(errs
            .iter()
            .map(|e| stream_error_diagnostic(e, &asm, FileId(0), text.len()))
            .collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: FileId = FileId(0);

    fn codes(text: &str) -> Vec<String> {
        match assemble(text, F, &Preset::pixelflow()) {
            Ok(_) => vec![],
            Err(d) => d.into_iter().map(|d| d.code).collect(),
        }
    }

    #[test]
    fn parse_print_identity() {
        let text = "; demo\nlet n = m[96:16] s.fixed<15,15>\n\nlin n, #0.5, #0, #-1 ; eval\nadd m[0:32] float<8,23>, m[32:32] float<8,23>, #1.5\nmov m[200:16] u.fixed<16,0>, #0xffff:u.fixed<16,0>\nprint \"a \\\"q\\\"\", n\nout color, n, n, n\nen.all";
        let (p, d) = parse(text, F);
        assert!(d.is_empty(), "{d:?}");
        assert_eq!(print_asm_file(&p), text);
        let asm = lower(&p, F).unwrap();
        assert_eq!(asm.stream.instrs.len(), 6);
        let again = lower(&parse(&print_stream(&asm.stream), F).0, F).unwrap();
        assert_eq!(again.stream, asm.stream);
    }

    #[test]
    fn errors_have_codes_and_places() {
        let (_, d) = parse("add m[0:8 u.fixed<8,0>, #1, #2", F);
        assert_eq!(d[0].code, E_SYNTAX);
        assert_eq!(d[0].primary.as_ref().unwrap().range, 10..11);
        assert_eq!(codes("frob m[0:8] u.fixed<8,0>"), ["E0802"]);
        assert_eq!(codes("mov x, #1"), ["E0804"]);
        assert_eq!(
            codes("let x = m[0:8] u.fixed<8,0>\nlet x = m[8:8] u.fixed<8,0>"),
            ["E0805"]
        );
        assert_eq!(
            codes("mov m[0:8] u.fixed<8,0>, #99999999999999999999"),
            ["E0806"]
        );
        assert_eq!(codes("mov m[0:8] u.fixed<8,0>"), ["E0816"]);
        assert_eq!(codes("mov #1, #1"), ["E0817"]);
        assert_eq!(codes("mov m[0:8] u.fixed<8,0>, \u{e9}"), ["E0801"]);
        assert_eq!(codes("mov m[0:8] float<9,23>, #1"), ["E0807"]);
        assert_eq!(codes("mov m[0:65] u.fixed<8,0>, #1"), ["E0808"]);
        assert_eq!(codes("mov m[2044:8] u.fixed<8,0>, #1"), ["E0809"]);
        assert_eq!(codes("mov m[0:9] u.fixed<8,0>, #1"), ["E0810"]);
        assert_eq!(
            codes("add m[0:8] u.fixed<8,0>, m[8:8] u.fixed<8,4>, m[16:8] u.fixed<8,0>"),
            ["E0811"]
        );
        assert_eq!(codes("mov m[0:8] u.fixed<8,0>, #0x1ff"), ["E0812"]);
        assert_eq!(codes("en.save m[0:1] u.fixed<1,0>"), ["E0813"]);
        assert_eq!(
            codes(
                "en.save m[0:1] u.fixed<1,0>\nmov m[0:8] u.fixed<8,0>, #1\nen.restore m[0:1] u.fixed<1,0>"
            ),
            ["E0814"]
        );
        assert_eq!(codes("load m[0:8] u.fixed<8,0>, b[0:8]"), ["E0815"]);
    }

    #[test]
    fn suggestion() {
        let e = assemble("ad m[0:8] u.fixed<8,0>, #1, #1", F, &Preset::pixelflow()).unwrap_err();
        assert_eq!(e[0].help.as_deref(), Some("did you mean `add`?"));
    }

    #[test]
    fn suggestions_are_the_nearest_misspelling() {
        // min and max are both one edit away: the first alphabetically
        assert_eq!(closest("mix"), Some("max"));
        assert_eq!(closest("sqr"), Some("shr")); // and sqrt, also one edit
        assert_eq!(closest("sqrtt"), Some("sqrt"));
        assert_eq!(closest("en.sav"), Some("en.save"));
        // edits count characters, not bytes (`ä` is one edit from `a`)
        assert_eq!(closest("ädd"), Some("add"));
        // one edit per three characters: `ääd` is two from `add`
        assert_eq!(closest("ääd"), None);
        assert_eq!(closest("frobnicate"), None);
        assert_eq!(closest(&"a".repeat(40)), None);
    }
}
