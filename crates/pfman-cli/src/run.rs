//! `pfman run`: placeholder until the simulator lands.

use std::{path::PathBuf, process::ExitCode};

#[derive(clap::Args)]
pub struct RunArgs {
    /// The instruction stream to run.
    pub file: PathBuf,
}

pub fn main(_args: RunArgs) -> ExitCode {
    ExitCode::SUCCESS
}
