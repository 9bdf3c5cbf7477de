//! From a parsed [`SceneDescription`] to a runtime [`Scene`]: validation
//! (every number checked, every name resolved, errors located in the file),
//! then loading of heavy assets (meshes, images), then assembly.

mod animate;
mod camera;
mod imports;
mod lights;
mod materials;
mod settings;
mod shapes;
mod textures;
mod warnings;

pub(crate) use crate::params::{Ctx, Kind, Origin, R};
use lights::LightPlan;
use materials::MaterialTable;
use textures::TexturePlan;

use crate::camera::aperture::ImageAperture;
use crate::camera::{
    Camera, CameraFrame, FULL_FRAME_HEIGHT_MM, FULL_FRAME_WIDTH_MM, Film, Lens, LensPlan, Pinhole,
    Sensor,
};
use crate::geometry::Transform;
use crate::geometry::mesh;
use crate::geometry::shapes::{MeshAssets, Primitives, PrimitivesBuilder, ShapeSource};
use crate::io::image::{self as image_io, RgbImage};
use crate::sampling::filter::Filter;
use crate::sampling::sampler::SamplerKind;
use crate::scene::animation::frame_seed;
use crate::scene::file::{
    self as scene_file, AdaptiveDesc, ApertureDesc, ColorOrTexture, ColorValue, KeyPath, Locator,
    ScaleValue, SceneDescription,
};
pub use crate::scene::overrides::Overrides;
use crate::scene::settings::{Adaptive, Aov, LensLightMode, Settings};
use crate::scene::{Scene, ShapeInfo};
use crate::shading::light::{EnvMap, Environment, Light, Spot};
use crate::shading::material::Material;
use crate::shading::texture::{NoisePattern, SolidSpace, Texture};
use glam::Vec3;
pub use imports::asset_scene_text;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use crate::params::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, MAX_WORLD_COORD};
/// Largest scene file, bytes (256 MiB).
pub const MAX_SCENE_FILE_BYTES: u64 = 256 << 20;
/// Largest accepted sample count per pixel.
pub const MAX_SPP: i64 = 1 << 20;
/// Smallest vertical field of view, degrees (a 1.4 km focal length on a
/// 24 mm film height).
pub const MIN_FOV_DEG: f32 = 1e-3;
/// Largest `max_depth` (path segments) other than -1 (unlimited).
pub const MAX_DEPTH: i32 = 1024;

pub use crate::params::SceneError;
pub(crate) use crate::params::{did_you_mean, show};

/// A scene ready to render, with its settings.
pub struct LoadedScene {
    pub scene: Scene,
    pub settings: Settings,
    /// The file's values with the command-line overrides laid over them.
    pub description: SceneDescription,
    /// For each shape, its nearest and farthest view-axis depth (camera
    /// space z, world units): exact for spheres, quads and meshes (over
    /// their vertices).
    pub shape_depths: Vec<(f32, f32)>,
    /// Why the image will be black or empty, if it will (no shapes, no
    /// lights, ...): the scene is valid and renders; print these.
    pub warnings: Vec<String>,
    /// The frame built, for a scene with `[animation]`.
    pub frame: Option<FrameInfo>,
}

/// Which frame of an animated scene was built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameInfo {
    /// The frame, 0 … frames−1.
    pub frame: u32,
    /// The animation's frame count.
    pub frames: u32,
    /// Frames per second.
    pub fps: f64,
    /// The scene's seed before [`frame_seed`] (`[render] seed` or
    /// `--seed`).
    pub scene_seed: u64,
}

impl FrameInfo {
    /// The frame's time, seconds: frame/fps.
    pub fn time_s(&self) -> f64 {
        f64::from(self.frame) / self.fps
    }
}

/// The frame count of the scene text's `[animation]`, `None` without one
/// (or when the text does not parse: the build reports that).
pub fn animation_frames(text: &str) -> Option<i64> {
    scene_file::parse(text).ok()?.animation?.frames
}

