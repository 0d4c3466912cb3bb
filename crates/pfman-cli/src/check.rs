//! `pfman check`: placeholder until the parser lands.

use std::{path::PathBuf, process::ExitCode};

#[derive(clap::Args)]
pub struct CheckArgs {
    /// Files or folders of `.pf` shaders.
    pub paths: Vec<PathBuf>,
}

pub fn main(_args: CheckArgs) -> ExitCode {
    ExitCode::SUCCESS
}
