//! From a parsed [`SceneDescription`] to a runtime [`Scene`]: validation
//! (every number checked, every name resolved, errors located in the file),
//! then loading of heavy assets (meshes, images), then assembly.

mod camera;
mod settings;
mod shapes;
mod textures;
mod values;

use crate::camera::aperture::{Aperture, ImageAperture};
use crate::camera::{
    Camera, CameraFrame, FULL_FRAME_HEIGHT_MM, FULL_FRAME_WIDTH_MM, Lens, LensOptions, Sensor,
};
use crate::geometry::Transform;
use crate::geometry::mesh::{self, Mesh};
use crate::geometry::shapes::{Primitives, PrimitivesBuilder};
use crate::io::image::{self as image_io, RgbImage};
use crate::render::aov::Aov;
use crate::render::{Adaptive, Settings};
use crate::sampling::filter::Filter;
use crate::sampling::sampler::SamplerKind;
use crate::scene::file::{
    self as scene_file, AdaptiveDesc, ApertureDesc, ColorOrTexture, ColorValue, KeyPath, Locator,
    ScaleValue, SceneDescription,
};
use crate::scene::{Scene, ShapeInfo};
use crate::shading::light::{EnvMap, Environment, Light};
use crate::shading::material::Material;
use crate::shading::texture::{NoisePattern, SolidSpace, Texture};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest accepted image side, pixels.
pub const MAX_IMAGE_SIDE: i64 = 32_768;
/// Largest accepted image, pixels (`2²⁶` ≈ 67 Mpixel).
pub const MAX_IMAGE_PIXELS: i64 = 1 << 26;
/// Largest scene file, bytes (256 MiB).
pub const MAX_SCENE_FILE_BYTES: u64 = 256 << 20;
/// Largest accepted sample count per pixel.
pub const MAX_SPP: i64 = 1 << 20;
/// Largest distance of any geometry or camera point from the origin in any
/// coordinate, world units.
pub const MAX_WORLD_COORD: f32 = 1e15;
/// Smallest vertical field of view, degrees (a 1.4 km focal length on a
/// 24 mm film height).
pub const MIN_FOV_DEG: f32 = 1e-3;
/// Largest `max_depth` (path segments) other than -1 (unlimited).
pub const MAX_DEPTH: i32 = 1024;

pub use crate::scene::error::SceneError;
pub(crate) use crate::scene::error::show;

/// Values given on the command line; they replace the file's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    pub spp: Option<i64>,
    pub width: Option<i64>,
    pub height: Option<i64>,
    pub seed: Option<i64>,
    pub threads: Option<i64>,
    pub sampler: Option<String>,
    /// World units.
    pub aperture_radius: Option<f64>,
    /// World units along the view axis.
    pub focus_distance: Option<f64>,
    /// AOV names (`--aov depth,coc`); replaces `[film] aovs`.
    pub aovs: Option<Vec<String>>,
    /// f-number (replaces the file's aperture_radius / f_number).
    pub f_number: Option<f64>,
    /// Autofocus pixel `[x, y]` (replaces the file's focus_distance /
    /// focus_at / focus_on).
    pub focus_at: Option<[f64; 2]>,
    /// `--lens-model`: `pinhole`, `thin`, `image-plane`.
    pub lens_model: Option<String>,
    /// `--aperture-pixels`: image-plane grid side, pixels.
    pub aperture_pixels: Option<f64>,
    /// `--image-plane-distance`: world units.
    pub image_plane_distance: Option<f64>,
    /// `--jitter`: image-plane grid jittered or uniform.
    pub jitter: Option<bool>,
    /// `--lens-light-sampling`.
    pub lens_light_sampling: Option<bool>,
}

/// A scene ready to render, with its settings.
pub struct LoadedScene {
    pub scene: Scene,
    pub settings: Settings,
    pub description: SceneDescription,
    /// For each shape, its nearest and farthest view-axis depth (camera
    /// space z, world units): exact for spheres, quads and meshes (over
    /// their vertices).
    pub shape_depths: Vec<(f32, f32)>,
}

