//! The MIT 6.837 (Fall 2004) course scene format: `scene*.txt` files of whitespace-separated
//! tokens, as read by the course-supplied `scene_parser.C`.
//!
//! ```text
//! PerspectiveCamera { center 0 0 10  direction 0 0 -1  up 0 1 0  angle 30 }
//! Lights { numLights 1  DirectionalLight { direction -0.5 -0.5 -1  color 0.8 0.8 0.8 } }
//! Background { color 0.2 0 0.6  ambientLight 0.1 0.1 0.1 }
//! Materials { numMaterials 1  PhongMaterial { diffuseColor 1 0 0  specularColor 1 1 1  exponent 20 } }
//! Group { numObjects 1  MaterialIndex 0  Sphere { center 0 0 0  radius 1 } }
//! ```
//!
//! The grammar, defaults and quirks are the course's (the suite's `FORMAT.md` §2):
//! - fields of cameras, lights, shapes and procedural materials come in the course's fixed order;
//!   `Background` and `PhongMaterial` fields in any order;
//! - `Background` colour defaults to grey 0.5, ambient to black; with no lights at all the ambient
//!   light is forced to white, which makes assignment 1's scenes flat-coloured;
//! - `PhongMaterial` (alias `Material`) defaults to white diffuse, exponent 1, no specular,
//!   reflection or transparency, index 1; its highlight is the course's ungated Blinn lobe
//!   ([`SpecularModel::BlinnUngated`]);
//! - `Checkerboard`, `Noise`, `Marble` and `Wood` blend two materials listed *before* them
//!   ([`MaterialMix`]), optionally through a world-to-texture `Transform`;
//! - `MaterialIndex k` sets the current material for everything parsed after it, ignoring
//!   nesting, and does not count toward `numObjects`;
//! - transform ops multiply on the right (`M = M·op`, so the first op listed acts last), except
//!   `Matrix { 16 numbers, row by row }`, which multiplies on the left;
//! - `TriangleMesh { obj_file name.obj }` is read with the course's reader (only `v x y z` and
//!   triangular `f i j k` lines, 1-based), resolved next to the scene file.
//!
//! Every error names the file, line and column and what was expected there ([`LoadError`]).

use crate::build::LoadedScene;
use crate::error::LoadError;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use whitted_core::*;

/// Side of the image a course scene renders at through `whitted render` when no size is given
/// (the course's own command line always gives `-size`).
pub const DEFAULT_IMAGE_SIDE: u32 = 400;

/// Largest count accepted for `numLights`, `numMaterials`, `numObjects`, so that a typo cannot
/// make the parser reserve gigabytes.
const MAX_COUNT: i64 = 1 << 24;

/// One whitespace-separated token and where it is.
#[derive(Clone, Copy, Debug)]
struct Token<'s> {
    text: &'s str,
    span: (usize, usize),
}

/// The course file as a token stream with positions.
struct Parser<'s> {
    path: &'s Path,
    src: &'s str,
    tokens: Vec<Token<'s>>,
    pos: usize,
}

fn tokenize(src: &str) -> Vec<Token<'_>> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in src.char_indices() {
        if c.is_whitespace() {
            if let Some(s) = start.take() {
                out.push(Token {
                    text: &src[s..i],
                    span: (s, i),
                });
            }
        } else if start.is_none() {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        out.push(Token {
            text: &src[s..],
            span: (s, src.len()),
        });
    }
    out
}

impl<'s> Parser<'s> {
    fn err_span(&self, span: Range<usize>, msg: impl Into<String>) -> LoadError {
        LoadError::at(self.path, self.src, span, msg)
    }

    fn err_at(&self, t: &Token, msg: impl Into<String>) -> LoadError {
        self.err_span(t.span.0..t.span.1, msg)
    }

    /// An error at the end of the file.
    fn err_eof(&self, expected: &str) -> LoadError {
        let end = self.src.trim_end().len();
        self.err_span(
            end..end,
            format!("unexpected end of file; expected {expected}"),
        )
    }

