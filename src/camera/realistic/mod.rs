//! The realistic lens: camera rays traced through a real lens prescription
//! (after pbrt-v4's `RealisticCamera`; our own code).
//!
//! - [`prescription`]: the surfaces (TOML or pbrt `.dat`), validation, the
//!   built-in lenses.
//! - [`paraxial`]: first-order (ABCD) figures: focal length, principal
//!   planes, pupils, focusing, the thick-lens blur of the CoC AOV.
//! - [`trace`]: exact tracing (spheres, planes, Snell, total internal
//!   reflection, clear apertures) and the exit-pupil bounds.
//! - [`glass`]: index versus wavelength (Cauchy through `n_d`, `v_d`).
//!
//! Geometry: the camera's `position` is the lens's **front vertex** (the
//! first surface on the axis); `focus_distance` and the depth AOV are
//! measured from there along the view axis. The lens focuses as a unit:
//! the whole lens moves relative to the sensor (here the sensor moves
//! behind the fixed front vertex), so the framing breathes. The image on
//! the sensor is inverted: film position `q` (image-plane units, z = 1) is
//! the sensor point `−q·EFL` (mm).
//!
//! Radiometry (pbrt-v4): a ray from sensor point `x` to a point of the
//! exit-pupil bounds (area `A` on the rear vertex plane, distance `d`
//! behind it, sampled uniformly) carries `cos⁴θ·A/d²`, the irradiance per
//! unit scene radiance; `radiometry = "normalized"` (default) divides by its
//! value at the centre of the frame (so the centre is as bright as a thin
//! lens's at any f-number, and the falloff is the lens's relative
//! illumination), `"physical"` multiplies by `4/π` (so the centre is
//! `1/N_w²`, N_w the working f-number: f/1 gives 1).
//!
//! Dispersion: each camera sample picks one of the three channel
//! wavelengths ([`glass::CHANNEL_WAVELENGTHS_UM`]) with the first lens
//! dimension (`u.x·3`, the rest reused), traces at that wavelength's
//! indices and carries `3×` its weight in that channel only. Without
//! dispersion every channel is traced at the d line and the weight is
//! grey (a grey scene stays exactly grey).

pub mod glass;
pub mod paraxial;
pub mod prescription;
pub mod trace;

#[cfg(test)]
mod tests;

use crate::camera::FilmSize;
use crate::camera::aperture::{Aperture, ImageAperture};
use crate::camera::aperture::{ApertureImagePlan, ApertureSpec};
use crate::camera::desc::LensDesc;
use crate::camera::focus::FocusPlan;
use crate::camera::{CameraFrame, Film, Sensor, ThinLens, ThinOptions};
use crate::geometry::Ray;
use crate::params::{Ctx, KeyPath, Kind, R, show};
use glam::{DVec3, Vec2, Vec3};
use paraxial::Paraxial;
use prescription::{Prescription, PrescriptionError};
use std::fmt::Write;
use std::sync::Arc;
use trace::{CHANNELS, GREEN, LensRay, LensSystem, PupilBounds, StopBounds};

/// How a ray's radiometric weight is scaled (`radiometry` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Radiometry {
    /// Divided by the on-axis irradiance: the frame's centre has weight 1.
    Normalized,
    /// `4/π·cos⁴θ·A/d²`: the centre is `1/N_w²`.
    Physical,
}

impl Radiometry {
    /// Scene-file names.
    pub const NAMES: &'static [&'static str] = &["normalized", "physical"];

    /// Scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            Radiometry::Normalized => "normalized",
            Radiometry::Physical => "physical",
        }
    }
}

impl Kind for Radiometry {
    const NAMES: &'static [&'static str] = Radiometry::NAMES;
    fn from_name(name: &str) -> Option<Self> {
        [Radiometry::Normalized, Radiometry::Physical]
            .into_iter()
            .find(|r| r.name() == name)
    }
    fn name(self) -> &'static str {
        Radiometry::name(self)
    }
}

/// Everything derived from the prescription, the stop and the focus, once.
#[derive(Clone, Debug, PartialEq)]
pub struct RealisticCore {
    prescription: Arc<Prescription>,
    /// The surfaces ready to trace, per channel.
    system: LensSystem,
    /// Paraxial figures at the d line with the chosen stop.
    paraxial: Paraxial,
    /// Lens-frame z of the sensor, mm (traced best focus).
    sensor_z: f64,
    /// Sensor → rear vertex of the paraxial focus, mm (the CoC AOV's).
    paraxial_sensor_mm: f64,
    /// Lens-frame z of the rear vertex plane, mm.
    rear_z: f64,
    pupil: PupilBounds,
    /// The factor of `cos⁴θ·A/d²` ([`Radiometry`]).
    weight_scale: f64,
    radiometry: Radiometry,
    dispersion: bool,
    /// Focus distance from the front vertex, world units.
    focus_distance: f32,
    /// mm → world units.
    mm_to_world: f64,
    /// Fraction of camera rays blocked, estimated over the frame at build.
    blocked_fraction: f64,
    /// Half width and half height of the film on the sensor, mm.
    film_half_mm: [f64; 2],
    /// Largest sensor radius the pupil bounds cover, mm.
    max_r: f64,
}

