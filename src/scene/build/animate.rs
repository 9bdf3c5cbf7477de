//! A frame of an animated scene: the values of [`Animation`] at frame k
//! laid over `[camera]` / `[camera.lens]` of the description, before the
//! normal validation (`load_scene_frame`). Each key written records the
//! animation key it came from, so an error in an interpolated value names
//! that key's line ([`Build::err`]).

use super::{
    Assets, Build, Camera, KeyPath, LensPlan, Plan, R, SceneDescription, SceneError, ShapeInfo,
    shapes,
};
use crate::params::AnimatedKey;
use crate::params::FlagKeys;
use crate::scene::animation::{Animation, ApertureKey, Channel, FieldKey};
use crate::scene::file::{CameraDesc, LensDesc};
use crate::scene::focus;

/// Every shape of a plan, each one's view-axis depth range (world units)
/// and the camera that saw them ([`Build::shape_depths`]).
type ShapeDepths = (Vec<ShapeInfo>, Vec<(f32, f32)>, Camera);

/// Which frame of which animation a scene is built for, and what the
/// frame's values resolved to once the shapes' depths were known.
pub(crate) struct FrameRequest<'a> {
    pub(crate) anim: &'a Animation,
    pub(crate) frame: u32,
    /// The focus distance, world units, when resolved (`focus_on` keys).
    pub(crate) focus: Option<f64>,
    /// The dolly zoom's field: `fov` (degrees) or `focal_length_mm`.
    pub(crate) dolly: Option<(FieldKey, f64)>,
}

impl Build {
    /// Writes the frame's values into `d` and records where each came
    /// from. Channels a flag gives (`--f-number` over an animated
    /// aperture) keep the flag's value, with a note. Channels that need
    /// the depths (`focus_on` keys) are left out until `req.focus` is
    /// known; then the focus of the keys and of the file is replaced.
    pub(crate) fn apply_frame(&mut self, d: &mut SceneDescription, req: &FrameRequest) {
        let a = req.anim;
        let cam = d.camera.get_or_insert_with(CameraDesc::default);
        // A lens model given by --lens-model: the animated keys of other
        // models are ignored, as the file's own are (`lens_switch`).
        let switched = self
            .flags
            .flag_of("camera.lens.model")
            .and(cam.lens.model.as_deref())
            .and_then(crate::camera::LensModel::from_name);
        let mut w = FrameWriter {
            k: req.frame,
            t: f64::from(req.frame),
            flags: &self.flags,
            switched,
            notes: Vec::new(),
            written: Vec::new(),
        };
        w.vector("camera.position", &a.position, &mut cam.position);
        w.vector("camera.look_at", &a.look_at, &mut cam.look_at);
        w.vector("camera.up", &a.up, &mut cam.up);
        w.vector("camera.lens.tilt_deg", &a.tilt_deg, &mut cam.lens.tilt_deg);
        w.vector("camera.lens.shift_mm", &a.shift_mm, &mut cam.lens.shift_mm);
        w.field(a, req.dolly, cam);
        w.aperture(a, &mut cam.lens);
        w.focus(a, req.focus, &mut cam.lens);
        let FrameWriter { notes, written, .. } = w;
        for n in notes {
            self.note(n);
        }
        self.animated = written;
        self.anim_frame = Some(req.frame);
    }
}

/// A frame's values being written into `[camera]`: the keys written, each
/// with the animation key it came from, and the notes on channels a flag
/// or the lens switch overrides.
struct FrameWriter<'f> {
    /// The frame, and its time in frames.
    k: u32,
    t: f64,
    flags: &'f FlagKeys,
    /// The lens model `--lens-model` gave, if it did.
    switched: Option<crate::camera::LensModel>,
    notes: Vec<String>,
    written: Vec<AnimatedKey>,
}

/// The description keys of the field of view, by [`FieldKey`].
const FIELD: [&str; 2] = ["camera.fov", "camera.lens.focal_length_mm"];
/// The description keys of the aperture: by [`ApertureKey`], then the one
/// both clear.
const APERTURE: [&str; 3] = [
    "camera.lens.f_number",
    "camera.lens.aperture_radius",
    "camera.lens.aperture_diameter_mm",
];
/// The description keys of the focus: the one written, then the ones it
/// clears.
const FOCUS: [&str; 3] = [
    "camera.lens.focus_distance",
    "camera.lens.focus_on",
    "camera.lens.focus_at",
];

