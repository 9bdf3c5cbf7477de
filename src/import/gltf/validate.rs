//! The glTF 2.0 specification's structural rules, checked on the whole
//! document (not only the parts the walk reads), each refusal an
//! [`ImportError`] naming the element (the rules follow the Khronos
//! glTF-Validator's error list):
//!
//! * [`document`], before anything is read: a file of another tool by
//!   its magic bytes, `asset.version` (major 2) and `asset.minVersion`
//!   (at most 2.0, at most `version`), the `gltf` crate's parse and
//!   schema validation (indices in range, enums, `POSITION` bounds,
//!   `byteStride` in 4..=252), the GLB layout (header length, 4-byte
//!   aligned chunks, one JSON and one BIN chunk), `extensionsRequired`
//!   (supported, and listed in `extensionsUsed`), images (a `uri` or a
//!   `bufferView`, the latter with a `mimeType`), and only `buffers[0]`
//!   being the GLB binary chunk.
//! * [`structure`], after the walk (whose own checks, with their
//!   messages, come first): buffer and bufferView lengths, views inside
//!   their buffer's `byteLength`, strides (multiples of 4, within the
//!   view), accessors (count, offset alignment to the component size,
//!   inside their view, `normalized` on integer types only, sparse parts
//!   inside and unstrided), primitives (index views without a stride,
//!   4-byte-aligned vertex attributes, equal attribute counts, a stride on
//!   a view that several attributes share), the node hierarchy (disjoint
//!   trees, `matrix` or TRS, scenes of root nodes) and camera clip planes.
//!
//! Sizes are bytes; element sizes pad each matrix column to 4 bytes, as
//! glTF lays out `MAT2`/`MAT3` of 1- and 2-byte components.

use super::{SUPPORTED_EXTENSIONS, fail};
use crate::import::ImportError;
use ::gltf::accessor::{DataType, Dimensions};
use std::collections::HashMap;
use std::path::Path;

/// The parsed and validated document (and the GLB binary chunk), with
/// the required extensions checked.
pub(super) fn document(path: &Path, bytes: &[u8]) -> Result<::gltf::Gltf, ImportError> {
    if let Some(m) = crate::import::not_read(path, bytes) {
        return Err(fail(path, "", format!("is {m}")));
    }
    let is_glb_name = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if is_glb_name && !bytes.starts_with(b"glTF") {
        let head: Vec<String> = bytes.iter().take(4).map(|b| format!("{b:02x}")).collect();
        return Err(fail(
            path,
            "",
            format!(
                "not a GLB file: bad magic (the first 4 bytes are [{}], expected 'glTF')",
                head.join(" ")
            ),
        ));
    }
    let json = if bytes.starts_with(b"glTF") {
        glb_json(bytes)
    } else {
        Some(bytes)
    };
    if let Some(json) = json {
        asset_version(path, json)?;
    }
    let parsed = std::panic::catch_unwind(|| ::gltf::Gltf::from_slice(bytes))
        .map_err(|_| fail(path, "", "the glTF reader failed on malformed data"))?;
    let gltf = parsed.map_err(|e| match e {
        ::gltf::Error::Validation(errs) => {
            let (p, err) = &errs[0];
            let more = if errs.len() > 1 {
                format!(" (and {} more problems)", errs.len() - 1)
            } else {
                String::new()
            };
            fail(path, p.to_string(), format!("{err}{more}"))
        }
        ::gltf::Error::Binary(b) => fail(path, "", format!("malformed GLB: {b}")),
        ::gltf::Error::Deserialize(j) => fail(path, "", format!("not valid glTF JSON: {j}")),
        other => fail(path, "", other.to_string()),
    })?;
    if bytes.starts_with(b"glTF") {
        glb_layout(path, bytes)?;
    }
    for (i, ext) in gltf.document.extensions_required().enumerate() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            return Err(fail(
                path,
                format!("extensionsRequired[{i}]"),
                format!(
                    "requires the extension '{ext}', which dofray does not support (supported: {})",
                    SUPPORTED_EXTENSIONS.join(", ")
                ),
            ));
        }
    }
    before_read(path, &gltf)?;
    Ok(gltf)
}

