//! The world-space primitives of a scene (spheres, quads, triangles) and
//! the acceleration structure over them: closest-hit and any-hit queries,
//! and uniform area sampling of a shape for area lights.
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
//! Per triangle: 12 B of indices, 4 B of BVH primitive reference, 36 B of
//! world vertices copied in BVH leaf order (so a leaf test reads one
//! contiguous run, with no index → position indirection), ~22 B of BVH
//! nodes (64-byte two-child nodes, ≤ 4 primitives per leaf) and 4 B of the
//! area CDF for light sampling; per vertex 12 B position (+12 B normal,
//! +8 B uv when present). [`Primitives::stats`] reports the capacity of
//! every vector.

use crate::geometry::bvh::{BoxRay, Bvh};
use crate::geometry::mesh::Mesh;
use crate::geometry::{Aabb, Ray, Transform};
use glam::{Mat4, Vec2, Vec3};
use std::collections::HashMap;
use std::f32::consts::PI;
use std::mem::size_of;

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

/// Primitive reference tags (top two bits of a `u32`); the low 30 bits are
/// the index into the triangle, sphere or quad array.
const TAG_SHIFT: u32 = 30;
const TAG_TRI: u32 = 0;
const TAG_SPHERE: u32 = 1;
const TAG_QUAD: u32 = 2;
const INDEX_MASK: u32 = (1 << TAG_SHIFT) - 1;
/// Marks "no normals / no uvs" in [`MeshPart`].
const NONE: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
struct Sphere {
    center: Vec3,
    radius: f32,
    shape: u32,
    /// Index into `inv_xforms`.
    xform: u32,
}

#[derive(Clone, Copy, Debug)]
struct Quad {
    corner: Vec3,
    u: Vec3,
    v: Vec3,
    /// `u × v` (not normalized).
    n: Vec3,
    shape: u32,
    xform: u32,
}

/// One `add_mesh` call: a contiguous range of triangles and vertices.
#[derive(Clone, Debug)]
struct MeshPart {
    first_tri: u32,
    first_vertex: u32,
    /// Index in `normals` of the normal of vertex `first_vertex`, or NONE.
    normal_base: u32,
    /// Index in `uvs` of the uv of vertex `first_vertex`, or NONE.
    uv_base: u32,
    /// The transform mirrors: `ng` is negated (see the module docs).
    flip: bool,
    shape: u32,
    xform: u32,
    /// Normalized cumulative triangle areas (last = 1), for sampling.
    cdf: Vec<f32>,
}

/// A piece of a shape: what one `add_*` call contributed.
#[derive(Clone, Copy, Debug)]
enum Part {
    Sphere(u32),
    Quad(u32),
    Mesh(u32),
}

#[derive(Clone, Debug)]
struct ShapeEntry {
    id: u32,
    parts: Vec<Part>,
    part_areas: Vec<f64>,
    /// Normalized cumulative part areas (filled by `build`).
    cdf: Vec<f32>,
    area: f32,
    bounds: Aabb,
}

/// Storage shared by the builder and the built structure.
#[derive(Default)]
struct PrimData {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    tris: Vec<[u32; 3]>,
    meshes: Vec<MeshPart>,
    spheres: Vec<Sphere>,
    quads: Vec<Quad>,
    /// World → object matrices, one per distinct transform.
    inv_xforms: Vec<Mat4>,
    /// Sorted by id after `build`.
    shapes: Vec<ShapeEntry>,
}

