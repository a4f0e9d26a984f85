//! Stage 8 — PLY (Stanford polygon files), ASCII and binary in both byte orders, read by
//! hand: one pass over the bytes, no per-element allocation.
//!
//! | PLY element / property | mapped to |
//! |---|---|
//! | `vertex` `x y z` | position (any numeric type) |
//! | `vertex` `nx ny nz` | vertex normal |
//! | `vertex` `u v` / `s t` / `texture_u texture_v` / `texture_s texture_t` | uv (`v` up) |
//! | `vertex` `red green blue` | vertex colour: integers are 8-bit sRGB (0–255, decoded to linear), floats are linear 0–1 |
//! | `face` list `vertex_indices` / `vertex_index` | polygon, fan-triangulated `(0, k, k+1)` in file order, so triangle `i` is the `i`-th of that fan |
//! | any other element or property | read past and ignored |
//!
//! Types: `char uchar short ushort int uint float double` and their `int8 … float64`
//! names. The header may be at most 64 KiB. A header's element counts are never trusted
//! for allocation: storage grows with the data actually read, capped by what the remaining
//! bytes can hold. Truncated data, an index out of range or a negative one is an error
//! naming the file and the byte (binary) or line (ASCII); faces with fewer than 3 vertices
//! are skipped and counted.

use super::{LoadedMesh, MeshFileError, MeshOptions, Result, finish, read_file};
use crate::geometry::Mesh;
use crate::math::{Color, Vec3};
use crate::shading::srgb_to_linear;
use glam::Vec2;
use std::path::Path;

const MAX_HEADER: usize = 64 * 1024;

