//! `dofray render` as library steps: [`RenderJob::prepare`] checks the
//! output paths and loads the scene (and, with `--resume`, the state an
//! interrupted render left), [`RenderJob::render`] renders it in passes
//! that a cancel flag (Ctrl-C, [`cancel_on_ctrl_c`]) can stop between,
//! [`RenderJob::write`] writes the image (and its AOV sidecar, and the
//! resume file of an interrupted render) and returns the [`Summary`] to
//! print.
//!
//! # Passes, interruption and resuming
//!
//! A render without adaptive sampling goes in passes ending at the sample
//! counts of [`pass_schedule`]: 1, 2, 4, 8, … per pixel, doubling until a
//! pass would add more than an eighth of the total, then steps of an
//! eighth (`ceil(spp / 8)`) up to `spp`; after the first pass, each pass
//! also holds at least [`PASS_SECONDS`] of work at the first pass's rate,
//! since a pass has fixed costs. Every boundary is a complete image, so a
//! Ctrl-C loses at most the pass in flight: at most an eighth of the
//! render or about a second of work, whichever is more. The image does
//! not depend on the passes. With adaptive sampling the
//! passes are its rounds (`min_spp`, `2·min_spp`, …).
//!
//! An interrupted render writes the image at the samples reached (its
//! `dofray:spp` says how many, `dofray:interrupted` that it stopped) to
//! [`partial_path`] (`NAME.partial.EXT`), never under the output's own
//! name, and the exact running sums to [`resume_path`]
//! (`OUT.dofray-resume`).
//! `--resume` goes on from them: for `independent` and `sobol`, whose
//! sample patterns do not depend on the total, to any `spp` at least the
//! one reached, and the result is bit-identical to an uninterrupted render
//! of that `spp`; `stratified`, `uniform` and `zsobol` lay their patterns
//! out for the planned total, so they resume only to the same total
//! (also bit-identical). Adaptive renders resume at their round
//! boundaries. The resume file and the partial image are removed once a
//! render completes.
//!
//! The output's folder and its missing parents are created once the scene
//! is loaded, before the render starts.

use super::frames::{FRAME_KEY, frame_is_complete};
use super::{Error, OutputRole, UsageError, lists, tiles};
use crate::denoise::{Denoiser, Quality};
use crate::io::image::Format;
use crate::io::image::{self as image_io, OutputImage, RgbImage};
use crate::render::output::{
    check_output_path_creatable, create_output_folder, needs_sidecar, output_files, partial_path,
    render_metadata, sidecar_path,
};
use crate::render::resume::{ResumeHeader, resume_path, write_resume};
use crate::render::{self, Advance, Progressive, RenderState, RenderStats, Rendered, Settings};
use crate::sampling::sampler::SamplerKind;
use crate::scene::Scene;
use crate::scene::build::{FrameInfo, LoadedScene, Overrides};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU32, Ordering};
use std::time::Instant;

pub mod command;
mod resume;
mod sequence;
pub use command::{Event, OnEvent, Outcome, RenderArgs, run};
use resume::{frame_identity, load_resume, resume_header, scene_bytes};

/// Exit code of a render stopped by Ctrl-C (128 + SIGINT), whether it
/// wrote the image so far (first Ctrl-C) or not (second).
pub const EXIT_INTERRUPTED: u8 = 130;

/// Where a render job is, for a second Ctrl-C ([`cancel_on_ctrl_c`]):
/// rendering (0), writing its outputs (1) or done writing them (2).
static OUTPUT_STATE: AtomicU8 = AtomicU8::new(0);
const RENDERING: u8 = 0;
const WRITING: u8 = 1;
const WRITTEN: u8 = 2;

