//! The 6.837 course scene parser: every keyword of the suite's `FORMAT.md` with the course's
//! defaults and quirks, and the errors for malformed files (file, line, column, what was
//! expected). Geometry is checked by what rays hit, not by how the scene stores it.

use std::path::{Path, PathBuf};
use whitted_core::*;
use whitted_scene::mit6837::{load_file, load_str};
use whitted_scene::{LoadError, LoadedScene};

const CAMERA: &str = "OrthographicCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 size 5 }";
const ONE_MATERIAL: &str = "Materials { numMaterials 1 Material { diffuseColor 1 0 0 } }";

fn parse(src: &str) -> LoadedScene {
    load_str(src, Path::new("test.txt")).unwrap_or_else(|e| panic!("{e}"))
}

/// A scene with the standard camera and one material around `group_body`.
fn with_group(group_body: &str) -> LoadedScene {
    parse(&format!(
        "{CAMERA}\n{ONE_MATERIAL}\nGroup {{ {group_body} }}"
    ))
}

fn parse_err(src: &str) -> LoadError {
    match load_str(src, Path::new("test.txt")) {
        Ok(_) => panic!("expected an error for:\n{src}"),
        Err(e) => e,
    }
}

/// Asserts an error's line, column and message.
fn check_err(src: &str, line: usize, column: usize, message: &str) {
    let e = parse_err(src);
    assert_eq!(e.message, message, "{e}");
    assert_eq!((e.line(), e.column()), (Some(line), Some(column)), "{e}");
    assert!(
        e.to_string()
            .starts_with(&format!("test.txt:{line}:{column}: ")),
        "{e}"
    );
}

/// Where a ray first hits, and with which material.
fn hit(s: &LoadedScene, origin: [f32; 3], dir: [f32; 3]) -> Option<(Vec3, MaterialId)> {
    let ray = Ray::new(Vec3::from(origin), Vec3::from(dir));
    let h = s.scene.geometry.intersect(&ray)?;
    let si = s.scene.geometry.interaction(&ray, &h);
    Some((si.p, si.material))
}

fn close(a: Vec3, b: [f32; 3]) -> bool {
    (a - Vec3::from(b)).length() < 1e-4
}

#[test]
fn orthographic_camera() {
    let s = with_group("numObjects 0");
    let Camera::Orthographic { frame, size } = s.scene.camera else {
        panic!("{:?}", s.scene.camera)
    };
    assert_eq!(size, 5.0);
    assert_eq!(frame.origin, Vec3::new(0.0, 0.0, 10.0));
    assert_eq!(frame.forward, -Vec3::Z);
    assert_eq!(frame.up, Vec3::Y);
}

#[test]
fn perspective_camera_angle_is_the_full_field_of_view_and_the_last_camera_wins() {
    let s = parse(&format!(
        "{CAMERA}\nPerspectiveCamera {{ center 0 1 5 direction 0 0 -2 up 0 1 0 angle 30 }}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"
    ));
    let Camera::Perspective {
        frame,
        tan_half_fov,
    } = s.scene.camera
    else {
        panic!("{:?}", s.scene.camera)
    };
    assert!((tan_half_fov - 15f32.to_radians().tan()).abs() < 1e-6);
    assert_eq!(frame.origin, Vec3::new(0.0, 1.0, 5.0));
    assert_eq!(frame.forward, -Vec3::Z);
}

#[test]
fn background_defaults_and_fields() {
    let lights = "Lights { numLights 1 DirectionalLight { direction 0 -1 0 color 1 1 1 } }";
    let s = parse(&format!(
        "{CAMERA}\n{lights}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"
    ));
    assert_eq!(s.scene.background, Rgb::splat(0.5));
    assert_eq!(s.scene.ambient, Rgb::BLACK);
    let s = parse(&format!(
        "{CAMERA}\n{lights}\nBackground {{ ambientLight 0.1 0.2 0.3 color 0 0 1 }}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"
    ));
    assert_eq!(s.scene.background, Rgb::new(0.0, 0.0, 1.0));
    assert_eq!(s.scene.ambient, Rgb::new(0.1, 0.2, 0.3));
}

