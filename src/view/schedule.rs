//! Progressive refinement on a worker thread: after every change a fast
//! low-resolution preview (one sample per [`PREVIEW_BLOCK`]² block of
//! pixels), then full-resolution passes whose sample counts double up to
//! the target ([`full_passes`]), then nothing (the worker blocks on its
//! job channel and takes no CPU).
//!
//! Each pass is a [`Progressive::advance`] of the renderer `dofray render`
//! uses, so after `N` samples the image is the batch render's at
//! `--spp N` for the progressive samplers ([`is_progressive`]). A new job
//! raises the cancel flag of the one in flight: its pass in progress is
//! dropped between tiles and the new job starts from zero samples.
//!
//! A pass is made of [`Progressive::advance`] calls of at most
//! [`STEP_SPP`] samples per pixel, so that the tiles stay short.
//! [`Worker::set_paused`] holds the render where it is (the window is
//! hidden): the render threads stop at the next tile boundary and wait,
//! the tiles already done and the samples summed so far are kept, and
//! [`Worker::set_paused`]`(false)` goes on from there. A pause is not a
//! change: the job and its sample indices are the same, so the image at
//! every pass is the one an unpaused render gives, bit for bit.
//! [`Worker::hold`] is the same pause for a second reason: the denoise
//! thread holds the render while it denoises a job's first pass (the
//! frame the user waits for after a click), and a new job lifts it.

use super::source::Source;
use super::state::{ViewState, is_progressive};
use crate::params::SceneError;
use crate::render::aov::Aov;
use crate::render::{Progressive, Rendered, Settings};
use crate::scene::build::LoadedScene;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Side of the pixel blocks of the preview, pixels: the preview renders the
/// film at `⌈w/4⌉ × ⌈h/4⌉` with one sample per pixel (1/16 of a full pass).
pub const PREVIEW_BLOCK: u32 = 4;

/// The sample counts the full-resolution passes bring every pixel to:
/// `1, 2, 4, …` (doubling) and then `target` for a progressive sampler;
/// `target` alone for one whose patterns depend on the total
/// (`stratified`, `uniform`, `zsobol`; [`is_progressive`]).
pub fn full_passes(target: u32, progressive: bool) -> Vec<u32> {
    let target = target.max(1);
    if !progressive {
        return vec![target];
    }
    let mut v = Vec::new();
    let mut n = 1u32;
    while n < target {
        v.push(n);
        n = n.saturating_mul(2);
    }
    v.push(target);
    v
}

/// The most samples per pixel one [`Progressive::advance`] call of the
/// worker adds. A pass to more is made of several calls (the image is the
/// same, [`Progressive`]), so that one tile's work, and with it the wait
/// of a pause or a change for the tiles in flight, stays short however
/// large the pass: a tile of 16 × 16 pixels takes at most 2048 paths
/// (about 2 ms on the demo). 8, not less: every call costs a pass over
/// the pixel states and a wait for the last tile, and with 4 a 16-spp
/// target took one call more.
pub const STEP_SPP: u32 = 8;

/// The sample counts of the [`Progressive::advance`] calls that take a
/// pass from `from` to `to` samples per pixel: `from + STEP_SPP`,
/// `from + 2 STEP_SPP`, …, `to` (none when `to <= from`).
pub fn advance_steps(from: u32, to: u32) -> impl Iterator<Item = u32> {
    (from..to)
        .step_by(STEP_SPP as usize)
        .map(move |a| a.saturating_add(STEP_SPP).min(to))
}

/// The AOV layers the viewer needs (depth and CoC view modes, focus
/// peaking, the saved file), added to the scene's own.
pub const VIEW_AOVS: [Aov; 2] = [Aov::Depth, Aov::Coc];

/// The denoiser's guides (`D`, [`super::denoise`]), in every
/// full-resolution pass: the integrator traces them for every sample
/// anyway (summing them costs two additions per sample), so `D` denoises
/// the pass in hand without restarting, and the beauty is the same with
/// them or without.
pub const GUIDE_AOVS: [Aov; 2] = [Aov::Albedo, Aov::Normal];

