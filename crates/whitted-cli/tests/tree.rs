//! `whitted tree` and `whitted sweep` end to end: the printed, JSON and SVG trees of known pixels
//! of the repository's scenes, and clear errors (exit code 2) for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

fn whitted(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .output()
        .expect("run whitted")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The three numbers of the first `"key":[a,b,c]` at or after `from` in `json`.
fn triple(json: &str, key: &str, from: usize) -> [f32; 3] {
    let pat = format!("\"{key}\":[");
    let at = json[from..].find(&pat).expect(key) + from + pat.len();
    let end = json[at..].find(']').unwrap() + at;
    let v: Vec<f32> = json[at..end]
        .split(',')
        .map(|x| x.parse().expect("a number"))
        .collect();
    [v[0], v[1], v[2]]
}

fn read_pfm(path: &Path) -> (u32, u32, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let mut lines = 0;
    let mut at = 0;
    while lines < 3 {
        if bytes[at] == b'\n' {
            lines += 1;
        }
        at += 1;
    }
    let header = String::from_utf8_lossy(&bytes[..at]).into_owned();
    let mut it = header.split_whitespace();
    assert_eq!(it.next(), Some("PF"));
    let w: u32 = it.next().unwrap().parse().unwrap();
    let h: u32 = it.next().unwrap().parse().unwrap();
    let scale: f32 = it.next().unwrap().parse().unwrap();
    assert!(scale < 0.0, "little-endian PFM");
    let data = bytes[at..]
        .chunks(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (w, h, data)
}

#[test]
fn json_tree_of_a_glass_pixel_matches_the_rendered_pixel() {
    let s = scene("whitted_1980.toml");
    let s = s.to_str().unwrap();
    let o = whitted(&["tree", s, "--size", "160x90", "--pixel", "62,40", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = stdout(&o);
    assert!(j.starts_with("{\"schema\":\"whitted-ray-tree\",\"version\":1,"));
    assert!(j.contains("\"pixel\":[62,40],\"image_size\":[160,90]"));
    // The glass sphere: the camera ray enters (1 → 1.5), the transmitted ray leaves (1.5 → 1).
    assert!(j.contains("\"kind\":\"camera\""));
    let enter = j
        .find("\"eta_i\":1,\"eta_t\":1.5")
        .expect("entering the glass");
    let leave = j
        .find("\"eta_i\":1.5,\"eta_t\":1")
        .expect("leaving the glass");
    assert!(enter < leave);
    assert!(j.matches("\"kind\":\"transmitted\"").count() >= 2);
    assert!(j.contains("\"material_name\":\"glass\""));
    assert!(j.contains("\"stop\":\"miss\""));
    let radiance = triple(&j, "radiance", 0);
    let sum = triple(&j, "contribution_sum", 0);

    let dir = tempfile::tempdir().unwrap();
    let pfm = dir.path().join("x.pfm");
    let r = whitted(&[
        "render",
        s,
        "--size",
        "160x90",
        "-q",
        "-o",
        pfm.to_str().unwrap(),
    ]);
    assert!(r.status.success());
    let (w, h, data) = read_pfm(&pfm);
    assert_eq!((w, h), (160, 90));
    // PFM rows run bottom to top.
    let row = h - 1 - 40;
    let i = ((row * w + 62) * 3) as usize;
    for c in 0..3 {
        assert!(
            (radiance[c] - data[i + c]).abs() < 1e-5,
            "{radiance:?} vs pixel"
        );
        assert!((sum[c] - data[i + c]).abs() < 1e-4, "{sum:?} vs pixel");
    }
}

#[test]
fn printed_tree_is_indented_and_uncoloured_when_piped() {
    let s = scene("whitted_1980.toml");
    let o = whitted(&[
        "tree",
        s.to_str().unwrap(),
        "--size",
        "160x90",
        "--pixel",
        "62,40",
    ]);
    assert!(o.status.success());
    let t = stdout(&o);
    assert!(!t.contains('\x1b'), "no colour codes into a pipe");
    assert!(t.contains("\n  E camera #0 depth 0"));
    assert!(t.contains("\n    T transmitted #1 depth 1"));
    assert!(t.contains("\n      T transmitted #2 depth 2"));
    assert!(t.contains("interface eta 1 -> 1.5"));
    assert!(t.contains("interface eta 1.5 -> 1"));
    assert!(t.contains("L shadow light 0"));
}

#[test]
fn svg_draws_the_rays_over_the_image_and_from_the_side() {
    let s = scene("whitted_1980.toml");
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("t.svg");
    let o = whitted(&[
        "tree",
        s.to_str().unwrap(),
        "--size",
        "160x90",
        "--pixel",
        "62,40",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(text.contains("href=\"data:image/png;base64,iVBORw0KGgo"));
    assert!(text.trim_end().ends_with("</svg>"));
    // Every ray appears in both views: 8 tree rays and 10 shadow rays.
    assert_eq!(text.matches("<line class=\"side ").count(), 18);
    assert!(text.matches("<line class=\"transmitted\"").count() >= 1);
    assert!(text.contains("<line class=\"side shadow\""));
}

#[test]
fn bad_pixels_are_input_errors() {
    let s = scene("whitted_1980.toml");
    let s = s.to_str().unwrap();
    for (pixel, says) in [
        ("160,40", "outside the 160x90 image"),
        ("12", "expected X,Y"),
        ("a,3", "expected a whole number"),
    ] {
        let o = whitted(&["tree", s, "--size", "160x90", "--pixel", pixel]);
        assert_eq!(o.status.code(), Some(2), "--pixel {pixel}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "--pixel {pixel}: {err}");
    }
    let o = whitted(&["tree", "no/such/scene.toml", "--pixel", "1,1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn sweep_draws_one_labelled_panel_per_depth() {
    let s = scene("whitted_1980.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep.png");
    let o = whitted(&[
        "sweep",
        s.to_str().unwrap(),
        "--max-depth",
        "0..3",
        "--size",
        "160x90",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap().to_rgb8();
    assert!(img.width() >= 4 * 160 + 3 * 12, "four panels side by side");
    // The first two panels (depth 0 and depth 1) start at the sheet's margin, one panel and a
    // gap apart; with reflections the mirror sphere changes, so they differ.
    let (y0, x0, x1) = (62, 16, 16 + 160 + 12);
    let mut diff = 0u64;
    for y in 0..90 {
        for x in 0..160 {
            let a = img.get_pixel(x0 + x, y0 + y);
            let b = img.get_pixel(x1 + x, y0 + y);
            diff += (0..3).map(|c| a[c].abs_diff(b[c]) as u64).sum::<u64>();
        }
    }
    assert!(
        diff > 160 * 90 * 3,
        "depth 0 and depth 1 look alike: {diff}"
    );
    let bad = whitted(&[
        "sweep",
        s.to_str().unwrap(),
        "--max-depth",
        "3..1",
        "-o",
        "x.png",
    ]);
    assert_eq!(bad.status.code(), Some(2));
}
