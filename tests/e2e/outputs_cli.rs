//! End-to-end tests of the outputs for defocus studies: AOV layers in EXR
//! (and the sidecar EXR of a PNG), lens metadata, adaptive sampling, and
//! the errors of their scene keys and flags.

use crate::util;

use dofray::io::image::{self as image_io, Layer, OutputImage};
use std::path::Path;
use std::process::Output;

/// Camera on the +z axis looking at the origin, a wall at z = 0 (depth 6)
/// and a sphere in front of it; thin lens focused at 4.
const SCENE: &str = r#"
[film]
width = 64
height = 48
[render]
spp = 4
max_depth = 2
[camera]
position = [0, 0, 6]
look_at = [0, 0, 0]
fov = 40
[camera.lens]
aperture_radius = 0.1
focus_distance = 4
aperture = { blades = 6, rotation_deg = 10 }
[materials.m]
type = "diffuse"
albedo = [0.7, 0.5, 0.3]
[[shapes]]
type = "quad"
corner = [-10, -10, 0]
edge_u = [20, 0, 0]
edge_v = [0, 20, 0]
material = "m"
[[shapes]]
type = "sphere"
center = [1, 0.5, 2]
radius = 0.5
material = "m"
[[lights]]
type = "directional"
direction = [0, -0.5, -1]
irradiance = 2
"#;

fn run(args: &[&str], scene: &Path, out: &Path) -> Output {
    let r = util::bin()
        .arg("render")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .args(args)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(r.status.success(), "dofray failed: {}", util::stderr(&r));
    r
}

fn layer<'a>(img: &'a OutputImage, name: &str) -> &'a Layer {
    img.layers
        .iter()
        .find(|l| l.name == name)
        .unwrap_or_else(|| panic!("no layer '{name}'"))
}

fn meta<'a>(img: &'a OutputImage, key: &str) -> &'a str {
    img.metadata
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.as_str())
        .unwrap_or_else(|| panic!("no metadata '{key}' in {:?}", img.metadata))
}

#[test]
fn exr_with_every_aov_and_lens_metadata() {
    let d = util::temp_dir("outputs-exr");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out = d.join("s.exr");
    run(
        &["--aov", "depth,distance,coc,focus,normal,albedo,spp"],
        &scene,
        &out,
    );
    let img = image_io::read_exr_layers(&out).unwrap();
    let names: Vec<&str> = img.layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "depth", "distance", "coc", "focus", "normal", "albedo", "spp"
        ]
    );
    let n = 64 * 48;
    for (name, ch) in [
        ("depth", 1),
        ("distance", 1),
        ("coc", 1),
        ("focus", 3),
        ("normal", 3),
        ("albedo", 3),
        ("spp", 1),
    ] {
        assert_eq!(layer(&img, name).data.len(), n * ch, "{name}");
    }
    assert_eq!(layer(&img, "normal").channels, ["X", "Y", "Z"]);
    // Top-left corner pixel sees the wall at planar depth 6 (exactly: the
    // wall is perpendicular to the view axis), behind the focus plane.
    let depth = layer(&img, "depth").data[0];
    assert!((depth - 6.0).abs() < 1e-4, "{depth}");
    let dist = layer(&img, "distance").data[0];
    assert!(dist > depth);
    // CoC: A·(z − f)·H / (z·f·tan(fov/2)).
    let coc = layer(&img, "coc").data[0];
    let want = 0.1 * (6.0 - 4.0) * 48.0 / (6.0 * 4.0 * 20f32.to_radians().tan());
    assert!((coc - want).abs() < 1e-3 * want, "{coc} vs {want}");
    assert!(layer(&img, "spp").data.iter().all(|&s| s == 4.0));
    assert_eq!(meta(&img, "dofray:lens_model"), "thin");
    assert_eq!(meta(&img, "dofray:aperture_radius"), "0.1");
    assert_eq!(meta(&img, "dofray:focus_distance"), "4");
    assert!(meta(&img, "dofray:aperture_shape").contains('6'));
    // Photographic parameters: focal length, f-number, sensor.
    for key in [
        "dofray:focal_length_mm",
        "dofray:f_number",
        "dofray:sensor_mm",
    ] {
        assert!(!meta(&img, key).is_empty(), "{key}");
    }
    assert_eq!(
        meta(&img, "dofray:aovs"),
        "depth,distance,coc,focus,normal,albedo,spp"
    );
    assert_eq!(meta(&img, "dofray:spp"), "4");
}

