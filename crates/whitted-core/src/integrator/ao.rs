//! Ambient occlusion: the fraction of a point's hemisphere that is open up to a distance.
//!
//! AO(p) = (1/n) Σ V(p, ωᵢ), with n directions ωᵢ drawn from the cosine-weighted hemisphere around
//! the surface normal and V = 1 when a ray in that direction meets nothing within `max_distance`.
//! Because of the cosine weighting, this estimates (1/π) ∫ V(ω) cos θ dω, the quantity whose
//! value is 1 on an open plane, 0 inside a closed box and ½ at the foot of an infinite wall.
//!
//! The directions come from a stratified (N-rooks) pattern on the unit square, mapped to the
//! disk by the concentric map and lifted to the hemisphere (Malley's method). The pattern is
//! keyed by a stream of the camera sample, so AO is deterministic per pixel.
//!
//! AO is used in two ways:
//! - the **ambient term** of Whitted shading: with `[render] ao = { … }` (or `--ao`), the term
//!   `ambient · k_a` becomes `ambient · k_a · AO(p)`, the lecture's remedy for the flat ambient
//!   term. With an environment map it becomes `k_a · E(p)` instead: the environment seen by the
//!   open directions, averaged with the cosine weighting;
//! - an **integrator**: `integrator = "ao"` (or `--integrator ao`) renders AO(first hit) as grey,
//!   with 1 for camera rays that hit nothing. It records no first-hit output variables (depth,
//!   normal, albedo stay at their miss values).
//!
//! - an **output variable**: `--aov ao` (or `aovs=["ao"]` in Python) records AO(first hit) of
//!   every camera sample, averaged over the pixel, with the scene's or the flags' sample count
//!   and distance (the defaults of [`AoConfig`] when AO is off). Its rays come from a stream of
//!   their own ([`TraceCtx::occlusion_aov`]), so the colour image is the same, byte for byte,
//!   with or without it.
//!
//! The hemisphere is around the geometric normal on the side the ray came from. Shading normals
//! are not used because they can tilt the hemisphere into the surface.

use super::TraceCtx;
use crate::color::Rgb;
use crate::interaction::SurfaceInteraction;
use crate::light::area::{concentric_disk, stratified};
use crate::math::{coordinate_system, Vec3};
use crate::ray::{Ray, RayKind};
use crate::sampling::rng::hash;

/// Most AO rays per shading point.
pub const MAX_AO_SAMPLES: u32 = 4096;

/// How ambient occlusion is estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AoConfig {
    /// Rays per shading point, 1 to [`MAX_AO_SAMPLES`].
    pub samples: u32,
    /// Occluders farther than this do not count (∞: any occluder).
    pub max_distance: f32,
}

impl Default for AoConfig {
    fn default() -> Self {
        AoConfig {
            samples: 16,
            max_distance: f32::INFINITY,
        }
    }
}

impl AoConfig {
    /// Checks the numbers, returning a sentence about the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_AO_SAMPLES).contains(&self.samples) {
            return Err(format!(
                "ambient occlusion takes 1 to {MAX_AO_SAMPLES} samples, found {}",
                self.samples
            ));
        }
        if !(self.max_distance > 0.0) {
            return Err(format!(
                "the ambient-occlusion distance must be positive, found {}",
                self.max_distance
            ));
        }
        Ok(())
    }
}

/// Direction `(u, v)` of the cosine-weighted hemisphere around the unit normal `n`.
#[inline]
pub fn cosine_hemisphere(u: f32, v: f32, n: Vec3) -> Vec3 {
    let (x, y) = concentric_disk(u, v);
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    let (a, b) = coordinate_system(n);
    (x * a + y * b + z * n).normalize_or_zero()
}

/// Which integrator computes a camera ray's colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IntegratorKind {
    /// The recursive Whitted integrator.
    #[default]
    Whitted,
    /// Ambient occlusion of the first hit, as grey.
    AmbientOcclusion,
}

