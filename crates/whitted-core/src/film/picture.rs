//! Pictures of the sampling machinery itself, as the 6.837 course's `-render_samples` and
//! `-render_filter` draw them: where the samples of a pixel region fell, and the shape of a
//! filter over the pixel grid.
//!
//! Both return a [`Picture`] of linear RGB pixels, `zoom` picture pixels per film pixel; writing it
//! to a file is the caller's business.

use super::{Filter, Sample};
use crate::color::Rgb;
use crate::render::TileRect;

/// A linear RGB picture, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGB, row-major.
    pub pixels: Vec<Rgb>,
}

impl Picture {
    fn new(width: u32, height: u32, fill: Rgb) -> Picture {
        Picture {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }

    fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[y as usize * self.width as usize + x as usize] = c;
        }
    }
}

/// The two greys of the film-pixel checkerboard behind the samples (linear; sRGB ≈ 50 and 80).
const PIXEL_GREYS: [f32; 2] = [0.03, 0.08];

/// The samples that fell in `region` (film pixels), drawn `zoom` times enlarged over a
/// checkerboard of the film's pixels: each sample is a dot of its own colour with a thin ring of
/// the opposite brightness, and a sample that stands for an area (adaptive sampling) also shows
/// its square's outline.
pub fn sample_pattern(samples: &[Sample], region: TileRect, zoom: u32) -> Picture {
    let zoom = zoom.max(1);
    let mut pic = Picture::new(region.width() * zoom, region.height() * zoom, Rgb::BLACK);
    for py in 0..pic.height {
        for px in 0..pic.width {
            let parity = ((px / zoom) + (py / zoom)) % 2;
            pic.put(
                px as i64,
                py as i64,
                Rgb::splat(PIXEL_GREYS[parity as usize]),
            );
        }
    }
    let to_pic = |v: f32, origin: u32| ((v - origin as f32) * zoom as f32) as f64;
    let inside = |s: &Sample| {
        s.x >= region.x0 as f32
            && s.x < region.x1 as f32
            && s.y >= region.y0 as f32
            && s.y < region.y1 as f32
    };
    for s in samples.iter().filter(|s| inside(s)) {
        if s.weight < 1.0 {
            let half = 0.5 * s.weight.sqrt() * zoom as f32;
            let (cx, cy) = (to_pic(s.x, region.x0), to_pic(s.y, region.y0));
            let (x0, x1) = (
                (cx - half as f64).round() as i64,
                (cx + half as f64).round() as i64,
            );
            let (y0, y1) = (
                (cy - half as f64).round() as i64,
                (cy + half as f64).round() as i64,
            );
            let line = Rgb::new(0.25, 0.25, 0.35);
            for x in x0..=x1 {
                pic.put(x, y0, line);
                pic.put(x, y1, line);
            }
            for y in y0..=y1 {
                pic.put(x0, y, line);
                pic.put(x1, y, line);
            }
        }
    }
    // Dots shrink as samples crowd, so that 64 samples in a pixel still read as separate dots.
    let n_inside = samples.iter().filter(|s| inside(s)).count().max(1);
    let per_pixel = n_inside as f64 / region.area().max(1) as f64;
    let radius = (0.15 * zoom as f64 / per_pixel.sqrt()).clamp(1.2, 4.0);
    for s in samples.iter().filter(|s| inside(s)) {
        let (cx, cy) = (to_pic(s.x, region.x0), to_pic(s.y, region.y0));
        let colour = s.l.map(|c| c.clamp(0.0, 1.0));
        let ring = if colour.luminance() > 0.3 {
            Rgb::BLACK
        } else {
            Rgb::splat(0.8)
        };
        // Small dots go without a ring, which would outweigh them, unless they are too dark to
        // see on the grey pixels.
        let dark = colour.luminance() < 0.1;
        let r_out = if radius >= 2.0 || dark {
            radius + 1.0
        } else {
            radius
        };
        for dy in -(r_out.ceil() as i64)..=(r_out.ceil() as i64) {
            for dx in -(r_out.ceil() as i64)..=(r_out.ceil() as i64) {
                let (x, y) = (cx.floor() as i64 + dx, cy.floor() as i64 + dy);
                let d = ((x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2)).sqrt();
                if d <= radius {
                    pic.put(x, y, colour);
                } else if d <= r_out {
                    pic.put(x, y, ring);
                }
            }
        }
    }
    pic
}

/// The filter centred on the middle pixel of a `width`×`height` film, drawn `zoom` times
/// enlarged: grey is the weight relative to the centre's, red a negative weight, and blue lines
/// are the film's pixel borders.
pub fn filter_kernel(filter: &Filter, width: u32, height: u32, zoom: u32) -> Picture {
    let zoom = zoom.max(1);
    let mut pic = Picture::new(width * zoom, height * zoom, Rgb::BLACK);
    let (cx, cy) = ((width / 2) as f32 + 0.5, (height / 2) as f32 + 0.5);
    let peak = filter.eval(0.0, 0.0);
    for py in 0..pic.height {
        for px in 0..pic.width {
            let (fx, fy) = (
                (px as f32 + 0.5) / zoom as f32,
                (py as f32 + 0.5) / zoom as f32,
            );
            let w = filter.eval(fx - cx, fy - cy) / peak;
            let mut c = if w >= 0.0 {
                Rgb::splat(w)
            } else {
                Rgb::new(-w, 0.0, 0.0)
            };
            if px % zoom == 0 || py % zoom == 0 {
                c = c * 0.5 + Rgb::new(0.0, 0.0, 0.5);
            }
            pic.put(px as i64, py as i64, c);
        }
    }
    pic
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::FilterKind;

    #[test]
    fn kernel_picture_peaks_at_the_centre_and_is_black_beyond_the_radius() {
        let f = Filter::new(FilterKind::Tent, 1.7).unwrap();
        let pic = filter_kernel(&f, 9, 9, 20);
        assert_eq!((pic.width, pic.height), (180, 180));
        let at = |x: u32, y: u32| pic.pixels[(y * 180 + x) as usize];
        // The centre pixel's centre is at (90, 90) in the picture.
        assert!((at(90, 91).r - 1.0).abs() < 0.05);
        // 2 pixels = 40 picture pixels away is beyond 1.7: black, off the grid lines.
        assert_eq!(at(131, 91), Rgb::BLACK);
    }

    #[test]
    fn sample_picture_shows_each_sample_in_its_colour() {
        let s = Sample {
            x: 1.5,
            y: 0.25,
            l: Rgb::new(1.0, 0.0, 0.0),
            weight: 1.0,
        };
        let region = TileRect {
            x0: 0,
            y0: 0,
            x1: 3,
            y1: 2,
        };
        let pic = sample_pattern(&[s], region, 20);
        assert_eq!((pic.width, pic.height), (60, 40));
        assert_eq!(pic.pixels[(5 * 60 + 30) as usize], Rgb::new(1.0, 0.0, 0.0));
        // Far from the sample: the film pixel checkerboard.
        assert_eq!(
            pic.pixels[(30 * 60 + 5) as usize],
            Rgb::splat(PIXEL_GREYS[1])
        );
    }
}
