//! `whitted compare-aa`: one sheet that shows what anti-aliasing does to a scene.
//!
//! - **Filters.** One set of jittered samples is traced once and reconstructed with every filter,
//!   so the panels differ only by reconstruction; they share the same rays. Beneath them: zoomed
//!   crops of the region with most detail, and each filter's kernel over a 5×5 pixel grid.
//! - **Samplers.** Centre, grid, random, jittered, Halton and Sobol at the same samples per pixel
//!   (hence the same camera rays; centre has one), through the box filter, with the RMS error of
//!   the sRGB values against a high-sample reference; then crops and the sample patterns of a
//!   small pixel region.
//! - **Adaptive.** Whitted's adaptive supersampling, its samples-per-pixel heat map, its crop, its
//!   pattern (the squares it settled on) and the reference.

use crate::args::CompareAaArgs;
use crate::output::{heat_color, linear_to_srgb, srgb_to_linear};
use crate::sheet::{text_width, Canvas, LINE_HEIGHT};
use crate::Failure;
use std::time::Instant;
use whitted_core::film::{filter_kernel, reconstruct, sample_pattern};
use whitted_core::{
    render, trace_samples, Filter, FilterKind, PixelSampler, RayStats, RenderConfig, Rgb,
    SamplerKind, TileRect,
};

const MARGIN: u32 = 16;
const GAP: u32 = 12;
/// Two lines of label under each panel.
const LABEL: u32 = 2 * LINE_HEIGHT + 6;
/// A section's heading line.
const HEADING: u32 = LINE_HEIGHT + 8;
/// Crops are magnified this much (and so cover a quarter of the panel's width and height).
const CROP_ZOOM: u32 = 4;
/// Pixels across the sample-pattern pictures.
const PATTERN_PIXELS: u32 = 8;
/// Pixels across the kernel pictures.
const KERNEL_PIXELS: u32 = 5;

const BACKGROUND: Rgb = Rgb {
    r: 0.012,
    g: 0.012,
    b: 0.015,
};
const TEXT: Rgb = Rgb {
    r: 0.9,
    g: 0.9,
    b: 0.9,
};
const DIM: Rgb = Rgb {
    r: 0.35,
    g: 0.35,
    b: 0.38,
};
const ACCENT: Rgb = Rgb {
    r: 1.0,
    g: 0.75,
    b: 0.05,
};

/// One picture on the sheet with its two label lines.
pub(crate) struct Panel {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) pixels: Vec<Rgb>,
    pub(crate) title: String,
    pub(crate) detail: String,
}

/// A rendered image with what it cost.
struct Shot {
    color: Vec<Rgb>,
    stats: RayStats,
    seconds: f64,
}

