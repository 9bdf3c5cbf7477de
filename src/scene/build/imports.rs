//! Imported files in a scene ([`crate::import`]): `[[shapes]] type =
//! "gltf"` and OBJ meshes without a `material` (their MTL materials) are
//! loaded with the other assets and expanded at assembly into one mesh
//! shape per part, each with its own material; the file's lights join
//! `[[lights]]`. `[camera] from_gltf` takes a glTF camera's placement
//! and field of view before the camera is validated. And an asset file
//! given to `dofray render` directly gets a scene of its own
//! ([`asset_scene_text`]).
//!
//! Transforms: a part's mesh is in the file's world space (its node
//! transforms applied); the `[[shapes]]` `translate`/`rotate`/`scale` is
//! applied on top: `world = shape transform · node world transform`.

use super::{
    Build, KeyPath, Light, LightPlan, Material, Plan, R, SceneDescription, SceneError, ShapeInfo,
    ShapePlan, ShapeSource, Texture, TexturePlan, Transform, did_you_mean, list,
};
use crate::import::{self, Imported, ImportedLight, ImportedMaterial, TextureRef};
use crate::shading::texture::{UvSet, UvTransform};
use glam::Vec3;
use std::collections::HashMap;
use std::collections::HashSet;
use std::path::Path;
use std::path::PathBuf;
use std::sync::Arc;

/// A validated import: the file, where it was asked for, its placement,
/// the `[[shapes]]` name and a material that overrides the file's.
pub(super) struct ImportPlan {
    pub(super) file: PathBuf,
    pub(super) key: KeyPath,
    pub(super) transform: Transform,
    pub(super) name: Option<String>,
    pub(super) material: Option<u32>,
}

/// The textures made for one imported file: (image, data or colour,
/// uv set, uv transform bits) → texture id.
type TextureCache = Vec<((usize, bool, UvSet, [u32; 5]), u32)>;

/// Imported files, by resolved path.
pub(super) type ImportAssets = HashMap<PathBuf, Arc<Imported>>;

impl Build {
    /// Every imported file once, in parallel; their warnings become the
    /// scene's notes.
    pub(super) fn load_imports(&self, plans: &[ImportPlan]) -> R<ImportAssets> {
        use rayon::prelude::*;
        let mut files: Vec<(PathBuf, KeyPath)> = plans
            .iter()
            .map(|p| (p.file.clone(), p.key.key("file")))
            .collect();
        files.sort_by(|a, b| a.0.cmp(&b.0));
        files.dedup_by(|a, b| a.0 == b.0);
        let loaded = files
            .par_iter()
            .map(|(f, k)| {
                import::load(f)
                    .map(|m| (f.clone(), Arc::new(m)))
                    .map_err(|e| self.err(k, e.to_string()))
            })
            .collect::<R<Vec<_>>>()?;
        for (_, m) in &loaded {
            for w in &m.warnings {
                self.note(w.clone());
            }
        }
        Ok(loaded.into_iter().collect())
    }

    /// Appends each import's parts to the shapes (with their materials
    /// and textures) and its lights to the lights. Part names are made
    /// unique against every other shape name (`Cube`, `Cube#2`).
    pub(super) fn expand_imports(&self, plan: &mut Plan, assets: &ImportAssets) -> R<()> {
        let mut taken: HashSet<String> = plan
            .shapes
            .iter()
            .filter_map(|s| s.info.name.clone())
            .collect();
        taken.extend(plan.imports.iter().filter_map(|p| p.name.clone()));
        let imports = std::mem::take(&mut plan.imports);
        for ip in &imports {
            let file = &assets[&ip.file];
            let mut textures = TextureCache::new();
            let mut materials: HashMap<usize, u32> = HashMap::new();
            for part in &file.parts {
                let material = match (ip.material, part.material) {
                    (Some(m), _) => m,
                    (None, Some(k)) => match materials.get(&k) {
                        Some(&id) => id,
                        None => {
                            let m = self.runtime_material(
                                plan,
                                file,
                                &file.materials[k],
                                &mut textures,
                            );
                            plan.materials.push(m);
                            let id = plan.materials.len() as u32 - 1;
                            materials.insert(k, id);
                            id
                        }
                    },
                    (None, None) => {
                        let m = self.runtime_material(
                            plan,
                            file,
                            &ImportedMaterial::gltf_default(),
                            &mut textures,
                        );
                        plan.materials.push(m);
                        plan.materials.len() as u32 - 1
                    }
                };
                let name = part
                    .name
                    .as_deref()
                    .map(|n| import::unique_name(n, &mut taken));
                plan.shapes.push(ShapePlan {
                    kind: ShapeSource::Mesh(crate::geometry::shapes::MeshShape::Shared(
                        part.mesh.clone(),
                    )),
                    transform: ip.transform,
                    info: ShapeInfo {
                        name,
                        group: ip.name.clone(),
                        aliases: part.aliases.clone(),
                        origin: ip.transform.m.transform_point3(part.origin),
                        material,
                    },
                    key: ip.key.clone(),
                });
            }
            for l in &file.lights {
                let light = self.runtime_light(ip, l)?;
                plan.lights.push(LightPlan::Ready(light));
            }
        }
        Ok(())
    }

