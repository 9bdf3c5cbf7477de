//! A unidirectional path tracer with next-event estimation, multiple
//! importance sampling (power heuristic) and Russian roulette.
//!
//! `max_depth` follows Mitsuba's convention: the maximum number of path
//! segments. 1 = only emitters seen directly by the camera, 2 = direct
//! lighting, 3 = one indirect bounce, …; a negative value means no limit
//! (paths end by Russian roulette).

use crate::geometry::shapes::{Hit, PrimId, ShapeSample};
use crate::geometry::{Ray, offset_ray_origin, spawn_ray_to};
use crate::sampling::sampler::SampleStream;
use crate::scene::Scene;
use crate::shading::light::{Light, Spot};
use crate::shading::material::{Bsdf, Material};
use crate::shading::texture::TexCoord;
use glam::Vec3;

/// Geometry of the first surface a camera ray meets, for the AOVs that
/// need the true first hit (the camera samples' own depth).
#[derive(Clone, Copy, Debug)]
pub struct FirstHit {
    /// World-space point.
    pub p: Vec3,
    /// Distance from the ray origin, world units.
    pub t: f32,
    pub shape: u32,
}

/// The denoiser guides of one camera sample (the `albedo` and `normal`
/// AOVs, [`crate::render::aov`]): the first hit's, or, through perfectly
/// specular surfaces ([`Bsdf::is_specular`]), those of the next
/// non-specular hit along the sampled path (Open Image Denoise's advice).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guide {
    /// Linear RGB, each channel in [0, 1]: the surface's
    /// [`Bsdf::albedo`] times the specular chain's weight; an emitter's
    /// or the environment's radiance scaled to a largest channel of at
    /// most 1 ([`emitter_albedo`]); 0 for a ray that escapes a scene
    /// without environment.
    pub albedo: Vec3,
    /// World-space unit shading normal facing the ray that found the
    /// surface; 0 (no surface) for a ray that escapes.
    pub normal: Vec3,
}

/// The guide follows at most this many perfectly specular surfaces; at
/// the last one (or where the path ends before a non-specular hit) it is
/// that surface's own guide.
pub const GUIDE_MAX_SPECULAR: u32 = 6;

/// The guide of a sample as its path is traced ([`Guide`]).
struct GuideTrace {
    guide: Guide,
    /// Product of the specular weights so far, without the radiance
    /// compression `1/η²` of refraction (so smooth glass is the Fresnel
    /// blend of what its reflection and transmission see).
    weight: Vec3,
    /// Specular surfaces passed.
    specular: u32,
    /// The guide is final.
    done: bool,
}

impl GuideTrace {
    fn new() -> Self {
        Self {
            guide: Guide {
                albedo: Vec3::ZERO,
                normal: Vec3::ZERO,
            },
            weight: Vec3::ONE,
            specular: 0,
            done: false,
        }
    }

    /// The path reached a surface of albedo `albedo` and oriented normal
    /// `normal`; it is final unless the surface is `specular` and the
    /// chain is short enough to go on.
    #[inline]
    fn surface(&mut self, albedo: Vec3, normal: Vec3, specular: bool) {
        if self.done {
            return;
        }
        self.guide = Guide {
            albedo: self.weight * albedo,
            normal,
        };
        self.done = !specular || self.specular + 1 >= GUIDE_MAX_SPECULAR;
    }

    /// The path leaves a specular surface with `weight` (a sample's
    /// `f·|cos|/pdf`) through relative ior `eta`.
    #[inline]
    fn passes(&mut self, weight: Vec3, eta: f32) {
        if !self.done {
            self.weight *= weight * (eta * eta);
            self.specular += 1;
        }
    }

    /// The path escaped toward a sky of radiance `le` (none: `None`).
    #[inline]
    fn escapes(&mut self, le: Option<Vec3>) {
        let a = le.map_or(Vec3::ZERO, emitter_albedo);
        self.surface(a, Vec3::ZERO, false);
    }
}