/// `asset` as far as its version: read before the document, so that a
/// glTF 1.0 file (another layout) is refused for its version.
#[derive(serde::Deserialize)]
struct Head {
    asset: Option<AssetHead>,
}

#[derive(serde::Deserialize)]
struct AssetHead {
    version: Option<String>,
    #[serde(rename = "minVersion")]
    min_version: Option<String>,
}

/// `<major>.<minor>` (ASCII digits), as glTF writes versions.
fn parse_version(v: &str) -> Option<(u32, u32)> {
    let (major, minor) = v.split_once('.')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if !(digits(major) && digits(minor)) {
        return None;
    }
    Some((major.parse().ok()?, minor.parse().ok()?))
}

/// glTF: a loader reads `asset.version` major 2 (any minor: later 2.x
/// files stay readable) and refuses an `asset.minVersion` it does not
/// support (dofray: 2.0), which may not exceed `version`. JSON that does
/// not parse this far is left to the document's parser.
fn asset_version(path: &Path, json: &[u8]) -> Result<(), ImportError> {
    let Ok(head) = ::gltf::json::deserialize::from_slice::<Head>(json) else {
        return Ok(());
    };
    let Some(AssetHead {
        version: Some(v),
        min_version,
    }) = head.asset
    else {
        return Ok(());
    };
    let form = |key: &str, v: &str| {
        fail(
            path,
            format!("asset.{key}"),
            format!("is '{v}': expected <major>.<minor>, such as '2.0'"),
        )
    };
    let version = parse_version(&v).ok_or_else(|| form("version", &v))?;
    if version.0 != 2 {
        return Err(fail(
            path,
            "asset.version",
            format!(
                "is '{v}': dofray reads glTF 2.x only (convert the file to glTF 2.0, e.g. by exporting it again from the tool that made it)"
            ),
        ));
    }
    let Some(m) = min_version else { return Ok(()) };
    let min = parse_version(&m).ok_or_else(|| form("minVersion", &m))?;
    if min > version {
        return Err(fail(
            path,
            "asset.minVersion",
            format!("is '{m}', later than asset.version '{v}'"),
        ));
    }
    if min > (2, 0) {
        return Err(fail(
            path,
            "asset.minVersion",
            format!("is '{m}': the file needs a glTF {m} reader, dofray reads glTF 2.0"),
        ));
    }
    Ok(())
}

