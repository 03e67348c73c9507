//! Image textures through scene files: a textured quad seen head-on reproduces its picture,
//! options are read, MTL `map_Kd` loads, and missing or corrupt pictures are errors at the line
//! that named them.

use std::path::{Path, PathBuf};
use whitted_core::texture::image::srgb8_table;
use whitted_core::{render, Rgb, TexFilter, Texture, Wrap};
use whitted_scene::{load_file, load_str};

/// An 8×8 PNG whose texel (i, j) has codes (32·i, 32·j, 200), row 0 at the top.
fn write_ramp_png(dir: &Path, name: &str) -> PathBuf {
    let mut bytes = Vec::new();
    for j in 0..8u8 {
        for i in 0..8u8 {
            bytes.extend_from_slice(&[32 * i, 32 * j, 200]);
        }
    }
    let path = dir.join(name);
    image::RgbImage::from_raw(8, 8, bytes)
        .unwrap()
        .save(&path)
        .unwrap();
    path
}

/// A unit-ambient, light-free scene: an orthographic camera looking down −z at a 2×2 quad with
/// uvs (0,0)–(1,1), so each of the 8×8 pixels sees the centre of one texel.
fn quad_scene(texture: &str) -> String {
    format!(
        r#"version = 1
[render]
width = 8
height = 8
ambient = 1
[camera]
type = "orthographic"
from = [0, 0, 5]
look_at = [0, 0, 0]
size = 2
[materials.tex]
diffuse = {texture}
[[objects]]
type = "mesh"
material = "tex"
positions = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
indices = [[0, 1, 2], [0, 2, 3]]
"#
    )
}

#[test]
fn a_textured_quad_seen_head_on_reproduces_the_picture() {
    let dir = tempfile::tempdir().unwrap();
    write_ramp_png(dir.path(), "ramp.png");
    let scene_path = dir.path().join("quad.toml");
    let table = srgb8_table();
    for filter in ["nearest", "bilinear", "trilinear"] {
        let src = quad_scene(&format!(
            r#"{{ image = {{ file = "ramp.png", filter = "{filter}" }} }}"#
        ));
        let loaded = load_str(&src, &scene_path).unwrap();
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        let out = render(&loaded.scene, &loaded.config, &|_, _| {});
        for y in 0..8 {
            for x in 0..8 {
                let got = out.image.color[y * 8 + x];
                let want = Rgb::new(table[32 * x], table[32 * y], table[200]);
                let err = (got.r - want.r)
                    .abs()
                    .max((got.g - want.g).abs())
                    .max((got.b - want.b).abs());
                assert!(err < 1e-5, "{filter} pixel ({x}, {y}): {got:?} vs {want:?}");
            }
        }
    }
}

#[test]
fn uv_scale_offset_and_wrap_move_the_picture() {
    let dir = tempfile::tempdir().unwrap();
    write_ramp_png(dir.path(), "ramp.png");
    let scene_path = dir.path().join("quad.toml");
    let table = srgb8_table();
    // Scale 2 with repeat: the picture twice across, so pixel x reads texel (2x + ½ − ½) mod 8,
    // i.e. pixel 0 sits between texels 0 and 1 — use nearest to read one texel exactly.
    let src = quad_scene(
        r#"{ image = { file = "ramp.png", filter = "nearest", scale = [2, 1], offset = [0.0625, 0], wrap = "repeat" } }"#,
    );
    let loaded = load_str(&src, &scene_path).unwrap();
    let out = render(&loaded.scene, &loaded.config, &|_, _| {});
    for x in 0..8 {
        // u' = 2·(x + ½)/8 + 1/16 → texel ⌊8u'⌋ mod 8 = (2x + 1 + ½ rounded down) mod 8.
        let texel = (2 * x + 1) % 8;
        let got = out.image.color[x].r;
        assert_eq!(got, table[32 * texel], "pixel {x}");
    }
    // Clamp: beyond u = 1 the last column repeats.
    let src = quad_scene(
        r#"{ image = { file = "ramp.png", filter = "nearest", scale = 2, wrap = "clamp" } }"#,
    );
    let loaded = load_str(&src, &scene_path).unwrap();
    let Texture::Image(t) = &loaded.scene.materials[0].diffuse else {
        panic!("not an image texture");
    };
    assert_eq!((t.wrap, t.filter), (Wrap::Clamp, TexFilter::Nearest));
    let out = render(&loaded.scene, &loaded.config, &|_, _| {});
    assert_eq!(out.image.color[7].r, table[32 * 7]);
    assert_eq!(out.image.color[5].r, table[32 * 7]);
    assert_eq!(out.image.color[1].r, table[32 * 3]);
}

