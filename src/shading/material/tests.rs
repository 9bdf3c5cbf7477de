//! Tests of the BSDFs: known values, and the statistical checks every
//! BSDF passes (sampling density against `eval`, χ², reciprocity, energy).

use super::*;

#[test]
fn fresnel_known_values() {
    // Normal incidence: ((n−1)/(n+1))² = 0.04 for n = 1.5.
    assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
    // Grazing: 1.
    assert!((fresnel_dielectric(0.0, 1.5) - 1.0).abs() < 1e-6);
    // Total internal reflection from inside glass beyond the critical
    // angle (sin θc = 1/1.5).
    assert_eq!(fresnel_dielectric(0.5, 1.0 / 1.5), 1.0);
}

#[test]
fn lambert_sample_weight_is_albedo_and_consistent_with_eval() {
    let b = Bsdf::Lambert {
        albedo: Vec3::new(0.2, 0.5, 0.8),
    };
    let wo = Vec3::new(0.3, 0.1, 0.9).normalize();
    for i in 0..50 {
        let u = Vec2::new((i as f32 + 0.5) / 50.0, ((i * 7) % 50) as f32 / 50.0 + 0.01);
        let s = b.sample(wo, 0.5, u).unwrap();
        let (f, pdf) = b.eval(wo, s.wi);
        assert!((pdf - s.pdf).abs() < 1e-4);
        assert!((f * s.wi.z.abs() / pdf - s.weight).length() < 1e-4);
    }
}

#[test]
fn glass_refraction_obeys_snell() {
    let b = Bsdf::Glass { eta: 1.5 };
    let wo = Vec3::new(0.5, 0.0, 0.75f32.sqrt());
    // u1 = 0.99 > Fresnel: refract.
    let s = b.sample(wo, 0.99, Vec2::ZERO).unwrap();
    assert!(s.wi.z < 0.0);
    let sin_o = 0.5;
    let sin_t = (s.wi.x * s.wi.x + s.wi.y * s.wi.y).sqrt();
    assert!((sin_o - 1.5 * sin_t).abs() < 1e-5);
}

// ---------------------------------------------------------------------------
// The statistical checks of every non-delta BSDF.
// ---------------------------------------------------------------------------

use std::sync::OnceLock;

/// A small deterministic generator (SplitMix64) for the tests.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
    fn u2(&mut self) -> Vec2 {
        Vec2::new(self.next(), self.next())
    }
}

fn table_15() -> &'static AlbedoTable {
    static T: OnceLock<AlbedoTable> = OnceLock::new();
    T.get_or_init(|| AlbedoTable::new(1.5))
}

fn gold(roughness: f32) -> Bsdf<'static> {
    let (_, eta, k) = rough_conductor::PRESETS[0];
    Bsdf::RoughConductor(RoughConductor {
        ggx: Ggx::from_roughness(roughness),
        eta: Vec3::from(eta),
        k: Vec3::from(k),
    })
}

fn frosted(roughness: f32, thin: bool) -> Bsdf<'static> {
    Bsdf::RoughDielectric(RoughDielectric {
        ggx: Ggx::from_roughness(roughness),
        eta: 1.5,
        thin,
    })
}

fn plastic_bsdf(albedo: Vec3, roughness: f32) -> Bsdf<'static> {
    Bsdf::Plastic(Plastic {
        albedo,
        roughness,
        ggx: plastic::coat_ggx(roughness),
        table: table_15(),
    })
}

fn principled_bsdf(base: Vec3, metallic: f32, roughness: f32, transmission: f32) -> Bsdf<'static> {
    Bsdf::Principled(PrincipledBsdf {
        base,
        metallic,
        transmission,
        roughness,
        ggx: plastic::coat_ggx(roughness),
        thin: false,
        table: table_15(),
    })
}

