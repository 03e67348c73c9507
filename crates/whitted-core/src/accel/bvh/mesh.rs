//! Queries of a tree built over the triangles of one [`Mesh`] ([`Bvh::build_mesh`]): the leaves
//! hold triangle indices, and the triangles' vertices are read from the mesh's positions.
//!
//! This is how a mesh costs little more than its own buffers plus the tree: there is no
//! per-triangle primitive and no copy of the vertices. Per triangle the tree holds its face
//! number (`prim_indices`, read only for a hit) and its vertices' byte offsets into the mesh's
//! positions in leaf order (`leaf_tri_offsets`, so that a leaf's triangles are one contiguous
//! run; 16 bytes per triangle in all). The ray's shear for the watertight test
//! ([`TriangleRay`]) is computed once per query, and a leaf's triangles are gathered and tested
//! several at a time on SIMD lanes, bit for bit the scalar test: four on `Vec4` lanes
//! (`Vec4Blocks`), or eight on 256-bit lanes in the AVX2 copy of the queries, whose trees
//! have leaves of up to eight triangles ([`super::mesh_leaf_block`]).
//!
//! Every triangle is tested against the query's own bound, and the closest hit is the least
//! `(t, face)` among those the ray hits (`shape::mesh::closer`), so the answers are bit
//! for bit those of a brute-force loop over the faces in order ([`intersect_mesh_linear`]; same
//! triangle, same `t`, also where two triangles are hit at the same `t`; tested in `tests/bvh.rs`
//! and [`super::packet`]), whatever order the traversal visits the leaves in.

use super::traverse::{BoxTest, Entered, LeafAny, LeafClosest, Vec4Boxes, CULL_MARGIN};
use super::{Bvh, VERTEX_STRIDE};
use crate::math::{Float, Point3};
use crate::ray::Ray;
use crate::shape::mesh::{pad_lane, TriangleRay};
use crate::shape::{Mesh, ShapeHit};

/// The vertex positions of a mesh whose tree's leaves name no vertex past their end, checked
/// once per query ([`LeafVertices::new`]), so that the leaf tests read the vertices without a
/// bounds check each: twelve checks per leaf block had cost 3.1% of the height field's
/// primary-ray instructions and 5.4% of the glass dragon's reflection rays' (callgrind,
/// `bvh_bench` and `rays_by_kind`). The packet queries ([`super::packet`]) read them so too.
#[derive(Clone, Copy)]
pub(super) struct LeafVertices<'a> {
    positions: &'a [Point3],
}

impl<'a> LeafVertices<'a> {
    /// The positions of `mesh`, if they hold every vertex `bvh`'s leaves name (`None` for a
    /// tree built over another mesh's triangles, or without vertex offsets).
    #[inline(always)]
    pub(super) fn new(bvh: &Bvh, mesh: &'a Mesh) -> Option<LeafVertices<'a>> {
        (bvh.vertex_bound <= mesh.positions.len()).then_some(LeafVertices {
            positions: &mesh.positions,
        })
    }

    /// The vertices of the triangle whose vertices lie at the byte offsets `tri` into the
    /// positions.
    ///
    /// # Safety
    ///
    /// `tri` is an entry of the `leaf_tri_offsets` of the tree these positions were checked
    /// against: its offsets are then those of vertices below the tree's `vertex_bound`, at
    /// most `positions.len()`.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(super) unsafe fn triangle(&self, [a, b, c]: [u32; 3]) -> [Point3; 3] {
        // SAFETY: each offset is one of such an entry's, as `vertex` requires. (An array
        // literal, not `map`, whose closure might be left out of line, outside the AVX2 copy.)
        unsafe { [self.vertex(a), self.vertex(b), self.vertex(c)] }
    }

