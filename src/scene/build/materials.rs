//! `[materials.NAME]`: the material kinds, each with its keys, defaults and
//! checks.
//!
//! Adding a material: a variant of [`MaterialKind`] (its name, aliases and
//! keys) and its reader here, the runtime variant in
//! [`crate::shading::material`], and any new key in
//! [`crate::scene::file::MaterialDesc`].

use super::textures::TextureTable;
use super::{Build, ColorOrTexture, ColorValue, KeyPath, Kind, Material, R, SceneDescription};
use glam::Vec3;
use std::collections::HashMap;

use crate::scene::file::{MaterialDesc, ScalarOrTexture};
use crate::shading::material::microfacet::gulbrandsen_eta_k;
use crate::shading::material::rough_conductor::PRESETS;
use crate::shading::material::{
    Channel, ColorParam, NormalMap, Principled, PrincipledParams, ScalarParam,
};

/// The `type` of a material.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum MaterialKind {
    /// Lambertian: `albedo` (default 0.5).
    Diffuse,
    /// Perfect mirror: `reflectance` (default 1).
    Conductor,
    /// Smooth glass: `ior` (default 1.5).
    Dielectric,
    /// Emitter: `radiance` (required).
    Emissive,
    /// Rough metal: `roughness` (default 0.3), and `preset`, or `eta` +
    /// `k`, or `color` + `edge_tint` (default preset aluminium).
    RoughConductor,
    /// Rough glass: `roughness` (default 0.3), `ior` (1.5), `thin` (false).
    RoughDielectric,
    /// Coated diffuse: `albedo` (0.5), `roughness` (0.1), `ior` (1.5).
    Plastic,
    /// glTF metallic–roughness: see [`Build::principled`].
    Principled,
}

impl MaterialKind {
    /// Other names of a kind, accepted as its own.
    pub(super) const ALIASES: &'static [(&'static str, MaterialKind)] = &[
        ("conductor", MaterialKind::Conductor),
        ("glass", MaterialKind::Dielectric),
    ];

    /// The keys a material of this kind takes besides `type`.
    pub(super) fn keys(self) -> &'static [&'static str] {
        match self {
            Self::Diffuse => &["albedo"],
            Self::Conductor => &["reflectance"],
            Self::Dielectric => &["ior"],
            Self::Emissive => &["radiance"],
            Self::RoughConductor => &["roughness", "preset", "eta", "k", "color", "edge_tint"],
            Self::RoughDielectric => &["roughness", "ior", "thin"],
            Self::Plastic => &["albedo", "roughness", "ior"],
            Self::Principled => &[
                "base_color",
                "metallic",
                "roughness",
                "transmission",
                "ior",
                "thin",
                "emission",
                "emission_strength",
                "normal_map",
                "normal_scale",
            ],
        }
    }
}

impl Kind for MaterialKind {
    const NAMES: &'static [&'static str] = &[
        "diffuse",
        "mirror",
        "conductor",
        "dielectric",
        "glass",
        "emissive",
        "rough_conductor",
        "rough_dielectric",
        "plastic",
        "principled",
    ];

    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "diffuse" => Self::Diffuse,
            "mirror" => Self::Conductor,
            "dielectric" => Self::Dielectric,
            "emissive" => Self::Emissive,
            "rough_conductor" => Self::RoughConductor,
            "rough_dielectric" => Self::RoughDielectric,
            "plastic" => Self::Plastic,
            "principled" => Self::Principled,
            _ => {
                return Self::ALIASES
                    .iter()
                    .find(|(a, _)| *a == name)
                    .map(|(_, k)| *k);
            }
        })
    }

    fn name(self) -> &'static str {
        match self {
            Self::Diffuse => "diffuse",
            Self::Conductor => "mirror",
            Self::Dielectric => "dielectric",
            Self::Emissive => "emissive",
            Self::RoughConductor => "rough_conductor",
            Self::RoughDielectric => "rough_dielectric",
            Self::Plastic => "plastic",
            Self::Principled => "principled",
        }
    }
}

/// The scene's materials, in name order, and each name's index.
pub(super) struct MaterialTable {
    pub(super) materials: Vec<Material>,
    pub(super) ids: HashMap<String, u32>,
}

