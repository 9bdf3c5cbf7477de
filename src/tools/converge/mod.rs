//! The convergence tool (`dofray converge`): renders a scene with several
//! samplers at several sample counts, measures each image's error against a
//! reference, fits the error slopes in log-log and plots them.
//!
//! Error measures, over all pixels `p` and the three channels `c` (`N` =
//! 3·pixels), with `x` the render and `r` the reference:
//!
//! - `RMSE = √( Σ (x − r)² / N )` (radiance units);
//! - relative MSE `relMSE = Σ (x − r)² / (r² + ε) / N` with
//!   [`REL_MSE_EPSILON`] `ε = 10⁻²`, so that dark pixels do not dominate
//!   (the radiance scale of the scenes is ~1; ε matches a value of 0.1).
//!
//! The slope of each sampler is the least-squares fit of
//! `ln relMSE = slope · ln spp + b` over the measured sample counts: about
//! −1 for independent sampling (Monte Carlo), steeper for stratified and
//! low-discrepancy patterns where the integrand is smooth enough.
//!
//! A reference rendered by the tool uses seed `seed + REFERENCE_SEED_OFFSET`,
//! so that its samples are not the measured renders' samples (with the same
//! seed the first 256 samples of a Sobol reference would *be* the 256-spp
//! render, and its error would look too small).
//!
//! [`Plan`] (plan.rs) is the command itself: the flags validated once, then
//! the steps of a run over the loaded scene.

mod plan;

pub use plan::{ConvergeArgs, ConvergeError, Event, Plan, Request, run};

use crate::io::plot::{LogLogPlot, Series};
use crate::render::{self, RenderError, Rendered, Settings};
use crate::sampling::sampler::SamplerKind;
use crate::scene::Scene;
use glam::Vec3;

/// The ε of the relative MSE `(x − r)² / (r² + ε)`.
pub const REL_MSE_EPSILON: f64 = 1e-2;

/// Added to the seed of a reference the tool renders itself.
pub const REFERENCE_SEED_OFFSET: u64 = 0x5eed_0000_0000;

/// Default sample counts: 1, 2, 4, …, 256.
pub const DEFAULT_SPP: &[u32] = &[1, 2, 4, 8, 16, 32, 64, 128, 256];

/// Default samplers compared.
pub const DEFAULT_SAMPLERS: &[SamplerKind] = &[
    SamplerKind::Independent,
    SamplerKind::Stratified,
    SamplerKind::Sobol,
    SamplerKind::ZSobol,
];

/// Default sample count of a self-rendered reference.
pub const DEFAULT_REFERENCE_SPP: u32 = 4096;

/// The sampler a self-rendered reference uses (the one with the lowest
/// error per ray in our measurements).
pub const REFERENCE_SAMPLER: SamplerKind = SamplerKind::Sobol;

/// Error of one image against the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageError {
    /// Root mean square error over pixels and channels, radiance units.
    pub rmse: f64,
    /// Mean of `(x − r)² / (r² + ε)`, ε = [`REL_MSE_EPSILON`].
    pub rel_mse: f64,
    /// The relative MSE without the [`TRIM_FRACTION`] of pixels with the
    /// largest relative error (robust to the rare very bright paths,
    /// "fireflies", that a single image may or may not contain).
    pub rel_mse_trimmed: f64,
    /// The relative MSE of the 3×3-box-blurred render against the
    /// 3×3-box-blurred reference (borders clamped): low when the error is
    /// blue noise (neighbouring pixels' errors cancel), as for `zsobol`.
    pub rel_mse_blurred: f64,
}

/// Fraction of pixels (the worst ones) left out of
/// [`ImageError::rel_mse_trimmed`]: 0.1 %.
pub const TRIM_FRACTION: f64 = 1e-3;

