//! From a scene description to a render-ready [`Scene`] and its [`RenderConfig`].
//!
//! All checks that need the whole file happen here: material names exist, each object has the
//! fields its type needs and no others, numbers are in range, meshes load. Nested transforms are
//! composed, so the scene that comes out is two-level: shapes and instances at the top, shapes
//! inside instanced groups. Meshes are loaded once per file and shared by every object using
//! them.

use crate::desc::*;
use crate::error::LoadError;
use crate::image::Encoding;
use serde_spanned::Spanned;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::{Path, PathBuf};
use whitted_core::material::ior::{ior_preset, IOR_PRESETS};
use whitted_core::*;

/// The scene with the settings its file chose.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The scene.
    pub scene: Scene,
    /// Render settings from the file's `[render]` table (defaults elsewhere).
    pub config: RenderConfig,
    /// Names of the materials, by [`MaterialId`].
    pub material_names: Vec<String>,
    /// What the scene asked for that whitted could not do exactly (an image texture, say); the
    /// scene renders, with the stated substitute.
    pub warnings: Vec<String>,
}

/// Name of the material objects get when they name none.
pub const DEFAULT_MATERIAL: &str = "default";

/// Which solid procedural texture a table asks for.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Procedural {
    Noise,
    Marble,
    Wood,
}

/// Most octaves a noise, marble or wood texture may sum: the 16th already varies 32,768 times
/// faster than the first, below single precision's resolution at any useful scale.
const MAX_NOISE_OCTAVES: i64 = 16;

pub(crate) struct Builder<'a> {
    path: &'a Path,
    src: &'a str,
    base_dir: PathBuf,
    materials: BTreeMap<String, MaterialId>,
    material_list: Vec<Material>,
    material_names: Vec<String>,
    geometry: Geometry,
    mesh_cache: HashMap<(PathBuf, bool), MeshId>,
    group_cache: HashMap<(u32, u32), GroupId>,
    loose_triangles: Option<MeshId>,
    default_specular: SpecularModel,
    /// Per-triangle materials of meshes whose file brought its own (OBJ with MTL).
    face_materials: HashMap<MeshId, Vec<MaterialId>>,
    warnings: Vec<String>,
    /// Pictures of image textures, by [`ImageId`].
    images: Vec<MipMap>,
    /// Each picture file is read once per encoding, however many materials use it.
    image_cache: HashMap<(PathBuf, Encoding), ImageId>,
}

fn v(v: &V3) -> Vec3 {
    Vec3::from_array(v.0)
}

fn rgb(c: &Color) -> Rgb {
    Rgb::from(c.0)
}

impl<'a> Builder<'a> {
    fn err(&self, span: Range<usize>, msg: impl Into<String>) -> LoadError {
        LoadError::at(self.path, self.src, span, msg)
    }

    fn build_config(&self, r: &RenderDesc) -> Result<RenderConfig, LoadError> {
        let mut cfg = RenderConfig::default();
        let positive =
            |s: &Option<Spanned<i64>>, what: &str, max: i64| -> Result<Option<i64>, LoadError> {
                match s {
                    None => Ok(None),
                    Some(s) if *s.get_ref() >= 1 && *s.get_ref() <= max => Ok(Some(*s.get_ref())),
                    Some(s) => Err(self.err(
                        s.span(),
                        format!("expected {what} between 1 and {max}, found {}", s.get_ref()),
                    )),
                }
            };
        let side = render::MAX_IMAGE_SIDE as i64;
        if let Some(w) = positive(&r.width, "a width in pixels", side)? {
            cfg.width = w as u32;
        }
        if let Some(h) = positive(&r.height, "a height in pixels", side)? {
            cfg.height = h as u32;
        }
        if let Some(t) = positive(&r.tile_size, "a tile size in pixels", 4096)? {
            cfg.tile_size = t as u32;
        }
        if let Some(d) = &r.max_depth {
            if !(0..=1000).contains(d.get_ref()) {
                return Err(self.err(
                    d.span(),
                    format!(
                        "expected a max_depth between 0 and 1000, found {}",
                        d.get_ref()
                    ),
                ));
            }
            cfg.max_depth = *d.get_ref() as u32;
        }
        if let Some(w) = &r.min_weight {
            if !(w.get_ref().is_finite() && *w.get_ref() >= 0.0) {
                return Err(self.err(
                    w.span(),
                    format!("expected a min_weight ≥ 0, found {}", w.get_ref()),
                ));
            }
            cfg.min_weight = *w.get_ref() as f32;
        }
        if let Some(s) = &r.seed {
            if *s.get_ref() < 0 {
                return Err(self.err(
                    s.span(),
                    format!("expected a seed ≥ 0, found {}", s.get_ref()),
                ));
            }
            cfg.seed = *s.get_ref() as u64;
        }
        self.build_sampling(r, &mut cfg)?;
        if let Some(a) = &r.ao {
            let d = a.get_ref();
            let mut ao = AoConfig::default();
            if let Some(n) = d.samples {
                ao.samples = n.clamp(0, u32::MAX as i64) as u32;
            }
            if let Some(m) = d.max_distance {
                ao.max_distance = m as f32;
            }
            ao.validate().map_err(|msg| self.err(a.span(), msg))?;
            cfg.ao = Some(ao);
        }
        if let Some(i) = &r.integrator {
            cfg.integrator = match i.get_ref().as_str() {
                "whitted" => IntegratorKind::Whitted,
                "ao" => IntegratorKind::AmbientOcclusion,
                other => {
                    return Err(self.err(
                        i.span(),
                        format!("unknown integrator `{other}`; expected whitted or ao"),
                    ))
                }
            };
        }
        if let Some(f) = r.fresnel {
            cfg.fresnel = fresnel(f);
        }
        if let Some(s) = r.shadows {
            cfg.shadows = match s {
                ShadowsDesc::Opaque => ShadowMode::Opaque,
                ShadowsDesc::Tinted => ShadowMode::Tinted,
            };
        }
        Ok(cfg)
    }

