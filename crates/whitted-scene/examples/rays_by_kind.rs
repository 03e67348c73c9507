//! whitted's side of the scene part of `benches/bvh_vs_embree.sh`: the rays the full Whitted
//! integrator traces to render a scene (`scenes/dragon_glass.toml`: the glass dragon at depth 5),
//! traced again kind by kind, so that each kind gets its own rays per second.
//!
//! 1. Renders the scene once with the ray log on (`whitted_core::trace_ray_log`): every camera,
//!    shadow, reflection and refraction ray, exactly as traced, in a fixed order. Their counts
//!    must equal an ordinary render's, which is checked.
//! 2. For each thread count: times the ordinary render (the integrator's rays per second, shading
//!    included), then traces each kind's rays alone, as the integrator queried them:
//!    `Geometry::intersect` for camera, reflection and refraction rays, `Geometry::occluded` for
//!    shadow rays. Best of `--repeat` runs, in wall and CPU seconds.
//! 3. With `--out DIR`, writes the scene's surfaces as one triangle mesh in world space
//!    (`mesh.bin`) and each kind's rays (`camera.bin`, `shadow.bin`, `reflection.bin`,
//!    `refraction.bin`), in the formats of `bench_util`, for the Embree harness
//!    (`benches/embree/bvh_embree.c --kinds DIR ...`) to trace the same rays. An infinite plane
//!    becomes a square twice as wide as the farthest hit on it, so that every hit whitted finds on
//!    the plane lies on the square; other analytic shapes (spheres, boxes) have no such stand-in
//!    and are refused.
//!
//! ```text
//! cargo run --release -p whitted-scene --example rays_by_kind -- scenes/dragon_glass.toml \
//!   --threads 1,2 --repeat 3 --out /tmp/kinds
//! ```
//!
//! Prints one line of key=value pairs per thread count. `--only KIND` traces one kind alone (and
//! skips the render's timing), to count its instructions:
//!
//! ```text
//! cargo build --profile profiling -p whitted-scene --example rays_by_kind
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='rays_by_kind::trace_closest' \
//!   $CARGO_TARGET_DIR/profiling/examples/rays_by_kind scenes/dragon_glass.toml \
//!   --threads 1 --repeat 1 --only reflection
//! ```

#[path = "../../whitted-core/examples/bench_util/mod.rs"]
mod bench_util;

use bench_util::{best_of, parse_threads, write_mesh, write_rays};
use rayon::prelude::*;
use std::path::PathBuf;
use whitted_core::math::coordinate_system;
use whitted_core::*;

/// The kinds in the order they are reported, with the query each is traced with.
const KINDS: [(RayKind, &str, bool); 4] = [
    (RayKind::Camera, "camera", false),
    (RayKind::Shadow, "shadow", true),
    (RayKind::Reflection, "reflection", false),
    (RayKind::Refraction, "refraction", false),
];

struct Args {
    scene: PathBuf,
    threads: Vec<usize>,
    repeat: usize,
    out: Option<PathBuf>,
    /// Trace only this kind (for profiling one kind under callgrind).
    only: Option<String>,
}

fn parse_args() -> Result<Args, String> {
    let mut scene = None;
    let mut args = Args {
        scene: PathBuf::new(),
        threads: vec![1, 2],
        repeat: 3,
        out: None,
        only: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--threads" => args.threads = parse_threads(&value()?)?,
            "--repeat" => args.repeat = value()?.parse().map_err(|_| "bad --repeat")?,
            "--out" => args.out = Some(PathBuf::from(value()?)),
            "--only" => {
                let kind = value()?;
                if !KINDS.iter().any(|k| k.1 == kind) {
                    return Err(format!("unknown ray kind `{kind}`"));
                }
                args.only = Some(kind);
            }
            other if other.starts_with('-') => return Err(format!("unknown option `{other}`")),
            other if scene.is_none() => scene = Some(PathBuf::from(other)),
            other => return Err(format!("unexpected argument `{other}`")),
        }
    }
    args.scene = scene.ok_or(
        "usage: rays_by_kind SCENE [--threads 1,2] [--repeat N] [--out DIR] [--only KIND]",
    )?;
    Ok(args)
}