#[test]
fn without_lights_the_ambient_light_is_white() {
    let s = parse(&format!(
        "{CAMERA}\nBackground {{ color 0 0 0 ambientLight 0.1 0.1 0.1 }}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"
    ));
    assert_eq!(s.scene.ambient, Rgb::WHITE);
    let s = parse(&format!(
        "{CAMERA}\nLights {{ numLights 0 }}\nBackground {{ ambientLight 0.1 0.1 0.1 }}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"
    ));
    assert_eq!(s.scene.ambient, Rgb::WHITE);
}

#[test]
fn directional_and_point_lights() {
    let s = parse(&format!(
        "{CAMERA}\nLights {{ numLights 3\n DirectionalLight {{ direction 0 -2 0 color 0.5 0.6 0.7 }}\n PointLight {{ position 1 2 3 color 1 1 1 }}\n PointLight {{ position 0 0 0 color 1 0 0 attenuation 0 0.2 0.5 }} }}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"
    ));
    assert_eq!(
        s.scene.lights[0],
        Light::Directional(DirectionalLight {
            direction: -Vec3::Y,
            color: Rgb::new(0.5, 0.6, 0.7)
        })
    );
    assert_eq!(
        s.scene.lights[1],
        Light::Point(PointLight {
            position: Vec3::new(1.0, 2.0, 3.0),
            color: Rgb::WHITE,
            attenuation: Attenuation::NONE
        })
    );
    let Light::Point(p) = &s.scene.lights[2] else {
        panic!()
    };
    assert_eq!(
        (
            p.attenuation.constant,
            p.attenuation.linear,
            p.attenuation.quadratic
        ),
        (0.0, 0.2, 0.5)
    );
}

#[test]
fn phong_material_defaults_and_every_field() {
    let s = parse(&format!(
        "{CAMERA}\nMaterials {{ numMaterials 2\n PhongMaterial {{ }}\n PhongMaterial {{ indexOfRefraction 1.5 transparentColor 0.1 0.2 0.3 reflectiveColor 0.4 0.5 0.6 exponent 20 specularColor 1 1 0 diffuseColor 0 1 0 }} }}\nGroup {{ numObjects 0 }}"
    ));
    let d = &s.scene.materials[0];
    assert_eq!(d.diffuse, Texture::Constant(Rgb::WHITE));
    assert_eq!(
        (d.specular, d.shininess, d.reflective, d.transparent, d.ior),
        (Rgb::BLACK, 1.0, Rgb::BLACK, Rgb::BLACK, 1.0)
    );
    assert_eq!(d.specular_model, SpecularModel::BlinnUngated);
    let m = &s.scene.materials[1];
    assert_eq!(m.diffuse, Texture::Constant(Rgb::new(0.0, 1.0, 0.0)));
    assert_eq!(m.specular, Rgb::new(1.0, 1.0, 0.0));
    assert_eq!(m.shininess, 20.0);
    assert_eq!(m.reflective, Rgb::new(0.4, 0.5, 0.6));
    assert_eq!(m.transparent, Rgb::new(0.1, 0.2, 0.3));
    assert_eq!(m.ior, 1.5);
}

