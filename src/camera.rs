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
    /// (bit-identical rays).
    pub fn new(frame: CameraFrame, width: u32, height: u32, fov_y_deg: f32, lens: Lens) -> Self {
        let fov_y = fov_y_deg.to_radians();
        let tan_half_y = (fov_y * 0.5).tan();
        let lens = match lens {
            Lens::Thin {
                aperture_radius: 0.0,
                ..
            } => Lens::Pinhole,
            l => l,
        };
        Self {
            frame,
            width,
            height,
            fov_y,
            lens,
            tan_half_y,
            plane_per_pixel: 2.0 * tan_half_y / height as f32,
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
    /// a pinhole.
    pub fn coc_pixels(&self, z: f32) -> f32 {
        match &self.lens {
            Lens::Pinhole => 0.0,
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
}
