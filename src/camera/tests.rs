//! Unit tests of the camera: film mapping, frames, lens forwarding, CoC.

use super::*;
use crate::camera::aperture::Aperture;

/// A camera at `frame()` on a `width × height` film, full-frame sensor.
fn simple(width: u32, height: u32, fov_deg: f32, lens: impl FnOnce(&Film) -> Lens) -> Camera {
    let film = Film::new(width, height, fov_deg, Vec2::ZERO);
    Camera::new(frame(), film, film.full_frame_sensor(), lens(&film))
}

/// A plain thin lens.
fn thin_lens(aperture_radius: f32, focus_distance: f32, aperture: Aperture) -> Lens {
    Lens::thin(ThinLens::new(
        aperture_radius,
        focus_distance,
        aperture,
        ThinOptions::default(),
        1.0,
    ))
}

/// The thin lens of a camera.
fn thin_of(cam: &Camera) -> &ThinLens {
    let Lens::Thin(t) = cam.lens() else {
        panic!("not a thin lens")
    };
    t
}

fn frame() -> CameraFrame {
    CameraFrame::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 1.5, -4.0), Vec3::Y).unwrap()
}

fn thin(aperture: Aperture) -> Camera {
    simple(320, 200, 40.0, |_| thin_lens(0.25, 5.0, aperture))
}

#[test]
fn zero_aperture_is_exactly_pinhole() {
    let pin = simple(64, 48, 50.0, |_| Lens::Pinhole(Pinhole));
    let zero = simple(64, 48, 50.0, |_| thin_lens(0.0, 3.0, Aperture::Circle));
    assert_eq!(zero.lens().model(), LensModel::Pinhole);
    for (x, y, u) in [(0.5, 0.5, 0.1), (63.9, 10.2, 0.7), (31.0, 47.5, 0.99)] {
        let f = Vec2::new(x, y);
        let uv = Vec2::new(u, 1.0 - u);
        assert_eq!(pin.generate_ray(f, uv), zero.generate_ray(f, uv));
    }
}

#[test]
fn focus_plane_points_are_sharp_for_every_lens_sample() {
    for ap in [
        Aperture::Circle,
        Aperture::Square,
        Aperture::Polygon {
            blades: 6,
            rotation: 0.4,
        },
    ] {
        let cam = thin(ap);
        for film in [
            Vec2::new(10.3, 20.7),
            Vec2::new(160.0, 100.0),
            Vec2::new(319.0, 199.0),
        ] {
            // The point on the focus plane seen through the lens centre.
            let q = cam.film_to_plane(film) * 5.0;
            let target = cam.frame.to_world_point(q);
            for i in 0..16 {
                let u = Vec2::new((i % 4) as f32 / 4.0 + 0.1, (i / 4) as f32 / 4.0 + 0.2);
                let ray = cam.generate_ray(film, u);
                // Intersect the ray with the focus plane.
                let t = (5.0 - cam.depth(ray.o)) / ray.d.dot(cam.frame.forward);
                let p = ray.at(t);
                assert!((p - target).length() < 1e-4, "{p} vs {target}");
                assert!((cam.world_to_film(p).unwrap() - film).length() < 1e-3);
            }
        }
    }
}

#[test]
fn lens_points_lie_on_lens_plane_within_radius() {
    let cam = thin(Aperture::Circle);
    for i in 0..100 {
        let u = Vec2::new((i % 10) as f32 / 10.0, (i / 10) as f32 / 10.0);
        let r = cam.generate_ray(Vec2::new(100.0, 50.0), u);
        let local = cam.frame.to_camera_point(r.o);
        assert!(local.z.abs() < 1e-5);
        assert!(local.truncate().length() <= 0.25 + 1e-5);
    }
}

#[test]
fn coc_formula_matches_ray_geometry() {
    // Trace the two extreme lens rays through the centre pixel toward
    // the focus plane and measure their separation at depth z, in pixels
    // of that depth's footprint... equivalently project a point at depth
    // z through the two lens edges onto the focus plane.
    let cam = thin(Aperture::Circle);
    for z in [2.0f32, 4.0, 8.0, 20.0] {
        let a = 0.25;
        let f = 5.0;
        // Point on axis at depth z, lens edge at x = ±a: the ray from the
        // edge through the point hits the focus plane at x = ±a(1 − f/z).
        let spread = 2.0 * a * (1.0 - f / z).abs();
        let px = spread / cam.pixel_footprint(f);
        assert!((cam.coc_pixels(z).abs() - px).abs() < 1e-3 * px.max(1.0));
        assert_eq!(cam.coc_pixels(z) < 0.0, z < f);
    }
}

