//! `[[lights]]`: the light kinds, each with its keys and checks. (Area
//! lights are not listed here: every shape with an emissive material
//! becomes one, in [`crate::scene::Scene::new`].)
//!
//! Adding a light: a variant of [`LightKind`] (its name and keys) and its
//! reader here, the runtime variant in [`crate::shading::light`], and any
//! new key in [`crate::scene::file::LightDesc`].

use super::{
    Build, EnvMap, Environment, KeyPath, Kind, Light, R, RgbImage, SceneDescription, Spot,
};
use crate::scene::file::LightDesc;
use glam::Vec3;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The `type` of a light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum LightKind {
    /// `position`, `intensity` (both required).
    Point,
    /// `direction`, `irradiance` (both required).
    Directional,
    /// `position`, `intensity`, `direction` or `look_at` (required),
    /// `cone_angle_deg` (30), `falloff_deg` (5).
    Spot,
    /// `radiance` (default 1), `map` (optional); at most one.
    Environment,
}

impl LightKind {
    /// The keys a light of this kind takes besides `type`.
    pub(super) fn keys(self) -> &'static [&'static str] {
        match self {
            Self::Point => &["position", "intensity"],
            Self::Directional => &["direction", "irradiance"],
            Self::Spot => &[
                "position",
                "intensity",
                "direction",
                "look_at",
                "cone_angle_deg",
                "falloff_deg",
            ],
            Self::Environment => &["radiance", "map"],
        }
    }
}

impl Kind for LightKind {
    const NAMES: &'static [&'static str] = &["point", "spot", "directional", "environment"];

    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "point" => Self::Point,
            "directional" => Self::Directional,
            "spot" => Self::Spot,
            "environment" => Self::Environment,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            Self::Point => "point",
            Self::Directional => "directional",
            Self::Spot => "spot",
            Self::Environment => "environment",
        }
    }
}

/// A light as validated: ready, or an environment waiting for its map.
pub(super) enum LightPlan {
    Ready(Light),
    Environment {
        radiance: Vec3,
        map: Option<(PathBuf, KeyPath)>,
    },
}

impl LightPlan {
    /// The light. An environment map takes its image by value: moved out
    /// of `images` when nothing else holds it (no copy of what can be
    /// 0.8 GB), copied when a texture shares the file.
    pub(super) fn finish(self, images: &mut HashMap<PathBuf, Arc<RgbImage>>) -> Light {
        match self {
            LightPlan::Ready(l) => l,
            LightPlan::Environment { radiance, map } => Light::Environment(Environment {
                radiance,
                map: map.and_then(|(f, _)| images.remove(&f)).map(|img| {
                    Arc::new(EnvMap::new(
                        Arc::try_unwrap(img).unwrap_or_else(|shared| (*shared).clone()),
                    ))
                }),
            }),
        }
    }
}

impl Build {
    /// Every `[[lights]]`, in file order.
    pub(super) fn lights(&self, d: &SceneDescription) -> R<Vec<LightPlan>> {
        let mut lights = Vec::new();
        let mut env_seen = false;
        for (i, l) in d.lights.iter().enumerate() {
            let path = KeyPath::root().key("lights").index(i);
            let (kind, spelled) = self.kind_of::<LightKind>(&path, &l.kind, "a light")?;
            self.only_keys(&path, spelled, kind.keys())?;
            lights.push(match kind {
                LightKind::Point => self.point_light(&path, l)?,
                LightKind::Directional => self.directional_light(&path, l)?,
                LightKind::Spot => self.spot_light(&path, l)?,
                LightKind::Environment => {
                    if env_seen {
                        return Err(
                            self.err(&path.key("type"), "only one environment light is allowed")
                        );
                    }
                    env_seen = true;
                    self.environment_light(&path, l)?
                }
            });
        }
        Ok(lights)
    }

    /// `position` (world) and `intensity` (W/sr), both required.
    fn point_light(&self, path: &KeyPath, l: &LightDesc) -> R<LightPlan> {
        let p = self.required(&path.key("position"), &l.position, "a point light")?;
        let i = self.required(&path.key("intensity"), &l.intensity, "a point light")?;
        let position = self.vec3(&path.key("position"), *p)?;
        self.in_world(&path.key("position"), [position])?;
        Ok(LightPlan::Ready(Light::Point {
            position,
            intensity: self.color(&path.key("intensity"), i)?,
        }))
    }

