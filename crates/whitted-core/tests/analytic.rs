//! Scenes whose pixels are known in closed form.
//!
//! Each test builds a scene in code, renders it, and compares pixels with the value the optics
//! give exactly: a mirror returns k times what it sees, a glass slab at normal incidence transmits
//! (1 − R)² (plus the inter-reflection series at depth), absorption follows e^(−σd), and a diffuse
//! plane under a point light follows Lambert's cosine law with the light's attenuation.

mod common;

use common::*;
use whitted_core::material::fresnel::r0;
use whitted_core::*;

/// An orthographic camera at z = 0 looking down +z at a 10×10 view, with a matte "ambient-only"
/// wall behind it (at z = −5, facing +z) of colour `wall` lit only by the ambient light.
fn mirror_box(wall: Rgb, ambient: Rgb) -> (SceneBuilder, Camera) {
    let mut b = SceneBuilder {
        ambient,
        ..Default::default()
    };
    let wall_m = b.material(Material::matte(wall));
    b.add(plane(Vec3::new(0.0, 0.0, -5.0), Vec3::Z), wall_m);
    (b, orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 10.0))
}

#[test]
fn mirror_returns_k_times_what_it_faces() {
    let wall = Rgb::new(0.9, 0.5, 0.2);
    let ambient = Rgb::new(0.8, 0.7, 0.6);
    let k = Rgb::new(0.7, 0.4, 0.9);
    let (mut b, cam) = mirror_box(wall, ambient);
    let mirror = b.material(Material::mirror(k));
    b.add(plane(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z), mirror);
    let scene = b.build(cam);
    let img = render_image(&scene, &config(16, 16));
    let want = k * ambient * wall;
    for &px in &img.color {
        assert_rgb_close(px, want, 1e-6, "mirror pixel");
    }
}

/// A slab of glass between z = 1 and z = 2 in front of the orthographic camera, with an
/// ambient-only wall behind it at z = 10 facing the camera, and a black world elsewhere.
fn slab_scene(glass: Material, wall: Rgb) -> Scene {
    let mut b = SceneBuilder {
        ambient: Rgb::WHITE,
        ..Default::default()
    };
    let wall_m = b.material(Material::matte(wall));
    let glass_m = b.material(glass);
    b.add(plane(Vec3::new(0.0, 0.0, 10.0), -Vec3::Z), wall_m);
    b.add(
        Shape::Cuboid(Cuboid {
            min: Vec3::new(-100.0, -100.0, 1.0),
            max: Vec3::new(100.0, 100.0, 2.0),
        }),
        glass_m,
    );
    b.build(orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 2.0))
}

#[test]
fn glass_slab_at_normal_incidence_transmits_one_minus_r_squared() {
    let wall = Rgb::new(0.6, 0.8, 1.0);
    let glass = Material {
        reflective: Rgb::BLACK,
        fresnel: Some(Fresnel::Exact),
        ..Material::glass(1.5)
    };
    let scene = slab_scene(glass, wall);
    let img = render_image(
        &scene,
        &RenderConfig {
            min_weight: 0.0,
            ..config(8, 8)
        },
    );
    let r = r0(1.0, 1.5);
    assert!((r - 0.04).abs() < 1e-7);
    for &px in &img.color {
        assert_rgb_close(
            px,
            wall * ((1.0 - r) * (1.0 - r)),
            1e-5,
            "slab transmission",
        );
    }
}

#[test]
fn inter_reflections_in_the_slab_add_the_geometric_series_up_to_max_depth() {
    // The wall is reached after 2 + 2k bounces having been reflected 2k times inside:
    // L = (1 − R)² Σ_k R^(2k) over the k with 2 + 2k ≤ max_depth.
    let wall = Rgb::splat(1.0);
    let glass = Material {
        fresnel: Some(Fresnel::Exact),
        ..Material::glass(1.5)
    };
    let scene = slab_scene(glass, wall);
    let r = r0(1.0, 1.5) as f64;
    for max_depth in [1u32, 2, 3, 4, 5, 6, 8] {
        let cfg = RenderConfig {
            max_depth,
            min_weight: 0.0,
            ..config(4, 4)
        };
        let img = render_image(&scene, &cfg);
        let terms = (0..).take_while(|k| 2 + 2 * k <= max_depth).count();
        let want: f64 = (0..terms)
            .map(|k| (1.0 - r).powi(2) * r.powi(2 * k as i32))
            .sum();
        let got = img.color[0].g as f64;
        assert!(
            (got - want).abs() < 1e-6,
            "depth {max_depth}: got {got}, want {want}"
        );
    }
}

