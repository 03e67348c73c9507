//! Wavefront OBJ meshes, read with `tobj`.
//!
//! Polygons are triangulated and all groups of the file merged into one mesh with one index per
//! vertex (positions, normals and texture coordinates deduplicated together). The MTL libraries
//! the file names (`mtllib`) are read with [`crate::mtl`], and each triangle remembers the
//! material its face was given with `usemtl`.

use crate::error::{LoadError, Location};
use crate::mtl::MtlMaterial;
use std::cell::RefCell;
use std::path::Path;
use whitted_core::shape::MeshError;
use whitted_core::{Mesh, Vec3};

mod locate;

/// An OBJ mesh with the materials of its MTL libraries.
#[derive(Clone, Debug, Default)]
pub struct ObjMesh {
    /// The triangles.
    pub mesh: Mesh,
    /// Per triangle, an index into `materials`, or [`ObjMesh::NO_MATERIAL`] for faces before any
    /// `usemtl` or naming a material no library defines.
    pub face_materials: Vec<u32>,
    /// The materials of all `mtllib` files, in order.
    pub materials: Vec<MtlMaterial>,
    /// What could not be used (a missing library, say), for the user to see.
    pub warnings: Vec<String>,
}

impl ObjMesh {
    /// The `face_materials` entry of a face without a known material.
    pub const NO_MATERIAL: u32 = u32::MAX;
}

/// Reads an OBJ file into a mesh.
pub fn load_obj(path: &Path) -> Result<Mesh, LoadError> {
    load_obj_mtl(path).map(|o| o.mesh)
}

/// Reads an OBJ file and its MTL libraries.
pub fn load_obj_mtl(path: &Path) -> Result<ObjMesh, LoadError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let file = std::fs::File::open(path)
        .map_err(|e| LoadError::file(path, format!("cannot open the mesh file: {e}")))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let materials: RefCell<Vec<MtlMaterial>> = RefCell::new(Vec::new());
    let mtl_error: RefCell<Option<LoadError>> = RefCell::new(None);
    let warnings: RefCell<Vec<String>> = RefCell::new(Vec::new());
    // tobj resolves `usemtl` names through the map this returns; the materials themselves are
    // read by our MTL reader, which reports faults with their line.
    let load_library = |lib: &Path| -> tobj::MTLLoadResult {
        let lib_path = dir.join(lib);
        if !lib_path.is_file() {
            warnings.borrow_mut().push(format!(
                "{}: material library `{}` not found (looked for {}); faces use the object's material",
                path.display(),
                lib.display(),
                lib_path.display()
            ));
            return Ok((Vec::new(), Default::default()));
        }
        match crate::mtl::load_mtl(&lib_path) {
            Ok(list) => {
                let mut all = materials.borrow_mut();
                let names = list
                    .iter()
                    .enumerate()
                    .map(|(i, m)| (m.name.clone(), i))
                    .collect();
                let stubs = list
                    .iter()
                    .map(|m| tobj::Material {
                        name: m.name.clone(),
                        ..Default::default()
                    })
                    .collect();
                all.extend(list);
                Ok((stubs, names))
            }
            Err(e) => {
                *mtl_error.borrow_mut() = Some(e);
                Err(tobj::LoadError::MaterialParseError)
            }
        }
    };
    let mut loaded = tobj::load_obj_buf(&mut std::io::BufReader::new(file), &options, load_library);
    if matches!(loaded, Err(tobj::LoadError::ReadError)) {
        // tobj reads lines as UTF-8 and stops at the first that is not. Files from older
        // exporters carry Latin-1 names and comments; they are read again with each invalid
        // sequence replaced by U+FFFD (which no number or index contains, so the geometry is
        // that of the file), with a warning saying where the first one is.
        if let Some((text, warning)) = lossy_text(path) {
            // What the first reading gathered before it stopped is gathered again.
            materials.borrow_mut().clear();
            *mtl_error.borrow_mut() = None;
            *warnings.borrow_mut() = vec![warning];
            loaded = tobj::load_obj_buf(
                &mut std::io::Cursor::new(text.as_bytes()),
                &options,
                load_library,
            );
        }
    }
    let (models, _) = loaded.map_err(|e| located(path).unwrap_or_else(|| obj_error(path, e)))?;
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let materials = materials.into_inner();
    let mut face_materials = Vec::new();
    let mut mesh = Mesh::default();
    let mut has_normals = true;
    let mut has_uvs = true;
    for model in &models {
        let m = &model.mesh;
        let n_vertices = m.positions.len() / 3;
        has_normals &= m.normals.len() == m.positions.len();
        has_uvs &= m.texcoords.len() / 2 == n_vertices;
        let base = mesh.positions.len() as u32;
        for i in 0..n_vertices {
            mesh.positions.push(Vec3::new(
                m.positions[3 * i],
                m.positions[3 * i + 1],
                m.positions[3 * i + 2],
            ));
            if has_normals {
                mesh.normals.push(Vec3::new(
                    m.normals[3 * i],
                    m.normals[3 * i + 1],
                    m.normals[3 * i + 2],
                ));
            }
            if has_uvs {
                mesh.uvs.push([m.texcoords[2 * i], m.texcoords[2 * i + 1]]);
            }
        }
        let material = model
            .mesh
            .material_id
            .filter(|&i| i < materials.len())
            .map_or(ObjMesh::NO_MATERIAL, |i| i as u32);
        for tri in m.indices.chunks_exact(3) {
            mesh.indices
                .push([base + tri[0], base + tri[1], base + tri[2]]);
            face_materials.push(material);
        }
    }
    if !has_normals {
        mesh.normals.clear();
    }
    if !has_uvs {
        mesh.uvs.clear();
    }
    if mesh.indices.is_empty() {
        return Err(LoadError::file(path, "the OBJ file has no faces"));
    }
    mesh.validate().map_err(|e| {
        // A NaN or infinity that tobj read as a number: its vertex number is tobj's, after
        // merging, so the file is read again for the line.
        let at = matches!(e, MeshError::NotFinite { .. }).then(|| located(path));
        at.flatten()
            .unwrap_or_else(|| LoadError::file(path, format!("bad mesh: {e}")))
    })?;
    Ok(ObjMesh {
        mesh,
        face_materials,
        materials,
        warnings: warnings.into_inner(),
    })
}

