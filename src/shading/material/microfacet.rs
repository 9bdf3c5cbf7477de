//! The GGX (Trowbridge–Reitz) microfacet distribution, Smith masking,
//! visible-normal sampling, and the Fresnel terms of dielectrics and
//! conductors. Local shading frame: the macro normal is +z.
//!
//! Formulas follow pbrt-v4 (`TrowbridgeReitzDistribution`, `FrDielectric`,
//! `FrComplex`) and Heitz 2018, "Sampling the GGX Distribution of Visible
//! Normals". Roughness conventions: the scene's `roughness` r ∈ [0, 1] is
//! perceptual, `α = r²`.

use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::f32::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

/// Below this α a distribution is treated as a perfect specular surface
/// (a Dirac delta), as pbrt-v4's `EffectivelySmooth`.
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// Isotropic GGX with width `alpha` (α = roughness²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ggx {
    pub alpha: f32,
}

impl Ggx {
    /// The distribution of perceptual roughness `roughness` ∈ [0, 1]:
    /// `α = roughness²`.
    pub fn from_roughness(roughness: f32) -> Self {
        Self {
            alpha: roughness * roughness,
        }
    }

    /// True when α is below [`SMOOTH_ALPHA`]: a perfect mirror / smooth
    /// interface.
    #[inline]
    pub fn is_smooth(&self) -> bool {
        self.alpha < SMOOTH_ALPHA
    }

    /// Normal distribution `D(m) = 1 / (π α² (m.x²/α² + m.y²/α² + m.z²)²)`,
    /// 1/sr, for a unit microfacet normal `m` with `m.z > 0`; 0 below.
    #[inline]
    pub fn d(&self, m: Vec3) -> f32 {
        if m.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let t = (m.x * m.x + m.y * m.y) / a2 + m.z * m.z;
        1.0 / (PI * a2 * t * t)
    }

    /// Smith's `Λ(w) = (√(1 + α² tan²θ) − 1) / 2`.
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        if cos2 <= 0.0 {
            return f32::INFINITY;
        }
        let tan2 = (w.x * w.x + w.y * w.y) / cos2;
        let at2 = self.alpha * self.alpha * tan2;
        // (√(1+x) − 1)/2 = x / (2(√(1+x) + 1)), no cancellation for small x.
        at2 / (2.0 * ((1.0 + at2).sqrt() + 1.0))
    }

    /// Masking `G1(w) = 1 / (1 + Λ(w))`.
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking–shadowing `G2 = 1 / (1 + Λ(wo) + Λ(wi))`.
    #[inline]
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Density of visible normals seen from `w`:
    /// `D_w(m) = G1(w) · max(0, w·m) · D(m) / |cos θ_w|`, 1/sr.
    #[inline]
    pub fn pdf_visible(&self, w: Vec3, m: Vec3) -> f32 {
        let cos = w.z.abs();
        if cos == 0.0 {
            return 0.0;
        }
        self.g1(w) * w.dot(m).abs() * self.d(m) / cos
    }

    /// Density of the mirror reflection of `wo` about a visible normal
    /// `m` seen from `wo`, per solid angle of the reflected direction:
    /// `D_wo(m) / (4c)`, `c = wo·m` (1/sr).
    #[inline]
    pub fn pdf_reflect(&self, wo: Vec3, m: Vec3, c: f32) -> f32 {
        self.pdf_visible(wo, m) / (4.0 * c)
    }

    /// Samples a visible normal from `w` (either hemisphere: the density
    /// is that of `w` mirrored to +z), `u ∈ [0,1)²`: pbrt-v4's `Sample_wm`
    /// (Heitz 2018). The result has `m.z > 0`.
    #[inline]
    pub fn sample_visible(&self, w: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        let mut wh = Vec3::new(a * w.x, a * w.y, w.z).normalize();
        if wh.z < 0.0 {
            wh = -wh;
        }
        let t1 = if wh.z < 0.99999 {
            Vec3::Z.cross(wh).normalize()
        } else {
            Vec3::X
        };
        let t2 = wh.cross(t1);
        // Uniform disk (polar), then warp to the visible hemisphere.
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let (px, mut py) = (r * phi.cos(), r * phi.sin());
        let h = (1.0 - px * px).max(0.0).sqrt();
        let s = 0.5 * (1.0 + wh.z);
        py = (1.0 - s) * h + s * py;
        let pz = (1.0 - px * px - py * py).max(0.0).sqrt();
        let nh = t1 * px + t2 * py + wh * pz;
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-6)).normalize()
    }
}

