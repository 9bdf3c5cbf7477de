//! `principled`: glTF 2.0's metallic–roughness material (glTF 2.0
//! specification, appendix B), with `KHR_materials_transmission`,
//! `KHR_materials_ior` and `KHR_materials_emissive_strength`.
//!
//! Parameters ([`PrincipledParams`]) are each a factor times an optional
//! texture, as glTF's: `base_color` (linear RGB), `metallic`,
//! `roughness` (perceptual, α = roughness²), `transmission` (each one
//! channel of a texture, [`Channel`]: glTF packs roughness in G and
//! metallic in B), `ior`, `emission` × `emission_strength`
//! (W·m⁻²·sr⁻¹), and a tangent-space `normal_map`.
//!
//! The BSDF, as appendix B's
//! `mix(dielectric_brdf, metal_brdf, metallic)` with the dielectric split
//! by `transmission`:
//! - metal (weight `metallic`): GGX reflection with Schlick's Fresnel
//!   `F0 = base_color` (glTF's `conductor_fresnel`);
//! - opaque dielectric (weight `(1 − metallic)(1 − transmission)`): GGX
//!   reflection with exact dielectric Fresnel of `ior` over a Lambertian
//!   base of albedo `base_color` that receives the energy the specular
//!   layer does not reflect: [`super::plastic`]'s
//!   `(1 − E(μo))(1 − E(μi)) / (1 − E_avg)` in place of glTF's
//!   `(1 − F(v·h))` (the glTF form gains energy at high roughness; this one
//!   never exceeds 1);
//! - transmission (weight `(1 − metallic) transmission`):
//!   [`super::rough_dielectric`] with the transmitted part tinted by
//!   `base_color`; refracting, or thin-walled when `thin` (glTF without
//!   `KHR_materials_volume` is thin-walled).
//!
//! Exact dielectric Fresnel replaces glTF's Schlick approximation for the
//! dielectric lobes (they differ by under 0.01 for ior 1.5). Roughness 0 is
//! clamped to α = 1e-3 (sharp lobes, never deltas), so the whole BSDF is
//! light-sampled. Seen from inside a transmissive object, the opaque lobes
//! reflect as from outside (a two-sided approximation).

use super::microfacet::{AlbedoTable, Ggx, fresnel_schlick};
use super::microfacet::{flip_z, up, upper};
use super::plastic::{base_eval, coat_eval, coat_ggx, coat_sample};
use super::rough_dielectric::RoughDielectric;
use super::{BsdfSample, TextureId};
use crate::geometry::Frame;
use crate::sampling::warp;
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// A channel of a texture, for scalar parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    R,
    G,
    B,
}

impl crate::params::Kind for Channel {
    const NAMES: &'static [&'static str] = Channel::NAMES;
    fn from_name(name: &str) -> Option<Self> {
        Channel::from_name(name)
    }
    fn name(self) -> &'static str {
        Channel::name(self)
    }
}

impl Channel {
    pub const NAMES: &'static [&'static str] = &["r", "g", "b"];
    pub const ALL: [Channel; 3] = [Channel::R, Channel::G, Channel::B];

    /// The channel of a name of [`Channel::NAMES`].
    pub fn from_name(name: &str) -> Option<Channel> {
        Self::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Self::ALL[i])
    }

    /// Its name in the scene file.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    #[inline]
    pub fn of(self, c: Vec3) -> f32 {
        match self {
            Channel::R => c.x,
            Channel::G => c.y,
            Channel::B => c.z,
        }
    }
}

/// A colour: `factor × texture(uv)` (the texture's RGB; 1 without one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColorParam {
    pub factor: Vec3,
    pub texture: Option<TextureId>,
}

impl ColorParam {
    pub fn value(v: Vec3) -> Self {
        Self {
            factor: v,
            texture: None,
        }
    }

    #[inline]
    pub fn eval(&self, texture: &impl Fn(TextureId) -> Vec3) -> Vec3 {
        match self.texture {
            None => self.factor,
            Some(t) => self.factor * texture(t),
        }
    }
}

/// A scalar: `factor × texture(uv)[channel]` (1 without a texture).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarParam {
    pub factor: f32,
    pub texture: Option<(TextureId, Channel)>,
}

impl ScalarParam {
    pub fn value(v: f32) -> Self {
        Self {
            factor: v,
            texture: None,
        }
    }

    #[inline]
    pub fn eval(&self, texture: &impl Fn(TextureId) -> Vec3) -> f32 {
        match self.texture {
            None => self.factor,
            Some((t, c)) => self.factor * c.of(texture(t)),
        }
    }
}

