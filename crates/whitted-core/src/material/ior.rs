//! Named indices of refraction.
//!
//! The first four are the lecture's table (air/vacuum 1, water 1.33, glass about 1.5, diamond
//! 2.4), kept at the lecture's rounded values so that scenes reproduce its figures. The others are
//! measured values at the sodium D line (589 nm) from standard references: Hecht, *Optics*, 5th ed.,
//! Table 4.1, and the refractiveindex.info database (Polyanskiy, 2024); where a range exists a
//! typical value is given.

/// `(name, index, note)` for every preset, in the order documented in `docs/scene-format.md`.
pub const IOR_PRESETS: &[(&str, f32, &str)] = &[
    ("vacuum", 1.0, "exactly 1 by definition"),
    (
        "air",
        1.0,
        "lecture value; measured 1.000293 at 0 °C, 1 atm",
    ),
    ("water", 1.33, "lecture value; measured 1.333 at 20 °C"),
    (
        "glass",
        1.5,
        "lecture value; typical soda-lime crown glass 1.52",
    ),
    ("diamond", 2.4, "lecture value; measured 2.417"),
    ("ice", 1.31, "water ice, Hecht"),
    ("ethanol", 1.361, "at 20 °C, Hecht"),
    ("fused-silica", 1.458, "fused quartz, Malitson 1965"),
    ("acrylic", 1.491, "PMMA, Sultanova et al. 2009"),
    ("bk7", 1.5168, "Schott N-BK7 crown glass datasheet"),
    ("flint-glass", 1.62, "Schott F2 dense flint, 1.620"),
    ("sapphire", 1.77, "ordinary ray, Malitson 1962"),
    ("cubic-zirconia", 2.15, "Wood and Nassau 1982"),
];

/// The index of the named preset, case-insensitive.
pub fn ior_preset(name: &str) -> Option<f32> {
    IOR_PRESETS
        .iter()
        .find(|(n, _, _)| n.eq_ignore_ascii_case(name))
        .map(|&(_, v, _)| v)
}