/// How many of `rays` hit something. Out of line so that callgrind can count it alone.
#[inline(never)]
fn trace_closest(geometry: &Geometry, rays: &[Ray]) -> usize {
    rays.par_chunks(4096)
        .map(|c| c.iter().filter(|r| geometry.intersect(r).is_some()).count())
        .sum()
}

/// How many of `rays` are blocked.
#[inline(never)]
fn trace_any(geometry: &Geometry, rays: &[Ray]) -> usize {
    rays.par_chunks(4096)
        .map(|c| c.iter().filter(|r| geometry.occluded(r)).count())
        .sum()
}

/// The scene's surfaces as one world-space triangle mesh, with each infinite plane cut to a
/// square centred on the point of the plane nearest the origin, of half-width `plane_half`.
fn triangles(geometry: &Geometry, plane_half: f32) -> Result<Mesh, String> {
    let mut mesh = Mesh {
        positions: Vec::new(),
        normals: Vec::new(),
        uvs: Vec::new(),
        indices: Vec::new(),
        face_materials: Vec::new(),
    };
    let mut add = |tri: [Point3; 3]| {
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(tri);
        mesh.indices.push([base, base + 1, base + 2]);
    };
    let mut shape = |shape: &Shape, to_world: Option<&Transform>| -> Result<(), String> {
        let world = |p: Point3| to_world.map_or(p, |m| m.point(p));
        match shape {
            Shape::Mesh(m) => {
                let tris = &geometry.mesh(m.mesh);
                for &[a, b, c] in &tris.indices {
                    let p = |i: u32| world(tris.positions[i as usize]);
                    add([p(a), p(b), p(c)]);
                }
            }
            Shape::Triangle(t) => add(t.vertices(geometry).map(world)),
            Shape::Plane(p) => {
                let centre = p.normal * p.offset;
                let (u, v) = coordinate_system(p.normal);
                let (u, v) = (u * plane_half, v * plane_half);
                let corner = |a: f32, b: f32| world(centre + a * u + b * v);
                add([corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0)]);
                add([corner(-1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)]);
            }
            Shape::Sphere(_) | Shape::Cuboid(_) => {
                return Err(
                    "the Embree comparison takes scenes of meshes, triangles and planes \
                            only (this one has a sphere or a box)"
                        .into(),
                )
            }
            Shape::Instance(_) => unreachable!("instances are expanded by the caller"),
        }
        Ok(())
    };
    for prim in &geometry.root.prims {
        match &prim.shape {
            Shape::Instance(inst) => {
                for inner in &geometry.groups[inst.group.0 as usize].prims {
                    shape(&inner.shape, Some(&inst.world_from_object))?;
                }
            }
            other => shape(other, None)?,
        }
    }
    Ok(mesh)
}