/// The albedo guide of an emitter or the environment seen with radiance
/// `le`: its colour, `le / max(1, max channel)` (the radiance itself up to
/// 1, then its hue at a largest channel of 1), so it stays in OIDN's
/// [0, 1].
#[inline]
pub fn emitter_albedo(le: Vec3) -> Vec3 {
    let le = le.max(Vec3::ZERO);
    let m = le.max_element();
    if m.is_finite() && m > 1.0 {
        le / m
    } else if m.is_finite() {
        le
    } else {
        Vec3::ZERO
    }
}

/// What one camera ray brings back.
#[derive(Clone, Copy, Debug)]
pub struct PathSample {
    /// Radiance along the ray, W·m⁻²·sr⁻¹ (linear RGB).
    pub radiance: Vec3,
    pub first_hit: Option<FirstHit>,
    /// The denoiser guides ([`Guide`]).
    pub guide: Guide,
    /// Rays traced for this sample (camera, bounce and shadow rays).
    pub rays: u32,
}

/// How [`trace`] traces a path (from [`crate::render::Settings`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathOptions {
    /// Maximum path segments (Mitsuba convention; negative = unlimited).
    pub max_depth: i32,
    /// The largest channel of a sample's indirect radiance, W·m⁻²·sr⁻¹
    /// ([`crate::render::Settings::clamp_indirect`]); `None` = no clamp.
    pub clamp_indirect: Option<f32>,
    /// The least perceptual roughness after a non-delta bounce
    /// ([`crate::render::Settings::filter_glossy`]); `None` = off.
    pub filter_glossy: Option<f32>,
}

impl PathOptions {
    /// The options of a render's settings.
    pub fn of(settings: &crate::render::Settings) -> Self {
        Self {
            max_depth: settings.max_depth,
            clamp_indirect: settings.clamp_indirect,
            filter_glossy: settings.filter_glossy,
        }
    }

    /// Unbiased tracing to `max_depth` segments.
    pub fn depth(max_depth: i32) -> Self {
        Self {
            max_depth,
            clamp_indirect: None,
            filter_glossy: None,
        }
    }
}

/// A path's radiance, direct and indirect: with `clamp_indirect` on, the
/// contributions of paths of [`INDIRECT_SEGMENTS`] or more segments are
/// summed apart and clamped once at the end ([`Radiance::total`]); off,
/// everything is summed in one, in path order (the unclamped image is bit
/// for bit the one before the option existed).
struct Radiance {
    sum: Vec3,
    indirect: Vec3,
    clamp: Option<f32>,
}

/// Paths of at least this many segments are indirect light: camera → first
/// surface → another surface (mirrors included) → … → emitter. Emission
/// seen directly (1 segment) and the first surface's direct lighting (2:
/// next-event estimation there and the emitter its BSDF sample finds) are
/// direct.
pub const INDIRECT_SEGMENTS: i32 = 3;

impl Radiance {
    #[inline]
    fn add(&mut self, segments: i32, l: Vec3) {
        if self.clamp.is_some() && segments >= INDIRECT_SEGMENTS {
            self.indirect += l;
        } else {
            self.sum += l;
        }
    }

    /// Direct plus indirect radiance, the indirect scaled down (hue kept)
    /// to a largest channel of at most `clamp_indirect`.
    #[inline]
    fn total(&self) -> Vec3 {
        let Some(x) = self.clamp else {
            return self.sum;
        };
        self.sum + clamp_max_channel(self.indirect, x)
    }
}

/// `v` scaled by `x / max channel` when that channel exceeds `x` (hue
/// kept); as it is otherwise.
#[inline]
pub fn clamp_max_channel(v: Vec3, x: f32) -> Vec3 {
    let m = v.max_element();
    if m > x { v * (x / m) } else { v }
}

/// Depth (path segments) after which Russian roulette may end paths: it
/// first applies to the continuation from the 5th surface interaction,
/// as Mitsuba 3's `rr_depth = 5`. (It was 3: on a Cornell box with glass
/// the paths ended early cost more variance per sample than the rays
/// they saved; see docs/benchmarks.md.)
const RR_START_DEPTH: i32 = 5;

