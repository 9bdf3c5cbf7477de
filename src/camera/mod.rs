//! Cameras: how a film position and a lens sample become a primary ray.
//!
//! Conventions
//! - Film coordinates are continuous pixel coordinates: `(0,0)` is the
//!   top-left corner of the image, x to the right, y down; pixel `(i, j)`
//!   covers `[i, i+1) × [j, j+1)`.
//! - Camera (view) space: the eye (lens centre) at the origin, +z along the
//!   view axis toward the scene, +x right, +y up. Depth means view-space z
//!   (distance along the view axis), not distance from the eye.
//! - The virtual image plane sits at z = 1 with half-height `tan(fov/2)`.
//!   Lens shift moves the image window on that plane ([`Film::new`]).
//!
//! Photographic units ([`Sensor`]): a focal length and a sensor in mm, and
//! `units_per_meter` for the scene's scale (`world = mm/1000·units_per_meter`).
//! Focus is *planar*: `focus_distance` is measured along the view axis and
//! every point of the plane `z = focus_distance` is sharp (a real lens's
//! plane of focus), unlike radial focus (a sphere of constant distance from
//! the eye, sharp only at the centre of a wide view). A tilted lens turns
//! that plane about the hinge line (Scheimpflug; [`ThinOptions::tilt`]).

pub mod aperture;
pub mod desc;
pub mod focus;
pub mod image_plane;
pub mod lens_auto;
pub mod optics;
pub mod pinhole;
pub mod realistic;
pub mod sensor;
pub mod thin;

pub use image_plane::ImagePlaneLens;
use image_plane::ImagePlanePlan;
pub use pinhole::Pinhole;
pub use realistic::RealisticLens;
pub use sensor::{FULL_FRAME_HEIGHT_MM, FULL_FRAME_WIDTH_MM, Sensor};
pub use thin::{FocusError, ThinLens, ThinOptions};

use crate::camera::aperture::ApertureImagePlan;
use crate::camera::aperture::ImageAperture;
use crate::camera::focus::FocusPlan;
use crate::geometry::Ray;
use crate::params::{Ctx, KeyPath, Kind, R};
use desc::LensDesc;
use glam::{Vec2, Vec3};
use realistic::RealisticPlan;
use thin::ThinPlan;

/// The film's size, pixels: `[film] width` and `height` (the lenses read
/// their keys against it: a focus point in pixels, the image-plane lens's
/// aperture in pixels of the scene's own size).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FilmSize {
    pub width: u32,
    pub height: u32,
}

impl FilmSize {
    /// The film of a scene that sets no size: 640 × 360 pixels.
    pub const DEFAULT: FilmSize = FilmSize {
        width: 640,
        height: 360,
    };
}

/// The film: its size in pixels, the field of view and the lens shift,
/// and the mapping between film positions and the image plane at z = 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Film {
    /// Pixels.
    width: u32,
    /// Pixels.
    height: u32,
    /// Vertical field of view, radians.
    fov_y: f32,
    /// Image-plane units (z = 1; positive x right, y up).
    shift: Vec2,
    /// Derived: `tan(fov_y/2)`, the half-height of the image plane at z = 1.
    tan_half_y: f32,
    /// Derived: image-plane units per pixel, `2·tan(fov_y/2)/height`.
    plane_per_pixel: f32,
    /// Derived: `1/half-diagonal` of the image window, image-plane units.
    inv_half_diag: f32,
}

impl Film {
    /// A `width × height` pixel film with vertical field of view
    /// `fov_y_deg` degrees and lens shift `shift` (image-plane units: the
    /// image window moves by this much, the perspective stays).
    pub fn new(width: u32, height: u32, fov_y_deg: f32, shift: Vec2) -> Self {
        let fov_y = fov_y_deg.to_radians();
        let tan_half_y = (fov_y * 0.5).tan();
        let plane_per_pixel = 2.0 * tan_half_y / height as f32;
        Self {
            width,
            height,
            fov_y,
            shift,
            tan_half_y,
            plane_per_pixel,
            inv_half_diag: 2.0
                / (plane_per_pixel * ((width as f32).powi(2) + (height as f32).powi(2)).sqrt()),
        }
    }

