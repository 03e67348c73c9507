//! Stanford PLY meshes (ASCII, binary little- and big-endian, optionally gzip-compressed) and
//! Geomview OFF meshes.
//!
//! A small reader of our own rather than a crate: the PLY crates on crates.io report errors
//! without a line or byte offset, and whitted promises both. The reader keeps `vertex` positions
//! (`x y z`), normals (`nx ny nz`) and texture coordinates (`u v`, `s t` or `texture_u
//! texture_v`) when present, and `face` lists (`vertex_indices` or `vertex_index`), which are
//! triangulated as fans. Other properties and elements are read past and ignored.
//!
//! Errors name the line and column for ASCII data and the byte offset and element index for
//! binary data (offsets count bytes of the decompressed stream for `.ply.gz`).
//!
//! Reference: Greg Turk, "The PLY Polygon File Format", 1994
//! (<https://paulbourke.net/dataformats/ply/>).

use crate::error::LoadError;
use std::io::Read;
use std::path::Path;
use whitted_core::{Mesh, Vec3};

/// Largest decompressed mesh file read (a gzip bomb must not exhaust memory).
pub const MAX_MESH_BYTES: u64 = 4 << 30;

/// Reads a PLY file, gzip-compressed if it starts with the gzip magic bytes.
pub fn load_ply(path: &Path) -> Result<Mesh, LoadError> {
    let bytes = read_maybe_gzipped(path)?;
    parse_ply(&bytes, path)
}

