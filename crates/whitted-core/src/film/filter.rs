//! Reconstruction filters: how much a sample counts towards a pixel, by its offset from the
//! pixel's centre.
//!
//! Every filter is normalised so that its integral over the plane is 1 and is zero outside its
//! support. Normalisation does not change an image (each pixel is Σw·L / Σw) but it makes the
//! kernels comparable and the property testable, as pbrt does (`src/pbrt/filters_test.cpp`).
//!
//! | kind       | 2-D shape                                   | support          | default radius |
//! |------------|---------------------------------------------|------------------|----------------|
//! | `box`      | constant                                    | square, half-open [−r, r)² | 0.5  |
//! | `tent`     | cone 1 − d/r (the lecture's "cone filter")  | disc d < r       | 1.0            |
//! | `gaussian` | exp(−d²/2σ²) − exp(−r²/2σ²), σ = r/2         | disc d < r       | 1.0            |
//! | `mitchell` | separable Mitchell–Netravali, B = C = 1/3   | square (−r, r)²  | 2.0            |
//! | `lanczos`  | separable sinc(x)·sinc(x/τ), τ = r          | square (−r, r)²  | 2.0            |
//!
//! d is the distance from the pixel centre in pixels. The box of radius 0.5 is the plain average
//! of the samples inside each pixel; its half-open support gives a sample on a pixel border to
//! exactly one pixel. The Gaussian's σ = r/2 is the 6.837 course's "support ≈ 2σ" (so the course's
//! `-gaussian_filter s` is `gaussian` with radius 2s); [`Filter::gaussian`] takes both. Mitchell
//! and Lanczos have negative lobes, so a pixel can get a negative weight from a sample; the
//! normalisation by Σw keeps flat regions exact.
//!
//! ```toml
//! [render]
//! filter = "mitchell"    # box | tent | gaussian | mitchell | lanczos
//! filter_radius = 2.0    # in pixels; optional, the table's default otherwise
//! ```
//!
//! References: D. P. Mitchell and A. N. Netravali, "Reconstruction Filters in Computer Graphics",
//! SIGGRAPH 1988; C. E. Duchon, "Lanczos Filtering in One and Two Dimensions", 1979.

use std::f64::consts::PI;

/// Smallest accepted radius, in pixels (a box narrower than this would weigh a sample 25 times).
pub const MIN_FILTER_RADIUS: f32 = 0.1;
/// Largest accepted radius, in pixels; it bounds the padding of film tiles.
pub const MAX_FILTER_RADIUS: f32 = 8.0;

/// The filter shapes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FilterKind {
    /// Constant over a square.
    #[default]
    Box,
    /// Radial cone.
    Tent,
    /// Radial truncated Gaussian.
    Gaussian,
    /// Separable Mitchell–Netravali cubic.
    Mitchell,
    /// Separable windowed sinc.
    Lanczos,
}

impl FilterKind {
    /// Every kind, in the order of the docs.
    pub const ALL: [FilterKind; 5] = [
        FilterKind::Box,
        FilterKind::Tent,
        FilterKind::Gaussian,
        FilterKind::Mitchell,
        FilterKind::Lanczos,
    ];

    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Box => "box",
            FilterKind::Tent => "tent",
            FilterKind::Gaussian => "gaussian",
            FilterKind::Mitchell => "mitchell",
            FilterKind::Lanczos => "lanczos",
        }
    }

    /// The kind called `name`.
    pub fn from_name(name: &str) -> Option<FilterKind> {
        FilterKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The radius used when none is given, in pixels.
    pub fn default_radius(self) -> f32 {
        match self {
            FilterKind::Box => 0.5,
            FilterKind::Tent | FilterKind::Gaussian => 1.0,
            FilterKind::Mitchell | FilterKind::Lanczos => 2.0,
        }
    }
}

/// A reconstruction filter: a kind, a radius in pixels, its shape parameter and its normalisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filter {
    kind: FilterKind,
    radius: f32,
    /// σ for the Gaussian, B (with C = (1 − B)/2) for Mitchell, τ for Lanczos; unused otherwise.
    param: f32,
    /// The factor making the integral 1.
    norm: f32,
}

