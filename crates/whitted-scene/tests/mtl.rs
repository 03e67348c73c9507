//! MTL materials: what the reader keeps, how each `illum` model maps onto a whitted material,
//! per-face materials through OBJ files, and faults reported by line.

use std::path::Path;
use whitted_core::{render, Fresnel, Material, RenderConfig, Rgb, Shape, Texture};
use whitted_scene::mtl::{parse_mtl, MtlMaterial};

fn one(src: &str) -> MtlMaterial {
    let mut list = parse_mtl(src, Path::new("t.mtl")).unwrap();
    assert_eq!(list.len(), 1);
    list.remove(0)
}

fn material(src: &str) -> (Material, Vec<String>) {
    one(src).to_material()
}

const BASE: &str = "newmtl m\nKa 0.1 0.2 0.3\nKd 0.5 0.4 0.3\nKs 0.6 0.6 0.6\nNs 50\n";

#[test]
fn statements_are_read_with_their_values() {
    let m = one("# c\nnewmtl glass # trailing comment\n  Ka 0.1 0.2 0.3\n\tKd 0.5\nKs 1 1 1\nKe 2 3 4\nNs 96\nNi 1.45\nd 0.75\nTf 0.9 0.8 0.7\nillum 7\nmap_Kd -s 1 1 1 tex.png\nmap_Bump b.png\n");
    assert_eq!(m.name, "glass");
    assert_eq!(m.ka, Some(Rgb::new(0.1, 0.2, 0.3)));
    assert_eq!(m.kd, Some(Rgb::splat(0.5)));
    assert_eq!(m.ke, Some(Rgb::new(2.0, 3.0, 4.0)));
    assert_eq!(
        (m.ns, m.ni, m.d, m.illum),
        (Some(96.0), Some(1.45), Some(0.75), Some(7))
    );
    assert_eq!(m.tf, Some(Rgb::new(0.9, 0.8, 0.7)));
    assert_eq!(m.map_kd.as_deref(), Some("tex.png"));
}

#[test]
fn illum_0_is_unlit_colour_and_1_has_no_highlight() {
    let (m, _) = material(&format!("{BASE}illum 0\n"));
    assert_eq!(m.emission, Rgb::new(0.5, 0.4, 0.3));
    assert_eq!(m.diffuse, Texture::Constant(Rgb::BLACK));
    assert_eq!((m.ambient, m.specular), (Some(Rgb::BLACK), Rgb::BLACK));
    let (m, _) = material(&format!("{BASE}illum 1\n"));
    assert_eq!(m.specular, Rgb::BLACK);
    assert_eq!(m.ambient, Some(Rgb::new(0.1, 0.2, 0.3)));
    assert_eq!(m.diffuse, Texture::Constant(Rgb::new(0.5, 0.4, 0.3)));
}

#[test]
fn illum_2_is_phong_with_ks_and_ns() {
    let (m, w) = material(&format!("{BASE}illum 2\n"));
    assert_eq!((m.specular, m.shininess), (Rgb::splat(0.6), 50.0));
    assert!(m.reflective.is_black() && m.transparent.is_black() && w.is_empty());
}

#[test]
fn illum_3_and_5_reflect_by_ks_without_and_with_fresnel() {
    let (m, _) = material(&format!("{BASE}illum 3\n"));
    assert_eq!(
        (m.reflective, m.fresnel),
        (Rgb::splat(0.6), Some(Fresnel::None))
    );
    assert!(m.transparent.is_black());
    let (m, _) = material(&format!("{BASE}illum 5\n"));
    assert_eq!(
        (m.reflective, m.fresnel),
        (Rgb::splat(0.6), Some(Fresnel::Schlick))
    );
    // 8 has no reflection maps to use in whitted, so it ray-traces like 3.
    assert_eq!(
        material(&format!("{BASE}illum 8\n")).0,
        material(&format!("{BASE}illum 3\n")).0
    );
}

