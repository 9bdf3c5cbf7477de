//! The `dofray` command line: parses arguments, calls the library
//! ([`dofray::tools`]), prints what it returns, and maps its errors to
//! exit codes in one place ([`main`]).

use clap::{Args, Parser, Subcommand};
use dofray::scene::build::Overrides;
use dofray::tools::{self, Error, converge, render::RenderJob};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dofray",
    version,
    about = "A physically based ray tracer built around depth of field"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the built-in demo) to PNG, EXR or PFM.
    Render(Box<RenderArgs>),
    /// Measure error against a reference for several samplers and sample
    /// counts; print a table and write a log-log plot (see docs/sampling.md).
    Converge(Box<ConvergeArgs>),
    /// Validate a scene file and print a summary.
    Check {
        /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
        /// (docs/import.md).
        scene: PathBuf,
        #[command(flatten)]
        warnings: dofray::scene::overrides::WarningPolicy,
    },
    /// Print the camera in world units and mm: focal length, f-number,
    /// aperture, focus, hyperfocal distance, near/far limits, and each
    /// shape's circle of confusion.
    Info(Box<InfoArgs>),
    /// Open a scene (or the demo) in the interactive viewer: click to
    /// focus, [ ] aperture, 1 2 3 lens models, ? for the keys
    /// (docs/viewer.md).
    View(Box<ViewArgs>),
    /// Assemble the tiles of a region render into the full image,
    /// bit-identical to a single render; refuses mismatched, overlapping
    /// or missing tiles (docs/farm.md).
    Merge(MergeArgs),
    /// Write a Slurm job array rendering the frames × tiles of a scene,
    /// with a dependent merge job per frame; --submit submits it, --dry-run
    /// prints the commands instead (docs/farm.md).
    Farm(Box<FarmArgs>),
}

#[derive(Args)]
struct FarmArgs {
    /// The scene file (TOML); its settings are the renders' (no flags are
    /// passed on).
    scene: PathBuf,
    /// Frames A-B (inclusive) or K [default: 0].
    #[arg(long, value_name = "A-B")]
    frames: Option<String>,
    /// Tiles per frame (--tile I/N of each task, the grid closest to square
    /// tiles).
    #[arg(long, default_value_t = 1)]
    tiles: u32,
    /// The folder for the scripts, tiles/, frames/ and logs/ (a shared
    /// filesystem on a cluster).
    #[arg(long)]
    out: PathBuf,
    /// CPUs per task (--cpus-per-task; the renders' --threads) [default:
    /// 4, or fewer when no node of the partition has 4 (sinfo)]; more
    /// than a node has is refused by --submit.
    #[arg(long)]
    cpus: Option<u32>,
    /// Memory per task, MiB [default: estimated from the scene, see
    /// docs/farm.md].
    #[arg(long, value_name = "MIB")]
    mem: Option<u64>,
    /// Slurm partition (#SBATCH --partition).
    #[arg(long)]
    partition: Option<String>,
    /// Slurm account (#SBATCH --account).
    #[arg(long)]
    account: Option<String>,
    /// Time limit per task (#SBATCH --time), e.g. 02:00:00 or 1-00:00:00;
    /// more than the partition's limit is refused by --submit.
    #[arg(long)]
    time: Option<String>,
    /// The dofray binary the tasks run [default: this executable].
    #[arg(long, value_name = "PATH")]
    dofray: Option<PathBuf>,
    /// Merge the frames to PNG instead of EXR.
    #[arg(long)]
    png: bool,
    /// Denoise each merged frame (`dofray merge --denoise`; the tiles
    /// carry the guides, and no tile is denoised on its own).
    #[arg(long)]
    denoise: bool,
    /// Submit with sbatch (DIR/submit.sh) and print the job ids.
    #[arg(long, conflicts_with = "dry_run")]
    submit: bool,
    /// Print the render commands, then the merge commands, one per line
    /// (for GNU parallel or xargs); write nothing.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Args)]
struct ViewArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    scene: Option<PathBuf>,
    /// View the built-in depth-of-field demo scene.
    #[arg(long)]
    demo: bool,
    /// The scene's overrides; --spp is the target sample count.
    #[command(flatten)]
    overrides: Overrides,
}

