//! glTF 2.0 (`.gltf` with external or data-URI buffers, and binary
//! `.glb`): the `gltf` crate parses and validates the document; buffers,
//! accessors and images are read here, with every range checked, so a
//! malformed file is an [`ImportError`] naming the element
//! (`meshes[3].primitives[0].indices`), never a panic; the
//! specification's structural rules are checked on the whole document
//! (validate.rs).
//!
//! Read: the default scene's node hierarchy (matrix or TRS, parent ×
//! child), triangle primitives (`TRIANGLES`; `TRIANGLE_STRIP` and
//! `TRIANGLE_FAN` converted to triangles; points and lines refused),
//! `POSITION`, `NORMAL`, `TANGENT`, `TEXCOORD_0`, `TEXCOORD_1`, indices
//! (u8/u16/u32, or none), sparse accessors (the base data, or zeros
//! without a bufferView, then the substituted elements; every range
//! checked), metallic-roughness materials with their textures (PNG,
//! JPEG; each on its own uv set, 0 or 1, with `KHR_texture_transform`
//! and its `texCoord` override), perspective cameras, and the extensions
//! `KHR_lights_punctual`, `KHR_materials_emissive_strength`,
//! `KHR_materials_transmission`, `KHR_materials_ior`,
//! `KHR_texture_transform`, `KHR_materials_volume` (its thickness only:
//! a non-zero `thicknessFactor` makes transmission refract, else it is
//! thin-walled as glTF says).
//!
//! `TANGENT` (VEC4 float, `w` the handedness) gives the normal map its
//! frame: the interpolated tangent, Gram–Schmidt against the shading
//! normal, bitangent `w · (n × t)`; it is ignored (a warning) on a
//! primitive without `NORMAL`, as glTF says. Without it the frame comes
//! from each triangle's uv derivatives, of the normal texture's set (not
//! MikkTSpace, which glTF recommends: docs/import.md says why).
//!
//! Not read: `TEXCOORD_2` and higher (a texture on such a set reads set
//! 0, with a warning; a texture on set 1 of a primitive without
//! `TEXCOORD_1` too), skins, morph targets, animations, orthographic
//! cameras (a warning), occlusion textures, alpha modes. Nodes that
//! share a mesh are flattened into copies (no instancing).

use super::{
    ImportError, Imported, ImportedCamera, ImportedLight, ImportedPart, LUMENS_PER_WATT,
    unique_name,
};
use crate::geometry::mesh::Mesh;
use crate::io::image::decode_image_bytes;
use ::gltf::mesh::Mode;
use base64::Engine;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The extensions dofray reads; any other in `extensionsRequired` is an
/// error, in `extensionsUsed` a warning.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_texture_transform",
    "KHR_materials_volume",
];

/// Largest glTF, GLB or external buffer file read, bytes (2 GiB).
pub const MAX_FILE_BYTES: u64 = 2 << 30;
/// Deepest node hierarchy accepted (a cycle is caught before this).
const MAX_NODE_DEPTH: usize = 1024;

/// Reads a `.gltf` or `.glb` file (external files relative to its folder).
pub fn load(path: &Path) -> Result<Imported, ImportError> {
    let bytes = read_limited(path, path, "")?;
    parse(path, &bytes)
}

/// Only the cameras of a glTF file (buffers and images are not read):
/// what `[camera] from_gltf` needs before the assets are loaded.
pub fn load_cameras(path: &Path) -> Result<(Vec<ImportedCamera>, Vec<String>), ImportError> {
    let bytes = read_limited(path, path, "")?;
    let doc = document(path, &bytes)?;
    let mut r = Reader::new(path, &doc.document, Vec::new());
    r.walk(false)?;
    validate::structure(path, &doc.document)?;
    Ok((r.out.cameras, r.out.warnings))
}

