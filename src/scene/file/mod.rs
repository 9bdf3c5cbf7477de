//! The scene file format: plain serde structs mirroring the TOML file
//! (docs/scene-format.md), and the key locator that turns a key path into a
//! line and column for error messages.
//!
//! This module knows nothing of rendering: it parses text into
//! [`SceneDescription`]. Validation into runtime objects and loading of
//! meshes and images happen in [`crate::scene::build`].

pub use crate::camera::desc::{
    ApertureDesc, FocusCoord, FocusOnDesc, FocusTargetDesc, LensDesc, PolygonDesc,
};
pub use crate::geometry::shapes::desc::ShapeDesc;
use crate::params::value::exact_opt;
pub use crate::params::value::{
    ChannelDesc, ColorOrTexture, ColorValue, Fixed, ScalarOrTexture, ScaleValue,
};
pub use crate::params::{KeyPath, Locator};

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole file.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a scene: TOML tables [film], [render], [camera], [textures.*], [materials.*], [[shapes]], [[lights]], [animation]"
)]
pub struct SceneDescription {
    #[serde(default)]
    pub film: FilmDesc,
    #[serde(default)]
    pub render: RenderDesc,
    pub camera: Option<CameraDesc>,
    #[serde(default)]
    pub textures: BTreeMap<String, TextureDesc>,
    #[serde(default)]
    pub materials: BTreeMap<String, MaterialDesc>,
    #[serde(default)]
    pub shapes: Vec<ShapeDesc>,
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    /// Keyframed camera and lens values; see [`crate::scene::animation`].
    pub animation: Option<AnimationDesc>,
}

/// `[animation]`: the frame count, the frame rate and the keyframes of the
/// camera and lens (docs/animation.md).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a table [animation] { frames, fps, interpolation, dolly_zoom, keys }"
)]
pub struct AnimationDesc {
    /// Number of frames, 1 or more; frames are numbered 0 … frames−1.
    pub frames: Option<i64>,
    /// Frames per second (default 24): the time of frame k is k/fps s.
    pub fps: Option<f64>,
    /// `"linear"`, `"smooth"` (default) or `"cubic"`.
    pub interpolation: Option<String>,
    /// Keep a shape's size on the film constant while the camera moves.
    pub dolly_zoom: Option<DollyZoomDesc>,
    /// `[[animation.keys]]`, sorted by frame.
    #[serde(default)]
    pub keys: Vec<AnimationKeyDesc>,
}

/// `[animation] dolly_zoom = { subject = "NAME" }`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "a table { subject = \"NAME\" }")]
pub struct DollyZoomDesc {
    /// The shape whose size on the film stays constant.
    pub subject: Option<String>,
}

/// `[[animation.keys]]`: a frame and any of the camera and lens values it
/// sets, with the same names and units as `[camera]` / `[camera.lens]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a keyframe table [[animation.keys]] with a frame"
)]
pub struct AnimationKeyDesc {
    /// The frame this key sets, 0 … frames−1.
    pub frame: Option<i64>,
    /// Interpolation from this key to the next (default: the
    /// `[animation]` one).
    pub interpolation: Option<String>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub position: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub look_at: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub up: Option<[f64; 3]>,
    /// Vertical field of view, degrees.
    pub fov: Option<f64>,
    /// Focal length, mm.
    pub focal_length_mm: Option<f64>,
    /// World units along the view axis.
    pub focus_distance: Option<f64>,
    /// Autofocus on a named shape at this key's frame (interpolated as a
    /// distance): a name, or `{ name, point }` as in `[camera.lens]`.
    pub focus_on: Option<FocusOnDesc>,
    pub f_number: Option<f64>,
    /// World units.
    pub aperture_radius: Option<f64>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub tilt_deg: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub shift_mm: Option<[f64; 2]>,
}

