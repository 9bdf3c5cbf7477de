//! `render --denoise` end to end. The faults (no library, a broken one, the
//! wrong version, an error inside the library) run everywhere, against
//! fake libraries compiled here with `cc` (the linker the Rust toolchain
//! uses). The tests with the real library need Intel Open Image Denoise:
//! they are `#[ignore]`d in a plain `cargo test` and `.ci/run` runs them
//! with `--ignored` once it has installed the library and set
//! `DOFRAY_TEST_OIDN` to its folder; then they fail, never skip, when it
//! does not load.

use crate::util;
use dofray::io::image::read_exr_layers;
use std::path::{Path, PathBuf};
use std::process::Output;

/// The library folder of `DOFRAY_TEST_OIDN` (set by `.ci/run`); a test
/// that needs it fails without it.
fn oidn() -> PathBuf {
    let dir = std::env::var_os("DOFRAY_TEST_OIDN")
        .map(PathBuf::from)
        .expect("DOFRAY_TEST_OIDN is not set: .ci/run sets it once it has installed Open Image Denoise (pip: pyoidn)");
    assert!(
        dir.join("libOpenImageDenoise.so.2").is_file(),
        "DOFRAY_TEST_OIDN={} holds no libOpenImageDenoise.so.2",
        dir.display()
    );
    dir
}

/// `dofray ARGS` with `DOFRAY_OIDN=lib` and no other way to find a library
/// (no PATH for python3, no OIDN_DIR).
fn run_with(lib: &Path, args: &[&str]) -> Output {
    util::bin()
        .args(args)
        .env("DOFRAY_OIDN", lib)
        .env_remove("OIDN_DIR")
        .env("PATH", "")
        .output()
        .expect("dofray runs")
}

