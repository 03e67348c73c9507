//! The `whitted` command line: parse the arguments, run the subcommand, map the outcome to an exit
//! code. Exit codes: 0 success; 2 a bad scene or bad arguments (nothing written); 1 any other
//! failure, such as an output file that cannot be written.

// The MIT 6.837 course's command line and image files.
mod course;
mod tga;

mod args;
mod compare_aa;
mod diff;
mod info;
mod output;
mod render;
mod sheet;
mod sweep;
mod tree;
mod view;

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
    // The course's single-dash flags (`-input F`) are beyond clap, so `6837` has its own parser.
    if std::env::args().nth(1).as_deref() == Some("6837") {
        let argv: Vec<String> = std::env::args().skip(2).collect();
        return exit_code(course::run(&argv));
    }
    let cli = args::Cli::parse();
    let result = match cli.command {
        args::Command::Render(a) => render::run(&a),
        args::Command::Info(a) => info::run(&a),
        args::Command::Diff(a) => diff::run(&a),
        args::Command::CompareAa(a) => compare_aa::run(&a),
        args::Command::Tree(a) => tree::run(&a),
        args::Command::Sweep(a) => sweep::run(&a),
        args::Command::View(a) => view::run(&a),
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

// TODO(#3): `main` maps its result the same way; share this once the branches have merged.
fn exit_code(result: Result<(), Failure>) -> ExitCode {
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
