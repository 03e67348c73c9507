//! Image file output (and read-back) for the `whitted` command line.
//!
//! This is the only place in the workspace that writes image files. It turns
//! the renderer's linear floating-point buffers into PNG, OpenEXR or PFM files
//! and reads such files back for tests and for `whitted diff`.
//!
//! Invariants every writer keeps:
//!
//! * **Atomic output.** A writer encodes into a temporary file in the same
//!   directory as the target (named `.{filename}.tmp-{pid}-{counter}`),
//!   flushes and fsyncs it, and only then renames it over the target. If
//!   anything fails, the temporary file is removed and the target is left
//!   exactly as it was: an old file keeps its old content and a missing file
//!   stays missing. A reader therefore never sees a half-written image.
//! * **Exact sRGB curve.** Colour PNGs use the piecewise IEC 61966-2-1 curve
//!   (linear segment below 0.0031308, 2.4 power above), not a 2.2 gamma
//!   approximation, and reading decodes with its exact inverse.
//! * **No panics on bad input.** Empty images, buffers whose length does not
//!   match the dimensions, and malformed files are reported as
//!   [`OutputError`]s naming the file and the problem.
//! * **Floating-point formats are raw.** EXR and PFM store the values as
//!   given, including NaN and infinities; only PNG clamps and quantises.

use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Cursor, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use exr::prelude::traits::{ReadChannels as _, ReadLayers as _};
use exr::prelude::{f16, Encoding, Image, SpecificChannels, Vec2, WritableImage};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};

/// A linear RGB image borrowed from the renderer.
///
/// Row 0 is the top row and pixels are interleaved `r, g, b` as `f32`, so
/// `data.len()` must equal `width * height * 3`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RgbImage<'a> {
    /// Width in pixels; must be non-zero.
    pub(crate) width: u32,
    /// Height in pixels; must be non-zero.
    pub(crate) height: u32,
    /// Interleaved linear RGB samples, top row first.
    pub(crate) data: &'a [f32],
}

/// A one-channel floating-point image (depth, ray counts, ...).
///
/// Row 0 is the top row, so `data.len()` must equal `width * height`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GrayImage<'a> {
    /// Width in pixels; must be non-zero.
    pub(crate) width: u32,
    /// Height in pixels; must be non-zero.
    pub(crate) height: u32,
    /// One sample per pixel, top row first.
    pub(crate) data: &'a [f32],
}

/// Bits per channel used when writing PNG files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum PngDepth {
    /// 8 bits per channel, the usual choice for viewing.
    #[default]
    Eight,
    /// 16 bits per channel, for less banding in smooth gradients.
    Sixteen,
}

/// Sample precision used when writing OpenEXR files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum ExrPrecision {
    /// 16-bit half floats, the usual choice for colour.
    #[default]
    Half,
    /// 32-bit floats, lossless with respect to the renderer's buffers.
    Float,
}

/// Encoding choices shared by all writers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct OutputOptions {
    /// Bit depth of PNG output (default: 8 bits).
    pub(crate) png_depth: PngDepth,
    /// Sample type of EXR output (default: half floats).
    pub(crate) exr_precision: ExrPrecision,
}

/// A supported image file format, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ImageFormat {
    /// Portable Network Graphics, display-referred and quantised.
    Png,
    /// OpenEXR, linear floating point.
    Exr,
    /// Portable Float Map, linear 32-bit floating point.
    Pfm,
}

impl ImageFormat {
    /// Chooses the format from the extension of `path`, ignoring case.
    ///
    /// A missing or unknown extension is an error that names the path and
    /// lists the supported extensions.
    pub(crate) fn from_path(path: &Path) -> Result<ImageFormat, OutputError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("exr") => Ok(ImageFormat::Exr),
            Some("pfm") => Ok(ImageFormat::Pfm),
            Some(other) => Err(OutputError::new(
                Action::Format,
                path,
                format!("unknown extension \".{other}\" (supported: .png, .exr, .pfm)"),
            )),
            None => Err(OutputError::new(
                Action::Format,
                path,
                "the file name has no extension (supported: .png, .exr, .pfm)",
            )),
        }
    }
}

/// The kind of an arbitrary output variable (AOV), which decides how it is
/// encoded in each format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum AovKind {
    /// Hit distance per pixel; misses are `+inf`. Written with
    /// [`write_aov_gray`].
    Depth,
    /// Shading normal per pixel, components in `[-1, 1]`. Written with
    /// [`write_aov_rgb`].
    Normal,
    /// Linear surface albedo per pixel. Written with [`write_aov_rgb`].
    Albedo,
    /// Number of rays traced per pixel. Written with [`write_aov_gray`].
    Rays,
    /// Ambient occlusion per pixel, in `[0, 1]`. Written with [`write_aov_gray`].
    Occlusion,
}

impl AovKind {
    /// Returns the lower-case name used in error messages.
    fn name(self) -> &'static str {
        match self {
            AovKind::Depth => "depth",
            AovKind::Normal => "normal",
            AovKind::Albedo => "albedo",
            AovKind::Rays => "rays",
            AovKind::Occlusion => "ao",
        }
    }
}

/// What an [`OutputError`] was trying to do, which sets the first words of
/// its message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Action {
    Write,
    Read,
    Format,
}

/// An image could not be written, read or recognised.
///
/// The message is complete on its own: it names the file and says what went
/// wrong, for example `cannot write /x/y.png: directory /x does not exist`.
/// Because the underlying cause is already part of the message, `source()`
/// returns `None`, so printing the error chain does not repeat it.
#[derive(Debug)]
pub(crate) struct OutputError {
    action: Action,
    path: PathBuf,
    reason: String,
}

impl OutputError {
    /// Builds an error about `path`.
    fn new(action: Action, path: &Path, reason: impl Into<String>) -> OutputError {
        OutputError {
            action,
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// Builds an error about writing `path`.
    fn write(path: &Path, reason: impl Into<String>) -> OutputError {
        OutputError::new(Action::Write, path, reason)
    }

    /// Builds an error about reading `path`.
    fn read(path: &Path, reason: impl Into<String>) -> OutputError {
        OutputError::new(Action::Read, path, reason)
    }

    /// Returns the file the error is about.
    #[cfg(test)]
    fn path(&self) -> &Path {
        &self.path
    }
}

impl fmt::Display for OutputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verb = match self.action {
            Action::Write => "cannot write",
            Action::Read => "cannot read",
            Action::Format => "cannot choose an image format for",
        };
        write!(f, "{verb} {}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for OutputError {}

/// Converts one linear value to the sRGB transfer curve (IEC 61966-2-1).
///
/// Uses the exact piecewise definition: `12.92 * x` for `x <= 0.0031308`,
/// otherwise `1.055 * x^(1/2.4) - 0.055`. No clamping is done here.
pub(crate) fn linear_to_srgb(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Converts one sRGB-encoded value back to linear, the exact inverse of
/// [`linear_to_srgb`]: `x / 12.92` for `x <= 0.04045`, otherwise
/// `((x + 0.055) / 1.055)^2.4`.
pub(crate) fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Clamps to `[0, 1]`, mapping NaN to 0, so that quantisation is total.
fn clamp_unit(x: f32) -> f32 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, 1.0)
    }
}

/// Encodes a linear value as an 8-bit sRGB code.
///
/// The value is clamped to `[0, 1]` (NaN becomes 0), passed through
/// [`linear_to_srgb`] and rounded to nearest as `floor(s * 255 + 0.5)`.
pub(crate) fn srgb8(x: f32) -> u8 {
    // The clamp bounds the product to [0.5, 255.5], so the cast cannot wrap.
    (linear_to_srgb(clamp_unit(x)) * 255.0 + 0.5).floor() as u8
}

/// Encodes a linear value as a 16-bit sRGB code, exactly like [`srgb8`] but
/// with 65535 steps.
pub(crate) fn srgb16(x: f32) -> u16 {
    (linear_to_srgb(clamp_unit(x)) * 65535.0 + 0.5).floor() as u16
}

/// Quantises a display-referred or data value in `[0, 1]` to 8 bits with no
/// transfer curve.
fn unorm8(x: f32) -> u8 {
    (clamp_unit(x) * 255.0 + 0.5).floor() as u8
}

/// Quantises a display-referred or data value in `[0, 1]` to 16 bits with no
/// transfer curve.
fn unorm16(x: f32) -> u16 {
    (clamp_unit(x) * 65535.0 + 0.5).floor() as u16
}

/// Control points of matplotlib's "inferno" colour map, 16 evenly spaced
/// entries (indices 0, 17, 34, ..., 255) of its 256-entry table.
///
/// The values are copied from `_inferno_data` in `colormaps.py` by Nathaniel
/// J. Smith and Stéfan van der Walt (github.com/BIDS/colormap, CC0), the same
/// table matplotlib ships in `_cm_listed.py`. Inferno was chosen because its
/// lightness rises monotonically, so more rays always reads as brighter.
const INFERNO: [[f32; 3]; 16] = [
    [0.001462, 0.000466, 0.013866],
    [0.046915, 0.030324, 0.150164],
    [0.142378, 0.046242, 0.308553],
    [0.258234, 0.038571, 0.406485],
    [0.366529, 0.071579, 0.431994],
    [0.472328, 0.110547, 0.428334],
    [0.578304, 0.148039, 0.404411],
    [0.682656, 0.189501, 0.360757],
    [0.780517, 0.243327, 0.299523],
    [0.865006, 0.316822, 0.226055],
    [0.929644, 0.411479, 0.145367],
    [0.970919, 0.522853, 0.058367],
    [0.987622, 0.645320, 0.039886],
    [0.978806, 0.774545, 0.176037],
    [0.950018, 0.903409, 0.380271],
    [0.988362, 0.998364, 0.644924],
];

/// Maps `t` in `[0, 1]` to a heat-map colour (matplotlib's "inferno"),
/// display-referred RGB in `[0, 1]`.
///
/// `t` is clamped and NaN counts as 0, so `heat_color(0.0)` is the dark end
/// and `heat_color(1.0)` the bright end. Between the 16 control points the
/// colour is interpolated linearly.
pub(crate) fn heat_color(t: f32) -> [f32; 3] {
    let last = INFERNO.len() - 1;
    let scaled = clamp_unit(t) * last as f32;
    // Segment index in 0..last; t = 1 uses the last segment with weight 1.
    let i = (scaled.floor() as usize).min(last - 1);
    let f = scaled - i as f32;
    let (a, b) = (INFERNO[i], INFERNO[i + 1]);
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
    ]
}