impl FrameWriter<'_> {
    /// Whether the channel writing `keys` (its first key `first`) is
    /// overridden: by a flag giving one of them, or by `--lens-model`
    /// choosing a model without its key; a note says so.
    fn skip(&mut self, keys: &[&str], first: &KeyPath) -> bool {
        for key in keys {
            if let Some(flag) = self.flags.flag_of(key) {
                self.notes.push(format!(
                    "{flag} gives {key}: the values of {first}… are ignored for this render"
                ));
                return true;
            }
        }
        if let (Some(model), Some(key)) = (self.switched, keys[0].strip_prefix("camera.lens.")) {
            let foreign = crate::camera::LensModel::ALL
                .iter()
                .any(|m| m.keys().contains(&key));
            if foreign && !model.keys().contains(&key) {
                self.notes.push(format!(
                    "--lens-model {}: the animated {key} ({first}…) does not apply to it and is ignored",
                    model.name()
                ));
                return true;
            }
        }
        false
    }

    /// Records that `key` was written from channel source `c` (the key at
    /// or before the frame, and the next one when interpolated).
    fn record(&mut self, key: &str, c: (&KeyPath, Option<&KeyPath>)) {
        let k = self.k;
        let why = match c.1 {
            Some(next) => format!("frame {k}, interpolated between {} and {next}", c.0),
            None => format!("frame {k}, from {}", c.0),
        };
        self.record_why(key, c.0, why);
    }

    fn record_why(&mut self, key: &str, src: &KeyPath, why: String) {
        self.written.push(AnimatedKey {
            key: key.to_string(),
            source: src.clone(),
            why,
        });
    }

    /// A vector channel (position, look-at, up, tilt, shift) into `slot`.
    fn vector<const N: usize>(
        &mut self,
        name: &str,
        c: &Channel<[f64; N]>,
        slot: &mut Option<[f64; N]>,
    ) {
        if c.keys.is_empty() || self.skip(&[name], &c.keys[0].2) {
            return;
        }
        *slot = Some(c.at(self.t, |v| *v));
        self.record(name, c.source(self.t));
    }

    /// The field of view: the animated one, or the dolly zoom's.
    fn field(&mut self, a: &Animation, dolly: Option<(FieldKey, f64)>, cam: &mut CameraDesc) {
        if let Some((key, c)) = &a.field
            && !self.skip(&FIELD, &c.keys[0].2)
        {
            let v = c.at(self.t, |v| [*v])[0];
            set_field(cam, *key, v);
            self.record(
                FIELD[(*key == FieldKey::FocalLengthMm) as usize],
                c.source(self.t),
            );
        }
        if let (Some((key, v)), Some((_, path))) = (dolly, &a.dolly_subject)
            && !self.skip(&FIELD, path)
        {
            set_field(cam, key, v);
            let why = format!("frame {}, the dolly zoom's field of view", self.k);
            self.record_why(FIELD[(key == FieldKey::FocalLengthMm) as usize], path, why);
        }
    }

    /// The aperture, as the spelling its keys use (the other cleared).
    fn aperture(&mut self, a: &Animation, l: &mut LensDesc) {
        let Some((key, c)) = &a.aperture else {
            return;
        };
        if self.skip(&APERTURE, &c.keys[0].2) {
            return;
        }
        let v = c.at(self.t, |v| [*v])[0];
        l.aperture_diameter_mm = None;
        match key {
            ApertureKey::FNumber => {
                l.f_number = Some(v);
                l.aperture_radius = None;
            }
            ApertureKey::ApertureRadius => {
                l.aperture_radius = Some(v);
                l.f_number = None;
            }
        }
        let name = APERTURE[(*key == ApertureKey::ApertureRadius) as usize];
        self.record(name, c.source(self.t));
    }

    /// The focus distance: `focus` once resolved from the depths, else
    /// the distance keys' value (the file's `focus_on` and `focus_at`
    /// cleared).
    fn focus(&mut self, a: &Animation, focus: Option<f64>, l: &mut LensDesc) {
        if a.focus.keys.is_empty() || self.skip(&FOCUS, &a.focus.keys[0].2) {
            return;
        }
        let value = match focus {
            Some(v) => Some(v),
            None => a.focus_at(self.t, |_, _| Err(())).ok().flatten(),
        };
        l.focus_on = None;
        l.focus_at = None;
        // Until the depths are known, the default focus (the look-at
        // distance) stands in.
        l.focus_distance = value;
        if value.is_some() {
            self.record(FOCUS[0], a.focus.source(self.t));
        }
    }
}

/// Sets the field of view as `key`, clearing the other spelling.
fn set_field(cam: &mut CameraDesc, key: FieldKey, v: f64) {
    match key {
        FieldKey::Fov => {
            cam.fov = Some(v);
            cam.lens.focal_length_mm = None;
        }
        FieldKey::FocalLengthMm => {
            cam.lens.focal_length_mm = Some(v);
            cam.fov = None;
        }
    }
}

