//! How a denoised image is laid out in the outputs, one policy for
//! `render --denoise`, `merge --denoise` and the viewer's `P`: the beauty
//! is the denoised one, the beauty as rendered (the unbiased image) is
//! kept as the layer [`NOISY_LAYER`], and [`DENOISER_KEY`] /
//! [`DENOISE_SECONDS_KEY`] say what was done.

use super::image::{Layer, OutputImage};
use glam::Vec3;

/// Metadata key naming the denoiser, its version, quality and guides (or
/// `not applied: …` on the noisy image written before denoising).
pub const DENOISER_KEY: &str = "dofray:denoiser";
/// Metadata key of the seconds the library took.
pub const DENOISE_SECONDS_KEY: &str = "dofray:denoise_seconds";
/// The layer holding the beauty as rendered.
pub const NOISY_LAYER: &str = "noisy";

/// `image`'s beauty replaced by `denoised` (same size, linear RGB): the
/// noisy beauty becomes the layer [`NOISY_LAYER`] (replacing one), and
/// `what` and `seconds` go into the metadata.
pub fn lay_out(image: &mut OutputImage, denoised: Vec<Vec3>, what: &str, seconds: f64) {
    let noisy = std::mem::replace(&mut image.rgb.pixels, denoised);
    image.layers.retain(|l| l.name != NOISY_LAYER);
    image.layers.push(Layer {
        name: NOISY_LAYER.into(),
        channels: ["R", "G", "B"].map(String::from).to_vec(),
        data: noisy.iter().flat_map(|c| c.to_array()).collect(),
    });
    image
        .metadata
        .retain(|(k, _)| k != DENOISER_KEY && k != DENOISE_SECONDS_KEY);
    image.metadata.push((DENOISER_KEY.into(), what.to_string()));
    image
        .metadata
        .push((DENOISE_SECONDS_KEY.into(), format!("{seconds:.3}")));
}

/// A layer's pixels as RGB triples; `None` without a three-channel layer
/// `name` among `layers`.
pub fn layer_rgb(layers: &[Layer], name: &str) -> Option<Vec<Vec3>> {
    let l = layers.iter().find(|l| l.name == name)?;
    (l.channels.len() == 3).then(|| {
        l.data
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect()
    })
}
