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
//! | `-uniform_samples n`: √n × √n cell centres      | `sampler: PixelSampler(Grid, n)`          |
//! | `-jittered_samples n`, `-random_samples n`     | `PixelSampler(Jittered, n)`, `(Random, n)`|
//! | `-box_filter r`, `-tent_filter r`              | `filter: Filter::new(Box / Tent, r)`      |
//! | `-gaussian_filter s`: exp(−d²/2s²) over the pixels within ⌈2s − ½⌉ | `Filter::gaussian_square(⌈2s − ½⌉ + ½, s)` |
//!
//! `-render_samples` and `-render_filter` draw the traced samples and the filter's weights as the
//! course's film did (`course/pictures.rs`).
//!
//! The scene-side rules (white ambient without lights, the course's Blinn highlight, material
//! blends) belong to the course parser, `whitted_scene::mit6837`. Images are written as the
//! course wrote them (`tga.rs`).

use crate::tga::write_course_image;
use crate::Failure;
use std::path::{Path, PathBuf};
use whitted_core::film::{Filter, FilterKind, Picture};
use whitted_core::render::{trace_samples, BackFaces, PruneMeasure};
use whitted_core::{
    render, Camera, Fresnel, PixelSampler, RenderConfig, RenderOutput, SamplerKind, ShadowMode,
};

mod grid;
mod pictures;

/// Largest side of a `-render_samples` or `-render_filter` picture.
const MAX_PICTURE_SIDE: u32 = 1 << 14;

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
  -uniform_samples N       N samples per pixel at the cell centres of a sqrt(N) x sqrt(N) grid
  -jittered_samples N      one random sample in each cell of a sqrt(N) x sqrt(N) grid
  -random_samples N        N uniformly random samples per pixel
                           (default: one sample at the pixel centre)
  -box_filter R            weight 1 where |dx|, |dy| <= R pixels (default: -box_filter 0.5)
  -tent_filter R           weight 1 - d/R
  -gaussian_filter S       weight exp(-d^2 / (2 S^2)) over the pixels within 2S
  -render_samples F ZOOM   also draw the samples, ZOOM picture pixels per pixel
  -render_filter F ZOOM    also draw the filter's weights around the centre pixel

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
    /// The sample pattern, if a sampling flag was given.
    pub(crate) sampler: Option<PixelSampler>,
    /// The reconstruction filter, if a filter flag was given.
    pub(crate) filter: Option<Filter>,
    pub(crate) render_samples: Option<(PathBuf, u32)>,
    pub(crate) render_filter: Option<(PathBuf, u32)>,
    pub(crate) help: bool,
}

/// The filter of `-gaussian_filter s`: the course weighs the samples of the pixels within its
/// support radius ⌈2s − ½⌉ (the "support ≈ 2s" of `FORMAT.md`) by exp(−d²/2s²), unshifted, which
/// is whitted's square Gaussian over those whole pixels.
pub(crate) fn course_gaussian(sigma: f32) -> Result<Filter, String> {
    let pixels = (2.0 * sigma - 0.5).ceil().max(0.0);
    Filter::gaussian_square(pixels + 0.5, sigma)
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
                let kind = match flag {
                    "-uniform_samples" => SamplerKind::Grid,
                    "-jittered_samples" => SamplerKind::Jittered,
                    _ => SamplerKind::Random,
                };
                if a.sampler.is_some() {
                    return Err(format!("{flag}: only one sampler can be given"));
                }
                a.sampler = Some(PixelSampler::new(kind, n).map_err(|e| format!("{flag}: {e}"))?);
            }
            "-box_filter" | "-tent_filter" | "-gaussian_filter" => {
                let what = if flag == "-gaussian_filter" {
                    "sigma"
                } else {
                    "radius"
                };
                let r = number(value(&mut i, flag, &format!("a {what}"))?, flag, what)?;
                let filter = match flag {
                    "-box_filter" => Filter::new(FilterKind::Box, r),
                    "-tent_filter" => Filter::new(FilterKind::Tent, r),
                    _ => course_gaussian(r),
                };
                if a.filter.is_some() {
                    return Err(format!("{flag}: only one filter can be given"));
                }
                a.filter = Some(filter.map_err(|e| format!("{flag} {r}: {e}"))?);
            }
            "-render_samples" | "-render_filter" => {
                let f = PathBuf::from(value(&mut i, flag, "a file and a zoom")?);
                let z = whole(value(&mut i, flag, "a file and a zoom")?, flag, "zoom")?;
                if z == 0 {
                    return Err(format!("{flag}: the zoom must be at least 1"));
                }
                if flag == "-render_samples" {
                    a.render_samples = Some((f, z));
                } else {
                    a.render_filter = Some((f, z));
                }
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
    if let Some(s) = a.sampler {
        cfg.sampler = s;
    }
    if let Some(f) = a.filter {
        cfg.filter = f;
    }
    cfg.aovs.depth = a.depth.is_some();
    cfg.aovs.normal = a.normals.is_some();
    cfg
}

