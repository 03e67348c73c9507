//! The film of a local render, kept only where pixels are still being added to: one band of
//! fixed-point sums per row of tiles, developed into the image and dropped as soon as no tile
//! still to come can reach it.
//!
//! A whole-image film holds 32 bytes of sums per pixel until the last tile is traced, on top of
//! the 12 of the developed colour: 44 bytes per pixel at the peak, 47 GB for 32768×32768. But a
//! tile's samples reach only the filter's reach beyond it, so the pixels of tile row `b` are
//! final once the tile rows within `d = ⌈reach / tile size⌉` of it are done. [`render`] hands
//! the tiles out in row-major order, so few bands are open at once: with `T` threads at most
//! `(T + 1)·(2d + 1)` (the rows within `d` of a tile in flight, and of the row being handed out).
//! The sums are integers and each band is developed by the code that develops a whole film
//! ([`FilmTile::develop`]), so the image is bit for bit the same as from one film, in any order
//! the tiles finish.
//!
//! [`render`]: super::render

use super::{Image, RayStats, RenderConfig, TileRect};
use crate::color::Rgb;
use crate::film::FilmTile;
use crate::AovSet;
use std::collections::BTreeMap;

/// The open bands and the image they are developed into (see the module docs).
pub(super) struct BandFilm {
    width: u32,
    height: u32,
    tile_size: u32,
    /// Tile rows within this many of a tile row can add to its pixels.
    band_reach: u32,
    /// Tiles per tile row.
    tiles_per_row: u32,
    /// Tiles merged so far, per tile row.
    rows_done: Vec<u32>,
    /// The sums of the tile rows some tile has reached and that are not final yet.
    open: BTreeMap<u32, FilmTile>,
    /// The colour of the developed bands, and every tile's output variables.
    image: Image,
    stats: RayStats,
}

impl BandFilm {
    /// An empty film for `cfg`'s image (its sizes at least 1, its tile size at least 1).
    pub(super) fn new(cfg: &RenderConfig) -> BandFilm {
        let ts = cfg.tile_size.max(1);
        let px = cfg.width as usize * cfg.height as usize;
        let a = cfg.aovs;
        BandFilm {
            width: cfg.width,
            height: cfg.height,
            tile_size: ts,
            band_reach: cfg.filter.reach().div_ceil(ts),
            tiles_per_row: cfg.width.div_ceil(ts),
            rows_done: vec![0; cfg.height.div_ceil(ts) as usize],
            open: BTreeMap::new(),
            image: Image {
                width: cfg.width,
                height: cfg.height,
                color: vec![Rgb::BLACK; px],
                depth: a.depth.then(|| vec![f32::INFINITY; px]),
                normal: a.normal.then(|| vec![crate::math::Vec3::ZERO; px]),
                albedo: a.albedo.then(|| vec![Rgb::BLACK; px]),
                rays: a.rays.then(|| vec![0; px]),
                samples: a.samples.then(|| vec![0.0; px]),
                ao: a.ao.then(|| vec![1.0; px]),
            },
            stats: RayStats::default(),
        }
    }

    /// The pixels of tile row `row`, across the image.
    fn band(&self, row: u32) -> TileRect {
        TileRect {
            x0: 0,
            y0: row * self.tile_size,
            x1: self.width,
            y1: ((row + 1) * self.tile_size).min(self.height),
        }
    }

    /// The tile rows within the band reach of `row` (those whose tiles can add to its pixels,
    /// and those whose pixels its tiles can add to).
    fn near(&self, row: u32) -> std::ops::RangeInclusive<u32> {
        let last = self.rows_done.len() as u32 - 1;
        row.saturating_sub(self.band_reach)..=(row + self.band_reach).min(last)
    }

    /// Adds a traced tile of [`super::tiles`]: its sums to the bands they reach, its output
    /// variables and ray counts to the image. Returns the bands this made final, taken out, to
    /// be developed (outside any lock) and handed back to [`BandFilm::put`].
    pub(super) fn add(&mut self, tile: &FilmTile) -> Vec<(u32, FilmTile)> {
        let row = tile.rect.y0 / self.tile_size;
        for b in self.near(row) {
            let rect = self.band(b);
            self.open
                .entry(b)
                .or_insert_with(|| FilmTile::new(rect, rect, AovSet::default()))
                .merge(tile);
        }
        self.copy_aovs(tile);
        self.stats = self.stats.add(&tile.stats);
        self.rows_done[row as usize] += 1;
        let mut finals = Vec::new();
        for b in self.near(row) {
            let done = self
                .near(b)
                .all(|r| self.rows_done[r as usize] == self.tiles_per_row);
            if done {
                if let Some(band) = self.open.remove(&b) {
                    finals.push((b, band));
                }
            }
        }
        finals
    }

