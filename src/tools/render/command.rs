//! The `dofray render` command: its arguments ([`RenderArgs`], declared
//! once, for clap), and [`run`], which renders the still image, the frames
//! of an animation (`render/sequence.rs`) or a contact sheet, reporting
//! what the binary prints as [`Event`]s.

use super::{JobRequest, RenderJob, RenderProgress, Run, cancel_on_ctrl_c};
use crate::scene::build::Overrides;
use crate::tools::frames::{self, FrameSelection};
use crate::tools::{Error, UsageError, tiles};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

/// The arguments of `dofray render`.
#[derive(Clone, Debug, clap::Args)]
// The field docs are the help text, where `[animation]` and `[film]` are
// the scene's tables, not links.
#[allow(rustdoc::broken_intra_doc_links)]
pub struct RenderArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// rendered on its own (its glTF camera and lights, or a camera that
    /// frames it and a white environment; docs/import.md).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    pub scene: Option<PathBuf>,
    /// Render the built-in depth-of-field demo scene.
    #[arg(long)]
    pub demo: bool,
    /// Output file; the format follows the extension (.png, .exr, .pfm).
    /// Default: SCENE.png beside the scene file (dofray-demo.png in the
    /// current folder for --demo). A missing folder is created; Ctrl-C
    /// leaves the image so far as NAME.partial.EXT beside it.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Go on from the state an interrupted render (Ctrl-C) left next to
    /// the output (OUTPUT.dofray-resume), to the requested spp. With
    /// frames: skip each frame whose file is complete, go on with an
    /// interrupted one, render the rest.
    #[arg(long)]
    pub resume: bool,
    /// Render only frame K of the scene's [animation] (0-based).
    #[arg(long, value_name = "K", conflicts_with = "frames")]
    pub frame: Option<u32>,
    /// Render frames A to B of the scene's [animation], both included
    /// (10-20 is 11 frames); -o must then be a pattern such as
    /// frames/NAME_%04d.png (%0Nd, %d or ####: the frame number).
    #[arg(long, value_name = "A-B")]
    pub frames: Option<String>,
    /// Render a contact sheet of the animation instead of frame files: a
    /// PNG grid of --sheet-frames frames evenly spaced over the frames
    /// asked for (first and last included), --sheet-columns a row.
    #[arg(long, value_name = "SHEET.png", conflicts_with_all = ["output", "resume"])]
    pub contact_sheet: Option<PathBuf>,
    /// Frames on the contact sheet.
    #[arg(long, value_name = "N", default_value_t = 8, requires = "contact_sheet",
          value_parser = clap::value_parser!(u32).range(1..=256))]
    pub sheet_frames: u32,
    /// Frames per row of the contact sheet.
    #[arg(long, value_name = "C", default_value_t = 4, requires = "contact_sheet",
          value_parser = clap::value_parser!(u32).range(1..=64))]
    pub sheet_columns: u32,
    #[command(flatten)]
    pub overrides: Overrides,
    /// AOV layers, comma-separated: depth, distance, coc, focus, normal,
    /// albedo, spp (replaces the scene's [film] aovs; "" for none). A
    /// non-EXR output gets them in NAME.aovs.exr next to it.
    #[arg(long, value_name = "LIST")]
    pub aov: Option<String>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print scene statistics (BVH build time, memory, rays per second).
    #[arg(long)]
    pub stats: bool,
    /// Render only the window X0,Y0,X1,Y1 of the full image (pixels,
    /// half-open, origin top-left) to an EXR whose data window is the
    /// window and display window the full image; its pixels are those of
    /// the full render, bit for bit (docs/farm.md).
    #[arg(long, value_name = "X0,Y0,X1,Y1", conflicts_with_all = ["tile", "contact_sheet"])]
    pub crop: Option<String>,
    /// Render tile I (0-based) of N: the grid of N tiles closest to square
    /// tiles, row-major from the top-left (a --crop; docs/farm.md).
    #[arg(long, value_name = "I/N", conflicts_with = "contact_sheet")]
    pub tile: Option<String>,
}

impl RenderArgs {
    /// The region flag (`--crop` or `--tile`), if any.
    pub fn region(&self) -> Option<tiles::Region> {
        match (&self.crop, &self.tile) {
            (Some(c), _) => Some(tiles::Region::Crop(c.clone())),
            (None, Some(t)) => Some(tiles::Region::Tile(t.clone())),
            (None, None) => None,
        }
    }

    /// The request of one image: frame `frame` (`None`: the still image)
    /// to `output` (`None`: the default), with `--aov`, the overrides and
    /// the region; `resume` is set apart (a sequence decides it frame by
    /// frame).
    pub(super) fn job(&self, output: Option<PathBuf>, frame: Option<u32>) -> JobRequest {
        JobRequest {
            scene: self.scene.clone(),
            output,
            overrides: self.overrides.clone(),
            aov: self.aov.clone(),
            resume: false,
            frame,
            region: self.region(),
        }
    }
}

