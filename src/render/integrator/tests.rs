//! The integrator's tests: each estimator against physics (analytic
//! answers, invariants, brute-force references).

use super::*;
use crate::sampling::sampler::{Sampler, SamplerKind};
use crate::scene::build::load_scene_text;
use crate::shading::light::luminance;

/// The per-film-position cull of lens lights is conservative: wherever
/// the line from a lens point through a film position's focal point
/// meets a light's bounding sphere in front of the lens, that light is
/// kept (a grid of film positions × a grid of lens points, five lights
/// in and out of the frame, in front of and behind the plane of focus,
/// with an anamorphic aperture).
#[test]
fn lens_cull_keeps_every_light_the_aperture_can_see() {
    let mut text = String::from(
        r#"
[film]
width = 40
height = 30
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40
[camera.lens]
aperture_radius = 0.3
focus_distance = 3
aspect = 1.5
[materials.e]
type = "emissive"
radiance = 5
"#,
    );
    for c in [
        "[0, 0, -8]",
        "[2, 1, -5]",
        "[-1, -0.5, -1.5]",
        "[6, 0, -2]",
        "[0.3, 0.2, -3]",
    ] {
        text += &format!(
            "[[shapes]]\ntype = \"sphere\"\ncenter = {c}\nradius = 0.25\nmaterial = \"e\"\n"
        );
    }
    let l = load_scene_text(&text).unwrap();
    let scene = &l.scene;
    let cam = &scene.camera;
    assert_eq!(scene.lens_lights.len(), 5);
    let reach = cam.lens_reach();
    let (mut kept, mut seen) = (0usize, 0usize);
    for fy in 0..15 {
        for fx in 0..20 {
            let film = glam::Vec2::new(fx as f32 * 2.0 + 0.5, fy as f32 * 2.0 + 0.5);
            let focal = cam.lens_focal_point(film).unwrap();
            let (mask, total) = lens_cull(scene, focal, 0.0, false);
            let w = |k: usize| mask >> k & 1 == 1;
            let sum: f32 = (0..scene.lens_lights.len())
                .filter(|&k| w(k))
                .map(|k| scene.lens_lights[k].weight)
                .sum();
            assert_eq!(total, sum);
            let pc = cam.frame.to_camera_point(focal);
            for (k, ll) in scene.lens_lights.iter().enumerate() {
                let cc = cam.frame.to_camera_point(ll.center);
                // Does some lens point's line through P meet the sphere?
                let mut hit = false;
                for j in 0..15 {
                    for i in 0..15 {
                        // Points of the elliptical aperture.
                        let a = glam::Vec2::new(i as f32 / 7.0 - 1.0, j as f32 / 7.0 - 1.0);
                        if a.length() > 1.0 {
                            continue;
                        }
                        let lp = glam::Vec3::new(a.x * reach, a.y * reach / 1.5, 0.0);
                        let d = (pc - lp).normalize();
                        let t = d.dot(cc - lp);
                        let miss = (cc - lp - d * t).length();
                        hit |= t > 0.0 && miss <= ll.radius;
                    }
                }
                if hit {
                    seen += 1;
                    assert!(w(k), "light {k} culled at film {film}");
                }
                kept += w(k) as usize;
            }
        }
    }
    // It does cull: far fewer kept than all (5 per film position).
    eprintln!(
        "lens cull: {seen} visible pairs, {kept} kept of {}",
        300 * 5
    );
    assert!(seen > 50 && kept < 300 * 5 / 2, "{seen} {kept}");
}

