//! The film: where samples become pixels.
//!
//! A sample is a film position (in pixels, (0, 0) the image's top-left corner) with the radiance
//! its camera ray brought back and a weight (1, or the area a sample stands for in adaptive
//! sampling). [`FilmTile::add_sample`] adds `weight·f(p − c)·L` and `weight·f(p − c)` to every
//! pixel `c` within the filter's support, so a tile's sums cover its own pixels plus a padding of
//! [`Filter::reach`] pixels on each side. The image is Σw·L / Σw.
//!
//! *Invariant:* merging tiles is addition, and it is exact. The sums are kept in 64-bit fixed
//! point ([`FIXED_POINT_ONE`] = 2³² units per unit of radiance·weight) and added with wrapping
//! integer addition, which is associative and commutative. So a pixel's sums are the same bits
//! whatever tiles its samples were traced in and in whatever order the tiles are merged (rayon,
//! Dask tree-reduce, or partial renders added later), and tile borders are invisible. Each
//! sample's contribution is rounded once to a multiple of 2⁻³² (≈ 2.3·10⁻¹⁰), far below what an
//! 8-bit, 16-bit or half-float output can show. Contributions are clamped to
//! ±[`MAX_SAMPLE_CONTRIBUTION`] (and NaN counts as 0), so a pixel of up to 2¹⁵ such samples
//! cannot overflow.

pub mod filter;
pub mod picture;

pub use filter::{Filter, FilterKind};
pub use picture::{filter_kernel, sample_pattern, Picture};

use crate::color::Rgb;
use crate::math::{floor, Vec3};
use crate::render::{AovSet, RayStats, TileRect};

/// Fixed-point units per unit of radiance·weight in the film sums: 2³².
pub const FIXED_POINT_ONE: f64 = 4_294_967_296.0;

/// Pixels per row a sample can reach: 2·⌈MAX_FILTER_RADIUS⌉ + 2, with room to spare.
const SPAN_CAPACITY: usize = 2 * filter::MAX_FILTER_RADIUS as usize + 2;

/// Largest |w·L| one sample adds to a pixel, so that sums cannot overflow.
pub const MAX_SAMPLE_CONTRIBUTION: f32 = 1.0e4;

/// One traced camera sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Film x in pixels, 0 at the left edge of the image.
    pub x: f32,
    /// Film y in pixels, 0 at the top edge of the image.
    pub y: f32,
    /// Radiance brought back by the camera ray (or, in adaptive sampling, the mean of a square's
    /// corners).
    pub l: Rgb,
    /// The sample's own weight: 1, or in adaptive sampling the area (in pixels²) it stands for.
    pub weight: f32,
}

/// What a pixel's own samples say besides colour: the output variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelRecord {
    /// Nearest first-hit distance among the pixel's samples (+∞ if all missed).
    pub depth: f32,
    /// Mean first-hit shading normal (zero for misses).
    pub normal: Vec3,
    /// Mean first-hit albedo.
    pub albedo: Rgb,
    /// Rays of all kinds traced for the pixel.
    pub rays: u32,
    /// Camera samples spent on the pixel (fractional in adaptive sampling, where a corner
    /// ray is shared by the pixels that meet there).
    pub samples: f32,
    /// Mean ambient occlusion at the first hits (1 for misses).
    pub ao: f32,
}

/// Quantises one contribution to fixed point.
#[inline]
fn to_fixed(v: f32) -> i64 {
    let v = if v.is_nan() {
        0.0
    } else {
        v.clamp(-MAX_SAMPLE_CONTRIBUTION, MAX_SAMPLE_CONTRIBUTION)
    };
    // Round half away from zero by truncating t ± ½: `f64::round` is a libm call on baseline
    // x86-64 (no SSE4.1), and this runs 4 times per sample and pixel reached.
    let t = v as f64 * FIXED_POINT_ONE;
    (t + 0.5f64.copysign(t)) as i64
}

