//! Spheres.

use crate::accel::Aabb;
use crate::interaction::LocalGeometry;
use crate::math::{gamma, Float, Point3, Vec3};
use crate::ray::Ray;
use std::f32::consts::PI;

/// A sphere of `radius` around `center`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// The centre.
    pub center: Point3,
    /// The radius, positive.
    pub radius: Float,
}

impl Sphere {
    /// Bounds.
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: self.center - Vec3::splat(self.radius),
            max: self.center + Vec3::splat(self.radius),
        }
    }

    /// The closest root of |o + t·d − c|² = r² in `(0, t_max)`.
    ///
    /// The discriminant is computed from the distance of the closest approach rather than as
    /// b² − 4ac, which loses all precision when the sphere is small against its distance
    /// (Haines et al., "Precision Improvements for Ray/Sphere Intersection", *Ray Tracing Gems*,
    /// ch. 7, 2019).
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: Float) -> Option<(Float, [Float; 2])> {
        let f = ray.origin - self.center;
        let a = ray.dir.length_squared();
        let b = -f.dot(ray.dir);
        let l = f + (b / a) * ray.dir;
        let r2 = self.radius * self.radius;
        let disc = a * (r2 - l.length_squared());
        if disc < 0.0 {
            return None;
        }
        let c = f.length_squared() - r2;
        let q = b + disc.sqrt().copysign(b);
        let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        if t0 > 0.0 && t0 < t_max {
            Some((t0, [0.0; 2]))
        } else if t1 > 0.0 && t1 < t_max {
            Some((t1, [0.0; 2]))
        } else {
            None
        }
    }

    /// Hit point reprojected onto the surface, with its error bound (pbrt-v4 §6.8.5), and
    /// latitude–longitude texture coordinates (u around +y from +x, v from the south pole) when
    /// `want_uv`, else zero.
    pub fn geometry(&self, ray: &Ray, t: Float, want_uv: bool) -> LocalGeometry {
        let mut local = ray.at(t) - self.center;
        local *= self.radius / local.length();
        let n = local / self.radius;
        let p = self.center + local;
        let p_error = gamma(6) * (local.abs() + self.center.abs());
        let (uv, uv_density) = if want_uv {
            let phi = n.z.atan2(n.x);
            let phi = if phi < 0.0 { phi + 2.0 * PI } else { phi };
            let theta = n.y.clamp(-1.0, 1.0).acos();
            // |∂p/∂u| = 2π r sin θ, |∂p/∂v| = π r; their geometric mean, kept off 0 at the poles.
            let sin_theta = (1.0 - n.y * n.y).max(1e-6).sqrt();
            let density = (2.0 * sin_theta).sqrt() * PI * self.radius;
            ([phi / (2.0 * PI), 1.0 - theta / PI], density)
        } else {
            ([0.0; 2], 0.0)
        };
        LocalGeometry {
            p,
            p_error,
            ng: n,
            ns: n,
            uv,
            uv_density,
        }
    }
}
