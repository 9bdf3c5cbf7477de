//! Spheres: the primitive (bounds, intersection, hit record, area
//! sampling) and the `type = "sphere"` shape of a scene file.
//!
//! uv: `n = (p − c)/r` in world space, `φ = atan2(n.y, n.x)` in `[0, 2π)`,
//! `θ = acos(n.z)` in `[0, π]`, `uv = (φ/2π, θ/π)`. `ng` is outward and
//! not flipped toward the ray.

use super::{Hit, Part, Placement, PrimKind, PrimitivesBuilder, ShapeSample};
use crate::geometry::shapes::desc::ShapeDesc;
use crate::geometry::{Aabb, Ray, Transform};
use crate::params::{Ctx, KeyPath, R};
use glam::{Mat4, Vec2, Vec3};
use std::f32::consts::PI;

/// A world-space sphere primitive.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sphere {
    pub(super) center: Vec3,
    /// World units, finite and positive.
    pub(super) radius: f32,
    pub(super) shape: u32,
    /// Index into `inv_xforms`.
    pub(super) xform: u32,
}

impl Sphere {
    /// The cube `center ± radius`.
    #[inline]
    pub(super) fn bounds(&self) -> Aabb {
        let r = Vec3::splat(self.radius);
        Aabb::from_points(self.center - r, self.center + r)
    }

    /// Surface area `4πr²`, world units², in double precision.
    fn area(&self) -> f64 {
        let r = self.radius as f64;
        4.0 * std::f64::consts::PI * r * r
    }

    /// Ray–sphere: the nearest root in `(0, t_max)`.
    ///
    /// With `f = o − c`, `a = d·d`, `b = f·d`, `c = ‖f‖² − r²` the roots of
    /// `a t² + 2b t + c` are computed from the Hearn–Baker discriminant
    /// `Δ = a (r² − ‖f − (b/a) d‖²)` (no cancellation of two large
    /// squares), `c = (‖f‖ − r)(‖f‖ + r)`, and `q = −(b + sign(b)√Δ)`,
    /// `t₀ = q/a`, `t₁ = c/q`.
    #[inline(always)]
    pub(super) fn intersect(&self, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
        let f = o - self.center;
        let a = d.length_squared();
        let b = f.dot(d);
        let q = f - (b / a) * d;
        let r = self.radius;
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

    /// The hit at distance `t`: the point `o + t·d` re-projected onto the
    /// sphere, its outward normal and uv.
    pub(super) fn finish(&self, ray: &Ray, t: f32, inv_xforms: &[Mat4]) -> Hit {
        let p0 = ray.at(t);
        let n = (p0 - self.center).normalize_or_zero();
        let n = if n == Vec3::ZERO { Vec3::Z } else { n };
        let p = self.center + n * self.radius;
        let (phi, theta) = angles(n);
        // u = φ/2π, v = θ/π: ∂p/∂u = 2πr (−sin φ sin θ, cos φ sin θ, 0),
        // ∂p/∂v = πr (cos θ cos φ, cos θ sin φ, −sin θ).
        let (sin_t, cos_t) = theta.sin_cos();
        let (sin_p, cos_p) = phi.sin_cos();
        let r = self.radius;
        let uv = uv_of(phi, theta);
        Hit {
            t,
            p,
            ng: n,
            ns: n,
            uv,
            uv1: uv,
            dpdu: Vec3::new(-sin_p * sin_t, cos_p * sin_t, 0.0) * (2.0 * PI * r),
            dpdv: Vec3::new(cos_t * cos_p, cos_t * sin_p, -sin_t) * (PI * r),
            p_object: inv_xforms[self.xform as usize].transform_point3(p),
            shape: self.shape,
            prim: super::PrimId::default(),
        }
    }

    /// A point uniform by area, `u ∈ [0,1)²`: `z = 1 − 2u.x`, `φ = 2π u.y`.
    pub(super) fn sample(&self, u: Vec2, pdf_area: f32, inv_xforms: &[Mat4]) -> ShapeSample {
        let z = 1.0 - 2.0 * u.x;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u.y;
        self.point(
            Vec3::new(r * phi.cos(), r * phi.sin(), z),
            pdf_area,
            inv_xforms,
        )
    }

    /// The surface point `center + radius·n` (`n` unit, world space) with
    /// the hit's uv (both sets) and object-space position there.
    pub(super) fn point(&self, n: Vec3, pdf_area: f32, inv_xforms: &[Mat4]) -> ShapeSample {
        let p = self.center + n * self.radius;
        let (phi, theta) = angles(n);
        let uv = uv_of(phi, theta);
        ShapeSample {
            p,
            n,
            pdf_area,
            uv,
            uv1: uv,
            p_object: inv_xforms[self.xform as usize].transform_point3(p),
        }
    }
}

impl PrimitivesBuilder {
    /// A sphere of `radius` (world units) at `center` (world).
    /// `object_to_world` only defines `Hit::p_object`. Dropped unless the
    /// radius is finite and positive and the centre finite.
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
        let i = self.data.spheres.len();
        assert!(PrimKind::fits(i), "too many spheres");
        let s = Sphere {
            center,
            radius,
            shape,
            xform,
        };
        self.data.spheres.push(s);
        self.add_part(shape, Part::Sphere(i as u32), s.area(), s.bounds());
    }
}

