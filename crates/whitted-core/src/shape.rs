//! The closed set of shapes, and dispatch over it.
//!
//! Spheres, planes and boxes are stored inline; triangles refer to a shared [`Mesh`] by index;
//! instances refer to a group of primitives placed by an affine transform. Each shape answers
//! three questions: its bounds, whether and where a ray hits it ([`Shape::intersect`]), and the
//! local geometry at a hit ([`Shape::geometry`]), the last computed only for the closest hit.

pub mod cuboid;
pub mod instance;
pub mod mesh;
pub mod plane;
pub mod sphere;

pub use cuboid::Cuboid;
pub use instance::Instance;
pub use mesh::{Mesh, MeshError, Triangle};
pub use plane::Plane;
pub use sphere::Sphere;

use crate::accel::Aabb;
use crate::interaction::LocalGeometry;
use crate::math::Float;
use crate::ray::Ray;
use crate::scene::Geometry;

/// A geometric shape.
#[derive(Clone, Debug)]
pub enum Shape {
    /// A sphere.
    Sphere(Sphere),
    /// An infinite plane.
    Plane(Plane),
    /// An axis-aligned box.
    Cuboid(Cuboid),
    /// One triangle of a mesh.
    Triangle(Triangle),
    /// A group of primitives under a transform.
    /// Boxed: an instance holds two matrices, and inline they would make every `Shape` (and so
    /// every triangle primitive) 192 bytes instead of 56.
    Instance(Box<Instance>),
}

impl Shape {
    /// World-space (or, inside an instance, object-space) bounds.
    pub fn bounds(&self, geometry: &Geometry) -> Aabb {
        match self {
            Shape::Sphere(s) => s.bounds(),
            Shape::Plane(_) => Aabb::INFINITE,
            Shape::Cuboid(c) => c.bounds(),
            Shape::Triangle(t) => t.bounds(geometry),
            Shape::Instance(i) => i.bounds(),
        }
    }

    /// The closest intersection in `(0, t_max)`: the ray parameter and two shape-specific numbers
    /// for [`Shape::geometry`]. Instances are handled by the scene, not here.
    #[inline]
    pub fn intersect(
        &self,
        geometry: &Geometry,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, [Float; 2])> {
        match self {
            Shape::Sphere(s) => s.intersect(ray, t_max),
            Shape::Plane(p) => p.intersect(ray, t_max),
            Shape::Cuboid(c) => c.intersect(ray, t_max),
            Shape::Triangle(t) => t.intersect(geometry, ray, t_max),
            Shape::Instance(_) => None,
        }
    }

    /// The local geometry at the hit `(t, uv)` returned by [`Shape::intersect`] for `ray`.
    /// Texture coordinates are computed only if `want_uv` (they cost trigonometry on spheres).
    pub fn geometry(
        &self,
        geometry: &Geometry,
        ray: &Ray,
        t: Float,
        uv: [Float; 2],
        want_uv: bool,
    ) -> LocalGeometry {
        match self {
            Shape::Sphere(s) => s.geometry(ray, t, want_uv),
            Shape::Plane(p) => p.geometry(ray, t),
            Shape::Cuboid(c) => c.geometry(ray, t, uv),
            Shape::Triangle(tri) => tri.geometry(geometry, uv),
            // The scene expands instances itself; an instance is never the leaf of a hit.
            Shape::Instance(_) => unreachable_instance_geometry(ray, t),
        }
    }
}

/// A well-defined answer for a case the scene never produces, so that no panic path exists.
fn unreachable_instance_geometry(ray: &Ray, t: Float) -> LocalGeometry {
    let n = -ray.dir.normalize_or_zero();
    LocalGeometry {
        p: ray.at(t),
        p_error: crate::math::Vec3::ZERO,
        ng: n,
        ns: n,
        uv: [0.0; 2],
    }
}
