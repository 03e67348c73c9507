//! Ambient occlusion against its analytic values (1 on an open plane, 0 in a closed box, ½ at the
//! foot of an infinite wall), its determinism, its use as the ambient term, and the environment
//! map seen by a mirror sphere at the mirrored directions.

mod common;

use common::*;
use whitted_core::*;

fn ao_config(width: u32, height: u32, samples: u32, max_distance: f32) -> RenderConfig {
    RenderConfig {
        integrator: IntegratorKind::AmbientOcclusion,
        ao: Some(AoConfig {
            samples,
            max_distance,
        }),
        ..config(width, height)
    }
}

fn down_at(center: Vec3, size: f32) -> Camera {
    orthographic(center + Vec3::new(0.0, 2.0, 0.0), -Vec3::Y, Vec3::Z, size)
}

/// A plane seen from above.
fn open_plane() -> Scene {
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.build(down_at(Vec3::ZERO, 4.0))
}

/// The inside of a box, seen from its centre.
fn closed_box() -> Scene {
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    b.add(
        Shape::Cuboid(Cuboid {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        }),
        m,
    );
    b.build(perspective(Vec3::ZERO, Vec3::new(0.3, -1.0, 0.2), 90.0))
}

#[test]
fn ao_is_one_on_an_open_plane() {
    let img = render_image(&open_plane(), &ao_config(8, 8, 64, f32::INFINITY));
    assert!(
        img.color.iter().all(|c| *c == Rgb::WHITE),
        "{:?}",
        img.color
    );
}

#[test]
fn ao_is_zero_inside_a_closed_box() {
    let img = render_image(&closed_box(), &ao_config(8, 8, 64, f32::INFINITY));
    assert!(
        img.color.iter().all(|c| *c == Rgb::BLACK),
        "{:?}",
        img.color
    );
}

/// A floor with an infinite wall x = 0 rising from it, seen from above over x ∈ [0.01, 0.03].
fn wall_scene() -> Scene {
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.add(plane(Vec3::ZERO, Vec3::X), m);
    b.build(down_at(Vec3::new(0.02, 0.0, 0.0), 0.02))
}

#[test]
fn ao_is_one_half_at_the_foot_of_an_infinite_wall() {
    let scene = wall_scene();
    let img = render_image(&scene, &ao_config(4, 4, 1024, f32::INFINITY));
    let mean = img.color.iter().map(|c| c.r).sum::<f32>() / img.color.len() as f32;
    assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
    for c in &img.color {
        assert!((c.r - 0.5).abs() < 0.03, "{c:?}");
    }
    // Past max_distance the wall no longer occludes points 1 away from it, apart from the
    // directions that reach it within 0.5 (none from x = 1 with d < 0.5).
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.add(plane(Vec3::ZERO, Vec3::X), m);
    let far = b.build(down_at(Vec3::new(1.0, 0.0, 0.0), 0.02));
    let img = render_image(&far, &ao_config(2, 2, 256, 0.5));
    assert!(
        img.color.iter().all(|c| *c == Rgb::WHITE),
        "{:?}",
        img.color
    );
}

#[test]
fn ao_is_the_same_for_any_threads_and_tiles_and_changes_with_the_seed() {
    // A ball on a floor: the floor's AO varies, and so does its noise.
    let mut b = SceneBuilder::default();
    let m = b.material(Material::default());
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.add(sphere(Vec3::new(0.0, 1.0, 0.0), 1.0), m);
    let scene = b.build(perspective(Vec3::new(0.0, 2.0, -4.0), Vec3::ZERO, 60.0));
    let cfg = ao_config(16, 16, 8, f32::INFINITY);
    let a = render_image(
        &scene,
        &RenderConfig {
            threads: Some(1),
            tile_size: 5,
            ..cfg.clone()
        },
    );
    let b = render_image(
        &scene,
        &RenderConfig {
            threads: Some(2),
            tile_size: 64,
            ..cfg.clone()
        },
    );
    assert_eq!(a.color, b.color);
    let c = render_image(&scene, &RenderConfig { seed: 3, ..cfg });
    assert_ne!(a.color, c.color);
}

