//! The render-ready scene: arenas of meshes, groups, instances and materials, plus lights, camera
//! and background, with the ray queries the integrator needs.
//!
//! Everything is referred to by typed indices into `Vec`s, so a `Scene` is `Send + Sync`, cheap to
//! share between threads, and has no pointers to chase in the hot loop. Geometry is two-level:
//! the top-level group holds shapes and instances; each instance places a group that holds only
//! shapes (nested transforms are composed when a scene is built), which is exactly the shape a
//! two-level BVH wants.
//!
//! *Invariant:* a `Scene` that [`Scene::new`] accepted never panics while rendering: every index
//! is in range, every mesh validated, every number finite.

use crate::accel::bvh::mesh::{intersect_mesh_linear, occluded_mesh_linear};
use crate::accel::bvh::packet::{self, PACKET};
use crate::accel::{linear_intersect, Aabb, Accel};
use crate::camera::Camera;
use crate::color::Rgb;
use crate::environment::Environment;
use crate::interaction::{Hit, SurfaceInteraction};
use crate::light::Light;
use crate::material::Material;
use crate::math::{Float, Vec3};
use crate::ray::Ray;
use crate::shape::{Instance, Mesh, Shape, ShapeHit};
use crate::texture::{MipMap, Texture};

/// Index of a material in [`Scene::materials`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct MaterialId(pub u32);
/// Index of a mesh in [`Geometry::meshes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshId(pub u32);
/// Index of a group in [`Geometry::groups`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct GroupId(pub u32);

/// A shape with its material.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// The geometry.
    pub shape: Shape,
    /// The material (ignored for instances, whose primitives carry their own).
    pub material: MaterialId,
}

/// Primitives with the acceleration structure over them.
#[derive(Clone, Debug, Default)]
pub struct Group {
    /// The primitives.
    pub prims: Vec<Primitive>,
    /// How they are searched.
    pub accel: Accel,
}

/// All shapes of a scene.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// Shared triangle meshes.
    pub meshes: Vec<Mesh>,
    /// Instanced groups (never containing instances).
    pub groups: Vec<Group>,
    /// The top-level group: shapes and instances.
    pub root: Group,
    /// Each mesh's own search structure, by [`MeshId`], shared by every primitive and instance
    /// that uses the mesh; built by [`Geometry::build_accel`] for the meshes that
    /// [`Shape::Mesh`] primitives use (the others, and all before a build, are searched
    /// linearly, which gives the same answers).
    mesh_accels: Vec<Accel>,
    /// The box of each mesh's triangles, by [`MeshId`], filled with `mesh_accels`.
    mesh_boxes: Vec<Aabb>,
}

/// For a packet meeting instance `inst`: which of the rays of `open` (bit `k` for `rays[k]`) may
/// reach its box within `bound(k)`, as [`Instance::may_hit`] decides for a single ray, and the
/// rays in the instance's space (those beyond `rays.len()` unused). Out of line, like
/// [`Geometry::instance_hit`]: scenes without instances need not carry its code in their loop.
#[inline(never)]
fn instance_rays(
    inst: &Instance,
    rays: &[Ray],
    open: u32,
    bound: impl Fn(usize) -> Float,
) -> (u32, [Ray; PACKET]) {
    let mut lanes = 0;
    for (k, ray) in rays.iter().enumerate() {
        let may_hit = open & (1 << k) != 0 && inst.may_hit(ray, bound(k));
        lanes |= (may_hit as u32) << k;
    }
    let local = std::array::from_fn(|k| inst.ray_to_object(&rays[k.min(rays.len() - 1)]));
    (lanes, local)
}

/// The search of a mesh that has no tree: every triangle in order.
static LINEAR: Accel = Accel::Linear;

impl Geometry {
    /// A mesh by id.
    #[inline]
    pub fn mesh(&self, id: MeshId) -> &Mesh {
        &self.meshes[id.0 as usize]
    }

    /// How mesh `id`'s triangles are searched: its own tree once [`Geometry::build_accel`] has
    /// run, else a linear search.
    #[inline]
    pub fn mesh_accel(&self, id: MeshId) -> &Accel {
        self.mesh_accels.get(id.0 as usize).unwrap_or(&LINEAR)
    }

    /// The box of mesh `id`'s triangles (vertices no triangle uses are left out).
    pub fn mesh_bounds(&self, id: MeshId) -> Aabb {
        if let Some(b) = self.mesh_boxes.get(id.0 as usize) {
            return *b;
        }
        let mesh = self.mesh(id);
        (0..mesh.indices.len()).fold(Aabb::EMPTY, |b, i| b.union(&mesh.triangle_bounds(i)))
    }

    /// The closest hit of `ray` in `(0, t_max)` on mesh `id`.
    // Never inlined: `Shape::intersect` calls it, and inlined there the traversal cost scenes
    // without meshes instructions in their hot loop.
    #[inline(never)]
    pub fn intersect_mesh(&self, id: MeshId, ray: &Ray, t_max: Float) -> Option<(Float, ShapeHit)> {
        let mesh = self.mesh(id);
        match self.mesh_accel(id) {
            Accel::Bvh(bvh) => crate::accel::bvh::simd::intersect_mesh(bvh, mesh, ray, t_max),
            Accel::Linear => intersect_mesh_linear(mesh, ray, t_max),
        }
    }