impl Build {
    /// Every `[materials.NAME]`, validated in name order; plain colours
    /// become constant textures in `textures`.
    pub(super) fn materials(
        &self,
        d: &SceneDescription,
        textures: &mut TextureTable,
    ) -> R<MaterialTable> {
        let mut table = MaterialTable {
            materials: Vec::new(),
            ids: HashMap::new(),
        };
        for (name, m) in &d.materials {
            let path = KeyPath::root().key("materials").key(name);
            let mat = self.material(&path, m, textures)?;
            table.ids.insert(name.clone(), table.materials.len() as u32);
            table.materials.push(mat);
        }
        Ok(table)
    }

    fn material(
        &self,
        path: &KeyPath,
        m: &MaterialDesc,
        textures: &mut TextureTable,
    ) -> R<Material> {
        let (kind, spelled) = self.kind_of::<MaterialKind>(path, &m.kind, "a material")?;
        self.only_keys(path, spelled, kind.keys())?;
        match kind {
            MaterialKind::Diffuse => self.diffuse(path, m, textures),
            MaterialKind::Conductor => self.conductor(path, m, textures),
            MaterialKind::Dielectric => self.dielectric(path, m),
            MaterialKind::Emissive => self.emissive(path, m, textures),
            MaterialKind::RoughConductor => self.rough_conductor(path, m),
            MaterialKind::RoughDielectric => self.rough_dielectric(path, m),
            MaterialKind::Plastic => self.plastic(path, m, textures),
            MaterialKind::Principled => self.principled(path, m, textures),
        }
    }

    /// A number in [0, 1] (`def` when absent); a texture is refused for
    /// the kinds whose parameter is one number per material.
    fn unit_number(&self, path: &KeyPath, v: &Option<ScalarOrTexture>, def: f64) -> R<f32> {
        match v {
            None => Ok(def as f32),
            Some(ScalarOrTexture::Value(x)) => self.unit(path, *x),
            Some(ScalarOrTexture::Texture(_) | ScalarOrTexture::Channel(_)) => Err(self.err(
                path,
                "takes a number in [0, 1] for this type (textures drive `principled` only)",
            )),
        }
    }

    /// `x` finite and in [0, 1].
    fn unit(&self, path: &KeyPath, x: f64) -> R<f32> {
        let v = self.finite(path, x)?;
        if !(0.0..=1.0).contains(&v) {
            return Err(self.err(path, format!("must be in [0, 1] (got {x})")));
        }
        Ok(v)
    }

    /// A scalar parameter of `principled`: a number in [0, 1], a texture
    /// (its red channel), or `{ texture, channel, factor }` (factor in
    /// [0, 1], default 1; channel r, g or b, default r).
    fn unit_param(
        &self,
        path: &KeyPath,
        v: &Option<ScalarOrTexture>,
        def: f64,
        textures: &mut TextureTable,
    ) -> R<ScalarParam> {
        Ok(match v {
            None => ScalarParam::value(def as f32),
            Some(ScalarOrTexture::Value(x)) => ScalarParam::value(self.unit(path, *x)?),
            Some(ScalarOrTexture::Texture(name)) => ScalarParam {
                factor: 1.0,
                texture: Some((
                    textures.color_or_texture(
                        self,
                        path,
                        &ColorOrTexture::Texture(name.clone()),
                    )?,
                    Channel::R,
                )),
            },
            Some(ScalarOrTexture::Channel(c)) => {
                let id = textures.color_or_texture(
                    self,
                    &path.key("texture"),
                    &ColorOrTexture::Texture(c.texture.clone()),
                )?;
                let channel = match c.channel.as_deref() {
                    None => Channel::R,
                    Some(ch) => self.kind(&path.key("channel"), ch)?,
                };
                ScalarParam {
                    factor: match c.factor {
                        None => 1.0,
                        Some(f) => self.unit(&path.key("factor"), f)?,
                    },
                    texture: Some((id, channel)),
                }
            }
        })
    }

    /// `ior` in (0, 10] (default 1.5); not 1 if `not_one`.
    fn ior(&self, path: &KeyPath, v: Option<f64>, not_one: bool) -> R<f32> {
        let ior = self.positive(&path.key("ior"), v.unwrap_or(1.5))?;
        if (not_one && ior == 1.0) || ior > 10.0 {
            let what = if not_one { " and not 1" } else { "" };
            return Err(self.err(
                &path.key("ior"),
                format!("must be in (0, 10]{what} (got {ior})"),
            ));
        }
        Ok(ior)
    }