    /// The runtime material of an imported one: `principled`, each
    /// glTF factor and texture as it is (base colour × texture, metallic
    /// in B and roughness in G of the packed texture, transmission in R,
    /// emission × strength, the normal map and its scale). Colour images
    /// stay as decoded (sRGB → linear); data images (metallic-roughness,
    /// normal, transmission) get their stored values back
    /// ([`import::data_image`]). Each (image, colour or data, uv set, uv
    /// transform) becomes one texture per file; a texture on uv set 1
    /// reads the mesh's second set.
    fn runtime_material(
        &self,
        plan: &mut Plan,
        file: &Imported,
        m: &ImportedMaterial,
        textures: &mut TextureCache,
    ) -> Material {
        use crate::shading::material::{
            Channel, ColorParam, NormalMap, Principled, PrincipledParams, ScalarParam,
        };
        let mut tex = |t: &TextureRef, data: bool| -> u32 {
            let tr = t.transform;
            // The importer reads sets 0 and 1 (a higher set was warned
            // about and read as set 0).
            let uv_set = if t.uv_set == 1 {
                UvSet::Second
            } else {
                UvSet::First
            };
            let key = (
                t.image,
                data,
                uv_set,
                [
                    tr.offset.x,
                    tr.offset.y,
                    tr.rotation,
                    tr.scale.x,
                    tr.scale.y,
                ]
                .map(f32::to_bits),
            );
            if let Some((_, id)) = textures.iter().find(|(k, _)| *k == key) {
                return *id;
            }
            let src = &file.images[t.image];
            let image = if data {
                Arc::new(import::data_image(src))
            } else {
                src.clone()
            };
            plan.textures.push(TexturePlan::Ready(Texture::Image {
                image,
                transform: UvTransform::gltf(tr.offset, tr.rotation, tr.scale),
                uv_set,
            }));
            let id = plan.textures.len() as u32 - 1;
            textures.push((key, id));
            id
        };
        let params = PrincipledParams {
            base_color: ColorParam {
                factor: m.base_color,
                texture: m.base_color_texture.as_ref().map(|t| tex(t, false)),
            },
            metallic: ScalarParam {
                factor: m.metallic,
                texture: m
                    .metallic_roughness_texture
                    .as_ref()
                    .map(|t| (tex(t, true), Channel::B)),
            },
            roughness: ScalarParam {
                factor: m.roughness,
                texture: m
                    .metallic_roughness_texture
                    .as_ref()
                    .map(|t| (tex(t, true), Channel::G)),
            },
            transmission: ScalarParam {
                factor: m.transmission,
                texture: m
                    .transmission_texture
                    .as_ref()
                    .map(|t| (tex(t, true), Channel::R)),
            },
            ior: m.ior,
            thin: m.thin,
            emission: ColorParam {
                factor: m.emission,
                texture: m.emission_texture.as_ref().map(|t| tex(t, false)),
            },
            emission_strength: 1.0,
            normal_map: m.normal_texture.as_ref().map(|(t, scale)| NormalMap {
                texture: tex(t, true),
                scale: *scale,
            }),
        };
        Material::Principled(Box::new(Principled::new(params)))
    }

    /// An imported light placed by the shape's transform.
    fn runtime_light(&self, ip: &ImportPlan, l: &ImportedLight) -> R<Light> {
        let t = &ip.transform;
        let key = ip.key.key("file");
        let dir = |d: Vec3| {
            t.m.transform_vector3(d)
                .try_normalize()
                .ok_or_else(|| self.err(&key, "the transform collapses a light's direction"))
        };
        Ok(match *l {
            ImportedLight::Point {
                position,
                intensity,
            } => {
                let position = t.point(position);
                self.in_world(&key, [position])?;
                Light::Point {
                    position,
                    intensity,
                }
            }
            ImportedLight::Spot {
                position,
                direction,
                intensity,
                inner,
                outer,
            } => {
                let position = t.point(position);
                self.in_world(&key, [position])?;
                Light::Spot(crate::shading::light::Spot {
                    position,
                    axis: dir(direction)?,
                    intensity,
                    cos_outer: outer.cos(),
                    cos_inner: inner.cos(),
                })
            }
            ImportedLight::Directional {
                direction,
                irradiance,
            } => Light::Directional {
                direction: dir(direction)?,
                irradiance,
            },
        })
    }

