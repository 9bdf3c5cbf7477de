//! One pass over the image: the tiles rendered in parallel, each bringing
//! its pixels to the pass's sample count ([`PassCtx::run`]), one camera
//! sample at a time ([`sample_pixel`]), with the pixel's lens light choice
//! ([`lens_choice`]); the adaptive test of which pixels go on
//! ([`still_active`]); and the tile counter behind the progress hook
//! ([`Ticker`]). [`super::Progressive`] drives the passes.

use super::{Adaptive, LensLightMode, PixelAcc, Progress, Settings, TILE, Window, integrator};
use crate::camera::Camera;

use crate::sampling::sampler::Sampler;
use crate::scene::Scene;
use crate::shading::light::luminance;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Counts finished tiles across passes for the progress hook.
pub(super) struct Ticker<'a> {
    pub(super) done: AtomicU64,
    pub(super) total: u64,
    pub(super) progress: Option<Progress<'a>>,
}

impl Ticker<'_> {
    pub(super) fn add(&self, tiles: u64) {
        let d = self.done.fetch_add(tiles, Ordering::Relaxed) + tiles;
        if let Some(p) = self.progress {
            p(d.min(self.total), self.total);
        }
    }
}

/// Which pixels go on after a round: those below `max_spp` whose pooled
/// error, the largest [`Adaptive::rel_error`] over the pixel and its eight
/// neighbours, is at or above the threshold.
pub(super) fn still_active(acc: &[PixelAcc], w: u32, h: u32, a: &Adaptive) -> Vec<bool> {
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

/// What one pass over the image needs besides the camera.
pub(super) struct PassCtx<'a> {
    pub(super) scene: &'a Scene,
    /// The pixels of the full image this pass covers (the state's layout).
    pub(super) region: Window,
    pub(super) settings: &'a Settings,
    pub(super) sampler: &'a Sampler,
    /// Index of the adaptive round (0 without adaptive sampling).
    pub(super) round: usize,
    /// Sample count each active pixel is brought to.
    pub(super) target: u32,
    pub(super) ticker: &'a Ticker<'a>,
    /// Read between tiles ([`super::Progressive::advance`]).
    pub(super) cancel: Option<&'a AtomicBool>,
}

impl PassCtx<'_> {
    /// Brings every active pixel to `target` samples with `camera`, tiles
    /// in parallel on the current rayon pool. Each pixel is written by one
    /// tile only and its samples are summed in index order, so the result
    /// does not depend on the order in which tiles finish or on the thread
    /// count.
    ///
    /// The tiles update `acc` in place: the state is split into the
    /// [`TILE`]-pixel pieces of each row, and each tile gets its own rows'
    /// pieces (no copy of the pixel states out and back, which was about
    /// a third of the fixed cost of a pass, measured with `perf` on the
    /// viewer's many short passes). Returns the rays
    /// traced, or `None` when the cancel flag was raised: `acc` is then
    /// part way through the pass, and the caller restores it.
    pub(super) fn run(
        &self,
        camera: &Camera,
        lens_choices: &[Option<integrator::LensChoice>],
        acc: &mut [PixelAcc],
        want_hits: bool,
    ) -> Option<u64> {
        let (w, h) = (self.region.width(), self.region.height());
        let (ox, oy) = (self.region.x0, self.region.y0);
        let tiles_x = w.div_ceil(TILE) as usize;
        // Which pixels take samples: after the first adaptive round, those
        // the adaptive test of this pass's own sums keeps on; otherwise
        // those below the target.
        let adaptive_active: Option<Vec<bool>> = match self.settings.adaptive {
            Some(a) if self.round > 0 => Some(still_active(acc, w, h, &a)),
            _ => None,
        };
        let target = self.target;
        let active = |k: usize, p: &PixelAcc| match &adaptive_active {
            Some(v) => v[k],
            None => p.n < target,
        };
        // Tile t = ty·tiles_x + tx: its rows' pieces, top row first.
        let mut tiles: Vec<Vec<&mut [PixelAcc]>> =
            Vec::with_capacity(tiles_x * h.div_ceil(TILE) as usize);
        for band in acc.chunks_mut(TILE as usize * w as usize) {
            let first = tiles.len();
            tiles.extend((0..tiles_x).map(|_| Vec::with_capacity(TILE as usize)));
            for row in band.chunks_mut(w as usize) {
                for (tx, piece) in row.chunks_mut(TILE as usize).enumerate() {
                    tiles[first + tx].push(piece);
                }
            }
        }
        let cancelled = || self.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
        tiles
            .into_par_iter()
            .enumerate()
            .map(|(t, mut rows)| {
                if cancelled() {
                    return None;
                }
                let (x0, y0) = ((t % tiles_x) as u32 * TILE, (t / tiles_x) as u32 * TILE);
                let mut tile_rays = 0u64;
                for (dy, row) in rows.iter_mut().enumerate() {
                    let y = y0 + dy as u32;
                    for (dx, p) in row.iter_mut().enumerate() {
                        let x = x0 + dx as u32;
                        let k = (y * w + x) as usize;
                        if !active(k, p) {
                            continue;
                        }
                        tile_rays += sample_pixel(
                            self.scene,
                            camera,
                            self.settings,
                            self.sampler,
                            lens_choices.get(k).copied().flatten(),
                            want_hits,
                            (x + ox, y + oy),
                            target,
                            p,
                        );
                    }
                }
                self.ticker.add(1);
                Some(tile_rays)
            })
            .sum()
    }
}

