//! `whitted info` reports the BVH of a scene with a mesh, and mesh warnings reach the user.

use std::process::Command;

fn whitted(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("the whitted binary runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn info_reports_bvh_nodes_depth_sah_cost_and_memory() {
    let (ok, stdout, stderr) = whitted(&["info", "scenes/cornell_sphere.toml"]);
    assert!(ok, "{stderr}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("bvh"))
        .unwrap_or_else(|| panic!("no bvh line in:\n{stdout}"));
    // 2188 triangles in one instanced group: a real tree, not a linear search.
    let number_before = |word: &str| -> f64 {
        let words: Vec<&str> = line.split_whitespace().collect();
        let i = words.iter().position(|w| w.starts_with(word)).unwrap();
        words[i - 1].trim_end_matches(',').parse().unwrap()
    };
    // The tree's shape follows the CPU (leaves of up to four triangles, or eight with AVX2),
    // which the line states: enough leaves for every triangle, enough 8-wide nodes for them.
    let max_leaf: f64 = line
        .split("at most ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no leaf size in: {line}"));
    assert!(max_leaf == 4.0 || max_leaf == 8.0, "{line}");
    let leaves = number_before("leaves");
    assert!(leaves >= 2188.0 / max_leaf, "{line}");
    assert!(number_before("nodes") >= (leaves - 1.0) / 7.0, "{line}");
    assert!(
        line.contains("depth") && line.contains("SAH cost") && line.contains("KiB"),
        "{line}"
    );
    assert!(stdout.contains("2188 triangles"), "{stdout}");
}

#[test]
fn an_mtl_texture_loads_without_a_warning() {
    // The teapot's MTL names `map_Kd default.png`, which is now an image texture.
    let (ok, _, stderr) = whitted(&["info", "scenes/teapot.toml"]);
    assert!(ok, "{stderr}");
    assert!(!stderr.contains("map_Kd"), "{stderr}");
}
