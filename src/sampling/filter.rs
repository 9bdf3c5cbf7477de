//! The film: pixel reconstruction filters and the per-pixel accumulation
//! of samples.
//!
//! Filtering uses filter importance sampling (as in pbrt-v4): each camera
//! sample's position inside the pixel's filter footprint is drawn from the
//! filter itself, and every sample has weight 1, so a pixel is the plain
//! mean of its samples. This keeps tiles independent (no splatting) and
//! the render deterministic.

use glam::Vec2;

/// The pixel reconstruction filter (`[film] filter`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Box of width 1 pixel: offsets uniform in [−½, ½)². The default.
    Box,
    /// Gaussian of standard deviation `sigma` pixels, truncated at
    /// `radius` pixels on each axis (separable). Built by
    /// [`Filter::gaussian`], which computes `erf_r`.
    Gaussian {
        sigma: f32,
        radius: f32,
        /// `erf(radius / (σ√2))`, the half-width of the erf range the
        /// truncated inverse CDF maps `u` onto ([`sample_truncated_gaussian`]);
        /// a per-filter constant, computed once (on the per-sample path it
        /// cost an f64 `exp` per pixel and pass).
        erf_r: f32,
    },
}

impl Filter {
    /// Default Gaussian: σ = 0.5 px, radius 1.5 px (3σ); `erf_r` =
    /// erf(3/√2) (checked against [`erf`] by a test).
    pub const GAUSSIAN_DEFAULT: Filter = Filter::Gaussian {
        sigma: 0.5,
        radius: 1.5,
        erf_r: 0.997_300_2,
    };

    /// The Gaussian of standard deviation `sigma` pixels truncated at
    /// `radius` pixels (both > 0).
    pub fn gaussian(sigma: f32, radius: f32) -> Filter {
        Filter::Gaussian {
            sigma,
            radius,
            erf_r: erf((radius / (sigma * std::f32::consts::SQRT_2)) as f64) as f32,
        }
    }

    /// The offset from the pixel centre, in pixels, for `u` ∈ [0,1)².
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec2 {
        match *self {
            Filter::Box => u - Vec2::splat(0.5),
            Filter::Gaussian {
                sigma,
                radius,
                erf_r,
            } => Vec2::new(
                sample_truncated_gaussian(u.x, sigma, radius, erf_r),
                sample_truncated_gaussian(u.y, sigma, radius, erf_r),
            ),
        }
    }

    /// Support radius in pixels (½ for the box).
    pub fn radius(&self) -> f32 {
        match *self {
            Filter::Box => 0.5,
            Filter::Gaussian { radius, .. } => radius,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Filter::Box => "box",
            Filter::Gaussian { .. } => "gaussian",
        }
    }
}

/// Inverse-CDF sample of a normal distribution N(0, σ²) truncated to
/// [−r, r]: `x = σ√2·erfinv(2·(Φ(−r) + u·(Φ(r) − Φ(−r))) − 1)`, which is
/// `σ√2·erfinv(a·(2u − 1))` with `erf_r = a = erf(r / (σ√2))` (the
/// filter's constant, [`Filter::gaussian`]).
///
/// Single precision on the per-sample path (Giles' f32 approximation,
/// [`erfinv_f32`]: offsets within 1e-5 px of the f64 inversion, tested);
/// the f64 [`erfinv`] with Newton steps cost about a sixth of the demo's
/// render time.
#[inline]
pub fn sample_truncated_gaussian(u: f32, sigma: f32, radius: f32, erf_r: f32) -> f32 {
    let a = erf_r;
    // erf range [-a, a] maps to [-r, r].
    let e = -a + 2.0 * a * u;
    let x = sigma * std::f32::consts::SQRT_2 * erfinv_f32(e);
    x.clamp(-radius, radius)
}

