//! What the benchmark examples share (`bvh_bench` here, `rays_by_kind` in whitted-scene, which
//! includes this file by path): the ray and mesh files the Embree harness
//! (`benches/embree/bvh_embree.c`) reads, and best-of-N timing in wall and CPU seconds.
//!
//! File formats (little-endian): a mesh file is `u32 n_vertices, u32 n_triangles`, then
//! `n_vertices × [f32; 3]`, then `n_triangles × [u32; 3]`; a ray file is `u32 n_rays`, then
//! `n_rays × [f32; 7]` (origin, direction, t_max).

use std::io::Write;
use std::time::Instant;
use whitted_core::{Mesh, Ray};

/// The thread counts of a `--threads` value, a comma-separated list of positive integers.
pub(crate) fn parse_threads(list: &str) -> Result<Vec<usize>, String> {
    list.split(',')
        .map(|t| match t.parse() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(format!("bad thread count `{t}`")),
        })
        .collect()
}

/// Writes `rays` as a ray file.
pub(crate) fn write_rays(path: &std::path::Path, rays: &[Ray]) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(&(rays.len() as u32).to_le_bytes())?;
    for r in rays {
        for v in [
            r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, r.t_max,
        ] {
            f.write_all(&v.to_le_bytes())?;
        }
    }
    f.flush()
}

/// Writes the positions and index triples of `mesh` as a mesh file.
pub(crate) fn write_mesh(path: &std::path::Path, mesh: &Mesh) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(&(mesh.positions.len() as u32).to_le_bytes())?;
    f.write_all(&(mesh.indices.len() as u32).to_le_bytes())?;
    for p in &mesh.positions {
        for v in p.to_array() {
            f.write_all(&v.to_le_bytes())?;
        }
    }
    for t in &mesh.indices {
        for v in t {
            f.write_all(&v.to_le_bytes())?;
        }
    }
    f.flush()
}

/// CPU seconds used so far by the whole process (all threads), from `/proc/self/stat` (Linux;
/// 10 ms resolution), or NaN where that is not available. Steadier than wall time when other work
/// shares the machine.
pub(crate) fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    // Fields 14 and 15 are at 11 and 12 after the state field (field 3).
    (ticks(11) + ticks(12)) / 100.0
}

/// Best wall-clock seconds and best CPU seconds of `repeat` runs of `f`, and its last result.
pub(crate) fn best_of<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, f64, T) {
    let (mut best, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
    let mut out = None;
    for _ in 0..repeat.max(1) {
        let (t, c) = (Instant::now(), cpu_seconds());
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        best_cpu = best_cpu.min(cpu_seconds() - c);
        out = Some(r);
    }
    (best, best_cpu, out.unwrap())
}
