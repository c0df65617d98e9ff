//! Stanford PLY meshes ([`TriangleMesh::parse_ply`]): the `ascii 1.0`,
//! `binary_little_endian 1.0` and `binary_big_endian 1.0` formats; the `vertex`
//! element's `x y z` (float or double) and optional `nx ny nz`, the `face` element's
//! `vertex_indices` (or `vertex_index`) list, fan-triangulated; every other property
//! and element skipped by its type.
//!
//! Hand-written, like the OBJ reader: every error names the header line or the element
//! and its index, and no buffer is sized by a count read from the file before that
//! count is checked against the file's length.

use glam::{Vec2, Vec3};

use crate::TriangleMesh;

/// Malformed PLY data ([`TriangleMesh::parse_ply`]): `header line N: ...`,
/// `element face 12: ...`, or only what is wrong where neither is to blame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", at.as_deref().map(|w| format!("{w}: ")).unwrap_or_default())]
pub struct PlyError {
    /// `header line N` or `element NAME INDEX` (0-based index), where one is to blame.
    pub at: Option<String>,
    /// What is wrong.
    pub message: String,
}

fn header_error(line: usize, message: impl Into<String>) -> PlyError {
    PlyError {
        at: Some(format!("header line {line}")),
        message: message.into(),
    }
}

fn element_error(element: &str, index: usize, message: impl Into<String>) -> PlyError {
    PlyError {
        at: Some(format!("element {element} {index}")),
        message: message.into(),
    }
}

/// A scalar type of the PLY header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_float(self) -> bool {
        matches!(self, Self::F32 | Self::F64)
    }

    fn name(self) -> &'static str {
        match self {
            Self::I8 => "char",
            Self::U8 => "uchar",
            Self::I16 => "short",
            Self::U16 => "ushort",
            Self::I32 => "int",
            Self::U32 => "uint",
            Self::F32 => "float",
            Self::F64 => "double",
        }
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar(Scalar, String),
    List {
        count: Scalar,
        item: Scalar,
        name: String,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Self::Scalar(_, n) | Self::List { name: n, .. } => n,
        }
    }
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
    /// The header line of the element, then of each property.
    line: usize,
    property_lines: Vec<usize>,
}

impl Element {
    /// The fewest bytes one element takes in the data: each scalar's size (binary) or
    /// one character (ascii), each list's count alone.
    fn min_bytes(&self, ascii: bool) -> usize {
        self.properties
            .iter()
            .map(|p| match p {
                _ if ascii => 1,
                Property::Scalar(s, _) => s.size(),
                Property::List { count, .. } => count.size(),
            })
            .sum()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    Little,
    Big,
}

/// A number read from the data.
#[derive(Clone, Copy, Debug)]
enum Num {
    Int(i64),
    Float(f64),
}

impl Num {
    fn as_f64(self) -> f64 {
        match self {
            Self::Int(i) => i as f64,
            Self::Float(f) => f,
        }
    }
}

/// The data after the header, read value by value.
struct Data<'a> {
    bytes: &'a [u8],
    pos: usize,
    format: Format,
}

/// Why a value could not be read.
enum ReadError {
    End,
    Bad(String),
}

