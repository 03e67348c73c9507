//! PLY and OFF reading: the three encodings agree, polygons are triangulated, and malformed files
//! are rejected with the place of the fault (line for text, byte offset and element for binary).

use std::io::Write;
use std::path::{Path, PathBuf};
use whitted_core::{Mesh, Vec3};
use whitted_scene::ply::{load_off, load_ply, parse_off, parse_ply};

/// A unit square (a quad, split into two triangles) and one extra triangle, with normals, UVs
/// and an ignored `confidence` property, in each encoding.
const POSITIONS: [[f32; 3]; 5] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.5, 0.5, 1.0],
];

fn header(format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment made by a test\nelement vertex 5\nproperty float x\n\
         property float y\nproperty float z\nproperty float nx\nproperty float ny\n\
         property float nz\nproperty float s\nproperty float t\nproperty uchar confidence\n\
         element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    )
}

fn ascii_ply() -> String {
    let mut s = header("ascii");
    for p in POSITIONS {
        s += &format!("{} {} {} 0 0 1 {} {} 7\n", p[0], p[1], p[2], p[0], p[1]);
    }
    s += "4 0 1 2 3\n3 0 1 4\n";
    s
}

fn binary_ply(big_endian: bool) -> Vec<u8> {
    let mut out = header(if big_endian {
        "binary_big_endian"
    } else {
        "binary_little_endian"
    })
    .into_bytes();
    let f = |out: &mut Vec<u8>, v: f32| {
        out.extend(if big_endian {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    let i = |out: &mut Vec<u8>, v: i32| {
        out.extend(if big_endian {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        })
    };
    for p in POSITIONS {
        for v in [p[0], p[1], p[2], 0.0, 0.0, 1.0, p[0], p[1]] {
            f(&mut out, v);
        }
        out.push(7);
    }
    out.push(4);
    for v in [0, 1, 2, 3] {
        i(&mut out, v);
    }
    out.push(3);
    for v in [0, 1, 4] {
        i(&mut out, v);
    }
    out
}

fn expected() -> Mesh {
    Mesh {
        positions: POSITIONS.iter().map(|&p| Vec3::from_array(p)).collect(),
        normals: vec![Vec3::Z; 5],
        uvs: POSITIONS.iter().map(|p| [p[0], p[1]]).collect(),
        indices: vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]],
        ..Default::default()
    }
}

fn assert_mesh_eq(a: &Mesh, b: &Mesh) {
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.normals, b.normals);
    assert_eq!(a.uvs, b.uvs);
    assert_eq!(a.indices, b.indices);
}

fn p() -> &'static Path {
    Path::new("test.ply")
}

#[test]
fn ascii_and_both_binary_encodings_read_the_same_mesh() {
    assert_mesh_eq(
        &parse_ply(ascii_ply().as_bytes(), p()).unwrap(),
        &expected(),
    );
    assert_mesh_eq(&parse_ply(&binary_ply(false), p()).unwrap(), &expected());
    assert_mesh_eq(&parse_ply(&binary_ply(true), p()).unwrap(), &expected());
}

#[test]
fn gzipped_files_are_decompressed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.ply.gz");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(&binary_ply(true)).unwrap();
    std::fs::write(&path, gz.finish().unwrap()).unwrap();
    assert_mesh_eq(&load_ply(&path).unwrap(), &expected());
}

#[test]
fn an_out_of_range_index_in_ascii_names_face_and_line() {
    let src = ascii_ply().replace("3 0 1 4\n", "3 0 1 9\n");
    let e = parse_ply(src.as_bytes(), p()).unwrap_err();
    assert_eq!(e.line(), Some(23), "{e}");
    assert_eq!(e.column(), Some(7), "{e}");
    assert!(
        e.message.contains("face 1") && e.message.contains("5 vertices"),
        "{e}"
    );
}

#[test]
fn a_nan_coordinate_in_ascii_names_vertex_and_line() {
    let src = ascii_ply().replacen("1 1 0 0 0 1", "1 nan 0 0 0 1", 1);
    let e = parse_ply(src.as_bytes(), p()).unwrap_err();
    assert_eq!(e.line(), Some(19), "{e}");
    assert!(
        e.message.contains("vertex 2") && e.message.contains("`y`"),
        "{e}"
    );
}

#[test]
fn a_malformed_ascii_value_is_shown_with_the_headers_type() {
    // A fraction where the header declares `int` indices, and a Latin-1 byte inside a float:
    // the token is shown as written (the byte as U+FFFD), at its line and column.
    let src = ascii_ply().replace("3 0 1 4\n", "3 0 1.5 4\n");
    let e = parse_ply(src.as_bytes(), p()).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(23), Some(5)), "{e}");
    assert!(
        e.message
            .contains("`1.5` is not an integer (the header's type `int`)"),
        "{e}"
    );
    // A Latin-1 byte in the header's comment too: it must not shift the place of the later
    // one (it is three bytes in the text the place is read from).
    let mut bytes = ascii_ply().replace("made by", "mad\u{0} by").into_bytes();
    let nul = bytes.iter().position(|&b| b == 0).unwrap();
    bytes[nul] = 0xe9;
    let at = bytes.windows(5).position(|w| w == b"0.5 1").unwrap() + 1;
    bytes[at] = 0xe9;
    let e = parse_ply(&bytes, p()).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(21), Some(5)), "{e}");
    assert!(
        e.message
            .contains("`0\u{fffd}5` is not a number (the header's type `float`)"),
        "{e}"
    );
}