/// The little-endian `u32` at byte `at`.
fn word(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The JSON chunk of GLB bytes, when the first chunk is one and fits.
fn glb_json(bytes: &[u8]) -> Option<&[u8]> {
    let len = word(bytes, 12)? as usize;
    if bytes.get(16..20)? != b"JSON" {
        return None;
    }
    bytes.get(20..20usize.checked_add(len)?)
}

/// The GLB layout the parser does not check: the header's length is the
/// file's, every chunk is 4-byte aligned (its length a multiple of 4),
/// and past the JSON and BIN chunks none is JSON or BIN again (other
/// chunk types are ignored, as glTF says).
fn glb_layout(path: &Path, bytes: &[u8]) -> Result<(), ImportError> {
    let bad = |m: String| fail(path, "", format!("malformed GLB: {m}"));
    let total = word(bytes, 8).unwrap_or(0) as usize;
    if total != bytes.len() {
        return Err(bad(format!(
            "the header gives a length of {total} bytes, the file has {}",
            bytes.len()
        )));
    }
    let mut at = 12usize;
    for k in 0.. {
        if at >= total {
            break;
        }
        let (Some(len), Some(ty)) = (word(bytes, at), bytes.get(at + 4..at + 8)) else {
            return Err(bad(format!(
                "chunk {k} at byte {at}: its 8-byte header reaches past the end of the file"
            )));
        };
        let name = String::from_utf8_lossy(ty).replace('\0', "");
        let end = (at + 8).checked_add(len as usize).filter(|e| *e <= total);
        let Some(end) = end else {
            return Err(bad(format!(
                "chunk {k} ({name}, {len} bytes at byte {at}) reaches past the end of the file"
            )));
        };
        if !len.is_multiple_of(4) {
            return Err(bad(format!(
                "chunk {k} ({name}) is {len} bytes long, not a multiple of 4 (GLB chunks are 4-byte aligned)"
            )));
        }
        if k >= 2 && (ty == b"JSON" || ty == b"BIN\0") {
            return Err(bad(format!(
                "chunk {k} is a second {name} chunk: a GLB holds one JSON chunk and at most one BIN chunk"
            )));
        }
        at = end;
    }
    Ok(())
}

/// What must hold before buffers and images are read: every required
/// extension listed as used, images with one source (a `bufferView`
/// with its `mimeType`), and no buffer but the first taken for the GLB
/// binary chunk.
fn before_read(path: &Path, gltf: &::gltf::Gltf) -> Result<(), ImportError> {
    let json = gltf.document.as_json();
    for (i, ext) in json.extensions_required.iter().enumerate() {
        if !json.extensions_used.contains(ext) {
            return Err(fail(
                path,
                format!("extensionsRequired[{i}]"),
                format!(
                    "'{ext}' is not in extensionsUsed (glTF: a required extension is also listed as used)"
                ),
            ));
        }
    }
    for (i, img) in json.images.iter().enumerate() {
        let el = format!("images[{i}]");
        match (&img.uri, &img.buffer_view) {
            (Some(_), Some(_)) => {
                return Err(fail(
                    path,
                    el,
                    "has both a uri and a bufferView: glTF allows one",
                ));
            }
            (None, None) => {
                return Err(fail(path, el, "has neither a uri nor a bufferView"));
            }
            (None, Some(_)) if img.mime_type.is_none() => {
                return Err(fail(
                    path,
                    format!("{el}.mimeType"),
                    "is missing: glTF requires it with a bufferView (image/png or image/jpeg)",
                ));
            }
            (None, Some(_)) | (Some(_), None) => {}
        }
    }
    for (i, b) in json.buffers.iter().enumerate().skip(1) {
        if b.uri.is_none() && gltf.blob.is_some() {
            return Err(fail(
                path,
                format!("buffers[{i}]"),
                "has no uri: only buffers[0] may be the GLB binary chunk",
            ));
        }
    }
    Ok(())
}

/// The structural rules of the whole document (see the module's doc),
/// checked after the walk so that the walk's own messages come first.
pub(super) fn structure(path: &Path, doc: &::gltf::Document) -> Result<(), ImportError> {
    buffers_and_views(path, doc)?;
    for a in doc.accessors() {
        accessor(path, &a)?;
    }
    primitives(path, doc)?;
    nodes(path, doc)?;
    cameras(path, doc)
}

/// Buffers and bufferViews: lengths of at least 1, every view inside its
/// buffer's `byteLength`, strides multiples of 4 and within the view.
fn buffers_and_views(path: &Path, doc: &::gltf::Document) -> Result<(), ImportError> {
    for b in doc.buffers() {
        if b.length() == 0 {
            return Err(fail(
                path,
                format!("buffers[{}].byteLength", b.index()),
                "must be at least 1 (and is required)",
            ));
        }
    }
    for v in doc.views() {
        let el = format!("bufferViews[{}]", v.index());
        let (o, l) = (v.offset() as u64, v.length() as u64);
        let (bi, bl) = (v.buffer().index(), v.buffer().length() as u64);
        if l == 0 {
            return Err(fail(path, format!("{el}.byteLength"), "must be at least 1"));
        }
        if o.checked_add(l).is_none_or(|end| end > bl) {
            return Err(fail(
                path,
                el,
                format!(
                    "byteOffset {o} + byteLength {l} reaches past buffers[{bi}]'s byteLength {bl}"
                ),
            ));
        }
        if let Some(s) = v.stride() {
            if !s.is_multiple_of(4) {
                return Err(fail(
                    path,
                    format!("{el}.byteStride"),
                    format!("is {s}: must be a multiple of 4"),
                ));
            }
            if s as u64 > l {
                return Err(fail(
                    path,
                    format!("{el}.byteStride"),
                    format!("is {s}, more than the view's byteLength {l}"),
                ));
            }
        }
    }
    Ok(())
}

/// Bytes of one element of accessor `a`: components × component size,
/// each matrix column padded to a multiple of 4 bytes.
fn element_size(a: &::gltf::Accessor) -> u64 {
    let c = a.data_type().size() as u64;
    let (cols, rows) = match a.dimensions() {
        Dimensions::Scalar => (1, 1),
        Dimensions::Vec2 => (1, 2),
        Dimensions::Vec3 => (1, 3),
        Dimensions::Vec4 => (1, 4),
        Dimensions::Mat2 => (2, 2),
        Dimensions::Mat3 => (3, 3),
        Dimensions::Mat4 => (4, 4),
    };
    if cols == 1 {
        rows * c
    } else {
        cols * (rows * c).next_multiple_of(4)
    }
}

/// One accessor: a count of at least 1, `normalized` on 8- and 16-bit
/// types only, then its bytes in its bufferView and its sparse parts.
fn accessor(path: &Path, a: &::gltf::Accessor) -> Result<(), ImportError> {
    let el = format!("accessors[{}]", a.index());
    let count = a.count() as u64;
    if count == 0 {
        return Err(fail(path, format!("{el}.count"), "must be at least 1"));
    }
    let dt = a.data_type();
    if a.normalized() && matches!(dt, DataType::F32 | DataType::U32) {
        return Err(fail(
            path,
            format!("{el}.normalized"),
            format!(
                "is true for component type {dt:?}: only 8- and 16-bit integers are normalized"
            ),
        ));
    }
    if let Some(view) = a.view() {
        let elem = element_size(a);
        let stride = view.stride().map_or(elem, |s| s as u64);
        if stride < elem {
            return Err(fail(
                path,
                &el,
                format!(
                    "its elements are {elem} bytes, more than bufferViews[{}].byteStride {stride}",
                    view.index()
                ),
            ));
        }
        let span = (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem));
        let part = Part {
            el: el.clone(),
            view,
            offset: a.offset() as u64,
            span,
            what: format!("{count} elements of {elem} bytes (stride {stride})"),
        };
        part.check(path, dt.size() as u64)?;
    }
    match a.sparse() {
        Some(s) => sparse(path, a, &el, &s),
        None => Ok(()),
    }
}