    /// `roughness` in [0, 1] (default 0.3); the complex ior from one of
    /// `preset` (default `"aluminium"`), `eta` (> 0) + `k` (≥ 0), or
    /// `color` (in [0, 1]) + `edge_tint` (in [0, 1], default 1).
    fn rough_conductor(&self, path: &KeyPath, m: &MaterialDesc) -> R<Material> {
        let roughness = self.unit_number(&path.key("roughness"), &m.roughness, 0.3)?;
        let given = [
            ("preset", m.preset.is_some()),
            ("eta", m.eta.is_some() || m.k.is_some()),
            ("color", m.color.is_some() || m.edge_tint.is_some()),
        ];
        let named: Vec<&str> = given.iter().filter(|g| g.1).map(|g| g.0).collect();
        if named.len() > 1 {
            let key = match named[1] {
                "eta" if m.eta.is_none() => "k",
                "color" if m.color.is_none() => "edge_tint",
                k => k,
            };
            return Err(self.err(
                &path.key(key),
                format!(
                    "give one of preset, eta + k, or color + edge_tint (also given: {})",
                    named[0]
                ),
            ));
        }
        let (eta, k) = if m.eta.is_some() || m.k.is_some() {
            let eta = self.color(
                &path.key("eta"),
                self.required(&path.key("eta"), &m.eta, "a conductor given k")?,
            )?;
            let k = self.color(
                &path.key("k"),
                self.required(&path.key("k"), &m.k, "a conductor given eta")?,
            )?;
            if eta.min_element() <= 0.0 {
                return Err(self.err(&path.key("eta"), "must be > 0 in every channel"));
            }
            (eta, k)
        } else if m.color.is_some() || m.edge_tint.is_some() {
            let unit_color = |key: &str, v: &Option<ColorValue>| -> R<Vec3> {
                let c = match v {
                    Some(c) => self.color(&path.key(key), c)?,
                    None => Vec3::ONE,
                };
                if c.max_element() > 1.0 {
                    return Err(self.err(&path.key(key), "must be in [0, 1] in every channel"));
                }
                Ok(c)
            };
            let r = unit_color("color", &m.color)?;
            let g = unit_color("edge_tint", &m.edge_tint)?;
            gulbrandsen_eta_k(r, g)
        } else {
            let name = m.preset.as_deref().unwrap_or("aluminium");
            let Some((_, eta, k)) = PRESETS.iter().find(|p| p.0 == name) else {
                let names: Vec<&str> = PRESETS.iter().map(|p| p.0).collect();
                return Err(self.err(
                    &path.key("preset"),
                    format!(
                        "unknown metal '{name}'{} (presets: {})",
                        crate::params::did_you_mean(name, names.iter().copied()),
                        names.join(", ")
                    ),
                ));
            };
            (Vec3::from(*eta), Vec3::from(*k))
        };
        Ok(Material::RoughConductor { roughness, eta, k })
    }

    /// `roughness` in [0, 1] (default 0.3), `ior` (0, 10] not 1 (1.5),
    /// `thin` (false).
    fn rough_dielectric(&self, path: &KeyPath, m: &MaterialDesc) -> R<Material> {
        Ok(Material::RoughDielectric {
            roughness: self.unit_number(&path.key("roughness"), &m.roughness, 0.3)?,
            ior: self.ior(path, m.ior, true)?,
            thin: m.thin.unwrap_or(false),
        })
    }

    /// `albedo` in [0, 1] or a texture (0.5), `roughness` in [0, 1] (0.1),
    /// `ior` in (0, 10] (1.5).
    fn plastic(
        &self,
        path: &KeyPath,
        m: &MaterialDesc,
        textures: &mut TextureTable,
    ) -> R<Material> {
        let a = m.albedo.clone().unwrap_or(ColorOrTexture::Grey(0.5));
        self.at_most_one(&path.key("albedo"), &a)?;
        let albedo = textures.color_or_texture(self, &path.key("albedo"), &a)?;
        let roughness = self.unit_number(&path.key("roughness"), &m.roughness, 0.1)?;
        Ok(Material::plastic(
            albedo,
            roughness,
            self.ior(path, m.ior, false)?,
        ))
    }