    /// `[camera] from_gltf = "NAME"`: the glTF camera of that name, in
    /// the first `type = "gltf"` shape that has one, placed by that
    /// shape's transform, gives `position`, `look_at` ([`FROM_GLTF_LOOK_AT`]
    /// along its view axis), `up` and `fov` (its `yfov`; not when the lens gives a
    /// focal length). The file must not give those keys itself; a flag
    /// (`--fov`) still wins.
    pub(super) fn camera_from_gltf(&self, d: &mut SceneDescription) -> R<()> {
        let Some(name) = d.camera.as_ref().and_then(|c| c.from_gltf.clone()) else {
            return Ok(());
        };
        let cam_path = KeyPath::root().key("camera");
        let key = cam_path.key("from_gltf");
        let mut found = None;
        let mut names = Vec::new();
        for (i, s) in d.shapes.iter().enumerate() {
            if s.kind.as_deref() != Some("gltf") {
                continue;
            }
            let path = KeyPath::root().key("shapes").index(i);
            let Some(f) = &s.file else { continue };
            let (cams, _) = import::gltf::load_cameras(&self.asset_path(f))
                .map_err(|e| self.err(&path.key("file"), e.to_string()))?;
            if let Some(c) = cams.iter().find(|c| c.name == name) {
                let place = self.placement(&path, s)?;
                found = Some((c.clone(), place.transform));
                break;
            }
            names.extend(cams.into_iter().map(|c| c.name));
        }
        let Some((c, t)) = found else {
            return Err(self.err(
                &key,
                format!(
                    "no camera named '{name}' in the scene's glTF shapes{} (cameras: {})",
                    did_you_mean(&name, names.iter().map(|n| n.as_str())),
                    list(names.iter())
                ),
            ));
        };
        let m = t.m * c.to_world;
        let position = m.transform_point3(Vec3::ZERO);
        let forward = m.transform_vector3(Vec3::NEG_Z).try_normalize();
        let up = m.transform_vector3(Vec3::Y).try_normalize();
        let (Some(forward), Some(up)) = (forward, up) else {
            return Err(self.err(&key, format!("camera '{name}': its transform is singular")));
        };
        let cam = d.camera.as_mut().expect("from_gltf is a camera key");
        let focal = cam.lens.focal_length_mm.is_some();
        for (k, given) in [
            ("position", cam.position.is_some()),
            ("look_at", cam.look_at.is_some()),
            ("up", cam.up.is_some()),
            ("fov", cam.fov.is_some()),
        ] {
            if given && !self.given_by_flag(&cam_path.key(k)) {
                return Err(self.err(
                    &cam_path.key(k),
                    "cannot be combined with from_gltf (the glTF camera gives it)",
                ));
            }
        }
        let v = |p: Vec3| Some([p.x as f64, p.y as f64, p.z as f64]);
        cam.position = cam.position.or(v(position));
        cam.look_at = cam.look_at.or(v(position + forward * FROM_GLTF_LOOK_AT));
        cam.up = cam.up.or(v(up));
        if !focal && cam.fov.is_none() {
            cam.fov = Some(c.yfov.to_degrees() as f64);
        }
        let film = KeyPath::root().key("film");
        // A lone --width or --height keeps the file's aspect later on: only
        // the file's own size says what the film's shape is.
        let by_flag =
            self.given_by_flag(&film.key("width")) || self.given_by_flag(&film.key("height"));
        if let (Some(a), Some(w), Some(h), false) =
            (c.aspect_ratio, d.film.width, d.film.height, by_flag)
        {
            let film = w as f32 / h as f32;
            if (film / a - 1.0).abs() > 0.01 {
                self.note(format!(
                    "camera '{name}': the glTF aspectRatio is {a}, the film's {film}: the vertical field of view is kept"
                ));
            }
        }
        Ok(())
    }
}

/// How far along a glTF camera's view axis `from_gltf` puts `look_at`,
/// world units: only the direction matters, but a lens without a focus
/// key focuses there (and a lens switch converts the aperture at that
/// distance: give `focus_distance` for those).
pub const FROM_GLTF_LOOK_AT: f32 = 1.0;