/// The inverse error function on (−1, 1) in single precision: Giles (2010),
/// "Approximating the erfinv function", relative error about 1e-7 in the
/// central branch used by pixel filters.
#[inline]
pub fn erfinv_f32(y: f32) -> f32 {
    let y = y.clamp(-1.0 + f32::EPSILON, 1.0 - f32::EPSILON);
    let w = -((1.0 - y) * (1.0 + y)).ln();
    let p = if w < 5.0 {
        let w = w - 2.5;
        let mut p = 2.810_226_4e-08f32;
        p = 3.432_739_4e-07 + p * w;
        p = -3.523_387_7e-06 + p * w;
        p = -4.391_506_5e-06 + p * w;
        p = 0.000_218_580_87 + p * w;
        p = -0.001_253_725 + p * w;
        p = -0.004_177_681_6 + p * w;
        p = 0.246_640_73 + p * w;
        1.501_409_4 + p * w
    } else {
        let w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_26f32;
        p = 0.000_100_950_56 + p * w;
        p = 0.001_349_343_2 + p * w;
        p = -0.003_673_428_4 + p * w;
        p = 0.005_739_507_7 + p * w;
        p = -0.007_622_461_3 + p * w;
        p = 0.009_438_870_5 + p * w;
        p = 1.001_674 + p * w;
        2.832_976_8 + p * w
    };
    p * y
}

/// The error function, |error| < 1.2e-7 (Numerical Recipes `erfc`
/// Chebyshev fit).
pub fn erf(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 { 1.0 - r } else { r - 1.0 }
}

/// The inverse error function on (−1, 1) in double precision: the f32
/// approximation [`erfinv_f32`] refined by two Newton steps on [`erf`]
/// (the reference the per-sample f32 path is tested against; accurate for
/// `|y| ≤ 1 − 1e-7`, beyond which the f32 start is clamped).
pub fn erfinv(y: f64) -> f64 {
    let y = y.clamp(-1.0 + 1e-15, 1.0 - 1e-15);
    let mut x = erfinv_f32(y as f32) as f64;
    for _ in 0..2 {
        let err = erf(x) - y;
        x -= err / (2.0 / std::f64::consts::PI.sqrt() * (-x * x).exp());
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_gaussian_offsets_match_the_f64_inversion() {
        for k in 0..=1000 {
            let u = (k as f32 / 1000.0).min(1.0 - f32::EPSILON);
            let (sigma, radius) = (0.5f32, 1.5f32);
            let a = erf((radius / (sigma * std::f32::consts::SQRT_2)) as f64);
            let e = -a + 2.0 * a * u as f64;
            let exact = (sigma as f64 * std::f64::consts::SQRT_2 * erfinv(e)) as f32;
            let fast = Filter::gaussian(sigma, radius).sample(Vec2::new(u, 0.5)).x;
            assert!(
                (fast - exact.clamp(-radius, radius)).abs() < 1e-5,
                "{u}: {fast} vs {exact}"
            );
        }
    }

    #[test]
    fn the_default_gaussian_is_the_built_one() {
        assert_eq!(Filter::GAUSSIAN_DEFAULT, Filter::gaussian(0.5, 1.5));
    }

    #[test]
    fn erfinv_inverts_erf() {
        for i in -99..100 {
            let y = i as f64 / 100.0;
            assert!((erf(erfinv(y)) - y).abs() < 1e-6, "{y}");
        }
        assert!((erf(1.0) - 0.842_700_79).abs() < 1e-6);
    }

    #[test]
    fn box_offsets_cover_the_pixel() {
        assert_eq!(Filter::Box.sample(Vec2::ZERO), Vec2::splat(-0.5));
        assert_eq!(Filter::Box.sample(Vec2::splat(0.5)), Vec2::ZERO);
    }

    #[test]
    fn gaussian_offsets_have_the_right_spread() {
        // Truncated at 3σ the variance is σ²·(1 − 2·3·φ(3)/(2Φ(3)−1)) ≈ 0.9733σ².
        let f = Filter::GAUSSIAN_DEFAULT;
        let n = 10_000;
        let mut var = 0.0f64;
        for i in 0..n {
            let u = (i as f32 + 0.5) / n as f32;
            let x = f.sample(Vec2::new(u, 0.5)).x as f64;
            assert!(x.abs() <= 1.5);
            var += x * x / n as f64;
        }
        assert!((var - 0.25 * 0.9733).abs() < 2e-3, "{var}");
        assert!(f.sample(Vec2::splat(0.5)).length() < 1e-6);
    }
}
