//! The MIT 6.837 suite as a regression test: every row of `cases.tsv` is rendered by
//! `whitted 6837` with the handout's flags, from the scene's folder, and compared with its
//! reference image by the suite README's rule: the fraction of pixels differing by more than
//! 8/255 in some channel must be at most max(0.02, 1.5 × pair_disagreement).
//!
//! - every `consensus` row must pass, except the rows of [`KNOWN_FAILURES`], each with the reason
//!   shown by evidence; the test asserts that list is exactly the set that fails;
//! - `loose`, `heldout` and `noref` rows must render without error.
//!
//! The suite lives outside the repository, in `../shared/suites/mit6837` next to the checkout, or
//! wherever `WHITTED_MIT6837_SUITE` points. The test writes a report, one HTML page per
//! assignment with ours, the reference and their difference side by side, to
//! `target/mit6837-report/index.html` (in `CARGO_TARGET_DIR` when set, or `WHITTED_MIT6837_REPORT`):
//!
//! ```text
//! cargo test -p whitted-cli --test mit6837_suite -- --nocapture
//! WHITTED_MIT6837_ONLY=output4_,depth1_ cargo test -p whitted-cli --test mit6837_suite   # some rows
//! ```

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Consensus rows that fail, with the evidence for why the reference cannot be matched.
const KNOWN_FAILURES: &[(&str, &str)] = &[];

/// A channel difference above this many 255ths makes a pixel count as different.
const CHANNEL_TOLERANCE: i32 = 8;
/// The smallest allowed fraction of differing pixels.
const MIN_ALLOWED_FRACTION: f64 = 0.02;
/// Runs longer than this are named in the output, to see where the suite's time goes.
const SLOW_RUN_SECONDS: f64 = 5.0;
/// How many times the reference's own noise floor is allowed.
const PAIR_FACTOR: f64 = 1.5;

#[derive(Clone, Debug)]
struct Case {
    id: String,
    scene: String,
    args: String,
    kind: String,
    reference: String,
    status: String,
    pair_disagreement: f64,
    concepts: String,
}

fn suite_dir() -> PathBuf {
    if let Ok(p) = std::env::var("WHITTED_MIT6837_SUITE") {
        return PathBuf::from(p);
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/suites/mit6837")
}

fn report_dir() -> PathBuf {
    if let Ok(p) = std::env::var("WHITTED_MIT6837_REPORT") {
        return PathBuf::from(p);
    }
    // In the build's target directory, wherever the user put it.
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target"),
        PathBuf::from,
    );
    target.join("mit6837-report")
}

fn read_cases(suite: &Path) -> Vec<Case> {
    let tsv = std::fs::read_to_string(suite.join("cases.tsv")).unwrap_or_else(|e| {
        panic!(
            "cannot read {}/cases.tsv ({e}); set WHITTED_MIT6837_SUITE to the suite folder",
            suite.display()
        )
    });
    let mut lines = tsv.lines();
    let header: Vec<&str> = lines.next().expect("a header").split('\t').collect();
    assert_eq!(
        header,
        [
            "id",
            "scene",
            "args",
            "kind",
            "reference",
            "status",
            "pair_disagreement",
            "concepts"
        ]
    );
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert_eq!(f.len(), 8, "row `{l}`");
            Case {
                id: f[0].into(),
                scene: f[1].into(),
                args: f[2].into(),
                kind: f[3].into(),
                reference: f[4].into(),
                status: f[5].into(),
                pair_disagreement: f[6].parse().expect("a number"),
                concepts: f[7].into(),
            }
        })
        .collect()
}

