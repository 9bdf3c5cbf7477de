use super::*;

/// A small deterministic generator (xorshift) for test data.
struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn v(&mut self, s: f32) -> Vec3 {
        Vec3::new(self.f() - 0.5, self.f() - 0.5, self.f() - 0.5) * s
    }
    fn dir(&mut self) -> Vec3 {
        loop {
            let v = self.v(2.0);
            if v.length_squared() > 1e-3 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

/// A one-sided flat emitter: a small square patch at `c` facing `n`.
fn patch(c: Vec3, n: Vec3, phi: f32) -> LightBounds {
    let h = Vec3::splat(0.05);
    LightBounds {
        bounds: Aabb::from_points(c - h, c + h),
        phi,
        w: n,
        cos_theta_o: 1.0,
        cos_theta_e: 0.0,
        two_sided: false,
    }
}

fn point(c: Vec3, phi: f32) -> LightBounds {
    LightBounds {
        bounds: Aabb::from_points(c, c),
        phi,
        w: Vec3::Z,
        cos_theta_o: -1.0,
        cos_theta_e: 0.0,
        two_sided: false,
    }
}

/// Patches and points scattered in a 10-unit box with random powers.
fn scattered(n: usize, seed: u64) -> Vec<LightBounds> {
    let mut r = Rng(seed);
    (0..n)
        .map(|i| {
            let c = r.v(10.0);
            let phi = 0.1 + 10.0 * r.f();
            if i % 3 == 0 {
                point(c, phi)
            } else {
                patch(c, r.dir(), phi)
            }
        })
        .collect()
}

/// The probabilities of all units at a point sum to the probability that
/// `sample` picks one (at most 1: a node whose bound reaches the point
/// can have children whose tighter bounds do not, and then nothing is
/// picked, as in pbrt-v4), and `pmf` gives bit for bit what `sample`
/// returns.
#[test]
fn pmf_sums_to_the_pick_rate_and_matches_sample() {
    let mut full = 0;
    for n in [1, 2, 3, 17, 300] {
        let units = scattered(n, 7 + n as u64);
        let tree = LightTree::build(&units);
        assert_eq!(tree.len(), n);
        let mut r = Rng(99);
        for _ in 0..50 {
            let p = r.v(14.0);
            let nrm = r.dir();
            let total: f64 = (0..n as u32).map(|k| tree.pmf(p, nrm, k) as f64).sum();
            assert!(total <= 1.0 + 1e-4, "n = {n}: Σ pmf = {total}");
            full += usize::from((total - 1.0).abs() < 1e-4);
            let m = 2000;
            let mut picked = 0;
            for j in 0..m {
                let u = (j as f32 + 0.5) / m as f32;
                if let Some((k, pmf)) = tree.sample(p, nrm, u) {
                    assert_eq!(pmf.to_bits(), tree.pmf(p, nrm, k).to_bits(), "n = {n}");
                    assert!(pmf > 0.0);
                    picked += 1;
                }
            }
            let rate = picked as f64 / m as f64;
            assert!(
                (rate - total).abs() < 2e-3,
                "n = {n}: picked {rate}, Σ pmf {total}"
            );
        }
    }
    // Most points are reached by some light, with nothing lost.
    assert!(full > 150, "{full} of 250 points with Σ pmf = 1");
}

/// Sampling frequencies follow `pmf`: a chi-square test over 64 units
/// with 2¹⁶ stratified draws at one point (stated tolerance: the
/// statistic below 3× its degrees of freedom; the draws are stratified,
/// so the true statistic is far below that).
#[test]
fn sample_frequencies_follow_pmf() {
    let units = scattered(64, 3);
    let tree = LightTree::build(&units);
    let (p, nrm) = (Vec3::new(0.5, -0.2, 0.1), Vec3::new(0.0, 1.0, 0.0));
    let draws = 1 << 16;
    let mut count = vec![0u32; 64];
    for j in 0..draws {
        let u = (j as f32 + 0.5) / draws as f32;
        if let Some((k, _)) = tree.sample(p, nrm, u) {
            count[k as usize] += 1;
        }
    }
    let mut chi2 = 0.0;
    let mut dof = 0;
    for (k, &c) in count.iter().enumerate() {
        let expect = tree.pmf(p, nrm, k as u32) as f64 * draws as f64;
        if expect > 5.0 {
            chi2 += (c as f64 - expect).powi(2) / expect;
            dof += 1;
        } else {
            assert!(
                c as f64 <= expect + 10.0,
                "unit {k}: {c} draws, {expect} expected"
            );
        }
    }
    assert!(dof > 10, "too few units reachable: {dof}");
    assert!(chi2 < 3.0 * dof as f64, "χ² = {chi2} over {dof} units");
}

/// The bounds never under-estimate reach: a one-sided patch has
/// importance 0 behind its plane only (pmf 0 there, so NEE never picks a
/// light that cannot reach the point), and a point light everywhere.
#[test]
fn importance_is_zero_only_where_nothing_arrives() {
    let up = patch(Vec3::ZERO, Vec3::Y, 1.0);
    assert!(up.importance(Vec3::new(0.3, 1.0, 0.2), Vec3::ZERO) > 0.0);
    // Just above the plane at a grazing angle still counts (the box
    // spreads the cone).
    assert!(up.importance(Vec3::new(3.0, 0.01, 0.0), Vec3::ZERO) > 0.0);
    assert_eq!(up.importance(Vec3::new(0.3, -1.0, 0.2), Vec3::ZERO), 0.0);
    let pt = point(Vec3::ZERO, 1.0);
    for p in [Vec3::X, -Vec3::Y, Vec3::new(0.0, 0.0, -5.0)] {
        assert!(pt.importance(p, Vec3::ZERO) > 0.0);
    }
    // Closer is more important; with a receiver normal facing away from
    // the light's box entirely, the cosine bound is 0.
    assert!(pt.importance(Vec3::X, Vec3::ZERO) > pt.importance(4.0 * Vec3::X, Vec3::ZERO));
    assert_eq!(pt.importance(4.0 * Vec3::X, Vec3::Y), 0.0);
}

/// A node's bounds hold its children: the cone of two opposite patches
/// is the sphere, of two close normals a cone holding both.
#[test]
fn cone_union_holds_both() {
    let a = Cone {
        w: Vec3::Y,
        cos_theta: 1.0,
    };
    let b = Cone {
        w: -Vec3::Y,
        cos_theta: 1.0,
    };
    assert_eq!(Cone::union(a, b).cos_theta, -1.0);
    let mut r = Rng(5);
    for _ in 0..200 {
        let a = Cone {
            w: r.dir(),
            cos_theta: 2.0 * r.f() - 1.0,
        };
        let b = Cone {
            w: r.dir(),
            cos_theta: 2.0 * r.f() - 1.0,
        };
        let c = Cone::union(a, b);
        for x in [a, b] {
            // The union's angle covers the angle to x's axis plus x's own.
            let need = angle_between(c.w, x.w) + x.cos_theta.clamp(-1.0, 1.0).acos();
            let have = c.cos_theta.clamp(-1.0, 1.0).acos();
            assert!(have >= need.min(PI) - 1e-3, "{have} < {need}");
        }
    }
}

/// Degenerate units: zero, negative and NaN power and empty or NaN
/// boxes are left out (pmf 0, never sampled); a tree of none samples
/// nothing; many units in one place build (middle splits) within the
/// trails' 64 levels.
#[test]
fn degenerate_units_are_left_out() {
    let mut units = scattered(10, 11);
    units[2].phi = 0.0;
    units[4].phi = f32::NAN;
    units[5].phi = -1.0;
    units[6].bounds = Aabb::EMPTY;
    units[7].bounds.min.x = f32::NAN;
    let tree = LightTree::build(&units);
    assert_eq!(tree.len(), 5);
    let p = Vec3::new(0.1, 0.2, 0.3);
    for k in [2, 4, 5, 6, 7] {
        assert_eq!(tree.pmf(p, Vec3::ZERO, k), 0.0);
    }
    for j in 0..100 {
        let (k, _) = tree.sample(p, Vec3::ZERO, j as f32 / 100.0).unwrap();
        assert!(![2, 4, 5, 6, 7].contains(&k));
    }
    assert!(LightTree::build(&[]).sample(p, Vec3::ZERO, 0.5).is_none());
    let same = vec![point(Vec3::ONE, 1.0); 5000];
    let tree = LightTree::build(&same);
    assert_eq!(tree.len(), 5000);
    let total: f32 = (0..5000).map(|k| tree.pmf(Vec3::ZERO, Vec3::ZERO, k)).sum();
    assert!((total - 1.0).abs() < 1e-3, "{total}");
}

/// A chain of lights of geometrically falling power (each half the last,
/// along a line) is the cost's worst case for balance: the tree still
/// fits its 64-bit trails, and every unit keeps a probability.
#[test]
fn unbalanced_powers_stay_within_the_trail_bits() {
    let units: Vec<LightBounds> = (0..200)
        .map(|i| point(Vec3::new(i as f32, 0.0, 0.0), 0.7f32.powi(i).max(1e-30)))
        .collect();
    let tree = LightTree::build(&units);
    assert_eq!(tree.len(), 200);
    let p = Vec3::new(-1.0, 1.0, 0.0);
    let total: f32 = (0..200).map(|k| tree.pmf(p, Vec3::ZERO, k)).sum();
    assert!((total - 1.0).abs() < 1e-4, "{total}");
}

/// Far clusters of aligned emitters (a sign's letters seen from across
/// the room) are where a walk stops and picks by power: there too `pmf`
/// matches `sample` bit for bit, the probabilities sum to the pick rate,
/// and within a cluster the picks follow the units' powers.
#[test]
fn clusters_pick_by_power_consistently() {
    let mut r = Rng(21);
    let mut units = Vec::new();
    for c in 0..6 {
        let centre = Vec3::new(c as f32 * 3.0, 0.0, -30.0);
        for _ in 0..40 {
            units.push(patch(centre + r.v(0.8), Vec3::Z, 0.5 + r.f()));
        }
    }
    let tree = LightTree::build(&units);
    let p = Vec3::new(1.0, 0.5, 0.0);
    assert!(
        tree.nodes.iter().any(|nd| !nd.leaf && nd.stops(p)),
        "no cluster stops"
    );
    let total: f64 = (0..units.len() as u32)
        .map(|k| tree.pmf(p, Vec3::ZERO, k) as f64)
        .sum();
    assert!((total - 1.0).abs() < 1e-4, "Σ pmf = {total}");
    let m = 1 << 16;
    let mut count = vec![0u32; units.len()];
    for j in 0..m {
        let u = (j as f32 + 0.5) / m as f32;
        let (k, pmf) = tree.sample(p, Vec3::ZERO, u).unwrap();
        assert_eq!(pmf.to_bits(), tree.pmf(p, Vec3::ZERO, k).to_bits());
        count[k as usize] += 1;
    }
    for (k, &c) in count.iter().enumerate() {
        let expect = tree.pmf(p, Vec3::ZERO, k as u32) as f64 * m as f64;
        assert!(
            (c as f64 - expect).abs() <= 2.0 + 0.02 * expect,
            "unit {k}: {c} picks, {expect} expected"
        );
    }
}
