//! Image textures: a mipmapped picture of linear RGB texels, looked up with bilinear filtering
//! inside a level and linear blending between levels (trilinear), with wrap modes and a uv
//! transform.
//!
//! The pictures themselves live in [`crate::Scene::images`], an arena indexed by [`ImageId`]; an
//! [`ImageTexture`] refers to one by id, so that a picture used by many materials is stored once
//! and a `Scene` stays a plain value. Decoding files (PNG, JPEG, EXR) and the sRGB → linear
//! conversion happen in `whitted-scene`: the core receives linear texels.
//!
//! # Conventions
//! - Texture coordinates (u, v) = (0, 0) are the *bottom-left* corner of the picture and (1, 1)
//!   the top-right (v grows upwards, as in OBJ and OpenGL); row 0 of the texels given to [`MipMap::new`] is the
//!   top row. Texel (i, j) has its centre at u = (i + ½)/w, v = 1 − (j + ½)/h.
//! - The uv transform maps a surface's (u, v) to the picture's: scale, then rotate
//!   counter-clockwise about the origin, then offset: `uv' = R(θ)·(s ⊙ uv) + o`.
//! - The level of detail comes from the width of the texture footprint in (transformed) uv units
//!   `w`: λ = log₂(w · max(width, height)); level 0 is the full picture, each next level halves
//!   it (a box filter, with fractional coverage at odd sides so that every level keeps the mean).

use crate::color::Rgb;

/// Index of a picture in [`crate::Scene::images`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ImageId(pub u32);

/// What happens outside [0, 1]².
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    /// The picture tiles the plane.
    #[default]
    Repeat,
    /// The edge texels extend outwards.
    Clamp,
    /// The picture tiles the plane, every other copy mirrored.
    Mirror,
}

impl Wrap {
    /// The texel index that index `i` of a row or column of `n` texels reads.
    #[inline]
    pub fn index(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        let j = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let k = i.rem_euclid(2 * n);
                if k < n {
                    k
                } else {
                    2 * n - 1 - k
                }
            }
        };
        j as usize
    }

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Wrap::Repeat => "repeat",
            Wrap::Clamp => "clamp",
            Wrap::Mirror => "mirror",
        }
    }

    /// The mode called `name`.
    pub fn from_name(name: &str) -> Option<Wrap> {
        [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror]
            .into_iter()
            .find(|w| w.name() == name)
    }
}

/// How texels are combined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TexFilter {
    /// The nearest texel of level 0 (no filtering; for tests and pixel art).
    Nearest,
    /// Bilinear interpolation in level 0 (aliases when minified).
    Bilinear,
    /// Bilinear in the two levels around the footprint's level of detail, blended linearly.
    #[default]
    Trilinear,
}

impl TexFilter {
    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            TexFilter::Nearest => "nearest",
            TexFilter::Bilinear => "bilinear",
            TexFilter::Trilinear => "trilinear",
        }
    }

    /// The filter called `name`.
    pub fn from_name(name: &str) -> Option<TexFilter> {
        [
            TexFilter::Nearest,
            TexFilter::Bilinear,
            TexFilter::Trilinear,
        ]
        .into_iter()
        .find(|w| w.name() == name)
    }
}

/// One level of a mipmap: `width × height` texels, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// Texels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Linear RGB, row-major from the top-left.
    pub texels: Vec<Rgb>,
}

impl Level {
    #[inline]
    fn at(&self, x: i64, y: i64, wrap: Wrap) -> Rgb {
        let (i, j) = (wrap.index(x, self.width), wrap.index(y, self.height));
        self.texels[j * self.width + i]
    }

