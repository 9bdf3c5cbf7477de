//! The perfect mirror: a Dirac delta in the mirror direction, scaled by a
//! reflectance (per channel, in [0, 1]). The roughness-0 limit of
//! [`super::rough_conductor`] with a Fresnel term instead of a constant.
//!
//! [`RoughMirror`] is the mirror roughened by path regularisation
//! (`[render] filter_glossy`, [`super::Bsdf::regularize`]): GGX reflection
//! whose Fresnel term is the mirror's constant reflectance, so that its
//! smooth limit is this mirror. No scene material produces it.

use super::BsdfSample;
use super::microfacet::Ggx;
use super::rough_conductor::{ggx_reflection_eval, ggx_reflection_sample};
use glam::{Vec2, Vec3};

/// The mirror direction of `wo`, weight `reflectance`.
#[inline]
pub fn sample(reflectance: Vec3, wo: Vec3) -> BsdfSample {
    BsdfSample {
        wi: Vec3::new(-wo.x, -wo.y, wo.z),
        weight: reflectance,
        pdf: 1.0,
        specular: true,
    }
}

/// A mirror of constant `reflectance` (per channel, in [0, 1]) with GGX
/// microfacets: `f = D(m) · reflectance · G2 / (4 cos θo cos θi)`,
/// two-sided; below α = 1e-3 the perfect mirror.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughMirror {
    pub ggx: Ggx,
    pub reflectance: Vec3,
}

impl RoughMirror {
    /// True for the smooth limit (α < 1e-3).
    #[inline]
    pub fn is_specular(&self) -> bool {
        self.ggx.is_smooth()
    }

    /// `(f, pdf)`: zero across the surface and for the smooth limit.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if self.ggx.is_smooth() {
            return (Vec3::ZERO, 0.0);
        }
        ggx_reflection_eval(&self.ggx, |_| self.reflectance, wo, wi)
    }

    /// A visible normal from `wo` and its mirror direction, weight
    /// `reflectance · G2 / G1(wo)`; the smooth limit is [`sample`].
    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        if self.ggx.is_smooth() {
            return Some(sample(self.reflectance, wo));
        }
        ggx_reflection_sample(&self.ggx, |_| self.reflectance, wo, u)
    }
}