/// Loads a PLY file.
pub fn load(path: &Path, options: MeshOptions) -> Result<LoadedMesh> {
    let bytes = read_file(path)?;
    let mut warnings = Vec::new();
    let (mesh, skipped) = parse_warning(path, &bytes, &mut warnings)?;
    let mesh = finish(path, mesh, skipped, options, &mut warnings)?;
    Ok(LoadedMesh { mesh, warnings })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLe,
    BinaryBe,
}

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
    fn from_name(s: &str) -> Option<Scalar> {
        Some(match s {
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

    fn is_float(self) -> bool {
        matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// Reads one value; precondition: `b.len() >= self.size()`.
    #[inline(always)]
    fn read(self, b: &[u8], big: bool) -> f64 {
        macro_rules! get {
            ($t:ty, $n:expr) => {{
                let a: [u8; $n] = b[..$n].try_into().unwrap_or([0; $n]);
                (if big {
                    <$t>::from_be_bytes(a)
                } else {
                    <$t>::from_le_bytes(a)
                }) as f64
            }};
        }
        match self {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => get!(i16, 2),
            Scalar::U16 => get!(u16, 2),
            Scalar::I32 => get!(i32, 4),
            Scalar::U32 => get!(u32, 4),
            Scalar::F32 => get!(f32, 4),
            Scalar::F64 => get!(f64, 8),
        }
    }
}

#[derive(Clone, Debug)]
enum Property {
    Scalar(Scalar),
    /// A list: the type of its count, then of its items.
    List(Scalar, Scalar),
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<(String, Property)>,
}

struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Byte offset where the data starts.
    body: usize,
}

fn parse_header(path: &Path, bytes: &[u8], warnings: &mut Vec<String>) -> Result<Header> {
    let err_line = |line: usize, m: String| MeshFileError::at_line(path, line, m);
    if !bytes.starts_with(b"ply") {
        return Err(MeshFileError::new(
            path,
            "not a PLY file (it must start with `ply`)",
        ));
    }
    let limit = bytes.len().min(MAX_HEADER);
    let end = bytes[..limit]
        .windows(10)
        .position(|w| w == b"end_header")
        .ok_or_else(|| {
            MeshFileError::new(
                path,
                format!("no `end_header` in the first {MAX_HEADER} bytes (truncated or not PLY)"),
            )
        })?;
    // The data starts after the end_header line's newline (\n or \r\n).
    let mut body = end + 10;
    while body < bytes.len() && bytes[body] != b'\n' {
        if !matches!(bytes[body], b'\r' | b' ' | b'\t') {
            return Err(MeshFileError::new(path, "junk after `end_header`"));
        }
        body += 1;
    }
    body += 1;
    let text = String::from_utf8_lossy(&bytes[..end]);
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words.as_slice() {
            [] | ["ply"] => {}
            ["comment" | "obj_info", ..] => {}
            ["format", f, version] => {
                if *version != "1.0" {
                    return Err(err_line(
                        line_no,
                        format!("unsupported PLY version {version}"),
                    ));
                }
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLe,
                    "binary_big_endian" => Format::BinaryBe,
                    other => return Err(err_line(line_no, format!("unknown format `{other}`"))),
                });
            }
            ["element", name, count] => {
                let count = count
                    .parse::<u64>()
                    .map_err(|_| err_line(line_no, format!("bad element count `{count}`")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", "list", count_ty, item_ty, name] => {
                let (Some(c), Some(t)) = (Scalar::from_name(count_ty), Scalar::from_name(item_ty))
                else {
                    return Err(err_line(line_no, format!("unknown type in `{line}`")));
                };
                if c.is_float() {
                    return Err(err_line(
                        line_no,
                        "a list count must be an integer type".into(),
                    ));
                }
                elements
                    .last_mut()
                    .ok_or_else(|| err_line(line_no, "property before any element".into()))?
                    .properties
                    .push((name.to_string(), Property::List(c, t)));
            }
            ["property", ty, name] => {
                let t = Scalar::from_name(ty)
                    .ok_or_else(|| err_line(line_no, format!("unknown property type `{ty}`")))?;
                elements
                    .last_mut()
                    .ok_or_else(|| err_line(line_no, "property before any element".into()))?
                    .properties
                    .push((name.to_string(), Property::Scalar(t)));
            }
            // A line that starts with no keyword of the header, nor a word within two
            // edits of one (a misspelt `property` would change how the data is read), is
            // text a writer left out of a comment (Blender 2.47 wrote a bare "Created by
            // Blender3D …" line): it is skipped as a comment, with a warning.
            [first, ..] if !near_keyword(first) => {
                warnings.push(format!(
                    "{}:{line_no}: `{}` is not a PLY header line; read as a comment",
                    path.display(),
                    line.trim()
                ));
            }
            _ => {
                return Err(err_line(
                    line_no,
                    format!("cannot read header line `{line}`"),
                ));
            }
        }
    }
    let format = format.ok_or_else(|| MeshFileError::new(path, "header has no `format` line"))?;
    Ok(Header {
        format,
        elements,
        body,
    })
}

/// Whether `word` is a header keyword or within two edits of one.
fn near_keyword(word: &str) -> bool {
    [
        "format",
        "element",
        "property",
        "comment",
        "obj_info",
        "end_header",
    ]
    .iter()
    .any(|k| edit_distance(&word.to_ascii_lowercase(), k) <= 2)
}

/// Levenshtein distance (insertions, deletions, substitutions), by bytes.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, &ca) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (row[j + 1] + 1)
                .min(row[j] + 1)
                .min(diag + usize::from(ca != cb));
            diag = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// Where the properties the renderer uses sit in a vertex.
#[derive(Default)]
struct VertexLayout {
    position: [Option<usize>; 3],
    normal: [Option<usize>; 3],
    uv: [Option<usize>; 2],
    color: [Option<usize>; 3],
}

impl VertexLayout {
    fn of(e: &Element) -> VertexLayout {
        let find = |names: &[&str]| {
            e.properties
                .iter()
                .position(|(n, _)| names.contains(&n.as_str()))
        };
        VertexLayout {
            position: [find(&["x"]), find(&["y"]), find(&["z"])],
            normal: [find(&["nx"]), find(&["ny"]), find(&["nz"])],
            uv: [
                find(&["u", "s", "texture_u", "texture_s"]),
                find(&["v", "t", "texture_v", "texture_t"]),
            ],
            color: [
                find(&["red", "r", "diffuse_red"]),
                find(&["green", "g", "diffuse_green"]),
                find(&["blue", "b", "diffuse_blue"]),
            ],
        }
    }
}

/// Reads the values of one element into `values` (one per scalar property; lists go to
/// `list`, only the first list of the element is kept). Implemented per format.
trait Reader {
    /// Position for error messages.
    fn location(&self, path: &Path) -> MeshFileError;
    fn scalar(&mut self, t: Scalar) -> std::result::Result<f64, String>;
    /// Bytes left to read.
    fn remaining(&self) -> usize;
    /// The fewest bytes one value of type `t` can take.
    fn min_bytes(&self, t: Scalar) -> usize;
    /// Binary formats: the next `len` bytes (not yet consumed) and whether they are
    /// big-endian; `None` for ASCII or when fewer bytes remain.
    fn peek_raw(&self, _len: usize) -> Option<(&[u8], bool)> {
        None
    }
    /// Consumes `len` bytes seen through [`Reader::peek_raw`].
    fn skip(&mut self, _len: usize) {}
}

struct Binary<'a> {
    bytes: &'a [u8],
    pos: usize,
    big: bool,
}

