//! `whitted 6837`: the MIT 6.837 (Fall 2004) course's ray tracer command line, with its flags
//! spelled as the assignment handouts wrote them (single dash, positional values), e.g.
//!
//! ```text
//! whitted 6837 -input scene4_04_reflective_sphere.txt -size 200 200 -output out.tga \
//!     -shadows -bounces 3 -weight 0.01
//! ```
//!
//! clap cannot parse `-input F` style options, so this module has its own small parser. The
//! course's rendering rules are not special cases here: each flag selects a general option of
//! the core ([`RenderConfig`]):
//!
//! | course rule                                    | core option                               |
//! |------------------------------------------------|-------------------------------------------|
//! | no shadow rays without `-shadows`              | `shadows: ShadowMode::None`               |
//! | back faces black without `-shade_back`         | `back_faces: BackFaces::Black`            |
//! | `-bounces N` (default 0), `-weight W`          | `max_depth`, `min_weight`                 |
//! | weight is the colour vector's magnitude        | `prune: PruneMeasure::Magnitude`          |
//! | reflection/transmission weights without Fresnel| `force_fresnel: Some(Fresnel::None)`      |
//! | orthographic rays with t from −∞               | `Camera::see_behind` on the scene bounds  |
//!
//! The scene-side rules (white ambient without lights, the course's Blinn highlight, material
//! blends) belong to the course parser, `whitted_scene::mit6837`. Images are written as the
//! course wrote them (`tga.rs`).

use crate::tga::write_course_image;
use crate::Failure;
use std::path::{Path, PathBuf};
use whitted_core::render::{BackFaces, PruneMeasure};
use whitted_core::{render, Camera, Fresnel, RenderConfig, RenderOutput, ShadowMode};

mod grid;

/// The default of `-weight`: the handouts always give it, so the value is not the course's own
/// (unverified); branches weaker than 1% of the pixel are invisible in 8-bit images anyway.
pub(crate) const DEFAULT_WEIGHT: f32 = 0.01;

pub(crate) const USAGE: &str = "\
whitted 6837: render an MIT 6.837 (Fall 2004) course scene with the course's command line.

Usage:
  whitted 6837 -input SCENE.txt -size W H -output OUT.tga|OUT.png [options]

Options (as the assignment handouts spell them):
  -input F                 the course scene file (.txt); meshes are found next to it
  -size W H                image size in pixels
  -output F                colour image, .tga (24-bit, as the course) or .png
  -depth T0 T1 F           also write depth: grey (T1 - t) / (T1 - T0), near white, misses black
  -normals F               also write |Nx|, |Ny|, |Nz| of the first hit, misses black
  -shade_back              shade back faces with the flipped normal (default: black)
  -shadows                 cast shadow rays (default: none)
  -bounces N               most reflection/refraction bounces (default 0)
  -weight W                do not trace branches whose weight is below W (default 0.01)
  -grid NX NY NZ           uniform grid resolution (whitted's own acceleration is used;
                           the image does not change)
  -visualize_grid          draw the occupied cells of the -grid as opaque cubes
  -stats                   print ray counts and time
  -gui, -gouraud, -tessellation T P   preview-only options of the course; ignored
  -uniform_samples N, -jittered_samples N, -random_samples N,
  -box_filter R, -tent_filter R, -gaussian_filter S,
  -render_samples F ZOOM, -render_filter F ZOOM
                           supersampling and filtering: not yet supported in this build

Example:
  cd scenes/a4 && whitted 6837 -input scene4_04_reflective_sphere.txt -size 200 200 \\
      -output output4_04c.tga -shadows -bounces 2 -weight 0.01
";

/// The flags as given.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct CourseArgs {
    pub(crate) input: Option<PathBuf>,
    pub(crate) size: Option<(u32, u32)>,
    pub(crate) output: Option<PathBuf>,
    pub(crate) depth: Option<(f32, f32, PathBuf)>,
    pub(crate) normals: Option<PathBuf>,
    pub(crate) shade_back: bool,
    pub(crate) shadows: bool,
    pub(crate) bounces: u32,
    pub(crate) weight: f32,
    pub(crate) grid: Option<[u32; 3]>,
    pub(crate) visualize_grid: bool,
    pub(crate) stats: bool,
    /// Flags that need supersampling or filtering, as typed.
    pub(crate) unsupported: Vec<String>,
    pub(crate) help: bool,
}

