//! `whitted diff`: how two images differ, in numbers and optionally as a heat map.
//!
//! Both images are read as linear RGB (PNG is decoded from sRGB). The figures: root-mean-square
//! and largest absolute difference over all channels, PSNR for a peak of 1, and the fraction of
//! pixels differing by more than 1/255 and 8/255 in some channel (the last is the comparison rule
//! of the 6.837 suite). A heat map PNG shows the per-pixel largest channel difference.

use crate::args::DiffArgs;
use crate::output::{self, GrayImage, OutputOptions};
use crate::Failure;

pub(crate) fn run(args: &DiffArgs) -> Result<(), Failure> {
    let read = |p: &std::path::Path| output::read_rgb(p).map_err(|e| Failure::Input(e.to_string()));
    let (w, h, a) = read(&args.a)?;
    let (w2, h2, b) = read(&args.b)?;
    if (w, h) != (w2, h2) {
        return Err(Failure::Input(format!(
            "{} is {w}x{h} but {} is {w2}x{h2}; expected images of the same size",
            args.a.display(),
            args.b.display()
        )));
    }
    let n = (w * h) as usize;
    let mut per_pixel = Vec::with_capacity(n);
    let (mut sum_sq, mut max_abs) = (0.0f64, 0.0f32);
    for (pa, pb) in a.chunks_exact(3).zip(b.chunks_exact(3)) {
        let mut m = 0.0f32;
        for c in 0..3 {
            let d = (pa[c] - pb[c]).abs();
            let d = if d.is_nan() { f32::INFINITY } else { d };
            sum_sq += (d as f64) * (d as f64);
            m = m.max(d);
        }
        max_abs = max_abs.max(m);
        per_pixel.push(m);
    }
    let rmse = (sum_sq / (3 * n) as f64).sqrt();
    let frac = |t: f32| per_pixel.iter().filter(|&&d| d > t).count() as f64 / n as f64;
    let psnr = if rmse == 0.0 {
        f64::INFINITY
    } else {
        -20.0 * rmse.log10()
    };
    outln!("size            {w}x{h}")?;
    outln!("rmse            {rmse:.6}")?;
    outln!("max abs diff    {max_abs:.6}")?;
    outln!("psnr            {psnr:.2} dB")?;
    outln!("pixels > 1/255  {:.4}%", frac(1.0 / 255.0) * 100.0)?;
    outln!("pixels > 8/255  {:.4}%", frac(8.0 / 255.0) * 100.0)?;
    if let Some(map) = &args.heatmap {
        // Rays AOVs are drawn as heat maps normalised by their maximum; the same mapping serves
        // differences, so the largest difference is the bright end.
        let img = GrayImage {
            width: w,
            height: h,
            data: &per_pixel,
        };
        output::write_aov_gray(map, output::AovKind::Rays, &img, &OutputOptions::default())
            .map_err(|e| Failure::Other(e.to_string()))?;
    }
    if let Some(limit) = args.fail_above {
        if frac(8.0 / 255.0) > limit {
            return Err(Failure::Other(format!(
                "{:.4}% of pixels differ by more than 8/255, above the limit of {:.4}%",
                frac(8.0 / 255.0) * 100.0,
                limit * 100.0
            )));
        }
    }
    Ok(())
}
