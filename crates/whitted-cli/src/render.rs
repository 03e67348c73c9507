//! `whitted render`: load, apply the flags, render with a progress bar, write the files.
//!
//! The output's directory and format are checked before rendering starts, so a typo in `-o` fails
//! in milliseconds rather than after the render; the files themselves are written atomically by
//! `output.rs`.

use crate::args::{AovArg, FresnelArg, IntegratorArg, RenderArgs, ShadowsArg};
use crate::output::{
    self, AovKind, ExrPrecision, GrayImage, ImageFormat, OutputOptions, PngDepth, RgbImage,
};
use crate::partial::{self, PartIndex, Partial};
use crate::{Failure, RenderHook};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use whitted_core::{
    render, AoConfig, Fresnel, IntegratorKind, PixelSampler, RenderConfig, RenderOutput,
    SamplerKind, Scene, ShadowMode,
};

pub(crate) fn run(args: &RenderArgs, hook: Option<RenderHook<'_>>) -> Result<(), Failure> {
    let loaded =
        whitted_scene::load_file(&args.scene).map_err(|e| Failure::Input(e.to_string()))?;
    let cfg = config(loaded.config.clone(), args)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    if let Some((index, count)) = args.tile {
        return render_part(args, &loaded.scene, &cfg, PartIndex { index, count });
    }
    let out = match &args.output {
        Some(p) => p.clone(),
        None => PathBuf::from(args.scene.file_stem().unwrap_or_default()).with_extension("png"),
    };
    check_output(&out)?;
    check_pictures(args, &cfg)?;
    // With a hook (`--dask`) the film stays on the cluster and only the finished image is here.
    match hook {
        None => crate::memory::check(&cfg),
        Some(_) => crate::memory::check_developed(&cfg),
    }
    .map_err(Failure::Other)?;
    let opts = output_options(args.png16, args.exr_float);

    let result = match hook {
        None => {
            let bar = progress_bar(args.quiet, cfg.width as u64 * cfg.height as u64);
            let result = render(&loaded.scene, &cfg, &|done, _| bar.set_position(done));
            bar.finish_and_clear();
            result
        }
        Some(hook) => {
            let start = Instant::now();
            // A length of 1 until the hook reports its own: a bar of length 0 shows 100%.
            let bar = progress_bar(args.quiet, 1);
            let reporter = bar.clone();
            let progress: crate::Progress = std::sync::Arc::new(move |done, total| {
                reporter.set_length(total);
                reporter.set_position(done);
            });
            let rendered = hook(&args.scene, &cfg, progress);
            bar.finish_and_clear();
            let (image, stats) = rendered.map_err(Failure::Other)?;
            RenderOutput {
                image,
                stats,
                elapsed: start.elapsed(),
            }
        }
    };

    write_outputs(&out, &result.image, &opts)?;
    write_pictures(args, &loaded.scene, &cfg)?;
    if !args.quiet {
        let s = result.stats;
        let secs = result.elapsed.as_secs_f64();
        eprintln!(
            "rendered {}x{} in {:.3} s: {:.2} Mrays (camera {}, shadow {}, reflection {}, refraction {}) = {:.1} Mrays/s -> {}",
            cfg.width,
            cfg.height,
            secs,
            s.total() as f64 / 1e6,
            s.camera,
            s.shadow,
            s.reflection,
            s.refraction,
            s.total() as f64 / 1e6 / secs.max(1e-9),
            out.display()
        );
    }
    Ok(())
}

/// `--tile I/N`: renders that part's tiles and writes them as a partial render.
fn render_part(
    args: &RenderArgs,
    scene: &Scene,
    cfg: &RenderConfig,
    part: PartIndex,
) -> Result<(), Failure> {
    let out = args.output.clone().ok_or_else(|| {
        Failure::Input("--tile needs -o OUT.wtile, the partial render to write".into())
    })?;
    if args.render_samples.is_some() || args.render_filter.is_some() {
        // Both pictures show the whole image; a part has no business drawing them.
        return Err(Failure::Input(
            "--render-samples and --render-filter draw the whole image: render them without --tile"
                .into(),
        ));
    }
    if out.extension().and_then(|e| e.to_str()) != Some("wtile") {
        return Err(Failure::Input(format!(
            "--tile writes a partial render, so OUT must end in .wtile; found {}",
            out.display()
        )));
    }
    // The scene text goes into the fingerprint, so that `merge` refuses parts of different scenes.
    let source = std::fs::read_to_string(&args.scene)
        .map_err(|e| Failure::Input(format!("{}: {e}", args.scene.display())))?;
    let rects = partial::part_tiles(cfg, part);
    crate::memory::check_part(cfg, &rects).map_err(Failure::Other)?;
    let area: u64 = rects.iter().map(|r| r.area() as u64).sum();
    let bar = progress_bar(args.quiet, area);
    let start = Instant::now();
    let tiles = partial::render_tiles(scene, cfg, &rects, &|done, _| bar.set_position(done));
    bar.finish_and_clear();
    let mut p = Partial::new(cfg, partial::fingerprint(&source, cfg));
    p.parts.push(part);
    p.tiles = tiles;
    output::write_file_atomic(&out, &p.to_bytes()).map_err(|e| Failure::Other(e.to_string()))?;
    if !args.quiet {
        eprintln!(
            "rendered part {}/{} ({} tiles, {area} pixels) in {:.3} s -> {}",
            part.index,
            part.count,
            rects.len(),
            start.elapsed().as_secs_f64(),
            out.display()
        );
    }
    Ok(())
}

