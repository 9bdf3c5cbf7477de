//! Finished images through the real binary: exposure and tone curves of
//! PNG outputs, Ctrl-C that writes the image so far as `NAME.partial.EXT`
//! (exit 130), `--resume` bit-identical to an uninterrupted render, and
//! the default output path.

use crate::util;

use dofray::io::image::load_image;
use dofray::io::image::srgb::encode_srgb8;
use std::io::BufRead;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

/// The PNG text chunk `key` (written with `:` or as `.`).
fn png_text(path: &Path, key: &str) -> Option<String> {
    let bytes = std::fs::read(path).unwrap();
    let reader = png::Decoder::new(std::io::Cursor::new(&bytes[..]))
        .read_info()
        .unwrap();
    let info = reader.info();
    let alt = key.replace(':', ".");
    info.uncompressed_latin1_text
        .iter()
        .map(|t| (t.keyword.clone(), t.text.clone()))
        .chain(
            info.utf8_text
                .iter()
                .map(|t| (t.keyword.clone(), t.get_text().unwrap())),
        )
        .find(|(k, _)| *k == key || *k == alt)
        .map(|(_, v)| v)
}

/// The 8-bit codes of a PNG (decoded to linear and re-encoded: exact for
/// every code).
fn png_codes(path: &Path) -> Vec<u8> {
    load_image(path)
        .unwrap()
        .pixels
        .iter()
        .flat_map(|p| [encode_srgb8(p.x), encode_srgb8(p.y), encode_srgb8(p.z)])
        .collect()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{:?}\n{}{}",
        o.status,
        util::stdout(o),
        util::stderr(o)
    );
}

const SMALL: [&str; 6] = ["--demo", "--width", "64", "--height", "36", "--spp"];