/// What `dofray render` reports on the way; the binary prints it.
#[derive(Clone, Copy, Debug)]
pub enum Event<'a> {
    /// A line for standard output.
    Out(&'a str),
    /// A line for standard error, as is.
    Err(&'a str),
    /// A note, for standard error (`note: ...`).
    Note(&'a str),
    /// A warning, for standard error (`warning: ...`).
    Warning(&'a str),
    /// A render starts; its progress bar's label (`""` for a still image,
    /// `frame 3 (4/10)` in a sequence). Only when progress was asked for.
    Started(&'a str),
    /// Where the render in flight stands, and the text after it (the
    /// frames of a sequence: done, and their ETA).
    Progress(&'a RenderProgress, &'a str),
    /// The render in flight stopped (complete or interrupted).
    Stopped,
}

/// Where [`run`] sends its [`Event`]s. It is called from the render's
/// worker threads too (progress), hence `Sync`.
pub type OnEvent<'a> = &'a (dyn Fn(Event) + Sync);

/// How `dofray render` ended.
pub struct Outcome {
    /// Ctrl-C stopped it (the image so far was written as
    /// `NAME.partial.EXT`, or the contact sheet not at all): exit code
    /// [`super::EXIT_INTERRUPTED`].
    pub interrupted: bool,
    /// The job of a still image, handed back: the binary ends right after
    /// and leaves its memory to the OS (`std::mem::forget`) rather than
    /// freeing the scene piece by piece (8 ms for the bench scene's
    /// 100 MB, docs/benchmarks.md).
    pub job: Option<RenderJob>,
}

/// `dofray render`: the still image, the frames asked for, or the contact
/// sheet. With `progress`, each render reports [`Event::Started`],
/// [`Event::Progress`] and [`Event::Stopped`] (the binary shows a bar).
pub fn run(args: RenderArgs, progress: bool, on: OnEvent) -> Result<Outcome, Error> {
    let sel = match (args.frame, &args.frames) {
        (Some(k), _) => FrameSelection::One(k),
        (None, Some(r)) => {
            let (a, b) = frames::parse_range(r)?;
            FrameSelection::Range(a, b)
        }
        (None, None) => FrameSelection::All,
    };
    let count = animation_frames(&args)?;
    let interrupted = match frames::frames(sel, count)? {
        None if args.contact_sheet.is_some() => {
            return Err(UsageError::Frames(
                "--contact-sheet: the scene has no [animation] (only an animated scene has frames)"
                    .into(),
            )
            .into());
        }
        None => return still(args, progress, on),
        Some(list) if args.contact_sheet.is_some() => {
            super::sequence::contact_sheet(&args, &list, progress, on)?
        }
        Some(list) => super::sequence::frames(&args, &list, progress, on)?,
    };
    Ok(Outcome {
        interrupted,
        job: None,
    })
}

/// The frame count of the scene file's `[animation]` (`None`: a still
/// scene, or the demo). An invalid count is refused by the scene build,
/// which names the key.
fn animation_frames(args: &RenderArgs) -> Result<Option<u32>, Error> {
    let Some(p) = &args.scene else {
        return Ok(None);
    };
    match crate::scene::build::animation_frames_of_file(p)? {
        Some(n) if (1..=i64::from(u32::MAX)).contains(&n) => Ok(Some(n as u32)),
        Some(_) => {
            crate::tools::load_scene(Some(p), &args.overrides)?;
            Ok(None)
        }
        None => Ok(None),
    }
}

/// `dofray render` of one image.
fn still(args: RenderArgs, progress: bool, on: OnEvent) -> Result<Outcome, Error> {
    let mut job = RenderJob::prepare(JobRequest {
        resume: args.resume,
        ..args.job(args.output.clone(), None)
    })?;
    if !args.quiet
        && let Some(p) = job.default_output()
    {
        on(Event::Note(&format!(
            "no -o given: writing {}",
            p.display()
        )));
    }
    let cancel = cancel_on_ctrl_c()?;
    if !args.quiet {
        warn(&job, on);
    }
    if args.stats && !args.quiet {
        on(Event::Out(&job.scene_stats()));
    }
    if let (Some(reached), false) = (job.resumed_spp(), args.quiet) {
        on(Event::Err(&format!(
            "completing {} from its resume state ({reached} of {} spp)",
            job.output().display(),
            job.planned_spp()
        )));
    }
    let run = render(&mut job, progress, "", &|_| String::new(), cancel, on);
    let summary = job.write(run?)?;
    let interrupted = summary.interrupted.is_some();
    if interrupted {
        on(Event::Err(&summary.to_string()));
    } else if !args.quiet {
        on(Event::Out(&summary.to_string()));
    }
    Ok(Outcome {
        interrupted,
        job: Some(job),
    })
}

/// Reports the job's scene warnings and sampler advice.
pub(super) fn warn(job: &RenderJob, on: OnEvent) {
    for w in job.warnings() {
        on(Event::Warning(w));
    }
    if let Some(a) = job.advice() {
        on(Event::Warning(&a));
    }
}

/// Renders `job` (stopped by `cancel`); with `progress`, reports it as
/// [`Event::Started`] with `label`, [`Event::Progress`] with `tail` of
/// each [`RenderProgress`], and [`Event::Stopped`].
pub(super) fn render(
    job: &mut RenderJob,
    progress: bool,
    label: &str,
    tail: &(dyn Fn(&RenderProgress) -> String + Sync),
    cancel: &AtomicBool,
    on: OnEvent,
) -> Result<Run, Error> {
    if !progress {
        return job.render(None, Some(cancel));
    }
    on(Event::Started(label));
    let report = |p: &RenderProgress| on(Event::Progress(p, &tail(p)));
    let run = job.render(Some(&report), Some(cancel));
    on(Event::Stopped);
    run
}
