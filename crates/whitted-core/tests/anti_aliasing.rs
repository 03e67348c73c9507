//! Anti-aliasing as statistics: samplers, filters and adaptive supersampling measured against
//! images whose true pixel values are known in closed form.
//!
//! Scenes are seen by an orthographic camera one world unit per pixel, lit by ambient light only
//! (no light sources), so a pixel's true value is the area-weighted mean of the surfaces it covers:
//! - the *edge*: a white half-plane over a black background, its edge through the image at a known
//!   angle; the truth is each pixel's covered area, by polygon clipping;
//! - the *checkerboard*: a black and white board of cells smaller than a pixel; the truth is the
//!   separable integral of two square waves.

use whitted_core::*;

/// Film pixel (px, py) → world point: the camera looks down +z with +y up, so image right is −x.
fn world(w: u32, h: u32, px: f64, py: f64, z: f32) -> Vec3 {
    Vec3::new(
        (w as f64 / 2.0 - px) as f32,
        (h as f64 / 2.0 - py) as f32,
        z,
    )
}

fn camera(h: u32) -> Camera {
    let frame = CameraFrame::new(Vec3::new(0.0, 0.0, -10.0), Vec3::Z, Vec3::Y).unwrap();
    Camera::Orthographic {
        frame,
        size: h as f32,
    }
}

/// Only ambient light: colour = ambient × diffuse texture, no shadow rays.
fn ambient_scene(geometry: Geometry, materials: Vec<Material>, h: u32) -> Scene {
    Scene::new(
        geometry,
        materials,
        vec![],
        Rgb::WHITE,
        Rgb::BLACK,
        camera(h),
    )
    .unwrap()
}

/// The half-plane of film points p with (p − c)·n ≥ 0, where c is the image centre and n the unit
/// normal at `angle_deg` from the film's +x axis.
struct Edge {
    w: u32,
    h: u32,
    n: (f64, f64),
}

impl Edge {
    fn new(w: u32, h: u32, angle_deg: f64) -> Edge {
        let a = angle_deg.to_radians();
        Edge {
            w,
            h,
            n: (a.cos(), a.sin()),
        }
    }

    fn side(&self, x: f64, y: f64) -> f64 {
        (x - self.w as f64 / 2.0) * self.n.0 + (y - self.h as f64 / 2.0) * self.n.1
    }

    /// One big triangle whose edge is the half-plane's boundary.
    fn scene(&self) -> Scene {
        let (cx, cy) = (self.w as f64 / 2.0, self.h as f64 / 2.0);
        let (tx, ty) = (-self.n.1, self.n.0);
        let far = 1.0e4;
        let mut geometry = Geometry::default();
        let mesh = geometry.add_mesh(Mesh {
            positions: vec![
                world(self.w, self.h, cx + far * tx, cy + far * ty, 0.0),
                world(self.w, self.h, cx - far * tx, cy - far * ty, 0.0),
                world(
                    self.w,
                    self.h,
                    cx + far * self.n.0,
                    cy + far * self.n.1,
                    0.0,
                ),
            ],
            indices: vec![[0, 1, 2]],
            ..Default::default()
        });
        geometry.root.prims.push(Primitive {
            shape: Shape::Triangle(Triangle { mesh, index: 0 }),
            material: MaterialId(0),
        });
        ambient_scene(geometry, vec![Material::matte(Rgb::WHITE)], self.h)
    }

    /// Area of pixel (x, y) inside the half-plane: the unit square clipped by the line
    /// (Sutherland–Hodgman), then the shoelace formula.
    fn coverage(&self, x: u32, y: u32) -> f64 {
        let (x, y) = (x as f64, y as f64);
        let square = [(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)];
        let mut poly = Vec::new();
        for i in 0..4 {
            let (p, q) = (square[i], square[(i + 1) % 4]);
            let (sp, sq) = (self.side(p.0, p.1), self.side(q.0, q.1));
            if sp >= 0.0 {
                poly.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                poly.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
            }
        }
        let n = poly.len();
        let twice: f64 = (0..n)
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        (twice / 2.0).abs()
    }
}