/// A tangent-space normal map (OpenGL / glTF convention): the texel's
/// RGB in [0, 1] (linear data, not colour) maps to
/// `n = normalize(((2r − 1)·scale, (2g − 1)·scale, 2b − 1))` in the frame
/// (∂p/∂u, ∂p/∂v, shading normal) of dofray's uv (v up; red along
/// increasing u, green along increasing v), or of a mesh's vertex
/// tangents (red along `t`, green along `w · (n × t)`: [`crate::geometry::shapes::Hit::dpdu`]).
/// glTF's `normalTexture.scale` is `scale`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMap {
    pub texture: TextureId,
    pub scale: f32,
}

/// The parameters of a principled material (defaults: glTF's, with
/// `thin = false`, no emission, no normal map).
#[derive(Clone, Debug, PartialEq)]
pub struct PrincipledParams {
    /// Linear RGB in [0, 1] (clamped at the hit). Default 1.
    pub base_color: ColorParam,
    /// In [0, 1] (clamped at the hit). Default 1.
    pub metallic: ScalarParam,
    /// Perceptual roughness in [0, 1] (clamped at the hit), α = r².
    /// Default 1.
    pub roughness: ScalarParam,
    /// Fraction of the dielectric base that transmits, [0, 1]. Default 0.
    pub transmission: ScalarParam,
    /// Index of refraction, inside over outside, > 0 (1 makes the
    /// specular layer vanish). Default 1.5.
    pub ior: f32,
    /// Transmission is thin-walled (no refraction). Default false.
    pub thin: bool,
    /// Emitted radiance per unit strength, linear RGB. Default 0.
    pub emission: ColorParam,
    /// Multiplier of `emission`, giving W·m⁻²·sr⁻¹. Default 1.
    pub emission_strength: f32,
    pub normal_map: Option<NormalMap>,
}

impl Default for PrincipledParams {
    fn default() -> Self {
        Self {
            base_color: ColorParam::value(Vec3::ONE),
            metallic: ScalarParam::value(1.0),
            roughness: ScalarParam::value(1.0),
            transmission: ScalarParam::value(0.0),
            ior: 1.5,
            thin: false,
            emission: ColorParam::value(Vec3::ZERO),
            emission_strength: 1.0,
            normal_map: None,
        }
    }
}

/// A principled material: its parameters and the constants derived from
/// them once (the specular layer's albedo table for `ior`).
#[derive(Clone, Debug, PartialEq)]
pub struct Principled {
    params: PrincipledParams,
    table: Arc<AlbedoTable>,
}

impl Principled {
    /// The material of `params` (the caller validates the ranges; values
    /// outside them are clamped at the hit, an `ior` ≤ 0 or non-finite is
    /// replaced by 1.5).
    pub fn new(mut params: PrincipledParams) -> Self {
        if !(params.ior.is_finite() && params.ior > 0.0) {
            params.ior = 1.5;
        }
        let table = AlbedoTable::shared(params.ior);
        Self { params, table }
    }

    pub fn params(&self) -> &PrincipledParams {
        &self.params
    }

    /// Whether it emits at all (non-zero emission factor and strength).
    pub fn emits(&self) -> bool {
        self.params.emission.factor.max_element() > 0.0 && self.params.emission_strength > 0.0
    }

    /// Emitted radiance at a hit, W·m⁻²·sr⁻¹ (front face only: the caller
    /// checks the side).
    #[inline]
    pub fn emission(&self, texture: &impl Fn(TextureId) -> Vec3) -> Vec3 {
        self.params.emission.eval(texture) * self.params.emission_strength
    }

    /// Whether the frame must keep the outward normal (refracting
    /// transmission can happen).
    #[inline]
    pub fn keeps_outward_normal(&self) -> bool {
        !self.params.thin && self.params.transmission.factor > 0.0
    }

    /// The shading normal after the normal map (if any): `ns` unchanged
    /// without one, or where the tangents are degenerate or the mapped
    /// normal falls below the geometric surface `ng`.
    #[inline]
    pub fn shading_normal(
        &self,
        texture: &impl Fn(TextureId) -> Vec3,
        ng: Vec3,
        ns: Vec3,
        dpdu: Vec3,
        dpdv: Vec3,
    ) -> Vec3 {
        let Some(nm) = self.params.normal_map else {
            return ns;
        };
        let t = texture(nm.texture) * 2.0 - Vec3::ONE;
        let local = Vec3::new(t.x * nm.scale, t.y * nm.scale, t.z);
        let Some(local) = local.try_normalize() else {
            return ns;
        };
        let frame = match (dpdu - ns * ns.dot(dpdu)).try_normalize() {
            Some(s) => {
                let b = dpdv - ns * ns.dot(dpdv) - s * s.dot(dpdv);
                // Mirrored uvs: ∂p/∂v on the other side of s × n.
                let t = ns.cross(s);
                let t = if b.dot(t) < 0.0 { -t } else { t };
                Frame { s, t, n: ns }
            }
            None => Frame::from_normal(ns),
        };
        match frame.to_world(local).try_normalize() {
            Some(n) if n.dot(ng) > 0.0 => n,
            _ => ns,
        }
    }

