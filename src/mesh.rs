//! Triangle meshes and their loaders: Wavefront OBJ (via `tobj`) and PLY
//! (ASCII and binary little-endian).
//!
//! A [`Mesh`] is in object space; the scene builder places it with a
//! [`crate::geometry::Transform`].

use glam::{Vec2, Vec3};
use std::path::{Path, PathBuf};

/// An indexed triangle mesh in object space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, object units.
    pub positions: Vec<Vec3>,
    /// Per-vertex unit normals: empty, or one per position.
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates: empty, or one per position.
    pub uvs: Vec<Vec2>,
    /// Triangles as vertex indices, counter-clockwise seen from the front.
    pub indices: Vec<[u32; 3]>,
}

/// Why a mesh file could not be loaded. Always names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("cannot read mesh file '{path}': {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("mesh file '{path}' is malformed: {message}")]
    Malformed { path: PathBuf, message: String },
    #[error("mesh file '{path}' has unsupported format (expected .obj or .ply)")]
    UnsupportedFormat { path: PathBuf },
}

/// Loads a mesh, choosing the format from the file extension
/// (`.obj`, `.ply`, case-insensitive).
pub fn load_mesh(path: &Path) -> Result<Mesh, MeshError> {
    let _ = path;
    todo!("mesh loading")
}
