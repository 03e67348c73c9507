//! Rendering an image: tiles, threads, and the film they fill.
//!
//! Three layers, after pbrt-v4: [`render`] owns the tiles and the thread pool; [`render_tile`]
//! owns the pixel loop; the integrator ([`crate::TraceCtx::li`]) owns one ray's recursion.
//!
//! *Invariant:* every pixel is a pure function of (scene, config, pixel). Tiles share nothing
//! while they render and are assembled by position, so the image is identical, byte for byte, for
//! any thread count and tile size.

use crate::color::Rgb;
use crate::integrator::{PrimaryHit, TraceCtx};
use crate::material::Fresnel;
use crate::math::Vec3;
use crate::ray::RayKind;
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// How shadow rays treat transparent occluders.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadowMode {
    /// Anything blocks the light (the lecture's and the 6.837 course's rule).
    #[default]
    Opaque,
    /// Transparent surfaces let light through, tinted by their transparent colour.
    Tinted,
    /// No shadow rays at all: every light reaches every point facing it (the 6.837 course
    /// without `-shadows`).
    None,
}

/// How surfaces seen from behind (the ray arrives against the geometric normal) are shaded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BackFaces {
    /// Flip the normal towards the ray and shade normally.
    #[default]
    Shade,
    /// Return black for the ray, as the 6.837 course does without `-shade_back`. The first hit is
    /// still recorded for the depth and normal outputs.
    Black,
}

/// The measure of a branch's accumulated weight that is compared with
/// [`RenderConfig::min_weight`] to decide whether to trace it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PruneMeasure {
    /// The largest component of the product of the colour weights along the path.
    #[default]
    MaxComponent,
    /// The product, along the path, of the Euclidean lengths of the colour weights: the 6.837
    /// course's scalar weight (`weight · |reflectiveColor|`). A white mirror has weight √3.
    Magnitude,
}

/// Which arbitrary output variables to produce besides the colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AovSet {
    /// Distance from the camera to the first hit (+∞ for misses).
    pub depth: bool,
    /// Outward shading normal at the first hit.
    pub normal: bool,
    /// Diffuse reflectance at the first hit.
    pub albedo: bool,
    /// Rays of all kinds traced for the pixel.
    pub rays: bool,
}

/// Everything that controls a render besides the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderConfig {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Most reflection/refraction bounces; 0 is local shading only.
    pub max_depth: u32,
    /// Branches whose weight's largest component is below this are not traced.
    pub min_weight: f32,
    /// Fresnel mode of materials that do not set one.
    pub fresnel: Fresnel,
    /// Fresnel mode imposed on every material (for comparisons), if any.
    pub force_fresnel: Option<Fresnel>,
    /// Shadow rays through transparent objects.
    pub shadows: ShadowMode,
    /// Side of the square tiles, in pixels.
    pub tile_size: u32,
    /// Worker threads; `None` uses every core.
    pub threads: Option<usize>,
    /// Seed of all randomness (none is used by centre sampling; kept so that images stay a
    /// function of (scene, config, seed) when samplers arrive).
    pub seed: u64,
    /// Output variables to produce.
    pub aovs: AovSet,
    /// What rays hitting a surface from behind see.
    pub back_faces: BackFaces,
    /// How a branch's weight is measured against `min_weight`.
    pub prune: PruneMeasure,
}

impl Default for RenderConfig {
    fn default() -> Self {
        RenderConfig {
            width: 640,
            height: 480,
            max_depth: 5,
            min_weight: 1e-3,
            fresnel: Fresnel::Schlick,
            force_fresnel: None,
            shadows: ShadowMode::Opaque,
            tile_size: 32,
            threads: None,
            seed: 0,
            aovs: AovSet::default(),
            back_faces: BackFaces::Shade,
            prune: PruneMeasure::MaxComponent,
        }
    }
}

/// Largest accepted image side, so that a typo cannot ask for terabytes.
pub const MAX_IMAGE_SIDE: u32 = 1 << 15;

