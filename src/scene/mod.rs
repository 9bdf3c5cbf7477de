//! The runtime scene: everything the integrator needs, validated and with
//! assets loaded. Built from a scene description by [`crate::scene::build`].

pub mod animation;
pub mod build;
pub mod demo;
pub mod file;
pub mod focus;
pub mod light_tree;
pub mod lights;
pub mod overrides;
pub mod settings;

use crate::camera::Camera;
use crate::geometry::shapes::{PrimId, Primitives, ShapeSample};
use crate::sampling::distribution::Distribution1D;
use crate::shading::light::{Light, luminance};
use crate::shading::material::{Material, TextureId};
use crate::shading::texture::{TexCoord, Texture};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Per-shape data the integrator looks up from a hit.
#[derive(Clone, Debug)]
pub struct ShapeInfo {
    /// Name given in the scene file, if any (a part of an imported file:
    /// its node's or material's name, unique in the scene).
    pub name: Option<String>,
    /// The `[[shapes]]` name of the imported file this shape is a part of
    /// (`focus_on` that name focuses on all its parts).
    pub group: Option<String>,
    /// Other names `focus_on` finds it by: an imported glTF part's node
    /// and mesh names, as the file spells them.
    pub aliases: Vec<String>,
    /// Its origin, world units: an imported part's node origin, a mesh's
    /// object origin, a sphere's centre, a quad's centre (`focus_on`'s
    /// `point = "origin"`).
    pub origin: Vec3,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// An area light that lens light sampling may pick.
#[derive(Clone, Copy, Debug)]
pub struct LensLight {
    /// Index into [`Scene::lights`].
    pub light: u32,
    /// The emissive shape.
    pub shape: u32,
    /// Bounding sphere of the shape: centre and radius, world units.
    pub center: Vec3,
    pub radius: f32,
    /// The centre in the scene camera's space.
    pub center_camera: Vec3,
    /// Selection weight (> 0): luminance of the radiance.
    pub weight: f32,
    /// The light's footprint on the lens, seen from the focal point of
    /// its centre's film position, over the aperture's radius
    /// (dimensionless, ≥ 0, `f32::INFINITY` when that focal point lies in
    /// the light's bounding sphere); computed once at construction by
    /// [`crate::camera::lens_auto::lens_footprint_ratio`]. Equally the
    /// light's image radius over its circle of confusion's radius on the
    /// film.
    pub footprint_ratio: f32,
    /// Whether `lens_light_sampling = "auto"` picks it: `footprint_ratio ≤`
    /// [`crate::camera::lens_auto::LENS_AUTO_MAX_RATIO`] (its image is
    /// small next to its blur, so most pixels of its bokeh see it through
    /// part of the aperture only).
    pub gains: bool,
}

/// A renderable scene.
pub struct Scene {
    pub camera: Camera,
    pub primitives: Primitives,
    pub shapes: Vec<ShapeInfo>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    /// Next-event estimation's light selection: a light tree over the
    /// finite emitters, the infinite lights by [`selection_weights`].
    pub light_sampler: lights::LightSampler,
    /// For each shape, the index of its area light (emissive shapes).
    pub shape_light: Vec<Option<u32>>,
    /// Lens light sampling ([`crate::render::integrator::connect_lens`]): the area
    /// lights it may pick (those in front of the camera), each with its
    /// bounding sphere and its selection weight, the luminance of its
    /// radiance (the small bright ones are what lens sampling finds badly).
    pub lens_lights: Vec<LensLight>,
    /// For each light, its index in [`Scene::lens_lights`].
    pub lens_light_of: Vec<Option<u32>>,
    /// The selection over all of [`Scene::lens_lights`] by weight, used
    /// when there are more than [`crate::render::integrator::LENS_CULL_MAX`] of them
    /// (fewer are culled per film position); `None` without lens lights.
    pub lens_select: Option<Distribution1D>,
    /// The same over the lights that `"auto"` picks ([`LensLight::gains`];
    /// the others weigh 0); `None` when none does.
    pub lens_select_auto: Option<Distribution1D>,
    /// Index of the environment light, if any.
    pub environment: Option<u32>,
    /// True if a ray can pick up emission: an environment light or an
    /// emissive material (without, the integrator traces no ray from a
    /// path's last vertex). Read per sample, so computed once here.
    pub has_emitters: bool,
    /// Centre and radius of the scene's bounding sphere, world units.
    pub world_center: Vec3,
    pub world_radius: f32,
}

/// Adds an area light to `lights` for every shape with an emissive
/// material, and returns each shape's light (`None`: not emissive). A
/// principled material's emission is an area light too: a constant one
/// as a constant texture added to `textures` (one per material), a
/// textured one as its texture scaled by factor × strength.
fn area_lights(
    shapes: &[ShapeInfo],
    materials: &[Material],
    textures: &mut Vec<Texture>,
    lights: &mut Vec<Light>,
) -> Vec<Option<u32>> {
    let mut shape_light = vec![None; shapes.len()];
    let mut principled_radiance: Vec<Option<(TextureId, Vec3)>> = vec![None; materials.len()];
    for (m, slot) in materials.iter().zip(principled_radiance.iter_mut()) {
        if let Material::Principled(p) = m
            && p.emits()
        {
            let e = p.params().emission;
            *slot = Some(match e.texture {
                None => {
                    textures.push(Texture::Constant(p.emission(&|_| Vec3::ONE)));
                    (textures.len() as TextureId - 1, Vec3::ONE)
                }
                Some(t) => (t, e.factor * p.params().emission_strength),
            });
        }
    }
    for (i, s) in shapes.iter().enumerate() {
        let radiance = match &materials[s.material as usize] {
            Material::Emissive { radiance } => Some((*radiance, Vec3::ONE)),
            Material::Principled(_) => principled_radiance[s.material as usize],
            Material::Diffuse { .. }
            | Material::Conductor { .. }
            | Material::Dielectric { .. }
            | Material::RoughConductor { .. }
            | Material::RoughDielectric { .. }
            | Material::Plastic { .. } => None,
        };
        if let Some((radiance, scale)) = radiance {
            shape_light[i] = Some(lights.len() as u32);
            lights.push(Light::Area {
                shape: i as u32,
                radiance,
                scale,
            });
        }
    }
    shape_light
}

impl Scene {
    /// Assembles a scene and builds next-event estimation's light sampler
    /// and lens light sampling's lights.
    /// Area lights are created here for every shape with an emissive
    /// material; `lights` holds the others.
    pub fn new(
        camera: Camera,
        primitives: Primitives,
        shapes: Vec<ShapeInfo>,
        materials: Vec<Material>,
        textures: Vec<Texture>,
        mut lights: Vec<Light>,
    ) -> Self {
        let mut textures = textures;
        let shape_light = area_lights(&shapes, &materials, &mut textures, &mut lights);
        let bounds = primitives.bounds();
        let (world_center, world_radius) = if bounds.is_empty() {
            (Vec3::ZERO, 1.0)
        } else {
            (bounds.center(), (bounds.extent().length() * 0.5).max(1e-3))
        };
        let environment = lights
            .iter()
            .position(|l| matches!(l, Light::Environment(_)))
            .map(|i| i as u32);
        let has_emitters = environment.is_some()
            || materials
                .iter()
                .any(|m| m.emission(|_| Vec3::ONE).is_some());
        let mut scene = Self {
            camera,
            primitives,
            shapes,
            materials,
            textures,
            lights,
            light_sampler: lights::LightSampler::default(),
            shape_light,
            lens_lights: Vec::new(),
            lens_light_of: Vec::new(),
            lens_select: None,
            lens_select_auto: None,
            environment,
            has_emitters,
            world_center,
            world_radius,
        };
        scene.light_sampler = scene.next_event_sampler();
        scene.set_lens_lights();
        scene
    }