/// Power heuristic with β = 2.
#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    // As 1/(1 + (b/a)²): no inf/inf for huge densities (tiny apertures or
    // emitters); b/a = inf gives 0.
    if a <= 0.0 {
        return 0.0;
    }
    let r = b / a;
    1.0 / (1.0 + r * r)
}

/// A light sample seen from a shading point.
struct LightSample {
    /// Unit direction toward the light, world.
    wi: Vec3,
    /// Radiance-like quantity arriving along `wi` (radiance for area and
    /// environment lights, I/r² for points, E for directional lights).
    li: Vec3,
    /// Solid-angle density including the light-selection probability
    /// (for delta lights: the selection probability alone).
    pdf: f32,
    delta: bool,
    /// Shadow ray and its extent.
    shadow: Ray,
    shadow_t: f32,
}

/// Lens light sampling ([`connect_lens`]) for one camera sample: what the
/// first vertex of the lens-sampled path needs to weigh the emission it
/// sees against the connection's estimate of it.
#[derive(Clone, Copy, Debug)]
pub struct LensMis<'a> {
    /// The film position's focal point ([`crate::camera::Camera::lens_focal_point`]), world space.
    pub focal_point: Vec3,
    /// Density with which the camera picked the ray's lens point, per
    /// world-unit² of lens area ([`crate::camera::Camera::lens_pdf_weight`]).
    pub lens_pdf: f32,
    /// The pixel's choice of lens lights.
    pub choice: &'a LensChoice,
}

/// The perceptual roughness of the GGX lobe whose peak density equals
/// `pdf` (sr⁻¹), `(4π·pdf)^(−1/4)` clamped to [0, 1]: a GGX reflection of
/// `α = roughness²` at normal incidence peaks at `1/(4π α²)`. A Lambertian
/// bounce (`pdf ≤ 1/π`) counts at least 0.71; a near-specular one (glass of
/// roughness 0.05, peak about 1.3·10⁴) about its own roughness. Path
/// regularisation uses it so that what is seen through a sharp glossy
/// bounce stays sharp (Cycles' "Filter Glossy" likewise scales its blur by
/// the path's smallest pdf).
pub fn equivalent_roughness(pdf: f32) -> f32 {
    if pdf.is_nan() || pdf <= 0.0 {
        return 1.0;
    }
    (4.0 * std::f32::consts::PI * pdf).powf(-0.25).min(1.0)
}