/// Every non-delta BSDF the checks run over, with a name, at perceptual
/// roughnesses `rs`.
fn cases_at(rs: &[f32]) -> Vec<(String, Bsdf<'static>)> {
    let mut v = Vec::new();
    for &r in rs {
        v.push((format!("gold r={r}"), gold(r)));
        v.push((
            format!("rough mirror r={r}"),
            Bsdf::RoughMirror(super::RoughMirror {
                ggx: Ggx::from_roughness(r),
                reflectance: Vec3::new(0.9, 0.7, 0.4),
            }),
        ));
        v.push((format!("dielectric r={r}"), frosted(r, false)));
        v.push((format!("thin r={r}"), frosted(r, true)));
        v.push((
            format!("plastic r={r}"),
            plastic_bsdf(Vec3::new(0.8, 0.5, 0.2), r),
        ));
        v.push((
            format!("principled r={r}"),
            principled_bsdf(Vec3::new(0.9, 0.6, 0.3), 0.4, r, 0.3),
        ));
    }
    v.push((
        "lambert".into(),
        Bsdf::Lambert {
            albedo: Vec3::splat(0.7),
        },
    ));
    v
}

fn cases() -> Vec<(String, Bsdf<'static>)> {
    cases_at(&[0.05, 0.2, 0.5, 0.9])
}

fn dir(theta_deg: f32, phi_deg: f32) -> Vec3 {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
}

/// `sample`'s pdf equals `pdf()` (eval's density) at the sampled
/// direction, and its weight is `f·|cos θi|/pdf`, for each BSDF and
/// several `wo` on both sides.
#[test]
fn sample_pdf_and_weight_agree_with_eval() {
    let mut rng = Rng(7);
    for (name, b) in cases() {
        for wo in [
            dir(10.0, 0.0),
            dir(55.0, 40.0),
            dir(80.0, 200.0),
            -dir(30.0, 10.0),
        ] {
            for _ in 0..300 {
                let Some(s) = b.sample(wo, rng.next(), rng.u2()) else {
                    continue;
                };
                assert!(!s.specular, "{name}");
                let (f, pdf) = b.eval(wo, s.wi);
                assert!(
                    (pdf - s.pdf).abs() <= 1e-3 * pdf.max(1e-3),
                    "{name} wo {wo}: sample pdf {} eval pdf {pdf}",
                    s.pdf
                );
                let w = f * s.wi.z.abs() / pdf;
                assert!(
                    (w - s.weight).abs().max_element() <= 1e-3 * w.max_element().max(1.0),
                    "{name} wo {wo}: weight {} vs f·cos/pdf {w}",
                    s.weight
                );
            }
        }
    }
}

/// Regularized upper incomplete gamma Q(a, x), for the χ² p-value
/// (series for x < a + 1, continued fraction otherwise; Numerical
/// Recipes §6.2).
fn gamma_q(a: f64, x: f64) -> f64 {
    fn ln_gamma(x: f64) -> f64 {
        // Lanczos (g = 7, n = 9).
        const C: [f64; 9] = [
            0.999_999_999_999_809_9,
            676.520_368_121_885_1,
            -1_259.139_216_722_402_8,
            771.323_428_777_653_1,
            -176.615_029_162_140_6,
            12.507_343_278_686_905,
            -0.138_571_095_265_720_12,
            9.984_369_578_019_572e-6,
            1.505_632_735_149_311_6e-7,
        ];
        let x = x - 1.0;
        let mut a = C[0];
        let t = x + 7.5;
        for (i, c) in C.iter().enumerate().skip(1) {
            a += c / (x + i as f64);
        }
        0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
    }
    if x <= 0.0 {
        return 1.0;
    }
    let gln = ln_gamma(a);
    if x < a + 1.0 {
        let (mut ap, mut sum) = (a, 1.0 / a);
        let mut del = sum;
        for _ in 0..1000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-14 {
                break;
            }
        }
        1.0 - sum * (-x + a * x.ln() - gln).exp()
    } else {
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / 1e-300;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < 1e-300 {
                d = 1e-300;
            }
            c = b + an / c;
            if c.abs() < 1e-300 {
                c = 1e-300;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-14 {
                break;
            }
        }
        (-x + a * x.ln() - gln).exp() * h
    }
}

