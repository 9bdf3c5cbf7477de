//! Lens prescriptions: the surfaces of a real lens, front (object side) to
//! back, read from our TOML format or from pbrt's `.dat` lens files, and
//! validated into a [`Prescription`].
//!
//! Conventions (both formats)
//! - Lengths in millimetres.
//! - `radius_mm`: signed radius of curvature; **positive when the centre of
//!   curvature lies behind the vertex (on the image side)**, i.e. a surface
//!   convex toward the object (the usual optics convention, and pbrt's).
//!   `0` or `inf` is a flat surface.
//! - `thickness_mm`: axial distance from this surface's vertex to the next
//!   one's. The last surface's thickness is ignored: the distance to the
//!   sensor is set by focusing.
//! - The medium *after* the surface (toward the image): `glass = "air"`, a
//!   catalogue name ([`super::glass::CATALOGUE`]), or `n_d` (index at
//!   587.56 nm) with optional `v_d` (Abbe number; without it that glass does
//!   not disperse).
//! - `semi_aperture_mm`: clear radius; rays farther from the axis at the
//!   surface are blocked.
//! - Exactly one surface has `stop = true`: the aperture stop, flat.

use super::glass::{self, Glass};
use serde::Deserialize;

/// One refracting surface (or the stop).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Signed radius of curvature, mm (positive: centre on the image side);
    /// `f64::INFINITY` for a flat surface.
    pub radius_mm: f64,
    /// Axial distance to the next surface, mm (≥ 0).
    pub thickness_mm: f64,
    /// The medium after this surface.
    pub glass: Glass,
    /// Clear radius, mm (> 0).
    pub semi_aperture_mm: f64,
}

impl Surface {
    /// Curvature `1/radius`, 1/mm (0 for flat).
    pub fn curvature(&self) -> f64 {
        if self.radius_mm.is_finite() {
            1.0 / self.radius_mm
        } else {
            0.0
        }
    }

    /// Sag at height `h` (mm): how far the surface lies behind its vertex
    /// plane (toward the image), `R − sign(R)·√(R² − h²)`; `None` where
    /// `h > |R|`.
    pub fn sag(&self, h: f64) -> Option<f64> {
        let r = self.radius_mm;
        if !r.is_finite() {
            return Some(0.0);
        }
        let d = r * r - h * h;
        (d >= 0.0).then(|| r - r.signum() * d.sqrt())
    }
}

/// A validated lens: surfaces front to back and the stop's index.
#[derive(Clone, Debug, PartialEq)]
pub struct Prescription {
    /// Display name.
    pub name: String,
    /// Where the data come from (patent, textbook), as the file says.
    pub source: String,
    /// Nominal focal length, mm, if the file gives it.
    pub nominal_focal_length_mm: Option<f64>,
    /// Nominal (maximum) f-number, if the file gives it.
    pub nominal_f_number: Option<f64>,
    /// Front (object side) to back.
    pub surfaces: Vec<Surface>,
    /// Index of the aperture stop in `surfaces`.
    pub stop: usize,
}

/// A bad prescription: the file, the surface (1-based, front to back) or
/// line, and what is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}: {place}{message}")]
pub struct PrescriptionError {
    pub file: String,
    /// `"surface 3: "`, `"line 7: "` or empty.
    pub place: String,
    pub message: String,
}

/// `name`, file, source: the lenses built into dofray.
pub const BUILT_IN: &[(&str, &str)] = &[
    (
        "double-gauss-50mm",
        include_str!("lenses/double-gauss-50mm.toml"),
    ),
    ("wide-28mm", include_str!("lenses/wide-28mm.toml")),
    (
        "telephoto-250mm",
        include_str!("lenses/telephoto-250mm.toml"),
    ),
    ("fisheye-10mm", include_str!("lenses/fisheye-10mm.toml")),
    ("achromat-100mm", include_str!("lenses/achromat-100mm.toml")),
];

