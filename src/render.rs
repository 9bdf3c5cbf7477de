//! The render loop: tiles over all cores, deterministic per pixel.
//!
//! Every pixel's value depends only on the scene, the seed, the sampler
//! and the sample count: the image is bit-identical whatever the number
//! of threads or the order tiles finish in. With adaptive sampling
//! ([`Adaptive`]) the number of samples of a pixel is decided from that
//! pixel's own samples only, so this still holds.
//!
//! Besides the beauty image a render can produce AOV layers
//! ([`crate::aov`]): first-hit normal and albedo are accumulated in the
//! sample loop, the all-in-focus layer is a second pass with a pinhole
//! camera, and the geometric layers (depth, distance, CoC) are one pinhole
//! ray per pixel centre, traced after the sample passes.

use crate::aov::{self, Aov};
use crate::camera::Camera;
use crate::film::Filter;
use crate::image_io::Layer;
use crate::integrator;
use crate::light::luminance;
use crate::sampler::{Sampler, SamplerKind};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Render settings (`[film]` and `[render]` of the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    pub filter: Filter,
    /// Camera rays per pixel (without adaptive sampling; with it, the
    /// builder sets this to `adaptive.max_spp`).
    pub spp: u32,
    /// Maximum path segments (Mitsuba convention; negative = unlimited).
    pub max_depth: i32,
    pub seed: u64,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    pub sampler: SamplerKind,
    /// AOV layers to produce, in output order (`[film] aovs`, `--aov`).
    pub aovs: Vec<Aov>,
    /// Adaptive sampling (`[render] adaptive`); `None` = `spp` everywhere.
    pub adaptive: Option<Adaptive>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 360,
            filter: Filter::Box,
            spp: 16,
            max_depth: 8,
            seed: 0,
            threads: None,
            sampler: SamplerKind::Stratified,
            aovs: Vec::new(),
            adaptive: None,
        }
    }
}

impl Settings {
    /// The most samples any pixel can take: `adaptive.max_spp` or `spp`.
    pub fn max_spp(&self) -> u32 {
        self.adaptive.map_or(self.spp, |a| a.max_spp)
    }
}

/// Adaptive sampling (`[render] adaptive = { min_spp, max_spp, threshold,
/// confidence }`).
///
/// A pixel takes samples in batches of `min_spp` (sample indices continue
/// across batches, so the sampler's sequence stays valid; for `sobol` make
/// `min_spp` a power of two). After each batch, with `n` samples of
/// luminance `Y = 0.2126 R + 0.7152 G + 0.0722 B`, running mean `μ` and
/// unbiased variance `s²` (Welford), it stops when the relative error of
/// the mean at the confidence level is below the threshold,
///
/// `z · sqrt(s² / n) / max(μ, ADAPTIVE_FLOOR) < threshold`,
///
/// with `z = Φ⁻¹((1 + confidence) / 2)` (1.96 for 0.95), or when
/// `n = max_spp`. The decision depends only on the pixel's own samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// Samples of the first batch, and batch size (≥ 2; default 16).
    pub min_spp: u32,
    /// Upper limit of samples per pixel (≥ `min_spp`; default 256).
    pub max_spp: u32,
    /// Largest accepted relative error of the pixel mean (> 0; default
    /// 0.02).
    pub threshold: f32,
    /// Two-sided confidence level of the error bound, in (0, 1) (default
    /// 0.95).
    pub confidence: f32,
}

impl Default for Adaptive {
    fn default() -> Self {
        Self {
            min_spp: 16,
            max_spp: 256,
            threshold: 0.02,
            confidence: 0.95,
        }
    }
}

/// Smallest mean luminance the relative error is taken against, so that
/// black pixels do not chase a relative error they cannot reach (the
/// square of this is the ε of [`relative_mse`]).
pub const ADAPTIVE_FLOOR: f64 = 0.1;

