//! Where in an OBJ file a fault lies. `tobj`, which reads the file, says only what kind of fault
//! it met (a malformed position, a face index out of range), not where; and values it accepts,
//! such as `nan`, are refused later by [`whitted_core::Mesh::validate`], by the number of a
//! vertex after `tobj` has merged and renumbered them. When either happens the file is read
//! again here, line by line, for the first fault of those kinds, so that the error can name
//! its line and column like those of the other readers.
//!
//! The check is deliberately no stricter than `tobj`: a positive face index is checked against
//! all the file's elements of its kind, not only those before it (`tobj` accepts a reference to
//! a vertex defined later in the same object), and lines it ignores are ignored here. So on a
//! file `tobj` reads and the mesh accepts, [`first_fault`] finds nothing (tested on the shared
//! test data's OBJ files), and when it finds nothing after a failure, the caller keeps `tobj`'s
//! own message.

use std::ops::Range;

/// The element kinds a face refers to, in the order of a face vertex's `v/vt/vn` fields.
const KINDS: [(&str, &str); 3] = [
    ("v", "vertex position"),
    ("vt", "texture coordinate"),
    ("vn", "normal"),
];

/// The byte range and description of the first fault in the OBJ text `src`, if there is one.
pub(super) fn first_fault(src: &str) -> Option<(Range<usize>, String)> {
    // Per kind (v, vt, vn): how many the whole file defines, then how many so far.
    let mut total = [0usize; 3];
    for line in src.lines() {
        if let Some(k) = KINDS
            .iter()
            .position(|(key, _)| line.split_whitespace().next() == Some(key))
        {
            total[k] += 1;
        }
    }
    let mut so_far = [0usize; 3];
    let mut offset = 0;
    for line in src.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let mut words = words(line).map(|(at, w)| (start + at..start + at + w.len(), w));
        let Some((_, key)) = words.next() else {
            continue;
        };
        let fault = match key {
            "v" => numbers(&mut words, 3, "a vertex position `v x y z`", true),
            "vt" => numbers(&mut words, 2, "a texture coordinate `vt u v`", false),
            "vn" => numbers(&mut words, 3, "a normal `vn x y z`", false),
            "f" => face(words, &total, &so_far),
            _ => None,
        };
        if fault.is_some() {
            return fault;
        }
        if let Some(k) = KINDS.iter().position(|(k, _)| *k == key) {
            so_far[k] += 1;
        }
    }
    None
}

/// The whitespace-separated words of `line` with their byte offsets in it.
fn words(line: &str) -> impl Iterator<Item = (usize, &str)> {
    line.split_whitespace()
        .map(move |w| (w.as_ptr() as usize - line.as_ptr() as usize, w))
}

/// The fault among a `v`, `vt` or `vn` line's numbers: fewer than `n`, one that is not a
/// number, or one that is not finite; for a position (`position`), also a weight `w` of 0.
/// Further numbers (a position's weight or colour, a third texture coordinate) are checked for
/// finiteness where they are numbers at all.
fn numbers<'a>(
    words: &mut impl Iterator<Item = (Range<usize>, &'a str)>,
    n: usize,
    expected: &str,
    position: bool,
) -> Option<(Range<usize>, String)> {
    let mut last = None;
    let mut i = 0;
    loop {
        let Some((span, word)) = words.next() else {
            if i < n {
                let span = last.map_or(0..0, |s: Range<usize>| s.end..s.end + 1);
                return Some((span, format!("expected {expected}, found {i} numbers")));
            }
            return None;
        };
        match word.parse::<f32>() {
            Ok(x) if !x.is_finite() => {
                return Some((span, format!("`{word}` is not a finite number")));
            }
            Ok(x) if position && i == 3 && x == 0.0 => {
                return Some((span, "a position's weight `w` of 0".to_string()));
            }
            Ok(_) => {}
            Err(_) if i < n => {
                return Some((span, format!("expected {expected}, found `{word}`")));
            }
            Err(_) => {}
        }
        last = Some(span);
        i += 1;
    }
}

