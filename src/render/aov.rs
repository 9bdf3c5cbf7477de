//! Arbitrary output variables (AOVs): the extra image layers written next
//! to the beauty image for people who study defocus (docs/outputs.md).
//!
//! | AOV | EXR channels | value |
//! | --- | --- | --- |
//! | `depth` | `depth.Z` | planar depth: view-axis z of the surface, world units |
//! | `distance` | `distance` | radial distance from the lens centre, world units |
//! | `coc` | `coc` | signed circle-of-confusion diameter, pixels ([`Camera::coc_pixels_at`]: exact with tilt) |
//! | `focus` | `focus.R`, `focus.G`, `focus.B` | all-in-focus (pinhole) render of the same view |
//! | `normal` | `normal.X`, `normal.Y`, `normal.Z` | denoiser guide: mean world-space shading normal of the camera samples' first non-specular hits |
//! | `albedo` | `albedo.R`, `albedo.G`, `albedo.B` | denoiser guide: mean reflectance (in [0, 1]) of those hits times the specular chain's weight |
//! | `spp` | `spp` | camera samples taken in the pixel |
//!
//! Definitions:
//!
//! - **Geometric AOVs** (`depth`, `distance`, `coc`) come from one ray per
//!   pixel: the pinhole ray from the lens centre through the pixel centre
//!   `(x + ½, y + ½)`. They are therefore sharp (no defocus, no filter) and
//!   unambiguous: each pixel holds the geometry of one surface point. A
//!   pixel whose centre ray hits nothing has `depth = distance = +∞` and the
//!   CoC of a point at infinity (`coc_pixels(z → ∞) = 2A·H / (2f·tan(fov/2))`
//!   for a thin lens of aperture radius A focused at f, 0 for a pinhole).
//! - **CoC sign**: negative in front of the plane of focus (`z < f`),
//!   positive behind it, 0 on it.
//! - **`focus`**: the beauty render of the same scene and settings (film,
//!   filter, sampler, seed, spp, adaptive sampling) with the lens replaced by
//!   [`crate::camera::Lens::Pinhole`]; it is bit-identical to a separate render of the same
//!   scene with `model = "pinhole"`.
//! - **`normal`, `albedo`**: Open Image Denoise's guides, averaged over
//!   *all* camera samples of the pixel (the same rays as the beauty image,
//!   so they are blurred exactly like it, defocus included: what a
//!   denoiser wants). Per sample ([`super::integrator::Guide`], along the
//!   beauty's own path): through perfectly specular surfaces
//!   ([`crate::shading::material::Bsdf::is_specular`]: mirror, smooth glass
//!   and conductors) the guide passes on to the next hit, the albedo
//!   multiplied by the specular weights (mirror reflectance, Fresnel; for
//!   glass the branch sampled, without refraction's 1/η², so the mean is
//!   OIDN's "Fresnel blend of the reflected and transmitted albedos"); the
//!   first non-specular surface gives its [`crate::shading::material::Bsdf::albedo`]
//!   and its shading normal facing the ray; a ray that escapes gives the
//!   environment's radiance scaled to a largest channel of at most 1
//!   ([`super::integrator::emitter_albedo`]; 0 without environment) and
//!   normal 0; an emitter its radiance scaled the same way (0 from its
//!   back) and its normal. The chain follows at most
//!   [`super::integrator::GUIDE_MAX_SPECULAR`] specular surfaces; where it
//!   stops on one (that limit, `max_depth`, Russian roulette) the guide is
//!   that surface's own. Normals are world space, averaged, not
//!   renormalized (a pixel straddling an edge has a shorter normal).
//! - **`spp`**: the number of camera samples of the pixel; constant without
//!   adaptive sampling, the per-pixel count with it.

use crate::camera::Camera;
use crate::io::image::Layer;
use crate::scene::Scene;
use glam::Vec2;
use rayon::prelude::*;

pub use crate::scene::settings::Aov;