    /// Bilinear interpolation at picture coordinates `(u, v)` (v up; see the module doc).
    #[inline]
    pub fn bilinear(&self, u: f32, v: f32, wrap: Wrap) -> Rgb {
        // Continuous texel coordinates, texel centres at integers.
        let x = u * self.width as f32 - 0.5;
        let y = (1.0 - v) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        // Infinite or NaN coordinates have no fraction: read the (clamped) texel itself.
        let frac = |f: f32| if f.is_finite() { f } else { 0.0 };
        let (fx, fy) = (frac(x - x0), frac(y - y0));
        let (x0, y0) = (texel_index(x0), texel_index(y0));
        let top = self.at(x0, y0, wrap) * (1.0 - fx) + self.at(x0 + 1, y0, wrap) * fx;
        let bottom = self.at(x0, y0 + 1, wrap) * (1.0 - fx) + self.at(x0 + 1, y0 + 1, wrap) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The texel containing picture coordinates `(u, v)`.
    #[inline]
    pub fn nearest(&self, u: f32, v: f32, wrap: Wrap) -> Rgb {
        let x = texel_index((u * self.width as f32).floor());
        let y = texel_index(((1.0 - v) * self.height as f32).floor());
        self.at(x, y, wrap)
    }

    /// The next coarser level: each side halved (rounded up), each texel the box-filtered mean
    /// of the area it covers. At an odd side that area is fractional (5 texels into 3 covers
    /// 5/3 each), so every level keeps the picture's mean.
    fn downsample(&self) -> Level {
        let (w, h) = (self.width.div_ceil(2), self.height.div_ceil(2));
        let cols: Vec<_> = (0..w).map(|i| box_weights(i, self.width, w)).collect();
        let rows: Vec<_> = (0..h).map(|j| box_weights(j, self.height, h)).collect();
        let mut texels = Vec::with_capacity(w * h);
        for row in &rows {
            for col in &cols {
                let mut sum = Rgb::BLACK;
                for &(y, wy) in row {
                    for &(x, wx) in col {
                        sum += self.texels[y * self.width + x] * (wx * wy);
                    }
                }
                texels.push(sum);
            }
        }
        Level {
            width: w,
            height: h,
            texels,
        }
    }
}

/// The input texels that output texel `i` of `n_out` covers when `n_in` texels are shrunk to
/// `n_out`, each with the fraction of the output texel it fills (the fractions sum to 1).
fn box_weights(i: usize, n_in: usize, n_out: usize) -> Vec<(usize, f32)> {
    let scale = n_in as f64 / n_out as f64;
    let (lo, hi) = (i as f64 * scale, (i + 1) as f64 * scale);
    let mut out = Vec::new();
    let mut k = lo.floor() as usize;
    while (k as f64) < hi && k < n_in {
        let overlap = (hi.min(k as f64 + 1.0) - lo.max(k as f64)).max(0.0);
        if overlap > 0.0 {
            out.push((k, (overlap / scale) as f32));
        }
        k += 1;
    }
    out
}

/// A texel index from a floored coordinate, kept within ±2⁴⁰ so that neighbours (i + 1) never
/// overflow, whatever the coordinate (huge, infinite or NaN, which becomes 0).
#[inline]
fn texel_index(x: f32) -> i64 {
    const LIMIT: i64 = 1 << 40;
    (x as i64).clamp(-LIMIT, LIMIT)
}

/// A picture with its chain of ever smaller averages, down to 1×1.
#[derive(Clone, Debug, PartialEq)]
pub struct MipMap {
    levels: Vec<Level>,
}

/// Largest side of a picture accepted (so that a corrupt header cannot ask for terabytes).
pub const MAX_IMAGE_TEXTURE_SIDE: usize = 1 << 15;

impl MipMap {
    /// A mipmap of the `width × height` linear texels `texels` (row 0 at the top). Fails, with a
    /// sentence, on a zero or oversized side, a texel count that does not match, or a texel that
    /// is negative, NaN or infinite.
    pub fn new(width: usize, height: usize, texels: Vec<Rgb>) -> Result<MipMap, String> {
        if width == 0 || height == 0 {
            return Err(format!(
                "the picture is {width}x{height}; it has a zero side"
            ));
        }
        if width > MAX_IMAGE_TEXTURE_SIDE || height > MAX_IMAGE_TEXTURE_SIDE {
            return Err(format!(
                "the picture is {width}x{height}; at most {MAX_IMAGE_TEXTURE_SIDE} per side is accepted"
            ));
        }
        if texels.len() != width * height {
            return Err(format!(
                "{} texels given for a {width}x{height} picture",
                texels.len()
            ));
        }
        if let Some(i) = texels
            .iter()
            .position(|t| !(t.is_finite() && t.r >= 0.0 && t.g >= 0.0 && t.b >= 0.0))
        {
            return Err(format!(
                "texel ({}, {}) is negative, NaN or infinite: {:?}",
                i % width,
                i / width,
                texels[i]
            ));
        }
        let mut levels = vec![Level {
            width,
            height,
            texels,
        }];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let next = last.downsample();
            levels.push(next);
        }
        Ok(MipMap { levels })
    }

