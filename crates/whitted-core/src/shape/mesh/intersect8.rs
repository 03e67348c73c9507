//! The watertight test of [`TriangleRay`] on eight lanes at once, on AVX's 256-bit vectors:
//! [`TriangleRay::intersect4_kz`] lane for lane. Each lane pairs a ray with a triangle
//! ([`lanes8_kz`]): one ray against eight triangles in the mesh queries' AVX2 copy
//! ([`TriangleRay::intersect8_kz`]), eight rays against one triangle in the packets
//! (`accel::bvh::packet`).
//!
//! Every lane does exactly the scalar test's operations in the same order, with no fused
//! multiply-adds and an exact division, so each lane's numbers are bit for bit those of
//! [`TriangleRay::intersect`], as the four-lane test's are (tested below against the scalar
//! test). A mesh tree's leaves hold up to eight triangles when the CPU has AVX2
//! ([`crate::accel::bvh::mesh_leaf_block`]): one such test costs about what the four-lane test
//! costs, and a tree with half as many leaves has fewer nodes to walk.
//!
//! The unsafe here: the intrinsics need AVX, which the callers' `#[target_feature]` functions
//! (and the tests, after asking the CPU) guarantee; the vertex reads are the caller's
//! (`vertex(k, v)`).
#![allow(unsafe_code)]

use super::TriangleRay;
use crate::math::{gamma, Float};
use std::arch::x86_64::*;

/// The per-lane results of [`TriangleRay::intersect8_kz`], as [`super::intersect4::Lanes4`]'s.
pub(crate) struct Lanes8 {
    /// Bit `k`: lane `k` passed the whole test against the starting `t_max`.
    pub(crate) hit: u32,
    /// Bit `k`: lane `k` is to be decided with the scalar test (an edge function was exactly
    /// zero).
    pub(crate) scalar: u32,
    pub(crate) t: __m256,
    pub(crate) b1: __m256,
    pub(crate) b2: __m256,
}

/// The vertices of eight triangles as columns: `cols[v][axis]` holds coordinate `axis` of vertex
/// `v` of the eight triangles, lane `k` for triangle `k`.
pub(crate) type Columns8 = [[__m256; 3]; 3];

/// The columns of the eight triangles whose vertex `v` of triangle `k` is `vertex(k, v)` (its x,
/// y, z in the first three floats; the fourth is ignored): triangles `k` and `k + 4` share a
/// 256-bit row, whose two 128-bit halves are transposed alike.
///
/// # Safety
///
/// The CPU has AVX, and `vertex` is safe to call for `k < 8`, `v < 3`.
#[inline(always)]
pub(crate) unsafe fn gather8(vertex: impl Fn(usize, usize) -> __m128) -> Columns8 {
    // SAFETY: the CPU has AVX, by this function's contract. (Macros, not closures, here and in
    // `lanes8_kz`: a closure is a function of its own, compiled without the caller's AVX, into
    // which no intrinsic inlines.)
    unsafe {
        macro_rules! column {
            ($v:expr) => {{
                macro_rules! row {
                    ($k:expr) => {
                        _mm256_insertf128_ps::<1>(
                            _mm256_castps128_ps256(vertex($k, $v)),
                            vertex($k + 4, $v),
                        )
                    };
                }
                let (r0, r1, r2, r3) = (row!(0), row!(1), row!(2), row!(3));
                let t0 = _mm256_unpacklo_ps(r0, r1); // x0 x1 y0 y1
                let t1 = _mm256_unpacklo_ps(r2, r3); // x2 x3 y2 y3
                let t2 = _mm256_unpackhi_ps(r0, r1); // z0 z1 w0 w1
                let t3 = _mm256_unpackhi_ps(r2, r3); // z2 z3 w2 w3
                [
                    _mm256_shuffle_ps::<0x44>(t0, t1),
                    _mm256_shuffle_ps::<0xEE>(t0, t1),
                    _mm256_shuffle_ps::<0x44>(t2, t3),
                ]
            }};
        }
        [column!(0), column!(1), column!(2)]
    }
}

