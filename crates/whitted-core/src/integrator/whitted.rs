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
use crate::material::fresnel::{dielectric, reflect, reflect_above, refract, schlick, schlick_rgb};
use crate::material::{Fresnel, SpecularModel};
use crate::math::Vec3;
use crate::ray::differential::{RayDifferential, SurfaceDifferential};
use crate::ray::{Ray, RayKind};
use crate::render::{BackFaces, PruneMeasure, ShadowMode};

/// A reflected or refracted ray to trace from a hit: which, where to, with what weight, and
/// (for refraction) the relative index η_i/η_t its differentials need.
struct Branch {
    kind: RayKind,
    dir: Vec3,
    weight: Rgb,
    eta: f32,
}

/// Most transparent surfaces a tinted shadow ray passes through before it counts as blocked.
const MAX_TINTED_SHADOW_CROSSINGS: u32 = 32;

impl TraceCtx<'_> {
    /// Traces a camera ray and also reports its first hit for the output variables.
    pub fn trace_camera_ray(&mut self, ray: &Ray) -> (Rgb, PrimaryHit) {
        if self.cfg.integrator == IntegratorKind::AmbientOcclusion {
            let l = self.trace_ao_ray(ray);
            // The AO integrator's value is the AO output variable's, from the same estimate.
            let ao = if self.cfg.aovs.ao { l.r } else { 1.0 };
            return (
                l,
                PrimaryHit {
                    ao,
                    ..PrimaryHit::MISS
                },
            );
        }
        let mut primary = PrimaryHit::MISS;
        let diff = self
            .differentials
            .then(|| RayDifferential::camera(&self.scene.camera, self.cfg.height, ray.dir));
        let l = self.li(
            ray,
            RayKind::Camera,
            0,
            Rgb::WHITE,
            &MediumStack::default(),
            Some(&mut primary),
            diff.as_ref(),
        );
        (l, primary)
    }

    /// The colour arriving along `ray`, a ray of `kind` at recursion `depth` whose contribution to
    /// the pixel will be scaled by `throughput`, travelling inside `media`, with its
    /// [differentials](crate::ray::differential) `diff` if it carries them.
    #[allow(clippy::too_many_arguments)]
    pub fn li(
        &mut self,
        ray: &Ray,
        kind: RayKind,
        depth: u32,
        throughput: Rgb,
        media: &MediumStack,
        primary: Option<&mut PrimaryHit>,
        diff: Option<&RayDifferential>,
    ) -> Rgb {
        // Copies of the recursion with and without the ray-tree hooks, and with and without the
        // differentials: ordinary renders of scenes without image textures run neither.
        let (t, m, p, d) = (throughput, media, primary, diff);
        match (self.recorder.is_some(), diff.is_some()) {
            (true, true) => self.li_impl::<true, true>(ray, kind, depth, t, m, p, d),
            (true, false) => self.li_impl::<true, false>(ray, kind, depth, t, m, p, d),
            (false, true) => self.li_impl::<false, true>(ray, kind, depth, t, m, p, d),
            (false, false) => self.li_impl::<false, false>(ray, kind, depth, t, m, p, d),
        }
    }

    /// [`TraceCtx::li`], with the ray-tree hooks compiled in when `REC` and the differentials
    /// (`diff` is then `Some`) when `DIFF`.
    #[allow(clippy::too_many_arguments)]
    fn li_impl<const REC: bool, const DIFF: bool>(
        &mut self,
        ray: &Ray,
        kind: RayKind,
        depth: u32,
        throughput: Rgb,
        media: &MediumStack,
        primary: Option<&mut PrimaryHit>,
        diff: Option<&RayDifferential>,
    ) -> Rgb {
        self.count_ray(kind, ray, false);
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
        let wo = si.wo;
        // Normals on the side the ray came from. Interpolated shading normals can tilt past wo;
        // then the geometric one is used, so that N·I > 0 always holds for the Snell computation.
        let ng = if si.front_face { si.ng } else { -si.ng };
        let mut n = if si.front_face { si.ns } else { -si.ns };
        if n.dot(wo) <= 0.0 {
            n = ng;
        }
        // The footprint of this hit for the children's differentials; the first hit's own
        // texture lookups use the camera's closed form instead (the same footprint, without the
        // rounding of the vector algebra).
        let sd = if DIFF {
            diff.map(|d| d.at_hit(&scene.geometry, &hit, &si, -wo, n))
        } else {
            None
        };
        let lookup_diff = sd.as_ref().filter(|_| depth > 0);
        let material =
            scene.shading_material(si.material, si.p, &|t| self.texture(t, &si, lookup_diff));
        let material = material.as_ref();
        let kd = self.texture(&material.diffuse, &si, lookup_diff);
        let diffs = if DIFF { diff.zip(sd.as_ref()) } else { None };
        if let Some(rec) = self.hook(REC) {
            let att = medium.absorption.beer_lambert(si.distance);
            rec.hit(&si, &hit, n, material, att, medium.ior);
        }
        if let Some(primary) = primary {
            *primary = PrimaryHit {
                depth: si.distance,
                normal: si.ns,
                albedo: kd,
                ao: if self.cfg.aovs.ao {
                    self.occlusion_aov(&si, ng)
                } else {
                    1.0
                },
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
                    let branch = Branch {
                        kind: RayKind::Refraction,
                        dir: wt_dir,
                        weight: w_transmit,
                        eta: eta_i / eta_t,
                    };
                    if let Some(lt) =
                        self.branch::<REC, DIFF>(&si, n, &branch, throughput, depth, &inside, diffs)
                    {
                        color += lt;
                    }
                }
            } else if fresnel != Fresnel::None && !material.reflective.is_black() {
                w_reflect = schlick_rgb(cos_theta_i, material.reflective);
            }
            let branch = Branch {
                kind: RayKind::Reflection,
                dir: reflect_above(wo, n, ng),
                weight: w_reflect,
                eta: 1.0,
            };
            if let Some(lr) =
                self.branch::<REC, DIFF>(&si, n, &branch, throughput, depth, media, diffs)
            {
                color += lr;
            }
        }
        color * medium.absorption.beer_lambert(si.distance)
    }

    /// Traces the reflected or refracted `branch` from `si` (shading normal `n` on the incident
    /// side) when its weight is worth it, with the ray-tree hooks when `REC`: the weighted colour
    /// it brings, or `None` when pruned. `diffs` are the parent ray's differentials and their
    /// transfer to `si`, when the scene carries them; the child's are derived only once it is
    /// traced.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn branch<const REC: bool, const DIFF: bool>(
        &mut self,
        si: &SurfaceInteraction,
        n: Vec3,
        branch: &Branch,
        throughput: Rgb,
        depth: u32,
        media: &MediumStack,
        diffs: Option<(&RayDifferential, &SurfaceDifferential)>,
    ) -> Option<Rgb> {
        let (kind, w) = (branch.kind, branch.weight);
        let traced = self.worth_tracing(throughput, w);
        if let Some(rec) = self.hook(REC) {
            rec.branch(kind, w, traced);
        }
        if !traced {
            return None;
        }
        let ray = si.spawn_ray(branch.dir);
        let child = throughput * w;
        if let Some(rec) = self.hook(REC) {
            rec.descend(kind, &ray, w, child);
        }
        let parent = self.enter_branch(w);
        let child_diff = diffs.filter(|_| DIFF).map(|(d, s)| match kind {
            RayKind::Refraction => d.refract(s, -si.wo, n, branch.eta, branch.dir),
            _ => d.reflect(s, -si.wo, n),
        });
        let l = self.li_impl::<REC, DIFF>(
            &ray,
            kind,
            depth + 1,
            child,
            media,
            None,
            child_diff.as_ref(),
        );
        if let Some(rec) = self.hook(REC) {
            rec.ascend(l);
        }
        self.path_magnitude = parent;
        Some(w * l)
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
    // Always inlined: `li` has several copies (with and without the ray-tree hooks and the
    // differentials), and the extra callers would otherwise make LLVM call this out of line.
    #[inline(always)]
    fn visibility(&mut self, si: &SurfaceInteraction, ls: &LightSample) -> Rgb {
        if self.cfg.shadows == ShadowMode::None {
            return Rgb::WHITE;
        }
        let scene = self.scene;
        let shadow_ray = |from: &SurfaceInteraction| match ls.position {
            Some(p) => from.spawn_ray_to(p),
            None => from.spawn_ray(ls.wi),
        };
        let ray = shadow_ray(si);
        let tinted = self.cfg.shadows == ShadowMode::Tinted;
        self.count_ray(RayKind::Shadow, &ray, !tinted);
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
                    // The blocker's transparent colour at the point crossed: a map or a mix
                    // can make it vary over the surface.
                    let blocker = scene.interaction(&ray, &hit);
                    let m = scene.material_at(blocker.material, blocker.uv, blocker.p);
                    if !m.is_transparent() {
                        return Rgb::BLACK;
                    }
                    tint *= m.transparent;
                    if tint.is_black() {
                        return Rgb::BLACK;
                    }
                    ray = shadow_ray(&blocker);
                    self.count_ray(RayKind::Shadow, &ray, false);
                }
                Rgb::BLACK
            }
        }
    }
}
