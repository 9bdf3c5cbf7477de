//! Region renders, merge and `dofray farm` through the binary: crops and
//! tiles are bit-identical to the same pixels of the full render (with
//! AOVs, and with adaptive sampling), merged tiles to the full render
//! (EXR pixel data and layers exactly; PNG pixels exactly); bad input is
//! a clear error with exit code 2 that leaves the output as it was; the
//! farm scripts and `--dry-run` commands; and, with a real one-node Slurm
//! cluster (`DOFRAY_TEST_SLURM=1`, which `.ci/run` sets after
//! `.ci/slurm-up.sh`), a submitted run, a cancelled task and a
//! resubmission.

use crate::util;

use dofray::io::image::{OutputImage, load_image, read_exr_layers, read_exr_windowed};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A small scene: the demo at 64×48 (several 16×16 render tiles, so the
/// crops cut through them), few samples.
fn small_scene(dir: &Path, extra: &str) -> PathBuf {
    let demo = std::fs::read_to_string(util::repo_root().join("scenes/demo.toml")).unwrap();
    let text = demo
        .replace("width = 640", "width = 64")
        .replace("height = 360", "height = 48")
        .replace("spp = 64", "spp = 4");
    assert!(text.contains("width = 64\n") && text.contains("spp = 4\n"));
    util::write_file(dir, "small.toml", &format!("{text}{extra}"))
}

/// Three frames of a focus pull (`[animation]`, docs/animation.md).
const ANIMATION: &str = "
[animation]
frames = 3
fps = 24

[[animation.keys]]
frame = 0
focus_distance = 4.0

[[animation.keys]]
frame = 2
focus_distance = 8.0
";

fn ok(args: &[&str]) -> String {
    let o = util::run(args);
    assert!(
        o.status.success(),
        "dofray {args:?} failed: {}",
        util::stderr(&o)
    );
    util::stdout(&o)
}

/// Runs `dofray ARGS`, expects exit code 2, returns standard error.
fn bad(args: &[&str]) -> String {
    let o = util::run(args);
    let e = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "dofray {args:?}: {e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The window `x0,y0,x1,y1` of a full image's pixels and layers.
fn window_of(full: &OutputImage, x0: u32, y0: u32, x1: u32, y1: u32) -> OutputImage {
    let w = full.rgb.width as usize;
    let mut out = full.clone();
    out.rgb.width = x1 - x0;
    out.rgb.height = y1 - y0;
    out.rgb.pixels = (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| (y as usize, x as usize)))
        .map(|(y, x)| full.rgb.pixels[y * w + x])
        .collect();
    for (l, fl) in out.layers.iter_mut().zip(&full.layers) {
        let c = fl.channels.len();
        l.data = (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (y as usize, x as usize)))
            .flat_map(|(y, x)| fl.data[(y * w + x) * c..(y * w + x + 1) * c].to_vec())
            .collect();
    }
    out
}

/// Pixel data and layers equal bit for bit (NaN-safe: compares bits).
fn assert_same_pixels(a: &OutputImage, b: &OutputImage, what: &str) {
    assert_eq!(
        (a.rgb.width, a.rgb.height),
        (b.rgb.width, b.rgb.height),
        "{what}: size"
    );
    let bits = |v: &[glam::Vec3]| -> Vec<u32> {
        v.iter()
            .flat_map(|p| p.to_array().map(f32::to_bits))
            .collect()
    };
    assert!(
        bits(&a.rgb.pixels) == bits(&b.rgb.pixels),
        "{what}: beauty pixels differ"
    );
    assert_eq!(a.layers.len(), b.layers.len(), "{what}: layers");
    for (la, lb) in a.layers.iter().zip(&b.layers) {
        assert_eq!((&la.name, &la.channels), (&lb.name, &lb.channels));
        let ba: Vec<u32> = la.data.iter().map(|v| v.to_bits()).collect();
        let bb: Vec<u32> = lb.data.iter().map(|v| v.to_bits()).collect();
        assert!(ba == bb, "{what}: layer {} differs", la.name);
    }
}