    /// The full-frame (36 × 24 mm) sensor whose focal length gives this
    /// film's field of view, scene in metres.
    pub fn full_frame_sensor(&self) -> Sensor {
        Sensor::from_fov(
            self.fov_y,
            FULL_FRAME_WIDTH_MM,
            FULL_FRAME_HEIGHT_MM,
            self.width,
            self.height,
            1.0,
        )
    }

    /// Image-plane units per pixel.
    #[inline]
    pub fn plane_per_pixel(&self) -> f32 {
        self.plane_per_pixel
    }

    /// `1/half-diagonal` of the image window, image-plane units.
    #[inline]
    pub fn inv_half_diag(&self) -> f32 {
        self.inv_half_diag
    }

    /// Pixel size on the plane at depth `z` (world units per pixel).
    #[inline]
    pub fn pixel_footprint(&self, z: f32) -> f32 {
        self.plane_per_pixel * z
    }

    /// Image-plane point (camera space, z = 1) of a film position,
    /// including the lens shift.
    #[inline]
    pub fn to_plane(&self, film: Vec2) -> Vec3 {
        Vec3::new(
            (film.x - 0.5 * self.width as f32) * self.plane_per_pixel + self.shift.x,
            (0.5 * self.height as f32 - film.y) * self.plane_per_pixel + self.shift.y,
            1.0,
        )
    }

    /// The film position a camera-space point projects to through the lens
    /// centre (`None` behind the eye).
    pub fn from_camera_point(&self, p: Vec3) -> Option<Vec2> {
        if p.z <= 0.0 {
            return None;
        }
        let x = p.x / p.z - self.shift.x;
        let y = p.y / p.z - self.shift.y;
        Some(Vec2::new(
            x / self.plane_per_pixel + 0.5 * self.width as f32,
            0.5 * self.height as f32 - y / self.plane_per_pixel,
        ))
    }
}

/// Camera placement: an orthonormal frame in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraFrame {
    /// Eye / lens centre, world units.
    pub position: Vec3,
    /// Unit vector to the camera's right.
    pub right: Vec3,
    /// Unit vector up, perpendicular to `forward`.
    pub up: Vec3,
    /// Unit view axis.
    pub forward: Vec3,
}

impl CameraFrame {
    /// A frame at `position` looking at `look_at`, with `up` as the
    /// approximate up direction. `None` if the view direction is zero or
    /// parallel to `up`.
    pub fn look_at(position: Vec3, look_at: Vec3, up: Vec3) -> Option<Self> {
        let forward = (look_at - position).try_normalize()?;
        let right = forward.cross(up).try_normalize()?;
        let up = right.cross(forward);
        Some(Self {
            position,
            right,
            up,
            forward,
        })
    }

    /// Camera space → world, for a direction.
    #[inline]
    pub fn to_world_dir(&self, v: Vec3) -> Vec3 {
        self.right * v.x + self.up * v.y + self.forward * v.z
    }

    /// Camera space → world, for a point.
    #[inline]
    pub fn to_world_point(&self, p: Vec3) -> Vec3 {
        self.position + self.to_world_dir(p)
    }

    /// World → camera space, for a point.
    #[inline]
    pub fn to_camera_point(&self, p: Vec3) -> Vec3 {
        let d = p - self.position;
        Vec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }
}

/// The lens models, by their scene-file names (`[camera.lens] model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LensModel {
    /// [`Pinhole`].
    Pinhole,
    /// [`ThinLens`].
    Thin,
    /// [`ImagePlaneLens`].
    ImagePlane,
    /// [`RealisticLens`].
    Realistic,
}

impl Kind for LensModel {
    const NAMES: &'static [&'static str] = LensModel::NAMES;
    fn from_name(name: &str) -> Option<Self> {
        LensModel::from_name(name)
    }
    fn name(self) -> &'static str {
        LensModel::name(self)
    }
}