/// The fault among a face's vertices (`v`, `v/vt`, `v//vn` or `v/vt/vn`): a field that is not
/// an integer, index 0, or an index past the elements of its kind (`total` in the file; for a
/// negative index, relative to the end, `so_far` before this line). Texture-coordinate and
/// normal indices are checked only in a file that has such elements, as `tobj` ignores them
/// otherwise.
fn face<'a>(
    words: impl Iterator<Item = (Range<usize>, &'a str)>,
    total: &[usize; 3],
    so_far: &[usize; 3],
) -> Option<(Range<usize>, String)> {
    for (span, word) in words {
        let mut at = span.start;
        for (k, field) in word.split('/').enumerate() {
            let field_span = at..at + field.len().max(1);
            at += field.len() + 1;
            if field.is_empty() && k > 0 {
                continue;
            }
            let Some(&(key, name)) = KINDS.get(k) else {
                return Some((
                    field_span,
                    format!("`{word}` has more than three fields (`v/vt/vn`)"),
                ));
            };
            let Ok(index) = field.parse::<i64>() else {
                return Some((
                    field_span,
                    format!("expected a {name} index (an integer), found `{field}`"),
                ));
            };
            if k > 0 && total[k] == 0 {
                continue;
            }
            let resolved = if index < 0 {
                so_far[k] as i64 + index
            } else {
                index - 1
            };
            if index == 0 {
                return Some((
                    field_span,
                    format!("{name} index 0: OBJ indices start at 1"),
                ));
            }
            let n = if index < 0 { so_far[k] } else { total[k] };
            if resolved < 0 || resolved >= n as i64 {
                let range = if index < 0 {
                    format!("{n} `{key}` lines before this one, so from -{n} to -1")
                } else {
                    format!("{n} `{key}` lines, so from 1 to {n}")
                };
                return Some((
                    field_span,
                    format!("{name} index {index} is out of range: the file has {range}"),
                ));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fault's line, column (both from 1) and message.
    fn fault(src: &str) -> Option<(usize, usize, String)> {
        first_fault(src).map(|(span, msg)| {
            let line = src[..span.start].matches('\n').count() + 1;
            let col = span.start - src[..span.start].rfind('\n').map_or(0, |i| i + 1) + 1;
            (line, col, msg)
        })
    }

    const TRI: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";

    #[test]
    fn a_valid_file_has_no_fault() {
        let src = format!("# a comment\n{TRI}vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\ng one\nf 1/1/1 2/2/1 3/3/1\nf -3 -2 -1\n");
        assert_eq!(fault(&src), None);
    }

    #[test]
    fn face_indices_past_the_vertices_are_located() {
        let at = |src: &str| fault(src).map(|(l, c, _)| (l, c));
        assert_eq!(at(&format!("{TRI}f 1 2 4\n")), Some((4, 7)));
        assert_eq!(at(&format!("{TRI}f 1 2 0\n")), Some((4, 7)));
        assert_eq!(at(&format!("{TRI}f -1 -2 -4\n")), Some((4, 9)));
        // A normal index past the normals, in its own field.
        assert_eq!(
            at(&format!("{TRI}vn 0 0 1\nf 1//1 2//2 3//1\n")),
            Some((5, 11))
        );
        // A reference forward is accepted, as tobj accepts it; a relative one is not.
        assert_eq!(at(&format!("f 1 2 3\n{TRI}")), None);
        assert_eq!(at(&format!("f -1 -2 -3\n{TRI}")), Some((1, 3)));
        let (_, _, msg) = fault(&format!("{TRI}f 1 2 9\n")).unwrap();
        assert_eq!(
            msg,
            "vertex position index 9 is out of range: the file has 3 `v` lines, so from 1 to 3"
        );
    }

    #[test]
    fn malformed_and_non_finite_numbers_are_located() {
        let msg = |src: &str| fault(src).unwrap();
        assert_eq!(
            msg("v 0 0 0\nv 1 nan 0\n"),
            (2, 5, "`nan` is not a finite number".to_string())
        );
        assert_eq!(msg("v 0 0 1e39\n").1, 7);
        assert_eq!(
            msg("v 0 x 0\n"),
            (
                1,
                5,
                "expected a vertex position `v x y z`, found `x`".to_string()
            )
        );
        assert_eq!(
            msg("v 0 0\n"),
            (
                1,
                6,
                "expected a vertex position `v x y z`, found 2 numbers".to_string()
            )
        );
        assert_eq!(msg("vn 0 inf 1\n").1, 6);
        assert_eq!(msg("vt 0.5 NaN\n").1, 8);
        assert_eq!(msg("v 1 2 3 0\n").2, "a position's weight `w` of 0");
        assert_eq!(
            msg(&format!("{TRI}f 1 2 x\n")).2,
            "expected a vertex position index (an integer), found `x`"
        );
    }

    #[test]
    fn the_shared_obj_files_have_no_fault() {
        // No false alarms on real files: the Cornell boxes, the teapot, the textured bunny and
        // the Mori knob, which tobj reads and the mesh accepts.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata");
        let files = [
            "mcguire-cornell-box/CornellBox-Original.obj",
            "mcguire-cornell-box/CornellBox-Sphere.obj",
            "mcguire-teapot/teapot.obj",
            "pymeshlab-bunny/bunny10k_textured.obj",
            "mcguire-mori-knob/testObj.obj",
        ];
        for f in files {
            let path = dir.join(f);
            let bytes = std::fs::read(&path).unwrap_or_else(|e| {
                panic!(
                    "{}: {e} (the test data must sit beside the repository)",
                    path.display()
                )
            });
            let src = String::from_utf8_lossy(&bytes);
            assert_eq!(first_fault(&src), None, "{f}");
            assert!(crate::obj::load_obj(&path).is_ok(), "{f}");
        }
    }
}
