//! The 2-D Sobol (0,2)-sequence with hash-based Owen scrambling.
//!
//! The first 2ᵏ points of the sequence form a (0, k, 2)-net: every elementary box of area 2⁻ᵏ
//! (for example each cell of a 4×4 grid when there are 16 points) holds exactly one point. Owen
//! scrambling (a random permutation of each digit that depends on the digits before it) keeps
//! that property and decorrelates pixels, so the pattern does not repeat across the image.
//!
//! References: I. M. Sobol' (1967); A. B. Owen, "Randomly permuted (t,m,s)-nets and
//! (t,s)-sequences" (1995); B. Burley, "Practical Hash-based Owen Scrambling", JCGT 9(4) 2020
//! (the Laine–Karras-style permutation below).

/// The first Sobol dimension (van der Corput, base 2) of point `i`, as a 32-bit fraction.
#[inline]
fn sobol_dim0(i: u32) -> u32 {
    i.reverse_bits()
}

/// The second Sobol dimension of point `i` (generator matrix: Pascal's triangle mod 2).
#[inline]
fn sobol_dim1(mut i: u32) -> u32 {
    let mut v = 1u32 << 31;
    let mut x = 0;
    while i != 0 {
        if i & 1 == 1 {
            x ^= v;
        }
        i >>= 1;
        v ^= v >> 1;
    }
    x
}

/// A hash whose higher bits depend only on lower bits: applied to bit-reversed digits it permutes
/// each digit as a function of the more significant ones, which is Owen scrambling.
#[inline]
fn laine_karras_permutation(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Owen-scrambles a 32-bit fraction.
#[inline]
fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras_permutation(x.reverse_bits(), seed).reverse_bits()
}

/// A 32-bit fraction as an `f32` in [0, 1), keeping 24 bits so it never rounds up to 1.
#[inline]
fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Point `sample_idx` of the sequence scrambled by `scramble` (one 64-bit hash per pixel).
#[inline]
pub fn sample(scramble: u64, sample_idx: u32) -> [f32; 2] {
    let (seed_x, seed_y) = (scramble as u32, (scramble >> 32) as u32);
    [
        to_unit(owen_scramble(sobol_dim0(sample_idx), seed_x)),
        to_unit(owen_scramble(sobol_dim1(sample_idx), seed_y)),
    ]
}
