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

#[test]
fn a_face_index_past_the_vertices_names_its_line_and_column() {
    let (line, col, msg) = error_of(&format!("{TRI}f 1 2 3\nf 1 3 7\n"));
    assert_eq!((line, col), (Some(5), Some(7)), "{msg}");
    assert!(msg.contains("index 7 is out of range"), "{msg}");
    // Relative indices reaching before the first vertex, and index 0.
    assert_eq!(error_of(&format!("{TRI}f -1 -2 -4\n")).1, Some(9));
    assert_eq!(error_of(&format!("{TRI}f 0 1 2\n")).1, Some(3));
}

#[test]
fn a_nan_coordinate_names_its_line_and_column() {
    // tobj reads `nan` as a number; the mesh refuses it, and the file is read again for where.
    let (line, col, msg) = error_of("v 0 0 0\nv 1 0 0\nv 0 1 nan\nf 1 2 3\n");
    assert_eq!((line, col), (Some(3), Some(7)), "{msg}");
    assert!(msg.contains("`nan` is not a finite number"), "{msg}");
    let (line, col, _) = error_of(&format!("{TRI}vn 0 0 1\nvn inf 0 1\nf 1//1 2//2 3//1\n"));
    assert_eq!((line, col), (Some(5), Some(4)));
}

#[test]
fn a_malformed_number_or_index_names_its_line_and_column() {
    let (line, col, msg) = error_of("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!((line, col), (Some(2), Some(5)), "{msg}");
    assert!(msg.contains("found `zero`"), "{msg}");
    let (line, col, msg) = error_of(&format!("{TRI}f 1 2 x\n"));
    assert_eq!((line, col), (Some(4), Some(7)), "{msg}");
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
