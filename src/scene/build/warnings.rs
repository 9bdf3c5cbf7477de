//! Warnings about a scene that is valid but renders black or empty (every
//! key has a default, so an empty file is a valid scene): the scene still
//! renders, and the caller prints these, as pbrt does for a scene with no
//! lights. Lights merely behind the camera are fine and not warned about.

use super::{Light, Material, Scene, SceneDescription, SceneError, Settings, Texture};
use crate::scene::overrides::WarningPolicy;
use glam::Vec3;
use std::path::Path;

/// `--strict` ([`WarningPolicy`]): the scene's warnings (its notes, the
/// importers' and [`scene_warnings`]) as one error naming the file, which
/// the command line exits with code 2 for; without it, nothing.
pub(super) fn enforce(
    file: &Path,
    warnings: &[String],
    policy: WarningPolicy,
) -> Result<(), SceneError> {
    if !policy.strict || warnings.is_empty() {
        return Ok(());
    }
    let n = warnings.len();
    Err(SceneError {
        file: file.to_path_buf(),
        position: None,
        key: None,
        message: format!(
            "{n} warning{} (errors with --strict):\n  {}",
            if n == 1 { "" } else { "s" },
            warnings.join("\n  ")
        ),
    })
}

/// What is wrong with a valid scene that makes its image black or empty,
/// one sentence each (without a "warning:" prefix).
pub(super) fn scene_warnings(
    scene: &Scene,
    settings: &Settings,
    shape_depths: &[(f32, f32)],
    d: &SceneDescription,
) -> Vec<String> {
    let mut out = Vec::new();
    let environment = scene.environment.is_some();
    if scene.shapes.is_empty() {
        out.push(if environment {
            "the scene has no shapes ([[shapes]]): the image will show only the environment light"
                .to_string()
        } else {
            "the scene has no shapes ([[shapes]]): the image will be empty".to_string()
        });
    } else if shape_depths.iter().all(|&(_, far)| far <= 0.0) {
        out.push(
            "every shape lies behind the camera (view-axis depth ≤ 0): the image will show none of them"
                .to_string(),
        );
    }
    if scene.lights.is_empty() {
        let unused: Vec<&str> = d
            .materials
            .iter()
            .zip(&scene.materials)
            .filter(|(_, m)| matches!(m, Material::Emissive { .. }))
            .map(|((name, _), _)| name.as_str())
            .collect();
        let hint = if unused.is_empty() {
            String::new()
        } else {
            format!(
                " (emissive material{} {} used by no shape)",
                if unused.len() == 1 { "" } else { "s" },
                unused
                    .iter()
                    .map(|n| format!("'{n}'"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        out.push(format!(
            "the scene has no lights: no [[lights]] and no shape with an emissive material{hint}, so the image will be black"
        ));
    } else if scene.lights.iter().all(|l| zero_emission(scene, l)) {
        out.push(
            "every light emits nothing (zero intensity, irradiance or radiance): the image will be black"
                .to_string(),
        );
    } else if settings.max_depth == 1
        && !scene
            .lights
            .iter()
            .any(|l| matches!(l, Light::Area { .. } | Light::Environment(_)))
    {
        out.push(
            "render.max_depth = 1 shows only emitters seen directly, and the scene's lights are point or directional lights, which are invisible: the image will be black"
                .to_string(),
        );
    }
    out
}

/// Whether a light certainly emits nothing: a zero colour (a textured
/// emitter counts as emitting).
fn zero_emission(scene: &Scene, l: &Light) -> bool {
    match l {
        Light::Point { intensity, .. } => *intensity == Vec3::ZERO,
        Light::Directional { irradiance, .. } => *irradiance == Vec3::ZERO,
        Light::Spot(s) => s.intensity == Vec3::ZERO,
        Light::Area { radiance, .. } => {
            matches!(scene.textures[*radiance as usize], Texture::Constant(c) if c == Vec3::ZERO)
        }
        Light::Environment(env) => env.radiance == Vec3::ZERO,
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::build::load_scene_text;

    fn warnings(text: &str) -> Vec<String> {
        load_scene_text(text)
            .unwrap_or_else(|e| panic!("{e}"))
            .warnings
    }

    const BALL: &str = "[materials.m]\ntype = 'diffuse'\n[[shapes]]\ntype = 'sphere'\nradius = 1\nmaterial = 'm'\n";
    const LAMP: &str = "[[lights]]\ntype = 'point'\nposition = [0, 3, 3]\nintensity = 10\n";

    #[test]
    fn an_empty_scene_has_no_shapes_and_no_lights() {
        let w = warnings("");
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("no shapes"), "{w:?}");
        assert!(w[1].contains("no lights"), "{w:?}");
    }

    #[test]
    fn a_lit_scene_has_none() {
        assert_eq!(warnings(&format!("{BALL}{LAMP}")), Vec::<String>::new());
        // An emitter is a light.
        let lamp = "[materials.e]\ntype = 'emissive'\nradiance = 2\n[[shapes]]\ntype = 'sphere'\nradius = 1\nmaterial = 'e'\n";
        assert_eq!(warnings(&format!("{BALL}{lamp}")), Vec::<String>::new());
        // A light behind the camera is fine.
        let behind = "[[lights]]\ntype = 'point'\nposition = [0, 0, 50]\nintensity = 10\n";
        assert_eq!(warnings(&format!("{BALL}{behind}")), Vec::<String>::new());
    }

    #[test]
    fn no_lights_names_an_unused_emitter() {
        let w = warnings(&format!(
            "{BALL}[materials.lamp]\ntype = 'emissive'\nradiance = 1\n"
        ));
        assert_eq!(
            w,
            [
                "the scene has no lights: no [[lights]] and no shape with an emissive material (emissive material 'lamp' used by no shape), so the image will be black"
            ]
        );
    }

    #[test]
    fn black_lights_geometry_behind_and_depth_one() {
        let dark = "[[lights]]\ntype = 'point'\nposition = [0, 3, 3]\nintensity = 0\n";
        let w = warnings(&format!("{BALL}{dark}"));
        assert!(w.len() == 1 && w[0].contains("emits nothing"), "{w:?}");
        let behind = BALL.replace("radius = 1", "radius = 1\ncenter = [0, 0, 10]");
        let w = warnings(&format!("{behind}{LAMP}"));
        assert!(w.len() == 1 && w[0].contains("behind the camera"), "{w:?}");
        let w = warnings(&format!("[render]\nmax_depth = 1\n{BALL}{LAMP}"));
        assert!(w.len() == 1 && w[0].contains("max_depth = 1"), "{w:?}");
        let env = "[[lights]]\ntype = 'environment'\n";
        let w = warnings(env);
        assert!(
            w.len() == 1 && w[0].contains("only the environment"),
            "{w:?}"
        );
    }
}
