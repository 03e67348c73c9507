//! Textures: colours that vary over a surface.
//!
//! A closed set evaluated at a hit's texture coordinates `uv` and world point `p`. Image textures
//! come with the textures issue; here are the constant colour and the checkerboard of Whitted's
//! floor.
//!
//! ```toml
//! diffuse = { checker = { even = [1, 1, 0], odd = [1, 0, 0], size = 1.0 } }             # on uv
//! diffuse = { checker = { even = [1, 1, 1], odd = [0, 0, 0], size = 0.5, solid = true } }  # 3-D
//! ```

pub mod perlin;
pub mod solid;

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
    /// The colour at texture coordinates `uv` and world point `p`.
    #[inline]
    pub fn eval(&self, uv: [f32; 2], p: Point3) -> Rgb {
        match self {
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
        }
    }

    /// A representative colour (for the albedo output and ambient defaults of constant textures).
    pub fn average(&self) -> Rgb {
        match self {
            Texture::Constant(c) => *c,
            Texture::Checker(c) => (c.even + c.odd) * 0.5,
            Texture::Solid(s) => (s.a + s.b) * 0.5,
        }
    }
}
