//! What the user typed: the clap-derive definitions of every subcommand and flag.
//!
//! These are the "low" arguments, exactly as given. `render.rs` turns them into a validated
//! [`whitted_core::RenderConfig`] plus an output plan.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// whitted: a fast, exact and inspectable recursive ray tracer.
#[derive(Debug, Parser)]
#[command(name = "whitted", version, about, long_about = None, propagate_version = true)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Render a scene to an image.
    #[command(after_help = "Examples:\n  \
        whitted render scenes/whitted_1980.toml -o whitted.png\n  \
        whitted render scenes/depth_sweep.toml --max-depth 0 -o depth0.png\n  \
        whitted render scenes/whitted_1980.toml --size 1920x1080 --fresnel exact --aov depth,normal,rays -o out.exr")]
    Render(RenderArgs),
    /// Print what a scene contains: objects, triangles, lights, materials, bounds.
    #[command(after_help = "Example:\n  whitted info scenes/whitted_1980.toml")]
    Info(InfoArgs),
    /// Compare two images (PNG, EXR or PFM): error figures and an optional heat map.
    #[command(after_help = "Example:\n  whitted diff ours.png reference.png --heatmap diff.png")]
    Diff(DiffArgs),
    /// Assemble the partial renders of `whitted render --tile I/N` into the whole image.
    #[command(
        after_help = "Example (a render split in 4, e.g. over a Slurm array job):\n  \
        for i in 0 1 2 3; do whitted render scene.toml --tile $i/4 -o part$i.wtile; done\n  \
        whitted merge part0.wtile part1.wtile part2.wtile part3.wtile -o scene.exr"
    )]
    Merge(MergeArgs),
}

/// `whitted render`.
#[derive(Debug, Args)]
pub(crate) struct RenderArgs {
    /// The scene file (.toml).
    pub(crate) scene: PathBuf,
    /// Output image: .png (8-bit sRGB), .exr (linear) or .pfm (linear). Default: SCENE's name with .png, in the current directory.
    #[arg(short, long, value_name = "OUT")]
    pub(crate) output: Option<PathBuf>,
    /// Image size, overriding the scene's.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
    /// Most reflection/refraction bounces (0: local shading only).
    #[arg(long, value_name = "N")]
    pub(crate) max_depth: Option<u32>,
    /// Do not trace branches whose weight is below W.
    #[arg(long, value_name = "W")]
    pub(crate) min_weight: Option<f32>,
    /// Fresnel weighting imposed on every material.
    #[arg(long, value_enum)]
    pub(crate) fresnel: Option<FresnelArg>,
    /// Shadows through transparent objects: opaque, or tinted by their transparent colour.
    #[arg(long, value_enum)]
    pub(crate) shadows: Option<ShadowsArg>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub(crate) threads: Option<usize>,
    /// Seed of all randomness.
    #[arg(long, value_name = "S")]
    pub(crate) seed: Option<u64>,
    /// Tile side in pixels (the image does not depend on it).
    #[arg(long, value_name = "N")]
    pub(crate) tile_size: Option<u32>,
    /// Render only part I (from 0) of N of the tiles and write it to OUT, a partial render
    /// (.wtile) that `whitted merge` assembles with the other parts.
    #[arg(long, value_name = "I/N", value_parser = parse_part)]
    pub(crate) tile: Option<(u32, u32)>,
    /// Extra outputs, written beside OUT as `STEM.AOV.EXT` (out.png gives out.depth.png): depth, normal, albedo, rays.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LIST")]
    pub(crate) aov: Vec<AovArg>,
    /// Write 16-bit PNGs instead of 8-bit.
    #[arg(long)]
    pub(crate) png16: bool,
    /// Write 32-bit float EXRs instead of half floats.
    #[arg(long)]
    pub(crate) exr_float: bool,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

/// `whitted merge`.
#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// The partial renders (.wtile) written by `whitted render --tile I/N`.
    #[arg(required = true, value_name = "PARTS")]
    pub(crate) parts: Vec<PathBuf>,
    /// Output image: .png, .exr or .pfm (AOVs are written beside it as for `render`), or .wtile
    /// to merge some parts into a larger partial render.
    #[arg(short, long, value_name = "OUT")]
    pub(crate) output: PathBuf,
    /// Write 16-bit PNGs instead of 8-bit.
    #[arg(long)]
    pub(crate) png16: bool,
    /// Write 32-bit float EXRs instead of half floats.
    #[arg(long)]
    pub(crate) exr_float: bool,
    /// No summary line.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

/// `whitted info`.
#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// The scene file (.toml).
    pub(crate) scene: PathBuf,
}

/// `whitted diff`.
#[derive(Debug, Args)]
pub(crate) struct DiffArgs {
    /// First image.
    pub(crate) a: PathBuf,
    /// Second image.
    pub(crate) b: PathBuf,
    /// Write the per-pixel largest channel difference as a heat map PNG.
    #[arg(long, value_name = "PNG")]
    pub(crate) heatmap: Option<PathBuf>,
    /// Exit with code 1 if more than this fraction of pixels differ by more than 8/255.
    #[arg(long, value_name = "FRACTION")]
    pub(crate) fail_above: Option<f64>,
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum FresnelArg {
    /// The lecture's constant reflective/transparent weights.
    None,
    /// Schlick's approximation.
    Schlick,
    /// The dielectric Fresnel equations.
    Exact,
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum ShadowsArg {
    /// Anything blocks light.
    Opaque,
    /// Transparent objects tint the light passing through.
    Tinted,
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum AovArg {
    /// Distance to the first hit.
    Depth,
    /// Shading normal at the first hit.
    Normal,
    /// Diffuse colour at the first hit.
    Albedo,
    /// Rays traced per pixel (a heat map in PNG).
    Rays,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT such as 640x480, found `{s}`"))?;
    let parse = |v: &str, what: &str| -> Result<u32, String> {
        let n: u32 = v.trim().parse().map_err(|_| {
            format!("expected a whole number of pixels for the {what}, found `{v}`")
        })?;
        if n == 0 || n > whitted_core::render::MAX_IMAGE_SIDE {
            return Err(format!(
                "the {what} must be between 1 and {}, found {n}",
                whitted_core::render::MAX_IMAGE_SIDE
            ));
        }
        Ok(n)
    };
    Ok((parse(w, "width")?, parse(h, "height")?))
}

fn parse_part(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected I/N with 0 <= I < N, such as 0/4, found `{s}`");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let i: u32 = i.trim().parse().map_err(|_| bad())?;
    let n: u32 = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}
