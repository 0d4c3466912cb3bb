//! `pfman`: the command line of the pfman toolkit.
//!
//! Each subcommand lives in its own module, which owns its arguments and its
//! behaviour; this file only dispatches.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod check;
mod run;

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
    /// Check shaders (.pf files or folders of them) and report their errors.
    Check(check::CheckArgs),
    /// Run an instruction stream (.pfs) on the simulated PixelFlow array.
    Run(run::RunArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => check::main(args),
        Command::Run(args) => run::main(args),
    }
}
