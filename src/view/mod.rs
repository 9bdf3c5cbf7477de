//! `dofray view`: the interactive viewer, as a window-independent core.
//!
//! - [`state`]: the parameters (lens model, aperture, focus, sampler,
//!   aperture shape, view mode, camera placement), applied to the scene
//!   description so the scene builder validates them;
//! - [`input`]: events (keys, clicks, wheel, drags) → parameter changes;
//! - [`schedule`]: the progressive passes on a worker thread (preview, then
//!   doubling sample counts), through [`crate::render::Progressive`];
//! - [`hud`]: the image in its view mode and the HUD text, composed into a
//!   `0x00RRGGBB` buffer;
//! - [`pick`]: depth and CoC under the cursor, and the click's autofocus;
//! - [`save`]: `P` (image + AOVs) and `W` (`NAME.view.toml`);
//! - [`source`]: the scene text rebuilt for every change;
//! - [`denoise`]: `D`, the latest pass denoised on a thread of its own.
//!
//! [`Viewer`] ties them together; a window front end (the `viewer`
//! feature's `window`, minifb) only turns its events into [`input::Event`]s,
//! calls [`Viewer::event`] and [`Viewer::poll`], and shows
//! [`Viewer::compose`].

pub mod denoise;
pub mod hud;
pub mod input;
pub mod pick;
#[cfg(feature = "viewer")]
pub mod pointer;
pub mod save;
pub mod schedule;
pub mod source;
pub mod state;
#[cfg(feature = "viewer")]
pub mod visible;
#[cfg(feature = "viewer")]
pub mod window;

use crate::camera::{LensModel, Sensor};
use crate::scene::build::{LoadedScene, Overrides, SceneError};
use denoise::{DenoiseWorker, Denoised, Find, Outcome};
use input::{Effect, Event, Key};
use schedule::{Frame, Message, Stage, Worker};
use source::Source;
use state::{ViewState, is_progressive};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The viewer: its state, the scene as last built, the render worker and
/// the latest frame.
pub struct Viewer {
    source: Arc<Source>,
    /// The state as shown (or being rendered).
    pub state: ViewState,
    /// The scene's own state (`R`).
    initial: ViewState,
    /// The last state whose scene was built: a refused change goes back
    /// to it.
    last_good: ViewState,
    sensor: Sensor,
    worker: Worker,
    generation: u64,
    /// When the current job was submitted.
    submitted: Instant,
    /// Seconds from the last change to its first frame (the preview).
    pub latency: Option<f64>,
    /// The latest frame of the current job (or of an earlier one until the
    /// current one has shown one).
    frame: Option<Arc<Frame>>,
    /// The latest full-resolution frame of the current job.
    full: Option<Arc<Frame>>,
    /// The full-resolution scene of the current state, for picking.
    scene: Arc<LoadedScene>,
    /// Pixel under the cursor, film coordinates.
    pub cursor: Option<(u32, u32)>,
    /// A message for the HUD (what was saved, what was refused).
    pub message: Option<String>,
    /// Where `D` finds the library ([`denoise::shared`], or a test's).
    find: Find,
    /// The denoiser, once `D` (or the scene's `[render] denoise`) asked
    /// for it.
    lib: Lib,
    /// The latest denoised pass (shown while `D` is on and it is of the
    /// current job).
    denoised: Option<Arc<Denoised>>,
    /// Why the current job's last denoise failed.
    denoise_failed: Option<String>,
    /// Seconds from the last change to its first denoised frame.
    pub denoise_latency: Option<f64>,
}

/// The denoiser: not asked for yet, running, or why it cannot run (the
/// [`crate::denoise::DenoiseError`]'s text).
enum Lib {
    Unasked,
    Ready(DenoiseWorker),
    Missing(String),
}

impl Viewer {
    /// Opens `scene` (the demo when `None`) with the command line's
    /// `overrides` and starts rendering it.
    pub fn open(scene: Option<&Path>, overrides: Overrides) -> Result<Viewer, SceneError> {
        let (source, loaded) = Source::open(scene, overrides)?;
        Ok(Self::start(source, loaded))
    }

    /// A viewer of a scene held in memory ([`Source::from_text`]).
    pub fn from_text(text: &str, name: &str, overrides: Overrides) -> Result<Viewer, SceneError> {
        let (source, loaded) = Source::from_text(text, name, overrides)?;
        Ok(Self::start(source, loaded))
    }

