//! Instances: a group of primitives placed in the world by an affine transform.
//!
//! Rays go to object space by the inverse transform (direction not renormalised, so `t` is the
//! same in both spaces); hit points come back with their error bounds, normals by the inverse
//! transpose. Many instances may share one group, and so one copy of a mesh.

use crate::accel::Aabb;
use crate::math::Transform;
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
