//! Lights: point, directional and spot, each answering "how much light reaches point p, from
//! which direction, and from how far" ([`Light::sample_li`]).
//!
//! ```toml
//! [[lights]]
//! type = "point"
//! position = [0, 5, 0]
//! color = [1, 1, 1]
//! attenuation = [1, 0, 0.1]   # constant, linear, quadratic: I / (c + l·d + q·d²)
//!
//! [[lights]]
//! type = "directional"
//! direction = [0, -1, 0]      # the way the light travels
//! color = [0.5, 0.5, 0.5]
//!
//! [[lights]]
//! type = "spot"
//! position = [0, 5, 0]
//! direction = [0, -1, 0]
//! color = [1, 1, 1]
//! cone_angle = 30             # degrees from the axis to the edge of the beam
//! falloff_angle = 20          # degrees where the smooth falloff to the edge begins
//! ```
//!
//! The ambient light is a scene-wide colour, not a `Light`.

pub mod area;

pub use area::{AreaLight, AreaShape};

use crate::color::Rgb;
use crate::math::{Float, Point3, Vec3};
use crate::sampling::rng::hash;

/// Light arriving at a point from one light.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the point towards the light.
    pub wi: Vec3,
    /// The incident radiance-like colour (intensity after attenuation and beam shape).
    pub li: Rgb,
    /// The light's position, or `None` for a light at infinity.
    pub position: Option<Point3>,
}

/// A light source.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// An isotropic point light.
    Point(PointLight),
    /// Parallel light from infinitely far.
    Directional(DirectionalLight),
    /// A point light emitting in a cone.
    Spot(SpotLight),
    /// A rectangle, disk or sphere casting soft shadows ([`area`]).
    Area(AreaLight),
}

/// Constant, linear and quadratic distance attenuation: I / (c + l·d + q·d²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attenuation {
    /// Constant term.
    pub constant: Float,
    /// Linear term.
    pub linear: Float,
    /// Quadratic term.
    pub quadratic: Float,
}

impl Attenuation {
    /// No falloff: (1, 0, 0).
    pub const NONE: Attenuation = Attenuation {
        constant: 1.0,
        linear: 0.0,
        quadratic: 0.0,
    };
    /// Physical inverse-square falloff: (0, 0, 1).
    pub const INVERSE_SQUARE: Attenuation = Attenuation {
        constant: 0.0,
        linear: 0.0,
        quadratic: 1.0,
    };

    /// The factor at distance `d`; never negative, and 0 where the denominator is not positive.
    #[inline]
    pub fn factor(&self, d: Float) -> Float {
        let denom = self.constant + self.linear * d + self.quadratic * d * d;
        if denom > 0.0 {
            1.0 / denom
        } else {
            0.0
        }
    }
}

/// An isotropic point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Where it is.
    pub position: Point3,
    /// Its colour times intensity.
    pub color: Rgb,
    /// Distance falloff.
    pub attenuation: Attenuation,
}

/// Light from a direction, with no falloff.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction in which the light travels.
    pub direction: Vec3,
    /// Its colour.
    pub color: Rgb,
}

/// A spot light with a smooth edge (pbrt-v4's `SpotLight`: smoothstep between the cosines).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    /// Where it is.
    pub position: Point3,
    /// Unit axis of the beam.
    pub direction: Vec3,
    /// Its colour on the axis.
    pub color: Rgb,
    /// Distance falloff.
    pub attenuation: Attenuation,
    /// Cosine of the angle from the axis to the beam's edge.
    pub cos_cone: Float,
    /// Cosine of the angle where the falloff starts (≥ `cos_cone`).
    pub cos_falloff_start: Float,
}

impl SpotLight {
    /// The beam-shape factor for a unit direction `w` leaving the light.
    #[inline]
    pub fn beam(&self, w: Vec3) -> Float {
        let cos = self.direction.dot(w);
        if cos >= self.cos_falloff_start {
            1.0
        } else if cos <= self.cos_cone {
            0.0
        } else {
            let x = (cos - self.cos_cone) / (self.cos_falloff_start - self.cos_cone);
            x * x * (3.0 - 2.0 * x)
        }
    }
}

