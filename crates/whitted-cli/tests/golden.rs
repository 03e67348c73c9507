//! Golden images: small renders of the example scenes compared with stored references, so that a
//! change in any optical effect is caught.
//!
//! `tests/golden/manifest.tsv` lists each case (scene and flags). References are linear PFM files
//! in `tests/golden/`. The renderer is deterministic, so on the machine that blessed them the
//! images match bit for bit; the tolerance only absorbs floating-point differences between
//! compilers and CPUs: at most 0.2% of pixels may differ by more than 1/255 in some channel, and
//! no pixel by more than 0.25. To bless new references after an intended change:
//! `WHITTED_BLESS=1 cargo test -p whitted-cli --test golden`, then look at the diff images.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read_pfm(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // Header: "PF\n<w> <h>\n<scale>\n", then little-endian floats, bottom row first.
    let mut fields = Vec::new();
    let mut start = 0;
    let mut i = 0;
    while fields.len() < 4 {
        if bytes[i].is_ascii_whitespace() {
            if i > start {
                fields.push(String::from_utf8_lossy(&bytes[start..i]).into_owned());
            }
            start = i + 1;
        }
        i += 1;
    }
    assert_eq!(fields[0], "PF");
    let (w, h): (usize, usize) = (fields[1].parse().unwrap(), fields[2].parse().unwrap());
    assert!(fields[3].parse::<f32>().unwrap() < 0.0, "little-endian PFM");
    let data: Vec<f32> = bytes[start..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(data.len(), w * h * 3);
    (w, h, data)
}

#[test]
fn example_scenes_match_their_golden_images() {
    let root = root();
    let manifest = std::fs::read_to_string(root.join("tests/golden/manifest.tsv")).unwrap();
    let bless = std::env::var_os("WHITTED_BLESS").is_some();
    let tmp = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    let mut n_cases = 0;
    for line in manifest
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let cols: Vec<&str> = line.split('\t').collect();
        let (name, scene, flags) = (cols[0], cols[1], cols[2]);
        n_cases += 1;
        let out = tmp.path().join(format!("{name}.pfm"));
        let status = Command::new(env!("CARGO_BIN_EXE_whitted"))
            .current_dir(&root)
            .args(["render", scene, "-q", "-o"])
            .arg(&out)
            .args(flags.split_whitespace())
            .status()
            .unwrap();
        assert!(status.success(), "{name}: render failed");
        let reference = root.join(format!("tests/golden/{name}.pfm"));
        if bless {
            std::fs::copy(&out, &reference).unwrap();
            continue;
        }
        let (w, h, got) = read_pfm(&out);
        let (rw, rh, want) = read_pfm(&reference);
        assert_eq!((w, h), (rw, rh), "{name}: size");
        let mut over = 0usize;
        let mut worst = 0.0f32;
        for (g, r) in got.chunks_exact(3).zip(want.chunks_exact(3)) {
            let d = (0..3).map(|c| (g[c] - r[c]).abs()).fold(0.0f32, f32::max);
            let d = if d.is_nan() { f32::INFINITY } else { d };
            if d > 1.0 / 255.0 {
                over += 1;
            }
            worst = worst.max(d);
        }
        let frac = over as f64 / (w * h) as f64;
        if frac > 0.002 || worst > 0.25 {
            failures.push(format!(
                "{name}: {:.3}% of pixels differ by more than 1/255, worst {worst}",
                frac * 100.0
            ));
        }
    }
    assert!(n_cases >= 10);
    assert!(
        failures.is_empty(),
        "golden images differ:\n{}",
        failures.join("\n")
    );
}
