//! PLY: reading (ASCII, binary little- and big-endian; any scalar types,
//! extra elements and properties skipped) and writing.

use super::{Mesh, MeshError, malformed, validate, write_file};
use glam::{Vec2, Vec3};
use std::path::Path;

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
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PropKind {
    Scalar(Scalar),
    /// Count type, item type.
    List(Scalar, Scalar),
}

#[derive(Clone, Debug)]
struct Prop {
    name: String,
    kind: PropKind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

/// Reads scalar values from the body of a PLY file.
struct Body<'a> {
    enc: Encoding,
    data: &'a [u8],
    pos: usize,
}

impl Body<'_> {
    /// Next value as f64 (exact for every PLY integer type), or a message.
    #[inline]
    fn read(&mut self, s: Scalar) -> Result<f64, String> {
        if self.enc == Encoding::Ascii {
            return self.read_ascii(s);
        }
        let n = s.size();
        let Some(b) = self.data.get(self.pos..self.pos + n) else {
            return Err("unexpected end of binary data (file truncated)".into());
        };
        self.pos += n;
        let le = self.enc == Encoding::BinaryLe;
        macro_rules! conv {
            ($t:ty, $n:expr) => {{
                let mut a = [0u8; $n];
                a.copy_from_slice(b);
                (if le {
                    <$t>::from_le_bytes(a)
                } else {
                    <$t>::from_be_bytes(a)
                }) as f64
            }};
        }
        Ok(match s {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => conv!(i16, 2),
            Scalar::U16 => conv!(u16, 2),
            Scalar::I32 => conv!(i32, 4),
            Scalar::U32 => conv!(u32, 4),
            Scalar::F32 => conv!(f32, 4),
            Scalar::F64 => conv!(f64, 8),
        })
    }

    fn read_ascii(&mut self, s: Scalar) -> Result<f64, String> {
        let d = self.data;
        let mut i = self.pos;
        while i < d.len() && d[i].is_ascii_whitespace() {
            i += 1;
        }
        let start = i;
        while i < d.len() && !d[i].is_ascii_whitespace() {
            i += 1;
        }
        self.pos = i;
        if start == i {
            return Err("unexpected end of ASCII data (file truncated)".into());
        }
        let tok = std::str::from_utf8(&d[start..i])
            .map_err(|_| "non-ASCII data in ASCII body".to_string())?;
        let v: f64 = tok
            .parse()
            .map_err(|_| format!("cannot parse '{tok}' as a number"))?;
        let integral = !matches!(s, Scalar::F32 | Scalar::F64);
        if integral && v.fract() != 0.0 {
            return Err(format!("'{tok}' is not an integer"));
        }
        Ok(if s == Scalar::F32 { v as f32 as f64 } else { v })
    }

    /// A list length (non-negative integer).
    fn read_count(&mut self, s: Scalar) -> Result<usize, String> {
        let v = self.read(s)?;
        if !(v >= 0.0 && v.fract() == 0.0 && v <= u32::MAX as f64) {
            return Err(format!("invalid list length {v}"));
        }
        Ok(v as usize)
    }

    /// Reads and discards one property value.
    fn skip(&mut self, kind: PropKind) -> Result<(), String> {
        match kind {
            PropKind::Scalar(s) => {
                self.read(s)?;
            }
            PropKind::List(c, item) => {
                let n = self.read_count(c)?;
                if self.enc != Encoding::Ascii {
                    let bytes = n.checked_mul(item.size()).ok_or("list too long")?;
                    if self.pos + bytes > self.data.len() {
                        return Err("unexpected end of binary data (file truncated)".into());
                    }
                    self.pos += bytes;
                } else {
                    for _ in 0..n {
                        self.read(item)?;
                    }
                }
            }
        }
        Ok(())
    }
}

/// Splits off the next header line (without `\n` / `\r\n`).
fn next_line<'a>(data: &'a [u8], pos: &mut usize) -> Option<&'a [u8]> {
    if *pos >= data.len() {
        return None;
    }
    let rest = &data[*pos..];
    let end = rest.iter().position(|&b| b == b'\n');
    let (line, adv) = match end {
        Some(e) => (&rest[..e], e + 1),
        None => (rest, rest.len()),
    };
    *pos += adv;
    Some(line.strip_suffix(b"\r").unwrap_or(line))
}