#[test]
fn procedural_materials_blend_earlier_materials_through_their_transform() {
    let s = parse(&format!(
        "{CAMERA}\nMaterials {{ numMaterials 6\n Material {{ diffuseColor 1 0 0 reflectiveColor 0.5 0.5 0.5 }}\n Material {{ diffuseColor 0 0 1 transparentColor 0.25 0.25 0.25 }}\n Checkerboard {{ Transform {{ UniformScale 2 }} materialIndex 0 materialIndex 1 }}\n Noise {{ materialIndex 0 materialIndex 1 octaves 3 }}\n Marble {{ materialIndex 1 materialIndex 0 octaves 4 frequency 2 amplitude 3 }}\n Wood {{ Transform {{ Translate 0 1 0 }} materialIndex 2 materialIndex 3 octaves 2 frequency 6 amplitude 0.5 }} }}\nGroup {{ numObjects 0 }}"
    ));
    let mix = |i: usize| s.scene.materials[i].mix.expect("a mix");
    let c = mix(2);
    assert_eq!(c.pattern, SolidPattern::Checkerboard);
    assert_eq!((c.a, c.b), (MaterialId(0), MaterialId(1)));
    // UniformScale 2 maps the world point 0.25 to texture point 0.5.
    assert!(close(
        c.texture_from_world.point(Vec3::splat(0.25)),
        [0.5; 3]
    ));
    assert_eq!(mix(3).pattern, SolidPattern::Noise { octaves: 3 });
    assert_eq!(
        mix(4).pattern,
        SolidPattern::Marble {
            octaves: 4,
            frequency: 2.0,
            amplitude: 3.0
        }
    );
    // The course weights the *first* listed material (here 1, blue) by the pattern's
    // (1 + sin(...)) / 2, which is the weight of `b`.
    assert_eq!((mix(4).a, mix(4).b), (MaterialId(0), MaterialId(1)));
    for p in [Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.7, -0.4, 1.3)] {
        let t = mix(4).pattern.eval(p);
        let m = s.scene.material_at(MaterialId(4), [0.0; 2], p);
        let d = m.diffuse.eval([0.0; 2], p);
        assert!(
            (d.b - t).abs() < 1e-6 && (d.r - (1.0 - t)).abs() < 1e-6,
            "{d:?} at t = {t}"
        );
    }
    // The course's Wood is its Marble formula (stripes along x), through its own transform.
    let w = mix(5);
    assert_eq!(
        w.pattern,
        SolidPattern::Marble {
            octaves: 2,
            frequency: 6.0,
            amplitude: 0.5
        }
    );
    assert!(close(
        w.texture_from_world.point(Vec3::ZERO),
        [0.0, 1.0, 0.0]
    ));
    // A checkerboard shades with one whole material per cell.
    let red = s
        .scene
        .material_at(MaterialId(2), [0.0; 2], Vec3::splat(0.25));
    assert_eq!(
        red.diffuse.eval([0.0; 2], Vec3::ZERO),
        Rgb::new(1.0, 0.0, 0.0)
    );
    let blue = s
        .scene
        .material_at(MaterialId(2), [0.0; 2], Vec3::new(0.75, 0.25, 0.25));
    assert_eq!(
        blue.diffuse.eval([0.0; 2], Vec3::ZERO),
        Rgb::new(0.0, 0.0, 1.0)
    );
    // The course's procedural materials blend the local shading only: the mix neither reflects
    // nor refracts although material 0 reflects and material 1 is transparent, in a cell
    // (t = 0 or 1) and in a noise blend (0 < t < 1) alike.
    assert!(c.shading_only && mix(3).shading_only && w.shading_only);
    for (id, p) in [
        (2, Vec3::splat(0.25)),
        (2, Vec3::new(0.75, 0.25, 0.25)),
        (3, Vec3::new(0.3, 0.7, 0.1)),
    ] {
        let m = s.scene.material_at(MaterialId(id), [0.0; 2], p);
        assert_eq!(
            (m.reflective, m.transparent),
            (Rgb::BLACK, Rgb::BLACK),
            "material {id} at {p}"
        );
    }
    assert_eq!(s.scene.materials[0].reflective, Rgb::splat(0.5));
    assert_eq!(s.scene.materials[1].transparent, Rgb::splat(0.25));
}

#[test]
fn spheres_planes_and_triangles() {
    let s = with_group(
        "numObjects 3 MaterialIndex 0\n Sphere { center 0 0 0 radius 1 }\n Plane { normal 0 2 0 offset -3 }\n Triangle { vertex0 4 0 0 vertex1 6 0 0 vertex2 4 2 0 }",
    );
    let (p, _) = hit(&s, [0.0, 0.0, 10.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [0.0, 0.0, 1.0]), "{p}");
    // The plane's normal is normalised; offset is the distance along it.
    let (p, _) = hit(&s, [10.0, 5.0, 0.0], [0.0, -1.0, 0.0]).unwrap();
    assert!(close(p, [10.0, -3.0, 0.0]), "{p}");
    let (p, _) = hit(&s, [4.5, 0.5, 10.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [4.5, 0.5, 0.0]), "{p}");
    assert!(hit(&s, [5.9, 1.9, 10.0], [0.0, 0.0, -1.0]).is_none());
}

