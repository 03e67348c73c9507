//! The BVH against brute force, and meshes that must be watertight under it.
//!
//! Every scene is built twice: once left with linear search everywhere (the reference, which
//! tests every primitive) and once with [`Geometry::build_accel`]. Over random scenes of spheres,
//! boxes, triangles, planes and instanced groups, and random rays, both must report the same
//! closest hit (same primitive, same instance, bit-identical `t`) and the same any-hit answer.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use std::collections::HashMap;
use whitted_core::*;

#[derive(Clone, Debug)]
enum PrimDesc {
    Sphere([f32; 3], f32),
    Cuboid([f32; 3], [f32; 3]),
    Triangle([f32; 3], [[f32; 3]; 3]),
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

fn coord(r: f32) -> impl Strategy<Value = [f32; 3]> {
    [-r..r, -r..r, -r..r]
}

fn prim_desc() -> impl Strategy<Value = PrimDesc> {
    prop_oneof![
        (coord(10.0), 0.05f32..3.0).prop_map(|(c, r)| PrimDesc::Sphere(c, r)),
        (coord(10.0), [0.05f32..4.0, 0.05f32..4.0, 0.05f32..4.0])
            .prop_map(|(c, s)| PrimDesc::Cuboid(c, s)),
        (coord(10.0), [coord(3.0), coord(3.0), coord(3.0)])
            .prop_map(|(c, v)| PrimDesc::Triangle(c, v)),
    ]
}

#[derive(Clone, Debug)]
struct InstanceDesc {
    group: usize,
    translate: [f32; 3],
    axis: [f32; 3],
    degrees: f32,
    scale: [f32; 3],
}

#[derive(Clone, Debug)]
struct SceneDesc {
    top: Vec<PrimDesc>,
    plane: Option<([f32; 3], [f32; 3])>,
    groups: Vec<Vec<PrimDesc>>,
    instances: Vec<InstanceDesc>,
}

fn scene_desc() -> impl Strategy<Value = SceneDesc> {
    let groups = prop::collection::vec(prop::collection::vec(prim_desc(), 1..40), 1..3);
    (
        prop::collection::vec(prim_desc(), 0..80),
        prop::option::weighted(0.3, (coord(10.0), coord(1.0))),
        groups,
        prop::collection::vec(
            (
                0usize..8,
                coord(10.0),
                coord(1.0),
                -180.0f32..180.0,
                [0.3f32..3.0, 0.3f32..3.0, 0.3f32..3.0],
            ),
            0..6,
        ),
    )
        .prop_map(|(top, plane, groups, inst)| {
            let n_groups = groups.len();
            SceneDesc {
                top,
                plane,
                groups,
                instances: inst
                    .into_iter()
                    .map(|(g, translate, axis, degrees, scale)| InstanceDesc {
                        group: g % n_groups,
                        translate,
                        axis,
                        degrees,
                        scale,
                    })
                    .collect(),
            }
        })
}

/// Appends the primitives to `prims`, triangles into the mesh `mesh`.
fn add_prims(geometry: &mut Geometry, mesh: MeshId, descs: &[PrimDesc]) -> Vec<Primitive> {
    descs
        .iter()
        .map(|d| {
            let shape = match *d {
                PrimDesc::Sphere(c, r) => Shape::Sphere(Sphere {
                    center: v3(c),
                    radius: r,
                }),
                PrimDesc::Cuboid(c, s) => Shape::Cuboid(Cuboid {
                    min: v3(c),
                    max: v3(c) + v3(s),
                }),
                PrimDesc::Triangle(c, vs) => {
                    let m = &mut geometry.meshes[mesh.0 as usize];
                    let base = m.positions.len() as u32;
                    m.positions.extend(vs.iter().map(|&p| v3(c) + v3(p)));
                    m.indices.push([base, base + 1, base + 2]);
                    Shape::Triangle(Triangle {
                        mesh,
                        index: m.indices.len() as u32 - 1,
                    })
                }
            };
            Primitive {
                shape,
                material: MaterialId(0),
            }
        })
        .collect()
}

/// The scene with linear search everywhere (the reference).
fn brute_force(desc: &SceneDesc) -> Geometry {
    let mut g = Geometry::default();
    let mesh = g.add_mesh(Mesh::default());
    g.root.prims = add_prims(&mut g, mesh, &desc.top);
    if let Some((p, n)) = desc.plane {
        let n = v3(n) + Vec3::new(0.0, 0.0, 1.5);
        g.root.prims.push(Primitive {
            shape: Shape::Plane(Plane::new(v3(p), n)),
            material: MaterialId(0),
        });
    }
    for group in &desc.groups {
        let prims = add_prims(&mut g, mesh, group);
        g.add_group(Group {
            prims,
            accel: Accel::Linear,
        });
    }
    for inst in &desc.instances {
        let axis = v3(inst.axis) + Vec3::new(0.0, 1.5, 0.0);
        let xf = Transform::translate(v3(inst.translate)).then_after(
            &Transform::rotate(axis, inst.degrees)
                .unwrap()
                .then_after(&Transform::scale(v3(inst.scale)).unwrap()),
        );
        g.root.prims.push(Primitive {
            shape: Shape::Instance(Box::new(Instance {
                group: GroupId(inst.group as u32),
                world_from_object: xf,
                // Linear search never looks at bounds; build_accel computes them.
                bounds: Aabb::INFINITE,
            })),
            material: MaterialId(0),
        });
    }
    g
}

#[derive(Clone, Debug)]
struct RayDesc {
    origin: [f32; 3],
    /// Where the ray is aimed, so that most rays pass through the populated region.
    target: [f32; 3],
    t_max: Option<f32>,
}

fn ray_desc() -> impl Strategy<Value = RayDesc> {
    (coord(18.0), coord(12.0), prop::option::of(0.01f32..2.0)).prop_map(
        |(origin, target, t_max)| RayDesc {
            origin,
            target,
            t_max,
        },
    )
}

fn ray_of(r: &RayDesc) -> Option<Ray> {
    let dir = v3(r.target) - v3(r.origin);
    (dir.length() > 1e-3).then(|| Ray {
        origin: v3(r.origin),
        dir,
        t_max: r.t_max.unwrap_or(f32::INFINITY),
    })
}

/// Asserts that packets of rays get the answers each ray gets on its own: packets of eight
/// consecutive rays (in random directions, mostly split into single rays) and, for each ray, a
/// packet of it and seven neighbours fanned out from its origin (the coherent packets the packet
/// traversal takes whole).
fn check_packets(g: &Geometry, rays: &[Ray]) -> Result<(), TestCaseError> {
    let fans = rays.iter().map(|r| {
        let side = r.dir.cross(Vec3::new(0.3, 0.9, 0.1)).normalize_or_zero() * r.dir.length();
        (0..8)
            .map(|k| Ray {
                dir: r.dir + side * (0.002 * k as f32),
                ..*r
            })
            .collect::<Vec<_>>()
    });
    // An empty packet has no answers.
    prop_assert!(g.intersect_packet(&[]).iter().all(Option::is_none));
    prop_assert_eq!(g.occluded_packet(&[]), 0);
    for packet in rays.chunks(8).map(<[Ray]>::to_vec).chain(fans) {
        let found = g.intersect_packet(&packet);
        let blocked = g.occluded_packet(&packet);
        for (k, ray) in packet.iter().enumerate() {
            prop_assert_eq!(
                found[k],
                g.intersect(ray),
                "closest hit of {:?} in a packet",
                ray
            );
            let alone = g.occluded(ray);
            prop_assert_eq!(
                blocked & (1 << k) != 0,
                alone,
                "any hit of {:?} in a packet",
                ray
            );
        }
        prop_assert!(found[packet.len()..].iter().all(Option::is_none));
    }
    Ok(())
}

/// Asserts the accelerated answers equal the brute-force ones, also in packets; returns how many
/// rays hit.
fn check_against_brute_force(
    reference: &Geometry,
    accelerated: &Geometry,
    rays: &[RayDesc],
) -> Result<usize, TestCaseError> {
    let mut n_hits = 0;
    check_packets(
        accelerated,
        &rays.iter().filter_map(ray_of).collect::<Vec<_>>(),
    )?;
    for r in rays {
        let Some(ray) = ray_of(r) else { continue };
        let expected = reference.intersect(&ray);
        let found = accelerated.intersect(&ray);
        prop_assert_eq!(found, expected, "closest hit of {:?}", ray);
        n_hits += expected.is_some() as usize;
        prop_assert_eq!(
            accelerated.occluded(&ray),
            reference.occluded(&ray),
            "any hit of {:?}",
            ray
        );
    }
    Ok(n_hits)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn bvh_closest_and_any_hit_equal_brute_force(
        desc in scene_desc(),
        rays in prop::collection::vec(ray_desc(), 200),
    ) {
        let reference = brute_force(&desc);
        let mut accelerated = reference.clone();
        accelerated.build_accel();
        check_against_brute_force(&reference, &accelerated, &rays)?;
    }
}

#[test]
fn random_scenes_are_not_trivially_empty() {
    // Guards the property test against a generator that produces scenes the rays never hit, in
    // which "equal to brute force" would hold vacuously: over a fixed sample, most scenes must
    // yield hits, and the accelerated geometry must actually have BVHs.
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut n_hits, mut n_rays, mut n_bvh) = (0, 0, 0);
    for _ in 0..20 {
        let desc = scene_desc().new_tree(&mut runner).unwrap().current();
        let rays: Vec<RayDesc> = (0..200)
            .map(|_| ray_desc().new_tree(&mut runner).unwrap().current())
            .collect();
        let reference = brute_force(&desc);
        let mut accelerated = reference.clone();
        accelerated.build_accel();
        n_bvh += matches!(accelerated.root.accel, Accel::Bvh(_)) as usize;
        n_hits += check_against_brute_force(&reference, &accelerated, &rays).unwrap();
        n_rays += rays.len();
    }
    assert!(n_bvh >= 15, "only {n_bvh} of 20 scenes got a top-level BVH");
    assert!(
        n_hits * 4 > n_rays,
        "only {n_hits} of {n_rays} rays hit anything"
    );
}