/// A lens traced through its prescription ([module doc](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct RealisticLens {
    core: RealisticCore,
    /// Shape of the stop (unit radius = the stop's radius).
    aperture: Aperture,
    /// The exit-pupil bounds of that shape, by sensor radius and angle:
    /// camera rays are sampled there.
    bounds: StopBounds,
}

impl RealisticLens {
    /// The `[camera.lens]` keys of `model = "realistic"` beyond the
    /// camera-wide ones.
    pub const KEYS: &'static [&'static str] = &[
        "prescription",
        "f_number",
        "aperture_diameter_mm",
        "focus_distance",
        "focus_at",
        "focus_on",
        "aperture",
        "dispersion",
        "radiometry",
    ];

    /// The lens `core` with stop shape `aperture`; derives the shape's
    /// exit-pupil bounds ([`StopBounds`]).
    pub fn new(core: RealisticCore, aperture: Aperture) -> Self {
        let channels: Vec<usize> = if core.dispersion {
            (0..CHANNELS).collect()
        } else {
            vec![GREEN]
        };
        let bounds = StopBounds::new(
            &core.system,
            core.sensor_z,
            &core.pupil,
            &channels,
            &aperture,
        );
        Self {
            core,
            aperture,
            bounds,
        }
    }

    /// Effective focal length, mm (paraxial, d line).
    pub fn focal_length_mm(&self) -> f64 {
        self.core.paraxial.efl_mm
    }

    /// The prescription.
    pub fn prescription(&self) -> &Prescription {
        &self.core.prescription
    }

    /// Paraxial figures (d line, the chosen stop).
    pub fn paraxial(&self) -> &Paraxial {
        &self.core.paraxial
    }

    /// The traced surfaces.
    pub fn system(&self) -> &LensSystem {
        &self.core.system
    }

    /// Lens-frame z of the sensor, mm.
    pub fn sensor_z(&self) -> f64 {
        self.core.sensor_z
    }

    /// Focus distance from the front vertex, world units.
    pub fn focus_distance(&self) -> f32 {
        self.core.focus_distance
    }

    /// Fraction of camera rays that the lens blocks, estimated at build
    /// over a 16×12 grid of the frame with 16×16 lens samples each.
    pub fn blocked_fraction(&self) -> f64 {
        self.core.blocked_fraction
    }

    /// Whether rays carry per-channel wavelengths.
    pub fn dispersion(&self) -> bool {
        self.core.dispersion
    }

    /// f-number at infinity focus (`EFL / entrance pupil diameter`).
    pub fn f_number(&self) -> f64 {
        self.core.paraxial.f_number()
    }

    /// The ray for image-plane point `q` (z = 1, units of the film whose
    /// focal length is the EFL) and lens sample `u` ∈ [0,1)², in the lens
    /// frame (mm), and its weight; `None` where the lens blocks it.
    #[inline]
    pub fn lens_ray(&self, q: Vec3, u: Vec2) -> Option<(LensRay, Vec3)> {
        let c = &self.core;
        let (ch, u) = if c.dispersion {
            let x = u.x * CHANNELS as f32;
            let ch = (x as usize).min(CHANNELS - 1);
            (ch, Vec2::new((x - ch as f32).min(1.0 - f32::EPSILON), u.y))
        } else {
            (GREEN, u)
        };
        let f = c.paraxial.efl_mm;
        let (sx, sy) = (-(q.x as f64) * f, -(q.y as f64) * f);
        let r = (sx * sx + sy * sy).sqrt();
        let (cs, sn) = if r > 0.0 {
            (sx / r, sy / r)
        } else {
            (1.0, 0.0)
        };
        let cell = self.bounds.cell(r, cs, sn);
        let [px, py] = cell.sample([u.x as f64, u.y as f64])?;
        let area = cell.area();
        let pupil = DVec3::new(cs * px - sn * py, sn * px + cs * py, c.rear_z);
        let o = DVec3::new(sx, sy, c.sensor_z);
        let v = pupil - o;
        let d = v.normalize();
        let (out, tint) = c
            .system
            .trace_from_sensor(LensRay { o, d }, ch, &self.aperture)?;
        let dz = c.rear_z - c.sensor_z;
        let cos2 = d.z * d.z;
        let w = (cos2 * cos2 * area / (dz * dz) * c.weight_scale) as f32;
        let weight = if c.dispersion {
            let mut e = Vec3::ZERO;
            e[ch] = CHANNELS as f32 * w;
            e * tint
        } else {
            tint * w
        };
        Some((out, weight))
    }

    /// The world ray and weight ([`RealisticLens::lens_ray`]); a blocked
    /// ray has weight 0 (and is the chief ray's direction from the front
    /// vertex).
    #[inline]
    pub(crate) fn ray(&self, frame: &CameraFrame, q: Vec3, u: Vec2) -> (Ray, Vec3) {
        match self.lens_ray(q, u) {
            Some((r, w)) => {
                let k = self.core.mm_to_world;
                (
                    Ray {
                        o: frame.to_world_point((r.o * k).as_vec3()),
                        d: frame.to_world_dir(r.d.as_vec3()).normalize(),
                    },
                    w,
                )
            }
            None => (
                Ray {
                    o: frame.position,
                    d: frame.to_world_dir(q).normalize(),
                },
                Vec3::ZERO,
            ),
        }
    }

    /// Signed CoC diameter in pixels at view depth `z` (world units, from
    /// the front vertex), from the paraxial thick-lens model
    /// ([`Paraxial::blur_diameter_mm`], sensor at the paraxial focus);
    /// negative in front of the plane of focus.
    pub(crate) fn coc_pixels(&self, film: &Film, z: f32) -> f32 {
        let c = &self.core;
        let z_mm = if z >= f32::MAX {
            f64::INFINITY
        } else {
            z as f64 / c.mm_to_world
        };
        let mm_per_px = film.plane_per_pixel() as f64 * c.paraxial.efl_mm;
        (c.paraxial.blur_diameter_mm(z_mm, c.paraxial_sensor_mm) / mm_per_px) as f32
    }

    /// The thin lens with the same focal length, entrance pupil and focus
    /// (for the depth-of-field figures of `dofray info`).
    pub fn thin_equivalent(&self) -> ThinLens {
        let c = &self.core;
        ThinLens::new(
            (c.paraxial.entrance_pupil_radius_mm * c.mm_to_world) as f32,
            c.focus_distance,
            Aperture::Circle,
            ThinOptions::default(),
            (c.paraxial.efl_mm * c.mm_to_world) as f32,
        )
    }

    /// The paraxial report of `dofray info` (lines after the model name):
    /// the prescription's name, then one `key  value` line per figure
    /// (see `report_line`): first-order figures, pupils and stop, focus
    /// and framing, then the trace settings.
    pub fn describe(&self) -> String {
        let pr = &self.core.prescription;
        let mut o = format!(
            "realistic: {} ({} surfaces{})",
            pr.name,
            pr.surfaces.len(),
            if pr.source.is_empty() {
                String::new()
            } else {
                format!("; {}", pr.source)
            }
        );
        self.describe_first_order(&mut o);
        self.describe_pupils(&mut o);
        self.describe_focus(&mut o);
        self.describe_settings(&mut o);
        o
    }

    /// The ABCD figures at the d line (587.6 nm): effective focal length,
    /// back focal distance (from the rear vertex), lens length (front to
    /// rear vertex) and the principal planes (behind the front vertex),
    /// all mm.
    fn describe_first_order(&self, o: &mut String) {
        let p = &self.core.paraxial;
        let f = p.efl_mm;
        report_line(o, "paraxial (ABCD, d line 587.6 nm):", String::new());
        report_line(o, "effective focal length", format!("{f:.3} mm"));
        report_line(
            o,
            "back focal distance",
            format!("{:.3} mm (from the rear vertex)", p.bfd_mm),
        );
        report_line(
            o,
            "lens length",
            format!("{:.3} mm (front to rear vertex)", p.length_mm),
        );
        report_line(
            o,
            "front principal plane",
            format!("{:.3} mm behind the front vertex", p.front_principal_mm),
        );
        report_line(
            o,
            "rear principal plane",
            format!("{:.3} mm behind the front vertex", p.rear_principal_mm),
        );
    }

    /// The entrance and exit pupils (position behind the front vertex and
    /// diameter `2·radius`, mm), the stop's diameter as set and as the
    /// prescription gives it (mm), and the f-number at infinity
    /// `N = EFL / entrance pupil diameter`.
    fn describe_pupils(&self, o: &mut String) {
        let p = &self.core.paraxial;
        let pr = &self.core.prescription;
        report_line(
            o,
            "entrance pupil",
            format!(
                "{:.3} mm behind the front vertex, diameter {:.3} mm",
                p.entrance_pupil_mm,
                2.0 * p.entrance_pupil_radius_mm
            ),
        );
        report_line(
            o,
            "exit pupil",
            format!(
                "{:.3} mm behind the front vertex, diameter {:.3} mm",
                p.exit_pupil_mm,
                2.0 * p.exit_pupil_radius_mm
            ),
        );
        report_line(
            o,
            "stop diameter",
            format!(
                "{:.3} mm (prescription: {:.3} mm)",
                2.0 * p.stop_radius_mm,
                2.0 * pr.surfaces[pr.stop].semi_aperture_mm
            ),
        );
        report_line(o, "f-number (infinity)", format!("f/{:.3}", p.f_number()));
    }

    /// The working f-number at the focus distance `s` (mm from the front
    /// vertex: `focus_distance / mm_to_world`), the paraxial field of view
    /// of the film at infinity (degrees, [`Self::paraxial_fov_deg`]) and
    /// the sensor's distance behind the rear vertex (mm: traced best focus,
    /// paraxial, and the back focal distance at infinity).
    fn describe_focus(&self, o: &mut String) {
        let c = &self.core;
        let p = &c.paraxial;
        let s_mm = c.focus_distance as f64 / c.mm_to_world;
        report_line(
            o,
            "working f-number at focus",
            format!(
                "f/{:.3} (focus {:.2} mm from the front vertex)",
                p.working_f_number(s_mm),
                s_mm
            ),
        );
        let fov = self.paraxial_fov_deg(2.0 * c.film_half_mm[0], 2.0 * c.film_half_mm[1]);
        report_line(
            o,
            "field of view (paraxial, infinity)",
            format!(
                "{:.2} x {:.2} deg, {:.2} deg diagonal",
                fov[0], fov[1], fov[2]
            ),
        );
        report_line(
            o,
            "sensor distance",
            format!(
                "{:.3} mm behind the rear vertex (traced best focus; paraxial {:.3} mm; at infinity {:.3} mm)",
                c.rear_z - c.sensor_z,
                c.paraxial_sensor_mm,
                p.bfd_mm
            ),
        );
    }

    /// Dispersion (the channel wavelengths, nm, or the d line), the
    /// radiometry and the share of camera rays the lens blocks (percent,
    /// estimated over the frame).
    fn describe_settings(&self, o: &mut String) {
        let c = &self.core;
        let disp = if c.dispersion {
            "on (R 630 / G 587.6 / B 465 nm)"
        } else {
            "off (d line)"
        };
        report_line(o, "dispersion", disp.to_string());
        report_line(o, "radiometry", c.radiometry.name().to_string());
        report_line(
            o,
            "blocked rays",
            format!(
                "{:.1} % of camera rays (estimated over the frame)",
                100.0 * c.blocked_fraction
            ),
        );
    }

    /// Paraxial field of view of a `w_mm × h_mm` film, degrees:
    /// `2·atan(h/(2·EFL))` (horizontal, vertical, diagonal).
    pub fn paraxial_fov_deg(&self, w_mm: f64, h_mm: f64) -> [f64; 3] {
        let f = self.core.paraxial.efl_mm;
        let a = |x: f64| 2.0 * (x / (2.0 * f)).atan().to_degrees();
        [a(w_mm), a(h_mm), a(w_mm.hypot(h_mm))]
    }

    /// `dofray:*` metadata.
    pub(crate) fn metadata(&self, m: &mut Vec<(String, String)>) {
        let c = &self.core;
        m.push(("dofray:lens_model".into(), "realistic".into()));
        m.push(("dofray:prescription".into(), c.prescription.name.clone()));
        m.push(("dofray:efl_mm".into(), format!("{}", c.paraxial.efl_mm)));
        m.push((
            "dofray:f_number".into(),
            format!("{}", c.paraxial.f_number()),
        ));
        m.push((
            "dofray:focus_distance".into(),
            format!("{}", c.focus_distance),
        ));
        m.push(("dofray:aperture_shape".into(), self.aperture.describe()));
        m.push(("dofray:dispersion".into(), format!("{}", c.dispersion)));
        m.push(("dofray:radiometry".into(), c.radiometry.name().into()));
    }

    /// Reads `model = "realistic"` from `[camera.lens]` (path `lp`); `sensor`
    /// and `film` are the camera-wide ones (their focal length is replaced
    /// by the prescription's, see [`RealisticPlan::focal_length_mm`]).
    /// Errors come in the order the steps run: the thin-lens keys, the
    /// prescription, radiometry, aperture shape, the lens's focal length,
    /// the stop, the focus, then the core's own (at the focus key).
    pub(crate) fn from_desc(
        cx: &Ctx,
        lp: &KeyPath,
        l: &LensDesc,
        sensor: &Sensor,
        film: &Film,
        s: &FilmSize,
        look_at_distance: f32,
    ) -> R<RealisticPlan> {
        let camera = KeyPath::root().key("camera");
        reject_thin_keys(cx, lp, l, &camera)?;
        let pk = lp.key("prescription");
        let name = cx.required(&pk, &l.prescription, "a realistic lens")?;
        let p = load_prescription(cx, name).map_err(|e| cx.err(&pk, e.to_string()))?;
        let dispersion = l.dispersion.unwrap_or(p.has_abbe_numbers());
        let radiometry = match &l.radiometry {
            None => Radiometry::Normalized,
            Some(r) => cx.kind(&lp.key("radiometry"), r)?,
        };
        let aperture = ApertureSpec::from_desc(cx, &lp.key("aperture"), l.aperture.as_ref())?;
        let nominal_stop = p.surfaces[p.stop].semi_aperture_mm;
        let full = full_aperture_paraxial(cx, &pk, &p, nominal_stop)?;
        let stop_r = stop_radius_mm(cx, lp, l, &p, &full, nominal_stop)?;
        let (focus_distance, focus) = ThinLens::read_focus(cx, lp, l, s, look_at_distance)?;
        let mm_to_world = sensor.mm_to_world(1.0) as f64;
        let (fk, focus_distance) = match &focus {
            // Autofocus starts from far away (1000 focal lengths): the
            // look_at distance may be closer than the lens can focus.
            Some(FocusPlan::At(_, k) | FocusPlan::On(_, k)) => {
                (k.clone(), (1000.0 * full.efl_mm * mm_to_world) as f32)
            }
            None if l.focus_distance.is_some() => (lp.key("focus_distance"), focus_distance),
            None => (camera.key("look_at"), focus_distance),
        };
        let core = RealisticCore::new(
            Arc::new(p),
            stop_r,
            focus_distance,
            mm_to_world,
            film_radius_mm(film, sensor) * 1.001,
            dispersion,
            radiometry,
        )
        .map_err(|m| cx.err(&fk, m))?;
        Ok(RealisticPlan {
            core,
            aperture,
            focus,
        })
    }
}

