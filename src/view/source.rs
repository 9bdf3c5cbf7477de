//! The scene the viewer shows, as text: it is built again through the scene
//! builder for every change ([`Source::build`]). The command line's
//! overrides and the viewer's state are laid over the file's description,
//! written into a copy of the file's text (the text `W` saves,
//! [`save::edited_scene_text`]), and that text is built as `dofray render`
//! builds a file: the viewer's camera and lens are validated exactly as a
//! scene file's, and `W` writes what was rendered.

use super::save;
use super::schedule::PREVIEW_BLOCK;
use super::state::ViewState;
use crate::scene::build::{self, LoadedScene, Overrides, SceneError};
use crate::scene::demo::{DEMO_SCENE, scene_name};
use crate::scene::file::{self as scene_file, SceneDescription};
use std::path::{Path, PathBuf};

/// A scene file (or the demo) with the command line's overrides.
pub struct Source {
    /// The file's text.
    pub text: String,
    /// The scene file; `None` for the demo.
    pub path: Option<PathBuf>,
    /// Relative asset paths resolve against this folder.
    pub base_dir: PathBuf,
    pub overrides: Overrides,
    /// The name saved files are derived from ([`scene_name`]).
    pub name: String,
    /// Full-resolution film: width and height (pixels), vertical field of
    /// view (radians). Set by [`Source::open`].
    pub film: (u32, u32, f64),
    /// Frames of the scene's `[animation]`; `None` for a still scene.
    pub frames: Option<u32>,
    /// Whether `text` was generated for an asset file given on its own
    /// (`dofray view model.glb`): its lines mean nothing to the user, so
    /// errors name the file without a position.
    pub generated: bool,
}

impl Source {
    /// Reads `path` (the demo when `None`) and builds it once with
    /// `overrides`: the scene as the file gives it, and the source.
    pub fn open(
        path: Option<&Path>,
        overrides: Overrides,
    ) -> Result<(Source, LoadedScene), SceneError> {
        let generated = path.is_some_and(|p| crate::import::Importer::from_path(p).is_some());
        let (text, base_dir) = match path {
            Some(p) if generated => (
                crate::scene::build::asset_scene_text(p)?.0,
                p.parent().unwrap_or(Path::new(".")).to_path_buf(),
            ),
            Some(p) => {
                let text = build::read_scene_text(p)?;
                (text, p.parent().unwrap_or(Path::new(".")).to_path_buf())
            }
            None => (DEMO_SCENE.to_string(), PathBuf::from(".")),
        };
        let mut source = Source {
            text,
            path: path.map(Path::to_path_buf),
            base_dir,
            overrides,
            name: scene_name(path),
            film: (0, 0, 0.0),
            frames: None,
            generated,
        };
        let loaded = source.first_load()?;
        Ok((source, loaded))
    }

    /// Builds the scene as the file gives it (frame 0 of an animation),
    /// and records its film and frame count.
    fn first_load(&mut self) -> Result<LoadedScene, SceneError> {
        if self.overrides.width.is_some() != self.overrides.height.is_some() {
            // A lone --width or --height keeps the scene's aspect ratio, a
            // rule of the flags: the file's text written with one side
            // would not. The builder resolves the other side once (one
            // more build, only then), and both are written from then on.
            let r =
                build::load_scene_str(&self.text, &self.file(), &self.base_dir, &self.overrides)
                    .map_err(|e| self.located(e))?;
            self.overrides.width = Some(i64::from(r.settings.width));
            self.overrides.height = Some(i64::from(r.settings.height));
        }
        let loaded = self.load(&self.overrides, 0, &|_| {})?;
        let c = &loaded.scene.camera;
        self.film = (c.width(), c.height(), c.fov_y() as f64);
        self.frames = loaded.frame.map(|f| f.frames);
        Ok(loaded)
    }

    /// Frame `frame` of the scene as the file gives it (the viewer's state
    /// not applied): the state of a frame step starts from it.
    pub fn load_frame(&self, frame: u32) -> Result<LoadedScene, SceneError> {
        self.load(&self.overrides, frame, &|_| {})
    }

