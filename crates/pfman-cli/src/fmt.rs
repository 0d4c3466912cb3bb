//! `pfman fmt [--check] PATH…`: formats shaders (`.pf` files, or folders searched
//! recursively) in place, in the one layout of `docs/formatting.md`
//! (`pfman_syntax::format`).
//!
//! A file with syntax errors is left as it is and its errors are reported (the
//! diagnostics `pfman check` gives for them). With `--check` nothing is written:
//! the files that formatting would change are listed on stdout, one path a line.
//! Exit status (the README's "Exit codes"): 0 when every file is formatted (or was
//! just formatted), 1 when a file has syntax errors or, with `--check`, would
//! change, 2 when the command could not do its job (bad usage, a missing,
//! unreadable or non-UTF-8 file, a folder with no `.pf` files, a file that cannot
//! be written back, E0823).

use std::fs;
use std::path::PathBuf;
use std::process::ExitCode;

use pfman_cli::codes;
use pfman_cli::files::{self, Kind};
use pfman_cli::report::{self, ColorChoice, MessageFormat, Reporter, exit, plural};
use pfman_diag::{Diagnostic, Files};

/// The files `pfman fmt` reads.
const FORMATTED: Kind = Kind {
    extension: "pf",
    command: "pfman fmt",
    what: "pfman shaders",
};

#[derive(clap::Args)]
pub struct FmtArgs {
    /// `.pf` shaders, or folders of them (searched recursively).
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
    /// Write nothing: list the files formatting would change, and exit 1 if any.
    #[arg(long)]
    pub check: bool,
    /// How to print diagnostics: `human` (on stderr) or `json` (one object per line
    /// on stdout).
    #[arg(long, value_enum, default_value_t, value_name = "FORMAT")]
    pub message_format: MessageFormat,
    /// When to color human output.
    #[arg(long, value_enum, default_value_t, value_name = "WHEN")]
    pub color: ColorChoice,
}

pub fn main(args: FmtArgs) -> ExitCode {
    let mut reporter = Reporter::new(args.message_format, args.color);
    let collected = files::collect(&args.paths, FORMATTED);
    let mut store = Files::new();
    for d in &collected.diagnostics {
        reporter.emit(&store, d);
    }
    let mut unformatted = Vec::new();
    let mut changed = 0;
    let mut broken = 0;
    for path in &collected.files {
        let id = match files::read_source(&mut store, path) {
            Ok(id) => id,
            Err(d) => {
                reporter.emit(&store, &d);
                continue;
            }
        };
        let text = store.text(id).unwrap_or_default().to_string();
        let formatted = match pfman_syntax::format::format(&text) {
            Ok(formatted) => formatted,
            Err(errors) => {
                for e in &errors {
                    reporter.emit(&store, &pfman_ide::format::syntax_diagnostic(e, id));
                }
                broken += 1;
                continue;
            }
        };
        if formatted == text {
            continue;
        }
        let name = files::display_name(path);
        if args.check {
            report::to_stdout(&format!("{name}\n"));
            unformatted.push(name);
        } else if let Err(e) = fs::write(path, &formatted) {
            let d = Diagnostic::error(codes::OUTPUT, format!("cannot write `{name}`: {e}"))
                .with_help("check that the file is writable; it was left as it was");
            reporter.emit(&store, &d);
        } else {
            changed += 1;
        }
    }
    let read = collected.files.len();
    let mut status = reporter.exit_status();
    if args.message_format == MessageFormat::Human && read > 0 {
        report::to_stderr(&summary(
            args.check,
            read,
            unformatted.len(),
            changed,
            broken,
        ));
    }
    if !unformatted.is_empty() && status == exit::CLEAN {
        status = exit::ERRORS;
    }
    ExitCode::from(status)
}

/// The last line of human output: how many of the `read` files were (or, with
/// `check`, would be) changed, and how many were left alone for syntax errors.
fn summary(check: bool, read: usize, unformatted: usize, changed: usize, broken: usize) -> String {
    let of_read = plural(read, "file");
    let are = |n: usize| if n == 1 { "is" } else { "are" };
    let mut lines = Vec::new();
    if check && unformatted > 0 {
        lines.push(format!(
            "error: {unformatted} of {of_read} {} not formatted; `pfman fmt` without `--check` formats {}",
            are(unformatted),
            if unformatted == 1 { "it" } else { "them" },
        ));
    }
    if broken > 0 {
        lines.push(format!(
            "error: {broken} of {of_read} {} syntax errors and {} left as {} {}; fix the errors above first",
            if broken == 1 { "has" } else { "have" },
            if broken == 1 { "was" } else { "were" },
            if broken == 1 { "it" } else { "they" },
            if broken == 1 { "is" } else { "are" },
        ));
    }
    if lines.is_empty() {
        lines.push(if check {
            format!("{of_read} checked: all formatted")
        } else {
            format!("formatted {changed} of {of_read}; the others were formatted already")
        });
    } else if !check {
        lines.push(format!("formatted {changed} of {of_read}"));
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out
}
