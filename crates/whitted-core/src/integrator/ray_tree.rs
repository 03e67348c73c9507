//! The ray tree of one camera sample, as the integrator traced it (the lecture's picture of R, T
//! and L rays), recorded on request.
//!
//! The Whitted integrator carries an optional [`RayTree`] in its [`TraceCtx`]; with none there
//! (every ordinary render) each hook is one test of a `None` and nothing else. With one, every
//! ray the integrator traces for the sample becomes a [`RayNode`]: the camera ray is node 0, and
//! reflected and transmitted rays are children of the hit that spawned them. Shadow rays are kept
//! on the node they were traced from ([`ShadowRay`]), with what blocked them.
//!
//! *Invariant:* the [`RayNode::contribution`]s of all nodes add up to the sample's radiance
//! ([`RayTree::radiance`]), up to rounding. A node's contribution is its local colour (emission,
//! ambient and direct light; the background for a miss) times the product, along the path from
//! the camera, of the branch weights and of the Beer–Lambert transmittances of every segment
//! (its own included) — exactly the factors by which [`TraceCtx::li`] scales it on the way back.

use super::TraceCtx;
use crate::color::Rgb;
use crate::interaction::{Hit, SurfaceInteraction};
use crate::material::{Fresnel, Material};
use crate::math::{Point3, Vec3};
use crate::ray::{Ray, RayKind};
use crate::render::adaptive::plan_pixel;
use crate::render::supersample::{camera_ray, sample_key, sample_position};
use crate::render::RenderConfig;
use crate::scene::Scene;

/// Why a ray spawned no reflected or transmitted child.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// It hit nothing: the background (attenuated by the medium it travelled in) is its colour.
    Miss,
    /// It hit a surface from behind under `BackFaces::Black`, and returned black.
    BackFace,
    /// The surface reflects or transmits, but the recursion had reached `max_depth`.
    MaxDepth,
    /// Every branch the surface offered weighed less than `min_weight` (see [`RayNode::pruned`]).
    MinWeight,
    /// The surface neither reflects nor transmits: local shading only.
    Diffuse,
}

impl StopReason {
    /// The lower-case name used in the JSON schema and the terminal print.
    pub fn name(self) -> &'static str {
        match self {
            StopReason::Miss => "miss",
            StopReason::BackFace => "back_face",
            StopReason::MaxDepth => "max_depth",
            StopReason::MinWeight => "min_weight",
            StopReason::Diffuse => "diffuse",
        }
    }
}

/// Where a ray hit, and what.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitInfo {
    /// The hit point.
    pub point: Point3,
    /// Geometric normal, outward as the shape defines it.
    pub ng: Vec3,
    /// Shading normal, outward.
    pub ns: Vec3,
    /// The normal the integrator shaded with: the shading normal turned to the ray's side.
    pub n: Vec3,
    /// Whether the ray arrived on the outward side.
    pub front_face: bool,
    /// Index of the primitive in its group.
    pub primitive: u32,
    /// Index of the instance it was reached through, if any.
    pub instance: Option<u32>,
    /// Index of the material (names live with the scene loader).
    pub material: u32,
    /// Texture coordinates.
    pub uv: [f32; 2],
    /// Whether the material reflects or transmits at all.
    pub specular: bool,
}

/// What crossing a dielectric surface looked like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interface {
    /// Index of refraction on the incident side.
    pub eta_i: f32,
    /// Index of refraction on the transmitted side.
    pub eta_t: f32,
    /// The Fresnel mode in effect.
    pub fresnel_mode: Fresnel,
    /// The Fresnel reflectance F, if the mode computes one.
    pub fresnel: Option<f32>,
    /// Whether total internal reflection happened (Snell gave no transmitted direction).
    pub tir: bool,
}

/// A shadow ray towards one light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowRay {
    /// Index of the light in the scene.
    pub light: usize,
    /// Where the ray starts (offset off the surface).
    pub origin: Point3,
    /// Unit direction towards the light.
    pub dir: Vec3,
    /// Distance to the light (+∞ for a directional light).
    pub distance: f32,
    /// Whether a ray was traced at all (not with `ShadowMode::None`, where every light is seen).
    pub traced: bool,
    /// How much of the light got through: 0 or 1 with opaque shadows, a tint with tinted ones.
    pub visibility: Rgb,
    /// The first surface along the ray, if one lies before the light: (distance, primitive,
    /// material).
    pub blocker: Option<(f32, u32, u32)>,
    /// What this light added to the node's local colour.
    pub contribution: Rgb,
}

