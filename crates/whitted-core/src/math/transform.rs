//! Affine transforms with a cached inverse.
//!
//! Names read right to left like the matrix product: `world_from_object` maps object space to
//! world space. Normals transform by the inverse transpose, which keeps them perpendicular to the
//! surface under non-uniform scale. Transformed ray directions are *not* renormalised, so a ray
//! parameter `t` means the same point in both spaces.

use super::{gamma, Point3, Vec3};
use glam::Mat4;

/// An invertible affine transform, stored with its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    m: Mat4,
    m_inv: Mat4,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        m: Mat4::IDENTITY,
        m_inv: Mat4::IDENTITY,
    };

    /// Builds a transform from an affine matrix, or `None` if it is singular, not affine, or not
    /// finite.
    pub fn from_matrix(m: Mat4) -> Option<Transform> {
        if !m.is_finite() || m.row(3) != glam::Vec4::new(0.0, 0.0, 0.0, 1.0) {
            return None;
        }
        let det = m.determinant();
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        // Reject transforms so degenerate that their inverse is not usable.
        let m_inv = m.inverse();
        if !m_inv.is_finite() {
            return None;
        }
        Some(Transform { m, m_inv })
    }

    /// Builds a transform from 16 numbers given row by row (the way matrices are written on
    /// paper), or `None` as for [`Transform::from_matrix`].
    pub fn from_row_major(rows: [f32; 16]) -> Option<Transform> {
        Self::from_matrix(Mat4::from_cols_array(&rows).transpose())
    }

    /// Translation by `d`.
    pub fn translate(d: Vec3) -> Transform {
        Transform {
            m: Mat4::from_translation(d.into()),
            m_inv: Mat4::from_translation((-d).into()),
        }
    }

    /// Scale by `s` per axis, or `None` if a factor is zero or not finite.
    pub fn scale(s: Vec3) -> Option<Transform> {
        Self::from_matrix(Mat4::from_scale(s.into()))
    }

    /// Rotation by `degrees` about `axis` (right-handed), or `None` for a zero axis.
    pub fn rotate(axis: Vec3, degrees: f32) -> Option<Transform> {
        let len = axis.length();
        if !(len > 0.0) || !len.is_finite() || !degrees.is_finite() {
            return None;
        }
        let r = Mat4::from_axis_angle((axis / len).into(), degrees.to_radians());
        Some(Transform {
            m: r,
            m_inv: r.transpose(),
        })
    }

    /// The matrix that maps object space to world space.
    pub fn matrix(&self) -> Mat4 {
        self.m
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Transform {
        Transform {
            m: self.m_inv,
            m_inv: self.m,
        }
    }

    /// `self ∘ other`: applies `other` first, then `self`.
    pub fn then_after(&self, other: &Transform) -> Transform {
        Transform {
            m: self.m * other.m,
            m_inv: other.m_inv * self.m_inv,
        }
    }

    /// Whether this is exactly the identity.
    pub fn is_identity(&self) -> bool {
        self.m == Mat4::IDENTITY
    }

    /// Transforms a point.
    #[inline]
    pub fn point(&self, p: Point3) -> Point3 {
        self.m.transform_point3a(p)
    }

    /// Transforms a direction (no translation).
    #[inline]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.m.transform_vector3a(v)
    }

    /// The determinant of the linear part: negative for a transform that mirrors.
    #[inline]
    pub fn determinant(&self) -> f32 {
        self.m.determinant()
    }

    /// Transforms a surface normal by the inverse transpose; the result is not normalised.
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        glam::Mat3A::from_mat4(self.m_inv).transpose() * n
    }

    /// Transforms a point whose components are known to within `p_error`, returning the new point
    /// and a conservative bound on its error (pbrt-v4 `Transform::operator()(Point3fi)`).
    #[inline]
    pub fn point_with_error(&self, p: Point3, p_error: Vec3) -> (Point3, Vec3) {
        let (cx, cy, cz, cw) = (
            Vec3::from(self.m.x_axis.truncate()),
            Vec3::from(self.m.y_axis.truncate()),
            Vec3::from(self.m.z_axis.truncate()),
            Vec3::from(self.m.w_axis.truncate()),
        );
        let out = cx * p.x + cy * p.y + cz * p.z + cw;
        let g3 = gamma(3);
        let from_rounding = (cx * p.x).abs() + (cy * p.y).abs() + (cz * p.z).abs() + cw.abs();
        let from_input = cx.abs() * p_error.x + cy.abs() * p_error.y + cz.abs() * p_error.z;
        (out, (g3 + 1.0) * from_input + g3 * from_rounding)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_stay_perpendicular_under_non_uniform_scale() {
        let t = Transform::scale(Vec3::new(4.0, 1.0, 0.5))
            .unwrap()
            .then_after(&Transform::rotate(Vec3::new(1.0, 1.0, 0.0), 30.0).unwrap());
        // A tangent plane spanned by two vectors perpendicular to n in object space.
        let n = Vec3::new(0.2, 0.9, -0.4).normalize();
        let (a, b) = crate::math::coordinate_system(n);
        let nw = t.normal(n);
        assert!(nw.dot(t.vector(a)).abs() < 1e-5);
        assert!(nw.dot(t.vector(b)).abs() < 1e-5);
    }

    #[test]
    fn inverse_round_trips_and_rejects_singular() {
        let t = Transform::translate(Vec3::new(1.0, 2.0, 3.0))
            .then_after(&Transform::scale(Vec3::new(2.0, 3.0, 4.0)).unwrap());
        let p = Point3::new(0.5, -1.0, 7.0);
        assert!((t.inverse().point(t.point(p)) - p).length() < 1e-5);
        assert!(Transform::scale(Vec3::new(1.0, 0.0, 1.0)).is_none());
        assert!(Transform::rotate(Vec3::ZERO, 10.0).is_none());
    }
}