    /// `spp`, `sampler`, `adaptive`, `filter` and `filter_radius` (see docs/anti-aliasing.md).
    fn build_sampling(&self, r: &RenderDesc, cfg: &mut RenderConfig) -> Result<(), LoadError> {
        let kind = match &r.sampler {
            None => None,
            Some(s) => Some(SamplerKind::from_name(s.get_ref()).ok_or_else(|| {
                self.err(
                    s.span(),
                    format!(
                        "unknown sampler `{}`; expected center, grid, random, jittered, halton or sobol",
                        s.get_ref()
                    ),
                )
            })?),
        };
        let spp = match &r.spp {
            None => None,
            Some(n) if (1..=sampling::MAX_SAMPLES_PER_PIXEL as i64).contains(n.get_ref()) => {
                Some(*n.get_ref() as u32)
            }
            Some(n) => {
                return Err(self.err(
                    n.span(),
                    format!(
                        "expected spp between 1 and {}, found {}",
                        sampling::MAX_SAMPLES_PER_PIXEL,
                        n.get_ref()
                    ),
                ))
            }
        };
        // More than one sample without a sampler named means jittered; one sample means centre.
        let kind = kind.unwrap_or(match spp {
            Some(n) if n > 1 => SamplerKind::Jittered,
            _ => SamplerKind::Center,
        });
        let sampler = PixelSampler {
            kind,
            n_samples: spp.unwrap_or(1),
        };
        if let Err(msg) = sampler.validate() {
            let span = r
                .spp
                .as_ref()
                .map(|s| s.span())
                .or(r.sampler.as_ref().map(|s| s.span()))
                .unwrap_or(0..0);
            return Err(self.err(span, msg));
        }
        cfg.sampler = sampler;
        if let Some(a) = &r.adaptive {
            let d = a.get_ref();
            let mut adaptive = Adaptive::default();
            if let Some(t) = d.threshold {
                adaptive.threshold = t as f32;
            }
            if let Some(m) = d.max_depth {
                adaptive.max_depth = m.clamp(0, u32::MAX as i64) as u32;
                if m < 0 {
                    return Err(self.err(a.span(), format!("expected max_depth ≥ 0, found {m}")));
                }
            }
            adaptive.validate().map_err(|msg| self.err(a.span(), msg))?;
            cfg.adaptive = Some(adaptive);
        }
        let kind = match &r.filter {
            None => FilterKind::Box,
            Some(f) => FilterKind::from_name(f.get_ref()).ok_or_else(|| {
                self.err(
                    f.span(),
                    format!(
                        "unknown filter `{}`; expected box, tent, gaussian, mitchell or lanczos",
                        f.get_ref()
                    ),
                )
            })?,
        };
        let radius = r
            .filter_radius
            .as_ref()
            .map_or(kind.default_radius(), |v| *v.get_ref() as f32);
        cfg.filter = Filter::new(kind, radius).map_err(|msg| {
            let span = r
                .filter_radius
                .as_ref()
                .map(|s| s.span())
                .or(r.filter.as_ref().map(|s| s.span()))
                .unwrap_or(0..0);
            self.err(span, msg)
        })?;
        Ok(())
    }

    fn build_camera(&self, c: &Spanned<CameraDesc>) -> Result<Camera, LoadError> {
        let span = c.span();
        let c = c.get_ref();
        let from = c.from.as_ref().map_or(Vec3::ZERO, |s| v(s.get_ref()));
        let up = c.up.as_ref().map_or(Vec3::Y, |s| v(s.get_ref()));
        let direction = match (&c.look_at, &c.direction) {
            (Some(_), Some(d)) => {
                return Err(self.err(d.span(), "give either `look_at` or `direction`, not both"))
            }
            (Some(l), None) => v(l.get_ref()) - from,
            (None, Some(d)) => v(d.get_ref()),
            (None, None) => {
                return Err(self.err(
                    span,
                    "the camera needs `look_at = [x, y, z]` or `direction = [x, y, z]`",
                ))
            }
        };
        let frame = CameraFrame::new(from, direction, up).ok_or_else(|| {
            let at = c.up.as_ref().map_or(span.clone(), |u| u.span());
            self.err(at, "the camera's viewing direction is zero or parallel to `up`; expected them to span a plane")
        })?;
        match c.kind.get_ref().as_str() {
            "perspective" => {
                if let Some(s) = &c.size {
                    return Err(self.err(
                        s.span(),
                        "`size` belongs to orthographic cameras; a perspective camera takes `fov`",
                    ));
                }
                let Some(fov) = &c.fov else {
                    return Err(self.err(
                        span,
                        "a perspective camera needs `fov`, its vertical field of view in degrees",
                    ));
                };
                let f = *fov.get_ref();
                if !(f > 0.0 && f < 180.0) {
                    return Err(self.err(fov.span(), format!("expected a field of view strictly between 0 and 180 degrees, found {f}")));
                }
                Ok(Camera::perspective(frame, f as f32))
            }
            "orthographic" => {
                if let Some(f) = &c.fov {
                    return Err(self.err(
                        f.span(),
                        "`fov` belongs to perspective cameras; an orthographic camera takes `size`",
                    ));
                }
                let Some(size) = &c.size else {
                    return Err(self.err(span, "an orthographic camera needs `size`, the height of its view in scene units"));
                };
                let s = *size.get_ref();
                if !(s > 0.0 && s.is_finite()) {
                    return Err(self.err(
                        size.span(),
                        format!("expected a positive view size, found {s}"),
                    ));
                }
                Ok(Camera::Orthographic {
                    frame,
                    size: s as f32,
                })
            }
            other => Err(self.err(
                c.kind.span(),
                format!("unknown camera type `{other}`, expected `perspective` or `orthographic`"),
            )),
        }
    }

    /// The picture at `path` in the image arena, loading it the first time; a failure is turned
    /// into an error by `fail`, which knows where the file was named.
    pub(crate) fn image(
        &mut self,
        path: &Path,
        encoding: Encoding,
        fail: impl FnOnce(String) -> LoadError,
    ) -> Result<ImageId, LoadError> {
        let key = (path.to_path_buf(), encoding);
        if let Some(&id) = self.image_cache.get(&key) {
            return Ok(id);
        }
        let map = crate::image::load_mipmap(path, encoding).map_err(fail)?;
        let id = ImageId(self.images.len() as u32);
        self.images.push(map);
        self.image_cache.insert(key, id);
        Ok(id)
    }