impl Reader for Binary<'_> {
    fn location(&self, path: &Path) -> MeshFileError {
        MeshFileError::at_byte(path, self.pos as u64, "")
    }
    #[inline]
    fn scalar(&mut self, t: Scalar) -> std::result::Result<f64, String> {
        let n = t.size();
        match self.bytes.get(self.pos..self.pos + n) {
            Some(b) => {
                self.pos += n;
                Ok(t.read(b, self.big))
            }
            None => Err("the file ends early (truncated data)".into()),
        }
    }
    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }
    fn min_bytes(&self, t: Scalar) -> usize {
        t.size()
    }
    fn peek_raw(&self, len: usize) -> Option<(&[u8], bool)> {
        let end = self.pos.checked_add(len)?;
        Some((self.bytes.get(self.pos..end)?, self.big))
    }
    fn skip(&mut self, len: usize) {
        self.pos += len;
    }
}

struct Ascii<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl Reader for Ascii<'_> {
    fn location(&self, path: &Path) -> MeshFileError {
        MeshFileError::at_line(path, self.line, "")
    }
    #[inline]
    fn scalar(&mut self, t: Scalar) -> std::result::Result<f64, String> {
        let b = self.bytes;
        while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
            if b[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        if start == self.pos {
            return Err("the file ends early (truncated data)".into());
        }
        let word = std::str::from_utf8(&b[start..self.pos]).unwrap_or("");
        let v: f64 = if t.is_float() {
            word.parse()
                .map_err(|_| format!("`{word}` is not a number"))?
        } else {
            word.parse::<i64>()
                .map_err(|_| format!("`{word}` is not an integer"))? as f64
        };
        Ok(v)
    }
    fn remaining(&self) -> usize {
        // The last value may end the file without a separator.
        self.bytes.len().saturating_sub(self.pos) + 1
    }
    fn min_bytes(&self, _t: Scalar) -> usize {
        2 // a digit and a separator
    }
}

/// Parses a PLY file: the mesh (not yet repaired) and the number of faces with fewer than
/// 3 vertices that were skipped.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<(Mesh, usize)> {
    parse_warning(path, bytes, &mut Vec::new())
}

/// [`parse`], telling in `warnings` what was read leniently (header lines that are not
/// PLY, skipped as comments).
pub fn parse_warning(
    path: &Path,
    bytes: &[u8],
    warnings: &mut Vec<String>,
) -> Result<(Mesh, usize)> {
    let header = parse_header(path, bytes, warnings)?;
    let start = header.body.min(bytes.len());
    match header.format {
        Format::Ascii => {
            let line = bytes[..start].iter().filter(|&&b| b == b'\n').count() + 1;
            let mut r = Ascii {
                bytes,
                pos: start,
                line,
            };
            read_body(path, &header, &mut r)
        }
        Format::BinaryLe | Format::BinaryBe => {
            let mut r = Binary {
                bytes,
                pos: start,
                big: header.format == Format::BinaryBe,
            };
            read_body(path, &header, &mut r)
        }
    }
}

