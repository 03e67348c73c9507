//! Materials that blend two other materials by a solid pattern: the 6.837 course's procedural
//! materials (`Checkerboard`, `Noise`, `Marble`, `Wood`), which choose between, or interpolate,
//! two whole materials (diffuse, specular, reflective, transparent colours and all) rather than
//! only a colour.
//!
//! At a hit point p the scene evaluates t = pattern(texture_from_world · p) and shades with
//! lerp(a, b, t), each of a and b resolved at p in turn (they may be mixes themselves). A mix may
//! only refer to materials listed before it, which [`crate::Scene::new`] checks, so resolution
//! always terminates.
//!
//! The course's own procedural materials only blend the local shading of the two: their `Shade`
//! returns ambient, diffuse and specular of the blended Phong material, and the ray tracer asks
//! the *mix* (whose reflective and transparent colours are black) whether to spawn reflection
//! and refraction. [`MaterialMix::shading_only`] reproduces that: the reference images of the
//! suite's logo scene (output6_18a, output7_04a) show a floor that does not reflect although both
//! of its wood materials have a reflective colour (see docs/mit6837.md).

use crate::color::Rgb;
use crate::material::Material;
use crate::math::{Point3, Transform};
use crate::scene::{MaterialId, Scene};
use crate::texture::{SolidPattern, Texture};
use std::borrow::Cow;

/// Two materials blended by a solid pattern.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialMix {
    /// The blend factor as a function of texture-space position.
    pub pattern: SolidPattern,
    /// World space to texture space.
    pub texture_from_world: Transform,
    /// The material where the pattern is 0.
    pub a: MaterialId,
    /// The material where the pattern is 1.
    pub b: MaterialId,
    /// Blend only the local shading (ambient, diffuse, specular): the mix neither reflects nor
    /// refracts, whatever its two materials do. The 6.837 course's procedural materials behave
    /// so; a blend of whole materials is `false`.
    pub shading_only: bool,
}

/// (1 − t)·x + t·y.
fn lerp_rgb(x: Rgb, y: Rgb, t: f32) -> Rgb {
    x * (1.0 - t) + y * t
}

/// The material `(1 − t)·a + t·b`, field by field, with `lookup` giving the colour of a
/// texture at the point. For t exactly 0 or 1 (a checkerboard) this is `a` or `b` unchanged.
/// `a` and `b` are resolved already: their maps are constant colours.
pub fn blend(a: &Material, b: &Material, t: f32, lookup: &impl Fn(&Texture) -> Rgb) -> Material {
    if t <= 0.0 {
        return a.clone();
    }
    if t >= 1.0 {
        return b.clone();
    }
    let lerp = |x: f32, y: f32| x * (1.0 - t) + y * t;
    Material {
        ambient: match (a.ambient, b.ambient) {
            (None, None) => None,
            (x, y) => Some(lerp_rgb(
                x.unwrap_or_else(|| lookup(&a.diffuse)),
                y.unwrap_or_else(|| lookup(&b.diffuse)),
                t,
            )),
        },
        diffuse: Texture::Constant(lerp_rgb(lookup(&a.diffuse), lookup(&b.diffuse), t)),
        specular: lerp_rgb(a.specular, b.specular, t),
        shininess: lerp(a.shininess, b.shininess),
        specular_model: a.specular_model,
        reflective: lerp_rgb(a.reflective, b.reflective, t),
        transparent: lerp_rgb(a.transparent, b.transparent, t),
        ior: lerp(a.ior, b.ior),
        absorption: lerp_rgb(a.absorption, b.absorption, t),
        fresnel: a.fresnel,
        emission: lerp_rgb(a.emission, b.emission, t),
        mix: None,
        maps: None,
    }
}

impl Scene {
    /// The material to shade with at world point `p`: material `id` itself when it is a plain
    /// one; with its [`crate::material::ColorMaps`] evaluated there when it has maps; or, for a
    /// [`MaterialMix`], the blend of its two materials there. `lookup` gives a texture's colour
    /// at the hit (the integrator filters image textures over the ray's footprint).
    // The test for a plain material is inlined into the integrator; the rest, which few
    // materials need, is not, to keep the hot loop small.
    #[inline(always)]
    pub fn shading_material(
        &self,
        id: MaterialId,
        p: Point3,
        lookup: &impl Fn(&Texture) -> Rgb,
    ) -> Cow<'_, Material> {
        let m = self.material(id);
        if m.mix.is_none() && m.maps.is_none() {
            Cow::Borrowed(m)
        } else {
            Cow::Owned(self.resolve_material(m, p, lookup))
        }
    }

    /// [`Scene::shading_material`] of a material with maps or a mix.
    #[inline(never)]
    fn resolve_material(
        &self,
        m: &Material,
        p: Point3,
        lookup: &impl Fn(&Texture) -> Rgb,
    ) -> Material {
        match &m.mix {
            None => m.with_maps_resolved(lookup),
            Some(mix) => {
                let t = mix.pattern.eval(mix.texture_from_world.point(p));
                let a = self.shading_material(mix.a, p, lookup);
                let b = self.shading_material(mix.b, p, lookup);
                let mut blended = blend(&a, &b, t, lookup);
                if mix.shading_only {
                    blended.reflective = Rgb::BLACK;
                    blended.transparent = Rgb::BLACK;
                }
                blended
            }
        }
    }

    /// [`Scene::shading_material`] at texture coordinates `uv` and point `p`, with image
    /// textures read at their finest level: for callers that know no ray footprint (shadow
    /// rays through tinted glass, the course's grid view, tests).
    pub fn material_at(&self, id: MaterialId, uv: [f32; 2], p: Point3) -> Cow<'_, Material> {
        self.shading_material(id, p, &|t: &Texture| t.eval_in(&self.images, uv, p, 0.0))
    }
}
