//! Self-intersection ("acne") and determinism.
//!
//! Rays leaving a surface start from a point offset by that point's floating-point error bound.
//! These tests show that this holds at every scale: a ray spawned away from a convex surface never
//! re-hits it (pbrt-v4's `Reintersect` test, over random shapes, scales and positions), and a
//! whole scene renders the same picture when scaled by 1e-3 and by 1e4. They also pin down
//! decision 0.1 of the design: the image does not depend on threads or tiling.

mod common;

use common::*;
use proptest::prelude::*;
use whitted_core::*;

/// A uniformly distributed unit vector from two numbers in [0, 1).
fn unit(u: f32, v: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * v;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A random shape of size `scale` placed `offset` (in multiples of its size) from the origin,
/// optionally inside an instance with a non-uniform scale and a rotation.
fn random_scene(kind: u8, scale: f32, offset: Vec3, instanced: bool) -> Scene {
    let c = offset * scale;
    let shape = match kind {
        0 => sphere(c, scale),
        1 => Shape::Cuboid(Cuboid {
            min: c - Vec3::new(1.0, 0.5, 2.0) * scale,
            max: c + Vec3::new(1.0, 0.5, 2.0) * scale,
        }),
        2 => plane(c, Vec3::new(0.3, 1.0, -0.2)),
        _ => Shape::Sphere(Sphere {
            center: c,
            radius: 0.1 * scale,
        }),
    };
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    if kind == 3 {
        // Triangles: a single triangle mesh around c.
        let mesh = Mesh {
            positions: vec![
                c + Vec3::new(-1.0, -0.7, 0.1) * scale,
                c + Vec3::new(1.2, -0.5, -0.2) * scale,
                c + Vec3::new(0.1, 1.1, 0.3) * scale,
            ],
            indices: vec![[0, 1, 2]],
            ..Default::default()
        };
        let id = b.geometry.add_mesh(mesh);
        if instanced {
            // The mesh as one primitive, under the same kind of transform as the other shapes.
            let xf = Transform::translate(c)
                .then_after(&Transform::rotate(Vec3::new(1.0, 2.0, 0.5), 37.0).unwrap())
                .then_after(&Transform::scale(Vec3::new(3.0, 0.5, 1.5)).unwrap())
                .then_after(&Transform::translate(-c));
            let mesh = Shape::Mesh(MeshShape {
                mesh: id,
                face_materials: false,
            });
            b.add_instanced(mesh, m, xf);
        } else {
            b.add(Shape::Triangle(Triangle { mesh: id, index: 0 }), m);
        }
    } else if instanced {
        let xf = Transform::translate(c)
            .then_after(&Transform::rotate(Vec3::new(1.0, 2.0, 0.5), 37.0).unwrap())
            .then_after(&Transform::scale(Vec3::new(3.0, 0.5, 1.5)).unwrap())
            .then_after(&Transform::translate(-c));
        b.add_instanced(shape, m, xf);
    } else {
        b.add(shape, m);
    }
    b.build(orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 1.0))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// From any hit point, a ray leaving to the outside of a convex surface (sphere, box, plane,
    /// triangle; plain or under a non-uniform instance transform) never hits that surface again,
    /// and a ray leaving to the inside of a sphere or box only hits its far side.
    #[test]
    fn spawned_rays_never_reintersect(
        kind in 0u8..4,
        log_scale in -4.0f32..5.0,
        offset in prop::array::uniform3(-100.0f32..100.0),
        instanced in any::<bool>(),
        a in prop::array::uniform4(0.0f32..1.0),
    ) {
        let scale = 10f32.powf(log_scale);
        let offset = Vec3::from_array(offset);
        let scene = random_scene(kind, scale, offset, instanced);
        // Aim a ray from far away at a random point near the shape's centre.
        let target = offset * scale + (unit(a[0], a[1]) * 0.5) * scale;
        let dir = unit(a[2], a[3]);
        let origin = target - dir * (50.0 * scale);
        let ray = Ray::new(origin, dir);
        let Some(hit) = scene.geometry.intersect(&ray) else { return Ok(()) };
        let si = scene.geometry.interaction(&ray, &hit);
        prop_assert!(si.ng.is_normalized());
        for i in 0..16 {
            let w = unit(((i as f32) * 0.618 + a[0]) % 1.0, ((i as f32) * 0.382 + a[1]) % 1.0);
            let outward = si.ng.dot(w) > 0.0;
            let spawned = si.spawn_ray(w);
            let again = scene.geometry.intersect(&spawned);
            if outward || kind >= 2 {
                prop_assert!(again.is_none(), "re-hit at t = {:?} (scale {scale}, kind {kind}, instanced {instanced})", again.map(|h| h.t));
            } else if let Some(h) = again {
                // Into a solid, the ray must reach another part of its surface, not the point it
                // left. Another part lies beyond the start's error box along the normal, or
                // farther from the start than the two points' error boxes reach: a ray leaving
                // a sphere at an angle θ to its tangent plane meets the far side a chord 2R·sin θ
                // away but only 2R·sin²θ from the tangent plane, which for a grazing ray can be
                // inside the error box of a point far from the origin (a case of scale 0.4 at 36
                // units: 5.0e-5 against a box of 5.1e-5, the chord 1.1e-2 long, the boxes
                // reaching 1.8e-4). Near an edge of a box, the other part can be an adjacent face
                // a hair away, so the distance alone would not do either. A point re-hit through
                // rounding is within the start's error box in both senses.
                let si2 = scene.geometry.interaction(&spawned, &h);
                let separation = si.ng.dot(si2.p - si.p).abs();
                let error_box = si.ng.abs().dot(si.p_error);
                let distance = (si2.p - si.p).length();
                let error_reach = si.p_error.length() + si2.p_error.length();
                prop_assert!(
                    separation > error_box || distance > error_reach,
                    "re-hit {separation} from the tangent plane, within the error box \
                     {error_box}, and {distance} from the start, within the error boxes' reach \
                     {error_reach} (scale {scale}, kind {kind})"
                );
                if kind == 1 {
                    prop_assert!(h.uv[0] != hit.uv[0], "a box re-hit on the face it left (scale {scale})");
                }
            }
        }
    }
}

