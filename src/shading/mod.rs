//! What surfaces do with light: materials and their BSDFs, textures, and
//! light sources.

pub mod light;
pub mod material;
pub mod texture;
