//! Uniform random sampling: each sample position is independent and uniform over the pixel.

use super::rng::Pcg32;

/// Sample `sample_idx` of the pixel whose generator is `rng` (fresh for the pixel, not yet
/// advanced): two uniforms from the generator advanced by two per sample.
#[inline]
pub fn sample(mut rng: Pcg32, sample_idx: u32) -> [f32; 2] {
    rng.advance(2 * sample_idx as u64);
    [rng.next_f32(), rng.next_f32()]
}
