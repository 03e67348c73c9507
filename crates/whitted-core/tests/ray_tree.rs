//! The recorded ray tree of known pixels is what the geometry dictates, and its contributions add
//! up to the rendered pixel.

mod common;

use common::*;
use whitted_core::*;

/// The tree of the centre pixel of an odd-sized image, whose camera ray runs exactly along the
/// view direction; and that pixel as `render` computes it.
fn centre_tree(scene: &Scene, cfg: &RenderConfig) -> (RayTree, Rgb) {
    assert!(cfg.width % 2 == 1 && cfg.height % 2 == 1);
    let (x, y) = (cfg.width / 2, cfg.height / 2);
    let mut trees = record_pixel(scene, cfg, x, y);
    assert_eq!(trees.len(), 1, "the centre sampler takes one sample");
    let PixelSample {
        position,
        weight,
        level,
        tree,
        ..
    } = trees.remove(0);
    assert_eq!(position, (x as f32 + 0.5, y as f32 + 0.5));
    assert_eq!((weight, level), (1.0, None));
    let image = render_image(scene, cfg);
    (tree, image.color[(y * cfg.width + x) as usize])
}

fn assert_sums_to(tree: &RayTree, pixel: Rgb, what: &str) {
    assert_rgb_close(
        tree.radiance,
        pixel,
        1e-5,
        &format!("{what}: recorded radiance"),
    );
    assert_rgb_close(
        tree.contribution_sum(),
        pixel,
        1e-4,
        &format!("{what}: sum of contributions"),
    );
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-4
}

#[test]
fn mirror_facing_mirror_reaches_max_depth_with_alternating_normals() {
    let mut b = SceneBuilder::default();
    let mut m = Material::mirror(Rgb::splat(0.9));
    m.diffuse = Texture::Constant(Rgb::splat(0.1));
    let mirror = b.material(m);
    b.add(plane(Vec3::new(0.0, 0.0, 1.0), -Vec3::Z), mirror);
    b.add(plane(Vec3::new(0.0, 0.0, -1.0), Vec3::Z), mirror);
    b.point_light(Vec3::new(0.3, 0.4, 0.0), Rgb::WHITE, Attenuation::NONE);
    b.ambient = Rgb::splat(0.05);
    let scene = b.build(perspective(Vec3::ZERO, Vec3::Z, 40.0));
    let cfg = RenderConfig {
        max_depth: 6,
        ..config(9, 9)
    };
    let (tree, pixel) = centre_tree(&scene, &cfg);

    assert_eq!(tree.nodes.len(), 7, "camera ray + 6 reflections");
    let mut id = 0;
    for depth in 0..=6u32 {
        let n = &tree.nodes[id];
        assert_eq!(n.depth, depth);
        assert_eq!(
            n.kind,
            if depth == 0 {
                RayKind::Camera
            } else {
                RayKind::Reflection
            }
        );
        let hit = n.hit.expect("every ray between the mirrors hits one");
        assert!(hit.front_face);
        // The first mirror faces −z, the second +z, and so on.
        let want = if depth % 2 == 0 { -Vec3::Z } else { Vec3::Z };
        assert!(close(hit.ng, want), "depth {depth}: normal {:?}", hit.ng);
        assert!((n.t.unwrap() - if depth == 0 { 1.0 } else { 2.0 }).abs() < 1e-4);
        assert_eq!(n.shadows.len(), 1);
        assert!(
            n.shadows[0].blocker.is_none(),
            "the light is between the mirrors"
        );
        if depth < 6 {
            assert_eq!(n.children.len(), 1);
            assert_eq!(n.stop, None);
            id = n.children[0];
        } else {
            assert!(n.children.is_empty());
            assert_eq!(n.stop, Some(StopReason::MaxDepth));
        }
    }
    // Fresnel none on a mirror: each bounce weighs 0.9, so the throughput falls geometrically.
    let last = &tree.nodes[id];
    assert!((last.throughput.r - 0.9f32.powi(6)).abs() < 1e-5);
    assert_sums_to(&tree, pixel, "mirrors");
}