/// Checks that an image is non-empty and that its buffer holds exactly
/// `width * height * channels` samples; returns the pixel count.
fn check_dimensions(width: u32, height: u32, len: usize, channels: usize) -> Result<usize, String> {
    if width == 0 || height == 0 {
        return Err(format!("the image is empty ({width}x{height} pixels)"));
    }
    let pixels = (width as usize)
        .checked_mul(height as usize)
        .ok_or_else(|| format!("the image is too large ({width}x{height} pixels)"))?;
    let expected = pixels
        .checked_mul(channels)
        .ok_or_else(|| format!("the image is too large ({width}x{height} pixels)"))?;
    if len != expected {
        return Err(format!(
            "the pixel buffer holds {len} values but a {width}x{height} image with \
             {channels} channel(s) needs {expected}"
        ));
    }
    Ok(pixels)
}

/// Writes a colour image; the format follows the extension of `path`.
///
/// PNG is sRGB-encoded (8 or 16 bits per `opts`, tagged with sRGB and gAMA
/// chunks), EXR holds linear "R", "G", "B" channels (half or float per
/// `opts`), PFM holds linear 32-bit floats. The write is atomic.
pub(crate) fn write_color(
    path: &Path,
    img: &RgbImage,
    opts: &OutputOptions,
) -> Result<(), OutputError> {
    let format = ImageFormat::from_path(path)?;
    check_dimensions(img.width, img.height, img.data.len(), 3)
        .map_err(|e| OutputError::write(path, e))?;
    match format {
        ImageFormat::Png => {
            // Encoding happens inside the closure, after the directory has
            // been checked, so a bad target fails before any work is done.
            write_atomic(path, |w| {
                let bytes = png_rgb(img, opts.png_depth, true, |v, depth| match depth {
                    PngDepth::Eight => Sample::U8(srgb8(v)),
                    PngDepth::Sixteen => Sample::U16(srgb16(v)),
                })?;
                write_bytes(w, &bytes)
            })
        }
        ImageFormat::Exr => write_atomic(path, |w| exr_rgb(w, img, opts.exr_precision)),
        ImageFormat::Pfm => write_atomic(path, |w| pfm(w, img.width, img.height, 3, img.data)),
    }
}

/// Writes a single-channel AOV (`Depth` or `Rays`); the format follows the
/// extension of `path`.
///
/// EXR (one "Y" channel) and PFM ("Pf") hold the raw values, infinities
/// included. PNG is a visualisation: depth is normalised over the finite
/// range with near = white, far = dark grey 0.1 and misses black (no sRGB
/// curve, it is data); ray counts become an "inferno" heat map normalised by
/// the largest count. Passing `Normal` or `Albedo` is an error.
pub(crate) fn write_aov_gray(
    path: &Path,
    kind: AovKind,
    img: &GrayImage,
    opts: &OutputOptions,
) -> Result<(), OutputError> {
    let format = ImageFormat::from_path(path)?;
    if !matches!(kind, AovKind::Depth | AovKind::Rays | AovKind::Occlusion) {
        return Err(OutputError::write(
            path,
            format!(
                "the {} AOV has three channels; it is written with write_aov_rgb",
                kind.name()
            ),
        ));
    }
    check_dimensions(img.width, img.height, img.data.len(), 1)
        .map_err(|e| OutputError::write(path, e))?;
    match format {
        ImageFormat::Png => write_atomic(path, |w| {
            let bytes = match kind {
                AovKind::Depth => png_depth(img, opts.png_depth)?,
                // AO is a fraction, not light: stored linearly (0.5 is 128 of 255), as normals are.
                AovKind::Occlusion => png_gray(img, opts.png_depth, |v| v)?,
                _ => png_rays(img, opts.png_depth)?,
            };
            write_bytes(w, &bytes)
        }),
        ImageFormat::Exr => write_atomic(path, |w| exr_gray(w, img, opts.exr_precision)),
        ImageFormat::Pfm => write_atomic(path, |w| pfm(w, img.width, img.height, 1, img.data)),
    }
}

/// Writes a three-channel AOV (`Normal` or `Albedo`); the format follows the
/// extension of `path`.
///
/// Albedo is encoded exactly like colour. Normals are raw in EXR and PFM; in
/// PNG each component is mapped by `n * 0.5 + 0.5` with no sRGB curve.
/// Passing `Depth` or `Rays` is an error.
pub(crate) fn write_aov_rgb(
    path: &Path,
    kind: AovKind,
    img: &RgbImage,
    opts: &OutputOptions,
) -> Result<(), OutputError> {
    match kind {
        AovKind::Albedo => write_color(path, img, opts),
        AovKind::Normal => {
            let format = ImageFormat::from_path(path)?;
            check_dimensions(img.width, img.height, img.data.len(), 3)
                .map_err(|e| OutputError::write(path, e))?;
            match format {
                ImageFormat::Png => write_atomic(path, |w| {
                    let bytes = png_rgb(img, opts.png_depth, false, |v, depth| {
                        let mapped = v * 0.5 + 0.5;
                        match depth {
                            PngDepth::Eight => Sample::U8(unorm8(mapped)),
                            PngDepth::Sixteen => Sample::U16(unorm16(mapped)),
                        }
                    })?;
                    write_bytes(w, &bytes)
                }),
                ImageFormat::Exr => write_atomic(path, |w| exr_rgb(w, img, opts.exr_precision)),
                ImageFormat::Pfm => {
                    write_atomic(path, |w| pfm(w, img.width, img.height, 3, img.data))
                }
            }
        }
        AovKind::Depth | AovKind::Rays | AovKind::Occlusion => Err(OutputError::write(
            path,
            format!(
                "the {} AOV has one channel; it is written with write_aov_gray",
                kind.name()
            ),
        )),
    }
}

