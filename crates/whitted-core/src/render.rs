//! Rendering an image: tiles, threads, and the film they fill.
//!
//! Three layers, after pbrt-v4: [`render`] owns the tiles and the thread pool; [`render_tile`]
//! owns the pixel loop (a fixed sample count in [`supersample`], or Whitted's [`adaptive`]
//! subdivision); the integrator ([`crate::TraceCtx::li`]) owns one ray's recursion.
//!
//! *Invariant:* every pixel is a pure function of (scene, config, seed). Every sample's position
//! is a function of (seed, pixel, sample index) (see [`crate::sampling`]); tiles share nothing while
//! they render; each tile's film covers its pixels plus the filter's reach, and its sums are added
//! exactly into the image's film (see [`crate::film`]): by [`render`] as each tile finishes (into
//! bands of film, one per row of tiles, each developed once complete: `render/bands.rs`), by
//! [`assemble`] for tiles rendered elsewhere. So the image is identical, byte for byte, for any
//! thread count, tile size and tile order.

pub mod adaptive;
mod bands;
pub mod supersample;

pub use crate::film::FilmTile;
pub use adaptive::Adaptive;

use crate::color::Rgb;
use crate::film::{Filter, PixelRecord, Sample};
use crate::integrator::{PrimaryHit, TraceCtx};
use crate::material::Fresnel;
use crate::math::Vec3;
use crate::ray::{Ray, RayKind};
use crate::sampling::PixelSampler;
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};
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
    /// Camera samples spent on the pixel (shows adaptive sampling at work).
    pub samples: bool,
    /// Ambient occlusion at the first hit, averaged over the pixel's samples.
    pub ao: bool,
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
    /// Seed of all randomness: sample positions are a function of (seed, pixel, sample index).
    pub seed: u64,
    /// Where the camera rays go in each pixel, and how many (ignored when `adaptive` is set).
    pub sampler: PixelSampler,
    /// Whitted's adaptive supersampling instead of a fixed sample count, if set.
    pub adaptive: Option<Adaptive>,
    /// How samples are weighted into pixels.
    pub filter: Filter,
    /// Output variables to produce.
    pub aovs: AovSet,
    /// What rays hitting a surface from behind see.
    pub back_faces: BackFaces,
    /// How a branch's weight is measured against `min_weight`.
    pub prune: PruneMeasure,
    /// Ambient occlusion for the ambient term (and the AO integrator's settings), if on.
    pub ao: Option<crate::integrator::ao::AoConfig>,
    /// Which integrator computes camera rays.
    pub integrator: crate::integrator::ao::IntegratorKind,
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
            sampler: PixelSampler::CENTER,
            adaptive: None,
            filter: Filter::default(),
            aovs: AovSet::default(),
            back_faces: BackFaces::Shade,
            prune: PruneMeasure::MaxComponent,
            ao: None,
            integrator: crate::integrator::ao::IntegratorKind::Whitted,
        }
    }
}

/// The bytes of a film pixel's fixed-point sums (Σ w·L and Σ w; see [`FilmTile`]).
const SUM_BYTES: u64 = (std::mem::size_of::<[i64; 3]>() + std::mem::size_of::<i64>()) as u64;

/// Largest accepted image side, so that a typo cannot ask for terabytes.
pub const MAX_IMAGE_SIDE: u32 = 1 << 15;

impl RenderConfig {
    /// The bytes a render of this size holds at its peak: the finished image
    /// ([`RenderConfig::image_memory`]), the bands of fixed-point sums open at most at once while
    /// [`render`] traces (see `render/bands.rs`) and the tiles in flight, and what a front end
    /// holds besides while it writes the files: 4 bytes per pixel for one encoded picture, and
    /// 12 more with normals, which are written from a copy as three floats each (the scene and
    /// the program come on top). Front ends compare it with the machine's memory before they start, so that
    /// a size the machine cannot hold is refused with a message rather than ended by the system.
    pub fn peak_memory(&self) -> u64 {
        let threads = self.threads.map_or_else(
            || std::thread::available_parallelism().map_or(1, |n| n.get()),
            |t| t.max(1),
        ) as u64;
        let ts = u64::from(self.tile_size.max(1));
        let reach = u64::from(self.filter.reach());
        let (width, height) = (u64::from(self.width), u64::from(self.height));
        let band_rows = ((threads + 1) * (2 * reach.div_ceil(ts) + 1) * ts).min(height);
        let tile = (ts + 2 * reach).pow(2) * SUM_BYTES + ts * ts * self.aov_bytes();
        let writing = 4 + if self.aovs.normal { 12 } else { 0 };
        self.image_memory()
            + band_rows * width * SUM_BYTES
            + threads * tile
            + width * height * writing
    }

