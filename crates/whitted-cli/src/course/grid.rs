//! `-visualize_grid` (assignment 5): a uniform grid of NX × NY × NZ cells over the scene's finite
//! bounds, each cell marked by the objects that may touch it, drawn as opaque cubes.
//!
//! A cell is occupied by a sphere when its centre is within the radius plus half the cell's
//! diagonal (a conservative test: it keeps every cell the sphere meets and a few it does not);
//! by anything else (triangles, and every shape under a transform) when it overlaps or touches the
//! shape's world-space bounding box. Planes are unbounded and left out. Rays march
//! the cells in order (Amanatides and Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing",
//! Eurographics 1987) and the first occupied cell's entry face is shaded with the scene's lights
//! and the material of the first object that occupied the cell (ambient, diffuse and the
//! material's highlight; no shadows). The colours of the course's own visualisation were up to
//! each student, so only the cells, not their shading, are meant to match a reference.
//!
//! This is a visualisation, not an acceleration structure: the ordinary render never uses it.

use std::time::Instant;
use whitted_core::{
    Aabb, Image, MaterialId, Point3, RayStats, RenderConfig, RenderOutput, Rgb, Scene, Shape,
    Sphere, Vec3,
};

/// How close, as a fraction of a cell side, a cell must come to a sphere to count as touching it.
const TOUCH_SLACK: f32 = 1e-4;

/// Occupied cells and what occupies them.
pub(crate) struct VoxelGrid {
    bounds: Aabb,
    n: [u32; 3],
    cell: Vec3,
    /// The material of the first object inserted into each cell, x fastest.
    cells: Vec<Option<MaterialId>>,
}

