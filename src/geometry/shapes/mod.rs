//! The world-space primitives of a scene (spheres, quads, triangles) and
//! the acceleration structure over them: closest-hit and any-hit queries,
//! and uniform area sampling of a shape for area lights.
//!
//! Each kind lives in its own file with the same four functions (bounds,
//! intersect, finish the hit record, sample by area) and its scene-file
//! reader (`KEYS`, `from_desc`): `sphere`, `quad`, `triangle`
//! (meshes). This file is the registry: [`ShapeType`] (the `type` names
//! of `[[shapes]]`), `ShapeSource` (a parsed shape, dispatching to its
//! kind) and `PrimKind` (the kind of a BVH leaf slot), each matched
//! exhaustively.
//!
//! # Conventions
//!
//! * Everything is stored in world space. A mesh is transformed at
//!   [`PrimitivesBuilder::add_mesh`] time: positions with the matrix,
//!   vertex normals with the normal matrix `(M₃ₓ₃⁻¹)ᵀ` (renormalized).
//! * Mirroring transforms (`det M < 0`) reverse the winding of the
//!   transformed vertices. The stored vertex order is kept (so barycentrics
//!   and uvs keep referring to the original vertices) and the mesh is
//!   flagged instead: its `ng` is `−normalize((v1−v0) × (v2−v0))` of the
//!   world vertices, which equals the normal-matrix image of the
//!   object-space `(v1−v0) × (v2−v0)`. So the front (counter-clockwise in
//!   object space) stays the front, and `ng` agrees with the transformed
//!   vertex normals.
//! * Sphere uv: `n = (p − c)/r` in world space, `φ = atan2(n.y, n.x)` in
//!   `[0, 2π)`, `θ = acos(n.z)` in `[0, π]`, `uv = (φ/2π, θ/π)`.
//! * Intersections accept `0 < t < t_max`, with no `t_min` epsilon:
//!   secondary rays must start at [`crate::geometry::offset_ray_origin`]
//!   (or use [`crate::geometry::spawn_ray_to`]). Triangles use the
//!   watertight test of Woop, Benthin and Wald (2013), with the double
//!   precision fallback on exactly-zero edge functions; the triangle hit
//!   point is `b0·v0 + b1·v1 + b2·v2` (not `o + t·d`); the sphere uses the
//!   Hearn–Baker discriminant and the cancellation-free root pair
//!   `q = −(b + sign(b)·√Δ)`, `t = q/a, c/q`, and its hit point is
//!   re-projected onto the sphere; the quad hit point is
//!   `corner + a·u + b·v`.
//! * Degenerate input is dropped silently: spheres with a radius that is
//!   not finite and positive, quads with `u × v = 0` or non-finite data,
//!   triangles with an out-of-range index or a non-finite vertex.
//!   Zero-area triangles are kept but never hit.
//!
//! # Memory
//!
//! Per triangle: 12 B of indices, a slot of a leaf block (160 B per four
//! slots: the three world vertices in SIMD lanes and the primitive
//! reference; see `leaf.rs`), ~11 B of 4-wide BVH nodes (128-byte nodes,
//! leaves of up to two blocks) and 4 B of the area CDF for light
//! sampling; per vertex 12 B position (+12 B normal, +8 B uv, +8 B second
//! uv, +16 B tangent, each only when the mesh has it). Traversal and the
//! leaf tests read only the nodes and the blocks (spheres and quads from
//! their arrays); a closest hit's record reads the hit triangle's indices
//! and vertex attributes. [`Primitives::stats`] reports the capacity of
//! every vector, and separately what traversal reads.

pub mod desc;
mod leaf;
mod quad;
mod sphere;
#[cfg(test)]
mod tests;
mod triangle;

pub(crate) use quad::QuadShape;
pub(crate) use sphere::SphereShape;
pub(crate) use triangle::MeshShape;

use crate::geometry::bvh::wide::{WideBvh, WideRay};
use crate::geometry::bvh::{self, BuildPrim};
use crate::geometry::mesh::Mesh;
use crate::geometry::shapes::desc::ShapeDesc;
use crate::geometry::{Aabb, Ray, Transform};
use crate::params::{Ctx, KeyPath, Kind, R};
use crate::sampling::distribution::Distribution1D;
use glam::{Mat4, Vec2, Vec3, Vec4};
use leaf::LeafBlock;
use quad::Quad;
use rayon::prelude::*;
use sphere::Sphere;
use std::collections::HashMap;
use std::mem::size_of;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use triangle::{MeshPart, TriRay};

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
    /// The second uv set (glTF `TEXCOORD_1`) of a mesh that has one;
    /// `uv` otherwise.
    pub uv1: Vec2,
    /// The hit point in the shape's object space (for solid textures).
    pub p_object: Vec3,
    /// Tangents `∂p/∂u`, `∂p/∂v` of the uv parameterization, world units
    /// per unit of uv (not normalized; for normal maps). Triangles without
    /// uvs (or with degenerate ones) use their barycentric parameters; a
    /// mesh whose frame follows its second set uses that set's; a
    /// mesh with vertex tangents gives its own frame instead: `dpdu` the
    /// interpolated tangent, `dpdv = w · (n × t)` (`n` the interpolated
    /// vertex normal, `w` the sign of the interpolated handedness).
    pub dpdu: Vec3,
    pub dpdv: Vec3,
    /// Index of the scene shape this primitive belongs to (as passed to the
    /// builder).
    pub shape: u32,
    /// The primitive hit, as [`Primitives::emitter_parts`] names it (a
    /// triangle, sphere or quad of the scene; opaque otherwise).
    pub prim: PrimId,
}