    /// A scene held in memory, named `<inline>`, assets relative to the
    /// current folder, saved files named after `name`; built once like
    /// [`Source::open`]. For tests and embedding.
    pub fn from_text(
        text: &str,
        name: &str,
        overrides: Overrides,
    ) -> Result<(Source, LoadedScene), SceneError> {
        let mut source = Source {
            text: text.to_string(),
            path: None,
            base_dir: PathBuf::from("."),
            overrides,
            name: name.to_string(),
            film: (0, 0, 0.0),
            frames: None,
            generated: false,
        };
        let loaded = source.first_load()?;
        Ok((source, loaded))
    }

    /// The file's name in errors.
    pub fn file(&self) -> PathBuf {
        self.path.clone().unwrap_or_else(|| {
            PathBuf::from(if self.name == scene_name(None) {
                "<demo>"
            } else {
                "<inline>"
            })
        })
    }

    /// The file's text with `overrides` and `edit` (the viewer's state)
    /// written in ([`save::edited_scene_text`]).
    fn edited_text(
        &self,
        overrides: &Overrides,
        edit: &dyn Fn(&mut SceneDescription),
    ) -> Result<String, SceneError> {
        let fail = |message: String| SceneError {
            file: self.file(),
            position: None,
            key: None,
            message,
        };
        let file = scene_file::parse(&self.text).map_err(|e| fail(e.message))?;
        let (mut shown, _) = overrides.layer(&file);
        edit(&mut shown);
        save::edited_scene_text(&self.text, &shown).map_err(fail)
    }

    /// The scene text of `state` at full resolution: what `W` writes, and
    /// what the viewer renders.
    pub fn text_of(&self, state: &ViewState) -> Result<String, SceneError> {
        let (_, h, fov) = self.film;
        self.edited_text(&self.overrides, &|d| state.apply(d, fov, h))
    }

    /// Builds frame `frame` (ignored for a still scene) of the file's
    /// text with `overrides` and `edit` (the viewer's state) written in.
    fn load(
        &self,
        overrides: &Overrides,
        frame: u32,
        edit: &dyn Fn(&mut SceneDescription),
    ) -> Result<LoadedScene, SceneError> {
        let text = self.edited_text(overrides, edit)?;
        // Every flag's value is in the text now; only the thread count
        // (which changes no pixel) stays a flag.
        let threads = Overrides {
            threads: overrides.threads,
            warnings: overrides.warnings,
            ..Overrides::default()
        };
        let frame = self.frames.is_some().then_some(frame);
        build::load_scene_str_frame(&text, &self.file(), &self.base_dir, &threads, frame)
            .map_err(|e| self.located(e))
    }

    /// A build error as the user reads it: an asset given on its own has
    /// no lines to point at (its scene text is generated).
    fn located(&self, mut e: SceneError) -> SceneError {
        if self.generated {
            e.position = None;
        }
        e
    }

    /// Size of the preview film, pixels: `⌈w/4⌉ × ⌈h/4⌉`.
    pub fn preview_size(&self) -> (u32, u32) {
        (
            self.film.0.div_ceil(PREVIEW_BLOCK),
            self.film.1.div_ceil(PREVIEW_BLOCK),
        )
    }

    /// The scene with `state` applied: at full resolution, or at the
    /// preview's (`preview`).
    pub fn build(&self, state: &ViewState, preview: bool) -> Result<LoadedScene, SceneError> {
        let (_, h, fov) = self.film;
        if preview {
            let (pw, ph) = self.preview_size();
            let o = Overrides {
                width: Some(pw as i64),
                height: Some(ph as i64),
                ..self.overrides.clone()
            };
            self.load(&o, state.frame, &|d| state.apply(d, fov, ph))
        } else {
            self.load(&self.overrides, state.frame, &|d| state.apply(d, fov, h))
        }
    }
}
