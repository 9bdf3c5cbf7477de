//! The `[camera.lens]` table as the file spells it: plain serde structs
//! (docs/scene-format.md, "Camera"), read and checked by each lens model's
//! own `from_desc`.

use crate::params::value::exact_opt;
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize};

/// `focus_on = "NAME"` (the nearest point of the shapes named NAME) or
/// `focus_on = { name = "NAME", point = "nearest" | "origin" }`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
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
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(deny_unknown_fields, expecting = "a table { name, point }")]
pub struct FocusTargetDesc {
    pub name: String,
    /// `"nearest"` (default) or `"origin"`.
    pub point: Option<String>,
}

/// `aperture = "circle" | "square" | { blades = N, rotation_deg = R,
/// roundness = K } | { image = "file.png", keep_exposure = B }`.
#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
#[serde(
    untagged,
    expecting = "expected an aperture: \"circle\", \"square\", { blades = N (an integer), rotation_deg = R, roundness = K } or { image = \"file.png\", keep_exposure = true|false }"
)]
pub enum ApertureDesc {
    Named(String),
    Polygon(PolygonDesc),
}

#[derive(Clone, Debug, Deserialize, PartialEq, Serialize)]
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

/// Declares `[camera.lens]` once: the struct [`LensDesc`] (every field an
/// `Option`, as the file may leave any key out), its key names
/// ([`LensDesc::KEYS`], in declaration order) and [`LensDesc::clear`] by
/// name. The models' own key lists (`ThinLens::KEYS`, …), the lens switch
/// of `--lens-model` and the viewer's model switch all name keys of this
/// one list.
macro_rules! lens_desc {
    ($($(#[$meta:meta])* $key:ident: $ty:ty,)*) => {
        /// `[camera.lens]`.
        #[derive(Clone, Debug, Default, Deserialize, PartialEq, Serialize)]
        #[serde(deny_unknown_fields, expecting = "a table [camera.lens]")]
        pub struct LensDesc {
            $($(#[$meta])* pub $key: Option<$ty>,)*
        }

        impl LensDesc {
            /// Every `[camera.lens]` key, in declaration order.
            pub const KEYS: &'static [&'static str] = &[$(stringify!($key)),*];

            /// Removes `key`'s value; `false` if `key` is no key of
            /// `[camera.lens]` ([`LensDesc::KEYS`]).
            pub fn clear(&mut self, key: &str) -> bool {
                match key {
                    $(stringify!($key) => self.$key = None,)*
                    _ => return false,
                }
                true
            }
        }
    };
}

lens_desc! {
    /// `"pinhole"`, `"thin"`, `"image-plane"` or `"realistic"` (default:
    /// `"realistic"` if a prescription is given, `"thin"` if an aperture
    /// radius or f-number is, `"image-plane"` if `aperture_pixels` is,
    /// else `"pinhole"`: `LensModel::infer`).
    model: String,
    /// World units.
    aperture_radius: f64,
    /// World units along the view axis.
    focus_distance: f64,
    aperture: ApertureDesc,
    /// Focal length, mm (gives the fov; not with `camera.fov`).
    focal_length_mm: f64,
    /// f-number N: aperture radius = focal length/(2N) (not with
    /// `aperture_radius`).
    f_number: f64,
    /// Sensor width, mm (default 36).
    sensor_width_mm: f64,
    /// Sensor height, mm (default 24).
    sensor_height_mm: f64,
    /// World units per metre (default 1).
    units_per_meter: f64,
    /// Anamorphic aperture aspect: lens x scaled by this (default 1).
    aspect: f64,
    /// Cat's-eye (optical vignetting) strength, 0 = off.
    cat_eye: f64,
    /// Autofocus on the surface seen through pixel `[x, y]` of the scene's
    /// own resolution, or at `["50%", "40%"]` of the image.
    #[serde(default, deserialize_with = "exact_opt")]
    focus_at: [FocusCoord; 2],
    /// Autofocus on a named shape: its nearest point (view-axis depth), or
    /// `{ name = "…", point = "origin" }` its origin.
    focus_on: FocusOnDesc,
    /// Lens tilt `[about horizontal axis, about vertical axis]`, degrees.
    #[serde(default, deserialize_with = "exact_opt")]
    tilt_deg: [f64; 2],
    /// Lens shift `[right, up]`, mm on the sensor.
    #[serde(default, deserialize_with = "exact_opt")]
    shift_mm: [f64; 2],
    /// Image-plane model: distance `d` from the eye to the image plane,
    /// world units (default 1).
    image_plane_distance: f64,
    /// Image-plane model: side `m` of the square sampling grid, pixels of
    /// the film (the write-up's "aperture size").
    aperture_pixels: f64,
    /// Image-plane model: jittered (`true`, default) or uniform grid.
    jitter: bool,
    /// Realistic lens: a built-in prescription's name or a `.toml` / `.dat`
    /// file relative to the scene.
    prescription: String,
    /// Realistic lens: the aperture stop's diameter, mm (not with
    /// `f_number`).
    aperture_diameter_mm: f64,
    /// Realistic lens: trace per-channel wavelengths (default: whether the
    /// prescription gives every glass an Abbe number).
    dispersion: bool,
    /// Realistic lens: `"normalized"` (default) or `"physical"` ray weights.
    radiometry: String,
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

/// As the file writes it: a number of pixels, or `"50%"`.
impl Serialize for FocusCoord {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            FocusCoord::Pixel(p) => s.serialize_f64(p),
            FocusCoord::Percent(p) => s.serialize_str(&format!("{p}%")),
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
