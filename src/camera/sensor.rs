//! The photographic sensor: focal length and sensor size in millimetres,
//! and the scene's scale.

/// Full-frame sensor width, mm (the default).
pub const FULL_FRAME_WIDTH_MM: f32 = 36.0;
/// Full-frame sensor height, mm (the default).
pub const FULL_FRAME_HEIGHT_MM: f32 = 24.0;

/// The photographic description of the camera: focal length and sensor in
/// millimetres, and the scene's scale.
///
/// The film (the rendered image) is the largest rectangle of its own aspect
/// ratio centred inside the sensor: if the film is wider than the sensor
/// (`w/h ≥ W/H`) it spans the sensor's width and is cropped vertically,
/// otherwise it spans the sensor's height. `film_height_mm` is the height
/// of that rectangle, and the vertical field of view is
/// `fov_y = 2·atan(film_height_mm / (2·focal_length_mm))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    /// Focal length, mm.
    pub focal_length_mm: f32,
    /// Sensor width, mm (default 36).
    pub width_mm: f32,
    /// Sensor height, mm (default 24).
    pub height_mm: f32,
    /// Height of the part of the sensor the film covers, mm.
    pub film_height_mm: f32,
    /// World units per metre (default 1: the scene is in metres).
    pub units_per_meter: f32,
}

impl Sensor {
    /// Height, mm, of the film (`film_w × film_h` pixels) fitted inside a
    /// `width_mm × height_mm` sensor: `min(H, W·h/w)`.
    pub fn fit_height_mm(width_mm: f32, height_mm: f32, film_w: u32, film_h: u32) -> f32 {
        height_mm.min(width_mm * film_h as f32 / film_w as f32)
    }

    /// The sensor whose focal length gives vertical field of view `fov_y`
    /// (radians) for the film fitted into `width_mm × height_mm`.
    pub fn from_fov(
        fov_y: f32,
        width_mm: f32,
        height_mm: f32,
        film_w: u32,
        film_h: u32,
        units_per_meter: f32,
    ) -> Self {
        let film_height_mm = Self::fit_height_mm(width_mm, height_mm, film_w, film_h);
        Self {
            focal_length_mm: film_height_mm / (2.0 * (0.5 * fov_y).tan()),
            width_mm,
            height_mm,
            film_height_mm,
            units_per_meter,
        }
    }

    /// Vertical field of view, radians: `2·atan(film_height / (2f))`.
    pub fn fov_y(&self) -> f32 {
        2.0 * (self.film_height_mm / (2.0 * self.focal_length_mm)).atan()
    }

    /// Millimetres → world units: `mm/1000·units_per_meter`.
    #[inline]
    pub fn mm_to_world(&self, mm: f32) -> f32 {
        mm / 1000.0 * self.units_per_meter
    }

    /// World units → millimetres.
    #[inline]
    pub fn world_to_mm(&self, w: f32) -> f32 {
        w * 1000.0 / self.units_per_meter
    }

    /// Focal length, world units.
    pub fn focal_length(&self) -> f32 {
        self.mm_to_world(self.focal_length_mm)
    }

    /// Aperture radius (world units) of f-number `n`: `f/(2N)`.
    pub fn aperture_radius_for(&self, f_number: f32) -> f32 {
        self.focal_length() / (2.0 * f_number)
    }
}