/// A rectangle of film: the padded sums of the samples traced for `rect`, and the output
/// variables of `rect`'s pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmTile {
    /// The pixels whose samples were traced here.
    pub rect: TileRect,
    /// The pixels the sums cover: `rect` grown by the filter's reach, clipped to the image.
    pub padded: TileRect,
    /// Σ w·L per pixel of `padded`, row-major, in fixed point (see [`FIXED_POINT_ONE`]).
    pub weighted_sum: Vec<[i64; 3]>,
    /// Σ w per pixel of `padded`, in fixed point.
    pub weight_sum: Vec<i64>,
    /// Per-pixel first-hit distance over `rect`, when requested.
    pub depth: Vec<f32>,
    /// Per-pixel first-hit normal over `rect`, when requested.
    pub normal: Vec<Vec3>,
    /// Per-pixel first-hit albedo over `rect`, when requested.
    pub albedo: Vec<Rgb>,
    /// Per-pixel ray count over `rect`, when requested.
    pub rays: Vec<u32>,
    /// Per-pixel camera samples over `rect`, when requested.
    pub samples: Vec<f32>,
    /// Per-pixel first-hit ambient occlusion over `rect`, when requested.
    pub ao: Vec<f32>,
    /// Rays traced for this tile.
    pub stats: RayStats,
}

impl FilmTile {
    /// Empty sums over `padded` for the samples of `rect`; output variables come later through
    /// [`FilmTile::set_record`] (or [`FilmTile::merge`]).
    pub fn new(rect: TileRect, padded: TileRect, aovs: AovSet) -> FilmTile {
        let (n, m) = (padded.area(), rect.area());
        let sized = |on: bool| if on { m } else { 0 };
        FilmTile {
            rect,
            padded,
            weighted_sum: vec![[0; 3]; n],
            weight_sum: vec![0; n],
            depth: vec![f32::INFINITY; sized(aovs.depth)],
            normal: vec![Vec3::ZERO; sized(aovs.normal)],
            albedo: vec![Rgb::BLACK; sized(aovs.albedo)],
            rays: vec![0; sized(aovs.rays)],
            samples: vec![0.0; sized(aovs.samples)],
            ao: vec![1.0; sized(aovs.ao)],
            stats: RayStats::default(),
        }
    }

    /// A film covering the whole `width`×`height` image.
    pub fn whole_image(width: u32, height: u32, aovs: AovSet) -> FilmTile {
        let all = TileRect {
            x0: 0,
            y0: 0,
            x1: width,
            y1: height,
        };
        FilmTile::new(all, all, aovs)
    }

    /// Splats a sample through `filter` into every pixel of `padded` within its support.
    #[inline]
    pub fn add_sample(&mut self, filter: &Filter, s: &Sample) {
        let r = filter.radius();
        let p = self.padded;
        // Pixel j's centre is j + ½; the support test is −r ≤ x − (j + ½) < r.
        let span = |v: f32, lo: u32, hi: u32| -> (u32, u32) {
            let first = (floor(v - r - 0.5) + 1.0).max(lo as f32) as u32;
            let last = (floor(v + r - 0.5) + 1.0).clamp(lo as f32, hi as f32) as u32;
            (first, last)
        };
        let (x_first, x_end) = span(s.x, p.x0, p.x1);
        let (y_first, y_end) = span(s.y, p.y0, p.y1);
        let width = p.width() as usize;
        if x_end == x_first + 1 && y_end == y_first + 1 {
            // One pixel in the support (the default box of radius ½): the same weight as the loop
            // below would give, without its bookkeeping.
            let w =
                s.weight * filter.eval(s.x - (x_first as f32 + 0.5), s.y - (y_first as f32 + 0.5));
            if w != 0.0 {
                let idx = (y_first - p.y0) as usize * width + (x_first - p.x0) as usize;
                let sum = &mut self.weighted_sum[idx];
                for (acc, c) in sum.iter_mut().zip(s.l.to_array()) {
                    *acc = acc.wrapping_add(to_fixed(w * c));
                }
                self.weight_sum[idx] = self.weight_sum[idx].wrapping_add(to_fixed(w));
            }
            return;
        }
        // Separable filters: the 1-D factors once per column and row, not once per pixel. The
        // weight is the same f32 that `Filter::eval` computes.
        let mut fx = [0.0f32; SPAN_CAPACITY];
        let mut separable = x_end - x_first <= SPAN_CAPACITY as u32;
        if separable {
            for (i, px) in (x_first..x_end).enumerate() {
                match filter.separable_factor(s.x - (px as f32 + 0.5)) {
                    Some(f) => fx[i] = f,
                    None => {
                        separable = false;
                        break;
                    }
                }
            }
        }
        for py in y_first..y_end {
            let dy = s.y - (py as f32 + 0.5);
            let fy = if separable {
                filter.separable_factor(dy).unwrap_or(0.0)
            } else {
                0.0
            };
            for (i, px) in (x_first..x_end).enumerate() {
                let f = if separable {
                    (fx[i] * fy) * filter.norm()
                } else {
                    filter.eval(s.x - (px as f32 + 0.5), dy)
                };
                let w = s.weight * f;
                if w == 0.0 {
                    continue;
                }
                let idx = (py - p.y0) as usize * width + (px - p.x0) as usize;
                let sum = &mut self.weighted_sum[idx];
                for (acc, c) in sum.iter_mut().zip(s.l.to_array()) {
                    *acc = acc.wrapping_add(to_fixed(w * c));
                }
                self.weight_sum[idx] = self.weight_sum[idx].wrapping_add(to_fixed(w));
            }
        }
    }