    /// The vertex at byte offset `offset` into the positions.
    ///
    /// # Safety
    ///
    /// `offset` is one of the offsets of an entry of the `leaf_tri_offsets` of the tree these
    /// positions were checked against: then that of a vertex below the tree's `vertex_bound`, at
    /// most `positions.len()`.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(super) unsafe fn vertex(&self, offset: u32) -> Point3 {
        debug_assert!((offset as usize) < self.positions.len() * VERTEX_STRIDE);
        // SAFETY: the offset is that of a vertex in bounds, by this function's contract, and a
        // multiple of the stride, so aligned.
        unsafe { *self.positions.as_ptr().byte_add(offset as usize) }
    }

    /// The triangles with vertex offsets `tris` (one to four), padded to four by
    /// [`pad_lane`]. Built lane by lane in place: filling a zeroed array and then copying the
    /// last triangle into the spare lanes made the compiler zero, write and copy the 192 bytes
    /// through memory for every leaf.
    ///
    /// # Safety
    ///
    /// `tris` holds one to four triples, and each is as for [`LeafVertices::triangle`].
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(super) unsafe fn block(&self, tris: &[[u32; 3]]) -> [[Point3; 3]; 4] {
        let n = tris.len();
        debug_assert!((1..=4).contains(&n));
        // An array literal rather than `std::array::from_fn`, which was left out of line (and so
        // outside the AVX2 copy). Unchecked: `pad_lane(k, n)` is at most `n − 1` for `n ≥ 1`,
        // which the compiler could not see (two bounds checks per block).
        // SAFETY: `pad_lane(k, n) < n`, as `n ≥ 1` by this function's contract, and each triple
        // is one of `tris`, also by its contract.
        let tri = |k: usize| unsafe { self.triangle(*tris.get_unchecked(pad_lane(k, n))) };
        if n == 4 {
            // A full block, the commonest (97% of the height field's). The same expression as
            // below, deliberately: in this arm the compiler knows `n = 4`, so `pad_lane(k, 4)`
            // folds to `k` and the twelve offsets are read at constant distances from the
            // block's start, instead of after the index arithmetic of padding, on the way from
            // the leaf to its vertices (measured in d93c412's message).
            return [tri(0), tri(1), tri(2), tri(3)];
        }
        [tri(0), tri(1), tri(2), tri(3)]
    }
}

impl Bvh {
    /// The closest hit in `(0, t_max)` among the triangles of `mesh`, whose tree this must be
    /// ([`Bvh::build_mesh`] over the mesh's triangles). Leaves are tested four triangles at a
    /// time (`TriangleRay::intersect4_kz`, on SIMD lanes).
    #[inline(always)]
    pub fn intersect_mesh(
        &self,
        mesh: &Mesh,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, ShapeHit)> {
        self.intersect_mesh_with::<Vec4Boxes, Vec4Blocks>(mesh, ray, t_max)
    }

    /// Whether a triangle of `mesh` blocks `ray` in `(0, ray.t_max)`.
    #[inline(always)]
    pub fn occluded_mesh(&self, mesh: &Mesh, ray: &Ray) -> bool {
        self.occluded_mesh_with::<Vec4Boxes, Vec4Blocks>(mesh, ray)
    }

    /// [`Bvh::intersect_mesh`] with the box test `B` and the leaf test `L`.
    #[inline(always)]
    pub(super) fn intersect_mesh_with<B: BoxTest, L: BlockTest>(
        &self,
        mesh: &Mesh,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, ShapeHit)> {
        // The shear is set up only for rays that reach the tree's box. The traversal is
        // compiled once for each axis the shear can make z (see `TriangleRay::intersect4_kz`).
        let entered = self.enter::<B>(ray, t_max * CULL_MARGIN)?;
        let Some(vertices) = LeafVertices::new(self, mesh) else {
            // A tree built for another mesh: no use to this one.
            return intersect_mesh_linear(mesh, ray, t_max);
        };
        let tri_ray = TriangleRay::new(ray);
        match tri_ray.kz() {
            0 => self.closest_kz::<B, L, 0>(&entered, vertices, tri_ray, t_max),
            1 => self.closest_kz::<B, L, 1>(&entered, vertices, tri_ray, t_max),
            _ => self.closest_kz::<B, L, 2>(&entered, vertices, tri_ray, t_max),
        }
    }

    #[inline(always)]
    fn closest_kz<B: BoxTest, L: BlockTest, const KZ: usize>(
        &self,
        entered: &Entered<B>,
        vertices: LeafVertices<'_>,
        tri_ray: TriangleRay,
        t_max: Float,
    ) -> Option<(Float, ShapeHit)> {
        let mut leaf = MeshClosest::<L, KZ> {
            blocks: std::marker::PhantomData,
            bvh: self,
            vertices,
            tri_ray,
            t_max0: t_max,
            best_face: u32::MAX,
            closest: None,
        };
        self.traverse_closest::<B>(entered, t_max, &mut leaf);
        leaf.closest
    }

