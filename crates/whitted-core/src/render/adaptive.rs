//! Whitted's adaptive supersampling (T. Whitted, 1980, §4; the 6.837 lecture's "Adaptive
//! Supersampling").
//!
//! Rays go through the four corners of each pixel, and the mean of the four is the provisional
//! colour of the pixel's square. When the corners' **contrast** exceeds the threshold, the square
//! is split into quadrants: five more rays (the edge midpoints and the centre), and each quadrant
//! is treated the same way, down to `max_depth` levels (squares of 2⁻ᵐᵃˣ pixel side). Each final
//! square becomes one film sample at its centre, with the mean of its corners as radiance and its
//! area as weight, so the box filter of radius ½ gives exactly Whitted's area-weighted average
//! and wider filters reconstruct the adaptive samples like any others.
//!
//! **Contrast** of four corners: the largest, over the R, G and B channels, of (max − min) of the
//! corner radiances clamped to [0, 1]. It is an absolute difference in display range: clamping
//! stops overexposed highlights (which all print as white) from forcing subdivision.
//!
//! **Sharing.** Every ray point lies on a lattice of 2^max_depth points per pixel side, so a point
//! has integer coordinates fixed by the image, not by the tile. Within a tile each point is traced
//! once and reused by every square that has it as a corner, including neighbouring pixels. At a
//! tile border the point is traced again by the neighbour tile and gives the same value (the ray
//! is a function of the position alone), so the image does not depend on tiling; only the ray
//! statistics grow by the border's re-traced points.
//!
//! **Samples per pixel** (the `samples` output variable) charges each traced point to the pixels
//! whose closed squares contain it, in equal shares (¼ at a pixel corner, ½ on a pixel edge, 1
//! inside), counting the points the pixel's own subdivision used. A flat region therefore costs
//! 1.0 per pixel, which is the method's overhead over one ray per pixel: an extra row and column.
//!
//! ```toml
//! [render]
//! adaptive = { threshold = 0.1, max_depth = 2 }
//! ```

use super::{AovAccumulator, RenderConfig, TileRect};
use crate::camera::Camera;
use crate::color::Rgb;
use crate::film::{PixelRecord, Sample};
use crate::integrator::{PrimaryHit, TraceCtx};
use crate::ray::Ray;
use crate::sampling::rng::mix_bits;
use crate::scene::Scene;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Deepest subdivision accepted: squares of 1/256 pixel.
pub const MAX_ADAPTIVE_DEPTH: u32 = 8;

/// The parameters of Whitted's adaptive supersampling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// Subdivide when the corners' contrast (see the module doc) exceeds this.
    pub threshold: f32,
    /// Most subdivision levels; 0 traces the corners only.
    pub max_depth: u32,
}

impl Default for Adaptive {
    fn default() -> Self {
        Adaptive {
            threshold: 0.1,
            max_depth: 2,
        }
    }
}

impl Adaptive {
    /// Checks the numbers, returning a sentence about the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.threshold >= 0.0 && self.threshold.is_finite()) {
            return Err(format!(
                "the adaptive threshold must be a finite number ≥ 0, found {}",
                self.threshold
            ));
        }
        if self.max_depth > MAX_ADAPTIVE_DEPTH {
            return Err(format!(
                "the adaptive max depth must be at most {MAX_ADAPTIVE_DEPTH}, found {}",
                self.max_depth
            ));
        }
        Ok(())
    }
}

/// The contrast of four corner radiances (see the module doc).
pub fn contrast(corners: &[Rgb; 4]) -> f32 {
    let mut worst = 0.0f32;
    for c in 0..3 {
        let v = corners.map(|l| l.to_array()[c].clamp(0.0, 1.0));
        let (lo, hi) = v
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        worst = worst.max(hi - lo);
    }
    worst
}

/// Hashes a lattice key (x << 32 | y) with the SplitMix finaliser. The std hasher (SipHash) guards
/// against adversarial keys, which lattice coordinates are not; this one made the classic scene's
/// adaptive render about 5 % faster.
#[derive(Default)]
struct LatticeHasher(u64);

impl Hasher for LatticeHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = mix_bits(self.0 ^ b as u64);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = mix_bits(self.0 ^ v);
    }
}

/// One traced lattice point.
#[derive(Clone, Copy)]
struct Point {
    l: Rgb,
    primary: PrimaryHit,
    rays: u32,
}

/// The cache key of lattice point (lx, ly).
#[inline]
fn key(lx: u32, ly: u32) -> u64 {
    (lx as u64) << 32 | ly as u64
}

/// Film position in pixels of lattice point (lx, ly) with `scale` points per pixel side.
#[inline]
fn lattice_position(lx: u32, ly: u32, scale: u32) -> (f32, f32) {
    let s = scale as f32;
    (lx as f32 / s, ly as f32 / s)
}