fn photographic(options: ThinOptions, focus: f32) -> Camera {
    photographic_shifted(options, Vec2::ZERO, focus)
}

fn photographic_shifted(options: ThinOptions, shift: Vec2, focus: f32) -> Camera {
    let sensor = Sensor {
        focal_length_mm: 50.0,
        width_mm: 36.0,
        height_mm: 24.0,
        film_height_mm: 24.0,
        units_per_meter: 1.0,
    };
    let film = Film::new(300, 200, sensor.fov_y().to_degrees(), shift);
    let lens = ThinLens::new(
        sensor.aperture_radius_for(1.4),
        focus,
        Aperture::Circle,
        options,
        sensor.focal_length(),
    );
    Camera::new(frame(), film, sensor, Lens::thin(lens))
}

/// Film position and the spread of the lens rays at a world point: all
/// rays through the point's film position must meet it.
fn max_miss(cam: &Camera, p: Vec3) -> f32 {
    let film = cam.world_to_film(p).unwrap();
    let mut worst = 0.0f32;
    for i in 0..25 {
        let u = Vec2::new((i % 5) as f32 / 5.0 + 0.1, (i / 5) as f32 / 5.0 + 0.1);
        let r = cam.generate_ray(film, u);
        // Distance from p to the ray.
        let v = p - r.o;
        worst = worst.max((v - r.d * v.dot(r.d)).length());
    }
    worst
}

#[test]
fn tilted_plane_of_focus_is_sharp_and_passes_the_hinge_line() {
    let tilt = Vec2::new(8f32.to_radians(), -5f32.to_radians());
    let opts = ThinOptions {
        tilt,
        ..Default::default()
    };
    let s = 2.0;
    let cam = photographic(opts, s);
    // The plane g·X = 1 with g = (n.x/f, n.y/f, 1/s), camera space.
    let f = cam.sensor().focal_length();
    let n = Vec2::new(tilt.x.cos() * tilt.y.sin(), -tilt.x.sin());
    let g = Vec3::new(n.x / f, n.y / f, 1.0 / s);
    assert!((cam.hinge_distance().unwrap() - f / n.length()).abs() < 1e-5);
    // Points of that plane seen across the frame are sharp; points off
    // it are not.
    for (fx, fy) in [(20.0, 20.0), (150.0, 100.0), (280.0, 180.0), (40.0, 170.0)] {
        let q = cam.film_to_plane(Vec2::new(fx, fy));
        let x = q / g.dot(q);
        let p = cam.frame.to_world_point(x);
        assert!(
            max_miss(&cam, p) < 1e-5 * x.z,
            "miss {} at {x}",
            max_miss(&cam, p)
        );
        let off = cam.frame.to_world_point(x * 1.2);
        assert!(max_miss(&cam, off) > 1e-3);
    }
    // The hinge line (z = 0, n·X = f) lies in the plane.
    let hinge = Vec3::new(0.0, f / n.y, 0.0) + Vec3::new(-n.y, n.x, 0.0) * 0.3;
    assert!((g.dot(hinge) - 1.0).abs() < 1e-4);
    // focus_through puts a chosen point on the tilted plane.
    let target = cam.frame.to_world_point(Vec3::new(0.3, -0.2, 3.0));
    let s2 = cam.focus_through(target).unwrap();
    let c2 = photographic(opts, s2);
    assert!(max_miss(&c2, target) < 1e-5);
}

