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
//!   Lens shift moves the image window on that plane ([`LensOptions::shift`]).
//!
//! Photographic units ([`Sensor`]): a focal length and a sensor in mm, and
//! `units_per_meter` for the scene's scale (`world = mm/1000·units_per_meter`).
//! Focus is *planar*: `focus_distance` is measured along the view axis and
//! every point of the plane `z = focus_distance` is sharp (a real lens's
//! plane of focus), unlike radial focus (a sphere of constant distance from
//! the eye, sharp only at the centre of a wide view). A tilted lens turns
//! that plane about the hinge line (Scheimpflug; [`LensOptions::tilt`]).

pub mod aperture;
pub mod optics;

use crate::camera::aperture::Aperture;
use crate::geometry::Ray;
use glam::{Vec2, Vec3};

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

/// Thin-lens options beyond the aperture shape. `Default` is a plain lens.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensOptions {
    /// Anamorphic squeeze of the aperture: lens x is multiplied by `aspect`
    /// (y unchanged), so the bokeh is `aspect` times as wide as it is tall
    /// (`0.5`: the tall ovals of a 2× anamorphic lens). Default 1.
    pub aspect: f32,
    /// Optical vignetting strength (cat's-eye bokeh), ≥ 0; 0 = off. A second
    /// circular stop of the aperture's radius, displaced toward the image
    /// centre by `cat_eye · ρ` aperture radii, where `ρ` is the film
    /// position's distance from the optical axis relative to the image's
    /// half-diagonal (1 in the corners). Lens points outside it are blocked
    /// (ray weight 0): light is lost toward the frame edges, as in a real
    /// lens, and the bokeh turns into the two stops' intersection.
    pub cat_eye: f32,
    /// Lens tilt, radians: `x` about the camera's horizontal axis (positive
    /// swings the plane of focus so its near part lies below the camera —
    /// a ground plane), `y` about the vertical axis (positive: near part to
    /// the right). See [`Camera::generate_ray`] for the geometry.
    pub tilt: Vec2,
    /// Lens shift, image-plane units (z = 1; positive x right, y up): the
    /// image window moves by this much, the perspective stays.
    pub shift: Vec2,
    /// Radiance factor of every camera ray (the exposure of an image
    /// aperture, see [`crate::camera::aperture::ImageAperture::exposure`]). Default 1.
    pub exposure: f32,
}

