//! Run-time selection of a copy of the mesh queries compiled for AVX2 and FMA.
//!
//! The crate is compiled for baseline x86-64 (SSE2), so that one binary runs on any x86-64
//! machine. The mesh queries ([`Bvh::intersect_mesh`], [`Bvh::occluded_mesh`]) are compiled a
//! second time inside functions with `#[target_feature(enable = "avx2,fma")]`, where the same
//! `Vec4` code gets VEX-encoded three-operand instructions, with a box test and a leaf test of
//! its own on 256-bit vectors (eight children, eight triangles: the trees built on such a CPU
//! have leaves of up to eight, [`super::mesh_leaf_block`]); [`intersect_mesh`] and
//! [`occluded_mesh`] call that copy when the CPU has both features (asked once with
//! `is_x86_feature_detected!`, the answer kept in a byte) and the baseline copy otherwise, and on
//! other architectures. Both the copies are out of line and reached by tail calls, so that the
//! dispatch costs a handful of instructions per query.
//!
//! Both copies give bit-identical answers: Rust never contracts a multiply and an add into a
//! fused multiply-add on its own, so enabling FMA changes no result (tested below).
//!
//! The `unsafe` here: calling a `#[target_feature]` function or an AVX2 intrinsic is unsafe
//! because running it on a CPU without the feature is undefined behaviour; each call is
//! preceded by the check that the CPU has it, or sits in code only those functions reach.
#![allow(unsafe_code)]

use super::Bvh;
use crate::math::Float;
use crate::ray::Ray;
use crate::shape::{Mesh, ShapeHit};

