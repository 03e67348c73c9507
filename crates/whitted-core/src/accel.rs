//! Acceleration structures: what finds the closest hit among many primitives.
//!
//! [`Accel`] is the interface the rest of the renderer sees: [`Accel::Linear`] tests every
//! primitive, [`Accel::Bvh`] searches a [`Bvh`]. Callers hand either a closure that intersects one
//! primitive by index, so neither knows what a primitive is. [`Accel::build`] picks the variant.

pub mod aabb;
pub mod bvh;

pub use aabb::Aabb;
pub use bvh::{Bvh, BvhStats};

use crate::math::Float;
use crate::ray::Ray;
use crate::shape::Mesh;

/// An acceleration structure over the primitives of one group.
#[derive(Clone, Debug, Default)]
pub enum Accel {
    /// Test every primitive in order. Exact, and fine for scenes of a few dozen primitives.
    #[default]
    Linear,
    /// Search a bounding volume hierarchy.
    Bvh(Bvh),
}

/// Groups with at most this many primitives are searched linearly: a tree over a handful of
/// primitives costs more box tests than it saves.
pub const LINEAR_MAX_PRIMS: usize = 4;

impl Accel {
    /// The structure for primitives with the given boxes: a BVH for more than
    /// [`LINEAR_MAX_PRIMS`], else a linear search.
    pub fn build(bounds: &[Aabb]) -> Accel {
        if bounds.len() <= LINEAR_MAX_PRIMS {
            Accel::Linear
        } else {
            Accel::Bvh(Bvh::build(bounds))
        }
    }

    /// The structure for the triangles of `mesh`, with the given boxes: like
    /// [`Accel::build`], but a tree is a mesh tree, for which the mesh's vertices are renumbered
    /// in leaf order ([`Bvh::build_mesh_in_leaf_order`]).
    pub fn build_mesh(bounds: &[Aabb], mesh: &mut Mesh) -> Accel {
        if bounds.len() <= LINEAR_MAX_PRIMS {
            Accel::Linear
        } else {
            Accel::Bvh(Bvh::build_mesh_in_leaf_order(bounds, mesh))
        }
    }

    /// The tree's numbers, if it is a tree.
    pub fn bvh_stats(&self) -> Option<BvhStats> {
        match self {
            Accel::Linear => None,
            Accel::Bvh(bvh) => Some(bvh.stats()),
        }
    }

    /// Finds the closest hit. `hit_prim(prim_idx, ray, t_max)` intersects one primitive and
    /// returns its hit parameter and payload if it lies in `(0, t_max)`.
    #[inline]
    pub fn intersect<H>(
        &self,
        n_prims: usize,
        ray: &Ray,
        hit_prim: impl FnMut(u32, &Ray, Float) -> Option<(Float, H)>,
    ) -> Option<(Float, H)> {
        match self {
            Accel::Linear => linear_intersect(n_prims, ray, hit_prim),
            Accel::Bvh(bvh) => bvh.intersect(ray, hit_prim),
        }
    }

    /// Whether any primitive blocks the ray before `ray.t_max`; stops at the first one found.
    // Always inlined, as before the ray-tree recorder gave `li` a second copy and this a second
    // caller.
    #[inline(always)]
    pub fn occluded(
        &self,
        n_prims: usize,
        ray: &Ray,
        blocks: impl FnMut(u32, &Ray) -> bool,
    ) -> bool {
        match self {
            Accel::Linear => linear_occluded(n_prims, ray, blocks),
            Accel::Bvh(bvh) => bvh.occluded(ray, blocks),
        }
    }
}

/// [`Accel::intersect`] for [`Accel::Linear`]: every primitive in order.
///
/// Public so that hot callers can dispatch on the variant themselves and hand each branch its own
/// closure: a closure with a single call site is inlined, one shared by the loop and the tree
/// traversal was not, which cost a fifth of the instructions of small scenes.
#[inline(always)]
pub fn linear_intersect<H>(
    n_prims: usize,
    ray: &Ray,
    mut hit_prim: impl FnMut(u32, &Ray, Float) -> Option<(Float, H)>,
) -> Option<(Float, H)> {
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

/// [`Accel::occluded`] for [`Accel::Linear`]; see [`linear_intersect`].
#[inline(always)]
pub fn linear_occluded(
    n_prims: usize,
    ray: &Ray,
    mut blocks: impl FnMut(u32, &Ray) -> bool,
) -> bool {
    (0..n_prims as u32).any(|prim_idx| blocks(prim_idx, ray))
}
