//! Unit tests of the specification's structural rules (validate.rs):
//! each refusal names the element, also where the walk does not read it.
//! The documents are built with the helpers of tests.rs.

use super::*;

/// The square's mesh (POSITION 0, NORMAL 1, indices 2) under one node.
const SQUARE_SCENE: &str = r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
"nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]"#;

/// The square (views 0..3 over 108 bytes, accessors 0..3) with further
/// raw bufferViews, accessors and images, and `rest` after them.
fn square_with(views: &[&str], accessors: &[&str], images: &[&str], rest: &str) -> String {
    let mut d = Doc::default();
    square(&mut d);
    d.views.extend(views.iter().map(|v| v.to_string()));
    d.accessors.extend(accessors.iter().map(|a| a.to_string()));
    d.images.extend(images.iter().map(|i| i.to_string()));
    d.json(rest)
}

#[test]
fn asset_versions_other_than_2_are_refused() {
    let ok = square_with(&[], &[], &[], SQUARE_SCENE);
    parse(Path::new("ok.gltf"), ok.as_bytes()).unwrap();
    let v = |version: &str| ok.replacen(r#""version": "2.0""#, version, 1);
    // A later 2.x stays readable (glTF's forward compatibility).
    parse(Path::new("v21.gltf"), v(r#""version": "2.1""#).as_bytes()).unwrap();
    let min20 = v(r#""version": "2.1", "minVersion": "2.0""#);
    parse(Path::new("min.gltf"), min20.as_bytes()).unwrap();
    for (version, element, message) in [
        (
            r#""version": "1.0""#,
            "asset.version",
            "is '1.0': dofray reads glTF 2.x only",
        ),
        (r#""version": "3.0""#, "asset.version", "glTF 2.x only"),
        (
            r#""version": "2""#,
            "asset.version",
            "expected <major>.<minor>",
        ),
        (
            r#""version": "2.1", "minVersion": "2.1""#,
            "asset.minVersion",
            "needs a glTF 2.1 reader",
        ),
        (
            r#""version": "2.0", "minVersion": "2.1""#,
            "asset.minVersion",
            "later than asset.version '2.0'",
        ),
        (
            r#""version": "2.0", "minVersion": "x""#,
            "asset.minVersion",
            "<major>.<minor>",
        ),
    ] {
        refused(&v(version), element, message);
    }
    // A glTF 1.0 file (objects keyed by id): its version, not its layout.
    refused(
        r#"{"asset": {"version": "1.0"}, "meshes": {"m": {"primitives": []}}}"#,
        "asset.version",
        "glTF 2.x only",
    );
}

#[test]
fn buffer_views_and_accessors_out_of_the_rules_are_refused() {
    let sq = |views: &[&str], accessors: &[&str]| square_with(views, accessors, &[], SQUARE_SCENE);
    // The buffer's byteLength (not its data) bounds the views.
    let short = sq(&[], &[]).replacen(
        r#""byteLength": 108, "uri""#,
        r#""byteLength": 100, "uri""#,
        1,
    );
    refused(
        &short,
        "bufferViews[2]",
        "byteOffset 96 + byteLength 12 reaches past buffers[0]'s byteLength 100",
    );
    let unused = r#"{"buffer": 0, "byteOffset": 0, "byteLength": 8, "byteStride": 6}"#;
    refused(
        &sq(&[unused], &[]),
        "bufferViews[3].byteStride",
        "is 6: must be a multiple of 4",
    );
    let wide = r#"{"buffer": 0, "byteOffset": 0, "byteLength": 8, "byteStride": 12}"#;
    refused(
        &sq(&[wide], &[]),
        "bufferViews[3].byteStride",
        "more than the view's byteLength 8",
    );
    let empty = r#"{"buffer": 0, "byteOffset": 0, "byteLength": 0}"#;
    refused(
        &sq(&[empty], &[]),
        "bufferViews[3].byteLength",
        "at least 1",
    );
    // Accessors the walk never reads are checked too.
    let acc = |members: &str| {
        format!(r#"{{"bufferView": 0, "componentType": 5126, "type": "VEC3", {members}}}"#)
    };
    for (members, element, message) in [
        (
            r#""count": 5"#,
            "accessors[3]",
            "reaches past bufferViews[0]: 5 elements of 12 bytes (stride 12) from byteOffset 0 need 60 bytes, the view has 48",
        ),
        (
            r#""count": 1, "byteOffset": 2"#,
            "accessors[3].byteOffset",
            "is 2: not a multiple of the component size 4",
        ),
        (r#""count": 0"#, "accessors[3].count", "at least 1"),
        (
            r#""count": 1, "normalized": true"#,
            "accessors[3].normalized",
            "only 8- and 16-bit integers",
        ),
    ] {
        refused(&sq(&[], &[&acc(members)]), element, message);
    }
    // In the buffer: bufferView offset 2 + accessor offset 0.
    let odd = r#"{"buffer": 0, "byteOffset": 2, "byteLength": 12}"#;
    let on_odd = r#"{"bufferView": 3, "componentType": 5126, "count": 1, "type": "VEC3"}"#;
    refused(
        &sq(&[odd], &[on_odd]),
        "accessors[3]",
        "starts at byte 2 of buffers[0]",
    );
    // Sparse parts: a count of 0; a strided indices view.
    let strided = r#"{"buffer": 0, "byteOffset": 96, "byteLength": 12, "byteStride": 4}"#;
    for (sparse, element, message) in [
        (
            r#""count": 0, "indices": {"bufferView": 2, "componentType": 5121}, "values": {"bufferView": 0}"#,
            "accessors[3].sparse.count",
            "at least 1",
        ),
        (
            r#""count": 1, "indices": {"bufferView": 3, "componentType": 5121}, "values": {"bufferView": 0}"#,
            "accessors[3].sparse.indices",
            "byteStride (4): glTF forbids one for sparse indices",
        ),
        (
            r#""count": 2, "indices": {"bufferView": 2, "componentType": 5121}, "values": {"bufferView": 2}"#,
            "accessors[3].sparse.values",
            "reaches past bufferViews[2]",
        ),
    ] {
        let a = format!(
            r#"{{"componentType": 5126, "count": 4, "type": "VEC3", "sparse": {{{sparse}}}}}"#
        );
        refused(&sq(&[strided], &[&a]), element, message);
    }
    // A buffer of no bytes.
    let json = sq(&[], &[]).replacen(
        r#""buffers": ["#,
        r#""buffers": [{"byteLength": 0, "uri": "data:application/octet-stream;base64,"}, "#,
        1,
    );
    let json = json.replace(r#"{"buffer": 0,"#, r#"{"buffer": 1,"#);
    refused(&json, "buffers[0].byteLength", "at least 1");
}

#[test]
fn primitives_out_of_the_rules_are_refused() {
    // Indices (u16) in a view with a byteStride.
    let mut d = Doc::default();
    let p = d.floats("VEC3", &[0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.]);
    let iv = d.view(&[
        0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0,
    ]);
    d.views[iv] = d.views[iv].replace('}', r#", "byteStride": 4}"#);
    let i = d.accessor(format!(
        r#"{{"bufferView": {iv}, "componentType": 5123, "count": 6, "type": "SCALAR"}}"#
    ));
    let json = d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}}}, "indices": {i}}}]}}], "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    ));
    refused(
        &json,
        "meshes[0].primitives[0].indices",
        "which has a byteStride (4): glTF forbids one for indices",
    );
    // TEXCOORD_0 (normalized u16) at byte 2 of its view.
    let uv_view = r#"{"buffer": 0, "byteOffset": 0, "byteLength": 18}"#;
    let uv = r#"{"bufferView": 3, "byteOffset": 2, "componentType": 5123, "normalized": true, "count": 4, "type": "VEC2"}"#;
    let with =
        |attrs: &str| SQUARE_SCENE.replace(r#""NORMAL": 1"#, &format!(r#""NORMAL": 1, {attrs}"#));
    refused(
        &square_with(&[uv_view], &[uv], &[], &with(r#""TEXCOORD_0": 3"#)),
        "meshes[0].primitives[0].attributes.TEXCOORD_0",
        "accessors[3] starts at byteOffset 2 of bufferViews[3]: a vertex attribute must be 4-byte aligned",
    );
    // An attribute dofray does not read, of another count.
    let colour = r#"{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}"#;
    refused(
        &square_with(&[], &[colour], &[], &with(r#""COLOR_0": 3"#)),
        "meshes[0].primitives[0].attributes.COLOR_0",
        "has 3 elements, POSITION has 4",
    );
    // NORMAL over POSITION's view, which has no byteStride.
    let normal = r#"{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"}"#;
    let scene = SQUARE_SCENE.replace(r#""NORMAL": 1"#, r#""NORMAL": 3"#);
    refused(
        &square_with(&[], &[normal], &[], &scene),
        "bufferViews[0]",
        "holds two vertex attributes (accessors[0] and accessors[3]) but has no byteStride",
    );
    // Index 255 of u8 indices over 256 vertices: the restart value.
    let mut d = Doc::default();
    let v: Vec<f32> = (0..256)
        .flat_map(|k| [k as f32, (k % 2) as f32, 0.0])
        .collect();
    let p = d.floats("VEC3", &v);
    let iv = d.view(&[0, 1, 255]);
    let i = d.accessor(format!(
        r#"{{"bufferView": {iv}, "componentType": 5121, "count": 3, "type": "SCALAR"}}"#
    ));
    let json = d.json(&format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {p}}}, "indices": {i}}}]}}], "nodes": [{{"mesh": 0}}], "scenes": [{{"nodes": [0]}}]"#
    ));
    refused(
        &json,
        "meshes[0].primitives[0].indices (accessors[1])",
        "index 2 is 255, the primitive restart value of U8",
    );
}

