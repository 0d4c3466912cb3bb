//! `pfman-cli` (library part): what the `pfman` subcommands share.
//!
//! The binary `pfman` (`src/main.rs`) parses the command line and dispatches to one
//! module per subcommand (`check`, `run`, …). This library holds what more than one
//! subcommand, and the tests, need:
//!
//! - [`codes`]: the command line's own diagnostic codes (E09xx: usage, files, folders)
//!   and [`DIAGNOSTIC_CODES`], every code this crate can emit;
//!   [`all_diagnostic_codes`]: every code `pfman` can print, from every crate it runs
//!   (the diagnostics index test checks `docs/diagnostics.md` against it).
//! - [`files`]: turning the paths a user typed into source files
//!   ([`files::collect`]) and reading them ([`files::read_source`]), with a coded
//!   diagnostic for every way that can fail.
//! - [`report`]: printing diagnostics as a user asked (`--message-format`,
//!   `--color`), counting them, the summary line and the exit status.
//! - [`syntax_diagnostic`]: a parser error as a [`pfman_diag::Diagnostic`].
//!
//! Invariants: nothing here panics on user input (paths, file contents, arguments);
//! every failure is a [`pfman_diag::Diagnostic`] with a code from [`codes`];
//! output is deterministic (paths are sorted).

pub mod codes;
pub mod files;
pub mod report;

pub use codes::DIAGNOSTIC_CODES;

use pfman_diag::{Diagnostic, FileId, Span};

/// Every diagnostic code `pfman` can print: the syntax codes, the command line's
/// own codes, and those of every other crate the subcommands run.
///
/// When a subcommand starts running a new crate that owns codes, add its
/// `DIAGNOSTIC_CODES` here: `docs/diagnostics.md` is checked against this list.
pub fn all_diagnostic_codes() -> Vec<&'static str> {
    let mut all: Vec<&'static str> = Vec::new();
    all.extend_from_slice(pfman_syntax::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_scene::DIAGNOSTIC_CODES);
    all.extend_from_slice(pfman_sim::DIAGNOSTIC_CODES);
    all.extend_from_slice(DIAGNOSTIC_CODES);
    all.sort_unstable();
    all.dedup();
    all
}

/// A parser error as a diagnostic in `file`.
pub fn syntax_diagnostic(file: FileId, e: &pfman_syntax::SyntaxError) -> Diagnostic {
    let range = usize::from(e.range.start())..usize::from(e.range.end());
    let d = Diagnostic::error(e.code, e.message.clone()).at(Span::new(file, range));
    match &e.help {
        Some(help) => d.with_help(help.clone()),
        None => d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn syntax_errors_keep_code_message_range_and_help() {
        let parse = pfman_syntax::parse("float f(float x)\n{\n    return x\n}\n");
        let e = parse.errors().first().expect("a missing ';' is an error");
        let d = syntax_diagnostic(FileId(7), e);
        assert_eq!(d.code, e.code);
        assert_eq!(d.message, e.message);
        assert!(d.is_error());
        let span = d.primary.expect("syntax errors have a place");
        assert_eq!(span.file, FileId(7));
        assert_eq!(span.range.start, usize::from(e.range.start()));
        assert_eq!(span.range.end, usize::from(e.range.end()));
        assert_eq!(d.help, e.help);
    }

    #[test]
    fn all_codes_include_every_crates_list_once() {
        let all = all_diagnostic_codes();
        for code in pfman_syntax::DIAGNOSTIC_CODES
            .iter()
            .chain(DIAGNOSTIC_CODES)
        {
            assert!(all.contains(code), "{code}");
        }
        let mut sorted = all.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(all, sorted);
    }
}
