//! A unidirectional path tracer with next-event estimation, multiple
//! importance sampling (power heuristic) and Russian roulette.
//!
//! `max_depth` follows Mitsuba's convention: the maximum number of path
//! segments. 1 = only emitters seen directly by the camera, 2 = direct
//! lighting, 3 = one indirect bounce, …; a negative value means no limit
//! (paths end by Russian roulette).

use crate::geometry::shapes::{Hit, ShapeSample};
use crate::geometry::{Ray, offset_ray_origin, spawn_ray_to};
use crate::sampling::sampler::SampleStream;
use crate::scene::Scene;
use crate::shading::light::Light;
use crate::shading::material::{Bsdf, Material};
use crate::shading::texture::TexCoord;
use glam::Vec3;

/// Geometry and material of the first surface a camera ray meets, for
/// AOVs (depth, normal, albedo).
#[derive(Clone, Copy, Debug)]
pub struct FirstHit {
    /// World-space point.
    pub p: Vec3,
    /// Distance from the ray origin, world units.
    pub t: f32,
    /// Unit shading normal, facing the camera.
    pub normal: Vec3,
    /// Reflectance (diffuse albedo, mirror reflectance, 1 for glass,
    /// radiance for emitters).
    pub albedo: Vec3,
    pub shape: u32,
}

