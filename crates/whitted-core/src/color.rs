//! Linear RGB colour, the renderer's radiance and reflectance type.
//!
//! `Rgb` is a newtype rather than a `Vec3` so that a colour can never be passed where a direction
//! is expected. Products of colours are component-wise, as the lecture's "component per component
//! multiplication" of the reflection colour.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Sub};

/// A linear RGB triple. `repr(C)`: three `f32`s in order, no padding, so that a slice of them is
/// a slice of floats ([`Rgb::flat`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Rgb {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
}

impl Rgb {
    /// The colours as `[r, g, b, r, g, b, …]`, without a copy: image writers take flat floats,
    /// and copying a 32768×32768 image to make them took 12.9 GB.
    #[allow(unsafe_code)]
    pub fn flat(colors: &[Rgb]) -> &[f32] {
        const _: () = assert!(std::mem::size_of::<Rgb>() == 3 * std::mem::size_of::<f32>());
        const _: () = assert!(std::mem::align_of::<Rgb>() == std::mem::align_of::<f32>());
        // SAFETY: `Rgb` is `repr(C)` with three `f32` fields and, as asserted, no padding and
        // the alignment of `f32`, so `n` colours are `3n` initialised floats at the same address,
        // borrowed for as long as the colours are.
        unsafe { std::slice::from_raw_parts(colors.as_ptr().cast::<f32>(), 3 * colors.len()) }
    }

    /// [`Rgb::flat`] for an owned vector, without a copy: how the Python package hands an image
    /// to NumPy.
    #[allow(unsafe_code)]
    pub fn into_flat(colors: Vec<Rgb>) -> Vec<f32> {
        let mut colors = std::mem::ManuallyDrop::new(colors);
        let (ptr, len, cap) = (colors.as_mut_ptr(), colors.len(), colors.capacity());
        // SAFETY: as for `flat`, `len` colours are `3·len` floats; the allocation, of `cap`
        // colours with the alignment of `f32`, is the layout of `3·cap` floats, which is what
        // the new vector frees; the old one is never dropped.
        unsafe { Vec::from_raw_parts(ptr.cast::<f32>(), 3 * len, 3 * cap) }
    }

    /// Black, (0, 0, 0).
    pub const BLACK: Rgb = Rgb {
        r: 0.0,
        g: 0.0,
        b: 0.0,
    };
    /// White, (1, 1, 1).
    pub const WHITE: Rgb = Rgb {
        r: 1.0,
        g: 1.0,
        b: 1.0,
    };

    /// A colour from its three components.
    #[inline]
    pub const fn new(r: f32, g: f32, b: f32) -> Rgb {
        Rgb { r, g, b }
    }

    /// A grey of value `v`.
    #[inline]
    pub const fn splat(v: f32) -> Rgb {
        Rgb { r: v, g: v, b: v }
    }

    /// Whether all components are exactly zero.
    #[inline]
    pub fn is_black(&self) -> bool {
        self.r == 0.0 && self.g == 0.0 && self.b == 0.0
    }

    /// The largest component.
    #[inline]
    pub fn max_component(&self) -> f32 {
        self.r.max(self.g).max(self.b)
    }

    /// The Euclidean length of the colour as a vector (the 6.837 course's "magnitude").
    #[inline]
    pub fn magnitude(&self) -> f32 {
        (self.r * self.r + self.g * self.g + self.b * self.b).sqrt()
    }

    /// Luminance with the Rec. 709 / sRGB primaries' weights.
    #[inline]
    pub fn luminance(&self) -> f32 {
        0.2126 * self.r + 0.7152 * self.g + 0.0722 * self.b
    }

    /// Applies `f` to each component.
    #[inline]
    pub fn map(self, f: impl Fn(f32) -> f32) -> Rgb {
        Rgb::new(f(self.r), f(self.g), f(self.b))
    }

    /// Component-wise e^(−σ·d): the Beer–Lambert transmittance over distance `d` of a medium with
    /// absorption coefficient `self` = σ per unit distance.
    #[inline]
    pub fn beer_lambert(self, d: f32) -> Rgb {
        self.map(|sigma| {
            if sigma == 0.0 {
                1.0
            } else {
                (-sigma * d).exp()
            }
        })
    }

    /// Whether all components are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.r.is_finite() && self.g.is_finite() && self.b.is_finite()
    }

    /// The components as an array.
    #[inline]
    pub fn to_array(self) -> [f32; 3] {
        [self.r, self.g, self.b]
    }
}

impl From<[f32; 3]> for Rgb {
    fn from(a: [f32; 3]) -> Rgb {
        Rgb::new(a[0], a[1], a[2])
    }
}

impl Add for Rgb {
    type Output = Rgb;
    #[inline]
    fn add(self, o: Rgb) -> Rgb {
        Rgb::new(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}

impl AddAssign for Rgb {
    #[inline]
    fn add_assign(&mut self, o: Rgb) {
        *self = *self + o;
    }
}

impl Sub for Rgb {
    type Output = Rgb;
    #[inline]
    fn sub(self, o: Rgb) -> Rgb {
        Rgb::new(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}

impl Mul for Rgb {
    type Output = Rgb;
    #[inline]
    fn mul(self, o: Rgb) -> Rgb {
        Rgb::new(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}

impl MulAssign for Rgb {
    #[inline]
    fn mul_assign(&mut self, o: Rgb) {
        *self = *self * o;
    }
}

impl Mul<f32> for Rgb {
    type Output = Rgb;
    #[inline]
    fn mul(self, s: f32) -> Rgb {
        Rgb::new(self.r * s, self.g * s, self.b * s)
    }
}

impl Mul<Rgb> for f32 {
    type Output = Rgb;
    #[inline]
    fn mul(self, c: Rgb) -> Rgb {
        c * self
    }
}

impl Div<f32> for Rgb {
    type Output = Rgb;
    #[inline]
    fn div(self, s: f32) -> Rgb {
        Rgb::new(self.r / s, self.g / s, self.b / s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_colours_are_the_components_in_order_borrowed_or_owned() {
        let colors: Vec<Rgb> = (0..5)
            .map(|k| Rgb::new(k as f32, k as f32 + 0.25, -(k as f32)))
            .collect();
        let expected: Vec<f32> = colors.iter().flat_map(|c| c.to_array()).collect();
        assert_eq!(Rgb::flat(&colors), &expected[..]);
        let mut spare = Vec::with_capacity(9);
        spare.extend_from_slice(&colors[..2]);
        // A vector with room to spare keeps it, as three floats a colour.
        let owned = Rgb::into_flat(spare);
        assert_eq!((owned.len(), owned.capacity()), (6, 27));
        assert_eq!(owned, expected[..6]);
        assert!(Rgb::into_flat(Vec::new()).is_empty());
        assert!(Rgb::flat(&[]).is_empty());
    }
}