/// A 3×3 box blur with clamped borders of a `width`-wide row-major image.
pub fn box_blur_3x3(img: &[Vec3], width: usize) -> Vec<Vec3> {
    let w = width.max(1);
    let h = img.len() / w;
    let mut out = vec![Vec3::ZERO; img.len()];
    for y in 0..h {
        for x in 0..w {
            let mut s = Vec3::ZERO;
            for dy in [-1i64, 0, 1] {
                for dx in [-1i64, 0, 1] {
                    let xx = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
                    let yy = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
                    let v = img[yy * w + xx];
                    s += if v.is_finite() { v } else { Vec3::ZERO };
                }
            }
            out[y * w + x] = s / 9.0;
        }
    }
    out
}

/// Mean of `(x − r)² / (r² + ε)` over pixels and channels.
fn rel_mse_of(image: &[Vec3], reference: &[Vec3]) -> f64 {
    let mut rel = 0.0f64;
    for (x, r) in image.iter().zip(reference) {
        for c in 0..3 {
            let (xv, rv) = (x[c] as f64, r[c] as f64);
            rel += (xv - rv) * (xv - rv) / (rv * rv + REL_MSE_EPSILON);
        }
    }
    rel / (3 * image.len().max(1)) as f64
}

/// An image and a reference of different sizes (or an empty image).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("image has {image} pixels, the reference {reference}")]
pub struct SizeMismatch {
    pub image: usize,
    pub reference: usize,
}

/// Compares an image with a reference of the same size (row-major pixels,
/// `width` wide). Non-finite render values count as an error of the
/// reference value.
pub fn image_error(
    image: &[Vec3],
    reference: &[Vec3],
    width: usize,
) -> Result<ImageError, SizeMismatch> {
    if image.len() != reference.len() || image.is_empty() {
        return Err(SizeMismatch {
            image: image.len(),
            reference: reference.len(),
        });
    }
    let mut se = 0.0f64;
    let mut per_pixel: Vec<f64> = Vec::with_capacity(image.len());
    for (x, r) in image.iter().zip(reference) {
        let mut rel = 0.0;
        for c in 0..3 {
            let rv = r[c] as f64;
            let xv = if x[c].is_finite() { x[c] as f64 } else { 0.0 };
            let d2 = (xv - rv) * (xv - rv);
            se += d2;
            rel += d2 / (rv * rv + REL_MSE_EPSILON);
        }
        per_pixel.push(rel / 3.0);
    }
    let n = image.len();
    let rel_mse = per_pixel.iter().sum::<f64>() / n as f64;
    per_pixel.sort_by(|a, b| a.total_cmp(b));
    let keep = n - ((n as f64 * TRIM_FRACTION).ceil() as usize).min(n - 1);
    Ok(ImageError {
        rmse: (se / (3 * n) as f64).sqrt(),
        rel_mse,
        rel_mse_trimmed: per_pixel[..keep].iter().sum::<f64>() / keep as f64,
        rel_mse_blurred: rel_mse_of(&box_blur_3x3(image, width), &box_blur_3x3(reference, width)),
    })
}

/// Least-squares line through `(ln x, ln y)`: returns `(slope, intercept)`,
/// or `None` with fewer than two usable (positive, finite) points or all
/// `x` equal.
pub fn fit_log_log(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|&(x, y)| (x.ln(), y.ln()))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// One measured render.
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    pub sampler: SamplerKind,
    pub spp: u32,
    pub error: ImageError,
    /// Render wall-clock seconds.
    pub seconds: f64,
    /// Rays traced (camera, bounce and shadow).
    pub rays: u64,
}

/// What to measure.
#[derive(Clone, Debug)]
pub struct ConvergeConfig {
    pub samplers: Vec<SamplerKind>,
    pub spps: Vec<u32>,
    /// Independent renders per combination (seeds `seed, seed+1, …`); the
    /// reported errors are the means over the runs (RMSE: root of the mean
    /// MSE), time and rays the means per run. 1 = a single render.
    pub runs: u32,
}

/// Renders the reference: [`REFERENCE_SAMPLER`] at `spp`, seed offset by
/// [`REFERENCE_SEED_OFFSET`].
pub fn render_reference(
    scene: &Scene,
    settings: &Settings,
    spp: u32,
) -> Result<Rendered, RenderError> {
    let mut s = settings.clone();
    s.sampler = REFERENCE_SAMPLER;
    s.spp = spp.max(1);
    s.seed = settings.seed.wrapping_add(REFERENCE_SEED_OFFSET);
    render::render(scene, &s, None)
}

