//! `whitted view`: a local web page for exploring ray trees, served on 127.0.0.1 only.
//!
//! The page (`assets/index.html`, `app.js`, `style.css`, embedded with `include_str!`) shows the
//! render; clicking a pixel fetches its tree and draws it over the image, in an orbitable 3-D
//! view and as an expandable table. Routes:
//!
//! - `GET /`, `/app.js`, `/style.css`: the page;
//! - `GET /api/info`: image size, settings and camera, as JSON;
//! - `GET /api/image.png?OPTIONS`: the render;
//! - `GET /api/tree?x=X&y=Y&OPTIONS`: the tree of a pixel (the `whitted tree --json` schema);
//! - `GET /api/heat.png?kind=depth|rays|pruned&OPTIONS`: a heat map of the trees' depth reached,
//!   rays spawned or branches pruned per pixel;
//! - `GET /scene/PATH`: a file of the scene's folder, nothing outside it (`..`, absolute paths
//!   and symbolic links that leave it get 403).
//!
//! - `GET /api/surfaces`: the scene's surfaces as triangles ([`whitted_core::tessellate()`]), for
//!   the 3-D view, which rasterises them on a plain 2-D canvas (no WebGL).
//!
//! OPTIONS are `max_depth=N`, `fresnel=none|schlick|exact|scene`, `sampler=center|grid|random|
//! jittered|halton|sobol|adaptive`, `spp=N` (at most 64; without `sampler`, N > 1 means
//! jittered, as on the command line), `threshold=T` and `adaptive_depth=D` (at most 4) for the
//! adaptive sampler, and `filter=KIND[:RADIUS]`. Malformed requests and refused settings get 400,
//! unknown paths 404, methods other than GET 405.

use crate::args::{parse_filter, parse_size, parse_u16};
use crate::output::{heat_color, srgb8};
use crate::tree::{jnum, json, jstr, jvec, png_of, Loaded, PixelTrees};
use crate::Failure;
use clap::Args;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use tiny_http::{Header, Method, Response, Server};
use whitted_core::{
    record_pixel, render, summarize, tessellate, Adaptive, Camera, Fresnel, RenderConfig, Rgb,
    SamplerKind, Scene, TreeSummary,
};

const INDEX_HTML: &str = include_str!("../assets/index.html");
const APP_JS: &str = include_str!("../assets/app.js");
const STYLE_CSS: &str = include_str!("../assets/style.css");

/// `whitted view`.
#[derive(Debug, Args)]
pub(crate) struct ViewArgs {
    /// The scene file: .toml, or an MIT 6.837 course scene (.txt).
    pub(crate) scene: PathBuf,
    /// Port on 127.0.0.1 (0: any free port; the address is printed).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 8037,
        value_parser = parse_u16,
        allow_negative_numbers = true,
    )]
    pub(crate) port: u16,
    /// Image size (default: the scene's, scaled to 320 pixels wide).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
}

/// Most samples per pixel the viewer renders with.
const MAX_SPP: u32 = 64;
/// Deepest adaptive subdivision the viewer renders with (up to 289 rays per pixel).
const MAX_ADAPTIVE_DEPTH: u32 = 4;

struct State {
    loaded: Loaded,
    scene_name: String,
    folder: PathBuf,
    /// Renders and heat-map summaries by the settings they were made with.
    images: Vec<(RenderConfig, Vec<u8>)>,
    summaries: Vec<(RenderConfig, Vec<TreeSummary>)>,
    /// The `/api/surfaces` document, made on first request.
    surfaces: Option<String>,
}

type Reply = Response<std::io::Cursor<Vec<u8>>>;

