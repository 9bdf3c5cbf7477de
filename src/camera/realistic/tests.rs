//! Physics tests of the realistic lens: paraxial figures against known
//! answers, exact tracing invariants, focus and blur, radiometry against an
//! independent integration, dispersion, and bad prescriptions.

use super::glass::Glass;
use super::paraxial::{Paraxial, indices, matrix};
use super::prescription::{self, BUILT_IN, Prescription, Surface, parse_dat, parse_toml};
use super::trace::{GREEN, LensRay, LensSystem, refract};
use super::{Radiometry, RealisticCore, RealisticLens};
use crate::camera::aperture::Aperture;
use glam::{DVec3, Vec2, Vec3};
use std::sync::Arc;

fn air() -> Glass {
    Glass::AIR
}

fn glass(n: f64, v: Option<f64>) -> Glass {
    Glass { n_d: n, v_d: v }
}

fn surf(r: f64, t: f64, g: Glass, sa: f64) -> Surface {
    Surface {
        radius_mm: r,
        thickness_mm: t,
        glass: g,
        semi_aperture_mm: sa,
    }
}

/// A stop 2 mm in front of a biconvex singlet `r1`, `r2`, thickness `t`.
fn singlet(r1: f64, r2: f64, t: f64, g: Glass, sa: f64) -> Prescription {
    Prescription {
        name: "singlet".into(),
        source: String::new(),
        nominal_focal_length_mm: None,
        nominal_f_number: None,
        surfaces: vec![
            surf(f64::INFINITY, 2.0, air(), sa),
            surf(r1, t, g, sa),
            surf(r2, 0.0, air(), sa),
        ],
        stop: 0,
    }
}

fn d_line(p: &Prescription) -> Paraxial {
    let n = indices(p, None);
    Paraxial::new(p, &n, p.surfaces[p.stop].semi_aperture_mm).unwrap()
}

/// Gaussian (y, n·u) ray trace surface by surface, independent of the
/// matrix product: EFL = −y₀/u' for a ray parallel to the axis.
fn efl_by_ray_trace(p: &Prescription) -> f64 {
    let (mut y, mut nu, mut n) = (1.0f64, 0.0f64, 1.0f64);
    let k = p.surfaces.len();
    for (i, s) in p.surfaces.iter().enumerate() {
        let n2 = s.glass.n_d;
        let c = if s.radius_mm.is_finite() {
            1.0 / s.radius_mm
        } else {
            0.0
        };
        // Refraction: n'u' = nu − y(n' − n)c.
        nu -= y * (n2 - n) * c;
        n = n2;
        if i + 1 < k {
            y += s.thickness_mm * nu / n;
        }
    }
    -1.0 / nu
}

#[test]
fn built_in_focal_lengths_match_nominal_and_an_independent_trace() {
    for (name, _) in BUILT_IN {
        let p = prescription::built_in(name).unwrap();
        let par = d_line(&p);
        let nominal = p.nominal_focal_length_mm.unwrap();
        let rel = (par.efl_mm - nominal).abs() / nominal;
        assert!(
            rel < 0.02,
            "{name}: EFL {} vs nominal {nominal}",
            par.efl_mm
        );
        let indep = efl_by_ray_trace(&p);
        assert!(
            (par.efl_mm - indep).abs() < 1e-3 * indep,
            "{name}: ABCD {} vs ray trace {indep}",
            par.efl_mm
        );
        // The principal planes are one EFL from the focal points.
        assert!((par.length_mm + par.bfd_mm - par.rear_principal_mm - par.efl_mm).abs() < 1e-9);
    }
}

#[test]
fn thick_lens_matches_the_lensmakers_equation() {
    let (r1, r2, d, n) = (40.0, -60.0, 8.0, 1.6);
    let p = singlet(r1, r2, d, glass(n, None), 10.0);
    let inv_f = (n - 1.0) * (1.0 / r1 - 1.0 / r2 + (n - 1.0) * d / (n * r1 * r2));
    let par = d_line(&p);
    assert!(
        (par.efl_mm - 1.0 / inv_f).abs() < 1e-9 * par.efl_mm,
        "{} vs {}",
        par.efl_mm,
        1.0 / inv_f
    );
    // Back focal distance of a thick lens: f·(1 − (n−1)d/(n·R1)).
    let bfd = (1.0 / inv_f) * (1.0 - (n - 1.0) * d / (n * r1));
    assert!((par.bfd_mm - bfd).abs() < 1e-9 * bfd);
}

#[test]
fn a_flat_plate_shifts_the_focus_by_t_times_one_minus_one_over_n() {
    let (t, n, gap) = (10.0, 1.5, 5.0);
    let lens = singlet(60.0, -60.0, 4.0, glass(1.5168, None), 8.0);
    let mut with_plate = lens.clone();
    with_plate.surfaces[2].thickness_mm = gap;
    with_plate
        .surfaces
        .push(surf(f64::INFINITY, t, glass(n, None), 12.0));
    with_plate
        .surfaces
        .push(surf(f64::INFINITY, 0.0, air(), 12.0));
    let f0 = d_line(&lens).bfd_mm;
    let f1 = gap + t + d_line(&with_plate).bfd_mm;
    let want = t * (1.0 - 1.0 / n);
    assert!((f1 - f0 - want).abs() < 1e-9, "shift {} vs {want}", f1 - f0);
    // The exact trace agrees near the axis (small stop).
    let sys = |p: &Prescription| {
        let mut q = p.clone();
        q.surfaces[0].semi_aperture_mm = 0.5;
        LensSystem::new(&q, 0.5, [None; 3])
    };
    let z0 = sys(&lens).best_focus_z(1e9, GREEN).unwrap();
    let z1 = sys(&with_plate).best_focus_z(1e9, GREEN).unwrap();
    let rear0 = sys(&lens).rear_z();
    let rear1 = sys(&with_plate).rear_z();
    let traced = (rear1 - z1) + (gap + t) - (rear0 - z0);
    assert!(
        (traced - want).abs() < 0.01 * want,
        "traced shift {traced} vs {want}"
    );
}