/// One line of [`RealisticLens::describe`]: a newline, four spaces, the
/// key left-aligned in 34 columns, the value.
fn report_line(o: &mut String, k: &str, v: String) {
    let _ = write!(o, "\n    {k:<34}{v}");
}

/// Refuses the thin-lens keys a realistic lens takes from its
/// prescription: `focal_length_mm` (path `lp`), then the camera's `fov`.
fn reject_thin_keys(cx: &Ctx, lp: &KeyPath, l: &LensDesc, camera: &KeyPath) -> R<()> {
    if l.focal_length_mm.is_some() {
        return Err(cx.err(
            &lp.key("focal_length_mm"),
            "does not apply to model = \"realistic\" (its focal length comes from the prescription)",
        ));
    }
    if cx.lens_key_given(camera, "fov") {
        return Err(cx.err(
            &camera.key("fov"),
            "does not apply to model = \"realistic\" (the field of view follows from the prescription's focal length and the sensor)",
        ));
    }
    Ok(())
}

/// The d-line paraxial figures of `p` with the stop at its clear radius
/// `nominal_stop` (mm); an error at the prescription key `pk` where the
/// lens is afocal or its effective focal length is not positive (NaN
/// included).
fn full_aperture_paraxial(
    cx: &Ctx,
    pk: &KeyPath,
    p: &Prescription,
    nominal_stop: f64,
) -> R<Paraxial> {
    let n_d = paraxial::indices(p, None);
    let full = Paraxial::new(p, &n_d, nominal_stop).ok_or_else(|| {
        cx.err(
            pk,
            format!("{}: the lens is afocal (no focal length)", p.name),
        )
    })?;
    if full.efl_mm.is_nan() || full.efl_mm <= 0.0 {
        return Err(cx.err(
            pk,
            format!(
                "{}: the effective focal length is {:.3} mm; only positive (image-forming) lenses are supported",
                p.name, full.efl_mm
            ),
        ));
    }
    Ok(full)
}

