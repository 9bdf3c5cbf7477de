//! Files in and out: images (PNG, EXR, PFM) with atomic writes, and plots.

pub mod image;
pub mod plot;
