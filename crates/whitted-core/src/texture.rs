//! Textures: colours that vary over a surface.
//!
//! A closed set evaluated at a hit's texture coordinates `uv` and world point `p`: the constant
//! colour, the checkerboard of Whitted's floor, solid procedural patterns, and image textures
//! ([`image`]), which read pictures from the scene's image arena and so are evaluated through
//! [`Texture::eval_in`].
//!
//! ```toml
//! diffuse = { checker = { even = [1, 1, 0], odd = [1, 0, 0], size = 1.0 } }             # on uv
//! diffuse = { checker = { even = [1, 1, 1], odd = [0, 0, 0], size = 0.5, solid = true } }  # 3-D
//! diffuse = { image = { file = "earth.png", wrap = "repeat", scale = [2, 1] } }           # on uv
//! diffuse = { marble = { colors = [[0.9, 0.9, 0.85], [0.2, 0.2, 0.3]], octaves = 5 } }   # 3-D
//! reflective = { noise = { colors = [0.9, 0.1], transform = [{ scale = 0.25 }] } }       # 3-D
//! ```
//!
//! Any colour of a material may be a texture: [`crate::Material::diffuse`] is one, and the
//! others are [`crate::ColorMaps`].

pub mod image;
pub mod perlin;
pub mod solid;

pub use image::{ImageId, ImageTexture, MipMap, TexFilter, UvTransform, Wrap};
pub use solid::{SolidPattern, SolidTexture};

use crate::color::Rgb;
use crate::math::Point3;

/// A texture.
#[derive(Clone, Debug, PartialEq)]
pub enum Texture {
    /// The same colour everywhere.
    Constant(Rgb),
    /// Alternating squares (or cubes) of two colours.
    Checker(Checker),
    /// Two colours blended by a solid procedural pattern (checkerboard, noise, marble, wood).
    Solid(SolidTexture),
    /// A picture from the scene's image arena.
    Image(ImageTexture),
}

/// A checkerboard of squares of side `size` in texture coordinates, or of cubes in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    /// Colour of cells whose index sum is even.
    pub even: Rgb,
    /// Colour of the other cells.
    pub odd: Rgb,
    /// Cell side length.
    pub size: f32,
    /// Cells are cubes in world space (a solid texture) rather than squares in uv.
    pub solid: bool,
}

impl Texture {
    /// The colour at texture coordinates `uv` and world point `p`, for a footprint `width`
    /// uv units wide (which only image textures use), reading pictures from `images`.
    #[inline]
    pub fn eval_in(&self, images: &[MipMap], uv: [f32; 2], p: Point3, width: f32) -> Rgb {
        match self {
            Texture::Image(t) => t.eval(images, uv, width),
            other => other.eval(uv, p),
        }
    }

    /// The colour at texture coordinates `uv` and world point `p`, without the scene's
    /// pictures: an image texture gives its mean colour here (use [`Texture::eval_in`], or
    /// [`crate::Scene::texture`], to sample it).
    #[inline]
    pub fn eval(&self, uv: [f32; 2], p: Point3) -> Rgb {
        match self {
            Texture::Image(t) => t.mean,
            Texture::Constant(c) => *c,
            Texture::Checker(c) => {
                let cell = |x: f32| crate::math::floor_i64(x / c.size);
                let sum = if c.solid {
                    cell(p.x) + cell(p.y) + cell(p.z)
                } else {
                    cell(uv[0]) + cell(uv[1])
                };
                if sum.rem_euclid(2) == 0 {
                    c.even
                } else {
                    c.odd
                }
            }
            Texture::Solid(s) => s.eval(p),
        }
    }

    /// Whether evaluating needs the surface's texture coordinates.
    #[inline]
    pub fn needs_uv(&self) -> bool {
        match self {
            Texture::Constant(_) | Texture::Solid(_) => false,
            Texture::Checker(c) => !c.solid,
            Texture::Image(_) => true,
        }
    }

    /// A representative colour (for the albedo output and ambient defaults of constant textures).
    pub fn average(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checker(c) => (c.even + c.odd) * 0.5,
            Texture::Solid(s) => (s.a + s.b) * 0.5,
            Texture::Image(t) => t.mean,
        }
    }
}
