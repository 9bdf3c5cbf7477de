//! `dofray converge` as a plan: the flags are checked once, before the
//! scene is loaded ([`Plan::new`]), then [`Plan::run`] measures the loaded
//! scene in named steps: settings, samplers, reference, renders, table,
//! plot. What the scene build already checked (the sampler an image-plane
//! lens needs, the scene's own values) is asked of the built scene.

use super::{
    ConvergeConfig, DEFAULT_SAMPLERS, Measurement, Metric, REFERENCE_SAMPLER,
    REFERENCE_SEED_OFFSET, REL_MSE_EPSILON, SizeMismatch, TRIM_FRACTION, format_table, make_plot,
    measure, render_reference,
};
use crate::camera::Lens;
use crate::io::ImageError;
use crate::io::image::{self as image_io, Format, OutputImage, RgbImage};
use crate::render::{LensLightMode, RenderError, Settings};
use crate::sampling::sampler::SamplerKind;
use crate::scene::Scene;
use crate::scene::build::{self as scene_build, LoadedScene};
use crate::scene::overrides::ConvergeOverrides;
use crate::tools::error::check_output;
use crate::tools::{EXIT_BAD_INPUT, EXIT_FAILURE, Error, OutputRole, UsageError, lists};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// The arguments of `dofray converge`. The overrides it flattens keep the
/// help they had here, which says what they mean to it.
#[derive(Clone, Debug, clap::Args)]
#[command(
    mut_arg("width", |a| a.help("Image width, pixels (default: the scene's)")),
    mut_arg("height", |a| a.help("Image height, pixels (default: the scene's)")),
    mut_arg("seed", |a| a.help("Random seed of the measured renders")),
    mut_arg("lens_light_sampling", |a| a.help(
        "Override the scene's lens light sampling: auto, true or false (docs/camera.md)"
    )),
)]
pub struct ConvergeArgs {
    /// The scene: a scene file (TOML), or a .glb, .gltf or .obj model
    /// (docs/import.md).
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    pub scene: Option<PathBuf>,
    /// Use the built-in demo scene.
    #[arg(long)]
    pub demo: bool,
    /// Reference image (EXR/PFM, linear) of the same size. Without it a
    /// reference is rendered with the sobol sampler at --reference-spp and
    /// written next to the plot.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Sample counts, comma-separated.
    #[arg(long, default_value = "1,2,4,8,16,32,64,128,256")]
    pub spp: String,
    /// Samplers, comma-separated [default: independent,stratified,sobol,zsobol;
    /// with the image-plane lens, its own: stratified, or uniform without jitter].
    #[arg(long)]
    pub sampler: Option<String>,
    /// Output plot (PNG). Default: SCENE-converge.png.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Samples per pixel of a self-rendered reference.
    #[arg(long, default_value_t = super::DEFAULT_REFERENCE_SPP)]
    pub reference_spp: u32,
    // The scene's overrides that converge takes: --width, --height,
    // --seed (of the measured renders), --threads, --lens-light-sampling.
    #[command(flatten)]
    pub overrides: ConvergeOverrides,
    /// Renders per (sampler, spp) with seeds seed, seed+1, ...; errors are
    /// averaged over them.
    #[arg(long, default_value_t = 1)]
    pub runs: u32,
    /// Override the scene's max_depth (1 = emitters only: a pure pixel + lens
    /// integral, no light-transport noise).
    #[arg(long, allow_negative_numbers = true)]
    pub max_depth: Option<i32>,
    /// The error the plot shows: relmse, trimmed (relMSE without the worst
    /// 0.1% of pixels) or rmse.
    #[arg(long, default_value = "relmse")]
    pub plot_metric: String,
}