#[test]
fn snell_and_total_internal_reflection() {
    // 30° incidence from glass 1.5 into air: sin θt = 0.75.
    let th = 30f64.to_radians();
    let d = DVec3::new(th.sin(), 0.0, -th.cos());
    let t = refract(d, DVec3::Z, 1.5, 1.0).unwrap();
    assert!((t.x - 0.75).abs() < 1e-12 && (t.length() - 1.0).abs() < 1e-12);
    // Beyond the critical angle asin(1/1.5) = 41.8°: total reflection.
    let th = 45f64.to_radians();
    let d = DVec3::new(th.sin(), 0.0, -th.cos());
    assert!(refract(d, DVec3::Z, 1.5, 1.0).is_none());
    // In a system: a steep ray inside a glass block meets its flat back
    // face beyond the critical angle and ends there.
    let block = Prescription {
        name: "block".into(),
        source: String::new(),
        nominal_focal_length_mm: None,
        nominal_f_number: None,
        surfaces: vec![
            surf(f64::INFINITY, 1.0, air(), 20.0),
            surf(f64::INFINITY, 10.0, glass(1.8, None), 20.0),
            surf(f64::INFINITY, 0.0, air(), 20.0),
        ],
        stop: 0,
    };
    let sys = LensSystem::new(&block, 20.0, [None; 3]);
    // From the sensor side at 40° in air the ray refracts into the glass;
    // the reverse (from inside at 40°) is reflected: trace a ray starting
    // in the glass by shifting the origin just past the back face.
    let th = 40f64.to_radians();
    let r = LensRay {
        o: DVec3::new(0.0, 0.0, -5.0),
        d: DVec3::new(th.sin(), 0.0, th.cos()),
    };
    // Starts inside the glass (between z = −11 and −1): it meets the front
    // face (index 1.8 → 1) at 40° > asin(1/1.8) = 33.7°.
    let front_only = LensSystem {
        surfaces: sys.surfaces[1..2].to_vec(),
        stop_radius: 20.0,
    };
    assert!(
        front_only
            .trace_from_sensor(r, GREEN, &Aperture::Circle)
            .is_none()
    );
    let shallow = LensRay {
        d: DVec3::new(0.3f64.sin(), 0.0, 0.3f64.cos()),
        ..r
    };
    assert!(
        front_only
            .trace_from_sensor(shallow, GREEN, &Aperture::Circle)
            .is_some()
    );
}

fn double_gauss() -> Prescription {
    prescription::built_in("double-gauss-50mm").unwrap()
}

#[test]
fn tracing_front_to_back_and_back_to_front_returns_to_itself() {
    let p = double_gauss();
    let sys = LensSystem::new(&p, p.surfaces[p.stop].semi_aperture_mm, [None; 3]);
    let sensor_z = sys.rear_z() - 36.0;
    let mut checked = 0;
    for i in 0..20 {
        for j in 0..20 {
            let o = DVec3::new(3.0, -2.0, sensor_z);
            let target = DVec3::new(-8.0 + 0.8 * i as f64, -8.0 + 0.8 * j as f64, sys.rear_z());
            let r = LensRay {
                o,
                d: (target - o).normalize(),
            };
            let Some((out, _)) = sys.trace_from_sensor(r, GREEN, &Aperture::Circle) else {
                continue;
            };
            // Back from a point on the outgoing ray, reversed.
            let back = LensRay {
                o: out.o + 10.0 * out.d,
                d: -out.d,
            };
            let ret = sys
                .trace_from_scene(back, GREEN)
                .expect("the reverse path is open");
            // Continue to the sensor plane.
            let t = (sensor_z - ret.o.z) / ret.d.z;
            let hit = ret.o + t * ret.d;
            assert!((hit - o).length() < 1e-9, "{hit} vs {o}");
            assert!((ret.d + r.d).length() < 1e-9);
            checked += 1;
        }
    }
    assert!(checked > 50, "only {checked} rays got through");
}

#[test]
fn rays_outside_a_semi_aperture_are_blocked() {
    let p = singlet(50.0, -50.0, 5.0, glass(1.5, None), 10.0);
    let sys = LensSystem::new(&p, 10.0, [None; 3]);
    let ray_at = |h: f64| LensRay {
        o: DVec3::new(h, 0.0, 100.0),
        d: DVec3::new(0.0, 0.0, -1.0),
    };
    assert!(sys.trace_from_scene(ray_at(9.9), GREEN).is_some());
    assert!(sys.trace_from_scene(ray_at(10.1), GREEN).is_none());
    // A narrower stop blocks what the lens would pass.
    let sys = LensSystem::new(&p, 5.0, [None; 3]);
    assert!(sys.trace_from_scene(ray_at(4.9), GREEN).is_some());
    assert!(sys.trace_from_scene(ray_at(5.1), GREEN).is_none());
}