/// Reads and builds a scene file. Relative asset paths are relative to the
/// file's folder.
pub fn load_scene_file(path: &Path, overrides: &Overrides) -> Result<LoadedScene, SceneError> {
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
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    load_scene_str(&text, path, &base, overrides)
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
    let locator = Locator::new(text);
    let mut desc = scene_file::parse(text).map_err(|e| SceneError {
        file: file.to_path_buf(),
        position: e.span.clone().map(|s| locator.line_col(s.start)),
        // Type errors come with a position only: name the key there.
        key: e
            .span
            .and_then(|s| locator.key_at(s.start))
            .map(|k| k.to_string()),
        message: e.message,
    })?;
    let overridden = apply_overrides(&mut desc, overrides);
    let cx = Ctx {
        file: file.to_path_buf(),
        base_dir: base_dir.to_path_buf(),
        locator,
        overridden,
    };
    let plan = cx.validate(&desc)?;
    let assets = cx.load_assets(&plan)?;
    let (scene, settings, shape_depths) = cx.assemble(plan, assets)?;
    Ok(LoadedScene {
        scene,
        settings,
        description: desc,
        shape_depths,
    })
}

/// Applies overrides; returns the key paths they replaced with the flag
/// that did it.
fn apply_overrides(d: &mut SceneDescription, o: &Overrides) -> Vec<(String, &'static str)> {
    let mut out = Vec::new();
    macro_rules! set {
        ($src:expr, $dst:expr, $key:literal, $flag:literal) => {
            if let Some(v) = $src.clone() {
                $dst = Some(v);
                out.push(($key.to_string(), $flag));
            }
        };
    }
    set!(o.spp, d.render.spp, "render.spp", "--spp");
    set!(o.seed, d.render.seed, "render.seed", "--seed");
    set!(o.threads, d.render.threads, "render.threads", "--threads");
    set!(o.sampler, d.render.sampler, "render.sampler", "--sampler");
    set!(
        o.lens_light_sampling,
        d.render.lens_light_sampling,
        "render.lens_light_sampling",
        "--lens-light-sampling"
    );
    set!(o.width, d.film.width, "film.width", "--width");
    set!(o.height, d.film.height, "film.height", "--height");
    set!(o.aovs, d.film.aovs, "film.aovs", "--aov");
    if o.aperture_radius.is_some()
        || o.focus_distance.is_some()
        || o.f_number.is_some()
        || o.focus_at.is_some()
    {
        let cam = d.camera.get_or_insert_with(Default::default);
        // A flag replaces the file's equivalent keys.
        if o.aperture_radius.is_some() {
            cam.lens.f_number = None;
        }
        if o.f_number.is_some() {
            cam.lens.aperture_radius = None;
        }
        if o.focus_distance.is_some() || o.focus_at.is_some() {
            cam.lens.focus_distance = None;
            cam.lens.focus_at = None;
            cam.lens.focus_on = None;
        }
        set!(
            o.f_number,
            cam.lens.f_number,
            "camera.lens.f_number",
            "--f-number"
        );
        set!(
            o.focus_at,
            cam.lens.focus_at,
            "camera.lens.focus_at",
            "--focus-at"
        );
        set!(
            o.aperture_radius,
            cam.lens.aperture_radius,
            "camera.lens.aperture_radius",
            "--aperture-radius"
        );
        set!(
            o.focus_distance,
            cam.lens.focus_distance,
            "camera.lens.focus_distance",
            "--focus-distance"
        );
    }
    if o.lens_model.is_some()
        || o.aperture_pixels.is_some()
        || o.image_plane_distance.is_some()
        || o.jitter.is_some()
    {
        let cam = d.camera.get_or_insert_with(Default::default);
        set!(
            o.lens_model,
            cam.lens.model,
            "camera.lens.model",
            "--lens-model"
        );
        set!(
            o.aperture_pixels,
            cam.lens.aperture_pixels,
            "camera.lens.aperture_pixels",
            "--aperture-pixels"
        );
        set!(
            o.image_plane_distance,
            cam.lens.image_plane_distance,
            "camera.lens.image_plane_distance",
            "--image-plane-distance"
        );
        set!(o.jitter, cam.lens.jitter, "camera.lens.jitter", "--jitter");
    }
    out
}