impl LensModel {
    /// Every model, in the order of [`LensModel::NAMES`].
    pub const ALL: [LensModel; 4] = [
        LensModel::Pinhole,
        LensModel::Thin,
        LensModel::ImagePlane,
        LensModel::Realistic,
    ];

    /// All names, for error messages.
    pub const NAMES: &'static [&'static str] = &["pinhole", "thin", "image-plane", "realistic"];

    /// Scene-file / CLI name.
    pub fn name(self) -> &'static str {
        match self {
            LensModel::Pinhole => "pinhole",
            LensModel::Thin => "thin",
            LensModel::ImagePlane => "image-plane",
            LensModel::Realistic => "realistic",
        }
    }

    /// Parses a scene-file / CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Some(match s {
            "pinhole" => LensModel::Pinhole,
            "thin" => LensModel::Thin,
            "image-plane" => LensModel::ImagePlane,
            "realistic" => LensModel::Realistic,
            _ => return None,
        })
    }

    /// The `[camera.lens]` keys the model accepts beyond the camera-wide
    /// ones (`model`, focal length, sensor, `units_per_meter`, `shift_mm`).
    /// Whether `key` is a key of some lens model (a key of
    /// [`LensDesc::KEYS`] that is not camera-wide: `model`, the focal
    /// length, the sensor, `units_per_meter` and `shift_mm` are).
    pub fn is_model_key(key: &str) -> bool {
        Self::ALL.iter().any(|m| m.keys().contains(&key))
    }

    /// Removes from `lens` the model keys `model` does not accept; the
    /// camera-wide keys stay ([`LensModel::is_model_key`]).
    pub fn retain_keys_of(lens: &mut LensDesc, model: LensModel) {
        for k in LensDesc::KEYS {
            if Self::is_model_key(k) && !model.keys().contains(k) {
                lens.clear(k);
            }
        }
    }

    pub fn keys(self) -> &'static [&'static str] {
        match self {
            LensModel::Pinhole => Pinhole::KEYS,
            LensModel::Thin => ThinLens::KEYS,
            LensModel::ImagePlane => ImagePlaneLens::KEYS,
            LensModel::Realistic => RealisticLens::KEYS,
        }
    }

    /// The model of a `[camera.lens]` without `model`: `"thin"` if an
    /// aperture radius or f-number is given, `"image-plane"` if
    /// `aperture_pixels` is, `"realistic"` if `prescription` is, else
    /// `"pinhole"`.
    pub(crate) fn infer(l: &LensDesc) -> Self {
        if l.prescription.is_some() {
            LensModel::Realistic
        } else if l.aperture_radius.is_some() || l.f_number.is_some() {
            LensModel::Thin
        } else if l.aperture_pixels.is_some() {
            LensModel::ImagePlane
        } else {
            LensModel::Pinhole
        }
    }

    /// The error for a key of this model given to lens model `current`.
    /// (The thin lens's message never named the current model; kept so.)
    pub(crate) fn only_applies(self, current: LensModel) -> String {
        match self {
            LensModel::Thin => format!("only applies to model = \"{}\"", self.name()),
            LensModel::Pinhole | LensModel::ImagePlane | LensModel::Realistic => format!(
                "only applies to model = \"{}\" (the lens model is \"{}\")",
                self.name(),
                current.name()
            ),
        }
    }

    /// A model's own explanation of why a key of another model does not
    /// apply to it (checked after the plain "only applies" keys).
    pub(crate) fn rejection_note(self, key: &str) -> Option<&'static str> {
        match self {
            LensModel::Pinhole | LensModel::Thin | LensModel::Realistic => None,
            LensModel::ImagePlane => ImagePlaneLens::rejection_note(key),
        }
    }
}

