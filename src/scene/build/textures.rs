//! `[textures.NAME]`: the texture kinds, each with its keys and defaults,
//! and the scene's texture table (named textures first, then the constant
//! textures that plain colours of materials become).

use super::{
    Build, ColorOrTexture, ColorValue, Ctx, KeyPath, Kind, NoisePattern, R, RgbImage,
    SceneDescription, SolidSpace, Texture, did_you_mean, list,
};
use crate::io::image::srgb::linear_to_srgb;
use crate::scene::file::TextureDesc;
use crate::shading::material::TextureId;
use crate::shading::texture::UvTransform;
use glam::Vec2;
use glam::Vec3;
use std::collections::BTreeMap;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The `type` of a texture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum TextureKind {
    Constant,
    Checker,
    SolidChecker,
    Image,
    Marble,
    Wood,
}

impl Kind for TextureKind {
    const NAMES: &'static [&'static str] = &[
        "constant",
        "checker",
        "solid_checker",
        "image",
        "marble",
        "wood",
    ];

    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "constant" => Self::Constant,
            "checker" => Self::Checker,
            "solid_checker" => Self::SolidChecker,
            "image" => Self::Image,
            "marble" => Self::Marble,
            "wood" => Self::Wood,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            Self::Constant => "constant",
            Self::Checker => "checker",
            Self::SolidChecker => "solid_checker",
            Self::Image => "image",
            Self::Marble => "marble",
            Self::Wood => "wood",
        }
    }
}

impl TextureKind {
    /// The keys a texture of this kind takes besides `type`.
    pub(super) fn keys(self) -> &'static [&'static str] {
        match self {
            Self::Constant => &["color"],
            Self::Checker => &["even", "odd", "scale"],
            Self::SolidChecker => &["even", "odd", "scale", "space"],
            Self::Image => &[
                "file",
                "uv_scale",
                "uv_offset",
                "uv_rotation_deg",
                "encoding",
            ],
            Self::Marble | Self::Wood => &["a", "b", "scale", "turbulence", "space"],
        }
    }
}

/// `space = "world" | "object"` of a solid texture.
impl Kind for SolidSpace {
    const NAMES: &'static [&'static str] = &["world", "object"];

    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "world" => Self::World,
            "object" => Self::Object,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            Self::World => "world",
            Self::Object => "object",
        }
    }
}

/// A texture as validated: ready, or waiting for its image.
pub(super) enum TexturePlan {
    Ready(Texture),
    Image {
        file: PathBuf,
        key: KeyPath,
        transform: UvTransform,
        /// The PNG's values are data: undo the sRGB decoding.
        linear: bool,
    },
}

impl TexturePlan {
    /// The texture, its image (if any) taken from the loaded ones.
    pub(super) fn finish(self, images: &HashMap<PathBuf, Arc<RgbImage>>) -> Texture {
        match self {
            TexturePlan::Ready(t) => t,
            TexturePlan::Image {
                file,
                transform,
                linear,
                ..
            } => {
                let image = images[&file].clone();
                let image = if linear {
                    // The loader decoded the PNG with the sRGB curve; its
                    // inverse gives back v/255 (to f32 rounding).
                    let mut raw = (*image).clone();
                    for p in &mut raw.pixels {
                        *p = Vec3::new(
                            linear_to_srgb(p.x),
                            linear_to_srgb(p.y),
                            linear_to_srgb(p.z),
                        );
                    }
                    Arc::new(raw)
                } else {
                    image
                };
                Texture::Image {
                    image,
                    transform,
                    uv_set: crate::shading::texture::UvSet::First,
                }
            }
        }
    }
}

/// The scene's textures: the named ones (ids in name order), then one
/// constant per plain colour a material gives.
pub(super) struct TextureTable<'d> {
    pub(super) plans: Vec<TexturePlan>,
    ids: HashMap<&'d str, TextureId>,
    named: &'d BTreeMap<String, TextureDesc>,
}

impl<'d> TextureTable<'d> {
    /// The texture a colour key gives: the named texture, or a new
    /// constant one.
    pub(super) fn color_or_texture(
        &mut self,
        cx: &Ctx,
        path: &KeyPath,
        c: &ColorOrTexture,
    ) -> R<TextureId> {
        let v = match c {
            ColorOrTexture::Texture(name) => {
                return self.ids.get(name.as_str()).copied().ok_or_else(|| {
                    cx.err(
                        path,
                        format!(
                            "unknown texture '{name}'{} (textures defined: {})",
                            did_you_mean(name, self.named.keys().map(|k| k.as_str())),
                            list(self.named.keys())
                        ),
                    )
                });
            }
            ColorOrTexture::Grey(g) => cx.color(path, &ColorValue::Grey(*g))?,
            ColorOrTexture::Rgb(c) => cx.color(path, &ColorValue::Rgb(*c))?,
        };
        self.plans.push(TexturePlan::Ready(Texture::Constant(v)));
        Ok(self.plans.len() as u32 - 1)
    }
}

