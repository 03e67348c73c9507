//! Triangle meshes with shared vertex buffers, and their triangles.
//!
//! A [`Mesh`] owns positions, optional per-vertex normals and UVs, index triples and optional
//! per-face materials. In a scene a mesh is one primitive, a [`MeshShape`], which the scene
//! searches with the mesh's own tree (shared by every instance of the mesh); a [`Triangle`] is a
//! mesh index plus a triangle index, eight bytes, for the loose triangles of scene files.
//! Intersection uses the watertight algorithm of Woop, Benthin and Wald ("Watertight Ray/Triangle Intersection", JCGT
//! 2013), so rays through a shared edge hit one of its two triangles, never neither, and it rejects
//! hits whose `t` is not provably positive (pbrt-v4 §6.8.7).

mod intersect4;
#[cfg(target_arch = "x86_64")]
mod intersect8;

pub(crate) use intersect4::{any_hit_of_lanes, closest_of_lanes, pad_lane};
#[cfg(target_arch = "x86_64")]
pub(crate) use intersect8::{gather8, lanes8_kz, Columns8, Lanes8, Ray8};

use crate::accel::Aabb;
use crate::interaction::LocalGeometry;
use crate::math::{gamma, is_finite3, Float, Point3, Transform, Vec3};
use crate::ray::Ray;
use crate::scene::{Geometry, MaterialId, MeshId};

/// A triangle mesh.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Point3>,
    /// Per-vertex shading normals; empty for flat shading.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates; empty when absent.
    pub uvs: Vec<[Float; 2]>,
    /// Vertex index triples, counter-clockwise seen from the outside.
    pub indices: Vec<[u32; 3]>,
    /// One material per triangle (an OBJ file's `usemtl`), used by a [`MeshShape`] whose
    /// `face_materials` is set; empty when the mesh has none.
    pub face_materials: Vec<MaterialId>,
}

/// A whole mesh as one primitive of a group.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MeshShape {
    /// The mesh.
    pub mesh: MeshId,
    /// Whether each triangle takes its material from [`Mesh::face_materials`] instead of the
    /// primitive's.
    pub face_materials: bool,
}

/// Why a mesh cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshError {
    /// An index refers past the end of the vertex buffer.
    IndexOutOfRange {
        /// The triangle.
        triangle: usize,
        /// The bad index.
        index: u32,
        /// How many vertices there are.
        n_vertices: usize,
    },
    /// A position, normal or UV is NaN or infinite.
    NotFinite {
        /// The vertex.
        vertex: usize,
    },
    /// Per-face materials are present but not one per triangle.
    FaceMaterialCount {
        /// How many there are.
        found: usize,
        /// How many triangles there are.
        n_triangles: usize,
    },
    /// Normals or UVs are present but not one per vertex.
    AttributeCount {
        /// Which attribute.
        attribute: &'static str,
        /// How many there are.
        found: usize,
        /// How many vertices there are.
        n_vertices: usize,
    },
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MeshError::IndexOutOfRange { triangle, index, n_vertices } => write!(
                f,
                "triangle {triangle} uses vertex index {index}, but the mesh has {n_vertices} vertices"
            ),
            MeshError::NotFinite { vertex } => write!(f, "vertex {vertex} has a NaN or infinite attribute"),
            MeshError::FaceMaterialCount { found, n_triangles } => {
                write!(f, "{found} face materials for {n_triangles} triangles (need one per triangle)")
            }
            MeshError::AttributeCount { attribute, found, n_vertices } => {
                write!(f, "{found} {attribute} for {n_vertices} vertices (need one per vertex)")
            }
        }
    }
}

impl std::error::Error for MeshError {}