/// One primitive of the scene (a triangle, a sphere or a quad), opaque:
/// from [`Hit::prim`] and [`EmitterPart::prim`], for
/// [`Primitives::sample_prim`] and per-primitive light sampling.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct PrimId(u32);

impl PrimId {
    /// The raw value (dense per kind: for look-up tables).
    pub fn raw(self) -> u32 {
        self.0
    }
}

/// One emitting piece of a shape for many-light sampling: a sphere, a
/// quad or one triangle of a mesh.
#[derive(Clone, Copy, Debug)]
pub struct EmitterPart {
    pub prim: PrimId,
    /// Surface area, world units².
    pub area: f32,
    /// World bounds.
    pub bounds: Aabb,
    /// The unit front normal of a flat part (quad, triangle); `None` for
    /// a sphere (it emits outward in every direction).
    pub normal: Option<Vec3>,
}

/// A point sampled on a shape (uniformly by area from
/// [`Primitives::sample_shape`]), with what a texture lookup there needs.
#[derive(Clone, Copy, Debug)]
pub struct ShapeSample {
    pub p: Vec3,
    /// Unit geometric normal at `p` (same convention as [`Hit::ng`]).
    pub n: Vec3,
    /// Probability density with respect to area, 1/world-unit² (= 1/area).
    pub pdf_area: f32,
    /// Surface parameterization at `p`, as [`Hit::uv`] would give there.
    pub uv: Vec2,
    /// The second uv set there, as [`Hit::uv1`].
    pub uv1: Vec2,
    /// `p` in the shape's object space, as [`Hit::p_object`].
    pub p_object: Vec3,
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
    /// Bytes of what closest-hit and any-hit traversal and the
    /// intersection tests read: the wide BVH nodes and the leaf blocks
    /// (primitive references and triangle vertices), plus spheres and
    /// quads. (A closest hit's record then reads the hit triangle's
    /// indices and vertex data.)
    pub trace_bytes: usize,
    /// BVH build time (primitive boxes, binary SAH build, collapse to the
    /// wide tree, primitive reorder), wall seconds.
    pub build_seconds: f64,
    /// SAH cost of the binary tree and of the 4-wide tree traced
    /// ([`bvh::Bvh::sah_cost`], [`WideBvh::sah_cost`]).
    pub sah_binary: f64,
    pub sah_wide: f64,
}

// ---------------------------------------------------------------------
// Registry, scene side: the `type` of a `[[shapes]]` table.
// ---------------------------------------------------------------------

/// The kinds of `[[shapes]]`, by their `type` name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapeType {
    Sphere,
    Quad,
    Mesh,
    /// A glTF file: expanded by the scene builder into one mesh per
    /// primitive ([`crate::import`]), never a `ShapeSource` itself.
    Gltf,
}

impl Kind for ShapeType {
    const NAMES: &'static [&'static str] = &ShapeType::NAMES;
    fn from_name(name: &str) -> Option<Self> {
        ShapeType::from_name(name)
    }
    fn name(self) -> &'static str {
        ShapeType::name(self)
    }
}

impl ShapeType {
    /// Every kind, in the order of [`ShapeType::NAMES`].
    pub const ALL: [ShapeType; 4] = [
        ShapeType::Sphere,
        ShapeType::Quad,
        ShapeType::Mesh,
        ShapeType::Gltf,
    ];
    /// The `type` names, as listed in error messages.
    pub const NAMES: [&'static str; 4] = ["sphere", "quad", "mesh", "gltf"];

    pub fn name(self) -> &'static str {
        match self {
            ShapeType::Sphere => "sphere",
            ShapeType::Quad => "quad",
            ShapeType::Mesh => "mesh",
            ShapeType::Gltf => "gltf",
        }
    }

    pub fn from_name(name: &str) -> Option<ShapeType> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The keys of `[[shapes]]` this kind reads besides the common ones
    /// (`name`, `material` and the transform).
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            ShapeType::Sphere => SphereShape::KEYS,
            ShapeType::Quad => QuadShape::KEYS,
            ShapeType::Mesh => MeshShape::KEYS,
            ShapeType::Gltf => &["file"],
        }
    }
}