/// Pearson's χ² test of `sample` against `pdf()` over the whole sphere
/// (as pbrt-v3's `bsdftest` and Mitsuba's `ChiSquare`): the sphere is cut
/// into 20 (cos θ) × 40 (φ) cells of equal solid angle, the expected count
/// of each cell is `N ∫ pdf dω` by an 8×8 midpoint rule inside it (64×64 in
/// the cells of the lobe's peak, expected count over 20), cells
/// with expected counts below 5 are pooled, and the test fails at
/// p < 1e-4 (per case: 16 BSDFs × 3 `wo`, so a false alarm rate near 0.5%).
/// Samples the BSDF declines (`None`) count as the missing mass, which
/// `∫ pdf` over the sphere (≤ 1) leaves.
#[test]
fn chi2_sample_matches_pdf() {
    let (nt, np, n) = (20usize, 40usize, 200_000usize);
    let mut rng = Rng(11);
    for (name, b) in cases_at(&[0.2, 0.5, 0.9]) {
        for wo in [dir(20.0, 30.0), dir(70.0, 120.0), -dir(45.0, 300.0)] {
            let cell = |w: Vec3| {
                let i = (((1.0 - w.z) * 0.5 * nt as f32) as usize).min(nt - 1);
                let phi = w.y.atan2(w.x).rem_euclid(std::f32::consts::TAU);
                let j = ((phi / std::f32::consts::TAU * np as f32) as usize).min(np - 1);
                i * np + j
            };
            let mut observed = vec![0.0f64; nt * np];
            for _ in 0..n {
                if let Some(s) = b.sample(wo, rng.next(), rng.u2()) {
                    let wi = s.wi.normalize();
                    observed[cell(wi)] += 1.0;
                }
            }
            let cell_sa = 4.0 * std::f64::consts::PI / (nt * np) as f64;
            let mut expected = vec![0.0f64; nt * np];
            // ∫ pdf over cell (i, j) by a k×k midpoint rule.
            let integrate = |i: usize, j: usize, k: usize| {
                let mut s = 0.0f64;
                for a in 0..k {
                    for c in 0..k {
                        let z = 1.0 - 2.0 * (i as f64 + (a as f64 + 0.5) / k as f64) / nt as f64;
                        let phi = std::f64::consts::TAU * (j as f64 + (c as f64 + 0.5) / k as f64)
                            / np as f64;
                        let r = (1.0 - z * z).max(0.0).sqrt();
                        let wi =
                            Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                        s += b.eval(wo, wi).1 as f64;
                    }
                }
                s / (k * k) as f64 * cell_sa * n as f64
            };
            for i in 0..nt {
                for j in 0..np {
                    let e = integrate(i, j, 8);
                    // Cells that hold a peak: a finer rule.
                    expected[i * np + j] = if e > 20.0 { integrate(i, j, 64) } else { e };
                }
            }
            // Pool the small cells (and the declined samples) into one.
            let (mut chi2, mut dof) = (0.0f64, 0i64);
            let (mut pool_o, mut pool_e) = (0.0f64, 0.0f64);
            let total_e: f64 = expected.iter().sum();
            let total_o: f64 = observed.iter().sum();
            pool_o += n as f64 - total_o;
            pool_e += (n as f64 - total_e).max(0.0);
            for (o, e) in observed.iter().zip(&expected) {
                if *e < 5.0 {
                    pool_o += o;
                    pool_e += e;
                } else {
                    chi2 += (o - e) * (o - e) / e;
                    dof += 1;
                }
            }
            if pool_e >= 5.0 {
                chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
                dof += 1;
            } else {
                assert!(
                    pool_o < 20.0 + 10.0 * pool_e,
                    "{name} wo {wo}: {pool_o} samples where pdf() puts {pool_e}"
                );
            }
            let p = gamma_q((dof - 1) as f64 / 2.0, chi2 / 2.0);
            assert!(
                p > 1e-4,
                "{name} wo {wo}: χ² = {chi2:.1}, {dof} cells, p = {p:.2e}"
            );
        }
    }
}

