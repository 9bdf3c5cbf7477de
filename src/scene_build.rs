//! From a parsed [`SceneDescription`] to a runtime [`Scene`]: validation
//! (every number checked, every name resolved, errors located in the file),
//! then loading of heavy assets (meshes, images), then assembly.

use crate::aov::Aov;
use crate::camera::{
    Camera, CameraFrame, FULL_FRAME_HEIGHT_MM, FULL_FRAME_WIDTH_MM, Lens, LensOptions, Sensor,
};
use crate::film::Filter;
use crate::geometry::Transform;
use crate::image_io::{self, RgbImage};
use crate::lens::{Aperture, ImageAperture};
use crate::light::{EnvMap, Environment, Light};
use crate::material::Material;
use crate::mesh::{self, Mesh};
use crate::primitives::{Primitives, PrimitivesBuilder};
use crate::render::{Adaptive, Settings};
use crate::sampler::SamplerKind;
use crate::scene::{Scene, ShapeInfo};
use crate::scene_file::{
    self, AdaptiveDesc, ApertureDesc, ColorOrTexture, ColorValue, KeyPath, Locator, ScaleValue,
    SceneDescription,
};
use crate::texture::{NoisePattern, SolidSpace, Texture};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::fmt;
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

/// A number for an error message: plain in [1e-4, 1e9), else in
/// scientific notation (not 300 digits of 1e300).
fn show(v: f64) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A scene error: where (file, line, column, key) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file (or `<demo>`).
    pub file: PathBuf,
    /// 1-based line and column, when known.
    pub position: Option<(usize, usize)>,
    /// The key path, e.g. `shapes[2].radius`, when known.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "key '{k}': ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for SceneError {}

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

