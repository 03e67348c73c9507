//! The serde data model of the native scene format (TOML, version 1).
//!
//! These types mirror `docs/scene-format.md` one to one. They hold what the user wrote, with the
//! byte spans that error messages need; turning them into a render-ready scene is `build.rs`'s job.
//! Value types ([`V3`], [`Color`], [`IorDesc`], [`ColorOrTexture`]) check their own shape and
//! finiteness while being read, so the TOML reader attaches the exact position to those errors.

use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde_spanned::Spanned;
use std::collections::BTreeMap;
use std::fmt;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// Format version; must be 1.
    pub version: Spanned<i64>,
    /// Render settings.
    #[serde(default)]
    pub render: RenderDesc,
    /// The camera.
    pub camera: Spanned<CameraDesc>,
    /// Named materials.
    #[serde(default)]
    pub materials: BTreeMap<String, Spanned<MaterialDesc>>,
    /// Light sources.
    #[serde(default)]
    pub lights: Vec<Spanned<LightDesc>>,
    /// Geometry.
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectDesc>>,
    /// A lat-long picture around the scene.
    pub environment: Option<Spanned<EnvironmentDesc>>,
}

/// `[environment]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDesc {
    /// Picture file (EXR for HDR; PNG and JPEG are sRGB-decoded), relative to the scene file.
    pub file: Spanned<String>,
    /// Turn about +y in degrees, carrying +x towards +z.
    pub rotate: Option<Spanned<f64>>,
    /// Multiplies the picture.
    pub intensity: Option<Color>,
}

/// `ao = { samples = 16, max_distance = 2 }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AoDesc {
    /// Rays per shading point.
    pub samples: Option<i64>,
    /// Occluders farther than this do not count.
    pub max_distance: Option<f64>,
}

/// `[render]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderDesc {
    /// Image width.
    pub width: Option<Spanned<i64>>,
    /// Image height.
    pub height: Option<Spanned<i64>>,
    /// Most bounces.
    pub max_depth: Option<Spanned<i64>>,
    /// Pruning threshold.
    pub min_weight: Option<Spanned<f64>>,
    /// Colour of misses.
    pub background: Option<Color>,
    /// Global ambient light.
    pub ambient: Option<Color>,
    /// Default Fresnel mode.
    pub fresnel: Option<FresnelDesc>,
    /// Shadow mode.
    pub shadows: Option<ShadowsDesc>,
    /// Default specular model of materials.
    pub specular: Option<SpecularDesc>,
    /// Seed of randomness.
    pub seed: Option<Spanned<i64>>,
    /// Tile side in pixels.
    pub tile_size: Option<Spanned<i64>>,
    /// Samples per pixel.
    pub spp: Option<Spanned<i64>>,
    /// Sample pattern: center, grid, random, jittered, halton, sobol.
    pub sampler: Option<Spanned<String>>,
    /// Whitted's adaptive supersampling.
    pub adaptive: Option<Spanned<AdaptiveDesc>>,
    /// Reconstruction filter: box, tent, gaussian, mitchell, lanczos.
    pub filter: Option<Spanned<String>>,
    /// Filter radius in pixels.
    pub filter_radius: Option<Spanned<f64>>,
    /// Ambient occlusion for the ambient term.
    pub ao: Option<Spanned<AoDesc>>,
    /// `whitted` or `ao`.
    pub integrator: Option<Spanned<String>>,
}

/// `adaptive = { threshold = 0.1, max_depth = 2 }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveDesc {
    /// Subdivide where the corners' contrast exceeds this.
    pub threshold: Option<f64>,
    /// Most subdivision levels.
    pub max_depth: Option<i64>,
}

/// Fresnel modes as written.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum FresnelDesc {
    /// Constant weights.
    None,
    /// Schlick's approximation.
    Schlick,
    /// Fresnel equations.
    Exact,
}

/// Shadow modes as written.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ShadowsDesc {
    /// Anything blocks light.
    Opaque,
    /// Transparent occluders tint.
    Tinted,
}

/// Specular models as written.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum SpecularDesc {
    /// Mirror-direction lobe.
    Phong,
    /// Half-vector lobe.
    Blinn,
}

