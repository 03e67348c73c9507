//! The stack of media a ray is inside, for nested dielectrics.
//!
//! Entering a transparent surface (a front-face hit) pushes its material; leaving it (a back-face
//! hit) removes that material's topmost entry. The indices of refraction on the two sides of a
//! surface are then the top of the stack before and after the crossing, so an air bubble in glass
//! refracts with 1.5 → 1.0 and glass in water with 1.33 → 1.5. The stack is a small fixed array,
//! copied with each ray, so tracing never allocates.

use crate::color::Rgb;
use crate::material::Material;
use crate::scene::MaterialId;

/// Deepest nesting tracked; deeper entries are ignored (their surfaces refract as if the
/// outermost tracked medium continued).
pub const MAX_NESTED_MEDIA: usize = 8;

/// One medium: its index of refraction and absorption, and which material it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Medium {
    /// Index of refraction.
    pub ior: f32,
    /// Absorption coefficient per unit distance.
    pub absorption: Rgb,
    /// The material that bounds it, or `None` for the surrounding space.
    pub material: Option<MaterialId>,
}

impl Medium {
    /// The space around everything: vacuum (and air, at the lecture's index of 1).
    pub const OUTSIDE: Medium = Medium {
        ior: 1.0,
        absorption: Rgb::BLACK,
        material: None,
    };
}

/// The media a ray is currently inside, innermost last.
#[derive(Clone, Copy, Debug)]
pub struct MediumStack {
    entries: [Medium; MAX_NESTED_MEDIA],
    len: u8,
}

impl Default for MediumStack {
    fn default() -> Self {
        MediumStack {
            entries: [Medium::OUTSIDE; MAX_NESTED_MEDIA],
            len: 0,
        }
    }
}

impl PartialEq for MediumStack {
    /// Two stacks are equal when their live entries are; slots past the top do not matter.
    fn eq(&self, o: &MediumStack) -> bool {
        self.entries[..self.len as usize] == o.entries[..o.len as usize]
    }
}

impl MediumStack {
    /// The medium the ray travels in.
    #[inline]
    pub fn current(&self) -> Medium {
        if self.len == 0 {
            Medium::OUTSIDE
        } else {
            self.entries[self.len as usize - 1]
        }
    }

    /// How many media are nested.
    pub fn depth(&self) -> usize {
        self.len as usize
    }

    /// Crossing the surface of `material` (id `id`): returns (η_i, η_t, stack after crossing).
    ///
    /// A back-face hit on a material that is not on the stack (the camera started inside it) is
    /// treated as leaving it into the current medium.
    #[inline]
    pub fn cross(
        &self,
        front_face: bool,
        id: MaterialId,
        material: &Material,
    ) -> (f32, f32, MediumStack) {
        let mut after = *self;
        if front_face {
            if (after.len as usize) < MAX_NESTED_MEDIA {
                after.entries[after.len as usize] = Medium {
                    ior: material.ior,
                    absorption: material.absorption,
                    material: Some(id),
                };
                after.len += 1;
            }
            (self.current().ior, material.ior, after)
        } else {
            let n = after.len as usize;
            if let Some(pos) = after.entries[..n]
                .iter()
                .rposition(|m| m.material == Some(id))
            {
                after.entries.copy_within(pos + 1..n, pos);
                after.len -= 1;
            }
            (material.ior, after.current().ior, after)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn air_bubble_in_glass_swaps_the_indices() {
        let glass = Material::glass(1.5);
        let air = Material::glass(1.0);
        let (g, a) = (MaterialId(0), MaterialId(1));
        let s0 = MediumStack::default();
        let (i, t, s1) = s0.cross(true, g, &glass);
        assert_eq!((i, t), (1.0, 1.5));
        let (i, t, s2) = s1.cross(true, a, &air);
        assert_eq!((i, t), (1.5, 1.0));
        let (i, t, s3) = s2.cross(false, a, &air);
        assert_eq!((i, t), (1.0, 1.5));
        let (i, t, s4) = s3.cross(false, g, &glass);
        assert_eq!((i, t), (1.5, 1.0));
        assert_eq!(s4, s0);
    }

    #[test]
    fn glass_in_water() {
        let water = Material::glass(1.33);
        let glass = Material::glass(1.5);
        let (w, g) = (MaterialId(0), MaterialId(1));
        let (_, _, s1) = MediumStack::default().cross(true, w, &water);
        let (i, t, s2) = s1.cross(true, g, &glass);
        assert_eq!((i, t), (1.33, 1.5));
        let (i, t, _) = s2.cross(false, g, &glass);
        assert_eq!((i, t), (1.5, 1.33));
    }
}
