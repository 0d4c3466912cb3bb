//! The command line's own diagnostic codes (the E09xx range of DESIGN.md).
//!
//! Each one is documented, with an example that triggers it, in
//! `docs/diagnostics.md`.

/// The command line could not be parsed (unknown option, missing argument, bad
/// value). Exit status 2.
pub const USAGE: &str = "E0901";
/// A path given on the command line does not exist. Exit status 2.
pub const NOT_FOUND: &str = "E0902";
/// A file or folder exists but cannot be read (permissions, a symbolic-link loop,
/// an I/O error). Exit status 2.
pub const UNREADABLE: &str = "E0903";
/// A source file is not valid UTF-8. Exit status 2.
pub const NOT_UTF8: &str = "E0904";
/// A folder given on the command line holds no file of the kind the command reads
/// (for `pfman check`, no `.pf` file). Exit status 2.
pub const EMPTY_FOLDER: &str = "E0905";
/// A file given on the command line is not of the kind the command reads (for
/// `pfman check`, its name does not end in `.pf`). Exit status 2.
pub const WRONG_KIND: &str = "E0906";

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    USAGE,
    NOT_FOUND,
    UNREADABLE,
    NOT_UTF8,
    EMPTY_FOLDER,
    WRONG_KIND,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_distinct_and_in_the_command_line_range() {
        let mut seen = std::collections::BTreeSet::new();
        for code in DIAGNOSTIC_CODES {
            assert!(seen.insert(*code), "{code} listed twice");
            assert_eq!(code.len(), 5, "{code}");
            assert!(code.starts_with("E09"), "{code} is outside E09xx");
            assert!(code[1..].chars().all(|c| c.is_ascii_digit()), "{code}");
        }
    }
}