/// The encoding flags as options.
pub(crate) fn output_options(png16: bool, exr_float: bool) -> OutputOptions {
    OutputOptions {
        png_depth: if png16 {
            PngDepth::Sixteen
        } else {
            PngDepth::Eight
        },
        exr_precision: if exr_float {
            ExrPrecision::Float
        } else {
            ExrPrecision::Half
        },
    }
}

/// The scene's settings with the command line's overrides, validated.
fn config(mut cfg: RenderConfig, args: &RenderArgs) -> Result<RenderConfig, Failure> {
    if let Some((w, h)) = args.size {
        cfg.width = w;
        cfg.height = h;
    }
    if let Some(d) = args.max_depth {
        cfg.max_depth = d;
    }
    if let Some(w) = args.min_weight {
        cfg.min_weight = w;
    }
    if let Some(f) = args.fresnel {
        cfg.force_fresnel = Some(match f {
            FresnelArg::None => Fresnel::None,
            FresnelArg::Schlick => Fresnel::Schlick,
            FresnelArg::Exact => Fresnel::Exact,
        });
    }
    if let Some(s) = args.shadows {
        cfg.shadows = match s {
            ShadowsArg::Opaque => ShadowMode::Opaque,
            ShadowsArg::Tinted => ShadowMode::Tinted,
        };
    }
    match args.ao {
        Some(0) => cfg.ao = None,
        Some(n) => {
            cfg.ao = Some(AoConfig {
                samples: n,
                ..cfg.ao.unwrap_or_default()
            })
        }
        None => {}
    }
    if let Some(d) = args.ao_distance {
        let base = cfg.ao.unwrap_or_default();
        cfg.ao = Some(AoConfig {
            max_distance: d,
            ..base
        });
    }
    if let Some(i) = args.integrator {
        cfg.integrator = match i {
            IntegratorArg::Whitted => IntegratorKind::Whitted,
            IntegratorArg::Ao => IntegratorKind::AmbientOcclusion,
        };
    }
    if args.threads.is_some() {
        cfg.threads = args.threads;
    }
    if let Some(t) = args.tile_size {
        cfg.tile_size = t;
    }
    args.sampling.apply(&mut cfg);
    for aov in &args.aov {
        match aov {
            AovArg::Depth => cfg.aovs.depth = true,
            AovArg::Normal => cfg.aovs.normal = true,
            AovArg::Albedo => cfg.aovs.albedo = true,
            AovArg::Rays => cfg.aovs.rays = true,
            AovArg::Samples => cfg.aovs.samples = true,
            AovArg::Ao => cfg.aovs.ao = true,
        }
    }
    cfg.validate().map_err(Failure::Input)?;
    Ok(cfg)
}

/// `--spp` and `--sampler` (either, both or neither) over `cfg.sampler`: more samples without a
/// pattern named means jittered, as in the scene file. The Python package's `spp=` and
/// `sampler=` go through this too.
pub fn apply_sampler(cfg: &mut RenderConfig, spp: Option<u32>, sampler: Option<SamplerKind>) {
    if spp.is_none() && sampler.is_none() {
        return;
    }
    let n_samples = spp.unwrap_or(cfg.sampler.n_samples);
    let kind = match sampler {
        Some(k) => k,
        None if n_samples > 1 && cfg.sampler.kind == SamplerKind::Center => SamplerKind::Jittered,
        None => cfg.sampler.kind,
    };
    cfg.sampler = PixelSampler { kind, n_samples };
}

/// Fails fast, before rendering, on an output whose format or directory is unusable.
pub(crate) fn check_output(out: &Path) -> Result<(), Failure> {
    ImageFormat::from_path(out).map_err(|e| Failure::Input(e.to_string()))?;
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(Failure::Other(format!(
            "cannot write {}: directory {} does not exist",
            out.display(),
            dir.display()
        )));
    }
    if out.is_dir() {
        return Err(Failure::Other(format!(
            "cannot write {}: it is a directory",
            out.display()
        )));
    }
    Ok(())
}