/// A unit icosphere: the icosahedron with each triangle split into four `levels` times and the
/// new vertices pushed onto the sphere. Closed, every edge shared by exactly two triangles.
fn icosphere(levels: u32) -> Mesh {
    let t = (1.0 + 5.0f32.sqrt()) / 2.0;
    let mut positions: Vec<Vec3> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&p| v3(p).normalize())
    .collect();
    let mut indices: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut midpoint: HashMap<(u32, u32), u32> = HashMap::new();
        let mut mid = |a: u32, b: u32, positions: &mut Vec<Vec3>| {
            *midpoint.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let p = (positions[a as usize] + positions[b as usize]).normalize();
                positions.push(p);
                positions.len() as u32 - 1
            })
        };
        indices = indices
            .iter()
            .flat_map(|&[a, b, c]| {
                let ab = mid(a, b, &mut positions);
                let bc = mid(b, c, &mut positions);
                let ca = mid(c, a, &mut positions);
                [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
            })
            .collect();
    }
    Mesh {
        positions,
        indices,
        ..Default::default()
    }
}

/// The icosphere as one mesh primitive, placed at the root directly (`xf` = None) or through an
/// instance.
fn closed_mesh_geometry(levels: u32, xf: Option<Transform>) -> Geometry {
    let mut g = Geometry::default();
    let mesh = g.add_mesh(icosphere(levels));
    let prims = vec![Primitive {
        shape: Shape::Mesh(MeshShape {
            mesh,
            face_materials: false,
        }),
        material: MaterialId(0),
    }];
    match xf {
        None => g.root.prims = prims,
        Some(xf) => {
            let group = g.add_group(Group {
                prims,
                accel: Accel::Linear,
            });
            g.root.prims.push(Primitive {
                shape: Shape::Instance(Box::new(Instance {
                    group,
                    world_from_object: xf,
                    bounds: Aabb::INFINITE,
                })),
                material: MaterialId(0),
            });
        }
    }
    g.build_accel();
    g
}

