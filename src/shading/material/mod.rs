//! Materials and the BSDFs they produce at a surface point.
//!
//! A [`Material`] refers to textures by index; at a hit the integrator
//! evaluates them into a [`Bsdf`], which works in the local shading frame
//! (normal = +z). Directions `wo` (toward the viewer) and `wi` (toward the
//! light) both point away from the surface.
//!
//! Each kind lives in its own file: [`diffuse`], [`mirror`], [`glass`],
//! [`rough_conductor`], [`rough_dielectric`], [`plastic`],
//! [`principled`]; [`microfacet`] holds the GGX distribution and the
//! Fresnel terms they share. This module holds the two enums and their
//! exhaustive dispatch.

pub mod diffuse;
pub mod glass;
pub mod microfacet;
pub mod mirror;
pub mod plastic;
pub mod principled;
pub mod rough_conductor;
pub mod rough_dielectric;

#[cfg(test)]
mod tests;

use crate::geometry::Frame;
use glam::{Vec2, Vec3};
use std::sync::Arc;

pub use microfacet::{AlbedoTable, Ggx, fresnel_dielectric};
pub use mirror::RoughMirror;
pub use plastic::Plastic;
pub use principled::{
    Channel, ColorParam, NormalMap, Principled, PrincipledBsdf, PrincipledParams, ScalarParam,
};
pub use rough_conductor::RoughConductor;
pub use rough_dielectric::RoughDielectric;

/// Index of a texture in the scene's texture list.
pub type TextureId = u32;

#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    /// Lambertian reflection, `f = albedo/π`; two-sided.
    Diffuse { albedo: TextureId },
    /// A perfect mirror: specular reflection scaled by `reflectance`
    /// (per channel, in \[0, 1\]); two-sided.
    Conductor { reflectance: TextureId },
    /// Smooth glass of index of refraction `ior` (relative to the outside,
    /// on the side the geometric normal points to), exact Fresnel.
    Dielectric { ior: f32 },
    /// An emitter of radiance `radiance` (W·m⁻²·sr⁻¹ per channel) from its
    /// front face (the side the geometric normal points to). It does not
    /// reflect light.
    Emissive { radiance: TextureId },
    /// A rough metal ([`rough_conductor`]): perceptual `roughness` in
    /// [0, 1] (α = roughness²; below α = 1e-3 a mirror), complex ior
    /// `eta + i·k` per channel relative to the outside; two-sided.
    RoughConductor { roughness: f32, eta: Vec3, k: Vec3 },
    /// A rough dielectric ([`rough_dielectric`]): perceptual `roughness`
    /// (0: smooth glass, exactly [`Material::Dielectric`]), `ior` of the
    /// inside over the outside, `thin`-walled or refracting.
    RoughDielectric {
        roughness: f32,
        ior: f32,
        thin: bool,
    },
    /// Coated diffuse ([`plastic`]): base `albedo` under a GGX dielectric
    /// coating of perceptual `roughness`; `table` is the coating's albedo
    /// for its ior (build it with [`Material::plastic`]). Two-sided.
    Plastic {
        albedo: TextureId,
        roughness: f32,
        table: Arc<AlbedoTable>,
    },
    /// glTF's metallic–roughness material ([`principled`]).
    Principled(Box<Principled>),
}

impl Material {
    /// A plastic of base `albedo`, coating `roughness` in [0, 1] and `ior`.
    pub fn plastic(albedo: TextureId, roughness: f32, ior: f32) -> Self {
        Material::Plastic {
            albedo,
            roughness,
            table: AlbedoTable::shared(ior),
        }
    }

    /// The radiance it emits at a hit on its front face, W·m⁻²·sr⁻¹, if it
    /// emits (emissive, or principled with emission).
    #[inline]
    pub fn emission(&self, texture: impl Fn(TextureId) -> Vec3) -> Option<Vec3> {
        match self {
            Material::Emissive { radiance } => Some(texture(*radiance)),
            Material::Principled(p) if p.emits() => Some(p.emission(&texture)),
            Material::Principled(_)
            | Material::Diffuse { .. }
            | Material::Conductor { .. }
            | Material::Dielectric { .. }
            | Material::RoughConductor { .. }
            | Material::RoughDielectric { .. }
            | Material::Plastic { .. } => None,
        }
    }

