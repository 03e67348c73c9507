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
        whitted render scenes/whitted_1980.toml --size 1920x1080 --fresnel exact --aov depth,normal,rays -o out.exr\n  \
        whitted render scene4_04_reflective_sphere.txt --size 400x400 -o sphere.png   (a 6.837 course scene)\n\n\
        The MIT 6.837 course's own command line is `whitted 6837 -input ... -size W H -output ...` (see `whitted 6837 --help`).")]
    Render(RenderArgs),
    /// Print what a scene contains: objects, triangles, lights, materials, bounds.
    #[command(after_help = "Example:\n  whitted info scenes/whitted_1980.toml")]
    Info(InfoArgs),
}

/// `whitted render`.
#[derive(Debug, Args)]
pub(crate) struct RenderArgs {
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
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
    /// Extra outputs, written beside OUT as OUT-STEM.<aov>.<ext>: depth, normal, albedo, rays.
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

/// `whitted info`.
#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
    pub(crate) scene: PathBuf,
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