impl<'a> Data<'a> {
    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    fn token(&mut self) -> Option<&'a [u8]> {
        let b = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start).then(|| &b[start..self.pos])
    }

    fn read(&mut self, ty: Scalar) -> Result<Num, ReadError> {
        if self.format == Format::Ascii {
            let t = self.token().ok_or(ReadError::End)?;
            let text = String::from_utf8_lossy(t);
            let bad = || ReadError::Bad(format!("\"{text}\": not a number of type {}", ty.name()));
            return if ty.is_float() {
                text.parse::<f64>().map(Num::Float).map_err(|_| bad())
            } else {
                let v: i64 = text.parse().map_err(|_| bad())?;
                let (lo, hi) = match ty {
                    Scalar::I8 => (i8::MIN as i64, i8::MAX as i64),
                    Scalar::U8 => (0, u8::MAX as i64),
                    Scalar::I16 => (i16::MIN as i64, i16::MAX as i64),
                    Scalar::U16 => (0, u16::MAX as i64),
                    Scalar::I32 => (i32::MIN as i64, i32::MAX as i64),
                    _ => (0, u32::MAX as i64),
                };
                if (lo..=hi).contains(&v) {
                    Ok(Num::Int(v))
                } else {
                    Err(bad())
                }
            };
        }
        let n = ty.size();
        if self.remaining() < n {
            return Err(ReadError::End);
        }
        let mut raw = [0u8; 8];
        raw[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
        self.pos += n;
        if self.format == Format::Big {
            raw[..n].reverse();
        }
        let le2 = [raw[0], raw[1]];
        let le4 = [raw[0], raw[1], raw[2], raw[3]];
        Ok(match ty {
            Scalar::I8 => Num::Int(raw[0] as i8 as i64),
            Scalar::U8 => Num::Int(raw[0] as i64),
            Scalar::I16 => Num::Int(i16::from_le_bytes(le2) as i64),
            Scalar::U16 => Num::Int(u16::from_le_bytes(le2) as i64),
            Scalar::I32 => Num::Int(i32::from_le_bytes(le4) as i64),
            Scalar::U32 => Num::Int(u32::from_le_bytes(le4) as i64),
            Scalar::F32 => Num::Float(f32::from_le_bytes(le4) as f64),
            Scalar::F64 => Num::Float(f64::from_le_bytes(raw)),
        })
    }
}

/// The header: the format, the elements, and where the data starts.
fn parse_header(bytes: &[u8]) -> Result<(Format, Vec<Element>, usize), PlyError> {
    let mut pos = 0;
    let mut line = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len() {
            return Err(PlyError {
                at: None,
                message: if line == 0 {
                    "empty file: not a PLY file".into()
                } else {
                    format!("the header has no end_header line (the file ends at line {line})")
                },
            });
        }
        line += 1;
        let end = bytes[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i);
        let raw = &bytes[pos..end];
        pos = (end + 1).min(bytes.len());
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(header_error(
                line,
                if line == 1 {
                    "not a PLY file (the first line must be \"ply\")"
                } else {
                    "not ASCII text"
                },
            ));
        };
        let text = text.trim_end_matches('\r');
        if line == 1 {
            if text.trim_end() != "ply" {
                return Err(header_error(
                    line,
                    "not a PLY file (the first line must be \"ply\")",
                ));
            }
            continue;
        }
        let mut t = text.split_whitespace();
        let Some(keyword) = t.next() else {
            continue; // a blank line
        };
        let bad = |m: String| header_error(line, m);
        let mut word = |what: &str| {
            t.next()
                .ok_or_else(|| header_error(line, format!("{keyword}: missing {what}")))
        };
        match keyword {
            "comment" | "obj_info" => continue,
            "format" => {
                if format.is_some() {
                    return Err(bad("a second format line".into()));
                }
                let f = match word("the format")? {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    other => {
                        return Err(bad(format!(
                            "unknown format \"{other}\" (ascii, binary_little_endian or \
                             binary_big_endian)"
                        )))
                    }
                };
                let version = word("the version")?;
                if version != "1.0" {
                    return Err(bad(format!("format version {version}: only 1.0 is read")));
                }
                format = Some(f);
            }
            "element" => {
                if format.is_none() {
                    return Err(bad("element before the format line".into()));
                }
                let name = word("the element's name")?.to_owned();
                let n = word("the element's count")?;
                let count = n
                    .parse::<usize>()
                    .map_err(|_| bad(format!("element {name}: count \"{n}\" is not a number")))?;
                elements.push(Element {
                    name,
                    count,
                    properties: Vec::new(),
                    line,
                    property_lines: Vec::new(),
                });
            }
            "property" => {
                let scalar = |name: &str| {
                    Scalar::parse(name).ok_or_else(|| {
                        header_error(
                            line,
                            format!(
                                "unknown property type \"{name}\" (char, uchar, short, ushort, \
                                 int, uint, float, double, or int8 ... float64)"
                            ),
                        )
                    })
                };
                let ty = word("the property's type")?;
                let p = if ty == "list" {
                    let count = scalar(word("the list's count type")?)?;
                    let item = scalar(word("the list's item type")?)?;
                    if count.is_float() {
                        return Err(bad(format!(
                            "a list's count type must be an integer, not {}",
                            count.name()
                        )));
                    }
                    Property::List {
                        count,
                        item,
                        name: word("the property's name")?.to_owned(),
                    }
                } else {
                    Property::Scalar(scalar(ty)?, word("the property's name")?.to_owned())
                };
                let Some(el) = elements.last_mut() else {
                    return Err(bad("property before any element".into()));
                };
                el.properties.push(p);
                el.property_lines.push(line);
            }
            "end_header" => break,
            other => return Err(bad(format!("unknown header keyword \"{other}\""))),
        }
        if let Some(extra) = t.next() {
            return Err(bad(format!("{keyword}: unexpected \"{extra}\"")));
        }
    }
    let format = format.ok_or_else(|| PlyError {
        at: None,
        message: "the header has no format line".into(),
    })?;
    Ok((format, elements, pos))
}