pub(crate) fn run(args: &ViewArgs) -> Result<(), Failure> {
    let mut loaded = crate::tree::load(&args.scene, None, None, None, None)?;
    let (w, h) = args.size.unwrap_or_else(|| {
        let c = &loaded.cfg;
        let h = (320.0 * c.height as f64 / c.width as f64).round().max(1.0) as u32;
        (320, h)
    });
    loaded.cfg.width = w;
    loaded.cfg.height = h;
    loaded.cfg.validate().map_err(Failure::Input)?;
    crate::memory::check(&loaded.cfg).map_err(Failure::Other)?;
    let folder = args
        .scene
        .parent()
        .map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        })
        .unwrap_or(Path::new("."))
        .canonicalize()
        .map_err(|e| Failure::Input(format!("cannot resolve the scene's folder: {e}")))?;
    let server = Server::http(("127.0.0.1", args.port))
        .map_err(|e| Failure::Other(format!("cannot listen on 127.0.0.1:{}: {e}", args.port)))?;
    let addr = server
        .server_addr()
        .to_ip()
        .ok_or_else(|| Failure::Other("the server has no IP address".into()))?;
    outln!("whitted view: http://{addr}/")?;
    let _ = std::io::stdout().flush();
    let mut state = State {
        loaded,
        scene_name: args.scene.display().to_string(),
        folder,
        images: Vec::new(),
        summaries: Vec::new(),
        surfaces: None,
    };
    for request in server.incoming_requests() {
        let reply = if *request.method() != Method::Get {
            text(405, "only GET is served")
        } else {
            state.answer(request.url())
        };
        let _ = request.respond(reply);
    }
    Ok(())
}

fn text(status: u16, body: &str) -> Reply {
    with_type(
        Response::from_data(body.as_bytes().to_vec()).with_status_code(status),
        "text/plain; charset=utf-8",
    )
}

fn with_type(r: Reply, content_type: &str) -> Reply {
    let h = Header::from_bytes("Content-Type", content_type).expect("a valid header");
    r.with_header(h)
        .with_header(Header::from_bytes("Cache-Control", "no-store").expect("a valid header"))
}

fn ok(body: Vec<u8>, content_type: &str) -> Reply {
    with_type(Response::from_data(body), content_type)
}

/// `%XX` decoding; `None` for a malformed escape or a result that is not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

fn parse_query(q: &str) -> Result<HashMap<String, String>, String> {
    let mut m = HashMap::new();
    for pair in q.split('&').filter(|p| !p.is_empty()) {
        let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
        let k = percent_decode(k).ok_or("malformed query")?;
        let v = percent_decode(v).ok_or("malformed query")?;
        m.insert(k, v);
    }
    Ok(m)
}

fn number<T: std::str::FromStr>(
    q: &HashMap<String, String>,
    key: &str,
) -> Result<Option<T>, String> {
    match q.get(key) {
        None => Ok(None),
        Some(v) => v
            .parse()
            .map(Some)
            .map_err(|_| format!("`{key}` must be a whole number, found `{v}`")),
    }
}

impl State {
    /// The scene's settings with the request's options, validated (a sentence for a 400 if not).
    fn config(&self, q: &HashMap<String, String>) -> Result<RenderConfig, String> {
        let mut cfg = self.loaded.cfg.clone();
        cfg.max_depth = number(q, "max_depth")?.unwrap_or(cfg.max_depth);
        if cfg.max_depth > 64 {
            return Err(format!(
                "max_depth {} is too deep for the viewer (at most 64)",
                cfg.max_depth
            ));
        }
        cfg.force_fresnel = match q.get("fresnel").map(String::as_str) {
            None | Some("scene") => cfg.force_fresnel,
            Some("none") => Some(Fresnel::None),
            Some("schlick") => Some(Fresnel::Schlick),
            Some("exact") => Some(Fresnel::Exact),
            Some(f) => {
                return Err(format!(
                    "unknown fresnel `{f}`; expected none, schlick, exact or scene"
                ))
            }
        };
        let spp: Option<u32> = number(q, "spp")?;
        if let Some(n) = spp {
            if !(1..=MAX_SPP).contains(&n) {
                return Err(format!("spp must be between 1 and {MAX_SPP}, found {n}"));
            }
        }
        match q.get("sampler").map(String::as_str) {
            Some("adaptive") => {
                let base = cfg.adaptive.unwrap_or_default();
                let threshold = match q.get("threshold") {
                    None => base.threshold,
                    Some(t) => t
                        .parse()
                        .map_err(|_| format!("`threshold` must be a number, found `{t}`"))?,
                };
                let max_depth = number(q, "adaptive_depth")?.unwrap_or(base.max_depth);
                if max_depth > MAX_ADAPTIVE_DEPTH {
                    return Err(format!(
                        "adaptive_depth must be at most {MAX_ADAPTIVE_DEPTH} in the viewer, found {max_depth}"
                    ));
                }
                cfg.adaptive = Some(Adaptive {
                    threshold,
                    max_depth,
                });
            }
            other => {
                let kind = match other {
                    None => None,
                    Some(name) => Some(SamplerKind::from_name(name).ok_or_else(|| {
                        format!("unknown sampler `{name}`; expected center, grid, random, jittered, halton, sobol or adaptive")
                    })?),
                };
                // The viewer always names the sampler; without one, the scene's stays (adaptive
                // included) unless spp asks for another count.
                if kind.is_some() || spp.is_some() {
                    cfg.adaptive = None;
                }
                crate::render::apply_sampler(&mut cfg, spp, kind);
            }
        }
        if let Some(f) = q.get("filter") {
            cfg.filter = parse_filter(f)?;
        }
        cfg.validate()?;
        Ok(cfg)
    }