/// Estimates the radiance arriving along `ray`. For a camera ray of a
/// render with lens light sampling, `lens` weighs emission seen directly
/// (the power heuristic against [`connect_lens`]).
///
/// Each vertex is a sequence of named steps: emission found by the ray
/// (`environment_emission`, `emission_weight`), the surface's BSDF
/// ([`Material::bsdf`], regularised after a non-delta bounce when
/// `opts.filter_glossy` is on, to at most the path's
/// [`equivalent_roughness`]), next-event estimation (`next_event`), then
/// the BSDF-sampled continuation with Russian roulette. With
/// `opts.clamp_indirect`, the contributions of [`INDIRECT_SEGMENTS`] or
/// more segments are summed apart and their sum's largest channel clamped
/// (the radiance before the camera's weight). The sample's denoiser
/// guides ([`Guide`]) follow the same path.
///
/// Over 100 lines on purpose: the hot loop, kept as one function
/// so the path state (`beta`, `radiance`, the MIS state) stays in
/// registers across bounces; the steps it calls are `#[inline]`.
pub fn trace(
    scene: &Scene,
    ray: Ray,
    s: &mut SampleStream,
    opts: &PathOptions,
    lens: Option<&LensMis<'_>>,
) -> PathSample {
    let max_depth = opts.max_depth;
    let mut radiance = Radiance {
        sum: Vec3::ZERO,
        indirect: Vec3::ZERO,
        clamp: opts.clamp_indirect,
    };
    let mut beta = Vec3::ONE;
    let mut ray = ray;
    let mut prev = PrevVertex::CAMERA;
    // Product of the relative IORs of the transmissions so far.
    let mut eta_scale = 1.0f32;
    let mut first_hit = None;
    let mut guide = GuideTrace::new();
    // The blurriest non-delta bounce so far, as a perceptual roughness
    // ([`equivalent_roughness`]; 0: none yet): path regularisation widens
    // later lobes to at most this.
    let mut path_roughness = 0.0f32;
    // Number of path segments up to the current vertex.
    let mut depth = 1i32;
    let mut rays = 0u32;
    let sees_emitters = scene.has_emitters;
    loop {
        rays += 1;
        let Some(hit) = scene.primitives.intersect(&ray, f32::INFINITY) else {
            let env = environment_emission(scene, ray.d, &prev);
            if let Some((le, w)) = env {
                radiance.add(depth, beta * le * w);
            }
            guide.escapes(env.map(|(le, _)| le));
            break;
        };
        let shape = &scene.shapes[hit.shape as usize];
        let material = &scene.materials[shape.material as usize];
        let wo = -ray.d;
        let tc = TexCoord {
            uv: hit.uv,
            uv1: hit.uv1,
            p_world: hit.p,
            p_object: hit.p_object,
        };
        let front = hit.ng.dot(wo) > 0.0;
        if first_hit.is_none() {
            first_hit = Some(FirstHit {
                p: hit.p,
                t: hit.t,
                shape: hit.shape,
            });
        }
        if let Material::Emissive { radiance: tex } = material {
            // Its back does not emit: black there.
            let le = if front {
                scene.texture(*tex, &tc)
            } else {
                Vec3::ZERO
            };
            // Seen from the camera, the guide takes the emission's lens
            // MIS weight too (its complement comes from `connect_lens`).
            let mut guide_w = 1.0;
            if front {
                let w = emission_weight(scene, &hit, &ray, depth, &prev, lens);
                radiance.add(depth, beta * le * w);
                if depth == 1 {
                    guide_w = w;
                }
            }
            let n = if front { hit.ns } else { -hit.ns };
            guide.surface(emitter_albedo(le) * guide_w, n, false);
            break;
        }
        // A principled material's emission: an area light (constant or
        // textured), MIS-weighted against light sampling.
        if let Material::Principled(p) = material
            && front
            && p.emits()
        {
            let le = p.emission(&|t| scene.texture(t, &tc));
            let w = emission_weight(scene, &hit, &ray, depth, &prev, lens);
            radiance.add(depth, beta * le * w);
        }

        let (mut bsdf, ng, ns) = material.bsdf(
            |t| scene.texture(t, &tc),
            hit.ng,
            hit.ns,
            hit.dpdu,
            hit.dpdv,
            front,
        );
        if let Some(r) = opts.filter_glossy
            && path_roughness > 0.0
        {
            bsdf.regularize(r.min(path_roughness));
        }
        let n_facing = if ns.dot(wo) >= 0.0 { ns } else { -ns };
        guide.surface(bsdf.albedo(), n_facing, bsdf.is_specular());
        if max_depth >= 0 && depth >= max_depth {
            break;
        }

        // A fixed number of dimensions per bounce keeps the sample
        // dimensions aligned across paths (good for low-discrepancy sets):
        // light selection and point here; lobe, direction and roulette
        // below, only if the path goes on (a value depends on its
        // dimension alone).
        let u_select = s.get_1d();
        let u_light = s.get_2d();

        let frame = crate::geometry::Frame::from_normal(ns);
        let wo_local = frame.to_local(wo);

        let vertex = Vertex {
            p: hit.p,
            ng,
            frame: &frame,
            wo_local,
            bsdf: &bsdf,
        };
        if let Some(l) = next_event(scene, &vertex, beta, u_select, u_light, &mut rays) {
            radiance.add(depth + 1, l);
        }

        // Continue the path. When the next vertex would be the last one
        // and nothing in the scene emits (no environment, no emissive
        // surface), that ray cannot add anything: skip it.
        if max_depth >= 0 && depth + 1 >= max_depth && !sees_emitters {
            break;
        }
        let u_lobe = s.get_1d();
        let u_bsdf = s.get_2d();
        let u_rr = s.get_1d();
        let Some(bs) = bsdf.sample(wo_local, u_lobe, u_bsdf) else {
            break;
        };
        let wi = frame.to_world(bs.wi);
        if !bs.specular && !geometric_side_ok(&bsdf, wi.dot(ng), bs.wi.z) {
            break;
        }
        beta *= bs.weight;
        let eta = bsdf.transmission_eta(wo_local, bs.wi);
        eta_scale *= eta * eta;
        guide.passes(bs.weight, eta);
        if !bs.specular && opts.filter_glossy.is_some() {
            path_roughness = path_roughness.max(equivalent_roughness(bs.pdf));
        }
        prev = PrevVertex {
            p: hit.p,
            n: ng,
            pdf: bs.pdf,
            specular: bs.specular,
        };
        ray = Ray {
            o: offset_ray_origin(hit.p, hit.ng, wi),
            d: wi,
        };
        depth += 1;
        if depth > RR_START_DEPTH {
            // Survival probability min(max(β)·Πη², 0.95).
            let q = (1.0 - beta.max_element() * eta_scale).max(0.05);
            if u_rr < q {
                break;
            }
            beta /= 1.0 - q;
        }
        if !beta.is_finite() || beta == Vec3::ZERO {
            break;
        }
    }
    PathSample {
        radiance: radiance.total(),
        first_hit,
        guide: guide.guide,
        rays,
    }
}