/// A realistic lens core for the tests: `p` at f-number `n` (stop from the
/// paraxial entrance pupil), focused at `focus_mm` in a scene in mm.
fn core(
    p: Prescription,
    n: f64,
    focus_mm: f32,
    dispersion: bool,
    radiometry: Radiometry,
) -> RealisticCore {
    let full = d_line(&p);
    let stop = full.efl_mm / (2.0 * n) / full.pupil_magnification();
    RealisticCore::new(
        Arc::new(p),
        stop,
        focus_mm,
        1.0,
        22.0,
        dispersion,
        radiometry,
    )
    .unwrap()
}

fn lens(core: RealisticCore) -> RealisticLens {
    RealisticLens::new(core, Aperture::Circle)
}

/// Spot of the axial point `s` mm in front of the lens on the sensor, mm:
/// rays through a grid on the front surface, `(RMS radius, centroid)`.
fn spot(c: &RealisticCore, s_mm: f64, ch: usize) -> (f64, usize) {
    let sys = &c.system;
    let h = sys.surfaces[0].semi_aperture2.sqrt();
    let mut pts = Vec::new();
    for i in 0..64 {
        for j in 0..64 {
            let x = h * (2.0 * (i as f64 + 0.5) / 64.0 - 1.0);
            let y = h * (2.0 * (j as f64 + 0.5) / 64.0 - 1.0);
            let o = DVec3::new(0.0, 0.0, s_mm);
            let r = LensRay {
                o,
                d: (DVec3::new(x, y, sys.surfaces[0].z) - o).normalize(),
            };
            if let Some(out) = sys.trace_from_scene(r, ch) {
                let t = (c.sensor_z - out.o.z) / out.d.z;
                let p = out.o + t * out.d;
                pts.push((p.x, p.y));
            }
        }
    }
    let n = pts.len() as f64;
    let ms = pts.iter().map(|(x, y)| x * x + y * y).sum::<f64>() / n;
    (ms.sqrt(), pts.len())
}

#[test]
fn the_point_in_focus_images_to_a_small_spot() {
    // f/8, focused at 2 m; a 1000×667 px full-frame film: 0.036 mm/px.
    let c = core(double_gauss(), 8.0, 2000.0, false, Radiometry::Normalized);
    let (rms, n) = spot(&c, 2000.0, GREEN);
    assert!(n > 100);
    let px = 36.0 / 1000.0;
    assert!(rms < 2.0 * px, "RMS spot radius {rms} mm = {} px", rms / px);
    // And it is the sharpest plane: a point 10 % nearer is blurred more.
    assert!(spot(&c, 1800.0, GREEN).0 > 3.0 * rms);
}

#[test]
fn blur_off_the_focus_plane_matches_the_thick_lens_prediction() {
    // Small aperture (f/11) near the paraxial region: focus at 3 m, the
    // point at 1.5 m. A uniformly filled disc of diameter D has RMS radius
    // D/(2√2).
    let c = core(double_gauss(), 11.0, 3000.0, false, Radiometry::Normalized);
    let s = 1500.0;
    let (rms, _) = spot(&c, s, GREEN);
    let predicted = c.paraxial.blur_diameter_mm(s, c.rear_z - c.sensor_z).abs();
    let measured = rms * 2.0 * std::f64::consts::SQRT_2;
    assert!(
        (measured - predicted).abs() < 0.1 * predicted,
        "traced blur {measured} mm vs thick lens {predicted} mm"
    );
}

/// Independent relative illumination: ∫ cos⁴θ/d² dA over a fine grid on
/// the rear vertex plane, each ray traced by this test's own code (sphere
/// and plane intersection, Snell, clear apertures), sensor point (r, 0).
fn independent_irradiance(p: &Prescription, stop_r: f64, sensor_z: f64, r: f64) -> f64 {
    let vz = p.vertex_positions();
    let rear_z = -vz[vz.len() - 1];
    let half = 1.6 * p.surfaces.last().unwrap().semi_aperture_mm;
    let n = 400;
    let cell = 2.0 * half / n as f64;
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let x = -half + (i as f64 + 0.5) * cell;
            let y = -half + (j as f64 + 0.5) * cell;
            let o = [r, 0.0, sensor_z];
            let t = [x, y, rear_z];
            let mut d = [t[0] - o[0], t[1] - o[1], t[2] - o[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            d = [d[0] / l, d[1] / l, d[2] / l];
            let cos = d[2];
            let mut pos = o;
            let mut ok = true;
            for k in (0..p.surfaces.len()).rev() {
                let s = &p.surfaces[k];
                let z = -vz[k];
                let sa = if k == p.stop {
                    stop_r
                } else {
                    s.semi_aperture_mm
                };
                // Intersect.
                let (hit, normal) = if s.radius_mm.is_infinite() {
                    let tt = (z - pos[2]) / d[2];
                    ([pos[0] + tt * d[0], pos[1] + tt * d[1], z], [0.0, 0.0, 1.0])
                } else {
                    let rr = s.radius_mm;
                    let cz = z - rr;
                    let oc = [pos[0], pos[1], pos[2] - cz];
                    let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
                    let cc = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - rr * rr;
                    let disc = b * b - cc;
                    if disc < 0.0 {
                        ok = false;
                        break;
                    }
                    // Ray travelling +z: the vertex is the sphere's top
                    // (the exit root) when the centre lies below it (R > 0),
                    // its bottom (the entry root) when above (R < 0).
                    let tt = if rr > 0.0 {
                        -b + disc.sqrt()
                    } else {
                        -b - disc.sqrt()
                    };
                    let h = [pos[0] + tt * d[0], pos[1] + tt * d[1], pos[2] + tt * d[2]];
                    (h, [h[0] / rr, h[1] / rr, (h[2] - cz) / rr])
                };
                if hit[0] * hit[0] + hit[1] * hit[1] > sa * sa {
                    ok = false;
                    break;
                }
                pos = hit;
                if k == p.stop {
                    continue;
                }
                let n1 = s.glass.n_d;
                let n2 = p.before(k).n_d;
                let eta = n1 / n2;
                let ci = d[0] * normal[0] + d[1] * normal[1] + d[2] * normal[2];
                // normal points +z; the ray travels +z, so cos_i = d·n.
                let k2 = 1.0 - eta * eta * (1.0 - ci * ci);
                if k2 < 0.0 {
                    ok = false;
                    break;
                }
                let a = eta * ci - k2.sqrt();
                d = [
                    eta * d[0] - a * normal[0],
                    eta * d[1] - a * normal[1],
                    eta * d[2] - a * normal[2],
                ];
            }
            if ok {
                sum += cos.powi(4);
            }
        }
    }
    let dz = rear_z - sensor_z;
    sum * cell * cell / (dz * dz)
}