    /// Next-event estimation's light sampler: each light weighted by its
    /// mean importance at the points the camera sees
    /// ([`Scene::reference_points`], [`selection_weights`]).
    fn next_event_sampler(&self) -> lights::LightSampler {
        let refs = self.reference_points();
        let importance: Vec<f32> = self
            .lights
            .iter()
            .map(|l| {
                refs.iter()
                    .map(|&x| self.light_importance(l, x))
                    .sum::<f32>()
                    / refs.len() as f32
            })
            .collect();
        lights::LightSampler::new(
            &self.lights,
            &selection_weights(&importance),
            &self.primitives,
            &|tex, scale, prim| self.mean_prim_radiance(tex, scale, prim),
        )
    }

    /// Lens light sampling's light for light `i`: an area light of
    /// positive area and radiance, not wholly behind the camera; `None`
    /// for any other.
    fn lens_light(&self, i: usize, l: &Light) -> Option<LensLight> {
        let Light::Area {
            shape,
            radiance,
            scale,
        } = l
        else {
            return None;
        };
        let ss = self.primitives.sample_shape(*shape, Vec2::splat(0.5));
        let weight = match self.textures[*radiance as usize] {
            Texture::Constant(c) => luminance(*scale * c),
            _ => self.mean_area_radiance(*shape, *radiance, *scale),
        };
        let b = self.primitives.shape_bounds(*shape);
        if b.is_empty() || ss.pdf_area <= 0.0 || !(weight.is_finite() && weight > 0.0) {
            return None;
        }
        let (center, radius) = (b.center(), 0.5 * b.extent().length());
        if self.camera.depth(center) + radius <= 0.0 {
            return None;
        }
        // The light's size for the criterion: the radius of a sphere
        // of its area, `√(area/4π)` (a sphere's own radius), or its
        // bounding radius if smaller; a flat or thin light (a strip)
        // counts smaller than its bounding sphere.
        let area = self.primitives.shape_area(*shape);
        let size = radius.min((area / (4.0 * PI)).sqrt());
        let footprint_ratio = crate::camera::lens_auto::lens_footprint_ratio(
            &self.camera,
            self.camera.frame.to_camera_point(center),
            size,
        );
        Some(LensLight {
            light: i as u32,
            shape: *shape,
            center,
            radius,
            center_camera: self.camera.frame.to_camera_point(center),
            weight,
            footprint_ratio,
            gains: footprint_ratio <= crate::camera::lens_auto::LENS_AUTO_MAX_RATIO,
        })
    }

