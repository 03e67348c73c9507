//! The MIT 6.837 suite as a regression test: every row of `cases.tsv` is rendered by
//! `whitted 6837` with the handout's flags, from the scene's folder, and compared with its
//! reference image by the suite README's rule: the fraction of pixels differing by more than
//! 8/255 in some channel must be at most max(0.02, 1.5 × pair_disagreement).
//!
//! - every `consensus` row must pass, except the rows of [`KNOWN_FAILURES`], each with the reason
//!   shown by evidence; the test asserts that list is exactly the set that fails;
//! - the rows of [`SLOW_UNTIL_BVH`] take minutes each without a BVH and are rendered only when
//!   `WHITTED_MIT6837_SLOW=1`; the test says so in its output;
//! - `loose`, `heldout` and `noref` rows must render without error;
//! - rows whose flags need supersampling or filtering must be refused with exit code 2 and the
//!   "not yet supported in this build" message, and are asserted to be exactly
//!   [`PENDING_ON_ANTI_ALIASING`].
//!
//! The suite lives outside the repository, in `../shared/suites/mit6837` next to the checkout, or
//! wherever `WHITTED_MIT6837_SUITE` points. The test writes a report, one HTML page per
//! assignment with ours, the reference and their difference side by side, to
//! `target/mit6837-report/index.html` (or `WHITTED_MIT6837_REPORT`):
//!
//! ```text
//! cargo test -p whitted-cli --test mit6837_suite -- --nocapture
//! WHITTED_MIT6837_ONLY=output4_,depth1_ cargo test -p whitted-cli --test mit6837_suite   # some rows
//! WHITTED_MIT6837_SLOW=1 cargo test -p whitted-cli --test mit6837_suite    # also SLOW_UNTIL_BVH
//! ```

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Consensus rows that fail, with the evidence for why the reference cannot be matched.
const KNOWN_FAILURES: &[(&str, &str)] = &[
    (
        "output6_18a",
        "the same scene and flags as output7_04a (the scene files are identical; 51% of pixels \
         differ from this row's reference); see there",
    ),
    (
        "output7_04a",
        "the floor is a Checkerboard of two Wood materials, whose formulas the handout left to \
         the student (FORMAT.md marks both [unverified] and says procedural references differ \
         widely); the geometry, glass and shadows match the reference, the wood grain and the \
         checker cells do not (49% of pixels differ). Two students happen to agree with each \
         other; no formula that the course documents reproduces them",
    ),
];

/// Rows that take minutes with whitted's current linear acceleration (13 852- and 40 000-triangle
/// meshes behind glass and shadows), rendered only when `WHITTED_MIT6837_SLOW=1` until the BVH of
/// issue 5 lands; then this list goes.
const SLOW_UNTIL_BVH: &[&str] = &["output6_07", "output6_18a", "output7_04a"];