/// `[film]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table [film] { width, height, filter, filter_sigma, filter_radius, aovs, exposure_ev, tonemap }"
)]
pub struct FilmDesc {
    pub width: Option<i64>,
    pub height: Option<i64>,
    /// `"box"` (default) or `"gaussian"`.
    pub filter: Option<String>,
    /// Gaussian standard deviation, pixels (default 0.5).
    pub filter_sigma: Option<f64>,
    /// Gaussian truncation radius, pixels (default 1.5).
    pub filter_radius: Option<f64>,
    /// AOV layers to write (`"depth"`, `"distance"`, `"coc"`, `"focus"`,
    /// `"normal"`, `"albedo"`, `"spp"`); see [`crate::render::aov`].
    pub aovs: Option<Vec<String>>,
    /// Exposure of 8-bit outputs, stops (default 0).
    pub exposure_ev: Option<f64>,
    /// Tone curve of 8-bit outputs: `"clip"`, `"filmic"`, `"agx"`
    /// (default).
    pub tonemap: Option<String>,
}

/// `[render]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table [render] { spp, max_depth, seed, threads, sampler, adaptive, lens_light_sampling }"
)]
pub struct RenderDesc {
    pub spp: Option<i64>,
    pub max_depth: Option<i64>,
    pub seed: Option<i64>,
    pub threads: Option<i64>,
    pub sampler: Option<String>,
    /// Adaptive sampling; see [`crate::render::Adaptive`].
    pub adaptive: Option<AdaptiveDesc>,
    /// Lens light sampling: `true`, `false` or `"auto"` (default); see
    /// [`crate::render::LensLightMode`].
    pub lens_light_sampling: Option<LensLightDesc>,
    /// Firefly control: the largest indirect radiance of a sample; see
    /// [`crate::render::Settings::clamp_indirect`].
    pub clamp_indirect: Option<f64>,
    /// Path regularisation: the least roughness after a non-delta bounce;
    /// see [`crate::render::Settings::filter_glossy`].
    pub filter_glossy: Option<f64>,
    /// Denoise the beauty (Open Image Denoise): `true` (quality "high"),
    /// `false` (default), or a quality, `"high" | "balanced" | "fast"`.
    pub denoise: Option<DenoiseDesc>,
}

/// `[render] denoise = true | false | "high" | "balanced" | "fast"`, as
/// written (checked by the builder).
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(
    untagged,
    expecting = "expected true, false, \"high\", \"balanced\" or \"fast\""
)]
pub enum DenoiseDesc {
    Bool(bool),
    Name(String),
}

impl std::str::FromStr for DenoiseDesc {
    type Err = String;

    /// The flag's value: `true` / `false` as booleans, any other word a
    /// quality name (the builder rejects unknown names).
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "true" => Self::Bool(true),
            "false" => Self::Bool(false),
            _ => Self::Name(s.to_string()),
        })
    }
}

/// `[render] lens_light_sampling = true | false | "auto"`, as written
/// (checked into [`crate::render::LensLightMode`] by the builder).
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(untagged, expecting = "expected true, false or \"auto\"")]
pub enum LensLightDesc {
    Bool(bool),
    Name(String),
}

impl std::str::FromStr for LensLightDesc {
    type Err = String;

    /// The flag's value: `true` and `false` as booleans, any other word as
    /// a name (the builder rejects unknown names with the key's location).
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "true" => Self::Bool(true),
            "false" => Self::Bool(false),
            _ => Self::Name(s.to_string()),
        })
    }
}

/// `[render] adaptive = { min_spp, max_spp, threshold, confidence }`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table { min_spp, max_spp, threshold, confidence }"
)]
pub struct AdaptiveDesc {
    pub min_spp: Option<i64>,
    pub max_spp: Option<i64>,
    pub threshold: Option<f64>,
    pub confidence: Option<f64>,
}

/// `[camera]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a table [camera] { position, look_at, up, fov, from_gltf, lens }"
)]
pub struct CameraDesc {
    #[serde(default, deserialize_with = "exact_opt")]
    pub position: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub look_at: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub up: Option<[f64; 3]>,
    /// Vertical field of view, degrees.
    pub fov: Option<f64>,
    /// The name of a camera in one of the scene's `type = "gltf"` shapes:
    /// position, orientation and fov from the file.
    pub from_gltf: Option<String>,
    #[serde(default)]
    pub lens: LensDesc,
}

