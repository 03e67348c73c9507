//! Ray differentials: how far a ray's neighbours one pixel away lie from it, carried through
//! mirrors and glass so that a texture seen in a reflection or refraction is filtered over the
//! footprint of the whole path (H. Igehy, "Tracing Ray Differentials", SIGGRAPH 1999; pbrt-v4's
//! `SurfaceInteraction::ComputeDifferentials` and the specular cases of `SpawnRay`).
//!
//! A ray `O + t·D` (unit `D`) has four differentials: the origins `dO/dx`, `dO/dy` and the
//! directions `dD/dx`, `dD/dy` of the rays one pixel to the side and one pixel up, to first order.
//!
//! - **Camera.** The pixel cone of [`crate::TraceCtx::footprint`]: for a perspective camera the
//!   directions spread by s = 2·tan(fov/2)/height perpendicular to the ray (any two perpendicular
//!   unit vectors: only the area of the footprint is used, and every step below is linear); for an
//!   orthographic one the origins by size/height.
//! - **Transfer** to a hit at distance t with normal N: the neighbour meets the tangent plane at
//!   `dP = v − (v·N / D·N)·D` with `v = dO + t·dD`.
//! - **Reflection** `R = D − 2(D·N)N`:
//!   `dR = dD − 2[(D·N)·dN + d(D·N)·N]`, `d(D·N) = dD·N + D·dN`.
//! - **Refraction** `T = ηD + μN` (N on the incident side, c = −D·N, c_t = −T·N, μ = ηc − c_t,
//!   η = η_i/η_t): `dT = η·dD + μ·dN + dμ·N`, `dμ = (η − η²c/c_t)·dc`, `dc = −(dD·N + D·dN)`.
//! - The new ray starts at the hit: its origin differentials are `dP`.
//!
//! `dN` is the change of the shading normal across the footprint, `dN = W(dP)` with W the
//! surface's shape operator: `dP/r` on a sphere of radius r (transformed with its instance), 0 on
//! planes, boxes and triangles. Interpolated mesh normals are taken as flat here, so a smooth
//! curved mesh spreads a beam less than the surface it approximates would.
//!
//! The footprint width is the square root of the area of the parallelogram `dP/dx × dP/dy`. For
//! a camera ray this is t·s/√cos θ, the closed form that [`crate::TraceCtx::footprint`] already
//! uses at first hits.
//!
//! Only scenes with image textures carry differentials (see [`crate::TraceCtx`]).

use crate::camera::Camera;
use crate::interaction::{Hit, SurfaceInteraction};
use crate::math::{coordinate_system, Vec3};
use crate::scene::Geometry;
use crate::shape::Shape;

/// Smallest |cos θ| used in the transfer and refraction formulas: towards grazing angles the
/// footprint grows without bound, and the texture filter's largest level is reached long before.
/// It matches the clamp of [`crate::TraceCtx::footprint`].
const MIN_COS: f32 = 1e-2;

/// The differentials of a ray, per pixel in x and in y (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayDifferential {
    /// Change of the origin one pixel to the side.
    pub dox: Vec3,
    /// Change of the origin one pixel up.
    pub doy: Vec3,
    /// Change of the unit direction one pixel to the side.
    pub ddx: Vec3,
    /// Change of the unit direction one pixel up.
    pub ddy: Vec3,
}

/// A ray's differentials where it met a surface: the footprint's sides and how the shading
/// normal turns across them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceDifferential {
    /// Change of the hit point one pixel to the side, in the tangent plane.
    pub dpdx: Vec3,
    /// Change of the hit point one pixel up.
    pub dpdy: Vec3,
    /// Change of the (incident-side) shading normal along `dpdx`.
    pub dndx: Vec3,
    /// Change of the shading normal along `dpdy`.
    pub dndy: Vec3,
}

impl RayDifferential {
    /// The pixel cone of `camera` for an image `height` pixels high, around the unit direction
    /// `dir` of a camera ray.
    pub fn camera(camera: &Camera, height: u32, dir: Vec3) -> RayDifferential {
        let (a, b) = coordinate_system(dir);
        let height = height.max(1) as f32;
        match *camera {
            Camera::Perspective { tan_half_fov, .. } => {
                let s = 2.0 * tan_half_fov / height;
                RayDifferential {
                    dox: Vec3::ZERO,
                    doy: Vec3::ZERO,
                    ddx: s * a,
                    ddy: s * b,
                }
            }
            Camera::Orthographic { size, .. } => {
                let s = size / height;
                RayDifferential {
                    dox: s * a,
                    doy: s * b,
                    ddx: Vec3::ZERO,
                    ddy: Vec3::ZERO,
                }
            }
        }
    }