/// Directional albedo `∫ f |cos θi| dωi` of `b` at `wo` by Monte Carlo
/// over its own sampling (declined samples count 0): `(mean, std error)`.
fn albedo_mc(b: &Bsdf, wo: Vec3, n: usize, rng: &mut Rng) -> (Vec3, f32) {
    let (mut sum, mut sum2) = (Vec3::ZERO, 0.0f64);
    for _ in 0..n {
        if let Some(s) = b.sample(wo, rng.next(), rng.u2()) {
            sum += s.weight;
            let l = s.weight.max_element() as f64;
            sum2 += l * l;
        }
    }
    let mean = sum / n as f32;
    let m = mean.max_element() as f64;
    let var = (sum2 / n as f64 - m * m).max(0.0);
    (mean, (var / n as f64).sqrt() as f32)
}

/// `∫ f |cos θi| dωi` over the whole sphere by an independent midpoint
/// rule in (t, φ), `n × 4n` cells, in polar coordinates around the mirror
/// direction of `wo` (where the lobes peak) with `cos γ = 1 − 2t⁴`:
/// cells of a few 1e-3 rad near the pole resolve even a lobe of α = 0.01.
fn albedo_quadrature(b: &Bsdf, wo: Vec3, n: usize) -> Vec3 {
    let frame = Frame::from_normal(Vec3::new(-wo.x, -wo.y, wo.z).normalize());
    let mut sum = Vec3::ZERO;
    for i in 0..n {
        let (t0, t1) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
        let tm = 0.5 * (t0 + t1);
        let z = 1.0 - 2.0 * tm.powi(4);
        let dz = 2.0 * (t1.powi(4) - t0.powi(4));
        let r = (1.0 - z * z).max(0.0).sqrt();
        for j in 0..4 * n {
            let phi = std::f64::consts::TAU * (j as f64 + 0.5) / (4 * n) as f64;
            let local = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
            let wi = frame.to_world(local);
            let dw = (dz * std::f64::consts::TAU / (4 * n) as f64) as f32;
            sum += b.eval(wo, wi).0 * wi.z.abs() * dw;
        }
    }
    sum
}