/// Installs the Ctrl-C (SIGINT) handler of `dofray render` and returns the
/// flag it raises: the first Ctrl-C sets it (the render stops after the
/// samples in flight and writes what it has) and says so on standard
/// error. A second, while the render runs, exits at once with
/// [`EXIT_INTERRUPTED`], writing nothing. Once the outputs are being
/// written it lets them finish (each is written whole, and no temporary
/// file is left behind), and once they are written it says so and exits
/// at once: it never claims that nothing was written when an image was.
pub fn cancel_on_ctrl_c() -> Result<&'static AtomicBool, Error> {
    static CANCEL: AtomicBool = AtomicBool::new(false);
    static PRESSES: AtomicU32 = AtomicU32::new(0);
    ctrlc::set_handler(|| {
        if PRESSES.fetch_add(1, Ordering::SeqCst) == 0 {
            CANCEL.store(true, Ordering::SeqCst);
            eprintln!(
                "\ninterrupted: finishing the samples in flight, then writing the image so far (Ctrl-C again to quit without writing)"
            );
            return;
        }
        match OUTPUT_STATE.load(Ordering::SeqCst) {
            RENDERING => {
                eprintln!("\ninterrupted again: quitting without writing");
                std::process::exit(i32::from(EXIT_INTERRUPTED));
            }
            WRITING => eprintln!(
                "\ninterrupted again: the image is being written; quitting once it is complete"
            ),
            // WRITTEN (the only other value stored).
            _ => {
                eprintln!("\ninterrupted again: the image was already written; quitting");
                std::process::exit(i32::from(EXIT_INTERRUPTED));
            }
        }
    })
    .map_err(|e| Error::Signal(e.to_string()))?;
    Ok(&CANCEL)
}

/// Sample counts per pixel at the end of each pass of a render from
/// `start` to `total` samples (see the module docs): doubling from 1,
/// each step at most `ceil(total / 8)` but at least `min_step` (≥ 1);
/// ends with `total`; empty when `start ≥ total`.
pub fn pass_schedule(start: u32, total: u32, min_step: u32) -> Vec<u32> {
    let cap = total.div_ceil(8).max(1);
    let mut out = Vec::new();
    let mut b = 1u32;
    while b < total {
        if b > start {
            out.push(b);
        }
        b = b.saturating_add(b.min(cap).max(min_step)).min(total);
    }
    if total > start {
        out.push(total);
    }
    out
}

/// Wall-clock seconds of work a pass may hold beyond an eighth of the
/// render: the passes after the first take at least
/// `PASS_SECONDS / (seconds per sample of the first pass)` samples, so a
/// short render is not cut into passes whose fixed costs (every pixel
/// visited again, the BVH fetched again from memory for each pass)
/// outweigh what an interruption could lose. (bench.toml at 16 spp: 9
/// passes cost 1.33× one pass; see docs/benchmarks.md.)
pub const PASS_SECONDS: f64 = 1.0;

/// The smallest pass after a first pass of `samples` per pixel that took
/// `seconds`: [`PASS_SECONDS`] of work at that rate (at least 1 sample).
pub fn min_pass_step(samples: u32, seconds: f64) -> u32 {
    let per_sample = seconds / f64::from(samples.max(1));
    if per_sample > 0.0 && per_sample.is_finite() {
        (PASS_SECONDS / per_sample).clamp(1.0, f64::from(u32::MAX)) as u32
    } else {
        1
    }
}

/// Whether a sampler's patterns do not depend on the planned total, so
/// that a render can be resumed to another sample count (see
/// [`Progressive`]).
fn resumes_to_any_total(kind: SamplerKind) -> bool {
    match kind {
        SamplerKind::Independent | SamplerKind::Sobol => true,
        SamplerKind::Stratified | SamplerKind::Uniform | SamplerKind::ZSobol => false,
    }
}

/// Header key of the window rendered (`--crop`, `--tile`; `full`).
const WINDOW_KEY: &str = "window";

/// Header key of the samples per pixel reached (not compared on resume).
const SPP_REACHED: &str = "spp_reached";

