//! Input events → parameter changes. Window-independent: the window loop
//! translates its backend's keys and mouse into [`Event`]s, and
//! [`handle`] changes the [`ViewState`] and says what follows
//! ([`Effect`]). Every change of what is rendered is [`Effect::Restart`].

use super::state::{
    ApertureChoice, DEFAULT_F_NUMBER, FOCUS_STEP, SAMPLERS, THIRD_STOP, VIEW_QUALITY, ViewState,
    cycle,
};
use crate::camera::{LensModel, Sensor};
use glam::{DQuat, DVec3};

/// The viewer's key map, `(input, what it does)`, in the order shown: the
/// source of the help box ([`super::help_lines`], `?` / `H`) and of the
/// first two columns of docs/viewer.md's key table (a unit test compares
/// them, backticks aside).
pub const KEY_MAP: &[(&str, &str)] = &[
    ("left click", "focus on that pixel"),
    ("[ / ]", "aperture one third of a stop smaller / larger"),
    ("0", "pinhole"),
    ("wheel or , / .", "focus nearer / farther"),
    ("1 2 3", "pinhole, thin lens, image-plane model"),
    ("J", "image-plane grid jitter on/off"),
    ("S", "next sampler"),
    ("B", "next aperture shape"),
    (
        "V",
        "next view mode (beauty, depth, signed CoC, focus peaking)",
    ),
    ("drag", "orbit the camera around look_at"),
    ("shift-drag, right-drag", "pan"),
    ("ctrl-wheel", "dolly towards / away from look_at"),
    ("R", "back to the scene's camera and lens"),
    ("P", "save the current image"),
    ("W", "write the current camera and lens into NAME.view.toml"),
    ("N / shift-N", "next / previous frame of an animated scene"),
    ("D", "denoised display on/off"),
    ("Tab", "HUD on/off"),
    ("?, H", "this key map"),
    ("Esc, Q", "quit"),
];

/// The keys the viewer uses (which key is which: [`KEY_MAP`]; the
/// window's `key_of` maps them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    /// Aperture one third of a stop smaller.
    StopDown,
    /// Aperture one third of a stop larger.
    StopUp,
    /// Pinhole.
    Pinhole,
    /// Focus nearer.
    FocusNearer,
    /// Focus farther.
    FocusFarther,
    /// Pinhole, thin lens or image-plane model.
    Model(LensModel),
    /// Image-plane grid jitter on/off.
    Jitter,
    /// Next sampler.
    Sampler,
    /// Next aperture shape.
    Aperture,
    /// Next view mode.
    ViewMode,
    /// Back to the scene's camera and lens.
    Reset,
    /// Save the image.
    Save,
    /// Write the camera and lens into `NAME.view.toml`.
    WriteScene,
    /// Quit.
    Quit,
    /// The key map on/off.
    Help,
    /// The HUD on/off.
    Hud,
    /// The next frame of an animated scene.
    NextFrame,
    /// The previous frame.
    PreviousFrame,
    /// The denoised display on/off.
    Denoise,
}

/// One input event, in film pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    Key(Key),
    /// Left click at film position `(x, y)`, pixels.
    Click {
        x: f64,
        y: f64,
    },
    /// Mouse wheel: `steps` > 0 away from the user (farther); with `ctrl`
    /// it dollies instead (> 0 towards `look_at`).
    Wheel {
        steps: f64,
        ctrl: bool,
    },
    /// Mouse drag by `(dx, dy)` pixels: orbit, or pan when `pan` (shift-
    /// or right-drag).
    Drag {
        dx: f64,
        dy: f64,
        pan: bool,
    },
}

/// What follows an event.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Nothing changed.
    Nothing,
    /// The image is to be rendered again from zero samples.
    Restart,
    /// Only the display changed (view mode, HUD, help).
    Redraw,
    Save,
    WriteScene,
    Quit,
    /// The event could not be applied (shown in the HUD).
    Refused(String),
    /// Show the frame this many frames on (wrapping around) of an animated
    /// scene: the caller's ([`super::Viewer::event`] builds it).
    StepFrame(i32),
}

/// Mouse travel (pixels) below which a press and release is a click, not a
/// drag.
pub const CLICK_SLOP_PX: f32 = 3.0;

/// Mouse buttons and motion → [`Event`]s: a press and its release with
/// less than [`CLICK_SLOP_PX`] of travel is a click at the press (however
/// short: the two may arrive together), a press with more travel drags
/// (orbit, or pan with the right button or shift). Window-independent: the
/// window feeds it the button transitions in order and the pointer
/// position each frame.
#[derive(Clone, Debug, Default)]
pub struct Mouse {
    /// Where the held button went down, and whether it pans.
    press: Option<((f32, f32), bool)>,
    /// The last position a drag reported.
    last: Option<(f32, f32)>,
    dragged: bool,
}