impl RenderConfig {
    /// Checks the numbers, returning a sentence about the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if self.width == 0 || self.height == 0 {
            return Err(format!(
                "image size {}x{} has a zero side",
                self.width, self.height
            ));
        }
        if self.width > MAX_IMAGE_SIDE || self.height > MAX_IMAGE_SIDE {
            return Err(format!(
                "image size {}x{} is too large (at most {MAX_IMAGE_SIDE} per side)",
                self.width, self.height
            ));
        }
        if !(self.min_weight >= 0.0 && self.min_weight.is_finite()) {
            return Err(format!(
                "min_weight {} must be a finite number ≥ 0",
                self.min_weight
            ));
        }
        if self.tile_size == 0 {
            return Err("tile size must be at least 1".into());
        }
        if self.threads == Some(0) {
            return Err("thread count must be at least 1".into());
        }
        if self.max_depth > 1000 {
            return Err(format!(
                "max_depth {} is unreasonably deep (at most 1000)",
                self.max_depth
            ));
        }
        Ok(())
    }
}

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    /// Primary rays.
    pub camera: u64,
    /// Shadow rays.
    pub shadow: u64,
    /// Reflected rays.
    pub reflection: u64,
    /// Refracted rays.
    pub refraction: u64,
}

impl RayStats {
    /// Counts one ray.
    #[inline]
    pub fn count(&mut self, kind: RayKind) {
        match kind {
            RayKind::Camera => self.camera += 1,
            RayKind::Shadow => self.shadow += 1,
            RayKind::Reflection => self.reflection += 1,
            RayKind::Refraction => self.refraction += 1,
        }
    }

    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.reflection + self.refraction
    }

    /// Sum of two counts.
    pub fn add(&self, o: &RayStats) -> RayStats {
        RayStats {
            camera: self.camera + o.camera,
            shadow: self.shadow + o.shadow,
            reflection: self.reflection + o.reflection,
            refraction: self.refraction + o.refraction,
        }
    }
}

/// A rectangle of pixels `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileRect {
    /// Left column.
    pub x0: u32,
    /// Top row.
    pub y0: u32,
    /// One past the right column.
    pub x1: u32,
    /// One past the bottom row.
    pub y1: u32,
}

impl TileRect {
    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    /// Pixel count.
    pub fn area(&self) -> usize {
        self.width() as usize * self.height() as usize
    }
}

/// The tiles covering the image, in row-major order.
pub fn tiles(cfg: &RenderConfig) -> Vec<TileRect> {
    let ts = cfg.tile_size.max(1);
    let mut out = Vec::new();
    for y0 in (0..cfg.height).step_by(ts as usize) {
        for x0 in (0..cfg.width).step_by(ts as usize) {
            out.push(TileRect {
                x0,
                y0,
                x1: (x0 + ts).min(cfg.width),
                y1: (y0 + ts).min(cfg.height),
            });
        }
    }
    out
}

/// The rendered pixels of one tile: weighted colour sums and weights, plus output variables.
///
/// Merging tiles is placing (or, once reconstruction filters overlap tiles, adding) their sums;
/// the final colour is Σw·L / Σw.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmTile {
    /// Which pixels.
    pub rect: TileRect,
    /// Σ w·L per pixel, row-major within the tile.
    pub weighted_sum: Vec<Rgb>,
    /// Σ w per pixel.
    pub weight_sum: Vec<f32>,
    /// Per-pixel first-hit distance, when requested.
    pub depth: Vec<f32>,
    /// Per-pixel first-hit normal, when requested.
    pub normal: Vec<Vec3>,
    /// Per-pixel first-hit albedo, when requested.
    pub albedo: Vec<Rgb>,
    /// Per-pixel ray count, when requested.
    pub rays: Vec<u32>,
    /// Rays traced in this tile.
    pub stats: RayStats,
}

/// Renders one tile. Pure: the result depends only on the arguments.
pub fn render_tile(scene: &Scene, cfg: &RenderConfig, rect: TileRect) -> FilmTile {
    let n = rect.area();
    let aovs = cfg.aovs;
    let mut tile = FilmTile {
        rect,
        weighted_sum: Vec::with_capacity(n),
        weight_sum: Vec::with_capacity(n),
        depth: Vec::with_capacity(if aovs.depth { n } else { 0 }),
        normal: Vec::with_capacity(if aovs.normal { n } else { 0 }),
        albedo: Vec::with_capacity(if aovs.albedo { n } else { 0 }),
        rays: Vec::with_capacity(if aovs.rays { n } else { 0 }),
        stats: RayStats::default(),
    };
    let mut ctx = TraceCtx::new(scene, cfg);
    let aspect = cfg.width as f32 / cfg.height as f32;
    let (inv_w, inv_h) = (1.0 / cfg.width as f32, 1.0 / cfg.height as f32);
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            let before = ctx.stats.total();
            // One sample at the pixel centre, with weight 1.
            let ray = scene.camera.generate_ray(
                (x as f32 + 0.5) * inv_w,
                (y as f32 + 0.5) * inv_h,
                aspect,
            );
            let (l, primary): (Rgb, PrimaryHit) = ctx.trace_camera_ray(&ray);
            tile.weighted_sum.push(l);
            tile.weight_sum.push(1.0);
            if aovs.depth {
                tile.depth.push(primary.depth);
            }
            if aovs.normal {
                tile.normal.push(primary.normal);
            }
            if aovs.albedo {
                tile.albedo.push(primary.albedo);
            }
            if aovs.rays {
                tile.rays
                    .push((ctx.stats.total() - before).min(u32::MAX as u64) as u32);
            }
        }
    }
    tile.stats = ctx.stats;
    tile
}