/// Collects primitives before the acceleration structure is built.
#[derive(Default)]
pub struct PrimitivesBuilder {
    data: PrimData,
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
        let shapes = &mut self.data.shapes;
        let slot = *self.shape_slot.entry(shape).or_insert_with(|| {
            shapes.push(ShapeEntry {
                id: shape,
                parts: Vec::new(),
                part_areas: Vec::new(),
                cdf: Vec::new(),
                area: 0.0,
                bounds: Aabb::EMPTY,
            });
            shapes.len() - 1
        });
        let e = &mut shapes[slot];
        e.parts.push(part);
        e.part_areas.push(area);
        e.bounds = e.bounds.union(&bounds);
    }

    /// A sphere of `radius` (world units) at `center` (world).
    /// `object_to_world` only defines `Hit::p_object`.
    pub fn add_sphere(
        &mut self,
        center: Vec3,
        radius: f32,
        object_to_world: &Transform,
        shape: u32,
    ) {
        if !(radius > 0.0 && radius.is_finite() && center.is_finite()) {
            return;
        }
        let xform = self.xform_index(object_to_world);
        let i = self.data.spheres.len() as u32;
        assert!(i <= INDEX_MASK, "too many spheres");
        self.data.spheres.push(Sphere {
            center,
            radius,
            shape,
            xform,
        });
        let r = radius as f64;
        let area = 4.0 * std::f64::consts::PI * r * r;
        let b = Aabb::from_points(center - Vec3::splat(radius), center + Vec3::splat(radius));
        self.add_part(shape, Part::Sphere(i), area, b);
    }

    /// The parallelogram `corner + a·u + b·v`, `a, b ∈ [0, 1]` (world).
    /// `object_to_world` only defines `Hit::p_object`.
    pub fn add_quad(
        &mut self,
        corner: Vec3,
        u: Vec3,
        v: Vec3,
        object_to_world: &Transform,
        shape: u32,
    ) {
        let n = u.cross(v);
        if !(corner.is_finite() && n.is_finite() && n.length_squared() > 0.0) {
            return;
        }
        let xform = self.xform_index(object_to_world);
        let i = self.data.quads.len() as u32;
        assert!(i <= INDEX_MASK, "too many quads");
        self.data.quads.push(Quad {
            corner,
            u,
            v,
            n,
            shape,
            xform,
        });
        let mut b = Aabb::EMPTY;
        for p in [corner, corner + u, corner + v, corner + u + v] {
            b.grow(p);
        }
        let area = u.as_dvec3().cross(v.as_dvec3()).length();
        self.add_part(shape, Part::Quad(i), area, b);
    }

    /// A triangle mesh placed in the world by `object_to_world`.
    ///
    /// Normals (uvs) are used only when there is one per position.
    /// Triangles with an out-of-range index or a non-finite world vertex
    /// are dropped.
    pub fn add_mesh(&mut self, mesh: &Mesh, object_to_world: &Transform, shape: u32) {
        let nv = mesh.positions.len();
        let d = &self.data;
        assert!(
            d.positions.len() + nv < u32::MAX as usize,
            "too many mesh vertices"
        );
        let first_vertex = d.positions.len() as u32;
        let first_tri = d.tris.len() as u32;
        let normal_base = if mesh.normals.len() == nv && nv > 0 {
            d.normals.len() as u32
        } else {
            NONE
        };
        let uv_base = if mesh.uvs.len() == nv && nv > 0 {
            d.uvs.len() as u32
        } else {
            NONE
        };
        let xform = self.xform_index(object_to_world);
        let d = &mut self.data;
        d.positions
            .extend(mesh.positions.iter().map(|&p| object_to_world.point(p)));
        if normal_base != NONE {
            d.normals.extend(
                mesh.normals
                    .iter()
                    .map(|&n| (object_to_world.normal * n).normalize_or_zero()),
            );
        }
        if uv_base != NONE {
            d.uvs.extend_from_slice(&mesh.uvs);
        }
        let world = &d.positions[first_vertex as usize..];
        let mut bounds = Aabb::EMPTY;
        let mut cdf = Vec::with_capacity(mesh.indices.len());
        let mut total = 0.0f64;
        for &[a, b, c] in &mesh.indices {
            let (a, b, c) = (a as usize, b as usize, c as usize);
            if a >= nv || b >= nv || c >= nv {
                continue;
            }
            let (p0, p1, p2) = (world[a], world[b], world[c]);
            if !(p0.is_finite() && p1.is_finite() && p2.is_finite()) {
                continue;
            }
            bounds.grow(p0);
            bounds.grow(p1);
            bounds.grow(p2);
            let area = 0.5 * (p1 - p0).as_dvec3().cross((p2 - p0).as_dvec3()).length();
            total += area;
            cdf.push(total);
            let fv = first_vertex;
            d.tris.push([a as u32 + fv, b as u32 + fv, c as u32 + fv]);
        }
        assert!(d.tris.len() <= INDEX_MASK as usize, "too many triangles");
        if d.tris.len() as u32 == first_tri {
            return;
        }
        let cdf = cdf
            .iter()
            .map(|&c| if total > 0.0 { (c / total) as f32 } else { 0.0 })
            .collect();
        let mi = d.meshes.len() as u32;
        d.meshes.push(MeshPart {
            first_tri,
            first_vertex,
            normal_base,
            uv_base,
            flip: object_to_world.flips_handedness(),
            shape,
            xform,
            cdf,
        });
        self.add_part(shape, Part::Mesh(mi), total, bounds);
    }

    /// Builds the BVH.
    pub fn build(self) -> Primitives {
        let mut d = self.data;
        let start = std::time::Instant::now();
        let n = d.tris.len() + d.spheres.len() + d.quads.len();
        let mut refs = Vec::with_capacity(n);
        let mut boxes = Vec::with_capacity(n);
        let mut push = |tag: u32, i: usize, b: Aabb| {
            if b.min.is_finite() && b.max.is_finite() && !b.is_empty() {
                refs.push((tag << TAG_SHIFT) | i as u32);
                boxes.push(b);
            }
        };
        for (i, t) in d.tris.iter().enumerate() {
            let mut b = Aabb::EMPTY;
            for &v in t {
                b.grow(d.positions[v as usize]);
            }
            push(TAG_TRI, i, b);
        }
        for (i, s) in d.spheres.iter().enumerate() {
            let r = Vec3::splat(s.radius);
            push(TAG_SPHERE, i, Aabb::from_points(s.center - r, s.center + r));
        }
        for (i, q) in d.quads.iter().enumerate() {
            let mut b = Aabb::EMPTY;
            for p in [
                q.corner,
                q.corner + q.u,
                q.corner + q.v,
                q.corner + q.u + q.v,
            ] {
                b.grow(p);
            }
            push(TAG_QUAD, i, b);
        }
        let mut bvh = Bvh::build(&boxes);
        let prims: Vec<u32> = bvh.order.iter().map(|&i| refs[i as usize]).collect();
        bvh.order = Vec::new();
        // Triangle vertices copied in leaf order: a leaf test reads one
        // contiguous run instead of prim → index → position.
        let tri_slots: Vec<[Vec3; 3]> = prims
            .iter()
            .map(|&r| {
                if r >> TAG_SHIFT == TAG_TRI {
                    let [a, b, c] = d.tris[(r & INDEX_MASK) as usize];
                    let p = &d.positions;
                    [p[a as usize], p[b as usize], p[c as usize]]
                } else {
                    [Vec3::ZERO; 3]
                }
            })
            .collect();
        let build_seconds = start.elapsed().as_secs_f64();
        drop(boxes);
        drop(refs);

        for e in &mut d.shapes {
            let total: f64 = e.part_areas.iter().sum();
            let mut acc = 0.0;
            e.cdf = e
                .part_areas
                .iter()
                .map(|&a| {
                    acc += a;
                    if total > 0.0 {
                        (acc / total) as f32
                    } else {
                        0.0
                    }
                })
                .collect();
            e.area = total as f32;
            e.parts.shrink_to_fit();
            e.part_areas = Vec::new();
        }
        d.shapes.sort_by_key(|e| e.id);
        d.positions.shrink_to_fit();
        d.normals.shrink_to_fit();
        d.uvs.shrink_to_fit();
        d.tris.shrink_to_fit();
        d.meshes.shrink_to_fit();
        d.spheres.shrink_to_fit();
        d.quads.shrink_to_fit();
        d.inv_xforms.shrink_to_fit();
        Primitives {
            d,
            bounds: bvh.bounds(),
            bvh,
            prims,
            tri_slots,
            build_seconds,
        }
    }
}

