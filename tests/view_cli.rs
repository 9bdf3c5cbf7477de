//! `dofray view` end to end: the no-display error, and (where `.ci/run`
//! provides a virtual X server, `DOFRAY_TEST_XVFB=1`) a session driven by
//! xdotool: click to focus, save, quit; hidden (unmapped), the viewer
//! takes no CPU, and shown again it renders on.

#![cfg_attr(not(feature = "viewer"), allow(dead_code, unused_imports))]

mod util;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

#[cfg(feature = "viewer")]
#[test]
fn without_a_display_view_says_what_is_missing_and_exits_2() {
    let o = util::bin()
        .args(["view", "--demo"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("DISPLAY") && err.contains("WAYLAND_DISPLAY"),
        "{err}"
    );
    assert!(err.contains("dofray render"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "one error line: {err}");
}

#[cfg(feature = "viewer")]
#[test]
fn a_display_that_cannot_be_opened_is_the_same_clear_error() {
    let o = util::bin()
        .args(["view", "--demo"])
        .env("DISPLAY", ":9876")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cannot open a window") && err.contains(":9876"),
        "{err}"
    );
    assert!(err.contains("dofray render"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A small scene: a wall at depth 10 and a sphere at depth ~5, a thin lens
/// focused on the wall.
const SCENE: &str = r#"
[film]
width = 160
height = 120
[render]
spp = 4
max_depth = 2
sampler = "sobol"
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40
[camera.lens]
model = "thin"
aperture_radius = 0.3
focus_distance = 10
[materials.wall]
type = "diffuse"
albedo = 0.5
[materials.ball]
type = "diffuse"
albedo = [0.8, 0.2, 0.1]
[[shapes]]
type = "quad"
corner = [-20, -20, -10]
edge_u = [40, 0, 0]
edge_v = [0, 40, 0]
material = "wall"
[[shapes]]
type = "sphere"
center = [-1.2, 0, -5]
radius = 1
material = "ball"
[[lights]]
type = "directional"
direction = [0.2, -0.3, -1]
irradiance = 3
"#;

fn xdotool(args: &[&str]) -> String {
    let o = Command::new("xdotool")
        .args(args)
        .output()
        .expect("xdotool runs");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Presses and releases `key` with a pause between (the viewer samples
/// input every frame).
fn tap(key: &str) {
    xdotool(&["keydown", key]);
    std::thread::sleep(Duration::from_millis(120));
    xdotool(&["keyup", key]);
}

/// The CoC layer value at `(x, y)` of the AOV sidecar of `png`.
fn coc_at(png: &Path, x: u32, y: u32) -> f32 {
    let sidecar = png.with_file_name(format!(
        "{}.aovs.exr",
        png.file_stem().unwrap().to_string_lossy()
    ));
    let img = dofray::io::image::read_exr_layers(&sidecar).unwrap();
    let coc = img
        .layers
        .iter()
        .find(|l| l.name == "coc")
        .expect("coc layer");
    coc.data[(y * img.rgb.width + x) as usize]
}

/// Presses `P` until a PNG not in `seen` appears in `dir`; returns it.
fn save_new(dir: &Path, seen: &[PathBuf], child: &mut Child) -> PathBuf {
    let end = Instant::now() + Duration::from_secs(120);
    while Instant::now() < end {
        assert!(child.try_wait().unwrap().is_none(), "the viewer exited");
        tap("p");
        std::thread::sleep(Duration::from_millis(400));
        let found = std::fs::read_dir(dir).unwrap().filter_map(|e| {
            let p = e.ok()?.path();
            let name = p.file_name()?.to_string_lossy().into_owned();
            (name.ends_with("-4spp.png") && !seen.contains(&p)).then_some(p)
        });
        if let Some(p) = found.into_iter().next() {
            return p;
        }
    }
    panic!("no image saved at 4 spp in {}", dir.display());
}

/// Starts `dofray ARGS` (a `view`) in `dir`, saves an image with `P` and
/// checks that pixel `(x, y)` is out of focus; runs the xdotool commands
/// of `click` (150 ms apart) with the pointer over it, saves again and
/// checks that the pixel is in focus (|CoC| < `tol_px`). Returns the
/// viewer, still running, and the image saved after the click.
fn click_focuses(
    dir: &Path,
    args: &[&str],
    (x, y): (u32, u32),
    click: &[&[&str]],
    tol_px: f32,
) -> (Running, PathBuf) {
    let mut running = Running(Some(
        util::bin()
            .args(args)
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    let child = running.child();
    let window = find_window(child);
    // The pointer over the window: keys go to it (X's default focus
    // follows the pointer).
    xdotool(&["mousemove", "--window", &window, "5", "5"]);
    let before = save_new(dir, &[], child);
    let coc_before = coc_at(&before, x, y);
    assert!(
        coc_before.abs() > 1.0,
        "in focus before the click: {coc_before}"
    );
    let (xs, ys) = (x.to_string(), y.to_string());
    xdotool(&["mousemove", "--window", &window, &xs, &ys]);
    std::thread::sleep(Duration::from_millis(200));
    for (i, c) in click.iter().enumerate() {
        if i > 0 {
            std::thread::sleep(Duration::from_millis(150));
        }
        xdotool(c);
    }
    std::thread::sleep(Duration::from_millis(300));
    let after = save_new(dir, std::slice::from_ref(&before), child);
    let coc_after = coc_at(&after, x, y);
    assert!(
        coc_after.abs() < tol_px,
        "CoC {coc_after} px at the clicked pixel {x},{y} after {click:?} ({})",
        after.display()
    );
    (running, after)
}

/// One window session at a time: the tests find the window by its title
/// and type into the window under the pointer, so two at once would drive
/// each other's viewer.
static X_SESSION: Mutex<()> = Mutex::new(());

/// The Xvfb session of a test (`#[ignore]`d in a plain `cargo test`;
/// `.ci/run` starts Xvfb, sets `DOFRAY_TEST_XVFB=1` and runs them with
/// `--ignored`): the session's lock (held until the test ends). Without
/// `DOFRAY_TEST_XVFB=1`, a `DISPLAY` or xdotool the test fails, never
/// skips.
fn xvfb_session() -> MutexGuard<'static, ()> {
    assert_eq!(
        std::env::var("DOFRAY_TEST_XVFB").as_deref(),
        Ok("1"),
        "this test needs Xvfb and xdotool: run it as .ci/run does (DOFRAY_TEST_XVFB=1, DISPLAY set)"
    );
    let session = X_SESSION.lock().unwrap_or_else(|e| e.into_inner());
    let display = std::env::var("DISPLAY").unwrap_or_default();
    assert!(
        !display.is_empty(),
        "DOFRAY_TEST_XVFB=1 but DISPLAY is not set"
    );
    let xdotool = Command::new("xdotool")
        .arg("version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status();
    assert!(xdotool.is_ok(), "DOFRAY_TEST_XVFB=1 but xdotool is missing");
    // `xdotool version` opens the display too.
    assert!(
        xdotool.is_ok_and(|s| s.success()),
        "DOFRAY_TEST_XVFB=1 but no X server answers on DISPLAY={display}"
    );
    session
}

/// A viewer process, killed if the test fails before it quits.
struct Running(Option<Child>);

impl Running {
    fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("running")
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(c) = &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The X window id of the viewer `child` once it has opened its window.
fn find_window(child: &mut Child) -> String {
    let end = Instant::now() + Duration::from_secs(60);
    loop {
        let ids = xdotool(&["search", "--name", "dofray view"]);
        if let Some(id) = ids.lines().next() {
            return id.trim().to_string();
        }
        assert!(Instant::now() < end, "no window appeared");
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            if let Some(e) = child.stderr.as_mut() {
                let _ = std::io::Read::read_to_string(e, &mut err);
            }
            panic!("the viewer exited ({status}) before its window appeared: {err}");
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Presses Esc and checks that the viewer exits with code 0.
fn quit_with_esc(running: &mut Running) {
    let mut child = running.0.take().expect("running");
    tap("Escape");
    let end = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > end {
            let _ = child.kill();
            panic!("the viewer did not quit on Esc");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// CPU time of process `pid` so far, clock ticks (`utime + stime` of
/// `/proc/PID/stat`, all its threads).
fn cpu_ticks(pid: u32) -> u64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc/PID/stat");
    // The fields after the command name (which is in parentheses): the
    // process state is field 3, utime field 14, stime field 15.
    let rest = &stat[stat.rfind(')').expect("(comm)") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap()
}

/// Clock ticks per second of `/proc/PID/stat` (`getconf CLK_TCK`).
fn clock_ticks_per_second() -> u64 {
    let o = Command::new("getconf")
        .arg("CLK_TCK")
        .output()
        .expect("getconf runs");
    String::from_utf8_lossy(&o.stdout)
        .trim()
        .parse()
        .expect("CLK_TCK is a number")
}

/// CPU of `pid` over `span`, as a fraction of one core.
fn cpu_share(pid: u32, span: Duration) -> f64 {
    let t0 = cpu_ticks(pid);
    let start = Instant::now();
    std::thread::sleep(span);
    let ticks = cpu_ticks(pid) - t0;
    ticks as f64 / clock_ticks_per_second() as f64 / start.elapsed().as_secs_f64()
}

/// Hidden (unmapped, as a minimized window is), the viewer of a scene far
/// from converged pauses its render and stops redrawing: below 2 % of one
/// core; mapped again it renders on; Esc still quits.
#[cfg(feature = "viewer")]
#[test]
#[ignore = "needs Xvfb and xdotool: .ci/run starts them and runs this with --ignored (DOFRAY_TEST_XVFB=1)"]
fn under_xvfb_a_hidden_viewer_pauses_and_resumes_when_shown() {
    let _session = xvfb_session();
    let dir = util::temp_dir("view-hidden");
    let scene = util::write_file(&dir, "small.toml", SCENE);
    // 100 000 spp: hours of work, so the viewer would render all along;
    // stratified (the default sampler) renders them in one pass.
    let mut running = Running(Some(
        util::bin()
            .args([
                "view",
                scene.to_str().unwrap(),
                "--spp",
                "100000",
                "--sampler",
                "stratified",
            ])
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    let pid = running.child().id();
    let window = find_window(running.child());
    // Busy: rendering takes CPU (more than a tenth of a core).
    let end = Instant::now() + Duration::from_secs(60);
    let busy = loop {
        let c = cpu_share(pid, Duration::from_secs(1));
        if c > 0.1 {
            break c;
        }
        assert!(Instant::now() < end, "the viewer never got busy ({c})");
    };

    xdotool(&["windowunmap", "--sync", &window]);
    std::thread::sleep(Duration::from_secs(1));
    let hidden = cpu_share(pid, Duration::from_secs(3));
    assert!(
        running.child().try_wait().unwrap().is_none(),
        "the viewer exited"
    );
    assert!(
        hidden < 0.02,
        "hidden, the viewer takes {:.1} % of one core (busy: {:.0} %)",
        hidden * 100.0,
        busy * 100.0
    );

    xdotool(&["windowmap", "--sync", &window]);
    std::thread::sleep(Duration::from_millis(500));
    let shown = cpu_share(pid, Duration::from_secs(2));
    assert!(
        shown > 0.1,
        "shown again, the viewer does not render: {:.1} % of one core (hidden {:.1} %)",
        shown * 100.0,
        hidden * 100.0
    );
    eprintln!(
        "CPU, % of one core: busy {:.0}, hidden {:.2}, shown again {:.0}",
        busy * 100.0,
        hidden * 100.0,
        shown * 100.0
    );
    xdotool(&["mousemove", "--window", &window, "5", "5"]);
    quit_with_esc(&mut running);
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(not(feature = "viewer"))]
#[test]
fn without_the_viewer_feature_view_says_so_and_exits_2() {
    let o = util::bin().args(["view", "--demo"]).output().unwrap();
    let err = util::stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`viewer` feature") && err.contains("dofray render"),
        "{err}"
    );
}

#[cfg(feature = "viewer")]
#[test]
#[ignore = "needs Xvfb and xdotool: .ci/run starts them and runs this with --ignored (DOFRAY_TEST_XVFB=1)"]
fn under_xvfb_a_click_focuses_p_saves_and_esc_quits() {
    let _session = xvfb_session();

    let dir = util::temp_dir("view-xvfb");
    let scene = util::write_file(&dir, "small.toml", SCENE);
    // The pixel at the sphere's centre: out of focus first (the lens
    // focuses on the wall).
    let loaded = util::load_text(SCENE);
    let p = loaded
        .scene
        .camera
        .world_to_film(glam::Vec3::new(-1.2, 0.0, -5.0))
        .unwrap();
    let (x, y) = (p.x as u32, p.y as u32);

    // A press held for 150 ms.
    let press: &[&[&str]] = &[&["mousedown", "1"], &["mouseup", "1"]];
    let args = ["view", scene.to_str().unwrap()];
    let (mut running, _) = click_focuses(&dir, &args, (x, y), press, 0.05);
    quit_with_esc(&mut running);
    std::fs::remove_dir_all(&dir).ok();
}

/// `dofray view model.glb` of a glTF with a camera (it once showed a black
/// window: the rebuild wrote camera keys that the glTF camera owns): an
/// instantaneous click (press and release in one xdotool command, within
/// one frame) focuses on the ball under it, and the scene `W` writes
/// renders in batch the image `P` saved, pixel for pixel.
#[cfg(feature = "viewer")]
#[test]
#[ignore = "needs Xvfb and xdotool: .ci/run starts them and runs this with --ignored (DOFRAY_TEST_XVFB=1)"]
fn under_xvfb_a_gltf_camera_views_an_instant_click_focuses_and_w_renders_the_same() {
    let _session = xvfb_session();
    let dir = util::temp_dir("view-gltf");
    let glb = dir.join("still_life.glb");
    std::fs::copy(util::repo_root().join("scenes/assets/still_life.glb"), &glb).unwrap();
    // A lens focused on the red ball, nearer than the gold one.
    let flags = [
        "--width",
        "120",
        "--spp",
        "4",
        "--sampler",
        "independent",
        "--f-number",
        "1.4",
        "--focus-on",
        "Red ball",
    ];
    let o = dofray::scene::build::Overrides {
        width: Some(120),
        ..Default::default()
    };
    let loaded = dofray::scene::build::load_scene_or_asset(&glb, &o).unwrap();
    let ball = loaded
        .scene
        .shapes
        .iter()
        .find(|s| s.name.as_deref() == Some("Gold ball"))
        .expect("the gold ball");
    let p = loaded.scene.camera.world_to_film(ball.origin).unwrap();
    let (x, y) = (p.x as u32, p.y as u32);

    let mut args = vec!["view", glb.to_str().unwrap()];
    args.extend(flags);
    // Press and release in one xdotool command: within one frame.
    let (mut running, after) = click_focuses(&dir, &args, (x, y), &[&["click", "1"]], 0.5);

    let written = dir.join("still_life.view.toml");
    let end = Instant::now() + Duration::from_secs(30);
    while !written.exists() {
        assert!(Instant::now() < end, "W wrote no {}", written.display());
        tap("w");
        std::thread::sleep(Duration::from_millis(400));
    }
    quit_with_esc(&mut running);
    let batch = dir.join("batch.png");
    let r = util::run(&[
        "render",
        written.to_str().unwrap(),
        "-o",
        batch.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(r.status.success(), "{}", util::stderr(&r));
    let a = dofray::io::image::load_image(&after).unwrap();
    let b = dofray::io::image::load_image(&batch).unwrap();
    assert_eq!((a.width, a.height), (b.width, b.height));
    assert!(
        a.pixels == b.pixels,
        "the batch render of {} differs from the viewer's image",
        written.display()
    );
    std::fs::remove_dir_all(&dir).ok();
}