/// The lecture's kind of scene: a shiny and a glass sphere on a plane under two lights.
fn acne_scene(s: f32) -> Scene {
    let mut b = SceneBuilder {
        ambient: Rgb::splat(0.1),
        background: Rgb::new(0.2, 0.3, 0.5),
        ..Default::default()
    };
    let floor = b.material(Material::phong(
        Rgb::new(0.8, 0.7, 0.6),
        Rgb::splat(0.3),
        20.0,
    ));
    let mirror = b.material(Material {
        diffuse: Texture::Constant(Rgb::splat(0.2)),
        ..Material::mirror(Rgb::splat(0.7))
    });
    let glass = b.material(Material::glass(1.5));
    let matte = b.material(Material::phong(
        Rgb::new(0.2, 0.6, 0.9),
        Rgb::splat(0.5),
        50.0,
    ));
    b.add(plane(Vec3::ZERO, Vec3::Y), floor);
    b.add(sphere(Vec3::new(-1.2, 1.0, 0.5) * s, s), mirror);
    b.add(sphere(Vec3::new(1.0, 0.8, -0.6) * s, 0.8 * s), glass);
    b.add(
        Shape::Cuboid(Cuboid {
            min: Vec3::new(0.3, 0.0, 1.5) * s,
            max: Vec3::new(1.3, 1.0, 2.5) * s,
        }),
        matte,
    );
    b.point_light(
        Vec3::new(-3.0, 6.0, -4.0) * s,
        Rgb::splat(0.7),
        Attenuation::NONE,
    );
    b.point_light(
        Vec3::new(4.0, 3.0, -2.0) * s,
        Rgb::splat(0.4),
        Attenuation::NONE,
    );
    b.build(perspective(
        Vec3::new(0.0, 2.0, -6.0) * s,
        Vec3::new(0.0, 0.7, 0.0) * s,
        45.0,
    ))
}

/// Fraction of pixels whose colour differs by more than `tol` in some channel.
fn fraction_differing(a: &[Rgb], b: &[Rgb], tol: f32) -> f64 {
    let n = a
        .iter()
        .zip(b)
        .filter(|(x, y)| {
            (x.r - y.r)
                .abs()
                .max((x.g - y.g).abs())
                .max((x.b - y.b).abs())
                > tol
        })
        .count();
    n as f64 / a.len() as f64
}

#[test]
fn no_acne_when_the_scene_is_scaled_by_1e_minus_3_or_1e4() {
    let cfg = config(96, 72);
    let unit_img = render_image(&acne_scene(1.0), &cfg);
    for s in [1e-3f32, 1e4] {
        let img = render_image(&acne_scene(s), &cfg);
        // Acne speckles lit surfaces with dark pixels (shadow rays hitting their own surface) and
        // mirrors with the mirror's own colour. Allow only rounding-level differences, on a few
        // silhouette pixels where a ray grazes an edge.
        let frac = fraction_differing(&unit_img.color, &img.color, 2.0 / 255.0);
        assert!(
            frac < 0.005,
            "scale {s}: {:.3}% of pixels differ",
            frac * 100.0
        );
    }
    // And no lit floor pixel is darker than ambient-only would make it without a real occluder:
    // shadow acne would put many floor pixels at exactly the ambient level in open light.
    let open_floor = (0..96).filter(|&x| {
        let c = unit_img.color[71 * 96 + x];
        (c.r - 0.1 * 0.8).abs() < 1e-4
    });
    assert_eq!(
        open_floor.count(),
        0,
        "the bottom row of the floor is in open light"
    );
}