#[derive(Args)]
struct InfoArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    #[arg(required_unless_present_any = ["lenses", "denoiser"])]
    scene: Option<PathBuf>,
    /// List the built-in lens prescriptions (for `model = "realistic"`)
    /// with their paraxial focal length, f-number and source.
    #[arg(long, conflicts_with = "scene")]
    lenses: bool,
    /// Which Open Image Denoise library `--denoise` uses: the search path,
    /// the library and version found, the device (docs/denoising.md).
    #[arg(long, conflicts_with_all = ["scene", "lenses"])]
    denoiser: bool,
    /// Acceptable circle of confusion, pixels.
    #[arg(long, default_value_t = 1.0)]
    coc_px: f64,
    /// Report frame K of the scene's [animation] (default: frame 0).
    #[arg(long, value_name = "K", conflicts_with = "frames")]
    frame: Option<u32>,
    /// Print a table of every frame of the scene's [animation]: time (s),
    /// focus distance, f-number, focal length (mm), field of view.
    #[arg(long)]
    frames: bool,
    #[command(flatten)]
    overrides: Overrides,
}

#[derive(Args)]
struct RenderArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// rendered on its own (its glTF camera and lights, or a camera that
    /// frames it and a white environment; docs/import.md).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    scene: Option<PathBuf>,
    /// Render the built-in depth-of-field demo scene.
    #[arg(long)]
    demo: bool,
    /// Output file; the format follows the extension (.png, .exr, .pfm).
    /// Default: SCENE.png beside the scene file (dofray-demo.png in the
    /// current folder for --demo). A missing folder is created; Ctrl-C
    /// leaves the image so far as NAME.partial.EXT beside it.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Go on from the state an interrupted render (Ctrl-C) left next to
    /// the output (OUTPUT.dofray-resume), to the requested spp. With
    /// frames: skip each frame whose file is complete, go on with an
    /// interrupted one, render the rest.
    #[arg(long)]
    resume: bool,
    /// Render only frame K of the scene's [animation] (0-based).
    #[arg(long, value_name = "K", conflicts_with = "frames")]
    frame: Option<u32>,
    /// Render frames A to B of the scene's [animation], both included
    /// (10-20 is 11 frames); -o must then be a pattern such as
    /// frames/NAME_%04d.png (%0Nd, %d or ####: the frame number).
    #[arg(long, value_name = "A-B")]
    frames: Option<String>,
    /// Render a contact sheet of the animation instead of frame files: a
    /// PNG grid of --sheet-frames frames evenly spaced over the frames
    /// asked for (first and last included), --sheet-columns a row.
    #[arg(long, value_name = "SHEET.png", conflicts_with_all = ["output", "resume"])]
    contact_sheet: Option<PathBuf>,
    /// Frames on the contact sheet.
    #[arg(long, value_name = "N", default_value_t = 8, requires = "contact_sheet",
          value_parser = clap::value_parser!(u32).range(1..=256))]
    sheet_frames: u32,
    /// Frames per row of the contact sheet.
    #[arg(long, value_name = "C", default_value_t = 4, requires = "contact_sheet",
          value_parser = clap::value_parser!(u32).range(1..=64))]
    sheet_columns: u32,
    #[command(flatten)]
    overrides: Overrides,
    /// AOV layers, comma-separated: depth, distance, coc, focus, normal,
    /// albedo, spp (replaces the scene's [film] aovs; "" for none). A
    /// non-EXR output gets them in NAME.aovs.exr next to it.
    #[arg(long, value_name = "LIST")]
    aov: Option<String>,
    /// Print nothing but errors.
    #[arg(short, long)]
    quiet: bool,
    /// Print scene statistics (BVH build time, memory, rays per second).
    #[arg(long)]
    stats: bool,
    /// Render only the window X0,Y0,X1,Y1 of the full image (pixels,
    /// half-open, origin top-left) to an EXR whose data window is the
    /// window and display window the full image; its pixels are those of
    /// the full render, bit for bit (docs/farm.md).
    #[arg(long, value_name = "X0,Y0,X1,Y1", conflicts_with_all = ["tile", "contact_sheet"])]
    crop: Option<String>,
    /// Render tile I (0-based) of N: the grid of N tiles closest to square
    /// tiles, row-major from the top-left (a --crop; docs/farm.md).
    #[arg(long, value_name = "I/N", conflicts_with = "contact_sheet")]
    tile: Option<String>,
}

