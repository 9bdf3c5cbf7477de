//! Lens light sampling ("next-event estimation" of the lens): the
//! per-pixel choice of lights ([`LensChoice`]), the connection from a lens
//! point through the pixel's focal point to a light ([`connect_lens`])
//! and its density for the MIS weight of the camera path
//! ([`lens_connection_pdf`]). docs/camera.md, docs/sampling.md.

use super::{emitter_albedo, power_heuristic};
use crate::geometry::Ray;
use crate::scene::Scene;
use crate::shading::light::Light;
use glam::Vec3;

/// Lens light sampling culls the lights per film position when there are
/// at most this many lens lights (otherwise it picks among all by weight).
pub const LENS_CULL_MAX: usize = 64;

/// The selection weights of the lens lights for the film positions whose
/// focal points lie within `slack` (world units) of `focal` (world space):
/// each light's weight if the aperture can see it through such a point, 0
/// otherwise; returns the lights kept (bit `k` for lens light `k`) and the
/// sum of their weights, in index order. With `auto`, only the lights that
/// `"auto"` picks ([`crate::scene::LensLight::gains`]) can be kept.
/// Only for at most [`LENS_CULL_MAX`] lights.
///
/// The test (a light it keeps may still miss): the light's bounding
/// sphere (centre `c`, radius `r`) seen from `focal` is a cone of
/// half-angle `α = asin(r/|c − P|)` around the line from `c` through `P`;
/// that line meets the lens plane at `l_c = c + t(P − c)`, and the cone's
/// footprint lies within `|l_c − P|·sin α / cos(θ + α)` of it (law of
/// sines; `θ` the line's angle to the view axis); moving `P` by `slack`
/// moves `l_c` by at most `|t|·slack`. The light is kept if that disc
/// reaches the aperture's circumscribed circle (radius
/// `aperture_radius·max(aspect, 1)`), or if `P` is inside the sphere or the
/// cone is too wide to bound. A light dropped here can only be found by
/// lens sampling, whose MIS weight is then 1: culling changes the noise,
/// never the mean.
pub(super) fn lens_cull(scene: &Scene, focal: Vec3, slack: f32, auto: bool) -> (u64, f32) {
    let cam = &scene.camera;
    let reach = cam.lens_reach();
    let pc = cam.frame.to_camera_point(focal);
    let (mut kept, mut total) = (0u64, 0.0f32);
    for (k, ll) in scene.lens_lights.iter().take(LENS_CULL_MAX).enumerate() {
        if auto && !ll.gains {
            continue;
        }
        let cc = ll.center_camera;
        let d = (cc - pc).length();
        let keep =
            if d <= ll.radius + slack || (cc.z - pc.z).abs() <= 1e-6 * (cc.z.abs() + pc.z.abs()) {
                true
            } else {
                let t = cc.z / (cc.z - pc.z);
                let lc = cc + t * (pc - cc);
                let dl = (lc - pc).length();
                let (sin_a, cos_t) = (ll.radius / d, pc.z.abs() / dl.max(1e-30));
                let cos_a = (1.0 - sin_a * sin_a).max(0.0).sqrt();
                let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                let cos_ta = cos_t * cos_a - sin_t * sin_a;
                cos_ta <= 0.05
                    || lc.truncate().length() <= reach + dl * sin_a / cos_ta + t.abs() * slack
            };
        if keep {
            kept |= 1 << k;
            total += ll.weight;
        }
    }
    (kept, total)
}

/// Lens light sampling's choice of lights for one pixel: the selection
/// weights of [`Scene::lens_lights`] of the lights kept, culled once per
/// pixel (`lens_cull`, for the focal points of all film positions of the
/// pixel's filter footprint), or all of them by weight beyond
/// [`LENS_CULL_MAX`] lights. The same choice serves the connection and the
/// MIS weight of the lens-sampled path, so they agree. 16 bytes: a render
/// keeps one per pixel ([`crate::render::Progressive`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensChoice {
    /// Bit `k` set: lens light `k` can be picked (with its weight); unused
    /// when `all`.
    kept: u64,
    /// Sum of the kept lights' weights (1 when `all` and a light can be
    /// picked, else 0).
    total: f32,
    /// More than `LENS_CULL_MAX` lights: [`Scene::lens_selection`] is used.
    all: bool,
    /// `lens_light_sampling = "auto"`: only the lights it picks.
    auto: bool,
}