#[test]
fn material_index_holds_across_nesting_and_does_not_count_as_an_object() {
    let s = parse(&format!(
        "{CAMERA}\nMaterials {{ numMaterials 2 Material {{ }} Material {{ }} }}\nGroup {{ numObjects 3\n MaterialIndex 0\n Group {{ numObjects 1 MaterialIndex 1 Sphere {{ center 0 0 0 radius 1 }} }}\n Sphere {{ center 5 0 0 radius 1 }}\n Transform {{ Translate 10 0 0 Group {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0 0 radius 1 }} }} }} }}"
    ));
    assert_eq!(
        hit(&s, [0.0, 0.0, 10.0], [0.0, 0.0, -1.0]).unwrap().1,
        MaterialId(1)
    );
    // The nested Group's MaterialIndex 1 still holds after it closed.
    assert_eq!(
        hit(&s, [5.0, 0.0, 10.0], [0.0, 0.0, -1.0]).unwrap().1,
        MaterialId(1)
    );
    assert_eq!(
        hit(&s, [10.0, 0.0, 10.0], [0.0, 0.0, -1.0]).unwrap().1,
        MaterialId(0)
    );
}

#[test]
fn transform_ops_and_their_order() {
    // The first op listed acts last: the unit sphere is scaled by 2, then moved by 5 in x.
    let s = with_group(
        "numObjects 1 MaterialIndex 0 Transform { Translate 5 0 0 Scale 2 2 2 Sphere { center 0 0 0 radius 1 } }",
    );
    let (p, _) = hit(&s, [5.0, 0.0, 10.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [5.0, 0.0, 2.0]), "{p}");
    assert!(hit(&s, [6.5, 0.0, 10.0], [0.0, 0.0, -1.0]).is_some());
    let rotations = [
        ("XRotate 90", [0.0, 0.0, 1.0]),
        ("YRotate 90", [0.0, 0.0, -1.0]),
        ("ZRotate 90", [0.0, 1.0, 0.0]),
        ("Rotate { 0 0 1 90 }", [0.0, 1.0, 0.0]),
    ];
    // A small sphere at x = 3 (or y = 3 for XRotate) lands where the rotation takes it.
    for (op, axis) in rotations {
        let start = if op.starts_with('X') {
            "0 3 0"
        } else {
            "3 0 0"
        };
        let s = with_group(&format!(
            "numObjects 1 MaterialIndex 0 Transform {{ {op} Sphere {{ center {start} radius 0.5 }} }}"
        ));
        let target = Vec3::from(axis) * 3.0;
        let origin =
            target + Vec3::new(0.0, 0.0, 0.0) + Vec3::new(0.3, 0.2, 0.1).normalize() * 10.0;
        let dir = (target - origin).normalize();
        let (p, _) = hit(&s, origin.to_array(), dir.to_array())
            .unwrap_or_else(|| panic!("{op}: nothing at {target}"));
        assert!(
            (p - target).length() < 0.51,
            "{op}: hit {p}, expected near {target}"
        );
    }
    let s = with_group(
        "numObjects 1 MaterialIndex 0 Transform { UniformScale 3 Sphere { center 0 0 0 radius 1 } }",
    );
    let (p, _) = hit(&s, [0.0, 0.0, 10.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [0.0, 0.0, 3.0]), "{p}");
}

