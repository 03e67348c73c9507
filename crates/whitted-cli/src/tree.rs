//! `whitted tree`: the ray tree of one pixel, printed in the terminal, as JSON (schema in
//! `docs/ray-tree.md`) or drawn as an SVG or PNG over the rendered image and from the side
//! ([`draw`]).
//!
//! The trees are those of the samples the render traces for the pixel, with the render's
//! sampling flags (shared with `whitted render` through [`SamplingArgs`]): the fixed-count
//! sampler's samples, or under `--adaptive` the corner and subdivision points of the pixel's
//! own subdivision, each with its weight in the pixel.

mod draw;

use crate::args::{parse_point, parse_size, parse_u32, FresnelArg, SamplingArgs};
use crate::output::{encode_png, srgb8};
use crate::Failure;
use clap::Args;
use image::ExtendedColorType;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use whitted_core::{
    record_pixel, render, Fresnel, PixelSample, RayKind, RayNode, RayTree, RenderConfig, Rgb,
    Scene, ShadowMode, Vec3,
};

/// Version of the JSON schema written by `--json` (bump it on any incompatible change). Version
/// 2: samples carry their weight in the pixel and their adaptive level, and under adaptive
/// supersampling they are the subdivision's lattice points.
pub(crate) const SCHEMA_VERSION: u32 = 2;

/// `whitted tree`.
#[derive(Debug, Args)]
pub(crate) struct TreeArgs {
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
    pub(crate) scene: PathBuf,
    /// The pixel, column and row from the top-left corner.
    // Hyphen values reach `parse_point`, so that `-1,0` is said to be no pixel rather than
    // taken for an unknown flag.
    #[arg(long, value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
    pub(crate) pixel: (u32, u32),
    /// Image size, overriding the scene's (the pixel is counted in it).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
    /// Most reflection/refraction bounces.
    #[arg(long, value_name = "N", value_parser = parse_u32, allow_negative_numbers = true)]
    pub(crate) max_depth: Option<u32>,
    /// Do not trace branches whose weight is below W.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub(crate) min_weight: Option<f32>,
    /// Fresnel weighting imposed on every material.
    #[arg(long, value_enum)]
    pub(crate) fresnel: Option<FresnelArg>,
    /// Print the tree as JSON (schema `whitted-ray-tree`, see docs/ray-tree.md).
    #[arg(long)]
    pub(crate) json: bool,
    /// Also draw the tree into an SVG file: over the rendered image, and seen from the side.
    #[arg(long, value_name = "FILE")]
    pub(crate) svg: Option<PathBuf>,
    /// Also draw the same picture as --svg into a PNG file.
    #[arg(long, value_name = "FILE")]
    pub(crate) png: Option<PathBuf>,
    #[command(flatten)]
    pub(crate) sampling: SamplingArgs,
}

/// A scene loaded with the names the trees refer to.
pub(crate) struct Loaded {
    pub(crate) scene: Scene,
    pub(crate) cfg: RenderConfig,
    pub(crate) material_names: Vec<String>,
}

/// The trees of one pixel: each sample's film position, weight and tree.
pub(crate) struct PixelTrees {
    pub(crate) pixel: (u32, u32),
    pub(crate) samples: Vec<PixelSample>,
}

impl PixelTrees {
    /// Σ weight · radiance: the pixel under the box filter of radius ½.
    pub(crate) fn radiance(&self) -> Rgb {
        self.samples
            .iter()
            .fold(Rgb::BLACK, |a, s| a + s.tree.radiance * s.weight)
    }
}

pub(crate) fn load(
    path: &std::path::Path,
    size: Option<(u32, u32)>,
    max_depth: Option<u32>,
    min_weight: Option<f32>,
    fresnel: Option<FresnelArg>,
) -> Result<Loaded, Failure> {
    let loaded = whitted_scene::load_file(path).map_err(|e| Failure::Input(e.to_string()))?;
    let mut cfg = loaded.config.clone();
    if let Some((w, h)) = size {
        cfg.width = w;
        cfg.height = h;
    }
    if let Some(d) = max_depth {
        cfg.max_depth = d;
    }
    if let Some(w) = min_weight {
        cfg.min_weight = w;
    }
    if let Some(f) = fresnel {
        cfg.force_fresnel = Some(fresnel_of(f));
    }
    cfg.validate().map_err(Failure::Input)?;
    Ok(Loaded {
        scene: loaded.scene,
        cfg,
        material_names: loaded.material_names,
    })
}