/// A loaded scene, ready to render to checked output paths.
pub struct RenderJob {
    scene: Scene,
    settings: Settings,
    output: PathBuf,
    /// Whether `output` was chosen by default (no `-o`).
    default_output: bool,
    /// What a resumed render must match ([`ResumeHeader`]).
    header: ResumeHeader,
    /// The frame, for an animated scene.
    frame: Option<FrameInfo>,
    /// The frame's identity in its file's metadata ([`FRAME_KEY`]).
    identity: Option<String>,
    /// The state to go on from (`--resume`).
    resume: Option<RenderState>,
    /// Samples per pixel the resumed state had reached.
    resumed_spp: Option<u32>,
    /// What scene building warns of (a scene with no light, ...).
    warnings: Vec<String>,
    /// Seconds spent reading and building the scene.
    load_seconds: f64,
    /// The metadata of a crop or tile render ([`tiles::tile_metadata`]).
    tile_metadata: Vec<(String, String)>,
    /// The denoiser and its quality (`--denoise`), found before rendering.
    denoiser: Option<(&'static Denoiser, Quality)>,
}

/// What [`RenderJob::render`] gives back: the image, and whether it was
/// interrupted (then with the state to save).
pub struct Run {
    rendered: Rendered,
    /// The running sums of an interrupted render.
    interrupted: Option<RenderState>,
    /// Samples per pixel every pixel reached.
    spp: u32,
}

/// What [`RenderJob::prepare`] is asked for: the flags of `dofray render`
/// that shape one image. [`Default`] is the built-in demo to its default
/// output, without flags.
#[derive(Clone, Debug, Default)]
pub struct JobRequest {
    /// The scene file; `None`: the built-in demo.
    pub scene: Option<PathBuf>,
    /// The output (`-o`); `None`: [`default_output_path`].
    pub output: Option<PathBuf>,
    /// The flags laid over the scene's values.
    pub overrides: Overrides,
    /// `--aov`: comma-separated AOV names (`""` for none), replacing the
    /// scene's `[film] aovs`; `None`: the scene's.
    pub aov: Option<String>,
    /// `--resume`: go on from the output's resume file.
    pub resume: bool,
    /// The frame of an animated scene; `None`: frame 0 of an animated
    /// scene, the still image otherwise.
    pub frame: Option<u32>,
    /// `--crop` or `--tile`; `None`: the whole image.
    pub region: Option<tiles::Region>,
}

impl RenderJob {
    /// Checks the output path (`-o`, or by default `SCENE.png` beside the
    /// scene file, `dofray-demo.png` in the current folder for the demo),
    /// applies `--aov` over the overrides, loads the scene (the demo when
    /// `None`) and checks the path of the AOV sidecar a non-EXR output
    /// with layers needs. With `resume`, reads the resume file of the
    /// output and checks that it belongs to this render (bad input
    /// otherwise, naming what differs).
    ///
    /// For a frame of an animated scene, the frame's identity (its number
    /// and the hash of its resume header) goes into the image's metadata
    /// ([`FRAME_KEY`]), and the frame number into the resume header.
    pub fn prepare(request: JobRequest) -> Result<RenderJob, Error> {
        let JobRequest {
            scene,
            output,
            mut overrides,
            aov,
            resume,
            frame,
            region,
        } = request;
        let (scene, region) = (scene.as_deref(), region.as_ref());
        let default_output = output.is_none();
        let output = output.unwrap_or_else(|| default_output_path(scene));
        check_render_output(&output, OutputRole::Image)?;
        let t_load = Instant::now();
        if let Some(l) = &aov {
            let items = lists::list_items(l).map_err(UsageError::AovList)?;
            overrides.aovs = Some(items.iter().map(|s| s.to_string()).collect());
        }
        if let Some(r) = region
            && Format::from_path(&output) != Some(Format::Exr)
        {
            let flag = match r {
                tiles::Region::Crop(_) => "--crop",
                tiles::Region::Tile(_) => "--tile",
            };
            return Err(UsageError::Region(format!(
                "{flag} writes an EXR whose data window is the region (for dofray merge); -o '{}' must end in .exr",
                output.display()
            ))
            .into());
        }
        let LoadedScene {
            scene: built,
            mut settings,
            mut warnings,
            description,
            frame: frame_info,
            ..
        } = super::load_scene_frame(scene, &overrides, frame)?;
        let mut tile_metadata = Vec::new();
        if let Some(region) = region {
            let (window, tile) = tiles::resolve(region, settings.width, settings.height)?;
            settings.crop = Some(window);
            let hash = tiles::scene_hash(&description);
            tile_metadata = tiles::tile_metadata(&settings, window, tile, &hash);
        }
        let load_seconds = t_load.elapsed().as_secs_f64();
        let denoiser = find_denoiser(&settings, region.is_some(), &mut warnings)?;
        if !settings.aovs.is_empty() && needs_sidecar(&output) {
            check_render_output(&sidecar_path(&output), OutputRole::AovSidecar)?;
        }
        let mut header = resume_header(&scene_bytes(scene)?, &built, &settings);
        if let Some(f) = &frame_info {
            header.keys.push(("frame".into(), f.frame.to_string()));
        }
        let identity = frame_info.map(|f| frame_identity(&header, &settings, f));
        let mut job = RenderJob {
            scene: built,
            settings,
            output,
            default_output,
            header,
            resume: None,
            resumed_spp: None,
            warnings,
            load_seconds,
            tile_metadata,
            frame: frame_info,
            identity,
            denoiser,
        };
        if resume {
            job.resume_from_file()?;
        }
        create_output_folder(&job.output).map_err(|source| Error::OutputPath {
            source,
            role: OutputRole::Image,
        })?;
        Ok(job)
    }

