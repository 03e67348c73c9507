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
//! OPTIONS are `max_depth=N`, `fresnel=none|schlick|exact|scene` and `spp=N` (jittered when
//! N > 1). Malformed requests get 400, unknown paths 404, methods other than GET 405.

use crate::args::parse_size;
use crate::output::heat_color;
use crate::tree::{json, png_of, Loaded, PixelTrees};
use crate::Failure;
use clap::Args;
use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use tiny_http::{Header, Method, Response, Server};
use whitted_core::{
    record_pixel, render, summarize, Camera, Fresnel, PixelSampler, RenderConfig, Rgb, SamplerKind,
    TreeSummary,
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
    #[arg(long, value_name = "N", default_value_t = 8037)]
    pub(crate) port: u16,
    /// Image size (default: the scene's, scaled to 320 pixels wide).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: Option<(u32, u32)>,
}

/// What a request may change about the render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Options {
    max_depth: u32,
    fresnel: Option<Fresnel>,
    spp: u32,
}

struct State {
    loaded: Loaded,
    scene_name: String,
    folder: PathBuf,
    /// Renders and heat-map summaries by the options they were made with (a few at most).
    images: Vec<(Options, Vec<u8>)>,
    summaries: Vec<(Options, Vec<TreeSummary>)>,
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
    println!("whitted view: http://{addr}/");
    let _ = std::io::stdout().flush();
    let mut state = State {
        loaded,
        scene_name: args.scene.display().to_string(),
        folder,
        images: Vec::new(),
        summaries: Vec::new(),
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
    fn options(&self, q: &HashMap<String, String>) -> Result<Options, String> {
        let base = &self.loaded.cfg;
        let max_depth = number(q, "max_depth")?.unwrap_or(base.max_depth);
        if max_depth > 64 {
            return Err(format!(
                "max_depth {max_depth} is too deep for the viewer (at most 64)"
            ));
        }
        let fresnel = match q.get("fresnel").map(String::as_str) {
            None | Some("scene") => base.force_fresnel,
            Some("none") => Some(Fresnel::None),
            Some("schlick") => Some(Fresnel::Schlick),
            Some("exact") => Some(Fresnel::Exact),
            Some(f) => {
                return Err(format!(
                    "unknown fresnel `{f}`; expected none, schlick, exact or scene"
                ))
            }
        };
        let spp = number(q, "spp")?.unwrap_or(base.sampler.n_samples);
        if !(1..=64).contains(&spp) {
            return Err(format!("spp must be between 1 and 64, found {spp}"));
        }
        Ok(Options {
            max_depth,
            fresnel,
            spp,
        })
    }

    fn config(&self, o: Options) -> Result<RenderConfig, String> {
        let mut cfg = self.loaded.cfg.clone();
        cfg.max_depth = o.max_depth;
        cfg.force_fresnel = o.fresnel;
        if o.spp != cfg.sampler.n_samples {
            cfg.sampler = PixelSampler {
                kind: if o.spp == 1 {
                    SamplerKind::Center
                } else {
                    SamplerKind::Jittered
                },
                n_samples: o.spp,
            };
        }
        cfg.adaptive = None;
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
            p if p.starts_with("/scene/") => Ok(self.scene_file(&p["/scene/".len()..])),
            _ => Ok(text(404, "no such page")),
        };
        result.unwrap_or_else(|e| text(400, &e))
    }

    fn info(&self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let o = self.options(q)?;
        let cfg = &self.loaded.cfg;
        let cam = &self.loaded.scene.camera;
        let f = cam.frame();
        let v = |v: whitted_core::Vec3| format!("[{},{},{}]", v.x, v.y, v.z);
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
        let mut name = String::new();
        crate::tree::jstr(&mut name, &self.scene_name);
        let body = format!(
            "{{\"scene\":{name},\"width\":{},\"height\":{},\"max_depth\":{},\"spp\":{},\"camera\":{{\"kind\":\"{kind}\",\"origin\":{},\"forward\":{},\"right\":{},\"up\":{},\"scale\":{scale}}},\"bounds\":[{},{}]}}",
            cfg.width,
            cfg.height,
            o.max_depth,
            o.spp,
            v(f.origin),
            v(f.forward),
            v(f.right),
            v(f.up),
            v(lo),
            v(hi)
        );
        Ok(ok(body.into_bytes(), "application/json"))
    }

    fn image(&mut self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let o = self.options(q)?;
        if let Some((_, png)) = self.images.iter().find(|(k, _)| *k == o) {
            return Ok(ok(png.clone(), "image/png"));
        }
        let cfg = self.config(o)?;
        let img = render(&self.loaded.scene, &cfg, &|_, _| {}).image;
        let png = png_of(&img.color, cfg.width, cfg.height).map_err(|_| "PNG encoding failed")?;
        self.images.push((o, png.clone()));
        Ok(ok(png, "image/png"))
    }

    fn tree(&self, q: &HashMap<String, String>) -> Result<Reply, String> {
        let o = self.options(q)?;
        let cfg = self.config(o)?;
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
        let o = self.options(q)?;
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
        let cfg = self.config(o)?;
        if !self.summaries.iter().any(|(k, _)| *k == o) {
            let s = summarize(&self.loaded.scene, &cfg);
            self.summaries.push((o, s));
        }
        let summaries = &self
            .summaries
            .iter()
            .find(|(k, _)| *k == o)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%2e%2E/b+c").as_deref(), Some("a../b c"));
        assert_eq!(percent_decode("%zz"), None);
        assert_eq!(percent_decode("%2"), None);
    }
}
