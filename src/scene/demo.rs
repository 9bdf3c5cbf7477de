//! The built-in demo scene (`--demo`) and the name outputs of a scene are
//! derived from; here, below the tools and the viewer that both use them.

use std::path::Path;

/// The built-in demo scene (`--demo`): `scenes/demo.toml`, embedded.
pub const DEMO_SCENE: &str = include_str!("../../scenes/demo.toml");

/// The name derived outputs take: the scene file's stem, or `dofray-demo`
/// for the built-in demo (`None`).
pub fn scene_name(scene: Option<&Path>) -> String {
    scene
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dofray-demo".into())
}