/// A run of bytes an accessor reads from a bufferView.
struct Part<'a> {
    /// The reader (`accessors[2]`, `accessors[2].sparse.indices`).
    el: String,
    view: ::gltf::buffer::View<'a>,
    /// Byte offset in the view.
    offset: u64,
    /// Bytes read from `offset` (`None`: more than a `u64`).
    span: Option<u64>,
    /// What they hold, for the message.
    what: String,
}

impl Part<'_> {
    /// Its offset a multiple of the component size `c` (in the view and
    /// in the buffer) and its bytes inside the view.
    fn check(&self, path: &Path, c: u64) -> Result<(), ImportError> {
        let (el, vi, o) = (&self.el, self.view.index(), self.offset);
        if !o.is_multiple_of(c) {
            return Err(fail(
                path,
                format!("{el}.byteOffset"),
                format!("is {o}: not a multiple of the component size {c}"),
            ));
        }
        let vo = self.view.offset() as u64;
        if !(vo + o).is_multiple_of(c) {
            return Err(fail(
                path,
                el,
                format!(
                    "starts at byte {} of buffers[{}] (bufferViews[{vi}].byteOffset {vo} + byteOffset {o}): not a multiple of the component size {c}",
                    vo + o,
                    self.view.buffer().index()
                ),
            ));
        }
        let len = self.view.length() as u64;
        let need = self.span.and_then(|s| s.checked_add(o));
        if need.is_none_or(|n| n > len) {
            return Err(fail(
                path,
                el,
                format!(
                    "reaches past bufferViews[{vi}]: {} from byteOffset {o} need {} bytes, the view has {len}",
                    self.what,
                    need.map_or("more than 2^64".into(), |n| n.to_string())
                ),
            ));
        }
        Ok(())
    }
}

