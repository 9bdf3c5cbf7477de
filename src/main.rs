//! The `dofray` command line: parses arguments and calls the library.

use clap::{Args, Parser, Subcommand};
use dofray::io::image::{self as image_io, Format, OutputImage, RgbImage};
use dofray::io::output;
use dofray::render::{self, Rendered};
use dofray::scene::build::{self as scene_build, LoadedScene, Overrides, SceneError};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The built-in demo scene.
const DEMO_SCENE: &str = include_str!("../scenes/demo.toml");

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
        /// The scene file (TOML).
        scene: PathBuf,
    },
    /// Print the camera in world units and mm: focal length, f-number,
    /// aperture, focus, hyperfocal distance, near/far limits, and each
    /// shape's circle of confusion.
    Info(Box<InfoArgs>),
}

#[derive(Args)]
struct InfoArgs {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Acceptable circle of confusion, pixels.
    #[arg(long, default_value_t = 1.0)]
    coc_px: f64,
    #[command(flatten)]
    overrides: Overrides,
}

#[derive(Args)]
struct RenderArgs {
    /// The scene file (TOML).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    scene: Option<PathBuf>,
    /// Render the built-in depth-of-field demo scene.
    #[arg(long)]
    demo: bool,
    /// Output file; the format follows the extension (.png, .exr, .pfm).
    /// Default: the scene's name with .png, in the current folder.
    #[arg(short, long)]
    output: Option<PathBuf>,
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
}

/// Exit code for bad input (scene, flags, assets).
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for failures while rendering or writing.
const EXIT_FAILURE: u8 = 1;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Render(args) => cmd_render(*args),
        Command::Check { scene } => cmd_check(&scene),
        Command::Converge(args) => cmd_converge(*args),
        Command::Info(a) => cmd_info(&a.scene, a.coc_px, &a.overrides),
    }
}

