//! Packets of eight rays through a mesh's tree at once, on AVX2: one lane of each 256-bit
//! vector per ray.
//!
//! Neighbouring camera rays, and the shadow rays from their hits towards one light, visit almost
//! the same nodes and leaves. A packet walks the tree once for all eight, so the fetches of
//! nodes and vertices, the loop control and the ordering of children are shared:
//! - at a node, one interval test of its eight child boxes for the whole packet (from the
//!   least and greatest origin and reciprocal direction of its rays on each axis, see
//!   `Frustum`), about one ray's cost, finds the children some ray may hit and orders them by
//!   their least entry;
//! - a leaf child that passes is tested against each ray's own box test, and entered with the
//!   rays that hit it; so is an inner child when the rays' origins differ (shadow rays), where
//!   the interval test is loose; camera rays share their origin and enter inner children with
//!   all the rays that reached the parent;
//! - at a leaf, each triangle is tested against those rays at once, one ray per lane; or, when
//!   few of the packet's rays reached it, each of those rays against all the leaf's triangles at
//!   once, one triangle per lane (the single-ray queries' eight-lane test, the leaf's vertices
//!   gathered once for all of them), whichever costs fewer tests (`per_ray`). A tree built for
//!   AVX2 has leaves of up to eight triangles, and a packet's shadow rays reach most leaves with
//!   a few of their rays: on the benchmark's height field the shadow packets took 52.7M
//!   instructions triangle by triangle and 37.2M this way, and ran 45% faster.
//!
//! This is packet traversal with interval-arithmetic culling (Wald, Boulos and Shirley, "Ray
//! Tracing Deformable Scenes Using Dynamic Bounding Volume Hierarchies", ACM TOG 2007), on
//! 8-wide nodes.
//!
//! *Exactness.* The answers are bit for bit those of the single-ray queries
//! ([`Bvh::intersect_mesh`], [`Bvh::occluded_mesh`]) for every ray of the packet:
//! - each lane runs the watertight test
//!   ([`TriangleRay::intersect`](crate::shape::mesh::TriangleRay::intersect)) with the scalar
//!   test's operations in the same order, no fused multiply-add and an exact division, and hands
//!   a lane whose edge function is exactly zero to the scalar test itself, as the four- and
//!   eight-triangle tests do;
//! - the closest hit is the least `(t, face)` among the triangles the ray hits (the rule of
//!   `shape::mesh::closer`), which does not depend on the order leaves are visited in;
//! - the interval test bounds every ray's box test, and the per-ray box tests are the
//!   single-ray one lane for lane, with the same culling margin behind the closest hit, so no
//!   ray skips a subtree that holds one of its hits.
//!
//! *When a packet is split.* The box tests take each ray's near plane by the packet's common
//! direction signs, the triangle test its coordinate permutation by the packet's common largest
//! direction axis, and the interval test needs finite reciprocal directions. A packet whose rays
//! differ in either, or have a zero direction component, or a CPU without AVX2 and FMA, gets the
//! single-ray query for each ray instead (the same answers).
//!
//! Like [`super::simd`], this module holds `unsafe` for the AVX2 intrinsics; every function that
//! uses them is reached only after the check that the CPU has AVX2 and FMA.
#![allow(unsafe_code)]

use super::Bvh;
use crate::math::Float;
use crate::ray::Ray;
use crate::shape::{Mesh, ShapeHit};

/// Rays in a packet.
pub const PACKET: usize = 8;

/// The closest hits of up to [`PACKET`] rays on the triangles of `mesh` (whose tree `bvh` is),
/// ray `k` in `(0, t_max[k])`: for each ray exactly [`super::simd::intersect_mesh`]'s answer.
pub fn intersect_mesh8(
    bvh: &Bvh,
    mesh: &Mesh,
    rays: &[Ray],
    t_max: &[Float],
) -> [Option<(Float, ShapeHit)>; PACKET] {
    assert!(rays.len() <= PACKET && t_max.len() == rays.len());
    #[cfg(target_arch = "x86_64")]
    if let Some(vertices) = packet_vertices(bvh, mesh, rays) {
        // SAFETY (both calls): the CPU has AVX2 and FMA.
        if let Some(p) = unsafe { avx2::Packet::new(rays, t_max) } {
            let mut out = unsafe { avx2::closest(bvh, vertices, &p) };
            out[rays.len()..].fill(None);
            return out;
        }
    }
    let mut out = [None; PACKET];
    for (k, ray) in rays.iter().enumerate() {
        out[k] = super::simd::intersect_mesh(bvh, mesh, ray, t_max[k]);
    }
    out
}

/// Which of up to [`PACKET`] rays are blocked by a triangle of `mesh` in `(0, ray.t_max)`: bit
/// `k` for ray `k`, for each ray exactly [`super::simd::occluded_mesh`]'s answer.
pub fn occluded_mesh8(bvh: &Bvh, mesh: &Mesh, rays: &[Ray]) -> u32 {
    assert!(rays.len() <= PACKET);
    #[cfg(target_arch = "x86_64")]
    if let Some(vertices) = packet_vertices(bvh, mesh, rays) {
        let t_max: [Float; PACKET] = std::array::from_fn(|k| rays[k.min(rays.len() - 1)].t_max);
        // SAFETY (both calls): the CPU has AVX2 and FMA.
        if let Some(p) = unsafe { avx2::Packet::new(rays, &t_max[..rays.len()]) } {
            let blocked = unsafe { avx2::any(bvh, vertices, &p) };
            return blocked & ((1 << rays.len()) - 1);
        }
    }
    let mut blocked = 0;
    for (k, ray) in rays.iter().enumerate() {
        blocked |= (super::simd::occluded_mesh(bvh, mesh, ray) as u32) << k;
    }
    blocked
}

