//! Wavefront OBJ meshes, read with `tobj`.
//!
//! Polygons are triangulated and all groups of the file merged into one mesh with one index per
//! vertex (positions, normals and texture coordinates deduplicated together). Materials in MTL
//! files are not read here; the scene assigns one material to the whole mesh.

use crate::error::LoadError;
use std::path::Path;
use whitted_core::{Mesh, Vec3};

/// Reads an OBJ file into a mesh.
pub fn load_obj(path: &Path) -> Result<Mesh, LoadError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // The material loader is told to find nothing: MTL files are not this loader's business, and a
    // missing one must not fail the mesh.
    let (models, _) = tobj::load_obj(path, &options).map_err(|e| obj_error(path, e))?;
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
        for tri in m.indices.chunks_exact(3) {
            mesh.indices
                .push([base + tri[0], base + tri[1], base + tri[2]]);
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
    mesh.validate()
        .map_err(|e| LoadError::file(path, format!("bad mesh: {e}")))?;
    Ok(mesh)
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