pub(crate) struct Ctx {
    file: PathBuf,
    base_dir: PathBuf,
    locator: Locator,
    overridden: Vec<(String, &'static str)>,
}

/// Autofocus requests, resolved once the primitives are built.
enum FocusPlan {
    /// `focus_at`: pixel `(x, y)` (its centre), and the key.
    At(Vec2, KeyPath),
    /// `focus_on`: a shape name, and the key.
    On(String, KeyPath),
}

/// A custom aperture image to load.
struct ApertureImagePlan {
    file: PathBuf,
    key: KeyPath,
    keep_exposure: bool,
}

/// The validated camera and what it still needs from the assets and the
/// primitives.
struct CameraPlan {
    camera: Camera,
    focus: Option<FocusPlan>,
    image: Option<ApertureImagePlan>,
}

/// What validation produces: runtime values, plus the assets to load.
struct Plan {
    settings: Settings,
    camera: CameraPlan,
    textures: Vec<TexturePlan>,
    materials: Vec<Material>,
    shapes: Vec<ShapePlan>,
    lights: Vec<LightPlan>,
}

enum TexturePlan {
    Ready(Texture),
    Image {
        file: PathBuf,
        key: KeyPath,
        scale: Vec2,
    },
}

enum ShapeKind {
    Sphere { center: Vec3, radius: f32 },
    Quad { corner: Vec3, u: Vec3, v: Vec3 },
    MeshFile { file: PathBuf },
    MeshInline(Mesh),
}

struct ShapePlan {
    kind: ShapeKind,
    transform: Transform,
    info: ShapeInfo,
    key: KeyPath,
}

enum LightPlan {
    Ready(Light),
    Environment {
        radiance: Vec3,
        map: Option<(PathBuf, KeyPath)>,
    },
}

struct Assets {
    images: HashMap<PathBuf, Arc<RgbImage>>,
    meshes: HashMap<PathBuf, Arc<Mesh>>,
}

pub(crate) type R<T> = Result<T, SceneError>;

/// The scene, its settings and each shape's view-axis depth range.
type Assembled = (Scene, Settings, Vec<(f32, f32)>);

impl Ctx {
    fn validate(&self, d: &SceneDescription) -> R<Plan> {
        let mut settings = self.settings(d)?;
        let camera = self.camera(d, &settings)?;
        self.image_plane_sampler(d, &camera.camera, &mut settings)?;
        // Textures: named ones first, then anonymous constants.
        let root = KeyPath::root();
        let mut textures = Vec::new();
        let mut tex_ids = HashMap::new();
        for (name, t) in &d.textures {
            let path = root.key("textures").key(name);
            tex_ids.insert(name.clone(), textures.len() as u32);
            textures.push(self.texture(&path, t)?);
        }
        let color_tex =
            |path: &KeyPath, c: &ColorOrTexture, textures: &mut Vec<TexturePlan>| -> R<u32> {
                let v = match c {
                    ColorOrTexture::Texture(name) => {
                        return tex_ids.get(name).copied().ok_or_else(|| {
                            self.err(
                                path,
                                format!(
                                    "unknown texture '{name}' (textures defined: {})",
                                    list(d.textures.keys())
                                ),
                            )
                        });
                    }
                    ColorOrTexture::Grey(g) => self.color(path, &ColorValue::Grey(*g))?,
                    ColorOrTexture::Rgb(c) => self.color(path, &ColorValue::Rgb(*c))?,
                };
                textures.push(TexturePlan::Ready(Texture::Constant(v)));
                Ok(textures.len() as u32 - 1)
            };
        let mut materials = Vec::new();
        let mut mat_ids = HashMap::new();
        for (name, m) in &d.materials {
            let path = root.key("materials").key(name);
            let kind = self.required(&path.key("type"), &m.kind, "a material")?;
            let kind = self.choice(
                &path.key("type"),
                kind,
                &[
                    "diffuse",
                    "mirror",
                    "conductor",
                    "dielectric",
                    "glass",
                    "emissive",
                ],
            )?;
            let mat = match kind {
                "diffuse" => {
                    self.only_keys(&path, kind, &["albedo"])?;
                    let a = m.albedo.clone().unwrap_or(ColorOrTexture::Grey(0.5));
                    self.at_most_one(&path.key("albedo"), &a)?;
                    Material::Diffuse {
                        albedo: color_tex(&path.key("albedo"), &a, &mut textures)?,
                    }
                }
                "mirror" | "conductor" => {
                    self.only_keys(&path, kind, &["reflectance"])?;
                    let r = m.reflectance.clone().unwrap_or(ColorOrTexture::Grey(1.0));
                    self.at_most_one(&path.key("reflectance"), &r)?;
                    Material::Conductor {
                        reflectance: color_tex(&path.key("reflectance"), &r, &mut textures)?,
                    }
                }
                "dielectric" | "glass" => {
                    self.only_keys(&path, kind, &["ior"])?;
                    let ior = self.positive(&path.key("ior"), m.ior.unwrap_or(1.5))?;
                    if ior == 1.0 || ior > 10.0 {
                        return Err(self.err(
                            &path.key("ior"),
                            format!("must be in (0, 10] and not 1 (got {ior})"),
                        ));
                    }
                    Material::Dielectric { ior }
                }
                _ => {
                    self.only_keys(&path, kind, &["radiance"])?;
                    let r =
                        self.required(&path.key("radiance"), &m.radiance, "an emissive material")?;
                    // Light sampling evaluates the emission at a world-space
                    // point with no surface parameterization, so only
                    // textures that depend on the world position alone are
                    // consistent between light sampling and BSDF sampling.
                    if let ColorOrTexture::Texture(name) = r {
                        let world_only = match d.textures.get(name) {
                            Some(t) => match t.kind.as_deref() {
                                Some("constant") => true,
                                Some("solid_checker" | "marble" | "wood") => {
                                    t.space.as_deref().unwrap_or("world") == "world"
                                }
                                _ => false,
                            },
                            None => true, // reported as unknown below
                        };
                        if !world_only {
                            return Err(self.err(
                                &path.key("radiance"),
                                format!(
                                    "texture '{name}' cannot drive an emitter: emissive radiance takes a colour, \
                                     a constant texture, or a solid texture in world space"
                                ),
                            ));
                        }
                    }
                    Material::Emissive {
                        radiance: color_tex(&path.key("radiance"), r, &mut textures)?,
                    }
                }
            };
            mat_ids.insert(name.clone(), materials.len() as u32);
            materials.push(mat);
        }
        let mut shapes = Vec::new();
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
            shapes.push(self.shape(&path, s, &mat_ids, d)?);
        }
        let mut lights = Vec::new();
        let mut env_seen = false;
        for (i, l) in d.lights.iter().enumerate() {
            let path = root.key("lights").index(i);
            let kind = self.required(&path.key("type"), &l.kind, "a light")?;
            let kind = self.choice(
                &path.key("type"),
                kind,
                &["point", "directional", "environment"],
            )?;
            let lp = match kind {
                "point" => {
                    self.only_keys(&path, kind, &["position", "intensity"])?;
                    let p = self.required(&path.key("position"), &l.position, "a point light")?;
                    let i = self.required(&path.key("intensity"), &l.intensity, "a point light")?;
                    let position = self.vec3(&path.key("position"), *p)?;
                    self.in_world(&path.key("position"), [position])?;
                    LightPlan::Ready(Light::Point {
                        position,
                        intensity: self.color(&path.key("intensity"), i)?,
                    })
                }
                "directional" => {
                    self.only_keys(&path, kind, &["direction", "irradiance"])?;
                    let dir =
                        self.required(&path.key("direction"), &l.direction, "a directional light")?;
                    let e = self.required(
                        &path.key("irradiance"),
                        &l.irradiance,
                        "a directional light",
                    )?;
                    let dir = self.vec3(&path.key("direction"), *dir)?;
                    let Some(direction) = dir.try_normalize() else {
                        return Err(self.err(&path.key("direction"), "must not be the zero vector"));
                    };
                    LightPlan::Ready(Light::Directional {
                        direction,
                        irradiance: self.color(&path.key("irradiance"), e)?,
                    })
                }
                _ => {
                    self.only_keys(&path, kind, &["radiance", "map"])?;
                    if env_seen {
                        return Err(
                            self.err(&path.key("type"), "only one environment light is allowed")
                        );
                    }
                    env_seen = true;
                    let radiance = match &l.radiance {
                        Some(c) => self.color(&path.key("radiance"), c)?,
                        None => Vec3::ONE,
                    };
                    LightPlan::Environment {
                        radiance,
                        map: l
                            .map
                            .as_ref()
                            .map(|m| (self.asset_path(m), path.key("map"))),
                    }
                }
            };
            lights.push(lp);
        }
        Ok(Plan {
            settings,
            camera,
            textures,
            materials,
            shapes,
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
        if let Some(a) = &plan.camera.image {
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
            .filter_map(|s| match &s.kind {
                ShapeKind::MeshFile { file } => Some((file.clone(), s.key.key("file"))),
                _ => None,
            })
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
                mesh::load_mesh(f)
                    .map(|m| (f.clone(), Arc::new(m)))
                    .map_err(|e| self.err(k, e.to_string()))
            })
            .collect::<R<HashMap<_, _>>>()?;
        Ok(Assets { images, meshes })
    }