fn unit_dir(d: [f32; 3]) -> Option<Vec3> {
    v3(d).try_normalize()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn no_ray_from_inside_a_closed_mesh_escapes(
        origins in prop::collection::vec(coord(0.55), 50),
        dirs in prop::collection::vec(coord(1.0), 50),
    ) {
        // The faces of the level-4 icosphere are more than 0.99 from its centre, so every origin
        // in the ball of radius 0.9 is inside; origins of the cube outside that ball are skipped.
        let geometry = closed_mesh_geometry(4, None);
        for (o, d) in origins.iter().zip(&dirs) {
            let Some(dir) = unit_dir(*d) else { continue };
            let o = v3(*o);
            if o.length() >= 0.9 {
                continue;
            }
            let ray = Ray::new(o, dir);
            let hit = geometry.intersect(&ray);
            prop_assert!(hit.is_some(), "ray {:?} escaped the closed mesh", ray);
            let p = ray.at(hit.unwrap().t);
            // The hit lies on the mesh, which is within [cos(θ_max), 1] of the unit sphere.
            prop_assert!(p.length() <= 1.0 + 1e-5 && p.length() >= 0.9, "hit at |p| = {}", p.length());
            prop_assert!(geometry.occluded(&ray));
        }
    }
}

#[test]
fn rays_through_every_edge_and_vertex_of_a_closed_mesh_hit_it() {
    // The hard cases for watertightness: rays aimed exactly at shared edges and vertices, where
    // a non-watertight test (or a BVH box test that rounds the wrong way) lets rays slip between
    // the triangles. Done for the mesh at the root and for an instance of it under a rotation and
    // non-uniform scale, so both BVH levels take part.
    let xf = Transform::translate(Vec3::new(3.0, -1.0, 2.0)).then_after(
        &Transform::rotate(Vec3::new(1.0, 2.0, 3.0), 37.0)
            .unwrap()
            .then_after(&Transform::scale(Vec3::new(2.0, 0.5, 1.3)).unwrap()),
    );
    for placement in [None, Some(xf)] {
        let geometry = closed_mesh_geometry(3, placement);
        let to_world = |p: Vec3| placement.map_or(p, |xf| xf.point(p));
        let mesh = &geometry.meshes[0];
        let mut targets: Vec<Vec3> = mesh.positions.clone();
        for &[a, b, c] in &mesh.indices {
            for (i, j) in [(a, b), (b, c), (c, a)] {
                targets.push(0.5 * (mesh.positions[i as usize] + mesh.positions[j as usize]));
            }
        }
        let origins = [
            Vec3::ZERO,
            Vec3::new(0.3, -0.2, 0.1),
            Vec3::new(-0.5, 0.4, 0.2),
        ];
        let mut n_rays = 0;
        for o in origins {
            for &t in &targets {
                let (o_w, t_w) = (to_world(o), to_world(t));
                let ray = Ray::new(o_w, t_w - o_w);
                assert!(
                    geometry.intersect(&ray).is_some(),
                    "ray from {o} to mesh point {t} escaped (placement {placement:?})"
                );
                assert!(geometry.occluded(&ray));
                n_rays += 1;
            }
        }
        assert!(n_rays > 3 * 3 * 640);
    }
}

