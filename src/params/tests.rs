//! The parameter layer's provenance, seen through whole scene builds:
//! errors name the flag or the file position, origins are flag, file or
//! default.

use super::{Ctx, KeyPath, Locator, Origin, R};
use crate::scene::build::{LoadedScene, Overrides, load_scene_str};
use crate::scene::file as scene_file;
use std::path::{Path, PathBuf};

fn load(text: &str, o: &Overrides) -> R<LoadedScene> {
    load_scene_str(text, Path::new("s.toml"), Path::new("."), o)
}

fn ctx(text: &str, o: &Overrides) -> Ctx {
    let (_, flags) = o.layer(&scene_file::parse(text).unwrap());
    Ctx::new(
        PathBuf::from("s.toml"),
        PathBuf::from("."),
        Locator::new(text),
        flags,
    )
}

#[test]
fn an_error_names_the_flag_that_gave_the_value() {
    let o = Overrides {
        spp: Some(0),
        ..Default::default()
    };
    let e = load("[render]\nspp = 4\n", &o).err().unwrap();
    assert_eq!(
        e.to_string(),
        "s.toml: key 'render.spp': must be between 1 and 1048576 (got 0) (value given by --spp on the command line)"
    );
    // The same value in the file: its line and column.
    let e = load("[render]\nspp = 0\n", &Overrides::default())
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "s.toml:2:1: key 'render.spp': must be between 1 and 1048576 (got 0)"
    );
    // An element of an array a flag gave.
    let o = Overrides {
        focus_at: Some([
            scene_file::FocusCoord::Pixel(f64::NAN),
            scene_file::FocusCoord::Pixel(1.0),
        ]),
        aperture_radius: Some(0.1),
        ..Default::default()
    };
    let e = load("", &o).err().unwrap();
    assert_eq!(
        e.to_string(),
        "s.toml: key 'camera.lens.focus_at[0]': must be a finite number (got NaN) (value given by --focus-at on the command line)"
    );
}

#[test]
fn two_flags_in_conflict_are_both_kept_and_reported() {
    let o = Overrides {
        f_number: Some(2.0),
        aperture_radius: Some(0.1),
        ..Default::default()
    };
    let e = load("[camera.lens]\nf_number = 4\n", &o).err().unwrap();
    assert_eq!(
        e.to_string(),
        "s.toml: key 'camera.lens.f_number': give either aperture_radius (world units) or f_number, not both (value given by --f-number on the command line)"
    );
}

#[test]
fn origin_is_flag_file_or_default() {
    let text = "[camera.lens]\naperture_radius = 0.1\nfocus_distance = 3\n";
    let o = Overrides {
        f_number: Some(2.0),
        ..Default::default()
    };
    let cx = ctx(text, &o);
    let lens = KeyPath::parse("camera.lens");
    assert_eq!(cx.origin(&lens.key("f_number")), Origin::Flag("--f-number"));
    assert_eq!(
        cx.origin(&lens.key("focus_distance")),
        Origin::File(Some((3, 1)))
    );
    // Cleared by --f-number, but written in the file.
    assert_eq!(
        cx.origin(&lens.key("aperture_radius")),
        Origin::File(Some((2, 1)))
    );
    assert_eq!(cx.origin(&lens.key("focus_at")), Origin::Default);
    assert!(cx.lens_key_given(&lens, "f_number"));
    assert!(cx.lens_key_given(&lens, "aperture_radius"));
    assert!(!cx.lens_key_given(&lens, "jitter"));
}

#[test]
fn a_flag_replaces_the_files_value() {
    let o = Overrides {
        width: Some(20),
        height: Some(10),
        ..Default::default()
    };
    let l = load("[film]\nwidth = 3\nheight = 4\n", &o).unwrap();
    assert_eq!((l.settings.width, l.settings.height), (20, 10));
    assert_eq!(l.description.film.width, Some(20));
}