/// The lens model of a [`Camera`], each built whole by its constructor.
#[derive(Clone, Debug, PartialEq)]
pub enum Lens {
    /// Every ray starts at the eye: everything is sharp.
    Pinhole(Pinhole),
    /// An ideal thin lens at the eye with planar focus.
    Thin(ThinLens),
    /// The image-plane model of the write-up (docs/seed-model.md).
    ImagePlane(ImagePlaneLens),
    /// A real lens traced through its prescription.
    Realistic(Box<RealisticLens>),
}

impl Lens {
    /// A thin lens, or a pinhole when `aperture_radius == 0` (bit-identical
    /// rays).
    pub fn thin(lens: ThinLens) -> Self {
        if lens.aperture_radius() == 0.0 {
            Lens::Pinhole(Pinhole)
        } else {
            Lens::Thin(lens)
        }
    }

    /// Which model this is.
    pub fn model(&self) -> LensModel {
        match self {
            Lens::Pinhole(_) => LensModel::Pinhole,
            Lens::Thin(_) => LensModel::Thin,
            Lens::ImagePlane(_) => LensModel::ImagePlane,
            Lens::Realistic(_) => LensModel::Realistic,
        }
    }

    /// The thin lens of the figures of `dofray info`: the lens itself, the
    /// image-plane model's equivalent thin lens, the realistic lens's of
    /// the same focal length, entrance pupil and focus, `None` for a
    /// pinhole.
    pub fn thin_equivalent(&self) -> Option<ThinLens> {
        match self {
            Lens::Pinhole(_) => None,
            Lens::Thin(t) => Some(t.clone()),
            Lens::ImagePlane(ip) => Some(ip.equivalent_thin_lens()),
            Lens::Realistic(r) => Some(r.thin_equivalent()),
        }
    }

    /// A short description for `dofray info`.
    pub fn describe(&self) -> String {
        match self {
            Lens::Thin(t) => format!("thin, aperture {}", t.aperture().describe()),
            Lens::ImagePlane(_) => {
                "image-plane (figures of its equivalent square thin lens)".into()
            }
            Lens::Pinhole(_) => "pinhole".into(),
            Lens::Realistic(r) => r.describe(),
        }
    }
}

/// A validated lens model, before its assets and autofocus: the camera is
/// built from it whole ([`LensPlan::build`]).
pub(crate) enum LensPlan {
    Pinhole,
    Thin(ThinPlan),
    ImagePlane(ImagePlanePlan),
    Realistic(Box<RealisticPlan>),
}

