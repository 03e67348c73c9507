//! whitted's side of `benches/bvh_vs_embree.sh`: a deterministic 1,000,000-triangle height field
//! seen by a 1920×1080 pinhole camera, primary rays plus one shadow ray per hit towards a point
//! light. Reports BVH build time, primary and shadow rays per second, traced one at a time
//! (`Geometry::intersect`, `Geometry::occluded`) and in packets of eight consecutive rays
//! (`Geometry::intersect_packet`, `Geometry::occluded_packet`), and memory per triangle, and
//! writes the mesh and both ray sets to binary files so that the Embree harness
//! (`benches/embree/bvh_embree.c`) traces exactly the same rays.
//!
//! ```text
//! cargo run --release -p whitted-core --example bvh_bench -- --threads 2 --repeat 3 --out /tmp/bvh
//! ```
//!
//! Instruction counts of the traversal alone (the repeatable measure on a busy machine): every
//! 16th row of rays, one thread, counting only inside one trace function (`trace_primary`,
//! `trace_shadow`, or their packet versions `trace_primary_packets`, `trace_shadow_packets`):
//!
//! ```text
//! cargo build --profile profiling -p whitted-core --example bvh_bench
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='bvh_bench::trace_primary' \
//!   $CARGO_TARGET_DIR/profiling/examples/bvh_bench --threads 1 --repeat 1 --row-step 16
//! ```
//!
//! File formats (little-endian): `mesh.bin` is `u32 n_vertices, u32 n_triangles`, then
//! `n_vertices × [f32; 3]`, then `n_triangles × [u32; 3]`; `primary.bin` and `shadow.bin` are
//! `u32 n_rays`, then `n_rays × [f32; 7]` (origin, direction, t_max; t_max = +∞ for primary rays).
//! Shadow rays are made by the renderer's own `spawn_ray_to` (robust origin offset, t_max just
//! below 1 with the direction reaching the light).

mod bench_util;

use bench_util::{best_of, parse_threads, write_mesh, write_rays};
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;
use whitted_core::*;

const GRID_X: u32 = 1000;
const GRID_Z: u32 = 500;
const WIDTH: u32 = 1920;
const HEIGHT: u32 = 1080;
const LIGHT: Vec3 = Vec3::new(-30.0, 40.0, -20.0);

/// Height of the terrain at (x, z): a few octaves of sines plus hashed value noise, so that the
/// surface is rough at every scale but the same on every machine.
fn height(x: f32, z: f32) -> f32 {
    let hash = |i: i32, j: i32| {
        let mut h = (i as u32).wrapping_mul(0x8da6_b343) ^ (j as u32).wrapping_mul(0xd816_3841);
        h ^= h >> 13;
        h = h.wrapping_mul(0x85eb_ca6b);
        h ^= h >> 16;
        (h & 0xffff) as f32 / 65535.0 - 0.5
    };
    let noise = |x: f32, z: f32| {
        let (i, j) = (x.floor() as i32, z.floor() as i32);
        let (fx, fz) = (x - x.floor(), z - z.floor());
        let (sx, sz) = (fx * fx * (3.0 - 2.0 * fx), fz * fz * (3.0 - 2.0 * fz));
        let a = hash(i, j) + (hash(i + 1, j) - hash(i, j)) * sx;
        let b = hash(i, j + 1) + (hash(i + 1, j + 1) - hash(i, j + 1)) * sx;
        a + (b - a) * sz
    };
    let mut h =
        1.6 * (0.31 * x).sin() * (0.47 * z).cos() + 0.8 * (0.9 * x + 1.3).sin() * (0.7 * z).sin();
    let mut amp = 1.2;
    let mut freq = 0.35;
    for _ in 0..6 {
        h += amp * noise(x * freq, z * freq);
        amp *= 0.5;
        freq *= 2.0;
    }
    h
}

fn height_field() -> Mesh {
    let (nx, nz) = (GRID_X + 1, GRID_Z + 1);
    let (size_x, size_z) = (40.0, 20.0);
    let mut mesh = Mesh::default();
    for j in 0..nz {
        for i in 0..nx {
            let x = i as f32 / GRID_X as f32 * size_x - size_x / 2.0;
            let z = j as f32 / GRID_Z as f32 * size_z;
            mesh.positions.push(Vec3::new(x, height(x, z), z));
        }
    }
    for j in 0..GRID_Z {
        for i in 0..GRID_X {
            let v = j * nx + i;
            mesh.indices.push([v, v + nx, v + 1]);
            mesh.indices.push([v + 1, v + nx, v + nx + 1]);
        }
    }
    mesh
}