/// One ray of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct RayNode {
    /// Index of the parent node; `None` for the camera ray.
    pub parent: Option<usize>,
    /// Indices of the reflected and transmitted rays this ray's hit spawned.
    pub children: Vec<usize>,
    /// Camera, reflection or refraction.
    pub kind: RayKind,
    /// Recursion depth: 0 for the camera ray.
    pub depth: u32,
    /// Origin of the ray.
    pub origin: Point3,
    /// Unit direction.
    pub dir: Vec3,
    /// Distance to the hit, `None` for a miss.
    pub t: Option<f32>,
    /// The hit, `None` for a miss.
    pub hit: Option<HitInfo>,
    /// The branch weight the parent scales this ray's colour by (white for the camera ray).
    pub weight: Rgb,
    /// The product of the branch weights from the camera (as the integrator prunes with it).
    pub throughput: Rgb,
    /// Beer–Lambert transmittance of this ray's segment through the medium it travels in.
    pub attenuation: Rgb,
    /// Index of refraction of the medium the ray travels in.
    pub medium_ior: f32,
    /// Emission + ambient + direct light at the hit (the background for a miss), unweighted.
    pub local: Rgb,
    /// The shadow rays traced from the hit.
    pub shadows: Vec<ShadowRay>,
    /// The dielectric crossing at the hit, for transparent materials within the depth limit.
    pub interface: Option<Interface>,
    /// Weight of the reflected branch, if one was considered.
    pub w_reflect: Option<Rgb>,
    /// Weight of the transmitted branch, if one was considered (not under TIR).
    pub w_transmit: Option<Rgb>,
    /// Branches considered but not traced because they weighed less than `min_weight`.
    pub pruned: Vec<(RayKind, Rgb)>,
    /// Why the ray has no children, if it has none.
    pub stop: Option<StopReason>,
    /// The colour the ray carried back (before its parent's weight).
    pub radiance: Rgb,
    /// This node's share of the sample's radiance; the shares of all nodes sum to it.
    pub contribution: Rgb,
}

impl RayNode {
    fn new(parent: Option<usize>, kind: RayKind, depth: u32, ray: &Ray, weight: Rgb) -> RayNode {
        RayNode {
            parent,
            children: Vec::new(),
            kind,
            depth,
            origin: ray.origin,
            dir: ray.dir.normalize_or_zero(),
            t: None,
            hit: None,
            weight,
            throughput: weight,
            attenuation: Rgb::WHITE,
            medium_ior: 1.0,
            local: Rgb::BLACK,
            shadows: Vec::new(),
            interface: None,
            w_reflect: None,
            w_transmit: None,
            pruned: Vec::new(),
            stop: None,
            radiance: Rgb::BLACK,
            contribution: Rgb::BLACK,
        }
    }

    /// The end of the ray: its hit point, or `origin + far·dir` for a miss.
    pub fn end(&self, far: f32) -> Point3 {
        match self.hit {
            Some(h) => h.point,
            None => self.origin + far * self.dir,
        }
    }
}

/// The recorded tree of one camera sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RayTree {
    /// The rays; node 0 is the camera ray, and parents come before their children.
    pub nodes: Vec<RayNode>,
    /// The sample's radiance as the integrator returned it.
    pub radiance: Rgb,
    /// The node new records go to.
    cursor: usize,
}

impl RayTree {
    /// Shadow rays traced from all nodes.
    pub fn shadow_count(&self) -> usize {
        self.nodes
            .iter()
            .map(|n| n.shadows.iter().filter(|s| s.traced).count())
            .sum()
    }

    /// Deepest recursion reached.
    pub fn max_depth(&self) -> u32 {
        self.nodes.iter().map(|n| n.depth).max().unwrap_or(0)
    }

    /// Branches not traced for weighing too little.
    pub fn pruned_count(&self) -> usize {
        self.nodes.iter().map(|n| n.pruned.len()).sum()
    }

    /// Rays traced: tree nodes plus shadow rays.
    pub fn ray_count(&self) -> usize {
        self.nodes.len() + self.shadow_count()
    }

    /// The sum of the nodes' contributions (equal to [`RayTree::radiance`] up to rounding).
    pub fn contribution_sum(&self) -> Rgb {
        self.nodes
            .iter()
            .fold(Rgb::BLACK, |acc, n| acc + n.contribution)
    }