impl VoxelGrid {
    /// An empty grid of `n` cells over `bounds`; flat bounds get a sliver of thickness so that
    /// every cell has a volume.
    pub(crate) fn new(bounds: Aabb, n: [u32; 3]) -> VoxelGrid {
        let mut bounds = bounds;
        let extent = (bounds.max - bounds.min).max_element().max(1e-6);
        for k in 0..3 {
            if bounds.max[k] - bounds.min[k] < extent * 1e-4 {
                bounds.min[k] -= extent * 5e-5;
                bounds.max[k] += extent * 5e-5;
            }
        }
        let nf = Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32);
        VoxelGrid {
            bounds,
            n,
            cell: (bounds.max - bounds.min) / nf,
            cells: vec![None; n[0] as usize * n[1] as usize * n[2] as usize],
        }
    }

    fn index(&self, c: [u32; 3]) -> usize {
        (c[2] as usize * self.n[1] as usize + c[1] as usize) * self.n[0] as usize + c[0] as usize
    }

    /// Whether cell `c` is occupied.
    pub(crate) fn get(&self, c: [u32; 3]) -> Option<MaterialId> {
        self.cells[self.index(c)]
    }

    /// The number of occupied cells.
    #[cfg(test)]
    pub(crate) fn count(&self) -> usize {
        self.cells.iter().filter(|c| c.is_some()).count()
    }

    fn cell_box(&self, c: [u32; 3]) -> Aabb {
        let min = self.bounds.min + Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) * self.cell;
        Aabb {
            min,
            max: min + self.cell,
        }
    }

    /// The cells overlapping `b` (clamped to the grid), or `None` when `b` misses the grid.
    fn cell_range(&self, b: &Aabb) -> Option<([u32; 3], [u32; 3])> {
        let mut lo = [0u32; 3];
        let mut hi = [0u32; 3];
        for k in 0..3 {
            if b.max[k] < self.bounds.min[k] || b.min[k] > self.bounds.max[k] {
                return None;
            }
            // Boxes that end exactly on a cell boundary also reach the cell beyond it; the slack
            // keeps that decision independent of the rounding of the division.
            let f = |x: f32| (x - self.bounds.min[k]) / self.cell[k];
            let top = (self.n[k] - 1) as f32;
            lo[k] = (f(b.min[k]) - TOUCH_SLACK).floor().clamp(0.0, top) as u32;
            hi[k] = (f(b.max[k]) + TOUCH_SLACK).floor().clamp(0.0, top) as u32;
        }
        Some((lo, hi))
    }

    fn mark(&mut self, c: [u32; 3], m: MaterialId) {
        let i = self.index(c);
        self.cells[i].get_or_insert(m);
    }

    fn insert_box(&mut self, b: &Aabb, m: MaterialId) {
        let Some((lo, hi)) = self.cell_range(b) else {
            return;
        };
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    self.mark([x, y, z], m);
                }
            }
        }
    }

    fn insert_sphere(&mut self, s: &Sphere, m: MaterialId) {
        // Cells up to half a diagonal beyond the sphere's bounds may pass the test below.
        let half_diagonal = 0.5 * self.cell.length();
        let reach = Aabb {
            min: s.center - Vec3::splat(s.radius + half_diagonal),
            max: s.center + Vec3::splat(s.radius + half_diagonal),
        };
        let Some((lo, hi)) = self.cell_range(&reach) else {
            return;
        };
        let touch = TOUCH_SLACK * self.cell.min_element();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let b = self.cell_box([x, y, z]);
                    let centre = (b.min + b.max) * 0.5;
                    // The course's conservative test: the cell's centre is within the radius
                    // plus half the cell's diagonal. It keeps every cell the sphere meets, and
                    // a few it does not, exactly as the references output5_01c, output5_02a
                    // and output5_02b (long cells, where the test reaches well beyond the
                    // sphere's bounds) show; the slack absorbs the rounding of the cell corners.
                    if (centre - s.center).length() <= s.radius + half_diagonal + touch {
                        self.mark([x, y, z], m);
                    }
                }
            }
        }
    }

    /// Marks the cells of every finite object of the scene.
    pub(crate) fn insert_scene(&mut self, scene: &Scene) {
        let g = &scene.geometry;
        for prim in &g.root.prims {
            match &prim.shape {
                Shape::Plane(_) => {}
                Shape::Sphere(s) => self.insert_sphere(s, prim.material),
                Shape::Instance(inst) => {
                    let xf = inst.world_from_object;
                    // A triangle's cells are those of its transformed vertices' box.
                    let triangle_box = |mesh: &whitted_core::Mesh, index: usize| {
                        mesh.indices[index].iter().fold(Aabb::EMPTY, |b, &v| {
                            b.with_point(xf.point(mesh.positions[v as usize]))
                        })
                    };
                    for q in &g.groups[inst.group.0 as usize].prims {
                        let local = q.shape.bounds(g);
                        if !local.is_finite() {
                            continue;
                        }
                        let world = match &q.shape {
                            Shape::Triangle(t) => triangle_box(g.mesh(t.mesh), t.index as usize),
                            Shape::Mesh(m) => {
                                let mesh = g.mesh(m.mesh);
                                for index in 0..mesh.indices.len() {
                                    let material = match m.face_materials {
                                        true => mesh.face_materials[index],
                                        false => q.material,
                                    };
                                    self.insert_box(&triangle_box(mesh, index), material);
                                }
                                continue;
                            }
                            _ => local
                                .corners()
                                .iter()
                                .fold(Aabb::EMPTY, |b, &c| b.with_point(xf.point(c))),
                        };
                        self.insert_box(&world, q.material);
                    }
                }
                other => {
                    let b = other.bounds(g);
                    if b.is_finite() {
                        self.insert_box(&b, prim.material);
                    }
                }
            }
        }
    }

    /// The first occupied cell along the ray: distance, entry-face normal (facing the ray) and
    /// the cell's material.
    pub(crate) fn march(&self, o: Point3, d: Vec3) -> Option<(f32, Vec3, MaterialId)> {
        let (mut t_enter, mut t_exit) = (0.0_f32, f32::INFINITY);
        let mut axis = d.abs().max_position();
        for k in 0..3 {
            let inv = 1.0 / d[k];
            let (mut a, mut b) = (
                (self.bounds.min[k] - o[k]) * inv,
                (self.bounds.max[k] - o[k]) * inv,
            );
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            if a.is_nan() || b.is_nan() {
                // A ray parallel to a slab that starts inside it: the slab does not limit t.
                if o[k] < self.bounds.min[k] || o[k] > self.bounds.max[k] {
                    return None;
                }
                continue;
            }
            if a > t_enter {
                t_enter = a;
                axis = k;
            }
            t_exit = t_exit.min(b);
        }
        if t_enter > t_exit {
            return None;
        }
        let p = o + d * t_enter;
        let mut c = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_max = [f32::INFINITY; 3];
        let mut t_delta = [f32::INFINITY; 3];
        for k in 0..3 {
            let f = ((p[k] - self.bounds.min[k]) / self.cell[k]).floor() as i64;
            c[k] = f.clamp(0, self.n[k] as i64 - 1);
            if d[k] > 0.0 {
                step[k] = 1;
                let next = self.bounds.min[k] + (c[k] + 1) as f32 * self.cell[k];
                t_max[k] = t_enter + (next - p[k]) / d[k];
                t_delta[k] = self.cell[k] / d[k];
            } else if d[k] < 0.0 {
                step[k] = -1;
                let next = self.bounds.min[k] + c[k] as f32 * self.cell[k];
                t_max[k] = t_enter + (next - p[k]) / d[k];
                t_delta[k] = -self.cell[k] / d[k];
            }
        }
        let mut t = t_enter;
        loop {
            let cell = [c[0] as u32, c[1] as u32, c[2] as u32];
            if let Some(m) = self.get(cell) {
                let mut n = Vec3::ZERO;
                n[axis] = -d[axis].signum();
                return Some((t, n, m));
            }
            let k = if t_max[0] < t_max[1] {
                if t_max[0] < t_max[2] {
                    0
                } else {
                    2
                }
            } else if t_max[1] < t_max[2] {
                1
            } else {
                2
            };
            if !t_max[k].is_finite() {
                return None;
            }
            t = t_max[k];
            t_max[k] += t_delta[k];
            c[k] += step[k];
            axis = k;
            if c[k] < 0 || c[k] >= self.n[k] as i64 {
                return None;
            }
        }
    }
}