fn parse_header(data: &[u8]) -> Result<(Encoding, Vec<Element>, usize), String> {
    let mut pos = 0;
    match next_line(data, &mut pos) {
        Some(b"ply") => {}
        _ => return Err("missing 'ply' magic line".into()),
    }
    let mut enc = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(line) = next_line(data, &mut pos) else {
            return Err("header has no 'end_header' line".into());
        };
        let line = std::str::from_utf8(line).map_err(|_| "header is not ASCII text".to_string())?;
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _version] => {
                enc = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::BinaryLe,
                    "binary_big_endian" => Encoding::BinaryBe,
                    _ => return Err(format!("unknown PLY format '{f}'")),
                });
            }
            ["element", name, count] => {
                let count = count
                    .parse::<usize>()
                    .map_err(|_| format!("bad count '{count}' for element '{name}'"))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", c, item, name] => {
                let (Some(c), Some(item)) = (Scalar::parse(c), Scalar::parse(item)) else {
                    return Err(format!("unknown type in property line '{line}'"));
                };
                if matches!(c, Scalar::F32 | Scalar::F64) {
                    return Err(format!("list count type must be an integer in '{line}'"));
                }
                let el = elements
                    .last_mut()
                    .ok_or_else(|| format!("property '{name}' before any element"))?;
                el.props.push(Prop {
                    name: name.to_string(),
                    kind: PropKind::List(c, item),
                });
            }
            ["property", ty, name] => {
                let s = Scalar::parse(ty).ok_or_else(|| format!("unknown property type '{ty}'"))?;
                let el = elements
                    .last_mut()
                    .ok_or_else(|| format!("property '{name}' before any element"))?;
                el.props.push(Prop {
                    name: name.to_string(),
                    kind: PropKind::Scalar(s),
                });
            }
            ["end_header"] => break,
            _ => return Err(format!("unrecognized header line '{line}'")),
        }
    }
    let enc = enc.ok_or("header has no 'format' line")?;
    Ok((enc, elements, pos))
}

/// Parses a PLY file (ASCII, binary little- or big-endian).
///
/// Uses element `vertex` (`x y z`, optional `nx ny nz`, optional uv named
/// `u v`, `s t`, `texture_u texture_v` or `texture_s texture_t`; any
/// scalar types) and element `face` (list property `vertex_indices` or
/// `vertex_index`, any integer types; polygons are fan-triangulated
/// `(0, k, k+1)`, faces with fewer than three vertices are skipped). Other
/// elements and properties are read and skipped. `path` only names the file
/// in errors.
pub fn parse_ply(path: &Path, data: &[u8]) -> Result<Mesh, MeshError> {
    let (enc, elements, body_start) =
        parse_header(data).map_err(|m| malformed(path, format!("PLY header: {m}")))?;
    let mut body = Body {
        enc,
        data,
        pos: body_start,
    };
    let mut mesh = Mesh::default();
    let mut have_vertices = false;
    for el in &elements {
        if el.props.is_empty() {
            continue;
        }
        let r = ElementReader { path, el, data };
        match el.name.as_str() {
            "vertex" => {
                if have_vertices {
                    return Err(malformed(path, "more than one 'vertex' element"));
                }
                have_vertices = true;
                r.vertices(&mut body, &mut mesh)?;
            }
            "face" => r.faces(&mut body, &mut mesh)?,
            _ => r.skip(&mut body)?,
        }
    }
    if !have_vertices {
        return Err(malformed(path, "PLY file has no 'vertex' element"));
    }
    validate(path, mesh)
}

/// Reads the items of one element of the body.
struct ElementReader<'a> {
    path: &'a Path,
    el: &'a Element,
    /// The whole file (bounds allocations).
    data: &'a [u8],
}

