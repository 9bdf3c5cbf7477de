//! The scene file format: plain serde structs mirroring the TOML file
//! (docs/scene-format.md), and the key locator that turns a key path into a
//! line and column for error messages.
//!
//! This module knows nothing of rendering: it parses text into
//! [`SceneDescription`]. Validation into runtime objects and loading of
//! meshes and images happen in [`crate::scene::build`].

mod locate;

pub use locate::{KeyPath, Locator};

use serde::Deserialize;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use std::collections::BTreeMap;
use std::marker::PhantomData;

/// Exactly `N` values, `[a, b, …]`. (serde's own fixed-size arrays take the
/// first `N` elements of a longer list and silently drop the rest; a
/// fourth coordinate is a mistake the user should hear about.)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed<T, const N: usize>(pub [T; N]);

impl<'de, T, const N: usize> Deserialize<'de> for Fixed<T, N>
where
    T: Deserialize<'de> + Copy + Default,
{
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ExactVisitor<T, const N: usize>(PhantomData<T>);
        impl<'de, T, const N: usize> Visitor<'de> for ExactVisitor<T, N>
        where
            T: Deserialize<'de> + Copy + Default,
        {
            type Value = Fixed<T, N>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an array of {N} numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut out = [T::default(); N];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                let mut n = N;
                while seq.next_element::<de::IgnoredAny>()?.is_some() {
                    n += 1;
                }
                if n > N {
                    return Err(de::Error::invalid_length(n, &self));
                }
                Ok(Fixed(out))
            }
        }
        d.deserialize_seq(ExactVisitor::<T, N>(PhantomData))
    }
}

/// `[T; N]` that rejects a longer list (see [`Fixed`]).
fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    Fixed::<T, N>::deserialize(d).map(|f| f.0)
}

/// `Option<[T; N]>` that rejects a longer list (see [`Fixed`]).
fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    Option::<Fixed<T, N>>::deserialize(d).map(|o| o.map(|f| f.0))
}

/// `Option<Vec<[T; N]>>` whose items reject a longer list (see [`Fixed`]).
fn exact_vec<'de, D, T, const N: usize>(d: D) -> Result<Option<Vec<[T; N]>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de> + Copy + Default,
{
    Option::<Vec<Fixed<T, N>>>::deserialize(d)
        .map(|o| o.map(|v| v.into_iter().map(|f| f.0).collect()))
}

/// RGB triple `[r, g, b]` (linear Rec.709) or one grey value.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, expecting = "expected a colour: one grey value or [r, g, b]")]
pub enum ColorValue {
    Grey(f64),
    Rgb(#[serde(deserialize_with = "exact")] [f64; 3]),
}

/// A colour, or the name of a texture.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "expected a colour (one grey value or [r, g, b]) or the name of a texture"
)]
pub enum ColorOrTexture {
    Grey(f64),
    Rgb(#[serde(deserialize_with = "exact")] [f64; 3]),
    Texture(String),
}

/// A number, the name of a texture (its red channel), or one channel of a
/// texture times a factor: `{ texture = "mr", channel = "b", factor = 1 }`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "expected a number, the name of a texture, or { texture = NAME, channel = \"r\" | \"g\" | \"b\", factor = X }"
)]
pub enum ScalarOrTexture {
    Value(f64),
    Texture(String),
    Channel(ChannelDesc),
}

/// One channel of a named texture, times a factor.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ChannelDesc {
    /// The texture's name.
    pub texture: String,
    /// `"r"` (default), `"g"` or `"b"`.
    pub channel: Option<String>,
    /// Multiplies the channel (default 1).
    pub factor: Option<f64>,
}

/// A uniform scale factor or per-axis `[x, y, z]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, expecting = "expected a scale: one number or [x, y, z]")]
pub enum ScaleValue {
    Uniform(f64),
    PerAxis(#[serde(deserialize_with = "exact")] [f64; 3]),
}

/// `focus_on = "NAME"` (the nearest point of the shapes named NAME) or
/// `focus_on = { name = "NAME", point = "nearest" | "origin" }`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "expected a shape name or { name = \"NAME\", point = \"nearest\" | \"origin\" }"
)]
pub enum FocusOnDesc {
    Name(String),
    Target(FocusTargetDesc),
}