    /// An image texture table: the picture loaded relative to the scene file, its options
    /// checked where they were written.
    fn build_image_texture(&mut self, d: &ImageDesc) -> Result<ImageTexture, LoadError> {
        let name = d.file.get_ref();
        let path = self.base_dir.join(name);
        let encoding = if d.srgb.unwrap_or(true) {
            Encoding::Srgb
        } else {
            Encoding::Linear
        };
        let (path_ref, src, span) = (self.path, self.src, d.file.span());
        let shown = path.display().to_string();
        let image = self.image(&path, encoding, |e| {
            LoadError::at(
                path_ref,
                src,
                span,
                format!("texture `{name}` ({shown}): {e}"),
            )
        })?;
        let wrap = match &d.wrap {
            None => Wrap::Repeat,
            Some(w) => Wrap::from_name(w.get_ref()).ok_or_else(|| {
                self.err(
                    w.span(),
                    format!(
                        "unknown wrap mode `{}`; expected repeat, clamp or mirror",
                        w.get_ref()
                    ),
                )
            })?,
        };
        let filter = match &d.filter {
            None => TexFilter::Trilinear,
            Some(f) => TexFilter::from_name(f.get_ref()).ok_or_else(|| {
                self.err(
                    f.span(),
                    format!(
                        "unknown texture filter `{}`; expected trilinear, bilinear or nearest",
                        f.get_ref()
                    ),
                )
            })?,
        };
        let scale = d.scale.as_ref().map_or([1.0, 1.0], |s| s.get_ref().0);
        if let Some(s) = &d.scale {
            if scale.contains(&0.0) {
                return Err(self.err(s.span(), "a texture scale of 0 squeezes the picture to a point; expected non-zero numbers"));
            }
        }
        let tint = d.tint.as_ref().map_or(Rgb::WHITE, rgb);
        if tint.r < 0.0 || tint.g < 0.0 || tint.b < 0.0 {
            return Err(LoadError::file(
                self.path,
                "a texture tint must not be negative",
            ));
        }
        let transform = UvTransform {
            scale,
            rotate: d
                .rotate
                .as_ref()
                .map_or(0.0, |r| (*r.get_ref() as f32).to_radians()),
            offset: d.offset.as_ref().map_or([0.0, 0.0], |o| o.get_ref().0),
        };
        Ok(ImageTexture {
            image,
            wrap,
            filter,
            transform,
            tint,
            mean: self.images[image.0 as usize].mean() * tint,
        })
    }

    /// A colour or texture table as a texture.
    fn build_texture(&mut self, c: &ColorOrTexture) -> Result<Texture, LoadError> {
        Ok(match c {
            ColorOrTexture::Color(c) => Texture::Constant(rgb(c)),
            ColorOrTexture::Checker(c) => {
                let size = match &c.size {
                    None => 1.0,
                    Some(s) => {
                        let size = *s.get_ref();
                        if !(size > 0.0 && size.is_finite() && size as f32 > 0.0) {
                            return Err(self.err(
                                s.span(),
                                format!("expected a positive checker size, found {size}"),
                            ));
                        }
                        size as f32
                    }
                };
                Texture::Checker(Checker {
                    even: rgb(&c.even),
                    odd: rgb(&c.odd),
                    size,
                    solid: c.solid.unwrap_or(false),
                })
            }
            ColorOrTexture::Image(d) => Texture::Image(self.build_image_texture(d)?),
            ColorOrTexture::Noise(d) => self.build_solid_texture(d, Procedural::Noise)?,
            ColorOrTexture::Marble(d) => self.build_solid_texture(d, Procedural::Marble)?,
            ColorOrTexture::Wood(d) => self.build_solid_texture(d, Procedural::Wood)?,
        })
    }

    /// A `noise`, `marble` or `wood` table as a solid texture.
    fn build_solid_texture(
        &self,
        d: &ProceduralDesc,
        kind: Procedural,
    ) -> Result<Texture, LoadError> {
        let octaves = match &d.octaves {
            None => 4,
            Some(o) => {
                let n = *o.get_ref();
                if !(1..=MAX_NOISE_OCTAVES).contains(&n) {
                    return Err(self.err(
                        o.span(),
                        format!("expected 1 to {MAX_NOISE_OCTAVES} octaves, found {n}"),
                    ));
                }
                n as u32
            }
        };
        let number = |v: &Option<Spanned<f64>>, default: f64, what: &str| match v {
            None => Ok(default as Float),
            Some(x) if x.get_ref().is_finite() && (*x.get_ref() as Float).is_finite() => {
                Ok(*x.get_ref() as Float)
            }
            Some(x) => Err(self.err(
                x.span(),
                format!("expected a finite {what}, found {}", x.get_ref()),
            )),
        };
        let frequency = number(&d.frequency, std::f64::consts::TAU, "frequency")?;
        let amplitude = number(&d.amplitude, 2.0, "amplitude")?;
        if kind == Procedural::Noise {
            if let Some(x) = d.frequency.as_ref().or(d.amplitude.as_ref()) {
                return Err(self.err(
                    x.span(),
                    "noise has no frequency or amplitude (those bend marble's stripes and wood's rings); scale it with `transform`",
                ));
            }
        }
        let pattern = match kind {
            Procedural::Noise => SolidPattern::Noise { octaves },
            Procedural::Marble => SolidPattern::Marble {
                octaves,
                frequency,
                amplitude,
            },
            Procedural::Wood => SolidPattern::Wood {
                octaves,
                frequency,
                amplitude,
            },
        };
        let world_from_texture = self.transform_ops(d.transform.iter().flatten())?;
        Ok(Texture::Solid(SolidTexture {
            pattern,
            texture_from_world: world_from_texture.inverse(),
            a: rgb(&d.colors[0]),
            b: rgb(&d.colors[1]),
        }))
    }

    /// A texture on a colour other than the diffuse one: sets the constant colour (to the
    /// texture's average when it is one) and returns the map, if any.
    fn build_map(
        &mut self,
        c: &ColorOrTexture,
        constant: &mut Rgb,
    ) -> Result<Option<Texture>, LoadError> {
        let tex = self.build_texture(c)?;
        *constant = tex.average();
        Ok(match tex {
            Texture::Constant(_) => None,
            other => Some(other),
        })
    }