#[test]
fn scene_aovs_and_png_sidecar() {
    let d = util::temp_dir("outputs-png");
    let scene = d.join("s.toml");
    std::fs::write(
        &scene,
        SCENE.replace(
            "height = 48\n",
            "height = 48\naovs = [\"coc\", \"depth\"]\n",
        ),
    )
    .unwrap();
    let out = d.join("shot.png");
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", util::stderr(&r));
    assert!(util::stdout(&r).contains("shot.aovs.exr"));
    // The PNG carries the lens parameters as tEXt chunks.
    let png = std::fs::read(&out).unwrap();
    let has = |s: &str| png.windows(s.len()).any(|w| w == s.as_bytes());
    assert!(has("dofray:aperture_radius\0"));
    assert!(has("dofray:focus_distance\0"));
    assert!(has("dofray:lens_model\0thin"));
    assert!(has("dofray:f_number\0"));
    assert!(has("dofray:focal_length_mm\0"));
    let side = image_io::read_exr_layers(&d.join("shot.aovs.exr")).unwrap();
    let names: Vec<&str> = side.layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["coc", "depth"]);
    assert_eq!(meta(&side, "dofray:lens_model"), "thin");
    // --aov "" turns the scene's AOVs off: no sidecar.
    let out2 = d.join("plain.png");
    run(&["--aov", ""], &scene, &out2);
    assert!(out2.exists());
    assert!(!d.join("plain.aovs.exr").exists());
}

#[test]
fn adaptive_render_writes_its_spp_layer_and_metadata() {
    let d = util::temp_dir("outputs-adaptive");
    let scene = d.join("s.toml");
    let text = SCENE.replace(
        "spp = 4\n",
        "adaptive = { min_spp = 4, max_spp = 16, threshold = 0.05, confidence = 0.9 }\n",
    );
    std::fs::write(&scene, text).unwrap();
    let out = d.join("a.exr");
    run(&["--aov", "spp"], &scene, &out);
    let img = image_io::read_exr_layers(&out).unwrap();
    let spp = &layer(&img, "spp").data;
    assert!(spp.iter().all(|&s| [4.0, 8.0, 12.0, 16.0].contains(&s)));
    assert!(
        spp.contains(&4.0) && spp.contains(&16.0),
        "counts vary across the frame"
    );
    assert_eq!(meta(&img, "dofray:adaptive_min_spp"), "4");
    assert_eq!(meta(&img, "dofray:adaptive_max_spp"), "16");
    assert_eq!(meta(&img, "dofray:adaptive_confidence"), "0.9");
    let mean: f32 = spp.iter().sum::<f32>() / spp.len() as f32;
    let m: f32 = meta(&img, "dofray:mean_spp").parse().unwrap();
    assert!((m - mean).abs() < 1e-2);
}