impl Aov {
    /// Channel names of the layer (`""`: the bare EXR channel `NAME`).
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Depth => &["Z"],
            Aov::Distance | Aov::Coc | Aov::Spp => &[""],
            Aov::Focus | Aov::Albedo => &["R", "G", "B"],
            Aov::Normal => &["X", "Y", "Z"],
        }
    }

    /// Whether the AOV needs the camera samples' first hits.
    pub fn needs_first_hits(self) -> bool {
        matches!(self, Aov::Normal | Aov::Albedo)
    }

    /// Whether the AOV comes from the pixel-centre pinhole ray.
    pub fn is_geometric(self) -> bool {
        matches!(self, Aov::Depth | Aov::Distance | Aov::Coc)
    }
}

/// A layer from per-pixel values.
pub(crate) fn layer(aov: Aov, data: Vec<f32>) -> Layer {
    Layer {
        name: aov.name().to_string(),
        channels: aov.channels().iter().map(|c| c.to_string()).collect(),
        data,
    }
}

/// The same camera with the lens replaced by a pinhole (same frame, field
/// of view and film): the camera of the `focus` AOV.
pub fn pinhole_of(camera: &Camera) -> Camera {
    camera.pinhole()
}

/// Geometry of the pinhole ray through one pixel centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CentreSample {
    /// View-axis depth, world units (+∞ for a miss).
    pub depth: f32,
    /// Distance from the lens centre, world units (+∞ for a miss).
    pub distance: f32,
    /// Signed CoC diameter, pixels.
    pub coc: f32,
}

/// The pinhole ray from the lens centre through the centre of pixel
/// `(x, y)`, and what it sees.
pub fn centre_sample(scene: &Scene, x: u32, y: u32) -> CentreSample {
    let cam = &scene.camera;
    let ray = cam.chief_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
    match scene.primitives.intersect(&ray, f32::INFINITY) {
        Some(hit) => {
            let depth = cam.depth(hit.p);
            CentreSample {
                depth,
                distance: hit.t,
                coc: cam.coc_pixels_at(cam.frame.to_camera_point(hit.p)),
            }
        }
        None => CentreSample {
            depth: f32::INFINITY,
            distance: f32::INFINITY,
            // The limit z → ∞ of the CoC formula (finite).
            coc: cam.coc_pixels(f32::MAX),
        },
    }
}

