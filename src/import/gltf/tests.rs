//! Unit tests of the glTF reader's pieces (the file-level corpus is
//! tests/e2e/import_cli.rs).

use super::*;

#[test]
fn strips_and_fans_become_triangles_with_one_winding() {
    let idx = [0, 1, 2, 3, 4];
    assert_eq!(
        triangles(Mode::TriangleStrip, &idx),
        vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]
    );
    assert_eq!(
        triangles(Mode::TriangleFan, &idx),
        vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    );
    // A trailing partial triangle is dropped; too few indices give none.
    assert_eq!(triangles(Mode::Triangles, &idx), vec![[0, 1, 2]]);
    assert!(triangles(Mode::TriangleStrip, &[0, 1]).is_empty());
    assert!(triangles(Mode::TriangleFan, &[]).is_empty());
    // A strip of a planar quad: every triangle faces the same way.
    let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
    for t in triangles(Mode::TriangleStrip, &[0, 1, 2, 3]) {
        let [a, b, c] = t.map(|i| p[i as usize]);
        assert!((b - a).cross(c - a).z > 0.0, "{t:?}");
    }
}

#[test]
fn uris_decode_percent_escapes_and_base64() {
    assert_eq!(percent_decode("a%20b.bin"), PathBuf::from("a b.bin"));
    assert_eq!(percent_decode("100%"), PathBuf::from("100%"));
    assert_eq!(percent_decode("%zz%e2%82%ac"), PathBuf::from("%zz€"));
    let p = Path::new("x.gltf");
    assert_eq!(
        read_uri(p, "data:application/octet-stream;base64,AAEC", "b").unwrap(),
        vec![0, 1, 2]
    );
    let e = read_uri(p, "data:text/plain,hello", "buffers[0].uri").unwrap_err();
    assert_eq!(e.element, "buffers[0].uri");
    assert!(read_uri(p, "https://example.com/a.bin", "b").is_err());
}

// ---------------------------------------------------------------------------
// Small documents generated here: one buffer (a data URI) holding every
// bufferView, accessors over them, and the rest of the JSON as given.

/// A glTF document under construction.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
    images: Vec<String>,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Doc {
    /// A bufferView over `bytes` (appended at a 4-byte boundary): its index.
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(format!(
            r#"{{"buffer": 0, "byteOffset": {}, "byteLength": {}}}"#,
            self.bin.len(),
            bytes.len()
        ));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// An accessor of the given JSON members: its index.
    fn accessor(&mut self, json: String) -> usize {
        self.accessors.push(json);
        self.accessors.len() - 1
    }

    /// A FLOAT accessor of type `ty` (`VEC2`, `VEC3`, `VEC4`) over `v`,
    /// with `min`/`max` for `VEC3` (POSITION needs them).
    fn floats(&mut self, ty: &str, v: &[f32]) -> usize {
        let n = match ty {
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        let view = self.view(&f32_bytes(v));
        let bounds = if n == 3 {
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for (i, x) in v.iter().enumerate() {
                lo[i % 3] = lo[i % 3].min(*x);
                hi[i % 3] = hi[i % 3].max(*x);
            }
            format!(r#", "min": {lo:?}, "max": {hi:?}"#)
        } else {
            String::new()
        };
        self.accessor(format!(
            r#"{{"bufferView": {view}, "componentType": 5126, "count": {}, "type": "{ty}"{bounds}}}"#,
            v.len() / n
        ))
    }

    /// A u16 index accessor.
    fn indices(&mut self, idx: &[u16]) -> usize {
        let b: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&b);
        self.accessor(format!(
            r#"{{"bufferView": {view}, "componentType": 5123, "count": {}, "type": "SCALAR"}}"#,
            idx.len()
        ))
    }

    /// An image (PNG bytes) in a bufferView: its index.
    fn image(&mut self, png: &[u8]) -> usize {
        let view = self.view(png);
        self.images.push(format!(
            r#"{{"bufferView": {view}, "mimeType": "image/png"}}"#
        ));
        self.images.len() - 1
    }

    /// The whole JSON, with `rest` (meshes, nodes, materials, ...) after
    /// the buffers, views, accessors and images.
    fn json(&self, rest: &str) -> String {
        use base64::Engine;
        let uri = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        let images = if self.images.is_empty() {
            String::new()
        } else {
            format!(r#", "images": [{}]"#, self.images.join(", "))
        };
        format!(
            r#"{{"asset": {{"version": "2.0"}},
"buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{uri}"}}],
"bufferViews": [{}], "accessors": [{}]{images}, {rest}}}"#,
            self.bin.len(),
            self.views.join(", "),
            self.accessors.join(", "),
        )
    }
}