/// A black and white checkerboard of `cell`-pixel cells filling the view.
struct Board {
    w: u32,
    h: u32,
    cell: f64,
}

impl Board {
    fn scene(&self) -> Scene {
        let mut geometry = Geometry::default();
        geometry.root.prims.push(Primitive {
            // Half a cell deep, so that the solid texture's z cell index is 0 and even.
            shape: Shape::Plane(Plane::new(
                Vec3::new(0.0, 0.0, 0.5 * self.cell as f32),
                Vec3::NEG_Z,
            )),
            material: MaterialId(0),
        });
        let board = Texture::Checker(Checker {
            even: Rgb::WHITE,
            odd: Rgb::BLACK,
            size: self.cell as f32,
            solid: true,
        });
        let material = Material {
            diffuse: board,
            ..Material::matte(Rgb::WHITE)
        };
        ambient_scene(geometry, vec![material], self.h)
    }

    /// ∫ over [a, b] of the square wave that is +1 on even cells and −1 on odd ones.
    fn wave_integral(&self, a: f64, b: f64) -> f64 {
        let c = self.cell;
        // The antiderivative from 0 is a triangle wave of period 2c.
        let tri = |x: f64| {
            let t = x.rem_euclid(2.0 * c);
            if t < c {
                t
            } else {
                2.0 * c - t
            }
        };
        tri(b) - tri(a)
    }

    /// Mean of the board over pixel (x, y): ½ + ½·(mean of s(wx))·(mean of s(wy)).
    fn coverage(&self, x: u32, y: u32) -> f64 {
        let p0 = world(self.w, self.h, x as f64 + 1.0, y as f64 + 1.0, 0.0);
        let p1 = world(self.w, self.h, x as f64, y as f64, 0.0);
        let sx = self.wave_integral(p0.x as f64, p1.x as f64);
        let sy = self.wave_integral(p0.y as f64, p1.y as f64);
        0.5 + 0.5 * sx * sy
    }
}

fn config(w: u32, h: u32, sampler: PixelSampler) -> RenderConfig {
    RenderConfig {
        width: w,
        height: h,
        sampler,
        threads: Some(1),
        ..Default::default()
    }
}

fn sampler(kind: SamplerKind, n: u32) -> PixelSampler {
    PixelSampler::new(kind, n).unwrap()
}

/// Per-pixel errors (red channel) against the truth.
fn errors(out: &RenderOutput, truth: impl Fn(u32, u32) -> f64) -> Vec<f64> {
    let w = out.image.width;
    (0..out.image.height)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| out.image.color[(y * w + x) as usize].r as f64 - truth(x, y))
        .collect()
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
}

/// RMS over the pixels the edge crosses (the others are exact for every sampler).
fn edge_rms(edge: &Edge, out: &RenderOutput) -> f64 {
    let e = errors(out, |x, y| edge.coverage(x, y));
    let crossed: Vec<f64> = e
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            let (x, y) = (*i as u32 % edge.w, *i as u32 / edge.w);
            let c = edge.coverage(x, y);
            c > 0.0 && c < 1.0
        })
        .map(|(_, v)| *v)
        .collect();
    rms(&crossed)
}

fn render_edge(edge: &Edge, scene: &Scene, sampler: PixelSampler, seed: u64) -> RenderOutput {
    let cfg = RenderConfig {
        seed,
        ..config(edge.w, edge.h, sampler)
    };
    render(scene, &cfg, &|_, _| {})
}

/// Edge RMS pooled over a few seeds, so that the comparison is of the samplers, not of one draw.
fn pooled_edge_rms(edge: &Edge, scene: &Scene, sampler: PixelSampler) -> f64 {
    let seeds = [1u64, 2, 3, 4];
    let ms: f64 = seeds
        .iter()
        .map(|&s| edge_rms(edge, &render_edge(edge, scene, sampler, s)).powi(2))
        .sum();
    (ms / seeds.len() as f64).sqrt()
}

