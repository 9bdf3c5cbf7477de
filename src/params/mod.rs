//! The parameter layer: how every kind reads its own keys. At the bottom
//! of the stack (beside `io` and `sampling`), so that cameras, shapes,
//! materials, lights and importers read their parameters without
//! reaching up into `scene`.
//!
//! - `KeyPath` names a value (`shapes[2].radius`), `Locator` finds it
//!   in the file text (line and column).
//! - `Ctx` is the key-addressed view of one scene being built, in the
//!   spirit of pbrt-v4's `ParameterDictionary`: the checked readers
//!   (`Ctx::positive`, `Ctx::kind`, …), each value's `Origin` (the
//!   file's line and column, the flag that gave it, or the default), and
//!   errors located at that origin (`Ctx::err`) with "did you mean".
//! - `Kind` is the one way a kind name (`type = "…"`, `model = "…"`)
//!   becomes an enum.
//! - `value` holds the serde value types every kind's keys share.

pub mod error;
mod locate;
mod read;
#[cfg(test)]
mod tests;
pub mod value;

pub use error::SceneError;
pub(crate) use error::{did_you_mean, show};
pub use locate::{KeyPath, Locator};
use std::path::PathBuf;

/// The result of reading a parameter: the value, or an error located at
/// its origin.
pub(crate) type R<T> = Result<T, SceneError>;

/// Largest accepted image side, pixels.
pub const MAX_IMAGE_SIDE: i64 = 32_768;
/// Largest accepted image, pixels (`2²⁶` ≈ 67 Mpixel).
pub const MAX_IMAGE_PIXELS: i64 = 1 << 26;
/// Largest distance of any geometry or camera point from the origin in any
/// coordinate, world units.
pub const MAX_WORLD_COORD: f32 = 1e15;

/// Where a scene value came from: the one provenance query of scene
/// building ([`Ctx::origin`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Origin {
    /// Given on the command line by this flag.
    Flag(&'static str),
    /// Written in the scene file, at this 1-based (line, column) when
    /// known, even if a flag then cleared it (`--f-number` clears
    /// `aperture_radius`).
    File(Option<(usize, usize)>),
    /// Given by neither: the default applies.
    Default,
}

/// A closed set of kinds named by a scene key (`type = "..."`): each
/// parsed once, and every match over them exhaustive.
pub(crate) trait Kind: Copy + Sized + 'static {
    /// Every accepted name, aliases included, in the order error messages
    /// list them.
    const NAMES: &'static [&'static str];
    /// The kind a name (or alias) stands for.
    fn from_name(name: &str) -> Option<Self>;
    /// The kind's own name.
    fn name(self) -> &'static str;
}

/// Which keys the command line gave, each with its flag: what
/// `Ctx::origin` asks. Built by the scene's overrides layer.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FlagKeys(pub(crate) Vec<(String, &'static str)>);

impl FlagKeys {
    /// The flag that gave `key` (a key path such as `film.width`), or an
    /// array or table holding it (`camera.lens.focus_at[0]` was given by
    /// `--focus-at`, `render.adaptive.min_spp` by `--adaptive`); `None`
    /// when no flag did.
    pub fn flag_of(&self, key: &str) -> Option<&'static str> {
        self.0
            .iter()
            .find(|(k, _)| {
                key == *k
                    || key
                        .strip_prefix(k.as_str())
                        .is_some_and(|rest| rest.starts_with('[') || rest.starts_with('.'))
            })
            .map(|(_, f)| *f)
    }
}

/// A key an animation frame wrote, and the animation key it came from:
/// errors about it point at the animation key ([`Ctx::err`]).
#[derive(Clone, Debug)]
pub(crate) struct AnimatedKey {
    /// The description's key, e.g. `camera.lens.f_number`.
    pub(crate) key: String,
    /// The animation key the value came from (the last key at or before
    /// the frame).
    pub(crate) source: KeyPath,
    /// `frame 7, interpolated between animation.keys[1] and …`.
    pub(crate) why: String,
}

/// The key-addressed view of one scene file being read: where each value
/// came from, and the readers that check values and locate errors.
pub(crate) struct Ctx {
    /// The scene file (or `<inline>`, `<demo>`), named in errors.
    pub(crate) file: PathBuf,
    /// The folder relative asset paths resolve against.
    pub(crate) base_dir: PathBuf,
    pub(crate) locator: Locator,
    /// Which keys the command line gave ([`Ctx::origin`] asks it).
    pub(crate) flags: FlagKeys,
    /// The file's own `[film] width, height` (before the flags): the
    /// resolution that `focus_at` pixels and `aperture_pixels` refer to.
    pub(crate) scene_film: (Option<i64>, Option<i64>),
    /// Notes on what a flag made the file's keys mean (keys ignored,
    /// settings converted): printed as warnings.
    pub(crate) notes: std::sync::Mutex<Vec<String>>,
    /// The keys an animation frame wrote and the animation keys they came
    /// from ([`Ctx::animated_origin`]).
    pub(crate) animated: Vec<AnimatedKey>,
    /// The animation frame being built, if any: named in errors about
    /// keys the animation did not set.
    pub(crate) anim_frame: Option<u32>,
}

impl Ctx {
    /// A view of the file `file` (its text located by `locator`, assets
    /// relative to `base_dir`) with the keys `flags` gave, before any
    /// animation frame.
    pub(crate) fn new(file: PathBuf, base_dir: PathBuf, locator: Locator, flags: FlagKeys) -> Ctx {
        Ctx {
            file,
            base_dir,
            locator,
            flags,
            scene_film: (None, None),
            notes: Default::default(),
            animated: Vec::new(),
            anim_frame: None,
        }
    }
}