impl Light {
    /// Shadow rays this light takes per shading point: an area light's sample count, else 1.
    #[inline]
    pub fn samples(&self) -> u32 {
        match self {
            Light::Area(a) => a.samples,
            _ => 1,
        }
    }

    /// Light reaching `p` in sample `i` of [`Light::samples`], sample positions chosen by `key`
    /// (only area lights have more than one, and only they use the key).
    #[inline]
    pub fn sample_li_at(&self, p: Point3, i: u32, key: u64) -> Option<LightSample> {
        match self {
            Light::Area(a) => a.sample_li(p, i, key),
            other => other.sample_li(p),
        }
    }

    /// Light reaching `p`, or `None` if this light sends none there (behind a spot's cone, or at
    /// the light's own position). An area light answers as one point light of its whole colour
    /// at its centre (its disk's centre, for a sphere): use [`Light::sample_li_at`] for its soft
    /// shadows.
    #[inline]
    pub fn sample_li(&self, p: Point3) -> Option<LightSample> {
        match self {
            Light::Area(a) => {
                let q = a.point(0.5, 0.5, p);
                a.sample_li_from(p, q).map(|s| LightSample {
                    li: s.li * a.samples.max(1) as f32,
                    ..s
                })
            }
            Light::Point(l) => {
                let to = l.position - p;
                let d = to.length();
                if !(d > 0.0) {
                    return None;
                }
                let wi = to / d;
                Some(LightSample {
                    wi,
                    li: l.color * l.attenuation.factor(d),
                    position: Some(l.position),
                })
            }
            Light::Directional(l) => Some(LightSample {
                wi: -l.direction,
                li: l.color,
                position: None,
            }),
            Light::Spot(l) => {
                let to = l.position - p;
                let d = to.length();
                if !(d > 0.0) {
                    return None;
                }
                let wi = to / d;
                let beam = l.beam(-wi);
                if beam == 0.0 {
                    return None;
                }
                Some(LightSample {
                    wi,
                    li: l.color * (beam * l.attenuation.factor(d)),
                    position: Some(l.position),
                })
            }
        }
    }
}

/// Every light sample reaching `p` from `lights`, with the index of its light, the area lights'
/// positions drawn from the stream `key` (one sub-stream per light).
pub fn light_samples(
    lights: &[Light],
    p: Point3,
    key: u64,
) -> impl Iterator<Item = (usize, LightSample)> + '_ {
    lights.iter().enumerate().flat_map(move |(j, light)| {
        let light_key = hash(&[key, j as u64]);
        (0..light.samples())
            .filter_map(move |i| light.sample_li_at(p, i, light_key).map(|s| (j, s)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_attenuation_is_the_formula() {
        let l = Light::Point(PointLight {
            position: Point3::new(0.0, 2.0, 0.0),
            color: Rgb::splat(3.0),
            attenuation: Attenuation {
                constant: 1.0,
                linear: 0.5,
                quadratic: 0.25,
            },
        });
        let s = l.sample_li(Point3::ZERO).unwrap();
        assert!((s.li.r - 3.0 / (1.0 + 0.5 * 2.0 + 0.25 * 4.0)).abs() < 1e-6);
        assert!((s.wi - Vec3::Y).length() < 1e-6);
    }

    #[test]
    fn spot_light_is_full_inside_zero_outside_and_smooth_between() {
        let spot = SpotLight {
            position: Point3::ZERO,
            direction: -Vec3::Y,
            color: Rgb::WHITE,
            attenuation: Attenuation::NONE,
            cos_cone: 30f32.to_radians().cos(),
            cos_falloff_start: 20f32.to_radians().cos(),
        };
        let dir = |deg: f32| Vec3::new(deg.to_radians().sin(), -deg.to_radians().cos(), 0.0);
        assert_eq!(spot.beam(dir(10.0)), 1.0);
        assert_eq!(spot.beam(dir(31.0)), 0.0);
        let mid = spot.beam(dir(25.0));
        assert!(mid > 0.0 && mid < 1.0);
        let mut last = 1.0;
        for i in 0..=100 {
            let b = spot.beam(dir(20.0 + i as f32 * 0.1));
            assert!(b <= last);
            last = b;
        }
    }
}