    fn answer(&mut self, url: &str) -> Reply {
        let (path, query) = url.split_once('?').unwrap_or((url, ""));
        let q = match parse_query(query) {
            Ok(q) => q,
            Err(e) => return text(400, &e),
        };
        let result = match path {
            "/" | "/index.html" => Ok(ok(INDEX_HTML.into(), "text/html; charset=utf-8")),
            "/app.js" => Ok(ok(APP_JS.into(), "text/javascript; charset=utf-8")),
            "/style.css" => Ok(ok(STYLE_CSS.into(), "text/css; charset=utf-8")),
            "/api/info" => self.info(&q),
            "/api/image.png" => self.image(&q),
            "/api/tree" => self.tree(&q),
            "/api/heat.png" => self.heat(&q),
            "/api/surfaces" => Ok(self.surfaces()),
            p if p.starts_with("/scene/") => Ok(self.scene_file(&p["/scene/".len()..])),
            _ => Ok(text(404, "no such page")),
        };
        result.unwrap_or_else(|e| text(400, &e))
    }

    fn info(&self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let cfg = self.config(q)?;
        let cam = &self.loaded.scene.camera;
        let f = cam.frame();
        let (kind, scale) = match *cam {
            Camera::Perspective { tan_half_fov, .. } => ("perspective", tan_half_fov),
            Camera::Orthographic { size, .. } => ("orthographic", 0.5 * size),
        };
        let b = self.loaded.scene.geometry.finite_bounds();
        let (lo, hi) = if b.is_empty() || !b.is_finite() {
            (
                whitted_core::Vec3::splat(-1.0),
                whitted_core::Vec3::splat(1.0),
            )
        } else {
            (b.min, b.max)
        };
        let adaptive = cfg.adaptive.unwrap_or_default();
        let mut o = String::from("{\"scene\":");
        jstr(&mut o, &self.scene_name);
        let _ = write!(
            o,
            ",\"width\":{},\"height\":{},\"max_depth\":{},\"sampler\":",
            cfg.width, cfg.height, cfg.max_depth
        );
        jstr(
            &mut o,
            match cfg.adaptive {
                Some(_) => "adaptive",
                None => cfg.sampler.kind.name(),
            },
        );
        let _ = write!(o, ",\"spp\":{},\"threshold\":", cfg.sampler.n_samples);
        jnum(&mut o, adaptive.threshold);
        let _ = write!(o, ",\"adaptive_depth\":{},\"filter\":", adaptive.max_depth);
        jstr(&mut o, cfg.filter.kind().name());
        let _ = write!(o, ",\"camera\":{{\"kind\":\"{kind}\",\"origin\":");
        jvec(&mut o, f.origin);
        for (key, v) in [("forward", f.forward), ("right", f.right), ("up", f.up)] {
            let _ = write!(o, ",\"{key}\":");
            jvec(&mut o, v);
        }
        o.push_str(",\"scale\":");
        jnum(&mut o, scale);
        o.push_str("},\"bounds\":[");
        jvec(&mut o, lo);
        o.push(',');
        jvec(&mut o, hi);
        o.push_str("]}");
        Ok(ok(o.into_bytes(), "application/json"))
    }