/// Where a shape is placed: its object-to-world transform and the scale it
/// was built from (a sphere checks that it is uniform).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Placement {
    pub(crate) transform: Transform,
    pub(crate) scale: Vec3,
}

/// Loaded mesh files, by resolved path.
pub(crate) type MeshAssets = HashMap<PathBuf, Arc<Mesh>>;

/// A validated `[[shapes]]` entry (world space, or a mesh file still to be
/// loaded).
#[derive(Clone, Debug)]
pub(crate) enum ShapeSource {
    Sphere(SphereShape),
    Quad(QuadShape),
    Mesh(MeshShape),
}

impl ShapeSource {
    /// Reads the kind-specific keys of `s` (the common keys and the
    /// allowed-key check are the caller's).
    pub(crate) fn from_desc(
        ty: ShapeType,
        cx: &Ctx,
        path: &KeyPath,
        s: &ShapeDesc,
        place: &Placement,
    ) -> R<Self> {
        Ok(match ty {
            ShapeType::Sphere => Self::Sphere(SphereShape::from_desc(cx, path, s, place)?),
            ShapeType::Quad => Self::Quad(QuadShape::from_desc(cx, path, s, place)?),
            ShapeType::Mesh => Self::Mesh(MeshShape::from_desc(cx, path, s, place)?),
            ShapeType::Gltf => unreachable!("the scene builder plans glTF shapes as imports"),
        })
    }

    /// The asset file this shape needs loaded, if any.
    pub(crate) fn mesh_file(&self) -> Option<&Path> {
        match self {
            Self::Sphere(_) | Self::Quad(_) => None,
            Self::Mesh(m) => m.file(),
        }
    }

    /// Nearest and farthest value of `depth` (the camera's view-axis
    /// depth) over the shape.
    pub(crate) fn depth_range(
        &self,
        transform: &Transform,
        depth: &dyn Fn(Vec3) -> f32,
        meshes: &MeshAssets,
    ) -> (f32, f32) {
        match self {
            Self::Sphere(s) => s.depth_range(depth),
            Self::Quad(q) => q.depth_range(depth),
            Self::Mesh(m) => m.depth_range(transform, depth, meshes),
        }
    }

    /// Its origin, world units: a sphere's centre, a quad's centre, a
    /// mesh's object origin placed by `transform`.
    pub(crate) fn origin(&self, transform: &Transform) -> Vec3 {
        match self {
            Self::Sphere(s) => s.center(),
            Self::Quad(q) => q.center(),
            Self::Mesh(_) => transform.m.transform_point3(Vec3::ZERO),
        }
    }

    /// The checks that need the loaded assets (a mesh file's vertices
    /// within the world limits); spheres and quads were checked when read.
    pub(crate) fn check_assets(
        &self,
        cx: &Ctx,
        path: &KeyPath,
        transform: &Transform,
        meshes: &MeshAssets,
    ) -> R<()> {
        match self {
            Self::Sphere(_) | Self::Quad(_) => Ok(()),
            Self::Mesh(m) => m.check_world(cx, path, transform, meshes),
        }
    }

    /// Whether the shape's primitives fit beside those `b` holds: at most
    /// [`MAX_PRIMS_PER_KIND`] of each kind (a [`PrimRef`]'s index bits);
    /// the error names the shape. A mesh counts all its triangles
    /// (degenerate ones are dropped later).
    pub(crate) fn check_room(
        &self,
        cx: &Ctx,
        path: &KeyPath,
        b: &PrimitivesBuilder,
        meshes: &MeshAssets,
    ) -> R<()> {
        let (have, adding, what) = match self {
            Self::Sphere(_) => (b.data.spheres.len(), 1, "spheres"),
            Self::Quad(_) => (b.data.quads.len(), 1, "quads"),
            Self::Mesh(m) => (b.data.tris.len(), m.triangle_count(meshes), "triangles"),
        };
        if fits(have, adding) {
            return Ok(());
        }
        Err(cx.err(
            path,
            format!(
                "brings the scene to {} {what}; a scene holds at most {MAX_PRIMS_PER_KIND} (2^30) of each kind of primitive",
                have + adding
            ),
        ))
    }

    /// Adds the shape's primitives as scene shape `id`.
    pub(crate) fn add_to(
        &self,
        b: &mut PrimitivesBuilder,
        transform: &Transform,
        id: u32,
        meshes: &MeshAssets,
    ) {
        match self {
            Self::Sphere(s) => s.add_to(b, transform, id),
            Self::Quad(q) => q.add_to(b, transform, id),
            Self::Mesh(m) => m.add_to(b, transform, id, meshes),
        }
    }
}

/// `(min, max)` of `depth` over `points` (`(∞, −∞)` for none).
fn depth_span(points: impl Iterator<Item = Vec3>, depth: &dyn Fn(Vec3) -> f32) -> (f32, f32) {
    points.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| {
        let z = depth(p);
        (a.min(z), b.max(z))
    })
}

