//! Piecewise-constant distributions for importance sampling: 1D (light
//! selection by power) and 2D (environment maps, aperture images).
//!
//! Sampling is by inverting the CDF, so it is a monotone map of the input
//! and keeps its stratification.

use crate::sampling::sampler::ONE_MINUS_EPS;
use glam::Vec2;

/// A piecewise-constant density on [0,1) with `n` equal-width bins.
///
/// Only the CDF is stored (4 bytes per bin: a mesh's per-triangle area
/// distribution is one of these).
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    /// `cdf[0] = 0`, `cdf[n] = 1`; `n ≥ 1`.
    cdf: Vec<f32>,
    /// Integral of the weights over [0,1) (`Σ w / n`).
    pub integral: f32,
}

impl Distribution1D {
    /// From non-negative weights (negative or non-finite values count as
    /// zero). All-zero weights give the uniform distribution.
    pub fn new(func: &[f32]) -> Self {
        let n = func.len().max(1);
        let func: Vec<f32> = if func.is_empty() {
            vec![1.0]
        } else {
            func.iter()
                .map(|&f| if f.is_finite() && f > 0.0 { f } else { 0.0 })
                .collect()
        };
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0f64);
        let mut acc = 0.0f64;
        for &f in &func {
            acc += f as f64 / n as f64;
            cdf.push(acc);
        }
        let integral = acc;
        let cdf: Vec<f32> = if integral > 0.0 {
            cdf.iter().map(|c| (c / integral) as f32).collect()
        } else {
            uniform_cdf(n)
        };
        Self {
            cdf,
            integral: integral as f32,
        }
    }

    /// From running sums `s_k = w_0 + … + w_k` of non-negative weights
    /// (`f64`, e.g. triangle areas in world units²): `cdf[k+1] = (s_k /
    /// s_last)` rounded to `f32` once, so the sums of many small weights
    /// keep their precision. `integral = s_last / n`. Empty or all-zero
    /// sums give the uniform distribution (one bin when empty).
    pub fn from_running_sums(sums: &[f64]) -> Self {
        let n = sums.len().max(1);
        let total = sums.last().copied().unwrap_or(0.0);
        let cdf: Vec<f32> = if total > 0.0 {
            std::iter::once(0.0)
                .chain(sums.iter().map(|&s| (s / total) as f32))
                .collect()
        } else {
            uniform_cdf(n)
        };
        Self {
            cdf,
            integral: (total / n as f64) as f32,
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    /// Never true: every distribution has at least one bin.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Heap bytes held (for memory statistics).
    pub fn heap_bytes(&self) -> usize {
        self.cdf.capacity() * std::mem::size_of::<f32>()
    }

    /// Probability of bin `i` (discrete sampling).
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// Picks a bin: returns `(bin, pmf, u remapped to [0,1) within the bin)`.
    #[inline]
    pub fn sample_discrete(&self, u: f32) -> (usize, f32, f32) {
        let i = self.find(u);
        let p = self.pmf(i);
        let rest = if p > 0.0 {
            ((u - self.cdf[i]) / p).clamp(0.0, ONE_MINUS_EPS)
        } else {
            0.0
        };
        (i, p, rest)
    }

    /// A continuous sample in [0,1): returns `(x, density at x, bin)`.
    #[inline]
    pub fn sample_continuous(&self, u: f32) -> (f32, f32, usize) {
        let (i, p, rest) = self.sample_discrete(u);
        let n = self.len() as f32;
        let x = ((i as f32 + rest) / n).min(ONE_MINUS_EPS);
        (x, p * n, i)
    }

    /// Density of the continuous distribution at `x` ∈ [0,1).
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        self.pmf(i) * n as f32
    }

    /// The bin whose CDF interval contains `u` (never a zero-width bin).
    fn find(&self, u: f32) -> usize {
        // Largest i with cdf[i] <= u, skipping zero-probability bins.
        let n = self.len();
        let mut lo = 0usize;
        let mut hi = n;
        while lo + 1 < hi {
            let mid = (lo + hi) / 2;
            if self.cdf[mid] <= u {
                lo = mid
            } else {
                hi = mid
            }
        }
        let mut i = lo;
        while i + 1 < n && self.pmf(i) == 0.0 {
            i += 1;
        }
        while i > 0 && self.pmf(i) == 0.0 {
            i -= 1;
        }
        i
    }
}