    /// Goes on from the resume file of the output ([`resume_path`]): it
    /// must belong to this render (bad input otherwise, naming what
    /// differs).
    pub fn resume_from_file(&mut self) -> Result<(), Error> {
        let (state, reached) = load_resume(&self.output, &self.header, &self.settings)?;
        self.resume = Some(state);
        self.resumed_spp = Some(reached);
        Ok(())
    }

    /// Samples per pixel of the state [`RenderJob::resume_from_file`]
    /// read, if it read one.
    pub fn resumed_spp(&self) -> Option<u32> {
        self.resumed_spp
    }

    /// Samples per pixel asked for (adaptive: `max_spp`).
    pub fn planned_spp(&self) -> u32 {
        self.settings.max_spp()
    }

    /// The rendered image as an 8-bit output shows it: each pixel through
    /// the scene's view (exposure and tone curve, as
    /// [`output_files`] does for a PNG), values 0..1 before the sRGB
    /// encoding. `None` when the render was interrupted.
    pub fn display_image(&self, run: Run) -> Option<RgbImage> {
        if run.interrupted.is_some() {
            return None;
        }
        let r = run.rendered;
        let view = self.settings.view;
        Some(RgbImage {
            width: r.width,
            height: r.height,
            pixels: r.pixels.into_iter().map(|p| view.display(p)).collect(),
        })
    }

    /// The output path.
    pub fn output(&self) -> &Path {
        &self.output
    }

    /// The frame this job renders, for an animated scene.
    pub fn frame(&self) -> Option<FrameInfo> {
        self.frame
    }

    /// Whether the output already holds this very frame, complete
    /// ([`frame_is_complete`]): what `--resume` of a sequence skips.
    /// Always false for a still image.
    pub fn output_is_complete(&self) -> bool {
        match &self.identity {
            Some(id) => {
                frame_is_complete(&self.output, self.settings.width, self.settings.height, id)
            }
            None => false,
        }
    }

    /// The output path, when it was chosen by default (no `-o`).
    pub fn default_output(&self) -> Option<&Path> {
        self.default_output.then_some(self.output.as_path())
    }

    /// What scene building warns of, one line each.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The sampler's advice for the sample count, if any (a warning).
    pub fn advice(&self) -> Option<String> {
        self.settings.sampler.advice(self.settings.spp)
    }

    /// Scene statistics (`--stats`): shapes, BVH, memory; the light tree;
    /// load time; three lines.
    pub fn scene_stats(&self) -> String {
        let s = self.scene.primitives.stats();
        let ls = &self.scene.light_sampler;
        let (tree_s, tree_bytes) = ls.build_cost();
        format!(
            "scene: {} shapes, {} triangles, {} spheres, {} quads; BVH: {} nodes (4-wide), SAH cost {:.1} (binary {:.1}), built in {:.3} s; {:.1} MiB ({:.1} bytes/triangle, {:.1} read by the tracer)\nlights: {} lights, {} emitters in the light tree, built in {:.3} s ({:.1} % of the BVH's build); {:.1} MiB\nload + build: {:.3} s",
            self.scene.shapes.len(),
            s.triangles,
            s.spheres,
            s.quads,
            s.bvh_nodes,
            s.sah_wide,
            s.sah_binary,
            s.build_seconds,
            s.bytes as f64 / (1024.0 * 1024.0),
            s.bytes as f64 / s.triangles.max(1) as f64,
            s.trace_bytes as f64 / s.triangles.max(1) as f64,
            self.scene.lights.len(),
            ls.tree_units(),
            tree_s,
            100.0 * tree_s / s.build_seconds.max(1e-9),
            tree_bytes as f64 / (1024.0 * 1024.0),
            self.load_seconds
        )
    }

