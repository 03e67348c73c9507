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

    fn of(id: MaterialId, materials: &[Material]) -> Medium {
        match materials.get(id.0 as usize) {
            Some(m) => Medium {
                ior: m.ior,
                absorption: m.absorption,
                material: Some(id),
            },
            None => Medium::OUTSIDE,
        }
    }
}

/// The media a ray is currently inside, innermost last, as material ids: 36 bytes, so that
/// copying it with every ray costs next to nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct MediumStack {
    ids: [MaterialId; MAX_NESTED_MEDIA],
    len: u8,
}

impl PartialEq for MediumStack {
    /// Two stacks are equal when their live entries are; slots past the top do not matter.
    fn eq(&self, o: &MediumStack) -> bool {
        self.ids[..self.len as usize] == o.ids[..o.len as usize]
    }
}

impl MediumStack {
    /// The medium the ray travels in; `materials` are the scene's.
    #[inline]
    pub fn current(&self, materials: &[Material]) -> Medium {
        if self.len == 0 {
            Medium::OUTSIDE
        } else {
            Medium::of(self.ids[self.len as usize - 1], materials)
        }
    }

    /// How many media are nested.
    pub fn depth(&self) -> usize {
        self.len as usize
    }

    /// Crossing the surface of material `id`: returns (η_i, η_t, stack after crossing).
    ///
    /// A back-face hit on a material that is not on the stack (the camera started inside it) is
    /// treated as leaving it into the current medium.
    #[inline]
    pub fn cross(
        &self,
        front_face: bool,
        id: MaterialId,
        materials: &[Material],
    ) -> (f32, f32, MediumStack) {
        let mut after = *self;
        let ior = Medium::of(id, materials).ior;
        if front_face {
            if (after.len as usize) < MAX_NESTED_MEDIA {
                after.ids[after.len as usize] = id;
                after.len += 1;
            }
            (self.current(materials).ior, ior, after)
        } else {
            let n = after.len as usize;
            if let Some(pos) = after.ids[..n].iter().rposition(|&m| m == id) {
                after.ids.copy_within(pos + 1..n, pos);
                after.len -= 1;
            }
            (ior, after.current(materials).ior, after)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn air_bubble_in_glass_swaps_the_indices() {
        let materials = [Material::glass(1.5), Material::glass(1.0)];
        let (g, a) = (MaterialId(0), MaterialId(1));
        let s0 = MediumStack::default();
        let (i, t, s1) = s0.cross(true, g, &materials);
        assert_eq!((i, t), (1.0, 1.5));
        let (i, t, s2) = s1.cross(true, a, &materials);
        assert_eq!((i, t), (1.5, 1.0));
        let (i, t, s3) = s2.cross(false, a, &materials);
        assert_eq!((i, t), (1.0, 1.5));
        let (i, t, s4) = s3.cross(false, g, &materials);
        assert_eq!((i, t), (1.5, 1.0));
        assert_eq!(s4, s0);
    }

    #[test]
    fn glass_in_water() {
        let materials = [Material::glass(1.33), Material::glass(1.5)];
        let (w, g) = (MaterialId(0), MaterialId(1));
        let (_, _, s1) = MediumStack::default().cross(true, w, &materials);
        let (i, t, s2) = s1.cross(true, g, &materials);
        assert_eq!((i, t), (1.33, 1.5));
        let (i, t, _) = s2.cross(false, g, &materials);
        assert_eq!((i, t), (1.5, 1.33));
    }
}