    /// Where the neighbours of the ray along unit `dir` meet the plane through its hit at
    /// distance `t` with normal `n` (either side): `(dP/dx, dP/dy)`.
    #[inline]
    pub fn transfer(&self, dir: Vec3, t: f32, n: Vec3) -> (Vec3, Vec3) {
        let cos = dir.dot(n);
        let cos = if cos.abs() < MIN_COS {
            MIN_COS.copysign(cos)
        } else {
            cos
        };
        let on_plane = |o: Vec3, d: Vec3| {
            let v = o + t * d;
            v - (v.dot(n) / cos) * dir
        };
        (on_plane(self.dox, self.ddx), on_plane(self.doy, self.ddy))
    }

    /// The differentials at `si`, the hit `hit` of the ray along unit `dir` in `geometry`, with
    /// `n_side` the shading normal the integrator uses there (`si.ns` or its opposite).
    pub fn at_hit(
        &self,
        geometry: &Geometry,
        hit: &Hit,
        si: &SurfaceInteraction,
        dir: Vec3,
        n_side: Vec3,
    ) -> SurfaceDifferential {
        let (dpdx, dpdy) = self.transfer(dir, si.distance, si.ng);
        let side = if n_side.dot(si.ns) < 0.0 { -1.0 } else { 1.0 };
        SurfaceDifferential {
            dpdx,
            dpdy,
            dndx: side * normal_derivative(geometry, hit, si, dpdx),
            dndy: side * normal_derivative(geometry, hit, si, dpdy),
        }
    }

    /// The differentials of the mirror reflection of the ray along unit `dir` at a surface with
    /// differentials `s` and unit normal `n` (either side).
    pub fn reflect(&self, s: &SurfaceDifferential, dir: Vec3, n: Vec3) -> RayDifferential {
        let cos = dir.dot(n);
        let turn = |dd: Vec3, dn: Vec3| dd - 2.0 * (cos * dn + (dd.dot(n) + dir.dot(dn)) * n);
        RayDifferential {
            dox: s.dpdx,
            doy: s.dpdy,
            ddx: turn(self.ddx, s.dndx),
            ddy: turn(self.ddy, s.dndy),
        }
    }

    /// The differentials of the refraction `t_dir` of the ray along unit `dir` at a surface with
    /// differentials `s`, unit normal `n` on the incident side and relative index `eta` = η_i/η_t.
    pub fn refract(
        &self,
        s: &SurfaceDifferential,
        dir: Vec3,
        n: Vec3,
        eta: f32,
        t_dir: Vec3,
    ) -> RayDifferential {
        let c = -dir.dot(n);
        let c_t = (-t_dir.dot(n)).max(MIN_COS);
        let mu = eta * c - c_t;
        let k = eta - eta * eta * c / c_t;
        let turn = |dd: Vec3, dn: Vec3| {
            let dc = -(dd.dot(n) + dir.dot(dn));
            eta * dd + mu * dn + (k * dc) * n
        };
        RayDifferential {
            dox: s.dpdx,
            doy: s.dpdy,
            ddx: turn(self.ddx, s.dndx),
            ddy: turn(self.ddy, s.dndy),
        }
    }
}

impl SurfaceDifferential {
    /// Width of the footprint in world units: √|dP/dx × dP/dy|.
    #[inline]
    pub fn footprint(&self) -> f32 {
        self.dpdx.cross(self.dpdy).length().sqrt()
    }
}

/// How the outward shading normal at `si` changes along the tangent vector `dp` (world space).
fn normal_derivative(geometry: &Geometry, hit: &Hit, si: &SurfaceInteraction, dp: Vec3) -> Vec3 {
    let (prim, instance) = geometry.hit_primitive(hit);
    let Shape::Sphere(sphere) = &prim.shape else {
        // Planes, boxes and (see the module doc) triangles.
        return Vec3::ZERO;
    };
    let r = sphere.radius;
    let Some(instance) = instance else {
        return dp / r;
    };
    // n_w = normalize(N·n_o) with N the normal matrix: dn_w = (I − n_w n_wᵀ)·N·dn_o / |N·n_o|,
    // dn_o = dp_o / r and dp_o the tangent vector taken to object space.
    let xf = &instance.world_from_object;
    let to_object = xf.inverse();
    let n_o = (to_object.point(si.p) - sphere.center) / r;
    let dn_o = to_object.vector(dp) / r;
    let m = xf.normal(n_o);
    let len = m.length();
    if len == 0.0 {
        return Vec3::ZERO;
    }
    let n_w = m / len;
    let dm = xf.normal(dn_o);
    (dm - n_w * n_w.dot(dm)) / len
}
