//! The name index: which functions each file declares, found by a scan of its
//! tokens (no parse, no item tree, no check), so that a binder can pick the few
//! files that define what a scene names out of a crowded folder, and parse and
//! check only those.
//!
//! [`file_index`] is a salsa query over a [`SourceFile`]'s text alone. The scan
//! takes every top-level declaration head (between `;`, `}` at brace depth 0
//! and the next `(`), whose last identifier before that `(` is the function's
//! name; the token after the matching `)` says whether it has a body (`{`) or
//! is a prototype (`;`). An `=` before any `(` makes the declaration a
//! variable, not a function (`uniform float k = sqrt(2);`). The index errs on
//! the side of more names: the parser is the judge of what a file defines, and
//! a file whose braces or parentheses do not balance (where recovery may find
//! functions the scan cannot) is marked [`FileIndex::uncertain`], which callers
//! treat as "may define anything".

use pfman_syntax::SyntaxKind::{self, *};
use pfman_syntax::ast::ShadingKind;

use crate::db::{Db, SourceFile};

/// One function a file declares.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct IndexedFn {
    pub name: String,
    /// `surface`, `light`, … when the declaration head says so.
    pub kind: Option<ShadingKind>,
    /// A definition (`{ … }` follows the parameters); else a prototype.
    pub has_body: bool,
    /// `extern "C"` (a host function, defined in no file).
    pub is_extern: bool,
}

/// The functions one file declares, in file order.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct FileIndex {
    pub functions: Vec<IndexedFn>,
    /// The scan could not follow the file (unbalanced braces or parentheses):
    /// the file may define names the index does not list.
    pub uncertain: bool,
}

impl FileIndex {
    /// Whether the file may define a function `name` with a body.
    pub fn may_define(&self, name: &str) -> bool {
        self.uncertain || self.functions.iter().any(|f| f.has_body && f.name == name)
    }

    /// The non-`extern` prototypes the file declares (a definition of each is
    /// looked for in the other files).
    pub fn prototypes(&self) -> impl Iterator<Item = &str> {
        self.functions
            .iter()
            .filter(|f| !f.has_body && !f.is_extern)
            .map(|f| f.name.as_str())
    }
}

/// The name index of `file` (its text scanned, not parsed).
#[salsa::tracked(returns(ref))]
pub fn file_index(db: &dyn Db, file: SourceFile) -> FileIndex {
    scan(file.text(db))
}

fn shading_kind(k: SyntaxKind) -> Option<ShadingKind> {
    Some(match k {
        SURFACE_KW => ShadingKind::Surface,
        LIGHT_KW => ShadingKind::Light,
        PRIMITIVE_KW => ShadingKind::Primitive,
        INTERPOLATOR_KW => ShadingKind::Interpolator,
        IMAGE_KW => ShadingKind::Image,
        _ => return None,
    })
}

/// The scan itself (see the module's documentation).
pub fn scan(text: &str) -> FileIndex {
    let (tokens, _) = pfman_syntax::lexer::tokenize(text);
    // the significant tokens with their text
    let mut toks: Vec<(SyntaxKind, &str)> = Vec::with_capacity(tokens.len() / 2);
    let mut at = 0usize;
    for t in &tokens {
        let len = usize::from(t.len);
        if !t.kind.is_trivia() {
            toks.push((t.kind, text.get(at..at + len).unwrap_or("")));
        }
        at += len;
    }
    let mut out = FileIndex::default();
    let mut i = 0;
    // the current top-level declaration head
    let (mut kind, mut is_extern, mut is_var, mut last_ident) = (None, false, false, None);
    while i < toks.len() {
        let (k, t) = toks[i];
        match k {
            SEMICOLON => {
                reset(&mut kind, &mut is_extern, &mut is_var);
                last_ident = None;
            }
            EQ => is_var = true,
            EXTERN_KW => is_extern = true,
            IDENT => last_ident = Some(t),
            L_CURLY => {
                // an initializer (`= { … }`) or a stray block: skip it whole
                match skip_balanced(&toks, i, L_CURLY, R_CURLY) {
                    Some(end) => i = end,
                    None => {
                        out.uncertain = true;
                        break;
                    }
                }
                if !is_var {
                    reset(&mut kind, &mut is_extern, &mut is_var);
                    last_ident = None;
                }
            }
            R_CURLY | R_PAREN => {
                out.uncertain = true;
                reset(&mut kind, &mut is_extern, &mut is_var);
            }
            L_PAREN => {
                let Some(close) = skip_balanced(&toks, i, L_PAREN, R_PAREN) else {
                    out.uncertain = true;
                    break;
                };
                if let (Some(name), false) = (last_ident.take(), is_var) {
                    let has_body = toks.get(close + 1).is_some_and(|t| t.0 == L_CURLY);
                    out.functions.push(IndexedFn {
                        name: name.to_string(),
                        kind,
                        has_body,
                        is_extern,
                    });
                }
                i = close;
            }
            _ => {
                if let Some(sk) = shading_kind(k) {
                    kind = Some(sk);
                }
            }
        }
        i += 1;
    }
    out
}