#[test]
fn clip_is_the_plain_srgb_encoding_and_exposure_scales_linear_values() {
    let d = util::temp_dir("finish-clip");
    let pfm = d.join("a.pfm");
    let mut args: Vec<&str> = SMALL.to_vec();
    args.push("4");
    let with = |extra: &[&str], out: &Path| {
        let mut a = args.clone();
        a.extend_from_slice(extra);
        let out = out.to_str().unwrap().to_string();
        let mut full = vec!["render"];
        full.extend(a);
        full.extend(["-q", "-o", &out]);
        util::run(&full)
    };
    ok(&with(&["--tonemap", "agx", "--exposure", "3"], &pfm));
    let linear = load_image(&pfm).unwrap().pixels;
    // PFM stays linear whatever the view: same bytes as without flags.
    let pfm0 = d.join("b.pfm");
    ok(&with(&[], &pfm0));
    assert_eq!(std::fs::read(&pfm).unwrap(), std::fs::read(&pfm0).unwrap());

    // clip at 0 EV is what dofray wrote before tone curves: each linear
    // value clamped and sRGB-encoded.
    let clip = d.join("clip.png");
    ok(&with(&["--tonemap", "clip"], &clip));
    let want: Vec<u8> = linear
        .iter()
        .flat_map(|p| [encode_srgb8(p.x), encode_srgb8(p.y), encode_srgb8(p.z)])
        .collect();
    assert_eq!(png_codes(&clip), want);
    assert_eq!(png_text(&clip, "dofray:tonemap").as_deref(), Some("clip"));
    assert_eq!(png_text(&clip, "dofray:exposure_ev").as_deref(), Some("0"));

    // +1 EV doubles the linear values.
    let ev1 = d.join("ev1.png");
    ok(&with(&["--tonemap", "clip", "--exposure", "1"], &ev1));
    let want2: Vec<u8> = linear
        .iter()
        .flat_map(|p| {
            let p = *p * 2.0;
            [encode_srgb8(p.x), encode_srgb8(p.y), encode_srgb8(p.z)]
        })
        .collect();
    assert_eq!(png_codes(&ev1), want2);

    // The default is agx, recorded in the file; it differs from clip where
    // the demo is bright.
    let def = d.join("def.png");
    ok(&with(&[], &def));
    assert_eq!(png_text(&def, "dofray:tonemap").as_deref(), Some("agx"));
    assert_ne!(png_codes(&def), want);

    // From the file too, and a bad name is an error naming the key.
    let scene = util::write_file(
        &d,
        "s.toml",
        "[film]\nwidth = 8\nheight = 8\ntonemap = \"filmic\"\nexposure_ev = -1.5\n[render]\nspp = 1\n",
    );
    let out = d.join("s.png");
    ok(&util::run(&[
        "render",
        scene.to_str().unwrap(),
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert_eq!(png_text(&out, "dofray:tonemap").as_deref(), Some("filmic"));
    assert_eq!(
        png_text(&out, "dofray:exposure_ev").as_deref(),
        Some("-1.5")
    );
    let bad = util::run(&["render", scene.to_str().unwrap(), "--tonemap", "aces"]);
    assert_eq!(bad.status.code(), Some(2));
    let e = util::stderr(&bad);
    assert!(e.contains("film.tonemap") && e.contains("--tonemap"), "{e}");
    assert!(e.contains("clip, filmic, agx"), "{e}");
}

/// A render long enough to interrupt (a few seconds at least), to `out`.
fn long_render(out: &Path, extra: &[&str]) -> Child {
    util::bin()
        .args([
            "render", "--demo", "--width", "96", "--height", "54", "--spp", "4096",
        ])
        .args(extra)
        .args(["-o", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn sigint(child: &Child) {
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// A pseudo-random delay in `[lo, lo + span)` ms (from the clock).
fn random_ms(lo: u64, span: u64) -> Duration {
    let nanos = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64;
    Duration::from_millis(lo + nanos % span)
}

#[test]
fn ctrl_c_writes_the_image_so_far_and_resume_matches_an_uninterrupted_render() {
    let d = util::temp_dir("finish-interrupt");
    for sampler in ["sobol", "independent"] {
        let out = d.join(format!("{sampler}.png"));
        let partial = d.join(format!("{sampler}.partial.png"));
        let resume_file = d.join(format!("{sampler}.png.dofray-resume"));
        let child = long_render(&out, &["--sampler", sampler]);
        let t = Instant::now();
        std::thread::sleep(random_ms(400, 1200));
        sigint(&child);
        let o = child.wait_with_output().unwrap();
        let e = util::stderr(&o);
        assert_eq!(o.status.code(), Some(130), "{e}");
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "stopped after the pass in flight"
        );
        assert!(e.contains("interrupted"), "{e}");
        assert!(e.contains("--resume"), "{e}");
        assert!(resume_file.is_file());
        // The image so far is beside the output, never under its name.
        assert!(
            !out.exists(),
            "an interrupted render left {}",
            out.display()
        );
        assert!(e.contains(&partial.display().to_string()), "{e}");
        let spp: u32 = png_text(&partial, "dofray:spp").unwrap().parse().unwrap();
        assert!((1..4096).contains(&spp), "{spp}");
        assert!(png_text(&partial, "dofray:interrupted").is_some());
        // The image at the spp reached: same pixels as a render of that spp.
        let at = d.join(format!("{sampler}-at.png"));
        let run = |spp: u32, out: &Path, extra: &[&str]| {
            let s = spp.to_string();
            let mut a = vec![
                "render",
                "--demo",
                "--width",
                "96",
                "--height",
                "54",
                "--spp",
                &s,
                "-q",
                "--sampler",
                sampler,
                "-o",
            ];
            a.push(out.to_str().unwrap());
            a.extend_from_slice(extra);
            util::run(&a)
        };
        ok(&run(spp, &at, &[]));
        assert_eq!(
            png_codes(&partial),
            png_codes(&at),
            "{sampler} at {spp} spp"
        );

        // Resume to a few more samples than reached: the bytes of an
        // uninterrupted render of that count.
        let target = spp + 3;
        let o = run(target, &out, &["--resume"]);
        ok(&o);
        assert!(!resume_file.exists(), "a completed render removes it");
        assert!(!partial.exists(), "and the partial image");
        let full = d.join(format!("{sampler}-full.png"));
        ok(&run(target, &full, &[]));
        assert_eq!(
            std::fs::read(&out).unwrap(),
            std::fs::read(&full).unwrap(),
            "{sampler}: resumed from {spp} to {target} spp"
        );
    }
}

#[test]
fn resume_is_refused_when_the_settings_differ_or_the_state_is_missing() {
    let d = util::temp_dir("finish-refuse");
    let out = d.join("r.png");
    let child = long_render(&out, &["--sampler", "sobol"]);
    std::thread::sleep(Duration::from_millis(600));
    sigint(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", util::stderr(&o));
    let o = util::run(&[
        "render",
        "--demo",
        "--width",
        "96",
        "--height",
        "54",
        "--spp",
        "4096",
        "--sampler",
        "sobol",
        "--seed",
        "7",
        "--f-number",
        "8",
        "--resume",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = util::stderr(&o);
    assert!(e.contains("seed (saved 1, now 7)"), "{e}");
    assert!(e.contains("camera."), "the lens differs too: {e}");
    // A sampler laid out for its total resumes only to that total.
    let o = util::run(&[
        "render",
        "--demo",
        "--width",
        "96",
        "--height",
        "54",
        "--spp",
        "64",
        "--sampler",
        "stratified",
        "--resume",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(util::stderr(&o).contains("sampler (saved sobol, now stratified)"));
    let o = util::run(&[
        "render",
        "--demo",
        "--spp",
        "4",
        "--resume",
        "-o",
        d.join("none.png").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(util::stderr(&o).contains("no resume file"));
}

/// Runs `render`, waits for its first line on standard output (which
/// must start with `first`), sends Ctrl-C `after` that, and returns the
/// output. The render must still be running then (exit 130): the test
/// fails, not skips, if it finished first.
fn interrupt_after_line(mut render: Command, first: &str, after: Duration) -> Output {
    let mut child = render
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let line = lines.next().unwrap().unwrap();
    assert!(line.starts_with(first), "{line}");
    std::thread::sleep(after);
    sigint(&child);
    let rest: Vec<String> = lines.map(Result::unwrap).collect();
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "the render must still be running when the signal comes: {rest:?}\n{}",
        util::stderr(&o)
    );
    o
}

/// [`interrupt_after_line`] of a `dofray render` given `--stats` and not
/// `-q`: it prints its scene's figures once Ctrl-C is handled, just
/// before the first pass; the signal comes 0.3 s later. The render is
/// made many seconds long, so that it cannot finish first.
fn interrupt_while_rendering(render: Command) -> Output {
    interrupt_after_line(render, "scene: ", Duration::from_millis(300))
}

#[test]
fn stratified_resumes_to_its_planned_total_bit_for_bit() {
    let d = util::temp_dir("finish-strat");
    let out = d.join("s.exr");
    // About 2.6 s on 2 threads (any machine's cores: the threads are
    // fixed), 5.3 CPU-s; the signal comes 0.3 s into it.
    let args = |extra: &[&str]| {
        let mut v: Vec<String> = [
            "render",
            "--demo",
            "--width",
            "112",
            "--height",
            "63",
            "--spp",
            "1024",
            "--sampler",
            "stratified",
            "--threads",
            "2",
        ]
        .map(String::from)
        .to_vec();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let interrupted = || {
        let mut c = util::bin();
        c.args(args(&["--stats", "-o", out.to_str().unwrap()]));
        interrupt_while_rendering(c)
    };
    interrupted();
    let o = util::bin()
        .args(args(&["-q", "--resume", "-o", out.to_str().unwrap()]))
        .output()
        .unwrap();
    ok(&o);
    let full = d.join("full.exr");
    ok(&util::bin()
        .args(args(&["-q", "-o", full.to_str().unwrap()]))
        .output()
        .unwrap());
    assert_eq!(
        load_image(&out).unwrap().pixels,
        load_image(&full).unwrap().pixels
    );
    // A different total is refused, saying why.
    interrupted();
    let mut a = args(&["-q", "--resume", "-o", out.to_str().unwrap()]);
    assert_eq!(a[7], "1024");
    a[7] = "2048".into();
    let o = util::bin().args(a).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = util::stderr(&o);
    assert!(e.contains("planned_spp (saved 1024, now 2048)"), "{e}");
    assert!(e.contains("only to the same --spp"), "{e}");
}

#[test]
fn second_ctrl_c_quits_at_once_without_writing() {
    // The second Ctrl-C comes 20 ms after the first, which waits for the
    // tile in flight. Two tiles of 256 pixels: by 3 s every pass takes each
    // tile hundreds of samples per pixel, and passes double, so that tile
    // lasts about a second; only when its end falls within those 20 ms is
    // the image written first. Then the second Ctrl-C must say so and the
    // image must be whole. The run is repeated (at most 4 times) until the
    // quit without writing is seen; every run is checked either way.
    let d = util::temp_dir("finish-twice");
    let out = d.join("t.png");
    for attempt in 0..4 {
        let _ = std::fs::remove_file(&out);
        let _ = std::fs::remove_file(d.join("t.partial.png"));
        let _ = std::fs::remove_file(d.join("t.png.dofray-resume"));
        let child = util::bin()
            .args([
                "render", "--demo", "--width", "32", "--height", "16", "--spp", "1048576", "-o",
            ])
            .arg(&out)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(3000));
        sigint(&child);
        std::thread::sleep(Duration::from_millis(20));
        sigint(&child);
        let o = child.wait_with_output().unwrap();
        let err = util::stderr(&o);
        assert_eq!(o.status.code(), Some(130), "{err}");
        if err.contains("quitting without writing") {
            assert!(!out.exists(), "nothing written");
            assert!(!d.join("t.partial.png").exists());
            assert!(!d.join("t.png.dofray-resume").exists());
            return;
        }
        // The tile ended within the 20 ms: the image was written, whole.
        assert!(
            err.contains("the image was already written")
                || err.contains("the image is being written"),
            "attempt {attempt}: {err}"
        );
        assert!(
            !out.exists(),
            "attempt {attempt}: written under the final name"
        );
        let img = load_image(&d.join("t.partial.png")).unwrap();
        assert_eq!((img.width, img.height), (32, 16));
    }
    panic!("the second Ctrl-C never came before the image was written");
}

#[test]
fn default_output_is_beside_the_scene_and_replaced_only_when_complete() {
    let d = util::temp_dir("finish-default");
    let sub = d.join("shots");
    std::fs::create_dir_all(&sub).unwrap();
    let scene = util::write_file(
        &sub,
        "cup.toml",
        "[film]\nwidth = 8\nheight = 6\n[render]\nspp = 1\n",
    );
    // Run from another folder: the image goes beside the scene.
    let o = util::bin()
        .args(["render", scene.to_str().unwrap()])
        .current_dir(&d)
        .output()
        .unwrap();
    ok(&o);
    let png = sub.join("cup.png");
    assert!(png.is_file());
    assert!(!d.join("cup.png").exists());
    assert!(util::stderr(&o).contains(&format!("writing {}", png.display())));
    // An existing file is replaced only by a complete new one: a render
    // that fails (bad flag value) leaves it as it was.
    let before = std::fs::read(&png).unwrap();
    let o = util::bin()
        .args(["render", scene.to_str().unwrap(), "--tonemap", "nope"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read(&png).unwrap(), before);
    // The demo without -o writes dofray-demo.png in the current folder.
    let o = util::bin()
        .args([
            "render", "--demo", "--width", "8", "--height", "6", "--spp", "1",
        ])
        .current_dir(&d)
        .output()
        .unwrap();
    ok(&o);
    assert!(d.join("dofray-demo.png").is_file());
}

#[test]
fn adaptive_resumes_at_its_round_boundaries_bit_for_bit() {
    let d = util::temp_dir("finish-adaptive");
    let scene = util::repo_root().join("scenes/adaptive_defocus.toml");
    // About 2.2 s on 2 threads (any machine's cores: the threads are
    // fixed), 4.4 CPU-s; the signal comes 0.3 s into it.
    let render = |out: &Path, extra: &[&str]| {
        let mut c = util::bin();
        c.args([
            "render",
            scene.to_str().unwrap(),
            "--width",
            "512",
            "--height",
            "288",
            "--threads",
            "2",
        ])
        .args(extra)
        .arg("-o")
        .arg(out);
        c
    };
    let out = d.join("a.png");
    interrupt_while_rendering(render(&out, &["--stats"]));
    assert!(d.join("a.png.dofray-resume").is_file());
    assert!(!out.exists() && d.join("a.partial.png").is_file());
    ok(&render(&out, &["-q", "--resume"]).output().unwrap());
    let full = d.join("full.png");
    ok(&render(&full, &["-q"]).output().unwrap());
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&full).unwrap());
}

/// The names in `dir`, sorted.
fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn ctrl_c_in_a_sequence_leaves_no_frame_under_a_final_name_and_resume_completes_it() {
    let d = util::temp_dir("finish-seq");
    let scene = util::repo_root().join("scenes/animation/rack-focus.toml");
    let pattern = d.join("f_%02d.png");
    // About 3 s a frame on 2 threads (any machine's cores: the threads are
    // fixed): the signal, sent 0.2 s after frame 0 is written, lands in
    // frame 1.
    let render = |extra: &[&str]| {
        let mut c = util::bin();
        c.arg("render")
            .arg(&scene)
            .args([
                "--width",
                "64",
                "--height",
                "48",
                "--spp",
                "2048",
                "--threads",
                "2",
            ])
            .args(extra);
        c
    };
    let p = pattern.to_str().unwrap();
    // Frame 1 must still be rendering when the signal comes.
    let o = interrupt_after_line(
        render(&["--frames", "0-2", "-o", p]),
        "frame 0 (1/3): wrote",
        Duration::from_millis(200),
    );
    let e = util::stderr(&o);
    // Frame 1's image so far is only under its .partial name, beside its
    // resume state; frame 2 never started.
    assert_eq!(
        names_in(&d),
        ["f_00.png", "f_01.partial.png", "f_01.png.dofray-resume"]
    );
    let partial = d.join("f_01.partial.png");
    assert!(png_text(&partial, "dofray:interrupted").is_some());
    assert!(png_text(&partial, "dofray:frame").is_none());
    assert!(
        e.contains(&partial.display().to_string()) && e.contains("--resume"),
        "{e}"
    );
    let frame0 = std::fs::read(d.join("f_00.png")).unwrap();

    let o = render(&["--frames", "0-2", "-o", p, "--resume"])
        .output()
        .unwrap();
    ok(&o);
    let (e, out) = (util::stderr(&o), util::stdout(&o));
    let f = |k: u32| d.join(format!("f_{k:02}.png")).display().to_string();
    for want in [
        format!("frame 0 (1/3): {} is complete, skipped", f(0)),
        format!("frame 1 (2/3): completing {} from its resume state (", f(1)),
        format!(
            "frame 2 (3/3): rendering {} (not complete, no resume state)",
            f(2)
        ),
    ] {
        assert!(e.contains(&want), "{e}\nwanted: {want}");
    }
    assert!(e.contains(" of 2048 spp)"), "{e}");
    assert!(
        out.contains("3 frames: 2 rendered, 1 complete already"),
        "{out}"
    );
    assert!(
        out.contains("--resume: skipped (complete): 0; completed from their resume state: 1; rendered from the start: 2"),
        "{out}"
    );
    assert_eq!(names_in(&d), ["f_00.png", "f_01.png", "f_02.png"]);
    assert!(
        std::fs::read(d.join("f_00.png")).unwrap() == frame0,
        "frame 0 skipped"
    );
    // The completed frame is the bytes of frame 1 rendered uninterrupted.
    let alone = d.join("alone.png");
    ok(&render(&["--frame", "1", "-o", alone.to_str().unwrap()])
        .output()
        .unwrap());
    assert!(
        std::fs::read(&alone).unwrap() == std::fs::read(d.join("f_01.png")).unwrap(),
        "frame 1 completed from its resume state differs from frame 1 rendered at once"
    );
}
