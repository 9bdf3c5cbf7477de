//! Triangles of meshes: the primitive (bounds, watertight intersection,
//! hit record, area sampling), the per-mesh storage it reads, and the
//! `type = "mesh"` shape of a scene file (inline arrays or an OBJ/PLY
//! file).
//!
//! The hit point is `b0·v0 + b1·v1 + b2·v2` (not `o + t·d`); `ng =
//! normalize((v1−v0) × (v2−v0))`, negated for a mirrored mesh (see the
//! module docs of [`super`]); `uv` is the interpolated vertex uv, or the
//! barycentrics `(b1, b2)` when the mesh has none.

use super::{
    Hit, MeshAssets, NONE, Part, Placement, PrimData, PrimKind, PrimitivesBuilder, ShapeSample,
    depth_span,
};
use crate::geometry::mesh::Mesh;
use crate::geometry::shapes::desc::ShapeDesc;
use crate::geometry::{Aabb, Ray, Transform};
use crate::params::{Ctx, KeyPath, R};
use crate::sampling::distribution::Distribution1D;
use crate::sampling::warp::square_to_triangle;
use glam::{Vec2, Vec3, Vec4};
use std::path::{Path, PathBuf};

/// One `add_mesh` call: a contiguous range of triangles and vertices.
#[derive(Clone, Debug)]
pub(super) struct MeshPart {
    pub(super) first_tri: u32,
    first_vertex: u32,
    /// Index in `normals` of the normal of vertex `first_vertex`, or NONE.
    normal_base: u32,
    /// Index in `uvs` of the uv of vertex `first_vertex`, or NONE.
    uv_base: u32,
    /// Index in `uvs1` of the second-set uv of vertex `first_vertex`, or
    /// NONE (set-1 lookups then read set 0).
    uv1_base: u32,
    /// Index in `tangents` of the tangent of vertex `first_vertex`, or
    /// NONE (the frame then comes from the uv derivatives). Set only
    /// with `normal_base`.
    tangent_base: u32,
    /// `dpdu`, `dpdv` come from the second uv set ([`Mesh::frame_uv1`]).
    frame_uv1: bool,
    /// The transform mirrors: `ng` is negated (see the module docs).
    flip: bool,
    shape: u32,
    xform: u32,
    /// The triangles by area, for sampling.
    pub(super) select: Distribution1D,
}

impl MeshPart {
    /// Geometric normal of the triangle `p0 p1 p2` of this mesh (negated
    /// for a mirrored mesh); zero for a degenerate triangle.
    #[inline]
    fn ng(&self, p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
        let n = (p1 - p0).cross(p2 - p0).normalize_or_zero();
        if self.flip { -n } else { n }
    }
}

