//! glTF and OBJ + MTL import through the real binary: a corpus of bad
//! files (each a clear error naming the file and the element, exit code 2,
//! no panic), and the checks that the import is right: the node hierarchy,
//! a glTF camera against the same camera written in TOML (bit-identical
//! images), a `KHR_lights_punctual` point light against the analytic
//! radiance, and OBJ per-face materials. The warnings: missing textures
//! (one policy for glTF and OBJ, errors with `--strict`), thin-walled
//! glass, what Blender's exporter drops; files of other tools (`.blend`)
//! refused with how to export glTF. Every file is generated here.

use crate::util;

use std::path::{Path, PathBuf};

/// Little-endian bytes of `f32` values.
fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Standard base64 (for data URIs).
fn b64(bytes: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A glTF document: one triangle (positions `pos`, u16 indices `idx`)
/// under `nodes`, with `extra` top-level members spliced in. The buffer
/// is a data URI unless `buffer_uri` names a file.
struct Doc {
    pos: Vec<f32>,
    idx: Vec<u16>,
    nodes: String,
    scene_nodes: String,
    mesh_extra: String,
    accessor_count: Option<usize>,
    /// Members spliced into the POSITION accessor (`, "sparse": {...}`).
    position_extra: String,
    extra: String,
    buffer_uri: Option<String>,
}

impl Default for Doc {
    fn default() -> Self {
        Doc {
            pos: vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            idx: vec![0, 1, 2],
            nodes: r#"{"name": "Tri", "mesh": 0}"#.into(),
            scene_nodes: "[0]".into(),
            mesh_extra: String::new(),
            accessor_count: None,
            position_extra: String::new(),
            extra: String::new(),
            buffer_uri: None,
        }
    }
}

impl Doc {
    fn bin(&self) -> Vec<u8> {
        let mut b = f32s(&self.pos);
        for i in &self.idx {
            b.extend(i.to_le_bytes());
        }
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
        b
    }

    /// The JSON; `glb` leaves the buffer's URI out (the BIN chunk).
    fn json(&self, glb: bool) -> String {
        let bin = self.bin();
        let pos_len = self.pos.len() * 4;
        let uri = match (&self.buffer_uri, glb) {
            (_, true) => String::new(),
            (Some(u), false) => format!(r#", "uri": "{u}""#),
            (None, false) => format!(
                r#", "uri": "data:application/octet-stream;base64,{}""#,
                b64(&bin)
            ),
        };
        format!(
            r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": {}}}],
"nodes": [{}],
"meshes": [{{"name": "TriMesh", "primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1{}}}]}}],
"buffers": [{{"byteLength": {}{uri}}}],
"bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": {pos_len}}}, {{"buffer": 0, "byteOffset": {pos_len}, "byteLength": {}}}],
"accessors": [{{"bufferView": 0, "componentType": 5126, "count": {}, "type": "VEC3", {}{}}},
  {{"bufferView": 1, "componentType": 5123, "count": {}, "type": "SCALAR"}}]{}}}"#,
            self.scene_nodes,
            self.nodes,
            self.mesh_extra,
            bin.len(),
            self.idx.len() * 2,
            self.accessor_count.unwrap_or(self.pos.len() / 3),
            self.min_max(),
            self.position_extra,
            self.idx.len(),
            self.extra
        )
    }

    /// POSITION's `min` and `max` (required by glTF), over the finite
    /// coordinates.
    fn min_max(&self) -> String {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (i, v) in self.pos.iter().enumerate() {
            if v.is_finite() {
                lo[i % 3] = lo[i % 3].min(*v);
                hi[i % 3] = hi[i % 3].max(*v);
            }
        }
        format!(r#""min": {lo:?}, "max": {hi:?}"#)
    }

    /// The same as a `.glb`: header, JSON chunk, BIN chunk.
    fn glb(&self) -> Vec<u8> {
        let mut json = self.json(true).into_bytes();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let bin = self.bin();
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((json.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(&json);
        out.extend((bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(&bin);
        out
    }
}

/// `dofray check FILE`: asserts exit code 2 and an error naming the file
/// and each of `needles`, without a panic.
fn refused(file: &Path, needles: &[&str]) {
    let r = util::bin().arg("check").arg(file).output().unwrap();
    let err = util::stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{}: {err}", file.display());
    assert!(!err.contains("panicked"), "{err}");
    let name = file.file_name().unwrap().to_string_lossy();
    assert!(err.contains(name.as_ref()), "names the file: {err}");
    for n in needles {
        assert!(err.contains(n), "'{n}' not in: {err}");
    }
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn bad_gltf_and_glb_files_are_clear_errors() {
    let d = util::temp_dir("import-bad");
    let good = Doc::default();
    // Sanity: the generated files themselves are fine, both forms.
    for (name, bytes) in [
        ("ok.gltf", good.json(false).into_bytes()),
        ("ok.glb", good.glb()),
    ] {
        let p = write(&d, name, &bytes);
        let r = util::bin().arg("check").arg(&p).output().unwrap();
        assert!(r.status.success(), "{name}: {}", util::stderr(&r));
    }

    let mut bad_magic = good.glb();
    bad_magic[..4].copy_from_slice(b"glTX");
    refused(&write(&d, "magic.glb", &bad_magic), &["bad magic"]);

    let glb = good.glb();
    refused(
        &write(&d, "truncated.glb", &glb[..glb.len() - 10]),
        &["malformed GLB"],
    );
    refused(&write(&d, "header-only.glb", &glb[..12]), &["GLB"]);

    let out_of_range = Doc {
        accessor_count: Some(100),
        ..Doc::default()
    };
    refused(
        &write(&d, "range.gltf", out_of_range.json(false).as_bytes()),
        &[
            "meshes[0].primitives[0].attributes.POSITION (accessors[0])",
            "out of range",
        ],
    );

    let past = Doc {
        idx: vec![0, 1, 7],
        ..Doc::default()
    };
    refused(
        &write(&d, "indices.glb", &past.glb()),
        &[
            "meshes[0].primitives[0].indices",
            "index 2 is 7, past the vertex count 3",
        ],
    );

    let nan = Doc {
        pos: vec![0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..Doc::default()
    };
    refused(
        &write(&d, "nan.glb", &nan.glb()),
        &[
            "meshes[0].primitives[0].attributes.POSITION",
            "vertex 1 is not finite",
        ],
    );

    let missing_buffer = Doc {
        buffer_uri: Some("nowhere.bin".into()),
        ..Doc::default()
    };
    refused(
        &write(&d, "buffer.gltf", missing_buffer.json(false).as_bytes()),
        &["buffers[0].uri", "nowhere.bin"],
    );

    let required = Doc {
        extra: r#", "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"]"#.into(),
        ..Doc::default()
    };
    refused(
        &write(&d, "required.glb", &required.glb()),
        &["extensionsRequired[0]", "KHR_draco_mesh_compression"],
    );

    let lines = Doc {
        mesh_extra: r#", "mode": 1"#.into(),
        ..Doc::default()
    };
    refused(
        &write(&d, "lines.glb", &lines.glb()),
        &["meshes[0].primitives[0].mode", "only triangles"],
    );

    // Sparse POSITION values read past their bufferView (the 6 bytes of
    // the indices): refused, naming the accessor's sparse values.
    let sparse = Doc {
        position_extra: r#", "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123}, "values": {"bufferView": 1, "byteOffset": 2}}"#.into(),
        ..Doc::default()
    };
    refused(
        &write(&d, "sparse.glb", &sparse.glb()),
        &[
            "meshes[0].primitives[0].attributes.POSITION (accessors[0].sparse.values)",
            "out of range",
        ],
    );

    let dangling = Doc {
        nodes: r#"{"name": "Tri", "mesh": 4}"#.into(),
        ..Doc::default()
    };
    refused(
        &write(&d, "index.gltf", dangling.json(false).as_bytes()),
        &["nodes[0].mesh"],
    );

    let rough = Doc {
        mesh_extra: r#", "material": 0"#.into(),
        extra: r#", "materials": [{"pbrMetallicRoughness": {"roughnessFactor": 1.5}}]"#.into(),
        ..Doc::default()
    };
    refused(
        &write(&d, "rough.gltf", rough.json(false).as_bytes()),
        &[
            "materials[0].pbrMetallicRoughness.roughnessFactor",
            "[0, 1]",
        ],
    );

    let cycle = Doc {
        nodes: r#"{"name": "A", "children": [1]}, {"name": "B", "children": [0], "mesh": 0}"#
            .into(),
        ..Doc::default()
    };
    refused(
        &write(&d, "cycle.gltf", cycle.json(false).as_bytes()),
        &["nodes["],
    );

    refused(
        &write(&d, "json.gltf", b"{\"asset\": "),
        &["not valid glTF JSON"],
    );

    // Inside a scene file: the scene's file, line and key, then the glTF's
    // element.
    let scene = util::write_file(
        &d,
        "scene.toml",
        "[[shapes]]\ntype = \"gltf\"\nfile = \"indices.glb\"\n",
    );
    refused(
        &scene,
        &[
            "scene.toml:3:1: key 'shapes[0].file'",
            "indices.glb",
            "meshes[0].primitives[0].indices",
        ],
    );
}

#[test]
fn optional_extensions_and_missing_mtl_are_warnings() {
    let d = util::temp_dir("import-warn");
    let optional = Doc {
        extra: r#", "extensionsUsed": ["EXT_fancy_thing"]"#.into(),
        ..Doc::default()
    };
    let p = write(&d, "optional.gltf", optional.json(false).as_bytes());
    let r = util::bin().arg("check").arg(&p).output().unwrap();
    let err = util::stderr(&r);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains("extensionsUsed[0]") && err.contains("EXT_fancy_thing"),
        "{err}"
    );

    let obj = util::write_file(
        &d,
        "m.obj",
        "mtllib absent.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    );
    let r = util::bin().arg("check").arg(&obj).output().unwrap();
    let err = util::stderr(&r);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains("absent.mtl") && err.contains("default material"),
        "{err}"
    );

    util::write_file(&d, "t.mtl", "newmtl red\nKd 1 0 0\nmap_Kd missing.png\n");
    let obj = util::write_file(
        &d,
        "t.obj",
        "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl red\nf 1/1 2/2 3/3\n",
    );
    let r = util::bin().arg("check").arg(&obj).output().unwrap();
    let err = util::stderr(&r);
    assert!(r.status.success(), "{err}");
    assert!(
        err.contains("missing.png") && err.contains("map_Kd"),
        "{err}"
    );
}

#[test]
fn node_transforms_combine_parent_times_child() {
    // Parent: translate (0, 0, -3). Child: rotate 90° about +z. The
    // triangle (0,0,0), (1,0,0), (0,1,0) rotates to (0,0), (0,1), (-1,0)
    // and then moves to z = -3; a mirroring scale reverses the winding.
    let q = std::f32::consts::FRAC_1_SQRT_2;
    let doc = Doc {
        nodes: format!(
            r#"{{"name": "P", "translation": [0, 0, -3], "children": [1]}},
               {{"name": "C", "mesh": 0, "rotation": [0, 0, {q}, {q}]}},
               {{"name": "M", "mesh": 0, "scale": [-1, 1, 1], "translation": [5, 0, 0]}}"#
        ),
        scene_nodes: "[0, 2]".into(),
        ..Doc::default()
    };
    let d = util::temp_dir("import-hier");
    let p = write(&d, "h.gltf", doc.json(false).as_bytes());
    let m = dofray::import::load(&p).unwrap();
    assert_eq!(m.parts.len(), 2);
    let c = &m.parts[0];
    assert_eq!(c.name.as_deref(), Some("C"));
    let want = [[0.0, 0.0, -3.0], [0.0, 1.0, -3.0], [-1.0, 0.0, -3.0]];
    for (v, w) in c.mesh.positions.iter().zip(want) {
        assert!(
            (*v - glam::Vec3::from_array(w)).length() < 1e-6,
            "{v} {w:?}"
        );
    }
    let mir = &m.parts[1];
    assert_eq!(mir.mesh.positions[1], glam::Vec3::new(4.0, 0.0, 0.0));
    // (0,0,0) (1,0,0) (0,1,0) faced +z; mirrored in x, the stored
    // triangle is re-wound so that its normal is still +z.
    let [a, b, cc] = mir.mesh.indices[0].map(|i| mir.mesh.positions[i as usize]);
    assert!(
        (b - a).cross(cc - a).z > 0.0,
        "mirrored winding kept the front"
    );

    // The same through the scene: a [[shapes]] transform on top, checked
    // by `dofray info`'s depth range of the part (camera at z = 5 looking
    // down −z: depth = 5 − z; the triangle at z = -3 + (-2)).
    let scene = util::write_file(
        &d,
        "s.toml",
        "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[camera.lens]\naperture_radius = 0.01\n[[shapes]]\ntype = \"gltf\"\nfile = \"h.gltf\"\ntranslate = [0, 0, -2]\n[[lights]]\ntype = \"environment\"\n",
    );
    let r = util::run(&["info", scene.to_str().unwrap()]);
    let out = util::stdout(&r);
    assert!(r.status.success(), "{}", util::stderr(&r));
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("C "))
        .unwrap();
    assert!(line.contains("depth 10.0000 .. 10.0000"), "{line}");
}

/// A glTF file with a camera node `Cam` under a translated parent.
fn camera_doc() -> Doc {
    Doc {
        nodes: r#"{"name": "Tri", "mesh": 0, "translation": [-0.5, -0.5, 0]},
                  {"name": "Rig", "translation": [0, 0.25, 3], "children": [2]},
                  {"name": "Cam", "camera": 0, "translation": [0.1, 0, 1]}"#
            .into(),
        scene_nodes: "[0, 1]".into(),
        extra: r#", "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.5, "znear": 0.1}}]"#
            .into(),
        ..Doc::default()
    }
}

#[test]
fn a_gltf_camera_renders_like_the_same_camera_in_toml() {
    let d = util::temp_dir("import-cam");
    write(&d, "cam.glb", &camera_doc().glb());
    let rest = "[camera.lens]\nf_number = 4\nfocus_distance = 4\n[[shapes]]\ntype = \"gltf\"\nfile = \"cam.glb\"\n[[lights]]\ntype = \"environment\"\n";
    let film = "[film]\nwidth = 48\nheight = 32\n[render]\nspp = 4\n";
    let a = util::write_file(
        &d,
        "a.toml",
        &format!("{film}[camera]\nfrom_gltf = \"Cam\"\n{rest}"),
    );
    // The camera at Rig + Cam = (0.1, 0.25, 4), looking down −z, yfov
    // 0.7 rad.
    let fov = 0.7f32.to_degrees() as f64;
    let b = util::write_file(
        &d,
        "b.toml",
        &format!(
            "{film}[camera]\nposition = [0.1, 0.25, 4]\nlook_at = [0.1, 0.25, 3]\nup = [0, 1, 0]\nfov = {fov:?}\n{rest}"
        ),
    );
    let mut images = Vec::new();
    for (s, out) in [(&a, "a.png"), (&b, "b.png")] {
        let o = d.join(out);
        let r = util::bin()
            .args(["render", s.to_str().unwrap(), "-o", o.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", util::stderr(&r));
        images.push(std::fs::read(&o).unwrap());
    }
    assert!(
        images[0] == images[1],
        "from_gltf and the TOML camera differ"
    );
    // Not trivially equal: another glTF camera position gives another image.
    let c = util::write_file(
        &d,
        "c.toml",
        &std::fs::read_to_string(&b)
            .unwrap()
            .replace("position = [0.1, 0.25, 4]", "position = [0.2, 0.25, 4]"),
    );
    let o = d.join("c.png");
    let r = util::bin()
        .args(["render", c.to_str().unwrap(), "-o", o.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success());
    assert!(std::fs::read(&o).unwrap() != images[0]);

    // A wrong name lists the cameras; a file key beside from_gltf is refused.
    let bad = util::write_file(
        &d,
        "bad.toml",
        &format!("[camera]\nfrom_gltf = \"Camm\"\n{rest}"),
    );
    let r = util::run(&["check", bad.to_str().unwrap()]);
    let err = util::stderr(&r);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        err.contains("camera.from_gltf") && err.contains("did you mean 'Cam'"),
        "{err}"
    );
    let both = util::write_file(
        &d,
        "both.toml",
        &format!("[camera]\nfrom_gltf = \"Cam\"\nfov = 30\n{rest}"),
    );
    let r = util::run(&["check", both.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("cannot be combined with from_gltf"));
}

/// Reads a little-endian `PF` PFM: (width, height, rows top first).
fn read_pfm(p: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    let b = std::fs::read(p).unwrap();
    let mut lines = 0;
    let mut at = 0;
    while lines < 3 {
        if b[at] == b'\n' {
            lines += 1;
        }
        at += 1;
    }
    let head = String::from_utf8_lossy(&b[..at]).to_string();
    let mut it = head.split_whitespace().skip(1);
    let w: usize = it.next().unwrap().parse().unwrap();
    let h: usize = it.next().unwrap().parse().unwrap();
    let px: Vec<f32> = b[at..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let mut rows = Vec::new();
    for y in (0..h).rev() {
        for x in 0..w {
            let i = 3 * (y * w + x);
            rows.push([px[i], px[i + 1], px[i + 2]]);
        }
    }
    (w, h, rows)
}

#[test]
fn a_point_light_of_i_candela_gives_the_analytic_radiance() {
    // KHR_lights_punctual point light, I = 683·π cd, 2 m above a diffuse
    // plane of albedo 0.5: I/683 = π W/sr, E = π/4 W/m² straight below,
    // L = albedo·E/π = 0.125 W·m⁻²·sr⁻¹. Direct light only (max_depth 2,
    // the light is a delta: no Monte Carlo noise), seen through a narrow
    // pinhole looking straight down at that point: the centre pixels'
    // cos θ / r² is within 1e-5 of the axis value.
    let i_cd = 683.0 * std::f32::consts::PI;
    let doc = Doc {
        // The file's triangle is put far out of view and out of the way.
        nodes: r#"{"name": "Lamp", "translation": [0, 2, 0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
                  {"name": "Tri", "mesh": 0, "translation": [50, 0, 50]}"#
            .into(),
        scene_nodes: "[0, 1]".into(),
        extra: format!(
            r#", "extensionsUsed": ["KHR_lights_punctual"], "extensions": {{"KHR_lights_punctual": {{"lights": [{{"type": "point", "color": [1, 1, 1], "intensity": {i_cd}}}]}}}}"#
        ),
        ..Doc::default()
    };
    let d = util::temp_dir("import-light");
    write(&d, "lamp.gltf", doc.json(false).as_bytes());
    let scene = util::write_file(
        &d,
        "s.toml",
        "[film]\nwidth = 8\nheight = 8\n[render]\nspp = 4\nmax_depth = 2\n\
         [camera]\nposition = [0, 1, 0]\nlook_at = [0, 0, 0]\nup = [0, 0, -1]\nfov = 0.5\n\
         [materials.white]\ntype = \"diffuse\"\nalbedo = 0.5\n\
         [[shapes]]\ntype = \"quad\"\ncorner = [-5, 0, 5]\nedge_u = [10, 0, 0]\nedge_v = [0, 0, -10]\nmaterial = \"white\"\n\
         [[shapes]]\ntype = \"gltf\"\nfile = \"lamp.gltf\"\n",
    );
    let out = d.join("s.pfm");
    let r = util::bin()
        .args([
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", util::stderr(&r));
    let (w, h, px) = read_pfm(&out);
    let mut mean = 0.0f64;
    for y in 3..5 {
        for x in 3..5 {
            mean += px[y * w + x][1] as f64 / 4.0;
        }
    }
    assert_eq!((w, h), (8, 8));
    let expected = 0.125;
    assert!(
        (mean - expected).abs() < 1e-4 * expected + 1e-6,
        "centre radiance {mean}, analytic {expected}"
    );
}

#[test]
fn obj_faces_get_their_usemtl_materials() {
    // Two unit quads side by side in z = 0: the left one `usemtl red`, the
    // right one `usemtl blue`; a pinhole camera on +z sees red on the left
    // half and blue on the right.
    let d = util::temp_dir("import-obj");
    util::write_file(
        &d,
        "two.mtl",
        "newmtl red\nKd 0.8 0.05 0.05\n\nnewmtl blue\nKd 0.05 0.05 0.8\n",
    );
    util::write_file(
        &d,
        "two.obj",
        "mtllib two.mtl\nv -1 -0.5 0\nv 0 -0.5 0\nv 0 0.5 0\nv -1 0.5 0\nv 1 -0.5 0\nv 1 0.5 0\n\
         usemtl blue\nf 2 5 6\nf 2 6 3\nusemtl red\nf 1 2 3\nf 1 3 4\n",
    );
    let scene = util::write_file(
        &d,
        "s.toml",
        "[film]\nwidth = 20\nheight = 10\n[render]\nspp = 16\n\
         [camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 20\n\
         [[shapes]]\ntype = \"mesh\"\nfile = \"two.obj\"\n[[lights]]\ntype = \"environment\"\n",
    );
    let out = d.join("s.pfm");
    let r = util::bin()
        .args([
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", util::stderr(&r));
    let (w, _, px) = read_pfm(&out);
    let left = px[5 * w + 6];
    let right = px[5 * w + 13];
    assert!(left[0] > 3.0 * left[2], "left is red: {left:?}");
    assert!(right[2] > 3.0 * right[0], "right is blue: {right:?}");
    // `dofray info` names the parts after their materials.
    let r = util::run(&["info", scene.to_str().unwrap(), "--aperture-radius", "0.01"]);
    let o = util::stdout(&r);
    assert!(o.contains("red") && o.contains("blue"), "{o}");
}

#[test]
fn a_glb_renders_directly_with_focus_on_a_node() {
    let d = util::temp_dir("import-direct");
    let p = write(&d, "cam.glb", &camera_doc().glb());
    let out = d.join("cam.png");
    let r = util::bin()
        .arg("render")
        .arg(&p)
        .args([
            "--spp",
            "2",
            "--width",
            "30",
            "--f-number",
            "2",
            "--focus-on",
            "Tri",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = util::stderr(&r);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("no lights in the file"), "{err}");
    let png = std::fs::read(&out).unwrap();
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    // The glTF camera's aspect ratio 1.5 gives the film's shape.
    assert_eq!((w, h), (30, 20));
    let r = util::bin()
        .arg("render")
        .arg(&p)
        .args(["--spp", "1", "--focus-on", "Nothing", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("no shape is named 'Nothing'"));
}

#[test]
fn a_spot_light_keeps_its_cone_and_axis() {
    // A spot at (0, 3, 0) rotated −90° about x: its −z axis points down.
    let q = std::f32::consts::FRAC_1_SQRT_2;
    let doc = Doc {
        nodes: format!(
            r#"{{"name": "Spot", "translation": [0, 3, 0], "rotation": [{}, 0, 0, {q}], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}},
               {{"name": "Tri", "mesh": 0}}"#,
            -q
        ),
        scene_nodes: "[0, 1]".into(),
        extra: r#", "extensionsUsed": ["KHR_lights_punctual"], "extensions": {"KHR_lights_punctual": {"lights": [{"type": "spot", "intensity": 683, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}]}}"#
            .into(),
        ..Doc::default()
    };
    let d = util::temp_dir("import-spot");
    let p = write(&d, "spot.gltf", doc.json(false).as_bytes());
    let l = dofray::scene::build::load_scene_or_asset(&p, &Default::default()).unwrap();
    let spot = l
        .scene
        .lights
        .iter()
        .find_map(|l| match l {
            dofray::shading::light::Light::Spot(s) => Some(*s),
            _ => None,
        })
        .expect("a spot light");
    assert!(
        (spot.axis - glam::Vec3::NEG_Y).length() < 1e-6,
        "{}",
        spot.axis
    );
    assert!((spot.position - glam::Vec3::new(0.0, 3.0, 0.0)).length() < 1e-6);
    assert!(
        (spot.intensity - glam::Vec3::ONE).length() < 1e-6,
        "683 cd = 1 W/sr"
    );
    assert!((spot.cos_inner - 0.2f32.cos()).abs() < 1e-7);
    assert!((spot.cos_outer - 0.5f32.cos()).abs() < 1e-7);
}

/// `dofray ARGS`: its exit code and standard error (no panic).
fn run_code(args: &[&std::ffi::OsStr]) -> (Option<i32>, String) {
    let r = util::bin().args(args).output().unwrap();
    let err = util::stderr(&r);
    assert!(!err.contains("panicked"), "{err}");
    (r.status.code(), err)
}

/// Renders `file` small to `out`: the exit code and standard error.
fn render_small(file: &Path, out: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let mut args: Vec<&std::ffi::OsStr> = vec!["render".as_ref(), file.as_os_str()];
    for a in ["--width", "24", "--height", "16", "--spp", "2"]
        .iter()
        .chain(extra)
    {
        args.push(a.as_ref());
    }
    args.extend(["-o".as_ref(), out.as_os_str()]);
    run_code(&args)
}

/// A triangle whose material `Wood` has the base colour factor
/// (0.2, 0.4, 0.6) and, with `texture`, a base-colour texture `gone.png`
/// that does not exist.
fn wood(texture: bool) -> Doc {
    let tex = if texture {
        r#", "baseColorTexture": {"index": 0}"#
    } else {
        ""
    };
    Doc {
        mesh_extra: r#", "material": 0"#.into(),
        extra: format!(
            r#", "materials": [{{"name": "Wood", "pbrMetallicRoughness": {{"baseColorFactor": [0.2, 0.4, 0.6, 1]{tex}}}}}],
            "textures": [{{"source": 0}}], "images": [{{"uri": "gone.png"}}]"#
        ),
        ..Doc::default()
    }
}

#[test]
fn missing_textures_are_warnings_in_every_importer_and_errors_with_strict() {
    let d = util::temp_dir("import-missing-texture");
    let gltf = write(&d, "wood.gltf", wood(true).json(false).as_bytes());
    let plain = write(&d, "plain.gltf", wood(false).json(false).as_bytes());
    util::write_file(&d, "t.mtl", "newmtl red\nKd 1 0 0\nmap_Kd missing.png\n");
    util::write_file(&d, "plain.mtl", "newmtl red\nKd 1 0 0\n");
    let faces = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl red\nf 1/1 2/2 3/3\n";
    let obj = util::write_file(&d, "t.obj", &format!("mtllib t.mtl\n{faces}"));
    let plain_obj = util::write_file(&d, "plain.obj", &format!("mtllib plain.mtl\n{faces}"));
    // A scene with a camera and a light around the asset: its only
    // warning is the texture's.
    let scene = |asset: &Path| {
        let ty = if asset.extension().unwrap() == "obj" {
            "mesh"
        } else {
            "gltf"
        };
        let name = format!("{}.toml", asset.file_stem().unwrap().to_string_lossy());
        util::write_file(
            &d,
            &name,
            &format!(
                "[camera]\nposition = [0.3, 0.3, 3]\nlook_at = [0.3, 0.3, 0]\nfov = 30\n\
                 [[lights]]\ntype = \"environment\"\n\
                 [[shapes]]\ntype = \"{ty}\"\nfile = \"{}\"\n",
                asset.file_name().unwrap().to_string_lossy()
            ),
        )
    };
    for (asset, plain, texture, material, slot) in [
        (&gltf, &plain, "gone.png", "Wood", "baseColorTexture"),
        (&obj, &plain_obj, "missing.png", "red", "map_Kd"),
    ] {
        // One warning, naming the texture, the material and the slot; the
        // image is that of the material without the texture.
        let out = d.join("with.png");
        let (code, err) = render_small(&scene(asset), &out, &[]);
        assert_eq!(code, Some(0), "{err}");
        let warnings: Vec<&str> = err.lines().filter(|l| l.starts_with("warning:")).collect();
        assert_eq!(warnings.len(), 1, "{err}");
        for needle in [texture, material, slot, "factor alone"] {
            assert!(warnings[0].contains(needle), "'{needle}' not in: {err}");
        }
        let without = d.join("without.png");
        let (code, err) = render_small(&scene(plain), &without, &[]);
        assert_eq!(code, Some(0), "{err}");
        assert!(!err.contains("warning"), "{err}");
        assert_eq!(
            std::fs::read(&out).unwrap(),
            std::fs::read(&without).unwrap(),
            "{}: rendered with the factor alone",
            asset.display()
        );
        // --strict: that warning is an error, exit code 2, nothing written;
        // for check too, and for the asset rendered on its own.
        let strict = d.join("strict.png");
        let (code, err) = render_small(&scene(asset), &strict, &["--strict"]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("--strict") && err.contains(texture), "{err}");
        assert!(!strict.exists());
        let check = |extra: &[&str], file: &Path| {
            let mut args: Vec<&std::ffi::OsStr> = vec!["check".as_ref()];
            args.extend(extra.iter().map(std::ffi::OsStr::new));
            args.push(file.as_os_str());
            run_code(&args)
        };
        let (code, err) = check(&["--strict"], &scene(asset));
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(texture), "{err}");
        let (code, err) = check(&[], asset);
        assert_eq!(code, Some(0), "{err}");
        assert!(
            err.contains(texture) && err.contains("factor alone"),
            "{err}"
        );
    }
}

#[test]
fn thin_walled_glass_and_a_file_without_lights_say_what_blender_dropped() {
    let d = util::temp_dir("import-blender-warnings");
    let glass = |volume: &str| Doc {
        mesh_extra: r#", "material": 0"#.into(),
        extra: format!(
            r#", "extensionsUsed": ["KHR_materials_transmission", "KHR_materials_volume"],
            "materials": [{{"name": "Glass", "extensions": {{"KHR_materials_transmission": {{"transmissionFactor": 1}}{volume}}}}}]"#
        ),
        ..Doc::default()
    };
    let thin = write(&d, "thin.gltf", glass("").json(false).as_bytes());
    let (code, err) = run_code(&["check".as_ref(), thin.as_os_str()]);
    assert_eq!(code, Some(0), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains("thin-walled"))
        .unwrap_or_else(|| panic!("no thin-walled warning: {err}"));
    for needle in ["'Glass'", "KHR_materials_volume", "thickness", "Blender"] {
        assert!(line.contains(needle), "'{needle}' not in: {line}");
    }
    // The file has no lights: the note says what Blender's exporter drops.
    let note = err
        .lines()
        .find(|l| l.contains("white environment"))
        .unwrap_or_else(|| panic!("no environment note: {err}"));
    assert!(
        note.contains("drops area lights and the world") && note.contains("Punctual"),
        "{note}"
    );
    // A thickness (KHR_materials_volume) refracts: no warning.
    let solid = glass(r#", "KHR_materials_volume": {"thicknessFactor": 0.1}"#);
    let solid = write(&d, "solid.gltf", solid.json(false).as_bytes());
    let (code, err) = run_code(&["check".as_ref(), solid.as_os_str()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("thin-walled"), "{err}");
}

#[test]
fn a_blend_file_is_refused_with_how_to_export_gltf() {
    let d = util::temp_dir("import-blend");
    let blend = write(
        &d,
        "still_life.blend",
        b"BLENDER-v404RENDH\x00\x01\xff\xfe\x80",
    );
    // Blender's magic bytes under another name, and an FBX as a mesh.
    let renamed = write(&d, "scene.toml", b"BLENDER-v404RENDH\x00\x01\xff\xfe\x80");
    write(&d, "chair.fbx", b"Kaydara FBX Binary  \x00");
    let uses_fbx = util::write_file(
        &d,
        "room.toml",
        "[[shapes]]\ntype = \"mesh\"\nfile = \"chair.fbx\"\nmaterial = \"m\"\n[materials.m]\ntype = \"diffuse\"\n",
    );
    let out = d.join("out.png");
    for cmd in ["render", "check", "info"] {
        for file in [&blend, &renamed] {
            let mut args = vec![cmd.as_ref(), file.as_os_str()];
            if cmd == "render" {
                args.extend(["-o".as_ref(), out.as_os_str()]);
            }
            let (code, err) = run_code(&args);
            assert_eq!(code, Some(2), "{cmd}: {err}");
            for needle in [
                "Blender file",
                "File > Export > glTF 2.0",
                "Cameras and Punctual Lights",
                "KHR_materials_volume",
            ] {
                assert!(err.contains(needle), "{cmd}: '{needle}' not in: {err}");
            }
            assert!(!err.contains("UTF-8"), "{err}");
        }
    }
    let (code, err) = run_code(&["check".as_ref(), uses_fbx.as_os_str()]);
    assert_eq!(code, Some(2), "{err}");
    for needle in ["shapes[0].file", "chair.fbx", "FBX file", "File > Import"] {
        assert!(err.contains(needle), "'{needle}' not in: {err}");
    }
    assert!(!out.exists());
}

#[test]
fn files_against_the_gltf_rules_are_refused_naming_the_element() {
    let d = util::temp_dir("import-rules");
    let good = Doc::default().json(false);
    // glTF 1.0, and a bufferView past its buffer's byteLength (the data
    // URI holds 44 bytes, the buffer declares 40).
    let v1 = good.replacen(r#""version": "2.0""#, r#""version": "1.0""#, 1);
    refused(
        &write(&d, "v1.gltf", v1.as_bytes()),
        &["v1.gltf: asset.version: is '1.0'", "glTF 2.x only"],
    );
    let short = good.replacen(r#""byteLength": 44"#, r#""byteLength": 40"#, 1);
    assert_ne!(short, good);
    refused(
        &write(&d, "short.gltf", short.as_bytes()),
        &["bufferViews[1]: byteOffset 36 + byteLength 6 reaches past buffers[0]'s byteLength 40"],
    );
    // Through a scene file too: the scene's key, then the element.
    let scene = util::write_file(
        &d,
        "scene.toml",
        "[[shapes]]\ntype = \"gltf\"\nfile = \"short.gltf\"\n",
    );
    refused(&scene, &["shapes[0].file", "short.gltf", "bufferViews[1]"]);
}

#[test]
fn compressed_blend_files_and_gltf_under_other_names_say_what_they_are() {
    let d = util::temp_dir("import-foreign");
    // Blender 3+ saves zstd-compressed .blend files; under a .toml name
    // the magic says compressed, under .blend the extension says Blender.
    let zstd = b"\x28\xb5\x2f\xfd\x04\x58\x11\x00";
    let blend = write(&d, "still_life.blend", zstd);
    let toml = write(&d, "compressed.toml", zstd);
    let glb = write(&d, "model.toml", &Doc::default().glb());
    let fake_glb = write(&d, "fake.glb", b"BLENDER-v404RENDH\x00\x01");
    write(&d, "rig.ma", b"//Maya ASCII 2024 scene\n");
    let uses_maya = util::write_file(
        &d,
        "rig.toml",
        "[[shapes]]\ntype = \"gltf\"\nfile = \"rig.ma\"\n",
    );
    let out = d.join("out.png");
    for (file, needles) in [
        (&blend, &["Blender file", "File > Export > glTF 2.0"][..]),
        (
            &toml,
            &["gzip- or zstd-compressed", "File > Export > glTF 2.0"],
        ),
        (&glb, &["binary glTF (GLB) file", "rename it to .glb"]),
        (&fake_glb, &["Blender file", "File > Export > glTF 2.0"]),
        (
            &uses_maya,
            &["shapes[0].file", "rig.ma", "Maya file", "File > Import"],
        ),
    ] {
        for cmd in ["render", "check", "info"] {
            let mut args = vec![cmd.as_ref(), file.as_os_str()];
            if cmd == "render" {
                args.extend(["-o".as_ref(), out.as_os_str()]);
            }
            let (code, err) = run_code(&args);
            assert_eq!(code, Some(2), "{cmd} {}: {err}", file.display());
            for n in needles {
                assert!(err.contains(n), "{cmd}: '{n}' not in: {err}");
            }
            assert!(!err.contains("UTF-8") && !err.contains("TOML"), "{err}");
        }
    }
    assert!(!out.exists());
}
