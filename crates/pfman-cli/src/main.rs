//! `pfman`: the command line of the pfman toolkit.
//!
//! Each subcommand lives in its own module, which owns its arguments and its
//! behaviour; this file only parses the command line and dispatches. A command line
//! that does not parse is diagnostic E0901 (exit status 2), printed like every
//! other diagnostic; `--help` and `--version` print to stdout and exit 0.

use std::ffi::OsString;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use pfman_cli::codes;
use pfman_cli::report::{ColorChoice, MessageFormat, Reporter};
use pfman_diag::{Diagnostic, Files};

mod check;
mod emit;
mod fmt;
mod run;
mod simulate;
mod tradeoff;

#[derive(Parser)]
#[command(
    name = "pfman",
    version,
    about = "The PixelFlow shading language toolkit"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check shaders (.pf) and scenes (.rib), as files or folders of them, and
    /// report their errors.
    Check(check::CheckArgs),
    /// Format shaders (.pf), as files or folders of them, in place; `--check`
    /// only lists the files that would change.
    Fmt(fmt::FmtArgs),
    /// Run an instruction stream (.pfs) on the simulated PixelFlow array.
    Run(run::RunArgs),
    /// Compile a shading function and print its instruction stream.
    Emit(emit::EmitArgs),
    /// Render a scene (.rib) on the simulated PixelFlow array to a PNG.
    Simulate(simulate::SimulateArgs),
    /// What accuracy costs in time: render a scene once per precision variant
    /// and against the f64 reference; tables, plots and error heat maps.
    Tradeoff(tradeoff::TradeoffArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    match cli.command {
        Command::Check(args) => check::main(args),
        Command::Fmt(args) => fmt::main(args),
        Command::Run(args) => run::main(args),
        Command::Emit(args) => emit::main(args),
        Command::Simulate(args) => simulate::main(args),
        Command::Tradeoff(args) => tradeoff::main(args),
    }
}

/// Prints a clap error: help and version requests as clap prints them (exit 0),
/// anything else as diagnostic E0901 (exit 2).
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    let args: Vec<OsString> = std::env::args_os().skip(1).collect();
    let (format, color) = output_options(&args);
    let mut reporter = Reporter::new(format, color);
    reporter.emit(&Files::new(), &usage_diagnostic(&e));
    ExitCode::from(reporter.exit_status())
}

/// Turns clap's rendered message (a first `error: …` line, then paragraphs of tips,
/// usage and a pointer to `--help`) into an E0901 diagnostic.
fn usage_diagnostic(e: &clap::Error) -> Diagnostic {
    let rendered = e.render().to_string();
    let mut paragraphs = rendered
        .split("\n\n")
        .map(str::trim)
        .filter(|p| !p.is_empty());
    if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        // `pfman` alone: clap renders the whole help; keep the list of commands.
        let mut d = Diagnostic::error(codes::USAGE, "no command given");
        if let Some(commands) = paragraphs.find(|p| p.starts_with("Commands:")) {
            d = d.with_note(commands);
        }
        return d.with_help("run `pfman check PATH...` to check shaders; `pfman --help` says more");
    }
    // The first paragraph is the message (`error: ...`, sometimes over several lines).
    let first = paragraphs.next().unwrap_or("invalid command line");
    let first = first.strip_prefix("error:").unwrap_or(first);
    let message: Vec<&str> = first
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let mut d = Diagnostic::error(codes::USAGE, message.join(" "));
    for p in paragraphs {
        if p.starts_with("For more information") {
            d = d.with_help(p.replacen("For more", "for more", 1));
        } else {
            d = d.with_note(p);
        }
    }
    if d.help.is_none() {
        d = d.with_help("run `pfman --help` for the commands and their options");
    }
    d
}

/// `--message-format` and `--color` as written on a command line that clap
/// rejected, so that even a usage error comes out in the form the caller asked for.
fn output_options(args: &[OsString]) -> (MessageFormat, ColorChoice) {
    let mut format = MessageFormat::Human;
    let mut color = ColorChoice::Auto;
    let mut i = 0;
    while let Some(arg) = args.get(i).and_then(|a| a.to_str()) {
        if arg == "--" {
            break;
        }
        let (name, inline) = match arg.split_once('=') {
            Some((n, v)) => (n, Some(v)),
            None => (arg, None),
        };
        if name == "--message-format" || name == "--color" {
            let value = match inline {
                Some(v) => Some(v),
                None => {
                    i += 1;
                    args.get(i).and_then(|a| a.to_str())
                }
            };
            match (name, value) {
                ("--message-format", Some("json")) => format = MessageFormat::Json,
                ("--message-format", Some("human")) => format = MessageFormat::Human,
                ("--color", Some("always")) => color = ColorChoice::Always,
                ("--color", Some("never")) => color = ColorChoice::Never,
                ("--color", Some("auto")) => color = ColorChoice::Auto,
                _ => {}
            }
        }
        i += 1;
    }
    (format, color)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn os(args: &[&str]) -> Vec<OsString> {
        args.iter().map(OsString::from).collect()
    }

    #[test]
    fn output_options_are_found_in_a_rejected_command_line() {
        assert_eq!(
            output_options(&os(&["check", "--bogus", "--message-format", "json"])),
            (MessageFormat::Json, ColorChoice::Auto)
        );
        assert_eq!(
            output_options(&os(&["check", "--color=never", "--message-format=json"])),
            (MessageFormat::Json, ColorChoice::Never)
        );
        assert_eq!(
            output_options(&os(&["check", "--", "--message-format=json"])),
            (MessageFormat::Human, ColorChoice::Auto)
        );
        assert_eq!(
            output_options(&os(&["check", "--message-format"])),
            (MessageFormat::Human, ColorChoice::Auto)
        );
    }

    #[test]
    fn clap_errors_become_e0901_with_notes_and_help() {
        let e = Cli::try_parse_from(["pfman", "check", "--frobnicate", "a.pf"])
            .err()
            .unwrap();
        let d = usage_diagnostic(&e);
        assert_eq!(d.code, "E0901");
        assert!(d.message.contains("--frobnicate"), "{d:?}");
        assert!(!d.message.starts_with("error"), "{d:?}");
        assert!(
            d.notes.iter().any(|n| n.starts_with("Usage: pfman check")),
            "{d:?}"
        );
        assert!(
            d.help.as_deref().is_some_and(|h| h.contains("--help")),
            "{d:?}"
        );

        let e = Cli::try_parse_from(["pfman", "check"]).err().unwrap();
        let d = usage_diagnostic(&e);
        assert!(
            d.message.contains("required") && d.message.contains("<PATH>"),
            "{d:?}"
        );

        let e = Cli::try_parse_from(["pfman"]).err().unwrap();
        let d = usage_diagnostic(&e);
        assert_eq!(d.message, "no command given");
        assert!(d.notes.iter().any(|n| n.contains("check")), "{d:?}");
    }

    #[test]
    fn help_and_version_are_not_errors() {
        for args in [["pfman", "--help"], ["pfman", "--version"]] {
            let e = Cli::try_parse_from(args).err().unwrap();
            assert!(matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
            ));
        }
    }
}
