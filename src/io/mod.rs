//! Files in and out: images (PNG, EXR, PFM: [`image::Format`]) with
//! atomic writes, the checks and sidecar policy of render outputs, and
//! plots. [`ImageError`] is the error of the whole layer.

pub mod atomic;
pub mod denoised;
mod error;
pub mod image;
pub mod output;
pub mod plot;
pub mod resume;
#[cfg(test)]
mod test_util;

pub use error::ImageError;