/// Per-ray constants of the watertight triangle test: the axis `kz` of the
/// largest `|d|` component, `kx`, `ky` the others (swapped to keep the
/// winding when `d[kz] < 0`) and the shear `S = (d_kx/d_kz, d_ky/d_kz,
/// 1/d_kz)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct TriRay {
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
    pub(super) fn new(ray: &Ray) -> Self {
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

/// The box around a triangle's three vertices.
#[inline]
pub(super) fn bounds(p: [Vec3; 3]) -> Aabb {
    let mut b = Aabb::EMPTY;
    for v in p {
        b.grow(v);
    }
    b
}

/// Watertight ray–triangle test (Woop, Benthin, Wald 2013), with the
/// double precision fallback on exactly-zero edge functions. Returns
/// `(t, b1, b2)` for `0 < t < t_max`; both faces are hit.
#[inline(always)]
pub(super) fn intersect(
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

/// Results of [`intersect4`]: bit `j` of `mask` set if lane `j` is hit,
/// with its `(t, b1, b2)` in lane `j` of the arrays.
#[derive(Clone, Copy, Debug)]
pub(super) struct Hits4 {
    pub(super) mask: u32,
    pub(super) t: [f32; 4],
    pub(super) b1: [f32; 4],
    pub(super) b2: [f32; 4],
}

impl Hits4 {
    const NONE: Hits4 = Hits4 {
        mask: 0,
        t: [0.0; 4],
        b1: [0.0; 4],
        b2: [0.0; 4],
    };
}

/// [`intersect`] of the triangles in the lanes `lanes` (bit `j` = lane
/// `j`) of a leaf block's vertices `p` (`p[3·v + k]` = vertex `v`, axis
/// `k`, one SIMD lane per triangle; see [`super::leaf`]). Every lane is
/// bit for bit the scalar test: the same operations in the same order, no
/// fused multiply-add, the same comparisons; a block where a lane's edge
/// function is exactly zero is tested lane by lane with the scalar test
/// (its double precision fallback). Lanes outside `lanes` report no hit.
#[inline(always)]
pub(super) fn intersect4(r: &TriRay, p: &[Vec4; 9], lanes: u32, t_max: f32) -> Hits4 {
    if lanes == 0 {
        return Hits4::NONE;
    }
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let (ox, oy, oz) = (
        Vec4::splat(r.o[kx]),
        Vec4::splat(r.o[ky]),
        Vec4::splat(r.o[kz]),
    );
    let (sx, sy) = (Vec4::splat(r.sx), Vec4::splat(r.sy));
    // Vertex `v` minus the ray origin, on the axes kx, ky, kz.
    let rel = |v: usize| (p[3 * v + kx] - ox, p[3 * v + ky] - oy, p[3 * v + kz] - oz);
    let (a_x, a_y, az0) = rel(0);
    let (b_x, b_y, bz0) = rel(1);
    let (c_x, c_y, cz0) = rel(2);
    let ax = a_x - sx * az0;
    let ay = a_y - sy * az0;
    let bx = b_x - sx * bz0;
    let by = b_y - sy * bz0;
    let cx = c_x - sx * cz0;
    let cy = c_y - sy * cz0;
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = Vec4::ZERO;
    let z = u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero);
    if z.bitmask() & lanes != 0 {
        // An exactly-zero edge function: the scalar test, lane by lane.
        let mut h = Hits4::NONE;
        let mut m = lanes;
        while m != 0 {
            let j = m.trailing_zeros() as usize;
            m &= m - 1;
            let q = |v: usize| Vec3::new(p[3 * v][j], p[3 * v + 1][j], p[3 * v + 2][j]);
            if let Some((t, b1, b2)) = intersect(r, q(0), q(1), q(2), t_max) {
                h.mask |= 1 << j;
                (h.t[j], h.b1[j], h.b2[j]) = (t, b1, b2);
            }
        }
        return h;
    }
    let neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
    let pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
    let outside = (neg & pos).bitmask();
    if outside & lanes == lanes {
        // The ray passes outside every triangle (most tests end here).
        return Hits4::NONE;
    }
    let det = u + v + w;
    let sz = Vec4::splat(r.sz);
    let (az, bz, cz) = (sz * az0, sz * bz0, sz * cz0);
    let ts = u * az + v * bz + w * cz;
    let inv = Vec4::ONE / det;
    let t = ts * inv;
    let miss = det.cmpeq(zero) | ts.cmpeq(zero) | (ts.cmplt(zero) ^ det.cmplt(zero));
    let hit = t.cmplt(Vec4::splat(t_max)) & t.cmpgt(zero);
    Hits4 {
        mask: hit.bitmask() & !(miss.bitmask() | outside) & lanes,
        t: t.to_array(),
        b1: (v * inv).to_array(),
        b2: (w * inv).to_array(),
    }
}

impl PrimData {
    /// World vertices of global triangle `i`.
    #[inline(always)]
    pub(super) fn tri_vertices(&self, i: usize) -> (Vec3, Vec3, Vec3) {
        let [a, b, c] = self.tris[i];
        let p = &self.positions;
        (p[a as usize], p[b as usize], p[c as usize])
    }

    /// The mesh part holding global triangle `i`.
    fn mesh_of(&self, i: u32) -> &MeshPart {
        let k = self.meshes.partition_point(|m| m.first_tri <= i);
        &self.meshes[k - 1]
    }

    /// The hit on global triangle `i` (world vertices `p0 p1 p2`, the
    /// floats of `positions`) at distance `t`, barycentrics `(b1,
    /// b2)`: interpolated position, shading normal (flipped into the
    /// hemisphere of `ng`) and uv.
    pub(super) fn finish_triangle(
        &self,
        i: u32,
        [p0, p1, p2]: [Vec3; 3],
        t: f32,
        b1: f32,
        b2: f32,
    ) -> Hit {
        let m = self.mesh_of(i);
        let [ia, ib, ic] = self.tris[i as usize];
        let b0 = 1.0 - b1 - b2;
        let p = p0 * b0 + p1 * b1 + p2 * b2;
        let ng = m.ng(p0, p1, p2);
        let local = |v: u32, base: u32| (v - m.first_vertex + base) as usize;
        let mut ns = ng;
        // The interpolated vertex normal (before it is turned into ng's
        // hemisphere): the `n` of the tangent frame's `w · (n × t)`.
        let mut n_vertex = ng;
        if m.normal_base != NONE {
            let nn = &self.normals;
            let n = (nn[local(ia, m.normal_base)] * b0
                + nn[local(ib, m.normal_base)] * b1
                + nn[local(ic, m.normal_base)] * b2)
                .normalize_or_zero();
            if n != Vec3::ZERO {
                n_vertex = n;
                ns = if n.dot(ng) < 0.0 { -n } else { n };
            }
        }
        let (e1, e2) = (p1 - p0, p2 - p0);
        let corners = |uu: &[Vec2], base: u32| {
            (
                uu[local(ia, base)],
                uu[local(ib, base)],
                uu[local(ic, base)],
            )
        };
        // [e1 e2] = [∂p/∂u ∂p/∂v] · [d1 d2] with d = uv differences
        // (the edges themselves for degenerate uvs).
        let derivatives = |(t0, t1, t2): (Vec2, Vec2, Vec2)| {
            let (d1, d2) = (t1 - t0, t2 - t0);
            let det = d1.x * d2.y - d1.y * d2.x;
            if det.abs() > 1e-12 {
                let inv = 1.0 / det;
                ((e1 * d2.y - e2 * d1.y) * inv, (e2 * d1.x - e1 * d2.x) * inv)
            } else {
                (e1, e2)
            }
        };
        let lerp = |(t0, t1, t2): (Vec2, Vec2, Vec2)| t0 * b0 + t1 * b1 + t2 * b2;
        let (uv, mut dpdu, mut dpdv) = if m.uv_base != NONE {
            let c = corners(&self.uvs, m.uv_base);
            let (dpdu, dpdv) = derivatives(c);
            (lerp(c), dpdu, dpdv)
        } else {
            (Vec2::new(b1, b2), e1, e2)
        };
        let uv1 = if m.uv1_base != NONE {
            let c = corners(&self.uvs1, m.uv1_base);
            if m.frame_uv1 {
                (dpdu, dpdv) = derivatives(c);
            }
            lerp(c)
        } else {
            uv
        };
        if m.tangent_base != NONE {
            // The file's tangent frame: t interpolated, bitangent
            // w · (n × t) (the normal map Gram–Schmidts t against ns).
            let tt = &self.tangents;
            let t4 = tt[local(ia, m.tangent_base)] * b0
                + tt[local(ib, m.tangent_base)] * b1
                + tt[local(ic, m.tangent_base)] * b2;
            let t = t4.truncate();
            if t.cross(n_vertex) != Vec3::ZERO {
                let w = if t4.w < 0.0 { -1.0 } else { 1.0 };
                dpdu = t;
                dpdv = w * n_vertex.cross(t);
            }
        }
        Hit {
            t,
            p,
            ng,
            ns,
            uv,
            uv1,
            dpdu,
            dpdv,
            p_object: self.inv_xforms[m.xform as usize].transform_point3(p),
            shape: m.shape,
            prim: super::PrimId::default(),
        }
    }

    /// A point uniform by area on mesh part `mi`: the triangle by area
    /// with `u.x` (remapped to [0,1) inside its interval), then Heitz's
    /// low-distortion square-to-triangle map; its uvs as a hit there gets
    /// them (interpolated vertex uvs, or the barycentrics `(b1, b2)`; set 1
    /// is set 0 where the mesh has none).
    pub(super) fn sample_mesh(&self, mi: u32, u: Vec2, pdf_area: f32) -> ShapeSample {
        let m = &self.meshes[mi as usize];
        let (ti, _, ux) = m.select.sample_discrete(u.x);
        self.sample_in_triangle(m, m.first_tri as usize + ti, Vec2::new(ux, u.y), pdf_area)
    }

    /// A point uniform by area on global triangle `i` (`u` in [0,1)²),
    /// reporting `pdf_area`.
    pub(super) fn sample_triangle(&self, i: u32, u: Vec2, pdf_area: f32) -> ShapeSample {
        self.sample_in_triangle(self.mesh_of(i), i as usize, u, pdf_area)
    }

    /// Each triangle of mesh part `mi` as an emitter part.
    pub(super) fn mesh_emitter_parts(&self, mi: u32, out: &mut Vec<super::EmitterPart>) {
        let m = &self.meshes[mi as usize];
        let end = self
            .meshes
            .get(mi as usize + 1)
            .map_or(self.tris.len(), |n| n.first_tri as usize);
        for t in m.first_tri as usize..end {
            let (p0, p1, p2) = self.tri_vertices(t);
            let mut bounds = Aabb::EMPTY;
            for p in [p0, p1, p2] {
                bounds.grow(p);
            }
            out.push(super::EmitterPart {
                prim: super::PrimId(super::PrimRef::new(super::PrimKind::Triangle, t).0),
                area: 0.5 * (p1 - p0).cross(p2 - p0).length(),
                bounds,
                normal: Some(m.ng(p0, p1, p2)).filter(|n| *n != Vec3::ZERO),
            });
        }
    }

    fn sample_in_triangle(&self, m: &MeshPart, t: usize, u: Vec2, pdf_area: f32) -> ShapeSample {
        let ux = u.x;
        let (p0, p1, p2) = self.tri_vertices(t);
        let (b0, b1) = square_to_triangle(Vec2::new(ux, u.y));
        let b2 = (1.0 - b0 - b1).max(0.0);
        let p = p0 * b0 + p1 * b1 + p2 * b2;
        let [ia, ib, ic] = self.tris[t];
        let local = |v: u32, base: u32| (v - m.first_vertex + base) as usize;
        let lerp = |uu: &[Vec2], base: u32| {
            uu[local(ia, base)] * b0 + uu[local(ib, base)] * b1 + uu[local(ic, base)] * b2
        };
        let uv = if m.uv_base != NONE {
            lerp(&self.uvs, m.uv_base)
        } else {
            Vec2::new(b1, b2)
        };
        let uv1 = if m.uv1_base != NONE {
            lerp(&self.uvs1, m.uv1_base)
        } else {
            uv
        };
        ShapeSample {
            p,
            n: m.ng(p0, p1, p2),
            pdf_area,
            uv,
            uv1,
            p_object: self.inv_xforms[m.xform as usize].transform_point3(p),
        }
    }
}

impl PrimitivesBuilder {
    /// A triangle mesh placed in the world by `object_to_world`.
    ///
    /// Normals (uvs, second uvs, tangents) are used only when there is
    /// one per position; tangents only with normals. Tangents are
    /// transformed as vectors (renormalized), their handedness `w`
    /// negated by a mirroring transform (so the bitangent `w · (n × t)`
    /// stays the image of the object's). Triangles with an out-of-range index or a non-finite world vertex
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
        let uv1_base = if mesh.uvs1.len() == nv && nv > 0 {
            d.uvs1.len() as u32
        } else {
            NONE
        };
        let tangent_base = if mesh.tangents.len() == nv && normal_base != NONE {
            d.tangents.len() as u32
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
        if uv1_base != NONE {
            d.uvs1.extend_from_slice(&mesh.uvs1);
        }
        if tangent_base != NONE {
            let hand = if object_to_world.flips_handedness() {
                -1.0
            } else {
                1.0
            };
            d.tangents.extend(mesh.tangents.iter().map(|t| {
                object_to_world
                    .vector(t.truncate())
                    .normalize_or_zero()
                    .extend(t.w * hand)
            }));
        }
        let (bounds, sums) = d.push_triangles(mesh, first_vertex);
        assert!(PrimKind::fits(d.tris.len()), "too many triangles");
        if d.tris.len() as u32 == first_tri {
            return;
        }
        let total = *sums.last().unwrap();
        let mi = d.meshes.len() as u32;
        d.meshes.push(MeshPart {
            first_tri,
            first_vertex,
            normal_base,
            uv_base,
            uv1_base,
            tangent_base,
            frame_uv1: mesh.frame_uv1 && uv1_base != NONE,
            flip: object_to_world.flips_handedness(),
            shape,
            xform,
            select: Distribution1D::from_running_sums(&sums),
        });
        self.add_part(shape, Part::Mesh(mi), total, bounds);
    }
}

impl PrimData {
    /// Appends the valid triangles of `mesh`, whose world vertices start at
    /// `first_vertex`: returns their bounds and the running sums of their
    /// areas (world units², double precision).
    fn push_triangles(&mut self, mesh: &Mesh, first_vertex: u32) -> (Aabb, Vec<f64>) {
        let nv = mesh.positions.len();
        let world = &self.positions[first_vertex as usize..];
        let mut bounds = Aabb::EMPTY;
        let mut sums = Vec::with_capacity(mesh.indices.len());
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
            sums.push(total);
            let fv = first_vertex;
            self.tris
                .push([a as u32 + fv, b as u32 + fv, c as u32 + fv]);
        }
        (bounds, sums)
    }
}