/// Where the vertex element's positions and normals are among its properties.
struct VertexLayout {
    xyz: [usize; 3],
    normal: Option<[usize; 3]>,
    texcoord: Option<[usize; 2]>,
}

fn vertex_layout(el: &Element) -> Result<VertexLayout, PlyError> {
    let find = |name: &str| -> Result<Option<usize>, PlyError> {
        let Some(i) = el.properties.iter().position(|p| p.name() == name) else {
            return Ok(None);
        };
        match &el.properties[i] {
            Property::Scalar(s, _) if s.is_float() => Ok(Some(i)),
            Property::Scalar(s, _) => Err(header_error(
                el.property_lines[i],
                format!(
                    "element vertex: property {name} is {}: it must be float or double",
                    s.name()
                ),
            )),
            Property::List { .. } => Err(header_error(
                el.property_lines[i],
                format!("element vertex: property {name} is a list: it must be float or double"),
            )),
        }
    };
    let mut xyz = [0; 3];
    for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
        xyz[k] = find(name)?.ok_or_else(|| {
            header_error(el.line, format!("element vertex has no property {name}"))
        })?;
    }
    let n = [find("nx")?, find("ny")?, find("nz")?];
    let normal = match n {
        [Some(a), Some(b), Some(c)] => Some([a, b, c]),
        _ => None,
    };
    // Texture coordinates by any of the names Mitsuba's reader knows.
    let mut texcoord = None;
    for (u, v) in [
        ("u", "v"),
        ("s", "t"),
        ("texture_u", "texture_v"),
        ("texture_s", "texture_t"),
    ] {
        if let (Some(a), Some(b)) = (find(u)?, find(v)?) {
            texcoord = Some([a, b]);
            break;
        }
    }
    Ok(VertexLayout {
        xyz,
        normal,
        texcoord,
    })
}

fn face_list(el: &Element) -> Result<usize, PlyError> {
    let i = ["vertex_indices", "vertex_index"]
        .iter()
        .find_map(|n| el.properties.iter().position(|p| p.name() == *n))
        .ok_or_else(|| {
            header_error(
                el.line,
                "element face has no list property vertex_indices (or vertex_index)",
            )
        })?;
    match &el.properties[i] {
        Property::List { item, .. } if !item.is_float() => Ok(i),
        _ => Err(header_error(
            el.property_lines[i],
            format!(
                "element face: property {} must be a list of integers",
                el.properties[i].name()
            ),
        )),
    }
}

