//! Area lights: rectangles, disks and spheres that cast soft shadows.
//!
//! An area light is an array of point lights spread over its surface, the model of POV-Ray's
//! `area_light`: each of its `samples` shadow rays goes to one point of the surface, and that
//! point lights the shading point as a point light of colour `color / samples` with the light's
//! attenuation would. The fraction of unblocked points makes the penumbra. With one sample the
//! light *is* a point light at that sample's position. The emission is isotropic, like a point
//! light's, so flat emitters light both sides.
//!
//! The points are stratified: sample i of n lies in the i-th of n strata along the first axis of
//! the light's parameter square and in the π(i)-th along the second, for a pseudo-random
//! permutation π (an N-rooks or Latin-hypercube pattern, which is stratified in each axis for
//! any n), jittered inside its cell. Both the permutation and the jitter are pure functions of
//! a stream key that the integrator derives from (seed, pixel, sample) and the shading point's
//! place in the ray tree, so a pixel's value does not depend on threads or tiles.
//!
//! - rectangle: `corner + u·edge_u + v·edge_v`;
//! - disk: the square mapped to the disk by Shirley and Chiu's concentric map, which keeps the
//!   strata compact;
//! - sphere: the disk of the sphere's radius through its centre, facing the shading point (its
//!   silhouette seen from afar, as POV-Ray's `circular orient` area lights do).
//!
//! Camera and mirror rays see the light's surface (all of a sphere) in its colour, unless
//! `visible = false`. Shadow rays do not: a light never shadows other lights.

use super::{Attenuation, LightSample};
use crate::color::Rgb;
use crate::math::{coordinate_system, Float, Point3, Vec3};
use crate::ray::Ray;
use crate::sampling::rng::{hash, Pcg32};

/// Most shadow rays per area light per shading point.
pub const MAX_AREA_LIGHT_SAMPLES: u32 = 4096;

/// The surface of an area light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AreaShape {
    /// The parallelogram `corner + u·edge_u + v·edge_v`, u, v ∈ [0, 1].
    Rect {
        /// One corner.
        corner: Point3,
        /// The first edge from the corner.
        edge_u: Vec3,
        /// The second edge from the corner.
        edge_v: Vec3,
    },
    /// A flat disk.
    Disk {
        /// Its centre.
        center: Point3,
        /// Unit normal.
        normal: Vec3,
        /// Radius, positive.
        radius: Float,
    },
    /// A ball.
    Sphere {
        /// Its centre.
        center: Point3,
        /// Radius, positive.
        radius: Float,
    },
}

/// An area light (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaLight {
    /// Where it emits from.
    pub shape: AreaShape,
    /// Colour times intensity of the whole light, shared out among its samples.
    pub color: Rgb,
    /// Distance falloff of each sample, as for point lights.
    pub attenuation: Attenuation,
    /// Shadow rays per shading point, 1 to [`MAX_AREA_LIGHT_SAMPLES`].
    pub samples: u32,
    /// Whether camera and mirror rays see the surface.
    pub visible: bool,
}

/// Shirley and Chiu's concentric map from [0, 1]² to the unit disk.
pub fn concentric_disk(u: f32, v: f32) -> (f32, f32) {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let quarter = std::f32::consts::FRAC_PI_4;
    let (r, theta) = if a.abs() > b.abs() {
        (a, quarter * (b / a))
    } else {
        (b, 2.0 * quarter - quarter * (a / b))
    };
    (r * theta.cos(), r * theta.sin())
}

/// A pseudo-random permutation of 0..n, evaluated at `i`, chosen by `key`: a bijection on the
/// smallest power-of-two range holding n (xor-shifts and odd multiplications of the masked
/// bits are invertible), walked until it lands inside 0..n (after Kensler, "Correlated
/// Multi-Jittered Sampling", 2013).
pub fn permute(i: u32, n: u32, key: u32) -> u32 {
    if n <= 1 {
        return 0;
    }
    let mut w = n - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let mut i = i;
    loop {
        i ^= key;
        i = i.wrapping_mul(0xe170_893d);
        i ^= key >> 16;
        i ^= (i & w) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= key >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | (key >> 27));
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < n {
            return i;
        }
    }
}

/// Point i of an n-point N-rooks pattern in [0, 1)² under `key`.
pub fn stratified(i: u32, n: u32, key: u64) -> [f32; 2] {
    let mut rng = Pcg32::new(hash(&[key, 0x6172_6561]), key);
    rng.advance(2 * i as u64);
    let (ju, jv) = (rng.next_f32(), rng.next_f32());
    let j = permute(i, n, (key ^ (key >> 32)) as u32);
    let cell = |k: u32, jitter: f32| ((k as f32 + jitter) / n as f32).min(1.0 - f32::EPSILON / 2.0);
    [cell(i, ju), cell(j, jv)]
}