/// `type = "mesh"` in a scene file: an OBJ or PLY `file` (loaded with the
/// other assets), or inline `positions` + `indices` with optional
/// per-vertex `normals` and `uvs`; placed by the shape's transform.
#[derive(Clone, Debug)]
pub(crate) enum MeshShape {
    /// The asset path, resolved against the scene file's folder.
    File(PathBuf),
    Inline(Mesh),
    /// A part of an imported file ([`crate::import`]), already loaded.
    Shared(std::sync::Arc<Mesh>),
}

impl MeshShape {
    /// The keys of `[[shapes]]` a mesh reads besides the common ones.
    pub(crate) const KEYS: &'static [&'static str] =
        &["file", "positions", "indices", "normals", "uvs"];

    pub(crate) fn from_desc(cx: &Ctx, path: &KeyPath, s: &ShapeDesc, _: &Placement) -> R<Self> {
        match (&s.file, &s.positions) {
            (Some(f), None) => {
                for k in ["indices", "normals", "uvs"] {
                    if cx.has_key(path, k) {
                        return Err(cx.err(&path.key(k), "cannot be combined with file"));
                    }
                }
                Ok(Self::File(cx.asset_path(f)))
            }
            (None, Some(pos)) => Ok(Self::Inline(inline_mesh(cx, path, s, pos)?)),
            (Some(_), Some(_)) => Err(cx.err(
                &path.key("positions"),
                "give either file or positions, not both",
            )),
            (None, None) => Err(cx.err(
                &path.key("file"),
                "missing: a mesh needs file or positions + indices",
            )),
        }
    }

    /// The file to load, if any.
    pub(crate) fn file(&self) -> Option<&Path> {
        match self {
            Self::File(f) => Some(f),
            Self::Inline(_) | Self::Shared(_) => None,
        }
    }

    /// The mesh, from the loaded assets for a file.
    fn mesh<'a>(&'a self, meshes: &'a MeshAssets) -> &'a Mesh {
        match self {
            Self::File(f) => &meshes[f],
            Self::Inline(m) => m,
            Self::Shared(m) => m,
        }
    }

    /// Nearest and farthest `depth` over the world vertices (exact for
    /// flat faces).
    pub(crate) fn depth_range(
        &self,
        transform: &Transform,
        depth: &dyn Fn(Vec3) -> f32,
        meshes: &MeshAssets,
    ) -> (f32, f32) {
        let m = self.mesh(meshes);
        depth_span(m.positions.iter().map(|p| transform.point(*p)), depth)
    }

    /// Every world vertex within the world limits (checked once the file
    /// is loaded).
    pub(crate) fn check_world(
        &self,
        cx: &Ctx,
        path: &KeyPath,
        transform: &Transform,
        meshes: &MeshAssets,
    ) -> R<()> {
        let m = self.mesh(meshes);
        cx.in_world(path, m.positions.iter().map(|p| transform.point(*p)))
    }

    /// The mesh's triangle count (before degenerate ones are dropped).
    pub(crate) fn triangle_count(&self, meshes: &MeshAssets) -> usize {
        self.mesh(meshes).indices.len()
    }

    pub(crate) fn add_to(
        &self,
        b: &mut PrimitivesBuilder,
        transform: &Transform,
        shape: u32,
        meshes: &MeshAssets,
    ) {
        b.add_mesh(self.mesh(meshes), transform, shape);
    }
}