impl FocusOnDesc {
    /// The name it focuses on.
    pub fn name(&self) -> &str {
        match self {
            FocusOnDesc::Name(n) => n,
            FocusOnDesc::Target(t) => &t.name,
        }
    }

    /// The point's name, if given.
    pub fn point(&self) -> Option<&str> {
        match self {
            FocusOnDesc::Name(_) => None,
            FocusOnDesc::Target(t) => t.point.as_deref(),
        }
    }
}

/// `focus_on = { name, point }`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "a table { name, point }")]
pub struct FocusTargetDesc {
    pub name: String,
    /// `"nearest"` (default) or `"origin"`.
    pub point: Option<String>,
}

/// `aperture = "circle" | "square" | { blades = N, rotation_deg = R,
/// roundness = K } | { image = "file.png", keep_exposure = B }`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    untagged,
    expecting = "expected an aperture: \"circle\", \"square\", { blades = N (an integer), rotation_deg = R, roundness = K } or { image = \"file.png\", keep_exposure = true|false }"
)]
pub enum ApertureDesc {
    Named(String),
    Polygon(PolygonDesc),
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "an aperture table { blades, rotation_deg, roundness } or { image, keep_exposure }"
)]
pub struct PolygonDesc {
    /// Polygon: number of blades, 3 to 16.
    pub blades: Option<i64>,
    /// Polygon: rotation, degrees counter-clockwise (0: a corner at +y).
    #[serde(default)]
    pub rotation_deg: f64,
    /// Polygon: 0 straight blades (default) … 1 circle.
    pub roundness: Option<f64>,
    /// Custom aperture image (PNG, grey or colour), relative to the scene
    /// file.
    pub image: Option<String>,
    /// Image: scale to the exposure of the circular aperture of the same
    /// radius (default false: the mask's own light).
    pub keep_exposure: Option<bool>,
}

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
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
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
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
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
#[derive(Clone, Debug, Deserialize, PartialEq)]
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
#[derive(Clone, Debug, Deserialize, PartialEq)]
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
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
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
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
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

/// `[camera.lens]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, expecting = "a table [camera.lens]")]
pub struct LensDesc {
    /// `"pinhole"`, `"thin"` or `"image-plane"` (default `"thin"` if an
    /// aperture radius is given, `"image-plane"` if `aperture_pixels` is
    /// given, else `"pinhole"`).
    pub model: Option<String>,
    /// World units.
    pub aperture_radius: Option<f64>,
    /// World units along the view axis.
    pub focus_distance: Option<f64>,
    pub aperture: Option<ApertureDesc>,
    /// Focal length, mm (gives the fov; not with `camera.fov`).
    pub focal_length_mm: Option<f64>,
    /// f-number N: aperture radius = focal length/(2N) (not with
    /// `aperture_radius`).
    pub f_number: Option<f64>,
    /// Sensor width, mm (default 36).
    pub sensor_width_mm: Option<f64>,
    /// Sensor height, mm (default 24).
    pub sensor_height_mm: Option<f64>,
    /// World units per metre (default 1).
    pub units_per_meter: Option<f64>,
    /// Anamorphic aperture aspect: lens x scaled by this (default 1).
    pub aspect: Option<f64>,
    /// Cat's-eye (optical vignetting) strength, 0 = off.
    pub cat_eye: Option<f64>,
    /// Autofocus on the surface seen through pixel `[x, y]` of the scene's
    /// own resolution, or at `["50%", "40%"]` of the image.
    #[serde(default, deserialize_with = "exact_opt")]
    pub focus_at: Option<[FocusCoord; 2]>,
    /// Autofocus on a named shape: its nearest point (view-axis depth), or
    /// `{ name = "…", point = "origin" }` its origin.
    pub focus_on: Option<FocusOnDesc>,
    /// Lens tilt `[about horizontal axis, about vertical axis]`, degrees.
    #[serde(default, deserialize_with = "exact_opt")]
    pub tilt_deg: Option<[f64; 2]>,
    /// Lens shift `[right, up]`, mm on the sensor.
    #[serde(default, deserialize_with = "exact_opt")]
    pub shift_mm: Option<[f64; 2]>,
    /// Image-plane model: distance `d` from the eye to the image plane,
    /// world units (default 1).
    pub image_plane_distance: Option<f64>,
    /// Image-plane model: side `m` of the square sampling grid, pixels of
    /// the film (the write-up's "aperture size").
    pub aperture_pixels: Option<f64>,
    /// Image-plane model: jittered (`true`, default) or uniform grid.
    pub jitter: Option<bool>,
    /// Realistic lens: a built-in prescription's name or a `.toml` / `.dat`
    /// file relative to the scene.
    pub prescription: Option<String>,
    /// Realistic lens: the aperture stop's diameter, mm (not with
    /// `f_number`).
    pub aperture_diameter_mm: Option<f64>,
    /// Realistic lens: trace per-channel wavelengths (default: whether the
    /// prescription gives every glass an Abbe number).
    pub dispersion: Option<bool>,
    /// Realistic lens: `"normalized"` (default) or `"physical"` ray weights.
    pub radiometry: Option<String>,
}