    /// The BSDF at a hit with textures evaluated by `texture`.
    #[inline]
    pub fn bsdf(&self, texture: &impl Fn(TextureId) -> Vec3) -> PrincipledBsdf<'_> {
        let p = &self.params;
        let roughness = p.roughness.eval(texture).clamp(0.0, 1.0);
        PrincipledBsdf {
            base: p.base_color.eval(texture).clamp(Vec3::ZERO, Vec3::ONE),
            metallic: p.metallic.eval(texture).clamp(0.0, 1.0),
            transmission: p.transmission.eval(texture).clamp(0.0, 1.0),
            roughness,
            ggx: coat_ggx(roughness),
            thin: p.thin,
            table: &self.table,
        }
    }
}

/// The principled BSDF at a point, parameters evaluated.
#[derive(Clone, Copy, Debug)]
pub struct PrincipledBsdf<'a> {
    pub base: Vec3,
    pub metallic: f32,
    pub transmission: f32,
    pub roughness: f32,
    pub ggx: Ggx,
    pub thin: bool,
    pub table: &'a AlbedoTable,
}

/// Lobe selection probabilities for one `wo`.
struct Lobes {
    metal: f32,
    coat: f32,
    base: f32,
    trans: f32,
}

impl PrincipledBsdf<'_> {
    #[inline]
    fn dielectric(&self) -> RoughDielectric {
        RoughDielectric {
            ggx: self.ggx,
            eta: self.table.eta,
            thin: self.thin,
        }
    }

    /// Lobe weights `(metal, opaque dielectric, transmission)`.
    #[inline]
    fn weights(&self) -> (f32, f32, f32) {
        let d = 1.0 - self.metallic;
        (
            self.metallic,
            d * (1.0 - self.transmission),
            d * self.transmission,
        )
    }

    #[inline]
    fn lobes(&self, mu_o: f32) -> Lobes {
        let (wm, wd, wt) = self.weights();
        let e = self.table.e(mu_o, self.roughness);
        let mean = (self.base.x + self.base.y + self.base.z) / 3.0;
        let (m, c, b, t) = (wm, wd * e, wd * (1.0 - e) * mean, wt);
        let sum = m + c + b + t;
        if sum > 0.0 {
            Lobes {
                metal: m / sum,
                coat: c / sum,
                base: b / sum,
                trans: t / sum,
            }
        } else {
            Lobes {
                metal: 0.0,
                coat: 1.0,
                base: 0.0,
                trans: 0.0,
            }
        }
    }

    /// The relative ior of a transmission from `wo` to `wi` (1 otherwise).
    #[inline]
    pub fn transmission_eta(&self, wo: Vec3, wi: Vec3) -> f32 {
        if self.transmission > 0.0 && self.metallic < 1.0 {
            self.dielectric().transmission_eta(wo, wi)
        } else {
            1.0
        }
    }

    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if wo.z == 0.0 || wi.z == 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let (wm, wd, wt) = self.weights();
        let lobes = self.lobes(wo.z.abs());
        let (mut f, mut pdf) = (Vec3::ZERO, 0.0);
        if wo.z * wi.z > 0.0 {
            let (o, i) = (up(wo), up(wi));
            let (fc, pc) = coat_eval(&self.ggx, self.table.eta, o, i);
            if wm > 0.0
                && let Some(m) = (o + i).try_normalize()
            {
                let g = &self.ggx;
                let fm = fresnel_schlick(o.dot(m), self.base)
                    * (g.d(m) * g.g2(o, i) / (4.0 * o.z * i.z));
                f += wm * fm;
            }
            if wd > 0.0 {
                f += wd
                    * (Vec3::splat(fc)
                        + base_eval(self.table, self.roughness, self.base, o.z, i.z));
            }
            pdf += (lobes.metal + lobes.coat) * pc + lobes.base * warp::cosine_hemisphere_pdf(i.z);
        }
        if wt > 0.0 {
            let (ft, pt) = self.dielectric().eval(wo, wi);
            let tint = if wo.z * wi.z < 0.0 {
                self.base
            } else {
                Vec3::ONE
            };
            f += wt * ft * tint;
            pdf += lobes.trans * pt;
        }
        (f, pdf)
    }

    #[inline]
    pub fn sample(&self, wo: Vec3, u1: f32, u: Vec2) -> Option<BsdfSample> {
        let (o, s) = upper(wo)?;
        let l = self.lobes(o.z);
        let wi = if u1 < l.metal + l.coat {
            flip_z(coat_sample(&self.ggx, o, u)?, s)
        } else if u1 < l.metal + l.coat + l.base {
            flip_z(warp::square_to_cosine_hemisphere(u), s)
        } else {
            let u1 = ((u1 - (1.0 - l.trans)) / l.trans.max(1e-12)).clamp(0.0, 1.0 - f32::EPSILON);
            self.dielectric().sample(wo, u1, u)?.wi
        };
        BsdfSample::from_mixture(wi, self.eval(wo, wi))
    }
}