impl Adaptive {
    /// `z = Φ⁻¹((1 + confidence) / 2)`, the two-sided standard normal
    /// quantile of the confidence level.
    pub fn z(&self) -> f64 {
        normal_quantile(0.5 * (1.0 + self.confidence as f64))
    }

    /// Whether a pixel with `n` samples, luminance mean `mean` and sum of
    /// squared deviations `m2` has converged.
    #[inline]
    fn converged(&self, z: f64, n: u32, mean: f64, m2: f64) -> bool {
        if n < 2 {
            return false;
        }
        let n = n as f64;
        let se = (m2 / (n - 1.0) / n).sqrt();
        z * se < self.threshold as f64 * mean.max(ADAPTIVE_FLOOR)
    }
}

/// The standard normal quantile `Φ⁻¹(p)`, `p` ∈ (0, 1) (Acklam's rational
/// approximation, relative error < 1.2·10⁻⁹).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p_low = 0.02425;
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

/// Relative mean squared error of `image` against `reference` (same size,
/// linear RGB):
///
/// `relMSE = (1 / 3N) · Σ_pixels Σ_channels (x − r)² / (r² + ε)`, ε = 0.01.
///
/// Non-finite values count as 0. Panics if the sizes differ.
pub fn relative_mse(image: &[Vec3], reference: &[Vec3]) -> f64 {
    assert_eq!(
        image.len(),
        reference.len(),
        "relative_mse: images differ in size"
    );
    const EPS: f64 = 0.01;
    let fin = |v: f32| if v.is_finite() { v as f64 } else { 0.0 };
    let sum: f64 = image
        .iter()
        .zip(reference)
        .map(|(x, r)| {
            (0..3)
                .map(|c| {
                    let (x, r) = (fin(x[c]), fin(r[c]));
                    (x - r) * (x - r) / (r * r + EPS)
                })
                .sum::<f64>()
        })
        .sum();
    sum / (3 * image.len().max(1)) as f64
}

/// Tile edge, pixels.
pub const TILE: u32 = 16;

/// Figures of one render.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderStats {
    /// Wall-clock seconds of the render loop (all passes).
    pub seconds: f64,
    /// Camera samples taken, all passes (the `focus` AOV pass included).
    pub samples: u64,
    /// Rays traced (camera, bounce and shadow rays; AOV rays included).
    pub rays: u64,
    pub threads: usize,
}

/// A rendered image in linear RGB, with its AOV layers.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub pixels: Vec<Vec3>,
    /// Camera samples taken per pixel of the beauty image (row-major; all
    /// `spp` without adaptive sampling).
    pub spp: Vec<u32>,
    /// The requested AOV layers, in the order of [`Settings::aovs`].
    pub layers: Vec<Layer>,
    pub stats: RenderStats,
}

impl Rendered {
    /// Mean camera samples per pixel of the beauty image.
    pub fn mean_spp(&self) -> f64 {
        self.spp.iter().map(|&n| n as f64).sum::<f64>() / self.spp.len().max(1) as f64
    }
}