    /// Whether mesh `id` blocks `ray` in `(0, ray.t_max)`.
    #[inline(never)]
    pub fn occluded_mesh(&self, id: MeshId, ray: &Ray) -> bool {
        let mesh = self.mesh(id);
        match self.mesh_accel(id) {
            Accel::Bvh(bvh) => crate::accel::bvh::simd::occluded_mesh(bvh, mesh, ray),
            Accel::Linear => occluded_mesh_linear(mesh, ray),
        }
    }

    /// The material of the surface a hit is on: the primitive's, or its triangle's for a mesh
    /// with per-face materials.
    #[inline]
    pub fn hit_material(&self, hit: &Hit) -> MaterialId {
        self.prim_material(self.hit_primitive(hit).0, hit)
    }

    /// [`Geometry::hit_material`] for the primitive `prim` that `hit` is on, for callers that
    /// have looked it up already.
    #[inline]
    fn prim_material(&self, prim: &Primitive, hit: &Hit) -> MaterialId {
        match &prim.shape {
            Shape::Mesh(m) if m.face_materials => self
                .mesh(m.mesh)
                .face_materials
                .get(hit.face as usize)
                .copied()
                .unwrap_or(prim.material),
            _ => prim.material,
        }
    }

    /// Adds a mesh, returning its id.
    pub fn add_mesh(&mut self, mesh: Mesh) -> MeshId {
        self.meshes.push(mesh);
        MeshId(self.meshes.len() as u32 - 1)
    }

    /// Places group `group` in the world by `world_from_object`: adds an instance primitive to
    /// the root, with world bounds from the group's primitives (refined again by
    /// [`Geometry::build_accel`] once the group has its tree).
    pub fn add_instance(&mut self, group: GroupId, world_from_object: crate::math::Transform) {
        let local = self.groups[group.0 as usize]
            .prims
            .iter()
            .map(|p| p.shape.bounds(self))
            .fold(Aabb::EMPTY, |a, b| a.union(&b));
        let bounds = instance_world_bounds(&local, &world_from_object);
        self.root.prims.push(Primitive {
            shape: Shape::Instance(Box::new(Instance {
                group,
                world_from_object,
                bounds,
            })),
            material: MaterialId(0),
        });
    }

    /// Moves into world space every mesh that only one instance uses, and puts it at the top
    /// level in place of the instance; meshes several instances share stay instanced. A ray then
    /// meets the mesh without first being carried into the instance's space (on the glass dragon,
    /// an instance under a translation, that cost 6% of the traversal's instructions), and the
    /// mesh's tree is built over its world-space triangles, whose boxes are tighter than a
    /// rotated object-space tree's. pbrt-v4 and Mitsuba 3 likewise bake transforms into meshes
    /// and instance only what is shared. Call before [`Geometry::build_accel`] (the trees of the
    /// meshes moved are dropped, so until a build they are searched linearly).
    pub fn flatten_single_instances(&mut self) {
        let mut mesh_uses = vec![0u32; self.meshes.len()];
        let mut group_uses = vec![0u32; self.groups.len()];
        let all_prims = self
            .groups
            .iter()
            .flat_map(|g| &g.prims)
            .chain(&self.root.prims);
        for prim in all_prims {
            match &prim.shape {
                Shape::Mesh(m) => mesh_uses[m.mesh.0 as usize] += 1,
                Shape::Triangle(t) => mesh_uses[t.mesh.0 as usize] += 1,
                Shape::Instance(inst) => group_uses[inst.group.0 as usize] += 1,
                _ => {}
            }
        }
        for prim in &mut self.root.prims {
            let Shape::Instance(inst) = &prim.shape else {
                continue;
            };
            let group = &mut self.groups[inst.group.0 as usize];
            let [inner] = group.prims.as_slice() else {
                continue;
            };
            let Shape::Mesh(m) = inner.shape else {
                continue;
            };
            if group_uses[inst.group.0 as usize] != 1 || mesh_uses[m.mesh.0 as usize] != 1 {
                continue;
            }
            let xf = inst.world_from_object;
            if !xf.is_identity() {
                self.meshes[m.mesh.0 as usize].transform(&xf);
                self.mesh_accels.clear();
                self.mesh_boxes.clear();
            }
            *prim = group.prims.remove(0);
        }
    }

    /// Adds a group, returning its id.
    pub fn add_group(&mut self, group: Group) -> GroupId {
        self.groups.push(group);
        GroupId(self.groups.len() as u32 - 1)
    }

