//! The mouse buttons as a stream of presses and releases (feature
//! `viewer`), so that a click shorter than one frame is still a click.
//!
//! minifb reports a button's state when the window is updated: a press
//! and release between two updates (a quick click, a touchpad tap) leaves
//! the state as it was and is lost. On X11 the viewer therefore lays an
//! input-only child window over minifb's, on a connection of its own
//! (x11rb's pure-Rust protocol), and selects the button events there: the
//! X server delivers each press and release (the wheel is buttons 4 and 5)
//! to that window, in order, with its position. minifb still reads the
//! keys and the pointer position (it queries the pointer), and gets no
//! button events, so nothing is counted twice.
//!
//! Where this cannot be set up (Wayland, no X connection, a failed
//! request) [`Pointer::of`] returns `None` and the window polls minifb's
//! button state as before (docs/viewer.md).

use raw_window_handle::{HasWindowHandle, RawWindowHandle};
use x11rb::connection::Connection;
use x11rb::protocol::Event;
use x11rb::protocol::xproto::{
    ButtonPressEvent, ConnectionExt, CreateWindowAux, EventMask, KeyButMask, WindowClass,
};
use x11rb::rust_connection::RustConnection;

/// A mouse button's press or release, film pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ButtonEvent {
    /// X11's button number: 1 left, 2 middle, 3 right, 4 and 5 the wheel
    /// (away from and towards the user).
    pub button: u8,
    /// Pressed (`true`) or released.
    pub down: bool,
    /// Position in the window, pixels from its top-left corner.
    pub x: f32,
    pub y: f32,
    /// Shift and Ctrl held at the event.
    pub shift: bool,
    pub ctrl: bool,
}

/// The input-only window over minifb's and its connection.
pub struct Pointer {
    conn: RustConnection,
}

/// Why the button events cannot be had.
type PointerError = Box<dyn std::error::Error>;

impl Pointer {
    /// The button events of minifb's `window` (`width × height` pixels):
    /// on X11 an input-only child covering it; `None` elsewhere or when
    /// the X server refuses (said once on stderr).
    pub fn of(window: &impl HasWindowHandle, width: u32, height: u32) -> Option<Pointer> {
        let id = window.window_handle().ok().and_then(|h| match h.as_raw() {
            RawWindowHandle::Xlib(h) => u32::try_from(h.window).ok(),
            RawWindowHandle::Xcb(h) => Some(h.window.get()),
            _ => None,
        })?;
        match Self::cover(id, width, height) {
            Ok(p) => Some(p),
            Err(e) => {
                eprintln!(
                    "dofray view: cannot read the mouse buttons as events ({e}); a click shorter than a frame may be missed"
                );
                None
            }
        }
    }

    fn cover(parent: u32, width: u32, height: u32) -> Result<Pointer, PointerError> {
        let (conn, _screen) = x11rb::connect(None)?;
        let id = conn.generate_id()?;
        let clamp = |v: u32| u16::try_from(v.max(1)).unwrap_or(u16::MAX);
        let aux =
            CreateWindowAux::new().event_mask(EventMask::BUTTON_PRESS | EventMask::BUTTON_RELEASE);
        conn.create_window(
            0, // depth: an input-only window has none
            id,
            parent,
            0,
            0,
            clamp(width),
            clamp(height),
            0,
            WindowClass::INPUT_ONLY,
            0, // visual: the parent's
            &aux,
        )?
        .check()?;
        conn.map_window(id)?.check()?;
        Ok(Pointer { conn })
    }

    /// The button events since the last call, in the order they happened.
    /// A broken connection ends the stream (what came before is kept).
    pub fn drain(&self) -> Vec<ButtonEvent> {
        let mut out = Vec::new();
        while let Ok(Some(e)) = self.conn.poll_for_event() {
            match e {
                Event::ButtonPress(b) => out.push(button_event(&b, true)),
                Event::ButtonRelease(b) => out.push(button_event(&b, false)),
                _ => {}
            }
        }
        out
    }
}

/// A press (`down`) or release as a [`ButtonEvent`] (X11 sends both as
/// the same structure).
fn button_event(b: &ButtonPressEvent, down: bool) -> ButtonEvent {
    ButtonEvent {
        button: b.detail,
        down,
        x: f32::from(b.event_x),
        y: f32::from(b.event_y),
        shift: b.state.contains(KeyButMask::SHIFT),
        ctrl: b.state.contains(KeyButMask::CONTROL),
    }
}
