//! The viewer's window (minifb, feature `viewer`): turns minifb's keys and
//! mouse into [`Event`]s for the [`Viewer`] core and shows what it
//! composes. While the image refines the window is redrawn at
//! [`RENDER_FPS`]; once converged (or while the window is not the active
//! one and nothing changes) it only polls for input at [`IDLE_POLL`], and
//! the render worker blocks on its channel: no CPU is spent.

use super::Viewer;
use super::input::{Effect, Event, Key, Mouse};
use super::pointer::Pointer;
use super::visible::{self, Visibility};
use crate::camera::LensModel;
use minifb::{InputCallback, Key as MKey, MouseButton, MouseMode, Window, WindowOptions};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::{Duration, Instant};

/// Redraw rate while rendering, frames per second.
pub const RENDER_FPS: u64 = 30;

/// Input poll interval when nothing renders.
pub const IDLE_POLL: Duration = Duration::from_millis(30);

/// Poll interval while the window is hidden (the visibility query's own
/// interval, [`visible::POLL`]).
pub const HIDDEN_POLL: Duration = visible::POLL;

/// Why the window could not be shown.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// Neither `DISPLAY` nor `WAYLAND_DISPLAY` is set.
    #[error(
        "no display: neither DISPLAY nor WAYLAND_DISPLAY is set, so `dofray view` cannot open a window (use `dofray render` to render to a file)"
    )]
    NoDisplay,
    /// minifb could not open the window.
    #[error(
        "cannot open a window on the display ({display}): {reason} (use `dofray render` to render to a file)"
    )]
    Open { display: String, reason: String },
}

/// The display the environment names (`DISPLAY`, else `WAYLAND_DISPLAY`).
pub fn display_name() -> Option<String> {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .filter_map(|v| {
            std::env::var(v)
                .ok()
                .filter(|s| !s.is_empty())
                .map(|s| format!("{v}={s}"))
        })
        .next()
}

/// Opens the window for `viewer` (film-sized); errors name what is missing.
pub fn open_window(width: u32, height: u32) -> Result<Window, WindowError> {
    let display = display_name().ok_or(WindowError::NoDisplay)?;
    let opts = WindowOptions::default();
    // minifb reports most failures as errors; a panic inside the backend
    // (a broken display library) is turned into the same error.
    let made = std::panic::catch_unwind(|| {
        Window::new("dofray view", width as usize, height as usize, opts)
    });
    match made {
        Ok(Ok(w)) => Ok(w),
        Ok(Err(e)) => Err(WindowError::Open {
            display,
            reason: e.to_string(),
        }),
        Err(_) => Err(WindowError::Open {
            display,
            reason: "the window library failed".into(),
        }),
    }
}

/// Key presses as minifb reports them, collected between two updates (a
/// press and release within one update is still seen).
struct Presses(Rc<RefCell<Vec<MKey>>>);

impl InputCallback for Presses {
    fn add_char(&mut self, _uni_char: u32) {}
    fn set_key_state(&mut self, key: MKey, state: bool) {
        if state {
            self.0.borrow_mut().push(key);
        }
    }
}

/// The viewer key of a minifb key (`shift` held: `?` is shift-`/`).
fn key_of(k: MKey, shift: bool) -> Option<Key> {
    Some(match k {
        MKey::LeftBracket => Key::StopDown,
        MKey::RightBracket => Key::StopUp,
        MKey::Key0 | MKey::NumPad0 => Key::Pinhole,
        MKey::Comma => Key::FocusNearer,
        MKey::Period => Key::FocusFarther,
        MKey::Key1 | MKey::NumPad1 => Key::Model(LensModel::Pinhole),
        MKey::Key2 | MKey::NumPad2 => Key::Model(LensModel::Thin),
        MKey::Key3 | MKey::NumPad3 => Key::Model(LensModel::ImagePlane),
        MKey::J => Key::Jitter,
        MKey::S => Key::Sampler,
        MKey::B => Key::Aperture,
        MKey::V => Key::ViewMode,
        MKey::R => Key::Reset,
        MKey::P => Key::Save,
        MKey::W => Key::WriteScene,
        MKey::Escape | MKey::Q => Key::Quit,
        MKey::H => Key::Help,
        MKey::Slash if shift => Key::Help,
        MKey::Tab => Key::Hud,
        MKey::N if shift => Key::PreviousFrame,
        MKey::N => Key::NextFrame,
        MKey::D => Key::Denoise,
        _ => return None,
    })
}

