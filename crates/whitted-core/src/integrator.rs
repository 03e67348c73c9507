//! Integrators: what computes the colour carried back along one ray.
//!
//! The Whitted integrator ([`whitted`]) is the lecture's recursive ray tracer. It is reached
//! through [`TraceCtx`], which carries the scene, the configuration and the per-tile counters, so
//! that no function takes seven arguments.

pub mod ao;
pub mod medium;
pub mod ray_tree;
pub mod whitted;

pub use medium::{Medium, MediumStack};
pub use ray_tree::RayTree;

use crate::camera::Camera;
use crate::color::Rgb;
use crate::interaction::SurfaceInteraction;
use crate::math::Vec3;
use crate::ray::differential::SurfaceDifferential;
use crate::ray::{Ray, RayKind};
use crate::render::{LoggedRay, RayStats, RenderConfig};
use crate::sampling::rng::hash;
use crate::scene::Scene;
use crate::texture::Texture;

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
    /// Key of the camera sample being traced, a hash of (seed, pixel, sample), set by the
    /// pixel loops through [`TraceCtx::begin_sample`].
    pub sample_key: u64,
    /// Random streams handed out since the sample began ([`TraceCtx::next_stream`]).
    pub streams: u64,
    /// Where the ray tree is recorded, if it is ([`ray_tree`]); `None` for ordinary renders.
    pub recorder: Option<&'a mut RayTree>,
    /// Where every ray traced is logged, if anywhere ([`crate::render::trace_ray_log`]); `None`
    /// for ordinary renders, where logging is one test of a `None` per ray.
    pub ray_log: Option<&'a mut Vec<LoggedRay>>,
    /// Whether rays carry [ray differentials](crate::ray::differential): only when some
    /// material has an image texture, the one thing that reads them.
    pub differentials: bool,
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
    /// Ambient occlusion at the hit when the `ao` output variable is on (1 for a miss, and 1
    /// when it is off): see [`TraceCtx::occlusion_aov`].
    pub ao: f32,
}

impl PrimaryHit {
    /// What a miss records.
    pub const MISS: PrimaryHit = PrimaryHit {
        depth: f32::INFINITY,
        normal: Vec3::ZERO,
        albedo: Rgb::BLACK,
        ao: 1.0,
    };
}

impl TraceCtx<'_> {
    /// Starts camera sample `key` (a hash of seed, pixel and sample index): the random streams
    /// that follow are a pure function of it and of the order of requests within the sample,
    /// which the ray tree fixes.
    #[inline]
    pub fn begin_sample(&mut self, key: u64) {
        self.sample_key = key;
        self.streams = 0;
    }

    /// The key of a fresh random stream for one use (one shading point's area-light samples,
    /// say) within the current camera sample.
    #[inline]
    pub fn next_stream(&mut self) -> u64 {
        self.streams += 1;
        hash(&[self.sample_key, self.streams])
    }

    /// Counts a ray about to be traced, of kind `kind`, for the closest hit or (`any_hit`) for
    /// any, and logs it if a log is kept. Every ray the integrators trace passes here.
    #[inline(always)]
    pub(crate) fn count_ray(&mut self, kind: RayKind, ray: &Ray, any_hit: bool) {
        self.stats.count(kind);
        if let Some(log) = self.ray_log.as_deref_mut() {
            log.push(LoggedRay {
                kind,
                any_hit,
                ray: *ray,
            });
        }
    }

    /// Width in world units of one pixel's footprint at a hit, for texture filtering: the camera
    /// ray cone at the hit's distance (the orthographic camera's pixel size), widened by
    /// 1/√cos θ towards grazing angles, where the footprint stretches along one axis (the square
    /// root splits the difference between blurring and aliasing there). This is the closed form
    /// of the camera's ray differential at its first hit; rays seen through mirrors and glass
    /// take their footprint from their differentials instead ([`TraceCtx::texture`]).
    pub fn footprint(&self, si: &SurfaceInteraction) -> f32 {
        let height = self.cfg.height.max(1) as f32;
        let width = match self.scene.camera {
            Camera::Perspective { tan_half_fov, .. } => 2.0 * tan_half_fov / height * si.distance,
            Camera::Orthographic { size, .. } => size / height,
        };
        let cos = si.ns.dot(si.wo).abs().max(1e-2);
        width / cos.sqrt()
    }

    /// Texture `tex` at the hit, filtered over the pixel's footprint: the one `diff` gives (for
    /// rays after a reflection or refraction), or else the camera's ([`TraceCtx::footprint`]).
    #[inline]
    pub fn texture(
        &self,
        tex: &Texture,
        si: &SurfaceInteraction,
        diff: Option<&SurfaceDifferential>,
    ) -> Rgb {
        match tex {
            Texture::Constant(c) => *c,
            Texture::Image(_) => {
                let width = match diff {
                    Some(d) => d.footprint(),
                    None => self.footprint(si),
                };
                self.scene.texture(tex, si, width)
            }
            _ => tex.eval(si.uv, si.p),
        }
    }
}

impl<'a> TraceCtx<'a> {
    /// A context with zeroed counters.
    pub fn new(scene: &'a Scene, cfg: &'a RenderConfig) -> TraceCtx<'a> {
        TraceCtx {
            scene,
            cfg,
            stats: RayStats::default(),
            path_magnitude: 1.0,
            sample_key: 0,
            streams: 0,
            recorder: None,
            ray_log: None,
            differentials: scene
                .materials
                .iter()
                .any(|m| m.textures().any(|t| matches!(t, Texture::Image(_)))),
        }
    }
}