    fn assemble(&self, plan: Plan, assets: Assets) -> R<Assembled> {
        let textures = plan
            .textures
            .into_iter()
            .map(|t| match t {
                TexturePlan::Ready(t) => t,
                TexturePlan::Image { file, scale, .. } => Texture::Image {
                    image: assets.images[&file].clone(),
                    scale,
                },
            })
            .collect();
        let CameraPlan {
            mut camera,
            focus,
            image,
        } = plan.camera;
        if let Some(a) = image {
            let img =
                ImageAperture::new(&assets.images[&a.file]).map_err(|e| self.err(&a.key, e))?;
            if !a.keep_exposure {
                camera.options.exposure = img.exposure();
            }
            if let Lens::Thin { aperture, .. } = &mut camera.lens {
                *aperture = Aperture::Image(Arc::new(img));
            }
        }
        // The environment map takes its image by value: moved out of the
        // asset table when nothing else holds it (no copy of what can be
        // 0.8 GB), copied when a texture shares the file.
        let Assets { mut images, meshes } = assets;
        let lights = plan
            .lights
            .into_iter()
            .map(|l| match l {
                LightPlan::Ready(l) => l,
                LightPlan::Environment { radiance, map } => Light::Environment(Environment {
                    radiance,
                    map: map.and_then(|(f, _)| images.remove(&f)).map(|img| {
                        Arc::new(EnvMap::new(
                            Arc::try_unwrap(img).unwrap_or_else(|shared| (*shared).clone()),
                        ))
                    }),
                }),
            })
            .collect();
        let assets = Assets { images, meshes };
        let shape_depths: Vec<(f32, f32)> = plan
            .shapes
            .iter()
            .map(|s| shapes::shape_depth_range(&camera, s, &assets))
            .collect();
        let mut builder = PrimitivesBuilder::new();
        let mut shapes = Vec::with_capacity(plan.shapes.len());
        for (i, s) in plan.shapes.into_iter().enumerate() {
            let id = i as u32;
            let mesh = match &s.kind {
                ShapeKind::MeshFile { file } => Some(&*assets.meshes[file]),
                ShapeKind::MeshInline(m) => Some(m),
                _ => None,
            };
            if let Some(m) = mesh {
                self.in_world(&s.key, m.positions.iter().map(|p| s.transform.point(*p)))?;
            }
            match &s.kind {
                ShapeKind::Sphere { center, radius } => {
                    builder.add_sphere(*center, *radius, &s.transform, id)
                }
                ShapeKind::Quad { corner, u, v } => {
                    builder.add_quad(*corner, *u, *v, &s.transform, id)
                }
                ShapeKind::MeshFile { file } => {
                    builder.add_mesh(&assets.meshes[file], &s.transform, id)
                }
                ShapeKind::MeshInline(m) => builder.add_mesh(m, &s.transform, id),
            }
            shapes.push(s.info);
        }
        let primitives = builder.build();
        if let Some(f) = focus {
            self.autofocus(&mut camera, &f, &primitives, &shapes, &shape_depths)?;
        }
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