/// Mirror reflection of `wo` about the unit normal `m`.
#[inline]
pub fn reflect(wo: Vec3, m: Vec3) -> Vec3 {
    2.0 * wo.dot(m) * m - wo
}

/// Refraction of `wo` through a surface with unit normal `m` and relative
/// ior `eta` (inside over outside, the outside on `m`'s side). Returns the
/// refracted direction and the relative ior `η_t/η_i` it used, or `None`
/// under total internal reflection (pbrt-v4's `Refract`).
#[inline]
pub fn refract(wo: Vec3, m: Vec3, eta: f32) -> Option<(Vec3, f32)> {
    let (mut cos_i, mut eta, mut n) = (m.dot(wo), eta, m);
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
        n = -n;
    }
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((-wo / eta + (cos_i / eta - cos_t) * n, eta))
}

/// Unpolarized Fresnel reflectance of a smooth dielectric interface.
/// `cos_i` ≥ 0 is the cosine on the incident side, `eta` = n_t / n_i.
/// Returns 1 under total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// [`fresnel_dielectric`] for a signed cosine: `cos_i < 0` means the
/// incident direction is inside (`eta` = inside over outside), as
/// pbrt-v4's `FrDielectric`.
#[inline]
pub fn fresnel_dielectric_signed(cos_i: f32, eta: f32) -> f32 {
    if cos_i < 0.0 {
        fresnel_dielectric(-cos_i, 1.0 / eta)
    } else {
        fresnel_dielectric(cos_i, eta)
    }
}

/// A complex number, for the conductor Fresnel term.
#[derive(Clone, Copy, Debug)]
struct C {
    re: f32,
    im: f32,
}