/// The geometric AOV layers (`depth`, `distance`, `coc`) among `aovs`, in
/// the order asked, computed on the current rayon pool.
pub(crate) fn geometric_layers(
    scene: &Scene,
    window: super::Window,
    aovs: &[Aov],
) -> Vec<(Aov, Layer)> {
    let wanted: Vec<Aov> = aovs.iter().copied().filter(|a| a.is_geometric()).collect();
    if wanted.is_empty() {
        return Vec::new();
    }
    let rows: Vec<Vec<CentreSample>> = (window.y0..window.y1)
        .into_par_iter()
        .map(|y| {
            (window.x0..window.x1)
                .map(|x| centre_sample(scene, x, y))
                .collect()
        })
        .collect();
    let samples: Vec<CentreSample> = rows.into_iter().flatten().collect();
    wanted
        .into_iter()
        .map(|a| {
            let data = samples
                .iter()
                .map(|s| match a {
                    Aov::Depth => s.depth,
                    Aov::Distance => s.distance,
                    Aov::Coc => s.coc,
                    Aov::Focus | Aov::Normal | Aov::Albedo | Aov::Spp => {
                        unreachable!("{} is not a geometric layer", a.name())
                    }
                })
                .collect();
            (a, layer(a, data))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for (a, n) in Aov::ALL.iter().zip(Aov::NAMES) {
            assert_eq!(a.name(), *n);
            assert_eq!(Aov::from_name(n), Some(*a));
        }
        assert_eq!(Aov::from_name("Depth"), None);
    }

    use crate::render::{self, Rendered};
    use crate::scene::build::{LoadedScene, load_scene_text};
    use glam::Vec3;

    fn load(text: &str) -> LoadedScene {
        load_scene_text(text).unwrap_or_else(|e| panic!("{e}"))
    }

    fn render_text(text: &str) -> (LoadedScene, Rendered) {
        let l = load(text);
        let r = render::render(&l.scene, &l.settings, None).unwrap();
        (l, r)
    }

    fn layer_of<'a>(r: &'a Rendered, name: &str) -> &'a Layer {
        r.layers
            .iter()
            .find(|l| l.name == name)
            .unwrap_or_else(|| panic!("no layer {name}"))
    }

    /// Camera at the origin looking down −z; a wall facing it at z = −10
    /// (albedo 0.5) and a sphere of radius 1 at (1.5, 0, −5).
    fn wall_scene(lens: &str, aovs: &str, extra: &str) -> String {
        format!(
            r#"
[film]
width = 64
height = 48
aovs = {aovs}
[render]
spp = 8
max_depth = 2
{extra}
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40
{lens}
[materials.wall]
type = "diffuse"
albedo = 0.5
[materials.ball]
type = "diffuse"
albedo = [0.8, 0.2, 0.1]
[[shapes]]
type = "quad"
corner = [-20, -20, -10]
edge_u = [40, 0, 0]
edge_v = [0, 40, 0]
material = "wall"
[[shapes]]
type = "sphere"
center = [1.5, 0, -5]
radius = 1
material = "ball"
[[lights]]
type = "directional"
direction = [0.2, -0.3, -1]
irradiance = 3
"#
        )
    }

    const THIN: &str = "[camera.lens]\nmodel = \"thin\"\naperture_radius = 0.2\nfocus_distance = 5";

    /// Depth, distance and CoC of the pixel-centre ray, computed here from
    /// first principles (ray–plane and ray–sphere intersection, thin-lens
    /// CoC `c_px = 2A·(z − f)/z / (2f·tan(fov/2)/H)`), in f64.
    /// Also returns the ray–sphere discriminant (near 0: grazing ray).
    fn expected(x: u32, y: u32) -> (f64, f64, f64, f64) {
        let (w, h) = (64.0, 48.0);
        let t = (20f64.to_radians()).tan();
        let px = 2.0 * t / h;
        let d = [
            (x as f64 + 0.5 - w / 2.0) * px,
            (h / 2.0 - (y as f64 + 0.5)) * px,
            -1.0,
        ];
        let len = (d[0] * d[0] + d[1] * d[1] + 1.0).sqrt();
        let u = [d[0] / len, d[1] / len, d[2] / len];
        // Sphere: |t·u − c|² = 1.
        let c = [1.5, 0.0, -5.0];
        let b = u[0] * c[0] + u[1] * c[1] + u[2] * c[2];
        let disc = b * b - (c[0] * c[0] + c[1] * c[1] + c[2] * c[2] - 1.0);
        let dist = if disc >= 0.0 {
            b - disc.sqrt()
        } else {
            10.0 / -u[2]
        };
        let z = dist * -u[2];
        let (a, f) = (0.2, 5.0);
        let coc = 2.0 * a * (z - f) / z / (2.0 * f * t / h);
        (z, dist, coc, disc)
    }

    #[test]
    fn depth_distance_and_coc_match_the_geometry() {
        let (_, r) = render_text(&wall_scene(THIN, r#"["depth", "distance", "coc"]"#, ""));
        let names: Vec<&str> = r.layers.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["depth", "distance", "coc"]);
        assert_eq!(layer_of(&r, "depth").channels, ["Z"]);
        assert_eq!(layer_of(&r, "coc").channels, [""]);
        let (depth, dist, coc) = (
            &layer_of(&r, "depth").data,
            &layer_of(&r, "distance").data,
            &layer_of(&r, "coc").data,
        );
        let mut on_sphere = 0;
        for y in 0..48 {
            for x in 0..64 {
                let i = (y * 64 + x) as usize;
                let (z, d, c, disc) = expected(x, y);
                // A centre ray grazing the sphere's rim is ill-conditioned
                // in f32; skip the few such pixels.
                if disc.abs() < 1e-2 {
                    continue;
                }
                if disc > 0.0 {
                    on_sphere += 1;
                }
                assert!(
                    (depth[i] as f64 - z).abs() < 1e-4 * z,
                    "depth at ({x},{y}): {} vs {z}",
                    depth[i]
                );
                assert!(
                    (dist[i] as f64 - d).abs() < 1e-4 * d,
                    "distance at ({x},{y}): {} vs {d}",
                    dist[i]
                );
                assert!(
                    (coc[i] as f64 - c).abs() < 1e-3 * c.abs().max(1.0),
                    "coc at ({x},{y}): {} vs {c}",
                    coc[i]
                );
                // Planar depth ≤ radial distance, equal on the axis only.
                assert!(depth[i] <= dist[i] * (1.0 + 1e-6));
                // In front of the focus plane (sphere front at z ≈ 4) the
                // CoC is negative, behind it positive.
                assert_eq!(coc[i] < 0.0, z < 5.0, "sign at ({x},{y})");
            }
        }
        assert!(
            on_sphere > 50,
            "the sphere covers part of the frame: {on_sphere}"
        );
    }

    #[test]
    fn misses_have_infinite_depth_and_the_coc_of_infinity() {
        let text = wall_scene(THIN, r#"["depth", "distance", "coc"]"#, "")
            .replace("corner = [-20, -20, -10]", "corner = [-0.5, -20, -10]");
        let (l, r) = render_text(&text);
        // Pixel (0, 24) looks left of the wall, at nothing.
        let i = 24 * 64;
        assert_eq!(layer_of(&r, "depth").data[i], f32::INFINITY);
        assert_eq!(layer_of(&r, "distance").data[i], f32::INFINITY);
        let coc_inf = 2.0 * 0.2 / l.scene.camera.pixel_footprint(5.0);
        assert!((layer_of(&r, "coc").data[i] - coc_inf).abs() < 1e-4 * coc_inf);
        assert!(coc_inf.is_finite() && coc_inf > 0.0);
    }

    #[test]
    fn pinhole_coc_is_zero() {
        let (_, r) = render_text(&wall_scene("", r#"["coc"]"#, ""));
        assert!(layer_of(&r, "coc").data.iter().all(|&c| c == 0.0));
    }

    #[test]
    fn focus_layer_equals_a_pinhole_render_bit_for_bit() {
        for adaptive in [false, true] {
            // Adaptive sampling replaces `spp`.
            let fix = |t: String| {
                if adaptive {
                    t.replace("spp = 8\n", "")
                } else {
                    t
                }
            };
            let extra = if adaptive {
                "adaptive = { min_spp = 4, max_spp = 32, threshold = 0.05 }"
            } else {
                ""
            };
            let thin_text = fix(wall_scene(THIN, r#"["focus", "spp"]"#, extra));
            let pin_text = fix(wall_scene(
                "[camera.lens]\nmodel = \"pinhole\"",
                "[]",
                extra,
            ));
            let (_, thin) = render_text(&thin_text);
            let (_, pin) = render_text(&pin_text);
            let focus = layer_of(&thin, "focus");
            assert_eq!(focus.channels, ["R", "G", "B"]);
            let want: Vec<f32> = pin.pixels.iter().flat_map(|c| c.to_array()).collect();
            assert!(
                focus.data == want,
                "focus layer differs from the pinhole render (adaptive: {adaptive})"
            );
            // And the defocused beauty does differ.
            assert_ne!(thin.pixels, pin.pixels);
        }
    }

    #[test]
    fn normal_and_albedo_average_the_first_hits() {
        let (_, r) = render_text(&wall_scene(THIN, r#"["normal", "albedo"]"#, ""));
        let (n, a) = (&layer_of(&r, "normal").data, &layer_of(&r, "albedo").data);
        // Top-left pixel sees only the wall (the sphere is to the right).
        for (x, y) in [(0usize, 0usize), (5, 40)] {
            let i = (y * 64 + x) * 3;
            assert!((Vec3::from_slice(&n[i..i + 3]) - Vec3::Z).length() < 1e-5);
            assert!((Vec3::from_slice(&a[i..i + 3]) - Vec3::splat(0.5)).length() < 1e-5);
        }
        // Somewhere on the sphere's blurred image the albedo is a mix of the
        // two materials.
        let mixed = (0..64 * 48).any(|p| {
            let r = a[3 * p];
            r > 0.55 && r < 0.75
        });
        assert!(mixed);
    }

    /// The mean of an RGB / XYZ layer over the pixels `x0..x1 × y0..y1`
    /// of a `w`-wide image.
    fn block_mean(data: &[f32], w: usize, (x0, x1, y0, y1): (usize, usize, usize, usize)) -> Vec3 {
        let mut sum = Vec3::ZERO;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = (y * w + x) * 3;
                sum += Vec3::from_slice(&data[i..i + 3]);
            }
        }
        sum / ((x1 - x0) * (y1 - y0)) as f32
    }

    /// Camera at the origin looking down −z at a mirror (reflectance
    /// [0.9, 0.8, 0.7]) filling the view at z = −5, facing it; behind the
    /// camera a diffuse wall at z = 3 (albedo [0.5, 0.6, 0.7]) facing −z.
    fn mirror_scene(max_depth: i32) -> String {
        format!(
            r#"
[film]
width = 16
height = 12
aovs = ["albedo", "normal"]
[render]
spp = 4
max_depth = {max_depth}
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 30
[materials.m]
type = "mirror"
reflectance = [0.9, 0.8, 0.7]
[materials.wall]
type = "diffuse"
albedo = [0.5, 0.6, 0.7]
[[shapes]]
type = "quad"
corner = [-20, -20, -5]
edge_u = [40, 0, 0]
edge_v = [0, 40, 0]
material = "m"
[[shapes]]
type = "quad"
corner = [-20, -20, 3]
edge_u = [0, 40, 0]
edge_v = [40, 0, 0]
material = "wall"
[[lights]]
type = "point"
position = [0, 0, -1]
intensity = 1
"#
        )
    }

    /// Through a perfect mirror the guides are those of the surface it
    /// shows: albedo = mirror reflectance × wall albedo, the wall's normal
    /// (facing the reflected ray, +z toward the wall is −z). Exact: every
    /// sample follows the same chain.
    #[test]
    fn a_mirror_passes_the_guides_on_to_the_wall_it_shows() {
        let (_, r) = render_text(&mirror_scene(8));
        let (a, n) = (&layer_of(&r, "albedo").data, &layer_of(&r, "normal").data);
        let want = Vec3::new(0.9 * 0.5, 0.8 * 0.6, 0.7 * 0.7);
        for p in 0..16 * 12 {
            let (ap, np) = (Vec3::from_slice(&a[3 * p..]), Vec3::from_slice(&n[3 * p..]));
            assert!((ap - want).abs().max_element() < 1e-6, "albedo {ap} at {p}");
            assert!((np - Vec3::NEG_Z).length() < 1e-5, "normal {np} at {p}");
        }
    }

    /// Where the path ends on the mirror (`max_depth = 1`: no bounce), the
    /// guide is the mirror's own: its reflectance and normal (+z).
    #[test]
    fn a_specular_chain_cut_short_keeps_the_last_specular_surface() {
        let (_, r) = render_text(&mirror_scene(1));
        let (a, n) = (&layer_of(&r, "albedo").data, &layer_of(&r, "normal").data);
        let p = 6 * 16 + 8;
        assert!((Vec3::from_slice(&a[3 * p..]) - Vec3::new(0.9, 0.8, 0.7)).length() < 1e-6);
        assert!((Vec3::from_slice(&n[3 * p..]) - Vec3::Z).length() < 1e-5);
    }

    /// A slab of smooth glass (ior 1.5, 0.1 thick) over a diffuse floor
    /// (albedo c = [0.8, 0.4, 0.2]), seen from straight above with a
    /// narrow field (incidence under 3°). The guide follows the sampled
    /// branch (reflection with probability F, refraction 1 − F, weights
    /// without the 1/η² of radiance), so its mean is the Fresnel blend:
    /// light reflected off the top escapes to a sky without environment
    /// (albedo 0); the rest reaches the floor after any even number of
    /// reflections inside, `E[albedo] = c·T²/(1 − F²)` with
    /// F = ((η−1)/(η+1))² = 0.04, T = 1 − F (0.923 c); the normal's mean is
    /// the floor's +y times the same probability. 256 camera samples per
    /// pixel over 48 central pixels: the standard error of the block mean
    /// is about 0.2 % of c; the tolerance is 1 %.
    #[test]
    fn glass_over_a_coloured_floor_gives_the_fresnel_blend_of_what_it_shows() {
        let text = r#"
[film]
width = 8
height = 6
aovs = ["albedo", "normal"]
[render]
spp = 256
max_depth = 12
sampler = "independent"
[camera]
position = [0, 5, 0]
look_at = [0, 0, 0]
up = [0, 0, -1]
fov = 6
[materials.glass]
type = "glass"
ior = 1.5
[materials.floor]
type = "diffuse"
albedo = [0.8, 0.4, 0.2]
[[shapes]]
type = "quad"
corner = [-5, 0.5, -5]
edge_u = [0, 0, 10]
edge_v = [10, 0, 0]
material = "glass"
[[shapes]]
type = "quad"
corner = [-5, 0.4, -5]
edge_u = [10, 0, 0]
edge_v = [0, 0, 10]
material = "glass"
[[shapes]]
type = "quad"
corner = [-5, 0, -5]
edge_u = [0, 0, 10]
edge_v = [10, 0, 0]
material = "floor"
[[lights]]
type = "point"
position = [0, 3, 0]
intensity = 1
"#;
        let (_, r) = render_text(text);
        let (a, n) = (&layer_of(&r, "albedo").data, &layer_of(&r, "normal").data);
        let f = 0.04f32;
        let p_floor = (1.0 - f) * (1.0 - f) / (1.0 - f * f);
        let c = Vec3::new(0.8, 0.4, 0.2);
        let block = (0, 8, 0, 6);
        let (am, nm) = (block_mean(a, 8, block), block_mean(n, 8, block));
        eprintln!(
            "glass over floor: albedo {am}, want {}; normal {nm}",
            c * p_floor
        );
        assert!(((am - c * p_floor) / c).abs().max_element() < 0.01, "{am}");
        assert!((nm - Vec3::Y * p_floor).length() < 0.01, "{nm}");
    }

    /// A ray that escapes sees the environment: albedo = its radiance
    /// scaled to a largest channel of 1 ([2, 1, 0.5] → [1, 0.5, 0.25]),
    /// or the radiance itself when it is at most 1; normal 0. A visible
    /// emitter likewise (radiance 5 → 1).
    #[test]
    fn escaping_rays_and_emitters_give_their_colour_at_most_1() {
        let scene = |env: &str| {
            format!(
                r#"
[film]
width = 8
height = 6
aovs = ["albedo", "normal"]
[render]
spp = 4
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 30
[materials.e]
type = "emissive"
radiance = 5
[[shapes]]
type = "quad"
corner = [-20, -20, -5]
edge_u = [20, 0, 0]
edge_v = [0, 40, 0]
material = "e"
[[lights]]
type = "environment"
radiance = {env}
"#
            )
        };
        for (env, want) in [
            ("[2, 1, 0.5]", Vec3::new(1.0, 0.5, 0.25)),
            ("[0.5, 0.25, 0.1]", Vec3::new(0.5, 0.25, 0.1)),
        ] {
            let (_, r) = render_text(&scene(env));
            let (a, n) = (&layer_of(&r, "albedo").data, &layer_of(&r, "normal").data);
            // Right half: the sky; left half: the emitter (radiance 5).
            let sky = 3 * (2 * 8 + 7);
            assert!(
                (Vec3::from_slice(&a[sky..]) - want).length() < 1e-6,
                "{env}"
            );
            assert_eq!(Vec3::from_slice(&n[sky..]), Vec3::ZERO);
            let lamp = 3 * (2 * 8);
            assert!((Vec3::from_slice(&a[lamp..]) - Vec3::ONE).length() < 1e-6);
            assert!((Vec3::from_slice(&n[lamp..]) - Vec3::Z).length() < 1e-5);
        }
    }

    #[test]
    fn spp_layer_is_constant_without_adaptive() {
        let (_, r) = render_text(&wall_scene("", r#"["spp"]"#, ""));
        assert!(layer_of(&r, "spp").data.iter().all(|&v| v == 8.0));
        assert!(r.spp.iter().all(|&v| v == 8));
    }
}
