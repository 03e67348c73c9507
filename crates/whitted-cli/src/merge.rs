//! `whitted merge`: assembles the partial renders of `whitted render --tile I/N`.
//!
//! The parts' sums are added and the image developed (see `partial.rs`), so the result equals
//! the render done in one go, byte for byte. Merging into a `.wtile` keeps a partial render, for
//! merging in stages.

use crate::args::MergeArgs;
use crate::partial::Partial;
use crate::render::{check_output, output_options, write_outputs};
use crate::{output, Failure};

pub(crate) fn run(args: &MergeArgs) -> Result<(), Failure> {
    let to_partial = args.output.extension().and_then(|e| e.to_str()) == Some("wtile");
    if !to_partial {
        check_output(&args.output)?;
    }
    // The parts' tiles are held until the image is developed: about their files' size.
    let parts_bytes: u64 = args
        .parts
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .sum();
    let mut merged: Option<Partial> = None;
    for path in &args.parts {
        let bytes = std::fs::read(path)
            .map_err(|e| Failure::Input(format!("cannot read {}: {e}", path.display())))?;
        let part = Partial::from_bytes(&bytes)
            .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?;
        match &mut merged {
            None => {
                // The first part gives the image's size: refuse before reading the others.
                if !to_partial {
                    crate::memory::check_merge(&part.config(), parts_bytes)
                        .map_err(Failure::Other)?;
                }
                merged = Some(part)
            }
            Some(m) => m
                .merge(part)
                .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))?,
        }
    }
    let Some(merged) = merged else {
        return Err(Failure::Input("no parts to merge".into()));
    };
    if to_partial {
        return output::write_file_atomic(&args.output, &merged.to_bytes())
            .map_err(|e| Failure::Other(e.to_string()));
    }
    let (image, stats) = merged.develop().map_err(Failure::Input)?;
    write_outputs(
        &args.output,
        &image,
        &output_options(args.png16, args.exr_float),
    )?;
    if !args.quiet {
        eprintln!(
            "merged {} parts: {}x{}, {:.2} Mrays -> {}",
            args.parts.len(),
            image.width,
            image.height,
            stats.total() as f64 / 1e6,
            args.output.display()
        );
    }
    Ok(())
}