/// `[camera]`: fields by `type`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// `perspective` or `orthographic`.
    #[serde(rename = "type")]
    pub kind: Spanned<String>,
    /// Eye position.
    pub from: Option<Spanned<V3>>,
    /// Point looked at.
    pub look_at: Option<Spanned<V3>>,
    /// Viewing direction (instead of `look_at`).
    pub direction: Option<Spanned<V3>>,
    /// Up vector.
    pub up: Option<Spanned<V3>>,
    /// Vertical field of view in degrees (perspective).
    pub fov: Option<Spanned<f64>>,
    /// View height (orthographic).
    pub size: Option<Spanned<f64>>,
}

/// `[materials.NAME]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Ambient reflectance, a colour or a texture.
    pub ambient: Option<ColorOrTexture>,
    /// Diffuse colour or texture.
    pub diffuse: Option<ColorOrTexture>,
    /// Specular colour or texture.
    pub specular: Option<ColorOrTexture>,
    /// Phong exponent.
    pub shininess: Option<Spanned<f64>>,
    /// Phong or Blinn.
    pub specular_model: Option<SpecularDesc>,
    /// Mirror weight, a colour or a texture.
    pub reflective: Option<ColorOrTexture>,
    /// Refraction weight, a colour or a texture.
    pub transparent: Option<ColorOrTexture>,
    /// Index of refraction.
    pub ior: Option<Spanned<IorDesc>>,
    /// Absorption per unit distance.
    pub absorption: Option<Color>,
    /// Fresnel mode.
    pub fresnel: Option<FresnelDesc>,
}

/// `[[lights]]`: fields by `type`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    /// `point`, `directional` or `spot`.
    #[serde(rename = "type")]
    pub kind: Spanned<String>,
    /// Position (point, spot).
    pub position: Option<Spanned<V3>>,
    /// Direction of travel (directional, spot).
    pub direction: Option<Spanned<V3>>,
    /// Colour.
    pub color: Option<Color>,
    /// Multiplier of the colour.
    pub intensity: Option<Spanned<f64>>,
    /// Constant, linear, quadratic falloff.
    pub attenuation: Option<Spanned<V3>>,
    /// Beam edge, degrees from the axis (spot).
    pub cone_angle: Option<Spanned<f64>>,
    /// Start of the smooth falloff, degrees from the axis (spot).
    pub falloff_angle: Option<Spanned<f64>>,
    /// A corner of a rectangle light.
    pub corner: Option<Spanned<V3>>,
    /// The rectangle's first edge from the corner.
    pub edge_u: Option<Spanned<V3>>,
    /// The rectangle's second edge from the corner.
    pub edge_v: Option<Spanned<V3>>,
    /// The normal of a disk light.
    pub normal: Option<Spanned<V3>>,
    /// Radius of a disk or sphere light.
    pub radius: Option<Spanned<f64>>,
    /// Shadow rays per shading point (area lights).
    pub samples: Option<Spanned<i64>>,
    /// Whether camera and mirror rays see an area light (default true).
    pub visible: Option<bool>,
}

/// `[[objects]]`: fields by `type`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// `sphere`, `plane`, `box`, `triangle`, `mesh` or `group`.
    #[serde(rename = "type")]
    pub kind: Spanned<String>,
    /// Material name.
    pub material: Option<Spanned<String>>,
    /// Placement, applied in the order written.
    pub transform: Option<Vec<Spanned<TransformOpDesc>>>,
    /// Sphere centre.
    pub center: Option<Spanned<V3>>,
    /// Sphere radius.
    pub radius: Option<Spanned<f64>>,
    /// A point of a plane.
    pub point: Option<Spanned<V3>>,
    /// Plane normal.
    pub normal: Option<Spanned<V3>>,
    /// Plane offset along the normal (instead of `point`).
    pub offset: Option<Spanned<f64>>,
    /// Box lower corner.
    pub min: Option<Spanned<V3>>,
    /// Box upper corner.
    pub max: Option<Spanned<V3>>,
    /// Triangle corners.
    pub vertices: Option<Spanned<Vec<V3>>>,
    /// Mesh file, relative to the scene file.
    pub file: Option<Spanned<String>>,
    /// Inline mesh positions.
    pub positions: Option<Spanned<Vec<V3>>>,
    /// Inline mesh triangles (vertex index triples, from 0).
    pub indices: Option<Spanned<Vec<[i64; 3]>>>,
    /// Inline mesh per-vertex normals.
    pub normals: Option<Spanned<Vec<V3>>>,
    /// Inline mesh per-vertex texture coordinates.
    pub uvs: Option<Spanned<Vec<[f64; 2]>>>,
    /// Smooth shading with vertex normals (computed when the mesh has none).
    pub smooth: Option<Spanned<bool>>,
    /// Children of a group.
    pub objects: Option<Vec<Spanned<ObjectDesc>>>,
}