    /// `position` (world), `intensity` (W/sr on the axis), and `direction`
    /// (non-zero) or `look_at` (not the position), all required;
    /// `cone_angle_deg` in (0, 90] (half-angle of the edge, default 30) and
    /// `falloff_deg` in [0, cone_angle_deg] (default 5, or the whole cone
    /// when it is narrower).
    fn spot_light(&self, path: &KeyPath, l: &LightDesc) -> R<LightPlan> {
        let p = self.required(&path.key("position"), &l.position, "a spot light")?;
        let i = self.required(&path.key("intensity"), &l.intensity, "a spot light")?;
        let position = self.vec3(&path.key("position"), *p)?;
        self.in_world(&path.key("position"), [position])?;
        let axis = match (&l.direction, &l.look_at) {
            (Some(_), Some(_)) => {
                return Err(self.err(&path.key("look_at"), "give direction or look_at, not both"));
            }
            (None, None) => {
                return Err(self.err(
                    &path.key("direction"),
                    "missing (a spot light needs direction or look_at)",
                ));
            }
            (Some(d), None) => self
                .vec3(&path.key("direction"), *d)?
                .try_normalize()
                .ok_or_else(|| self.err(&path.key("direction"), "must not be the zero vector"))?,
            (None, Some(t)) => (self.vec3(&path.key("look_at"), *t)? - position)
                .try_normalize()
                .ok_or_else(|| self.err(&path.key("look_at"), "must differ from position"))?,
        };
        let outer = self.positive(
            &path.key("cone_angle_deg"),
            l.cone_angle_deg.unwrap_or(30.0),
        )?;
        if outer > 90.0 {
            return Err(self.err(
                &path.key("cone_angle_deg"),
                format!("must be in (0, 90] degrees (the half-angle of the cone; got {outer})"),
            ));
        }
        let falloff = match l.falloff_deg {
            Some(f) => {
                let f = self.non_negative(&path.key("falloff_deg"), f)?;
                if f > outer {
                    return Err(self.err(
                        &path.key("falloff_deg"),
                        format!("must be at most cone_angle_deg ({outer}; got {f})"),
                    ));
                }
                f
            }
            None => outer.min(5.0),
        };
        Ok(LightPlan::Ready(Light::Spot(Spot {
            position,
            axis,
            intensity: self.color(&path.key("intensity"), i)?,
            cos_outer: outer.to_radians().cos(),
            cos_inner: (outer - falloff).to_radians().cos(),
        })))
    }

    /// `direction` (the way the light travels, non-zero) and `irradiance`
    /// (W/m²), both required.
    fn directional_light(&self, path: &KeyPath, l: &LightDesc) -> R<LightPlan> {
        let dir = self.required(&path.key("direction"), &l.direction, "a directional light")?;
        let e = self.required(
            &path.key("irradiance"),
            &l.irradiance,
            "a directional light",
        )?;
        let dir = self.vec3(&path.key("direction"), *dir)?;
        let Some(direction) = dir.try_normalize() else {
            return Err(self.err(&path.key("direction"), "must not be the zero vector"));
        };
        Ok(LightPlan::Ready(Light::Directional {
            direction,
            irradiance: self.color(&path.key("irradiance"), e)?,
        }))
    }