#[test]
fn illum_6_and_7_refract_with_index_ni_and_weight_one_minus_ks_times_tf() {
    let src = format!("{BASE}Ni 1.33\nTf 0.5 1 1\nillum 6\n");
    let (m, _) = material(&src);
    assert_eq!(m.ior, 1.33);
    assert_eq!(m.reflective, Rgb::splat(0.6));
    let t = (Rgb::WHITE - Rgb::splat(0.6)) * Rgb::new(0.5, 1.0, 1.0);
    assert_eq!(m.transparent, t);
    assert_eq!(m.fresnel, Some(Fresnel::None));
    let (m, _) = material(&src.replace("illum 6", "illum 7"));
    assert_eq!((m.transparent, m.fresnel), (t, Some(Fresnel::Exact)));
}

#[test]
fn dissolve_lets_one_minus_d_through_unbent_and_glass_keeps_its_highlight() {
    let (m, _) = material(&format!("{BASE}d 0.25\nillum 2\n"));
    assert_eq!(m.transparent, Rgb::splat(0.75));
    assert_eq!(m.ior, 1.0);
    assert_eq!(m.diffuse, Texture::Constant(Rgb::new(0.5, 0.4, 0.3) * 0.25));
    assert_eq!(m.specular, Rgb::splat(0.6) * 0.25);
    // Tr is the complement of d.
    assert_eq!(material(&format!("{BASE}Tr 0.75\nillum 2\n")).0, m);
    // illum 4 is "glass": dissolved diffuse, but highlight and reflection at full strength.
    let (g, _) = material(&format!("{BASE}d 0.25\nillum 4\n"));
    assert_eq!(
        (g.specular, g.reflective, g.transparent),
        (Rgb::splat(0.6), Rgb::splat(0.6), Rgb::splat(0.75))
    );
}

#[test]
fn map_kd_keeps_kd_as_the_tint_and_records_where_the_file_was_named() {
    // The picture itself is loaded by the scene builder (tests/textures.rs); the MTL material
    // carries Kd as the tint, white when only the map is given.
    let src = format!("{BASE}map_Kd -s 1 1 1 wood.png\n");
    let (m, w) = material(&src);
    assert_eq!(m.diffuse, Texture::Constant(Rgb::new(0.5, 0.4, 0.3)));
    assert!(w.is_empty(), "{w:?}");
    let (path, at) = one(&src).map_kd_at.unwrap();
    assert_eq!(path, Path::new("t.mtl"));
    assert_eq!((at.line, at.column, at.width), (6, 17, 8));
    let (m, _) = material("newmtl m\nmap_Kd wood.png\n");
    assert_eq!(m.diffuse, Texture::Constant(Rgb::WHITE));
}

#[test]
fn faults_name_line_and_column() {
    let e = parse_mtl("newmtl a\nKd 0.5 x 0.5\n", Path::new("t.mtl")).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(2), Some(8)), "{e}");
    let e = parse_mtl("newmtl a\nNs nan\n", Path::new("t.mtl")).unwrap_err();
    assert_eq!(e.line(), Some(2), "{e}");
    let e = parse_mtl("Kd 1 1 1\n", Path::new("t.mtl")).unwrap_err();
    assert!(e.message.contains("before any `newmtl`"), "{e}");
    let e = parse_mtl("newmtl a\n\nillum 12\n", Path::new("t.mtl")).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(3), Some(7)), "{e}");
}

/// A scene file that loads `obj` (written beside it with `mtl`) and a camera looking down −z.
fn scene_with_obj(
    obj: &str,
    mtl: &str,
    object_extra: &str,
) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.obj"), obj).unwrap();
    std::fs::write(dir.path().join("m.mtl"), mtl).unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        format!(
            "version = 1\n[render]\nwidth = 3\nheight = 3\n[camera]\ntype = \"perspective\"\n\
             from = [0.0, 0.0, 5.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 10.0\n\
             [materials.red]\ndiffuse = [1.0, 0.0, 0.0]\n\
             [[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n{object_extra}"
        ),
    )
    .unwrap();
    (dir, scene)
}

const TWO_QUADS: &str =
    "mtllib m.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv 2 -1 0\nv 3 -1 0\nv 3 1 0\n\
                         usemtl lamp\nf 1 2 3 4\nusemtl dull\nf 5 6 7\n";
