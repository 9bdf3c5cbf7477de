//! `dofray info`: the camera in world units and mm, and each shape's
//! circle of confusion ([`crate::camera::optics::camera_report`]).

use super::{Error, UsageError, frames};
use crate::camera::optics;
use crate::scene::build::{self as scene_build, Overrides};
use std::path::{Path, PathBuf};

/// The arguments of `dofray info`.
#[derive(Clone, Debug, clap::Args)]
// The field docs are the help text, where `[animation]` and `[film]` are
// the scene's tables, not links.
#[allow(rustdoc::broken_intra_doc_links)]
pub struct InfoArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    #[arg(required_unless_present_any = ["lenses", "denoiser"])]
    pub scene: Option<PathBuf>,
    /// List the built-in lens prescriptions (for `model = "realistic"`)
    /// with their paraxial focal length, f-number and source.
    #[arg(long, conflicts_with = "scene")]
    pub lenses: bool,
    /// Which Open Image Denoise library `--denoise` uses: the search path,
    /// the library and version found, the device (docs/denoising.md).
    #[arg(long, conflicts_with_all = ["scene", "lenses"])]
    pub denoiser: bool,
    /// Acceptable circle of confusion, pixels.
    #[arg(long, default_value_t = 1.0)]
    pub coc_px: f64,
    /// Report frame K of the scene's [animation] (default: frame 0).
    #[arg(long, value_name = "K", conflicts_with = "frames")]
    pub frame: Option<u32>,
    /// Print a table of every frame of the scene's [animation]: time (s),
    /// focus distance, f-number, focal length (mm), field of view.
    #[arg(long)]
    pub frames: bool,
    #[command(flatten)]
    pub overrides: Overrides,
}

/// `dofray info`: the text to print: the denoiser (`--denoiser`), the lens
/// list (`--lenses`), the frames table (`--frames`) or the report of a
/// frame of the scene.
pub fn run(args: &InfoArgs) -> Result<String, Error> {
    if args.denoiser {
        return denoiser();
    }
    match &args.scene {
        Some(scene) if !args.lenses && args.frames => frames_table(scene, &args.overrides),
        Some(scene) if !args.lenses => {
            report_frame(scene, args.coc_px, &args.overrides, args.frame)
        }
        Some(_) | None => Ok(lenses()),
    }
}

/// The report of the scene file `path` for an acceptable circle of
/// confusion of `coc_px` pixels (> 0), with `overrides` applied.
pub fn report(path: &Path, coc_px: f64, overrides: &Overrides) -> Result<String, Error> {
    report_frame(path, coc_px, overrides, None)
}

/// [`report`] of frame `frame` of an animated scene (`None`: frame 0, or
/// the still scene), headed by the frame and its time.
pub fn report_frame(
    path: &Path,
    coc_px: f64,
    overrides: &Overrides,
    frame: Option<u32>,
) -> Result<String, Error> {
    if !(coc_px.is_finite() && coc_px > 0.0) {
        return Err(UsageError::CocPx(coc_px).into());
    }
    let l = load_frame(path, overrides, frame)?;
    let head = match l.frame {
        Some(f) => format!(
            "frame {} of {} (0 to {}), t = {:.4} s at {} fps\n",
            f.frame,
            f.frames,
            f.frames - 1,
            f.time_s(),
            f.fps
        ),
        None => String::new(),
    };
    let shapes: Vec<(Option<String>, (f32, f32))> = l
        .scene
        .shapes
        .iter()
        .map(|s| s.name.clone())
        .zip(l.shape_depths.iter().copied())
        .collect();
    Ok(head + &optics::camera_report(&l.scene.camera, coc_px, &shapes))
}

/// Loads frame `frame`, after checking it against the animation as
/// `render --frame` does (a usage error naming the flag).
fn load_frame(
    path: &Path,
    overrides: &Overrides,
    frame: Option<u32>,
) -> Result<scene_build::LoadedScene, Error> {
    if let Some(k) = frame {
        match scene_build::animation_frames_of_file(path)? {
            None => {
                frames::frames(frames::FrameSelection::One(k), None)?;
            }
            Some(n) if (1..=i64::from(u32::MAX)).contains(&n) => {
                frames::frames(frames::FrameSelection::One(k), Some(n as u32))?;
            }
            // An invalid count: the build names the key.
            Some(_) => {}
        }
    }
    Ok(scene_build::load_scene_file_frame(path, overrides, frame)?)
}

