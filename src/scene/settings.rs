//! The render settings a scene file gives (`[film]` and `[render]`): the
//! image size, samples, sampler, depth, AOVs, adaptive sampling, lens
//! light sampling, crop and post-processing. Plain values, validated by
//! the scene builder (`scene/build/settings.rs`) and read by the
//! renderer, which re-exports them (`crate::render::Settings`).

use crate::io::image::tonemap::View;
use crate::io::image::window::Window;
use crate::sampling::filter::Filter;
use crate::sampling::sampler::SamplerKind;

/// Render settings (`[film]` and `[render]` of the scene file).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    pub filter: Filter,
    /// Camera rays per pixel (without adaptive sampling; with it, the
    /// builder sets this to `adaptive.max_spp`).
    pub spp: u32,
    /// Maximum path segments (Mitsuba convention; negative = unlimited).
    pub max_depth: i32,
    pub seed: u64,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// `[render] sampler`, default `sobol` (the lowest error per sample on
    /// the shipped scenes, and per CPU second on the depth-of-field ones:
    /// docs/sampling.md, "The default sampler"); the image-plane model
    /// chooses its own (`stratified`, or `uniform` without jitter).
    pub sampler: SamplerKind,
    /// AOV layers to produce, in output order (`[film] aovs`, `--aov`).
    pub aovs: Vec<Aov>,
    /// Adaptive sampling (`[render] adaptive`); `None` = `spp` everywhere.
    pub adaptive: Option<Adaptive>,
    /// Lens light sampling (`[render] lens_light_sampling`, default
    /// `"auto"`): each camera sample of a thin lens also connects the lens
    /// to a point on an area light ([`crate::render::integrator::connect_lens`]),
    /// combined with lens sampling by multiple importance sampling; which
    /// lights it may pick is [`LensLightMode`]'s.
    pub lens_light_sampling: LensLightMode,
    /// How 8-bit outputs show the image (`[film] exposure_ev`, `tonemap`);
    /// not used by the render itself, nor by EXR and PFM outputs.
    pub view: View,
    /// The window of the full `width × height` image to render (`--crop`,
    /// `--tile`); `None` = all of it. Its pixels are bit-identical to the
    /// same pixels of the full render ([`crate::render::Progressive`]).
    pub crop: Option<Window>,
    /// Firefly control (`[render] clamp_indirect`, `--clamp-indirect`),
    /// W·m⁻²·sr⁻¹, finite and > 0; `None` (the default) = off. Each
    /// camera sample's indirect radiance (its paths of 3 or more
    /// segments: light that reached the first surface by way of another,
    /// a mirror included) is scaled so that its largest channel is at
    /// most this, keeping its hue ([`crate::render::integrator::trace`]). Biased.
    pub clamp_indirect: Option<f32>,
    /// Path regularisation (`[render] filter_glossy`, `--filter-glossy`):
    /// after a non-delta bounce, every later BSDF is widened to at least
    /// this perceptual roughness, in [0, 1]
    /// ([`crate::shading::material::Bsdf::regularize`]); `None` (the
    /// default) = off. Biased.
    pub filter_glossy: Option<f32>,
    /// Denoise the finished image at this quality (`[render] denoise`,
    /// `--denoise`); `None` = not (default). The render itself is the same
    /// either way; the `albedo` and `normal` AOVs it needs are in `aovs`.
    pub denoise: Option<crate::denoise::Quality>,
}

/// Which area lights lens light sampling ([`crate::render::integrator::connect_lens`])
/// may pick (`[render] lens_light_sampling`, `--lens-light-sampling`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LensLightMode {
    /// `false`: none, lens sampling alone.
    Off,
    /// `true`: every area light in front of the camera.
    On,
    /// `"auto"` (the default): the lights whose bokeh it can clean, those
    /// whose image is small next to their blur
    /// ([`crate::scene::LensLight::gains`], decided once per light at
    /// scene build from the geometry, [`crate::camera::lens_auto::lens_footprint_ratio`]).
    Auto,
}

impl LensLightMode {
    /// The value as the scene file writes it: `false`, `true`, `auto`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Off => "false",
            Self::On => "true",
            Self::Auto => "auto",
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            width: crate::camera::FilmSize::DEFAULT.width,
            height: crate::camera::FilmSize::DEFAULT.height,
            filter: Filter::Box,
            spp: 16,
            max_depth: 8,
            seed: 0,
            threads: None,
            sampler: SamplerKind::Sobol,
            aovs: Vec::new(),
            adaptive: None,
            lens_light_sampling: LensLightMode::Auto,
            view: View::default(),
            crop: None,
            clamp_indirect: None,
            filter_glossy: None,
            denoise: None,
        }
    }
}

impl Settings {
    /// The most samples any pixel can take: `adaptive.max_spp` or `spp`.
    pub fn max_spp(&self) -> u32 {
        self.adaptive.map_or(self.spp, |a| a.max_spp)
    }

    /// The film's size, pixels.
    pub fn film_size(&self) -> crate::camera::FilmSize {
        crate::camera::FilmSize {
            width: self.width,
            height: self.height,
        }
    }

