//! Ray differentials through mirrors and glass (`ray/differential.rs`) against closed forms: a
//! facing mirror at distance d gives exactly the footprint at 2d, a tilted plane mirror gives the
//! footprint of the unfolded camera, a convex mirror of radius r spreads a parallel beam by 2/r
//! (also when the sphere is an instance), reflection and refraction at a sphere agree with the
//! traced neighbour rays, and a fine checker seen in a mirror sphere at 1 spp is closer to its
//! 576-spp reference with differentials than without.

mod common;

use common::*;
use whitted_core::ray::differential::{RayDifferential, SurfaceDifferential};
use whitted_core::*;

/// The hit of `ray` in `scene`, its interaction and the differentials there, with the normal on
/// the incident side.
fn hit_with(
    scene: &Scene,
    ray: &Ray,
    diff: &RayDifferential,
) -> (SurfaceInteraction, Vec3, SurfaceDifferential) {
    let hit = scene.geometry.intersect(ray).expect("the ray hits");
    let si = scene.interaction(ray, &hit);
    let n = if si.front_face { si.ns } else { -si.ns };
    let sd = diff.at_hit(&scene.geometry, &hit, &si, ray.dir, n);
    (si, n, sd)
}

fn area(d: (Vec3, Vec3)) -> f32 {
    d.0.cross(d.1).length().sqrt()
}

#[test]
fn a_facing_mirror_at_distance_d_gives_exactly_the_footprint_at_2d() {
    let d = 3.0;
    let mut b = SceneBuilder::default();
    let m = b.material(Material::mirror(Rgb::WHITE));
    b.add(plane(Vec3::new(0.0, 0.0, d), -Vec3::Z), m);
    let camera = perspective(Vec3::ZERO, Vec3::Z, 40.0);
    let scene = b.build(camera);
    let height = 90;
    let ray = camera.generate_ray(0.5, 0.5, 1.0);
    assert_eq!(ray.dir, Vec3::Z);
    let diff = RayDifferential::camera(&camera, height, ray.dir);
    let (si, n, sd) = hit_with(&scene, &ray, &diff);
    assert_eq!(si.distance, d);
    let back = diff.reflect(&sd, ray.dir, n);
    // Back at the camera's plane, distance d after the mirror, facing the mirror.
    let via_mirror = back.transfer(-Vec3::Z, d, Vec3::Z);
    let direct = diff.transfer(Vec3::Z, 2.0 * d, -Vec3::Z);
    assert_eq!(via_mirror, direct);
    // And that is the first-hit closed form t·s/√cos at t = 2d.
    let s = 2.0 * (20f32.to_radians()).tan() / height as f32;
    assert_eq!(area(via_mirror), 2.0 * d * s);
}

#[test]
fn a_tilted_plane_mirror_gives_the_footprint_of_the_unfolded_camera() {
    let mirror_n = Vec3::new(-0.3, 0.2, -1.0).normalize();
    let mut b = SceneBuilder::default();
    let m = b.material(Material::mirror(Rgb::WHITE));
    b.add(plane(Vec3::new(0.0, 0.0, 4.0), mirror_n), m);
    let camera = perspective(Vec3::ZERO, Vec3::Z, 50.0);
    let scene = b.build(camera);
    for (fx, fy) in [(0.3, 0.7), (0.5, 0.5), (0.9, 0.1)] {
        let ray = camera.generate_ray(fx, fy, 1.5);
        let diff = RayDifferential::camera(&camera, 120, ray.dir);
        let (si, n, sd) = hit_with(&scene, &ray, &diff);
        let r = ray.dir - 2.0 * ray.dir.dot(n) * n;
        let bounced = diff.reflect(&sd, ray.dir, n);
        // A textured plane 5 further on, tilted against the reflected ray.
        let target_n = (-r + Vec3::new(0.2, 0.1, 0.0)).normalize();
        let t2 = 5.0;
        let via_mirror = bounced.transfer(r, t2, target_n);
        // Unfolded: the camera ray goes on straight to the target's mirror image.
        let h = |v: Vec3| v - 2.0 * v.dot(mirror_n) * mirror_n;
        let unfolded = diff.transfer(ray.dir, si.distance + t2, h(target_n));
        for (a, b) in [(via_mirror.0, unfolded.0), (via_mirror.1, unfolded.1)] {
            assert!(
                (a - h(b)).length() <= 1e-5 * b.length(),
                "{a} vs mirrored {}",
                h(b)
            );
        }
        let (fa, fb) = (area(via_mirror), area(unfolded));
        assert!((fa - fb).abs() <= 1e-5 * fb, "{fa} vs {fb}");
    }
}

