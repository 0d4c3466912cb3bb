//! Printing diagnostics the way the user asked, counting them, and the exit status.
//!
//! Human output (codespan-reporting's rendering) goes to stderr, like a compiler's;
//! `--message-format json` prints one JSON object per line per diagnostic on stdout,
//! and nothing else there. Human output shows at most `--max-diagnostics`
//! diagnostics per file (100 unless told; 0 shows all) and then says how many it
//! left out; JSON output is complete.
//!
//! This module is the only writer to stdout and stderr of every subcommand
//! ([`Reporter`], [`fail`], [`to_stdout`], [`to_stderr`]): a write that fails (a
//! reader that went away, `pfman run x.pfs | head`) is ignored here, in one place,
//! and never becomes a panic as `print!` would.

use std::io::{self, IsTerminal, Write};

use pfman_diag::{Diagnostic, FileId, Files, Severity};

use crate::codes;

/// `--message-format`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum MessageFormat {
    /// Rendered for people, with the source line and a caret (on stderr).
    #[default]
    Human,
    /// One JSON object per line per diagnostic (on stdout).
    Json,
}

/// `--color`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorChoice {
    /// Colors when stderr is a terminal and `NO_COLOR` is not set.
    #[default]
    Auto,
    Always,
    Never,
}

impl ColorChoice {
    /// Whether human output written to stderr gets ANSI colors.
    pub fn resolve(self) -> bool {
        match self {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => {
                io::stderr().is_terminal()
                    && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
            }
        }
    }
}

/// The process exit statuses of every `pfman` command (the README's "Exit codes").
pub mod exit {
    /// Nothing wrong (warnings allowed).
    pub const CLEAN: u8 = 0;
    /// The inputs have errors.
    pub const ERRORS: u8 = 1;
    /// The command could not do its job: bad usage, an unknown preset, a bad option
    /// value, a missing or unreadable file, an output that cannot be written (an
    /// error whose code [`crate::codes::could_not_run`] names).
    pub const FAILURE: u8 = 2;
}

/// The exit status for a run that reported `diags`: [`exit::FAILURE`] if one of
/// them is an error meaning the command could not run, else [`exit::ERRORS`] if
/// one is an error, else [`exit::CLEAN`].
pub fn exit_status_of(diags: &[Diagnostic]) -> u8 {
    let errors = diags.iter().filter(|d| d.is_error());
    let mut status = exit::CLEAN;
    for d in errors {
        if codes::could_not_run(&d.code) {
            return exit::FAILURE;
        }
        status = exit::ERRORS;
    }
    status
}

/// How many diagnostics per file human output prints unless `--max-diagnostics`
/// says otherwise.
pub const DEFAULT_MAX_DIAGNOSTICS: usize = 100;

/// `--max-diagnostics N`, on every subcommand that prints diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::Args)]
pub struct MaxDiagnostics {
    /// Print at most N diagnostics per file for people, then how many more there
    /// are (0: print them all). JSON output always has every diagnostic.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_DIAGNOSTICS)]
    pub max_diagnostics: usize,
}

impl Default for MaxDiagnostics {
    fn default() -> Self {
        MaxDiagnostics {
            max_diagnostics: DEFAULT_MAX_DIAGNOSTICS,
        }
    }
}

/// Prints `diags` for people on stderr (without colors, at most `max` per file)
/// and returns the exit status they call for ([`exit_status_of`]): how `pfman
/// run`, `emit` and `simulate` end when they cannot finish.
pub fn fail(files: &Files, diags: &[Diagnostic], max: MaxDiagnostics) -> std::process::ExitCode {
    let mut reporter =
        Reporter::new(MessageFormat::Human, ColorChoice::Never).with_max(max.max_diagnostics);
    for d in diags {
        reporter.emit(files, d);
    }
    reporter.finish();
    std::process::ExitCode::from(exit_status_of(diags))
}

