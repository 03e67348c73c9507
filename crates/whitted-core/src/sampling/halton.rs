//! The 2-D Halton sequence (radical inverses in bases 2 and 3) with nested random digit
//! scrambling.
//!
//! The first 2ᵃ points have distinct x strata of width 2⁻ᵃ and the first 3ᵇ points distinct
//! y strata of width 3⁻ᵇ. The scrambling shifts each digit by a random amount that depends on the
//! pixel and on the digits before it (a restricted Owen scrambling), which keeps those properties
//! and removes the correlation between pixels.
//!
//! References: J. H. Halton (1964); A. B. Owen, "A randomized Halton algorithm in R" (2017).

use super::rng::mix_bits;

/// The largest `f32` below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Digits needed so that the last one weighs less than 2⁻²⁴, the resolution of an `f32` in [0, 1).
const fn digits_for(base: u32) -> u32 {
    match base {
        2 => 24,
        _ => 16,
    }
}

/// The scrambled radical inverse of `i` in `base`.
fn scrambled_radical_inverse(base: u32, mut i: u32, seed: u64) -> f32 {
    let inv_base = 1.0 / base as f64;
    let mut weight = inv_base;
    let mut value = 0.0f64;
    // The node of the digit tree reached so far: a hash of the seed and the digits read.
    let mut node = seed;
    for _ in 0..digits_for(base) {
        let digit = (i % base) as u64;
        i /= base;
        let shift = mix_bits(node) % base as u64;
        value += ((digit + shift) % base as u64) as f64 * weight;
        node = mix_bits(node ^ (digit + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        weight *= inv_base;
    }
    // The digits stop before 2⁻²⁴, so the value is below 1 − 2⁻²⁴ and survives rounding to f32
    // only if it is not rounded up; the min keeps it in [0, 1).
    (value as f32).min(ONE_MINUS_EPSILON)
}

/// Point `sample_idx` of the sequence scrambled by `scramble` (one 64-bit hash per pixel).
#[inline]
pub fn sample(scramble: u64, sample_idx: u32) -> [f32; 2] {
    [
        scrambled_radical_inverse(2, sample_idx, scramble),
        scrambled_radical_inverse(3, sample_idx, mix_bits(scramble ^ 3)),
    ]
}