/// A sparse accessor's count and its indices and values, each inside a
/// bufferView without a `byteStride` (tightly packed, as glTF requires).
fn sparse(
    path: &Path,
    a: &::gltf::Accessor,
    el: &str,
    s: &::gltf::accessor::sparse::Sparse,
) -> Result<(), ImportError> {
    let (n, count) = (s.count() as u64, a.count() as u64);
    if n == 0 {
        return Err(fail(
            path,
            format!("{el}.sparse.count"),
            "must be at least 1",
        ));
    }
    if n > count {
        return Err(fail(
            path,
            format!("{el}.sparse.count"),
            format!("is {n}, more than the accessor's count {count}"),
        ));
    }
    let (ix, vals) = (s.indices(), s.values());
    let isize = ix.index_type().size() as u64;
    let elem = element_size(a);
    let parts = [
        (ix.view(), ix.offset(), isize, isize, "indices"),
        (
            vals.view(),
            vals.offset(),
            elem,
            a.data_type().size() as u64,
            "values",
        ),
    ];
    for (view, offset, size, c, key) in parts {
        let part_el = format!("{el}.sparse.{key}");
        if let Some(st) = view.stride() {
            return Err(fail(
                path,
                part_el,
                format!(
                    "bufferViews[{}] has a byteStride ({st}): glTF forbids one for sparse {key}",
                    view.index()
                ),
            ));
        }
        Part {
            el: part_el,
            view,
            offset: offset as u64,
            span: n.checked_mul(size),
            what: format!("{n} {key} of {size} bytes"),
        }
        .check(path, c)?;
    }
    Ok(())
}

/// Every mesh primitive: an index bufferView without a stride, vertex
/// attributes 4-byte aligned in their view and as many as `POSITION`,
/// and a `byteStride` on each view that two attribute accessors share.
fn primitives(path: &Path, doc: &::gltf::Document) -> Result<(), ImportError> {
    // bufferView → the first attribute accessor over it.
    let mut shared: HashMap<usize, usize> = HashMap::new();
    for m in doc.meshes() {
        for p in m.primitives() {
            let el = format!("meshes[{}].primitives[{}]", m.index(), p.index());
            if let Some(a) = p.indices()
                && let Some(v) = a.view()
                && let Some(s) = v.stride()
            {
                return Err(fail(
                    path,
                    format!("{el}.indices"),
                    format!(
                        "accessors[{}] is in bufferViews[{}], which has a byteStride ({s}): glTF forbids one for indices",
                        a.index(),
                        v.index()
                    ),
                ));
            }
            let nv = p.get(&::gltf::Semantic::Positions).map(|a| a.count());
            for (sem, a) in p.attributes() {
                let ael = format!("{el}.attributes.{}", sem.to_string());
                if let Some(nv) = nv
                    && a.count() != nv
                {
                    return Err(fail(
                        path,
                        ael,
                        format!("has {} elements, POSITION has {nv}", a.count()),
                    ));
                }
                attribute_view(path, &ael, &a, &mut shared)?;
            }
        }
    }
    Ok(())
}

/// A vertex attribute accessor `a` (element `ael`): 4-byte aligned in its
/// bufferView, and the view strided when another attribute accessor
/// (`shared`: view → accessor) reads it too.
fn attribute_view(
    path: &Path,
    ael: &str,
    a: &::gltf::Accessor,
    shared: &mut HashMap<usize, usize>,
) -> Result<(), ImportError> {
    let Some(v) = a.view() else { return Ok(()) };
    if !a.offset().is_multiple_of(4) {
        return Err(fail(
            path,
            ael,
            format!(
                "accessors[{}] starts at byteOffset {} of bufferViews[{}]: a vertex attribute must be 4-byte aligned",
                a.index(),
                a.offset(),
                v.index()
            ),
        ));
    }
    let first = *shared.entry(v.index()).or_insert(a.index());
    if first != a.index() && v.stride().is_none() {
        return Err(fail(
            path,
            format!("bufferViews[{}]", v.index()),
            format!(
                "holds two vertex attributes (accessors[{first}] and accessors[{}]) but has no byteStride: glTF requires one when accessors share a view",
                a.index()
            ),
        ));
    }
    Ok(())
}