/// The distance from the plane's own centre (its point nearest the origin) of the farthest hit
/// any of `rays` makes on an infinite plane, 0 if none does.
fn farthest_plane_hit(geometry: &Geometry, rays: &[Ray]) -> f32 {
    rays.par_iter()
        .filter_map(|r| {
            let h = geometry.intersect(r)?;
            let (prim, inst) = geometry.hit_primitive(&h);
            let Shape::Plane(p) = &prim.shape else {
                return None;
            };
            // In the plane's own space (inside an instance, its object space).
            let at = r.at(h.t);
            let at = inst.map_or(at, |i| i.world_from_object.inverse().point(at));
            Some((at - p.normal * p.offset).length())
        })
        .reduce(|| 0.0, f32::max)
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let loaded = match whitted_scene::load_file(&args.scene) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let (scene, cfg) = (loaded.scene, loaded.config);
    let log_cfg = RenderConfig {
        threads: args.threads.iter().copied().max(),
        ..cfg.clone()
    };
    let (log, log_stats) = trace_ray_log(&scene, &log_cfg);
    let rendered = render(&scene, &log_cfg, &|_, _| {}).stats;
    if log_stats != rendered {
        eprintln!("error: the ray log counts {log_stats:?}, the render {rendered:?}");
        std::process::exit(1);
    }
    let mut by_kind: Vec<Vec<Ray>> = vec![Vec::new(); KINDS.len()];
    for r in &log {
        let k = KINDS
            .iter()
            .position(|k| k.0 == r.kind)
            .expect("every kind is listed");
        if r.any_hit != KINDS[k].2 {
            eprintln!(
                "error: a {} ray traced for {} hit; this benchmark traces {} rays only for {}",
                KINDS[k].1,
                if r.any_hit { "any" } else { "the closest" },
                KINDS[k].1,
                if KINDS[k].2 {
                    "any hit"
                } else {
                    "the closest hit"
                },
            );
            std::process::exit(1);
        }
        by_kind[k].push(r.ray);
    }
    eprintln!(
        "{}: {} rays logged ({})",
        args.scene.display(),
        log.len(),
        KINDS
            .iter()
            .zip(&by_kind)
            .map(|(k, rays)| format!("{} {}", k.1, rays.len()))
            .collect::<Vec<_>>()
            .join(", ")
    );

    if let Some(dir) = &args.out {
        let closest: Vec<Ray> = KINDS
            .iter()
            .zip(&by_kind)
            .filter(|(k, _)| !k.2)
            .flat_map(|(_, rays)| rays.iter().copied())
            .collect();
        let farthest = farthest_plane_hit(&scene.geometry, &closest);
        let bounds = scene.stats().bounds;
        let diagonal = (bounds.max - bounds.min).length();
        let half = 2.0 * farthest.max(diagonal);
        let written = triangles(&scene.geometry, half).and_then(|mesh| {
            std::fs::create_dir_all(dir)
                .and_then(|_| write_mesh(&dir.join("mesh.bin"), &mesh))
                .and_then(|_| {
                    KINDS.iter().zip(&by_kind).try_for_each(|(k, rays)| {
                        write_rays(&dir.join(format!("{}.bin", k.1)), rays)
                    })
                })
                .map_err(|e| format!("cannot write to {}: {e}", dir.display()))
        });
        if let Err(e) = written {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }

    for &n_threads in &args.threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n_threads)
            .build()
            .expect("a rayon pool");
        let cfg = RenderConfig {
            threads: Some(n_threads),
            ..cfg.clone()
        };
        let mut line = format!("whitted_kinds threads={n_threads}");
        if args.only.is_none() {
            let (render_s, render_cpu, stats) =
                best_of(args.repeat, || render(&scene, &cfg, &|_, _| {}).stats);
            let total = stats.total() as f64;
            line += &format!(
                " render_s={render_s:.4} render_mrays={:.3} render_cpu_mrays={:.3}",
                total / render_s / 1e6,
                total / render_cpu / 1e6
            );
        }
        let (mut trace_s, mut trace_cpu) = (0.0, 0.0);
        pool.install(|| {
            for (k, rays) in KINDS.iter().zip(&by_kind) {
                if args.only.as_ref().is_some_and(|only| only != k.1) {
                    continue;
                }
                let trace = if k.2 { trace_any } else { trace_closest };
                let (s, cpu, hits) = best_of(args.repeat, || trace(&scene.geometry, rays));
                let n = rays.len() as f64;
                line += &format!(
                    " {name}_rays={} {name}_{what}={hits} {name}_mrays={:.3} {name}_cpu_mrays={:.3}",
                    rays.len(),
                    n / s / 1e6,
                    n / cpu / 1e6,
                    name = k.1,
                    what = if k.2 { "occluded" } else { "hits" },
                );
                trace_s += s;
                trace_cpu += cpu;
            }
        });
        if args.only.is_some() {
            println!("{line}");
            continue;
        }
        line += &format!(
            " all_rays={} all_mrays={:.3} all_cpu_mrays={:.3}",
            log.len(),
            log.len() as f64 / trace_s / 1e6,
            log.len() as f64 / trace_cpu / 1e6
        );
        println!("{line}");
    }
}