    /// Width of level 0.
    pub fn width(&self) -> usize {
        self.levels[0].width
    }

    /// Height of level 0.
    pub fn height(&self) -> usize {
        self.levels[0].height
    }

    /// The levels, finest first.
    pub fn levels(&self) -> &[Level] {
        &self.levels
    }

    /// The mean colour of the picture (its 1×1 level).
    pub fn mean(&self) -> Rgb {
        self.levels.last().map_or(Rgb::BLACK, |l| l.texels[0])
    }

    /// The filtered colour at picture coordinates `uv` for a footprint `width` uv units wide.
    pub fn lookup(&self, uv: [f32; 2], width: f32, wrap: Wrap, filter: TexFilter) -> Rgb {
        let [u, v] = uv;
        match filter {
            TexFilter::Nearest => self.levels[0].nearest(u, v, wrap),
            TexFilter::Bilinear => self.levels[0].bilinear(u, v, wrap),
            TexFilter::Trilinear => {
                let texels = width * self.width().max(self.height()) as f32;
                let lod = if texels > 1.0 { texels.log2() } else { 0.0 };
                let top = (self.levels.len() - 1) as f32;
                let lod = lod.min(top);
                let l0 = lod.floor();
                let t = lod - l0;
                let a = self.levels[l0 as usize].bilinear(u, v, wrap);
                if t == 0.0 {
                    return a;
                }
                let b = self.levels[l0 as usize + 1].bilinear(u, v, wrap);
                a * (1.0 - t) + b * t
            }
        }
    }
}

/// Scale, rotation and offset of texture coordinates (see the module doc for the order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// Multiplies u and v (2 repeats the picture twice along that axis).
    pub scale: [f32; 2],
    /// Counter-clockwise rotation after scaling, in radians.
    pub rotate: f32,
    /// Added last.
    pub offset: [f32; 2],
}

impl Default for UvTransform {
    fn default() -> Self {
        UvTransform::IDENTITY
    }
}

impl UvTransform {
    /// Leaves coordinates unchanged.
    pub const IDENTITY: UvTransform = UvTransform {
        scale: [1.0, 1.0],
        rotate: 0.0,
        offset: [0.0, 0.0],
    };

    /// The transformed coordinates.
    #[inline]
    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        let (x, y) = (uv[0] * self.scale[0], uv[1] * self.scale[1]);
        let (s, c) = self.rotate.sin_cos();
        [
            c * x - s * y + self.offset[0],
            s * x + c * y + self.offset[1],
        ]
    }

    /// How much the transform stretches lengths (the larger scale factor; rotation and offset
    /// keep lengths).
    #[inline]
    pub fn stretch(&self) -> f32 {
        self.scale[0].abs().max(self.scale[1].abs())
    }
}

/// A picture from [`crate::Scene::images`] laid on a surface through its texture coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageTexture {
    /// Which picture.
    pub image: ImageId,
    /// Outside [0, 1]².
    pub wrap: Wrap,
    /// Texel filtering.
    pub filter: TexFilter,
    /// From surface uv to picture uv.
    pub transform: UvTransform,
    /// Multiplies every texel (1 keeps the picture as it is).
    pub tint: Rgb,
    /// The picture's mean colour times `tint`, kept for [`crate::Texture::average`].
    pub mean: Rgb,
}

impl ImageTexture {
    /// The colour at surface coordinates `uv` for a footprint `width` surface-uv units wide,
    /// from `images` (black if the id is out of range, which [`crate::Scene::new`] rules out).
    #[inline]
    pub fn eval(&self, images: &[MipMap], uv: [f32; 2], width: f32) -> Rgb {
        let Some(map) = images.get(self.image.0 as usize) else {
            return Rgb::BLACK;
        };
        let st = self.transform.apply(uv);
        map.lookup(st, width * self.transform.stretch(), self.wrap, self.filter) * self.tint
    }
}

