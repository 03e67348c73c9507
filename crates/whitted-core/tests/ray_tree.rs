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
    let ((fx, fy), tree) = trees.remove(0);
    assert_eq!((fx, fy), (x as f32 + 0.5, y as f32 + 0.5));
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