    /// [`Bvh::occluded_mesh`] with the box test `B` and the leaf test `L`.
    #[inline(always)]
    pub(super) fn occluded_mesh_with<B: BoxTest, L: BlockTest>(
        &self,
        mesh: &Mesh,
        ray: &Ray,
    ) -> bool {
        let Some(entered) = self.enter::<B>(ray, ray.t_max) else {
            return false;
        };
        let Some(vertices) = LeafVertices::new(self, mesh) else {
            return occluded_mesh_linear(mesh, ray);
        };
        let tri_ray = TriangleRay::new(ray);
        match tri_ray.kz() {
            0 => self.any_kz::<B, L, 0>(&entered, vertices, tri_ray, ray.t_max),
            1 => self.any_kz::<B, L, 1>(&entered, vertices, tri_ray, ray.t_max),
            _ => self.any_kz::<B, L, 2>(&entered, vertices, tri_ray, ray.t_max),
        }
    }

    #[inline(always)]
    fn any_kz<B: BoxTest, L: BlockTest, const KZ: usize>(
        &self,
        entered: &Entered<B>,
        vertices: LeafVertices<'_>,
        tri_ray: TriangleRay,
        t_max: Float,
    ) -> bool {
        let leaf = MeshAny::<L, KZ> {
            blocks: std::marker::PhantomData,
            bvh: self,
            vertices,
            tri_ray,
            t_max,
        };
        self.traverse_any::<B>(entered, t_max, leaf)
    }
}

/// The leaf test of [`Bvh::intersect_mesh`]: the leaf's triangles a block at a time, for a ray
/// whose shear makes axis `KZ` its z.
struct MeshClosest<'a, L, const KZ: usize> {
    blocks: std::marker::PhantomData<L>,
    bvh: &'a Bvh,
    /// The mesh's positions, checked against `bvh`.
    vertices: LeafVertices<'a>,
    tri_ray: TriangleRay,
    /// The query's bound, which every triangle is tested against (see `shape::mesh::closer`); the
    /// traversal's `t_max` falls to the closest hit so far.
    t_max0: Float,
    /// The face of the closest hit so far (`u32::MAX` before one), for ties.
    best_face: u32,
    closest: Option<(Float, ShapeHit)>,
}

impl<L: BlockTest, const KZ: usize> LeafClosest for MeshClosest<'_, L, KZ> {
    // Forced inline, also into `simd`'s AVX2 copy, which then compiles it with AVX2.
    #[inline(always)]
    fn test(&mut self, range: std::ops::Range<usize>, t_max: &mut Float) {
        let start = range.start;
        for (chunk, tris) in self.bvh.leaf_tri_offsets[range]
            .chunks(L::WIDTH)
            .enumerate()
        {
            let face = |k: usize| self.bvh.prim_indices[start + L::WIDTH * chunk + k];
            let mut best = (*t_max, self.best_face);
            // SAFETY: `tris` are one to `L::WIDTH` (a chunk) entries of
            // `bvh.leaf_tri_offsets`, which `vertices` was checked against.
            #[allow(unsafe_code)]
            let found = unsafe {
                L::closest::<KZ>(
                    self.vertices,
                    &self.tri_ray,
                    tris,
                    self.t_max0,
                    &mut best,
                    face,
                )
            };
            if let Some((t, b1, b2)) = found {
                (*t_max, self.best_face) = best;
                let face = best.1;
                self.closest = Some((t, ShapeHit { uv: [b1, b2], face }));
            }
        }
    }
}

/// The leaf test of [`Bvh::occluded_mesh`].
struct MeshAny<'a, L, const KZ: usize> {
    blocks: std::marker::PhantomData<L>,
    bvh: &'a Bvh,
    /// The mesh's positions, checked against `bvh`.
    vertices: LeafVertices<'a>,
    tri_ray: TriangleRay,
    t_max: Float,
}

impl<L: BlockTest, const KZ: usize> LeafAny for MeshAny<'_, L, KZ> {
    #[inline(always)]
    fn test(&mut self, range: std::ops::Range<usize>) -> bool {
        // A plain loop: `Iterator::any` was left out of line, outside the AVX2 copy.
        for tris in self.bvh.leaf_tri_offsets[range].chunks(L::WIDTH) {
            // SAFETY: `tris` are one to `L::WIDTH` (a chunk) entries of
            // `bvh.leaf_tri_offsets`, which `vertices` was checked against.
            #[allow(unsafe_code)]
            if unsafe { L::any::<KZ>(self.vertices, &self.tri_ray, tris, self.t_max) } {
                return true;
            }
        }
        false
    }
}

/// How a mesh leaf's triangles are tested, a block of up to [`BlockTest::WIDTH`] at a time:
/// four on `Vec4` lanes ([`Vec4Blocks`]) or, in the AVX2 copy of the queries, eight on 256-bit
/// lanes. Every block test gives the scalar test's answers bit for bit.
#[allow(unsafe_code)] // Its methods read vertices unchecked, as `LeafVertices::triangle`.
pub(super) trait BlockTest {
    /// Triangles per test.
    const WIDTH: usize;