const LAMP_MTL: &str = "newmtl lamp\nKa 0 0 0\nKd 0 0 0\nKs 0 0 0\nKe 2 3 4\nillum 1\nnewmtl dull\nKd 0.5 0.5 0.5\nillum 1\n";

#[test]
fn obj_faces_take_their_usemtl_material_and_emission_is_seen() {
    let (_dir, scene) = scene_with_obj(TWO_QUADS, LAMP_MTL, "");
    let loaded = whitted_scene::load_file(&scene).unwrap();
    assert!(loaded.material_names.iter().any(|n| n == "m.obj:lamp"));
    let g = &loaded.scene.geometry;
    // The mesh, used by one object, is one top-level primitive (`flatten_single_instances`)
    // whose triangles carry their own materials.
    let prims = &g.root.prims;
    let [whitted_core::Primitive {
        shape: Shape::Mesh(m),
        ..
    }] = prims.as_slice()
    else {
        panic!("not one mesh primitive: {prims:?}")
    };
    assert!(m.face_materials);
    let names: Vec<&str> = g
        .mesh(m.mesh)
        .face_materials
        .iter()
        .map(|f| loaded.material_names[f.0 as usize].as_str())
        .collect();
    assert_eq!(names, ["m.obj:lamp", "m.obj:lamp", "m.obj:dull"]);
    // No lights and no ambient light: the centre pixel sees only the lamp's emission, Ke.
    let out = render(
        &loaded.scene,
        &RenderConfig {
            width: 3,
            height: 3,
            ..loaded.config.clone()
        },
        &|_, _| {},
    );
    assert_eq!(out.image.color[4], Rgb::new(2.0, 3.0, 4.0));
}

#[test]
fn a_material_named_by_the_scene_overrides_the_mtl() {
    let (_dir, scene) = scene_with_obj(TWO_QUADS, LAMP_MTL, "material = \"red\"\n");
    let loaded = whitted_scene::load_file(&scene).unwrap();
    let prims = &loaded.scene.geometry.root.prims;
    let [p] = prims.as_slice() else {
        panic!("not one primitive: {prims:?}")
    };
    assert!(matches!(p.shape, Shape::Mesh(m) if !m.face_materials));
    assert_eq!(loaded.material_names[p.material.0 as usize], "red");
}

#[test]
fn a_bad_mtl_fails_the_scene_with_the_mtl_line() {
    let (_dir, scene) = scene_with_obj(TWO_QUADS, "newmtl lamp\nKe 1 1\n", "");
    let e = whitted_scene::load_file(&scene).unwrap_err().to_string();
    assert!(
        e.contains("m.mtl:2:1") && e.contains("`Ke` expects r g b"),
        "{e}"
    );
}

#[test]
fn a_missing_mtl_is_a_warning_not_a_failure() {
    let (dir, scene) = scene_with_obj(TWO_QUADS, "", "");
    std::fs::remove_file(dir.path().join("m.mtl")).unwrap();
    let loaded = whitted_scene::load_file(&scene).unwrap();
    assert_eq!(loaded.warnings.len(), 1);
    assert!(loaded.warnings[0].contains("m.mtl") && loaded.warnings[0].contains("not found"));
}

#[test]
fn the_sphere_cornell_box_gets_its_mirror_and_glass() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/cornell_sphere.toml");
    let loaded = whitted_scene::load_file(&scene).unwrap();
    let find = |name: &str| {
        let i = loaded
            .material_names
            .iter()
            .position(|n| n.ends_with(name))
            .unwrap();
        loaded.scene.materials[i].clone()
    };
    let mirror = find(":leftSphere");
    assert_eq!(
        (mirror.reflective, mirror.fresnel),
        (Rgb::splat(0.95), Some(Fresnel::Schlick))
    );
    let glass = find(":rightSphere");
    assert_eq!((glass.ior, glass.fresnel), (2.5, Some(Fresnel::Exact)));
    assert!((glass.transparent.r - 0.7 * 0.1).abs() < 1e-6);
    assert_eq!(find(":light").emission, Rgb::splat(10.0));
}