pub(crate) fn fresnel_of(f: FresnelArg) -> Fresnel {
    match f {
        FresnelArg::None => Fresnel::None,
        FresnelArg::Schlick => Fresnel::Schlick,
        FresnelArg::Exact => Fresnel::Exact,
    }
}

/// Records the trees of pixel (`x`, `y`), or says why the pixel is not in the image.
pub(crate) fn trees_of(l: &Loaded, (x, y): (u32, u32)) -> Result<PixelTrees, Failure> {
    if x >= l.cfg.width || y >= l.cfg.height {
        return Err(Failure::Input(format!(
            "pixel {x},{y} is outside the {}x{} image (columns 0..{}, rows 0..{})",
            l.cfg.width,
            l.cfg.height,
            l.cfg.width - 1,
            l.cfg.height - 1
        )));
    }
    Ok(PixelTrees {
        pixel: (x, y),
        samples: record_pixel(&l.scene, &l.cfg, x, y),
    })
}

pub(crate) fn run(args: &TreeArgs) -> Result<(), Failure> {
    let mut l = load(
        &args.scene,
        args.size,
        args.max_depth,
        args.min_weight,
        args.fresnel,
    )?;
    args.sampling.apply(&mut l.cfg);
    l.cfg.validate().map_err(Failure::Input)?;
    let trees = trees_of(&l, args.pixel)?;
    if let Some(path) = &args.png {
        crate::render::check_output(path)?;
    }
    if args.svg.is_some() || args.png.is_some() {
        crate::memory::check(&l.cfg).map_err(Failure::Other)?;
        let image = render(&l.scene, &l.cfg, &|_, _| {}).image;
        let drawing = draw::drawing(&l, &trees, &image.color);
        if let Some(path) = &args.svg {
            crate::output::write_file_atomic(path, drawing.svg()?.as_bytes())
                .map_err(|e| Failure::Other(e.to_string()))?;
        }
        if let Some(path) = &args.png {
            drawing.canvas().write(path)?;
        }
    }
    let text = if args.json {
        json(
            &l.cfg,
            &l.material_names,
            &trees,
            &args.scene.display().to_string(),
        )
    } else {
        print(&l, &trees, std::io::stdout().is_terminal())
    };
    outln!("{text}")?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Names

pub(crate) fn kind_name(k: RayKind) -> &'static str {
    match k {
        RayKind::Camera => "camera",
        RayKind::Reflection => "reflected",
        RayKind::Refraction => "transmitted",
        RayKind::Shadow => "shadow",
    }
}

fn kind_letter(k: RayKind) -> char {
    match k {
        RayKind::Camera => 'E',
        RayKind::Reflection => 'R',
        RayKind::Refraction => 'T',
        RayKind::Shadow => 'L',
    }
}

fn fresnel_name(f: Fresnel) -> &'static str {
    match f {
        Fresnel::None => "none",
        Fresnel::Schlick => "schlick",
        Fresnel::Exact => "exact",
    }
}

/// The sampler as the print and the JSON name it: `center`, `jittered ×16`, `adaptive 0.1:2`.
fn sampling_name(cfg: &RenderConfig) -> String {
    match cfg.adaptive {
        Some(a) => format!("adaptive {}:{}", a.threshold, a.max_depth),
        None => format!("{} x{}", cfg.sampler.kind.name(), cfg.sampler.n_samples),
    }
}

fn material_name(l: &Loaded, id: u32) -> &str {
    name_of(&l.material_names, id)
}

fn name_of(names: &[String], id: u32) -> &str {
    names.get(id as usize).map_or("?", |s| s.as_str())
}

// ---------------------------------------------------------------------------------------------
// Terminal

fn rgb(c: Rgb) -> String {
    format!("({:.4}, {:.4}, {:.4})", c.r, c.g, c.b)
}

fn v3(v: Vec3) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

