//! The errors of the commands, one type per layer, each carrying its exit
//! code: [`EXIT_BAD_INPUT`] (2) for input that is wrong (flags, scene,
//! reference, output paths), [`EXIT_FAILURE`] (1) for a run that failed
//! (threads, writing). [`Error`] gathers them for the binary, which prints
//! `error: {error}` and exits with [`Error::exit_code`].

use super::converge::ConvergeError;
use super::lists::ListError;
use crate::io::ImageError;
use crate::render::RenderError;
use crate::scene::build::SceneError;
use std::path::PathBuf;

/// Exit code for bad input (scene, flags, assets, output paths).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for failures while rendering or writing.
pub const EXIT_FAILURE: u8 = 1;

/// A bad command-line value, found before the scene is loaded. Bad input.
#[derive(Debug, thiserror::Error)]
pub enum UsageError {
    /// `info --coc-px` not a positive number.
    #[error("--coc-px must be a positive number (got {0})")]
    CocPx(f64),
    /// `render --aov` not a list.
    #[error("--aov: {0} (give names separated by commas, or \"\" for none)")]
    AovList(ListError),
    /// `converge --spp` or `--sampler` not a list of counts or samplers.
    #[error(transparent)]
    List(#[from] ListError),
    #[error("--plot-metric must be relmse, trimmed or rmse")]
    PlotMetric,
    #[error("--reference-spp must be between 1 and {max}")]
    ReferenceSpp { max: u32 },
    #[error("--plot must name a .png file")]
    PlotNotPng,
    #[error("--runs must be at least 1")]
    Runs,
    #[error("--max-depth must be -1 (unlimited) or between 1 and {max} (got {got})")]
    MaxDepth { got: i32, max: i32 },
    #[error(
        "reference '{}' must be a linear {} image (an 8-bit {} is tone-mapped and clipped)",
        .0.display(),
        crate::io::image::Format::names(crate::io::image::Format::is_linear),
        crate::io::image::Format::names(|f| !f.is_linear())
    )]
    ReferenceFormat(PathBuf),
    /// `render --crop` / `--tile` malformed, empty, outside the image, or
    /// with a non-EXR output (the message names the flag).
    #[error("{0}")]
    Region(String),
    /// `dofray merge`: tiles unreadable, mismatched, overlapping or
    /// incomplete (the message lists them).
    #[error("merge: {0}")]
    Merge(String),
    /// `dofray farm`: a bad flag value (the message names it).
    #[error("farm: {0}")]
    Farm(String),
    /// `render --frame`, `--frames` or the output pattern of an animation
    /// (docs/animation.md).
    #[error("{0}")]
    Frames(String),
}

/// Which output a refused output path was meant for; says so after the
/// path's error (nothing for the main image).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputRole {
    /// The rendered image (`render -o`).
    Image,
    /// The `NAME.aovs.exr` sidecar of a non-EXR output.
    AovSidecar,
    /// The convergence plot (`converge --plot`).
    Plot,
}

impl OutputRole {
    /// The text appended to the path's error.
    pub fn suffix(self) -> &'static str {
        match self {
            OutputRole::Image => "",
            OutputRole::AovSidecar => " (the AOV layers of a non-EXR output go there)",
            OutputRole::Plot => " (value given by --plot)",
        }
    }
}

/// Any error of a command, with its exit code.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input.
    #[error(transparent)]
    Usage(#[from] UsageError),
    /// Bad input.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An output path refused before rendering. Bad input.
    #[error("{source}{}", .role.suffix())]
    OutputPath {
        source: ImageError,
        role: OutputRole,
    },
    /// Bad input or a failure: see [`ConvergeError::exit_code`].
    #[error(transparent)]
    Converge(#[from] ConvergeError),
    /// A failure.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// Writing the outputs failed. A failure.
    #[error(transparent)]
    Write(ImageError),
    /// `render --resume` cannot go on from the resume file (missing,
    /// unreadable, or saved by another render). Bad input.
    #[error("{0}")]
    Resume(String),
    /// The Ctrl-C handler could not be installed. A failure.
    #[error("cannot install the Ctrl-C handler: {0}")]
    Signal(String),
    /// `dofray view` cannot show its window (no display, or this build has
    /// no window library): what is missing, and `dofray render` instead.
    #[error("{0}")]
    NoWindow(String),
    /// `dofray farm --submit`: sbatch missing or refusing the jobs. A
    /// failure.
    #[error("farm: {0}")]
    Farm(String),
    /// Denoising cannot be done (no library, a broken one, the wrong
    /// version, an image too small). Bad input, found before rendering
    /// where it can be.
    #[error(transparent)]
    Denoise(#[from] crate::denoise::DenoiseError),
    /// Denoising failed after the render: the noisy image is on disk. A
    /// failure.
    #[error("{source}; the noisy image is kept as {}", kept.display())]
    DenoiseFailed {
        source: super::denoise::ApplyError,
        kept: PathBuf,
    },
}

impl Error {
    /// The process exit code: [`EXIT_BAD_INPUT`] or [`EXIT_FAILURE`].
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Usage(_)
            | Error::Scene(_)
            | Error::OutputPath { .. }
            | Error::Resume(_)
            | Error::NoWindow(_) => EXIT_BAD_INPUT,
            Error::Converge(e) => e.exit_code(),
            Error::Denoise(crate::denoise::DenoiseError::Oidn(_)) | Error::DenoiseFailed { .. } => {
                EXIT_FAILURE
            }
            Error::Denoise(_) => EXIT_BAD_INPUT,
            Error::Render(_) | Error::Write(_) | Error::Signal(_) | Error::Farm(_) => EXIT_FAILURE,
        }
    }
}

/// Checks, before rendering, that `path` can be written as the output
/// `role` ([`crate::render::output::check_output_path`]).
pub fn check_output(path: &std::path::Path, role: OutputRole) -> Result<(), Error> {
    crate::render::output::check_output_path(path)
        .map_err(|source| Error::OutputPath { source, role })
}
