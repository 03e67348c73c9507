//! The closed set of shapes, and dispatch over it.
//!
//! Spheres, planes and boxes are stored inline; a whole triangle mesh is one shape
//! ([`Shape::Mesh`]) searched by a tree of its own that every instance of it shares, and a loose
//! triangle refers to one triangle of a shared [`Mesh`]; instances refer to a group of primitives
//! placed by an affine transform. Each shape answers three questions: its bounds, whether and
//! where a ray hits it ([`Shape::intersect`]), and the local geometry at a hit
//! ([`Shape::geometry`]), the last computed only for the closest hit.

pub mod cuboid;
pub mod instance;
pub mod mesh;
pub mod plane;
pub mod sphere;

pub use cuboid::Cuboid;
pub use instance::Instance;
pub use mesh::{Mesh, MeshError, MeshShape, Triangle};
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
    /// One triangle of a mesh (loose triangles of a scene file).
    Triangle(Triangle),
    /// A whole triangle mesh, searched by its own tree ([`Geometry::mesh_accel`]).
    Mesh(MeshShape),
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
            Shape::Mesh(m) => geometry.mesh_bounds(m.mesh),
            Shape::Instance(i) => i.bounds(),
        }
    }

    /// The closest intersection in `(0, t_max)`: the ray parameter and what [`Shape::geometry`]
    /// needs to expand it. Instances are handled by the scene, not here.
    #[inline]
    pub fn intersect(
        &self,
        geometry: &Geometry,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, ShapeHit)> {
        let face0 = |(t, uv)| (t, ShapeHit { uv, face: 0 });
        match self {
            Shape::Sphere(s) => s.intersect(ray, t_max).map(face0),
            Shape::Plane(p) => p.intersect(ray, t_max).map(face0),
            Shape::Cuboid(c) => c.intersect(ray, t_max).map(face0),
            Shape::Triangle(t) => t.intersect(geometry, ray, t_max).map(face0),
            // Out of line (`Geometry::intersect_mesh` is `inline(never)`): inlined here, the mesh
            // traversal made every sphere scene's hot loop larger and slower.
            Shape::Mesh(m) => geometry.intersect_mesh(m.mesh, ray, t_max),
            Shape::Instance(_) => None,
        }
    }

    /// Whether the shape blocks `ray` in `(0, ray.t_max)`. Meshes stop at the first triangle
    /// found; the other shapes have a single hit anyway.
    #[inline]
    pub fn occludes(&self, geometry: &Geometry, ray: &Ray) -> bool {
        match self {
            Shape::Mesh(m) => geometry.occluded_mesh(m.mesh, ray),
            shape => shape.intersect(geometry, ray, ray.t_max).is_some(),
        }
    }

    /// The local geometry at the hit `(t, hit)` returned by [`Shape::intersect`] for `ray`.
    /// Texture coordinates are computed only if `want_uv` (they cost trigonometry on spheres).
    pub fn geometry(
        &self,
        geometry: &Geometry,
        ray: &Ray,
        t: Float,
        hit: ShapeHit,
        want_uv: bool,
    ) -> LocalGeometry {
        let uv = hit.uv;
        match self {
            Shape::Sphere(s) => s.geometry(ray, t, want_uv),
            Shape::Plane(p) => p.geometry(ray, t),
            Shape::Cuboid(c) => c.geometry(ray, t, uv),
            Shape::Triangle(tri) => tri.geometry(geometry, uv),
            Shape::Mesh(m) => Triangle {
                mesh: m.mesh,
                index: hit.face,
            }
            .geometry(geometry, uv),
            // The scene expands instances itself; an instance is never the leaf of a hit.
            Shape::Instance(_) => unreachable_instance_geometry(ray, t),
        }
    }
}

/// What a shape's intersection records for [`Shape::geometry`], besides the ray parameter.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ShapeHit {
    /// Shape-specific numbers: barycentrics (b1, b2) for triangles, the face for boxes.
    pub uv: [Float; 2],
    /// Which triangle of a mesh; 0 for every other shape.
    pub face: u32,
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
        uv_density: 0.0,
    }
}