    /// Renders in passes ([`pass_schedule`], or the adaptive rounds), from
    /// the resumed state if any; `progress` is called as tiles finish
    /// ([`RenderProgress`]); `cancel` (e.g. [`cancel_on_ctrl_c`]) is read
    /// between tiles and stops the render at the last whole pass.
    pub fn render(
        &mut self,
        progress: Option<ProgressFn>,
        cancel: Option<&AtomicBool>,
    ) -> Result<Run, Error> {
        OUTPUT_STATE.store(RENDERING, Ordering::SeqCst);
        let mut p = match self.resume.take() {
            Some(state) => {
                Progressive::resume(&self.scene, &self.settings, state).map_err(|e| match e {
                    render::ResumeError::Render(e) => Error::Render(e),
                    render::ResumeError::State(e) => Error::Resume(e.to_string()),
                })?
            }
            None => Progressive::new(&self.scene, &self.settings)?,
        };
        let meter = Meter {
            progress,
            t0: Instant::now(),
            start: p.spp(),
            total: self.settings.max_spp(),
        };
        let outcome = match self.settings.adaptive {
            Some(a) => advance_adaptive(&mut p, a, &meter, cancel),
            None => advance_in_passes(&mut p, &meter, cancel),
        };
        let spp = p.spp();
        let interrupted = (outcome == Advance::Cancelled).then(|| p.state().clone());
        Ok(Run {
            rendered: p.image(),
            interrupted,
            spp,
        })
    }

    /// Writes the rendered image with its metadata to the output (AOV
    /// layers of a non-EXR output to the sidecar). An interrupted render
    /// first writes its resume file ([`resume_path`]), then its image to
    /// [`partial_path`] instead of the output; a complete one removes what
    /// an earlier interruption left (resume file, partial image).
    pub fn write(&self, run: Run) -> Result<Summary, Error> {
        // A second Ctrl-C from here on lets the outputs finish (see
        // `cancel_on_ctrl_c`).
        OUTPUT_STATE.store(WRITING, Ordering::SeqCst);
        let r = self.write_outputs(run);
        let state = if r.is_ok() { WRITTEN } else { RENDERING };
        OUTPUT_STATE.store(state, Ordering::SeqCst);
        r
    }

    fn write_outputs(&self, run: Run) -> Result<Summary, Error> {
        let Run {
            rendered,
            interrupted,
            spp,
        } = run;
        let metadata = self.metadata(&rendered, interrupted.is_some(), spp);
        let resume_file = resume_path(&self.output);
        if let Some(state) = &interrupted {
            let mut header = self.header.clone();
            header.keys.push((SPP_REACHED.into(), spp.to_string()));
            write_resume(&resume_file, &header, state).map_err(Error::Write)?;
        }
        let written = match interrupted {
            Some(_) => partial_path(&self.output),
            None => self.output.clone(),
        };
        let summary = Summary {
            output: written.clone(),
            sidecar: None,
            width: rendered.width,
            height: rendered.height,
            spp: if self.settings.adaptive.is_some() {
                format!("adaptive, mean {:.1}", rendered.mean_spp())
            } else {
                spp.to_string()
            },
            interrupted: interrupted.as_ref().map(|_| Interrupted {
                planned_spp: self.settings.spp,
                resume_file,
                output: self.output.clone(),
            }),
            stats: rendered.stats,
            load_seconds: self.load_seconds,
            denoised: None,
        };
        let mut image = OutputImage {
            rgb: RgbImage {
                width: rendered.width,
                height: rendered.height,
                pixels: rendered.pixels,
            },
            layers: rendered.layers,
            metadata,
        };
        let denoised = match self.denoiser {
            Some((d, q)) => Some(self.denoise(d, q, &mut image, &written)?),
            None => None,
        };
        let files = output_files(&written, image, self.settings.view);
        image_io::write_outputs(&files).map_err(Error::Write)?;
        if summary.interrupted.is_none() {
            self.remove_leftovers()?;
        }
        Ok(Summary {
            sidecar: files.get(1).map(|(p, _)| p.clone()),
            denoised,
            ..summary
        })
    }