/// Reads an image back as linear RGB: returns width, height and interleaved
/// `f32` samples with row 0 at the top.
///
/// Supports PFM (colour "PF" and grey "Pf", either byte order as given by the
/// sign of the scale), EXR (the first layer with "R", "G", "B" channels, or
/// else a "Y" or single channel, half or float) and PNG (8 or 16 bits,
/// decoded from sRGB with the exact inverse curve; alpha is dropped). Grey
/// images are replicated into all three channels.
pub(crate) fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<f32>), OutputError> {
    let format = ImageFormat::from_path(path)?;
    let bytes = fs::read(path).map_err(|e| OutputError::read(path, read_io_reason(&e)))?;
    let decoded = match format {
        ImageFormat::Pfm => parse_pfm(&bytes),
        // Third-party decoders are not trusted to be panic-free on hostile
        // input, so a panic inside them is turned into an ordinary error.
        ImageFormat::Png => catch_decoder_panic(|| decode_png(&bytes)),
        ImageFormat::Exr => catch_decoder_panic(|| decode_exr(bytes)),
    };
    decoded.map_err(|e| OutputError::read(path, e))
}

/// Describes an I/O error from reading a file in plain words.
fn read_io_reason(e: &io::Error) -> String {
    match e.kind() {
        io::ErrorKind::NotFound => "the file does not exist".to_string(),
        io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => e.to_string(),
    }
}

/// Runs a decoder, converting a panic inside it into an error message.
fn catch_decoder_panic<T>(decode: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode))
        .unwrap_or_else(|_| Err("the decoder failed on malformed data".to_string()))
}

// ---------------------------------------------------------------------------
// Atomic file replacement.
// ---------------------------------------------------------------------------

/// Counts temporary files created by this process, so concurrent writers in
/// one process never pick the same temporary name.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Longest part of the target's file name kept in the temporary name, so the
/// prefix and suffix never push it over the usual 255-byte name limit.
const TEMP_NAME_STEM_MAX: usize = 200;

/// Removes the temporary file when dropped unless the write was committed,
/// so every early return (and even a panic) cleans up.
struct TempGuard {
    path: PathBuf,
    committed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if !self.committed {
            // Nothing more can be done if removal fails; the original error
            // is the one worth reporting.
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Replaces `path` atomically with what `encode` writes.
///
/// The parent directory is checked first, then `encode` writes into a fresh
/// temporary file beside the target, which is flushed, fsynced and renamed
/// over the target. On any failure the temporary file is removed and the
/// target is untouched.
pub(crate) fn write_atomic<F>(path: &Path, encode: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), String>,
{
    let fail = |reason: String| OutputError::write(path, reason);
    let file_name = path
        .file_name()
        .ok_or_else(|| fail("the path does not name a file".to_string()))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    check_directory(dir).map_err(fail)?;
    if path.is_dir() {
        return Err(fail("it is an existing directory".to_string()));
    }

    let (temp_path, file) = create_temp(dir, &file_name.to_string_lossy()).map_err(fail)?;
    let mut guard = TempGuard {
        path: temp_path,
        committed: false,
    };

    let mut writer = BufWriter::new(file);
    encode(&mut writer).map_err(fail)?;
    let file = writer
        .into_inner()
        .map_err(|e| fail(format!("writing the image data failed: {}", e.error())))?;
    file.sync_all()
        .map_err(|e| fail(format!("flushing the image data to disk failed: {e}")))?;
    // Close before renaming: some platforms refuse to rename open files.
    drop(file);
    fs::rename(&guard.path, path).map_err(|e| {
        fail(format!(
            "replacing the file with the finished image failed: {}",
            write_io_reason(&e, dir)
        ))
    })?;
    guard.committed = true;
    sync_directory(dir);
    Ok(())
}

/// Checks that `dir` exists and is a directory, with a plain message if not.
fn check_directory(dir: &Path) -> Result<(), String> {
    match fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => Ok(()),
        Ok(_) => Err(format!("{} is not a directory", dir.display())),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            Err(format!("directory {} does not exist", dir.display()))
        }
        Err(e) => Err(write_io_reason(&e, dir)),
    }
}

/// Describes an I/O error from writing into `dir` in plain words.
fn write_io_reason(e: &io::Error, dir: &Path) -> String {
    match e.kind() {
        io::ErrorKind::PermissionDenied => {
            format!(
                "permission denied (directory {} is not writable)",
                dir.display()
            )
        }
        io::ErrorKind::ReadOnlyFilesystem => {
            format!("directory {} is on a read-only file system", dir.display())
        }
        io::ErrorKind::StorageFull => "the disk is full".to_string(),
        // A directory that exists but where files cannot be created (such as /proc) also
        // answers "not found".
        io::ErrorKind::NotFound if dir.is_dir() => {
            format!(
                "files cannot be created in directory {} ({e})",
                dir.display()
            )
        }
        io::ErrorKind::NotFound => format!("directory {} does not exist", dir.display()),
        _ => e.to_string(),
    }
}

/// Creates a new, empty temporary file in `dir` for the target `file_name`.
///
/// Creating it is also the real writability check of the directory, since
/// permission bits alone do not tell (root, ACLs, read-only mounts).
fn create_temp(dir: &Path, file_name: &str) -> Result<(PathBuf, File), String> {
    let mut stem_end = file_name.len().min(TEMP_NAME_STEM_MAX);
    while !file_name.is_char_boundary(stem_end) {
        stem_end -= 1;
    }
    let stem = &file_name[..stem_end];
    let pid = std::process::id();
    // A stale file from a crashed process with the same pid could hold a
    // name, so a few further counters are tried before giving up.
    for _ in 0..64 {
        let counter = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_path = dir.join(format!(".{stem}.tmp-{pid}-{counter}"));
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp_path)
        {
            Ok(file) => return Ok((temp_path, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(write_io_reason(&e, dir)),
        }
    }
    Err(format!(
        "could not find a free temporary file name in directory {}",
        dir.display()
    ))
}

/// Makes the rename itself durable where the platform supports it.
///
/// This is best effort: the image is already complete and in place, so a
/// failure here is not worth failing the write for.
fn sync_directory(dir: &Path) {
    #[cfg(unix)]
    {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
    }
}

/// Writes an already encoded file body.
pub(crate) fn write_bytes(w: &mut impl Write, bytes: &[u8]) -> Result<(), String> {
    w.write_all(bytes)
        .map_err(|e| format!("writing the image data failed: {e}"))
}

// ---------------------------------------------------------------------------
// PNG encoding.
// ---------------------------------------------------------------------------

/// One quantised PNG sample of either bit depth.
enum Sample {
    U8(u8),
    U16(u16),
}

/// Appends a sample to a PNG buffer in the layout `image`'s encoder expects
/// (16-bit samples in native byte order).
fn push_sample(buf: &mut Vec<u8>, s: Sample) {
    match s {
        Sample::U8(v) => buf.push(v),
        Sample::U16(v) => buf.extend_from_slice(&v.to_ne_bytes()),
    }
}

/// Quantises an RGB image with `quantise` and encodes it as a PNG file body;
/// `srgb_tagged` adds sRGB and gAMA chunks for colour (not data) images.
fn png_rgb(
    img: &RgbImage,
    depth: PngDepth,
    srgb_tagged: bool,
    quantise: impl Fn(f32, PngDepth) -> Sample,
) -> Result<Vec<u8>, String> {
    let bytes_per_sample = if depth == PngDepth::Eight { 1 } else { 2 };
    let mut buf = Vec::with_capacity(img.data.len() * bytes_per_sample);
    for &v in img.data {
        push_sample(&mut buf, quantise(v, depth));
    }
    let color = match depth {
        PngDepth::Eight => ExtendedColorType::Rgb8,
        PngDepth::Sixteen => ExtendedColorType::Rgb16,
    };
    encode_png(&buf, img.width, img.height, color, srgb_tagged)
}

/// Encodes a colour image as the body of an 8-bit sRGB PNG file, exactly as [`write_color`]
/// writes it (for in-memory uses such as notebook previews).
pub(crate) fn png_bytes(img: &RgbImage) -> Result<Vec<u8>, String> {
    check_dimensions(img.width, img.height, img.data.len(), 3)?;
    png_rgb(img, PngDepth::Eight, true, |v, _| Sample::U8(srgb8(v)))
}

/// Writes `bytes` to `path` atomically, like the image writers (for partial renders).
pub(crate) fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic(path, |w| write_bytes(w, bytes))
}