#[test]
fn matrix_is_read_row_by_row_and_multiplied_on_the_left() {
    // Translate 1 0 0 then a file matrix translating by 10 in y: the matrix acts last.
    let s = with_group(
        "numObjects 1 MaterialIndex 0 Transform { Scale 2 2 2 Matrix { 1 0 0 0  0 1 0 10  0 0 1 0  0 0 0 1 } Sphere { center 0 0 0 radius 1 } }",
    );
    // Scale first (the Matrix multiplied on the left acts after it): centre at (0, 10, 0), radius 2.
    let (p, _) = hit(&s, [0.0, 10.0, 10.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [0.0, 10.0, 2.0]), "{p}");
}

#[test]
fn nested_transforms_compose() {
    let s = with_group(
        "numObjects 1 MaterialIndex 0 Transform { Translate 0 0 -4 Transform { Translate 3 0 0 Triangle { vertex0 0 0 0 vertex1 1 0 0 vertex2 0 1 0 } } }",
    );
    let (p, _) = hit(&s, [3.2, 0.2, 10.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [3.2, 0.2, -4.0]), "{p}");
}

fn mesh_dir(obj: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tri.obj"), obj).unwrap();
    let scene = dir.path().join("scene.txt");
    std::fs::write(
        &scene,
        format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1\n MaterialIndex 0\n TriangleMesh {{ obj_file tri.obj }}\n}}\n"),
    )
    .unwrap();
    (dir, scene)
}

#[test]
fn triangle_mesh_is_read_next_to_the_scene_with_the_course_reader() {
    let (_dir, scene) = mesh_dir("# a comment\nv 0 0 0\nv 1 0 0\nvn 0 0 1\nv 0 1 0\nf 1 2 3\n");
    let s = load_file(&scene).unwrap_or_else(|e| panic!("{e}"));
    let (p, m) = hit(&s, [0.2, 0.2, 5.0], [0.0, 0.0, -1.0]).unwrap();
    assert!(close(p, [0.2, 0.2, 0.0]) && m == MaterialId(0));
    // `whitted render` reaches the same parser through the extension.
    assert!(whitted_scene::load_file(&scene).is_ok());
}

#[test]
fn a_mesh_under_one_transform_is_moved_into_world_space_and_a_shared_one_stays_instanced() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let once = "Transform { Translate 3 0 -4 TriangleMesh { obj_file tri.obj } }";
    let twice =
        format!("{once} Transform {{ Translate -3 0 0 TriangleMesh {{ obj_file tri.obj }} }}");
    for (n, objects) in [(1, once.to_string()), (2, twice)] {
        let scene = dir.path().join(format!("scene{n}.txt"));
        std::fs::write(
            &scene,
            format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects {n}\n MaterialIndex 0\n {objects}\n}}\n"),
        )
        .unwrap();
        let s = load_file(&scene).unwrap_or_else(|e| panic!("{e}"));
        let shapes: Vec<&Shape> = s
            .scene
            .geometry
            .root
            .prims
            .iter()
            .map(|p| &p.shape)
            .collect();
        match n {
            1 => assert!(matches!(shapes[..], [Shape::Mesh(_)]), "{shapes:?}"),
            _ => assert!(
                shapes.iter().all(|s| matches!(s, Shape::Instance(_))),
                "{shapes:?}"
            ),
        }
        // Either way the triangle is where its transform puts it.
        let (p, m) = hit(&s, [3.2, 0.2, 10.0], [0.0, 0.0, -1.0]).unwrap();
        assert!(close(p, [3.2, 0.2, -4.0]) && m == MaterialId(0), "{p}");
    }
}

