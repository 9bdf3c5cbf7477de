//! Wavefront OBJ with its MTL materials (`mtllib`, `usemtl`), read with
//! `tobj`. The faces are split into one part per material (faces without
//! `usemtl` form a part with the OBJ default material); each part's
//! vertices are re-indexed as [`crate::geometry::mesh::load_mesh`] does.
//!
//! MTL keys → [`ImportedMaterial`] (docs/import.md has the table):
//!
//! * `Kd` → base colour; `map_Kd` → base-colour texture (then the base
//!   colour factor is 1: the texture alone, as Blender's importer does).
//! * `Ns` (Blinn–Phong exponent) → roughness: the Beckmann–Phong
//!   correspondence `α = √(2/(Ns + 2))` (Walter et al. 2007), and
//!   dofray's perceptual roughness `r = √α`. Without `Ks` (or `Ks = 0`)
//!   there is no highlight: roughness 1.
//! * `illum` 3, 5 or 8 (ray-traced reflection) → metallic 1 with base
//!   colour `Ks`; otherwise metallic 0.
//! * `Ke` → emission (W·m⁻²·sr⁻¹), `map_Ke` → emission texture.
//! * `d` (dissolve) or `Tr` (= 1 − d) → transmission `1 − d` (dofray has
//!   no alpha coverage); `illum` 6 or 7 without `d` → transmission 1.
//! * `Ni` → ior (values below 1 are ignored with a warning).
//! * `map_Bump`, `bump`, `norm` → a tangent-space normal map (what
//!   exporters write there; height maps are not supported).
//!
//! A missing MTL file is a warning naming the path; its faces get the
//! default material. A texture that cannot be read is a warning naming
//! it and the material (`import::texture_warning`); the material renders
//! with the factor alone (`Kd` for `map_Kd`).

use super::{ImportError, Imported, ImportedMaterial, ImportedPart, TextureRef, UvTransform};
use crate::geometry::mesh::Mesh;
use crate::io::image::load_image;
use glam::Vec3;
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Reads an OBJ file and the MTL files it names (relative to its folder).
pub fn load(path: &Path) -> Result<Imported, ImportError> {
    let fail = |m: String| ImportError {
        file: path.to_path_buf(),
        element: String::new(),
        message: m,
    };
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let tried: RefCell<Vec<PathBuf>> = RefCell::new(Vec::new());
    let mut reader = bytes.as_slice();
    let (models, materials) = tobj::load_obj_buf(&mut reader, &opts, |p| {
        let file = dir.join(p);
        tried.borrow_mut().push(file.clone());
        let text = std::fs::read(&file).map_err(|_| tobj::LoadError::OpenFileFailed)?;
        tobj::load_mtl_buf(&mut text.as_slice())
    })
    .map_err(|e| fail(format!("OBJ parse error: {e}")))?;
    let mut out = Imported::default();
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            for f in tried.borrow().iter() {
                out.warnings.push(format!(
                    "'{}': mtllib '{}': cannot be read ({e}); its faces get the default material",
                    path.display(),
                    f.display()
                ));
            }
            Vec::new()
        }
    };
    // Convert every material (textures loaded once per file).
    let mut images: HashMap<PathBuf, Result<usize, String>> = HashMap::new();
    let mut mats = Vec::new();
    for m in &materials {
        mats.push(convert(path, &dir, m, &mut out, &mut images));
    }
    // Group the models' faces by material.
    let mut groups: Vec<(Option<usize>, Vec<&tobj::Model>)> = Vec::new();
    for m in &models {
        if m.mesh.indices.is_empty() {
            continue;
        }
        let id = m.mesh.material_id.filter(|&i| i < mats.len());
        match groups.iter_mut().find(|(k, _)| *k == id) {
            Some((_, v)) => v.push(m),
            None => groups.push((id, vec![m])),
        }
    }
    if groups.is_empty() {
        return Err(fail("malformed: the mesh has no faces".into()));
    }
    let mut default_index = None;
    for (id, models) in groups {
        let mesh = merge(path, &models)?;
        let (material, name) = match id {
            Some(i) => {
                let k = out.materials.len();
                out.materials.push(mats[i].clone());
                (k, materials[i].name.clone())
            }
            None => {
                let k = *default_index.get_or_insert_with(|| {
                    out.materials
                        .push(ImportedMaterial::obj_default("OBJ default material"));
                    out.materials.len() - 1
                });
                (k, "default".to_string())
            }
        };
        out.parts.push(ImportedPart {
            aliases: Vec::new(),
            origin: Vec3::ZERO,
            name: Some(name),
            mesh: Arc::new(mesh),
            material: Some(material),
        });
    }
    // Materials are pushed per part; names are the material names, unique
    // since MTL material names are.
    Ok(out)
}