/// PNG bytes of 8-bit RGB pixels (rows top first).
fn png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().unwrap();
    w.write_image_data(rgb).unwrap();
    w.finish().unwrap();
    out
}

/// The unit square `[0, 1]²` in z = 0 facing +z (two triangles), with
/// normals +z: (POSITION, NORMAL, indices) accessors.
fn square(d: &mut Doc) -> (usize, usize, usize) {
    let p = d.floats("VEC3", &[0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.]);
    let n = d.floats("VEC3", &[0., 0., 1.].repeat(4));
    let i = d.indices(&[0, 1, 2, 0, 2, 3]);
    (p, n, i)
}

fn temp_file(name: &str, text: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static N: AtomicU32 = AtomicU32::new(0);
    let dir = std::env::temp_dir().join(format!(
        "dofray-gltf-test-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The scene of `file` (a glTF shape, as in a scene file) and what a ray
/// from `(x, y, 1)` straight down −z sees: the hit and its material.
fn hit_on(file: &Path, x: f32, y: f32) -> (crate::scene::Scene, crate::geometry::shapes::Hit) {
    let text = format!(
        "[camera]\nposition = [0.5, 0.5, 3]\nlook_at = [0.5, 0.5, 0]\n[[shapes]]\ntype = \"gltf\"\nfile = {:?}\n[[lights]]\ntype = \"environment\"\n",
        file.file_name().unwrap().to_str().unwrap()
    );
    let l = crate::scene::build::load_scene_str(
        &text,
        &file.with_extension("toml"),
        file.parent().unwrap(),
        &Default::default(),
    )
    .unwrap();
    let ray = crate::geometry::Ray {
        o: Vec3::new(x, y, 1.0),
        d: Vec3::NEG_Z,
    };
    let hit = l.scene.primitives.intersect(&ray, f32::INFINITY).unwrap();
    (l.scene, hit)
}

fn tex_coord(hit: &crate::geometry::shapes::Hit) -> crate::shading::texture::TexCoord {
    crate::shading::texture::TexCoord {
        uv: hit.uv,
        uv1: hit.uv1,
        p_world: hit.p,
        p_object: hit.p_object,
    }
}

#[test]
fn a_texture_on_texcoord_1_samples_the_second_set() {
    // A 2×1 image, red | blue. TEXCOORD_0 is the centre of the red
    // texel everywhere, TEXCOORD_1 that of the blue one (glTF uv, v
    // down). The base colour texture on set 1 gives blue at a hit, on
    // set 0 red; a mesh with one set keeps no second array.
    let image = png(2, 1, &[255, 0, 0, 0, 0, 255]);
    for (set, want) in [(1, Vec3::Z), (0, Vec3::X)] {
        let mut d = Doc::default();
        let (p, n, i) = square(&mut d);
        let t0 = d.floats("VEC2", &[0.25, 0.5].repeat(4));
        let t1 = d.floats("VEC2", &[0.75, 0.5].repeat(4));
        d.image(&image);
        let json = d.json(&format!(
            r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}, "NORMAL": {n}, "TEXCOORD_0": {t0}, "TEXCOORD_1": {t1}}}, "indices": {i}, "material": 0}}]}}],
"materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0, "texCoord": {set}}}, "metallicFactor": 0}}}}],
"textures": [{{"source": 0}}], "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
        ));
        let f = temp_file("uv1.gltf", &json);
        let imported = load(&f).unwrap();
        let mesh = &imported.parts[0].mesh;
        assert_eq!(mesh.uvs1.len(), 4);
        assert_eq!(
            imported.materials[0].base_color_texture.unwrap().uv_set,
            set
        );
        assert!(imported.warnings.is_empty(), "{:?}", imported.warnings);
        let (scene, hit) = hit_on(&f, 0.3, 0.6);
        let tc = tex_coord(&hit);
        let material = &scene.materials[scene.shapes[hit.shape as usize].material as usize];
        let crate::shading::material::Material::Principled(pm) = material else {
            panic!("an imported material is principled");
        };
        let id = pm.params().base_color.texture.unwrap();
        let c = scene.texture(id, &tc);
        assert!((c - want).abs().max_element() < 1e-5, "set {set}: {c}");
    }
    // Only TEXCOORD_0: no second array.
    let mut d = Doc::default();
    let (p, n, i) = square(&mut d);
    let t0 = d.floats("VEC2", &[0.25, 0.5].repeat(4));
    let json = d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}, "NORMAL": {n}, "TEXCOORD_0": {t0}}}, "indices": {i}}}]}}],
"nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    ));
    let m = parse(Path::new("one.gltf"), json.as_bytes()).unwrap();
    let mesh = &m.parts[0].mesh;
    assert!(mesh.uvs1.is_empty() && mesh.uvs1.capacity() == 0 && mesh.tangents.is_empty());
}

#[test]
fn higher_uv_sets_and_a_missing_second_set_are_warnings() {
    // texCoord 2 (on the normal texture) reads set 0, with a warning
    // naming the element; a texture on set 1 of a primitive without
    // TEXCOORD_1 warns naming the primitive.
    let mut d = Doc::default();
    let (p, n, i) = square(&mut d);
    let t0 = d.floats("VEC2", &[0.25, 0.5].repeat(4));
    d.image(&png(1, 1, &[128, 128, 255]));
    let json = d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}, "NORMAL": {n}, "TEXCOORD_0": {t0}}}, "indices": {i}, "material": 0}}]}}],
"materials": [{{"normalTexture": {{"index": 0, "texCoord": 2}}, "emissiveTexture": {{"index": 0, "texCoord": 1}}}}],
"textures": [{{"source": 0}}], "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    ));
    let m = parse(Path::new("sets.gltf"), json.as_bytes()).unwrap();
    let mat = &m.materials[0];
    assert_eq!(mat.normal_texture.unwrap().0.uv_set, 0);
    assert_eq!(mat.emission_texture.unwrap().uv_set, 1);
    let w = m.warnings.join("\n");
    assert!(
        w.contains("materials[0].normalTexture") && w.contains("TEXCOORD_2"),
        "{w}"
    );
    assert!(
        w.contains("meshes[0].primitives[0]") && w.contains("lacks"),
        "{w}"
    );
}

/// A normal-mapped square: uvs that give ∂p/∂u = +x, ∂p/∂v = +y, and
/// TANGENT `(0, 1, 0, w)` (along +y, unlike the uvs) when `w` is given;
/// the normal texture tilts the normal along +bitangent (green 230).
/// `node` is the node's JSON (a transform, say).
fn tangent_doc(w: Option<f32>, node: &str) -> String {
    let mut d = Doc::default();
    let (p, n, i) = square(&mut d);
    // glTF uv: v down, so v = 1 − y.
    let t0 = d.floats("VEC2", &[0., 1., 1., 1., 1., 0., 0., 0.]);
    let tangent = match w {
        Some(w) => {
            let t = d.floats("VEC4", &[0., 1., 0., w].repeat(4));
            format!(r#", "TANGENT": {t}"#)
        }
        None => String::new(),
    };
    d.image(&png(1, 1, &[128, 230, 200]));
    d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}, "NORMAL": {n}, "TEXCOORD_0": {t0}{tangent}}}, "indices": {i}, "material": 0}}]}}],
