//! Randomness that is a pure function of its inputs: a PCG32 generator that can jump ahead, and
//! the hashes that seed it.
//!
//! Every random number in a render comes from a [`Pcg32`] whose sequence is chosen by a hash of
//! (seed, pixel) and which is advanced to the sample index, as pbrt-v4's `StratifiedSampler` does
//! (`src/pbrt/samplers.h`). So sample `i` of pixel `p` has the same value whichever thread, tile or
//! order asks for it.
//!
//! References: M. E. O'Neill, "PCG: A Family of Simple Fast Space-Efficient Statistically Good
//! Algorithms for Random Number Generation" (2014), for the generator and its `advance`;
//! F. Brown, "Random Number Generation with Arbitrary Strides" (1994), for the jump.

/// The PCG32 LCG multiplier.
const PCG_MULTIPLIER: u64 = 0x5851_f42d_4c95_7f2d;

/// PCG32 (XSH-RR, 64-bit state, 32-bit output) with selectable sequence and O(log n) jump-ahead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pcg32 {
    state: u64,
    inc: u64,
}

impl Pcg32 {
    /// Generator number `sequence` (one of 2⁶³ independent streams), started from `seed`.
    pub fn new(sequence: u64, seed: u64) -> Pcg32 {
        let mut rng = Pcg32 {
            state: 0,
            inc: (sequence << 1) | 1,
        };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(seed);
        rng.next_u32();
        rng
    }

    /// The next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULTIPLIER).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        xorshifted.rotate_right((old >> 59) as u32)
    }

    /// A uniform number in [0, 1) with 24 random bits, so that it is exact in `f32` and never 1.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Skips `delta` outputs, as if [`Pcg32::next_u32`] had been called `delta` times.
    pub fn advance(&mut self, mut delta: u64) {
        let (mut cur_mult, mut cur_plus) = (PCG_MULTIPLIER, self.inc);
        let (mut acc_mult, mut acc_plus) = (1u64, 0u64);
        while delta > 0 {
            if delta & 1 == 1 {
                acc_mult = acc_mult.wrapping_mul(cur_mult);
                acc_plus = acc_plus.wrapping_mul(cur_mult).wrapping_add(cur_plus);
            }
            cur_plus = cur_mult.wrapping_add(1).wrapping_mul(cur_plus);
            cur_mult = cur_mult.wrapping_mul(cur_mult);
            delta >>= 1;
        }
        self.state = acc_mult.wrapping_mul(self.state).wrapping_add(acc_plus);
    }
}

/// The SplitMix64 finaliser: a bijection of `u64` whose every output bit depends on every input
/// bit.
#[inline]
pub fn mix_bits(mut v: u64) -> u64 {
    v ^= v >> 31;
    v = v.wrapping_mul(0x7fb5_d329_728e_a185);
    v ^= v >> 27;
    v = v.wrapping_mul(0x81da_def4_bc2d_d44d);
    v ^= v >> 33;
    v
}

/// A hash of several words, order-sensitive.
#[inline]
pub fn hash(words: &[u64]) -> u64 {
    words.iter().fold(0x9e37_79b9_7f4a_7c15, |h, &w| {
        mix_bits(h ^ mix_bits(w.wrapping_add(0x632b_e59b_d9b4_e019)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advance_equals_stepping() {
        let start = Pcg32::new(hash(&[1, 2, 3]), 42);
        for delta in [0u64, 1, 2, 7, 64, 1000] {
            let mut stepped = start;
            for _ in 0..delta {
                stepped.next_u32();
            }
            let mut jumped = start;
            jumped.advance(delta);
            assert_eq!(stepped, jumped, "delta {delta}");
        }
    }

    #[test]
    fn sequences_differ_and_outputs_look_uniform() {
        let mut a = Pcg32::new(0, 7);
        let mut b = Pcg32::new(1, 7);
        let same = (0..1000).filter(|_| a.next_u32() == b.next_u32()).count();
        assert_eq!(same, 0);
        // Mean of 100 000 uniforms: standard error 0.29/√1e5 ≈ 0.0009; 5 sigma is 0.0046.
        let mut rng = Pcg32::new(3, 9);
        let n = 100_000;
        let mean = (0..n).map(|_| rng.next_f32() as f64).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.0046, "mean {mean}");
    }
}
