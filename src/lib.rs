//! dofray: a physically based ray tracer built around the camera: depth of
//! field that is correct, controllable and fast.
//!
//! The folders are the architecture (ARCHITECTURE.md walks through them):
//! a scene file is parsed and built in [`scene`], the [`camera`] turns film
//! and lens samples into rays, [`geometry`] finds what they hit, [`shading`]
//! says how it scatters and emits, [`sampling`] supplies the numbers,
//! [`render`] runs the integrator over the image, [`io`] reads and writes
//! images, and [`tools`] holds the commands themselves (`render`, `check`,
//! `info`, `converge`, `view`, `merge`, `farm`) as library code that the
//! binary calls.
//!
//! # Example: load, refocus, render, write
//!
//! A scene is TOML text (the format: docs/scene-format.md). Loading it
//! lays [`Overrides`](scene::build::Overrides), the values of the
//! command-line flags, over the file's and builds the runtime
//! [`Scene`](scene::Scene) and render [`Settings`](render::Settings);
//! [`render::render`] gives linear RGB; [`io::image::write_output`] writes
//! it, atomically, in the format of the extension (`.png`, `.exr`, `.pfm`).
//! Here the built-in demo is rendered small and quickly, refocused from its
//! glass sphere (6 world units away) to the chrome sphere at 9 units, the way
//! `dofray render --demo --focus-distance 9` would:
//!
//! ```
//! use dofray::io::image::{OutputImage, RgbImage, write_output};
//! use dofray::render::output::render_metadata;
//! use dofray::scene::build::{Overrides, load_scene_str};
//! use std::path::Path;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let overrides = Overrides {
//!     width: Some(64),            // pixels
//!     height: Some(36),
//!     spp: Some(4),               // camera samples per pixel
//!     focus_distance: Some(9.0),  // world units, along the view axis
//!     ..Default::default()
//! };
//! // The scene's text, the name its errors give, the folder of its assets.
//! let loaded = load_scene_str(
//!     dofray::tools::DEMO_SCENE,
//!     Path::new("demo.toml"),
//!     Path::new("."),
//!     &overrides,
//! )?;
//! let lens = &loaded.description.camera.as_ref().unwrap().lens;
//! assert_eq!(lens.focus_distance, Some(9.0));
//!
//! let rendered = dofray::render::render(&loaded.scene, &loaded.settings, None)?;
//! assert_eq!((rendered.width, rendered.height), (64, 36));
//!
//! let image = OutputImage {
//!     // The lens, sampler and spp, as PNG text chunks / EXR attributes.
//!     metadata: render_metadata(&loaded.scene.camera, &loaded.settings, &rendered),
//!     rgb: RgbImage {
//!         width: rendered.width,
//!         height: rendered.height,
//!         pixels: rendered.pixels,
//!     },
//!     layers: rendered.layers,
//! };
//! let dir = std::env::temp_dir().join(format!("dofray-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let out = dir.join("refocused.png");
//! write_output(&out, &image)?;
//! assert_eq!(dofray::io::image::load_image(&out)?.width, 64);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```
//!
//! A scene file loads with [`scene::build::load_scene_file`] (assets
//! relative to its folder). [`tools::render::RenderJob`] does all of the
//! above as `dofray render` does (output checks, AOV sidecar, summary);
//! `examples/focus_pull.rs` renders a focus pull frame by frame.
// `unsafe` is denied everywhere but in `denoise::oidn`, the one module
// that talks to a native library (Open Image Denoise, loaded at run time).
#![deny(unsafe_code)]

pub mod camera;
pub mod denoise;
pub mod geometry;
pub mod import;
pub mod io;
pub mod params;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shading;
pub mod tools;
pub mod view;
