//! A unidirectional path tracer with next-event estimation, multiple
//! importance sampling (power heuristic) and Russian roulette.
//!
//! `max_depth` follows Mitsuba's convention: the maximum number of path
//! segments. 1 = only emitters seen directly by the camera, 2 = direct
//! lighting, 3 = one indirect bounce, …; a negative value means no limit
//! (paths end by Russian roulette).

use crate::geometry::{Ray, offset_ray_origin, spawn_ray_to};
use crate::light::Light;
use crate::material::{Bsdf, Material};
use crate::sampler::SampleStream;
use crate::scene::Scene;
use crate::texture::TexCoord;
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

/// Depth after which Russian roulette may end paths.
const RR_START_DEPTH: i32 = 3;

/// Power heuristic with β = 2.
#[inline]
fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 == 0.0 { 0.0 } else { a2 / (a2 + b2) }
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

/// Estimates the radiance arriving along `ray`.
pub fn trace(scene: &Scene, ray: Ray, s: &mut SampleStream, max_depth: i32) -> PathSample {
    let mut radiance = Vec3::ZERO;
    let mut beta = Vec3::ONE;
    let mut ray = ray;
    let mut specular = true;
    let mut prev_pdf = 1.0f32;
    let mut first_hit = None;
    // Number of path segments up to the current vertex.
    let mut depth = 1i32;
    let mut rays = 0u32;
    loop {
        rays += 1;
        let Some(hit) = scene.primitives.intersect(&ray, f32::INFINITY) else {
            if let Some(li) = scene.environment {
                let Light::Environment(env) = &scene.lights[li as usize] else {
                    unreachable!()
                };
                let le = env.radiance(ray.d);
                let w = if specular {
                    1.0
                } else {
                    power_heuristic(
                        prev_pdf,
                        scene.light_select.pmf(li as usize) * env.pdf(ray.d),
                    )
                };
                radiance += beta * le * w;
            }
            break;
        };
        let shape = &scene.shapes[hit.shape as usize];
        let material = &scene.materials[shape.material as usize];
        let wo = -ray.d;
        let tc = TexCoord {
            uv: hit.uv,
            p_world: hit.p,
            p_object: hit.p_object,
        };
        let front = hit.ng.dot(wo) > 0.0;
        if let Material::Emissive { radiance: tex } = material {
            if front {
                let le = scene.texture(*tex, &tc);
                let w = if specular {
                    1.0
                } else {
                    let li = scene.shape_light[hit.shape as usize].unwrap_or(0);
                    let cos_l = hit.ng.dot(wo);
                    let pdf_light = scene.light_select.pmf(li as usize) * hit.t * hit.t
                        / (cos_l * scene.primitives.shape_area(hit.shape));
                    power_heuristic(prev_pdf, pdf_light)
                };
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

        // Orient the frame: glass keeps its outward normal (it needs to know
        // inside from outside); the two-sided materials face the viewer.
        let (bsdf, ng, ns) = match material {
            Material::Diffuse { albedo } => {
                let f = if front { 1.0 } else { -1.0 };
                (
                    Bsdf::Lambert {
                        albedo: scene.texture(*albedo, &tc),
                    },
                    hit.ng * f,
                    hit.ns * f,
                )
            }
            Material::Conductor { reflectance } => {
                let f = if front { 1.0 } else { -1.0 };
                (
                    Bsdf::Mirror {
                        reflectance: scene.texture(*reflectance, &tc),
                    },
                    hit.ng * f,
                    hit.ns * f,
                )
            }
            Material::Dielectric { ior } => (Bsdf::Glass { eta: *ior }, hit.ng, hit.ns),
            Material::Emissive { .. } => unreachable!(),
        };
        if first_hit.is_none() {
            first_hit = Some(FirstHit {
                p: hit.p,
                t: hit.t,
                normal: if ns.dot(wo) >= 0.0 { ns } else { -ns },
                albedo: match bsdf {
                    Bsdf::Lambert { albedo } => albedo,
                    Bsdf::Mirror { reflectance } => reflectance,
                    _ => Vec3::ONE,
                },
                shape: hit.shape,
            });
        }
        if max_depth >= 0 && depth >= max_depth {
            break;
        }

        // A fixed number of dimensions per bounce keeps the sample
        // dimensions aligned across paths (good for low-discrepancy sets).
        let u_select = s.get_1d();
        let u_light = s.get_2d();
        let u_lobe = s.get_1d();
        let u_bsdf = s.get_2d();
        let u_rr = s.get_1d();

        let frame = crate::geometry::Frame::from_normal(ns);
        let wo_local = frame.to_local(wo);

        // Next-event estimation.
        if !bsdf.is_specular()
            && !scene.lights.is_empty()
            && let Some(ls) = sample_light(scene, hit.p, ng, u_select, u_light)
        {
            let wi_local = frame.to_local(ls.wi);
            // Reject light from below the geometric surface (leaks
            // through shading normals).
            if ls.wi.dot(ng) > 0.0 {
                let (f, bsdf_pdf) = bsdf.eval(wo_local, wi_local);
                if f != Vec3::ZERO && {
                    rays += 1;
                    !scene.primitives.occluded(&ls.shadow, ls.shadow_t)
                } {
                    let w = if ls.delta {
                        1.0
                    } else {
                        power_heuristic(ls.pdf, bsdf_pdf)
                    };
                    radiance += beta * f * wi_local.z.abs() * ls.li * (w / ls.pdf);
                }
            }
        }

        // Continue the path.
        let Some(bs) = bsdf.sample(wo_local, u_lobe, u_bsdf) else {
            break;
        };
        let wi = frame.to_world(bs.wi);
        if !bs.specular && wi.dot(ng) <= 0.0 {
            break;
        }
        beta *= bs.weight;
        specular = bs.specular;
        prev_pdf = bs.pdf;
        ray = Ray {
            o: offset_ray_origin(hit.p, hit.ng, wi),
            d: wi,
        };
        depth += 1;
        if depth > RR_START_DEPTH {
            let q = (1.0 - beta.max_element()).max(0.05);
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
        Light::Area { shape, radiance } => {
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
            let tc = TexCoord {
                uv: glam::Vec2::ZERO,
                p_world: ss.p,
                p_object: ss.p,
            };
            let (shadow, shadow_t) = spawn_ray_to(p, ng, ss.p);
            Some(LightSample {
                wi,
                li: scene.texture(*radiance, &tc),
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