#[test]
fn ambient_scenes_reproduce_their_closed_form_truth() {
    // With 32×32 jittered samples the estimate is within a few thousandths of the truth, which
    // checks the scene set-up (camera mapping, orientation) against the closed forms.
    let edge = Edge::new(48, 32, 30.0);
    let out = render_edge(
        &edge,
        &edge.scene(),
        sampler(SamplerKind::Jittered, 1024),
        0,
    );
    let worst = errors(&out, |x, y| edge.coverage(x, y))
        .iter()
        .fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(worst < 0.01, "edge: worst pixel error {worst}");
    let board = Board {
        w: 16,
        h: 16,
        cell: 0.37,
    };
    let cfg = config(16, 16, sampler(SamplerKind::Jittered, 1024));
    let out = render(&board.scene(), &cfg, &|_, _| {});
    let worst = errors(&out, |x, y| board.coverage(x, y))
        .iter()
        .fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(worst < 0.03, "board: worst pixel error {worst}");
}

#[test]
fn edge_error_falls_as_samples_grow() {
    let edge = Edge::new(64, 64, 27.0);
    let scene = edge.scene();
    for kind in [
        SamplerKind::Random,
        SamplerKind::Jittered,
        SamplerKind::Sobol,
    ] {
        let counts = [1u32, 4, 16, 64];
        let e: Vec<f64> = counts
            .iter()
            .map(|&n| pooled_edge_rms(&edge, &scene, sampler(kind, n)))
            .collect();
        eprintln!("{kind:?}: edge RMS at {counts:?} spp = {e:?}");
        assert!(e.windows(2).all(|p| p[1] < p[0]), "{kind:?}: {e:?}");
        // Random sampling's error falls as 1/√n: 16× the samples, ¼ the error.
        if kind == SamplerKind::Random {
            let ratio = e[3] / e[1];
            assert!(
                (0.18..0.33).contains(&ratio),
                "random 64 vs 4 spp: ratio {ratio}"
            );
        }
    }
}

#[test]
fn jittered_beats_random_at_equal_counts() {
    let edge = Edge::new(64, 64, 27.0);
    let scene = edge.scene();
    for n in [4u32, 16, 64] {
        let random = pooled_edge_rms(&edge, &scene, sampler(SamplerKind::Random, n));
        let jittered = pooled_edge_rms(&edge, &scene, sampler(SamplerKind::Jittered, n));
        eprintln!("{n} spp: random {random:.4}, jittered {jittered:.4}");
        // Stratification removes the variance between strata; on an edge jittered sampling's
        // error falls as n^(−3/4) against random's n^(−1/2).
        assert!(
            jittered < 0.8 * random,
            "{n} spp: jittered {jittered} vs random {random}"
        );
    }
}

#[test]
fn regular_grid_aliases_on_a_fine_checkerboard_where_jittered_does_not() {
    // Cells of 0.126 px: the board's period (0.252 px) beats against the 4×4 grid's spacing
    // (0.25 px), which folds the board into a moiré of period 1/(1/0.25 − 1/0.252) = 31.5 px,
    // long enough to survive the block averaging below.
    let board = Board {
        w: 64,
        h: 64,
        cell: 0.126,
    };
    let scene = board.scene();
    let measure = |kind| {
        let out = render(&scene, &config(64, 64, sampler(kind, 16)), &|_, _| {});
        let e = errors(&out, |x, y| board.coverage(x, y));
        // Aliasing is error at low frequency: it survives averaging over 4×4-pixel blocks, which
        // divides uncorrelated noise by 4.
        let mut blocks = Vec::new();
        for by in 0..16 {
            for bx in 0..16 {
                let mut s = 0.0;
                for y in 0..4 {
                    for x in 0..4 {
                        s += e[((by * 4 + y) * 64 + bx * 4 + x) as usize];
                    }
                }
                blocks.push(s / 16.0);
            }
        }
        (rms(&e), rms(&blocks))
    };
    let (grid, grid_blocks) = measure(SamplerKind::Grid);
    let (jit, jit_blocks) = measure(SamplerKind::Jittered);
    eprintln!(
        "grid RMS {grid:.4} (blocks {grid_blocks:.4}); jittered {jit:.4} (blocks {jit_blocks:.4})"
    );
    // Jittered: 16 samples of a ±½ signal give noise of about 0.5/√16 = 0.125, and blocks 0.03.
    assert!(
        jit < 0.16 && jit_blocks < 0.05,
        "jittered {jit}, blocks {jit_blocks}"
    );
    assert!(grid > 2.0 * jit, "grid {grid} vs jittered {jit}");
    assert!(
        grid_blocks > 4.0 * jit_blocks,
        "grid blocks {grid_blocks} vs {jit_blocks}"
    );
}

