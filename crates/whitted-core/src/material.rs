//! Whitted materials: Phong local shading plus mirror reflection and refraction.
//!
//! One struct covers the lecture's whole material model: ambient, diffuse and specular colours
//! with a Phong exponent (or Blinn's half-vector variant), a reflective colour that weights the
//! mirror ray, a transparent colour that weights the refracted ray, an index of refraction, an
//! absorption coefficient for Beer–Lambert attenuation inside, and how Fresnel weighting applies.
//!
//! The diffuse colour is a [`Texture`]; the ambient, specular, reflective and transparent colours
//! may be textures too ([`ColorMaps`]): a map replaces its constant colour at each hit, when
//! [`crate::Scene::shading_material`] resolves the material there.
//!
//! ```toml
//! [materials.glass]
//! diffuse = [0, 0, 0]
//! specular = [1, 1, 1]
//! shininess = 200
//! reflective = [1, 1, 1]
//! transparent = [1, 1, 1]
//! ior = "glass"          # or a number: 1.5
//! fresnel = "exact"      # none | schlick | exact; defaults to [render].fresnel
//! absorption = [0.4, 0.1, 0.05]   # per unit distance, inside
//! ```

pub mod fresnel;
pub mod ior;
pub mod mix;

pub use fresnel::Fresnel;
pub use mix::MaterialMix;

use crate::color::Rgb;
use crate::texture::Texture;

/// Which specular lobe local shading uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpecularModel {
    /// Phong: (R · wo)^n with R the mirror direction of the light.
    #[default]
    Phong,
    /// Blinn: (N · H)^n with H the half vector between light and viewer.
    Blinn,
    /// Blinn's lobe as the 6.837 course's `PhongMaterial::Shade` writes it,
    /// `ks·max(0, N·H)^n`, added for every light, also where N·L ≤ 0 (only the diffuse term is
    /// clamped), so a light just behind a surface still puts a highlight on it at grazing angles.
    BlinnUngated,
}

/// A Whitted material.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Reflectance for the scene's ambient light; `None` uses the diffuse colour.
    pub ambient: Option<Rgb>,
    /// Diffuse (Lambert) reflectance.
    pub diffuse: Texture,
    /// Specular colour of the highlight.
    pub specular: Rgb,
    /// Phong exponent.
    pub shininess: f32,
    /// Phong or Blinn highlight.
    pub specular_model: SpecularModel,
    /// Weight of the mirror-reflected ray.
    pub reflective: Rgb,
    /// Weight of the refracted ray; a material is a dielectric when this is not black.
    pub transparent: Rgb,
    /// Index of refraction of the inside.
    pub ior: f32,
    /// Absorption coefficient σ per unit distance inside (Beer–Lambert).
    pub absorption: Rgb,
    /// Fresnel weighting; `None` uses the render's default.
    pub fresnel: Option<Fresnel>,
    /// When set, this material is a blend of two other materials by a solid pattern, and the
    /// fields above are ignored (see [`MaterialMix`]).
    pub mix: Option<MaterialMix>,
    /// Radiance the surface emits towards every viewer (MTL `Ke`). It is seen, and reflected by
    /// other surfaces' mirror and refraction rays, but lights nothing: only lights cast light.
    pub emission: Rgb,
    /// Textures on the colours other than the diffuse one, boxed because few materials have any.
    /// Where a map is given, the constant field it replaces holds the map's average colour, which
    /// is what code that sees no particular point (previews, validation) reads.
    pub maps: Option<Box<ColorMaps>>,
}

/// Textures on a material's ambient, specular, reflective and transparent colours; `None` keeps
/// the material's constant colour.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColorMaps {
    /// Replaces [`Material::ambient`].
    pub ambient: Option<Texture>,
    /// Replaces [`Material::specular`].
    pub specular: Option<Texture>,
    /// Replaces [`Material::reflective`].
    pub reflective: Option<Texture>,
    /// Replaces [`Material::transparent`].
    pub transparent: Option<Texture>,
}

impl ColorMaps {
    /// The maps that are given, in field order.
    pub fn iter(&self) -> impl Iterator<Item = &Texture> {
        [
            &self.ambient,
            &self.specular,
            &self.reflective,
            &self.transparent,
        ]
        .into_iter()
        .flatten()
    }
}

impl Default for Material {
    fn default() -> Self {
        Material::matte(Rgb::splat(0.8))
    }
}

impl Material {
    /// A purely diffuse material.
    pub fn matte(diffuse: Rgb) -> Material {
        Material {
            ambient: None,
            diffuse: Texture::Constant(diffuse),
            specular: Rgb::BLACK,
            shininess: 1.0,
            specular_model: SpecularModel::Phong,
            reflective: Rgb::BLACK,
            transparent: Rgb::BLACK,
            ior: 1.0,
            absorption: Rgb::BLACK,
            fresnel: None,
            mix: None,
            emission: Rgb::BLACK,
            maps: None,
        }
    }

    /// Diffuse plus a Phong highlight.
    pub fn phong(diffuse: Rgb, specular: Rgb, shininess: f32) -> Material {
        Material {
            specular,
            shininess,
            ..Material::matte(diffuse)
        }
    }

    /// A mirror of reflective colour `reflective`, black otherwise.
    pub fn mirror(reflective: Rgb) -> Material {
        Material {
            reflective,
            fresnel: Some(Fresnel::None),
            ..Material::matte(Rgb::BLACK)
        }
    }

    /// Clear glass of index `ior`, Fresnel-weighted by the render's default mode.
    pub fn glass(ior: f32) -> Material {
        Material {
            reflective: Rgb::WHITE,
            transparent: Rgb::WHITE,
            ior,
            ..Material::matte(Rgb::BLACK)
        }
    }

    /// A blend of materials `a` and `b` (both defined before this one) by `mix`'s pattern.
    pub fn mixed(mix: MaterialMix) -> Material {
        Material {
            mix: Some(mix),
            ..Material::matte(Rgb::BLACK)
        }
    }

    /// Whether the refracted ray is traced.
    pub fn is_transparent(&self) -> bool {
        !self.transparent.is_black()
    }

    /// All textures of the material: the diffuse one and any maps.
    pub fn textures(&self) -> impl Iterator<Item = &Texture> {
        std::iter::once(&self.diffuse).chain(self.maps.iter().flat_map(|m| m.iter()))
    }

    /// This material with its maps evaluated by `lookup` (a texture's colour at the hit point)
    /// into constant colours, and no maps left.
    pub fn with_maps_resolved(&self, lookup: impl Fn(&Texture) -> Rgb) -> Material {
        let mut m = self.clone();
        if let Some(maps) = m.maps.take() {
            if let Some(t) = &maps.ambient {
                m.ambient = Some(lookup(t));
            }
            if let Some(t) = &maps.specular {
                m.specular = lookup(t);
            }
            if let Some(t) = &maps.reflective {
                m.reflective = lookup(t);
            }
            if let Some(t) = &maps.transparent {
                m.transparent = lookup(t);
            }
        }
        m
    }
}
