//! The render loop: tiles over all cores, deterministic per pixel.
//!
//! Every pixel's value depends only on the scene, the seed, the sampler
//! and the sample count: the image is bit-identical whatever the number
//! of threads or the order tiles finish in. With adaptive sampling
//! ([`Adaptive`]) the image is rendered in rounds and which pixels go on
//! is decided on the whole image between rounds, so this still holds.
//!
//! Rendering goes in passes ([`Progressive`]): a render's running sums can
//! be advanced to more samples, cancelled between tiles (the pass in
//! flight is dropped), saved and resumed, and the result is the image of
//! one uninterrupted pass. [`render`] is one [`Progressive`] run to the
//! end; `dofray render`, the viewer and resumed renders all go through it.
//!
//! Besides the beauty image a render can produce AOV layers
//! ([`crate::render::aov`]): first-hit normal and albedo are accumulated in the
//! sample loop, the all-in-focus layer is a second pass with a pinhole
//! camera, and the geometric layers (depth, distance, CoC) are one pinhole
//! ray per pixel centre, traced after the sample passes.

pub mod aov;
pub mod integrator;
pub mod output;
mod pass;
pub mod resume;
/// Image windows (crops, tiles), defined with the images they cut.
pub use crate::io::image::window;

use crate::camera::Camera;
use crate::io::image::Layer;
pub use crate::scene::settings::{
    ADAPTIVE_FLOOR, Adaptive, LensLightMode, Settings, normal_quantile,
};
use aov::Aov;
pub use window::Window;

use crate::sampling::sampler::Sampler;
use crate::scene::Scene;
use glam::Vec3;
use pass::{PassCtx, Ticker, lens_choices};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64};
use std::time::Instant;

impl Settings {
    /// The window the render samples: the crop grown by one pixel per
    /// adaptive round after the first, clipped to the image (the whole
    /// image without a crop). Adaptive sampling decides which pixels go on
    /// from each pixel's 3×3 neighbourhood, so after round `r` a pixel's
    /// state depends on pixels up to `r` away; rendering that margin too
    /// makes the crop's pixels those of the full render, bit for bit.
    pub fn render_window(&self) -> Window {
        let margin = round_targets(self).len().saturating_sub(1) as u32;
        match self.crop {
            Some(c) => c.grown(margin, self.width, self.height),
            None => Window::full(self.width, self.height),
        }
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
///
/// The whole plan in one call: [`Progressive::new`], then
/// [`Progressive::advance`] to `settings.spp` (or through every round of
/// adaptive sampling), then [`Progressive::image`].
pub fn render(
    scene: &Scene,
    settings: &Settings,
    progress: Option<Progress>,
) -> Result<Rendered, RenderError> {
    let mut p = Progressive::new(scene, settings)?;
    let done = p.advance(settings.max_spp(), None, progress);
    debug_assert_eq!(done, Advance::Done);
    Ok(p.image())
}

/// What [`Progressive::advance`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Advance {
    /// Every pixel that goes on has the samples asked for.
    Done,
    /// The cancel flag was raised: the pass in flight was dropped, and the
    /// state is that of the last whole pass (a complete image at
    /// [`Progressive::spp`] samples per pixel).
    Cancelled,
}

/// A render in progress: the running sums of every pixel, to which
/// samples are added in passes.
///
/// A pixel's samples are indexed `0, 1, 2, …` across passes and summed in
/// index order, so bringing a render to `N` samples per pixel in any
/// number of passes gives the same image, bit for bit, as one pass of `N`
/// (`render` with `spp = N`), for every sampler whose patterns do not
/// depend on the total: `independent` and `sobol`. `stratified`,
/// `uniform` and `zsobol` lay out their patterns for `settings.spp` (the
/// planned total, [`Sampler::new`]): passes that end at that total give
/// the image of one pass; an intermediate state is an unbiased image of
/// fewer samples, but not the one a render with that `spp` would give.
///
/// With adaptive sampling, [`Progressive::advance`] runs the rounds of
/// [`Adaptive`] in turn; which pixels go on is a function of the sums
/// alone, so a render resumed from its state at a round boundary goes on
/// as an uninterrupted one.
pub struct Progressive<'s> {
    scene: &'s Scene,
    /// The pixels sampled ([`Settings::render_window`]); the state holds
    /// these, row-major.
    region: Window,
    settings: Settings,
    pool: rayon::ThreadPool,
    threads: usize,
    sampler: Sampler,
    /// Sample counts at the end of each adaptive round (`[spp]` without
    /// adaptive sampling; [`round_targets`]).
    targets: Vec<u32>,
    state: RenderState,
    /// The pinhole camera of the `focus` AOV pass, when asked for.
    focus_camera: Option<Camera>,
    want_hits: bool,
    /// Geometric AOV layers (depth, distance, CoC), traced once on first use.
    geometric: Option<Vec<(Aov, Layer)>>,
    /// Lens light sampling's choice of lights for each pixel of the region
    /// (row-major; empty when no pixel has one), made on the first
    /// [`Progressive::advance`] and kept: a render in many passes (the
    /// viewer's) culls the lights once per pixel, as one pass does.
    /// 16 bytes a pixel.
    lens_choices: Option<Vec<Option<integrator::LensChoice>>>,
    /// The state a cancellable pass started from, restored if it is
    /// cancelled; kept between passes so that its memory is reused.
    backup: Option<RenderState>,
    /// True while the state is the all-zero one [`Progressive::new`] made
    /// (no pass has finished; a cancelled one is undone): a cancelled
    /// pass is then undone by clearing, with no copy kept.
    fresh: bool,
    rays: u64,
    /// Wall-clock seconds spent in passes and AOV tracing.
    seconds: f64,
}