/// Renders every (sampler, spp) combination of `cfg` with `settings`
/// otherwise unchanged and measures it against `reference`. `on_done` is
/// called after each render (for progress lines).
pub fn measure(
    scene: &Scene,
    settings: &Settings,
    reference: &[Vec3],
    cfg: &ConvergeConfig,
    on_done: &mut dyn FnMut(&Measurement),
) -> Result<Vec<Measurement>, ConvergeError> {
    let mut out = Vec::new();
    for &sampler in &cfg.samplers {
        for &spp in &cfg.spps {
            let runs = cfg.runs.max(1);
            let (mut mse, mut rel, mut trim, mut blur, mut secs, mut rays) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0u64);
            for k in 0..runs {
                let mut s = settings.clone();
                s.sampler = sampler;
                s.spp = spp.max(1);
                s.seed = settings.seed.wrapping_add(k as u64);
                let r = render::render(scene, &s, None)?;
                let e = image_error(&r.pixels, reference, r.width as usize)?;
                mse += e.rmse * e.rmse;
                rel += e.rel_mse;
                trim += e.rel_mse_trimmed;
                blur += e.rel_mse_blurred;
                secs += r.stats.seconds;
                rays += r.stats.rays;
            }
            let n = runs as f64;
            let m = Measurement {
                sampler,
                spp: spp.max(1),
                error: ImageError {
                    rmse: (mse / n).sqrt(),
                    rel_mse: rel / n,
                    rel_mse_trimmed: trim / n,
                    rel_mse_blurred: blur / n,
                },
                seconds: secs / n,
                rays: rays / runs as u64,
            };
            on_done(&m);
            out.push(m);
        }
    }
    Ok(out)
}

/// Which error the plot shows and a slope is fitted to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// [`ImageError::rel_mse`].
    RelMse,
    /// [`ImageError::rel_mse_trimmed`].
    RelMseTrimmed,
    /// [`ImageError::rmse`].
    Rmse,
}

impl Metric {
    pub fn of(self, e: &ImageError) -> f64 {
        match self {
            Metric::RelMse => e.rel_mse,
            Metric::RelMseTrimmed => e.rel_mse_trimmed,
            Metric::Rmse => e.rmse,
        }
    }

    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::RelMse => "relmse",
            Metric::RelMseTrimmed => "trimmed",
            Metric::Rmse => "rmse",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        [Metric::RelMse, Metric::RelMseTrimmed, Metric::Rmse]
            .into_iter()
            .find(|m| m.name() == s)
    }

    /// Axis label.
    pub fn label(self) -> &'static str {
        match self {
            Metric::RelMse => "relative MSE",
            Metric::RelMseTrimmed => "relative MSE (worst 0.1% pixels left out)",
            Metric::Rmse => "RMSE",
        }
    }
}

/// The fitted log-log slope `(slope, intercept)` of one sampler's
/// `metric` against spp.
pub fn sampler_fit(ms: &[Measurement], sampler: SamplerKind, metric: Metric) -> Option<(f64, f64)> {
    let p: Vec<(f64, f64)> = ms
        .iter()
        .filter(|m| m.sampler == sampler)
        .map(|m| (m.spp as f64, metric.of(&m.error)))
        .collect();
    fit_log_log(&p)
}

/// The samplers of `ms`, in first-seen order.
fn samplers_of(ms: &[Measurement]) -> Vec<SamplerKind> {
    let mut v: Vec<SamplerKind> = Vec::new();
    for m in ms {
        if !v.contains(&m.sampler) {
            v.push(m.sampler);
        }
    }
    v
}

