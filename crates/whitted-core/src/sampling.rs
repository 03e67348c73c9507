//! Where in a pixel the camera rays go: the sample patterns.
//!
//! A [`PixelSampler`] is a [`SamplerKind`] and a sample count. Its [`PixelSampler::sample`] gives
//! the position of sample `sample_idx` of pixel `(x, y)` as an offset in [0, 1)² from the pixel's
//! top-left corner, and that position is a pure function of (seed, pixel, sample index): the
//! pattern is seeded from a hash of (seed, pixel) and advanced by the sample index, after pbrt-v4's
//! `StratifiedSampler` (`src/pbrt/samplers.h`). No state is carried between samples, so threads,
//! tiles and the order of work cannot change a sample.
//!
//! | kind       | positions                                               | counts allowed |
//! |------------|---------------------------------------------------------|----------------|
//! | `center`   | the pixel centre                                        | 1              |
//! | `grid`     | centres of an n×n grid of strata (the lecture's regular supersampling) | n² |
//! | `random`   | independent uniform positions                           | any            |
//! | `jittered` | one uniform position in each stratum of an n×n grid     | n²             |
//! | `halton`   | Halton (bases 2, 3), nested random digit scrambling per pixel | any      |
//! | `sobol`    | Sobol (0,2)-sequence, Owen-scrambled per pixel; best at powers of 2 | any |
//!
//! ```toml
//! [render]
//! sampler = "jittered"   # center | grid | random | jittered | halton | sobol
//! spp = 16               # samples per pixel; grid and jittered need a square number
//! ```

pub mod halton;
pub mod independent;
pub mod rng;
pub mod sobol;
pub mod stratified;

use rng::{hash, Pcg32};

/// Most samples per pixel accepted, so that a typo cannot ask for a week of rendering.
pub const MAX_SAMPLES_PER_PIXEL: u32 = 1 << 16;

/// The sample patterns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// One sample at the pixel centre.
    #[default]
    Center,
    /// Regular n×n grid of stratum centres.
    Grid,
    /// Independent uniform samples.
    Random,
    /// One uniform sample per stratum of an n×n grid.
    Jittered,
    /// Scrambled Halton sequence.
    Halton,
    /// Owen-scrambled Sobol sequence.
    Sobol,
}

impl SamplerKind {
    /// Every kind, in the order of the docs.
    pub const ALL: [SamplerKind; 6] = [
        SamplerKind::Center,
        SamplerKind::Grid,
        SamplerKind::Random,
        SamplerKind::Jittered,
        SamplerKind::Halton,
        SamplerKind::Sobol,
    ];

    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Center => "center",
            SamplerKind::Grid => "grid",
            SamplerKind::Random => "random",
            SamplerKind::Jittered => "jittered",
            SamplerKind::Halton => "halton",
            SamplerKind::Sobol => "sobol",
        }
    }

    /// The kind called `name` (see [`SamplerKind::name`]).
    pub fn from_name(name: &str) -> Option<SamplerKind> {
        SamplerKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// A sample pattern and how many samples each pixel gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PixelSampler {
    /// The pattern.
    pub kind: SamplerKind,
    /// Samples per pixel.
    pub n_samples: u32,
}

impl Default for PixelSampler {
    fn default() -> Self {
        PixelSampler::CENTER
    }
}

impl PixelSampler {
    /// One ray through each pixel centre.
    pub const CENTER: PixelSampler = PixelSampler {
        kind: SamplerKind::Center,
        n_samples: 1,
    };

    /// A checked sampler: `n_samples` ≥ 1, a square for grid and jittered, 1 for centre.
    pub fn new(kind: SamplerKind, n_samples: u32) -> Result<PixelSampler, String> {
        let s = PixelSampler { kind, n_samples };
        s.validate()?;
        Ok(s)
    }

