//! Malformed OBJ files: each fault is reported with the file, line and column where it lies,
//! although `tobj`, which reads them, reports only its kind.

use std::path::Path;
use whitted_scene::obj::load_obj;

const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

/// The error of loading `src` as an OBJ file: its line, column and message.
fn error_of(src: &str) -> (Option<usize>, Option<usize>, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.obj");
    std::fs::write(&path, src).unwrap();
    let e = load_obj(&path).unwrap_err();
    assert_eq!(e.path, path);
    (e.line(), e.column(), e.message)
}

/// Asserts that loading `src` fails at `line` and `column` with a message containing `says`.
fn assert_fault(src: &str, line: usize, column: usize, says: &str) {
    let (l, c, msg) = error_of(src);
    assert_eq!((l, c), (Some(line), Some(column)), "{msg}");
    assert!(msg.contains(says), "{msg}");
}

#[test]
fn a_face_index_past_the_vertices_names_its_line_and_column() {
    assert_fault(
        &format!("{TRI}f 1 2 3\nf 1 3 7\n"),
        5,
        7,
        "index 7 is out of range",
    );
    // Relative indices reaching before the first vertex, and index 0.
    assert_fault(
        &format!("{TRI}f -1 -2 -4\n"),
        4,
        9,
        "index -4 is out of range",
    );
    assert_fault(
        &format!("{TRI}f 0 1 2\n"),
        4,
        3,
        "index 0: OBJ indices start at 1",
    );
}

#[test]
fn a_nan_coordinate_names_its_line_and_column() {
    // tobj reads `nan` as a number; the mesh refuses it, and the file is read again for where.
    let nan = "v 0 0 0\nv 1 0 0\nv 0 1 nan\nf 1 2 3\n";
    assert_fault(nan, 3, 7, "`nan` is not a finite number");
    let inf_normal = format!("{TRI}vn 0 0 1\nvn inf 0 1\nf 1//1 2//2 3//1\n");
    assert_fault(&inf_normal, 5, 4, "`inf` is not a finite number");
}

#[test]
fn a_malformed_number_or_index_names_its_line_and_column() {
    assert_fault(
        "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n",
        2,
        5,
        "found `zero`",
    );
    assert_fault(&format!("{TRI}f 1 2 x\n"), 4, 7, "found `x`");
}

#[test]
fn the_error_shows_the_line_with_a_caret() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.obj");
    std::fs::write(&path, format!("{TRI}f 1 2 9\n")).unwrap();
    let shown = load_obj(Path::new(&path)).unwrap_err().to_string();
    assert!(shown.contains(":4:7: vertex position index 9"), "{shown}");
    assert!(shown.contains("4 | f 1 2 9\n  |       ^"), "{shown}");
}

#[test]
fn a_file_that_is_not_utf8_loads_with_a_warning_naming_the_first_bad_byte() {
    // A Latin-1 comment, as older exporters write them ("Créé", é = 0xE9), then a triangle.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("latin1.obj");
    let mut bytes = b"# Cr\xe9\xe9 par un vieil export\n".to_vec();
    bytes.extend_from_slice(format!("{TRI}f 1 2 3\n").as_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let o = whitted_scene::obj::load_obj_mtl(&path).unwrap();
    assert_eq!(o.mesh.indices, vec![[0, 1, 2]]);
    assert_eq!(o.mesh.positions[1], whitted_core::Vec3::new(1.0, 0.0, 0.0));
    assert_eq!(o.warnings.len(), 1, "{:?}", o.warnings);
    let w = &o.warnings[0];
    assert!(
        w.contains("latin1.obj:1:5: the file is not UTF-8 text (byte 0xe9)"),
        "{w}"
    );
}

#[test]
fn a_fault_after_bytes_that_are_not_utf8_is_still_placed() {
    let mut bytes = b"# Cr\xe9\xe9\n".to_vec();
    bytes.extend_from_slice(format!("{TRI}f 1 2 9\n").as_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.obj");
    std::fs::write(&path, &bytes).unwrap();
    let e = load_obj(&path).unwrap_err();
    assert_eq!((e.line(), e.column()), (Some(5), Some(7)), "{e}");
    assert!(e.message.contains("index 9 is out of range"), "{e}");
}