/// The path's last scattering vertex, for the MIS weight of emission that
/// the next ray finds: where next-event estimation would have sampled
/// from (`p`, world space; `n`, its oriented geometric normal), the BSDF's
/// density of the sampled direction (`pdf`, 1/sr) and whether it was a
/// delta lobe.
#[derive(Clone, Copy, Debug)]
struct PrevVertex {
    p: Vec3,
    n: Vec3,
    pdf: f32,
    specular: bool,
}

impl PrevVertex {
    /// Before the first bounce: the camera, seen as a specular vertex (what
    /// the camera ray finds takes weight 1, or the lens's MIS weight).
    const CAMERA: PrevVertex = PrevVertex {
        p: Vec3::ZERO,
        n: Vec3::ZERO,
        pdf: 1.0,
        specular: true,
    };
}

/// A ray that escapes the scene sees the environment light, if any:
/// its radiance `L_e(d)` (W·m⁻²·sr⁻¹) and MIS weight (1 after a specular
/// bounce or from the camera, else the power heuristic of the BSDF's
/// density `prev.pdf` against light sampling's `pmf · pdf_env(d)`).
#[inline]
fn environment_emission(scene: &Scene, d: Vec3, prev: &PrevVertex) -> Option<(Vec3, f32)> {
    let li = scene.environment?;
    let Light::Environment(env) = &scene.lights[li as usize] else {
        unreachable!()
    };
    let le = env.radiance(d);
    let w = if prev.specular {
        1.0
    } else {
        let pmf = scene.light_sampler.pmf_infinite(li);
        power_heuristic(prev.pdf, pmf * env.pdf(d))
    };
    Some((le, w))
}