/// Parses glTF or GLB bytes; `path` names the file and anchors relative
/// URIs.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Imported, ImportError> {
    let gltf = document(path, bytes)?;
    let buffers = read_buffers(path, &gltf)?;
    // Defence in depth: every range is checked, but the document model
    // is a third party's.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut r = Reader::new(path, &gltf.document, buffers);
        r.walk(true)?;
        validate::structure(path, &gltf.document)?;
        Ok(r.out)
    }))
    .unwrap_or_else(|_| Err(fail(path, "", "the glTF reader failed on malformed data")))
}

fn fail(file: &Path, element: impl Into<String>, message: impl Into<String>) -> ImportError {
    ImportError {
        file: file.to_path_buf(),
        element: element.into(),
        message: message.into(),
    }
}

/// Reads a file of at most [`MAX_FILE_BYTES`]; errors name `file` (the
/// glTF) and `element` (the URI's owner).
fn read_limited(file: &Path, path: &Path, element: &str) -> Result<Vec<u8>, ImportError> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| {
            fail(
                file,
                element,
                format!("cannot read '{}': {e}", path.display()),
            )
        })?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(fail(
            file,
            element,
            format!(
                "'{}' is larger than {} GiB",
                path.display(),
                MAX_FILE_BYTES >> 30
            ),
        ));
    }
    Ok(bytes)
}

