//! The watertight test of [`TriangleRay`] against four triangles at once, on `Vec4` lanes.
//!
//! Every lane does exactly the scalar test's operations in the same order, with no fused
//! multiply-adds and an exact division, so each lane's numbers are bit for bit those of
//! [`TriangleRay::intersect`]. Two things the scalar test does per triangle are kept scalar:
//! - a lane with an edge function of exactly zero is decided by the scalar test itself (it then
//!   recomputes the edges in double precision, which happens for rays through edges and
//!   vertices);
//! - [`Lanes4::closest`] picks among the lanes that hit by the mesh queries' rule, [`closer`].
//!
//! The four triangles' vertices are gathered as whole `Vec4`s and transposed in registers
//! (`Mat4::transpose`): writing lanes one float at a time and reading them back as a vector
//! would stall every load on a store it cannot forward.

use super::{closer, TriangleRay};
use crate::math::{gamma, Float, Point3};
use glam::{BVec4A, Mat4, Vec4};

/// The per-lane results of [`TriangleRay::intersect4_kz`].
pub(crate) struct Lanes4 {
    /// Lanes that passed the whole test against the starting `t_max`.
    hit: BVec4A,
    /// Lanes to decide with the scalar test (an edge function was exactly zero).
    scalar: BVec4A,
    t: Vec4,
    b1: Vec4,
    b2: Vec4,
}

impl TriangleRay {
    /// Tests the four triangles `tris[k] = [p0, p1, p2]` against `t_max`; see the module docs.
    /// (The mesh queries call [`TriangleRay::intersect4_kz`] directly; this picks its copy for
    /// the tests.)
    #[cfg(test)]
    pub(crate) fn intersect4(&self, t_max: Float, tris: &[[Point3; 3]; 4]) -> Lanes4 {
        match self.kz() {
            0 => self.intersect4_kz::<0>(t_max, tris),
            1 => self.intersect4_kz::<1>(t_max, tris),
            _ => self.intersect4_kz::<2>(t_max, tris),
        }
    }