impl TriangleRay {
    /// The eight triangles whose vertex `v` of triangle `k` is `vertex(k, v)` (as for
    /// [`gather8`]), against `t_max`, for a ray whose largest direction component is on axis
    /// `KZ`.
    ///
    /// # Safety
    ///
    /// The CPU has AVX, and `vertex` is safe to call for `k < 8`, `v < 3`.
    #[inline(always)]
    pub(crate) unsafe fn intersect8_kz<const KZ: usize>(
        &self,
        t_max: Float,
        vertex: impl Fn(usize, usize) -> __m128,
    ) -> Lanes8 {
        debug_assert_eq!(self.kz(), KZ);
        // SAFETY: the CPU has AVX, by this function's contract.
        unsafe {
            let splat = _mm256_set1_ps;
            let ray = Ray8 {
                origin: [
                    splat(self.origin.x),
                    splat(self.origin.y),
                    splat(self.origin.z),
                ],
                shear: [
                    splat(self.shear.x),
                    splat(self.shear.y),
                    splat(self.shear.z),
                ],
                t_max: splat(t_max),
            };
            lanes8_kz::<KZ, true>(&ray, &gather8(vertex), 0xff)
        }
    }
}

/// The [`TriangleRay`] numbers of the rays on eight lanes: their origins (world axes), their
/// shears `(sx, sy, sz)` and their bounds. One ray splat over the lanes (against eight
/// triangles), or eight rays of a packet (against one triangle splat over the lanes).
pub(crate) struct Ray8 {
    pub(crate) origin: [__m256; 3],
    pub(crate) shear: [__m256; 3],
    pub(crate) t_max: __m256,
}