    /// The BSDF at a hit and the geometric and shading normals its frame
    /// uses. `texture` evaluates a texture at the hit; `ng`, `ns` are the
    /// surface's unit normals, `dpdu`, `dpdv` its tangents (for normal
    /// maps) and `front` whether the ray arrived on the side `ng` points
    /// to. Glass (and the refracting kinds) keep their outward normals
    /// (they need to know inside from outside); the two-sided materials
    /// face the viewer. Textured reflectances are clamped to [0, 1].
    /// Emitters do not scatter: [`Bsdf::Black`].
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn bsdf(
        &self,
        texture: impl Fn(TextureId) -> Vec3,
        ng: Vec3,
        ns: Vec3,
        dpdu: Vec3,
        dpdv: Vec3,
        front: bool,
    ) -> (Bsdf<'_>, Vec3, Vec3) {
        let f = if front { 1.0 } else { -1.0 };
        match self {
            Material::Diffuse { albedo } => (
                Bsdf::Lambert {
                    albedo: texture(*albedo).clamp(Vec3::ZERO, Vec3::ONE),
                },
                ng * f,
                ns * f,
            ),
            Material::Conductor { reflectance } => (
                Bsdf::Mirror {
                    reflectance: texture(*reflectance).clamp(Vec3::ZERO, Vec3::ONE),
                },
                ng * f,
                ns * f,
            ),
            Material::Dielectric { ior } => (Bsdf::Glass { eta: *ior }, ng, ns),
            Material::Emissive { .. } => (Bsdf::Black, ng * f, ns * f),
            Material::RoughConductor { roughness, eta, k } => (
                Bsdf::RoughConductor(RoughConductor {
                    ggx: Ggx::from_roughness(*roughness),
                    eta: *eta,
                    k: *k,
                }),
                ng * f,
                ns * f,
            ),
            Material::RoughDielectric {
                roughness,
                ior,
                thin,
            } => {
                let ggx = Ggx::from_roughness(*roughness);
                if ggx.is_smooth() && !*thin {
                    (Bsdf::Glass { eta: *ior }, ng, ns)
                } else {
                    (
                        Bsdf::RoughDielectric(RoughDielectric {
                            ggx,
                            eta: *ior,
                            thin: *thin,
                        }),
                        ng,
                        ns,
                    )
                }
            }
            Material::Plastic {
                albedo,
                roughness,
                table,
            } => (
                Bsdf::Plastic(Plastic {
                    albedo: texture(*albedo).clamp(Vec3::ZERO, Vec3::ONE),
                    roughness: *roughness,
                    ggx: plastic::coat_ggx(*roughness),
                    table,
                }),
                ng * f,
                ns * f,
            ),
            Material::Principled(p) => {
                let ns = p.shading_normal(&texture, ng, ns, dpdu, dpdv);
                let b = Bsdf::Principled(p.bsdf(&texture));
                if p.keeps_outward_normal() {
                    (b, ng, ns)
                } else {
                    (b, ng * f, ns * f)
                }
            }
        }
    }
}

