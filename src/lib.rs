//! dofray: a physically based ray tracer built around the camera: depth of
//! field that is correct, controllable and fast.
//!
//! See ARCHITECTURE.md for the module map and the data flow from a scene
//! file to pixels.
#![forbid(unsafe_code)]

pub mod bvh;
pub mod geometry;
pub mod image_io;
pub mod mesh;
pub mod primitives;
pub mod sampler;
pub mod converge;
pub mod plot;
pub mod camera;
pub mod distribution;
pub mod film;
pub mod integrator;
pub mod lens;
pub mod light;
pub mod material;
pub mod render;
pub mod scene;
pub mod texture;
pub mod warp;
pub mod scene_file;
pub mod scene_build;