/// The trees as indented text; ANSI colours when `color`.
pub(crate) fn print(l: &Loaded, trees: &PixelTrees, color: bool) -> String {
    let paint = |code: &str, s: &str| {
        if color {
            format!("\x1b[{code}m{s}\x1b[0m")
        } else {
            s.to_string()
        }
    };
    let mut out = String::new();
    let (x, y) = trees.pixel;
    let n = trees.samples.len();
    let _ = writeln!(
        out,
        "{} pixel {x},{y} of {}x{}, {n} sample(s), {}, radiance {} (Σ weight · sample radiance)",
        paint("1", "ray tree:"),
        l.cfg.width,
        l.cfg.height,
        sampling_name(&l.cfg),
        rgb(trees.radiance())
    );
    let _ = writeln!(
        out,
        "  max depth {}, min weight {}, shadows {}",
        l.cfg.max_depth,
        l.cfg.min_weight,
        match l.cfg.shadows {
            ShadowMode::Opaque => "opaque",
            ShadowMode::Tinted => "tinted",
            ShadowMode::None => "none",
        }
    );
    for s in &trees.samples {
        let ((fx, fy), tree) = (s.position, &s.tree);
        let level = s.level.map_or(String::new(), |l| format!(", level {l}"));
        let _ = writeln!(
            out,
            "sample at ({fx:.3}, {fy:.3}), weight {:.4}{level}: radiance {} = sum of contributions {}; {} rays ({} shadow), depth {}, {} pruned",
            s.weight,
            rgb(tree.radiance),
            rgb(tree.contribution_sum()),
            tree.ray_count(),
            tree.shadow_count(),
            tree.max_depth(),
            tree.pruned_count()
        );
        print_node(&mut out, l, tree, 0, 1, &paint);
    }
    out.truncate(out.trim_end().len());
    out
}

fn print_node(
    out: &mut String,
    l: &Loaded,
    tree: &RayTree,
    id: usize,
    indent: usize,
    paint: &dyn Fn(&str, &str) -> String,
) {
    let n = &tree.nodes[id];
    let pad = "  ".repeat(indent);
    let colour = match n.kind {
        RayKind::Camera => "1;37",
        RayKind::Reflection => "1;36",
        RayKind::Refraction => "1;35",
        RayKind::Shadow => "1;33",
    };
    let head = paint(
        colour,
        &format!("{} {}", kind_letter(n.kind), kind_name(n.kind)),
    );
    let what = match &n.hit {
        Some(h) => format!(
            "t={:.4} hits {} (material {}, primitive {}) at {} {} face, ng {} ns {}",
            n.t.unwrap_or(f32::NAN),
            material_name(l, h.material),
            h.material,
            h.primitive,
            v3(h.point),
            if h.front_face { "front" } else { "back" },
            v3(h.ng),
            v3(h.ns)
        ),
        None => "misses: background".to_string(),
    };
    let _ = writeln!(
        out,
        "{pad}{head} #{id} depth {} from {} dir {} {what}",
        n.depth,
        v3(n.origin),
        v3(n.dir)
    );
    let _ = writeln!(
        out,
        "{pad}    weight {} throughput {} attenuation {} in ior {}",
        rgb(n.weight),
        rgb(n.throughput),
        rgb(n.attenuation),
        n.medium_ior
    );
    let _ = writeln!(
        out,
        "{pad}    local {} contribution {} radiance {}",
        rgb(n.local),
        paint("32", &rgb(n.contribution)),
        rgb(n.radiance)
    );
    for s in &n.shadows {
        let state = if !s.traced {
            "not traced (shadows off)".to_string()
        } else {
            match s.blocker {
                Some((t, prim, m)) if t < s.distance => format!(
                    "blocked by {} (primitive {prim}) at {t:.4}, visibility {}",
                    material_name(l, m),
                    rgb(s.visibility)
                ),
                _ => "reaches the light".to_string(),
            }
        };
        let _ = writeln!(
            out,
            "{pad}    {} light {} dir {}: {state}, adds {}",
            paint("33", "L shadow"),
            s.light,
            v3(s.dir),
            rgb(s.contribution)
        );
    }
    if let Some(i) = n.interface {
        let _ = writeln!(
            out,
            "{pad}    interface eta {} -> {}, fresnel {} F={}{}",
            i.eta_i,
            i.eta_t,
            fresnel_name(i.fresnel_mode),
            i.fresnel.map_or("-".to_string(), |f| format!("{f:.4}")),
            if i.tir {
                paint("31", " TOTAL INTERNAL REFLECTION")
            } else {
                String::new()
            }
        );
    }
    for (k, w) in &n.pruned {
        let _ = writeln!(
            out,
            "{pad}    {} {} branch of weight {} pruned (min weight)",
            kind_letter(*k),
            kind_name(*k),
            rgb(*w)
        );
    }
    if let Some(s) = n.stop {
        let _ = writeln!(out, "{pad}    stop: {}", paint("2", s.name()));
    }
    for &c in &n.children {
        print_node(out, l, tree, c, indent + 1, paint);
    }
}

// ---------------------------------------------------------------------------------------------
// JSON

pub(crate) fn jnum(out: &mut String, x: f32) {
    if x.is_finite() {
        let _ = write!(out, "{x}");
    } else {
        out.push_str("null");
    }
}

pub(crate) fn jrgb(out: &mut String, c: Rgb) {
    out.push('[');
    jnum(out, c.r);
    out.push(',');
    jnum(out, c.g);
    out.push(',');
    jnum(out, c.b);
    out.push(']');
}