/// `whitted 6837 ARGS...`.
pub(crate) fn run(args: &[String]) -> Result<(), Failure> {
    let a = parse_args(args).map_err(Failure::Input)?;
    if a.help || args.is_empty() {
        crate::print_out(format_args!("{USAGE}"))?;
        return Ok(());
    }
    let input = a
        .input
        .as_ref()
        .ok_or_else(|| Failure::Input("-input SCENE.txt is required".into()))?;
    let (width, height) = a
        .size
        .ok_or_else(|| Failure::Input("-size W H is required".into()))?;
    let images: Vec<&Path> = [
        a.output.as_deref(),
        a.depth.as_ref().map(|d| d.2.as_path()),
        a.normals.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    let pictures = [&a.render_samples, &a.render_filter];
    if images.is_empty() && pictures.iter().all(|p| p.is_none()) {
        return Err(Failure::Input(
            "nothing to write: give -output F (and optionally -depth, -normals, -render_samples, -render_filter)".into(),
        ));
    }
    for out in images.iter().copied().chain(
        pictures
            .iter()
            .filter_map(|p| p.as_ref().map(|p| p.0.as_path())),
    ) {
        check_course_output(out)?;
    }
    for (flag, zoom) in [
        ("-render_samples", a.render_samples.as_ref().map(|p| p.1)),
        ("-render_filter", a.render_filter.as_ref().map(|p| p.1)),
    ] {
        if let Some(z) = zoom {
            let side = width.max(height) as u64 * z as u64 + 1;
            if side > MAX_PICTURE_SIDE as u64 {
                return Err(Failure::Input(format!(
                    "{flag}: a {width}x{height} image at zoom {z} is too large a picture (at most {MAX_PICTURE_SIDE} pixels per side)"
                )));
            }
        }
    }
    if a.visualize_grid && a.grid.is_none() {
        return Err(Failure::Input(
            "-visualize_grid needs -grid NX NY NZ".into(),
        ));
    }
    if a.visualize_grid && (a.sampler.is_some() || a.render_samples.is_some()) {
        return Err(Failure::Input(
            "-visualize_grid draws the grid with one ray per pixel; it does not take a sampler or -render_samples".into(),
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
    let fail = |e: crate::output::OutputError| Failure::Other(e.to_string());
    if let Some((out, zoom)) = &a.render_filter {
        let pic = pictures::filter_picture(&cfg.filter, width, height, *zoom);
        write_picture(out, &pic).map_err(fail)?;
    }
    if let Some((out, zoom)) = &a.render_samples {
        let (samples, _) = trace_samples(&loaded.scene, &cfg);
        let pic = pictures::samples_picture(&samples, width, height, *zoom);
        write_picture(out, &pic).map_err(fail)?;
    }
    if images.is_empty() {
        return Ok(());
    }
    crate::memory::check(&cfg).map_err(Failure::Other)?;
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
        outln!(
            "{}x{} in {:.3} s: {} rays (camera {}, shadow {}, reflection {}, refraction {})",
            width,
            height,
            result.elapsed.as_secs_f64(),
            s.total(),
            s.camera,
            s.shadow,
            s.reflection,
            s.refraction
        )?;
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

fn write_picture(out: &Path, pic: &Picture) -> Result<(), crate::output::OutputError> {
    let data: Vec<f32> = pic.pixels.iter().flat_map(|c| c.to_array()).collect();
    write_course_image(out, pic.width, pic.height, &data)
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
    fn sampling_and_filter_flags_select_the_core_sampler_and_filter() {
        let a = parse_args(&args(
            "-input s.txt -size 9 9 -render_samples s.tga 20 -render_filter f.png 15 -jittered_samples 16 -tent_filter 1.5",
        ))
        .unwrap();
        assert_eq!(a.render_samples, Some((PathBuf::from("s.tga"), 20)));
        assert_eq!(a.render_filter, Some((PathBuf::from("f.png"), 15)));
        let cfg = config(&a, 9, 9);
        assert_eq!(
            cfg.sampler,
            PixelSampler::new(SamplerKind::Jittered, 16).unwrap()
        );
        assert_eq!(cfg.filter, Filter::new(FilterKind::Tent, 1.5).unwrap());
        for (flags, kind, n) in [
            ("-uniform_samples 9", SamplerKind::Grid, 9),
            ("-random_samples 7", SamplerKind::Random, 7),
        ] {
            let a = parse_args(&args(&format!("-input s.txt {flags}"))).unwrap();
            assert_eq!(
                config(&a, 9, 9).sampler,
                PixelSampler::new(kind, n).unwrap()
            );
        }
        let a = parse_args(&args("-input s.txt -box_filter 1.7")).unwrap();
        assert_eq!(
            config(&a, 9, 9).filter,
            Filter::new(FilterKind::Box, 1.7).unwrap()
        );
        // Without the flags: one sample at the centre and the box of radius ½.
        let cfg = config(&parse_args(&args("-input s.txt")).unwrap(), 9, 9);
        assert_eq!(cfg.sampler, PixelSampler::CENTER);
        assert_eq!(cfg.filter, Filter::new(FilterKind::Box, 0.5).unwrap());
    }

    #[test]
    fn the_gaussian_covers_the_pixels_within_two_sigma() {
        // The support radii the course's pictures show: 1 pixel for σ 0.5 and 0.6, 2 for 1.0,
        // 3 for 1.7.
        for (sigma, reach) in [(0.4, 1), (0.5, 1), (0.6, 1), (1.0, 2), (1.7, 3), (2.3, 5)] {
            let g = course_gaussian(sigma).unwrap();
            assert_eq!(g.reach(), reach, "sigma {sigma}");
            assert_eq!(g.radius(), reach as f32 + 0.5);
            // Unshifted: the plain exp(−d²/2σ²) relative to the centre.
            let w = g.eval(0.8, 0.3) / g.eval(0.0, 0.0);
            let want = (-(0.8f32 * 0.8 + 0.3 * 0.3) / (2.0 * sigma * sigma)).exp();
            assert!((w - want).abs() < 1e-6, "sigma {sigma}: {w} vs {want}");
        }
        let a = parse_args(&args("-input s.txt -gaussian_filter 0.6")).unwrap();
        assert_eq!(config(&a, 9, 9).filter, course_gaussian(0.6).unwrap());
    }

    #[test]
    fn bad_sampling_and_filter_flags_say_what_is_wrong() {
        let e = parse_args(&args("-uniform_samples 8")).unwrap_err();
        assert!(
            e.starts_with(
                "-uniform_samples: the grid sampler needs a square number of samples per pixel"
            ),
            "{e}"
        );
        let e = parse_args(&args("-jittered_samples 0")).unwrap_err();
        assert!(
            e.starts_with("-jittered_samples: samples per pixel must be between 1 and"),
            "{e}"
        );
        let e = parse_args(&args("-tent_filter 0")).unwrap_err();
        assert!(
            e.starts_with("-tent_filter 0: the tent filter's radius must be between"),
            "{e}"
        );
        let e = parse_args(&args("-gaussian_filter -1")).unwrap_err();
        assert_eq!(
            e,
            "-gaussian_filter -1: the Gaussian's sigma must be > 0, found -1"
        );
        let e = parse_args(&args("-box_filter x")).unwrap_err();
        assert_eq!(e, "-box_filter: expected a number (radius), found `x`");
        let e = parse_args(&args("-render_filter f.tga 0")).unwrap_err();
        assert_eq!(e, "-render_filter: the zoom must be at least 1");
        let e = parse_args(&args("-render_samples f.tga")).unwrap_err();
        assert_eq!(e, "-render_samples needs a file and a zoom");
        let e = parse_args(&args("-random_samples 4 -uniform_samples 4")).unwrap_err();
        assert_eq!(e, "-uniform_samples: only one sampler can be given");
        let e = parse_args(&args("-box_filter 0.5 -tent_filter 1")).unwrap_err();
        assert_eq!(e, "-tent_filter: only one filter can be given");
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
