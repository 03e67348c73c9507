//! Images the way the 6.837 course wrote them: 8 bits per channel, each channel clamped to
//! [0, 1] and scaled by 255 (truncated, as the course's `ClampColorComponent`), with no sRGB
//! curve; as uncompressed 24-bit TGA (origin bottom-left, the course's `Image::SaveTGA`) or PNG
//! (top row first), chosen by the extension. Files are written atomically by `output.rs`.

use crate::output::{encode_png, write_atomic, write_bytes, OutputError};
use image::ExtendedColorType;
use std::path::Path;

/// The course's quantisation of one channel: clamp to [0, 1], scale by 255, truncate.
pub(crate) fn course8(x: f32) -> u8 {
    if x.is_nan() {
        return 0;
    }
    // The clamp bounds the product to [0, 255], so the cast cannot wrap.
    (x.clamp(0.0, 1.0) * 255.0) as u8
}

/// The bytes of an uncompressed 24-bit TGA of `width` × `height` pixels, whose interleaved
/// 8-bit RGB samples `rgb` are given top row first.
pub(crate) fn encode_tga(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, String> {
    if width == 0 || height == 0 || width > u16::MAX as u32 || height > u16::MAX as u32 {
        return Err(format!(
            "a TGA image is 1 to 65535 pixels per side, not {width}x{height}"
        ));
    }
    let row = width as usize * 3;
    if rgb.len() != row * height as usize {
        return Err("internal error: TGA sample buffer has the wrong size".into());
    }
    let mut out = Vec::with_capacity(18 + rgb.len());
    // Header: no id, no colour map, type 2 (uncompressed true colour), origin (0, 0), 24 bits,
    // descriptor 0 (rows stored bottom to top).
    out.extend_from_slice(&[0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
    out.extend_from_slice(&(width as u16).to_le_bytes());
    out.extend_from_slice(&(height as u16).to_le_bytes());
    out.extend_from_slice(&[24, 0]);
    for y in (0..height as usize).rev() {
        for px in rgb[y * row..(y + 1) * row].chunks_exact(3) {
            out.extend_from_slice(&[px[2], px[1], px[0]]);
        }
    }
    Ok(out)
}

/// Writes linear RGB (`data`, interleaved, top row first) as the course did, to a `.tga` or
/// `.png` file.
pub(crate) fn write_course_image(
    path: &Path,
    width: u32,
    height: u32,
    data: &[f32],
) -> Result<(), OutputError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let samples: Vec<u8> = data.iter().map(|&v| course8(v)).collect();
    match ext.as_deref() {
        Some("tga") => write_atomic(path, |w| {
            let bytes = encode_tga(width, height, &samples)?;
            write_bytes(w, &bytes)
        }),
        Some("png") => write_atomic(path, |w| {
            let bytes = encode_png(&samples, width, height, ExtendedColorType::Rgb8, false)?;
            write_bytes(w, &bytes)
        }),
        _ => write_atomic(path, |_| {
            Err("unknown image extension; the 6837 command writes .tga or .png".into())
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn course_quantisation_clamps_and_truncates() {
        assert_eq!(course8(-0.5), 0);
        assert_eq!(course8(0.5), 127);
        assert_eq!(course8(1.0), 255);
        assert_eq!(course8(7.0), 255);
        assert_eq!(course8(f32::NAN), 0);
    }

    #[test]
    fn tga_header_and_rows_bottom_up_in_bgr() {
        // 2×2: top row red, green; bottom row blue, white.
        let rgb = [255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255];
        let tga = encode_tga(2, 2, &rgb).unwrap();
        assert_eq!(tga.len(), 18 + 12);
        assert_eq!(tga[2], 2);
        assert_eq!(&tga[12..16], &[2, 0, 2, 0]);
        assert_eq!((tga[16], tga[17]), (24, 0));
        // First stored row is the bottom one: blue, then white, as BGR.
        assert_eq!(&tga[18..24], &[255, 0, 0, 255, 255, 255]);
        assert_eq!(&tga[24..30], &[0, 0, 255, 0, 255, 0]);
    }

    #[test]
    fn tga_rejects_wrong_sizes() {
        assert!(encode_tga(0, 2, &[]).is_err());
        assert!(encode_tga(2, 2, &[0; 11]).is_err());
    }
}
