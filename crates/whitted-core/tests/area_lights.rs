//! Area lights: the penumbra of an edge matches the geometric prediction, noise falls as the
//! sample count grows, the light is seen by camera and mirror rays, and renders are the same for
//! any thread count or tiling.

mod common;

use common::*;
use whitted_core::*;

/// Height of the light, and of the plate's lower and upper faces.
const H: f32 = 3.0;
const PLATE_LOW: f32 = 1.0;
const PLATE_HIGH: f32 = 1.01;
/// Width of the light along x.
const W: f32 = 2.0;

/// A white floor at y = 0 lit by a rectangle 2 wide (x ∈ [−1, 1]) at height 3; optionally a thin
/// plate covering x < 0 at height 1, whose edge along z casts the penumbra. The camera is
/// orthographic, between plate and floor, looking down, one row of `width` pixels spanning
/// x ∈ [−1.5, 1.5].
fn penumbra_scene(samples: u32, with_plate: bool) -> Scene {
    let mut b = SceneBuilder::default();
    let white = b.material(Material::matte(Rgb::WHITE));
    b.add(plane(Vec3::ZERO, Vec3::Y), white);
    if with_plate {
        b.add(
            Shape::Cuboid(Cuboid {
                min: Vec3::new(-10.0, PLATE_LOW, -10.0),
                max: Vec3::new(0.0, PLATE_HIGH, 10.0),
            }),
            white,
        );
    }
    b.lights.push(Light::Area(AreaLight {
        shape: AreaShape::Rect {
            corner: Vec3::new(-W / 2.0, H, -0.1),
            edge_u: Vec3::new(W, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 0.2),
        },
        color: Rgb::WHITE,
        attenuation: Attenuation::NONE,
        samples,
        visible: true,
    }));
    b.build(orthographic(
        Vec3::new(0.0, 0.5, 0.0),
        -Vec3::Y,
        Vec3::Z,
        3.0 / 128.0,
    ))
}

fn row(scene: &Scene, seed: u64) -> Vec<f32> {
    let cfg = RenderConfig {
        seed,
        ..config(128, 1)
    };
    render_image(scene, &cfg)
        .color
        .iter()
        .map(|c| c.r)
        .collect()
}

/// World x of pixel column `i`'s centre.
fn pixel_x(scene: &Scene, i: usize) -> f32 {
    let ray = scene
        .camera
        .generate_ray((i as f32 + 0.5) / 128.0, 0.5, 128.0);
    ray.origin.x
}

#[test]
fn the_penumbra_of_an_edge_spans_the_geometric_prediction() {
    let n = 256;
    let lit = row(&penumbra_scene(n, false), 1);
    let shadowed_scene = penumbra_scene(n, true);
    let shadowed = row(&shadowed_scene, 1);
    // Floor points left of this see none of the light past the plate's lower edge; points right
    // of the other see all of it past its upper edge (similar triangles through each edge).
    let umbra_end = -W / 2.0 * PLATE_LOW / (H - PLATE_LOW);
    let lit_start = W / 2.0 * PLATE_HIGH / (H - PLATE_HIGH);
    // Half a pixel plus the light's width that one of n stratified samples can miss.
    let pixel = 3.0 / 128.0;
    let tol = pixel + (lit_start - umbra_end) / n as f32;
    let mut in_penumbra = 0;
    for i in 0..128 {
        let x = pixel_x(&shadowed_scene, i);
        // Same seed, same stream keys: each sample reaches the floor in both renders, so the
        // ratio is the unblocked fraction of the light (cosine-weighted).
        let ratio = shadowed[i] / lit[i];
        if x < umbra_end - tol {
            assert_eq!(ratio, 0.0, "x {x}: expected umbra");
        } else if x > lit_start + tol {
            assert_eq!(ratio, 1.0, "x {x}: expected full light");
        } else if x > umbra_end + tol && x < lit_start - tol {
            assert!(
                ratio > 0.0 && ratio < 1.0,
                "x {x}: expected penumbra, {ratio}"
            );
            in_penumbra += 1;
            if x < 0.0 {
                // Behind the lower edge, light points with x_l > −x·(H − h)/h are seen.
                let seen = (W / 2.0 + x * (H - PLATE_LOW) / PLATE_LOW) / W;
                assert!(
                    (ratio - seen).abs() < 0.03 + 2.0 / n as f32,
                    "x {x}: {ratio} vs {seen}"
                );
            }
        }
    }
    // The prediction is 1.01 wide: about 43 pixels of 3/128.
    assert!(in_penumbra >= 40, "{in_penumbra}");
}

