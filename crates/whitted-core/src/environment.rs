//! The environment: a latitude–longitude picture around the scene, seen by every ray that leaves
//! it (camera, mirror and refracted rays), and the light of the ambient-occlusion term
//! ([`crate::integrator::ao`]).
//!
//! The map turns by `rotation` about +y, carrying what lay towards +x towards +z. A direction
//! ω = (x, y, z), +y up, is turned back by that rotation and then read at
//! u = φ/2π with φ = atan2(z, x) ∈ [0, 2π), and v = 1 − θ/π with θ = acos y. The picture's top
//! row is therefore straight up, and its left edge (u = 0) lies towards +x, with u growing
//! towards +z. This matches the sphere's texture coordinates, seen from inside. The lookup is
//! bilinear in the full-resolution picture, wrapping around in u and clamped at the poles.

use crate::color::Rgb;
use crate::math::Vec3;
use crate::texture::{ImageId, MipMap, Wrap};
use std::f32::consts::PI;

/// A lat-long environment map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Environment {
    /// The picture, in [`crate::Scene::images`] (linear, typically from an EXR).
    pub image: ImageId,
    /// Turn of the map about +y in radians, carrying +x towards +z.
    pub rotation: f32,
    /// Multiplies the picture.
    pub intensity: Rgb,
}

impl Environment {
    /// The picture coordinates that direction `w` (not necessarily unit) reads.
    pub fn uv(&self, w: Vec3) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        // The inverse of the map's turn (which carries +x towards +z): x' = c·x + s·z,
        // z' = −s·x + c·z.
        let (x, z) = (c * w.x + s * w.z, -s * w.x + c * w.z);
        let len = w.length();
        let y = if len > 0.0 { w.y / len } else { 0.0 };
        let phi = z.atan2(x);
        let phi = if phi < 0.0 { phi + 2.0 * PI } else { phi };
        let theta = y.clamp(-1.0, 1.0).acos();
        [phi / (2.0 * PI), 1.0 - theta / PI]
    }

    /// Radiance arriving from direction `w` (pointing away from the scene), from `images`.
    pub fn radiance(&self, images: &[MipMap], w: Vec3) -> Rgb {
        let Some(map) = images.get(self.image.0 as usize) else {
            return Rgb::BLACK;
        };
        let [u, v] = self.uv(w);
        let level = &map.levels()[0];
        // Keep v inside the outermost texel centres, so the poles never blend across.
        let half = 0.5 / level.height as f32;
        let v = v.clamp(half, 1.0 - half);
        level.bilinear(u, v, Wrap::Repeat) * self.intensity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_map_to_the_documented_coordinates_and_rotation_turns_them() {
        let env = Environment {
            image: ImageId(0),
            rotation: 0.0,
            intensity: Rgb::WHITE,
        };
        // u wraps around: 0 and 1 are the same meridian.
        let close = |a: [f32; 2], b: [f32; 2]| {
            let du = (a[0] - b[0]).rem_euclid(1.0);
            du.min(1.0 - du) < 1e-6 && (a[1] - b[1]).abs() < 1e-6
        };
        assert!(close(env.uv(Vec3::X), [0.0, 0.5]));
        assert!(close(env.uv(Vec3::Z), [0.25, 0.5]));
        assert!(close(env.uv(-Vec3::X), [0.5, 0.5]));
        assert_eq!(env.uv(Vec3::Y)[1], 1.0);
        assert_eq!(env.uv(-Vec3::Y)[1], 0.0);
        // Turning the map by 90° brings what was towards +x to +z.
        let turned = Environment {
            rotation: PI / 2.0,
            ..env
        };
        assert!(
            close(turned.uv(Vec3::Z), [0.0, 0.5]),
            "{:?}",
            turned.uv(Vec3::Z)
        );
    }

    #[test]
    fn radiance_reads_the_texel_in_that_direction() {
        // 4×2: the top row (up) is 1..4, the bottom row 10..40.
        let texels = [1.0, 2.0, 3.0, 4.0, 10.0, 20.0, 30.0, 40.0]
            .map(Rgb::splat)
            .to_vec();
        let images = vec![MipMap::new(4, 2, texels).unwrap()];
        let env = Environment {
            image: ImageId(0),
            rotation: 0.0,
            intensity: Rgb::splat(2.0),
        };
        // Texel (1, 0) has its centre at u = 3/8, v = 3/4: φ = 3π/4, θ = π/4.
        let (phi, theta) = (0.75 * PI, 0.25 * PI);
        let w = Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        );
        let c = env.radiance(&images, w);
        assert!((c.r - 4.0).abs() < 1e-4, "{c:?}");
        // Straight down reads the bottom row only, never the top.
        let down = env.radiance(&images, -Vec3::Y);
        assert!(down.r >= 20.0 && down.r <= 80.0, "{down:?}");
    }
}