/// A white conductor (F ≈ 1: k = 1000) in a uniform environment loses
/// exactly GGX's single-scattering energy: its albedo by sampling equals
/// an independent quadrature of `D G2 / (4 cos θo)` over the hemisphere
/// (within 3σ + 0.5%), stays below 1, falls with roughness (at 0°, 30°
/// and 60°; near grazing the height-correlated G2/G1 tends back to 1 as
/// Λ(wo) grows, so it need not be monotone in θo). At α = 1 and normal
/// incidence the albedo is analytic: D = 1/π, the visible normals are
/// cosine-distributed, only those within 45° reflect above the horizon,
/// and `E = ∫₀¹ c/(1 + c) dc = 1 − ln 2 ≈ 0.307` (c = cos 2θm); the
/// cosine-weighted mean loss `1 − E_avg` at α = 1 is about 0.6, the
/// "up to 60%" that Kulla & Conty 2017 ("Revisiting Physically Based
/// Shading at Imageworks") give for GGX at roughness 1.
#[test]
fn furnace_white_conductor_loses_the_single_scattering_energy() {
    let mut rng = Rng(5);
    let white = |r: f32| {
        Bsdf::RoughConductor(RoughConductor {
            ggx: Ggx::from_roughness(r),
            eta: Vec3::ONE,
            k: Vec3::splat(1000.0),
        })
    };
    let Bsdf::RoughConductor(c) = white(0.5) else {
        unreachable!()
    };
    assert!(c.fresnel(0.0).min_element() > 0.9999 && c.fresnel(1.0).min_element() > 0.9999);
    let mut e_avg_at_1 = 0.0;
    let mut prev = [f32::INFINITY; 5];
    for r in [0.1f32, 0.3, 0.5, 0.7, 1.0] {
        let b = white(r);
        for (k, deg) in [0.0f32, 30.0, 60.0, 80.0, 89.0].into_iter().enumerate() {
            let wo = dir(deg, 25.0);
            let (mc, se) = albedo_mc(&b, wo, 40_000, &mut rng);
            let q = albedo_quadrature(&b, wo, 200);
            assert!(
                (mc.x - q.x).abs() <= 3.0 * se + 5e-3 * q.x.max(0.1),
                "r {r} θo {deg}: sampled {} quadrature {}",
                mc.x,
                q.x
            );
            assert!(
                mc.x <= 1.0 + 3.0 * se && q.x <= 1.0 + 2e-3,
                "r {r} θo {deg}: {mc} {q}"
            );
            // Loss grows with roughness.
            if deg <= 60.0 {
                assert!(
                    q.x <= prev[k] + 2e-3,
                    "r {r} θo {deg}: {q} after {}",
                    prev[k]
                );
            }
            prev[k] = q.x;
        }
        if r == 1.0 {
            // E_avg = 2∫ E(μ) μ dμ by a midpoint rule over μ.
            let n = 32;
            for i in 0..n {
                let mu = (i as f32 + 0.5) / n as f32;
                let wo = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
                e_avg_at_1 += 2.0 * albedo_quadrature(&b, wo, 120).x * mu / n as f32;
            }
        }
    }
    let loss = 1.0 - e_avg_at_1;
    assert!((0.5..0.7).contains(&loss), "mean loss at α = 1: {loss}");
    let e1 = albedo_quadrature(&white(1.0), Vec3::Z, 200).x;
    assert!((e1 - (1.0 - 2f32.ln())).abs() < 2e-3, "E(1) at α = 1: {e1}");
    // A nearly smooth conductor keeps almost everything.
    let q = albedo_quadrature(&white(0.1), dir(30.0, 0.0), 400);
    assert!(q.x > 0.99, "{q}");
}

/// Plastic and principled never reflect more than they receive, for any
/// `wo` and roughness (3σ of the estimate plus 0.5% for the error of the
/// coating's albedo table, largest at grazing); with a white base and no
/// metal they keep
/// (almost) all of it: the coating's loss goes to the base.
#[test]
fn furnace_layered_materials_never_gain_energy() {
    let mut rng = Rng(9);
    for r in [0.0f32, 0.05, 0.3, 0.6, 1.0] {
        let cases = [
            ("white plastic", plastic_bsdf(Vec3::ONE, r), true),
            (
                "red plastic",
                plastic_bsdf(Vec3::new(0.9, 0.1, 0.1), r),
                false,
            ),
            (
                "white principled",
                principled_bsdf(Vec3::ONE, 0.0, r, 0.0),
                true,
            ),
            (
                "principled metal",
                principled_bsdf(Vec3::ONE, 1.0, r, 0.0),
                false,
            ),
            (
                "principled mix",
                principled_bsdf(Vec3::new(0.8, 0.7, 0.2), 0.5, r, 0.5),
                false,
            ),
            (
                "principled glass",
                principled_bsdf(Vec3::ONE, 0.0, r, 1.0),
                false,
            ),
        ];
        for (name, b, white) in cases {
            for deg in [0.0f32, 20.0, 45.0, 70.0, 85.0, 89.5] {
                let wo = dir(deg, 60.0);
                let (e, se) = albedo_mc(&b, wo, 20_000, &mut rng);
                assert!(
                    e.max_element() <= 1.0 + 3.0 * se + 5e-3,
                    "{name} r {r} θo {deg}: albedo {e} (σ {se})"
                );
                if white {
                    assert!(
                        e.min_element() >= 0.98 - 3.0 * se,
                        "{name} r {r} θo {deg}: albedo {e} (σ {se})"
                    );
                }
            }
        }
    }
}