    /// Denoises `image` in place ([`super::denoise::apply`]) once the noisy
    /// image is on disk at `path` (without a frame's identity, so a
    /// sequence's `--resume` does not take it for the finished frame): a
    /// failure or a crash inside the library loses no render time. On an
    /// error the noisy image stays the output.
    fn denoise(
        &self,
        denoiser: &Denoiser,
        quality: Quality,
        image: &mut OutputImage,
        path: &Path,
    ) -> Result<super::denoise::Report, Error> {
        let mut noisy = image.clone();
        noisy.metadata.retain(|(k, _)| k != FRAME_KEY);
        noisy.metadata.push((
            super::denoise::DENOISER_KEY.into(),
            "not applied: the noisy image, written before denoising".into(),
        ));
        image_io::write_outputs(&output_files(path, noisy, self.settings.view))
            .map_err(Error::Write)?;
        let threads = self
            .settings
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            as u32;
        super::denoise::apply(denoiser, quality, image, threads).map_err(|source| {
            Error::DenoiseFailed {
                source,
                kept: path.to_path_buf(),
            }
        })
    }

    /// The metadata of the image: the render's, the tile's, the frame's
    /// (its identity only when complete) and, when `interrupted` at `spp`,
    /// `dofray:interrupted`.
    fn metadata(&self, rendered: &Rendered, interrupted: bool, spp: u32) -> Vec<(String, String)> {
        let mut settings = self.settings.clone();
        if interrupted && settings.adaptive.is_none() {
            settings.spp = spp;
        }
        let mut metadata = render_metadata(&self.scene.camera, &settings, rendered);
        metadata.extend(self.tile_metadata.iter().cloned());
        if let (Some(f), Some(id)) = (&self.frame, &self.identity) {
            metadata.push(("dofray:frame_time_s".into(), format!("{}", f.time_s())));
            if !interrupted {
                metadata.push((FRAME_KEY.into(), id.clone()));
            }
        }
        if interrupted {
            metadata.push((
                "dofray:interrupted".into(),
                format!(
                    "stopped by Ctrl-C at {spp} of {} spp; dofray render --resume goes on",
                    self.settings.spp
                ),
            ));
        }
        metadata
    }

    /// Removes what an earlier interruption left beside the output: the
    /// resume file, the partial image and its AOV sidecar.
    fn remove_leftovers(&self) -> Result<(), Error> {
        let partial = partial_path(&self.output);
        let leftovers = [resume_path(&self.output), sidecar_path(&partial), partial];
        for p in leftovers.iter().filter(|p| p.is_file()) {
            std::fs::remove_file(p).map_err(|e| {
                Error::Write(crate::io::ImageError::Write {
                    path: p.clone(),
                    message: format!("cannot remove what an interrupted render left: {e}"),
                })
            })?;
        }
        Ok(())
    }
}

/// The denoiser `--denoise` asks for, found before any render time is
/// spent; bad input for an image too small. A region is not denoised
/// (with a warning, pushed to `warnings`): `dofray merge --denoise` is.
fn find_denoiser(
    settings: &Settings,
    region: bool,
    warnings: &mut Vec<String>,
) -> Result<Option<(&'static Denoiser, Quality)>, Error> {
    Ok(match settings.denoise {
        Some(_) if settings.width.min(settings.height) < crate::denoise::MIN_SIDE => {
            return Err(crate::denoise::DenoiseError::TooSmall {
                width: settings.width,
                height: settings.height,
            }
            .into());
        }
        Some(q) if !region => Some((Denoiser::shared()?, q)),
        Some(_) => {
            warnings.push("a region (--crop, --tile) is not denoised on its own (its edges would show as seams): `dofray merge --denoise` denoises the merged image".into());
            None
        }
        None => None,
    })
}

/// Checks, before rendering, that `path` can be written as the output
/// `role`, its folder created if missing
/// ([`check_output_path_creatable`]).
pub fn check_render_output(path: &Path, role: OutputRole) -> Result<(), Error> {
    check_output_path_creatable(path).map_err(|source| Error::OutputPath { source, role })
}

/// Where a render stands, as [`RenderJob::render`] reports it; its
/// [`Display`](fmt::Display) is the text of the progress bar
/// (`12/4096 spp, pass 3/14, ETA 7 h 03 min`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderProgress {
    /// Samples per pixel done: the passes finished and the share of the
    /// pass in flight (adaptive: of the pixels still sampled).
    pub spp_done: f64,
    /// Samples per pixel asked for (adaptive: `max_spp`).
    pub spp_total: u32,
    /// The pass in flight, 1-based, counted in this run (adaptive: the
    /// round, counted from the first round of the render).
    pub pass: u32,
    /// Passes in all, once known: after the first pass (whose speed sets
    /// the size of the others), from the start for adaptive rounds.
    pub passes: Option<u32>,
    /// Whether the passes are adaptive rounds.
    pub adaptive: bool,
    /// Share of this run's work done, 0 to 1.
    pub fraction: f64,
    /// Seconds left: this run's seconds so far per unit of work done
    /// (samples per pixel; tiles of the rounds for adaptive sampling)
    /// times the work left; `None` until some work is done.
    pub eta_s: Option<f64>,
    /// Seconds this run has taken so far.
    pub elapsed_s: f64,
}