#[test]
fn relative_illumination_matches_an_independent_integration() {
    let c = core(double_gauss(), 2.0, 1e7, false, Radiometry::Normalized);
    let l = lens(c.clone());
    let f = c.paraxial.efl_mm;
    let e0 = independent_irradiance(&c.prescription, c.system.stop_radius, c.sensor_z, 0.0);
    for r in [0.0, 8.0, 14.0, 19.0] {
        // The image of a uniform white environment (radiance 1) at sensor
        // radius r is the mean camera-ray weight there (64×64 stratified).
        let q = Vec3::new(-(r / f) as f32, 0.0, 1.0);
        let mut sum = 0.0f64;
        let n = 128;
        for i in 0..n {
            for j in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                if let Some((_, w)) = l.lens_ray(q, u) {
                    assert_eq!(w.x, w.y);
                    sum += w.x as f64;
                }
            }
        }
        let rendered = sum / (n * n) as f64;
        let want =
            independent_irradiance(&c.prescription, c.system.stop_radius, c.sensor_z, r) / e0;
        assert!(
            (rendered - want).abs() < 0.02 * want,
            "r = {r} mm: rendered {rendered} vs integrated {want}"
        );
        if r > 18.0 {
            // The corners are darker (cos⁴ and vignetting).
            assert!(want < 0.8);
        }
    }
}

#[test]
fn centre_brightness_scales_as_one_over_n_squared() {
    let centre = |n: f64| {
        let l = lens(core(double_gauss(), n, 1e8, false, Radiometry::Physical));
        let k = 64;
        let mut sum = 0.0f64;
        for i in 0..k {
            for j in 0..k {
                let u = Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                if let Some((_, w)) = l.lens_ray(Vec3::Z, u) {
                    sum += w.x as f64;
                }
            }
        }
        sum / (k * k) as f64
    };
    let (a, b) = (centre(2.8), centre(8.0));
    let want = (8.0f64 / 2.8).powi(2);
    assert!(
        (a / b - want).abs() < 0.02 * want,
        "ratio {} vs {want}",
        a / b
    );
    // Physical units: about 1/N² at the centre.
    assert!((b * 64.0 - 1.0).abs() < 0.05, "f/8 centre {b}");
}

#[test]
fn without_dispersion_a_grey_scene_stays_exactly_grey() {
    let l = lens(core(
        double_gauss(),
        2.0,
        3000.0,
        false,
        Radiometry::Normalized,
    ));
    for k in 0..500 {
        let q = Vec3::new(
            0.3 * (k as f32 * 0.37).sin(),
            0.2 * (k as f32 * 0.11).cos(),
            1.0,
        );
        let u = Vec2::new((k as f32 * 0.618) % 1.0, (k as f32 * 0.414) % 1.0);
        if let Some((_, w)) = l.lens_ray(q, u) {
            assert!(w.x == w.y && w.y == w.z, "{w}");
        }
    }
    // With dispersion each sample carries one channel.
    let l = lens(core(
        double_gauss(),
        2.0,
        3000.0,
        true,
        Radiometry::Normalized,
    ));
    let (_, w) = l.lens_ray(Vec3::Z, Vec2::new(0.1, 0.5)).unwrap();
    assert!(w.x > 0.0 && w.y == 0.0 && w.z == 0.0);
    let (_, w) = l.lens_ray(Vec3::Z, Vec2::new(0.9, 0.5)).unwrap();
    assert!(w.z > 0.0 && w.x == 0.0 && w.y == 0.0);
}