    /// glTF metallic–roughness: `base_color` (a colour in [0, 1] or a
    /// texture, default 0.8), `metallic` (0), `roughness` (0.5),
    /// `transmission` (0) (each a number in [0, 1] or a texture channel),
    /// `ior` (0, 10] (1.5), `thin` (false), `emission` (a colour ≥ 0 or a
    /// texture, default 0) × `emission_strength` (≥ 0, default 1),
    /// `normal_map` (a texture name) with `normal_scale` (≥ 0, default 1).
    fn principled(
        &self,
        path: &KeyPath,
        m: &MaterialDesc,
        textures: &mut TextureTable,
    ) -> R<Material> {
        let color_param = |key: &str,
                           v: &Option<ColorOrTexture>,
                           def: f64,
                           textures: &mut TextureTable|
         -> R<ColorParam> {
            let v = v.clone().unwrap_or(ColorOrTexture::Grey(def));
            Ok(match &v {
                ColorOrTexture::Texture(_) => ColorParam {
                    factor: Vec3::ONE,
                    texture: Some(textures.color_or_texture(self, &path.key(key), &v)?),
                },
                ColorOrTexture::Grey(g) => {
                    ColorParam::value(self.color(&path.key(key), &ColorValue::Grey(*g))?)
                }
                ColorOrTexture::Rgb(c) => {
                    ColorParam::value(self.color(&path.key(key), &ColorValue::Rgb(*c))?)
                }
            })
        };
        let base = m.base_color.clone().unwrap_or(ColorOrTexture::Grey(0.8));
        self.at_most_one(&path.key("base_color"), &base)?;
        let base_color = color_param("base_color", &Some(base), 0.8, textures)?;
        let emission = color_param("emission", &m.emission, 0.0, textures)?;
        let emission_strength = self.non_negative(
            &path.key("emission_strength"),
            m.emission_strength.unwrap_or(1.0),
        )?;
        let normal_map = match &m.normal_map {
            None => {
                if m.normal_scale.is_some() {
                    return Err(self.err(&path.key("normal_scale"), "needs a normal_map"));
                }
                None
            }
            Some(name) => Some(NormalMap {
                texture: textures.color_or_texture(
                    self,
                    &path.key("normal_map"),
                    &ColorOrTexture::Texture(name.clone()),
                )?,
                scale: self
                    .non_negative(&path.key("normal_scale"), m.normal_scale.unwrap_or(1.0))?,
            }),
        };
        let params = PrincipledParams {
            base_color,
            metallic: self.unit_param(&path.key("metallic"), &m.metallic, 0.0, textures)?,
            roughness: self.unit_param(&path.key("roughness"), &m.roughness, 0.5, textures)?,
            transmission: self.unit_param(
                &path.key("transmission"),
                &m.transmission,
                0.0,
                textures,
            )?,
            ior: self.ior(path, m.ior, false)?,
            thin: m.thin.unwrap_or(false),
            emission,
            emission_strength,
            normal_map,
        };
        Ok(Material::Principled(Box::new(Principled::new(params))))
    }

    /// `albedo`: a colour in [0, 1] or a texture (default 0.5).
    fn diffuse(
        &self,
        path: &KeyPath,
        m: &MaterialDesc,
        textures: &mut TextureTable,
    ) -> R<Material> {
        let a = m.albedo.clone().unwrap_or(ColorOrTexture::Grey(0.5));
        self.at_most_one(&path.key("albedo"), &a)?;
        Ok(Material::Diffuse {
            albedo: textures.color_or_texture(self, &path.key("albedo"), &a)?,
        })
    }

    /// `reflectance`: a colour in [0, 1] or a texture (default 1).
    fn conductor(
        &self,
        path: &KeyPath,
        m: &MaterialDesc,
        textures: &mut TextureTable,
    ) -> R<Material> {
        let r = m.reflectance.clone().unwrap_or(ColorOrTexture::Grey(1.0));
        self.at_most_one(&path.key("reflectance"), &r)?;
        Ok(Material::Conductor {
            reflectance: textures.color_or_texture(self, &path.key("reflectance"), &r)?,
        })
    }

