//! What valid scene files turn into: the numbers in the file must arrive in the `Scene` and the
//! `RenderConfig` with the documented meaning.

use std::path::Path;
use whitted_core::*;
use whitted_scene::{load_file, load_str, LoadedScene};

const HEAD: &str = "version = 1\n[camera]\ntype = \"perspective\"\nfrom = [0, 0, -5]\nlook_at = [0, 0, 0]\nfov = 40\n";

fn load(body: &str) -> LoadedScene {
    let src = format!("{HEAD}{body}");
    load_str(&src, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn first_ray_hit(scene: &Scene, origin: Vec3, dir: Vec3) -> Option<SurfaceInteraction> {
    let ray = Ray::new(origin, dir.normalize());
    scene
        .geometry
        .intersect(&ray)
        .map(|h| scene.geometry.interaction(&ray, &h))
}

#[test]
fn render_settings_reach_the_config() {
    let l = load(
        "[render]\nwidth = 320\nheight = 200\nmax_depth = 7\nmin_weight = 0.01\nfresnel = \"exact\"\nshadows = \"tinted\"\nseed = 9\ntile_size = 8\nbackground = [0.1, 0.2, 0.3]\nambient = 0.5\n",
    );
    let c = &l.config;
    assert_eq!(
        (c.width, c.height, c.max_depth, c.seed, c.tile_size),
        (320, 200, 7, 9, 8)
    );
    assert_eq!(c.min_weight, 0.01);
    assert_eq!(c.fresnel, Fresnel::Exact);
    assert_eq!(c.shadows, ShadowMode::Tinted);
    assert_eq!(l.scene.background, Rgb::new(0.1, 0.2, 0.3));
    assert_eq!(l.scene.ambient, Rgb::splat(0.5), "one number is a grey");
}

#[test]
fn materials_keep_every_field_and_resolve_presets() {
    let l = load(
        "[materials.g]\nambient = [0.1, 0.1, 0.1]\ndiffuse = [0.2, 0.3, 0.4]\nspecular = 0.9\nshininess = 50\nspecular_model = \"blinn\"\nreflective = 0.5\ntransparent = [0.9, 0.8, 0.7]\nior = \"diamond\"\nabsorption = [0.1, 0.2, 0.3]\nfresnel = \"none\"\n[materials.w]\nior = 1.33\n",
    );
    let g = &l.scene.materials[l.material_names.iter().position(|n| n == "g").unwrap()];
    assert_eq!(g.ambient, Some(Rgb::splat(0.1)));
    assert_eq!(g.diffuse, Texture::Constant(Rgb::new(0.2, 0.3, 0.4)));
    assert_eq!(
        (g.specular, g.shininess, g.specular_model),
        (Rgb::splat(0.9), 50.0, SpecularModel::Blinn)
    );
    assert_eq!(
        (g.reflective, g.transparent),
        (Rgb::splat(0.5), Rgb::new(0.9, 0.8, 0.7))
    );
    assert_eq!(
        (g.ior, g.absorption, g.fresnel),
        (2.4, Rgb::new(0.1, 0.2, 0.3), Some(Fresnel::None))
    );
    let w = &l.scene.materials[l.material_names.iter().position(|n| n == "w").unwrap()];
    assert_eq!(w.ior, 1.33);
    assert_eq!(w.fresnel, None, "unset Fresnel follows the render default");
}

#[test]
fn every_ior_preset_loads_with_its_documented_value() {
    for (name, value, _) in whitted_core::material::ior::IOR_PRESETS {
        let l = load(&format!("[materials.m]\nior = \"{name}\"\n"));
        assert_eq!(l.scene.materials[0].ior, *value, "{name}");
    }
}

#[test]
fn transforms_apply_in_the_order_written() {
    // Scale by 2 first, then move by +3 in x: the unit sphere becomes radius 2 around x = 3.
    let l = load("[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ scale = 2 }, { translate = [3, 0, 0] }]\n");
    let hit = first_ray_hit(&l.scene, Vec3::new(3.0, 0.0, -10.0), Vec3::Z)
        .expect("hits the moved sphere");
    assert!(
        (hit.p - Vec3::new(3.0, 0.0, -2.0)).length() < 1e-4,
        "{:?}",
        hit.p
    );
    // The other order moves to x = 3 and then scales the position too: centre at x = 6.
    let l = load("[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ translate = [3, 0, 0] }, { scale = 2 }]\n");
    let hit = first_ray_hit(&l.scene, Vec3::new(6.0, 0.0, -10.0), Vec3::Z).expect("hits at x = 6");
    assert!(
        (hit.p - Vec3::new(6.0, 0.0, -2.0)).length() < 1e-4,
        "{:?}",
        hit.p
    );
}

#[test]
fn rotation_is_right_handed_in_degrees() {
    // A box long in x, rotated 90° about +z, becomes long in y.
    let l = load("[[objects]]\ntype = \"box\"\nmin = [-2, -0.1, -0.1]\nmax = [2, 0.1, 0.1]\ntransform = [{ rotate = { axis = [0, 0, 1], degrees = 90 } }]\n");
    assert!(first_ray_hit(&l.scene, Vec3::new(0.0, 1.5, -10.0), Vec3::Z).is_some());
    assert!(first_ray_hit(&l.scene, Vec3::new(1.5, 0.0, -10.0), Vec3::Z).is_none());
}

#[test]
fn group_transforms_compose_after_the_childrens_own() {
    let l = load(
        "[[objects]]\ntype = \"group\"\ntransform = [{ translate = [0, 5, 0] }]\nobjects = [{ type = \"sphere\", center = [0, 0, 0], radius = 1, transform = [{ translate = [2, 0, 0] }] }]\n",
    );
    let hit =
        first_ray_hit(&l.scene, Vec3::new(2.0, 5.0, -10.0), Vec3::Z).expect("sphere at (2, 5, 0)");
    assert!((hit.p.z + 1.0).abs() < 1e-4);
    let s = l.scene.stats();
    assert_eq!(
        s.instances, 1,
        "nested transforms are composed into one instance"
    );
}

#[test]
fn a_mesh_file_is_loaded_once_and_shared_by_instances() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("quad.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 -1\nvn 0 0 -1\nvn 0 0 -1\nvn 0 0 -1\nf 1//1 2//2 3//3 4//4\n").unwrap();
    let src = format!(
        "{HEAD}[[objects]]\ntype = \"mesh\"\nfile = \"quad.obj\"\n[[objects]]\ntype = \"mesh\"\nfile = \"quad.obj\"\ntransform = [{{ translate = [5, 0, 0] }}]\n[[objects]]\ntype = \"mesh\"\nfile = \"quad.obj\"\ntransform = [{{ translate = [-5, 0, 0] }}]\n"
    );
    let scene_path = dir.path().join("s.toml");
    std::fs::write(&scene_path, src).unwrap();
    let l = load_file(&scene_path).unwrap();
    let s = l.scene.stats();
    assert_eq!(s.meshes, 1, "one copy of the file");
    assert_eq!(s.unique_triangles, 2, "the quad is triangulated");
    assert_eq!(s.instances, 3);
    assert_eq!(s.instanced_triangles, 6);
    // Its vertex normals face −z, towards the camera; the quad is hit in all three places.
    for x in [0.5, 5.5, -4.5] {
        let hit = first_ray_hit(&l.scene, Vec3::new(x, 0.5, -10.0), Vec3::Z).expect("quad hit");
        assert!((hit.ns - -Vec3::Z).length() < 1e-5);
        assert!(hit.front_face);
    }
}

#[test]
fn smooth_false_shades_flat_and_inline_meshes_work() {
    // A tent of two triangles with vertex normals that are not the face normals.
    let mesh = "type = \"mesh\"\npositions = [[-1, 0, 0], [0, 1, -1], [1, 0, 0], [0, 1, 1]]\nindices = [[0, 1, 2], [0, 2, 3]]\nnormals = [[0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]]\n";
    for (smooth, expect_flat) in [("true", false), ("false", true)] {
        let l = load(&format!("[[objects]]\n{mesh}smooth = {smooth}\n"));
        let hit = first_ray_hit(&l.scene, Vec3::new(0.2, 5.0, -0.3), -Vec3::Y).expect("tent hit");
        let flat = (hit.ns - hit.ng).length() < 1e-6;
        assert_eq!(
            flat, expect_flat,
            "smooth = {smooth}: ns {:?} ng {:?}",
            hit.ns, hit.ng
        );
    }
}

#[test]
fn planes_by_point_or_offset_and_lights_of_each_kind() {
    let l = load(
        "[[objects]]\ntype = \"plane\"\nnormal = [0, 2, 0]\noffset = -1\n[[lights]]\ntype = \"point\"\nposition = [0, 3, 0]\nintensity = 2\ncolor = [1, 0.5, 0.25]\nattenuation = [1, 0, 1]\n[[lights]]\ntype = \"directional\"\ndirection = [0, -2, 0]\n[[lights]]\ntype = \"spot\"\nposition = [0, 3, 0]\ndirection = [0, -1, 0]\ncone_angle = 40\nfalloff_angle = 10\n",
    );
    let hit = first_ray_hit(&l.scene, Vec3::new(0.0, 5.0, 0.0), -Vec3::Y).unwrap();
    assert!(
        (hit.p.y + 1.0).abs() < 1e-5,
        "offset is along the unit normal"
    );
    match &l.scene.lights[0] {
        Light::Point(p) => {
            assert_eq!(p.color, Rgb::new(2.0, 1.0, 0.5));
            assert_eq!(
                p.attenuation,
                Attenuation {
                    constant: 1.0,
                    linear: 0.0,
                    quadratic: 1.0
                }
            );
        }
        other => panic!("{other:?}"),
    }
    match &l.scene.lights[1] {
        Light::Directional(d) => assert_eq!(d.direction, -Vec3::Y),
        other => panic!("{other:?}"),
    }
    match &l.scene.lights[2] {
        Light::Spot(s) => {
            assert!((s.cos_cone - 40f32.to_radians().cos()).abs() < 1e-6);
            assert!((s.cos_falloff_start - 10f32.to_radians().cos()).abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn orthographic_camera_and_checker_texture() {
    let src = "version = 1\n[camera]\ntype = \"orthographic\"\nfrom = [0, 10, 0]\ndirection = [0, -1, 0]\nup = [0, 0, 1]\nsize = 4\n[materials.c]\ndiffuse = { checker = { even = 1, odd = 0, size = 0.5, solid = true } }\n";
    let l = load_str(src, Path::new("o.toml")).unwrap();
    assert!(matches!(l.scene.camera, Camera::Orthographic { size, .. } if size == 4.0));
    match &l.scene.materials[0].diffuse {
        Texture::Checker(c) => assert_eq!(
            (c.even, c.odd, c.size, c.solid),
            (Rgb::WHITE, Rgb::BLACK, 0.5, true)
        ),
        other => panic!("{other:?}"),
    }
}
