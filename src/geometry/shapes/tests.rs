//! Hit conventions of each primitive, watertightness, area sampling, and
//! the BVH against brute force (seeded random scenes).

use super::*;
use crate::geometry::Transform;
use crate::geometry::mesh::Mesh;
use crate::geometry::offset_ray_origin;
use crate::sampling::warp::square_to_triangle;
use glam::{Mat4, Vec2};
use std::f32::consts::PI;

/// Small deterministic generator (the random tests are seeded loops).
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
fn shape_type_names_round_trip() {
    for (t, n) in ShapeType::ALL.into_iter().zip(ShapeType::NAMES) {
        assert_eq!(t.name(), n);
        assert_eq!(ShapeType::from_name(n), Some(t));
    }
    assert_eq!(ShapeType::from_name("disk"), None);
}

#[test]
fn sphere_hit_conventions() {
    let mut b = PrimitivesBuilder::new();
    let xf = Transform::from_srt(Vec3::splat(2.0), Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0)).unwrap();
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
            let (b0, b1) = square_to_triangle(rng.v2());
            let b2 = (1.0 - b0 - b1).max(0.0);
            let p = m.positions[0] * b0 + m.positions[1] * b1 + m.positions[2] * b2;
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

impl Lcg {
    /// A uniform point of the cube [−r, r)³, on the integer grid half the
    /// time when `grid` (axis-aligned flat primitives and rays starting
    /// on their planes).
    fn v3(&mut self, r: f32, grid: bool) -> Vec3 {
        let v = Vec3::new(self.f(), self.f(), self.f()) * (2.0 * r) - Vec3::splat(r);
        if grid && self.f() < 0.5 { v.round() } else { v }
    }
    /// Triangles, spheres and quads in the ratio 6 : 1 : 1.
    fn prim(&mut self) -> TestPrim {
        let k = (self.f() * 8.0) as u32;
        match k {
            0..=5 => {
                let a = self.v3(10.0, true);
                TestPrim::Tri([a, a + self.v3(3.0, true), a + self.v3(3.0, true)])
            }
            6 => TestPrim::Sphere(self.v3(10.0, false), 0.1 + 2.9 * self.f()),
            _ => TestPrim::Quad(self.v3(10.0, true), self.v3(3.0, true), self.v3(3.0, true)),
        }
    }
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

/// The BVH against brute force on one random scene: closest hit (the
/// same `t`, bit for bit; the same shape unless two hits tie)
/// and any hit (exactly the same answer), for each ray as given, with a
/// finite `t_max`, and along the major axis of its direction from a grid
/// point (flat boxes and rays parallel to slabs).
fn check_bvh_against_brute_force(case: u64, prims: &[TestPrim], rays: &[(Vec3, Vec3, f32)]) {
    let s = scene(prims);
    for &(o, d, tmax) in rays {
        if d.length_squared() < 1e-4 {
            continue;
        }
        let axis = Vec3::from_array(std::array::from_fn(|k| {
            if k == d.abs().max_position() {
                d[k].signum()
            } else {
                0.0
            }
        }));
        for (ray, t_max) in [
            (Ray::new(o, d), f32::INFINITY),
            (Ray::new(o, d), tmax),
            (
                Ray {
                    o: o.round(),
                    d: axis,
                },
                f32::INFINITY,
            ),
        ] {
            let a = s.intersect(&ray, t_max);
            let b = s.intersect_brute_force(&ray, t_max);
            let at = format!("case {case}, ray {ray:?}, t_max {t_max}");
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    // Bit for bit: the leaves' 4-wide triangle test is
                    // the brute force's scalar test, lane by lane.
                    assert_eq!(a.t.to_bits(), b.t.to_bits(), "{at}: t {} vs {}", a.t, b.t);
                    assert!(
                        a.shape == b.shape || a.t == b.t,
                        "{at}: shape {} vs {}",
                        a.shape,
                        b.shape
                    );
                    assert!(a.t < t_max, "{at}");
                }
                (a, b) => panic!("{at}: bvh {:?} brute {:?}", a.map(|h| h.t), b.map(|h| h.t)),
            }
            assert_eq!(s.occluded(&ray, t_max), b.is_some(), "{at}: any hit");
        }
    }
}

