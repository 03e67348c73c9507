//! Perlin's improved gradient noise (K. Perlin, "Improving Noise", SIGGRAPH 2002), the noise the
//! 6.837 course supplied as `perlin_noise.C`, and its sum over octaves.
//!
//! [`noise`] is deterministic (a fixed permutation, no seed), continuous, zero at every integer
//! lattice point and bounded by 1 in magnitude. [`octave_noise`] is the course's
//! N(p) = Σ_{i<octaves} noise(2^i p) / 2^i.

use crate::math::{Float, Point3};

/// Perlin's reference permutation of 0..=255.
const PERMUTATION: [u8; 256] = [
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69,
    142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219,
    203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230,
    220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76,
    132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173,
    186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206,
    59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163,
    70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232,
    178, 185, 112, 104, 218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162,
    241, 81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204,
    176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141,
    128, 195, 78, 66, 215, 61, 156, 180,
];

#[inline]
fn perm(i: usize) -> usize {
    PERMUTATION[i & 255] as usize
}

#[inline]
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn lerp(t: f64, a: f64, b: f64) -> f64 {
    a + t * (b - a)
}

/// The dot product of one of Perlin's twelve edge gradients (chosen by `hash`) with (x, y, z).
#[inline]
fn grad(hash: usize, x: f64, y: f64, z: f64) -> f64 {
    let h = hash & 15;
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v })
}

/// Improved Perlin noise at `p`, in [−1, 1]. Computed in `f64` so that large coordinates keep
/// their fractional part.
pub fn noise(p: Point3) -> Float {
    let (x, y, z) = (p.x as f64, p.y as f64, p.z as f64);
    let (fx, fy, fz) = (x.floor(), y.floor(), z.floor());
    // The lattice wraps every 256 cells; rem_euclid keeps negative coordinates in range.
    let (xi, yi, zi) = (
        (fx as i64).rem_euclid(256) as usize,
        (fy as i64).rem_euclid(256) as usize,
        (fz as i64).rem_euclid(256) as usize,
    );
    let (x, y, z) = (x - fx, y - fy, z - fz);
    let (u, v, w) = (fade(x), fade(y), fade(z));
    let a = perm(xi) + yi;
    let aa = perm(a) + zi;
    let ab = perm(a + 1) + zi;
    let b = perm(xi + 1) + yi;
    let ba = perm(b) + zi;
    let bb = perm(b + 1) + zi;
    let value = lerp(
        w,
        lerp(
            v,
            lerp(u, grad(perm(aa), x, y, z), grad(perm(ba), x - 1.0, y, z)),
            lerp(
                u,
                grad(perm(ab), x, y - 1.0, z),
                grad(perm(bb), x - 1.0, y - 1.0, z),
            ),
        ),
        lerp(
            v,
            lerp(
                u,
                grad(perm(aa + 1), x, y, z - 1.0),
                grad(perm(ba + 1), x - 1.0, y, z - 1.0),
            ),
            lerp(
                u,
                grad(perm(ab + 1), x, y - 1.0, z - 1.0),
                grad(perm(bb + 1), x - 1.0, y - 1.0, z - 1.0),
            ),
        ),
    );
    value.clamp(-1.0, 1.0) as Float
}

/// The course's octave sum N(p) = Σ_{i<octaves} noise(2^i p) / 2^i, in (−2, 2).
pub fn octave_noise(p: Point3, octaves: u32) -> Float {
    let mut sum = 0.0;
    let mut scale = 1.0;
    for _ in 0..octaves {
        sum += noise(p * scale) / scale;
        scale *= 2.0;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    /// A small deterministic generator of test points, so the tests need no RNG crate.
    fn points(n: usize) -> impl Iterator<Item = Point3> {
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        (0..n).map(move |_| {
            let mut next = || {
                s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
                ((s >> 33) as f32 / (1u64 << 31) as f32) * 40.0 - 20.0
            };
            Point3::new(next(), next(), next())
        })
    }

    #[test]
    fn noise_is_bounded_and_uses_most_of_its_range() {
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for p in points(20_000) {
            let n = noise(p);
            assert!((-1.0..=1.0).contains(&n), "noise({p}) = {n}");
            lo = lo.min(n);
            hi = hi.max(n);
        }
        // Improved noise reaches about ±0.9 in practice; a broken gradient table stays near 0.
        assert!(lo < -0.6 && hi > 0.6, "range [{lo}, {hi}]");
    }

    #[test]
    fn noise_is_zero_on_the_lattice_and_deterministic() {
        for (x, y, z) in [(0, 0, 0), (3, -7, 12), (-255, 256, 1)] {
            assert_eq!(noise(Point3::new(x as f32, y as f32, z as f32)), 0.0);
        }
        let p = Point3::new(1.3, -2.7, 0.45);
        assert_eq!(noise(p), noise(p));
        assert_eq!(octave_noise(p, 4), octave_noise(p, 4));
    }

    #[test]
    fn noise_is_continuous() {
        // The gradients are bounded, so a step of 1e-3 changes the value by at most a few 1e-3.
        for p in points(2_000) {
            let q = p + Vec3::new(1e-3, -1e-3, 1e-3);
            assert!((noise(p) - noise(q)).abs() < 1e-2, "jump at {p}");
        }
    }

    #[test]
    fn octaves_add_halving_detail() {
        let p = Point3::new(0.3, 0.6, 0.9);
        let one = octave_noise(p, 1);
        assert_eq!(one, noise(p));
        let two = octave_noise(p, 2);
        assert!((two - one - noise(p * 2.0) / 2.0).abs() < 1e-6);
        for p in points(2_000) {
            assert!(octave_noise(p, 6).abs() < 2.0);
        }
    }
}