    /// The bytes of the finished image and a film of the whole image's sums besides: what
    /// `whitted merge`, which adds parts rendered elsewhere into one film, holds at its end.
    pub fn film_memory(&self) -> u64 {
        u64::from(self.width) * u64::from(self.height) * SUM_BYTES + self.image_memory()
    }

    /// The bytes of the finished image alone: its colour and output variables, what a
    /// distributed render's client holds while the film stays on the cluster.
    pub fn image_memory(&self) -> u64 {
        let per_pixel = std::mem::size_of::<Rgb>() as u64 + self.aov_bytes();
        u64::from(self.width) * u64::from(self.height) * per_pixel
    }

    /// The bytes the film tiles of `rects` hold (their sums over the rectangles grown by the
    /// filter's reach, and their output variables): what a partial render (`--tile I/N`) keeps
    /// until it is written.
    pub fn tiles_memory(&self, rects: &[TileRect]) -> u64 {
        let reach = self.filter.reach();
        rects
            .iter()
            .map(|r| {
                let padded = r.grown(reach, self.width, self.height).area() as u64;
                padded * SUM_BYTES + r.area() as u64 * self.aov_bytes()
            })
            .sum()
    }

    /// The bytes per pixel of the output variables this renders.
    fn aov_bytes(&self) -> u64 {
        use std::mem::size_of;
        let a = self.aovs;
        [
            (a.depth, size_of::<f32>()),
            (a.normal, size_of::<Vec3>()),
            (a.albedo, size_of::<Rgb>()),
            (a.rays, size_of::<u32>()),
            (a.samples, size_of::<f32>()),
            (a.ao, size_of::<f32>()),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, bytes)| *bytes as u64)
        .sum()
    }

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
        self.sampler.validate()?;
        if let Some(ao) = &self.ao {
            ao.validate()?;
        }
        if let Some(a) = &self.adaptive {
            a.validate()?;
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

/// One ray as the integrator traced it, kept by [`trace_ray_log`] so that a benchmark can trace a
/// render's own rays again, kind by kind (`benches/bvh_vs_embree.sh` does, against Embree).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedRay {
    /// What the ray was for.
    pub kind: RayKind,
    /// Whether it was traced for any hit ([`crate::Geometry::occluded`]: an opaque shadow or an
    /// ambient-occlusion ray) rather than for the closest ([`crate::Geometry::intersect`]).
    pub any_hit: bool,
    /// The ray, exactly as traced.
    pub ray: Ray,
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
    /// This rectangle grown by `by` pixels on every side, clipped to a `width`×`height` image.
    pub fn grown(&self, by: u32, width: u32, height: u32) -> TileRect {
        TileRect {
            x0: self.x0.saturating_sub(by),
            y0: self.y0.saturating_sub(by),
            x1: (self.x1 + by).min(width),
            y1: (self.y1 + by).min(height),
        }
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

/// The pixels outside `rect` whose samples reach into it through the filter: `rect` grown by the
/// filter's reach (clipped to the image) less `rect` itself, as up to four disjoint rectangles
/// (the rows above and below it, then the columns left and right of it). Rendered as tiles of
/// their own, apart from `rect`, and merged with it, they complete `rect`'s sums, so that `rect`
/// can be developed with no other tile: how a distributed render finishes each tile where it
/// was traced (`whitted.distributed`), at the price of tracing these pixels' samples twice.
/// Empty for the box filter of radius ½, whose samples stay in their pixel.
pub fn halo(cfg: &RenderConfig, rect: TileRect) -> Vec<TileRect> {
    let g = rect.grown(cfg.filter.reach(), cfg.width, cfg.height);
    let strips = [
        TileRect { y1: rect.y0, ..g },
        TileRect { y0: rect.y1, ..g },
        TileRect {
            x1: rect.x0,
            y0: rect.y0,
            y1: rect.y1,
            ..g
        },
        TileRect {
            x0: rect.x1,
            y0: rect.y0,
            y1: rect.y1,
            ..g
        },
    ];
    strips
        .into_iter()
        .filter(|r| r.x0 < r.x1 && r.y0 < r.y1)
        .collect()
}

/// Renders one tile. Pure: the result depends only on the arguments.
///
/// The tile's sums cover `rect` plus the filter's reach (see [`FilmTile`]); merging the tiles of
/// any tiling with [`assemble`] gives the same bytes as one tile covering the image.
pub fn render_tile(scene: &Scene, cfg: &RenderConfig, rect: TileRect) -> FilmTile {
    let padded = rect.grown(cfg.filter.reach(), cfg.width, cfg.height);
    let mut tile = FilmTile::new(rect, padded, cfg.aovs);
    let mut ctx = TraceCtx::new(scene, cfg);
    let filter = cfg.filter;
    let records = trace_rect(&mut ctx, cfg, rect, &mut |s| tile.add_sample(&filter, &s));
    let mut records = records.into_iter();
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            if let Some(rec) = records.next() {
                tile.set_record(x, y, &rec);
            }
        }
    }
    tile.stats = ctx.stats;
    tile
}

