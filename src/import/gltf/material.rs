//! glTF materials (metallic-roughness, with `KHR_materials_emissive_strength`,
//! `KHR_materials_transmission`, `KHR_materials_ior`,
//! `KHR_materials_volume` and `KHR_texture_transform`) → [`ImportedMaterial`],
//! each factor range-checked, each texture slot read once per image.

use super::Reader;
use crate::import::{ImportError, ImportedMaterial, TextureRef, UvTransform};
use glam::{Vec2, Vec3};

/// The `pbrMetallicRoughness` factors of a material, each in [0, 1].
struct PbrFactors {
    /// Linear RGB base colour (`baseColorFactor`'s first three).
    base_color: Vec3,
    /// `baseColorFactor`'s fourth (read, rendered opaque).
    alpha: f32,
    metallic: f32,
    /// glTF's perceptual roughness (α = roughness²).
    roughness: f32,
}

impl<'a> Reader<'a> {
    /// The material at glTF index `m` (`None`: the default material),
    /// converted once.
    pub(super) fn material(&mut self, m: ::gltf::Material<'a>) -> Result<usize, ImportError> {
        if let Some(&k) = self.materials.get(&m.index()) {
            return Ok(k);
        }
        let mat = match m.index() {
            None => ImportedMaterial::gltf_default(),
            Some(i) => self.convert_material(i, &m)?,
        };
        let k = self.out.materials.len();
        self.out.materials.push(mat);
        self.materials.insert(m.index(), k);
        Ok(k)
    }

    /// glTF material `i` (`m`) as an [`ImportedMaterial`]: the factors
    /// checked first, then the textures, in the order of its warnings.
    fn convert_material(
        &mut self,
        i: usize,
        m: &::gltf::Material<'a>,
    ) -> Result<ImportedMaterial, ImportError> {
        let el = format!("materials[{i}]");
        let name = m.name().map(str::to_string).unwrap_or_else(|| el.clone());
        let pbr = m.pbr_metallic_roughness();
        let factors = self.pbr_factors(&el, &pbr)?;
        let emission = self.emission(&el, m)?;
        let (transmission, transmission_texture) = self.transmission(&el, &name, m)?;
        let ior = self.ior(&el, m)?;
        let thin = self.thin(&el, m);
        let normal_texture = self.normal_texture(&el, &name, m)?;
        let a = factors.alpha;
        if a < 1.0 || m.alpha_mode() != ::gltf::material::AlphaMode::Opaque {
            self.warn(
                &el,
                format!(
                    "'{}': alpha (mode {:?}, base alpha {a}) is ignored: dofray renders it opaque",
                    m.name().unwrap_or(""),
                    m.alpha_mode()
                ),
            );
        }
        if thin && (transmission > 0.0 || transmission_texture.is_some()) {
            self.warn(&el, thin_walled_warning(&name));
        }
        Ok(ImportedMaterial {
            base_color: factors.base_color,
            alpha: factors.alpha,
            base_color_texture: self.texture_info(
                &name,
                &format!("{el}.pbrMetallicRoughness.baseColorTexture"),
                pbr.base_color_texture(),
            )?,
            metallic: factors.metallic,
            roughness: factors.roughness,
            metallic_roughness_texture: self.texture_info(
                &name,
                &format!("{el}.pbrMetallicRoughness.metallicRoughnessTexture"),
                pbr.metallic_roughness_texture(),
            )?,
            normal_texture,
            emission,
            emission_texture: self.texture_info(
                &name,
                &format!("{el}.emissiveTexture"),
                m.emissive_texture(),
            )?,
            transmission,
            transmission_texture,
            thin,
            ior,
            name,
        })
    }