/// `intersect_mesh` and `occluded_mesh`, one copy of [`Bvh::intersect_mesh`] and
/// [`Bvh::occluded_mesh`] with the box test `$boxes`, compiled with the given attributes.
macro_rules! mesh_query_copy {
    ($boxes:ty, $blocks:ty, $(#[$attr:meta])*) => {
        $(#[$attr])*
        pub(super) fn intersect_mesh(
            bvh: &Bvh,
            mesh: &Mesh,
            ray: &Ray,
            t_max: Float,
        ) -> Option<(Float, ShapeHit)> {
            bvh.intersect_mesh_with::<$boxes, $blocks>(mesh, ray, t_max)
        }

        $(#[$attr])*
        pub(super) fn occluded_mesh(bvh: &Bvh, mesh: &Mesh, ray: &Ray) -> bool {
            bvh.occluded_mesh_with::<$boxes, $blocks>(mesh, ray)
        }
    };
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use crate::accel::bvh::mesh::{BlockTest, LeafVertices};
    use crate::accel::bvh::traverse::{BoxTest, RayBoxes};
    use crate::accel::bvh::{WideNode, BVH_WIDTH};
    use crate::shape::mesh::{any_hit_of_lanes, closest_of_lanes, pad_lane, Lanes8, TriangleRay};
    use std::arch::x86_64::*;
    use std::sync::atomic::{AtomicU8, Ordering};

    mesh_query_copy!(Avx2Boxes, Avx2Blocks, #[target_feature(enable = "avx2,fma")]);

    /// Blocks of eight triangles on 256-bit lanes (`TriangleRay::intersect8_kz`). Private to
    /// this module, like [`Avx2Boxes`].
    pub(super) struct Avx2Blocks;

    impl Avx2Blocks {
        /// The test of the triangles `tris` (one to eight), padded to eight by [`pad_lane`].
        ///
        /// # Safety
        ///
        /// The CPU has AVX, and `tris` is as for [`BlockTest::closest`].
        #[inline(always)]
        unsafe fn lanes<const KZ: usize>(
            vertices: LeafVertices<'_>,
            tri_ray: &TriangleRay,
            tris: &[[u32; 3]],
            t_max: Float,
        ) -> Lanes8 {
            let n = tris.len();
            debug_assert!((1..=8).contains(&n));
            // SAFETY: the CPU has AVX and `tris`' offsets are those of vertices in bounds, by
            // this function's contract; `pad_lane(k, n) < n` for `n ≥ 1`.
            unsafe {
                if n == 8 {
                    // A full block, the commonest: the offsets read at constant distances
                    // from the block's start (as `LeafVertices::block` does for four).
                    let vertex = |k: usize, v: usize| vertices.vertex(tris[k][v]).into();
                    return tri_ray.intersect8_kz::<KZ>(t_max, vertex);
                }
                let vertex = |k: usize, v: usize| {
                    vertices
                        .vertex(tris.get_unchecked(pad_lane(k, n))[v])
                        .into()
                };
                tri_ray.intersect8_kz::<KZ>(t_max, vertex)
            }
        }
    }

    impl BlockTest for Avx2Blocks {
        const WIDTH: usize = 8;

        #[inline(always)]
        unsafe fn closest<const KZ: usize>(
            vertices: LeafVertices<'_>,
            tri_ray: &TriangleRay,
            tris: &[[u32; 3]],
            t_max0: Float,
            best: &mut (Float, u32),
            face: impl Fn(usize) -> u32,
        ) -> Option<(Float, Float, Float)> {
            // SAFETY: only the functions above call this, on a CPU with AVX2; `tris` by this
            // function's contract.
            let lanes = unsafe { Self::lanes::<KZ>(vertices, tri_ray, tris, t_max0) };
            if !lanes.any() {
                return None;
            }
            // The lanes beyond the closest hit so far cannot be the closest (those at it are
            // kept for the tie rule), as `Lanes4::within`.
            // SAFETY: on a CPU with AVX2, as above.
            let hit = lanes.hit & unsafe { lanes.within(best.0) };
            if hit | lanes.scalar == 0 {
                return None;
            }
            // SAFETY: as above.
            let tri = |k: usize| unsafe { vertices.triangle(tris[k]) };
            let n = tris.len();
            let (t, b1, b2) = lanes.values();
            let decide = |k: usize| {
                let [p0, p1, p2] = tri(k);
                tri_ray.intersect(t_max0, p0, p1, p2)
            };
            closest_of_lanes(
                hit,
                lanes.scalar,
                (&t, &b1, &b2),
                (1 << n) - 1,
                best,
                decide,
                face,
            )
            .map(|(_, t, b1, b2)| (t, b1, b2))
        }

        #[inline(always)]
        unsafe fn any<const KZ: usize>(
            vertices: LeafVertices<'_>,
            tri_ray: &TriangleRay,
            tris: &[[u32; 3]],
            t_max: Float,
        ) -> bool {
            // SAFETY: as for `closest`.
            let lanes = unsafe { Self::lanes::<KZ>(vertices, tri_ray, tris, t_max) };
            // SAFETY: as above.
            let tri = |k: usize| unsafe { vertices.triangle(tris[k]) };
            let decide = |k: usize| {
                let [p0, p1, p2] = tri(k);
                tri_ray.intersect(t_max, p0, p1, p2).is_some()
            };
            lanes.any() && any_hit_of_lanes(lanes.hit, lanes.scalar, (1 << tris.len()) - 1, decide)
        }
    }

    /// The box test on one 256-bit vector per slab plane, eight lanes at once. Private to this
    /// module, whose only users of it are the functions above, which run only on a CPU with
    /// AVX2.
    pub(super) struct Avx2Boxes;

    const _: () = assert!(BVH_WIDTH == 8, "one 256-bit vector holds eight lanes");

    impl BoxTest for Avx2Boxes {
        /// The nine splats the test takes, per axis: the origin, `−inv_dir` and `−inv_dir_far`,
        /// made once per query and read by the test from memory (as memory operands, or
        /// loads, where the traversal had reloaded its own spilled copies). Made in the test,
        /// they were made for the root's test and again, hoisted and spilled, in front of the
        /// traversal's loop: 1.9% of the height field's primary-ray instructions under
        /// callgrind, 1.4% of its shadow rays', 1.3% of the glass dragon's reflection rays'.
        type Prepared = [[Float; BVH_WIDTH]; 9];

        #[inline(always)]
        fn prepare(rb: &RayBoxes) -> Self::Prepared {
            let mut p = [[0.0; BVH_WIDTH]; 9];
            for axis in 0..3 {
                p[3 * axis] = [rb.origin[axis]; BVH_WIDTH];
                p[3 * axis + 1] = [-rb.inv_dir[axis]; BVH_WIDTH];
                p[3 * axis + 2] = [-rb.inv_dir_far[axis]; BVH_WIDTH];
            }
            p
        }

        /// [`Vec4Boxes::children`](crate::accel::bvh::traverse::Vec4Boxes::children) lane for
        /// lane: each distance `(p − o)·inv` computed as `(o − p)·(−inv)`, which is the same
        /// number bit for bit (negation is exact and rounding symmetric) but lets the plane be
        /// the memory operand of the subtraction, no fused multiply-add, `maxps`/`minps` with
        /// the running value second (the value kept against a NaN), and the same comparison
        /// for the mask.
        /// Not a `#[target_feature]` function of its own, which cannot be forced inline: called
        /// from two places (the root's test in `Bvh::enter` and the traversal), such a function
        /// was left out of line and cost shadow rays 27% more instructions. Forced inline into
        /// the functions above, it is compiled with their AVX2.
        #[inline(always)]
        fn children(
            rb: &RayBoxes,
            prepared: &Self::Prepared,
            node: &WideNode,
            t_max: Float,
        ) -> ([Float; BVH_WIDTH], u32) {
            // SAFETY: called only from the functions above, which run only on a CPU with AVX2,
            // and from this module's test after it has checked for AVX2; each plane is eight
            // contiguous floats, and so is `entries` and each of `prepared`; `plane_bytes` are
            // the offsets of two of the node's six planes, as `RayBoxes::new` alone sets them.
            unsafe {
                let mut entry = _mm256_setzero_ps();
                let mut exit = _mm256_set1_ps(t_max);
                let planes = node.planes.as_ptr().cast::<u8>();
                for axis in 0..3 {
                    let [near, far] = rb.plane_bytes(axis);
                    let near = _mm256_loadu_ps(planes.add(near).cast());
                    let far = _mm256_loadu_ps(planes.add(far).cast());
                    let o = _mm256_loadu_ps(prepared[3 * axis].as_ptr());
                    let neg_inv = _mm256_loadu_ps(prepared[3 * axis + 1].as_ptr());
                    let neg_inv_far = _mm256_loadu_ps(prepared[3 * axis + 2].as_ptr());
                    let t_near = _mm256_mul_ps(_mm256_sub_ps(o, near), neg_inv);
                    let t_far = _mm256_mul_ps(_mm256_sub_ps(o, far), neg_inv_far);
                    entry = _mm256_max_ps(t_near, entry);
                    exit = _mm256_min_ps(t_far, exit);
                }
                let hit = _mm256_cmp_ps::<_CMP_LE_OS>(entry, exit);
                let mut entries = [0.0; BVH_WIDTH];
                _mm256_storeu_ps(entries.as_mut_ptr(), entry);
                (entries, _mm256_movemask_ps(hit) as u32)
            }
        }
    }

    /// [`detect`]'s answer: 0 before it has run, 1 when the CPU lacks AVX2 or FMA, 2 when it
    /// has both. One byte read per query instead of the two lookups of
    /// `is_x86_feature_detected!`, whose first-use call made every caller keep its arguments in
    /// saved registers (a six-register prologue and epilogue on every query).
    static STATE: AtomicU8 = AtomicU8::new(0);

    /// Whether the CPU runs the functions above, or `None` before [`detect`] has run.
    #[inline(always)]
    pub(super) fn known() -> Option<bool> {
        match STATE.load(Ordering::Relaxed) {
            0 => None,
            state => Some(state == 2),
        }
    }

    /// Asks the CPU, once (a race only repeats the same answer).
    #[cold]
    #[inline(never)]
    pub(super) fn detect() {
        let yes = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
        STATE.store(1 + yes as u8, Ordering::Relaxed);
    }
}

/// Whether the CPU has AVX2 and FMA (asked once).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx2() -> bool {
    avx2::known().unwrap_or_else(|| {
        avx2::detect();
        avx2::known() == Some(true)
    })
}

/// [`Bvh::intersect_mesh`], in its AVX2 copy when the CPU has AVX2 and FMA.
#[inline]
pub fn intersect_mesh(
    bvh: &Bvh,
    mesh: &Mesh,
    ray: &Ray,
    t_max: Float,
) -> Option<(Float, ShapeHit)> {
    #[cfg(target_arch = "x86_64")]
    match avx2::known() {
        // SAFETY: the CPU has AVX2 and FMA, as `detect` found.
        Some(true) => return unsafe { avx2::intersect_mesh(bvh, mesh, ray, t_max) },
        Some(false) => {}
        None => return first::intersect_mesh(bvh, mesh, ray, t_max),
    }
    baseline::intersect_mesh(bvh, mesh, ray, t_max)
}

/// [`Bvh::occluded_mesh`], in its AVX2 copy when the CPU has AVX2 and FMA.
#[inline]
pub fn occluded_mesh(bvh: &Bvh, mesh: &Mesh, ray: &Ray) -> bool {
    #[cfg(target_arch = "x86_64")]
    match avx2::known() {
        // SAFETY: the CPU has AVX2 and FMA, as `detect` found.
        Some(true) => return unsafe { avx2::occluded_mesh(bvh, mesh, ray) },
        Some(false) => {}
        None => return first::occluded_mesh(bvh, mesh, ray),
    }
    baseline::occluded_mesh(bvh, mesh, ray)
}

/// The first query of the process: asks the CPU, then dispatches as every later query does.
/// Out of line and reached by a tail call, so that the dispatch above needs no saved registers.
#[cfg(target_arch = "x86_64")]
mod first {
    use super::*;

    #[cold]
    #[inline(never)]
    pub(super) fn intersect_mesh(
        bvh: &Bvh,
        mesh: &Mesh,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, ShapeHit)> {
        avx2::detect();
        super::intersect_mesh(bvh, mesh, ray, t_max)
    }

    #[cold]
    #[inline(never)]
    pub(super) fn occluded_mesh(bvh: &Bvh, mesh: &Mesh, ray: &Ray) -> bool {
        avx2::detect();
        super::occluded_mesh(bvh, mesh, ray)
    }
}

/// The baseline copy. On x86-64 it is kept out of line: inlined into the callers of the
/// functions above (`Geometry::intersect_mesh`), its register pressure gave them a large frame
/// and saved registers on every query, although the AVX2 path is a plain tail call.
mod baseline {
    use super::*;

    use crate::accel::bvh::mesh::Vec4Blocks;
    use crate::accel::bvh::traverse::Vec4Boxes;

    mesh_query_copy!(
        Vec4Boxes,
        Vec4Blocks,
        #[cfg_attr(target_arch = "x86_64", inline(never))]
        #[cfg_attr(not(target_arch = "x86_64"), inline)]
    );
}

/// A test mesh: the unit square in x and z on a `n`×`n` grid, crumpled in y (2n² triangles),
/// and its tree.
#[cfg(test)]
pub(super) fn crumpled_sheet(n: u32) -> (Mesh, Bvh) {
    use crate::math::Vec3;
    let mut mesh = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as Float / n as Float, j as Float / n as Float);
            let y = 0.1 * (17.0 * x).sin() * (13.0 * z).cos();
            mesh.positions.push(Vec3::new(x, y, z));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let v = j * (n + 1) + i;
            mesh.indices.push([v, v + n + 1, v + 1]);
            mesh.indices.push([v + 1, v + n + 1, v + n + 2]);
        }
    }
    let bounds: Vec<crate::accel::Aabb> = (0..mesh.indices.len())
        .map(|i| mesh.triangle_bounds(i))
        .collect();
    let bvh = Bvh::build_mesh(&bounds, &mesh.indices);
    (mesh, bvh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::Aabb;
    use crate::math::Vec3;

    #[test]
    fn both_copies_give_bit_identical_answers_on_both_shapes_of_tree() {
        // A crumpled sheet of 20,000 triangles, in trees with leaves of up to four and of up to
        // eight triangles (the baseline's and the AVX2 copy's), and rays from all around it; on
        // a CPU without AVX2 both sides run the baseline copy and the test checks nothing new.
        let (mesh, _) = crumpled_sheet(100);
        let bounds: Vec<Aabb> = (0..mesh.indices.len())
            .map(|i| mesh.triangle_bounds(i))
            .collect();
        for block in [
            super::super::MESH_LEAF_BLOCK_VEC4,
            super::super::MESH_LEAF_BLOCK_AVX2,
        ] {
            let bvh = Bvh::build_mesh_with_block(&bounds, &mesh.indices, block);
            assert_eq!(bvh.stats().max_leaf_prims, block as usize);
            check_copies(&mesh, &bvh);
        }
    }

    fn check_copies(mesh: &Mesh, bvh: &Bvh) {
        let (mut n_hits, mut n_rays) = (0, 0);
        for k in 0..4000u32 {
            let f = k as Float;
            let origin = Vec3::new(
                (f * 0.618).fract() * 3.0 - 1.0,
                (f * 0.414).fract() * 2.0 - 1.0,
                (f * 0.732).fract() * 3.0 - 1.0,
            );
            let target = Vec3::new((f * 0.377).fract(), 0.0, (f * 0.214).fract());
            let mut ray = Ray::new(origin, target - origin);
            ray.t_max = if k % 3 == 0 { 0.9 } else { Float::INFINITY };
            let bits = |h: Option<(Float, ShapeHit)>| {
                h.map(|(t, s)| (t.to_bits(), s.uv.map(Float::to_bits), s.face))
            };
            let found = intersect_mesh(bvh, mesh, &ray, ray.t_max);
            assert_eq!(bits(found), bits(bvh.intersect_mesh(mesh, &ray, ray.t_max)));
            assert_eq!(
                occluded_mesh(bvh, mesh, &ray),
                bvh.occluded_mesh(mesh, &ray)
            );
            n_hits += found.is_some() as usize;
            n_rays += 1;
        }
        assert!(n_hits * 2 > n_rays, "{n_hits} of {n_rays} hit");
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_box_test_is_the_baseline_test_bit_for_bit() {
        use crate::accel::bvh::traverse::{
            box_bound, random_box_case, test_random, BoxTest, Vec4Boxes,
        };
        use crate::accel::bvh::BVH_WIDTH;
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rnd = test_random(24681357);
        let (mut n_hit, mut n_lanes) = (0u32, 0u32);
        for case in 0..20000usize {
            let Some((node, rb, t_max)) = random_box_case(case, &mut rnd) else {
                continue;
            };
            let t_box = box_bound(t_max);
            let prepared = avx2::Avx2Boxes::prepare(&rb);
            let (entries, mask) = avx2::Avx2Boxes::children(&rb, &prepared, &node, t_box);
            let (expected, expected_mask) =
                Vec4Boxes::children(&rb, &Vec4Boxes::prepare(&rb), &node, t_box);
            assert_eq!(mask, expected_mask, "case {case}");
            for k in (0..BVH_WIDTH).filter(|k| mask & (1 << k) != 0) {
                assert_eq!(entries[k].to_bits(), expected[k].to_bits(), "case {case}");
            }
            n_hit += mask.count_ones();
            n_lanes += (0..BVH_WIDTH).filter(|&k| node.used(k)).count() as u32;
        }
        // Both outcomes are common, so the comparison means something.
        assert!(
            n_hit * 10 > n_lanes && n_hit * 10 < 9 * n_lanes,
            "{n_hit} of {n_lanes}"
        );
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn a_query_leaves_the_cpus_answer_recorded() {
        // Whichever query of the process came first, after one the byte holds what the CPU
        // says, so later queries take the copy it allows.
        let mesh = Mesh {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            indices: vec![[0, 1, 2]; 8],
            ..Mesh::default()
        };
        let bounds: Vec<Aabb> = (0..8).map(|i| mesh.triangle_bounds(i)).collect();
        let bvh = Bvh::build_mesh(&bounds, &mesh.indices);
        let ray = Ray::new(Vec3::new(0.25, 0.25, -1.0), Vec3::Z);
        let hit = intersect_mesh(&bvh, &mesh, &ray, Float::INFINITY);
        assert_eq!(hit.map(|(t, _)| t), Some(1.0));
        assert!(occluded_mesh(&bvh, &mesh, &ray));
        let cpu = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma");
        assert_eq!(avx2::known(), Some(cpu));
    }
}