/// A diffuse floor (albedo 0.5) seen from above, a reflecting wall
/// beside it (x = 3, facing −x) and a small bright sphere light
/// (radiance 2000, radius 0.15) between them, both outside the view:
/// the floor's light by way of the wall (floor → wall → light, 3
/// segments, found only by BSDF sampling when the wall is a mirror) is
/// the classic firefly. `wall` is the wall's material table.
fn caustic_scene(wall: &str, render: &str) -> String {
    format!(
        r#"
[film]
width = 48
height = 32
[render]
max_depth = 6
{render}
[camera]
position = [0, 2.5, 6]
look_at = [0, 0, 0]
fov = 25
[materials.floor]
type = "diffuse"
albedo = 0.5
[materials.wall]
{wall}
[materials.lamp]
type = "emissive"
radiance = 2000
[[shapes]]
type = "quad"
corner = [-6, 0, -6]
edge_u = [0, 0, 12]
edge_v = [12, 0, 0]
material = "floor"
[[shapes]]
type = "quad"
corner = [3, 0, -3]
edge_u = [0, 2.5, 0]
edge_v = [0, 0, 6]
material = "wall"
[[shapes]]
type = "sphere"
center = [2.4, 1.2, 0]
radius = 0.15
material = "lamp"
"#
    )
}

const MIRROR_WALL: &str = "type = \"mirror\"\nreflectance = 0.9";

/// `clamp_indirect = X` bounds every camera sample's indirect part
/// (its paths of 3 or more segments) by X per channel and leaves its
/// direct part (the same sample traced to 2 segments) bit for bit;
/// a sample whose indirect light is at most X is unchanged. 48×32
/// pixels × 16 samples, independent sampler.
#[test]
fn clamp_indirect_bounds_each_samples_indirect_part() {
    let l = load_scene_text(&caustic_scene(MIRROR_WALL, "")).unwrap();
    let scene = &l.scene;
    let sampler = Sampler::new(SamplerKind::Independent, 16, 3);
    let x = 1.0f32;
    let trace_with = |px: u32, py: u32, i: u32, opts: PathOptions| {
        let mut s = sampler.start(px, py, i);
        let film = glam::Vec2::new(px as f32, py as f32) + s.pixel_2d();
        let (ray, _) = scene.camera.generate_ray_weighted(film, s.lens_2d());
        trace(scene, ray, &mut s, &opts, None).radiance
    };
    let clamped_opts = PathOptions {
        clamp_indirect: Some(x),
        ..PathOptions::depth(6)
    };
    let (mut clamped, mut total) = (0, 0);
    for py in 0..32 {
        for px in 0..48 {
            for i in 0..16 {
                let direct = trace_with(px, py, i, PathOptions::depth(2));
                let full = trace_with(px, py, i, PathOptions::depth(6));
                let c = trace_with(px, py, i, clamped_opts);
                let indirect = c - direct;
                assert!(
                    indirect.max_element() <= x * (1.0 + 1e-5) + 1e-6,
                    "({px},{py}) #{i}: indirect {indirect} above {x}"
                );
                assert!(indirect.min_element() >= -1e-4 * direct.max_element().max(1.0));
                assert!((c - full).max_element() <= 1e-4 * full.max_element().max(1.0));
                if (full - direct).max_element() <= x * 0.999 {
                    assert!((c - full).abs().max_element() <= 1e-5 * full.max_element());
                } else {
                    clamped += 1;
                }
                total += 1;
            }
        }
    }
    eprintln!("clamp_indirect = {x}: {clamped} of {total} samples clamped");
    assert!(clamped > 10, "the test scene has indirect light above {x}");
}