/// Traces `rect`'s samples with the configured sampler (or adaptively), handing each to `sink`,
/// and returns the pixels' output variables in row-major order.
fn trace_rect(
    ctx: &mut TraceCtx<'_>,
    cfg: &RenderConfig,
    rect: TileRect,
    sink: &mut dyn FnMut(Sample),
) -> Vec<PixelRecord> {
    match &cfg.adaptive {
        Some(a) => adaptive::trace_rect(ctx, cfg, a, rect, sink),
        None => supersample::trace_rect(ctx, cfg, rect, sink),
    }
}

/// The traced samples of `rect`'s pixels with the rays they took (as [`render_tile`] traces
/// them, before any filter).
pub fn trace_tile_samples(
    scene: &Scene,
    cfg: &RenderConfig,
    rect: TileRect,
) -> (Vec<Sample>, RayStats) {
    let mut ctx = TraceCtx::new(scene, cfg);
    let mut samples = Vec::new();
    trace_rect(&mut ctx, cfg, rect, &mut |s| samples.push(s));
    (samples, ctx.stats)
}

/// The traced samples of a whole image, in tile order, with the rays they took; develop them
/// with [`crate::film::reconstruct`] and any filter. `cfg.filter` is not used.
pub fn trace_samples(scene: &Scene, cfg: &RenderConfig) -> (Vec<Sample>, RayStats) {
    let rects = tiles(cfg);
    let parts: Vec<(Vec<Sample>, RayStats)> = in_pool(cfg, || {
        rects
            .par_iter()
            .map(|&r| trace_tile_samples(scene, cfg, r))
            .collect()
    });
    let mut stats = RayStats::default();
    let mut all = Vec::new();
    for (samples, s) in parts {
        stats = stats.add(&s);
        all.extend(samples);
    }
    (all, stats)
}

/// Every ray the integrator traces to render the image, in the order it traces them tile by tile
/// (tiles in [`tiles`] order), and their counts; the counts are [`render`]'s, and rendering with
/// the log on traces exactly the rays an ordinary render does. Tiles are traced in parallel on
/// `cfg.threads`, so the log is the same for any thread count.
pub fn trace_ray_log(scene: &Scene, cfg: &RenderConfig) -> (Vec<LoggedRay>, RayStats) {
    let rects = tiles(cfg);
    let parts: Vec<(Vec<LoggedRay>, RayStats)> = in_pool(cfg, || {
        rects
            .par_iter()
            .map(|&rect| {
                let mut log = Vec::new();
                let mut ctx = TraceCtx::new(scene, cfg);
                ctx.ray_log = Some(&mut log);
                trace_rect(&mut ctx, cfg, rect, &mut |_| {});
                let stats = ctx.stats;
                (log, stats)
            })
            .collect()
    });
    let mut stats = RayStats::default();
    let mut all = Vec::with_capacity(parts.iter().map(|p| p.0.len()).sum());
    for (log, s) in parts {
        stats = stats.add(&s);
        all.extend(log);
    }
    (all, stats)
}

/// Accumulates a pixel's first-hit output variables over its samples.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AovAccumulator {
    depth: f32,
    normal: Vec3,
    albedo: Rgb,
    ao: f32,
    weight: f32,
}

impl Default for AovAccumulator {
    fn default() -> Self {
        AovAccumulator {
            depth: f32::INFINITY,
            normal: Vec3::ZERO,
            albedo: Rgb::BLACK,
            ao: 0.0,
            weight: 0.0,
        }
    }
}

