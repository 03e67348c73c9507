//! Partial renders: sets of film tiles that are merged by adding their sums, then developed.
//!
//! A [`Partial`] is what `whitted render --tile I/N` writes and `whitted merge` reads, and what
//! the Python package passes between Dask workers. Merging partials collects their tiles (checking
//! they belong to one render); developing checks that every pixel was traced exactly once and hands
//! the tiles to [`whitted_core::assemble`], the function that finishes a local render, which adds
//! the tiles' sums and divides. So a merged image cannot differ from the render done in one go,
//! whatever the split, the order of the parts, or where they were rendered.
//!
//! A tile's sums cover its pixels (`rect`) grown by the filter's reach (`padded`): with a filter
//! wider than a pixel, neighbouring tiles add into each other's border pixels, and the fixed-point
//! sums make that addition exact in any order. Output variables (depth, normal, albedo, rays,
//! samples, ao) are per-pixel values, not sums: each pixel takes the value of the tile whose `rect`
//! covers it.
//!
//! # File format (`.wtile`), all numbers little-endian
//!
//! ```text
//! magic        8 bytes  "WHTILE02"
//! width        u32      image width in pixels
//! height       u32      image height in pixels
//! aovs         u32      bit 0 depth, 1 normal, 2 albedo, 3 rays, 4 samples, 5 ao
//! fingerprint  u64      FNV-1a of the scene text and the pixel-affecting settings
//! part, parts  u32 u32  which part of how many (`--tile I/N`); 0 0 when not from --tile
//! n_tiles      u32
//! n_tiles times:
//!   x0 y0 x1 y1                u32 ×4    rect: the tile's pixels [x0, x1) × [y0, y1)
//!   x0 y0 x1 y1                u32 ×4    padded: the pixels its sums cover (contains rect)
//!   weighted_sum               i64 ×3p   Σ w·L in fixed point (2³² = 1), row-major over padded,
//!                                        p = its area
//!   weight_sum                 i64 ×p    Σ w in fixed point
//!   depth, normal, albedo, rays, samples, ao
//!                              f32 ×n, f32 ×3n, f32 ×3n, u32 ×n, f32 ×n, f32 ×n, each only if
//!                                        in aovs, row-major over rect, n = its area
//!   camera shadow reflection refraction  u64 ×4   rays traced in the tile
//! checksum     u64      FNV-1a of every byte before it
//! ```

use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use whitted_core::{AovSet, FilmTile, Image, RayStats, RenderConfig, Rgb, Scene, TileRect, Vec3};

/// Version 02: fixed-point sums over a padded rectangle and the samples AOV (01 had f32 sums over
/// the tile's own pixels, which a filter wider than a pixel cannot use).
const MAGIC: &[u8; 8] = b"WHTILE02";

/// Which part of a split render a partial is (`--tile I/N`: `index` = I, `count` = N).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PartIndex {
    /// This part, from 0.
    pub index: u32,
    /// How many parts the render was split into.
    pub count: u32,
}

/// Some tiles of one render, with what is needed to check and develop them.
#[derive(Clone, Debug, PartialEq)]
pub struct Partial {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Output variables the tiles carry.
    pub aovs: AovSet,
    /// Identifies the scene and settings, so parts of different renders are not merged.
    pub fingerprint: u64,
    /// The parts of a `--tile I/N` split this holds, in order.
    pub parts: Vec<PartIndex>,
    /// The tiles.
    pub tiles: Vec<FilmTile>,
}

/// FNV-1a, 64 bits: small, stable across platforms and versions, and enough to tell renders apart.
fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// The fingerprint of a render: the scene's text and every setting that changes a pixel (not the
/// thread count or the tile size, which never do).
pub fn fingerprint(scene_source: &str, cfg: &RenderConfig) -> u64 {
    let mut c = cfg.clone();
    c.threads = None;
    c.tile_size = 0;
    let h = fnv1a(scene_source.as_bytes(), FNV_OFFSET);
    fnv1a(format!("{c:?}").as_bytes(), h)
}