pub(crate) fn run(args: &CompareAaArgs) -> Result<(), Failure> {
    let loaded =
        whitted_scene::load_file(&args.scene).map_err(|e| Failure::Input(e.to_string()))?;
    let scene = &loaded.scene;
    let mut base = loaded.config.clone();
    let (w, h) = panel_size(&base, args.panel_width)?;
    base.width = w;
    base.height = h;
    base.adaptive = None;
    base.filter = Filter::default();
    base.aovs = Default::default();
    if args.threads.is_some() {
        base.threads = args.threads;
    }
    if let Some(s) = args.seed {
        base.seed = s;
    }
    let n = args.spp;
    let jittered = PixelSampler::new(SamplerKind::Jittered, n).map_err(|e| {
        Failure::Input(format!(
            "--spp {n}: {e} (the grid and jittered panels need it)"
        ))
    })?;
    args.adaptive.validate().map_err(Failure::Input)?;
    let started = Instant::now();

    // One set of samples for every filter.
    let cfg_jit = RenderConfig {
        sampler: jittered,
        ..base.clone()
    };
    let t = Instant::now();
    let (samples, jit_stats) = trace_samples(scene, &cfg_jit);
    let jit_seconds = t.elapsed().as_secs_f64();
    let filters: Vec<Filter> = FilterKind::ALL
        .into_iter()
        .map(Filter::with_default_radius)
        .collect();
    let filtered: Vec<Vec<Rgb>> = filters
        .iter()
        .map(|f| reconstruct(&samples, f, w, h))
        .collect();

    let reference = (args.reference_spp > 0)
        .then(|| {
            let spp = args.reference_spp;
            let s = PixelSampler::new(SamplerKind::Jittered, spp)
                .or_else(|_| PixelSampler::new(SamplerKind::Sobol, spp))
                .map_err(Failure::Input)?;
            Ok::<Shot, Failure>(shoot(
                scene,
                &RenderConfig {
                    sampler: s,
                    ..base.clone()
                },
            ))
        })
        .transpose()?;

    // The samplers, all through the box filter; the jittered one is the box panel above.
    let kinds = [
        SamplerKind::Center,
        SamplerKind::Grid,
        SamplerKind::Random,
        SamplerKind::Jittered,
        SamplerKind::Halton,
        SamplerKind::Sobol,
    ];
    let mut sampler_shots = Vec::new();
    for kind in kinds {
        let shot = if kind == SamplerKind::Jittered {
            Shot {
                color: filtered[0].clone(),
                stats: jit_stats,
                seconds: jit_seconds,
            }
        } else {
            let count = if kind == SamplerKind::Center { 1 } else { n };
            let sampler = PixelSampler::new(kind, count).map_err(Failure::Input)?;
            shoot(
                scene,
                &RenderConfig {
                    sampler,
                    ..base.clone()
                },
            )
        };
        sampler_shots.push((kind, shot));
    }

    let cfg_adaptive = RenderConfig {
        adaptive: Some(args.adaptive),
        aovs: whitted_core::AovSet {
            samples: true,
            ..Default::default()
        },
        ..base.clone()
    };
    let t = Instant::now();
    let adaptive_out = render(scene, &cfg_adaptive, &|_, _| {});
    let adaptive = Shot {
        color: adaptive_out.image.color.clone(),
        stats: adaptive_out.stats,
        seconds: t.elapsed().as_secs_f64(),
    };
    let spent = adaptive_out.image.samples.clone().unwrap_or_default();

    // The crop: given, or the window of most detail in the best image we have.
    let (cw, ch) = ((w / CROP_ZOOM).max(1), (h / CROP_ZOOM).max(1));
    let detail_source = reference.as_ref().map_or(&filtered[0], |r| &r.color);
    let (cx, cy) = match args.crop {
        Some((x, y)) => (x.min(w - cw), y.min(h - ch)),
        None => busiest_window(detail_source, w, h, cw, ch),
    };
    let crop = TileRect {
        x0: cx,
        y0: cy,
        x1: cx + cw,
        y1: cy + ch,
    };
    // The sample-pattern region: PATTERN_PIXELS wide in the crop's centre.
    let (pw, ph) = (PATTERN_PIXELS.min(w), (PATTERN_PIXELS * h / w).clamp(1, h));
    let px0 = (cx + cw / 2).saturating_sub(pw / 2).min(w - pw);
    let py0 = (cy + ch / 2).saturating_sub(ph / 2).min(h - ph);
    let pattern_region = TileRect {
        x0: px0,
        y0: py0,
        x1: px0 + pw,
        y1: py0 + ph,
    };
    let pattern_zoom = (w / pw).max(1);

    let rmse_text = |img: &[Rgb]| -> String {
        reference.as_ref().map_or(String::new(), |r| {
            format!("  rmse {:.4}", rmse(img, &r.color))
        })
    };
    let crop_panel = |img: &[Rgb], title: String| Panel {
        width: cw * CROP_ZOOM,
        height: ch * CROP_ZOOM,
        pixels: zoom(&cut(img, w, crop), cw, ch, CROP_ZOOM),
        title,
        detail: format!("x{CROP_ZOOM} at {cx},{cy}"),
    };
    let full_panel = |img: &[Rgb], title: String, detail: String| Panel {
        width: w,
        height: h,
        pixels: with_box(img, w, crop, pattern_region),
        title,
        detail,
    };

    // Section 1: filters.
    let mut rows: Vec<(String, Vec<Panel>)> = Vec::new();
    let filter_name = |f: &Filter| format!("{} r={}", f.kind().name(), f.radius());
    rows.push((
        format!(
            "FILTERS: one set of {n} jittered samples per pixel ({}), reconstructed with each filter",
            rays_text(&jit_stats)
        ),
        filters
            .iter()
            .zip(&filtered)
            .map(|(f, img)| full_panel(img, filter_name(f), format!("same samples ({:.2} s)", jit_seconds)))
            .collect(),
    ));
    rows.push((
        "Zoomed: the region of most detail (yellow box above)".into(),
        filters
            .iter()
            .zip(&filtered)
            .map(|(f, img)| crop_panel(img, filter_name(f)))
            .collect(),
    ));
    let kernel_zoom = (h / KERNEL_PIXELS).max(1);
    rows.push((
        format!("Kernels over {KERNEL_PIXELS}x{KERNEL_PIXELS} pixels (grey: weight relative to the centre; red: negative; blue: pixel borders)"),
        filters
            .iter()
            .map(|f| {
                let pic = filter_kernel(f, KERNEL_PIXELS, KERNEL_PIXELS, kernel_zoom);
                Panel {
                    width: pic.width,
                    height: pic.height,
                    pixels: pic.pixels,
                    title: filter_name(f),
                    detail: format!("support {:.1} px across", 2.0 * f.radius()),
                }
            })
            .collect(),
    ));

    // Section 2: samplers.
    let sampler_title = |kind: SamplerKind| {
        let count = if kind == SamplerKind::Center { 1 } else { n };
        format!("{} {count} spp", kind.name())
    };
    rows.push((
        format!(
            "SAMPLERS at {n} samples per pixel (equal camera rays), box filter{}",
            if reference.is_some() {
                format!(
                    "; rmse of sRGB values against a {}-spp reference",
                    args.reference_spp
                )
            } else {
                String::new()
            }
        ),
        sampler_shots
            .iter()
            .map(|(kind, shot)| {
                full_panel(
                    &shot.color,
                    sampler_title(*kind),
                    format!("{}{}", rays_text(&shot.stats), rmse_text(&shot.color)),
                )
            })
            .collect(),
    ));
    rows.push((
        "Zoomed".into(),
        sampler_shots
            .iter()
            .map(|(kind, shot)| crop_panel(&shot.color, sampler_title(*kind)))
            .collect(),
    ));
    let mut patterns = Vec::new();
    for (kind, _) in &sampler_shots {
        let count = if *kind == SamplerKind::Center { 1 } else { n };
        let cfg = RenderConfig {
            sampler: PixelSampler::new(*kind, count).map_err(Failure::Input)?,
            ..base.clone()
        };
        let (s, _) = whitted_core::trace_tile_samples(scene, &cfg, pattern_region);
        let pic = sample_pattern(&s, pattern_region, pattern_zoom);
        patterns.push(Panel {
            width: pic.width,
            height: pic.height,
            pixels: pic.pixels,
            title: sampler_title(*kind),
            detail: format!("{pw}x{ph} px (white box)"),
        });
    }
    rows.push((
        "Where the samples went (each dot in its traced colour, over the pixel grid)".into(),
        patterns,
    ));

    // Section 3: adaptive.
    let grid_camera = sampler_shots
        .iter()
        .find(|(k, _)| *k == SamplerKind::Grid)
        .map_or(1, |(_, s)| s.stats.camera.max(1));
    let max_spent = spent.iter().cloned().fold(0.0f32, f32::max);
    let heat: Vec<Rgb> = spent
        .iter()
        .map(|&s| {
            let c = heat_color(if max_spent > 0.0 { s / max_spent } else { 0.0 });
            Rgb::new(
                srgb_to_linear(c[0]),
                srgb_to_linear(c[1]),
                srgb_to_linear(c[2]),
            )
        })
        .collect();
    let (adaptive_samples, _) =
        whitted_core::trace_tile_samples(scene, &cfg_adaptive, pattern_region);
    let adaptive_pattern = sample_pattern(&adaptive_samples, pattern_region, pattern_zoom);
    let a = args.adaptive;
    let mut adaptive_row = vec![
        full_panel(
            &adaptive.color,
            format!("adaptive t={} depth {}", a.threshold, a.max_depth),
            format!(
                "{}{}",
                rays_text(&adaptive.stats),
                rmse_text(&adaptive.color)
            ),
        ),
        Panel {
            width: w,
            height: h,
            pixels: heat,
            title: format!("samples per pixel: 0 to {max_spent:.2}"),
            detail: format!(
                "{:.1}% of the grid's camera rays",
                100.0 * adaptive.stats.camera as f64 / grid_camera as f64
            ),
        },
        crop_panel(&adaptive.color, "adaptive".into()),
        Panel {
            width: adaptive_pattern.width,
            height: adaptive_pattern.height,
            pixels: adaptive_pattern.pixels,
            title: "adaptive squares".into(),
            detail: "dots: each square's sample".into(),
        },
    ];
    if let Some(r) = &reference {
        adaptive_row.push(full_panel(
            &r.color,
            format!("reference {} spp", args.reference_spp),
            format!("{}, {:.1} s", rays_text(&r.stats), r.seconds),
        ));
        adaptive_row.push(crop_panel(&r.color, "reference".into()));
    }
    rows.push((
        format!(
            "ADAPTIVE (Whitted 1980): corners traced once, quadrants split where contrast > {}, at most {} levels",
            a.threshold, a.max_depth
        ),
        adaptive_row,
    ));

    let title = format!(
        "whitted compare-aa  {}  {w}x{h}  {n} spp  seed {}",
        args.scene.display(),
        base.seed
    );
    let canvas = layout(&title, &rows);
    canvas.write(&args.output)?;
    if !args.quiet {
        eprintln!(
            "compare-aa: {}x{} sheet in {:.1} s; adaptive used {:.1}% of the {n}-spp grid's camera rays -> {}",
            canvas.width,
            canvas.height,
            started.elapsed().as_secs_f64(),
            100.0 * adaptive.stats.camera as f64 / grid_camera as f64,
            args.output.display()
        );
        if let Some(r) = &reference {
            for (kind, shot) in &sampler_shots {
                eprintln!(
                    "  {:<9} rmse {:.4}  {}",
                    kind.name(),
                    rmse(&shot.color, &r.color),
                    rays_text(&shot.stats)
                );
            }
            eprintln!(
                "  {:<9} rmse {:.4}  {}",
                "adaptive",
                rmse(&adaptive.color, &r.color),
                rays_text(&adaptive.stats)
            );
        }
    }
    Ok(())
}

