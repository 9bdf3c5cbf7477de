//! Denoising an output image ([`crate::denoise`]) as `render --denoise`
//! and `merge --denoise` do it, laid out as [`crate::io::denoised`] says
//! (the noisy beauty kept as the layer `noisy` beside the guides).

use crate::denoise::{DenoiseError, Denoiser, Guides, Quality, Request};
pub use crate::io::denoised::{DENOISE_SECONDS_KEY, DENOISER_KEY, NOISY_LAYER};
use crate::io::denoised::{lay_out, layer_rgb};
use crate::io::image::OutputImage;

/// From this many samples per pixel on, quality high denoises the
/// guides first ([`prefilter_for`]).
pub const PREFILTER_FROM_SPP: u32 = 64;

/// The quality at which the guides are denoised first (OIDN's `cleanAux`
/// flow, Cycles' "Accurate" prefilter), or `None` to pass them as they
/// are and let the main pass treat them as noisy (Cycles' "Fast"), for an
/// image of `spp` samples per pixel denoised at `quality`.
///
/// Measured (docs/benchmarks.md#denoising, 2 threads): at quality high
/// the prefilter lowers the denoised relMSE by about a quarter on the
/// demo (5 % on the glass scene) but takes about 7× the main pass (two
/// more passes, and OIDN's large model for clean guides), i.e. 1.1× a
/// 16-spp render at 1080p. Spent on samples instead, that time lowers
/// the error more below about 32 spp and less above: so quality high
/// prefilters from [`PREFILTER_FROM_SPP`] on, and the interactive
/// qualities never.
pub fn prefilter_for(quality: Quality, spp: u32) -> Option<Quality> {
    match quality {
        Quality::High if spp >= PREFILTER_FROM_SPP => Some(Quality::High),
        Quality::High | Quality::Balanced | Quality::Fast => None,
    }
}

/// The samples per pixel an image records (`dofray:spp`; 0 without).
fn spp_of(image: &OutputImage) -> u32 {
    image
        .metadata
        .iter()
        .find(|(k, _)| k == "dofray:spp")
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0)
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
/// missing), prefiltered as [`prefilter_for`] says for the image's
/// `dofray:spp` (a merge of tiles decides as the whole render would).
/// On an error `image` is unchanged.
pub fn apply(
    denoiser: &Denoiser,
    quality: Quality,
    image: &mut OutputImage,
    threads: u32,
) -> Result<Report, ApplyError> {
    let albedo = layer_rgb(&image.layers, "albedo").ok_or(ApplyError::NoGuide("albedo"))?;
    let normal = layer_rgb(&image.layers, "normal").ok_or(ApplyError::NoGuide("normal"))?;
    let prefilter = prefilter_for(quality, spp_of(image));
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
        if prefilter.is_some() {
            " (prefiltered)"
        } else {
            ""
        }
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