/// `dofray info --frames`: one line per frame of the scene's animation:
/// frame, time (s), focus distance (world units), f-number, focal length
/// (mm) and vertical field of view (degrees). Each frame is built as
/// `render --frame` builds it (so the focus of `focus_on` keys and the
/// dolly zoom are the ones rendered).
pub fn frames_table(path: &Path, overrides: &Overrides) -> Result<String, Error> {
    use std::fmt::Write;
    let n = match scene_build::animation_frames_of_file(path)? {
        None => {
            return Err(UsageError::Frames(
                "--frames: the scene has no [animation] (only an animated scene has frames)".into(),
            )
            .into());
        }
        // An invalid count: the build names the key.
        Some(n) if n < 1 || n > i64::from(u32::MAX) => {
            scene_build::load_scene_file(path, overrides)?;
            return Ok(String::new());
        }
        Some(n) => n as u32,
    };
    let mut o =
        String::from("frame   time_s  focus_distance  f_number  focal_length_mm  fov_deg\n");
    for k in 0..n {
        let l = scene_build::load_scene_file_frame(path, overrides, Some(k))?;
        let cam = &l.scene.camera;
        let f = l.frame.expect("an animated scene's frame");
        let fov = cam.fov_y().to_degrees();
        let f_mm = cam.sensor().focal_length_mm;
        match optics::dof_figures(cam, 1.0) {
            Some(d) => {
                let _ = writeln!(
                    o,
                    "{k:>5} {:>8.4} {:>15.6} {:>9.3} {:>16.3} {:>8.3}",
                    f.time_s(),
                    d.focus_distance,
                    d.f_number,
                    f_mm,
                    fov
                );
            }
            None => {
                let _ = writeln!(
                    o,
                    "{k:>5} {:>8.4} {:>15} {:>9} {:>16.3} {:>8.3}",
                    f.time_s(),
                    "-",
                    "pinhole",
                    f_mm,
                    fov
                );
            }
        }
    }
    Ok(o)
}

/// The text of `dofray info --lenses`: each built-in prescription's name,
/// paraxial focal length and f-number (at its full stop), surfaces and
/// source.
pub fn lenses() -> String {
    use crate::camera::realistic::{paraxial, prescription};
    use std::fmt::Write;
    let mut o = String::from(
        "built-in lens prescriptions ([camera.lens] model = \"realistic\", prescription = NAME):\n",
    );
    for (name, _) in prescription::BUILT_IN {
        let p = prescription::built_in(name).expect("a built-in lens");
        let n = paraxial::indices(&p, None);
        let stop = p.surfaces[p.stop].semi_aperture_mm;
        let (efl, f_number) = match paraxial::Paraxial::new(&p, &n, stop) {
            Some(a) => (
                format!("{:.2} mm", a.efl_mm),
                format!("f/{:.2}", a.f_number()),
            ),
            None => ("afocal".into(), "-".into()),
        };
        let _ = writeln!(
            o,
            "  {name:<20} EFL {efl:>10}  widest {f_number:<7} {:>2} surfaces  {}\n  {:<20} source: {}",
            p.surfaces.len(),
            p.name,
            "",
            p.source
        );
    }
    o
}

/// `dofray info --denoiser`: each place of the search path
/// ([`crate::denoise::search_path`]) and whether a file is there, then the
/// library found (version, device); no library is the
/// [`crate::denoise::DenoiseError`] that `--denoise` would give.
pub fn denoiser() -> Result<String, Error> {
    use crate::denoise::{Denoiser, search_path};
    let mut s = String::from("Open Image Denoise search path (first that loads is used):\n");
    for (path, what) in search_path() {
        let state = if path.components().count() == 1 {
            "the loader searches it"
        } else if path.is_file() {
            "present"
        } else {
            "absent"
        };
        s += &format!("  {:<26} {} ({state})\n", what, path.display());
    }
    let d = Denoiser::find()?;
    s += &format!("using: {}\n", d.describe());
    Ok(s)
}
