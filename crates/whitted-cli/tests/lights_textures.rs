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