"materials": [{{"normalTexture": {{"index": 0}}}}],
"textures": [{{"source": 0}}], "nodes": [{node}], "scenes": [{{"nodes": [0]}}]"#
    ))
}

/// The normal-mapped shading normal at the square's centre (seen from
/// +z), world space.
fn mapped_normal(json: &str, x: f32) -> Vec3 {
    let f = temp_file("tangent.gltf", json);
    let (scene, hit) = hit_on(&f, x, 0.5);
    let tc = tex_coord(&hit);
    let material = &scene.materials[scene.shapes[hit.shape as usize].material as usize];
    let (_, _, ns) = material.bsdf(
        |t| scene.texture(t, &tc),
        hit.ng,
        hit.ns,
        hit.dpdu,
        hit.dpdv,
        hit.ng.dot(Vec3::Z) > 0.0,
    );
    ns
}

#[test]
fn tangents_give_the_normal_map_frame_and_w_its_handedness() {
    // Green 230 tilts the normal along the bitangent: tan = (2·230/255 −
    // 1) / (2·200/255 − 1) ≈ 1.41, far from the axis.
    let node = r#"{"mesh": 0}"#;
    // Without TANGENT: the uv frame, bitangent +y.
    let n = mapped_normal(&tangent_doc(None, node), 0.5);
    assert!(n.y > 0.5 && n.x.abs() < 0.05, "uv frame: {n}");
    // TANGENT (0, 1, 0, w): bitangent w · (z × y) = −w x.
    let n = mapped_normal(&tangent_doc(Some(1.0), node), 0.5);
    assert!(n.x < -0.5 && n.y.abs() < 0.05, "w = +1: {n}");
    let n = mapped_normal(&tangent_doc(Some(-1.0), node), 0.5);
    assert!(n.x > 0.5 && n.y.abs() < 0.05, "w = −1: {n}");
    // Mirrored in x by the node: the tilt is the mirror image of w = +1's
    // (+x), the handedness flipped with the transform.
    let mirror = r#"{"mesh": 0, "scale": [-1, 1, 1], "translation": [1, 0, 0]}"#;
    let n = mapped_normal(&tangent_doc(Some(1.0), mirror), 0.5);
    assert!(n.x > 0.5 && n.y.abs() < 0.05, "mirrored, w = +1: {n}");
    // All unit and above the surface.
    assert!((n.length() - 1.0).abs() < 1e-5 && n.z > 0.0);
}

#[test]
fn a_normal_texture_on_set_1_without_tangents_follows_set_1() {
    // TEXCOORD_0 as in `tangent_doc` (∂p/∂u = +x, ∂p/∂v = +y);
    // TEXCOORD_1 turned a quarter: glTF (y, x) at (x, y), so in dofray's
    // uv (v up) ∂p/∂u₁ = +y, ∂p/∂v₁ = −x. The green tilt follows the
    // normal texture's set: +y on set 0, −x on set 1.
    for (set, want) in [(0, Vec3::Y), (1, Vec3::NEG_X)] {
        let mut d = Doc::default();
        let (p, n, i) = square(&mut d);
        let t0 = d.floats("VEC2", &[0., 1., 1., 1., 1., 0., 0., 0.]);
        let t1 = d.floats("VEC2", &[0., 0., 0., 1., 1., 1., 1., 0.]);
        d.image(&png(1, 1, &[128, 230, 200]));
        let json = d.json(&format!(
            r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}, "NORMAL": {n}, "TEXCOORD_0": {t0}, "TEXCOORD_1": {t1}}}, "indices": {i}, "material": 0}}]}}],
"materials": [{{"normalTexture": {{"index": 0, "texCoord": {set}}}}}],
"textures": [{{"source": 0}}], "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
        ));
        let n = mapped_normal(&json, 0.5);
        assert!(n.dot(want) > 0.5 && n.z > 0.3, "set {set}: {n}");
    }
}

