//! Checked readers of scene values: every error names the file, line and
//! key (or the flag that gave the value).

use super::*;

impl Ctx {
    pub(crate) fn err(&self, path: &KeyPath, message: impl Into<String>) -> SceneError {
        let key = path.to_string();
        let message = message.into();
        // An overridden key, or an element of one (`camera.lens.focus_at[0]`).
        let overridden = self.overridden.iter().find(|(k, _)| {
            key == *k
                || key
                    .strip_prefix(k.as_str())
                    .is_some_and(|rest| rest.starts_with('['))
        });
        if let Some((_, flag)) = overridden {
            return SceneError {
                file: self.file.clone(),
                position: None,
                key: Some(key),
                message: format!("{message} (value given by {flag} on the command line)"),
            };
        }
        SceneError {
            file: self.file.clone(),
            position: self.locator.locate(path),
            key: if key.is_empty() { None } else { Some(key) },
            message,
        }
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
                        "is not a key of type '{kind}' (allowed: type, {})",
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
                    "unknown value '{v}' (expected one of: {})",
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
}
