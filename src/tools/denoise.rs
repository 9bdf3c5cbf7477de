//! Denoising an output image ([`crate::denoise`]) as `render --denoise`
//! and `merge --denoise` do it, laid out as [`crate::io::denoised`] says
//! (the noisy beauty kept as the layer `noisy` beside the guides).

use crate::denoise::{DenoiseError, Denoiser, Guides, Quality, Request};
pub use crate::io::denoised::{DENOISE_SECONDS_KEY, DENOISER_KEY, NOISY_LAYER};
use crate::io::denoised::{lay_out, layer_rgb};
use crate::io::image::OutputImage;

/// Whether the guides are denoised first (OIDN's `cleanAux` flow) at
/// `quality`: at the high quality of final frames, where the extra two
/// filter passes (about a third more time) pay off on guides made noisy
/// by defocus; not at the interactive qualities.
pub fn prefilter_at(quality: Quality) -> bool {
    match quality {
        Quality::High => true,
        Quality::Balanced | Quality::Fast => false,
    }
}

/// What [`apply`] did, for the summary line.
#[derive(Clone, Debug)]
pub struct Report {
    /// `Intel Open Image Denoise 2.5.1, quality high, guides albedo+normal (prefiltered)`.
    pub what: String,
    pub seconds: f64,
    /// Non-finite values set to 0 before denoising.
    pub non_finite: usize,
}

/// Denoises `image` in place with `denoiser` at `quality` on `threads`
/// threads: the beauty becomes the denoised one, the layer `noisy` holds
/// the beauty as rendered, the metadata say what was done. The guides
/// are the image's `albedo` and `normal` layers (an error names the one
/// missing). On an error `image` is unchanged.
pub fn apply(
    denoiser: &Denoiser,
    quality: Quality,
    image: &mut OutputImage,
    threads: u32,
) -> Result<Report, ApplyError> {
    let albedo = layer_rgb(&image.layers, "albedo").ok_or(ApplyError::NoGuide("albedo"))?;
    let normal = layer_rgb(&image.layers, "normal").ok_or(ApplyError::NoGuide("normal"))?;
    let prefilter = prefilter_at(quality);
    let rgb = &image.rgb;
    let d = denoiser.denoise(&Request {
        width: rgb.width,
        height: rgb.height,
        beauty: &rgb.pixels,
        guides: Some(Guides {
            albedo: &albedo,
            normal: &normal,
        }),
        quality,
        prefilter,
        threads,
    })?;
    let what = format!(
        "Intel Open Image Denoise {}, quality {}, guides albedo+normal{}",
        denoiser.version,
        quality.name(),
        if prefilter { " (prefiltered)" } else { "" }
    );
    lay_out(image, d.pixels, &what, d.seconds);
    Ok(Report {
        what,
        seconds: d.seconds,
        non_finite: d.non_finite,
    })
}

/// Why [`apply`] did not denoise.
#[derive(Debug, thiserror::Error)]
pub enum ApplyError {
    /// The image lacks a guide layer.
    #[error(
        "the image has no '{0}' layer (the denoiser's guide); render it with --aov albedo,normal"
    )]
    NoGuide(&'static str),
    #[error(transparent)]
    Denoise(#[from] DenoiseError),
}