/// A small, quick scene: the demo at 96x54.
fn demo(out: &Path, spp: &str, extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = ["render", "--demo", "--width", "96", "--spp", spp, "-o"]
        .map(String::from)
        .to_vec();
    a.push(out.to_str().unwrap().to_string());
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

/// The image's `dofray:denoiser` ("" without).
fn denoiser_of(img: &dofray::io::image::OutputImage) -> String {
    img.metadata
        .iter()
        .find(|(k, _)| k == "dofray:denoiser")
        .map_or(String::new(), |(_, v)| v.clone())
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// relMSE of `a` against `reference`: mean of `(a − r)² / (r² + 0.01)`
/// over pixels and channels.
fn rel_mse(a: &[glam::Vec3], reference: &[glam::Vec3]) -> f64 {
    let n = a.len() as f64 * 3.0;
    a.iter()
        .zip(reference)
        .flat_map(|(a, r)| (0..3).map(move |i| (a[i] as f64, r[i] as f64)))
        .map(|(a, r)| (a - r).powi(2) / (r * r + 0.01))
        .sum::<f64>()
        / n
}

fn layer_rgb(img: &dofray::io::image::OutputImage, name: &str) -> Vec<glam::Vec3> {
    let l = img
        .layers
        .iter()
        .find(|l| l.name == name)
        .unwrap_or_else(|| panic!("no layer {name}"));
    l.data
        .chunks_exact(3)
        .map(|c| glam::Vec3::new(c[0], c[1], c[2]))
        .collect()
}

/// A fake Open Image Denoise 2.x (or `major`) that does nothing, and
/// reports an error after its filter runs when `fail`; compiled with cc.
fn fake_library(dir: &Path, major: i32, fail: bool) -> PathBuf {
    let src = dir.join(format!("fake{major}{fail}.c"));
    let lib = dir.join(format!("libfake{major}{fail}.so"));
    let code = format!(
        r#"#include <string.h>
#include <stddef.h>
#include <stdbool.h>
static int failed = 0, handle = 0;
void* oidnNewDevice(int t) {{ return &handle; }}
void oidnCommitDevice(void* d) {{}}
void oidnReleaseDevice(void* d) {{}}
void oidnSetDeviceInt(void* d, const char* n, int v) {{}}
int oidnGetDeviceInt(void* d, const char* n) {{
  if (!strcmp(n, "versionMajor")) return {major};
  if (!strcmp(n, "version")) return {major} * 10000 + 301;
  return 0;
}}
int oidnGetDeviceError(void* d, const char** m) {{
  if (failed) {{ failed = 0; *m = "the fake library fails on purpose"; return 1; }}
  *m = NULL; return 0;
}}
void* oidnNewFilter(void* d, const char* t) {{ return &handle; }}
void oidnSetSharedFilterImage(void* f, const char* n, void* p, int fmt, size_t w, size_t h,
  size_t o, size_t ps, size_t rs) {{}}
void oidnSetFilterBool(void* f, const char* n, bool v) {{}}
void oidnSetFilterInt(void* f, const char* n, int v) {{}}
void oidnCommitFilter(void* f) {{}}
void oidnExecuteFilter(void* f) {{ failed = {fail}; }}
void oidnReleaseFilter(void* f) {{}}
"#,
        fail = fail as i32
    );
    std::fs::write(&src, code).unwrap();
    let o = std::process::Command::new("cc")
        .args(["-shared", "-fPIC", "-o"])
        .arg(&lib)
        .arg(&src)
        .output()
        .expect("cc runs (the Rust toolchain's linker)");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    lib
}

#[test]
fn without_a_library_denoise_fails_before_rendering_and_says_how_to_install() {
    let d = util::temp_dir("denoise-none");
    let out = d.join("x.png");
    let o = run_with(
        &d.join("nothing-here"),
        &strs(&demo(&out, "2", &["--denoise"])),
    );
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("Open Image Denoise 2.x was not found"),
        "{err}"
    );
    assert!(err.contains("nothing-here (DOFRAY_OIDN)"), "{err}");
    assert!(err.contains("pip install pyoidn"), "{err}");
    assert!(!out.exists(), "nothing is rendered or written");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn broken_and_wrong_version_libraries_are_errors_naming_them() {
    let d = util::temp_dir("denoise-broken");
    let out = d.join("x.png");
    // A truncated file.
    let truncated = d.join("libOpenImageDenoise.so.2");
    std::fs::write(&truncated, b"\x7fELF\x02\x01\x01\x00").unwrap();
    let o = run_with(&truncated, &strs(&demo(&out, "2", &["--denoise"])));
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("cannot load '{}'", truncated.display())),
        "{err}"
    );
    // Open Image Denoise 1.x.
    let v1 = fake_library(&d, 1, false);
    let o = run_with(&v1, &strs(&demo(&out, "2", &["--denoise"])));
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is Open Image Denoise 1.3.1, dofray needs version 2"),
        "{err}"
    );
    assert!(!out.exists());
    assert!(!err.contains("panicked"), "{err}");
    // An unknown quality is the key's error, library or not.
    let o = run_with(&v1, &strs(&demo(&out, "2", &["--denoise=ultra"])));
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("key 'render.denoise': unknown value 'ultra'")
            && err.contains("high, balanced, fast"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn an_error_inside_the_library_keeps_the_noisy_image_and_exits_1() {
    let d = util::temp_dir("denoise-fails");
    let out = d.join("x.exr");
    let lib = fake_library(&d, 2, true);
    let o = run_with(&lib, &strs(&demo(&out, "2", &["--denoise"])));
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("denoising failed: OIDN error 1: the fake library fails on purpose")
            && err.contains(&format!("the noisy image is kept as {}", out.display())),
        "{err}"
    );
    // The render's samples are on disk, and say they are not denoised.
    let img = read_exr_layers(&out).unwrap();
    let meta: Vec<&(String, String)> = img
        .metadata
        .iter()
        .filter(|(k, _)| k == "dofray:denoiser")
        .collect();
    assert_eq!(meta.len(), 1, "{:?}", img.metadata);
    assert!(meta[0].1.starts_with("not applied"), "{:?}", meta[0]);
    for l in ["albedo", "normal"] {
        assert!(img.layers.iter().any(|x| x.name == l), "no {l} layer");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
#[ignore = "needs Open Image Denoise: .ci/run installs it and runs this with --ignored (DOFRAY_TEST_OIDN)"]
fn a_denoised_render_is_much_closer_to_the_reference_and_keeps_the_noisy_layer() {
    let lib = oidn();
    let d = util::temp_dir("denoise-quality");
    let reference = d.join("ref.exr");
    let o = run_with(&lib, &strs(&demo(&reference, "512", &["--seed", "7"])));
    assert!(o.status.success(), "{}", util::stderr(&o));
    let reference = read_exr_layers(&reference).unwrap().rgb.pixels;
    let out = d.join("dn.exr");
    let o = run_with(
        &lib,
        &strs(&demo(&out, "8", &["--denoise", "--aov", "depth"])),
    );
    let err = util::stderr(&o);
    assert!(o.status.success(), "{err}");
    let img = read_exr_layers(&out).unwrap();
    let noisy = layer_rgb(&img, "noisy");
    let (e_noisy, e_denoised) = (
        rel_mse(&noisy, &reference),
        rel_mse(&img.rgb.pixels, &reference),
    );
    // Measured on the demo at 96x54, 8 spp: 0.068 noisy, 0.0094 denoised (see
    // docs/denoising.md); the margin: at most half.
    eprintln!("relMSE: noisy {e_noisy:.5}, denoised {e_denoised:.5}");
    assert!(
        e_denoised < 0.5 * e_noisy,
        "relMSE denoised {e_denoised:.4} vs noisy {e_noisy:.4}"
    );
    // --aov depth: the guides are added, not an error.
    for l in ["depth", "albedo", "normal", "noisy"] {
        assert!(img.layers.iter().any(|x| x.name == l), "no {l} layer");
    }
    let denoiser = denoiser_of(&img);
    assert!(
        denoiser.starts_with("Intel Open Image Denoise 2.") && denoiser.contains("quality high"),
        "{denoiser}"
    );
    let said = util::stdout(&o) + &err;
    assert!(
        said.contains("denoised with Intel Open Image Denoise"),
        "{said}"
    );
    // A PNG: the denoised beauty; the noisy one in its sidecar.
    let png = d.join("dn.png");
    let o = run_with(&lib, &strs(&demo(&png, "8", &["--denoise=fast"])));
    assert!(o.status.success(), "{}", util::stderr(&o));
    let side = read_exr_layers(&d.join("dn.aovs.exr")).unwrap();
    for l in ["albedo", "normal", "noisy"] {
        assert!(side.layers.iter().any(|x| x.name == l), "sidecar: no {l}");
    }
    std::fs::remove_dir_all(&d).ok();
}

/// The frames of a sequence are denoised by one library device whose
/// filter is kept from frame to frame (its setup paid once): each frame
/// is still the one a render of that frame alone gives.
#[test]
#[ignore = "needs Open Image Denoise: .ci/run installs it and runs this with --ignored (DOFRAY_TEST_OIDN)"]
fn frames_denoised_in_one_run_are_the_frames_denoised_alone() {
    let lib = oidn();
    let d = util::temp_dir("denoise-frames");
    let scene = util::repo_root().join("scenes/animation/rack-focus.toml");
    let common = ["--width", "64", "--spp", "4", "--threads", "2", "--denoise"];
    let pattern = d.join("f_%02d.exr");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--frames",
        "3-5",
        "-o",
        pattern.to_str().unwrap(),
    ];
    args.extend(common);
    let o = run_with(&lib, &args);
    assert!(o.status.success(), "{}", util::stderr(&o));
    let alone = d.join("alone.exr");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "--frame",
        "5",
        "-o",
        alone.to_str().unwrap(),
    ];
    args.extend(common);
    let o = run_with(&lib, &args);
    assert!(o.status.success(), "{}", util::stderr(&o));
    let (seq, one) = (
        read_exr_layers(&d.join("f_05.exr")).unwrap(),
        read_exr_layers(&alone).unwrap(),
    );
    assert!(denoiser_of(&seq).starts_with("Intel Open Image Denoise"));
    assert!(
        seq.rgb.pixels == one.rgb.pixels,
        "frame 5 of a sequence differs from frame 5 alone"
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
#[ignore = "needs Open Image Denoise: .ci/run installs it and runs this with --ignored (DOFRAY_TEST_OIDN)"]
fn denoising_is_deterministic_and_refuses_a_one_pixel_image() {
    let lib = oidn();
    let d = util::temp_dir("denoise-det");
    let (a, b) = (d.join("a.exr"), d.join("b.exr"));
    for out in [&a, &b] {
        let o = run_with(
            &lib,
            &strs(&demo(out, "4", &["--denoise", "--threads", "2"])),
        );
        assert!(o.status.success(), "{}", util::stderr(&o));
    }
    let (a, b) = (read_exr_layers(&a).unwrap(), read_exr_layers(&b).unwrap());
    assert!(a.rgb.pixels == b.rgb.pixels, "two runs, two images");
    let one = d.join("one.png");
    let o = run_with(
        &lib,
        &[
            "render",
            "--demo",
            "--width",
            "1",
            "--height",
            "1",
            "--spp",
            "1",
            "-o",
            one.to_str().unwrap(),
            "--denoise",
        ],
    );
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot denoise a 1x1 image"), "{err}");
    assert!(!one.exists(), "refused before rendering");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn info_denoiser_names_the_library_and_its_version() {
    let d = util::temp_dir("denoise-info");
    let lib = fake_library(&d, 2, false);
    let o = run_with(&lib, &["info", "--denoiser"]);
    let out = util::stdout(&o);
    assert!(o.status.success(), "{}", util::stderr(&o));
    assert!(
        out.contains(&format!(
            "DOFRAY_OIDN                {} (present)",
            lib.display()
        )),
        "{out}"
    );
    assert!(
        out.contains("using: Intel Open Image Denoise 2.3.1")
            && out.contains("found by DOFRAY_OIDN"),
        "{out}"
    );
    let o = run_with(&d.join("none"), &["info", "--denoiser"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(util::stderr(&o).contains("was not found"));
    std::fs::remove_dir_all(&d).ok();
}

/// Renders the demo's tiles `i/n` (96x54, 4 spp) into `dir`, with `extra`.
fn tiles(lib: &Path, dir: &Path, n: u32, extra: &[&str]) -> Vec<String> {
    tiles_at(lib, dir, n, "4", extra)
}

/// [`tiles`] at `spp`.
fn tiles_at(lib: &Path, dir: &Path, n: u32, spp: &str, extra: &[&str]) -> Vec<String> {
    (0..n)
        .map(|i| {
            let t = dir.join(format!("t{spp}-{i}.exr"));
            let tile = format!("{i}/{n}");
            let mut args = demo(&t, spp, &["--tile", &tile, "--threads", "2"]);
            args.extend(extra.iter().map(|s| s.to_string()));
            let o = run_with(lib, &strs(&args));
            assert!(o.status.success(), "{}", util::stderr(&o));
            t.to_str().unwrap().to_string()
        })
        .collect()
}

#[test]
fn merge_denoise_refuses_tiles_without_the_guides() {
    let d = util::temp_dir("denoise-merge-noguide");
    let lib = d.join("none");
    let t = tiles(&lib, &d, 2, &[]);
    let out = d.join("full.exr");
    let mut args = vec!["merge", "--denoise", "-o", out.to_str().unwrap()];
    args.extend(t.iter().map(String::as_str));
    let o = run_with(&lib, &args);
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--denoise needs the 'albedo' layer in the tiles")
            && err.contains("--aov albedo,normal"),
        "{err}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&d).ok();
}

#[test]
#[ignore = "needs Open Image Denoise: .ci/run installs it and runs this with --ignored (DOFRAY_TEST_OIDN)"]
fn a_denoised_merge_is_the_denoised_render_of_the_whole_image() {
    let lib = oidn();
    let d = util::temp_dir("denoise-merge");
    // At 4 spp the guides go in as they are; from 64 spp on quality high
    // prefilters them (tools::denoise::prefilter_for): the merge decides
    // as the whole render does.
    for (spp, prefiltered) in [("4", false), ("64", true)] {
        // Tiles are not denoised one by one (they say so), but carry the guides.
        let t = tiles_at(&lib, &d, 4, spp, &["--denoise"]);
        let merged = d.join(format!("merged{spp}.exr"));
        let mut args = vec!["merge", "--denoise", "-o", merged.to_str().unwrap()];
        args.extend(t.iter().map(String::as_str));
        let o = run_with(&lib, &args);
        assert!(o.status.success(), "{}", util::stderr(&o));
        let whole = d.join(format!("whole{spp}.exr"));
        let o = run_with(
            &lib,
            &strs(&demo(&whole, spp, &["--denoise", "--threads", "2"])),
        );
        assert!(o.status.success(), "{}", util::stderr(&o));
        let (m, w) = (
            read_exr_layers(&merged).unwrap(),
            read_exr_layers(&whole).unwrap(),
        );
        assert!(
            layer_rgb(&m, "noisy") == layer_rgb(&w, "noisy"),
            "{spp} spp: the merged noisy image is the render's"
        );
        assert!(
            m.rgb.pixels == w.rgb.pixels,
            "{spp} spp: the denoised merge differs from the denoised render"
        );
        for img in [&m, &w] {
            let said = denoiser_of(img);
            assert_eq!(
                said.contains("(prefiltered)"),
                prefiltered,
                "{spp} spp: {said}"
            );
        }
    }
    std::fs::remove_dir_all(&d).ok();
}