/// All primitives of a scene with their BVH.
pub struct Primitives {
    d: PrimData,
    bvh: Bvh,
    /// Tagged primitive references in BVH leaf order.
    prims: Vec<u32>,
    /// World vertices of the triangle at each slot of `prims` (zeros for
    /// other primitives).
    tri_slots: Vec<[Vec3; 3]>,
    bounds: Aabb,
    build_seconds: f64,
}

/// Per-ray constants of the watertight triangle test: the axis `kz` of the
/// largest `|d|` component, `kx`, `ky` the others (swapped to keep the
/// winding when `d[kz] < 0`) and the shear `S = (d_kx/d_kz, d_ky/d_kz,
/// 1/d_kz)`.
#[derive(Clone, Copy, Debug)]
struct TriRay {
    o: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl TriRay {
    #[inline]
    fn new(ray: &Ray) -> Self {
        let d = ray.d;
        let kz = d.abs().max_position();
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Self {
            o: ray.o,
            kx,
            ky,
            kz,
            sx: d[kx] / d[kz],
            sy: d[ky] / d[kz],
            sz: 1.0 / d[kz],
        }
    }
}

/// Watertight ray–triangle test (Woop, Benthin, Wald 2013). Returns
/// `(t, b1, b2)` for `0 < t < t_max`; both faces are hit.
#[inline(always)]
fn intersect_triangle(
    r: &TriRay,
    p0: Vec3,
    p1: Vec3,
    p2: Vec3,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    let a = (p0 - r.o).to_array();
    let b = (p1 - r.o).to_array();
    let c = (p2 - r.o).to_array();
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let ax = a[kx] - r.sx * a[kz];
    let ay = a[ky] - r.sy * a[kz];
    let bx = b[kx] - r.sx * b[kz];
    let by = b[ky] - r.sy * b[kz];
    let cx = c[kx] - r.sx * c[kz];
    let cy = c[ky] - r.sy * c[kz];
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        // Edge functions exactly zero: decide in double precision.
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        v = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let az = r.sz * a[kz];
    let bz = r.sz * b[kz];
    let cz = r.sz * c[kz];
    let ts = u * az + v * bz + w * cz;
    // Same sign as t; no early `ts >= t_max·det` cull: that product rounds
    // differently from `t = ts/det`, which made the closest of two hits a
    // hair apart (a vertex shared by two meshes) depend on the order the
    // triangles were tested in. Every primitive is accepted on its own
    // computed `t < t_max`, so BVH and brute force agree exactly.
    if ts == 0.0 || (ts < 0.0) != (det < 0.0) {
        return None;
    }
    let inv = 1.0 / det;
    let t = ts * inv;
    if t < t_max && t > 0.0 {
        Some((t, v * inv, w * inv))
    } else {
        None
    }
}

/// Ray–sphere: the nearest root in `(0, t_max)`.
///
/// With `f = o − c`, `a = d·d`, `b = f·d`, `c = ‖f‖² − r²` the roots of
/// `a t² + 2b t + c` are computed from the Hearn–Baker discriminant
/// `Δ = a (r² − ‖f − (b/a) d‖²)` (no cancellation of two large squares),
/// `c = (‖f‖ − r)(‖f‖ + r)`, and `q = −(b + sign(b)√Δ)`, `t₀ = q/a`,
/// `t₁ = c/q`.
#[inline(always)]
fn intersect_sphere(s: &Sphere, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
    let f = o - s.center;
    let a = d.length_squared();
    let b = f.dot(d);
    let q = f - (b / a) * d;
    let r = s.radius;
    let disc = a * (r - q.length()) * (r + q.length());
    if disc < 0.0 {
        return None;
    }
    let fl = f.length();
    let c = (fl - r) * (fl + r);
    let qq = -(b + disc.sqrt().copysign(b));
    if qq == 0.0 {
        return None;
    }
    let (mut t0, mut t1) = (qq / a, c / qq);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    if t0 > 0.0 && t0 < t_max {
        Some(t0)
    } else if t1 > 0.0 && t1 < t_max {
        Some(t1)
    } else {
        None
    }
}

/// Ray–parallelogram: plane `n·(x − corner) = 0`, `n = u × v`, then
/// `a = w·(h × v)`, `b = w·(u × h)` with `h = p − corner`, `w = n/(n·n)`.
/// Returns `(t, a, b)`.
#[inline(always)]
fn intersect_quad(q: &Quad, o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, f32, f32)> {
    let denom = q.n.dot(d);
    if denom == 0.0 {
        return None;
    }
    let t = q.n.dot(q.corner - o) / denom;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    let h = o + d * t - q.corner;
    let w = q.n / q.n.length_squared();
    let a = w.dot(h.cross(q.v));
    let b = w.dot(q.u.cross(h));
    if (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) {
        Some((t, a, b))
    } else {
        None
    }
}

/// Closest hit found so far: primitive reference and two parameters
/// (triangle barycentrics b1, b2 or quad a, b).
#[derive(Clone, Copy)]
struct RawHit {
    t: f32,
    prim: u32,
    s: f32,
    r: f32,
}

/// Samples a normalized CDF with `u ∈ [0,1)`; returns the index and `u`
/// remapped to `[0,1)` inside the chosen interval (keeps stratification).
fn sample_cdf(cdf: &[f32], u: f32) -> (usize, f32) {
    let i = cdf.partition_point(|&c| c <= u).min(cdf.len() - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    let hi = cdf[i];
    let r = if hi > lo {
        ((u - lo) / (hi - lo)).clamp(0.0, 1.0 - f32::EPSILON / 2.0)
    } else {
        0.5
    };
    (i, r)
}

/// Heitz 2019, "A Low-Distortion Map Between Triangle and Square": maps
/// `u ∈ [0,1)²` uniformly to barycentrics `(b0, b1, b2)`.
#[inline]
fn square_to_triangle(u: Vec2) -> (f32, f32, f32) {
    let (b0, b1) = if u.y > u.x {
        let b0 = u.x * 0.5;
        (b0, u.y - b0)
    } else {
        let b1 = u.y * 0.5;
        (u.x - b1, b1)
    };
    (b0, b1, (1.0 - b0 - b1).max(0.0))
}

impl Primitives {
    #[inline(always)]
    fn tri_vertices(&self, i: usize) -> (Vec3, Vec3, Vec3) {
        let [a, b, c] = self.d.tris[i];
        let p = &self.d.positions;
        (p[a as usize], p[b as usize], p[c as usize])
    }

    /// Tests one tagged primitive; on a hit closer than `t_max`, returns it.
    #[inline(always)]
    fn test_prim(&self, slot: usize, ray: &Ray, tr: &TriRay, t_max: f32) -> Option<RawHit> {
        let r = self.prims[slot];
        let i = (r & INDEX_MASK) as usize;
        match r >> TAG_SHIFT {
            TAG_TRI => {
                let [p0, p1, p2] = self.tri_slots[slot];
                intersect_triangle(tr, p0, p1, p2, t_max).map(|(t, s, r2)| RawHit {
                    t,
                    prim: r,
                    s,
                    r: r2,
                })
            }
            TAG_SPHERE => {
                intersect_sphere(&self.d.spheres[i], ray.o, ray.d, t_max).map(|t| RawHit {
                    t,
                    prim: r,
                    s: 0.0,
                    r: 0.0,
                })
            }
            _ => intersect_quad(&self.d.quads[i], ray.o, ray.d, t_max).map(|(t, a, b)| RawHit {
                t,
                prim: r,
                s: a,
                r: b,
            }),
        }
    }

    /// The closest hit with `t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let tr = TriRay::new(ray);
        let br = BoxRay::new(ray.o, ray.d);
        let mut best: Option<RawHit> = None;
        self.bvh.traverse_closest(&br, t_max, |first, count, tm| {
            for slot in first..first + count {
                if let Some(h) = self.test_prim(slot, ray, &tr, *tm) {
                    *tm = h.t;
                    best = Some(h);
                }
            }
        });
        best.map(|h| self.finish(ray, h))
    }

    /// Reference closest hit by testing every primitive (O(n); tests and
    /// debugging).
    pub fn intersect_brute_force(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let tr = TriRay::new(ray);
        let mut tm = t_max;
        let mut best = None;
        for slot in 0..self.prims.len() {
            if let Some(h) = self.test_prim(slot, ray, &tr, tm) {
                tm = h.t;
                best = Some(h);
            }
        }
        best.map(|h| self.finish(ray, h))
    }

    /// True if anything is hit with `t < t_max` (shadow rays).
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let tr = TriRay::new(ray);
        let br = BoxRay::new(ray.o, ray.d);
        self.bvh.traverse_any(&br, t_max, |first, count| {
            (first..first + count).any(|slot| self.test_prim(slot, ray, &tr, t_max).is_some())
        })
    }