/// Encodes a depth AOV as a grey PNG: finite values are normalised over
/// their range with near = 1.0 and far = 0.1, misses (and NaN) are 0.
fn png_depth(img: &GrayImage, depth: PngDepth) -> Result<Vec<u8>, String> {
    let (near, far) = img
        .data
        .iter()
        .filter(|v| v.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let range = far - near;
    let shade = |v: f32| -> f32 {
        if !v.is_finite() {
            0.0
        } else if range > 0.0 {
            1.0 - 0.9 * ((v - near) / range)
        } else {
            // Every hit is at the same distance, so every hit is "near".
            1.0
        }
    };
    png_gray(img, depth, shade)
}

/// Encodes `shade(v)` of every value, in `[0, 1]`, as an untagged grey PNG (no sRGB curve).
fn png_gray(
    img: &GrayImage,
    depth: PngDepth,
    shade: impl Fn(f32) -> f32,
) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    for &v in img.data {
        let s = shade(v);
        match depth {
            PngDepth::Eight => push_sample(&mut buf, Sample::U8(unorm8(s))),
            PngDepth::Sixteen => push_sample(&mut buf, Sample::U16(unorm16(s))),
        }
    }
    let color = match depth {
        PngDepth::Eight => ExtendedColorType::L8,
        PngDepth::Sixteen => ExtendedColorType::L16,
    };
    encode_png(&buf, img.width, img.height, color, false)
}

/// Encodes a ray-count AOV as a heat-map PNG normalised by the largest
/// finite count; zero, negative and NaN counts map to the dark end.
fn png_rays(img: &GrayImage, depth: PngDepth) -> Result<Vec<u8>, String> {
    let max = img
        .data
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f32, |m, &v| m.max(v));
    let mut buf = Vec::new();
    for &v in img.data {
        let t = if max > 0.0 { v / max } else { 0.0 };
        for c in heat_color(t) {
            match depth {
                PngDepth::Eight => push_sample(&mut buf, Sample::U8(unorm8(c))),
                PngDepth::Sixteen => push_sample(&mut buf, Sample::U16(unorm16(c))),
            }
        }
    }
    let color = match depth {
        PngDepth::Eight => ExtendedColorType::Rgb8,
        PngDepth::Sixteen => ExtendedColorType::Rgb16,
    };
    encode_png(&buf, img.width, img.height, color, false)
}

/// Encodes quantised samples as a PNG file body.
///
/// The `image` encoder asserts on a wrong buffer length, so callers only
/// pass buffers built from checked dimensions; the length is checked once
/// more here to keep that assertion unreachable.
pub(crate) fn encode_png(
    samples: &[u8],
    width: u32,
    height: u32,
    color: ExtendedColorType,
    srgb_tagged: bool,
) -> Result<Vec<u8>, String> {
    let expected = u64::from(width) * u64::from(height) * u64::from(color.bits_per_pixel()) / 8;
    if expected != samples.len() as u64 {
        return Err("internal error: PNG sample buffer has the wrong size".to_string());
    }
    let mut out = Vec::new();
    // Deflate at zlib's usual level (6), as libpng writes by default, rather than the `image`
    // crate's default, `Fast`: at 1920x1080 the files of the example scenes are 1.3 to 2.9 times
    // smaller (the flat ones most), for up to about 0.1 s more per image.
    PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive)
        .write_image(samples, width, height, color)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    if srgb_tagged {
        out = insert_srgb_chunks(out);
    }
    Ok(out)
}

/// PNG file signature.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Byte offset just past the IHDR chunk, which always comes first and always
/// has 13 data bytes (8 signature + 4 length + 4 type + 13 data + 4 CRC).
const PNG_AFTER_IHDR: usize = 33;

/// Inserts sRGB (perceptual intent) and gAMA (1/2.2) chunks right after
/// IHDR, marking the file as sRGB for colour-managed viewers.
///
/// The `image` crate's encoder has no option for these chunks, and splicing
/// two tiny ancillary chunks into the finished stream is cheaper than adding
/// a direct dependency on `png`. An unexpected layout is returned unchanged.
fn insert_srgb_chunks(png: Vec<u8>) -> Vec<u8> {
    let has_ihdr_first = png.len() > PNG_AFTER_IHDR
        && png[..8] == PNG_SIGNATURE
        && png[8..12] == [0, 0, 0, 13]
        && &png[12..16] == b"IHDR";
    if !has_ihdr_first {
        return png;
    }
    let mut out = Vec::with_capacity(png.len() + 2 * 12 + 5);
    out.extend_from_slice(&png[..PNG_AFTER_IHDR]);
    push_png_chunk(&mut out, b"sRGB", &[0]);
    // The PNG specification asks sRGB writers to add gAMA 45455 for readers
    // that do not understand the sRGB chunk.
    push_png_chunk(&mut out, b"gAMA", &45_455u32.to_be_bytes());
    out.extend_from_slice(&png[PNG_AFTER_IHDR..]);
    out
}

/// Appends one PNG chunk: length, type, data and CRC-32 of type and data.
fn push_png_chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    // Chunk data here is a few bytes, so the length always fits in u32.
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    let crc = crc32(kind.iter().chain(data));
    out.extend_from_slice(&crc.to_be_bytes());
}

/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320) as PNG uses it.
///
/// A bitwise implementation is enough for the few bytes of our chunks.
fn crc32<'a>(bytes: impl Iterator<Item = &'a u8>) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

// ---------------------------------------------------------------------------
// EXR and PFM encoding.
// ---------------------------------------------------------------------------

/// EXR compression for all output: ZIP over 16 scan lines is lossless for
/// both half and float samples and is read by every EXR implementation.
const EXR_ENCODING: Encoding = Encoding::SMALL_LOSSLESS;

/// Writes linear RGB as an EXR with channels "R", "G", "B".
fn exr_rgb(
    w: &mut (impl Write + Seek),
    img: &RgbImage,
    precision: ExrPrecision,
) -> Result<(), String> {
    let size = (img.width as usize, img.height as usize);
    let width = img.width as usize;
    let data = img.data;
    // Positions come from the encoder within `size`, which was checked
    // against the buffer; NaN for an impossible position avoids a panic.
    let at = move |p: Vec2<usize>, c: usize| -> f32 {
        data.get((p.1 * width + p.0) * 3 + c)
            .copied()
            .unwrap_or(f32::NAN)
    };
    let result = match precision {
        ExrPrecision::Half => {
            let channels = SpecificChannels::rgb(move |p: Vec2<usize>| {
                (
                    f16::from_f32(at(p, 0)),
                    f16::from_f32(at(p, 1)),
                    f16::from_f32(at(p, 2)),
                )
            });
            Image::from_encoded_channels(size, EXR_ENCODING, channels)
                .write()
                .to_buffered(w)
        }
        ExrPrecision::Float => {
            let channels =
                SpecificChannels::rgb(move |p: Vec2<usize>| (at(p, 0), at(p, 1), at(p, 2)));
            Image::from_encoded_channels(size, EXR_ENCODING, channels)
                .write()
                .to_buffered(w)
        }
    };
    result.map_err(|e| format!("EXR encoding failed: {e}"))
}

/// Writes a single-channel image as an EXR with one "Y" channel, the
/// conventional name for a grey channel, so generic viewers show it.
fn exr_gray(
    w: &mut (impl Write + Seek),
    img: &GrayImage,
    precision: ExrPrecision,
) -> Result<(), String> {
    let size = (img.width as usize, img.height as usize);
    let width = img.width as usize;
    let data = img.data;
    let at =
        move |p: Vec2<usize>| -> f32 { data.get(p.1 * width + p.0).copied().unwrap_or(f32::NAN) };
    let result = match precision {
        ExrPrecision::Half => {
            let channels = SpecificChannels::build()
                .with_channel("Y")
                .with_pixel_fn(move |p: Vec2<usize>| (f16::from_f32(at(p)),));
            Image::from_encoded_channels(size, EXR_ENCODING, channels)
                .write()
                .to_buffered(w)
        }
        ExrPrecision::Float => {
            let channels = SpecificChannels::build()
                .with_channel("Y")
                .with_pixel_fn(move |p: Vec2<usize>| (at(p),));
            Image::from_encoded_channels(size, EXR_ENCODING, channels)
                .write()
                .to_buffered(w)
        }
    };
    result.map_err(|e| format!("EXR encoding failed: {e}"))
}