fn glass_sphere_scene(absorption: Rgb) -> Scene {
    let mut b = SceneBuilder::default();
    let mut glass = Material::glass(1.5);
    glass.absorption = absorption;
    let g = b.material(glass);
    b.add(sphere(Vec3::new(0.0, 0.0, 5.0), 1.0), g);
    b.point_light(Vec3::new(2.0, 3.0, 0.0), Rgb::WHITE, Attenuation::NONE);
    b.background = Rgb::new(0.2, 0.4, 0.8);
    b.build(perspective(Vec3::ZERO, Vec3::Z, 30.0))
}

#[test]
fn a_ray_through_a_glass_sphere_is_t_then_t_with_the_indices_swapped() {
    let scene = glass_sphere_scene(Rgb::BLACK);
    let cfg = RenderConfig {
        max_depth: 4,
        ..config(11, 11)
    };
    let (tree, pixel) = centre_tree(&scene, &cfg);

    let root = &tree.nodes[0];
    let hit = root.hit.unwrap();
    assert!(hit.front_face && close(hit.point, Vec3::new(0.0, 0.0, 4.0)));
    let i = root.interface.unwrap();
    assert_eq!((i.eta_i, i.eta_t, i.tir), (1.0, 1.5, false));
    // Schlick at normal incidence: R0 = ((1 − 1.5)/(1 + 1.5))² = 0.04.
    assert!((i.fresnel.unwrap() - 0.04).abs() < 1e-6);
    let kinds =
        |n: &RayNode| -> Vec<RayKind> { n.children.iter().map(|&c| tree.nodes[c].kind).collect() };
    assert_eq!(kinds(root), vec![RayKind::Refraction, RayKind::Reflection]);

    let t1 = &tree.nodes[root.children[0]];
    assert_eq!(t1.medium_ior, 1.5);
    let h1 = t1.hit.unwrap();
    assert!(!h1.front_face && close(h1.point, Vec3::new(0.0, 0.0, 6.0)));
    assert!((t1.t.unwrap() - 2.0).abs() < 1e-4);
    let i1 = t1.interface.unwrap();
    assert_eq!(
        (i1.eta_i, i1.eta_t, i1.tir),
        (1.5, 1.0, false),
        "swapped at the exit"
    );
    assert_eq!(kinds(t1)[0], RayKind::Refraction);

    let t2 = &tree.nodes[t1.children[0]];
    assert_eq!(t2.medium_ior, 1.0);
    assert!(t2.hit.is_none());
    assert_eq!(t2.stop, Some(StopReason::Miss));
    assert!(
        close(t2.dir, Vec3::Z),
        "straight through at normal incidence"
    );
    assert_eq!(t2.local, scene.background);
    assert_sums_to(&tree, pixel, "clear glass");
}

#[test]
fn contributions_include_beer_lambert_attenuation() {
    let scene = glass_sphere_scene(Rgb::new(0.5, 0.2, 0.05));
    let cfg = RenderConfig {
        max_depth: 5,
        ..config(11, 11)
    };
    let (tree, pixel) = centre_tree(&scene, &cfg);
    let t1 = &tree.nodes[tree.nodes[0].children[0]];
    let want = Rgb::new(0.5, 0.2, 0.05).beer_lambert(2.0);
    assert_rgb_close(t1.attenuation, want, 1e-5, "two units of glass");
    assert!(t1.attenuation.r < 0.5, "absorption is visible");
    assert_sums_to(&tree, pixel, "absorbing glass");
    // Without the attenuation, the contributions would overshoot the pixel.
    let unattenuated: Rgb = tree.nodes.iter().fold(Rgb::BLACK, |acc, n| {
        let mut w = Rgb::WHITE;
        let mut k = Some(tree.nodes.iter().position(|m| std::ptr::eq(m, n)).unwrap());
        while let Some(i) = k {
            w *= tree.nodes[i].weight;
            k = tree.nodes[i].parent;
        }
        acc + w * n.local
    });
    assert!(
        unattenuated.r > pixel.r * 1.05,
        "{unattenuated:?} vs {pixel:?}"
    );
}