/// The settings of a full-resolution pass: the scene's, with
/// [`VIEW_AOVS`] and [`GUIDE_AOVS`] added.
pub fn full_settings(s: &Settings) -> Settings {
    let mut s = s.clone();
    for a in VIEW_AOVS.into_iter().chain(GUIDE_AOVS) {
        if !s.aovs.contains(&a) {
            s.aovs.push(a);
        }
    }
    s
}

/// The settings of the preview: one sample per pixel, no adaptive rounds,
/// the view's AOVs only.
pub fn preview_settings(s: &Settings) -> Settings {
    Settings {
        spp: 1,
        adaptive: None,
        aovs: VIEW_AOVS.to_vec(),
        ..s.clone()
    }
}

/// Which image a [`Frame`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The low-resolution preview (one sample per block).
    Preview,
    /// A full-resolution pass: every pixel has `spp` of `target` samples.
    Pass { spp: u32, target: u32 },
}

/// One image from the worker.
pub struct Frame {
    /// The job it belongs to (frames of superseded jobs are dropped).
    pub generation: u64,
    pub stage: Stage,
    /// The image and its AOV layers (preview resolution for the preview).
    pub image: Rendered,
    /// The full-resolution scene it shows (picking, saving, writing back).
    pub scene: Arc<LoadedScene>,
    /// The settings the full passes follow.
    pub settings: Arc<Settings>,
    /// Wall-clock seconds of this pass, time paused left out.
    pub pass_seconds: f64,
    /// Camera samples of this pass per second.
    pub samples_per_second: f64,
    /// Whether this is the last pass of the job (the image has converged
    /// to the target).
    pub last: bool,
}

/// What the worker sends.
pub enum Message {
    Frame(Box<Frame>),
    /// The job's scene could not be built (an edited value was refused).
    Failed {
        generation: u64,
        error: SceneError,
    },
}

/// A job: render `state` from zero samples.
struct Job {
    generation: u64,
    state: ViewState,
    cancel: Arc<AtomicBool>,
}

/// Where the render waits while paused: read before every pass and after
/// every tile (the progress hook of [`Progressive::advance`], which runs
/// on the render thread that finished the tile).
#[derive(Default)]
struct Gate {
    state: Mutex<Pause>,
    /// Signalled on resume and on cancel.
    wake: Condvar,
    /// Tiles finished since the worker started (all jobs, previews
    /// included), a count.
    tiles: AtomicU64,
}

/// Whether the render is paused, why, and for how long it has been.
#[derive(Default)]
struct Pause {
    /// The window is hidden ([`Worker::set_paused`]).
    hidden: bool,
    /// The denoise thread holds the render ([`Hold`]).
    held: bool,
    /// When the current pause began; `None` while running.
    since: Option<Instant>,
    /// Time spent in the pauses that have ended.
    before: Duration,
}

impl Gate {
    fn lock(&self) -> std::sync::MutexGuard<'_, Pause> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Waits while paused, unless `cancel` is raised (a new job or the
    /// viewer closing: the pass is then dropped at once).
    fn wait(&self, cancel: &AtomicBool) {
        let _running = self
            .wake
            .wait_while(self.lock(), |p| {
                p.since.is_some() && !cancel.load(Ordering::Relaxed)
            })
            .unwrap_or_else(|e| e.into_inner());
    }

    /// Sets one reason of the pause (`hidden` or `held`) and wakes the
    /// waiting threads; the render is paused while either is set.
    fn set(&self, reason: fn(&mut Pause) -> &mut bool, on: bool) {
        let mut p = self.lock();
        *reason(&mut p) = on;
        let paused = p.hidden || p.held;
        match (p.since, paused) {
            (None, true) => p.since = Some(Instant::now()),
            (Some(t), false) => {
                p.before += t.elapsed();
                p.since = None;
            }
            _ => {}
        }
        drop(p);
        self.wake.notify_all();
    }