impl Default for Filter {
    fn default() -> Self {
        Filter::new(FilterKind::Box, 0.5).expect("the default box filter is valid")
    }
}

impl Filter {
    /// A filter of `kind` and `radius` (pixels) with the default shape parameter.
    pub fn new(kind: FilterKind, radius: f32) -> Result<Filter, String> {
        match kind {
            FilterKind::Gaussian => Filter::gaussian(radius, 0.5 * radius),
            FilterKind::Mitchell => Filter::mitchell(radius, 1.0 / 3.0),
            FilterKind::Lanczos => Filter::lanczos(radius, radius),
            FilterKind::Box | FilterKind::Tent => Filter::build(kind, radius, 0.0),
        }
    }

    /// A filter of `kind` with its default radius.
    pub fn with_default_radius(kind: FilterKind) -> Filter {
        Filter::new(kind, kind.default_radius()).expect("default radii are valid")
    }

    /// A Gaussian of standard deviation `sigma` truncated (and shifted to zero) at `radius`.
    pub fn gaussian(radius: f32, sigma: f32) -> Result<Filter, String> {
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Err(format!("the Gaussian's sigma must be > 0, found {sigma}"));
        }
        Filter::build(FilterKind::Gaussian, radius, sigma)
    }

    /// Mitchell–Netravali with parameter `b` and c = (1 − b)/2 (their recommended line).
    pub fn mitchell(radius: f32, b: f32) -> Result<Filter, String> {
        if !(0.0..=1.0).contains(&b) {
            return Err(format!("Mitchell's B must be in [0, 1], found {b}"));
        }
        Filter::build(FilterKind::Mitchell, radius, b)
    }

    /// Windowed sinc sinc(x)·sinc(x/τ) cut at `radius`.
    pub fn lanczos(radius: f32, tau: f32) -> Result<Filter, String> {
        if !(tau > 0.0 && tau.is_finite()) {
            return Err(format!("Lanczos' tau must be > 0, found {tau}"));
        }
        Filter::build(FilterKind::Lanczos, radius, tau)
    }

    fn build(kind: FilterKind, radius: f32, param: f32) -> Result<Filter, String> {
        if !(MIN_FILTER_RADIUS..=MAX_FILTER_RADIUS).contains(&radius) {
            return Err(format!(
                "the {} filter's radius must be between {MIN_FILTER_RADIUS} and {MAX_FILTER_RADIUS} pixels, found {radius}",
                kind.name()
            ));
        }
        let mut f = Filter {
            kind,
            radius,
            param,
            norm: 1.0,
        };
        f.norm = (1.0 / f.unnormalised_integral()) as f32;
        Ok(f)
    }

    /// The shape.
    pub fn kind(&self) -> FilterKind {
        self.kind
    }

    /// The radius in pixels: the weight is zero where |dx| or |dy| (square supports) or the
    /// distance (disc supports) reaches it.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// How many pixels beyond its own a sample can reach on each side: ⌈r − ½⌉.
    pub fn reach(&self) -> u32 {
        (self.radius - 0.5).ceil().max(0.0) as u32
    }

    /// The weight of a sample at offset `(dx, dy)` pixels from a pixel's centre.
    #[inline]
    pub fn eval(&self, dx: f32, dy: f32) -> f32 {
        let r = self.radius;
        let w = match self.kind {
            FilterKind::Box => {
                if (-r..r).contains(&dx) && (-r..r).contains(&dy) {
                    1.0
                } else {
                    0.0
                }
            }
            FilterKind::Tent => (1.0 - (dx * dx + dy * dy).sqrt() / r).max(0.0),
            FilterKind::Gaussian => {
                let d2 = dx * dx + dy * dy;
                if d2 >= r * r {
                    0.0
                } else {
                    let s2 = 2.0 * self.param * self.param;
                    (-d2 / s2).exp() - (-r * r / s2).exp()
                }
            }
            FilterKind::Mitchell => self.mitchell_1d(dx) * self.mitchell_1d(dy),
            FilterKind::Lanczos => self.lanczos_1d(dx) * self.lanczos_1d(dy),
        };
        w * self.norm
    }

    /// For the separable filters (box, Mitchell, Lanczos), the unnormalised 1-D factor at `d`, so
    /// that `eval(dx, dy) == (factor(dx) * factor(dy)) * norm` bit for bit; `None` for the radial
    /// ones. The film uses it to evaluate 2r + 2r factors per sample instead of (2r)² weights.
    #[inline]
    pub(crate) fn separable_factor(&self, d: f32) -> Option<f32> {
        let r = self.radius;
        match self.kind {
            FilterKind::Box => Some(if (-r..r).contains(&d) { 1.0 } else { 0.0 }),
            FilterKind::Mitchell => Some(self.mitchell_1d(d)),
            FilterKind::Lanczos => Some(self.lanczos_1d(d)),
            FilterKind::Tent | FilterKind::Gaussian => None,
        }
    }

    /// The factor that makes the integral 1.
    #[inline]
    pub(crate) fn norm(&self) -> f32 {
        self.norm
    }

    /// Mitchell–Netravali's cubic, stretched from its natural support (−2, 2) to (−r, r).
    fn mitchell_1d(&self, x: f32) -> f32 {
        let (b, c) = (self.param, 0.5 * (1.0 - self.param));
        let x = (2.0 * x / self.radius).abs();
        let k = if x < 1.0 {
            (12.0 - 9.0 * b - 6.0 * c) * x * x * x
                + (-18.0 + 12.0 * b + 6.0 * c) * x * x
                + (6.0 - 2.0 * b)
        } else if x < 2.0 {
            (-b - 6.0 * c) * x * x * x
                + (6.0 * b + 30.0 * c) * x * x
                + (-12.0 * b - 48.0 * c) * x
                + (8.0 * b + 24.0 * c)
        } else {
            0.0
        };
        k / 6.0
    }

    fn lanczos_1d(&self, x: f32) -> f32 {
        if x.abs() >= self.radius {
            return 0.0;
        }
        sinc(x) * sinc(x / self.param)
    }

    /// ∫∫ of the shape before normalisation: closed forms where they exist, Simpson's rule on the
    /// 1-D factor of Lanczos.
    fn unnormalised_integral(&self) -> f64 {
        let r = self.radius as f64;
        match self.kind {
            FilterKind::Box => 4.0 * r * r,
            FilterKind::Tent => PI * r * r / 3.0,
            FilterKind::Gaussian => {
                let s2 = (self.param as f64).powi(2);
                let tail = (-r * r / (2.0 * s2)).exp();
                2.0 * PI * s2 * (1.0 - tail) - PI * r * r * tail
            }
            // The cubic integrates to 1 over (−2, 2) for every B, C; stretching by r/2 per axis.
            FilterKind::Mitchell => (r / 2.0) * (r / 2.0),
            FilterKind::Lanczos => {
                let n = 4096;
                let h = 2.0 * r / n as f64;
                let f = |i: usize| self.lanczos_1d((-r + i as f64 * h) as f32) as f64;
                let mut s = f(0) + f(n);
                for i in 1..n {
                    s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i);
                }
                let one_d = s * h / 3.0;
                one_d * one_d
            }
        }
    }
}

