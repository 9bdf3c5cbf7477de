//! Checked readers of scene values: every error names the file, line and
//! key (or the flag that gave the value).

use super::value::{ColorOrTexture, ColorValue};
use super::{AnimatedKey, did_you_mean, show};
use super::{Ctx, KeyPath, Kind, MAX_IMAGE_SIDE, MAX_WORLD_COORD, Origin, R, SceneError};
use glam::Vec3;
use std::path::{Path, PathBuf};

impl Ctx {
    /// Where the value at `path` came from: a flag (for the key or an array
    /// holding it), the file, or the default.
    pub(crate) fn origin(&self, path: &KeyPath) -> Origin {
        if let Some(a) = self.animated_origin(path) {
            return Origin::File(self.locator.locate(&a.source));
        }
        if let Some(flag) = self.flags.flag_of(&path.to_string()) {
            return Origin::Flag(flag);
        }
        if self.locator.has(path) {
            Origin::File(self.locator.locate(path))
        } else {
            Origin::Default
        }
    }

    /// Records a note (printed as a warning): what a flag made of the
    /// file's keys.
    pub(crate) fn note(&self, note: String) {
        self.notes
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(note);
    }

    /// Whether the value at `path` was given by a flag.
    pub(crate) fn given_by_flag(&self, path: &KeyPath) -> bool {
        matches!(self.origin(path), Origin::Flag(_))
    }

