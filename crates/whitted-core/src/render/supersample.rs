//! The pixel loop for a fixed number of samples per pixel: each pixel's samples come from the
//! [`PixelSampler`](crate::sampling::PixelSampler), one camera ray each, weight 1.

use super::{AovAccumulator, RenderConfig, TileRect};
use crate::camera::Camera;
use crate::film::{PixelRecord, Sample};
use crate::integrator::TraceCtx;
use crate::ray::Ray;
use crate::sampling::rng::hash;

/// Traces every sample of `rect`'s pixels, handing each to `sink`; returns the pixels' records in
/// row-major order.
pub fn trace_rect(
    ctx: &mut TraceCtx<'_>,
    cfg: &RenderConfig,
    rect: TileRect,
    sink: &mut dyn FnMut(Sample),
) -> Vec<PixelRecord> {
    let camera = ctx.scene.camera;
    let sampler = cfg.sampler;
    let mut records = Vec::with_capacity(rect.area());
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            let before = ctx.stats.total();
            let mut aov = AovAccumulator::default();
            for sample_idx in 0..sampler.n_samples {
                let (fx, fy) = sample_position(cfg, x, y, sample_idx);
                let ray = camera_ray(&camera, cfg, fx, fy);
                ctx.begin_sample(sample_key(cfg.seed, x, y, sample_idx));
                let (l, primary) = ctx.trace_camera_ray(&ray);
                sink(Sample {
                    x: fx,
                    y: fy,
                    l,
                    weight: 1.0,
                });
                aov.add(&primary, 1.0);
            }
            let rays = (ctx.stats.total() - before).min(u32::MAX as u64) as u32;
            records.push(aov.finish(rays, sampler.n_samples as f32));
        }
    }
    records
}

/// The camera ray through film position (`fx`, `fy`), in pixels, as the fixed-count render
/// traces it. The ray tree's recording calls this too, so that its rays are the rendered ones bit
/// for bit (it used to divide by the image size where the render multiplies by the reciprocal,
/// and camera rays differed in the last bit).
#[inline(always)]
pub(crate) fn camera_ray(camera: &Camera, cfg: &RenderConfig, fx: f32, fy: f32) -> Ray {
    let aspect = cfg.width as f32 / cfg.height as f32;
    let (inv_w, inv_h) = (1.0 / cfg.width as f32, 1.0 / cfg.height as f32);
    camera.generate_ray(fx * inv_w, fy * inv_h, aspect)
}

/// The random-stream key of sample `sample_idx` of pixel (`x`, `y`): area-light and ambient-
/// occlusion samples of the camera sample are drawn from streams derived from it.
#[inline]
pub(crate) fn sample_key(seed: u64, x: u32, y: u32, sample_idx: u32) -> u64 {
    hash(&[seed, x as u64, y as u64, sample_idx as u64])
}

/// Film position in pixels of sample `sample_idx` of pixel (`x`, `y`), as the render places it.
/// Always inlined: with a second caller (the ray tree's) it stayed out of line, and the call per
/// sample cost the classic scene 1.2 % more instructions.
#[inline(always)]
pub(crate) fn sample_position(cfg: &RenderConfig, x: u32, y: u32, sample_idx: u32) -> (f32, f32) {
    let [u, v] = cfg.sampler.sample(cfg.seed, x, y, sample_idx);
    (film_coord(x, u), film_coord(y, v))
}

/// Film coordinate `p + u` of an offset `u` in [0, 1) within pixel `p`, kept inside the pixel.
///
/// In f32, `p + u` rounds to `p + 1` when `u` is within half an ulp of `p` below 1 (u ≥ 1 − 2⁻¹⁷
/// at p = 128, more often the larger `p`). Such a sample would fall into the next pixel, which
/// lies in a tile's padded sums only if it is in the same tile or the filter reaches that far:
/// with the box filter (reach 0) the sample was kept or dropped depending on where the tile
/// borders fell, so the image depended on the tile size (3 pixels of 640×360 at 16 spp).
/// Clamping to the largest f32 below `p + 1` keeps every sample in its own pixel.
#[inline]
fn film_coord(p: u32, u: f32) -> f32 {
    let c = p as f32 + u;
    let end = (p + 1) as f32;
    if c < end {
        c
    } else {
        f32::from_bits(end.to_bits() - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::film_coord;

    #[test]
    fn samples_stay_inside_their_pixel_in_f32() {
        let below_one = f32::from_bits(1.0f32.to_bits() - 1);
        for p in [0u32, 1, 127, 128, 639, 1919, 4095, 32767] {
            for u in [0.0, 0.5, 0.999_99, below_one] {
                let c = film_coord(p, u);
                assert!(c >= p as f32 && c < (p + 1) as f32, "p = {p}, u = {u}: {c}");
                assert_eq!(c.floor() as u32, p);
            }
        }
        // Untouched where f32 is exact enough.
        assert_eq!(film_coord(3, 0.25), 3.25);
    }
}