/// The triangle (0,0,0) (1,0,0) (0,1,0) whose POSITION accessor is
/// `position` (JSON members), under one node.
fn triangle_json(d: &mut Doc, position: String, extra_attributes: &str) -> String {
    let pos = d.accessor(position);
    d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}{extra_attributes}}}}}]}}],
"nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    ))
}

/// Sparse data: u8 `indices` and f32 `values` bufferViews.
fn sparse_views(d: &mut Doc, indices: &[u8], values: &[f32]) -> (usize, usize) {
    (d.view(indices), d.view(&f32_bytes(values)))
}

const TRI: [f32; 9] = [0., 0., 0., 1., 0., 0., 0., 1., 0.];
const BOUNDS: &str = r#""min": [0, 0, 0], "max": [2, 2, 0]"#;

#[test]
fn sparse_accessors_replace_elements() {
    // Base data, then vertex 1 moved to (2, 0, 0).
    let mut d = Doc::default();
    let base = d.view(&f32_bytes(&TRI));
    let (iv, vv) = sparse_views(&mut d, &[1], &[2., 0., 0.]);
    let json = triangle_json(
        &mut d,
        format!(
            r#"{{"bufferView": {base}, "componentType": 5126, "count": 3, "type": "VEC3", {BOUNDS},
               "sparse": {{"count": 1, "indices": {{"bufferView": {iv}, "componentType": 5121}}, "values": {{"bufferView": {vv}}}}}}}"#
        ),
        "",
    );
    let m = parse(Path::new("sparse.gltf"), json.as_bytes()).unwrap();
    assert_eq!(
        m.parts[0].mesh.positions,
        vec![Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::Y]
    );
    // No bufferView: zeros, then vertices 1 and 2 (u16 indices, at a
    // byte offset).
    let mut d = Doc::default();
    let iv = d.view(&[9, 9, 1, 0, 2, 0]);
    let vv = d.view(&f32_bytes(&[0., 0., 0., 1., 0., 0., 0., 2., 0.]));
    let json = triangle_json(
        &mut d,
        format!(
            r#"{{"componentType": 5126, "count": 3, "type": "VEC3", {BOUNDS},
               "sparse": {{"count": 2, "indices": {{"bufferView": {iv}, "byteOffset": 2, "componentType": 5123}}, "values": {{"bufferView": {vv}, "byteOffset": 12}}}}}}"#
        ),
        "",
    );
    let m = parse(Path::new("zeros.gltf"), json.as_bytes()).unwrap();
    assert_eq!(
        m.parts[0].mesh.positions,
        vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 0.0)]
    );
}

/// `parse` fails with an error whose element contains `element` and
/// whose message contains `message` (not the catch-all of a panic).
fn refused(json: &str, element: &str, message: &str) {
    let e = parse(Path::new("bad.gltf"), json.as_bytes()).unwrap_err();
    assert!(
        e.element.contains(element) && e.message.contains(message),
        "wanted '{element}' / '{message}', got: {e}"
    );
    assert!(!e.message.contains("failed on malformed data"), "{e}");
}

