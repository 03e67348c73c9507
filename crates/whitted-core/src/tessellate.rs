//! Triangles approximating a scene's surfaces, for drawing it (the 3-D view of `whitted view`),
//! never for rendering.
//!
//! - Spheres become UV spheres of [`SPHERE_SEGMENTS`] × [`SPHERE_RINGS`] cells (960 triangles).
//! - Planes, being infinite, are cut to the [`plane_region`]: the box of the scene's finite
//!   shapes grown by half its diagonal on every side, so that a floor reaches past what stands on
//!   it. The cut is the polygon where the plane crosses that box, fanned into triangles.
//! - Boxes become their 12 triangles; mesh triangles are copied.
//! - Instances are tessellated once per group, in object space, and placed in world space by
//!   their transforms (planes inside are cut to the region brought into object space).
//! - A mesh (its triangles sharing one material in one group) of more than [`SIMPLIFY_ABOVE`]
//!   triangles is simplified by vertex clustering ([`cluster`]) to at most
//!   [`SIMPLIFIED_TARGET`], and [`Tessellation::simplified`] says so.
//!
//! Mesh data is read only through [`Triangle::vertices`](crate::shape::Triangle::vertices), so the mesh's storage may change.

use crate::accel::Aabb;
use crate::math::{coordinate_system, Point3, Transform, Vec3};
use crate::scene::{Geometry, MaterialId, MeshId, Primitive, Scene};
use crate::shape::{Cuboid, Plane, Shape, Sphere};
use std::collections::{HashMap, HashSet};

/// Cells around a tessellated sphere's axis.
pub const SPHERE_SEGMENTS: u32 = 32;
/// Cells from pole to pole.
pub const SPHERE_RINGS: u32 = 16;
/// Meshes with more triangles than this are simplified.
pub const SIMPLIFY_ABOVE: usize = 100_000;
/// Most triangles a simplified mesh keeps.
pub const SIMPLIFIED_TARGET: usize = 50_000;

/// What a surface was made from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceKind {
    /// A sphere.
    Sphere,
    /// A plane, cut to the region.
    Plane,
    /// An axis-aligned box (placed by its instance's transform, if any).
    Box,
    /// The triangles of one mesh with one material.
    Mesh,
}

impl SurfaceKind {
    /// The lower-case name the viewer's JSON uses.
    pub fn name(self) -> &'static str {
        match self {
            SurfaceKind::Sphere => "sphere",
            SurfaceKind::Plane => "plane",
            SurfaceKind::Box => "box",
            SurfaceKind::Mesh => "mesh",
        }
    }
}

/// One shape's (or one mesh's) triangles, in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// What it approximates.
    pub kind: SurfaceKind,
    /// Its material.
    pub material: MaterialId,
    /// The instance it was placed by (index among the root group's primitives), if any.
    pub instance: Option<u32>,
    /// The triangles' vertices, world space.
    pub triangles: Vec<[Point3; 3]>,
}

/// A mesh drawn with fewer triangles than it has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Simplified {
    /// The mesh.
    pub mesh: MeshId,
    /// Its triangles (with that material, in that group).
    pub from: usize,
    /// The triangles drawn.
    pub to: usize,
}

/// A scene's surfaces as triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tessellation {
    /// The surfaces, root group first, then instances in order.
    pub surfaces: Vec<Surface>,
    /// The meshes that were simplified (once per group, not per instance).
    pub simplified: Vec<Simplified>,
    /// The region planes were cut to.
    pub region: Aabb,
}

impl Tessellation {
    /// Triangles of all surfaces.
    pub fn triangle_count(&self) -> usize {
        self.surfaces.iter().map(|s| s.triangles.len()).sum()
    }
}

/// The box planes are cut to: the finite shapes' bounds grown by half their diagonal on every
/// side, or a box of side 10 around the camera when everything is a plane.
pub fn plane_region(scene: &Scene) -> Aabb {
    let b = scene.geometry.finite_bounds();
    if b.is_empty() || !b.is_finite() {
        let o = scene.camera.frame().origin;
        return Aabb::from_points(o - Vec3::splat(5.0), o + Vec3::splat(5.0));
    }
    let grow = Vec3::splat((0.5 * (b.max - b.min).length()).max(1e-3));
    Aabb::from_points(b.min - grow, b.max + grow)
}