impl LensPlan {
    /// Reads the parameters of lens `model` from `[camera.lens]` (path
    /// `lp`), each model next to its type.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_desc(
        model: LensModel,
        cx: &Ctx,
        lp: &KeyPath,
        l: &LensDesc,
        sensor: &Sensor,
        film: &Film,
        s: &FilmSize,
        look_at_distance: f32,
    ) -> R<Self> {
        Ok(match model {
            LensModel::Pinhole => LensPlan::Pinhole,
            LensModel::Thin => {
                LensPlan::Thin(ThinLens::from_desc(cx, lp, l, sensor, s, look_at_distance)?)
            }
            LensModel::ImagePlane => LensPlan::ImagePlane(ImagePlaneLens::from_desc(
                cx,
                lp,
                l,
                film,
                s,
                look_at_distance,
            )?),
            LensModel::Realistic => LensPlan::Realistic(Box::new(RealisticLens::from_desc(
                cx,
                lp,
                l,
                sensor,
                film,
                s,
                look_at_distance,
            )?)),
        })
    }

    /// The focal length (mm) the camera's sensor takes from the lens: the
    /// realistic lens's effective focal length; `None` for the others (the
    /// sensor's own).
    pub(crate) fn focal_length_mm(&self) -> Option<f32> {
        match self {
            LensPlan::Pinhole | LensPlan::Thin(_) | LensPlan::ImagePlane(_) => None,
            LensPlan::Realistic(r) => Some(r.focal_length_mm()),
        }
    }

    /// The aperture image to load with the other assets, if any.
    pub(crate) fn aperture_image(&self) -> Option<&ApertureImagePlan> {
        match self {
            LensPlan::Pinhole | LensPlan::ImagePlane(_) => None,
            LensPlan::Thin(t) => t.aperture_image(),
            LensPlan::Realistic(r) => r.aperture_image(),
        }
    }

    /// The autofocus request (`focus_at` / `focus_on`), if any, and the
    /// tilt of the plane of focus it puts through the point it finds
    /// (`(g.x, g.y)` of [`thin::focus_through`]; zero without tilt).
    pub(crate) fn autofocus(&self) -> Option<(Vec2, &FocusPlan)> {
        match self {
            // The realistic lens resolves its own: `RealisticPlan::focus_at`.
            LensPlan::Pinhole | LensPlan::Realistic(_) => None,
            LensPlan::Thin(t) => t.focus.as_ref().map(|f| (t.tilt_g(), f)),
            LensPlan::ImagePlane(ip) => ip.focus.as_ref().map(|f| (Vec2::ZERO, f)),
        }
    }

    /// The distance an autofocus result must exceed (world units): the
    /// image-plane model's image plane; `None` for the other models.
    pub(crate) fn nearest_focus(&self) -> Option<f32> {
        match self {
            LensPlan::Pinhole | LensPlan::Thin(_) | LensPlan::Realistic(_) => None,
            LensPlan::ImagePlane(ip) => Some(ip.lens().image_plane_distance()),
        }
    }

    /// The lens, given the loaded aperture image and the autofocus
    /// distance (each where the plan asked for one), on `film`.
    pub(crate) fn build(
        self,
        image: Option<ImageAperture>,
        focus: Option<f32>,
        film: &Film,
    ) -> Lens {
        match self {
            LensPlan::Pinhole => Lens::Pinhole(Pinhole),
            LensPlan::Thin(t) => Lens::thin(t.build(image, focus)),
            LensPlan::ImagePlane(ip) => Lens::ImagePlane(ip.build(focus)),
            LensPlan::Realistic(r) => Lens::Realistic(Box::new(r.build(image, film))),
        }
    }
}

/// A camera: its frame, film, sensor and lens.
#[derive(Clone, Debug)]
pub struct Camera {
    pub frame: CameraFrame,
    film: Film,
    /// Photographic description.
    sensor: Sensor,
    lens: Lens,
}

impl Camera {
    /// A camera from its parts.
    pub fn new(frame: CameraFrame, film: Film, sensor: Sensor, lens: Lens) -> Self {
        Self {
            frame,
            film,
            sensor,
            lens,
        }
    }

    /// The same camera with the lens replaced by a pinhole (same frame,
    /// film and sensor).
    pub fn pinhole(&self) -> Camera {
        Camera::new(self.frame, self.film, self.sensor, Lens::Pinhole(Pinhole))
    }

    /// Film width, pixels.
    pub fn width(&self) -> u32 {
        self.film.width
    }

    /// Film height, pixels.
    pub fn height(&self) -> u32 {
        self.film.height
    }

    /// Vertical field of view, radians.
    pub fn fov_y(&self) -> f32 {
        self.film.fov_y
    }

    /// The film mapping.
    pub fn film(&self) -> &Film {
        &self.film
    }

    /// The photographic description.
    pub fn sensor(&self) -> &Sensor {
        &self.sensor
    }

    /// The lens.
    pub fn lens(&self) -> &Lens {
        &self.lens
    }

    /// Lens shift, image-plane units.
    pub fn shift(&self) -> Vec2 {
        self.film.shift
    }

    /// Shift in mm on the sensor → image-plane units: the film's height
    /// `film_height_mm` spans `2·tan(fov_y/2)`.
    pub fn shift_mm_to_plane(&self, shift_mm: Vec2) -> Vec2 {
        shift_mm * (2.0 * self.film.tan_half_y / self.sensor.film_height_mm)
    }