#[test]
fn past_the_critical_angle_total_internal_reflection_and_no_t_child() {
    let mut b = SceneBuilder::default();
    let g = b.material(Material::glass(1.5));
    b.add(sphere(Vec3::ZERO, 1.0), g);
    b.background = Rgb::splat(0.5);
    // Inside the sphere, 0.9 off its centre, looking along +x: the ray meets the surface at
    // sin θ = 0.9 > 1/1.5.
    let from = Vec3::new(0.0, 0.9, 0.0);
    let scene = b.build(perspective(from, from + Vec3::X, 30.0));
    for fresnel in [Fresnel::Schlick, Fresnel::Exact, Fresnel::None] {
        let cfg = RenderConfig {
            max_depth: 3,
            force_fresnel: Some(fresnel),
            ..config(11, 11)
        };
        let (tree, pixel) = centre_tree(&scene, &cfg);
        let root = &tree.nodes[0];
        let hit = root.hit.unwrap();
        assert!(!hit.front_face, "leaving the glass");
        let i = root.interface.unwrap();
        assert_eq!((i.eta_i, i.eta_t), (1.5, 1.0));
        assert!(i.tir, "{fresnel:?}: sin θ = 0.9 is past the critical angle");
        assert_eq!(root.w_transmit, None);
        let kinds: Vec<_> = root.children.iter().map(|&c| tree.nodes[c].kind).collect();
        assert_eq!(kinds, vec![RayKind::Reflection], "{fresnel:?}: no T child");
        if fresnel != Fresnel::None {
            assert_eq!(i.fresnel, Some(1.0));
        }
        assert_eq!(root.w_reflect, Some(Rgb::WHITE), "all of it is reflected");
        assert!(tree.nodes.iter().all(|n| n.kind != RayKind::Refraction));
        assert_sums_to(&tree, pixel, "TIR");
    }
}

#[test]
fn shadow_rays_name_their_blocker_and_pruned_branches_are_kept() {
    let mut b = SceneBuilder::default();
    let floor = b.material(Material::matte(Rgb::splat(0.5)));
    let mut m = Material::mirror(Rgb::splat(0.01));
    m.diffuse = Texture::Constant(Rgb::splat(0.5));
    let ball = b.material(m);
    b.add(plane(Vec3::ZERO, Vec3::Y), floor);
    b.add(sphere(Vec3::new(0.0, 1.0, 0.0), 0.5), ball);
    b.point_light(Vec3::new(0.0, 5.0, 0.0), Rgb::WHITE, Attenuation::NONE);
    // The camera beside the ball looks at the floor right under it, in the ball's shadow.
    let scene = b.build(perspective(Vec3::new(2.0, 0.5, 0.0), Vec3::ZERO, 20.0));
    let cfg = RenderConfig {
        min_weight: 0.05,
        ..config(11, 11)
    };
    let (tree, pixel) = centre_tree(&scene, &cfg);
    let root = &tree.nodes[0];
    assert_eq!(root.hit.unwrap().material, floor.0);
    let s = root.shadows[0];
    assert!(s.traced && s.visibility.is_black());
    let (t, _, material) = s.blocker.expect("the ball is in the way");
    assert_eq!(material, ball.0);
    assert!(
        (t - 0.5).abs() < 1e-3,
        "the ball's underside is 0.5 above the floor: {t}"
    );
    assert_eq!(s.contribution, Rgb::BLACK);
    assert_sums_to(&tree, pixel, "shadowed floor");

    // The ball itself: its 1 % mirror is under the 5 % threshold.
    let scene2 = {
        let mut b = SceneBuilder::default();
        let mut m = Material::mirror(Rgb::splat(0.01));
        m.diffuse = Texture::Constant(Rgb::splat(0.5));
        let ball = b.material(m);
        b.add(sphere(Vec3::new(0.0, 0.0, 3.0), 1.0), ball);
        b.point_light(Vec3::new(0.0, 5.0, 0.0), Rgb::WHITE, Attenuation::NONE);
        b.build(perspective(Vec3::ZERO, Vec3::Z, 30.0))
    };
    let (tree, pixel) = centre_tree(&scene2, &cfg);
    let root = &tree.nodes[0];
    assert!(root.children.is_empty());
    assert_eq!(root.pruned, vec![(RayKind::Reflection, Rgb::splat(0.01))]);
    assert_eq!(root.stop, Some(StopReason::MinWeight));
    assert_sums_to(&tree, pixel, "pruned mirror");
}