// ---------------------------------------------------------------------
// Registry, primitive side: the kind of a BVH leaf slot.
// ---------------------------------------------------------------------

/// The kinds of primitives the BVH holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PrimKind {
    Triangle = 0,
    Sphere = 1,
    Quad = 2,
}

/// The most primitives of one kind (triangles, spheres or quads) a scene
/// holds: 2³⁰, the index bits of a `PrimRef`.
pub const MAX_PRIMS_PER_KIND: usize = PrimRef::INDEX_MASK as usize + 1;

/// Whether `adding` primitives of a kind fit beside `have` of it.
fn fits(have: usize, adding: usize) -> bool {
    have.saturating_add(adding) <= MAX_PRIMS_PER_KIND
}

impl PrimKind {
    /// True if `index` fits the 30 index bits of a [`PrimRef`].
    fn fits(index: usize) -> bool {
        index <= PrimRef::INDEX_MASK as usize
    }
}

/// A compact (4-byte) primitive reference in BVH leaf order: the
/// [`PrimKind`] in the top two bits, the index into that kind's array in
/// the low 30. Built only by [`PrimRef::new`] and decoded only by
/// [`PrimRef::kind`], so the tag is always one of the kinds; the fourth
/// tag is [`PrimRef::PAD`], an empty leaf slot, which is never decoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PrimRef(u32);

impl PrimRef {
    const SHIFT: u32 = 30;
    const INDEX_MASK: u32 = (1 << Self::SHIFT) - 1;
    /// An empty slot of a leaf block (tag 3, no kind).
    const PAD: PrimRef = PrimRef(3 << Self::SHIFT);

    /// True for a triangle (false for [`PrimRef::PAD`]).
    #[inline(always)]
    fn is_triangle(self) -> bool {
        self.0 >> Self::SHIFT == PrimKind::Triangle as u32
    }

    #[inline]
    fn new(kind: PrimKind, index: usize) -> Self {
        debug_assert!(PrimKind::fits(index));
        Self(((kind as u32) << Self::SHIFT) | index as u32)
    }

    #[inline(always)]
    fn kind(self) -> PrimKind {
        match self.0 >> Self::SHIFT {
            0 => PrimKind::Triangle,
            1 => PrimKind::Sphere,
            2 => PrimKind::Quad,
            tag => unreachable!("PrimRef tag {tag} is no PrimKind"),
        }
    }

    #[inline(always)]
    fn index(self) -> u32 {
        self.0 & Self::INDEX_MASK
    }
}

/// Marks "no normals / no uvs" in [`MeshPart`].
const NONE: u32 = u32::MAX;

/// A piece of a shape: what one `add_*` call contributed.
#[derive(Clone, Copy, Debug)]
enum Part {
    Sphere(u32),
    Quad(u32),
    Mesh(u32),
}

/// A scene shape while it is being built: its parts so far.
#[derive(Clone, Debug)]
struct ShapeParts {
    id: u32,
    parts: Vec<Part>,
    /// Areas of `parts`, world units².
    part_areas: Vec<f64>,
    bounds: Aabb,
}

impl ShapeParts {
    /// The finished shape: total area and the parts by area.
    fn finish(self) -> ShapeEntry {
        let mut acc = 0.0;
        let sums: Vec<f64> = self
            .part_areas
            .iter()
            .map(|&a| {
                acc += a;
                acc
            })
            .collect();
        let total: f64 = self.part_areas.iter().sum();
        let mut parts = self.parts;
        parts.shrink_to_fit();
        ShapeEntry {
            id: self.id,
            parts,
            select: Distribution1D::from_running_sums(&sums),
            area: total as f32,
            bounds: self.bounds,
        }
    }
}

/// A built scene shape.
#[derive(Clone, Debug)]
struct ShapeEntry {
    id: u32,
    parts: Vec<Part>,
    /// The parts by area.
    select: Distribution1D,
    /// Total area, world units².
    area: f32,
    bounds: Aabb,
}

/// Storage shared by the builder and the built structure.
#[derive(Default)]
struct PrimData {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    /// Second uv sets, of the meshes that have one.
    uvs1: Vec<Vec2>,
    /// World-space vertex tangents (`w` the handedness), of the meshes
    /// that have them.
    tangents: Vec<Vec4>,
    tris: Vec<[u32; 3]>,
    meshes: Vec<MeshPart>,
    spheres: Vec<Sphere>,
    quads: Vec<Quad>,
    /// World → object matrices, one per distinct transform.
    inv_xforms: Vec<Mat4>,
    /// Sorted by id; filled by `build`.
    shapes: Vec<ShapeEntry>,
}