/// Reciprocity: `f(wo, wi) = f(wi, wo)` for reflection, and
/// `f(wo, wi) η_i² = f(wi, wo) η_o²` for transmission in radiance
/// transport (η_i, η_o the iors on the sides of wi and wo), for random
/// pairs of directions.
#[test]
fn eval_is_reciprocal() {
    let mut rng = Rng(13);
    for (name, b) in cases() {
        for _ in 0..2000 {
            let wo = warp_sphere(rng.u2());
            let wi = warp_sphere(rng.u2());
            let (f1, _) = b.eval(wo, wi);
            let (f2, _) = b.eval(wi, wo);
            // iors: 1 outside (+z), 1.5 inside, for the refracting kinds.
            let refracting = matches!(
                b,
                Bsdf::RoughDielectric(RoughDielectric { thin: false, .. }) | Bsdf::Principled(_)
            );
            let n = |w: Vec3| if refracting && w.z < 0.0 { 1.5f32 } else { 1.0 };
            let (a, c) = (f1 * n(wi).powi(2), f2 * n(wo).powi(2));
            let scale = a.max_element().max(c.max_element()).max(1e-3);
            assert!(
                (a - c).abs().max_element() <= 2e-3 * scale,
                "{name}: wo {wo} wi {wi}: {a} vs {c}"
            );
        }
    }
}

fn warp_sphere(u: Vec2) -> Vec3 {
    crate::sampling::warp::square_to_uniform_sphere(u)
}

