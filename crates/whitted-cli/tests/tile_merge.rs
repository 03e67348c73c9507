//! `whitted render --tile I/N` and `whitted merge`: a render split into parts and merged again is
//! the whole render, byte for byte, and bad sets of parts are refused with a reason.

use std::path::Path;
use std::process::{Command, Output};

fn whitted(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run whitted")
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "whitted failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn scene_path() -> String {
    format!(
        "{}/../../scenes/whitted_1980.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn parts_merged_equal_the_whole_render_byte_for_byte() {
    let common = [
        "--size",
        "61x37",
        "--tile-size",
        "8",
        "--aov",
        "depth,rays,ao",
        "--ao",
        "4",
        "-q",
    ];
    split_and_merge(&common, &["depth", "rays", "ao"], &[1, 3, 7]);
}

/// With a filter wider than a pixel, a tile's samples reach into its neighbours' pixels: the
/// parts' padded sums overlap, and merging must still add them to the whole render's bytes.
#[test]
fn parts_with_a_wide_filter_and_supersampling_merge_byte_for_byte() {
    let common = [
        "--size",
        "45x29",
        "--tile-size",
        "8",
        "--spp",
        "4",
        "--filter",
        "mitchell",
        "--aov",
        "samples",
        "-q",
    ];
    split_and_merge(&common, &["samples"], &[3]);
}

/// Renders the scene whole and in `ns` splits with the flags `common`, merges each split in
/// reverse order, and compares the colour and the AOVs `aovs` byte for byte.
fn split_and_merge(common: &[&str], aovs: &[&str], ns: &[u32]) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = scene_path();
    let (w, h): (usize, usize) = {
        let i = common.iter().position(|a| *a == "--size").unwrap();
        let (w, h) = common[i + 1].split_once('x').unwrap();
        (w.parse().unwrap(), h.parse().unwrap())
    };
    let mut whole = vec!["render", scene.as_str(), "-o", "whole.pfm"];
    whole.extend(common);
    ok(whitted(d, &whole));
    for &n in ns {
        let mut parts = Vec::new();
        for i in 0..n {
            let part = format!("part{i}of{n}.wtile");
            let spec = format!("{i}/{n}");
            let mut a = vec!["render", scene.as_str(), "--tile", &spec, "-o", &part];
            a.extend(common);
            // Threads and part boundaries must not matter.
            a.extend(["--threads", if i % 2 == 0 { "1" } else { "2" }]);
            ok(whitted(d, &a));
            parts.push(part);
        }
        // Merge in reverse order: the result must not depend on it.
        let out = format!("merged{n}.pfm");
        let mut m = vec!["merge"];
        m.extend(parts.iter().rev().map(String::as_str));
        m.extend(["-o", &out, "-q"]);
        ok(whitted(d, &m));
        let mut pairs = vec![("whole.pfm".to_string(), out.clone())];
        for aov in aovs {
            pairs.push((format!("whole.{aov}.pfm"), format!("merged{n}.{aov}.pfm")));
        }
        for (a, b) in pairs {
            let (wa, wb) = (
                std::fs::read(d.join(&a)).unwrap(),
                std::fs::read(d.join(&b)).unwrap(),
            );
            assert!(wa.len() > w * h * 4, "{a} is too small");
            assert!(wa == wb, "{b} differs from {a} for N = {n}");
        }
    }
}

#[test]
fn merging_in_stages_through_a_partial_gives_the_same_image() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = scene_path();
    let base = ["--size", "40x30", "-q"];
    let mut whole = vec!["render", scene.as_str(), "-o", "whole.pfm"];
    whole.extend(base);
    ok(whitted(d, &whole));
    for i in 0..4 {
        let (spec, out) = (format!("{i}/4"), format!("p{i}.wtile"));
        let mut a = vec!["render", scene.as_str(), "--tile", &spec, "-o", &out];
        a.extend(base);
        ok(whitted(d, &a));
    }
    ok(whitted(
        d,
        &["merge", "p0.wtile", "p1.wtile", "-o", "half.wtile", "-q"],
    ));
    ok(whitted(
        d,
        &[
            "merge",
            "p3.wtile",
            "half.wtile",
            "p2.wtile",
            "-o",
            "staged.pfm",
            "-q",
        ],
    ));
    assert_eq!(
        std::fs::read(d.join("whole.pfm")).unwrap(),
        std::fs::read(d.join("staged.pfm")).unwrap()
    );
}

#[test]
fn bad_sets_of_parts_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = scene_path();
    for (i, size) in [(0, "40x30"), (1, "40x30"), (2, "40x30")] {
        let (spec, out) = (format!("{i}/3"), format!("p{i}.wtile"));
        ok(whitted(
            d,
            &[
                "render", &scene, "--tile", &spec, "--size", size, "-o", &out, "-q",
            ],
        ));
    }
    ok(whitted(
        d,
        &[
            "render",
            &scene,
            "--tile",
            "0/3",
            "--max-depth",
            "1",
            "--size",
            "40x30",
            "-o",
            "other.wtile",
            "-q",
        ],
    ));

    let missing = whitted(d, &["merge", "p0.wtile", "p2.wtile", "-o", "m.png"]);
    assert_eq!(missing.status.code(), Some(2));
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(
        err.contains("missing parts, as in --tile I/N: 1/3"),
        "{err}"
    );
    assert!(!d.join("m.png").exists());

    let twice = whitted(
        d,
        &["merge", "p0.wtile", "p1.wtile", "p1.wtile", "-o", "m.png"],
    );
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr)
        .contains("part 1/3 (as in --tile I/N) is given twice"));

    let mixed = whitted(
        d,
        &[
            "merge",
            "other.wtile",
            "p1.wtile",
            "p2.wtile",
            "-o",
            "m.png",
        ],
    );
    assert_eq!(mixed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&mixed.stderr).contains("fingerprints differ"));

    std::fs::write(d.join("junk.wtile"), b"not a partial").unwrap();
    let junk = whitted(d, &["merge", "junk.wtile", "-o", "m.png"]);
    assert_eq!(junk.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&junk.stderr).contains("junk.wtile: not a whitted partial"));

    let bytes = std::fs::read(d.join("p0.wtile")).unwrap();
    std::fs::write(d.join("cut.wtile"), &bytes[..bytes.len() / 2]).unwrap();
    let cut = whitted(
        d,
        &["merge", "cut.wtile", "p1.wtile", "p2.wtile", "-o", "m.png"],
    );
    assert_eq!(cut.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&cut.stderr).contains("checksum"));

    let bad_spec = whitted(d, &["render", &scene, "--tile", "3/3", "-o", "x.wtile"]);
    assert_eq!(bad_spec.status.code(), Some(2));
    let wrong_ext = whitted(d, &["render", &scene, "--tile", "0/3", "-o", "x.png"]);
    assert_eq!(wrong_ext.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&wrong_ext.stderr).contains(".wtile"));
}