fn read_body<R: Reader>(path: &Path, header: &Header, r: &mut R) -> Result<(Mesh, usize)> {
    let mut mesh = Mesh::default();
    let mut skipped = 0usize;
    let mut seen_vertex = false;
    let mut seen_face = false;
    let fail = |r: &R, msg: String| -> MeshFileError {
        let mut e = r.location(path);
        e.message = msg;
        e
    };
    for e in &header.elements {
        let is_vertex = e.name == "vertex" && !seen_vertex;
        let is_face = e.name == "face" && !seen_face;
        seen_vertex |= is_vertex;
        seen_face |= is_face;
        // The smallest size one element can take bounds how many the rest of the file
        // can hold; a header claiming more is refused before anything is allocated.
        let min_size: usize = e
            .properties
            .iter()
            .map(|(_, p)| match p {
                Property::Scalar(t) => r.min_bytes(*t),
                Property::List(c, _) => r.min_bytes(*c),
            })
            .sum::<usize>()
            .max(1);
        let fits = (r.remaining() / min_size) as u64;
        if e.count > fits {
            return Err(fail(
                r,
                format!(
                    "header claims {} `{}` elements, but the rest of the file can hold at most {fits} (truncated?)",
                    e.count, e.name
                ),
            ));
        }
        let count = e.count as usize;
        let layout = VertexLayout::of(e);
        let has = |slots: &[Option<usize>]| slots.iter().all(Option::is_some);
        let index_list = e.properties.iter().position(|(n, p)| {
            matches!(p, Property::List(..)) && (n == "vertex_indices" || n == "vertex_index")
        });
        if is_vertex {
            if !has(&layout.position) {
                return Err(MeshFileError::new(
                    path,
                    "the vertex element has no x, y, z properties",
                ));
            }
            mesh.positions.reserve(count);
            if has(&layout.normal) {
                mesh.normals.reserve(count);
            }
            if has(&layout.uv) {
                mesh.uvs.reserve(count);
            }
            if has(&layout.color) {
                mesh.colors.reserve(count);
            }
        }
        if is_face && index_list.is_none() {
            return Err(MeshFileError::new(
                path,
                "the face element has no vertex_indices list",
            ));
        }
        if is_face {
            mesh.triangles.reserve(count);
        }
        // Binary fast paths (one parallel pass, no per-element work beyond decoding):
        // vertices of fixed-size scalars, and faces that are all triangles.
        if is_vertex && fast_vertices(e, &layout, count, r, &mut mesh) {
            continue;
        }
        if is_face && index_list == Some(0) && e.properties.len() == 1 {
            let Property::List(ct, it) = e.properties[0].1 else {
                unreachable!("index_list is a list")
            };
            if fast_triangles(ct, it, count, r, &mut mesh) {
                continue;
            }
        }
        let n_props = e.properties.len();
        let mut values = vec![0.0f64; n_props];
        let mut color_ints = [false; 3];
        for (k, slot) in layout.color.iter().enumerate() {
            if let Some(i) = slot {
                color_ints[k] = matches!(e.properties[*i].1, Property::Scalar(t) if !t.is_float());
            }
        }
        let mut poly: Vec<u32> = Vec::new();
        for element_index in 0..count {
            for (pi, (_, p)) in e.properties.iter().enumerate() {
                match *p {
                    Property::Scalar(t) => values[pi] = r.scalar(t).map_err(|m| fail(r, m))?,
                    Property::List(ct, it) => {
                        let n = r.scalar(ct).map_err(|m| fail(r, m))?;
                        if n < 0.0 {
                            return Err(fail(r, format!("negative list length {n}")));
                        }
                        let n = n as usize;
                        let keep = is_face && Some(pi) == index_list;
                        if keep {
                            poly.clear();
                        }
                        for _ in 0..n {
                            let v = r.scalar(it).map_err(|m| fail(r, m))?;
                            if keep {
                                if !(v >= 0.0 && v < u32::MAX as f64) || v.fract() != 0.0 {
                                    return Err(fail(
                                        r,
                                        format!(
                                            "face {element_index} has vertex index {v}, which is not a valid index"
                                        ),
                                    ));
                                }
                                poly.push(v as u32);
                            }
                        }
                    }
                }
            }
            if is_vertex {
                let get = |slot: Option<usize>| slot.map_or(0.0, |i| values[i]) as f32;
                let [x, y, z] = layout.position;
                mesh.positions.push(Vec3::new(get(x), get(y), get(z)));
                if has(&layout.normal) {
                    let [x, y, z] = layout.normal;
                    mesh.normals.push(Vec3::new(get(x), get(y), get(z)));
                }
                if has(&layout.uv) {
                    mesh.uvs
                        .push(Vec2::new(get(layout.uv[0]), get(layout.uv[1])));
                }
                if has(&layout.color) {
                    let mut c = [0.0f32; 3];
                    for k in 0..3 {
                        let v = get(layout.color[k]);
                        c[k] = if color_ints[k] {
                            srgb_to_linear((v / 255.0).clamp(0.0, 1.0))
                        } else {
                            v
                        };
                    }
                    mesh.colors.push(Color::from_array(c));
                }
            } else if is_face {
                if poly.len() < 3 {
                    skipped += 1;
                    continue;
                }
                for k in 1..poly.len() - 1 {
                    mesh.triangles.push([poly[0], poly[k], poly[k + 1]]);
                }
            }
        }
    }
    if !seen_vertex {
        return Err(MeshFileError::new(path, "the file has no vertex element"));
    }
    Ok((mesh, skipped))
}

