//! The `whitted` command line: parse the arguments, run the subcommand, map the outcome to an exit
//! code. Exit codes: 0 success; 2 a bad scene or bad arguments (nothing written); 1 any other
//! failure, such as an output file that cannot be written.

mod args;
mod info;
// The image readers in `output` serve the planned `whitted diff` and have no caller yet.
#[allow(dead_code)]
mod output;
mod render;

use clap::Parser;
use std::process::ExitCode;

/// A failure and the exit code it deserves.
pub(crate) enum Failure {
    /// The input was wrong: the scene file or the arguments (exit code 2).
    Input(String),
    /// Something else went wrong, e.g. the output could not be written (exit code 1).
    Other(String),
}

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    let result = match cli.command {
        args::Command::Render(a) => render::run(&a),
        args::Command::Info(a) => info::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
        Err(Failure::Other(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}
