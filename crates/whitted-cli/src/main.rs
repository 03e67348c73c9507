//! The `whitted` binary: all of it lives in the library (`lib.rs`), which the Python console
//! script calls too.

use std::process::ExitCode;

fn main() -> ExitCode {
    ExitCode::from(whitted_cli::run(std::env::args_os()))
}