/// The node hierarchy: `matrix` or TRS, one parent at most, no cycle,
/// and scenes of distinct root nodes.
fn nodes(path: &Path, doc: &::gltf::Document) -> Result<(), ImportError> {
    let json = doc.as_json();
    let mut parent: Vec<Option<usize>> = vec![None; json.nodes.len()];
    for (i, n) in json.nodes.iter().enumerate() {
        let trs = n.translation.is_some() || n.rotation.is_some() || n.scale.is_some();
        if n.matrix.is_some() && trs {
            return Err(fail(
                path,
                format!("nodes[{i}]"),
                "has both a matrix and translation/rotation/scale: glTF allows one or the other",
            ));
        }
        for c in n.children.iter().flatten().map(|c| c.value()) {
            match parent[c] {
                Some(p) if p == i => {
                    return Err(fail(
                        path,
                        format!("nodes[{i}].children"),
                        format!("lists nodes[{c}] twice"),
                    ));
                }
                Some(p) => {
                    return Err(fail(
                        path,
                        format!("nodes[{c}]"),
                        format!(
                            "is a child of both nodes[{p}] and nodes[{i}]: a node has one parent at most (glTF: the hierarchy is a set of disjoint trees)"
                        ),
                    ));
                }
                None => parent[c] = Some(i),
            }
        }
    }
    no_cycle(path, &parent)?;
    for (s, scene) in json.scenes.iter().enumerate() {
        let mut seen = std::collections::HashSet::new();
        for (k, n) in scene.nodes.iter().map(|n| n.value()).enumerate() {
            if let Some(p) = parent[n] {
                return Err(fail(
                    path,
                    format!("scenes[{s}].nodes[{k}]"),
                    format!("nodes[{n}] is a child of nodes[{p}]: a scene lists root nodes only"),
                ));
            }
            if !seen.insert(n) {
                return Err(fail(
                    path,
                    format!("scenes[{s}].nodes"),
                    format!("lists nodes[{n}] twice"),
                ));
            }
        }
    }
    Ok(())
}

/// No node its own ancestor, each node's parent given by `parent`
/// (linear time: each chain is followed once).
fn no_cycle(path: &Path, parent: &[Option<usize>]) -> Result<(), ImportError> {
    // 0: not yet seen, 1: on the chain being followed, 2: leads to a root.
    let mut state = vec![0u8; parent.len()];
    for start in 0..parent.len() {
        let mut chain = Vec::new();
        let mut n = Some(start);
        while let Some(i) = n {
            match state[i] {
                2 => break,
                1 => {
                    return Err(fail(
                        path,
                        format!("nodes[{i}]"),
                        "is its own ancestor: the node hierarchy must be a tree",
                    ));
                }
                _ => {
                    state[i] = 1;
                    chain.push(i);
                    n = parent[i];
                }
            }
        }
        for i in chain {
            state[i] = 2;
        }
    }
    Ok(())
}

/// Camera clip planes: perspective `0 < znear < zfar` (`zfar` optional:
/// infinite); orthographic `0 ≤ znear < zfar` and non-zero `xmag`, `ymag`.
fn cameras(path: &Path, doc: &::gltf::Document) -> Result<(), ImportError> {
    for (i, c) in doc.as_json().cameras.iter().enumerate() {
        let (key, near, far, near_ok) = match (&c.perspective, &c.orthographic) {
            (Some(p), _) => ("perspective", p.znear, p.zfar, p.znear > 0.0),
            (None, Some(o)) => {
                if o.xmag == 0.0 || o.ymag == 0.0 {
                    return Err(fail(
                        path,
                        format!("cameras[{i}].orthographic"),
                        format!(
                            "xmag and ymag must not be zero (got {}, {})",
                            o.xmag, o.ymag
                        ),
                    ));
                }
                ("orthographic", o.znear, Some(o.zfar), o.znear >= 0.0)
            }
            (None, None) => continue,
        };
        let el = format!("cameras[{i}].{key}");
        if !(near_ok && near.is_finite()) {
            let bound = if key == "perspective" {
                "above zero"
            } else {
                "zero or more"
            };
            return Err(fail(
                path,
                format!("{el}.znear"),
                format!("must be a finite distance {bound} (got {near})"),
            ));
        }
        if let Some(f) = far
            && (f.is_nan() || f <= near)
        {
            return Err(fail(
                path,
                format!("{el}.zfar"),
                format!("must be greater than znear {near} (got {f})"),
            ));
        }
    }
    Ok(())
}