/// Reads a file whole, decompressing it if it is gzip data.
pub(crate) fn read_maybe_gzipped(path: &Path) -> Result<Vec<u8>, LoadError> {
    let raw = std::fs::read(path)
        .map_err(|e| LoadError::file(path, format!("cannot read the mesh file: {e}")))?;
    if raw.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&raw[..])
            .take(MAX_MESH_BYTES)
            .read_to_end(&mut out)
            .map_err(|e| LoadError::file(path, format!("cannot decompress the gzip data: {e}")))?;
        Ok(out)
    } else {
        Ok(raw)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Format {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// The type's name as PLY headers spell it (the older of the two spellings, which most
    /// exporters write).
    fn name(self) -> &'static str {
        match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    value: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

impl Element {
    /// How many of this element's `count` the `remaining` bytes of data can hold at most: the
    /// room to reserve for them. Each takes at least its fixed-size properties' bytes (a list
    /// its count's) in binary, and a character and a separator per property in ASCII. A header
    /// may claim any count; reserving it unchecked aborted on four billion vertices, where the
    /// read below now stops at the truncated data with its place.
    fn plausible_count(&self, remaining: usize, format: Format) -> usize {
        let min_bytes: usize = self
            .properties
            .iter()
            .map(|p| match format {
                Format::Ascii => 2,
                _ => p.list.unwrap_or(p.value).size(),
            })
            .sum();
        self.count.min(remaining / min_bytes.max(1))
    }
}

/// Where a value was read, for error messages.
#[derive(Clone, Copy, Debug)]
enum At {
    /// Byte range of an ASCII token.
    Text(usize, usize),
    /// Byte offset in binary data.
    Byte(usize),
}

/// A source of property values, ASCII or binary.
struct Values<'a> {
    data: &'a [u8],
    pos: usize,
    format: Format,
}

impl Values<'_> {
    /// The next value of type `ty`, as f64, and where it was. After an error `pos` is where
    /// the value that could not be read starts (or the end of the data).
    fn next(&mut self, ty: Scalar) -> Result<(f64, At), String> {
        match self.format {
            Format::Ascii => {
                while self.pos < self.data.len() && self.data[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                let start = self.pos;
                while self.pos < self.data.len() && !self.data[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                if start == self.pos {
                    return Err("the file ends before all elements were read".into());
                }
                // Lossy, so that a token with a byte that is not UTF-8 is shown as it is (with
                // U+FFFD for that byte) rather than as nothing.
                let token = String::from_utf8_lossy(&self.data[start..self.pos]);
                let value = if ty.is_integer() {
                    token.parse::<i64>().map(|v| v as f64).ok()
                } else {
                    token.parse::<f64>().ok()
                };
                let Some(v) = value else {
                    // Back to the token, so that the error's place (`pos`) is where it starts.
                    self.pos = start;
                    let kind = if ty.is_integer() {
                        "an integer"
                    } else {
                        "a number"
                    };
                    return Err(format!(
                        "`{token}` is not {kind} (the header's type `{}`)",
                        ty.name()
                    ));
                };
                Ok((v, At::Text(start, self.pos)))
            }
            Format::BinaryLittleEndian | Format::BinaryBigEndian => {
                let start = self.pos;
                let n = ty.size();
                let Some(b) = self.data.get(start..start + n) else {
                    return Err(format!(
                        "the binary data is truncated: needed {n} bytes at byte offset {start}, the file has {}",
                        self.data.len()
                    ));
                };
                self.pos += n;
                let le = self.format == Format::BinaryLittleEndian;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if !le {
                    a[..n].reverse();
                }
                let v = match ty {
                    Scalar::I8 => a[0] as i8 as f64,
                    Scalar::U8 => a[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(a),
                };
                Ok((v, At::Byte(start)))
            }
        }
    }
}

/// Parses PLY data; `path` names the file in errors.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<Mesh, LoadError> {
    let (format, elements, data_start) = parse_header(bytes, path)?;
    // The data as text, for an error's place: lossy, so the span `s..e` of the bytes is moved
    // to the text, where each byte before it that is not UTF-8 has become three (U+FFFD). The
    // spans start at a token or at the end, after ASCII, so the prefix decodes as in the whole.
    let text_span = |s: usize, e: usize| {
        let s = s.min(bytes.len());
        let e = e.clamp(s, bytes.len());
        let a = String::from_utf8_lossy(&bytes[..s]).len();
        let b = a + String::from_utf8_lossy(&bytes[s..e]).len();
        (String::from_utf8_lossy(bytes).into_owned(), a..b)
    };
    let err_at = |at: At, element: &str, index: usize, msg: String| -> LoadError {
        match at {
            At::Text(s, e) => {
                let (text, span) = text_span(s, e);
                LoadError::at(path, &text, span, format!("{element} {index}: {msg}"))
            }
            At::Byte(b) => {
                LoadError::file(path, format!("{element} {index} (byte offset {b}): {msg}"))
            }
        }
    };
    let err_plain = |pos: usize, element: &str, index: usize, msg: String| -> LoadError {
        match format {
            Format::Ascii => {
                let (text, span) = text_span(pos, pos);
                LoadError::at(path, &text, span, format!("{element} {index}: {msg}"))
            }
            _ => LoadError::file(path, format!("{element} {index}: {msg}")),
        }
    };
    let mut values = Values {
        data: bytes,
        pos: data_start,
        format,
    };
    let mut mesh = Mesh::default();
    let mut n_vertices = 0usize;
    let mut have_vertices = false;
    for el in &elements {
        let slot = |names: &[&str]| {
            el.properties
                .iter()
                .position(|p| names.contains(&p.name.as_str()))
        };
        match el.name.as_str() {
            "vertex" => {
                have_vertices = true;
                n_vertices = el.count;
                let (Some(x), Some(y), Some(z)) = (slot(&["x"]), slot(&["y"]), slot(&["z"])) else {
                    return Err(LoadError::file(
                        path,
                        "the vertex element lacks an `x`, `y` or `z` property",
                    ));
                };
                let normal = match (slot(&["nx"]), slot(&["ny"]), slot(&["nz"])) {
                    (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                    _ => None,
                };
                let uv = match (
                    slot(&["u", "s", "texture_u", "texture_s"]),
                    slot(&["v", "t", "texture_v", "texture_t"]),
                ) {
                    (Some(a), Some(b)) => Some([a, b]),
                    _ => None,
                };
                let room = el.plausible_count(values.data.len().saturating_sub(values.pos), format);
                mesh.positions.reserve(room);
                let mut row = vec![0.0f64; el.properties.len()];
                for i in 0..el.count {
                    let row_start = values.pos;
                    let mut first_at = None;
                    for (k, p) in el.properties.iter().enumerate() {
                        let (v, at) = read_property(&mut values, p)
                            .map_err(|m| err_plain(values.pos, "vertex", i, m))?;
                        first_at.get_or_insert(at);
                        if !v.is_finite() {
                            return Err(err_at(
                                at,
                                "vertex",
                                i,
                                format!("property `{}` is {v}, not a finite number", p.name),
                            ));
                        }
                        row[k] = v;
                    }
                    let _ = row_start;
                    mesh.positions
                        .push(Vec3::new(row[x] as f32, row[y] as f32, row[z] as f32));
                    if !mesh.positions[i].is_finite() {
                        let at = first_at.unwrap_or(At::Byte(row_start));
                        return Err(err_at(
                            at,
                            "vertex",
                            i,
                            "the position does not fit in 32-bit floats".into(),
                        ));
                    }
                    if let Some([a, b, c]) = normal {
                        mesh.normals
                            .push(Vec3::new(row[a] as f32, row[b] as f32, row[c] as f32));
                    }
                    if let Some([a, b]) = uv {
                        mesh.uvs.push([row[a] as f32, row[b] as f32]);
                    }
                }
            }
            "face" => {
                if !have_vertices {
                    return Err(LoadError::file(
                        path,
                        "the face element comes before the vertex element",
                    ));
                }
                let Some(list) = slot(&["vertex_indices", "vertex_index"]) else {
                    return Err(LoadError::file(
                        path,
                        "the face element lacks a `vertex_indices` list",
                    ));
                };
                if el.properties[list].list.is_none() || !el.properties[list].value.is_integer() {
                    return Err(LoadError::file(
                        path,
                        "the face property `vertex_indices` must be a list of integers",
                    ));
                }
                let room = el.plausible_count(values.data.len().saturating_sub(values.pos), format);
                mesh.indices.reserve(room);
                for i in 0..el.count {
                    for (k, p) in el.properties.iter().enumerate() {
                        if k != list {
                            read_property(&mut values, p)
                                .map_err(|m| err_plain(values.pos, "face", i, m))?;
                            continue;
                        }
                        let count_type = p.list.unwrap_or(Scalar::U8);
                        let (n, n_at) = values
                            .next(count_type)
                            .map_err(|m| err_plain(values.pos, "face", i, m))?;
                        if n < 3.0 {
                            return Err(err_at(
                                n_at,
                                "face",
                                i,
                                format!("a face needs at least 3 vertices, this one has {n}"),
                            ));
                        }
                        let mut first = 0u32;
                        let mut prev = 0u32;
                        for j in 0..n as usize {
                            let (v, at) = values
                                .next(p.value)
                                .map_err(|m| err_plain(values.pos, "face", i, m))?;
                            if v < 0.0 || v >= n_vertices as f64 {
                                return Err(err_at(at, "face", i, format!("vertex index {v} is out of range: the mesh has {n_vertices} vertices")));
                            }
                            let v = v as u32;
                            match j {
                                0 => first = v,
                                1 => {}
                                _ => mesh.indices.push([first, prev, v]),
                            }
                            prev = v;
                        }
                    }
                }
            }
            _ => {
                for i in 0..el.count {
                    for p in &el.properties {
                        read_property(&mut values, p)
                            .map_err(|m| err_plain(values.pos, &el.name, i, m))?;
                    }
                }
            }
        }
    }
    if mesh.indices.is_empty() {
        return Err(LoadError::file(path, "the PLY file has no faces"));
    }
    mesh.validate()
        .map_err(|e| LoadError::file(path, format!("bad mesh: {e}")))?;
    Ok(mesh)
}

/// Reads one property (a scalar, or a whole list whose values are discarded); returns the
/// scalar's value, or the list length.
fn read_property(values: &mut Values<'_>, p: &Property) -> Result<(f64, At), String> {
    match p.list {
        None => values.next(p.value),
        Some(count_type) => {
            let (n, at) = values.next(count_type)?;
            if !(0.0..=(1u64 << 31) as f64).contains(&n) {
                return Err(format!("list `{}` has an invalid length {n}", p.name));
            }
            for _ in 0..n as usize {
                values.next(p.value)?;
            }
            Ok((n, at))
        }
    }
}

/// Parses the header; returns the format, the elements and the byte offset where data starts.
fn parse_header(bytes: &[u8], path: &Path) -> Result<(Format, Vec<Element>, usize), LoadError> {
    let header_err =
        |line: usize, msg: String| LoadError::file(path, format!("line {line}: {msg}"));
    if !bytes.starts_with(b"ply") {
        return Err(LoadError::file(
            path,
            "not a PLY file: it does not start with `ply`",
        ));
    }
    let mut pos = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut line_no = 0;
    loop {
        let Some(len) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(LoadError::file(
                path,
                "the PLY header has no `end_header` line",
            ));
        };
        line_no += 1;
        let line = String::from_utf8_lossy(&bytes[pos..pos + len])
            .trim_end_matches('\r')
            .to_string();
        pos += len + 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["ply"] if line_no == 1 => {}
            ["format", f, _version] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLittleEndian,
                    "binary_big_endian" => Format::BinaryBigEndian,
                    other => return Err(header_err(line_no, format!("unknown format `{other}`"))),
                });
            }
            ["comment", ..] | ["obj_info", ..] | [] => {}
            ["element", name, count] => {
                let count = count.parse::<usize>().map_err(|_| {
                    header_err(line_no, format!("element count `{count}` is not a number"))
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", rest @ ..] => {
                let Some(el) = elements.last_mut() else {
                    return Err(header_err(line_no, "a property before any element".into()));
                };
                let ty = |s: &str| {
                    Scalar::parse(s)
                        .ok_or_else(|| header_err(line_no, format!("unknown property type `{s}`")))
                };
                let prop = match rest {
                    ["list", count, value, name] => Property {
                        name: name.to_string(),
                        list: Some(ty(count)?),
                        value: ty(value)?,
                    },
                    [value, name] => Property {
                        name: name.to_string(),
                        list: None,
                        value: ty(value)?,
                    },
                    _ => {
                        return Err(header_err(
                            line_no,
                            format!("malformed property line `{line}`"),
                        ))
                    }
                };
                el.properties.push(prop);
            }
            ["end_header"] => break,
            _ => {
                return Err(header_err(
                    line_no,
                    format!("unexpected header line `{line}`"),
                ))
            }
        }
    }
    let format =
        format.ok_or_else(|| LoadError::file(path, "the PLY header has no `format` line"))?;
    Ok((format, elements, pos))
}

