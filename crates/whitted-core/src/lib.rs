//! # whitted-core
//!
//! The renderer of whitted, a recursive (Whitted-style) ray tracer: shapes, materials, lights,
//! cameras, the Whitted integrator and the film. It does no file I/O: scenes come from
//! `whitted-scene` or are built in code, and images go out through the caller.
//!
//! ```
//! use whitted_core::*;
//!
//! let mut geometry = Geometry::default();
//! geometry.root.prims.push(Primitive {
//!     shape: Shape::Sphere(Sphere { center: Vec3::new(0.0, 0.0, 3.0), radius: 1.0 }),
//!     material: MaterialId(0),
//! });
//! let light = Light::Point(PointLight {
//!     position: Vec3::new(0.0, 4.0, 0.0),
//!     color: Rgb::WHITE,
//!     attenuation: Attenuation::NONE,
//! });
//! let frame = CameraFrame::new(Vec3::ZERO, Vec3::Z, Vec3::Y).unwrap();
//! let scene = Scene::new(
//!     geometry,
//!     vec![Material::matte(Rgb::new(0.8, 0.2, 0.2))],
//!     vec![light],
//!     Rgb::splat(0.1),
//!     Rgb::BLACK,
//!     Camera::perspective(frame, 45.0),
//! )
//! .unwrap();
//! let cfg = RenderConfig { width: 32, height: 32, ..Default::default() };
//! let out = render(&scene, &cfg, &|_, _| {});
//! assert_eq!(out.image.color.len(), 32 * 32);
//! assert!(out.image.color[16 * 32 + 16].r > 0.1); // the sphere is in the middle
//! ```
#![warn(missing_docs)]
// Denied, not forbidden: `accel::bvh::simd` and `accel::bvh::packet` allow it to call their
// AVX2 code after checking that the CPU has AVX2, and `accel::bvh::mesh` to read a mesh's
// vertices unchecked once the mesh is known to hold every vertex its tree names
// (`LeafVertices`), the traversals (`accel::bvh::traverse`, `accel::bvh::packet`) to read the
// nodes their trees refer to unchecked (`Bvh::inner`), and `accel::bvh::traverse` to leave its
// stack uninitialised above the entries pushed (`TraversalStack`). Nothing else may use it.
#![deny(unsafe_code)]

pub mod accel;
pub mod camera;
pub mod color;
pub mod environment;
pub mod film;
pub mod integrator;
pub mod interaction;
pub mod light;
pub mod material;
pub mod math;
pub mod ray;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shape;
pub mod tessellate;
pub mod texture;

pub use accel::{Aabb, Accel};
pub use camera::{Camera, CameraFrame};
pub use color::Rgb;
pub use environment::Environment;
pub use film::{reconstruct, FilmTile, Filter, FilterKind, Picture, Sample};
pub use integrator::ao::{AoConfig, IntegratorKind};
pub use integrator::ray_tree::{
    record_pixel, record_ray, summarize, PixelSample, RayNode, RayTree, StopReason, TreeSummary,
};
pub use integrator::{MediumStack, PrimaryHit, TraceCtx};
pub use interaction::{Hit, SurfaceInteraction};
pub use light::{
    AreaLight, AreaShape, Attenuation, DirectionalLight, Light, PointLight, SpotLight,
};
pub use material::{ColorMaps, Fresnel, Material, MaterialMix, SpecularModel};
pub use math::{Float, Point3, Transform, Vec3};
pub use ray::{Ray, RayKind};
pub use render::adaptive::{plan_pixel, PlannedPoint};
pub use render::{
    assemble, develop, halo, render, render_tile, tiles, trace_ray_log, trace_samples,
    trace_tile_samples, Adaptive, AovSet, Image, LoggedRay, RayStats, RenderConfig, RenderOutput,
    ShadowMode, TileRect,
};
pub use sampling::{PixelSampler, SamplerKind};
pub use scene::{
    Geometry, Group, GroupId, MaterialId, MeshId, Primitive, Scene, SceneError, SceneStats,
};
pub use shape::{Cuboid, Instance, Mesh, MeshShape, Plane, Shape, ShapeHit, Sphere, Triangle};
pub use tessellate::{tessellate, Surface, SurfaceKind, Tessellation};
pub use texture::{
    Checker, ImageId, ImageTexture, MipMap, SolidPattern, SolidTexture, TexFilter, Texture,
    UvTransform, Wrap,
};
