//! The commands built on the library, as library code: `dofray render`,
//! `check`, `info`, `converge`, `view`, `merge` and `farm` each declare
//! their arguments (clap, flattening the scene's shared overrides),
//! validate their input, load the scene, run and return what to print (or
//! report it as events on the way), or an [`Error`] that carries its exit
//! code. The binary (src/main.rs) only parses arguments and prints.

pub mod check;
pub mod converge;
pub mod denoise;
pub mod error;
pub mod farm;
pub mod frames;
pub mod info;
pub mod lists;
pub mod render;
pub mod tiles;
pub mod view;

pub use error::{EXIT_BAD_INPUT, EXIT_FAILURE, Error, OutputRole, UsageError};

use crate::scene::build::{self as scene_build, LoadedScene, Overrides, SceneError};
use std::path::Path;

pub use crate::scene::demo::{DEMO_SCENE, scene_name};

/// Loads the scene file `scene`, or the built-in demo when `None` (named
/// `<demo>` in errors, assets relative to the current folder).
pub fn load_scene(scene: Option<&Path>, overrides: &Overrides) -> Result<LoadedScene, SceneError> {
    match scene {
        Some(p) => scene_build::load_scene_or_asset(p, overrides),
        None => {
            scene_build::load_scene_str(DEMO_SCENE, Path::new("<demo>"), Path::new("."), overrides)
        }
    }
}

/// [`load_scene`] for frame `frame` of an animated scene (`None`: frame 0,
/// or the still scene).
pub fn load_scene_frame(
    scene: Option<&Path>,
    overrides: &Overrides,
    frame: Option<u32>,
) -> Result<LoadedScene, SceneError> {
    match scene {
        Some(p) => scene_build::load_scene_file_frame(p, overrides, frame),
        None => scene_build::load_scene_str_frame(
            DEMO_SCENE,
            Path::new("<demo>"),
            Path::new("."),
            overrides,
            frame,
        ),
    }
}
