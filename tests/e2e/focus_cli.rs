//! `focus_on` resolves names one way everywhere: `[camera.lens]`,
//! `--focus-on`, `[[animation.keys]]`, through the shipped still life
//! (`scenes/assets/still_life.glb`: nodes `Red ball`, `Gold ball`, …;
//! seven nodes `Bead 0` … `Bead 6` share the mesh `Bead`), checked
//! against the depths `dofray info` prints for each shape.

use crate::util;
use std::path::{Path, PathBuf};

fn still_life() -> PathBuf {
    util::repo_root().join("scenes/import_still_life.toml")
}

/// `dofray info ARGS`: its standard output (the run must succeed).
fn info(args: &[&str]) -> String {
    let o = util::run(&[&["info"], args].concat());
    assert!(o.status.success(), "{}", util::stderr(&o));
    util::stdout(&o)
}

/// The focus distance `info` prints, world units.
fn focus_distance(out: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("focus distance"))
        .unwrap_or_else(|| panic!("no focus distance:\n{out}"));
    line.split_whitespace().nth(2).unwrap().parse().unwrap()
}

/// The view-axis depth range `info` prints for shape `name`.
fn depth_range(out: &str, name: &str) -> (f64, f64) {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with(name) && l.contains("depth"))
        .unwrap_or_else(|| panic!("no shape {name}:\n{out}"));
    let after = line.split("depth").nth(1).unwrap();
    let v: Vec<f64> = after
        .split_whitespace()
        .take(3)
        .filter(|w| *w != "..")
        .map(|w| w.parse().unwrap())
        .collect();
    (v[0], v[1])
}

#[test]
fn focus_on_finds_gltf_nodes_and_meshes_at_their_nearest_point_or_origin() {
    let scene = still_life();
    let scene = scene.to_str().unwrap();
    let plain = info(&[scene]);
    let gold = depth_range(&plain, "Gold ball");
    let near = |name: &str| focus_distance(&info(&[scene, "--focus-on", name]));
    // A node: its nearest point (printed to 4 decimals).
    assert!((near("Gold ball") - gold.0).abs() < 1e-4);
    // Its origin, the sphere's centre: the middle of its depth range.
    let origin = near("Gold ball@origin");
    assert!((origin - 0.5 * (gold.0 + gold.1)).abs() < 1e-4, "{origin}");
    // A mesh shared by seven nodes: the nearest of them.
    let beads = (0..7).map(|i| depth_range(&plain, &format!("Bead {i}")).0);
    let nearest_bead = beads.fold(f64::INFINITY, f64::min);
    assert!((near("Bead") - nearest_bead).abs() < 1e-4);
    // The imported file's `[[shapes]]` name: all its parts, so the table
    // under the camera (nearest depth < 0) makes it refused.
    let o = util::run(&["info", scene, "--focus-on", "still_life"]);
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let table = depth_range(&plain, "Table").0;
    assert!(
        err.contains(&format!(
            "shape 'still_life' reaches behind the lens (nearest depth {table:.3}"
        )),
        "{err}"
    );
}

/// A scene with `[camera.lens] focus_on = { name, point }` and animation
/// keys naming glTF nodes, written beside nothing (the asset by its
/// absolute path).
fn animated(dir: &Path, keys: &str) -> PathBuf {
    let glb = util::repo_root().join("scenes/assets/still_life.glb");
    util::write_file(
        dir,
        "focus.toml",
        &format!(
            "[film]\nwidth = 60\nheight = 40\n[camera]\nfrom_gltf = \"Camera\"\n\
             [camera.lens]\nf_number = 2\nfocus_on = {{ name = \"Gold ball\", point = \"origin\" }}\n\
             [[shapes]]\ntype = \"gltf\"\nfile = {:?}\nname = \"still\"\n{keys}",
            glb.to_str().unwrap()
        ),
    )
}

#[test]
fn animation_keys_and_the_lens_resolve_node_names_the_same_way() {
    let d = util::temp_dir("focus-anim");
    let plain = info(&[still_life().to_str().unwrap()]);
    let red = depth_range(&plain, "Red ball");
    let gold = depth_range(&plain, "Gold ball");
    // The lens alone, in the file's table form.
    let still = animated(&d, "");
    let f = focus_distance(&info(&[still.to_str().unwrap()]));
    assert!((f - 0.5 * (gold.0 + gold.1)).abs() < 1e-4, "{f}");
    // Keys: a node's nearest point at frame 0, a node's origin at frame 9.
    let keys = "[animation]\nframes = 10\n[[animation.keys]]\nframe = 0\nfocus_on = \"Red ball\"\n\
                [[animation.keys]]\nframe = 9\nfocus_on = { name = \"Gold ball\", point = \"origin\" }\n";
    let scene = animated(&d, keys);
    let frames = info(&[scene.to_str().unwrap(), "--frames"]);
    let focus_of = |k: usize| -> f64 {
        let row = frames.lines().nth(k + 1).unwrap();
        row.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    assert!((focus_of(0) - red.0).abs() < 1e-4, "{frames}");
    assert!(
        (focus_of(9) - 0.5 * (gold.0 + gold.1)).abs() < 1e-4,
        "{frames}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn unknown_names_and_points_say_what_is_known() {
    let d = util::temp_dir("focus-bad");
    let key = "[animation]\nframes = 4\n[[animation.keys]]\nframe = 0\nfocus_on = \"Gold bal\"\n";
    let scene = animated(&d, key);
    let o = util::run(&["check", scene.to_str().unwrap()]);
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("key 'animation.keys[0].focus_on': no shape is named 'Gold bal' (did you mean 'Gold ball'?"),
        "{err}"
    );
    let scene = animated(&d, "").to_str().unwrap().to_string();
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, text.replace("\"origin\"", "\"centre\"")).unwrap();
    let o = util::run(&["check", &scene]);
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(":8:")
            && err.contains("key 'camera.lens.focus_on.point': unknown value 'centre' (expected one of: nearest, origin)"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}
