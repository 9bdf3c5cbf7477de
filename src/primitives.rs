//! The world-space primitives of a scene (spheres, quads, triangles) and
//! the acceleration structure over them: closest-hit and any-hit queries,
//! and uniform area sampling of a shape for area lights.

use crate::geometry::{Aabb, Ray, Transform};
use crate::mesh::Mesh;
use glam::{Vec2, Vec3};

/// A ray–surface intersection.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    /// Distance along the (unit) ray, world units.
    pub t: f32,
    /// Hit point, world space.
    pub p: Vec3,
    /// Unit geometric normal: outward for spheres, `u × v` for quads,
    /// `(v1−v0) × (v2−v0)` for triangles (counter-clockwise front). Not
    /// flipped toward the ray.
    pub ng: Vec3,
    /// Unit shading normal (interpolated vertex normals, or `ng`), flipped
    /// if needed to lie in the same hemisphere as `ng`.
    pub ns: Vec3,
    /// Surface parameterization: sphere (φ/2π, θ/π); quad (a, b) along its
    /// edges; triangle: interpolated vertex uvs or barycentrics (b1, b2).
    pub uv: Vec2,
    /// The hit point in the shape's object space (for solid textures).
    pub p_object: Vec3,
    /// Index of the scene shape this primitive belongs to (as passed to the
    /// builder).
    pub shape: u32,
}

/// A point sampled uniformly by area on a shape.
#[derive(Clone, Copy, Debug)]
pub struct ShapeSample {
    pub p: Vec3,
    /// Unit geometric normal at `p` (same convention as [`Hit::ng`]).
    pub n: Vec3,
    /// Probability density with respect to area, 1/world-unit² (= 1/area).
    pub pdf_area: f32,
}

/// Size figures of the built structure, for `--stats` and benchmarks.
#[derive(Clone, Copy, Debug, Default)]
pub struct PrimitiveStats {
    pub triangles: usize,
    pub spheres: usize,
    pub quads: usize,
    pub bvh_nodes: usize,
    /// Bytes held by primitive and BVH storage.
    pub bytes: usize,
    /// BVH build time, seconds.
    pub build_seconds: f64,
}

/// Collects primitives before the acceleration structure is built.
#[derive(Default)]
pub struct PrimitivesBuilder {}

impl PrimitivesBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// A sphere of `radius` (world units) at `center` (world).
    /// `object_to_world` only defines `Hit::p_object`.
    pub fn add_sphere(&mut self, center: Vec3, radius: f32, object_to_world: &Transform, shape: u32) {
        let _ = (center, radius, object_to_world, shape);
        todo!()
    }

    /// The parallelogram `corner + a·u + b·v`, `a, b ∈ [0, 1]` (world).
    /// `object_to_world` only defines `Hit::p_object`.
    pub fn add_quad(&mut self, corner: Vec3, u: Vec3, v: Vec3, object_to_world: &Transform, shape: u32) {
        let _ = (corner, u, v, object_to_world, shape);
        todo!()
    }

    /// A triangle mesh placed in the world by `object_to_world`.
    pub fn add_mesh(&mut self, mesh: &Mesh, object_to_world: &Transform, shape: u32) {
        let _ = (mesh, object_to_world, shape);
        todo!()
    }

    /// Builds the BVH.
    pub fn build(self) -> Primitives {
        todo!()
    }
}

/// All primitives of a scene with their BVH.
pub struct Primitives {}

impl Primitives {
    /// The closest hit with `t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let _ = (ray, t_max);
        todo!()
    }

    /// True if anything is hit with `t < t_max` (shadow rays).
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let _ = (ray, t_max);
        todo!()
    }

    /// Total surface area of a shape, world units².
    pub fn shape_area(&self, shape: u32) -> f32 {
        let _ = shape;
        todo!()
    }

    /// A point uniformly distributed by area on `shape`; `u` in [0,1)².
    pub fn sample_shape(&self, shape: u32, u: Vec2) -> ShapeSample {
        let _ = (shape, u);
        todo!()
    }

    /// World bounds of one shape.
    pub fn shape_bounds(&self, shape: u32) -> Aabb {
        let _ = shape;
        todo!()
    }

    /// World bounds of everything.
    pub fn bounds(&self) -> Aabb {
        todo!()
    }

    pub fn stats(&self) -> PrimitiveStats {
        todo!()
    }
}
