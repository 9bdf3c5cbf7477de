//! `D`: the denoised display. The full-resolution passes carry the
//! denoiser's guides ([`super::schedule::GUIDE_AOVS`]: they cost the
//! render nothing, the integrator traces them anyway), and a thread of its
//! own ([`DenoiseWorker`]) denoises the latest pass with Open Image
//! Denoise ([`crate::denoise`], on [`threads`] threads: the first
//! denoised frame of a click is what the user waits for), so that input
//! and accumulation never wait for it:
//!
//! - only the newest request is kept: a pass that arrives while another
//!   is denoised replaces the one waiting (stale ones are dropped);
//! - the first pass of a job (a change: a focus click) is denoised at once,
//!   with the render held meanwhile ([`super::schedule::Hold`]: the
//!   library then has the whole machine for the frame the user waits
//!   for), and so is the last (the render is idle then);
//! - the passes between are denoised at most every
//!   [`MIN_INTERVAL`], and no sooner than [`DUTY`] times the last denoise's
//!   own duration times its thread count `T` after it: the denoiser then
//!   takes `T/(1 + DUTY·T)` of one core from the render, at most
//!   `1/DUTY` (a ninth for one thread, 2/17 for two: about 6 % of two
//!   cores; the accumulation's slowdown target is 10 %).
//!
//! The library keeps its device and filter between passes
//! ([`Denoiser::denoise`]), so only the first denoise of a size pays for
//! the filter's setup.
//!
//! The layering of a saved denoised image (the beauty denoised, the noisy
//! one kept as the layer `noisy`, `dofray:denoiser` in the metadata) is
//! [`layered`]: the one of `dofray render --denoise` (`tools::denoise`,
//! which sits above the viewer and is not imported here).

