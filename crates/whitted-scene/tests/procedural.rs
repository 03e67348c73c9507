//! Procedural textures (noise, marble, wood) and textures on colours other than the diffuse one,
//! through scene files: rendered values equal the closed-form patterns, a reflective map makes a
//! mirror only where it is white, a transparent map tints shadows point by point, and bad tables
//! are errors at their line and column.

use whitted_core::texture::perlin::octave_noise;
use whitted_core::{render, Point3, Rgb, Texture};
use whitted_scene::load_str;

/// A light-free scene with unit ambient light: an orthographic camera looking down −z at the
/// square [−1, 1]² of the plane z = 0, 16×16 pixels, so pixel (i, j) sees the point
/// (−1 + (i + ½)/8, 1 − (j + ½)/8, 0) and shows its material's ambient colour there.
fn plane_scene(material: &str) -> String {
    format!(
        r#"version = 1
[render]
width = 16
height = 16
ambient = 1
background = [0.2, 0.4, 0.6]
[camera]
type = "orthographic"
from = [0, 0, 5]
look_at = [0, 0, 0]
up = [0, 1, 0]
size = 2
[materials.m]
{material}
[[objects]]
type = "plane"
material = "m"
point = [0, 0, 0]
normal = [0, 0, 1]
"#
    )
}

fn pixel_point(i: usize, j: usize) -> Point3 {
    Point3::new(
        -1.0 + (i as f32 + 0.5) / 8.0,
        1.0 - (j as f32 + 0.5) / 8.0,
        0.0,
    )
}

fn max_abs(a: Rgb, b: Rgb) -> f32 {
    (a.r - b.r)
        .abs()
        .max((a.g - b.g).abs())
        .max((a.b - b.b).abs())
}

#[test]
fn noise_marble_and_wood_render_their_formulas() {
    let (c0, c1) = (Rgb::new(0.9, 0.8, 0.7), Rgb::new(0.1, 0.2, 0.5));
    let lerp = |t: f32| c0 * (1.0 - t) + c1 * t;
    // The pattern is placed by `transform`: scaled by ½ and moved by (0.3, 0, 0) in the world,
    // so the texture-space point of world point p is (p − (0.3, 0, 0)) · 2.
    let place = "transform = [{ scale = 0.5 }, { translate = [0.3, 0, 0] }]";
    let to_texture = |p: Point3| (p - Point3::new(0.3, 0.0, 0.0)) * 2.0;
    let (f, a) = (5.0f32, 1.5f32);
    type Formula = Box<dyn Fn(Point3) -> f32>;
    let cases: [(&str, Formula); 3] = [
        (
            "noise = { colors = [[0.9, 0.8, 0.7], [0.1, 0.2, 0.5]], octaves = 3",
            Box::new(|q| (octave_noise(q, 3) + 0.5).clamp(0.0, 1.0)),
        ),
        (
            "marble = { colors = [[0.9, 0.8, 0.7], [0.1, 0.2, 0.5]], octaves = 2, frequency = 5, amplitude = 1.5",
            Box::new(move |q| 0.5 + 0.5 * (f * q.x + a * octave_noise(q, 2)).sin()),
        ),
        (
            "wood = { colors = [[0.9, 0.8, 0.7], [0.1, 0.2, 0.5]], octaves = 2, frequency = 5, amplitude = 1.5",
            Box::new(move |q| {
                let r = (q.x * q.x + q.z * q.z).sqrt();
                0.5 + 0.5 * (f * r + a * octave_noise(q, 2)).sin()
            }),
        ),
    ];
    for (table, formula) in cases {
        let src = plane_scene(&format!("ambient = {{ {table}, {place} }} }}\ndiffuse = 0"));
        let loaded = load_str(&src, "t.toml".as_ref()).unwrap_or_else(|e| panic!("{e}"));
        let out = render(&loaded.scene, &loaded.config, &|_, _| {});
        let mut spread = (f32::INFINITY, f32::NEG_INFINITY);
        for j in 0..16 {
            for i in 0..16 {
                let t = formula(to_texture(pixel_point(i, j)));
                spread = (spread.0.min(t), spread.1.max(t));
                let got = out.image.color[j * 16 + i];
                let err = max_abs(got, lerp(t));
                assert!(
                    err < 1e-5,
                    "{table}: pixel ({i}, {j}) {got:?}, want t = {t}"
                );
            }
        }
        // The pattern varies across the picture: a constant image would not test the formula.
        assert!(
            spread.1 - spread.0 > 0.3,
            "{table}: t spans only {spread:?}"
        );
    }
}