/// The stop's radius, mm, from `f_number` N (the entrance pupil's radius
/// `EFL/(2N)` divided by the pupil magnification, figures of `full`), or
/// `aperture_diameter_mm / 2`, or the clear radius `nominal_stop` when
/// neither is given (both: an error). It may not exceed the clear radius
/// (relative tolerance 1e-9); the error names the widest f-number,
/// rounded up to 0.001.
fn stop_radius_mm(
    cx: &Ctx,
    lp: &KeyPath,
    l: &LensDesc,
    p: &Prescription,
    full: &Paraxial,
    nominal_stop: f64,
) -> R<f64> {
    let stop_r = match (l.f_number, l.aperture_diameter_mm) {
        (Some(_), Some(_)) => {
            return Err(cx.err(
                &lp.key("aperture_diameter_mm"),
                "give either f_number or aperture_diameter_mm, not both",
            ));
        }
        (Some(n), None) => {
            let n = cx.positive(&lp.key("f_number"), n)? as f64;
            full.efl_mm / (2.0 * n) / full.pupil_magnification()
        }
        (None, Some(dmm)) => cx.positive(&lp.key("aperture_diameter_mm"), dmm)? as f64 / 2.0,
        (None, None) => nominal_stop,
    };
    if stop_r > nominal_stop * (1.0 + 1e-9) {
        let k = if l.f_number.is_some() {
            "f_number"
        } else {
            "aperture_diameter_mm"
        };
        return Err(cx.err(
            &lp.key(k),
            format!(
                "opens the stop to {:.3} mm diameter, beyond its clear diameter {} mm in {} (the widest is f/{})",
                2.0 * stop_r,
                show(2.0 * nominal_stop),
                p.name,
                show((full.f_number() * 1000.0).ceil() / 1000.0)
            ),
        ));
    }
    Ok(stop_r)
}