    /// Stores the developed colour of band `row` ([`FilmTile::develop`] of what [`BandFilm::add`]
    /// returned for it).
    pub(super) fn put(&mut self, row: u32, color: &[Rgb]) {
        let r = self.band(row);
        let w = self.width as usize;
        self.image.color[r.y0 as usize * w..r.y1 as usize * w].copy_from_slice(color);
    }

    /// The image, once every tile has been added and every band put; and the rays traced.
    pub(super) fn finish(self) -> (Image, RayStats) {
        debug_assert!(self.open.is_empty(), "bands left undeveloped");
        (self.image, self.stats)
    }

    /// Copies `tile`'s output variables (over its own pixels) into the image's.
    fn copy_aovs(&mut self, tile: &FilmTile) {
        let r = tile.rect;
        let (w, tw) = (self.width as usize, r.width() as usize);
        let img = &mut self.image;
        for y in r.y0..r.y1 {
            let dst = y as usize * w + r.x0 as usize;
            let src = (y - r.y0) as usize * tw;
            copy_row(&mut img.depth, &tile.depth, dst, src, tw);
            copy_row(&mut img.normal, &tile.normal, dst, src, tw);
            copy_row(&mut img.albedo, &tile.albedo, dst, src, tw);
            copy_row(&mut img.rays, &tile.rays, dst, src, tw);
            copy_row(&mut img.samples, &tile.samples, dst, src, tw);
            copy_row(&mut img.ao, &tile.ao, dst, src, tw);
        }
    }
}

/// `n` values from `src[s..]` to `dst[d..]`, where the image has the variable and the tile too.
fn copy_row<T: Copy>(dst: &mut Option<Vec<T>>, src: &[T], d: usize, s: usize, n: usize) {
    if let (Some(dst), Some(src)) = (dst.as_mut(), src.get(s..s + n)) {
        dst[d..d + n].copy_from_slice(src);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::{Filter, FilterKind, FIXED_POINT_ONE};

    /// A tile of `cfg` whose sums are 1 (weight) and `v` (each channel) over its padded
    /// rectangle, and whose depth is `v`.
    fn tile(cfg: &RenderConfig, rect: TileRect, v: f32) -> FilmTile {
        let padded = rect.grown(cfg.filter.reach(), cfg.width, cfg.height);
        let mut t = FilmTile::new(rect, padded, cfg.aovs);
        let one = FIXED_POINT_ONE as i64;
        t.weighted_sum
            .fill([(v as f64 * FIXED_POINT_ONE) as i64; 3]);
        t.weight_sum.fill(one);
        t.depth.fill(v);
        t.stats.camera = rect.area() as u64;
        t
    }

    #[test]
    fn bands_develop_the_whole_films_image_with_few_open_at_once() {
        // Tiles handed out in row-major order to `threads` workers that finish them in a
        // random order: the image equals the whole film's, and the open bands never exceed
        // (threads + 1)·(2d + 1).
        let mut state = 12345u32;
        let mut rnd = move |n: usize| {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 8) as usize % n
        };
        for (radius, tile_size, threads) in [(0.5, 4, 1), (1.5, 4, 2), (2.0, 1, 3), (3.0, 2, 4)] {
            let mut cfg = RenderConfig {
                width: 23,
                // Far more tile rows than the bound, so that bands left open would break it.
                height: 97,
                tile_size,
                filter: Filter::new(FilterKind::Tent, radius).unwrap(),
                ..RenderConfig::default()
            };
            cfg.aovs.depth = true;
            let rects = super::super::tiles(&cfg);
            let tiles: Vec<FilmTile> = rects
                .iter()
                .enumerate()
                .map(|(k, &r)| tile(&cfg, r, k as f32 * 0.25))
                .collect();
            let (whole, whole_stats) = super::super::assemble(&cfg, &tiles);
            let d = cfg.filter.reach().div_ceil(tile_size) as usize;
            let bound = (threads + 1) * (2 * d + 1);
            let mut film = BandFilm::new(&cfg);
            let (mut next, mut in_flight, mut most_open) = (0, Vec::new(), 0);
            while next < tiles.len() || !in_flight.is_empty() {
                while in_flight.len() < threads && next < tiles.len() {
                    in_flight.push(next);
                    next += 1;
                }
                let k = in_flight.swap_remove(rnd(in_flight.len()));
                for (row, band) in film.add(&tiles[k]) {
                    film.put(row, &band.develop());
                }
                most_open = most_open.max(film.open.len());
                assert!(
                    film.open.len() <= bound,
                    "r={radius} ts={tile_size} T={threads}"
                );
            }
            let (image, stats) = film.finish();
            assert_eq!(image, whole, "r={radius} ts={tile_size} T={threads}");
            assert_eq!(stats, whole_stats);
            assert!(bound < rects.len() / cfg.width.div_ceil(tile_size) as usize);
            // Bands are open while their neighbours are traced.
            assert!(most_open > 2 * d);
        }
    }
}