impl AovAccumulator {
    pub(crate) fn add(&mut self, hit: &PrimaryHit, weight: f32) {
        self.depth = self.depth.min(hit.depth);
        self.normal += weight * hit.normal;
        self.albedo += weight * hit.albedo;
        self.ao += weight * hit.ao;
        self.weight += weight;
    }

    pub(crate) fn finish(&self, rays: u32, samples: f32) -> PixelRecord {
        let inv = if self.weight > 0.0 {
            1.0 / self.weight
        } else {
            0.0
        };
        PixelRecord {
            depth: self.depth,
            normal: self.normal * inv,
            albedo: self.albedo * inv,
            ao: self.ao * inv,
            rays,
            samples,
        }
    }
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
    /// Camera samples per pixel, if requested.
    pub samples: Option<Vec<f32>>,
    /// Ambient occlusion at the first hits, if requested.
    pub ao: Option<Vec<f32>>,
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

/// Assembles tiles (in any order, any tiling) into an image: their sums are added (exactly; see
/// [`crate::film`]) and then divided.
pub fn assemble(cfg: &RenderConfig, tiles: &[FilmTile]) -> (Image, RayStats) {
    let mut film = FilmTile::whole_image(cfg.width, cfg.height, cfg.aovs);
    for tile in tiles {
        film.merge(tile);
    }
    develop(cfg, film)
}

/// The image of a whole-image `film` (its sums divided) and its ray counts: what [`render`] and
/// [`assemble`] end with, for a film filled by [`FilmTile::merge`] elsewhere (`whitted merge`
/// adds each part as it reads it).
pub fn develop(cfg: &RenderConfig, film: FilmTile) -> (Image, RayStats) {
    let aovs = cfg.aovs;
    let image = Image {
        width: cfg.width,
        height: cfg.height,
        color: film.develop(),
        depth: aovs.depth.then_some(film.depth),
        normal: aovs.normal.then_some(film.normal),
        albedo: aovs.albedo.then_some(film.albedo),
        rays: aovs.rays.then_some(film.rays),
        samples: aovs.samples.then_some(film.samples),
        ao: aovs.ao.then_some(film.ao),
    };
    (image, film.stats)
}

/// Runs `work` on a pool of `cfg.threads` threads (all cores when `None`), or on the caller's
/// thread if the system refuses threads.
fn in_pool<T: Send>(cfg: &RenderConfig, work: impl FnOnce() -> T + Send) -> T {
    let threads = cfg
        .threads
        .unwrap_or(0)
        .max(if cfg.threads.is_some() { 1 } else { 0 });
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(work),
        Err(_) => work(),
    }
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
    // Each tile is added to the bands of film it reaches as soon as it is traced, and dropped;
    // a band is developed into the image once no tile still to come can reach it (see
    // [`bands`]). The tiles are handed out in row-major order, one at a time, so that few bands
    // are open at once. The sums are integers, so the order the tiles finish in changes no bit
    // (as for [`assemble`]). A film of the whole image held 44 bytes per pixel at the end, and
    // every tile's film before that 77: `whitted render --size 4096x4096` peaked at 727 MB, and
    // takes 259 MB this way (with its PNG's encoding, which now is the peak).
    let film = Mutex::new(bands::BandFilm::new(&cfg));
    let lock = || film.lock().unwrap_or_else(PoisonError::into_inner);
    let next = AtomicUsize::new(0);
    let work = || {
        // One loop per thread of the pool, each taking the next tile until none is left.
        (0..rayon::current_num_threads())
            .into_par_iter()
            .for_each(|_| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&rect) = rects.get(i) else {
                    break;
                };
                let tile = render_tile(scene, &cfg, rect);
                // A thread that panicked while merging leaves nothing half-done that matters
                // here: the render is lost with that panic anyway.
                let finals = lock().add(&tile);
                drop(tile);
                for (row, band) in finals {
                    let color = band.develop();
                    drop(band);
                    lock().put(row, &color);
                }
                let d = done.fetch_add(rect.area() as u64, Ordering::Relaxed) + rect.area() as u64;
                progress(d, total);
            })
    };
    in_pool(&cfg, work);
    let (image, stats) = film
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
        .finish();
    RenderOutput {
        image,
        stats,
        elapsed: start.elapsed(),
    }
}