/// The mesh's vertices for the packet queries, when they can run: a CPU with AVX2 and FMA, rays,
/// a tree, and a mesh that holds every vertex its leaves name (otherwise the rays go one at a
/// time, as the single-ray queries decide).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn packet_vertices<'a>(
    bvh: &Bvh,
    mesh: &'a Mesh,
    rays: &[Ray],
) -> Option<super::mesh::LeafVertices<'a>> {
    if rays.is_empty() || bvh.prim_indices.is_empty() || !super::simd::has_avx2() {
        return None;
    }
    super::mesh::LeafVertices::new(bvh, mesh)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use crate::accel::bvh::mesh::LeafVertices;
    #[cfg(doc)]
    use crate::accel::bvh::traverse::RayBoxes;
    use crate::accel::bvh::traverse::{exit_scale, CULL_MARGIN};
    use crate::accel::bvh::{ChildRef, WideNode, BVH_WIDTH, MAX_STACK_ENTRIES};
    use crate::math::Point3;
    use crate::shape::mesh::{
        any_hit_of_lanes, closest_of_lanes, gather8, lanes8_kz, pad_lane, Columns8, Ray8,
        TriangleRay,
    };
    use std::arch::x86_64::*;
    use std::mem::MaybeUninit;

    const _: () = assert!(
        PACKET == 8 && BVH_WIDTH == 8,
        "one 256-bit vector per 8 lanes"
    );

    /// What the tests need of the packet's rays, lane `k` for ray `k` (unused lanes repeat the
    /// last ray, and their answers are dropped).
    pub(super) struct Packet<'a> {
        rays: &'a [Ray],
        /// The rays' bounds, which every triangle is tested against.
        t_max0: [Float; PACKET],
        l: Lanes,
        /// The packet's common direction signs (1 towards −axis), as [`RayBoxes`] has them.
        neg: [usize; 3],
        /// The packet's common largest direction axis.
        kz: usize,
        frustum: Frustum,
        /// Whether the rays share their origin (camera rays). The interval test is then tight
        /// and an inner child that passes it is entered with all the lanes that reached its
        /// parent; otherwise (shadow rays from neighbouring hits) the interval over the
        /// origins is loose near them, and testing each ray against the child's box, which
        /// leaves out the subtrees no ray actually enters, pays for itself (callgrind, the
        /// benchmark's shadow rays: 61.4M instructions without it, 45.8M with it; its
        /// camera rays: 65.8M without, 68.3M with).
        common_origin: bool,
    }

    /// The packet in registers: per axis the rays' origins, reciprocal directions (also
    /// enlarged for exits) and triangle-test shears, and their bounds. Each lane holds exactly
    /// the numbers [`RayBoxes::new`] and [`TriangleRay::new`] compute for its ray: the same
    /// exact divisions and products.
    #[derive(Clone, Copy)]
    struct Lanes {
        o: [__m256; 3],
        inv: [__m256; 3],
        inv_far: [__m256; 3],
        shear: [__m256; 3],
        t_max0: __m256,
    }

    /// What the interval test of a whole packet against a node ([`frustum`]) needs: per axis
    /// the origin coordinate that gives the least entry and the one that gives the greatest
    /// exit, and the least and greatest reciprocal direction (all of one sign).
    ///
    /// With every ray's direction of the same signs, a ray's entry distance on an axis,
    /// `(near − o)·inv`, is at least the least of `(near − o_near)·inv_lo` and
    /// `(near − o_near)·inv_hi`, where `o_near` is the greatest origin coordinate for rays
    /// running towards +axis and the least for the others: rounding is monotonic, so this holds
    /// of the computed distances too. Likewise the exit with `inv_far`. A box whose greatest
    /// entry bound lies beyond its least exit bound is missed by every ray.
    struct Frustum {
        neg: [usize; 3],
        o_near: [Float; 3],
        o_far: [Float; 3],
        inv: [[Float; 2]; 3],
        inv_far: [[Float; 2]; 3],
    }

    impl<'a> Packet<'a> {
        /// The packet of `rays` (one to eight) with bounds `t_max`, or `None` if their
        /// direction signs or largest direction axes differ, or a direction has a zero
        /// component (the interval test needs finite reciprocals).
        #[target_feature(enable = "avx2,fma")]
        pub(super) fn new(rays: &'a [Ray], t_max: &[Float]) -> Option<Packet<'a>> {
            let last = rays.len() - 1;
            // Origin, direction and bound per lane, then as vectors.
            let mut c = [[0.0 as Float; PACKET]; 7];
            for k in 0..PACKET {
                let r = &rays[k.min(last)];
                let v = [
                    r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z,
                ];
                for (i, v) in v.into_iter().enumerate() {
                    c[i][k] = v;
                }
                c[6][k] = t_max[k.min(last)];
            }
            let o = [load(&c[0]), load(&c[1]), load(&c[2])];
            let d = [load(&c[3]), load(&c[4]), load(&c[5])];
            let one = _mm256_set1_ps(1.0);
            let inv = d.map(|d| _mm256_div_ps(one, d));
            let scale = _mm256_set1_ps(exit_scale());
            let inv_far = inv.map(|i| _mm256_mul_ps(i, scale));
            let mut neg = [0; 3];
            let sign = _mm256_set1_ps(-0.0);
            let abs = |v| _mm256_andnot_ps(sign, v);
            for a in 0..3 {
                neg[a] = match _mm256_movemask_ps(inv[a]) {
                    0 => 0,
                    0xff => 1,
                    _ => return None,
                };
                let finite =
                    _mm256_cmp_ps::<_CMP_LT_OQ>(abs(inv[a]), _mm256_set1_ps(Float::INFINITY));
                if _mm256_movemask_ps(finite) != 0xff {
                    return None;
                }
            }
            // `TriangleRay::new`'s choice of z, lane by lane (its comparisons are false for
            // NaN alike).
            let ad = d.map(abs);
            let x_gt_y = _mm256_cmp_ps::<_CMP_GT_OQ>(ad[0], ad[1]);
            let x_gt_z = _mm256_cmp_ps::<_CMP_GT_OQ>(ad[0], ad[2]);
            let y_gt_z = _mm256_cmp_ps::<_CMP_GT_OQ>(ad[1], ad[2]);
            let z_x = _mm256_movemask_ps(_mm256_and_ps(x_gt_y, x_gt_z));
            let z_y = _mm256_movemask_ps(_mm256_andnot_ps(x_gt_y, y_gt_z));
            let kz = match (z_x, z_y) {
                (0xff, _) => 0,
                (_, 0xff) => 1,
                (0, 0) => 2,
                _ => return None,
            };
            let (kx, ky) = ((kz + 1) % 3, (kz + 2) % 3);
            let shear = [
                _mm256_div_ps(_mm256_xor_ps(d[kx], sign), d[kz]),
                _mm256_div_ps(_mm256_xor_ps(d[ky], sign), d[kz]),
                _mm256_div_ps(one, d[kz]),
            ];
            let mut frustum = Frustum {
                neg,
                o_near: [0.0; 3],
                o_far: [0.0; 3],
                inv: [[0.0; 2]; 3],
                inv_far: [[0.0; 2]; 3],
            };
            let mut common_origin = true;
            for a in 0..3 {
                let (o_lo, o_hi) = (hmin(o[a]), hmax(o[a]));
                common_origin &= o_lo == o_hi;
                (frustum.o_near[a], frustum.o_far[a]) = if neg[a] == 0 {
                    (o_hi, o_lo)
                } else {
                    (o_lo, o_hi)
                };
                frustum.inv[a] = [hmin(inv[a]), hmax(inv[a])];
                frustum.inv_far[a] = [hmin(inv_far[a]), hmax(inv_far[a])];
            }
            Some(Packet {
                rays,
                t_max0: c[6],
                l: Lanes {
                    o,
                    inv,
                    inv_far,
                    shear,
                    t_max0: load(&c[6]),
                },
                neg,
                kz,
                frustum,
                common_origin,
            })
        }

        /// The single-ray test's setup for lane `k`'s ray.
        fn tri_ray(&self, k: usize) -> TriangleRay {
            TriangleRay::new(&self.rays[k.min(self.rays.len() - 1)])
        }
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn load(a: &[Float; PACKET]) -> __m256 {
        // SAFETY: eight contiguous floats.
        unsafe { _mm256_loadu_ps(a.as_ptr()) }
    }

    /// The eight lanes folded into one by `op` (a lane-wise minimum or maximum), in three steps
    /// of halving.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn fold8(v: __m256, op: impl Fn(__m128, __m128) -> __m128) -> Float {
        let m = op(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
        let m = op(m, _mm_movehl_ps(m, m));
        _mm_cvtss_f32(op(m, _mm_shuffle_ps::<1>(m, m)))
    }

    /// The least of the eight lanes.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn hmin(v: __m256) -> Float {
        fold8(v, |a, b| _mm_min_ps(a, b))
    }

    /// The largest of the eight lanes.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn hmax(v: __m256) -> Float {
        fold8(v, |a, b| _mm_max_ps(a, b))
    }

    /// The mask of the eight rays that hit child `c` of `node` within their `t_max`:
    /// `Vec4Boxes::children`' arithmetic for one lane of the node and eight rays, the same
    /// operations in the same order.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn child_box(l: &Lanes, neg: [usize; 3], node: &WideNode, c: usize, t_max: __m256) -> u32 {
        let mut entry = _mm256_setzero_ps();
        let mut exit = t_max;
        for axis in 0..3 {
            let neg = neg[axis] & 1;
            let near = _mm256_set1_ps(node.planes[axis + 3 * neg][c]);
            let far = _mm256_set1_ps(node.planes[axis + 3 - 3 * neg][c]);
            let t_near = _mm256_mul_ps(_mm256_sub_ps(near, l.o[axis]), l.inv[axis]);
            let t_far = _mm256_mul_ps(_mm256_sub_ps(far, l.o[axis]), l.inv_far[axis]);
            entry = _mm256_max_ps(t_near, entry);
            exit = _mm256_min_ps(t_far, exit);
        }
        let hit = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LE_OS>(entry, exit),
            _mm256_cmp_ps::<_CMP_NEQ_UQ>(entry, _mm256_set1_ps(Float::INFINITY)),
        );
        _mm256_movemask_ps(hit) as u32
    }

    /// The watertight test of one triangle against the eight rays, [`TriangleRay::intersect`]
    /// lane for lane against each ray's `t_max0`: `(hit, scalar, t, b1, b2)` with `hit` the
    /// mask of lanes that hit and `scalar` the mask of lanes whose edge functions had a zero,
    /// left to the scalar test. `None` when no lane of `active` can hit (the commonest case,
    /// decided by the edge functions alone, or with `SIGN_EXIT`, for any-hit queries, by the
    /// signs of the depths).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn triangle<const KZ: usize, const SIGN_EXIT: bool>(
        l: &Lanes,
        tri: [Point3; 3],
        active: u32,
    ) -> Option<(u32, u32, __m256, __m256, __m256)> {
        // The single-ray queries' eight-lane test with the rays on the lanes and the triangle
        // splat over them, each coordinate broadcast from its vertex's register (through
        // memory, the broadcasts had waited on the stores of the vertices taken apart).
        let splat = |v: Point3, axis: i32| {
            _mm256_permutevar8x32_ps(_mm256_castps128_ps256(v.into()), _mm256_set1_epi32(axis))
        };
        let cols = tri.map(|v| [splat(v, 0), splat(v, 1), splat(v, 2)]);
        let rays = Ray8 {
            origin: l.o,
            shear: l.shear,
            t_max: l.t_max0,
        };
        // SAFETY: on a CPU with AVX2 (this function's feature).
        let lanes = unsafe { lanes8_kz::<KZ, SIGN_EXIT>(&rays, &cols, active) };
        lanes
            .any()
            .then_some((lanes.hit, lanes.scalar, lanes.t, lanes.b1, lanes.b2))
    }

    /// The vertices of triangle `i` (in leaf order) of the tree.
    #[inline(always)]
    fn leaf_triangle(bvh: &Bvh, vertices: LeafVertices<'_>, i: usize) -> [Point3; 3] {
        // SAFETY: an entry of `bvh.leaf_tri_offsets`, which `vertices` was checked against.
        unsafe { vertices.triangle(bvh.leaf_tri_offsets[i]) }
    }

    /// Whether a leaf of `n` triangles is cheaper tested ray by ray, all its triangles in one
    /// test on eight lanes ([`lanes8_kz`]), than triangle by triangle with the packet's eight
    /// rays on the lanes ([`triangle`]): the first costs about one test per ray of `active`, the
    /// second one test per triangle whatever the number of rays. `COST` is a ray's test's cost
    /// in triangle tests, rounded: its gather is shared among the rays, but the closest-hit
    /// query's per-ray bookkeeping (each ray's best hit out of its lane and back) is not.
    /// A tree for AVX2 has leaves of up to eight triangles (`mesh_leaf_block`), which a packet
    /// often reaches with few of its rays, the others' own box tests having failed. (Callgrind,
    /// the benchmark's packets of camera rays: 67.9M, 64.9M and 66.1M instructions with `COST`
    /// 3, 2 and 1; of shadow rays, 45.1M, 40.4M and 37.2M, and 52.7M triangle by triangle.)
    #[inline(always)]
    fn per_ray<const COST: usize>(n: usize, active: u32) -> bool {
        (active.count_ones() as usize) * COST <= n
    }

    #[cfg(test)]
    thread_local! {
        /// Leaves tested ray by ray and triangle by triangle on this thread, for the tests to
        /// see that both ways ran.
        pub(super) static LEAF_WAYS: std::cell::Cell<[usize; 2]> = const { std::cell::Cell::new([0; 2]) };
    }

    /// Counts a leaf tested ray by ray (`way` 0) or triangle by triangle (1), in the tests.
    #[inline(always)]
    fn count_leaf(way: usize) {
        #[cfg(test)]
        LEAF_WAYS.with(|c| {
            let mut n = c.get();
            n[way] += 1;
            c.set(n);
        });
        let _ = way;
    }

    /// The triangles of the leaf `range` (one to eight) as columns, padded by [`pad_lane`].
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn leaf_columns(
        bvh: &Bvh,
        vertices: LeafVertices<'_>,
        range: std::ops::Range<usize>,
    ) -> Columns8 {
        let tris = &bvh.leaf_tri_offsets[range];
        let n = tris.len();
        debug_assert!((1..=8).contains(&n));
        // SAFETY: on a CPU with AVX2 (this function's feature); each entry of
        // `bvh.leaf_tri_offsets`, which `vertices` was checked against, names vertices in
        // bounds, and `pad_lane(k, n) < n`.
        unsafe {
            gather8(|k, v| {
                vertices
                    .vertex(*tris.get_unchecked(pad_lane(k, n)).get_unchecked(v))
                    .into()
            })
        }
    }

    /// Lane `k`'s ray splat over eight lanes, for [`lanes8_kz`]: exactly its own numbers.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn lane_ray(l: &Lanes, k: usize) -> Ray8 {
        let index = _mm256_set1_epi32(k as i32);
        let pick = |v| _mm256_permutevar8x32_ps(v, index);
        Ray8 {
            origin: l.o.map(pick),
            shear: l.shear.map(pick),
            t_max: pick(l.t_max0),
        }
    }

    /// The leaf `range` against the lanes `active` ray by ray ([`per_ray`]), lowering each
    /// lane's best hit as [`leaf_closest`] does.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn leaf_closest_per_ray<const KZ: usize>(
        bvh: &Bvh,
        vertices: LeafVertices<'_>,
        p: &Packet,
        range: std::ops::Range<usize>,
        active: u32,
        best: &mut Best,
    ) {
        let cols = leaf_columns(bvh, vertices, range.clone());
        let tris = &bvh.leaf_tri_offsets[range.clone()];
        let valid = (1u32 << tris.len()) - 1;
        let (mut t, mut faces, mut b1, mut b2) = best.unpack();
        let mut found = 0;
        let mut rays = active;
        while rays != 0 {
            let k = rays.trailing_zeros() as usize;
            rays &= rays - 1;
            // SAFETY: on a CPU with AVX2 (this function's feature).
            let lanes = unsafe { lanes8_kz::<KZ, true>(&lane_ray(&p.l, k), &cols, 0xff) };
            if !lanes.any() {
                continue;
            }
            // SAFETY: as above.
            let hit = lanes.hit & unsafe { lanes.within(t[k]) };
            if (hit | lanes.scalar) & valid == 0 {
                continue;
            }
            let decide = |j: usize| {
                // SAFETY: an entry of `bvh.leaf_tri_offsets`, which `vertices` was checked
                // against.
                let [p0, p1, p2] = unsafe { vertices.triangle(tris[j]) };
                p.tri_ray(k).intersect(p.t_max0[k], p0, p1, p2)
            };
            let face = |j: usize| bvh.prim_indices[range.start + j];
            let (tv, b1v, b2v) = lanes.values();
            let mut lane_best = (t[k], faces[k]);
            let values = (&tv[..], &b1v[..], &b2v[..]);
            if let Some((_, tk, b1k, b2k)) = closest_of_lanes(
                hit,
                lanes.scalar,
                values,
                valid,
                &mut lane_best,
                decide,
                face,
            ) {
                (t[k], faces[k], b1[k], b2[k]) = (tk, lane_best.1, b1k, b2k);
                found |= 1 << k;
            }
        }
        if found != 0 {
            best.pack((t, faces, b1, b2));
            best.found |= found;
        }
    }

    /// Which lanes of `active` a triangle of the leaf `range` blocks, ray by ray ([`per_ray`]).
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn leaf_any_per_ray<const KZ: usize>(
        bvh: &Bvh,
        vertices: LeafVertices<'_>,
        p: &Packet,
        range: std::ops::Range<usize>,
        active: u32,
    ) -> u32 {
        let cols = leaf_columns(bvh, vertices, range.clone());
        let tris = &bvh.leaf_tri_offsets[range];
        let valid = (1u32 << tris.len()) - 1;
        let mut blocked = 0;
        let mut rays = active;
        while rays != 0 {
            let k = rays.trailing_zeros() as usize;
            rays &= rays - 1;
            // SAFETY: on a CPU with AVX2 (this function's feature).
            let lanes = unsafe { lanes8_kz::<KZ, true>(&lane_ray(&p.l, k), &cols, 0xff) };
            let decide = |j: usize| {
                // SAFETY: as in `leaf_closest_per_ray`.
                let [p0, p1, p2] = unsafe { vertices.triangle(tris[j]) };
                p.tri_ray(k).intersect(p.t_max0[k], p0, p1, p2).is_some()
            };
            if lanes.any() && any_hit_of_lanes(lanes.hit, lanes.scalar, valid, decide) {
                blocked |= 1 << k;
            }
        }
        blocked
    }

    /// Entries of the traversal stack.
    const STACK: usize = MAX_STACK_ENTRIES;

    /// The closest hits of the packet's rays.
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn closest(
        bvh: &Bvh,
        vertices: LeafVertices<'_>,
        p: &Packet,
    ) -> [Option<(Float, ShapeHit)>; PACKET] {
        match p.kz {
            0 => closest_kz::<0>(bvh, vertices, p),
            1 => closest_kz::<1>(bvh, vertices, p),
            _ => closest_kz::<2>(bvh, vertices, p),
        }
    }

    /// The best hit so far of each lane: `t` (the ray's bound before one), face (`u32::MAX`
    /// before one) and barycentrics.
    struct Best {
        t: __m256,
        /// The faces' bits.
        face: __m256,
        b1: __m256,
        b2: __m256,
        found: u32,
    }

    /// The four lanes of a [`Best`] as arrays.
    type Unpacked = (
        [Float; PACKET],
        [u32; PACKET],
        [Float; PACKET],
        [Float; PACKET],
    );

    impl Best {
        #[target_feature(enable = "avx2,fma")]
        fn unpack(&self) -> Unpacked {
            let mut v = [[0.0 as Float; PACKET]; 4];
            for (a, x) in v.iter_mut().zip([self.t, self.face, self.b1, self.b2]) {
                // SAFETY: eight floats.
                unsafe { _mm256_storeu_ps(a.as_mut_ptr(), x) };
            }
            (v[0], v[1].map(Float::to_bits), v[2], v[3])
        }

        #[target_feature(enable = "avx2,fma")]
        fn pack(&mut self, (t, face, b1, b2): Unpacked) {
            (self.t, self.b1, self.b2) = (load(&t), load(&b1), load(&b2));
            self.face = load(&face.map(Float::from_bits));
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn closest_kz<const KZ: usize>(
        bvh: &Bvh,
        vertices: LeafVertices<'_>,
        p: &Packet,
    ) -> [Option<(Float, ShapeHit)>; PACKET] {
        let l = p.l;
        let mut best = Best {
            t: l.t_max0,
            face: _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
            b1: _mm256_setzero_ps(),
            b2: _mm256_setzero_ps(),
            found: 0,
        };
        let margin = _mm256_set1_ps(CULL_MARGIN);
        // The farthest any ray may still find a closer hit at, for the whole packet's tests.
        let mut cull_max = hmax(_mm256_mul_ps(best.t, margin));
        let mut stack = [MaybeUninit::<(Float, ChildRef, u32)>::uninit(); STACK];
        let mut n_stack = 0;
        let (mut current, mut active) = (bvh.root, 0xffu32);
        loop {
            if current.is_leaf() {
                let start = current.index as usize;
                let range = start..start + current.count as usize;
                if per_ray::<2>(range.len(), active) {
                    count_leaf(0);
                    leaf_closest_per_ray::<KZ>(bvh, vertices, p, range, active, &mut best);
                } else {
                    count_leaf(1);
                    for i in range {
                        leaf_closest::<KZ>(bvh, vertices, p, &l, i, active, &mut best);
                    }
                }
                cull_max = hmax(_mm256_mul_ps(best.t, margin));
            } else {
                // SAFETY: the root of a tree that holds a primitive (checked on entry) or a lane of
                // one of its nodes, an inner node.
                let node = unsafe { bvh.inner(current) };
                let (entries, mut mask) = frustum(&p.frustum, node, cull_max);
                // The children some ray may hit, pushed in lane order, each moved down past
                // those nearer, so that they lie sorted far to near with the nearest on top,
                // which is visited now; a leaf only with the rays whose own box test it
                // passes. (Sorting in place, as the single-ray traversal does, rather than in
                // an array of its own then copied to the stack.)
                let base = n_stack;
                let cull = _mm256_mul_ps(best.t, margin);
                while mask != 0 {
                    let c = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let child = node.child[c];
                    let lanes = if child.is_leaf() || !p.common_origin {
                        child_box(&l, p.neg, node, c, cull) & active
                    } else {
                        active
                    };
                    if lanes == 0 {
                        continue;
                    }
                    let key = entries[c];
                    let mut k = n_stack;
                    // SAFETY: the entries from `base` to `n_stack` were written above.
                    while k > base && unsafe { stack[k - 1].assume_init().0 } < key {
                        stack[k] = stack[k - 1];
                        k -= 1;
                    }
                    stack[k].write((key, child, lanes));
                    n_stack += 1;
                }
                if n_stack > base {
                    n_stack -= 1;
                    // SAFETY: written above.
                    (_, current, active) = unsafe { stack[n_stack].assume_init() };
                    continue;
                }
            }
            // Pop the next subtree that some ray may still find something closer in.
            loop {
                if n_stack == 0 {
                    return answers(&best);
                }
                n_stack -= 1;
                // SAFETY: entries below `n_stack` were written before.
                let (entry, child, lanes) = unsafe { stack[n_stack].assume_init() };
                if entry <= cull_max {
                    (current, active) = (child, lanes);
                    break;
                }
            }
        }
    }

    /// The packet's interval bounds of the rays' entry into and exit from each child box of
    /// `node` within `t_max` (a bound of every ray's), and the mask of the children whose
    /// intervals meet: a child outside it is missed by every ray of the packet. One test for
    /// the whole packet, of about a single ray's cost.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn frustum(f: &Frustum, node: &WideNode, t_max: Float) -> ([Float; BVH_WIDTH], u32) {
        let mut entry = _mm256_setzero_ps();
        let mut exit = _mm256_set1_ps(t_max);
        for axis in 0..3 {
            let neg = f.neg[axis] & 1;
            // SAFETY: each plane is eight contiguous floats.
            let (near, far) = unsafe {
                (
                    _mm256_loadu_ps(node.planes[axis + 3 * neg].as_ptr()),
                    _mm256_loadu_ps(node.planes[axis + 3 - 3 * neg].as_ptr()),
                )
            };
            let d_near = _mm256_sub_ps(near, _mm256_set1_ps(f.o_near[axis]));
            let d_far = _mm256_sub_ps(far, _mm256_set1_ps(f.o_far[axis]));
            let near_lo = _mm256_min_ps(
                _mm256_mul_ps(d_near, _mm256_set1_ps(f.inv[axis][0])),
                _mm256_mul_ps(d_near, _mm256_set1_ps(f.inv[axis][1])),
            );
            let far_hi = _mm256_max_ps(
                _mm256_mul_ps(d_far, _mm256_set1_ps(f.inv_far[axis][0])),
                _mm256_mul_ps(d_far, _mm256_set1_ps(f.inv_far[axis][1])),
            );
            entry = _mm256_max_ps(near_lo, entry);
            exit = _mm256_min_ps(far_hi, exit);
        }
        let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(entry, exit);
        let mut entries = [0.0; BVH_WIDTH];
        // SAFETY: eight floats.
        unsafe { _mm256_storeu_ps(entries.as_mut_ptr(), entry) };
        (entries, _mm256_movemask_ps(hit) as u32)
    }

    /// All-ones in the lanes of `mask`'s bits.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn lane_mask(mask: u32) -> __m256 {
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let m = _mm256_and_si256(_mm256_set1_epi32(mask as i32), bits);
        _mm256_castsi256_ps(_mm256_cmpeq_epi32(m, bits))
    }

    /// Triangle `i` (in leaf order) against the lanes `active`, lowering each lane's best hit by
    /// [`crate::shape::mesh::closer`]'s rule.
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn leaf_closest<const KZ: usize>(
        bvh: &Bvh,
        vertices: LeafVertices<'_>,
        p: &Packet,
        l: &Lanes,
        i: usize,
        active: u32,
        best: &mut Best,
    ) {
        let tri = leaf_triangle(bvh, vertices, i);
        let Some((hit, scalar, t, b1, b2)) = triangle::<KZ, false>(l, tri, active) else {
            return;
        };
        let face = bvh.prim_indices[i];
        // Closer hits replace the best in the vector lanes at once; exactly equal ones (a ray
        // through an edge shared with an earlier triangle) go by the face number, per lane.
        let mut take = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(t, best.t)) as u32 & hit;
        let equal = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_EQ_OQ>(t, best.t)) as u32 & hit;
        if equal != 0 {
            take |= lower_faces(best, equal, face);
        }
        if take != 0 {
            let m = lane_mask(take);
            best.t = _mm256_blendv_ps(best.t, t, m);
            best.b1 = _mm256_blendv_ps(best.b1, b1, m);
            best.b2 = _mm256_blendv_ps(best.b2, b2, m);
            let faces = _mm256_castsi256_ps(_mm256_set1_epi32(face as i32));
            best.face = _mm256_blendv_ps(best.face, faces, m);
            best.found |= take;
        }
        if scalar != 0 {
            scalar_lanes(p, tri, face, scalar, best);
        }
    }

    /// Which lanes of `equal` have a best hit on a higher face than `face`.
    #[cold]
    #[inline(never)]
    #[target_feature(enable = "avx2,fma")]
    fn lower_faces(best: &Best, equal: u32, face: u32) -> u32 {
        let (_, faces, ..) = best.unpack();
        (0..PACKET)
            .filter(|&k| equal & (1 << k) != 0 && face < faces[k])
            .fold(0, |m, k| m | 1 << k)
    }

    /// The lanes of `scalar` decided by the scalar test (an edge function was exactly zero).
    #[cold]
    #[inline(never)]
    #[target_feature(enable = "avx2,fma")]
    fn scalar_lanes(p: &Packet, tri: [Point3; 3], face: u32, scalar: u32, best: &mut Best) {
        let [p0, p1, p2] = tri;
        let (mut t, mut faces, mut b1, mut b2) = best.unpack();
        for k in (0..PACKET).filter(|k| scalar & (1 << k) != 0) {
            if let Some((tk, b1k, b2k)) = p.tri_ray(k).intersect(p.t_max0[k], p0, p1, p2) {
                if crate::shape::mesh::closer(tk, face, (t[k], faces[k])) {
                    (t[k], b1[k], b2[k], faces[k]) = (tk, b1k, b2k, face);
                    best.found |= 1 << k;
                }
            }
        }
        best.pack((t, faces, b1, b2));
    }

    /// The lanes' best hits as the single-ray queries return them.
    #[target_feature(enable = "avx2,fma")]
    fn answers(best: &Best) -> [Option<(Float, ShapeHit)>; PACKET] {
        let (t, face, b1, b2) = best.unpack();
        std::array::from_fn(|k| {
            (best.found & (1 << k) != 0).then(|| {
                let hit = ShapeHit {
                    uv: [b1[k], b2[k]],
                    face: face[k],
                };
                (t[k], hit)
            })
        })
    }

    /// Which of the packet's rays are blocked (bit `k` for lane `k`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn any(bvh: &Bvh, vertices: LeafVertices<'_>, p: &Packet) -> u32 {
        match p.kz {
            0 => any_kz::<0>(bvh, vertices, p),
            1 => any_kz::<1>(bvh, vertices, p),
            _ => any_kz::<2>(bvh, vertices, p),
        }
    }

    #[target_feature(enable = "avx2,fma")]
    fn any_kz<const KZ: usize>(bvh: &Bvh, vertices: LeafVertices<'_>, p: &Packet) -> u32 {
        let l = p.l;
        let t_max = hmax(l.t_max0);
        // Lanes not yet blocked; a lane leaves the traversal when a triangle blocks it.
        let mut open = 0xffu32;
        let mut stack = [MaybeUninit::<(ChildRef, u32)>::uninit(); STACK];
        let mut n_stack = 0;
        let (mut current, mut active) = (bvh.root, 0xffu32);
        loop {
            if current.is_leaf() {
                let start = current.index as usize;
                let range = start..start + current.count as usize;
                if per_ray::<1>(range.len(), active) {
                    count_leaf(0);
                    let blocked = leaf_any_per_ray::<KZ>(bvh, vertices, p, range, active);
                    open &= !blocked;
                    if open == 0 {
                        return 0xff;
                    }
                } else {
                    count_leaf(1);
                    for i in range {
                        let tri = leaf_triangle(bvh, vertices, i);
                        let Some((hit, scalar, ..)) = triangle::<KZ, true>(&l, tri, active) else {
                            continue;
                        };
                        let mut blocked = hit;
                        if scalar != 0 {
                            blocked |= scalar_blocks(p, tri, scalar);
                        }
                        open &= !blocked;
                        active &= !blocked;
                        if open == 0 {
                            return 0xff;
                        }
                        if active == 0 {
                            break;
                        }
                    }
                }
            } else {
                // SAFETY: the root of a tree that holds a primitive (checked on entry) or a lane of
                // one of its nodes, an inner node.
                let node = unsafe { bvh.inner(current) };
                let (_, mut mask) = frustum(&p.frustum, node, t_max);
                let mut last = None;
                while mask != 0 {
                    let c = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let child = node.child[c];
                    let lanes = if child.is_leaf() || !p.common_origin {
                        child_box(&l, p.neg, node, c, l.t_max0) & active
                    } else {
                        active
                    };
                    if lanes != 0 {
                        if let Some(prev) = last.replace((child, lanes)) {
                            stack[n_stack].write(prev);
                            n_stack += 1;
                        }
                    }
                }
                if let Some((child, lanes)) = last {
                    (current, active) = (child, lanes);
                    continue;
                }
            }
            loop {
                if n_stack == 0 {
                    return !open & 0xff;
                }
                n_stack -= 1;
                // SAFETY: entries below `n_stack` were written before.
                let (child, lanes) = unsafe { stack[n_stack].assume_init() };
                if lanes & open != 0 {
                    (current, active) = (child, lanes & open);
                    break;
                }
            }
        }
    }

    /// Which lanes of `scalar` the scalar test finds blocked.
    #[cold]
    #[inline(never)]
    #[target_feature(enable = "avx2,fma")]
    fn scalar_blocks(p: &Packet, tri: [Point3; 3], scalar: u32) -> u32 {
        let [p0, p1, p2] = tri;
        (0..PACKET)
            .filter(|&k| scalar & (1 << k) != 0)
            .filter(|&k| p.tri_ray(k).intersect(p.t_max0[k], p0, p1, p2).is_some())
            .fold(0, |m, k| m | 1 << k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::bvh::simd::{crumpled_sheet, intersect_mesh, occluded_mesh};
    use crate::accel::bvh::traverse::test_random;
    use crate::accel::Aabb;
    use crate::math::Vec3;

    type Bits = Option<(u32, [u32; 2], u32)>;

    fn bits(h: Option<(Float, ShapeHit)>) -> Bits {
        h.map(|(t, s)| (t.to_bits(), s.uv.map(Float::to_bits), s.face))
    }

    /// Asserts that the packet of `rays` gets each ray's single-ray answers, closest and any
    /// hit; returns whether the packet took the packet path and how many rays hit.
    fn check(bvh: &Bvh, mesh: &Mesh, rays: &[Ray]) -> (bool, usize) {
        let t_max: Vec<Float> = rays.iter().map(|r| r.t_max).collect();
        let found = intersect_mesh8(bvh, mesh, rays, &t_max);
        let blocked = occluded_mesh8(bvh, mesh, rays);
        let mut n_hits = 0;
        for (k, ray) in rays.iter().enumerate() {
            let expected = intersect_mesh(bvh, mesh, ray, ray.t_max);
            assert_eq!(bits(found[k]), bits(expected), "ray {k} of {rays:?}");
            let expected_blocked = occluded_mesh(bvh, mesh, ray);
            assert_eq!(
                blocked & (1 << k) != 0,
                expected_blocked,
                "ray {k} of {rays:?}"
            );
            n_hits += expected.is_some() as usize;
        }
        assert!(found[rays.len()..].iter().all(Option::is_none));
        assert_eq!(blocked >> rays.len(), 0);
        #[cfg(target_arch = "x86_64")]
        // SAFETY: called only when the CPU has AVX2 and FMA.
        let packed =
            super::super::simd::has_avx2() && unsafe { avx2::Packet::new(rays, &t_max) }.is_some();
        #[cfg(not(target_arch = "x86_64"))]
        let packed = false;
        (packed, n_hits)
    }

    #[test]
    fn packets_get_the_single_ray_answers_bit_for_bit() {
        let (mesh, bvh) = crumpled_sheet(100);
        let mut rnd = test_random(13579);
        let (mut n_packed, mut n_packets, mut n_hits, mut n_rays) = (0, 0, 0, 0);
        for case in 0..3000 {
            let n = 1 + case % PACKET;
            // Camera packets: neighbouring directions from one eye above the sheet; shadow
            // packets: from points near the sheet towards one light, bounded short of it;
            // scattered packets: any origin and direction (most are split into single rays).
            let eye = Vec3::new(rnd() * 3.0 - 1.0, 0.3 + rnd(), rnd() * 3.0 - 1.0);
            let aim = Vec3::new(rnd(), 0.0, rnd());
            let light = Vec3::new(rnd() * 2.0 - 0.5, 2.0, rnd() * 2.0 - 0.5);
            let rays: Vec<Ray> = (0..n)
                .map(|k| {
                    let spread = 0.004 * k as Float;
                    match case % 3 {
                        0 => {
                            let mut r = Ray::new(eye, aim + Vec3::new(spread, 0.0, 0.0) - eye);
                            r.t_max = if case % 7 == 0 { 0.8 } else { Float::INFINITY };
                            r
                        }
                        1 => {
                            let from = aim + Vec3::new(spread, 0.12 * rnd() - 0.06, 0.0);
                            let mut r = Ray::new(from, light - from);
                            r.t_max = 0.999;
                            r
                        }
                        _ => {
                            let from = Vec3::new(rnd(), rnd(), rnd()) * 3.0 - 1.0;
                            let to = Vec3::new(rnd(), 0.0, rnd());
                            Ray::new(from, to - from)
                        }
                    }
                })
                .collect();
            let (packed, hits) = check(&bvh, &mesh, &rays);
            n_packed += packed as usize;
            n_packets += 1;
            n_hits += hits;
            n_rays += n;
        }
        // The packet path ran for most packets (on a CPU with AVX2), its leaves both ray by ray
        // and triangle by triangle, and hits and misses are both common, so the comparisons mean
        // something.
        #[cfg(target_arch = "x86_64")]
        if super::super::simd::has_avx2() {
            assert!(n_packed * 3 > n_packets, "{n_packed} of {n_packets} packed");
            let [per_ray, per_triangle] = avx2::LEAF_WAYS.with(|c| c.get());
            assert!(
                per_ray > 1000 && per_triangle > 1000,
                "{per_ray} and {per_triangle}"
            );
        }
        assert!(
            n_hits * 5 > n_rays && n_hits * 5 < 4 * n_rays,
            "{n_hits} of {n_rays}"
        );
    }

    #[test]
    fn equally_close_hits_go_to_the_lowest_face_whatever_the_order() {
        // The crumpled sheet with every triangle twice, the copies in reverse order after the
        // originals: every hit is an exact tie between face f and its copy, and the leaves
        // group them in whatever order the build makes. Rays through shared edges and vertices
        // tie across neighbouring triangles too.
        let (sheet, _) = crumpled_sheet(20);
        let mut mesh = sheet.clone();
        mesh.indices.extend(sheet.indices.iter().rev());
        let bounds: Vec<Aabb> = (0..mesh.indices.len())
            .map(|i| mesh.triangle_bounds(i))
            .collect();
        let bvh = Bvh::build_mesh(&bounds, &mesh.indices);
        let n_faces = sheet.indices.len() as u32;
        let eye = Vec3::new(0.5, 1.5, -0.5);
        let mut n_hits = 0;
        for j in 0..36 {
            // Eight rays through the grid's vertices and the midpoints of its edges.
            let rays: Vec<Ray> = (0..PACKET)
                .map(|k| {
                    // Inner vertices only, away from the sheet's border.
                    let at = (j / 2 + 1) * 21 + k + 6;
                    let v = sheet.positions[at];
                    let target = if j % 2 == 0 {
                        v
                    } else {
                        0.5 * (v + sheet.positions[at + 1])
                    };
                    Ray::new(eye, target - eye)
                })
                .collect();
            let (_, hits) = check(&bvh, &mesh, &rays);
            n_hits += hits;
            let t_max: Vec<Float> = rays.iter().map(|r| r.t_max).collect();
            for (k, hit) in intersect_mesh8(&bvh, &mesh, &rays, &t_max)
                .iter()
                .take(rays.len())
                .enumerate()
            {
                let linear = super::super::mesh::intersect_mesh_linear(&mesh, &rays[k], 1e30);
                assert_eq!(bits(*hit), bits(linear), "ray {k} of row {j}");
                // The original, never its copy.
                assert!(
                    hit.is_some_and(|(_, h)| h.face < n_faces),
                    "ray {k} of row {j}: {hit:?}"
                );
            }
        }
        assert_eq!(n_hits, 36 * PACKET);
    }
}
