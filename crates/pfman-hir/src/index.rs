//! The name index: which functions each file declares, found by a scan of its
//! bytes (words, brackets, `;` and `=`, with comments and strings skipped as
//! the lexer skips them; no lexer tokens, no parse, no item tree, no check),
//! so that a binder can pick the few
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

use pfman_syntax::SyntaxKind;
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

fn shading_kind(word: &[u8]) -> Option<ShadingKind> {
    Some(match word {
        b"surface" => ShadingKind::Surface,
        b"light" => ShadingKind::Light,
        b"primitive" => ShadingKind::Primitive,
        b"interpolator" => ShadingKind::Interpolator,
        b"image" => ShadingKind::Image,
        _ => return None,
    })
}

/// The significant tokens the scan looks at; everything else (numbers,
/// operators other than `=`, strings, comments, whitespace) is skipped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tok<'t> {
    Word(&'t [u8]),
    Open(u8),
    Close(u8),
    Semi,
    Assign,
}

/// The significant tokens of `text`, following the lexer's rules for what is a
/// comment (`//` to the end of the line, `/* … */`, unterminated to the end of
/// the file), a string (`"…"` with `\` escapes, ended by the end of its line)
/// and a word (a letter or `_`, then letters, digits and `_`), byte by byte and
/// without building the lexer's tokens: the scan runs over every file of a
/// crowded folder.
fn significant(text: &str) -> Vec<Tok<'_>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    while i < b.len() {
        let c = b[i];
        match c {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < b.len() && !(b[i] == b'*' && b.get(i + 1) == Some(&b'/')) {
                    i += 1;
                }
                i += 2;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    if b[i] == b'\\' && b.get(i + 1).is_some_and(|&n| n != b'\n') {
                        i += 1;
                    }
                    i += 1;
                }
                if b.get(i) == Some(&b'"') {
                    i += 1;
                }
            }
            b'(' | b'{' => {
                out.push(Tok::Open(c));
                i += 1;
            }
            b')' | b'}' => {
                out.push(Tok::Close(c));
                i += 1;
            }
            b';' => {
                out.push(Tok::Semi);
                i += 1;
            }
            b'=' | b'<' | b'>' | b'!' | b'+' | b'-' | b'*' | b'/' | b'^' | b'%' => {
                // `=` alone is an assignment; `==`, `<=`, `+=`, … are not
                let compound = b.get(i + 1) == Some(&b'=');
                if c == b'=' && !compound {
                    out.push(Tok::Assign);
                }
                i += 1 + usize::from(compound);
            }
            c if c.is_ascii_digit() => {
                // a number, exponent and all (`1e-3`): never a word
                while i < b.len() && (word(b[i]) || b[i] == b'.') {
                    let e = matches!(b[i], b'e' | b'E');
                    i += 1;
                    if e && matches!(b.get(i), Some(b'+' | b'-')) {
                        i += 1;
                    }
                }
            }
            c if c.is_ascii_alphabetic() || c == b'_' => {
                let start = i;
                while i < b.len() && word(b[i]) {
                    i += 1;
                }
                out.push(Tok::Word(&b[start..i]));
            }
            _ => i += 1,
        }
    }
    out
}

/// The scan itself (see the module's documentation).
pub fn scan(text: &str) -> FileIndex {
    let toks = significant(text);
    let mut out = FileIndex::default();
    let mut i = 0;
    // the current top-level declaration head
    let (mut kind, mut is_extern, mut is_var, mut last_ident) = (None, false, false, None);
    while i < toks.len() {
        match toks[i] {
            Tok::Semi => {
                reset(&mut kind, &mut is_extern, &mut is_var);
                last_ident = None;
            }
            Tok::Assign => is_var = true,
            Tok::Word(b"extern") => is_extern = true,
            Tok::Word(w) => match shading_kind(w) {
                Some(k) => kind = Some(k),
                None if is_keyword(w) => {}
                None => last_ident = Some(w),
            },
            Tok::Open(b'{') => {
                // an initializer (`= { … }`) or a body: skip it whole
                match skip_balanced(&toks, i, b'{', b'}') {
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
            Tok::Close(_) => {
                out.uncertain = true;
                reset(&mut kind, &mut is_extern, &mut is_var);
            }
            Tok::Open(_) => {
                let Some(close) = skip_balanced(&toks, i, b'(', b')') else {
                    out.uncertain = true;
                    break;
                };
                if let (Some(name), false) = (last_ident.take(), is_var) {
                    let has_body = toks.get(close + 1) == Some(&Tok::Open(b'{'));
                    out.functions.push(IndexedFn {
                        name: String::from_utf8_lossy(name).into_owned(),
                        kind,
                        has_body,
                        is_extern,
                    });
                }
                i = close;
            }
        }
        i += 1;
    }
    out
}

/// Whether a word is one of the language's keywords (never a function's name).
fn is_keyword(w: &[u8]) -> bool {
    std::str::from_utf8(w).is_ok_and(|w| SyntaxKind::from_keyword(w).is_some())
}

fn reset(kind: &mut Option<ShadingKind>, ext: &mut bool, var: &mut bool) {
    *kind = None;
    *ext = false;
    *var = false;
}

/// The index of the `close` token matching the `open` at `start` (parentheses
/// and braces nest independently), or `None` when the file ends first.
fn skip_balanced(toks: &[Tok<'_>], start: usize, open: u8, close: u8) -> Option<usize> {
    let mut depth = 0usize;
    for (j, t) in toks.iter().enumerate().skip(start) {
        if *t == Tok::Open(open) {
            depth += 1;
        } else if *t == Tok::Close(close) {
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

    /// Every `.pf` file under `dir`, recursively.
    fn pf_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                pf_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "pf") {
                out.push(p);
            }
        }
    }

    #[test]
    fn every_definition_the_parser_finds_in_a_fixture_the_scan_finds_too() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let mut paths = Vec::new();
        pf_files(&root, &mut paths);
        assert!(paths.len() > 50, "{} fixtures", paths.len());
        let db = crate::Database::new();
        let mut certain = 0;
        for path in paths {
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let f = SourceFile::new(&db, path.display().to_string(), text);
            let ix = file_index(&db, f);
            certain += usize::from(!ix.uncertain);
            for it in &crate::queries::item_tree(&db, f).items {
                if let crate::item_tree::Item::Function(fi) = it
                    && fi.has_body
                {
                    assert!(ix.may_define(&fi.name), "{}: {}", path.display(), fi.name);
                }
            }
        }
        assert!(
            certain > 50,
            "only {certain} fixtures scanned with certainty"
        );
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