/// Parses the flags after `whitted 6837`.
pub(crate) fn parse_args(args: &[String]) -> Result<CourseArgs, String> {
    let mut a = CourseArgs {
        weight: DEFAULT_WEIGHT,
        ..Default::default()
    };
    let mut i = 0;
    let value = |i: &mut usize, flag: &str, what: &str| -> Result<String, String> {
        *i += 1;
        args.get(*i)
            .cloned()
            .ok_or_else(|| format!("{flag} needs {what}"))
    };
    let number = |s: String, flag: &str, what: &str| -> Result<f32, String> {
        s.parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{flag}: expected a number ({what}), found `{s}`"))
    };
    let whole = |s: String, flag: &str, what: &str| -> Result<u32, String> {
        s.parse::<u32>()
            .map_err(|_| format!("{flag}: expected a whole number ({what}), found `{s}`"))
    };
    while i < args.len() {
        let flag = args[i].as_str();
        match flag {
            "-input" => a.input = Some(PathBuf::from(value(&mut i, flag, "a scene file")?)),
            "-output" => a.output = Some(PathBuf::from(value(&mut i, flag, "an image file")?)),
            "-size" => {
                let w = whole(value(&mut i, flag, "a width and a height")?, flag, "width")?;
                let h = whole(value(&mut i, flag, "a width and a height")?, flag, "height")?;
                let max = whitted_core::render::MAX_IMAGE_SIDE;
                if w == 0 || h == 0 || w > max || h > max {
                    return Err(format!(
                        "-size: expected sides between 1 and {max}, found {w} {h}"
                    ));
                }
                a.size = Some((w, h));
            }
            "-depth" => {
                let what = "T0 T1 and a file";
                let t0 = number(value(&mut i, flag, what)?, flag, "near depth T0")?;
                let t1 = number(value(&mut i, flag, what)?, flag, "far depth T1")?;
                let f = PathBuf::from(value(&mut i, flag, what)?);
                if t0 == t1 {
                    return Err(format!("-depth: T0 and T1 must differ, both are {t0}"));
                }
                a.depth = Some((t0, t1, f));
            }
            "-normals" => a.normals = Some(PathBuf::from(value(&mut i, flag, "an image file")?)),
            "-shade_back" => a.shade_back = true,
            "-shadows" => a.shadows = true,
            "-bounces" => {
                a.bounces = whole(value(&mut i, flag, "a count")?, flag, "bounces")?;
                if a.bounces > 1000 {
                    return Err(format!("-bounces: at most 1000, found {}", a.bounces));
                }
            }
            "-weight" => {
                a.weight = number(value(&mut i, flag, "a weight")?, flag, "cutoff weight")?;
                if a.weight < 0.0 {
                    return Err(format!(
                        "-weight: expected a weight ≥ 0, found {}",
                        a.weight
                    ));
                }
            }
            "-grid" => {
                let mut n = [0u32; 3];
                for (k, axis) in ["NX", "NY", "NZ"].iter().enumerate() {
                    n[k] = whole(value(&mut i, flag, "NX NY NZ")?, flag, axis)?;
                    if !(1..=1024).contains(&n[k]) {
                        return Err(format!(
                            "-grid: expected 1 to 1024 cells per axis, found {} for {axis}",
                            n[k]
                        ));
                    }
                }
                a.grid = Some(n);
            }
            "-visualize_grid" => a.visualize_grid = true,
            "-stats" => a.stats = true,
            "-gui" | "-gouraud" => {}
            "-tessellation" => {
                whole(value(&mut i, flag, "two counts")?, flag, "theta steps")?;
                whole(value(&mut i, flag, "two counts")?, flag, "phi steps")?;
            }
            "-uniform_samples" | "-jittered_samples" | "-random_samples" => {
                let n = whole(value(&mut i, flag, "a sample count")?, flag, "samples")?;
                a.unsupported.push(format!("{flag} {n}"));
            }
            "-box_filter" | "-tent_filter" | "-gaussian_filter" => {
                let r = number(value(&mut i, flag, "a radius")?, flag, "radius")?;
                a.unsupported.push(format!("{flag} {r}"));
            }
            "-render_samples" | "-render_filter" => {
                let f = value(&mut i, flag, "a file and a zoom")?;
                let z = whole(value(&mut i, flag, "a file and a zoom")?, flag, "zoom")?;
                a.unsupported.push(format!("{flag} {f} {z}"));
            }
            "-h" | "-help" | "--help" => a.help = true,
            other => {
                return Err(format!(
                    "unknown flag `{other}`; see `whitted 6837 --help` for the course's flags"
                ))
            }
        }
        i += 1;
    }
    Ok(a)
}