/// A BSDF at one surface point, with textures already evaluated.
#[derive(Clone, Copy, Debug)]
pub enum Bsdf<'a> {
    Lambert {
        albedo: Vec3,
    },
    Mirror {
        reflectance: Vec3,
    },
    /// `eta` = ior of the inside over the outside (the outside is the side
    /// of +z in the local frame).
    Glass {
        eta: f32,
    },
    RoughConductor(RoughConductor),
    RoughDielectric(RoughDielectric),
    Plastic(Plastic<'a>),
    Principled(PrincipledBsdf<'a>),
    /// A mirror roughened by path regularisation ([`Bsdf::regularize`]);
    /// no material produces it.
    RoughMirror(RoughMirror),
    /// Emitters and anything that does not scatter.
    Black,
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Incident direction, local frame.
    pub wi: Vec3,
    /// `f·|cos θi| / pdf`: the throughput weight of this sample.
    pub weight: Vec3,
    /// Solid-angle density (1 for specular samples, which are deltas).
    pub pdf: f32,
    /// True for a Dirac delta (mirror, glass).
    pub specular: bool,
}

impl BsdfSample {
    /// The sample `wi` (local frame) of a BSDF without delta lobes, drawn
    /// from one of its lobes, with `(f, pdf)` the BSDF's value and the
    /// density of all its lobes together at `wi` (1/sr): weight
    /// `f |cos θi| / pdf`. `None` where `pdf` is NaN or not positive, or
    /// `wi` lies in the surface.
    #[inline]
    pub(super) fn from_mixture(wi: Vec3, (f, pdf): (Vec3, f32)) -> Option<Self> {
        if pdf.is_nan() || pdf <= 0.0 || wi.z == 0.0 {
            return None;
        }
        Some(Self {
            wi,
            weight: f * (wi.z.abs() / pdf),
            pdf,
            specular: false,
        })
    }
}

impl Bsdf<'_> {
    /// True if the BSDF has only delta lobes (no point in light sampling).
    #[inline]
    pub fn is_specular(&self) -> bool {
        match self {
            Bsdf::Mirror { .. } | Bsdf::Glass { .. } | Bsdf::Black => true,
            Bsdf::RoughConductor(c) => c.is_specular(),
            Bsdf::RoughDielectric(d) => d.is_specular(),
            Bsdf::RoughMirror(m) => m.is_specular(),
            Bsdf::Lambert { .. } | Bsdf::Plastic(_) | Bsdf::Principled(_) => false,
        }
    }

    /// True if it can send light through the surface with a non-delta
    /// lobe (so `wi` below the geometric surface is a valid direction).
    #[inline]
    pub fn transmits(&self) -> bool {
        match self {
            Bsdf::RoughDielectric(_) => true,
            Bsdf::Principled(p) => p.transmission > 0.0 && p.metallic < 1.0,
            Bsdf::Lambert { .. }
            | Bsdf::Mirror { .. }
            | Bsdf::Glass { .. }
            | Bsdf::RoughConductor(_)
            | Bsdf::RoughMirror(_)
            | Bsdf::Plastic(_)
            | Bsdf::Black => false,
        }
    }

    /// The relative index of refraction `η_t/η_i` of a transmission from
    /// `wo` to `wi` (local), 1 for anything else.
    #[inline]
    pub fn transmission_eta(&self, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            Bsdf::Glass { eta } if wo.z * wi.z < 0.0 => {
                if wo.z > 0.0 {
                    *eta
                } else {
                    1.0 / *eta
                }
            }
            Bsdf::RoughDielectric(d) => d.transmission_eta(wo, wi),
            Bsdf::Principled(p) => p.transmission_eta(wo, wi),
            Bsdf::Glass { .. }
            | Bsdf::Lambert { .. }
            | Bsdf::Mirror { .. }
            | Bsdf::RoughConductor(_)
            | Bsdf::RoughMirror(_)
            | Bsdf::Plastic(_)
            | Bsdf::Black => 1.0,
        }
    }

    /// The reflectance an albedo AOV shows: the diffuse albedo, the
    /// mirror's reflectance, the conductor's normal-incidence Fresnel
    /// reflectance, the base colour, 1 for dielectrics (and for the black
    /// BSDF, which no surface of the path tracer produces).
    #[inline]
    pub fn albedo(&self) -> Vec3 {
        match self {
            Bsdf::Lambert { albedo } => *albedo,
            Bsdf::Mirror { reflectance } => *reflectance,
            Bsdf::RoughMirror(m) => m.reflectance,
            Bsdf::RoughConductor(c) => c.fresnel(1.0),
            Bsdf::Plastic(p) => p.albedo,
            Bsdf::Principled(p) => p.base,
            Bsdf::Glass { .. } | Bsdf::RoughDielectric(_) | Bsdf::Black => Vec3::ONE,
        }
    }

    /// `f(wo, wi)` (local frame), 1/sr, and the solid-angle density of
    /// [`Bsdf::sample`] producing `wi`. Zero for deltas.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        match self {
            Bsdf::Lambert { albedo } => diffuse::eval(*albedo, wo, wi),
            Bsdf::RoughConductor(c) => c.eval(wo, wi),
            Bsdf::RoughMirror(m) => m.eval(wo, wi),
            Bsdf::RoughDielectric(d) => d.eval(wo, wi),
            Bsdf::Plastic(p) => p.eval(wo, wi),
            Bsdf::Principled(p) => p.eval(wo, wi),
            // Delta lobes: zero for any given pair of directions.
            Bsdf::Mirror { .. } | Bsdf::Glass { .. } | Bsdf::Black => (Vec3::ZERO, 0.0),
        }
    }

    /// Samples `wi` given `wo` (local). `u1` picks a lobe, `u2` the
    /// direction. `None` if nothing scatters.
    #[inline]
    pub fn sample(&self, wo: Vec3, u1: f32, u2: Vec2) -> Option<BsdfSample> {
        match *self {
            Bsdf::Lambert { albedo } => diffuse::sample(albedo, wo, u2),
            Bsdf::Mirror { reflectance } => Some(mirror::sample(reflectance, wo)),
            Bsdf::Glass { eta } => glass::sample(eta, wo, u1),
            Bsdf::RoughConductor(c) => c.sample(wo, u2),
            Bsdf::RoughMirror(m) => m.sample(wo, u2),
            Bsdf::RoughDielectric(d) => d.sample(wo, u1, u2),
            Bsdf::Plastic(p) => p.sample(wo, u1, u2),
            Bsdf::Principled(p) => p.sample(wo, u1, u2),
            Bsdf::Black => None,
        }
    }
}