/// One transform step: a table with one key.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum TransformOpDesc {
    /// Move by a vector.
    Translate(V3),
    /// Scale per axis, or uniformly by a number.
    Scale(ScaleDesc),
    /// Rotate about an axis through the origin.
    Rotate(RotateDesc),
    /// An affine matrix, 12 or 16 numbers, row by row.
    Matrix(Vec<f64>),
}

/// `{ rotate = { axis = [...], degrees = ... } }`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateDesc {
    /// Rotation axis.
    pub axis: V3,
    /// Angle, right-handed, in degrees.
    pub degrees: f64,
}

/// A scale: a number or three.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleDesc(pub [f32; 3]);

/// Three finite numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3(pub [f32; 3]);

/// An RGB colour: three finite numbers, or one for grey.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color(pub [f32; 3]);

/// An index of refraction: a number or a preset name.
#[derive(Debug, Clone, PartialEq)]
pub enum IorDesc {
    /// A number.
    Value(f64),
    /// A preset name.
    Preset(String),
}

/// A colour or a texture table.
#[derive(Debug, Clone, PartialEq)]
pub enum ColorOrTexture {
    /// A constant colour.
    Color(Color),
    /// `{ checker = { even, odd, size, solid } }`.
    Checker(CheckerDesc),
    /// `{ image = { file, wrap, filter, scale, offset, rotate, tint, srgb } }`.
    Image(ImageDesc),
    /// `{ noise = { colors, octaves, transform } }`: octave Perlin noise.
    Noise(ProceduralDesc),
    /// `{ marble = { colors, octaves, frequency, amplitude, transform } }`: stripes along x
    /// perturbed by noise.
    Marble(ProceduralDesc),
    /// `{ wood = { colors, octaves, frequency, amplitude, transform } }`: rings around the y
    /// axis perturbed by noise.
    Wood(ProceduralDesc),
}

/// A solid procedural texture: two colours blended by a pattern of the point in space.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralDesc {
    /// The colour where the pattern is 0, then the one where it is 1.
    pub colors: [Color; 2],
    /// Octaves of Perlin noise (default 4).
    pub octaves: Option<Spanned<i64>>,
    /// Angular frequency of the stripes or rings, radians per unit (default 2π: one a unit).
    pub frequency: Option<Spanned<f64>>,
    /// How far the noise bends them, in radians (default 2).
    pub amplitude: Option<Spanned<f64>>,
    /// Placement of the pattern in the world, applied in the order written, as for objects.
    pub transform: Option<Vec<Spanned<TransformOpDesc>>>,
}

/// An image texture.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageDesc {
    /// Picture file (PNG, JPEG or EXR), relative to the scene file.
    pub file: Spanned<String>,
    /// `repeat` (default), `clamp` or `mirror`.
    pub wrap: Option<Spanned<String>>,
    /// `trilinear` (default), `bilinear` or `nearest`.
    pub filter: Option<Spanned<String>>,
    /// Multiplies uv: one number for both, or `[su, sv]`.
    pub scale: Option<Spanned<UvPair>>,
    /// Added to uv after scaling and rotating.
    pub offset: Option<Spanned<UvPair>>,
    /// Counter-clockwise rotation of uv in degrees, after scaling.
    pub rotate: Option<Spanned<f64>>,
    /// Multiplies every texel.
    pub tint: Option<Color>,
    /// Whether 8- and 16-bit pictures are sRGB-encoded (default true; EXR is always linear).
    pub srgb: Option<bool>,
}

/// Two finite numbers, or one for both.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UvPair(pub [f32; 2]);

impl<'de> Deserialize<'de> for UvPair {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<UvPair, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = UvPair;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("two numbers [u, v] or one number for both")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<UvPair, A::Error> {
                let mut out = [0.0f32; 2];
                let mut n = 0usize;
                while let Some(v) = seq.next_element::<f64>()? {
                    if n < 2 {
                        out[n] = finite(v)?;
                    }
                    n += 1;
                }
                if n != 2 {
                    return Err(de::Error::custom(format!(
                        "expected two numbers [u, v], found {n}"
                    )));
                }
                Ok(UvPair(out))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<UvPair, E> {
                finite(v).map(|x| UvPair([x, x]))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<UvPair, E> {
                self.visit_f64(v as f64)
            }
        }
        d.deserialize_any(V)
    }
}

