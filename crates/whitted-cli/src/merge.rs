//! `whitted merge`: assembles the partial renders of `whitted render --tile I/N`.
//!
//! The parts' sums are added and the image developed (see `partial.rs`), so the result equals
//! the render done in one go, byte for byte. Into an image, each part is added to the film as it
//! is read and then dropped, so a merge holds the image's film and one part. Merging into a
//! `.wtile` keeps a partial render, for merging in stages.

use crate::args::MergeArgs;
use crate::partial::Partial;
use crate::render::{check_output, output_options, write_outputs};
use crate::{output, Failure};
use std::path::Path;
use whitted_core::FilmTile;

pub(crate) fn run(args: &MergeArgs) -> Result<(), Failure> {
    let to_partial = args.output.extension().and_then(|e| e.to_str()) == Some("wtile");
    if !to_partial {
        check_output(&args.output)?;
    }
    let read = |path: &Path| -> Result<Partial, Failure> {
        let bytes = std::fs::read(path)
            .map_err(|e| Failure::Input(format!("cannot read {}: {e}", path.display())))?;
        Partial::from_bytes(&bytes).map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
    };
    let mut paths = args.parts.iter();
    let first = paths
        .next()
        .ok_or_else(|| Failure::Input("no parts to merge".into()))?;
    let mut held = read(first)?;
    // A part is checked against the others before anything of it is used.
    let add = |held: &mut Partial, part: Partial, path: &Path| {
        held.merge(part)
            .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
    };
    if to_partial {
        // A partial keeps every tile: they are all written out.
        for path in paths {
            add(&mut held, read(path)?, path)?;
        }
        return output::write_file_atomic(&args.output, &held.to_bytes())
            .map_err(|e| Failure::Other(e.to_string()));
    }
    // Into an image: each part's sums are added to one whole-image film as it is read and then
    // dropped (the sums are integers, so the order changes no bit), so that the merge holds the
    // film and one part rather than every part at once. The first part gives the image's size,
    // so the memory is checked before the others are read; a part is held twice while it is
    // read (its file's bytes and the tiles made from them).
    let largest_part: u64 = args
        .parts
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .max()
        .unwrap_or(0);
    let cfg = held.config();
    crate::memory::check_merge(&cfg, 2 * largest_part).map_err(Failure::Other)?;
    let mut film = FilmTile::whole_image(cfg.width, cfg.height, cfg.aovs);
    let add_sums = |film: &mut FilmTile, tiles: Vec<FilmTile>| {
        for tile in &tiles {
            film.merge(tile);
        }
    };
    add_sums(&mut film, held.take_tiles());
    for path in paths {
        let mut part = read(path)?;
        let tiles = part.take_tiles();
        add(&mut held, part, path)?;
        add_sums(&mut film, tiles);
    }
    let (image, stats) = held.develop_film(film).map_err(Failure::Input)?;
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
