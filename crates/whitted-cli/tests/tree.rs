//! `whitted tree` and `whitted sweep` end to end: the printed, JSON, SVG and PNG trees of known
//! pixels of the repository's scenes, with the render's sampling flags, and clear errors (exit
//! code 2) for bad input.

use std::path::Path;
use std::process::{Command, Output};

/// The classic scene, and the flags of every test: a 160×90 image.
fn classic() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes/whitted_1980.toml")
        .to_str()
        .unwrap()
        .to_owned()
}

fn whitted(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .output()
        .expect("run whitted")
}

/// `whitted SUBCOMMAND classic --size 160x90 ARGS…`, which must succeed; its standard output.
fn run_ok(subcommand: &str, args: &[&str]) -> String {
    let scene = classic();
    let mut all = vec![subcommand, scene.as_str(), "--size", "160x90"];
    all.extend_from_slice(args);
    let o = whitted(&all);
    assert!(
        o.status.success(),
        "whitted {all:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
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

/// The number after each `"key":` that is followed by a number (not an array or object).
fn numbers(json: &str, key: &str) -> Vec<f32> {
    let pat = format!("\"{key}\":");
    json.match_indices(&pat)
        .filter_map(|(at, _)| {
            let rest = &json[at + pat.len()..];
            let end = rest.find([',', '}']).unwrap();
            rest[..end].parse().ok()
        })
        .collect()
}

/// Pixel (x, y) of the classic scene at 160×90 rendered with `flags`, through a PFM.
fn rendered_pixel(flags: &[&str], (x, y): (u32, u32)) -> [f32; 3] {
    let dir = tempfile::tempdir().unwrap();
    let pfm = dir.path().join("x.pfm");
    let mut args = vec!["-q", "-o", pfm.to_str().unwrap()];
    args.extend_from_slice(flags);
    run_ok("render", &args);
    let bytes = std::fs::read(&pfm).unwrap();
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
    assert!(
        (w, h) == (160, 90) && scale < 0.0,
        "little-endian 160x90 PFM"
    );
    // PFM rows run bottom to top.
    let i = at + (((h - 1 - y) * w + x) * 12) as usize;
    let f = |k: usize| f32::from_le_bytes(bytes[i + 4 * k..i + 4 * k + 4].try_into().unwrap());
    [f(0), f(1), f(2)]
}

#[test]
fn json_tree_of_a_glass_pixel_matches_the_rendered_pixel() {
    let j = run_ok("tree", &["--pixel", "62,40", "--json"]);
    assert!(j.starts_with("{\"schema\":\"whitted-ray-tree\",\"version\":2,"));
    assert!(j.contains("\"pixel\":[62,40],\"image_size\":[160,90]"));
    assert!(j.contains("\"sampler\":\"center\",\"spp\":1,\"adaptive\":null"));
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
    assert!(j.contains("\"position\":[62.5,40.5],\"weight\":1,\"level\":null,"));
    let at = j.find("\"samples\":").unwrap();
    let radiance = triple(&j, "radiance", at);
    let sum = triple(&j, "contribution_sum", at);
    let pixel = rendered_pixel(&[], (62, 40));
    for c in 0..3 {
        assert!(
            (radiance[c] - pixel[c]).abs() < 1e-5,
            "{radiance:?} vs {pixel:?}"
        );
        assert!((sum[c] - pixel[c]).abs() < 1e-4, "{sum:?} vs {pixel:?}");
    }
}

#[test]
fn trees_follow_the_render_s_sampling_flags() {
    // The sphere's edge, where adaptive supersampling splits: corners (level 0), the first
    // split's five points and deeper ones, whose weights sum to 1 and make the rendered pixel.
    let flags = ["--adaptive", "0.1:2"];
    let mut args = vec!["--pixel", "20,30", "--json"];
    args.extend_from_slice(&flags);
    let j = run_ok("tree", &args);
    assert!(j.contains("\"adaptive\":{\"threshold\":0.1,\"max_depth\":2}"));
    let levels = numbers(&j, "level");
    let weights = numbers(&j, "weight");
    assert_eq!(levels.len(), weights.len());
    assert!(levels.len() > 9, "{} points", levels.len());
    assert_eq!(levels.iter().filter(|&&l| l == 0.0).count(), 4);
    assert_eq!(levels.iter().filter(|&&l| l == 1.0).count(), 5);
    assert!(levels.contains(&2.0));
    let total: f32 = weights.iter().sum();
    assert!((total - 1.0).abs() < 1e-6, "weights sum to {total}");
    let radiance = triple(&j, "radiance", 0);
    let pixel = rendered_pixel(&flags, (20, 30));
    for c in 0..3 {
        assert!(
            (radiance[c] - pixel[c]).abs() < 1e-5,
            "Σ weight·radiance {radiance:?}, rendered {pixel:?}"
        );
    }
    // A 2×2 grid: four samples at the quarter points, a quarter each.
    let j = run_ok(
        "tree",
        &[
            "--pixel",
            "62,40",
            "--json",
            "--sampler",
            "grid",
            "--spp",
            "4",
        ],
    );
    assert_eq!(numbers(&j, "weight"), [0.25; 4]);
    for p in [
        "[62.25,40.25]",
        "[62.75,40.25]",
        "[62.25,40.75]",
        "[62.75,40.75]",
    ] {
        assert!(j.contains(&format!("\"position\":{p}")), "no sample at {p}");
    }
    let radiance = triple(&j, "radiance", 0);
    let pixel = rendered_pixel(&["--sampler", "grid", "--spp", "4"], (62, 40));
    for c in 0..3 {
        assert!((radiance[c] - pixel[c]).abs() < 1e-5);
    }
}

#[test]
fn printed_tree_is_indented_and_uncoloured_when_piped() {
    let t = run_ok("tree", &["--pixel", "62,40"]);
    assert!(!t.contains('\x1b'), "no colour codes into a pipe");
    assert!(t.contains("\n  E camera #0 depth 0"));
    assert!(t.contains("\n    T transmitted #1 depth 1"));
    assert!(t.contains("\n      T transmitted #2 depth 2"));
    assert!(t.contains("interface eta 1 -> 1.5"));
    assert!(t.contains("interface eta 1.5 -> 1"));
    assert!(t.contains("L shadow light 0"));
}

#[test]
fn svg_and_png_draw_the_rays_over_the_image_and_from_the_side() {
    let dir = tempfile::tempdir().unwrap();
    let (svg, png, plain) = (
        dir.path().join("t.svg"),
        dir.path().join("t.png"),
        dir.path().join("plain.png"),
    );
    run_ok(
        "tree",
        &[
            "--pixel",
            "62,40",
            "--svg",
            svg.to_str().unwrap(),
            "--png",
            png.to_str().unwrap(),
        ],
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(text.contains("href=\"data:image/png;base64,iVBORw0KGgo"));
    assert!(text.trim_end().ends_with("</svg>"));
    // Every ray appears in both views: 8 tree rays and 10 shadow rays.
    assert_eq!(text.matches("<line class=\"side ").count(), 18);
    assert!(text.matches("<line class=\"transmitted\"").count() >= 1);
    assert!(text.contains("<line class=\"side shadow\""));

    // The PNG: the same layout, the render in the left panel under the rays.
    run_ok("render", &["-q", "-o", plain.to_str().unwrap()]);
    let drawn = image::open(&png).unwrap().to_rgb8();
    let render = image::open(&plain).unwrap().to_rgb8();
    assert_eq!(drawn.dimensions(), (160 + 90 + 10, 90 + 20));
    let mut same = 0;
    for y in 0..90 {
        for x in 0..160 {
            same += u32::from(drawn.get_pixel(x, y + 20) == render.get_pixel(x, y));
        }
    }
    assert!(
        same > 160 * 90 * 3 / 4 && same < 160 * 90,
        "{same} of the image's pixels are untouched: the rays cover some, not most"
    );
    // Transmitted rays (magenta, #ff4fd8) show in both panels.
    let magenta = |x0: u32, x1: u32| {
        (x0..x1)
            .flat_map(|x| (20..110).map(move |y| (x, y)))
            .filter(|&(x, y)| drawn.get_pixel(x, y).0 == [0xff, 0x4f, 0xd8])
            .count()
    };
    assert!(magenta(0, 160) > 3, "no transmitted ray over the image");
    assert!(magenta(170, 260) > 3, "no transmitted ray in the side view");
}

#[test]
fn bad_pixels_and_settings_are_input_errors() {
    let s = classic();
    for (args, says) in [
        (&["--pixel", "160,40"][..], "outside the 160x90 image"),
        (&["--pixel", "12"], "expected X,Y"),
        (&["--pixel", "a,3"], "expected a whole number"),
        (
            &["--pixel", "-1,3"],
            "`-1,3` is no pixel: columns and rows count from 0 at the top left",
        ),
        (
            &["--pixel", "1,1", "--sampler", "grid", "--spp", "5"],
            "square",
        ),
        (&["--pixel", "1,1", "--adaptive", "0.1:9"], "at most 8"),
    ] {
        let mut all = vec!["tree", s.as_str(), "--size", "160x90"];
        all.extend_from_slice(args);
        let o = whitted(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let o = whitted(&["tree", "no/such/scene.toml", "--pixel", "1,1"]);
    assert_eq!(o.status.code(), Some(2));
    // An unwritable drawing: exit code 1, and the reason said once (it had said "cannot write
    // X: cannot write X: ...").
    let o = whitted(&[
        "tree",
        s.as_str(),
        "--size",
        "16x9",
        "--pixel",
        "1,1",
        "--svg",
        "/no/such/dir/t.svg",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.matches("cannot write").count(), 1, "{err}");
    assert!(
        err.contains("directory /no/such/dir does not exist"),
        "{err}"
    );
}

#[test]
fn sweep_draws_one_labelled_panel_per_depth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep.png");
    run_ok(
        "sweep",
        &["--max-depth", "0..3", "-q", "-o", out.to_str().unwrap()],
    );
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
    let bad = whitted(&["sweep", &classic(), "--max-depth", "3..1", "-o", "x.png"]);
    assert_eq!(bad.status.code(), Some(2));
}