#[test]
fn node_forests_images_cameras_and_extensions_follow_the_rules() {
    let sq = |rest: &str| square_with(&[], &[], &[], rest);
    let mesh = r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 2}]}]"#;
    for (rest, element, message) in [
        (
            r#""nodes": [{"children": [2]}, {"children": [2]}, {"mesh": 0}], "scenes": [{"nodes": [0, 1]}]"#,
            "nodes[2]",
            "is a child of both nodes[0] and nodes[1]",
        ),
        (
            r#""nodes": [{"children": [1, 1]}, {"mesh": 0}], "scenes": [{"nodes": [0]}]"#,
            "nodes[0].children",
            "lists nodes[1] twice",
        ),
        (
            r#""nodes": [{"children": [1]}, {"mesh": 0}], "scenes": [{"nodes": [0, 1]}]"#,
            "scenes[0].nodes[1]",
            "nodes[1] is a child of nodes[0]: a scene lists root nodes only",
        ),
        (
            r#""nodes": [{"mesh": 0}], "scenes": [{"nodes": [0, 0]}]"#,
            "scenes[0].nodes",
            "lists nodes[0] twice",
        ),
        // No scene: the cycle 1 ↔ 2 is nobody's descendant, still refused.
        (
            r#""nodes": [{"mesh": 0}, {"children": [2]}, {"children": [1]}]"#,
            "nodes[1]",
            "is its own ancestor",
        ),
        (
            r#""nodes": [{"mesh": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "translation": [0, 0, 1]}], "scenes": [{"nodes": [0]}]"#,
            "nodes[0]",
            "both a matrix and translation/rotation/scale",
        ),
    ] {
        refused(&sq(&format!("{mesh}, {rest}")), element, message);
    }
    let cam = |c: &str| {
        sq(&format!(
            r#"{mesh}, "nodes": [{{"mesh": 0, "camera": 0}}], "scenes": [{{"nodes": [0]}}], "cameras": [{c}]"#
        ))
    };
    for (c, element, message) in [
        (
            r#"{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 1, "zfar": 0.5}}"#,
            "cameras[0].perspective.zfar",
            "must be greater than znear 1",
        ),
        (
            r#"{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0}}"#,
            "cameras[0].perspective.znear",
            "above zero",
        ),
        (
            r#"{"type": "orthographic", "orthographic": {"xmag": 0, "ymag": 1, "znear": 0, "zfar": 1}}"#,
            "cameras[0].orthographic",
            "must not be zero",
        ),
        (
            r#"{"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 2, "zfar": 1}}"#,
            "cameras[0].orthographic.zfar",
            "greater than znear 2",
        ),
    ] {
        refused(&cam(c), element, message);
    }
    for (img, element, message) in [
        (
            r#"{"bufferView": 0}"#,
            "images[0].mimeType",
            "is missing: glTF requires it with a bufferView",
        ),
        (
            r#"{"bufferView": 0, "mimeType": "image/png", "uri": "a.png"}"#,
            "images[0]",
            "has both a uri and a bufferView",
        ),
        (
            r#"{"name": "nothing"}"#,
            "images[0]",
            "has neither a uri nor a bufferView",
        ),
    ] {
        refused(
            &square_with(&[], &[], &[img], SQUARE_SCENE),
            element,
            message,
        );
    }
    let required = sq(&format!(
        r#"{SQUARE_SCENE}, "extensionsRequired": ["KHR_materials_ior"]"#
    ));
    refused(
        &required,
        "extensionsRequired[0]",
        "'KHR_materials_ior' is not in extensionsUsed",
    );
    let both = sq(&format!(
        r#"{SQUARE_SCENE}, "extensionsUsed": ["KHR_materials_ior"], "extensionsRequired": ["KHR_materials_ior"]"#
    ));
    parse(Path::new("ior.gltf"), both.as_bytes()).unwrap();
}