/// One frame's input: the key presses, then the pointer's buttons,
/// wheel and drag, in order. The cursor's pixel is kept in
/// `viewer.cursor` (`dirty` when it moved).
fn frame_events(
    window: &Window,
    presses: &RefCell<Vec<MKey>>,
    pointer: Option<&Pointer>,
    mouse: &mut Mouse,
    viewer: &mut Viewer,
    dirty: &mut bool,
) -> Vec<Event> {
    let shift = window.is_key_down(MKey::LeftShift) || window.is_key_down(MKey::RightShift);
    let ctrl = window.is_key_down(MKey::LeftCtrl) || window.is_key_down(MKey::RightCtrl);
    let mut events = Vec::new();
    for k in presses.borrow_mut().drain(..) {
        if let Some(key) = key_of(k, shift) {
            events.push(Event::Key(key));
        }
    }
    let pos = window.get_mouse_pos(MouseMode::Discard);
    if let Some(p) = pos {
        let c = (p.0.max(0.0) as u32, p.1.max(0.0) as u32);
        if viewer.cursor != Some(c) {
            viewer.cursor = Some(c);
            *dirty = true;
        }
    }
    pointer_events(window, pointer, mouse, pos, (shift, ctrl), &mut events);
    if let Some(p) = pos {
        mouse.moved(p, &mut events);
    }
    events
}

/// The pointer's buttons and wheel since the last frame: every press and
/// release from the X11 pointer window when there is one, else minifb's
/// state at this update. `keys` are (shift, ctrl) held.
fn pointer_events(
    window: &Window,
    pointer: Option<&Pointer>,
    mouse: &mut Mouse,
    pos: Option<(f32, f32)>,
    keys: (bool, bool),
    events: &mut Vec<Event>,
) {
    let (shift, ctrl) = keys;
    match pointer {
        // Every press and release, in order (a click shorter than a
        // frame included), then the drag to where the pointer is now.
        Some(ptr) => {
            for b in ptr.drain() {
                match b.button {
                    1 | 3 => mouse.button(b.down, b.button == 3 || b.shift, (b.x, b.y), events),
                    4 | 5 if b.down => events.push(Event::Wheel {
                        steps: if b.button == 4 { 1.0 } else { -1.0 },
                        ctrl: b.ctrl,
                    }),
                    _ => {}
                }
            }
        }
        // minifb's state at this update.
        None => {
            let left = window.get_mouse_down(MouseButton::Left);
            let right = window.get_mouse_down(MouseButton::Right);
            if let Some(p) = pos
                && (left || right) != mouse.held()
            {
                mouse.button(left || right, right || shift, p, events);
            }
            if let Some((_, dy)) = window.get_scroll_wheel()
                && dy != 0.0
            {
                events.push(Event::Wheel {
                    steps: dy.signum() as f64,
                    ctrl,
                });
            }
        }
    }
}

/// Runs the window until the user quits or closes it.
pub fn run(mut viewer: Viewer) -> Result<(), WindowError> {
    let (w, h) = viewer.size();
    let mut window = open_window(w, h)?;
    let presses = Rc::new(RefCell::new(Vec::new()));
    window.set_input_callback(Box::new(Presses(presses.clone())));
    let pointer = Pointer::of(&window, w, h);
    let mut mouse = Mouse::default();
    let mut dirty = true;
    let frame_time = Duration::from_millis(1000 / RENDER_FPS);
    let mut visibility = Visibility::of(&window);
    while window.is_open() {
        let t0 = Instant::now();
        // Hidden: the render waits between tiles, nothing is drawn, and
        // only the window's events (a close) and frames are taken in.
        let hidden = visibility.hidden();
        if hidden != viewer.paused() {
            viewer.set_paused(hidden);
            dirty = true;
        }
        if hidden {
            presses.borrow_mut().clear();
            viewer.poll();
            window.update();
            std::thread::sleep(HIDDEN_POLL);
            continue;
        }
        let events = frame_events(
            &window,
            &presses,
            pointer.as_ref(),
            &mut mouse,
            &mut viewer,
            &mut dirty,
        );
        for e in events {
            match viewer.event(e) {
                Effect::Quit => return Ok(()),
                Effect::Nothing => {}
                Effect::Restart
                | Effect::Redraw
                | Effect::Save
                | Effect::WriteScene
                | Effect::StepFrame(_)
                | Effect::Refused(_) => dirty = true,
            }
        }
        // While rendering, redraw at the full rate (the HUD's progress and
        // the cursor readout stay live); once converged, only on a change.
        dirty |= viewer.poll() | viewer.busy();
        if dirty {
            let buf = viewer.compose();
            if let Err(e) = window.update_with_buffer(&buf, w as usize, h as usize) {
                return Err(WindowError::Open {
                    display: display_name().unwrap_or_default(),
                    reason: e.to_string(),
                });
            }
            dirty = false;
        } else {
            window.update();
        }
        let budget = if viewer.busy() { frame_time } else { IDLE_POLL };
        if let Some(rest) = budget.checked_sub(t0.elapsed()) {
            std::thread::sleep(rest);
        }
    }
    Ok(())
}