#[test]
fn ao_as_the_ambient_term_scales_ambient_light_by_the_open_fraction() {
    let mut b = SceneBuilder::default();
    let m = b.material(Material::matte(Rgb::WHITE));
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.add(plane(Vec3::ZERO, Vec3::X), m);
    b.ambient = Rgb::splat(1.0);
    let scene = b.build(down_at(Vec3::new(0.02, 0.0, 0.0), 0.02));
    let ao = render_image(&scene, &ao_config(4, 4, 64, f32::INFINITY));
    let whitted = RenderConfig {
        integrator: IntegratorKind::Whitted,
        ..ao_config(4, 4, 64, f32::INFINITY)
    };
    let shaded = render_image(&scene, &whitted);
    // Same stream, same directions: ambient · kd · AO is exactly the AO image.
    assert_eq!(shaded.color, ao.color);
    let flat = render_image(
        &scene,
        &RenderConfig {
            ao: None,
            ..whitted
        },
    );
    assert!(flat.color.iter().all(|c| *c == Rgb::WHITE));
}

/// An 8×4 environment whose texels are all different.
fn env_images() -> Vec<MipMap> {
    let texels = (0..32)
        .map(|i| Rgb::new((i % 8) as f32, (i / 8) as f32, 1.0 + i as f32))
        .collect();
    vec![MipMap::new(8, 4, texels).unwrap()]
}

#[test]
fn a_mirror_sphere_shows_the_environment_at_the_mirrored_directions() {
    let mut geometry = Geometry::default();
    geometry.root.prims.push(Primitive {
        shape: sphere(Vec3::ZERO, 1.0),
        material: MaterialId(0),
    });
    // An orthographic camera looking along +z at the unit sphere, 2.5 units across.
    let camera = orthographic(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, Vec3::Y, 2.5);
    let mut scene = Scene::with_images(
        geometry,
        vec![Material::mirror(Rgb::WHITE)],
        env_images(),
        vec![],
        Rgb::BLACK,
        Rgb::BLACK,
        camera,
    )
    .unwrap();
    let env = Environment {
        image: ImageId(0),
        rotation: 0.7,
        intensity: Rgb::WHITE,
    };
    scene.set_environment(env).unwrap();
    let n = 25u32;
    let img = render_image(&scene, &config(n, n));
    let mut mirrored = 0;
    for (px, py) in [
        (12, 12),
        (8, 12),
        (12, 5),
        (18, 17),
        (3, 12),
        (20, 8),
        (0, 0),
    ] {
        // The camera ray of this pixel centre: along +z from (x, y) on the image plane.
        let ray = scene.camera.generate_ray(
            (px as f32 + 0.5) / n as f32,
            (py as f32 + 0.5) / n as f32,
            1.0,
        );
        let (x, y) = (ray.origin.x, ray.origin.y);
        let r2 = x * x + y * y;
        let expected = if r2 < 1.0 {
            // Hit at (x, y, −√(1 − r²)) with normal equal to the point; d = +z.
            let nrm = Vec3::new(x, y, -(1.0 - r2).sqrt());
            let d = Vec3::Z;
            let r = d - 2.0 * d.dot(nrm) * nrm;
            mirrored += 1;
            env.radiance(&scene.images, r)
        } else {
            env.radiance(&scene.images, Vec3::Z)
        };
        let got = img.color[(py * n + px) as usize];
        let err = (got.r - expected.r)
            .abs()
            .max((got.g - expected.g).abs())
            .max((got.b - expected.b).abs());
        assert!(
            err < 2e-3 * (1.0 + expected.b),
            "pixel ({px}, {py}): {got:?} vs {expected:?}"
        );
    }
    assert!(mirrored >= 5);
    // The centre reflects straight back: the environment behind the camera, not in front.
    let centre = img.color[(12 * n + 12) as usize];
    assert_ne!(centre, env.radiance(&scene.images, Vec3::Z));
}

#[test]
fn ao_with_an_environment_lights_by_the_open_directions() {
    // A uniform environment of radiance 2 over an open plane: E = 2 · kd everywhere.
    let mut geometry = Geometry::default();
    geometry.root.prims.push(Primitive {
        shape: plane(Vec3::ZERO, Vec3::Y),
        material: MaterialId(0),
    });
    let mut scene = Scene::with_images(
        geometry,
        vec![Material::matte(Rgb::splat(0.5))],
        vec![MipMap::new(2, 2, vec![Rgb::splat(2.0); 4]).unwrap()],
        vec![],
        Rgb::BLACK,
        Rgb::BLACK,
        down_at(Vec3::ZERO, 2.0),
    )
    .unwrap();
    scene
        .set_environment(Environment {
            image: ImageId(0),
            rotation: 0.0,
            intensity: Rgb::WHITE,
        })
        .unwrap();
    let cfg = RenderConfig {
        ao: Some(AoConfig::default()),
        ..config(4, 4)
    };
    let img = render_image(&scene, &cfg);
    for c in &img.color {
        assert!((c.r - 1.0).abs() < 1e-5, "{c:?}");
    }
}