struct Ctx {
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

type R<T> = Result<T, SceneError>;

/// The scene, its settings and each shape's view-axis depth range.
type Assembled = (Scene, Settings, Vec<(f32, f32)>);

impl Ctx {
    fn err(&self, path: &KeyPath, message: impl Into<String>) -> SceneError {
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

    fn finite(&self, path: &KeyPath, v: f64) -> R<f32> {
        if !v.is_finite() {
            return Err(self.err(path, format!("must be a finite number (got {v})")));
        }
        if v.abs() > 1e30 {
            return Err(self.err(path, format!("is out of range (got {})", show(v))));
        }
        Ok(v as f32)
    }

    fn vec3(&self, path: &KeyPath, v: [f64; 3]) -> R<Vec3> {
        Ok(Vec3::new(
            self.finite(&path.index(0), v[0])?,
            self.finite(&path.index(1), v[1])?,
            self.finite(&path.index(2), v[2])?,
        ))
    }

    /// Geometry must stay within [`MAX_WORLD_COORD`] of the origin: the
    /// renderer computes in f32, where squared distances of larger scenes
    /// overflow (a sphere of radius 1e20 simply vanished).
    fn in_world(&self, path: &KeyPath, points: impl IntoIterator<Item = Vec3>) -> R<()> {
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

    fn positive(&self, path: &KeyPath, v: f64) -> R<f32> {
        let x = self.finite(path, v)?;
        if x <= 0.0 {
            return Err(self.err(path, format!("must be greater than 0 (got {v})")));
        }
        Ok(x)
    }

    fn non_negative(&self, path: &KeyPath, v: f64) -> R<f32> {
        let x = self.finite(path, v)?;
        if x < 0.0 {
            return Err(self.err(path, format!("must not be negative (got {v})")));
        }
        Ok(x)
    }

    fn color(&self, path: &KeyPath, c: &ColorValue) -> R<Vec3> {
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
    fn at_most_one(&self, path: &KeyPath, c: &ColorOrTexture) -> R<()> {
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

    fn required<'a, T>(&self, path: &KeyPath, v: &'a Option<T>, what: &str) -> R<&'a T> {
        v.as_ref()
            .ok_or_else(|| self.err(path, format!("missing (required for {what})")))
    }

    /// Checks that a table holds only `allowed` keys (besides `type`).
    fn only_keys(&self, path: &KeyPath, kind: &str, allowed: &[&str]) -> R<()> {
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

    fn choice<'a>(&self, path: &KeyPath, v: &str, options: &[&'a str]) -> R<&'a str> {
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

    fn asset_path(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }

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

    fn settings(&self, d: &SceneDescription) -> R<Settings> {
        let root = KeyPath::root();
        let film = root.key("film");
        let render = root.key("render");
        let mut s = Settings::default();
        let side = |key: &str, v: Option<i64>, default: u32| -> R<u32> {
            match v {
                None => Ok(default),
                Some(v) if (1..=MAX_IMAGE_SIDE).contains(&v) => Ok(v as u32),
                Some(v) => Err(self.err(
                    &film.key(key),
                    format!("must be between 1 and {MAX_IMAGE_SIDE} pixels (got {v})"),
                )),
            }
        };
        s.width = side("width", d.film.width, s.width)?;
        s.height = side("height", d.film.height, s.height)?;
        if s.width as i64 * s.height as i64 > MAX_IMAGE_PIXELS {
            return Err(self.err(
                &film.key("width"),
                format!(
                    "image of {}×{} pixels is larger than the limit of {MAX_IMAGE_PIXELS} pixels",
                    s.width, s.height
                ),
            ));
        }
        let filter = d.film.filter.as_deref().unwrap_or("box");
        s.filter = match self.choice(&film.key("filter"), filter, &["box", "gaussian"])? {
            "box" => {
                for k in ["filter_sigma", "filter_radius"] {
                    if self.locator.keys(&film).iter().any(|x| x == k) {
                        return Err(self.err(&film.key(k), "only applies to filter = \"gaussian\""));
                    }
                }
                Filter::Box
            }
            _ => {
                let sigma = self.positive(
                    &film.key("filter_sigma"),
                    d.film.filter_sigma.unwrap_or(0.5),
                )?;
                let radius = self.positive(
                    &film.key("filter_radius"),
                    d.film.filter_radius.unwrap_or(3.0 * sigma as f64),
                )?;
                Filter::Gaussian { sigma, radius }
            }
        };
        if let Some(spp) = d.render.spp {
            if !(1..=MAX_SPP).contains(&spp) {
                return Err(self.err(
                    &render.key("spp"),
                    format!("must be between 1 and {MAX_SPP} (got {spp})"),
                ));
            }
            s.spp = spp as u32;
        }
        if let Some(m) = d.render.max_depth {
            if !(-1..=MAX_DEPTH as i64).contains(&m) || m == 0 {
                return Err(self.err(
                    &render.key("max_depth"),
                    format!("must be -1 (unlimited) or between 1 and {MAX_DEPTH} (got {m})"),
                ));
            }
            s.max_depth = m as i32;
        }
        if let Some(seed) = d.render.seed {
            if seed < 0 {
                return Err(self.err(
                    &render.key("seed"),
                    format!("must not be negative (got {seed})"),
                ));
            }
            s.seed = seed as u64;
        }
        if let Some(t) = d.render.threads {
            if !(1..=1024).contains(&t) {
                return Err(self.err(
                    &render.key("threads"),
                    format!("must be between 1 and 1024 (got {t})"),
                ));
            }
            s.threads = Some(t as usize);
        }
        if let Some(name) = &d.render.sampler {
            s.sampler = SamplerKind::from_name(name).ok_or_else(|| {
                self.err(
                    &render.key("sampler"),
                    format!(
                        "unknown sampler '{name}' (expected one of: {})",
                        SamplerKind::NAMES.join(", ")
                    ),
                )
            })?;
        }
        s.aovs = self.aovs(&film.key("aovs"), d.film.aovs.as_deref())?;
        if let Some(on) = d.render.lens_light_sampling {
            s.lens_light_sampling = on;
        }
        if let Some(a) = &d.render.adaptive {
            let adaptive = self.adaptive(&render.key("adaptive"), a)?;
            if d.render.spp.is_some() {
                return Err(self.err(
                    &render.key("spp"),
                    "has no effect with render.adaptive (each pixel takes between adaptive.min_spp and adaptive.max_spp samples)",
                ));
            }
            s.spp = adaptive.max_spp;
            s.adaptive = Some(adaptive);
        }
        Ok(s)
    }

    /// `[film] aovs`: known names, no repeats.
    fn aovs(&self, path: &KeyPath, names: Option<&[String]>) -> R<Vec<Aov>> {
        // A list given by --aov has no position in the file.
        let from_cli = self.overridden.iter().any(|(k, _)| *k == path.to_string());
        let mut out = Vec::new();
        for (i, name) in names.unwrap_or_default().iter().enumerate() {
            let item = if from_cli {
                path.clone()
            } else {
                path.index(i)
            };
            let a = Aov::from_name(name).ok_or_else(|| {
                self.err(
                    &item,
                    format!(
                        "unknown AOV '{name}' (expected one of: {})",
                        Aov::NAMES.join(", ")
                    ),
                )
            })?;
            if out.contains(&a) {
                return Err(self.err(&item, format!("AOV '{name}' is listed twice")));
            }
            out.push(a);
        }
        Ok(out)
    }

    /// `[render] adaptive = { min_spp, max_spp, threshold, confidence }`.
    fn adaptive(&self, path: &KeyPath, a: &AdaptiveDesc) -> R<Adaptive> {
        let d = Adaptive::default();
        let min_spp = a.min_spp.unwrap_or(d.min_spp as i64);
        if !(2..=MAX_SPP).contains(&min_spp) {
            return Err(self.err(
                &path.key("min_spp"),
                format!("must be between 2 and {MAX_SPP} (got {min_spp})"),
            ));
        }
        let max_spp = a.max_spp.unwrap_or((d.max_spp as i64).max(min_spp));
        if !(min_spp..=MAX_SPP).contains(&max_spp) {
            return Err(self.err(
                &path.key("max_spp"),
                format!("must be between min_spp ({min_spp}) and {MAX_SPP} (got {max_spp})"),
            ));
        }
        let threshold = self.positive(
            &path.key("threshold"),
            a.threshold.unwrap_or(d.threshold as f64),
        )?;
        let confidence = self.finite(
            &path.key("confidence"),
            a.confidence.unwrap_or(d.confidence as f64),
        )?;
        if !(confidence > 0.0 && confidence < 1.0) {
            return Err(self.err(
                &path.key("confidence"),
                format!("must be strictly between 0 and 1 (got {confidence})"),
            ));
        }
        Ok(Adaptive {
            min_spp: min_spp as u32,
            max_spp: max_spp as u32,
            threshold,
            confidence,
        })
    }

    fn camera(&self, d: &SceneDescription, s: &Settings) -> R<CameraPlan> {
        let path = KeyPath::root().key("camera");
        let default = Default::default();
        let c = d.camera.as_ref().unwrap_or(&default);
        let position = self.vec3(&path.key("position"), c.position.unwrap_or([0.0, 0.0, 5.0]))?;
        let look_at = self.vec3(&path.key("look_at"), c.look_at.unwrap_or([0.0, 0.0, 0.0]))?;
        let up = self.vec3(&path.key("up"), c.up.unwrap_or([0.0, 1.0, 0.0]))?;
        self.in_world(&path.key("position"), [position])?;
        self.in_world(&path.key("look_at"), [look_at])?;
        let frame = CameraFrame::look_at(position, look_at, up).ok_or_else(|| {
            if (look_at - position).length() <= 1e-12 * position.length().max(1.0) {
                self.err(&path.key("look_at"), "must differ from position")
            } else {
                self.err(
                    &path.key("up"),
                    "must be a non-zero vector not parallel to the view direction (look_at − position)",
                )
            }
        })?;
        let lp = path.key("lens");
        let l = &c.lens;
        let sensor = self.sensor(&path, c, s)?;
        let fov = sensor.fov_y().to_degrees();
        if !(MIN_FOV_DEG..180.0).contains(&fov) {
            return Err(if l.focal_length_mm.is_some() {
                self.err(
                    &lp.key("focal_length_mm"),
                    format!(
                        "gives a vertical field of view of {}° on the {} mm film height; it must be between {MIN_FOV_DEG}° and 180°",
                        show(fov as f64),
                        sensor.film_height_mm
                    ),
                )
            } else {
                self.err(
                    &path.key("fov"),
                    format!(
                        "must be between {MIN_FOV_DEG} and 180 degrees (got {})",
                        show(c.fov.unwrap_or(fov as f64))
                    ),
                )
            });
        }
        let model = match &l.model {
            Some(m) => self.choice(&lp.key("model"), m, &["pinhole", "thin", "image-plane"])?,
            None if l.aperture_radius.is_some() || l.f_number.is_some() => "thin",
            None if l.aperture_pixels.is_some() => "image-plane",
            None => "pinhole",
        };
        if model != "image-plane" {
            self.reject_image_plane_keys(&lp, model)?;
        }
        let mut options = LensOptions::default();
        if let Some(sh) = l.shift_mm {
            let k = lp.key("shift_mm");
            let mm = Vec2::new(
                self.finite(&k.index(0), sh[0])?,
                self.finite(&k.index(1), sh[1])?,
            );
            // A shift moves the film within the lens's image circle: ten
            // times the sensor's larger side is far past any real lens.
            let limit = 10.0 * sensor.width_mm.max(sensor.film_height_mm);
            if let Some(i) = (0..2).find(|&i| mm[i].abs() > limit) {
                return Err(self.err(
                    &k.index(i),
                    format!(
                        "must be within ±{limit} mm (ten times the sensor's larger side; got {})",
                        show(mm[i] as f64)
                    ),
                ));
            }
            // Image-plane units: the film height (mm) spans 2·tan(fov/2).
            options.shift = mm * (2.0 * (0.5 * sensor.fov_y()).tan() / sensor.film_height_mm);
        }
        let mut focus = None;
        let mut image = None;
        let lens = match model {
            "image-plane" => {
                for k in [
                    "f_number", "focus_at", "focus_on", "aspect", "cat_eye", "tilt_deg",
                ] {
                    if self.lens_key_given(&lp, k) {
                        return Err(self.err(&lp.key(k), "only applies to model = \"thin\""));
                    }
                }
                self.image_plane_lens(&lp, l, (look_at - position).length())?
            }
            "pinhole" => {
                for k in [
                    "aperture_radius",
                    "f_number",
                    "focus_distance",
                    "focus_at",
                    "focus_on",
                    "aperture",
                    "aspect",
                    "cat_eye",
                    "tilt_deg",
                ] {
                    if self.locator.keys(&lp).iter().any(|x| x == k)
                        || self.overridden.iter().any(|(o, _)| o.ends_with(k))
                    {
                        return Err(self.err(&lp.key(k), "only applies to model = \"thin\""));
                    }
                }
                Lens::Pinhole
            }
            _ => {
                let aperture_radius = match (l.aperture_radius, l.f_number) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            &lp.key("f_number"),
                            "give either aperture_radius (world units) or f_number, not both",
                        ));
                    }
                    (Some(r), None) => self.non_negative(&lp.key("aperture_radius"), r)?,
                    (None, Some(n)) => {
                        let n = self.positive(&lp.key("f_number"), n)?;
                        let r = sensor.aperture_radius_for(n);
                        if !(r.is_finite() && r <= MAX_WORLD_COORD) {
                            return Err(self.err(
                                &lp.key("f_number"),
                                format!(
                                    "gives an aperture radius (focal length / 2N) of {} world units, out of range",
                                    show(r as f64)
                                ),
                            ));
                        }
                        r
                    }
                    (None, None) => {
                        return Err(self.err(
                            &lp.key("aperture_radius"),
                            "missing (a thin lens needs aperture_radius or f_number)",
                        ));
                    }
                };
                let given = [
                    l.focus_distance.is_some(),
                    l.focus_at.is_some(),
                    l.focus_on.is_some(),
                ];
                if given.iter().filter(|g| **g).count() > 1 {
                    let k = if l.focus_on.is_some() {
                        "focus_on"
                    } else {
                        "focus_at"
                    };
                    return Err(self.err(
                        &lp.key(k),
                        "give only one of focus_distance, focus_at and focus_on",
                    ));
                }
                let focus_distance = match l.focus_distance {
                    Some(f) => self.positive(&lp.key("focus_distance"), f)?,
                    // Default: focus on the look_at point (its depth).
                    None => (look_at - position).length(),
                };
                if let Some(p) = l.focus_at {
                    let k = lp.key("focus_at");
                    let (x, y) = (
                        self.finite(&k.index(0), p[0])?,
                        self.finite(&k.index(1), p[1])?,
                    );
                    if !(x >= 0.0 && x < s.width as f32 && y >= 0.0 && y < s.height as f32) {
                        return Err(self.err(
                            &k,
                            format!(
                                "pixel [{x}, {y}] is outside the {}×{} image",
                                s.width, s.height
                            ),
                        ));
                    }
                    focus = Some(FocusPlan::At(Vec2::new(x, y), k));
                }
                if let Some(name) = &l.focus_on {
                    focus = Some(FocusPlan::On(name.clone(), lp.key("focus_on")));
                }
                if let Some(a) = l.aspect {
                    options.aspect = self.positive(&lp.key("aspect"), a)?;
                    if !(0.05..=20.0).contains(&options.aspect) {
                        return Err(self.err(
                            &lp.key("aspect"),
                            format!("must be between 0.05 and 20 (got {a})"),
                        ));
                    }
                }
                if let Some(ce) = l.cat_eye {
                    options.cat_eye = self.non_negative(&lp.key("cat_eye"), ce)?;
                    if options.cat_eye > 2.0 {
                        return Err(self.err(
                            &lp.key("cat_eye"),
                            format!("must be between 0 and 2 (got {ce})"),
                        ));
                    }
                }
                if let Some(t) = l.tilt_deg {
                    let k = lp.key("tilt_deg");
                    for (i, &ti) in t.iter().enumerate() {
                        let v = self.finite(&k.index(i), ti)?;
                        if v.abs() >= 45.0 {
                            return Err(self.err(
                                &k.index(i),
                                format!("must be between -45 and 45 degrees (got {v})"),
                            ));
                        }
                    }
                    options.tilt =
                        Vec2::new(t[0] as f32, t[1] as f32) * (std::f32::consts::PI / 180.0);
                }
                let (aperture, img) = self.aperture(&lp.key("aperture"), l.aperture.as_ref())?;
                image = img;
                Lens::Thin {
                    aperture_radius,
                    focus_distance,
                    aperture,
                }
            }
        };
        let camera = Camera::new(frame, s.width, s.height, fov, lens).with_optics(sensor, options);
        Ok(CameraPlan {
            camera,
            focus,
            image,
        })
    }

    /// Whether `[camera.lens] key` is given in the file or on the command
    /// line.
    fn lens_key_given(&self, lp: &KeyPath, key: &str) -> bool {
        let full = lp.key(key).to_string();
        self.locator.keys(lp).iter().any(|x| x == key)
            || self.overridden.iter().any(|(o, _)| *o == full)
    }

    /// The image-plane keys belong to `model = "image-plane"` only.
    fn reject_image_plane_keys(&self, lp: &KeyPath, model: &str) -> R<()> {
        for k in ["image_plane_distance", "aperture_pixels", "jitter"] {
            if self.lens_key_given(lp, k) {
                return Err(self.err(
                    &lp.key(k),
                    format!(
                        "only applies to model = \"image-plane\" (the lens model is \"{model}\")"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `model = "image-plane"` (docs/seed-model.md): `image_plane_distance`
    /// d > 0 (default 1), `focus_distance` f > d (default: the depth of
    /// `look_at`), `aperture_pixels` m ≥ 0 (required), `jitter` (default
    /// true).
    fn image_plane_lens(
        &self,
        lp: &KeyPath,
        l: &scene_file::LensDesc,
        look_at_distance: f32,
    ) -> R<Lens> {
        for k in ["aperture_radius", "aperture"] {
            if self.lens_key_given(lp, k) {
                return Err(self.err(
                    &lp.key(k),
                    "does not apply to model = \"image-plane\" (its aperture is the square grid of aperture_pixels pixels on the image plane)",
                ));
            }
        }
        let d = self.positive(
            &lp.key("image_plane_distance"),
            l.image_plane_distance.unwrap_or(1.0),
        )?;
        let f = match l.focus_distance {
            Some(f) => self.positive(&lp.key("focus_distance"), f)?,
            None => look_at_distance,
        };
        if f <= d {
            return Err(if l.focus_distance.is_some() {
                self.err(
                    &lp.key("focus_distance"),
                    format!("the focal plane must lie beyond the image plane: focus_distance (f = {f}) must be greater than image_plane_distance (d = {d})"),
                )
            } else {
                self.err(
                    &lp.key("image_plane_distance"),
                    format!("the focal plane must lie beyond the image plane: without focus_distance it is at the depth of camera.look_at (f = {f}), which must be greater than image_plane_distance (d = {d}); set focus_distance or move look_at"),
                )
            });
        }
        let m = self.required(
            &lp.key("aperture_pixels"),
            &l.aperture_pixels,
            "model = \"image-plane\"",
        )?;
        let m = self.finite(&lp.key("aperture_pixels"), *m)?;
        if m < 0.0 {
            return Err(self.err(
                &lp.key("aperture_pixels"),
                format!("the grid side must not be negative (got {m} pixels)"),
            ));
        }
        if m > MAX_IMAGE_SIDE as f32 * 16.0 {
            return Err(self.err(
                &lp.key("aperture_pixels"),
                format!(
                    "the grid side must be at most {} pixels, 16 times the largest image side (got {})",
                    MAX_IMAGE_SIDE * 16,
                    show(m as f64)
                ),
            ));
        }
        Ok(Lens::image_plane(d, f, m, l.jitter.unwrap_or(true)))
    }

    /// The image-plane model takes its n grid points from the sampler's
    /// lens dimensions: `jitter = true` is the stratified pattern (one
    /// jittered point per cell of the k×l grid), `jitter = false` the
    /// uniform one (cell centres). A `[render] sampler` (or `--sampler`)
    /// that disagrees is an error, never silently replaced.
    fn image_plane_sampler(
        &self,
        d: &SceneDescription,
        camera: &Camera,
        s: &mut Settings,
    ) -> R<()> {
        let Lens::ImagePlane { jitter, .. } = camera.lens else {
            return Ok(());
        };
        let wanted = if jitter {
            SamplerKind::Stratified
        } else {
            SamplerKind::Uniform
        };
        if d.render.sampler.is_some() && s.sampler != wanted {
            let lp = KeyPath::root().key("camera").key("lens");
            let jitter_src = if self.lens_key_given(&lp, "jitter") {
                ""
            } else {
                " (the default)"
            };
            let fix = match s.sampler {
                SamplerKind::Stratified => "set jitter = true",
                SamplerKind::Uniform => "set jitter = false",
                _ => {
                    "use \"stratified\" (jitter = true) or \"uniform\" (jitter = false), the only patterns of the image-plane model"
                }
            };
            return Err(self.err(
                &KeyPath::root().key("render").key("sampler"),
                format!(
                    "sampler \"{}\" conflicts with the image-plane lens: jitter = {jitter}{jitter_src} needs sampler \"{}\"; remove the sampler setting (the lens chooses it) or {fix}",
                    s.sampler.name(),
                    wanted.name(),
                ),
            ));
        }
        s.sampler = wanted;
        Ok(())
    }

    /// The sensor: `camera.fov` or `camera.lens.focal_length_mm` (not
    /// both; default fov 40°), sensor size (default 36×24 mm) and
    /// `units_per_meter` (default 1).
    fn sensor(&self, path: &KeyPath, c: &scene_file::CameraDesc, s: &Settings) -> R<Sensor> {
        let lp = path.key("lens");
        let l = &c.lens;
        let sw = self.positive(
            &lp.key("sensor_width_mm"),
            l.sensor_width_mm.unwrap_or(FULL_FRAME_WIDTH_MM as f64),
        )?;
        let sh = self.positive(
            &lp.key("sensor_height_mm"),
            l.sensor_height_mm.unwrap_or(FULL_FRAME_HEIGHT_MM as f64),
        )?;
        let upm = self.positive(&lp.key("units_per_meter"), l.units_per_meter.unwrap_or(1.0))?;
        match (c.fov, l.focal_length_mm) {
            (Some(_), Some(_)) => Err(self.err(
                &lp.key("focal_length_mm"),
                "give either camera.fov or camera.lens.focal_length_mm, not both (the fov follows from the focal length and the sensor)",
            )),
            (_, Some(f)) => {
                let f = self.positive(&lp.key("focal_length_mm"), f)?;
                Ok(Sensor {
                    focal_length_mm: f,
                    width_mm: sw,
                    height_mm: sh,
                    film_height_mm: Sensor::fit_height_mm(sw, sh, s.width, s.height),
                    units_per_meter: upm,
                })
            }
            (fov, None) => {
                let given = fov.unwrap_or(40.0);
                let fov = self.finite(&path.key("fov"), given)?;
                if !(fov > 0.0 && fov < 180.0) {
                    return Err(self.err(
                        &path.key("fov"),
                        format!(
                            "must be strictly between 0 and 180 degrees (got {}{})",
                            show(given),
                            if given < 180.0 && fov >= 180.0 { ", which is 180 in single precision" } else { "" }
                        ),
                    ));
                }
                Ok(Sensor::from_fov(fov.to_radians(), sw, sh, s.width, s.height, upm))
            }
        }
    }

    fn aperture(
        &self,
        path: &KeyPath,
        a: Option<&ApertureDesc>,
    ) -> R<(Aperture, Option<ApertureImagePlan>)> {
        Ok(match a {
            None => (Aperture::Circle, None),
            Some(ApertureDesc::Named(n)) => match self.choice(path, n, &["circle", "square"])? {
                "circle" => (Aperture::Circle, None),
                _ => (Aperture::Square, None),
            },
            Some(ApertureDesc::Polygon(p)) => {
                let keys = self.locator.keys(path);
                if let Some(img) = &p.image {
                    for k in ["blades", "rotation_deg", "roundness"] {
                        if keys.iter().any(|x| x == k) {
                            return Err(self.err(&path.key(k), "cannot be combined with image"));
                        }
                    }
                    let plan = ApertureImagePlan {
                        file: self.asset_path(img),
                        key: path.key("image"),
                        keep_exposure: p.keep_exposure.unwrap_or(false),
                    };
                    // The image is loaded with the other assets.
                    return Ok((Aperture::Circle, Some(plan)));
                }
                if keys.iter().any(|x| x == "keep_exposure") {
                    return Err(self.err(
                        &path.key("keep_exposure"),
                        "only applies to an image aperture",
                    ));
                }
                let blades = *self.required(
                    &path.key("blades"),
                    &p.blades,
                    "a polygonal aperture (or give image)",
                )?;
                if !(3..=16).contains(&blades) {
                    return Err(self.err(
                        &path.key("blades"),
                        format!("must be between 3 and 16 (got {blades})"),
                    ));
                }
                let rot = self
                    .finite(&path.key("rotation_deg"), p.rotation_deg)?
                    .to_radians();
                let k = self.finite(&path.key("roundness"), p.roundness.unwrap_or(0.0))?;
                if !(0.0..=1.0).contains(&k) {
                    return Err(self.err(
                        &path.key("roundness"),
                        format!("must be between 0 and 1 (got {k})"),
                    ));
                }
                let ap = if k == 0.0 {
                    Aperture::Polygon {
                        blades: blades as u32,
                        rotation: rot,
                    }
                } else {
                    Aperture::Rounded {
                        blades: blades as u32,
                        rotation: rot,
                        roundness: k,
                    }
                };
                (ap, None)
            }
        })
    }

    fn texture(&self, path: &KeyPath, t: &scene_file::TextureDesc) -> R<TexturePlan> {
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

    fn shape(
        &self,
        path: &KeyPath,
        s: &scene_file::ShapeDesc,
        mat_ids: &HashMap<String, u32>,
        d: &SceneDescription,
    ) -> R<ShapePlan> {
        let kind = self.required(&path.key("type"), &s.kind, "a shape")?;
        let kind = self.choice(&path.key("type"), kind, &["sphere", "quad", "mesh"])?;
        const COMMON: [&str; 5] = ["name", "material", "translate", "rotate", "scale"];
        fn with(extra: &[&'static str]) -> Vec<&'static str> {
            COMMON.iter().chain(extra).copied().collect()
        }
        let m = self.required(&path.key("material"), &s.material, "a shape")?;
        let material = *mat_ids.get(m).ok_or_else(|| {
            self.err(
                &path.key("material"),
                format!(
                    "unknown material '{m}' (materials defined: {})",
                    list(d.materials.keys())
                ),
            )
        })?;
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
        let kind = match kind {
            "sphere" => {
                self.only_keys(path, kind, &with(&["center", "radius"]))?;
                let r = self.required(&path.key("radius"), &s.radius, "a sphere")?;
                let radius = self.positive(&path.key("radius"), *r)?;
                let center = self.vec3(&path.key("center"), s.center.unwrap_or([0.0; 3]))?;
                let sa = scale.abs();
                if (sa.max_element() - sa.min_element()) > 1e-6 * sa.max_element() {
                    return Err(self.err(&path.key("scale"), "a sphere needs a uniform scale"));
                }
                let (center, radius) = (transform.point(center), radius * sa.x);
                self.in_world(
                    path,
                    [center - Vec3::splat(radius), center + Vec3::splat(radius)],
                )?;
                ShapeKind::Sphere { center, radius }
            }
            "quad" => {
                self.only_keys(path, kind, &with(&["corner", "edge_u", "edge_v"]))?;
                let c = self.vec3(
                    &path.key("corner"),
                    *self.required(&path.key("corner"), &s.corner, "a quad")?,
                )?;
                let u = self.vec3(
                    &path.key("edge_u"),
                    *self.required(&path.key("edge_u"), &s.edge_u, "a quad")?,
                )?;
                let v = self.vec3(
                    &path.key("edge_v"),
                    *self.required(&path.key("edge_v"), &s.edge_v, "a quad")?,
                )?;
                if u.cross(v).length() <= 1e-12 {
                    return Err(self.err(
                        &path.key("edge_v"),
                        "edge_u and edge_v must not be parallel or zero",
                    ));
                }
                let (corner, u, v) = (transform.point(c), transform.vector(u), transform.vector(v));
                self.in_world(path, [corner, corner + u, corner + v, corner + u + v])?;
                ShapeKind::Quad { corner, u, v }
            }
            _ => {
                self.only_keys(
                    path,
                    kind,
                    &with(&["file", "positions", "indices", "normals", "uvs"]),
                )?;
                match (&s.file, &s.positions) {
                    (Some(f), None) => {
                        for k in ["indices", "normals", "uvs"] {
                            if self.locator.keys(path).iter().any(|x| x == k) {
                                return Err(self.err(&path.key(k), "cannot be combined with file"));
                            }
                        }
                        ShapeKind::MeshFile {
                            file: self.asset_path(f),
                        }
                    }
                    (None, Some(_)) => ShapeKind::MeshInline(self.inline_mesh(path, s)?),
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            &path.key("positions"),
                            "give either file or positions, not both",
                        ));
                    }
                    (None, None) => {
                        return Err(self.err(
                            &path.key("file"),
                            "missing: a mesh needs file or positions + indices",
                        ));
                    }
                }
            }
        };
        Ok(ShapePlan {
            kind,
            transform,
            info: ShapeInfo {
                name: s.name.clone(),
                material,
            },
            key: path.clone(),
        })
    }

    fn inline_mesh(&self, path: &KeyPath, s: &scene_file::ShapeDesc) -> R<Mesh> {
        let pos = s.positions.as_ref().unwrap();
        let idx = self.required(&path.key("indices"), &s.indices, "an inline mesh")?;
        let positions = pos
            .iter()
            .enumerate()
            .map(|(i, p)| self.vec3(&path.key("positions").index(i), *p))
            .collect::<R<Vec<_>>>()?;
        let mut indices = Vec::with_capacity(idx.len());
        for (i, t) in idx.iter().enumerate() {
            let mut tri = [0u32; 3];
            for k in 0..3 {
                if t[k] < 0 || t[k] as usize >= positions.len() {
                    return Err(self.err(
                        &path.key("indices").index(i),
                        format!(
                            "vertex index {} is out of range (mesh has {} positions)",
                            t[k],
                            positions.len()
                        ),
                    ));
                }
                tri[k] = t[k] as u32;
            }
            indices.push(tri);
        }
        if indices.is_empty() {
            return Err(self.err(&path.key("indices"), "a mesh needs at least one triangle"));
        }
        let normals = match &s.normals {
            None => Vec::new(),
            Some(n) => {
                if n.len() != positions.len() {
                    return Err(self.err(
                        &path.key("normals"),
                        format!("has {} entries, positions has {}", n.len(), positions.len()),
                    ));
                }
                n.iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let v = self.vec3(&path.key("normals").index(i), *v)?;
                        v.try_normalize().ok_or_else(|| {
                            self.err(&path.key("normals").index(i), "must not be zero")
                        })
                    })
                    .collect::<R<Vec<_>>>()?
            }
        };
        let uvs = match &s.uvs {
            None => Vec::new(),
            Some(u) => {
                if u.len() != positions.len() {
                    return Err(self.err(
                        &path.key("uvs"),
                        format!("has {} entries, positions has {}", u.len(), positions.len()),
                    ));
                }
                u.iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let p = path.key("uvs").index(i);
                        Ok(Vec2::new(self.finite(&p, v[0])?, self.finite(&p, v[1])?))
                    })
                    .collect::<R<Vec<_>>>()?
            }
        };
        Ok(Mesh {
            positions,
            normals,
            uvs,
            indices,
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
            .map(|s| shape_depth_range(&camera, s, &assets))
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

    /// Resolves `focus_at` / `focus_on` against the built primitives.
    fn autofocus(
        &self,
        camera: &mut Camera,
        focus: &FocusPlan,
        primitives: &Primitives,
        shapes: &[ShapeInfo],
        depths: &[(f32, f32)],
    ) -> R<()> {
        match focus {
            FocusPlan::At(px, key) => {
                let ray = camera.chief_ray(*px + Vec2::splat(0.5));
                let hit = primitives.intersect(&ray, f32::INFINITY).ok_or_else(|| {
                    self.err(key, format!("pixel [{}, {}] sees nothing: the ray from the lens centre through it hits no surface", px.x, px.y))
                })?;
                camera.focus_through(hit.p).map_err(|e| self.err(key, e))?;
            }
            FocusPlan::On(name, key) => {
                let ids: Vec<usize> = shapes
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.name.as_deref() == Some(name.as_str()))
                    .map(|(i, _)| i)
                    .collect();
                if ids.is_empty() {
                    let names: Vec<String> = shapes.iter().filter_map(|s| s.name.clone()).collect();
                    return Err(self.err(
                        key,
                        format!(
                            "no shape is named '{name}' (named shapes: {})",
                            list(names.iter())
                        ),
                    ));
                }
                let near = ids
                    .iter()
                    .map(|&i| depths[i].0)
                    .fold(f32::INFINITY, f32::min);
                if near.is_nan() || near <= 0.0 {
                    return Err(self.err(key, format!("shape '{name}' reaches behind the lens (nearest depth {near}); cannot focus on it")));
                }
                if let Lens::Thin { focus_distance, .. } = &mut camera.lens {
                    *focus_distance = near;
                }
            }
        }
        Ok(())
    }
}

/// Nearest and farthest view-axis depth of a shape (exact for spheres;
/// over the corners / vertices for quads and meshes, which is exact for
/// flat faces).
fn shape_depth_range(camera: &Camera, s: &ShapePlan, assets: &Assets) -> (f32, f32) {
    let over = |pts: &mut dyn Iterator<Item = Vec3>| {
        pts.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| {
            let z = camera.depth(p);
            (a.min(z), b.max(z))
        })
    };
    match &s.kind {
        ShapeKind::Sphere { center, radius } => {
            let z = camera.depth(*center);
            (z - radius, z + radius)
        }
        ShapeKind::Quad { corner, u, v } => {
            over(&mut [*corner, *corner + *u, *corner + *v, *corner + *u + *v].into_iter())
        }
        ShapeKind::MeshFile { file } => over(
            &mut assets.meshes[file]
                .positions
                .iter()
                .map(|p| s.transform.point(*p)),
        ),
        ShapeKind::MeshInline(m) => over(&mut m.positions.iter().map(|p| s.transform.point(*p))),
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
