//! End-to-end tests: the real binary on the demo, a small scene, and a
//! table of bad scene files.

use crate::util;

use std::path::Path;

const SMALL: &str = r#"
[film]
width = 32
height = 24
[render]
spp = 4
[camera]
position = [0, 1, 4]
look_at = [0, 0.5, 0]
fov = 40
[camera.lens]
aperture_radius = 0.05
focus_distance = 4
[materials.m]
type = "diffuse"
albedo = [0.7, 0.5, 0.3]
[[shapes]]
type = "sphere"
center = [0, 0.5, 0]
radius = 0.5
material = "m"
[[lights]]
type = "point"
position = [1, 3, 2]
intensity = 20
"#;

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG", "{} is not a PNG", path.display());
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h)
}

#[test]
fn renders_the_demo() {
    let d = util::temp_dir("cli-demo");
    let out = d.join("demo.png");
    let r = util::bin()
        .args([
            "render", "--demo", "--width", "48", "--height", "27", "--spp", "2", "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", util::stderr(&r));
    assert_eq!(png_size(&out), (48, 27));
    let stdout = util::stdout(&r);
    assert!(stdout.contains("rays/s"), "final line with speed: {stdout}");
}

#[test]
fn renders_a_scene_file_to_every_format_and_check_summarizes_it() {
    let d = util::temp_dir("cli-small");
    let scene = d.join("small.toml");
    std::fs::write(&scene, SMALL).unwrap();
    for ext in ["png", "exr", "pfm"] {
        let out = d.join(format!("out.{ext}"));
        let r = util::bin()
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(&out)
            .arg("--quiet")
            .output()
            .unwrap();
        assert!(r.status.success(), "{ext}: {}", util::stderr(&r));
        assert!(r.stdout.is_empty(), "--quiet prints nothing");
        let img = dofray::io::image::load_image(&out).unwrap();
        assert_eq!((img.width, img.height), (32, 24));
    }
    let r = util::bin().arg("check").arg(&scene).output().unwrap();
    assert!(r.status.success());
    let s = util::stdout(&r);
    assert!(
        s.contains("OK") && s.contains("32x24") && s.contains("1 shapes"),
        "{s}"
    );
}

#[test]
fn flags_override_the_file() {
    let d = util::temp_dir("cli-override");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SMALL).unwrap();
    let out = d.join("o.png");
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .args([
            "--width",
            "20",
            "--height",
            "10",
            "--spp",
            "1",
            "--seed",
            "3",
            "--threads",
            "1",
        ])
        .args(["--aperture-radius", "0.2", "--focus-distance", "2.5", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", util::stderr(&r));
    assert_eq!(png_size(&out), (20, 10));
    // A bad flag value is reported as coming from the command line.
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .args(["--spp", "0", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let e = util::stderr(&r);
    assert!(e.contains("render.spp") && e.contains("--spp"), "{e}");
}

#[test]
fn same_seed_same_image_whatever_the_threads() {
    let d = util::temp_dir("cli-det");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SMALL).unwrap();
    let mut outs = Vec::new();
    for t in ["1", "2"] {
        let out = d.join(format!("t{t}.pfm"));
        let r = util::bin()
            .arg("render")
            .arg(&scene)
            .args(["--threads", t, "--quiet", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success());
        outs.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(outs[0], outs[1]);
}

/// Each bad scene: (name, file text, fragments the message must contain).
const BAD: &[(&str, &str, &[&str])] = &[
    ("syntax", "[film\nwidth = 3\n", &["bad.toml:1:", "invalid"]),
    (
        "unknown key",
        "[film]\nwidht = 3\n",
        &[
            "bad.toml:2:1",
            "unknown key 'widht' (did you mean 'width'?)",
        ],
    ),
    (
        "unknown top table",
        "[flim]\nwidth = 3\n",
        &["bad.toml:1:", "unknown key 'flim' (did you mean 'film'?)"],
    ),
    (
        "key of other type",
        "[materials.m]\ntype = 'diffuse'\nior = 1.5\n",
        &["bad.toml:3:1", "materials.m.ior", "diffuse"],
    ),
    (
        "unknown material",
        "[[shapes]]\ntype = 'sphere'\nradius = 1\nmaterial = 'nope'\n",
        &[
            "bad.toml:4:",
            "shapes[0].material",
            "unknown material 'nope'",
        ],
    ),
    (
        "unknown texture",
        "[materials.m]\ntype = 'diffuse'\nalbedo = 'wood'\n",
        &[
            "bad.toml:3:",
            "materials.m.albedo",
            "unknown texture 'wood'",
        ],
    ),
    (
        "negative radius",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'sphere'\nradius = -1\nmaterial = 'm'\n",
        &["bad.toml:5:", "shapes[0].radius", "greater than 0"],
    ),
    (
        "nan",
        "[camera]\nfov = nan\n",
        &["bad.toml:2:", "camera.fov", "finite"],
    ),
    (
        "infinite",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'sphere'\nradius = inf\nmaterial = 'm'\n",
        &["bad.toml:5:", "shapes[0].radius", "finite"],
    ),
    (
        "negative aperture",
        "[camera.lens]\nmodel = 'thin'\naperture_radius = -0.1\n",
        &["bad.toml:3:", "camera.lens.aperture_radius", "negative"],
    ),
    (
        "zero focus",
        "[camera.lens]\naperture_radius = 0.1\nfocus_distance = 0\n",
        &[
            "bad.toml:3:",
            "camera.lens.focus_distance",
            "greater than 0",
        ],
    ),
    (
        "fov 180",
        "[camera]\nfov = 180\n",
        &["bad.toml:2:", "camera.fov", "between 0 and 180"],
    ),
    (
        "fov 0",
        "[camera]\nfov = 0\n",
        &["bad.toml:2:", "camera.fov"],
    ),
    (
        "spp 0",
        "[render]\nspp = 0\n",
        &["bad.toml:2:", "render.spp"],
    ),
    (
        "width 0",
        "[film]\nwidth = 0\n",
        &["bad.toml:2:", "film.width"],
    ),
    (
        "absurd size",
        "[film]\nwidth = 30000\nheight = 30000\n",
        &["bad.toml:2:", "film.width", "larger than the limit"],
    ),
    (
        "wrong type",
        "[film]\nwidth = 'big'\n",
        &[
            "bad.toml:2:",
            "film.width",
            "expected an integer, found the string \"big\"",
        ],
    ),
    (
        "missing mesh",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'mesh'\nfile = 'missing.obj'\nmaterial = 'm'\n",
        &["bad.toml:5:", "shapes[0].file", "missing.obj"],
    ),
    (
        "corrupt mesh",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'mesh'\nfile = 'corrupt.ply'\nmaterial = 'm'\n",
        &["bad.toml:5:", "shapes[0].file", "corrupt.ply"],
    ),
    (
        "missing image",
        "[textures.t]\ntype = 'image'\nfile = 'nope.png'\n",
        &["bad.toml:3:", "textures.t.file", "nope.png"],
    ),
    (
        "corrupt image",
        "[textures.t]\ntype = 'image'\nfile = 'corrupt.png'\n",
        &["bad.toml:3:", "textures.t.file", "corrupt.png"],
    ),
    (
        "look_at = position",
        "[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, 0]\n",
        &["bad.toml:3:", "camera.look_at"],
    ),
    (
        "index out of range",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'mesh'\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,1,3]]\nmaterial = 'm'\n",
        &["bad.toml:6:", "shapes[0].indices[0]", "out of range"],
    ),
    (
        "extra coordinate",
        "[camera]\nposition = [0, 1, 6, 5]\n",
        &[
            "bad.toml:2:",
            "camera.position",
            "expected an array of 3 numbers, found 4 values",
        ],
    ),
    (
        "extra index",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'mesh'\npositions = [[0,0,0],[1,0,0],[0,1,0]]\nindices = [[0,1,2,0]]\nmaterial = 'm'\n",
        &["bad.toml:6:", "shapes[0].indices", "found 4 values"],
    ),
    (
        "colour of two components",
        "[materials.m]\ntype = 'emissive'\nradiance = [1, 1]\n",
        &["bad.toml:3:", "materials.m.radiance", "expected a colour"],
    ),
    (
        "fractional blades",
        "[camera.lens]\naperture_radius = 0.1\naperture = { blades = 6.5 }\n",
        &[
            "bad.toml:3:",
            "camera.lens.aperture",
            "blades = N (an integer)",
        ],
    ),
    (
        "albedo above 1",
        "[materials.m]\ntype = 'diffuse'\nalbedo = [0.5, 1.5, 0.5]\n",
        &["bad.toml:3:", "materials.m.albedo", "at most 1"],
    ),
    (
        "mirror reflectance above 1",
        "[materials.m]\ntype = 'mirror'\nreflectance = 2\n",
        &["bad.toml:3:", "materials.m.reflectance", "at most 1"],
    ),
    (
        "duplicate shape name",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\nname = 'b'\ntype = 'sphere'\nradius = 1\nmaterial = 'm'\n[[shapes]]\nname = 'b'\ntype = 'sphere'\nradius = 1\nmaterial = 'm'\n",
        &[
            "bad.toml:9:",
            "shapes[1].name",
            "already the name of shapes[0]",
        ],
    ),
    (
        "empty shape name",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\nname = ''\ntype = 'sphere'\nradius = 1\nmaterial = 'm'\n",
        &["bad.toml:4:", "shapes[0].name", "must not be empty"],
    ),
    (
        "geometry beyond f32 range",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'sphere'\ncenter = [0, 0, -2e20]\nradius = 1e20\nmaterial = 'm'\n",
        &["bad.toml:3:", "shapes[0]", "limited to"],
    ),
    (
        "mesh beyond f32 range",
        "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'mesh'\npositions = [[0,0,0],[1e20,0,0],[0,1e20,0]]\nindices = [[0,1,2]]\nmaterial = 'm'\n",
        &["bad.toml:3:", "shapes[0]", "limited to"],
    ),
    (
        "f-number giving an infinite aperture",
        "[camera.lens]\nfocal_length_mm = 50\nf_number = 1e-45\n",
        &["bad.toml:3:", "camera.lens.f_number", "aperture radius"],
    ),
    (
        "focal length giving no field of view",
        "[camera.lens]\nfocal_length_mm = 1e30\n",
        &[
            "bad.toml:2:",
            "camera.lens.focal_length_mm",
            "field of view",
        ],
    ),
    (
        "zero up vector",
        "[camera]\nup = [0, 0, 0]\n",
        &["bad.toml:2:", "camera.up", "non-zero"],
    ),
    (
        "absurd image-plane grid",
        "[camera.lens]\nmodel = 'image-plane'\naperture_pixels = 1e9\nfocus_distance = 2\n",
        &["bad.toml:3:", "camera.lens.aperture_pixels", "at most"],
    ),
    (
        "image plane beyond the default focus",
        "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 4.5]\n[camera.lens]\nmodel = 'image-plane'\naperture_pixels = 4\nimage_plane_distance = 1\n",
        &[
            "bad.toml:7:",
            "camera.lens.image_plane_distance",
            "depth of camera.look_at",
        ],
    ),
    (
        "image plane beyond the given focus",
        "[camera.lens]\nmodel = 'image-plane'\naperture_pixels = 4\nfocus_distance = 0.5\n",
        &[
            "bad.toml:4:",
            "camera.lens.focus_distance",
            "beyond the image plane",
        ],
    ),
    (
        "absurd lens shift",
        "[camera.lens]\naperture_radius = 0.1\nshift_mm = [1e30, 0]\n",
        &["bad.toml:3:", "camera.lens.shift_mm[0]", "within"],
    ),
    (
        "fov that rounds to 180",
        "[camera]\nfov = 179.9999999\n",
        &["bad.toml:2:", "camera.fov", "179.9999999"],
    ),
    (
        "non-finite texture pixels",
        "[textures.t]\ntype = 'image'\nfile = 'nan.pfm'\n",
        &[
            "bad.toml:3:",
            "textures.t.file",
            "nan.pfm",
            "pixel (0, 0)",
            "finite",
        ],
    ),
];

#[test]
fn bad_scenes_fail_cleanly_and_leave_output_untouched() {
    let d = util::temp_dir("cli-bad");
    std::fs::write(d.join("corrupt.ply"), b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nend_header\n\x01\x02").unwrap();
    std::fs::write(d.join("corrupt.png"), b"\x89PNG\r\n\x1a\nthis is not a png").unwrap();
    let mut pfm = b"PF\n1 1\n-1.0\n".to_vec();
    for v in [f32::NAN, 0.5, 0.5] {
        pfm.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(d.join("nan.pfm"), pfm).unwrap();
    let out = d.join("keep.png");
    std::fs::write(&out, b"precious").unwrap();
    for (name, text, fragments) in BAD {
        let scene = d.join("bad.toml");
        std::fs::write(&scene, text).unwrap();
        for cmd in ["render", "check"] {
            let mut c = util::bin();
            c.arg(cmd).arg(&scene);
            if cmd == "render" {
                c.arg("-o").arg(&out);
            }
            let r = c.output().unwrap();
            let err = util::stderr(&r);
            assert_eq!(
                r.status.code(),
                Some(2),
                "{name} ({cmd}): exit code; stderr: {err}"
            );
            assert!(!err.contains("panicked"), "{name}: panic: {err}");
            for f in *fragments {
                assert!(
                    err.contains(f),
                    "{name} ({cmd}): message lacks '{f}':\n{err}"
                );
            }
        }
        assert_eq!(
            std::fs::read(&out).unwrap(),
            b"precious",
            "{name}: output touched"
        );
    }
}

#[test]
fn bad_output_paths_are_refused_before_rendering() {
    let d = util::temp_dir("cli-badout");
    let scene = d.join("s.toml");
    std::fs::write(&scene, SMALL).unwrap();
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(d.join("x.jpg"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("x.jpg"));
    // A missing folder is created (tests/e2e/outputs_cli.rs); one that
    // cannot be, a file in the way, is refused.
    std::fs::write(d.join("afile"), b"x").unwrap();
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(d.join("afile/dir/x.png"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("is a file, not a folder"));
    let r = util::bin()
        .arg("render")
        .arg(d.join("missing.toml"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("missing.toml"));
    // An output that is a folder, and an AOV sidecar that is one: refused
    // before rendering, and the main image is not written either.
    std::fs::create_dir_all(d.join("folder.png")).unwrap();
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(d.join("folder.png"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("is a folder"));
    std::fs::create_dir_all(d.join("side.aovs.exr")).unwrap();
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(d.join("side.png"))
        .args(["--aov", "depth"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let err = util::stderr(&r);
    assert!(
        err.contains("side.aovs.exr") && err.contains("is a folder"),
        "{err}"
    );
    assert!(!d.join("side.png").exists());
    let r = util::bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(d.join("aov.png"))
        .args(["--aov", "depth,,coc"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(util::stderr(&r).contains("empty item"));
    assert!(!d.join("aov.png").exists());
}

#[test]
fn help_for_every_subcommand() {
    for sub in [&["--help"][..], &["render", "--help"], &["check", "--help"]] {
        let r = util::bin().args(sub).output().unwrap();
        assert!(r.status.success());
        assert!(util::stdout(&r).contains("Usage"));
    }
}

#[test]
fn an_empty_scene_renders_black_with_a_warning() {
    let d = util::temp_dir("cli-empty");
    let scene = d.join("empty.toml");
    std::fs::write(&scene, "").unwrap();
    let out = d.join("empty.png");
    let r = util::bin()
        .args([
            "render", "--width", "8", "--height", "6", "--spp", "1", "-o",
        ])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert_eq!(png_size(&out), (8, 6));
    assert!(err.contains("warning: the scene has no shapes"), "{err}");
    assert!(err.contains("warning: the scene has no lights"), "{err}");
    // `check` says it too; `--quiet` silences the render's warnings.
    let r = util::bin().arg("check").arg(&scene).output().unwrap();
    assert!(r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("warning: the scene has no lights"));
    let r = util::bin()
        .args([
            "render", "-q", "--width", "8", "--height", "6", "--spp", "1", "-o",
        ])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    assert!(r.status.success());
    assert_eq!(String::from_utf8_lossy(&r.stderr), "");
}