/// The panel size: `panel_width` wide with the scene's aspect ratio.
fn panel_size(cfg: &RenderConfig, panel_width: u32) -> Result<(u32, u32), Failure> {
    if !(32..=2048).contains(&panel_width) {
        return Err(Failure::Input(format!(
            "--panel-width must be between 32 and 2048, found {panel_width}"
        )));
    }
    let h = (panel_width as f64 * cfg.height as f64 / cfg.width as f64).round() as u32;
    Ok((panel_width, h.max(8)))
}

fn shoot(scene: &whitted_core::Scene, cfg: &RenderConfig) -> Shot {
    let out = render(scene, cfg, &|_, _| {});
    Shot {
        color: out.image.color,
        stats: out.stats,
        seconds: out.elapsed.as_secs_f64(),
    }
}

fn rays_text(s: &RayStats) -> String {
    let m = |v: u64| v as f64 / 1e6;
    format!("{:.2}M rays ({:.2}M camera)", m(s.total()), m(s.camera))
}

/// RMS difference of the sRGB-encoded, clamped values: the error one sees.
fn rmse(a: &[Rgb], b: &[Rgb]) -> f64 {
    let enc = |v: f32| linear_to_srgb(v.clamp(0.0, 1.0)) as f64;
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            p.to_array()
                .into_iter()
                .zip(q.to_array())
                .map(|(x, y)| (enc(x) - enc(y)).powi(2))
                .sum::<f64>()
        })
        .sum();
    (sum / (3 * a.len()) as f64).sqrt()
}

