//! The drawing of `whitted tree --svg` and `--png`: the rendered image with the tree's rays
//! projected through the scene's camera, and the same rays seen from the side. It is built once
//! as a list of marks, then written as SVG or rasterised onto a [`Canvas`] for PNG, so the two
//! files show the same thing.

use super::{kind_name, Loaded, PixelTrees};
use crate::output::srgb_to_linear;
use crate::sheet::Canvas;
use crate::Failure;
use std::fmt::Write as _;
use whitted_core::{Camera, RayKind, RayTree, Rgb, Vec3};

/// Where a world point lands on the film of `camera` for a `width`×`height` image (pixels), if
/// it is in front of the camera.
fn project(camera: &Camera, p: Vec3, width: u32, height: u32) -> Option<(f32, f32)> {
    let aspect = width as f32 / height as f32;
    let f = camera.frame();
    let d = p - f.origin;
    let z = d.dot(f.forward);
    let (sx, sy) = match *camera {
        Camera::Perspective { tan_half_fov, .. } => {
            if z <= 1e-4 {
                return None;
            }
            (
                d.dot(f.right) / (z * tan_half_fov),
                d.dot(f.up) / (z * tan_half_fov),
            )
        }
        Camera::Orthographic { size, .. } => {
            (d.dot(f.right) / (0.5 * size), d.dot(f.up) / (0.5 * size))
        }
    };
    Some((
        (sx / aspect + 1.0) * 0.5 * width as f32,
        (1.0 - sy) * 0.5 * height as f32,
    ))
}

/// A segment `a`→`b` cut to the part in front of the camera's near plane, in film pixels.
fn project_segment(
    camera: &Camera,
    a: Vec3,
    b: Vec3,
    w: u32,
    h: u32,
) -> Option<((f32, f32), (f32, f32))> {
    let f = camera.frame();
    let near = match camera {
        Camera::Perspective { .. } => 1e-3,
        Camera::Orthographic { .. } => f32::NEG_INFINITY,
    };
    let (za, zb) = ((a - f.origin).dot(f.forward), (b - f.origin).dot(f.forward));
    let (mut a, mut b) = (a, b);
    if za < near && zb < near {
        return None;
    }
    if za < near {
        a = a + (b - a) * ((near - za) / (zb - za));
    } else if zb < near {
        b = a + (b - a) * ((near - za) / (zb - za));
    }
    Some((project(camera, a, w, h)?, project(camera, b, w, h)?))
}