    /// The scene's surfaces, made once: `{"triangles": N, "simplified": [...], "surfaces":
    /// [{kind, material, color, instance, count}], "positions": [9 numbers per triangle]}`.
    fn surfaces(&mut self) -> Reply {
        let body = self
            .surfaces
            .get_or_insert_with(|| surfaces_json(&self.loaded))
            .clone();
        ok(body.into_bytes(), "application/json")
    }

    fn image(&mut self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let cfg = self.config(q)?;
        if let Some((_, png)) = self.images.iter().find(|(k, _)| *k == cfg) {
            return Ok(ok(png.clone(), "image/png"));
        }
        let img = render(&self.loaded.scene, &cfg, &|_, _| {}).image;
        let png = png_of(&img.color, cfg.width, cfg.height).map_err(|_| "PNG encoding failed")?;
        self.images.push((cfg, png.clone()));
        Ok(ok(png, "image/png"))
    }

    fn tree(&self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let cfg = self.config(q)?;
        let (Some(x), Some(y)) = (number::<u32>(q, "x")?, number::<u32>(q, "y")?) else {
            return Err("the tree needs x=COLUMN&y=ROW".into());
        };
        if x >= cfg.width || y >= cfg.height {
            return Err(format!(
                "pixel {x},{y} is outside the {}x{} image",
                cfg.width, cfg.height
            ));
        }
        let trees = PixelTrees {
            pixel: (x, y),
            samples: record_pixel(&self.loaded.scene, &cfg, x, y),
        };
        let body = json(&cfg, &self.loaded.material_names, &trees, &self.scene_name);
        Ok(ok(body.into_bytes(), "application/json"))
    }

    fn heat(&mut self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let cfg = self.config(q)?;
        let pick: fn(&TreeSummary) -> u32 = match q.get("kind").map(String::as_str) {
            Some("depth") => |s| s.depth,
            Some("rays") => |s| s.rays,
            Some("pruned") => |s| s.pruned,
            other => {
                return Err(format!(
                    "heat map kind must be depth, rays or pruned, found {:?}",
                    other.unwrap_or("nothing")
                ))
            }
        };
        if !self.summaries.iter().any(|(k, _)| *k == cfg) {
            let s = summarize(&self.loaded.scene, &cfg);
            self.summaries.push((cfg.clone(), s));
        }
        let summaries = &self
            .summaries
            .iter()
            .find(|(k, _)| *k == cfg)
            .expect("just added")
            .1;
        let values: Vec<u32> = summaries.iter().map(pick).collect();
        let top = values.iter().copied().max().unwrap_or(0).max(1) as f32;
        let color: Vec<Rgb> = values
            .iter()
            .map(|&v| {
                // heat_color gives display (sRGB) values; png_of encodes linear ones.
                let [r, g, b] = heat_color(v as f32 / top).map(crate::output::srgb_to_linear);
                Rgb::new(r, g, b)
            })
            .collect();
        let png = png_of(&color, cfg.width, cfg.height).map_err(|_| "PNG encoding failed")?;
        Ok(ok(png, "image/png"))
    }

    /// A file of the scene's folder; 403 for anything that would leave it.
    fn scene_file(&self, raw: &str) -> Reply {
        let Some(rel) = percent_decode(raw) else {
            return text(400, "malformed path");
        };
        let rel_path = Path::new(&rel);
        let leaves = rel.contains('\\')
            || rel_path.is_absolute()
            || rel_path
                .components()
                .any(|c| !matches!(c, std::path::Component::Normal(_)));
        if rel.is_empty() || leaves {
            return text(403, "only files inside the scene's folder are served");
        }
        let full = match self.folder.join(rel_path).canonicalize() {
            Ok(p) => p,
            Err(_) => return text(404, "no such file in the scene's folder"),
        };
        if !full.starts_with(&self.folder) {
            return text(403, "only files inside the scene's folder are served");
        }
        if !full.is_file() {
            return text(404, "not a file");
        }
        match std::fs::read(&full) {
            Ok(bytes) => {
                let t = match full.extension().and_then(|e| e.to_str()) {
                    Some("png") => "image/png",
                    Some("toml" | "txt" | "obj" | "mtl" | "md") => "text/plain; charset=utf-8",
                    _ => "application/octet-stream",
                };
                ok(bytes, t)
            }
            Err(_) => text(404, "cannot read the file"),
        }
    }
}

