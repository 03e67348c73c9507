//! The pictures of the course's `-render_samples FILE ZOOM` and `-render_filter FILE ZOOM`, laid
//! out as the assignment 7 film drew them (`FORMAT.md` §3 "A7"; the suite's references
//! `samples7_*` and `filter7_*` show it pixel for pixel):
//!
//! - samples: a (W·zoom) × (H·zoom) picture, each film pixel a zoom × zoom square, 0.2 grey where
//!   (i + j) is even and black where it is odd, with (i, j) counted from the bottom-left pixel as
//!   the course's image is; every sample is one picture pixel of its own colour, at
//!   ⌊(i + x)·zoom⌋, ⌊(j + y)·zoom⌋ for its offset (x, y) in the pixel, y upwards;
//! - filter: a (W·zoom + 1) × (H·zoom + 1) picture of the weight a sample at each point gets
//!   towards the centre pixel (W/2, H/2), the weight relative to the centre's as grey, over the
//!   pixels within the filter's support radius ⌈r − ½⌉; the other pixels are dark blue (0, 0, ½)
//!   and the pixel borders, every zoom-th picture row and column, blue (0, 0, 1).
//!
//! The weights come from the very [`Filter`] that reconstructs the image, and the samples are the
//! ones the renderer traced, so the pictures show what the render did.

use whitted_core::film::{Filter, Picture, Sample};
use whitted_core::Rgb;

/// The grey of the film pixels with (i + j) even, counted from the bottom left.
const SAMPLE_GREY: f32 = 0.2;
/// The film pixels beyond the filter's support radius.
const OUTSIDE_SUPPORT: Rgb = Rgb::new(0.0, 0.0, 0.5);
/// The pixel borders of the filter picture.
const PIXEL_BORDER: Rgb = Rgb::new(0.0, 0.0, 1.0);

/// The samples of a `width` × `height` film, `zoom` picture pixels per film pixel.
pub(crate) fn samples_picture(samples: &[Sample], width: u32, height: u32, zoom: u32) -> Picture {
    let (pw, ph) = (width * zoom, height * zoom);
    let mut pixels = Vec::with_capacity(pw as usize * ph as usize);
    for row in 0..ph {
        // The course's j counts from the bottom.
        let j = (ph - 1 - row) / zoom;
        for col in 0..pw {
            let i = col / zoom;
            pixels.push(if (i + j) % 2 == 0 {
                Rgb::splat(SAMPLE_GREY)
            } else {
                Rgb::BLACK
            });
        }
    }
    for s in samples {
        // Film y runs down from the top; the course's runs up from the bottom.
        let up = height as f32 - s.y;
        let col = ((s.x * zoom as f32).floor().max(0.0) as u32).min(pw - 1);
        let from_bottom = ((up * zoom as f32).floor().max(0.0) as u32).min(ph - 1);
        pixels[(ph - 1 - from_bottom) as usize * pw as usize + col as usize] = s.l;
    }
    Picture {
        width: pw,
        height: ph,
        pixels,
    }
}

/// The weights of `filter` around the centre pixel of a `width` × `height` film, `zoom` picture
/// pixels per film pixel.
pub(crate) fn filter_picture(filter: &Filter, width: u32, height: u32, zoom: u32) -> Picture {
    let (pw, ph) = (width * zoom + 1, height * zoom + 1);
    let (ci, cj) = (width / 2, height / 2);
    let reach = filter.reach();
    let peak = filter.eval(0.0, 0.0);
    let z = zoom as f32;
    let mut pixels = Vec::with_capacity(pw as usize * ph as usize);
    for row in 0..ph {
        let j = ph - 1 - row;
        for i in 0..pw {
            let c = if i % zoom == 0 || j % zoom == 0 {
                PIXEL_BORDER
            } else if (i / zoom).abs_diff(ci) > reach || (j / zoom).abs_diff(cj) > reach {
                OUTSIDE_SUPPORT
            } else {
                // The point i/zoom, j/zoom of the film, from the centre pixel's centre. The
                // course's filters are symmetric and include the edge of the box (|dx| ≤ r);
                // whitted's supports are half-open, [−r, r), so the weight is taken on the
                // closed side.
                let dx = i as f32 / z - (ci as f32 + 0.5);
                let dy = j as f32 / z - (cj as f32 + 0.5);
                Rgb::splat(filter.eval(-dx.abs(), -dy.abs()) / peak)
            };
            pixels.push(c);
        }
    }
    Picture {
        width: pw,
        height: ph,
        pixels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use whitted_core::film::FilterKind;

    fn at(p: &Picture, x: u32, y: u32) -> Rgb {
        p.pixels[(y * p.width + x) as usize]
    }

    #[test]
    fn samples_land_on_their_picture_pixel_counted_from_the_bottom() {
        let s = Sample {
            x: 1.25,
            y: 0.25,
            l: Rgb::new(1.0, 0.0, 0.0),
            weight: 1.0,
        };
        let p = samples_picture(&[s], 3, 2, 20);
        assert_eq!((p.width, p.height), (60, 40));
        // 0.25 below the top of a 2-pixel film is 1.75 up: course row 35, picture row 4.
        assert_eq!(at(&p, 25, 4), Rgb::new(1.0, 0.0, 0.0));
        // The bottom-left film pixel is grey, its right neighbour black; with an even height the
        // top-left one is black.
        assert_eq!(at(&p, 0, 39), Rgb::splat(SAMPLE_GREY));
        assert_eq!(at(&p, 20, 39), Rgb::BLACK);
        assert_eq!(at(&p, 0, 0), Rgb::BLACK);
        assert_eq!(
            p.pixels
                .iter()
                .filter(|&&c| c == Rgb::new(1.0, 0.0, 0.0))
                .count(),
            1
        );
    }

    #[test]
    fn the_filter_picture_has_the_kernels_shape_over_its_support() {
        let f = Filter::new(FilterKind::Tent, 1.7).unwrap();
        let p = filter_picture(&f, 9, 9, 20);
        assert_eq!((p.width, p.height), (181, 181));
        assert!((at(&p, 90, 90).r - 1.0).abs() < 1e-6);
        // 0.45 pixels left and 0.35 up of the centre: 1 − d/1.7.
        let want = 1.0 - (0.45f32 * 0.45 + 0.35 * 0.35).sqrt() / 1.7;
        assert!((at(&p, 81, 83).g - want).abs() < 1e-5);
        assert_eq!(at(&p, 80, 83), PIXEL_BORDER);
        // Support radius ⌈1.7 − ½⌉ = 2 pixels: the third pixel out is outside.
        assert_eq!(at(&p, 45, 90), Rgb::splat(0.0));
        assert_eq!(at(&p, 25, 90), OUTSIDE_SUPPORT);
        // The box includes its edge, |dx| = r, on both sides.
        let b = filter_picture(&Filter::new(FilterKind::Box, 1.7).unwrap(), 9, 9, 20);
        assert_eq!(at(&b, 56, 90), Rgb::splat(1.0));
        assert_eq!(at(&b, 124, 90), Rgb::splat(1.0));
        assert_eq!(at(&b, 55, 90), Rgb::BLACK);
    }
}