impl PrimData {
    /// Every primitive with a finite, non-empty box, as a BVH build input
    /// tagged with its [`PrimRef`], in the order triangles, spheres,
    /// quads (triangles in parallel; `collect` keeps the order).
    fn prim_boxes(&self) -> Vec<BuildPrim> {
        let ok = |b: &Aabb| b.min.is_finite() && b.max.is_finite() && !b.is_empty();
        // An indexed map extends in place in parallel (a filter would
        // gather per-thread pieces and copy them); the rare triangles
        // without a finite box are dropped afterwards, order kept. The
        // spheres and quads have their room already: a push past the
        // capacity would reallocate the whole array (40 MB on the benchmark).
        let mut v = Vec::with_capacity(self.tris.len() + self.spheres.len() + self.quads.len());
        v.par_extend((0..self.tris.len()).into_par_iter().map(|i| {
            let (p0, p1, p2) = self.tri_vertices(i);
            let b = triangle::bounds([p0, p1, p2]);
            BuildPrim::new(&b, PrimRef::new(PrimKind::Triangle, i).0)
        }));
        if !v.par_iter().all(|p| ok(&p.aabb())) {
            v.retain(|p| ok(&p.aabb()));
        }
        // Spheres and quads are tested one by one, not in a block's lanes:
        // each weighs a whole block in the SAH.
        let mut push = |kind: PrimKind, i: usize, b: Aabb| {
            if ok(&b) {
                let lanes = bvh::LEAF_BLOCK as u32;
                v.push(BuildPrim::with_weight(&b, PrimRef::new(kind, i).0, lanes));
            }
        };
        for (i, s) in self.spheres.iter().enumerate() {
            push(PrimKind::Sphere, i, s.bounds());
        }
        for (i, q) in self.quads.iter().enumerate() {
            push(PrimKind::Quad, i, q.bounds());
        }
        v
    }

    fn shrink_to_fit(&mut self) {
        self.positions.shrink_to_fit();
        self.normals.shrink_to_fit();
        self.uvs.shrink_to_fit();
        self.uvs1.shrink_to_fit();
        self.tangents.shrink_to_fit();
        self.tris.shrink_to_fit();
        self.meshes.shrink_to_fit();
        self.spheres.shrink_to_fit();
        self.quads.shrink_to_fit();
        self.inv_xforms.shrink_to_fit();
    }
}

/// Collects primitives before the acceleration structure is built.
#[derive(Default)]
pub struct PrimitivesBuilder {
    data: PrimData,
    /// The shapes in order of their first part.
    shapes: Vec<ShapeParts>,
    shape_slot: HashMap<u32, usize>,
}

impl PrimitivesBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    fn xform_index(&mut self, t: &Transform) -> u32 {
        let x = &mut self.data.inv_xforms;
        if x.last() != Some(&t.inv) {
            x.push(t.inv);
        }
        (x.len() - 1) as u32
    }

    fn add_part(&mut self, shape: u32, part: Part, area: f64, bounds: Aabb) {
        let shapes = &mut self.shapes;
        let slot = *self.shape_slot.entry(shape).or_insert_with(|| {
            shapes.push(ShapeParts {
                id: shape,
                parts: Vec::new(),
                part_areas: Vec::new(),
                bounds: Aabb::EMPTY,
            });
            shapes.len() - 1
        });
        let e = &mut shapes[slot];
        e.parts.push(part);
        e.part_areas.push(area);
        e.bounds = e.bounds.union(&bounds);
    }

    /// Builds the BVH.
    pub fn build(self) -> Primitives {
        let mut d = self.data;
        let start = std::time::Instant::now();
        let (mut bvh, order, sah_binary) = bvh::build_wide(d.prim_boxes());
        // The tags are the primitive references, in leaf order; each leaf
        // moves to whole blocks.
        let slots = bvh.align_leaves(&order, PrimRef::PAD.0);
        drop(order);
        let slots: Vec<PrimRef> = slots.into_iter().map(PrimRef).collect();
        let leaves = leaf::blocks(&slots, &d);
        let build_seconds = start.elapsed().as_secs_f64();
        d.shapes = self.shapes.into_iter().map(ShapeParts::finish).collect();
        d.shapes.sort_by_key(|e| e.id);
        d.shrink_to_fit();
        Primitives {
            d,
            bounds: bvh.bounds(),
            bvh,
            leaves,
            build_seconds,
            sah_binary,
        }
    }
}

/// All primitives of a scene with their BVH.
pub struct Primitives {
    d: PrimData,
    bvh: WideBvh,
    /// The leaves, in blocks of four slots: leaf slot `s` is lane `s % 4`
    /// of block `s / 4` (`leaf.rs`).
    leaves: Vec<LeafBlock>,
    bounds: Aabb,
    build_seconds: f64,
    /// SAH cost of the binary tree the wide one was collapsed from.
    sah_binary: f64,
}

/// Closest hit found so far: the leaf slot hit (block `slot / 4`, lane
/// `slot % 4`) and two parameters (triangle barycentrics b1, b2 or quad
/// a, b).
#[derive(Clone, Copy)]
struct RawHit {
    t: f32,
    slot: u32,
    s: f32,
    r: f32,
}