/// Reads an OFF file (`OFF`, counts, vertices, then faces as `n i0 i1 …`).
pub fn load_off(path: &Path) -> Result<Mesh, LoadError> {
    let bytes = read_maybe_gzipped(path)?;
    // Lossy: what OFF text means is numbers, so bytes that are not UTF-8 (in comments, as older
    // exporters write them in Latin-1) change nothing, and one inside a number is reported at
    // its line and column by the parser, like any other malformed number.
    parse_off(&String::from_utf8_lossy(&bytes), path)
}

/// Parses OFF text; `path` names the file in errors. Comments (`#` to end of line) are skipped;
/// anything after a face's indices on its line (a per-face colour) is ignored.
pub fn parse_off(src: &str, path: &Path) -> Result<Mesh, LoadError> {
    // Tokens with their byte ranges and line numbers, comments removed.
    let mut tokens = Vec::new();
    let mut offset = 0;
    for (line_idx, line) in src.split_inclusive('\n').enumerate() {
        let body = line.split('#').next().unwrap_or("");
        let mut i = 0;
        for word in body.split_ascii_whitespace() {
            let at = body[i..].find(word).map_or(i, |k| i + k);
            tokens.push((word, offset + at..offset + at + word.len(), line_idx));
            i = at + word.len();
        }
        offset += line.len();
    }
    let mut k = 0;
    let end = src.len()..src.len();
    match tokens.first() {
        Some((w, _, _)) if *w == "OFF" => {
            k += 1;
            if let Some((w, span, _)) = tokens.get(1).filter(|t| t.0 == "BINARY") {
                return Err(LoadError::at(
                    path,
                    src,
                    span.clone(),
                    format!("`OFF {w}`: binary OFF is not supported (write text OFF, or PLY)"),
                ));
            }
        }
        Some((w, span, _)) => {
            return Err(LoadError::at(
                path,
                src,
                span.clone(),
                format!(
                    "expected `OFF`, found `{w}` (the COFF/NOFF/4OFF variants are not supported)"
                ),
            ))
        }
        None => return Err(LoadError::file(path, "the OFF file is empty")),
    }
    let mut next_num = |what: &str| -> Result<(f64, std::ops::Range<usize>, usize), LoadError> {
        let Some((w, span, line)) = tokens.get(k).cloned() else {
            return Err(LoadError::at(
                path,
                src,
                end.clone(),
                format!("the file ends where {what} was expected"),
            ));
        };
        k += 1;
        w.parse::<f64>()
            .map(|v| (v, span.clone(), line))
            .map_err(|_| LoadError::at(path, src, span, format!("expected {what}, found `{w}`")))
    };
    let (nv, _, _) = next_num("the vertex count")?;
    let (nf, _, _) = next_num("the face count")?;
    next_num("the edge count")?;
    let (nv, nf) = (nv as usize, nf as usize);
    let mut mesh = Mesh::default();
    for i in 0..nv {
        let mut p = [0f32; 3];
        for c in &mut p {
            let (v, span, _) = next_num("a vertex coordinate")?;
            if !(v as f32).is_finite() {
                return Err(LoadError::at(
                    path,
                    src,
                    span,
                    format!("vertex {i}: coordinate {v} is not a finite number"),
                ));
            }
            *c = v as f32;
        }
        mesh.positions.push(Vec3::from_array(p));
    }
    let mut face_line = usize::MAX;
    let mut i = 0;
    while i < nf {
        let (n, span, line) = next_num("a face's vertex count")?;
        if line == face_line {
            // The rest of the previous face's line: a colour, not a face.
            continue;
        }
        face_line = line;
        if n < 3.0 || n.fract() != 0.0 {
            return Err(LoadError::at(
                path,
                src,
                span,
                format!("face {i}: a face needs a whole number ≥ 3 of vertices, found {n}"),
            ));
        }
        let (mut first, mut prev) = (0, 0);
        for j in 0..n as usize {
            let (v, span, _) = next_num("a vertex index")?;
            if v < 0.0 || v >= nv as f64 || v.fract() != 0.0 {
                return Err(LoadError::at(
                    path,
                    src,
                    span,
                    format!(
                        "face {i}: vertex index {v} is out of range: the mesh has {nv} vertices"
                    ),
                ));
            }
            let v = v as u32;
            match j {
                0 => first = v,
                1 => {}
                _ => mesh.indices.push([first, prev, v]),
            }
            prev = v;
        }
        i += 1;
    }
    if mesh.indices.is_empty() {
        return Err(LoadError::file(path, "the OFF file has no faces"));
    }
    mesh.validate()
        .map_err(|e| LoadError::file(path, format!("bad mesh: {e}")))?;
    Ok(mesh)
}