#[test]
fn the_same_picture_is_loaded_once_for_every_material_using_it() {
    let dir = tempfile::tempdir().unwrap();
    write_ramp_png(dir.path(), "ramp.png");
    let mut src = quad_scene(r#"{ image = { file = "ramp.png" } }"#);
    src.push_str("[materials.again]\ndiffuse = { image = { file = \"ramp.png\", scale = 3 } }\n");
    let loaded = load_str(&src, &dir.path().join("s.toml")).unwrap();
    assert_eq!(loaded.scene.images.len(), 1);
}

#[test]
fn a_missing_or_corrupt_texture_is_an_error_at_its_file_name() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("s.toml");
    let src = quad_scene(r#"{ image = { file = "nowhere/earth.png" } }"#);
    let e = load_str(&src, &scene_path).unwrap_err();
    let line = src.lines().position(|l| l.contains("earth.png")).unwrap() + 1;
    let column = src
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("\"nowhere")
        .unwrap()
        + 1;
    assert_eq!((e.line(), e.column()), (Some(line), Some(column)), "{e}");
    assert!(
        e.message.contains("nowhere/earth.png") && e.message.contains("cannot read"),
        "{e}"
    );
    std::fs::write(
        dir.path().join("broken.png"),
        b"\x89PNG\r\n\x1a\nxxxxxxxxxxxxxxxx",
    )
    .unwrap();
    let src = quad_scene(r#"{ image = { file = "broken.png" } }"#);
    let e = load_str(&src, &scene_path).unwrap_err();
    assert_eq!(e.line(), Some(line), "{e}");
    assert!(
        e.message.contains("broken.png") && e.message.contains("decode"),
        "{e}"
    );
    let src = quad_scene(r#"{ image = { file = "broken.png", wrap = "tile" } }"#);
    write_ramp_png(dir.path(), "broken.png");
    let e = load_str(&src, &scene_path).unwrap_err();
    assert!(e.message.contains("unknown wrap mode `tile`"), "{e}");
}

/// An OBJ quad with uvs using an MTL material whose `map_Kd` is `map`.
fn write_obj_with_map(dir: &Path, map: &str) -> PathBuf {
    std::fs::write(
        dir.join("quad.mtl"),
        format!("newmtl pic\nKd 1 1 1\nmap_Kd {map}\n"),
    )
    .unwrap();
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl pic\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        "version = 1\n[render]\nwidth = 8\nheight = 8\nambient = 1\n[camera]\ntype = \"orthographic\"\nfrom = [0, 0, 5]\nlook_at = [0, 0, 0]\nsize = 2\n[[objects]]\ntype = \"mesh\"\nfile = \"quad.obj\"\n",
    )
    .unwrap();
    scene
}

#[test]
fn mtl_map_kd_loads_the_picture_relative_to_the_mtl_file() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("maps")).unwrap();
    write_ramp_png(&dir.path().join("maps"), "ramp.png");
    let scene = write_obj_with_map(dir.path(), "maps/ramp.png");
    let loaded = load_file(&scene).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let out = render(&loaded.scene, &loaded.config, &|_, _| {});
    let table = srgb8_table();
    // The quad as above: pixel (x, y) shows texel (x, y).
    for (x, y) in [(0usize, 0usize), (3, 5), (7, 7)] {
        let got = out.image.color[y * 8 + x];
        assert!((got.r - table[32 * x]).abs() < 1e-5, "({x}, {y}) {got:?}");
        assert!((got.g - table[32 * y]).abs() < 1e-5, "({x}, {y}) {got:?}");
    }
}

#[test]
fn a_missing_mtl_texture_is_an_error_at_the_map_kd_line() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_obj_with_map(dir.path(), "gone.png");
    let e = load_file(&scene).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("quad.mtl:3:8"), "{text}");
    assert!(text.contains("gone.png"), "{text}");
}