/// MIS weight of emission found by the ray at `hit`, the end of path
/// segment `depth`: seen from the lens (`depth` 1) it is weighed against
/// lens light sampling when that is on; after a specular bounce it is 1;
/// else the power heuristic of the BSDF density `prev.pdf` against
/// next-event estimation's solid-angle density from `prev.p`: the light
/// tree's probability of the primitive hit times the sphere's cone
/// density, or `t² / (cos θ_l · area)` of the primitive.
#[inline]
fn emission_weight(
    scene: &Scene,
    hit: &Hit,
    ray: &Ray,
    depth: i32,
    prev: &PrevVertex,
    lens: Option<&LensMis<'_>>,
) -> f32 {
    if depth == 1 {
        lens.map_or(1.0, |lm| {
            let p_conn = lens_connection_pdf(
                scene,
                lm.choice,
                lm.focal_point,
                ray.o,
                hit.p,
                hit.ng,
                hit.shape,
            );
            power_heuristic(lm.lens_pdf, p_conn)
        })
    } else if prev.specular {
        1.0
    } else {
        let pmf = scene.light_sampler.pmf_prim(prev.p, prev.n, hit.prim);
        if pmf <= 0.0 {
            // Not in the tree (no power): found by BSDF sampling alone.
            return 1.0;
        }
        // `ray.o` is `prev.p` offset off its surface by a few ulps.
        let pdf_light = match sphere_cone(scene, hit.prim, ray.o) {
            Some(cone) => pmf * cone.pdf,
            None => {
                let cos_l = hit.ng.dot(-ray.d);
                pmf * hit.t * hit.t / (cos_l * scene.primitives.prim_area(hit.prim))
            }
        };
        power_heuristic(prev.pdf, pdf_light)
    }
}

/// Whether a non-delta direction with cosine `cos_g` to the geometric
/// normal (oriented as the BSDF's frame) and local cosine `cos_s` to the
/// shading normal is usable: above the geometric surface for reflecting
/// BSDFs (light leaking through shading normals is rejected), and on the
/// same side of both surfaces for transmitting ones.
#[inline]
fn geometric_side_ok(bsdf: &Bsdf, cos_g: f32, cos_s: f32) -> bool {
    if bsdf.transmits() {
        cos_g != 0.0 && (cos_g > 0.0) == (cos_s > 0.0)
    } else {
        // Written so that NaN passes, as the check this replaced.
        cos_g.is_nan() || cos_g > 0.0
    }
}

/// A scattering vertex as next-event estimation sees it.
struct Vertex<'a> {
    /// World-space point.
    p: Vec3,
    /// Geometric normal on the side the path arrived from.
    ng: Vec3,
    /// Shading frame (z = shading normal).
    frame: &'a crate::geometry::Frame,
    /// Outgoing direction in the shading frame.
    wo_local: Vec3,
    bsdf: &'a Bsdf<'a>,
}

/// Next-event estimation at a vertex: one light sample, its shadow ray,
/// and the contribution `β · f · |cos θ_i| · L_i · w / pdf` (the power
/// heuristic `w` against BSDF sampling, 1 for delta lights), or `None`
/// when the sample adds nothing. Counts the shadow ray in `rays`.
#[inline]
fn next_event(
    scene: &Scene,
    v: &Vertex<'_>,
    beta: Vec3,
    u_select: f32,
    u_light: glam::Vec2,
    rays: &mut u32,
) -> Option<Vec3> {
    if v.bsdf.is_specular() || scene.lights.is_empty() {
        return None;
    }
    let ls = sample_light(scene, v.p, v.ng, u_select, u_light)?;
    let wi_local = v.frame.to_local(ls.wi);
    // Reject light from below the geometric surface (leaks through
    // shading normals), unless the BSDF transmits.
    if !geometric_side_ok(v.bsdf, ls.wi.dot(v.ng), wi_local.z) {
        return None;
    }
    let (f, bsdf_pdf) = v.bsdf.eval(v.wo_local, wi_local);
    if f == Vec3::ZERO {
        return None;
    }
    *rays += 1;
    if scene.primitives.occluded(&ls.shadow, ls.shadow_t) {
        return None;
    }
    let w = if ls.delta {
        1.0
    } else {
        power_heuristic(ls.pdf, bsdf_pdf)
    };
    Some(beta * f * wi_local.z.abs() * ls.li * (w / ls.pdf))
}

#[cfg(test)]
use lens::lens_cull;
pub use lens::{LENS_CULL_MAX, LensChoice, LensConnection, connect_lens, lens_connection_pdf};