/// The render options the flags select.
pub(crate) fn config(a: &CourseArgs, width: u32, height: u32) -> RenderConfig {
    let mut cfg = RenderConfig {
        width,
        height,
        max_depth: a.bounces,
        min_weight: a.weight,
        force_fresnel: Some(Fresnel::None),
        shadows: if a.shadows {
            ShadowMode::Opaque
        } else {
            ShadowMode::None
        },
        back_faces: if a.shade_back {
            BackFaces::Shade
        } else {
            BackFaces::Black
        },
        prune: PruneMeasure::Magnitude,
        ..RenderConfig::default()
    };
    cfg.aovs.depth = a.depth.is_some();
    cfg.aovs.normal = a.normals.is_some();
    cfg
}

/// `whitted 6837 ARGS...`.
pub(crate) fn run(args: &[String]) -> Result<(), Failure> {
    let a = parse_args(args).map_err(Failure::Input)?;
    if a.help || args.is_empty() {
        print!("{USAGE}");
        return Ok(());
    }
    if !a.unsupported.is_empty() {
        return Err(Failure::Input(format!(
            "{} not yet supported in this build: supersampling and filtering arrive with the anti-aliasing work",
            a.unsupported.join(", ")
        )));
    }
    let input = a
        .input
        .as_ref()
        .ok_or_else(|| Failure::Input("-input SCENE.txt is required".into()))?;
    let (width, height) = a
        .size
        .ok_or_else(|| Failure::Input("-size W H is required".into()))?;
    let outputs: Vec<&Path> = [
        a.output.as_deref(),
        a.depth.as_ref().map(|d| d.2.as_path()),
        a.normals.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    if outputs.is_empty() {
        return Err(Failure::Input(
            "nothing to write: give -output F (and optionally -depth, -normals)".into(),
        ));
    }
    for out in &outputs {
        check_course_output(out)?;
    }
    if a.visualize_grid && a.grid.is_none() {
        return Err(Failure::Input(
            "-visualize_grid needs -grid NX NY NZ".into(),
        ));
    }
    let mut loaded =
        whitted_scene::mit6837::load_file(input).map_err(|e| Failure::Input(e.to_string()))?;
    fit_larger_side(&mut loaded.scene.camera, width, height);
    // The course's orthographic rays run from t = −∞: the camera steps back behind the scene, and
    // depths are measured from where it was.
    let bounds = loaded.scene.geometry.finite_bounds();
    let back_off = loaded.scene.camera.see_behind(&bounds);
    let cfg = config(&a, width, height);
    cfg.validate().map_err(Failure::Input)?;
    let mut result = match (a.visualize_grid, a.grid) {
        (true, Some(n)) => grid::render_grid(&loaded.scene, &cfg, n),
        _ => render(&loaded.scene, &cfg, &|_, _| {}),
    };
    if let Some(depth) = &mut result.image.depth {
        depth.iter_mut().for_each(|d| *d -= back_off);
    }
    write(&a, &result)?;
    if a.stats {
        let s = result.stats;
        println!(
            "{}x{} in {:.3} s: {} rays (camera {}, shadow {}, reflection {}, refraction {})",
            width,
            height,
            result.elapsed.as_secs_f64(),
            s.total(),
            s.camera,
            s.shadow,
            s.reflection,
            s.refraction
        );
    }
    Ok(())
}

/// The course's camera `angle` (or orthographic `size`) spans the larger side of the image, as
/// the student references of the 400×200 scenes (6_18, 7_04) show; whitted's cameras give the
/// vertical extent, so for a wide image that extent shrinks by the aspect ratio.
pub(crate) fn fit_larger_side(camera: &mut Camera, width: u32, height: u32) {
    let aspect = width as f32 / height as f32;
    if aspect <= 1.0 {
        return;
    }
    match camera {
        Camera::Perspective { tan_half_fov, .. } => *tan_half_fov /= aspect,
        Camera::Orthographic { size, .. } => *size /= aspect,
    }
}

fn check_course_output(out: &Path) -> Result<(), Failure> {
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("tga" | "png")) {
        return Err(Failure::Input(format!(
            "cannot write {}: the 6837 command writes .tga or .png images",
            out.display()
        )));
    }
    Ok(())
}

