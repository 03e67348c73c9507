//! The command line with textures, area lights and ambient occlusion: a missing texture exits 2
//! with its location, the AO flags change the picture, and `--integrator ao` renders occlusion.

use std::path::Path;
use std::process::{Command, Output};

fn whitted(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run whitted")
}

const SCENE: &str = r#"version = 1
[render]
width = 8
height = 8
ambient = 1
[camera]
type = "perspective"
from = [0, 2, -3]
look_at = [0, 0, 0]
fov = 50
[materials.m]
diffuse = TEXTURE
[[lights]]
type = "rect"
corner = [-1, 3, -1]
edge_u = [2, 0, 0]
edge_v = [0, 0, 2]
samples = 4
[[objects]]
type = "sphere"
center = [0, 0.5, 0]
radius = 0.5
material = "m"
[[objects]]
type = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "m"
"#;

#[test]
fn a_missing_texture_exits_2_naming_the_file_and_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let src = SCENE.replace("TEXTURE", r#"{ image = { file = "no/such.png" } }"#);
    std::fs::write(dir.path().join("s.toml"), src).unwrap();
    let out = whitted(&["render", "s.toml", "-o", "x.png"], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("s.toml:12:30") && stderr.contains("no/such.png"),
        "{stderr}"
    );
    assert!(!dir.path().join("x.png").exists());
}

#[test]
fn ao_flags_change_the_picture_and_the_ao_integrator_renders() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SCENE.replace("TEXTURE", "0.5")).unwrap();
    let render = |extra: &[&str], name: &str| {
        let mut args = vec!["render", "s.toml", "-o", name];
        args.extend_from_slice(extra);
        let out = whitted(&args, dir.path());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read(dir.path().join(name)).unwrap()
    };
    let flat = render(&[], "flat.png");
    let ao = render(&["--ao", "16", "--ao-distance", "1"], "ao.png");
    let occlusion = render(&["--integrator", "ao", "--ao", "16"], "occ.png");
    assert_ne!(flat, ao);
    assert_ne!(ao, occlusion);
    // Same flags, same bytes.
    assert_eq!(
        ao,
        render(
            &["--ao", "16", "--ao-distance", "1", "--threads", "1"],
            "ao2.png"
        )
    );
    let out = whitted(
        &["render", "s.toml", "--ao", "9999", "-o", "bad.png"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("1 to 4096"));
}

#[test]
fn aov_ao_writes_one_grey_channel_beside_an_unchanged_image() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SCENE.replace("TEXTURE", "0.5")).unwrap();
    let run = |args: &[&str]| {
        let out = whitted(args, dir.path());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let read = |name: &str| std::fs::read(dir.path().join(name)).unwrap();
    // The scene's area light and the AO ambient term both draw random streams: the AOV's rays
    // must not shift them.
    run(&["render", "s.toml", "--ao", "8", "-o", "plain.png", "-q"]);
    for ext in ["png", "pfm", "exr"] {
        let out = format!("a.{ext}");
        run(&[
            "render", "s.toml", "--ao", "8", "--aov", "ao", "-o", &out, "-q",
        ]);
    }
    assert_eq!(read("plain.png"), read("a.png"));

    // PFM: one channel ("Pf"), 8×8 values in [0, 1], partly occluded next to the ball.
    let pfm = read("a.ao.pfm");
    let header = b"Pf\n8 8\n-1.0\n";
    assert!(pfm.starts_with(header), "{:?}", &pfm[..12]);
    let values: Vec<f32> = pfm[header.len()..]
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(values.len(), 64);
    assert!(values.iter().all(|v| (0.0..=1.0).contains(v)), "{values:?}");
    assert!(values.iter().any(|&v| v < 0.9), "{values:?}");

    // PNG: 8-bit grey, the fraction without an sRGB curve (PFM rows run bottom to top).
    let png = image::load_from_memory(&read("a.ao.png")).unwrap();
    assert_eq!(png.color(), image::ColorType::L8);
    let grey = png.to_luma8();
    for y in 0..8u32 {
        for x in 0..8u32 {
            let v = values[((7 - y) * 8 + x) as usize];
            assert_eq!(
                grey.get_pixel(x, y)[0],
                (v * 255.0).round() as u8,
                "({x}, {y})"
            );
        }
    }

    // EXR: one channel, the same numbers in half precision.
    let exr = exr::prelude::read_first_flat_layer_from_file(dir.path().join("a.ao.exr")).unwrap();
    let channels = &exr.layer_data.channel_data.list;
    assert_eq!(channels.len(), 1);
    let first = channels[0].sample_data.value_by_flat_index(0).to_f32();
    assert!((first - values[7 * 8]).abs() < 1e-3, "{first}");
}