    /// Stores the output variables of pixel `(x, y)` of `rect`.
    pub fn set_record(&mut self, x: u32, y: u32, rec: &PixelRecord) {
        let i =
            (y - self.rect.y0) as usize * self.rect.width() as usize + (x - self.rect.x0) as usize;
        if let Some(d) = self.depth.get_mut(i) {
            *d = rec.depth;
        }
        if let Some(d) = self.normal.get_mut(i) {
            *d = rec.normal;
        }
        if let Some(d) = self.albedo.get_mut(i) {
            *d = rec.albedo;
        }
        if let Some(d) = self.rays.get_mut(i) {
            *d = rec.rays;
        }
        if let Some(d) = self.samples.get_mut(i) {
            *d = rec.samples;
        }
        if let Some(d) = self.ao.get_mut(i) {
            *d = rec.ao;
        }
    }

    /// Adds `other`'s sums where its padded rectangle overlaps this one's, copies its output
    /// variables where its `rect` overlaps this `rect`, and adds its ray counts.
    pub fn merge(&mut self, other: &FilmTile) {
        let (a, b) = (self.padded, other.padded);
        for y in a.y0.max(b.y0)..a.y1.min(b.y1) {
            for x in a.x0.max(b.x0)..a.x1.min(b.x1) {
                let dst = (y - a.y0) as usize * a.width() as usize + (x - a.x0) as usize;
                let src = (y - b.y0) as usize * b.width() as usize + (x - b.x0) as usize;
                for c in 0..3 {
                    self.weighted_sum[dst][c] =
                        self.weighted_sum[dst][c].wrapping_add(other.weighted_sum[src][c]);
                }
                self.weight_sum[dst] = self.weight_sum[dst].wrapping_add(other.weight_sum[src]);
            }
        }
        let (a, b) = (self.rect, other.rect);
        for y in a.y0.max(b.y0)..a.y1.min(b.y1) {
            for x in a.x0.max(b.x0)..a.x1.min(b.x1) {
                let dst = (y - a.y0) as usize * a.width() as usize + (x - a.x0) as usize;
                let src = (y - b.y0) as usize * b.width() as usize + (x - b.x0) as usize;
                copy_at(&mut self.depth, &other.depth, dst, src);
                copy_at(&mut self.normal, &other.normal, dst, src);
                copy_at(&mut self.albedo, &other.albedo, dst, src);
                copy_at(&mut self.rays, &other.rays, dst, src);
                copy_at(&mut self.samples, &other.samples, dst, src);
                copy_at(&mut self.ao, &other.ao, dst, src);
            }
        }
        self.stats = self.stats.add(&other.stats);
    }