    fn node(&mut self) -> &mut RayNode {
        let c = self.cursor;
        &mut self.nodes[c]
    }

    // Hooks called by the integrator, all through `if let Some(rec) = …` so that they cost
    // nothing when no tree is recorded: `li` is compiled with and without them, and the
    // copies that ordinary renders run have no hooks at all.

    pub(crate) fn begin_camera(&mut self, ray: &Ray) {
        self.nodes.clear();
        self.nodes
            .push(RayNode::new(None, RayKind::Camera, 0, ray, Rgb::WHITE));
        self.cursor = 0;
    }

    pub(crate) fn descend(&mut self, kind: RayKind, ray: &Ray, weight: Rgb, throughput: Rgb) {
        let parent = self.cursor;
        let depth = self.nodes[parent].depth + 1;
        let mut node = RayNode::new(Some(parent), kind, depth, ray, weight);
        node.throughput = throughput;
        self.nodes.push(node);
        let id = self.nodes.len() - 1;
        self.nodes[parent].children.push(id);
        self.cursor = id;
    }

    pub(crate) fn ascend(&mut self, radiance: Rgb) {
        self.node().radiance = radiance;
        if let Some(p) = self.nodes[self.cursor].parent {
            self.cursor = p;
        }
    }

    pub(crate) fn miss(&mut self, background: Rgb, attenuation: Rgb, ior: f32) {
        let n = self.node();
        n.local = background;
        n.attenuation = attenuation;
        n.medium_ior = ior;
        n.stop = Some(StopReason::Miss);
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn hit(
        &mut self,
        si: &SurfaceInteraction,
        hit: &Hit,
        n: Vec3,
        material: &Material,
        attenuation: Rgb,
        ior: f32,
    ) {
        let node = self.node();
        node.t = Some(si.distance);
        node.hit = Some(HitInfo {
            point: si.p,
            ng: si.ng,
            ns: si.ns,
            n,
            front_face: si.front_face,
            primitive: hit.prim_idx,
            instance: (hit.instance_idx != Hit::NO_INSTANCE).then_some(hit.instance_idx),
            material: si.material.0,
            uv: si.uv,
            specular: !material.reflective.is_black() || material.is_transparent(),
        });
        node.attenuation = attenuation;
        node.medium_ior = ior;
    }

    pub(crate) fn back_face(&mut self) {
        self.node().stop = Some(StopReason::BackFace);
    }

    pub(crate) fn shadow(&mut self, shadow: ShadowRay) {
        self.node().shadows.push(shadow);
    }

    pub(crate) fn light_term(&mut self, term: Rgb) {
        if let Some(s) = self.node().shadows.last_mut() {
            s.contribution = term;
        }
    }

    pub(crate) fn local(&mut self, local: Rgb) {
        self.node().local = local;
    }

    pub(crate) fn interface(&mut self, interface: Interface) {
        self.node().interface = Some(interface);
    }

    pub(crate) fn branch(&mut self, kind: RayKind, w: Rgb, traced: bool) {
        let node = self.node();
        match kind {
            RayKind::Refraction => node.w_transmit = Some(w),
            _ => node.w_reflect = Some(w),
        }
        if !traced && !w.is_black() {
            node.pruned.push((kind, w));
        }
    }

    /// Closes the tree: the radiance, each childless node's stop reason and every contribution.
    pub(crate) fn finish(&mut self, radiance: Rgb, cfg: &RenderConfig) {
        self.radiance = radiance;
        if let Some(root) = self.nodes.first_mut() {
            root.radiance = radiance;
        }
        // Parents precede children, so one forward pass carries the path factors down.
        let mut path = vec![Rgb::WHITE; self.nodes.len()];
        for i in 0..self.nodes.len() {
            let n = &self.nodes[i];
            let above = n.parent.map_or(Rgb::WHITE, |p| path[p]);
            path[i] = above * n.weight * n.attenuation;
            let stop = match (n.stop, &n.hit) {
                (Some(s), _) => Some(s),
                (None, _) if !n.children.is_empty() => None,
                (None, Some(h)) if !h.specular => Some(StopReason::Diffuse),
                (None, Some(_)) if n.depth >= cfg.max_depth => Some(StopReason::MaxDepth),
                (None, Some(_)) if !n.pruned.is_empty() => Some(StopReason::MinWeight),
                (None, _) => Some(StopReason::Diffuse),
            };
            let n = &mut self.nodes[i];
            n.stop = stop;
            n.contribution = path[i] * n.local;
        }
    }
}

/// Traces the camera ray `ray` with a recorder and returns its tree. `key` is the camera
/// sample's random-stream key (see [`TraceCtx::begin_sample`]): with the key the render used,
/// area-light and ambient-occlusion samples are the rendered ones, and so is the tree.
pub fn record_ray(scene: &Scene, cfg: &RenderConfig, ray: &Ray, key: u64) -> RayTree {
    let mut tree = RayTree::default();
    tree.begin_camera(ray);
    let l = {
        let mut ctx = TraceCtx::new(scene, cfg);
        ctx.begin_sample(key);
        ctx.recorder = Some(&mut tree);
        ctx.trace_camera_ray(ray).0
    };
    tree.finish(l, cfg);
    tree
}

/// One camera sample of a pixel with its tree.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelSample {
    /// Film position in pixels.
    pub position: (f32, f32),
    /// The sample's share of the pixel; the shares of a pixel's samples sum to 1. Under the box
    /// filter of radius ½ the pixel is Σ weight · radiance. (Wider filters also weigh in the
    /// neighbours' samples, which these trees do not describe.)
    pub weight: f32,
    /// Under adaptive supersampling, the subdivision level that introduced the point (0: a
    /// corner of the pixel); `None` for fixed-count samplers.
    pub level: Option<u32>,
    /// The random-stream key the sample was traced with.
    pub key: u64,
    /// The tree.
    pub tree: RayTree,
}