/// The faces of `models` as one mesh (normals and uvs kept only if every
/// model has them), validated.
fn merge(path: &Path, models: &[&tobj::Model]) -> Result<Mesh, ImportError> {
    crate::geometry::mesh::merge_models(path, models).map_err(|e| ImportError {
        file: path.to_path_buf(),
        element: String::new(),
        message: e.to_string(),
    })
}

/// An MTL texture statement's file: the last word (options such as
/// `-bm 1.0` come first), relative to the OBJ's folder.
fn texture_file(dir: &Path, statement: &str) -> Option<PathBuf> {
    statement.split_whitespace().last().map(|f| dir.join(f))
}

/// What converting one MTL material reads and writes: the OBJ file (for
/// warnings), its folder (textures are relative to it), the material,
/// the import being built and the images loaded so far (once per file).
struct MtlContext<'a> {
    path: &'a Path,
    dir: &'a Path,
    m: &'a tobj::Material,
    out: &'a mut Imported,
    images: &'a mut HashMap<PathBuf, Result<usize, String>>,
}

impl MtlContext<'_> {
    /// A warning naming the OBJ file and the material.
    fn warn(&mut self, msg: String) {
        self.out.warnings.push(format!(
            "'{}': material '{}': {msg}",
            self.path.display(),
            self.m.name
        ));
    }

    /// The texture of MTL statement `key` (`statement`, its text), on uv
    /// set 0; `None` without one, or when its file cannot be read or
    /// decoded (a warning, [`super::texture_warning`]).
    fn texture(&mut self, key: &str, statement: Option<&String>) -> Option<TextureRef> {
        let file = texture_file(self.dir, statement?)?;
        let out = &mut *self.out;
        let slot = self.images.entry(file.clone()).or_insert_with(|| {
            load_image(&file)
                .map(|img| {
                    out.images.push(Arc::new(img));
                    out.images.len() - 1
                })
                .map_err(|e| e.to_string())
        });
        match slot {
            Ok(image) => Some(TextureRef {
                image: *image,
                uv_set: 0,
                transform: UvTransform::default(),
            }),
            Err(why) => {
                let w = super::texture_warning(self.path, &self.m.name, key, why);
                self.out.warnings.push(w);
                None
            }
        }
    }

    /// `Ni` → ior: 1.5 without it, and for a value below 1 (a warning).
    fn ior(&mut self) -> f32 {
        match self.m.optical_density {
            Some(n) if n.is_finite() && n >= 1.0 => n,
            Some(n) => {
                self.warn(format!("Ni {n} is below 1: ior 1.5 is used"));
                1.5
            }
            None => 1.5,
        }
    }
}

/// An MTL colour, clamped to [0, 1] per channel; black if not finite.
fn finite01(v: Vec3) -> Vec3 {
    if v.is_finite() {
        v.clamp(Vec3::ZERO, Vec3::ONE)
    } else {
        Vec3::ZERO
    }
}

/// `Ns` (Blinn–Phong exponent) → dofray's perceptual roughness
/// `√α`, `α = √(2/(Ns + 2))`; 1 (no highlight) without `Ns`, or without
/// a specular colour `ks` on a material that is not a mirror.
fn roughness(shininess: Option<f32>, ks: Vec3, mirror: bool) -> f32 {
    match shininess {
        Some(ns) if ns.is_finite() && ns >= 0.0 && (ks.max_element() > 0.0 || mirror) => {
            (2.0 / (ns + 2.0)).sqrt().sqrt()
        }
        _ => 1.0,
    }
}

/// `d` (dissolve), else `Tr` (= 1 − d), → transmission `1 − d`, in
/// [0, 1]; without either, 1 for `illum` 6 or 7, else 0.
fn transmission(m: &tobj::Material, illum: u8) -> f32 {
    let dissolve = m
        .dissolve
        .or_else(|| {
            m.unknown_param
                .get("Tr")
                .and_then(|t| t.trim().parse::<f32>().ok())
                .map(|tr| 1.0 - tr)
        })
        .filter(|d| d.is_finite())
        .map(|d| d.clamp(0.0, 1.0));
    match dissolve {
        Some(d) => 1.0 - d,
        None if matches!(illum, 6 | 7) => 1.0,
        None => 0.0,
    }
}

