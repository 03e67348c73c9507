//! Reading pictures for image textures and environment maps: PNG and JPEG through the `image`
//! crate, OpenEXR through the `exr` crate, into linear RGB texels for
//! [`whitted_core::MipMap`].
//!
//! - 8-bit images are sRGB-encoded unless the scene says otherwise; each code is decoded through
//!   a 256-entry table of the exact IEC 61966-2-1 curve ([`whitted_core::texture::image::srgb8_table`]).
//!   16-bit images use the same curve evaluated per value. Grey and palette images become grey
//!   and RGB; alpha is ignored.
//! - EXR files hold linear values and are taken as they are (the first layer's R, G and B; a
//!   missing channel is an error). Negative values, which some HDR tools leave from filtering,
//!   are clamped to 0; NaN or infinite values are an error.
//!
//! Errors are sentences without a location: the caller knows which line named the file.

use std::path::Path;
use whitted_core::texture::image::{srgb8_table, srgb_to_linear};
use whitted_core::{MipMap, Rgb};

/// Largest picture file read, so that a wrong path to a huge file fails fast.
pub const MAX_IMAGE_FILE_BYTES: u64 = 1 << 30;

/// Whether integer-valued pictures hold sRGB-encoded or linear values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Encoding {
    /// The sRGB transfer curve (photographs, paintings: colour textures).
    Srgb,
    /// Values as they are, divided by the largest code (data such as masks).
    Linear,
}

/// Reads the picture at `path` into linear texels, row 0 at the top.
pub fn load_image(path: &Path, encoding: Encoding) -> Result<(usize, usize, Vec<Rgb>), String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read the file: {e}"))?;
    if meta.is_dir() {
        return Err("is a directory; expected a PNG, JPEG or EXR picture".into());
    }
    if meta.len() > MAX_IMAGE_FILE_BYTES {
        return Err(format!(
            "the file is {} bytes; expected at most {MAX_IMAGE_FILE_BYTES}",
            meta.len()
        ));
    }
    let is_exr = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
    if is_exr {
        load_exr(path)
    } else {
        load_integer_image(path, encoding)
    }
}

/// [`load_image`] into a mipmap.
pub fn load_mipmap(path: &Path, encoding: Encoding) -> Result<MipMap, String> {
    let (w, h, texels) = load_image(path, encoding)?;
    MipMap::new(w, h, texels)
}

/// Refuses a `width`×`height` picture whose texels, `bytes_per_texel` at the peak of loading
/// it, cannot fit in the memory this process may still take, with the figures.
fn check_memory(width: u64, height: u64, bytes_per_texel: u64) -> Result<(), String> {
    check_memory_against(width, height, bytes_per_texel, crate::memory::available())
}

/// [`check_memory`] against `available` bytes (`None`: unknown, and nothing is refused).
fn check_memory_against(
    width: u64,
    height: u64,
    bytes_per_texel: u64,
    available: Option<u64>,
) -> Result<(), String> {
    use crate::memory::size_text;
    let need = width * height * bytes_per_texel;
    match available {
        Some(have) if need > have => Err(format!(
            "the picture is {width}x{height}: loading it as a texture takes about {} of memory \
             ({bytes_per_texel} bytes per texel), but {} are available",
            size_text(need),
            size_text(have)
        )),
        _ => Ok(()),
    }
}