    /// Hinge line distance `J = f/sin θ` from the lens (world units) of a
    /// tilted thin lens; `None` without tilt.
    pub fn hinge_distance(&self) -> Option<f32> {
        match &self.lens {
            Lens::Thin(t) => t.hinge_distance(),
            Lens::Pinhole(_) | Lens::ImagePlane(_) | Lens::Realistic(_) => None,
        }
    }

    /// The focus distance whose plane of focus passes through the world
    /// point `p` (tilted or not, for a thin lens; the point's depth for the
    /// other models). Errors if `p` is not in front of the lens or a tilted
    /// plane through `p` would not cross the view axis in front of the
    /// lens. The camera is unchanged: build one with that distance.
    pub fn focus_through(&self, p: Vec3) -> Result<f32, FocusError> {
        match &self.lens {
            Lens::Thin(t) => t.focus_through(&self.frame, p),
            Lens::Pinhole(_) | Lens::ImagePlane(_) | Lens::Realistic(_) => {
                thin::focus_through(Vec2::ZERO, &self.frame, p)
            }
        }
    }

    /// The primary ray from the lens centre (the chief ray) through a film
    /// position.
    pub fn chief_ray(&self, film: Vec2) -> Ray {
        Ray {
            o: self.frame.position,
            d: self
                .frame
                .to_world_dir(self.film_to_plane(film))
                .normalize(),
        }
    }

    /// Image-plane point (camera space, z = 1) of a film position,
    /// including the lens shift.
    #[inline]
    pub fn film_to_plane(&self, film: Vec2) -> Vec3 {
        self.film.to_plane(film)
    }

    /// The film position a camera-space point projects to through the lens
    /// centre (`None` behind the eye).
    pub fn camera_to_film(&self, p: Vec3) -> Option<Vec2> {
        self.film.from_camera_point(p)
    }

    /// The film position of a world point seen through the lens centre.
    pub fn world_to_film(&self, p: Vec3) -> Option<Vec2> {
        self.camera_to_film(self.frame.to_camera_point(p))
    }

    /// View-axis depth of a world point (camera-space z), world units.
    #[inline]
    pub fn depth(&self, p: Vec3) -> f32 {
        (p - self.frame.position).dot(self.frame.forward)
    }

    /// The primary ray for a film position and a lens sample `u` ∈ [0,1)²
    /// (the ray of [`Camera::generate_ray_weighted`] without its weight).
    #[inline]
    pub fn generate_ray(&self, film: Vec2, u: Vec2) -> Ray {
        self.generate_ray_weighted(film, u).0
    }

    /// The primary ray for a film position and a lens sample `u` ∈ [0,1)²,
    /// and the RGB weight its radiance is multiplied by.
    ///
    /// Thin lens ([`ThinLens`]): the lens point is
    /// `L = aperture_radius·(aspect·a.x, a.y)` (z = 0) for the aperture
    /// point `a = aperture(u)`; the ray goes from `L` through the point `P`
    /// where the chief ray (through the lens centre and the image-plane
    /// point `q`, z = 1) meets the plane of focus, so every lens point sees
    /// `P` at the same film position.
    /// - Untilted: the plane is `z = focus_distance = s`, `P = q·s`.
    /// - Tilted by `θ` (Scheimpflug, hinge rule): the lens axis turns to
    ///   `n`; the plane of focus turns about the *hinge line*, where the
    ///   lens's front focal plane `n·X = f` meets the plane `z = 0`, at
    ///   distance `J = f/sin θ` from the lens, and still crosses the view
    ///   axis at `z = s`. It is `g·X = 1` with `g = (n.x/f, n.y/f, 1/s)`,
    ///   and `P = q/(g·q)`; where `g·q ≤ 0` the chief ray never meets it and
    ///   that direction is focused at infinity (rays parallel to `q`). The
    ///   aperture itself stays in the plane z = 0 (no cos θ foreshortening).
    ///
    /// Weight: `exposure` × the aperture's colour weight
    /// ([`aperture::Aperture::sample_weighted`]), and 0 where the cat's-eye
    /// stop blocks the lens point. A pinhole's and the image-plane model's
    /// weight is always 1.
    #[inline]
    pub fn generate_ray_weighted(&self, film: Vec2, u: Vec2) -> (Ray, Vec3) {
        let q = self.film_to_plane(film);
        match &self.lens {
            Lens::Pinhole(p) => p.ray(&self.frame, q),
            Lens::Thin(t) => t.ray(&self.frame, &self.film, q, u),
            Lens::ImagePlane(ip) => ip.ray(&self.frame, q, u),
            Lens::Realistic(r) => r.ray(&self.frame, q, u),
        }
    }