#[test]
fn recording_leaves_the_image_unchanged_and_back_faces_stop() {
    let scene = glass_sphere_scene(Rgb::splat(0.3));
    let cfg = RenderConfig {
        back_faces: render::BackFaces::Black,
        ..config(11, 11)
    };
    let (tree, pixel) = centre_tree(&scene, &cfg);
    let t1 = &tree.nodes[tree.nodes[0].children[0]];
    assert_eq!(t1.stop, Some(StopReason::BackFace));
    assert!(t1.children.is_empty() && t1.shadows.is_empty());
    assert_eq!(t1.radiance, Rgb::BLACK);
    assert_sums_to(&tree, pixel, "back faces black");
}

/// A white floor half in the soft shadow of a plate under a rectangular light sampled 2 times
/// per shading point, seen from above by an orthographic camera: one row of 64 pixels over
/// x ∈ [−1.5, 1.5], whose middle third is the penumbra, where each pixel's brightness depends on which points of the light its random
/// stream picked.
fn penumbra() -> (Scene, RenderConfig) {
    let mut b = SceneBuilder::default();
    let white = b.material(Material::matte(Rgb::WHITE));
    b.add(plane(Vec3::ZERO, Vec3::Y), white);
    b.add(
        Shape::Cuboid(Cuboid {
            min: Vec3::new(-10.0, 1.0, -10.0),
            max: Vec3::new(0.0, 1.01, 10.0),
        }),
        white,
    );
    b.lights.push(Light::Area(AreaLight {
        shape: AreaShape::Rect {
            corner: Vec3::new(-1.0, 3.0, -0.1),
            edge_u: Vec3::new(2.0, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 0.2),
        },
        color: Rgb::WHITE,
        attenuation: Attenuation::NONE,
        samples: 2,
        visible: true,
    }));
    let scene = b.build(orthographic(
        Vec3::new(0.0, 0.5, 0.0),
        -Vec3::Y,
        Vec3::Z,
        3.0 / 64.0,
    ));
    let cfg = RenderConfig {
        seed: 7,
        ..config(64, 1)
    };
    (scene, cfg)
}

#[test]
fn a_soft_shadowed_pixel_s_tree_is_the_rendered_sample() {
    let (scene, cfg) = penumbra();
    let image = render_image(&scene, &cfg);
    let lit = image.color.iter().map(|c| c.r).fold(0.0, f32::max);
    let mut penumbra_pixels = 0;
    let mut differ_under_key_0 = 0;
    for x in 0..cfg.width {
        let pixel = image.color[x as usize];
        let trees = record_pixel(&scene, &cfg, x, 0);
        let s = &trees[0];
        // Bit for bit: the same ray, the same random streams, the same arithmetic.
        assert_eq!(s.tree.radiance, pixel, "pixel {x}");
        assert_rgb_close(s.tree.contribution_sum(), pixel, 1e-4, "contributions");
        if pixel.r > 0.02 * lit && pixel.r < 0.98 * lit {
            penumbra_pixels += 1;
            // The stream key matters here: the tree of the same ray under another key (the
            // recorder's old key 0) is a different sample of the light.
            let camera_ray = Ray::new(s.tree.nodes[0].origin, s.tree.nodes[0].dir);
            let other = record_ray(&scene, &cfg, &camera_ray, 0);
            if other.radiance != pixel {
                differ_under_key_0 += 1;
            }
        }
    }
    assert!(
        penumbra_pixels >= 8,
        "{penumbra_pixels} pixels in the penumbra"
    );
    assert!(
        differ_under_key_0 * 2 >= penumbra_pixels,
        "only {differ_under_key_0} of {penumbra_pixels} penumbra pixels depend on the key"
    );
}

