//! The ray log (`trace_ray_log`) holds exactly the rays a render traces: its counts are the
//! render's, it does not depend on the thread count, and pixel by pixel it is the recorded ray
//! tree, reached by a separate path through the integrator.

mod common;

use common::*;
use whitted_core::*;

/// A glass sphere in front of a mirror sphere over a floor, lit by two point lights: camera,
/// shadow, reflection and refraction rays, total internal reflection inside the glass, and shadow
/// rays blocked by both spheres.
fn scene() -> Scene {
    let mut b = SceneBuilder::default();
    let glass = b.material(Material::glass(1.5));
    let mirror = b.material(Material::mirror(Rgb::splat(0.8)));
    let floor = b.material(Material::matte(Rgb::splat(0.7)));
    b.add(sphere(Vec3::new(-0.6, 1.0, 5.0), 1.0), glass);
    b.add(sphere(Vec3::new(1.4, 1.0, 7.0), 1.0), mirror);
    b.add(plane(Vec3::ZERO, Vec3::Y), floor);
    b.point_light(Vec3::new(2.0, 6.0, 1.0), Rgb::WHITE, Attenuation::NONE);
    b.point_light(
        Vec3::new(-4.0, 3.0, 2.0),
        Rgb::splat(0.5),
        Attenuation::NONE,
    );
    b.background = Rgb::new(0.2, 0.4, 0.8);
    b.build(perspective(
        Vec3::new(0.0, 1.2, 0.0),
        Vec3::new(0.2, 1.0, 5.0),
        50.0,
    ))
}

fn count(log: &[LoggedRay], kind: RayKind) -> u64 {
    log.iter().filter(|r| r.kind == kind).count() as u64
}

#[test]
fn the_log_holds_the_render_s_rays_for_any_thread_count() {
    let scene = scene();
    let cfg = RenderConfig {
        max_depth: 4,
        tile_size: 8,
        ..config(20, 14)
    };
    let rendered = render(&scene, &cfg, &|_, _| {}).stats;
    let (log, stats) = trace_ray_log(
        &scene,
        &RenderConfig {
            threads: Some(1),
            ..cfg.clone()
        },
    );
    assert_eq!(stats, rendered);
    assert_eq!(log.len() as u64, rendered.total());
    assert_eq!(count(&log, RayKind::Camera), rendered.camera);
    assert_eq!(count(&log, RayKind::Shadow), rendered.shadow);
    assert_eq!(count(&log, RayKind::Reflection), rendered.reflection);
    assert_eq!(count(&log, RayKind::Refraction), rendered.refraction);
    // Every kind occurs, so the comparisons above say something about each.
    for k in [RayKind::Shadow, RayKind::Reflection, RayKind::Refraction] {
        assert!(count(&log, k) > 0, "{k:?}");
    }
    // Opaque shadow rays are any-hit queries towards a point light (t_max finite); the others
    // are closest-hit queries.
    for r in &log {
        assert_eq!(r.any_hit, r.kind == RayKind::Shadow, "{r:?}");
        assert_eq!(r.ray.t_max.is_finite(), r.kind == RayKind::Shadow, "{r:?}");
    }
    let (log2, stats2) = trace_ray_log(
        &scene,
        &RenderConfig {
            threads: Some(2),
            ..cfg
        },
    );
    assert_eq!(stats2, stats);
    assert_eq!(log2, log);
}

#[test]
fn pixel_by_pixel_the_log_is_the_ray_tree() {
    let scene = scene();
    // One tile, one sample per pixel: the log is the pixels' rays in row-major order, each
    // pixel's starting with its camera ray.
    let cfg = RenderConfig {
        max_depth: 5,
        tile_size: 64,
        ..config(9, 7)
    };
    let (log, _) = trace_ray_log(&scene, &cfg);
    let mut pixels = Vec::new();
    for r in &log {
        if r.kind == RayKind::Camera {
            pixels.push(Vec::new());
        }
        pixels
            .last_mut()
            .expect("the log starts with a camera ray")
            .push(*r);
    }
    assert_eq!(pixels.len(), 9 * 7);
    let mut reflections_or_refractions = 0;
    for (i, rays) in pixels.iter().enumerate() {
        let (x, y) = ((i % 9) as u32, (i / 9) as u32);
        let samples = record_pixel(&scene, &cfg, x, y);
        assert_eq!(samples.len(), 1);
        let tree = &samples[0].tree;
        // The tree's nodes are in the order they were traced (depth first), each node's shadow
        // rays traced before its children: the log's order.
        let mut expected = Vec::new();
        let mut stack = vec![0];
        while let Some(i) = stack.pop() {
            let n = &tree.nodes[i];
            expected.push((n.kind, n.origin, n.dir));
            for s in &n.shadows {
                expected.push((RayKind::Shadow, s.origin, s.dir));
            }
            stack.extend(n.children.iter().rev());
        }
        assert_eq!(rays.len(), expected.len(), "pixel ({x}, {y})");
        for (got, (kind, origin, dir)) in rays.iter().zip(expected) {
            assert_eq!(got.kind, kind, "pixel ({x}, {y})");
            assert_eq!(got.ray.origin, origin, "pixel ({x}, {y})");
            assert_eq!(
                got.ray.dir.normalize_or_zero(),
                dir,
                "pixel ({x}, {y}) {kind:?} {:?}",
                got.ray
            );
            reflections_or_refractions +=
                matches!(kind, RayKind::Reflection | RayKind::Refraction) as usize;
        }
    }
    assert!(reflections_or_refractions > 10);
}