impl LensChoice {
    /// For the pixel whose centre's focal point is `focal` and whose film
    /// positions have focal points within `slack` (world units) of it;
    /// with `auto`, among the lights that `"auto"` picks only.
    pub fn for_pixel(scene: &Scene, focal: Vec3, slack: f32, auto: bool) -> Self {
        if scene.lens_lights.len() > LENS_CULL_MAX {
            return LensChoice {
                kept: 0,
                total: if scene.lens_selection(auto).is_some() {
                    1.0
                } else {
                    0.0
                },
                all: true,
                auto,
            };
        }
        let (kept, total) = lens_cull(scene, focal, slack, auto);
        LensChoice {
            kept,
            total,
            all: false,
            auto,
        }
    }

    /// Whether any light can be picked.
    pub fn is_empty(&self) -> bool {
        self.total <= 0.0
    }

    /// Probability of picking lens light `k`.
    fn pmf(&self, scene: &Scene, k: usize) -> f32 {
        if self.all {
            scene.lens_selection(self.auto).map_or(0.0, |s| s.pmf(k))
        } else if self.total > 0.0 && self.kept >> k & 1 == 1 {
            scene.lens_lights[k].weight / self.total
        } else {
            0.0
        }
    }

    /// Picks a lens light with `u` ∈ [0,1): `(k, u remapped to [0,1))`.
    fn pick(&self, scene: &Scene, u: f32) -> Option<(usize, f32)> {
        if self.all {
            let (k, _, ux) = scene.lens_selection(self.auto)?.sample_discrete(u);
            return Some((k, ux));
        }
        if self.total <= 0.0 {
            return None;
        }
        let target = u * self.total;
        let mut acc = 0.0;
        let mut pick = None;
        let mut bits = self.kept;
        while bits != 0 {
            let k = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let wk = scene.lens_lights[k].weight;
            pick = Some((k, ((target - acc) / wk).clamp(0.0, 1.0 - f32::EPSILON)));
            if target < acc + wk {
                break;
            }
            acc += wk;
        }
        pick
    }
}

/// Lens light sampling: the density, per world-unit² of lens area, with
/// which [`connect_lens`] picks the lens point `lens_point` whose ray
/// through the focal point `focal` first meets emitter `shape` at `q`
/// (geometric normal `n`); 0 if it cannot.
///
/// `connect_lens` picks the light (`pmf`, [`LensChoice`]), samples `q` on the
/// shape by area (`1/area`) and maps it to the lens by the central
/// projection through `focal`, whose Jacobian follows from equal solid
/// angles at `focal`: `cos θ_q dA_q / |q−P|² = cos θ_l dA_l / |l−P|²`, so
/// `pdf_lens = pmf · (1/area) · |q−P|² cos θ_l / (|l−P|² cos θ_q)`, with
/// `θ_l` the angle of the line to the view axis and `θ_q` to `n`.
#[allow(clippy::too_many_arguments)]
pub fn lens_connection_pdf(
    scene: &Scene,
    choice: &LensChoice,
    focal: Vec3,
    lens_point: Vec3,
    q: Vec3,
    n: Vec3,
    shape: u32,
) -> f32 {
    let Some(li) = scene.shape_light[shape as usize] else {
        return 0.0;
    };
    let Some(k) = scene.lens_light_of[li as usize] else {
        return 0.0;
    };
    let pmf = choice.pmf(scene, k as usize);
    let area = scene.primitives.shape_area(shape);
    let (dq, dl) = (q - focal, lens_point - focal);
    let (d2q, d2l) = (dq.length_squared(), dl.length_squared());
    if pmf <= 0.0 || area <= 0.0 || d2l <= 0.0 {
        return 0.0;
    }
    let dir = dl / d2l.sqrt();
    let cos_l = dir.dot(scene.camera.frame.forward).abs();
    let cos_q = n.dot(dir).abs();
    if cos_q <= 1e-7 {
        return 0.0;
    }
    pmf / area * d2q * cos_l / (d2l * cos_q)
}

