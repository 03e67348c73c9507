//! Scalar and vector types, floating-point error bounds, and the robust ray-origin offset.
//!
//! Everything renders in `f32` ([`Float`]). A ray spawned from a surface must start on the correct
//! side of that surface, or it re-hits it and draws "acne". A fixed epsilon cannot do that at every
//! scale (it is too big for a scene a millimetre wide and too small for one ten kilometres wide),
//! so every intersection routine returns a conservative bound on the rounding error of the hit
//! point it computed, and [`offset_ray_origin`] pushes the origin out of that error box along the
//! geometric normal, exactly as pbrt-v4 does (Pharr, Jakob and Humphreys, *Physically Based
//! Rendering*, 4th ed., §6.8 "Managing Rounding Error").

pub mod transform;

pub use transform::Transform;

/// The scalar type of the renderer.
pub type Float = f32;
/// A 3-vector (directions, normals, offsets).
///
/// glam's 16-byte aligned `Vec3A`, so that vector arithmetic is one SSE instruction rather than
/// three scalar ones: on the classic scene this saves 14% of the instructions (callgrind) and more
/// of the time. It costs 4 bytes per stored vector.
pub type Vec3 = glam::Vec3A;
/// A point in 3-space (same representation as [`Vec3`]; the name documents intent).
pub type Point3 = glam::Vec3A;

/// Half of the distance between 1 and the next float: the unit roundoff of `f32`.
pub const MACHINE_EPSILON: Float = Float::EPSILON * 0.5;

/// The conservative bound γ(n) = nε / (1 − nε) on the relative error of n chained floating-point
/// operations (Higham, *Accuracy and Stability of Numerical Algorithms*, §3.1).
#[inline]
pub fn gamma(n: u32) -> Float {
    let n_eps = n as Float * MACHINE_EPSILON;
    n_eps / (1.0 - n_eps)
}

/// The smallest float greater than `v` (identity for +∞ and NaN).
#[inline]
pub fn next_float_up(v: Float) -> Float {
    if v.is_infinite() && v > 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    Float::from_bits(bits)
}

/// The largest float less than `v` (identity for −∞ and NaN).
#[inline]
pub fn next_float_down(v: Float) -> Float {
    if v.is_infinite() && v < 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    Float::from_bits(bits)
}

/// Moves a surface point `p`, whose computed position is within `p_error` (per component,
/// absolute) of the true surface, off the surface along the geometric normal `ng`, to the side
/// that `w` points to. The result is guaranteed to lie outside the error box, so a ray leaving
/// from it in direction `w` cannot re-intersect the surface it started on because of rounding.
///
/// The offset is the extent of the error box along the normal, |ng|·p_error (pbrt-v4's
/// `OffsetRayOrigin`), plus a margin of a few units of roundoff of |p| that covers the rounding of
/// the addition itself. pbrt covers that rounding with a `NextFloatUp`/`Down` per component
/// instead; the margin does the same job without the data-dependent branches, which measured
/// 10% of a render's time. Both are proportional to the magnitudes involved, so the offset is
/// scale-aware: it shrinks and grows with the scene.
#[inline]
pub fn offset_ray_origin(p: Point3, p_error: Vec3, ng: Vec3, w: Vec3) -> Point3 {
    let an = ng.abs();
    let d = an.dot(p_error);
    // Each component of p + offset is rounded by at most ε·|p_i + offset_i| ≤ ε·(|p_i| + d);
    // along the normal that moves the point back by at most ε·(|ng|·|p| + d·Σ|n_i|) < ε·(|ng|·|p| + 2d).
    let margin = 4.0 * MACHINE_EPSILON * (an.dot(p.abs()) + 2.0 * d);
    let offset = (d + margin) * ng;
    if w.dot(ng) < 0.0 {
        p - offset
    } else {
        p + offset
    }
}

/// ⌊x⌋ as an integer, without a call into libm.
///
/// Rust's `f32::floor` compiles to a library call on baseline x86-64 (which lacks SSE4.1's
/// `roundss`), and the checkerboard and film call it for every hit and sample; this is a cast and
/// a compare. Exact for every finite `x` (beyond 2²³ floats are integers already); saturates at
/// the ends of `i64`, and NaN gives 0.
#[inline]
pub fn floor_i64(x: f32) -> i64 {
    let i = x as i64;
    i - ((i as f32) > x) as i64
}

/// ⌊x⌋ as a float, for `|x| < 2⁶³`; see [`floor_i64`].
#[inline]
pub fn floor(x: f32) -> f32 {
    floor_i64(x) as f32
}

/// Builds an orthonormal basis (t, b) perpendicular to the unit vector `n`
/// (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 2017).
#[inline]
pub fn coordinate_system(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0_f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Whether every component of `v` is finite.
#[inline]
pub fn is_finite3(v: Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn next_float_steps_by_one_ulp() {
        for v in [0.0_f32, -0.0, 1.0, -1.0, 1e-30, 3.5e7, -2.0e-3] {
            let up = next_float_up(v);
            let down = next_float_down(v);
            assert!(up > v && down < v, "{v}: {down} < {v} < {up}");
            assert_eq!(next_float_down(up), if v == -0.0 { 0.0 } else { v });
        }
    }

    #[test]
    fn offset_leaves_the_error_box_on_the_side_of_w() {
        let p = Point3::new(1.0e4, -3.0, 2.5);
        let err = Vec3::splat(0.01);
        let n = Vec3::new(0.0, 1.0, 0.0);
        let up = offset_ray_origin(p, err, n, Vec3::new(0.3, 0.5, 0.0));
        let down = offset_ray_origin(p, err, n, Vec3::new(0.3, -0.5, 0.0));
        assert!(up.y > p.y + 0.01 && down.y < p.y - 0.01);
    }

    #[test]
    fn floor_agrees_with_the_standard_library() {
        let values = [
            0.0f32,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999_999_8,
            -2.999_999_8,
            1e7 + 0.5,
            -1e7 - 0.5,
            8_388_609.0,
            -3.0e9,
            1e-30,
            -1e-30,
        ];
        for v in values {
            assert_eq!(floor(v), v.floor(), "floor({v})");
            assert_eq!(floor_i64(v), v.floor() as i64, "floor_i64({v})");
        }
        for i in -2000..2000 {
            let v = i as f32 * 0.37;
            assert_eq!(floor(v), v.floor(), "floor({v})");
        }
        assert_eq!(floor_i64(f32::NAN), 0);
    }

    #[test]
    fn coordinate_system_is_orthonormal() {
        for n in [
            Vec3::X,
            Vec3::Y,
            -Vec3::Z,
            Vec3::new(1.0, 2.0, -3.0).normalize(),
        ] {
            let (t, b) = coordinate_system(n);
            for (a, c) in [(t, b), (t, n), (b, n)] {
                assert!(a.dot(c).abs() < 1e-6);
            }
            assert!((t.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
        }
    }
}
