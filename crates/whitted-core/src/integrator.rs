//! Integrators: what computes the colour carried back along one ray.
//!
//! The Whitted integrator ([`whitted`]) is the lecture's recursive ray tracer. It is reached
//! through [`TraceCtx`], which carries the scene, the configuration and the per-tile counters, so
//! that no function takes seven arguments.

pub mod medium;
pub mod whitted;

pub use medium::{Medium, MediumStack};

use crate::color::Rgb;
use crate::math::Vec3;
use crate::render::{RayStats, RenderConfig};
use crate::scene::Scene;

/// What one tile's worth of tracing shares: the scene, the options, and counters.
pub struct TraceCtx<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The options.
    pub cfg: &'a RenderConfig,
    /// Rays traced so far, by kind.
    pub stats: RayStats,
    /// The product of the magnitudes of the branch weights from the camera to the ray being
    /// traced, for [`crate::render::PruneMeasure::Magnitude`]; 1 for camera rays.
    pub path_magnitude: f32,
}

/// What the first hit of a camera ray looked like, for the arbitrary output variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimaryHit {
    /// Distance from the camera to the hit, +∞ for a miss.
    pub depth: f32,
    /// Outward shading normal at the hit, zero for a miss.
    pub normal: Vec3,
    /// Diffuse reflectance at the hit, black for a miss.
    pub albedo: Rgb,
}

impl PrimaryHit {
    /// What a miss records.
    pub const MISS: PrimaryHit = PrimaryHit {
        depth: f32::INFINITY,
        normal: Vec3::ZERO,
        albedo: Rgb::BLACK,
    };
}

impl<'a> TraceCtx<'a> {
    /// A context with zeroed counters.
    pub fn new(scene: &'a Scene, cfg: &'a RenderConfig) -> TraceCtx<'a> {
        TraceCtx {
            scene,
            cfg,
            stats: RayStats::default(),
            path_magnitude: 1.0,
        }
    }
}