/// The first fault of the OBJ file at `path` with its line and column ([`locate`]), for a file
/// that failed to load; `None` when none is found (or the file cannot be read again), and the
/// caller says what it knows without a place.
fn located(path: &Path) -> Option<LoadError> {
    let bytes = std::fs::read(path).ok()?;
    let src = String::from_utf8_lossy(&bytes);
    let (span, message) = locate::first_fault(&src)?;
    Some(LoadError::at(path, &src, span, message))
}

/// The text of the OBJ file at `path` with its invalid UTF-8 replaced, and a warning naming the
/// line and column of the first invalid byte; `None` when the file cannot be read again or is
/// valid UTF-8 (its read error is then another).
fn lossy_text(path: &Path) -> Option<(String, String)> {
    let bytes = std::fs::read(path).ok()?;
    let bad = std::str::from_utf8(&bytes).err()?.valid_up_to();
    let text = String::from_utf8_lossy(&bytes).into_owned();
    // The text up to `bad` is the file's, so the place is the same in both.
    let at = Location::from_span(&text, bad..bad + 1);
    let warning = format!(
        "{}:{}:{}: the file is not UTF-8 text (byte 0x{:02x}); read with such bytes \
         replaced by U+FFFD, so names containing them (groups, materials, libraries) differ \
         from the file's",
        path.display(),
        at.line,
        at.column,
        bytes[bad]
    );
    Some((text, warning))
}

fn obj_error(path: &Path, e: tobj::LoadError) -> LoadError {
    use tobj::LoadError as E;
    let what = match e {
        E::OpenFileFailed => match std::fs::metadata(path) {
            Err(io) => format!("cannot open the mesh file: {io}"),
            Ok(_) => "cannot open the mesh file".to_string(),
        },
        E::ReadError => "cannot read the mesh file".into(),
        E::UnrecognizedCharacter => "not an OBJ file: unrecognised character".into(),
        E::PositionParseError => "malformed vertex position (`v x y z`)".into(),
        E::NormalParseError => "malformed vertex normal (`vn x y z`)".into(),
        E::TexcoordParseError => "malformed texture coordinate (`vt u v`)".into(),
        E::FaceParseError => "malformed face (`f i j k ...`)".into(),
        E::FaceVertexOutOfBounds | E::FaceNormalOutOfBounds | E::FaceTexCoordOutOfBounds => {
            "a face refers to a vertex, normal or texture coordinate that does not exist".into()
        }
        other => format!("cannot read the OBJ file: {other}"),
    };
    LoadError::file(path, what)
}