    /// The closest hit among the triangles with vertex offsets `tris` (one to `WIDTH`), each
    /// tested against the query's bound `t_max0`, that is closer than `best = (t, face)` by the
    /// mesh queries' rule; lowers `best` and returns the hit's `(t, b1, b2)` if there is one.
    /// `face(k)` is triangle `k`'s face number.
    ///
    /// # Safety
    ///
    /// Each triple of `tris` is as for [`LeafVertices::triangle`].
    unsafe fn closest<const KZ: usize>(
        vertices: LeafVertices<'_>,
        tri_ray: &TriangleRay,
        tris: &[[u32; 3]],
        t_max0: Float,
        best: &mut (Float, u32),
        face: impl Fn(usize) -> u32,
    ) -> Option<(Float, Float, Float)>;

    /// Whether a triangle of `tris` blocks the ray within `t_max`.
    ///
    /// # Safety
    ///
    /// As for [`BlockTest::closest`].
    unsafe fn any<const KZ: usize>(
        vertices: LeafVertices<'_>,
        tri_ray: &TriangleRay,
        tris: &[[u32; 3]],
        t_max: Float,
    ) -> bool;
}

/// Blocks of four triangles on `Vec4` lanes (`TriangleRay::intersect4_kz`).
pub(super) struct Vec4Blocks;

impl BlockTest for Vec4Blocks {
    const WIDTH: usize = 4;

    #[inline(always)]
    #[allow(unsafe_code)]
    unsafe fn closest<const KZ: usize>(
        vertices: LeafVertices<'_>,
        tri_ray: &TriangleRay,
        tris: &[[u32; 3]],
        t_max0: Float,
        best: &mut (Float, u32),
        face: impl Fn(usize) -> u32,
    ) -> Option<(Float, Float, Float)> {
        // SAFETY: by this function's contract.
        let block = unsafe { vertices.block(tris) };
        let lanes = tri_ray.intersect4_kz::<KZ>(t_max0, &block);
        if !lanes.any() {
            return None;
        }
        let lanes = lanes.within(best.0);
        if !lanes.any() {
            return None;
        }
        // SAFETY: as above.
        let tri = |k: usize| unsafe { vertices.triangle(tris[k]) };
        lanes
            .closest(tris.len(), t_max0, best, tri_ray, tri, face)
            .map(|(_, t, b1, b2)| (t, b1, b2))
    }

    #[inline(always)]
    #[allow(unsafe_code)]
    unsafe fn any<const KZ: usize>(
        vertices: LeafVertices<'_>,
        tri_ray: &TriangleRay,
        tris: &[[u32; 3]],
        t_max: Float,
    ) -> bool {
        // SAFETY: by this function's contract.
        let block = unsafe { vertices.block(tris) };
        let lanes = tri_ray.intersect4_kz::<KZ>(t_max, &block);
        // SAFETY: as above.
        let tri = |k: usize| unsafe { vertices.triangle(tris[k]) };
        lanes.any() && lanes.any_hit(tris.len(), t_max, tri_ray, tri)
    }
}

/// The closest hit among all triangles of `mesh`, in order: the search of meshes too small for a
/// tree, and the reference the tree's answers equal. Out of line, like [`occluded_mesh_linear`]:
/// inlined into `Geometry::intersect_mesh`, its loop made that function save six registers on
/// every query, also those that take the tree.
#[inline(never)]
pub fn intersect_mesh_linear(
    mesh: &Mesh,
    ray: &Ray,
    mut t_max: Float,
) -> Option<(Float, ShapeHit)> {
    let tri_ray = TriangleRay::new(ray);
    let t_max0 = t_max;
    let mut closest = None;
    for (face, tri) in mesh.indices.iter().enumerate() {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
        // Each triangle against the query's bound, and faces in order, so that of equally close
        // hits the lowest face is kept: [`closer`]'s rule.
        if let Some((t, b1, b2)) = tri_ray.intersect(t_max0, p0, p1, p2) {
            if t < t_max {
                t_max = t;
                let face = face as u32;
                closest = Some((t, ShapeHit { uv: [b1, b2], face }));
            }
        }
    }
    closest
}

/// Whether any triangle of `mesh` blocks `ray`, in order.
#[inline(never)]
pub fn occluded_mesh_linear(mesh: &Mesh, ray: &Ray) -> bool {
    let tri_ray = TriangleRay::new(ray);
    mesh.indices.iter().any(|tri| {
        let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
        tri_ray.intersect(ray.t_max, p0, p1, p2).is_some()
    })
}