    fn peek(&self) -> Option<Token<'s>> {
        self.tokens.get(self.pos).copied()
    }

    fn next(&mut self, expected: &str) -> Result<Token<'s>, LoadError> {
        let t = self.peek().ok_or_else(|| self.err_eof(expected))?;
        self.pos += 1;
        Ok(t)
    }

    fn expect(&mut self, word: &str, context: &str) -> Result<Token<'s>, LoadError> {
        let t = self.next(&format!("`{word}` {context}"))?;
        if t.text != word {
            return Err(self.err_at(
                &t,
                format!("expected `{word}` {context}, found `{}`", t.text),
            ));
        }
        Ok(t)
    }

    fn open(&mut self, block: &str) -> Result<(), LoadError> {
        self.expect("{", &format!("to open the {block} block"))
            .map(|_| ())
    }

    fn close(&mut self, block: &str) -> Result<(), LoadError> {
        self.expect("}", &format!("to close the {block} block"))
            .map(|_| ())
    }

    fn float(&mut self, what: &str) -> Result<f32, LoadError> {
        let t = self.next(&format!("a number ({what})"))?;
        match t.text.parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.err_at(
                &t,
                format!("expected a number ({what}), found `{}`", t.text),
            )),
        }
    }

    fn int(&mut self, what: &str) -> Result<(i64, Token<'s>), LoadError> {
        let t = self.next(&format!("an integer ({what})"))?;
        match t.text.parse::<i64>() {
            Ok(x) => Ok((x, t)),
            Err(_) => Err(self.err_at(
                &t,
                format!("expected an integer ({what}), found `{}`", t.text),
            )),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize, LoadError> {
        let (n, t) = self.int(what)?;
        if !(0..=MAX_COUNT).contains(&n) {
            return Err(self.err_at(
                &t,
                format!("expected a count between 0 and {MAX_COUNT} ({what}), found {n}"),
            ));
        }
        Ok(n as usize)
    }

    fn v3(&mut self, what: &str) -> Result<Vec3, LoadError> {
        Ok(Vec3::new(
            self.float(&format!("x of {what}"))?,
            self.float(&format!("y of {what}"))?,
            self.float(&format!("z of {what}"))?,
        ))
    }

    fn rgb(&mut self, what: &str) -> Result<Rgb, LoadError> {
        Ok(Rgb::new(
            self.float(&format!("red of {what}"))?,
            self.float(&format!("green of {what}"))?,
            self.float(&format!("blue of {what}"))?,
        ))
    }

    /// `keyword v3`, the keyword checked.
    fn field_v3(&mut self, keyword: &str, block: &str) -> Result<Vec3, LoadError> {
        self.expect(keyword, &format!("in the {block} block"))?;
        self.v3(keyword)
    }

    fn field_f(&mut self, keyword: &str, block: &str) -> Result<f32, LoadError> {
        self.expect(keyword, &format!("in the {block} block"))?;
        self.float(keyword)
    }
}

/// One transform op, or `None` if `word` does not name one.
fn is_transform_op(word: &str) -> bool {
    matches!(
        word,
        "Scale"
            | "UniformScale"
            | "Translate"
            | "XRotate"
            | "YRotate"
            | "ZRotate"
            | "Rotate"
            | "Matrix"
    )
}

const TRANSFORM_OPS: &str =
    "Scale, UniformScale, Translate, XRotate, YRotate, ZRotate, Rotate, Matrix";
const OBJECTS: &str = "Group, Sphere, Plane, Triangle, TriangleMesh, Transform";
const TOP_LEVEL: &str =
    "OrthographicCamera, PerspectiveCamera, Background, Lights, Materials, Group";

/// A material as parsed, before procedural ones are resolved.
struct ParsedMaterials {
    list: Vec<Material>,
    /// Where each was defined, for errors about using them.
    spans: Vec<Range<usize>>,
}

/// What the objects of the scene are added to.
struct Builder<'s, 'p> {
    p: &'p mut Parser<'s>,
    base_dir: PathBuf,
    materials: ParsedMaterials,
    geometry: Geometry,
    /// The material named by the last `MaterialIndex`, and where.
    current_material: Option<(u32, Range<usize>)>,
    /// One group per distinct composed transform, holding the shapes placed by it.
    transformed_groups: Vec<(Transform, GroupId)>,
    /// Shapes of the current transform scope: index into `transformed_groups`, or `None` at the
    /// top level (identity).
    scope: Option<usize>,
    loose_triangles: Option<MeshId>,
    meshes: HashMap<PathBuf, MeshId>,
    mesh_groups: HashMap<(u32, u32), GroupId>,
}

/// Loads the course scene at `path`.
pub fn load_file(path: &Path) -> Result<LoadedScene, LoadError> {
    let src = crate::read_text(path, "a course scene file (.txt)")?;
    load_str(&src, path)
}

/// Loads a course scene from its text `src`; `path` names it in errors and anchors mesh files.
pub fn load_str(src: &str, path: &Path) -> Result<LoadedScene, LoadError> {
    let mut p = Parser {
        path,
        src,
        tokens: tokenize(src),
        pos: 0,
    };
    let mut camera = None;
    let mut background = Rgb::splat(0.5);
    let mut ambient = Rgb::BLACK;
    let mut lights: Option<Vec<Light>> = None;
    let mut materials = ParsedMaterials {
        list: Vec::new(),
        spans: Vec::new(),
    };
    let mut root: Option<(Geometry, Option<Range<usize>>)> = None;
    while let Some(t) = p.peek() {
        p.pos += 1;
        match t.text {
            "OrthographicCamera" | "PerspectiveCamera" => {
                camera = Some(parse_camera(&mut p, &t)?);
            }
            "Background" => parse_background(&mut p, &mut background, &mut ambient)?,
            "Lights" => lights = Some(parse_lights(&mut p)?),
            "Materials" => materials = parse_materials(&mut p)?,
            "Group" => {
                if root.is_some() {
                    return Err(p.err_at(
                        &t,
                        "a second top-level Group; the scene has exactly one root Group",
                    ));
                }
                let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
                let mut b = Builder {
                    p: &mut p,
                    base_dir,
                    materials,
                    geometry: Geometry::default(),
                    current_material: None,
                    transformed_groups: Vec::new(),
                    scope: None,
                    loose_triangles: None,
                    meshes: HashMap::new(),
                    mesh_groups: HashMap::new(),
                };
                b.group()?;
                b.finish_instances();
                materials = b.materials;
                let first_use = b.current_material.map(|(_, s)| s);
                root = Some((b.geometry, first_use));
            }
            other => {
                return Err(p.err_at(
                    &t,
                    format!(
                        "unknown keyword `{other}` at the top level; expected one of: {TOP_LEVEL}"
                    ),
                ))
            }
        }
    }
    let camera = camera.ok_or_else(|| {
        LoadError::file(
            path,
            "the scene has no camera; expected an OrthographicCamera or PerspectiveCamera block",
        )
    })?;
    let (mut geometry, _) = root.ok_or_else(|| {
        LoadError::file(
            path,
            "the scene has no Group; expected a top-level `Group { numObjects N ... }`",
        )
    })?;
    let lights = lights.unwrap_or_default();
    if lights.is_empty() {
        // The course parser's rule: a scene without lights is lit by white ambient light only.
        ambient = Rgb::WHITE;
    }
    let mut material_list = materials.list;
    if material_list.is_empty() {
        // Objects without any material still need one to refer to.
        material_list.push(course_material());
    }
    let material_names = (0..material_list.len()).map(|i| i.to_string()).collect();
    // As for TOML scenes: a mesh under one transform is traced in world space.
    geometry.flatten_single_instances();
    let scene = Scene::new(geometry, material_list, lights, ambient, background, camera)
        .map_err(|e| LoadError::file(path, format!("the scene is not renderable: {e}")))?;
    let config = RenderConfig {
        width: DEFAULT_IMAGE_SIDE,
        height: DEFAULT_IMAGE_SIDE,
        ..RenderConfig::default()
    };
    Ok(LoadedScene {
        scene,
        config,
        material_names,
        warnings: Vec::new(),
    })
}

fn parse_camera(p: &mut Parser, kind: &Token) -> Result<Camera, LoadError> {
    let block = kind.text;
    p.open(block)?;
    let center = p.field_v3("center", block)?;
    let dir_tok = p.peek();
    let direction = p.field_v3("direction", block)?;
    let up = p.field_v3("up", block)?;
    let frame = CameraFrame::new(center, direction, up).ok_or_else(|| {
        let t = dir_tok.unwrap_or(*kind);
        p.err_at(
            &t,
            "the camera direction is zero or parallel to `up`; expected them to span a plane",
        )
    })?;
    let camera = if block == "OrthographicCamera" {
        let t = p.peek();
        let size = p.field_f("size", block)?;
        if size <= 0.0 {
            return Err(p.err_at(
                &t.unwrap_or(*kind),
                format!("expected a positive size, found {size}"),
            ));
        }
        Camera::Orthographic { frame, size }
    } else {
        let t = p.peek();
        let angle = p.field_f("angle", block)?;
        if !(angle > 0.0 && angle < 180.0) {
            return Err(p.err_at(
                &t.unwrap_or(*kind),
                format!(
                    "expected a field of view strictly between 0 and 180 degrees, found {angle}"
                ),
            ));
        }
        Camera::perspective(frame, angle)
    };
    p.close(block)?;
    Ok(camera)
}

fn parse_background(p: &mut Parser, color: &mut Rgb, ambient: &mut Rgb) -> Result<(), LoadError> {
    p.open("Background")?;
    loop {
        let t = p.next("`color`, `ambientLight` or `}` in the Background block")?;
        match t.text {
            "color" => *color = p.rgb("the background color")?,
            "ambientLight" => *ambient = p.rgb("the ambient light")?,
            "}" => return Ok(()),
            other => {
                return Err(p.err_at(
                    &t,
                    format!("unknown field `{other}` in the Background block; expected `color`, `ambientLight` or `}}`"),
                ))
            }
        }
    }
}

fn parse_lights(p: &mut Parser) -> Result<Vec<Light>, LoadError> {
    p.open("Lights")?;
    p.expect("numLights", "at the start of the Lights block")?;
    let n = p.count("numLights")?;
    let mut lights = Vec::with_capacity(n.min(1024));
    for i in 0..n {
        let t = p.next(&format!("light {} of numLights {n}", i + 1))?;
        let light = match t.text {
            "DirectionalLight" => {
                p.open("DirectionalLight")?;
                let dt = p.peek();
                let direction = p.field_v3("direction", "DirectionalLight")?;
                let color = p.field_v3("color", "DirectionalLight")?;
                p.close("DirectionalLight")?;
                let direction = direction.try_normalize().ok_or_else(|| {
                    p.err_at(&dt.unwrap_or(t), "expected a non-zero light direction")
                })?;
                Light::Directional(DirectionalLight {
                    direction,
                    color: Rgb::new(color.x, color.y, color.z),
                })
            }
            "PointLight" => {
                p.open("PointLight")?;
                let position = p.field_v3("position", "PointLight")?;
                let color = p.field_v3("color", "PointLight")?;
                let mut attenuation = Attenuation::NONE;
                if p.peek().is_some_and(|t| t.text == "attenuation") {
                    p.pos += 1;
                    attenuation = Attenuation {
                        constant: p.float("constant attenuation")?,
                        linear: p.float("linear attenuation")?,
                        quadratic: p.float("quadratic attenuation")?,
                    };
                }
                p.close("PointLight")?;
                Light::Point(PointLight {
                    position,
                    color: Rgb::new(color.x, color.y, color.z),
                    attenuation,
                })
            }
            "}" => {
                return Err(p.err_at(
                    &t,
                    format!("the Lights block ends after {i} lights, but numLights is {n}"),
                ))
            }
            other => {
                return Err(p.err_at(
                    &t,
                    format!("unknown light `{other}`; expected DirectionalLight or PointLight"),
                ))
            }
        };
        lights.push(light);
    }
    let t = p.next("`}` to close the Lights block")?;
    if t.text != "}" {
        return Err(p.err_at(
            &t,
            format!(
                "expected `}}` to close the Lights block after numLights {n} lights, found `{}`",
                t.text
            ),
        ));
    }
    Ok(lights)
}

/// The course's `PhongMaterial` defaults.
fn course_material() -> Material {
    Material {
        diffuse: Texture::Constant(Rgb::WHITE),
        specular_model: SpecularModel::BlinnUngated,
        ..Material::matte(Rgb::WHITE)
    }
}

fn parse_materials(p: &mut Parser) -> Result<ParsedMaterials, LoadError> {
    p.open("Materials")?;
    p.expect("numMaterials", "at the start of the Materials block")?;
    let n = p.count("numMaterials")?;
    let mut out = ParsedMaterials {
        list: Vec::with_capacity(n.min(1024)),
        spans: Vec::new(),
    };
    for i in 0..n {
        let t = p.next(&format!("material {i} of numMaterials {n}"))?;
        let material = match t.text {
            "Material" | "PhongMaterial" => parse_phong(p, t.text)?,
            "Checkerboard" | "Noise" | "Marble" | "Wood" => parse_procedural(p, &t, i)?,
            "}" => {
                return Err(p.err_at(
                    &t,
                    format!("the Materials block ends after {i} materials, but numMaterials is {n}"),
                ))
            }
            other => {
                return Err(p.err_at(
                    &t,
                    format!("unknown material `{other}`; expected PhongMaterial, Material, Checkerboard, Noise, Marble or Wood"),
                ))
            }
        };
        out.list.push(material);
        out.spans.push(t.span.0..t.span.1);
    }
    let t = p.next("`}` to close the Materials block")?;
    if t.text != "}" {
        return Err(p.err_at(
            &t,
            format!("expected `}}` to close the Materials block after numMaterials {n} materials, found `{}`", t.text),
        ));
    }
    Ok(out)
}

fn parse_phong(p: &mut Parser, block: &str) -> Result<Material, LoadError> {
    p.open(block)?;
    let mut m = course_material();
    loop {
        let t = p.next(&format!("a field or `}}` in the {block} block"))?;
        match t.text {
            "diffuseColor" => m.diffuse = Texture::Constant(p.rgb("diffuseColor")?),
            "specularColor" => m.specular = p.rgb("specularColor")?,
            "exponent" => {
                m.shininess = p.float("exponent")?;
                if m.shininess < 0.0 {
                    return Err(p.err_at(&t, "expected an exponent ≥ 0"));
                }
            }
            "reflectiveColor" => m.reflective = p.rgb("reflectiveColor")?,
            "transparentColor" => m.transparent = p.rgb("transparentColor")?,
            "indexOfRefraction" => {
                m.ior = p.float("indexOfRefraction")?;
                if m.ior <= 0.0 {
                    return Err(p.err_at(&t, "expected a positive indexOfRefraction"));
                }
            }
            "}" => return Ok(m),
            other => {
                return Err(p.err_at(
                    &t,
                    format!("unknown field `{other}` in the {block} block; expected diffuseColor, specularColor, exponent, reflectiveColor, transparentColor, indexOfRefraction or `}}`"),
                ))
            }
        }
    }
}

fn parse_procedural(p: &mut Parser, kind: &Token, own_index: usize) -> Result<Material, LoadError> {
    let block = kind.text;
    p.open(block)?;
    let mut texture_from_world = Transform::IDENTITY;
    if p.peek().is_some_and(|t| t.text == "Transform") {
        p.pos += 1;
        p.open("Transform")?;
        let mut world_from_texture = Transform::IDENTITY;
        while p.peek().is_some_and(|t| is_transform_op(t.text)) {
            world_from_texture = transform_op(p, world_from_texture)?;
        }
        p.close("Transform")?;
        // The block maps world points to texture space, as the course applies it to hit points.
        texture_from_world = world_from_texture;
    }
    let index = |p: &mut Parser| -> Result<MaterialId, LoadError> {
        p.expect("materialIndex", &format!("in the {block} block"))?;
        let (i, t) = p.int("materialIndex")?;
        if i < 0 || i as usize >= own_index {
            return Err(p.err_at(
                &t,
                format!(
                    "materialIndex {i} must name a material defined before this {block} (0 to {})",
                    own_index as i64 - 1
                ),
            ));
        }
        Ok(MaterialId(i as u32))
    };
    let a = index(p)?;
    let b = index(p)?;
    let octaves = |p: &mut Parser| -> Result<u32, LoadError> {
        p.expect("octaves", &format!("in the {block} block"))?;
        let (o, t) = p.int("octaves")?;
        if !(0..=32).contains(&o) {
            return Err(p.err_at(&t, format!("expected between 0 and 32 octaves, found {o}")));
        }
        Ok(o as u32)
    };
    let pattern = match block {
        "Checkerboard" => SolidPattern::Checkerboard,
        "Noise" => SolidPattern::Noise {
            octaves: octaves(p)?,
        },
        _ => {
            let octaves = octaves(p)?;
            let frequency = p.field_f("frequency", block)?;
            let amplitude = p.field_f("amplitude", block)?;
            // The course's Wood is its Marble formula: straight stripes along texture-space x,
            // not rings (the suite's logo scene, output7_04a, differs in 49% of pixels with
            // rings and in 0.05% with stripes; docs/mit6837.md). The scene's Transform turns
            // the stripes into the grain.
            SolidPattern::Marble {
                octaves,
                frequency,
                amplitude,
            }
        }
    };
    p.close(block)?;
    // The course's Marble and Wood give the *first* material the weight (1 + sin(...)) / 2;
    // the pattern's factor selects the second, so the two swap places here. The suite's logo
    // scene (consensus rows output6_18a, output7_04a) tells the two apart: 59% of pixels differ
    // with the first material weighted by (1 − sin(...)) / 2, 0.05% as here (docs/mit6837.md).
    let (a, b) = match pattern {
        SolidPattern::Marble { .. } => (b, a),
        _ => (a, b),
    };
    Ok(Material::mixed(MaterialMix {
        pattern,
        texture_from_world,
        a,
        b,
        shading_only: true,
    }))
}

/// Reads one transform op (its keyword is next) and returns `m` combined with it the course's
/// way.
fn transform_op(p: &mut Parser, m: Transform) -> Result<Transform, LoadError> {
    let t = p.next(TRANSFORM_OPS)?;
    let singular = |p: &Parser| {
        p.err_at(
            &t,
            format!("this {} is singular (a zero scale, a zero axis or a non-invertible matrix); expected an invertible transform", t.text),
        )
    };
    let op = match t.text {
        "Scale" => Transform::scale(p.v3("Scale")?),
        "UniformScale" => Transform::scale(Vec3::splat(p.float("UniformScale")?)),
        "Translate" => Some(Transform::translate(p.v3("Translate")?)),
        "XRotate" => Transform::rotate(Vec3::X, p.float("XRotate degrees")?),
        "YRotate" => Transform::rotate(Vec3::Y, p.float("YRotate degrees")?),
        "ZRotate" => Transform::rotate(Vec3::Z, p.float("ZRotate degrees")?),
        "Rotate" => {
            p.open("Rotate")?;
            let axis = p.v3("the Rotate axis")?;
            let degrees = p.float("Rotate degrees")?;
            p.close("Rotate")?;
            Transform::rotate(axis, degrees)
        }
        "Matrix" => {
            p.open("Matrix")?;
            let mut rows = [0.0f32; 16];
            for (k, x) in rows.iter_mut().enumerate() {
                *x = p.float(&format!("matrix entry {} of 16", k + 1))?;
            }
            p.close("Matrix")?;
            // The course multiplies a file matrix on the left, unlike every other op.
            let file = Transform::from_row_major(rows).ok_or_else(|| singular(p))?;
            return Ok(file.then_after(&m));
        }
        other => {
            return Err(p.err_at(
                &t,
                format!("unknown transform op `{other}`; expected one of: {TRANSFORM_OPS}"),
            ))
        }
    };
    let op = op.ok_or_else(|| singular(p))?;
    // M = M · op: the op acts on the object before everything already in M.
    Ok(m.then_after(&op))
}

impl Builder<'_, '_> {
    fn material(&self, at: &Token) -> Result<MaterialId, LoadError> {
        match &self.current_material {
            Some((i, _)) => Ok(MaterialId(*i)),
            None if self.materials.list.is_empty() => Ok(MaterialId(0)),
            None => Err(self.p.err_at(
                at,
                "this object comes before any `MaterialIndex`; expected `MaterialIndex k` first",
            )),
        }
    }

    fn transform(&self) -> Transform {
        self.scope
            .map_or(Transform::IDENTITY, |i| self.transformed_groups[i].0)
    }

    /// Adds a shape in the current transform scope.
    fn add(&mut self, shape: Shape, material: MaterialId) {
        let prim = Primitive { shape, material };
        match self.scope {
            None => self.geometry.root.prims.push(prim),
            Some(i) => {
                let g = self.transformed_groups[i].1;
                self.geometry.groups[g.0 as usize].prims.push(prim);
            }
        }
    }

    /// `Group { numObjects N { MaterialIndex k | object } }`, the keyword already read.
    fn group(&mut self) -> Result<(), LoadError> {
        self.p.open("Group")?;
        self.p
            .expect("numObjects", "at the start of the Group block")?;
        let n = self.p.count("numObjects")?;
        let mut count = 0;
        while count < n {
            let t = self
                .p
                .next(&format!("object {} of numObjects {n}", count + 1))?;
            match t.text {
                "MaterialIndex" => {
                    let (i, it) = self.p.int("MaterialIndex")?;
                    let n_materials = self.materials.list.len() as i64;
                    if i < 0 || i >= n_materials {
                        return Err(self.p.err_at(
                            &it,
                            format!("MaterialIndex {i} does not exist; the Materials block defines {n_materials} (0 to {})", n_materials - 1),
                        ));
                    }
                    self.current_material = Some((i as u32, it.span.0..it.span.1));
                }
                "}" => {
                    return Err(self.p.err_at(
                        &t,
                        format!("the Group ends after {count} objects, but numObjects is {n}"),
                    ))
                }
                _ => {
                    self.object(&t)?;
                    count += 1;
                }
            }
        }
        let t = self.p.next("`}` to close the Group block")?;
        if t.text != "}" {
            return Err(self.p.err_at(
                &t,
                format!(
                    "expected `}}` to close the Group after numObjects {n} objects, found `{}`",
                    t.text
                ),
            ));
        }
        Ok(())
    }

    fn object(&mut self, t: &Token) -> Result<(), LoadError> {
        match t.text {
            "Group" => self.group(),
            "Sphere" => {
                self.p.open("Sphere")?;
                let center = self.p.field_v3("center", "Sphere")?;
                let rt = self.p.peek();
                let radius = self.p.field_f("radius", "Sphere")?;
                self.p.close("Sphere")?;
                if radius <= 0.0 {
                    return Err(self.p.err_at(
                        &rt.unwrap_or(*t),
                        format!("expected a positive radius, found {radius}"),
                    ));
                }
                let material = self.material(t)?;
                self.add(Shape::Sphere(Sphere { center, radius }), material);
                Ok(())
            }
            "Plane" => {
                self.p.open("Plane")?;
                let nt = self.p.peek();
                let normal = self.p.field_v3("normal", "Plane")?;
                let offset = self.p.field_f("offset", "Plane")?;
                self.p.close("Plane")?;
                let n = normal.try_normalize().ok_or_else(|| {
                    self.p
                        .err_at(&nt.unwrap_or(*t), "expected a non-zero plane normal")
                })?;
                let material = self.material(t)?;
                // A plane stays a plane under an affine map, so it is placed in world space.
                let xf = self.transform();
                let plane = Plane::new(xf.point(n * offset), xf.normal(n));
                self.geometry.root.prims.push(Primitive {
                    shape: Shape::Plane(plane),
                    material,
                });
                Ok(())
            }
            "Triangle" => {
                self.p.open("Triangle")?;
                let a = self.p.field_v3("vertex0", "Triangle")?;
                let b = self.p.field_v3("vertex1", "Triangle")?;
                let c = self.p.field_v3("vertex2", "Triangle")?;
                self.p.close("Triangle")?;
                let material = self.material(t)?;
                let id = *self.loose_triangles.get_or_insert_with(|| {
                    self.geometry.meshes.push(Mesh::default());
                    MeshId(self.geometry.meshes.len() as u32 - 1)
                });
                let mesh = &mut self.geometry.meshes[id.0 as usize];
                let base = mesh.positions.len() as u32;
                mesh.positions.extend([a, b, c]);
                mesh.indices.push([base, base + 1, base + 2]);
                let index = mesh.indices.len() as u32 - 1;
                self.add(Shape::Triangle(Triangle { mesh: id, index }), material);
                Ok(())
            }
            "TriangleMesh" => {
                self.p.open("TriangleMesh")?;
                self.p.expect("obj_file", "in the TriangleMesh block")?;
                let ft = self.p.next("a mesh file name (.obj)")?;
                self.p.close("TriangleMesh")?;
                let material = self.material(t)?;
                let mesh = self.mesh(&ft)?;
                let group = match self.mesh_groups.get(&(mesh.0, material.0)) {
                    Some(&g) => g,
                    None => {
                        let prims = vec![Primitive {
                            shape: Shape::Mesh(MeshShape {
                                mesh,
                                face_materials: false,
                            }),
                            material,
                        }];
                        let g = self.geometry.add_group(Group {
                            prims,
                            accel: Accel::default(),
                        });
                        self.mesh_groups.insert((mesh.0, material.0), g);
                        g
                    }
                };
                let xf = self.transform();
                self.instance(group, xf);
                Ok(())
            }
            "Transform" => {
                self.p.open("Transform")?;
                let mut m = self.transform();
                while self.p.peek().is_some_and(|t| is_transform_op(t.text)) {
                    m = transform_op(self.p, m)?;
                }
                let inner = self.p.next(&format!(
                    "a transform op ({TRANSFORM_OPS}) or the transformed object ({OBJECTS})"
                ))?;
                let outer_scope = self.scope;
                let g = self.geometry.add_group(Group::default());
                self.transformed_groups.push((m, g));
                self.scope = Some(self.transformed_groups.len() - 1);
                let result = self.object(&inner);
                self.scope = outer_scope;
                result?;
                self.p.close("Transform")
            }
            "MaterialIndex" => Err(self.p.err_at(
                t,
                "a Transform holds one object; put `MaterialIndex` in a Group",
            )),
            other => Err(self.p.err_at(
                t,
                format!("unknown object `{other}`; expected one of: {OBJECTS}"),
            )),
        }
    }

    fn mesh(&mut self, file: &Token) -> Result<MeshId, LoadError> {
        let name = file.text;
        if !name.to_ascii_lowercase().ends_with(".obj") {
            return Err(self.p.err_at(
                file,
                format!("mesh file `{name}` must be a Wavefront `.obj` file"),
            ));
        }
        let path = self.base_dir.join(name);
        if let Some(&id) = self.meshes.get(&path) {
            return Ok(id);
        }
        if !path.is_file() {
            return Err(self.p.err_at(
                file,
                format!(
                    "mesh file `{name}` not found (looked for {})",
                    path.display()
                ),
            ));
        }
        let mesh = load_course_obj(&path).map_err(|e| {
            let place = match &e.location {
                Some(l) => format!("{}:{}:{}: ", e.path.display(), l.line, l.column),
                None => format!("{}: ", e.path.display()),
            };
            self.p.err_at(
                file,
                format!("cannot load mesh `{name}`: {place}{}", e.message),
            )
        })?;
        let id = self.geometry.add_mesh(mesh);
        self.meshes.insert(path, id);
        Ok(id)
    }

    fn instance(&mut self, group: GroupId, xf: Transform) {
        self.geometry.add_instance(group, xf);
    }

    /// Turns each non-empty transform scope into an instance of its group; empty groups stay
    /// unused (an instance of nothing would only cost time).
    fn finish_instances(&mut self) {
        let scopes = std::mem::take(&mut self.transformed_groups);
        for (xf, g) in scopes {
            if !self.geometry.groups[g.0 as usize].prims.is_empty() {
                self.instance(g, xf);
            }
        }
    }
}

/// Reads an `.obj` file the way the course's reader does: `v x y z` and `f i j k` lines (1-based,
/// triangles only); every other line is skipped.
pub fn load_course_obj(path: &Path) -> Result<Mesh, LoadError> {
    let src = crate::read_text(path, "a Wavefront mesh file (.obj)")?;
    let mut mesh = Mesh::default();
    let mut faces: Vec<([i64; 3], Range<usize>)> = Vec::new();
    let mut offset = 0;
    for line in src.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let body = line.trim_end();
        let kind = if body.starts_with("v ") || body.starts_with("v\t") {
            'v'
        } else if body.starts_with("f ") || body.starts_with("f\t") {
            'f'
        } else {
            continue;
        };
        let fields: Vec<Token> = tokenize(&body[1..])
            .into_iter()
            .map(|t| Token {
                text: t.text,
                span: (start + 1 + t.span.0, start + 1 + t.span.1),
            })
            .collect();
        let line_span = start..start + body.len();
        if fields.len() != 3 {
            let what = if kind == 'v' {
                "a vertex needs exactly 3 coordinates (`v x y z`)"
            } else {
                "a face needs exactly 3 vertex indices (`f i j k`; the course reads triangles only)"
            };
            return Err(LoadError::at(
                path,
                &src,
                line_span,
                format!("{what}, found {}", fields.len()),
            ));
        }
        if kind == 'v' {
            let mut xyz = [0.0f32; 3];
            for (x, f) in xyz.iter_mut().zip(&fields) {
                *x = match f.text.parse::<f32>() {
                    Ok(v) if v.is_finite() => v,
                    _ => {
                        return Err(LoadError::at(
                            path,
                            &src,
                            f.span.0..f.span.1,
                            format!("expected a number (vertex coordinate), found `{}`", f.text),
                        ))
                    }
                };
            }
            mesh.positions.push(Vec3::from_array(xyz));
        } else {
            let mut ijk = [0i64; 3];
            for (x, f) in ijk.iter_mut().zip(&fields) {
                *x = f.text.parse::<i64>().map_err(|_| {
                    LoadError::at(
                        path,
                        &src,
                        f.span.0..f.span.1,
                        format!("expected a whole vertex index, found `{}`", f.text),
                    )
                })?;
            }
            faces.push((ijk, line_span));
        }
    }
    let n = mesh.positions.len() as i64;
    for (ijk, span) in faces {
        if ijk.iter().any(|&i| i < 1 || i > n) {
            return Err(LoadError::at(
                path,
                &src,
                span,
                format!("face {ijk:?} refers to a vertex that does not exist; expected indices from 1 to {n}"),
            ));
        }
        mesh.indices
            .push([ijk[0] as u32 - 1, ijk[1] as u32 - 1, ijk[2] as u32 - 1]);
    }
    if mesh.indices.is_empty() {
        return Err(LoadError::file(
            path,
            "the mesh has no faces (`f i j k` lines)",
        ));
    }
    Ok(mesh)
}