impl TraceCtx<'_> {
    /// The open directions at `si`, weighted by `weight(direction)` for each open one and
    /// averaged over `cfg.samples` cosine-distributed directions. `n` is the geometric normal on
    /// the incident side.
    pub fn occlusion_weighted(
        &mut self,
        si: &SurfaceInteraction,
        n: Vec3,
        cfg: &AoConfig,
        weight: impl Fn(Vec3) -> Rgb,
    ) -> Rgb {
        let key = self.next_stream();
        self.occlusion_keyed(si, n, cfg, key, weight)
    }

    /// [`TraceCtx::occlusion_weighted`] with the directions drawn from stream `key`.
    fn occlusion_keyed(
        &mut self,
        si: &SurfaceInteraction,
        n: Vec3,
        cfg: &AoConfig,
        key: u64,
        weight: impl Fn(Vec3) -> Rgb,
    ) -> Rgb {
        let count = cfg.samples.max(1);
        let mut sum = Rgb::BLACK;
        for i in 0..count {
            let [u, v] = stratified(i, count, key);
            let w = cosine_hemisphere(u, v, n);
            let mut ray = si.spawn_ray(w);
            ray.t_max = cfg.max_distance;
            self.count_ray(RayKind::Shadow, &ray, true);
            if !self.scene.geometry.occluded(&ray) {
                sum += weight(w);
            }
        }
        sum * (1.0 / count as f32)
    }

    /// AO(p) at `si` (see the module doc).
    pub fn ambient_occlusion(&mut self, si: &SurfaceInteraction, n: Vec3, cfg: &AoConfig) -> f32 {
        self.occlusion_weighted(si, n, cfg, |_| Rgb::WHITE).r
    }

    /// AO(p) at a camera ray's first hit `si` for the `ao` output variable, `n` the geometric
    /// normal on the incident side. The directions come from a stream keyed by the camera sample
    /// alone, outside the numbered streams of [`TraceCtx::next_stream`]: taking a number would
    /// shift every later stream of the sample (area-light samples, the AO ambient term) and so
    /// change the colour image.
    pub fn occlusion_aov(&mut self, si: &SurfaceInteraction, n: Vec3) -> f32 {
        let cfg = self.cfg.ao.unwrap_or_default();
        // Stream numbers count up from 1, so u64::MAX is never one of them.
        let key = hash(&[self.sample_key, u64::MAX]);
        self.occlusion_keyed(si, n, &cfg, key, |_| Rgb::WHITE).r
    }

    /// The ambient light reaching `si` with reflectance `ka`: `ambient · ka`, times AO when
    /// ambient occlusion is on (and replaced by the environment's light through the open
    /// directions when the scene has an environment map).
    pub fn ambient_term(&mut self, si: &SurfaceInteraction, ka: Rgb) -> Rgb {
        let Some(cfg) = self.cfg.ao else {
            return self.scene.ambient * ka;
        };
        let n = if si.front_face { si.ng } else { -si.ng };
        let scene = self.scene;
        if scene.environment.is_none() && (scene.ambient * ka).is_black() {
            // Nothing to occlude: trace no rays.
            return Rgb::BLACK;
        }
        match scene.environment {
            Some(env) => {
                ka * self.occlusion_weighted(si, n, &cfg, |w| env.radiance(&scene.images, w))
            }
            None => scene.ambient * ka * self.ambient_occlusion(si, n, &cfg),
        }
    }

    /// The AO integrator's value along a camera ray: AO of the first hit, 1 for a miss.
    pub fn trace_ao_ray(&mut self, ray: &Ray) -> Rgb {
        self.count_ray(RayKind::Camera, ray, false);
        let Some(hit) = self.scene.geometry.intersect(ray) else {
            return Rgb::WHITE;
        };
        let si = self.scene.geometry.interaction_with(ray, &hit, |_| false);
        let n = if si.front_face { si.ng } else { -si.ng };
        let cfg = self.cfg.ao.unwrap_or_default();
        Rgb::splat(self.ambient_occlusion(&si, n, &cfg))
    }
}