impl Build {
    /// Every `[textures.NAME]`, validated in name order.
    pub(super) fn textures<'d>(&self, d: &'d SceneDescription) -> R<TextureTable<'d>> {
        let root = KeyPath::root();
        let mut table = TextureTable {
            plans: Vec::new(),
            ids: HashMap::new(),
            named: &d.textures,
        };
        for (name, t) in &d.textures {
            let path = root.key("textures").key(name);
            table.ids.insert(name.as_str(), table.plans.len() as u32);
            table.plans.push(self.texture(&path, t)?);
        }
        Ok(table)
    }

    pub(super) fn texture(&self, path: &KeyPath, t: &TextureDesc) -> R<TexturePlan> {
        let (kind, spelled) = self.kind_of::<TextureKind>(path, &t.kind, "a texture")?;
        self.only_keys(path, spelled, kind.keys())?;
        Ok(match kind {
            TextureKind::Constant => TexturePlan::Ready(Texture::Constant(
                self.tex_color(path, "color", &t.color, 0.5)?,
            )),
            TextureKind::Checker => TexturePlan::Ready(Texture::Checker {
                even: self.tex_color(path, "even", &t.even, 0.8)?,
                odd: self.tex_color(path, "odd", &t.odd, 0.2)?,
                scale: self.positive(&path.key("scale"), t.scale.unwrap_or(8.0))?,
            }),
            TextureKind::SolidChecker => TexturePlan::Ready(Texture::SolidChecker {
                even: self.tex_color(path, "even", &t.even, 0.8)?,
                odd: self.tex_color(path, "odd", &t.odd, 0.2)?,
                scale: self.positive(&path.key("scale"), t.scale.unwrap_or(1.0))?,
                space: self.solid_space(path, &t.space)?,
            }),
            TextureKind::Image => self.image_texture(path, t)?,
            TextureKind::Marble => self.noise_texture(path, t, NoisePattern::Marble)?,
            TextureKind::Wood => self.noise_texture(path, t, NoisePattern::Wood)?,
        })
    }

    /// A colour key of a texture, `def` (grey) when absent.
    fn tex_color(&self, path: &KeyPath, k: &str, v: &Option<ColorValue>, def: f64) -> R<Vec3> {
        self.color(&path.key(k), v.as_ref().unwrap_or(&ColorValue::Grey(def)))
    }

    /// `space = "world"` (default) or `"object"`.
    fn solid_space(&self, path: &KeyPath, v: &Option<String>) -> R<SolidSpace> {
        match v.as_deref() {
            None => Ok(SolidSpace::World),
            Some(s) => self.kind(&path.key("space"), s),
        }
    }

    /// `type = "image"`: `file` (required), `uv_scale` (default [1, 1]),
    /// `uv_rotation_deg` (0), `uv_offset` (default [0, 0]): the lookup is
    /// at `offset + R(rotation)·(scale ⊙ uv)`; `encoding` `"srgb"`
    /// (default) or `"linear"` (PNG files only).
    fn image_texture(&self, path: &KeyPath, t: &TextureDesc) -> R<TexturePlan> {
        let f = self.required(&path.key("file"), &t.file, "an image texture")?;
        let s = t.uv_scale.unwrap_or([1.0, 1.0]);
        let scale = Vec2::new(
            self.positive(&path.key("uv_scale").index(0), s[0])?,
            self.positive(&path.key("uv_scale").index(1), s[1])?,
        );
        let o = t.uv_offset.unwrap_or([0.0, 0.0]);
        let offset = Vec2::new(
            self.finite(&path.key("uv_offset").index(0), o[0])?,
            self.finite(&path.key("uv_offset").index(1), o[1])?,
        );
        let rotation = self.finite(
            &path.key("uv_rotation_deg"),
            t.uv_rotation_deg.unwrap_or(0.0),
        )?;
        let linear = match t.encoding.as_deref() {
            None => false,
            Some(e) => self.choice(&path.key("encoding"), e, &["srgb", "linear"])? == "linear",
        };
        let file = self.asset_path(f);
        let is_png = file
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if linear && !is_png {
            return Err(self.err(
                &path.key("encoding"),
                "\"linear\" applies to PNG files (EXR and PFM hold linear values already)",
            ));
        }
        Ok(TexturePlan::Image {
            file,
            key: path.key("file"),
            transform: UvTransform::srt(scale, rotation.to_radians(), offset),
            linear,
        })
    }

    /// `type = "marble"` (a 0.9, b 0.2, turbulence 5) or `"wood"` (a 0.55,
    /// b 0.3, turbulence 1); scale 1, space world.
    fn noise_texture(
        &self,
        path: &KeyPath,
        t: &TextureDesc,
        pattern: NoisePattern,
    ) -> R<TexturePlan> {
        let (a, b, turbulence) = match pattern {
            NoisePattern::Marble => (0.9, 0.2, 5.0),
            NoisePattern::Wood => (0.55, 0.3, 1.0),
        };
        Ok(TexturePlan::Ready(Texture::Noise {
            pattern,
            a: self.tex_color(path, "a", &t.a, a)?,
            b: self.tex_color(path, "b", &t.b, b)?,
            scale: self.positive(&path.key("scale"), t.scale.unwrap_or(1.0))?,
            turbulence: self
                .non_negative(&path.key("turbulence"), t.turbulence.unwrap_or(turbulence))?,
            space: self.solid_space(path, &t.space)?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::build::load_scene_text;
    use crate::scene::build::*;

    /// The first texture of a scene with `[textures.t]` holding these keys.
    fn texture(keys: &str) -> Texture {
        let text = format!("[textures.t]\n{keys}\n");
        let l = load_scene_text(&text).unwrap_or_else(|e| panic!("{e}"));
        l.scene.textures[0].clone()
    }

    use crate::scene::build::tests_util::error;

    #[test]
    fn defaults_of_each_kind() {
        assert!(
            matches!(texture("type = 'constant'"), Texture::Constant(c) if c == Vec3::splat(0.5))
        );
        assert!(
            matches!(texture("type = 'checker'"), Texture::Checker { even, odd, scale }
            if even == Vec3::splat(0.8) && odd == Vec3::splat(0.2) && scale == 8.0)
        );
        assert!(matches!(texture("type = 'solid_checker'"),
            Texture::SolidChecker { scale, space: SolidSpace::World, .. } if scale == 1.0));
        assert!(matches!(texture("type = 'marble'"),
            Texture::Noise { pattern: NoisePattern::Marble, a, b, scale, turbulence, space: SolidSpace::World }
            if a == Vec3::splat(0.9) && b == Vec3::splat(0.2) && scale == 1.0 && turbulence == 5.0));
        assert!(matches!(texture("type = 'wood'\nspace = 'object'"),
            Texture::Noise { pattern: NoisePattern::Wood, a, b, turbulence, space: SolidSpace::Object, .. }
            if a == Vec3::splat(0.55) && b == Vec3::splat(0.3) && turbulence == 1.0));
        assert_eq!(
            error("[textures.t]\ntype = 'image'\n"),
            "<inline>:1:11: key 'textures.t.file': missing (required for an image texture)"
        );
    }

    #[test]
    fn a_wrong_key_per_kind() {
        for (kind, wrong, allowed) in [
            ("constant", "even = 1", "color"),
            ("checker", "space = 'world'", "even, odd, scale"),
            ("solid_checker", "color = 1", "even, odd, scale, space"),
            (
                "image",
                "scale = 1",
                "file, uv_scale, uv_offset, uv_rotation_deg, encoding",
            ),
            ("marble", "color = 1", "a, b, scale, turbulence, space"),
            (
                "wood",
                "uv_scale = [1, 1]",
                "a, b, scale, turbulence, space",
            ),
        ] {
            let key = wrong.split(' ').next().unwrap();
            assert_eq!(
                error(&format!("[textures.t]\ntype = '{kind}'\n{wrong}\n")),
                format!(
                    "<inline>:3:1: key 'textures.t.{key}': is not a key of type '{kind}' (allowed: type, {allowed})"
                )
            );
        }
        assert_eq!(
            error("[textures.t]\ntype = 'marble'\nspace = 'camera'\n"),
            "<inline>:3:1: key 'textures.t.space': unknown value 'camera' (expected one of: world, object)"
        );
        assert_eq!(
            error("[textures.t]\ntype = 'noise'\n"),
            "<inline>:2:1: key 'textures.t.type': unknown value 'noise' (expected one of: constant, checker, solid_checker, image, marble, wood)"
        );
    }

    #[test]
    fn names_round_trip() {
        for n in TextureKind::NAMES {
            assert_eq!(TextureKind::from_name(n).map(TextureKind::name), Some(*n));
        }
        for n in <SolidSpace as Kind>::NAMES {
            assert_eq!(<SolidSpace as Kind>::from_name(n).map(Kind::name), Some(*n));
        }
    }

    #[test]
    fn a_material_names_an_unknown_texture() {
        assert_eq!(
            error(
                "[textures.a]\ntype = 'constant'\n[materials.m]\ntype = 'diffuse'\nalbedo = 'b'\n"
            ),
            "<inline>:5:1: key 'materials.m.albedo': unknown texture 'b' (textures defined: a)"
        );
    }
}