/// The colour a surface is drawn with in the 3-D view: its diffuse colour, with half its
/// reflective and transparent colours added so that mirrors and glass are not black (sRGB bytes).
fn surface_color(scene: &Scene, material: whitted_core::MaterialId) -> [u8; 3] {
    let Some(m) = scene.materials.get(material.0 as usize) else {
        return [128; 3];
    };
    let c = m.diffuse.average() + (m.reflective + m.transparent) * 0.5;
    [c.r, c.g, c.b].map(|v| srgb8(v.min(1.0)))
}

fn surfaces_json(l: &Loaded) -> String {
    let t = tessellate(&l.scene);
    let mut o = String::new();
    let _ = write!(o, "{{\"triangles\":{},\"simplified\":[", t.triangle_count());
    for (i, s) in t.simplified.iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        let _ = write!(
            o,
            "{{\"mesh\":{},\"from\":{},\"to\":{}}}",
            s.mesh.0, s.from, s.to
        );
    }
    o.push_str("],\"surfaces\":[");
    for (i, s) in t.surfaces.iter().enumerate() {
        if i > 0 {
            o.push(',');
        }
        o.push_str("{\"kind\":");
        jstr(&mut o, s.kind.name());
        o.push_str(",\"material\":");
        jstr(
            &mut o,
            l.material_names
                .get(s.material.0 as usize)
                .map_or("?", String::as_str),
        );
        let [r, g, b] = surface_color(&l.scene, s.material);
        let _ = write!(o, ",\"color\":[{r},{g},{b}],\"instance\":");
        match s.instance {
            Some(i) => {
                let _ = write!(o, "{i}");
            }
            None => o.push_str("null"),
        }
        let _ = write!(o, ",\"count\":{}}}", s.triangles.len());
    }
    o.push_str("],\"positions\":[");
    let mut first = true;
    for p in t.surfaces.iter().flat_map(|s| s.triangles.iter().flatten()) {
        for v in p.to_array() {
            if !first {
                o.push(',');
            }
            first = false;
            jnum(&mut o, v);
        }
    }
    o.push_str("]}");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> State {
        let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/whitted_1980.toml");
        State {
            loaded: crate::tree::load(&scene, Some((32, 18)), None, None, None)
                .unwrap_or_else(|_| panic!("cannot load {}", scene.display())),
            scene_name: "whitted_1980.toml".into(),
            folder: PathBuf::from("."),
            images: Vec::new(),
            summaries: Vec::new(),
            surfaces: None,
        }
    }

    #[test]
    fn sampler_options_follow_the_command_line_rules() {
        let s = state();
        let cfg = |query: &str| s.config(&parse_query(query).unwrap());
        let c = cfg("sampler=adaptive&threshold=0.2&adaptive_depth=3").unwrap();
        assert_eq!(
            c.adaptive,
            Some(Adaptive {
                threshold: 0.2,
                max_depth: 3
            })
        );
        // More samples without a sampler named means jittered, as `--spp` does.
        let c = cfg("spp=4").unwrap();
        assert_eq!(
            (c.sampler.kind, c.sampler.n_samples),
            (SamplerKind::Jittered, 4)
        );
        assert_eq!(c.adaptive, None);
        let c = cfg("sampler=halton&spp=8&filter=tent:1.5").unwrap();
        assert_eq!(
            (c.sampler.kind, c.sampler.n_samples),
            (SamplerKind::Halton, 8)
        );
        assert_eq!(c.filter.kind().name(), "tent");
        assert_eq!(c.filter.radius(), 1.5);
        for (bad, says) in [
            ("sampler=grid&spp=5", "square"),
            ("sampler=adaptive&threshold=-1", "threshold"),
            ("sampler=adaptive&adaptive_depth=5", "at most 4"),
            ("spp=65", "between 1 and 64"),
            ("sampler=bogus", "unknown sampler"),
            ("filter=bogus", "unknown filter"),
        ] {
            let e = cfg(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%2e%2E/b+c").as_deref(), Some("a../b c"));
        assert_eq!(percent_decode("%zz"), None);
        assert_eq!(percent_decode("%2"), None);
    }
}