impl AreaLight {
    /// The point of the surface at parameters `(u, v)` ∈ [0, 1]², as lit from `p` (only the
    /// sphere's disk depends on `p`).
    pub fn point(&self, u: f32, v: f32, p: Point3) -> Point3 {
        match self.shape {
            AreaShape::Rect {
                corner,
                edge_u,
                edge_v,
            } => corner + u * edge_u + v * edge_v,
            AreaShape::Disk {
                center,
                normal,
                radius,
            } => {
                let (a, b) = coordinate_system(normal);
                let (x, y) = concentric_disk(u, v);
                center + radius * (x * a + y * b)
            }
            AreaShape::Sphere { center, radius } => {
                let facing = (p - center).normalize_or_zero();
                let facing = if facing == Vec3::ZERO {
                    Vec3::Y
                } else {
                    facing
                };
                let (a, b) = coordinate_system(facing);
                let (x, y) = concentric_disk(u, v);
                center + radius * (x * a + y * b)
            }
        }
    }

    /// Light reaching `p` from sample `i` of the light's `samples`, its positions chosen by
    /// `key`; `None` if `p` is on the sample point itself.
    pub fn sample_li(&self, p: Point3, i: u32, key: u64) -> Option<LightSample> {
        let [u, v] = stratified(i, self.samples.max(1), key);
        self.sample_li_from(p, self.point(u, v, p))
    }

    /// Light reaching `p` from the surface point `q`: a point light at `q` of this light's
    /// colour divided by its sample count.
    pub fn sample_li_from(&self, p: Point3, q: Point3) -> Option<LightSample> {
        let to = q - p;
        let d = to.length();
        if !(d > 0.0) {
            return None;
        }
        let share = 1.0 / self.samples.max(1) as f32;
        Some(LightSample {
            wi: to / d,
            li: self.color * (share * self.attenuation.factor(d)),
            position: Some(q),
        })
    }

    /// The ray parameter where `ray` meets the light's surface in `(0, t_max)`, if it does.
    pub fn intersect(&self, ray: &Ray, t_max: Float) -> Option<Float> {
        let plane_hit = |origin: Point3, n: Vec3| {
            let denom = n.dot(ray.dir);
            if denom == 0.0 {
                return None;
            }
            let t = n.dot(origin - ray.origin) / denom;
            (t > 0.0 && t < t_max).then_some(t)
        };
        match self.shape {
            AreaShape::Rect {
                corner,
                edge_u,
                edge_v,
            } => {
                let n = edge_u.cross(edge_v);
                let t = plane_hit(corner, n)?;
                let d = ray.at(t) - corner;
                // Coordinates of d in the (edge_u, edge_v) basis, by the normal's cross products.
                let nn = n.length_squared();
                let u = d.cross(edge_v).dot(n) / nn;
                let v = edge_u.cross(d).dot(n) / nn;
                ((0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then_some(t)
            }
            AreaShape::Disk {
                center,
                normal,
                radius,
            } => {
                let t = plane_hit(center, normal)?;
                ((ray.at(t) - center).length_squared() <= radius * radius).then_some(t)
            }
            AreaShape::Sphere { center, radius } => crate::shape::Sphere { center, radius }
                .intersect(ray, t_max)
                .map(|(t, _)| t),
        }
    }

    /// Checks the numbers, returning a sentence about the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_AREA_LIGHT_SAMPLES).contains(&self.samples) {
            return Err(format!(
                "an area light takes 1 to {MAX_AREA_LIGHT_SAMPLES} samples, found {}",
                self.samples
            ));
        }
        if !self.color.is_finite() {
            return Err("an area light's colour is not finite".into());
        }
        let ok = match self.shape {
            AreaShape::Rect {
                corner,
                edge_u,
                edge_v,
            } => corner.is_finite() && edge_u.cross(edge_v).length() > 0.0,
            AreaShape::Disk {
                center,
                normal,
                radius,
            } => center.is_finite() && normal.is_normalized() && radius > 0.0 && radius.is_finite(),
            AreaShape::Sphere { center, radius } => {
                center.is_finite() && radius > 0.0 && radius.is_finite()
            }
        };
        if ok {
            Ok(())
        } else {
            Err("an area light's shape is degenerate or not finite (zero-area rectangle, zero radius, non-unit disk normal)".into())
        }
    }
}

