//! The command line's own diagnostic codes: the E09xx range of DESIGN.md, and
//! E0820–E0823, which `pfman run` used when it lived with the simulator (codes are
//! stable, so they kept their numbers when they moved here).
//!
//! Each one is documented, with an example that triggers it, in
//! `docs/diagnostics.md`. Every error with one of these codes means the command
//! could not do its job: exit status 2 (see [`could_not_run`]).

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
/// `pfman emit --shader NAME`: the file defines no function of that name.
/// Exit status 2.
pub const NO_SUCH_FUNCTION: &str = "E0907";
/// A source file larger than [`crate::files::MAX_SOURCE_BYTES`]. Exit status 2.
pub const TOO_LARGE: &str = "E0908";

/// `pfman run`: the stream file cannot be read. Exit status 2.
pub const READ: &str = "E0820";
/// An unknown `--preset` or a bad `--set KEY=VALUE` override. Exit status 2.
pub const PRESET: &str = "E0821";
/// A bad option value: `--region`, `--debug-pixel`, `--bit-depth`. Exit status 2.
pub const ARG: &str = "E0822";
/// `-o`: no `color` channel to write, or the image cannot be written; `pfman fmt`:
/// a formatted file cannot be written back. Exit status 2.
pub const OUTPUT: &str = "E0823";

/// Every code this crate can emit.
pub const DIAGNOSTIC_CODES: &[&str] = &[
    READ,
    PRESET,
    ARG,
    OUTPUT,
    USAGE,
    NOT_FOUND,
    UNREADABLE,
    NOT_UTF8,
    EMPTY_FOLDER,
    WRONG_KIND,
    NO_SUCH_FUNCTION,
    TOO_LARGE,
];

/// Whether an error with `code` means the command could not run (exit status 2)
/// rather than that its input has errors (exit status 1): every code of
/// [`DIAGNOSTIC_CODES`], and a scene file that cannot be read (`E0700`, which
/// `pfman-scene` reports).
pub fn could_not_run(code: &str) -> bool {
    DIAGNOSTIC_CODES.contains(&code) || code == pfman_scene::codes::CANNOT_READ
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_distinct_and_in_the_command_line_range() {
        let mut seen = std::collections::BTreeSet::new();
        for code in DIAGNOSTIC_CODES {
            assert!(seen.insert(*code), "{code} listed twice");
            assert_eq!(code.len(), 5, "{code}");
            // E0820–E0823 are the documented exception to the ranges
            let moved = ["E0820", "E0821", "E0822", "E0823"].contains(code);
            assert!(code.starts_with("E09") || moved, "{code} is outside E09xx");
            assert!(code[1..].chars().all(|c| c.is_ascii_digit()), "{code}");
        }
    }

    #[test]
    fn only_the_command_lines_codes_and_an_unreadable_scene_mean_could_not_run() {
        assert!(could_not_run(PRESET) && could_not_run(NOT_FOUND));
        assert!(could_not_run("E0700"));
        assert!(!could_not_run("E0001") && !could_not_run("E0809"));
        assert!(!could_not_run("E0730"));
    }
}