impl C {
    fn new(re: f32, im: f32) -> Self {
        Self { re, im }
    }
    fn add(self, o: C) -> C {
        C::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: C) -> C {
        C::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: C) -> C {
        C::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn div(self, o: C) -> C {
        let d = o.re * o.re + o.im * o.im;
        C::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    fn norm(self) -> f32 {
        self.re * self.re + self.im * self.im
    }
    /// Principal square root.
    fn sqrt(self) -> C {
        let n = self.norm().sqrt();
        if n == 0.0 {
            return C::new(0.0, 0.0);
        }
        let t1 = (0.5 * (n + self.re.abs())).sqrt();
        let t2 = 0.5 * self.im / t1;
        if self.re >= 0.0 {
            C::new(t1, t2)
        } else {
            C::new(t2.abs(), t1.copysign(self.im))
        }
    }
}

/// Fresnel reflectance of a conductor of complex ior `eta + i·k`
/// (relative to the outside), `cos_i` ∈ [0, 1] (pbrt-v4's `FrComplex`).
pub fn fresnel_complex(cos_i: f32, eta: f32, k: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let e = C::new(eta, k);
    let ci = C::new(cos_i, 0.0);
    let sin2_i = C::new(1.0 - cos_i * cos_i, 0.0);
    let sin2_t = sin2_i.div(e.mul(e));
    let cos_t = C::new(1.0, 0.0).sub(sin2_t).sqrt();
    let r_parl = e.mul(ci).sub(cos_t).div(e.mul(ci).add(cos_t));
    let r_perp = ci.sub(e.mul(cos_t)).div(ci.add(e.mul(cos_t)));
    0.5 * (r_parl.norm() + r_perp.norm())
}

/// [`fresnel_complex`] per RGB channel.
#[inline]
pub fn fresnel_complex_rgb(cos_i: f32, eta: Vec3, k: Vec3) -> Vec3 {
    Vec3::new(
        fresnel_complex(cos_i, eta.x, k.x),
        fresnel_complex(cos_i, eta.y, k.y),
        fresnel_complex(cos_i, eta.z, k.z),
    )
}

/// Schlick's approximation `F0 + (1 − F0)(1 − cos)⁵` (glTF's metal).
#[inline]
pub fn fresnel_schlick(cos_i: f32, f0: Vec3) -> Vec3 {
    let m = (1.0 - cos_i.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * m
}

/// Gulbrandsen 2014, "Artist Friendly Metallic Fresnel" (JCGT 3(4)):
/// the complex ior `(n, k)` per channel whose normal-incidence
/// reflectance is `r` (the colour) and whose edge tint is `g`, both in
/// [0, 1] (r is clamped below 0.9999 so that k stays finite).
pub fn gulbrandsen_eta_k(r: Vec3, g: Vec3) -> (Vec3, Vec3) {
    let one = |r: f32, g: f32| {
        let r = r.clamp(0.0, 0.9999);
        let sr = r.sqrt();
        let n_min = (1.0 - r) / (1.0 + r);
        let n_max = (1.0 + sr) / (1.0 - sr);
        let n = g * n_min + (1.0 - g) * n_max;
        let k2 = ((n + 1.0) * (n + 1.0) * r - (n - 1.0) * (n - 1.0)) / (1.0 - r);
        (n, k2.max(0.0).sqrt())
    };
    let (a, b, c) = (one(r.x, g.x), one(r.y, g.y), one(r.z, g.z));
    (Vec3::new(a.0, b.0, c.0), Vec3::new(a.1, b.1, c.1))
}

/// The directional albedo of GGX reflection off a dielectric of relative
/// ior `eta` (seen from the outside), `E(μ, r) = ∫ f_spec cos θ_i dω_i`,
/// tabulated over `μ = cos θ_o` and the perceptual roughness `r`, and its
/// cosine-weighted mean `E_avg(r) = 2∫ E(μ, r) μ dμ`. The layered
/// materials ([`super::plastic`], [`super::principled`]) give their
/// diffuse base the energy the coating does not reflect,
/// `(1 − E(μ_o))(1 − E(μ_i)) / (1 − E_avg)` (Kulla & Conty 2017's
/// albedo scaling), so that reflection never exceeds 1.
///
/// Computed once per ior (64 × 32 nodes over √μ and √r, each a 32×32
/// stratified estimate over visible normals, whose error is below 1e-3).
/// The GGX width is clamped to α ≥ 1e-3 as the layered materials' coating
/// is ([`super::plastic::coat_ggx`]).
#[derive(Clone, Debug, PartialEq)]
pub struct AlbedoTable {
    pub eta: f32,
    e: Vec<f32>,
    e_avg: Vec<f32>,
}

const TABLE_MU: usize = 64;
const TABLE_R: usize = 32;

impl AlbedoTable {
    /// The table for `eta`, computed once per process and shared by every
    /// material of that ior (an imported asset has many materials of one
    /// ior; each table costs about 0.3 M microfacet samples).
    pub fn shared(eta: f32) -> Arc<Self> {
        static CACHE: OnceLock<Mutex<HashMap<u32, Arc<AlbedoTable>>>> = OnceLock::new();
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        if let Some(t) = cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&eta.to_bits())
        {
            return t.clone();
        }
        // Computed outside the lock; a race computes the same table twice.
        let t = Arc::new(Self::new(eta));
        cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(eta.to_bits())
            .or_insert(t)
            .clone()
    }

    pub fn new(eta: f32) -> Self {
        let mut e = vec![0.0; TABLE_MU * TABLE_R];
        for j in 0..TABLE_R {
            // Nodes at r = y², μ = x² (x, y uniform): dense near smooth
            // and near grazing, where E changes fastest.
            let y = j as f32 / (TABLE_R - 1) as f32;
            let g = Ggx {
                alpha: (y * y * y * y).max(SMOOTH_ALPHA),
            };
            for i in 0..TABLE_MU {
                let x = i as f32 / (TABLE_MU - 1) as f32;
                let mu = (x * x).max(1e-4);
                e[j * TABLE_MU + i] = spec_albedo(g, mu, eta, 32);
            }
        }
        let mut t = Self {
            eta,
            e,
            e_avg: vec![0.0; TABLE_R],
        };
        // E_avg of the interpolated curve (what eval uses), midpoint rule.
        for j in 0..TABLE_R {
            let y = j as f32 / (TABLE_R - 1) as f32;
            let r = y * y;
            let n = 256;
            let mut s = 0.0;
            for i in 0..n {
                let mu = (i as f32 + 0.5) / n as f32;
                s += 2.0 * t.e(mu, r) * mu / n as f32;
            }
            t.e_avg[j] = s;
        }
        t
    }

    /// `E(μ, r)`, bilinear in (√μ, √r).
    #[inline]
    pub fn e(&self, mu: f32, r: f32) -> f32 {
        let x = mu.clamp(0.0, 1.0).sqrt() * (TABLE_MU - 1) as f32;
        let y = r.clamp(0.0, 1.0).sqrt() * (TABLE_R - 1) as f32;
        let (i, j) = (
            (x as usize).min(TABLE_MU - 2),
            (y as usize).min(TABLE_R - 2),
        );
        let (fx, fy) = (x - i as f32, y - j as f32);
        let at = |i: usize, j: usize| self.e[j * TABLE_MU + i];
        let a = at(i, j) + (at(i + 1, j) - at(i, j)) * fx;
        let b = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * fx;
        a + (b - a) * fy
    }

    /// `E_avg(r)`, linear in √r.
    #[inline]
    pub fn e_avg(&self, r: f32) -> f32 {
        let y = r.clamp(0.0, 1.0).sqrt() * (TABLE_R - 1) as f32;
        let j = (y as usize).min(TABLE_R - 2);
        let fy = y - j as f32;
        self.e_avg[j] + (self.e_avg[j + 1] - self.e_avg[j]) * fy
    }
}

/// `∫ f_spec cos dω_i` of GGX reflection with dielectric Fresnel at
/// `μ = cos θ_o`, by an `n × n` stratified estimate over visible normals
/// (weight `F(wo·m) · G2 / G1(wo)`).
pub fn spec_albedo(g: Ggx, mu: f32, eta: f32, n: usize) -> f32 {
    let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let mut s = 0.0f64;
    for a in 0..n {
        for b in 0..n {
            let u = Vec2::new((a as f32 + 0.5) / n as f32, (b as f32 + 0.5) / n as f32);
            let m = g.sample_visible(wo, u);
            let wi = reflect(wo, m);
            if wi.z <= 0.0 {
                continue;
            }
            let f = fresnel_dielectric(wo.dot(m), eta);
            s += (f * g.g2(wo, wi) / g.g1(wo)) as f64;
        }
    }
    (s / (n * n) as f64) as f32
}

/// `v` mirrored into the upper hemisphere.
#[inline]
pub(super) fn up(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, v.z.abs())
}

/// The head of a two-sided BSDF's sampling: `(up(wo), s)`, `s` the sign
/// of `wo.z`, to take a direction sampled in the upper hemisphere back
/// to `wo`'s side ([`flip_z`]). `None` for `wo` in the surface.
#[inline]
pub(super) fn upper(wo: Vec3) -> Option<(Vec3, f32)> {
    if wo.z == 0.0 {
        return None;
    }
    Some((up(wo), wo.z.signum()))
}

/// `v` with its z scaled by the sign `s` (±1): back to the side of the
/// `wo` that [`upper`] mirrored.
#[inline]
pub(super) fn flip_z(v: Vec3, s: f32) -> Vec3 {
    Vec3::new(v.x, v.y, v.z * s)
}

/// The half vector of a reflection from `wo` to `wi` (both in the upper
/// hemisphere): `(m, c)`, `m = normalize(wo + wi)`, `c = wo·m`. `None`
/// where `wo + wi` vanishes or `c ≤ 0` (`m` seen from its back).
#[inline]
pub(super) fn reflection_half(wo: Vec3, wi: Vec3) -> Option<(Vec3, f32)> {
    let m = (wo + wi).try_normalize()?;
    let c = wo.dot(m);
    if c <= 0.0 {
        return None;
    }
    Some((m, c))
}

/// A mirror reflection about a visible normal `m` of `g` seen from `wo`
/// (upper hemisphere), `u ∈ [0,1)²`: `(wi, c, pdf)`, `c = wo·m`, `pdf`
/// the density of `wi` ([`Ggx::pdf_reflect`], 1/sr). `None` where `wi`
/// falls below the surface or `c ≤ 0`.
#[inline]
pub(super) fn sample_reflection(g: &Ggx, wo: Vec3, u: Vec2) -> Option<(Vec3, f32, f32)> {
    let m = g.sample_visible(wo, u);
    let wi = reflect(wo, m);
    let c = wo.dot(m);
    if wi.z <= 0.0 || c <= 0.0 {
        return None;
    }
    Some((wi, c, g.pdf_reflect(wo, m, c)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ D(m) cos θ_m dω = 1 (the projected microfacet area is the macro
    /// area), by a midpoint rule over (θ, φ).
    #[test]
    fn d_is_normalized() {
        for alpha in [0.05f32, 0.2, 0.5, 1.0] {
            let g = Ggx { alpha };
            let (nt, np) = (4000, 8);
            let mut s = 0.0f64;
            for i in 0..nt {
                // θ with a substitution that resolves the narrow peak.
                let x = (i as f64 + 0.5) / nt as f64;
                let theta = x * x * std::f64::consts::FRAC_PI_2;
                let dtheta = 2.0 * x * std::f64::consts::FRAC_PI_2 / nt as f64;
                for j in 0..np {
                    let phi = (j as f64 + 0.5) / np as f64 * std::f64::consts::TAU;
                    let m = Vec3::new(
                        (theta.sin() * phi.cos()) as f32,
                        (theta.sin() * phi.sin()) as f32,
                        theta.cos() as f32,
                    );
                    s += g.d(m) as f64
                        * theta.cos()
                        * theta.sin()
                        * dtheta
                        * (std::f64::consts::TAU / np as f64);
                }
            }
            assert!((s - 1.0).abs() < 2e-3, "alpha {alpha}: {s}");
        }
    }

    #[test]
    fn fresnel_limits() {
        // Normal incidence: ((n−1)/(n+1))² = 0.04 for n = 1.5.
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-6);
        assert_eq!(fresnel_dielectric(0.5, 1.0 / 1.5), 1.0);
        // A conductor with k = 0 is a dielectric.
        for c in [0.1f32, 0.5, 0.9, 1.0] {
            assert!((fresnel_complex(c, 1.5, 0.0) - fresnel_dielectric(c, 1.5)).abs() < 1e-5);
        }
        // Normal incidence: ((n−1)² + k²)/((n+1)² + k²).
        let (n, k) = (0.2f32, 3.0f32);
        let r0 = ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
        assert!((fresnel_complex(1.0, n, k) - r0).abs() < 1e-5);
        assert!((fresnel_complex(0.0, n, k) - 1.0).abs() < 1e-4);
    }

    /// Gulbrandsen's mapping reproduces the colour at normal incidence.
    #[test]
    fn gulbrandsen_reproduces_the_colour() {
        let r = Vec3::new(0.95, 0.64, 0.54);
        let g = Vec3::new(1.0, 0.9, 0.6);
        let (eta, k) = gulbrandsen_eta_k(r, g);
        let f = fresnel_complex_rgb(1.0, eta, k);
        assert!((f - r).abs().max_element() < 1e-3, "{f}");
    }

    /// Refraction obeys Snell's law and reverses.
    #[test]
    fn refract_snell() {
        let wo = Vec3::new(0.6, 0.0, 0.8);
        let (wt, eta) = refract(wo, Vec3::Z, 1.5).unwrap();
        assert_eq!(eta, 1.5);
        assert!((wt.length() - 1.0).abs() < 1e-5);
        assert!((0.6 - 1.5 * wt.x.abs()).abs() < 1e-5 && wt.z < 0.0);
        let (back, _) = refract(wt, Vec3::Z, 1.5).unwrap();
        assert!((back - wo).length() < 1e-5);
    }
}
