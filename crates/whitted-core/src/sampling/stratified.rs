//! Stratified sampling: an n×n grid of strata over the pixel, one sample per stratum, at its
//! centre (`jitter = false`: the regular grid) or uniformly inside it (`jitter = true`).
//!
//! Sample `i` lies in stratum (i mod n, i div n), row-major from the top-left. Jittered positions
//! are clamped into their stratum after rounding to `f32`, so each stratum holds exactly one sample.

use super::rng::Pcg32;

/// Sample `sample_idx` of an `n`×`n` stratification; `rng` is the pixel's fresh generator.
#[inline]
pub fn sample(rng: Pcg32, n: u32, sample_idx: u32, jitter: bool) -> [f32; 2] {
    let (i, j) = (sample_idx % n, (sample_idx / n) % n);
    let [u, v] = if jitter {
        super::independent::sample(rng, sample_idx)
    } else {
        [0.5, 0.5]
    };
    [in_stratum(i, n, u), in_stratum(j, n, v)]
}

/// (k + u)/n rounded to `f32`, moved by an ulp if rounding pushed it out of [k/n, (k+1)/n).
/// The values are ≥ 0, so stepping the bit pattern steps to the neighbouring float.
fn in_stratum(k: u32, n: u32, u: f32) -> f32 {
    let exact = (k as f64 + u as f64) / n as f64;
    let mut x = exact as f32;
    let stratum = |x: f32| (x as f64 * n as f64).floor() as i64;
    while stratum(x) < k as i64 {
        x = f32::from_bits(x.to_bits() + 1);
    }
    while stratum(x) > k as i64 || x >= 1.0 {
        x = f32::from_bits(x.to_bits() - 1);
    }
    x
}