/// Bad AOV and adaptive settings: exit code 2, message with file:line:col
/// (or the flag) and the key.
#[test]
fn bad_aov_and_adaptive_settings() {
    let d = util::temp_dir("outputs-bad");
    let cases: &[(&str, &str, &[&str], &[&str])] = &[
        (
            "unknown aov",
            "[film]\naovs = [\"depth\", \"dept\"]\n",
            &[],
            &["bad.toml:2:", "film.aovs[1]", "dept", "expected one of"],
        ),
        (
            "twice",
            "[film]\naovs = [\"coc\", \"coc\"]\n",
            &[],
            &["bad.toml:2:", "film.aovs[1]", "twice"],
        ),
        (
            "bad flag",
            "",
            &["--aov", "depth,zzz"],
            &["film.aovs", "zzz", "--aov"],
        ),
        (
            "spp and adaptive",
            "[render]\nspp = 4\nadaptive = { max_spp = 64 }\n",
            &[],
            &["bad.toml:2:", "render.spp", "adaptive"],
        ),
        (
            "--spp and adaptive",
            "[render]\nadaptive = { max_spp = 64 }\n",
            &["--spp", "8", "--adaptive", "2,64,0.1"],
            &["render.spp", "--spp"],
        ),
        (
            "min_spp 1",
            "[render]\nadaptive = { min_spp = 1 }\n",
            &[],
            &["bad.toml:2:", "render.adaptive.min_spp"],
        ),
        (
            "max < min",
            "[render]\nadaptive = { min_spp = 32, max_spp = 16 }\n",
            &[],
            &["bad.toml:2:", "render.adaptive.max_spp"],
        ),
        (
            "confidence",
            "[render]\nadaptive = { confidence = 1.5 }\n",
            &[],
            &["bad.toml:2:", "render.adaptive.confidence"],
        ),
        (
            "threshold",
            "[render]\nadaptive = { threshold = 0 }\n",
            &[],
            &["bad.toml:2:", "render.adaptive.threshold"],
        ),
        (
            "unknown key",
            "[render]\nadaptive = { thresh = 0.1 }\n",
            &[],
            &["bad.toml:2:", "thresh"],
        ),
    ];
    for (name, text, flags, fragments) in cases {
        let scene = d.join("bad.toml");
        std::fs::write(&scene, text).unwrap();
        let r = util::bin()
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(d.join("x.exr"))
            .args(*flags)
            .output()
            .unwrap();
        let err = util::stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{name}: exit code; stderr: {err}");
        for f in *fragments {
            assert!(err.contains(f), "{name}: message lacks '{f}':\n{err}");
        }
        assert!(!d.join("x.exr").exists());
    }
}

/// `[render] lens_light_sampling` and `--lens-light-sampling`: both reach
/// the render (an emissive sphere's bokeh differs between on and off, the
/// flag overrides the file) and the EXR header records the setting; a
/// value of the wrong type is an error naming the key and its line.
#[test]
fn lens_light_sampling_from_file_and_flag() {
    let d = util::temp_dir("outputs-lls");
    let text = SCENE.replace(
        "[[lights]]",
        "[materials.bulb]\ntype = \"emissive\"\nradiance = 20\n[[shapes]]\ntype = \"sphere\"\ncenter = [-1.5, 1, 1]\nradius = 0.03\nmaterial = \"bulb\"\n[[lights]]",
    );
    let off_text = text.replace(
        "max_depth = 2",
        "max_depth = 2\nlens_light_sampling = false",
    );
    let (on_scene, off_scene) = (d.join("on.toml"), d.join("off.toml"));
    std::fs::write(&on_scene, &text).unwrap();
    std::fs::write(&off_scene, &off_text).unwrap();
    let render = |scene: &Path, args: &[&str], name: &str| {
        let out = d.join(name);
        run(args, scene, &out);
        image_io::read_exr_layers(&out).unwrap()
    };
    let on = render(&on_scene, &[], "on.exr");
    let off = render(&off_scene, &[], "off.exr");
    let flag_off = render(
        &on_scene,
        &["--lens-light-sampling", "false"],
        "flag_off.exr",
    );
    let flag_on = render(
        &off_scene,
        &["--lens-light-sampling", "true"],
        "flag_on.exr",
    );
    let file_on = render(&on_scene, &["--lens-light-sampling", "true"], "file_on.exr");
    assert_eq!(meta(&on, "dofray:lens_light_sampling"), "auto");
    assert_eq!(meta(&off, "dofray:lens_light_sampling"), "false");
    assert_eq!(meta(&flag_on, "dofray:lens_light_sampling"), "true");
    assert_ne!(on.rgb.pixels, off.rgb.pixels);
    assert_eq!(flag_off.rgb.pixels, off.rgb.pixels);
    assert_eq!(flag_on.rgb.pixels, file_on.rgb.pixels);

    let bad = d.join("bad.toml");
    std::fs::write(
        &bad,
        text.replace(
            "max_depth = 2",
            "max_depth = 2\nlens_light_sampling = \"yes\"",
        ),
    )
    .unwrap();
    let r = util::bin().arg("check").arg(&bad).output().unwrap();
    let err = util::stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(
        err.contains("lens_light_sampling") && err.contains("bad.toml:8"),
        "{err}"
    );
}