/// The depth visualisation of the course: grey (t1 − t) / (t1 − t0) clamped to [0, 1], misses
/// black.
pub(crate) fn depth_gray(depth: f32, t0: f32, t1: f32) -> f32 {
    if !depth.is_finite() {
        return 0.0;
    }
    ((t1 - depth) / (t1 - t0)).clamp(0.0, 1.0)
}

fn write(a: &CourseArgs, result: &RenderOutput) -> Result<(), Failure> {
    let img = &result.image;
    let fail = |e: crate::output::OutputError| Failure::Other(e.to_string());
    if let Some(out) = &a.output {
        let data: Vec<f32> = img.color.iter().flat_map(|c| c.to_array()).collect();
        write_course_image(out, img.width, img.height, &data).map_err(fail)?;
    }
    if let (Some((t0, t1, out)), Some(depth)) = (&a.depth, &img.depth) {
        let data: Vec<f32> = depth
            .iter()
            .flat_map(|&d| [depth_gray(d, *t0, *t1); 3])
            .collect();
        write_course_image(out, img.width, img.height, &data).map_err(fail)?;
    }
    if let (Some(out), Some(normal)) = (&a.normals, &img.normal) {
        let data: Vec<f32> = normal.iter().flat_map(|n| n.abs().to_array()).collect();
        write_course_image(out, img.width, img.height, &data).map_err(fail)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn handout_flags_parse() {
        let a = parse_args(&args(
            "-input s.txt -size 200 100 -output o.tga -depth 9 11 d.tga -normals n.tga -shade_back -shadows -bounces 3 -weight 0.05 -grid 10 10 7 -stats",
        ))
        .unwrap();
        assert_eq!(a.input, Some(PathBuf::from("s.txt")));
        assert_eq!(a.size, Some((200, 100)));
        assert_eq!(a.depth, Some((9.0, 11.0, PathBuf::from("d.tga"))));
        assert_eq!(a.normals, Some(PathBuf::from("n.tga")));
        assert!(a.shade_back && a.shadows && a.stats && !a.visualize_grid);
        assert_eq!((a.bounces, a.weight, a.grid), (3, 0.05, Some([10, 10, 7])));
        let cfg = config(&a, 200, 100);
        assert_eq!(cfg.shadows, ShadowMode::Opaque);
        assert_eq!(cfg.back_faces, BackFaces::Shade);
        assert_eq!((cfg.max_depth, cfg.min_weight), (3, 0.05));
    }

    #[test]
    fn defaults_are_the_courses() {
        let a = parse_args(&args("-input s.txt -size 8 8 -output o.png")).unwrap();
        let cfg = config(&a, 8, 8);
        assert_eq!(cfg.shadows, ShadowMode::None);
        assert_eq!(cfg.back_faces, BackFaces::Black);
        assert_eq!(cfg.max_depth, 0);
        assert_eq!(cfg.prune, PruneMeasure::Magnitude);
        assert_eq!(cfg.force_fresnel, Some(Fresnel::None));
    }

    #[test]
    fn bad_flags_say_what_was_expected() {
        let e = parse_args(&args("-size 200")).unwrap_err();
        assert_eq!(e, "-size needs a width and a height");
        let e = parse_args(&args("-size 200 abc")).unwrap_err();
        assert_eq!(e, "-size: expected a whole number (height), found `abc`");
        let e = parse_args(&args("--input s.txt")).unwrap_err();
        assert!(e.starts_with("unknown flag `--input`"), "{e}");
        let e = parse_args(&args("-depth 2 2 d.tga")).unwrap_err();
        assert_eq!(e, "-depth: T0 and T1 must differ, both are 2");
    }

    #[test]
    fn sampling_flags_are_recorded_as_unsupported() {
        let a = parse_args(&args(
            "-input s.txt -size 9 9 -render_samples s.tga 20 -jittered_samples 16 -tent_filter 1.5",
        ))
        .unwrap();
        assert_eq!(
            a.unsupported,
            [
                "-render_samples s.tga 20",
                "-jittered_samples 16",
                "-tent_filter 1.5"
            ]
        );
    }

    #[test]
    fn depth_is_near_white_and_misses_black() {
        assert_eq!(depth_gray(9.0, 9.0, 11.0), 1.0);
        assert_eq!(depth_gray(10.0, 9.0, 11.0), 0.5);
        assert_eq!(depth_gray(12.0, 9.0, 11.0), 0.0);
        assert_eq!(depth_gray(f32::INFINITY, 9.0, 11.0), 0.0);
        assert_eq!(depth_gray(-1.0, -2.0, 2.0), 0.75);
    }
}