impl Default for LensOptions {
    fn default() -> Self {
        Self {
            aspect: 1.0,
            cat_eye: 0.0,
            tilt: Vec2::ZERO,
            shift: Vec2::ZERO,
            exposure: 1.0,
        }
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

/// The lens model.
#[derive(Clone, Debug, PartialEq)]
pub enum Lens {
    /// Every ray starts at the eye: everything is sharp.
    Pinhole,
    /// An ideal thin lens at the eye with planar focus.
    Thin {
        /// Radius of the aperture's circumscribed circle, world units (> 0;
        /// a zero radius is turned into [`Lens::Pinhole`] by [`Camera::new`]).
        aperture_radius: f32,
        /// Distance from the lens to the plane in focus, along the view
        /// axis, world units (> 0).
        focus_distance: f32,
        /// Shape of the aperture.
        aperture: Aperture,
    },
    /// The classic "image-plane" depth of field of the write-up
    /// *Depth Of Field Using Raytracing* (docs/seed-model.md): each ray
    /// starts on a square grid of `aperture_pixels` pixels centred on the
    /// pixel's point of the image plane at distance `image_plane_distance`
    /// in front of the eye, and goes through the focal point
    /// `P = e + (f·d'/d)·v` of the eye ray through the pixel.
    ///
    /// Build it with [`Lens::image_plane`]; [`Camera::new`] fills in the
    /// derived constant `grid_side`. The model equals a thin lens at the
    /// eye with a square aperture of side `grid_side·f/(f − d)` focused at
    /// `f` ([`Camera::equivalent_thin_lens`]).
    ImagePlane {
        /// `d`: distance from the eye to the image plane along the view
        /// axis, world units (> 0; default 1).
        image_plane_distance: f32,
        /// `f`, the write-up's "focal length": view-space z of the focal
        /// plane, world units (> `image_plane_distance`).
        focus_distance: f32,
        /// `m`, the write-up's "aperture size": side of the square grid,
        /// in pixels of the film (≥ 0; 0 is a pinhole whose rays start on
        /// the image plane).
        aperture_pixels: f32,
        /// The write-up's jittered (`true`, default) or uniform (`false`)
        /// grid. Informational here: the sampler pattern
        /// ([`crate::sampling::sampler::SamplerKind::Stratified`] or
        /// [`crate::sampling::sampler::SamplerKind::Uniform`]) chosen by the scene
        /// builder realises it.
        jitter: bool,
        /// Derived by [`Camera::new`]: the grid side on the image plane,
        /// world units, `m·d·2·tan(fov_y/2)/height` (any value passed in
        /// is replaced).
        grid_side: f32,
    },
}

impl Lens {
    /// The image-plane model with image-plane distance `d`, focal-plane
    /// distance `f` (world units, `f > d > 0`), grid side `m` pixels and
    /// jitter flag.
    pub fn image_plane(d: f32, f: f32, m: f32, jitter: bool) -> Self {
        Lens::ImagePlane {
            image_plane_distance: d,
            focus_distance: f,
            aperture_pixels: m,
            jitter,
            grid_side: 0.0,
        }
    }
}

/// A camera with its per-camera constants.
#[derive(Clone, Debug)]
pub struct Camera {
    pub frame: CameraFrame,
    /// Film width, pixels.
    pub width: u32,
    /// Film height, pixels.
    pub height: u32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    pub lens: Lens,
    /// `tan(fov_y/2)`: half-height of the image plane at z = 1.
    tan_half_y: f32,
    /// Image-plane units (at z = 1) per pixel: `2·tan(fov_y/2)/height`.
    plane_per_pixel: f32,
    /// Photographic description (derived from the fov and a full-frame
    /// sensor unless set by [`Camera::with_optics`]).
    pub sensor: Sensor,
    /// Aspect, cat's eye, tilt, shift, exposure.
    pub options: LensOptions,
    /// Tilted plane of focus: `(n.x, n.y)/f` (1/world units) with `n` the
    /// tilted lens axis and `f` the focal length; zero = no tilt.
    tilt_g: Vec2,
    /// `1/half-diagonal` of the image window, image-plane units.
    inv_half_diag: f32,
}

impl Camera {
    /// A camera; a thin lens with `aperture_radius == 0` becomes a pinhole
    /// (bit-identical rays). For [`Lens::ImagePlane`] it computes the grid
    /// side `m·d·2·tan(fov_y/2)/height` (world units).
    pub fn new(frame: CameraFrame, width: u32, height: u32, fov_y_deg: f32, lens: Lens) -> Self {
        let fov_y = fov_y_deg.to_radians();
        let tan_half_y = (fov_y * 0.5).tan();
        let plane_per_pixel = 2.0 * tan_half_y / height as f32;
        let lens = match lens {
            Lens::Thin {
                aperture_radius: 0.0,
                ..
            } => Lens::Pinhole,
            Lens::ImagePlane {
                image_plane_distance,
                focus_distance,
                aperture_pixels,
                jitter,
                ..
            } => Lens::ImagePlane {
                image_plane_distance,
                focus_distance,
                aperture_pixels,
                jitter,
                grid_side: aperture_pixels * image_plane_distance * plane_per_pixel,
            },
            l => l,
        };
        let plane_per_pixel = 2.0 * tan_half_y / height as f32;
        Self {
            frame,
            width,
            height,
            fov_y,
            lens,
            tan_half_y,
            plane_per_pixel,
            sensor: Sensor::from_fov(
                fov_y,
                FULL_FRAME_WIDTH_MM,
                FULL_FRAME_HEIGHT_MM,
                width,
                height,
                1.0,
            ),
            options: LensOptions::default(),
            tilt_g: Vec2::ZERO,
            inv_half_diag: 2.0
                / (plane_per_pixel * ((width as f32).powi(2) + (height as f32).powi(2)).sqrt()),
        }
    }

    /// Sets the photographic description and the lens options (the field
    /// of view stays as given to [`Camera::new`]).
    pub fn with_optics(mut self, sensor: Sensor, options: LensOptions) -> Self {
        self.sensor = sensor;
        self.options = options;
        let t = options.tilt;
        // Tilted lens axis: ẑ turned by tilt.y about y, then tilt.x about x.
        let n = Vec2::new(t.x.cos() * t.y.sin(), -t.x.sin());
        self.tilt_g = if t == Vec2::ZERO {
            Vec2::ZERO
        } else {
            n / sensor.focal_length()
        };
        self
    }

    /// Shift in mm on the sensor → image-plane units: the film's height
    /// `film_height_mm` spans `2·tan(fov_y/2)`.
    pub fn shift_mm_to_plane(&self, shift_mm: Vec2) -> Vec2 {
        shift_mm * (2.0 * self.tan_half_y / self.sensor.film_height_mm)
    }

    /// Hinge line distance `J = f/sin θ` from the lens (world units) for
    /// the current tilt; `None` without tilt.
    pub fn hinge_distance(&self) -> Option<f32> {
        let l = self.tilt_g.length();
        if l == 0.0 { None } else { Some(1.0 / l) }
    }

    /// Sets the focus distance so that the plane of focus passes through
    /// the world point `p` (tilted or not). Errors if `p` is not in front
    /// of the lens or a tilted plane through `p` would not cross the view
    /// axis in front of the lens. No effect on a pinhole.
    pub fn focus_through(&mut self, p: Vec3) -> Result<f32, String> {
        let x = self.frame.to_camera_point(p);
        if x.z <= 0.0 {
            return Err(format!(
                "the point {p} is not in front of the camera (depth {})",
                x.z
            ));
        }
        // Plane of focus: g·X = 1 with g = (tilt_g, 1/s).
        let inv_s = (1.0 - self.tilt_g.dot(x.truncate())) / x.z;
        if inv_s.is_nan() || inv_s <= 0.0 || !(1.0 / inv_s).is_finite() {
            return Err(format!(
                "with this tilt no plane of focus through {p} crosses the view axis in front of the lens"
            ));
        }
        let s = 1.0 / inv_s;
        if let Lens::Thin { focus_distance, .. } = &mut self.lens {
            *focus_distance = s;
        }
        Ok(s)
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
        Vec3::new(
            (film.x - 0.5 * self.width as f32) * self.plane_per_pixel + self.options.shift.x,
            (0.5 * self.height as f32 - film.y) * self.plane_per_pixel + self.options.shift.y,
            1.0,
        )
    }

    /// The film position a camera-space point projects to through the lens
    /// centre (`None` behind the eye).
    pub fn camera_to_film(&self, p: Vec3) -> Option<Vec2> {
        if p.z <= 0.0 {
            return None;
        }
        let x = p.x / p.z - self.options.shift.x;
        let y = p.y / p.z - self.options.shift.y;
        Some(Vec2::new(
            x / self.plane_per_pixel + 0.5 * self.width as f32,
            0.5 * self.height as f32 - y / self.plane_per_pixel,
        ))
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
    /// Thin lens: the lens point is `L = aperture_radius·(aspect·a.x, a.y)`
    /// (z = 0) for the aperture point `a = aperture(u)`; the ray goes from
    /// `L` through the point `P` where the chief ray (through the lens
    /// centre and the image-plane point `q`, z = 1) meets the plane of
    /// focus, so every lens point sees `P` at the same film position.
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
    /// ([`Aperture::sample_weighted`]), and 0 where the cat's-eye stop
    /// blocks the lens point. A pinhole's weight is always 1.
    #[inline]
    pub fn generate_ray_weighted(&self, film: Vec2, u: Vec2) -> (Ray, Vec3) {
        let q = self.film_to_plane(film);
        match &self.lens {
            Lens::Pinhole => (
                Ray {
                    o: self.frame.position,
                    d: self.frame.to_world_dir(q).normalize(),
                },
                Vec3::ONE,
            ),
            Lens::Thin {
                aperture_radius,
                focus_distance,
                aperture,
            } => {
                let (a, mut weight) = aperture.sample_weighted(u);
                let o = &self.options;
                let a = Vec2::new(a.x * o.aspect, a.y);
                if o.exposure != 1.0 {
                    weight *= o.exposure;
                }
                if o.cat_eye > 0.0 {
                    // The second stop's centre, unit lens radii.
                    let c2 = -o.cat_eye * self.inv_half_diag * q.truncate();
                    if (a - c2).length_squared() > 1.0 {
                        weight = Vec3::ZERO;
                    }
                }
                let l = a * *aperture_radius;
                let lens_point = Vec3::new(l.x, l.y, 0.0);
                let d = if self.tilt_g == Vec2::ZERO {
                    q * *focus_distance - lens_point
                } else {
                    let gq = self.tilt_g.dot(q.truncate()) + q.z / *focus_distance;
                    if gq > 1e-12 { q / gq - lens_point } else { q }
                };
                (
                    Ray {
                        o: self.frame.to_world_point(lens_point),
                        d: self.frame.to_world_dir(d).normalize(),
                    },
                    weight,
                )
            }
            Lens::ImagePlane { .. } => (self.image_plane_ray(film, u), Vec3::ONE),
        }
    }

    /// Lens light sampling ([`crate::render::integrator::connect_lens`]): the
    /// focal point of film position `film`, world space, the point `P`
    /// that the ray from every lens point passes through (see
    /// [`Camera::generate_ray_weighted`]). `None` without a thin-lens
    /// aperture at the eye (pinhole, image-plane model) and where a tilted
    /// plane of focus is at infinity for this film position.
    pub fn lens_focal_point(&self, film: Vec2) -> Option<Vec3> {
        let Lens::Thin { focus_distance, .. } = &self.lens else {
            return None;
        };
        let q = self.film_to_plane(film);
        let p = if self.tilt_g == Vec2::ZERO {
            q * *focus_distance
        } else {
            let gq = self.tilt_g.dot(q.truncate()) + q.z / *focus_distance;
            if gq > 1e-12 {
                q / gq
            } else {
                return None;
            }
        };
        Some(self.frame.to_world_point(p))
    }

    /// Radius of the circle around the lens centre that holds the whole
    /// aperture, world units: `aperture_radius·max(aspect, 1)·`
    /// [`Aperture::max_radius`] for a thin lens, 0 otherwise.
    pub fn lens_reach(&self) -> f32 {
        match &self.lens {
            Lens::Thin {
                aperture_radius,
                aperture,
                ..
            } => aperture_radius * self.options.aspect.max(1.0) * aperture.max_radius(),
            _ => 0.0,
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
        let Lens::Thin {
            aperture_radius,
            aperture,
            ..
        } = &self.lens
        else {
            return None;
        };
        let o = &self.options;
        // Unit lens radii, after the anamorphic squeeze (as in
        // `generate_ray_weighted`), then the aperture's own coordinates.
        let a = l / *aperture_radius;
        let (pdf, mut weight) = aperture.pdf_weight(Vec2::new(a.x / o.aspect, a.y))?;
        if o.exposure != 1.0 {
            weight *= o.exposure;
        }
        if o.cat_eye > 0.0 {
            let c2 = -o.cat_eye * self.inv_half_diag * self.film_to_plane(film).truncate();
            if (a - c2).length_squared() > 1.0 {
                weight = Vec3::ZERO;
            }
        }
        Some((pdf / (aperture_radius * aperture_radius * o.aspect), weight))
    }

    /// The image-plane model's ray, built literally as the write-up does
    /// (camera space, eye `e` at the origin, image plane at `z = d`):
    ///
    /// 1. the pixel's point on the image plane `p = d·q` (`q` the point at
    ///    z = 1), its distance `d' = |p|` and unit direction `v = p/d'`;
    /// 2. the focal point `P = e + (f·d'/d)·v` ([`Camera::image_plane_focal_point`]);
    /// 3. the grid point `g = p + δ`, with the grid offset
    ///    `δ = (u − ½)·m` pixels of the image plane (x right, y *up*, like
    ///    lens coordinates), one pixel being `d·2·tan(fov_y/2)/height`
    ///    world units;
    /// 4. the ray starts at `g` (on the image plane, not at the eye) and
    ///    goes through `P`.
    #[inline]
    fn image_plane_ray(&self, film: Vec2, u: Vec2) -> Ray {
        let Lens::ImagePlane {
            image_plane_distance: d,
            grid_side,
            ..
        } = self.lens
        else {
            unreachable!("image_plane_ray on another lens model")
        };
        let p = self.film_to_plane(film) * d;
        let focal = self.image_plane_focal_point(film);
        let delta = (u - Vec2::splat(0.5)) * grid_side;
        let g = p + Vec3::new(delta.x, delta.y, 0.0);
        Ray {
            o: self.frame.to_world_point(g),
            d: self.frame.to_world_dir(focal - g).normalize(),
        }
    }

    /// Image-plane model: the focal point of a film position in camera
    /// space, by the write-up's similar triangles `P = e + (f·d'/d)·v`
    /// (`e` the eye at the origin, `v` the unit direction and `d'` the
    /// distance from the eye to the pixel's point on the image plane at
    /// `z = d`, `f` the focal-plane distance). `P.z = f`.
    ///
    /// For the other models: the point seen through the lens centre on the
    /// plane of focus (z = 1 for a pinhole).
    pub fn image_plane_focal_point(&self, film: Vec2) -> Vec3 {
        let q = self.film_to_plane(film);
        match self.lens {
            Lens::ImagePlane {
                image_plane_distance: d,
                focus_distance: f,
                ..
            } => {
                let p = q * d;
                let d_prime = p.length();
                let v = p / d_prime;
                v * (f * d_prime / d)
            }
            Lens::Thin { focus_distance, .. } => q * focus_distance,
            Lens::Pinhole => q,
        }
    }

    /// The thin lens the image-plane model equals: a ray from grid offset
    /// `δ` through `P` crosses the eye plane (z = 0) at `δ·f/(f − d)`,
    /// whatever the pixel, so the model is a thin lens at the eye with a
    /// square aperture of side `S = grid_side·f/(f − d)` (circumradius
    /// `S/√2`) focused at `f`; lens sample `u` maps to the same ray in
    /// both. `None` for the other models.
    pub fn equivalent_thin_lens(&self) -> Option<Lens> {
        match self.lens {
            Lens::ImagePlane {
                image_plane_distance: d,
                focus_distance: f,
                grid_side,
                ..
            } => Some(Lens::Thin {
                aperture_radius: grid_side * f / (f - d) * std::f32::consts::FRAC_1_SQRT_2,
                focus_distance: f,
                aperture: Aperture::Square,
            }),
            _ => None,
        }
    }

    /// Image-plane model: the side, in pixels, of the square blur of a
    /// point at view depth `z` (world units):
    ///
    /// `c(z) = m·d·|z − f| / (z·(f − d))`
    ///
    /// (from the equivalent thin lens: `S·|z − f|/z` on the focal plane,
    /// one pixel there being `f·2·tan(fov_y/2)/height`, and
    /// `S = m·d·2·tan(fov_y/2)/height·f/(f − d)`). Independent of fov and
    /// resolution: `c(d) = m`, `c(∞) = m·d/(f − d)`. Signed like
    /// [`Camera::coc_pixels`] (negative for `z < f`). `None` for the
    /// other models.
    pub fn image_plane_blur_pixels(&self, z: f32) -> Option<f32> {
        match self.lens {
            Lens::ImagePlane {
                image_plane_distance: d,
                focus_distance: f,
                aperture_pixels: m,
                ..
            } => Some(m * d * (z - f) / (z * (f - d))),
            _ => None,
        }
    }

    /// `tan(fov_y/2)`: half-height of the image plane at z = 1.
    pub fn tan_half_fov_y(&self) -> f32 {
        self.tan_half_y
    }

    /// Lens and camera parameters as `dofray:*` key–value text, for the EXR
    /// header and PNG text chunks.
    pub fn metadata(&self) -> Vec<(String, String)> {
        let mut m = vec![
            (
                "dofray:camera_position".into(),
                fmt_vec(self.frame.position),
            ),
            ("dofray:camera_forward".into(), fmt_vec(self.frame.forward)),
            ("dofray:camera_up".into(), fmt_vec(self.frame.up)),
            (
                "dofray:fov_y_deg".into(),
                format!("{}", self.fov_y.to_degrees()),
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
        let o = &self.options;
        if o.shift != Vec2::ZERO {
            m.push((
                "dofray:shift_plane".into(),
                format!("{} {}", o.shift.x, o.shift.y),
            ));
        }
        match &self.lens {
            Lens::Pinhole => m.push(("dofray:lens_model".into(), "pinhole".into())),
            Lens::Thin {
                aperture_radius,
                focus_distance,
                aperture,
            } => {
                m.push(("dofray:lens_model".into(), "thin".into()));
                m.push((
                    "dofray:aperture_radius".into(),
                    format!("{aperture_radius}"),
                ));
                m.push(("dofray:focus_distance".into(), format!("{focus_distance}")));
                m.push(("dofray:aperture_shape".into(), aperture.describe()));
                let n = self.sensor.focal_length() / (2.0 * aperture_radius);
                m.push(("dofray:f_number".into(), format!("{n}")));
                if o.aspect != 1.0 {
                    m.push(("dofray:aperture_aspect".into(), format!("{}", o.aspect)));
                }
                if o.cat_eye != 0.0 {
                    m.push(("dofray:cat_eye".into(), format!("{}", o.cat_eye)));
                }
                if o.tilt != Vec2::ZERO {
                    m.push((
                        "dofray:tilt_deg".into(),
                        format!("{} {}", o.tilt.x.to_degrees(), o.tilt.y.to_degrees()),
                    ));
                }
            }
            Lens::ImagePlane {
                image_plane_distance,
                focus_distance,
                aperture_pixels,
                jitter,
                grid_side,
            } => {
                let f = *focus_distance;
                let d = *image_plane_distance;
                m.push(("dofray:lens_model".into(), "image-plane".into()));
                m.push(("dofray:image_plane_distance".into(), format!("{d}")));
                m.push(("dofray:focus_distance".into(), format!("{f}")));
                m.push((
                    "dofray:aperture_pixels".into(),
                    format!("{aperture_pixels}"),
                ));
                m.push(("dofray:jitter".into(), format!("{jitter}")));
                m.push(("dofray:grid_side".into(), format!("{grid_side}")));
                m.push((
                    "dofray:equivalent_thin_lens".into(),
                    format!(
                        "square aperture of side {} focused at {f}",
                        grid_side * f / (f - d)
                    ),
                ));
            }
        }
        m
    }

    /// Pixel size on the plane at depth `z` (world units per pixel).
    pub fn pixel_footprint(&self, z: f32) -> f32 {
        self.plane_per_pixel * z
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
            Lens::Pinhole => 0.0,
            Lens::ImagePlane { .. } => {
                let side = self.image_plane_blur_pixels(z).unwrap_or(0.0);
                side * std::f32::consts::SQRT_2
            }
            Lens::Thin {
                aperture_radius,
                focus_distance,
                ..
            } => {
                2.0 * aperture_radius * (z - focus_distance)
                    / z
                    / self.pixel_footprint(*focus_distance)
            }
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
        let Lens::Thin {
            aperture_radius,
            focus_distance,
            ..
        } = &self.lens
        else {
            return self.coc_pixels(p.z);
        };
        if self.tilt_g == Vec2::ZERO || !p.is_finite() || p.z <= 0.0 {
            return self.coc_pixels(p.z);
        }
        let g = Vec3::new(self.tilt_g.x, self.tilt_g.y, 1.0 / *focus_distance);
        // Film position (z = 1 plane units) where the ray from rim point
        // `l` through `p` is recorded: through the tilted plane where the
        // film position meets it, or, where it is focused at infinity
        // (g·q ≤ 0, rays parallel to q), along `p − l` itself.
        let image = |a: f32| -> Option<Vec2> {
            let l = Vec3::new(a.cos(), a.sin(), 0.0) * *aperture_radius;
            let gd = g.dot(p - l);
            if gd.abs() > 1e-12 {
                let t = (1.0 - g.dot(l)) / gd;
                let pp = l + t * (p - l);
                if t > 0.0 && pp.z > 0.0 {
                    let q = pp / pp.z;
                    if g.dot(q) > 1e-12 {
                        return Some(q.truncate());
                    }
                }
            }
            let v = p - l;
            let q = v / v.z;
            (v.z > 0.0 && g.dot(q) <= 1e-12).then(|| q.truncate())
        };
        const N: usize = 64;
        let pts: [Option<Vec2>; N] =
            std::array::from_fn(|k| image(std::f32::consts::TAU * k as f32 / N as f32));
        // The blur's diameter: the largest distance between rim images.
        let mut d = 0.0f32;
        for (i, a) in pts.iter().enumerate() {
            for b in &pts[i + 1..] {
                if let (Some(a), Some(b)) = (a, b) {
                    d = d.max((*a - *b).length());
                }
            }
        }
        let px = d / self.plane_per_pixel;
        if g.dot(p) < 1.0 { -px } else { px }
    }
}

fn fmt_vec(v: Vec3) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> CameraFrame {
        CameraFrame::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 1.5, -4.0), Vec3::Y).unwrap()
    }

    fn thin(aperture: Aperture) -> Camera {
        Camera::new(
            frame(),
            320,
            200,
            40.0,
            Lens::Thin {
                aperture_radius: 0.25,
                focus_distance: 5.0,
                aperture,
            },
        )
    }

    #[test]
    fn zero_aperture_is_exactly_pinhole() {
        let pin = Camera::new(frame(), 64, 48, 50.0, Lens::Pinhole);
        let zero = Camera::new(
            frame(),
            64,
            48,
            50.0,
            Lens::Thin {
                aperture_radius: 0.0,
                focus_distance: 3.0,
                aperture: Aperture::Circle,
            },
        );
        for (x, y, u) in [(0.5, 0.5, 0.1), (63.9, 10.2, 0.7), (31.0, 47.5, 0.99)] {
            let f = Vec2::new(x, y);
            let uv = Vec2::new(u, 1.0 - u);
            assert_eq!(pin.generate_ray(f, uv), zero.generate_ray(f, uv));
        }
    }

    #[test]
    fn focus_plane_points_are_sharp_for_every_lens_sample() {
        for ap in [
            Aperture::Circle,
            Aperture::Square,
            Aperture::Polygon {
                blades: 6,
                rotation: 0.4,
            },
        ] {
            let cam = thin(ap);
            for film in [
                Vec2::new(10.3, 20.7),
                Vec2::new(160.0, 100.0),
                Vec2::new(319.0, 199.0),
            ] {
                // The point on the focus plane seen through the lens centre.
                let q = cam.film_to_plane(film) * 5.0;
                let target = cam.frame.to_world_point(q);
                for i in 0..16 {
                    let u = Vec2::new((i % 4) as f32 / 4.0 + 0.1, (i / 4) as f32 / 4.0 + 0.2);
                    let ray = cam.generate_ray(film, u);
                    // Intersect the ray with the focus plane.
                    let t = (5.0 - cam.depth(ray.o)) / ray.d.dot(cam.frame.forward);
                    let p = ray.at(t);
                    assert!((p - target).length() < 1e-4, "{p} vs {target}");
                    assert!((cam.world_to_film(p).unwrap() - film).length() < 1e-3);
                }
            }
        }
    }

    #[test]
    fn lens_points_lie_on_lens_plane_within_radius() {
        let cam = thin(Aperture::Circle);
        for i in 0..100 {
            let u = Vec2::new((i % 10) as f32 / 10.0, (i / 10) as f32 / 10.0);
            let r = cam.generate_ray(Vec2::new(100.0, 50.0), u);
            let local = cam.frame.to_camera_point(r.o);
            assert!(local.z.abs() < 1e-5);
            assert!(local.truncate().length() <= 0.25 + 1e-5);
        }
    }

    #[test]
    fn coc_formula_matches_ray_geometry() {
        // Trace the two extreme lens rays through the centre pixel toward
        // the focus plane and measure their separation at depth z, in pixels
        // of that depth's footprint... equivalently project a point at depth
        // z through the two lens edges onto the focus plane.
        let cam = thin(Aperture::Circle);
        for z in [2.0f32, 4.0, 8.0, 20.0] {
            let a = 0.25;
            let f = 5.0;
            // Point on axis at depth z, lens edge at x = ±a: the ray from the
            // edge through the point hits the focus plane at x = ±a(1 − f/z).
            let spread = 2.0 * a * (1.0 - f / z).abs();
            let px = spread / cam.pixel_footprint(f);
            assert!((cam.coc_pixels(z).abs() - px).abs() < 1e-3 * px.max(1.0));
            assert_eq!(cam.coc_pixels(z) < 0.0, z < f);
        }
    }

    fn photographic(options: LensOptions, focus: f32) -> Camera {
        let sensor = Sensor {
            focal_length_mm: 50.0,
            width_mm: 36.0,
            height_mm: 24.0,
            film_height_mm: 24.0,
            units_per_meter: 1.0,
        };
        Camera::new(
            frame(),
            300,
            200,
            sensor.fov_y().to_degrees(),
            Lens::Thin {
                aperture_radius: sensor.aperture_radius_for(1.4),
                focus_distance: focus,
                aperture: Aperture::Circle,
            },
        )
        .with_optics(sensor, options)
    }

    /// Film position and the spread of the lens rays at a world point: all
    /// rays through the point's film position must meet it.
    fn max_miss(cam: &Camera, p: Vec3) -> f32 {
        let film = cam.world_to_film(p).unwrap();
        let mut worst = 0.0f32;
        for i in 0..25 {
            let u = Vec2::new((i % 5) as f32 / 5.0 + 0.1, (i / 5) as f32 / 5.0 + 0.1);
            let r = cam.generate_ray(film, u);
            // Distance from p to the ray.
            let v = p - r.o;
            worst = worst.max((v - r.d * v.dot(r.d)).length());
        }
        worst
    }

    #[test]
    fn tilted_plane_of_focus_is_sharp_and_passes_the_hinge_line() {
        let tilt = Vec2::new(8f32.to_radians(), -5f32.to_radians());
        let opts = LensOptions {
            tilt,
            ..Default::default()
        };
        let s = 2.0;
        let cam = photographic(opts, s);
        // The plane g·X = 1 with g = (n.x/f, n.y/f, 1/s), camera space.
        let f = cam.sensor.focal_length();
        let n = Vec2::new(tilt.x.cos() * tilt.y.sin(), -tilt.x.sin());
        let g = Vec3::new(n.x / f, n.y / f, 1.0 / s);
        assert!((cam.hinge_distance().unwrap() - f / n.length()).abs() < 1e-5);
        // Points of that plane seen across the frame are sharp; points off
        // it are not.
        for (fx, fy) in [(20.0, 20.0), (150.0, 100.0), (280.0, 180.0), (40.0, 170.0)] {
            let q = cam.film_to_plane(Vec2::new(fx, fy));
            let x = q / g.dot(q);
            let p = cam.frame.to_world_point(x);
            assert!(
                max_miss(&cam, p) < 1e-5 * x.z,
                "miss {} at {x}",
                max_miss(&cam, p)
            );
            let off = cam.frame.to_world_point(x * 1.2);
            assert!(max_miss(&cam, off) > 1e-3);
        }
        // The hinge line (z = 0, n·X = f) lies in the plane.
        let hinge = Vec3::new(0.0, f / n.y, 0.0) + Vec3::new(-n.y, n.x, 0.0) * 0.3;
        assert!((g.dot(hinge) - 1.0).abs() < 1e-4);
        // focus_through puts a chosen point on the tilted plane.
        let mut c2 = cam.clone();
        let target = cam.frame.to_world_point(Vec3::new(0.3, -0.2, 3.0));
        c2.focus_through(target).unwrap();
        assert!(max_miss(&c2, target) < 1e-5);
    }

    #[test]
    fn tilted_coc_is_zero_on_the_plane_of_focus_and_signed_off_it() {
        let tilt = Vec2::new(6f32.to_radians(), 3f32.to_radians());
        let s = 2.0;
        let cam = photographic(
            LensOptions {
                tilt,
                ..Default::default()
            },
            s,
        );
        let f = cam.sensor.focal_length();
        let n = Vec2::new(tilt.x.cos() * tilt.y.sin(), -tilt.x.sin());
        let g = Vec3::new(n.x / f, n.y / f, 1.0 / s);
        let Lens::Thin {
            aperture_radius, ..
        } = cam.lens
        else {
            unreachable!()
        };
        let mut tested = 0;
        for (fx, fy) in [
            (20.0, 20.0),
            (150.0, 100.0),
            (280.0, 180.0),
            (280.0, 20.0),
            (20.0, 180.0),
        ] {
            let q = cam.film_to_plane(Vec2::new(fx, fy));
            // Where the chief ray never meets the tilted plane (g·q ≤ 0)
            // that film position is focused at infinity: skip it.
            if g.dot(q) <= 0.05 {
                continue;
            }
            tested += 1;
            let on = q / g.dot(q);
            assert!(
                cam.coc_pixels_at(on).abs() < 1e-2,
                "{} at {on}",
                cam.coc_pixels_at(on)
            );
            for (scale, sign) in [(1.3f32, 1.0f32), (0.7, -1.0)] {
                let p = on * scale;
                let c = cam.coc_pixels_at(p);
                assert!(c * sign > 0.5, "{c} at {p}");
                // The film position the formula gives for a rim point is
                // where that lens point's ray through the focal point of
                // the film position passes through `p`.
                let l = Vec3::new(aperture_radius, 0.0, 0.0);
                let t = (1.0 - g.dot(l)) / g.dot(p - l);
                let pp = l + t * (p - l);
                let film_q = pp / pp.z;
                let focal = film_q / g.dot(film_q);
                let (v, w) = (focal - l, p - l);
                assert!(v.cross(w).length() < 1e-4 * v.length() * w.length());
            }
        }
        assert!(tested >= 3, "{tested}");
        // Where a film position is focused at infinity (g·q ≤ 0) the rays
        // are parallel: a point at depth z there blurs over 2A/z plane
        // units, in front of the (infinitely far) focus.
        let q = (0..300)
            .flat_map(|x| (0..200).map(move |y| (x, y)))
            .map(|(x, y)| cam.film_to_plane(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)))
            .find(|q| g.dot(*q) < -0.05)
            .expect("a film position focused at infinity");
        let p = q * 3.0;
        let want = 2.0 * aperture_radius / p.z / cam.plane_per_pixel;
        let got = cam.coc_pixels_at(p);
        assert!((got + want).abs() < 0.01 * want, "{got} vs -{want}");
        // Untilted: the depth formula.
        let plain = photographic(LensOptions::default(), s);
        for z in [0.5f32, 1.5, 2.0, 5.0] {
            let p = Vec3::new(0.1, -0.2, z);
            assert!((plain.coc_pixels_at(p) - plain.coc_pixels(z)).abs() < 1e-4);
        }
    }

    #[test]
    fn shift_moves_the_image_window_not_the_perspective() {
        let plain = photographic(LensOptions::default(), 3.0);
        let shift = plain.shift_mm_to_plane(Vec2::new(0.0, 6.0));
        // 6 mm on a 24 mm-high film = a quarter of the image height.
        assert!((shift.y / (2.0 * plain.tan_half_fov_y()) - 0.25).abs() < 1e-6);
        let shifted = photographic(
            LensOptions {
                shift,
                ..Default::default()
            },
            3.0,
        );
        let p = plain.frame.to_world_point(Vec3::new(0.1, 0.2, 3.0));
        let a = plain.world_to_film(p).unwrap();
        let b = shifted.world_to_film(p).unwrap();
        // The image moves down on the film by a quarter of its height (the
        // lens rises), every point by the same amount: no keystoning.
        assert!((b - a - Vec2::new(0.0, 50.0)).length() < 1e-3, "{a} {b}");
        let p2 = plain.frame.to_world_point(Vec3::new(-0.4, -0.1, 6.0));
        assert!(
            (shifted.world_to_film(p2).unwrap()
                - plain.world_to_film(p2).unwrap()
                - Vec2::new(0.0, 50.0))
            .length()
                < 1e-3
        );
        // And rays still focus on the focus plane.
        assert!(max_miss(&shifted, p) < 1e-5);
    }

    #[test]
    fn cat_eye_blocks_lens_points_toward_the_edges_only() {
        let cam = photographic(
            LensOptions {
                cat_eye: 0.8,
                ..Default::default()
            },
            3.0,
        );
        let open = |film: Vec2| {
            let n = 64;
            (0..n * n)
                .filter(|i| {
                    let u = Vec2::new(
                        ((i % n) as f32 + 0.5) / n as f32,
                        ((i / n) as f32 + 0.5) / n as f32,
                    );
                    cam.generate_ray_weighted(film, u).1 != Vec3::ZERO
                })
                .count() as f32
                / (n * n) as f32
        };
        assert_eq!(open(Vec2::new(150.0, 100.0)), 1.0);
        // In the corner the second stop is displaced by 0.8 radii: the open
        // fraction is the lens-shaped overlap of two unit disks at distance
        // d = 0.8, 2(acos(d/2) − (d/2)√(1−d²/4))/π.
        let d: f32 = 0.8;
        let expected =
            2.0 * ((d / 2.0).acos() - d / 2.0 * (1.0 - d * d / 4.0).sqrt()) / std::f32::consts::PI;
        let corner = open(Vec2::new(0.0, 0.0));
        assert!((corner - expected).abs() < 0.01, "{corner} vs {expected}");
    }

    #[test]
    fn anamorphic_aspect_scales_lens_x() {
        let cam = photographic(
            LensOptions {
                aspect: 0.5,
                ..Default::default()
            },
            3.0,
        );
        let Lens::Thin {
            aperture_radius, ..
        } = cam.lens
        else {
            panic!()
        };
        let (mut mx, mut my) = (0.0f32, 0.0f32);
        for i in 0..400 {
            let u = Vec2::new(
                (i % 20) as f32 / 20.0 + 0.025,
                (i / 20) as f32 / 20.0 + 0.025,
            );
            let l = cam
                .frame
                .to_camera_point(cam.generate_ray(Vec2::new(10.0, 10.0), u).o);
            mx = mx.max(l.x.abs());
            my = my.max(l.y.abs());
        }
        assert!(
            (mx / my - 0.5).abs() < 0.02 && my <= aperture_radius * 1.0001,
            "{mx} {my}"
        );
    }

    fn image_plane(d: f32, f: f32, m: f32) -> Camera {
        Camera::new(frame(), 400, 300, 55.0, Lens::image_plane(d, f, m, true))
    }

    /// Film positions spread over the whole film, corners included.
    fn films() -> Vec<Vec2> {
        let mut v = Vec::new();
        for i in 0..=4 {
            for j in 0..=4 {
                v.push(Vec2::new(400.0 * i as f32 / 4.0, 300.0 * j as f32 / 4.0));
            }
        }
        v.push(Vec2::new(123.4, 56.7));
        v
    }

    /// Lens samples on a 9×9 grid including the square's edges.
    fn lens_samples() -> Vec<Vec2> {
        let mut v = Vec::new();
        for i in 0..9 {
            for j in 0..9 {
                v.push(Vec2::new(i as f32 / 8.0, j as f32 / 8.0).min(Vec2::splat(0.999_999)));
            }
        }
        v
    }

    #[test]
    fn image_plane_focal_point_is_the_eye_ray_hitting_the_focal_plane() {
        for (d, f) in [(1.0, 2.0), (1.0, 5.0), (0.5, 3.0), (2.0, 2.5)] {
            let cam = image_plane(d, f, 64.0);
            for film in films() {
                // Direct ray–plane intersection: the eye ray through the
                // pixel's point on the image plane z = d, with the plane z = f.
                let pixel_point = cam.film_to_plane(film) * d;
                let dir = pixel_point.normalize();
                let t = f / dir.z;
                let direct = dir * t;
                let p = cam.image_plane_focal_point(film);
                assert!((p - direct).length() < 1e-5 * f, "{film}: {p} vs {direct}");
                assert!((p.z - f).abs() < 1e-5 * f);
                // And in world space, the focal point is at depth f.
                assert!((cam.depth(cam.frame.to_world_point(p)) - f).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn image_plane_rays_start_on_the_grid_and_focal_points_are_sharp() {
        let (d, f, m) = (1.0, 2.0, 64.0);
        let cam = image_plane(d, f, m);
        let pixel = cam.pixel_footprint(d);
        for film in films() {
            let pixel_point = cam.film_to_plane(film) * d;
            let target = cam.frame.to_world_point(cam.image_plane_focal_point(film));
            for u in lens_samples() {
                let ray = cam.generate_ray(film, u);
                // The origin is on the image plane, inside the m-pixel square.
                let o = cam.frame.to_camera_point(ray.o);
                assert!((o.z - d).abs() < 1e-5, "origin not on the image plane: {o}");
                let off = (o - pixel_point).truncate() / pixel;
                assert!(off.abs().max_element() <= 0.5 * m + 1e-2, "{off}");
                assert!(
                    (off - (u - Vec2::splat(0.5)) * m).length() < 1e-2,
                    "{off} for u = {u}"
                );
                // Every ray goes through the focal point, which projects
                // back into the same film position (sharp).
                let t = (f - cam.depth(ray.o)) / ray.d.dot(cam.frame.forward);
                let p = ray.at(t);
                assert!((p - target).length() < 1e-4, "{p} vs {target}");
                assert!((cam.world_to_film(p).unwrap() - film).length() < 1e-2);
            }
        }
    }

    #[test]
    fn image_plane_equals_the_equivalent_square_thin_lens() {
        for (d, f, m) in [
            (1.0f32, 2.0f32, 64.0f32),
            (1.0, 5.0, 128.0),
            (0.7, 1.9, 10.0),
        ] {
            let cam = image_plane(d, f, m);
            let thin_lens = cam.equivalent_thin_lens().unwrap();
            let Lens::Thin {
                aperture_radius, ..
            } = thin_lens
            else {
                unreachable!()
            };
            let side = m * cam.pixel_footprint(d) * f / (f - d);
            assert!((aperture_radius * std::f32::consts::SQRT_2 - side).abs() < 1e-6 * side);
            let thin = Camera::new(
                cam.frame,
                cam.width,
                cam.height,
                cam.fov_y.to_degrees(),
                thin_lens,
            );
            for film in films() {
                let pixel_point = cam.film_to_plane(film) * d;
                for u in lens_samples() {
                    let a = cam.generate_ray(film, u);
                    let b = thin.generate_ray(film, u);
                    // Same direction.
                    assert!((a.d - b.d).length() < 1e-5, "{} vs {}", a.d, b.d);
                    // The image-plane ray, extended back to the eye plane,
                    // starts where the thin-lens ray starts...
                    let t = -cam.depth(a.o) / a.d.dot(cam.frame.forward);
                    let on_eye_plane = a.at(t);
                    assert!(
                        (on_eye_plane - b.o).length() < 1e-5,
                        "{on_eye_plane} vs {}",
                        b.o
                    );
                    // ...which is the grid offset δ scaled by f/(f − d).
                    let delta = (cam.frame.to_camera_point(a.o) - pixel_point).truncate();
                    let lens_point = cam.frame.to_camera_point(b.o).truncate();
                    assert!((lens_point - delta * f / (f - d)).length() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn image_plane_blur_formula_matches_ray_geometry() {
        let (d, f, m) = (1.0, 2.0, 64.0);
        let cam = image_plane(d, f, m);
        for z in [1.2f32, 1.5, 3.0, 8.0, 100.0] {
            // An on-axis point at depth z; for the leftmost and rightmost
            // lens samples find the film x whose ray passes through it (the
            // crossing at depth z is affine in film x).
            let target = Vec3::new(0.0, 0.0, z);
            let film_x = |ux: f32| {
                let cross = |x: f32| {
                    let r = cam.generate_ray(Vec2::new(x, 150.0), Vec2::new(ux, 0.5));
                    let t = (z - cam.depth(r.o)) / r.d.dot(cam.frame.forward);
                    cam.frame.to_camera_point(r.at(t)).x
                };
                let (x0, x1) = (100.0, 300.0);
                let (c0, c1) = (cross(x0), cross(x1));
                x0 + (target.x - c0) * (x1 - x0) / (c1 - c0)
            };
            let width = (film_x(1.0) - film_x(0.0)).abs();
            let formula = cam.image_plane_blur_pixels(z).unwrap();
            assert!(
                (width - formula.abs()).abs() < 1e-3 * width.max(1.0),
                "z = {z}: {width} vs {formula}"
            );
            assert_eq!(formula < 0.0, z < f);
            // Limits stated in the docs: c(d) = m, c(∞) = m·d/(f − d).
            assert!((cam.image_plane_blur_pixels(d).unwrap().abs() - m).abs() < 1e-3);
            // coc_pixels reports the square's circumscribed circle.
            assert!(
                (cam.coc_pixels(z) - std::f32::consts::SQRT_2 * formula).abs()
                    < 1e-3 * width.max(1.0)
            );
        }
        assert!((cam.image_plane_blur_pixels(1e9).unwrap() - m * d / (f - d)).abs() < 1e-2);
    }

    #[test]
    fn image_plane_with_zero_grid_is_a_pinhole_from_the_image_plane() {
        let cam = image_plane(1.0, 3.0, 0.0);
        let pin = Camera::new(cam.frame, 400, 300, 55.0, Lens::Pinhole);
        for film in films() {
            let a = cam.generate_ray(film, Vec2::new(0.1, 0.9));
            let b = pin.generate_ray(film, Vec2::ZERO);
            assert!((a.d - b.d).length() < 1e-5);
        }
    }
}