/// Every buffer's bytes: the GLB binary chunk, a data URI (base64) or a
/// file relative to the glTF's folder; each at least its `byteLength`.
fn read_buffers(path: &Path, gltf: &::gltf::Gltf) -> Result<Vec<Vec<u8>>, ImportError> {
    let mut out = Vec::new();
    for b in gltf.document.buffers() {
        let i = b.index();
        let data = match b.source() {
            ::gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                fail(
                    path,
                    format!("buffers[{i}]"),
                    "refers to the GLB binary chunk, but the file has none",
                )
            })?,
            ::gltf::buffer::Source::Uri(uri) => read_uri(path, uri, &format!("buffers[{i}].uri"))?,
        };
        if data.len() < b.length() {
            return Err(fail(
                path,
                format!("buffers[{i}]"),
                format!(
                    "holds {} bytes, but its byteLength is {}",
                    data.len(),
                    b.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// The bytes of a URI: `data:...;base64,...`, or a relative file path
/// (`%XX` escapes decoded).
fn read_uri(path: &Path, uri: &str, element: &str) -> Result<Vec<u8>, ImportError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((_, payload)) = rest.split_once(";base64,") else {
            return Err(fail(
                path,
                element,
                "a data URI must be base64 (data:<type>;base64,<data>)",
            ));
        };
        return base64::engine::general_purpose::STANDARD
            .decode(payload.trim())
            .map_err(|e| fail(path, element, format!("bad base64 data: {e}")));
    }
    if !is_file_uri(uri) {
        return Err(fail(
            path,
            element,
            format!("'{uri}': only relative file paths and data: URIs are read"),
        ));
    }
    read_limited(path, &uri_file(path, uri), element)
}

/// The file a relative URI of glTF `path` names.
fn uri_file(path: &Path, uri: &str) -> PathBuf {
    path.parent()
        .unwrap_or(Path::new("."))
        .join(percent_decode(uri))
}

/// Whether a URI names a file relative to the glTF (not `data:` or
/// `scheme://`).
fn is_file_uri(uri: &str) -> bool {
    !uri.starts_with("data:") && !uri.contains("://")
}

/// `%20` → space, and so on (invalid escapes are kept as written).
fn percent_decode(s: &str) -> PathBuf {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let Some(v) = std::str::from_utf8(&b[i + 1..i + 3])
                .ok()
                .and_then(|h| u8::from_str_radix(h, 16).ok())
        {
            out.push(v);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    PathBuf::from(String::from_utf8_lossy(&out).into_owned())
}

/// The walk over the document.
struct Reader<'a> {
    path: &'a Path,
    doc: &'a ::gltf::Document,
    buffers: Vec<Vec<u8>>,
    out: Imported,
    /// glTF material index → index in `out.materials` (the default
    /// material, when used, is appended under `None`).
    materials: HashMap<Option<usize>, usize>,
    /// glTF image index → index in `out.images`, or why its file cannot
    /// be read or decoded.
    images: HashMap<usize, Result<usize, String>>,
    names: HashSet<String>,
    camera_names: HashSet<String>,
}

impl<'a> Reader<'a> {
    fn new(path: &'a Path, doc: &'a ::gltf::Document, buffers: Vec<Vec<u8>>) -> Self {
        let mut out = Imported::default();
        for (i, ext) in doc.extensions_used().enumerate() {
            if !SUPPORTED_EXTENSIONS.contains(&ext) && !doc.extensions_required().any(|r| r == ext)
            {
                out.warnings.push(format!(
                    "'{}': extensionsUsed[{i}]: the optional extension '{ext}' is not supported and is ignored",
                    path.display()
                ));
            }
        }
        Self {
            path,
            doc,
            buffers,
            out,
            materials: HashMap::new(),
            images: HashMap::new(),
            names: HashSet::new(),
            camera_names: HashSet::new(),
        }
    }

    fn err(&self, element: impl Into<String>, message: impl Into<String>) -> ImportError {
        fail(self.path, element, message)
    }

    fn warn(&mut self, element: &str, message: impl std::fmt::Display) {
        self.out
            .warnings
            .push(format!("'{}': {element}: {message}", self.path.display()));
    }

    /// The default scene (else the first) from its root nodes down;
    /// `meshes = false` reads cameras only.
    fn walk(&mut self, meshes: bool) -> Result<(), ImportError> {
        let doc = self.doc;
        let scene = doc.default_scene().or_else(|| doc.scenes().next());
        let roots: Vec<::gltf::Node> = match scene {
            Some(s) => s.nodes().collect(),
            None => {
                // No scene: every node that is nobody's child.
                let children: HashSet<usize> = doc
                    .nodes()
                    .flat_map(|n| n.children().map(|c| c.index()))
                    .collect();
                doc.nodes()
                    .filter(|n| !children.contains(&n.index()))
                    .collect()
            }
        };
        let mut on_path = Vec::new();
        for n in roots {
            self.node(&n, Mat4::IDENTITY, &mut on_path, meshes)?;
        }
        Ok(())
    }

    fn node(
        &mut self,
        node: &::gltf::Node<'a>,
        parent: Mat4,
        on_path: &mut Vec<usize>,
        meshes: bool,
    ) -> Result<(), ImportError> {
        let ni = node.index();
        let el = format!("nodes[{ni}]");
        if on_path.contains(&ni) || on_path.len() >= MAX_NODE_DEPTH {
            return Err(self.err(
                &el,
                "is its own ancestor: the node hierarchy must be a tree",
            ));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !local.is_finite() {
            return Err(self.err(&el, "has a non-finite transform"));
        }
        let world = parent * local;
        if let Some(cam) = node.camera() {
            self.camera(node, &cam, world)?;
        }
        if meshes {
            if let Some(light) = node.light() {
                self.light(&el, &light, world)?;
            }
            if let Some(mesh) = node.mesh() {
                self.mesh(node, &mesh, world)?;
            }
        }
        on_path.push(ni);
        for c in node.children() {
            self.node(&c, world, on_path, meshes)?;
        }
        on_path.pop();
        Ok(())
    }

    fn camera(
        &mut self,
        node: &::gltf::Node,
        cam: &::gltf::Camera,
        world: Mat4,
    ) -> Result<(), ImportError> {
        let el = format!("cameras[{}]", cam.index());
        let base = node
            .name()
            .or(cam.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("camera{}", cam.index()));
        match cam.projection() {
            ::gltf::camera::Projection::Orthographic(_) => {
                self.warn(
                    &el,
                    format!("'{base}' is orthographic: not supported, ignored"),
                );
            }
            ::gltf::camera::Projection::Perspective(p) => {
                let yfov = p.yfov();
                if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                    return Err(self.err(
                        format!("{el}.perspective.yfov"),
                        format!("must be in (0, π) radians (got {yfov})"),
                    ));
                }
                let aspect = p.aspect_ratio();
                if let Some(a) = aspect
                    && !(a.is_finite() && a > 0.0)
                {
                    return Err(self.err(
                        format!("{el}.perspective.aspectRatio"),
                        format!("must be positive (got {a})"),
                    ));
                }
                let name = unique_name(&base, &mut self.camera_names);
                self.out.cameras.push(ImportedCamera {
                    name,
                    to_world: world,
                    yfov,
                    aspect_ratio: aspect,
                });
            }
        }
        Ok(())
    }

    fn light(
        &mut self,
        el: &str,
        light: &::gltf::khr_lights_punctual::Light,
        world: Mat4,
    ) -> Result<(), ImportError> {
        use ::gltf::khr_lights_punctual::Kind;
        let el = format!(
            "{el}.extensions.KHR_lights_punctual (light {})",
            light.index()
        );
        let colour = Vec3::from_array(light.color());
        let intensity = light.intensity();
        if !(colour.is_finite() && colour.min_element() >= 0.0) {
            return Err(self.err(&el, format!("color must be non-negative (got {colour})")));
        }
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(self.err(
                &el,
                format!("intensity must be non-negative (got {intensity})"),
            ));
        }
        let radiometric = colour * intensity / LUMENS_PER_WATT;
        let position = world.transform_point3(Vec3::ZERO);
        let axis = world.transform_vector3(Vec3::NEG_Z).try_normalize();
        // The JSON's `spot` object: the crate's `kind()` unwraps it.
        let spot = self
            .doc
            .as_json()
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .and_then(|l| l.lights.get(light.index()))
            .map(|l| l.spot.is_some());
        let is_spot = matches!(
            self.doc
                .as_json()
                .extensions
                .as_ref()
                .and_then(|e| e.khr_lights_punctual.as_ref())
                .and_then(|l| l.lights.get(light.index()))
                .map(|l| l.type_),
            Some(::gltf::json::validation::Checked::Valid(
                ::gltf::json::extensions::scene::khr_lights_punctual::Type::Spot
            ))
        );
        if is_spot && spot != Some(true) {
            return Err(self.err(&el, "a spot light needs its 'spot' object"));
        }
        let dir =
            || axis.ok_or_else(|| self.err(&el, "the node's transform collapses its −z axis"));
        let l = match light.kind() {
            Kind::Point => ImportedLight::Point {
                position,
                intensity: radiometric,
            },
            Kind::Directional => ImportedLight::Directional {
                direction: dir()?,
                irradiance: radiometric,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let (inner, outer) = (inner_cone_angle, outer_cone_angle);
                if !(inner.is_finite() && outer.is_finite() && 0.0 <= inner && inner < outer)
                    || outer > std::f32::consts::FRAC_PI_2
                {
                    return Err(self.err(
                        &el,
                        format!("spot cone angles must satisfy 0 ≤ inner < outer ≤ π/2 (got {inner}, {outer})"),
                    ));
                }
                ImportedLight::Spot {
                    position,
                    direction: dir()?,
                    intensity: radiometric,
                    inner,
                    outer,
                }
            }
        };
        if light.range().is_some() {
            self.warn(
                &el,
                "'range' is ignored: dofray lights fall off with the inverse square to any distance",
            );
        }
        self.out.lights.push(l);
        Ok(())
    }

    fn mesh(
        &mut self,
        node: &::gltf::Node,
        mesh: &::gltf::Mesh<'a>,
        world: Mat4,
    ) -> Result<(), ImportError> {
        let mi = mesh.index();
        let base = node
            .name()
            .or(mesh.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("node{}", node.index()));
        let name = unique_name(&base, &mut self.names);
        let aliases: Vec<String> = [node.name(), mesh.name()]
            .into_iter()
            .flatten()
            .filter(|a| *a != name)
            .map(str::to_string)
            .collect();
        if node.skin().is_some() {
            self.warn(
                &format!("nodes[{}]", node.index()),
                "skins are not supported: the mesh is drawn in its bind pose",
            );
        }
        let normal_m = Mat3::from_mat4(world).inverse().transpose();
        let mirror = Mat3::from_mat4(world).determinant() < 0.0;
        for prim in mesh.primitives() {
            let el = format!("meshes[{mi}].primitives[{}]", prim.index());
            let mut m = self.primitive(&el, &prim)?;
            for p in &mut m.positions {
                *p = world.transform_point3(*p);
            }
            if let Some(i) = m.positions.iter().position(|p| !p.is_finite()) {
                return Err(self.err(
                    format!("{el}.attributes.POSITION"),
                    format!("vertex {i} is not finite once placed by the node transforms"),
                ));
            }
            for n in &mut m.normals {
                *n = (normal_m * *n).normalize_or_zero();
            }
            // Tangents are vectors; a mirror flips the handedness so that
            // the bitangent w·(n × t) is the image of the file's.
            let hand = if mirror { -1.0 } else { 1.0 };
            for t in &mut m.tangents {
                *t = (world.transform_vector3(t.truncate()))
                    .normalize_or_zero()
                    .extend(t.w * hand);
            }
            if mirror {
                for t in &mut m.indices {
                    t.swap(1, 2);
                }
            }
            let material = self.material(prim.material())?;
            // A normal texture on set 1 without TANGENT: the frame of
            // set 1's uvs.
            m.frame_uv1 = m.tangents.is_empty()
                && !m.uvs1.is_empty()
                && self.out.materials[material]
                    .normal_texture
                    .is_some_and(|(t, _)| t.uv_set == 1);
            if m.uvs1.is_empty() && self.out.materials[material].uses_uv_set(1) {
                self.warn(
                    &el,
                    format!(
                        "material '{}' has a texture on TEXCOORD_1, which the primitive lacks: it reads TEXCOORD_0",
                        self.out.materials[material].name
                    ),
                );
            }
            self.out.parts.push(ImportedPart {
                aliases: aliases.clone(),
                origin: world.transform_point3(Vec3::ZERO),
                name: Some(name.clone()),
                mesh: Arc::new(m),
                material: Some(material),
            });
        }
        Ok(())
    }

    /// One primitive's mesh, object space: positions, then normals, uv
    /// sets 0 and 1, tangents and the triangles, each checked in that
    /// order.
    fn primitive(&mut self, el: &str, prim: &::gltf::Primitive) -> Result<Mesh, ImportError> {
        let mode = prim.mode();
        self.check_mode(el, mode)?;
        let positions = self.positions(el, prim)?;
        let nv = positions.len();
        let normals = self.normals(el, prim, nv)?;
        let uvs = self.uv_set(el, prim, 0, nv)?;
        let uvs1 = self.uv_set(el, prim, 1, nv)?;
        let tangents = self.tangents(el, prim, nv, !normals.is_empty())?;
        let indices = self.triangle_list(el, prim, mode, nv)?;
        Ok(Mesh {
            positions,
            normals,
            uvs,
            uvs1,
            tangents,
            indices,
            frame_uv1: false,
        })
    }

    /// Refuses a primitive of points or lines: only triangle modes are
    /// rendered.
    fn check_mode(&self, el: &str, mode: Mode) -> Result<(), ImportError> {
        match mode {
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => Ok(()),
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Err(self.err(
                format!("{el}.mode"),
                format!(
                    "is {mode:?}: only triangles are rendered (TRIANGLES, or TRIANGLE_STRIP / TRIANGLE_FAN, converted)"
                ),
            )),
        }
    }

    /// `POSITION` (required), object space, every vertex finite.
    fn positions(&self, el: &str, prim: &::gltf::Primitive) -> Result<Vec<Vec3>, ImportError> {
        let pos = prim.get(&::gltf::Semantic::Positions).ok_or_else(|| {
            self.err(
                format!("{el}.attributes"),
                "has no POSITION: a primitive needs positions",
            )
        })?;
        let pel = format!("{el}.attributes.POSITION");
        let positions: Vec<Vec3> = self
            .floats::<3>(&pel, &pos, false)?
            .into_iter()
            .map(Vec3::from_array)
            .collect();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(self.err(&pel, format!("vertex {i} is not finite (NaN or infinite)")));
        }
        Ok(positions)
    }

    /// `NORMAL`, one per vertex (`nv`), every one finite (empty when
    /// absent).
    fn normals(
        &self,
        el: &str,
        prim: &::gltf::Primitive,
        nv: usize,
    ) -> Result<Vec<Vec3>, ImportError> {
        let Some(a) = prim.get(&::gltf::Semantic::Normals) else {
            return Ok(Vec::new());
        };
        let nel = format!("{el}.attributes.NORMAL");
        let n = self.floats::<3>(&nel, &a, false)?;
        self.same_count(&nel, n.len(), nv)?;
        let n: Vec<Vec3> = n.into_iter().map(Vec3::from_array).collect();
        if let Some(i) = n.iter().position(|v| !v.is_finite()) {
            return Err(self.err(&nel, format!("normal {i} is not finite")));
        }
        Ok(n)
    }

    /// `TANGENT` (xyz normalized, `w` the handedness ±1), one per vertex
    /// (`nv`), every one finite; empty when absent, and ignored (a
    /// warning) without normals, as glTF says.
    fn tangents(
        &mut self,
        el: &str,
        prim: &::gltf::Primitive,
        nv: usize,
        has_normals: bool,
    ) -> Result<Vec<Vec4>, ImportError> {
        let Some(a) = prim.get(&::gltf::Semantic::Tangents) else {
            return Ok(Vec::new());
        };
        let tel = format!("{el}.attributes.TANGENT");
        let t = self.floats::<4>(&tel, &a, false)?;
        self.same_count(&tel, t.len(), nv)?;
        if let Some(i) = t.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(self.err(&tel, format!("tangent {i} is not finite")));
        }
        if !has_normals {
            // glTF: without normals, flat normals are computed and the
            // tangents are ignored.
            self.warn(
                &tel,
                "is ignored: the primitive has no NORMAL (glTF: flat normals, tangents ignored)",
            );
            return Ok(Vec::new());
        }
        // w is the handedness, ±1: its sign is kept.
        Ok(t.into_iter()
            .map(|[x, y, z, w]| {
                Vec3::new(x, y, z)
                    .normalize_or_zero()
                    .extend(if w < 0.0 { -1.0 } else { 1.0 })
            })
            .collect())
    }

    /// The primitive's triangles (see [`triangles`]): its indices, each
    /// below the vertex count `nv` and without primitive restart, or
    /// `0..nv` without them; at least one triangle.
    fn triangle_list(
        &self,
        el: &str,
        prim: &::gltf::Primitive,
        mode: Mode,
        nv: usize,
    ) -> Result<Vec<[u32; 3]>, ImportError> {
        let flat: Vec<u32> = match prim.indices() {
            None => (0..nv as u32).collect(),
            Some(a) => {
                let iel = format!("{el}.indices");
                let idx = self.indices(&iel, &a)?;
                if let Some((k, &i)) = idx.iter().enumerate().find(|(_, i)| **i as usize >= nv) {
                    return Err(self.err(
                        &iel,
                        format!("index {k} is {i}, past the vertex count {nv}"),
                    ));
                }
                self.no_restart(&iel, &a, &idx)?;
                idx
            }
        };
        let indices = triangles(mode, &flat);
        if indices.is_empty() {
            return Err(self.err(el, "has no triangle"));
        }
        Ok(indices)
    }

    /// `TEXCOORD_<set>` of a primitive, in dofray's uv convention (empty
    /// when absent).
    fn uv_set(
        &self,
        el: &str,
        prim: &::gltf::Primitive,
        set: u32,
        nv: usize,
    ) -> Result<Vec<Vec2>, ImportError> {
        let Some(a) = prim.get(&::gltf::Semantic::TexCoords(set)) else {
            return Ok(Vec::new());
        };
        let uel = format!("{el}.attributes.TEXCOORD_{set}");
        let t = self.floats::<2>(&uel, &a, true)?;
        self.same_count(&uel, t.len(), nv)?;
        if let Some(i) = t
            .iter()
            .position(|v| !(v[0].is_finite() && v[1].is_finite()))
        {
            return Err(self.err(&uel, format!("texture coordinate {i} is not finite")));
        }
        // glTF: origin top-left, v down; dofray: bottom-left, v up.
        Ok(t.into_iter().map(|[u, v]| Vec2::new(u, 1.0 - v)).collect())
    }

    fn same_count(&self, el: &str, n: usize, nv: usize) -> Result<(), ImportError> {
        if n != nv {
            return Err(self.err(el, format!("has {n} elements, POSITION has {nv}")));
        }
        Ok(())
    }

    /// Decodes glTF image `img` once (PNG or JPEG): its index in
    /// `out.images`, or why its file cannot be read or it cannot be
    /// decoded; a malformed reference (a bufferView past its buffer, a bad
    /// data URI) is an error.
    fn image(&mut self, img: &::gltf::Image<'a>) -> Result<Result<usize, String>, ImportError> {
        let ii = img.index();
        if let Some(k) = self.images.get(&ii) {
            return Ok(k.clone());
        }
        let el = format!("images[{ii}]");
        let slot = match self.image_bytes(img, &el)? {
            Ok(bytes) => decode_image_bytes(&bytes)
                .map(|decoded| {
                    self.out.images.push(Arc::new(decoded));
                    self.out.images.len() - 1
                })
                .map_err(|m| format!("{el}: {m}")),
            Err(why) => Err(format!("{el}: {why}")),
        };
        self.images.insert(ii, slot.clone());
        Ok(slot)
    }

    /// The bytes of glTF image `img` (element `el`), or why its file
    /// cannot be read.
    fn image_bytes(
        &self,
        img: &::gltf::Image<'a>,
        el: &str,
    ) -> Result<Result<Vec<u8>, String>, ImportError> {
        Ok(Ok(match img.source() {
            ::gltf::image::Source::View { view, .. } => {
                let data = &self.buffers[view.buffer().index()];
                let (o, l) = (view.offset(), view.length());
                o.checked_add(l)
                    .and_then(|e| data.get(o..e))
                    .ok_or_else(|| {
                        self.err(
                            format!("{el}.bufferView"),
                            format!(
                                "bufferViews[{}] is past the end of its buffer",
                                view.index()
                            ),
                        )
                    })?
                    .to_vec()
            }
            ::gltf::image::Source::Uri { uri, .. } if is_file_uri(uri) => {
                match read_limited(self.path, &uri_file(self.path, uri), el) {
                    Ok(bytes) => bytes,
                    Err(e) => return Ok(Err(e.message)),
                }
            }
            ::gltf::image::Source::Uri { uri, .. } => {
                read_uri(self.path, uri, &format!("{el}.uri"))?
            }
        }))
    }
}

/// Triangles of a primitive's index list: `TRIANGLES` in threes (a
/// trailing partial triangle dropped); `TRIANGLE_STRIP` with every other
/// triangle's winding swapped (`(i, i+1, i+2)` for even `i`, `(i+1, i,
/// i+2)` for odd); `TRIANGLE_FAN` as `(0, i+1, i+2)`.
fn triangles(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (0..idx.len().saturating_sub(2))
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i], idx[i + 1], idx[i + 2]]
                } else {
                    [idx[i + 1], idx[i], idx[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..idx.len().saturating_sub(1))
            .map(|i| [idx[0], idx[i], idx[i + 1]])
            .collect(),
        _ => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    }
}

mod accessor;
mod material;
mod validate;
use validate::document;
#[cfg(test)]
mod tests;
