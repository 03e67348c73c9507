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
    /// Draw an anti-aliasing comparison sheet: one set of samples through every filter, the
    /// samplers at equal ray budgets, adaptive supersampling, zoomed crops and sample patterns.
    #[command(
        after_help = "Example:\n  whitted compare-aa scenes/whitted_1980.toml -o sheet.png --spp 16"
    )]
    CompareAa(CompareAaArgs),
    /// Print or draw the ray tree of one pixel: every ray, hit, shadow ray, Fresnel weight and
    /// contribution.
    #[command(after_help = "Examples:\n  \
        whitted tree scenes/whitted_1980.toml --pixel 400,225\n  \
        whitted tree scenes/whitted_1980.toml --pixel 400,225 --json > tree.json\n  \
        whitted tree scenes/whitted_1980.toml --pixel 400,225 --svg tree.svg\n\n\
        The JSON schema is documented in docs/ray-tree.md.")]
    Tree(crate::tree::TreeArgs),
    /// Draw one contact sheet of the scene at each maximum depth of a range.
    #[command(
        after_help = "Example:\n  whitted sweep scenes/whitted_1980.toml --max-depth 0..3 -o sweep.png"
    )]
    Sweep(crate::sweep::SweepArgs),
    /// Explore ray trees in a web browser: a local page on 127.0.0.1 (click a pixel for its tree).
    #[command(
        after_help = "Example:\n  whitted view scenes/whitted_1980.toml --port 8037   (then open http://127.0.0.1:8037/)"
    )]
    View(crate::view::ViewArgs),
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
    #[arg(long, value_name = "N", value_parser = parse_u32, allow_negative_numbers = true)]
    pub(crate) max_depth: Option<u32>,
    /// Do not trace branches whose weight is below W.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub(crate) min_weight: Option<f32>,
    /// Fresnel weighting imposed on every material.
    #[arg(long, value_enum)]
    pub(crate) fresnel: Option<FresnelArg>,
    /// Shadows through transparent objects: opaque, or tinted by their transparent colour.
    #[arg(long, value_enum)]
    pub(crate) shadows: Option<ShadowsArg>,
    /// Ambient occlusion with N rays per shading point for the ambient term (and the `ao`
    /// integrator); 0 turns off what the scene chose.
    #[arg(long, value_name = "N", value_parser = parse_u32, allow_negative_numbers = true)]
    pub(crate) ao: Option<u32>,
    /// Occluders farther than D do not count for ambient occlusion (default: any distance).
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    pub(crate) ao_distance: Option<f32>,
    /// What computes a camera ray's colour: the Whitted tracer, or ambient occlusion as grey.
    #[arg(long, value_enum)]
    pub(crate) integrator: Option<IntegratorArg>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = parse_usize, allow_negative_numbers = true)]
    pub(crate) threads: Option<usize>,
    /// Tile side in pixels (the image does not depend on it).
    #[arg(long, value_name = "N", value_parser = parse_u32, allow_negative_numbers = true)]
    pub(crate) tile_size: Option<u32>,
    /// Render only part I (from 0) of N of the tiles and write it to OUT, a partial render
    /// (.wtile) that `whitted merge` assembles with the other parts.
    #[arg(long, value_name = "I/N", value_parser = parse_part)]
    pub(crate) tile: Option<(u32, u32)>,
    #[command(flatten)]
    pub(crate) sampling: SamplingArgs,
    /// Also draw where every sample fell (as the 6.837 course's -render_samples), PNG.
    #[arg(long, value_name = "PNG")]
    pub(crate) render_samples: Option<PathBuf>,
    /// Also draw the filter kernel over the pixel grid (as the course's -render_filter), PNG.
    #[arg(long, value_name = "PNG")]
    pub(crate) render_filter: Option<PathBuf>,
    /// Picture pixels per image pixel in --render-samples and --render-filter.
    #[arg(
        long,
        value_name = "Z",
        default_value_t = 20,
        value_parser = parse_u32,
        allow_negative_numbers = true,
    )]
    pub(crate) picture_zoom: u32,
    /// Extra outputs, written beside OUT as `STEM.AOV.EXT` (out.png gives out.depth.png): depth,
    /// normal, albedo, rays, samples, ao (ambient occlusion at the first hit, with --ao N rays
    /// and --ao-distance D, 16 rays at any distance by default).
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

