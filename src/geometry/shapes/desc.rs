//! A `[[shapes]]` table as the file spells it: a plain serde struct
//! (docs/scene-format.md, "Shapes"), read and checked by each shape's
//! own `from_desc`.

use crate::params::value::{ScaleValue, exact_opt, exact_vec};
use serde::Deserialize;

/// `[[shapes]]`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(
    deny_unknown_fields,
    expecting = "a shape table [[shapes]] with a type"
)]
pub struct ShapeDesc {
    #[serde(rename = "type")]
    pub kind: Option<String>,
    pub name: Option<String>,
    pub material: Option<String>,
    // sphere
    #[serde(default, deserialize_with = "exact_opt")]
    pub center: Option<[f64; 3]>,
    pub radius: Option<f64>,
    // quad
    #[serde(default, deserialize_with = "exact_opt")]
    pub corner: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub edge_u: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub edge_v: Option<[f64; 3]>,
    // mesh
    pub file: Option<String>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub positions: Option<Vec<[f64; 3]>>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub indices: Option<Vec<[i64; 3]>>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub normals: Option<Vec<[f64; 3]>>,
    #[serde(default, deserialize_with = "exact_vec")]
    pub uvs: Option<Vec<[f64; 2]>>,
    // transform
    #[serde(default, deserialize_with = "exact_opt")]
    pub translate: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub rotate: Option<[f64; 3]>,
    pub scale: Option<ScaleValue>,
}