/// `dir/name.png` with aov `depth` becomes `dir/name.depth.png`.
fn aov_path(out: &Path, aov: &str) -> PathBuf {
    let stem = out.file_stem().unwrap_or_default().to_string_lossy();
    let ext = out.extension().unwrap_or_default().to_string_lossy();
    out.with_file_name(format!("{stem}.{aov}.{ext}"))
}

pub(crate) fn write_outputs(
    out: &Path,
    image: &whitted_core::Image,
    opts: &OutputOptions,
) -> Result<(), Failure> {
    let fail = |e: output::OutputError| Failure::Other(e.to_string());
    let (width, height) = (image.width, image.height);
    output::write_color(
        out,
        &RgbImage {
            width,
            height,
            data: whitted_core::Rgb::flat(&image.color),
        },
        opts,
    )
    .map_err(fail)?;
    let gray = |name: &str, kind: AovKind, data: &[f32]| {
        let img = GrayImage {
            width,
            height,
            data,
        };
        output::write_aov_gray(&aov_path(out, name), kind, &img, opts).map_err(fail)
    };
    if let Some(depth) = &image.depth {
        gray("depth", AovKind::Depth, depth)?;
    }
    if let Some(normal) = &image.normal {
        let data: Vec<f32> = normal.iter().flat_map(|n| n.to_array()).collect();
        output::write_aov_rgb(
            &aov_path(out, "normal"),
            AovKind::Normal,
            &RgbImage {
                width,
                height,
                data: &data,
            },
            opts,
        )
        .map_err(fail)?;
    }
    if let Some(albedo) = &image.albedo {
        output::write_aov_rgb(
            &aov_path(out, "albedo"),
            AovKind::Albedo,
            &RgbImage {
                width,
                height,
                data: whitted_core::Rgb::flat(albedo),
            },
            opts,
        )
        .map_err(fail)?;
    }
    if let Some(ao) = &image.ao {
        gray("ao", AovKind::Occlusion, ao)?;
    }
    if let Some(samples) = &image.samples {
        gray("samples", AovKind::Rays, samples)?;
    }
    if let Some(rays) = &image.rays {
        let data: Vec<f32> = rays.iter().map(|&r| r as f32).collect();
        gray("rays", AovKind::Rays, &data)?;
    }
    Ok(())
}

/// Largest side of a --render-samples or --render-filter picture.
const MAX_PICTURE_SIDE: u64 = 16384;

/// Fails fast, before rendering, on pictures too large to draw, and on pictures without a PNG name.
fn check_pictures(args: &RenderArgs, cfg: &RenderConfig) -> Result<(), Failure> {
    let zoom = args.picture_zoom.max(1) as u64;
    for (flag, path) in [
        ("--render-samples", &args.render_samples),
        ("--render-filter", &args.render_filter),
    ] {
        let Some(path) = path else { continue };
        let (w, h) = (cfg.width as u64 * zoom, cfg.height as u64 * zoom);
        if w > MAX_PICTURE_SIDE || h > MAX_PICTURE_SIDE {
            return Err(Failure::Input(format!(
                "{flag} would draw {w}x{h} pixels (at most {MAX_PICTURE_SIDE} per side); lower --size or --picture-zoom"
            )));
        }
        check_output(path)?;
    }
    Ok(())
}

/// The sample-pattern and filter-kernel pictures, if asked for.
fn write_pictures(
    args: &RenderArgs,
    scene: &whitted_core::Scene,
    cfg: &RenderConfig,
) -> Result<(), Failure> {
    let zoom = args.picture_zoom.max(1);
    let write = |path: &Path, pic: &whitted_core::Picture| -> Result<(), Failure> {
        let flat: Vec<f32> = pic.pixels.iter().flat_map(|c| c.to_array()).collect();
        let img = RgbImage {
            width: pic.width,
            height: pic.height,
            data: &flat,
        };
        output::write_color(path, &img, &OutputOptions::default())
            .map_err(|e| Failure::Other(e.to_string()))
    };
    if let Some(path) = &args.render_samples {
        let (samples, _) = whitted_core::trace_samples(scene, cfg);
        let all = whitted_core::TileRect {
            x0: 0,
            y0: 0,
            x1: cfg.width,
            y1: cfg.height,
        };
        write(
            path,
            &whitted_core::film::sample_pattern(&samples, all, zoom),
        )?;
    }
    if let Some(path) = &args.render_filter {
        let pic = whitted_core::film::filter_kernel(&cfg.filter, cfg.width, cfg.height, zoom);
        write(path, &pic)?;
    }
    Ok(())
}

/// A bar with ETA on a terminal; nothing at all otherwise, so logs stay clean.
fn progress_bar(quiet: bool, total: u64) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] [{wide_bar}] {percent:>3}% ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