/// Part `part.index` of `part.count` of the tiles of `cfg`: a contiguous run of the row-major tile
/// list, the runs of all parts covering every tile once.
pub fn part_tiles(cfg: &RenderConfig, part: PartIndex) -> Vec<TileRect> {
    let all = whitted_core::tiles(cfg);
    let (n, count, i) = (all.len(), part.count.max(1) as usize, part.index as usize);
    let (start, end) = (i * n / count, ((i + 1) * n / count).min(n));
    all[start.min(end)..end].to_vec()
}

/// Renders the tiles `rects` of `cfg` on `cfg.threads` threads (all cores by default), calling
/// `progress(pixels_done, pixels_total)` as tiles finish. The tiles come back in `rects`' order.
pub fn render_tiles(
    scene: &Scene,
    cfg: &RenderConfig,
    rects: &[TileRect],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Vec<FilmTile> {
    let total: u64 = rects.iter().map(|r| r.area() as u64).sum();
    let done = AtomicU64::new(0);
    let work = || -> Vec<FilmTile> {
        rects
            .par_iter()
            .map(|&rect| {
                let tile = whitted_core::render_tile(scene, cfg, rect);
                let a = rect.area() as u64;
                progress(done.fetch_add(a, Ordering::Relaxed) + a, total);
                tile
            })
            .collect()
    };
    match rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads.unwrap_or(0))
        .build()
    {
        Ok(pool) => pool.install(work),
        // Without a pool of our own (the system refused threads), render on the caller's thread.
        Err(_) => rects
            .iter()
            .map(|&rect| whitted_core::render_tile(scene, cfg, rect))
            .collect(),
    }
}

impl Partial {
    /// An empty partial of a render with settings `cfg` and fingerprint `fingerprint`.
    pub fn new(cfg: &RenderConfig, fingerprint: u64) -> Partial {
        Partial {
            width: cfg.width,
            height: cfg.height,
            aovs: cfg.aovs,
            fingerprint,
            parts: Vec::new(),
            tiles: Vec::new(),
        }
    }

    /// Adds `other`'s tiles to these, refusing parts of a different render or a part seen twice.
    pub fn merge(&mut self, other: Partial) -> Result<(), String> {
        if (self.width, self.height) != (other.width, other.height) {
            return Err(format!(
                "a {}x{} part cannot be merged with a {}x{} one",
                other.width, other.height, self.width, self.height
            ));
        }
        if self.aovs != other.aovs {
            return Err("the parts carry different output variables (--aov)".into());
        }
        if self.fingerprint != other.fingerprint {
            return Err(
                "the parts come from different scenes or settings (their fingerprints differ)"
                    .into(),
            );
        }
        for p in &other.parts {
            if let Some(q) = self.parts.iter().find(|q| q.index == p.index) {
                return Err(format!(
                    "part {}/{} (as in --tile I/N) is given twice",
                    q.index, q.count
                ));
            }
            if self.parts.iter().any(|q| q.count != p.count) {
                return Err(format!(
                    "parts of splits into different numbers of parts ({} and {}) cannot be merged",
                    self.parts[0].count, p.count
                ));
            }
        }
        self.parts.extend(other.parts);
        self.parts.sort_by_key(|p| p.index);
        self.tiles.extend(other.tiles);
        Ok(())
    }

    /// One partial holding the tiles of all `parts`, checked as [`Self::merge`] checks them.
    pub fn merge_all(parts: impl IntoIterator<Item = Partial>) -> Result<Partial, String> {
        let mut it = parts.into_iter();
        let mut out = it.next().ok_or("there are no parts to merge")?;
        for p in it {
            out.merge(p)?;
        }
        Ok(out)
    }

    /// The settings that develop this partial: its size and output variables.
    pub fn config(&self) -> RenderConfig {
        RenderConfig {
            width: self.width,
            height: self.height,
            aovs: self.aovs,
            ..RenderConfig::default()
        }
    }

