//! Where the numbers come from: sample streams (and the Sobol generators
//! behind them), warps from the unit square, discrete distributions, and
//! pixel filters.

pub mod distribution;
pub mod filter;
pub mod sampler;
pub mod sobol;
pub mod warp;