#[test]
fn an_achromat_has_less_longitudinal_colour_than_a_singlet() {
    let achromat = prescription::built_in("achromat-100mm").unwrap();
    // An N-BK7 equiconvex singlet of the same focal length (lensmaker).
    let n = 1.5168;
    let r = 2.0 * (n - 1.0) * 100.0;
    let mut s = singlet(r, -r, 4.0, glass(n, Some(64.17)), 12.7);
    let f = d_line(&s).efl_mm;
    s = s.scaled(100.0 / f);
    s.surfaces[0].semi_aperture_mm = 10.0;
    let colour = |p: Prescription| {
        let c = core(p, 8.0, 1e7, true, Radiometry::Normalized);
        let zr = c.system.best_focus_z(1e7, 0).unwrap();
        let zb = c.system.best_focus_z(1e7, 2).unwrap();
        (zr - zb).abs()
    };
    let (a, b) = (colour(achromat), colour(s));
    assert!(a < 0.25 * b, "achromat {a} mm vs singlet {b} mm");
    // The singlet's red focus lies behind (farther from the lens than) the
    // blue: ≈ f/V between C and F.
    assert!(
        b > 0.5 * 100.0 / 64.17 * (0.630f64.powi(-2) - 0.465f64.powi(-2)).abs()
            / (0.48613f64.powi(-2) - 0.65627f64.powi(-2))
            * 0.5
    );
}

#[test]
fn colour_fringes_swap_across_the_focus_plane() {
    // A singlet: blue focuses nearer the lens than red. A point in front
    // of the focus plane images behind the sensor, blue nearest to it: the
    // blue blur is the smaller, the red disc's rim shows. Behind the focus
    // plane the images lie in front of the sensor, blue farthest: the red
    // blur is the smaller and the rim is blue.
    let n = 1.5168;
    let p = singlet(103.0, -103.0, 4.0, glass(n, Some(64.17)), 12.0);
    let c = core(p, 4.0, 2000.0, true, Radiometry::Normalized);
    let near = (spot(&c, 1500.0, 0).0, spot(&c, 1500.0, 2).0);
    let far = (spot(&c, 3000.0, 0).0, spot(&c, 3000.0, 2).0);
    assert!(
        near.0 > 1.5 * near.1,
        "near: red {} blue {}",
        near.0,
        near.1
    );
    assert!(far.1 > 1.5 * far.0, "far: red {} blue {}", far.0, far.1);
}

#[test]
fn the_f_number_sets_the_entrance_pupil() {
    let c = core(double_gauss(), 4.0, 1e7, false, Radiometry::Normalized);
    assert!((c.paraxial.f_number() - 4.0).abs() < 1e-9);
    // Exit pupil and working f-number at infinity are consistent.
    assert!((c.paraxial.working_f_number(f64::INFINITY) - 4.0).abs() < 1e-9);
    // Closer focus: the working f-number grows (≈ N·(1 + m/m_p)).
    assert!(c.paraxial.working_f_number(500.0) > 4.2);
}

#[test]
fn the_stop_blocks_and_matrix_of_one_surface_is_refraction() {
    let p = singlet(50.0, -50.0, 5.0, glass(1.5, None), 10.0);
    let n = indices(&p, None);
    let m = matrix(&p, &n, 1, 1);
    assert!((m[1][0] + 0.5 / 50.0).abs() < 1e-15 && m[0][0] == 1.0 && m[1][1] == 1.0);
}

fn bad(text: &str) -> String {
    parse_toml(text, "bad.toml").unwrap_err().to_string()
}

const GOOD: &str = "[[surface]]\nradius_mm = inf\nthickness_mm = 2\nglass = \"air\"\nsemi_aperture_mm = 5\nstop = true\n[[surface]]\nradius_mm = 50\nthickness_mm = 5\nglass = \"N-BK7\"\nsemi_aperture_mm = 10\n[[surface]]\nradius_mm = -50\nthickness_mm = 0\nglass = \"air\"\nsemi_aperture_mm = 10\n";

#[test]
fn bad_prescriptions_name_the_file_and_surface() {
    assert!(parse_toml(GOOD, "good.toml").is_ok());
    assert_eq!(
        bad(&GOOD.replace("stop = true\n", "")),
        "bad.toml: no aperture stop (mark one surface with stop = true)"
    );
    assert_eq!(
        bad(&GOOD.replace("thickness_mm = 5", "thickness_mm = -5")),
        "bad.toml: surface 2: thickness_mm must be finite and ≥ 0 (got -5)"
    );
    assert!(
        bad(&GOOD.replace("radius_mm = 50", "radius_mm = 8"))
            .starts_with("bad.toml: surface 2: semi_aperture_mm 10 is larger than |radius_mm| 8")
    );
    assert!(
        bad(&GOOD.replace("thickness_mm = 5", "thickness_mm = 0.5"))
            .starts_with("bad.toml: surface 3: intersects surface 2"),
        "{}",
        bad(&GOOD.replace("thickness_mm = 5", "thickness_mm = 0.5"))
    );
    assert!(
        bad(&GOOD.replace("N-BK7", "unobtainium"))
            .starts_with("bad.toml: surface 2: unknown glass 'unobtainium'")
    );
    assert!(
        bad(&GOOD.replace("glass = \"N-BK7\"\n", ""))
            .starts_with("bad.toml: surface 2: missing the medium")
    );
    // pbrt .dat: line numbers.
    let e = parse_dat("# lens\n30 3 1.6 20\n-30 x 1 20\n0 0 0 10\n", "l.dat").unwrap_err();
    assert_eq!(e.to_string(), "l.dat: line 3: 'x' is not a number");
    let e = parse_dat("30 3 1.6 20\n-30 3 1 20\n", "l.dat").unwrap_err();
    assert_eq!(
        e.to_string(),
        "l.dat: no aperture stop (a line with radius 0)"
    );
}

