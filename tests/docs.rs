//! The documentation stays true: every shipped scene loads, and the scene
//! in README.md parses and validates.

use dofray::scene::build::{Overrides, load_scene_file, load_scene_str};
use std::path::{Path, PathBuf};

fn scene_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            scene_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "toml") {
            out.push(p);
        }
    }
}

#[test]
fn every_shipped_scene_loads() {
    let mut files = Vec::new();
    scene_files(
        Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")),
        &mut files,
    );
    assert!(files.len() >= 2, "{files:?}");
    for f in files {
        if let Err(e) = load_scene_file(&f, &Overrides::default()) {
            panic!("{}: {e}", f.display());
        }
    }
}

#[test]
fn readme_scene_is_valid() {
    let readme = include_str!("../README.md");
    let start = readme
        .find("```toml\n")
        .expect("a TOML example in README.md")
        + 8;
    let end = start + readme[start..].find("```").unwrap();
    let l = load_scene_str(
        &readme[start..end],
        Path::new("README.md"),
        Path::new("."),
        &Overrides::default(),
    )
    .unwrap_or_else(|e| panic!("README scene: {e}"));
    assert_eq!((l.settings.width, l.settings.height), (640, 360));
}

/// The keys serde accepts in the table that `header` opens (`[film]`,
/// `[[shapes]]`, `[textures.x]`), read from the structs themselves: an
/// unknown key makes serde list every field ("unknown field `zz`, expected
/// one of `a`, `b`"). `None` when `header` does not open a table.
fn fields_of(parse: impl Fn(&str) -> Option<String>, header: &str) -> Option<Vec<String>> {
    const PROBE: &str = "zz_not_a_key";
    let message = parse(&format!("{header}\n{PROBE} = 1\n"))?;
    let rest = message
        .split(&format!("unknown field `{PROBE}`, expected "))
        .nth(1)?;
    let fields: Vec<String> = rest
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    (!fields.is_empty()).then_some(fields)
}

/// The parse error of a scene text, if any.
fn scene_error(text: &str) -> Option<String> {
    dofray::scene::file::parse(text).err().map(|e| e.message)
}

/// Every key path of the scene format (`film.width`, `shapes.radius`,
/// `camera.lens.aperture.blades`), found by probing tables from the root
/// down: a key is a table if `[path.key]`, `[[path.key]]` or
/// `[path.key.NAME]` opens one.
fn scene_keys() -> Vec<String> {
    fn walk(path: &str, fields: Vec<String>, out: &mut Vec<String>) {
        for f in fields {
            let p = if path.is_empty() {
                f.clone()
            } else {
                format!("{path}.{f}")
            };
            out.push(p.clone());
            for header in [format!("[{p}]"), format!("[[{p}]]"), format!("[{p}.x]")] {
                if let Some(sub) = fields_of(scene_error, &header) {
                    walk(&p, sub, out);
                    break;
                }
            }
        }
    }
    let mut out = Vec::new();
    let top = fields_of(scene_error, "").expect("the scene's own fields");
    walk("", top, &mut out);
    // `aperture` is an untagged enum (a name or a table): serde reports the
    // enum, not the table's fields, so ask the table's struct directly.
    let aperture = fields_of(
        |t| {
            toml::from_str::<dofray::scene::file::PolygonDesc>(t)
                .err()
                .map(|e| e.message().to_string())
        },
        "",
    )
    .expect("the aperture table's fields");
    for f in aperture {
        out.push(format!("camera.lens.aperture.{f}"));
    }
    out
}

#[test]
fn every_key_of_the_scene_format_is_documented() {
    let doc = include_str!("../docs/scene-format.md");
    let keys = scene_keys();
    // The probe found the nested tables (a sample of each depth).
    for k in [
        "film.width",
        "render.adaptive.min_spp",
        "camera.lens.focus_at",
        "camera.lens.aperture.blades",
        "textures.turbulence",
        "materials.ior",
        "shapes.uvs",
        "lights.map",
    ] {
        assert!(keys.iter().any(|x| x == k), "{k} not found in {keys:?}");
    }
    let mut missing = Vec::new();
    for path in &keys {
        let top = path.split('.').next().unwrap();
        let key = path.rsplit('.').next().unwrap();
        // The section of the top-level table: from its heading to the next.
        let start = doc
            .find(&format!("## `[{top}"))
            .or_else(|| doc.find(&format!("## `[[{top}")))
            .unwrap_or_else(|| panic!("docs/scene-format.md has no section for [{top}]"));
        let end = doc[start + 3..]
            .find("\n## ")
            .map_or(doc.len(), |e| start + 3 + e);
        let section = &doc[start..end];
        // A key is documented as `key = …` in an example, as `key` in the
        // text, or (a table) by its header.
        let documented = path == top
            || section.contains(&format!("{key} ="))
            || section.contains(&format!("`{key}`"))
            || section.contains(&format!("[{path}]"));
        if !documented {
            missing.push(path.clone());
        }
    }
    assert!(
        missing.is_empty(),
        "keys missing from docs/scene-format.md: {missing:?}"
    );
}