/// The trees of every sample of pixel (`x`, `y`), as the render traces them: the fixed-count
/// sampler's samples, each weighing 1/n, or under adaptive supersampling the corner and
/// subdivision points of the pixel's own subdivision ([`plan_pixel`]), weighted by the squares
/// they are corners of.
pub fn record_pixel(scene: &Scene, cfg: &RenderConfig, x: u32, y: u32) -> Vec<PixelSample> {
    if let Some(adaptive) = &cfg.adaptive {
        return plan_pixel(scene, cfg, adaptive, x, y)
            .into_iter()
            .map(|p| PixelSample {
                position: p.position,
                weight: p.weight,
                level: Some(p.level),
                key: p.key,
                tree: record_ray(scene, cfg, &p.ray, p.key),
            })
            .collect();
    }
    let n = cfg.sampler.n_samples.max(1);
    (0..n)
        .map(|i| {
            let (position, key, ray) = fixed_sample(scene, cfg, x, y, i);
            PixelSample {
                position,
                weight: 1.0 / n as f32,
                level: None,
                key,
                tree: record_ray(scene, cfg, &ray, key),
            }
        })
        .collect()
}

/// Film position, random-stream key and camera ray of sample `i` of pixel (`x`, `y`) under the
/// fixed-count sampler, as `render` traces it.
fn fixed_sample(
    scene: &Scene,
    cfg: &RenderConfig,
    x: u32,
    y: u32,
    i: u32,
) -> ((f32, f32), u64, Ray) {
    let (fx, fy) = sample_position(cfg, x, y, i);
    let ray = camera_ray(&scene.camera, cfg, fx, fy);
    ((fx, fy), sample_key(cfg.seed, x, y, i), ray)
}

/// Per-pixel summaries of the trees of a whole image (first sample only), for heat maps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TreeSummary {
    /// Deepest recursion reached.
    pub depth: u32,
    /// Rays traced, shadow rays included.
    pub rays: u32,
    /// Branches pruned by `min_weight`.
    pub pruned: u32,
}

/// The [`TreeSummary`] of every pixel's first sample of the fixed-count sampler (also when
/// `cfg.adaptive` is set), row-major, traced in parallel.
pub fn summarize(scene: &Scene, cfg: &RenderConfig) -> Vec<TreeSummary> {
    use rayon::prelude::*;
    (0..cfg.width * cfg.height)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % cfg.width, i / cfg.width);
            let (_, key, ray) = fixed_sample(scene, cfg, x, y, 0);
            TreeSummary::from(&record_ray(scene, cfg, &ray, key))
        })
        .collect()
}

impl From<&RayTree> for TreeSummary {
    fn from(t: &RayTree) -> TreeSummary {
        TreeSummary {
            depth: t.max_depth(),
            rays: t.ray_count() as u32,
            pruned: t.pruned_count() as u32,
        }
    }
}
