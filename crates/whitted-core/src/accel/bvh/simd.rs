//! Run-time selection of a copy of the mesh queries compiled for AVX2 and FMA.
//!
//! The crate is compiled for baseline x86-64 (SSE2), so that one binary runs on any x86-64
//! machine. The mesh queries ([`Bvh::intersect_mesh`], [`Bvh::occluded_mesh`]) are compiled a
//! second time inside functions with `#[target_feature(enable = "avx2,fma")]`, where the same
//! `Vec4` code gets VEX-encoded three-operand instructions; [`intersect_mesh`] and
//! [`occluded_mesh`] call that copy when the CPU has both features (`is_x86_feature_detected!`,
//! which caches its answer) and the baseline copy otherwise, and on other architectures.
//!
//! Both copies give bit-identical answers: Rust never contracts a multiply and an add into a
//! fused multiply-add on its own, so enabling FMA changes no result (tested below).
//!
//! This module holds the crate's only `unsafe`: calling a `#[target_feature]` function is
//! unsafe because running it on a CPU without the feature is undefined behaviour, and each call
//! is preceded by the check that the CPU has it.
#![allow(unsafe_code)]

use super::Bvh;
use crate::math::Float;
use crate::ray::Ray;
use crate::shape::{Mesh, ShapeHit};

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn intersect_mesh(
        bvh: &Bvh,
        mesh: &Mesh,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, ShapeHit)> {
        bvh.intersect_mesh(mesh, ray, t_max)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn occluded_mesh(bvh: &Bvh, mesh: &Mesh, ray: &Ray) -> bool {
        bvh.occluded_mesh(mesh, ray)
    }

    /// Whether the CPU runs the functions above.
    #[inline]
    pub(super) fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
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
    if avx2::available() {
        // SAFETY: the CPU has AVX2 and FMA, checked just above.
        return unsafe { avx2::intersect_mesh(bvh, mesh, ray, t_max) };
    }
    bvh.intersect_mesh(mesh, ray, t_max)
}

/// [`Bvh::occluded_mesh`], in its AVX2 copy when the CPU has AVX2 and FMA.
#[inline]
pub fn occluded_mesh(bvh: &Bvh, mesh: &Mesh, ray: &Ray) -> bool {
    #[cfg(target_arch = "x86_64")]
    if avx2::available() {
        // SAFETY: the CPU has AVX2 and FMA, checked just above.
        return unsafe { avx2::occluded_mesh(bvh, mesh, ray) };
    }
    bvh.occluded_mesh(mesh, ray)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::Aabb;
    use crate::math::Vec3;

    #[test]
    fn both_copies_give_bit_identical_answers() {
        // A crumpled sheet of 20,000 triangles and rays from all around it; on a CPU without
        // AVX2 both sides run the baseline copy and the test checks nothing new.
        let n = 100u32;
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
        let bounds: Vec<Aabb> = (0..mesh.indices.len())
            .map(|i| mesh.triangle_bounds(i))
            .collect();
        let bvh = Bvh::build_mesh(&bounds, &mesh.indices);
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
            let found = intersect_mesh(&bvh, &mesh, &ray, ray.t_max);
            assert_eq!(
                bits(found),
                bits(bvh.intersect_mesh(&mesh, &ray, ray.t_max))
            );
            assert_eq!(
                occluded_mesh(&bvh, &mesh, &ray),
                bvh.occluded_mesh(&mesh, &ray)
            );
            n_hits += found.is_some() as usize;
            n_rays += 1;
        }
        assert!(n_hits * 2 > n_rays, "{n_hits} of {n_rays} hit");
    }
}