/// The scene's surfaces as world-space triangles (see the module doc).
pub fn tessellate(scene: &Scene) -> Tessellation {
    let geometry = &scene.geometry;
    let region = plane_region(scene);
    let mut out = Tessellation {
        region,
        ..Default::default()
    };
    let (root, simplified) = group_surfaces(geometry, &geometry.root.prims, &region);
    out.surfaces.extend(root);
    out.simplified.extend(simplified);
    // Each instanced group is tessellated once, in object space; planes in it are cut to the
    // region in that space, which differs per transform, so only groups without planes are
    // shared between instances.
    let mut shared: HashMap<u32, Vec<Surface>> = HashMap::new();
    for (index, prim) in geometry.root.prims.iter().enumerate() {
        let Shape::Instance(inst) = &prim.shape else {
            continue;
        };
        let Some(group) = geometry.groups.get(inst.group.0 as usize) else {
            continue;
        };
        let xf = &inst.world_from_object;
        let has_plane = group
            .prims
            .iter()
            .any(|p| matches!(p.shape, Shape::Plane(_)));
        let local = if has_plane {
            let object_region = transform_box(&region, &xf.inverse());
            let (s, simplified) = group_surfaces(geometry, &group.prims, &object_region);
            out.simplified.extend(simplified);
            s
        } else if let Some(s) = shared.get(&inst.group.0) {
            s.clone()
        } else {
            let (s, simplified) = group_surfaces(geometry, &group.prims, &region);
            out.simplified.extend(simplified);
            shared.insert(inst.group.0, s.clone());
            s
        };
        for mut s in local {
            for t in &mut s.triangles {
                *t = t.map(|p| xf.point(p));
            }
            s.instance = Some(index as u32);
            out.surfaces.push(s);
        }
    }
    out
}

/// The bounds of box `b` transformed by `xf`.
fn transform_box(b: &Aabb, xf: &Transform) -> Aabb {
    b.corners()
        .iter()
        .fold(Aabb::EMPTY, |acc, &c| acc.with_point(xf.point(c)))
}

/// The surfaces of one group's primitives (instances skipped), in the group's space.
fn group_surfaces(
    geometry: &Geometry,
    prims: &[Primitive],
    region: &Aabb,
) -> (Vec<Surface>, Vec<Simplified>) {
    let mut surfaces = Vec::new();
    let mut meshes: HashMap<(u32, u32), usize> = HashMap::new();
    for prim in prims {
        let surface = |kind, triangles| Surface {
            kind,
            material: prim.material,
            instance: None,
            triangles,
        };
        match &prim.shape {
            Shape::Sphere(s) => surfaces.push(surface(SurfaceKind::Sphere, sphere(s))),
            Shape::Plane(p) => surfaces.push(surface(SurfaceKind::Plane, plane(p, region))),
            Shape::Cuboid(c) => surfaces.push(surface(SurfaceKind::Box, cuboid(c))),
            Shape::Triangle(t) => {
                let at = *meshes
                    .entry((t.mesh.0, prim.material.0))
                    .or_insert_with(|| {
                        surfaces.push(surface(SurfaceKind::Mesh, Vec::new()));
                        surfaces.len() - 1
                    });
                surfaces[at].triangles.push(t.vertices(geometry));
            }
            // A whole mesh: one surface per material it shows (its own, or its faces').
            Shape::Mesh(m) => {
                let mesh = geometry.mesh(m.mesh);
                for (face, tri) in mesh.indices.iter().enumerate() {
                    let material = match mesh.face_materials.get(face) {
                        Some(&own) if m.face_materials => own,
                        _ => prim.material,
                    };
                    let at = *meshes.entry((m.mesh.0, material.0)).or_insert_with(|| {
                        surfaces.push(Surface {
                            material,
                            ..surface(SurfaceKind::Mesh, Vec::new())
                        });
                        surfaces.len() - 1
                    });
                    let p = |i: u32| mesh.positions[i as usize];
                    surfaces[at]
                        .triangles
                        .push([p(tri[0]), p(tri[1]), p(tri[2])]);
                }
            }
            Shape::Instance(_) => {}
        }
    }
    let mut simplified = Vec::new();
    let mut mesh_of: Vec<((u32, u32), usize)> = meshes.into_iter().collect();
    mesh_of.sort_unstable();
    for ((mesh, _), at) in mesh_of {
        let s = &mut surfaces[at];
        if s.triangles.len() > SIMPLIFY_ABOVE {
            let from = s.triangles.len();
            s.triangles = cluster(&s.triangles, SIMPLIFIED_TARGET);
            simplified.push(Simplified {
                mesh: MeshId(mesh),
                from,
                to: s.triangles.len(),
            });
        }
    }
    (surfaces, simplified)
}