impl TriangleMesh {
    /// Parses the bytes of a PLY file: format `ascii`, `binary_little_endian` or
    /// `binary_big_endian` 1.0; the `vertex` element's `x y z` (float or double) and
    /// `nx ny nz` where it has all three; the `face` element's list `vertex_indices`
    /// (or `vertex_index`) of integers, each face fan-triangulated from its first
    /// corner; every other property and element skipped by its type (any of `char
    /// uchar short ushort int uint float double`, `int8` ... `float64`). No vertex is
    /// merged with another (as Mitsuba's reader). Zero-area faces are kept (they are
    /// never hit). Header errors name their line; data errors (the file ending early,
    /// a face of fewer than 3 corners, an index out of range, a position or normal
    /// that is not finite, a malformed ascii number) name the element and its 0-based
    /// index.
    pub fn parse_ply(bytes: &[u8]) -> Result<Self, PlyError> {
        let (format, elements, start) = parse_header(bytes)?;
        let ascii = format == Format::Ascii;
        let find = |name: &str| elements.iter().find(|e| e.name == name);
        let no = |what: &str| PlyError {
            at: None,
            message: format!("the header has no {what} element"),
        };
        let vertex = find("vertex").ok_or_else(|| no("vertex"))?;
        let face = find("face").ok_or_else(|| no("face"))?;
        if elements.iter().filter(|e| e.name == "vertex").count() > 1
            || elements.iter().filter(|e| e.name == "face").count() > 1
        {
            return Err(PlyError {
                at: None,
                message: "the header has two vertex or two face elements".into(),
            });
        }
        let layout = vertex_layout(vertex)?;
        let list = face_list(face)?;
        let vertices = vertex.count;
        if vertices > u32::MAX as usize {
            return Err(header_error(
                vertex.line,
                format!("{vertices} vertices: at most {} are read", u32::MAX),
            ));
        }
        let mut data = Data {
            bytes,
            pos: start,
            format,
        };
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let mut texcoords = Vec::new();
        let mut indices = Vec::new();
        let mut row: Vec<f64> = Vec::new();
        let mut corners: Vec<u32> = Vec::new();
        // The fewest bytes the elements after each one take.
        let mut after = vec![0usize; elements.len()];
        for k in (1..elements.len()).rev() {
            let e = &elements[k];
            after[k - 1] = after[k].saturating_add(e.count.saturating_mul(e.min_bytes(ascii)));
        }
        for (el, after) in elements.iter().zip(after) {
            if el.properties.is_empty() {
                continue; // nothing to read, however many
            }
            // Each element takes at least min_bytes: a count the rest of the file
            // cannot hold is truncation, found before anything is sized by it.
            let min = el.min_bytes(ascii);
            let room = data.remaining().saturating_sub(after);
            if el.count > room / min {
                let whole = room / min;
                return Err(element_error(
                    &el.name,
                    whole,
                    format!(
                        "the file ends early: {} {} elements declared, the rest of the file \
                         holds at most {whole}",
                        el.count, el.name
                    ),
                ));
            }
            let is_vertex = std::ptr::eq(el, vertex);
            let is_face = std::ptr::eq(el, face);
            if is_vertex {
                positions.reserve_exact(el.count);
                if layout.normal.is_some() {
                    normals.reserve_exact(el.count);
                }
                if layout.texcoord.is_some() {
                    texcoords.reserve_exact(el.count);
                }
            } else if is_face {
                indices.reserve(el.count.saturating_mul(3));
            }
            for index in 0..el.count {
                let err = |e: ReadError| match e {
                    ReadError::End => {
                        element_error(&el.name, index, "the file ends early (truncated)")
                    }
                    ReadError::Bad(m) => element_error(&el.name, index, m),
                };
                row.clear();
                for (k, p) in el.properties.iter().enumerate() {
                    match p {
                        Property::Scalar(s, _) => {
                            let v = data.read(*s).map_err(err)?;
                            if is_vertex {
                                row.push(v.as_f64());
                            }
                        }
                        Property::List { count, item, .. } => {
                            let n = match data.read(*count).map_err(err)? {
                                Num::Int(n) if n >= 0 => n as usize,
                                v => {
                                    return Err(element_error(
                                        &el.name,
                                        index,
                                        format!("list count {} is negative", v.as_f64()),
                                    ))
                                }
                            };
                            if is_vertex {
                                row.push(f64::NAN); // never a position
                            }
                            let is_corners = is_face && k == list;
                            if is_corners {
                                corners.clear();
                                if n < 3 {
                                    return Err(element_error(
                                        &el.name,
                                        index,
                                        format!("{n} vertices: a face needs at least 3"),
                                    ));
                                }
                            }
                            if !ascii && n.saturating_mul(item.size()) > data.remaining() {
                                return Err(err(ReadError::End));
                            }
                            for _ in 0..n {
                                let v = data.read(*item).map_err(err)?;
                                if is_corners {
                                    let i = match v {
                                        Num::Int(i) => i,
                                        Num::Float(f) => f as i64, // never: integer items
                                    };
                                    if i < 0 || i as usize >= vertices {
                                        return Err(element_error(
                                            &el.name,
                                            index,
                                            format!("index {i} out of range ({vertices} vertices)"),
                                        ));
                                    }
                                    corners.push(i as u32);
                                }
                            }
                            if is_corners {
                                for j in 1..corners.len() - 1 {
                                    indices.extend_from_slice(&[
                                        corners[0],
                                        corners[j],
                                        corners[j + 1],
                                    ]);
                                }
                            }
                        }
                    }
                }
                if is_vertex {
                    let v = |i: [usize; 3]| {
                        Vec3::new(row[i[0]] as f32, row[i[1]] as f32, row[i[2]] as f32)
                    };
                    let p = v(layout.xyz);
                    if !p.is_finite() {
                        return Err(element_error(
                            &el.name,
                            index,
                            format!("position {} {} {} is not finite", p.x, p.y, p.z),
                        ));
                    }
                    positions.push(p);
                    if let Some(n) = layout.normal {
                        let n = v(n);
                        if !n.is_finite() {
                            return Err(element_error(
                                &el.name,
                                index,
                                format!("normal {} {} {} is not finite", n.x, n.y, n.z),
                            ));
                        }
                        normals.push(n);
                    }
                    if let Some([u, v]) = layout.texcoord {
                        let uv = Vec2::new(row[u] as f32, row[v] as f32);
                        if !uv.is_finite() {
                            return Err(element_error(
                                &el.name,
                                index,
                                format!("texture coordinate {} {} is not finite", uv.x, uv.y),
                            ));
                        }
                        // v down the image, as Mitsuba's flip_tex_coords.
                        texcoords.push(Vec2::new(uv.x, 1.0 - uv.y));
                    }
                }
            }
        }
        if ascii {
            if let Some(t) = data.token() {
                return Err(PlyError {
                    at: None,
                    message: format!(
                        "\"{}\" after the last element (more data than the header declares)",
                        String::from_utf8_lossy(t)
                    ),
                });
            }
        }
        if indices.is_empty() {
            return Err(PlyError {
                at: None,
                message: "no faces".into(),
            });
        }
        let mesh = TriangleMesh {
            positions,
            normals,
            texcoords,
            indices,
        };
        mesh.validate().map_err(|e| PlyError {
            at: None,
            message: e.to_string(),
        })?;
        Ok(mesh)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PLY file of `format` with a header `elements` (after the format line) and the
    /// data `ascii` (whitespace-separated numbers, each tagged with its type: `f:1.5`,
    /// `u8:4`, `i32:-1`), written in that format.
    fn ply(format: &str, header: &str, values: &str) -> Vec<u8> {
        let mut out =
            format!("ply\nformat {format} 1.0\ncomment test\n{header}end_header\n").into_bytes();
        for (k, v) in values.split_whitespace().enumerate() {
            let (ty, num) = v.split_once(':').unwrap();
            if format == "ascii" {
                if k > 0 {
                    out.push(b' ');
                }
                out.extend_from_slice(num.as_bytes());
                continue;
            }
            let mut b: Vec<u8> = match ty {
                "f" => num.parse::<f32>().unwrap().to_le_bytes().to_vec(),
                "d" => num.parse::<f64>().unwrap().to_le_bytes().to_vec(),
                "u8" => vec![num.parse::<u8>().unwrap()],
                "i8" => vec![num.parse::<i8>().unwrap() as u8],
                "i16" => num.parse::<i16>().unwrap().to_le_bytes().to_vec(),
                "u16" => num.parse::<u16>().unwrap().to_le_bytes().to_vec(),
                "i32" => num.parse::<i32>().unwrap().to_le_bytes().to_vec(),
                "u32" => num.parse::<u32>().unwrap().to_le_bytes().to_vec(),
                _ => panic!("{ty}"),
            };
            if format == "binary_big_endian" {
                b.reverse();
            }
            out.extend_from_slice(&b);
        }
        if format == "ascii" {
            out.push(b'\n');
        }
        out
    }

    const FORMATS: [&str; 3] = ["ascii", "binary_little_endian", "binary_big_endian"];

    /// A unit square as one quad and a triangle beside it, with a skipped vertex
    /// property (a double and a uchar), a skipped face property (a list of floats), and
    /// skipped elements before and after (one with a list).
    const HEADER: &str =
        "element material 2\nproperty uchar r\nproperty list uint8 float weights\n\
        element vertex 5\nproperty float x\nproperty double confidence\nproperty float y\n\
        property float z\nproperty uchar red\n\
        element face 2\nproperty list uchar int vertex_indices\nproperty list ushort float tex\n\
        element edge 1\nproperty int vertex1\nproperty int32 vertex2\n";
    const VALUES: &str = "u8:7 u8:2 f:0.5 f:0.25  u8:9 u8:0 \
        f:0 d:0.5 f:0 f:0 u8:255  f:1 d:0.5 f:0 f:0 u8:1  f:1 d:1e300 f:1 f:0 u8:1 \
        f:0 d:-3 f:1 f:0 u8:1  f:2 d:0 f:0 f:0.5 u8:0 \
        u8:4 i32:0 i32:1 i32:2 i32:3 u16:0  u8:3 i32:1 i32:4 i32:2 u16:2 f:0.1 f:0.2 \
        i32:0 i32:1";

    #[test]
    fn ascii_and_both_binary_forms_give_the_same_mesh() {
        let meshes: Vec<TriangleMesh> = FORMATS
            .iter()
            .map(|f| {
                TriangleMesh::parse_ply(&ply(f, HEADER, VALUES))
                    .unwrap_or_else(|e| panic!("{f}: {e}"))
            })
            .collect();
        let m = &meshes[0];
        assert_eq!(
            m.positions,
            vec![
                Vec3::ZERO,
                Vec3::X,
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::Y,
                Vec3::new(2.0, 0.0, 0.5)
            ]
        );
        assert!(m.normals.is_empty());
        // The quad fanned from its first corner, then the triangle.
        assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3, 1, 4, 2]);
        assert_eq!(meshes[1], *m);
        assert_eq!(meshes[2], *m);
    }

    #[test]
    fn normals_and_vertex_index_with_other_types() {
        let header = "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n\
            property float nx\nproperty float ny\nproperty float nz\n\
            element face 1\nproperty list int uint vertex_index\n";
        let values = "d:0 d:0 d:0 f:0 f:0 f:1  d:1 d:0 d:0 f:0 f:0 f:1  d:0 d:1 d:0 f:0 f:0 f:1 \
            i32:3 u32:0 u32:1 u32:2";
        for f in FORMATS {
            let m = TriangleMesh::parse_ply(&ply(f, header, values)).unwrap();
            assert_eq!(m.indices, vec![0, 1, 2]);
            assert_eq!(m.normals, vec![Vec3::Z; 3], "{f}");
        }
    }

    #[test]
    fn errors_name_the_header_line_or_the_element() {
        let tri_header = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
            element face 1\nproperty list uchar int vertex_indices\n";
        let tri = "f:0 f:0 f:0 f:1 f:0 f:0 f:0 f:1 f:0 u8:3 i32:0 i32:1 i32:2";
        let err = |bytes: Vec<u8>| TriangleMesh::parse_ply(&bytes).unwrap_err().to_string();
        for f in FORMATS {
            // Truncated: in the last face, and in the vertices.
            let mut b = ply(f, tri_header, tri);
            b.truncate(b.len() - if f == "ascii" { 3 } else { 4 });
            assert_eq!(
                err(b),
                "element face 0: the file ends early (truncated)",
                "{f}"
            );
            let short = tri.split_whitespace().take(5).collect::<Vec<_>>().join(" ");
            let e = err(ply(f, tri_header, &short));
            assert!(
                e.starts_with("element vertex 1: the file ends early"),
                "{f}: {e}"
            );
            // An index out of range, a negative one, a face of two vertices.
            let e = err(ply(f, tri_header, &tri.replace("i32:2", "i32:3")));
            assert_eq!(
                e, "element face 0: index 3 out of range (3 vertices)",
                "{f}"
            );
            let e = err(ply(f, tri_header, &tri.replace("i32:2", "i32:-1")));
            assert_eq!(
                e, "element face 0: index -1 out of range (3 vertices)",
                "{f}"
            );
            let two = tri.replace("u8:3 i32:0 i32:1 i32:2", "u8:2 i32:0 i32:1");
            let e = err(ply(f, tri_header, &two));
            assert_eq!(
                e, "element face 0: 2 vertices: a face needs at least 3",
                "{f}"
            );
            // A NaN position.
            let e = err(ply(f, tri_header, &tri.replacen("f:1", "f:NaN", 1)));
            assert_eq!(e, "element vertex 1: position NaN 0 0 is not finite", "{f}");
        }
        // A vertex count the file cannot hold: found before anything is allocated.
        let huge = tri_header.replace("vertex 3", "vertex 4000000000");
        let e = err(ply("binary_little_endian", &huge, tri));
        assert!(
            e.starts_with(
                "element vertex 4: the file ends early: 4000000000 vertex elements declared"
            ),
            "{e}"
        );
        let huge = tri_header.replace("vertex 3", "vertex 18446744073709551615");
        let e = err(ply("binary_little_endian", &huge, tri));
        assert_eq!(
            e,
            "header line 4: 18446744073709551615 vertices: at most 4294967295 are read"
        );
        // A list count too large for the rest of the file.
        let e = err(ply(
            "binary_big_endian",
            tri_header,
            &tri.replace("u8:3", "u8:200"),
        ));
        assert_eq!(e, "element face 0: the file ends early (truncated)");
        // ascii: a bad number, and data past the declared elements.
        let e = err(ply("ascii", tri_header, &tri.replace("i32:1", "i32:1.5")));
        assert_eq!(e, "element face 0: \"1.5\": not a number of type int");
        let e = err(ply(
            "ascii",
            tri_header,
            &tri.replace("i32:2", "i32:2 u8:3"),
        ));
        assert_eq!(
            e,
            "\"3\" after the last element (more data than the header declares)"
        );
        // Header errors, with their line (the format is line 2, the comment line 3).
        let cases = [
            ("format ascii 1.0", "format binary 1.0", "header line 2: unknown format \"binary\" (ascii, binary_little_endian or binary_big_endian)"),
            ("format ascii 1.0", "format ascii 2.0", "header line 2: format version 2.0: only 1.0 is read"),
            ("property float y", "property real y", "header line 6: unknown property type \"real\""),
            ("property float z", "property int z", "header line 7: element vertex: property z is int: it must be float or double"),
            ("property float z\n", "", "header line 4: element vertex has no property z"),
            ("vertex_indices", "indices", "header line 8: element face has no list property vertex_indices"),
            ("list uchar int", "list float int", "header line 9: a list's count type must be an integer, not float"),
            ("element face 1", "element face x", "header line 8: element face: count \"x\" is not a number"),
            ("end_header", "end_head", "header line 10: unknown header keyword \"end_head\""),
            ("property float x", "property float x extra", "header line 5: property: unexpected \"extra\""),
            ("ply\n", "PLY\n", "header line 1: not a PLY file (the first line must be \"ply\")"),
        ];
        for (from, to, want) in cases {
            let text = String::from_utf8(ply("ascii", tri_header, tri)).unwrap();
            let e = err(text.replacen(from, to, 1).into_bytes());
            assert!(e.starts_with(want), "got  {e}\nwant {want}");
        }
        let text = String::from_utf8(ply("ascii", tri_header, tri)).unwrap();
        let no_face = text.replace(
            "element face 1\nproperty list uchar int vertex_indices\n",
            "",
        );
        assert_eq!(err(no_face.into_bytes()), "the header has no face element");
        let no_end = text.split("end_header").next().unwrap().to_owned();
        assert_eq!(
            err(no_end.into_bytes()),
            "the header has no end_header line (the file ends at line 9)"
        );
        assert_eq!(err(Vec::new()), "empty file: not a PLY file");
        let mut latin1 = text.into_bytes();
        latin1.splice(21..21, *b"comment caf\xe9\n");
        assert_eq!(err(latin1), "header line 3: not ASCII text");
    }

    #[test]
    fn load_ply_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.ply");
        std::fs::write(
            &path,
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
        )
        .unwrap();
        let e = TriangleMesh::load_ply(&path).unwrap_err().to_string();
        assert!(
            e.ends_with("bad.ply: the header has no end_header line (the file ends at line 4)"),
            "{e}"
        );
        let e = TriangleMesh::load_ply(&dir.path().join("none.ply"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("none.ply: cannot read"), "{e}");
    }
}
