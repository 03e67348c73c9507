//! End-to-end tests of the `whitted` binary: rendering, `info`, and bad input.
//!
//! Every malformed scene must give exit code 2, a message naming the file, line and column and
//! what was expected, and no output file. These run the real binary in a temporary directory (the
//! ripgrep `tests/util.rs` pattern).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

struct TestDir {
    dir: tempfile::TempDir,
}

impl TestDir {
    fn new() -> TestDir {
        TestDir {
            dir: tempfile::tempdir().expect("temp dir"),
        }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn write(&self, name: &str, contents: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, contents).expect("write test file");
        p
    }

    fn whitted(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_whitted"))
            .current_dir(self.dir.path())
            .args(args)
            .output()
            .expect("run whitted")
    }
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A valid scene; the malformed ones are edits of it.
const GOOD: &str = r#"version = 1

[render]
width = 32
height = 24

[camera]
type = "perspective"
from = [0, 1, -5]
look_at = [0, 0.5, 0]
fov = 40

[materials.red]
diffuse = [0.8, 0.1, 0.1]

[[lights]]
type = "point"
position = [0, 5, -3]

[[objects]]
type = "sphere"
center = [0, 0.5, 0]
radius = 0.5
material = "red"
"#;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn renders_a_valid_scene_and_reports_rays() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    let o = t.whitted(&[
        "render",
        "s.toml",
        "-o",
        "out.png",
        "--aov",
        "depth,normal,albedo,rays",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "out.png",
        "out.depth.png",
        "out.normal.png",
        "out.albedo.png",
        "out.rays.png",
    ] {
        assert!(t.path(f).is_file(), "{f} written");
    }
    let e = stderr(&o);
    assert!(e.contains("rendered 32x24 in"), "{e}");
    assert!(
        e.contains("camera 768,") || e.contains("camera 768 "),
        "one camera ray per pixel: {e}"
    );
    assert!(e.contains("Mrays/s"), "{e}");
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(t.dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn default_output_is_the_scene_name_as_png() {
    let t = TestDir::new();
    t.write("ball.toml", GOOD);
    let o = t.whitted(&["render", "ball.toml", "--size", "8x6", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(t.path("ball.png").is_file());
    assert!(stderr(&o).is_empty(), "quiet");
}

#[test]
fn exr_and_pfm_outputs() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    for out in ["o.exr", "o.pfm"] {
        let o = t.whitted(&["render", "s.toml", "-o", out, "-q"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(t.path(out)).unwrap();
        if out.ends_with(".exr") {
            assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "EXR magic number");
        } else {
            assert!(bytes.starts_with(b"PF\n32 24\n-1"), "PFM header");
            assert_eq!(bytes.len(), "PF\n32 24\n-1.0\n".len() + 32 * 24 * 3 * 4);
        }
    }
}

#[test]
fn info_counts_the_scene() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    let o = t.whitted(&["info", "s.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("1 analytic, 0 triangles, 0 instances"),
        "{out}"
    );
    assert!(out.contains("lights     1"), "{out}");
    // The memory a render of the scene's size takes at its peak: the finished image's 12 bytes a
    // pixel, 4 for the file's encoding and the bands of sums open while tracing (which depend
    // on the cores), less than the 44 of a film of the whole image.
    t.write(
        "m.toml",
        &GOOD
            .replace("width = 32", "width = 1000")
            .replace("height = 24", "height = 1000"),
    );
    let o = t.whitted(&["info", "m.toml"]);
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("memory     about "))
        .expect(&out);
    let mb: f64 = line["memory     about ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(line.contains(" MB at the render's peak ("), "{line}");
    assert!((16.0..44.0).contains(&mb), "{line}");
    let per_pixel = line.split('(').nth(1).unwrap().split(' ').next().unwrap();
    assert_eq!(per_pixel, (mb as u64).to_string(), "{line}");
    assert!(out.contains("materials  1 (red)"), "{out}");
    assert!(
        out.contains("[-0.5000, 0.0000, -0.5000] .. [0.5000, 1.0000, 0.5000]"),
        "{out}"
    );
}

/// The reports on standard output (`info`, `diff`) to a reader that has gone away, as in
/// `whitted info s.toml | head -1`: no panic (`println!` panicked), and the command still does
/// the rest of its work and exits as it would have. The pipe's reading end is closed before the
/// command starts, so every write to it fails.
#[test]
fn a_closed_standard_output_is_not_a_panic() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    let run = |args: &[&str]| {
        let (reader, writer) = std::io::pipe().expect("pipe");
        drop(reader);
        Command::new(env!("CARGO_BIN_EXE_whitted"))
            .current_dir(t.dir.path())
            .args(args)
            .stdout(writer)
            .output()
            .expect("run whitted")
    };
    let o = run(&["info", "s.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    // Two images that differ: the sphere red, then green.
    t.write(
        "g.toml",
        &GOOD.replace("[0.8, 0.1, 0.1]", "[0.1, 0.8, 0.1]"),
    );
    for (scene, out) in [("s.toml", "a.png"), ("g.toml", "b.png")] {
        let o = t.whitted(&["render", scene, "--size", "8x6", "-o", out]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // The heat map is still written and the limit still checked (the images differ).
    let o = run(&[
        "diff",
        "a.png",
        "b.png",
        "--heatmap",
        "h.png",
        "--fail-above",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("above the limit"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    assert!(t.path("h.png").is_file());
}

/// The memory this machine may still give a process (`MemAvailable + SwapFree`), if known.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kb = |name: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(name))?;
        line.split_whitespace().nth(1)?.parse().ok()
    };
    Some((kb("MemAvailable:")? + kb("SwapFree:").unwrap_or(0)) * 1024)
}

/// A size whose image does not fit is refused before any work (it had been ended by the
/// kernel's out-of-memory killer, with no message, after a minute of rendering), and nothing is
/// written. 32768×32768 with every output variable needs 77 GB (a merge's whole film 47, a part
/// of all of it 69); on a machine with more the test says so and checks nothing.
#[test]
fn a_size_the_machine_cannot_hold_is_refused_before_rendering() {
    let need = 32768u64 * 32768 * 72;
    match available_memory() {
        Some(have) if have < need => {}
        other => {
            eprintln!("skipped: {other:?} bytes available, {need} needed to refuse");
            return;
        }
    }
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    // Exit code 1 and a message containing `text`.
    let refused = |o: &Output, text: &str| {
        assert_eq!(o.status.code(), Some(1), "{}", stderr(o));
        assert!(stderr(o).contains(text), "{}", stderr(o));
    };
    let all_aovs = "depth,normal,albedo,rays,samples,ao";
    let o = t.whitted(&[
        "render",
        "s.toml",
        "--size",
        "32768x32768",
        "--aov",
        all_aovs,
        "-o",
        "big.png",
    ]);
    // 56 bytes a pixel of image and variables (a normal takes 16), 16 for writing them, and
    // the bands of sums (about 0.1 GB per two cores).
    refused(
        &o,
        "a 32768x32768 render with 6 output variables needs about 77.",
    );
    refused(&o, " GB of memory (72 bytes per pixel)");
    refused(&o, "render it at a smaller size");
    assert!(!t.path("big.png").exists());
    // So is a part that is most of it (a part's tiles and then its file's bytes are held).
    let part = |tile: &str, out: &str| {
        t.whitted(&[
            "render",
            "s.toml",
            "--size",
            "32768x32768",
            "--tile",
            tile,
            "-o",
            out,
        ])
    };
    refused(&part("0/1", "all.wtile"), "--tile I/N with a larger N");
    assert!(!t.path("all.wtile").exists());
    // Merging parts of such a render is refused alike, once the first part is read: the film
    // and the part it holds, about 8 MB more. One part of 4096 is small to render.
    let o = part("0/4096", "p.wtile");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = t.whitted(&["merge", "p.wtile", "-o", "big.png"]);
    refused(&o, "a 32768x32768 merge needs about 47.3 GB of memory");
    assert!(!t.path("big.png").exists());
}

#[test]
fn help_has_an_example_for_every_subcommand() {
    let t = TestDir::new();
    for sub in ["render", "info"] {
        let o = t.whitted(&[sub, "--help"]);
        assert!(o.status.success());
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(out.contains("Example"), "{sub} --help: {out}");
        assert!(
            out.contains(&format!("whitted {sub} ")),
            "{sub} --help shows a command line"
        );
    }
}

/// Replaces `from` in the good scene by `to`, runs it, and checks the error.
fn check_bad(edit: (&str, &str), line: usize, expect: &str) {
    let t = TestDir::new();
    assert!(GOOD.contains(edit.0), "test edit must apply: {}", edit.0);
    let src = GOOD.replacen(edit.0, edit.1, 1);
    t.write("bad.toml", &src);
    let o = t.whitted(&["render", "bad.toml", "-o", "out.png"]);
    let e = stderr(&o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "exit code 2 for {edit:?}; stderr: {e}"
    );
    assert!(
        e.contains(&format!("bad.toml:{line}:")),
        "names file and line {line}: {e}"
    );
    assert!(e.contains(expect), "message contains {expect:?}: {e}");
    assert!(e.contains('^'), "points at the column: {e}");
    assert!(!t.path("out.png").exists(), "no output file on error");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn bad_toml_syntax() {
    check_bad(("fov = 40", "fov = [40"), 13, "invalid array\nexpected `]`");
}

#[test]
fn unsupported_version() {
    check_bad(
        ("version = 1", "version = 7"),
        1,
        "unsupported scene version 7",
    );
}

#[test]
fn missing_version() {
    check_bad(("version = 1\n", "\n"), 1, "missing field `version`");
}

#[test]
fn unknown_material() {
    check_bad(
        ("material = \"red\"", "material = \"blue\""),
        24,
        "unknown material `blue` (defined: red)",
    );
}

#[test]
fn negative_radius() {
    check_bad(
        ("radius = 0.5", "radius = -2"),
        23,
        "expected a positive radius, found -2",
    );
}

#[test]
fn radius_not_a_number() {
    check_bad(
        ("radius = 0.5", "radius = \"big\""),
        23,
        "invalid type: string \"big\", expected f64",
    );
}

#[test]
fn nan_in_a_vector() {
    check_bad(
        ("center = [0, 0.5, 0]", "center = [nan, 0.5, 0]"),
        22,
        "expected a finite number, found NaN",
    );
}

#[test]
fn vector_with_two_numbers() {
    check_bad(
        ("center = [0, 0.5, 0]", "center = [0, 0.5]"),
        22,
        "expected three numbers [x, y, z], found 2 numbers",
    );
}

#[test]
fn colour_with_four_numbers() {
    check_bad(
        ("diffuse = [0.8, 0.1, 0.1]", "diffuse = [0.8, 0.1, 0.1, 1]"),
        14,
        "expected a colour [r, g, b], found 4 numbers",
    );
}

#[test]
fn unknown_object_type() {
    check_bad(
        ("type = \"sphere\"", "type = \"cylinder\""),
        21,
        "unknown object type `cylinder`, expected one of: sphere, plane",
    );
}

#[test]
fn misspelt_field() {
    check_bad(
        ("radius = 0.5", "raduis = 0.5"),
        23,
        "unknown field `raduis`",
    );
}

#[test]
fn field_of_another_shape() {
    check_bad(
        ("radius = 0.5", "radius = 0.5\nnormal = [0, 1, 0]"),
        24,
        "a sphere has no field `normal`",
    );
}

#[test]
fn camera_without_fov() {
    check_bad(("fov = 40\n", ""), 7, "a perspective camera needs `fov`");
}

#[test]
fn fov_out_of_range() {
    check_bad(
        ("fov = 40", "fov = 200"),
        11,
        "strictly between 0 and 180 degrees, found 200",
    );
}

#[test]
fn unknown_ior_preset() {
    check_bad(
        (
            "diffuse = [0.8, 0.1, 0.1]",
            "diffuse = [0.8, 0.1, 0.1]\nior = \"unobtainium\"",
        ),
        15,
        "unknown index-of-refraction preset `unobtainium`",
    );
}

#[test]
fn absurd_image_size() {
    check_bad(
        ("width = 32", "width = 1000000"),
        4,
        "expected a width in pixels between 1 and 32768, found 1000000",
    );
}

#[test]
fn missing_mesh_file() {
    check_bad(
        (
            "type = \"sphere\"\ncenter = [0, 0.5, 0]\nradius = 0.5",
            "type = \"mesh\"\nfile = \"nowhere/bunny.obj\"",
        ),
        22,
        "mesh file `nowhere/bunny.obj` not found",
    );
}

#[test]
fn inline_mesh_with_an_index_out_of_range() {
    check_bad(
        (
            "type = \"sphere\"\ncenter = [0, 0.5, 0]\nradius = 0.5",
            "type = \"mesh\"\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0, 1, 3]]",
        ),
        23,
        "triangle 0 has index out of range [0, 1, 3]: expected indices from 0 to 2",
    );
}

#[test]
fn unknown_light_type() {
    check_bad(
        ("type = \"point\"", "type = \"laser\""),
        17,
        "unknown light type `laser`",
    );
}

#[test]
fn singular_transform() {
    check_bad(
        (
            "radius = 0.5",
            "radius = 0.5\ntransform = [{ scale = [1, 0, 1] }]",
        ),
        24,
        "this transform is singular",
    );
}

#[test]
fn malformed_obj_file_names_the_mesh() {
    let t = TestDir::new();
    t.write("broken.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
    let src = GOOD.replacen(
        "type = \"sphere\"\ncenter = [0, 0.5, 0]\nradius = 0.5",
        "type = \"mesh\"\nfile = \"broken.obj\"",
        1,
    );
    t.write("bad.toml", &src);
    let o = t.whitted(&["render", "bad.toml", "-o", "out.png"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("bad.toml:22:") && e.contains("cannot load mesh `broken.obj`"),
        "{e}"
    );
    // And where in the mesh file: the face's third index.
    assert!(
        e.contains("broken.obj:4:7: expected a vertex position index"),
        "{e}"
    );
    assert!(!t.path("out.png").exists());
}

#[test]
fn missing_scene_file() {
    let t = TestDir::new();
    let o = t.whitted(&["render", "nope.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("nope.toml: cannot read the file: No such file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn unwritable_output_directory_fails_before_rendering_and_writes_nothing() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    let o = t.whitted(&["render", "s.toml", "-o", "no/such/dir/out.png"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("cannot write no/such/dir/out.png: directory no/such/dir does not exist"),
        "{e}"
    );
    assert!(!e.contains("rendered"), "fails before rendering: {e}");
}

#[test]
fn unknown_output_format() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    let o = t.whitted(&["render", "s.toml", "-o", "out.jpg"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown extension \".jpg\" (supported: .png, .exr, .pfm)"),
        "{}",
        stderr(&o)
    );
    assert!(!t.path("out.jpg").exists());
}

#[test]
fn bad_size_flag() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    let o = t.whitted(&["render", "s.toml", "--size", "0x10"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the width must be between 1 and"),
        "{}",
        stderr(&o)
    );
}

/// Negative and malformed numbers reach the flags' own checks and say what is wrong: `-1` had
/// been taken for an unknown flag ("unexpected argument '-1' found").
#[test]
fn bad_numeric_flags_say_what_is_wrong() {
    let t = TestDir::new();
    t.write("s.toml", GOOD);
    for (flag, value, says) in [
        ("--ao", "-3", "expected a whole number ≥ 0, found -3"),
        ("--spp", "-4", "expected a whole number ≥ 0, found -4"),
        ("--max-depth", "1x", "expected a whole number, found `1x`"),
        (
            "--tile-size",
            "99999999999",
            "99999999999 is too large (at most 4294967295)",
        ),
        (
            "--min-weight",
            "-1",
            "min_weight -1 must be a finite number ≥ 0",
        ),
        (
            "--ao-distance",
            "-1",
            "the ambient-occlusion distance must be positive, found -1",
        ),
    ] {
        let o = t.whitted(&["render", "s.toml", flag, value, "-o", "x.png"]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{flag} {value}: {}", stderr(&o));
        assert!(!t.path("x.png").exists());
    }
}

#[test]
fn the_example_scenes_all_load() {
    let dir = repo_root().join("scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let o = Command::new(env!("CARGO_BIN_EXE_whitted"))
                .args(["info"])
                .arg(&p)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}: {}", p.display(), stderr(&o));
            n += 1;
        }
    }
    assert!(n >= 1);
}