/// The clamp's effect on the caustic scene (64 samples per pixel,
/// sobol): the indirect part of each pixel (the image minus the same
/// render to 2 segments, which has the same direct part) is at most X
/// (each sample's is), where the fireflies took it far above; the
/// image mean changes by the bias the clamp adds, never upward
/// (measured, printed: mean luminance change and brightest indirect
/// pixel for X = 1 and X = 10; bounded here to [−50 %, 0]). Measured:
/// X = 10 takes the mean from 1.737 to 1.339 (−22.9 %) and the
/// brightest indirect pixel from 28.1 to 0.48: in this scene nearly all
/// of the light by way of the mirror comes as fireflies.
#[test]
fn clamp_indirect_removes_fireflies_and_its_bias_is_measured() {
    let render_depth = |extra: &str, depth: &str| {
        let text = caustic_scene(MIRROR_WALL, &format!("spp = 64\n{extra}"))
            .replace("max_depth = 6", depth);
        let l = load_scene_text(&text).unwrap();
        crate::render::render(&l.scene, &l.settings, None).unwrap()
    };
    let render_with = |extra: &str| render_depth(extra, "max_depth = 6");
    let direct = render_depth("", "max_depth = 2").pixels;
    let stats = |r: &crate::render::Rendered| {
        let n = r.pixels.len() as f64;
        let mean = r.pixels.iter().map(|c| luminance(*c) as f64).sum::<f64>() / n;
        let indirect = (r.pixels.iter().zip(&direct))
            .map(|(p, d)| (*p - *d).max_element())
            .fold(0.0f32, f32::max);
        (mean, indirect)
    };
    let (m0, max0) = stats(&render_with(""));
    let mut last = 0.0;
    for x in [10.0, 1.0] {
        let (m1, max1) = stats(&render_with(&format!("clamp_indirect = {x}")));
        let change = (m1 - m0) / m0;
        eprintln!(
            "clamp_indirect = {x}: mean luminance {m0:.4} -> {m1:.4} ({:+.2} %), brightest indirect pixel {max0:.2} -> {max1:.2}",
            100.0 * change
        );
        assert!(max1 <= x * (1.0 + 1e-4), "indirect {max1} above {x}");
        assert!(max0 > 3.0 * max1, "fireflies: {max0} -> {max1}");
        assert!((-0.5..=0.0).contains(&change), "mean change {change}");
        assert!(change <= last, "a lower clamp takes more");
        last = change;
    }
}

/// `filter_glossy` on the caustic scene with a glossy metal wall
/// (principled, metallic 1, roughness 0.05): the variance of a pixel's
/// estimate, measured as half the mean squared difference of two
/// renders with different seeds (16 samples per pixel, independent
/// sampler, 48×32 pixels), drops at least 4-fold with
/// `filter_glossy = 0.5` (measured: 22.8 → 1.84, 12×; 0.3: 2.4×; 0.7:
/// 53×; printed with the mean's change, the bias, which at 16 spp is
/// itself noisy). `filter_glossy = 0` changes nothing, bit for bit.
#[test]
fn filter_glossy_reduces_the_variance_of_caustics() {
    let wall = "type = \"principled\"\nbase_color = 0.9\nmetallic = 1\nroughness = 0.05";
    let render_with = |extra: &str, seed: u32| {
        let r = format!("spp = 16\nsampler = \"independent\"\nseed = {seed}\n{extra}");
        let l = load_scene_text(&caustic_scene(wall, &r)).unwrap();
        crate::render::render(&l.scene, &l.settings, None).unwrap()
    };
    let variance = |extra: &str| {
        let (a, b) = (render_with(extra, 1), render_with(extra, 2));
        let msd: f64 = a
            .pixels
            .iter()
            .zip(&b.pixels)
            .map(|(p, q)| ((luminance(*p) - luminance(*q)) as f64).powi(2))
            .sum::<f64>()
            / a.pixels.len() as f64;
        let mean =
            a.pixels.iter().map(|c| luminance(*c) as f64).sum::<f64>() / a.pixels.len() as f64;
        (msd / 2.0, mean)
    };
    let (v0, m0) = variance("");
    for r in [0.3, 0.5, 0.7] {
        let (v1, m1) = variance(&format!("filter_glossy = {r}"));
        eprintln!(
            "filter_glossy = {r}: pixel variance {v0:.4} -> {v1:.4} ({:.1}x lower), mean {m0:.4} -> {m1:.4} ({:+.2} %)",
            v0 / v1,
            100.0 * (m1 - m0) / m0
        );
        if r == 0.5 {
            assert!(v1 * 4.0 < v0, "variance {v0} -> {v1}");
        }
    }
    let plain = render_with("", 1);
    let zero = render_with("filter_glossy = 0", 1);
    assert!(plain.pixels == zero.pixels);
}