#[test]
fn scene_new_builds_bvhs() {
    let geometry = closed_mesh_geometry(2, None);
    let frame = CameraFrame::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, Vec3::Y).unwrap();
    let mut unbuilt = Geometry::default();
    unbuilt.add_mesh(geometry.meshes[0].clone());
    unbuilt.root.prims = geometry.root.prims.clone();
    let scene = Scene::new(
        unbuilt,
        vec![Material::matte(Rgb::WHITE)],
        vec![],
        Rgb::BLACK,
        Rgb::BLACK,
        Camera::perspective(frame, 45.0),
    )
    .unwrap();
    let stats = scene.geometry.bvh_stats();
    assert!(matches!(
        scene.geometry.mesh_accel(MeshId(0)),
        Accel::Bvh(_)
    ));
    assert_eq!(stats.prims, 320);
    assert!(stats.nodes > 0 && stats.depth > 0);
}

fn triangle_soup() -> impl Strategy<Value = Vec<PrimDesc>> {
    prop::collection::vec(
        (coord(10.0), [coord(3.0), coord(3.0), coord(3.0)])
            .prop_map(|(c, v)| PrimDesc::Triangle(c, v)),
        5..200,
    )
}

/// The soup as one mesh primitive (at the root, or in group 0 for instances), with the
/// triangles in the soup's order.
fn as_mesh(desc: &SceneDesc) -> Geometry {
    let mut g = brute_force(desc);
    let soup = g.meshes[0].clone();
    let prim = Primitive {
        shape: Shape::Mesh(MeshShape {
            mesh: MeshId(0),
            face_materials: false,
        }),
        material: MaterialId(0),
    };
    if desc.instances.is_empty() {
        g.root.prims = vec![prim];
    } else {
        g.groups[0].prims = vec![prim];
    }
    g.meshes[0] = soup;
    g.build_accel();
    g
}