    /// `v` if it is in [0, 1], else an error naming `{el}.{key}`.
    fn unit(&self, el: &str, key: &str, v: f32) -> Result<f32, ImportError> {
        if (0.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(
                format!("{el}.{key}"),
                format!("must be in [0, 1] (got {v})"),
            ))
        }
    }

    /// The base colour, alpha, metallic and roughness factors of material
    /// `el`, each checked to lie in [0, 1] (in that order).
    fn pbr_factors(
        &self,
        el: &str,
        pbr: &::gltf::material::PbrMetallicRoughness<'a>,
    ) -> Result<PbrFactors, ImportError> {
        let [r, g, b, a] = pbr.base_color_factor();
        let key = "pbrMetallicRoughness.baseColorFactor";
        let base_color = Vec3::new(
            self.unit(el, key, r)?,
            self.unit(el, key, g)?,
            self.unit(el, key, b)?,
        );
        let alpha = self.unit(el, key, a)?;
        let metallic = self.unit(
            el,
            "pbrMetallicRoughness.metallicFactor",
            pbr.metallic_factor(),
        )?;
        let roughness = self.unit(
            el,
            "pbrMetallicRoughness.roughnessFactor",
            pbr.roughness_factor(),
        )?;
        Ok(PbrFactors {
            base_color,
            alpha,
            metallic,
            roughness,
        })
    }

    /// The emitted radiance factor: `emissiveFactor` (each in [0, 1])
    /// times `KHR_materials_emissive_strength` (non-negative, default 1).
    fn emission(&self, el: &str, m: &::gltf::Material<'a>) -> Result<Vec3, ImportError> {
        let strength = m.emissive_strength().unwrap_or(1.0);
        if !(strength.is_finite() && strength >= 0.0) {
            return Err(self.err(
                format!("{el}.extensions.KHR_materials_emissive_strength.emissiveStrength"),
                format!("must be non-negative (got {strength})"),
            ));
        }
        let ef = Vec3::from_array(m.emissive_factor());
        if !(ef.min_element() >= 0.0 && ef.max_element() <= 1.0) {
            return Err(self.err(
                format!("{el}.emissiveFactor"),
                format!("must be in [0, 1] (got {ef})"),
            ));
        }
        Ok(ef * strength)
    }

    /// `KHR_materials_transmission`: its factor (in [0, 1]; 0 without
    /// the extension) and texture.
    fn transmission(
        &mut self,
        el: &str,
        name: &str,
        m: &::gltf::Material<'a>,
    ) -> Result<(f32, Option<TextureRef>), ImportError> {
        Ok(match m.transmission() {
            None => (0.0, None),
            Some(t) => (
                self.unit(
                    el,
                    "extensions.KHR_materials_transmission.transmissionFactor",
                    t.transmission_factor(),
                )?,
                self.texture_info(
                    name,
                    &format!("{el}.extensions.KHR_materials_transmission.transmissionTexture"),
                    t.transmission_texture(),
                )?,
            ),
        })
    }

    /// `KHR_materials_ior` (default 1.5): 0 or at least 1; its 0 ("no
    /// refraction", a thin surface) is kept as 1.
    fn ior(&self, el: &str, m: &::gltf::Material<'a>) -> Result<f32, ImportError> {
        let ior = m.ior().unwrap_or(1.5);
        if !(ior.is_finite() && (ior == 0.0 || ior >= 1.0)) {
            return Err(self.err(
                format!("{el}.extensions.KHR_materials_ior.ior"),
                format!("must be 0 or at least 1 (got {ior})"),
            ));
        }
        Ok(if ior == 0.0 { 1.0 } else { ior })
    }

    /// Whether the material is thin-walled: glTF transmission is unless
    /// `KHR_materials_volume` gives the object a thickness (a positive
    /// `thicknessFactor`); attenuation is not rendered (a warning).
    fn thin(&mut self, el: &str, m: &::gltf::Material<'a>) -> bool {
        match m.volume() {
            Some(v) => {
                if v.attenuation_distance().is_finite() {
                    self.warn(
                        &format!("{el}.extensions.KHR_materials_volume"),
                        "attenuationDistance / attenuationColor are ignored: the volume is clear",
                    );
                }
                v.thickness_factor().is_nan() || v.thickness_factor() <= 0.0
            }
            None => true,
        }
    }

    /// The tangent-space normal map and its `scale`; `None` without one,
    /// or when its image cannot be read (a warning).
    fn normal_texture(
        &mut self,
        el: &str,
        name: &str,
        m: &::gltf::Material<'a>,
    ) -> Result<Option<(TextureRef, f32)>, ImportError> {
        let Some(n) = m.normal_texture() else {
            return Ok(None);
        };
        let nel = format!("{el}.normalTexture");
        let t = self.texture(name, &nel, n.texture(), n.tex_coord(), None)?;
        Ok(t.map(|t| (t, n.scale())))
    }

    /// The texture of a material's slot `el`; `None` without one, or when
    /// its image cannot be read (a warning, [`crate::import::texture_warning`]).
    fn texture_info(
        &mut self,
        material: &str,
        el: &str,
        info: Option<::gltf::texture::Info<'a>>,
    ) -> Result<Option<TextureRef>, ImportError> {
        let Some(info) = info else { return Ok(None) };
        let tt = info.texture_transform();
        let (transform, set) = match tt {
            None => (UvTransform::default(), info.tex_coord()),
            Some(t) => (
                UvTransform {
                    offset: Vec2::from_array(t.offset()),
                    rotation: t.rotation(),
                    scale: Vec2::from_array(t.scale()),
                },
                t.tex_coord().unwrap_or(info.tex_coord()),
            ),
        };
        if !(transform.offset.is_finite()
            && transform.rotation.is_finite()
            && transform.scale.is_finite())
        {
            return Err(self.err(
                format!("{el}.extensions.KHR_texture_transform"),
                "offset, rotation and scale must be finite",
            ));
        }
        self.texture(material, el, info.texture(), set, Some(transform))
    }

    /// See [`Self::texture_info`].
    fn texture(
        &mut self,
        material: &str,
        el: &str,
        tex: ::gltf::Texture<'a>,
        set: u32,
        transform: Option<UvTransform>,
    ) -> Result<Option<TextureRef>, ImportError> {
        let set = if set > 1 {
            self.warn(
                el,
                format!("uses TEXCOORD_{set}: dofray meshes carry TEXCOORD_0 and TEXCOORD_1 only; TEXCOORD_0 is used instead"),
            );
            0
        } else {
            set
        };
        let image = match self.image(&tex.source())? {
            Ok(image) => image,
            Err(why) => {
                let w = crate::import::texture_warning(self.path, material, el, &why);
                self.out.warnings.push(w);
                return Ok(None);
            }
        };
        Ok(Some(TextureRef {
            image,
            uv_set: set,
            transform: transform.unwrap_or_default(),
        }))
    }
}

/// The warning of a transmitting material without `KHR_materials_volume`
/// (glTF's thin walls: no refraction), with Blender's fix.
fn thin_walled_warning(name: &str) -> String {
    format!(
        "material '{name}': transmission without KHR_materials_volume renders thin-walled (a soap bubble: no refraction); for solid glass give the material a thickness in Blender (Material > Volume / Thickness, docs/import.md) so that the exporter writes KHR_materials_volume"
    )
}