/// Random scenes of 1–119 primitives, 64 rays each: 256 cases, each
/// seeded by its number, so a failure names the case that reproduces it
/// (`DOFRAY_BVH_CASE=N`). Soak with `DOFRAY_BVH_CASES=100000 cargo test
/// --release --lib bvh_matches`. (This was a proptest; it is a seeded
/// loop because proptest's `std` feature turns on getrandom features the
/// library's own dependencies do not use, which made `cargo test
/// --release` recompile the library and binary after `cargo build
/// --release`.)
#[test]
fn bvh_matches_brute_force() {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    let cases: Vec<u64> = match env("DOFRAY_BVH_CASE") {
        Some(c) => vec![c],
        None => (0..env("DOFRAY_BVH_CASES").unwrap_or(256)).collect(),
    };
    for case in cases {
        let mut g = Lcg(0x9E37_79B9_7F4A_7C15 ^ case.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let n = 1 + (g.f() * 119.0) as usize;
        let prims: Vec<TestPrim> = (0..n).map(|_| g.prim()).collect();
        let rays: Vec<(Vec3, Vec3, f32)> = (0..64)
            .map(|_| (g.v3(15.0, false), g.v3(1.0, false), 1.0 + 39.0 * g.f()))
            .collect();
        check_bvh_against_brute_force(case, &prims, &rays);
    }
}

/// A case proptest once shrank to: one triangle in the plane z = 0 and
/// a ray along +z from below it, among rays of zero direction (skipped).
#[test]
fn bvh_regression_axis_ray_under_a_flat_triangle() {
    let prims = [TestPrim::Tri([
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(1.0, 1.1269493, 0.0),
        Vec3::new(4.0, 1.0, 0.0),
    ])];
    let rays = [
        (Vec3::ZERO, Vec3::ZERO, 1.0),
        (
            Vec3::new(4.01261, 1.3825363, -12.383851),
            Vec3::new(0.0, 0.0, 0.848553),
            1.0,
        ),
        (
            Vec3::ZERO,
            Vec3::new(0.17957997, -0.9864919, -0.21038626),
            31.537872,
        ),
        (
            Vec3::new(11.630634, 12.88502, 10.878735),
            Vec3::new(-0.97076154, -0.35413283, -0.24582694),
            27.11309,
        ),
        (
            Vec3::new(3.734866, 12.210534, -1.0469875),
            Vec3::new(0.244225, 0.5502075, -0.58468217),
            38.575783,
        ),
    ];
    check_bvh_against_brute_force(0, &prims, &rays);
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

/// The wide BVH against brute force on adversarial meshes: degenerate
/// (zero-area and sliver) triangles, every triangle in one plane (rays
/// in and across it), huge and tiny triangles mixed, and many copies of
/// one triangle (no split separates them). Closest hit: the same `t`
/// within 1e-5 relative (overlapping coplanar triangles give computed
/// distances a few ulps apart, and a box whose computed entry lies past
/// the closest computed hit is skipped), hit or miss alike; any hit:
/// agrees with brute force exactly.
#[test]
fn bvh_matches_brute_force_on_adversarial_meshes() {
    let mut g = Lcg(17);
    let rv = |g: &mut Lcg, s: f32| Vec3::new(g.f() - 0.5, g.f() - 0.5, g.f() - 0.5) * s;
    let mut meshes: Vec<(&str, Mesh)> = Vec::new();
    // Degenerate: zero-area (repeated vertex, collinear) and slivers.
    let mut m = Mesh::default();
    for i in 0..3000 {
        let a = rv(&mut g, 10.0);
        let b = a + rv(&mut g, 1.0);
        let c = match i % 3 {
            0 => a,                          // repeated vertex
            1 => a + (b - a) * 2.0,          // collinear
            _ => b + rv(&mut g, 1.0) * 1e-4, // sliver
        };
        let k = m.positions.len() as u32;
        m.positions.extend([a, b, c]);
        m.indices.push([k, k + 1, k + 2]);
    }
    meshes.push(("degenerate", m));
    // All in the plane z = 0.5.
    let mut m = Mesh::default();
    for _ in 0..3000 {
        let k = m.positions.len() as u32;
        for _ in 0..3 {
            let p = rv(&mut g, 10.0);
            m.positions.push(Vec3::new(p.x, p.y, 0.5));
        }
        m.indices.push([k, k + 1, k + 2]);
    }
    meshes.push(("one plane", m));
    // Huge and tiny mixed.
    let mut m = Mesh::default();
    for i in 0..3000 {
        let s = if i % 50 == 0 { 1e4 } else { 1e-3 };
        let a = rv(&mut g, 10.0);
        let k = m.positions.len() as u32;
        m.positions
            .extend([a, a + rv(&mut g, s), a + rv(&mut g, s)]);
        m.indices.push([k, k + 1, k + 2]);
    }
    meshes.push(("huge and tiny", m));
    // 100 000 copies of one triangle (shared vertices).
    let mut m = tri_mesh([
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.2),
        Vec3::new(0.0, 1.0, -0.1),
    ]);
    m.indices = vec![[0, 1, 2]; 100_000];
    meshes.push(("copies", m));
    for (name, mesh) in &meshes {
        let mut b = PrimitivesBuilder::new();
        b.add_mesh(mesh, &Transform::IDENTITY, 0);
        let s = b.build();
        let plane = *name == "one plane";
        let n = if *name == "copies" { 60 } else { 400 };
        for i in 0..n {
            let o = rv(&mut g, 30.0);
            let d = if plane && i % 4 == 0 {
                // In the plane itself, and grazing it.
                let d = rv(&mut g, 1.0);
                Vec3::new(d.x, d.y, if i % 8 == 0 { 0.0 } else { 1e-6 })
            } else if i % 2 == 0 {
                // Toward the mesh.
                rv(&mut g, 4.0) - o
            } else {
                g.dir()
            };
            if d.length_squared() < 1e-12 {
                continue;
            }
            let o = if plane && i % 8 == 0 {
                Vec3::new(o.x, o.y, 0.5)
            } else {
                o
            };
            let ray = Ray::new(o, d);
            for t_max in [f32::INFINITY, 20.0] {
                let a = s.intersect(&ray, t_max);
                let bf = s.intersect_brute_force(&ray, t_max);
                match (&a, &bf) {
                    (None, None) => {}
                    (Some(a), Some(b)) => assert!(
                        (a.t - b.t).abs() <= 1e-5 * a.t.max(1.0),
                        "{name}: ray {i}: {} vs {}",
                        a.t,
                        b.t
                    ),
                    _ => panic!(
                        "{name}: ray {i}: bvh {:?} brute {:?}",
                        a.map(|h| h.t),
                        bf.map(|h| h.t)
                    ),
                }
                assert_eq!(s.occluded(&ray, t_max), bf.is_some(), "{name}: ray {i}");
            }
        }
    }
}

/// `world_triangles` and `world_quads` hand out the traced geometry: world
/// positions after the shape's transform, every triangle once with the
/// winding of `ng`, the quads' corners in order around them.
#[test]
fn world_geometry_is_the_traced_geometry() {
    let mut b = PrimitivesBuilder::new();
    let m = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.5)],
        indices: vec![[0, 1, 2], [1, 3, 2]],
        ..Default::default()
    };
    b.add_mesh(&m, &Transform::IDENTITY, 0);
    let t =
        Transform::from_srt(Vec3::splat(2.0), Vec3::new(0.0, 30.0, 0.0), Vec3::Z * 5.0).unwrap();
    b.add_mesh(&m, &t, 1);
    b.add_quad(
        Vec3::new(-1.0, -1.0, -3.0),
        Vec3::X * 4.0,
        Vec3::Y * 2.0,
        &Transform::IDENTITY,
        2,
    );
    let prims = b.build();
    let (pos, tris) = prims.world_triangles();
    assert_eq!(tris.len(), 4);
    assert_eq!(prims.stats().triangles, 4);
    // The second mesh's vertices are the transformed ones.
    for p in &m.positions {
        let w = t.point(*p);
        assert!(pos.iter().any(|q| (*q - w).length() < 1e-5), "{w} missing");
    }
    for tri in tris {
        let [a, b, c] = tri.map(|i| pos[i as usize]);
        let n = (b - a).cross(c - a).normalize();
        let centroid = (a + b + c) / 3.0;
        let o = centroid + n * 0.25;
        let h = prims.intersect(&Ray::new(o, -n), f32::INFINITY).unwrap();
        assert!((h.t - 0.25).abs() < 1e-4, "t = {}", h.t);
        assert!((h.ng - n).length() < 1e-5, "ng {} vs {n}", h.ng);
    }
    let quads: Vec<[Vec3; 4]> = prims.world_quads().collect();
    assert_eq!(
        quads,
        vec![[
            Vec3::new(-1.0, -1.0, -3.0),
            Vec3::new(3.0, -1.0, -3.0),
            Vec3::new(3.0, 1.0, -3.0),
            Vec3::new(-1.0, 1.0, -3.0)
        ]]
    );
    let h = prims
        .intersect(&Ray::new(Vec3::new(1.0, 0.0, -4.0), Vec3::Z), f32::INFINITY)
        .unwrap();
    assert_eq!(h.shape, 2);
    assert!((h.t - 1.0).abs() < 1e-6);
}

