//! The one error type of the io layer: reading and writing images and
//! plots, each error naming the file.

use super::image::Format;
use std::path::{Path, PathBuf};

/// An image (render, texture, aperture mask, reference) or plot that could
/// not be read or written. Every variant about a file carries its path.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("cannot read image '{path}': {message}")]
    Read { path: PathBuf, message: String },
    #[error("cannot write image '{path}': {message}")]
    Write { path: PathBuf, message: String },
    /// The extension names no [`Format`]; the list of the known ones is
    /// derived from [`Format::ALL`] (".png, .exr or .pfm").
    #[error("unsupported image format for '{path}' (expected {list})", list = Format::extension_list())]
    UnsupportedFormat { path: PathBuf },
    #[error("cannot write plot '{path}': {message}")]
    WritePlot { path: PathBuf, message: String },
    /// A plot whose series hold no positive finite point.
    #[error("nothing to plot (no positive finite points)")]
    NothingToPlot,
    /// The bundled plot font failed to load.
    #[error("bundled font: {0}")]
    Font(String),
}

pub(crate) fn read_err(path: &Path, message: impl Into<String>) -> ImageError {
    ImageError::Read {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

pub(crate) fn write_err(path: &Path, message: impl Into<String>) -> ImageError {
    ImageError::Write {
        path: path.to_path_buf(),
        message: message.into(),
    }
}