/// The end of the note on a glTF without lights: what Blender's exporter
/// leaves out.
const BLENDER_DROPS_LIGHTS: &str = " (Blender's glTF exporter drops area lights and the world: use point, spot or sun lights with Include > Punctual Lights checked, or add lights in a scene file that imports the .glb, docs/import.md)";

/// Default vertical field of view of a camera that frames an asset,
/// degrees.
pub const FRAMING_FOV_DEG: f32 = 40.0;
/// Default film height of an asset rendered on its own, pixels (the width
/// follows the glTF camera's aspect ratio, else 3:2).
pub const ASSET_FILM_HEIGHT: u32 = 480;

/// The scene of an asset file rendered on its own (`dofray render
/// model.glb`), as TOML text: the file as one shape named after its stem;
/// its first glTF camera if it has one, else a camera that frames its
/// bounding sphere (centre `c`, radius `r`): looking at `c` from the
/// direction `(0, 0.35, 1)` (glTF's front, +z, slightly from above) at
/// the distance `1.1·r/sin(fov/2)` with a 40° vertical fov (a lens from the flags focuses on `c`, the
/// depth of `look_at`, unless they say otherwise); and if the file has no light and no emitter, a uniform white
/// environment of radiance 1. Also returns the notes on what was added.
pub fn asset_scene_text(path: &Path) -> Result<(String, Vec<String>), SceneError> {
    let fail = |message: String| SceneError {
        file: path.to_path_buf(),
        position: None,
        key: None,
        message,
    };
    let imported = import::load(path).map_err(|e| {
        fail(if e.element.is_empty() {
            e.message
        } else {
            format!("{}: {}", e.element, e.message)
        })
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "asset".into());
    let file = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let q = |s: &str| toml::Value::String(s.to_string()).to_string();
    let is_gltf = import::Importer::from_path(path) == Some(import::Importer::Gltf);
    let mut notes = Vec::new();
    let mut text = String::new();
    let aspect = imported
        .cameras
        .first()
        .filter(|_| is_gltf)
        .and_then(|c| c.aspect_ratio)
        .unwrap_or(1.5);
    let width = ((ASSET_FILM_HEIGHT as f32 * aspect).round() as u32).clamp(1, 8192);
    text += &format!("[film]\nwidth = {width}\nheight = {ASSET_FILM_HEIGHT}\n\n");
    text += &format!(
        "[[shapes]]\ntype = {}\nfile = {}\nname = {}\n\n",
        q(if is_gltf { "gltf" } else { "mesh" }),
        q(&file),
        q(&name)
    );
    match imported.cameras.first().filter(|_| is_gltf) {
        Some(c) => {
            text += &format!("[camera]\nfrom_gltf = {}\n", q(&c.name));
            if imported.cameras.len() > 1 {
                notes.push(format!(
                    "'{}': {} cameras; rendering through the first, '{}' (a scene file chooses with [camera] from_gltf)",
                    path.display(),
                    imported.cameras.len(),
                    c.name
                ));
            }
        }
        None => {
            let Some((lo, hi)) = imported.bounds() else {
                return Err(fail("has no geometry to frame".into()));
            };
            let c = 0.5 * (lo + hi);
            let r = (0.5 * (hi - lo).length()).max(1e-3);
            let d = 1.1 * r / (0.5 * FRAMING_FOV_DEG.to_radians()).sin();
            let eye = c + Vec3::new(0.0, 0.35, 1.0).normalize() * d;
            let f = |v: Vec3| format!("[{}, {}, {}]", v.x, v.y, v.z);
            text += &format!(
                "[camera]\nposition = {}\nlook_at = {}\nfov = {FRAMING_FOV_DEG}\n",
                f(eye),
                f(c),
            );
            notes.push(format!(
                "'{}': no camera in the file: framing its bounding sphere (centre {}, radius {r}) from +z with a {FRAMING_FOV_DEG}° field of view",
                path.display(),
                f(c)
            ));
        }
    }
    let emitters = imported
        .materials
        .iter()
        .any(|m| m.emission.max_element() > 0.0);
    if imported.lights.is_empty() && !emitters {
        text += "\n[[lights]]\ntype = \"environment\"\nradiance = 1\n";
        let blender = if is_gltf { BLENDER_DROPS_LIGHTS } else { "" };
        notes.push(format!(
            "'{}': no lights in the file: lit by a uniform white environment of radiance 1{blender}",
            path.display()
        ));
    }
    Ok((text, notes))
}