/// The camera ray through lattice point (lx, ly) of a `width`×`height` image.
#[inline]
fn lattice_ray(
    camera: &Camera,
    (lx, ly, scale): (u32, u32, u32),
    width: u32,
    height: u32,
    aspect: f32,
) -> Ray {
    let (fx, fy) = lattice_position(lx, ly, scale);
    camera.generate_ray(fx / width as f32, fy / height as f32, aspect)
}

/// The random-stream key of lattice point (lx, ly): a function of the point, which neighbouring
/// pixels and tiles share, so that every square having it as a corner sees the same radiance.
#[inline]
fn lattice_key(seed: u64, lx: u32, ly: u32, scale: u32) -> u64 {
    crate::sampling::rng::hash(&[seed, lx as u64, ly as u64, scale as u64])
}

/// The tile's lattice points and what it needs to trace new ones.
struct Lattice<'c, 'a> {
    ctx: &'c mut TraceCtx<'a>,
    /// Lattice points per pixel side, 2^max_depth.
    scale: u32,
    width: u32,
    height: u32,
    aspect: f32,
    cache: HashMap<u64, Point, BuildHasherDefault<LatticeHasher>>,
}

impl Lattice<'_, '_> {
    fn point(&mut self, lx: u32, ly: u32) -> Point {
        if let Some(p) = self.cache.get(&key(lx, ly)) {
            return *p;
        }
        let ray = lattice_ray(
            &self.ctx.scene.camera,
            (lx, ly, self.scale),
            self.width,
            self.height,
            self.aspect,
        );
        let before = self.ctx.stats.total();
        self.ctx
            .begin_sample(lattice_key(self.ctx.cfg.seed, lx, ly, self.scale));
        let (l, primary) = self.ctx.trace_camera_ray(&ray);
        let rays = (self.ctx.stats.total() - before).min(u32::MAX as u64) as u32;
        let p = Point { l, primary, rays };
        self.cache.insert(key(lx, ly), p);
        p
    }

    /// How many in-image pixels' closed squares contain lattice point (lx, ly).
    fn sharers(&self, lx: u32, ly: u32) -> u32 {
        let along = |l: u32, n: u32| -> u32 {
            if l % self.scale != 0 {
                1
            } else {
                let k = l / self.scale;
                u32::from(k > 0) + u32::from(k < n)
            }
        };
        along(lx, self.width) * along(ly, self.height)
    }
}

/// What one pixel's subdivision produced.
struct PixelWork {
    aov: AovAccumulator,
    used: Vec<(u32, u32)>,
}

/// Subdivides the square with top-left lattice corner (x0, y0) and side `size` lattice steps.
fn subdivide(
    lat: &mut Lattice<'_, '_>,
    adaptive: &Adaptive,
    (x0, y0, size): (u32, u32, u32),
    level: u32,
    sink: &mut dyn FnMut(Sample),
    work: &mut PixelWork,
) {
    let corners_at = [
        (x0, y0),
        (x0 + size, y0),
        (x0, y0 + size),
        (x0 + size, y0 + size),
    ];
    let corners = corners_at.map(|(x, y)| lat.point(x, y));
    work.used.extend_from_slice(&corners_at);
    let l = corners.map(|p| p.l);
    if level < adaptive.max_depth && contrast(&l) > adaptive.threshold {
        let half = size / 2;
        for (dx, dy) in [(0, 0), (half, 0), (0, half), (half, half)] {
            subdivide(
                lat,
                adaptive,
                (x0 + dx, y0 + dy, half),
                level + 1,
                sink,
                work,
            );
        }
        return;
    }
    let s = lat.scale as f32;
    let side = size as f32 / s;
    let area = side * side;
    sink(Sample {
        x: (x0 as f32 + 0.5 * size as f32) / s,
        y: (y0 as f32 + 0.5 * size as f32) / s,
        l: (l[0] + l[1] + l[2] + l[3]) * 0.25,
        weight: area,
    });
    for p in &corners {
        work.aov.add(&p.primary, 0.25 * area);
    }
}

/// A lattice for `cfg`'s image with an empty cache, and `adaptive` with its depth clamped.
fn lattice<'c, 'a>(
    ctx: &'c mut TraceCtx<'a>,
    cfg: &RenderConfig,
    adaptive: &Adaptive,
) -> (Lattice<'c, 'a>, Adaptive) {
    let max_depth = adaptive.max_depth.min(MAX_ADAPTIVE_DEPTH);
    let lat = Lattice {
        ctx,
        scale: 1 << max_depth,
        width: cfg.width,
        height: cfg.height,
        aspect: cfg.width as f32 / cfg.height as f32,
        cache: HashMap::default(),
    };
    (
        lat,
        Adaptive {
            max_depth,
            ..*adaptive
        },
    )
}