    fn build_material(&mut self, m: &MaterialDesc) -> Result<Material, LoadError> {
        let mut mat = Material::matte(Rgb::splat(0.8));
        mat.specular_model = self.default_specular;
        let mut maps = ColorMaps::default();
        if let Some(a) = &m.ambient {
            let mut ambient = Rgb::BLACK;
            maps.ambient = self.build_map(a, &mut ambient)?;
            mat.ambient = Some(ambient);
        }
        if let Some(d) = &m.diffuse {
            mat.diffuse = self.build_texture(d)?;
        }
        if let Some(s) = &m.specular {
            maps.specular = self.build_map(s, &mut mat.specular)?;
        }
        if let Some(s) = &m.shininess {
            let n = *s.get_ref();
            if !(n >= 0.0 && n.is_finite()) {
                return Err(self.err(
                    s.span(),
                    format!("expected a shininess exponent ≥ 0, found {n}"),
                ));
            }
            mat.shininess = n as f32;
        }
        if let Some(s) = m.specular_model {
            mat.specular_model = specular(s);
        }
        if let Some(r) = &m.reflective {
            maps.reflective = self.build_map(r, &mut mat.reflective)?;
        }
        if let Some(t) = &m.transparent {
            maps.transparent = self.build_map(t, &mut mat.transparent)?;
        }
        if maps.iter().next().is_some() {
            mat.maps = Some(Box::new(maps));
        }
        if let Some(a) = &m.absorption {
            if a.0.iter().any(|&x| x < 0.0) {
                return Err(LoadError::file(
                    self.path,
                    "absorption coefficients must be ≥ 0",
                ));
            }
            mat.absorption = rgb(a);
        }
        if let Some(ior) = &m.ior {
            let value = match ior.get_ref() {
                IorDesc::Value(x) => *x,
                IorDesc::Preset(name) => match ior_preset(name) {
                    Some(x) => x as f64,
                    None => {
                        let names: Vec<&str> = IOR_PRESETS.iter().map(|p| p.0).collect();
                        return Err(self.err(
                            ior.span(),
                            format!("unknown index-of-refraction preset `{name}`, expected a number or one of: {}", names.join(", ")),
                        ));
                    }
                },
            };
            if !(1.0..=10.0).contains(&value) {
                return Err(self.err(
                    ior.span(),
                    format!("expected an index of refraction between 1 and 10, found {value}"),
                ));
            }
            mat.ior = value as f32;
        }
        mat.fresnel = m.fresnel.map(fresnel);
        Ok(mat)
    }

    fn material_of(&mut self, obj: &ObjectDesc) -> Result<MaterialId, LoadError> {
        match &obj.material {
            Some(name) => self.materials.get(name.get_ref()).copied().ok_or_else(|| {
                let known: Vec<&str> = self.materials.keys().map(String::as_str).collect();
                let list = if known.is_empty() {
                    "none are defined".to_string()
                } else {
                    format!("defined: {}", known.join(", "))
                };
                self.err(
                    name.span(),
                    format!("unknown material `{}` ({list})", name.get_ref()),
                )
            }),
            None => {
                if let Some(&id) = self.materials.get(DEFAULT_MATERIAL) {
                    return Ok(id);
                }
                let id = MaterialId(self.material_list.len() as u32);
                self.material_list.push(Material::matte(Rgb::splat(0.8)));
                self.material_names.push(DEFAULT_MATERIAL.to_string());
                self.materials.insert(DEFAULT_MATERIAL.to_string(), id);
                Ok(id)
            }
        }
    }

    fn transform_of(&self, obj: &ObjectDesc) -> Result<Transform, LoadError> {
        self.transform_ops(obj.transform.iter().flatten())
    }