fn load_integer_image(path: &Path, encoding: Encoding) -> Result<(usize, usize, Vec<Rgb>), String> {
    let mut reader = ::image::ImageReader::open(path)
        .map_err(|e| format!("cannot read the file: {e}"))?
        .with_guessed_format()
        .map_err(|e| format!("cannot read the file: {e}"))?;
    if reader.format().is_none() {
        return Err("is not a PNG, JPEG or EXR picture (unrecognised contents)".into());
    }
    // The `image` crate's own limit (512 MiB decoded) refused pictures that are common as
    // textures, such as NASA's 21600×10800 Blue Marble, with "Memory limit exceeded". The header
    // says what decoding takes; that is checked against the memory left instead. At the peak
    // the decoded picture, its RGB copy (`to_rgb8`, `to_rgb16`: at most 6 bytes) and the linear
    // texels are held at once; the mipmap built afterwards takes 16 bytes a texel.
    reader.no_limits();
    let decoder = reader
        .into_decoder()
        .map_err(|e| format!("cannot decode the picture: {e}"))?;
    let (w, h) = ::image::ImageDecoder::dimensions(&decoder);
    let decoded = u64::from(::image::ImageDecoder::color_type(&decoder).bytes_per_pixel());
    let texel = std::mem::size_of::<Rgb>() as u64;
    check_memory(
        u64::from(w),
        u64::from(h),
        (decoded + 6 + texel).max(texel * 4 / 3),
    )?;
    // Decoded by the decoder whose header was read, without opening the file again.
    let img = ::image::DynamicImage::from_decoder(decoder)
        .map_err(|e| format!("cannot decode the picture: {e}"))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    use ::image::ColorType as C;
    let sixteen = matches!(img.color(), C::L16 | C::La16 | C::Rgb16 | C::Rgba16);
    let texels = if sixteen {
        let decode = |c: u16| {
            let x = c as f64 / 65535.0;
            match encoding {
                Encoding::Srgb => srgb_to_linear(x) as f32,
                Encoding::Linear => x as f32,
            }
        };
        img.to_rgb16()
            .pixels()
            .map(|p| Rgb::new(decode(p.0[0]), decode(p.0[1]), decode(p.0[2])))
            .collect()
    } else {
        let table = match encoding {
            Encoding::Srgb => srgb8_table(),
            Encoding::Linear => std::array::from_fn(|i| i as f32 / 255.0),
        };
        img.to_rgb8()
            .pixels()
            .map(|p| {
                Rgb::new(
                    table[p.0[0] as usize],
                    table[p.0[1] as usize],
                    table[p.0[2] as usize],
                )
            })
            .collect()
    };
    Ok((w, h, texels))
}

