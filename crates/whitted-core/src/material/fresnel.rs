//! Mirror reflection, Snell refraction and Fresnel reflectance, as free functions.
//!
//! Conventions (see `interaction.rs`): `wo` is the unit direction back along the incoming ray
//! (the lecture's **I**), `n` is the unit normal on the side of `wo` (`n · wo ≥ 0`), and
//! `eta = η_i / η_t` is the relative index, incident over transmitted medium (the lecture's η_r).
//! Cosines are of angles measured from the normal, in [0, 1].

use crate::math::{Float, Vec3};

/// How reflection and transmission are weighted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Fresnel {
    /// The lecture's "traditional" constant coefficients: the reflective and transparent colours.
    None,
    /// Schlick's approximation R(θ) = R0 + (1 − R0)(1 − cos θ)^5.
    #[default]
    Schlick,
    /// The dielectric Fresnel equations for unpolarised light.
    Exact,
}

/// The mirror direction of `wo` about `n`: 2(wo·n)n − wo.
///
/// This is the lecture's R = V − 2(V·N)N with V = −wo the incoming ray direction.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}

/// The mirror direction of `wo` about the shading normal `n`, kept on the side of the surface
/// it was seen from: `ng` is the geometric normal on that side (`wo·ng ≥ 0`).
///
/// An interpolated shading normal tilts away from the geometric one, and near a mesh's
/// silhouette the mirror direction about it can point below the surface the ray hit: such a
/// ray would enter the object and bounce about inside it until the depth runs out (black
/// pixels along the lower rim of a mirror sphere made of triangles). There the mirror
/// direction about the geometric normal is taken instead.
#[inline]
pub fn reflect_above(wo: Vec3, n: Vec3, ng: Vec3) -> Vec3 {
    let r = reflect(wo, n);
    if r.dot(ng) > 0.0 {
        r
    } else {
        reflect(wo, ng)
    }
}

/// The refracted direction by Snell–Descartes, or `None` under total internal reflection.
///
/// Evaluates the lecture's T = (η(N·I) − √(1 − η²(1 − (N·I)²)))N − ηI with I = `wo`,
/// N = `n` and η = `eta`, and normalises the result ("don't forget to normalize"). Total internal
/// reflection is exactly when the radicand is negative, i.e. sin θ_i > 1/η.
#[inline]
pub fn refract(wo: Vec3, n: Vec3, eta: Float) -> Option<Vec3> {
    let cos_theta_i = n.dot(wo);
    let radicand = 1.0 - eta * eta * (1.0 - cos_theta_i * cos_theta_i);
    if radicand < 0.0 {
        return None;
    }
    let t = (eta * cos_theta_i - radicand.sqrt()) * n - eta * wo;
    Some(t.normalize())
}

/// cos θ_t from cos θ_i by Snell's law, or `None` under total internal reflection.
#[inline]
pub fn cos_theta_transmitted(cos_theta_i: Float, eta: Float) -> Option<Float> {
    let sin2_t = eta * eta * (1.0 - cos_theta_i * cos_theta_i).max(0.0);
    (sin2_t <= 1.0).then(|| (1.0 - sin2_t).sqrt())
}

/// Reflectance at normal incidence between media of indices `eta_i` and `eta_t`.
#[inline]
pub fn r0(eta_i: Float, eta_t: Float) -> Float {
    let r = (eta_i - eta_t) / (eta_i + eta_t);
    r * r
}

/// Schlick's approximation of the dielectric reflectance (Schlick, "An Inexpensive BRDF Model for
/// Physically-based Rendering", *Computer Graphics Forum* 13(3), 1994).
///
/// `cos_theta_i` is the cosine on the incident side. Going from a denser to a lighter medium the
/// approximation must use the cosine on the lighter side, cos θ_t; beyond the critical angle the
/// result is exactly 1. Between equal indices there is no interface and the result is 0 (the bare
/// formula would wrongly rise to 1 at grazing incidence).
#[inline]
pub fn schlick(cos_theta_i: Float, eta_i: Float, eta_t: Float) -> Float {
    if eta_i == eta_t {
        return 0.0;
    }
    let r0 = r0(eta_i, eta_t);
    let cos = if eta_i > eta_t {
        match cos_theta_transmitted(cos_theta_i, eta_i / eta_t) {
            Some(cos_t) => cos_t,
            None => return 1.0,
        }
    } else {
        cos_theta_i
    };
    let m = (1.0 - cos).clamp(0.0, 1.0);
    r0 + (1.0 - r0) * m * m * m * m * m
}