/// A UV sphere: fans at the poles, two triangles per cell between.
fn sphere(s: &Sphere) -> Vec<[Point3; 3]> {
    let (n, m) = (SPHERE_SEGMENTS, SPHERE_RINGS);
    let at = |ring: u32, seg: u32| {
        let theta = std::f32::consts::PI * ring as f32 / m as f32;
        let phi = std::f32::consts::TAU * (seg % n) as f32 / n as f32;
        s.center
            + s.radius
                * Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                )
    };
    let mut out = Vec::with_capacity((2 * n * (m - 1)) as usize);
    for ring in 0..m {
        for seg in 0..n {
            let (a, b) = (at(ring, seg), at(ring, seg + 1));
            let (c, d) = (at(ring + 1, seg), at(ring + 1, seg + 1));
            if ring > 0 {
                out.push([a, b, d]);
            }
            if ring + 1 < m {
                out.push([a, d, c]);
            }
        }
    }
    out
}

/// The polygon where `p` crosses box `region`, as a triangle fan (none if they do not meet).
fn plane(p: &Plane, region: &Aabb) -> Vec<[Point3; 3]> {
    let c = region.corners();
    let d = c.map(|x| p.normal.dot(x) - p.offset);
    let mut pts: Vec<Point3> = Vec::new();
    // The 12 edges join corners whose indices differ in one bit.
    for i in 0..8 {
        for bit in [1, 2, 4] {
            let j = i | bit;
            if j == i {
                continue;
            }
            let (da, db) = (d[i], d[j]);
            if (da <= 0.0 && db >= 0.0) || (da >= 0.0 && db <= 0.0) {
                let q = if da == db {
                    c[i]
                } else {
                    c[i] + (c[j] - c[i]) * (da / (da - db))
                };
                if !pts
                    .iter()
                    .any(|r| (*r - q).length() < 1e-6 * (1.0 + q.length()))
                {
                    pts.push(q);
                }
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    let centre = pts.iter().fold(Vec3::ZERO, |a, &q| a + q) / pts.len() as f32;
    let (u, v) = coordinate_system(p.normal);
    pts.sort_by(|a, b| {
        let (a, b) = (*a - centre, *b - centre);
        a.dot(v)
            .atan2(a.dot(u))
            .total_cmp(&b.dot(v).atan2(b.dot(u)))
    });
    (1..pts.len() - 1)
        .map(|i| [pts[0], pts[i], pts[i + 1]])
        .collect()
}

/// A box's 12 triangles.
fn cuboid(b: &Cuboid) -> Vec<[Point3; 3]> {
    let c = |i: usize| {
        Vec3::new(
            if i & 1 != 0 { b.max.x } else { b.min.x },
            if i & 2 != 0 { b.max.y } else { b.min.y },
            if i & 4 != 0 { b.max.z } else { b.min.z },
        )
    };
    // Each face: four corners in order around it.
    const FACES: [[usize; 4]; 6] = [
        [0, 2, 6, 4],
        [1, 5, 7, 3],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 1, 3, 2],
        [4, 6, 7, 5],
    ];
    FACES
        .iter()
        .flat_map(|f| [[c(f[0]), c(f[1]), c(f[2])], [c(f[0]), c(f[2]), c(f[3])]])
        .collect()
}

/// Vertex clustering (Rossignac and Borrel, 1993): the vertices are snapped to a grid over the
/// triangles' bounds, every cell's vertices merge into their mean, and the triangles that keep
/// three distinct cells are kept, once each. The grid is made coarser until at most `target`
/// triangles remain.
pub fn cluster(triangles: &[[Point3; 3]], target: usize) -> Vec<[Point3; 3]> {
    let bounds = triangles
        .iter()
        .flatten()
        .fold(Aabb::EMPTY, |b, &p| b.with_point(p));
    let extent = (bounds.max - bounds.min)
        .max_element()
        .max(f32::MIN_POSITIVE);
    // A surface of T triangles on an r³ grid keeps about r² cells; start near the target.
    let mut res = ((target as f32).sqrt() * 1.5).clamp(2.0, (1u32 << 20) as f32) as u32;
    loop {
        let cell = extent / res as f32;
        let key = |p: Point3| {
            let q = ((p - bounds.min) / cell)
                .floor()
                .as_uvec3()
                .min(glam::UVec3::splat(res));
            (q.x as u64) << 42 | (q.y as u64) << 21 | q.z as u64
        };
        let mut kept: HashSet<[u64; 3]> = HashSet::new();
        let mut order = Vec::new();
        for t in triangles {
            let k = t.map(key);
            if k[0] == k[1] || k[1] == k[2] || k[0] == k[2] {
                continue;
            }
            let mut sorted = k;
            sorted.sort_unstable();
            if kept.insert(sorted) {
                order.push(k);
            }
        }
        if order.len() <= target || res <= 2 {
            let mut mean: HashMap<u64, (Vec3, u32)> = HashMap::new();
            for t in triangles {
                for &p in t {
                    let e = mean.entry(key(p)).or_insert((Vec3::ZERO, 0));
                    e.0 += p;
                    e.1 += 1;
                }
            }
            let at = |k: u64| {
                let (sum, n) = mean[&k];
                sum / n as f32
            };
            return order.into_iter().map(|k| k.map(at)).collect();
        }
        let shrink = (target as f32 / order.len() as f32).sqrt() * 0.95;
        res = ((res as f32 * shrink) as u32).clamp(2, res - 1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_has_960_triangles_on_its_surface() {
        let s = Sphere {
            center: Vec3::new(1.0, 2.0, 3.0),
            radius: 0.5,
        };
        let t = sphere(&s);
        assert_eq!(t.len(), 960);
        for p in t.iter().flatten() {
            assert!(((*p - s.center).length() - 0.5).abs() < 1e-5);
        }
        // No degenerate triangles (the poles are fans, not squashed cells).
        for tri in &t {
            let area = (tri[1] - tri[0]).cross(tri[2] - tri[0]).length();
            assert!(area > 1e-6);
        }
    }

    #[test]
    fn a_plane_is_cut_to_the_region() {
        let region = Aabb::from_points(Vec3::splat(-2.0), Vec3::splat(2.0));
        let floor = Plane::new(Vec3::new(0.0, 0.5, 0.0), Vec3::Y);
        let t = plane(&floor, &region);
        assert_eq!(t.len(), 2, "a square: two triangles");
        let area: f32 = t
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum();
        assert!((area - 16.0).abs() < 1e-4);
        for p in t.iter().flatten() {
            assert!((p.y - 0.5).abs() < 1e-6);
        }
        // A diagonal plane through the centre cuts a regular hexagon: six corners, four
        // triangles, area (3√3/2)·(2√2)² = 12√3.
        let diag = Plane::new(Vec3::ZERO, Vec3::ONE);
        let t = plane(&diag, &region);
        assert_eq!(t.len(), 4);
        let area: f32 = t
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum();
        assert!((area - 12.0 * 3f32.sqrt()).abs() < 1e-3, "{area}");
        // A plane outside the region is not drawn.
        assert!(plane(&Plane::new(Vec3::splat(5.0), Vec3::Y), &region).is_empty());
    }

    #[test]
    fn clustering_keeps_the_shape_within_a_cell_and_meets_the_target() {
        // A finely triangulated unit square in z = 0: 2·300² = 180,000 triangles.
        let n = 300;
        let at = |i: u32, j: u32| Vec3::new(i as f32 / n as f32, j as f32 / n as f32, 0.0);
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                tris.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                tris.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        let out = cluster(&tris, 20_000);
        assert!(out.len() <= 20_000 && out.len() > 5_000, "{}", out.len());
        let area: f32 = out
            .iter()
            .map(|t| 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length())
            .sum();
        assert!((area - 1.0).abs() < 0.05, "area {area}");
        for p in out.iter().flatten() {
            assert!(p.z == 0.0 && p.x >= 0.0 && p.x <= 1.0 && p.y >= 0.0 && p.y <= 1.0);
        }
    }
}