/// One coordinate of `focus_at`: a pixel coordinate of the scene's own
/// resolution (a number), or a percentage of the image side (a string
/// `"50%"`: 0% is the left/top edge, 100% the right/bottom edge).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FocusCoord {
    /// Pixels of the scene's own `[film]` size (0-based, from the top-left).
    Pixel(f64),
    /// Percent of the image width (x) or height (y).
    Percent(f64),
}

impl Default for FocusCoord {
    fn default() -> Self {
        FocusCoord::Pixel(0.0)
    }
}

impl FocusCoord {
    /// `"12.5"` (pixels) or `"50%"` (percent); `None` otherwise.
    pub fn parse(s: &str) -> Option<Self> {
        match s.strip_suffix('%') {
            Some(p) => p.trim().parse().ok().map(FocusCoord::Percent),
            None => s.parse().ok().map(FocusCoord::Pixel),
        }
    }
}

impl<'de> Deserialize<'de> for FocusCoord {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = FocusCoord;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(
                    f,
                    "a pixel coordinate (a number) or a percentage of the image such as \"50%\""
                )
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<FocusCoord, E> {
                Ok(FocusCoord::Pixel(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<FocusCoord, E> {
                Ok(FocusCoord::Pixel(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<FocusCoord, E> {
                Ok(FocusCoord::Pixel(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<FocusCoord, E> {
                match v.trim().strip_suffix('%').map(|p| p.trim().parse::<f64>()) {
                    Some(Ok(p)) => Ok(FocusCoord::Percent(p)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(V)
    }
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

/// `[[shapes]]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a shape table [[shapes]] with a type"
)]
pub struct ShapeDesc {
    #[serde(rename = "type")]
    pub kind: Option<String>,
    pub name: Option<String>,
    pub material: Option<String>,
    // sphere
    #[serde(default, deserialize_with = "exact_opt")]
    pub center: Option<[f64; 3]>,
    pub radius: Option<f64>,
    // quad
    #[serde(default, deserialize_with = "exact_opt")]
    pub corner: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub edge_u: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub edge_v: Option<[f64; 3]>,
    // mesh
    pub file: Option<String>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub positions: Option<Vec<[f64; 3]>>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub indices: Option<Vec<[i64; 3]>>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub normals: Option<Vec<[f64; 3]>>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub uvs: Option<Vec<[f64; 2]>>,
    // transform
    #[serde(default, deserialize_with = "exact_opt")]
    pub translate: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub rotate: Option<[f64; 3]>,
    pub scale: Option<ScaleValue>,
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