/// Rows that need the samplers and filters of the anti-aliasing work, refused until it lands.
const PENDING_ON_ANTI_ALIASING: &[&str] = &[
    "samples7_01a",
    "samples7_01b",
    "samples7_01c",
    "samples7_01d",
    "samples7_01e",
    "samples7_01f",
    "samples7_01g",
    "samples7_01h",
    "samples7_01i",
    "filter7_01a",
    "filter7_01b",
    "filter7_01c",
    "filter7_01d",
    "filter7_01e",
    "filter7_01f",
    "filter7_01g",
    "filter7_01h",
    "filter7_01i",
    "samples7_01a_low_res",
    "samples7_01b_low_res",
    "samples7_01c_low_res",
    "filter7_01a_low_res",
    "filter7_01b_low_res",
    "filter7_01c_low_res",
    "output7_01a_low_res",
    "output7_01b_low_res",
    "output7_01c_low_res",
    "output7_01d_low_res",
    "output7_01e_low_res",
    "output7_01f_low_res",
    "output7_01g_low_res",
    "output7_01h_low_res",
    "output7_01i_low_res",
    "samples7_02a",
    "samples7_02b",
    "samples7_02c",
    "filter7_02a",
    "filter7_02b",
    "filter7_02c",
    "output7_02a",
    "output7_02b",
    "output7_02c",
    "output7_02d",
    "output7_02e",
    "output7_02f",
    "output7_02g",
    "output7_02h",
    "output7_02i",
    "output7_03b",
    "output7_03c",
    "output7_03d",
    "output7_04b",
    "output7_05b",
    "output7_05c",
    "output7_06b",
    "output8_10",
    "output8_11",
];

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
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/mit6837-report")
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
    /// Compared: the fraction of differing pixels.
    Compared(f64),
    /// Rendered; no reference to compare with.
    Rendered,
    /// Refused as needing anti-aliasing.
    Pending,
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
    let slow_too = std::env::var("WHITTED_MIT6837_SLOW").is_ok_and(|v| v == "1");
    for id in SLOW_UNTIL_BVH {
        assert!(
            cases.iter().any(|c| c.id == *id) || only.is_some(),
            "SLOW_UNTIL_BVH names {id}, which is not a row of cases.tsv"
        );
    }
    let skipped_slow: Vec<&str> = SLOW_UNTIL_BVH
        .iter()
        .copied()
        .filter(|id| !slow_too && cases.iter().any(|c| c.id == *id))
        .collect();
    cases.retain(|c| selected(&c.id) && !skipped_slow.contains(&c.id.as_str()));
    let selected = |id: &str| selected(id) && !skipped_slow.contains(&id);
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
            let outcome = if out.status.code() == Some(2)
                && stderr.contains("not yet supported in this build")
            {
                Outcome::Pending
            } else if !out.status.success() {
                Outcome::Error(format!("exit {:?}: {}", out.status.code(), stderr.trim()))
            } else if row.reference.is_empty() {
                Outcome::Rendered
            } else {
                let ours = read_png(&path_of(&row.kind));
                let reference = read_png(&suite.join(&row.reference));
                let (fraction, diff) = compare(&ours, &reference);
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
                Outcome::Compared(fraction)
            };
            outcomes.insert(row.id.clone(), (row.clone(), outcome));
        }
    }
    let elapsed = started.elapsed();

    let mut failing_consensus = Vec::new();
    let mut errors = Vec::new();
    let mut pending = Vec::new();
    let (mut consensus_total, mut consensus_passed) = (0, 0);
    for (id, (case, outcome)) in &outcomes {
        match outcome {
            Outcome::Error(e) => errors.push(format!("{id}: {e}")),
            Outcome::Pending => pending.push(id.clone()),
            Outcome::Compared(f) if case.status == "consensus" => {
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
        "mit6837 suite: {consensus_passed}/{consensus_total} renderable consensus rows pass, {} rows pending on anti-aliasing, {} errors, in {:.1} s; report: {}",
        pending.len(),
        errors.len(),
        elapsed.as_secs_f64(),
        report.join("index.html").display()
    );
    if !skipped_slow.is_empty() {
        println!(
            "  not rendered, slow until the BVH lands (WHITTED_MIT6837_SLOW=1 renders them): {}",
            skipped_slow.join(", ")
        );
    }
    for id in &failing_consensus {
        if let (case, Outcome::Compared(f)) = &outcomes[id] {
            println!("  FAIL {id}: {f:.4} > {:.4}", allowed(case));
        }
    }
    assert!(
        errors.is_empty(),
        "rows failed to render:\n{}",
        errors.join("\n")
    );
    let mut expected_pending: Vec<String> = PENDING_ON_ANTI_ALIASING
        .iter()
        .filter(|id| selected(id))
        .map(|s| s.to_string())
        .collect();
    expected_pending.sort();
    assert_eq!(
        pending, expected_pending,
        "the rows refused as needing anti-aliasing"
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
         <h1>MIT 6.837 suite</h1><p>{passed}/{total} renderable consensus rows pass. \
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
                Outcome::Compared(f) => {
                    let limit = allowed(case);
                    let ok = *f <= limit;
                    let known = KNOWN_FAILURES.iter().find(|k| k.0 == case.id);
                    let class = match (case.status.as_str(), ok) {
                        ("consensus", true) => "pass",
                        ("consensus", false) => "fail",
                        _ => "look",
                    };
                    let why = match known {
                        Some((_, reason)) if !ok => format!("<br>known failure: {reason}"),
                        _ => String::new(),
                    };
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
                Outcome::Pending => (
                    "pending on anti-aliasing (samplers, filters)".into(),
                    "look",
                ),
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
fn sampling_flags_are_refused_until_anti_aliasing_lands() {
    let o = course(
        Path::new("."),
        &[
            "-input",
            "x.txt",
            "-size",
            "9",
            "9",
            "-output",
            "o.tga",
            "-jittered_samples",
            "9",
            "-tent_filter",
            "1.5",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&o.stderr),
        "error: -jittered_samples 9, -tent_filter 1.5 not yet supported in this build: supersampling and filtering arrive with the anti-aliasing work\n"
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