    /// Wakes the waiting threads after a cancel flag was raised (taking
    /// the lock first, so a thread between its test and its wait is not
    /// missed).
    fn cancelled(&self) {
        let _held = self.lock();
        self.wake.notify_all();
    }

    fn is_hidden(&self) -> bool {
        self.lock().hidden
    }

    /// Time spent paused since the worker started, the pause in progress
    /// included.
    fn paused_time(&self) -> Duration {
        let p = self.lock();
        p.before + p.since.map_or(Duration::ZERO, |t| t.elapsed())
    }
}

/// Pauses the render of a [`Worker`] ([`Worker::hold`]): not a change,
/// like a hidden window's pause.
#[derive(Clone)]
pub struct Hold(Arc<Gate>);

impl Hold {
    /// Holds the render until the guard is dropped (or the next job).
    pub fn held(&self) -> Held<'_> {
        self.0.set(|p| &mut p.held, true);
        Held(self)
    }
}

/// The render held by [`Hold::held`], released on drop.
pub struct Held<'a>(&'a Hold);

impl Drop for Held<'_> {
    fn drop(&mut self) {
        self.0.0.set(|p| &mut p.held, false);
    }
}

/// The render worker thread and its channels.
pub struct Worker {
    jobs: Option<Sender<Job>>,
    frames: Receiver<Message>,
    cancel: Mutex<Arc<AtomicBool>>,
    gate: Arc<Gate>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts the worker thread for scenes of `source`.
    pub fn start(source: Arc<Source>) -> Worker {
        let (jobs, job_rx) = mpsc::channel::<Job>();
        let (frame_tx, frames) = mpsc::channel();
        let gate = Arc::new(Gate::default());
        let worker_gate = gate.clone();
        let thread = std::thread::Builder::new()
            .name("dofray-view-render".into())
            .spawn(move || {
                // Blocks while there is nothing to do: no CPU when idle.
                while let Ok(mut job) = job_rx.recv() {
                    while let Ok(newer) = job_rx.try_recv() {
                        job = newer;
                    }
                    if run(&source, &job, &worker_gate, &frame_tx).is_err() {
                        return; // the viewer is gone
                    }
                }
            })
            .expect("the viewer's render thread starts");
        Worker {
            jobs: Some(jobs),
            frames,
            cancel: Mutex::new(Arc::new(AtomicBool::new(false))),
            gate,
            thread: Some(thread),
        }
    }

    /// Pauses (`true`) or resumes (`false`) the render in flight: paused,
    /// the render threads stop at the next tile boundary and take no CPU;
    /// resumed, the job goes on where it stopped (nothing is redone, the
    /// image is the same). A job submitted while paused waits too.
    pub fn set_paused(&self, paused: bool) {
        self.gate.set(|p| &mut p.hidden, paused);
    }

    /// Whether the worker is paused ([`Worker::set_paused`]).
    pub fn paused(&self) -> bool {
        self.gate.is_hidden()
    }

    /// A handle that pauses the render for a while ([`Hold::held`]), as
    /// [`Worker::set_paused`] does, for the denoise thread; the next
    /// [`Worker::submit`] lifts it.
    pub fn hold(&self) -> Hold {
        Hold(self.gate.clone())
    }

    /// Tiles finished since the worker started, a count (the passes'
    /// tiles and the previews'): it stands still while paused.
    pub fn tiles_done(&self) -> u64 {
        self.gate.tiles.load(Ordering::Relaxed)
    }

    /// Cancels the job in flight and starts rendering `state` from zero.
    pub fn submit(&self, generation: u64, state: ViewState) {
        let cancel = Arc::new(AtomicBool::new(false));
        {
            let mut c = self.cancel.lock().unwrap_or_else(|e| e.into_inner());
            c.store(true, Ordering::Relaxed);
            *c = cancel.clone();
        }
        self.gate.cancelled();
        self.gate.set(|p| &mut p.held, false);
        if let Some(tx) = &self.jobs {
            // A send fails only when the thread has ended; the viewer then
            // sees no frames and says so.
            let _ = tx.send(Job {
                generation,
                state,
                cancel,
            });
        }
    }