impl ConvergeArgs {
    /// The request these flags make.
    pub fn request(&self) -> Request {
        Request {
            name: crate::tools::scene_name(self.scene.as_deref()),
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
}

/// `dofray converge`: the flags checked ([`Plan::new`]), the scene loaded
/// with its overrides, the plan run ([`Plan::run`]) reporting to `events`.
pub fn run(args: &ConvergeArgs, events: &mut dyn FnMut(Event)) -> Result<(), Error> {
    let plan = Plan::new(&args.request())?;
    let overrides = args.overrides.clone().into();
    let loaded = crate::tools::load_scene(args.scene.as_deref(), &overrides)?;
    plan.run(loaded, events)
}

/// The flags of `dofray converge`, as given on the command line.
#[derive(Clone, Debug)]
pub struct Request {
    /// The scene's name ([`crate::tools::scene_name`]): the default plot
    /// is `NAME-converge.png`, and the table's heading starts with it.
    pub name: String,
    /// `--reference`: a linear image; `None` renders one.
    pub reference: Option<PathBuf>,
    /// `--spp`: comma-separated sample counts.
    pub spp: String,
    /// `--sampler`: comma-separated sampler names; `None` for the default.
    pub sampler: Option<String>,
    /// `--plot`: a PNG path; `None` for `NAME-converge.png`.
    pub plot: Option<PathBuf>,
    /// `--reference-spp`: samples per pixel of a rendered reference.
    pub reference_spp: u32,
    /// `--runs`: renders per (sampler, spp).
    pub runs: u32,
    /// `--max-depth`: replaces the scene's.
    pub max_depth: Option<i32>,
    /// `--plot-metric`: a [`Metric`] name.
    pub plot_metric: String,
}

/// What a run writes on the way (the binary prints it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Event {
    /// A line of the results, for standard output.
    Out(String),
    /// A progress line (one per measurement), for standard error.
    Progress(String),
    /// A note, for standard error (`note: ...`).
    Note(String),
    /// A warning, for standard error (`warning: ...`).
    Warning(String),
}

/// An error of a converge run after its flags were checked.
#[derive(Debug, thiserror::Error)]
pub enum ConvergeError {
    /// `--sampler` names a sampler other than the image-plane lens's own.
    /// Bad input.
    #[error(
        "sampler \"{}\" conflicts with the image-plane lens, whose sampling pattern is its own grid (\"{}\" with jitter = {jitter}); pass --sampler {} or leave --sampler out",
        .sampler.name(),
        .own.name(),
        .own.name()
    )]
    SamplerConflict {
        sampler: SamplerKind,
        own: SamplerKind,
        jitter: bool,
    },
    /// The `--reference` image cannot be read. Bad input.
    #[error(transparent)]
    ReadReference(ImageError),
    /// The `--reference` image is not the renders' size. Bad input.
    #[error(
        "reference '{}' is {}x{}, the renders are {}x{} (use --width/--height)",
        .path.display(),
        .size.0,
        .size.1,
        .render_size.0,
        .render_size.1
    )]
    ReferenceSize {
        path: PathBuf,
        size: (u32, u32),
        render_size: (u32, u32),
    },
    /// A `--reference` pixel is not finite and non-negative. Bad input.
    #[error(
        "reference '{}': pixel ({x}, {y}) is {value:?}; a reference must hold finite, non-negative radiance",
        .path.display()
    )]
    ReferencePixel {
        path: PathBuf,
        x: u32,
        y: u32,
        value: [f32; 3],
    },
    /// A render and the reference differ in size. A failure.
    #[error(transparent)]
    Size(#[from] SizeMismatch),
    /// A failure.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// Writing the rendered reference failed. A failure.
    #[error(transparent)]
    WriteReference(ImageError),
    /// Writing the plot failed. A failure.
    #[error("{0}")]
    Plot(ImageError),
}

impl ConvergeError {
    /// [`EXIT_BAD_INPUT`] or [`EXIT_FAILURE`].
    pub fn exit_code(&self) -> u8 {
        match self {
            ConvergeError::SamplerConflict { .. }
            | ConvergeError::ReadReference(_)
            | ConvergeError::ReferenceSize { .. }
            | ConvergeError::ReferencePixel { .. } => EXIT_BAD_INPUT,
            ConvergeError::Size(_)
            | ConvergeError::Render(_)
            | ConvergeError::WriteReference(_)
            | ConvergeError::Plot(_) => EXIT_FAILURE,
        }
    }
}

/// Where the reference comes from.
#[derive(Clone, Debug)]
enum Reference {
    /// A linear EXR or PFM file (`--reference`).
    File(PathBuf),
    /// Rendered with [`REFERENCE_SAMPLER`] at `spp` and written to `path`
    /// (`PLOT-reference.exr` next to the plot).
    Render { spp: u32, path: PathBuf },
}

/// A converge run whose flags are valid.
#[derive(Clone, Debug)]
pub struct Plan {
    name: String,
    spps: Vec<u32>,
    /// `--sampler`; `None`: [`DEFAULT_SAMPLERS`], or the image-plane
    /// lens's own sampler.
    samplers: Option<Vec<SamplerKind>>,
    metric: Metric,
    reference: Reference,
    plot: PathBuf,
    runs: u32,
    max_depth: Option<i32>,
}