    /// Lens light sampling's lights ([`Scene::lens_light`]) and their
    /// selections: over all of them, and over those `"auto"` picks.
    fn set_lens_lights(&mut self) {
        let mut lens_lights = Vec::new();
        let mut lens_light_of = vec![None; self.lights.len()];
        for (i, l) in self.lights.iter().enumerate() {
            if let Some(ll) = self.lens_light(i, l) {
                lens_light_of[i] = Some(lens_lights.len() as u32);
                lens_lights.push(ll);
            }
        }
        if !lens_lights.is_empty() {
            let w: Vec<f32> = lens_lights.iter().map(|l| l.weight).collect();
            self.lens_select = Some(Distribution1D::new(&w));
        }
        if lens_lights.iter().any(|l| l.gains) {
            let w: Vec<f32> = lens_lights
                .iter()
                .map(|l| if l.gains { l.weight } else { 0.0 })
                .collect();
            self.lens_select_auto = Some(Distribution1D::new(&w));
        }
        self.lens_lights = lens_lights;
        self.lens_light_of = lens_light_of;
    }

    /// The selection of lens light sampling over all its lights
    /// (`auto = false`, [`Scene::lens_select`]) or over those that
    /// `"auto"` picks ([`Scene::lens_select_auto`]); `None` when there is
    /// no light to pick.
    pub fn lens_selection(&self, auto: bool) -> Option<&Distribution1D> {
        if auto {
            self.lens_select_auto.as_ref()
        } else {
            self.lens_select.as_ref()
        }
    }

    /// Evaluates texture `id` at a point.
    #[inline]
    pub fn texture(&self, id: TextureId, tc: &TexCoord) -> Vec3 {
        self.textures[id as usize].eval(tc)
    }

    /// Points the camera sees (first hits of an 8×8 grid of rays through
    /// the lens centre); the scene centre if it sees nothing.
    fn reference_points(&self) -> Vec<Vec3> {
        let mut pts = Vec::new();
        let (w, h) = (self.camera.width() as f32, self.camera.height() as f32);
        for j in 0..8 {
            for i in 0..8 {
                let film = Vec2::new((i as f32 + 0.5) / 8.0 * w, (j as f32 + 0.5) / 8.0 * h);
                let q = self.camera.film_to_plane(film);
                let ray = crate::geometry::Ray::new(
                    self.camera.frame.position,
                    self.camera.frame.to_world_dir(q),
                );
                if let Some(hit) = self.primitives.intersect(&ray, f32::INFINITY) {
                    pts.push(hit.p);
                }
            }
        }
        if pts.is_empty() {
            pts.push(self.world_center);
        }
        pts
    }

