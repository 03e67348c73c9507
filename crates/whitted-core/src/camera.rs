//! Cameras: perspective (pinhole) and orthographic.
//!
//! A camera maps a film position `(x, y)` in [0, 1]², with (0, 0) the top-left corner of the image
//! and y growing downwards, to a primary ray. Both keep square pixels for any aspect ratio: the
//! vertical extent is given (field of view or size) and the horizontal one follows from the image's
//! width over height.
//!
//! ```toml
//! [camera]
//! type = "perspective"        # or "orthographic" with size = 4.0 (height of the view)
//! from = [0, 1, -5]
//! look_at = [0, 1, 0]         # or direction = [0, 0, 1]
//! up = [0, 1, 0]
//! fov = 40                    # vertical field of view, degrees
//! ```

use crate::math::{Float, Point3, Vec3};
use crate::ray::Ray;

/// Position and orientation: a right-handed orthonormal frame looking along `forward`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    /// Eye position.
    pub origin: Point3,
    /// Unit viewing direction.
    pub forward: Vec3,
    /// Unit vector to the right of the image.
    pub right: Vec3,
    /// Unit vector to the top of the image.
    pub up: Vec3,
}

impl CameraFrame {
    /// A frame at `origin` looking along `direction`, with `up` re-orthogonalised; `None` when the
    /// direction is zero or parallel to up.
    pub fn new(origin: Point3, direction: Vec3, up: Vec3) -> Option<CameraFrame> {
        let forward = direction.try_normalize()?;
        let right = forward.cross(up).try_normalize()?;
        let up = right.cross(forward);
        Some(CameraFrame {
            origin,
            forward,
            right,
            up,
        })
    }
}

/// A camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Camera {
    /// Pinhole perspective with a vertical field of view.
    Perspective {
        /// Where and which way.
        frame: CameraFrame,
        /// tan(vertical fov / 2).
        tan_half_fov: Float,
    },
    /// Parallel projection of a view `size` units high.
    Orthographic {
        /// Where and which way.
        frame: CameraFrame,
        /// Height of the view in world units.
        size: Float,
    },
}

impl Camera {
    /// A perspective camera with vertical field of view `fov_degrees` in (0, 180).
    pub fn perspective(frame: CameraFrame, fov_degrees: Float) -> Camera {
        Camera::Perspective {
            frame,
            tan_half_fov: (fov_degrees.to_radians() * 0.5).tan(),
        }
    }

    /// The camera's frame.
    pub fn frame(&self) -> &CameraFrame {
        match self {
            Camera::Perspective { frame, .. } | Camera::Orthographic { frame, .. } => frame,
        }
    }

    /// The primary ray through film position `(x, y)` ∈ [0, 1]² of an image of the given aspect
    /// ratio (width / height). Directions are unit length.
    #[inline]
    pub fn generate_ray(&self, x: Float, y: Float, aspect: Float) -> Ray {
        let sx = (2.0 * x - 1.0) * aspect;
        let sy = 1.0 - 2.0 * y;
        match *self {
            Camera::Perspective {
                frame,
                tan_half_fov,
            } => {
                let d = frame.forward + tan_half_fov * (sx * frame.right + sy * frame.up);
                Ray::new(frame.origin, d.normalize())
            }
            Camera::Orthographic { frame, size } => {
                let half = 0.5 * size;
                let o = frame.origin + half * (sx * frame.right + sy * frame.up);
                Ray::new(o, frame.forward)
            }
        }
    }
}

impl Camera {
    /// Lets an orthographic camera see everything inside `bounds`, also what lies behind its
    /// image plane (the 6.837 course's orthographic rays run from t = −∞): moves the camera back
    /// along its view direction until every point of `bounds` is in front of it, and returns the
    /// distance moved, which a caller subtracts from depths to measure them from the original
    /// image plane (they may then be negative). Perspective cameras, cameras already behind
    /// `bounds` and empty or unbounded boxes are left alone, and the result is 0.
    pub fn see_behind(&mut self, bounds: &crate::accel::Aabb) -> Float {
        let Camera::Orthographic { frame, .. } = self else {
            return 0.0;
        };
        if bounds.is_empty() || !bounds.is_finite() {
            return 0.0;
        }
        let behind = bounds
            .corners()
            .iter()
            .map(|&c| (frame.origin - c).dot(frame.forward))
            .fold(0.0, Float::max);
        if behind <= 0.0 {
            return 0.0;
        }
        // A margin of a thousandth keeps the farthest-back surface strictly in front.
        let back_off = behind * 1.001;
        frame.origin -= back_off * frame.forward;
        back_off
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perspective_corners_span_the_field_of_view_without_distortion() {
        let frame = CameraFrame::new(Point3::ZERO, Vec3::Z, Vec3::Y).unwrap();
        let cam = Camera::perspective(frame, 90.0);
        let aspect = 2.0;
        // Top centre is 45° up; middle right is atan(2·tan 45°) to the side.
        let top = cam.generate_ray(0.5, 0.0, aspect).dir;
        assert!((top.angle_between(Vec3::Z) - 45f32.to_radians()).abs() < 1e-5 && top.y > 0.0);
        let right = cam.generate_ray(1.0, 0.5, aspect).dir;
        assert!((right.angle_between(Vec3::Z) - 2f32.atan()).abs() < 1e-5);
        // Right-handed: looking down +z with +y up, the image's right is −x.
        assert!(right.x < 0.0);
        // Equal film steps make equal steps on a plane facing the camera (no distortion).
        let on_plane = |x: f32| {
            let d = cam.generate_ray(x, 0.5, aspect).dir;
            d.x / d.z
        };
        let (a, b, c) = (on_plane(0.1), on_plane(0.3), on_plane(0.5));
        assert!(((b - a) - (c - b)).abs() < 1e-5);
    }

    #[test]
    fn orthographic_rays_are_parallel_and_span_the_size() {
        let frame = CameraFrame::new(Point3::new(0.0, 0.0, -10.0), Vec3::Z, Vec3::Y).unwrap();
        let cam = Camera::Orthographic { frame, size: 4.0 };
        let a = cam.generate_ray(0.0, 0.0, 1.5);
        let b = cam.generate_ray(1.0, 1.0, 1.5);
        assert_eq!(a.dir, b.dir);
        assert!(((a.origin - b.origin).y.abs() - 4.0).abs() < 1e-5);
        assert!(((a.origin - b.origin).x.abs() - 6.0).abs() < 1e-5);
    }
}