/// The watertight test of lane `k` of `ray` against lane `k` of `cols` on each of the eight
/// lanes, for rays whose largest direction component is on axis `KZ`; see the module docs.
/// Only the lanes of the mask `lanes` count: they decide the early exits, and the masks of the
/// result hold no other lane. With `SIGN_EXIT` the test also leaves when every lane's triangle
/// lies behind its ray or beyond its bound, before the error bound on `t`; the packets of camera
/// rays, which seldom meet such triangles, go without it (with it they ran 5–11% slower).
///
/// # Safety
///
/// The CPU has AVX.
#[inline(always)]
pub(crate) unsafe fn lanes8_kz<const KZ: usize, const SIGN_EXIT: bool>(
    ray: &Ray8,
    cols: &Columns8,
    lanes: u32,
) -> Lanes8 {
    // SAFETY: the CPU has AVX, by this function's contract.
    unsafe {
        let o = &ray.origin;
        // Vertex `v` relative to the ray's origin, kx and ky following kz cyclically, as
        // `TriangleRay::new` chooses them.
        macro_rules! relative {
            ($v:expr) => {{
                let c = &cols[$v];
                let (kx, ky) = ((KZ + 1) % 3, (KZ + 2) % 3);
                (
                    _mm256_sub_ps(c[kx], o[kx]),
                    _mm256_sub_ps(c[ky], o[ky]),
                    _mm256_sub_ps(c[KZ], o[KZ]),
                )
            }};
        }
        let [sx, sy, sz] = ray.shear;
        let (add, sub, mul) = (_mm256_add_ps, _mm256_sub_ps, _mm256_mul_ps);
        let (p0x, p0y, p0z) = relative!(0);
        let (p1x, p1y, p1z) = relative!(1);
        let (p2x, p2y, p2z) = relative!(2);
        let p0x = add(p0x, mul(sx, p0z));
        let p0y = add(p0y, mul(sy, p0z));
        let p1x = add(p1x, mul(sx, p1z));
        let p1y = add(p1y, mul(sy, p1z));
        let p2x = add(p2x, mul(sx, p2z));
        let p2y = add(p2y, mul(sy, p2z));

        let e0 = sub(mul(p1x, p2y), mul(p1y, p2x));
        let e1 = sub(mul(p2x, p0y), mul(p2y, p0x));
        let e2 = sub(mul(p0x, p1y), mul(p0y, p1x));
        let zero = _mm256_setzero_ps();
        let (or, and) = (_mm256_or_ps, _mm256_and_ps);
        let eq = _mm256_cmp_ps::<_CMP_EQ_OQ>;
        let lt = _mm256_cmp_ps::<_CMP_LT_OQ>;
        let le = _mm256_cmp_ps::<_CMP_LE_OQ>;
        let scalar = or(or(eq(e0, zero), eq(e1, zero)), eq(e2, zero));
        let any_neg = or(or(lt(e0, zero), lt(e1, zero)), lt(e2, zero));
        let any_pos = or(or(lt(zero, e0), lt(zero, e1)), lt(zero, e2));
        let det = add(add(e0, e1), e2);
        // As in the four-lane test: most groups are missed by every lane's edge tests.
        let edge_reject = or(and(any_neg, any_pos), eq(det, zero));
        let scalar_mask = _mm256_movemask_ps(scalar) as u32 & lanes;
        if (scalar_mask | !_mm256_movemask_ps(edge_reject) as u32) & lanes == 0 {
            return Lanes8::NONE;
        }
        let p0z = mul(p0z, sz);
        let p1z = mul(p1z, sz);
        let p2z = mul(p2z, sz);
        let t_scaled = add(add(mul(e0, p0z), mul(e1, p1z)), mul(e2, p2z));
        let t_max_v = ray.t_max;
        let t_max_det = mul(t_max_v, det);
        let neg_reject = and(
            lt(det, zero),
            or(le(zero, t_scaled), lt(t_scaled, t_max_det)),
        );
        let pos_reject = and(
            lt(zero, det),
            or(le(t_scaled, zero), lt(t_max_det, t_scaled)),
        );
        let sign_reject = or(or(edge_reject, neg_reject), pos_reject);
        let sign_mask = _mm256_movemask_ps(sign_reject) as u32;
        if SIGN_EXIT && (scalar_mask | !sign_mask) & lanes == 0 {
            return Lanes8::NONE;
        }
        let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
        let (b1, b2) = (mul(e1, inv_det), mul(e2, inv_det));
        let t = mul(t_scaled, inv_det);

        // `abs` as glam's: the sign bit cleared.
        let sign = _mm256_set1_ps(-0.0);
        macro_rules! abs {
            ($a:expr) => {
                _mm256_andnot_ps(sign, $a)
            };
        }
        // `a.abs().max(b.abs().max(c.abs()))`, with the operands in `maxps`'s order.
        macro_rules! max3 {
            ($a:expr, $b:expr, $c:expr) => {
                _mm256_max_ps(abs!($a), _mm256_max_ps(abs!($b), abs!($c)))
            };
        }
        let splat = _mm256_set1_ps;
        let max_zt = max3!(p0z, p1z, p2z);
        let delta_z = mul(splat(gamma(3)), max_zt);
        let max_xt = max3!(p0x, p1x, p2x);
        let max_yt = max3!(p0y, p1y, p2y);
        let delta_x = mul(splat(gamma(5)), add(max_xt, max_zt));
        let delta_y = mul(splat(gamma(5)), add(max_yt, max_zt));
        let delta_e = mul(
            splat(2.0),
            add(
                add(
                    mul(mul(splat(gamma(2)), max_xt), max_yt),
                    mul(delta_y, max_xt),
                ),
                mul(delta_x, max_yt),
            ),
        );
        let max_e = max3!(e0, e1, e2);
        let delta_t = mul(
            mul(
                splat(3.0),
                add(
                    add(
                        mul(mul(splat(gamma(3)), max_e), max_zt),
                        mul(delta_e, max_zt),
                    ),
                    mul(delta_z, max_e),
                ),
            ),
            abs!(inv_det),
        );
        // The scalar test's `t > delta_t && t < t_max`, which a NaN fails.
        let t_within = and(lt(delta_t, t), lt(t, t_max_v));
        let within_mask = _mm256_movemask_ps(t_within) as u32;
        Lanes8 {
            hit: within_mask & !(sign_mask | scalar_mask) & lanes,
            scalar: scalar_mask,
            t,
            b1,
            b2,
        }
    }
}