    /// Builds the acceleration structure of every group and of the root, replacing what they
    /// had. Instance bounds are recomputed from their groups first, so the top-level tree can
    /// trust them. Groups are built in parallel, and large trees build in parallel inside.
    pub fn build_accel(&mut self) {
        use rayon::prelude::*;
        // Meshes first: the groups' boxes of mesh primitives come from the meshes' trees.
        let mut used = vec![false; self.meshes.len()];
        for p in std::iter::once(&self.root)
            .chain(&self.groups)
            .flat_map(|g| &g.prims)
        {
            if let Shape::Mesh(m) = &p.shape {
                if let Some(u) = used.get_mut(m.mesh.0 as usize) {
                    *u = true;
                }
            }
        }
        let built: Vec<(Accel, Aabb)> = self
            .meshes
            .par_iter_mut()
            .zip(&used)
            .map(|(mesh, &used)| {
                if !used {
                    return (Accel::Linear, Aabb::EMPTY);
                }
                let bounds: Vec<Aabb> = (0..mesh.indices.len())
                    .map(|i| mesh.triangle_bounds(i))
                    .collect();
                let all = bounds.iter().fold(Aabb::EMPTY, |a, b| a.union(b));
                (Accel::build_mesh(&bounds, mesh), all)
            })
            .collect();
        (self.mesh_accels, self.mesh_boxes) = built.into_iter().unzip();
        let accels: Vec<Accel> = self
            .groups
            .par_iter()
            .map(|g| self.build_group_accel(g))
            .collect();
        for (g, accel) in self.groups.iter_mut().zip(accels) {
            g.accel = accel;
        }
        let group_bounds: Vec<Aabb> = self
            .groups
            .iter()
            .map(|g| match &g.accel {
                Accel::Bvh(bvh) => bvh.bounds(),
                Accel::Linear => self
                    .prim_bounds(g)
                    .iter()
                    .fold(Aabb::EMPTY, |a, b| a.union(b)),
            })
            .collect();
        for p in &mut self.root.prims {
            if let Shape::Instance(inst) = &mut p.shape {
                let local = group_bounds[inst.group.0 as usize];
                inst.bounds = instance_world_bounds(&local, &inst.world_from_object);
            }
        }
        self.root.accel = self.build_group_accel(&self.root);
    }

    /// The structure for one group.
    fn build_group_accel(&self, group: &Group) -> Accel {
        Accel::build(&self.prim_bounds(group))
    }

    /// Bounds of the primitives of `group`, in its own space.
    fn prim_bounds(&self, group: &Group) -> Vec<Aabb> {
        group.prims.iter().map(|p| p.shape.bounds(self)).collect()
    }

    /// Numbers of all trees: the root's, each group's and each mesh's (once, however often it
    /// is instanced).
    pub fn bvh_stats(&self) -> crate::accel::BvhStats {
        let mut s = crate::accel::BvhStats::default();
        let groups = std::iter::once(&self.root)
            .chain(&self.groups)
            .map(|g| &g.accel);
        for accel in groups.chain(&self.mesh_accels) {
            if let Some(gs) = accel.bvh_stats() {
                s.accumulate(&gs);
            }
        }
        s
    }

    fn intersect_group(&self, group: &Group, ray: &Ray) -> Option<(Float, (u32, ShapeHit))> {
        let n = group.prims.len();
        // Each branch gets its own closure so that each is inlined (see `linear_intersect`).
        match &group.accel {
            Accel::Linear => linear_intersect(n, ray, |i, ray, t_max| {
                self.group_prim_hit(group, i, ray, t_max)
            }),
            accel => accel.intersect(n, ray, |i, ray, t_max| {
                self.group_prim_hit(group, i, ray, t_max)
            }),
        }
    }

    #[inline(always)]
    fn group_prim_hit(
        &self,
        group: &Group,
        prim_idx: u32,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, (u32, ShapeHit))> {
        let prim = &group.prims[prim_idx as usize];
        prim.shape
            .intersect(self, ray, t_max)
            .map(|(t, h)| (t, (prim_idx, h)))
    }