    /// Lens light sampling ([`crate::render::integrator::connect_lens`]): the
    /// focal point of film position `film`, world space, the point `P`
    /// that the ray from every lens point passes through (see
    /// [`Camera::generate_ray_weighted`]). `None` without a thin-lens
    /// aperture at the eye (pinhole, image-plane model) and where a tilted
    /// plane of focus is at infinity for this film position.
    pub fn lens_focal_point(&self, film: Vec2) -> Option<Vec3> {
        let Lens::Thin(t) = &self.lens else {
            return None;
        };
        let p = t.focal_point(self.film_to_plane(film))?;
        Some(self.frame.to_world_point(p))
    }

    /// Radius of the circle around the lens centre that holds the whole
    /// aperture, world units ([`ThinLens`]), 0 for the other models.
    pub fn lens_reach(&self) -> f32 {
        match &self.lens {
            Lens::Thin(t) => t.reach(),
            Lens::Pinhole(_) | Lens::ImagePlane(_) | Lens::Realistic(_) => 0.0,
        }
    }

    /// Thin lens: for a lens point `l` (camera space, in the plane z = 0,
    /// world units), the density with which [`Camera::generate_ray_weighted`]
    /// picks it, per world-unit² of lens area,
    /// `pdf = aperture_pdf(a) / (aperture_radius²·aspect)` with `a` its unit
    /// aperture point, and the weight its ray carries (aperture tint ×
    /// exposure, 0 where the cat's-eye stop blocks it). `None` outside the
    /// aperture or for another lens model.
    pub fn lens_pdf_weight(&self, film: Vec2, l: Vec2) -> Option<(f32, Vec3)> {
        let Lens::Thin(t) = &self.lens else {
            return None;
        };
        t.pdf_weight(&self.film, self.film_to_plane(film), l)
    }

    /// The thin lens the image-plane model equals
    /// ([`ImagePlaneLens::equivalent_thin_lens`]); `None` for the other
    /// models.
    pub fn equivalent_thin_lens(&self) -> Option<ThinLens> {
        match &self.lens {
            Lens::ImagePlane(ip) => Some(ip.equivalent_thin_lens()),
            Lens::Pinhole(_) | Lens::Thin(_) | Lens::Realistic(_) => None,
        }
    }

    /// Image-plane model: the signed side, in pixels, of the square blur of
    /// a point at view depth `z` ([`ImagePlaneLens::blur_pixels`]). `None`
    /// for the other models.
    pub fn image_plane_blur_pixels(&self, z: f32) -> Option<f32> {
        match &self.lens {
            Lens::ImagePlane(ip) => Some(ip.blur_pixels(z)),
            Lens::Pinhole(_) | Lens::Thin(_) | Lens::Realistic(_) => None,
        }
    }

    /// `tan(fov_y/2)`: half-height of the image plane at z = 1.
    pub fn tan_half_fov_y(&self) -> f32 {
        self.film.tan_half_y
    }

    /// Lens and camera parameters as `dofray:*` key–value text, for the EXR
    /// header and PNG text chunks: the camera's, then the lens model's.
    pub fn metadata(&self) -> Vec<(String, String)> {
        let mut m = self.camera_metadata();
        match &self.lens {
            Lens::Pinhole(p) => p.metadata(&mut m),
            Lens::Thin(t) => t.metadata(self.sensor.focal_length(), &mut m),
            Lens::ImagePlane(ip) => ip.metadata(&mut m),
            Lens::Realistic(r) => r.metadata(&mut m),
        }
        m
    }

