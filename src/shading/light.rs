//! Light sources and their sampling for next-event estimation.
//!
//! Units: point- and spot-light intensity in W/sr (per RGB channel), directional
//! irradiance in W/m² on a surface facing the light, radiance in
//! W·m⁻²·sr⁻¹.

use crate::io::image::RgbImage;
use crate::sampling::distribution::Distribution2D;
use crate::shading::material::TextureId;
use crate::shading::texture::sample_bilinear;
use glam::{Vec2, Vec3};
use std::f32::consts::{PI, TAU};
use std::sync::Arc;

#[derive(Clone, Debug)]
pub enum Light {
    /// An isotropic point light: `position` (world), `intensity` (W/sr).
    Point { position: Vec3, intensity: Vec3 },
    /// A spot light ([`Spot`]).
    Spot(Spot),
    /// A distant light: unit `direction` in which the light travels,
    /// `irradiance` (W/m²) on a surface perpendicular to it.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// An emissive shape, front face only, of radiance `scale ×
    /// radiance(uv)` (W·m⁻²·sr⁻¹), the texture evaluated at the sampled
    /// point. Next-event estimation samples each of its primitives on its
    /// own (the light tree, `scene::lights`): a sphere by solid angle,
    /// a quad or a triangle uniformly by area.
    Area {
        shape: u32,
        radiance: TextureId,
        scale: Vec3,
    },
    /// Light from infinitely far away in every direction.
    Environment(Environment),
}

/// A spot light, as pbrt-v4's `SpotLight`: a point at `position` that
/// emits `intensity · s(cos θ)` (W/sr per channel) at the angle θ from the
/// unit `axis`, where `s` is the smoothstep from 0 at the cone's edge
/// (`cos_outer`, the half-angle `cone_angle_deg`) to 1 at `cos_inner`
/// (the half-angle `cone_angle_deg − falloff_deg`):
/// `t = clamp((cos θ − cos_outer)/(cos_inner − cos_outer), 0, 1)`,
/// `s = t²(3 − 2t)`; nothing outside the cone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    pub position: Vec3,
    pub axis: Vec3,
    /// On the axis, W/sr.
    pub intensity: Vec3,
    pub cos_outer: f32,
    pub cos_inner: f32,
}

impl Spot {
    /// The intensity (W/sr) toward the unit direction `d` from the light.
    #[inline]
    pub fn intensity_toward(&self, d: Vec3) -> Vec3 {
        let c = self.axis.dot(d);
        if c <= self.cos_outer {
            return Vec3::ZERO;
        }
        if c >= self.cos_inner {
            return self.intensity;
        }
        let t = ((c - self.cos_outer) / (self.cos_inner - self.cos_outer)).clamp(0.0, 1.0);
        self.intensity * (t * t * (3.0 - 2.0 * t))
    }
}

/// An environment: constant radiance, or an equirectangular map times a
/// scale.
#[derive(Clone, Debug)]
pub struct Environment {
    /// Radiance (no map) or multiplier of the map.
    pub radiance: Vec3,
    pub map: Option<Arc<EnvMap>>,
}

/// An equirectangular (latitude–longitude) environment map, importance
/// sampled by luminance × sin θ.
///
/// Direction ↔ map: with `y` up, `u = ½ + atan2(d.x, −d.z)/(2π)` (the map
/// centre looks down −z, u grows toward +x), `v = acos(d.y)/π` (v = 0 is
/// the top row, straight up).
#[derive(Debug)]
pub struct EnvMap {
    pub image: RgbImage,
    dist: Distribution2D,
}

impl EnvMap {
    pub fn new(image: RgbImage) -> Self {
        let (w, h) = (image.width as usize, image.height as usize);
        let mut f = Vec::with_capacity(w * h);
        for j in 0..h {
            let sin_theta = (PI * (j as f32 + 0.5) / h as f32).sin();
            for i in 0..w {
                let c = image.pixels[j * w + i];
                f.push((luminance(c) + 1e-6) * sin_theta);
            }
        }
        let dist = Distribution2D::new(&f, w, h);
        Self { image, dist }
    }

    /// Map coordinates of a direction.
    pub fn dir_to_uv(d: Vec3) -> Vec2 {
        let u = 0.5 + d.x.atan2(-d.z) / TAU;
        let v = d.y.clamp(-1.0, 1.0).acos() / PI;
        Vec2::new(u.rem_euclid(1.0), v)
    }

    /// Direction of map coordinates.
    pub fn uv_to_dir(uv: Vec2) -> Vec3 {
        let phi = (uv.x - 0.5) * TAU;
        let theta = uv.y * PI;
        let s = theta.sin();
        Vec3::new(s * phi.sin(), theta.cos(), -s * phi.cos())
    }

    /// Radiance seen in direction `d` (bilinear; texture v is up, so flip).
    pub fn lookup(&self, d: Vec3) -> Vec3 {
        let uv = Self::dir_to_uv(d);
        sample_bilinear(&self.image, Vec2::new(uv.x, 1.0 - uv.y))
    }