/// The sRGB transfer function decoded: an encoded value in [0, 1] to linear (IEC 61966-2-1).
#[inline]
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The linear values of the 256 8-bit sRGB codes, computed in double precision and rounded once.
pub fn srgb8_table() -> [f32; 256] {
    let mut t = [0.0f32; 256];
    for (i, x) in t.iter_mut().enumerate() {
        *x = srgb_to_linear(i as f64 / 255.0) as f32;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4×2 picture whose texel (i, j) is (i, j, 1) / 8.
    fn ramp() -> MipMap {
        let texels = (0..2)
            .flat_map(|j| (0..4).map(move |i| Rgb::new(i as f32 / 8.0, j as f32 / 8.0, 0.125)))
            .collect();
        MipMap::new(4, 2, texels).unwrap()
    }

    #[test]
    fn texel_centres_return_their_texels_exactly() {
        let m = ramp();
        for j in 0..2 {
            for i in 0..4 {
                let uv = [(i as f32 + 0.5) / 4.0, 1.0 - (j as f32 + 0.5) / 2.0];
                let want = Rgb::new(i as f32 / 8.0, j as f32 / 8.0, 0.125);
                for f in [
                    TexFilter::Nearest,
                    TexFilter::Bilinear,
                    TexFilter::Trilinear,
                ] {
                    assert_eq!(m.lookup(uv, 0.0, Wrap::Clamp, f), want, "{f:?} ({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn bilinear_halfway_between_texels_is_their_mean() {
        let m = ramp();
        // Halfway between texel (1, 0) and (2, 0): u = 2/4, v at row 0's centre.
        let c = m.lookup([0.5, 0.75], 0.0, Wrap::Clamp, TexFilter::Bilinear);
        assert!((c.r - 1.5 / 8.0).abs() < 1e-6 && c.g == 0.0, "{c:?}");
        // The middle of the picture mixes four texels.
        let c = m.lookup([0.5, 0.5], 0.0, Wrap::Clamp, TexFilter::Bilinear);
        assert!((c.r - 1.5 / 8.0).abs() < 1e-6 && (c.g - 0.5 / 8.0).abs() < 1e-6);
    }

    #[test]
    fn wrap_modes_fold_indices_as_named() {
        let idx = |w: Wrap| (-3..7).map(|i| w.index(i, 3)).collect::<Vec<_>>();
        assert_eq!(idx(Wrap::Repeat), [0, 1, 2, 0, 1, 2, 0, 1, 2, 0]);
        assert_eq!(idx(Wrap::Clamp), [0, 0, 0, 0, 1, 2, 2, 2, 2, 2]);
        assert_eq!(idx(Wrap::Mirror), [2, 1, 0, 0, 1, 2, 2, 1, 0, 0]);
        let m = ramp();
        let c = |u: f32, w: Wrap| m.lookup([u, 0.75], 0.0, w, TexFilter::Nearest).r * 8.0;
        assert_eq!(c(1.125, Wrap::Repeat), 0.0);
        assert_eq!(c(1.125, Wrap::Clamp), 3.0);
        assert_eq!(c(1.125, Wrap::Mirror), 3.0);
        assert_eq!(c(1.375, Wrap::Mirror), 2.0);
        assert_eq!(c(-0.125, Wrap::Repeat), 3.0);
    }

    #[test]
    fn mip_levels_halve_down_to_one_texel_holding_the_mean() {
        let texels: Vec<Rgb> = (0..5 * 3).map(|i| Rgb::splat(i as f32)).collect();
        let mean = texels.iter().map(|t| t.r).sum::<f32>() / 15.0;
        let m = MipMap::new(5, 3, texels).unwrap();
        let sides: Vec<_> = m.levels().iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sides, [(5, 3), (3, 2), (2, 1), (1, 1)]);
        // 5 columns into 3: the first output column covers column 0 and 2/3 of column 1; 3 rows
        // into 2: row 0 and half of row 1.
        let want = (1.0 * 0.0 + (2.0 / 3.0) * 1.0) * 1.0 + (1.0 * 5.0 + (2.0 / 3.0) * 6.0) * 0.5;
        let want = want / ((5.0 / 3.0) * 1.5);
        let got = m.levels()[1].texels[0].r;
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        // Fractional coverage keeps the mean at every level, down to the single texel.
        for level in m.levels() {
            let n = level.texels.len() as f32;
            let level_mean = level.texels.iter().map(|t| t.r).sum::<f32>() / n;
            assert!((level_mean - mean).abs() < 1e-4, "{level_mean} vs {mean}");
        }
        assert!((m.mean().r - mean).abs() < 1e-4);
    }

    #[test]
    fn a_wide_footprint_reads_the_coarse_levels() {
        // A 64×64 checkerboard of single texels: sharp at the finest level, grey when minified.
        let texels = (0..64 * 64)
            .map(|i| Rgb::splat(((i % 64 + i / 64) % 2) as f32))
            .collect();
        let m = MipMap::new(64, 64, texels).unwrap();
        let uv = [0.5 / 64.0, 1.0 - 0.5 / 64.0];
        assert_eq!(m.lookup(uv, 0.0, Wrap::Repeat, TexFilter::Trilinear).r, 0.0);
        let grey = m.lookup(uv, 4.0 / 64.0, Wrap::Repeat, TexFilter::Trilinear);
        assert!((grey.r - 0.5).abs() < 1e-6, "{grey:?}");
        let between = m
            .lookup(uv, 1.5 / 64.0, Wrap::Repeat, TexFilter::Trilinear)
            .r;
        assert!(between > 0.0 && between < 0.5, "{between}");
    }

    #[test]
    fn uv_transform_scales_rotates_then_offsets() {
        let t = UvTransform {
            scale: [2.0, 3.0],
            rotate: std::f32::consts::FRAC_PI_2,
            offset: [0.25, 0.5],
        };
        let [u, v] = t.apply([1.0, 1.0]);
        // (2, 3) rotated by 90° is (−3, 2); plus the offset.
        assert!(
            (u - (-3.0 + 0.25)).abs() < 1e-6 && (v - 2.5).abs() < 1e-6,
            "{u} {v}"
        );
        assert_eq!(t.stretch(), 3.0);
        assert_eq!(UvTransform::IDENTITY.apply([0.3, 0.7]), [0.3, 0.7]);
    }

    #[test]
    fn srgb_decoding_matches_the_standard_curve() {
        let t = srgb8_table();
        assert_eq!(t[0], 0.0);
        assert_eq!(t[255], 1.0);
        // The linear segment: code 10 is 10/255/12.92.
        assert_eq!(t[10], (10.0 / 255.0 / 12.92) as f32);
        // Values of the curve (IEC 61966-2-1): code 128 → 0.2158605, 188 → 0.5028865, and
        // linear ½ lies between codes 187 and 188 (0.5 encodes to 0.735357 · 255 = 187.52).
        assert!((t[128] - 0.215_860_5).abs() < 1e-6, "{}", t[128]);
        assert!((t[188] - 0.502_886_5).abs() < 1e-6, "{}", t[188]);
        assert!(t[187] < 0.5 && t[188] > 0.5);
        // The two pieces meet at 0.04045 without a jump, and the table only rises.
        let a = srgb_to_linear(0.04045);
        let b = srgb_to_linear(0.040_450_001);
        assert!((a - b).abs() < 1e-8);
        assert!(t.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn huge_infinite_and_nan_coordinates_read_some_texel_without_panicking() {
        let m = ramp();
        for uv in [
            [1e30, -1e30],
            [f32::INFINITY, 0.5],
            [f32::NEG_INFINITY, f32::INFINITY],
            [f32::NAN, f32::NAN],
        ] {
            for wrap in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
                for f in [
                    TexFilter::Nearest,
                    TexFilter::Bilinear,
                    TexFilter::Trilinear,
                ] {
                    for width in [0.0, 1.0, f32::INFINITY, f32::NAN] {
                        let c = m.lookup(uv, width, wrap, f);
                        assert!(c.is_finite(), "{uv:?} {wrap:?} {f:?} {width}: {c:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn bad_pictures_are_refused_with_a_reason() {
        assert!(MipMap::new(0, 4, vec![]).unwrap_err().contains("zero side"));
        assert!(MipMap::new(2, 2, vec![Rgb::BLACK; 3])
            .unwrap_err()
            .contains("3 texels"));
        let mut t = vec![Rgb::BLACK; 4];
        t[3] = Rgb::new(f32::NAN, 0.0, 0.0);
        assert!(MipMap::new(2, 2, t).unwrap_err().contains("texel (1, 1)"));
    }
}