#[test]
fn truncated_binary_data_names_the_byte_offset_and_element() {
    let full = binary_ply(false);
    let cut = &full[..full.len() - 2];
    let e = parse_ply(cut, p()).unwrap_err();
    let header_len = header("binary_little_endian").len();
    // The last index starts 4 bytes before the end of the complete file.
    let offset = full.len() - 4;
    assert!(offset > header_len);
    assert!(e.message.contains("face 1"), "{e}");
    assert!(e.message.contains("truncated"), "{e}");
    assert!(e.message.contains(&format!("byte offset {offset}")), "{e}");
}

#[test]
fn a_header_claiming_billions_of_elements_is_refused_at_the_missing_data() {
    // The five-vertex file whose header claims four billion vertices, then faces: reserving
    // room for them all (64 GB) aborted the process; the read must stop where the data ends,
    // as for any truncated file, in both encodings.
    let claim = |s: &[u8]| {
        let text =
            String::from_utf8_lossy(s).replace("element vertex 5\n", "element vertex 4000000000\n");
        text.into_bytes()
    };
    let binary = binary_ply(false);
    let header_len = header("binary_little_endian").len();
    let mut huge = claim(&binary[..header_len]);
    huge.extend_from_slice(&binary[header_len..]);
    let e = parse_ply(&huge, p()).unwrap_err();
    assert!(e.message.contains("truncated"), "{e}");
    // Five vertices of 33 bytes, then the faces' 30 bytes read as vertices: the sixth, vertex
    // 5, is the first that does not fit.
    assert!(e.message.contains("vertex 5:"), "{e}");
    let e = parse_ply(&claim(ascii_ply().as_bytes()), p()).unwrap_err();
    assert!(
        e.message.contains("ends before all elements were read"),
        "{e}"
    );
}

#[test]
fn a_bad_binary_index_names_the_byte_offset() {
    let mut data = binary_ply(false);
    let n = data.len();
    data[n - 4..].copy_from_slice(&(-1i32).to_le_bytes());
    let e = parse_ply(&data, p()).unwrap_err();
    assert!(
        e.message
            .contains(&format!("face 1 (byte offset {})", n - 4)),
        "{e}"
    );
    assert!(e.message.contains("out of range"), "{e}");
}

#[test]
fn header_faults_are_reported_by_line() {
    let src = ascii_ply().replace("property float nz", "property quaternion nz");
    let e = parse_ply(src.as_bytes(), p()).unwrap_err();
    assert!(
        e.message.contains("line 10") && e.message.contains("quaternion"),
        "{e}"
    );
    let e = parse_ply(b"PLY\n", p()).unwrap_err();
    assert!(e.message.contains("not a PLY file"), "{e}");
}

#[test]
fn off_polygons_are_triangulated_and_face_colours_ignored() {
    let src = "OFF\n# a comment\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n4 0 1 2 3 255 0 0\n3 0 1 4\n";
    let m = parse_off(src, Path::new("t.off")).unwrap();
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3], [0, 1, 4]]);
    let bad = src.replace("3 0 1 4", "3 0 1 5");
    let e = parse_off(&bad, Path::new("t.off")).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(10), Some(7)), "{e}");
}

#[test]
fn off_that_is_not_utf8_loads_and_a_bad_byte_in_a_number_is_placed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.off");
    // A Latin-1 comment (`é` as the single byte 0xe9), as older exporters write them.
    let src = b"OFF\n# mod\xe9le\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n".to_vec();
    std::fs::write(&path, &src).unwrap();
    let m = load_off(&path).unwrap();
    assert_eq!(
        (m.positions.len(), m.indices, m.positions[1]),
        (3, vec![[0, 1, 2]], Vec3::X)
    );
    // The same byte inside a coordinate is an error at that coordinate.
    let mut bad = src.clone();
    let at = bad.windows(5).position(|w| w == b"1 0 0").unwrap() + 2;
    bad[at] = 0xe9;
    std::fs::write(&path, &bad).unwrap();
    let e = load_off(&path).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(5), Some(3)), "{e}");
    assert!(e.message.contains("expected a vertex coordinate"), "{e}");
}

#[test]
fn binary_off_is_refused_at_its_header() {
    let e = parse_off("OFF BINARY\n\u{0}\u{0}", Path::new("b.off")).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(1), Some(5)), "{e}");
    assert!(e.message.contains("binary OFF is not supported"), "{e}");
}

fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/testdata")
        .join(rel);
    p.is_file().then_some(p)
}

#[test]
fn the_shared_bunny_and_icosahedron_load() {
    // The shared test data sits beside the repository; these files are small.
    let Some(bunny) = shared("stanford-bunny-original/bun_zipper_res4.ply") else {
        panic!("../shared/testdata is missing: the test data must sit beside the repository");
    };
    let m = load_ply(&bunny).unwrap();
    assert_eq!(m.positions.len(), 453);
    assert_eq!(m.indices.len(), 948);
    let ico = load_off(&shared("cgal-meshes/icosahedron.off").unwrap()).unwrap();
    assert_eq!((ico.positions.len(), ico.indices.len()), (12, 20));
}

#[test]
fn a_scene_with_a_bad_mesh_names_the_scene_line_and_the_mesh_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = ascii_ply().replace("3 0 1 4\n", "3 0 1 9\n");
    std::fs::write(dir.path().join("bad.ply"), bad).unwrap();
    let scene = dir.path().join("s.toml");
    std::fs::write(
        &scene,
        "version = 1\n[camera]\ntype = \"perspective\"\nfrom = [0.0, 0.0, 5.0]\n\
         look_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 40.0\n\
         [[objects]]\ntype = \"mesh\"\nfile = \"bad.ply\"\n",
    )
    .unwrap();
    let e = whitted_scene::load_file(&scene).unwrap_err();
    assert_eq!(e.path, scene);
    assert_eq!(e.line(), Some(10), "{e}");
    assert!(
        e.message.contains("bad.ply:23:7") && e.message.contains("face 1"),
        "{e}"
    );
}
