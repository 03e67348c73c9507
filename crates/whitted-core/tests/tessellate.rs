//! The tessellation that `whitted view` draws: every shape in world space, instances placed by
//! their transforms, planes cut to the region, and big meshes simplified.

mod common;

use common::*;
use whitted_core::tessellate::{plane_region, SIMPLIFIED_TARGET};
use whitted_core::*;

/// A height field of 2·n² triangles over [0, 1]² at y = 0.25.
fn grid_mesh(n: u32) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(i as f32 / n as f32, 0.25, j as f32 / n as f32));
        }
    }
    let v = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            indices.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            indices.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    Mesh {
        positions,
        indices,
        ..Default::default()
    }
}

#[test]
fn shapes_are_placed_in_world_space_and_big_meshes_are_simplified() {
    let mut b = SceneBuilder::default();
    let white = b.material(Material::matte(Rgb::WHITE));
    let red = b.material(Material::matte(Rgb::new(1.0, 0.0, 0.0)));
    b.add(plane(Vec3::ZERO, Vec3::Y), white);
    b.add(sphere(Vec3::new(0.0, 1.0, 0.0), 1.0), red);
    // A unit box moved to x = 10 by its instance.
    b.add_instanced(
        Shape::Cuboid(Cuboid {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        }),
        red,
        Transform::translate(Vec3::new(10.0, 0.0, 0.0)),
    );
    // A small mesh and a big one (2·250² = 125,000 triangles).
    for (n, m) in [(4u32, white), (250, red)] {
        let mesh = b.geometry.add_mesh(grid_mesh(n));
        for index in 0..2 * n * n {
            b.add(Shape::Triangle(Triangle { mesh, index }), m);
        }
    }
    let scene = b.build(perspective(Vec3::new(0.0, 2.0, -8.0), Vec3::ZERO, 40.0));
    let t = tessellate(&scene);

    let kinds: Vec<SurfaceKind> = t.surfaces.iter().map(|s| s.kind).collect();
    use SurfaceKind::*;
    assert_eq!(kinds, [Plane, Sphere, Mesh, Mesh, Box]);
    let counts: Vec<usize> = t.surfaces.iter().map(|s| s.triangles.len()).collect();
    assert_eq!(&counts[..3], &[2, 960, 32]);
    assert_eq!(counts[4], 12);
    assert!(
        counts[3] <= SIMPLIFIED_TARGET && counts[3] > 1000,
        "{}",
        counts[3]
    );
    assert_eq!(t.simplified.len(), 1);
    assert_eq!(
        (t.simplified[0].from, t.simplified[0].to),
        (125_000, counts[3])
    );
    assert_eq!(t.triangle_count(), counts.iter().sum::<usize>());

    // The box sits where its instance put it, and says which instance that is.
    let bx = &t.surfaces[4];
    assert_eq!(bx.instance, Some(2));
    for p in bx.triangles.iter().flatten() {
        assert!((10.0..=11.0).contains(&p.x) && (0.0..=1.0).contains(&p.y));
    }
    // The simplified mesh still lies in its plane and square.
    for p in t.surfaces[3].triangles.iter().flatten() {
        assert!(
            (p.y - 0.25).abs() < 1e-5 && (0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.z)
        );
    }
    // The floor spans the region: the finite bounds grown by half their diagonal.
    let region = plane_region(&scene);
    assert_eq!(t.region, region);
    let fin = scene.geometry.finite_bounds();
    assert!(region.min.x < fin.min.x - 5.0 && region.max.x > fin.max.x + 5.0);
    let floor = &t.surfaces[0].triangles;
    let xs = floor.iter().flatten().map(|p| p.x);
    let (lo, hi) = xs.fold((f32::MAX, f32::MIN), |(a, b), x| (a.min(x), b.max(x)));
    assert!((lo - region.min.x).abs() < 1e-4 && (hi - region.max.x).abs() < 1e-4);
}

#[test]
fn a_mesh_primitive_draws_its_triangles_once_per_material() {
    // The same 32 triangles as loose triangles and as one mesh primitive.
    let tessellate_with = |as_mesh: bool, face_materials: bool| {
        let mut b = SceneBuilder::default();
        let white = b.material(Material::matte(Rgb::WHITE));
        let red = b.material(Material::matte(Rgb::new(1.0, 0.0, 0.0)));
        let mut m = grid_mesh(4);
        m.face_materials = (0..32)
            .map(|f| if f % 2 == 0 { white } else { red })
            .collect();
        let mesh = b.geometry.add_mesh(m);
        if as_mesh {
            b.add(
                Shape::Mesh(MeshShape {
                    mesh,
                    face_materials,
                }),
                white,
            );
        } else {
            for index in 0..32 {
                b.add(Shape::Triangle(Triangle { mesh, index }), white);
            }
        }
        tessellate(&b.build(perspective(Vec3::new(0.0, 2.0, -8.0), Vec3::ZERO, 40.0)))
    };
    let loose = tessellate_with(false, false);
    let whole = tessellate_with(true, false);
    assert_eq!(whole.surfaces.len(), 1);
    assert_eq!(whole.surfaces[0].kind, SurfaceKind::Mesh);
    assert_eq!(whole.surfaces[0].triangles, loose.surfaces[0].triangles);
    // With its faces' own materials, the mesh is one surface per material, 16 triangles each.
    let split = tessellate_with(true, true);
    let per_material: Vec<(MaterialId, usize)> = split
        .surfaces
        .iter()
        .map(|s| (s.material, s.triangles.len()))
        .collect();
    assert_eq!(per_material, [(MaterialId(0), 16), (MaterialId(1), 16)]);
}
