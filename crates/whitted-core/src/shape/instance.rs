//! Instances: a group of primitives placed in the world by an affine transform.
//!
//! Rays go to object space by the inverse transform (direction not renormalised, so `t` is the
//! same in both spaces); hit points come back with their error bounds, normals by the inverse
//! transpose. Many instances may share one group, and so one copy of a mesh.

use crate::accel::Aabb;
use crate::math::{gamma, Float, Transform};
use crate::ray::Ray;
use crate::scene::GroupId;

/// A placed copy of a group.
#[derive(Clone, Debug)]
pub struct Instance {
    /// The instanced group (which contains no instances itself).
    pub group: GroupId,
    /// Object to world.
    pub world_from_object: Transform,
    /// World-space bounds, computed when the scene is built.
    pub bounds: Aabb,
}

impl Instance {
    /// World-space bounds.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Whether `ray` meets the instance's world bounds within `(0, t_max)`; a ray that does not
    /// cannot hit anything inside, so traversal skips the group (the slab test, with the far
    /// distance rounded up as in pbrt-v4's `Bounds3::IntersectP` so that no true hit is lost).
    #[inline]
    pub fn may_hit(&self, ray: &Ray, t_max: Float) -> bool {
        let (mut t0, mut t1) = (0.0, t_max);
        for k in 0..3 {
            let inv = 1.0 / ray.dir[k];
            let mut near = (self.bounds.min[k] - ray.origin[k]) * inv;
            let mut far = (self.bounds.max[k] - ray.origin[k]) * inv;
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            far *= 1.0 + 2.0 * gamma(3);
            // Written so that a NaN (a ray in the plane of a slab) leaves the interval as is.
            t0 = if near > t0 { near } else { t0 };
            t1 = if far < t1 { far } else { t1 };
            if t0 > t1 {
                return false;
            }
        }
        true
    }

    /// The ray in object space.
    #[inline]
    pub fn ray_to_object(&self, ray: &Ray) -> Ray {
        let inv = self.world_from_object.inverse();
        Ray {
            origin: inv.point(ray.origin),
            dir: inv.vector(ray.dir),
            t_max: ray.t_max,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    #[test]
    fn may_hit_is_the_slab_test_on_the_world_bounds() {
        let inst = Instance {
            group: GroupId(0),
            world_from_object: Transform::IDENTITY,
            bounds: Aabb {
                min: Vec3::splat(-1.0),
                max: Vec3::splat(1.0),
            },
        };
        let towards = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert!(inst.may_hit(&towards, f32::INFINITY));
        // Stops short of the box, or points away from it.
        assert!(!inst.may_hit(&towards, 3.9));
        assert!(!inst.may_hit(
            &Ray::new(Vec3::new(0.0, 0.0, -5.0), -Vec3::Z),
            f32::INFINITY
        ));
        assert!(!inst.may_hit(&Ray::new(Vec3::new(0.0, 2.0, -5.0), Vec3::Z), f32::INFINITY));
        // Parallel to a slab and exactly in its boundary plane: kept (the NaN case).
        assert!(inst.may_hit(&Ray::new(Vec3::new(1.0, 0.0, -5.0), Vec3::Z), f32::INFINITY));
    }
}