/// `[textures.NAME]`: the keys allowed depend on `type`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a texture table [textures.NAME] with a type"
)]
pub struct TextureDesc {
    #[serde(rename = "type")]
    pub kind: Option<String>,
    pub color: Option<ColorValue>,
    pub even: Option<ColorValue>,
    pub odd: Option<ColorValue>,
    pub a: Option<ColorValue>,
    pub b: Option<ColorValue>,
    pub scale: Option<f64>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub uv_scale: Option<[f64; 2]>,
    pub turbulence: Option<f64>,
    pub space: Option<String>,
    pub file: Option<String>,
    /// Image: uv offset added after scale and rotation.
    #[serde(default, deserialize_with = "exact_opt")]
    pub uv_offset: Option<[f64; 2]>,
    /// Image: counter-clockwise rotation of uv, degrees.
    pub uv_rotation_deg: Option<f64>,
    /// Image: `"srgb"` (colours, default) or `"linear"` (data: a PNG's
    /// values as they are, for normal, roughness and metallic maps).
    pub encoding: Option<String>,
}

/// `[materials.NAME]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a material table [materials.NAME] with a type"
)]
pub struct MaterialDesc {
    #[serde(rename = "type")]
    pub kind: Option<String>,
    pub albedo: Option<ColorOrTexture>,
    pub reflectance: Option<ColorOrTexture>,
    pub ior: Option<f64>,
    pub radiance: Option<ColorOrTexture>,
    /// Perceptual roughness in [0, 1] (α = roughness²); a texture only for
    /// `principled`.
    pub roughness: Option<ScalarOrTexture>,
    /// `rough_conductor`: a named metal (`gold`, `silver`, …).
    pub preset: Option<String>,
    /// `rough_conductor`: real part of the complex ior, per channel.
    pub eta: Option<ColorValue>,
    /// `rough_conductor`: imaginary part (extinction), per channel.
    pub k: Option<ColorValue>,
    /// `rough_conductor`: normal-incidence reflectance (Gulbrandsen).
    pub color: Option<ColorValue>,
    /// `rough_conductor`: reflectance towards grazing (Gulbrandsen).
    pub edge_tint: Option<ColorValue>,
    /// `rough_dielectric`, `principled`: thin-walled transmission.
    pub thin: Option<bool>,
    /// `principled`.
    pub base_color: Option<ColorOrTexture>,
    pub metallic: Option<ScalarOrTexture>,
    pub transmission: Option<ScalarOrTexture>,
    pub emission: Option<ColorOrTexture>,
    pub emission_strength: Option<f64>,
    /// A texture name: tangent-space normals.
    pub normal_map: Option<String>,
    pub normal_scale: Option<f64>,
}

/// `[[lights]]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a light table [[lights]] with a type"
)]
pub struct LightDesc {
    #[serde(rename = "type")]
    pub kind: Option<String>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub position: Option<[f64; 3]>,
    pub intensity: Option<ColorValue>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub direction: Option<[f64; 3]>,
    pub irradiance: Option<ColorValue>,
    pub radiance: Option<ColorValue>,
    pub map: Option<String>,
    /// Spot: the point the axis aims at (instead of `direction`).
    #[serde(default, deserialize_with = "exact_opt")]
    pub look_at: Option<[f64; 3]>,
    /// Spot: half-angle of the cone's edge, degrees.
    pub cone_angle_deg: Option<f64>,
    /// Spot: width of the smooth falloff inside the edge, degrees.
    pub falloff_deg: Option<f64>,
}

/// A parse error with its byte span in the text.
#[derive(Clone, Debug)]
pub struct ParseError {
    pub message: String,
    pub span: Option<std::ops::Range<usize>>,
}

/// Parses scene text. Syntax errors, unknown keys and wrong value types
/// are reported with their span.
pub fn parse(text: &str) -> Result<SceneDescription, ParseError> {
    toml::from_str(text).map_err(|e| ParseError {
        message: e.message().to_string(),
        span: e.span(),
    })
}