#[test]
fn adaptive_matches_a_4x4_grid_on_the_edge_with_fewer_rays() {
    let edge = Edge::new(64, 64, 27.0);
    let scene = edge.scene();
    let grid = render_edge(&edge, &scene, sampler(SamplerKind::Grid, 16), 0);
    let cfg = RenderConfig {
        adaptive: Some(Adaptive {
            threshold: 0.1,
            max_depth: 3,
        }),
        tile_size: 64,
        ..config(64, 64, PixelSampler::CENTER)
    };
    let adaptive = render(&scene, &cfg, &|_, _| {});
    let (e_grid, e_adaptive) = (edge_rms(&edge, &grid), edge_rms(&edge, &adaptive));
    let (r_grid, r_adaptive) = (grid.stats.camera, adaptive.stats.camera);
    eprintln!("edge RMS: grid 4x4 {e_grid:.4} with {r_grid} rays; adaptive {e_adaptive:.4} with {r_adaptive} rays");
    assert!(
        e_adaptive <= e_grid,
        "adaptive {e_adaptive} vs grid {e_grid}"
    );
    assert!(
        r_adaptive * 4 < r_grid,
        "adaptive {r_adaptive} rays vs grid {r_grid}"
    );
}

#[test]
fn adaptive_spends_one_ray_per_pixel_on_flat_regions() {
    let edge = Edge::new(64, 48, 27.0);
    let scene = edge.scene();
    let cfg = RenderConfig {
        adaptive: Some(Adaptive::default()),
        tile_size: 64,
        aovs: AovSet {
            samples: true,
            ..Default::default()
        },
        ..config(64, 48, PixelSampler::CENTER)
    };
    let out = render(&scene, &cfg, &|_, _| {});
    let samples = out.image.samples.as_ref().unwrap();
    let (mut flat, mut flat_pixels) = (0.0f64, 0);
    for y in 1..47u32 {
        for x in 1..63u32 {
            // Pixels whose 3×3 neighbourhood is entirely on one side of the edge.
            let near = (0..9).any(|k| {
                let c = edge.coverage(x + k % 3 - 1, y + k / 3 - 1);
                c > 0.0 && c < 1.0
            });
            if !near {
                flat += samples[(y * 64 + x) as usize] as f64;
                flat_pixels += 1;
            }
        }
    }
    assert!(flat_pixels > 2000);
    assert_eq!(flat / flat_pixels as f64, 1.0, "samples per flat pixel");
    // In all, corners cost (W+1)(H+1) rays; subdivision adds rays only along the edge.
    let corners = 65 * 49;
    let edge_pixels = (0..48 * 64)
        .filter(|i| {
            let c = edge.coverage(i % 64, i / 64);
            c > 0.0 && c < 1.0
        })
        .count() as u64;
    eprintln!(
        "{} camera rays: {corners} corners + {} for {edge_pixels} edge pixels",
        out.stats.camera,
        out.stats.camera - corners
    );
    assert!(out.stats.camera >= corners);
    // At depth 2 a pixel's subdivision adds at most 5 × 4 + 5 = 21 points; crossing pixels
    // and their neighbours share edge midpoints, so the measured extra stays below that bound.
    assert!(out.stats.camera - corners <= 21 * edge_pixels);
    let total: f64 = samples.iter().map(|&s| s as f64).sum();
    assert!(
        total <= out.stats.camera as f64 + 1e-6,
        "attributed {total} > traced {}",
        out.stats.camera
    );
}