/// Writes a PFM: header `PF` (3 channels) or `Pf` (1 channel), dimensions,
/// scale `-1.0` (little-endian), then rows from the bottom up as the format
/// requires.
fn pfm(
    w: &mut impl Write,
    width: u32,
    height: u32,
    channels: usize,
    data: &[f32],
) -> Result<(), String> {
    let io_err = |e: io::Error| format!("writing the image data failed: {e}");
    let magic = if channels == 3 { "PF" } else { "Pf" };
    write!(w, "{magic}\n{width} {height}\n-1.0\n").map_err(io_err)?;
    let row_len = width as usize * channels;
    if row_len == 0 {
        return Err("the image is empty".to_string());
    }
    let mut row_bytes = Vec::with_capacity(row_len * 4);
    for row in data.chunks_exact(row_len).rev() {
        row_bytes.clear();
        for v in row {
            row_bytes.extend_from_slice(&v.to_le_bytes());
        }
        w.write_all(&row_bytes).map_err(io_err)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Decoding.
// ---------------------------------------------------------------------------

/// Parses a PFM file into top-row-first linear RGB.
///
/// The magnitude of the scale is applied when it is not 1, as pbrt and
/// HDRShop do; its sign selects the byte order (negative = little-endian).
fn parse_pfm(bytes: &[u8]) -> Result<(u32, u32, Vec<f32>), String> {
    let mut header = PfmHeader { bytes, pos: 0 };
    let channels = match header.token() {
        Some(b"PF") => 3,
        Some(b"Pf") => 1,
        _ => return Err("not a PFM file (it must start with \"PF\" or \"Pf\")".to_string()),
    };
    let width: u32 = header.number("width")?;
    let height: u32 = header.number("height")?;
    let scale: f32 = header.number("scale")?;
    if !scale.is_finite() || scale == 0.0 {
        return Err(format!("invalid PFM scale {scale}"));
    }
    // Exactly one whitespace byte separates the header from the data.
    if !bytes.get(header.pos).is_some_and(u8::is_ascii_whitespace) {
        return Err("malformed PFM header".to_string());
    }
    let body = &bytes[header.pos + 1..];
    if width == 0 || height == 0 {
        return Err(format!("the PFM image is empty ({width}x{height} pixels)"));
    }
    let pixels = (width as usize)
        .checked_mul(height as usize)
        .ok_or_else(|| "invalid PFM size: too large".to_string())?;
    let count = pixels
        .checked_mul(channels)
        .ok_or_else(|| "invalid PFM size: too large".to_string())?;
    let needed = count
        .checked_mul(4)
        .ok_or_else(|| "invalid PFM size: too large".to_string())?;
    if body.len() < needed {
        return Err(format!(
            "the PFM data is truncated ({} bytes, {width}x{height} needs {needed})",
            body.len()
        ));
    }
    let little_endian = scale < 0.0;
    let factor = scale.abs();
    let row_len = width as usize * channels;
    let mut out = Vec::with_capacity(pixels * 3);
    // File rows run bottom to top, so they are visited in reverse.
    for row in body[..needed].chunks_exact(row_len * 4).rev() {
        for px in row.chunks_exact(channels * 4) {
            let mut rgb = [0.0f32; 3];
            for (c, sample) in px.chunks_exact(4).enumerate() {
                let raw = [sample[0], sample[1], sample[2], sample[3]];
                let mut v = if little_endian {
                    f32::from_le_bytes(raw)
                } else {
                    f32::from_be_bytes(raw)
                };
                if factor != 1.0 {
                    v *= factor;
                }
                rgb[c.min(2)] = v;
            }
            if channels == 1 {
                rgb = [rgb[0]; 3];
            }
            out.extend_from_slice(&rgb);
        }
    }
    Ok((width, height, out))
}

/// Reads the whitespace-separated ASCII header of a PFM file.
struct PfmHeader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> PfmHeader<'a> {
    /// Returns the next token, skipping leading whitespace.
    fn token(&mut self) -> Option<&'a [u8]> {
        while self
            .bytes
            .get(self.pos)
            .is_some_and(u8::is_ascii_whitespace)
        {
            self.pos += 1;
        }
        let start = self.pos;
        // A header field is never long; the cap keeps a binary file from
        // being scanned as one huge token.
        while self.pos - start < 64
            && self
                .bytes
                .get(self.pos)
                .is_some_and(|b| !b.is_ascii_whitespace())
        {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.bytes[start..self.pos])
    }

    /// Parses the next token as a number, naming `what` on failure.
    fn number<T: std::str::FromStr>(&mut self, what: &str) -> Result<T, String> {
        self.token()
            .and_then(|t| std::str::from_utf8(t).ok())
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| format!("malformed PFM header (bad {what})"))
    }
}

/// Decodes an 8- or 16-bit PNG into linear RGB with the exact inverse sRGB
/// curve.
fn decode_png(bytes: &[u8]) -> Result<(u32, u32, Vec<f32>), String> {
    let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| format!("PNG decoding failed: {e}"))?;
    let (width, height) = (img.width(), img.height());
    let sixteen = matches!(
        img.color(),
        image::ColorType::L16
            | image::ColorType::La16
            | image::ColorType::Rgb16
            | image::ColorType::Rgba16
    );
    let data = if sixteen {
        img.to_rgb16()
            .into_raw()
            .into_iter()
            .map(|v| srgb_to_linear(f32::from(v) / 65535.0))
            .collect()
    } else {
        // 256 codes only, so a lookup table avoids a powf per sample.
        let table: Vec<f32> = (0..=255u8)
            .map(|c| srgb_to_linear(f32::from(c) / 255.0))
            .collect();
        img.to_rgb8()
            .into_raw()
            .into_iter()
            .map(|v| table[usize::from(v)])
            .collect()
    };
    Ok((width, height, data))
}