/// The film's largest distance from the axis on the sensor, mm: the
/// largest `|film.to_plane(corner).xy · focal_length_mm|` over the centre
/// and the corners (independent of the focal length the sensor is given).
fn film_radius_mm(film: &Film, sensor: &Sensor) -> f64 {
    let mut max_r: f64 = 0.0;
    for (x, y) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let c = film.to_plane(Vec2::new(x * film.width as f32, y * film.height as f32));
        let r = (c.truncate() * sensor.focal_length_mm).length() as f64;
        max_r = max_r.max(r);
    }
    max_r
}

/// A prescription by built-in name, or a `.toml` / `.dat` file relative to
/// the scene.
fn load_prescription(cx: &Ctx, name: &str) -> Result<Prescription, PrescriptionError> {
    if let Some(p) = prescription::built_in(name) {
        return Ok(p);
    }
    let path = cx.asset_path(name);
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| PrescriptionError {
        file: shown.clone(),
        place: String::new(),
        message: format!(
            "cannot read the prescription ({e}); built-in lenses: {}",
            prescription::BUILT_IN
                .iter()
                .map(|b| b.0)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })?;
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("dat"))
    {
        prescription::parse_dat(&text, &shown)
    } else {
        prescription::parse_toml(&text, &shown)
    }
}

