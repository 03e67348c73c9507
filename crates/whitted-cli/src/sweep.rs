//! `whitted sweep`: one labelled contact sheet of a scene rendered at each of a range of maximum
//! depths, as in the lecture's "reflections at depth 0, 1, 2, 3" figure. The sheet is laid out by
//! compare-aa's [`layout`].

use crate::args::{parse_size, FresnelArg};
use crate::compare_aa::{layout, Panel};
use crate::output;
use crate::tree::fresnel_of;
use crate::Failure;
use clap::Args;
use std::path::PathBuf;
use whitted_core::render;

/// Most panels a sweep draws.
const MAX_PANELS: u32 = 16;

/// `whitted sweep`.
#[derive(Debug, Args)]
pub(crate) struct SweepArgs {
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
    pub(crate) scene: PathBuf,
    /// The depths: A..B (both included), or a single N.
    #[arg(long, value_name = "A..B", value_parser = parse_range, default_value = "0..3")]
    pub(crate) max_depth: (u32, u32),
    /// The sheet: .png, .exr or .pfm.
    #[arg(short, long, value_name = "OUT")]
    pub(crate) output: PathBuf,
    /// Size of each panel (default: the scene's, scaled to 320 pixels wide).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
    /// Fresnel weighting imposed on every material.
    #[arg(long, value_enum)]
    pub(crate) fresnel: Option<FresnelArg>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub(crate) threads: Option<usize>,
    /// No summary line.
    #[arg(short, long)]
    pub(crate) quiet: bool,
}

pub(crate) fn parse_range(s: &str) -> Result<(u32, u32), String> {
    let n = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("expected a depth such as 0..3, found `{s}`"))
    };
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (n(a)?, n(b.trim_start_matches('='))?),
        None => (n(s)?, n(s)?),
    };
    if a > b {
        return Err(format!(
            "the range {a}..{b} is empty; write the smaller depth first"
        ));
    }
    if b - a + 1 > MAX_PANELS {
        return Err(format!(
            "{a}..{b} asks for {} panels; at most {MAX_PANELS}",
            b - a + 1
        ));
    }
    Ok((a, b))
}

pub(crate) fn run(args: &SweepArgs) -> Result<(), Failure> {
    let loaded =
        whitted_scene::load_file(&args.scene).map_err(|e| Failure::Input(e.to_string()))?;
    let mut cfg = loaded.config.clone();
    let (w, h) = match args.size {
        Some(s) => s,
        None => {
            let h = (320.0 * cfg.height as f64 / cfg.width as f64)
                .round()
                .max(1.0) as u32;
            (320, h)
        }
    };
    cfg.width = w;
    cfg.height = h;
    if let Some(f) = args.fresnel {
        cfg.force_fresnel = Some(fresnel_of(f));
    }
    if args.threads.is_some() {
        cfg.threads = args.threads;
    }
    let (d0, d1) = args.max_depth;
    cfg.max_depth = d1;
    cfg.validate().map_err(Failure::Input)?;
    output::ImageFormat::from_path(&args.output).map_err(|e| Failure::Input(e.to_string()))?;
    crate::memory::check(&cfg).map_err(Failure::Other)?;

    let mut panels = Vec::new();
    for depth in d0..=d1 {
        let c = whitted_core::RenderConfig {
            max_depth: depth,
            ..cfg.clone()
        };
        let out = render(&loaded.scene, &c, &|_, _| {});
        let s = out.stats;
        panels.push(Panel {
            width: w,
            height: h,
            pixels: out.image.color,
            title: format!("max depth {depth}"),
            detail: format!(
                "{:.2}M rays: {} R, {} T",
                s.total() as f64 / 1e6,
                s.reflection,
                s.refraction
            ),
        });
    }
    let title = format!("whitted sweep  {}  {w}x{h}", args.scene.display());
    let canvas = layout(
        &title,
        &[("MAXIMUM DEPTH of the ray tree".to_string(), panels)],
    );
    canvas.write(&args.output)?;
    if !args.quiet {
        eprintln!(
            "sweep: depths {d0}..{d1}, {}x{} sheet -> {}",
            canvas.width,
            canvas.height,
            args.output.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_range;

    #[test]
    fn ranges() {
        assert_eq!(parse_range("0..3"), Ok((0, 3)));
        assert_eq!(parse_range("2..=4"), Ok((2, 4)));
        assert_eq!(parse_range("5"), Ok((5, 5)));
        assert!(parse_range("3..1").unwrap_err().contains("empty"));
        assert!(parse_range("0..99").unwrap_err().contains("at most 16"));
        assert!(parse_range("a..b")
            .unwrap_err()
            .contains("expected a depth"));
    }
}