/// `filter_glossy` widens lobes only after a blurry bounce: what the
/// camera sees through a near-specular glass sphere (rough dielectric,
/// roughness 0.05) in front of a checker wall keeps its detail. Same
/// seed and samples with and without `filter_glossy = 0.5`: the
/// pixels through the sphere differ by a relMSE under 1e-2 (measured
/// 3.3e-3; widening every lobe after the first non-delta bounce, as
/// before [`equivalent_roughness`], frosted the sphere: 0.54). The
/// equivalent roughness of a Lambertian bounce is at least 0.7.
#[test]
fn filter_glossy_keeps_what_is_seen_through_sharp_glass_sharp() {
    assert!(equivalent_roughness(1.0 / std::f32::consts::PI) > 0.7);
    let alpha = 0.05f32 * 0.05;
    let peak = 1.0 / (4.0 * std::f32::consts::PI * alpha * alpha);
    assert!((equivalent_roughness(peak) - 0.05).abs() < 1e-4);
    let text = |extra: &str| {
        format!(
            r#"
[film]
width = 40
height = 40
[render]
spp = 16
seed = 3
max_depth = 8
{extra}
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
fov = 20
[textures.checks]
type = "solid_checker"
even = 0.9
odd = 0.05
scale = 0.25
[materials.wall]
type = "diffuse"
albedo = "checks"
[materials.glass]
type = "rough_dielectric"
ior = 1.5
roughness = 0.05
[[shapes]]
type = "sphere"
center = [0, 0, 0]
radius = 0.6
material = "glass"
[[shapes]]
type = "quad"
corner = [-6, -6, -3]
edge_u = [12, 0, 0]
edge_v = [0, 12, 0]
material = "wall"
[[lights]]
type = "environment"
radiance = 1.0
"#
        )
    };
    let render = |extra: &str| {
        let l = load_scene_text(&text(extra)).unwrap();
        crate::render::render(&l.scene, &l.settings, None).unwrap()
    };
    let (plain, filtered) = (render(""), render("filter_glossy = 0.5"));
    // The pixels whose centre sees the sphere (radius 0.6 at distance
    // 4 in a 20° field: about 17 pixels across).
    let (mut sum, mut n) = (0.0f64, 0);
    for y in 0..40 {
        for x in 0..40 {
            let (dx, dy) = (x as f32 + 0.5 - 20.0, y as f32 + 0.5 - 20.0);
            if dx * dx + dy * dy > 6.0 * 6.0 {
                continue;
            }
            let (a, b) = (plain.pixels[y * 40 + x], filtered.pixels[y * 40 + x]);
            for c in 0..3 {
                sum += f64::from((a[c] - b[c]).powi(2) / (b[c] * b[c] + 0.01));
            }
            n += 3;
        }
    }
    let rel = sum / f64::from(n);
    eprintln!("through the sphere: relMSE plain vs filter_glossy = 0.5: {rel:.2e}");
    assert!(rel < 1e-2, "relMSE {rel}");
}

