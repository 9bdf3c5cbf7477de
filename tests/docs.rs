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