/// Asserts that the mesh's hits are the loose triangles' brute-force hits: same triangle, same
/// instance, bit-identical `t` and barycentrics, and the same any-hit answer, also in packets.
fn check_mesh_against_loose_triangles(
    loose: &Geometry,
    mesh: &Geometry,
    rays: &[RayDesc],
) -> Result<usize, TestCaseError> {
    let mut n_hits = 0;
    check_packets(mesh, &rays.iter().filter_map(ray_of).collect::<Vec<_>>())?;
    for r in rays {
        let Some(ray) = ray_of(r) else { continue };
        let expected = loose
            .intersect(&ray)
            .map(|h| (h.t, h.prim_idx, h.instance_idx, h.uv));
        let found = mesh.intersect(&ray).map(|h| {
            prop_assert_eq!(h.prim_idx, 0);
            Ok((h.t, h.face, h.instance_idx, h.uv))
        });
        let found = found.transpose()?;
        prop_assert_eq!(found, expected, "closest hit of {:?}", ray);
        n_hits += expected.is_some() as usize;
        prop_assert_eq!(
            mesh.occluded(&ray),
            loose.occluded(&ray),
            "any hit of {:?}",
            ray
        );
    }
    Ok(n_hits)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn a_mesh_primitive_and_its_own_tree_equal_brute_force_over_its_triangles(
        soup in triangle_soup(),
        rays in prop::collection::vec(ray_desc(), 200),
        rotate in -180.0f32..180.0,
    ) {
        // The reference is the soup as loose triangles, each a primitive, searched linearly; the
        // mesh is one primitive searched by its own tree, at the root and inside two instances
        // that share that tree.
        let at_root = SceneDesc { top: soup.clone(), plane: None, groups: vec![vec![]], instances: vec![] };
        let loose = brute_force(&at_root);
        let mesh = as_mesh(&at_root);
        prop_assert_eq!(mesh.root.prims.len(), 1);
        let Accel::Bvh(bvh) = mesh.mesh_accel(MeshId(0)) else { panic!("no tree over {} triangles", soup.len()) };
        // Nodes, and per triangle its face number and its vertex index triple in leaf order: no
        // per-triangle primitive, no vertex copy.
        let s = bvh.stats();
        let node_bytes = std::mem::size_of::<whitted_core::accel::bvh::WideNode>();
        prop_assert_eq!(s.bytes, s.nodes * node_bytes + soup.len() * (4 + 12));
        prop_assert_eq!(mesh.bvh_stats(), s);
        check_mesh_against_loose_triangles(&loose, &mesh, &rays)?;

        let place = |translate: [f32; 3], scale| InstanceDesc { group: 0, translate, axis: [0.3, 0.0, 0.2], degrees: rotate, scale };
        let instanced = SceneDesc {
            top: vec![],
            plane: None,
            groups: vec![soup],
            instances: vec![place([1.0, 2.0, 3.0], [1.0, 0.7, 1.4]), place([-2.0, 0.0, 1.0], [0.5, 0.5, 0.5])],
        };
        let loose = brute_force(&instanced);
        let mesh = as_mesh(&instanced);
        // The two instances share the mesh's one tree: it is counted once.
        prop_assert_eq!(mesh.bvh_stats().prims, s.prims);
        check_mesh_against_loose_triangles(&loose, &mesh, &rays)?;
    }
}

