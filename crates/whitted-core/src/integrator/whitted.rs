//! The Whitted integrator: Phong local shading with shadow rays, plus recursively traced mirror
//! reflection and Snell refraction (T. Whitted, "An Improved Illumination Model for Shaded
//! Display", *Communications of the ACM* 23(6), 1980; MIT 6.837 lecture "Ray Tracing").
//!
//! At each hit the colour is
//!
//! ```text
//! L = ke + ambient·ka + Σ_lights V·Li·(kd·max(0, N·L) + ks·spec) emission, local Phong, V from shadow rays
//!   + wr · L(reflected ray)                                      R = V − 2(V·N)N
//!   + wt · L(refracted ray)                                      Snell, lecture's T formula
//! ```
//!
//! all multiplied by the Beer–Lambert transmittance of the medium the ray travelled through. The
//! weights come from the material and the Fresnel mode:
//! - `none`: wr = reflective colour, wt = transparent colour (the lecture's "traditional" weights);
//! - `schlick` / `exact`: for a dielectric, wr = reflective·F and wt = transparent·(1 − F) with F
//!   the Fresnel reflectance of the interface; under total internal reflection F = 1, so all of it
//!   goes to the reflected ray. An opaque mirror has no dielectric interface to speak of, so its
//!   reflectance follows Schlick's form with R0 = the reflective colour (the usual approximation
//!   for metals) in both Fresnel modes.
//!
//! Recursion stops at `max_depth` bounces, and a branch is not traced when the largest component of
//! its accumulated weight falls below `min_weight` (or, with `PruneMeasure::Magnitude`, the product
//! of the weights' lengths, the 6.837 course's measure). `ShadowMode::None` traces no shadow rays,
//! and `BackFaces::Black` makes every ray that hits a surface from behind return black. Entering and leaving are decided by the sign of
//! N·I (`front_face`); the normal is flipped to the incident side for the Snell computation, and
//! the pair of indices comes from the [`MediumStack`].
//!
//! ```toml
//! [render]
//! max_depth = 5
//! min_weight = 0.001
//! fresnel = "schlick"        # default for materials that do not choose
//! shadows = "opaque"         # or "tinted": transparent occluders tint by their transparent colour
//! ```

use super::ao::IntegratorKind;
use super::ray_tree::{Interface, ShadowRay};
use super::{MediumStack, PrimaryHit, TraceCtx};
use crate::color::Rgb;
use crate::interaction::SurfaceInteraction;
use crate::light::{area, light_samples, LightSample};
use crate::material::fresnel::{dielectric, reflect, refract, schlick, schlick_rgb};
use crate::material::{Fresnel, SpecularModel};
use crate::ray::{Ray, RayKind};
use crate::render::{BackFaces, PruneMeasure, ShadowMode};

/// Most transparent surfaces a tinted shadow ray passes through before it counts as blocked.
const MAX_TINTED_SHADOW_CROSSINGS: u32 = 32;

