//! A rough dielectric interface (frosted glass): GGX reflection and
//! transmission with exact dielectric Fresnel, sampled by visible normals
//! (pbrt-v4's `DielectricBxDF`, radiance transport: transmission is
//! scaled by `1/η²`). `eta` is the ior of the inside over the outside; the
//! outside is +z (the frame keeps the outward normal).
//!
//! Reflection: `f = D(m) F G2 / |4 cos θo cos θi|`, `m = ±normalize(wo + wi)`.
//! Transmission: `f = D(m) (1 − F) G2 |(wi·m)(wo·m)| / (|cos θo cos θi|
//! (wi·m + (wo·m)/η')²) / η'²`, `m = ±normalize(η' wi + wo)`, `η'` the
//! relative ior across the interface in the direction of `wo`.
//!
//! Thin-walled (`thin`): a sheet with two parallel interfaces and nothing
//! between (leaves, paper, soap film): light leaves on the other side in
//! the direction it came (no bending). Reflectance with the multiple
//! reflections inside the sheet summed, `R' = R + T²R/(1 − R²)`
//! (pbrt-v4's `ThinDielectricBxDF`); when rough, the transmitted lobe is
//! the reflected lobe mirrored through the surface plane.
//!
//! Below α = 1e-3 it is smooth glass (a delta): [`super::glass`] (or the
//! smooth thin sheet).

use super::microfacet::{
    Ggx, flip_z, fresnel_dielectric, fresnel_dielectric_signed, reflect, reflection_half, refract,
    sample_reflection, up, upper,
};
use super::{BsdfSample, glass};
use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughDielectric {
    pub ggx: Ggx,
    /// Inside over outside.
    pub eta: f32,
    pub thin: bool,
}

impl RoughDielectric {
    #[inline]
    pub fn is_specular(&self) -> bool {
        self.ggx.is_smooth()
    }

    /// Reflectance of the thin sheet at the cosine `c` ≥ 0.
    #[inline]
    pub fn thin_reflectance(&self, c: f32) -> f32 {
        let r = fresnel_dielectric(c, self.eta);
        if r < 1.0 {
            let t = 1.0 - r;
            r + t * t * r / (1.0 - r * r)
        } else {
            r
        }
    }

    /// The relative ior `η_t/η_i` of a transmission from `wo` to `wi`
    /// (1 for a reflection and for the thin sheet).
    #[inline]
    pub fn transmission_eta(&self, wo: Vec3, wi: Vec3) -> f32 {
        if self.thin || wo.z * wi.z >= 0.0 {
            1.0
        } else if wo.z > 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        }
    }

    /// `(f, pdf)`; zero for the smooth limit.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if self.ggx.is_smooth() {
            return (Vec3::ZERO, 0.0);
        }
        if self.thin {
            return self.eval_thin(wo, wi);
        }
        let (co, ci) = (wo.z, wi.z);
        if co == 0.0 || ci == 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let reflect = co * ci > 0.0;
        let etap = if reflect {
            1.0
        } else if co > 0.0 {
            self.eta
        } else {
            1.0 / self.eta
        };
        let Some(mut m) = (wi * etap + wo).try_normalize() else {
            return (Vec3::ZERO, 0.0);
        };
        if m.z < 0.0 {
            m = -m;
        }
        let (di, dd) = (m.dot(wi), m.dot(wo));
        // Microfacets seen from their back by either direction.
        if di * ci < 0.0 || dd * co < 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let g = &self.ggx;
        let fr = fresnel_dielectric_signed(dd, self.eta);
        if reflect {
            let f = g.d(m) * g.g2(wo, wi) * fr / (4.0 * ci * co).abs();
            let pdf = g.pdf_reflect(wo, m, dd.abs()) * fr;
            (Vec3::splat(f), pdf)
        } else {
            let s = di + dd / etap;
            let denom = s * s * ci * co;
            if denom == 0.0 {
                return (Vec3::ZERO, 0.0);
            }
            let f = g.d(m) * (1.0 - fr) * g.g2(wo, wi) * (di * dd / denom).abs() / (etap * etap);
            let pdf = g.pdf_visible(wo, m) * (di.abs() / (s * s)) * (1.0 - fr);
            (Vec3::splat(f), pdf)
        }
    }

    /// Reflection with probability `F(wo·m)` (`u1`), else refraction, of a
    /// visible normal `m` (`u`); the smooth limit samples [`glass`].
    #[inline]
    pub fn sample(&self, wo: Vec3, u1: f32, u: Vec2) -> Option<BsdfSample> {
        if self.thin {
            return self.sample_thin(wo, u1, u);
        }
        if self.ggx.is_smooth() {
            return glass::sample(self.eta, wo, u1);
        }
        if wo.z == 0.0 {
            return None;
        }
        let m = self.ggx.sample_visible(wo, u);
        let fr = fresnel_dielectric_signed(wo.dot(m), self.eta);
        let wi = if u1 < fr {
            let wi = reflect(wo, m);
            if wo.z * wi.z <= 0.0 {
                return None;
            }
            wi
        } else {
            let (wt, _) = refract(wo, m, self.eta)?;
            if wo.z * wt.z >= 0.0 {
                return None;
            }
            wt.normalize()
        };
        BsdfSample::from_mixture(wi, self.eval(wo, wi))
    }

    fn eval_thin(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if wo.z == 0.0 || wi.z == 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let same = wo.z * wi.z > 0.0;
        let (wo, wr) = (up(wo), up(wi));
        let Some((m, c)) = reflection_half(wo, wr) else {
            return (Vec3::ZERO, 0.0);
        };
        let g = &self.ggx;
        let r = self.thin_reflectance(c);
        let p = if same { r } else { 1.0 - r };
        let f = g.d(m) * g.g2(wo, wr) / (4.0 * wo.z * wr.z) * p;
        (Vec3::splat(f), g.pdf_reflect(wo, m, c) * p)
    }

    fn sample_thin(&self, wo: Vec3, u1: f32, u: Vec2) -> Option<BsdfSample> {
        let (wo_up, s) = upper(wo)?;
        if self.ggx.is_smooth() {
            let r = self.thin_reflectance(wo.z.abs());
            let wi = if u1 < r {
                Vec3::new(-wo.x, -wo.y, wo.z)
            } else {
                -wo
            };
            return Some(BsdfSample {
                wi,
                weight: Vec3::ONE,
                pdf: 1.0,
                specular: true,
            });
        }
        let g = &self.ggx;
        let (wr, c, pdf_r) = sample_reflection(g, wo_up, u)?;
        let r = self.thin_reflectance(c);
        let (wi, p) = if u1 < r {
            (flip_z(wr, s), r)
        } else {
            (flip_z(wr, -s), 1.0 - r)
        };
        let pdf = pdf_r * p;
        if pdf.is_nan() || pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample {
            wi,
            weight: Vec3::splat(g.g2(wo_up, wr) / g.g1(wo_up)),
            pdf,
            specular: false,
        })
    }
}