/// Renders the occupied cells of an `n` grid over `scene`'s finite bounds.
pub(crate) fn render_grid(scene: &Scene, cfg: &RenderConfig, n: [u32; 3]) -> RenderOutput {
    let start = Instant::now();
    let mut grid = VoxelGrid::new(scene.geometry.finite_bounds(), n);
    let bounds_ok = !scene.geometry.finite_bounds().is_empty();
    if bounds_ok {
        grid.insert_scene(scene);
    }
    let (w, h) = (cfg.width, cfg.height);
    let px = w as usize * h as usize;
    let mut image = Image {
        width: w,
        height: h,
        color: Vec::with_capacity(px),
        depth: cfg.aovs.depth.then(|| Vec::with_capacity(px)),
        normal: cfg.aovs.normal.then(|| Vec::with_capacity(px)),
        albedo: None,
        rays: None,
        samples: None,
        ao: None,
    };
    let aspect = w as f32 / h as f32;
    for y in 0..h {
        for x in 0..w {
            let ray = scene.camera.generate_ray(
                (x as f32 + 0.5) / w as f32,
                (y as f32 + 0.5) / h as f32,
                aspect,
            );
            let o = ray.origin;
            let hit = if bounds_ok {
                grid.march(o, ray.dir)
            } else {
                None
            };
            let (color, depth, normal) = match hit {
                None => (scene.background, f32::INFINITY, Vec3::ZERO),
                Some((t, nrm, m)) => {
                    let p = o + ray.dir * t;
                    (shade(scene, m, p, nrm, -ray.dir), t, nrm)
                }
            };
            image.color.push(color);
            if let Some(d) = &mut image.depth {
                d.push(depth);
            }
            if let Some(v) = &mut image.normal {
                v.push(normal);
            }
        }
    }
    RenderOutput {
        image,
        stats: RayStats {
            camera: px as u64,
            ..Default::default()
        },
        elapsed: start.elapsed(),
    }
}

/// Ambient plus, per light, diffuse and the course's Blinn highlight, without shadows.
fn shade(scene: &Scene, id: MaterialId, p: Point3, n: Vec3, wo: Vec3) -> Rgb {
    let m = scene.material_at(id, [0.0; 2], p);
    let kd = m.diffuse.eval([0.0; 2], p);
    let mut c = scene.ambient * m.ambient.unwrap_or(kd);
    for light in &scene.lights {
        let Some(ls) = light.sample_li(p) else {
            continue;
        };
        let cos = n.dot(ls.wi).max(0.0);
        let h = (ls.wi + wo).normalize_or_zero();
        let spec = m.specular * n.dot(h).max(0.0).powf(m.shininess);
        c += ls.li * (kd * cos + spec);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sphere_fills_its_one_cell_and_misses_the_corners_of_five() {
        let s = Sphere {
            center: Point3::ZERO,
            radius: 1.0,
        };
        let mut one = VoxelGrid::new(s.bounds(), [1, 1, 1]);
        one.insert_sphere(&s, MaterialId(0));
        assert_eq!(one.count(), 1);
        let mut five = VoxelGrid::new(s.bounds(), [5, 5, 5]);
        five.insert_sphere(&s, MaterialId(0));
        // The eight corner cells' centres are √3·0.8 ≈ 1.39 from the sphere's centre, more than
        // the radius plus half a cell diagonal (1 + 0.35): outside. All others are inside.
        assert!(five.get([0, 0, 0]).is_none() && five.get([4, 4, 4]).is_none());
        assert!(five.get([2, 2, 2]).is_some() && five.get([0, 2, 2]).is_some());
        assert_eq!(five.count(), 125 - 8);
    }

    #[test]
    fn marching_finds_the_first_occupied_cell_and_its_face() {
        let b = Aabb {
            min: Point3::ZERO,
            max: Point3::splat(4.0),
        };
        let mut g = VoxelGrid::new(b, [4, 4, 4]);
        g.mark([2, 1, 1], MaterialId(3));
        let (t, n, m) = g
            .march(Point3::new(-1.0, 1.5, 1.5), Vec3::X)
            .expect("hits the cell");
        assert!((t - 3.0).abs() < 1e-5, "t = {t}");
        assert_eq!((n, m), (-Vec3::X, MaterialId(3)));
        assert!(g.march(Point3::new(-1.0, 3.5, 1.5), Vec3::X).is_none());
    }
}