impl Mesh {
    /// Checks indices and attributes, so that intersecting the mesh can never index out of bounds.
    pub fn validate(&self) -> Result<(), MeshError> {
        let n_vertices = self.positions.len();
        for (attribute, found) in [("normals", self.normals.len()), ("uvs", self.uvs.len())] {
            if found != 0 && found != n_vertices {
                return Err(MeshError::AttributeCount {
                    attribute,
                    found,
                    n_vertices,
                });
            }
        }
        let n_triangles = self.indices.len();
        if !self.face_materials.is_empty() && self.face_materials.len() != n_triangles {
            return Err(MeshError::FaceMaterialCount {
                found: self.face_materials.len(),
                n_triangles,
            });
        }
        for (triangle, tri) in self.indices.iter().enumerate() {
            for &index in tri {
                if index as usize >= n_vertices {
                    return Err(MeshError::IndexOutOfRange {
                        triangle,
                        index,
                        n_vertices,
                    });
                }
            }
        }
        for vertex in 0..n_vertices {
            let finite = is_finite3(self.positions[vertex])
                && self.normals.get(vertex).is_none_or(|n| is_finite3(*n))
                && self
                    .uvs
                    .get(vertex)
                    .is_none_or(|uv| uv[0].is_finite() && uv[1].is_finite());
            if !finite {
                return Err(MeshError::NotFinite { vertex });
            }
        }
        Ok(())
    }

    /// Replaces the normals by area-weighted averages of the face normals, for smooth shading of
    /// a mesh that has none.
    pub fn compute_vertex_normals(&mut self) {
        let mut normals = vec![Vec3::ZERO; self.positions.len()];
        for &[a, b, c] in &self.indices {
            let (pa, pb, pc) = (
                self.positions[a as usize],
                self.positions[b as usize],
                self.positions[c as usize],
            );
            // The cross product's length is twice the area, which is the weighting wanted.
            let n = (pb - pa).cross(pc - pa);
            for i in [a, b, c] {
                normals[i as usize] += n;
            }
        }
        for n in &mut normals {
            *n = n.normalize_or_zero();
        }
        self.normals = normals;
    }