#[test]
fn missing_output_folders_are_created_unless_a_file_is_in_the_way() {
    let d = util::temp_dir("outputs-folders");
    let rack = util::repo_root().join("scenes/animation/rack-focus.toml");
    let small = ["--width", "16", "--height", "12", "--spp", "1"];
    // A frame sequence into a folder that does not exist, two levels deep.
    let pattern = d.join("shots/frames/pull_%04d.png");
    let o = util::bin()
        .arg("render")
        .arg(&rack)
        .args(small)
        .args(["--frames", "0-1", "-q", "-o"])
        .arg(&pattern)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", util::stderr(&o));
    for k in 0..2 {
        let f = d.join(format!("shots/frames/pull_{k:04}.png"));
        let img = dofray::io::image::load_image(&f).unwrap();
        assert_eq!((img.width, img.height), (16, 12), "{}", f.display());
    }
    // A still too.
    let still = d.join("stills/a/b.exr");
    let o = util::bin()
        .args(["render", "--demo", "-q", "-o"])
        .arg(&still)
        .args(small)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", util::stderr(&o));
    assert!(dofray::io::image::load_image(&still).is_ok());
    // A file where a folder must go: refused before rendering, nothing
    // created.
    std::fs::write(d.join("plain"), b"x").unwrap();
    let scene = rack.to_str().unwrap();
    let (still, seq) = (d.join("plain/x.png"), d.join("plain/sub/f_%d.png"));
    for args in [
        vec!["--demo", "-o", still.to_str().unwrap()],
        vec![scene, "--frames", "0-1", "-o", seq.to_str().unwrap()],
    ] {
        let o = util::bin()
            .arg("render")
            .args(&args)
            .args(small)
            .output()
            .unwrap();
        let e = util::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains("plain' is a file, not a folder"),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
    assert_eq!(std::fs::read(d.join("plain")).unwrap(), b"x");
}

/// The `(name, type)` of each header attribute of a single-part EXR, read
/// from the bytes as OpenEXR lays them out (magic, version, then
/// `name\0 type\0 size:u32 value` up to an empty name).
fn exr_attributes(bytes: &[u8]) -> Vec<(String, String)> {
    let cstr = |at: usize| {
        let end = at + bytes[at..].iter().position(|&b| b == 0).unwrap();
        (
            String::from_utf8_lossy(&bytes[at..end]).into_owned(),
            end + 1,
        )
    };
    let mut out = Vec::new();
    let mut at = 8;
    loop {
        let (name, next) = cstr(at);
        if name.is_empty() {
            return out;
        }
        let (kind, next) = cstr(next);
        let size = u32::from_le_bytes(bytes[next..next + 4].try_into().unwrap()) as usize;
        out.push((name, kind));
        at = next + 4 + size;
    }
}

#[test]
fn exr_attributes_are_named_as_docs_outputs_md_documents() {
    let d = util::temp_dir("outputs-exr-names");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let out = d.join("a.exr");
    run(&[], &scene, &out);
    let attrs = exr_attributes(&std::fs::read(&out).unwrap());
    let names: Vec<&str> = attrs.iter().map(|(n, _)| n.as_str()).collect();
    for key in [
        "dofray:focus_distance",
        "dofray:aperture_radius",
        "dofray:lens_model",
        "dofray:spp",
        "dofray:seed",
        "dofray:max_depth",
        "dofray:mean_spp",
    ] {
        assert!(
            attrs.iter().any(|(n, t)| n == key && t == "string"),
            "no string attribute '{key}' in {names:?}"
        );
    }
    assert!(
        !names.iter().any(|n| n.starts_with("dofray:dofray:")),
        "doubled prefix: {names:?}"
    );
    // Every documented key of the image is an attribute of that name.
    let doc = std::fs::read_to_string(util::repo_root().join("docs/outputs.md")).unwrap();
    let img = image_io::read_exr_layers(&out).unwrap();
    for (key, _) in &img.metadata {
        assert!(names.contains(&key.as_str()), "'{key}' not in {names:?}");
        assert!(doc.contains(&format!("`{key}`")), "'{key}' undocumented");
    }
}
