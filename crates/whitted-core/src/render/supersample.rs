//! The pixel loop for a fixed number of samples per pixel: each pixel's samples come from the
//! [`PixelSampler`](crate::sampling::PixelSampler), one camera ray each, weight 1.

use super::{AovAccumulator, RenderConfig, TileRect};
use crate::film::{PixelRecord, Sample};
use crate::integrator::TraceCtx;

/// Traces every sample of `rect`'s pixels, handing each to `sink`; returns the pixels' records in
/// row-major order.
pub fn trace_rect(
    ctx: &mut TraceCtx<'_>,
    cfg: &RenderConfig,
    rect: TileRect,
    sink: &mut dyn FnMut(Sample),
) -> Vec<PixelRecord> {
    let camera = ctx.scene.camera;
    let aspect = cfg.width as f32 / cfg.height as f32;
    let (inv_w, inv_h) = (1.0 / cfg.width as f32, 1.0 / cfg.height as f32);
    let sampler = cfg.sampler;
    let mut records = Vec::with_capacity(rect.area());
    for y in rect.y0..rect.y1 {
        for x in rect.x0..rect.x1 {
            let before = ctx.stats.total();
            let mut aov = AovAccumulator::default();
            for sample_idx in 0..sampler.n_samples {
                let [u, v] = sampler.sample(cfg.seed, x, y, sample_idx);
                let (fx, fy) = (x as f32 + u, y as f32 + v);
                let ray = camera.generate_ray(fx * inv_w, fy * inv_h, aspect);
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