/// A scene with everything: reflective and refractive spheres over a checkerboard, a light, so
/// that the determinism tests see shadow, reflection and refraction rays.
fn busy_scene() -> Scene {
    let mut geometry = Geometry::default();
    geometry.root.prims.push(Primitive {
        shape: Shape::Plane(Plane::new(Vec3::new(0.0, -1.0, 0.0), Vec3::Y)),
        material: MaterialId(0),
    });
    geometry.root.prims.push(Primitive {
        shape: Shape::Sphere(Sphere {
            center: Vec3::new(-0.8, 0.0, 3.0),
            radius: 1.0,
        }),
        material: MaterialId(1),
    });
    geometry.root.prims.push(Primitive {
        shape: Shape::Sphere(Sphere {
            center: Vec3::new(1.0, -0.3, 2.2),
            radius: 0.7,
        }),
        material: MaterialId(2),
    });
    let board = Material {
        diffuse: Texture::Checker(Checker {
            even: Rgb::new(0.9, 0.8, 0.1),
            odd: Rgb::new(0.8, 0.1, 0.1),
            size: 0.5,
            solid: true,
        }),
        ..Material::matte(Rgb::WHITE)
    };
    let light = Light::Point(PointLight {
        position: Vec3::new(2.0, 4.0, -1.0),
        color: Rgb::WHITE,
        attenuation: Attenuation::NONE,
    });
    let frame = CameraFrame::new(
        Vec3::new(0.0, 0.5, -2.0),
        Vec3::new(0.0, -0.15, 1.0),
        Vec3::Y,
    )
    .unwrap();
    Scene::new(
        geometry,
        vec![
            board,
            Material::mirror(Rgb::splat(0.8)),
            Material::glass(1.5),
        ],
        vec![light],
        Rgb::splat(0.1),
        Rgb::new(0.3, 0.5, 0.9),
        Camera::perspective(frame, 50.0),
    )
    .unwrap()
}

fn bits(img: &Image) -> Vec<u32> {
    let mut out: Vec<u32> = img
        .color
        .iter()
        .flat_map(|c| c.to_array().map(f32::to_bits))
        .collect();
    for v in [&img.samples, &img.depth].into_iter().flatten() {
        out.extend(v.iter().map(|x| x.to_bits()));
    }
    if let Some(v) = &img.rays {
        out.extend(v);
    }
    out
}

#[test]
fn every_tiling_thread_count_and_tile_order_gives_the_same_bytes() {
    let (w, h) = (37, 29);
    let scene = busy_scene();
    let cases = [
        (
            sampler(SamplerKind::Jittered, 4),
            None,
            Filter::with_default_radius(FilterKind::Mitchell),
        ),
        (
            sampler(SamplerKind::Sobol, 8),
            None,
            Filter::with_default_radius(FilterKind::Lanczos),
        ),
        (
            sampler(SamplerKind::Random, 3),
            None,
            Filter::new(FilterKind::Gaussian, 1.7).unwrap(),
        ),
        (
            sampler(SamplerKind::Halton, 5),
            None,
            Filter::new(FilterKind::Box, 1.2).unwrap(),
        ),
        (
            PixelSampler::CENTER,
            Some(Adaptive {
                threshold: 0.05,
                max_depth: 2,
            }),
            Filter::with_default_radius(FilterKind::Tent),
        ),
    ];
    for (sampler, adaptive, filter) in cases {
        let base = RenderConfig {
            width: w,
            height: h,
            sampler,
            adaptive,
            filter,
            seed: 17,
            aovs: AovSet {
                depth: true,
                rays: true,
                samples: true,
                ..Default::default()
            },
            ..Default::default()
        };
        let reference = render(
            &scene,
            &RenderConfig {
                tile_size: 64,
                threads: Some(1),
                ..base.clone()
            },
            &|_, _| {},
        );
        for (tile_size, threads) in [(1, 2), (5, 1), (7, 2), (16, 2)] {
            let cfg = RenderConfig {
                tile_size,
                threads: Some(threads),
                ..base.clone()
            };
            let out = render(&scene, &cfg, &|_, _| {});
            assert!(
                bits(&out.image) == bits(&reference.image),
                "{sampler:?} {adaptive:?} {filter:?}: tile {tile_size}, {threads} threads"
            );
        }
        // Tiles rendered one by one and assembled in reverse order.
        let cfg = RenderConfig {
            tile_size: 6,
            ..base.clone()
        };
        let mut parts: Vec<FilmTile> = tiles(&cfg)
            .into_iter()
            .map(|r| render_tile(&scene, &cfg, r))
            .collect();
        parts.reverse();
        let (image, _) = assemble(&cfg, &parts);
        assert!(
            bits(&image) == bits(&reference.image),
            "{sampler:?} {filter:?}: reversed tiles"
        );
        // And a different seed does change a random pattern.
        if sampler.kind != SamplerKind::Center {
            let other = render(
                &scene,
                &RenderConfig {
                    seed: 18,
                    ..base.clone()
                },
                &|_, _| {},
            );
            assert!(
                other.image.color != reference.image.color,
                "{sampler:?}: seed ignored"
            );
        }
    }
}

