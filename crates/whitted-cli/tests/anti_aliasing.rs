//! The anti-aliasing flags of `whitted render` and the `whitted compare-aa` sheet, run as a user
//! runs them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn whitted(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the whitted binary runs")
}

fn classic_scene() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/whitted_1980.toml")
}

fn png_size(path: &Path) -> (u32, u32) {
    let img = image::open(path).expect("a readable PNG");
    (img.width(), img.height())
}

#[test]
fn render_takes_sampler_filter_and_adaptive_flags_and_writes_the_samples_aov() {
    let dir = tempfile::tempdir().unwrap();
    let scene = classic_scene();
    let scene = scene.to_str().unwrap();
    let out = whitted(
        &[
            "render",
            scene,
            "--size",
            "32x18",
            "--spp",
            "4",
            "--sampler",
            "sobol",
            "--filter",
            "mitchell:1.5",
            "-q",
            "-o",
            "a.png",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&dir.path().join("a.png")), (32, 18));
    let out = whitted(
        &[
            "render",
            scene,
            "--size",
            "32x18",
            "--adaptive",
            "0.1:2",
            "--aov",
            "samples,rays",
            "-q",
            "-o",
            "b.png",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&dir.path().join("b.samples.png")), (32, 18));
    assert_eq!(png_size(&dir.path().join("b.rays.png")), (32, 18));
}

#[test]
fn render_draws_the_sample_pattern_and_the_filter_kernel() {
    let dir = tempfile::tempdir().unwrap();
    let scene = classic_scene();
    let out = whitted(
        &[
            "render",
            scene.to_str().unwrap(),
            "--size",
            "9x9",
            "--spp",
            "9",
            "--sampler",
            "jittered",
            "--filter",
            "tent:1.7",
            "--render-samples",
            "samples.png",
            "--render-filter",
            "filter.png",
            "-q",
            "-o",
            "img.png",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(png_size(&dir.path().join("samples.png")), (180, 180));
    assert_eq!(png_size(&dir.path().join("filter.png")), (180, 180));
}

#[test]
fn bad_sampling_flags_fail_with_exit_code_2_and_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let scene = classic_scene();
    let scene = scene.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["--filter", "sinc"], "unknown filter `sinc`"),
        (&["--filter", "tent:0"], "radius must be between"),
        (&["--spp", "8", "--sampler", "grid"], "square number"),
        (&["--adaptive", "0.1:9"], "at most 8"),
        (&["--adaptive", "sharp"], "contrast threshold"),
    ];
    for (flags, expect) in cases {
        let mut args = vec!["render", scene, "--size", "8x8", "-o", "x.png"];
        args.extend_from_slice(flags);
        let out = whitted(&args, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {stderr}");
        assert!(stderr.contains(expect), "{flags:?}: {stderr}");
        assert!(!dir.path().join("x.png").exists());
    }
}

#[test]
fn compare_aa_writes_a_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let scene = classic_scene();
    let out = whitted(
        &[
            "compare-aa",
            scene.to_str().unwrap(),
            "-o",
            "sheet.png",
            "--spp",
            "4",
            "--panel-width",
            "64",
            "--reference-spp",
            "16",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("of the 4-spp grid's camera rays"),
        "{stderr}"
    );
    let (w, h) = png_size(&dir.path().join("sheet.png"));
    // Seven rows of panels at least 36 px high, six panels across at least 64 px wide.
    assert!(w > 6 * 64 && h > 7 * 36, "{w}x{h}");
    let out = whitted(
        &[
            "compare-aa",
            scene.to_str().unwrap(),
            "-o",
            "s.png",
            "--spp",
            "8",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("square number"));
}