/// `type = "sphere"` in a scene file, placed in the world: `center`
/// (default origin) and `radius` (required, positive), moved by the
/// shape's transform; the scale must be uniform.
#[derive(Clone, Debug)]
pub(crate) struct SphereShape {
    center: Vec3,
    radius: f32,
}

impl SphereShape {
    /// The keys of `[[shapes]]` a sphere reads besides the common ones.
    pub(crate) const KEYS: &'static [&'static str] = &["center", "radius"];

    pub(crate) fn from_desc(cx: &Ctx, path: &KeyPath, s: &ShapeDesc, place: &Placement) -> R<Self> {
        let r = cx.required(&path.key("radius"), &s.radius, "a sphere")?;
        let radius = cx.positive(&path.key("radius"), *r)?;
        let center = cx.vec3(&path.key("center"), s.center.unwrap_or([0.0; 3]))?;
        let sa = place.scale.abs();
        if (sa.max_element() - sa.min_element()) > 1e-6 * sa.max_element() {
            return Err(cx.err(&path.key("scale"), "a sphere needs a uniform scale"));
        }
        let (center, radius) = (place.transform.point(center), radius * sa.x);
        cx.in_world(
            path,
            [center - Vec3::splat(radius), center + Vec3::splat(radius)],
        )?;
        Ok(Self { center, radius })
    }

    /// Nearest and farthest `depth` (exact).
    /// Its centre, world units.
    pub(crate) fn center(&self) -> Vec3 {
        self.center
    }

    pub(crate) fn depth_range(&self, depth: &dyn Fn(Vec3) -> f32) -> (f32, f32) {
        let z = depth(self.center);
        (z - self.radius, z + self.radius)
    }

    pub(crate) fn add_to(&self, b: &mut PrimitivesBuilder, transform: &Transform, shape: u32) {
        b.add_sphere(self.center, self.radius, transform, shape);
    }
}

/// Spherical angles of the unit vector `n`: `φ = atan2(n.y, n.x)` in
/// `[0, 2π)`, `θ = acos(n.z)` in `[0, π]`, radians.
#[inline]
fn angles(n: Vec3) -> (f32, f32) {
    let mut phi = n.y.atan2(n.x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    (phi, n.z.clamp(-1.0, 1.0).acos())
}

/// The sphere's uv from its angles: `(φ/2π, θ/π)`, u at most 1.
#[inline]
fn uv_of(phi: f32, theta: f32) -> Vec2 {
    Vec2::new((phi / (2.0 * PI)).min(1.0), theta / PI)
}