/// 8-bit RGB pixels, top row first.
struct Rgb8 {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

fn read_png(path: &Path) -> Rgb8 {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
        .to_rgb8();
    Rgb8 {
        width: img.width(),
        height: img.height(),
        data: img.into_raw(),
    }
}

/// The fraction of pixels that differ by more than the tolerance in some channel, and a
/// difference picture (differing pixels red, the others a dim grey of the reference).
fn compare(ours: &Rgb8, reference: &Rgb8) -> (f64, Vec<u8>) {
    if (ours.width, ours.height) != (reference.width, reference.height) {
        return (1.0, [255, 0, 255].repeat(reference.data.len() / 3));
    }
    let mut differing = 0usize;
    let mut diff = Vec::with_capacity(ours.data.len());
    for (a, b) in ours
        .data
        .chunks_exact(3)
        .zip(reference.data.chunks_exact(3))
    {
        let bad = (0..3).any(|k| (a[k] as i32 - b[k] as i32).abs() > CHANNEL_TOLERANCE);
        if bad {
            differing += 1;
            diff.extend_from_slice(&[255, 0, 0]);
        } else {
            let grey = ((b[0] as u32 + b[1] as u32 + b[2] as u32) / 9) as u8;
            diff.extend_from_slice(&[grey, grey, grey]);
        }
    }
    (differing as f64 / (ours.data.len() / 3) as f64, diff)
}

fn allowed(case: &Case) -> f64 {
    MIN_ALLOWED_FRACTION.max(PAIR_FACTOR * case.pair_disagreement)
}

#[derive(Debug)]
enum Outcome {
    /// Compared: the fraction of differing pixels, and a remark for the report (the reference
    /// has another size than the row's flags ask for, so every pixel counts as different).
    Compared(f64, Option<String>),
    /// Rendered; no reference to compare with.
    Rendered,
    /// Something went wrong.
    Error(String),
}

#[test]
fn every_row_of_the_suite() {
    let suite = suite_dir();
    let mut cases = read_cases(&suite);
    // `WHITTED_MIT6837_ONLY=output4_,depth1_01` restricts the run to the rows whose id starts
    // with one of the prefixes, for quick iteration; the assertions then cover those rows only.
    let only: Option<Vec<String>> = std::env::var("WHITTED_MIT6837_ONLY")
        .ok()
        .map(|v| v.split(',').map(|p| p.trim().to_string()).collect());
    let selected = |id: &str| {
        only.as_ref()
            .is_none_or(|o| o.iter().any(|p| id.starts_with(p.as_str())))
    };
    for (id, _) in KNOWN_FAILURES {
        assert!(
            cases.iter().any(|c| c.id == *id),
            "KNOWN_FAILURES names {id}, which is not a row of cases.tsv"
        );
    }
    cases.retain(|c| selected(&c.id));
    let report = report_dir();
    let images = report.join("images");
    std::fs::create_dir_all(&images).expect("the report folder");
    let exe = env!("CARGO_BIN_EXE_whitted");
    let started = Instant::now();

    // Rows sharing a scene and flags come from one run (its -output, -depth, -normals images).
    let mut runs: BTreeMap<(String, String), Vec<Case>> = BTreeMap::new();
    for c in &cases {
        runs.entry((c.scene.clone(), c.args.clone()))
            .or_default()
            .push(c.clone());
    }
    let mut outcomes: BTreeMap<String, (Case, Outcome)> = BTreeMap::new();
    for ((scene, args), rows) in &runs {
        let scene_path = suite.join(scene);
        let dir = scene_path.parent().expect("a folder").to_path_buf();
        let stem = &rows[0].id;
        let path_of = |kind: &str| -> PathBuf {
            match rows.iter().find(|r| r.kind == kind) {
                Some(r) => images.join(format!("{}.ours.png", r.id)),
                None => images.join(format!("{stem}.{kind}.ours.png")),
            }
        };
        let mut argv = vec![
            "6837".to_string(),
            "-input".to_string(),
            scene_path
                .file_name()
                .expect("a file")
                .to_string_lossy()
                .into_owned(),
        ];
        for word in args.split_whitespace() {
            let placeholder = ["out", "depth", "normals", "samples", "filter"]
                .into_iter()
                .find(|k| word == format!("{{{k}}}"));
            argv.push(match placeholder {
                Some("out") => path_of("output").display().to_string(),
                Some(k) => path_of(k).display().to_string(),
                None => word.to_string(),
            });
        }
        let run_started = Instant::now();
        let out = Command::new(exe)
            .args(&argv)
            .current_dir(&dir)
            .output()
            .expect("the whitted binary runs");
        let secs = run_started.elapsed().as_secs_f64();
        if secs > SLOW_RUN_SECONDS {
            println!("  slow: {} took {secs:.1} s", rows[0].id);
        }
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        for row in rows {
            let outcome = if !out.status.success() {
                Outcome::Error(format!("exit {:?}: {}", out.status.code(), stderr.trim()))
            } else if row.reference.is_empty() {
                Outcome::Rendered
            } else {
                let ours = read_png(&path_of(&row.kind));
                let reference = read_png(&suite.join(&row.reference));
                let (fraction, diff) = compare(&ours, &reference);
                let remark = ((ours.width, ours.height) != (reference.width, reference.height))
                    .then(|| {
                        format!(
                            "the reference is {}×{}, the row's flags render {}×{}: not comparable",
                            reference.width, reference.height, ours.width, ours.height
                        )
                    });
                std::fs::copy(
                    suite.join(&row.reference),
                    images.join(format!("{}.reference.png", row.id)),
                )
                .expect("copy the reference");
                image::save_buffer(
                    images.join(format!("{}.diff.png", row.id)),
                    &diff,
                    reference.width,
                    reference.height,
                    image::ExtendedColorType::Rgb8,
                )
                .expect("write the difference");
                Outcome::Compared(fraction, remark)
            };
            outcomes.insert(row.id.clone(), (row.clone(), outcome));
        }
    }
    let elapsed = started.elapsed();

    let mut failing_consensus = Vec::new();
    let mut errors = Vec::new();
    let (mut consensus_total, mut consensus_passed) = (0, 0);
    for (id, (case, outcome)) in &outcomes {
        match outcome {
            Outcome::Error(e) => errors.push(format!("{id}: {e}")),
            Outcome::Compared(f, _) if case.status == "consensus" => {
                consensus_total += 1;
                if *f <= allowed(case) {
                    consensus_passed += 1;
                } else {
                    failing_consensus.push(id.clone());
                }
            }
            _ => {}
        }
    }
    write_report(&report, &outcomes, consensus_passed, consensus_total);
    println!(
        "mit6837 suite: {consensus_passed}/{consensus_total} consensus rows pass, {} rows rendered, {} errors, in {:.1} s; report: {}",
        outcomes.len(),
        errors.len(),
        elapsed.as_secs_f64(),
        report.join("index.html").display()
    );
    for id in &failing_consensus {
        if let (case, Outcome::Compared(f, _)) = &outcomes[id] {
            println!("  FAIL {id}: {f:.4} > {:.4}", allowed(case));
        }
    }
    assert!(
        errors.is_empty(),
        "rows failed to render:\n{}",
        errors.join("\n")
    );
    let known: Vec<String> = KNOWN_FAILURES
        .iter()
        .filter(|k| selected(k.0))
        .map(|k| k.0.to_string())
        .collect();
    assert_eq!(
        failing_consensus, known,
        "consensus rows that fail (a bug to find, or a wrong reference to document in KNOWN_FAILURES)"
    );
}

fn write_report(
    report: &Path,
    outcomes: &BTreeMap<String, (Case, Outcome)>,
    passed: usize,
    total: usize,
) {
    let mut by_assignment: BTreeMap<String, Vec<&(Case, Outcome)>> = BTreeMap::new();
    for entry in outcomes.values() {
        let a = entry
            .0
            .scene
            .split('/')
            .nth(1)
            .unwrap_or("other")
            .to_string();
        by_assignment.entry(a).or_default().push(entry);
    }
    let style = "<style>body{font-family:sans-serif;background:#222;color:#ddd}\
        table{border-collapse:collapse}td{padding:4px;vertical-align:top;border-bottom:1px solid #444}\
        img{image-rendering:pixelated;width:200px}.fail{color:#f66}.pass{color:#6f6}.look{color:#fc6}</style>";
    let mut index = format!(
        "<!doctype html><meta charset=utf-8><title>whitted: MIT 6.837 suite</title>{style}\
         <h1>MIT 6.837 suite</h1><p>{passed}/{total} consensus rows pass. \
         A pixel differs when a channel is more than {CHANNEL_TOLERANCE}/255 off; a consensus row \
         passes when at most max({MIN_ALLOWED_FRACTION}, {PAIR_FACTOR} × pair disagreement) of its \
         pixels differ.</p><ul>"
    );
    for (a, entries) in &by_assignment {
        let _ = write!(
            index,
            "<li><a href=\"{a}.html\">{a}</a> ({} rows)</li>",
            entries.len()
        );
        let mut page = format!(
            "<!doctype html><meta charset=utf-8><title>{a}</title>{style}<p><a href=index.html>all</a></p>\
             <h1>{a}</h1><table><tr><th>case</th><th>ours</th><th>reference</th><th>difference (red: &gt; {CHANNEL_TOLERANCE}/255)</th></tr>"
        );
        for (case, outcome) in entries {
            let (verdict, class) = match outcome {
                Outcome::Compared(f, remark) => {
                    let limit = allowed(case);
                    let ok = *f <= limit;
                    let known = KNOWN_FAILURES.iter().find(|k| k.0 == case.id);
                    let class = match (case.status.as_str(), ok) {
                        ("consensus", true) => "pass",
                        ("consensus", false) => "fail",
                        _ => "look",
                    };
                    let mut why = match known {
                        Some((_, reason)) if !ok => format!("<br>known failure: {reason}"),
                        _ => String::new(),
                    };
                    if let Some(remark) = remark {
                        let _ = write!(why, "<br>{remark}");
                    }
                    (
                        format!(
                            "{:.2}% of pixels differ (limit {:.2}%){why}",
                            100.0 * f,
                            100.0 * limit
                        ),
                        class,
                    )
                }
                Outcome::Rendered => ("rendered; no reference shipped".into(), "look"),
                Outcome::Error(e) => (format!("error: {e}"), "fail"),
            };
            let img = |suffix: &str| {
                let name = format!("{}.{suffix}.png", case.id);
                if report.join("images").join(&name).is_file() {
                    format!("<img src=\"images/{name}\">")
                } else {
                    "—".to_string()
                }
            };
            let _ = write!(
                page,
                "<tr><td><b>{}</b><br>{}<br><code>{}</code><br>{} (pair disagreement {:.2}%)<br><span class={class}>{verdict}</span><br><small>{}</small></td><td>{}</td><td>{}</td><td>{}</td></tr>",
                case.id,
                case.scene,
                case.args,
                case.status,
                100.0 * case.pair_disagreement,
                case.concepts,
                img("ours"),
                img("reference"),
                img("diff"),
            );
        }
        page.push_str("</table>");
        std::fs::write(report.join(format!("{a}.html")), page).expect("write a report page");
    }
    index.push_str("</ul>");
    std::fs::write(report.join("index.html"), index).expect("write the report index");
}

/// Runs `whitted 6837 ARGS` in the suite folder `dir`.
fn course(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_whitted"))
        .arg("6837")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the whitted binary runs")
}

#[test]
fn grid_flag_does_not_change_the_image() {
    let dir = suite_dir().join("scenes/a6");
    let out = tempfile::tempdir().unwrap();
    let plain = out.path().join("plain.tga");
    let grid = out.path().join("grid.tga");
    let base = [
        "-input",
        "scene6_02_sphere_triangles.txt",
        "-size",
        "64",
        "64",
        "-shadows",
    ];
    let run = |extra: &[&str], to: &Path| {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let to = to.display().to_string();
        args.extend_from_slice(&["-output", &to]);
        let o = course(&dir, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&[], &plain);
    run(&["-grid", "10", "10", "10", "-stats"], &grid);
    let (a, b) = (
        std::fs::read(&plain).unwrap(),
        std::fs::read(&grid).unwrap(),
    );
    assert_eq!(a.len(), 18 + 64 * 64 * 3, "an uncompressed 24-bit TGA");
    assert!(a == b, "-grid changed the image");
}

#[test]
fn help_prints_the_usage_with_an_example() {
    let o = course(Path::new("."), &["--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("whitted 6837 -input SCENE.txt -size W H -output OUT.tga|OUT.png"),
        "{text}"
    );
    assert!(
        text.contains(
            "Example:\n  cd scenes/a4 && whitted 6837 -input scene4_04_reflective_sphere.txt"
        ),
        "{text}"
    );
}

#[test]
fn a_malformed_scene_is_a_clear_error_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.txt"),
        "OrthographicCamera {\n  center 0 0 oops\n",
    )
    .unwrap();
    let o = course(
        dir.path(),
        &["-input", "bad.txt", "-size", "8", "8", "-output", "o.png"],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: bad.txt:2:14: expected a number (z of center), found `oops`"),
        "{err}"
    );
    assert!(!dir.path().join("o.png").exists());
}

#[test]
fn course_scenes_also_render_through_whitted_render() {
    let dir = suite_dir().join("scenes/a4");
    let out = tempfile::tempdir().unwrap();
    let png = out.path().join("glass.png");
    let o = Command::new(env!("CARGO_BIN_EXE_whitted"))
        .args([
            "render",
            "scene4_07_transparent_sphere_1.0.txt",
            "--size",
            "32x32",
        ])
        .args(["--fresnel", "exact", "--quiet", "-o"])
        .arg(&png)
        .current_dir(&dir)
        .output()
        .expect("the whitted binary runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = read_png(&png);
    assert_eq!((img.width, img.height), (32, 32));
    assert!(img.data.iter().any(|&v| v > 0), "not a black image");
}

/// A white half-plane on black, seen by an orthographic camera of `SIZE` world units over a
/// `W`×`W` image: the pixel (x, y) spans world x from (x/W − ½)·SIZE, y downwards from the top.
mod edge {
    pub(crate) const W: u32 = 16;
    pub(crate) const SIZE: f64 = 4.0;
    /// A point of the edge and its angle.
    const P0: (f64, f64) = (0.13, -0.07);
    const ANGLE_DEG: f64 = 27.0;

    fn normal() -> (f64, f64) {
        let a = ANGLE_DEG.to_radians();
        (-a.sin(), a.cos())
    }

    /// Whether the film point (fx, fy), in pixels from the top left, sees the white side.
    pub(crate) fn inside(fx: f64, fy: f64) -> bool {
        let x = (fx / W as f64 - 0.5) * SIZE;
        let y = (0.5 - fy / W as f64) * SIZE;
        let n = normal();
        n.0 * (x - P0.0) + n.1 * (y - P0.1) < 0.0
    }

    /// The scene: one triangle covering the side n·(p − p0) < 0 far beyond the image, facing the
    /// camera; no lights, so the course's ambient is white.
    pub(crate) fn scene() -> String {
        let a = ANGLE_DEG.to_radians();
        let (d, n) = ((a.cos(), a.sin()), normal());
        let p = |s: f64, t: f64| (P0.0 + s * d.0 + t * n.0, P0.1 + s * d.1 + t * n.1);
        let (a, b, c) = (p(-50.0, 0.0), p(0.0, -50.0), p(50.0, 0.0));
        format!(
            "OrthographicCamera {{ center 0 0 10 direction 0 0 -1 up 0 1 0 size {SIZE} }}\n\
             Background {{ color 0 0 0 }}\n\
             Materials {{ numMaterials 1 PhongMaterial {{ diffuseColor 1 1 1 }} }}\n\
             Group {{ numObjects 1 MaterialIndex 0 Triangle {{ vertex0 {} {} 0 vertex1 {} {} 0 vertex2 {} {} 0 }} }}\n",
            a.0, a.1, b.0, b.1, c.0, c.1
        )
    }

    /// The true fraction of pixel (x, y) on the white side (256 × 256 point tests).
    pub(crate) fn coverage(x: u32, y: u32) -> f64 {
        let k = 256;
        let mut n = 0;
        for j in 0..k {
            for i in 0..k {
                let (fx, fy) = (
                    x as f64 + (i as f64 + 0.5) / k as f64,
                    y as f64 + (j as f64 + 0.5) / k as f64,
                );
                n += inside(fx, fy) as u32;
            }
        }
        n as f64 / (k * k) as f64
    }
}

/// Renders the half-plane with `flags` and returns the grey of each pixel in [0, 1].
fn render_edge(dir: &Path, flags: &str) -> Vec<f64> {
    let out = dir.join("edge.png");
    let size = edge::W.to_string();
    let mut args = vec!["-input", "edge.txt", "-size", &size, &size];
    args.extend(flags.split_whitespace());
    let out_s = out.display().to_string();
    args.extend(["-output", &out_s]);
    let o = course(dir, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = read_png(&out);
    assert_eq!((img.width, img.height), (edge::W, edge::W));
    img.data
        .chunks_exact(3)
        .map(|p| {
            assert!(p[0] == p[1] && p[1] == p[2], "grey pixels, found {p:?}");
            p[0] as f64 / 255.0
        })
        .collect()
}

fn edge_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("edge.txt"), edge::scene()).unwrap();
    dir
}

#[test]
fn more_samples_per_pixel_bring_an_edge_closer_to_its_true_coverage() {
    let dir = edge_dir();
    let w = edge::W;
    let coverage: Vec<f64> = (0..w * w).map(|i| edge::coverage(i % w, i / w)).collect();
    let mean_error = |flags: &str| {
        let img = render_edge(dir.path(), flags);
        img.iter()
            .zip(&coverage)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / (w * w) as f64
    };
    let centre = mean_error("");
    let errors: Vec<f64> = [4, 16, 64]
        .iter()
        .map(|n| mean_error(&format!("-uniform_samples {n} -box_filter 0.5")))
        .collect();
    println!(
        "mean |error| against the true coverage: centre {centre:.4}, uniform 4/16/64 {errors:?}"
    );
    // One ray per pixel is 0 or 1: on the ~16 edge pixels of 256 the error averages ~¼.
    assert!(centre > 0.01, "{centre}");
    assert!(errors[0] < centre && errors[1] < errors[0] && errors[2] < errors[1]);
    // 64 grid samples: a coverage error of at most ~1/16 on the edge pixels, and truncation to
    // 8 bits (< 1/255) everywhere.
    assert!(errors[2] < 0.006, "{errors:?}");
    let jittered = mean_error("-jittered_samples 16");
    assert!(
        jittered < 0.5 * centre,
        "jittered {jittered} vs centre {centre}"
    );
}

/// A filter's weight for the offset (dx, dy) of a sample from a pixel's centre.
type Weight = dyn Fn(f64, f64) -> f64;

#[test]
fn sampler_and_filter_flags_follow_the_courses_definitions() {
    let dir = edge_dir();
    let w = edge::W as i64;
    // -uniform_samples 16: the centres of a 4 × 4 grid in each pixel.
    let samples = |x: i64, y: i64| -> Vec<(f64, f64)> {
        let mut s = Vec::new();
        for b in 0..4 {
            for a in 0..4 {
                s.push((
                    x as f64 + (a as f64 + 0.5) / 4.0,
                    y as f64 + (b as f64 + 0.5) / 4.0,
                ));
            }
        }
        s
    };
    // Each pixel: Σ w·inside / Σ w over the samples of the pixels within `reach`, with the weight
    // of the offset from the pixel's centre.
    let expected = |reach: i64, weight: &Weight| -> Vec<f64> {
        let mut out = Vec::new();
        for y in 0..w {
            for x in 0..w {
                let (mut sw, mut swl) = (0.0, 0.0);
                for ny in (y - reach).max(0)..=(y + reach).min(w - 1) {
                    for nx in (x - reach).max(0)..=(x + reach).min(w - 1) {
                        for (fx, fy) in samples(nx, ny) {
                            let wt = weight(fx - (x as f64 + 0.5), fy - (y as f64 + 0.5));
                            sw += wt;
                            swl += wt * edge::inside(fx, fy) as u32 as f64;
                        }
                    }
                }
                out.push(swl / sw);
            }
        }
        out
    };
    let cases: [(&str, i64, Box<Weight>); 4] = [
        ("-box_filter 0.5", 0, Box::new(|_, _| 1.0)),
        (
            "-box_filter 1.7",
            2,
            Box::new(|dx: f64, dy: f64| (dx.abs() <= 1.7 && dy.abs() <= 1.7) as u32 as f64),
        ),
        (
            "-tent_filter 1.5",
            1,
            Box::new(|dx: f64, dy: f64| (1.0 - dx.hypot(dy) / 1.5).max(0.0)),
        ),
        (
            "-gaussian_filter 1.0",
            2,
            Box::new(|dx: f64, dy: f64| (-(dx * dx + dy * dy) / 2.0).exp()),
        ),
    ];
    let mut images = Vec::new();
    for (filter, reach, weight) in &cases {
        let got = render_edge(dir.path(), &format!("-uniform_samples 16 {filter}"));
        let want = expected(*reach, weight.as_ref());
        for (i, (g, e)) in got.iter().zip(&want).enumerate() {
            // 8 bits, truncated as the course wrote them.
            assert!(
                (g - e).abs() <= 1.5 / 255.0,
                "{filter}: pixel ({}, {}) is {g:.4}, the course's definition gives {e:.4}",
                i as i64 % w,
                i as i64 / w
            );
        }
        images.push(got);
    }
    // The filters differ from each other: wider ones blur the edge over more pixels.
    let grey = |img: &Vec<f64>| img.iter().filter(|&&v| v > 0.02 && v < 0.98).count();
    assert!(grey(&images[0]) < grey(&images[2]) && grey(&images[2]) < grey(&images[3]));
}

#[test]
fn the_sample_picture_shows_the_samples_the_render_averaged() {
    let dir = suite_dir().join("scenes/a7");
    let out = tempfile::tempdir().unwrap();
    let (pic, img) = (out.path().join("s.png"), out.path().join("o.png"));
    let (pic_s, img_s) = (pic.display().to_string(), img.display().to_string());
    let o = course(
        &dir,
        &[
            "-input",
            "scene7_01_sphere_triangle.txt",
            "-size",
            "9",
            "9",
            "-uniform_samples",
            "4",
            "-render_samples",
            &pic_s,
            "20",
            "-output",
            &img_s,
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (pic, img) = (read_png(&pic), read_png(&img));
    assert_eq!((pic.width, pic.height), (180, 180));
    let at = |x: u32, y: u32| {
        let i = 3 * (y * 180 + x) as usize;
        [pic.data[i], pic.data[i + 1], pic.data[i + 2]]
    };
    for py in 0..9u32 {
        for px in 0..9u32 {
            // The film pixels alternate 0.2 grey and black, grey at the bottom left.
            let from_bottom = 8 - py;
            let back = if (px + from_bottom) % 2 == 0 { 51 } else { 0 };
            let mut dots = Vec::new();
            for y in 20 * py..20 * (py + 1) {
                for x in 20 * px..20 * (px + 1) {
                    if at(x, y) != [back; 3] {
                        dots.push((x - 20 * px, y - 20 * py, at(x, y)));
                    }
                }
            }
            // The 2 × 2 cell centres, ¼ and ¾ across, counted from the bottom of the pixel.
            let places: Vec<(u32, u32)> = dots.iter().map(|d| (d.0, d.1)).collect();
            assert_eq!(
                places,
                [(5, 4), (15, 4), (5, 14), (15, 14)],
                "pixel ({px}, {py})"
            );
            // The output pixel is their average (8-bit truncation on both sides).
            let i = 3 * (py * 9 + px) as usize;
            for c in 0..3 {
                let mean = dots.iter().map(|d| d.2[c] as f64).sum::<f64>() / 4.0;
                assert!(
                    (img.data[i + c] as f64 - mean).abs() <= 2.0,
                    "pixel ({px}, {py}) channel {c}: {} vs {mean}",
                    img.data[i + c]
                );
            }
        }
    }
}

#[test]
fn the_filter_picture_has_the_kernels_shape() {
    let out = tempfile::tempdir().unwrap();
    let dir = edge_dir();
    let pic = out.path().join("f.png");
    let pic_s = pic.display().to_string();
    let o = course(
        dir.path(),
        &[
            "-input",
            "edge.txt",
            "-size",
            "12",
            "12",
            "-tent_filter",
            "1.5",
            "-render_filter",
            &pic_s,
            "15",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pic = read_png(&pic);
    assert_eq!((pic.width, pic.height), (181, 181));
    let at = |x: u32, y: u32| {
        let i = 3 * (y * 181 + x) as usize;
        [pic.data[i], pic.data[i + 1], pic.data[i + 2]]
    };
    // The centre pixel of a 12 × 12 film is the 7th from the left and from the bottom: its centre
    // is at picture x 97.5 and, counted from the top, y 82.5.
    let row = 83u32;
    let dy = (180 - row) as f64 / 15.0 - 6.5;
    for x in 0..181u32 {
        let c = at(x, row);
        if x % 15 == 0 {
            assert_eq!(c, [0, 0, 255], "pixel border at {x}");
        } else if !(75..=120).contains(&x) {
            // Beyond the support radius ⌈1.5 − ½⌉ = 1 pixel.
            assert_eq!(c, [0, 0, 127], "outside the support at {x}");
        } else {
            let dx = x as f64 / 15.0 - 6.5;
            let w = (1.0 - dx.hypot(dy) / 1.5).max(0.0);
            assert!(c[0] == c[1] && c[1] == c[2], "grey at {x}: {c:?}");
            assert!(
                (c[0] as f64 - 255.0 * w).abs() <= 1.0,
                "the tent at {x}: {} vs {:.1}",
                c[0],
                255.0 * w
            );
        }
    }
    // The weight falls off from the centre pixel's centre on both sides.
    assert!(at(97, row)[0] > at(91, row)[0] && at(98, row)[0] > at(104, row)[0]);
}
