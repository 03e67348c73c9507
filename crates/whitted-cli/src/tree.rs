//! `whitted tree`: the ray tree of one pixel, printed in the terminal, as JSON (schema in
//! `docs/ray-tree.md`) or drawn as an SVG over the rendered image and from the side.

use crate::args::{parse_point, parse_size, FresnelArg};
use crate::output::{encode_png, srgb8};
use crate::Failure;
use clap::Args;
use image::ExtendedColorType;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use whitted_core::{
    record_pixel, render, Camera, Fresnel, RayKind, RayNode, RayTree, RenderConfig, Rgb, Scene,
    ShadowMode, Vec3,
};

/// Version of the JSON schema written by `--json` (bump it on any incompatible change).
pub(crate) const SCHEMA_VERSION: u32 = 1;

/// `whitted tree`.
#[derive(Debug, Args)]
pub(crate) struct TreeArgs {
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
    pub(crate) scene: PathBuf,
    /// The pixel, column and row from the top-left corner.
    #[arg(long, value_name = "X,Y", value_parser = parse_point)]
    pub(crate) pixel: (u32, u32),
    /// Image size, overriding the scene's (the pixel is counted in it).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
    /// Most reflection/refraction bounces.
    #[arg(long, value_name = "N")]
    pub(crate) max_depth: Option<u32>,
    /// Do not trace branches whose weight is below W.
    #[arg(long, value_name = "W")]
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
}

/// A scene loaded with the names the trees refer to.
pub(crate) struct Loaded {
    pub(crate) scene: Scene,
    pub(crate) cfg: RenderConfig,
    pub(crate) material_names: Vec<String>,
}