#[test]
fn absorption_follows_beer_lambert() {
    let wall = Rgb::splat(1.0);
    let sigma = Rgb::new(0.1, 0.7, 2.0);
    let glass = Material {
        reflective: Rgb::BLACK,
        absorption: sigma,
        fresnel: Some(Fresnel::None),
        ..Material::glass(1.5)
    };
    let scene = slab_scene(glass, wall);
    let img = render_image(&scene, &config(4, 4));
    // The slab is 1 unit thick and crossed at normal incidence.
    let want = Rgb::new((-0.1f32).exp(), (-0.7f32).exp(), (-2.0f32).exp());
    for &px in &img.color {
        assert_rgb_close(px, want, 1e-5, "absorbed transmission");
    }
}

#[test]
fn diffuse_plane_under_a_point_light_matches_lambert_and_attenuation_per_pixel() {
    let kd = Rgb::new(0.8, 0.6, 0.3);
    let intensity = Rgb::new(5.0, 4.0, 3.0);
    let light_pos = Vec3::new(0.7, 2.0, -0.4);
    let att = Attenuation {
        constant: 0.5,
        linear: 0.3,
        quadratic: 0.2,
    };
    let mut b = SceneBuilder::default();
    let m = b.material(Material::matte(kd));
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.point_light(light_pos, intensity, att);
    let cam = perspective(Vec3::new(0.0, 3.0, -4.0), Vec3::ZERO, 50.0);
    let scene = b.build(cam);
    let cfg = config(40, 30);
    let img = render_image(&scene, &cfg);
    let aspect = 40.0 / 30.0;
    let mut checked = 0;
    for y in 0..30 {
        for x in 0..40 {
            let ray = cam.generate_ray((x as f32 + 0.5) / 40.0, (y as f32 + 0.5) / 30.0, aspect);
            let got = img.color[y * 40 + x];
            if ray.dir.y >= 0.0 {
                assert_eq!(got, Rgb::BLACK, "sky pixel");
                continue;
            }
            let p = ray.at(-ray.origin.y / ray.dir.y);
            let to = light_pos - p;
            let d = to.length();
            let cos = to.y / d;
            let want =
                intensity * kd * (cos / (att.constant + att.linear * d + att.quadratic * d * d));
            assert_rgb_close(got, want, 2e-4, &format!("pixel ({x}, {y})"));
            checked += 1;
        }
    }
    assert!(checked > 600);
}

#[test]
fn a_sphere_between_light_and_plane_casts_an_exact_hard_shadow() {
    // Light straight above a sphere above a plane: the shadow is the disk under the sphere whose
    // radius follows from similar triangles. Points clearly inside are black, clearly outside lit.
    let mut b = SceneBuilder::default();
    let m = b.material(Material::matte(Rgb::WHITE));
    b.add(plane(Vec3::ZERO, Vec3::Y), m);
    b.add(sphere(Vec3::new(0.0, 2.0, 0.0), 0.5), m);
    b.point_light(Vec3::new(0.0, 4.0, 0.0), Rgb::WHITE, Attenuation::NONE);
    let cam = orthographic(Vec3::new(0.0, 10.0, 0.0), -Vec3::Y, Vec3::Z, 4.0);
    let scene = b.build(cam);
    let n = 64;
    let img = render_image(&scene, &config(n, n));
    // Tangent cone from (0,4,0) to a sphere of radius 0.5 at distance 2: sin α = 0.25;
    // on the plane y = 0 (distance 4 below the light) the shadow radius is 4·tan α.
    let shadow_r = 4.0 * (0.25f32).asin().tan();
    for y in 0..n {
        for x in 0..n {
            let ray = cam.generate_ray(
                (x as f32 + 0.5) / n as f32,
                (y as f32 + 0.5) / n as f32,
                1.0,
            );
            let p = ray.at(ray.origin.y);
            let r = (p.x * p.x + p.z * p.z).sqrt();
            let px = img.color[(y * n + x) as usize];
            if r < 0.5 + 0.05 {
                continue; // The sphere itself is seen from above here.
            }
            if r < shadow_r - 0.05 {
                assert_eq!(px, Rgb::BLACK, "inside the umbra at r = {r}");
            } else if r > shadow_r + 0.05 {
                assert!(px.r > 0.05, "lit at r = {r}: {px:?}");
            }
        }
    }
}