impl Lanes8 {
    /// No lane hits and none is left to the scalar test.
    // SAFETY (of the zeroed vectors): all-zero bits are a valid `__m256`.
    #[allow(unsafe_code)]
    const NONE: Lanes8 = Lanes8 {
        hit: 0,
        scalar: 0,
        t: unsafe { std::mem::zeroed() },
        b1: unsafe { std::mem::zeroed() },
        b2: unsafe { std::mem::zeroed() },
    };

    /// Whether any lane might hit: false means none of the eight does, without further work.
    #[inline(always)]
    pub(crate) fn any(&self) -> bool {
        (self.hit | self.scalar) != 0
    }

    /// The mask of the lanes whose `t` is at most `t_best` (NaN lanes are not).
    ///
    /// # Safety
    ///
    /// The CPU has AVX.
    #[inline(always)]
    pub(crate) unsafe fn within(&self, t_best: Float) -> u32 {
        // SAFETY: by this function's contract.
        unsafe {
            let le = _mm256_cmp_ps::<_CMP_LE_OQ>(self.t, _mm256_set1_ps(t_best));
            _mm256_movemask_ps(le) as u32
        }
    }

    /// The lanes' `t`, `b1` and `b2`.
    #[inline(always)]
    pub(crate) fn values(&self) -> ([Float; 8], [Float; 8], [Float; 8]) {
        // SAFETY: a `__m256` and `[f32; 8]` have the same size, and every bit pattern is valid
        // for both.
        unsafe {
            (
                std::mem::transmute::<__m256, [Float; 8]>(self.t),
                std::mem::transmute::<__m256, [Float; 8]>(self.b1),
                std::mem::transmute::<__m256, [Float; 8]>(self.b2),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::intersect4::{any_hit_of_lanes, closest_of_lanes, pad_lane};
    use super::*;
    use crate::math::{Point3, Vec3};
    use crate::ray::Ray;
    use proptest::prelude::*;

    /// The eight lanes against the scalar test of each triangle, bit for bit, for `tris` (one
    /// to eight) padded by [`pad_lane`]; returns whether the ray hits one.
    fn check(ray: &Ray, tris: &[[Point3; 3]]) -> Result<bool, TestCaseError> {
        let tri_ray = TriangleRay::new(ray);
        let n = tris.len();
        let vertex = |k: usize, v: usize| -> __m128 { tris[pad_lane(k, n)][v].into() };
        // SAFETY: the caller has checked that the CPU has AVX2.
        let lanes = unsafe {
            match tri_ray.kz() {
                0 => tri_ray.intersect8_kz::<0>(ray.t_max, vertex),
                1 => tri_ray.intersect8_kz::<1>(ray.t_max, vertex),
                _ => tri_ray.intersect8_kz::<2>(ray.t_max, vertex),
            }
        };
        let valid = (1u32 << n) - 1;
        let decide = |k: usize| {
            let [p0, p1, p2] = tris[k];
            tri_ray.intersect(ray.t_max, p0, p1, p2)
        };
        for k in 0..n {
            // Every lane the test does not leave to the scalar test has the scalar test's
            // answer, to the bit.
            if lanes.scalar & (1 << k) != 0 {
                continue;
            }
            let (t, b1, b2) = lanes.values();
            let lane = (lanes.hit & (1 << k) != 0).then(|| (t[k], b1[k], b2[k]));
            let bits = |h: Option<(Float, Float, Float)>| {
                h.map(|(t, b1, b2)| (t.to_bits(), b1.to_bits(), b2.to_bits()))
            };
            prop_assert_eq!(bits(lane), bits(decide(k)), "lane {}", k);
        }
        // The closest of the lanes is the closest of the scalar tests, ties to the first.
        let mut expected: Option<(usize, Float)> = None;
        for k in 0..n {
            if let Some((t, ..)) = decide(k) {
                if expected.is_none_or(|(_, te)| t < te) {
                    expected = Some((k, t));
                }
            }
        }
        let mut best = (ray.t_max, u32::MAX);
        let (t, b1, b2) = lanes.values();
        let found = if lanes.any() {
            closest_of_lanes(
                lanes.hit,
                lanes.scalar,
                (&t, &b1, &b2),
                valid,
                &mut best,
                decide,
                |k| k as u32,
            )
        } else {
            None
        };
        prop_assert_eq!(
            found.map(|f| (f.0, f.1.to_bits())),
            expected.map(|e| (e.0, e.1.to_bits()))
        );
        let any = lanes.any()
            && any_hit_of_lanes(lanes.hit, lanes.scalar, valid, |k| decide(k).is_some());
        prop_assert_eq!(any, expected.is_some());
        Ok(expected.is_some())
    }

    fn coord(r: f32) -> impl Strategy<Value = [f32; 3]> {
        [-r..r, -r..r, -r..r]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        #[test]
        fn eight_lanes_are_the_scalar_test_bit_for_bit(
            verts in prop::collection::vec([coord(2.0), coord(2.0), coord(2.0)], 1..=8),
            origin in coord(4.0),
            aim in 0usize..4,
            weights in [0.0f32..1.0, 0.0f32..1.0],
            t_max in prop::option::of(0.1f32..6.0),
        ) {
            if !std::arch::is_x86_feature_detected!("avx2") {
                // Nothing to test: the eight-lane test runs only on a CPU with AVX2.
                return Ok(());
            }
            let tris: Vec<[Point3; 3]> =
                verts.iter().map(|t| t.map(Vec3::from_array)).collect();
            // As for the four-lane test: at a vertex, an edge or inside of the first triangle
            // (where edge functions are zero and the scalar test switches to double
            // precision), or anywhere.
            let [a, b, c] = tris[0];
            let target = match aim {
                0 => a,
                1 => a + weights[0] * (b - a),
                2 => a + weights[0] * (b - a) + (1.0 - weights[0]) * weights[1] * (c - a),
                _ => Vec3::new(weights[0] * 4.0 - 2.0, weights[1] * 4.0 - 2.0, 0.0),
            };
            let origin = Vec3::from_array(origin);
            let dir = target - origin;
            prop_assume!(dir.length() > 1e-3);
            let ray = Ray { origin, dir, t_max: t_max.unwrap_or(Float::INFINITY) };
            check(&ray, &tris)?;
        }
    }

    #[test]
    fn rays_through_shared_edges_and_vertices_hit_as_the_scalar_test_does() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // Eight triangles around a common vertex in the z = 1 plane; rays from the origin
        // through the shared vertex and the shared edges' midpoints. Watertight: all hit.
        let ring: Vec<Vec3> = (0..8)
            .map(|k| {
                let a = k as Float * std::f32::consts::FRAC_PI_4;
                Vec3::new(a.cos(), a.sin(), 1.0)
            })
            .collect();
        let centre = Vec3::new(0.0, 0.0, 1.0);
        let tris: Vec<[Point3; 3]> = (0..8)
            .map(|k| [centre, ring[k], ring[(k + 1) % 8]])
            .collect();
        let mut targets = vec![centre];
        targets.extend((0..8).map(|k| 0.5 * (centre + ring[k])));
        let mut n_hits = 0;
        for target in targets {
            let ray = Ray::new(Vec3::ZERO, target);
            n_hits += check(&ray, &tris).unwrap() as usize;
        }
        assert_eq!(n_hits, 9);
    }
}