/// An inline mesh: `positions`, `indices` (required, in range, at least
/// one triangle), `normals` (normalized, non-zero) and `uvs`, one per
/// position when given.
fn inline_mesh(cx: &Ctx, path: &KeyPath, s: &ShapeDesc, pos: &[[f64; 3]]) -> R<Mesh> {
    let idx = cx.required(&path.key("indices"), &s.indices, "an inline mesh")?;
    let positions = pos
        .iter()
        .enumerate()
        .map(|(i, p)| cx.vec3(&path.key("positions").index(i), *p))
        .collect::<R<Vec<_>>>()?;
    let indices = inline_indices(cx, path, idx, positions.len())?;
    let normals = match &s.normals {
        None => Vec::new(),
        Some(n) => inline_normals(cx, path, n, positions.len())?,
    };
    let uvs = match &s.uvs {
        None => Vec::new(),
        Some(u) => inline_uvs(cx, path, u, positions.len())?,
    };
    Ok(Mesh {
        positions,
        normals,
        uvs,
        indices,
        ..Mesh::default()
    })
}

fn inline_indices(cx: &Ctx, path: &KeyPath, idx: &[[i64; 3]], n: usize) -> R<Vec<[u32; 3]>> {
    let mut indices = Vec::with_capacity(idx.len());
    for (i, t) in idx.iter().enumerate() {
        let mut tri = [0u32; 3];
        for k in 0..3 {
            if t[k] < 0 || t[k] as usize >= n {
                return Err(cx.err(
                    &path.key("indices").index(i),
                    format!(
                        "vertex index {} is out of range (mesh has {} positions)",
                        t[k], n
                    ),
                ));
            }
            tri[k] = t[k] as u32;
        }
        indices.push(tri);
    }
    if indices.is_empty() {
        return Err(cx.err(&path.key("indices"), "a mesh needs at least one triangle"));
    }
    Ok(indices)
}

fn inline_normals(cx: &Ctx, path: &KeyPath, n: &[[f64; 3]], count: usize) -> R<Vec<Vec3>> {
    if n.len() != count {
        return Err(cx.err(
            &path.key("normals"),
            format!("has {} entries, positions has {}", n.len(), count),
        ));
    }
    n.iter()
        .enumerate()
        .map(|(i, v)| {
            let v = cx.vec3(&path.key("normals").index(i), *v)?;
            v.try_normalize()
                .ok_or_else(|| cx.err(&path.key("normals").index(i), "must not be zero"))
        })
        .collect()
}

fn inline_uvs(cx: &Ctx, path: &KeyPath, u: &[[f64; 2]], count: usize) -> R<Vec<Vec2>> {
    if u.len() != count {
        return Err(cx.err(
            &path.key("uvs"),
            format!("has {} entries, positions has {}", u.len(), count),
        ));
    }
    u.iter()
        .enumerate()
        .map(|(i, v)| {
            let p = path.key("uvs").index(i);
            Ok(Vec2::new(cx.finite(&p, v[0])?, cx.finite(&p, v[1])?))
        })
        .collect()
}