#[test]
fn a_convex_mirror_of_radius_r_spreads_a_parallel_beam_by_2_over_r() {
    let r = 2.0;
    let camera = orthographic(Vec3::new(0.0, 0.0, 10.0), -Vec3::Z, Vec3::Y, 1.0);
    let beam = |scene: &Scene| {
        let ray = camera.generate_ray(0.5, 0.5, 1.0);
        let diff = RayDifferential::camera(&camera, 100, ray.dir);
        let (si, n, sd) = hit_with(scene, &ray, &diff);
        assert!((si.p - Vec3::new(0.0, 0.0, r)).length() < 1e-5);
        (diff, diff.reflect(&sd, ray.dir, n))
    };
    let mut b = SceneBuilder::default();
    let m = b.material(Material::mirror(Rgb::WHITE));
    b.add(sphere(Vec3::ZERO, r), m);
    let plain = b.build(camera);
    // The same sphere as a unit sphere scaled by r in an instance.
    let mut b = SceneBuilder::default();
    let m = b.material(Material::mirror(Rgb::WHITE));
    b.add_instanced(
        sphere(Vec3::ZERO, 1.0),
        m,
        Transform::scale(Vec3::splat(r)).unwrap(),
    );
    let instanced = b.build(camera);
    for scene in [&plain, &instanced] {
        let (incoming, out) = beam(scene);
        assert_eq!(incoming.ddx, Vec3::ZERO);
        // A parallel beam of width w leaves diverging by 2w/r, as from the focus at r/2.
        for (dd, doff) in [(out.ddx, incoming.dox), (out.ddy, incoming.doy)] {
            let want = (2.0 / r) * doff;
            assert!(
                (dd - want).length() <= 1e-5 * want.length(),
                "{dd} vs {want}"
            );
        }
        assert_eq!(out.dox, incoming.dox);
    }
}

/// The neighbour ray one differential away, traced for real.
fn neighbour(ray: &Ray, dox: Vec3, ddx: Vec3) -> Ray {
    Ray::new(ray.origin + dox, (ray.dir + ddx).normalize())
}

#[test]
fn reflection_and_refraction_at_a_sphere_match_the_traced_neighbour_rays() {
    // An oblique ray onto a glass ball: the differentials of the reflected and refracted rays
    // against the directions of the neighbour ray, reflected and refracted exactly. The
    // neighbours are a fiftieth of a degree apart, so second-order terms stay below 1%.
    let mut b = SceneBuilder::default();
    let m = b.material(Material::glass(1.5));
    b.add(sphere(Vec3::ZERO, 1.0), m);
    let camera = perspective(Vec3::new(0.4, 0.3, -4.0), Vec3::ZERO, 30.0);
    let scene = b.build(camera);
    let ray = camera.generate_ray(0.47, 0.52, 1.0);
    let diff = RayDifferential::camera(&camera, 1500, ray.dir);
    let (_, n, sd) = hit_with(&scene, &ray, &diff);
    let eta = 1.0 / 1.5;
    let exact = |ray: &Ray| {
        let hit = scene.geometry.intersect(ray).unwrap();
        let si = scene.interaction(ray, &hit);
        let n = if si.front_face { si.ns } else { -si.ns };
        let d = ray.dir.normalize();
        let c = -d.dot(n);
        let c_t = (1.0 - eta * eta * (1.0 - c * c)).sqrt();
        (d - 2.0 * d.dot(n) * n, eta * d + (eta * c - c_t) * n, si.p)
    };
    let (r0, t0, p0) = exact(&ray);
    let reflected = diff.reflect(&sd, ray.dir, n);
    let refracted = diff.refract(&sd, ray.dir, n, eta, t0);
    for (dox, ddx, dp, out_r, out_t) in [
        (diff.dox, diff.ddx, sd.dpdx, reflected.ddx, refracted.ddx),
        (diff.doy, diff.ddy, sd.dpdy, reflected.ddy, refracted.ddy),
    ] {
        let (r1, t1, p1) = exact(&neighbour(&ray, dox, ddx));
        for (got, want) in [(out_r, r1 - r0), (out_t, t1 - t0)] {
            assert!(
                (got - want).length() <= 0.01 * want.length(),
                "{got} vs traced {want}"
            );
        }
        assert!(
            (dp - (p1 - p0)).length() <= 0.01 * dp.length(),
            "{dp} vs traced {}",
            p1 - p0
        );
    }
}

/// A 64×64 checkerboard of single texels, black and white.
fn checker_picture() -> MipMap {
    let texels = (0..64 * 64)
        .map(|i| {
            if (i % 64 + i / 64) % 2 == 0 {
                Rgb::WHITE
            } else {
                Rgb::BLACK
            }
        })
        .collect();
    MipMap::new(64, 64, texels).unwrap()
}