    /// Estimated irradiance (luminance, W/m², unoccluded, receiver cosine
    /// ignored) that a light delivers at the point `x`; used only to choose
    /// lights in proportion to their contribution to what the camera sees.
    /// Luminance of an area light's radiance `scale × radiance(uv)`
    /// averaged over 16 stratified surface points (W·m⁻²·sr⁻¹; exact for a
    /// constant, an estimate for a texture: it weighs light selection only).
    fn mean_area_radiance(&self, shape: u32, radiance: TextureId, scale: Vec3) -> f32 {
        let mut sum = 0.0;
        for i in 0..16 {
            let u = Vec2::new((i % 4) as f32 / 4.0 + 0.125, (i / 4) as f32 / 4.0 + 0.125);
            let s = self.primitives.sample_shape(shape, u);
            sum += luminance(self.area_radiance(radiance, scale, &s));
        }
        sum / 16.0
    }

    /// An area light's radiance at a sampled point of its surface,
    /// `scale × radiance(uv)`, W·m⁻²·sr⁻¹.
    #[inline]
    pub fn area_radiance(&self, radiance: TextureId, scale: Vec3, s: &ShapeSample) -> Vec3 {
        let tc = TexCoord {
            uv: s.uv,
            uv1: s.uv1,
            p_world: s.p,
            p_object: s.p_object,
        };
        scale * self.texture(radiance, &tc)
    }

    /// Luminance of an area light's radiance `scale × radiance(uv)` over
    /// primitive `prim` (W·m⁻²·sr⁻¹): exact for a constant; for a texture
    /// the mean of 4 stratified points (it weighs light selection only).
    fn mean_prim_radiance(&self, radiance: TextureId, scale: Vec3, prim: PrimId) -> f32 {
        if let Texture::Constant(c) = self.textures[radiance as usize] {
            return luminance(scale * c);
        }
        let mut sum = 0.0;
        for k in 0..4 {
            let u = Vec2::new(0.25 + 0.5 * (k % 2) as f32, 0.25 + 0.5 * (k / 2) as f32);
            let s = self.primitives.sample_prim(prim, u);
            sum += luminance(self.area_radiance(radiance, scale, &s));
        }
        sum / 4.0
    }

    fn light_importance(&self, l: &Light, x: Vec3) -> f32 {
        let e = match l {
            Light::Point {
                position,
                intensity,
            } => luminance(*intensity) / (*position - x).length_squared().max(1e-6),
            Light::Directional { irradiance, .. } => luminance(*irradiance),
            Light::Spot(s) => {
                let d = x - s.position;
                let d2 = d.length_squared().max(1e-6);
                luminance(s.intensity_toward(d.normalize_or_zero())) / d2
            }
            Light::Area {
                shape,
                radiance,
                scale,
            } => {
                // Mean radiance times the solid angle A/d² (d at least the
                // light's own size).
                let area = self.primitives.shape_area(*shape);
                let b = self.primitives.shape_bounds(*shape);
                let d2 = (b.center() - x).length_squared().max(area).max(1e-6);
                self.mean_area_radiance(*shape, *radiance, *scale) * area / d2
            }
            Light::Environment(env) => {
                let l = match &env.map {
                    None => env.radiance,
                    Some(m) => env.radiance * m.mean_radiance(),
                };
                PI * luminance(l)
            }
        };
        if e.is_finite() && e > 0.0 { e } else { 0.0 }
    }
}

/// Light-selection weights from each light's estimated irradiance `Eᵢ` at
/// the points the camera sees: `wᵢ = 0.9·Eᵢ/ΣE + 0.1/N`. Next-event
/// estimation uses them to split its choice between the infinite lights
/// and the light tree, and among the infinite lights
/// ([`lights::LightSampler`]); the tree picks the finite ones per point.
///
/// Selection by total power over-samples a dim environment in a large
/// scene (its power grows with the scene's bounding sphere) and starves a
/// nearby lamp; irradiance where the camera looks is what matters. The
/// uniform tenth bounds every light's probability below by 0.1/N, so no
/// light is ever left unsampled.
pub fn selection_weights(importance: &[f32]) -> Vec<f32> {
    let n = importance.len();
    let total: f32 = importance.iter().sum();
    importance
        .iter()
        .map(|&p| {
            let share = if total > 0.0 {
                p / total
            } else {
                1.0 / n as f32
            };
            0.9 * share + 0.1 / n as f32
        })
        .collect()
}