impl Primitives {
    /// Tests one primitive (scalar tests); on a hit closer than `t_max`,
    /// returns its `(t, s, r)` (see [`RawHit`]).
    #[inline(always)]
    fn test_prim(&self, r: PrimRef, ray: &Ray, tr: &TriRay, t_max: f32) -> Option<(f32, f32, f32)> {
        let i = r.index() as usize;
        match r.kind() {
            PrimKind::Triangle => {
                let (p0, p1, p2) = self.d.tri_vertices(i);
                triangle::intersect(tr, p0, p1, p2, t_max)
            }
            PrimKind::Sphere => self.d.spheres[i]
                .intersect(ray.o, ray.d, t_max)
                .map(|t| (t, 0.0, 0.0)),
            PrimKind::Quad => self.d.quads[i].intersect(ray.o, ray.d, t_max),
        }
    }

    /// The first block of the leaf of slots `first .. first + count`, and
    /// its blocks.
    #[inline(always)]
    fn leaf_blocks(&self, first: usize, count: usize) -> (usize, &[LeafBlock]) {
        let b0 = first / bvh::LEAF_BLOCK;
        (
            b0,
            &self.leaves[b0..(first + count).div_ceil(bvh::LEAF_BLOCK)],
        )
    }

    /// Closest hit in a leaf whose blocks start at block `b0`: lowers
    /// `*tm` and sets `best` for each hit closer than `*tm`, slot by slot
    /// in leaf order (the triangles of a block tested at once, the same
    /// `t` as the scalar test).
    #[inline(always)]
    fn leaf_closest(
        &self,
        (b0, blocks): (usize, &[LeafBlock]),
        ray: &Ray,
        tr: &TriRay,
        tm: &mut f32,
        best: &mut Option<RawHit>,
    ) {
        for (bi, b) in blocks.iter().enumerate() {
            let (tri, other) = b.lanes();
            let h = triangle::intersect4(tr, &b.p, tri, *tm);
            let mut todo = h.mask | other;
            while todo != 0 {
                let j = bvh::lane(todo);
                todo &= todo - 1;
                let hit = if h.mask >> j & 1 == 1 {
                    Some((h.t[j], h.b1[j], h.b2[j])).filter(|x| x.0 < *tm)
                } else {
                    self.test_prim(b.refs[j], ray, tr, *tm)
                };
                if let Some((t, s, r)) = hit {
                    *tm = t;
                    let slot = ((b0 + bi) * bvh::LEAF_BLOCK + j) as u32;
                    *best = Some(RawHit { t, slot, s, r });
                }
            }
        }
    }

    /// True if any primitive of the leaf is hit closer than `t_max`.
    #[inline(always)]
    fn leaf_any(
        &self,
        (_, blocks): (usize, &[LeafBlock]),
        ray: &Ray,
        tr: &TriRay,
        t_max: f32,
    ) -> bool {
        blocks.iter().any(|b| {
            let (tri, mut other) = b.lanes();
            if triangle::intersect4(tr, &b.p, tri, t_max).mask != 0 {
                return true;
            }
            while other != 0 {
                let j = bvh::lane(other);
                other &= other - 1;
                if self.test_prim(b.refs[j], ray, tr, t_max).is_some() {
                    return true;
                }
            }
            false
        })
    }