    /// Checks that the tiles' pixels (their `rect`s) cover the image exactly once, naming the
    /// first pixel that is not, and any missing `--tile` parts.
    pub fn check_coverage(&self) -> Result<(), String> {
        for tile in &self.tiles {
            let r = tile.rect;
            if r.x1 > self.width || r.y1 > self.height || r.x0 > r.x1 || r.y0 > r.y1 {
                return Err(format!(
                    "tile [{}, {}) x [{}, {}) lies outside the {}x{} image",
                    r.x0, r.x1, r.y0, r.y1, self.width, self.height
                ));
            }
        }
        let image = TileRect {
            x0: 0,
            y0: 0,
            x1: self.width,
            y1: self.height,
        };
        if let Some((x, y, count)) = self.first_not_once(image) {
            let missing = self.missing_parts();
            let hint = if missing.is_empty() {
                String::new()
            } else {
                format!(" (missing parts, as in --tile I/N: {missing})")
            };
            return Err(if count == 0 {
                format!("pixel ({x}, {y}) is in no part; the parts do not cover the image{hint}")
            } else {
                format!("pixel ({x}, {y}) is in {count} parts; expected one")
            });
        }
        Ok(())
    }

    /// The first pixel of `region` (row by row) that the tiles' rectangles hold other than
    /// exactly once, with how many hold it: what [`Self::check_coverage`] and
    /// [`Self::develop_region`] refuse.
    fn first_not_once(&self, region: TileRect) -> Option<(u32, u32, u32)> {
        let w = region.width() as usize;
        let mut coverage = vec![0u32; region.area()];
        for tile in &self.tiles {
            let r = tile.rect;
            let (x0, x1) = (r.x0.max(region.x0), r.x1.min(region.x1));
            for y in r.y0.max(region.y0)..r.y1.min(region.y1) {
                let row = (y - region.y0) as usize * w;
                if x0 < x1 {
                    for c in &mut coverage
                        [row + (x0 - region.x0) as usize..row + (x1 - region.x0) as usize]
                    {
                        *c += 1;
                    }
                }
            }
        }
        let p = coverage.iter().position(|&c| c != 1)?;
        Some((
            region.x0 + (p % w) as u32,
            region.y0 + (p / w) as u32,
            coverage[p],
        ))
    }

    /// The whole image's sums: one tile covering it, into which every tile is merged as
    /// [`whitted_core::assemble`] merges them (fixed-point sums added, output variables copied).
    /// For inspection (`Partial.sums()` in Python); [`Self::develop`] does not need it.
    pub fn full_film(&self) -> Result<FilmTile, String> {
        self.check_coverage()?;
        let mut full = FilmTile::whole_image(self.width, self.height, self.aovs);
        for tile in &self.tiles {
            full.merge(tile);
        }
        Ok(full)
    }

    /// Takes the tiles' sums and output variables out, leaving each tile with its rectangles
    /// only: all that [`Self::merge`] and [`Self::check_coverage`] need. `whitted merge` adds
    /// what this returns to one whole-image film and drops it, so that it holds one part at a
    /// time rather than all of them ([`Self::develop_film`] then finishes).
    pub fn take_tiles(&mut self) -> Vec<FilmTile> {
        let tiles = std::mem::take(&mut self.tiles);
        self.tiles = tiles
            .iter()
            .map(|t| FilmTile {
                rect: t.rect,
                padded: t.padded,
                weighted_sum: Vec::new(),
                weight_sum: Vec::new(),
                depth: Vec::new(),
                normal: Vec::new(),
                albedo: Vec::new(),
                rays: Vec::new(),
                samples: Vec::new(),
                ao: Vec::new(),
                stats: RayStats::default(),
            })
            .collect();
        tiles
    }

    /// [`Self::develop`] for tiles that were taken out ([`Self::take_tiles`]) and merged into
    /// `film`, a whole-image film: the coverage is checked on the rectangles left here, then the
    /// film is developed by [`whitted_core::develop`], as a local render's is.
    pub fn develop_film(&self, film: FilmTile) -> Result<(Image, RayStats), String> {
        self.check_coverage()?;
        Ok(whitted_core::develop(&self.config(), film))
    }

