//! The search order and the error texts, with fake library paths; the
//! denoising itself is tested end to end where `.ci/run` provides the
//! library (tests/e2e/denoise_cli.rs).

use super::*;
use std::ffi::OsString;

fn env_of(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<OsString> + use<> {
    let pairs: Vec<(String, String)> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    move |k| {
        pairs
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| OsString::from(v))
    }
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dofray-oidn-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_search_order_is_dofray_oidn_oidn_dir_the_system_then_pyoidn() {
    let d = temp("order");
    let env = env_of(&[
        ("DOFRAY_OIDN", d.to_str().unwrap()),
        ("OIDN_DIR", "/opt/oidn"),
    ]);
    let py = || Some(PathBuf::from("/py/site-packages/pyoidn"));
    let path = search_path_from(&env, &py);
    let name = library_file_name();
    let want: Vec<(PathBuf, &str)> = vec![
        (d.join(name), "DOFRAY_OIDN"),
        (PathBuf::from("/opt/oidn/lib").join(name), "OIDN_DIR/lib"),
        (PathBuf::from(name), "the system's library path"),
        (
            PathBuf::from("/py/site-packages/pyoidn/oidn/lib").join(name),
            "pyoidn",
        ),
    ];
    let got: Vec<(PathBuf, &str)> = path.iter().map(|(p, w)| (p.clone(), w.as_str())).collect();
    assert_eq!(got, want);
    // A file in DOFRAY_OIDN is taken as it is; unset or empty variables
    // and no Python leave their entries out.
    let env = env_of(&[("DOFRAY_OIDN", "/x/libmine.so"), ("OIDN_DIR", "")]);
    let path = search_path_from(&env, &|| None);
    assert_eq!(path.len(), 2);
    assert_eq!(path[0].0, PathBuf::from("/x/libmine.so"));
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn missing_libraries_are_listed_with_how_to_install() {
    let d = temp("missing");
    let candidates = vec![
        (d.join(library_file_name()), "DOFRAY_OIDN".to_string()),
        (
            PathBuf::from("libdofray-no-such-library.so.2"),
            "the system's library path".to_string(),
        ),
    ];
    let e = Denoiser::find_in(candidates)
        .err()
        .expect("nothing to find");
    let text = e.to_string();
    assert!(matches!(e, DenoiseError::NotFound { .. }), "{text}");
    assert!(text.contains(&d.display().to_string()), "{text}");
    assert!(text.contains("(DOFRAY_OIDN)"), "{text}");
    assert!(text.contains("libdofray-no-such-library.so.2"), "{text}");
    assert!(text.contains("pip install pyoidn"), "{text}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn a_library_file_that_does_not_load_is_an_error_naming_it() {
    let d = temp("broken");
    // A truncated library: the ELF magic and nothing after it.
    let f = d.join(library_file_name());
    std::fs::write(&f, b"\x7fELF\x02\x01\x01").unwrap();
    let later = (
        PathBuf::from(library_file_name()),
        "the system's library path".to_string(),
    );
    let e = Denoiser::find_in(vec![(f.clone(), "DOFRAY_OIDN".into()), later])
        .err()
        .expect("a broken file does not load");
    assert!(matches!(e, DenoiseError::Load { .. }), "{e}");
    let text = e.to_string();
    assert!(text.contains(&f.display().to_string()), "{text}");
    assert!(text.starts_with("cannot denoise: cannot load"), "{text}");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn quality_names_round_trip_and_map_to_oidn() {
    for n in Quality::NAMES {
        assert_eq!(Quality::from_name(n).unwrap().name(), n);
    }
    assert_eq!(Quality::from_name("ultra"), None);
    // OIDN_QUALITY_HIGH 6, BALANCED 5, FAST 4 (oidn.h).
    let v: Vec<i32> = Quality::NAMES
        .iter()
        .map(|n| Quality::from_name(n).unwrap().oidn_value())
        .collect();
    assert_eq!(v, vec![6, 5, 4]);
}
