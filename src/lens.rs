//! Aperture shapes: where on the lens a camera ray starts.
//!
//! An [`Aperture`] maps a point of the unit square to a point of the
//! aperture in *unit* lens coordinates (the aperture's circumradius is 1;
//! the camera scales by `aperture_radius`). Lens coordinates: x to the
//! camera's right, y to the camera's up, seen from behind the camera
//! looking into the scene.
//!
//! Every map is area-uniform and keeps the stratification of its input:
//! no rejection loops.

use crate::warp;
use glam::Vec2;
use std::f32::consts::FRAC_1_SQRT_2;

/// The shape of the aperture stop.
#[derive(Clone, Debug, PartialEq)]
pub enum Aperture {
    /// A disk of radius 1 (concentric map). The default.
    Circle,
    /// The axis-aligned square inscribed in the unit circle (corners on the
    /// circle, half-side 1/√2): the 4-blade polygon rotated by 45°.
    Square,
    /// A regular polygon with `blades` corners on the unit circle; see
    /// [`warp::square_to_polygon`] for the corner angles.
    Polygon {
        /// Number of blades (corners), 3 to 16.
        blades: u32,
        /// Rotation, radians, counter-clockwise; 0 puts a corner at +y.
        rotation: f32,
    },
}

impl Aperture {
    /// A point of the aperture for `u` ∈ [0,1)², unit circumradius.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec2 {
        match self {
            Aperture::Circle => warp::square_to_concentric_disk(u),
            Aperture::Square => (2.0 * u - Vec2::ONE) * FRAC_1_SQRT_2,
            Aperture::Polygon { blades, rotation } => {
                warp::square_to_polygon(u, *blades, *rotation)
            }
        }
    }

    /// Area of the unit-circumradius aperture (π for the circle).
    pub fn unit_area(&self) -> f32 {
        match self {
            Aperture::Circle => std::f32::consts::PI,
            Aperture::Square => 2.0,
            Aperture::Polygon { blades, .. } => warp::polygon_area(*blades),
        }
    }

    /// Short description for logs and metadata.
    pub fn describe(&self) -> String {
        match self {
            Aperture::Circle => "circle".into(),
            Aperture::Square => "square".into(),
            Aperture::Polygon { blades, rotation } => {
                format!(
                    "polygon(blades={blades}, rotation_deg={})",
                    rotation.to_degrees()
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_stay_inside_unit_circle() {
        let shapes = [
            Aperture::Circle,
            Aperture::Square,
            Aperture::Polygon {
                blades: 5,
                rotation: 0.2,
            },
        ];
        for a in &shapes {
            for i in 0..64 {
                for j in 0..64 {
                    let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                    assert!(a.sample(u).length() <= 1.0 + 1e-5);
                }
            }
        }
    }

    #[test]
    fn square_is_axis_aligned_and_inscribed() {
        let a = Aperture::Square;
        let c = a.sample(Vec2::new(0.999_999, 0.999_999));
        assert!((c.x - FRAC_1_SQRT_2).abs() < 1e-5 && (c.y - FRAC_1_SQRT_2).abs() < 1e-5);
        assert!((a.unit_area() - 2.0).abs() < 1e-6);
    }
}