/// A leaf block's vertex lanes for `tris` (lanes past `tris.len()` NaN,
/// as [`leaf::LeafBlock`] leaves them).
fn soa(tris: &[[Vec3; 3]]) -> [Vec4; 9] {
    let mut p = [Vec4::NAN; 9];
    for (j, t) in tris.iter().enumerate() {
        for v in 0..3 {
            for k in 0..3 {
                p[3 * v + k][j] = t[v][k];
            }
        }
    }
    p
}

/// The 4-wide triangle test against the scalar one, lane by lane, bit for
/// bit (`t`, `b1`, `b2` as bits, hit or miss), for 1–4 filled lanes and
/// every lane mask: random triangles and rays, grid triangles hit by axis
/// rays from grid points (edge functions exactly zero: the double
/// precision fallback), zero-area triangles (collinear or repeated
/// vertices) and finite `t_max`. Lanes outside the mask never hit.
#[test]
fn intersect4_agrees_bit_for_bit_with_the_scalar_test() {
    let mut g = Lcg(0x5EED_0004);
    let (mut hits, mut fallbacks, mut checked) = (0usize, 0usize, 0usize);
    for case in 0..20_000 {
        let grid = case % 2 == 1;
        let n = 1 + case % 4;
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| {
                let a = g.v3(4.0, grid);
                let (b, c) = (a + g.v3(3.0, grid), a + g.v3(3.0, grid));
                match (g.f() * 10.0) as u32 {
                    0 => [a, b, a + (b - a) * 0.5], // collinear
                    1 => [a, a, c],                 // repeated vertex
                    _ => [a, b, c],
                }
            })
            .collect();
        // Aimed at a point of one of the triangles (a vertex of it for a
        // grid case half the time), from a random point, or along an axis
        // from a grid point (edge functions exactly zero).
        let [p0, p1, p2] = tris[(g.f() * n as f32) as usize % n];
        let (b1, b2) = (g.f(), g.f());
        let aim = if grid && g.f() < 0.5 {
            p1
        } else {
            p0 + (p1 - p0) * b1 * 0.7 + (p2 - p0) * b2 * 0.3
        };
        let (o, d) = if grid && g.f() < 0.5 {
            let k = (g.f() * 3.0) as usize % 3;
            let mut d = Vec3::ZERO;
            d[k] = if g.f() < 0.5 { -1.0 } else { 1.0 };
            (aim.round() - d * (1.0 + (g.f() * 5.0).round()), d)
        } else if g.f() < 0.2 {
            (g.v3(6.0, grid), g.dir())
        } else {
            let o = g.v3(6.0, grid);
            (o, (aim - o).normalize_or(Vec3::X))
        };
        let t_max = if g.f() < 0.5 {
            f32::INFINITY
        } else {
            1.0 + 9.0 * g.f()
        };
        let ray = Ray::new(o, d);
        let tr = TriRay::new(&ray);
        let p = soa(&tris);
        // All filled lanes, then a random subset of them.
        let full = (1u32 << n) - 1;
        for lanes in [full, full & (g.f() * 16.0) as u32] {
            let h = triangle::intersect4(&tr, &p, lanes, t_max);
            assert_eq!(
                h.mask & !lanes,
                0,
                "case {case}: lanes outside {lanes:b} report hits"
            );
            for (j, [p0, p1, p2]) in tris.iter().enumerate() {
                let want = (lanes >> j & 1 == 1)
                    .then(|| triangle::intersect(&tr, *p0, *p1, *p2, t_max))
                    .flatten();
                let got = (h.mask >> j & 1 == 1).then(|| (h.t[j], h.b1[j], h.b2[j]));
                let bits =
                    |x: Option<(f32, f32, f32)>| x.map(|(a, b, c)| [a, b, c].map(f32::to_bits));
                assert_eq!(
                    bits(got),
                    bits(want),
                    "case {case} lane {j} of {n} (lanes {lanes:b}): {tris:?} {ray:?}"
                );
                hits += want.is_some() as usize;
                checked += 1;
                let (a, b, c) = (*p0 - o, *p1 - o, *p2 - o);
                fallbacks += (a.cross(b).dot(d) == 0.0 || b.cross(c).dot(d) == 0.0) as usize;
            }
        }
    }
    // The cases must exercise both hits and the exact-zero edge cases.
    assert!(hits > checked / 20, "{hits} hits of {checked}");
    assert!(
        fallbacks > checked / 50,
        "{fallbacks} zero edges of {checked}"
    );
}