    /// The next message, if one is waiting.
    pub fn try_recv(&self) -> Option<Message> {
        self.frames.try_recv().ok()
    }

    /// The next message, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: std::time::Duration) -> Option<Message> {
        self.frames.recv_timeout(timeout).ok()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.cancel
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .store(true, Ordering::Relaxed);
        self.gate.cancelled();
        self.jobs = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Runs one job; `Err` when the receiver is gone. Waits at `gate` while
/// paused: before each pass and after each tile.
fn run(source: &Source, job: &Job, gate: &Gate, tx: &Sender<Message>) -> Result<(), ()> {
    let cancelled = || job.cancel.load(Ordering::Relaxed);
    let hold = || gate.wait(&job.cancel);
    let after_tile = |_done: u64, _total: u64| {
        gate.tiles.fetch_add(1, Ordering::Relaxed);
        gate.wait(&job.cancel);
    };
    let send = |m: Message| tx.send(m).map_err(|_| ());
    let fail = |error| {
        send(Message::Failed {
            generation: job.generation,
            error,
        })
    };
    let full = match source.build(&job.state, false) {
        Ok(s) => Arc::new(s),
        Err(e) => return fail(e),
    };
    let settings = Arc::new(full_settings(&full.settings));
    if cancelled() {
        return Ok(());
    }
    // The preview.
    let preview = match source.build(&job.state, true) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    let ps = preview_settings(&preview.settings);
    hold();
    let t0 = Instant::now();
    let paused0 = gate.paused_time();
    let Ok(p) = Progressive::new(&preview.scene, &ps) else {
        return Ok(());
    };
    // A cancelled job's render is dropped (the next job starts anew), so
    // no copy of the state is kept for a restore.
    let Some(mut p) = p.advance_or_drop(1, &job.cancel, Some(&after_tile)) else {
        return Ok(());
    };
    let image = p.image();
    let secs = (t0.elapsed().saturating_sub(gate.paused_time() - paused0)).as_secs_f64();
    send(Message::Frame(Box::new(Frame {
        generation: job.generation,
        stage: Stage::Preview,
        samples_per_second: image.stats.samples as f64 / secs.max(1e-9),
        image,
        scene: full.clone(),
        settings: settings.clone(),
        pass_seconds: secs,
        last: false,
    })))?;
    drop(p);
    // Full-resolution passes.
    let Ok(mut prog) = Progressive::new(&full.scene, &settings) else {
        return Ok(());
    };
    let passes = full_passes(settings.max_spp(), is_progressive(settings.sampler));
    let pixels = settings.width as f64 * settings.height as f64;
    let mut done = 0u32;
    for (i, &n) in passes.iter().enumerate() {
        let t = Instant::now();
        let paused0 = gate.paused_time();
        // In steps of at most STEP_SPP samples per pixel (the image at `n`
        // is the same however the samples are split into calls).
        for at in advance_steps(done, n) {
            hold();
            prog = match prog.advance_or_drop(at, &job.cancel, Some(&after_tile)) {
                Some(p) => p,
                None => return Ok(()),
            };
        }
        let image = prog.image();
        let secs = (t.elapsed().saturating_sub(gate.paused_time() - paused0)).as_secs_f64();
        send(Message::Frame(Box::new(Frame {
            generation: job.generation,
            stage: Stage::Pass {
                spp: n,
                target: settings.max_spp(),
            },
            image,
            scene: full.clone(),
            settings: settings.clone(),
            pass_seconds: secs,
            samples_per_second: (n - done) as f64 * pixels / secs.max(1e-9),
            last: i + 1 == passes.len(),
        })))?;
        done = n;
    }
    Ok(())
}
