//! Axis-aligned boxes (the lecture's "box" primitive; rotate them with an instance).

use crate::accel::Aabb;
use crate::interaction::LocalGeometry;
use crate::math::{gamma, Float, Vec3};
use crate::ray::Ray;

/// The solid box `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Cuboid {
    /// Bounds.
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }

    /// Slab test. Returns `t` and, in `uv[0]`, the face: axis + 3 if it is the `max` face.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: Float) -> Option<(Float, [Float; 2])> {
        let inv = ray.dir.recip();
        let t1 = (self.min - ray.origin) * inv;
        let t2 = (self.max - ray.origin) * inv;
        let near = t1.min(t2);
        let far = t1.max(t2);
        let t_near = near.max_element();
        let t_far = far.min_element();
        // NaN from 0·∞ (a ray in the plane of a face) fails these comparisons, which counts as a
        // miss, as it should for a ray grazing a face.
        if !(t_near <= t_far) {
            return None;
        }
        let axis_of = |v: Vec3, x: Float| -> usize {
            if v.x == x {
                0
            } else if v.y == x {
                1
            } else {
                2
            }
        };
        let (t, axis) = if t_near > 0.0 && t_near < t_max {
            (t_near, axis_of(near, t_near))
        } else if t_far > 0.0 && t_far < t_max {
            (t_far, axis_of(far, t_far))
        } else {
            return None;
        };
        // Which of the two faces on the axis: the one whose slab value produced t.
        let on_max = if t1[axis] == t2[axis] {
            ray.dir[axis] < 0.0
        } else {
            t == t2[axis]
        };
        let face = axis + if on_max { 3 } else { 0 };
        Some((t, [face as Float, 0.0]))
    }

    /// The hit point snapped onto its face, its error bound, and the face normal.
    pub fn geometry(&self, ray: &Ray, t: Float, uv: [Float; 2]) -> LocalGeometry {
        let face = (uv[0] as usize).min(5);
        let axis = face % 3;
        let on_max = face >= 3;
        let mut p = ray.at(t);
        let mut p_error = gamma(5) * (ray.origin.abs() + (t * ray.dir).abs());
        p[axis] = if on_max {
            self.max[axis]
        } else {
            self.min[axis]
        };
        p_error[axis] = 0.0;
        let mut n = Vec3::ZERO;
        n[axis] = if on_max { 1.0 } else { -1.0 };
        let extent = self.max - self.min;
        let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
        let uv = [
            (p[ua] - self.min[ua]) / extent[ua],
            (p[va] - self.min[va]) / extent[va],
        ];
        LocalGeometry {
            p,
            p_error,
            ng: n,
            ns: n,
            uv,
            uv_density: (extent[ua] * extent[va]).sqrt(),
        }
    }
}
