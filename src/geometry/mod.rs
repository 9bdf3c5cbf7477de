//! Basic geometric types shared by every module: rays, bounding boxes,
//! orthonormal frames, affine transforms and the ray-origin offset that
//! prevents self-intersection ("shadow acne").
//!
//! Conventions: right-handed world space, all lengths in scene (world)
//! units, directions are unit vectors unless stated otherwise.

pub mod bvh;
pub mod mesh;
pub mod shapes;

use glam::{Mat3, Mat4, Vec3};

/// A ray `o + t·d`, `t ≥ 0`. `d` is a unit vector, so `t` is a distance in
/// world units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin, world units.
    pub o: Vec3,
    /// Unit direction.
    pub d: Vec3,
}

impl Ray {
    /// A ray from `o` along `d` (normalized here).
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self {
            o,
            d: d.normalize(),
        }
    }

    /// The point at distance `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// Axis-aligned bounding box. The empty box has `min = +inf`, `max = -inf`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box (identity of [`Aabb::union`]).
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The box spanned by two corners (in any order).
    pub fn from_points(a: Vec3, b: Vec3) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    /// Grows the box to contain `p`.
    #[inline]
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest box containing both.
    #[inline]
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// True for the empty box.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// Centre of the box.
    #[inline]
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Edge lengths.
    #[inline]
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    /// Surface area (0 for the empty box).
    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }
}

/// An orthonormal frame (tangent `s`, bitangent `t`, normal `n`), used to
/// move directions between world space and a local shading space in which
/// the normal is +z.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub s: Vec3,
    pub t: Vec3,
    pub n: Vec3,
}

impl Frame {
    /// A frame around the unit normal `n` (Duff et al. 2017, "Building an
    /// orthonormal basis, revisited"): continuous and branch-light.
    pub fn from_normal(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Self { s, t, n }
    }

    /// World → local (normal along +z).
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local → world.
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// An affine object-to-world transform with its inverse and the matrix
/// that transforms normals (inverse transpose of the linear part).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Object → world.
    pub m: Mat4,
    /// World → object.
    pub inv: Mat4,
    /// Normal matrix: `(M₃ₓ₃⁻¹)ᵀ`.
    pub normal: Mat3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        m: Mat4::IDENTITY,
        inv: Mat4::IDENTITY,
        normal: Mat3::IDENTITY,
    };

    /// From an invertible object-to-world matrix. Returns `None` when the
    /// matrix is singular (a zero scale, say) or not finite.
    pub fn from_matrix(m: Mat4) -> Option<Self> {
        let det = m.determinant();
        if !det.is_finite() || det.abs() < 1e-12 {
            return None;
        }
        let inv = m.inverse();
        let normal = Mat3::from_mat4(inv).transpose();
        Some(Self { m, inv, normal })
    }

    /// Scale, then rotate (XYZ Euler angles in degrees, applied X first),
    /// then translate: `M = T · Rz · Ry · Rx · S`.
    pub fn from_srt(scale: Vec3, rotate_deg: Vec3, translate: Vec3) -> Option<Self> {
        let r = glam::Quat::from_euler(
            glam::EulerRot::ZYX,
            rotate_deg.z.to_radians(),
            rotate_deg.y.to_radians(),
            rotate_deg.x.to_radians(),
        );
        Self::from_matrix(Mat4::from_scale_rotation_translation(scale, r, translate))
    }

    #[inline]
    pub fn point(&self, p: Vec3) -> Vec3 {
        self.m.transform_point3(p)
    }

    #[inline]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.m.transform_vector3(v)
    }

    /// Transforms a normal and renormalizes it.
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal * n).normalize()
    }

    #[inline]
    pub fn inv_point(&self, p: Vec3) -> Vec3 {
        self.inv.transform_point3(p)
    }

    /// True if the transform mirrors space (negative determinant), which
    /// flips triangle winding.
    pub fn flips_handedness(&self) -> bool {
        self.m.determinant() < 0.0
    }
}

/// Offsets a ray origin off a surface to avoid re-hitting it.
///
/// `p` is the surface point, `ng` the unit geometric normal, `w` the
/// direction the new ray will take. The offset is along `±ng`, on the side
/// of `w`, and scales with the magnitude of `p` (float error of the hit
/// point grows with it): `ε = RAY_EPSILON_REL · max(1, ‖p‖∞)` world units
/// (2e-5 · max(1, largest |coordinate|)).
#[inline]
pub fn offset_ray_origin(p: Vec3, ng: Vec3, w: Vec3) -> Vec3 {
    let scale = RAY_EPSILON_REL * p.abs().max_element().max(1.0);
    let off = ng * scale;
    if w.dot(ng) < 0.0 { p - off } else { p + off }
}

/// Relative size of the ray-origin offset (see [`offset_ray_origin`]).
pub const RAY_EPSILON_REL: f32 = 2e-5;

/// A ray from a surface point `p` (normal `ng`) towards the point `target`:
/// returns the ray and the distance to stop at (slightly short of the
/// target so that its own surface is not reported as an occluder).
#[inline]
pub fn spawn_ray_to(p: Vec3, ng: Vec3, target: Vec3) -> (Ray, f32) {
    let d = target - p;
    let o = offset_ray_origin(p, ng, d);
    let to = target - o;
    let dist = to.length();
    (Ray { o, d: to / dist }, dist * (1.0 - 1e-4))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.8).normalize(),
            Vec3::new(0.0, 0.0, -0.99999).normalize(),
        ] {
            let f = Frame::from_normal(n);
            assert!((f.s.length() - 1.0).abs() < 1e-5);
            assert!((f.t.length() - 1.0).abs() < 1e-5);
            assert!(f.s.dot(f.t).abs() < 1e-5);
            assert!(f.s.dot(n).abs() < 1e-5);
            assert!(f.s.cross(f.t).dot(n) > 0.999, "right-handed");
            let v = Vec3::new(0.2, 0.7, -0.1);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
        }
    }

    #[test]
    fn transform_round_trip_and_normals() {
        let t = Transform::from_srt(
            Vec3::new(2.0, 1.0, 0.5),
            Vec3::new(30.0, 45.0, 10.0),
            Vec3::new(1.0, 2.0, 3.0),
        )
        .unwrap();
        let p = Vec3::new(0.3, -0.2, 0.9);
        assert!((t.inv_point(t.point(p)) - p).length() < 1e-5);
        // A normal stays perpendicular to a transformed tangent.
        let n = Vec3::new(0.0, 0.0, 1.0);
        let tangent = Vec3::new(1.0, 1.0, 0.0);
        assert!(t.normal(n).dot(t.vector(tangent)).abs() < 1e-5);
        assert!(Transform::from_srt(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO).is_none());
    }

    #[test]
    fn aabb_area() {
        let b = Aabb::from_points(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(b.surface_area(), 22.0);
        assert_eq!(Aabb::EMPTY.surface_area(), 0.0);
    }
}