fn load_exr(path: &Path) -> Result<(usize, usize, Vec<Rgb>), String> {
    use exr::prelude::*;
    // The texels are allocated from the header's size: checked first, as for PNG and JPEG (the
    // texels, then the mipmap's 16 bytes a texel).
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| format!("cannot read the EXR picture: {e}"))?;
    if let Some(header) = meta.headers.first() {
        let size = header.layer_size;
        let texel = std::mem::size_of::<Rgb>() as u64;
        check_memory(size.width() as u64, size.height() as u64, texel * 4 / 3)?;
    }
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| {
            (
                resolution.width(),
                vec![Rgb::BLACK; resolution.width() * resolution.height()],
            )
        },
        |(w, texels): &mut (usize, Vec<Rgb>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            texels[pos.y() * *w + pos.x()] = Rgb::new(r, g, b);
        },
    )
    .map_err(|e| format!("cannot read the EXR picture: {e}"))?;
    let size = image.layer_data.size;
    let (_, mut texels) = image.layer_data.channel_data.pixels;
    for (i, t) in texels.iter_mut().enumerate() {
        if !t.is_finite() {
            return Err(format!(
                "pixel ({}, {}) is NaN or infinite",
                i % size.width(),
                i / size.width()
            ));
        }
        *t = Rgb::new(t.r.max(0.0), t.g.max(0.0), t.b.max(0.0));
    }
    Ok((size.width(), size.height(), texels))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_bit_png_codes_decode_through_the_srgb_curve_or_as_linear() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        // 2×1: (0, 128, 255) then (10, 188, 64).
        let img = ::image::RgbImage::from_raw(2, 1, vec![0, 128, 255, 10, 188, 64]).unwrap();
        img.save(&path).unwrap();
        let (w, h, t) = load_image(&path, Encoding::Srgb).unwrap();
        assert_eq!((w, h), (2, 1));
        let table = srgb8_table();
        assert_eq!(t[0], Rgb::new(0.0, table[128], 1.0));
        assert_eq!(t[1], Rgb::new(table[10], table[188], table[64]));
        assert!((t[0].g - 0.215_860_5).abs() < 1e-6);
        let (_, _, t) = load_image(&path, Encoding::Linear).unwrap();
        assert_eq!(t[0], Rgb::new(0.0, 128.0 / 255.0, 1.0));
    }

    #[test]
    fn a_picture_that_cannot_fit_is_refused_by_its_header() {
        let msg = check_memory_against(21600, 10800, 21, Some(4_000_000_000)).unwrap_err();
        assert_eq!(
            msg,
            "the picture is 21600x10800: loading it as a texture takes about 4.9 GB of memory \
             (21 bytes per texel), but 4.0 GB are available"
        );
        assert!(check_memory_against(21600, 10800, 21, Some(5_000_000_000)).is_ok());
        assert!(check_memory_against(21600, 10800, 21, None).is_ok());
        // Through the loader: a PNG whose header claims 100000×100000 (and whose data is a few
        // rows) is refused before anything is allocated for it, where the memory is known.
        let Some(have) = crate::memory::available() else {
            return;
        };
        if have >= 100_000 * 100_000 * 21 {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bomb.png");
        let chunk = |kind: &[u8], data: &[u8]| {
            let mut c = (data.len() as u32).to_be_bytes().to_vec();
            c.extend_from_slice(kind);
            c.extend_from_slice(data);
            let mut crc = flate2::Crc::new();
            crc.update(kind);
            crc.update(data);
            c.extend_from_slice(&crc.sum().to_be_bytes());
            c
        };
        let mut ihdr = Vec::new();
        ihdr.extend_from_slice(&100_000u32.to_be_bytes());
        ihdr.extend_from_slice(&100_000u32.to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        png.extend(chunk(b"IHDR", &ihdr));
        png.extend(chunk(
            b"IDAT",
            &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
        ));
        png.extend(chunk(b"IEND", &[]));
        std::fs::write(&path, png).unwrap();
        let err = load_image(&path, Encoding::Srgb).unwrap_err();
        assert!(err.starts_with("the picture is 100000x100000"), "{err}");
    }

    #[test]
    fn exr_values_are_linear_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.exr");
        let px = [(0.25f32, 2.0f32, 7.5f32), (0.0, 1.0, -0.5)];
        exr::prelude::write_rgb_file(&path, 2, 1, |x, _| px[x]).unwrap();
        let (w, h, t) = load_image(&path, Encoding::Srgb).unwrap();
        assert_eq!((w, h), (2, 1));
        assert_eq!(t[0], Rgb::new(0.25, 2.0, 7.5));
        // Negative values are clamped to 0.
        assert_eq!(t[1], Rgb::new(0.0, 1.0, 0.0));
    }

    #[test]
    fn missing_corrupt_and_foreign_files_are_refused_with_a_reason() {
        let dir = tempfile::tempdir().unwrap();
        let missing = load_image(&dir.path().join("nope.png"), Encoding::Srgb).unwrap_err();
        assert!(missing.contains("cannot read the file"), "{missing}");
        let corrupt = dir.path().join("bad.png");
        let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
        bytes.extend_from_slice(&[0u8; 40]);
        std::fs::write(&corrupt, bytes).unwrap();
        let e = load_image(&corrupt, Encoding::Srgb).unwrap_err();
        assert!(e.contains("cannot decode"), "{e}");
        // A file whose name claims PNG is decoded as one; without a known name or signature the
        // format cannot be told.
        let text = dir.path().join("notes.png");
        std::fs::write(&text, "hello, not a picture").unwrap();
        let e = load_image(&text, Encoding::Srgb).unwrap_err();
        assert!(e.contains("Invalid PNG signature"), "{e}");
        let text = dir.path().join("notes.txt");
        std::fs::write(&text, "hello, not a picture").unwrap();
        let e = load_image(&text, Encoding::Srgb).unwrap_err();
        assert!(e.contains("not a PNG, JPEG or EXR"), "{e}");
        let bad_exr = dir.path().join("bad.exr");
        std::fs::write(&bad_exr, "not an exr").unwrap();
        let e = load_image(&bad_exr, Encoding::Srgb).unwrap_err();
        assert!(e.contains("cannot read the EXR"), "{e}");
    }
}