#[derive(Args)]
struct MergeArgs {
    /// The tile EXRs (dofray render --crop / --tile), in any order.
    #[arg(required = true)]
    tiles: Vec<PathBuf>,
    /// The full image (.exr, or .png tone-mapped as the tiles' scene says).
    #[arg(short, long)]
    output: PathBuf,
    /// Denoise the merged image (tiles are never denoised one by one): the
    /// tiles must carry the albedo and normal layers (render them with
    /// --denoise or --aov albedo,normal). `--denoise` is quality high, or
    /// `--denoise=balanced|fast`.
    #[arg(long, value_name = "QUALITY", num_args = 0..=1, require_equals = true,
          default_missing_value = "high", value_parser = parse_quality)]
    denoise: Option<dofray::denoise::Quality>,
    /// Print nothing but errors.
    #[arg(short, long)]
    quiet: bool,
}

/// A denoise quality name (`high`, `balanced`, `fast`).
fn parse_quality(s: &str) -> Result<dofray::denoise::Quality, String> {
    dofray::denoise::Quality::from_name(s).ok_or_else(|| {
        format!(
            "unknown quality '{s}' (expected one of: {})",
            dofray::denoise::Quality::NAMES.join(", ")
        )
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => match cmd_render(*args) {
            Ok(true) => return ExitCode::from(tools::render::EXIT_INTERRUPTED),
            r => r.map(|_| ()),
        },
        Command::Check { scene, warnings } => tools::check::summary(&scene, warnings)
            .map(|(s, warnings)| {
                for w in &warnings {
                    eprintln!("warning: {w}");
                }
                print!("{s}")
            })
            .map_err(Error::from),
        Command::Converge(args) => cmd_converge(*args),
        Command::Farm(a) => cmd_farm(*a),
        Command::Merge(a) => tools::tiles::merge(&a.tiles, &a.output, a.denoise).map(|s| {
            if !a.quiet {
                println!("{s}")
            }
        }),
        Command::View(a) => tools::view::run(a.scene.as_deref(), a.overrides),
        Command::Info(a) if a.denoiser => tools::info::denoiser().map(|s| print!("{s}")),
        Command::Info(a) => match &a.scene {
            Some(scene) if !a.lenses && a.frames => {
                tools::info::frames_table(scene, &a.overrides).map(|s| print!("{s}"))
            }
            Some(scene) if !a.lenses => {
                tools::info::report_frame(scene, a.coc_px, &a.overrides, a.frame)
                    .map(|s| print!("{s}"))
            }
            _ => {
                print!("{}", tools::info::lenses());
                Ok(())
            }
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// The region flag of `dofray render` (`--crop` or `--tile`), if any.
fn region_of(args: &RenderArgs) -> Option<tools::tiles::Region> {
    match (&args.crop, &args.tile) {
        (Some(c), _) => Some(tools::tiles::Region::Crop(c.clone())),
        (None, Some(t)) => Some(tools::tiles::Region::Tile(t.clone())),
        (None, None) => None,
    }
}

/// `dofray render`; `Ok(true)` when Ctrl-C interrupted it (the image so
/// far was written as `NAME.partial.EXT`).
fn cmd_render(args: RenderArgs) -> Result<bool, Error> {
    use tools::frames::{self, FrameSelection};
    let sel = match (args.frame, &args.frames) {
        (Some(k), _) => FrameSelection::One(k),
        (None, Some(r)) => {
            let (a, b) = frames::parse_range(r)?;
            FrameSelection::Range(a, b)
        }
        (None, None) => FrameSelection::All,
    };
    let count = match &args.scene {
        Some(p) => {
            match dofray::scene::build::animation_frames_of_file(p)? {
                Some(n) if (1..=i64::from(u32::MAX)).contains(&n) => Some(n as u32),
                // An invalid count: the build names the key.
                Some(_) => {
                    tools::load_scene(Some(p), &args.overrides)?;
                    None
                }
                None => None,
            }
        }
        None => None,
    };
    match frames::frames(sel, count)? {
        None if args.contact_sheet.is_some() => Err(tools::UsageError::Frames(
            "--contact-sheet: the scene has no [animation] (only an animated scene has frames)"
                .into(),
        )
        .into()),
        None => cmd_render_still(args),
        Some(list) if args.contact_sheet.is_some() => cmd_contact_sheet(args, &list),
        Some(list) => cmd_render_frames(args, &list),
    }
}

/// `dofray render --contact-sheet`: the sheet's frames rendered in memory
/// (each exactly as `--frame K` renders it) and written as one PNG.
fn cmd_contact_sheet(args: RenderArgs, list: &[u32]) -> Result<bool, Error> {
    use dofray::io::image as image_io;
    let sheet = args.contact_sheet.clone().expect("--contact-sheet");
    if image_io::Format::from_path(&sheet) != Some(image_io::Format::Png) {
        return Err(tools::UsageError::Frames(format!(
            "--contact-sheet '{}': the sheet is a .png file",
            sheet.display()
        ))
        .into());
    }
    tools::render::check_render_output(&sheet, tools::OutputRole::Image)?;
    let picked = tools::frames::sheet_frames(list, args.sheet_frames as usize);
    let cancel = tools::render::cancel_on_ctrl_c()?;
    let mut images = Vec::with_capacity(picked.len());
    for (i, &k) in picked.iter().enumerate() {
        let mut job = RenderJob::prepare_frame(
            args.scene.as_deref(),
            Some(sheet.clone()),
            args.overrides.clone(),
            Some(""),
            false,
            Some(k),
            None,
        )?;
        let label = format!("sheet frame {k} ({}/{})", i + 1, picked.len());
        let run = render_with_bar(
            &mut job,
            show_bar(args.quiet),
            &label,
            &|_| String::new(),
            cancel,
        )?;
        match job.display_image(run) {
            Some(img) => images.push(img),
            None => {
                eprintln!("interrupted: the contact sheet was not written");
                return Ok(true);
            }
        }
    }
    let frames: Vec<String> = picked.iter().map(|k| k.to_string()).collect();
    let image = image_io::OutputImage {
        rgb: tools::frames::contact_sheet(&images, args.sheet_columns),
        layers: Vec::new(),
        metadata: vec![(
            "dofray:contact_sheet".into(),
            format!("frames {}, {} a row", frames.join(", "), args.sheet_columns),
        )],
    };
    dofray::render::output::create_output_folder(&sheet).map_err(Error::Write)?;
    image_io::write_output(&sheet, &image).map_err(Error::Write)?;
    if !args.quiet {
        println!(
            "wrote {} ({}x{}): frames {}",
            sheet.display(),
            image.rgb.width,
            image.rgb.height,
            frames.join(", ")
        );
    }
    Ok(false)
}

/// `dofray render` of frames of an animated scene: each to its file of the
/// output pattern, with a progress bar per frame and the overall ETA.
fn cmd_render_frames(args: RenderArgs, list: &[u32]) -> Result<bool, Error> {
    // One frame without -o: the still image's default, SCENE.png.
    let default = (args.output.is_none() && list.len() == 1)
        .then(|| tools::render::default_output_path(args.scene.as_deref()));
    if let (Some(p), false) = (&default, args.quiet) {
        eprintln!("note: no -o given: writing {}", p.display());
    }
    let outputs =
        tools::frames::frame_outputs(args.output.as_deref().or(default.as_deref()), list)?;
    for o in &outputs {
        tools::render::check_render_output(o, tools::OutputRole::Image)?;
    }
    let cancel = tools::render::cancel_on_ctrl_c()?;
    let mut tally = FrameTally::new(list.len());
    let n = list.len();
    for (i, (&k, out)) in list.iter().zip(&outputs).enumerate() {
        let mut job = RenderJob::prepare_frame(
            args.scene.as_deref(),
            Some(out.clone()),
            args.overrides.clone(),
            args.aov.as_deref(),
            false,
            Some(k),
            region_of(&args).as_ref(),
        )?;
        let label = format!("frame {k} ({}/{n})", i + 1);
        let plan = if args.resume {
            resume_plan(&mut job, &label, args.quiet)?
        } else {
            FramePlan::Render
        };
        if plan == FramePlan::Skip {
            tally.skipped.push(k);
            continue;
        }
        if !args.quiet && i == 0 {
            print_warnings(&job);
        }
        let t_frame = std::time::Instant::now();
        let tail = |p: &tools::render::RenderProgress| tally.overall(p, i);
        let run = render_with_bar(&mut job, show_bar(args.quiet), &label, &tail, cancel);
        let summary = job.write(run?)?;
        tally.finished(k, plan, t_frame.elapsed().as_secs_f64());
        if summary.interrupted.is_some() {
            eprintln!("{summary}");
            eprintln!(
                "interrupted at frame {k}: run the same command with --resume to go on (complete frames are skipped, frame {k} goes on from its resume state)"
            );
            return Ok(true);
        }
        if !args.quiet {
            println!("{label}: {summary}{}", tally.rest(i));
        }
    }
    if !args.quiet {
        println!("{}", tally.report(args.resume));
    }
    Ok(false)
}

/// What `--resume` does with a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FramePlan {
    /// Its file is complete: skipped.
    Skip,
    /// It goes on from its resume state.
    Complete,
    /// It is rendered from the start.
    Render,
}

/// With `--resume`, what to do with the frame `job` renders (it goes on
/// from its resume state when it has one); says so on standard error,
/// after `label`, unless `quiet`.
fn resume_plan(job: &mut RenderJob, label: &str, quiet: bool) -> Result<FramePlan, Error> {
    let out = job.output().to_path_buf();
    let (plan, note) = if job.output_is_complete() {
        (
            FramePlan::Skip,
            format!("{} is complete, skipped", out.display()),
        )
    } else if dofray::render::resume::resume_path(&out).exists() {
        job.resume_from_file()?;
        let reached = job.resumed_spp().unwrap_or(0);
        let note = format!(
            "completing {} from its resume state ({reached} of {} spp)",
            out.display(),
            job.planned_spp()
        );
        (FramePlan::Complete, note)
    } else {
        let note = format!(
            "rendering {} (not complete, no resume state)",
            out.display()
        );
        (FramePlan::Render, note)
    };
    if !quiet {
        eprintln!("{label}: {note}");
    }
    Ok(plan)
}

/// The frames of a sequence so far: what was done with each, and the time
/// the rendered ones took, for the overall ETA.
struct FrameTally {
    /// Frames in the sequence.
    n: usize,
    t0: std::time::Instant,
    /// Seconds the rendered frames took, together.
    render_s: f64,
    skipped: Vec<u32>,
    completed: Vec<u32>,
    rendered: Vec<u32>,
}

impl FrameTally {
    fn new(n: usize) -> Self {
        FrameTally {
            n,
            t0: std::time::Instant::now(),
            render_s: 0.0,
            skipped: Vec::new(),
            completed: Vec::new(),
            rendered: Vec::new(),
        }
    }

    /// Frame `k`, rendered as `plan` said in `seconds`.
    fn finished(&mut self, k: u32, plan: FramePlan, seconds: f64) {
        self.render_s += seconds;
        match plan {
            FramePlan::Complete => self.completed.push(k),
            _ => self.rendered.push(k),
        }
    }

    /// Mean seconds per rendered frame (`None` before the first).
    fn mean_s(&self) -> Option<f64> {
        let done = self.completed.len() + self.rendered.len();
        (done > 0).then(|| self.render_s / done as f64)
    }

    /// The progress bar's text after `p` of the frame at index `i`: the
    /// frames done and the ETA of all of them (this frame's, and the mean
    /// frame's for each after it; this frame's projected time before a
    /// frame is done).
    fn overall(&self, p: &tools::render::RenderProgress, i: usize) -> String {
        let after = (self.n - i - 1) as f64;
        let eta = p.eta_s.map(|eta| {
            let per_frame = self.mean_s().unwrap_or(p.elapsed_s + eta);
            tools::render::format_duration(eta + per_frame * after)
        });
        format!(
            "; {i}/{} frames done, all frames ETA {}",
            self.n,
            eta.as_deref().unwrap_or("-")
        )
    }

    /// After the frame at index `i`: the ETA of the frames left.
    fn rest(&self, i: usize) -> String {
        let left = self.n - i - 1;
        match self.mean_s() {
            Some(mean) if left > 0 => format!(
                "; ETA {} for {left} more",
                tools::render::format_duration(mean * left as f64)
            ),
            _ => String::new(),
        }
    }

    /// The closing lines: the counts, and with `--resume` which frames were
    /// skipped, completed and rendered.
    fn report(&self, resume: bool) -> String {
        use tools::frames::frame_ranges;
        let mut s = format!(
            "{} frames: {} rendered, {} complete already, in {:.2} s",
            self.n,
            self.completed.len() + self.rendered.len(),
            self.skipped.len(),
            self.t0.elapsed().as_secs_f64()
        );
        if resume {
            s += &format!(
                "\n--resume: skipped (complete): {}; completed from their resume state: {}; rendered from the start: {}",
                frame_ranges(&self.skipped),
                frame_ranges(&self.completed),
                frame_ranges(&self.rendered)
            );
        }
        s
    }
}

/// Prints the job's scene warnings and sampler advice on standard error.
fn print_warnings(job: &RenderJob) {
    for w in job.warnings() {
        eprintln!("warning: {w}");
    }
    if let Some(a) = job.advice() {
        eprintln!("warning: {a}");
    }
}

/// `dofray render` of one image.
fn cmd_render_still(args: RenderArgs) -> Result<bool, Error> {
    let region = region_of(&args);
    let mut job = RenderJob::prepare_frame(
        args.scene.as_deref(),
        args.output.clone(),
        args.overrides,
        args.aov.as_deref(),
        args.resume,
        None,
        region.as_ref(),
    )?;
    if !args.quiet
        && let Some(p) = job.default_output()
    {
        eprintln!("note: no -o given: writing {}", p.display());
    }
    let cancel = tools::render::cancel_on_ctrl_c()?;
    if !args.quiet {
        print_warnings(&job);
    }
    if args.stats && !args.quiet {
        println!("{}", job.scene_stats());
    }
    if let (Some(reached), false) = (job.resumed_spp(), args.quiet) {
        eprintln!(
            "completing {} from its resume state ({reached} of {} spp)",
            job.output().display(),
            job.planned_spp()
        );
    }
    let run = render_with_bar(
        &mut job,
        show_bar(args.quiet),
        "",
        &|_| String::new(),
        cancel,
    );
    let summary = job.write(run?)?;
    let interrupted = summary.interrupted.is_some();
    if interrupted {
        eprintln!("{summary}");
    } else if !args.quiet {
        println!("{summary}");
    }
    // The process ends here and the OS takes its memory back at once:
    // freeing the scene piece by piece first is wasted time (8 ms for
    // the bench scene's 100 MB, docs/benchmarks.md).
    std::mem::forget(job);
    Ok(interrupted)
}

/// `dofray farm`.
fn cmd_farm(a: FarmArgs) -> Result<(), Error> {
    let mut plan = tools::farm::plan(tools::farm::FarmArgs {
        scene: a.scene,
        frames: a.frames,
        tiles: a.tiles,
        out: a.out,
        cpus: a.cpus,
        mem_mib: a.mem,
        partition: a.partition,
        account: a.account,
        time: a.time,
        dofray: a.dofray,
        png: a.png,
        // `farm --denoise` (issue 25) once `merge --denoise` exists.
        denoise: a.denoise,
    })?;
    let mode = match (a.submit, a.dry_run) {
        (true, _) => tools::farm::Mode::Submit,
        (_, true) => tools::farm::Mode::DryRun,
        _ => tools::farm::Mode::Write,
    };
    let partition = tools::farm::partition::query();
    for line in plan.fit_to_partition(mode, partition)? {
        eprintln!("{line}");
    }
    if a.dry_run {
        print!("{}", plan.dry_run());
        return Ok(());
    }
    for p in plan.write()? {
        println!("wrote {}", p.display());
    }
    println!(
        "{} tasks ({} frames x {} tiles), {} CPUs and {} MiB each ({})",
        plan.tasks(),
        plan.frames(),
        plan.args.tiles,
        plan.cpus,
        plan.mem_mib,
        plan.mem_note
    );
    if a.submit {
        print!("{}", plan.submit()?);
    } else {
        println!("submit with: bash {}", plan.out.join("submit.sh").display());
    }
    Ok(())
}

/// Whether to show a progress bar: not with `--quiet`, and only on a
/// terminal.
fn show_bar(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

/// Steps of the progress bar's length (its fill is the share of the work).
const BAR_STEPS: u64 = 1000;

/// Renders `job` with a progress bar on standard error when `show`:
/// `label`, the bar, the samples per pixel done / total, the pass and the
/// ETA ([`tools::render::RenderProgress`]), then `tail` of them (the
/// frames of a sequence).
fn render_with_bar(
    job: &mut RenderJob,
    show: bool,
    label: &str,
    tail: &(dyn Fn(&tools::render::RenderProgress) -> String + Sync),
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<tools::render::Run, Error> {
    if !show {
        return job.render(None, Some(cancel));
    }
    let bar = indicatif::ProgressBar::new(BAR_STEPS);
    let template = if label.is_empty() {
        "{spinner} [{elapsed_precise}] {wide_bar} {msg}"
    } else {
        "{spinner} [{elapsed_precise}] {prefix} {wide_bar} {msg}"
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.to_string());
    let progress = |p: &tools::render::RenderProgress| {
        bar.set_position((p.fraction * BAR_STEPS as f64) as u64);
        bar.set_message(format!("{p}{}", tail(p)));
    };
    let run = job.render(Some(&progress), Some(cancel));
    bar.finish_and_clear();
    run
}

#[derive(Args)]
struct ConvergeArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    scene: Option<PathBuf>,
    /// Use the built-in demo scene.
    #[arg(long)]
    demo: bool,
    /// Reference image (EXR/PFM, linear) of the same size. Without it a
    /// reference is rendered with the sobol sampler at --reference-spp and
    /// written next to the plot.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Sample counts, comma-separated.
    #[arg(long, default_value = "1,2,4,8,16,32,64,128,256")]
    spp: String,
    /// Samplers, comma-separated [default: independent,stratified,sobol,zsobol;
    /// with the image-plane lens, its own: stratified, or uniform without jitter].
    #[arg(long)]
    sampler: Option<String>,
    /// Output plot (PNG). Default: SCENE-converge.png.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Samples per pixel of a self-rendered reference.
    #[arg(long, default_value_t = converge::DEFAULT_REFERENCE_SPP)]
    reference_spp: u32,
    /// Image width, pixels (default: the scene's).
    #[arg(long)]
    width: Option<i64>,
    /// Image height, pixels (default: the scene's).
    #[arg(long)]
    height: Option<i64>,
    /// Random seed of the measured renders.
    #[arg(long)]
    seed: Option<i64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<i64>,
    /// Renders per (sampler, spp) with seeds seed, seed+1, ...; errors are
    /// averaged over them.
    #[arg(long, default_value_t = 1)]
    runs: u32,
    /// Override the scene's max_depth (1 = emitters only: a pure pixel + lens
    /// integral, no light-transport noise).
    #[arg(long, allow_negative_numbers = true)]
    max_depth: Option<i32>,
    /// Override the scene's lens light sampling: auto, true or false
    /// (docs/camera.md).
    #[arg(long, value_name = "auto|true|false")]
    lens_light_sampling: Option<dofray::scene::file::LensLightDesc>,
    /// The error the plot shows: relmse, trimmed (relMSE without the worst
    /// 0.1% of pixels) or rmse.
    #[arg(long, default_value = "relmse")]
    plot_metric: String,
}

impl ConvergeArgs {
    fn request(&self) -> converge::Request {
        converge::Request {
            name: tools::scene_name(self.scene.as_deref()),
            reference: self.reference.clone(),
            spp: self.spp.clone(),
            sampler: self.sampler.clone(),
            plot: self.plot.clone(),
            reference_spp: self.reference_spp,
            runs: self.runs,
            max_depth: self.max_depth,
            plot_metric: self.plot_metric.clone(),
        }
    }

    fn overrides(&self) -> Overrides {
        Overrides {
            width: self.width,
            height: self.height,
            seed: self.seed,
            threads: self.threads,
            lens_light_sampling: self.lens_light_sampling.clone(),
            ..Overrides::default()
        }
    }
}

fn cmd_converge(args: ConvergeArgs) -> Result<(), Error> {
    let plan = converge::Plan::new(&args.request())?;
    let loaded = tools::load_scene(args.scene.as_deref(), &args.overrides())?;
    plan.run(loaded, &mut |event| match event {
        converge::Event::Out(line) => println!("{line}"),
        converge::Event::Progress(line) => eprintln!("{line}"),
        converge::Event::Note(line) => eprintln!("note: {line}"),
        converge::Event::Warning(line) => eprintln!("warning: {line}"),
    })
}