    /// The window the output covers: the crop, or the whole image.
    pub fn output_window(&self) -> Window {
        self.crop
            .unwrap_or_else(|| Window::full(self.width, self.height))
    }
}

/// Adaptive sampling (`[render] adaptive = { min_spp, max_spp, threshold,
/// confidence }`).
///
/// The image is rendered in rounds. The first gives every pixel `min_spp`
/// samples; each further round doubles the samples of every pixel still
/// active (`min_spp`, `2·min_spp`, `4·min_spp`, …, capped at `max_spp`;
/// sample indices continue, so the sampler's sequence stays valid, and with
/// a power-of-two `min_spp` every count is a power of two, as `sobol`
/// wants). After a round, with `n` samples of luminance
/// `Y = 0.2126 R + 0.7152 G + 0.0722 B`, running mean `μ` and unbiased
/// variance `s²` (Welford), a pixel's relative error at the confidence
/// level is
///
/// `e = z · sqrt(s² / n) / max(μ, ADAPTIVE_FLOOR)`,
///
/// with `z = Φ⁻¹((1 + confidence) / 2)` (1.96 for 0.95). A pixel stops
/// when `e` of every pixel of its 3×3 neighbourhood is below the
/// threshold, or at `max_spp`. Pooling over the neighbourhood keeps a pixel
/// whose first samples happened to miss a small bright feature (a bokeh
/// highlight its neighbours see) from stopping early with a biased value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// Samples of the first batch, and batch size (≥ 2; default 16).
    pub min_spp: u32,
    /// Upper limit of samples per pixel (≥ `min_spp`; default 256).
    pub max_spp: u32,
    /// Largest accepted relative error of the pixel mean (> 0; default
    /// 0.02).
    pub threshold: f32,
    /// Two-sided confidence level of the error bound, in (0, 1) (default
    /// 0.95).
    pub confidence: f32,
}

impl Default for Adaptive {
    fn default() -> Self {
        Self {
            min_spp: 16,
            max_spp: 256,
            threshold: 0.02,
            confidence: 0.95,
        }
    }
}

/// Smallest mean luminance the relative error is taken against, so that
/// black pixels do not chase a relative error they cannot reach (the
/// square of this is the ε of [`crate::render::relative_mse`]).
pub const ADAPTIVE_FLOOR: f64 = 0.1;

impl Adaptive {
    /// `z = Φ⁻¹((1 + confidence) / 2)`, the two-sided standard normal
    /// quantile of the confidence level.
    pub fn z(&self) -> f64 {
        normal_quantile(0.5 * (1.0 + self.confidence as f64))
    }

    /// The relative error of a pixel mean at the confidence level,
    /// `z · sqrt(s² / n) / max(μ, ADAPTIVE_FLOOR)`, for `n` samples of
    /// luminance mean `mean` and sum of squared deviations `m2`
    /// (`s² = m2 / (n − 1)`); infinite for `n < 2`.
    #[inline]
    pub fn rel_error(&self, z: f64, n: u32, mean: f64, m2: f64) -> f64 {
        if n < 2 {
            return f64::INFINITY;
        }
        let n = n as f64;
        let se = (m2.max(0.0) / (n - 1.0) / n).sqrt();
        z * se / mean.max(ADAPTIVE_FLOOR)
    }
}

/// The standard normal quantile `Φ⁻¹(p)`, `p` ∈ (0, 1) (Acklam's rational
/// approximation, relative error < 1.2·10⁻⁹).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p_low = 0.02425;
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -normal_quantile(1.0 - p)
    }
}

/// One AOV (`[film] aovs`, `--aov`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aov {
    /// Planar depth (view-axis z), world units; +∞ for a miss.
    Depth,
    /// Radial distance from the lens centre, world units; +∞ for a miss.
    Distance,
    /// Signed circle of confusion, pixels.
    Coc,
    /// All-in-focus (pinhole) RGB.
    Focus,
    /// Mean world-space shading normal of the first non-specular hits
    /// (denoiser guide).
    Normal,
    /// Mean reflectance of the first non-specular hits times the specular
    /// weights, linear RGB in [0, 1] (denoiser guide).
    Albedo,
    /// Camera samples per pixel.
    Spp,
}

impl Aov {
    /// All AOVs, in the order of [`Aov::NAMES`].
    pub const ALL: [Aov; 7] = [
        Aov::Depth,
        Aov::Distance,
        Aov::Coc,
        Aov::Focus,
        Aov::Normal,
        Aov::Albedo,
        Aov::Spp,
    ];

    /// All names, for error messages.
    pub const NAMES: &'static [&'static str] = &[
        "depth", "distance", "coc", "focus", "normal", "albedo", "spp",
    ];

    /// Scene-file / CLI name, also the EXR layer name.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Depth => "depth",
            Aov::Distance => "distance",
            Aov::Coc => "coc",
            Aov::Focus => "focus",
            Aov::Normal => "normal",
            Aov::Albedo => "albedo",
            Aov::Spp => "spp",
        }
    }

    /// Parses a scene-file / CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == s)
    }
}