fn primary_rays(row_step: u32) -> Vec<Ray> {
    let from = Vec3::new(0.0, 7.0, -9.0);
    let forward = (Vec3::new(0.0, 0.0, 9.0) - from).normalize();
    let right = Vec3::Y.cross(forward).normalize();
    let up = forward.cross(right);
    let tan_half = (50.0f32.to_radians() / 2.0).tan();
    let aspect = WIDTH as f32 / HEIGHT as f32;
    let mut rays = Vec::with_capacity((WIDTH * HEIGHT) as usize);
    for y in (0..HEIGHT).step_by(row_step as usize) {
        for x in 0..WIDTH {
            let sx = (2.0 * (x as f32 + 0.5) / WIDTH as f32 - 1.0) * tan_half * aspect;
            let sy = (1.0 - 2.0 * (y as f32 + 0.5) / HEIGHT as f32) * tan_half;
            rays.push(Ray::new(from, (forward + sx * right + sy * up).normalize()));
        }
    }
    rays
}

struct Args {
    threads: Vec<usize>,
    repeat: usize,
    out: Option<PathBuf>,
    /// Trace every `row_step`-th row of the image only (1: all), for runs under callgrind.
    row_step: u32,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        threads: vec![1, 2],
        repeat: 3,
        out: None,
        row_step: 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--threads" => args.threads = parse_threads(&value()?)?,
            "--repeat" => args.repeat = value()?.parse().map_err(|_| "bad --repeat")?,
            "--out" => args.out = Some(PathBuf::from(value()?)),
            "--row-step" => {
                args.row_step = value()?.parse().map_err(|_| "bad --row-step")?;
                if args.row_step == 0 {
                    return Err("--row-step must be at least 1".into());
                }
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(args)
}

/// How many of `rays` hit something. Out of line so that callgrind can count it alone.
#[inline(never)]
fn trace_primary(geometry: &Geometry, rays: &[Ray], chunk: usize) -> usize {
    rays.par_chunks(chunk)
        .map(|c| c.iter().filter(|r| geometry.intersect(r).is_some()).count())
        .sum()
}

/// How many of `rays` are blocked.
#[inline(never)]
fn trace_shadow(geometry: &Geometry, rays: &[Ray], chunk: usize) -> usize {
    rays.par_chunks(chunk)
        .map(|c| c.iter().filter(|r| geometry.occluded(r)).count())
        .sum()
}

/// [`trace_primary`] with the rays taken eight at a time (`Geometry::intersect_packet`).
#[inline(never)]
fn trace_primary_packets(geometry: &Geometry, rays: &[Ray], chunk: usize) -> usize {
    rays.par_chunks(chunk)
        .map(|c| {
            c.chunks(8)
                .map(|p| geometry.intersect_packet(p).iter().flatten().count())
                .sum::<usize>()
        })
        .sum()
}

/// [`trace_shadow`] with the rays taken eight at a time (`Geometry::occluded_packet`).
#[inline(never)]
fn trace_shadow_packets(geometry: &Geometry, rays: &[Ray], chunk: usize) -> usize {
    rays.par_chunks(chunk)
        .map(|c| {
            c.chunks(8)
                .map(|p| geometry.occluded_packet(p).count_ones() as usize)
                .sum::<usize>()
        })
        .sum()
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let t = Instant::now();
    let mesh = height_field();
    let n_tris = mesh.indices.len();
    let mut geometry = Geometry::default();
    let mesh_id = geometry.add_mesh(mesh);
    geometry.root.prims = vec![Primitive {
        shape: Shape::Mesh(MeshShape {
            mesh: mesh_id,
            face_materials: false,
        }),
        material: MaterialId(0),
    }];
    let rays = primary_rays(args.row_step);
    eprintln!(
        "generated {n_tris} triangles and {} rays in {:.2} s",
        rays.len(),
        t.elapsed().as_secs_f64()
    );

    let mut shadow_rays: Vec<Ray> = Vec::new();
    for &n_threads in &args.threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n_threads)
            .build()
            .expect("a rayon pool");
        pool.install(|| {
            // The copy of the unbuilt geometry is made outside the timed region.
            let mut build_s = f64::INFINITY;
            let mut built = geometry.clone();
            for _ in 0..args.repeat.max(1) {
                let mut g = geometry.clone();
                let t = Instant::now();
                g.build_accel();
                build_s = build_s.min(t.elapsed().as_secs_f64());
                built = g;
            }
            let stats = built.bvh_stats();
            let chunk = 4096;
            // Timed like the Embree harness: trace and count, keeping nothing per ray.
            let (primary_s, primary_cpu, n_hits) = best_of(args.repeat, || trace_primary(&built, &rays, chunk));
            if shadow_rays.is_empty() {
                shadow_rays = rays
                    .par_iter()
                    .filter_map(|r| {
                        built
                            .intersect(r)
                            .map(|h| built.interaction(r, &h).spawn_ray_to(LIGHT))
                    })
                    .collect();
            }
            let (shadow_s, shadow_cpu, n_occluded) =
                best_of(args.repeat, || trace_shadow(&built, &shadow_rays, chunk));
            let (primary8_s, primary8_cpu, n_hits8) =
                best_of(args.repeat, || trace_primary_packets(&built, &rays, chunk));
            let (shadow8_s, shadow8_cpu, n_occluded8) =
                best_of(args.repeat, || trace_shadow_packets(&built, &shadow_rays, chunk));
            let mesh = &built.meshes[0];
            let mesh_bytes = std::mem::size_of_val(mesh.positions.as_slice())
                + std::mem::size_of_val(mesh.indices.as_slice());
            let prim_bytes = built.root.prims.len() * std::mem::size_of::<Primitive>();
            let total_bytes = stats.bytes + mesh_bytes + prim_bytes;
            println!(
                "whitted threads={n_threads} build_s={build_s:.4} primary_mrays={:.3} shadow_mrays={:.3} \
                 primary_rays={} primary_hits={n_hits} shadow_rays={} shadow_occluded={n_occluded} \
                 nodes={} leaves={} leaf_block={} depth={} sah_cost={:.2} bvh_bytes_per_tri={:.1} mesh_bytes_per_tri={:.1} \
                 prim_bytes_per_tri={:.1} total_bytes_per_tri={:.1} primary_cpu_mrays={:.3} \
                 shadow_cpu_mrays={:.3} primary8_mrays={:.3} shadow8_mrays={:.3} \
                 primary8_cpu_mrays={:.3} shadow8_cpu_mrays={:.3} primary8_hits={n_hits8} \
                 shadow8_occluded={n_occluded8}",
                rays.len() as f64 / primary_s / 1e6,
                shadow_rays.len() as f64 / shadow_s / 1e6,
                rays.len(),
                shadow_rays.len(),
                stats.nodes,
                stats.leaves,
                whitted_core::accel::bvh::mesh_leaf_block(),
                stats.depth,
                stats.sah_cost,
                stats.bytes as f64 / n_tris as f64,
                mesh_bytes as f64 / n_tris as f64,
                prim_bytes as f64 / n_tris as f64,
                total_bytes as f64 / n_tris as f64,
                rays.len() as f64 / primary_cpu / 1e6,
                shadow_rays.len() as f64 / shadow_cpu / 1e6,
                rays.len() as f64 / primary8_s / 1e6,
                shadow_rays.len() as f64 / shadow8_s / 1e6,
                rays.len() as f64 / primary8_cpu / 1e6,
                shadow_rays.len() as f64 / shadow8_cpu / 1e6,
            );
        });
    }
    if let Some(dir) = &args.out {
        let written = std::fs::create_dir_all(dir)
            .and_then(|_| write_mesh(&dir.join("mesh.bin"), &geometry.meshes[0]))
            .and_then(|_| write_rays(&dir.join("primary.bin"), &rays))
            .and_then(|_| write_rays(&dir.join("shadow.bin"), &shadow_rays));
        if let Err(e) = written {
            eprintln!("error: cannot write to {}: {e}", dir.display());
            std::process::exit(1);
        }
    }
}
