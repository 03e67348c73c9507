//! The image writers and readers of `output.rs`, for callers outside the command line (the Python
//! package saves and previews images through these, so there is one implementation of each
//! format).
//!
//! Images are interleaved linear RGB `f32`, row 0 at the top, `width * height * 3` values.

use crate::output::{self, OutputOptions, RgbImage};
use std::path::Path;

/// Writes a linear RGB image to `path`; the extension chooses PNG (8-bit sRGB), EXR (half floats,
/// or 32-bit floats with `exr_float`) or PFM (32-bit floats). The write is atomic.
pub fn save_rgb(
    path: &Path,
    width: u32,
    height: u32,
    data: &[f32],
    exr_float: bool,
) -> Result<(), String> {
    let opts = OutputOptions {
        exr_precision: if exr_float {
            output::ExrPrecision::Float
        } else {
            output::ExrPrecision::Half
        },
        ..OutputOptions::default()
    };
    let img = RgbImage {
        width,
        height,
        data,
    };
    output::write_color(path, &img, &opts).map_err(|e| e.to_string())
}

/// Reads a PNG, EXR or PFM image as linear RGB: width, height and the samples.
pub fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<f32>), String> {
    output::read_rgb(path).map_err(|e| e.to_string())
}

/// The 8-bit sRGB PNG file that [`save_rgb`] would write, in memory.
pub fn png_bytes(width: u32, height: u32, data: &[f32]) -> Result<Vec<u8>, String> {
    output::png_bytes(&RgbImage {
        width,
        height,
        data,
    })
}

/// One linear value encoded with the exact sRGB curve, clamped to [0, 1] and rounded to 8 bits.
pub fn srgb8(x: f32) -> u8 {
    output::srgb8(x)
}