impl RealisticCore {
    /// Derives every constant: the stop at `stop_r` mm, focus at
    /// `focus_distance` (world units from the front vertex) by unit
    /// focusing (paraxial, then refined by tracing), the exit-pupil bounds
    /// up to sensor radius `max_r` mm, the weight scale and the blocked
    /// fraction. Errors (a message) where the lens cannot focus there or
    /// transmits no ray.
    pub fn new(
        p: Arc<Prescription>,
        stop_r: f64,
        focus_distance: f32,
        mm_to_world: f64,
        max_r: f64,
        dispersion: bool,
        radiometry: Radiometry,
    ) -> Result<Self, String> {
        use glass::CHANNEL_WAVELENGTHS_UM as L;
        let lambdas = if dispersion {
            [Some(L[0]), None, Some(L[2])]
        } else {
            [None; CHANNELS]
        };
        let system = LensSystem::new(&p, stop_r, lambdas);
        let n_d = paraxial::indices(&p, None);
        let par = Paraxial::new(&p, &n_d, stop_r).ok_or("the lens is afocal")?;
        let s_mm = focus_distance as f64 / mm_to_world;
        let image = par.image_distance(s_mm);
        if !(image.is_finite()
            && image > 0.0
            && image < 100.0 * par.efl_mm.abs() + par.bfd_mm.abs())
        {
            return Err(format!(
                "{}: cannot focus at {:.1} mm from the front vertex (the paraxial image would lie {:.1} mm behind the rear vertex; the lens focuses no closer than about its focal length {:.1} mm)",
                p.name, s_mm, image, par.efl_mm
            ));
        }
        let rear_z = system.rear_z();
        let sensor_z = system.best_focus_z(s_mm, GREEN).ok_or_else(|| {
            format!(
                "{}: no ray from the point in focus ({} mm in front of the lens) gets through the lens",
                p.name,
                show(s_mm)
            )
        })?;
        if sensor_z.is_nan() || sensor_z >= rear_z {
            return Err(format!(
                "{}: the traced focus for {} mm lies in front of the rear vertex",
                p.name,
                show(s_mm)
            ));
        }
        let channels: Vec<usize> = if dispersion {
            (0..CHANNELS).collect()
        } else {
            vec![GREEN]
        };
        let pupil = PupilBounds::new(&system, sensor_z, max_r, &channels);
        let mut core = Self {
            prescription: p,
            system,
            paraxial: par,
            sensor_z,
            paraxial_sensor_mm: image,
            rear_z,
            pupil,
            weight_scale: 1.0,
            radiometry,
            dispersion,
            focus_distance,
            mm_to_world,
            blocked_fraction: 0.0,
            film_half_mm: [0.0; 2],
            max_r,
        };
        // On-axis irradiance per unit radiance, ∫ cos⁴θ/d² dA over the
        // pupil bounds (64×64 midpoint grid, d line).
        let e0 = core.irradiance(0.0, 64);
        if e0.is_nan() || e0 <= 0.0 {
            return Err(format!(
                "{}: the lens transmits no ray to the centre of the sensor (check the semi-apertures)",
                core.prescription.name
            ));
        }
        core.weight_scale = match radiometry {
            Radiometry::Normalized => 1.0 / e0,
            Radiometry::Physical => 4.0 / std::f64::consts::PI,
        };
        Ok(core)
    }