#[test]
fn one_centre_sample_through_the_half_pixel_box_is_the_plain_ray_through_each_centre() {
    // The default configuration must stay the lecture's one ray per pixel: the film's fixed point
    // may round each value to a multiple of 2⁻³², and nothing more.
    let (w, h) = (23, 17);
    let scene = busy_scene();
    let cfg = RenderConfig {
        width: w,
        height: h,
        tile_size: 8,
        ..Default::default()
    };
    let out = render(&scene, &cfg, &|_, _| {});
    let mut ctx = TraceCtx::new(&scene, &cfg);
    // The film position exactly as the one-ray renderer computed it: centre times 1/size.
    let aspect = w as f32 / h as f32;
    let (inv_w, inv_h) = (1.0 / w as f32, 1.0 / h as f32);
    for y in 0..h {
        for x in 0..w {
            let ray = scene.camera.generate_ray(
                (x as f32 + 0.5) * inv_w,
                (y as f32 + 0.5) * inv_h,
                aspect,
            );
            let (l, _) = ctx.trace_camera_ray(&ray);
            let got = out.image.color[(y * w + x) as usize];
            for (g, e) in got.to_array().into_iter().zip(l.to_array()) {
                // Rounding to a multiple of 2⁻³² errs by at most 2⁻³³, and that multiple converts
                // to f32 exactly (below 2⁻⁸ it has at most 24 significant bits; above, it is L).
                assert!((g - e).abs() <= 2f32.powi(-33), "({x}, {y}): {g} vs {e}");
            }
        }
    }
    assert_eq!(out.stats.camera, (w * h) as u64);
}

#[test]
fn adaptive_traces_each_corner_once_within_a_tile() {
    // An empty scene is flat everywhere: one ray per lattice corner, (W+1)(H+1) in one tile;
    // with 8-pixel tiles the shared borders are traced once per tile that touches them.
    let (w, h) = (40u32, 24u32);
    let scene = ambient_scene(Geometry::default(), vec![Material::matte(Rgb::WHITE)], h);
    let cfg = RenderConfig {
        adaptive: Some(Adaptive::default()),
        ..config(w, h, PixelSampler::CENTER)
    };
    let one_tile = render(
        &scene,
        &RenderConfig {
            tile_size: 64,
            ..cfg.clone()
        },
        &|_, _| {},
    );
    assert_eq!(one_tile.stats.camera, ((w + 1) * (h + 1)) as u64);
    let tiled = render(
        &scene,
        &RenderConfig {
            tile_size: 8,
            ..cfg
        },
        &|_, _| {},
    );
    let (tx, ty) = (w / 8, h / 8);
    assert_eq!(tiled.stats.camera, (tx * ty * 9 * 9) as u64);
    assert_eq!(tiled.image.color, one_tile.image.color);
}