    /// Checks the count against the kind, returning a sentence about what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.n_samples;
        if n == 0 || n > MAX_SAMPLES_PER_PIXEL {
            return Err(format!(
                "samples per pixel must be between 1 and {MAX_SAMPLES_PER_PIXEL}, found {n}"
            ));
        }
        match self.kind {
            SamplerKind::Center if n != 1 => Err(format!(
                "the center sampler takes exactly 1 sample per pixel, found {n} \
                 (use grid, jittered, random, halton or sobol for more)"
            )),
            SamplerKind::Grid | SamplerKind::Jittered if self.strata_per_side().pow(2) != n => {
                Err(format!(
                    "the {} sampler needs a square number of samples per pixel (1, 4, 9, 16, …), found {n}",
                    self.kind.name()
                ))
            }
            _ => Ok(()),
        }
    }

    /// Strata along each side for grid and jittered (⌊√n⌋); 1 for the others.
    pub fn strata_per_side(&self) -> u32 {
        match self.kind {
            SamplerKind::Grid | SamplerKind::Jittered => {
                let mut k = (self.n_samples as f64).sqrt() as u32;
                while (k + 1) * (k + 1) <= self.n_samples {
                    k += 1;
                }
                while k * k > self.n_samples {
                    k -= 1;
                }
                k.max(1)
            }
            _ => 1,
        }
    }

    /// Position of sample `sample_idx` of pixel `(x, y)` under `seed`, as an offset in [0, 1)²
    /// from the pixel's top-left corner (y grows downwards, as on the film).
    pub fn sample(&self, seed: u64, x: u32, y: u32, sample_idx: u32) -> [f32; 2] {
        let pixel_hash = hash(&[seed, x as u64, y as u64, self.kind as u64]);
        let rng = || Pcg32::new(pixel_hash, rng::mix_bits(seed));
        match self.kind {
            SamplerKind::Center => [0.5, 0.5],
            SamplerKind::Grid => {
                stratified::sample(rng(), self.strata_per_side(), sample_idx, false)
            }
            SamplerKind::Jittered => {
                stratified::sample(rng(), self.strata_per_side(), sample_idx, true)
            }
            SamplerKind::Random => independent::sample(rng(), sample_idx),
            SamplerKind::Halton => halton::sample(pixel_hash, sample_idx),
            SamplerKind::Sobol => sobol::sample(pixel_hash, sample_idx),
        }
    }

    /// All sample positions of pixel `(x, y)`, in sample order.
    pub fn pixel_samples(&self, seed: u64, x: u32, y: u32) -> Vec<[f32; 2]> {
        (0..self.n_samples)
            .map(|i| self.sample(seed, x, y, i))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sampler(kind: SamplerKind, n: u32) -> PixelSampler {
        PixelSampler::new(kind, n).unwrap()
    }

    #[test]
    fn every_sample_lies_in_the_pixel_and_depends_only_on_seed_pixel_and_index() {
        for kind in SamplerKind::ALL {
            let n = if kind == SamplerKind::Center { 1 } else { 16 };
            let s = sampler(kind, n);
            for (x, y) in [(0, 0), (5, 9), (1000, 3)] {
                let forwards = s.pixel_samples(7, x, y);
                let mut backwards: Vec<_> = (0..n).rev().map(|i| s.sample(7, x, y, i)).collect();
                backwards.reverse();
                assert_eq!(forwards, backwards, "{kind:?}: order changed a sample");
                for p in forwards {
                    assert!(p.iter().all(|&c| (0.0..1.0).contains(&c)), "{kind:?} {p:?}");
                }
            }
        }
    }

    #[test]
    fn jittered_puts_exactly_one_sample_in_each_stratum() {
        for n in [1u32, 2, 3, 4, 5, 7, 8] {
            let s = sampler(SamplerKind::Jittered, n * n);
            for (x, y, seed) in [(0, 0, 0), (3, 4, 1), (17, 2, 99)] {
                let mut count = vec![0u32; (n * n) as usize];
                for [u, v] in s.pixel_samples(seed, x, y) {
                    let (i, j) = ((u as f64 * n as f64) as u32, (v as f64 * n as f64) as u32);
                    count[(j * n + i) as usize] += 1;
                }
                assert!(count.iter().all(|&c| c == 1), "n {n}: {count:?}");
            }
        }
    }

    #[test]
    fn grid_is_the_stratum_centres_and_jitter_is_not() {
        let g = sampler(SamplerKind::Grid, 9).pixel_samples(0, 2, 3);
        assert_eq!(g[0], [1.0 / 6.0, 1.0 / 6.0]);
        assert_eq!(g[5], [5.0 / 6.0, 0.5]);
        // Jittered patterns differ between pixels and seeds; the grid does not.
        let j = sampler(SamplerKind::Jittered, 9);
        assert_ne!(j.pixel_samples(0, 2, 3), j.pixel_samples(0, 3, 3));
        assert_ne!(j.pixel_samples(0, 2, 3), j.pixel_samples(1, 2, 3));
        assert_eq!(g, sampler(SamplerKind::Grid, 9).pixel_samples(5, 7, 1));
    }

    #[test]
    fn sobol_first_sixteen_points_fill_every_cell_of_a_4x4_grid_and_every_elementary_box() {
        let s = sampler(SamplerKind::Sobol, 16);
        for (x, y) in [(0, 0), (12, 40), (999, 1)] {
            let pts = s.pixel_samples(3, x, y);
            // Elementary boxes of area 1/16: 16×1, 8×2, 4×4, 2×8, 1×16.
            for (cols, rows) in [(16u32, 1u32), (8, 2), (4, 4), (2, 8), (1, 16)] {
                let mut count = vec![0; 16];
                for [u, v] in &pts {
                    let (i, j) = ((u * cols as f32) as u32, (v * rows as f32) as u32);
                    count[(j * cols + i) as usize] += 1;
                }
                assert!(count.iter().all(|&c| c == 1), "{cols}x{rows}: {count:?}");
            }
        }
        // Scrambling differs between pixels.
        assert_ne!(s.pixel_samples(3, 0, 0), s.pixel_samples(3, 1, 0));
    }

    #[test]
    fn halton_first_points_are_stratified_in_each_dimension() {
        let s = sampler(SamplerKind::Halton, 27);
        for (x, y) in [(0, 0), (8, 5)] {
            let pts = s.pixel_samples(11, x, y);
            let mut xs: Vec<u32> = pts[..8].iter().map(|p| (p[0] * 8.0) as u32).collect();
            xs.sort();
            assert_eq!(xs, (0..8).collect::<Vec<_>>());
            let mut ys: Vec<u32> = pts[..27].iter().map(|p| (p[1] * 27.0) as u32).collect();
            ys.sort();
            assert_eq!(ys, (0..27).collect::<Vec<_>>());
        }
        assert_ne!(s.pixel_samples(11, 0, 0), s.pixel_samples(11, 0, 1));
    }

    #[test]
    fn counts_are_checked_against_the_kind() {
        assert!(PixelSampler::new(SamplerKind::Grid, 8).is_err());
        assert!(PixelSampler::new(SamplerKind::Jittered, 15).is_err());
        assert!(PixelSampler::new(SamplerKind::Center, 4).is_err());
        assert!(PixelSampler::new(SamplerKind::Random, 0).is_err());
        assert!(PixelSampler::new(SamplerKind::Random, 7).is_ok());
        assert_eq!(sampler(SamplerKind::Grid, 49).strata_per_side(), 7);
    }
}