#[test]
fn tilted_coc_is_zero_on_the_plane_of_focus_and_signed_off_it() {
    let tilt = Vec2::new(6f32.to_radians(), 3f32.to_radians());
    let s = 2.0;
    let cam = photographic(
        ThinOptions {
            tilt,
            ..Default::default()
        },
        s,
    );
    let f = cam.sensor().focal_length();
    let n = Vec2::new(tilt.x.cos() * tilt.y.sin(), -tilt.x.sin());
    let g = Vec3::new(n.x / f, n.y / f, 1.0 / s);
    let aperture_radius = thin_of(&cam).aperture_radius();
    let mut tested = 0;
    for (fx, fy) in [
        (20.0, 20.0),
        (150.0, 100.0),
        (280.0, 180.0),
        (280.0, 20.0),
        (20.0, 180.0),
    ] {
        let q = cam.film_to_plane(Vec2::new(fx, fy));
        // Where the chief ray never meets the tilted plane (g·q ≤ 0)
        // that film position is focused at infinity: skip it.
        if g.dot(q) <= 0.05 {
            continue;
        }
        tested += 1;
        let on = q / g.dot(q);
        assert!(
            cam.coc_pixels_at(on).abs() < 1e-2,
            "{} at {on}",
            cam.coc_pixels_at(on)
        );
        for (scale, sign) in [(1.3f32, 1.0f32), (0.7, -1.0)] {
            let p = on * scale;
            let c = cam.coc_pixels_at(p);
            assert!(c * sign > 0.5, "{c} at {p}");
            // The film position the formula gives for a rim point is
            // where that lens point's ray through the focal point of
            // the film position passes through `p`.
            let l = Vec3::new(aperture_radius, 0.0, 0.0);
            let t = (1.0 - g.dot(l)) / g.dot(p - l);
            let pp = l + t * (p - l);
            let film_q = pp / pp.z;
            let focal = film_q / g.dot(film_q);
            let (v, w) = (focal - l, p - l);
            assert!(v.cross(w).length() < 1e-4 * v.length() * w.length());
        }
    }
    assert!(tested >= 3, "{tested}");
    // Where a film position is focused at infinity (g·q ≤ 0) the rays
    // are parallel: a point at depth z there blurs over 2A/z plane
    // units, in front of the (infinitely far) focus.
    let q = (0..300)
        .flat_map(|x| (0..200).map(move |y| (x, y)))
        .map(|(x, y)| cam.film_to_plane(Vec2::new(x as f32 + 0.5, y as f32 + 0.5)))
        .find(|q| g.dot(*q) < -0.05)
        .expect("a film position focused at infinity");
    let p = q * 3.0;
    let want = 2.0 * aperture_radius / p.z / cam.film.plane_per_pixel;
    let got = cam.coc_pixels_at(p);
    assert!((got + want).abs() < 0.01 * want, "{got} vs -{want}");
    // Untilted: the depth formula.
    let plain = photographic(ThinOptions::default(), s);
    for z in [0.5f32, 1.5, 2.0, 5.0] {
        let p = Vec3::new(0.1, -0.2, z);
        assert!((plain.coc_pixels_at(p) - plain.coc_pixels(z)).abs() < 1e-4);
    }
}

#[test]
fn shift_moves_the_image_window_not_the_perspective() {
    let plain = photographic(ThinOptions::default(), 3.0);
    let shift = plain.shift_mm_to_plane(Vec2::new(0.0, 6.0));
    // 6 mm on a 24 mm-high film = a quarter of the image height.
    assert!((shift.y / (2.0 * plain.tan_half_fov_y()) - 0.25).abs() < 1e-6);
    let shifted = photographic_shifted(ThinOptions::default(), shift, 3.0);
    let p = plain.frame.to_world_point(Vec3::new(0.1, 0.2, 3.0));
    let a = plain.world_to_film(p).unwrap();
    let b = shifted.world_to_film(p).unwrap();
    // The image moves down on the film by a quarter of its height (the
    // lens rises), every point by the same amount: no keystoning.
    assert!((b - a - Vec2::new(0.0, 50.0)).length() < 1e-3, "{a} {b}");
    let p2 = plain.frame.to_world_point(Vec3::new(-0.4, -0.1, 6.0));
    assert!(
        (shifted.world_to_film(p2).unwrap()
            - plain.world_to_film(p2).unwrap()
            - Vec2::new(0.0, 50.0))
        .length()
            < 1e-3
    );
    // And rays still focus on the focus plane.
    assert!(max_miss(&shifted, p) < 1e-5);
}

#[test]
fn cat_eye_blocks_lens_points_toward_the_edges_only() {
    let cam = photographic(
        ThinOptions {
            cat_eye: 0.8,
            ..Default::default()
        },
        3.0,
    );
    let open = |film: Vec2| {
        let n = 64;
        (0..n * n)
            .filter(|i| {
                let u = Vec2::new(
                    ((i % n) as f32 + 0.5) / n as f32,
                    ((i / n) as f32 + 0.5) / n as f32,
                );
                cam.generate_ray_weighted(film, u).1 != Vec3::ZERO
            })
            .count() as f32
            / (n * n) as f32
    };
    assert_eq!(open(Vec2::new(150.0, 100.0)), 1.0);
    // In the corner the second stop is displaced by 0.8 radii: the open
    // fraction is the lens-shaped overlap of two unit disks at distance
    // d = 0.8, 2(acos(d/2) − (d/2)√(1−d²/4))/π.
    let d: f32 = 0.8;
    let expected =
        2.0 * ((d / 2.0).acos() - d / 2.0 * (1.0 - d * d / 4.0).sqrt()) / std::f32::consts::PI;
    let corner = open(Vec2::new(0.0, 0.0));
    assert!((corner - expected).abs() < 0.01, "{corner} vs {expected}");
}