/// [`lens_choice`] for every pixel of `region` (row-major, in parallel on
/// the current rayon pool), or an empty vector when no pixel has one.
pub(super) fn lens_choices(
    scene: &Scene,
    settings: &Settings,
    region: Window,
) -> Vec<Option<integrator::LensChoice>> {
    let choices: Vec<Option<integrator::LensChoice>> = (region.y0..region.y1)
        .into_par_iter()
        .flat_map_iter(|y| {
            (region.x0..region.x1).map(move |x| {
                lens_choice(scene, settings, Vec2::new(x as f32 + 0.5, y as f32 + 0.5))
            })
        })
        .collect();
    if choices.iter().any(Option::is_some) {
        choices
    } else {
        Vec::new()
    }
}

/// Lens light sampling's choice of lights for the pixel with centre
/// `centre` (film coordinates), or `None` when it is off, the camera has
/// no thin-lens aperture there, or no light can be seen through the focal
/// points of the pixel's filter footprint (whose spread, from the centre's
/// focal point to those of the footprint's corners, is the cull's slack),
/// seen by the scene's camera.
fn lens_choice(scene: &Scene, settings: &Settings, centre: Vec2) -> Option<integrator::LensChoice> {
    let camera = &scene.camera;
    let auto = match settings.lens_light_sampling {
        LensLightMode::Off => return None,
        LensLightMode::On => false,
        LensLightMode::Auto => true,
    };
    // No light to pick (with "auto": none small enough): no connections.
    scene.lens_selection(auto)?;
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
    let choice = integrator::LensChoice::for_pixel(scene, focal, slack, auto);
    (!choice.is_empty()).then_some(choice)
}

/// Takes samples `p.n .. target` of pixel `(x, y)` into `p`, with lens
/// light sampling's `choice` of lights for it ([`lens_choice`], `None`
/// without); returns the rays traced. Sample indices continue across
/// rounds, so a pixel's samples are those of a uniform render, summed in
/// the same order.
#[allow(clippy::too_many_arguments)]
fn sample_pixel(
    scene: &Scene,
    camera: &Camera,
    settings: &Settings,
    sampler: &Sampler,
    choice: Option<integrator::LensChoice>,
    want_hits: bool,
    (x, y): (u32, u32),
    target: u32,
    p: &mut PixelAcc,
) -> u64 {
    let mut rays = 0u64;
    let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let opts = integrator::PathOptions::of(settings);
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
        let ps = integrator::trace(scene, ray, &mut s, &opts, connect.as_ref());
        rays += ps.rays as u64;
        let mut radiance = ps.radiance * cam_weight;
        let mut albedo = ps.guide.albedo;
        if let (Some(lm), Some(u)) = (connect, u_connect) {
            let c = integrator::connect_lens(scene, camera, lm.choice, film, lm.focal_point, u);
            radiance += c.radiance;
            albedo += c.albedo;
            rays += u64::from(c.rays);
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
        if want_hits {
            p.normal += ps.guide.normal;
            p.albedo += albedo;
        }
    }
    p.n = p.n.max(target);
    rays
}