#[test]
fn pbrt_dat_files_read_as_the_same_lens() {
    // pbrt's dgauss.50mm.dat (Smith, Modern Lens Design p. 312).
    let dat = "# D-GAUSS F/2 22deg HFOV\n# US patent 2,673,491 Tronnier\n#    radius\t axpos\tN\taperture\n29.475\t3.76\t1.67\t25.2\n84.83\t0.12\t1\t25.2\n19.275\t4.025\t1.67\t23\n40.77\t3.275\t1.699\t23\n12.75\t5.705\t1\t18\n0\t4.5\t0\t17.1\n-14.495\t1.18\t1.603\t17\n40.77\t6.065\t1.658\t20\n-20.385\t0.19\t1\t20\n437.065\t3.22\t1.717\t20\n-39.73\t0\t1\t20\n";
    let p = parse_dat(dat, "dgauss.50mm.dat").unwrap();
    assert_eq!(p.stop, 5);
    assert!(!p.has_abbe_numbers());
    let a = d_line(&p);
    let b = d_line(&double_gauss());
    assert!((a.efl_mm - b.efl_mm).abs() < 1e-9);
    assert!((a.efl_mm - 50.358).abs() < 0.01);
}

#[test]
fn a_lens_that_transmits_nothing_is_an_error() {
    let mut p = double_gauss();
    // A rear element too small for any ray from the centre to pass.
    let last = p.surfaces.len() - 1;
    p.surfaces[last].semi_aperture_mm = 1e-4;
    let stop = p.surfaces[p.stop].semi_aperture_mm;
    let e = RealisticCore::new(
        Arc::new(p),
        stop,
        3000.0,
        1.0,
        22.0,
        false,
        Radiometry::Normalized,
    )
    .unwrap_err();
    assert!(
        e.contains("no ray") || e.contains("transmits no ray"),
        "{e}"
    );
}

