//! Infinite planes.

use crate::interaction::LocalGeometry;
use crate::math::{coordinate_system, gamma, Float, Vec3};
use crate::ray::Ray;

/// The plane of points p with `normal · p = offset`; its outside is the side `normal` points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vec3,
    /// Signed distance of the plane from the origin along `normal`.
    pub offset: Float,
}

impl Plane {
    /// The plane through `point` with the given (not necessarily unit, non-zero) normal.
    pub fn new(point: Vec3, normal: Vec3) -> Plane {
        let normal = normal.normalize();
        Plane {
            normal,
            offset: normal.dot(point),
        }
    }

    /// The ray parameter of the crossing, if in `(0, t_max)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: Float) -> Option<(Float, [Float; 2])> {
        let denom = self.normal.dot(ray.dir);
        if denom == 0.0 {
            return None;
        }
        let t = (self.offset - self.normal.dot(ray.origin)) / denom;
        (t > 0.0 && t < t_max).then_some((t, [0.0; 2]))
    }

    /// The hit point projected back onto the plane, with a conservative error bound, and planar
    /// texture coordinates along two axes in the plane (`coordinate_system` of the normal).
    pub fn geometry(&self, ray: &Ray, t: Float) -> LocalGeometry {
        let p = ray.at(t);
        let p = p - (self.normal.dot(p) - self.offset) * self.normal;
        let scale = p.abs().max_element() + self.offset.abs();
        let p_error = Vec3::splat(gamma(7) * scale);
        // The texture axes are recomputed rather than stored: they cost a few multiplies here,
        // and storing them would double the size of every shape.
        let (u_axis, v_axis) = coordinate_system(self.normal);
        let o = self.offset * self.normal;
        let uv = [(p - o).dot(u_axis), (p - o).dot(v_axis)];
        LocalGeometry {
            p,
            p_error,
            ng: self.normal,
            ns: self.normal,
            uv,
        }
    }
}