#[test]
fn depth_zero_is_local_shading_only_and_each_level_adds_a_bounce() {
    // Two parallel mirrors facing each other with a grey ambient: each bounce adds k^n·ambient·kd.
    let k = 0.5f32;
    let kd = 0.4f32;
    let mut b = SceneBuilder {
        ambient: Rgb::WHITE,
        ..Default::default()
    };
    let mirror = b.material(Material {
        diffuse: Texture::Constant(Rgb::splat(kd)),
        ..Material::mirror(Rgb::splat(k))
    });
    b.add(plane(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z), mirror);
    b.add(plane(Vec3::new(0.0, 0.0, -1.0), Vec3::Z), mirror);
    let scene = b.build(orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 1.0));
    for depth in 0..6u32 {
        let img = render_image(
            &scene,
            &RenderConfig {
                max_depth: depth,
                min_weight: 0.0,
                ..config(2, 2)
            },
        );
        let want: f32 = (0..=depth).map(|n| k.powi(n as i32) * kd).sum();
        assert!(
            (img.color[0].r - want).abs() < 1e-6,
            "depth {depth}: {} vs {want}",
            img.color[0].r
        );
    }
}

#[test]
fn pruning_stops_branches_below_the_minimum_weight() {
    let mut b = SceneBuilder {
        ambient: Rgb::WHITE,
        ..Default::default()
    };
    let mirror = b.material(Material {
        diffuse: Texture::Constant(Rgb::splat(1.0)),
        ..Material::mirror(Rgb::splat(0.5))
    });
    b.add(plane(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z), mirror);
    b.add(plane(Vec3::new(0.0, 0.0, -1.0), Vec3::Z), mirror);
    let scene = b.build(orthographic(Vec3::ZERO, Vec3::Z, Vec3::Y, 1.0));
    // Weights 0.5, 0.25, 0.125, 0.0625: with min_weight 0.1 three bounces are traced.
    let out = render(
        &scene,
        &RenderConfig {
            max_depth: 50,
            min_weight: 0.1,
            ..config(1, 1)
        },
        &|_, _| {},
    );
    assert_eq!(out.stats.reflection, 3);
    assert!((out.image.color[0].r - (1.0 + 0.5 + 0.25 + 0.125)).abs() < 1e-6);
}

/// One ray from inside a long glass bar (diffuse `kd`, exact Fresnel) meeting its top face at
/// `incidence` degrees, traced to depth 1.
fn ray_inside_glass_bar(kd: f32, incidence: f32) -> RenderOutput {
    let mut b = SceneBuilder {
        ambient: Rgb::WHITE,
        background: Rgb::splat(0.25),
        ..Default::default()
    };
    let glass = b.material(Material {
        fresnel: Some(Fresnel::Exact),
        diffuse: Texture::Constant(Rgb::splat(kd)),
        ..Material::glass(1.5)
    });
    let bar = Cuboid {
        min: Vec3::new(-10.0, -10.0, -100.0),
        max: Vec3::new(10.0, 10.0, 100.0),
    };
    b.add(Shape::Cuboid(bar), glass);
    let dir = Vec3::new(
        0.0,
        incidence.to_radians().cos(),
        incidence.to_radians().sin(),
    );
    let scene = b.build(orthographic(Vec3::ZERO, dir, Vec3::X, 1e-3));
    render(
        &scene,
        &RenderConfig {
            max_depth: 1,
            ..config(1, 1)
        },
        &|_, _| {},
    )
}

#[test]
fn total_internal_reflection_sends_everything_to_the_reflected_ray() {
    // 60° is beyond the critical angle asin(1/1.5) = 41.8°: no refracted ray is traced, and with
    // exact Fresnel the reflected ray carries the full reflective colour (F = 1).
    let kd = 0.1;
    let out = ray_inside_glass_bar(kd, 60.0);
    assert_eq!(
        out.stats.refraction, 0,
        "no transmitted ray past the critical angle"
    );
    assert_eq!(out.stats.reflection, 1);
    // Local shading at the top face plus the full-weight reflection's local shading at the bottom.
    assert!(
        (out.image.color[0].r - (kd + 1.0 * kd)).abs() < 1e-6,
        "{:?}",
        out.image.color[0]
    );

    // Just below the critical angle the ray refracts out.
    let out = ray_inside_glass_bar(0.0, 40.0);
    assert_eq!(out.stats.refraction, 1);
}