impl TraceCtx<'_> {
    /// Traces a camera ray and also reports its first hit for the output variables.
    pub fn trace_camera_ray(&mut self, ray: &Ray) -> (Rgb, PrimaryHit) {
        if self.cfg.integrator == IntegratorKind::AmbientOcclusion {
            return (self.trace_ao_ray(ray), PrimaryHit::MISS);
        }
        let mut primary = PrimaryHit::MISS;
        let l = self.li(
            ray,
            RayKind::Camera,
            0,
            Rgb::WHITE,
            &MediumStack::default(),
            Some(&mut primary),
        );
        (l, primary)
    }

    /// The colour arriving along `ray`, a ray of `kind` at recursion `depth` whose contribution to
    /// the pixel will be scaled by `throughput`, travelling inside `media`.
    pub fn li(
        &mut self,
        ray: &Ray,
        kind: RayKind,
        depth: u32,
        throughput: Rgb,
        media: &MediumStack,
        primary: Option<&mut PrimaryHit>,
    ) -> Rgb {
        // Two copies of the recursion: with the ray-tree hooks, and without any (renders).
        if self.recorder.is_some() {
            self.li_impl::<true>(ray, kind, depth, throughput, media, primary)
        } else {
            self.li_impl::<false>(ray, kind, depth, throughput, media, primary)
        }
    }

    /// [`TraceCtx::li`], with the ray-tree hooks compiled in when `REC`.
    fn li_impl<const REC: bool>(
        &mut self,
        ray: &Ray,
        kind: RayKind,
        depth: u32,
        throughput: Rgb,
        media: &MediumStack,
        primary: Option<&mut PrimaryHit>,
    ) -> Rgb {
        self.stats.count(kind);
        let scene = self.scene;
        let medium = media.current(&scene.materials);
        let hit = scene.geometry.intersect(ray);
        if let Some((seen, t)) = area::seen(&scene.lights, ray, hit.map_or(ray.t_max, |h| h.t)) {
            let att = medium.absorption.beer_lambert(t * ray.dir.length());
            if let Some(rec) = self.hook(REC) {
                // An area light seen directly ends the ray as a miss does, its radiance the colour.
                rec.miss(seen, att, medium.ior);
            }
            return seen * att;
        }
        let Some(hit) = hit else {
            // A ray that leaves into nothing from inside an absorbing medium is absorbed entirely.
            let background = scene.background_along(ray.dir);
            if let Some(rec) = self.hook(REC) {
                let att = medium.absorption.beer_lambert(f32::INFINITY);
                rec.miss(background, att, medium.ior);
            }
            return background * medium.absorption.beer_lambert(f32::INFINITY);
        };
        let si = scene.interaction(ray, &hit);
        let material = scene.shading_material(si.material, si.uv, si.p);
        let material = material.as_ref();
        let wo = si.wo;
        // Normals on the side the ray came from. Interpolated shading normals can tilt past wo;
        // then the geometric one is used, so that N·I > 0 always holds for the Snell computation.
        let ng = if si.front_face { si.ng } else { -si.ng };
        let mut n = if si.front_face { si.ns } else { -si.ns };
        if n.dot(wo) <= 0.0 {
            n = ng;
        }
        let kd = self.texture(&material.diffuse, &si);
        if let Some(rec) = self.hook(REC) {
            let att = medium.absorption.beer_lambert(si.distance);
            rec.hit(&si, &hit, n, material, att, medium.ior);
        }
        if let Some(primary) = primary {
            *primary = PrimaryHit {
                depth: si.distance,
                normal: si.ns,
                albedo: kd,
            };
        }
        if !si.front_face && self.cfg.back_faces == BackFaces::Black {
            if let Some(rec) = self.hook(REC) {
                rec.back_face();
            }
            return Rgb::BLACK;
        }

        let mut color = material.emission + self.ambient_term(&si, material.ambient.unwrap_or(kd));
        for (light_index, ls) in light_samples(&scene.lights, si.p, self.next_stream()) {
            let cos_theta = n.dot(ls.wi);
            // A light below the geometric surface cannot reach it, whatever the shading normal
            // says; only the course's ungated Blinn lobe still adds a highlight from there.
            let ungated = material.specular_model == SpecularModel::BlinnUngated;
            let below = cos_theta <= 0.0 || ng.dot(ls.wi) <= 0.0;
            if (below && !ungated) || ls.li.is_black() {
                continue;
            }
            let visibility = self.visibility(&si, &ls);
            if REC && self.recorder.is_some() {
                let shadow = self.shadow_record(&si, &ls, light_index, visibility);
                if let Some(rec) = self.hook(REC) {
                    rec.shadow(shadow);
                }
            }
            if visibility.is_black() {
                continue;
            }
            let mut reflected = kd * cos_theta.max(0.0);
            if !material.specular.is_black() {
                let lobe = match material.specular_model {
                    SpecularModel::Phong => reflect(ls.wi, n).dot(wo),
                    SpecularModel::Blinn | SpecularModel::BlinnUngated => {
                        n.dot((ls.wi + wo).normalize_or_zero())
                    }
                };
                if lobe > 0.0 {
                    reflected += material.specular * lobe.powf(material.shininess);
                }
            }
            color += ls.li * visibility * reflected;
            if let Some(rec) = self.hook(REC) {
                rec.light_term(ls.li * visibility * reflected);
            }
        }
        if let Some(rec) = self.hook(REC) {
            rec.local(color);
        }

        if depth < self.cfg.max_depth {
            let fresnel = self
                .cfg
                .force_fresnel
                .or(material.fresnel)
                .unwrap_or(self.cfg.fresnel);
            let cos_theta_i = n.dot(wo).clamp(0.0, 1.0);
            let mut w_reflect = material.reflective;
            if material.is_transparent() {
                let (eta_i, eta_t, inside) =
                    media.cross(si.front_face, si.material, &scene.materials);
                let refracted = refract(wo, n, eta_i / eta_t);
                let f = match fresnel {
                    Fresnel::None => None,
                    Fresnel::Schlick => Some(schlick(cos_theta_i, eta_i, eta_t)),
                    Fresnel::Exact => Some(dielectric(cos_theta_i, eta_i, eta_t)),
                };
                if let Some(f) = f {
                    w_reflect = material.reflective * f;
                }
                if let Some(rec) = self.hook(REC) {
                    let tir = refracted.is_none();
                    rec.interface(Interface {
                        eta_i,
                        eta_t,
                        fresnel_mode: fresnel,
                        fresnel: f,
                        tir,
                    });
                }
                if let Some(wt_dir) = refracted {
                    let w_transmit = match f {
                        Some(f) => material.transparent * (1.0 - f),
                        None => material.transparent,
                    };
                    let traced = self.worth_tracing(throughput, w_transmit);
                    if let Some(rec) = self.hook(REC) {
                        rec.branch(RayKind::Refraction, w_transmit, traced);
                    }
                    if traced {
                        let ray_t = si.spawn_ray(wt_dir);
                        let child = throughput * w_transmit;
                        if let Some(rec) = self.hook(REC) {
                            rec.descend(RayKind::Refraction, &ray_t, w_transmit, child);
                        }
                        let parent = self.enter_branch(w_transmit);
                        let lt = self.li_impl::<REC>(
                            &ray_t,
                            RayKind::Refraction,
                            depth + 1,
                            child,
                            &inside,
                            None,
                        );
                        if let Some(rec) = self.hook(REC) {
                            rec.ascend(lt);
                        }
                        color += w_transmit * lt;
                        self.path_magnitude = parent;
                    }
                }
            } else if fresnel != Fresnel::None && !material.reflective.is_black() {
                w_reflect = schlick_rgb(cos_theta_i, material.reflective);
            }
            let traced = self.worth_tracing(throughput, w_reflect);
            if let Some(rec) = self.hook(REC) {
                rec.branch(RayKind::Reflection, w_reflect, traced);
            }
            if traced {
                let ray_r = si.spawn_ray(reflect(wo, n));
                let child = throughput * w_reflect;
                if let Some(rec) = self.hook(REC) {
                    rec.descend(RayKind::Reflection, &ray_r, w_reflect, child);
                }
                let parent = self.enter_branch(w_reflect);
                let lr =
                    self.li_impl::<REC>(&ray_r, RayKind::Reflection, depth + 1, child, media, None);
                if let Some(rec) = self.hook(REC) {
                    rec.ascend(lr);
                }
                color += w_reflect * lr;
                self.path_magnitude = parent;
            }
        }
        color * medium.absorption.beer_lambert(si.distance)
    }

    /// The recorder, when `REC` (a constant) and one is set: with `REC` false this is `None` at
    /// compile time and the hook it guards disappears.
    #[inline(always)]
    fn hook(&mut self, rec: bool) -> Option<&mut super::RayTree> {
        if rec {
            self.recorder.as_deref_mut()
        } else {
            None
        }
    }

    /// The record of the shadow ray `visibility` traced towards `ls`, with the first surface in
    /// its way (found by a second, closest-hit query: only ever run while recording a tree).
    fn shadow_record(
        &self,
        si: &SurfaceInteraction,
        ls: &LightSample,
        light: usize,
        visibility: Rgb,
    ) -> ShadowRay {
        let ray = match ls.position {
            Some(p) => si.spawn_ray_to(p),
            None => si.spawn_ray(ls.wi),
        };
        let scale = ray.dir.length();
        let blocker = if self.cfg.shadows == ShadowMode::None {
            None
        } else {
            self.scene.geometry.intersect(&ray).map(|h| {
                (
                    h.t * scale,
                    h.prim_idx,
                    self.scene.geometry.hit_material(&h).0,
                )
            })
        };
        ShadowRay {
            light,
            origin: ray.origin,
            dir: ray.dir.normalize_or_zero(),
            distance: if ray.t_max.is_finite() {
                ray.t_max * scale
            } else {
                f32::INFINITY
            },
            traced: self.cfg.shadows != ShadowMode::None,
            visibility,
            blocker,
            contribution: Rgb::BLACK,
        }
    }

    /// Whether a branch of weight `w` below a path of weight `throughput` is traced, by the
    /// configured [`PruneMeasure`].
    fn worth_tracing(&self, throughput: Rgb, w: Rgb) -> bool {
        match self.cfg.prune {
            PruneMeasure::MaxComponent => (throughput * w).max_component() >= self.cfg.min_weight,
            PruneMeasure::Magnitude => {
                !w.is_black() && self.path_magnitude * w.magnitude() >= self.cfg.min_weight
            }
        }
    }

    /// Multiplies the path's magnitude by the branch weight's, returning the old value to restore.
    fn enter_branch(&mut self, w: Rgb) -> f32 {
        let parent = self.path_magnitude;
        self.path_magnitude = parent * w.magnitude();
        parent
    }

    /// How much of a light's sample reaches the shading point: 0 or 1 with opaque shadows, the
    /// product of the transparent colours crossed with tinted shadows, 1 without shadow rays.
    // Always inlined: `li` has two copies (with and without the ray-tree hooks), and the extra
    // caller would otherwise make LLVM call this out of line from the hot one.
    #[inline(always)]
    fn visibility(&mut self, si: &SurfaceInteraction, ls: &LightSample) -> Rgb {
        if self.cfg.shadows == ShadowMode::None {
            return Rgb::WHITE;
        }
        self.stats.count(RayKind::Shadow);
        let scene = self.scene;
        let shadow_ray = |from: &SurfaceInteraction| match ls.position {
            Some(p) => from.spawn_ray_to(p),
            None => from.spawn_ray(ls.wi),
        };
        let ray = shadow_ray(si);
        match self.cfg.shadows {
            ShadowMode::Opaque => {
                if scene.geometry.occluded(&ray) {
                    Rgb::BLACK
                } else {
                    Rgb::WHITE
                }
            }
            ShadowMode::None => Rgb::WHITE,
            ShadowMode::Tinted => {
                let mut tint = Rgb::WHITE;
                let mut ray = ray;
                for _ in 0..MAX_TINTED_SHADOW_CROSSINGS {
                    let Some(hit) = scene.geometry.intersect(&ray) else {
                        return tint;
                    };
                    let blocker = scene.geometry.interaction_with(&ray, &hit, |_| false);
                    let m = scene.material(blocker.material);
                    if !m.is_transparent() {
                        return Rgb::BLACK;
                    }
                    tint *= m.transparent;
                    if tint.is_black() {
                        return Rgb::BLACK;
                    }
                    ray = shadow_ray(&blocker);
                    self.stats.count(RayKind::Shadow);
                }
                Rgb::BLACK
            }
        }
    }
}