/// The trees of one pixel: each sample's film position and tree.
pub(crate) struct PixelTrees {
    pub(crate) pixel: (u32, u32),
    pub(crate) samples: Vec<((f32, f32), RayTree)>,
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
    let l = load(
        &args.scene,
        args.size,
        args.max_depth,
        args.min_weight,
        args.fresnel,
    )?;
    let trees = trees_of(&l, args.pixel)?;
    if let Some(svg_path) = &args.svg {
        let image = render(&l.scene, &l.cfg, &|_, _| {}).image;
        let svg = svg(&l, &trees, &image.color)?;
        std::fs::write(svg_path, svg)
            .map_err(|e| Failure::Other(format!("cannot write {}: {e}", svg_path.display())))?;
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
    println!("{text}");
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
    let mean = trees
        .samples
        .iter()
        .fold(Rgb::BLACK, |a, (_, t)| a + t.radiance)
        * (1.0 / n.max(1) as f32);
    let _ = writeln!(
        out,
        "{} pixel {x},{y} of {}x{}, {n} sample(s), mean radiance {}",
        paint("1", "ray tree:"),
        l.cfg.width,
        l.cfg.height,
        rgb(mean)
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
    for ((fx, fy), tree) in &trees.samples {
        let _ = writeln!(
            out,
            "sample at ({fx:.3}, {fy:.3}): radiance {} = sum of contributions {}; {} rays ({} shadow), depth {}, {} pruned",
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

fn jnum(out: &mut String, x: f32) {
    if x.is_finite() {
        let _ = write!(out, "{x}");
    } else {
        out.push_str("null");
    }
}

fn jrgb(out: &mut String, c: Rgb) {
    out.push('[');
    jnum(out, c.r);
    out.push(',');
    jnum(out, c.g);
    out.push(',');
    jnum(out, c.b);
    out.push(']');
}

fn jvec(out: &mut String, v: Vec3) {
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
    o.push_str("},\"samples\":[");
    for (i, ((fx, fy), tree)) in trees.samples.iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        o.push_str("{\"position\":[");
        jnum(&mut o, *fx);
        o.push(',');
        jnum(&mut o, *fy);
        o.push_str("],\"radiance\":");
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

// ---------------------------------------------------------------------------------------------
// SVG

/// Where a world point lands on the film of `camera` for a `width`×`height` image (pixels), if
/// it is in front of the camera.
pub(crate) fn project(camera: &Camera, p: Vec3, width: u32, height: u32) -> Option<(f32, f32)> {
    let aspect = width as f32 / height as f32;
    let f = camera.frame();
    let d = p - f.origin;
    let z = d.dot(f.forward);
    let (sx, sy) = match *camera {
        Camera::Perspective { tan_half_fov, .. } => {
            if z <= 1e-4 {
                return None;
            }
            (
                d.dot(f.right) / (z * tan_half_fov),
                d.dot(f.up) / (z * tan_half_fov),
            )
        }
        Camera::Orthographic { size, .. } => {
            (d.dot(f.right) / (0.5 * size), d.dot(f.up) / (0.5 * size))
        }
    };
    Some((
        (sx / aspect + 1.0) * 0.5 * width as f32,
        (1.0 - sy) * 0.5 * height as f32,
    ))
}

/// A segment `a`→`b` cut to the part in front of the camera's near plane, in film pixels.
fn project_segment(
    camera: &Camera,
    a: Vec3,
    b: Vec3,
    w: u32,
    h: u32,
) -> Option<((f32, f32), (f32, f32))> {
    let f = camera.frame();
    let near = match camera {
        Camera::Perspective { .. } => 1e-3,
        Camera::Orthographic { .. } => f32::NEG_INFINITY,
    };
    let (za, zb) = ((a - f.origin).dot(f.forward), (b - f.origin).dot(f.forward));
    let (mut a, mut b) = (a, b);
    if za < near && zb < near {
        return None;
    }
    if za < near {
        a = a + (b - a) * ((near - za) / (zb - za));
    } else if zb < near {
        b = a + (b - a) * ((near - za) / (zb - za));
    }
    Some((project(camera, a, w, h)?, project(camera, b, w, h)?))
}

fn stroke(k: RayKind) -> &'static str {
    match k {
        RayKind::Camera => "#ffffff",
        RayKind::Reflection => "#00e5ff",
        RayKind::Refraction => "#ff4fd8",
        RayKind::Shadow => "#ffd400",
    }
}

/// The segments of a tree, as (kind, from, to, blocked) in world space; misses run out to
/// `far`, shadow rays to the light or their blocker.
pub(crate) fn segments(tree: &RayTree, far: f32) -> Vec<(RayKind, Vec3, Vec3, bool)> {
    let mut out = Vec::new();
    for n in &tree.nodes {
        out.push((n.kind, n.origin, n.end(far), false));
        for s in &n.shadows {
            if !s.traced {
                continue;
            }
            let (len, blocked) = match s.blocker {
                Some((t, _, _)) if t < s.distance => (t, true),
                _ => (s.distance.min(far), false),
            };
            out.push((RayKind::Shadow, s.origin, s.origin + s.dir * len, blocked));
        }
    }
    out
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        s.push(A[(n >> 18) as usize & 63] as char);
        s.push(A[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

/// A PNG (8-bit sRGB) of a linear image, for embedding.
pub(crate) fn png_of(color: &[Rgb], width: u32, height: u32) -> Result<Vec<u8>, Failure> {
    let bytes: Vec<u8> = color
        .iter()
        .flat_map(|c| [srgb8(c.r), srgb8(c.g), srgb8(c.b)])
        .collect();
    encode_png(&bytes, width, height, ExtendedColorType::Rgb8, true).map_err(Failure::Other)
}

/// The SVG: left, the rendered image with the rays projected by the scene's camera; right, the
/// same rays seen from the side (the camera's forward axis across, its up axis up).
pub(crate) fn svg(l: &Loaded, trees: &PixelTrees, color: &[Rgb]) -> Result<String, Failure> {
    let (w, h) = (l.cfg.width, l.cfg.height);
    let png = png_of(color, w, h)?;
    let camera = &l.scene.camera;
    let bounds = l.scene.geometry.finite_bounds();
    let extent = if bounds.is_empty() || !bounds.is_finite() {
        10.0
    } else {
        (bounds.max - bounds.min).length().max(1e-3)
    };
    let far = 2.0 * extent;
    let mut s = String::new();
    let side_w = h;
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" font-family=\"monospace\" font-size=\"11\">",
        w + side_w + 10,
        h + 20,
        w + side_w + 10,
        h + 20
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"#202020\"/>");
    let _ = writeln!(
        s,
        "<text x=\"4\" y=\"14\" fill=\"#ddd\">pixel {},{}: rays over the image</text><text x=\"{}\" y=\"14\" fill=\"#ddd\">side view (forward →, up ↑)</text>",
        trees.pixel.0,
        trees.pixel.1,
        w + 14
    );
    let _ = writeln!(
        s,
        "<g transform=\"translate(0,20)\"><image width=\"{w}\" height=\"{h}\" href=\"data:image/png;base64,{}\"/>",
        base64(&png)
    );
    let all: Vec<_> = trees
        .samples
        .iter()
        .flat_map(|(_, t)| segments(t, far))
        .collect();
    for (kind, a, b, blocked) in &all {
        if let Some(((x0, y0), (x1, y1))) = project_segment(camera, *a, *b, w, h) {
            let _ = writeln!(
                s,
                "<line class=\"{}\" x1=\"{x0:.2}\" y1=\"{y0:.2}\" x2=\"{x1:.2}\" y2=\"{y1:.2}\" stroke=\"{}\" stroke-width=\"1.5\"{}/>",
                kind_name(*kind),
                stroke(*kind),
                if *blocked { " stroke-dasharray=\"4 3\"" } else { "" }
            );
        }
    }
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"1\" height=\"1\" fill=\"none\" stroke=\"red\"/></g>",
        trees.pixel.0, trees.pixel.1
    );
    // Side view: coordinates (forward, up) relative to the camera, fitted to the panel.
    let f = camera.frame();
    let to2 = |p: Vec3| ((p - f.origin).dot(f.forward), (p - f.origin).dot(f.up));
    let mut pts: Vec<(f32, f32)> = vec![(0.0, 0.0)];
    for (_, a, b, _) in &all {
        pts.push(to2(*a));
        pts.push(to2(*b));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for (x, y) in &pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let span = (x1 - x0).max(y1 - y0).max(1e-3);
    let scale = (side_w as f32 - 20.0) / span;
    let map = |(x, y): (f32, f32)| (10.0 + (x - x0) * scale, h as f32 - 10.0 - (y - y0) * scale);
    let _ = writeln!(
        s,
        "<g transform=\"translate({},20)\"><rect width=\"{side_w}\" height=\"{h}\" fill=\"#101018\"/>",
        w + 10
    );
    for (kind, a, b, blocked) in &all {
        let ((ax, ay), (bx, by)) = (map(to2(*a)), map(to2(*b)));
        let _ = writeln!(
            s,
            "<line class=\"side {}\" x1=\"{ax:.2}\" y1=\"{ay:.2}\" x2=\"{bx:.2}\" y2=\"{by:.2}\" stroke=\"{}\" stroke-width=\"1.5\"{}/>",
            kind_name(*kind),
            stroke(*kind),
            if *blocked { " stroke-dasharray=\"4 3\"" } else { "" }
        );
    }
    let (cx, cy) = map((0.0, 0.0));
    let _ = writeln!(
        s,
        "<circle cx=\"{cx:.2}\" cy=\"{cy:.2}\" r=\"3\" fill=\"#fff\"/><text x=\"{:.2}\" y=\"{:.2}\" fill=\"#fff\">camera</text></g>",
        cx + 5.0,
        cy - 5.0
    );
    s.push_str("</svg>\n");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_the_rfc_examples() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn json_strings_are_escaped() {
        let mut s = String::new();
        jstr(&mut s, "a\"b\\c\nd\u{1}");
        assert_eq!(s, "\"a\\\"b\\\\c\\nd\\u0001\"");
    }
}
