//! Depth-of-field figures of a camera in photographic terms, for
//! `dofray info`: hyperfocal distance, near and far limits of acceptable
//! sharpness, and the circle of confusion of each shape.
//!
//! Textbook thin-lens formulas, with `f` the focal length, `N` the
//! f-number, `c` the acceptable circle of confusion *on the sensor* and
//! `s` the focus distance (all in one length unit):
//! - hyperfocal distance `H = f²/(N·c) + f`;
//! - near limit `s·(H − f)/(H + s − 2f)`;
//! - far limit `s·(H − f)/(H − s)`, infinite if `s ≥ H`.
//!
//! The renderer's thin lens keeps the image plane at the focal length for
//! every focus distance (no focus breathing), so its circle of confusion
//! ([`Camera::coc_pixels`]) is `f²·|z − s|/(N·z·s)` on the sensor where the
//! textbook has `f²·|z − s|/(N·z·(s − f))`: the two agree to a relative
//! `f/s` (0.5 % for a 50 mm lens focused at 10 m). The per-shape figures
//! use the renderer's formula, so they are what the render shows.

use crate::camera::{Camera, Lens};
use std::fmt::Write;

/// Hyperfocal distance `H = f²/(N·c) + f` (units of `f` and `c`).
pub fn hyperfocal(f: f64, n: f64, c: f64) -> f64 {
    f * f / (n * c) + f
}

/// Near and far limits of acceptable sharpness when focused at `s`, for
/// hyperfocal distance `h` and focal length `f`; far is `f64::INFINITY`
/// when `s ≥ h`.
pub fn near_far(s: f64, f: f64, h: f64) -> (f64, f64) {
    let near = s * (h - f) / (h + s - 2.0 * f);
    let far = if s >= h {
        f64::INFINITY
    } else {
        s * (h - f) / (h - s)
    };
    (near, far)
}

/// The depth-of-field figures of a thin-lens camera, in world units and
/// millimetres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DofFigures {
    /// Focal length, world units.
    pub focal_length: f64,
    /// f-number `N = f/(2·aperture_radius)`.
    pub f_number: f64,
    /// Aperture radius (circumradius), world units.
    pub aperture_radius: f64,
    /// Focus distance along the view axis, world units.
    pub focus_distance: f64,
    /// Circle of confusion on the sensor, mm: `coc_px · film_height_mm /
    /// height_px`.
    pub coc_mm: f64,
    /// Hyperfocal distance, world units.
    pub hyperfocal: f64,
    /// Near limit, world units.
    pub near: f64,
    /// Far limit, world units (infinite beyond the hyperfocal distance).
    pub far: f64,
}

/// Depth-of-field figures for an acceptable circle of confusion of
/// `coc_px` pixels; `None` for a pinhole.
pub fn dof_figures(camera: &Camera, coc_px: f64) -> Option<DofFigures> {
    // The image-plane model is reported as its equivalent thin lens.
    let lens = camera.lens().thin_equivalent()?;
    let (aperture_radius, focus_distance) = (&lens.aperture_radius(), &lens.focus_distance());
    let sensor = camera.sensor();
    let mm = |w: f64| w * 1000.0 / sensor.units_per_meter as f64;
    let world = |m: f64| m / 1000.0 * sensor.units_per_meter as f64;
    let f_mm = sensor.focal_length_mm as f64;
    let n = f_mm / mm(*aperture_radius as f64) / 2.0;
    let coc_mm = coc_px * sensor.film_height_mm as f64 / camera.height() as f64;
    let h_mm = hyperfocal(f_mm, n, coc_mm);
    let s_mm = mm(*focus_distance as f64);
    let (near, far) = near_far(s_mm, f_mm, h_mm);
    Some(DofFigures {
        focal_length: world(f_mm),
        f_number: n,
        aperture_radius: *aperture_radius as f64,
        focus_distance: *focus_distance as f64,
        coc_mm,
        hyperfocal: world(h_mm),
        near: world(near),
        far: if far.is_finite() {
            world(far)
        } else {
            f64::INFINITY
        },
    })
}