    /// `ior` in (0, 10], not 1 (default 1.5).
    fn dielectric(&self, path: &KeyPath, m: &MaterialDesc) -> R<Material> {
        let ior = self.positive(&path.key("ior"), m.ior.unwrap_or(1.5))?;
        if ior == 1.0 || ior > 10.0 {
            return Err(self.err(
                &path.key("ior"),
                format!("must be in (0, 10] and not 1 (got {ior})"),
            ));
        }
        Ok(Material::Dielectric { ior })
    }

    /// `radiance` (required): a colour or any texture (light sampling
    /// evaluates it at the sampled point's uv and object-space position,
    /// as a hit there does).
    fn emissive(
        &self,
        path: &KeyPath,
        m: &MaterialDesc,
        textures: &mut TextureTable,
    ) -> R<Material> {
        let r = self.required(&path.key("radiance"), &m.radiance, "an emissive material")?;
        Ok(Material::Emissive {
            radiance: textures.color_or_texture(self, &path.key("radiance"), r)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::build::load_scene_text;
    use crate::scene::build::*;

    /// The scene's first material and the constant colour of its texture
    /// (if it has one), for `[materials.m]` with these keys.
    fn material(keys: &str) -> (Material, Option<Vec3>) {
        let text = format!("[materials.m]\n{keys}\n");
        let l = load_scene_text(&text).unwrap_or_else(|e| panic!("{e}"));
        let m = l.scene.materials[0].clone();
        let tex = match &m {
            Material::Diffuse { albedo: t }
            | Material::Conductor { reflectance: t }
            | Material::Emissive { radiance: t }
            | Material::Plastic { albedo: t, .. } => Some(t),
            Material::Dielectric { .. }
            | Material::RoughConductor { .. }
            | Material::RoughDielectric { .. }
            | Material::Principled(_) => None,
        };
        let colour = tex.map(|&t| match l.scene.textures[t as usize] {
            Texture::Constant(c) => c,
            ref other => panic!("{other:?}"),
        });
        (m, colour)
    }

    use crate::scene::build::tests_util::error;

    #[test]
    fn defaults_of_each_kind() {
        let (m, c) = material("type = 'diffuse'");
        assert!(matches!(m, Material::Diffuse { .. }));
        assert_eq!(c, Some(Vec3::splat(0.5)));
        let (m, c) = material("type = 'mirror'");
        assert!(matches!(m, Material::Conductor { .. }));
        assert_eq!(c, Some(Vec3::ONE));
        assert_eq!(
            material("type = 'dielectric'").0,
            Material::Dielectric { ior: 1.5 }
        );
        let (m, c) = material("type = 'emissive'\nradiance = [1, 2, 3]");
        assert!(matches!(m, Material::Emissive { .. }));
        assert_eq!(c, Some(Vec3::new(1.0, 2.0, 3.0)));
        assert_eq!(
            error("[materials.m]\ntype = 'emissive'\n"),
            "<inline>:1:12: key 'materials.m.radiance': missing (required for an emissive material)"
        );
    }

    #[test]
    fn aliases_build_their_kind() {
        assert_eq!(
            material("type = 'conductor'").0,
            material("type = 'mirror'").0
        );
        assert_eq!(
            material("type = 'glass'\nior = 1.33").0,
            Material::Dielectric { ior: 1.33 }
        );
        for name in MaterialKind::NAMES {
            let k = MaterialKind::from_name(name).unwrap();
            let alias = MaterialKind::ALIASES
                .iter()
                .any(|(a, b)| a == name && *b == k);
            assert!(k.name() == *name || alias, "{name}");
        }
    }

    #[test]
    fn a_wrong_key_names_the_kind_as_written_and_its_keys() {
        for (kind, wrong, allowed) in [
            ("diffuse", "ior = 1.5", "albedo"),
            ("mirror", "albedo = 0.5", "reflectance"),
            ("conductor", "albedo = 0.5", "reflectance"),
            ("glass", "albedo = 0.5", "ior"),
            ("emissive", "albedo = 0.5", "radiance"),
        ] {
            let e = error(&format!("[materials.m]\ntype = '{kind}'\n{wrong}\n"));
            let key = wrong.split(' ').next().unwrap();
            assert_eq!(
                e,
                format!(
                    "<inline>:3:1: key 'materials.m.{key}': is not a key of type '{kind}' (allowed: type, {allowed})"
                )
            );
        }
    }

    #[test]
    fn an_unknown_kind_lists_every_name() {
        assert_eq!(
            error("[materials.m]\ntype = 'velvet'\n"),
            "<inline>:2:1: key 'materials.m.type': unknown value 'velvet' (expected one of: diffuse, mirror, conductor, dielectric, glass, emissive, rough_conductor, rough_dielectric, plastic, principled)"
        );
    }

    #[test]
    fn an_emitter_takes_any_texture() {
        let scene = |tex: &str| {
            format!("[textures.t]\n{tex}\n[materials.m]\ntype = 'emissive'\nradiance = 't'\n")
        };
        for tex in [
            "type = 'constant'",
            "type = 'marble'",
            "type = 'marble'\nspace = 'object'",
            "type = 'checker'",
        ] {
            let s = load_scene_text(&scene(tex)).unwrap_or_else(|e| panic!("{tex}: {e}"));
            assert!(
                matches!(s.scene.materials[0], Material::Emissive { .. }),
                "{tex}"
            );
        }
    }

    #[test]
    fn rough_kinds_read_their_keys() {
        let (m, _) = material("type = 'rough_conductor'\npreset = 'gold'\nroughness = 0.4");
        let (_, eta, k) = PRESETS.iter().find(|p| p.0 == "gold").unwrap();
        assert_eq!(
            m,
            Material::RoughConductor {
                roughness: 0.4,
                eta: Vec3::from(*eta),
                k: Vec3::from(*k)
            }
        );
        // Defaults: roughness 0.3, aluminium.
        let (m, _) = material("type = 'rough_conductor'");
        let (_, eta, _) = PRESETS.iter().find(|p| p.0 == "aluminium").unwrap();
        assert!(
            matches!(m, Material::RoughConductor { roughness, eta: e, .. }
            if roughness == 0.3 && e == Vec3::from(*eta))
        );
        let (m, _) = material("type = 'rough_conductor'\neta = [0.2, 0.3, 0.4]\nk = 3");
        assert!(matches!(m, Material::RoughConductor { eta, k, .. }
            if eta == Vec3::new(0.2, 0.3, 0.4) && k == Vec3::splat(3.0)));
        let (m, _) = material("type = 'rough_conductor'\ncolor = [0.9, 0.6, 0.3]\nedge_tint = 1");
        let Material::RoughConductor { eta, k, .. } = m else {
            panic!("{m:?}")
        };
        let f0 = crate::shading::material::microfacet::fresnel_complex_rgb(1.0, eta, k);
        assert!((f0 - Vec3::new(0.9, 0.6, 0.3)).abs().max_element() < 1e-3);
        assert_eq!(
            material("type = 'rough_dielectric'\nroughness = 0.2\nior = 1.33\nthin = true").0,
            Material::RoughDielectric {
                roughness: 0.2,
                ior: 1.33,
                thin: true
            }
        );
        let (m, c) = material("type = 'plastic'\nalbedo = [0.8, 0.2, 0.1]");
        assert!(
            matches!(&m, Material::Plastic { roughness, table, .. } if *roughness == 0.1 && table.eta == 1.5)
        );
        assert_eq!(c, Some(Vec3::new(0.8, 0.2, 0.1)));
    }

    #[test]
    fn principled_reads_values_textures_and_channels() {
        let text = "[textures.mr]\ntype = 'checker'\n[textures.n]\ntype = 'constant'\ncolor = [0.5, 0.5, 1]\n\
                    [materials.m]\ntype = 'principled'\nbase_color = [0.9, 0.5, 0.1]\n\
                    metallic = { texture = 'mr', channel = 'b', factor = 0.5 }\nroughness = 'mr'\n\
                    transmission = 0.25\nior = 1.4\nemission = [1, 2, 3]\nemission_strength = 4\n\
                    normal_map = 'n'\nnormal_scale = 0.5\n";
        let l = load_scene_text(text).unwrap_or_else(|e| panic!("{e}"));
        let Material::Principled(p) = &l.scene.materials[0] else {
            panic!("{:?}", l.scene.materials[0])
        };
        let p = p.params();
        assert_eq!(p.base_color, ColorParam::value(Vec3::new(0.9, 0.5, 0.1)));
        assert_eq!(p.metallic.factor, 0.5);
        assert_eq!(p.metallic.texture.map(|t| t.1), Some(Channel::B));
        assert_eq!(p.roughness.texture, Some((0, Channel::R)));
        assert_eq!(p.transmission, ScalarParam::value(0.25));
        assert_eq!((p.ior, p.thin, p.emission_strength), (1.4, false, 4.0));
        assert_eq!(p.emission.factor, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(
            p.normal_map,
            Some(NormalMap {
                texture: 1,
                scale: 0.5
            })
        );
        // Defaults.
        let (m, _) = material("type = 'principled'");
        let Material::Principled(p) = m else { panic!() };
        let p = p.params();
        assert_eq!(p.base_color.factor, Vec3::splat(0.8));
        assert_eq!((p.metallic.factor, p.roughness.factor), (0.0, 0.5));
        assert!(p.normal_map.is_none() && p.emission.factor == Vec3::ZERO);
    }

    #[test]
    fn out_of_range_values_name_their_key() {
        for (keys, line, key, msg) in [
            (
                "type = 'rough_conductor'\nroughness = 1.5",
                3,
                "roughness",
                "must be in [0, 1] (got 1.5)",
            ),
            (
                "type = 'rough_dielectric'\nroughness = -0.1",
                3,
                "roughness",
                "must be in [0, 1] (got -0.1)",
            ),
            (
                "type = 'principled'\nmetallic = 2",
                3,
                "metallic",
                "must be in [0, 1] (got 2)",
            ),
            (
                "type = 'principled'\ntransmission = -1",
                3,
                "transmission",
                "must be in [0, 1] (got -1)",
            ),
            (
                "type = 'plastic'\nior = -1.5",
                3,
                "ior",
                "must be greater than 0 (got -1.5)",
            ),
            (
                "type = 'rough_dielectric'\nior = 0",
                3,
                "ior",
                "must be greater than 0 (got 0)",
            ),
            (
                "type = 'rough_dielectric'\nior = 1",
                3,
                "ior",
                "must be in (0, 10] and not 1 (got 1)",
            ),
            (
                "type = 'principled'\nior = 20",
                3,
                "ior",
                "must be in (0, 10] (got 20)",
            ),
            (
                "type = 'rough_conductor'\npreset = 'gould'",
                3,
                "preset",
                "unknown metal 'gould' (did you mean 'gold'?) (presets: gold, silver, copper, aluminium, chrome, mercury)",
            ),
            (
                "type = 'rough_conductor'\npreset = 'gold'\neta = 1\nk = 1",
                4,
                "eta",
                "give one of preset, eta + k, or color + edge_tint (also given: preset)",
            ),
            (
                "type = 'rough_conductor'\neta = 1",
                1,
                "k",
                "missing (required for a conductor given eta)",
            ),
            (
                "type = 'rough_conductor'\ncolor = 1.2",
                3,
                "color",
                "must be in [0, 1] in every channel",
            ),
            (
                "type = 'plastic'\nroughness = 'tex'",
                3,
                "roughness",
                "takes a number in [0, 1] for this type (textures drive `principled` only)",
            ),
            (
                "type = 'principled'\nnormal_scale = 2",
                3,
                "normal_scale",
                "needs a normal_map",
            ),
            (
                "type = 'principled'\nmetallic = { texture = 'nope' }",
                3,
                "metallic.texture",
                "unknown texture 'nope' (textures defined: none)",
            ),
            (
                "type = 'principled'\nbase_color = 1.5",
                3,
                "base_color",
                "must be at most 1 in every component: a surface cannot reflect more light than it receives (got 1.5)",
            ),
        ] {
            let e = error(&format!("[materials.m]\n{keys}\n"));
            let col = match (line, key) {
                (1, _) => 12,
                (_, "metallic.texture") => 14,
                _ => 1,
            };
            assert_eq!(
                e,
                format!("<inline>:{line}:{col}: key 'materials.m.{key}': {msg}"),
                "{keys}"
            );
        }
        let e = error(
            "[materials.m]\ntype = 'principled'\nmetallic = { texture = 't', channel = 'a' }\n[textures.t]\ntype = 'constant'\n",
        );
        assert!(
            e.contains("materials.m.metallic.channel") && e.contains("expected one of: r, g, b"),
            "{e}"
        );
    }
}