use super::schedule::{Frame, Hold};
use crate::denoise::{self, Denoiser, Guides, Quality};
use crate::io::denoised::{lay_out, layer_rgb};
use crate::io::image::OutputImage;
use crate::render::Rendered;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Where the viewer gets its library: [`Denoiser::shared`] (found once per
/// process), or a test's. The error is the [`crate::denoise::DenoiseError`]'s text.
pub type Find = Arc<dyn Fn() -> Result<&'static Denoiser, String> + Send + Sync>;

/// The library as `dofray render --denoise` finds it.
pub fn shared() -> Find {
    Arc::new(|| Denoiser::shared().map_err(|e| e.to_string()))
}

/// The shortest time between two denoises of one job's passes (the first
/// and the last pass are denoised at once).
pub const MIN_INTERVAL: Duration = Duration::from_millis(250);

/// A denoise of a job's intermediate pass starts no sooner than this many
/// times the previous denoise's duration (times [`threads`]) after it
/// ended.
pub const DUTY: f64 = 8.0;

/// OIDN's thread count in the viewer: the machine's hardware threads, as
/// the render's (the duty cycle, not the thread count, bounds its share).
pub fn threads() -> u32 {
    std::thread::available_parallelism().map_or(1, |n| n.get()) as u32
}

pub use crate::io::denoised::{DENOISE_SECONDS_KEY, DENOISER_KEY, NOISY_LAYER};

/// A denoised pass.
pub struct Denoised {
    /// The job (the viewer's generation) of the pass.
    pub generation: u64,
    /// The pass it was computed from (its beauty is the noisy image).
    pub source: Arc<Frame>,
    /// The pass's image with the beauty denoised (its layers the pass's).
    pub image: Rendered,
    pub quality: Quality,
    /// Seconds in the library.
    pub seconds: f64,
    /// When the pass was handed to the denoiser and when it was done.
    pub requested: Instant,
    pub done: Instant,
    /// `Intel Open Image Denoise 2.5.1, quality fast, guides albedo+normal`.
    pub what: String,
}

/// What the denoise thread sends.
pub enum Outcome {
    Done(Box<Denoised>),
    /// The library reported an error (its text).
    Failed {
        generation: u64,
        error: String,
    },
}

struct Request {
    generation: u64,
    frame: Arc<Frame>,
    quality: Quality,
    at: Instant,
}

/// The denoise thread and its channels.
pub struct DenoiseWorker {
    requests: Option<Sender<Request>>,
    results: Receiver<Outcome>,
    thread: Option<JoinHandle<()>>,
}

impl DenoiseWorker {
    /// Starts the thread for `denoiser`; it holds the render through
    /// `hold` while it denoises a job's first pass.
    pub fn start(denoiser: &'static Denoiser, hold: Hold) -> DenoiseWorker {
        let (requests, rx) = mpsc::channel::<Request>();
        let (tx, results) = mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("dofray-view-denoise".into())
            .spawn(move || serve(denoiser, &rx, &tx, &hold))
            .expect("the viewer's denoise thread starts");
        DenoiseWorker {
            requests: Some(requests),
            results,
            thread: Some(thread),
        }
    }

    /// Asks for `frame` (a full-resolution pass of job `generation`) to be
    /// denoised at `quality`; a request still waiting is replaced.
    pub fn submit(&self, generation: u64, frame: Arc<Frame>, quality: Quality) {
        if let Some(tx) = &self.requests {
            let _ = tx.send(Request {
                generation,
                frame,
                quality,
                at: Instant::now(),
            });
        }
    }

    /// The next result, if one is waiting.
    pub fn try_recv(&self) -> Option<Outcome> {
        self.results.try_recv().ok()
    }
}

impl Drop for DenoiseWorker {
    fn drop(&mut self) {
        self.requests = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The newest of the requests waiting on `rx` after `first` (`None`: the
/// viewer is gone).
fn newest(first: Request, rx: &Receiver<Request>) -> Request {
    let mut r = first;
    while let Ok(n) = rx.try_recv() {
        r = n;
    }
    r
}

/// The thread's loop: the newest request, denoised when it is due.
fn serve(denoiser: &'static Denoiser, rx: &Receiver<Request>, tx: &Sender<Outcome>, hold: &Hold) {
    // The job and the end and duration of the last denoise.
    let mut last: Option<(u64, Instant, Duration)> = None;
    let Ok(first) = rx.recv() else { return };
    let mut pending = newest(first, rx);
    loop {
        // Due: a new job's first pass and a job's last pass at once, the
        // others after the pause of the duty cycle; a newer request that
        // arrives meanwhile replaces the waiting one.
        let due = match last {
            Some((g, end, took)) if g == pending.generation && !pending.frame.last => {
                end + MIN_INTERVAL.max(took.mul_f64(DUTY * f64::from(threads())))
            }
            _ => Instant::now(),
        };
        let wait = due.saturating_duration_since(Instant::now());
        if !wait.is_zero() {
            match rx.recv_timeout(wait) {
                Ok(r) => {
                    pending = newest(r, rx);
                    continue;
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => return,
            }
        }
        let t0 = Instant::now();
        // A job's first denoise holds the render (a newer job lifts it;
        // one submitted just before the hold waits at most this denoise).
        let first = last.is_none_or(|(g, _, _)| g != pending.generation) && !pending.frame.last;
        let held = first.then(|| hold.held());
        let outcome = denoise_frame(denoiser, &pending);
        drop(held);
        last = Some((pending.generation, Instant::now(), t0.elapsed()));
        if tx.send(outcome).is_err() {
            return;
        }
        pending = match rx.recv() {
            Ok(r) => newest(r, rx),
            Err(_) => return,
        };
    }
}

fn denoise_frame(denoiser: &Denoiser, r: &Request) -> Outcome {
    let image = &r.frame.image;
    let fail = |error: String| Outcome::Failed {
        generation: r.generation,
        error,
    };
    let (Some(albedo), Some(normal)) = (
        layer_rgb(&image.layers, "albedo"),
        layer_rgb(&image.layers, "normal"),
    ) else {
        return fail("the pass has no albedo and normal guides".into());
    };
    let d = match denoiser.denoise(&denoise::Request {
        width: image.width,
        height: image.height,
        beauty: &image.pixels,
        guides: Some(Guides {
            albedo: &albedo,
            normal: &normal,
        }),
        quality: r.quality,
        prefilter: None,
        threads: threads(),
    }) {
        Ok(d) => d,
        Err(e) => return fail(e.to_string()),
    };
    let mut out = image.clone();
    out.pixels = d.pixels;
    Outcome::Done(Box::new(Denoised {
        generation: r.generation,
        source: r.frame.clone(),
        image: out,
        quality: r.quality,
        seconds: d.seconds,
        requested: r.at,
        done: Instant::now(),
        what: format!(
            "Intel Open Image Denoise {}, quality {}, guides albedo+normal",
            denoiser.version,
            r.quality.name()
        ),
    }))
}

/// `image` (a pass, as `P` writes it) with the beauty replaced by the
/// denoised `d`: the noisy beauty kept as the layer [`NOISY_LAYER`], and
/// [`DENOISER_KEY`] and [`DENOISE_SECONDS_KEY`] in the metadata, as
/// `dofray render --denoise` lays its output out.
pub fn layered(mut image: OutputImage, d: &Denoised) -> OutputImage {
    lay_out(&mut image, d.image.pixels.clone(), &d.what, d.seconds);
    image
}