    /// The parts of the `--tile I/N` split that are absent, as "1/4, 2/4" (I from 0, as typed).
    fn missing_parts(&self) -> String {
        let Some(count) = self.parts.first().map(|p| p.count) else {
            return String::new();
        };
        (0..count)
            .filter(|i| !self.parts.iter().any(|p| p.index == *i))
            .map(|i| format!("{i}/{count}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The finished image and the rays traced: the coverage is checked, then the tiles go
    /// through [`whitted_core::assemble`], the very function that finishes a local render, so the
    /// two cannot differ.
    pub fn develop(&self) -> Result<(Image, RayStats), String> {
        self.check_coverage()?;
        Ok(whitted_core::assemble(&self.config(), &self.tiles))
    }

    /// The pixels of `rect` alone, developed from the tiles here, which must include every
    /// tile whose sums reach into `rect` (for a tile, itself and tiles of its
    /// [`whitted_core::halo`]; the caller sees to it, as a missing tile cannot be told from one
    /// that added nothing).
    /// Each pixel must lie in exactly one tile. The ray counts are those of the tiles lying
    /// inside `rect`, so that the counts of a tiling's tiles developed this way, one region per
    /// tile, add up to the whole render's. The pixels are those of [`Self::develop`]'s image
    /// bit for bit: the same integer sums, divided by the same code.
    pub fn develop_region(&self, rect: TileRect) -> Result<(Image, RayStats), String> {
        if rect.x0 >= rect.x1 || rect.y0 >= rect.y1 || rect.x1 > self.width || rect.y1 > self.height
        {
            return Err(format!(
                "region [{}, {}) x [{}, {}) is empty or outside the {}x{} image",
                rect.x0, rect.x1, rect.y0, rect.y1, self.width, self.height
            ));
        }
        let inside = |r: &TileRect, outer: &TileRect| {
            r.x0 >= outer.x0 && r.x1 <= outer.x1 && r.y0 >= outer.y0 && r.y1 <= outer.y1
        };
        if let Some((x, y, count)) = self.first_not_once(rect) {
            return Err(format!(
                "pixel ({x}, {y}) is in {count} of the tiles given; expected one"
            ));
        }
        let stats = self
            .tiles
            .iter()
            .filter(|t| inside(&t.rect, &rect))
            .fold(RayStats::default(), |s, t| s.add(&t.stats));
        let mut film = FilmTile::new(rect, rect, self.aovs);
        for tile in &self.tiles {
            film.merge(tile);
        }
        film.stats = stats;
        let cfg = RenderConfig {
            width: rect.width(),
            height: rect.height(),
            ..self.config()
        };
        Ok(whitted_core::develop(&cfg, film))
    }

    /// The bytes the tiles hold on the heap: their sums and output variables.
    pub fn heap_bytes(&self) -> usize {
        fn bytes<T>(v: &[T]) -> usize {
            std::mem::size_of_val(v)
        }
        self.tiles
            .iter()
            .map(|t| {
                std::mem::size_of::<FilmTile>()
                    + bytes(&t.weighted_sum)
                    + bytes(&t.weight_sum)
                    + bytes(&t.depth)
                    + bytes(&t.normal)
                    + bytes(&t.albedo)
                    + bytes(&t.rays)
                    + bytes(&t.samples)
                    + bytes(&t.ao)
            })
            .sum::<usize>()
            + bytes(&self.parts)
    }

    /// The file format described in the module documentation.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(
            64 + self
                .tiles
                .iter()
                .map(|t| 32 + 32 + t.padded.area() * 32 + t.rect.area() * 36)
                .sum::<usize>(),
        );
        out.extend_from_slice(MAGIC);
        let a = self.aovs;
        let flags = a.depth as u32
            | (a.normal as u32) << 1
            | (a.albedo as u32) << 2
            | (a.rays as u32) << 3
            | (a.samples as u32) << 4
            | (a.ao as u32) << 5;
        let (part, parts) = match self.parts.as_slice() {
            [p] => (p.index, p.count),
            _ => (0, 0),
        };
        for v in [self.width, self.height, flags] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&self.fingerprint.to_le_bytes());
        for v in [part, parts, self.tiles.len() as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for t in &self.tiles {
            write_tile(&mut out, t, a);
        }
        let sum = fnv1a(&out, FNV_OFFSET);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }

    /// Parses [`Self::to_bytes`]'s format, with a sentence about what is wrong if it is not one.
    pub fn from_bytes(bytes: &[u8]) -> Result<Partial, String> {
        if bytes.len() >= MAGIC.len() && bytes[..MAGIC.len()].starts_with(b"WHTILE") {
            if &bytes[..MAGIC.len()] != MAGIC {
                return Err(format!(
                    "partial render format {} is not this whitted's ({}): render the parts again with this version",
                    String::from_utf8_lossy(&bytes[6..8]),
                    String::from_utf8_lossy(&MAGIC[6..8])
                ));
            }
        } else {
            return Err("not a whitted partial render (expected a file written by `whitted render --tile I/N`)".into());
        }
        if bytes.len() < MAGIC.len() + 8 {
            return Err("the partial render is truncated".into());
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored = u64::from_le_bytes(tail.try_into().unwrap_or_default());
        if fnv1a(body, FNV_OFFSET) != stored {
            return Err(
                "the partial render is truncated or corrupt (its checksum does not match)".into(),
            );
        }
        let mut r = Reader {
            bytes: body,
            pos: MAGIC.len(),
        };
        let width = r.u32()?;
        let height = r.u32()?;
        let flags = r.u32()?;
        if flags >> 6 != 0 {
            return Err(format!(
                "the partial render has output variables this whitted does not know (flags {flags:#x}): render the parts again with this version"
            ));
        }
        let aovs = AovSet {
            depth: flags & 1 != 0,
            normal: flags & 2 != 0,
            albedo: flags & 4 != 0,
            rays: flags & 8 != 0,
            samples: flags & 16 != 0,
            ao: flags & 32 != 0,
        };
        let fingerprint = r.u64()?;
        let (part, parts) = (r.u32()?, r.u32()?);
        let n_tiles = r.u32()? as usize;
        let mut tiles = Vec::with_capacity(n_tiles.min(1 << 20));
        for _ in 0..n_tiles {
            tiles.push(read_tile(&mut r, aovs, width, height)?);
        }
        if r.pos != body.len() {
            return Err("the partial render has trailing bytes after its tiles".into());
        }
        let parts = if parts == 0 {
            Vec::new()
        } else {
            vec![PartIndex {
                index: part,
                count: parts,
            }]
        };
        Ok(Partial {
            width,
            height,
            aovs,
            fingerprint,
            parts,
            tiles,
        })
    }
}

/// One tile in the file format. This and [`read_tile`] are the only code here that follows
/// `FilmTile`'s field layout.
fn write_tile(out: &mut Vec<u8>, t: &FilmTile, a: AovSet) {
    for r in [t.rect, t.padded] {
        for v in [r.x0, r.y0, r.x1, r.y1] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for v in t.weighted_sum.iter().flatten().chain(&t.weight_sum) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    if a.depth {
        put_f32s(out, t.depth.iter().copied());
    }
    if a.normal {
        put_f32s(out, t.normal.iter().flat_map(|n| n.to_array()));
    }
    if a.albedo {
        put_f32s(out, t.albedo.iter().flat_map(|c| c.to_array()));
    }
    if a.rays {
        for r in &t.rays {
            out.extend_from_slice(&r.to_le_bytes());
        }
    }
    if a.samples {
        put_f32s(out, t.samples.iter().copied());
    }
    if a.ao {
        put_f32s(out, t.ao.iter().copied());
    }
    let s = t.stats;
    for v in [s.camera, s.shadow, s.reflection, s.refraction] {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// One tile from the file format: [`write_tile`]'s inverse.
fn read_tile(
    r: &mut Reader<'_>,
    aovs: AovSet,
    width: u32,
    height: u32,
) -> Result<FilmTile, String> {
    let rect_of = |r: &mut Reader<'_>| -> Result<TileRect, String> {
        Ok(TileRect {
            x0: r.u32()?,
            y0: r.u32()?,
            x1: r.u32()?,
            y1: r.u32()?,
        })
    };
    let rect = rect_of(r)?;
    let padded = rect_of(r)?;
    for q in [rect, padded] {
        if q.x0 > q.x1 || q.y0 > q.y1 || q.x1 > width || q.y1 > height {
            return Err(format!(
                "tile [{}, {}) x [{}, {}) lies outside the {width}x{height} image",
                q.x0, q.x1, q.y0, q.y1
            ));
        }
    }
    if padded.x0 > rect.x0 || padded.y0 > rect.y0 || padded.x1 < rect.x1 || padded.y1 < rect.y1 {
        return Err(format!(
            "tile [{}, {}) x [{}, {}) has sums over [{}, {}) x [{}, {}), which do not contain it",
            rect.x0, rect.x1, rect.y0, rect.y1, padded.x0, padded.x1, padded.y0, padded.y1
        ));
    }
    let (p, n) = (padded.area(), rect.area());
    let weighted_sum = (0..p)
        .map(|_| Ok([r.i64()?, r.i64()?, r.i64()?]))
        .collect::<Result<_, String>>()?;
    let weight_sum = (0..p).map(|_| r.i64()).collect::<Result<_, _>>()?;
    let f32s = |r: &mut Reader<'_>, on: bool| -> Result<Vec<f32>, String> {
        if on {
            (0..n).map(|_| r.f32()).collect()
        } else {
            Ok(Vec::new())
        }
    };
    let depth = f32s(r, aovs.depth)?;
    let normal = if aovs.normal {
        (0..n)
            .map(|_| Ok(Vec3::new(r.f32()?, r.f32()?, r.f32()?)))
            .collect::<Result<_, String>>()?
    } else {
        Vec::new()
    };
    let albedo = if aovs.albedo {
        (0..n)
            .map(|_| Ok(Rgb::new(r.f32()?, r.f32()?, r.f32()?)))
            .collect::<Result<_, String>>()?
    } else {
        Vec::new()
    };
    let rays = if aovs.rays {
        (0..n).map(|_| r.u32()).collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    let samples = f32s(r, aovs.samples)?;
    let ao = f32s(r, aovs.ao)?;
    let stats = RayStats {
        camera: r.u64()?,
        shadow: r.u64()?,
        reflection: r.u64()?,
        refraction: r.u64()?,
    };
    Ok(FilmTile {
        rect,
        padded,
        weighted_sum,
        weight_sum,
        depth,
        normal,
        albedo,
        rays,
        samples,
        ao,
        stats,
    })
}

/// Appends little-endian `f32`s (generic, so the loop compiles to plain stores).
fn put_f32s(out: &mut Vec<u8>, values: impl Iterator<Item = f32>) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let end = self.pos + N;
        let s = self
            .bytes
            .get(self.pos..end)
            .ok_or("the partial render ends in the middle of a tile")?;
        self.pos = end;
        Ok(s.try_into().unwrap_or([0; N]))
    }
    fn u32(&mut self) -> Result<u32, String> {
        self.take::<4>().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> Result<u64, String> {
        self.take::<8>().map(u64::from_le_bytes)
    }
    fn i64(&mut self) -> Result<i64, String> {
        self.take::<8>().map(i64::from_le_bytes)
    }
    fn f32(&mut self) -> Result<f32, String> {
        self.take::<4>().map(f32::from_le_bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tile of `c` whose sums reach one pixel beyond `rect` (as a tent filter's would), with
    /// weight 1 and radiance `v` everywhere (negative and huge values included).
    fn tile(c: &RenderConfig, rect: TileRect, v: f32) -> FilmTile {
        let padded = rect.grown(1, c.width, c.height);
        let (n, p) = (rect.area(), padded.area());
        let one = whitted_core::film::FIXED_POINT_ONE as i64;
        FilmTile {
            rect,
            padded,
            weighted_sum: vec![[(v as f64 * one as f64) as i64, -one, i64::MAX / 4]; p],
            weight_sum: vec![one; p],
            depth: vec![v; n],
            normal: Vec::new(),
            albedo: Vec::new(),
            rays: vec![7; n],
            samples: vec![v + 0.5; n],
            ao: vec![0.25 * v; n],
            stats: RayStats {
                camera: n as u64,
                ..Default::default()
            },
        }
    }

    fn cfg() -> RenderConfig {
        let mut c = RenderConfig {
            width: 5,
            height: 3,
            tile_size: 2,
            ..Default::default()
        };
        c.aovs.depth = true;
        c.aovs.rays = true;
        c.aovs.samples = true;
        c.aovs.ao = true;
        c
    }

    #[test]
    fn bytes_round_trip_and_corruption_is_caught() {
        let c = cfg();
        let mut p = Partial::new(&c, 42);
        p.parts.push(PartIndex { index: 1, count: 3 });
        p.tiles = whitted_core::tiles(&c)
            .into_iter()
            .map(|r| tile(&c, r, r.x0 as f32))
            .collect();
        let bytes = p.to_bytes();
        assert_eq!(Partial::from_bytes(&bytes).unwrap(), p);
        let mut bad = bytes.clone();
        bad[40] ^= 1;
        assert!(Partial::from_bytes(&bad).unwrap_err().contains("checksum"));
        assert!(Partial::from_bytes(&bytes[..bytes.len() - 3]).is_err());
        assert!(Partial::from_bytes(b"P6 not a tile")
            .unwrap_err()
            .contains("not a whitted"));
        // A file of the previous format (f32 sums, no padding) is named as such.
        let mut old = bytes.clone();
        old[..8].copy_from_slice(b"WHTILE01");
        assert!(Partial::from_bytes(&old).unwrap_err().contains("format 01"));
    }

    #[test]
    fn parts_cover_every_tile_once_in_order() {
        let c = cfg();
        let all = whitted_core::tiles(&c);
        for count in 1..=all.len() as u32 + 2 {
            let joined: Vec<TileRect> = (0..count)
                .flat_map(|index| part_tiles(&c, PartIndex { index, count }))
                .collect();
            assert_eq!(joined, all, "split into {count}");
        }
    }

    #[test]
    fn develop_keeps_sums_bit_exact_and_finds_gaps_and_mismatches() {
        let c = cfg();
        let rects = whitted_core::tiles(&c);
        let mut a = Partial::new(&c, 1);
        let mut b = Partial::new(&c, 1);
        for (k, r) in rects.iter().enumerate() {
            let t = tile(&c, *r, k as f32);
            if k % 2 == 0 {
                a.tiles.push(t)
            } else {
                b.tiles.push(t)
            }
        }
        let direct = whitted_core::assemble(
            &c,
            &a.tiles.iter().chain(&b.tiles).cloned().collect::<Vec<_>>(),
        );
        let mut ab = a.clone();
        ab.merge(b.clone()).unwrap();
        let mut ba = b.clone();
        ba.merge(a.clone()).unwrap();
        let (ia, _) = ab.develop().unwrap();
        let (ib, sb) = ba.develop().unwrap();
        assert_eq!(ia, direct.0);
        assert_eq!(ib, direct.0);
        assert_eq!(sb, direct.1);
        // The padded sums overlap: pixel (1, 0) is in tile 0 and in the padding of tile 1.
        let full = ab.full_film().unwrap();
        let one = whitted_core::film::FIXED_POINT_ONE as i64;
        assert_eq!(full.weight_sum[1], 2 * one);
        assert_eq!(full.weighted_sum[1][1], -2 * one);
        assert_eq!(full.samples[1], 0.5);
        // Pixel (2, 0) belongs to tile 1 (v = 1), whatever the padding of tile 0 says.
        assert_eq!(ia.ao.as_ref().unwrap()[2], 0.25);
        assert!((ia.color[1].r - 0.5).abs() < 1e-6, "{:?}", ia.color[1]);
        assert!(a.develop().unwrap_err().contains("in no part"));
        let mut other = Partial::new(&c, 2);
        assert!(other.merge(a.clone()).unwrap_err().contains("fingerprints"));
        let mut twice = a.clone();
        twice.tiles.extend(a.tiles.clone());
        twice.merge(b).unwrap();
        assert!(twice.develop().unwrap_err().contains("in 2 parts"));
    }

    #[test]
    fn each_tile_developed_from_its_sources_is_the_whole_image_cropped() {
        // Tiles whose sums reach one pixel beyond them (`tile`), each developed from the tiles
        // whose sums reach into it: every pixel and output variable as in the whole image, and
        // the ray counts adding up to the whole image's.
        let c = cfg();
        let rects = whitted_core::tiles(&c);
        let mut all = Partial::new(&c, 1);
        all.tiles = rects
            .iter()
            .enumerate()
            .map(|(k, r)| tile(&c, *r, k as f32 - 2.5))
            .collect();
        let (whole, whole_stats) = all.develop().unwrap();
        let mut stats = RayStats::default();
        for (i, &r) in rects.iter().enumerate() {
            let meets = |t: &FilmTile| {
                let g = t.padded;
                g.x0 < r.x1 && r.x0 < g.x1 && g.y0 < r.y1 && r.y0 < g.y1
            };
            let sources: Vec<usize> = (0..rects.len()).filter(|&k| meets(&all.tiles[k])).collect();
            let mut part = Partial::new(&c, 1);
            part.tiles = sources.iter().map(|&k| all.tiles[k].clone()).collect();
            let (img, s) = part.develop_region(r).unwrap();
            assert_eq!((img.width, img.height), (r.width(), r.height()));
            stats = stats.add(&s);
            for y in r.y0..r.y1 {
                for x in r.x0..r.x1 {
                    let (a, b) = (
                        (y * c.width + x) as usize,
                        ((y - r.y0) * r.width() + x - r.x0) as usize,
                    );
                    assert_eq!(img.color[b], whole.color[a], "tile {i} pixel ({x}, {y})");
                    assert_eq!(img.ao.as_ref().unwrap()[b], whole.ao.as_ref().unwrap()[a]);
                    assert_eq!(
                        img.rays.as_ref().unwrap()[b],
                        whole.rays.as_ref().unwrap()[a]
                    );
                }
            }
            // Without one of its sources, a tile's border pixels come out different: the
            // sources are all needed.
            if sources.len() > 1 {
                let mut short = part.clone();
                short
                    .tiles
                    .retain(|t| t.rect != rects[sources[0].max(sources[1])]);
                if short.tiles.iter().any(|t| t.rect == r) {
                    let (img2, _) = short.develop_region(r).unwrap();
                    assert_ne!(img2.color, img.color, "tile {i}");
                }
            }
        }
        assert_eq!(stats, whole_stats);
        // A region with a pixel in no tile given, or outside the image, is refused.
        let mut lone = Partial::new(&c, 1);
        lone.tiles.push(all.tiles[0].clone());
        let big = TileRect {
            x0: 0,
            y0: 0,
            x1: 3,
            y1: 2,
        };
        assert!(lone
            .develop_region(big)
            .unwrap_err()
            .contains("pixel (2, 0) is in 0"));
        let outside = TileRect {
            x0: 4,
            y0: 0,
            x1: 6,
            y1: 1,
        };
        assert!(all.develop_region(outside).unwrap_err().contains("outside"));
    }
}