/// Writes `text` to stdout. A reader that went away (`pfman run x.pfs | head`)
/// is not an error worth reporting, and must not panic as `print!` would.
pub fn to_stdout(text: &str) {
    let mut out = io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

/// Writes `text` to stderr, ignoring a closed pipe like [`to_stdout`].
pub fn to_stderr(text: &str) {
    let mut err = io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// Prints diagnostics and keeps count.
pub struct Reporter {
    format: MessageFormat,
    color: bool,
    errors: usize,
    warnings: usize,
    failed: bool,
    /// Human output: at most this many diagnostics per file (0: no limit).
    max: usize,
    /// The file of the diagnostics being printed (`Some(None)`: those about no
    /// file), how many of them were shown and how many left out.
    group: Option<Option<FileId>>,
    shown: usize,
    hidden: usize,
    /// The name of that file, for the count of those left out.
    group_name: String,
    /// Where JSON lines go (stdout).
    out: Box<dyn Write>,
    /// Where human output and the summary go (stderr).
    err: Box<dyn Write>,
}

impl Reporter {
    /// A reporter that prints to this process's stdout and stderr.
    pub fn new(format: MessageFormat, color: ColorChoice) -> Reporter {
        let color = format == MessageFormat::Human && color.resolve();
        Reporter::with_writers(
            format,
            color,
            Box::new(io::stdout()),
            Box::new(io::stderr()),
        )
    }

    /// A reporter that prints JSON lines to `out` and human output to `err`.
    pub fn with_writers(
        format: MessageFormat,
        color: bool,
        out: Box<dyn Write>,
        err: Box<dyn Write>,
    ) -> Reporter {
        Reporter {
            format,
            color: format == MessageFormat::Human && color,
            errors: 0,
            warnings: 0,
            failed: false,
            max: 0,
            group: None,
            shown: 0,
            hidden: 0,
            group_name: String::new(),
            out,
            err,
        }
    }

    /// The same reporter, printing at most `max` diagnostics per file for people
    /// (0: all of them).
    pub fn with_max(mut self, max: usize) -> Reporter {
        self.max = max;
        self
    }

    /// One diagnostic exactly as [`Reporter::emit`] prints it.
    pub fn render(&self, files: &Files, d: &Diagnostic) -> String {
        match self.format {
            MessageFormat::Human => pfman_diag::render_human(files, d, self.color),
            MessageFormat::Json => format!("{}\n", pfman_diag::to_json(files, d)),
        }
    }

    /// Prints one diagnostic and counts it.
    pub fn emit(&mut self, files: &Files, d: &Diagnostic) {
        match d.severity {
            Severity::Error => self.errors += 1,
            Severity::Warning => self.warnings += 1,
            Severity::Note => {}
        }
        if d.is_error() && codes::could_not_run(&d.code) {
            self.failed = true;
        }
        if self.format == MessageFormat::Human && self.max > 0 {
            let file = d.primary.as_ref().map(|s| s.file);
            if self.group != Some(file) {
                self.finish();
                self.group = Some(file);
                self.group_name = match file {
                    Some(f) => format!("`{}`", files.name(f).unwrap_or("?")),
                    None => "no file".to_string(),
                };
                self.shown = 0;
            }
            if self.shown >= self.max {
                self.hidden += 1;
                return;
            }
            self.shown += 1;
        }
        let text = self.render(files, d);
        let sink = match self.format {
            MessageFormat::Human => &mut self.err,
            MessageFormat::Json => &mut self.out,
        };
        let _ = sink.write_all(text.as_bytes()).and_then(|()| sink.flush());
    }

    /// Says how many diagnostics of the last file human output left out, if any
    /// (called by [`Reporter::print_summary`]).
    pub fn finish(&mut self) {
        if self.hidden == 0 {
            return;
        }
        let line = format!(
            "note: {} about {} not shown (the first {} are above); --max-diagnostics N shows N per file, 0 shows all\n\n",
            plural(self.hidden, "more diagnostic"),
            self.group_name,
            self.max
        );
        self.hidden = 0;
        let _ = self
            .err
            .write_all(line.as_bytes())
            .and_then(|()| self.err.flush());
    }

    pub fn errors(&self) -> usize {
        self.errors
    }

    pub fn warnings(&self) -> usize {
        self.warnings
    }

    /// The summary line for human output, after `checked` files were checked:
    /// `error: found 2 errors and 1 warning; 8 files checked`, or
    /// `checked 8 files: no problems found`. `None` for JSON output, whose stdout
    /// holds diagnostics only.
    pub fn summary(&self, checked: usize) -> Option<String> {
        if self.format == MessageFormat::Json {
            return None;
        }
        let files = plural(checked, "file");
        Some(match (self.errors, self.warnings) {
            (0, 0) => format!("checked {files}: no problems found"),
            (0, w) => format!("warning: found {}; {files} checked", plural(w, "warning")),
            (e, 0) => format!("error: found {}; {files} checked", plural(e, "error")),
            (e, w) => format!(
                "error: found {} and {}; {files} checked",
                plural(e, "error"),
                plural(w, "warning")
            ),
        })
    }

    /// Prints [`Reporter::summary`] to stderr (human output only).
    pub fn print_summary(&mut self, checked: usize) {
        self.finish();
        if let Some(line) = self.summary(checked) {
            let _ = writeln!(self.err, "{line}").and_then(|()| self.err.flush());
        }
    }

    /// 2 if the command could not do its job (a command-line code was reported as an
    /// error), else 1 if any error was reported, else 0.
    pub fn exit_status(&self) -> u8 {
        if self.failed {
            exit::FAILURE
        } else if self.errors > 0 {
            exit::ERRORS
        } else {
            exit::CLEAN
        }
    }
}

/// `1 file`, `2 files`.
pub fn plural(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pfman_diag::Span;

    fn setup() -> (Files, Diagnostic) {
        let mut files = Files::new();
        let id = files.add("a.pf", "float x = 1\n");
        let d = Diagnostic::error("E0001", "expected ';'")
            .at_with(Span::new(id, 11..11), "here")
            .with_help("add ';'");
        (files, d)
    }

    /// A writer whose bytes the test can read afterwards.
    #[derive(Clone, Default)]
    struct Shared(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            self.0.borrow_mut().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl Shared {
        fn text(&self) -> String {
            String::from_utf8(self.0.borrow().clone()).unwrap()
        }
    }

    fn reporter(format: MessageFormat) -> (Reporter, Shared, Shared) {
        let (out, err) = (Shared::default(), Shared::default());
        let r = Reporter::with_writers(format, false, Box::new(out.clone()), Box::new(err.clone()));
        (r, out, err)
    }

    #[test]
    fn json_goes_to_stdout_and_human_output_to_stderr() {
        let (files, d) = setup();
        let (mut r, out, err) = reporter(MessageFormat::Json);
        r.emit(&files, &d);
        r.print_summary(1);
        assert_eq!(err.text(), "");
        assert_eq!(out.text(), r.render(&files, &d));
        let (mut r, out, err) = reporter(MessageFormat::Human);
        r.emit(&files, &d);
        r.print_summary(1);
        assert_eq!(out.text(), "");
        let shown = err.text();
        assert!(shown.starts_with("error[E0001]"), "{shown}");
        assert!(
            shown.ends_with("\nerror: found 1 error; 1 file checked\n"),
            "{shown}"
        );
    }

    #[test]
    fn exit_status_follows_what_was_reported() {
        let (files, d) = setup();
        let (mut r, _, _) = reporter(MessageFormat::Json);
        assert_eq!(r.exit_status(), 0);
        r.emit(&files, &Diagnostic::warning("W0001", "meh"));
        assert_eq!(r.exit_status(), 0);
        r.emit(&files, &d);
        assert_eq!(r.exit_status(), 1);
        r.emit(&files, &Diagnostic::error(codes::NOT_FOUND, "no such file"));
        assert_eq!(r.exit_status(), 2);
        assert_eq!((r.errors(), r.warnings()), (2, 1));
    }

    #[test]
    fn exit_status_of_a_list_follows_the_same_rule() {
        let (_, d) = setup();
        let warn = Diagnostic::warning("W0001", "meh");
        assert_eq!(exit_status_of(&[]), 0);
        assert_eq!(exit_status_of(std::slice::from_ref(&warn)), 0);
        assert_eq!(exit_status_of(&[warn.clone(), d.clone()]), 1);
        let preset = Diagnostic::error(codes::PRESET, "unknown preset");
        assert_eq!(exit_status_of(&[d.clone(), preset]), 2);
        // a could-not-run code as a warning is no failure
        let soft = Diagnostic::warning(codes::OUTPUT, "odd");
        assert_eq!(exit_status_of(&[soft]), 0);
        let scene = Diagnostic::error("E0700", "cannot read the scene file");
        assert_eq!(exit_status_of(&[scene]), 2);
    }

    #[test]
    fn summaries_count_and_pluralize() {
        let (files, d) = setup();
        let mut r = Reporter::new(MessageFormat::Human, ColorChoice::Never);
        assert_eq!(
            r.summary(1).as_deref(),
            Some("checked 1 file: no problems found")
        );
        r.errors = 2;
        r.warnings = 1;
        assert_eq!(
            r.summary(8).as_deref(),
            Some("error: found 2 errors and 1 warning; 8 files checked")
        );
        r.errors = 0;
        assert_eq!(
            r.summary(0).as_deref(),
            Some("warning: found 1 warning; 0 files checked")
        );
        let text = r.render(&files, &d);
        assert!(text.starts_with("error[E0001]: expected ';'"), "{text}");
        assert!(!text.contains('\u{1b}'));
        let json = Reporter::with_writers(
            MessageFormat::Json,
            true,
            Box::new(io::sink()),
            Box::new(io::sink()),
        );
        assert_eq!(json.summary(3), None);
        let line = json.render(&files, &d);
        assert!(
            line.ends_with("}\n") && line.matches('\n').count() == 1,
            "{line}"
        );
        assert!(!line.contains('\u{1b}'));
    }

    #[test]
    fn color_choice_is_honoured() {
        let (files, d) = setup();
        let r = Reporter::with_writers(
            MessageFormat::Human,
            ColorChoice::Always.resolve(),
            Box::new(io::sink()),
            Box::new(io::sink()),
        );
        assert!(r.render(&files, &d).contains('\u{1b}'));
        assert!(!ColorChoice::Never.resolve());
    }
}
