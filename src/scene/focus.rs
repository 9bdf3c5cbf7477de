//! `focus_on`: which shapes a name means and the focus distance it gives,
//! one resolution for every place that takes a name (`[camera.lens]
//! focus_on`, `--focus-on`, `[[animation.keys]] focus_on`, the dolly
//! zoom's `subject`). A name matches a shape's own name, the `[[shapes]]`
//! name of the file it was imported from (all its parts), and an imported
//! glTF part's node and mesh names as the file spells them
//! ([`ShapeInfo::aliases`]).

use super::ShapeInfo;
pub use crate::camera::focus::{FocusPoint, FocusTarget, target_of};
use crate::params::did_you_mean;
use glam::Vec3;

/// Whether `name` refers to `s`.
fn refers_to(s: &ShapeInfo, name: &str) -> bool {
    s.name.as_deref() == Some(name)
        || s.group.as_deref() == Some(name)
        || s.aliases.iter().any(|a| a == name)
}

/// How many names an error lists before it says how many more there are.
const LISTED_NAMES: usize = 24;

/// The indices of the shapes `name` refers to; an error says that none
/// is, with the nearest known name ("did you mean") and the names known.
pub fn shapes_named(shapes: &[ShapeInfo], name: &str) -> Result<Vec<usize>, String> {
    let ids: Vec<usize> = (0..shapes.len())
        .filter(|&i| refers_to(&shapes[i], name))
        .collect();
    if !ids.is_empty() {
        return Ok(ids);
    }
    let mut names: Vec<&str> = Vec::new();
    for s in shapes {
        let own = s.name.iter().chain(&s.group).chain(&s.aliases);
        for n in own {
            if !names.contains(&n.as_str()) {
                names.push(n);
            }
        }
    }
    let listed = match names.len() {
        0 => "none".to_string(),
        n if n > LISTED_NAMES => format!(
            "{} and {} more",
            names[..LISTED_NAMES].join(", "),
            n - LISTED_NAMES
        ),
        _ => names.join(", "),
    };
    Err(format!(
        "no shape is named '{name}'{} (named shapes: {listed})",
        did_you_mean(name, names.iter().copied())
    ))
}

/// The focus distance of `target`, world units along the view axis: the
/// nearest depth of the shapes it names (`depths[i].0`, each shape's
/// view-axis depth range), or the depth of their origin (`depth_of`, the
/// camera's view-axis depth of a world point; several shapes: the nearest
/// origin). An error when it names no shape or lies behind the lens.
pub fn focus_depth(
    shapes: &[ShapeInfo],
    depths: &[(f32, f32)],
    depth_of: &dyn Fn(Vec3) -> f32,
    target: &FocusTarget,
) -> Result<f32, String> {
    let ids = shapes_named(shapes, &target.name)?;
    let near = ids
        .iter()
        .map(|&i| match target.point {
            FocusPoint::Nearest => depths[i].0,
            FocusPoint::Origin => depth_of(shapes[i].origin),
        })
        .fold(f32::INFINITY, f32::min);
    if near.is_finite() && near > 0.0 {
        return Ok(near);
    }
    let name = &target.name;
    Err(match target.point {
        FocusPoint::Nearest => format!(
            "shape '{name}' reaches behind the lens (nearest depth {near}); cannot focus on it"
        ),
        FocusPoint::Origin => format!(
            "the origin of shape '{name}' is behind the lens (depth {near}); cannot focus on it"
        ),
    })
}

/// The view-axis depth range covering every shape `name` refers to
/// (`depths[i]` each shape's): the dolly zoom's subject.
pub fn depth_range_of(
    shapes: &[ShapeInfo],
    depths: &[(f32, f32)],
    name: &str,
) -> Result<(f32, f32), String> {
    let ids = shapes_named(shapes, name)?;
    Ok(ids
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &i| {
            (a.min(depths[i].0), b.max(depths[i].1))
        }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(name: Option<&str>, group: Option<&str>, aliases: &[&str], z: f32) -> ShapeInfo {
        ShapeInfo {
            name: name.map(str::to_string),
            group: group.map(str::to_string),
            aliases: aliases.iter().map(|a| a.to_string()).collect(),
            origin: Vec3::new(0.0, 0.0, z),
            material: 0,
        }
    }

    fn shapes() -> Vec<ShapeInfo> {
        vec![
            shape(Some("ball"), None, &[], 4.0),
            shape(Some("Suzanne"), Some("still"), &["Suzanne.mesh"], 6.0),
            shape(Some("Text"), Some("still"), &["RedPlastic"], 8.0),
            shape(Some("Text#2"), Some("still"), &["RedPlastic"], 9.0),
        ]
    }

    #[test]
    fn a_name_finds_shapes_by_name_group_node_and_mesh() {
        let s = shapes();
        assert_eq!(shapes_named(&s, "ball").unwrap(), vec![0]);
        assert_eq!(shapes_named(&s, "still").unwrap(), vec![1, 2, 3]);
        assert_eq!(shapes_named(&s, "Suzanne.mesh").unwrap(), vec![1]);
        assert_eq!(shapes_named(&s, "RedPlastic").unwrap(), vec![2, 3]);
        let e = shapes_named(&s, "RedPlastik").unwrap_err();
        assert!(e.contains("did you mean 'RedPlastic'"), "{e}");
        assert!(e.contains("named shapes: ball, Suzanne, still"), "{e}");
        let e = shapes_named(&[], "x").unwrap_err();
        assert!(e.ends_with("(named shapes: none)"), "{e}");
    }

    #[test]
    fn the_focus_is_the_nearest_point_or_the_nearest_origin() {
        let s = shapes();
        // Depth ranges: each shape 1 unit in front of its origin.
        let depths: Vec<(f32, f32)> = s
            .iter()
            .map(|s| (s.origin.z - 1.0, s.origin.z + 1.0))
            .collect();
        let depth_of = |p: Vec3| p.z;
        let t = |name: &str, point| FocusTarget {
            name: name.into(),
            point,
        };
        let f = |target| focus_depth(&s, &depths, &depth_of, &target).unwrap();
        assert_eq!(f(t("RedPlastic", FocusPoint::Nearest)), 7.0);
        assert_eq!(f(t("RedPlastic", FocusPoint::Origin)), 8.0);
        assert_eq!(f(t("still", FocusPoint::Origin)), 6.0);
        assert_eq!(depth_range_of(&s, &depths, "still").unwrap(), (5.0, 10.0));
        let behind = |p: Vec3| -p.z;
        let e = focus_depth(&s, &depths, &behind, &t("ball", FocusPoint::Origin)).unwrap_err();
        assert!(e.contains("behind the lens"), "{e}");
    }

    #[test]
    fn point_names_round_trip() {
        for n in FocusPoint::NAMES {
            assert_eq!(FocusPoint::from_name(n).unwrap().name(), n);
        }
        assert_eq!(FocusPoint::from_name("centre"), None);
    }
}