/// The Whitted integrator with the `ao` output variable on, `samples` AO rays per first hit (the
/// ambient term stays flat: no ambient light in these scenes) and `spp` jittered camera samples.
fn ao_aov_config(width: u32, height: u32, samples: u32, spp: u32) -> RenderConfig {
    RenderConfig {
        integrator: IntegratorKind::Whitted,
        sampler: PixelSampler {
            kind: SamplerKind::Jittered,
            n_samples: spp,
        },
        aovs: AovSet {
            ao: true,
            ..Default::default()
        },
        ..ao_config(width, height, samples, f32::INFINITY)
    }
}

#[test]
fn the_ao_output_variable_is_one_on_an_open_plane_and_zero_in_a_closed_box() {
    let open = open_plane();
    for adaptive in [None, Some(Adaptive::default())] {
        let cfg = RenderConfig {
            adaptive,
            ..ao_aov_config(8, 8, 64, 4)
        };
        let img = render_image(&open, &cfg);
        let ao = img.ao.expect("the ao output variable was asked for");
        assert!(ao.iter().all(|&v| v == 1.0), "{adaptive:?}: {ao:?}");
    }

    let ao = render_image(&closed_box(), &ao_aov_config(8, 8, 64, 4))
        .ao
        .unwrap();
    assert!(ao.iter().all(|&v| v == 0.0), "{ao:?}");
}

#[test]
fn the_ao_output_variable_is_one_half_at_the_foot_of_an_infinite_wall() {
    // The wall x = 0 hides exactly the directions with x < 0 from any point of the floor, so
    // AO is ½ at every pixel. Each pixel averages n = spp · rays Bernoulli trials of p = ½ (the
    // stratification only lowers the variance, here to about nothing: N-rooks strata split
    // evenly between the two sides), σ = ½/√n.
    let (rays, spp) = (256, 4);
    let img = render_image(&wall_scene(), &ao_aov_config(4, 4, rays, spp));
    let sigma = 0.5 / ((rays * spp) as f32).sqrt();
    let ao = img.ao.unwrap();
    for &v in &ao {
        assert!((v - 0.5).abs() < 4.0 * sigma, "{v} (σ = {sigma})");
    }
}

#[test]
fn the_ao_output_variable_is_the_same_for_any_tiling_and_leaves_the_colour_alone() {
    // A ball on a floor under an area light with AO as the ambient term: the colour draws two
    // random streams per first hit, which the output variable must not shift.
    let mut b = SceneBuilder::default();
    let m = b.material(Material::matte(Rgb::splat(0.8)));
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.add(sphere(Vec3::new(0.0, 1.0, 0.0), 1.0), m);
    b.ambient = Rgb::splat(0.3);
    b.lights.push(Light::Area(AreaLight {
        shape: AreaShape::Rect {
            corner: Vec3::new(-1.0, 4.0, -1.0),
            edge_u: Vec3::new(2.0, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 2.0),
        },
        color: Rgb::splat(10.0),
        attenuation: Attenuation::INVERSE_SQUARE,
        samples: 4,
        visible: true,
    }));
    let scene = b.build(perspective(Vec3::new(0.0, 2.0, -4.0), Vec3::ZERO, 60.0));
    for adaptive in [None, Some(Adaptive::default())] {
        let off = RenderConfig {
            adaptive,
            aovs: AovSet::default(),
            ..ao_aov_config(24, 16, 8, 2)
        };
        let on = RenderConfig {
            aovs: AovSet {
                ao: true,
                ..Default::default()
            },
            ..off.clone()
        };
        let plain = render_image(&scene, &off);
        let a = render_image(
            &scene,
            &RenderConfig {
                threads: Some(1),
                tile_size: 5,
                ..on.clone()
            },
        );
        let b = render_image(
            &scene,
            &RenderConfig {
                threads: Some(2),
                tile_size: 64,
                ..on.clone()
            },
        );
        let bits = |c: &[Rgb]| -> Vec<[u32; 3]> {
            c.iter().map(|c| c.to_array().map(f32::to_bits)).collect()
        };
        assert_eq!(bits(&a.color), bits(&plain.color), "{adaptive:?}");
        let (ao_a, ao_b) = (a.ao.unwrap(), b.ao.unwrap());
        let to_bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(to_bits(&ao_a), to_bits(&ao_b), "{adaptive:?}");
        // The floor beside the ball is partly hidden, the sky fully open.
        assert!(ao_a.iter().any(|&v| v > 0.0 && v < 0.9), "{adaptive:?}");
        assert_eq!(ao_a[0], 1.0);
    }
}