fn reset(kind: &mut Option<ShadingKind>, ext: &mut bool, var: &mut bool) {
    *kind = None;
    *ext = false;
    *var = false;
}

/// The index of the `close` token matching the `open` at `start`, or `None`
/// when the file ends first.
fn skip_balanced(
    toks: &[(SyntaxKind, &str)],
    start: usize,
    open: SyntaxKind,
    close: SyntaxKind,
) -> Option<usize> {
    let mut depth = 0usize;
    for (j, (k, _)) in toks.iter().enumerate().skip(start) {
        if *k == open {
            depth += 1;
        } else if *k == close {
            depth -= 1;
            if depth == 0 {
                return Some(j);
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(ix: &FileIndex) -> Vec<(&str, bool)> {
        ix.functions
            .iter()
            .map(|f| (f.name.as_str(), f.has_body))
            .collect()
    }

    #[test]
    fn the_scan_finds_definitions_prototypes_and_kinds() {
        let ix = scan(
            "typedef float color[3];\n\
             uniform float k = sqrt(2);\n\
             uniform float table[2] = { 1, 2 };\n\
             float helper(float x);\n\
             extern \"C\" float host(float x);\n\
             // comment (with parentheses) { and a brace\n\
             surface stripes(float px_rc_ci[3], float f = helper(1)) { if (1) { px_rc_ci = 1; } }\n\
             light spot() { }\n\
             float helper(float x) { return x; }\n",
        );
        assert!(!ix.uncertain);
        assert_eq!(
            names(&ix),
            [
                ("helper", false),
                ("host", false),
                ("stripes", true),
                ("spot", true),
                ("helper", true)
            ]
        );
        assert_eq!(ix.functions[2].kind, Some(ShadingKind::Surface));
        assert_eq!(ix.functions[3].kind, Some(ShadingKind::Light));
        assert_eq!(ix.functions[4].kind, None);
        assert!(ix.functions[1].is_extern);
        assert_eq!(ix.prototypes().collect::<Vec<_>>(), ["helper"]);
        assert!(ix.may_define("stripes") && ix.may_define("helper"));
        assert!(!ix.may_define("host") && !ix.may_define("sqrt") && !ix.may_define("k"));
    }

    #[test]
    fn an_unbalanced_file_may_define_anything() {
        for text in [
            "surface a() { if (1) { }\nsurface b() { }\n",
            "surface a() { } }\nsurface b() { }\n",
            "surface a( { }\n",
        ] {
            let ix = scan(text);
            assert!(ix.uncertain, "{text}");
            assert!(ix.may_define("b") && ix.may_define("anything"), "{text}");
        }
    }

    #[test]
    fn the_scan_agrees_with_the_parser_on_the_standard_shaders() {
        let db = crate::Database::new();
        for (path, text) in crate::sources::STANDARD_SHADERS {
            let f = SourceFile::new(&db, (*path).to_string(), (*text).to_string());
            let ix = file_index(&db, f);
            assert!(!ix.uncertain, "{path}");
            let parsed: Vec<(String, bool)> = crate::queries::item_tree(&db, f)
                .items
                .iter()
                .filter_map(|it| match it {
                    crate::item_tree::Item::Function(fi) => Some((fi.name.clone(), fi.has_body)),
                    _ => None,
                })
                .collect();
            let scanned: Vec<(String, bool)> = ix
                .functions
                .iter()
                .map(|f| (f.name.clone(), f.has_body))
                .collect();
            assert_eq!(scanned, parsed, "{path}");
        }
    }
}