#[test]
fn the_default_marble_has_one_stripe_a_unit() {
    let src = plane_scene("diffuse = { marble = { colors = [0, 1] } }");
    let loaded = load_str(&src, "t.toml".as_ref()).unwrap();
    let Texture::Solid(s) = &loaded.scene.materials[0].diffuse else {
        panic!("not a solid texture");
    };
    let q = Point3::new(0.37, 0.11, -0.23);
    let want = 0.5 + 0.5 * (std::f32::consts::TAU * q.x + 2.0 * octave_noise(q, 4)).sin();
    assert!((s.eval(q).r - want).abs() < 1e-6);
}

#[test]
fn a_reflective_checker_is_a_mirror_only_on_its_white_squares() {
    // No lights and a black diffuse colour: a pixel shows only what its mirror ray brings, the
    // background (0.2, 0.4, 0.6) straight back, weighted by the reflective map there. Plane
    // texture coordinates are distances along the plane, so cells of 0.5 make a 4×4 board.
    let src = plane_scene(
        "diffuse = 0\nambient = 0\nfresnel = \"none\"\nreflective = { checker = { even = 1, odd = [0.5, 0, 0.25], size = 0.5 } }",
    );
    let loaded = load_str(&src, "t.toml".as_ref()).unwrap();
    let m = &loaded.scene.materials[0];
    // The constant colour the map stands in for is its average, for code that sees no point.
    assert_eq!(m.reflective, Rgb::new(0.75, 0.5, 0.625));
    assert!(matches!(
        m.maps.as_ref().unwrap().reflective,
        Some(Texture::Checker(_))
    ));
    let out = render(&loaded.scene, &loaded.config, &|_, _| {});
    let background = Rgb::new(0.2, 0.4, 0.6);
    let (mut white, mut tinted) = (0, 0);
    for j in 0..16 {
        for i in 0..16 {
            let got = out.image.color[j * 16 + i];
            if max_abs(got, background) < 1e-6 {
                white += 1;
            }
            if max_abs(got, background * Rgb::new(0.5, 0.0, 0.25)) < 1e-6 {
                tinted += 1;
            }
        }
    }
    // Every pixel is one or the other, half and half; which parity the top-left cell has
    // depends on the plane's axes, so the layout is checked as blocks: pixels 4 apart fall in
    // cells 0.5 apart, so a 4×4 block is uniform and its neighbour has the other colour.
    assert_eq!((white, tinted), (128, 128));
    let at = |i: usize, j: usize| out.image.color[j * 16 + i];
    for j in (0..16).step_by(4) {
        for i in (0..12).step_by(4) {
            assert_eq!(at(i, j), at(i + 3, j + 3));
            assert_ne!(at(i, j), at(i + 4, j));
        }
    }
}

#[test]
fn a_transparent_map_tints_shadows_point_by_point() {
    // A quad at height 1 over x ∈ [0, 1] with a transparent checker on its uvs (u = x,
    // v = (z + 1)/2, cells of ½) and a directional light at 45° that casts its shadow onto the
    // floor over x ∈ [−1, 0], which the camera looks at from above. With tinted shadows a floor
    // point receives cos 45° times the transparent colour where its shadow ray crosses the quad.
    let src = r#"version = 1
[render]
width = 8
height = 8
ambient = 0
shadows = "tinted"
[camera]
type = "orthographic"
from = [-0.5, 5, 0]
look_at = [-0.5, 0, 0]
up = [0, 0, 1]
size = 1
[materials.floor]
diffuse = 1
[materials.film]
diffuse = 0
ior = 1
fresnel = "none"
transparent = { checker = { even = [1, 0.5, 0.25], odd = [0.25, 0.5, 1], size = 0.5 } }
[[lights]]
type = "directional"
direction = [-1, -1, 0]
[[objects]]
type = "plane"
material = "floor"
point = [0, 0, 0]
normal = [0, 1, 0]
[[objects]]
type = "mesh"
material = "film"
positions = [[0, 1, -1], [1, 1, -1], [1, 1, 1], [0, 1, 1]]
uvs = [[0, 0], [1, 0], [1, 1], [0, 1]]
indices = [[0, 1, 2], [0, 2, 3]]
"#;
    let loaded = load_str(src, "t.toml".as_ref()).unwrap_or_else(|e| panic!("{e}"));
    let out = render(&loaded.scene, &loaded.config, &|_, _| {});
    let c = std::f32::consts::FRAC_1_SQRT_2;
    let (even, odd) = (Rgb::new(1.0, 0.5, 0.25) * c, Rgb::new(0.25, 0.5, 1.0) * c);
    // The shadow rays of the 8×8 floor pixels cross u ∈ [0, 1], v ∈ [¼, ¾]: four quadrants of
    // the picture, each in one cell, diagonal quadrants alike.
    let at = |i: usize, j: usize| out.image.color[j * 8 + i];
    for j in 0..8 {
        for i in 0..8 {
            let got = at(i, j);
            let is_even = max_abs(got, even) < 1e-5;
            let is_odd = max_abs(got, odd) < 1e-5;
            assert!(is_even || is_odd, "pixel ({i}, {j}) = {got:?}");
            let diagonal = (i < 4) == (j < 4);
            assert_eq!(
                is_even,
                if diagonal {
                    max_abs(at(0, 0), even) < 1e-5
                } else {
                    max_abs(at(0, 0), odd) < 1e-5
                },
                "pixel ({i}, {j})"
            );
        }
    }
}