    /// A list of transform steps, applied in the order written.
    fn transform_ops<'o>(
        &self,
        ops: impl Iterator<Item = &'o Spanned<TransformOpDesc>>,
    ) -> Result<Transform, LoadError> {
        let mut t = Transform::IDENTITY;
        for op in ops {
            let step = match op.get_ref() {
                TransformOpDesc::Translate(d) => Some(Transform::translate(v(d))),
                TransformOpDesc::Scale(s) => Transform::scale(Vec3::from_array(s.0)),
                TransformOpDesc::Rotate(r) => Transform::rotate(v(&r.axis), r.degrees as f32),
                TransformOpDesc::Matrix(m) => {
                    if !(m.len() == 12 || m.len() == 16) || m.iter().any(|x| !x.is_finite()) {
                        return Err(self.err(op.span(), format!("expected a matrix of 12 or 16 finite numbers (rows of an affine matrix), found {}", m.len())));
                    }
                    let mut rows = [0.0f32; 16];
                    for (i, x) in m.iter().enumerate() {
                        rows[i] = *x as f32;
                    }
                    if m.len() == 12 {
                        rows[12..].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
                    }
                    Transform::from_row_major(rows)
                }
            };
            let Some(step) = step else {
                return Err(self.err(op.span(), "this transform is singular (a zero scale, zero rotation axis or non-invertible matrix); expected an invertible one"));
            };
            // Ops apply in the order written: each new one acts after the ones before it.
            t = step.then_after(&t);
        }
        Ok(t)
    }

    /// Fields allowed per object type, besides `type`, `material` and `transform`.
    fn check_fields(&self, obj: &Spanned<ObjectDesc>, allowed: &[&str]) -> Result<(), LoadError> {
        let o = obj.get_ref();
        let present: [(&str, Option<Range<usize>>); 15] = [
            ("center", o.center.as_ref().map(Spanned::span)),
            ("radius", o.radius.as_ref().map(Spanned::span)),
            ("point", o.point.as_ref().map(Spanned::span)),
            ("normal", o.normal.as_ref().map(Spanned::span)),
            ("offset", o.offset.as_ref().map(Spanned::span)),
            ("min", o.min.as_ref().map(Spanned::span)),
            ("max", o.max.as_ref().map(Spanned::span)),
            ("vertices", o.vertices.as_ref().map(Spanned::span)),
            ("file", o.file.as_ref().map(Spanned::span)),
            ("positions", o.positions.as_ref().map(Spanned::span)),
            ("indices", o.indices.as_ref().map(Spanned::span)),
            ("normals", o.normals.as_ref().map(Spanned::span)),
            ("uvs", o.uvs.as_ref().map(Spanned::span)),
            ("smooth", o.smooth.as_ref().map(Spanned::span)),
            ("objects", o.objects.as_ref().map(|_| obj.span())),
        ];
        for (name, span) in present {
            if let Some(span) = span {
                if !allowed.contains(&name) {
                    let kind = o.kind.get_ref();
                    return Err(self.err(
                        span,
                        format!(
                            "a {kind} has no field `{name}`; expected: {}",
                            allowed.join(", ")
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn need<'o, T>(
        &self,
        obj: &Spanned<ObjectDesc>,
        field: &'o Option<Spanned<T>>,
        what: &str,
    ) -> Result<&'o T, LoadError> {
        field.as_ref().map(Spanned::get_ref).ok_or_else(|| {
            self.err(
                obj.get_ref().kind.span(),
                format!("a {} needs {what}", obj.get_ref().kind.get_ref()),
            )
        })
    }

    fn add_object(
        &mut self,
        obj: &Spanned<ObjectDesc>,
        parent: &Transform,
    ) -> Result<(), LoadError> {
        let o = obj.get_ref();
        // `parent ∘ own`: the object's own ops act first, then its parents'.
        let xf = parent.then_after(&self.transform_of(o)?);
        match o.kind.get_ref().as_str() {
            "sphere" => {
                self.check_fields(obj, &["center", "radius"])?;
                let center = v(self.need(obj, &o.center, "`center = [x, y, z]`")?);
                let radius = *self.need(obj, &o.radius, "`radius`")?;
                if !(radius > 0.0 && (radius as f32).is_finite()) {
                    return Err(self.err(o.radius.as_ref().map_or(o.kind.span(), Spanned::span), format!("expected a positive radius, found {radius}")));
                }
                let material = self.material_of(o)?;
                let shape = Shape::Sphere(Sphere { center, radius: radius as f32 });
                self.place(shape, material, &xf);
            }
            "plane" => {
                self.check_fields(obj, &["point", "normal", "offset"])?;
                let normal = v(self.need(obj, &o.normal, "`normal = [x, y, z]`")?);
                if normal.length() == 0.0 {
                    return Err(self.err(o.normal.as_ref().map_or(o.kind.span(), Spanned::span), "expected a non-zero normal"));
                }
                let n = normal.normalize();
                let point = match (&o.point, &o.offset) {
                    (Some(_), Some(off)) => return Err(self.err(off.span(), "give either `point` or `offset`, not both")),
                    (Some(p), None) => v(p.get_ref()),
                    (None, Some(off)) => n * *off.get_ref() as f32,
                    (None, None) => Vec3::ZERO,
                };
                let material = self.material_of(o)?;
                // A plane stays a plane under any affine map, so it is transformed directly.
                let plane = Plane::new(xf.point(point), xf.normal(n));
                self.geometry.root.prims.push(Primitive { shape: Shape::Plane(plane), material });
            }
            "box" => {
                self.check_fields(obj, &["min", "max"])?;
                let min = v(self.need(obj, &o.min, "`min = [x, y, z]`")?);
                let max = v(self.need(obj, &o.max, "`max = [x, y, z]`")?);
                if !min.cmplt(max).all() {
                    return Err(self.err(o.max.as_ref().map_or(o.kind.span(), Spanned::span), "expected `max` greater than `min` on every axis"));
                }
                let material = self.material_of(o)?;
                self.place(Shape::Cuboid(Cuboid { min, max }), material, &xf);
            }
            "triangle" => {
                self.check_fields(obj, &["vertices"])?;
                let verts = self.need(obj, &o.vertices, "`vertices = [[x, y, z], [x, y, z], [x, y, z]]`")?;
                if verts.len() != 3 {
                    return Err(self.err(o.vertices.as_ref().map_or(o.kind.span(), Spanned::span), format!("expected 3 vertices, found {}", verts.len())));
                }
                let material = self.material_of(o)?;
                let id = *self.loose_triangles.get_or_insert_with(|| {
                    self.geometry.meshes.push(Mesh::default());
                    MeshId(self.geometry.meshes.len() as u32 - 1)
                });
                let mesh = &mut self.geometry.meshes[id.0 as usize];
                let base = mesh.positions.len() as u32;
                mesh.positions.extend(verts.iter().map(|p| xf.point(v(p))));
                mesh.indices.push([base, base + 1, base + 2]);
                let index = mesh.indices.len() as u32 - 1;
                self.geometry.root.prims.push(Primitive { shape: Shape::Triangle(Triangle { mesh: id, index }), material });
            }
            "mesh" => {
                self.check_fields(obj, &["file", "positions", "indices", "normals", "uvs", "smooth"])?;
                let smooth = o.smooth.as_ref().map(|s| *s.get_ref());
                let mesh_id = self.mesh_of(obj, smooth)?;
                // A mesh file with its own materials (OBJ + MTL) uses them unless the object names one.
                let per_face = if o.material.is_none() { self.face_materials.get(&mesh_id).cloned() } else { None };
                let material = match per_face {
                    Some(_) => MaterialId(u32::MAX),
                    None => self.material_of(o)?,
                };
                let group = *self.group_cache.entry((mesh_id.0, material.0)).or_insert_with(|| {
                    // One primitive for the whole mesh: it is searched by the mesh's own tree,
                    // which every group and instance of the mesh shares.
                    let face_materials = per_face.is_some();
                    if let Some(f) = per_face {
                        self.geometry.meshes[mesh_id.0 as usize].face_materials = f;
                    }
                    let prims = vec![Primitive {
                        shape: Shape::Mesh(MeshShape { mesh: mesh_id, face_materials }),
                        // Unused with per-face materials.
                        material: if face_materials { MaterialId(0) } else { material },
                    }];
                    self.geometry.groups.push(Group { prims, accel: Accel::default() });
                    GroupId(self.geometry.groups.len() as u32 - 1)
                });
                self.instance(group, &xf);
            }
            "group" => {
                self.check_fields(obj, &["objects"])?;
                if o.material.is_some() {
                    return Err(self.err(o.material.as_ref().map_or(o.kind.span(), Spanned::span), "a group has no material of its own; give each child one"));
                }
                for child in o.objects.iter().flatten() {
                    self.add_object(child, &xf)?;
                }
            }
            other => {
                return Err(self.err(
                    o.kind.span(),
                    format!("unknown object type `{other}`, expected one of: sphere, plane, box, triangle, mesh, group"),
                ))
            }
        }
        Ok(())
    }

    /// Puts an analytic shape in the scene, directly when untransformed, else as an instance.
    fn place(&mut self, shape: Shape, material: MaterialId, xf: &Transform) {
        if xf.is_identity() {
            self.geometry.root.prims.push(Primitive { shape, material });
        } else {
            let group = self.geometry.add_group(Group {
                prims: vec![Primitive { shape, material }],
                accel: Accel::default(),
            });
            self.instance(group, xf);
        }
    }

    fn instance(&mut self, group: GroupId, xf: &Transform) {
        self.geometry.add_instance(group, *xf);
    }

    fn mesh_of(
        &mut self,
        obj: &Spanned<ObjectDesc>,
        smooth: Option<bool>,
    ) -> Result<MeshId, LoadError> {
        let o = obj.get_ref();
        let finish = |mut mesh: Mesh| {
            match smooth {
                Some(false) => mesh.normals.clear(),
                Some(true) if mesh.normals.is_empty() => mesh.compute_vertex_normals(),
                _ => {}
            }
            mesh
        };
        if let Some(file) = &o.file {
            for (name, present) in [
                ("positions", o.positions.is_some()),
                ("indices", o.indices.is_some()),
                ("normals", o.normals.is_some()),
                ("uvs", o.uvs.is_some()),
            ] {
                if present {
                    return Err(self.err(file.span(), format!("a mesh is either a `file` or inline data; found both `file` and `{name}`")));
                }
            }
            let path = self.base_dir.join(file.get_ref());
            let key = (path.clone(), smooth.unwrap_or(true));
            if let Some(&id) = self.mesh_cache.get(&key) {
                return Ok(id);
            }
            let name = path
                .file_name()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
                .unwrap_or_default();
            let loader: fn(&std::path::Path) -> Result<Mesh, LoadError> = if name.ends_with(".obj")
            {
                crate::obj::load_obj
            } else if name.ends_with(".ply") || name.ends_with(".ply.gz") {
                crate::ply::load_ply
            } else if name.ends_with(".off") || name.ends_with(".off.gz") {
                crate::ply::load_off
            } else {
                return Err(self.err(
                    file.span(),
                    format!(
                        "unsupported mesh format `{}`: expected `.obj`, `.ply`, `.ply.gz` or `.off`",
                        file.get_ref()
                    ),
                ));
            };
            if !path.is_file() {
                return Err(self.err(
                    file.span(),
                    format!(
                        "mesh file `{}` not found (looked for {})",
                        file.get_ref(),
                        path.display()
                    ),
                ));
            }
            let cannot_load = |e: LoadError| {
                self.err(
                    file.span(),
                    format!("cannot load mesh `{}`: {e}", file.get_ref()),
                )
            };
            let (mesh, mtl) = if name.ends_with(".obj") {
                let o = crate::obj::load_obj_mtl(&path).map_err(cannot_load)?;
                (o.mesh, Some((o.face_materials, o.materials, o.warnings)))
            } else {
                (loader(&path).map_err(cannot_load)?, None)
            };
            let id = self.geometry.add_mesh(finish(mesh));
            if let Some((faces, materials, warnings)) = mtl {
                self.warnings.extend(warnings);
                if !materials.is_empty() {
                    let first = self.material_list.len() as u32;
                    for m in &materials {
                        let (mut material, warnings) = m.to_material();
                        self.add_map_kd(m, &mut material)?;
                        self.warnings.extend(
                            warnings
                                .into_iter()
                                .map(|w| format!("{}: {w}", path.display())),
                        );
                        self.material_list.push(material);
                        let short = path.file_name().map_or_else(
                            || file.get_ref().clone(),
                            |n| n.to_string_lossy().into_owned(),
                        );
                        self.material_names.push(format!("{short}:{}", m.name));
                    }
                    let fallback = self.material_of(o)?;
                    let ids = faces
                        .iter()
                        .map(|&f| {
                            if f == crate::obj::ObjMesh::NO_MATERIAL {
                                fallback
                            } else {
                                MaterialId(first + f)
                            }
                        })
                        .collect();
                    self.face_materials.insert(id, ids);
                }
            }
            self.mesh_cache.insert(key, id);
            return Ok(id);
        }
        let positions = self.need(
            obj,
            &o.positions,
            "`file = \"...\"` or inline `positions` and `indices`",
        )?;
        let indices = self.need(
            obj,
            &o.indices,
            "`indices = [[i, j, k], ...]` with its `positions`",
        )?;
        let n = positions.len();
        let mut mesh = Mesh {
            positions: positions.iter().map(v).collect(),
            ..Default::default()
        };
        for (t, tri) in indices.iter().enumerate() {
            if tri.iter().any(|&i| i < 0 || i as usize >= n) {
                let span = o.indices.as_ref().map_or(o.kind.span(), Spanned::span);
                return Err(self.err(span, format!("triangle {t} has index out of range {tri:?}: expected indices from 0 to {}", n as i64 - 1)));
            }
            mesh.indices
                .push([tri[0] as u32, tri[1] as u32, tri[2] as u32]);
        }
        if let Some(ns) = &o.normals {
            if ns.get_ref().len() != n {
                return Err(self.err(
                    ns.span(),
                    format!(
                        "expected one normal per position ({n}), found {}",
                        ns.get_ref().len()
                    ),
                ));
            }
            mesh.normals = ns.get_ref().iter().map(v).collect();
        }
        if let Some(uvs) = &o.uvs {
            if uvs.get_ref().len() != n {
                return Err(self.err(
                    uvs.span(),
                    format!(
                        "expected one uv per position ({n}), found {}",
                        uvs.get_ref().len()
                    ),
                ));
            }
            mesh.uvs = uvs
                .get_ref()
                .iter()
                .map(|uv| [uv[0] as f32, uv[1] as f32])
                .collect();
        }
        if mesh.indices.is_empty() {
            return Err(self.err(
                o.kind.span(),
                "a mesh needs at least one triangle in `indices`",
            ));
        }
        Ok(self.geometry.add_mesh(finish(mesh)))
    }
}

fn fresnel(f: FresnelDesc) -> Fresnel {
    match f {
        FresnelDesc::None => Fresnel::None,
        FresnelDesc::Schlick => Fresnel::Schlick,
        FresnelDesc::Exact => Fresnel::Exact,
    }
}

fn specular(s: SpecularDesc) -> SpecularModel {
    match s {
        SpecularDesc::Phong => SpecularModel::Phong,
        SpecularDesc::Blinn => SpecularModel::Blinn,
    }
}

/// Builds the scene described by `desc`, read from `src` (the text of file `path`).
pub(crate) fn build(path: &Path, src: &str, desc: &SceneDesc) -> Result<LoadedScene, LoadError> {
    if *desc.version.get_ref() != 1 {
        return Err(LoadError::at(
            path,
            src,
            desc.version.span(),
            format!(
                "unsupported scene version {}: this whitted reads `version = 1`",
                desc.version.get_ref()
            ),
        ));
    }
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut b = Builder {
        path,
        src,
        base_dir,
        materials: BTreeMap::new(),
        material_list: Vec::new(),
        material_names: Vec::new(),
        geometry: Geometry::default(),
        mesh_cache: HashMap::new(),
        face_materials: HashMap::new(),
        warnings: Vec::new(),
        group_cache: HashMap::new(),
        loose_triangles: None,
        images: Vec::new(),
        image_cache: HashMap::new(),
        default_specular: desc.render.specular.map_or(SpecularModel::Phong, specular),
    };
    let config = b.build_config(&desc.render)?;
    let camera = b.build_camera(&desc.camera)?;
    for (name, m) in &desc.materials {
        let mat = b.build_material(m.get_ref()).map_err(|e| {
            // Material-level checks without a finer span point at the material's table.
            if e.location.is_none() {
                LoadError::at(
                    path,
                    src,
                    m.span(),
                    format!("material `{name}`: {}", e.message),
                )
            } else {
                e
            }
        })?;
        b.materials
            .insert(name.clone(), MaterialId(b.material_list.len() as u32));
        b.material_list.push(mat);
        b.material_names.push(name.clone());
    }
    let mut lights = Vec::new();
    for l in &desc.lights {
        lights.push(b.build_light(l)?);
    }
    for obj in &desc.objects {
        b.add_object(obj, &Transform::IDENTITY)?;
    }
    let background = desc.render.background.as_ref().map_or(Rgb::BLACK, rgb);
    let ambient = desc.render.ambient.as_ref().map_or(Rgb::BLACK, rgb);
    let environment = match &desc.environment {
        None => None,
        Some(e) => Some(b.build_environment(e.get_ref())?),
    };
    let material_names = b.material_names;
    let warnings = b.warnings;
    b.geometry.flatten_single_instances();
    let scene = Scene::with_images(
        b.geometry,
        b.material_list,
        b.images,
        lights,
        ambient,
        background,
        camera,
    )
    .map_err(|e| LoadError::file(path, format!("the scene is not renderable: {e}")))?;
    let mut scene = scene;
    if let Some(env) = environment {
        scene
            .set_environment(env)
            .map_err(|e| LoadError::file(path, format!("the scene is not renderable: {e}")))?;
    }
    Ok(LoadedScene {
        scene,
        config,
        material_names,
        warnings,
    })
}

impl Builder<'_> {
    /// `[environment]`: the picture (linear for EXR, sRGB-decoded otherwise), its turn and scale.
    fn build_environment(&mut self, e: &EnvironmentDesc) -> Result<Environment, LoadError> {
        let name = e.file.get_ref();
        let file = self.base_dir.join(name);
        let shown = file.display().to_string();
        let (path_ref, src, span) = (self.path, self.src, e.file.span());
        let image = self.image(&file, Encoding::Srgb, |msg| {
            LoadError::at(
                path_ref,
                src,
                span,
                format!("environment `{name}` ({shown}): {msg}"),
            )
        })?;
        let intensity = e.intensity.as_ref().map_or(Rgb::WHITE, rgb);
        if intensity.r < 0.0 || intensity.g < 0.0 || intensity.b < 0.0 {
            return Err(self.err(
                e.file.span(),
                "the environment's intensity must not be negative",
            ));
        }
        Ok(Environment {
            image,
            rotation: e
                .rotate
                .as_ref()
                .map_or(0.0, |r| (*r.get_ref() as f32).to_radians()),
            intensity,
        })
    }

    /// Puts an MTL material's `map_Kd` picture into its diffuse slot, `Kd` (and dissolve) as the
    /// tint; a missing or unreadable picture is an error at the `map_Kd` line of the MTL file.
    fn add_map_kd(
        &mut self,
        m: &crate::mtl::MtlMaterial,
        material: &mut Material,
    ) -> Result<(), LoadError> {
        let (Some(map), Some((mtl_path, at))) = (&m.map_kd, &m.map_kd_at) else {
            return Ok(());
        };
        let Texture::Constant(tint) = material.diffuse else {
            return Ok(());
        };
        if m.illum == Some(0) {
            self.warnings.push(format!(
                "{}:{}: material `{}`: `map_Kd {map}` ignored with illum 0, whose colour is emitted, not a texture slot",
                mtl_path.display(), at.line, m.name
            ));
            return Ok(());
        }
        let file = mtl_path.parent().unwrap_or(Path::new("")).join(map);
        let shown = file.display().to_string();
        let image = self.image(&file, Encoding::Srgb, |e| LoadError {
            path: mtl_path.clone(),
            location: Some(at.clone()),
            message: format!("texture `{map}` ({shown}): {e}"),
        })?;
        material.diffuse = Texture::Image(ImageTexture {
            image,
            wrap: Wrap::Repeat,
            filter: TexFilter::Trilinear,
            transform: UvTransform::IDENTITY,
            tint,
            mean: self.images[image.0 as usize].mean() * tint,
        });
        Ok(())
    }

    fn build_light(&self, l: &Spanned<LightDesc>) -> Result<Light, LoadError> {
        let span = l.span();
        let d = l.get_ref();
        let kind = d.kind.get_ref().as_str();
        let color = d.color.as_ref().map_or(Rgb::WHITE, rgb)
            * d.intensity.as_ref().map_or(1.0, |i| *i.get_ref() as f32);
        if !color.is_finite() || color.r < 0.0 || color.g < 0.0 || color.b < 0.0 {
            return Err(self.err(
                span,
                "a light's colour times intensity must be finite and not negative",
            ));
        }
        let need = |f: &Option<Spanned<V3>>, what: &str| -> Result<Vec3, LoadError> {
            f.as_ref()
                .map(|s| v(s.get_ref()))
                .ok_or_else(|| self.err(d.kind.span(), format!("a {kind} light needs {what}")))
        };
        let forbid = |present: bool, field: &str, at: Range<usize>| -> Result<(), LoadError> {
            if present {
                Err(self.err(at, format!("a {kind} light has no field `{field}`")))
            } else {
                Ok(())
            }
        };
        let attenuation = match &d.attenuation {
            None => Attenuation::NONE,
            Some(a) => {
                let [c, l, q] = a.get_ref().0;
                if c < 0.0 || l < 0.0 || q < 0.0 || c + l + q == 0.0 {
                    return Err(self.err(a.span(), "expected attenuation [constant, linear, quadratic], each ≥ 0 and not all 0"));
                }
                Attenuation {
                    constant: c,
                    linear: l,
                    quadratic: q,
                }
            }
        };
        let area_fields = d.corner.is_some()
            || d.edge_u.is_some()
            || d.edge_v.is_some()
            || d.normal.is_some()
            || d.radius.is_some()
            || d.samples.is_some()
            || d.visible.is_some();
        if !matches!(kind, "rect" | "disk" | "sphere") {
            forbid(
                area_fields,
                "corner, edge_u, edge_v, normal, radius, samples or visible (those are for rect, disk and sphere lights)",
                span.clone(),
            )?;
        }
        let unit = |f: &Option<Spanned<V3>>, what: &str| -> Result<Vec3, LoadError> {
            let dir = need(f, what)?;
            dir.try_normalize().ok_or_else(|| {
                self.err(
                    f.as_ref().map_or(span.clone(), Spanned::span),
                    "expected a non-zero direction",
                )
            })
        };
        match kind {
            "point" => {
                forbid(d.direction.is_some(), "direction", span.clone())?;
                forbid(
                    d.cone_angle.is_some() || d.falloff_angle.is_some(),
                    "cone_angle",
                    span.clone(),
                )?;
                Ok(Light::Point(PointLight {
                    position: need(&d.position, "`position`")?,
                    color,
                    attenuation,
                }))
            }
            "directional" => {
                forbid(d.position.is_some(), "position", span.clone())?;
                forbid(d.attenuation.is_some(), "attenuation", span.clone())?;
                forbid(
                    d.cone_angle.is_some() || d.falloff_angle.is_some(),
                    "cone_angle",
                    span.clone(),
                )?;
                Ok(Light::Directional(DirectionalLight {
                    direction: unit(&d.direction, "`direction`")?,
                    color,
                }))
            }
            "spot" => {
                let cone = d.cone_angle.as_ref().map_or(30.0, |c| *c.get_ref());
                if !(cone > 0.0 && cone <= 90.0) {
                    return Err(self.err(
                        d.cone_angle.as_ref().map_or(span.clone(), Spanned::span),
                        format!("expected a cone angle in (0, 90] degrees, found {cone}"),
                    ));
                }
                let falloff = d
                    .falloff_angle
                    .as_ref()
                    .map_or(cone * 0.75, |f| *f.get_ref());
                if !(falloff >= 0.0 && falloff <= cone) {
                    return Err(self.err(d.falloff_angle.as_ref().map_or(span.clone(), Spanned::span), format!("expected a falloff angle between 0 and the cone angle {cone}, found {falloff}")));
                }
                Ok(Light::Spot(SpotLight {
                    position: need(&d.position, "`position`")?,
                    direction: unit(&d.direction, "`direction`")?,
                    color,
                    attenuation,
                    cos_cone: (cone as f32).to_radians().cos(),
                    cos_falloff_start: (falloff as f32).to_radians().cos(),
                }))
            }
            "rect" | "disk" | "sphere" => {
                forbid(
                    d.cone_angle.is_some() || d.falloff_angle.is_some(),
                    "cone_angle",
                    span.clone(),
                )?;
                forbid(d.direction.is_some(), "direction", span.clone())?;
                let radius = || -> Result<f32, LoadError> {
                    let Some(r) = &d.radius else {
                        return Err(self.err(span.clone(), format!("a {kind} light needs `radius`")));
                    };
                    let v = *r.get_ref();
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(self.err(r.span(), format!("expected a positive radius, found {v}")));
                    }
                    Ok(v as f32)
                };
                let shape = match kind {
                    "rect" => {
                        forbid(d.position.is_some(), "position", span.clone())?;
                        let edge_u = need(&d.edge_u, "`edge_u`")?;
                        let edge_v = need(&d.edge_v, "`edge_v`")?;
                        if edge_u.cross(edge_v).length() == 0.0 {
                            let at = d.edge_v.as_ref().map_or(span.clone(), Spanned::span);
                            return Err(self.err(at, "the rectangle's edges are parallel or zero; expected two edges spanning a plane"));
                        }
                        AreaShape::Rect {
                            corner: need(&d.corner, "`corner`")?,
                            edge_u,
                            edge_v,
                        }
                    }
                    "disk" => AreaShape::Disk {
                        center: need(&d.position, "`position`")?,
                        normal: unit(&d.normal, "`normal`")?,
                        radius: radius()?,
                    },
                    _ => AreaShape::Sphere {
                        center: need(&d.position, "`position`")?,
                        radius: radius()?,
                    },
                };
                let max = light::area::MAX_AREA_LIGHT_SAMPLES as i64;
                let samples = match &d.samples {
                    None => 16,
                    Some(s) if (1..=max).contains(s.get_ref()) => *s.get_ref() as u32,
                    Some(s) => {
                        return Err(self.err(
                            s.span(),
                            format!("expected samples between 1 and {max}, found {}", s.get_ref()),
                        ))
                    }
                };
                Ok(Light::Area(AreaLight {
                    shape,
                    color,
                    attenuation,
                    samples,
                    visible: d.visible.unwrap_or(true),
                }))
            }
            other => Err(self.err(
                d.kind.span(),
                format!("unknown light type `{other}`, expected `point`, `directional`, `spot`, `rect`, `disk` or `sphere`"),
            )),
        }
    }
}
