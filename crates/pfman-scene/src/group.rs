//! Tokens grouped into directives: a name and the values after it, up to the next
//! name. Array syntax is checked here (`[` closed, no nesting, no mixing).

use std::ops::Range;

use pfman_diag::{Diagnostic, FileId, Span};

use crate::codes;
use crate::lexer::{Token, TokenKind};

/// One value after a directive's name.
#[derive(Clone, Debug, PartialEq)]
pub enum Arg {
    Num {
        value: f64,
        integer: bool,
        range: Range<usize>,
    },
    Str {
        value: String,
        range: Range<usize>,
    },
    Array {
        items: Items,
        range: Range<usize>,
    },
}

impl Arg {
    pub fn range(&self) -> Range<usize> {
        match self {
            Arg::Num { range, .. } | Arg::Str { range, .. } | Arg::Array { range, .. } => {
                range.clone()
            }
        }
    }
}

/// The contents of an array (an empty array has no numbers).
#[derive(Clone, Debug, PartialEq)]
pub enum Items {
    Nums(Vec<(f64, bool, Range<usize>)>),
    Strs(Vec<(String, Range<usize>)>),
}

/// A directive as written.
#[derive(Clone, Debug, PartialEq)]
pub struct Directive {
    pub name: String,
    pub name_range: Range<usize>,
    pub args: Vec<Arg>,
    /// End of the last token that belongs to it.
    pub end: usize,
    /// An argument was malformed (already reported): do not interpret the arguments.
    pub broken: bool,
}

impl Directive {
    pub fn range(&self) -> Range<usize> {
        self.name_range.start..self.end.max(self.name_range.end)
    }
}

/// Groups tokens into directives, reporting values before the first directive
/// and malformed arrays.
pub fn group(tokens: &[Token], file: FileId) -> (Vec<Directive>, Vec<Diagnostic>) {
    let mut out: Vec<Directive> = Vec::new();
    let mut diags = Vec::new();
    // Values with no directive to belong to: reported once per run.
    let mut stray: Option<Range<usize>> = None;
    let flush_stray = |stray: &mut Option<Range<usize>>, diags: &mut Vec<Diagnostic>| {
        if let Some(r) = stray.take() {
            diags.push(
                Diagnostic::error(codes::EXPECTED_DIRECTIVE, "expected a directive name")
                    .at_with(Span::new(file, r), "these values belong to no directive")
                    .with_help("every line of a RIB file starts with a directive name such as `Sphere` or `Translate`; remove these values or add the directive they belong to"),
            );
        }
    };
    let mut i = 0;
    while let Some(tok) = tokens.get(i) {
        let arg = match &tok.kind {
            TokenKind::Name(name) => {
                flush_stray(&mut stray, &mut diags);
                out.push(Directive {
                    name: name.clone(),
                    name_range: tok.range.clone(),
                    args: Vec::new(),
                    end: tok.range.end,
                    broken: false,
                });
                i += 1;
                continue;
            }
            TokenKind::Number { value, integer } => {
                i += 1;
                Some(Arg::Num {
                    value: *value,
                    integer: *integer,
                    range: tok.range.clone(),
                })
            }
            TokenKind::Str(value) => {
                i += 1;
                Some(Arg::Str {
                    value: value.clone(),
                    range: tok.range.clone(),
                })
            }
            TokenKind::Error => {
                i += 1;
                if let Some(d) = out.last_mut().filter(|_| stray.is_none()) {
                    d.broken = true;
                    d.end = tok.range.end;
                }
                None
            }
            TokenKind::RBracket => {
                i += 1;
                diags.push(
                    Diagnostic::error(codes::MALFORMED_ARRAY, "`]` without a `[`")
                        .at_with(Span::new(file, tok.range.clone()), "nothing to close")
                        .with_help("remove this `]`, or add the `[` that opens the array"),
                );
                None
            }
            TokenKind::LBracket => {
                let (arg, next) = array(tokens, i, file, &mut diags);
                let end = tokens
                    .get(next.saturating_sub(1))
                    .map_or(tok.range.end, |t| t.range.end);
                i = next;
                if arg.is_none() {
                    // Keep the directive from being read with a hole in its arguments.
                    match out.last_mut() {
                        Some(d) if stray.is_none() => {
                            d.broken = true;
                            d.end = end;
                        }
                        _ => {}
                    }
                }
                arg
            }
        };
        let Some(arg) = arg else { continue };
        match out.last_mut() {
            Some(d) if stray.is_none() => {
                d.end = arg.range().end;
                d.args.push(arg);
            }
            _ => {
                let r = arg.range();
                stray = Some(match stray {
                    Some(s) => s.start..r.end,
                    None => r,
                });
            }
        }
    }
    flush_stray(&mut stray, &mut diags);
    (out, diags)
}