#[test]
fn anamorphic_aspect_scales_lens_x() {
    let cam = photographic(
        ThinOptions {
            aspect: 0.5,
            ..Default::default()
        },
        3.0,
    );
    let aperture_radius = thin_of(&cam).aperture_radius();
    let (mut mx, mut my) = (0.0f32, 0.0f32);
    for i in 0..400 {
        let u = Vec2::new(
            (i % 20) as f32 / 20.0 + 0.025,
            (i / 20) as f32 / 20.0 + 0.025,
        );
        let l = cam
            .frame
            .to_camera_point(cam.generate_ray(Vec2::new(10.0, 10.0), u).o);
        mx = mx.max(l.x.abs());
        my = my.max(l.y.abs());
    }
    assert!(
        (mx / my - 0.5).abs() < 0.02 && my <= aperture_radius * 1.0001,
        "{mx} {my}"
    );
}

fn image_plane(d: f32, f: f32, m: f32) -> Camera {
    simple(400, 300, 55.0, |film| {
        Lens::ImagePlane(ImagePlaneLens::new(d, f, m, true, film))
    })
}

fn image_plane_of(cam: &Camera) -> &ImagePlaneLens {
    let Lens::ImagePlane(ip) = cam.lens() else {
        panic!("not the image-plane model")
    };
    ip
}

/// Film positions spread over the whole film, corners included.
fn films() -> Vec<Vec2> {
    let mut v = Vec::new();
    for i in 0..=4 {
        for j in 0..=4 {
            v.push(Vec2::new(400.0 * i as f32 / 4.0, 300.0 * j as f32 / 4.0));
        }
    }
    v.push(Vec2::new(123.4, 56.7));
    v
}

/// Lens samples on a 9×9 grid including the square's edges.
fn lens_samples() -> Vec<Vec2> {
    let mut v = Vec::new();
    for i in 0..9 {
        for j in 0..9 {
            v.push(Vec2::new(i as f32 / 8.0, j as f32 / 8.0).min(Vec2::splat(0.999_999)));
        }
    }
    v
}

#[test]
fn image_plane_focal_point_is_the_eye_ray_hitting_the_focal_plane() {
    for (d, f) in [(1.0, 2.0), (1.0, 5.0), (0.5, 3.0), (2.0, 2.5)] {
        let cam = image_plane(d, f, 64.0);
        for film in films() {
            // Direct ray–plane intersection: the eye ray through the
            // pixel's point on the image plane z = d, with the plane z = f.
            let pixel_point = cam.film_to_plane(film) * d;
            let dir = pixel_point.normalize();
            let t = f / dir.z;
            let direct = dir * t;
            let p = image_plane_of(&cam).focal_point(cam.film_to_plane(film));
            assert!((p - direct).length() < 1e-5 * f, "{film}: {p} vs {direct}");
            assert!((p.z - f).abs() < 1e-5 * f);
            // And in world space, the focal point is at depth f.
            assert!((cam.depth(cam.frame.to_world_point(p)) - f).abs() < 1e-4);
        }
    }
}

#[test]
fn image_plane_rays_start_on_the_grid_and_focal_points_are_sharp() {
    let (d, f, m) = (1.0, 2.0, 64.0);
    let cam = image_plane(d, f, m);
    let pixel = cam.pixel_footprint(d);
    for film in films() {
        let pixel_point = cam.film_to_plane(film) * d;
        let target = cam
            .frame
            .to_world_point(image_plane_of(&cam).focal_point(cam.film_to_plane(film)));
        for u in lens_samples() {
            let ray = cam.generate_ray(film, u);
            // The origin is on the image plane, inside the m-pixel square.
            let o = cam.frame.to_camera_point(ray.o);
            assert!((o.z - d).abs() < 1e-5, "origin not on the image plane: {o}");
            let off = (o - pixel_point).truncate() / pixel;
            assert!(off.abs().max_element() <= 0.5 * m + 1e-2, "{off}");
            assert!(
                (off - (u - Vec2::splat(0.5)) * m).length() < 1e-2,
                "{off} for u = {u}"
            );
            // Every ray goes through the focal point, which projects
            // back into the same film position (sharp).
            let t = (f - cam.depth(ray.o)) / ray.d.dot(cam.frame.forward);
            let p = ray.at(t);
            assert!((p - target).length() < 1e-4, "{p} vs {target}");
            assert!((cam.world_to_film(p).unwrap() - film).length() < 1e-2);
        }
    }
}