/// Roughness 0 is the perfect mirror and smooth glass: a rough conductor
/// below α = 1e-3 returns the mirror direction with weight F(cos θo) as a
/// delta; `rough_dielectric` at roughness 0 builds exactly the smooth
/// glass BSDF; and as roughness falls the rough lobes converge to them
/// (albedo to F, refracted directions to Snell's).
#[test]
fn roughness_zero_limits_are_the_mirror_and_glass() {
    let wo = dir(40.0, 10.0);
    let g = gold(0.0);
    assert!(g.is_specular());
    let s = g.sample(wo, 0.3, Vec2::new(0.2, 0.7)).unwrap();
    let Bsdf::RoughConductor(c) = g else {
        unreachable!()
    };
    assert!(s.specular && (s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
    assert!((s.weight - c.fresnel(wo.z)).length() < 1e-6);
    // Nearly smooth: the albedo tends to F.
    let mut rng = Rng(17);
    let (e, _) = albedo_mc(&gold(0.04), wo, 20_000, &mut rng);
    assert!((e - c.fresnel(wo.z)).abs().max_element() < 0.01, "{e}");

    let m = Material::RoughDielectric {
        roughness: 0.0,
        ior: 1.5,
        thin: false,
    };
    let (b, _, _) = m.bsdf(|_| Vec3::ONE, Vec3::Z, Vec3::Z, Vec3::X, Vec3::Y, true);
    assert!(matches!(b, Bsdf::Glass { eta } if eta == 1.5));
    // Nearly smooth: reflection with probability F, transmission around
    // Snell's direction.
    let d = frosted(0.04, false);
    let glass_t = glass::sample(1.5, wo, 0.999).unwrap().wi;
    let (mut refl, mut mean_t, n) = (0, Vec3::ZERO, 20_000);
    for _ in 0..n {
        if let Some(s) = d.sample(wo, rng.next(), rng.u2()) {
            if s.wi.z > 0.0 {
                refl += 1;
            } else {
                mean_t += s.wi;
            }
        }
    }
    let f = fresnel_dielectric(wo.z, 1.5);
    assert!((refl as f32 / n as f32 - f).abs() < 0.01, "{refl} {f}");
    assert!(
        (mean_t.normalize() - glass_t).length() < 0.01,
        "{mean_t} {glass_t}"
    );
    // The smooth thin sheet passes straight through.
    let t = frosted(0.0, true).sample(wo, 0.99, Vec2::ZERO).unwrap();
    assert!(t.specular && (t.wi + wo).length() < 1e-6);
}

/// The normal map's tangent frame: red tilts the normal along ∂p/∂u,
/// green along ∂p/∂v (also when the uvs are mirrored, ∂p/∂v = −y), the
/// neutral texel (½, ½, 1) keeps the shading normal, and a map that would
/// turn the normal below the geometric surface is ignored.
#[test]
fn normal_map_follows_the_uv_tangents() {
    let texel = std::cell::Cell::new(Vec3::new(0.5, 0.5, 1.0));
    let p = Principled::new(PrincipledParams {
        normal_map: Some(NormalMap {
            texture: 0,
            scale: 1.0,
        }),
        ..PrincipledParams::default()
    });
    let tex = |_: TextureId| texel.get();
    let n = |dpdv: Vec3| p.shading_normal(&tex, Vec3::Z, Vec3::Z, Vec3::X, dpdv);
    assert!((n(Vec3::Y) - Vec3::Z).length() < 1e-6);
    texel.set(Vec3::new(0.75, 0.5, 1.0));
    let a = n(Vec3::Y);
    assert!(a.x > 0.4 && a.y.abs() < 1e-6 && a.z > 0.8, "{a}");
    texel.set(Vec3::new(0.5, 0.75, 1.0));
    let b = n(Vec3::Y);
    assert!(b.y > 0.4 && b.x.abs() < 1e-6, "{b}");
    let c = n(-Vec3::Y);
    assert!(c.y < -0.4 && c.x.abs() < 1e-6, "{c}");
    texel.set(Vec3::new(1.0, 0.5, 0.0));
    assert_eq!(n(Vec3::Y), Vec3::Z);
}

/// Path regularisation widens every lobe to at least the roughness asked,
/// never narrows one, turns the deltas into their rough counterparts of
/// the same reflectance / ior (energy kept: the rough mirror of constant
/// reflectance ρ reflects ρ times what a white one does), and leaves them
/// deltas below α = 1e-3.
#[test]
fn regularize_widens_lobes_and_roughens_deltas() {
    let alpha = |b: &Bsdf| match b {
        Bsdf::RoughConductor(c) => c.ggx.alpha,
        Bsdf::RoughDielectric(d) => d.ggx.alpha,
        Bsdf::RoughMirror(m) => m.ggx.alpha,
        Bsdf::Plastic(p) => p.ggx.alpha,
        Bsdf::Principled(p) => p.ggx.alpha,
        _ => f32::NAN,
    };
    let a03 = Ggx::from_roughness(0.3).alpha;
    for (name, b) in cases() {
        let mut w = b;
        w.regularize(0.3);
        if !matches!(b, Bsdf::Lambert { .. }) {
            assert_eq!(alpha(&w), alpha(&b).max(a03), "{name}");
        }
        let mut n = b;
        n.regularize(0.0);
        assert_eq!(alpha(&n).to_bits(), alpha(&b).to_bits(), "{name}");
    }
    let mut m = Bsdf::Mirror {
        reflectance: Vec3::new(0.9, 0.7, 0.4),
    };
    m.regularize(0.01);
    assert!(matches!(m, Bsdf::Mirror { .. }), "below α = 1e-3: a delta");
    m.regularize(0.3);
    let Bsdf::RoughMirror(rm) = m else {
        panic!("{m:?}")
    };
    assert_eq!(rm.reflectance, Vec3::new(0.9, 0.7, 0.4));
    let mut g = Bsdf::Glass { eta: 1.5 };
    g.regularize(0.3);
    assert!(
        matches!(g, Bsdf::RoughDielectric(d) if d.eta == 1.5 && !d.thin && d.ggx.alpha == a03),
        "{g:?}"
    );
    assert!(!m.is_specular() && !g.is_specular());
}