/// Lens light sampling ("next-event estimation" of the lens): a second
/// estimate of the emission a camera sample sees directly, for the small
/// bright lights whose bokeh discs lens sampling fills slowly (each pixel
/// of the disc sees the light through a small part of the aperture).
///
/// For the film position with focal point `focal` it picks an area light
/// that the aperture can see through `focal` (the pixel's [`LensChoice`],
/// by weight, with `u.x`, remapped) and a point `q` on it by area (`u`), finds the lens point `l` on the line from `q` through
/// `focal` (the only lens point whose ray reaches `q` through this pixel),
/// and if `l` lies in the aperture, `q`'s front face looks at `l` and
/// nothing lies between them (a shadow ray), the estimate is
/// `weight(l) · Lₑ · pdf_lens(l) / pdf_conn(l)` times the power-heuristic
/// weight of the connection, `pdf_conn² / (pdf_conn² + pdf_lens²)`, where
/// `pdf_lens` is the camera's own lens density and `pdf_conn` is
/// [`lens_connection_pdf`]. The lens-sampled path weighs the emission it
/// sees at its first vertex with the complementary weight (see [`super::trace`]),
/// so the sum is unbiased. The same estimate with the emitter's guide
/// albedo ([`emitter_albedo`]) in place of `Lₑ` and without the camera's
/// weight is the connection's share of the albedo guide: a bokeh disc is
/// then in the guide as it is in the beauty, clean, and the denoiser keeps
/// its edge (the lens-sampled path's first-vertex emitter albedo takes the
/// complementary weight likewise).
pub struct LensConnection {
    /// Weighted radiance, camera weight included.
    pub radiance: Vec3,
    /// The albedo guide's share (dimensionless).
    pub albedo: Vec3,
    /// Rays traced.
    pub rays: u32,
}
pub fn connect_lens(
    scene: &Scene,
    camera: &crate::camera::Camera,
    choice: &LensChoice,
    film: glam::Vec2,
    focal: Vec3,
    u: glam::Vec2,
) -> LensConnection {
    let none = LensConnection {
        radiance: Vec3::ZERO,
        albedo: Vec3::ZERO,
        rays: 0,
    };
    let Some((k, ux)) = choice.pick(scene, u.x) else {
        return none;
    };
    let ll = &scene.lens_lights[k];
    let Light::Area {
        shape,
        radiance,
        scale,
    } = &scene.lights[ll.light as usize]
    else {
        return none;
    };
    let ss = scene
        .primitives
        .sample_shape(*shape, glam::Vec2::new(ux, u.y));
    if ss.pdf_area <= 0.0 {
        return none;
    }
    // Camera space: the lens is the plane z = 0; l = q + t·(P − q).
    let qc = camera.frame.to_camera_point(ss.p);
    let pc = camera.frame.to_camera_point(focal);
    if qc.z <= 0.0 || (qc.z - pc.z).abs() <= 1e-6 * qc.z.max(pc.z) {
        return none;
    }
    let t = qc.z / (qc.z - pc.z);
    let l = qc + t * (pc - qc);
    let Some((lens_pdf, weight)) = camera.lens_pdf_weight(film, l.truncate()) else {
        return none;
    };
    if lens_pdf <= 0.0 || weight == Vec3::ZERO {
        return none;
    }
    let o = camera.frame.to_world_point(Vec3::new(l.x, l.y, 0.0));
    let d = (focal - o).normalize();
    // One-sided emitters: the front face must face the lens point (this
    // also skips the far half of a sphere without a ray).
    if ss.n.dot(-d) <= 0.0 {
        return none;
    }
    let p_conn = lens_connection_pdf(scene, choice, focal, o, ss.p, ss.n, *shape);
    if p_conn <= 0.0 {
        return none;
    }
    // The first hit from the lens point must be `q`: nothing in between
    // (any-hit test, cheaper than a closest hit).
    let dist = (ss.p - o).length();
    if scene
        .primitives
        .occluded(&Ray { o, d }, dist * (1.0 - 1e-4))
    {
        return LensConnection { rays: 1, ..none };
    }
    let le = scene.area_radiance(*radiance, *scale, &ss);
    let w = power_heuristic(p_conn, lens_pdf);
    let f = lens_pdf * w / p_conn;
    LensConnection {
        radiance: weight * le * f,
        albedo: emitter_albedo(le) * f,
        rays: 1,
    }
}