pub(crate) fn jvec(out: &mut String, v: Vec3) {
    out.push('[');
    jnum(out, v.x);
    out.push(',');
    jnum(out, v.y);
    out.push(',');
    jnum(out, v.z);
    out.push(']');
}

pub(crate) fn jstr(out: &mut String, s: &str) {
    out.push('"');
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// The trees as JSON, schema `whitted-ray-tree` version [`SCHEMA_VERSION`].
pub(crate) fn json(
    cfg: &RenderConfig,
    names: &[String],
    trees: &PixelTrees,
    scene_name: &str,
) -> String {
    let mut o = String::new();
    o.push_str("{\"schema\":\"whitted-ray-tree\",\"version\":");
    let _ = write!(o, "{SCHEMA_VERSION}");
    o.push_str(",\"scene\":");
    jstr(&mut o, scene_name);
    let _ = write!(
        o,
        ",\"pixel\":[{},{}],\"image_size\":[{},{}]",
        trees.pixel.0, trees.pixel.1, cfg.width, cfg.height
    );
    let _ = write!(
        o,
        ",\"config\":{{\"max_depth\":{},\"min_weight\":",
        cfg.max_depth
    );
    jnum(&mut o, cfg.min_weight);
    o.push_str(",\"fresnel\":");
    jstr(
        &mut o,
        cfg.force_fresnel.map_or("per-material", fresnel_name),
    );
    o.push_str(",\"shadows\":");
    jstr(
        &mut o,
        match cfg.shadows {
            ShadowMode::Opaque => "opaque",
            ShadowMode::Tinted => "tinted",
            ShadowMode::None => "none",
        },
    );
    let _ = write!(o, ",\"seed\":{},\"sampler\":", cfg.seed);
    jstr(&mut o, cfg.sampler.kind.name());
    let _ = write!(o, ",\"spp\":{},\"adaptive\":", cfg.sampler.n_samples);
    match cfg.adaptive {
        Some(a) => {
            o.push_str("{\"threshold\":");
            jnum(&mut o, a.threshold);
            let _ = write!(o, ",\"max_depth\":{}}}", a.max_depth);
        }
        None => o.push_str("null"),
    }
    o.push_str(",\"filter\":{\"kind\":");
    jstr(&mut o, cfg.filter.kind().name());
    o.push_str(",\"radius\":");
    jnum(&mut o, cfg.filter.radius());
    o.push_str("}},\"radiance\":");
    jrgb(&mut o, trees.radiance());
    o.push_str(",\"samples\":[");
    for (i, s) in trees.samples.iter().enumerate() {
        let ((fx, fy), tree) = (s.position, &s.tree);
        if i > 0 {
            o.push(',');
        }
        o.push_str("{\"position\":[");
        jnum(&mut o, fx);
        o.push(',');
        jnum(&mut o, fy);
        o.push_str("],\"weight\":");
        jnum(&mut o, s.weight);
        o.push_str(",\"level\":");
        match s.level {
            Some(l) => {
                let _ = write!(o, "{l}");
            }
            None => o.push_str("null"),
        }
        o.push_str(",\"radiance\":");
        jrgb(&mut o, tree.radiance);
        o.push_str(",\"contribution_sum\":");
        jrgb(&mut o, tree.contribution_sum());
        let _ = write!(
            o,
            ",\"rays\":{},\"shadow_rays\":{},\"max_depth_reached\":{},\"pruned\":{},\"nodes\":[",
            tree.ray_count(),
            tree.shadow_count(),
            tree.max_depth(),
            tree.pruned_count()
        );
        for (id, n) in tree.nodes.iter().enumerate() {
            if id > 0 {
                o.push(',');
            }
            json_node(&mut o, names, id, n);
        }
        o.push_str("]}");
    }
    o.push_str("]}");
    o
}

fn json_node(o: &mut String, names: &[String], id: usize, n: &RayNode) {
    let _ = write!(o, "{{\"id\":{id},\"parent\":");
    match n.parent {
        Some(p) => {
            let _ = write!(o, "{p}");
        }
        None => o.push_str("null"),
    }
    o.push_str(",\"children\":[");
    for (i, c) in n.children.iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        let _ = write!(o, "{c}");
    }
    o.push_str("],\"kind\":");
    jstr(o, kind_name(n.kind));
    let _ = write!(o, ",\"depth\":{},\"origin\":", n.depth);
    jvec(o, n.origin);
    o.push_str(",\"dir\":");
    jvec(o, n.dir);
    o.push_str(",\"t\":");
    jnum(o, n.t.unwrap_or(f32::INFINITY));
    o.push_str(",\"hit\":");
    match &n.hit {
        None => o.push_str("null"),
        Some(h) => {
            o.push_str("{\"point\":");
            jvec(o, h.point);
            o.push_str(",\"ng\":");
            jvec(o, h.ng);
            o.push_str(",\"ns\":");
            jvec(o, h.ns);
            o.push_str(",\"n\":");
            jvec(o, h.n);
            let _ = write!(
                o,
                ",\"front_face\":{},\"primitive\":{},\"instance\":",
                h.front_face, h.primitive
            );
            match h.instance {
                Some(i) => {
                    let _ = write!(o, "{i}");
                }
                None => o.push_str("null"),
            }
            let _ = write!(o, ",\"material\":{},\"material_name\":", h.material);
            jstr(o, name_of(names, h.material));
            o.push_str(",\"uv\":[");
            jnum(o, h.uv[0]);
            o.push(',');
            jnum(o, h.uv[1]);
            o.push_str("]}");
        }
    }
    for (key, c) in [
        ("weight", n.weight),
        ("throughput", n.throughput),
        ("attenuation", n.attenuation),
        ("local", n.local),
        ("radiance", n.radiance),
        ("contribution", n.contribution),
    ] {
        let _ = write!(o, ",\"{key}\":");
        jrgb(o, c);
    }
    o.push_str(",\"medium_ior\":");
    jnum(o, n.medium_ior);
    o.push_str(",\"interface\":");
    match n.interface {
        None => o.push_str("null"),
        Some(i) => {
            o.push_str("{\"eta_i\":");
            jnum(o, i.eta_i);
            o.push_str(",\"eta_t\":");
            jnum(o, i.eta_t);
            o.push_str(",\"fresnel_mode\":");
            jstr(o, fresnel_name(i.fresnel_mode));
            o.push_str(",\"fresnel\":");
            jnum(o, i.fresnel.unwrap_or(f32::NAN));
            let _ = write!(o, ",\"tir\":{}}}", i.tir);
        }
    }
    for (key, w) in [("w_reflect", n.w_reflect), ("w_transmit", n.w_transmit)] {
        let _ = write!(o, ",\"{key}\":");
        match w {
            Some(w) => jrgb(o, w),
            None => o.push_str("null"),
        }
    }
    o.push_str(",\"pruned\":[");
    for (i, (k, w)) in n.pruned.iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        o.push_str("{\"kind\":");
        jstr(o, kind_name(*k));
        o.push_str(",\"weight\":");
        jrgb(o, *w);
        o.push('}');
    }
    o.push_str("],\"stop\":");
    match n.stop {
        Some(s) => jstr(o, s.name()),
        None => o.push_str("null"),
    }
    o.push_str(",\"shadows\":[");
    for (i, s) in n.shadows.iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        let _ = write!(o, "{{\"light\":{},\"origin\":", s.light);
        jvec(o, s.origin);
        o.push_str(",\"dir\":");
        jvec(o, s.dir);
        o.push_str(",\"distance\":");
        jnum(o, s.distance);
        let blocked = s.traced && s.blocker.is_some_and(|(t, _, _)| t < s.distance);
        let _ = write!(
            o,
            ",\"traced\":{},\"blocked\":{blocked},\"visibility\":",
            s.traced
        );
        jrgb(o, s.visibility);
        o.push_str(",\"blocker\":");
        match s.blocker {
            Some((t, prim, m)) if blocked => {
                o.push_str("{\"distance\":");
                jnum(o, t);
                let _ = write!(
                    o,
                    ",\"primitive\":{prim},\"material\":{m},\"material_name\":"
                );
                jstr(o, name_of(names, m));
                o.push('}');
            }
            _ => o.push_str("null"),
        }
        o.push_str(",\"contribution\":");
        jrgb(o, s.contribution);
        o.push('}');
    }
    o.push_str("]}");
}

/// A PNG (8-bit sRGB) of a linear image, for embedding.
pub(crate) fn png_of(color: &[Rgb], width: u32, height: u32) -> Result<Vec<u8>, Failure> {
    let bytes: Vec<u8> = color
        .iter()
        .flat_map(|c| [srgb8(c.r), srgb8(c.g), srgb8(c.b)])
        .collect();
    encode_png(&bytes, width, height, ExtendedColorType::Rgb8, true).map_err(Failure::Other)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_strings_are_escaped() {
        let mut s = String::new();
        jstr(&mut s, "a\"b\\c\nd\u{1}");
        assert_eq!(s, "\"a\\\"b\\\\c\\nd\\u0001\"");
    }
}