/// A finished image with its output variables, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGB radiance.
    pub color: Vec<Rgb>,
    /// First-hit distance, if requested.
    pub depth: Option<Vec<f32>>,
    /// First-hit normal, if requested.
    pub normal: Option<Vec<Vec3>>,
    /// First-hit albedo, if requested.
    pub albedo: Option<Vec<Rgb>>,
    /// Rays per pixel, if requested.
    pub rays: Option<Vec<u32>>,
}

/// A render's image, counts and time.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The image.
    pub image: Image,
    /// Rays traced, by kind.
    pub stats: RayStats,
    /// Wall-clock time of the render.
    pub elapsed: Duration,
}

/// Assembles tiles (in any order) into an image.
pub fn assemble(cfg: &RenderConfig, tiles: &[FilmTile]) -> (Image, RayStats) {
    let (w, h) = (cfg.width as usize, cfg.height as usize);
    let n = w * h;
    let aovs = cfg.aovs;
    let mut image = Image {
        width: cfg.width,
        height: cfg.height,
        color: vec![Rgb::BLACK; n],
        depth: aovs.depth.then(|| vec![f32::INFINITY; n]),
        normal: aovs.normal.then(|| vec![Vec3::ZERO; n]),
        albedo: aovs.albedo.then(|| vec![Rgb::BLACK; n]),
        rays: aovs.rays.then(|| vec![0; n]),
    };
    let mut stats = RayStats::default();
    for tile in tiles {
        stats = stats.add(&tile.stats);
        let r = tile.rect;
        for (j, y) in (r.y0..r.y1).enumerate() {
            for (i, x) in (r.x0..r.x1).enumerate() {
                let src = j * r.width() as usize + i;
                let dst = y as usize * w + x as usize;
                let wsum = tile.weight_sum[src];
                image.color[dst] = if wsum > 0.0 {
                    tile.weighted_sum[src] / wsum
                } else {
                    Rgb::BLACK
                };
                if let Some(d) = &mut image.depth {
                    d[dst] = tile.depth[src];
                }
                if let Some(d) = &mut image.normal {
                    d[dst] = tile.normal[src];
                }
                if let Some(d) = &mut image.albedo {
                    d[dst] = tile.albedo[src];
                }
                if let Some(d) = &mut image.rays {
                    d[dst] = tile.rays[src];
                }
            }
        }
    }
    (image, stats)
}

/// Renders the whole image on `cfg.threads` threads (all cores by default), calling
/// `progress(pixels_done, pixels_total)` as tiles finish.
///
/// The configuration must have passed [`RenderConfig::validate`]; an invalid one renders an image
/// of the sizes given, clamped to at least one pixel.
pub fn render(
    scene: &Scene,
    cfg: &RenderConfig,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> RenderOutput {
    let start = Instant::now();
    let mut cfg = cfg.clone();
    cfg.width = cfg.width.clamp(1, MAX_IMAGE_SIDE);
    cfg.height = cfg.height.clamp(1, MAX_IMAGE_SIDE);
    cfg.tile_size = cfg.tile_size.max(1);
    let rects = tiles(&cfg);
    let total = cfg.width as u64 * cfg.height as u64;
    let done = AtomicU64::new(0);
    let work = || -> Vec<FilmTile> {
        rects
            .par_iter()
            .map(|&rect| {
                let tile = render_tile(scene, &cfg, rect);
                let d = done.fetch_add(rect.area() as u64, Ordering::Relaxed) + rect.area() as u64;
                progress(d, total);
                tile
            })
            .collect()
    };
    let threads = cfg
        .threads
        .unwrap_or(0)
        .max(if cfg.threads.is_some() { 1 } else { 0 });
    let film_tiles = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(work),
        // Without a pool of our own (the system refused threads), render on the caller's thread.
        Err(_) => rects
            .iter()
            .map(|&rect| render_tile(scene, &cfg, rect))
            .collect(),
    };
    let (image, stats) = assemble(&cfg, &film_tiles);
    RenderOutput {
        image,
        stats,
        elapsed: start.elapsed(),
    }
}