#[test]
fn the_image_does_not_depend_on_threads_or_tile_size() {
    let scene = acne_scene(1.0);
    let base = RenderConfig {
        aovs: AovSet {
            depth: true,
            normal: true,
            albedo: true,
            rays: true,
            samples: true,
            ao: true,
        },
        ..config(77, 53)
    };
    let reference = render(
        &scene,
        &RenderConfig {
            threads: Some(1),
            tile_size: 53 * 77,
            ..base.clone()
        },
        &|_, _| {},
    );
    for (threads, tile_size) in [(1, 1), (2, 7), (2, 16), (1, 32), (2, 1000)] {
        let cfg = RenderConfig {
            threads: Some(threads),
            tile_size,
            ..base.clone()
        };
        let out = render(&scene, &cfg, &|_, _| {});
        let bits = |img: &Image| {
            img.color
                .iter()
                .flat_map(|c| c.to_array())
                .map(f32::to_bits)
                .collect::<Vec<_>>()
        };
        assert_eq!(
            bits(&out.image),
            bits(&reference.image),
            "colour with {threads} threads, tiles of {tile_size}"
        );
        assert_eq!(out.image.rays, reference.image.rays);
        assert_eq!(out.image.normal, reference.image.normal);
        assert_eq!(out.image.albedo, reference.image.albedo);
        let d = |img: &Image| {
            img.depth
                .as_ref()
                .unwrap()
                .iter()
                .map(|x| x.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(d(&out.image), d(&reference.image));
        assert_eq!(out.stats, reference.stats);
    }
}

#[test]
fn tiles_merged_in_any_order_equal_the_whole_render() {
    let scene = acne_scene(1.0);
    let cfg = RenderConfig {
        tile_size: 16,
        ..config(64, 40)
    };
    let whole = render_image(&scene, &cfg);
    let mut parts: Vec<FilmTile> = tiles(&cfg)
        .into_iter()
        .map(|r| render_tile(&scene, &cfg, r))
        .collect();
    parts.reverse();
    let (merged, _) = assemble(&cfg, &parts);
    assert_eq!(merged, whole);
}

#[test]
fn a_tile_and_its_halo_are_the_pixels_whose_samples_reach_it_each_once() {
    // Pixel by pixel: covered once by the tile or its halo exactly when within the filter's
    // reach of the tile (and in the image), else not at all. Tiles at corners, edges and inside,
    // ragged last tiles, and the box filter of radius ½, whose halo is empty.
    for (kind, radius) in [
        (FilterKind::Box, 0.5),
        (FilterKind::Tent, 1.0),
        (FilterKind::Gaussian, 1.5),
        (FilterKind::Mitchell, 2.0),
    ] {
        for tile_size in [1, 2, 5, 16] {
            let cfg = RenderConfig {
                tile_size,
                filter: Filter::new(kind, radius).unwrap(),
                ..config(23, 11)
            };
            let reach = cfg.filter.reach() as i64;
            for rect in tiles(&cfg) {
                let halo = halo(&cfg, rect);
                if reach == 0 {
                    assert!(halo.is_empty());
                }
                for y in 0..cfg.height {
                    for x in 0..cfg.width {
                        let inside = |r: &TileRect| x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1;
                        let n = inside(&rect) as usize + halo.iter().filter(|r| inside(r)).count();
                        let (dx, dy) = (
                            (rect.x0 as i64 - x as i64).max(x as i64 - (rect.x1 as i64 - 1)),
                            (rect.y0 as i64 - y as i64).max(y as i64 - (rect.y1 as i64 - 1)),
                        );
                        let within = dx <= reach && dy <= reach;
                        assert_eq!(
                            n, within as usize,
                            "{kind:?} ts={tile_size} {rect:?} ({x}, {y})"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn non_uniformly_scaled_instance_has_correct_normals() {
    // A unit sphere scaled to an ellipsoid with semi-axes (a, b, c): the true outward normal at a
    // surface point p is proportional to (p.x/a², p.y/b², p.z/c²).
    let (a, bb, c) = (3.0f32, 0.5, 1.5);
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    b.add_instanced(
        sphere(Vec3::ZERO, 1.0),
        m,
        Transform::scale(Vec3::new(a, bb, c)).unwrap(),
    );
    let scene = b.build(orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 1.0));
    for i in 0..200 {
        let dir = unit((i as f32 * 0.618) % 1.0, (i as f32 * 0.414) % 1.0);
        let ray = Ray::new(-dir * 20.0 + Vec3::new(0.3, 0.1, -0.2), dir);
        let Some(hit) = scene.geometry.intersect(&ray) else {
            continue;
        };
        let si = scene.geometry.interaction(&ray, &hit);
        let p = si.p;
        assert!(
            ((p.x / a).powi(2) + (p.y / bb).powi(2) + (p.z / c).powi(2) - 1.0).abs() < 1e-4,
            "on the ellipsoid"
        );
        let n = Vec3::new(p.x / (a * a), p.y / (bb * bb), p.z / (c * c)).normalize();
        assert!(si.ng.dot(n) > 1.0 - 1e-5, "normal {:?} vs {:?}", si.ng, n);
        // t means the same in world and object space: the hit is at origin + t·dir.
        assert!((ray.at(hit.t) - p).length() < 1e-4);
    }
}