/// `k/n` for `k = 0..=n`.
fn uniform_cdf(n: usize) -> Vec<f32> {
    (0..=n).map(|i| i as f32 / n as f32).collect()
}

/// A piecewise-constant density on [0,1)² over a `width × height` grid
/// (row 0 at v = 0): marginal over rows, conditional within each row.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// `func` has `width·height` values, row-major, row 0 first.
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        let conditional: Vec<Distribution1D> = (0..height)
            .map(|r| Distribution1D::new(&func[r * width..(r + 1) * width]))
            .collect();
        let marginal_func: Vec<f32> = conditional.iter().map(|c| c.integral).collect();
        Self {
            marginal: Distribution1D::new(&marginal_func),
            conditional,
        }
    }

    /// A sample `(x, y)` ∈ [0,1)² and its density.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (y, pdf_y, row) = self.marginal.sample_continuous(u.y);
        let (x, pdf_x, _) = self.conditional[row].sample_continuous(u.x);
        (Vec2::new(x, y), pdf_x * pdf_y)
    }

    /// Density at `p` ∈ [0,1)².
    pub fn pdf(&self, p: Vec2) -> f32 {
        let h = self.conditional.len();
        let row = ((p.y * h as f32) as usize).min(h - 1);
        self.marginal.pdf(p.y) * self.conditional[row].pdf(p.x)
    }

    /// Integral of the function over [0,1)².
    pub fn integral(&self) -> f32 {
        self.marginal.integral
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_pmf_matches_weights() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert!((d.pmf(0) - 0.25).abs() < 1e-6);
        assert_eq!(d.pmf(1), 0.0);
        assert!((d.pmf(2) - 0.75).abs() < 1e-6);
        let mut counts = [0; 3];
        for i in 0..1000 {
            let (b, _, rest) = d.sample_discrete((i as f32 + 0.5) / 1000.0);
            assert!((0.0..1.0).contains(&rest));
            counts[b] += 1;
        }
        assert_eq!(counts, [250, 0, 750]);
    }

    #[test]
    fn running_sums_keep_f64_precision_and_remap_u() {
        // Areas 1 and 3: the second bin holds [0.25, 1).
        let d = Distribution1D::from_running_sums(&[1.0, 4.0]);
        assert_eq!(d.len(), 2);
        assert_eq!((d.pmf(0), d.pmf(1)), (0.25, 0.75));
        assert_eq!(d.integral, 2.0);
        let (i, _, rest) = d.sample_discrete(0.625);
        assert_eq!((i, rest), (1, 0.5));
        // A zero-area part in front is never picked.
        let d = Distribution1D::from_running_sums(&[0.0, 2.0]);
        assert_eq!(d.sample_discrete(0.0).0, 1);
        // No weight at all: uniform.
        assert_eq!(Distribution1D::from_running_sums(&[0.0, 0.0]).pmf(1), 0.5);
    }

    #[test]
    fn continuous_pdf_integrates_to_one_and_matches() {
        let d = Distribution1D::new(&[0.5, 2.0, 1.0, 0.0]);
        let n = 4000;
        let mut integral = 0.0;
        for i in 0..n {
            integral += d.pdf((i as f32 + 0.5) / n as f32) / n as f32;
        }
        assert!((integral - 1.0).abs() < 1e-4);
        for i in 0..100 {
            let u = (i as f32 + 0.5) / 100.0;
            let (x, pdf, _) = d.sample_continuous(u);
            assert!((d.pdf(x) - pdf).abs() < 1e-4);
            assert!(x < 0.75, "zero bin never sampled");
        }
    }

    #[test]
    fn two_d_density_is_consistent() {
        let f = [1.0, 2.0, 0.0, 4.0, 1.0, 1.0];
        let d = Distribution2D::new(&f, 3, 2);
        for i in 0..20 {
            for j in 0..20 {
                let u = Vec2::new((i as f32 + 0.5) / 20.0, (j as f32 + 0.5) / 20.0);
                let (p, pdf) = d.sample(u);
                assert!((d.pdf(p) - pdf).abs() < 1e-4 * pdf.max(1.0));
                assert!(pdf > 0.0);
            }
        }
        // Density equals f / integral.
        let integral = f.iter().sum::<f32>() / 6.0;
        assert!((d.pdf(Vec2::new(0.9, 0.9)) - 1.0 / integral).abs() < 1e-5);
    }
}