/// A built-in prescription by name.
pub fn built_in(name: &str) -> Option<Prescription> {
    let (n, text) = BUILT_IN.iter().find(|(n, _)| *n == name)?;
    Some(parse_toml(text, &format!("<built-in lens {n}>")).expect("built-in lenses are valid"))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDesc {
    name: Option<String>,
    source: Option<String>,
    focal_length_mm: Option<f64>,
    f_number: Option<f64>,
    #[serde(default)]
    surface: Vec<SurfaceDesc>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SurfaceDesc {
    radius_mm: f64,
    thickness_mm: f64,
    glass: Option<String>,
    n_d: Option<f64>,
    v_d: Option<f64>,
    semi_aperture_mm: f64,
    #[serde(default)]
    stop: bool,
}

fn error(file: &str, place: String, message: impl Into<String>) -> PrescriptionError {
    PrescriptionError {
        file: file.into(),
        place,
        message: message.into(),
    }
}

fn surface_place(i: usize) -> String {
    format!("surface {}: ", i + 1)
}

/// Parses our TOML format (`[[surface]]` tables front to back; see the
/// module doc); `file` names it in errors.
pub fn parse_toml(text: &str, file: &str) -> Result<Prescription, PrescriptionError> {
    let d: FileDesc =
        toml::from_str(text).map_err(|e| error(file, String::new(), e.to_string().trim_end()))?;
    let mut surfaces = Vec::with_capacity(d.surface.len());
    let mut stops = Vec::new();
    for (i, s) in d.surface.iter().enumerate() {
        let place = || surface_place(i);
        let glass = match (&s.glass, s.n_d, s.v_d) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(error(file, place(), "give glass or n_d/v_d, not both"));
            }
            (Some(g), None, None) if g.eq_ignore_ascii_case("air") => Glass::AIR,
            (Some(g), None, None) => match glass::catalogue(g) {
                Some((n_d, v_d)) => Glass {
                    n_d,
                    v_d: Some(v_d),
                },
                None => {
                    let names: Vec<&str> = glass::CATALOGUE.iter().map(|g| g.0).collect();
                    return Err(error(
                        file,
                        place(),
                        format!(
                            "unknown glass '{g}' (known: air, {}; or give n_d and v_d)",
                            names.join(", ")
                        ),
                    ));
                }
            },
            (None, Some(n_d), v_d) => Glass { n_d, v_d },
            (None, None, Some(_)) => return Err(error(file, place(), "v_d without n_d")),
            (None, None, None) => {
                return Err(error(
                    file,
                    place(),
                    "missing the medium after the surface: glass = \"air\", a glass name, or n_d (and v_d)",
                ));
            }
        };
        if s.stop {
            stops.push(i);
        }
        surfaces.push(Surface {
            radius_mm: if s.radius_mm == 0.0 || s.radius_mm.is_infinite() {
                f64::INFINITY
            } else {
                s.radius_mm
            },
            thickness_mm: s.thickness_mm,
            glass,
            semi_aperture_mm: s.semi_aperture_mm,
        });
    }
    let header = Header {
        name: d.name.unwrap_or_else(|| file.to_string()),
        source: d.source.unwrap_or_default(),
        nominal_focal_length_mm: d.focal_length_mm,
        nominal_f_number: d.f_number,
    };
    let says = StopErrors {
        none: "no aperture stop (mark one surface with stop = true)",
        second: "a second aperture stop (only one surface may have stop = true)",
    };
    assemble(file, header, surfaces, &stops, says)
}