#[test]
fn image_plane_equals_the_equivalent_square_thin_lens() {
    for (d, f, m) in [
        (1.0f32, 2.0f32, 64.0f32),
        (1.0, 5.0, 128.0),
        (0.7, 1.9, 10.0),
    ] {
        let cam = image_plane(d, f, m);
        let thin_lens = cam.equivalent_thin_lens().unwrap();
        let aperture_radius = thin_lens.aperture_radius();
        let side = m * cam.pixel_footprint(d) * f / (f - d);
        assert!((aperture_radius * std::f32::consts::SQRT_2 - side).abs() < 1e-6 * side);
        let thin = Camera::new(cam.frame, cam.film, cam.sensor, Lens::thin(thin_lens));
        for film in films() {
            let pixel_point = cam.film_to_plane(film) * d;
            for u in lens_samples() {
                let a = cam.generate_ray(film, u);
                let b = thin.generate_ray(film, u);
                // Same direction.
                assert!((a.d - b.d).length() < 1e-5, "{} vs {}", a.d, b.d);
                // The image-plane ray, extended back to the eye plane,
                // starts where the thin-lens ray starts...
                let t = -cam.depth(a.o) / a.d.dot(cam.frame.forward);
                let on_eye_plane = a.at(t);
                assert!(
                    (on_eye_plane - b.o).length() < 1e-5,
                    "{on_eye_plane} vs {}",
                    b.o
                );
                // ...which is the grid offset δ scaled by f/(f − d).
                let delta = (cam.frame.to_camera_point(a.o) - pixel_point).truncate();
                let lens_point = cam.frame.to_camera_point(b.o).truncate();
                assert!((lens_point - delta * f / (f - d)).length() < 1e-5);
            }
        }
    }
}

#[test]
fn image_plane_blur_formula_matches_ray_geometry() {
    let (d, f, m) = (1.0, 2.0, 64.0);
    let cam = image_plane(d, f, m);
    for z in [1.2f32, 1.5, 3.0, 8.0, 100.0] {
        // An on-axis point at depth z; for the leftmost and rightmost
        // lens samples find the film x whose ray passes through it (the
        // crossing at depth z is affine in film x).
        let target = Vec3::new(0.0, 0.0, z);
        let film_x = |ux: f32| {
            let cross = |x: f32| {
                let r = cam.generate_ray(Vec2::new(x, 150.0), Vec2::new(ux, 0.5));
                let t = (z - cam.depth(r.o)) / r.d.dot(cam.frame.forward);
                cam.frame.to_camera_point(r.at(t)).x
            };
            let (x0, x1) = (100.0, 300.0);
            let (c0, c1) = (cross(x0), cross(x1));
            x0 + (target.x - c0) * (x1 - x0) / (c1 - c0)
        };
        let width = (film_x(1.0) - film_x(0.0)).abs();
        let formula = cam.image_plane_blur_pixels(z).unwrap();
        assert!(
            (width - formula.abs()).abs() < 1e-3 * width.max(1.0),
            "z = {z}: {width} vs {formula}"
        );
        assert_eq!(formula < 0.0, z < f);
        // Limits stated in the docs: c(d) = m, c(∞) = m·d/(f − d).
        assert!((cam.image_plane_blur_pixels(d).unwrap().abs() - m).abs() < 1e-3);
        // coc_pixels reports the square's circumscribed circle.
        assert!(
            (cam.coc_pixels(z) - std::f32::consts::SQRT_2 * formula).abs() < 1e-3 * width.max(1.0)
        );
    }
    assert!((cam.image_plane_blur_pixels(1e9).unwrap() - m * d / (f - d)).abs() < 1e-2);
}

#[test]
fn image_plane_with_zero_grid_is_a_pinhole_from_the_image_plane() {
    let cam = image_plane(1.0, 3.0, 0.0);
    let pin = cam.pinhole();
    for film in films() {
        let a = cam.generate_ray(film, Vec2::new(0.1, 0.9));
        let b = pin.generate_ray(film, Vec2::ZERO);
        assert!((a.d - b.d).length() < 1e-5);
    }
}