#[test]
fn crops_and_tiles_are_the_full_renders_pixels_and_merge_exactly() {
    let dir = util::temp_dir("farm-merge");
    let scene = small_scene(&dir, "");
    let aov = ["--aov", "depth,coc,normal,focus,spp"];
    let full = dir.join("full.exr");
    ok(&[&["render", s(&scene), "-q", "-o", s(&full)][..], &aov[..]].concat());
    let full_img = read_exr_layers(&full).unwrap();

    // A crop across 16x16 render-tile boundaries: its data window is the
    // crop, its display window the full image, its pixels the full's.
    let crop = dir.join("crop.exr");
    ok(&[
        &[
            "render",
            s(&scene),
            "-q",
            "--crop",
            "5,7,41,30",
            "-o",
            s(&crop),
        ][..],
        &aov[..],
    ]
    .concat());
    let c = read_exr_windowed(&crop).unwrap();
    assert_eq!(c.display_size, (64, 48));
    assert_eq!(c.data_window.to_string(), "5,7,41,30");
    assert_same_pixels(&c.image, &window_of(&full_img, 5, 7, 41, 30), "crop");

    // Four tiles (2x2, 0-based), merged in shuffled order.
    let mut tiles = Vec::new();
    for i in [2, 0, 3, 1] {
        let t = dir.join(format!("t{i}.exr"));
        ok(&[
            &[
                "render",
                s(&scene),
                "-q",
                "--tile",
                &format!("{i}/4"),
                "-o",
                s(&t),
            ][..],
            &aov[..],
        ]
        .concat());
        tiles.push(t);
    }
    let t3 = read_exr_windowed(&dir.join("t3.exr")).unwrap();
    assert_eq!(t3.data_window.to_string(), "32,24,64,48");
    let merged = dir.join("merged.exr");
    let mut args = vec!["merge".to_string()];
    args.extend(tiles.iter().map(|t| s(t).to_string()));
    args.extend(["-o".into(), s(&merged).into()]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = ok(&a);
    assert!(out.contains("merged 4 tiles"), "{out}");
    let m = read_exr_windowed(&merged).unwrap();
    assert_eq!(m.data_window.to_string(), "0,0,64,48");
    assert_same_pixels(&m.image, &full_img, "merged EXR");
    // The merged file's metadata is the full render's, tile keys aside.
    let key = |img: &OutputImage, k: &str| {
        img.metadata
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.clone())
    };
    assert_eq!(key(&m.image, "dofray:crop"), None);
    for k in [
        "dofray:spp",
        "dofray:seed",
        "dofray:mean_spp",
        "dofray:aovs",
    ] {
        assert_eq!(key(&m.image, k), key(&full_img, k), "{k}");
    }

    // To PNG: the same 8-bit pixels as a PNG render (exposure and tone
    // curve recorded in the tiles), its AOVs in the sidecar.
    let full_png = dir.join("full.png");
    ok(&["render", s(&scene), "-q", "--aov", "", "-o", s(&full_png)]);
    let png = dir.join("merged.png");
    let mut args = a.clone();
    let n = args.len();
    args[n - 1] = s(&png);
    ok(&args);
    assert_eq!(load_image(&png).unwrap(), load_image(&full_png).unwrap());
    assert!(dir.join("merged.aovs.exr").exists());
}

#[test]
fn adaptive_crops_are_bit_identical_too() {
    // Adaptive sampling decides from 3x3 neighbourhoods: a crop renders a
    // margin of one pixel per round so that its pixels are the full's.
    let dir = util::temp_dir("farm-adaptive");
    let scene = small_scene(&dir, "");
    let text = std::fs::read_to_string(&scene).unwrap().replace(
        "spp = 4\n",
        "adaptive = { min_spp = 2, max_spp = 64, threshold = 0.1 }\n",
    );
    std::fs::write(&scene, text).unwrap();
    let full = dir.join("full.exr");
    ok(&["render", s(&scene), "-q", "--aov", "spp", "-o", s(&full)]);
    let full_img = read_exr_layers(&full).unwrap();
    let spp = &full_img.layers[0].data;
    assert!(
        spp.iter().any(|&n| n > 4.0) && spp.iter().any(|&n| n < 64.0),
        "the scene must stop some pixels early and take others further"
    );
    // Tiles of 2x2 and 3x3 grids and a crop, cutting through pixels that
    // stop at different rounds.
    let mut regions: Vec<(String, String)> = Vec::new();
    for i in 0..4 {
        regions.push(("--tile".into(), format!("{i}/4")));
    }
    for i in 0..9 {
        regions.push(("--tile".into(), format!("{i}/9")));
    }
    regions.push(("--crop".into(), "13,9,47,37".into()));
    for (k, (flag, v)) in regions.iter().enumerate() {
        let t = dir.join(format!("a{k}.exr"));
        ok(&[
            "render",
            s(&scene),
            "-q",
            "--aov",
            "spp",
            flag,
            v,
            "-o",
            s(&t),
        ]);
        let img = read_exr_windowed(&t).unwrap();
        let w = img.data_window;
        assert_same_pixels(
            &img.image,
            &window_of(&full_img, w.x0, w.y0, w.x1, w.y1),
            &format!("{flag} {v}"),
        );
    }
}