    /// The same lens focused at `focus_distance` (world units from the
    /// front vertex), by unit focusing as at construction
    /// ([`RealisticCore::new`]).
    pub fn refocused(&self, focus_distance: f32) -> Result<Self, String> {
        Self::new(
            self.prescription.clone(),
            self.paraxial.stop_radius_mm,
            focus_distance,
            self.mm_to_world,
            self.max_r,
            self.dispersion,
            self.radiometry,
        )
    }

    /// The chief ray of image-plane point `q` (z = 1): from its sensor
    /// point `−q·EFL` through the centre of the stop, d line, as it leaves
    /// the front surface (lens frame, mm). By symmetry it lies in the
    /// meridional plane; its height `x` on the rear vertex plane is found
    /// by the secant method on the stop height `h(x)` (start: the aim at
    /// the paraxial exit pupil's centre), to `|h| < 1e-9·stop radius`.
    /// `None` where no such ray gets through (or the search fails).
    pub fn chief_ray(&self, q: Vec3) -> Option<LensRay> {
        let f = self.paraxial.efl_mm;
        let (sx, sy) = (-(q.x as f64) * f, -(q.y as f64) * f);
        let r = (sx * sx + sy * sy).sqrt();
        let (cs, sn) = if r > 0.0 {
            (sx / r, sy / r)
        } else {
            (1.0, 0.0)
        };
        let o = DVec3::new(r, 0.0, self.sensor_z);
        let ray_to = |x: f64| LensRay {
            o,
            d: (DVec3::new(x, 0.0, self.rear_z) - o).normalize(),
        };
        let h = |x: f64| self.system.stop_hit(ray_to(x), GREEN).map(|p| p.x);
        let exit_z = -self.paraxial.exit_pupil_mm;
        let mut x0 = r * (1.0 - (self.rear_z - self.sensor_z) / (exit_z - self.sensor_z));
        if !x0.is_finite() {
            x0 = 0.0;
        }
        let tol = 1e-9 * self.paraxial.stop_radius_mm;
        let mut x1 = x0 + 1e-3 * self.paraxial.exit_pupil_radius_mm.max(1e-3);
        let (mut h0, mut h1) = (h(x0)?, h(x1)?);
        for _ in 0..50 {
            if h1.abs() < tol {
                break;
            }
            let dh = h1 - h0;
            if dh == 0.0 || !dh.is_finite() {
                return None;
            }
            let x2 = x1 - h1 * (x1 - x0) / dh;
            (x0, h0) = (x1, h1);
            x1 = x2;
            h1 = h(x1)?;
        }
        if h1.abs() >= tol {
            return None;
        }
        let (out, _) = self
            .system
            .trace_from_sensor(ray_to(x1), GREEN, &Aperture::Circle)?;
        let rot = |v: DVec3| DVec3::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y, v.z);
        Some(LensRay {
            o: rot(out.o),
            d: rot(out.d),
        })
    }

    /// The chief ray of `q` in the world ([`RealisticCore::chief_ray`]),
    /// leaving the front surface.
    pub fn chief_world_ray(&self, frame: &CameraFrame, q: Vec3) -> Option<Ray> {
        let r = self.chief_ray(q)?;
        Some(Ray {
            o: frame.to_world_point((r.o * self.mm_to_world).as_vec3()),
            d: frame.to_world_dir(r.d.as_vec3()).normalize(),
        })
    }

    /// Irradiance per unit radiance at sensor radius `r` mm, d line,
    /// circular stop: `∫ cos⁴θ/d² dA` over the exit-pupil bounds, an
    /// `n×n` midpoint grid.
    pub fn irradiance(&self, r: f64, n: usize) -> f64 {
        let b = self.pupil.bin(r);
        let area = (b[2] - b[0]) * (b[3] - b[1]);
        if area.is_nan() || area <= 0.0 {
            return 0.0;
        }
        let o = DVec3::new(r, 0.0, self.sensor_z);
        let dz = self.rear_z - self.sensor_z;
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = b[0] + (b[2] - b[0]) * (i as f64 + 0.5) / n as f64;
                let y = b[1] + (b[3] - b[1]) * (j as f64 + 0.5) / n as f64;
                let d = (DVec3::new(x, y, self.rear_z) - o).normalize();
                if self
                    .system
                    .trace_from_sensor(LensRay { o, d }, GREEN, &Aperture::Circle)
                    .is_some()
                {
                    sum += d.z.powi(4);
                }
            }
        }
        sum * area / (n * n) as f64 / (dz * dz)
    }
}