    /// `radiance` (default 1) and an optional equirectangular `map`.
    fn environment_light(&self, path: &KeyPath, l: &LightDesc) -> R<LightPlan> {
        let radiance = match &l.radiance {
            Some(c) => self.color(&path.key("radiance"), c)?,
            None => Vec3::ONE,
        };
        Ok(LightPlan::Environment {
            radiance,
            map: l
                .map
                .as_ref()
                .map(|m| (self.asset_path(m), path.key("map"))),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::build::load_scene_text;
    use crate::scene::build::*;

    fn lights(text: &str) -> Vec<Light> {
        load_scene_text(text)
            .unwrap_or_else(|e| panic!("{e}"))
            .scene
            .lights
    }

    use crate::scene::build::tests_util::error;

    #[test]
    fn each_kind_reads_its_keys() {
        let l = lights(
            "[[lights]]\ntype = 'point'\nposition = [1, 2, 3]\nintensity = 5\n\
             [[lights]]\ntype = 'directional'\ndirection = [0, -2, 0]\nirradiance = [1, 2, 3]\n\
             [[lights]]\ntype = 'environment'\n",
        );
        assert!(matches!(l[0], Light::Point { position, intensity }
            if position == Vec3::new(1.0, 2.0, 3.0) && intensity == Vec3::splat(5.0)));
        assert!(matches!(l[1], Light::Directional { direction, irradiance }
            if direction == Vec3::NEG_Y && irradiance == Vec3::new(1.0, 2.0, 3.0)));
        // The environment's default: radiance 1, no map.
        assert!(
            matches!(&l[2], Light::Environment(e) if e.radiance == Vec3::ONE && e.map.is_none())
        );
    }

    #[test]
    fn a_wrong_key_and_a_missing_one() {
        assert_eq!(
            error(
                "[[lights]]\ntype = 'point'\nposition = [0, 0, 0]\nintensity = 1\nradiance = 1\n"
            ),
            "<inline>:5:1: key 'lights[0].radiance': is not a key of type 'point' (allowed: type, position, intensity)"
        );
        assert_eq!(
            error("[[lights]]\ntype = 'environment'\nintensity = 1\n"),
            "<inline>:3:1: key 'lights[0].intensity': is not a key of type 'environment' (allowed: type, radiance, map)"
        );
        assert_eq!(
            error("[[lights]]\ntype = 'directional'\ndirection = [0, 0, 0]\nirradiance = 1\n"),
            "<inline>:3:1: key 'lights[0].direction': must not be the zero vector"
        );
        assert_eq!(
            error("[[lights]]\ntype = 'point'\n"),
            "<inline>:1:1: key 'lights[0].position': missing (required for a point light)"
        );
    }

    #[test]
    fn one_environment_at_most_and_no_unknown_kind() {
        assert_eq!(
            error("[[lights]]\ntype = 'environment'\n[[lights]]\ntype = 'environment'\n"),
            "<inline>:4:1: key 'lights[1].type': only one environment light is allowed"
        );
        assert_eq!(
            error("[[lights]]\ntype = 'torch'\n"),
            "<inline>:2:1: key 'lights[0].type': unknown value 'torch' (expected one of: point, spot, directional, environment)"
        );
    }

    #[test]
    fn a_spot_reads_its_keys_and_checks_its_cone() {
        let l = lights(
            "[[lights]]\ntype = 'spot'\nposition = [0, 4, 0]\nlook_at = [0, 0, 0]\nintensity = 50\ncone_angle_deg = 20\nfalloff_deg = 4\n",
        );
        let Light::Spot(s) = &l[0] else {
            panic!("{l:?}")
        };
        assert_eq!(s.axis, Vec3::NEG_Y);
        assert_eq!(s.intensity, Vec3::splat(50.0));
        assert!((s.cos_outer - 20f32.to_radians().cos()).abs() < 1e-6);
        assert!((s.cos_inner - 16f32.to_radians().cos()).abs() < 1e-6);
        let base = "[[lights]]\ntype = 'spot'\nposition = [0, 4, 0]\nintensity = 1\n";
        assert_eq!(
            error(base),
            "<inline>:1:1: key 'lights[0].direction': missing (a spot light needs direction or look_at)"
        );
        assert_eq!(
            error(&format!(
                "{base}direction = [0, -1, 0]\ncone_angle_deg = 120\n"
            )),
            "<inline>:6:1: key 'lights[0].cone_angle_deg': must be in (0, 90] degrees (the half-angle of the cone; got 120)"
        );
        assert_eq!(
            error(&format!(
                "{base}direction = [0, -1, 0]\ncone_angle_deg = 10\nfalloff_deg = 12\n"
            )),
            "<inline>:7:1: key 'lights[0].falloff_deg': must be at most cone_angle_deg (10; got 12)"
        );
        assert_eq!(
            error(&format!("{base}look_at = [0, 4, 0]\n")),
            "<inline>:5:1: key 'lights[0].look_at': must differ from position"
        );
    }
}