    /// The flag that gave the value at `path`, if one did.
    pub(crate) fn flag_of(&self, path: &KeyPath) -> Option<&'static str> {
        match self.origin(path) {
            Origin::Flag(f) => Some(f),
            Origin::File(_) | Origin::Default => None,
        }
    }

    /// Whether the value at `path` is written in the file (even if a flag
    /// replaced or cleared it).
    pub(crate) fn in_file(&self, path: &KeyPath) -> bool {
        self.locator.has(path)
    }

    /// Whether `[camera.lens] key` is given in the file or on the command
    /// line.
    pub(crate) fn lens_key_given(&self, lp: &KeyPath, key: &str) -> bool {
        self.origin(&lp.key(key)) != Origin::Default
    }

    /// An error about the value at `path`, located where the value came
    /// from: the flag that gave it, or its place in the file (the nearest
    /// enclosing table for a missing key).
    pub(crate) fn err(&self, path: &KeyPath, message: impl Into<String>) -> SceneError {
        let key = path.to_string();
        let message = message.into();
        if let Some(a) = self.animated_origin(path) {
            return SceneError {
                file: self.file.clone(),
                position: self.locator.locate(&a.source),
                key: Some(a.source.to_string()),
                message: format!("{message} ({key} of {})", a.why),
            };
        }
        if let Origin::Flag(flag) = self.origin(path) {
            return SceneError {
                file: self.file.clone(),
                position: None,
                key: Some(key),
                message: format!("{message} (value given by {flag} on the command line)"),
            };
        }
        // A frame's error about a key the animation did not set (a fixed
        // look_at the animated position meets) says which frame.
        let message = match self.anim_frame {
            Some(k) if !key.starts_with("animation") => {
                format!("{message} (at frame {k} of the animation)")
            }
            _ => message,
        };
        SceneError {
            file: self.file.clone(),
            position: self.locator.locate(path),
            key: if key.is_empty() { None } else { Some(key) },
            message,
        }
    }

    /// Parses a kind name; an unknown one is an error listing them all.
    pub(crate) fn kind<K: Kind>(&self, path: &KeyPath, name: &str) -> R<K> {
        K::from_name(name).ok_or_else(|| {
            self.err(
                path,
                format!(
                    "unknown value '{name}'{} (expected one of: {})",
                    did_you_mean(name, K::NAMES.iter().copied()),
                    K::NAMES.join(", ")
                ),
            )
        })
    }

    /// The required `type` of a table, parsed: `what` names the table in
    /// the "missing" error ("a material").
    pub(crate) fn kind_of<K: Kind>(
        &self,
        path: &KeyPath,
        name: &Option<String>,
        what: &str,
    ) -> R<(K, &'static str)> {
        let name = self.required(&path.key("type"), name, what)?;
        let k: K = self.kind(&path.key("type"), name)?;
        // The spelling the file used, for "is not a key of type '…'".
        let spelled = K::NAMES.iter().find(|n| **n == name.as_str()).copied();
        Ok((k, spelled.unwrap_or(k.name())))
    }

    pub(crate) fn finite(&self, path: &KeyPath, v: f64) -> R<f32> {
        if !v.is_finite() {
            return Err(self.err(path, format!("must be a finite number (got {v})")));
        }
        if v.abs() > 1e30 {
            return Err(self.err(path, format!("is out of range (got {})", show(v))));
        }
        Ok(v as f32)
    }

    pub(crate) fn vec3(&self, path: &KeyPath, v: [f64; 3]) -> R<Vec3> {
        Ok(Vec3::new(
            self.finite(&path.index(0), v[0])?,
            self.finite(&path.index(1), v[1])?,
            self.finite(&path.index(2), v[2])?,
        ))
    }

    /// Geometry must stay within [`MAX_WORLD_COORD`] of the origin: the
    /// renderer computes in f32, where squared distances of larger scenes
    /// overflow (a sphere of radius 1e20 simply vanished).
    pub(crate) fn in_world(&self, path: &KeyPath, points: impl IntoIterator<Item = Vec3>) -> R<()> {
        let reach = points
            .into_iter()
            .map(|p| {
                if p.is_finite() {
                    p.abs().max_element()
                } else {
                    f32::INFINITY
                }
            })
            .fold(0.0f32, f32::max);
        if reach > MAX_WORLD_COORD {
            return Err(self.err(
                path,
                format!(
                    "reaches {reach:e} world units from the origin; coordinates are limited to ±{MAX_WORLD_COORD:e} (the renderer computes in f32)"
                ),
            ));
        }
        Ok(())
    }

    pub(crate) fn positive(&self, path: &KeyPath, v: f64) -> R<f32> {
        let x = self.finite(path, v)?;
        if x <= 0.0 {
            return Err(self.err(path, format!("must be greater than 0 (got {v})")));
        }
        Ok(x)
    }

    pub(crate) fn non_negative(&self, path: &KeyPath, v: f64) -> R<f32> {
        let x = self.finite(path, v)?;
        if x < 0.0 {
            return Err(self.err(path, format!("must not be negative (got {v})")));
        }
        Ok(x)
    }

    pub(crate) fn color(&self, path: &KeyPath, c: &ColorValue) -> R<Vec3> {
        let v = match c {
            ColorValue::Grey(g) => Vec3::splat(self.finite(path, *g)?),
            ColorValue::Rgb(rgb) => self.vec3(path, *rgb)?,
        };
        if v.min_element() < 0.0 {
            return Err(self.err(path, "colour components must not be negative"));
        }
        Ok(v)
    }

    /// Albedo and reflectance are fractions of the light that arrives:
    /// a constant above 1 would make the surface create energy (and an
    /// unlimited-depth path diverge). Textures are clamped to [0, 1] where
    /// the BSDF reads them.
    pub(crate) fn at_most_one(&self, path: &KeyPath, c: &ColorOrTexture) -> R<()> {
        let max = match c {
            ColorOrTexture::Grey(g) => *g,
            ColorOrTexture::Rgb(rgb) => rgb.iter().copied().fold(f64::MIN, f64::max),
            ColorOrTexture::Texture(_) => return Ok(()),
        };
        if max > 1.0 {
            return Err(self.err(
                path,
                format!(
                    "must be at most 1 in every component: a surface cannot reflect more light than it receives (got {})",
                    show(max)
                ),
            ));
        }
        Ok(())
    }

    pub(crate) fn required<'a, T>(&self, path: &KeyPath, v: &'a Option<T>, what: &str) -> R<&'a T> {
        v.as_ref()
            .ok_or_else(|| self.err(path, format!("missing (required for {what})")))
    }

    /// Checks that a table holds only `allowed` keys (besides `type`).
    pub(crate) fn only_keys(&self, path: &KeyPath, kind: &str, allowed: &[&str]) -> R<()> {
        for k in self.locator.keys(path) {
            if k != "type" && !allowed.contains(&k.as_str()) {
                return Err(self.err(
                    &path.key(&k),
                    format!(
                        "is not a key of type '{kind}'{} (allowed: type, {})",
                        did_you_mean(&k, allowed.iter().copied()),
                        allowed.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    pub(crate) fn choice<'a>(&self, path: &KeyPath, v: &str, options: &[&'a str]) -> R<&'a str> {
        options.iter().find(|o| **o == v).copied().ok_or_else(|| {
            self.err(
                path,
                format!(
                    "unknown value '{v}'{} (expected one of: {})",
                    did_you_mean(v, options.iter().copied()),
                    options.join(", ")
                ),
            )
        })
    }

    pub(crate) fn asset_path(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

    /// True if the table at `path` spells out `key` (for keys that must
    /// not be combined).
    pub(crate) fn has_key(&self, path: &KeyPath, key: &str) -> bool {
        self.locator.keys(path).iter().any(|x| x == key)
    }

    /// The scene's own image size (the file's `[film] width, height`,
    /// before any flag; `default` for a side it does not give or gives out
    /// of range): what `focus_at` pixels and `aperture_pixels` refer to.
    pub(crate) fn scene_size(&self, default: (u32, u32)) -> (u32, u32) {
        let side = |v: Option<i64>, default: u32| match v {
            Some(v) if (1..=MAX_IMAGE_SIDE).contains(&v) => v as u32,
            Some(_) | None => default,
        };
        (
            side(self.scene_film.0, default.0),
            side(self.scene_film.1, default.1),
        )
    }

    /// The animation key a frame's value at `path` came from, if one did
    /// (for the key or an array holding it).
    pub(crate) fn animated_origin(&self, path: &KeyPath) -> Option<&AnimatedKey> {
        let p = path.to_string();
        self.animated.iter().find(|a| {
            p == a.key
                || p.strip_prefix(a.key.as_str())
                    .is_some_and(|rest| rest.starts_with('['))
        })
    }
}