/// The cone of directions under which a sphere light is seen from a point
/// outside it (half-angle `θ_max`, `cos θ_max = sqrt(1 − r²/d²)`).
struct SphereCone {
    center: Vec3,
    radius: f32,
    /// Distance from the point to the centre, world units.
    dist: f32,
    /// Uniform density over the cone, 1/sr: `1 / (2π (1 − cos θ_max))`,
    /// with `1 − cos θ_max = (r²/d²)/(1 + cos θ_max)` (no cancellation for
    /// small, far lights).
    pdf: f32,
}

/// The cone of sphere primitive `prim` seen from `p`; `None` if it is no
/// sphere or `p` is inside it (then it is sampled by area).
fn sphere_cone(scene: &Scene, prim: PrimId, p: Vec3) -> Option<SphereCone> {
    let (center, radius) = scene.primitives.prim_sphere(prim)?;
    let dist = (center - p).length();
    if dist.is_nan() || dist <= radius * 1.0001 {
        return None;
    }
    let sin2 = (radius / dist) * (radius / dist);
    let cos_max = (1.0 - sin2).max(0.0).sqrt();
    let one_minus = sin2 / (1.0 + cos_max);
    Some(SphereCone {
        center,
        radius,
        dist,
        pdf: 1.0 / (2.0 * std::f32::consts::PI * one_minus),
    })
}

/// Samples a sphere light uniformly over the cone it subtends at `p`
/// (pbrt's sphere sampling): every sample lands on the visible cap, where
/// area sampling wastes the far half and weighs the rest by cos/r².
/// `cos θ = 1 − u.x (1 − cos θ_max)`, `φ = 2π u.y`, and the point is the
/// one of the sphere seen in that direction (found from the angle at the
/// centre, exactly on the surface).
#[allow(clippy::too_many_arguments)]
fn sample_sphere_cone(
    scene: &Scene,
    cone: &SphereCone,
    prim: PrimId,
    radiance: impl Fn(&ShapeSample) -> Vec3,
    p: Vec3,
    ng: Vec3,
    pmf: f32,
    u: glam::Vec2,
) -> Option<LightSample> {
    // pbrt-v4's construction, in a form without cancellation: with
    // x = u.x·(1 − cos θ_max), cos θ = 1 − x, sin²θ = x(2 − x); the angle α
    // at the centre between the point and the direction to `p` follows
    // from cos α = sin²θ/sin θ_max + cos θ·sqrt(1 − sin²θ/sin²θ_max), and
    // the point is c + r·n exactly on the surface (so its own sphere never
    // blocks the shadow ray, however small and far the light).
    let axis = (cone.center - p) / cone.dist;
    let one_minus = 1.0 / (2.0 * std::f32::consts::PI * cone.pdf);
    let x = u.x * one_minus;
    let cos_t = 1.0 - x;
    let sin2_t = x * (2.0 - x);
    let sin_max = cone.radius / cone.dist;
    let cos_a = sin2_t / sin_max + cos_t * (1.0 - sin2_t / (sin_max * sin_max)).max(0.0).sqrt();
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u.y;
    let frame = crate::geometry::Frame::from_normal(axis);
    let n = -frame
        .to_world(Vec3::new(sin_a * phi.cos(), sin_a * phi.sin(), cos_a))
        .normalize();
    let ss = scene.primitives.prim_sphere_point(prim, n)?;
    let q = ss.p;
    let to_q = q - p;
    let dq = to_q.length();
    if dq.is_nan() || dq <= 0.0 {
        return None;
    }
    let wi = to_q / dq;
    let (shadow, shadow_t) = spawn_ray_to(p, ng, q);
    Some(LightSample {
        wi,
        li: radiance(&ss),
        pdf: pmf * cone.pdf,
        delta: false,
        shadow,
        shadow_t,
    })
}

