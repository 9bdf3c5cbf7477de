//! Image files in and out: textures, environment maps and aperture images
//! are read into linear RGB; renders are written as PNG (8-bit sRGB),
//! EXR (linear float, with extra layers and header metadata) or PFM.
//! Every output file is written whole or not at all (temporary file in the
//! same folder, then rename).

use glam::Vec3;
use std::path::{Path, PathBuf};

/// A linear Rec.709 RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    /// `width·height` pixels, row-major, top row first.
    pub pixels: Vec<Vec3>,
}

/// An extra image layer (AOV) written into EXR files.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Layer name, e.g. `depth`, `coc`, `normal` (EXR channels are named
    /// `NAME.CHANNEL`, or `NAME` for a one-channel layer).
    pub name: String,
    /// Channel names, e.g. `["Z"]` or `["X", "Y", "Z"]`.
    pub channels: Vec<String>,
    /// `width·height·channels.len()` values, pixel-interleaved, rows top to
    /// bottom.
    pub data: Vec<f32>,
}

/// A finished render: linear RGB plus optional layers and text metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputImage {
    pub rgb: RgbImage,
    pub layers: Vec<Layer>,
    /// Key–value text written to the EXR header and PNG tEXt chunks.
    pub metadata: Vec<(String, String)>,
}

#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("cannot read image '{path}': {message}")]
    Read { path: PathBuf, message: String },
    #[error("cannot write image '{path}': {message}")]
    Write { path: PathBuf, message: String },
    #[error("unsupported image format for '{path}' (expected .png, .exr or .pfm)")]
    UnsupportedFormat { path: PathBuf },
}

/// Reads PNG (8/16-bit grey, grey+alpha, RGB, RGBA; sRGB decoded to
/// linear), EXR (linear) or PFM (linear) into linear RGB. Alpha is dropped.
pub fn load_image(path: &Path) -> Result<RgbImage, ImageError> {
    let _ = path;
    todo!()
}

/// Writes a render, format by extension (`.png`, `.exr`, `.pfm`),
/// atomically.
pub fn write_output(path: &Path, image: &OutputImage) -> Result<(), ImageError> {
    let _ = (path, image);
    todo!()
}

/// Checks, before a long render, that `path` has a supported extension and
/// that its folder exists.
pub fn check_output_path(path: &Path) -> Result<(), ImageError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "png" | "exr" | "pfm") {
        return Err(ImageError::UnsupportedFormat {
            path: path.to_path_buf(),
        });
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(ImageError::Write {
            path: path.to_path_buf(),
            message: format!("folder '{}' does not exist", dir.display()),
        });
    }
    Ok(())
}