/// The running sums of a render ([`Progressive`]), enough to go on from.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderState {
    /// Beauty pass, row-major, top row first.
    pub beauty: Vec<PixelAcc>,
    /// The `focus` AOV pass (pinhole camera); empty unless asked for.
    pub focus: Vec<PixelAcc>,
    /// Adaptive rounds finished (0 before the first; without adaptive
    /// sampling 1 once any pass has run).
    pub rounds_done: u32,
}

impl RenderState {
    /// Back to the state of a render with no samples (every pixel
    /// [`PixelAcc::default`], no round done), sizes kept.
    fn clear(&mut self) {
        self.beauty.fill(PixelAcc::default());
        self.focus.fill(PixelAcc::default());
        self.rounds_done = 0;
    }
}

/// Why a [`RenderState`] cannot continue a render of these settings.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum StateError {
    #[error("the saved render has {got} pixels, the settings ask for {want} ({width}x{height})")]
    Size {
        got: usize,
        want: usize,
        width: u32,
        height: u32,
    },
    #[error("the saved render has {got} pixels of the focus AOV pass, the settings ask for {want}")]
    FocusLayer { got: usize, want: usize },
}

impl<'s> Progressive<'s> {
    /// A render of `scene` with `settings`, no samples taken yet. Starts
    /// the worker threads (`settings.threads`, default all cores).
    pub fn new(scene: &'s Scene, settings: &Settings) -> Result<Self, RenderError> {
        let n = settings.render_window().pixels();
        let want_focus = settings.aovs.contains(&Aov::Focus);
        let state = RenderState {
            beauty: vec![PixelAcc::default(); n],
            focus: if want_focus {
                vec![PixelAcc::default(); n]
            } else {
                Vec::new()
            },
            rounds_done: 0,
        };
        Self::with_state(scene, settings, state, true).map_err(|e| match e {
            ResumeError::Render(e) => e,
            ResumeError::State(e) => unreachable!("a fresh state fits its settings: {e}"),
        })
    }

    /// A render that goes on from `state` (for example one saved by an
    /// interrupted render, [`Progressive::state`]).
    pub fn resume(
        scene: &'s Scene,
        settings: &Settings,
        state: RenderState,
    ) -> Result<Self, ResumeError> {
        Self::with_state(scene, settings, state, false)
    }