/// Traces `rect`'s pixels adaptively, handing each final square to `sink` as a sample; returns
/// the pixels' records in row-major order.
pub fn trace_rect(
    ctx: &mut TraceCtx<'_>,
    cfg: &RenderConfig,
    adaptive: &Adaptive,
    rect: TileRect,
    sink: &mut dyn FnMut(Sample),
) -> Vec<PixelRecord> {
    let (mut lat, adaptive) = lattice(ctx, cfg, adaptive);
    let mut records = Vec::with_capacity(rect.area());
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            let mut work = PixelWork {
                aov: AovAccumulator::default(),
                used: Vec::with_capacity(4),
            };
            let (s, size) = (lat.scale, lat.scale);
            subdivide(
                &mut lat,
                &adaptive,
                (x * s, y * s, size),
                0,
                sink,
                &mut work,
            );
            work.used.sort_unstable();
            work.used.dedup();
            let (mut samples, mut rays) = (0.0f64, 0.0f64);
            for &(lx, ly) in &work.used {
                let share = 1.0 / lat.sharers(lx, ly) as f64;
                samples += share;
                rays += share * lat.cache[&key(lx, ly)].rays as f64;
            }
            records.push(work.aov.finish(rays.round() as u32, samples as f32));
        }
    }
    records
}

/// One lattice point that a pixel's adaptive subdivision traced (see [`plan_pixel`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedPoint {
    /// Lattice coordinates, `scale` = 2^max_depth points per pixel side.
    pub lattice: (u32, u32),
    /// Film position in pixels.
    pub position: (f32, f32),
    /// The subdivision level that introduced the point: 0 for the pixel's corners, 1 for the
    /// edge midpoints and centre of the first split, and so on.
    pub level: u32,
    /// The point's share of the pixel: a quarter of the area of every final square it is a
    /// corner of. The weights of a pixel's points sum to 1, and under the box filter of radius
    /// ½ the pixel is Σ weight · radiance.
    pub weight: f32,
    /// The random-stream key the render traces the point with.
    pub key: u64,
    /// The camera ray through the point.
    pub ray: Ray,
}

/// Replays the adaptive subdivision of pixel (`x`, `y`) as [`trace_rect`] does it (tracing the
/// points to decide the splits), and returns the points it traced, by level then row then
/// column, with their weights.
pub fn plan_pixel(
    scene: &Scene,
    cfg: &RenderConfig,
    adaptive: &Adaptive,
    x: u32,
    y: u32,
) -> Vec<PlannedPoint> {
    let mut ctx = TraceCtx::new(scene, cfg);
    let (mut lat, adaptive) = lattice(&mut ctx, cfg, adaptive);
    let s = lat.scale;
    let mut squares = Vec::new();
    let mut work = PixelWork {
        aov: AovAccumulator::default(),
        used: Vec::new(),
    };
    subdivide(
        &mut lat,
        &adaptive,
        (x * s, y * s, s),
        0,
        &mut |sample| squares.push(sample),
        &mut work,
    );
    // Each final square is a sample at its centre with its area (a power of ¼) as weight: both
    // exact in f32, so the square's lattice corners follow exactly.
    let mut weights: Vec<((u32, u32), f32)> = Vec::new();
    for sq in &squares {
        let size = (sq.weight.sqrt() * s as f32).round() as u32;
        let x0 = (sq.x * s as f32 - 0.5 * size as f32).round() as u32;
        let y0 = (sq.y * s as f32 - 0.5 * size as f32).round() as u32;
        for corner in [
            (x0, y0),
            (x0 + size, y0),
            (x0, y0 + size),
            (x0 + size, y0 + size),
        ] {
            match weights.iter_mut().find(|(c, _)| *c == corner) {
                Some((_, w)) => *w += 0.25 * sq.weight,
                None => weights.push((corner, 0.25 * sq.weight)),
            }
        }
    }
    let level = |l: u32| adaptive.max_depth - l.trailing_zeros().min(adaptive.max_depth);
    let (width, height, aspect) = (lat.width, lat.height, lat.aspect);
    let mut points: Vec<PlannedPoint> = weights
        .into_iter()
        .map(|((lx, ly), weight)| PlannedPoint {
            lattice: (lx, ly),
            position: lattice_position(lx, ly, s),
            level: level(lx).max(level(ly)),
            weight,
            key: lattice_key(cfg.seed, lx, ly, s),
            ray: lattice_ray(&scene.camera, (lx, ly, s), width, height, aspect),
        })
        .collect();
    points.sort_by_key(|p| (p.level, p.lattice.1, p.lattice.0));
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contrast_is_the_largest_channel_range_in_display_range() {
        let flat = [Rgb::splat(0.3); 4];
        assert_eq!(contrast(&flat), 0.0);
        let edge = [
            Rgb::new(0.2, 0.5, 0.5),
            Rgb::new(0.2, 0.5, 0.5),
            Rgb::new(0.9, 0.5, 0.6),
            Rgb::new(0.2, 0.5, 0.5),
        ];
        assert!((contrast(&edge) - 0.7).abs() < 1e-6);
        // Two overexposed corners print alike, whatever their radiance.
        let bright = [
            Rgb::splat(5.0),
            Rgb::splat(50.0),
            Rgb::splat(5.0),
            Rgb::splat(5.0),
        ];
        assert_eq!(contrast(&bright), 0.0);
    }
}