/// GLB bytes: the header (its length `total_extra` bytes off the file's
/// when non-zero), the JSON chunk (space-padded when `pad`), the BIN
/// chunk, then `more` raw bytes.
fn glb_bytes(json: &str, bin: &[u8], pad: bool, more: &[u8]) -> Vec<u8> {
    let mut json = json.as_bytes().to_vec();
    while pad && !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut body = Vec::new();
    for (ty, data) in [(b"JSON", &json[..]), (b"BIN\0", bin)] {
        body.extend((data.len() as u32).to_le_bytes());
        body.extend(ty);
        body.extend(data);
    }
    body.extend(more);
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + body.len()) as u32).to_le_bytes());
    out.extend(body);
    out
}

#[test]
fn glb_layouts_out_of_the_rules_are_refused() {
    let json = r#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36}], "bufferViews": [{"buffer": 0, "byteLength": 36}],
"accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}],
"meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}], "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}"#;
    let bin = f32_bytes(&TRI);
    let glb = |bytes: Vec<u8>| parse(Path::new("t.glb"), &bytes);
    let m = glb(glb_bytes(json, &bin, true, &[])).unwrap();
    assert_eq!(m.parts[0].mesh.positions.len(), 3);
    let fails = |bytes: Vec<u8>, message: &str| {
        let e = glb(bytes).unwrap_err();
        assert!(
            e.message.starts_with("malformed GLB: ") && e.message.contains(message),
            "{e}"
        );
    };
    let mut longer = glb_bytes(json, &bin, true, &[]);
    longer.extend([0; 4]);
    fails(longer, "the header gives a length of");
    let unpadded = format!("{json}{}", " ".repeat(4 - json.len() % 4 + 1));
    fails(glb_bytes(&unpadded, &bin, false, &[]), "chunk 0 (JSON) is");
    let mut second_bin = 4u32.to_le_bytes().to_vec();
    second_bin.extend(b"BIN\0\0\0\0\0");
    fails(
        glb_bytes(json, &bin, true, &second_bin),
        "a second BIN chunk",
    );
    // An unknown chunk type is ignored.
    let mut other = 4u32.to_le_bytes().to_vec();
    other.extend(b"XTRA\0\0\0\0");
    glb(glb_bytes(json, &bin, true, &other)).unwrap();
    let two = json.replacen(
        r#"[{"byteLength": 36}]"#,
        r#"[{"byteLength": 36}, {"byteLength": 4}]"#,
        1,
    );
    let e = glb(glb_bytes(&two, &bin, true, &[])).unwrap_err();
    assert_eq!(e.element, "buffers[1]", "{e}");
    assert!(
        e.message
            .contains("only buffers[0] may be the GLB binary chunk"),
        "{e}"
    );
    // A Blender file under a glTF name: said so, not a bad magic.
    let e = parse(Path::new("scene.glb"), b"BLENDER-v404REND").unwrap_err();
    assert!(
        e.message.starts_with("is a Blender file") && e.message.contains("File > Export"),
        "{e}"
    );
}