#[test]
fn noise_falls_as_the_number_of_shadow_rays_grows() {
    let reference = row(&penumbra_scene(4096, true), 99);
    let rms = |n: u32| {
        let scene = penumbra_scene(n, true);
        let mut sum = 0.0f64;
        let mut count = 0;
        for seed in 0..4 {
            for (a, b) in row(&scene, seed).iter().zip(&reference) {
                sum += ((a - b) as f64).powi(2);
                count += 1;
            }
        }
        (sum / count as f64).sqrt()
    };
    let errors: Vec<f64> = [1, 4, 16, 64].into_iter().map(rms).collect();
    for w in errors.windows(2) {
        // Independent samples would halve the error per 4× samples; stratified ones do better.
        assert!(w[1] < 0.7 * w[0], "{errors:?}");
    }
    assert!(errors[3] < 0.01, "{errors:?}");
}

#[test]
fn camera_and_mirror_rays_see_the_light_unless_it_is_invisible() {
    let build = |visible: bool| {
        let mut b = SceneBuilder::default();
        let mirror = b.material(Material::mirror(Rgb::WHITE));
        b.add(plane(Vec3::ZERO, Vec3::Y), mirror);
        b.lights.push(Light::Area(AreaLight {
            shape: AreaShape::Disk {
                center: Vec3::new(0.0, 3.0, 0.0),
                normal: -Vec3::Y,
                radius: 1.0,
            },
            color: Rgb::new(4.0, 3.0, 2.0),
            attenuation: Attenuation::NONE,
            samples: 4,
            visible,
        }));
        b
    };
    // Looking down from between light and mirror: the centre pixel sees the light in the mirror,
    // a corner pixel (x, z = ±2) sees past it.
    let down = orthographic(Vec3::new(0.0, 1.0, 0.0), -Vec3::Y, Vec3::Z, 4.0);
    let img = render_image(&build(true).build(down), &config(9, 9));
    assert_eq!(img.color[4 * 9 + 4], Rgb::new(4.0, 3.0, 2.0));
    assert_eq!(img.color[0], Rgb::BLACK);
    let img = render_image(&build(false).build(down), &config(9, 9));
    assert_eq!(img.color[4 * 9 + 4], Rgb::BLACK);
    // Looking up at it directly.
    let up = orthographic(Vec3::new(0.0, 1.0, 0.0), Vec3::Y, Vec3::Z, 4.0);
    let img = render_image(&build(true).build(up), &config(9, 9));
    assert_eq!(img.color[4 * 9 + 4], Rgb::new(4.0, 3.0, 2.0));
}

#[test]
fn soft_shadows_are_the_same_for_any_threads_and_tiles() {
    let mut b = SceneBuilder::default();
    let white = b.material(Material::matte(Rgb::WHITE));
    b.add(plane(Vec3::ZERO, Vec3::Y), white);
    b.add(sphere(Vec3::new(0.0, 1.0, 0.0), 1.0), white);
    b.lights.push(Light::Area(AreaLight {
        shape: AreaShape::Sphere {
            center: Vec3::new(1.0, 4.0, 1.0),
            radius: 0.8,
        },
        color: Rgb::WHITE,
        attenuation: Attenuation::NONE,
        samples: 9,
        visible: true,
    }));
    let scene = b.build(perspective(Vec3::new(0.0, 3.0, -6.0), Vec3::ZERO, 50.0));
    let base = RenderConfig {
        sampler: PixelSampler::new(SamplerKind::Jittered, 4).unwrap(),
        ..config(40, 30)
    };
    let one = render_image(
        &scene,
        &RenderConfig {
            threads: Some(1),
            tile_size: 7,
            ..base.clone()
        },
    );
    let two = render_image(
        &scene,
        &RenderConfig {
            threads: Some(2),
            tile_size: 32,
            ..base.clone()
        },
    );
    assert_eq!(one.color, two.color);
    // And the seed does change the noise.
    let other = render_image(&scene, &RenderConfig { seed: 5, ..base });
    assert_ne!(one.color, other.color);
}