/// Decodes an EXR into linear RGB from the first layer that has "R", "G" and
/// "B" channels, or else a "Y" channel, or else exactly one channel.
fn decode_exr(bytes: Vec<u8>) -> Result<(u32, u32, Vec<f32>), String> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| format!("EXR decoding failed: {e}"))?;
    for layer in &image.layer_data {
        let list = &layer.channel_data.list;
        // Channels may carry a legacy layer prefix such as "diffuse.R".
        let find = |name: &str| {
            list.iter().find(|c| {
                let full = c.name.to_string();
                full == name || full.rsplit('.').next() == Some(name)
            })
        };
        let picked = match (find("R"), find("G"), find("B")) {
            (Some(r), Some(g), Some(b)) => vec![r, g, b],
            _ => match find("Y") {
                Some(y) => vec![y],
                None if list.len() == 1 => list.iter().collect(),
                None => continue,
            },
        };
        let (w, h) = (layer.size.0, layer.size.1);
        let pixels = w
            .checked_mul(h)
            .ok_or_else(|| "the EXR image is too large".to_string())?;
        if picked.iter().any(|c| c.sample_data.len() != pixels) {
            return Err("subsampled EXR channels are not supported".to_string());
        }
        let width = u32::try_from(w).map_err(|_| "the EXR image is too wide".to_string())?;
        let height = u32::try_from(h).map_err(|_| "the EXR image is too tall".to_string())?;
        let mut out = vec![0.0f32; pixels * 3];
        for (c, channel) in picked.iter().enumerate() {
            for (i, v) in channel.sample_data.values_as_f32().enumerate() {
                if picked.len() == 1 {
                    out[i * 3..i * 3 + 3].fill(v);
                } else {
                    out[i * 3 + c] = v;
                }
            }
        }
        return Ok((width, height, out));
    }
    Err("the EXR file has no layer with R, G, B or Y channels".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use tempfile::TempDir;

    /// Independent double-precision reference for the sRGB encode curve.
    fn srgb_ref(x: f64) -> f64 {
        if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        }
    }

    /// Independent reference for 8-bit quantisation of a linear value.
    fn srgb8_ref(x: f64) -> u8 {
        (srgb_ref(x.clamp(0.0, 1.0)) * 255.0 + 0.5).floor() as u8
    }

    /// A 3x2 image whose rows and columns all differ, so any flip or
    /// transpose in a round trip changes the data.
    fn asymmetric_rgb() -> Vec<f32> {
        (0..3 * 2 * 3).map(|i| i as f32 * 0.037 + 0.01).collect()
    }

    /// Lists the names of all entries in `dir`, sorted.
    /// PNGs are deflated at zlib's usual level, not the `image` crate's fastest: on a picture
    /// like a render's (a shaded ball over a sky gradient) the file is clearly smaller than the
    /// fast setting's (13,126 against 19,308 bytes when this was written, a ratio of 1.47).
    #[test]
    fn png_output_is_deflated_at_the_usual_level() {
        let (w, h) = (256u32, 256u32);
        // A shaded ball (Lambert, light from the upper left) over a vertical sky gradient,
        // both through the sRGB curve.
        let srgb = |v: f32| (255.0 * v.clamp(0.0, 1.0).powf(1.0 / 2.2)).round() as u8;
        let samples: Vec<u8> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x as f32, y as f32)))
            .flat_map(|(x, y)| {
                let (dx, dy) = ((x - 128.0) / 80.0, (y - 128.0) / 80.0);
                let r2 = dx * dx + dy * dy;
                let c = if r2 < 1.0 {
                    let nz = (1.0 - r2).sqrt();
                    let lambert = (-0.5 * dx - 0.5 * dy + 0.7 * nz).max(0.0);
                    [0.8 * lambert, 0.2 * lambert, 0.1 * lambert]
                } else {
                    let t = y / 256.0;
                    [0.3 + 0.2 * t, 0.4 + 0.2 * t, 0.8 - 0.1 * t]
                };
                c.map(srgb)
            })
            .collect();
        let png = encode_png(&samples, w, h, ExtendedColorType::Rgb8, false).unwrap();
        let mut fast = Vec::new();
        PngEncoder::new_with_quality(&mut fast, CompressionType::Fast, FilterType::Adaptive)
            .write_image(&samples, w, h, ExtendedColorType::Rgb8)
            .unwrap();
        let ratio = fast.len() as f64 / png.len() as f64;
        assert!(ratio > 1.3, "{} against {} bytes", png.len(), fast.len());
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    /// Decodes a PNG file into its raw samples, without any colour handling.
    fn raw_png(path: &Path) -> image::DynamicImage {
        image::open(path).unwrap()
    }

    #[test]
    fn srgb_curve_known_points() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        // Well-known values: linear 0.5 is code 188, and code 128 sits at
        // linear ~0.2158; 0.2140 lands just below the 127/128 threshold.
        assert_eq!(srgb8(0.5), 188);
        assert_eq!(srgb8(0.2158), 128);
        assert!((127..=128).contains(&srgb8(0.2140)));
        assert_eq!(srgb8(0.2140), srgb8_ref(0.2140));
        for &x in &[0.0f32, 0.001, 0.0031308, 0.01, 0.18, 0.2140, 0.5, 0.75, 1.0] {
            let got = f64::from(linear_to_srgb(x));
            let want = srgb_ref(f64::from(x));
            assert!((got - want).abs() < 1e-6, "curve at {x}: {got} vs {want}");
            assert_eq!(srgb8(x), srgb8_ref(f64::from(x)), "code at {x}");
        }
        // Out-of-range and non-finite inputs are clamped, NaN is black.
        assert_eq!(srgb8(-3.0), 0);
        assert_eq!(srgb8(7.0), 255);
        assert_eq!(srgb8(f32::NAN), 0);
        assert_eq!(srgb8(f32::INFINITY), 255);
        assert_eq!(srgb8(f32::NEG_INFINITY), 0);
        assert_eq!(srgb16(0.0), 0);
        assert_eq!(srgb16(1.0), 65535);
        assert_eq!(srgb16(f32::NAN), 0);
    }

    #[test]
    fn srgb_curve_is_continuous_at_the_boundary() {
        let b = 0.003_130_8f32;
        let below = linear_to_srgb(b);
        let above = linear_to_srgb(f32::from_bits(b.to_bits() + 1));
        assert!((above - below).abs() < 1e-6, "{below} vs {above}");
        let linear_piece = 12.92 * f64::from(b);
        let power_piece = 1.055 * f64::from(b).powf(1.0 / 2.4) - 0.055;
        assert!((linear_piece - power_piece).abs() < 1e-6);
    }

    #[test]
    fn srgb_inverse_round_trips_every_8_bit_code() {
        for code in 0..=255u8 {
            let linear = srgb_to_linear(f32::from(code) / 255.0);
            assert_eq!(srgb8(linear), code, "code {code} -> {linear}");
        }
    }

    #[test]
    fn srgb_inverse_round_trips_every_16_bit_code() {
        for code in 0..=65535u16 {
            let linear = srgb_to_linear(f32::from(code) / 65535.0);
            assert_eq!(srgb16(linear), code, "code {code} -> {linear}");
        }
    }

    #[test]
    fn pfm_round_trip_is_bit_exact_with_bottom_up_rows() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img.pfm");
        let mut data = asymmetric_rgb();
        data[4] = f32::INFINITY;
        data[7] = -0.0;
        data[11] = f32::from_bits(0x7fc0_1234); // NaN with a payload.
        let img = RgbImage {
            width: 3,
            height: 2,
            data: &data,
        };
        write_color(&path, &img, &OutputOptions::default()).unwrap();

        let bytes = fs::read(&path).unwrap();
        let header = b"PF\n3 2\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), header.len() + data.len() * 4);
        // The first stored row is the bottom image row (row 1).
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        assert_eq!(first.to_bits(), data[9].to_bits());

        let (w, h, back) = read_rgb(&path).unwrap();
        assert_eq!((w, h), (3, 2));
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&data));
    }

    #[test]
    fn pfm_gray_and_big_endian_are_read() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("depth.pfm");
        let depth = [1.0f32, 2.0, f32::INFINITY, 4.0, 5.0, 6.0];
        let img = GrayImage {
            width: 2,
            height: 3,
            data: &depth,
        };
        write_aov_gray(&path, AovKind::Depth, &img, &OutputOptions::default()).unwrap();
        assert!(fs::read(&path).unwrap().starts_with(b"Pf\n2 3\n-1.0\n"));
        let (w, h, back) = read_rgb(&path).unwrap();
        assert_eq!((w, h), (2, 3));
        let expected: Vec<f32> = depth.iter().flat_map(|&v| [v; 3]).collect();
        assert_eq!(back, expected);

        // A big-endian colour file (positive scale), 1x2, top pixel red.
        let be = dir.path().join("be.pfm");
        let mut bytes = b"PF\n1 2\n1.0\n".to_vec();
        for v in [0.0f32, 0.0, 1.0, 1.0, 0.0, 0.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        fs::write(&be, bytes).unwrap();
        let (_, _, back) = read_rgb(&be).unwrap();
        assert_eq!(back, vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn malformed_pfm_is_an_error_not_a_panic() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("bad.pfm");
        let cases: [&[u8]; 6] = [
            b"",
            b"P6\n1 1\n255\n",
            b"PF\n2 2\n-1.0\n\x00\x00",
            b"PF\n0 2\n-1.0\n",
            b"PF\n99999999 99999999\n-1.0\n",
            b"PF\nx 2\n-1.0\n",
        ];
        for case in cases {
            fs::write(&path, case).unwrap();
            let err = read_rgb(&path).unwrap_err();
            assert!(err.to_string().contains("bad.pfm"), "{err}");
        }
    }

    #[test]
    fn exr_float_round_trip_is_bit_exact() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img.exr");
        let mut data = asymmetric_rgb();
        data[2] = 1.0e-30;
        data[5] = -123.456;
        data[8] = f32::INFINITY;
        data[13] = 65504.0 * 4.0;
        let img = RgbImage {
            width: 3,
            height: 2,
            data: &data,
        };
        let opts = OutputOptions {
            exr_precision: ExrPrecision::Float,
            ..OutputOptions::default()
        };
        write_color(&path, &img, &opts).unwrap();
        let (w, h, back) = read_rgb(&path).unwrap();
        assert_eq!((w, h), (3, 2));
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&data));
    }

    #[test]
    fn exr_half_round_trip_is_within_half_precision() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img.exr");
        let data = asymmetric_rgb();
        let img = RgbImage {
            width: 3,
            height: 2,
            data: &data,
        };
        write_color(&path, &img, &OutputOptions::default()).unwrap();
        let (w, h, back) = read_rgb(&path).unwrap();
        assert_eq!((w, h), (3, 2));
        for (&got, &want) in back.iter().zip(&data) {
            assert_eq!(got, f16::from_f32(want).to_f32());
            // Half floats have 11 significant bits: relative error <= 2^-11.
            assert!((got - want).abs() <= want.abs() * 4.9e-4, "{got} vs {want}");
        }
    }

    #[test]
    fn exr_depth_keeps_infinite_misses() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("depth.exr");
        let depth = [0.5f32, f32::INFINITY, 3.25, 1.0e6];
        let img = GrayImage {
            width: 2,
            height: 2,
            data: &depth,
        };
        let opts = OutputOptions {
            exr_precision: ExrPrecision::Float,
            ..OutputOptions::default()
        };
        write_aov_gray(&path, AovKind::Depth, &img, &opts).unwrap();
        let (_, _, back) = read_rgb(&path).unwrap();
        let expected: Vec<f32> = depth.iter().flat_map(|&v| [v; 3]).collect();
        assert_eq!(back, expected);
    }

    #[test]
    fn png_8_bit_round_trip_is_within_srgb_quantisation() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img.png");
        let mut data = asymmetric_rgb();
        data[0] = f32::NAN;
        data[1] = f32::INFINITY;
        data[2] = -1.0;
        let img = RgbImage {
            width: 3,
            height: 2,
            data: &data,
        };
        write_color(&path, &img, &OutputOptions::default()).unwrap();
        let (w, h, back) = read_rgb(&path).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(&back[..3], &[0.0, 1.0, 0.0]);
        for (&got, &want) in back.iter().zip(&data).skip(3) {
            assert_eq!(got, srgb_to_linear(f32::from(srgb8(want)) / 255.0));
            assert_eq!(srgb8(got), srgb8(want));
            // Half an 8-bit step of the curve, at most ~0.0045 in linear.
            assert!((got - want).abs() < 0.005, "{got} vs {want}");
        }
        // The raw codes are the sRGB-encoded values in top-down order.
        let raw = raw_png(&path).to_rgb8().into_raw();
        assert_eq!(raw[17], srgb8(data[17]));
    }

    #[test]
    fn png_16_bit_round_trip() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img16.png");
        let data = asymmetric_rgb();
        let img = RgbImage {
            width: 3,
            height: 2,
            data: &data,
        };
        let opts = OutputOptions {
            png_depth: PngDepth::Sixteen,
            ..OutputOptions::default()
        };
        write_color(&path, &img, &opts).unwrap();
        assert_eq!(raw_png(&path).color(), image::ColorType::Rgb16);
        let (_, _, back) = read_rgb(&path).unwrap();
        for (&got, &want) in back.iter().zip(&data) {
            assert_eq!(srgb16(got), srgb16(want));
            assert!((got - want).abs() < 3e-5, "{got} vs {want}");
        }
    }

    #[test]
    fn colour_png_is_tagged_srgb_with_valid_crc() {
        // CRC-32 of the IEND chunk type, present in every PNG file.
        assert_eq!(crc32(b"IEND".iter()), 0xAE42_6082);
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img.png");
        let data = [0.5f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        write_color(&path, &img, &OutputOptions::default()).unwrap();
        let bytes = fs::read(&path).unwrap();
        let srgb = [0, 0, 0, 1, b's', b'R', b'G', b'B', 0];
        assert_eq!(&bytes[PNG_AFTER_IHDR..PNG_AFTER_IHDR + 9], &srgb);
        let crc = crc32([b's', b'R', b'G', b'B', 0].iter());
        assert_eq!(
            &bytes[PNG_AFTER_IHDR + 9..PNG_AFTER_IHDR + 13],
            &crc.to_be_bytes()
        );
        // The png decoder checks chunk CRCs, so decoding proves the file
        // is still well formed.
        assert_eq!(raw_png(&path).to_rgb8().into_raw(), vec![188, 188, 188]);
    }

    #[test]
    fn depth_png_maps_near_white_far_grey_miss_black() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("depth.png");
        let depth = [2.0f32, 6.0, f32::INFINITY, 4.0, f32::NAN, 2.0];
        let img = GrayImage {
            width: 3,
            height: 2,
            data: &depth,
        };
        write_aov_gray(&path, AovKind::Depth, &img, &OutputOptions::default()).unwrap();
        let raw = raw_png(&path);
        assert_eq!(raw.color(), image::ColorType::L8);
        // Near 2.0 -> 255, far 6.0 -> 0.1 -> 26, midway 4.0 -> 0.55 -> 140.
        assert_eq!(raw.to_luma8().into_raw(), vec![255, 26, 0, 140, 0, 255]);

        let opts = OutputOptions {
            png_depth: PngDepth::Sixteen,
            ..OutputOptions::default()
        };
        write_aov_gray(&path, AovKind::Depth, &img, &opts).unwrap();
        let raw = raw_png(&path);
        assert_eq!(raw.color(), image::ColorType::L16);
        assert_eq!(raw.to_luma16().into_raw()[..3], [65535, 6554, 0]);
    }

    #[test]
    fn normal_png_maps_minus_one_one_to_unit_range() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("normal.png");
        let normals = [0.0f32, 0.0, 1.0, -1.0, 1.0, f32::NAN];
        let img = RgbImage {
            width: 2,
            height: 1,
            data: &normals,
        };
        write_aov_rgb(&path, AovKind::Normal, &img, &OutputOptions::default()).unwrap();
        let raw = raw_png(&path).to_rgb8().into_raw();
        assert_eq!(raw, vec![128, 128, 255, 0, 255, 0]);

        // EXR keeps the raw components.
        let exr = dir.path().join("normal.exr");
        write_aov_rgb(&exr, AovKind::Normal, &img, &OutputOptions::default()).unwrap();
        let (_, _, back) = read_rgb(&exr).unwrap();
        assert_eq!(&back[..5], &normals[..5]);
        assert!(back[5].is_nan());
    }

    #[test]
    fn rays_png_is_a_heat_map_normalised_by_the_maximum() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("rays.png");
        let rays = [0.0f32, 8.0, 4.0];
        let img = GrayImage {
            width: 3,
            height: 1,
            data: &rays,
        };
        write_aov_gray(&path, AovKind::Rays, &img, &OutputOptions::default()).unwrap();
        let raw = raw_png(&path).to_rgb8().into_raw();
        let code = |t: f32| heat_color(t).map(unorm8);
        assert_eq!(&raw[0..3], &code(0.0));
        assert_eq!(&raw[3..6], &code(1.0));
        assert_eq!(&raw[6..9], &code(0.5));
    }

    #[test]
    fn heat_color_ends_and_monotone_luminance() {
        assert_eq!(heat_color(0.0), INFERNO[0]);
        assert_eq!(heat_color(1.0), INFERNO[INFERNO.len() - 1]);
        assert_eq!(heat_color(-1.0), INFERNO[0]);
        assert_eq!(heat_color(f32::NAN), INFERNO[0]);
        assert_eq!(heat_color(2.0), INFERNO[INFERNO.len() - 1]);
        // Relative luminance after decoding the display values, which is
        // what a viewer perceives; it must rise strictly along the ramp.
        let luminance = |c: [f32; 3]| {
            let [r, g, b] = c.map(srgb_to_linear);
            0.2126 * r + 0.7152 * g + 0.0722 * b
        };
        let mut previous = -1.0f32;
        for i in 0..=1024 {
            let c = heat_color(i as f32 / 1024.0);
            assert!(c.iter().all(|v| (0.0..=1.0).contains(v)), "{c:?}");
            let y = luminance(c);
            assert!(
                y > previous,
                "luminance falls at step {i}: {y} <= {previous}"
            );
            previous = y;
        }
    }

    /// A directory that exists but takes no new files is not called missing (Linux's /proc
    /// answers "not found" to creating one).
    #[cfg(target_os = "linux")]
    #[test]
    fn a_directory_that_takes_no_files_is_not_called_missing() {
        let path = Path::new("/proc/whitted-test.png");
        let data = [0.5f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        let msg = write_color(path, &img, &OutputOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("files cannot be created in directory /proc"),
            "{msg}"
        );
        assert!(!msg.contains("does not exist"), "{msg}");
        assert!(!path.exists());
    }

    #[test]
    fn missing_directory_is_reported_and_nothing_is_created() {
        let dir = TempDir::new().unwrap();
        let missing = dir.path().join("no_such_dir");
        let path = missing.join("y.png");
        let data = [0.5f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        let err = write_color(&path, &img, &OutputOptions::default()).unwrap_err();
        let msg = err.to_string();
        assert_eq!(err.path(), path.as_path());
        assert!(msg.contains(&path.display().to_string()), "{msg}");
        assert!(
            msg.contains(&format!("directory {} does not exist", missing.display())),
            "{msg}"
        );
        assert!(!missing.exists());
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn parent_that_is_a_file_is_reported() {
        let dir = TempDir::new().unwrap();
        let file = dir.path().join("plain");
        fs::write(&file, b"x").unwrap();
        let path = file.join("y.pfm");
        let data = [0.5f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        let msg = write_color(&path, &img, &OutputOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("is not a directory"), "{msg}");
        assert_eq!(fs::read(&file).unwrap(), b"x");
    }

    #[cfg(unix)]
    #[test]
    fn read_only_directory_is_reported() {
        use std::os::unix::fs::PermissionsExt;
        let dir = TempDir::new().unwrap();
        let locked = dir.path().join("locked");
        fs::create_dir(&locked).unwrap();
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o555)).unwrap();
        // Root ignores permission bits, in which case there is nothing to
        // test here.
        let probe = locked.join("probe");
        if fs::write(&probe, b"").is_ok() {
            fs::remove_file(&probe).unwrap();
            return;
        }
        let path = locked.join("y.png");
        let data = [0.5f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        let msg = write_color(&path, &img, &OutputOptions::default())
            .unwrap_err()
            .to_string();
        assert!(msg.contains("permission denied"), "{msg}");
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).unwrap();
        assert!(entries(&locked).is_empty());
    }

    #[test]
    fn length_mismatch_keeps_the_old_target_and_leaves_no_temp() {
        let dir = TempDir::new().unwrap();
        let data = [0.5f32; 5];
        let img = RgbImage {
            width: 1,
            height: 2,
            data: &data,
        };
        for name in ["old.png", "old.exr", "old.pfm"] {
            let path = dir.path().join(name);
            fs::write(&path, b"old content").unwrap();
            let msg = write_color(&path, &img, &OutputOptions::default())
                .unwrap_err()
                .to_string();
            assert!(msg.contains(name) && msg.contains("5 values"), "{msg}");
            assert_eq!(fs::read(&path).unwrap(), b"old content");
        }
        let gray = GrayImage {
            width: 3,
            height: 1,
            data: &data,
        };
        let fresh = dir.path().join("fresh.exr");
        assert!(write_aov_gray(&fresh, AovKind::Depth, &gray, &OutputOptions::default()).is_err());
        assert!(!fresh.exists());
        assert_eq!(entries(dir.path()), vec!["old.exr", "old.pfm", "old.png"]);
    }

    #[test]
    fn encoder_failure_mid_write_removes_the_temp_file() {
        let dir = TempDir::new().unwrap();
        let target = dir.path().join("img.png");
        fs::write(&target, b"old content").unwrap();
        let err = write_atomic(&target, |w| {
            w.write_all(&[1u8; 100_000]).unwrap();
            Err("simulated encoder failure".to_string())
        })
        .unwrap_err();
        assert!(err.to_string().contains("simulated encoder failure"));
        assert_eq!(fs::read(&target).unwrap(), b"old content");
        assert_eq!(entries(dir.path()), vec!["img.png"]);

        let fresh = dir.path().join("fresh.png");
        assert!(write_atomic(&fresh, |_| Err("boom".to_string())).is_err());
        assert!(!fresh.exists());
        assert_eq!(entries(dir.path()), vec!["img.png"]);
    }

    #[test]
    fn successful_write_replaces_the_target_and_leaves_no_temp() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("img.pfm");
        fs::write(&path, b"old content").unwrap();
        let data = [0.25f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        write_color(&path, &img, &OutputOptions::default()).unwrap();
        assert_eq!(read_rgb(&path).unwrap(), (1, 1, vec![0.25; 3]));
        assert_eq!(entries(dir.path()), vec!["img.pfm"]);
    }

    #[test]
    fn empty_image_is_an_error() {
        let dir = TempDir::new().unwrap();
        let img = RgbImage {
            width: 0,
            height: 4,
            data: &[],
        };
        for name in ["a.png", "a.exr", "a.pfm"] {
            let path = dir.path().join(name);
            let msg = write_color(&path, &img, &OutputOptions::default())
                .unwrap_err()
                .to_string();
            assert!(msg.contains("empty"), "{msg}");
        }
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn format_is_chosen_by_extension_ignoring_case() {
        assert_eq!(
            ImageFormat::from_path(Path::new("a.PNG")).unwrap(),
            ImageFormat::Png
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("d/a.Exr")).unwrap(),
            ImageFormat::Exr
        );
        assert_eq!(
            ImageFormat::from_path(Path::new("a.pfm")).unwrap(),
            ImageFormat::Pfm
        );
        for bad in ["out.jpg", "out", "archive.png.gz"] {
            let msg = ImageFormat::from_path(Path::new(bad))
                .unwrap_err()
                .to_string();
            assert!(msg.contains(bad), "{msg}");
            for ext in [".png", ".exr", ".pfm"] {
                assert!(msg.contains(ext), "{msg}");
            }
        }
        // Writers refuse an unknown extension before touching the disk.
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("out.tiff");
        let data = [0.5f32; 3];
        let img = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        assert!(write_color(&path, &img, &OutputOptions::default()).is_err());
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn wrong_aov_kind_is_an_error() {
        let dir = TempDir::new().unwrap();
        let path = dir.path().join("a.exr");
        let data = [0.5f32; 3];
        let rgb = RgbImage {
            width: 1,
            height: 1,
            data: &data,
        };
        let gray = GrayImage {
            width: 3,
            height: 1,
            data: &data,
        };
        let opts = OutputOptions::default();
        assert!(write_aov_rgb(&path, AovKind::Depth, &rgb, &opts).is_err());
        assert!(write_aov_rgb(&path, AovKind::Rays, &rgb, &opts).is_err());
        assert!(write_aov_gray(&path, AovKind::Normal, &gray, &opts).is_err());
        assert!(write_aov_gray(&path, AovKind::Albedo, &gray, &opts).is_err());
        assert!(entries(dir.path()).is_empty());
        // Albedo is written exactly like colour.
        write_aov_rgb(&path, AovKind::Albedo, &rgb, &opts).unwrap();
        assert_eq!(read_rgb(&path).unwrap().2, vec![0.5; 3]);
    }

    #[test]
    fn reading_a_missing_or_corrupt_file_is_an_error() {
        let dir = TempDir::new().unwrap();
        let missing = dir.path().join("nope.exr");
        let msg = read_rgb(&missing).unwrap_err().to_string();
        assert!(
            msg.contains("cannot read") && msg.contains("nope.exr"),
            "{msg}"
        );
        assert!(msg.contains("does not exist"), "{msg}");
        for name in ["junk.png", "junk.exr"] {
            let path = dir.path().join(name);
            fs::write(&path, b"definitely not an image").unwrap();
            let msg = read_rgb(&path).unwrap_err().to_string();
            assert!(msg.contains(name), "{msg}");
        }
    }

    #[test]
    fn default_options_are_8_bit_png_and_half_exr() {
        let opts = OutputOptions::default();
        assert_eq!(opts.png_depth, PngDepth::Eight);
        assert_eq!(opts.exr_precision, ExrPrecision::Half);
    }
}
