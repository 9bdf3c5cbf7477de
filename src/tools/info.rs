//! `dofray info`: the camera in world units and mm, and each shape's
//! circle of confusion ([`crate::camera::optics::camera_report`]).

use super::{Error, UsageError};
use crate::camera::optics;
use crate::scene::build::{self as scene_build, Overrides};
use std::path::Path;

/// The report of the scene file `path` for an acceptable circle of
/// confusion of `coc_px` pixels (> 0), with `overrides` applied.
pub fn report(path: &Path, coc_px: f64, overrides: &Overrides) -> Result<String, Error> {
    if !(coc_px.is_finite() && coc_px > 0.0) {
        return Err(UsageError::CocPx(coc_px).into());
    }
    let l = scene_build::load_scene_file(path, overrides)?;
    let shapes: Vec<(Option<String>, (f32, f32))> = l
        .scene
        .shapes
        .iter()
        .map(|s| s.name.clone())
        .zip(l.shape_depths.iter().copied())
        .collect();
    Ok(optics::camera_report(&l.scene.camera, coc_px, &shapes))
}