    /// The frame, field of view, sensor and shift as `dofray:*` metadata.
    fn camera_metadata(&self) -> Vec<(String, String)> {
        let mut m = vec![
            (
                "dofray:camera_position".into(),
                fmt_vec(self.frame.position),
            ),
            ("dofray:camera_forward".into(), fmt_vec(self.frame.forward)),
            ("dofray:camera_up".into(), fmt_vec(self.frame.up)),
            (
                "dofray:fov_y_deg".into(),
                format!("{}", self.film.fov_y.to_degrees()),
            ),
            (
                "dofray:focal_length_mm".into(),
                format!("{}", self.sensor.focal_length_mm),
            ),
            (
                "dofray:sensor_mm".into(),
                format!("{} {}", self.sensor.width_mm, self.sensor.height_mm),
            ),
            (
                "dofray:units_per_meter".into(),
                format!("{}", self.sensor.units_per_meter),
            ),
        ];
        let shift = self.film.shift;
        if shift != Vec2::ZERO {
            m.push((
                "dofray:shift_plane".into(),
                format!("{} {}", shift.x, shift.y),
            ));
        }
        m
    }

    /// Pixel size on the plane at depth `z` (world units per pixel).
    pub fn pixel_footprint(&self, z: f32) -> f32 {
        self.film.pixel_footprint(z)
    }

    /// Thin-lens circle-of-confusion diameter in pixels of a point at
    /// view depth `z` (world units), for the aperture's circumscribed
    /// circle:
    ///
    /// `c = 2A·|z − f| / z` on the plane of focus (similar triangles), and
    /// one pixel there is `2f·tan(fov/2)/H`, so
    /// `c_px = A·|z − f|·H / (z·f·tan(fov/2))`.
    ///
    /// Signed: negative in front of the plane of focus (`z < f`). Zero for
    /// a pinhole. The image-plane model uses its equivalent thin lens
    /// (square aperture: the circumscribed circle is the square's diagonal,
    /// `√2·`[`Camera::image_plane_blur_pixels`]).
    pub fn coc_pixels(&self, z: f32) -> f32 {
        match &self.lens {
            Lens::Pinhole(_) => 0.0,
            Lens::ImagePlane(ip) => ip.blur_pixels(z) * std::f32::consts::SQRT_2,
            Lens::Thin(t) => t.coc_pixels(&self.film, z),
            Lens::Realistic(r) => r.coc_pixels(&self.film, z),
        }
    }

    /// Signed circle-of-confusion diameter in pixels of the camera-space
    /// point `p` (world units), for the aperture's circumscribed circle.
    ///
    /// Untilted lenses: [`Camera::coc_pixels`] of its depth. A tilted lens
    /// (plane of focus `g·X = 1`, see [`Camera::generate_ray_weighted`]):
    /// the ray from lens point `l` through `p` meets the plane of focus at
    /// `P = l + t(p − l)`, `t = (1 − g·l)/(g·(p − l))`, and is recorded at
    /// film position `P/P.z` (z = 1 plane units); where the film position
    /// is focused at infinity (`g·q ≤ 0`: parallel rays) the ray's film
    /// position is `(p − l)/(p − l).z`. The blur is the image of the
    /// aperture's circle; its diameter is taken as the largest distance
    /// between the images of 64 rim points. Negative in front of the plane
    /// of focus (`g·p < 1`). This is exact for tilt; `coc_pixels` alone
    /// would use the untilted plane.
    pub fn coc_pixels_at(&self, p: Vec3) -> f32 {
        match &self.lens {
            Lens::Thin(t) => t.coc_pixels_at(&self.film, p),
            Lens::Pinhole(_) | Lens::ImagePlane(_) | Lens::Realistic(_) => self.coc_pixels(p.z),
        }
    }
}

fn fmt_vec(v: Vec3) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

#[cfg(test)]
mod tests;