    /// `TriangleRay::intersect4` (the tests' entry) for a ray whose largest direction component
    /// is on axis `KZ` (`self.kz() == KZ`): with the permutation known when compiling, the
    /// transposed vertex columns are picked in registers instead of through memory by run-time
    /// indices. The mesh queries choose among the three copies once per ray.
    #[inline(always)]
    pub(crate) fn intersect4_kz<const KZ: usize>(
        &self,
        t_max: Float,
        tris: &[[Point3; 3]; 4],
    ) -> Lanes4 {
        debug_assert_eq!(self.kz(), KZ);
        let o = [
            Vec4::splat(self.origin.x),
            Vec4::splat(self.origin.y),
            Vec4::splat(self.origin.z),
        ];
        // Columns x, y, z of vertex `v` of the four triangles, relative to the ray's origin: the
        // origin subtracted after the transpose, three subtractions instead of four (the same
        // differences).
        let gather = |v: usize| {
            let m = Mat4::from_cols(
                tris[0][v].extend(0.0),
                tris[1][v].extend(0.0),
                tris[2][v].extend(0.0),
                tris[3][v].extend(0.0),
            )
            .transpose();
            let axes = [m.x_axis - o[0], m.y_axis - o[1], m.z_axis - o[2]];
            // kx and ky follow kz cyclically, as `TriangleRay::new` chooses them.
            (axes[(KZ + 1) % 3], axes[(KZ + 2) % 3], axes[KZ])
        };
        let (sx, sy, sz) = (
            Vec4::splat(self.shear.x),
            Vec4::splat(self.shear.y),
            Vec4::splat(self.shear.z),
        );
        let (mut p0x, mut p0y, mut p0z) = gather(0);
        let (mut p1x, mut p1y, mut p1z) = gather(1);
        let (mut p2x, mut p2y, mut p2z) = gather(2);
        p0x += sx * p0z;
        p0y += sy * p0z;
        p1x += sx * p1z;
        p1y += sy * p1z;
        p2x += sx * p2z;
        p2y += sy * p2z;

        let e0 = p1x * p2y - p1y * p2x;
        let e1 = p2x * p0y - p2y * p0x;
        let e2 = p0x * p1y - p0y * p1x;
        let zero = Vec4::ZERO;
        let scalar = e0.cmpeq(zero) | e1.cmpeq(zero) | e2.cmpeq(zero);
        let any_neg = e0.cmplt(zero) | e1.cmplt(zero) | e2.cmplt(zero);
        let any_pos = e0.cmpgt(zero) | e1.cmpgt(zero) | e2.cmpgt(zero);
        let det = e0 + e1 + e2;
        // Most groups a ray reaches are missed by all four triangles' edge tests; those need
        // nothing more (the rest of the test only rejects further), so they leave here without
        // the depth and error-bound work below, with the same answer.
        let edge_reject = (any_neg & any_pos) | det.cmpeq(zero);
        if !(scalar | !edge_reject).any() {
            return Lanes4::NONE;
        }
        p0z *= sz;
        p1z *= sz;
        p2z *= sz;
        let t_scaled = e0 * p0z + e1 * p1z + e2 * p2z;
        let t_max_det = Vec4::splat(t_max) * det;
        let neg_reject = det.cmplt(zero) & (t_scaled.cmpge(zero) | t_scaled.cmplt(t_max_det));
        let pos_reject = det.cmpgt(zero) & (t_scaled.cmple(zero) | t_scaled.cmpgt(t_max_det));
        // Groups whose every triangle lies behind the ray or beyond `t_max` leave here too,
        // without the error bound: the triangle a shadow or reflection ray leaves from is
        // behind its offset origin, and its neighbours are the groups such a ray reaches first.
        let sign_reject = edge_reject | neg_reject | pos_reject;
        if !(scalar | !sign_reject).any() {
            return Lanes4::NONE;
        }
        let inv_det = Vec4::ONE / det;
        let (b1, b2) = (e1 * inv_det, e2 * inv_det);
        let t = t_scaled * inv_det;

        let max3 = |a: Vec4, b: Vec4, c: Vec4| a.abs().max(b.abs().max(c.abs()));
        let max_zt = max3(p0z, p1z, p2z);
        let delta_z = Vec4::splat(gamma(3)) * max_zt;
        let max_xt = max3(p0x, p1x, p2x);
        let max_yt = max3(p0y, p1y, p2y);
        let delta_x = Vec4::splat(gamma(5)) * (max_xt + max_zt);
        let delta_y = Vec4::splat(gamma(5)) * (max_yt + max_zt);
        let delta_e = Vec4::splat(2.0)
            * (Vec4::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = max3(e0, e1, e2);
        let delta_t = Vec4::splat(3.0)
            * (Vec4::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
            * inv_det.abs();
        // The scalar test's `t > delta_t && t < t_max`, which a NaN fails.
        let t_within = t.cmpgt(delta_t) & t.cmplt(Vec4::splat(t_max));
        Lanes4 {
            hit: t_within & !(sign_reject | scalar),
            scalar,
            t,
            b1,
            b2,
        }
    }
}

impl Lanes4 {
    /// No lane hits and none is left to the scalar test.
    const NONE: Lanes4 = Lanes4 {
        hit: BVec4A::FALSE,
        scalar: BVec4A::FALSE,
        t: Vec4::ZERO,
        b1: Vec4::ZERO,
        b2: Vec4::ZERO,
    };

    /// The lanes without the hits beyond `t_best` (which cannot be the closest; those at
    /// `t_best` are kept for [`closer`]'s tie rule).
    #[inline(always)]
    pub(crate) fn within(mut self, t_best: Float) -> Lanes4 {
        self.hit &= self.t.cmple(Vec4::splat(t_best));
        self
    }

    /// Whether any lane might hit: false means none of the four does, without further work.
    #[inline(always)]
    pub(crate) fn any(&self) -> bool {
        (self.hit | self.scalar).any()
    }

    /// The closest hit among the first `n` lanes by the mesh queries' rule ([`closer`]),
    /// lowering `best = (t, face)`: `(lane, t, b1, b2)` of the last lane to win, if one does.
    /// Whether a lane hits is decided against `t_max0`, the bound the lanes were tested with
    /// (the query's own, which does not shrink as hits are found, so that the answer does not
    /// depend on the order the leaves are visited in). `tri_ray` is the ray
    /// [`TriangleRay::intersect4_kz`] was given, `tri(k)` its triangle `k`, which is asked for only
    /// for the lanes decided by the scalar test (so that a caller can read it again from the
    /// mesh instead of keeping the four triangles in memory), and `face(k)` its face number.
    #[inline(always)]
    pub(crate) fn closest(
        &self,
        n: usize,
        t_max0: Float,
        best: &mut (Float, u32),
        tri_ray: &TriangleRay,
        tri: impl Fn(usize) -> [Point3; 3],
        face: impl Fn(usize) -> u32,
    ) -> Option<(usize, Float, Float, Float)> {
        let (t, b1, b2) = (self.t.to_array(), self.b1.to_array(), self.b2.to_array());
        let (hit, scalar) = (self.hit.bitmask(), self.scalar.bitmask());
        let decide = |k: usize| {
            let [p0, p1, p2] = tri(k);
            tri_ray.intersect(t_max0, p0, p1, p2)
        };
        closest_of_lanes(
            hit,
            scalar,
            (&t, &b1, &b2),
            (1 << n) - 1,
            best,
            decide,
            face,
        )
    }

    /// Whether any of the first `n` lanes hits (against the `t_max` the lanes were tested with);
    /// `tri(k)` as for [`Lanes4::closest`].
    #[inline(always)]
    pub(crate) fn any_hit(
        &self,
        n: usize,
        t_max: Float,
        tri_ray: &TriangleRay,
        tri: impl Fn(usize) -> [Point3; 3],
    ) -> bool {
        let decide = |k: usize| {
            let [p0, p1, p2] = tri(k);
            tri_ray.intersect(t_max, p0, p1, p2).is_some()
        };
        any_hit_of_lanes(
            self.hit.bitmask(),
            self.scalar.bitmask(),
            (1 << n) - 1,
            decide,
        )
    }
}

/// [`Lanes4::closest`] for lanes of any width, given as the bit masks of the lanes that hit and
/// of those left to the scalar test, and their `(t, b1, b2)`; `lanes` is the mask of the lanes
/// that hold a triangle (the others repeat one), and `decide(k)` is the scalar test of lane
/// `k`'s triangle, asked for only for the lanes of `scalar`.
#[inline(always)]
pub(crate) fn closest_of_lanes(
    hit: u32,
    scalar: u32,
    (t, b1, b2): (&[Float], &[Float], &[Float]),
    lanes: u32,
    best: &mut (Float, u32),
    decide: impl Fn(usize) -> Option<(Float, Float, Float)>,
    face: impl Fn(usize) -> u32,
) -> Option<(usize, Float, Float, Float)> {
    let mut found = None;
    // The lanes that may hit, in order.
    let mut lanes = (hit | scalar) & lanes;
    while lanes != 0 {
        let k = lanes.trailing_zeros() as usize;
        lanes &= lanes - 1;
        let lane = if scalar & (1 << k) != 0 {
            decide(k)
        } else {
            Some((t[k], b1[k], b2[k]))
        };
        if let Some((tk, b1k, b2k)) = lane {
            let fk = face(k);
            if closer(tk, fk, *best) {
                *best = (tk, fk);
                found = Some((k, tk, b1k, b2k));
            }
        }
    }
    found
}

/// [`Lanes4::any_hit`] for lanes of any width, given as for [`closest_of_lanes`].
#[inline(always)]
pub(crate) fn any_hit_of_lanes(
    hit: u32,
    scalar: u32,
    lanes: u32,
    decide: impl Fn(usize) -> bool,
) -> bool {
    if hit & lanes != 0 {
        return true;
    }
    let mut scalar = scalar & lanes;
    while scalar != 0 {
        let k = scalar.trailing_zeros() as usize;
        scalar &= scalar - 1;
        if decide(k) {
            return true;
        }
    }
    false
}

/// Which of a group's `n` (1 to 4) triangles lane `k` holds: unused lanes of a group of fewer
/// than four repeat the last one; callers look only at the first `n` lanes.
#[inline(always)]
pub(crate) fn pad_lane(k: usize, n: usize) -> usize {
    k.min(n - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::ray::Ray;
    use proptest::prelude::*;

    /// The scalar loop the lanes must reproduce: every triangle in order (so that of equally
    /// close ones the first is kept), each tested against the bound `t_max`.
    fn scalar_closest(
        tri_ray: &TriangleRay,
        t_max: Float,
        tris: &[[Point3; 3]],
    ) -> Option<(usize, Float, Float, Float)> {
        let mut found: Option<(usize, Float, Float, Float)> = None;
        for (k, &[p0, p1, p2]) in tris.iter().enumerate() {
            if let Some((t, b1, b2)) = tri_ray.intersect(t_max, p0, p1, p2) {
                if found.is_none_or(|f| t < f.1) {
                    found = Some((k, t, b1, b2));
                }
            }
        }
        found
    }

    fn check(ray: &Ray, tris: &[[Point3; 3]]) -> Result<bool, TestCaseError> {
        let tri_ray = TriangleRay::new(ray);
        let lanes_in: [[Point3; 3]; 4] = std::array::from_fn(|k| tris[pad_lane(k, tris.len())]);
        let lanes = tri_ray.intersect4(ray.t_max, &lanes_in);
        let expected = scalar_closest(&tri_ray, ray.t_max, tris);
        // Faces numbered in lane order, so that ties go to the first lane as in the loop.
        let mut best = (ray.t_max, u32::MAX);
        let found = if lanes.any() {
            let (tri, face) = (|k: usize| lanes_in[k], |k: usize| k as u32);
            lanes.closest(tris.len(), ray.t_max, &mut best, &tri_ray, tri, face)
        } else {
            None
        };
        // Bit for bit: compare the bits, so that -0.0 and 0.0 would count as different.
        let bits = |h: Option<(usize, Float, Float, Float)>| {
            h.map(|(k, t, b1, b2)| (k, t.to_bits(), b1.to_bits(), b2.to_bits()))
        };
        prop_assert_eq!(bits(found), bits(expected));
        prop_assert_eq!(best.0, expected.map_or(ray.t_max, |h| h.1));
        let any = lanes.any() && lanes.any_hit(tris.len(), ray.t_max, &tri_ray, |k| lanes_in[k]);
        prop_assert_eq!(any, expected.is_some());
        Ok(expected.is_some())
    }

    fn p3(a: [f32; 3]) -> Point3 {
        Vec3::from_array(a)
    }

    fn coord(r: f32) -> impl Strategy<Value = [f32; 3]> {
        [-r..r, -r..r, -r..r]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        #[test]
        fn four_lanes_are_the_scalar_test_bit_for_bit(
            verts in prop::collection::vec([coord(2.0), coord(2.0), coord(2.0)], 1..=4),
            origin in coord(4.0),
            aim in 0usize..4,
            weights in [0.0f32..1.0, 0.0f32..1.0],
            t_max in prop::option::of(0.1f32..6.0),
        ) {
            let tris: Vec<[Point3; 3]> = verts.iter().map(|t| t.map(p3)).collect();
            // Aim at a vertex, an edge or inside of the first triangle (the cases where edge
            // functions are zero and the scalar test switches to double precision), or anywhere.
            let [a, b, c] = tris[0];
            let target = match aim {
                0 => a,
                1 => a + weights[0] * (b - a),
                2 => a + weights[0] * (b - a) + (1.0 - weights[0]) * weights[1] * (c - a),
                _ => Vec3::new(weights[0] * 4.0 - 2.0, weights[1] * 4.0 - 2.0, 0.0),
            };
            let dir = target - p3(origin);
            prop_assume!(dir.length() > 1e-3);
            let ray = Ray { origin: p3(origin), dir, t_max: t_max.unwrap_or(Float::INFINITY) };
            check(&ray, &tris)?;
        }
    }

    #[test]
    fn triangles_too_far_for_the_edge_functions_are_never_hit_at_nan() {
        // About 1e19 from the ray's origin, products of two sheared coordinates overflow: the
        // edge functions become infinities and NaNs, and so does `t`. Such a test once reported
        // hits at `t = NaN`, also of triangles the ray misses. Every answer, of the scalar test
        // and of the lanes alike, must be a miss or a hit at a finite `t` in range.
        let ray = Ray::new(Vec3::ZERO, Vec3::new(0.01, 0.02, 1.0));
        let tri_ray = TriangleRay::new(&ray);
        for s in [1e12, 1e18, 1e19, 3e19, 1e25, 1e30, 3e38] {
            let ahead = [p3([-s, -s, s]), p3([s, -s, s]), p3([0.0, s, s])];
            let aside = [
                p3([2.0 * s, 2.0 * s, s]),
                p3([3.0 * s, 2.0 * s, s]),
                p3([2.0 * s, 3.0 * s, s]),
            ];
            for (tri, through) in [(ahead, true), (aside, false)] {
                let [p0, p1, p2] = tri;
                let found = tri_ray.intersect(Float::INFINITY, p0, p1, p2);
                assert!(
                    found.is_none_or(|(t, ..)| t.is_finite() && t > 0.0 && through),
                    "scale {s:e}: {found:?}"
                );
                check(&ray, &[tri]).unwrap();
            }
        }
        // Where nothing overflows, the ray hits the triangle ahead of it.
        let [p0, p1, p2] = [
            p3([-1e12, -1e12, 1e12]),
            p3([1e12, -1e12, 1e12]),
            p3([0.0, 1e12, 1e12]),
        ];
        assert!(tri_ray.intersect(Float::INFINITY, p0, p1, p2).is_some());
    }

    #[test]
    fn shared_edges_and_vertices_of_a_fan_are_hit_as_the_scalar_test_hits_them() {
        // Four triangles around a common vertex at the origin, in the z = 1 plane; rays from the
        // origin of space through the shared vertex and the shared edges' midpoints.
        let ring = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
        let centre = Vec3::new(0.0, 0.0, 1.0);
        let at = |k: usize| Vec3::new(ring[k % 4][0], ring[k % 4][1], 1.0);
        let tris: Vec<[Point3; 3]> = (0..4).map(|k| [centre, at(k), at(k + 1)]).collect();
        let mut n_hits = 0;
        let mut targets = vec![centre];
        targets.extend((0..4).map(|k| 0.5 * (centre + at(k))));
        targets.extend((0..4).map(|k| 0.5 * (at(k) + at(k + 1))));
        for target in targets {
            let ray = Ray::new(Vec3::new(0.0, 0.0, 0.0), target);
            n_hits += check(&ray, &tris).unwrap() as usize;
        }
        // Watertight: every one of them hits.
        assert_eq!(n_hits, 9);
    }
}
