//! A canvas for contact sheets: linear RGB pixels, rectangles, pasted images and text in an
//! embedded 8×8 bitmap font (`font8x8`, public domain), so that labels need no font files at run
//! time.

use whitted_core::Rgb;

/// Height of one line of text at scale 1, with spacing.
pub(crate) const LINE_HEIGHT: u32 = 10;

/// A linear RGB canvas, row 0 at the top.
pub(crate) struct Canvas {
    pub(crate) width: u32,
    pub(crate) height: u32,
    pub(crate) pixels: Vec<Rgb>,
}

impl Canvas {
    pub(crate) fn new(width: u32, height: u32, fill: Rgb) -> Canvas {
        Canvas {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }

    pub(crate) fn put(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            self.pixels[y as usize * self.width as usize + x as usize] = c;
        }
    }

    /// Pastes a `w`×`h` image with its top-left corner at (x, y), each pixel `zoom`×`zoom`.
    pub(crate) fn paste(&mut self, x: u32, y: u32, w: u32, h: u32, src: &[Rgb], zoom: u32) {
        for sy in 0..h * zoom {
            for sx in 0..w * zoom {
                let c = src[(sy / zoom * w + sx / zoom) as usize];
                self.put((x + sx) as i64, (y + sy) as i64, c);
            }
        }
    }

    /// The outline of a rectangle, `thickness` pixels inwards.
    pub(crate) fn outline(&mut self, x: u32, y: u32, w: u32, h: u32, thickness: u32, c: Rgb) {
        for t in 0..thickness {
            let (x0, y0) = ((x + t) as i64, (y + t) as i64);
            let (x1, y1) = ((x + w - 1 - t) as i64, (y + h - 1 - t) as i64);
            for xx in x0..=x1 {
                self.put(xx, y0, c);
                self.put(xx, y1, c);
            }
            for yy in y0..=y1 {
                self.put(x0, yy, c);
                self.put(x1, yy, c);
            }
        }
    }

    /// A line from `a` to `b` (pixel coordinates, pixel centres at half-integers): every pixel
    /// whose centre lies within `half_width` of the segment, or only those on the dashes of a
    /// `(on, off)` pattern measured along it. A zero-length line is a disc.
    pub(crate) fn line(
        &mut self,
        a: (f32, f32),
        b: (f32, f32),
        half_width: f32,
        c: Rgb,
        dash: Option<(f32, f32)>,
    ) {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let x_lo = (a.0.min(b.0) - half_width).floor().max(0.0) as i64;
        let y_lo = (a.1.min(b.1) - half_width).floor().max(0.0) as i64;
        let x_hi = (a.0.max(b.0) + half_width).ceil().min(self.width as f32) as i64;
        let y_hi = (a.1.max(b.1) + half_width).ceil().min(self.height as f32) as i64;
        for y in y_lo..y_hi {
            for x in x_lo..x_hi {
                let (px, py) = (x as f32 + 0.5 - a.0, y as f32 + 0.5 - a.1);
                let t = if len2 > 0.0 {
                    ((px * dx + py * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (px - t * dx, py - t * dy);
                if ex * ex + ey * ey > half_width * half_width {
                    continue;
                }
                if let Some((on, off)) = dash {
                    if (t * len2.sqrt()) % (on + off) >= on {
                        continue;
                    }
                }
                self.put(x, y, c);
            }
        }
    }

    /// Draws `text` (ASCII; anything else shows as `?`) with its top-left corner at (x, y), each
    /// font pixel `scale`×`scale`. Returns the width drawn.
    pub(crate) fn text(&mut self, x: u32, y: u32, text: &str, scale: u32, c: Rgb) -> u32 {
        let mut pen = x;
        for ch in text.chars() {
            let code = if ch.is_ascii() {
                ch as usize
            } else {
                b'?' as usize
            };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits >> col & 1 == 1 {
                        for dy in 0..scale {
                            for dx in 0..scale {
                                self.put(
                                    (pen + col * scale + dx) as i64,
                                    (y + row as u32 * scale + dy) as i64,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
            pen += 8 * scale;
        }
        pen - x
    }
}

/// Width of `text` at `scale`.
pub(crate) fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * 8 * scale
}

impl Canvas {
    /// Writes the sheet as an image file (atomically, in the format of `path`'s extension).
    pub(crate) fn write(&self, path: &std::path::Path) -> Result<(), crate::Failure> {
        let flat: Vec<f32> = self.pixels.iter().flat_map(|c| c.to_array()).collect();
        let img = crate::output::RgbImage {
            width: self.width,
            height: self.height,
            data: &flat,
        };
        crate::output::write_color(path, &img, &crate::output::OutputOptions::default())
            .map_err(|e| crate::Failure::Other(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_lights_the_glyph_pixels_only() {
        let mut c = Canvas::new(20, 10, Rgb::BLACK);
        let w = c.text(1, 1, "I", 1, Rgb::WHITE);
        assert_eq!(w, 8);
        let lit = c.pixels.iter().filter(|p| **p == Rgb::WHITE).count();
        // The font's "I" has a 4-pixel bar top and bottom and a 2-pixel stem on 5 rows.
        assert!(lit > 10 && lit < 30, "{lit} pixels lit");
        assert!(c.pixels[..20].iter().all(|p| *p == Rgb::BLACK));
    }
}
