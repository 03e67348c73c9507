//! The general render options that the 6.837 course's rules select: back faces drawn black,
//! no shadow rays, pruning by the magnitude of the weight, and orthographic cameras that see
//! behind their image plane. Each is checked on a one-pixel scene whose answer is known.

use whitted_core::render::{BackFaces, PruneMeasure};
use whitted_core::*;

fn sphere_scene(center: Vec3, material: Material, lights: Vec<Light>, camera: Camera) -> Scene {
    let mut geometry = Geometry::default();
    geometry.root.prims.push(Primitive {
        shape: Shape::Sphere(Sphere {
            center,
            radius: 1.0,
        }),
        material: MaterialId(0),
    });
    Scene::new(
        geometry,
        vec![material],
        lights,
        Rgb::splat(0.25),
        Rgb::BLACK,
        camera,
    )
    .unwrap()
}

fn pixel(scene: &Scene, cfg: &RenderConfig) -> (Rgb, RayStats, Option<f32>) {
    let cfg = RenderConfig {
        width: 1,
        height: 1,
        ..cfg.clone()
    };
    let out = render(scene, &cfg, &|_, _| {});
    (out.image.color[0], out.stats, out.image.depth.map(|d| d[0]))
}

fn looking_down_z(origin: Vec3) -> CameraFrame {
    CameraFrame::new(origin, Vec3::Z, Vec3::Y).unwrap()
}

#[test]
fn back_faces_are_black_only_when_asked() {
    // The camera sits inside a matte sphere, so the first hit is a back face.
    let scene = sphere_scene(
        Vec3::ZERO,
        Material::matte(Rgb::WHITE),
        vec![],
        Camera::perspective(looking_down_z(Vec3::ZERO), 30.0),
    );
    let shaded = pixel(&scene, &RenderConfig::default()).0;
    assert_eq!(
        shaded,
        Rgb::splat(0.25),
        "ambient times the white diffuse colour"
    );
    let cfg = RenderConfig {
        back_faces: BackFaces::Black,
        aovs: AovSet {
            depth: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let (black, _, depth) = pixel(&scene, &cfg);
    assert_eq!(black, Rgb::BLACK);
    // The hit is still recorded for the depth output.
    assert!((depth.unwrap() - 1.0).abs() < 1e-5);
}

#[test]
fn without_shadow_rays_an_occluded_light_still_shines() {
    // A thin orthographic ray at y = 0.9 passes above a sphere and hits the plane z = 5 at
    // (0, 0.9, 5); the segment from there to the light at (0, 0, 1) passes 0.225 from the
    // sphere's centre, inside its radius of 0.5.
    let mut geometry = Geometry::default();
    geometry.root.prims.push(Primitive {
        shape: Shape::Plane(Plane::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z)),
        material: MaterialId(0),
    });
    geometry.root.prims.push(Primitive {
        shape: Shape::Sphere(Sphere {
            center: Vec3::new(0.0, 0.0, 2.0),
            radius: 0.5,
        }),
        material: MaterialId(0),
    });
    let light = Light::Point(PointLight {
        position: Vec3::new(0.0, 0.0, 1.0),
        color: Rgb::WHITE,
        attenuation: Attenuation::NONE,
    });
    let scene = Scene::new(
        geometry,
        vec![Material::matte(Rgb::WHITE)],
        vec![light],
        Rgb::BLACK,
        Rgb::BLACK,
        Camera::Orthographic {
            frame: looking_down_z(Vec3::new(0.0, 0.9, 0.0)),
            size: 0.01,
        },
    )
    .unwrap();
    let (opaque, stats, _) = pixel(&scene, &RenderConfig::default());
    assert_eq!(stats.shadow, 1);
    assert_eq!(opaque, Rgb::BLACK, "the sphere blocks the light");
    let cfg = RenderConfig {
        shadows: ShadowMode::None,
        ..Default::default()
    };
    let (none, stats, _) = pixel(&scene, &cfg);
    assert_eq!(stats.shadow, 0);
    assert!(
        none.r > 0.5,
        "without shadow rays the plane is lit: {none:?}"
    );
}

#[test]
fn magnitude_pruning_follows_the_product_of_colour_lengths() {
    // Inside a grey mirror sphere every reflected ray hits the sphere again. Each bounce weighs
    // (0.5, 0.5, 0.5): largest component 0.5, length 0.866.
    let scene = sphere_scene(
        Vec3::ZERO,
        Material::mirror(Rgb::splat(0.5)),
        vec![],
        Camera::perspective(looking_down_z(Vec3::ZERO), 30.0),
    );
    let base = RenderConfig {
        max_depth: 20,
        min_weight: 0.5,
        force_fresnel: Some(Fresnel::None),
        ..Default::default()
    };
    // Largest component: 0.5 passes, 0.25 does not: one reflection.
    assert_eq!(pixel(&scene, &base).1.reflection, 1);
    // Magnitude: 0.866, 0.75, 0.65, 0.5625 pass, 0.487 does not: four reflections.
    let cfg = RenderConfig {
        prune: PruneMeasure::Magnitude,
        ..base
    };
    assert_eq!(pixel(&scene, &cfg).1.reflection, 4);
}

#[test]
fn an_orthographic_camera_can_see_behind_its_image_plane() {
    // The sphere is centred 3 units behind the camera.
    let mut scene = sphere_scene(
        Vec3::new(0.0, 0.0, -3.0),
        Material::matte(Rgb::WHITE),
        vec![],
        Camera::Orthographic {
            frame: looking_down_z(Vec3::ZERO),
            size: 0.01,
        },
    );
    let cfg = RenderConfig {
        aovs: AovSet {
            depth: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let (c, _, depth) = pixel(&scene, &cfg);
    assert_eq!(c, Rgb::BLACK, "nothing in front of the camera");
    assert_eq!(depth, Some(f32::INFINITY));
    let bounds = scene.geometry.finite_bounds();
    let back_off = scene.camera.see_behind(&bounds);
    // The back of the sphere's bounds is at z = -4.
    assert!((back_off - 4.004).abs() < 1e-4, "{back_off}");
    let (c, _, depth) = pixel(&scene, &cfg);
    assert_eq!(c, Rgb::splat(0.25));
    // The near side of the sphere, at z = -4, is 4 units behind the original image plane.
    assert!((depth.unwrap() - back_off + 4.0).abs() < 1e-4, "{depth:?}");
    // Perspective cameras are left alone.
    let mut persp = Camera::perspective(looking_down_z(Vec3::ZERO), 30.0);
    assert_eq!(persp.see_behind(&bounds), 0.0);
    assert_eq!(persp, Camera::perspective(looking_down_z(Vec3::ZERO), 30.0));
}
