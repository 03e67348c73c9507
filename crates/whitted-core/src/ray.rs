//! Rays: an origin, a direction and the largest parameter of interest.
//!
//! Directions of camera and secondary rays are unit length in world space; inside an instance the
//! direction is transformed without renormalising, so `t` keeps its world-space meaning. New rays
//! leaving a surface are made only by [`crate::SurfaceInteraction::spawn_ray`] and
//! [`crate::SurfaceInteraction::spawn_ray_to`], which apply the robust origin offset.
//!
//! [`differential`] holds the ray differentials that carry a pixel's footprint through mirrors
//! and glass for texture filtering.

pub mod differential;

use crate::math::{Float, Point3, Vec3};

/// A half-line `origin + t·dir` for `0 < t < t_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Point3,
    /// Where it goes; not necessarily unit length.
    pub dir: Vec3,
    /// The largest `t` that counts as a hit.
    pub t_max: Float,
}

impl Ray {
    /// A ray with unbounded `t_max`.
    #[inline]
    pub fn new(origin: Point3, dir: Vec3) -> Ray {
        Ray {
            origin,
            dir,
            t_max: Float::INFINITY,
        }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: Float) -> Point3 {
        self.origin + t * self.dir
    }
}

/// What a ray is for; used for statistics and, later, for the ray tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RayKind {
    /// A primary ray from the camera.
    Camera,
    /// A shadow ray towards a light.
    Shadow,
    /// A mirror-reflected ray.
    Reflection,
    /// A refracted (transmitted) ray.
    Refraction,
}
