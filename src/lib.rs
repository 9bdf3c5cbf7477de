//! dofray: a physically based ray tracer built around the camera: depth of
//! field that is correct, controllable and fast.
//!
//! See ARCHITECTURE.md for the module map and the data flow from a scene
//! file to pixels.
#![forbid(unsafe_code)]

pub mod aov;
pub mod bvh;
pub mod camera;
pub mod converge;
pub mod distribution;
pub mod film;
pub mod geometry;
pub mod image_io;
pub mod integrator;
pub mod lens;
pub mod light;
pub mod material;
pub mod mesh;
pub mod optics;
pub mod plot;
pub mod primitives;
pub mod render;
pub mod sampler;
pub mod scene;
pub mod scene_build;
pub mod scene_file;
pub mod texture;
pub mod warp;