/// Picks a light ([`crate::scene::lights::LightSampler`]: the light tree
/// at `p`, or an infinite light) and samples it from the point `p` with
/// (oriented) geometric normal `ng`.
fn sample_light(
    scene: &Scene,
    p: Vec3,
    ng: Vec3,
    u_select: f32,
    u: glam::Vec2,
) -> Option<LightSample> {
    let pick = scene.light_sampler.sample(p, ng, u_select)?;
    let pmf = pick.pmf;
    match &scene.lights[pick.unit.light as usize] {
        Light::Point {
            position,
            intensity,
        } => {
            let (shadow, shadow_t) = spawn_ray_to(p, ng, *position);
            let d2 = (*position - p).length_squared();
            Some(LightSample {
                wi: shadow.d,
                li: *intensity / d2,
                pdf: pmf,
                delta: true,
                shadow,
                shadow_t,
            })
        }
        Light::Spot(spot) => sample_spot(spot, p, ng, pmf),
        Light::Directional {
            direction,
            irradiance,
        } => {
            let wi = -*direction;
            Some(LightSample {
                wi,
                li: *irradiance,
                pdf: pmf,
                delta: true,
                shadow: Ray {
                    o: offset_ray_origin(p, ng, wi),
                    d: wi,
                },
                shadow_t: f32::INFINITY,
            })
        }
        Light::Area {
            radiance, scale, ..
        } => {
            let le = |ss: &ShapeSample| scene.area_radiance(*radiance, *scale, ss);
            sample_area(scene, pick.unit.prim?, le, p, ng, pmf, u)
        }
        Light::Environment(env) => {
            let (wi, pdf) = env.sample(u);
            if pdf <= 0.0 {
                return None;
            }
            Some(LightSample {
                wi,
                li: env.radiance(wi),
                pdf: pmf * pdf,
                delta: false,
                shadow: Ray {
                    o: offset_ray_origin(p, ng, wi),
                    d: wi,
                },
                shadow_t: f32::INFINITY,
            })
        }
    }
}

/// A spot light seen from `p` (geometric normal `ng`), picked with
/// probability `pmf`: its intensity toward `p` over the squared
/// distance; `None` outside its cone.
#[inline]
fn sample_spot(spot: &Spot, p: Vec3, ng: Vec3, pmf: f32) -> Option<LightSample> {
    let (shadow, shadow_t) = spawn_ray_to(p, ng, spot.position);
    let to = p - spot.position;
    let d2 = to.length_squared();
    let i = spot.intensity_toward(to / d2.sqrt());
    if i == Vec3::ZERO || d2 <= 0.0 {
        return None;
    }
    Some(LightSample {
        wi: shadow.d,
        li: i / d2,
        pdf: pmf,
        delta: true,
        shadow,
        shadow_t,
    })
}

/// A point of primitive `prim` of an area light (radiance `le`) seen
/// from `p`, picked with probability `pmf`: by the cone it subtends for
/// a sphere, else by area, the density converted to solid angle,
/// `pmf · pdf_area · d² / cos θ_l`.
#[inline]
fn sample_area(
    scene: &Scene,
    prim: PrimId,
    le: impl Fn(&ShapeSample) -> Vec3,
    p: Vec3,
    ng: Vec3,
    pmf: f32,
    u: glam::Vec2,
) -> Option<LightSample> {
    if let Some(cone) = sphere_cone(scene, prim, p) {
        return sample_sphere_cone(scene, &cone, prim, le, p, ng, pmf, u);
    }
    let ss = scene.primitives.sample_prim(prim, u);
    let to = ss.p - p;
    let d2 = to.length_squared();
    if d2 <= 0.0 {
        return None;
    }
    let wi = to / d2.sqrt();
    let cos_l = ss.n.dot(-wi);
    if cos_l <= 0.0 {
        return None;
    }
    let (shadow, shadow_t) = spawn_ray_to(p, ng, ss.p);
    Some(LightSample {
        wi,
        li: le(&ss),
        pdf: pmf * ss.pdf_area * d2 / cos_l,
        delta: false,
        shadow,
        shadow_t,
    })
}

mod lens;
#[cfg(test)]
mod tests;