#[test]
fn bad_regions_and_bad_merges_are_errors_naming_the_flag_or_file() {
    let dir = util::temp_dir("farm-bad");
    let scene = small_scene(&dir, "");
    let out = dir.join("out.exr");
    std::fs::write(&out, b"keep").unwrap();
    let render = |extra: &[&str]| {
        let mut a = vec!["render", s(&scene), "-q", "-o", s(&out)];
        a.extend_from_slice(extra);
        bad(&a)
    };
    let e = render(&["--crop", "0,0,65,10"]);
    assert!(
        e.contains("--crop") && e.contains("outside the 64x48 image"),
        "{e}"
    );
    let e = render(&["--crop", "10,10,10,20"]);
    assert!(e.contains("--crop") && e.contains("empty"), "{e}");
    let e = render(&["--crop", "1,2,3"]);
    assert!(e.contains("--crop") && e.contains("X0,Y0,X1,Y1"), "{e}");
    let e = render(&["--tile", "5/4"]);
    assert!(e.contains("--tile 5/4") && e.contains("0 to 3"), "{e}");
    let e = render(&["--tile", "4/4"]);
    assert!(e.contains("--tile 4/4"), "{e}");
    let e = render(&["--tile", "0/0"]);
    assert!(e.contains("--tile 0/0") && e.contains("at least 1"), "{e}");
    let e = render(&["--tile", "x"]);
    assert!(e.contains("--tile") && e.contains("I/N"), "{e}");
    let e = bad(&[
        "render",
        s(&scene),
        "-q",
        "--tile",
        "0/4",
        "-o",
        s(&dir.join("t.png")),
    ]);
    assert!(e.contains("--tile") && e.contains(".exr"), "{e}");
    assert!(!dir.join("t.png").exists());

    // Tiles of two scenes (another seed), an overlap, a gap.
    let other = util::write_file(
        &dir,
        "other.toml",
        &std::fs::read_to_string(&scene)
            .unwrap()
            .replace("seed = 1", "seed = 2"),
    );
    let tile = |sc: &Path, spec: &str, name: &str| {
        let p = dir.join(name);
        ok(&["render", s(sc), "-q", "--tile", spec, "-o", s(&p)]);
        p
    };
    let t0 = tile(&scene, "0/4", "t0.exr");
    let t1 = tile(&scene, "1/4", "t1.exr");
    let t2 = tile(&scene, "2/4", "t2.exr");
    let t3 = tile(&scene, "3/4", "t3.exr");
    let o3 = tile(&other, "3/4", "other3.exr");
    let c = dir.join("c.exr");
    ok(&[
        "render",
        s(&scene),
        "-q",
        "--crop",
        "30,20,40,30",
        "-o",
        s(&c),
    ]);
    let merge = |tiles: &[&Path]| {
        let mut a = vec!["merge"];
        a.extend(tiles.iter().map(|p| s(p)));
        a.extend(["-o", s(&out)]);
        bad(&a)
    };
    let e = merge(&[&t0, &t1, &t2, &o3]);
    assert!(
        e.contains("not of one render") && e.contains("t0.exr") && e.contains("other3.exr"),
        "{e}"
    );
    assert!(
        e.contains("their seed differs") && e.contains("seed = 2: '"),
        "{e}"
    );
    let e = merge(&[&t0, &t1, &t2, &t3, &c]);
    assert!(
        e.contains("overlapping") && e.contains("c.exr") && e.contains("t0.exr"),
        "{e}"
    );
    let e = merge(&[&t0, &t2, &t3]);
    assert!(
        e.contains("do not cover") && e.contains("missing tiles: 1/4"),
        "{e}"
    );
    // Not an EXR, truncated, not a tile, given twice.
    let png = dir.join("p.png");
    ok(&["render", s(&scene), "-q", "-o", s(&png)]);
    let e = merge(&[&t0, &png]);
    assert!(e.contains("p.png") && e.contains("not an EXR"), "{e}");
    let bytes = std::fs::read(&t1).unwrap();
    let cut = dir.join("cut.exr");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = merge(&[&t0, &cut, &t2, &t3]);
    assert!(e.contains("cut.exr"), "{e}");
    let plain = dir.join("plain.exr");
    ok(&["render", s(&scene), "-q", "-o", s(&plain)]);
    let e = merge(&[&plain]);
    assert!(
        e.contains("plain.exr") && e.contains("not a dofray tile"),
        "{e}"
    );
    let e = merge(&[&t0, &t0]);
    assert!(e.contains("twice"), "{e}");
    assert_eq!(std::fs::read(&out).unwrap(), b"keep", "output overwritten");
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') || n.contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn merge_names_the_setting_that_differs_and_the_scene_hash_last() {
    let dir = util::temp_dir("farm-differs");
    let scene = small_scene(&dir, "");
    let tile = |sc: &Path, spec: &str, name: &str, extra: &[&str]| {
        let p = dir.join(name);
        let mut a = vec!["render", s(sc), "-q", "--tile", spec, "-o", s(&p)];
        a.extend_from_slice(extra);
        ok(&a);
        p
    };
    let t: Vec<PathBuf> = (0..3)
        .map(|i| tile(&scene, &format!("{i}/4"), &format!("t{i}.exr"), &[]))
        .collect();
    let out = dir.join("full.exr");
    let merge = |last: &Path| {
        let mut a = vec!["merge", s(&t[0]), s(&t[1]), s(&t[2]), s(last)];
        a.extend(["-o", s(&out)]);
        bad(&a)
    };
    // A 32-spp tile among 4-spp ones: the message names spp and its values.
    let spp = tile(&scene, "3/4", "spp32.exr", &["--spp", "32"]);
    let e = merge(&spp);
    assert!(e.contains("(their spp differs)"), "{e}");
    assert!(
        e.contains("spp = 4: '") && e.contains("t2.exr") && e.contains("spp = 32: '"),
        "{e}"
    );
    assert!(
        !e.contains("scene_hash"),
        "the recorded setting, not the hash: {e}"
    );
    // Several settings: each is named (max_depth and the lens too).
    let many = tile(
        &scene,
        "3/4",
        "many.exr",
        &["--max-depth", "3", "--f-number", "8"],
    );
    let e = merge(&many);
    for needle in ["max_depth = 3", "f_number = 8", "differ)"] {
        assert!(e.contains(needle), "'{needle}' not in: {e}");
    }
    // What no key records (one more light): the scene hash, last.
    let lamp = "\n[[lights]]\ntype = \"point\"\nposition = [0, 50, 0]\nintensity = 0.01\n";
    let text = std::fs::read_to_string(&scene).unwrap();
    let other = util::write_file(&dir, "other.toml", &format!("{text}{lamp}"));
    let e = merge(&tile(&other, "3/4", "other.exr", &[]));
    assert!(e.contains("their scene_hash differs"), "{e}");
    assert!(!out.exists());
}