impl Build {
    /// The validated `[animation]` and the frame to build (`frame`, or 0),
    /// `None` for a scene without one. A frame asked of a scene without
    /// `[animation]`, or past its last frame, is an error.
    pub(crate) fn animation(
        &self,
        d: &SceneDescription,
        frame: Option<u32>,
    ) -> R<Option<(Animation, u32)>> {
        let Some(desc) = &d.animation else {
            return match frame {
                None => Ok(None),
                Some(k) => Err(SceneError {
                    file: self.file.clone(),
                    position: None,
                    key: None,
                    message: format!(
                        "--frame {k}: the scene has no [animation] (only an animated scene has frames)"
                    ),
                }),
            };
        };
        let anim = Animation::from_desc(desc).map_err(|(p, m)| self.err(&p, m))?;
        let k = frame.unwrap_or(0);
        if k >= anim.frames {
            return Err(SceneError {
                file: self.file.clone(),
                position: None,
                key: None,
                message: format!(
                    "--frame {k}: the animation has frames 0 to {} ([animation] frames = {})",
                    anim.frames - 1,
                    anim.frames
                ),
            });
        }
        Ok(Some((anim, k)))
    }

    /// The frame's values that need the shapes' depths as its camera sees
    /// them: the focus distance of `focus_on` keys (each shape's nearest
    /// view-axis depth at this frame, then interpolated as distances) and
    /// the dolly zoom's field of view, `f(k) = f(0)·d(k)/d(0)` with `d` the
    /// middle of the subject's depth range (frame 0's camera built from
    /// `base` for `d(0)`).
    pub(super) fn resolve_frame<'a>(
        &mut self,
        a: &'a Animation,
        k: u32,
        base: &SceneDescription,
        plan: Plan,
        assets: &Assets,
    ) -> R<FrameRequest<'a>> {
        let realistic = matches!(plan.camera.lens, LensPlan::Realistic(_));
        let (shapes_k, dk, cam_k) = self.shape_depths(plan, assets)?;
        let focus = a.focus_at(f64::from(k), |target, path| {
            // A name that names nothing is the key's error at every frame.
            focus::shapes_named(&shapes_k, &target.name).map_err(|m| self.err(path, m))?;
            focus::focus_depth(&shapes_k, &dk, &|p| cam_k.depth(p), target)
                .map(f64::from)
                .map_err(|m| self.err(path, format!("at frame {k}, {m}")))
        })?;
        let mut dolly = None;
        if let Some((subject, path)) = &a.dolly_subject {
            if realistic {
                return Err(self.err(
                    path,
                    "the dolly zoom changes the focal length; a realistic lens's focal length is its prescription's",
                ));
            }
            let mut d0 = base.clone();
            let req0 = FrameRequest {
                anim: a,
                frame: 0,
                focus: None,
                dolly: None,
            };
            self.apply_frame(&mut d0, &req0);
            let plan0 = self.validate(&d0)?;
            let (shapes0, depths0, camera0) = self.shape_depths(plan0, assets)?;
            let mid = |shapes: &[ShapeInfo], d: &[(f32, f32)]| {
                focus::depth_range_of(shapes, d, subject)
                    .map(|(n, f)| 0.5 * (f64::from(n) + f64::from(f)))
                    .map_err(|m| self.err(path, m))
            };
            let (m0, mk) = (mid(&shapes0, &depths0)?, mid(&shapes_k, &dk)?);
            for (f, m) in [(0, m0), (k, mk)] {
                if m.is_nan() || m <= 0.0 {
                    return Err(self.err(
                        path,
                        format!("at frame {f}, the centre of shape '{subject}' is not in front of the camera (depth {m})"),
                    ));
                }
            }
            let cam0 = base.camera.as_ref();
            dolly = Some(match cam0.and_then(|c| c.lens.focal_length_mm) {
                Some(f0) => (FieldKey::FocalLengthMm, f0 * mk / m0),
                None => {
                    let tan0 = f64::from(camera0.tan_half_fov_y());
                    (FieldKey::Fov, 2.0 * (tan0 * m0 / mk).atan().to_degrees())
                }
            });
        }
        Ok(FrameRequest {
            anim: a,
            frame: k,
            focus,
            dolly,
        })
    }

    /// Every shape of `plan` (imported files expanded into their parts),
    /// each one's view-axis depth range as the plan's provisional camera
    /// sees it, and that camera: what `focus_on` keys and the dolly zoom
    /// resolve their names against.
    fn shape_depths(&self, mut plan: Plan, assets: &Assets) -> R<ShapeDepths> {
        self.expand_imports(&mut plan, &assets.imported)?;
        let cam = Self::provisional_camera(&plan.camera);
        let depths = plan
            .shapes
            .iter()
            .map(|s| shapes::shape_depth_range(&cam, s, assets))
            .collect();
        let infos = plan.shapes.into_iter().map(|s| s.info).collect();
        Ok((infos, depths, cam))
    }
}