impl Plan {
    /// Checks every flag, in the order the errors have always come: sample
    /// counts, samplers, plot metric, reference spp, plot path, runs, max
    /// depth, reference format.
    pub fn new(req: &Request) -> Result<Plan, Error> {
        let max_spp = scene_build::MAX_SPP as u32;
        let spps = lists::parse_spp_list(&req.spp, max_spp).map_err(UsageError::from)?;
        let samplers = req
            .sampler
            .as_deref()
            .map(lists::parse_sampler_list)
            .transpose()
            .map_err(UsageError::from)?;
        let metric = Metric::from_name(&req.plot_metric).ok_or(UsageError::PlotMetric)?;
        if !(1..=max_spp).contains(&req.reference_spp) {
            return Err(UsageError::ReferenceSpp { max: max_spp }.into());
        }
        let plot = plot_path(req)?;
        if req.runs == 0 {
            return Err(UsageError::Runs.into());
        }
        if let Some(d) = req.max_depth
            && (d == 0 || !(-1..=scene_build::MAX_DEPTH).contains(&d))
        {
            let max = scene_build::MAX_DEPTH;
            return Err(UsageError::MaxDepth { got: d, max }.into());
        }
        let reference = match &req.reference {
            Some(p) if !is_linear_image(p) => {
                return Err(UsageError::ReferenceFormat(p.clone()).into());
            }
            Some(p) => Reference::File(p.clone()),
            None => Reference::Render {
                spp: req.reference_spp,
                path: reference_path(&plot),
            },
        };
        Ok(Plan {
            name: req.name.clone(),
            spps,
            samplers,
            metric,
            reference,
            plot,
            runs: req.runs,
            max_depth: req.max_depth,
        })
    }

    /// Measures the loaded scene: every (sampler, spp) against the
    /// reference, then the table (on [`Event::Out`]) and the plot.
    pub fn run(&self, loaded: LoadedScene, events: &mut dyn FnMut(Event)) -> Result<(), Error> {
        let LoadedScene {
            scene, settings, ..
        } = loaded;
        let settings = self.settings(settings, events);
        let samplers = self.samplers(&scene, &settings, events)?;
        for &k in &samplers {
            for &n in &self.spps {
                if let Some(a) = k.advice(n) {
                    events(Event::Warning(a));
                }
            }
        }
        let reference = self.reference(&scene, &settings, events)?;
        let cfg = ConvergeConfig {
            samplers,
            spps: self.spps.clone(),
            runs: self.runs,
        };
        let mut log = |m: &Measurement| events(Event::Progress(progress_line(m)));
        let ms = measure(&scene, &settings, &reference, &cfg, &mut log)?;
        events(Event::Out(self.heading(&settings)));
        events(Event::Out(format_table(&ms)));
        let title = format!(
            "{} ({}x{}): {} vs spp",
            self.name,
            settings.width,
            settings.height,
            self.metric.label()
        );
        make_plot(&ms, &title, self.metric)
            .write_png(&self.plot)
            .map_err(ConvergeError::Plot)?;
        events(Event::Out(format!("wrote {}", self.plot.display())));
        Ok(())
    }

    /// The scene's settings with `--max-depth`, and without adaptive
    /// sampling (converge measures fixed counts).
    fn settings(&self, mut settings: Settings, events: &mut dyn FnMut(Event)) -> Settings {
        if let Some(d) = self.max_depth {
            settings.max_depth = d;
        }
        if settings.adaptive.take().is_some() {
            events(Event::Note(
                "the scene's adaptive sampling is off here: converge measures fixed sample counts"
                    .into(),
            ));
        }
        settings
    }

    /// The samplers to measure. An image-plane lens samples its own grid:
    /// the scene build has made the scene's sampler that grid's, so it is
    /// the only one measured, and `--sampler` may name no other.
    fn samplers(
        &self,
        scene: &Scene,
        settings: &Settings,
        events: &mut dyn FnMut(Event),
    ) -> Result<Vec<SamplerKind>, ConvergeError> {
        if !matches!(scene.camera.lens(), Lens::ImagePlane(_)) {
            return Ok(self
                .samplers
                .clone()
                .unwrap_or_else(|| DEFAULT_SAMPLERS.to_vec()));
        }
        let own = settings.sampler;
        let Some(asked) = &self.samplers else {
            events(Event::Note(format!(
                "the image-plane lens samples its own grid: measuring its sampler \"{}\" only",
                own.name()
            )));
            return Ok(vec![own]);
        };
        match asked.iter().find(|&&k| k != own) {
            Some(&sampler) => Err(ConvergeError::SamplerConflict {
                sampler,
                own,
                jitter: own == crate::camera::ImagePlaneLens::grid_sampler(true),
            }),
            None => Ok(asked.clone()),
        }
    }