/// The classic scene's look: a glass sphere in front of a mirror sphere over a checkerboard,
/// rendered adaptively at 48×27.
fn adaptive_scene() -> (Scene, RenderConfig) {
    let mut b = SceneBuilder::default();
    let mut checker = Material::matte(Rgb::WHITE);
    checker.diffuse = Texture::Checker(Checker {
        even: Rgb::new(0.95, 0.85, 0.1),
        odd: Rgb::new(0.85, 0.1, 0.08),
        size: 1.0,
        solid: true,
    });
    let checker = b.material(checker);
    let mut m = Material::mirror(Rgb::splat(0.85));
    m.diffuse = Texture::Constant(Rgb::splat(0.05));
    let mirror = b.material(m);
    let glass = b.material(Material::glass(1.5));
    b.add(plane(Vec3::ZERO, Vec3::Y), checker);
    b.add(sphere(Vec3::new(-1.0, 1.1, 1.2), 1.1), mirror);
    b.add(sphere(Vec3::new(0.75, 0.9, -1.2), 0.9), glass);
    b.point_light(
        Vec3::new(-4.0, 7.0, -5.0),
        Rgb::splat(0.75),
        Attenuation::NONE,
    );
    b.point_light(
        Vec3::new(5.0, 5.0, -3.0),
        Rgb::splat(0.45),
        Attenuation::NONE,
    );
    b.ambient = Rgb::splat(0.12);
    b.background = Rgb::new(0.3, 0.5, 0.9);
    let scene = b.build(perspective(
        Vec3::new(0.0, 1.6, -6.0),
        Vec3::new(0.0, 0.9, 0.0),
        38.0,
    ));
    let cfg = RenderConfig {
        adaptive: Some(Adaptive {
            threshold: 0.1,
            max_depth: 2,
        }),
        ..config(48, 27)
    };
    (scene, cfg)
}

#[test]
fn every_adaptive_pixel_is_the_weighted_sum_of_its_trees() {
    let (scene, cfg) = adaptive_scene();
    let image = render_image(&scene, &cfg);
    let (mut flat, mut split) = (0, 0);
    for y in 0..cfg.height {
        for x in 0..cfg.width {
            let trees = record_pixel(&scene, &cfg, x, y);
            let total: f64 = trees.iter().map(|s| s.weight as f64).sum();
            assert!(
                (total - 1.0).abs() < 1e-6,
                "pixel {x},{y}: weights sum to {total}"
            );
            let mut sum = [0.0f64; 3];
            let mut largest = 0.0f32;
            for s in &trees {
                assert!(s.weight > 0.0);
                let l = s.tree.radiance;
                for (acc, c) in sum.iter_mut().zip(l.to_array()) {
                    *acc += s.weight as f64 * c as f64;
                }
                largest = largest.max(l.r.max(l.g).max(l.b));
                assert_rgb_close(s.tree.contribution_sum(), l, 1e-4, "contributions");
            }
            // The render adds each final square (at most 16 at depth 2) as area · mean of its
            // corners, rounded to f32 (a few ulps of the largest corner) and then to the film's
            // fixed point (2⁻³² per square), and divides in f64 before rounding to f32.
            let squares = 16.0;
            let tol = squares / film::FIXED_POINT_ONE + 8.0 * f32::EPSILON as f64 * largest as f64;
            let pixel = image.color[(y * cfg.width + x) as usize].to_array();
            for c in 0..3 {
                assert!(
                    (sum[c] - pixel[c] as f64).abs() <= tol,
                    "pixel {x},{y} channel {c}: trees give {}, the render {}",
                    sum[c],
                    pixel[c]
                );
            }
            let levels: Vec<u32> = trees.iter().map(|s| s.level.unwrap()).collect();
            if trees.len() == 4 {
                // A flat pixel: exactly its four corners, a quarter each.
                flat += 1;
                assert_eq!(levels, [0; 4]);
                let corners: Vec<(f32, f32)> = trees.iter().map(|s| s.position).collect();
                let (fx, fy) = (x as f32, y as f32);
                assert_eq!(
                    corners,
                    [
                        (fx, fy),
                        (fx + 1.0, fy),
                        (fx, fy + 1.0),
                        (fx + 1.0, fy + 1.0)
                    ]
                );
                assert!(trees.iter().all(|s| s.weight == 0.25));
            } else {
                // A split pixel: its corners, the five points of the first split, and deeper
                // points where a quadrant split again.
                assert_eq!(levels.iter().filter(|&&l| l == 0).count(), 4);
                assert_eq!(levels.iter().filter(|&&l| l == 1).count(), 5);
                if levels.contains(&2) {
                    split += 1;
                }
            }
        }
    }
    assert!(flat > 100, "{flat} flat pixels");
    assert!(split > 20, "{split} pixels split twice");
}
