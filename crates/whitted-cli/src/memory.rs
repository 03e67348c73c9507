//! Refusing, before rendering, an image this machine cannot hold.
//!
//! The image's size is limited per side ([`whitted_core::MAX_IMAGE_SIDE`]), but not by what the
//! machine has: a 32768×32768 render with every output variable needs about 94 GB at its peak,
//! and on a 24 GB machine the system ended it with no message (the kernel's out-of-memory
//! killer). [`check`] compares [`RenderConfig::peak_memory`] with the memory the process may
//! still take and, if it does not fit, says so before any work is done.
//!
//! What the process may take is [`whitted_scene::memory::available`] (the machine's and its
//! control groups'); where it is unknown (systems other than Linux), nothing is refused.

use whitted_core::{RenderConfig, TileRect};
use whitted_scene::memory::size_text;

/// `Err` with a sentence when a render under `cfg` cannot fit in the memory the process may
/// still take; `Ok` when it fits or that memory is unknown.
pub fn check(cfg: &RenderConfig) -> Result<(), String> {
    check_against(
        cfg,
        "render",
        cfg.peak_memory(),
        whitted_scene::memory::available(),
    )
}

/// [`check`] for `whitted render --dask`, whose film stays on the cluster: this process holds
/// the finished image twice, as the arrays the cluster's tiles are copied into and as the image
/// written.
pub(crate) fn check_developed(cfg: &RenderConfig) -> Result<(), String> {
    check_against(
        cfg,
        "render",
        2 * cfg.image_memory(),
        whitted_scene::memory::available(),
    )
}

/// `Err` with a sentence, "`what` needs about … of memory but … are available", when `need`
/// bytes do not fit in the memory the process may still take: for front ends that add up their
/// own needs (`whitted.distributed`, the finished images of all its frames).
pub fn check_bytes(need: u64, what: &str) -> Result<(), String> {
    match whitted_scene::memory::available() {
        Some(have) if need > have => Err(format!(
            "{what} needs about {} of memory but {} are available",
            size_text(need),
            size_text(have)
        )),
        _ => Ok(()),
    }
}

/// [`check`] for `whitted merge`, which holds the parts' tiles (about `parts_bytes`, the size of
/// their files) besides the film.
pub(crate) fn check_merge(cfg: &RenderConfig, parts_bytes: u64) -> Result<(), String> {
    check_against(
        cfg,
        "merge",
        cfg.film_memory() + parts_bytes,
        whitted_scene::memory::available(),
    )
}

/// [`check`] for `whitted render --tile I/N`, which holds the part's tiles `rects` and then their
/// file's bytes, about as many.
pub(crate) fn check_part(cfg: &RenderConfig, rects: &[TileRect]) -> Result<(), String> {
    check_part_against(cfg, rects, whitted_scene::memory::available())
}

/// [`check_part`] against `available` bytes (`None`: unknown).
fn check_part_against(
    cfg: &RenderConfig,
    rects: &[TileRect],
    available: Option<u64>,
) -> Result<(), String> {
    let need = 2 * cfg.tiles_memory(rects);
    match available {
        Some(have) if need > have => Err(format!(
            "this part of a {}x{} render needs about {} of memory but {} are available; split \
             the render into more parts (--tile I/N with a larger N)",
            cfg.width,
            cfg.height,
            size_text(need),
            size_text(have),
        )),
        _ => Ok(()),
    }
}