/// Decodes a binary vertex element whose properties are all scalars in parallel; `false`
/// (nothing consumed) when the element or format does not allow it.
fn fast_vertices<R: Reader>(
    e: &Element,
    layout: &VertexLayout,
    count: usize,
    r: &mut R,
    mesh: &mut Mesh,
) -> bool {
    use rayon::prelude::*;
    let mut offsets = Vec::with_capacity(e.properties.len());
    let mut stride = 0;
    for (_, p) in &e.properties {
        let Property::Scalar(t) = p else {
            return false;
        };
        offsets.push((stride, *t));
        stride += t.size();
    }
    let Some(len) = count.checked_mul(stride) else {
        return false;
    };
    let Some((block, big)) = r.peek_raw(len) else {
        return false;
    };
    if stride == 0 {
        return false;
    }
    let get = |v: &[u8], slot: Option<usize>| -> f32 {
        slot.map_or(0.0, |i| {
            let (o, t) = offsets[i];
            t.read(&v[o..], big) as f32
        })
    };
    let has = |slots: &[Option<usize>]| slots.iter().all(Option::is_some);
    let chunks = || block.par_chunks_exact(stride);
    let [x, y, z] = layout.position;
    chunks()
        .map(|v| Vec3::new(get(v, x), get(v, y), get(v, z)))
        .collect_into_vec(&mut mesh.positions);
    if has(&layout.normal) {
        let [x, y, z] = layout.normal;
        chunks()
            .map(|v| Vec3::new(get(v, x), get(v, y), get(v, z)))
            .collect_into_vec(&mut mesh.normals);
    }
    if has(&layout.uv) {
        let [u, w] = layout.uv;
        chunks()
            .map(|v| Vec2::new(get(v, u), get(v, w)))
            .collect_into_vec(&mut mesh.uvs);
    }
    if has(&layout.color) {
        let ints = layout
            .color
            .map(|s| s.is_some_and(|i| !offsets[i].1.is_float()));
        chunks()
            .map(|v| {
                let mut c = [0.0f32; 3];
                for k in 0..3 {
                    let x = get(v, layout.color[k]);
                    c[k] = if ints[k] {
                        srgb_to_linear((x / 255.0).clamp(0.0, 1.0))
                    } else {
                        x
                    };
                }
                Color::from_array(c)
            })
            .collect_into_vec(&mut mesh.colors);
    }
    r.skip(len);
    true
}

/// Decodes a binary face element of only an index list in parallel, if every face is a
/// triangle with valid indices; `false` (nothing consumed) otherwise, and the general
/// reader then finds and reports what is different.
fn fast_triangles<R: Reader>(
    count_type: Scalar,
    item: Scalar,
    count: usize,
    r: &mut R,
    mesh: &mut Mesh,
) -> bool {
    use rayon::prelude::*;
    let record = count_type.size() + 3 * item.size();
    let Some(len) = count.checked_mul(record) else {
        return false;
    };
    let Some((block, big)) = r.peek_raw(len) else {
        return false;
    };
    // If record k starts with the count 3, record k + 1 starts `record` bytes later: so
    // checking every count at its stride proves the layout.
    let all_triangles = block
        .par_chunks_exact(record)
        .all(|f| count_type.read(f, big) == 3.0);
    if !all_triangles {
        return false;
    }
    let c = count_type.size();
    let s = item.size();
    let valid = |v: f64| v >= 0.0 && v < u32::MAX as f64 && v.fract() == 0.0;
    let tris: Option<Vec<[u32; 3]>> = block
        .par_chunks_exact(record)
        .map(|f| {
            let a = item.read(&f[c..], big);
            let b = item.read(&f[c + s..], big);
            let d = item.read(&f[c + 2 * s..], big);
            (valid(a) && valid(b) && valid(d)).then_some([a as u32, b as u32, d as u32])
        })
        .collect();
    match tris {
        Some(t) => {
            mesh.triangles = t;
            r.skip(len);
            true
        }
        None => false,
    }
}

/// Writes a binary little-endian PLY of positions and triangles (for tests and the load
/// benchmark).
pub fn write_binary_le(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        positions.len(),
        triangles.len()
    )
    .into_bytes();
    out.reserve(positions.len() * 12 + triangles.len() * 13);
    for p in positions {
        for c in p.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in triangles {
        out.push(3);
        for i in t {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}