fn scene_error(lens: &str) -> String {
    let text = format!(
        "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[camera.lens]\nmodel = \"realistic\"\nprescription = \"double-gauss-50mm\"\n{lens}\n[film]\nwidth = 32\nheight = 24\n"
    );
    match crate::scene::build::load_scene_text(&text) {
        Ok(_) => panic!("{lens}: accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn scene_keys_of_the_realistic_lens_are_checked() {
    assert!(
        scene_error("f_number = 2.8\naperture_diameter_mm = 10")
            .contains("give either f_number or aperture_diameter_mm, not both")
    );
    assert!(
        scene_error("focal_length_mm = 50")
            .contains("its focal length comes from the prescription")
    );
    assert!(
        scene_error("radiometry = \"bright\"").contains("expected one of: normalized, physical")
    );
    assert!(scene_error("focus_distance = 0.01").contains("cannot focus at 10.0 mm"));
    assert!(scene_error("cat_eye = 0.5").contains("only applies to model = \"thin\""));
    let e = scene_error("prescription2 = 1");
    assert!(e.contains("prescription2"), "{e}");
    // A good one: the sensor takes the prescription's focal length, and the
    // model is inferred from `prescription`.
    let l = crate::scene::build::load_scene_text(
        "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 0]\n[camera.lens]\nprescription = \"double-gauss-50mm\"\nf_number = 4\n[film]\nwidth = 32\nheight = 24\n",
    )
    .unwrap();
    let cam = &l.scene.camera;
    assert!((cam.sensor().focal_length_mm - 50.358).abs() < 1e-3);
    let crate::camera::Lens::Realistic(r) = cam.lens() else {
        panic!("not realistic")
    };
    assert!((r.f_number() - 4.0).abs() < 1e-9);
    // Focus defaults to look_at (5 m from the front vertex): the CoC AOV
    // there is zero, negative nearer, positive farther.
    assert!(cam.coc_pixels(5.0).abs() < 1e-3);
    assert!(cam.coc_pixels(2.0) < 0.0 && cam.coc_pixels(20.0) > 0.0);
    // Far from the lens (z, s ≫ f) the thick-lens blur tends to the thin
    // lens's of the same focal length and entrance pupil,
    // 2A·(z − s)/z over one pixel at s: within a few per cent (distances
    // from the front vertex rather than the pupil, s − f rather than s).
    let thin = r.thin_equivalent();
    let (a, s) = (thin.aperture_radius(), thin.focus_distance());
    assert_eq!(s, 5.0);
    let z = 20.0;
    let thin_px = 2.0 * a * (z - s) / z / (cam.film().plane_per_pixel() * s);
    let thick_px = cam.coc_pixels(z);
    assert!(
        (thick_px - thin_px).abs() < 0.05 * thin_px,
        "thick {thick_px} px vs thin {thin_px} px"
    );
}

/// RMS radius (mm) about its centroid of the sensor spot of lens-frame
/// point `p` (mm): rays through a 64×64 grid on the front surface.
fn spot_of(c: &RealisticCore, p: DVec3) -> f64 {
    let sys = &c.system;
    let h = sys.surfaces[0].semi_aperture2.sqrt();
    let mut pts = Vec::new();
    for i in 0..64 {
        for j in 0..64 {
            let x = h * (2.0 * (i as f64 + 0.5) / 64.0 - 1.0);
            let y = h * (2.0 * (j as f64 + 0.5) / 64.0 - 1.0);
            let r = LensRay {
                o: p,
                d: (DVec3::new(x, y, sys.surfaces[0].z) - p).normalize(),
            };
            if let Some(out) = sys.trace_from_scene(r, GREEN) {
                let t = (c.sensor_z - out.o.z) / out.d.z;
                pts.push(out.o + t * out.d);
            }
        }
    }
    assert!(pts.len() > 100, "{} rays", pts.len());
    let n = pts.len() as f64;
    let m = pts.iter().fold(DVec3::ZERO, |a, &b| a + b) / n;
    (pts.iter().map(|q| (*q - m).length_squared()).sum::<f64>() / n).sqrt()
}

#[test]
fn the_chief_ray_crosses_the_entrance_pupil_centre_and_returns_to_its_pixel() {
    let c = core(double_gauss(), 2.8, 3000.0, false, Radiometry::Normalized);
    let f = c.paraxial.efl_mm;
    // On the axis: the axis itself.
    let axis = c.chief_ray(Vec3::new(0.0, 0.0, 1.0)).unwrap();
    assert!(axis.o.truncate().length() < 1e-9 && (axis.d - DVec3::Z).length() < 1e-9);
    for q in [
        Vec3::new(0.01, 0.0, 1.0),
        Vec3::new(-0.05, 0.08, 1.0),
        Vec3::new(0.25, -0.15, 1.0),
    ] {
        let r = c.chief_ray(q).expect("the chief ray gets through");
        // Reversed from the scene it lands on the sensor point −q·EFL
        // (an independent trace, front to back).
        let back = c
            .system
            .trace_from_scene(
                LensRay {
                    o: r.o + 10.0 * r.d,
                    d: -r.d,
                },
                GREEN,
            )
            .unwrap();
        let t = (c.sensor_z - back.o.z) / back.d.z;
        let s = back.o + t * back.d;
        let want = DVec3::new(-(q.x as f64) * f, -(q.y as f64) * f, c.sensor_z);
        assert!((s - want).length() < 1e-6, "{s} vs {want}");
        // Object side, it aims at the entrance pupil's centre: exactly in
        // the paraxial limit, within the pupil aberration off axis.
        let ep = -c.paraxial.entrance_pupil_mm;
        let at = r.o + (ep - r.o.z) / r.d.z * r.d;
        let tol = if q.x.abs() < 0.02 { 1e-3 } else { 0.1 };
        assert!(
            at.truncate().length() < tol * c.paraxial.entrance_pupil_radius_mm,
            "q {q}: {at} (pupil radius {})",
            c.paraxial.entrance_pupil_radius_mm
        );
    }
}

#[test]
fn focus_at_an_off_axis_point_of_a_tilted_plane_makes_it_sharpest() {
    use crate::camera::CameraFrame;
    use crate::camera::aperture::ApertureSpec;
    // Scene in mm: camera at the origin looking down −z; a plane through
    // (0, 0, −1500) tilted 20° about y, so the hit depth depends on the
    // chief ray (and so on the sensor position the focus sets).
    let frame = CameraFrame::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y).unwrap();
    let n = Vec3::new(20f32.to_radians().sin(), 0.0, 20f32.to_radians().cos());
    let c0 = Vec3::new(0.0, 0.0, -1500.0);
    let hit = |r: &crate::geometry::Ray| {
        let t = (c0 - r.o).dot(n) / r.d.dot(n);
        (t > 0.0).then(|| r.o + t * r.d)
    };
    let start = core(double_gauss(), 4.0, 50_000.0, false, Radiometry::Normalized);
    let mut plan = super::RealisticPlan {
        core: start,
        aperture: ApertureSpec::Shape(Aperture::Circle),
        focus: None,
    };
    // About 8° right and 3° up.
    let q = Vec3::new(0.14, 0.05, 1.0);
    let d = plan.focus_at(&frame, q, hit).unwrap();
    let c = &plan.core;
    assert_eq!(c.focus_distance, d);
    // Self-consistent: the final chief ray hits the plane at that depth.
    let p = hit(&c.chief_world_ray(&frame, q).unwrap()).unwrap();
    let depth = frame.to_camera_point(p).z;
    assert!((depth - d).abs() < 1e-4 * d, "{depth} vs {d}");
    assert!((1200.0..1800.0).contains(&d), "{d}");
    // Sharp: the point's traced spot is smaller there than with the lens
    // focused 10 % nearer or farther, and under 2 px of a 1000 px wide
    // full-frame film (0.036 mm).
    let pl = frame.to_camera_point(p).as_dvec3();
    let sharp = spot_of(c, pl);
    for k in [0.9, 1.1] {
        let other = spot_of(&c.refocused(k * d).unwrap(), pl);
        assert!(other > 2.0 * sharp, "{k}: {other} mm vs {sharp} mm");
    }
    assert!(sharp < 0.072, "RMS spot {sharp} mm");
}

/// The double Gauss wide open (prescription stop), focused at 600 mm.
fn wide_open_double_gauss(dispersion: bool) -> RealisticCore {
    let p = double_gauss();
    let stop = p.surfaces[p.stop].semi_aperture_mm;
    RealisticCore::new(
        Arc::new(p),
        stop,
        600.0,
        1.0,
        22.0,
        dispersion,
        Radiometry::Normalized,
    )
    .unwrap()
}

/// The stops of the sampling tests: round, the demo's hexagon, a rotated
/// pentagon.
fn test_stops() -> [Aperture; 3] {
    [
        Aperture::Circle,
        Aperture::Polygon {
            blades: 6,
            rotation: 0.0,
        },
        Aperture::Polygon {
            blades: 5,
            rotation: 0.3,
        },
    ]
}

/// Unbiasedness of the shape-aware pupil sampling, part 1 (coverage): every
/// ray that passes the lens and the stop's shape must lie in the region
/// that `lens_ray` samples. Dense grids of rays over the round-stop
/// rectangle (which holds every passing ray) from sensor points at many
/// radii and angles (node angles, bin edges, in between) are traced; none
/// that passes may fall outside the cell's open rows.
#[test]
fn every_passing_ray_lies_in_the_sampled_region() {
    for dispersion in [false, true] {
        let c = wide_open_double_gauss(dispersion);
        let channels: Vec<usize> = if dispersion {
            vec![0, 1, 2]
        } else {
            vec![GREEN]
        };
        for stop in test_stops() {
            let l = RealisticLens::new(c.clone(), stop.clone());
            let (mut passed, mut outside) = (0usize, 0usize);
            for ri in 0..23 {
                let r = 21.9 * ri as f64 / 22.0;
                for ai in 0..29 {
                    let phi = std::f64::consts::TAU * ai as f64 / 29.0 + 0.01 * ri as f64;
                    let (sn, cs) = if r > 0.0 { phi.sin_cos() } else { (0.0, 1.0) };
                    let cell = l.bounds.cell(r, cs, sn);
                    let b = c.pupil.bin(r);
                    let o = DVec3::new(r * cs, r * sn, c.sensor_z);
                    const N: usize = 80;
                    for i in 0..N {
                        for j in 0..N {
                            let px = b[0] + (b[2] - b[0]) * (i as f64 + 0.5) / N as f64;
                            let py = b[1] + (b[3] - b[1]) * (j as f64 + 0.5) / N as f64;
                            let p = DVec3::new(cs * px - sn * py, sn * px + cs * py, c.rear_z);
                            let d = (p - o).normalize();
                            let ok = channels.iter().any(|&ch| {
                                c.system
                                    .trace_from_sensor(LensRay { o, d }, ch, &stop)
                                    .is_some()
                            });
                            if !ok {
                                continue;
                            }
                            passed += 1;
                            let k = ((py - cell.y0) / cell.row_h).floor();
                            let inside = k >= 0.0 && (k as usize) < cell.rows.len() && {
                                let [x0, x1] = cell.rows[k as usize];
                                px >= x0 && px <= x1
                            };
                            if !inside {
                                outside += 1;
                            }
                        }
                    }
                }
            }
            assert!(passed > 100_000, "{stop:?}: only {passed} rays passed");
            assert_eq!(
                outside, 0,
                "{stop:?} dispersion {dispersion}: {outside} of {passed} passing rays lie outside the sampled region"
            );
        }
    }
}

/// Unbiasedness, part 2 (the estimate): the mean weight of `lens_ray` over
/// a stratified 96×96 lens grid (the pixel's expected response to a
/// uniform unit environment) equals the integral `∫ tint·cos⁴θ/d² dA` over
/// the whole round-stop rectangle (the old, shape-blind sampling region),
/// at several film points, to 1 % (both are midpoint sums of the same
/// integral over different grids; a region missing part of the pupil or an
/// area/pdf mismatch would show as a larger, one-signed error).
#[test]
fn the_mean_weight_matches_the_integral_over_the_round_stop_bounds() {
    let c = wide_open_double_gauss(false);
    for stop in test_stops() {
        let l = RealisticLens::new(c.clone(), stop.clone());
        for (qx, qy) in [
            (0.0f32, 0.0f32),
            (0.1, 0.0),
            (0.2, 0.13),
            (-0.15, 0.3),
            (0.05, -0.35),
        ] {
            let q = Vec3::new(qx, qy, 1.0);
            const N: usize = 96;
            let mut mean = 0.0f64;
            for i in 0..N {
                for j in 0..N {
                    let u = Vec2::new((i as f32 + 0.5) / N as f32, (j as f32 + 0.5) / N as f32);
                    if let Some((_, w)) = l.lens_ray(q, u) {
                        mean += w.y as f64;
                    }
                }
            }
            mean /= (N * N) as f64;
            // The reference: midpoint sum over the round-stop rectangle.
            let f = c.paraxial.efl_mm;
            let (sx, sy) = (-(qx as f64) * f, -(qy as f64) * f);
            let r = (sx * sx + sy * sy).sqrt();
            let (cs, sn) = if r > 0.0 {
                (sx / r, sy / r)
            } else {
                (1.0, 0.0)
            };
            let b = c.pupil.bin(r);
            let area = (b[2] - b[0]) * (b[3] - b[1]);
            let o = DVec3::new(sx, sy, c.sensor_z);
            let dz = c.rear_z - c.sensor_z;
            const M: usize = 400;
            let mut sum = 0.0;
            for i in 0..M {
                for j in 0..M {
                    let px = b[0] + (b[2] - b[0]) * (i as f64 + 0.5) / M as f64;
                    let py = b[1] + (b[3] - b[1]) * (j as f64 + 0.5) / M as f64;
                    let p = DVec3::new(cs * px - sn * py, sn * px + cs * py, c.rear_z);
                    let d = (p - o).normalize();
                    if let Some((_, t)) = c.system.trace_from_sensor(LensRay { o, d }, GREEN, &stop)
                    {
                        sum += t.y as f64 * d.z.powi(4);
                    }
                }
            }
            let reference = sum * area / (M * M) as f64 / (dz * dz) * c.weight_scale;
            assert!(
                (mean / reference - 1.0).abs() < 0.01,
                "{stop:?} q = ({qx}, {qy}): mean weight {mean} vs integral {reference}"
            );
        }
    }
}