#[test]
fn small_meshes_are_searched_linearly_and_per_face_materials_reach_the_hit() {
    // Two facing triangles along z with different materials; a mesh this small has no tree.
    let mut g = Geometry::default();
    let mesh = g.add_mesh(Mesh {
        positions: [
            [-1.0, -1.0, 1.0],
            [1.0, -1.0, 1.0],
            [0.0, 1.0, 1.0],
            [-1.0, -1.0, 2.0],
            [1.0, -1.0, 2.0],
            [0.0, 1.0, 2.0],
        ]
        .map(v3)
        .to_vec(),
        indices: vec![[3, 4, 5], [0, 1, 2]],
        face_materials: vec![MaterialId(1), MaterialId(2)],
        ..Default::default()
    });
    g.root.prims.push(Primitive {
        shape: Shape::Mesh(MeshShape {
            mesh,
            face_materials: true,
        }),
        material: MaterialId(0),
    });
    g.build_accel();
    assert!(matches!(g.mesh_accel(mesh), Accel::Linear));
    let ray = Ray::new(Vec3::ZERO, Vec3::Z);
    let hit = g.intersect(&ray).unwrap();
    // The nearer triangle is the second one, at z = 1.
    assert_eq!((hit.t, hit.face), (1.0, 1));
    assert_eq!(g.hit_material(&hit), MaterialId(2));
    assert_eq!(g.interaction(&ray, &hit).material, MaterialId(2));
    // From behind the far one, it is the first triangle's material.
    let back = Ray::new(Vec3::new(0.0, 0.0, 3.0), -Vec3::Z);
    let hit = g.intersect(&back).unwrap();
    assert_eq!(
        (hit.t, hit.face, g.hit_material(&hit)),
        (1.0, 0, MaterialId(1))
    );
}

/// A mesh's tree asked about another mesh, with fewer vertices than the tree's leaves name,
/// answers for that mesh (by searching it in order) instead of reading past its vertices.
#[test]
fn a_tree_asked_about_a_smaller_mesh_answers_for_that_mesh() {
    let (big, small) = (icosphere(3), icosphere(1));
    assert!(small.positions.len() < big.positions.len());
    let bounds: Vec<Aabb> = (0..big.indices.len())
        .map(|i| big.triangle_bounds(i))
        .collect();
    let tree = accel::Bvh::build_mesh(&bounds, &big.indices);
    let mut hits = 0;
    for k in 0..64 {
        let a = k as f32 * 0.7;
        let origin = Vec3::new(3.0 * a.cos(), 0.3 * (k % 5) as f32 - 0.6, 3.0 * a.sin());
        let ray = Ray::new(origin, (Vec3::new(0.1, 0.05, -0.1) - origin).normalize());
        let want = accel::bvh::mesh::intersect_mesh_linear(&small, &ray, ray.t_max);
        assert_eq!(tree.intersect_mesh(&small, &ray, ray.t_max), want);
        assert_eq!(tree.occluded_mesh(&small, &ray), want.is_some());
        hits += want.is_some() as usize;
    }
    assert_eq!(hits, 64, "every ray aims at the sphere's inside");
}

/// Eight rays aimed at `mesh` (a sphere about the origin) from around it: `tree`'s mesh
/// queries, single rays and packets, give the answers of the search in order, and every ray
/// hits.
fn assert_mesh_queries_answer_as_in_order(tree: &accel::Bvh, mesh: &Mesh) {
    let rays: Vec<Ray> = (0..8)
        .map(|k| {
            let a = k as f32 * 0.7;
            let origin = Vec3::new(3.0 * a.cos(), 0.2 * k as f32 - 0.7, 3.0 * a.sin());
            Ray::new(origin, (Vec3::new(0.1, 0.05, -0.1) - origin).normalize())
        })
        .collect();
    let t_max: Vec<Float> = rays.iter().map(|r| r.t_max).collect();
    let packet = accel::bvh::packet::intersect_mesh8(tree, mesh, &rays, &t_max);
    let blocked = accel::bvh::packet::occluded_mesh8(tree, mesh, &rays);
    for (k, ray) in rays.iter().enumerate() {
        let want = accel::bvh::mesh::intersect_mesh_linear(mesh, ray, ray.t_max);
        assert!(want.is_some(), "ray {k} aims at the sphere");
        assert_eq!(tree.intersect_mesh(mesh, ray, ray.t_max), want, "ray {k}");
        assert!(tree.occluded_mesh(mesh, ray), "ray {k}");
        assert_eq!(packet[k], want, "ray {k} in a packet");
        assert!(blocked & (1 << k) != 0, "ray {k} in a packet");
    }
}

