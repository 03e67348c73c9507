//! The two halves of a ray–surface intersection, and the direction conventions used everywhere.
//!
//! Traversal produces a cheap [`Hit`] (the parameter `t`, which primitive, and two shape-specific
//! numbers). Only the closest hit of a ray is expanded into a full [`SurfaceInteraction`], once.
//! Shadow rays never build one: they ask the any-hit query `occluded`.
//!
//! # Vocabulary
//! - `wo`: unit direction from the surface towards where the ray came from (the viewer).
//!   The lecture's **I** ("the negative of the incoming ray") is `wo`.
//! - `wi`: unit direction from the surface towards a light or the next bounce.
//! - `ng`, `ns`: geometric and shading normals, unit length, pointing to the *outside* of the
//!   surface as the shape defines it (a sphere's outside, a mesh's counter-clockwise side).
//! - `front_face`: the ray arrived from the side `ng` points to (`ng · dir < 0`). Leaving a
//!   dielectric is a back-face hit.
//! - `eta`: relative index of refraction η = η_i / η_t, incident side over transmitted side, as
//!   in the lecture's η_r = n_i / n_r.

use crate::math::{offset_ray_origin, Float, Point3, Vec3};
use crate::ray::Ray;
use crate::scene::MaterialId;

/// The result of traversal: where along the ray, and what was hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: Float,
    /// Index of the primitive within its group.
    pub prim_idx: u32,
    /// Index of the instance the primitive was reached through, or [`Hit::NO_INSTANCE`].
    pub instance_idx: u32,
    /// Shape-specific numbers: barycentrics (b1, b2) for triangles, the face for boxes.
    pub uv: [Float; 2],
    /// Which triangle, when the primitive is a mesh; 0 otherwise.
    pub face: u32,
}

impl Hit {
    /// The `instance_idx` of a primitive of the top-level group.
    pub const NO_INSTANCE: u32 = u32::MAX;
}

/// Local differential geometry at a hit point, as a shape computes it in its own space.
#[derive(Clone, Copy, Debug)]
pub struct LocalGeometry {
    /// The hit point.
    pub p: Point3,
    /// A conservative per-component bound on the rounding error of `p`.
    pub p_error: Vec3,
    /// Geometric normal (unit length, outward).
    pub ng: Vec3,
    /// Shading normal (unit length, same hemisphere as `ng`).
    pub ns: Vec3,
    /// Surface parameterisation for texturing.
    pub uv: [Float; 2],
    /// World length per unit of `uv` near the hit (an isotropic estimate, the square root of
    /// the area ratio), for the level of detail of image textures; 0 where uv was not computed.
    pub uv_density: Float,
}

/// Everything the integrator needs to shade the closest hit of a ray.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceInteraction {
    /// The hit point in world space.
    pub p: Point3,
    /// A conservative per-component bound on the rounding error of `p`.
    pub p_error: Vec3,
    /// Geometric normal, unit length, outward.
    pub ng: Vec3,
    /// Shading normal, unit length, outward.
    pub ns: Vec3,
    /// Texture coordinates.
    pub uv: [Float; 2],
    /// World length per unit of `uv` (see [`LocalGeometry::uv_density`]).
    pub uv_density: Float,
    /// Unit direction towards the ray's origin.
    pub wo: Vec3,
    /// Whether the ray arrived on the outward side of the geometric normal.
    pub front_face: bool,
    /// The material of the primitive.
    pub material: MaterialId,
    /// Distance along the ray from its origin (world units).
    pub distance: Float,
}

impl SurfaceInteraction {
    /// A ray leaving the surface in direction `w`, its origin moved off the surface to the side
    /// `w` points to by the point's error bound (never by a fixed epsilon).
    #[inline]
    pub fn spawn_ray(&self, w: Vec3) -> Ray {
        Ray::new(offset_ray_origin(self.p, self.p_error, self.ng, w), w)
    }

    /// A ray towards the point `target` whose `t_max` stops just short of it, for shadow rays to
    /// point lights. The direction is not normalised: `t` runs from 0 at the surface to 1 at the
    /// target.
    #[inline]
    pub fn spawn_ray_to(&self, target: Point3) -> Ray {
        let w = target - self.p;
        let origin = offset_ray_origin(self.p, self.p_error, self.ng, w);
        Ray {
            origin,
            dir: target - origin,
            t_max: 1.0 - SHADOW_EPSILON,
        }
    }
}

/// Fraction of a shadow ray's length left out at the light end, so that geometry placed exactly
/// at a light's position does not count as an occluder (pbrt-v4's `ShadowEpsilon`).
pub const SHADOW_EPSILON: Float = 0.0001;