/// [`animation_frames`] of a scene file; `None` for an asset file (a
/// `.glb`, `.gltf` or `.obj` rendered on its own is a still).
pub fn animation_frames_of_file(path: &Path) -> Result<Option<i64>, SceneError> {
    if crate::import::Importer::from_path(path).is_some() {
        return Ok(None);
    }
    Ok(animation_frames(&read_scene_text(path)?))
}

/// Reads and builds a scene file. Relative asset paths are relative to the
/// file's folder.
pub fn load_scene_file(path: &Path, overrides: &Overrides) -> Result<LoadedScene, SceneError> {
    load_scene_file_frame(path, overrides, None)
}

/// Reads the scene file's text, at most [`MAX_SCENE_FILE_BYTES`]; the file
/// of another tool (a `.blend`, …: [`crate::import::not_read`]) is an
/// error saying how to export glTF. Every command reads scene files here.
pub fn read_scene_text(path: &Path) -> Result<String, SceneError> {
    let fail = |message: String| SceneError {
        file: path.to_path_buf(),
        position: None,
        key: None,
        message,
    };
    // Read at most one byte past the limit: a device such as /dev/zero, or
    // a wrong file, must not fill the memory.
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| {
            use std::io::Read;
            f.take(MAX_SCENE_FILE_BYTES + 1).read_to_end(&mut bytes)
        })
        .map_err(|e| fail(format!("cannot read scene file: {e}")))?;
    if let Some(m) = crate::import::not_read(path, &bytes) {
        return Err(fail(format!("cannot read scene file: it is {m}")));
    }
    if bytes.len() as u64 > MAX_SCENE_FILE_BYTES {
        return Err(fail(format!(
            "scene file is larger than {} MiB (put big meshes in OBJ/PLY files)",
            MAX_SCENE_FILE_BYTES >> 20
        )));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        fail(format!(
            "cannot read scene file: not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    Ok(text)
}

/// [`load_scene_file`] for frame `frame` of an animated scene (`None`:
/// frame 0; see [`load_scene_str_frame`]).
pub fn load_scene_file_frame(
    path: &Path,
    overrides: &Overrides,
    frame: Option<u32>,
) -> Result<LoadedScene, SceneError> {
    if crate::import::Importer::from_path(path).is_some() {
        // An asset rendered on its own (a .glb, .gltf or .obj) is a still.
        return match frame {
            None => load_scene_or_asset(path, overrides),
            Some(k) => Err(SceneError {
                file: path.to_path_buf(),
                position: None,
                key: None,
                message: format!(
                    "frame {k}: an asset file has no [animation]; import it into a scene file that has one"
                ),
            }),
        };
    }
    let text = read_scene_text(path)?;
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    load_scene_str_frame(&text, path, &base, overrides, frame)
}

/// Reads and builds a scene file, or renders an asset file on its own:
/// a `.gltf`, `.glb` or `.obj` path is imported into a scene of its own
/// ([`imports::asset_scene_text`]: the file's camera or one that frames
/// it, and a light if it has none), with the flags laid over it.
pub fn load_scene_or_asset(path: &Path, overrides: &Overrides) -> Result<LoadedScene, SceneError> {
    if crate::import::Importer::from_path(path).is_none() {
        return load_scene_file(path, overrides);
    }
    let (text, notes) = imports::asset_scene_text(path)?;
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    // `--strict` once the asset's own notes have joined the warnings.
    let lenient = Overrides {
        warnings: Default::default(),
        ..overrides.clone()
    };
    let mut loaded = load_scene_str(&text, path, &base, &lenient).map_err(|mut e| {
        // The generated text's lines mean nothing to the user.
        e.position = None;
        e
    })?;
    loaded.warnings.splice(0..0, notes);
    warnings::enforce(path, &loaded.warnings, overrides.warnings)?;
    Ok(loaded)
}

/// Builds a scene held in memory, with no command-line overrides; it is
/// named `<inline>` in errors and relative asset paths resolve against the
/// current folder. For tests and embedding.
pub fn load_scene_text(text: &str) -> Result<LoadedScene, SceneError> {
    load_scene_str(
        text,
        Path::new("<inline>"),
        Path::new("."),
        &Overrides::default(),
    )
}

/// Builds a scene from text; `file` names it in errors, `base_dir` anchors
/// relative asset paths.
pub fn load_scene_str(
    text: &str,
    file: &Path,
    base_dir: &Path,
    overrides: &Overrides,
) -> Result<LoadedScene, SceneError> {
    load_scene_str_frame(text, file, base_dir, overrides, None)
}

/// [`load_scene_str`] for frame `frame` of a scene with `[animation]`
/// (`None`: frame 0): the frame's camera and lens values laid over the
/// description, then the normal validation, with the frame's seed
/// ([`frame_seed`]). `Some` frame of a scene without `[animation]`, or
/// past its frames, is an error.
pub fn load_scene_str_frame(
    text: &str,
    file: &Path,
    base_dir: &Path,
    overrides: &Overrides,
    frame: Option<u32>,
) -> Result<LoadedScene, SceneError> {
    let locator = Locator::new(text);
    let file_desc = scene_file::parse(text).map_err(|e| SceneError {
        file: file.to_path_buf(),
        position: e.span.clone().map(|s| locator.line_col(s.start)),
        // Type errors come with a position only: name the key there.
        key: e
            .span
            .and_then(|s| locator.key_at(s.start))
            .map(|k| k.to_string()),
        message: crate::params::error::plain_parse_message(&e.message),
    })?;
    let (mut desc, flags) = overrides.layer(&file_desc);
    let mut cx = Build {
        cx: Ctx {
            scene_film: (file_desc.film.width, file_desc.film.height),
            ..Ctx::new(file.to_path_buf(), base_dir.to_path_buf(), locator, flags)
        },
        scene_lens: file_desc
            .camera
            .as_ref()
            .map(|c| c.lens.clone())
            .unwrap_or_default(),
    };
    cx.camera_from_gltf(&mut desc)?;
    let anim = cx.animation(&desc, frame)?;
    let base_desc = desc.clone();
    if let Some((a, k)) = &anim {
        let req = animate::FrameRequest {
            anim: a,
            frame: *k,
            focus: None,
            dolly: None,
        };
        cx.apply_frame(&mut desc, &req);
    }
    let mut plan = cx.validate(&desc)?;
    let assets = cx.load_assets(&plan)?;
    if let Some((a, k)) = &anim
        && a.needs_depths()
    {
        let req = cx.resolve_frame(a, *k, &base_desc, plan, &assets)?;
        desc = base_desc.clone();
        cx.notes.lock().unwrap_or_else(|e| e.into_inner()).clear();
        cx.apply_frame(&mut desc, &req);
        plan = cx.validate(&desc)?;
    }
    let (scene, mut settings, shape_depths) = cx.assemble(plan, assets)?;
    let frame_info = anim.as_ref().map(|(a, k)| FrameInfo {
        frame: *k,
        frames: a.frames,
        fps: a.fps,
        scene_seed: settings.seed,
    });
    if let Some(f) = &frame_info {
        settings.seed = frame_seed(f.scene_seed, f.frame);
    }
    let mut warnings = std::mem::take(&mut *cx.notes.lock().unwrap_or_else(|e| e.into_inner()));
    warnings.extend(warnings::scene_warnings(
        &scene,
        &settings,
        &shape_depths,
        &desc,
    ));
    warnings::enforce(file, &warnings, overrides.warnings)?;
    Ok(LoadedScene {
        scene,
        settings,
        description: desc,
        shape_depths,
        warnings,
        frame: frame_info,
    })
}

/// One scene being built: the parameter view ([`Ctx`], which every kind
/// reads its keys through) and what only the scene's own steps need.
pub(crate) struct Build {
    cx: Ctx,
    /// The file's own `[camera.lens]` (before the flags): the lens a
    /// `--lens-model` converts from.
    scene_lens: scene_file::LensDesc,
}

/// The scene's steps read values through the parameter view.
impl std::ops::Deref for Build {
    type Target = Ctx;
    fn deref(&self) -> &Ctx {
        &self.cx
    }
}

impl std::ops::DerefMut for Build {
    fn deref_mut(&mut self) -> &mut Ctx {
        &mut self.cx
    }
}

/// The validated camera: frame, film and sensor, and the lens model with
/// what it still needs from the assets and the primitives.
struct CameraPlan {
    frame: CameraFrame,
    film: Film,
    sensor: Sensor,
    lens: LensPlan,
    /// Whether a flag switched the lens model away from the file's.
    lens_switched: bool,
}

/// What validation produces: runtime values, plus the assets to load.
struct Plan {
    settings: Settings,
    camera: CameraPlan,
    textures: Vec<TexturePlan>,
    materials: Vec<Material>,
    shapes: Vec<ShapePlan>,
    /// Files to import, expanded into `shapes` at assembly.
    imports: Vec<imports::ImportPlan>,
    lights: Vec<LightPlan>,
}

struct ShapePlan {
    kind: ShapeSource,
    transform: Transform,
    info: ShapeInfo,
    key: KeyPath,
}

struct Assets {
    images: HashMap<PathBuf, Arc<RgbImage>>,
    meshes: MeshAssets,
    imported: imports::ImportAssets,
}

/// The scene, its settings and each shape's view-axis depth range.
type Assembled = (Scene, Settings, Vec<(f32, f32)>);

impl Build {
    /// Every table checked, in the order errors are reported: settings,
    /// camera, textures, materials, shapes, lights.
    fn validate(&self, d: &SceneDescription) -> R<Plan> {
        let mut settings = self.settings(d)?;
        let mut camera = self.camera(d, &settings)?;
        self.image_plane_sampler(d, &mut camera, &mut settings)?;
        let root = KeyPath::root();
        let mut textures = self.textures(d)?;
        let MaterialTable {
            materials,
            ids: mat_ids,
        } = self.materials(d, &mut textures)?;
        let mut shapes = Vec::new();
        let mut imports = Vec::new();
        for (i, s) in d.shapes.iter().enumerate() {
            let path = root.key("shapes").index(i);
            // Names are how focus_on and `dofray info` refer to shapes:
            // each must say which one.
            if let Some(name) = &s.name {
                if name.trim().is_empty() {
                    return Err(self.err(&path.key("name"), "must not be empty"));
                }
                if let Some(j) = d.shapes[..i]
                    .iter()
                    .position(|o| o.name.as_deref() == Some(name.as_str()))
                {
                    return Err(self.err(
                        &path.key("name"),
                        format!("'{name}' is already the name of shapes[{j}]; shape names must be unique"),
                    ));
                }
            }
            match self.shape(&path, s, &mat_ids, d)? {
                shapes::PlannedShape::Shape(p) => shapes.push(p),
                shapes::PlannedShape::Import(p) => imports.push(p),
            }
        }
        let lights = self.lights(d)?;
        Ok(Plan {
            settings,
            camera,
            textures: textures.plans,
            materials,
            shapes,
            imports,
            lights,
        })
    }

    /// Loads every mesh and image the plan names, each file once, in
    /// parallel.
    fn load_assets(&self, plan: &Plan) -> R<Assets> {
        use rayon::prelude::*;
        let mut image_files: Vec<(PathBuf, KeyPath)> = Vec::new();
        for t in &plan.textures {
            if let TexturePlan::Image { file, key, .. } = t {
                image_files.push((file.clone(), key.clone()));
            }
        }
        if let Some(a) = plan.camera.lens.aperture_image() {
            image_files.push((a.file.clone(), a.key.clone()));
        }
        for l in &plan.lights {
            if let LightPlan::Environment {
                map: Some((f, k)), ..
            } = l
            {
                image_files.push((f.clone(), k.clone()));
            }
        }
        let mesh_files: Vec<(PathBuf, KeyPath)> = plan
            .shapes
            .iter()
            .filter_map(|s| Some((s.kind.mesh_file()?.to_path_buf(), s.key.key("file"))))
            .collect();
        image_files.sort_by(|a, b| a.0.cmp(&b.0));
        image_files.dedup_by(|a, b| a.0 == b.0);
        let mut mesh_files = mesh_files;
        mesh_files.sort_by(|a, b| a.0.cmp(&b.0));
        mesh_files.dedup_by(|a, b| a.0 == b.0);
        let images = image_files
            .par_iter()
            .map(|(f, k)| {
                let mut img = image_io::load_image(f).map_err(|e| self.err(k, e.to_string()))?;
                // Textures, environment maps and aperture masks all hold
                // radiance or transmission: finite, and small enough that
                // sums of them stay finite in f32. Negative values (HDR
                // conversions leave small ones) are clamped to 0.
                if let Some((x, y, c)) = img.find_pixel(|c| !c.is_finite() || c.max_element() > 1e30)
                {
                    return Err(self.err(
                        k,
                        format!(
                            "image '{}': pixel ({x}, {y}) is {:?}; pixel values must be finite and at most 1e30",
                            f.display(),
                            c.to_array()
                        ),
                    ));
                }
                for c in &mut img.pixels {
                    *c = c.max(Vec3::ZERO);
                }
                Ok((f.clone(), Arc::new(img)))
            })
            .collect::<R<HashMap<_, _>>>()?;
        let meshes = mesh_files
            .par_iter()
            .map(|(f, k)| {
                if let Some(m) = crate::import::not_read(f, &[]) {
                    return Err(self.err(k, format!("'{}' is {m}", f.display())));
                }
                mesh::load_mesh(f)
                    .map(|m| (f.clone(), Arc::new(m)))
                    .map_err(|e| self.err(k, e.to_string()))
            })
            .collect::<R<HashMap<_, _>>>()?;
        let imported = self.load_imports(&plan.imports)?;
        Ok(Assets {
            images,
            meshes,
            imported,
        })
    }

    fn assemble(&self, plan: Plan, assets: Assets) -> R<Assembled> {
        let mut plan = plan;
        self.expand_imports(&mut plan, &assets.imported)?;
        let textures = plan
            .textures
            .into_iter()
            .map(|t| t.finish(&assets.images))
            .collect();
        let aperture_image = self.aperture_image(&plan.camera, &assets)?;
        // The environment map takes its image by value: moved out of the
        // asset table when nothing else holds it (no copy of what can be
        // 0.8 GB), copied when a texture shares the file.
        let Assets {
            mut images,
            meshes,
            imported,
        } = assets;
        let lights = plan
            .lights
            .into_iter()
            .map(|l| l.finish(&mut images))
            .collect();
        let assets = Assets {
            images,
            meshes,
            imported,
        };
        let provisional = Self::provisional_camera(&plan.camera);
        let shape_depths: Vec<(f32, f32)> = plan
            .shapes
            .iter()
            .map(|s| shapes::shape_depth_range(&provisional, s, &assets))
            .collect();
        let mut builder = PrimitivesBuilder::new();
        let mut shapes = Vec::with_capacity(plan.shapes.len());
        for (i, s) in plan.shapes.into_iter().enumerate() {
            let id = i as u32;
            s.kind
                .check_assets(self, &s.key, &s.transform, &assets.meshes)?;
            s.kind.check_room(self, &s.key, &builder, &assets.meshes)?;
            s.kind
                .add_to(&mut builder, &s.transform, id, &assets.meshes);
            shapes.push(s.info);
        }
        let primitives = builder.build();
        let camera = self.build_camera(
            plan.camera,
            aperture_image,
            &primitives,
            &shapes,
            &shape_depths,
        )?;
        let scene = Scene::new(camera, primitives, shapes, plan.materials, textures, lights);
        Ok((scene, plan.settings, shape_depths))
    }
}

fn list<'a>(names: impl Iterator<Item = &'a String>) -> String {
    let v: Vec<&str> = names.map(|s| s.as_str()).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Helpers shared by the scene-building unit tests.
#[cfg(test)]
mod tests_util {
    /// The error a scene text is refused with, as printed (it panics if the
    /// scene is accepted).
    pub(super) fn error(text: &str) -> String {
        match super::load_scene_text(text) {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }
}
