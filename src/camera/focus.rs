//! What a camera focuses on, as its keys ask: `focus_at` (the surface
//! seen through a film position) or `focus_on` (named shapes, their
//! nearest point or their origin). The lens models read these requests;
//! the scene resolves them once its primitives are built.

use crate::camera::desc::FocusOnDesc;
use crate::params::{KeyPath, did_you_mean};
use glam::Vec2;

/// Autofocus requests, resolved once the primitives are built.
pub(crate) enum FocusPlan {
    /// `focus_at`: the film position (continuous pixels of the rendered
    /// image: a pixel's centre, or a percentage of the image), and the key.
    At(Vec2, KeyPath),
    /// `focus_on`: the shapes and their point, and the key.
    On(FocusTarget, KeyPath),
}

/// Which point of the named shapes the focus is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FocusPoint {
    /// The nearest point along the view axis (default).
    #[default]
    Nearest,
    /// The shape's origin ([`crate::scene::ShapeInfo::origin`]), as Blender's focus
    /// object focuses on its origin.
    Origin,
}

impl FocusPoint {
    /// The names of the scene file's `point` key, in order.
    pub const NAMES: [&'static str; 2] = ["nearest", "origin"];

    /// Its name in the scene file.
    pub fn name(self) -> &'static str {
        match self {
            FocusPoint::Nearest => "nearest",
            FocusPoint::Origin => "origin",
        }
    }

    /// The point of a scene-file name.
    pub fn from_name(name: &str) -> Option<FocusPoint> {
        match name {
            "nearest" => Some(FocusPoint::Nearest),
            "origin" => Some(FocusPoint::Origin),
            _ => None,
        }
    }
}

/// A validated `focus_on`: the name and the point.
#[derive(Clone, Debug, PartialEq)]
pub struct FocusTarget {
    pub name: String,
    pub point: FocusPoint,
}

/// A scene file's `focus_on` validated (its `point` a known name); the
/// error is the `point` key's.
pub fn target_of(d: &FocusOnDesc) -> Result<FocusTarget, String> {
    let point = match d.point() {
        None => FocusPoint::default(),
        Some(p) => FocusPoint::from_name(p).ok_or_else(|| {
            format!(
                "unknown value '{p}'{} (expected one of: {})",
                did_you_mean(p, FocusPoint::NAMES.iter().copied()),
                FocusPoint::NAMES.join(", ")
            )
        })?,
    };
    Ok(FocusTarget {
        name: d.name().to_string(),
        point,
    })
}
