//! Solid (3-D) procedural patterns: checkerboard, noise, marble and wood, after the 6.837
//! course's assignment 6.
//!
//! A [`SolidPattern`] maps a point of *texture space* to a blend factor in [0, 1]: 0 selects the
//! first of two inputs, 1 the second. The same pattern drives a colour texture
//! ([`SolidTexture`], two colours) and a material blend ([`crate::material::MaterialMix`], two
//! whole materials). World points go to texture space through `texture_from_world`.
//!
//! The course left the exact formulas partly open (see the suite's `FORMAT.md` §3, A6); the ones
//! here are:
//! - checkerboard: unit cubes, 0 where ⌊x⌋ + ⌊y⌋ + ⌊z⌋ is even, 1 where it is odd;
//! - noise: t = clamp(N(p) + 0.5, 0, 1) with N the octave sum of [`super::perlin::octave_noise`];
//! - marble: t = (1 + sin(frequency·x + amplitude·N(p))) / 2;
//! - wood: rings around the texture-space y axis, t = (1 + sin(frequency·r + amplitude·N(p))) / 2
//!   with r = √(x² + z²).
//!
//! The 6.837 course's own `Wood` is not these rings: its reference images show marble's straight
//! stripes, so the course parser (`whitted_scene::mit6837`) reads a course `Wood` as
//! [`SolidPattern::Marble`].

use super::perlin::octave_noise;
use crate::color::Rgb;
use crate::math::{floor_i64, Float, Point3, Transform};

/// A blend factor as a function of a texture-space point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SolidPattern {
    /// Unit cubes alternating between 0 and 1.
    Checkerboard,
    /// Octave Perlin noise shifted to be centred on 0.5.
    Noise {
        /// Number of octaves (1 or more).
        octaves: u32,
    },
    /// Stripes along x, perturbed by noise.
    Marble {
        /// Number of octaves of the perturbing noise.
        octaves: u32,
        /// Angular frequency of the stripes, radians per texture-space unit.
        frequency: Float,
        /// Strength of the perturbation, in radians.
        amplitude: Float,
    },
    /// Concentric rings around the y axis, perturbed by noise.
    Wood {
        /// Number of octaves of the perturbing noise.
        octaves: u32,
        /// Angular frequency of the rings, radians per texture-space unit of radius.
        frequency: Float,
        /// Strength of the perturbation, in radians.
        amplitude: Float,
    },
}

impl SolidPattern {
    /// The blend factor at texture-space point `p`, in [0, 1].
    pub fn eval(&self, p: Point3) -> Float {
        match *self {
            SolidPattern::Checkerboard => {
                let sum = floor_i64(p.x) + floor_i64(p.y) + floor_i64(p.z);
                if sum.rem_euclid(2) == 0 {
                    0.0
                } else {
                    1.0
                }
            }
            SolidPattern::Noise { octaves } => (octave_noise(p, octaves) + 0.5).clamp(0.0, 1.0),
            SolidPattern::Marble {
                octaves,
                frequency,
                amplitude,
            } => {
                let s = (frequency * p.x + amplitude * octave_noise(p, octaves)).sin();
                (0.5 + 0.5 * s).clamp(0.0, 1.0)
            }
            SolidPattern::Wood {
                octaves,
                frequency,
                amplitude,
            } => {
                let r = (p.x * p.x + p.z * p.z).sqrt();
                let s = (frequency * r + amplitude * octave_noise(p, octaves)).sin();
                (0.5 + 0.5 * s).clamp(0.0, 1.0)
            }
        }
    }
}

/// A colour texture that blends two colours by a solid pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidTexture {
    /// The pattern.
    pub pattern: SolidPattern,
    /// World space to texture space.
    pub texture_from_world: Transform,
    /// Colour where the pattern is 0.
    pub a: Rgb,
    /// Colour where the pattern is 1.
    pub b: Rgb,
}

impl SolidTexture {
    /// The colour at world point `p`.
    pub fn eval(&self, p: Point3) -> Rgb {
        let t = self.pattern.eval(self.texture_from_world.point(p));
        self.a * (1.0 - t) + self.b * t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    #[test]
    fn checkerboard_alternates_unit_cells_by_parity() {
        let c = SolidPattern::Checkerboard;
        assert_eq!(c.eval(Point3::new(0.5, 0.5, 0.5)), 0.0);
        assert_eq!(c.eval(Point3::new(1.5, 0.5, 0.5)), 1.0);
        assert_eq!(c.eval(Point3::new(1.5, 1.5, 0.5)), 0.0);
        assert_eq!(c.eval(Point3::new(-0.5, 0.5, 0.5)), 1.0);
    }

    #[test]
    fn patterns_stay_in_the_unit_interval() {
        let patterns = [
            SolidPattern::Noise { octaves: 4 },
            SolidPattern::Marble {
                octaves: 3,
                frequency: 6.0,
                amplitude: 2.0,
            },
            SolidPattern::Wood {
                octaves: 3,
                frequency: 6.0,
                amplitude: 2.0,
            },
        ];
        for pattern in patterns {
            let mut seen = (f32::MAX, f32::MIN);
            for i in 0..5_000 {
                let f = i as f32 * 0.013;
                let t = pattern.eval(Point3::new(f.sin() * 7.0, f * 0.3, (f * 1.7).cos() * 5.0));
                assert!((0.0..=1.0).contains(&t), "{pattern:?}: {t}");
                seen = (seen.0.min(t), seen.1.max(t));
            }
            assert!(seen.1 - seen.0 > 0.5, "{pattern:?} barely varies: {seen:?}");
        }
    }

    #[test]
    fn texture_transform_maps_world_to_texture_space() {
        // Scaling texture space by 2 halves the world size of the cells.
        let tex = SolidTexture {
            pattern: SolidPattern::Checkerboard,
            texture_from_world: Transform::scale(Vec3::splat(2.0)).unwrap(),
            a: Rgb::BLACK,
            b: Rgb::WHITE,
        };
        assert_eq!(tex.eval(Point3::new(0.25, 0.25, 0.25)), Rgb::BLACK);
        assert_eq!(tex.eval(Point3::new(0.75, 0.25, 0.25)), Rgb::WHITE);
    }
}
