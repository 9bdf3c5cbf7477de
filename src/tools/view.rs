//! `dofray view`: opens the scene (or the demo) with the command line's
//! overrides in the interactive viewer ([`crate::view`]). The display is
//! checked before the scene is built, so a machine without one gets the
//! error at once.

use super::Error;
use crate::scene::build::Overrides;
use std::path::{Path, PathBuf};

/// The arguments of `dofray view`.
#[derive(Clone, Debug, clap::Args)]
pub struct ViewArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    pub scene: Option<PathBuf>,
    /// View the built-in depth-of-field demo scene.
    #[arg(long)]
    pub demo: bool,
    /// The scene's overrides; --spp is the target sample count.
    #[command(flatten)]
    pub overrides: Overrides,
}

/// Runs the viewer until the user quits.
#[cfg(feature = "viewer")]
pub fn run(scene: Option<&Path>, overrides: Overrides) -> Result<(), Error> {
    use crate::view::{Viewer, window};
    if window::display_name().is_none() {
        return Err(Error::NoWindow(window::WindowError::NoDisplay.to_string()));
    }
    let viewer = Viewer::open(scene, overrides)?;
    window::run(viewer).map_err(|e| Error::NoWindow(e.to_string()))
}

/// Without the `viewer` feature there is no window: says so.
#[cfg(not(feature = "viewer"))]
pub fn run(_scene: Option<&Path>, _overrides: Overrides) -> Result<(), Error> {
    Err(Error::NoWindow(
        "this dofray was built without the `viewer` feature, so `dofray view` cannot open a window (use `dofray render` to render to a file)".into(),
    ))
}
