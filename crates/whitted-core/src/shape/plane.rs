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
    /// First texture axis, perpendicular to `normal`.
    pub u_axis: Vec3,
    /// Second texture axis.
    pub v_axis: Vec3,
}

impl Plane {
    /// The plane through `point` with the given (not necessarily unit, non-zero) normal.
    pub fn new(point: Vec3, normal: Vec3) -> Plane {
        let normal = normal.normalize();
        let (u_axis, v_axis) = coordinate_system(normal);
        Plane {
            normal,
            offset: normal.dot(point),
            u_axis,
            v_axis,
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
    /// texture coordinates along `u_axis` and `v_axis`.
    pub fn geometry(&self, ray: &Ray, t: Float) -> LocalGeometry {
        let p = ray.at(t);
        let p = p - (self.normal.dot(p) - self.offset) * self.normal;
        let scale = p.abs().max_element() + self.offset.abs();
        let p_error = Vec3::splat(gamma(7) * scale);
        let o = self.offset * self.normal;
        let uv = [(p - o).dot(self.u_axis), (p - o).dot(self.v_axis)];
        LocalGeometry {
            p,
            p_error,
            ng: self.normal,
            ns: self.normal,
            uv,
        }
    }
}
