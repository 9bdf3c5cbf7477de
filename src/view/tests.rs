//! The viewer's core without a window: focus clicks, aperture stops,
//! restarts, progressive = batch, the HUD's CoC readout, `W`.

use super::input::{Effect, Event, Key, handle};
use super::schedule::{Message, Stage, Worker, full_passes};
use super::source::Source;
use super::state::{THIRD_STOP, ViewState, is_progressive};
use super::{Viewer, pick};
use crate::camera::LensModel;
use crate::render;
use crate::sampling::sampler::SamplerKind;
use crate::scene::build::{LoadedScene, Overrides};
use std::sync::Arc;
use std::time::Duration;

mod keys;
mod pause;

/// A small scene: a wall at depth 10, a sphere at depth ~5 (left), a
/// floor, one light. `lens` is the `[camera.lens]` table.
fn scene_text(lens: &str) -> String {
    format!(
        r#"# A test scene: this comment must survive `W`.
[film]
width = 40
height = 30

[render]
spp = 4 # samples, kept by W
max_depth = 2
seed = 3

[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40

{lens}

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
"#
    )
}

const THIN: &str =
    "[camera.lens]\nmodel = \"thin\"\n# the lens\naperture_radius = 0.1\nfocus_distance = 10";
const IMAGE_PLANE: &str =
    "[camera.lens]\nmodel = \"image-plane\"\naperture_pixels = 3\nfocus_distance = 10";

fn source(lens: &str, o: Overrides) -> (Source, LoadedScene) {
    Source::from_text(&scene_text(lens), "test", o).unwrap()
}

fn state_of(l: &LoadedScene) -> ViewState {
    ViewState::of_scene(&l.scene, &l.description, l.settings.sampler)
}

/// The pixel at the sphere's centre (depth ≈ 4, its near side).
fn sphere_pixel(l: &LoadedScene) -> (u32, u32) {
    let c = &l.scene.camera;
    let p = c.world_to_film(glam::Vec3::new(-1.2, 0.0, -5.0)).unwrap();
    (p.x as u32, p.y as u32)
}

fn click(loaded: &LoadedScene, state: &mut ViewState, x: u32, y: u32) -> Effect {
    let initial = state.clone();
    handle(
        state,
        &initial,
        loaded.scene.camera.sensor(),
        Event::Click {
            x: x as f64 + 0.3,
            y: y as f64 + 0.7,
        },
        &|x, y| pick::focus_at(&loaded.scene, x, y),
    )
}

#[test]
fn a_click_focuses_at_the_depth_of_that_pixel_for_thin_and_image_plane_lenses() {
    for lens in [THIN, IMAGE_PLANE] {
        let (src, loaded) = source(lens, Overrides::default());
        let mut state = state_of(&loaded);
        let (x, y) = sphere_pixel(&loaded);
        let depth = pick::pick(&loaded.scene, x, y).unwrap().sample.depth as f64;
        assert!((3.9..4.1).contains(&depth), "sphere front at depth {depth}");
        assert_eq!(click(&loaded, &mut state, x, y), Effect::Restart);
        assert!(
            (state.focus_distance - depth).abs() < 1e-5 * depth,
            "{lens}: focus {} vs depth {depth}",
            state.focus_distance
        );
        // The rebuilt camera focuses there and the pixel's CoC is zero.
        let rebuilt = src.build(&state, false).unwrap();
        let cam = &rebuilt.scene.camera;
        assert_eq!(cam.lens().model(), loaded.scene.camera.lens().model());
        let f = cam.lens().thin_equivalent().unwrap().focus_distance() as f64;
        assert!((f - depth).abs() < 1e-5 * depth, "{lens}: built focus {f}");
        let coc = pick::pick(&rebuilt.scene, x, y).unwrap().sample.coc;
        assert!(
            coc.abs() < 1e-3,
            "{lens}: CoC {coc} px at the clicked pixel"
        );
        // The wall, farther, is now behind the focus plane.
        let wall = pick::pick(&rebuilt.scene, 35, 3).unwrap();
        assert!(
            wall.sample.coc > 0.0,
            "{lens}: the wall is behind: {wall:?}"
        );
    }
}

#[test]
fn a_click_on_nothing_is_refused_and_changes_nothing() {
    // Without the wall, the top corner sees the sky.
    let text = scene_text(THIN).replace("type = \"quad\"", "type = \"quad\"\nname = \"wall\"");
    let text = text.replace("corner = [-20, -20, -10]", "corner = [-20, -20, 10]");
    let (_, loaded) = Source::from_text(&text, "t", Overrides::default()).unwrap();
    let mut state = state_of(&loaded);
    let before = state.clone();
    let e = click(&loaded, &mut state, 0, 0);
    assert!(
        matches!(&e, Effect::Refused(m) if m.contains("sees nothing")),
        "{e:?}"
    );
    assert_eq!(state, before);
}

#[test]
fn aperture_keys_step_one_third_of_a_stop() {
    let (src, loaded) = source(THIN, Overrides::default());
    let sensor = *loaded.scene.camera.sensor();
    let mut state = state_of(&loaded);
    let initial = state.clone();
    let n0 = state.f_number(&sensor);
    let no_pick = |_, _| -> Result<f64, String> { unreachable!() };
    let key = |s: &mut ViewState, k| handle(s, &initial, &sensor, Event::Key(k), &no_pick);
    assert_eq!(key(&mut state, Key::StopDown), Effect::Restart);
    let n1 = state.f_number(&sensor);
    assert!((n1 / n0 - THIRD_STOP).abs() < 1e-12, "{n1} / {n0}");
    assert!((THIRD_STOP.powi(6) - 2.0).abs() < 1e-12);
    // Two more: one full stop, N × √2, half the aperture area.
    key(&mut state, Key::StopDown);
    key(&mut state, Key::StopDown);
    let n3 = state.f_number(&sensor);
    assert!((n3 / n0 - 2f64.sqrt()).abs() < 1e-12);
    // Through the builder: the camera's radius is f/(2N).
    let built = src.build(&state, false).unwrap();
    let r = built
        .scene
        .camera
        .lens()
        .thin_equivalent()
        .unwrap()
        .aperture_radius() as f64;
    assert!((r - sensor.focal_length() as f64 / (2.0 * n3)).abs() < 1e-6 * r);
    // ] opens again; three steps back to the start.
    for _ in 0..3 {
        key(&mut state, Key::StopUp);
    }
    assert!((state.f_number(&sensor) / n0 - 1.0).abs() < 1e-12);
    // 0 is the pinhole; ] from there opens the lens it was.
    key(&mut state, Key::Pinhole);
    assert_eq!(state.model, LensModel::Pinhole);
    let b = src.build(&state, false).unwrap();
    assert_eq!(b.scene.camera.lens().model(), LensModel::Pinhole);
    key(&mut state, Key::StopUp);
    assert_eq!(state.model, LensModel::Thin);
}

#[test]
fn switching_models_keeps_the_equivalent_lens() {
    let (src, loaded) = source(THIN, Overrides::default());
    let mut state = state_of(&loaded);
    state.model = LensModel::ImagePlane;
    let ip = src.build(&state, false).unwrap();
    let eq = ip.scene.camera.lens().thin_equivalent().unwrap();
    // The image-plane model is a square thin lens of circumradius r.
    assert!((eq.aperture_radius() as f64 / state.aperture_radius - 1.0).abs() < 1e-4);
    assert!((eq.focus_distance() as f64 / state.focus_distance - 1.0).abs() < 1e-5);
    // And back: the state read from the image-plane scene is the same lens.
    let back = state_of(&ip);
    assert!((back.aperture_radius / state.aperture_radius - 1.0).abs() < 1e-4);
}

/// Every control that changes the image, as events.
fn changing_events(x: u32, y: u32) -> Vec<Event> {
    vec![
        Event::Key(Key::StopDown),
        Event::Key(Key::StopUp),
        Event::Key(Key::FocusNearer),
        Event::Key(Key::FocusFarther),
        Event::Key(Key::Aperture),
        Event::Key(Key::Sampler),
        Event::Click {
            x: x as f64,
            y: y as f64,
        },
        Event::Wheel {
            steps: 1.0,
            ctrl: false,
        },
        Event::Wheel {
            steps: 1.0,
            ctrl: true,
        },
        Event::Drag {
            dx: 10.0,
            dy: 4.0,
            pan: false,
        },
        Event::Drag {
            dx: 3.0,
            dy: -2.0,
            pan: true,
        },
        Event::Key(Key::Model(LensModel::ImagePlane)),
        Event::Key(Key::Jitter),
        Event::Key(Key::FocusNearer),
        Event::Key(Key::Model(LensModel::Thin)),
        Event::Key(Key::Pinhole),
        Event::Key(Key::Model(LensModel::Thin)),
        Event::Key(Key::Model(LensModel::Pinhole)),
        Event::Key(Key::Reset),
    ]
}

#[test]
fn every_control_restarts_the_accumulation() {
    let o = Overrides {
        spp: Some(16),
        ..Default::default()
    };
    let mut v = Viewer::from_text(&scene_text(THIN), "t", o).unwrap();
    assert!(v.wait_frame(Duration::from_secs(60)));
    let (x, y) = sphere_pixel(v.scene());
    for e in changing_events(x, y) {
        // Let the job get some samples in first.
        v.wait_frame(Duration::from_secs(60));
        let g = v.generation();
        assert_eq!(v.event(e), Effect::Restart, "{e:?}");
        assert_eq!(v.generation(), g + 1, "{e:?}");
        assert!(v.full_frame().is_none(), "{e:?}: no samples kept");
        assert!(v.busy());
        assert!(v.wait_frame(Duration::from_secs(60)), "{e:?}");
        assert_eq!(v.message, None, "{e:?} was refused");
        let f = v.frame().unwrap();
        assert_eq!(f.generation, g + 1);
        assert_eq!(
            f.stage,
            Stage::Preview,
            "{e:?}: starts over with the preview"
        );
    }
    // Display-only keys do not restart.
    for k in [Key::ViewMode, Key::Hud, Key::Help] {
        let g = v.generation();
        assert_eq!(v.event(Event::Key(k)), Effect::Redraw);
        assert_eq!(v.generation(), g);
    }
}

#[test]
fn progressive_passes_equal_the_batch_render_at_each_spp() {
    for sampler in [
        SamplerKind::Independent,
        SamplerKind::Sobol,
        SamplerKind::Stratified,
    ] {
        let o = Overrides {
            spp: Some(8),
            sampler: Some(sampler.name().into()),
            ..Default::default()
        };
        let (src, loaded) = source(THIN, o.clone());
        let state = state_of(&loaded);
        let w = Worker::start(Arc::new(src));
        w.submit(1, state);
        let mut seen = Vec::new();
        loop {
            let m = w.recv_timeout(Duration::from_secs(120)).expect("a frame");
            let Message::Frame(f) = m else {
                panic!("the build failed")
            };
            if let Stage::Pass { spp, target } = f.stage {
                assert_eq!(target, 8);
                // `dofray render --spp N` of the same scene.
                let batch = crate::scene::build::load_scene_text(&scene_text(THIN)).unwrap();
                let mut s = batch.settings.clone();
                s.spp = spp;
                s.sampler = sampler;
                let r = render::render(&batch.scene, &s, None).unwrap();
                if is_progressive(sampler) || spp == 8 {
                    assert!(
                        r.pixels == f.image.pixels,
                        "{sampler:?} at {spp} spp differs from the batch render"
                    );
                }
                seen.push(spp);
            }
            if f.last {
                break;
            }
        }
        let want = full_passes(8, is_progressive(sampler));
        assert_eq!(seen, want, "{sampler:?}");
    }
    assert_eq!(full_passes(16, true), vec![1, 2, 4, 8, 16]);
    assert_eq!(full_passes(12, true), vec![1, 2, 4, 8, 12]);
    assert_eq!(full_passes(16, false), vec![16]);
    let steps = |a, b| super::schedule::advance_steps(a, b).collect::<Vec<u32>>();
    assert_eq!(steps(0, 1), vec![1]);
    assert_eq!(steps(8, 16), vec![16]);
    assert_eq!(steps(16, 40), vec![24, 32, 40]);
    assert_eq!(steps(4, 14), vec![12, 14]);
    assert_eq!(steps(8, 8), Vec::<u32>::new());
    assert_eq!(steps(u32::MAX - 9, u32::MAX), vec![u32::MAX - 1, u32::MAX]);
}

#[test]
fn the_hud_coc_at_the_cursor_equals_the_coc_aov() {
    let mut v = Viewer::from_text(&scene_text(THIN), "t", Overrides::default()).unwrap();
    let (sx, sy) = sphere_pixel(v.scene());
    v.event(Event::Key(Key::StopUp));
    assert!(v.wait_converged(Duration::from_secs(120)));
    let f = v.full_frame().unwrap();
    let coc = f
        .image
        .layers
        .iter()
        .find(|l| l.name == "coc")
        .unwrap()
        .data
        .clone();
    let w = f.image.width;
    for (x, y) in [(sx, sy), (35, 3), (20, 29), (0, 0)] {
        v.cursor = Some((x, y));
        let p = v.pick(x, y).unwrap();
        assert_eq!(p.sample.coc, coc[(y * w + x) as usize], "pixel {x},{y}");
        let line = v
            .hud_lines()
            .into_iter()
            .find(|l| l.starts_with("cursor"))
            .unwrap();
        assert!(
            line.contains(&format!("CoC {:.2} px", coc[(y * w + x) as usize])),
            "{line}"
        );
    }
}

#[test]
fn w_writes_a_scene_that_renders_what_the_viewer_shows_and_keeps_comments() {
    let o = Overrides {
        spp: Some(6),
        width: Some(36),
        sampler: Some("independent".into()),
        ..Default::default()
    };
    let text = scene_text(THIN);
    let mut v = Viewer::from_text(&text, "t", o).unwrap();
    let (x, y) = sphere_pixel(v.scene());
    for e in [
        Event::Click {
            x: x as f64,
            y: y as f64,
        },
        Event::Key(Key::StopUp),
        Event::Key(Key::Aperture),
        Event::Key(Key::Aperture),
        Event::Drag {
            dx: 6.0,
            dy: 3.0,
            pan: false,
        },
    ] {
        assert_eq!(v.event(e), Effect::Restart);
    }
    assert!(v.wait_converged(Duration::from_secs(120)));
    let dir = std::env::temp_dir().join(format!("dofray-view-w-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.view.toml");
    v.write_scene_to(&path).unwrap();
    let written = std::fs::read_to_string(&path).unwrap();
    for c in [
        "# A test scene: this comment must survive `W`.",
        "# samples, kept by W",
        "# the lens",
        "[materials.ball]",
    ] {
        assert!(written.contains(c), "lost {c:?}:\n{written}");
    }
    let again = crate::scene::build::load_scene_file(&path, &Overrides::default()).unwrap();
    let r = render::render(&again.scene, &again.settings, None).unwrap();
    let f = v.full_frame().unwrap();
    // --width 36 alone keeps the scene's 4:3, as `dofray render` does.
    assert_eq!((r.width, r.height), (36, 27));
    assert!(
        r.pixels == f.image.pixels,
        "the written scene renders another image:\n{written}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn p_saves_the_image_with_its_aovs_under_a_name_with_the_settings() {
    let mut v = Viewer::from_text(&scene_text(THIN), "t", Overrides::default()).unwrap();
    assert!(v.wait_converged(Duration::from_secs(120)));
    let dir = std::env::temp_dir().join(format!("dofray-view-p-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let files = v.save_in(&dir).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names[0], "t-thin-f0.2-focus10.00-sobol-4spp.png",
        "{names:?}"
    );
    assert!(names[1].ends_with(".aovs.exr"), "{names:?}");
    let layers = crate::io::image::read_exr_layers(&files[1]).unwrap();
    assert!(
        layers.layers.iter().any(|l| l.name == "coc"),
        "layers of the sidecar"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The keys [`super::save::edited_scene_text`] writes: every override
/// flag's key must be among them (or be `render.threads`, which changes no
/// pixel), or the viewer would drop that flag (it builds the edited text).
#[test]
fn the_edited_text_carries_every_override_flag() {
    let written = [
        "film.width",
        "film.height",
        "film.aovs",
        "film.filter",
        "film.filter_sigma",
        "film.filter_radius",
        "film.exposure_ev",
        "film.tonemap",
        "render.spp",
        "render.max_depth",
        "render.adaptive",
        "render.seed",
        "render.sampler",
        "render.lens_light_sampling",
        "render.clamp_indirect",
        "render.filter_glossy",
        "render.denoise",
    ];
    for f in crate::scene::overrides::FLAGS {
        let k = f.key_path();
        assert!(
            written.contains(&k.as_str()) || f.table == "camera.lens" || k == "render.threads",
            "{} ({k}) is not written by view::save::edited_scene_text",
            f.flag
        );
    }
}

/// A copy of the shipped still life (`scenes/import_still_life.toml` and
/// its `.glb`) in a fresh folder, so that `W` can write beside it.
fn still_life_copy(tag: &str) -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let dir = std::env::temp_dir().join(format!("dofray-view-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("assets")).unwrap();
    for f in ["import_still_life.toml", "assets/still_life.glb"] {
        std::fs::copy(root.join(f), dir.join(f)).unwrap();
    }
    dir
}

/// Small, quick renders of the still life.
fn small() -> Overrides {
    Overrides {
        spp: Some(2),
        width: Some(48),
        max_depth: Some(3),
        sampler: Some("independent".into()),
        ..Default::default()
    }
}

/// Opens `scene` in the viewer, applies `events` (each a change), waits
/// for convergence, writes `W` to `out` and checks that the batch render
/// of `out` is the viewer's image, bit for bit; returns the written text.
fn view_write_and_batch(
    scene: &std::path::Path,
    events: &[Event],
    out: &std::path::Path,
) -> String {
    let mut v =
        Viewer::open(Some(scene), small()).unwrap_or_else(|e| panic!("{}: {e}", scene.display()));
    assert!(v.wait_frame(Duration::from_secs(120)), "no frame");
    assert_eq!(v.message, None, "{}", scene.display());
    for &e in events {
        let e = match e {
            // A click on the first surface along the middle row.
            Event::Click { .. } => {
                let (w, h) = v.size();
                let x = (0..w)
                    .find(|&x| v.pick(x, h / 2).is_some_and(|p| p.sample.depth.is_finite()))
                    .expect("a surface on the middle row");
                Event::Click {
                    x: x as f64,
                    y: (h / 2) as f64,
                }
            }
            e => e,
        };
        assert_eq!(v.event(e), Effect::Restart, "{e:?}");
    }
    assert!(v.wait_converged(Duration::from_secs(120)));
    assert_eq!(v.message, None, "{}", scene.display());
    v.write_scene_to(out).unwrap();
    let written = std::fs::read_to_string(out).unwrap();
    let again = crate::scene::build::load_scene_file(out, &Overrides::default())
        .unwrap_or_else(|e| panic!("{e}\n{written}"));
    let r = render::render(&again.scene, &again.settings, None).unwrap();
    let f = v.full_frame().unwrap();
    assert!(
        r.pixels == f.image.pixels,
        "{}: the written scene renders another image:\n{written}",
        scene.display()
    );
    written
}

/// The viewer opens a glTF with a camera given on its own and a TOML whose
/// camera is `from_gltf` (it once refused both: the rebuild wrote camera
/// keys that the glTF camera owns); a click focuses, and `W` writes a
/// scene that renders the viewer's image bit for bit in batch. Unmoved,
/// the written scene keeps `from_gltf`; moved, the camera becomes explicit
/// keys with the glTF camera's field of view.
#[test]
fn gltf_cameras_focus_move_and_write_scenes_that_render_the_same() {
    let dir = still_life_copy("gltf");
    let toml = dir.join("import_still_life.toml");
    let glb = dir.join("assets/still_life.glb");
    let click = Event::Click { x: 0.0, y: 0.0 };
    let drag = Event::Drag {
        dx: 5.0,
        dy: 2.0,
        pan: false,
    };
    let kept = view_write_and_batch(&toml, &[click], &dir.join("a.view.toml"));
    assert!(kept.contains("from_gltf = \"Camera\""), "{kept}");
    assert!(!kept.contains("position"), "{kept}");
    let moved = view_write_and_batch(&toml, &[click, drag], &dir.join("b.view.toml"));
    assert!(!moved.contains("from_gltf"), "{moved}");
    for k in ["position", "look_at", "fov"] {
        assert!(moved.contains(k), "{k}: {moved}");
    }
    let asset = view_write_and_batch(&glb, &[click], &dir.join("assets/c.view.toml"));
    assert!(asset.contains("from_gltf"), "{asset}");
    std::fs::remove_dir_all(&dir).ok();
}

/// An animated scene opens at frame 0; `N` steps to frame 1 (its camera
/// and lens the animation's), shift-`N` back wraps to the last frame, and
/// `W` on a frame writes a scene whose batch render of that frame is the
/// viewer's image.
#[test]
fn animations_open_at_frame_0_and_step_through_their_frames() {
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/animation/aperture-ramp.toml");
    let mut v = Viewer::open(Some(&scene), small()).unwrap();
    assert!(v.wait_frame(Duration::from_secs(120)));
    assert_eq!(v.state.frame, 0);
    let f0 = v.state.f_number(&v.sensor);
    assert!((f0 - 1.4).abs() < 1e-6, "{f0}");
    v.event(Event::Key(Key::NextFrame));
    assert_eq!(v.state.frame, 1);
    assert!(
        v.state.f_number(&v.sensor) > f0,
        "the aperture ramp stops down"
    );
    v.event(Event::Key(Key::PreviousFrame));
    v.event(Event::Key(Key::PreviousFrame));
    assert_eq!(v.state.frame, 23, "wraps to the last frame");
    assert!((v.state.f_number(&v.sensor) - 16.0).abs() < 1e-6);
    assert!(v.wait_converged(Duration::from_secs(120)));
    assert_eq!(v.message.as_deref(), Some("frame 23 of 0-23"));
    let dir = std::env::temp_dir().join(format!("dofray-view-anim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("ramp.view.toml");
    v.write_scene_to(&out).unwrap();
    let again =
        crate::scene::build::load_scene_file_frame(&out, &Overrides::default(), Some(23)).unwrap();
    let r = render::render(&again.scene, &again.settings, None).unwrap();
    assert!(r.pixels == v.full_frame().unwrap().image.pixels);
    // A still scene has no frames to step through: said, nothing changes.
    let mut still = Viewer::from_text(&scene_text(THIN), "t", Overrides::default()).unwrap();
    assert_eq!(
        still.event(Event::Key(Key::NextFrame)),
        Effect::StepFrame(1)
    );
    assert_eq!(still.state.frame, 0);
    assert!(
        still
            .message
            .as_deref()
            .unwrap()
            .contains("not an animated scene")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A press and release that arrive together (a click shorter than one
/// frame, a touchpad tap) is a click at the press; travel past the slop
/// is a drag and no click; the right button (or shift) pans and never
/// clicks.
#[test]
fn a_click_of_any_length_is_a_click_and_a_drag_is_not() {
    use super::input::{CLICK_SLOP_PX, Mouse};
    let mut out = Vec::new();
    let mut m = Mouse::default();
    m.button(true, false, (10.0, 20.0), &mut out);
    m.button(false, false, (10.0, 20.0), &mut out);
    assert_eq!(out, vec![Event::Click { x: 10.0, y: 20.0 }]);
    assert!(!m.held());
    // Within the slop: still a click, at the press.
    out.clear();
    m.button(true, false, (10.0, 20.0), &mut out);
    m.moved((11.0, 21.0), &mut out);
    m.button(false, false, (11.0, 21.0), &mut out);
    assert_eq!(out, vec![Event::Click { x: 10.0, y: 20.0 }]);
    // Past it: drags from the press, no click.
    out.clear();
    let far = 10.0 + 2.0 * CLICK_SLOP_PX;
    m.button(true, false, (10.0, 20.0), &mut out);
    m.moved((far, 20.0), &mut out);
    m.moved((far, 25.0), &mut out);
    m.button(false, false, (far, 25.0), &mut out);
    assert_eq!(
        out,
        vec![
            Event::Drag {
                dx: far as f64 - 10.0,
                dy: 0.0,
                pan: false
            },
            Event::Drag {
                dx: 0.0,
                dy: 5.0,
                pan: false
            },
        ]
    );
    // The right button pans and does not focus.
    out.clear();
    m.button(true, true, (5.0, 5.0), &mut out);
    m.button(false, false, (5.0, 5.0), &mut out);
    assert!(out.is_empty(), "{out:?}");
    // A release without a press (the press was outside the window) is
    // nothing.
    m.button(false, false, (5.0, 5.0), &mut out);
    assert!(out.is_empty());
}

/// `--width` alone keeps the scene's aspect ratio in the viewer as in
/// `dofray render` (the viewer once wrote the one side into the scene's
/// text and kept the file's other side).
#[test]
fn a_lone_width_keeps_the_aspect_ratio_as_in_batch() {
    let o = Overrides {
        width: Some(24),
        ..Default::default()
    };
    let text = scene_text(THIN);
    let batch = crate::scene::build::load_scene_str(
        &text,
        std::path::Path::new("<inline>"),
        std::path::Path::new("."),
        &o,
    )
    .unwrap();
    let v = Viewer::from_text(&text, "t", o).unwrap();
    assert_eq!(v.size(), (batch.settings.width, batch.settings.height));
    assert_eq!(v.scene().settings.height, batch.settings.height);
    assert_ne!(
        batch.settings.height, 30,
        "the file's own height is not kept"
    );
}

/// The library for the tests that need it (`#[ignore]`d in a plain `cargo
/// test`; `.ci/run` runs them with `--ignored`): `DOFRAY_TEST_OIDN`, the
/// folder `.ci/run` installs it into, must hold one that loads, or the
/// test fails.
fn test_denoiser() -> super::denoise::Find {
    use crate::denoise::{Denoiser, library_file_name};
    static LIB: std::sync::OnceLock<Denoiser> = std::sync::OnceLock::new();
    let dir = std::env::var_os("DOFRAY_TEST_OIDN")
        .filter(|d| !d.is_empty())
        .expect(
            "DOFRAY_TEST_OIDN is not set: .ci/run sets it once it has installed Open Image Denoise",
        );
    let path = std::path::PathBuf::from(dir).join(library_file_name());
    if LIB.get().is_none() {
        let d = Denoiser::load(&path).unwrap_or_else(|e| {
            panic!("DOFRAY_TEST_OIDN is set but the library does not load: {e}")
        });
        let _ = LIB.set(d);
    }
    let lib: &'static Denoiser = LIB.get().unwrap();
    Arc::new(move || Ok(lib))
}

/// Mean squared error of two images (all channels).
fn mse(a: &[glam::Vec3], b: &[glam::Vec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).as_dvec3().length_squared())
        .sum();
    s / (3 * a.len()) as f64
}

/// `D` on: once converged the window shows the denoised pass, which
/// differs from the noisy one and is closer to a 256-spp batch render of
/// the same scene (MSE at most half the noisy one's; measured 0.27 of it
/// at 2 spp, fast, 160×120: 1.77e-4 against 6.68e-4, and 0.22-0.50 at 1-8
/// spp, the denoised error tending to a floor of about 1e-4); the HUD says "denoised", the quality and the time; `P` saves it
/// with the noisy beauty as the layer `noisy` and `dofray:denoiser` in the
/// metadata; and the beauty of the passes is still the batch render's.
#[test]
#[ignore = "needs Open Image Denoise: .ci/run installs it and runs this with --ignored (DOFRAY_TEST_OIDN)"]
fn d_shows_the_denoised_pass_closer_to_a_high_spp_render() {
    let find = test_denoiser();
    let o = Overrides {
        spp: Some(2),
        width: Some(160),
        height: Some(120),
        max_depth: Some(4),
        sampler: Some("independent".into()),
        ..Default::default()
    };
    let text = scene_text(THIN);
    let mut v = Viewer::from_text(&text, "t", o.clone()).unwrap();
    v.set_denoiser(find);
    assert_eq!(v.event(Event::Key(Key::Denoise)), Effect::Redraw);
    assert_eq!(v.message, None);
    assert!(v.wait_denoised(Duration::from_secs(120)), "not denoised");
    let noisy_view = {
        let mut s = v.state.clone();
        s.denoise = None;
        let d = std::mem::replace(&mut v.state, s);
        let c = v.compose();
        v.state = d;
        c
    };
    assert_ne!(v.compose(), noisy_view, "the window shows the noisy pass");
    let line = v.denoise_line().unwrap();
    assert!(line.starts_with("denoised (fast, 2 spp), "), "{line}");
    assert!(v.hud_lines().contains(&line));
    let d = v.denoised().unwrap();
    let noisy = &v.full_frame().unwrap().image;
    assert!(std::ptr::eq(&d.source.image, noisy), "the last pass");
    // The same scene in batch: at 2 spp the viewer's noisy pass, and at
    // 256 spp the reference.
    let batch = crate::scene::build::load_scene_str(
        &text,
        std::path::Path::new("<inline>"),
        std::path::Path::new("."),
        &o,
    )
    .unwrap();
    let r2 = render::render(&batch.scene, &batch.settings, None).unwrap();
    assert!(r2.pixels == noisy.pixels, "progressive = batch with D on");
    let mut s = batch.settings.clone();
    s.spp = 256;
    let reference = render::render(&batch.scene, &s, None).unwrap();
    let (e_noisy, e_denoised) = (
        mse(&noisy.pixels, &reference.pixels),
        mse(&d.image.pixels, &reference.pixels),
    );
    eprintln!("MSE against 256 spp: noisy {e_noisy:.3e}, denoised {e_denoised:.3e}");
    assert!(
        e_denoised < 0.5 * e_noisy,
        "denoised {e_denoised:.3e} vs noisy {e_noisy:.3e}"
    );
    // P: what is shown, the noisy beauty kept.
    let dir = std::env::temp_dir().join(format!("dofray-view-pd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let files = v.save_in(&dir).unwrap();
    let name = files[0].file_name().unwrap().to_string_lossy().into_owned();
    assert_eq!(name, "t-thin-f0.2-focus10.00-independent-2spp-denoised.png");
    let meta = crate::io::image::read_text_metadata(&files[0]).unwrap();
    let denoiser = meta.iter().find(|(k, _)| k == "dofray:denoiser").unwrap();
    assert!(denoiser.1.contains("quality fast"), "{denoiser:?}");
    let side = crate::io::image::read_exr_layers(&files[1]).unwrap();
    let layer = |n: &str| side.layers.iter().find(|l| l.name == n);
    let noisy_layer = layer("noisy").expect("the noisy layer");
    let flat: Vec<f32> = noisy.pixels.iter().flat_map(|c| c.to_array()).collect();
    assert!(noisy_layer.data == flat, "the noisy layer is the pass");
    assert!(layer("albedo").is_some() && layer("normal").is_some());
    assert!(side.rgb.pixels == d.image.pixels, "the sidecar's beauty");
    // Off again: the noisy pass, no HUD line, P saves it without `noisy`.
    assert_eq!(v.event(Event::Key(Key::Denoise)), Effect::Redraw);
    assert_eq!(v.compose(), noisy_view);
    assert_eq!(v.denoise_line(), None);
    let files = v.save_in(&dir).unwrap();
    let side = crate::io::image::read_exr_layers(&files[1]).unwrap();
    let names: Vec<&str> = side.layers.iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["depth", "coc"], "{files:?}");
    // A focus click: the new job's first denoised frame comes with its
    // first pass.
    let (x, y) = sphere_pixel(v.scene());
    v.event(Event::Key(Key::Denoise));
    let click = Event::Click {
        x: x as f64,
        y: y as f64,
    };
    assert_eq!(v.event(click), Effect::Restart);
    assert!(v.denoised().is_none(), "the old job's denoised frame");
    assert!(v.wait_first_denoised(Duration::from_secs(60)));
    assert!(v.denoise_latency.is_some());
    std::fs::remove_dir_all(&dir).ok();
}

/// Without the library `D` says why (the search's error text) and
/// changes nothing else; a scene with `[render] denoise = true` opens with
/// `D` on, says why in the HUD, renders on, and `W` keeps the key.
#[test]
fn without_the_library_d_says_why_and_the_viewer_renders_on() {
    let error = crate::denoise::DenoiseError::NotFound {
        tried: vec!["/nonexistent/libOpenImageDenoise.so.2 (DOFRAY_OIDN)".into()],
    }
    .to_string();
    let e = error.clone();
    let missing: super::denoise::Find = Arc::new(move || Err(e.clone()));
    let mut v = Viewer::from_text(&scene_text(THIN), "t", Overrides::default()).unwrap();
    v.set_denoiser(missing.clone());
    assert!(v.wait_converged(Duration::from_secs(120)));
    let (state, generation, shown) = (v.state.clone(), v.generation(), v.compose());
    assert_eq!(
        v.event(Event::Key(Key::Denoise)),
        Effect::Refused(error.clone())
    );
    assert_eq!(v.message.as_deref(), Some(error.as_str()));
    assert!(error.contains("Open Image Denoise"), "{error}");
    assert_eq!(v.state, state);
    assert_eq!(v.generation(), generation);
    assert!(v.hud_lines().contains(&error));
    assert!(!v.busy());
    v.state.hud = false;
    v.message = None;
    let bare = v.compose();
    v.state.hud = true;
    assert_ne!(bare, shown, "the HUD is drawn");
    // Still a working viewer: a change renders.
    assert_eq!(v.event(Event::Key(Key::StopUp)), Effect::Restart);
    assert!(v.wait_converged(Duration::from_secs(120)));
    assert!(v.denoise_line().is_none());

    // A scene that asks for denoising opens with D on.
    let text = scene_text(THIN).replace("seed = 3", "seed = 3\ndenoise = true # denoised");
    let mut v = Viewer::from_text(&text, "t", Overrides::default()).unwrap();
    v.set_denoiser(missing);
    assert_eq!(v.state.denoise, Some(crate::denoise::Quality::Fast));
    assert!(v.wait_denoised(Duration::from_secs(120)));
    assert_eq!(v.denoise_line().as_deref(), Some(error.as_str()));
    assert!(v.denoised().is_none());
    let dir = std::env::temp_dir().join(format!("dofray-view-nolib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.view.toml");
    v.write_scene_to(&path).unwrap();
    let written = std::fs::read_to_string(&path).unwrap();
    assert!(written.contains("denoise = true # denoised"), "{written}");
    // P saves the noisy pass (what is shown).
    let files = v.save_in(&dir).unwrap();
    assert!(
        !files[0].to_string_lossy().contains("denoised"),
        "{files:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `W` with `D` on writes `denoise = true` (the viewer's quality, "fast";
/// another quality by name), and the written scene loads and renders the
/// viewer's image; `D` off removes the file's key.
#[test]
fn w_with_d_on_writes_denoise_and_the_scene_loads() {
    use crate::denoise::Quality;
    let text = scene_text(THIN);
    let mut v = Viewer::from_text(&text, "t", Overrides::default()).unwrap();
    assert!(v.wait_converged(Duration::from_secs(120)));
    let dir = std::env::temp_dir().join(format!("dofray-view-wd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.view.toml");
    let write = |v: &Viewer| {
        v.write_scene_to(&path).unwrap();
        let written = std::fs::read_to_string(&path).unwrap();
        let again = crate::scene::build::load_scene_file(&path, &Overrides::default())
            .unwrap_or_else(|e| panic!("{e}\n{written}"));
        (written, again)
    };
    // What D sets (display only: no restart, the library not needed here).
    v.state.denoise = Some(Quality::Fast);
    let (written, again) = write(&v);
    assert!(written.contains("denoise = true"), "{written}");
    assert!(written.contains("# samples, kept by W"), "{written}");
    assert_eq!(again.settings.denoise, Some(Quality::High), "batch's true");
    let r = render::render(&again.scene, &again.settings, None).unwrap();
    assert!(r.pixels == v.full_frame().unwrap().image.pixels);
    // It opens with D on, at the viewer's quality.
    let reopened = Viewer::open(Some(&path), Overrides::default()).unwrap();
    assert_eq!(reopened.state.denoise, Some(Quality::Fast));
    drop(reopened);
    v.state.denoise = Some(Quality::Balanced);
    let (written, again) = write(&v);
    assert!(written.contains("denoise = \"balanced\""), "{written}");
    assert_eq!(again.settings.denoise, Some(Quality::Balanced));
    // Off: a file's `denoise = true` goes.
    let on = text.replace("seed = 3", "seed = 3\ndenoise = true");
    let mut v = Viewer::from_text(&on, "t", Overrides::default()).unwrap();
    v.state.denoise = None;
    let (written, again) = write(&v);
    assert!(!written.contains("denoise"), "{written}");
    assert_eq!(again.settings.denoise, None);
    std::fs::remove_dir_all(&dir).ok();
}