/// A generic tree (`Bvh::build`, built from boxes alone, without the vertex offsets of a mesh's
/// tree) asked a mesh query answers by searching the mesh in order, single rays and packets,
/// instead of slicing offsets it does not have.
#[test]
fn a_generic_tree_asked_a_mesh_query_searches_in_order() {
    let mesh = icosphere(2);
    let bounds: Vec<Aabb> = (0..mesh.indices.len())
        .map(|i| mesh.triangle_bounds(i))
        .collect();
    let tree = accel::Bvh::build(&bounds);
    assert_mesh_queries_answer_as_in_order(&tree, &mesh);
}

/// A mesh naming a vertex beyond what the tree's `u32` byte offsets reach
/// (`MAX_TREE_VERTICES`) gets a tree without them, and its queries, single rays and packets,
/// search the triangles in order instead of reading through truncated offsets. (The tree is
/// built from index triples alone, so the test needs no 4 GiB of positions: the triples are
/// the icosphere's plus one naming vertex 2^28, and the mesh asked is the icosphere.)
#[test]
fn a_tree_over_too_many_vertices_for_offsets_searches_in_order() {
    let mesh = icosphere(3);
    let mut indices = mesh.indices.clone();
    let mut bounds: Vec<Aabb> = (0..indices.len())
        .map(|i| mesh.triangle_bounds(i))
        .collect();
    indices.push([accel::bvh::MAX_TREE_VERTICES as u32, 0, 1]);
    bounds.push(mesh.triangle_bounds(0));
    let tree = accel::Bvh::build_mesh(&bounds, &indices);
    assert!(tree.stats().nodes > 0, "a tree, without offsets");
    assert_mesh_queries_answer_as_in_order(&tree, &mesh);
}

#[test]
fn rays_with_nan_or_infinite_components_reach_nothing() {
    // Such a ray's slab distances can be NaN on every axis, which the box test ignores, so
    // without the check in `Bvh::enter` every lane of a node passed, the unused ones too, and
    // the traversal followed their child references out of the tree (a panic). Here: a mesh's
    // own tree (an icosphere of 1,280 triangles) and a top-level tree over spheres.
    let mesh = closed_mesh_geometry(3, None);
    let mut spheres = Geometry::default();
    for i in 0..64 {
        spheres.root.prims.push(Primitive {
            shape: Shape::Sphere(Sphere {
                center: Vec3::new((i % 8) as f32 * 3.0, (i / 8) as f32 * 3.0, 0.0),
                radius: 1.0,
            }),
            material: MaterialId(0),
        });
    }
    spheres.build_accel();
    assert!(matches!(spheres.root.accel, Accel::Bvh(_)));
    let (nan, inf) = (Float::NAN, Float::INFINITY);
    let origin = Vec3::new(0.1, 0.2, 5.0);
    let down = Vec3::new(0.0, 0.0, -1.0);
    let bad = [
        Ray::new(origin, Vec3::splat(nan)),
        Ray::new(origin, Vec3::new(nan, 0.0, -1.0)),
        Ray::new(origin, Vec3::new(0.0, inf, -1.0)),
        Ray::new(origin, Vec3::splat(inf)),
        Ray::new(Vec3::splat(nan), down),
        Ray::new(Vec3::new(0.1, -inf, 5.0), down),
        Ray::new(Vec3::splat(inf), down),
    ];
    for g in [&mesh, &spheres] {
        // The same scene does answer a good ray (so "nothing" below is not a broken scene).
        let good = Ray::new(Vec3::new(0.1, 0.2, 5.0), down);
        assert!(g.intersect(&good).is_some() && g.occluded(&good));
        for ray in &bad {
            assert!(g.intersect(ray).is_none(), "{ray:?}");
            assert!(!g.occluded(ray), "{ray:?}");
        }
        let hits = g.intersect_packet(&bad);
        assert!(hits.iter().all(Option::is_none), "{hits:?}");
        assert_eq!(g.occluded_packet(&bad), 0);
    }
}