fn sinc(x: f32) -> f32 {
    if x.abs() < 1e-5 {
        1.0
    } else {
        let px = std::f32::consts::PI * x;
        px.sin() / px
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind at its default radius and at two others, including the course's radii.
    fn filters() -> Vec<Filter> {
        let mut out = Vec::new();
        for kind in FilterKind::ALL {
            for r in [kind.default_radius(), 0.5, 1.7, 2.3] {
                out.push(Filter::new(kind, r).unwrap());
            }
        }
        out
    }

    /// Midpoint rule on a grid over [−r−1, r+1]², a different quadrature from the one that
    /// normalised Lanczos.
    fn integral(f: &Filter) -> f64 {
        let extent = f.radius() as f64 + 1.0;
        let n = 1200;
        let h = 2.0 * extent / n as f64;
        let mut s = 0.0;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (
                    -extent + (i as f64 + 0.5) * h,
                    -extent + (j as f64 + 0.5) * h,
                );
                s += f.eval(x as f32, y as f32) as f64;
            }
        }
        s * h * h
    }

    #[test]
    fn every_filter_integrates_to_one() {
        for f in filters() {
            let i = integral(&f);
            // The midpoint rule's error on the box's discontinuous edge is ≈ h·perimeter/2 ≈ 0.3 %
            // at the narrowest box; smooth kernels come out within 0.05 %.
            let tol = if f.kind() == FilterKind::Box {
                4e-3
            } else {
                5e-4
            };
            assert!(
                (i - 1.0).abs() < tol,
                "{:?} r {}: ∫ = {i}",
                f.kind(),
                f.radius()
            );
        }
    }

    #[test]
    fn every_filter_is_zero_at_and_beyond_its_radius() {
        for f in filters() {
            let r = f.radius();
            for k in 0..360 {
                let a = (k as f32).to_radians();
                let (c, s) = (a.cos(), a.sin());
                let m = c.abs().max(s.abs());
                for scale in [1.0f32, 1.001, 1.5, 3.0] {
                    // The box's support is half-open, [−r, r)², so only its +r side is outside.
                    if f.kind() == FilterKind::Box && scale == 1.0 && (c < -1e-6 || s < -1e-6) {
                        continue;
                    }
                    // At exactly r on a diagonal, square supports still see |dx| < r; push out to
                    // where the larger of |dx|, |dy| reaches r.
                    // The larger coordinate is set to exactly ±r·scale, so rounding cannot
                    // pull the point back inside.
                    let (dx, dy) = if c.abs() >= s.abs() {
                        (r * scale * c.signum(), r * scale * s / m)
                    } else {
                        (r * scale * c / m, r * scale * s.signum())
                    };
                    assert_eq!(f.eval(dx, dy), 0.0, "{:?} r {r} at ({dx}, {dy})", f.kind());
                }
            }
            assert!(f.eval(0.0, 0.0) > 0.0);
        }
    }

    #[test]
    fn radial_filters_fall_off_with_distance_and_mitchell_has_negative_lobes() {
        for kind in [FilterKind::Tent, FilterKind::Gaussian] {
            let f = Filter::with_default_radius(kind);
            let w: Vec<f32> = (0..10).map(|i| f.eval(i as f32 * 0.1, 0.0)).collect();
            assert!(w.windows(2).all(|p| p[1] < p[0]), "{kind:?} {w:?}");
            assert_eq!(f.eval(0.3, 0.4), f.eval(0.5, 0.0));
        }
        let m = Filter::with_default_radius(FilterKind::Mitchell);
        assert!(m.eval(1.5, 0.0) < 0.0);
        let l = Filter::with_default_radius(FilterKind::Lanczos);
        assert!(l.eval(1.5, 0.0) < 0.0);
    }

    #[test]
    fn separable_factors_reproduce_eval_bit_for_bit() {
        for f in filters() {
            for (dx, dy) in [
                (0.0f32, 0.0f32),
                (0.3, -0.7),
                (-1.2, 0.45),
                (1.9, 1.9),
                (0.5, -0.5),
            ] {
                if let (Some(a), Some(b)) = (f.separable_factor(dx), f.separable_factor(dy)) {
                    assert_eq!((a * b) * f.norm(), f.eval(dx, dy), "{:?}", f.kind());
                }
            }
        }
    }

    #[test]
    fn reach_counts_the_pixels_a_sample_can_touch() {
        let reach = |r| Filter::new(FilterKind::Box, r).unwrap().reach();
        assert_eq!(reach(0.5), 0);
        assert_eq!(reach(1.0), 1);
        assert_eq!(reach(1.5), 1);
        assert_eq!(reach(2.0), 2);
        assert!(Filter::new(FilterKind::Tent, 0.0).is_err());
        assert!(Filter::new(FilterKind::Tent, 9.0).is_err());
    }
}
