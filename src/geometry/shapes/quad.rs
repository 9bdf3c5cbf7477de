//! Parallelograms (`corner + a·u + b·v`, `a, b ∈ [0, 1]`): the primitive
//! (bounds, intersection, hit record, area sampling) and the
//! `type = "quad"` shape of a scene file.
//!
//! `ng = normalize(u × v)` whichever side is hit; `uv = (a, b)`; the hit
//! point is `corner + a·u + b·v`.

use super::{Hit, Part, Placement, PrimKind, PrimitivesBuilder, ShapeSample, depth_span};
use crate::geometry::shapes::desc::ShapeDesc;
use crate::geometry::{Aabb, Transform};
use crate::params::{Ctx, KeyPath, R};
use glam::{Mat4, Vec2, Vec3};

/// A world-space parallelogram primitive.
#[derive(Clone, Copy, Debug)]
pub(super) struct Quad {
    pub(super) corner: Vec3,
    pub(super) u: Vec3,
    pub(super) v: Vec3,
    /// `u × v` (not normalized).
    pub(super) n: Vec3,
    pub(super) shape: u32,
    /// Index into `inv_xforms`.
    pub(super) xform: u32,
}

/// The four corners `c, c + u, c + v, c + u + v`.
#[inline]
fn corners(corner: Vec3, u: Vec3, v: Vec3) -> [Vec3; 4] {
    [corner, corner + u, corner + v, corner + u + v]
}

impl Quad {
    /// The box around the four corners.
    #[inline]
    pub(super) fn bounds(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for p in corners(self.corner, self.u, self.v) {
            b.grow(p);
        }
        b
    }

    /// Area `‖u × v‖`, world units², in double precision.
    fn area(&self) -> f64 {
        self.u.as_dvec3().cross(self.v.as_dvec3()).length()
    }

    /// Ray–parallelogram: plane `n·(x − corner) = 0`, `n = u × v`, then
    /// `a = w·(h × v)`, `b = w·(u × h)` with `h = p − corner`, `w =
    /// n/(n·n)`. Returns `(t, a, b)` for `0 < t < t_max`.
    #[inline(always)]
    pub(super) fn intersect(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<(f32, f32, f32)> {
        let denom = self.n.dot(d);
        if denom == 0.0 {
            return None;
        }
        let t = self.n.dot(self.corner - o) / denom;
        if !(t > 0.0 && t < t_max) {
            return None;
        }
        let h = o + d * t - self.corner;
        let w = self.n / self.n.length_squared();
        let a = w.dot(h.cross(self.v));
        let b = w.dot(self.u.cross(h));
        if (0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b) {
            Some((t, a, b))
        } else {
            None
        }
    }

    /// The hit at distance `t` and edge parameters `(a, b)`.
    pub(super) fn finish(&self, t: f32, a: f32, b: f32, inv_xforms: &[Mat4]) -> Hit {
        let p = self.corner + self.u * a + self.v * b;
        let ng = self.n.normalize();
        Hit {
            t,
            p,
            ng,
            ns: ng,
            uv: Vec2::new(a, b),
            uv1: Vec2::new(a, b),
            dpdu: self.u,
            dpdv: self.v,
            p_object: inv_xforms[self.xform as usize].transform_point3(p),
            shape: self.shape,
            prim: super::PrimId::default(),
        }
    }

    /// A point uniform by area, `u ∈ [0,1)²`: `corner + u.x·u + u.y·v`,
    /// whose uv is `u` (the hit's `(a, b)`).
    pub(super) fn sample(&self, u: Vec2, pdf_area: f32, inv_xforms: &[Mat4]) -> ShapeSample {
        let p = self.corner + self.u * u.x + self.v * u.y;
        ShapeSample {
            p,
            n: self.n.normalize(),
            pdf_area,
            uv: u,
            uv1: u,
            p_object: inv_xforms[self.xform as usize].transform_point3(p),
        }
    }
}

impl PrimitivesBuilder {
    /// The parallelogram `corner + a·u + b·v`, `a, b ∈ [0, 1]` (world).
    /// `object_to_world` only defines `Hit::p_object`. Dropped when
    /// `u × v = 0` or the data is not finite.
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
        let i = self.data.quads.len();
        assert!(PrimKind::fits(i), "too many quads");
        let q = Quad {
            corner,
            u,
            v,
            n,
            shape,
            xform,
        };
        self.data.quads.push(q);
        self.add_part(shape, Part::Quad(i as u32), q.area(), q.bounds());
    }
}

/// `type = "quad"` in a scene file, placed in the world: `corner`,
/// `edge_u` and `edge_v` (all required; the edges not parallel), moved
/// by the shape's transform.
#[derive(Clone, Debug)]
pub(crate) struct QuadShape {
    corner: Vec3,
    u: Vec3,
    v: Vec3,
}

impl QuadShape {
    /// The keys of `[[shapes]]` a quad reads besides the common ones.
    pub(crate) const KEYS: &'static [&'static str] = &["corner", "edge_u", "edge_v"];

    pub(crate) fn from_desc(cx: &Ctx, path: &KeyPath, s: &ShapeDesc, place: &Placement) -> R<Self> {
        let c = cx.vec3(
            &path.key("corner"),
            *cx.required(&path.key("corner"), &s.corner, "a quad")?,
        )?;
        let u = cx.vec3(
            &path.key("edge_u"),
            *cx.required(&path.key("edge_u"), &s.edge_u, "a quad")?,
        )?;
        let v = cx.vec3(
            &path.key("edge_v"),
            *cx.required(&path.key("edge_v"), &s.edge_v, "a quad")?,
        )?;
        if u.cross(v).length() <= 1e-12 {
            return Err(cx.err(
                &path.key("edge_v"),
                "edge_u and edge_v must not be parallel or zero",
            ));
        }
        let t = &place.transform;
        let (corner, u, v) = (t.point(c), t.vector(u), t.vector(v));
        cx.in_world(path, corners(corner, u, v))?;
        Ok(Self { corner, u, v })
    }

    /// Nearest and farthest `depth` over the corners (exact: the quad is
    /// flat).
    /// Its centre, world units: `corner + (u + v)/2`.
    pub(crate) fn center(&self) -> Vec3 {
        self.corner + 0.5 * (self.u + self.v)
    }

    pub(crate) fn depth_range(&self, depth: &dyn Fn(Vec3) -> f32) -> (f32, f32) {
        depth_span(corners(self.corner, self.u, self.v).into_iter(), depth)
    }

    pub(crate) fn add_to(&self, b: &mut PrimitivesBuilder, transform: &Transform, shape: u32) {
        b.add_quad(self.corner, self.u, self.v, transform, shape);
    }
}