    /// The closest hit with `t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let tr = TriRay::new(ray);
        let br = WideRay::new(ray.o, ray.d);
        let mut best: Option<RawHit> = None;
        self.bvh.traverse_closest(&br, t_max, |first, count, tm| {
            self.leaf_closest(self.leaf_blocks(first, count), ray, &tr, tm, &mut best);
        });
        best.map(|h| self.finish(ray, h))
    }

    /// Reference closest hit by testing every primitive with the scalar
    /// tests, in leaf order (O(n); tests and debugging).
    pub fn intersect_brute_force(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let tr = TriRay::new(ray);
        let mut tm = t_max;
        let mut best = None;
        let slots = self.leaves.iter().flat_map(|b| b.refs);
        for (slot, r) in slots.enumerate().filter(|(_, r)| *r != PrimRef::PAD) {
            if let Some((t, s, r)) = self.test_prim(r, ray, &tr, tm) {
                tm = t;
                let slot = slot as u32;
                best = Some(RawHit { t, slot, s, r });
            }
        }
        best.map(|h| self.finish(ray, h))
    }

    /// True if anything is hit with `t < t_max` (shadow rays).
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let tr = TriRay::new(ray);
        let br = WideRay::new(ray.o, ray.d);
        self.bvh.traverse_any(&br, t_max, |first, count| {
            self.leaf_any(self.leaf_blocks(first, count), ray, &tr, t_max)
        })
    }

    /// Fills in a [`Hit`] from the raw record.
    fn finish(&self, ray: &Ray, h: RawHit) -> Hit {
        const B: usize = bvh::LEAF_BLOCK;
        let block = &self.leaves[h.slot as usize / B];
        let prim = block.refs[h.slot as usize % B];
        let i = prim.index();
        let d = &self.d;
        let mut hit = match prim.kind() {
            // The vertices from the block (hot in cache; the same floats as
            // `positions`).
            PrimKind::Triangle => {
                let p = block.vertices(h.slot as usize % B);
                d.finish_triangle(i, p, h.t, h.s, h.r)
            }
            PrimKind::Sphere => d.spheres[i as usize].finish(ray, h.t, &d.inv_xforms),
            PrimKind::Quad => d.quads[i as usize].finish(h.t, h.s, h.r, &d.inv_xforms),
        };
        hit.prim = PrimId(prim.0);
        hit
    }

    fn shape(&self, shape: u32) -> Option<&ShapeEntry> {
        let s = &self.d.shapes;
        s.binary_search_by_key(&shape, |e| e.id).ok().map(|i| &s[i])
    }

    /// Total surface area of a shape, world units² (0 for an unknown shape).
    pub fn shape_area(&self, shape: u32) -> f32 {
        self.shape(shape).map_or(0.0, |e| e.area)
    }

    /// A point uniformly distributed by area on `shape`; `u` in [0,1)².
    ///
    /// The part of the shape (one `add_*` call) is chosen by area with
    /// `u.x`, then for meshes the triangle, each time remapping the used
    /// interval of `u.x` back to [0,1); the point is then `corner + u.x·u +
    /// u.y·v` (quad), `z = 1 − 2u.x, φ = 2π u.y` (sphere) or the
    /// low-distortion square-to-triangle map (Heitz 2019). `pdf_area =
    /// 1/shape_area`. An unknown or zero-area shape gives `pdf_area = 0`.
    pub fn sample_shape(&self, shape: u32, u: Vec2) -> ShapeSample {
        let none = ShapeSample {
            p: Vec3::ZERO,
            n: Vec3::Z,
            pdf_area: 0.0,
            uv: Vec2::ZERO,
            uv1: Vec2::ZERO,
            p_object: Vec3::ZERO,
        };
        let Some(e) = self.shape(shape) else {
            return none;
        };
        if e.area.is_nan() || e.area <= 0.0 {
            return none;
        }
        let (pi, _, ux) = e.select.sample_discrete(u.x);
        let u = Vec2::new(ux, u.y);
        let pdf_area = 1.0 / e.area;
        match e.parts[pi] {
            Part::Sphere(i) => self.d.spheres[i as usize].sample(u, pdf_area, &self.d.inv_xforms),
            Part::Quad(i) => self.d.quads[i as usize].sample(u, pdf_area, &self.d.inv_xforms),
            Part::Mesh(mi) => self.d.sample_mesh(mi, u, pdf_area),
        }
    }

    /// The emitting pieces of `shape` for many-light sampling: each sphere
    /// and quad, and each triangle of its meshes (degenerate ones
    /// included, with area 0).
    pub fn emitter_parts(&self, shape: u32) -> Vec<EmitterPart> {
        let Some(e) = self.shape(shape) else {
            return Vec::new();
        };
        let d = &self.d;
        let mut out = Vec::new();
        for part in &e.parts {
            match *part {
                Part::Sphere(i) => {
                    let s = &d.spheres[i as usize];
                    out.push(EmitterPart {
                        prim: PrimId(PrimRef::new(PrimKind::Sphere, i as usize).0),
                        area: 4.0 * std::f32::consts::PI * s.radius * s.radius,
                        bounds: s.bounds(),
                        normal: None,
                    });
                }
                Part::Quad(i) => {
                    let q = &d.quads[i as usize];
                    out.push(EmitterPart {
                        prim: PrimId(PrimRef::new(PrimKind::Quad, i as usize).0),
                        area: q.n.length(),
                        bounds: q.bounds(),
                        normal: q.n.try_normalize(),
                    });
                }
                Part::Mesh(mi) => d.mesh_emitter_parts(mi, &mut out),
            }
        }
        out
    }

    /// A point uniform by area on primitive `prim` (`u` in [0,1)²), with
    /// `pdf_area = 1/area(prim)`, uv and object-space position as a hit
    /// there would have; `pdf_area = 0` for a zero-area primitive.
    pub fn sample_prim(&self, prim: PrimId, u: Vec2) -> ShapeSample {
        let r = PrimRef(prim.0);
        let i = r.index();
        let d = &self.d;
        let area = self.prim_area(prim);
        if area.is_nan() || area <= 0.0 {
            return ShapeSample {
                p: Vec3::ZERO,
                n: Vec3::Z,
                pdf_area: 0.0,
                uv: Vec2::ZERO,
                uv1: Vec2::ZERO,
                p_object: Vec3::ZERO,
            };
        }
        match r.kind() {
            PrimKind::Triangle => d.sample_triangle(i, u, 1.0 / area),
            PrimKind::Sphere => d.spheres[i as usize].sample(u, 1.0 / area, &d.inv_xforms),
            PrimKind::Quad => d.quads[i as usize].sample(u, 1.0 / area, &d.inv_xforms),
        }
    }

    /// Surface area of primitive `prim`, world units².
    pub fn prim_area(&self, prim: PrimId) -> f32 {
        let r = PrimRef(prim.0);
        let i = r.index() as usize;
        let d = &self.d;
        match r.kind() {
            PrimKind::Triangle => {
                let (p0, p1, p2) = d.tri_vertices(i);
                0.5 * (p1 - p0).cross(p2 - p0).length()
            }
            PrimKind::Sphere => {
                let s = &d.spheres[i];
                4.0 * std::f32::consts::PI * s.radius * s.radius
            }
            PrimKind::Quad => d.quads[i].n.length(),
        }
    }

    /// Centre and radius (world units) of primitive `prim` if it is a
    /// sphere (for sampling it by solid angle).
    pub fn prim_sphere(&self, prim: PrimId) -> Option<(Vec3, f32)> {
        let r = PrimRef(prim.0);
        match r.kind() {
            PrimKind::Sphere => {
                let s = &self.d.spheres[r.index() as usize];
                Some((s.center, s.radius))
            }
            PrimKind::Triangle | PrimKind::Quad => None,
        }
    }

    /// The point `center + radius·n` of sphere primitive `prim` (`n` a unit
    /// vector), with `pdf_area = 1/area`; `None` for other kinds.
    pub fn prim_sphere_point(&self, prim: PrimId, n: Vec3) -> Option<ShapeSample> {
        let r = PrimRef(prim.0);
        match r.kind() {
            PrimKind::Sphere => {
                let s = &self.d.spheres[r.index() as usize];
                let area = 4.0 * std::f32::consts::PI * s.radius * s.radius;
                Some(s.point(n, 1.0 / area, &self.d.inv_xforms))
            }
            PrimKind::Triangle | PrimKind::Quad => None,
        }
    }

    /// World bounds of one shape (empty for an unknown shape).
    pub fn shape_bounds(&self, shape: u32) -> Aabb {
        self.shape(shape).map_or(Aabb::EMPTY, |e| e.bounds)
    }

    /// World bounds of everything.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The ids of all shapes that have primitives, ascending.
    pub fn shape_ids(&self) -> impl Iterator<Item = u32> + '_ {
        self.d.shapes.iter().map(|e| e.id)
    }

    /// The BVH (for statistics and tests).
    pub fn bvh(&self) -> &WideBvh {
        &self.bvh
    }

    /// All triangles as one indexed mesh: the world-space vertex positions
    /// (world units) and, per triangle, the indices of its three vertices
    /// into them (counter-clockwise front, `ng = (v1−v0) × (v2−v0)`), in
    /// the order the meshes were added. For handing the same geometry to
    /// another ray engine (`benches/embree.rs`).
    pub fn world_triangles(&self) -> (&[Vec3], &[[u32; 3]]) {
        (&self.d.positions, &self.d.tris)
    }

    /// Each quad's four corners, world space, in order around it:
    /// `corner, corner + u, corner + u + v, corner + v` (see
    /// [`Primitives::world_triangles`]).
    pub fn world_quads(&self) -> impl Iterator<Item = [Vec3; 4]> + '_ {
        self.d.quads.iter().map(|q| {
            [
                q.corner,
                q.corner + q.u,
                q.corner + q.u + q.v,
                q.corner + q.v,
            ]
        })
    }

    pub fn stats(&self) -> PrimitiveStats {
        let d = &self.d;
        fn vb<T>(v: &Vec<T>) -> usize {
            v.capacity() * size_of::<T>()
        }
        let meshes: usize = vb(&d.meshes)
            + d.meshes
                .iter()
                .map(|m| m.select.heap_bytes())
                .sum::<usize>();
        let shapes: usize = vb(&d.shapes)
            + d.shapes
                .iter()
                .map(|e| vb(&e.parts) + e.select.heap_bytes())
                .sum::<usize>();
        let bytes = vb(&d.positions)
            + vb(&d.normals)
            + vb(&d.uvs)
            + vb(&d.uvs1)
            + vb(&d.tangents)
            + vb(&d.tris)
            + vb(&d.spheres)
            + vb(&d.quads)
            + vb(&d.inv_xforms)
            + meshes
            + shapes
            + vb(&self.leaves)
            + self.bvh.bytes();
        let trace_bytes = vb(&d.spheres) + vb(&d.quads) + vb(&self.leaves) + self.bvh.bytes();
        PrimitiveStats {
            triangles: d.tris.len(),
            spheres: d.spheres.len(),
            quads: d.quads.len(),
            bvh_nodes: self.bvh.node_count(),
            bytes,
            trace_bytes,
            build_seconds: self.build_seconds,
            sah_binary: self.sah_binary,
            sah_wide: self.bvh.sah_cost(),
        }
    }
}