/// `Ke` → emitted radiance (W·m⁻²·sr⁻¹), non-negative; black if absent
/// or not finite.
fn emission(m: &tobj::Material) -> Vec3 {
    m.emissive
        .map(Vec3::from_array)
        .filter(|e| e.is_finite())
        .unwrap_or(Vec3::ZERO)
        .max(Vec3::ZERO)
}

/// One MTL material (see the module docs for the mapping); its textures
/// are read in the order `map_Kd`, `map_Ke`, `map_Bump` (`Ni`'s warning
/// between the first two).
fn convert(
    path: &Path,
    dir: &Path,
    m: &tobj::Material,
    out: &mut Imported,
    images: &mut HashMap<PathBuf, Result<usize, String>>,
) -> ImportedMaterial {
    let mut cx = MtlContext {
        path,
        dir,
        m,
        out,
        images,
    };
    let illum = m.illumination_model.unwrap_or(2);
    let kd = finite01(m.diffuse.map(Vec3::from_array).unwrap_or(Vec3::splat(0.8)));
    let ks = finite01(m.specular.map(Vec3::from_array).unwrap_or(Vec3::ZERO));
    let base_color_texture = cx.texture("map_Kd", m.diffuse_texture.as_ref());
    let mirror = matches!(illum, 3 | 5 | 8);
    let roughness = roughness(m.shininess, ks, mirror);
    let transmission = transmission(m, illum);
    let ior = cx.ior();
    let emission = emission(m);
    let emission_texture = cx.texture("map_Ke", m.unknown_param.get("map_Ke"));
    let normal = m
        .normal_texture
        .as_ref()
        .or_else(|| m.unknown_param.get("norm"));
    let normal_texture = cx.texture("map_Bump", normal).map(|t| (t, 1.0));
    ImportedMaterial {
        name: m.name.clone(),
        base_color: if mirror {
            ks
        } else if base_color_texture.is_some() {
            Vec3::ONE
        } else {
            kd
        },
        alpha: 1.0,
        base_color_texture: if mirror { None } else { base_color_texture },
        metallic: if mirror { 1.0 } else { 0.0 },
        roughness,
        metallic_roughness_texture: None,
        normal_texture,
        emission,
        emission_texture,
        transmission,
        transmission_texture: None,
        ior,
        // An OBJ object with `d < 1` is a solid of glass: refracting.
        thin: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mtl(text: &str) -> ImportedMaterial {
        let m = tobj::load_mtl_buf(&mut text.as_bytes()).unwrap().0;
        let mut out = Imported::default();
        convert(
            Path::new("t.obj"),
            Path::new("."),
            &m[0],
            &mut out,
            &mut HashMap::new(),
        )
    }

    #[test]
    fn mtl_keys_map_as_documented() {
        // Ns = 98: α = √(2/100) = 0.1414, roughness = √α = 0.3761.
        let m =
            mtl("newmtl a\nKd 0.5 0.25 1.5\nKs 0.5 0.5 0.5\nNs 98\nNi 1.33\nd 0.25\nKe 1 2 3\n");
        assert!((m.roughness - 0.02f32.sqrt().sqrt()).abs() < 1e-6);
        assert_eq!(m.base_color, Vec3::new(0.5, 0.25, 1.0), "clamped");
        assert_eq!((m.metallic, m.ior, m.transmission), (0.0, 1.33, 0.75));
        assert_eq!(m.emission, Vec3::new(1.0, 2.0, 3.0));
        // No Ks: no highlight, whatever Ns says.
        assert_eq!(mtl("newmtl a\nKd 1 1 1\nNs 500\n").roughness, 1.0);
        // Tr = 1 − d; illum 7 alone means a clear glass; illum 3 a mirror.
        assert!((mtl("newmtl a\nTr 0.4\n").transmission - 0.4).abs() < 1e-6);
        assert_eq!(mtl("newmtl a\nillum 7\n").transmission, 1.0);
        let mirror = mtl("newmtl a\nKs 0.9 0.8 0.7\nNs 1000\nillum 3\n");
        assert_eq!(
            (mirror.metallic, mirror.base_color),
            (1.0, Vec3::new(0.9, 0.8, 0.7))
        );
        assert!(mirror.roughness < 0.25);
    }
}