/// Progress reporting hook: called with (tiles done, tiles total); a
/// render with the `focus` AOV counts its tiles twice.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Renders the scene. `progress` is called as tiles finish.
pub fn render(
    scene: &Scene,
    settings: &Settings,
    progress: Option<Progress>,
) -> Result<Rendered, String> {
    let threads = settings
        .threads
        .unwrap_or_else(|| rayon::current_num_threads().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))?;
    let (w, h) = (settings.width, settings.height);
    let want_hits = settings.aovs.iter().any(|a| a.needs_first_hits());
    let want_focus = settings.aovs.contains(&Aov::Focus);
    let n_tiles = (w.div_ceil(TILE) * h.div_ceil(TILE)) as u64;
    let ticker = Ticker {
        done: AtomicU64::new(0),
        total: n_tiles * if want_focus { 2 } else { 1 },
        progress,
    };
    let start = Instant::now();
    let (beauty, focus, geometric) = pool.install(|| {
        let beauty = render_pass(scene, &scene.camera, settings, want_hits, &ticker);
        let focus = want_focus.then(|| {
            render_pass(
                scene,
                &aov::pinhole_of(&scene.camera),
                settings,
                false,
                &ticker,
            )
        });
        let geometric = aov::geometric_layers(scene, w, h, &settings.aovs);
        (beauty, focus, geometric)
    });
    let seconds = start.elapsed().as_secs_f64();

    let n_geometric = if geometric.is_empty() {
        0
    } else {
        w as u64 * h as u64
    };
    let spp_sum = |p: &Pass| p.spp.iter().map(|&n| n as u64).sum::<u64>();
    let samples = spp_sum(&beauty) + focus.as_ref().map_or(0, spp_sum);
    let rays = beauty.rays + focus.as_ref().map_or(0, |f| f.rays) + n_geometric;
    let mut geometric = geometric;
    let flat = |v: &[Vec3]| v.iter().flat_map(|c| c.to_array()).collect::<Vec<f32>>();
    let layers = settings
        .aovs
        .iter()
        .map(|&a| match a {
            Aov::Focus => aov::layer(a, flat(&focus.as_ref().expect("focus pass").pixels)),
            Aov::Normal => aov::layer(a, flat(&beauty.normal)),
            Aov::Albedo => aov::layer(a, flat(&beauty.albedo)),
            Aov::Spp => aov::layer(a, beauty.spp.iter().map(|&n| n as f32).collect()),
            _ => {
                let i = geometric
                    .iter()
                    .position(|(g, _)| *g == a)
                    .expect("geometric layer");
                geometric.swap_remove(i).1
            }
        })
        .collect();
    Ok(Rendered {
        width: w,
        height: h,
        pixels: beauty.pixels,
        spp: beauty.spp,
        layers,
        stats: RenderStats {
            seconds,
            samples,
            rays,
            threads,
        },
    })
}

/// Counts finished tiles across passes for the progress hook.
struct Ticker<'a> {
    done: AtomicU64,
    total: u64,
    progress: Option<Progress<'a>>,
}

/// One pass over the image with one camera.
struct Pass {
    pixels: Vec<Vec3>,
    /// Empty unless first hits were asked for.
    normal: Vec<Vec3>,
    albedo: Vec<Vec3>,
    spp: Vec<u32>,
    rays: u64,
}

/// What one pixel of a pass gives.
#[derive(Clone, Copy)]
struct PixelOut {
    rgb: Vec3,
    normal: Vec3,
    albedo: Vec3,
    spp: u32,
}

/// Renders all tiles with `camera` on the current rayon pool.
fn render_pass(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    want_hits: bool,
    ticker: &Ticker,
) -> Pass {
    let (w, h) = (settings.width, settings.height);
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    let sampler = Sampler::new(settings.sampler, settings.max_spp(), settings.seed);
    let tiles: Vec<(Vec<PixelOut>, u64)> = (0..tiles_x * tiles_y)
        .into_par_iter()
        .map(|t| {
            let (tx, ty) = (t % tiles_x, t / tiles_x);
            let out = render_tile(
                scene,
                camera,
                settings,
                &sampler,
                want_hits,
                tx * TILE,
                ty * TILE,
            );
            let d = ticker.done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = ticker.progress {
                p(d, ticker.total);
            }
            out
        })
        .collect();
    let n = (w * h) as usize;
    let mut pass = Pass {
        pixels: vec![Vec3::ZERO; n],
        normal: if want_hits {
            vec![Vec3::ZERO; n]
        } else {
            Vec::new()
        },
        albedo: if want_hits {
            vec![Vec3::ZERO; n]
        } else {
            Vec::new()
        },
        spp: vec![0; n],
        rays: 0,
    };
    for (t, (tile, r)) in tiles.into_iter().enumerate() {
        pass.rays += r;
        let (x0, y0) = ((t as u32 % tiles_x) * TILE, (t as u32 / tiles_x) * TILE);
        let tw = TILE.min(w - x0);
        for (i, c) in tile.into_iter().enumerate() {
            let (x, y) = (x0 + i as u32 % tw, y0 + i as u32 / tw);
            let k = (y * w + x) as usize;
            pass.pixels[k] = c.rgb;
            pass.spp[k] = c.spp;
            if want_hits {
                pass.normal[k] = c.normal;
                pass.albedo[k] = c.albedo;
            }
        }
    }
    pass
}

