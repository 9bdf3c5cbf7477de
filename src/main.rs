//! The `dofray` command line: parses arguments (each subcommand's are the
//! library's own, [`dofray::tools`]), calls the library, prints what it
//! returns and the events it reports, and maps its errors to exit codes
//! in one place ([`main`]).

use clap::{Parser, Subcommand};
use dofray::tools::{Error, check, converge, farm, info, render, tiles, view};
use std::io::IsTerminal;
use std::process::ExitCode;
use std::sync::Mutex;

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
    Render(Box<render::RenderArgs>),
    /// Measure error against a reference for several samplers and sample
    /// counts; print a table and write a log-log plot (see docs/sampling.md).
    Converge(Box<converge::ConvergeArgs>),
    /// Validate a scene file and print a summary.
    Check(check::CheckArgs),
    /// Print the camera in world units and mm: focal length, f-number,
    /// aperture, focus, hyperfocal distance, near/far limits, and each
    /// shape's circle of confusion.
    Info(Box<info::InfoArgs>),
    /// Open a scene (or the demo) in the interactive viewer: click to
    /// focus, [ ] aperture, 1 2 3 lens models, ? for the keys
    /// (docs/viewer.md).
    View(Box<view::ViewArgs>),
    /// Assemble the tiles of a region render into the full image,
    /// bit-identical to a single render; refuses mismatched, overlapping
    /// or missing tiles (docs/farm.md).
    Merge(tiles::MergeArgs),
    /// Write a Slurm job array rendering the frames × tiles of a scene,
    /// with a dependent merge job per frame; --submit submits it, --dry-run
    /// prints the commands instead (docs/farm.md).
    Farm(Box<farm::FarmCommand>),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Render(args) => return cmd_render(*args),
        Command::Check(a) => check::summary(&a.scene, a.warnings)
            .map(|(s, warnings)| {
                for w in &warnings {
                    eprintln!("warning: {w}");
                }
                print!("{s}")
            })
            .map_err(Error::from),
        Command::Converge(args) => converge::run(&args, &mut |event| match event {
            converge::Event::Out(line) => println!("{line}"),
            converge::Event::Progress(line) => eprintln!("{line}"),
            converge::Event::Note(line) => eprintln!("note: {line}"),
            converge::Event::Warning(line) => eprintln!("warning: {line}"),
        }),
        Command::Farm(cmd) => farm::run(*cmd, &mut |event| match event {
            farm::Event::Out(line) => println!("{line}"),
            farm::Event::Text(text) => print!("{text}"),
            farm::Event::Err(line) => eprintln!("{line}"),
        }),
        Command::Merge(a) => tiles::merge(&a.tiles, &a.output, a.denoise).map(|s| {
            if !a.quiet {
                println!("{s}")
            }
        }),
        Command::View(a) => view::run(a.scene.as_deref(), a.overrides),
        Command::Info(a) => info::run(&a).map(|s| print!("{s}")),
    };
    exit_code(result)
}

/// `Ok`: success; an error is printed as `error: …` and gives its code.
fn exit_code(result: Result<(), Error>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// `dofray render`, its events printed (a progress bar on a terminal);
/// [`render::EXIT_INTERRUPTED`] when Ctrl-C stopped it.
fn cmd_render(args: render::RenderArgs) -> ExitCode {
    let progress = !args.quiet && std::io::stderr().is_terminal();
    let bar = Mutex::new(None);
    match render::run(args, progress, &|event| print_render_event(event, &bar)) {
        Ok(outcome) => {
            let code = match outcome.interrupted {
                true => ExitCode::from(render::EXIT_INTERRUPTED),
                false => ExitCode::SUCCESS,
            };
            // The process ends here and the OS takes its memory back at
            // once: freeing the scene piece by piece first is wasted time
            // (8 ms for the bench scene's 100 MB, docs/benchmarks.md).
            std::mem::forget(outcome);
            code
        }
        Err(e) => exit_code(Err(e)),
    }
}

/// Steps of the progress bar's length (its fill is the share of the work).
const BAR_STEPS: u64 = 1000;

/// Prints a render event; `bar` holds the progress bar of the render in
/// flight: its label, the bar, the samples per pixel done / total, the
/// pass and the ETA ([`render::RenderProgress`]), then the event's tail
/// (the frames of a sequence).
fn print_render_event(event: render::Event, bar: &Mutex<Option<indicatif::ProgressBar>>) {
    let mut bar = bar.lock().unwrap_or_else(|e| e.into_inner());
    match event {
        render::Event::Out(line) => println!("{line}"),
        render::Event::Err(line) => eprintln!("{line}"),
        render::Event::Note(line) => eprintln!("note: {line}"),
        render::Event::Warning(line) => eprintln!("warning: {line}"),
        render::Event::Started(label) => *bar = Some(progress_bar(label)),
        render::Event::Progress(p, tail) => {
            if let Some(b) = bar.as_ref() {
                b.set_position((p.fraction * BAR_STEPS as f64) as u64);
                b.set_message(format!("{p}{tail}"));
            }
        }
        render::Event::Stopped => {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
        }
    }
}

/// A progress bar on standard error, headed by `label` (none when empty).
fn progress_bar(label: &str) -> indicatif::ProgressBar {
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
    bar
}