#[test]
fn farm_writes_the_slurm_scripts_and_dry_run_prints_the_commands() {
    let dir = util::temp_dir("farm-scripts");
    let scene = small_scene(&dir, "");
    let out = dir.join("run");
    let o = ok(&[
        "farm",
        s(&scene),
        "--tiles",
        "4",
        "--out",
        s(&out),
        "--cpus",
        "2",
        "--partition",
        "gpu",
        "--account",
        "lab",
        "--time",
        "01:00:00",
        "--dofray",
        "/opt/dofray",
    ]);
    assert!(o.contains("4 tasks (1 frames x 4 tiles), 2 CPUs"), "{o}");
    let r = std::fs::read_to_string(out.join("render.sbatch")).unwrap();
    for want in [
        "#SBATCH --array=0-3",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --requeue",
        &format!("#SBATCH --output={}/logs/%A_%a.out", out.display()),
        "#SBATCH --partition=gpu",
        "#SBATCH --account=lab",
        "#SBATCH --time=01:00:00",
        "'/opt/dofray' render",
        "--tile \"$tile/4\"",
        "if [ -e \"$out\" ]",
    ] {
        assert!(r.contains(want), "render.sbatch lacks {want}:\n{r}");
    }
    let mem: u64 = r
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --mem="))
        .and_then(|m| m.strip_suffix('M'))
        .and_then(|m| m.parse().ok())
        .expect("--mem=NM");
    assert!((64..1024).contains(&mem), "{mem} MiB for a 64x48 tile");
    let sub = std::fs::read_to_string(out.join("submit.sh")).unwrap();
    assert!(sub.contains("sbatch --parsable render.sbatch"), "{sub}");
    assert!(
        sub.contains("--dependency=\"$dep\" --kill-on-invalid-dep=yes merge.sbatch"),
        "{sub}"
    );
    let m = std::fs::read_to_string(out.join("merge.sbatch")).unwrap();
    assert!(
        m.contains("'/opt/dofray' merge") && m.contains("merge_%j.out"),
        "{m}"
    );
    for sub in ["logs", "tiles", "frames"] {
        assert!(out.join(sub).is_dir(), "{sub}/");
    }
    // A bigger image asks for more memory.
    let big = util::write_file(
        &dir,
        "big.toml",
        &std::fs::read_to_string(&scene)
            .unwrap()
            .replace("width = 64", "width = 4096")
            .replace("height = 48", "height = 4096"),
    );
    ok(&[
        "farm",
        s(&big),
        "--tiles",
        "4",
        "--out",
        s(&dir.join("big")),
    ]);
    let rb = std::fs::read_to_string(dir.join("big/render.sbatch")).unwrap();
    let mem_big: u64 = rb
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --mem="))
        .and_then(|m| m.strip_suffix('M'))
        .and_then(|m| m.parse().ok())
        .unwrap();
    // 4M pixels / 4 tiles x 80 B x 1.5 = 120 MiB more than the small one.
    assert!(mem_big >= mem + 110, "{mem_big} vs {mem}");

    // --dry-run on an animated scene: the commands (tasks of frames x
    // tiles, then a merge per frame), runnable as they are, and nothing
    // written; each merged frame is the direct render of that frame.
    let anim_dir = dir.join("anim");
    std::fs::create_dir_all(&anim_dir).unwrap();
    let anim = small_scene(&anim_dir, ANIMATION);
    let dry = dir.join("dry");
    let o = ok(&[
        "farm",
        s(&anim),
        "--tiles",
        "4",
        "--out",
        s(&dry),
        "--dry-run",
    ]);
    let lines: Vec<&str> = o.lines().collect();
    assert_eq!(lines.len(), 3 * 4 + 3, "{o}");
    for (t, l) in lines[..12].iter().enumerate() {
        let (f, i) = (t / 4, t % 4);
        assert!(
            l.contains(" render ") && l.contains(&format!("--frame {f} --tile {i}/4")),
            "{l}"
        );
    }
    for (f, l) in lines[12..].iter().enumerate() {
        assert!(
            l.contains(" merge ") && l.contains(&format!("small_{f:04}.exr")),
            "{l}"
        );
    }
    assert!(!dry.exists(), "--dry-run wrote files");
    std::fs::create_dir_all(dry.join("tiles")).unwrap();
    std::fs::create_dir_all(dry.join("frames")).unwrap();
    for l in &lines {
        let st = Command::new("sh").arg("-c").arg(l).status().unwrap();
        assert!(st.success(), "{l}");
    }
    let mut merged_frames = Vec::new();
    for f in 0..3 {
        let direct = dir.join(format!("direct_{f}.exr"));
        ok(&[
            "render",
            s(&anim),
            "-q",
            "--frame",
            &f.to_string(),
            "-o",
            s(&direct),
        ]);
        let m = read_exr_layers(&dry.join(format!("frames/small_{f:04}.exr"))).unwrap();
        assert_same_pixels(
            &m,
            &read_exr_layers(&direct).unwrap(),
            &format!("frame {f}"),
        );
        merged_frames.push(m);
    }
    assert!(merged_frames[0].rgb.pixels != merged_frames[2].rgb.pixels);
    // The merged frames carry the whole frame's identity: a sequence
    // render with --resume counts them complete.
    let pattern = dry.join("frames/small_%04d.exr");
    let o = ok(&[
        "render",
        s(&anim),
        "--frames",
        "0-2",
        "--resume",
        "-o",
        s(&pattern),
    ]);
    assert!(o.contains("0 rendered, 3 complete already"), "{o}");
    let r = ok(&[
        "farm",
        s(&anim),
        "--tiles",
        "4",
        "--out",
        s(&dir.join("animrun")),
    ]);
    assert!(r.contains("12 tasks (3 frames x 4 tiles)"), "{r}");
    let rs = std::fs::read_to_string(dir.join("animrun/render.sbatch")).unwrap();
    assert!(
        rs.contains("#SBATCH --array=0-11") && rs.contains("--frame \"$frame\""),
        "{rs}"
    );
    let e = bad(&[
        "farm",
        s(&anim),
        "--tiles",
        "4",
        "--frames",
        "0-5",
        "--out",
        s(&dry),
    ]);
    assert!(
        e.contains("--frames 0-5") && e.contains("has 3 frames"),
        "{e}"
    );

    // Bad input.
    let e = bad(&["farm", s(&scene), "--tiles", "0", "--out", s(&dry)]);
    assert!(e.contains("--tiles"), "{e}");
    let e = bad(&[
        "farm",
        s(&scene),
        "--tiles",
        "4",
        "--frames",
        "0-5",
        "--out",
        s(&dry),
    ]);
    assert!(
        e.contains("--frames 0-5") && e.contains("frame 0 only"),
        "{e}"
    );
    let e = bad(&[
        "farm",
        s(&scene),
        "--tiles",
        "4",
        "--frames",
        "5-2",
        "--out",
        s(&dry),
    ]);
    assert!(e.contains("--frames"), "{e}");
    let e = bad(&["farm", s(&scene), "--tiles", "5000", "--out", s(&dry)]);
    assert!(e.contains("--tiles 5000"), "{e}");
}