    /// The closest hit along `ray` in `(0, ray.t_max)`.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let root = &self.root;
        match &root.accel {
            Accel::Linear => {
                // `linear_intersect` written out over the primitives themselves, keeping the
                // `Hit` alone (it holds its `t`): no bounds check per primitive and one copy
                // of the hit fewer. (`linear_intersect` over a slice of primitives, returning
                // `(t, hit)` pairs, was tried for both levels: whitted_1980's camera rays took
                // 6.4% more instructions under callgrind, the height field's primary rays 1.7%.)
                let mut t_max = ray.t_max;
                let mut closest = None;
                for (prim_idx, prim) in root.prims.iter().enumerate() {
                    if let Some(hit) = self.prim_hit(prim_idx as u32, prim, ray, t_max) {
                        t_max = hit.t;
                        closest = Some(hit);
                    }
                }
                closest
            }
            accel => self.intersect_root_accel(accel, ray),
        }
    }

    /// [`Geometry::intersect`] for a top level searched by its own tree. Out of line: inlined,
    /// the tree's traversal made `Geometry::intersect` set up its frame (six saved registers
    /// and 824 bytes of stack) for every query, also those of a top level searched in order.
    /// Under callgrind, one thread: the height field's primary rays 2.2% fewer instructions,
    /// whitted_1980's camera rays 7.3% and its reflection rays 6.2% fewer, and the camera rays
    /// of `procedural`, whose top level has a tree, fewer too. (The same split of
    /// [`Geometry::occluded`] let the bench's loop, into which that function is inlined,
    /// hoist the ray setup of the spheres' and planes' tests in front of the loop over the
    /// primitives, paid by every ray of a scene that has none: the height field's shadow rays
    /// took 4.4% more instructions, the glass dragon's 3.9% more.)
    #[inline(never)]
    fn intersect_root_accel(&self, accel: &Accel, ray: &Ray) -> Option<Hit> {
        accel
            .intersect(self.root.prims.len(), ray, |i, ray, t_max| {
                self.root_prim_hit(i, ray, t_max)
            })
            .map(|(_, hit)| hit)
    }

    /// The closest hits of up to [`PACKET`] rays at once (answer `k` for `rays[k]`, `None`
    /// beyond them): for each ray exactly [`Geometry::intersect`]'s answer. The meshes of a
    /// group searched in order (a top level or an instanced group of a few primitives, the usual
    /// case of a scene that is a large mesh or two on a floor) are searched by packet (see
    /// [`crate::accel::bvh::packet`]), inside instances with the rays in the instance's space;
    /// the other primitives, and the primitives of a group searched by its own tree, take each
    /// ray on its own.
    pub fn intersect_packet(&self, rays: &[Ray]) -> [Option<Hit>; PACKET] {
        assert!(rays.len() <= PACKET, "at most {PACKET} rays in a packet");
        let mut out = [None; PACKET];
        let root = &self.root;
        if rays.is_empty() {
            return out;
        }
        if !matches!(root.accel, Accel::Linear) {
            for (k, ray) in rays.iter().enumerate() {
                out[k] = self.intersect(ray);
            }
            return out;
        }
        let all = (1u32 << rays.len()) - 1;
        let mut t_max = [0.0; PACKET];
        for (k, ray) in rays.iter().enumerate() {
            t_max[k] = ray.t_max;
        }
        // The primitives in order, each ray's bound falling to its closest hit so far, as in
        // `linear_intersect`.
        for (prim_idx, prim) in root.prims.iter().enumerate() {
            let prim_idx = prim_idx as u32;
            let hit = |t: Float, inner: u32, instance_idx: u32, h: ShapeHit| Hit {
                t,
                prim_idx: inner,
                instance_idx,
                uv: h.uv,
                face: h.face,
            };
            match &prim.shape {
                Shape::Instance(inst)
                    if matches!(self.groups[inst.group.0 as usize].accel, Accel::Linear) =>
                {
                    let (lanes, local) = instance_rays(inst, rays, all, |k| t_max[k]);
                    if lanes == 0 {
                        continue;
                    }
                    // The group is searched in order, as `intersect_group` does.
                    let group = &self.groups[inst.group.0 as usize];
                    let local = &local[..rays.len()];
                    self.prims_packet(&group.prims, local, lanes, &mut t_max, |k, t, i, h| {
                        out[k] = Some(hit(t, i, prim_idx, h))
                    });
                }
                Shape::Instance(_) => {
                    for (k, ray) in rays.iter().enumerate() {
                        if let Some((t, h)) = self.root_prim_hit(prim_idx, ray, t_max[k]) {
                            t_max[k] = t;
                            out[k] = Some(h);
                        }
                    }
                }
                _ => {
                    let one = std::slice::from_ref(prim);
                    self.prims_packet(one, rays, all, &mut t_max, |k, t, _, h| {
                        out[k] = Some(hit(t, prim_idx, Hit::NO_INSTANCE, h))
                    });
                }
            }
        }
        out
    }

    /// The closest hits among `prims`, in order, of the rays of `lanes` (bit `k` for `rays[k]`),
    /// ray `k` within `t_max[k]`, which falls to each hit found; `record(k, t, i, hit)` is told
    /// of each hit on `prims[i]` that is the closest so far. Meshes with a tree are searched by
    /// packet, other shapes ray by ray.
    #[inline(always)]
    fn prims_packet(
        &self,
        prims: &[Primitive],
        rays: &[Ray],
        lanes: u32,
        t_max: &mut [Float; PACKET],
        mut record: impl FnMut(usize, Float, u32, ShapeHit),
    ) {
        let in_lanes = |k: usize| lanes & (1 << k) != 0;
        for (i, prim) in prims.iter().enumerate() {
            let i = i as u32;
            if let Shape::Mesh(m) = &prim.shape {
                if let Accel::Bvh(bvh) = self.mesh_accel(m.mesh) {
                    let mesh = self.mesh(m.mesh);
                    let found = packet::intersect_mesh8(bvh, mesh, rays, &t_max[..rays.len()]);
                    for (k, found) in found.into_iter().enumerate() {
                        if let (true, Some((t, h))) = (in_lanes(k), found) {
                            t_max[k] = t;
                            record(k, t, i, h);
                        }
                    }
                    continue;
                }
            }
            for (k, ray) in rays.iter().enumerate().filter(|&(k, _)| in_lanes(k)) {
                if let Some((t, h)) = prim.shape.intersect(self, ray, t_max[k]) {
                    t_max[k] = t;
                    record(k, t, i, h);
                }
            }
        }
    }

    /// Which of up to [`PACKET`] rays anything blocks in `(0, ray.t_max)`, bit `k` for
    /// `rays[k]`: for each ray exactly [`Geometry::occluded`]'s answer, with meshes searched by
    /// packet as in [`Geometry::intersect_packet`].
    pub fn occluded_packet(&self, rays: &[Ray]) -> u32 {
        assert!(rays.len() <= PACKET, "at most {PACKET} rays in a packet");
        let root = &self.root;
        if rays.is_empty() {
            return 0;
        }
        if !matches!(root.accel, Accel::Linear) {
            return (rays.iter().enumerate())
                .fold(0, |m, (k, r)| m | (self.occluded(r) as u32) << k);
        }
        let all = (1u32 << rays.len()) - 1;
        let mut blocked = 0;
        for prim in &root.prims {
            if blocked == all {
                break;
            }
            match &prim.shape {
                Shape::Instance(inst)
                    if matches!(self.groups[inst.group.0 as usize].accel, Accel::Linear) =>
                {
                    let (lanes, local) =
                        instance_rays(inst, rays, all & !blocked, |k| rays[k].t_max);
                    if lanes != 0 {
                        let group = &self.groups[inst.group.0 as usize];
                        let local = &local[..rays.len()];
                        blocked |= self.prims_occluded_packet(&group.prims, local, lanes);
                    }
                }
                Shape::Instance(_) => {
                    for (k, ray) in rays.iter().enumerate() {
                        if blocked & (1 << k) == 0 && self.prim_blocks(prim, ray) {
                            blocked |= 1 << k;
                        }
                    }
                }
                _ => {
                    let one = std::slice::from_ref(prim);
                    blocked |= self.prims_occluded_packet(one, rays, all & !blocked);
                }
            }
        }
        blocked
    }

    /// Which of the rays of `lanes` (bit `k` for `rays[k]`) one of `prims` blocks; meshes with
    /// a tree are searched by packet, other shapes ray by ray.
    fn prims_occluded_packet(&self, prims: &[Primitive], rays: &[Ray], lanes: u32) -> u32 {
        let mut blocked = 0;
        for prim in prims {
            if blocked == lanes {
                break;
            }
            if let Shape::Mesh(m) = &prim.shape {
                if let Accel::Bvh(bvh) = self.mesh_accel(m.mesh) {
                    blocked |= packet::occluded_mesh8(bvh, self.mesh(m.mesh), rays) & lanes;
                    continue;
                }
            }
            for (k, ray) in rays.iter().enumerate() {
                let open = lanes & !blocked & (1 << k) != 0;
                if open && prim.shape.occludes(self, ray) {
                    blocked |= 1 << k;
                }
            }
        }
        blocked
    }

    /// Intersects top-level primitive `prim_idx` (descending into it if it is an instance).
    #[inline(always)]
    fn root_prim_hit(&self, prim_idx: u32, ray: &Ray, t_max: Float) -> Option<(Float, Hit)> {
        self.prim_hit(prim_idx, &self.root.prims[prim_idx as usize], ray, t_max)
            .map(|hit| (hit.t, hit))
    }

    /// Intersects `prim`, top-level primitive `prim_idx`. The hit alone, which holds its `t`:
    /// returned with it as a pair, the hit was built and then copied into the caller's. A mesh
    /// goes straight to its query rather than through [`Shape::intersect`], whose frame (set up
    /// for the shapes it inlines) cost every mesh query 1.5% of the height field's primary-ray
    /// instructions under callgrind (0.4% of the glass dragon's reflection rays); the extra
    /// branch costs scenes of spheres and planes 0.8% (whitted_1980's camera rays) to 1.2%
    /// (its reflection rays).
    #[inline(always)]
    fn prim_hit(&self, prim_idx: u32, prim: &Primitive, ray: &Ray, t_max: Float) -> Option<Hit> {
        let hit = match &prim.shape {
            Shape::Instance(inst) => return self.instance_hit(prim_idx, inst, ray, t_max),
            Shape::Mesh(m) => self.intersect_mesh(m.mesh, ray, t_max),
            shape => shape.intersect(self, ray, t_max),
        };
        hit.map(|(t, h)| Hit {
            t,
            prim_idx,
            instance_idx: Hit::NO_INSTANCE,
            uv: h.uv,
            face: h.face,
        })
    }

    /// The closest hit in `(0, t_max)` inside instance `inst`, top-level primitive `prim_idx`.
    // Out of line: inlined into `Geometry::intersect`, the loop-invariant parts of its box test
    // and ray transform (three divisions, six splats) were hoisted in front of the loop over
    // the top-level primitives and so paid by every ray of scenes that have no instance at all.
    #[inline(never)]
    fn instance_hit(&self, prim_idx: u32, inst: &Instance, ray: &Ray, t_max: Float) -> Option<Hit> {
        if !inst.may_hit(ray, t_max) {
            return None;
        }
        let mut local = inst.ray_to_object(ray);
        local.t_max = t_max;
        let group = &self.groups[inst.group.0 as usize];
        self.intersect_group(group, &local)
            .map(|(t, (inner, h))| Hit {
                t,
                prim_idx: inner,
                instance_idx: prim_idx,
                uv: h.uv,
                face: h.face,
            })
    }

    /// Whether anything blocks `ray` in `(0, ray.t_max)`.
    // Always inlined into every copy of `li` (with and without the ray-tree hooks and the
    // differentials).
    #[inline(always)]
    pub fn occluded(&self, ray: &Ray) -> bool {
        let root = &self.root;
        match &root.accel {
            // Over the primitives themselves, without a bounds check per primitive.
            Accel::Linear => root.prims.iter().any(|prim| self.prim_blocks(prim, ray)),
            accel => accel.occluded(root.prims.len(), ray, |i, ray| {
                self.prim_blocks(&root.prims[i as usize], ray)
            }),
        }
    }

    /// Whether top-level primitive `prim` blocks `ray`.
    #[inline(always)]
    fn prim_blocks(&self, prim: &Primitive, ray: &Ray) -> bool {
        match &prim.shape {
            Shape::Instance(inst) => self.instance_blocks(inst, ray),
            shape => shape.occludes(self, ray),
        }
    }

    /// Whether instance `inst` blocks `ray`. Out of line for the reason given at
    /// [`Geometry::instance_hit`].
    #[inline(never)]
    fn instance_blocks(&self, inst: &Instance, ray: &Ray) -> bool {
        if !inst.may_hit(ray, ray.t_max) {
            return false;
        }
        let local = inst.ray_to_object(ray);
        let group = &self.groups[inst.group.0 as usize];
        group.accel.occluded(group.prims.len(), &local, |i, local| {
            group.prims[i as usize].shape.occludes(self, local)
        })
    }

    /// The primitive a hit refers to (inside its instance's group if any), and the instance.
    #[inline]
    pub fn hit_primitive(&self, hit: &Hit) -> (&Primitive, Option<&Instance>) {
        if hit.instance_idx == Hit::NO_INSTANCE {
            return (&self.root.prims[hit.prim_idx as usize], None);
        }
        match &self.root.prims[hit.instance_idx as usize].shape {
            Shape::Instance(inst) => (
                &self.groups[inst.group.0 as usize].prims[hit.prim_idx as usize],
                Some(inst),
            ),
            // Hits record an instance index only for instance primitives.
            _ => (&self.root.prims[hit.prim_idx as usize], None),
        }
    }

    /// Expands the closest hit of `ray` into a full surface interaction in world space.
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        self.interaction_with(ray, hit, |_| true)
    }

    /// [`Geometry::interaction`], computing texture coordinates only where `want_uv(material)`.
    #[inline(always)]
    pub fn interaction_with(
        &self,
        ray: &Ray,
        hit: &Hit,
        want_uv: impl Fn(MaterialId) -> bool,
    ) -> SurfaceInteraction {
        let (prim, instance) = self.hit_primitive(hit);
        let material = self.prim_material(prim, hit);
        let want_uv = want_uv(material);
        let shape_hit = ShapeHit {
            uv: hit.uv,
            face: hit.face,
        };
        let (p, p_error, ng, ns, uv, uv_density) = match instance {
            None => {
                let g = prim.shape.geometry(self, ray, hit.t, shape_hit, want_uv);
                (g.p, g.p_error, g.ng, g.ns, g.uv, g.uv_density)
            }
            Some(inst) => {
                let local_ray = inst.ray_to_object(ray);
                let g = prim
                    .shape
                    .geometry(self, &local_ray, hit.t, shape_hit, want_uv);
                let xf = &inst.world_from_object;
                let (p, p_error) = xf.point_with_error(g.p, g.p_error);
                let ng = xf.normal(g.ng).normalize_or_zero();
                let ns = xf.normal(g.ns).normalize_or_zero();
                // Lengths scale by about the cube root of the volume change.
                let stretch = xf.matrix().determinant().abs().cbrt();
                let ns = if ns == Vec3::ZERO { ng } else { ns };
                (p, p_error, ng, ns, g.uv, g.uv_density * stretch)
            }
        };
        let dir_len = ray.dir.length();
        let wo = -ray.dir / dir_len;
        SurfaceInteraction {
            p,
            p_error,
            ng,
            ns,
            uv,
            uv_density,
            wo,
            front_face: ng.dot(ray.dir) < 0.0,
            material,
            distance: hit.t * dir_len,
        }
    }

    /// Bounds of everything finite (planes are left out, being unbounded).
    pub fn finite_bounds(&self) -> Aabb {
        self.root
            .prims
            .iter()
            .map(|p| p.shape.bounds(self))
            .filter(|b| b.is_finite())
            .fold(Aabb::EMPTY, |a, b| a.union(&b))
    }
}