/// Reads the array whose `[` is `tokens[start]`; returns it (or `None` when it is
/// malformed, reported) and the index after it.
fn array(
    tokens: &[Token],
    start: usize,
    file: FileId,
    diags: &mut Vec<Diagnostic>,
) -> (Option<Arg>, usize) {
    let open = tokens.get(start).map_or(0..0, |t| t.range.clone());
    let mut nums = Vec::new();
    let mut strs = Vec::new();
    let mut problem = false;
    let mut i = start + 1;
    loop {
        let Some(tok) = tokens.get(i) else {
            diags.push(unclosed(file, open.clone(), "the file ends first"));
            return (None, i);
        };
        match &tok.kind {
            TokenKind::RBracket => {
                let range = open.start..tok.range.end;
                if problem {
                    return (None, i + 1);
                }
                if !nums.is_empty() && !strs.is_empty() {
                    diags.push(
                        Diagnostic::error(codes::MALFORMED_ARRAY, "an array mixes numbers and strings")
                            .at_with(Span::new(file, range), "numbers and strings in one array")
                            .with_help("an array holds only numbers or only strings: split it into two parameters"),
                    );
                    return (None, i + 1);
                }
                let items = if strs.is_empty() {
                    Items::Nums(nums)
                } else {
                    Items::Strs(strs)
                };
                return (Some(Arg::Array { items, range }), i + 1);
            }
            TokenKind::Name(_) => {
                diags.push(unclosed(file, open.clone(), "a directive name comes first"));
                return (None, i);
            }
            TokenKind::LBracket => {
                if !problem {
                    diags.push(
                        Diagnostic::error(codes::MALFORMED_ARRAY, "an array inside an array")
                            .at_with(
                                Span::new(file, tok.range.clone()),
                                "a second `[` before the first is closed",
                            )
                            .with_label(Span::new(file, open.clone()), "the array opened here")
                            .with_help("RIB arrays are flat: write the numbers in one `[ … ]`"),
                    );
                }
                problem = true;
                // Skip the inner array, so its `]` does not close the outer one.
                i += 1;
                while let Some(t) = tokens.get(i) {
                    if matches!(t.kind, TokenKind::RBracket | TokenKind::Name(_)) {
                        break;
                    }
                    i += 1;
                }
                if matches!(tokens.get(i).map(|t| &t.kind), Some(TokenKind::RBracket)) {
                    i += 1;
                }
            }
            TokenKind::Error => {
                problem = true;
                i += 1;
            }
            TokenKind::Number { value, integer } => {
                nums.push((*value, *integer, tok.range.clone()));
                i += 1;
            }
            TokenKind::Str(s) => {
                strs.push((s.clone(), tok.range.clone()));
                i += 1;
            }
        }
    }
}

fn unclosed(file: FileId, open: Range<usize>, why: &str) -> Diagnostic {
    Diagnostic::error(codes::MALFORMED_ARRAY, "`[` is never closed")
        .at_with(Span::new(file, open), "this array has no `]`")
        .with_note(format!("{why}; an array cannot hold a directive name"))
        .with_help("add the `]` after the array's last value")
}