impl fmt::Display for RenderProgress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let done = if self.spp_done < 10.0 {
            format!("{:.1}", self.spp_done)
        } else {
            format!("{:.0}", self.spp_done.floor())
        };
        let (up_to, pass) = if self.adaptive {
            ("up to ", "round")
        } else {
            ("", "pass")
        };
        write!(
            f,
            "{up_to}{done}/{} spp, {pass} {}",
            self.spp_total, self.pass
        )?;
        if let Some(n) = self.passes {
            write!(f, "/{n}")?;
        }
        match self.eta_s {
            Some(s) => write!(f, ", ETA {}", format_duration(s)),
            None => write!(f, ", ETA -"),
        }
    }
}

/// `seconds` as a person reads it: `42 s`, `12 min 05 s`, `7 h 03 min`,
/// `2 d 05 h`.
pub fn format_duration(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        3600..86400 => format!("{} h {:02} min", s / 3600, s % 3600 / 60),
        _ => format!("{} d {:02} h", s / 86400, s % 86400 / 3600),
    }
}

/// The progress hook of [`RenderJob::render`].
pub type ProgressFn<'a> = &'a (dyn Fn(&RenderProgress) + Sync);

/// Turns the work of one [`RenderJob::render`] into [`RenderProgress`].
struct Meter<'a> {
    progress: Option<ProgressFn<'a>>,
    /// When the run started.
    t0: Instant,
    /// Samples per pixel the run started from.
    start: u32,
    /// Samples per pixel asked for.
    total: u32,
}

impl Meter<'_> {
    /// Reports `spp_done` samples per pixel, `fraction` of the run's work,
    /// in pass `pass` of `passes`.
    fn report(&self, spp_done: f64, fraction: f64, pass: u32, passes: Option<u32>, adaptive: bool) {
        let Some(f) = self.progress else { return };
        let elapsed_s = self.t0.elapsed().as_secs_f64();
        let fraction = fraction.clamp(0.0, 1.0);
        f(&RenderProgress {
            spp_done,
            spp_total: self.total,
            pass,
            passes,
            adaptive,
            fraction,
            eta_s: (fraction > 0.0).then(|| elapsed_s / fraction * (1.0 - fraction)),
            elapsed_s,
        });
    }
}

/// Brings `p` to the meter's total in passes ([`pass_schedule`]): the
/// first as scheduled, the later ones at least [`PASS_SECONDS`] of work
/// each at its rate.
fn advance_in_passes(p: &mut Progressive, meter: &Meter, cancel: Option<&AtomicBool>) -> Advance {
    let (start, total) = (meter.start, meter.total);
    let mut schedule = pass_schedule(start, total, 1);
    schedule.truncate(1);
    let (mut prev, mut i) = (start, 0);
    while let Some(&target) = schedule.get(i) {
        i += 1;
        let t0 = Instant::now();
        let passes = (i > 1).then_some(schedule.len() as u32);
        let pass_progress = |done: u64, tiles: u64| {
            let spp =
                f64::from(prev) + f64::from(target - prev) * done as f64 / tiles.max(1) as f64;
            let fraction = (spp - f64::from(start)) / f64::from(total - start);
            meter.report(spp, fraction, i as u32, passes, false);
        };
        if p.advance(target, cancel, Some(&pass_progress)) == Advance::Cancelled {
            return Advance::Cancelled;
        }
        if i == 1 {
            let step = min_pass_step(target - prev, t0.elapsed().as_secs_f64());
            schedule.extend(pass_schedule(target, total, step));
        }
        prev = target;
    }
    Advance::Done
}

