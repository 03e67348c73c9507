//! Wavefront MTL material libraries, and how their illumination models map onto whitted's
//! [`Material`].
//!
//! A small reader of our own rather than `tobj`'s: `tobj` reports MTL faults without a line and
//! leaves `Tf` and `Tr` unparsed. The statements read are `newmtl Ka Kd Ks Ke Ns Ni d Tr Tf
//! map_Kd illum`; others (`map_Bump`, `sharpness`, …) are skipped. The mapping, documented in
//! `docs/meshes.md`, follows the MTL specification (Wavefront, *Advanced Visualizer* manual,
//! "MTL material format", appendix B1), whose `illum` models are:
//!
//! | illum | specification | whitted |
//! |---|---|---|
//! | 0 | colour on, ambient off | emits `Kd`, no lighting |
//! | 1 | colour on, ambient on | `Ka`, `Kd` |
//! | 2 | highlight on | + `Ks`, `Ns` Phong highlight |
//! | 3 | reflection on, ray trace on | + mirror ray weighted by `Ks` |
//! | 4 | glass on, ray trace on | + straight-through transparency `1 − d`, highlight and reflection not dissolved |
//! | 5 | Fresnel on, ray trace on | + mirror ray, Schlick Fresnel with `Ks` at normal incidence |
//! | 6 | refraction on, Fresnel off | + refraction of index `Ni` weighted `(1 − Ks)·Tf`, reflection `Ks` |
//! | 7 | refraction on, Fresnel on | as 6, both weighted by the exact dielectric Fresnel terms |
//! | 8 | reflection on, ray trace off | as 3 (whitted has no reflection maps; rays are its only reflections) |
//! | 9 | glass on, ray trace off | as 4, for the same reason |
//! | 10 | shadows onto invisible surfaces | as 2 (whitted has no invisible shadow catchers) |

use crate::error::LoadError;
use std::path::Path;
use whitted_core::{Fresnel, Material, Rgb};

/// One `newmtl` block, as written in the file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MtlMaterial {
    /// The name after `newmtl`.
    pub name: String,
    /// `Ka`, ambient reflectance.
    pub ka: Option<Rgb>,
    /// `Kd`, diffuse reflectance.
    pub kd: Option<Rgb>,
    /// `Ks`, specular reflectance.
    pub ks: Option<Rgb>,
    /// `Ke`, emitted radiance.
    pub ke: Option<Rgb>,
    /// `Ns`, specular exponent.
    pub ns: Option<f32>,
    /// `Ni`, optical density (index of refraction).
    pub ni: Option<f32>,
    /// `d`, dissolve (opacity, 1 = opaque).
    pub d: Option<f32>,
    /// `Tr`, transparency (1 − d), written by some exporters instead of `d`.
    pub tr: Option<f32>,
    /// `Tf`, transmission filter.
    pub tf: Option<Rgb>,
    /// `illum`, the illumination model 0–10.
    pub illum: Option<u32>,
    /// `map_Kd`, the diffuse texture's file name.
    pub map_kd: Option<String>,
}

/// Parses MTL text; `path` names the file in errors.
pub fn parse_mtl(src: &str, path: &Path) -> Result<Vec<MtlMaterial>, LoadError> {
    let mut out: Vec<MtlMaterial> = Vec::new();
    let mut offset = 0;
    for raw_line in src.split_inclusive('\n') {
        let line_start = offset;
        offset += raw_line.len();
        let body = raw_line.split('#').next().unwrap_or("");
        let mut words = body.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        let key_at = line_start + body.find(key).unwrap_or(0);
        let args: Vec<&str> = words.collect();
        let span_of = |w: &str| {
            let at = body.find(w).map_or(0, |i| i) + line_start;
            at..at + w.len()
        };
        let err = |span: std::ops::Range<usize>, msg: String| LoadError::at(path, src, span, msg);
        let number = |w: &str| -> Result<f32, LoadError> {
            w.parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    err(
                        span_of(w),
                        format!("`{key}` expects finite numbers, found `{w}`"),
                    )
                })
        };
        let one = || -> Result<f32, LoadError> {
            match args.as_slice() {
                [w] => number(w),
                _ => Err(err(
                    key_at..key_at + key.len(),
                    format!("`{key}` expects one number"),
                )),
            }
        };
        let three = || -> Result<Rgb, LoadError> {
            match args.as_slice() {
                // `Kd r` alone means grey, as the specification allows.
                [w] => Ok(Rgb::splat(number(w)?)),
                [r, g, b] => Ok(Rgb::new(number(r)?, number(g)?, number(b)?)),
                ["spectral", ..] | ["xyz", ..] => Err(err(
                    key_at..key_at + key.len(),
                    format!(
                        "`{key} {}` colours are not supported; give `{key} r g b`",
                        args[0]
                    ),
                )),
                _ => Err(err(
                    key_at..key_at + key.len(),
                    format!("`{key}` expects r g b"),
                )),
            }
        };
        if key == "newmtl" {
            let name = body.trim_start()[6..].trim();
            if name.is_empty() {
                return Err(err(key_at..key_at + 6, "`newmtl` needs a name".into()));
            }
            out.push(MtlMaterial {
                name: name.to_string(),
                ..Default::default()
            });
            continue;
        }
        let Some(m) = out.last_mut() else {
            return Err(err(
                key_at..key_at + key.len(),
                format!("`{key}` before any `newmtl`"),
            ));
        };
        match key {
            "Ka" => m.ka = Some(three()?),
            "Kd" => m.kd = Some(three()?),
            "Ks" => m.ks = Some(three()?),
            "Ke" => m.ke = Some(three()?),
            "Tf" => m.tf = Some(three()?),
            "Ns" => m.ns = Some(one()?),
            "Ni" => m.ni = Some(one()?),
            "d" => {
                // `d -halo f` is the specification's orientation-dependent dissolve; its factor is
                // used as a plain dissolve.
                let w = args.last().copied().unwrap_or("");
                m.d = Some(number(w)?);
            }
            // Some exporters write `Tr` with two numbers (McGuire's teapot has `Tr 0  0`); the
            // first is the transparency.
            "Tr" => match args.first() {
                Some(w) => m.tr = Some(number(w)?),
                None => {
                    return Err(err(
                        key_at..key_at + key.len(),
                        "`Tr` expects a number".into(),
                    ))
                }
            },
            "illum" => {
                let v = one()?;
                if !(0.0..=10.0).contains(&v) || v.fract() != 0.0 {
                    return Err(err(
                        span_of(args[0]),
                        format!(
                            "`illum` must be a whole number 0 to 10, found `{}`",
                            args[0]
                        ),
                    ));
                }
                m.illum = Some(v as u32);
            }
            "map_Kd" => {
                // Options (`-s 1 1 1`, …) come before the file name, which is the last word.
                let Some(file) = args.last() else {
                    return Err(err(
                        key_at..key_at + key.len(),
                        "`map_Kd` needs a file name".into(),
                    ));
                };
                m.map_kd = Some(file.to_string());
            }
            _ => {}
        }
    }
    Ok(out)
}