    /// The mesh part holding global triangle `i`.
    fn mesh_of(&self, i: u32) -> &MeshPart {
        let k = self.d.meshes.partition_point(|m| m.first_tri <= i);
        &self.d.meshes[k - 1]
    }

    /// Geometric normal of triangle `i` (see the module docs for mirrored
    /// meshes); zero for a degenerate triangle.
    fn tri_ng(&self, m: &MeshPart, p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
        let n = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        if m.flip { -n } else { n }
    }

    /// Fills in a [`Hit`] from the raw record.
    fn finish(&self, ray: &Ray, h: RawHit) -> Hit {
        let i = h.prim & INDEX_MASK;
        match h.prim >> TAG_SHIFT {
            TAG_TRI => {
                let m = self.mesh_of(i);
                let [ia, ib, ic] = self.d.tris[i as usize];
                let (p0, p1, p2) = self.tri_vertices(i as usize);
                let (b1, b2) = (h.s, h.r);
                let b0 = 1.0 - b1 - b2;
                let p = p0 * b0 + p1 * b1 + p2 * b2;
                let ng = self.tri_ng(m, p0, p1, p2);
                let local = |v: u32, base: u32| (v - m.first_vertex + base) as usize;
                let mut ns = ng;
                if m.normal_base != NONE {
                    let nn = &self.d.normals;
                    let n = (nn[local(ia, m.normal_base)] * b0
                        + nn[local(ib, m.normal_base)] * b1
                        + nn[local(ic, m.normal_base)] * b2)
                        .normalize_or_zero();
                    if n != Vec3::ZERO {
                        ns = if n.dot(ng) < 0.0 { -n } else { n };
                    }
                }
                let uv = if m.uv_base != NONE {
                    let uu = &self.d.uvs;
                    uu[local(ia, m.uv_base)] * b0
                        + uu[local(ib, m.uv_base)] * b1
                        + uu[local(ic, m.uv_base)] * b2
                } else {
                    Vec2::new(b1, b2)
                };
                Hit {
                    t: h.t,
                    p,
                    ng,
                    ns,
                    uv,
                    p_object: self.d.inv_xforms[m.xform as usize].transform_point3(p),
                    shape: m.shape,
                }
            }
            TAG_SPHERE => {
                let s = &self.d.spheres[i as usize];
                let p0 = ray.at(h.t);
                let n = (p0 - s.center).normalize_or_zero();
                let n = if n == Vec3::ZERO { Vec3::Z } else { n };
                let p = s.center + n * s.radius;
                let mut phi = n.y.atan2(n.x);
                if phi < 0.0 {
                    phi += 2.0 * PI;
                }
                let theta = n.z.clamp(-1.0, 1.0).acos();
                Hit {
                    t: h.t,
                    p,
                    ng: n,
                    ns: n,
                    uv: Vec2::new((phi / (2.0 * PI)).min(1.0), theta / PI),
                    p_object: self.d.inv_xforms[s.xform as usize].transform_point3(p),
                    shape: s.shape,
                }
            }
            _ => {
                let q = &self.d.quads[i as usize];
                let (a, b) = (h.s, h.r);
                let p = q.corner + q.u * a + q.v * b;
                let ng = q.n.normalize();
                Hit {
                    t: h.t,
                    p,
                    ng,
                    ns: ng,
                    uv: Vec2::new(a, b),
                    p_object: self.d.inv_xforms[q.xform as usize].transform_point3(p),
                    shape: q.shape,
                }
            }
        }
    }

