//! The render loop: tiles over all cores, deterministic per pixel.
//!
//! Every pixel's value depends only on the scene, the seed, the sampler
//! and the sample count: the image is bit-identical whatever the number
//! of threads or the order tiles finish in.

use crate::film::Filter;
use crate::integrator;
use crate::sampler::{Sampler, SamplerKind};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::time::Instant;

/// Render settings (`[film]` and `[render]` of the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    pub filter: Filter,
    /// Camera rays per pixel.
    pub spp: u32,
    /// Maximum path segments (Mitsuba convention; negative = unlimited).
    pub max_depth: i32,
    pub seed: u64,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    pub sampler: SamplerKind,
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
        }
    }
}

/// Tile edge, pixels.
pub const TILE: u32 = 16;

/// Figures of one render.
#[derive(Clone, Copy, Debug, Default)]
pub struct RenderStats {
    /// Wall-clock seconds of the render loop.
    pub seconds: f64,
    /// Camera samples taken.
    pub samples: u64,
    /// Rays traced (camera, bounce and shadow rays).
    pub rays: u64,
    pub threads: usize,
}

/// A rendered image in linear RGB.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub pixels: Vec<Vec3>,
    pub stats: RenderStats,
}

/// Progress reporting hook: called with (tiles done, tiles total).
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
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    let n_tiles = (tiles_x * tiles_y) as u64;
    let sampler = Sampler::new(settings.sampler, settings.spp, settings.seed);
    let done = std::sync::atomic::AtomicU64::new(0);
    let start = Instant::now();
    let tiles: Vec<(Vec<Vec3>, u64)> = pool.install(|| {
        (0..tiles_x * tiles_y)
            .into_par_iter()
            .map(|t| {
                let (tx, ty) = (t % tiles_x, t / tiles_x);
                let out = render_tile(scene, settings, &sampler, tx * TILE, ty * TILE);
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if let Some(p) = progress {
                    p(d, n_tiles);
                }
                out
            })
            .collect()
    });
    let seconds = start.elapsed().as_secs_f64();
    let mut pixels = vec![Vec3::ZERO; (w * h) as usize];
    let mut rays = 0;
    for (t, (tile, r)) in tiles.into_iter().enumerate() {
        rays += r;
        let (x0, y0) = ((t as u32 % tiles_x) * TILE, (t as u32 / tiles_x) * TILE);
        let tw = TILE.min(w - x0);
        for (i, c) in tile.into_iter().enumerate() {
            let (x, y) = (x0 + i as u32 % tw, y0 + i as u32 / tw);
            pixels[(y * w + x) as usize] = c;
        }
    }
    Ok(Rendered {
        width: w,
        height: h,
        pixels,
        stats: RenderStats {
            seconds,
            samples: w as u64 * h as u64 * settings.spp as u64,
            rays,
            threads,
        },
    })
}

/// Renders the tile with top-left pixel `(x0, y0)`; returns its pixels
/// (row-major within the tile) and the number of rays traced.
fn render_tile(
    scene: &Scene,
    settings: &Settings,
    sampler: &Sampler,
    x0: u32,
    y0: u32,
) -> (Vec<Vec3>, u64) {
    let x1 = (x0 + TILE).min(settings.width);
    let y1 = (y0 + TILE).min(settings.height);
    let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize);
    let mut rays = 0u64;
    for y in y0..y1 {
        for x in x0..x1 {
            let mut sum = Vec3::ZERO;
            for i in 0..settings.spp {
                let mut s = sampler.start(x, y, i);
                let offset = settings.filter.sample(s.pixel_2d());
                let film = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + offset;
                let lens = s.lens_2d();
                let (ray, cam_weight) = scene.camera.generate_ray_weighted(film, lens);
                let ps = integrator::trace(scene, ray, &mut s, settings.max_depth);
                rays += ps.rays as u64;
                // A non-finite sample (numerical accident) must not poison
                // the pixel.
                if ps.radiance.is_finite() {
                    sum += ps.radiance * cam_weight;
                }
            }
            out.push(sum / settings.spp as f32);
        }
    }
    (out, rays)
}