/// The albedo guide with lens light sampling: a small lamp far behind
/// the plane of focus opens into a bokeh disc; the guide's estimate
/// (the camera ray's emitter albedo MIS-weighted, plus the
/// connection's share) has the mean of the plain lens-sampled one
/// (sum over the image within 2 %, 256 spp each; measured 0.005 %)
/// and, over the disc, a lower variance between two seeds (measured
/// 16× lower; asserted 4×).
#[test]
fn the_albedo_guide_of_a_bokeh_disc_is_unbiased_and_cleaner_with_lens_light_sampling() {
    let text = |lls: &str, seed: u32| {
        format!(
            r#"
[film]
width = 32
height = 32
aovs = ["albedo"]
[render]
spp = 256
seed = {seed}
lens_light_sampling = {lls}
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 30
[camera.lens]
aperture_radius = 0.2
focus_distance = 2.0
[materials.lamp]
type = "emissive"
radiance = [50, 30, 10]
[materials.wall]
type = "diffuse"
albedo = 0.2
[[shapes]]
type = "sphere"
center = [0, 0, -12]
radius = 0.05
material = "lamp"
[[shapes]]
type = "quad"
corner = [-20, -20, -14]
edge_u = [40, 0, 0]
edge_v = [0, 40, 0]
material = "wall"
"#
        )
    };
    let albedo = |lls: &str, seed: u32| {
        let l = load_scene_text(&text(lls, seed)).unwrap();
        let r = crate::render::render(&l.scene, &l.settings, None).unwrap();
        crate::io::denoised::layer_rgb(&r.layers, "albedo").unwrap()
    };
    let sum = |v: &[Vec3]| v.iter().map(|c| f64::from(c.x)).sum::<f64>();
    // Pixels whose guide differs from the wall's: the disc.
    let disc = |v: &[Vec3]| -> Vec<usize> {
        (0..v.len())
            .filter(|&i| (v[i].x - 0.2).abs() > 1e-3)
            .collect()
    };
    let var = |a: &[Vec3], b: &[Vec3], px: &[usize]| {
        px.iter()
            .map(|&i| f64::from(a[i].x - b[i].x).powi(2))
            .sum::<f64>()
            / 2.0
    };
    let (on1, on2) = (albedo("true", 1), albedo("true", 2));
    let (off1, off2) = (albedo("false", 1), albedo("false", 2));
    let px = disc(&off1);
    assert!(px.len() > 20, "the lamp's disc covers {} pixels", px.len());
    let (m_on, m_off) = (sum(&on1) + sum(&on2), sum(&off1) + sum(&off2));
    let (v_on, v_off) = (var(&on1, &on2, &px), var(&off1, &off2, &px));
    eprintln!(
        "albedo guide: sum {m_on:.3} (lens light sampling) vs {m_off:.3}; variance over the disc {v_on:.3e} vs {v_off:.3e}"
    );
    assert!(((m_on - m_off) / m_off).abs() < 0.02, "{m_on} vs {m_off}");
    assert!(4.0 * v_on < v_off, "variance {v_on} vs {v_off}");
}

/// Irradiance at `x` (normal `ng`) by next-event estimation alone:
/// `sample_light` over an `n × n` grid of light points, the light tree's
/// choice by a rank-1 sequence decorrelated from them, each sample's
/// shadow ray traced. Grey light: channel r.
fn nee_irradiance(scene: &crate::scene::Scene, x: Vec3, ng: Vec3, n: usize) -> f64 {
    let mut nee = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            let u = glam::Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let u_select = ((j * n + i) as f64 * 0.618_033_988_749_895).fract() as f32;
            if let Some(ls) = sample_light(scene, x, ng, u_select, u)
                && !scene.primitives.occluded(&ls.shadow, ls.shadow_t)
            {
                nee += (ls.li.x * ng.dot(ls.wi).max(0.0) / ls.pdf) as f64;
            }
        }
    }
    nee / (n * n) as f64
}