impl ElementReader<'_> {
    /// Allocation guard against absurd counts in a corrupt header.
    fn cap(&self, n: usize) -> usize {
        n.min(self.data.len() / 2 + 1)
    }

    /// The error for item `i` of this element.
    fn err(&self, i: usize, m: String) -> MeshError {
        malformed(
            self.path,
            format!("element '{}' item {i}: {m}", self.el.name),
        )
    }

    /// The index of the scalar property with one of `names`.
    fn find(&self, names: &[&str]) -> Option<usize> {
        self.el
            .props
            .iter()
            .position(|p| names.contains(&p.name.as_str()) && matches!(p.kind, PropKind::Scalar(_)))
    }

    /// Element `vertex`: positions, and normals and uvs when present.
    fn vertices(&self, body: &mut Body<'_>, mesh: &mut Mesh) -> Result<(), MeshError> {
        let el = self.el;
        let (Some(x), Some(y), Some(z)) = (self.find(&["x"]), self.find(&["y"]), self.find(&["z"]))
        else {
            return Err(malformed(self.path, "vertex element lacks x, y or z"));
        };
        let normal = match (self.find(&["nx"]), self.find(&["ny"]), self.find(&["nz"])) {
            (Some(a), Some(b), Some(c)) => Some([a, b, c]),
            _ => None,
        };
        let uv = match (
            self.find(&["u", "s", "texture_u", "texture_s"]),
            self.find(&["v", "t", "texture_v", "texture_t"]),
        ) {
            (Some(a), Some(b)) => Some([a, b]),
            _ => None,
        };
        mesh.positions.reserve(self.cap(el.count));
        let mut vals = vec![0.0f64; el.props.len()];
        for i in 0..el.count {
            for (k, p) in el.props.iter().enumerate() {
                match p.kind {
                    PropKind::Scalar(s) => vals[k] = body.read(s).map_err(|m| self.err(i, m))?,
                    kind => body.skip(kind).map_err(|m| self.err(i, m))?,
                }
            }
            let v3 =
                |[a, b, c]: [usize; 3]| Vec3::new(vals[a] as f32, vals[b] as f32, vals[c] as f32);
            mesh.positions.push(v3([x, y, z]));
            if let Some(n) = normal {
                mesh.normals.push(v3(n));
            }
            if let Some([a, b]) = uv {
                mesh.uvs.push(Vec2::new(vals[a] as f32, vals[b] as f32));
            }
        }
        Ok(())
    }

    /// Element `face`: polygons, fan-triangulated.
    fn faces(&self, body: &mut Body<'_>, mesh: &mut Mesh) -> Result<(), MeshError> {
        let (el, path) = (self.el, self.path);
        let Some(li) = el
            .props
            .iter()
            .position(|p| matches!(p.name.as_str(), "vertex_indices" | "vertex_index"))
        else {
            return Err(malformed(
                path,
                "face element lacks a 'vertex_indices' list",
            ));
        };
        let PropKind::List(ct, it) = el.props[li].kind else {
            return Err(malformed(path, "face 'vertex_indices' is not a list"));
        };
        if matches!(it, Scalar::F32 | Scalar::F64) {
            return Err(malformed(path, "face vertex indices must be integers"));
        }
        mesh.indices.reserve(self.cap(el.count));
        let mut poly: Vec<u32> = Vec::new();
        for i in 0..el.count {
            for (k, p) in el.props.iter().enumerate() {
                if k != li {
                    body.skip(p.kind).map_err(|m| self.err(i, m))?;
                    continue;
                }
                let n = body.read_count(ct).map_err(|m| self.err(i, m))?;
                poly.clear();
                for _ in 0..n {
                    let v = body.read(it).map_err(|m| self.err(i, m))?;
                    if !(v >= 0.0 && v < u32::MAX as f64) {
                        return Err(self.err(i, format!("vertex index {v} out of range")));
                    }
                    poly.push(v as u32);
                }
                for k in 1..poly.len().saturating_sub(1) {
                    mesh.indices.push([poly[0], poly[k], poly[k + 1]]);
                }
            }
        }
        Ok(())
    }

    /// Any other element: read and dropped.
    fn skip(&self, body: &mut Body<'_>) -> Result<(), MeshError> {
        for i in 0..self.el.count {
            for p in &self.el.props {
                body.skip(p.kind).map_err(|m| self.err(i, m))?;
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------
// Writers (tests, tools, benchmarks)

fn ply_header(mesh: &Mesh, format: &str) -> String {
    let mut h = format!(
        "ply\nformat {format} 1.0\ncomment written by dofray\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        mesh.positions.len()
    );
    if !mesh.normals.is_empty() {
        h += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    if !mesh.uvs.is_empty() {
        h += "property float u\nproperty float v\n";
    }
    h += &format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.indices.len()
    );
    h
}

/// Writes `mesh` as binary little-endian PLY (float positions, normals and
/// uvs when present, `list uchar int vertex_indices`).
pub fn write_ply_binary(mesh: &Mesh, path: &Path) -> Result<(), MeshError> {
    let mut out = ply_header(mesh, "binary_little_endian").into_bytes();
    for (i, p) in mesh.positions.iter().enumerate() {
        let mut vals = p.to_array().to_vec();
        if let Some(n) = mesh.normals.get(i) {
            vals.extend(n.to_array());
        }
        if let Some(uv) = mesh.uvs.get(i) {
            vals.extend(uv.to_array());
        }
        for v in vals {
            out.extend(v.to_le_bytes());
        }
    }
    for t in &mesh.indices {
        out.push(3);
        for &i in t {
            out.extend((i as i32).to_le_bytes());
        }
    }
    write_file(path, &out)
}

/// Writes `mesh` as ASCII PLY (same layout as [`write_ply_binary`]).
pub fn write_ply_ascii(mesh: &Mesh, path: &Path) -> Result<(), MeshError> {
    use std::fmt::Write;
    let mut out = ply_header(mesh, "ascii");
    for (i, p) in mesh.positions.iter().enumerate() {
        let _ = write!(out, "{} {} {}", p.x, p.y, p.z);
        if let Some(n) = mesh.normals.get(i) {
            let _ = write!(out, " {} {} {}", n.x, n.y, n.z);
        }
        if let Some(uv) = mesh.uvs.get(i) {
            let _ = write!(out, " {} {}", uv.x, uv.y);
        }
        out.push('\n');
    }
    for t in &mesh.indices {
        let _ = writeln!(out, "3 {} {} {}", t[0], t[1], t[2]);
    }
    write_file(path, out.as_bytes())
}
