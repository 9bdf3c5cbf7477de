//! The pinhole: every ray starts at the eye, everything is sharp.

use crate::camera::CameraFrame;
use crate::geometry::Ray;
use glam::Vec3;

/// A pinhole at the eye: no aperture, no focus, radiance weight 1.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pinhole;

impl Pinhole {
    /// The `[camera.lens]` keys of `model = "pinhole"` beyond the
    /// camera-wide ones (sensor, focal length, shift): none.
    pub const KEYS: &'static [&'static str] = &[];

    /// The ray from the eye through the image-plane point `q` (camera
    /// space, z = 1), weight 1.
    #[inline]
    pub(crate) fn ray(&self, frame: &CameraFrame, q: Vec3) -> (Ray, Vec3) {
        (
            Ray {
                o: frame.position,
                d: frame.to_world_dir(q).normalize(),
            },
            Vec3::ONE,
        )
    }

    /// `dofray:*` metadata of the lens.
    pub(crate) fn metadata(&self, m: &mut Vec<(String, String)>) {
        m.push(("dofray:lens_model".into(), "pinhole".into()));
    }
}