    /// Moves the mesh by `xf`: positions as points, shading normals by the inverse transpose,
    /// and, where `xf` mirrors (negative determinant), two vertices of every triangle swapped, so
    /// that the winding still makes the outward normal the geometric one. The normals are not
    /// renormalised: a hit interpolates them linearly (and then normalises), so the shading
    /// normal points as it did for the mesh seen through an instance under `xf`, which
    /// interpolates in object space and transforms the result. (Unit normals would weigh the
    /// vertices differently under a non-uniform scale.)
    pub fn transform(&mut self, xf: &Transform) {
        for p in &mut self.positions {
            *p = xf.point(*p);
        }
        for n in &mut self.normals {
            *n = xf.normal(*n);
        }
        if xf.determinant() < 0.0 {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Renumbers the vertices in the order the triangles `faces` (a permutation of the
    /// triangles, or part of one) first name them, the vertices no listed triangle names
    /// keeping their order after those: positions, normals and UVs move together and the index
    /// triples are rewritten, so that every triangle has the same vertices as before, in the
    /// same order, and the triangles keep their numbers. [`Bvh::build_mesh_in_leaf_order`]
    /// passes a mesh tree's leaf order, which puts the vertices of a leaf's triangles next to
    /// one another in memory: the traversal reads them leaf by leaf.
    ///
    /// [`Bvh::build_mesh_in_leaf_order`]: crate::accel::Bvh::build_mesh_in_leaf_order
    pub fn renumber_vertices(&mut self, faces: &[u32]) {
        const UNSEEN: u32 = u32::MAX;
        let n = self.positions.len();
        // new_of[old] is the vertex's new number; old_of is the inverse.
        let mut new_of = vec![UNSEEN; n];
        let mut old_of = Vec::with_capacity(n);
        let faces = faces.iter().map(|&f| f as usize);
        for v in faces.flat_map(|f| self.indices[f]).chain(0..n as u32) {
            if new_of[v as usize] == UNSEEN {
                new_of[v as usize] = old_of.len() as u32;
                old_of.push(v);
            }
        }
        debug_assert_eq!(old_of.len(), n);
        // Each attribute in the new order; absent ones (empty) stay absent.
        fn permute<T: Copy>(attr: &mut Vec<T>, old_of: &[u32]) {
            if !attr.is_empty() {
                *attr = old_of.iter().map(|&v| attr[v as usize]).collect();
            }
        }
        permute(&mut self.positions, &old_of);
        permute(&mut self.normals, &old_of);
        permute(&mut self.uvs, &old_of);
        for tri in &mut self.indices {
            *tri = tri.map(|v| new_of[v as usize]);
        }
    }

    /// The box of triangle `index` (which must exist).
    #[inline]
    pub fn triangle_bounds(&self, index: usize) -> Aabb {
        let [a, b, c] = self.indices[index].map(|i| self.positions[i as usize]);
        Aabb::from_points(a, b).with_point(c)
    }

    /// Bounds of all vertices.
    pub fn bounds(&self) -> Aabb {
        self.positions
            .iter()
            .fold(Aabb::EMPTY, |b, &p| b.with_point(p))
    }
}

/// One triangle of a mesh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Triangle {
    /// The mesh.
    pub mesh: MeshId,
    /// Which triangle of it.
    pub index: u32,
}

impl Triangle {
    /// The three vertex positions.
    #[inline]
    pub fn vertices(&self, geometry: &Geometry) -> [Point3; 3] {
        let mesh = geometry.mesh(self.mesh);
        let [a, b, c] = mesh.indices[self.index as usize];
        [
            mesh.positions[a as usize],
            mesh.positions[b as usize],
            mesh.positions[c as usize],
        ]
    }

    /// Bounds.
    pub fn bounds(&self, geometry: &Geometry) -> Aabb {
        geometry
            .mesh(self.mesh)
            .triangle_bounds(self.index as usize)
    }

    /// Watertight intersection; returns `t` and the barycentrics (b1, b2) of vertices 1 and 2.
    #[inline]
    pub fn intersect(
        &self,
        geometry: &Geometry,
        ray: &Ray,
        t_max: Float,
    ) -> Option<(Float, [Float; 2])> {
        let [p0, p1, p2] = self.vertices(geometry);
        intersect_triangle(ray, t_max, p0, p1, p2).map(|(t, b1, b2)| (t, [b1, b2]))
    }

    /// Interpolated geometry at barycentrics `uv` = (b1, b2).
    pub fn geometry(&self, geometry: &Geometry, uv: [Float; 2]) -> LocalGeometry {
        let mesh = geometry.mesh(self.mesh);
        let [ia, ib, ic] = mesh.indices[self.index as usize];
        let (ia, ib, ic) = (ia as usize, ib as usize, ic as usize);
        let (p0, p1, p2) = (mesh.positions[ia], mesh.positions[ib], mesh.positions[ic]);
        let (b1, b2) = (uv[0], uv[1]);
        let b0 = 1.0 - b1 - b2;
        let p = b0 * p0 + b1 * p1 + b2 * p2;
        let p_error = gamma(7) * ((b0 * p0).abs() + (b1 * p1).abs() + (b2 * p2).abs());
        let mut ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        let mut ns = ng;
        if !mesh.normals.is_empty() {
            let n = (b0 * mesh.normals[ia] + b1 * mesh.normals[ib] + b2 * mesh.normals[ic])
                .normalize_or_zero();
            if n != Vec3::ZERO {
                ns = n;
                // Vertex normals say which side is outside; the geometric normal follows them.
                if ng.dot(ns) < 0.0 {
                    ng = -ng;
                }
            }
        }
        let area2 = (p1 - p0).cross(p2 - p0).length();
        let (tex, uv_area2) = if mesh.uvs.is_empty() {
            ([b1, b2], 1.0)
        } else {
            let (ua, ub, uc) = (mesh.uvs[ia], mesh.uvs[ib], mesh.uvs[ic]);
            let uv_area2 =
                ((ub[0] - ua[0]) * (uc[1] - ua[1]) - (uc[0] - ua[0]) * (ub[1] - ua[1])).abs();
            (
                [
                    b0 * ua[0] + b1 * ub[0] + b2 * uc[0],
                    b0 * ua[1] + b1 * ub[1] + b2 * uc[1],
                ],
                uv_area2,
            )
        };
        // A triangle with degenerate uvs gets density 0: the coarsest level, its mean colour.
        let uv_density = if uv_area2 > 0.0 {
            (area2 / uv_area2).sqrt()
        } else {
            0.0
        };
        LocalGeometry {
            p,
            p_error,
            ng,
            ns,
            uv: tex,
            uv_density,
        }
    }
}

/// The mesh queries' rule for which of two hits is the closest: a hit at `t` on face `face`
/// wins over the best so far, `best = (t, face)`, if it is closer, or exactly as close and on
/// a lower face. Every hit is decided against the query's own bound (not one that shrinks as
/// hits are found), so the closest hit is the least `(t, face)` of all the triangles the ray
/// hits, whatever order they are tested in: a brute-force loop over the faces, the tree in
/// any traversal order, and packets of rays all find the same triangle. (With a shrinking
/// bound and "first found wins", a ray through an edge shared by two triangles, hitting both
/// at the same `t`, took whichever the traversal reached first.)
#[inline(always)]
pub(crate) fn closer(t: Float, face: u32, best: (Float, u32)) -> bool {
    t < best.0 || (t == best.0 && face < best.1)
}

/// The watertight ray–triangle test. Returns `(t, b1, b2)`.
#[inline]
pub fn intersect_triangle(
    ray: &Ray,
    t_max: Float,
    p0: Point3,
    p1: Point3,
    p2: Point3,
) -> Option<(Float, Float, Float)> {
    TriangleRay::new(ray).intersect(t_max, p0, p1, p2)
}

/// What the watertight test needs of a ray, computed once so that many triangles can be tested
/// against it (the BVH does this for groups of triangles). Testing through it is bit-for-bit the
/// same as [`intersect_triangle`].
#[derive(Clone, Copy, Debug)]
pub struct TriangleRay {
    origin: Point3,
    /// The axes that become x, y and z: z is the ray's largest direction component.
    k: [usize; 3],
    /// The shear (sx, sy) that turns the ray into the +z axis, and sz = 1 / d_z.
    shear: Vec3,
}

impl TriangleRay {
    /// The axis of the ray's largest direction component, which the test makes z.
    #[inline(always)]
    pub(crate) fn kz(&self) -> usize {
        self.k[2]
    }

    /// The permutation and shear for `ray`.
    #[inline]
    pub fn new(ray: &Ray) -> TriangleRay {
        let ad = ray.dir.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z {
                0
            } else {
                2
            }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let kx = if kz == 2 { 0 } else { kz + 1 };
        let ky = if kx == 2 { 0 } else { kx + 1 };
        let d = Vec3::new(ray.dir[kx], ray.dir[ky], ray.dir[kz]);
        TriangleRay {
            origin: ray.origin,
            k: [kx, ky, kz],
            shear: Vec3::new(-d.x / d.z, -d.y / d.z, 1.0 / d.z),
        }
    }

    /// The test against the triangle (p0, p1, p2) for hits in `(0, t_max)`.
    #[inline]
    pub fn intersect(
        &self,
        t_max: Float,
        p0: Point3,
        p1: Point3,
        p2: Point3,
    ) -> Option<(Float, Float, Float)> {
        // Translate to the ray origin, permute so that the ray's largest direction component is
        // z, then shear so the ray becomes the +z axis; the test is then 2-D and its edge
        // functions are exact in sign for shared edges.
        let [kx, ky, kz] = self.k;
        let permute = |v: Vec3| Vec3::new(v[kx], v[ky], v[kz]);
        let mut p0t = permute(p0 - self.origin);
        let mut p1t = permute(p1 - self.origin);
        let mut p2t = permute(p2 - self.origin);
        let (sx, sy, sz) = (self.shear.x, self.shear.y, self.shear.z);
        p0t.x += sx * p0t.z;
        p0t.y += sy * p0t.z;
        p1t.x += sx * p1t.z;
        p1t.y += sy * p1t.z;
        p2t.x += sx * p2t.z;
        p2t.y += sy * p2t.z;

        let mut e0 = p1t.x * p2t.y - p1t.y * p2t.x;
        let mut e1 = p2t.x * p0t.y - p2t.y * p0t.x;
        let mut e2 = p0t.x * p1t.y - p0t.y * p1t.x;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            // An edge function of exactly zero is decided in double precision, as the paper says.
            e0 = (p1t.x as f64 * p2t.y as f64 - p1t.y as f64 * p2t.x as f64) as Float;
            e1 = (p2t.x as f64 * p0t.y as f64 - p2t.y as f64 * p0t.x as f64) as Float;
            e2 = (p0t.x as f64 * p1t.y as f64 - p0t.y as f64 * p1t.x as f64) as Float;
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }
        p0t.z *= sz;
        p1t.z *= sz;
        p2t.z *= sz;
        let t_scaled = e0 * p0t.z + e1 * p1t.z + e2 * p2t.z;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let (b0, b1, b2) = (e0 * inv_det, e1 * inv_det, e2 * inv_det);
        let t = t_scaled * inv_det;
        let _ = b0;

        // Reject t that is not provably greater than zero given the rounding above.
        let max_zt = Vec3::new(p0t.z, p1t.z, p2t.z).abs().max_element();
        let delta_z = gamma(3) * max_zt;
        let max_xt = Vec3::new(p0t.x, p1t.x, p2t.x).abs().max_element();
        let max_yt = Vec3::new(p0t.y, p1t.y, p2t.y).abs().max_element();
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = Vec3::new(e0, e1, e2).abs().max_element();
        let delta_t =
            3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        // Written so that a NaN fails: the edge functions and `t` overflow to infinities, and
        // their differences to NaN, for vertices about 1e19 from the origin (products of two
        // sheared coordinates beyond the largest float), and `t <= delta_t || t >= t_max` let
        // a NaN `t` through as a hit, also of triangles the ray misses.
        if !(t > delta_t && t < t_max) {
            return None;
        }
        Some((t, b1, b2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mesh of `n_tris` triangles over `n_vertices` vertices named at random (some vertices
    /// unnamed), with normals and UVs that identify each vertex.
    fn random_mesh(n_vertices: u32, n_tris: usize, seed: u64) -> Mesh {
        let mut state = seed;
        let mut next = move |n: u32| {
            // A 64-bit LCG (Knuth's MMIX constants); the high bits are the better ones.
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % n as u64) as u32
        };
        let v = |i: u32| i as Float;
        Mesh {
            positions: (0..n_vertices)
                .map(|i| Vec3::new(v(i), 2.0 * v(i), -v(i)))
                .collect(),
            normals: (0..n_vertices).map(|i| Vec3::new(0.0, v(i), 1.0)).collect(),
            uvs: (0..n_vertices).map(|i| [v(i), 0.5]).collect(),
            indices: (0..n_tris)
                .map(|_| [next(n_vertices), next(n_vertices), next(n_vertices)])
                .collect(),
            face_materials: Vec::new(),
        }
    }

    #[test]
    fn renumbered_vertices_follow_the_faces_and_every_triangle_keeps_its_own() {
        for seed in 0..20 {
            let before = random_mesh(60, 40, seed);
            // Some faces in a shuffled order, the rest left out.
            let faces: Vec<u32> = (0..40)
                .map(|f| (f * 7 + seed as u32) % 40)
                .take(30)
                .collect();
            let mut after = before.clone();
            after.renumber_vertices(&faces);
            assert_eq!(after.positions.len(), before.positions.len());
            assert_eq!(after.indices.len(), before.indices.len());
            // Every triangle names the same vertices (position, normal, UV), in the same order.
            for (f, (a, b)) in after.indices.iter().zip(&before.indices).enumerate() {
                for k in 0..3 {
                    let (va, vb) = (a[k] as usize, b[k] as usize);
                    assert_eq!(after.positions[va], before.positions[vb], "face {f}");
                    assert_eq!(after.normals[va], before.normals[vb], "face {f}");
                    assert_eq!(after.uvs[va], before.uvs[vb], "face {f}");
                }
            }
            // Every vertex is kept once: the positions are a permutation of the old ones.
            let key = |p: &Point3| p.x.to_bits();
            let mut old: Vec<u32> = before.positions.iter().map(key).collect();
            let mut new: Vec<u32> = after.positions.iter().map(key).collect();
            old.sort_unstable();
            new.sort_unstable();
            assert_eq!(old, new);
            // The listed faces name vertices in order of first use: 0, 1, 2, … with no gaps.
            let mut next_new = 0;
            for &f in &faces {
                for v in after.indices[f as usize] {
                    assert!(v <= next_new, "vertex {v} named before {next_new}");
                    if v == next_new {
                        next_new += 1;
                    }
                }
            }
            // The vertices no listed face names keep their relative order after those.
            let rest: Vec<u32> = after.positions[next_new as usize..]
                .iter()
                .map(key)
                .collect();
            assert!(rest
                .windows(2)
                .all(|w| f32::from_bits(w[0]) < f32::from_bits(w[1])));
        }
    }
}
