//! `[textures.NAME]`.

use super::*;

impl Ctx {
    pub(super) fn texture(&self, path: &KeyPath, t: &scene_file::TextureDesc) -> R<TexturePlan> {
        let kind = self.required(&path.key("type"), &t.kind, "a texture")?;
        let kind = self.choice(
            &path.key("type"),
            kind,
            &[
                "constant",
                "checker",
                "solid_checker",
                "image",
                "marble",
                "wood",
            ],
        )?;
        let col = |k: &str, v: &Option<ColorValue>, def: f64| -> R<Vec3> {
            self.color(&path.key(k), v.as_ref().unwrap_or(&ColorValue::Grey(def)))
        };
        let space = |v: &Option<String>| -> R<SolidSpace> {
            Ok(match v.as_deref() {
                None => SolidSpace::World,
                Some(s) => match self.choice(&path.key("space"), s, &["world", "object"])? {
                    "world" => SolidSpace::World,
                    _ => SolidSpace::Object,
                },
            })
        };
        Ok(match kind {
            "constant" => {
                self.only_keys(path, kind, &["color"])?;
                TexturePlan::Ready(Texture::Constant(col("color", &t.color, 0.5)?))
            }
            "checker" => {
                self.only_keys(path, kind, &["even", "odd", "scale"])?;
                TexturePlan::Ready(Texture::Checker {
                    even: col("even", &t.even, 0.8)?,
                    odd: col("odd", &t.odd, 0.2)?,
                    scale: self.positive(&path.key("scale"), t.scale.unwrap_or(8.0))?,
                })
            }
            "solid_checker" => {
                self.only_keys(path, kind, &["even", "odd", "scale", "space"])?;
                TexturePlan::Ready(Texture::SolidChecker {
                    even: col("even", &t.even, 0.8)?,
                    odd: col("odd", &t.odd, 0.2)?,
                    scale: self.positive(&path.key("scale"), t.scale.unwrap_or(1.0))?,
                    space: space(&t.space)?,
                })
            }
            "image" => {
                self.only_keys(path, kind, &["file", "uv_scale"])?;
                let f = self.required(&path.key("file"), &t.file, "an image texture")?;
                let s = t.uv_scale.unwrap_or([1.0, 1.0]);
                let scale = Vec2::new(
                    self.positive(&path.key("uv_scale").index(0), s[0])?,
                    self.positive(&path.key("uv_scale").index(1), s[1])?,
                );
                TexturePlan::Image {
                    file: self.asset_path(f),
                    key: path.key("file"),
                    scale,
                }
            }
            _ => {
                self.only_keys(path, kind, &["a", "b", "scale", "turbulence", "space"])?;
                let pattern = if kind == "marble" {
                    NoisePattern::Marble
                } else {
                    NoisePattern::Wood
                };
                TexturePlan::Ready(Texture::Noise {
                    pattern,
                    a: col("a", &t.a, if kind == "marble" { 0.9 } else { 0.55 })?,
                    b: col("b", &t.b, if kind == "marble" { 0.2 } else { 0.3 })?,
                    scale: self.positive(&path.key("scale"), t.scale.unwrap_or(1.0))?,
                    turbulence: self.non_negative(
                        &path.key("turbulence"),
                        t.turbulence
                            .unwrap_or(if kind == "marble" { 5.0 } else { 1.0 }),
                    )?,
                    space: space(&t.space)?,
                })
            }
        })
    }
}