/// What one camera ray brings back.
#[derive(Clone, Copy, Debug)]
pub struct PathSample {
    /// Radiance along the ray, W·m⁻²·sr⁻¹ (linear RGB).
    pub radiance: Vec3,
    pub first_hit: Option<FirstHit>,
    /// Rays traced for this sample (camera, bounce and shadow rays).
    pub rays: u32,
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

/// Estimates the radiance arriving along `ray`. For a camera ray of a
/// render with lens light sampling, `lens` weighs emission seen directly
/// (the power heuristic against [`connect_lens`]).
///
/// Each vertex is a sequence of named steps: emission found by the ray
/// (`environment_emission`, `emission_weight`), the surface's BSDF
/// ([`Material::bsdf`]), next-event estimation (`next_event`), then the
/// BSDF-sampled continuation with Russian roulette.
///
/// Over 100 lines on purpose: the hot loop, kept as one function
/// so the path state (`beta`, `radiance`, the MIS state) stays in
/// registers across bounces; the steps it calls are `#[inline]`.
pub fn trace(
    scene: &Scene,
    ray: Ray,
    s: &mut SampleStream,
    max_depth: i32,
    lens: Option<&LensMis<'_>>,
) -> PathSample {
    let mut radiance = Vec3::ZERO;
    let mut beta = Vec3::ONE;
    let mut ray = ray;
    let mut specular = true;
    let mut prev_pdf = 1.0f32;
    // Product of the relative IORs of the transmissions so far.
    let mut eta_scale = 1.0f32;
    let mut first_hit = None;
    // Number of path segments up to the current vertex.
    let mut depth = 1i32;
    let mut rays = 0u32;
    let sees_emitters = scene.has_emitters;
    loop {
        rays += 1;
        let Some(hit) = scene.primitives.intersect(&ray, f32::INFINITY) else {
            if let Some((le, w)) = environment_emission(scene, ray.d, specular, prev_pdf) {
                radiance += beta * le * w;
            }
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
        if let Material::Emissive { radiance: tex } = material {
            if front {
                let le = scene.texture(*tex, &tc);
                let w = emission_weight(scene, &hit, &ray, depth, specular, prev_pdf, lens);
                radiance += beta * le * w;
            }
            if first_hit.is_none() {
                first_hit = Some(FirstHit {
                    p: hit.p,
                    t: hit.t,
                    normal: if front { hit.ns } else { -hit.ns },
                    albedo: scene.texture(*tex, &tc),
                    shape: hit.shape,
                });
            }
            break;
        }
        // A principled material's emission: an area light (constant or
        // textured), MIS-weighted against light sampling.
        if let Material::Principled(p) = material
            && front
            && p.emits()
        {
            let le = p.emission(&|t| scene.texture(t, &tc));
            let w = emission_weight(scene, &hit, &ray, depth, specular, prev_pdf, lens);
            radiance += beta * le * w;
        }

        let (bsdf, ng, ns) = material.bsdf(
            |t| scene.texture(t, &tc),
            hit.ng,
            hit.ns,
            hit.dpdu,
            hit.dpdv,
            front,
        );
        if first_hit.is_none() {
            first_hit = Some(FirstHit {
                p: hit.p,
                t: hit.t,
                normal: if ns.dot(wo) >= 0.0 { ns } else { -ns },
                albedo: bsdf.albedo(),
                shape: hit.shape,
            });
        }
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
            radiance += l;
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
        specular = bs.specular;
        prev_pdf = bs.pdf;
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
        radiance,
        first_hit,
        rays,
    }
}

/// A ray that escapes the scene sees the environment light, if any:
/// its radiance `L_e(d)` (W·m⁻²·sr⁻¹) and MIS weight (1 after a specular
/// bounce or from the camera, else the power heuristic of the BSDF's
/// density `prev_pdf` against light sampling's `pmf · pdf_env(d)`).
#[inline]
fn environment_emission(
    scene: &Scene,
    d: Vec3,
    specular: bool,
    prev_pdf: f32,
) -> Option<(Vec3, f32)> {
    let li = scene.environment?;
    let Light::Environment(env) = &scene.lights[li as usize] else {
        unreachable!()
    };
    let le = env.radiance(d);
    let w = if specular {
        1.0
    } else {
        power_heuristic(prev_pdf, scene.light_select.pmf(li as usize) * env.pdf(d))
    };
    Some((le, w))
}

/// MIS weight of emission found by the ray at `hit`, the end of path
/// segment `depth`: seen from the lens (`depth` 1) it is weighed against
/// lens light sampling when that is on; after a specular bounce it is 1;
/// else the power heuristic of the BSDF density `prev_pdf` against
/// next-event estimation's solid-angle density (the sphere's cone, or
/// `pmf · t² / (cos θ_l · area)`).
#[inline]
fn emission_weight(
    scene: &Scene,
    hit: &Hit,
    ray: &Ray,
    depth: i32,
    specular: bool,
    prev_pdf: f32,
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
    } else if specular {
        1.0
    } else {
        // Every emitting shape is a light (`Scene::new`); a shape without
        // one is found by BSDF sampling alone.
        let Some(li) = scene.shape_light[hit.shape as usize] else {
            return 1.0;
        };
        let pmf = scene.light_select.pmf(li as usize);
        let pdf_light = match sphere_cone(scene, hit.shape, ray.o) {
            Some(cone) => pmf * cone.pdf,
            None => {
                let cos_l = hit.ng.dot(-ray.d);
                pmf * hit.t * hit.t / (cos_l * scene.primitives.shape_area(hit.shape))
            }
        };
        power_heuristic(prev_pdf, pdf_light)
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
fn lens_cull(scene: &Scene, focal: Vec3, slack: f32, auto: bool) -> (u64, f32) {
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
/// sees at its first vertex with the complementary weight (see [`trace`]),
/// so the sum is unbiased. Returns the weighted radiance (camera weight
/// included) and the rays traced.
pub fn connect_lens(
    scene: &Scene,
    camera: &crate::camera::Camera,
    choice: &LensChoice,
    film: glam::Vec2,
    focal: Vec3,
    u: glam::Vec2,
) -> (Vec3, u32) {
    let none = (Vec3::ZERO, 0);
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
        return (Vec3::ZERO, 1);
    }
    let le = area_radiance(scene, *radiance, *scale, &ss);
    let w = power_heuristic(p_conn, lens_pdf);
    (weight * le * (lens_pdf * w / p_conn), 1)
}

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

/// An area light's radiance `scale × radiance(uv)` at a sampled point of
/// its surface, W·m⁻²·sr⁻¹ (the texture looked up as a hit there would).
#[inline]
fn area_radiance(
    scene: &Scene,
    radiance: crate::shading::material::TextureId,
    scale: Vec3,
    ss: &ShapeSample,
) -> Vec3 {
    let tc = TexCoord {
        uv: ss.uv,
        uv1: ss.uv1,
        p_world: ss.p,
        p_object: ss.p_object,
    };
    scale * scene.texture(radiance, &tc)
}

/// The cone of sphere light `shape` seen from `p`; `None` if the shape is
/// not a single sphere or `p` is inside it (then it is sampled by area).
fn sphere_cone(scene: &Scene, shape: u32, p: Vec3) -> Option<SphereCone> {
    let (center, radius) = scene.primitives.shape_sphere(shape)?;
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
    shape: u32,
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
    let ss = scene.primitives.sphere_point(shape, n)?;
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

/// Picks a light by power and samples it from the point `p` with (oriented)
/// geometric normal `ng`.
fn sample_light(
    scene: &Scene,
    p: Vec3,
    ng: Vec3,
    u_select: f32,
    u: glam::Vec2,
) -> Option<LightSample> {
    let (li, pmf, _) = scene.light_select.sample_discrete(u_select);
    if pmf <= 0.0 {
        return None;
    }
    match &scene.lights[li] {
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
        Light::Spot(spot) => {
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
            shape,
            radiance,
            scale,
        } => {
            if let Some(cone) = sphere_cone(scene, *shape, p) {
                let le = |ss: &ShapeSample| area_radiance(scene, *radiance, *scale, ss);
                return sample_sphere_cone(scene, &cone, *shape, le, p, ng, pmf, u);
            }
            let ss = scene.primitives.sample_shape(*shape, u);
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
                li: area_radiance(scene, *radiance, *scale, &ss),
                pdf: pmf * ss.pdf_area * d2 / cos_l,
                delta: false,
                shadow,
                shadow_t,
            })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::build::load_scene_text;

    /// The per-film-position cull of lens lights is conservative: wherever
    /// the line from a lens point through a film position's focal point
    /// meets a light's bounding sphere in front of the lens, that light is
    /// kept (a grid of film positions × a grid of lens points, five lights
    /// in and out of the frame, in front of and behind the plane of focus,
    /// with an anamorphic aperture).
    #[test]
    fn lens_cull_keeps_every_light_the_aperture_can_see() {
        let mut text = String::from(
            r#"
[film]
width = 40
height = 30
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40
[camera.lens]
aperture_radius = 0.3
focus_distance = 3
aspect = 1.5
[materials.e]
type = "emissive"
radiance = 5
"#,
        );
        for c in [
            "[0, 0, -8]",
            "[2, 1, -5]",
            "[-1, -0.5, -1.5]",
            "[6, 0, -2]",
            "[0.3, 0.2, -3]",
        ] {
            text += &format!(
                "[[shapes]]\ntype = \"sphere\"\ncenter = {c}\nradius = 0.25\nmaterial = \"e\"\n"
            );
        }
        let l = load_scene_text(&text).unwrap();
        let scene = &l.scene;
        let cam = &scene.camera;
        assert_eq!(scene.lens_lights.len(), 5);
        let reach = cam.lens_reach();
        let (mut kept, mut seen) = (0usize, 0usize);
        for fy in 0..15 {
            for fx in 0..20 {
                let film = glam::Vec2::new(fx as f32 * 2.0 + 0.5, fy as f32 * 2.0 + 0.5);
                let focal = cam.lens_focal_point(film).unwrap();
                let (mask, total) = lens_cull(scene, focal, 0.0, false);
                let w = |k: usize| mask >> k & 1 == 1;
                let sum: f32 = (0..scene.lens_lights.len())
                    .filter(|&k| w(k))
                    .map(|k| scene.lens_lights[k].weight)
                    .sum();
                assert_eq!(total, sum);
                let pc = cam.frame.to_camera_point(focal);
                for (k, ll) in scene.lens_lights.iter().enumerate() {
                    let cc = cam.frame.to_camera_point(ll.center);
                    // Does some lens point's line through P meet the sphere?
                    let mut hit = false;
                    for j in 0..15 {
                        for i in 0..15 {
                            // Points of the elliptical aperture.
                            let a = glam::Vec2::new(i as f32 / 7.0 - 1.0, j as f32 / 7.0 - 1.0);
                            if a.length() > 1.0 {
                                continue;
                            }
                            let lp = glam::Vec3::new(a.x * reach, a.y * reach / 1.5, 0.0);
                            let d = (pc - lp).normalize();
                            let t = d.dot(cc - lp);
                            let miss = (cc - lp - d * t).length();
                            hit |= t > 0.0 && miss <= ll.radius;
                        }
                    }
                    if hit {
                        seen += 1;
                        assert!(w(k), "light {k} culled at film {film}");
                    }
                    kept += w(k) as usize;
                }
            }
        }
        // It does cull: far fewer kept than all (5 per film position).
        eprintln!(
            "lens cull: {seen} visible pairs, {kept} kept of {}",
            300 * 5
        );
        assert!(seen > 50 && kept < 300 * 5 / 2, "{seen} {kept}");
    }

    /// Irradiance at `x` (normal +y) from the scene's one light, two ways:
    /// next-event estimation (`sample_light`, stratified over the light)
    /// and cosine-weighted rays from `x` that evaluate the emission where
    /// they hit (the path tracer's hit side). Grey light: channel r.
    fn irradiance_both_ways(text: &str) -> (f32, f32) {
        let scene = load_scene_text(text)
            .unwrap_or_else(|e| panic!("{e}"))
            .scene;
        let (x, ng) = (Vec3::ZERO, Vec3::Y);
        let n = 384;
        let mut nee = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                let u = glam::Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                if let Some(ls) = sample_light(&scene, x, ng, 0.5, u) {
                    nee += (ls.li.x * ng.dot(ls.wi).max(0.0) / ls.pdf) as f64;
                }
            }
        }
        let frame = crate::geometry::Frame::from_normal(ng);
        let mut hits = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                let u = glam::Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let d = frame.to_world(crate::sampling::warp::square_to_cosine_hemisphere(u));
                let ray = Ray { o: x, d };
                let Some(h) = scene.primitives.intersect(&ray, f32::INFINITY) else {
                    continue;
                };
                if h.ng.dot(d) >= 0.0 {
                    continue;
                }
                let tc = TexCoord {
                    uv: h.uv,
                    uv1: h.uv1,
                    p_world: h.p,
                    p_object: h.p_object,
                };
                let m = &scene.materials[scene.shapes[h.shape as usize].material as usize];
                if let Some(le) = m.emission(|t| scene.texture(t, &tc)) {
                    hits += le.x as f64;
                }
            }
        }
        let count = (n * n) as f64;
        (
            (nee / count) as f32,
            (std::f64::consts::PI * hits / count) as f32,
        )
    }