/// Where the camera rays go and how they make pixels: shared by `whitted render` and `whitted
/// tree`, whose trees are those of the samples the render traces.
#[derive(Debug, Args)]
pub(crate) struct SamplingArgs {
    /// Seed of all randomness.
    #[arg(long, value_name = "S", value_parser = parse_u64, allow_negative_numbers = true)]
    pub(crate) seed: Option<u64>,
    /// Samples per pixel (a square number for grid and jittered). Without --sampler, more than one
    /// means jittered.
    #[arg(long, value_name = "N", value_parser = parse_u32, allow_negative_numbers = true)]
    pub(crate) spp: Option<u32>,
    /// Where in each pixel the samples go.
    #[arg(long, value_enum)]
    pub(crate) sampler: Option<SamplerArg>,
    /// Whitted's adaptive supersampling: subdivide where the corners' contrast exceeds THRESHOLD,
    /// at most MAXDEPTH levels (default 2). Replaces --spp/--sampler.
    #[arg(long, value_name = "THRESHOLD[:MAXDEPTH]", value_parser = parse_adaptive)]
    pub(crate) adaptive: Option<whitted_core::Adaptive>,
    /// Reconstruction filter and its radius in pixels (defaults: box 0.5, tent 1, gaussian 1,
    /// mitchell 2, lanczos 2).
    #[arg(long, value_name = "KIND[:RADIUS]", value_parser = parse_filter)]
    pub(crate) filter: Option<whitted_core::Filter>,
}

impl SamplingArgs {
    /// The flags over `cfg` (not validated).
    pub(crate) fn apply(&self, cfg: &mut whitted_core::RenderConfig) {
        if let Some(s) = self.seed {
            cfg.seed = s;
        }
        crate::render::apply_sampler(cfg, self.spp, self.sampler.map(|s| s.kind()));
        if let Some(a) = self.adaptive {
            cfg.adaptive = Some(a);
        }
        if let Some(f) = self.filter {
            cfg.filter = f;
        }
    }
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
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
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
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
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
pub(crate) enum IntegratorArg {
    /// Recursive ray tracing with Phong shading, reflection and refraction.
    Whitted,
    /// Ambient occlusion of the first hit.
    Ao,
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
    /// Camera samples spent per pixel (a heat map in PNG; shows adaptive sampling at work).
    Samples,
    /// Ambient occlusion at the first hit, averaged over the pixel (grey in PNG).
    Ao,
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub(crate) enum SamplerArg {
    /// One ray through the pixel centre.
    Center,
    /// Regular n×n grid.
    Grid,
    /// Uniform random.
    Random,
    /// One random sample per stratum of an n×n grid.
    Jittered,
    /// Scrambled Halton sequence.
    Halton,
    /// Owen-scrambled Sobol sequence.
    Sobol,
}

impl SamplerArg {
    pub(crate) fn kind(self) -> whitted_core::SamplerKind {
        use whitted_core::SamplerKind as K;
        match self {
            SamplerArg::Center => K::Center,
            SamplerArg::Grid => K::Grid,
            SamplerArg::Random => K::Random,
            SamplerArg::Jittered => K::Jittered,
            SamplerArg::Halton => K::Halton,
            SamplerArg::Sobol => K::Sobol,
        }
    }
}

/// `whitted compare-aa`.
#[derive(Debug, Args)]
pub(crate) struct CompareAaArgs {
    /// The scene file (.toml).
    pub(crate) scene: PathBuf,
    /// The sheet: a PNG.
    #[arg(short, long, value_name = "PNG")]
    pub(crate) output: PathBuf,
    /// Samples per pixel of every panel (a square number, so that the grid can take part).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 16,
        value_parser = parse_u32,
        allow_negative_numbers = true,
    )]
    pub(crate) spp: u32,
    /// Width of each panel in pixels; the height follows the scene's aspect ratio.
    #[arg(
        long,
        value_name = "W",
        default_value_t = 320,
        value_parser = parse_u32,
        allow_negative_numbers = true,
    )]
    pub(crate) panel_width: u32,
    /// The adaptive panel's THRESHOLD[:MAXDEPTH].
    // The text is also the `--help` line, where brackets are plain text, not a doc link.
    #[allow(rustdoc::broken_intra_doc_links)]
    #[arg(long, value_name = "THRESHOLD[:MAXDEPTH]", value_parser = parse_adaptive, default_value = "0.1:2")]
    pub(crate) adaptive: whitted_core::Adaptive,
    /// Samples per pixel of the reference the errors are measured against (0: no reference).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 256,
        value_parser = parse_u32,
        allow_negative_numbers = true,
    )]
    pub(crate) reference_spp: u32,
    /// The zoomed region, in panel pixels: X,Y (its top-left corner); default: the region of
    /// most detail.
    #[arg(long, value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
    pub(crate) crop: Option<(u32, u32)>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N", value_parser = parse_usize, allow_negative_numbers = true)]
    pub(crate) threads: Option<usize>,
    /// Seed of all randomness.
    #[arg(long, value_name = "S", value_parser = parse_u64, allow_negative_numbers = true)]
    pub(crate) seed: Option<u64>,
    /// No summary line.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

