//! Coated diffuse ("plastic", varnished wood): a Lambertian base of
//! albedo ρ under a dielectric coating of ior `eta` with GGX roughness.
//!
//! `f = f_coat + f_base`, two-sided (the frame faces the viewer):
//! - `f_coat = D(m) F(wo·m) G2 / (4 cos θo cos θi)`, the coating's GGX
//!   reflection with exact dielectric Fresnel;
//! - `f_base = ρ (1 − E(μo)) (1 − E(μi)) / (π (1 − E_avg))`, the base
//!   seen through the coating, where `E(μ)` is the coating's directional
//!   albedo at its roughness and `E_avg` its cosine-weighted mean
//!   ([`AlbedoTable`]). For a smooth coating `E = F` and this is
//!   Mitsuba 3's `plastic` with `nonlinear = false`
//!   (`ρ (1−F_o)(1−F_i) / (η² π (1 − F_dr,int))`, since
//!   `η²(1 − F_dr,int) = 1 − F_dr,ext`); for a rough one it is the same
//!   energy bookkeeping with the rough coating's albedo (as Mitsuba's
//!   `roughplastic` does with its tables).
//!
//! Energy: the albedo is `E(μo) + ρ (1 − E(μo)) ≤ 1`, equal to 1 for a
//! white base. Approximations: the base's internal reflections under the
//! coating are folded into ρ (no darkening or saturation of colour by
//! them); the coating's own multiple scattering is ignored (the energy it
//! loses goes to the base); the coating does not absorb.
//!
//! Roughness 0 is clamped to α = 1e-3 (a very sharp lobe, not a delta):
//! the base is never specular, so the whole BSDF stays light-sampled.
//! Sampling picks the coating with probability
//! `E(μo) / (E(μo) + (1 − E(μo)) ρ̄)` (ρ̄ the mean of ρ), else the
//! cosine-weighted base.

use super::BsdfSample;
use super::microfacet::{
    AlbedoTable, Ggx, SMOOTH_ALPHA, flip_z, fresnel_dielectric, reflect, reflection_half, up, upper,
};
use crate::sampling::warp;
use glam::{Vec2, Vec3};
use std::f32::consts::FRAC_1_PI;

#[derive(Clone, Copy, Debug)]
pub struct Plastic<'a> {
    /// Base albedo ρ, per channel in [0, 1].
    pub albedo: Vec3,
    /// Perceptual roughness of the coating, for the albedo table.
    pub roughness: f32,
    pub ggx: Ggx,
    /// The coating's directional albedo, for its ior.
    pub table: &'a AlbedoTable,
}

/// The distribution of a coating of perceptual roughness `r`, α clamped
/// to 1e-3 from below.
#[inline]
pub fn coat_ggx(r: f32) -> Ggx {
    Ggx {
        alpha: (r * r).max(SMOOTH_ALPHA),
    }
}

/// GGX reflection off a dielectric of relative ior `eta`, both directions
/// in the upper hemisphere: `(f, pdf)`.
#[inline]
pub(super) fn coat_eval(ggx: &Ggx, eta: f32, wo: Vec3, wi: Vec3) -> (f32, f32) {
    let Some((m, c)) = reflection_half(wo, wi) else {
        return (0.0, 0.0);
    };
    let f = ggx.d(m) * ggx.g2(wo, wi) * fresnel_dielectric(c, eta) / (4.0 * wo.z * wi.z);
    (f, ggx.pdf_reflect(wo, m, c))
}

/// A direction of the coating's lobe (`wo` upper hemisphere).
#[inline]
pub(super) fn coat_sample(ggx: &Ggx, wo: Vec3, u: Vec2) -> Option<Vec3> {
    let m = ggx.sample_visible(wo, u);
    let wi = reflect(wo, m);
    (wi.z > 0.0).then_some(wi)
}

/// The base under the coating: `ρ (1 − E(μo))(1 − E(μi)) / (π(1 − E_avg))`.
#[inline]
pub(super) fn base_eval(table: &AlbedoTable, r: f32, albedo: Vec3, mu_o: f32, mu_i: f32) -> Vec3 {
    let k = (1.0 - table.e(mu_o, r)) * (1.0 - table.e(mu_i, r)) / (1.0 - table.e_avg(r));
    albedo * (k * FRAC_1_PI)
}

impl Plastic<'_> {
    /// Probability of sampling the coating for `wo` (upper hemisphere).
    #[inline]
    fn p_coat(&self, mu_o: f32) -> f32 {
        let e = self.table.e(mu_o, self.roughness);
        let b = (1.0 - e) * (self.albedo.x + self.albedo.y + self.albedo.z) / 3.0;
        if e + b > 0.0 { e / (e + b) } else { 1.0 }
    }

    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if wo.z * wi.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let (wo, wi) = (up(wo), up(wi));
        let (fc, pc) = coat_eval(&self.ggx, self.table.eta, wo, wi);
        let fb = base_eval(self.table, self.roughness, self.albedo, wo.z, wi.z);
        let p = self.p_coat(wo.z);
        (
            fb + Vec3::splat(fc),
            p * pc + (1.0 - p) * warp::cosine_hemisphere_pdf(wi.z),
        )
    }

    #[inline]
    pub fn sample(&self, wo: Vec3, u1: f32, u: Vec2) -> Option<BsdfSample> {
        let (wo_up, s) = upper(wo)?;
        let wi = if u1 < self.p_coat(wo_up.z) {
            coat_sample(&self.ggx, wo_up, u)?
        } else {
            warp::square_to_cosine_hemisphere(u)
        };
        let wi = flip_z(wi, s);
        BsdfSample::from_mixture(wi, self.eval(wo, wi))
    }
}