#[test]
fn malformed_sparse_accessors_are_errors_naming_the_element() {
    // (sparse count, u8 indices, values, indices byteOffset, values
    // bufferView override) → the element and message expected.
    let sparse = |count: usize, idx: &[u8], ioff: usize, values_view: Option<usize>| {
        let mut d = Doc::default();
        let base = d.view(&f32_bytes(&TRI));
        let (iv, vv) = sparse_views(&mut d, idx, &[5.; 6]);
        let vv = values_view.unwrap_or(vv);
        triangle_json(
            &mut d,
            format!(
                r#"{{"bufferView": {base}, "componentType": 5126, "count": 3, "type": "VEC3", {BOUNDS},
                   "sparse": {{"count": {count}, "indices": {{"bufferView": {iv}, "byteOffset": {ioff}, "componentType": 5121}}, "values": {{"bufferView": {vv}}}}}}}"#
            ),
            "",
        )
    };
    let pos = "meshes[0].primitives[0].attributes.POSITION";
    refused(
        &sparse(1, &[3], 0, None),
        &format!("{pos} (accessors[0].sparse.indices)"),
        "index 0 is 3, past the accessor's count 3",
    );
    refused(
        &sparse(2, &[1, 1], 0, None),
        "accessors[0].sparse.indices",
        "must strictly increase",
    );
    refused(
        &sparse(2, &[0, 1], 1, None),
        "accessors[0].sparse.indices",
        "out of range",
    );
    refused(
        &sparse(4, &[0, 1, 2, 3], 0, None),
        "accessors[0].sparse.count",
        "more than the accessor's count 3",
    );
    // Values read from the 2-byte indices view: out of range.
    refused(
        &sparse(1, &[0, 1], 0, Some(1)),
        "accessors[0].sparse.values",
        "out of range",
    );
    // A bufferView that does not exist (the gltf crate's validation).
    refused(
        &sparse(1, &[0], 0, Some(9)),
        "accessors[0].sparse.values.bufferView",
        "",
    );
    // A bufferView past the end of its buffer.
    let mut d = Doc::default();
    let base = d.view(&f32_bytes(&TRI));
    let (iv, _) = sparse_views(&mut d, &[0], &[5.; 3]);
    d.views
        .push(r#"{"buffer": 0, "byteOffset": 40, "byteLength": 4000}"#.into());
    let json = triangle_json(
        &mut d,
        format!(
            r#"{{"bufferView": {base}, "componentType": 5126, "count": 3, "type": "VEC3", {BOUNDS},
               "sparse": {{"count": 1, "indices": {{"bufferView": {iv}, "componentType": 5121}}, "values": {{"bufferView": 3}}}}}}"#
        ),
        "",
    );
    refused(&json, "bufferViews[3]", "past the end of buffers[0]");
    // A huge count without a bufferView is refused before allocating.
    let mut d = Doc::default();
    let (iv, vv) = sparse_views(&mut d, &[0], &[5.; 3]);
    let json = triangle_json(
        &mut d,
        format!(
            r#"{{"componentType": 5126, "count": 4000000000, "type": "VEC3", {BOUNDS},
               "sparse": {{"count": 1, "indices": {{"bufferView": {iv}, "componentType": 5121}}, "values": {{"bufferView": {vv}}}}}}}"#
        ),
        "",
    );
    refused(&json, "accessors[0].count", "at most 2 GiB");
}