/// A checkerboard.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckerDesc {
    /// Colour of even cells.
    pub even: Color,
    /// Colour of odd cells.
    pub odd: Color,
    /// Cell size (default 1).
    pub size: Option<Spanned<f64>>,
    /// 3-D cells in world space instead of squares in uv.
    pub solid: Option<bool>,
}

fn finite<E: de::Error>(v: f64) -> Result<f32, E> {
    if !v.is_finite() {
        return Err(E::custom(format!("expected a finite number, found {v}")));
    }
    let f = v as f32;
    if !f.is_finite() {
        return Err(E::custom(format!("{v} is too large for single precision")));
    }
    Ok(f)
}

fn three<'de, A: SeqAccess<'de>>(mut seq: A, what: &str) -> Result<[f32; 3], A::Error> {
    let mut out = [0.0f32; 3];
    let mut n = 0usize;
    while let Some(v) = seq.next_element::<f64>()? {
        if n < 3 {
            out[n] = finite(v)?;
        }
        n += 1;
    }
    if n != 3 {
        return Err(de::Error::custom(format!(
            "expected {what}, found {n} number{}",
            if n == 1 { "" } else { "s" }
        )));
    }
    Ok(out)
}

impl<'de> Deserialize<'de> for V3 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<V3, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = V3;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("three numbers [x, y, z]")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<V3, A::Error> {
                three(seq, "three numbers [x, y, z]").map(V3)
            }
        }
        d.deserialize_seq(V)
    }
}

struct ColorVisitor;
impl<'de> Visitor<'de> for ColorVisitor {
    type Value = Color;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a colour: [r, g, b] or one number for grey")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Color, A::Error> {
        three(seq, "a colour [r, g, b]").map(Color)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Color, E> {
        finite(v).map(|g| Color([g; 3]))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Color, E> {
        self.visit_f64(v as f64)
    }
}

impl<'de> Deserialize<'de> for Color {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Color, D::Error> {
        d.deserialize_any(ColorVisitor)
    }
}

impl<'de> Deserialize<'de> for ScaleDesc {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ScaleDesc, D::Error> {
        d.deserialize_any(ColorVisitor).map(|c| ScaleDesc(c.0))
    }
}

impl<'de> Deserialize<'de> for IorDesc {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<IorDesc, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = IorDesc;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an index of refraction: a number or a preset name such as \"glass\"")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<IorDesc, E> {
                Ok(IorDesc::Value(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<IorDesc, E> {
                Ok(IorDesc::Value(v as f64))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<IorDesc, E> {
                Ok(IorDesc::Preset(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for ColorOrTexture {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<ColorOrTexture, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ColorOrTexture;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a colour ([r, g, b] or a number) or a texture table such as { checker = { ... } } or { image = { file = \"...\" } }")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<ColorOrTexture, A::Error> {
                ColorVisitor.visit_seq(seq).map(ColorOrTexture::Color)
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<ColorOrTexture, E> {
                ColorVisitor.visit_f64(v).map(ColorOrTexture::Color)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<ColorOrTexture, E> {
                ColorVisitor.visit_i64(v).map(ColorOrTexture::Color)
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ColorOrTexture, A::Error> {
                let Some(key) = map.next_key::<String>()? else {
                    return Err(de::Error::custom(
                        "expected a texture such as { checker = { ... } }, found an empty table",
                    ));
                };
                let tex = match key.as_str() {
                    "checker" => ColorOrTexture::Checker(map.next_value()?),
                    "image" => ColorOrTexture::Image(map.next_value()?),
                    "noise" => ColorOrTexture::Noise(map.next_value()?),
                    "marble" => ColorOrTexture::Marble(map.next_value()?),
                    "wood" => ColorOrTexture::Wood(map.next_value()?),
                    other => {
                        return Err(de::Error::custom(format!(
                            "unknown texture `{other}`, expected `checker`, `image`, `noise`, `marble` or `wood`"
                        )))
                    }
                };
                if let Some(extra) = map.next_key::<String>()? {
                    return Err(de::Error::custom(format!(
                        "a texture table has one key, found also `{extra}`"
                    )));
                }
                Ok(tex)
            }
        }
        d.deserialize_any(V)
    }
}