    /// The reference pixels: read from `--reference`, or rendered and
    /// written next to the plot.
    fn reference(
        &self,
        scene: &Scene,
        settings: &Settings,
        events: &mut dyn FnMut(Event),
    ) -> Result<Vec<Vec3>, ConvergeError> {
        match &self.reference {
            Reference::File(path) => load_reference(path, settings, events),
            Reference::Render { spp, path } => write_reference(scene, settings, *spp, path, events),
        }
    }

    /// The line above the table.
    fn heading(&self, settings: &Settings) -> String {
        format!(
            "{} at {}x{}, max_depth {}, lens light sampling {}, seed {}, {} run(s) per entry, relMSE epsilon {}, trimmed = without the worst {}% of pixels:\n",
            self.name,
            settings.width,
            settings.height,
            settings.max_depth,
            match settings.lens_light_sampling {
                LensLightMode::Off => "off",
                LensLightMode::On => "on",
                LensLightMode::Auto => "auto",
            },
            settings.seed,
            self.runs,
            REL_MSE_EPSILON,
            TRIM_FRACTION * 100.0
        )
    }
}

/// `--plot`, or `NAME-converge.png`: a PNG that can be written.
fn plot_path(req: &Request) -> Result<PathBuf, Error> {
    let plot = req
        .plot
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}-converge.png", req.name)));
    if Format::from_path(&plot) != Some(Format::Png) {
        return Err(UsageError::PlotNotPng.into());
    }
    check_output(&plot, OutputRole::Plot)?;
    Ok(plot)
}

/// `PLOT-reference.exr` next to the plot.
fn reference_path(plot: &Path) -> PathBuf {
    plot.with_file_name(format!(
        "{}-reference.exr",
        plot.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    ))
}

/// A reference must be linear radiance: EXR or PFM (an 8-bit PNG is
/// tone-mapped and clipped).
fn is_linear_image(path: &Path) -> bool {
    Format::from_path(path).is_some_and(Format::is_linear)
}

/// Reads `--reference`: the renders' size, finite and non-negative.
fn load_reference(
    path: &Path,
    settings: &Settings,
    events: &mut dyn FnMut(Event),
) -> Result<Vec<Vec3>, ConvergeError> {
    let img = image_io::load_image(path).map_err(ConvergeError::ReadReference)?;
    if (img.width, img.height) != (settings.width, settings.height) {
        return Err(ConvergeError::ReferenceSize {
            path: path.to_path_buf(),
            size: (img.width, img.height),
            render_size: (settings.width, settings.height),
        });
    }
    if let Some((x, y, c)) = img.find_pixel(|c| !c.is_finite() || c.min_element() < 0.0) {
        return Err(ConvergeError::ReferencePixel {
            path: path.to_path_buf(),
            x,
            y,
            value: c.to_array(),
        });
    }
    events(Event::Out(format!(
        "reference: {} ({}x{})",
        path.display(),
        img.width,
        img.height
    )));
    Ok(img.pixels)
}

/// Renders the reference ([`render_reference`]) and writes it to `path`
/// as EXR with the camera's metadata.
fn write_reference(
    scene: &Scene,
    settings: &Settings,
    spp: u32,
    path: &Path,
    events: &mut dyn FnMut(Event),
) -> Result<Vec<Vec3>, ConvergeError> {
    events(Event::Out(format!(
        "no --reference given: rendering one with the {} sampler at {} spp (seed {} + {:#x}) -> {}",
        REFERENCE_SAMPLER.name(),
        spp,
        settings.seed,
        REFERENCE_SEED_OFFSET,
        path.display()
    )));
    let r = render_reference(scene, settings, spp)?;
    events(Event::Out(format!(
        "reference rendered in {:.2} s",
        r.stats.seconds
    )));
    let image = OutputImage {
        rgb: RgbImage {
            width: r.width,
            height: r.height,
            pixels: r.pixels,
        },
        layers: Vec::new(),
        metadata: crate::render::output::reference_metadata(&scene.camera, spp, REFERENCE_SAMPLER),
    };
    image_io::write_output(path, &image).map_err(ConvergeError::WriteReference)?;
    Ok(image.rgb.pixels)
}

/// The progress line of one measurement.
fn progress_line(m: &Measurement) -> String {
    format!(
        "  {:<11} {:>6} spp: relMSE {:.5}  RMSE {:.5}  {:.2} s",
        m.sampler.name(),
        m.spp,
        m.error.rel_mse,
        m.error.rmse,
        m.seconds
    )
}