/// The leaf blocks of random scenes: every primitive of the tree in
/// exactly one slot; a triangle's lane holds exactly the floats of its
/// vertices and every other lane NaN; padding only after a leaf's last
/// primitive, in its last block; and every leaf starts at a block.
#[test]
fn leaf_blocks_hold_each_primitive_once_with_its_vertices() {
    let mut g = Lcg(0x1EAF_0004);
    for case in 0..64 {
        let n = 1 + (g.f() * 200.0) as usize;
        let prims: Vec<TestPrim> = (0..n).map(|_| g.prim()).collect();
        let s = scene(&prims);
        let mut seen = std::collections::HashSet::new();
        for (bi, b) in s.leaves.iter().enumerate() {
            let mut padded = false;
            for (j, &r) in b.refs.iter().enumerate() {
                if r == PrimRef::PAD {
                    padded = true;
                    assert!(b.p.iter().all(|v| v[j].is_nan()), "case {case} block {bi}");
                    continue;
                }
                assert!(!padded, "case {case} block {bi}: a primitive after padding");
                assert!(seen.insert(r.0), "case {case}: {r:?} twice");
                if r.is_triangle() {
                    let (p0, p1, p2) = s.d.tri_vertices(r.index() as usize);
                    let bits = |v: [Vec3; 3]| v.map(|p| p.to_array().map(f32::to_bits));
                    assert_eq!(bits(b.vertices(j)), bits([p0, p1, p2]), "case {case}");
                } else {
                    // NaN but in `p[1]`, which marks a used lane (+0).
                    assert_eq!(b.p[1][j].to_bits(), 0, "case {case} block {bi}");
                    let mut nan = b.p.iter().enumerate().filter(|(i, _)| *i != 1);
                    assert!(nan.all(|(_, v)| v[j].is_nan()), "case {case} block {bi}");
                }
            }
            // The lane masks read from the vertices are the references'.
            let mask = |f: &dyn Fn(PrimRef) -> bool| {
                (0..4).fold(0u32, |m, j| m | (f(b.refs[j]) as u32) << j)
            };
            let tri = mask(&|r| r.is_triangle());
            let other = mask(&|r| !r.is_triangle() && r != PrimRef::PAD);
            assert_eq!(b.lanes(), (tri, other), "case {case} block {bi}");
        }
        let st = s.stats();
        assert_eq!(
            seen.len(),
            st.triangles + st.spheres + st.quads,
            "case {case}"
        );
        // Every leaf link starts at a block and its blocks hold its
        // primitives, padding after.
        for (first, count) in s.bvh.leaf_links() {
            let (first, count) = (first as usize, count as usize);
            assert_eq!(first % bvh::LEAF_BLOCK, 0, "case {case}");
            let (_, blocks) = s.leaf_blocks(first, count);
            let filled = blocks
                .iter()
                .flat_map(|b| b.refs)
                .filter(|r| *r != PrimRef::PAD);
            assert_eq!(filled.count(), count, "case {case}");
        }
    }
}

#[test]
fn a_kind_holds_at_most_two_to_the_thirty_primitives() {
    assert_eq!(MAX_PRIMS_PER_KIND, 1 << 30);
    assert!(fits(0, MAX_PRIMS_PER_KIND));
    assert!(fits(MAX_PRIMS_PER_KIND - 1, 1));
    assert!(!fits(MAX_PRIMS_PER_KIND, 1));
    assert!(!fits(1, MAX_PRIMS_PER_KIND));
    assert!(!fits(usize::MAX, 1));
    // Every index the check lets in has a reference.
    assert!(PrimKind::fits(MAX_PRIMS_PER_KIND - 1));
    assert!(!PrimKind::fits(MAX_PRIMS_PER_KIND));
}
