//! Files in and out, at the bottom of the stack: images (PNG, EXR, PFM,
//! JPEG: [`image::Format`]) with atomic writes, the denoised layout and
//! plots. [`ImageError`] is the error of the whole layer. The policy of
//! render outputs (their metadata, sidecars, resume state) sits above the
//! renderer, in `render::output` and `render::resume`.

pub mod atomic;
pub mod denoised;
pub(crate) mod error;
pub mod image;
pub mod plot;
#[cfg(test)]
mod test_util;

pub use error::ImageError;