/// A folder of stand-ins for Slurm's commands: `sinfo` prints `sinfo_out`
/// (the format of `tools::farm::partition::SINFO_ARGS`), `sbatch` appends
/// its arguments to `sbatch.log` there and prints a job id.
fn fake_slurm(dir: &Path, sinfo_out: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let bin = dir.join("fake-slurm");
    std::fs::create_dir_all(&bin).unwrap();
    let log = bin.join("sbatch.log");
    for (name, body) in [
        ("sinfo", format!("printf '%s' '{sinfo_out}'")),
        (
            "sbatch",
            format!("echo \"$*\" >> '{}'\necho 42", log.display()),
        ),
    ] {
        let p = util::write_file(&bin, name, &format!("#!/bin/sh\n{body}\n"));
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    bin
}

/// Runs `dofray ARGS` with `path` first on the PATH.
fn run_with_path(path: &Path, args: &[&str]) -> std::process::Output {
    let old = std::env::var("PATH").unwrap_or_default();
    util::bin()
        .args(args)
        .env("PATH", format!("{}:{old}", path.display()))
        .output()
        .unwrap()
}

#[test]
fn farm_fits_its_default_cpus_to_the_partition_and_refuses_what_no_node_has() {
    let dir = util::temp_dir("farm-fit");
    let scene = small_scene(&dir, "");
    // One 2-CPU node of 1800 MiB, a day's time limit (sinfo's formats).
    let bin = fake_slurm(&dir, "ci*|n1|2|1800|1-00:00:00\n");
    let log = bin.join("sbatch.log");
    let out = dir.join("run");
    let farm = |extra: &[&str]| {
        let mut a = vec!["farm", s(&scene), "--tiles", "2", "--out", s(&out)];
        a.extend_from_slice(extra);
        run_with_path(&bin, &a)
    };
    // The default --cpus 4: fitted to 2, said in one line, submitted.
    let o = farm(&["--submit"]);
    let (so, se) = (util::stdout(&o), util::stderr(&o));
    assert!(o.status.success(), "{se}");
    assert!(
        se.contains("--cpus: 2 per task, the most a node of partition 'ci' has"),
        "{se}"
    );
    assert!(so.contains("2 tasks (1 frames x 2 tiles), 2 CPUs"), "{so}");
    assert!(
        so.contains("render 42") && so.contains("merge 0 42"),
        "{so}"
    );
    let r = std::fs::read_to_string(out.join("render.sbatch")).unwrap();
    assert!(r.contains("#SBATCH --cpus-per-task=2\n"), "{r}");
    assert!(r.contains("SLURM_CPUS_PER_TASK:-2"), "{r}");
    let submitted = std::fs::read_to_string(&log).unwrap();
    assert_eq!(submitted.lines().count(), 2, "{submitted}");
    std::fs::remove_dir_all(&out).unwrap();

    // What no node offers: refused before anything is written or submitted.
    for (extra, wants) in [
        (
            &["--cpus", "64"][..],
            &["--cpus 64: the largest node of partition 'ci' has 2 CPUs"][..],
        ),
        (
            &["--mem", "4000"],
            &["--mem 4000 MiB is more than the largest node of partition 'ci' has, 1800 MiB"],
        ),
        (
            &["--time", "2-00:00:00"],
            &["--time 2-00:00:00: the time limit of partition 'ci' is 1-00:00:00"],
        ),
        (
            &["--partition", "gpu"],
            &["partition 'gpu'", "sinfo lists: ci"],
        ),
    ] {
        let mut a = extra.to_vec();
        a.push("--submit");
        let o = farm(&a);
        let e = util::stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
        for w in wants {
            assert!(
                e.contains(w) && e.contains("nothing submitted"),
                "{extra:?}: {e}"
            );
        }
        assert!(!out.exists(), "{extra:?}: scripts written");
    }
    assert_eq!(
        std::fs::read_to_string(&log).unwrap(),
        submitted,
        "sbatch ran"
    );
    let e = bad(&["farm", s(&scene), "--out", s(&out), "--time", "2h"]);
    assert!(e.contains("--time '2h'") && e.contains("HH:MM:SS"), "{e}");

    // Without --submit an explicit --cpus 64 is written as asked, with a
    // warning; a dry run reports and keeps its commands (--threads 4).
    let o = farm(&["--cpus", "64"]);
    assert!(o.status.success());
    assert!(
        util::stderr(&o).contains("warning: --cpus 64"),
        "{}",
        util::stderr(&o)
    );
    let r = std::fs::read_to_string(out.join("render.sbatch")).unwrap();
    assert!(r.contains("#SBATCH --cpus-per-task=64\n"), "{r}");
    let o = farm(&["--dry-run"]);
    let (so, se) = (util::stdout(&o), util::stderr(&o));
    assert!(o.status.success(), "{se}");
    assert!(
        se.contains("slurm: partition 'ci' (default): 1 node(s), the largest 2 CPUs and 1800 MiB, time limit 1-00:00:00"),
        "{se}"
    );
    assert!(se.contains("with --submit, --cpus: 2"), "{se}");
    assert_eq!(
        so.lines().filter(|l| l.contains("--threads 4 ")).count(),
        2,
        "{so}"
    );

    // No sinfo (not a Slurm machine): the scripts as before, nothing said.
    let empty = dir.join("no-slurm");
    std::fs::create_dir_all(&empty).unwrap();
    let o = util::bin()
        .args([
            "farm",
            s(&scene),
            "--tiles",
            "2",
            "--out",
            s(&dir.join("plain")),
            "--dry-run",
        ])
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", util::stderr(&o));
    assert_eq!(util::stderr(&o), "");
    assert_eq!(
        util::stdout(&o)
            .lines()
            .filter(|l| l.contains("--threads 4 "))
            .count(),
        2
    );
}

// ---------------------------------------------------------------------------
// A real Slurm cluster
// ---------------------------------------------------------------------------

/// The Slurm tests are `#[ignore]`d in a plain `cargo test`; `.ci/run`
/// starts a one-node cluster, sets `DOFRAY_TEST_SLURM=1` and runs them
/// with `--ignored`. Without it they fail, never skip.
fn needs_slurm() {
    assert_eq!(
        std::env::var("DOFRAY_TEST_SLURM").as_deref(),
        Ok("1"),
        "this test needs a Slurm cluster: run it as .ci/run does (.ci/slurm-up.sh, DOFRAY_TEST_SLURM=1)"
    );
}

fn slurm(cmd: &str, args: &[&str]) -> String {
    let o = Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("DOFRAY_TEST_SLURM=1 but {cmd} cannot run: {e}"));
    assert!(
        o.status.success(),
        "{cmd} {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Waits until none of `jobs` is in squeue (or `limit` passes: a failure).
fn wait_for(jobs: &[String], limit: Duration) -> Duration {
    let start = Instant::now();
    loop {
        let q = slurm("squeue", &["-h", "-o", "%i %T", "-j", &jobs.join(",")]);
        if q.trim().is_empty() {
            return start.elapsed();
        }
        assert!(
            start.elapsed() < limit,
            "jobs still queued after {limit:?}:\n{q}"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Job ids from `dofray farm --submit`'s `render ID` / `merge F ID` lines.
fn job_ids(out: &str) -> (String, Vec<String>) {
    let render = out
        .lines()
        .find_map(|l| l.strip_prefix("render "))
        .expect("render JOBID")
        .trim()
        .to_string();
    let merges = out
        .lines()
        .filter_map(|l| l.strip_prefix("merge "))
        .map(|l| l.split_whitespace().nth(1).unwrap().to_string())
        .collect();
    (render, merges)
}

#[test]
#[ignore = "needs a Slurm cluster: .ci/run starts one (.ci/slurm-up.sh) and runs this with --ignored (DOFRAY_TEST_SLURM=1)"]
fn on_a_slurm_cluster_frames_merge_exactly_and_resubmission_completes_a_cancelled_set() {
    needs_slurm();
    let info = slurm("sinfo", &["-h", "-o", "%T"]);
    assert!(
        info.lines()
            .any(|l| l.starts_with("idle") || l.starts_with("mixed")),
        "DOFRAY_TEST_SLURM=1 but no Slurm node is up: {info}"
    );
    let dir = util::temp_dir("farm-slurm");
    // Many samples: a tile renders for seconds, long enough to cancel.
    let scene = small_scene(&dir, ANIMATION);
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace("spp = 4\n", "spp = 1536\n");
    std::fs::write(&scene, text).unwrap();
    let frames: Vec<u32> = vec![0, 1, 2];
    let frames_flag = format!("{}-{}", frames[0], frames[frames.len() - 1]);
    let direct: Vec<OutputImage> = frames
        .iter()
        .map(|&f| {
            let p = dir.join(format!("direct_{f}.exr"));
            ok(&[
                "render",
                s(&scene),
                "-q",
                "--frame",
                &f.to_string(),
                "-o",
                s(&p),
            ]);
            read_exr_layers(&p).unwrap()
        })
        .collect();
    let check_frames = |out: &Path| {
        for (k, &f) in frames.iter().enumerate() {
            let p = out.join(format!("frames/small_{f:04}.exr"));
            let m = read_exr_layers(&p).unwrap_or_else(|e| panic!("frame {f}: {e}"));
            assert_same_pixels(&m, &direct[k], &format!("Slurm frame {f}"));
        }
        let tmp: Vec<_> = ["tiles", "frames"]
            .iter()
            .flat_map(|d| std::fs::read_dir(out.join(d)).unwrap())
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !n.ends_with(".exr") || n.starts_with('.'))
            .collect();
        assert!(tmp.is_empty(), "partial or temporary files: {tmp:?}");
    };

    // 1. A whole run.
    let out = dir.join("run");
    let t0 = Instant::now();
    let o = ok(&[
        "farm",
        s(&scene),
        "--frames",
        &frames_flag,
        "--tiles",
        "4",
        "--cpus",
        "1",
        "--out",
        s(&out),
        "--submit",
    ]);
    let (render, merges) = job_ids(&o);
    assert_eq!(merges.len(), frames.len(), "{o}");
    let mut all = merges.clone();
    all.push(render.clone());
    wait_for(&all, Duration::from_secs(300));
    eprintln!(
        "slurm: {} tasks + {} merges done in {:.1} s",
        frames.len() * 4,
        merges.len(),
        t0.elapsed().as_secs_f64()
    );
    check_frames(&out);

    // 2. Cancel one array element while it renders, then resubmit the
    // same script: the set completes, nothing partial is left.
    let out2 = dir.join("run2");
    let o = ok(&[
        "farm",
        s(&scene),
        "--frames",
        &frames_flag,
        "--tiles",
        "4",
        "--cpus",
        "1",
        "--out",
        s(&out2),
        "--submit",
    ]);
    let (render2, merges2) = job_ids(&o);
    let victim = format!("{render2}_1");
    let start = Instant::now();
    loop {
        let st = slurm("squeue", &["-h", "-o", "%T", "-j", &victim]);
        if st.trim() == "RUNNING" {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120) && !st.trim().is_empty(),
            "{victim} never ran: '{st}'"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    slurm("scancel", &[&victim]);
    let mut all = merges2.clone();
    all.push(render2.clone());
    wait_for(&all, Duration::from_secs(300));
    let state = slurm("scontrol", &["show", "job", &victim]);
    assert!(
        state.contains("JobState=CANCELLED"),
        "{victim} was not cancelled mid-run (the tile renders for seconds):\n{state}"
    );
    let tile_path = |i: u32| out2.join(format!("tiles/small_0000.tile_{i:02}-of-04.exr"));
    assert!(!tile_path(1).exists(), "the cancelled task left its tile");
    // The merge of that frame never ran (its dependency failed) and was
    // removed; merging by hand says which tile is missing.
    assert!(!out2.join("frames/small_0000.exr").exists());
    let e = bad(&[
        "merge",
        s(&tile_path(0)),
        s(&tile_path(2)),
        s(&tile_path(3)),
        "-o",
        s(&out2.join("frames/small_0000.exr")),
    ]);
    assert!(e.contains("missing tiles: 1/4"), "{e}");
    let before: Vec<Option<Vec<u8>>> = (0..4)
        .map(|i| std::fs::read(out2.join(format!("tiles/small_0000.tile_{i:02}-of-04.exr"))).ok())
        .collect();
    let t1 = Instant::now();
    let o = slurm("bash", &[s(&out2.join("submit.sh"))]);
    let (render3, merges3) = job_ids(&o);
    let mut all = merges3.clone();
    all.push(render3);
    wait_for(&all, Duration::from_secs(300));
    eprintln!(
        "slurm: resubmission done in {:.1} s",
        t1.elapsed().as_secs_f64()
    );
    check_frames(&out2);
    // Tiles done the first time were skipped, not rendered again.
    for (i, b) in before.iter().enumerate() {
        if let Some(b) = b {
            let now = std::fs::read(out2.join(format!("tiles/small_0000.tile_{i:02}-of-04.exr")))
                .unwrap();
            assert_eq!(&now, b, "tile {i} changed");
        }
    }
}

#[test]
#[ignore = "needs a Slurm cluster: .ci/run starts one (.ci/slurm-up.sh) and runs this with --ignored (DOFRAY_TEST_SLURM=1)"]
fn on_a_slurm_cluster_the_default_cpus_fit_the_node_and_too_many_are_refused() {
    needs_slurm();
    // The default partition's largest node (one node in CI: nproc CPUs).
    let nodes = slurm("sinfo", &["-h", "-N", "-o", "%P %c"]);
    let (part, node_cpus) = nodes
        .lines()
        .filter_map(|l| l.split_once(' '))
        .filter_map(|(p, c)| Some((p.strip_suffix('*')?, c.trim().parse::<u32>().ok()?)))
        .max_by_key(|&(_, c)| c)
        .expect("a node of the default partition");
    let dir = util::temp_dir("farm-slurm-fit");
    let scene = small_scene(&dir, "");
    let out = dir.join("run");
    let o = util::run(&[
        "farm",
        s(&scene),
        "--tiles",
        "2",
        "--out",
        s(&out),
        "--submit",
    ]);
    let (so, se) = (util::stdout(&o), util::stderr(&o));
    assert!(o.status.success(), "{se}");
    let fitted = node_cpus.min(4);
    if node_cpus < 4 {
        assert!(
            se.contains(&format!(
                "--cpus: {node_cpus} per task, the most a node of partition '{part}' has"
            )),
            "{se}"
        );
    }
    let r = std::fs::read_to_string(out.join("render.sbatch")).unwrap();
    assert!(
        r.contains(&format!("#SBATCH --cpus-per-task={fitted}\n")),
        "{r}"
    );
    // The jobs start and finish (unfitted, they would pend forever with
    // Reason=PartitionConfig), and the frame is the direct render's.
    let (render, merges) = job_ids(&so);
    let mut all = merges;
    all.push(render);
    let took = wait_for(&all, Duration::from_secs(180));
    eprintln!(
        "slurm: fitted to {fitted} CPUs, done in {:.1} s",
        took.as_secs_f64()
    );
    let direct = dir.join("direct.exr");
    ok(&["render", s(&scene), "-q", "-o", s(&direct)]);
    assert_same_pixels(
        &read_exr_layers(&out.join("frames/small_0000.exr")).unwrap(),
        &read_exr_layers(&direct).unwrap(),
        "fitted run",
    );
    // More CPUs than the node has: refused, naming the limit, before
    // anything is written or submitted.
    let ask = 64.max(node_cpus + 1).to_string();
    let out2 = dir.join("run2");
    let e = bad(&[
        "farm",
        s(&scene),
        "--tiles",
        "2",
        "--out",
        s(&out2),
        "--cpus",
        &ask,
        "--submit",
    ]);
    assert!(
        e.contains(&format!(
            "--cpus {ask}: the largest node of partition '{part}' has {node_cpus} CPUs"
        )),
        "{e}"
    );
    assert!(!out2.exists(), "scripts written for a refused run");
}