/// `--adaptive THRESHOLD[:MAXDEPTH]` (also the Python package's `adaptive="T[:D]"`).
pub fn parse_adaptive(s: &str) -> Result<whitted_core::Adaptive, String> {
    let (t, d) = match s.split_once(':') {
        Some((t, d)) => (t, Some(d)),
        None => (s, None),
    };
    let mut a = whitted_core::Adaptive {
        threshold: t
            .trim()
            .parse()
            .map_err(|_| format!("expected a contrast threshold such as 0.1, found `{t}`"))?,
        ..Default::default()
    };
    if let Some(d) = d {
        a.max_depth = d
            .trim()
            .parse()
            .map_err(|_| format!("expected a whole number of levels after `:`, found `{d}`"))?;
    }
    a.validate()?;
    Ok(a)
}

/// `--filter KIND[:RADIUS]` (also the Python package's `filter="KIND[:RADIUS]"`).
pub fn parse_filter(s: &str) -> Result<whitted_core::Filter, String> {
    let (k, r) = match s.split_once(':') {
        Some((k, r)) => (k, Some(r)),
        None => (s, None),
    };
    let kind = whitted_core::FilterKind::from_name(k.trim()).ok_or_else(|| {
        format!("unknown filter `{k}`; expected box, tent, gaussian, mitchell or lanczos")
    })?;
    let radius = match r {
        Some(r) => r
            .trim()
            .parse()
            .map_err(|_| format!("expected a radius in pixels after `:`, found `{r}`"))?,
        None => kind.default_radius(),
    };
    whitted_core::Filter::new(kind, radius)
}

/// A whole number from a flag, at most `max`, with a sentence for what is wrong: clap's own
/// parser said "invalid digit found in string" for `-1` (which, without
/// `allow_negative_numbers`, it had taken for an unknown flag).
fn parse_whole(s: &str, max: u64) -> Result<u64, String> {
    let t = s.trim();
    let digits = |d: &str| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit());
    match t.parse::<u64>() {
        Ok(v) if v <= max => Ok(v),
        _ if digits(t) => Err(format!("{t} is too large (at most {max})")),
        _ if t.strip_prefix('-').is_some_and(digits) => {
            Err(format!("expected a whole number ≥ 0, found {t}"))
        }
        _ => Err(format!("expected a whole number, found `{t}`")),
    }
}

pub(crate) fn parse_u16(s: &str) -> Result<u16, String> {
    parse_whole(s, u16::MAX.into()).map(|v| v as u16)
}

pub(crate) fn parse_u32(s: &str) -> Result<u32, String> {
    parse_whole(s, u32::MAX.into()).map(|v| v as u32)
}

pub(crate) fn parse_u64(s: &str) -> Result<u64, String> {
    parse_whole(s, u64::MAX)
}

pub(crate) fn parse_usize(s: &str) -> Result<usize, String> {
    parse_whole(s, usize::MAX as u64).map(|v| v as usize)
}

pub(crate) fn parse_point(s: &str) -> Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("expected X,Y such as 40,30, found `{s}`"))?;
    let n = |v: &str| {
        v.trim().parse::<u32>().map_err(|_| {
            if v.trim().starts_with('-') {
                format!("`{s}` is no pixel: columns and rows count from 0 at the top left")
            } else {
                format!("expected a whole number, found `{v}`")
            }
        })
    };
    Ok((n(x)?, n(y)?))
}

pub(crate) fn parse_size(s: &str) -> Result<(u32, u32), String> {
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
