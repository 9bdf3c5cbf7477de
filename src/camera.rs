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

use crate::geometry::Ray;
use crate::lens::Aperture;
use glam::{Vec2, Vec3};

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
        /// ([`crate::sampler::SamplerKind::Stratified`] or
        /// [`crate::sampler::SamplerKind::Uniform`]) chosen by the scene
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
        Self {
            frame,
            width,
            height,
            fov_y,
            lens,
            tan_half_y,
            plane_per_pixel,
        }
    }

    /// Image-plane point (camera space, z = 1) of a film position.
    #[inline]
    pub fn film_to_plane(&self, film: Vec2) -> Vec3 {
        Vec3::new(
            (film.x - 0.5 * self.width as f32) * self.plane_per_pixel,
            (0.5 * self.height as f32 - film.y) * self.plane_per_pixel,
            1.0,
        )
    }

    /// The film position a camera-space point projects to through the lens
    /// centre (`None` behind the eye).
    pub fn camera_to_film(&self, p: Vec3) -> Option<Vec2> {
        if p.z <= 0.0 {
            return None;
        }
        let x = p.x / p.z;
        let y = p.y / p.z;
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

    /// The primary ray for a film position and a lens sample `u` ∈ [0,1)².
    ///
    /// Thin lens: the ray through the lens centre meets the plane of focus
    /// `z = focus_distance` at `P = q·focus_distance` (`q` the image-plane
    /// point, z = 1); the ray starts at the lens point
    /// `L = aperture_radius·aperture(u)` (z = 0) and goes through `P`.
    #[inline]
    pub fn generate_ray(&self, film: Vec2, u: Vec2) -> Ray {
        let q = self.film_to_plane(film);
        match &self.lens {
            Lens::Pinhole => Ray {
                o: self.frame.position,
                d: self.frame.to_world_dir(q).normalize(),
            },
            Lens::Thin {
                aperture_radius,
                focus_distance,
                aperture,
            } => {
                let l = aperture.sample(u) * *aperture_radius;
                let lens_point = Vec3::new(l.x, l.y, 0.0);
                let focus_point = q * *focus_distance;
                Ray {
                    o: self.frame.to_world_point(lens_point),
                    d: self
                        .frame
                        .to_world_dir(focus_point - lens_point)
                        .normalize(),
                }
            }
            Lens::ImagePlane { .. } => self.image_plane_ray(film, u),
        }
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
        ];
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