/// The text `dofray info` prints: the camera in world units and in mm, its
/// depth of field for `coc_px` pixels, and for each shape (name, nearest
/// and farthest view-axis depth) the circle-of-confusion diameter in pixels
/// at those depths.
pub fn camera_report(
    camera: &Camera,
    coc_px: f64,
    shapes: &[(Option<String>, (f32, f32))],
) -> String {
    let mut o = String::new();
    report_sensor(&mut o, camera);
    let Some(d) = dof_figures(camera, coc_px) else {
        let _ = writeln!(o, "  lens              pinhole: everything is sharp");
        return o;
    };
    report_lens(&mut o, camera, coc_px, &d);
    report_shapes(&mut o, camera, shapes);
    o
}

/// A length in world units and in mm (`infinity` if infinite).
fn both(camera: &Camera, w: f64) -> String {
    let upm = camera.sensor().units_per_meter as f64;
    if w.is_infinite() {
        "infinity".into()
    } else {
        format!("{:.6} world units = {:.2} mm", w, w * 1000.0 / upm)
    }
}

/// The report's film, sensor, field of view and focal length lines.
fn report_sensor(o: &mut String, camera: &Camera) {
    let s = camera.sensor();
    let _ = writeln!(o, "camera ({}x{} px)", camera.width(), camera.height());
    let _ = writeln!(
        o,
        "  sensor            {} x {} mm (the film covers {:.3} x {:.3} mm), {} world units per metre",
        s.width_mm,
        s.height_mm,
        s.film_height_mm * camera.width() as f32 / camera.height() as f32,
        s.film_height_mm,
        s.units_per_meter
    );
    let _ = writeln!(
        o,
        "  field of view     {:.4} deg vertical",
        camera.fov_y().to_degrees()
    );
    let _ = writeln!(
        o,
        "  focal length      {}",
        both(camera, s.focal_length() as f64)
    );
}

/// The report's lens and depth-of-field lines.
fn report_lens(o: &mut String, camera: &Camera, coc_px: f64, d: &DofFigures) {
    let _ = writeln!(o, "  lens              {}", camera.lens().describe());
    let _ = writeln!(o, "  f-number          f/{:.3}", d.f_number);
    let _ = writeln!(o, "  aperture radius   {}", both(camera, d.aperture_radius));
    let _ = writeln!(
        o,
        "  focus distance    {} (along the view axis)",
        both(camera, d.focus_distance)
    );
    if let (Some(j), Lens::Thin(t)) = (camera.hinge_distance(), camera.lens()) {
        let t = t.options().tilt;
        let _ = writeln!(
            o,
            "  tilt              {:.3} / {:.3} deg, hinge line at {} from the lens (figures below are for the untilted lens)",
            t.x.to_degrees(),
            t.y.to_degrees(),
            both(camera, j as f64)
        );
    }
    let _ = writeln!(
        o,
        "  circle of confusion {coc_px} px = {:.5} mm on the sensor",
        d.coc_mm
    );
    let _ = writeln!(o, "  hyperfocal        {}", both(camera, d.hyperfocal));
    let _ = writeln!(o, "  near limit        {}", both(camera, d.near));
    let _ = writeln!(o, "  far limit         {}", both(camera, d.far));
}