impl Mouse {
    /// Whether a button is held.
    pub fn held(&self) -> bool {
        self.press.is_some()
    }

    /// A press (`down`) or release of the left (`pan` false) or right /
    /// shift-held (`pan` true) button at `at`.
    pub fn button(&mut self, down: bool, pan: bool, at: (f32, f32), out: &mut Vec<Event>) {
        if down {
            if self.press.is_none() {
                self.press = Some((at, pan));
                self.last = Some(at);
                self.dragged = false;
            }
            return;
        }
        if let Some((start, pan)) = self.press.take() {
            self.moved(at, out);
            if !self.dragged && !pan {
                out.push(Event::Click {
                    x: start.0 as f64,
                    y: start.1 as f64,
                });
            }
        }
    }

    /// The pointer is at `at`: a held button past the slop drags.
    pub fn moved(&mut self, at: (f32, f32), out: &mut Vec<Event>) {
        let (Some((start, pan)), Some(l)) = (self.press, self.last) else {
            return;
        };
        let moved = (at.0 - start.0).hypot(at.1 - start.1) > CLICK_SLOP_PX;
        if (moved || self.dragged) && at != l {
            self.dragged = true;
            out.push(Event::Drag {
                dx: (at.0 - l.0) as f64,
                dy: (at.1 - l.1) as f64,
                pan,
            });
            self.last = Some(at);
        }
    }
}

/// Orbit speed, radians per pixel of drag.
pub const ORBIT_RAD_PER_PX: f64 = 0.005;
/// Pan speed, fraction of the distance to `look_at` per pixel of drag.
pub const PAN_PER_PX: f64 = 0.002;
/// Dolly factor per wheel step: the distance to `look_at` is multiplied by
/// this for each step towards it.
pub const DOLLY_STEP: f64 = 0.9;

/// Applies `event` to `state`. `initial` is the scene's own state (`R`),
/// `sensor` the camera's (the f-number of a pinhole scene opened to a
/// lens), `focus_at` the autofocus of a click (focus distance of the
/// surface under a pixel, [`super::pick::focus_at`]).
pub fn handle(
    state: &mut ViewState,
    initial: &ViewState,
    sensor: &Sensor,
    event: Event,
    focus_at: &dyn Fn(u32, u32) -> Result<f64, String>,
) -> Effect {
    match event {
        Event::Key(k) => key(state, initial, sensor, k),
        Event::Click { x, y } => {
            if x < 0.0 || y < 0.0 {
                return Effect::Nothing;
            }
            match focus_at(x as u32, y as u32) {
                Ok(f) => change(state, |s| s.focus_distance = f),
                Err(e) => Effect::Refused(e),
            }
        }
        Event::Wheel { steps, ctrl: false } => {
            change(state, |s| s.focus_distance *= FOCUS_STEP.powf(steps))
        }
        Event::Wheel { steps, ctrl: true } => change(state, |s| {
            let p = &mut s.placement;
            let off = p.position - p.look_at;
            p.position = p.look_at + off * DOLLY_STEP.powf(steps);
        }),
        Event::Drag { dx, dy, pan } => {
            if dx == 0.0 && dy == 0.0 {
                return Effect::Nothing;
            }
            change(state, |s| drag(s, dx, dy, pan))
        }
    }
}