/// The part of segment `p`–`q` inside the rectangle [0, w] × [0, h] (Liang–Barsky), if any.
fn clip(p: (f32, f32), q: (f32, f32), (w, h): (f32, f32)) -> Option<((f32, f32), (f32, f32))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (den, num) in [(-dx, p.0), (dx, w - p.0), (-dy, p.1), (dy, h - p.1)] {
        if den == 0.0 {
            if num < 0.0 {
                return None;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some({
        (
            (p.0 + t0 * dx, p.1 + t0 * dy),
            (p.0 + t1 * dx, p.1 + t1 * dy),
        )
    })
}

/// The display colour (sRGB, 0–255) of a ray kind.
fn stroke(k: RayKind) -> [u8; 3] {
    match k {
        RayKind::Camera => [0xff, 0xff, 0xff],
        RayKind::Reflection => [0x00, 0xe5, 0xff],
        RayKind::Refraction => [0xff, 0x4f, 0xd8],
        RayKind::Shadow => [0xff, 0xd4, 0x00],
    }
}

/// The segments of a tree, as (kind, from, to, blocked) in world space; misses run out to
/// `far`, shadow rays to the light or their blocker.
fn segments(tree: &RayTree, far: f32) -> Vec<(RayKind, Vec3, Vec3, bool)> {
    let mut out = Vec::new();
    for n in &tree.nodes {
        out.push((n.kind, n.origin, n.end(far), false));
        for s in &n.shadows {
            if !s.traced {
                continue;
            }
            let (len, blocked) = match s.blocker {
                Some((t, _, _)) if t < s.distance => (t, true),
                _ => (s.distance.min(far), false),
            };
            out.push((RayKind::Shadow, s.origin, s.origin + s.dir * len, blocked));
        }
    }
    out
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        s.push(A[(n >> 18) as usize & 63] as char);
        s.push(A[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

/// One thing drawn, in drawing pixels (y down). Colours are sRGB bytes.
enum Mark {
    /// Text with its baseline's left end at (x, y).
    Text { x: f32, y: f32, text: String },
    /// A filled rectangle.
    Fill {
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        color: [u8; 3],
    },
    /// The rendered image, one drawing pixel per image pixel.
    Image { x: f32, y: f32 },
    /// A ray; `side` in the side view.
    Line {
        from: (f32, f32),
        to: (f32, f32),
        kind: RayKind,
        blocked: bool,
        side: bool,
    },
    /// The outline of the chosen pixel.
    Outline { x: f32, y: f32 },
    /// A filled disc (the camera in the side view).
    Disc { x: f32, y: f32, r: f32 },
}

/// The marks of the drawing, its size, and the image it shows.
pub(crate) struct Drawing<'a> {
    width: u32,
    height: u32,
    image: (&'a [Rgb], u32, u32),
    marks: Vec<Mark>,
}

const TEXT: [u8; 3] = [0xdd, 0xdd, 0xdd];
const BACKGROUND: [u8; 3] = [0x20, 0x20, 0x20];
const SIDE_BACKGROUND: [u8; 3] = [0x10, 0x10, 0x18];
const DASH: (f32, f32) = (4.0, 3.0);

/// Left, the rendered image (`color`, linear) with the rays projected by the scene's camera;
/// right, the same rays seen from the side (the camera's forward axis across, its up axis up).
pub(crate) fn drawing<'a>(l: &Loaded, trees: &PixelTrees, color: &'a [Rgb]) -> Drawing<'a> {
    let (w, h) = (l.cfg.width, l.cfg.height);
    let camera = &l.scene.camera;
    let bounds = l.scene.geometry.finite_bounds();
    let extent = if bounds.is_empty() || !bounds.is_finite() {
        10.0
    } else {
        (bounds.max - bounds.min).length().max(1e-3)
    };
    let far = 2.0 * extent;
    let side_w = h;
    let (top, side_x) = (20.0, (w + 10) as f32);
    let mut marks = vec![
        Mark::Fill {
            x: 0.0,
            y: 0.0,
            w: (w + side_w + 10) as f32,
            h: (h + 20) as f32,
            color: BACKGROUND,
        },
        Mark::Text {
            x: 4.0,
            y: 14.0,
            text: format!("pixel {},{}", trees.pixel.0, trees.pixel.1),
        },
        Mark::Text {
            x: (w + 14) as f32,
            y: 14.0,
            text: "side view".into(),
        },
        Mark::Image { x: 0.0, y: top },
    ];
    let all: Vec<_> = trees
        .samples
        .iter()
        .flat_map(|s| segments(&s.tree, far))
        .collect();
    for &(kind, a, b, blocked) in &all {
        let on_film =
            project_segment(camera, a, b, w, h).and_then(|(p, q)| clip(p, q, (w as f32, h as f32)));
        if let Some(((x0, y0), (x1, y1))) = on_film {
            marks.push(Mark::Line {
                from: (x0, y0 + top),
                to: (x1, y1 + top),
                kind,
                blocked,
                side: false,
            });
        }
    }
    marks.push(Mark::Outline {
        x: trees.pixel.0 as f32,
        y: trees.pixel.1 as f32 + top,
    });
    // Side view: coordinates (forward, up) relative to the camera, fitted to the panel.
    let f = camera.frame();
    let to2 = |p: Vec3| ((p - f.origin).dot(f.forward), (p - f.origin).dot(f.up));
    let mut pts: Vec<(f32, f32)> = vec![(0.0, 0.0)];
    for (_, a, b, _) in &all {
        pts.push(to2(*a));
        pts.push(to2(*b));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for (x, y) in &pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-3);
    let scale = (side_w as f32 - 20.0) / span;
    let map = |(x, y): (f32, f32)| {
        (
            side_x + 10.0 + (x - x0) * scale,
            top + h as f32 - 10.0 - (y - y0) * scale,
        )
    };
    marks.push(Mark::Fill {
        x: side_x,
        y: top,
        w: side_w as f32,
        h: h as f32,
        color: SIDE_BACKGROUND,
    });
    for &(kind, a, b, blocked) in &all {
        marks.push(Mark::Line {
            from: map(to2(a)),
            to: map(to2(b)),
            kind,
            blocked,
            side: true,
        });
    }
    let (cx, cy) = map((0.0, 0.0));
    marks.push(Mark::Disc {
        x: cx,
        y: cy,
        r: 3.0,
    });
    marks.push(Mark::Text {
        x: cx + 5.0,
        y: cy - 5.0,
        text: "camera".into(),
    });
    Drawing {
        width: w + side_w + 10,
        height: h + 20,
        image: (color, w, h),
        marks,
    }
}

fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

fn linear([r, g, b]: [u8; 3]) -> Rgb {
    let c = |v: u8| srgb_to_linear(v as f32 / 255.0);
    Rgb::new(c(r), c(g), c(b))
}

impl Drawing<'_> {
    /// The drawing as an SVG document, the image embedded as a PNG.
    pub(crate) fn svg(&self) -> Result<String, Failure> {
        let (color, w, h) = self.image;
        let png = super::png_of(color, w, h)?;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" font-family=\"monospace\" font-size=\"11\">",
            self.width, self.height
        );
        for m in &self.marks {
            let _ = match m {
                Mark::Text { x, y, text } => writeln!(
                    s,
                    "<text x=\"{x:.2}\" y=\"{y:.2}\" fill=\"{}\">{text}</text>",
                    hex(TEXT)
                ),
                Mark::Fill { x, y, w, h, color } => writeln!(
                    s,
                    "<rect x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" fill=\"{}\"/>",
                    hex(*color)
                ),
                Mark::Image { x, y } => writeln!(
                    s,
                    "<image x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" href=\"data:image/png;base64,{}\"/>",
                    base64(&png)
                ),
                Mark::Line {
                    from: (x0, y0),
                    to: (x1, y1),
                    kind,
                    blocked,
                    side,
                } => writeln!(
                    s,
                    "<line class=\"{}{}\" x1=\"{x0:.2}\" y1=\"{y0:.2}\" x2=\"{x1:.2}\" y2=\"{y1:.2}\" stroke=\"{}\" stroke-width=\"1.5\"{}/>",
                    if *side { "side " } else { "" },
                    kind_name(*kind),
                    hex(stroke(*kind)),
                    if *blocked {
                        format!(" stroke-dasharray=\"{} {}\"", DASH.0, DASH.1)
                    } else {
                        String::new()
                    }
                ),
                Mark::Outline { x, y } => writeln!(
                    s,
                    "<rect x=\"{x}\" y=\"{y}\" width=\"1\" height=\"1\" fill=\"none\" stroke=\"red\"/>"
                ),
                Mark::Disc { x, y, r } => writeln!(
                    s,
                    "<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"{r}\" fill=\"#fff\"/>"
                ),
            };
        }
        s.push_str("</svg>\n");
        Ok(s)
    }

    /// The drawing rasterised: lines 1.5 pixels wide, the font of the contact sheets.
    pub(crate) fn canvas(&self) -> Canvas {
        let mut c = Canvas::new(self.width, self.height, linear(BACKGROUND));
        for m in &self.marks {
            match m {
                Mark::Text { x, y, text } => {
                    // The SVG's y is the baseline of 11-pixel text; the font is 8 pixels tall.
                    let top = (*y - 8.0).max(0.0) as u32;
                    c.text(x.max(0.0) as u32, top, text, 1, linear(TEXT));
                }
                Mark::Fill { x, y, w, h, color } => {
                    let col = linear(*color);
                    for yy in *y as i64..(*y + *h) as i64 {
                        for xx in *x as i64..(*x + *w) as i64 {
                            c.put(xx, yy, col);
                        }
                    }
                }
                Mark::Image { x, y } => {
                    let (color, w, h) = self.image;
                    c.paste(*x as u32, *y as u32, w, h, color, 1);
                }
                Mark::Line {
                    from,
                    to,
                    kind,
                    blocked,
                    ..
                } => {
                    let dash = blocked.then_some(DASH);
                    c.line(*from, *to, 0.75, linear(stroke(*kind)), dash);
                }
                Mark::Outline { x, y } => {
                    let red = Rgb::new(1.0, 0.0, 0.0);
                    let (x, y) = (*x as i64, *y as i64);
                    for d in -1..=1 {
                        for (px, py) in [
                            (x + d, y - 1),
                            (x + d, y + 1),
                            (x - 1, y + d),
                            (x + 1, y + d),
                        ] {
                            c.put(px, py, red);
                        }
                    }
                }
                Mark::Disc { x, y, r } => c.line((*x, *y), (*x, *y), *r, Rgb::WHITE, None),
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn segments_are_clipped_to_the_image() {
        let r = (10.0, 5.0);
        assert_eq!(
            clip((1.0, 1.0), (2.0, 3.0), r),
            Some(((1.0, 1.0), (2.0, 3.0)))
        );
        assert_eq!(
            clip((-5.0, 2.0), (15.0, 2.0), r),
            Some(((0.0, 2.0), (10.0, 2.0)))
        );
        assert_eq!(
            clip((5.0, -5.0), (5.0, 10.0), r),
            Some(((5.0, 0.0), (5.0, 5.0)))
        );
        assert_eq!(clip((-1.0, -1.0), (-2.0, 7.0), r), None);
        assert_eq!(clip((11.0, 1.0), (20.0, 7.0), r), None);
    }
}