/// The report's per-shape depth and circle-of-confusion lines.
fn report_shapes(o: &mut String, camera: &Camera, shapes: &[(Option<String>, (f32, f32))]) {
    if shapes.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "shapes: view-axis depth (world units) and circle of confusion (px) at the nearest / farthest point"
    );
    for (i, (name, (z0, z1))) in shapes.iter().enumerate() {
        let name = name.clone().unwrap_or_else(|| format!("shapes[{i}]"));
        let coc = |z: f32| {
            if z > 0.0 {
                format!("{:.2} px", camera.coc_pixels(z).abs())
            } else {
                "behind the lens".into()
            }
        };
        let _ = writeln!(
            o,
            "  {name:<24} depth {z0:.4} .. {z1:.4}   CoC {} .. {}",
            coc(*z0),
            coc(*z1)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::aperture::Aperture;
    use crate::camera::{CameraFrame, Film, Sensor, ThinLens, ThinOptions};
    use glam::Vec3;

    /// A 50 mm f/2 lens on a full-frame sensor, scene in metres.
    fn fifty(width: u32, height: u32, focus: f32) -> Camera {
        let sensor = Sensor {
            focal_length_mm: 50.0,
            width_mm: 36.0,
            height_mm: 24.0,
            film_height_mm: Sensor::fit_height_mm(36.0, 24.0, width, height),
            units_per_meter: 1.0,
        };
        let frame = CameraFrame::look_at(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y).unwrap();
        let film = Film::new(width, height, sensor.fov_y().to_degrees(), glam::Vec2::ZERO);
        let lens = ThinLens::new(
            sensor.aperture_radius_for(2.0),
            focus,
            Aperture::Circle,
            ThinOptions::default(),
            sensor.focal_length(),
        );
        Camera::new(frame, film, sensor, Lens::thin(lens))
    }

    #[test]
    fn fifty_mm_f2_on_full_frame() {
        let cam = fifty(3600, 2400, 5.0);
        // fov: 2·atan(24/100) = 26.99°; horizontal 2·atan(36/100) = 39.60°.
        assert!(
            (cam.fov_y().to_degrees() - 26.9915).abs() < 1e-3,
            "{}",
            cam.fov_y().to_degrees()
        );
        let fov_x = 2.0 * (cam.tan_half_fov_y() * 1.5).atan();
        assert!((fov_x.to_degrees() - 39.5978).abs() < 1e-3);
        // Aperture radius f/(2N) = 12.5 mm = 0.0125 m.
        let Lens::Thin(t) = cam.lens() else { panic!() };
        let aperture_radius = t.aperture_radius();
        assert!((aperture_radius - 0.0125).abs() < 1e-7);
        // A wider film than the sensor is cropped vertically.
        let wide = fifty(200, 50, 5.0);
        assert!((wide.sensor().film_height_mm - 9.0).abs() < 1e-5);
        // units_per_meter: a scene in centimetres.
        let cm = Sensor {
            units_per_meter: 100.0,
            ..*cam.sensor()
        };
        assert!((cm.aperture_radius_for(2.0) - 1.25).abs() < 1e-6);
    }

    #[test]
    fn hyperfocal_and_limits_match_textbook() {
        // 50 mm f/2, c = 0.01 mm per pixel (2400 px over 24 mm), 1 px.
        let cam = fifty(3600, 2400, 5.0);
        let d = dof_figures(&cam, 1.0).unwrap();
        assert!((d.coc_mm - 0.01).abs() < 1e-9);
        assert!((d.f_number - 2.0).abs() < 1e-5);
        // H = 50²/(2·0.01) + 50 = 125 050 mm.
        assert!((d.hyperfocal - 125.05).abs() < 1e-3, "{}", d.hyperfocal);
        // s = 5 m: near = 5000·125000/(125050+5000−100) = 4806.8 mm,
        // far = 5000·125000/(125050−5000) = 5206.2 mm.
        let near = 5000.0 * 125_000.0 / (125_050.0 + 5000.0 - 100.0);
        let far = 5000.0 * 125_000.0 / (125_050.0 - 5000.0);
        assert!(
            (d.near * 1000.0 - near).abs() < 0.05,
            "{} vs {near}",
            d.near * 1000.0
        );
        assert!(
            (d.far * 1000.0 - far).abs() < 0.05,
            "{} vs {far}",
            d.far * 1000.0
        );
        // Focused beyond the hyperfocal distance: far limit at infinity,
        // near limit about H/2 when focused at H.
        let beyond = dof_figures(&fifty(3600, 2400, 200.0), 1.0).unwrap();
        assert!(beyond.far.is_infinite());
        let (n_h, f_h) = near_far(125_050.0, 50.0, 125_050.0);
        assert!(
            f_h.is_infinite() && (n_h - 125_000.0 / 2.0).abs() < 30.0,
            "{n_h}"
        );
        // The renderer's CoC at the limits is ≈ c (to f/s).
        for z in [d.near as f32, d.far as f32] {
            let c = cam.coc_pixels(z).abs();
            assert!((c - 1.0).abs() < 0.02, "{c} px at {z}");
        }
    }

    #[test]
    fn report_prints_both_unit_systems() {
        let cam = fifty(360, 240, 5.0);
        let r = camera_report(&cam, 1.0, &[(Some("ball".into()), (4.0, 6.0))]);
        for s in [
            "lens              thin, aperture circle\n",
            "f/2.000",
            "50.00 mm",
            "12.50 mm",
            "0.012500 world units",
            "hyperfocal",
            "ball",
            "near limit",
        ] {
            assert!(r.contains(s), "missing {s} in\n{r}");
        }
    }
}