/// The top-left corner of the `cw`×`ch` window with the largest total luminance gradient.
fn busiest_window(img: &[Rgb], w: u32, h: u32, cw: u32, ch: u32) -> (u32, u32) {
    let lum = |x: u32, y: u32| {
        let c = img[(y * w + x) as usize];
        linear_to_srgb(c.luminance().clamp(0.0, 1.0)) as f64
    };
    // Summed-area table of |∂x| + |∂y|.
    let (w1, h1) = (w as usize + 1, h as usize + 1);
    let mut sat = vec![0.0f64; w1 * h1];
    for y in 0..h {
        for x in 0..w {
            let g = if x + 1 < w {
                (lum(x + 1, y) - lum(x, y)).abs()
            } else {
                0.0
            } + if y + 1 < h {
                (lum(x, y + 1) - lum(x, y)).abs()
            } else {
                0.0
            };
            let (xi, yi) = (x as usize + 1, y as usize + 1);
            sat[yi * w1 + xi] =
                g + sat[(yi - 1) * w1 + xi] + sat[yi * w1 + xi - 1] - sat[(yi - 1) * w1 + xi - 1];
        }
    }
    let window = |x: usize, y: usize| {
        let (x1, y1) = (x + cw as usize, y + ch as usize);
        sat[y1 * w1 + x1] - sat[y * w1 + x1] - sat[y1 * w1 + x] + sat[y * w1 + x]
    };
    let mut best = (0, 0, f64::NEG_INFINITY);
    for y in (0..=(h - ch) as usize).step_by(2) {
        for x in (0..=(w - cw) as usize).step_by(2) {
            let s = window(x, y);
            if s > best.2 {
                best = (x as u32, y as u32, s);
            }
        }
    }
    (best.0, best.1)
}

