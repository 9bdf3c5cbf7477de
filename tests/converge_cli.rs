//! End-to-end test of `dofray converge` on a tiny scene: self-rendered
//! reference, table, plot, then a second run against the written reference,
//! and bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dofray"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dofray-converge-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A defocused emissive edge over a dim environment, 16×12 pixels.
const TINY: &str = r#"
[film]
width = 16
height = 12
[render]
spp = 4
max_depth = 2
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]
fov = 30
[camera.lens]
aperture_radius = 0.1
focus_distance = 2
[materials.white]
type = "emissive"
radiance = [1, 1, 1]
[materials.grey]
type = "diffuse"
albedo = [0.5, 0.5, 0.5]
[[shapes]]
type = "quad"
corner = [-0.2, -3, 0]
edge_u = [6, 0, 0]
edge_v = [0.5, 6, 0]
material = "white"
[[shapes]]
type = "sphere"
center = [-0.8, 0, 0.5]
radius = 0.3
material = "grey"
[[lights]]
type = "environment"
radiance = [0.2, 0.2, 0.2]
"#;

fn is_png(path: &Path) -> bool {
    std::fs::read(path)
        .map(|b| b.len() > 8 && &b[1..4] == b"PNG")
        .unwrap_or(false)
}

#[test]
fn converge_runs_end_to_end() {
    let d = temp_dir("e2e");
    let scene = d.join("tiny.toml");
    std::fs::write(&scene, TINY).unwrap();
    let plot = d.join("plot.png");
    let r = bin()
        .arg("converge")
        .arg(&scene)
        .args([
            "--spp",
            "1,2,4,8",
            "--sampler",
            "independent,stratified,sobol,zsobol",
        ])
        .args(["--reference-spp", "64", "--plot"])
        .arg(&plot)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&r.stdout);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "stdout:\n{out}\nstderr:\n{err}");
    assert!(out.contains("no --reference given"), "{out}");
    for s in ["independent", "stratified", "sobol", "zsobol"] {
        assert!(out.contains(&format!("| {s} | 8 |")), "{out}");
    }
    assert!(out.contains("slope"), "{out}");
    assert!(is_png(&plot));
    let reference = d.join("plot-reference.exr");
    assert!(reference.is_file(), "reference EXR not written");

    // Again, against the written reference, two runs per entry, trimmed plot.
    let plot2 = d.join("plot2.png");
    let r = bin()
        .arg("converge")
        .arg(&scene)
        .arg("--reference")
        .arg(&reference)
        .args([
            "--spp",
            "2,4",
            "--sampler",
            "sobol",
            "--runs",
            "2",
            "--plot-metric",
            "trimmed",
            "--threads",
            "1",
        ])
        .arg("--plot")
        .arg(&plot2)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(out.contains("reference: "), "{out}");
    assert!(!out.contains("no --reference given"), "{out}");
    assert!(is_png(&plot2));

    // A non-power-of-2 count warns but works.
    let r = bin()
        .arg("converge")
        .arg(&scene)
        .arg("--reference")
        .arg(&reference)
        .args(["--spp", "3", "--sampler", "sobol", "--plot"])
        .arg(d.join("plot3.png"))
        .output()
        .unwrap();
    assert!(r.status.success());
    assert!(
        String::from_utf8_lossy(&r.stderr)
            .contains("warning: sampler 'sobol' is best at a power of 2")
    );

    // Bad input: unknown sampler, reference of the wrong size.
    let r = bin()
        .arg("converge")
        .arg(&scene)
        .args(["--sampler", "halton"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("unknown sampler 'halton'"));
    let r = bin()
        .arg("converge")
        .arg(&scene)
        .arg("--reference")
        .arg(&reference)
        .args(["--width", "8", "--height", "6", "--spp", "1", "--plot"])
        .arg(d.join("plot4.png"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("is 16x12"));
    let _ = std::fs::remove_dir_all(&d);
}