#[test]
fn every_colour_slot_takes_a_texture_and_a_plain_colour_stays_one() {
    let src = plane_scene(
        "ambient = { noise = { colors = [0, 1] } }\nspecular = { checker = { even = 1, odd = 0 } }\nreflective = [0.5, 0.5, 0.5]\ntransparent = { wood = { colors = [0, [0.2, 0.4, 0.6]] } }",
    );
    let loaded = load_str(&src, "t.toml".as_ref()).unwrap();
    let m = &loaded.scene.materials[0];
    let maps = m.maps.as_ref().unwrap();
    assert!(matches!(maps.ambient, Some(Texture::Solid(_))));
    assert!(matches!(maps.specular, Some(Texture::Checker(_))));
    assert!(maps.reflective.is_none());
    assert!(matches!(maps.transparent, Some(Texture::Solid(_))));
    assert_eq!(m.reflective, Rgb::splat(0.5));
    assert_eq!(m.transparent, Rgb::new(0.1, 0.2, 0.3));
    let plain = load_str(&plane_scene("specular = 1"), "t.toml".as_ref()).unwrap();
    assert!(plain.scene.materials[0].maps.is_none());
}

/// Line and column (from 1) of the first occurrence of `needle` in `src`.
fn position_of(src: &str, needle: &str) -> (usize, usize) {
    for (k, line) in src.lines().enumerate() {
        if let Some(c) = line.find(needle) {
            return (k + 1, c + 1);
        }
    }
    panic!("`{needle}` not in the scene");
}

#[test]
fn bad_procedural_tables_are_errors_at_their_place() {
    let cases = [
        (
            "diffuse = { granite = { colors = [0, 1] } }",
            "{ granite",
            "unknown texture `granite`, expected `checker`, `image`, `noise`, `marble` or `wood`",
        ),
        (
            "diffuse = { marble = { colors = [0, 1], octaves = 0 } }",
            "0 }",
            "expected 1 to 16 octaves, found 0",
        ),
        (
            "diffuse = { wood = { colors = [0, 1], octaves = 99 } }",
            "99",
            "expected 1 to 16 octaves, found 99",
        ),
        (
            "diffuse = { noise = { colors = [0, 1], frequency = 3 } }",
            "3 }",
            "noise has no frequency or amplitude",
        ),
        (
            "diffuse = { marble = { colors = [0, 1], amplitude = nan } }",
            "nan",
            "expected a finite amplitude",
        ),
        (
            "diffuse = { marble = { colors = [0, 1], transform = [{ scale = 0 }] } }",
            "{ scale",
            "this transform is singular",
        ),
        (
            "diffuse = { marble = { colours = [0, 1] } }",
            "colours",
            "unknown field `colours`",
        ),
        (
            "reflective = { checker = { even = 1, odd = 0, size = -2 } }",
            "-2",
            "expected a positive checker size, found -2",
        ),
    ];
    for (material, at, message) in cases {
        let src = plane_scene(material);
        let e = match load_str(&src, "t.toml".as_ref()) {
            Ok(_) => panic!("`{material}` loaded"),
            Err(e) => e,
        };
        assert!(e.message.contains(message), "`{material}`: {e}");
        let (line, column) = position_of(&src, at);
        assert_eq!(e.line(), Some(line), "`{material}`: {e}");
        assert_eq!(e.column(), Some(column), "`{material}`: {e}");
    }
    // Only one colour: serde's own message, at the array.
    let src = plane_scene("diffuse = { wood = { colors = [[1, 0, 0]] } }");
    let e = load_str(&src, "t.toml".as_ref()).unwrap_err();
    assert_eq!(e.line(), Some(position_of(&src, "colors").0), "{e}");
}