/// The exact Fresnel reflectance of a smooth dielectric interface for unpolarised light: the mean
/// of the s- and p-polarised reflectances (Hecht, *Optics*, 5th ed., §4.6). Returns 1 under total
/// internal reflection. The transmitted fraction is 1 − R (energy conservation at the interface).
#[inline]
pub fn dielectric(cos_theta_i: Float, eta_i: Float, eta_t: Float) -> Float {
    if eta_i == eta_t {
        return 0.0;
    }
    let cos_theta_i = cos_theta_i.clamp(0.0, 1.0);
    let Some(cos_theta_t) = cos_theta_transmitted(cos_theta_i, eta_i / eta_t) else {
        return 1.0;
    };
    let r_s =
        (eta_i * cos_theta_i - eta_t * cos_theta_t) / (eta_i * cos_theta_i + eta_t * cos_theta_t);
    let r_p =
        (eta_t * cos_theta_i - eta_i * cos_theta_t) / (eta_t * cos_theta_i + eta_i * cos_theta_t);
    0.5 * (r_s * r_s + r_p * r_p)
}

/// Schlick's form with a per-channel normal-incidence reflectance `r0`, the usual approximation
/// for mirrors (conductors) whose complex index is unknown.
#[inline]
pub fn schlick_rgb(cos_theta: Float, r0: crate::Rgb) -> crate::Rgb {
    let m = (1.0 - cos_theta).clamp(0.0, 1.0);
    let m5 = m * m * m * m * m;
    r0.map(|r| r + (1.0 - r) * m5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        )
    }

    proptest! {
        /// Kept above the surface: the result leaves on `ng`'s side, and is the mirror direction
        /// about `n` whenever that one does.
        #[test]
        fn the_reflection_stays_above_the_geometric_surface(
            theta in 0.0f32..1.55,
            phi in 0.0f32..std::f32::consts::TAU,
            tilt in 0.0f32..1.2,
            tilt_phi in 0.0f32..std::f32::consts::TAU,
        ) {
            let ng = Vec3::Y;
            let wo = unit(theta, phi);
            let n = unit(tilt, tilt_phi);
            let r = reflect_above(wo, n, ng);
            prop_assert!(r.dot(ng) >= 0.0, "{r:?}");
            prop_assert!((r.length() - 1.0).abs() < 1e-4);
            if reflect(wo, n).dot(ng) > 0.0 {
                prop_assert_eq!(r, reflect(wo, n));
            } else {
                prop_assert_eq!(r, reflect(wo, ng));
            }
        }

        /// The angle of reflection equals the angle of incidence, in the plane of incidence, and
        /// the result equals the lecture's V − 2(V·N)N.
        #[test]
        fn reflection_is_the_lecture_formula(theta in 0.0f32..1.5, phi in 0.0f32..std::f32::consts::TAU) {
            let n = Vec3::Y;
            let wo = unit(theta, phi);
            let r = reflect(wo, n);
            let v = -wo;
            let lecture = v - 2.0 * v.dot(n) * n;
            prop_assert!((r - lecture).length() < 1e-6);
            prop_assert!((r.dot(n) - wo.dot(n)).abs() < 1e-6);
            prop_assert!(r.cross(wo).dot(n).abs() < 1e-5, "coplanar with n and wo");
            prop_assert!((r.length() - 1.0).abs() < 1e-5);
        }

        /// Snell: η_i sin θ_i = η_t sin θ_t, T is unit, in the plane of incidence, on the other side.
        #[test]
        fn refraction_obeys_snell(theta in 0.0f32..1.55, phi in 0.0f32..std::f32::consts::TAU, eta_i in 1.0f32..2.5, eta_t in 1.0f32..2.5) {
            let n = Vec3::Y;
            let wo = unit(theta, phi);
            let eta = eta_i / eta_t;
            let sin_i = theta.sin();
            match refract(wo, n, eta) {
                Some(t) => {
                    prop_assert!(eta * sin_i <= 1.0 + 1e-5);
                    prop_assert!((t.length() - 1.0).abs() < 1e-5);
                    prop_assert!(t.dot(n) < 0.0, "transmitted to the other side");
                    let sin_t = t.cross(n).length();
                    prop_assert!((eta_i * sin_i - eta_t * sin_t).abs() < 2e-4, "{} vs {}", eta_i * sin_i, eta_t * sin_t);
                    prop_assert!(t.cross(wo).dot(n).abs() < 1e-4, "coplanar");
                }
                None => prop_assert!(eta * sin_i > 1.0 - 1e-5, "TIR only beyond the critical angle"),
            }
        }

        /// Total internal reflection happens exactly beyond the critical angle arcsin(η_t/η_i).
        #[test]
        fn tir_exactly_beyond_the_critical_angle(eta_i in 1.05f32..2.5, frac in 0.0f32..1.0) {
            let eta_t = 1.0;
            let critical = (eta_t / eta_i).asin();
            let n = Vec3::Y;
            let below = critical * (0.999 * frac);
            let above = critical + (std::f32::consts::FRAC_PI_2 - critical) * (0.001 + 0.998 * frac);
            prop_assert!(refract(unit(below, 0.3), n, eta_i / eta_t).is_some());
            prop_assert!(refract(unit(above, 0.3), n, eta_i / eta_t).is_none());
            prop_assert_eq!(dielectric(above.cos(), eta_i, eta_t), 1.0);
            prop_assert_eq!(schlick(above.cos(), eta_i, eta_t), 1.0);
        }

        /// R + T = 1 with T computed independently from the transmitted Poynting flux.
        #[test]
        fn exact_fresnel_conserves_energy(cos_i in 0.01f32..1.0, eta_i in 1.0f32..2.5, eta_t in 1.0f32..2.5) {
            let r = dielectric(cos_i, eta_i, eta_t);
            prop_assert!((0.0..=1.0).contains(&r));
            if let Some(cos_t) = cos_theta_transmitted(cos_i, eta_i / eta_t) {
                // Transmission coefficients t_s, t_p and the flux ratio (η_t cos θ_t)/(η_i cos θ_i).
                let t_s = 2.0 * eta_i * cos_i / (eta_i * cos_i + eta_t * cos_t);
                let t_p = 2.0 * eta_i * cos_i / (eta_t * cos_i + eta_i * cos_t);
                let flux = (eta_t * cos_t) / (eta_i * cos_i);
                let t = 0.5 * flux * (t_s * t_s + t_p * t_p);
                prop_assert!((r + t - 1.0).abs() < 1e-4, "R {} + T {}", r, t);
            }
        }

        /// Schlick is within its known error of the exact equations. Its largest absolute error
        /// over all angles, found by a dense scan of both closed forms, is 0.060 for water (1.33),
        /// 0.036 for glass (1.5) and 0.074 for diamond (2.4), all near grazing incidence; for
        /// θ ≤ 60° it stays below 0.025. The bounds here are those maxima rounded up.
        #[test]
        fn schlick_tracks_exact(cos_i in 0.0f32..1.0, which in 0usize..3) {
            let (eta, bound) = [(1.33, 0.061), (1.5, 0.037), (2.4, 0.075)][which];
            let (s, e) = (schlick(cos_i, 1.0, eta), dielectric(cos_i, 1.0, eta));
            let bound = if cos_i >= 0.5 { 0.025 } else { bound };
            prop_assert!((s - e).abs() < bound, "cos {} eta {}: schlick {} exact {}", cos_i, eta, s, e);
        }
    }

    #[test]
    fn schlick_is_r0_at_normal_incidence_and_tends_to_one_at_grazing() {
        for eta in [1.33, 1.5, 2.4] {
            let r0 = r0(1.0, eta);
            assert!((schlick(1.0, 1.0, eta) - r0).abs() < 1e-7);
            assert!(
                (dielectric(1.0, 1.0, eta) - r0).abs() < 1e-6,
                "exact equals R0 at normal incidence"
            );
            assert!((schlick(0.0, 1.0, eta) - 1.0).abs() < 1e-7);
            assert!(schlick(1e-3, 1.0, eta) > 0.99);
        }
        // Glass: R0 = ((1 − 1.5)/(1 + 1.5))² = 0.04 exactly.
        assert!((r0(1.0, 1.5) - 0.04).abs() < 1e-7);
    }

    #[test]
    fn no_interface_no_reflection() {
        for cos in [0.0, 0.3, 1.0] {
            assert_eq!(schlick(cos, 1.33, 1.33), 0.0);
            assert_eq!(dielectric(cos, 1.33, 1.33), 0.0);
        }
    }

    #[test]
    fn schlick_is_monotone_in_angle() {
        let mut last = 0.0;
        for i in (0..=100).rev() {
            let r = schlick(i as f32 / 100.0, 1.0, 1.5);
            assert!(r >= last);
            last = r;
        }
    }
}
