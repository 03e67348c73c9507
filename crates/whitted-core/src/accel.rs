//! Acceleration structures: what finds the closest hit among many primitives.
//!
//! [`Accel`] is the interface the rest of the renderer sees. Its only implementation so far is
//! [`Accel::Linear`], which tests every primitive; a BVH drops in as another variant without any
//! caller changing, because callers hand it a closure that intersects one primitive by index.

pub mod aabb;

pub use aabb::Aabb;

use crate::math::Float;
use crate::ray::Ray;

/// An acceleration structure over the primitives of one group.
#[derive(Clone, Debug, Default)]
pub enum Accel {
    /// Test every primitive in order. Exact, and fine for scenes of a few dozen primitives.
    #[default]
    Linear,
}

impl Accel {
    /// Finds the closest hit. `hit_prim(prim_idx, ray, t_max)` intersects one primitive and
    /// returns its hit parameter and payload if it lies in `(0, t_max)`.
    #[inline]
    pub fn intersect<H>(
        &self,
        n_prims: usize,
        ray: &Ray,
        mut hit_prim: impl FnMut(u32, &Ray, Float) -> Option<(Float, H)>,
    ) -> Option<(Float, H)> {
        match self {
            Accel::Linear => {
                let mut closest = None;
                let mut t_max = ray.t_max;
                for prim_idx in 0..n_prims as u32 {
                    if let Some((t, h)) = hit_prim(prim_idx, ray, t_max) {
                        t_max = t;
                        closest = Some((t, h));
                    }
                }
                closest
            }
        }
    }

    /// Whether any primitive blocks the ray before `ray.t_max`; stops at the first one found.
    #[inline]
    pub fn occluded(
        &self,
        n_prims: usize,
        ray: &Ray,
        mut blocks: impl FnMut(u32, &Ray) -> bool,
    ) -> bool {
        match self {
            Accel::Linear => (0..n_prims as u32).any(|prim_idx| blocks(prim_idx, ray)),
        }
    }
}