    /// Light sampling evaluates a textured emitter at the sampled point (its
    /// uv and object-space position), as a hit there does: NEE and the hit
    /// side agree within 2 % for a checker-textured `emissive` quad, a
    /// `principled` sphere with a textured emission (solid-angle sampling)
    /// and an inline mesh with uvs, and for a solid checker in object space
    /// on a moved quad. (Evaluated at uv 0, as before, the quad's NEE was
    /// 1.94× the hit side's.)
    #[test]
    fn textured_emitters_are_light_sampled_where_they_are_hit() {
        let checker = "[textures.c]\ntype = \"checker\"\neven = 4\nodd = 0\nscale = 3\n";
        let cases = [
            (
                "emissive quad, checker in uv",
                format!(
                    "{checker}[materials.e]\ntype = \"emissive\"\nradiance = \"c\"\n\
                     [[shapes]]\ntype = \"quad\"\ncorner = [-0.7, 1, -1.3]\nedge_u = [2, 0, 0]\n\
                     edge_v = [0, 0, 2]\nmaterial = \"e\"\n"
                ),
            ),
            (
                "principled sphere, textured emission",
                format!(
                    "{checker}[materials.e]\ntype = \"principled\"\nbase_color = 0\n\
                     emission = \"c\"\nemission_strength = 2\n\
                     [[shapes]]\ntype = \"sphere\"\ncenter = [0.3, 2, 0.2]\nradius = 0.6\nmaterial = \"e\"\n"
                ),
            ),
            (
                "inline mesh with uvs",
                format!(
                    "{checker}[materials.e]\ntype = \"emissive\"\nradiance = \"c\"\n\
                     [[shapes]]\ntype = \"mesh\"\n\
                     positions = [[-1, 1, -1], [1.5, 1, -1], [1.5, 1, 1], [-1, 1, 1]]\n\
                     indices = [[0, 1, 2], [0, 2, 3]]\n\
                     uvs = [[0, 0], [0.9, 0], [0.9, 0.7], [0, 0.7]]\nmaterial = \"e\"\n"
                ),
            ),
            (
                "solid checker in object space, moved quad",
                "[textures.c]\ntype = \"solid_checker\"\neven = 4\nodd = 0\nscale = 1.5\nspace = \"object\"\n\
                 [materials.e]\ntype = \"emissive\"\nradiance = \"c\"\n\
                 [[shapes]]\ntype = \"quad\"\ncorner = [-1, 0, -1]\nedge_u = [2, 0, 0]\n\
                 edge_v = [0, 0, 2]\nmaterial = \"e\"\ntranslate = [0.2, 1, 0.1]\n"
                    .to_string(),
            ),
        ];
        for (name, text) in cases {
            let (nee, hit) = irradiance_both_ways(&text);
            let rel = (nee - hit).abs() / hit;
            eprintln!("{name}: NEE {nee:.4}, hits {hit:.4}, rel. diff {rel:.4}");
            assert!(hit > 0.1, "{name}: the emitter is seen ({hit})");
            assert!(rel < 0.02, "{name}: NEE {nee} against hits {hit}");
        }
    }
}