/// A Markdown table of the measurements, then one of the fitted slopes
/// and of the relative MSE of each sampler relative to `independent` at
/// the same spp (when measured).
pub fn format_table(ms: &[Measurement]) -> String {
    let mut t = String::new();
    t.push_str("| sampler | spp | RMSE | relMSE | relMSE / independent | relMSE trimmed | trimmed / independent | relMSE 3x3 blur | blur / independent | seconds | rays |\n");
    t.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
    for m in ms {
        let base = ms
            .iter()
            .find(|b| b.sampler == SamplerKind::Independent && b.spp == m.spp)
            .map(|b| {
                (
                    format!("{:.3}", m.error.rel_mse / b.error.rel_mse),
                    format!("{:.3}", m.error.rel_mse_trimmed / b.error.rel_mse_trimmed),
                    format!("{:.3}", m.error.rel_mse_blurred / b.error.rel_mse_blurred),
                )
            })
            .unwrap_or_else(|| ("-".into(), "-".into(), "-".into()));
        t.push_str(&format!(
            "| {} | {} | {:.5} | {:.5} | {} | {:.5} | {} | {:.5} | {} | {:.2} | {} |\n",
            m.sampler.name(),
            m.spp,
            m.error.rmse,
            m.error.rel_mse,
            base.0,
            m.error.rel_mse_trimmed,
            base.1,
            m.error.rel_mse_blurred,
            base.2,
            m.seconds,
            m.rays
        ));
    }
    t.push_str("\n| sampler | relMSE slope | trimmed relMSE slope | RMSE slope |\n| --- | ---: | ---: | ---: |\n");
    for s in samplers_of(ms) {
        let slope = |m| {
            sampler_fit(ms, s, m)
                .map(|(k, _)| format!("{k:.3}"))
                .unwrap_or_else(|| "-".into())
        };
        t.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            s.name(),
            slope(Metric::RelMse),
            slope(Metric::RelMseTrimmed),
            slope(Metric::Rmse)
        ));
    }
    t
}

/// The log-log plot of `metric` against spp, one series per sampler
/// with its fitted slope in the legend.
pub fn make_plot(ms: &[Measurement], title: &str, metric: Metric) -> LogLogPlot {
    let series = samplers_of(ms)
        .into_iter()
        .map(|s| {
            let fit = sampler_fit(ms, s, metric);
            Series {
                label: match fit {
                    Some((k, _)) => format!("{}  (slope {k:.2})", s.name()),
                    None => s.name().to_string(),
                },
                points: ms
                    .iter()
                    .filter(|m| m.sampler == s)
                    .map(|m| (m.spp as f64, metric.of(&m.error)))
                    .collect(),
                fit,
            }
        })
        .collect();
    LogLogPlot {
        title: title.to_string(),
        x_label: "samples per pixel".into(),
        y_label: metric.label().into(),
        series,
        width: 900,
        height: 560,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_of_known_images() {
        let r = vec![Vec3::splat(1.0), Vec3::ZERO];
        let x = vec![Vec3::splat(2.0), Vec3::ZERO];
        let e = image_error(&x, &r, 2).unwrap();
        // Squared errors: 1,1,1 and 0,0,0 over 6 values.
        assert!((e.rmse - (0.5f64).sqrt()).abs() < 1e-12);
        assert!((e.rel_mse - 3.0 / (1.0 + REL_MSE_EPSILON) / 6.0).abs() < 1e-12);
        assert_eq!(image_error(&x, &r[..1], 1).ok(), None);
        // Blurred: both pixels average to the same value: (2,2,2)/... vs
        // (1,1,1)/...; a 2x1 image blurs each pixel to the mean of 9 taps.
        let b = box_blur_3x3(&[Vec3::ONE, Vec3::ZERO], 2);
        assert!((b[0].x - 6.0 / 9.0).abs() < 1e-6 && (b[1].x - 3.0 / 9.0).abs() < 1e-6);
    }

    #[test]
    fn slope_fit_recovers_power_law() {
        let p: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x: &f64| (x, 3.0 * x.powf(-1.5)))
            .collect();
        let (k, b) = fit_log_log(&p).unwrap();
        assert!((k + 1.5).abs() < 1e-12 && (b - 3f64.ln()).abs() < 1e-12);
        assert_eq!(fit_log_log(&p[..1]), None);
    }
}
