//! The runtime scene: everything the integrator needs, validated and with
//! assets loaded. Built from a scene description by [`crate::scene_build`].

use crate::camera::Camera;
use crate::distribution::Distribution1D;
use crate::light::{Light, luminance};
use crate::material::{Material, TextureId};
use crate::primitives::Primitives;
use crate::texture::{TexCoord, Texture};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Per-shape data the integrator looks up from a hit.
#[derive(Clone, Debug)]
pub struct ShapeInfo {
    /// Name given in the scene file, if any.
    pub name: Option<String>,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

/// A renderable scene.
pub struct Scene {
    pub camera: Camera,
    pub primitives: Primitives,
    pub shapes: Vec<ShapeInfo>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    /// Light-selection distribution for next-event estimation, by power.
    pub light_select: Distribution1D,
    /// For each shape, the index of its area light (emissive shapes).
    pub shape_light: Vec<Option<u32>>,
    /// Index of the environment light, if any.
    pub environment: Option<u32>,
    /// Centre and radius of the scene's bounding sphere, world units.
    pub world_center: Vec3,
    pub world_radius: f32,
}

impl Scene {
    /// Assembles a scene and computes the light-selection distribution.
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
        let mut shape_light = vec![None; shapes.len()];
        for (i, s) in shapes.iter().enumerate() {
            if let Material::Emissive { radiance } = materials[s.material as usize] {
                shape_light[i] = Some(lights.len() as u32);
                lights.push(Light::Area {
                    shape: i as u32,
                    radiance,
                });
            }
        }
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
        let mut scene = Self {
            camera,
            primitives,
            shapes,
            materials,
            textures,
            lights,
            light_select: Distribution1D::new(&[]),
            shape_light,
            environment,
            world_center,
            world_radius,
        };
        let power: Vec<f32> = scene.lights.iter().map(|l| scene.light_power(l)).collect();
        scene.light_select = Distribution1D::new(&power);
        scene
    }

    /// Evaluates texture `id` at a point.
    #[inline]
    pub fn texture(&self, id: TextureId, tc: &TexCoord) -> Vec3 {
        self.textures[id as usize].eval(tc)
    }

    /// Approximate emitted power (luminance, W) of a light, used only to
    /// choose lights in proportion to their contribution.
    fn light_power(&self, l: &Light) -> f32 {
        let r2 = self.world_radius * self.world_radius;
        let p = match l {
            Light::Point { intensity, .. } => 4.0 * PI * luminance(*intensity),
            Light::Directional { irradiance, .. } => PI * r2 * luminance(*irradiance),
            Light::Area { shape, radiance } => {
                // Mean radiance over a few surface samples.
                let mut sum = 0.0;
                for i in 0..16 {
                    let u = Vec2::new((i % 4) as f32 / 4.0 + 0.125, (i / 4) as f32 / 4.0 + 0.125);
                    let s = self.primitives.sample_shape(*shape, u);
                    let tc = TexCoord {
                        uv: u,
                        p_world: s.p,
                        p_object: s.p,
                    };
                    sum += luminance(self.texture(*radiance, &tc));
                }
                PI * self.primitives.shape_area(*shape) * sum / 16.0
            }
            Light::Environment(env) => {
                let l = match &env.map {
                    None => env.radiance,
                    Some(m) => env.radiance * m.mean_radiance(),
                };
                4.0 * PI * PI * r2 * luminance(l)
            }
        };
        if p.is_finite() && p > 0.0 { p } else { 0.0 }
    }
}
