//! The firefly controls through the binary: `--clamp-indirect X` and
//! `--filter-glossy R` (and their `[render]` keys) reach the render and
//! its metadata, and bad values are refused before rendering (exit 2)
//! with the key and where its value came from.

use crate::util;
use dofray::io::image::read_exr_layers;

/// A small scene with a mirror ball over a diffuse floor and a tiny light.
const SCENE: &str = r#"[film]
width = 16
height = 12
[render]
spp = 2
[camera]
position = [0, 2.5, 6]
look_at = [0, 0.6, 0]
[materials.floor]
type = "diffuse"
albedo = 0.5
[materials.ball]
type = "mirror"
[materials.lamp]
type = "emissive"
radiance = 4000
[[shapes]]
type = "quad"
corner = [-6, 0, -6]
edge_u = [0, 0, 12]
edge_v = [12, 0, 0]
material = "floor"
[[shapes]]
type = "sphere"
center = [0, 0.8, 0]
radius = 0.8
material = "ball"
[[shapes]]
type = "sphere"
center = [1.6, 2.6, -0.8]
radius = 0.05
material = "lamp"
"#;

fn metadata(path: &std::path::Path, key: &str) -> Option<String> {
    let img = read_exr_layers(path).unwrap();
    img.metadata
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.clone())
}

#[test]
fn the_flags_reach_the_metadata_only_when_given() {
    let dir = util::temp_dir("fireflies-meta");
    let scene = util::write_file(&dir, "s.toml", SCENE);
    let (plain, set) = (dir.join("plain.exr"), dir.join("set.exr"));
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let o = util::run(&["render", &s(&scene), "-o", &s(&plain), "--quiet"]);
    assert!(o.status.success(), "{}", util::stderr(&o));
    assert_eq!(metadata(&plain, "dofray:clamp_indirect"), None);
    assert_eq!(metadata(&plain, "dofray:filter_glossy"), None);
    let o = util::run(&[
        "render",
        &s(&scene),
        "-o",
        &s(&set),
        "--quiet",
        "--clamp-indirect",
        "10",
        "--filter-glossy",
        "0.25",
    ]);
    assert!(o.status.success(), "{}", util::stderr(&o));
    assert_eq!(
        metadata(&set, "dofray:clamp_indirect").as_deref(),
        Some("10")
    );
    assert_eq!(
        metadata(&set, "dofray:filter_glossy").as_deref(),
        Some("0.25")
    );
}

/// Each bad value: exit 2, the key, the reason, and the flag or the
/// file's line it came from.
#[test]
fn bad_values_are_refused_naming_the_key_and_its_origin() {
    let dir = util::temp_dir("fireflies-bad");
    let scene = util::write_file(&dir, "s.toml", SCENE);
    let out = dir.join("o.exr");
    let (scene, out) = (scene.to_str().unwrap(), out.to_str().unwrap());
    for (flag, value, want) in [
        ("--clamp-indirect", "0", "must be greater than 0"),
        ("--clamp-indirect", "-3", "must be greater than 0"),
        ("--clamp-indirect", "inf", "must be a finite number"),
        ("--clamp-indirect", "nan", "must be a finite number"),
        (
            "--filter-glossy",
            "1.5",
            "must be a roughness between 0 and 1",
        ),
        (
            "--filter-glossy",
            "-0.1",
            "must be a roughness between 0 and 1",
        ),
        ("--filter-glossy", "nan", "must be a finite number"),
    ] {
        let o = util::run(&["render", scene, "-o", out, "--quiet", flag, value]);
        let err = util::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {err}");
        let key = flag.trim_start_matches("--").replace('-', "_");
        assert!(
            err.contains(&format!("render.{key}")),
            "{flag} {value}: {err}"
        );
        assert!(err.contains(want), "{flag} {value}: {err}");
        assert!(err.contains(flag), "{flag} {value}: names the flag: {err}");
        assert!(!std::path::Path::new(out).exists(), "nothing rendered");
    }
    for (line, want) in [
        ("clamp_indirect = 0", "must be greater than 0"),
        ("filter_glossy = 2", "must be a roughness between 0 and 1"),
        ("filter_glossy = \"high\"", "filter_glossy"),
    ] {
        let text = SCENE.replace("spp = 2\n", &format!("spp = 2\n{line}\n"));
        let bad = util::write_file(&dir, "bad.toml", &text);
        let o = util::run(&["render", bad.to_str().unwrap(), "-o", out, "--quiet"]);
        let err = util::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{line}: {err}");
        assert!(err.contains(want), "{line}: {err}");
        // Line 6 of the file: `[film]`, 2 keys, `[render]`, `spp`, the key.
        assert!(err.contains("bad.toml:6"), "{line}: names the line: {err}");
    }
}