#[test]
fn bad_tangents_are_errors_naming_the_attribute() {
    let tel = "meshes[0].primitives[0].attributes.TANGENT";
    let with_tangent = |ty: &str, t: &[f32]| {
        let mut d = Doc::default();
        let nrm = d.floats("VEC3", &[0., 0., 1.].repeat(3));
        let tan = d.floats(ty, t);
        let base = d.view(&f32_bytes(&TRI));
        triangle_json(
            &mut d,
            format!(
                r#"{{"bufferView": {base}, "componentType": 5126, "count": 3, "type": "VEC3", {BOUNDS}}}"#
            ),
            &format!(r#", "NORMAL": {nrm}, "TANGENT": {tan}"#),
        )
    };
    refused(
        &with_tangent("VEC4", &[1., 0., 0., 1.].repeat(2)),
        tel,
        "has 2 elements, POSITION has 3",
    );
    let mut nan = [1., 0., 0., 1.].repeat(3);
    nan[5] = f32::NAN;
    refused(&with_tangent("VEC4", &nan), tel, "tangent 1 is not finite");
    refused(
        &with_tangent("VEC3", &[1., 0., 0.].repeat(3)),
        tel,
        "expected VEC4",
    );
    // A good one is read, w kept as its sign.
    let m = parse(
        Path::new("t.gltf"),
        with_tangent("VEC4", &[2., 0., 0., -1.].repeat(3)).as_bytes(),
    )
    .unwrap();
    assert_eq!(
        m.parts[0].mesh.tangents,
        vec![glam::Vec4::new(1.0, 0.0, 0.0, -1.0); 3]
    );
}

#[test]
fn sparse_offsets_and_counts_never_reach_the_panic_guard() {
    // Every combination of absurd and ordinary counts and offsets is
    // either read or refused by the range checks, never by a panic
    // (which `parse` would turn into its catch-all error).
    let big = [0u64, 1, 2, 3, 4, 7, 12, 1 << 32, 1 << 62, u64::MAX];
    let (mut cases, mut read) = (0, 0);
    for base in [true, false] {
        for count in [1u64, 3, 4, 1 << 32] {
            for &n in &big {
                for &ioff in &big[..8] {
                    for &voff in &[0u64, 4, 12, 1 << 32, u64::MAX] {
                        let mut d = Doc::default();
                        let bv = d.view(&f32_bytes(&TRI));
                        let (iv, vv) = sparse_views(&mut d, &[0, 1, 2, 3], &[5.; 12]);
                        let view = if base {
                            format!(r#""bufferView": {bv}, "#)
                        } else {
                            String::new()
                        };
                        let json = triangle_json(
                            &mut d,
                            format!(
                                r#"{{{view}"componentType": 5126, "count": {count}, "type": "VEC3", {BOUNDS},
                                   "sparse": {{"count": {n}, "indices": {{"bufferView": {iv}, "byteOffset": {ioff}, "componentType": 5121}}, "values": {{"bufferView": {vv}, "byteOffset": {voff}}}}}}}"#
                            ),
                            "",
                        );
                        match parse(Path::new("sweep.gltf"), json.as_bytes()) {
                            Ok(_) => read += 1,
                            Err(e) => assert!(
                                !e.message.contains("failed on malformed data"),
                                "base {base}, count {count}, sparse {n}, offsets {ioff} {voff}: {e}"
                            ),
                        }
                        cases += 1;
                    }
                }
            }
        }
    }
    assert_eq!(cases, 2 * 4 * 10 * 8 * 5);
    // Some are valid (a count of 3 with small sparse counts and offsets).
    assert!(read > 0 && read < cases, "{read} of {cases} read");
}

#[test]
fn an_unreadable_image_is_a_warning_per_material_and_no_texture() {
    // One image that does not decode, used by two materials: each gets a
    // warning naming it and the slot; neither keeps the texture.
    let mut d = Doc::default();
    let (p, n, i) = square(&mut d);
    d.image(b"not a png");
    let json = d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}, "NORMAL": {n}}}, "indices": {i}, "material": 0}}, {{"attributes": {{"POSITION": {p}}}, "indices": {i}, "material": 1}}]}}],
"materials": [{{"name": "A", "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.5, 0.5, 1], "baseColorTexture": {{"index": 0}}}}}}, {{"name": "B", "emissiveTexture": {{"index": 0}}, "emissiveFactor": [1, 1, 1]}}],
"textures": [{{"source": 0}}], "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    ));
    let m = parse(Path::new("bad_image.gltf"), json.as_bytes()).unwrap();
    let (a, b) = (&m.materials[0], &m.materials[1]);
    assert!(a.base_color_texture.is_none() && b.emission_texture.is_none());
    assert_eq!((a.base_color, b.emission), (Vec3::splat(0.5), Vec3::ONE));
    assert!(m.images.is_empty());
    assert_eq!(m.warnings.len(), 2, "{:?}", m.warnings);
    for (w, name, slot) in [
        (&m.warnings[0], "'A'", "baseColorTexture"),
        (&m.warnings[1], "'B'", "emissiveTexture"),
    ] {
        assert!(
            w.contains(name) && w.contains(slot) && w.contains("images[0]"),
            "{w}"
        );
        assert!(w.contains("factor alone"), "{w}");
    }
}

#[path = "validate_tests.rs"]
mod validate_tests;
