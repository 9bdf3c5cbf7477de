//! The render loop: tiles over all cores, deterministic per pixel.
//!
//! Every pixel's value depends only on the scene, the seed, the sampler
//! and the sample count: the image is bit-identical whatever the number
//! of threads or the order tiles finish in. With adaptive sampling
//! ([`Adaptive`]) the image is rendered in rounds and which pixels go on
//! is decided on the whole image between rounds, so this still holds.
//!
//! Besides the beauty image a render can produce AOV layers
//! ([`crate::render::aov`]): first-hit normal and albedo are accumulated in the
//! sample loop, the all-in-focus layer is a second pass with a pinhole
//! camera, and the geometric layers (depth, distance, CoC) are one pinhole
//! ray per pixel centre, traced after the sample passes.

pub mod aov;
pub mod integrator;

use crate::camera::Camera;
use crate::io::image::Layer;
use crate::sampling::filter::Filter;
use aov::Aov;

use crate::sampling::sampler::{Sampler, SamplerKind};
use crate::scene::Scene;
use crate::shading::light::luminance;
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
    /// Lens light sampling (`[render] lens_light_sampling`, default on):
    /// each camera sample of a thin lens also connects the lens to a point
    /// on an area light ([`integrator::connect_lens`]), combined with lens
    /// sampling by multiple importance sampling.
    pub lens_light_sampling: bool,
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
            lens_light_sampling: true,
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
/// The image is rendered in rounds. The first gives every pixel `min_spp`
/// samples; each further round doubles the samples of every pixel still
/// active (`min_spp`, `2·min_spp`, `4·min_spp`, …, capped at `max_spp`;
/// sample indices continue, so the sampler's sequence stays valid, and with
/// a power-of-two `min_spp` every count is a power of two, as `sobol`
/// wants). After a round, with `n` samples of luminance
/// `Y = 0.2126 R + 0.7152 G + 0.0722 B`, running mean `μ` and unbiased
/// variance `s²` (Welford), a pixel's relative error at the confidence
/// level is
///
/// `e = z · sqrt(s² / n) / max(μ, ADAPTIVE_FLOOR)`,
///
/// with `z = Φ⁻¹((1 + confidence) / 2)` (1.96 for 0.95). A pixel stops
/// when `e` of every pixel of its 3×3 neighbourhood is below the
/// threshold, or at `max_spp`. Pooling over the neighbourhood keeps a pixel
/// whose first samples happened to miss a small bright feature (a bokeh
/// highlight its neighbours see) from stopping early with a biased value.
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

    /// The relative error of a pixel mean at the confidence level,
    /// `z · sqrt(s² / n) / max(μ, ADAPTIVE_FLOOR)`, for `n` samples of
    /// luminance mean `mean` and sum of squared deviations `m2`
    /// (`s² = m2 / (n − 1)`); infinite for `n < 2`.
    #[inline]
    pub fn rel_error(&self, z: f64, n: u32, mean: f64, m2: f64) -> f64 {
        if n < 2 {
            return f64::INFINITY;
        }
        let n = n as f64;
        let se = (m2.max(0.0) / (n - 1.0) / n).sqrt();
        z * se / mean.max(ADAPTIVE_FLOOR)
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

/// Progress reporting hook: called with (tiles done, tiles total). Every
/// round of adaptive sampling counts all tiles (those with no pixel left
/// to sample at once), and a render with the `focus` AOV counts its tiles
/// twice.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Why a render did not run: its worker threads could not be started.
/// A failure of the machine, not of the input (the command line exits
/// with code 1).
#[derive(Debug, thiserror::Error)]
#[error("cannot start {threads} worker threads: {source}")]
pub struct RenderError {
    /// The thread count asked for.
    pub threads: usize,
    #[source]
    pub source: rayon::ThreadPoolBuildError,
}

/// Renders the scene. `progress` is called as tiles finish.
pub fn render(
    scene: &Scene,
    settings: &Settings,
    progress: Option<Progress>,
) -> Result<Rendered, RenderError> {
    let threads = settings
        .threads
        .unwrap_or_else(|| rayon::current_num_threads().max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| RenderError { threads, source })?;
    let (w, h) = (settings.width, settings.height);
    let want_hits = settings.aovs.iter().any(|a| a.needs_first_hits());
    let want_focus = settings.aovs.contains(&Aov::Focus);
    let n_tiles = (w.div_ceil(TILE) * h.div_ceil(TILE)) as u64;
    let ticker = Ticker {
        done: AtomicU64::new(0),
        total: n_tiles * round_targets(settings).len() as u64 * if want_focus { 2 } else { 1 },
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
            Aov::Depth | Aov::Distance | Aov::Coc => {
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

impl Ticker<'_> {
    fn add(&self, tiles: u64) {
        let d = self.done.fetch_add(tiles, Ordering::Relaxed) + tiles;
        if let Some(p) = self.progress {
            p(d.min(self.total), self.total);
        }
    }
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

/// Running state of one pixel across the rounds of a pass.
#[derive(Clone, Copy, Default)]
struct PixelAcc {
    /// Sum of the weighted sample radiances.
    sum: Vec3,
    /// Sums of first-hit normal and albedo (when asked for).
    normal: Vec3,
    albedo: Vec3,
    /// Welford running mean and sum of squared deviations of luminance.
    mean: f64,
    m2: f64,
    /// Samples taken.
    n: u32,
}

/// Sample counts after each round of a pass: `[spp]` without adaptive
/// sampling; with it `min_spp, 2·min_spp, 4·min_spp, …, max_spp`.
fn round_targets(settings: &Settings) -> Vec<u32> {
    match settings.adaptive {
        None => vec![settings.spp],
        Some(a) => {
            let mut t = vec![a.min_spp];
            while *t.last().unwrap() < a.max_spp {
                let next = t.last().unwrap().saturating_mul(2).min(a.max_spp);
                t.push(next);
            }
            t
        }
    }
}

/// Which pixels go on after a round: those below `max_spp` whose pooled
/// error, the largest [`Adaptive::rel_error`] over the pixel and its eight
/// neighbours, is at or above the threshold.
fn still_active(acc: &[PixelAcc], w: u32, h: u32, a: &Adaptive) -> Vec<bool> {
    let z = a.z();
    let err: Vec<f64> = acc
        .iter()
        .map(|p| a.rel_error(z, p.n, p.mean, p.m2))
        .collect();
    let (w, h) = (w as usize, h as usize);
    // Separable 3×3 maximum: rows, then columns.
    let mut rows = vec![0.0f64; err.len()];
    for y in 0..h {
        for x in 0..w {
            let r = &err[y * w + x.saturating_sub(1)..=y * w + (x + 1).min(w - 1)];
            rows[y * w + x] = r.iter().copied().fold(0.0, f64::max);
        }
    }
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let pooled = (y.saturating_sub(1)..=(y + 1).min(h - 1))
                .map(|yy| rows[yy * w + x])
                .fold(0.0, f64::max);
            acc[i].n < a.max_spp && pooled >= a.threshold as f64
        })
        .collect()
}

/// Tiles rendered between two merges of their pixels into the image
/// (bounds the temporary copies to `TILE_BATCH·TILE²` pixel states).
const TILE_BATCH: usize = 512;

/// Renders all tiles with `camera` on the current rayon pool, in rounds
/// ([`round_targets`]): every round brings each active pixel to the
/// round's sample count; after a round the adaptive test
/// ([`still_active`]) decides which pixels go on. Decisions are made on
/// the whole image between rounds, so they do not depend on the order in
/// which tiles finish or on the thread count.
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
    let n_tiles = tiles_x * tiles_y;
    let targets = round_targets(settings);
    let sampler =
        Sampler::new(settings.sampler, settings.max_spp(), settings.seed).with_rounds(&targets);
    let n = (w * h) as usize;
    let mut acc = vec![PixelAcc::default(); n];
    let mut active = vec![true; n];
    let mut rays = 0u64;
    for (round, &target) in targets.iter().enumerate() {
        let tile_pixels = |t: u32| {
            let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
            let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
            (y0..y1).flat_map(move |y| (x0..x1).map(move |x| (x, y, (y * w + x) as usize)))
        };
        let work: Vec<u32> = (0..n_tiles)
            .filter(|&t| tile_pixels(t).any(|(_, _, k)| active[k]))
            .collect();
        // Per tile: the updated pixels (image index, state) and its rays,
        // gathered a batch of tiles at a time so that the copies stay small
        // next to the image (each pixel is written by one tile only, so the
        // batching changes nothing in the result).
        for batch in work.chunks(TILE_BATCH) {
            let results: Vec<(Vec<(usize, PixelAcc)>, u64)> = batch
                .par_iter()
                .map(|&t| {
                    let mut tile_rays = 0u64;
                    let out = tile_pixels(t)
                        .filter(|&(_, _, k)| active[k])
                        .map(|(x, y, k)| {
                            let mut p = acc[k];
                            tile_rays += sample_pixel(
                                scene, camera, settings, &sampler, want_hits, x, y, target, &mut p,
                            );
                            (k, p)
                        })
                        .collect();
                    ticker.add(1);
                    (out, tile_rays)
                })
                .collect();
            for (out, r) in results {
                rays += r;
                for (k, p) in out {
                    acc[k] = p;
                }
            }
        }
        // Tiles of rounds that are not run still count for the progress.
        ticker.add(n_tiles as u64 - work.len() as u64);
        match settings.adaptive {
            Some(a) if round + 1 < targets.len() => {
                active = still_active(&acc, w, h, &a);
                if !active.contains(&true) {
                    ticker.add(n_tiles as u64 * (targets.len() - round - 1) as u64);
                    break;
                }
            }
            _ => {}
        }
    }
    let avg = |v: Vec3, p: &PixelAcc| v / p.n.max(1) as f32;
    Pass {
        pixels: acc.iter().map(|p| avg(p.sum, p)).collect(),
        normal: if want_hits {
            acc.iter().map(|p| avg(p.normal, p)).collect()
        } else {
            Vec::new()
        },
        albedo: if want_hits {
            acc.iter().map(|p| avg(p.albedo, p)).collect()
        } else {
            Vec::new()
        },
        spp: acc.iter().map(|p| p.n).collect(),
        rays,
    }
}

/// Lens light sampling's choice of lights for the pixel with centre
/// `centre` (film coordinates), or `None` when it is off, the camera has
/// no thin-lens aperture there, or no light can be seen through the focal
/// points of the pixel's filter footprint (whose spread, from the centre's
/// focal point to those of the footprint's corners, is the cull's slack).
fn lens_choice(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    centre: Vec2,
) -> Option<integrator::LensChoice> {
    if !settings.lens_light_sampling || scene.lens_lights.is_empty() {
        return None;
    }
    let focal = camera.lens_focal_point(centre)?;
    let r = settings.filter.radius();
    let mut slack = 0.0f32;
    for (dx, dy) in [(-r, -r), (r, -r), (-r, r), (r, r)] {
        match camera.lens_focal_point(centre + Vec2::new(dx, dy)) {
            Some(p) => slack = slack.max((p - focal).length()),
            // Part of the footprint is focused at infinity: no bound.
            None => slack = f32::INFINITY,
        }
    }
    let choice = integrator::LensChoice::for_pixel(scene, focal, slack);
    (!choice.is_empty()).then_some(choice)
}

/// Takes samples `p.n .. target` of pixel `(x, y)` into `p`; returns the
/// rays traced. Sample indices continue across rounds, so a pixel's
/// samples are those of a uniform render, summed in the same order.
#[allow(clippy::too_many_arguments)]
fn sample_pixel(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    sampler: &Sampler,
    want_hits: bool,
    x: u32,
    y: u32,
    target: u32,
    p: &mut PixelAcc,
) -> u64 {
    let mut rays = 0u64;
    let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let choice = lens_choice(scene, camera, settings, centre);
    for i in p.n..target {
        let mut s = sampler.start(x, y, i);
        let offset = settings.filter.sample(s.pixel_2d());
        let film = centre + offset;
        let lens = s.lens_2d();
        let (ray, cam_weight) = camera.generate_ray_weighted(film, lens);
        // Lens light sampling takes the two dimensions after the lens (in
        // every sample of a pixel, or in none).
        let u_connect = choice.as_ref().map(|_| s.get_2d());
        let connect = choice.as_ref().and_then(|choice| {
            let focal_point = camera.lens_focal_point(film)?;
            let l = camera.frame.to_camera_point(ray.o).truncate();
            let (lens_pdf, _) = camera.lens_pdf_weight(film, l)?;
            (lens_pdf > 0.0).then_some(integrator::LensMis {
                focal_point,
                lens_pdf,
                choice,
            })
        });
        let ps = integrator::trace(scene, ray, &mut s, settings.max_depth, connect.as_ref());
        rays += ps.rays as u64;
        let mut radiance = ps.radiance * cam_weight;
        if let (Some(lm), Some(u)) = (connect, u_connect) {
            let (c, r) =
                integrator::connect_lens(scene, camera, lm.choice, film, lm.focal_point, u);
            radiance += c;
            rays += r as u64;
        }
        // A non-finite sample (numerical accident) must not poison the
        // pixel.
        let c = if radiance.is_finite() {
            radiance
        } else {
            Vec3::ZERO
        };
        p.sum += c;
        let y_lum = luminance(c) as f64;
        let d = y_lum - p.mean;
        p.mean += d / (i + 1) as f64;
        p.m2 += d * (y_lum - p.mean);
        if want_hits && let Some(hit) = ps.first_hit {
            p.normal += hit.normal;
            p.albedo += hit.albedo;
        }
    }
    p.n = p.n.max(target);
    rays
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::build::{LoadedScene, load_scene_text};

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
        // (Sequences only: `stratified` stratifies each adaptive round on
        // its own, see `Sampler::with_rounds`.)
        let l = load(
            &SPLIT
                .replace("threshold = 0.05", "threshold = 1e-4")
                .replace("max_depth = 2", "max_depth = 2\nsampler = \"sobol\""),
        );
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