/// The colour seen along `ray` from the nearest visible area light before `t_max` (where the
/// ray meets the scene's geometry), with its ray parameter.
pub fn seen(lights: &[super::Light], ray: &Ray, t_max: Float) -> Option<(Rgb, Float)> {
    let mut best: Option<(Rgb, Float)> = None;
    for light in lights {
        if let super::Light::Area(a) = light {
            if !a.visible {
                continue;
            }
            let limit = best.map_or(t_max, |b| b.1);
            if let Some(t) = a.intersect(ray, limit) {
                best = Some((a.color, t));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation_for_every_size_and_key() {
        for n in [1u32, 2, 3, 5, 16, 17, 100, 1000] {
            for key in [0u32, 1, 0xdead_beef, 12345] {
                let mut seen = vec![false; n as usize];
                for i in 0..n {
                    let j = permute(i, n, key) as usize;
                    assert!(!seen[j], "n {n} key {key}: {j} twice");
                    seen[j] = true;
                }
            }
        }
    }

    #[test]
    fn stratified_points_fill_every_row_and_column_once() {
        for n in [1u32, 4, 7, 64] {
            let pts: Vec<_> = (0..n).map(|i| stratified(i, n, 99)).collect();
            let mut rows = vec![0; n as usize];
            let mut cols = vec![0; n as usize];
            for [u, v] in &pts {
                assert!((0.0..1.0).contains(u) && (0.0..1.0).contains(v));
                cols[(u * n as f32) as usize] += 1;
                rows[(v * n as f32) as usize] += 1;
            }
            assert!(rows.iter().chain(&cols).all(|&c| c == 1), "n {n}");
            // A different key gives a different pattern, the same key the same one.
            assert_eq!(
                pts,
                (0..n).map(|i| stratified(i, n, 99)).collect::<Vec<_>>()
            );
            if n > 1 {
                assert_ne!(pts, (0..n).map(|i| stratified(i, n, 7)).collect::<Vec<_>>());
            }
        }
    }

    fn lights() -> [AreaLight; 3] {
        let base = AreaLight {
            shape: AreaShape::Rect {
                corner: Point3::new(-1.0, 4.0, -0.5),
                edge_u: Vec3::new(2.0, 0.0, 0.0),
                edge_v: Vec3::new(0.0, 0.0, 1.0),
            },
            color: Rgb::new(3.0, 2.0, 1.0),
            attenuation: Attenuation {
                constant: 1.0,
                linear: 0.2,
                quadratic: 0.05,
            },
            samples: 1,
            visible: true,
        };
        [
            base,
            AreaLight {
                shape: AreaShape::Disk {
                    center: Point3::new(0.0, 4.0, 0.0),
                    normal: -Vec3::Y,
                    radius: 0.7,
                },
                ..base
            },
            AreaLight {
                shape: AreaShape::Sphere {
                    center: Point3::new(0.5, 4.0, 0.0),
                    radius: 0.5,
                },
                ..base
            },
        ]
    }

    #[test]
    fn one_sample_is_a_point_light_at_the_sample_position() {
        let p = Point3::new(0.3, 0.0, 0.2);
        for light in lights() {
            for key in [0u64, 5, 1 << 40] {
                let s = light.sample_li(p, 0, key).unwrap();
                let q = s.position.unwrap();
                let point = super::super::Light::Point(super::super::PointLight {
                    position: q,
                    color: light.color,
                    attenuation: light.attenuation,
                });
                let ps = point.sample_li(p).unwrap();
                assert_eq!((s.wi, s.li, s.position), (ps.wi, ps.li, ps.position));
            }
        }
    }

    #[test]
    fn samples_lie_on_the_surface_and_the_surface_is_hit_where_sampled() {
        let p = Point3::new(0.3, 0.0, 0.2);
        for light in lights() {
            for i in 0..16 {
                let [u, v] = stratified(i, 16, 3);
                let q = light.point(u, v, p);
                match light.shape {
                    AreaShape::Rect { .. } => {
                        assert!((q.y - 4.0).abs() < 1e-6 && q.x.abs() <= 1.0 && q.z.abs() <= 0.5)
                    }
                    AreaShape::Disk { center, .. } => {
                        assert!((q.y - 4.0).abs() < 1e-6 && (q - center).length() <= 0.7 + 1e-6)
                    }
                    AreaShape::Sphere { center, .. } => {
                        assert!((q - center).length() <= 0.5 + 1e-6);
                        // On the disk facing p.
                        assert!((q - center).dot((p - center).normalize()).abs() < 1e-5);
                    }
                }
                // A ray from p to a flat light's sample meets the light there.
                if !matches!(light.shape, AreaShape::Sphere { .. }) {
                    let ray = Ray::new(p, (q - p).normalize());
                    let t = light.intersect(&ray, f32::INFINITY).unwrap();
                    assert!((ray.at(t) - q).length() < 1e-4);
                }
            }
            // A ray that passes beside the light misses it.
            let ray = Ray::new(p, Vec3::new(1.0, 0.2, 0.0).normalize());
            assert_eq!(light.intersect(&ray, f32::INFINITY), None);
        }
    }

    #[test]
    fn degenerate_lights_are_refused() {
        let [rect, disk, _] = lights();
        assert!(rect.validate().is_ok() && disk.validate().is_ok());
        let flat = AreaLight {
            shape: AreaShape::Rect {
                corner: Point3::ZERO,
                edge_u: Vec3::X,
                edge_v: Vec3::X * 2.0,
            },
            ..rect
        };
        assert!(flat.validate().unwrap_err().contains("degenerate"));
        let none = AreaLight { samples: 0, ..disk };
        assert!(none.validate().unwrap_err().contains("samples"));
    }
}