/// A mirror ball above a floor with a fine checker (8 checks per world unit), lit by ambient
/// light only, so that the pixel colours are the texture's.
fn mirror_ball_on_checker(filter: TexFilter) -> Scene {
    let picture = checker_picture();
    let floor = Material {
        ambient: None,
        ..Material::matte(Rgb::WHITE)
    };
    let floor = Material {
        diffuse: Texture::Image(ImageTexture {
            image: ImageId(0),
            wrap: Wrap::Repeat,
            filter,
            transform: UvTransform {
                scale: [0.125, 0.125],
                ..UvTransform::IDENTITY
            },
            tint: Rgb::WHITE,
            mean: picture.mean(),
        }),
        ..floor
    };
    let mut b = SceneBuilder::default();
    let f = b.material(floor);
    let mirror = b.material(Material::mirror(Rgb::WHITE));
    b.add(plane(Vec3::new(0.0, -1.0, 0.0), Vec3::Y), f);
    b.add(sphere(Vec3::ZERO, 1.0), mirror);
    b.ambient = Rgb::WHITE;
    Scene::with_images(
        b.geometry,
        b.materials,
        vec![picture],
        b.lights,
        b.ambient,
        b.background,
        perspective(Vec3::new(0.0, 0.6, -3.5), Vec3::new(0.0, -0.2, 0.0), 40.0),
    )
    .unwrap()
}

/// One ray through each pixel centre, with or without differentials.
fn one_spp(scene: &Scene, cfg: &RenderConfig, differentials: bool) -> Vec<Rgb> {
    let mut ctx = TraceCtx::new(scene, cfg);
    assert!(
        ctx.differentials,
        "a scene with an image texture carries differentials"
    );
    ctx.differentials = differentials;
    let aspect = cfg.width as f32 / cfg.height as f32;
    // The film positions exactly as the render's pixel loop computes them.
    let (inv_w, inv_h) = (1.0 / cfg.width as f32, 1.0 / cfg.height as f32);
    let mut out = Vec::new();
    for y in 0..cfg.height {
        for x in 0..cfg.width {
            let ray = scene.camera.generate_ray(
                (x as f32 + 0.5) * inv_w,
                (y as f32 + 0.5) * inv_h,
                aspect,
            );
            ctx.begin_sample(0);
            out.push(ctx.trace_camera_ray(&ray).0);
        }
    }
    out
}

fn rms(a: &[Rgb], b: &[Rgb]) -> f32 {
    let sum: f32 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            let d = *p - *q;
            d.r * d.r + d.g * d.g + d.b * d.b
        })
        .sum();
    (sum / (3 * a.len()) as f32).sqrt()
}

#[test]
fn a_checker_in_a_mirror_ball_at_1_spp_is_closer_to_the_reference_with_differentials() {
    let cfg = config(40, 40);
    // The reference: 24×24 samples per pixel, each reading level 0 of the picture unfiltered.
    let reference = render_image(
        &mirror_ball_on_checker(TexFilter::Bilinear),
        &RenderConfig {
            sampler: PixelSampler {
                kind: SamplerKind::Grid,
                n_samples: 576,
            },
            ..cfg.clone()
        },
    )
    .color;
    let scene = mirror_ball_on_checker(TexFilter::Trilinear);
    let with = one_spp(&scene, &cfg, true);
    let without = one_spp(&scene, &cfg, false);
    // The render's own loop carries differentials: it gives the same image.
    assert!(render_image(&scene, &cfg).color == with);
    // Only the floor seen in the ball differs between the two: the pixels whose centre ray and
    // its eight neighbours' all meet the ball (prim 1), away from its anti-aliased rim. The rest
    // of the image (the floor seen directly, the rim) has the same error with and without.
    let aspect = cfg.width as f32 / cfg.height as f32;
    let on_ball = |x: i32, y: i32| {
        let ray = scene.camera.generate_ray(
            (x as f32 + 0.5) / cfg.width as f32,
            (y as f32 + 0.5) / cfg.height as f32,
            aspect,
        );
        scene
            .geometry
            .intersect(&ray)
            .is_some_and(|h| h.prim_idx == 1)
    };
    let (w, h) = (cfg.width as i32, cfg.height as i32);
    let inside: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            (-1..=1).all(|dy| (-1..=1).all(|dx| on_ball(x + dx, y + dy)))
        })
        .map(|i| i as usize)
        .collect();
    assert!(
        inside.len() > 100,
        "the ball covers {} pixels",
        inside.len()
    );
    let pick = |img: &[Rgb]| inside.iter().map(|&i| img[i]).collect::<Vec<_>>();
    let (e_with, e_without) = (rms(&with, &reference), rms(&without, &reference));
    let reference_ball = pick(&reference);
    let (b_with, b_without) = (
        rms(&pick(&with), &reference_ball),
        rms(&pick(&without), &reference_ball),
    );
    eprintln!(
        "RMS error against 576 spp, whole image: {e_with:.4} with differentials, {e_without:.4} \
         without; in the ball: {b_with:.4} with, {b_without:.4} without"
    );
    assert!(e_with < e_without, "{e_with} vs {e_without}");
    // Measured: 0.054 against 0.100 in the ball, 0.070 against 0.092 over the whole image.
    assert!(b_with < 0.75 * b_without, "{b_with} vs {b_without}");
}