fn cmd_info(path: &Path, coc_px: f64, overrides: &Overrides) -> ExitCode {
    if !(coc_px.is_finite() && coc_px > 0.0) {
        eprintln!("error: --coc-px must be a positive number (got {coc_px})");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    match scene_build::load_scene_file(path, overrides) {
        Ok(l) => {
            let shapes: Vec<(Option<String>, (f32, f32))> = l
                .scene
                .shapes
                .iter()
                .map(|s| s.name.clone())
                .zip(l.shape_depths.iter().copied())
                .collect();
            print!(
                "{}",
                dofray::camera::optics::camera_report(&l.scene.camera, coc_px, &shapes)
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

fn load(scene: Option<&Path>, overrides: &Overrides) -> Result<LoadedScene, SceneError> {
    match scene {
        Some(p) => scene_build::load_scene_file(p, overrides),
        None => {
            scene_build::load_scene_str(DEMO_SCENE, Path::new("<demo>"), Path::new("."), overrides)
        }
    }
}

fn cmd_render(args: RenderArgs) -> ExitCode {
    let output = args.output.clone().unwrap_or_else(|| {
        let stem = args
            .scene
            .as_ref()
            .and_then(|p| p.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "dofray-demo".into());
        PathBuf::from(format!("{stem}.png"))
    });
    if let Err(e) = output::check_output_path(&output) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let t_load = Instant::now();
    let mut overrides = args.overrides.clone();
    if let Some(l) = &args.aov {
        match dofray::tools::converge::list_items(l) {
            Ok(items) => overrides.aovs = Some(items.iter().map(|s| s.to_string()).collect()),
            Err(e) => {
                eprintln!("error: --aov: {e} (give names separated by commas, or \"\" for none)");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        }
    }
    let loaded = match load(args.scene.as_deref(), &overrides) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let load_seconds = t_load.elapsed().as_secs_f64();
    let LoadedScene {
        scene,
        settings,
        warnings,
        ..
    } = loaded;
    if !settings.aovs.is_empty()
        && output::needs_sidecar(&output)
        && let Err(e) = output::check_output_path(&output::sidecar_path(&output))
    {
        eprintln!(
            "error: {e} (the AOV layers of a non-{} output go there)",
            output::SIDECAR_FORMAT.name()
        );
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if !args.quiet {
        for w in &warnings {
            eprintln!("warning: {w}");
        }
    }
    if !args.quiet
        && let Some(a) = settings.sampler.advice(settings.spp)
    {
        eprintln!("warning: {a}");
    }
    if args.stats && !args.quiet {
        let s = scene.primitives.stats();
        println!(
            "scene: {} shapes, {} triangles, {} spheres, {} quads; BVH: {} nodes, built in {:.3} s; {:.1} MiB ({:.1} bytes/triangle)",
            scene.shapes.len(),
            s.triangles,
            s.spheres,
            s.quads,
            s.bvh_nodes,
            s.build_seconds,
            s.bytes as f64 / (1024.0 * 1024.0),
            s.bytes as f64 / s.triangles.max(1) as f64
        );
        println!("load + build: {load_seconds:.3} s");
    }

    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::new(0);
    if show_progress {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} tiles, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let progress = |done: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(done);
    };
    let rendered: Rendered = match render::render(&scene, &settings, Some(&progress)) {
        Ok(r) => r,
        Err(e) => {
            bar.finish_and_clear();
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    bar.finish_and_clear();

    let metadata = output::render_metadata(&scene.camera, &settings, &rendered);
    let mean_spp = rendered.mean_spp();
    let image = OutputImage {
        rgb: RgbImage {
            width: rendered.width,
            height: rendered.height,
            pixels: rendered.pixels,
        },
        layers: rendered.layers,
        metadata,
    };
    let files = output::output_files(&output, image);
    if let Err(e) = image_io::write_outputs(&files) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_FAILURE);
    }
    if !args.quiet {
        let st = rendered.stats;
        if let Some((sidecar, _)) = files.get(1) {
            println!("wrote AOVs to {}", sidecar.display());
        }
        println!(
            "wrote {} ({}x{}, {} spp) in {:.2} s render + {:.2} s load: {} samples, {:.2} M rays/s on {} threads",
            output.display(),
            rendered.width,
            rendered.height,
            if settings.adaptive.is_some() {
                format!("adaptive, mean {mean_spp:.1}")
            } else {
                settings.spp.to_string()
            },
            st.seconds,
            load_seconds,
            st.samples,
            st.rays as f64 / st.seconds.max(1e-9) / 1e6,
            st.threads
        );
    }
    ExitCode::SUCCESS
}

fn cmd_check(path: &Path) -> ExitCode {
    match scene_build::load_scene_file(path, &Overrides::default()) {
        Ok(l) => {
            for w in &l.warnings {
                eprintln!("warning: {w}");
            }
            let s = &l.settings;
            let st = l.scene.primitives.stats();
            println!("{}: OK", path.display());
            println!(
                "  film {}x{}, {} spp, max_depth {}, sampler {}, filter {}",
                s.width,
                s.height,
                s.spp,
                s.max_depth,
                s.sampler.name(),
                s.filter.name()
            );
            for (k, v) in l.scene.camera.metadata() {
                println!("  {} = {}", k.trim_start_matches("dofray:"), v);
            }
            println!(
                "  {} shapes ({} triangles, {} spheres, {} quads), {} materials, {} textures, {} lights",
                l.scene.shapes.len(),
                st.triangles,
                st.spheres,
                st.quads,
                l.scene.materials.len(),
                l.scene.textures.len(),
                l.scene.lights.len()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

#[derive(Args)]
struct ConvergeArgs {
    /// The scene file (TOML).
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
    #[arg(long, default_value_t = dofray::tools::converge::DEFAULT_REFERENCE_SPP)]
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
    /// Override the scene's lens light sampling (docs/camera.md).
    #[arg(long, value_name = "true|false")]
    lens_light_sampling: Option<bool>,
    /// The error the plot shows: relmse, trimmed (relMSE without the worst
    /// 0.1% of pixels) or rmse.
    #[arg(long, default_value = "relmse")]
    plot_metric: String,
}

fn cmd_converge(args: ConvergeArgs) -> ExitCode {
    use dofray::tools::converge;
    let max_spp = scene_build::MAX_SPP as u32;
    let (spps, samplers) = match (
        converge::parse_spp_list(&args.spp, max_spp),
        converge::parse_sampler_list(
            args.sampler
                .as_deref()
                .unwrap_or("independent,stratified,sobol,zsobol"),
        ),
    ) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let Some(metric) = converge::Metric::from_name(&args.plot_metric) else {
        eprintln!("error: --plot-metric must be relmse, trimmed or rmse");
        return ExitCode::from(EXIT_BAD_INPUT);
    };
    if !(1..=max_spp).contains(&args.reference_spp) {
        eprintln!("error: --reference-spp must be between 1 and {max_spp}");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let stem = args
        .scene
        .as_ref()
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dofray-demo".into());
    let plot_path = args
        .plot
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}-converge.png")));
    if Format::from_path(&plot_path) != Some(Format::Png) {
        eprintln!("error: --plot must name a .png file");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if let Err(e) = output::check_output_path(&plot_path) {
        eprintln!("error: {e} (value given by --plot)");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if args.runs == 0 {
        eprintln!("error: --runs must be at least 1");
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if let Some(d) = args.max_depth
        && (d == 0 || !(-1..=scene_build::MAX_DEPTH).contains(&d))
    {
        eprintln!(
            "error: --max-depth must be -1 (unlimited) or between 1 and {} (got {d})",
            scene_build::MAX_DEPTH
        );
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    if let Some(p) = &args.reference
        && !Format::from_path(p).is_some_and(Format::is_linear)
    {
        eprintln!(
            "error: reference '{}' must be a linear {} image (an 8-bit {} is tone-mapped and clipped)",
            p.display(),
            Format::names(Format::is_linear),
            Format::names(|f| !f.is_linear())
        );
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    let overrides = Overrides {
        width: args.width,
        height: args.height,
        seed: args.seed,
        threads: args.threads,
        ..Overrides::default()
    };
    let LoadedScene {
        scene,
        mut settings,
        ..
    } = match load(args.scene.as_deref(), &overrides) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    if let Some(d) = args.max_depth {
        settings.max_depth = d;
    }
    if let Some(on) = args.lens_light_sampling {
        settings.lens_light_sampling = on;
    }
    if settings.adaptive.take().is_some() {
        eprintln!(
            "note: the scene's adaptive sampling is off here: converge measures fixed sample counts"
        );
    }
    let mut samplers = samplers;
    if let dofray::camera::Lens::ImagePlane(_) = scene.camera.lens() {
        let own = settings.sampler;
        if args.sampler.is_none() {
            eprintln!(
                "note: the image-plane lens samples its own grid: measuring its sampler \"{}\" only",
                own.name()
            );
            samplers = vec![own];
        } else if let Some(k) = samplers.iter().find(|&&k| k != own) {
            eprintln!(
                "error: sampler \"{}\" conflicts with the image-plane lens, whose sampling pattern is its own grid (\"{}\" with jitter = {}); pass --sampler {} or leave --sampler out",
                k.name(),
                own.name(),
                own == dofray::sampling::sampler::SamplerKind::Stratified,
                own.name()
            );
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    }
    for &k in &samplers {
        for &n in &spps {
            if let Some(a) = k.advice(n) {
                eprintln!("warning: {a}");
            }
        }
    }
    let reference = match &args.reference {
        Some(p) => match image_io::load_image(p) {
            Ok(img) if (img.width, img.height) == (settings.width, settings.height) => {
                if let Some((x, y, c)) = img.find_pixel(|c| !c.is_finite() || c.min_element() < 0.0)
                {
                    eprintln!(
                        "error: reference '{}': pixel ({x}, {y}) is {:?}; a reference must hold finite, non-negative radiance",
                        p.display(),
                        c.to_array()
                    );
                    return ExitCode::from(EXIT_BAD_INPUT);
                }
                println!("reference: {} ({}x{})", p.display(), img.width, img.height);
                img.pixels
            }
            Ok(img) => {
                eprintln!(
                    "error: reference '{}' is {}x{}, the renders are {}x{} (use --width/--height)",
                    p.display(),
                    img.width,
                    img.height,
                    settings.width,
                    settings.height
                );
                return ExitCode::from(EXIT_BAD_INPUT);
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_BAD_INPUT);
            }
        },
        None => {
            let ref_path = plot_path.with_file_name(format!(
                "{}-reference.exr",
                plot_path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            ));
            println!(
                "no --reference given: rendering one with the {} sampler at {} spp (seed {} + {:#x}) -> {}",
                converge::REFERENCE_SAMPLER.name(),
                args.reference_spp,
                settings.seed,
                converge::REFERENCE_SEED_OFFSET,
                ref_path.display()
            );
            let r = match converge::render_reference(&scene, &settings, args.reference_spp) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_FAILURE);
                }
            };
            println!("reference rendered in {:.2} s", r.stats.seconds);
            let metadata = output::reference_metadata(
                &scene.camera,
                args.reference_spp,
                converge::REFERENCE_SAMPLER,
            );
            let image = OutputImage {
                rgb: RgbImage {
                    width: r.width,
                    height: r.height,
                    pixels: r.pixels.clone(),
                },
                layers: Vec::new(),
                metadata,
            };
            if let Err(e) = image_io::write_output(&ref_path, &image) {
                eprintln!("error: {e}");
                return ExitCode::from(EXIT_FAILURE);
            }
            r.pixels
        }
    };
    let cfg = converge::ConvergeConfig {
        samplers,
        spps,
        runs: args.runs,
    };
    let mut log = |m: &converge::Measurement| {
        eprintln!(
            "  {:<11} {:>6} spp: relMSE {:.5}  RMSE {:.5}  {:.2} s",
            m.sampler.name(),
            m.spp,
            m.error.rel_mse,
            m.error.rmse,
            m.seconds
        );
    };
    let ms = match converge::measure(&scene, &settings, &reference, &cfg, &mut log) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    println!(
        "{} at {}x{}, max_depth {}, lens light sampling {}, seed {}, {} run(s) per entry, relMSE epsilon {}, trimmed = without the worst {}% of pixels:\n",
        stem,
        settings.width,
        settings.height,
        settings.max_depth,
        if settings.lens_light_sampling {
            "on"
        } else {
            "off"
        },
        settings.seed,
        cfg.runs,
        converge::REL_MSE_EPSILON,
        converge::TRIM_FRACTION * 100.0
    );
    println!("{}", converge::format_table(&ms));
    let title = format!(
        "{stem} ({}x{}): {} vs spp",
        settings.width,
        settings.height,
        metric.label()
    );
    if let Err(e) = converge::make_plot(&ms, &title, metric).write_png(&plot_path) {
        eprintln!("error: {e}");
        return ExitCode::from(EXIT_FAILURE);
    }
    println!("wrote {}", plot_path.display());
    ExitCode::SUCCESS
}
