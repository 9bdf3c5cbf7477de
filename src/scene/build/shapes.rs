//! `[[shapes]]`: the type, material and transform of each shape; the
//! kind's own keys are read by the kind (`crate::geometry::shapes`).

use super::imports::ImportPlan;
use super::{
    Assets, Build, Camera, KeyPath, R, ScaleValue, SceneDescription, ShapeInfo, ShapePlan,
    Transform, did_you_mean, list, scene_file,
};
use glam::Vec3;
use std::collections::HashMap;
use std::path::Path;

use crate::geometry::shapes::{Placement, ShapeSource, ShapeType};
use crate::import::Importer;

/// A `[[shapes]]` entry as validated: a shape, or a file to import
/// (expanded into shapes once loaded).
pub(super) enum PlannedShape {
    Shape(ShapePlan),
    Import(ImportPlan),
}

/// The keys every `[[shapes]]` table accepts, read here; each kind adds
/// its own ([`ShapeType::keys`]).
const COMMON: [&str; 5] = ["name", "material", "translate", "rotate", "scale"];

impl Build {
    /// One `[[shapes]]` entry: its type, material and placement here, the
    /// kind's own keys by the kind ([`ShapeSource::from_desc`]).
    pub(super) fn shape(
        &self,
        path: &KeyPath,
        s: &scene_file::ShapeDesc,
        mat_ids: &HashMap<String, u32>,
        d: &SceneDescription,
    ) -> R<PlannedShape> {
        let kind = self.required(&path.key("type"), &s.kind, "a shape")?;
        let ty: ShapeType = self.kind(&path.key("type"), kind)?;
        // An OBJ file without `material` brings its MTL materials.
        let obj_with_mtl = ty == ShapeType::Mesh
            && s.material.is_none()
            && s.positions.is_none()
            && s.file
                .as_deref()
                .is_some_and(|f| Importer::from_path(Path::new(f)) == Some(Importer::Obj));
        if ty == ShapeType::Gltf || obj_with_mtl {
            let allowed: Vec<&str> = COMMON.iter().chain(ty.keys()).copied().collect();
            self.only_keys(path, ty.name(), &allowed)?;
            let place = self.placement(path, s)?;
            let file = self.required(&path.key("file"), &s.file, "a glTF shape")?;
            if ty == ShapeType::Gltf && Importer::from_path(Path::new(file)) != Some(Importer::Gltf)
            {
                // A Blender (or other tool's) file: how to export glTF.
                let why = crate::import::not_read(Path::new(file), &[])
                    .map(|m| format!("'{file}' is {m}"))
                    .unwrap_or_else(|| format!("'{file}' is not a .gltf or .glb file"));
                return Err(self.err(&path.key("file"), why));
            }
            let material = match s.material {
                None => None,
                Some(_) => Some(self.shape_material(path, s, mat_ids, d)?),
            };
            return Ok(PlannedShape::Import(ImportPlan {
                file: self.asset_path(file),
                key: path.clone(),
                transform: place.transform,
                name: s.name.clone(),
                material,
            }));
        }
        let material = self.shape_material(path, s, mat_ids, d)?;
        let place = self.placement(path, s)?;
        let allowed: Vec<&str> = COMMON.iter().chain(ty.keys()).copied().collect();
        self.only_keys(path, ty.name(), &allowed)?;
        let kind = ShapeSource::from_desc(ty, self, path, s, &place)?;
        Ok(PlannedShape::Shape(ShapePlan {
            info: ShapeInfo {
                name: s.name.clone(),
                group: None,
                aliases: Vec::new(),
                origin: kind.origin(&place.transform),
                material,
            },
            kind,
            transform: place.transform,
            key: path.clone(),
        }))
    }

    /// `material`: required, one of the defined materials.
    fn shape_material(
        &self,
        path: &KeyPath,
        s: &scene_file::ShapeDesc,
        mat_ids: &HashMap<String, u32>,
        d: &SceneDescription,
    ) -> R<u32> {
        let m = self.required(&path.key("material"), &s.material, "a shape")?;
        mat_ids.get(m).copied().ok_or_else(|| {
            self.err(
                &path.key("material"),
                format!(
                    "unknown material '{m}'{} (materials defined: {})",
                    did_you_mean(m, d.materials.keys().map(|k| k.as_str())),
                    list(d.materials.keys())
                ),
            )
        })
    }

    /// `translate`, `rotate` (degrees) and `scale` (uniform or per axis,
    /// no zero component): the object-to-world transform.
    pub(super) fn placement(&self, path: &KeyPath, s: &scene_file::ShapeDesc) -> R<Placement> {
        let translate = self.vec3(&path.key("translate"), s.translate.unwrap_or([0.0; 3]))?;
        let rotate = self.vec3(&path.key("rotate"), s.rotate.unwrap_or([0.0; 3]))?;
        let scale = match &s.scale {
            None => Vec3::ONE,
            Some(ScaleValue::Uniform(k)) => Vec3::splat(self.finite(&path.key("scale"), *k)?),
            Some(ScaleValue::PerAxis(v)) => self.vec3(&path.key("scale"), *v)?,
        };
        if scale.min_element().abs() < 1e-12 || scale.abs().min_element() == 0.0 {
            return Err(self.err(&path.key("scale"), "must not be zero on any axis"));
        }
        let transform = Transform::from_srt(scale, rotate, translate)
            .ok_or_else(|| {
                self.err(
                    &path.key("scale"),
                    "gives a singular or out-of-range transform (each scale component must be non-zero, and the transform finite)",
                )
            })?;
        Ok(Placement { transform, scale })
    }
}

/// Nearest and farthest view-axis depth of a shape (exact for spheres;
/// over the corners / vertices for quads and meshes, which is exact for
/// flat faces).
pub(super) fn shape_depth_range(camera: &Camera, s: &ShapePlan, assets: &Assets) -> (f32, f32) {
    s.kind
        .depth_range(&s.transform, &|p| camera.depth(p), &assets.meshes)
}