    fn shape(&self, shape: u32) -> Option<&ShapeEntry> {
        let s = &self.d.shapes;
        s.binary_search_by_key(&shape, |e| e.id).ok().map(|i| &s[i])
    }

    /// Total surface area of a shape, world units² (0 for an unknown shape).
    pub fn shape_area(&self, shape: u32) -> f32 {
        self.shape(shape).map_or(0.0, |e| e.area)
    }

    /// Centre and radius (world units) of `shape` if it is one sphere (for
    /// solid-angle sampling of sphere lights); `None` otherwise.
    pub fn shape_sphere(&self, shape: u32) -> Option<(Vec3, f32)> {
        let e = self.shape(shape)?;
        match e.parts.as_slice() {
            [Part::Sphere(i)] => {
                let s = &self.d.spheres[*i as usize];
                Some((s.center, s.radius))
            }
            _ => None,
        }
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
        };
        let Some(e) = self.shape(shape) else {
            return none;
        };
        if e.area.is_nan() || e.area <= 0.0 {
            return none;
        }
        let (pi, ux) = sample_cdf(&e.cdf, u.x);
        let u = Vec2::new(ux, u.y);
        let pdf_area = 1.0 / e.area;
        match e.parts[pi] {
            Part::Sphere(i) => {
                let s = &self.d.spheres[i as usize];
                let z = 1.0 - 2.0 * u.x;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = 2.0 * PI * u.y;
                let n = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                ShapeSample {
                    p: s.center + n * s.radius,
                    n,
                    pdf_area,
                }
            }
            Part::Quad(i) => {
                let q = &self.d.quads[i as usize];
                ShapeSample {
                    p: q.corner + q.u * u.x + q.v * u.y,
                    n: q.n.normalize(),
                    pdf_area,
                }
            }
            Part::Mesh(mi) => {
                let m = &self.d.meshes[mi as usize];
                let (ti, ux) = sample_cdf(&m.cdf, u.x);
                let t = m.first_tri as usize + ti;
                let (p0, p1, p2) = self.tri_vertices(t);
                let (b0, b1, b2) = square_to_triangle(Vec2::new(ux, u.y));
                ShapeSample {
                    p: p0 * b0 + p1 * b1 + p2 * b2,
                    n: self.tri_ng(m, p0, p1, p2),
                    pdf_area,
                }
            }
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
    pub fn bvh(&self) -> &Bvh {
        &self.bvh
    }

    pub fn stats(&self) -> PrimitiveStats {
        let d = &self.d;
        fn vb<T>(v: &Vec<T>) -> usize {
            v.capacity() * size_of::<T>()
        }
        let meshes: usize = vb(&d.meshes) + d.meshes.iter().map(|m| vb(&m.cdf)).sum::<usize>();
        let shapes: usize = vb(&d.shapes)
            + d.shapes
                .iter()
                .map(|e| vb(&e.parts) + vb(&e.part_areas) + vb(&e.cdf))
                .sum::<usize>();
        let bytes = vb(&d.positions)
            + vb(&d.normals)
            + vb(&d.uvs)
            + vb(&d.tris)
            + vb(&d.spheres)
            + vb(&d.quads)
            + vb(&d.inv_xforms)
            + meshes
            + shapes
            + vb(&self.prims)
            + vb(&self.tri_slots)
            + self.bvh.bytes();
        PrimitiveStats {
            triangles: d.tris.len(),
            spheres: d.spheres.len(),
            quads: d.quads.len(),
            bvh_nodes: self.bvh.node_count(),
            bytes,
            build_seconds: self.build_seconds,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::offset_ray_origin;
    use proptest::prelude::*;

    /// Small deterministic generator for the non-proptest tests.
    struct Lcg(u64);
    impl Lcg {
        fn f(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 40) as f32) / (1u64 << 24) as f32
        }
        fn v2(&mut self) -> Vec2 {
            Vec2::new(self.f(), self.f())
        }
        fn dir(&mut self) -> Vec3 {
            let z = 1.0 - 2.0 * self.f();
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * self.f();
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        }
    }

    fn tri_mesh(p: [Vec3; 3]) -> Mesh {
        Mesh {
            positions: p.to_vec(),
            indices: vec![[0, 1, 2]],
            ..Default::default()
        }
    }

    #[test]
    fn sphere_hit_conventions() {
        let mut b = PrimitivesBuilder::new();
        let xf =
            Transform::from_srt(Vec3::splat(2.0), Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0)).unwrap();
        b.add_sphere(Vec3::new(1.0, 2.0, 3.0), 2.0, &xf, 7);
        let prims = b.build();
        // From +x towards the centre: hits (3, 2, 3), φ = 0, θ = π/2.
        let h = prims
            .intersect(
                &Ray::new(Vec3::new(10.0, 2.0, 3.0), -Vec3::X),
                f32::INFINITY,
            )
            .unwrap();
        assert!((h.t - 7.0).abs() < 1e-5);
        assert!((h.p - Vec3::new(3.0, 2.0, 3.0)).length() < 1e-5);
        assert!((h.ng - Vec3::X).length() < 1e-6 && (h.ns - Vec3::X).length() < 1e-6);
        assert!(h.uv.x.abs() < 1e-6 && (h.uv.y - 0.5).abs() < 1e-6);
        assert!((h.p_object - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-5);
        assert_eq!(h.shape, 7);
        // From inside: ng still outward (not flipped toward the ray).
        let h = prims
            .intersect(&Ray::new(Vec3::new(1.0, 2.0, 3.0), Vec3::Z), f32::INFINITY)
            .unwrap();
        assert!((h.t - 2.0).abs() < 1e-5 && (h.ng - Vec3::Z).length() < 1e-6);
        assert!(h.uv.y.abs() < 1e-3);
        // From +y: φ = π/2.
        let h = prims
            .intersect(&Ray::new(Vec3::new(1.0, 9.0, 3.0), -Vec3::Y), f32::INFINITY)
            .unwrap();
        assert!((h.uv.x - 0.25).abs() < 1e-6);
        assert!(
            prims
                .intersect(&Ray::new(Vec3::new(10.0, 2.0, 3.0), -Vec3::X), 6.9)
                .is_none()
        );
        assert!((prims.shape_area(7) - 16.0 * PI).abs() < 1e-3);
        assert_eq!(
            prims.shape_bounds(7),
            Aabb::from_points(Vec3::new(-1.0, 0.0, 1.0), Vec3::new(3.0, 4.0, 5.0))
        );
    }

    #[test]
    fn quad_hit_conventions() {
        let mut b = PrimitivesBuilder::new();
        b.add_quad(
            Vec3::ZERO,
            Vec3::X * 2.0,
            Vec3::Y * 4.0,
            &Transform::IDENTITY,
            3,
        );
        let prims = b.build();
        // Hit from below: ng = u × v = +z regardless.
        let h = prims
            .intersect(&Ray::new(Vec3::new(0.5, 1.0, -3.0), Vec3::Z), f32::INFINITY)
            .unwrap();
        assert!((h.t - 3.0).abs() < 1e-6);
        assert_eq!(h.ng, Vec3::Z);
        assert_eq!(h.ns, Vec3::Z);
        assert!((h.uv - Vec2::new(0.25, 0.25)).length() < 1e-6);
        assert_eq!(h.shape, 3);
        assert!(
            prims
                .intersect(&Ray::new(Vec3::new(2.5, 1.0, -3.0), Vec3::Z), f32::INFINITY)
                .is_none()
        );
        assert!((prims.shape_area(3) - 8.0).abs() < 1e-6);
    }

    #[test]
    fn triangle_hit_conventions_and_mirroring() {
        let mut m = tri_mesh([Vec3::ZERO, Vec3::X, Vec3::Y]);
        // Shading normals tilted and pointing backwards: must be flipped.
        m.normals = vec![Vec3::new(0.1, 0.0, -1.0).normalize(); 3];
        let mut b = PrimitivesBuilder::new();
        b.add_mesh(&m, &Transform::IDENTITY, 1);
        let mirror = Transform::from_matrix(
            Mat4::from_translation(Vec3::new(0.0, 0.0, 5.0))
                * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
        )
        .unwrap();
        let mut m2 = tri_mesh([Vec3::ZERO, Vec3::X, Vec3::Y]);
        m2.normals = vec![Vec3::Z; 3];
        m2.uvs = vec![Vec2::ZERO, Vec2::X, Vec2::Y];
        b.add_mesh(&m2, &mirror, 2);
        let prims = b.build();
        let h = prims
            .intersect(
                &Ray::new(Vec3::new(0.25, 0.5, 1.0), -Vec3::Z),
                f32::INFINITY,
            )
            .unwrap();
        assert_eq!(h.shape, 1);
        assert!((h.ng - Vec3::Z).length() < 1e-6, "ng = e1 × e2");
        assert!(h.ns.dot(h.ng) > 0.0);
        assert!(
            (h.uv - Vec2::new(0.25, 0.5)).length() < 1e-6,
            "barycentrics"
        );
        assert!((h.p - Vec3::new(0.25, 0.5, 0.0)).length() < 1e-6);
        // Mirrored copy at z = 5, x mirrored: object-space ng (+z) maps to +z.
        let h = prims
            .intersect(
                &Ray::new(Vec3::new(-0.25, 0.5, 10.0), -Vec3::Z),
                f32::INFINITY,
            )
            .unwrap();
        assert_eq!(h.shape, 2);
        assert!(
            (h.ng - Vec3::Z).length() < 1e-6,
            "mirroring keeps the front: {:?}",
            h.ng
        );
        assert!((h.ns - Vec3::Z).length() < 1e-6);
        assert!(
            (h.uv - Vec2::new(0.25, 0.5)).length() < 1e-6,
            "interpolated uv"
        );
        assert!((h.p_object - Vec3::new(0.25, 0.5, 0.0)).length() < 1e-5);
        let s = prims.sample_shape(2, Vec2::new(0.3, 0.6));
        assert!((s.n - Vec3::Z).length() < 1e-6 && (s.pdf_area - 2.0).abs() < 1e-5);
    }

    #[test]
    fn triangle_edges_are_watertight() {
        // Two triangles sharing the diagonal of a square: rays through the
        // diagonal never fall through the crack.
        let m = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            indices: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        };
        let mut b = PrimitivesBuilder::new();
        b.add_mesh(&m, &Transform::IDENTITY, 0);
        let prims = b.build();
        let mut rng = Lcg(5);
        for _ in 0..10_000 {
            let s = rng.f();
            let target = Vec3::new(s, s, 0.0);
            let o = Vec3::new(rng.f() * 4.0 - 2.0, rng.f() * 4.0 - 2.0, 1.0 + rng.f());
            let ray = Ray::new(o, target - o);
            assert!(
                prims.intersect(&ray, f32::INFINITY).is_some(),
                "crack at {target}"
            );
        }
    }

