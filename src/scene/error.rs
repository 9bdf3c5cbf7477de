//! The error of building a scene: where in the file (line, column, key, or
//! the flag that gave the value) and what is wrong. Every such error is bad
//! input: the command line exits with code 2.

use std::fmt;
use std::path::PathBuf;

/// A number for an error message: plain in [1e-4, 1e9), else in
/// scientific notation (not 300 digits of 1e300).
pub(crate) fn show(v: f64) -> String {
    if v == 0.0 || (1e-4..1e9).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A scene error: where (file, line, column, key) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    /// The scene file (or `<demo>`).
    pub file: PathBuf,
    /// 1-based line and column, when known.
    pub position: Option<(usize, usize)>,
    /// The key path, e.g. `shapes[2].radius`, when known.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "key '{k}': ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for SceneError {}
