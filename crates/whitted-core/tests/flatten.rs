//! `Geometry::flatten_single_instances`: a mesh only one instance uses, moved into world space,
//! looks to every ray as it did through the instance (same hits, normals and sides, also under
//! a mirroring transform), and meshes that several instances share stay instanced.

use proptest::prelude::*;
use whitted_core::*;

/// An octahedron of radius 1 with vertex normals pointing outwards, wound counter-clockwise
/// seen from outside.
fn octahedron() -> Mesh {
    let positions = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let (px, nx, py, ny, pz, nz) = (0, 1, 2, 3, 4, 5);
    let indices = vec![
        [px, py, pz],
        [py, nx, pz],
        [nx, ny, pz],
        [ny, px, pz],
        [py, px, nz],
        [nx, py, nz],
        [ny, nx, nz],
        [px, ny, nz],
    ];
    Mesh {
        normals: positions.clone(),
        positions,
        uvs: Vec::new(),
        indices,
        face_materials: Vec::new(),
    }
}

/// The octahedron under `xf`, as an instance, `uses` times (each a separate instance of one
/// group), its tree built unless `flatten`, which flattens first.
fn geometry(xf: Transform, uses: usize, flatten: bool) -> Geometry {
    let mut g = Geometry::default();
    let mesh = g.add_mesh(octahedron());
    let group = g.add_group(Group {
        prims: vec![Primitive {
            shape: Shape::Mesh(MeshShape {
                mesh,
                face_materials: false,
            }),
            material: MaterialId(0),
        }],
        accel: Accel::default(),
    });
    for _ in 0..uses {
        g.add_instance(group, xf);
    }
    if flatten {
        g.flatten_single_instances();
    }
    g.build_accel();
    g
}

/// A transform that rotates, scales unevenly, translates and, if `mirror`, mirrors in x.
fn transform(
    axis: [f32; 3],
    degrees: f32,
    scale: [f32; 3],
    shift: [f32; 3],
    mirror: bool,
) -> Transform {
    let s = Vec3::from(scale)
        * if mirror {
            Vec3::new(-1.0, 1.0, 1.0)
        } else {
            Vec3::ONE
        };
    Transform::translate(Vec3::from(shift))
        .then_after(&Transform::rotate(Vec3::from(axis), degrees).unwrap())
        .then_after(&Transform::scale(s).unwrap())
}

#[test]
fn only_meshes_used_once_leave_their_instance() {
    let xf = transform(
        [0.0, 1.0, 0.0],
        30.0,
        [1.0, 2.0, 1.0],
        [0.0, 0.0, 5.0],
        false,
    );
    let once = geometry(xf, 1, true);
    assert!(matches!(
        once.root.prims.as_slice(),
        [Primitive {
            shape: Shape::Mesh(_),
            ..
        }]
    ));
    assert!(once.groups[0].prims.is_empty());
    let twice = geometry(xf, 2, true);
    assert_eq!(twice.root.prims.len(), 2);
    assert!(twice
        .root
        .prims
        .iter()
        .all(|p| matches!(p.shape, Shape::Instance(_))));
    // Not moved: every triangle has its own vertices where they were. (Compared triangle by
    // triangle: building the tree renumbers the mesh's vertices in leaf order.)
    let corners = |m: &Mesh| -> Vec<[Vec3; 3]> {
        m.indices
            .iter()
            .map(|t| t.map(|v| m.positions[v as usize]))
            .collect()
    };
    assert_eq!(
        corners(&twice.meshes[0]),
        corners(&octahedron()),
        "a shared mesh is not moved"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Rays from a sphere of radius 6 around the octahedron's centre towards points near it.
    #[test]
    fn a_flattened_mesh_looks_as_it_did_through_its_instance(
        axis in prop::array::uniform3(-1.0f32..1.0),
        degrees in -180.0f32..180.0,
        scale in prop::array::uniform3(0.5f32..2.0),
        shift in prop::array::uniform3(-3.0f32..3.0),
        mirror in any::<bool>(),
        rays in prop::collection::vec(
            (prop::array::uniform3(-1.0f32..1.0), prop::array::uniform3(-0.8f32..0.8)), 64),
    ) {
        prop_assume!(Vec3::from(axis).length() > 0.1);
        let xf = transform(axis, degrees, scale, shift, mirror);
        let instanced = geometry(xf, 1, false);
        let flat = geometry(xf, 1, true);
        prop_assert!(matches!(flat.root.prims[0].shape, Shape::Mesh(_)));
        let centre = Vec3::from(shift);
        let mut hits = 0;
        for (from, to) in rays {
            let Some(from) = Vec3::from(from).try_normalize() else { continue };
            let origin = centre + 6.0 * from;
            let ray = Ray::new(origin, (xf.point(Vec3::from(to)) - origin).normalize());
            let (a, b) = (instanced.intersect(&ray), flat.intersect(&ray));
            // Every ray aims at a point inside the octahedron's box, some miss near its edges;
            // a ray that grazes an edge may hit on one side of the rounding and miss on the
            // other, so only rays that both hit are compared.
            let (Some(a), Some(b)) = (a, b) else { continue };
            hits += 1;
            let (sa, sb) = (instanced.interaction(&ray, &a), flat.interaction(&ray, &b));
            // Flattening moves each vertex by the rounding of its transform, a few units in the
            // last place of coordinates of magnitude at most about 5 (|shift| ≤ 3, a scaled
            // radius ≤ 2): far below `MOVED`. The instanced path rounds the ray's transform
            // likewise. A surface moved by δ along its normal moves the hit by δ/|cos θ| along a
            // ray at angle θ to the normal, so a grazing ray's hits may differ by much more than
            // rounding of `t` itself (a case with |cos θ| = 5e-4 differed by 1.9e-4 relative).
            const MOVED: Float = 1e-5;
            let cos = ray.dir.dot(sa.ng).abs();
            prop_assert!(
                (a.t - b.t).abs() <= 1e-4 * a.t + MOVED / cos,
                "t {} against {} at |cos θ| {}", a.t, b.t, cos
            );
            prop_assert!(sa.ng.dot(sb.ng) > 0.9999, "ng {:?} against {:?}", sa.ng, sb.ng);
            prop_assert!(sa.ns.dot(sb.ns) > 0.999, "ns {:?} against {:?}", sa.ns, sb.ns);
            prop_assert_eq!(sa.front_face, sb.front_face);
            // From outside, the first hit is on the outside.
            prop_assert!(sb.front_face);
        }
        prop_assert!(hits > 8, "only {} rays hit", hits);
    }
}