    #[test]
    fn sample_shape_uniform_by_area() {
        // Two triangles, areas 1:3.
        let m = Mesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::X,
                Vec3::Y,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(5.0, 0.0, 0.0),
                Vec3::new(2.0, 1.0, 0.0),
            ],
            indices: vec![[0, 1, 2], [3, 4, 5]],
            ..Default::default()
        };
        let mut b = PrimitivesBuilder::new();
        b.add_mesh(&m, &Transform::IDENTITY, 4);
        b.add_sphere(Vec3::new(0.0, 0.0, 10.0), 1.5, &Transform::IDENTITY, 5);
        b.add_quad(Vec3::ZERO, Vec3::X, Vec3::Z, &Transform::IDENTITY, 6);
        let prims = b.build();
        assert!((prims.shape_area(4) - 2.0).abs() < 1e-6);
        let n = 40_000;
        let mut first = 0;
        let mut sampler = Lcg(11);
        let mut sum_x_in_big = 0.0f64;
        for _ in 0..n {
            let s = prims.sample_shape(4, sampler.v2());
            assert!((s.pdf_area - 0.5).abs() < 1e-6);
            assert!(s.p.z == 0.0 && (s.n - Vec3::Z).length() < 1e-6);
            if s.p.x < 1.0 + 1e-6 {
                assert!(s.p.x >= 0.0 && s.p.y >= 0.0 && s.p.x + s.p.y <= 1.0 + 1e-5);
                first += 1;
            } else {
                assert!(s.p.x >= 2.0 && s.p.y >= 0.0 && (s.p.x - 2.0) / 3.0 + s.p.y <= 1.0 + 1e-5);
                sum_x_in_big += s.p.x as f64;
            }
        }
        // Binomial p = 1/4: σ = √(n p (1−p)) ≈ 87; allow 5σ.
        let expect = n as f64 / 4.0;
        assert!(
            (first as f64 - expect).abs() < 5.0 * (n as f64 * 0.25 * 0.75).sqrt(),
            "{first}"
        );
        // Mean x of the big triangle = centroid (2+5+2)/3 = 3.
        let mean = sum_x_in_big / (n - first) as f64;
        assert!((mean - 3.0).abs() < 0.02, "mean {mean}");
        // Sphere: points on the surface, mean z-offset ≈ 0.
        let mut mz = 0.0f64;
        for _ in 0..n {
            let s = prims.sample_shape(5, sampler.v2());
            let c = Vec3::new(0.0, 0.0, 10.0);
            assert!(((s.p - c).length() - 1.5).abs() < 1e-5);
            assert!((s.n - (s.p - c) / 1.5).length() < 1e-4);
            mz += (s.n.z) as f64;
        }
        assert!((mz / n as f64).abs() < 0.02);
        let s = prims.sample_shape(6, Vec2::new(0.5, 0.25));
        assert!((s.p - Vec3::new(0.5, 0.0, 0.25)).length() < 1e-6);
        assert!((s.n + Vec3::Y).length() < 1e-6 && s.pdf_area == 1.0);
        assert_eq!(prims.sample_shape(99, Vec2::ZERO).pdf_area, 0.0);
    }

    #[test]
    fn stratified_u_stays_stratified() {
        // With a 1:3 split, u.x < 0.25 selects the small triangle; the
        // remapped u.x spans its whole range.
        let m = Mesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::X,
                Vec3::Y,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(5.0, 0.0, 0.0),
                Vec3::new(2.0, 1.0, 0.0),
            ],
            indices: vec![[0, 1, 2], [3, 4, 5]],
            ..Default::default()
        };
        let mut b = PrimitivesBuilder::new();
        b.add_mesh(&m, &Transform::IDENTITY, 0);
        let prims = b.build();
        assert!(prims.sample_shape(0, Vec2::new(0.2, 0.5)).p.x < 1.0);
        assert!(prims.sample_shape(0, Vec2::new(0.3, 0.5)).p.x >= 2.0);
    }

    #[test]
    fn no_self_intersection() {
        let mut b = PrimitivesBuilder::new();
        // Large sphere and a far-away, large triangle.
        b.add_sphere(Vec3::new(0.0, 0.0, 0.0), 1000.0, &Transform::IDENTITY, 0);
        let far = Vec3::new(3.0e4, 1.0e4, -2.0e4);
        let m = tri_mesh([
            far,
            far + Vec3::new(500.0, 100.0, 0.0),
            far + Vec3::new(0.0, 700.0, 300.0),
        ]);
        b.add_mesh(&m, &Transform::IDENTITY, 1);
        let prims = b.build();
        let mut rng = Lcg(3);
        let mut hits = 0;
        for i in 0..20_000 {
            let (o, target) = if i % 2 == 0 {
                (rng.dir() * 3000.0, rng.dir() * 300.0)
            } else {
                let bary = square_to_triangle(rng.v2());
                let p = m.positions[0] * bary.0 + m.positions[1] * bary.1 + m.positions[2] * bary.2;
                (p + rng.dir() * 2000.0, p)
            };
            let ray = Ray::new(o, target - o);
            let Some(h) = prims.intersect(&ray, f32::INFINITY) else {
                continue;
            };
            hits += 1;
            // Random direction on either side (reflection / transmission).
            let w = rng.dir();
            let o2 = offset_ray_origin(h.p, h.ng, w);
            let r2 = Ray { o: o2, d: w };
            match prims.intersect(&r2, f32::INFINITY) {
                None => {}
                Some(h2) => {
                    // Only a ray into the sphere may hit it again, and then
                    // far from its start (the chord).
                    assert!(
                        h2.shape != h.shape || (h.shape == 0 && w.dot(h.ng) < 0.0 && h2.t > 1e-2),
                        "self hit: shape {} t {}",
                        h.shape,
                        h2.t
                    );
                }
            }
            // Shadow ray back toward the origin of the first ray.
            let (sr, dist) = crate::geometry::spawn_ray_to(h.p, h.ng, o);
            assert!(!prims.occluded(&sr, dist), "shadow acne");
        }
        assert!(hits > 10_000);
    }

    #[derive(Debug, Clone)]
    enum TestPrim {
        Tri([Vec3; 3]),
        Sphere(Vec3, f32),
        Quad(Vec3, Vec3, Vec3),
    }

    fn v3(r: f32) -> impl Strategy<Value = Vec3> {
        (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    /// Points that are sometimes on the integer grid (axis-aligned flat
    /// primitives and rays starting on their planes).
    fn v3g(r: f32) -> impl Strategy<Value = Vec3> {
        (v3(r), any::<bool>()).prop_map(|(v, g)| if g { v.round() } else { v })
    }

    fn prim_strategy() -> impl Strategy<Value = TestPrim> {
        prop_oneof![
            6 => (v3g(10.0), v3g(3.0), v3g(3.0)).prop_map(|(a, e1, e2)| TestPrim::Tri([a, a + e1, a + e2])),
            1 => (v3(10.0), 0.1f32..3.0).prop_map(|(c, r)| TestPrim::Sphere(c, r)),
            1 => (v3g(10.0), v3g(3.0), v3g(3.0)).prop_map(|(c, u, v)| TestPrim::Quad(c, u, v)),
        ]
    }

    fn scene(prims: &[TestPrim]) -> Primitives {
        let mut b = PrimitivesBuilder::new();
        let mut tris = Mesh::default();
        for (i, p) in prims.iter().enumerate() {
            match p {
                TestPrim::Tri(v) => {
                    // Every other triangle goes into one shared mesh.
                    if i % 2 == 0 {
                        let base = tris.positions.len() as u32;
                        tris.positions.extend_from_slice(v);
                        tris.indices.push([base, base + 1, base + 2]);
                    } else {
                        b.add_mesh(&tri_mesh(*v), &Transform::IDENTITY, i as u32);
                    }
                }
                TestPrim::Sphere(c, r) => b.add_sphere(*c, *r, &Transform::IDENTITY, i as u32),
                TestPrim::Quad(c, u, v) => b.add_quad(*c, *u, *v, &Transform::IDENTITY, i as u32),
            }
        }
        b.add_mesh(&tris, &Transform::IDENTITY, 1000);
        b.build()
    }

    proptest! {
        // 256 cases by default; soak with `PROPTEST_CASES=100000 cargo test
        // --release --lib bvh_matches`. Failures found in CI are kept in
        // proptest-regressions/primitives.txt and replayed first.
        #![proptest_config(ProptestConfig::default())]
        #[test]
        fn bvh_matches_brute_force(
            prims in prop::collection::vec(prim_strategy(), 1..120),
            rays in prop::collection::vec((v3(15.0), v3(1.0), 1.0f32..40.0), 64),
        ) {
            let s = scene(&prims);
            for (o, d, tmax) in rays {
                if d.length_squared() < 1e-4 {
                    continue;
                }
                // Also the axis-aligned ray along the major axis of d (flat
                // boxes and rays parallel to slabs).
                let axis = Vec3::from_array(std::array::from_fn(|k| {
                    if k == d.abs().max_position() { d[k].signum() } else { 0.0 }
                }));
                for (ray, t_max) in [(Ray::new(o, d), f32::INFINITY), (Ray::new(o, d), tmax), (Ray { o: o.round(), d: axis }, f32::INFINITY)] {
                    let a = s.intersect(&ray, t_max);
                    let b = s.intersect_brute_force(&ray, t_max);
                    match (a, b) {
                        (None, None) => {}
                        (Some(a), Some(b)) => {
                            prop_assert!((a.t - b.t).abs() <= 1e-5 * a.t.max(1.0), "t {} vs {}", a.t, b.t);
                            prop_assert!(a.shape == b.shape || a.t == b.t, "shape {} vs {}", a.shape, b.shape);
                            prop_assert!(a.t < t_max);
                        }
                        (a, b) => prop_assert!(false, "bvh {:?} brute {:?}", a.map(|h| h.t), b.map(|h| h.t)),
                    }
                    prop_assert_eq!(s.occluded(&ray, t_max), b.is_some());
                }
            }
        }
    }

    #[test]
    fn empty_scene_and_stats() {
        let prims = PrimitivesBuilder::new().build();
        let r = Ray::new(Vec3::ZERO, Vec3::Z);
        assert!(prims.intersect(&r, f32::INFINITY).is_none());
        assert!(!prims.occluded(&r, f32::INFINITY));
        assert!(prims.bounds().is_empty());
        let mut b = PrimitivesBuilder::new();
        b.add_mesh(
            &crate::geometry::mesh::subdivided_sphere(8),
            &Transform::IDENTITY,
            0,
        );
        b.add_sphere(Vec3::ZERO, -1.0, &Transform::IDENTITY, 1); // dropped
        let prims = b.build();
        let st = prims.stats();
        assert_eq!(st.triangles, 20 * 64);
        assert_eq!(st.spheres, 0);
        assert!(st.bvh_nodes > 0 && st.bytes > st.triangles * 12);
        assert!((prims.shape_area(0) - 4.0 * PI).abs() < 0.1);
        let h = prims
            .intersect(&Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z), f32::INFINITY)
            .unwrap();
        assert!((h.t - 4.0).abs() < 1e-2 && h.ng.z > 0.99 && h.ns.z > 0.99);
    }
}
