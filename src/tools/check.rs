//! `dofray check`: validates a scene file (builds it, assets included)
//! and summarises it.

use crate::scene::build::{self as scene_build, Overrides, SceneError};
use crate::scene::overrides::WarningPolicy;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The arguments of `dofray check`.
#[derive(Clone, Debug, clap::Args)]
pub struct CheckArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    pub scene: PathBuf,
    #[command(flatten)]
    pub warnings: WarningPolicy,
}

/// Builds the scene file `path` and returns its summary: film and
/// sampling, the camera's metadata, the counts of shapes, materials,
/// textures and lights (lines ending in a newline), and the scene's
/// warnings (one line each; errors with `--strict`).
pub fn summary(path: &Path, warnings: WarningPolicy) -> Result<(String, Vec<String>), SceneError> {
    let overrides = Overrides {
        warnings,
        ..Overrides::default()
    };
    let l = scene_build::load_scene_or_asset(path, &overrides)?;
    let s = &l.settings;
    let st = l.scene.primitives.stats();
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(out, "{}: OK", path.display());
    let _ = writeln!(
        out,
        "  film {}x{}, {} spp, max_depth {}, sampler {}, filter {}",
        s.width,
        s.height,
        s.spp,
        s.max_depth,
        s.sampler.name(),
        s.filter.name()
    );
    for (k, v) in l.scene.camera.metadata() {
        let _ = writeln!(out, "  {} = {}", k.trim_start_matches("dofray:"), v);
    }
    let _ = writeln!(
        out,
        "  {} shapes ({} triangles, {} spheres, {} quads), {} materials, {} textures, {} lights",
        l.scene.shapes.len(),
        st.triangles,
        st.spheres,
        st.quads,
        l.scene.materials.len(),
        l.scene.textures.len(),
        l.scene.lights.len()
    );
    Ok((out, l.warnings))
}