fn cut(img: &[Rgb], w: u32, r: TileRect) -> Vec<Rgb> {
    (r.y0..r.y1)
        .flat_map(|y| (r.x0..r.x1).map(move |x| img[(y * w + x) as usize]))
        .collect()
}

fn zoom(img: &[Rgb], w: u32, h: u32, z: u32) -> Vec<Rgb> {
    let mut out = Vec::with_capacity((w * h * z * z) as usize);
    for y in 0..h * z {
        for x in 0..w * z {
            out.push(img[(y / z * w + x / z) as usize]);
        }
    }
    out
}

/// A copy of `img` with the crop outlined in the accent colour and the pattern region in white.
fn with_box(img: &[Rgb], w: u32, crop: TileRect, pattern: TileRect) -> Vec<Rgb> {
    let h = img.len() as u32 / w;
    let mut c = Canvas {
        width: w,
        height: h,
        pixels: img.to_vec(),
    };
    let grow = |r: TileRect| {
        let g = r.grown(1, w, h);
        (g.x0, g.y0, g.width(), g.height())
    };
    let (x, y, bw, bh) = grow(crop);
    c.outline(x, y, bw, bh, 1, ACCENT);
    let (x, y, bw, bh) = grow(pattern);
    c.outline(x, y, bw, bh, 1, Rgb::WHITE);
    c.pixels
}

/// Stacks the rows of panels under a title, each row under its heading, labels under panels.
pub(crate) fn layout(title: &str, rows: &[(String, Vec<Panel>)]) -> Canvas {
    let row_width = |panels: &[Panel]| -> u32 {
        panels
            .iter()
            .map(|p| p.width.max(label_width(p)))
            .sum::<u32>()
            + GAP * panels.len().saturating_sub(1) as u32
    };
    let content_width = rows
        .iter()
        .map(|(heading, panels)| row_width(panels).max(text_width(heading, 1)))
        .max()
        .unwrap_or(0)
        .max(text_width(title, 2));
    let height: u32 = MARGIN
        + 2 * LINE_HEIGHT
        + 8
        + rows
            .iter()
            .map(|(_, p)| HEADING + p.iter().map(|p| p.height).max().unwrap_or(0) + LABEL + GAP)
            .sum::<u32>()
        + MARGIN;
    let mut canvas = Canvas::new(content_width + 2 * MARGIN, height, BACKGROUND);
    canvas.text(MARGIN, MARGIN, title, 2, TEXT);
    let mut y = MARGIN + 2 * LINE_HEIGHT + 8;
    for (heading, panels) in rows {
        // Section headings start with a word in capitals; the others are captions.
        let first_word = heading.split([' ', ':']).next().unwrap_or("");
        let upper = first_word.len() > 1 && first_word.chars().all(|c| c.is_ascii_uppercase());
        canvas.text(MARGIN, y, heading, 1, if upper { ACCENT } else { DIM });
        y += HEADING;
        let mut x = MARGIN;
        let tallest = panels.iter().map(|p| p.height).max().unwrap_or(0);
        for p in panels {
            canvas.paste(x, y, p.width, p.height, &p.pixels, 1);
            canvas.text(x, y + p.height + 4, &p.title, 1, TEXT);
            canvas.text(x, y + p.height + 4 + LINE_HEIGHT, &p.detail, 1, DIM);
            x += p.width.max(label_width(p)) + GAP;
        }
        y += tallest + LABEL + GAP;
    }
    canvas
}

fn label_width(p: &Panel) -> u32 {
    text_width(&p.title, 1).max(text_width(&p.detail, 1))
}