    /// [`Progressive::resume`]; `fresh`: `state` is the all-zero one of
    /// [`Progressive::new`].
    fn with_state(
        scene: &'s Scene,
        settings: &Settings,
        state: RenderState,
        fresh: bool,
    ) -> Result<Self, ResumeError> {
        let region = settings.render_window();
        let (w, h) = (region.width(), region.height());
        let n = region.pixels();
        if state.beauty.len() != n {
            return Err(StateError::Size {
                got: state.beauty.len(),
                want: n,
                width: w,
                height: h,
            }
            .into());
        }
        let want_focus = settings.aovs.contains(&Aov::Focus);
        let want_focus_len = if want_focus { n } else { 0 };
        if state.focus.len() != want_focus_len {
            return Err(StateError::FocusLayer {
                got: state.focus.len(),
                want: want_focus_len,
            }
            .into());
        }
        let threads = settings
            .threads
            .unwrap_or_else(|| rayon::current_num_threads().max(1));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|source| RenderError { threads, source })?;
        let targets = round_targets(settings);
        let sampler =
            Sampler::new(settings.sampler, settings.max_spp(), settings.seed).with_rounds(&targets);
        Ok(Self {
            scene,
            region,
            settings: settings.clone(),
            pool,
            threads,
            sampler,
            targets,
            state,
            focus_camera: want_focus.then(|| aov::pinhole_of(&scene.camera)),
            want_hits: settings.aovs.iter().any(|a| a.needs_first_hits()),
            geometric: None,
            lens_choices: None,
            backup: None,
            fresh,
            rays: 0,
            seconds: 0.0,
        })
    }

    /// The running sums, to save and go on from later.
    pub fn state(&self) -> &RenderState {
        &self.state
    }

    /// The settings this render follows.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Samples per pixel reached by every pixel (the smallest count; with
    /// adaptive sampling pixels differ, see [`Rendered::spp`]).
    pub fn spp(&self) -> u32 {
        self.state.beauty.iter().map(|p| p.n).min().unwrap_or(0)
    }

    /// Brings every pixel to `target` samples (without adaptive sampling),
    /// or runs the adaptive rounds whose sample count is at most `target`
    /// (with it). Pixels at or above `target` are left as they are.
    ///
    /// `cancel` is read between tiles: once it is set, the pass in flight
    /// is dropped and [`Advance::Cancelled`] returned; the state stays that
    /// of the last whole pass. `progress` counts the tiles of this call.
    pub fn advance(
        &mut self,
        target: u32,
        cancel: Option<&AtomicBool>,
        progress: Option<Progress>,
    ) -> Advance {
        self.advance_keeping(target, cancel, progress, true)
    }

    /// [`Progressive::advance`] for a render that is thrown away when it is
    /// cancelled (the viewer's, which starts a new one): no copy of the
    /// state is kept to restore, and a cancelled render is gone (`None`;
    /// its state would be part way through a pass).
    pub fn advance_or_drop(
        mut self,
        target: u32,
        cancel: &AtomicBool,
        progress: Option<Progress>,
    ) -> Option<Self> {
        match self.advance_keeping(target, Some(cancel), progress, false) {
            Advance::Done => Some(self),
            Advance::Cancelled => None,
        }
    }

    /// [`Progressive::advance`]; with `restorable`, a cancelled pass is
    /// undone from a copy of the state taken before it.
    fn advance_keeping(
        &mut self,
        target: u32,
        cancel: Option<&AtomicBool>,
        progress: Option<Progress>,
        restorable: bool,
    ) -> Advance {
        let rounds: Vec<(usize, u32)> = match self.settings.adaptive {
            None => vec![(0, target)],
            Some(_) => self
                .targets
                .iter()
                .copied()
                .enumerate()
                .skip(self.state.rounds_done as usize)
                .filter(|&(_, t)| t <= target)
                .collect(),
        };
        let (w, h) = (self.region.width(), self.region.height());
        let n_tiles = (w.div_ceil(TILE) * h.div_ceil(TILE)) as u64;
        let passes = if self.state.focus.is_empty() { 1 } else { 2 };
        let ticker = Ticker {
            done: AtomicU64::new(0),
            total: n_tiles * rounds.len() as u64 * passes,
            progress,
        };
        let start = Instant::now();
        if self.lens_choices.is_none() {
            let (scene, settings, region) = (self.scene, &self.settings, self.region);
            self.lens_choices = Some(self.pool.install(|| lens_choices(scene, settings, region)));
        }
        let lens_choices = self.lens_choices.as_deref().unwrap_or_default();
        let mut outcome = Advance::Done;
        for (round, round_target) in rounds {
            // A cancelled pass is dropped: the state it started from is
            // kept aside (one more copy of the sums, its buffers reused),
            // or, when it is a fresh one, restored by clearing (no copy:
            // 15 MB of writes saved before a 640×360 render's first pass).
            let restore_by_clearing = restorable && self.fresh;
            if cancel.is_some() && restorable && !restore_by_clearing {
                match &mut self.backup {
                    Some(b) => b.clone_from(&self.state),
                    None => self.backup = Some(self.state.clone()),
                }
            }
            let ctx = PassCtx {
                scene: self.scene,
                region: self.region,
                settings: &self.settings,
                sampler: &self.sampler,
                round,
                target: round_target,
                ticker: &ticker,
                cancel,
            };
            let (focus_camera, want_hits) = (self.focus_camera.as_ref(), self.want_hits);
            let (camera, state) = (&self.scene.camera, &mut self.state);
            let rays = self.pool.install(|| {
                let beauty = ctx.run(camera, lens_choices, &mut state.beauty, want_hits)?;
                // The focus pass's pinhole has no lens to sample.
                let focus = match focus_camera {
                    Some(c) => ctx.run(c, &[], &mut state.focus, false)?,
                    None => 0,
                };
                Some(beauty + focus)
            });
            let Some(rays) = rays else {
                if restore_by_clearing {
                    self.state.clear();
                } else if restorable {
                    std::mem::swap(
                        &mut self.state,
                        self.backup
                            .as_mut()
                            .expect("a cancelled pass had a cancel flag"),
                    );
                }
                outcome = Advance::Cancelled;
                break;
            };
            self.rays += rays;
            self.state.rounds_done = round as u32 + 1;
            self.fresh = false;
        }
        self.seconds += start.elapsed().as_secs_f64();
        outcome
    }

    /// The beauty image as it stands: each pixel's mean, linear RGB,
    /// row-major, top row first (black where no sample was taken).
    pub fn pixels(&self) -> Vec<Vec3> {
        self.state.beauty.iter().map(PixelAcc::radiance).collect()
    }

    /// The image as it stands, with its AOV layers (the geometric ones
    /// traced on the first call).
    pub fn image(&mut self) -> Rendered {
        let out = self.settings.output_window();
        let (w, h) = (out.width(), out.height());
        if self.geometric.is_none() {
            let start = Instant::now();
            let (scene, aovs) = (self.scene, &self.settings.aovs);
            let g = self
                .pool
                .install(|| aov::geometric_layers(scene, out, aovs));
            if !g.is_empty() {
                self.rays += w as u64 * h as u64;
            }
            self.geometric = Some(g);
            self.seconds += start.elapsed().as_secs_f64();
        }
        // The output window's pixels of the region's state.
        let region = self.region;
        fn crop(v: &[PixelAcc], region: Window, out: Window) -> std::borrow::Cow<'_, [PixelAcc]> {
            if region == out || v.is_empty() {
                return v.into();
            }
            let rw = region.width() as usize;
            (out.y0..out.y1)
                .flat_map(|y| {
                    let row = (y - region.y0) as usize * rw;
                    let (a, b) = ((out.x0 - region.x0) as usize, (out.x1 - region.x0) as usize);
                    v[row + a..row + b].iter().copied()
                })
                .collect()
        }
        let beauty_all = crop(&self.state.beauty, region, out);
        let focus_all = crop(&self.state.focus, region, out);
        let beauty = &beauty_all;
        let spp_sum = |v: &[PixelAcc]| v.iter().map(|p| p.n as u64).sum::<u64>();
        let flat = |v: Vec<Vec3>| v.iter().flat_map(|c| c.to_array()).collect::<Vec<f32>>();
        let mean_of = |f: fn(&PixelAcc) -> Vec3| beauty.iter().map(f).collect::<Vec<Vec3>>();
        let geometric = self.geometric.as_ref().expect("traced above");
        let layers = self
            .settings
            .aovs
            .iter()
            .map(|&a| match a {
                Aov::Focus => {
                    aov::layer(a, flat(focus_all.iter().map(PixelAcc::radiance).collect()))
                }
                Aov::Normal => aov::layer(a, flat(mean_of(PixelAcc::mean_normal))),
                Aov::Albedo => aov::layer(a, flat(mean_of(PixelAcc::mean_albedo))),
                Aov::Spp => aov::layer(a, beauty.iter().map(|p| p.n as f32).collect()),
                Aov::Depth | Aov::Distance | Aov::Coc => geometric
                    .iter()
                    .find(|(g, _)| *g == a)
                    .expect("geometric layer")
                    .1
                    .clone(),
            })
            .collect();
        // On the render threads: the viewer calls this after every pass,
        // while they would otherwise wait.
        let (pixels, spp) = self.pool.install(|| {
            (
                beauty.par_iter().map(PixelAcc::radiance).collect(),
                beauty.par_iter().map(|p| p.n).collect(),
            )
        });
        Rendered {
            width: w,
            height: h,
            pixels,
            spp,
            layers,
            stats: RenderStats {
                seconds: self.seconds,
                samples: spp_sum(&self.state.beauty) + spp_sum(&self.state.focus),
                rays: self.rays,
                threads: self.threads,
            },
        }
    }
}

/// Why [`Progressive::resume`] failed.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    #[error(transparent)]
    State(#[from] StateError),
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// Running state of one pixel: the sums its samples add to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelAcc {
    /// Sum of the weighted sample radiances (linear RGB).
    pub sum: Vec3,
    /// Sums of first-hit normal and albedo (zero unless asked for).
    pub normal: Vec3,
    pub albedo: Vec3,
    /// Welford running mean and sum of squared deviations of the samples'
    /// luminance (for adaptive sampling).
    pub mean: f64,
    pub m2: f64,
    /// Samples taken.
    pub n: u32,
}

impl PixelAcc {
    /// `v / n`, or zero before the first sample.
    fn mean_of(&self, v: Vec3) -> Vec3 {
        v / self.n.max(1) as f32
    }

    /// The pixel's value: the mean of its samples.
    pub fn radiance(&self) -> Vec3 {
        self.mean_of(self.sum)
    }

    fn mean_normal(&self) -> Vec3 {
        self.mean_of(self.normal)
    }

    fn mean_albedo(&self) -> Vec3 {
        self.mean_of(self.albedo)
    }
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

#[cfg(test)]
mod tests;
