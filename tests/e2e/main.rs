//! The end-to-end tests: the real binary (and the library's public API)
//! driven through one harness, `tests/util/mod.rs`.
//!
//! They are one test crate, each file a module, so that `cargo test
//! --release` links one test binary instead of one per file: each binary
//! of the release profile is a thin-LTO link of the whole program (about
//! 30 s of CPU each on the 2-core CI machine). The viewer's test under
//! Xvfb (`tests/view_cli.rs`) stays a binary of its own: it drives a real
//! window with timed key presses, away from the other tests' renders.

#[path = "../util/mod.rs"]
mod util;

mod adaptive_error;
mod animation_cli;
mod camera_cli;
mod cli;
mod converge_cli;
mod denoise_cli;
mod docs;
mod farm_cli;
mod figures;
mod finish_cli;
mod fireflies_cli;
mod flags_cli;
mod focus_cli;
mod import_cli;
mod lens_auto_cli;
mod materials_cli;
mod outputs_cli;
mod physics;
mod realistic_lens_cli;
mod render_identity;
mod sampler_stats;
mod seed;
mod seed_cli;