/// [`check`] of the `what` ("render", "merge") of an image under `cfg`, needing `need` bytes,
/// against `available` bytes (`None`: unknown).
fn check_against(
    cfg: &RenderConfig,
    what: &str,
    need: u64,
    available: Option<u64>,
) -> Result<(), String> {
    let a = cfg.aovs;
    let aovs = [a.depth, a.normal, a.albedo, a.rays, a.samples, a.ao]
        .iter()
        .filter(|on| **on)
        .count();
    match available {
        Some(have) if need > have => Err(format!(
            "a {}x{} {what}{} needs about {} of memory ({} bytes per pixel) but {} are \
             available; render it at a smaller size",
            cfg.width,
            cfg.height,
            match aovs {
                0 => String::new(),
                1 => " with 1 output variable".to_string(),
                n => format!(" with {n} output variables"),
            },
            size_text(need),
            need / (u64::from(cfg.width) * u64::from(cfg.height)),
            size_text(have),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(width: u32, height: u32, all_aovs: bool) -> RenderConfig {
        let mut c = RenderConfig {
            width,
            height,
            ..RenderConfig::default()
        };
        if all_aovs {
            let a = &mut c.aovs;
            (a.depth, a.normal, a.albedo, a.rays, a.samples, a.ao) =
                (true, true, true, true, true, true);
        }
        c
    }

    #[test]
    fn a_render_that_does_not_fit_is_refused_with_its_figures() {
        let big = cfg(32768, 32768, true);
        let msg =
            check_against(&big, "render", big.peak_memory(), Some(24_000_000_000)).unwrap_err();
        assert!(
            msg.starts_with("a 32768x32768 render with 6 output variables needs about"),
            "{msg}"
        );
        assert!(msg.contains("but 24.0 GB are available"), "{msg}");
        // What fits, or where the memory is unknown, is not refused.
        let need = big.peak_memory();
        assert!(check_against(&big, "render", need, Some(need)).is_ok());
        assert!(check_against(&big, "render", need, None).is_ok());
        let small = cfg(1920, 1080, false);
        assert!(check_against(&small, "render", small.peak_memory(), Some(24_000_000_000)).is_ok());
        // A merge also holds its parts.
        let msg = check_against(&big, "merge", need + 1, Some(need)).unwrap_err();
        assert!(
            msg.starts_with("a 32768x32768 merge with 6 output variables"),
            "{msg}"
        );
    }

    #[test]
    fn a_render_needs_its_image_and_a_few_bands_of_sums_not_a_whole_film() {
        // 32768x32768 without output variables, on one thread: the 12 bytes a pixel of its
        // colour, 4 for encoding it, and (1 + 1)·(2·0 + 1) bands of 32 rows of sums: 17.2 GB,
        // which fits in 24 GB, where a film of the whole image (44 bytes a pixel) would not.
        let mut c = cfg(32768, 32768, false);
        c.threads = Some(1);
        let px = 32768u64 * 32768;
        let bands = 2 * 32 * 32768 * 32;
        let tile = 32 * 32 * 32;
        assert_eq!(c.peak_memory(), px * 16 + bands + tile);
        let have = Some(24_000_000_000);
        assert!(check_against(&c, "render", c.peak_memory(), have).is_ok());
        assert!(check_against(&c, "merge", c.film_memory(), have).is_err());
        // A wider filter keeps more bands open: Lanczos reaches 3 pixels, tiles of 2 make
        // d = 2, and 4 threads keep (4 + 1)·(2·2 + 1) bands of 2 rows open.
        c.filter = whitted_core::Filter::new(whitted_core::FilterKind::Lanczos, 3.0).unwrap();
        (c.tile_size, c.threads) = (2, Some(4));
        let bands = 25 * 2 * 32768 * 32;
        let tile = 4 * (8 * 8 * 32);
        assert_eq!(c.peak_memory(), px * 16 + bands + tile);
        // The --dask path holds the image twice: 25.8 GB.
        assert_eq!(2 * c.image_memory(), px * 24);
        assert!(check_against(&c, "render", 2 * c.image_memory(), have).is_err());
    }

    #[test]
    fn a_part_that_does_not_fit_is_refused() {
        let big = cfg(32768, 32768, false);
        let all = whitted_core::tiles(&big);
        // A box filter reaches no neighbour: the sums cover the tiles' own pixels, 32 bytes
        // each, and the part's file as many again.
        assert_eq!(big.tiles_memory(&all), 32768 * 32768 * 32);
        let msg = check_part_against(&big, &all, Some(24_000_000_000)).unwrap_err();
        assert!(
            msg.contains("needs about 68.7 GB of memory but 24.0 GB are available"),
            "{msg}"
        );
        assert!(msg.contains("--tile I/N with a larger N"), "{msg}");
        let eighth = &all[..all.len() / 8];
        assert!(check_part_against(&big, eighth, Some(24_000_000_000)).is_ok());
    }
}