/// World bounds of a box placed by `world_from_object`: the box of its transformed corners, grown
/// by a relative margin that covers the rounding of transforming rays the other way, so that the
/// top-level tree never culls a hit the instance's own tree would find. Empty stays empty.
pub fn instance_world_bounds(local: &Aabb, world_from_object: &crate::math::Transform) -> Aabb {
    if local.is_empty() || !local.is_finite() {
        return *local;
    }
    let b = local.corners().iter().fold(Aabb::EMPTY, |b, &c| {
        b.with_point(world_from_object.point(c))
    });
    let margin = crate::math::gamma(16) * b.min.abs().max(b.max.abs()).max_element();
    Aabb {
        min: b.min - Vec3::splat(margin),
        max: b.max + Vec3::splat(margin),
    }
}

/// Why a scene cannot be rendered.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneError {
    /// A primitive refers to a material that does not exist.
    MissingMaterial(u32),
    /// An instance refers to a group that does not exist or that contains instances.
    BadInstance(u32),
    /// A triangle refers to a mesh or triangle that does not exist.
    BadTriangle(u32),
    /// A mesh failed validation.
    Mesh(u32, crate::shape::MeshError),
    /// A number is NaN, infinite or out of range; the text says which.
    Invalid(String),
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SceneError::MissingMaterial(m) => write!(f, "material {m} does not exist"),
            SceneError::BadInstance(g) => write!(
                f,
                "instance of group {g}, which does not exist or contains instances"
            ),
            SceneError::BadTriangle(m) => write!(
                f,
                "triangle of mesh {m}, which does not exist or is too short"
            ),
            SceneError::Mesh(m, e) => write!(f, "mesh {m}: {e}"),
            SceneError::Invalid(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for SceneError {}

/// A scene ready to render.
#[derive(Clone, Debug)]
pub struct Scene {
    /// All shapes.
    pub geometry: Geometry,
    /// Materials, indexed by [`MaterialId`].
    pub materials: Vec<Material>,
    /// Pictures of image textures, indexed by [`crate::texture::ImageId`].
    pub images: Vec<MipMap>,
    /// Light sources.
    pub lights: Vec<Light>,
    /// Global ambient light colour.
    pub ambient: Rgb,
    /// Colour of rays that hit nothing (without an environment map).
    pub background: Rgb,
    /// The lat-long picture that rays leaving the scene see, if any ([`Scene::set_environment`]).
    pub environment: Option<Environment>,
    /// The camera.
    pub camera: Camera,
}

impl Scene {
    /// Validates and assembles a scene without pictures. After this, rendering cannot fail.
    pub fn new(
        geometry: Geometry,
        materials: Vec<Material>,
        lights: Vec<Light>,
        ambient: Rgb,
        background: Rgb,
        camera: Camera,
    ) -> Result<Scene, SceneError> {
        Scene::with_images(
            geometry,
            materials,
            Vec::new(),
            lights,
            ambient,
            background,
            camera,
        )
    }

    /// [`Scene::new`] with the pictures that image textures refer to by [`crate::texture::ImageId`].
    pub fn with_images(
        geometry: Geometry,
        materials: Vec<Material>,
        images: Vec<MipMap>,
        lights: Vec<Light>,
        ambient: Rgb,
        background: Rgb,
        camera: Camera,
    ) -> Result<Scene, SceneError> {
        for (i, mesh) in geometry.meshes.iter().enumerate() {
            mesh.validate().map_err(|e| SceneError::Mesh(i as u32, e))?;
        }
        let n_materials = materials.len() as u32;
        let check_prim = |p: &Primitive, allow_instances: bool| -> Result<(), SceneError> {
            match &p.shape {
                Shape::Instance(inst) => {
                    let ok = allow_instances
                        && geometry.groups.get(inst.group.0 as usize).is_some_and(|g| {
                            g.prims
                                .iter()
                                .all(|p| !matches!(p.shape, Shape::Instance(_)))
                        });
                    if !ok {
                        return Err(SceneError::BadInstance(inst.group.0));
                    }
                    return Ok(());
                }
                Shape::Triangle(t) => {
                    let ok = geometry
                        .meshes
                        .get(t.mesh.0 as usize)
                        .is_some_and(|m| (t.index as usize) < m.indices.len());
                    if !ok {
                        return Err(SceneError::BadTriangle(t.mesh.0));
                    }
                }
                Shape::Mesh(m) => {
                    let Some(mesh) = geometry.meshes.get(m.mesh.0 as usize) else {
                        return Err(SceneError::BadTriangle(m.mesh.0));
                    };
                    if m.face_materials {
                        if mesh.face_materials.len() != mesh.indices.len() {
                            return Err(SceneError::Invalid(format!(
                                "mesh {} is to use per-face materials but has {} for {} triangles",
                                m.mesh.0,
                                mesh.face_materials.len(),
                                mesh.indices.len()
                            )));
                        }
                        if let Some(bad) = mesh.face_materials.iter().find(|f| f.0 >= n_materials) {
                            return Err(SceneError::MissingMaterial(bad.0));
                        }
                        // The primitive's own material is never used.
                        return Ok(());
                    }
                }
                Shape::Sphere(s) => {
                    if !(s.radius > 0.0 && s.radius.is_finite() && s.center.is_finite()) {
                        return Err(SceneError::Invalid(format!(
                            "sphere radius {} or centre is not usable",
                            s.radius
                        )));
                    }
                }
                Shape::Plane(pl) => {
                    if !(pl.normal.is_finite() && pl.offset.is_finite() && pl.normal.length() > 0.5)
                    {
                        return Err(SceneError::Invalid(
                            "plane normal or offset is not finite".into(),
                        ));
                    }
                }
                Shape::Cuboid(c) => {
                    if !(c.min.is_finite() && c.max.is_finite() && c.min.cmplt(c.max).all()) {
                        return Err(SceneError::Invalid(
                            "box corners must be finite with min < max".into(),
                        ));
                    }
                }
            }
            if p.material.0 >= n_materials {
                return Err(SceneError::MissingMaterial(p.material.0));
            }
            Ok(())
        };
        for p in &geometry.root.prims {
            check_prim(p, true)?;
        }
        for g in &geometry.groups {
            for p in &g.prims {
                check_prim(p, false)?;
            }
        }
        for (i, m) in materials.iter().enumerate() {
            if let Some(mix) = &m.mix {
                // Only earlier materials, so that resolving a mix always terminates.
                if mix.a.0 as usize >= i || mix.b.0 as usize >= i {
                    return Err(SceneError::Invalid(format!(
                        "material {i} blends materials {} and {}; a mix may only use materials defined before it",
                        mix.a.0, mix.b.0
                    )));
                }
            }
            let colours = [
                m.specular,
                m.reflective,
                m.transparent,
                m.absorption,
                m.emission,
                m.ambient.unwrap_or_default(),
            ];
            let usable = colours.iter().all(Rgb::is_finite)
                && m.shininess.is_finite()
                && m.ior > 0.0
                && m.ior.is_finite();
            if !usable {
                return Err(SceneError::Invalid(format!(
                    "material {i} has a NaN, infinite or non-positive value"
                )));
            }
            for t in m.textures().filter_map(|t| match t {
                Texture::Image(t) => Some(t),
                _ => None,
            }) {
                let ok = (t.image.0 as usize) < images.len()
                    && t.tint.is_finite()
                    && t.transform.scale.iter().all(|s| s.is_finite())
                    && t.transform.offset.iter().all(|s| s.is_finite())
                    && t.transform.rotate.is_finite();
                if !ok {
                    return Err(SceneError::Invalid(format!(
                        "material {i}: image texture of picture {} (of {}) or its numbers are not usable",
                        t.image.0,
                        images.len()
                    )));
                }
            }
        }
        for (i, light) in lights.iter().enumerate() {
            if let Light::Area(a) = light {
                a.validate()
                    .map_err(|e| SceneError::Invalid(format!("light {i}: {e}")))?;
            }
        }
        if !ambient.is_finite() || !background.is_finite() {
            return Err(SceneError::Invalid(
                "ambient or background colour is not finite".into(),
            ));
        }
        let mut geometry = geometry;
        geometry.build_accel();
        Ok(Scene {
            geometry,
            materials,
            images,
            lights,
            ambient,
            background,
            environment: None,
            camera,
        })
    }

    /// A material by id.
    #[inline]
    pub fn material(&self, id: MaterialId) -> &Material {
        &self.materials[id.0 as usize]
    }

    /// The surface interaction of a hit, with texture coordinates only where the hit's material
    /// uses them.
    // Always inlined into every copy of `li` (with and without the ray-tree hooks and the
    // differentials).
    #[inline(always)]
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        self.geometry
            .interaction_with(ray, hit, |m| self.material_needs_uv(m))
    }

    /// Whether shading material `id` (or, for a mix, either of its materials) reads texture
    /// coordinates.
    pub fn material_needs_uv(&self, id: MaterialId) -> bool {
        let m = self.material(id);
        m.textures().any(Texture::needs_uv)
            || m.mix
                .as_ref()
                .is_some_and(|mix| self.material_needs_uv(mix.a) || self.material_needs_uv(mix.b))
    }

    /// The colour of texture `tex` at a hit, for a footprint `width` world units wide around it
    /// (image textures turn it into a level of detail through the hit's `uv_density`).
    #[inline]
    pub fn texture(&self, tex: &Texture, si: &SurfaceInteraction, width: f32) -> Rgb {
        let uv_width = if si.uv_density > 0.0 {
            width / si.uv_density
        } else {
            f32::INFINITY
        };
        tex.eval_in(&self.images, si.uv, si.p, uv_width)
    }

    /// Puts the scene inside the environment map `env` (whose picture must be in `images`).
    pub fn set_environment(&mut self, env: Environment) -> Result<(), SceneError> {
        let ok = (env.image.0 as usize) < self.images.len()
            && env.intensity.is_finite()
            && env.rotation.is_finite();
        if !ok {
            return Err(SceneError::Invalid(format!(
                "environment of picture {} (of {}) or its numbers are not usable",
                env.image.0,
                self.images.len()
            )));
        }
        self.environment = Some(env);
        Ok(())
    }

    /// What a ray in direction `dir` that leaves the scene sees: the environment, or the
    /// background colour.
    #[inline]
    pub fn background_along(&self, dir: Vec3) -> Rgb {
        match &self.environment {
            Some(env) => env.radiance(&self.images, dir),
            None => self.background,
        }
    }

    /// Counts for `whitted info`.
    pub fn stats(&self) -> SceneStats {
        let mut s = SceneStats {
            lights: self.lights.len(),
            materials: self.materials.len(),
            ..Default::default()
        };
        let geometry = &self.geometry;
        let mut count = |p: &Primitive| match &p.shape {
            Shape::Triangle(_) => s.triangles += 1,
            Shape::Mesh(m) => s.triangles += geometry.mesh(m.mesh).indices.len(),
            Shape::Instance(_) => s.instances += 1,
            _ => s.analytic_shapes += 1,
        };
        self.geometry.root.prims.iter().for_each(&mut count);
        for p in &self.geometry.root.prims {
            if let Shape::Instance(inst) = &p.shape {
                for q in &self.geometry.groups[inst.group.0 as usize].prims {
                    match &q.shape {
                        Shape::Triangle(_) => s.instanced_triangles += 1,
                        Shape::Mesh(m) => {
                            s.instanced_triangles += geometry.mesh(m.mesh).indices.len()
                        }
                        _ => s.instanced_shapes += 1,
                    }
                }
            }
        }
        s.meshes = self.geometry.meshes.len();
        s.unique_triangles = self.geometry.meshes.iter().map(|m| m.indices.len()).sum();
        s.bounds = self.geometry.finite_bounds();
        s
    }
}

/// What a scene contains.
#[derive(Clone, Debug, Default)]
pub struct SceneStats {
    /// Spheres, planes and boxes at top level.
    pub analytic_shapes: usize,
    /// Triangles at top level.
    pub triangles: usize,
    /// Instances at top level.
    pub instances: usize,
    /// Triangles reached through instances (counted once per instance).
    pub instanced_triangles: usize,
    /// Analytic shapes reached through instances (counted once per instance).
    pub instanced_shapes: usize,
    /// Distinct meshes.
    pub meshes: usize,
    /// Triangles stored in meshes (each once).
    pub unique_triangles: usize,
    /// Lights.
    pub lights: usize,
    /// Materials.
    pub materials: usize,
    /// Bounds of all finite geometry.
    pub bounds: Aabb,
}