/// A validated `model = "realistic"`: the lens's constants, and the stop's
/// shape (an image is loaded with the other assets).
pub(crate) struct RealisticPlan {
    core: RealisticCore,
    aperture: ApertureSpec,
    /// The autofocus request (`focus_at` / `focus_on`), if any.
    pub(crate) focus: Option<FocusPlan>,
}

impl RealisticPlan {
    /// The effective focal length, mm: the camera's sensor takes it.
    pub(crate) fn focal_length_mm(&self) -> f32 {
        self.core.paraxial.efl_mm as f32
    }

    /// Focuses (unit focusing) at `focus_distance`, world units from the
    /// front vertex along the view axis.
    pub(crate) fn refocus(&mut self, focus_distance: f32) -> Result<(), String> {
        self.core = self.core.refocused(focus_distance)?;
        Ok(())
    }

    /// `focus_at`: focuses where the chief ray of image-plane point `q`
    /// (through the centre of the stop, [`RealisticCore::chief_ray`]) meets
    /// the scene, `hit` giving the first surface point a world ray meets.
    /// The sensor moves as the lens focuses, and with it the chief ray, so
    /// this iterates (at most 8 times) until the depth of the hit from the
    /// front vertex changes by under 1e-5 of itself. Returns that depth.
    pub(crate) fn focus_at(
        &mut self,
        frame: &CameraFrame,
        q: Vec3,
        mut hit: impl FnMut(&Ray) -> Option<Vec3>,
    ) -> Result<f32, String> {
        let mut last = f32::NAN;
        for _ in 0..8 {
            let ray = self.core.chief_world_ray(frame, q).ok_or(
                "no chief ray (through the centre of the stop) gets through the lens for this pixel",
            )?;
            let p = hit(&ray)
                .ok_or("the chief ray through it (from the centre of the stop) hits no surface")?;
            let depth = frame.to_camera_point(p).z;
            if depth.is_nan() || depth <= 0.0 {
                return Err(format!(
                    "the chief ray through it hits a point behind the front vertex (depth {depth})"
                ));
            }
            self.refocus(depth)?;
            if (depth - last).abs() <= 1e-5 * depth {
                break;
            }
            last = depth;
        }
        Ok(self.core.focus_distance)
    }

    /// The aperture image to load, if the stop's shape is one.
    pub(crate) fn aperture_image(&self) -> Option<&ApertureImagePlan> {
        match &self.aperture {
            ApertureSpec::Shape(_) => None,
            ApertureSpec::Image(plan) => Some(plan),
        }
    }

    /// The lens with its stop shape; estimates the blocked fraction over a
    /// 16×12 film grid of `film` (16×16 stratified lens samples each).
    pub(crate) fn build(self, image: Option<ImageAperture>, film: &Film) -> RealisticLens {
        let aperture = match (self.aperture, image) {
            (ApertureSpec::Shape(a), _) => a,
            (ApertureSpec::Image(_), Some(img)) => Aperture::Image(Arc::new(img)),
            (ApertureSpec::Image(_), None) => unreachable!("the aperture image is loaded"),
        };
        let mut lens = RealisticLens::new(self.core, aperture);
        let (w, h) = (film.width, film.height);
        let (mut blocked, mut total) = (0u64, 0u64);
        for j in 0..12 {
            for i in 0..16 {
                let q = film.to_plane(Vec2::new(
                    (i as f32 + 0.5) / 16.0 * w as f32,
                    (j as f32 + 0.5) / 12.0 * h as f32,
                ));
                for k in 0..256 {
                    let u = Vec2::new(
                        ((k % 16) as f32 + 0.5) / 16.0,
                        ((k / 16) as f32 + 0.5) / 16.0,
                    );
                    total += 1;
                    if lens.lens_ray(q, u).is_none() {
                        blocked += 1;
                    }
                }
            }
        }
        lens.core.blocked_fraction = blocked as f64 / total as f64;
        let corner = film.to_plane(Vec2::ZERO) - film.to_plane(Vec2::new(w as f32, h as f32));
        lens.core.film_half_mm = [
            0.5 * (corner.x.abs() as f64) * lens.core.paraxial.efl_mm,
            0.5 * (corner.y.abs() as f64) * lens.core.paraxial.efl_mm,
        ];
        lens
    }
}
