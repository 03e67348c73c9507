//! The `whitted` command line as a library: [`run`] takes the arguments and returns the exit code.
//!
//! The binary (`main.rs`) is a one-line call of [`run`]; the Python package's console script calls
//! the same function through the `whitted-py` extension, so both offer exactly the same
//! subcommands and flags. [`run_with`] lets the Python front end replace the render step (to
//! render on a Dask cluster) while everything else, from flag parsing to file writing, stays here.
//!
//! Exit codes: 0 success; 2 a bad scene or bad arguments (nothing written); 1 any other failure,
//! such as an output file that cannot be written.

/// `println!` for the reports on standard output, as a `Result<(), Failure>`: see [`print_out`].
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::print_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

// The MIT 6.837 course's command line and image files.
mod course;
mod tga;

mod args;
mod compare_aa;
mod diff;
pub mod image_io;
mod info;
mod memory;
mod merge;
mod output;
pub mod partial;
mod render;
mod sheet;
mod sweep;
mod tree;
mod view;

/// The ray tree of pixel (`x`, `y`) of `scene` under `cfg`, as the JSON of `whitted tree --json`
/// (schema `whitted-ray-tree`, docs/ray-tree.md): one tree per camera sample. `material_names` name
/// the materials; `scene_name` is recorded as the scene. The Python package's `trace_pixel`
/// parses this into plain Python objects.
pub fn tree_json(
    scene: &whitted_core::Scene,
    cfg: &RenderConfig,
    material_names: &[String],
    scene_name: &str,
    x: u32,
    y: u32,
) -> Result<String, String> {
    let loaded = tree::Loaded {
        scene: scene.clone(),
        cfg: cfg.clone(),
        material_names: material_names.to_vec(),
    };
    let trees = tree::trees_of(&loaded, (x, y)).map_err(|f| match f {
        Failure::Input(m) | Failure::Other(m) => m,
    })?;
    Ok(tree::json(cfg, material_names, &trees, scene_name))
}

/// The render flags other front ends share, parsed and applied exactly as `whitted render` does.
pub mod flags {
    pub use crate::args::{parse_adaptive, parse_filter};
    pub use crate::memory::{check as check_memory, check_bytes as check_memory_bytes};
    pub use crate::render::apply_sampler;
}

use clap::Parser;
use std::ffi::OsString;
use std::path::Path;
use whitted_core::{Image, RayStats, RenderConfig};

/// A failure and the exit code it deserves.
pub(crate) enum Failure {
    /// The input was wrong: the scene file or the arguments (exit code 2).
    Input(String),
    /// Something else went wrong, e.g. the output could not be written (exit code 1).
    Other(String),
}

/// Renders in place of [`whitted_core::render()`]: given the scene file, the validated
/// configuration and a [`Progress`] to report to, returns the image and the rays traced, or a
/// message.
pub type RenderHook<'a> =
    &'a dyn Fn(&Path, &RenderConfig, Progress) -> Result<(Image, RayStats), String>;

/// How a [`RenderHook`] reports its progress: `progress(done, total)`, in any unit (the
/// `--dask` path counts tiles); it moves the progress bar `whitted render` shows on a terminal.
/// Shared and thread-safe, so that a hook can hand it to another thread or to Python.
pub type Progress = std::sync::Arc<dyn Fn(u64, u64) + Send + Sync>;

/// Runs the command line `argv` (program name first) and returns the process exit code.
pub fn run<I, T>(argv: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    run_with(argv, None)
}

/// Like [`run`], with `render_hook` (if any) doing the rendering of `whitted render`.
pub fn run_with<I, T>(argv: I, render_hook: Option<RenderHook<'_>>) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let argv: Vec<OsString> = argv.into_iter().map(Into::into).collect();
    // The course's single-dash flags (`-input F`) are beyond clap, so `6837` has its own parser.
    if argv.get(1).is_some_and(|a| a == "6837") {
        let rest: Result<Vec<String>, _> = argv[2..]
            .iter()
            .cloned()
            .map(OsString::into_string)
            .collect();
        let result = match rest {
            Ok(rest) => course::run(&rest),
            Err(a) => Err(Failure::Input(format!("argument {a:?} is not valid UTF-8"))),
        };
        return exit_code(result);
    }
    let cli = match args::Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version requests are "errors" that print to stdout and exit with 0.
            let _ = e.print();
            return e.exit_code().clamp(0, 255) as u8;
        }
    };
    let result = match cli.command {
        args::Command::Render(a) => render::run(&a, render_hook),
        args::Command::Info(a) => info::run(&a),
        args::Command::Diff(a) => diff::run(&a),
        args::Command::Merge(a) => merge::run(&a),
        args::Command::CompareAa(a) => compare_aa::run(&a),
        args::Command::Tree(a) => tree::run(&a),
        args::Command::Sweep(a) => sweep::run(&a),
        args::Command::View(a) => view::run(&a),
    };
    exit_code(result)
}

/// Writes `text` to standard output (through [`outln!`]). A reader that has gone away, as in
/// `whitted info s.toml | head -3`, is not a failure: the rest of the report is dropped, and the
/// command still does the rest of its work (a heat map, a `--fail-above` check) and exits as it
/// would have. (`println!` panicked there.) Any other failure to write, such as a full disk
/// under a redirection, is one.
pub(crate) fn print_out(text: std::fmt::Arguments<'_>) -> Result<(), Failure> {
    use std::io::Write;
    match std::io::stdout().lock().write_fmt(text) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Failure::Other(format!(
            "cannot write to standard output: {e}"
        ))),
        _ => Ok(()),
    }
}

/// Prints the failure, if any, and returns the exit code it deserves.
fn exit_code(result: Result<(), Failure>) -> u8 {
    match result {
        Ok(()) => 0,
        Err(Failure::Input(msg)) => {
            eprintln!("error: {msg}");
            2
        }
        Err(Failure::Other(msg)) => {
            eprintln!("error: {msg}");
            1
        }
    }
}