#[test]
fn mesh_errors_name_the_mesh_file_and_line() {
    let (_dir, scene) = mesh_dir("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    let e = load_file(&scene).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(5), Some(26)), "{e}");
    assert!(e.message.starts_with("cannot load mesh `tri.obj`: "), "{e}");
    assert!(e.message.ends_with("tri.obj:4:1: face [1, 2, 4] refers to a vertex that does not exist; expected indices from 1 to 3"), "{e}");
    let (_dir, scene) = mesh_dir("v 0 0 0\nv 1 0 0\nv 0 1 0 7\nf 1 2 3\n");
    let e = load_file(&scene).unwrap_err();
    assert!(
        e.message
            .ends_with("tri.obj:3:1: a vertex needs exactly 3 coordinates (`v x y z`), found 4"),
        "{e}"
    );
    let (_dir, scene) = mesh_dir("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n");
    let e = load_file(&scene).unwrap_err();
    assert!(e.message.ends_with("tri.obj:5:1: a face needs exactly 3 vertex indices (`f i j k`; the course reads triangles only), found 4"), "{e}");
    let (_dir, scene) = mesh_dir("v 0 0 x\n");
    let e = load_file(&scene).unwrap_err();
    assert!(
        e.message
            .ends_with("tri.obj:1:7: expected a number (vertex coordinate), found `x`"),
        "{e}"
    );
}

#[test]
fn missing_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.txt");
    std::fs::write(
        &scene,
        format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0\n  TriangleMesh {{ obj_file nope.obj }} }}\n"),
    )
    .unwrap();
    let e = load_file(&scene).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(4), Some(27)), "{e}");
    assert!(
        e.message
            .starts_with("mesh file `nope.obj` not found (looked for "),
        "{e}"
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0 TriangleMesh {{ obj_file mesh.ply }} }}"),
        3,
        62,
        "mesh file `mesh.ply` must be a Wavefront `.obj` file",
    );
}

#[test]
fn unbalanced_braces() {
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0\n Sphere {{ center 0 0 0 radius 1 }}\n"),
        4,
        34,
        "unexpected end of file; expected `}` to close the Group block",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 0 }}\n}}"),
        4,
        1,
        "unknown keyword `}` at the top level; expected one of: OrthographicCamera, PerspectiveCamera, Background, Lights, Materials, Group",
    );
    check_err(
        "OrthographicCamera center 0 0 10",
        1,
        20,
        "expected `{` to open the OrthographicCamera block, found `center`",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 0 0 radius 1 }}"),
        3,
        70,
        "unexpected end of file; expected `}` to close the Group block",
    );
}

#[test]
fn wrong_counts() {
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 2 MaterialIndex 0\n Sphere {{ center 0 0 0 radius 1 }}\n}}"),
        5,
        1,
        "the Group ends after 1 objects, but numObjects is 2",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0\n Sphere {{ center 0 0 0 radius 1 }}\n Sphere {{ center 0 0 0 radius 1 }} }}"),
        5,
        2,
        "expected `}` to close the Group after numObjects 1 objects, found `Sphere`",
    );
    check_err(
        &format!("{CAMERA}\nLights {{ numLights 2\n DirectionalLight {{ direction 0 -1 0 color 1 1 1 }}\n}}"),
        4,
        1,
        "the Lights block ends after 1 lights, but numLights is 2",
    );
    check_err(
        &format!("{CAMERA}\nMaterials {{ numMaterials 1\n Material {{ }}\n Material {{ }} }}"),
        4,
        2,
        "expected `}` to close the Materials block after numMaterials 1 materials, found `Material`",
    );
    check_err(
        "Materials { numMaterials 2 Material { } }",
        1,
        41,
        "the Materials block ends after 1 materials, but numMaterials is 2",
    );
    check_err(
        "Lights { numLights -1 }",
        1,
        20,
        "expected a count between 0 and 16777216 (numLights), found -1",
    );
}

#[test]
fn non_numbers() {
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0 Sphere {{ center 0 zero 0 radius 1 }} }}"),
        3,
        56,
        "expected a number (y of center), found `zero`",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1.5 }}"),
        3,
        20,
        "expected an integer (numObjects), found `1.5`",
    );
    check_err(
        "PerspectiveCamera { center 0 0 0 direction 0 0 -1 up 0 1 0 angle nan }",
        1,
        66,
        "expected a number (angle), found `nan`",
    );
    check_err(
        "Background { color 1 1 }",
        1,
        24,
        "expected a number (blue of the background color), found `}`",
    );
}