    /// Where `D` finds the library from now on (the default:
    /// [`denoise::shared`], the search of `dofray render --denoise`); for
    /// tests. A library already loaded is kept.
    pub fn set_denoiser(&mut self, find: Find) {
        self.find = find;
        if matches!(self.lib, Lib::Missing(_)) {
            self.lib = Lib::Unasked;
        }
    }

    fn start(source: Source, loaded: LoadedScene) -> Viewer {
        let state =
            ViewState::of_scene(&loaded.scene, &loaded.description, loaded.settings.sampler);
        let source = Arc::new(source);
        let sensor = *loaded.scene.camera.sensor();
        let mut v = Viewer {
            worker: Worker::start(source.clone()),
            source,
            initial: state.clone(),
            last_good: state.clone(),
            state,
            sensor,
            generation: 0,
            submitted: Instant::now(),
            latency: None,
            frame: None,
            full: None,
            scene: Arc::new(loaded),
            cursor: None,
            message: None,
            find: denoise::shared(),
            lib: Lib::Unasked,
            denoised: None,
            denoise_failed: None,
            denoise_latency: None,
        };
        v.restart();
        v
    }

    /// Width and height of the film (and window), pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.source.film.0, self.source.film.1)
    }

    /// The scene as last built for the state (full resolution).
    pub fn scene(&self) -> &LoadedScene {
        &self.scene
    }

    /// The latest full-resolution frame of the current state.
    pub fn full_frame(&self) -> Option<&Frame> {
        self.full.as_deref()
    }

    /// The latest frame shown (preview or full resolution).
    pub fn frame(&self) -> Option<&Frame> {
        self.frame.as_deref()
    }

    /// The current job's generation (one more per restart).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Starts rendering the state from zero samples.
    fn restart(&mut self) {
        self.generation += 1;
        self.submitted = Instant::now();
        self.latency = None;
        self.full = None;
        self.denoise_failed = None;
        self.denoise_latency = None;
        self.worker.submit(self.generation, self.state.clone());
    }

    /// The denoiser, found on first use ([`Viewer::set_denoiser`]); the
    /// reason when there is none.
    fn denoiser(&mut self) -> Result<&DenoiseWorker, String> {
        if matches!(self.lib, Lib::Unasked) {
            self.lib = match (self.find)() {
                Ok(d) => Lib::Ready(DenoiseWorker::start(d, self.worker.hold())),
                Err(e) => Lib::Missing(e),
            };
        }
        match &self.lib {
            Lib::Ready(w) => Ok(w),
            Lib::Missing(e) => Err(e.clone()),
            Lib::Unasked => unreachable!("asked above"),
        }
    }

    /// With `D` on, hands the latest full-resolution pass of the current
    /// job to the denoise thread (which keeps only the newest).
    fn request_denoise(&mut self) {
        let (Some(q), Some(f)) = (self.state.denoise, self.full.clone()) else {
            return;
        };
        if f.generation != self.generation {
            return;
        }
        let generation = self.generation;
        if let Ok(w) = self.denoiser() {
            w.submit(generation, f, q);
        }
    }

    /// The denoised pass shown: `D` on and one of the current job.
    pub fn denoised(&self) -> Option<&Denoised> {
        self.state.denoise?;
        self.denoised
            .as_deref()
            .filter(|d| d.generation == self.generation)
    }

    /// Whether the denoised frame of the current job's latest pass is in
    /// (or its denoise failed, or there is no library, or `D` is off).
    pub fn denoise_settled(&self) -> bool {
        if self.state.denoise.is_none()
            || self.denoise_failed.is_some()
            || matches!(self.lib, Lib::Missing(_))
        {
            return true;
        }
        match (self.denoised(), self.full.as_deref()) {
            (Some(d), Some(f)) => d.source.stage == f.stage,
            _ => false,
        }
    }

    /// Waits at most `timeout` until the current job has converged and its
    /// last pass is denoised ([`Viewer::denoise_settled`]).
    pub fn wait_denoised(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            self.poll();
            if !self.busy() && self.denoise_settled() {
                return true;
            }
            if Instant::now() >= end {
                return false;
            }
            if self.busy() {
                self.wait_frame(Duration::from_millis(5).min(end - Instant::now()));
            } else {
                std::thread::sleep(Duration::from_millis(2));
            }
        }
    }

    /// Waits at most `timeout` for the current job's first denoised frame.
    pub fn wait_first_denoised(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            self.poll();
            if self.denoised().is_some() || self.denoise_failed.is_some() {
                return self.denoised().is_some();
            }
            if Instant::now() >= end || matches!(self.lib, Lib::Missing(_)) {
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Whether the current job still renders (not converged, or its first
    /// frame not in yet).
    pub fn busy(&self) -> bool {
        match &self.frame {
            Some(f) if f.generation == self.generation => !f.last,
            _ => true,
        }
    }

    /// Pauses (`true`) or resumes (`false`) the render, e.g. while the
    /// window is hidden ([`Worker::set_paused`]): not a change, the
    /// accumulation goes on where it stopped and the generation stays.
    pub fn set_paused(&mut self, paused: bool) {
        self.worker.set_paused(paused);
    }

    /// Whether the render is paused ([`Viewer::set_paused`]).
    pub fn paused(&self) -> bool {
        self.worker.paused()
    }

    /// Applies an input event; a change restarts the accumulation. Returns
    /// what the event asked for ([`Effect::Save`], [`Effect::WriteScene`]
    /// and [`Effect::Quit`] are the caller's; [`Viewer::save`] and
    /// [`Viewer::write_scene`] do the first two).
    pub fn event(&mut self, event: Event) -> Effect {
        let scene = self.scene.clone();
        let mut effect = input::handle(
            &mut self.state,
            &self.initial,
            &self.sensor,
            event,
            &|x, y| pick::focus_at(&scene.scene, x, y),
        );
        if event == Event::Key(Key::Denoise) && self.state.denoise.is_some() {
            // On: without a library, the reason, and nothing changes.
            match self.denoiser() {
                Ok(_) => {
                    self.message = None;
                    self.request_denoise();
                }
                Err(e) => {
                    self.state.denoise = None;
                    effect = Effect::Refused(e);
                }
            }
        }
        match &effect {
            Effect::Restart => {
                self.message = None;
                self.restart()
            }
            Effect::Refused(m) => self.message = Some(m.clone()),
            Effect::Save => {
                self.message = Some(match self.save() {
                    Ok(files) => format!(
                        "saved {}",
                        files
                            .iter()
                            .map(|p| p.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    Err(e) => format!("not saved: {e}"),
                })
            }
            Effect::WriteScene => {
                self.message = Some(match self.write_scene() {
                    Ok(p) => format!("wrote {}", p.display()),
                    Err(e) => format!("not written: {e}"),
                })
            }
            Effect::StepFrame(delta) => {
                let delta = *delta;
                self.step_frame(delta)
            }
            Effect::Nothing | Effect::Redraw | Effect::Quit => {}
        }
        effect
    }

    /// Shows the frame `delta` frames on (wrapping around) of an animated
    /// scene: the camera and lens become that frame's (the animation's
    /// values), the view mode, sampler, aperture choice, HUD and key map
    /// stay. A still scene says so in the HUD.
    fn step_frame(&mut self, delta: i32) {
        let Some(frames) = self.source.frames else {
            self.message = Some("not an animated scene: no frames to step through".into());
            return;
        };
        let k =
            (i64::from(self.state.frame) + i64::from(delta)).rem_euclid(i64::from(frames)) as u32;
        let loaded = match self.source.load_frame(k) {
            Ok(l) => l,
            Err(e) => {
                self.message = Some(format!("frame {k} refused: {e}"));
                return;
            }
        };
        let s = &self.state;
        let mut state = ViewState::of_scene(&loaded.scene, &loaded.description, s.sampler);
        state.frame = k;
        let frame_state = state.clone();
        state.view_mode = s.view_mode;
        state.aperture = s.aperture;
        state.hud = s.hud;
        state.help = s.help;
        state.denoise = s.denoise;
        self.initial = frame_state;
        self.last_good = state.clone();
        self.state = state;
        self.sensor = *loaded.scene.camera.sensor();
        self.scene = Arc::new(loaded);
        self.message = Some(format!("frame {k} of 0-{}", frames - 1));
        self.restart();
    }

    /// Takes the frames the worker has sent; `true` if one of the current
    /// job arrived (the window is to be redrawn).
    pub fn poll(&mut self) -> bool {
        let mut new = false;
        while let Some(m) = self.worker.try_recv() {
            new |= self.take(m);
        }
        let mut outcomes = Vec::new();
        if let Lib::Ready(w) = &self.lib {
            while let Some(o) = w.try_recv() {
                outcomes.push(o);
            }
        }
        for o in outcomes {
            new |= self.take_denoised(o);
        }
        new
    }

    /// A denoise result; `true` if it is to be shown.
    fn take_denoised(&mut self, o: Outcome) -> bool {
        match o {
            Outcome::Done(d) if d.generation == self.generation => {
                if self.denoise_latency.is_none() {
                    self.denoise_latency = Some(self.submitted.elapsed().as_secs_f64());
                }
                self.denoised = Some(Arc::from(d));
                self.state.denoise.is_some()
            }
            Outcome::Failed { generation, error } if generation == self.generation => {
                self.denoise_failed = Some(error);
                self.state.denoise.is_some()
            }
            Outcome::Done(_) | Outcome::Failed { .. } => false,
        }
    }

    /// Waits at most `timeout` for a frame of the current job.
    pub fn wait_frame(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            match self.worker.recv_timeout(left) {
                Some(m) => {
                    if self.take(m) {
                        return true;
                    }
                }
                None => return false,
            }
        }
    }

    /// Waits at most `timeout` until the current job has converged.
    pub fn wait_converged(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        while self.busy() {
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() || !self.wait_frame(left) {
                return !self.busy();
            }
        }
        true
    }

    fn take(&mut self, m: Message) -> bool {
        match m {
            Message::Frame(f) if f.generation == self.generation => {
                if f.stage == Stage::Preview {
                    self.latency = Some(self.submitted.elapsed().as_secs_f64());
                }
                self.scene = f.scene.clone();
                self.last_good = self.state.clone();
                let f: Arc<Frame> = Arc::from(f);
                let pass = matches!(f.stage, Stage::Pass { .. });
                if pass {
                    self.full = Some(f.clone());
                }
                self.frame = Some(f);
                if pass {
                    self.request_denoise();
                }
                true
            }
            Message::Failed { generation, error } if generation == self.generation => {
                self.message = Some(format!("refused: {error}"));
                if self.state == self.last_good {
                    // Nothing valid to go back to (the scene's own state
                    // is refused): keep the message, render nothing.
                    return false;
                }
                self.state = self.state.with_display_of(&self.last_good);
                self.restart();
                false
            }
            Message::Frame(_) | Message::Failed { .. } => false,
        }
    }

    /// `P`: saves the latest full-resolution frame into the current folder
    /// as PNG, with the AOV layers (depth, CoC) in `NAME.aovs.exr`
    /// ([`save::save_name`]); with `D` on, what is shown: the denoised
    /// pass (`NAME…-Nspp-denoised.png`), its noisy beauty kept as the layer
    /// `noisy` beside the guides ([`denoise::layered`]). Returns the files
    /// written.
    pub fn save(&self) -> Result<Vec<PathBuf>, String> {
        self.save_in(Path::new("."))
    }

    /// [`Viewer::save`] into `dir`.
    pub fn save_in(&self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let denoised = self.denoised();
        let f = match denoised {
            Some(d) => &d.source,
            None => self
                .full
                .as_deref()
                .ok_or("no full-resolution pass yet: wait a moment")?,
        };
        let Stage::Pass { spp, .. } = f.stage else {
            unreachable!("full frames are passes")
        };
        let mut name = save::save_name(
            &self.source.name,
            &self.state,
            self.state.f_number(&self.sensor),
            spp,
            "png",
        );
        if denoised.is_some() {
            name = name.replace(".png", "-denoised.png");
        }
        save::save_image(f, denoised, &dir.join(name)).map_err(|e| e.to_string())
    }

    /// `W`: writes the shown camera and lens into `NAME.view.toml`
    /// ([`save::view_scene_path`]). Returns the path.
    pub fn write_scene(&self) -> Result<PathBuf, String> {
        let path = save::view_scene_path(self.source.path.as_deref(), &self.source.name);
        self.write_scene_to(&path)?;
        Ok(path)
    }

    /// [`Viewer::write_scene`] to `path`.
    pub fn write_scene_to(&self, path: &Path) -> Result<(), String> {
        let text = self
            .source
            .text_of(&self.state)
            .map_err(|e| e.to_string())?;
        save::write_scene(path, &text)
    }

    /// What the window shows: the latest frame in the view mode, scaled to
    /// the film size, with the HUD and the key map when on (`0x00RRGGBB`).
    pub fn compose(&self) -> Vec<u32> {
        let (w, h) = self.size();
        let image = match (self.denoised(), &self.frame) {
            (Some(d), _) => Some(&d.image),
            (None, Some(f)) => Some(&f.image),
            (None, None) => None,
        };
        let mut buf = match (image, &self.frame) {
            (Some(image), Some(f)) => hud::compose_image(
                image,
                self.state.view_mode,
                f.settings.view,
                pick::IN_FOCUS_PX,
                w,
                h,
            ),
            _ => vec![0; w as usize * h as usize],
        };
        if self.state.hud {
            hud::draw_text_box(&mut buf, w, 8, 8, &self.hud_lines());
        }
        if self.state.help {
            hud::draw_text_box(&mut buf, w, w as i64 / 2 - 150, 8, &help_lines());
        }
        buf
    }

    /// The HUD's lines: lens, focus, the pixel under the cursor, progress.
    pub fn hud_lines(&self) -> Vec<String> {
        let s = &self.state;
        let cam = &self.scene.scene.camera;
        let mut l = Vec::new();
        let lens = match s.model {
            LensModel::Pinhole => "pinhole".to_string(),
            LensModel::Thin => format!(
                "thin lens, {} aperture",
                s.aperture.map_or("scene's", |a| a.name())
            ),
            LensModel::Realistic => format!(
                "realistic lens, {} stop",
                s.aperture.map_or("scene's", |a| a.name())
            ),
            LensModel::ImagePlane => format!(
                "image-plane model, grid {:.1} px, jitter {}",
                s.aperture_pixels(cam.fov_y() as f64, cam.height()),
                if s.jitter { "on" } else { "off" }
            ),
        };
        l.push(format!("{lens} | view: {}", s.view_mode.name()));
        l.push(format!(
            "focal length {:.1} mm",
            self.sensor.focal_length_mm
        ));
        if s.model != LensModel::Pinhole {
            l.push(format!(
                "f/{:.2}, aperture radius {:.4}, focus {:.3}",
                s.f_number(&self.sensor),
                s.aperture_radius,
                s.focus_distance
            ));
        }
        if let Some(p) = self.cursor.and_then(|(x, y)| self.pick(x, y)) {
            l.push(format!(
                "cursor [{}, {}]: depth {:.3}, CoC {:.2} px, {}",
                p.x,
                p.y,
                p.sample.depth,
                p.sample.coc,
                p.side().name()
            ));
        }
        let sampler = s.effective_sampler();
        let sampler = if is_progressive(sampler) {
            sampler.name().to_string()
        } else {
            format!("{} (target spp in one pass)", sampler.name())
        };
        match self.frame.as_deref() {
            Some(f) if f.generation == self.generation => {
                let progress = match f.stage {
                    Stage::Preview => "preview".to_string(),
                    Stage::Pass { spp, target } => format!("{spp}/{target} spp"),
                };
                l.push(format!(
                    "{progress}, {sampler}, {:.2} Msamples/s, {:.0} ms/pass{}",
                    f.samples_per_second / 1e6,
                    f.pass_seconds * 1e3,
                    if f.last { ", converged" } else { "" }
                ));
            }
            _ => l.push(format!("rendering…, {sampler}")),
        }
        if let Some(line) = self.denoise_line() {
            l.push(line);
        }
        if let Some(m) = &self.message {
            l.push(m.clone());
        }
        l.push("? or H: keys".into());
        l
    }

    /// The HUD's line of `D` (none while off): the denoised pass's
    /// samples, the quality and the library's time, or why there is none.
    pub fn denoise_line(&self) -> Option<String> {
        let q = self.state.denoise?;
        if let Lib::Missing(e) = &self.lib {
            return Some(e.clone());
        }
        if let Some(e) = &self.denoise_failed {
            return Some(e.clone());
        }
        Some(match self.denoised() {
            Some(d) => {
                let spp = match d.source.stage {
                    Stage::Pass { spp, .. } => spp,
                    Stage::Preview => 0,
                };
                format!(
                    "denoised ({}, {spp} spp), {:.0} ms",
                    q.name(),
                    d.seconds * 1e3
                )
            }
            None => format!("denoise ({}): waiting for the first pass", q.name()),
        })
    }

    /// What pixel `(x, y)` sees in the current scene (the HUD's cursor
    /// line).
    pub fn pick(&self, x: u32, y: u32) -> Option<pick::Pick> {
        pick::pick(&self.scene.scene, x, y)
    }
}

/// The longest help line, characters: entries of [`input::KEY_MAP`]
/// share a line, `; ` between them, up to this.
const HELP_LINE_CHARS: usize = 60;

/// The key map (`?` / `H`): [`input::KEY_MAP`]'s entries as `input:
/// what it does`, packed into lines of at most 60 characters
/// (`HELP_LINE_CHARS`; an entry longer than that has a line of its own).
pub fn help_lines() -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for (key, action) in input::KEY_MAP {
        let item = format!("{key}: {action}");
        let fits = |l: &String| l.chars().count() + 2 + item.chars().count() <= HELP_LINE_CHARS;
        if let Some(line) = lines.last_mut().filter(|l| fits(l)) {
            line.push_str("; ");
            line.push_str(&item);
        } else {
            lines.push(item);
        }
    }
    lines
}

#[cfg(test)]
mod tests;
