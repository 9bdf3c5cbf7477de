//! A rough metal: GGX microfacet reflection with the Fresnel term of a
//! conductor of complex ior `η + i·k` (per RGB channel), sampled by
//! visible normals. Below α = 1e-3 it is the perfect mirror (a delta)
//! with that Fresnel term, as pbrt-v4's `ConductorBxDF`.
//!
//! `f(wo, wi) = D(m) · F(wo·m) · G2(wo, wi) / (4 cos θo cos θi)`,
//! `m = normalize(wo + wi)`; two-sided (the frame faces the viewer, and a
//! `wo` below the shading normal is mirrored to the upper hemisphere).

use super::BsdfSample;
use super::microfacet::{
    Ggx, flip_z, fresnel_complex_rgb, reflection_half, sample_reflection, up, upper,
};
use glam::{Vec2, Vec3};

/// Named complex iors `(name, η, k)` per RGB channel: the values of
/// Tungsten's `ComplexIorData.hpp` (Benedikt Bitterli, zlib licence),
/// measured spectra (Palik, as shipped with pbrt-v3 and Mitsuba) reduced
/// to linear Rec.709 RGB. Relative to air.
#[allow(clippy::excessive_precision)]
pub const PRESETS: &[(&str, [f32; 3], [f32; 3])] = &[
    (
        "gold",
        [0.143_119, 0.374_957, 1.442_479],
        [3.983_160, 2.385_721, 1.603_215],
    ),
    (
        "silver",
        [0.155_265, 0.116_723, 0.138_381],
        [4.828_343, 3.122_246, 2.146_950],
    ),
    (
        "copper",
        [0.200_438, 0.924_033, 1.102_212],
        [3.912_949, 2.452_848, 2.142_188],
    ),
    (
        "aluminium",
        [1.657_460, 0.880_369, 0.521_229],
        [9.223_869, 6.269_523, 4.837_001],
    ),
    (
        "chrome",
        [4.369_683, 2.916_702, 1.654_701],
        [5.206_434, 4.231_365, 3.754_947],
    ),
    (
        "mercury",
        [2.398_931, 1.440_025, 0.909_551],
        [6.327_627, 4.371_941, 3.421_790],
    ),
];

/// The BSDF at a point: the distribution and the complex ior.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughConductor {
    pub ggx: Ggx,
    pub eta: Vec3,
    pub k: Vec3,
}

impl RoughConductor {
    /// True for the mirror limit (α < 1e-3).
    #[inline]
    pub fn is_specular(&self) -> bool {
        self.ggx.is_smooth()
    }

    /// Fresnel reflectance at the cosine `c` between `wo` and the
    /// (micro)normal.
    #[inline]
    pub fn fresnel(&self, c: f32) -> Vec3 {
        fresnel_complex_rgb(c, self.eta, self.k)
    }

    /// `(f, pdf)`: zero across the surface and for the mirror limit.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if self.ggx.is_smooth() {
            return (Vec3::ZERO, 0.0);
        }
        ggx_reflection_eval(&self.ggx, |c| self.fresnel(c), wo, wi)
    }

    /// A visible normal `m` from `wo`, `wi` its mirror direction; weight
    /// `F(wo·m) · G2 / G1(wo)`. The mirror limit returns the delta with
    /// weight `F(cos θo)`.
    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        if self.ggx.is_smooth() {
            return Some(BsdfSample {
                wi: Vec3::new(-wo.x, -wo.y, wo.z),
                weight: self.fresnel(wo.z.abs()),
                pdf: 1.0,
                specular: true,
            });
        }
        ggx_reflection_sample(&self.ggx, |c| self.fresnel(c), wo, u)
    }
}

/// GGX reflection with the Fresnel term `fresnel(wo·m)` (rough metal, and
/// the regularised mirror of [`super::mirror::RoughMirror`]): `(f, pdf)`,
/// two-sided, zero across the surface. `ggx` must not be smooth.
#[inline]
pub(super) fn ggx_reflection_eval(
    g: &Ggx,
    fresnel: impl Fn(f32) -> Vec3,
    wo: Vec3,
    wi: Vec3,
) -> (Vec3, f32) {
    if wo.z * wi.z <= 0.0 {
        return (Vec3::ZERO, 0.0);
    }
    let (wo, wi) = (up(wo), up(wi));
    let Some((m, c)) = reflection_half(wo, wi) else {
        return (Vec3::ZERO, 0.0);
    };
    let f = fresnel(c) * (g.d(m) * g.g2(wo, wi) / (4.0 * wo.z * wi.z));
    (f, g.pdf_reflect(wo, m, c))
}

/// Samples [`ggx_reflection_eval`]'s lobe: a visible normal `m` from `wo`,
/// `wi` its mirror direction, weight `F(wo·m) · G2 / G1(wo)`. `ggx` must
/// not be smooth; `wo.z != 0`.
#[inline]
pub(super) fn ggx_reflection_sample(
    g: &Ggx,
    fresnel: impl Fn(f32) -> Vec3,
    wo: Vec3,
    u: Vec2,
) -> Option<BsdfSample> {
    let (wo_up, s) = upper(wo)?;
    let (wi, c, pdf) = sample_reflection(g, wo_up, u)?;
    if pdf.is_nan() || pdf <= 0.0 {
        return None;
    }
    Some(BsdfSample {
        wi: flip_z(wi, s),
        weight: fresnel(c) * (g.g2(wo_up, wi) / g.g1(wo_up)),
        pdf,
        specular: false,
    })
}