#[test]
fn unknown_keywords() {
    check_err(
        "Camera { }",
        1,
        1,
        "unknown keyword `Camera` at the top level; expected one of: OrthographicCamera, PerspectiveCamera, Background, Lights, Materials, Group",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0 Cube {{ }} }}"),
        3,
        38,
        "unknown object `Cube`; expected one of: Group, Sphere, Plane, Triangle, TriangleMesh, Transform",
    );
    check_err(
        "Materials { numMaterials 1 PhongMaterial { shininess 3 } }",
        1,
        44,
        "unknown field `shininess` in the PhongMaterial block; expected diffuseColor, specularColor, exponent, reflectiveColor, transparentColor, indexOfRefraction or `}`",
    );
    check_err(
        "Materials { numMaterials 1 Glass { } }",
        1,
        28,
        "unknown material `Glass`; expected PhongMaterial, Material, Checkerboard, Noise, Marble or Wood",
    );
    check_err(
        "Lights { numLights 1 SpotLight { } }",
        1,
        22,
        "unknown light `SpotLight`; expected DirectionalLight or PointLight",
    );
    check_err(
        "Background { colour 1 1 1 }",
        1,
        14,
        "unknown field `colour` in the Background block; expected `color`, `ambientLight` or `}`",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0 Transform {{ Shear 1 Sphere {{ center 0 0 0 radius 1 }} }} }}"),
        3,
        50,
        "unknown object `Shear`; expected one of: Group, Sphere, Plane, Triangle, TriangleMesh, Transform",
    );
    check_err(
        "OrthographicCamera { centre 0 0 10 direction 0 0 -1 up 0 1 0 size 5 }",
        1,
        22,
        "expected `center` in the OrthographicCamera block, found `centre`",
    );
}

#[test]
fn bad_references_and_values() {
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 3 Sphere {{ center 0 0 0 radius 1 }} }}"),
        3,
        36,
        "MaterialIndex 3 does not exist; the Materials block defines 1 (0 to 0)",
    );
    check_err(
        "Materials { numMaterials 2 Material { } Checkerboard { materialIndex 0 materialIndex 1 } }",
        1,
        86,
        "materialIndex 1 must name a material defined before this Checkerboard (0 to 0)",
    );
    check_err(
        &format!(
            "{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 Sphere {{ center 0 0 0 radius 1 }} }}"
        ),
        3,
        22,
        "this object comes before any `MaterialIndex`; expected `MaterialIndex k` first",
    );
    check_err(
        &format!("{CAMERA}\n{ONE_MATERIAL}\nGroup {{ numObjects 1 MaterialIndex 0 Transform {{ Scale 1 0 1 Sphere {{ center 0 0 0 radius 1 }} }} }}"),
        3,
        50,
        "this Scale is singular (a zero scale, a zero axis or a non-invertible matrix); expected an invertible transform",
    );
    check_err(
        "OrthographicCamera { center 0 0 10 direction 0 1 0 up 0 1 0 size 5 }",
        1,
        36,
        "the camera direction is zero or parallel to `up`; expected them to span a plane",
    );
}

#[test]
fn a_scene_needs_a_camera_and_a_group() {
    let e = parse_err(&format!("{ONE_MATERIAL}\nGroup {{ numObjects 0 }}"));
    assert_eq!(
        e.message,
        "the scene has no camera; expected an OrthographicCamera or PerspectiveCamera block"
    );
    let e = parse_err(CAMERA);
    assert_eq!(
        e.message,
        "the scene has no Group; expected a top-level `Group { numObjects N ... }`"
    );
}

#[test]
fn every_suite_scene_parses() {
    let suite = std::env::var("WHITTED_MIT6837_SUITE").map_or_else(
        |_| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/suites/mit6837"),
        PathBuf::from,
    );
    let mut n = 0;
    for a in 1..=8 {
        let dir = suite.join(format!("scenes/a{a}"));
        let entries = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}; set WHITTED_MIT6837_SUITE", dir.display()));
        for entry in entries {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with("scene") && name.ends_with(".txt") {
                load_file(&path).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
    }
    // The course's 96 scene files (the spline8_*.txt files are curve-editor input, not scenes).
    assert_eq!(n, 96);
}
