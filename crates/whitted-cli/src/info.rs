//! `whitted info`: what a scene contains.

use crate::args::InfoArgs;
use crate::Failure;
use whitted_scene::memory::size_text;

pub(crate) fn run(args: &InfoArgs) -> Result<(), Failure> {
    let loaded =
        whitted_scene::load_file(&args.scene).map_err(|e| Failure::Input(e.to_string()))?;
    let scene = &loaded.scene;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let s = scene.stats();
    let cfg = &loaded.config;
    outln!("scene      {}", args.scene.display())?;
    outln!(
        "image      {}x{}, max depth {}, min weight {}",
        cfg.width,
        cfg.height,
        cfg.max_depth,
        cfg.min_weight
    )?;
    // What `whitted render` checks before it starts (crate::memory), for planning big renders.
    let available = whitted_scene::memory::available()
        .map_or(String::new(), |a| format!("; {} available", size_text(a)));
    outln!(
        "memory     about {} at the render's peak ({} bytes per pixel){available}",
        size_text(cfg.peak_memory()),
        cfg.peak_memory() / (u64::from(cfg.width) * u64::from(cfg.height)),
    )?;
    outln!(
        "objects    {} analytic, {} triangles, {} instances",
        s.analytic_shapes,
        s.triangles,
        s.instances
    )?;
    if s.instances > 0 {
        outln!(
            "instanced  {} triangles, {} analytic shapes",
            s.instanced_triangles,
            s.instanced_shapes
        )?;
    }
    outln!(
        "meshes     {} ({} unique triangles)",
        s.meshes,
        s.unique_triangles
    )?;
    let bvh = scene.geometry.bvh_stats();
    if bvh.nodes + bvh.leaves == 0 {
        outln!("bvh        none (few enough primitives for a linear search)")?;
    } else {
        outln!(
            "bvh        {} nodes, {} leaves (at most {} primitives), depth {}, SAH cost {:.2}, {:.1} KiB",
            bvh.nodes,
            bvh.leaves,
            bvh.max_leaf_prims,
            bvh.depth,
            bvh.sah_cost,
            bvh.bytes as f64 / 1024.0
        )?;
    }
    outln!("lights     {}", s.lights)?;
    outln!(
        "materials  {} ({})",
        s.materials,
        loaded.material_names.join(", ")
    )?;
    if s.bounds.is_empty() {
        outln!("bounds     none (only unbounded shapes)")?;
    } else {
        let (a, b) = (s.bounds.min, s.bounds.max);
        outln!(
            "bounds     [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}] (planes excluded)",
            a.x,
            a.y,
            a.z,
            b.x,
            b.y,
            b.z
        )?;
    }
    Ok(())
}