/// Irradiance at `x` (normal `ng`) the path tracer's hit side sees:
/// `m × m` cosine-weighted rays that evaluate the emission of the front
/// face they hit, texture included. Grey light: channel r.
fn hit_irradiance(scene: &crate::scene::Scene, x: Vec3, ng: Vec3, m: usize) -> f64 {
    let frame = crate::geometry::Frame::from_normal(ng);
    let mut hits = 0.0f64;
    for j in 0..m {
        for i in 0..m {
            let u = glam::Vec2::new((i as f32 + 0.5) / m as f32, (j as f32 + 0.5) / m as f32);
            let d = frame.to_world(crate::sampling::warp::square_to_cosine_hemisphere(u));
            let Some(h) = scene.primitives.intersect(&Ray { o: x, d }, f32::INFINITY) else {
                continue;
            };
            if h.ng.dot(d) >= 0.0 {
                continue;
            }
            let tc = TexCoord {
                uv: h.uv,
                uv1: h.uv1,
                p_world: h.p,
                p_object: h.p_object,
            };
            let mat = &scene.materials[scene.shapes[h.shape as usize].material as usize];
            if let Some(le) = mat.emission(|t| scene.texture(t, &tc)) {
                hits += le.x as f64;
            }
        }
    }
    std::f64::consts::PI * hits / (m * m) as f64
}

/// Irradiance at the origin (normal +y) from the scene's light, both
/// ways: [`nee_irradiance`] and [`hit_irradiance`], 384² samples each.
fn irradiance_both_ways(text: &str) -> (f32, f32) {
    let scene = load_scene_text(text)
        .unwrap_or_else(|e| panic!("{e}"))
        .scene;
    let (x, ng) = (Vec3::ZERO, Vec3::Y);
    (
        nee_irradiance(&scene, x, ng, 384) as f32,
        hit_irradiance(&scene, x, ng, 384) as f32,
    )
}

/// Light sampling evaluates a textured emitter at the sampled point (its
/// uv and object-space position), as a hit there does: NEE and the hit
/// side agree within 2 % for a checker-textured `emissive` quad, a
/// `principled` sphere with a textured emission (solid-angle sampling)
/// and an inline mesh with uvs, and for a solid checker in object space
/// on a moved quad. (Evaluated at uv 0, as before, the quad's NEE was
/// 1.94× the hit side's.)
#[test]
fn textured_emitters_are_light_sampled_where_they_are_hit() {
    let checker = "[textures.c]\ntype = \"checker\"\neven = 4\nodd = 0\nscale = 3\n";
    let cases = [
        (
            "emissive quad, checker in uv",
            format!(
                "{checker}[materials.e]\ntype = \"emissive\"\nradiance = \"c\"\n\
                 [[shapes]]\ntype = \"quad\"\ncorner = [-0.7, 1, -1.3]\nedge_u = [2, 0, 0]\n\
                 edge_v = [0, 0, 2]\nmaterial = \"e\"\n"
            ),
        ),
        (
            "principled sphere, textured emission",
            format!(
                "{checker}[materials.e]\ntype = \"principled\"\nbase_color = 0\n\
                 emission = \"c\"\nemission_strength = 2\n\
                 [[shapes]]\ntype = \"sphere\"\ncenter = [0.3, 2, 0.2]\nradius = 0.6\nmaterial = \"e\"\n"
            ),
        ),
        (
            "inline mesh with uvs",
            format!(
                "{checker}[materials.e]\ntype = \"emissive\"\nradiance = \"c\"\n\
                 [[shapes]]\ntype = \"mesh\"\n\
                 positions = [[-1, 1, -1], [1.5, 1, -1], [1.5, 1, 1], [-1, 1, 1]]\n\
                 indices = [[0, 1, 2], [0, 2, 3]]\n\
                 uvs = [[0, 0], [0.9, 0], [0.9, 0.7], [0, 0.7]]\nmaterial = \"e\"\n"
            ),
        ),
        (
            "solid checker in object space, moved quad",
            "[textures.c]\ntype = \"solid_checker\"\neven = 4\nodd = 0\nscale = 1.5\nspace = \"object\"\n\
             [materials.e]\ntype = \"emissive\"\nradiance = \"c\"\n\
             [[shapes]]\ntype = \"quad\"\ncorner = [-1, 0, -1]\nedge_u = [2, 0, 0]\n\
             edge_v = [0, 0, 2]\nmaterial = \"e\"\ntranslate = [0.2, 1, 0.1]\n"
                .to_string(),
        ),
    ];
    for (name, text) in cases {
        let (nee, hit) = irradiance_both_ways(&text);
        let rel = (nee - hit).abs() / hit;
        eprintln!("{name}: NEE {nee:.4}, hits {hit:.4}, rel. diff {rel:.4}");
        assert!(hit > 0.1, "{name}: the emitter is seen ({hit})");
        assert!(rel < 0.02, "{name}: NEE {nee} against hits {hit}");
    }
}