    /// Σw·L / Σw over `padded`, row-major; black where no sample has positive total weight.
    pub fn develop(&self) -> Vec<Rgb> {
        self.weighted_sum
            .iter()
            .zip(&self.weight_sum)
            .map(|(sum, &w)| {
                if w > 0 {
                    let inv = 1.0 / w as f64;
                    Rgb::new(
                        (sum[0] as f64 * inv) as f32,
                        (sum[1] as f64 * inv) as f32,
                        (sum[2] as f64 * inv) as f32,
                    )
                } else {
                    Rgb::BLACK
                }
            })
            .collect()
    }
}

fn copy_at<T: Copy>(dst: &mut [T], src: &[T], d: usize, s: usize) {
    if let (Some(to), Some(from)) = (dst.get_mut(d), src.get(s)) {
        *to = *from;
    }
}

/// Reconstructs a `width`×`height` image from `samples` with `filter`: the same samples can be
/// developed with any filter, which is how `whitted compare-aa` compares them.
pub fn reconstruct(samples: &[Sample], filter: &Filter, width: u32, height: u32) -> Vec<Rgb> {
    let mut film = FilmTile::whole_image(width, height, AovSet::default());
    for s in samples {
        film.add_sample(filter, s);
    }
    film.develop()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::rng::Pcg32;

    fn random_samples(n: usize, width: u32, height: u32) -> Vec<Sample> {
        let mut rng = Pcg32::new(5, 5);
        (0..n)
            .map(|_| Sample {
                x: rng.next_f32() * width as f32,
                y: rng.next_f32() * height as f32,
                l: Rgb::new(rng.next_f32(), rng.next_f32() * 3.0, rng.next_f32() * 0.01),
                weight: 1.0,
            })
            .collect()
    }

    #[test]
    fn box_of_radius_half_is_the_plain_per_pixel_average() {
        let (w, h) = (7, 5);
        let samples = random_samples(2000, w, h);
        let image = reconstruct(&samples, &Filter::default(), w, h);
        for y in 0..h {
            for x in 0..w {
                let mine: Vec<&Sample> = samples
                    .iter()
                    .filter(|s| s.x.floor() as u32 == x && s.y.floor() as u32 == y)
                    .collect();
                let mean = mine.iter().fold(Rgb::BLACK, |a, s| a + s.l) / mine.len() as f32;
                let got = image[(y * w + x) as usize];
                for (g, m) in got.to_array().into_iter().zip(mean.to_array()) {
                    // Fixed-point rounding: at most 2⁻³² per sample, relative 1e-6 in f32.
                    assert!(
                        (g - m).abs() <= 1e-6 * m.abs().max(1e-3),
                        "({x}, {y}): {g} vs {m}"
                    );
                }
            }
        }
    }

    #[test]
    fn merging_is_exact_whatever_the_split_and_order() {
        let (w, h) = (9, 9);
        let samples = random_samples(3000, w, h);
        let filter = Filter::with_default_radius(FilterKind::Mitchell);
        let mut whole = FilmTile::whole_image(w, h, AovSet::default());
        for s in &samples {
            whole.add_sample(&filter, s);
        }
        // Four padded quadrants, each with the samples of its own pixels, merged in reverse.
        let mut parts = Vec::new();
        for (x0, x1, y0, y1) in [(0, 4, 0, 5), (4, 9, 0, 5), (0, 4, 5, 9), (4, 9, 5, 9)] {
            let rect = TileRect { x0, y0, x1, y1 };
            let padded = rect.grown(filter.reach(), w, h);
            let mut t = FilmTile::new(rect, padded, AovSet::default());
            for s in samples
                .iter()
                .filter(|s| (x0..x1).contains(&(s.x as u32)) && (y0..y1).contains(&(s.y as u32)))
            {
                t.add_sample(&filter, s);
            }
            parts.push(t);
        }
        let mut merged = FilmTile::whole_image(w, h, AovSet::default());
        for t in parts.iter().rev() {
            merged.merge(t);
        }
        assert_eq!(merged.weighted_sum, whole.weighted_sum);
        assert_eq!(merged.weight_sum, whole.weight_sum);
    }
}