/// Renders the tile with top-left pixel `(x0, y0)`; returns its pixels
/// (row-major within the tile) and the number of rays traced.
fn render_tile(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    sampler: &Sampler,
    want_hits: bool,
    x0: u32,
    y0: u32,
) -> (Vec<PixelOut>, u64) {
    let x1 = (x0 + TILE).min(settings.width);
    let y1 = (y0 + TILE).min(settings.height);
    let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    let mut rays = 0u64;
    // Without adaptive sampling: one batch of `spp` samples.
    let (first, batch, max) = match settings.adaptive {
        Some(a) => (a.min_spp, a.min_spp, a.max_spp),
        None => (settings.spp, settings.spp, settings.spp),
    };
    let z = settings.adaptive.map_or(0.0, |a| a.z());
    for y in y0..y1 {
        for x in x0..x1 {
            let mut sum = Vec3::ZERO;
            let (mut normal, mut albedo) = (Vec3::ZERO, Vec3::ZERO);
            // Welford running mean and squared deviations of luminance.
            let (mut mean, mut m2) = (0.0f64, 0.0f64);
            let mut n = 0u32;
            let mut end = first;
            loop {
                for i in n..end {
                    let mut s = sampler.start(x, y, i);
                    let offset = settings.filter.sample(s.pixel_2d());
                    let film = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + offset;
                    let lens = s.lens_2d();
                    let (ray, cam_weight) = camera.generate_ray_weighted(film, lens);
                    let ps = integrator::trace(scene, ray, &mut s, settings.max_depth);
                    rays += ps.rays as u64;
                    // A non-finite sample (numerical accident) must not
                    // poison the pixel.
                    let c = if ps.radiance.is_finite() {
                        ps.radiance * cam_weight
                    } else {
                        Vec3::ZERO
                    };
                    sum += c;
                    let d = luminance(c) as f64 - mean;
                    mean += d / (i + 1) as f64;
                    m2 += d * (luminance(c) as f64 - mean);
                    if want_hits && let Some(hit) = ps.first_hit {
                        normal += hit.normal;
                        albedo += hit.albedo;
                    }
                }
                n = end;
                if n >= max
                    || settings
                        .adaptive
                        .is_some_and(|a| a.converged(z, n, mean, m2))
                {
                    break;
                }
                end = (n + batch).min(max);
            }
            let inv = 1.0 / n as f32;
            out.push(PixelOut {
                rgb: sum / n as f32,
                normal: normal * inv,
                albedo: albedo * inv,
                spp: n,
            });
        }
    }
    (out, rays)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene_build::{LoadedScene, load_scene_text};

    fn load(text: &str) -> LoadedScene {
        load_scene_text(text).unwrap_or_else(|e| panic!("{e}"))
    }

    /// Left half: a checker wall far out of focus; right half: a checker
    /// wall in focus.
    const SPLIT: &str = r#"
[film]
width = 48
height = 32
[render]
max_depth = 2
adaptive = { min_spp = 8, max_spp = 64, threshold = 0.05 }
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40
[camera.lens]
aperture_radius = 0.3
focus_distance = 8
[textures.fine]
type = "checker"
even = 0.9
odd = 0.05
scale = 20
[textures.coarse]
type = "checker"
even = 0.9
odd = 0.05
scale = 2
[materials.near]
type = "diffuse"
albedo = "fine"
[materials.far]
type = "diffuse"
albedo = "coarse"
[[shapes]]
type = "quad"
corner = [-10, -10, -2]
edge_u = [10, 0, 0]
edge_v = [0, 20, 0]
material = "near"
[[shapes]]
type = "quad"
corner = [0, -10, -8]
edge_u = [10, 0, 0]
edge_v = [0, 20, 0]
material = "far"
[[lights]]
type = "directional"
direction = [0, 0, -1]
irradiance = 3
"#;

    #[test]
    fn normal_quantile_known_values() {
        for (p, z) in [
            (0.975, 1.959_963_985),
            (0.5, 0.0),
            (0.995, 2.575_829_304),
            (0.01, -2.326_347_874),
        ] {
            assert!(
                (normal_quantile(p) - z).abs() < 1e-7,
                "{p}: {}",
                normal_quantile(p)
            );
        }
        let a = Adaptive::default();
        assert!((a.z() - 1.96).abs() < 1e-3);
    }

    #[test]
    fn relative_mse_definition() {
        let r = vec![Vec3::new(1.0, 0.0, 2.0)];
        assert_eq!(relative_mse(&r, &r), 0.0);
        let x = vec![Vec3::new(2.0, 0.1, 2.0)];
        let want = (1.0 / 1.01 + 0.01 / 0.01) / 3.0;
        assert!((relative_mse(&x, &r) - want).abs() < 1e-6);
    }

    #[test]
    fn adaptive_puts_samples_where_the_blur_is() {
        let l = load(SPLIT);
        let a = l.settings.adaptive.expect("adaptive");
        assert_eq!(l.settings.spp, 64);
        let r = render(&l.scene, &l.settings, None).unwrap();
        for &n in &r.spp {
            assert!(
                (a.min_spp..=a.max_spp).contains(&n) && n % a.min_spp == 0,
                "{n}"
            );
        }
        let side = |left: bool| {
            let v: Vec<f64> = (0..r.spp.len())
                .filter(|i| ((i % 48) < 24) == left)
                .map(|i| r.spp[i] as f64)
                .collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        let (blurred, sharp) = (side(true), side(false));
        assert!(
            blurred > 2.0 * sharp,
            "blurred side {blurred} spp, sharp side {sharp} spp"
        );
        assert_eq!(
            r.stats.samples,
            r.spp.iter().map(|&n| n as u64).sum::<u64>()
        );
    }

    #[test]
    fn adaptive_is_deterministic_across_thread_counts() {
        let l = load(SPLIT);
        let mut s1 = l.settings.clone();
        s1.threads = Some(1);
        let mut s3 = l.settings.clone();
        s3.threads = Some(3);
        let a = render(&l.scene, &s1, None).unwrap();
        let b = render(&l.scene, &s3, None).unwrap();
        assert_eq!(a.pixels, b.pixels);
        assert_eq!(a.spp, b.spp);
    }

    #[test]
    fn pixels_at_max_spp_equal_the_uniform_render() {
        // Batches continue the sample indices: a pixel that ran to max_spp
        // took exactly the samples of a uniform max_spp render, summed in
        // the same order.
        let l = load(&SPLIT.replace("threshold = 0.05", "threshold = 1e-4"));
        let adaptive = render(&l.scene, &l.settings, None).unwrap();
        let mut uniform = l.settings.clone();
        uniform.adaptive = None;
        let u = render(&l.scene, &uniform, None).unwrap();
        let at_max: Vec<usize> = (0..u.pixels.len())
            .filter(|&i| adaptive.spp[i] == 64)
            .collect();
        assert!(at_max.len() > 100, "{}", at_max.len());
        for i in at_max {
            assert_eq!(adaptive.pixels[i], u.pixels[i], "pixel {i}");
        }
    }
}