/// Parses a pbrt `.dat` lens file: one surface per line, front to back,
/// `radius thickness index aperture_diameter` (mm; radius 0 is the
/// aperture stop, index 0 or 1 is air, `#` starts a comment). No Abbe
/// numbers: the glasses do not disperse.
pub fn parse_dat(text: &str, file: &str) -> Result<Prescription, PrescriptionError> {
    let mut surfaces = Vec::new();
    let mut stops = Vec::new();
    let mut comments = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let (data, comment) = match line.find('#') {
            Some(i) => (&line[..i], Some(line[i + 1..].trim())),
            None => (line, None),
        };
        if let Some(c) = comment
            && surfaces.is_empty()
            && !c.is_empty()
        {
            comments.push(c.trim_matches(['"', '\t', ' ']).to_string());
        }
        let fields: Vec<&str> = data.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        let place = format!("line {}: ", ln + 1);
        if fields.len() != 4 {
            return Err(error(
                file,
                place,
                format!(
                    "expected 4 numbers (radius thickness index aperture_diameter), got {}",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0f64; 4];
        for (k, f) in fields.iter().enumerate() {
            v[k] = f
                .parse()
                .map_err(|_| error(file, place.clone(), format!("'{f}' is not a number")))?;
        }
        let [radius, thickness, index, diameter] = v;
        let is_stop = radius == 0.0;
        if is_stop {
            stops.push(surfaces.len());
        }
        let glass = if index == 0.0 || index == 1.0 {
            Glass::AIR
        } else {
            Glass {
                n_d: index,
                v_d: None,
            }
        };
        surfaces.push(Surface {
            radius_mm: if is_stop { f64::INFINITY } else { radius },
            thickness_mm: thickness,
            glass,
            semi_aperture_mm: diameter / 2.0,
        });
    }
    let header = Header {
        name: comments
            .first()
            .cloned()
            .unwrap_or_else(|| file.to_string()),
        source: comments.get(1..).map(|h| h.join("; ")).unwrap_or_default(),
        nominal_focal_length_mm: None,
        nominal_f_number: None,
    };
    let says = StopErrors {
        none: "no aperture stop (a line with radius 0)",
        second: "a second aperture stop (radius 0)",
    };
    assemble(file, header, surfaces, &stops, says)
}

/// What a file says of its lens besides the surfaces: the fields of
/// [`Prescription`] of those names.
struct Header {
    name: String,
    source: String,
    nominal_focal_length_mm: Option<f64>,
    nominal_f_number: Option<f64>,
}

/// A format's error messages for a lens with no aperture stop and for a
/// second one (which names the surface).
struct StopErrors {
    none: &'static str,
    second: &'static str,
}

/// The prescription of `surfaces` (front to back), of which those at the
/// indices `stops` were marked as the aperture stop: exactly one must be,
/// else the error of `says`; then [`validate`]d.
fn assemble(
    file: &str,
    header: Header,
    surfaces: Vec<Surface>,
    stops: &[usize],
    says: StopErrors,
) -> Result<Prescription, PrescriptionError> {
    let stop = match stops {
        [s] => *s,
        [] => return Err(error(file, String::new(), says.none)),
        [_, b, ..] => return Err(error(file, surface_place(*b), says.second)),
    };
    let p = Prescription {
        name: header.name,
        source: header.source,
        nominal_focal_length_mm: header.nominal_focal_length_mm,
        nominal_f_number: header.nominal_f_number,
        surfaces,
        stop,
    };
    validate(&p, file)?;
    Ok(p)
}

/// Checks what can be checked without tracing: finite values, positive
/// semi-apertures within `|radius|`, non-negative thicknesses, plausible
/// glass, a flat stop in air, and surfaces that do not cut through each
/// other within their clear apertures.
pub fn validate(p: &Prescription, file: &str) -> Result<(), PrescriptionError> {
    let n = p.surfaces.len();
    if n < 2 {
        return Err(error(
            file,
            String::new(),
            format!("a lens needs at least two surfaces (got {n})"),
        ));
    }
    for (i, s) in p.surfaces.iter().enumerate() {
        let e = |m: String| Err(error(file, surface_place(i), m));
        if s.radius_mm.is_nan() {
            return e("radius_mm is not a number".into());
        }
        if !s.thickness_mm.is_finite() || s.thickness_mm < 0.0 {
            return e(format!(
                "thickness_mm must be finite and ≥ 0 (got {})",
                s.thickness_mm
            ));
        }
        if !(s.semi_aperture_mm.is_finite() && s.semi_aperture_mm > 0.0) {
            return e(format!(
                "semi_aperture_mm must be positive (got {})",
                s.semi_aperture_mm
            ));
        }
        if s.radius_mm.is_finite() && s.semi_aperture_mm > s.radius_mm.abs() {
            return e(format!(
                "semi_aperture_mm {} is larger than |radius_mm| {}: the surface is not a spherical cap",
                s.semi_aperture_mm,
                s.radius_mm.abs()
            ));
        }
        if !(s.glass.n_d.is_finite() && (1.0..=3.0).contains(&s.glass.n_d)) {
            return e(format!("n_d must be between 1 and 3 (got {})", s.glass.n_d));
        }
        if let Some(v) = s.glass.v_d
            && !(v.is_finite() && v > 0.0 && v <= 150.0)
        {
            return e(format!("v_d must be in (0, 150] (got {v})"));
        }
        if i == p.stop {
            if s.radius_mm.is_finite() {
                return e("the aperture stop must be flat (radius_mm = 0 or inf)".into());
            }
            let before = if i == 0 {
                Glass::AIR
            } else {
                p.surfaces[i - 1].glass
            };
            if !before.is_air() || !s.glass.is_air() {
                return e("the aperture stop must be in air".into());
            }
        }
    }
    for i in 0..n - 1 {
        let (a, b) = (&p.surfaces[i], &p.surfaces[i + 1]);
        let h_max = a.semi_aperture_mm.min(b.semi_aperture_mm);
        const STEPS: usize = 64;
        for k in 0..=STEPS {
            let h = h_max * k as f64 / STEPS as f64;
            let (Some(sa), Some(sb)) = (a.sag(h), b.sag(h)) else {
                continue;
            };
            // Axial gap at height h between the two surfaces.
            let gap = a.thickness_mm - sa + sb;
            if gap < -1e-6 {
                return Err(error(
                    file,
                    surface_place(i + 1),
                    format!(
                        "intersects surface {} at {h:.3} mm from the axis (the gap there is {gap:.4} mm): increase thickness_mm of surface {} or reduce the semi-apertures",
                        i + 1,
                        i + 1
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl Prescription {
    /// The glass before surface `i` (air in front of the first).
    pub fn before(&self, i: usize) -> Glass {
        if i == 0 {
            Glass::AIR
        } else {
            self.surfaces[i - 1].glass
        }
    }

    /// Whether every glass has an Abbe number (the default of
    /// `dispersion`).
    pub fn has_abbe_numbers(&self) -> bool {
        self.surfaces
            .iter()
            .all(|s| s.glass.is_air() || s.glass.v_d.is_some())
    }

    /// Axial position of each vertex, mm behind the front vertex.
    pub fn vertex_positions(&self) -> Vec<f64> {
        let mut d = 0.0;
        self.surfaces
            .iter()
            .map(|s| {
                let z = d;
                d += s.thickness_mm;
                z
            })
            .collect()
    }

    /// Front vertex to rear vertex, mm.
    pub fn length_mm(&self) -> f64 {
        let n = self.surfaces.len();
        self.surfaces[..n - 1].iter().map(|s| s.thickness_mm).sum()
    }

    /// The same lens scaled by `k` (lengths × k).
    pub fn scaled(&self, k: f64) -> Prescription {
        let mut p = self.clone();
        for s in &mut p.surfaces {
            s.radius_mm *= k;
            s.thickness_mm *= k;
            s.semi_aperture_mm *= k;
        }
        p
    }
}
