//! `lens_light_sampling = "auto"`: which area lights lens light sampling
//! ([`crate::render::integrator::connect_lens`]) is worth its cost for, decided
//! once per light at scene build from the geometry
//! ([`crate::scene::LensLight::gains`]).

use crate::camera::{Camera, Lens};
use glam::Vec3;

/// `lens_light_sampling = "auto"` picks a light when its
/// [`lens_footprint_ratio`] is at most this (dimensionless): its image
/// radius is at most this many times its circle of confusion's radius.
///
/// Why: a pixel gains from the connection only where it sees the light
/// through part of the aperture, which is the band of width 2·CoC radius
/// around the light's image edge; for a disc light of image radius `R`
/// and CoC radius `c` (ratio `ρ = R/c`) that band holds `4ρ/(1 + ρ)²` of
/// its blurred image (all of it for `ρ ≤ 1`, 0.64 at 4, 0.33 at 10),
/// while every pixel of the image pays for the connections. Chosen from
/// measurements (docs/sampling.md, "Lens light sampling per light").
pub const LENS_AUTO_MAX_RATIO: f32 = 2.0;

/// The criterion of `lens_light_sampling = "auto"` for a light of size
/// `size` (world units, a radius) centred at `center_camera` (camera
/// space): its footprint on the lens, seen from the focal point `P` of
/// its centre's film position, over the aperture's radius,
///
/// `ρ = size·|P| / (|c − P|·A)`, with `A = aperture_radius·√aspect`
/// (world units; the radius of a disc of the aperture's area for the
/// circle and polygons),
///
/// dimensionless. It is equally the light's image radius over its circle
/// of confusion's radius on the film (untilted: `size·F / (A·|z − F|)`,
/// `z` the light's depth, `F` the focus distance; both in world units):
/// small for a small light far from the plane of focus (it opens into a
/// bokeh disc that lens sampling fills slowly, and the connection cleans),
/// large for a big emitter or one near focus (every pixel of its image but
/// a thin rim sees it through the whole aperture, and lens sampling alone
/// is as good). `f32::INFINITY` when `P` lies within `size` of the centre
/// (the light is in focus), when the centre is not in front of the lens,
/// and for lens models without a thin-lens aperture; where a tilted plane
/// of focus is at infinity for that direction, `size / A`.
pub fn lens_footprint_ratio(camera: &Camera, center_camera: Vec3, size: f32) -> f32 {
    let Lens::Thin(t) = camera.lens() else {
        return f32::INFINITY;
    };
    let a = t.aperture_radius() * t.options().aspect.sqrt();
    if center_camera.z <= 0.0 || a <= 0.0 {
        return f32::INFINITY;
    }
    let Some(p) = t.focal_point(center_camera / center_camera.z) else {
        return size / a;
    };
    let d = (center_camera - p).length();
    if d <= size {
        return f32::INFINITY;
    }
    size * p.length() / (d * a)
}

#[cfg(test)]
mod tests {
    use crate::scene::build::load_scene_text;

    /// A scene with a camera at the origin looking down −z, thin lens of
    /// aperture radius `a` focused at `focus`, and emissive spheres
    /// `(centre, radius)`.
    fn scene(a: f32, focus: f32, spheres: &[([f32; 3], f32)]) -> crate::scene::Scene {
        let mut text = format!(
            "[film]\nwidth = 64\nheight = 48\n[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nfov = 40\n[camera.lens]\naperture_radius = {a}\nfocus_distance = {focus}\n[materials.e]\ntype = \"emissive\"\nradiance = 5\n"
        );
        for (c, r) in spheres {
            text += &format!(
                "[[shapes]]\ntype = \"sphere\"\ncenter = [{}, {}, {}]\nradius = {r}\nmaterial = \"e\"\n",
                c[0], c[1], c[2]
            );
        }
        load_scene_text(&text).unwrap().scene
    }

    /// The ratio against its closed form for an untilted lens,
    /// `r·F / (A·|z − F|)`, on and off the axis (where the chief ray's
    /// lengths give the same ratio as the depths), in front of and behind
    /// the plane of focus; and the decision: a small light far out of
    /// focus is picked, a big one, one in focus and a small one near focus
    /// are not.
    #[test]
    fn footprint_ratio_is_image_over_blur_and_decides() {
        let s = scene(
            0.2,
            4.0,
            &[
                ([0.0, 0.0, -20.0], 0.1), // small, far behind focus
                ([1.0, 0.5, -1.5], 0.02), // small, in front of focus
                ([0.0, 0.0, -12.0], 2.0), // big, far
                ([0.5, 0.0, -4.0], 0.3),  // in focus
                ([0.0, 0.0, -4.6], 0.1),  // small, near focus
            ],
        );
        let want = |z: f32, r: f32| r * 4.0 / (0.2 * (z - 4.0).abs());
        let ll = &s.lens_lights;
        assert_eq!(ll.len(), 5);
        let rho: Vec<f32> = ll.iter().map(|l| l.footprint_ratio).collect();
        eprintln!("footprint ratios {rho:?}");
        for (k, z, r) in [
            (0, 20.0, 0.1),
            (1, 1.5, 0.02),
            (2, 12.0, 2.0),
            (4, 4.6, 0.1),
        ] {
            let w = want(z, r);
            assert!(
                (rho[k] / w - 1.0).abs() < 1e-4,
                "light {k}: {} vs {w}",
                rho[k]
            );
        }
        assert_eq!(rho[3], f32::INFINITY);
        let gains: Vec<bool> = ll.iter().map(|l| l.gains).collect();
        assert_eq!(gains, [true, true, false, false, false]);
        // Only the picked lights are in the "auto" selection.
        let sel = s.lens_selection(true).unwrap();
        for (k, l) in ll.iter().enumerate() {
            assert_eq!(sel.pmf(k) > 0.0, l.gains, "light {k}");
        }
    }

    /// No light gains: no "auto" selection at all (the render then skips
    /// lens light sampling, at no cost); the all-lights one stays.
    #[test]
    fn no_auto_selection_without_small_lights() {
        let s = scene(
            0.05,
            8.0,
            &[([0.0, 0.0, -10.0], 1.0), ([2.0, 1.0, -6.0], 0.8)],
        );
        assert!(s.lens_lights.iter().all(|l| !l.gains));
        assert!(s.lens_selection(true).is_none());
        assert!(s.lens_selection(false).is_some());
    }

    /// A thin strip light counts by its width, not its length: a 4 × 0.02
    /// quad far out of focus is picked although its bounding sphere is
    /// large next to the blur.
    #[test]
    fn strip_light_is_sized_by_its_area() {
        let text = "[film]\nwidth = 64\nheight = 48\n[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nfov = 40\n[camera.lens]\naperture_radius = 0.2\nfocus_distance = 2\n[materials.e]\ntype = \"emissive\"\nradiance = 5\n[[shapes]]\ntype = \"quad\"\ncorner = [-2, 0, -12]\nedge_u = [4, 0, 0]\nedge_v = [0, 0.02, 0]\nmaterial = \"e\"\n";
        let s = load_scene_text(text).unwrap().scene;
        let l = &s.lens_lights[0];
        // Bounding radius 2 would give 2·2/(0.2·10) = 2: just at the
        // limit; the sphere of its area (√(0.08/4π) = 0.080) gives 0.080.
        let want = (0.08f32 / (4.0 * std::f32::consts::PI)).sqrt() * 2.0 / (0.2 * 10.0);
        assert!(
            (l.footprint_ratio / want - 1.0).abs() < 1e-3,
            "{}",
            l.footprint_ratio
        );
        assert!(l.gains);
    }
}