/// Runs the adaptive rounds of `p` left to do, reporting the round in
/// flight (each round counts every tile, so the tiles done tell it).
fn advance_adaptive(
    p: &mut Progressive,
    a: crate::render::Adaptive,
    meter: &Meter,
    cancel: Option<&AtomicBool>,
) -> Advance {
    let targets = adaptive_targets(a.min_spp, a.max_spp);
    let first = (p.state().rounds_done as usize).min(targets.len());
    let left = (targets.len() - first).max(1) as f64;
    let round_progress = |done: u64, all: u64| {
        let fraction = done as f64 / all.max(1) as f64;
        let r = ((fraction * left) as usize).min(targets.len() - first - 1);
        let k = first + r;
        let prev = if k == 0 { 0 } else { targets[k - 1] };
        let within = fraction * left - r as f64;
        let spp = f64::from(prev) + f64::from(targets[k] - prev) * within;
        meter.report(
            spp,
            fraction,
            k as u32 + 1,
            Some(targets.len() as u32),
            true,
        );
    };
    if first == targets.len() {
        return Advance::Done;
    }
    p.advance(meter.total, cancel, Some(&round_progress))
}

/// The sample counts at the end of each adaptive round: `min_spp`,
/// doubling, up to `max_spp` (as the renderer's rounds).
fn adaptive_targets(min_spp: u32, max_spp: u32) -> Vec<u32> {
    let mut t = vec![min_spp.max(1)];
    while let Some(&last) = t.last().filter(|&&l| l < max_spp) {
        t.push(last.saturating_mul(2).min(max_spp));
    }
    t
}

/// The output of `dofray render` without `-o`: `SCENE.png` beside the
/// scene file, or `dofray-demo.png` in the current folder for the demo.
pub fn default_output_path(scene: Option<&Path>) -> PathBuf {
    match scene {
        Some(p) => p.with_extension("png"),
        None => PathBuf::from(format!("{}.png", super::scene_name(None))),
    }
}

/// How an interrupted render stopped.
#[derive(Clone, Debug)]
pub struct Interrupted {
    /// The samples per pixel it was going to.
    pub planned_spp: u32,
    /// Where its state went.
    pub resume_file: PathBuf,
    /// The output, not written: the image so far is in
    /// [`Summary::output`], its [`partial_path`].
    pub output: PathBuf,
}

/// What a render wrote; its [`Display`](fmt::Display) is the lines
/// `dofray render` prints.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The image written: the output, or its [`partial_path`] when
    /// interrupted.
    pub output: PathBuf,
    /// The AOV sidecar, when one was written.
    pub sidecar: Option<PathBuf>,
    pub width: u32,
    pub height: u32,
    /// The sample count reached, or `adaptive, mean N`.
    pub spp: String,
    /// Set when Ctrl-C stopped the render.
    pub interrupted: Option<Interrupted>,
    pub stats: RenderStats,
    pub load_seconds: f64,
    /// What denoising did, when it was asked for.
    pub denoised: Option<super::denoise::Report>,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let st = self.stats;
        if let Some(sidecar) = &self.sidecar {
            writeln!(f, "wrote AOVs to {}", sidecar.display())?;
        }
        write!(
            f,
            "wrote {} ({}x{}, {} spp) in {:.3} s render + {:.3} s load: {} samples, {:.2} M rays/s on {} threads",
            self.output.display(),
            self.width,
            self.height,
            self.spp,
            st.seconds,
            self.load_seconds,
            st.samples,
            st.rays as f64 / st.seconds.max(1e-9) / 1e6,
            st.threads
        )?;
        if let Some(d) = &self.denoised {
            write!(f, "\ndenoised with {} in {:.3} s", d.what, d.seconds)?;
            if d.non_finite > 0 {
                write!(
                    f,
                    " ({} non-finite values set to 0 first: please report this scene)",
                    d.non_finite
                )?;
            }
        }
        if let Some(i) = &self.interrupted {
            write!(
                f,
                "\ninterrupted: {} is the image at {} of {} spp ({} is written only once complete); its state is in {}: run the same command with --resume to go on",
                self.output.display(),
                self.spp,
                i.planned_spp,
                i.output.display(),
                i.resume_file.display()
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