/// A key press ([`KEY_MAP`]).
fn key(state: &mut ViewState, initial: &ViewState, sensor: &Sensor, k: Key) -> Effect {
    match k {
        Key::StopDown | Key::StopUp => {
            if open_lens(state, initial, sensor) {
                // One third of a stop: N × 2^(±1/6), r = f/(2N).
                if k == Key::StopDown {
                    state.aperture_radius /= THIRD_STOP;
                } else {
                    state.aperture_radius *= THIRD_STOP;
                }
            }
            Effect::Restart
        }
        Key::Pinhole => change(state, |s| s.model = LensModel::Pinhole),
        Key::FocusNearer => change(state, |s| s.focus_distance /= FOCUS_STEP),
        Key::FocusFarther => change(state, |s| s.focus_distance *= FOCUS_STEP),
        Key::Model(m) => change(state, |s| {
            if m != LensModel::Pinhole && s.model == LensModel::Pinhole {
                open_lens(s, initial, sensor);
            }
            s.model = m
        }),
        Key::Jitter => jitter(state),
        Key::Sampler => sampler(state),
        Key::Aperture => aperture(state),
        Key::ViewMode => {
            state.view_mode = state.view_mode.next();
            Effect::Redraw
        }
        Key::Reset => {
            *state = state.with_display_of(initial);
            Effect::Restart
        }
        // Display only: the passes carry the guides either way
        // ([`super::schedule::GUIDE_AOVS`]). On, at the scene's quality
        // (`[render] denoise`), else the viewer's.
        Key::Denoise => {
            state.denoise = match state.denoise {
                Some(_) => None,
                None => Some(initial.denoise.unwrap_or(VIEW_QUALITY)),
            };
            Effect::Redraw
        }
        Key::Save => Effect::Save,
        Key::WriteScene => Effect::WriteScene,
        Key::Quit => Effect::Quit,
        Key::Help => {
            state.help = !state.help;
            Effect::Redraw
        }
        Key::Hud => {
            state.hud = !state.hud;
            Effect::Redraw
        }
        Key::NextFrame => Effect::StepFrame(1),
        Key::PreviousFrame => Effect::StepFrame(-1),
    }
}

/// Opens a pinhole to a lens: the scene's own model, or a thin lens at
/// f/[`DEFAULT_F_NUMBER`] for a pinhole scene. `true` if the lens was
/// open already.
fn open_lens(s: &mut ViewState, initial: &ViewState, sensor: &Sensor) -> bool {
    if s.model == LensModel::Pinhole {
        s.model = if initial.model == LensModel::Pinhole {
            LensModel::Thin
        } else {
            initial.model
        };
        if initial.model == LensModel::Pinhole {
            s.aperture_radius = sensor.aperture_radius_for(DEFAULT_F_NUMBER as f32) as f64;
        }
        false
    } else {
        true
    }
}

/// `J`: the image-plane model's grid, jittered or not.
fn jitter(state: &mut ViewState) -> Effect {
    if state.model != LensModel::ImagePlane {
        return Effect::Refused("J: jitter applies to the image-plane model (3)".into());
    }
    state.jitter = !state.jitter;
    Effect::Restart
}

/// `S`: the next sampler (not for the image-plane model, whose grid is
/// its sampler).
fn sampler(state: &mut ViewState) -> Effect {
    if state.model == LensModel::ImagePlane {
        return Effect::Refused(
            "S: the image-plane model's sampler follows J (stratified with jitter, uniform without)"
                .into(),
        );
    }
    change(state, |s| s.sampler = cycle(&SAMPLERS, s.sampler))
}

/// `B`: the thin lens's next aperture shape.
fn aperture(state: &mut ViewState) -> Effect {
    if state.model != LensModel::Thin {
        return Effect::Refused(
            "B: aperture shapes apply to the thin lens (2); the image-plane model's is square"
                .into(),
        );
    }
    state.aperture = Some(match state.aperture {
        None => ApertureChoice::ALL[0],
        Some(a) => cycle(&ApertureChoice::ALL, a),
    });
    Effect::Restart
}

/// A drag of `(dx, dy)` pixels: orbit about the look-at point, or pan
/// (`pan`) in the image plane, in proportion to the distance.
fn drag(s: &mut ViewState, dx: f64, dy: f64, pan: bool) {
    let p = &mut s.placement;
    let off = p.position - p.look_at;
    let up = p.up.normalize_or(DVec3::Y);
    let forward = (-off).normalize_or(DVec3::NEG_Z);
    let right = forward.cross(up).normalize_or(DVec3::X);
    let cam_up = right.cross(forward);
    if pan {
        let d = (right * -dx + cam_up * dy) * PAN_PER_PX * off.length();
        p.position += d;
        p.look_at += d;
    } else {
        let yaw = DQuat::from_axis_angle(up, -dx * ORBIT_RAD_PER_PX);
        let mut o = yaw * off;
        // Pitch about the camera's right axis, stopping short of
        // the poles (where `up` and the view axis would meet).
        let pitched = DQuat::from_axis_angle(yaw * right, -dy * ORBIT_RAD_PER_PX) * o;
        if pitched.normalize().dot(up).abs() < 0.99 {
            o = pitched;
        }
        p.position = p.look_at + o;
    }
}

/// Applies `f`; [`Effect::Restart`] if the state changed.
fn change(state: &mut ViewState, f: impl FnOnce(&mut ViewState)) -> Effect {
    let before = state.clone();
    f(state);
    if *state == before {
        Effect::Nothing
    } else {
        Effect::Restart
    }
}