impl Bsdf<'_> {
    /// Path regularisation (`[render] filter_glossy`, Kaplanyan and
    /// Dachsbacher 2013; Cycles' "Filter Glossy"): every GGX lobe is
    /// widened to at least perceptual roughness `min_roughness` ∈ [0, 1]
    /// (α ≥ `min_roughness²`): rough metals and dielectrics, the coatings
    /// of plastic and principled (whose albedo tables follow the new
    /// roughness). The perfectly specular BSDFs become their rough
    /// counterparts at `min_roughness`: smooth glass the rough dielectric
    /// of the same ior, the mirror a [`RoughMirror`] of the same
    /// reflectance (each is the other's smooth limit); below α = 1e-3
    /// (`min_roughness` < 0.032) they stay deltas. Lambert and black are
    /// unchanged. The integrator applies it after a non-delta bounce.
    pub fn regularize(&mut self, min_roughness: f32) {
        let r = min_roughness.clamp(0.0, 1.0);
        let min = Ggx::from_roughness(r);
        let widen = |g: &mut Ggx| g.alpha = g.alpha.max(min.alpha);
        match self {
            Bsdf::Lambert { .. } | Bsdf::Black => {}
            Bsdf::Mirror { reflectance } if !min.is_smooth() => {
                *self = Bsdf::RoughMirror(RoughMirror {
                    ggx: min,
                    reflectance: *reflectance,
                });
            }
            Bsdf::Glass { eta } if !min.is_smooth() => {
                *self = Bsdf::RoughDielectric(RoughDielectric {
                    ggx: min,
                    eta: *eta,
                    thin: false,
                });
            }
            Bsdf::Mirror { .. } | Bsdf::Glass { .. } => {}
            Bsdf::RoughConductor(c) => widen(&mut c.ggx),
            Bsdf::RoughDielectric(d) => widen(&mut d.ggx),
            Bsdf::RoughMirror(m) => widen(&mut m.ggx),
            Bsdf::Plastic(p) => {
                p.roughness = p.roughness.max(r);
                p.ggx = plastic::coat_ggx(p.roughness);
            }
            Bsdf::Principled(p) => {
                p.roughness = p.roughness.max(r);
                p.ggx = plastic::coat_ggx(p.roughness);
            }
        }
    }
}

/// The local shading frame at a hit.
pub fn shading_frame(ns: Vec3) -> Frame {
    Frame::from_normal(ns)
}