/// The light tree's next-event estimation is unbiased over many lights:
/// at three receivers (normals up, tilted, and on a transmitting-like
/// side view), the irradiance from 120 small emissive triangles facing
/// every way, two emissive spheres and a quad, estimated by NEE alone
/// (stratified light choice and point), matches cosine-weighted rays
/// that evaluate the emission they hit (2048² of them), within 1.5 %
/// (the differences are 0.01 % and 0.06 %, and 0.5 % on the dimmest
/// receiver, which few rays see lit). A tree whose
/// importance bound cut off lights that do reach the point, or whose
/// probabilities disagreed with its sampling, would miss it.
#[test]
fn light_tree_nee_matches_hits_over_many_lights() {
    let mut text = String::from(
        "[materials.e]\ntype = \"emissive\"\nradiance = 3\n\
         [materials.f]\ntype = \"emissive\"\nradiance = [20, 20, 20]\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [1.5, 2, 0.5]\nradius = 0.3\nmaterial = \"f\"\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [-2, 1.2, -1]\nradius = 0.5\nmaterial = \"e\"\n\
         [[shapes]]\ntype = \"quad\"\ncorner = [-1, 3, -1]\nedge_u = [0, 0, 2]\nedge_v = [2, 0, 0]\nmaterial = \"e\"\n",
    );
    // A mesh of small triangles on a shell around the receivers, each
    // turned its own way (some face away and emit nothing toward them).
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    let mut seed = 12345u32;
    let mut rnd = || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    for k in 0..120 {
        let (th, ph) = (
            std::f32::consts::PI * 0.45 * rnd(),
            2.0 * std::f32::consts::PI * rnd(),
        );
        let c = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * (2.0 + 2.0 * rnd());
        let a = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.6;
        let b = Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.6;
        for p in [c, c + a, c + b] {
            positions.push(format!("[{}, {}, {}]", p.x, p.y, p.z));
        }
        indices.push(format!("[{}, {}, {}]", 3 * k, 3 * k + 1, 3 * k + 2));
    }
    text += &format!(
        "[[shapes]]\ntype = \"mesh\"\npositions = [{}]\nindices = [{}]\nmaterial = \"e\"\n",
        positions.join(", "),
        indices.join(", ")
    );
    let scene = load_scene_text(&text)
        .unwrap_or_else(|e| panic!("{e}"))
        .scene;
    assert!(scene.light_sampler.tree_units() > 100);
    for (x, ng) in [
        (Vec3::ZERO, Vec3::Y),
        (Vec3::new(0.3, 0.2, -0.4), Vec3::new(0.6, 0.8, 0.0)),
        (Vec3::new(-0.5, 0.5, 0.5), Vec3::new(0.0, 0.0, 1.0)),
    ] {
        let nee = nee_irradiance(&scene, x, ng, 512);
        let hits = hit_irradiance(&scene, x, ng, 2048);
        let rel = (nee - hits).abs() / hits;
        eprintln!("receiver {x} n {ng}: NEE {nee:.4}, hits {hits:.4}, rel. diff {rel:.4}");
        assert!(hits > 0.05, "the lights are seen ({hits})");
        assert!(rel < 0.015, "NEE {nee} against hits {hits}");
    }
}