    /// Samples a direction: `(d, pdf per steradian)`.
    pub fn sample(&self, u: Vec2) -> (Vec3, f32) {
        let (uv, pdf_uv) = self.dist.sample(u);
        let sin_theta = (uv.y * PI).sin();
        if sin_theta <= 0.0 || pdf_uv <= 0.0 {
            return (Vec3::Y, 0.0);
        }
        (Self::uv_to_dir(uv), pdf_uv / (2.0 * PI * PI * sin_theta))
    }

    /// Solid-angle density of [`EnvMap::sample`] for direction `d`.
    pub fn pdf(&self, d: Vec3) -> f32 {
        let uv = Self::dir_to_uv(d);
        let sin_theta = (uv.y * PI).sin();
        if sin_theta <= 0.0 {
            return 0.0;
        }
        self.dist.pdf(uv) / (2.0 * PI * PI * sin_theta)
    }

    /// Mean radiance over the sphere (for light-selection power).
    pub fn mean_radiance(&self) -> Vec3 {
        let (w, h) = (self.image.width as usize, self.image.height as usize);
        let mut sum = Vec3::ZERO;
        let mut wsum = 0.0;
        for j in 0..h {
            let s = (PI * (j as f32 + 0.5) / h as f32).sin();
            for i in 0..w {
                sum += self.image.pixels[j * w + i] * s;
                wsum += s;
            }
        }
        sum / wsum.max(1e-12)
    }
}

impl Environment {
    /// Radiance arriving from direction `d` (pointing away from the scene).
    #[inline]
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        match &self.map {
            None => self.radiance,
            Some(m) => self.radiance * m.lookup(d),
        }
    }

    /// Samples a direction toward the environment: `(d, pdf per sr)`.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec3, f32) {
        match &self.map {
            None => (
                crate::sampling::warp::square_to_uniform_sphere(u),
                crate::sampling::warp::UNIFORM_SPHERE_PDF,
            ),
            Some(m) => m.sample(u),
        }
    }

    /// Solid-angle density of [`Environment::sample`].
    #[inline]
    pub fn pdf(&self, d: Vec3) -> f32 {
        match &self.map {
            None => crate::sampling::warp::UNIFORM_SPHERE_PDF,
            Some(m) => m.pdf(d),
        }
    }
}

/// Rec.709 luminance of linear RGB.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spot's profile: full inside the inner cone, zero outside the
    /// outer one, ½ halfway through the band (smoothstep(½) = ½), and
    /// monotone in between.
    #[test]
    fn spot_profile() {
        let s = Spot {
            position: Vec3::ZERO,
            axis: Vec3::NEG_Y,
            intensity: Vec3::splat(2.0),
            cos_outer: 30f32.to_radians().cos(),
            cos_inner: 20f32.to_radians().cos(),
        };
        let at = |deg: f32| {
            let r = deg.to_radians();
            s.intensity_toward(Vec3::new(r.sin(), -r.cos(), 0.0)).x
        };
        assert_eq!(at(0.0), 2.0);
        assert_eq!(at(19.0), 2.0);
        assert_eq!(at(31.0), 0.0);
        assert_eq!(at(120.0), 0.0);
        let c_mid = 0.5 * (s.cos_outer + s.cos_inner);
        let mid = s.intensity_toward(Vec3::new((1.0 - c_mid * c_mid).sqrt(), -c_mid, 0.0));
        assert!((mid.x - 1.0).abs() < 1e-5, "{mid}");
        let mut prev = 2.0;
        for i in 0..=100 {
            let v = at(20.0 + i as f32 * 0.1);
            assert!(v <= prev + 1e-6);
            prev = v;
        }
    }

    #[test]
    fn env_uv_round_trip() {
        for d in [
            Vec3::new(0.3, 0.4, -0.8).normalize(),
            Vec3::new(-0.9, -0.1, 0.2).normalize(),
            Vec3::new(0.0, 0.0, -1.0),
        ] {
            let back = EnvMap::uv_to_dir(EnvMap::dir_to_uv(d));
            assert!((back - d).length() < 1e-5, "{d} {back}");
        }
        // −z looks at the map centre.
        let c = EnvMap::dir_to_uv(-Vec3::Z);
        assert!((c - Vec2::new(0.5, 0.5)).length() < 1e-6);
    }

    #[test]
    fn env_pdf_integrates_to_one_and_matches_sampling() {
        let (w, h) = (16, 8);
        let pixels = (0..w * h)
            .map(|i| Vec3::splat(1.0 + (i % 7) as f32))
            .collect();
        let m = EnvMap::new(RgbImage {
            width: w as u32,
            height: h as u32,
            pixels,
        });
        // ∫ pdf dω over the sphere by a fine uniform-sphere quadrature.
        let n = 400;
        let mut integral = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let d = crate::sampling::warp::square_to_uniform_sphere(u);
                integral += (m.pdf(d) * 4.0 * PI) as f64 / (n * n) as f64;
            }
        }
        assert!((integral - 1.0).abs() < 0.01, "{integral}");
        for i in 0..50 {
            let u = Vec2::new(
                (i as f32 + 0.5) / 50.0,
                ((i * 13) % 50) as f32 / 50.0 + 0.005,
            );
            let (d, pdf) = m.sample(u);
            assert!(
                (m.pdf(d) - pdf).abs() < 1e-3 * pdf.max(1.0),
                "{pdf} {}",
                m.pdf(d)
            );
        }
    }
}