/// Reads an MTL file.
pub fn load_mtl(path: &Path) -> Result<Vec<MtlMaterial>, LoadError> {
    let bytes = std::fs::read(path)
        .map_err(|e| LoadError::file(path, format!("cannot read the material library: {e}")))?;
    let src = String::from_utf8_lossy(&bytes);
    parse_mtl(&src, path)
}

impl MtlMaterial {
    /// The whitted material for this MTL material, and warnings about what could not be kept.
    pub fn to_material(&self) -> (Material, Vec<String>) {
        let mut warnings = Vec::new();
        let kd = self.kd.unwrap_or(Rgb::splat(0.8));
        let ka = self.ka.unwrap_or(kd);
        let ks = self.ks.unwrap_or(Rgb::BLACK);
        let ke = self.ke.unwrap_or(Rgb::BLACK);
        // Dissolve is d; Tr is its complement when only Tr is given.
        let d = self
            .d
            .or(self.tr.map(|tr| 1.0 - tr))
            .unwrap_or(1.0)
            .clamp(0.0, 1.0);
        let tf = self.tf.unwrap_or(Rgb::WHITE);
        let ni = self.ni.filter(|&n| n > 0.0).unwrap_or(1.0);
        let illum = self.illum.unwrap_or(2);
        if let Some(map) = &self.map_kd {
            warnings.push(format!(
                "material `{}`: `map_Kd {map}` ignored: whitted has no image textures yet, so the \
                 constant `Kd` is used instead",
                self.name
            ));
        }
        let mut m = Material::phong(kd, ks, self.ns.unwrap_or(0.0).max(0.0));
        m.ambient = Some(ka);
        m.emission = ke;
        match illum {
            0 => {
                m.emission += kd;
                m.diffuse = whitted_core::Texture::Constant(Rgb::BLACK);
                m.ambient = Some(Rgb::BLACK);
                m.specular = Rgb::BLACK;
            }
            1 => m.specular = Rgb::BLACK,
            3 | 8 => {
                m.reflective = ks;
                m.fresnel = Some(Fresnel::None);
            }
            4 | 9 => {
                m.reflective = ks;
                m.fresnel = Some(Fresnel::None);
            }
            5 => {
                m.reflective = ks;
                m.fresnel = Some(Fresnel::Schlick);
            }
            6 | 7 => {
                m.reflective = ks;
                m.transparent = (Rgb::WHITE - ks) * tf;
                m.ior = ni;
                m.fresnel = Some(if illum == 7 {
                    Fresnel::Exact
                } else {
                    Fresnel::None
                });
            }
            _ => {}
        }
        if d < 1.0 && !matches!(illum, 6 | 7) {
            // Dissolve blends the surface with what lies behind it, without bending: scale the
            // local terms by d and let 1 − d through a refraction of index 1. The "glass" models
            // keep their highlight and reflection undissolved.
            if let whitted_core::Texture::Constant(c) = m.diffuse {
                m.diffuse = whitted_core::Texture::Constant(c * d);
            }
            m.ambient = m.ambient.map(|a| a * d);
            if !matches!(illum, 4 | 9) {
                m.specular = m.specular * d;
                m.reflective = m.reflective * d;
            }
            m.transparent = Rgb::splat(1.0 - d);
            m.ior = 1.0;
        } else if d < 1.0 {
            warnings.push(format!(
                "material `{}`: dissolve `d {d}` ignored with refraction (illum {illum}); `Tf` sets the transmission",
                self.name
            ));
        }
        (m, warnings)
    }
}
