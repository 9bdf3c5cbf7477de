//! `[animation]`: keyframed camera and lens values (docs/animation.md).
//!
//! The scene file says how many frames there are (`frames`, numbered
//! 0 … frames−1), their rate (`fps`, the time of frame k is k/fps
//! seconds) and keys: `[[animation.keys]]` with a `frame` and any of the
//! camera and lens values of `[camera]` / `[camera.lens]`, under the same
//! names and in the same units. Frame k's scene is the description with
//! the values interpolated at k laid over `[camera]`, then the normal
//! validation and build (see `scene::build::load_scene_frame`): every
//! check of a still scene applies to every frame, and an error in an
//! interpolated value names the animation key it came from.
//!
//! # Channels
//!
//! The values are grouped in channels, each interpolated over the keys
//! that give it (a key need not give them all): `position`, `look_at`,
//! `up` (per component), the field of view (`fov` or `focal_length_mm`:
//! one of the two throughout), the focus (`focus_distance` or
//! `focus_on`, mixed freely: a `focus_on` key's value is the autofocus
//! distance to that shape, the nearest view-axis depth of the shape as
//! seen by frame k's camera), the aperture (`f_number` or
//! `aperture_radius`: one throughout), `tilt_deg` and `shift_mm`. Before
//! a channel's first key its value is the first key's, after its last key
//! the last key's. A channel no key gives keeps the `[camera]` value.
//!
//! # Interpolation
//!
//! Between two keys of a channel at frames `a < b`, with `u = (k − a)/(b − a)`:
//! - `linear`: `v = v_a + u·(v_b − v_a)`;
//! - `smooth` (the default): `v = v_a + s·(v_b − v_a)` with
//!   `s = 3u² − 2u³` (smoothstep in time): the value eases out of and into
//!   each key, its derivative zero at every key: a focus pull that starts
//!   and lands gently;
//! - `cubic`: the monotone cubic Hermite spline of Fritsch and Carlson
//!   through the keys (tangents: the weighted harmonic mean of the
//!   neighbouring secants, zero at a local extremum; one-sided secant at
//!   the ends), continuous in slope across keys. Chosen over Catmull-Rom
//!   because it never overshoots: between two keys the value stays between
//!   their values, so a focus distance or an f-number valid at the keys is
//!   valid at every frame (Catmull-Rom can dip a focus distance below
//!   zero).
//!
//! A key's own `interpolation` sets the segment from it to the next key
//! of each channel it gives.
//!
//! # Dolly zoom
//!
//! `dolly_zoom = { subject = "NAME" }` keeps the subject's size on the
//! film constant while the camera moves: with `d(k)` the view-axis depth
//! of the subject's centre (the middle of its depth range: the centre of
//! a sphere or a quad) seen by frame k's camera, the focal length is
//! `f(k) = f(0)·d(k)/d(0)`, i.e. `tan(fov(k)/2) = tan(fov(0)/2)·d(0)/d(k)`.
//! An object of size `s` at depth `d` spans `s·f/d` on the film, so the
//! subject's image stays the same.
//!
//! # Seeds
//!
//! The seed of frame k of an animated scene is [`frame_seed`]`(seed, k)`,
//! so a frame renders the same alone or in a sequence; a scene without
//! `[animation]` uses its seed unchanged.

use crate::scene::file::{AnimationDesc, AnimationKeyDesc, DollyZoomDesc, KeyPath};
use crate::scene::focus::FocusTarget;

/// Frames per second when `[animation] fps` is not given.
pub const DEFAULT_FPS: f64 = 24.0;
/// Largest accepted `[animation] frames`.
pub const MAX_FRAMES: i64 = 1_000_000;

/// How values go from one key to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Straight line.
    Linear,
    /// Smoothstep in time: ease out of and into each key.
    Smooth,
    /// Monotone cubic Hermite (Fritsch–Carlson) through the keys.
    Cubic,
}

impl Interpolation {
    /// Every name, in the order error messages list them.
    pub const NAMES: &'static [&'static str] = &["linear", "smooth", "cubic"];
    /// The default: `smooth`.
    pub const DEFAULT: Interpolation = Interpolation::Smooth;

    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "linear" => Some(Interpolation::Linear),
            "smooth" => Some(Interpolation::Smooth),
            "cubic" => Some(Interpolation::Cubic),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Interpolation::Linear => "linear",
            Interpolation::Smooth => "smooth",
            Interpolation::Cubic => "cubic",
        }
    }
}

/// SplitMix64's finaliser (Steele, Lea and Flood 2014): a bijection of
/// `u64` with full avalanche.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of frame `frame` of an animated scene whose seed is `seed`:
/// `splitmix64(seed ^ frame·0x9E3779B97F4A7C15)` (the golden-ratio
/// constant spreads consecutive frames over the whole range). Depends on
/// nothing else, so frame k renders the same alone or in a sequence.
pub fn frame_seed(seed: u64, frame: u32) -> u64 {
    splitmix64(seed ^ u64::from(frame).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// The value at `t` of the curve through `keys` (`(t_i, v_i)`, `t`
/// strictly increasing, at least one key); `methods[i]` is the
/// interpolation of the segment from key i to key i+1. Held constant
/// before the first key and after the last.
pub fn interpolate(keys: &[(f64, f64)], methods: &[Interpolation], t: f64) -> f64 {
    let n = keys.len();
    assert!(n >= 1 && methods.len() + 1 >= n);
    if n == 1 || t <= keys[0].0 {
        return keys[0].1;
    }
    if t >= keys[n - 1].0 {
        return keys[n - 1].1;
    }
    let i = keys.partition_point(|k| k.0 <= t) - 1;
    let ((t0, v0), (t1, v1)) = (keys[i], keys[i + 1]);
    let h = t1 - t0;
    let u = (t - t0) / h;
    match methods[i] {
        Interpolation::Linear => v0 + u * (v1 - v0),
        Interpolation::Smooth => v0 + u * u * (3.0 - 2.0 * u) * (v1 - v0),
        Interpolation::Cubic => {
            let m = monotone_tangents(keys);
            let (u2, u3) = (u * u, u * u * u);
            let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
            let h10 = u3 - 2.0 * u2 + u;
            let h01 = -2.0 * u3 + 3.0 * u2;
            let h11 = u3 - u2;
            h00 * v0 + h10 * h * m[i] + h01 * v1 + h11 * h * m[i + 1]
        }
    }
}

/// Tangents (value per unit of t) of the monotone cubic through `keys`
/// (Fritsch and Carlson 1980, with the weighted harmonic mean of
/// Fritsch and Butland): zero where the secants change sign or one is
/// zero; the one-sided secant at the ends; then limited to 3× each
/// neighbouring secant, the sufficient condition for a monotone segment.
fn monotone_tangents(keys: &[(f64, f64)]) -> Vec<f64> {
    let n = keys.len();
    let h: Vec<f64> = keys.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let d: Vec<f64> = keys
        .windows(2)
        .zip(&h)
        .map(|(w, h)| (w[1].1 - w[0].1) / h)
        .collect();
    let mut m = vec![0.0; n];
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for k in 1..n - 1 {
        if d[k - 1] * d[k] > 0.0 {
            let w1 = 2.0 * h[k] + h[k - 1];
            let w2 = h[k] + 2.0 * h[k - 1];
            m[k] = (w1 + w2) / (w1 / d[k - 1] + w2 / d[k]);
        }
    }
    for k in 0..n - 1 {
        if d[k] == 0.0 {
            m[k] = 0.0;
            m[k + 1] = 0.0;
            continue;
        }
        for j in [k, k + 1] {
            let r = m[j] / d[k];
            if r > 3.0 {
                m[j] = 3.0 * d[k];
            } else if r < 0.0 {
                m[j] = 0.0;
            }
        }
    }
    m
}

/// Which key of the field-of-view channel an animation uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKey {
    /// `fov`, vertical, degrees.
    Fov,
    /// `focal_length_mm`.
    FocalLengthMm,
}

/// Which key of the aperture channel an animation uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ApertureKey {
    /// `f_number`.
    FNumber,
    /// `aperture_radius`, world units.
    ApertureRadius,
}

/// A focus key's value: a distance, or the shape whose autofocus distance
/// it is at the frame being evaluated.
#[derive(Clone, Debug, PartialEq)]
pub enum FocusSource {
    /// World units along the view axis.
    Distance(f64),
    /// `focus_on`: the named shapes' nearest view-axis depth, or their
    /// origin's ([`crate::scene::focus`]).
    Shape(FocusTarget),
}

/// One channel: its keys' frames, values and segment interpolations, and
/// where each key is in the file.
#[derive(Clone, Debug)]
pub struct Channel<V> {
    /// `(frame, value, the key's path such as animation.keys[2].fov)`.
    pub keys: Vec<(f64, V, KeyPath)>,
    /// The interpolation of the segment from key i to key i+1.
    pub methods: Vec<Interpolation>,
}

impl<V: Clone> Channel<V> {
    fn new() -> Self {
        Channel {
            keys: Vec::new(),
            methods: Vec::new(),
        }
    }

    fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// Appends a key: its frame, value, path and the interpolation of the
    /// segment it starts.
    fn push(&mut self, frame: f64, v: V, path: KeyPath, m: Interpolation) {
        self.keys.push((frame, v, path));
        self.methods.push(m);
    }

    /// What the frame's value came from: the last key at or before
    /// `frame` (the first key before it), and the next key if the value is
    /// interpolated between the two.
    pub fn source(&self, frame: f64) -> (&KeyPath, Option<&KeyPath>) {
        let i = self
            .keys
            .partition_point(|k| k.0 <= frame)
            .saturating_sub(1);
        let next = self
            .keys
            .get(i + 1)
            .filter(|_| self.keys[i].0 < frame)
            .map(|k| &k.2);
        (&self.keys[i].2, next)
    }

    /// The channel's value at `frame`, each key's value mapped to numbers
    /// by `value` (`N` components interpolated independently).
    pub fn at<const N: usize>(&self, frame: f64, value: impl Fn(&V) -> [f64; N]) -> [f64; N] {
        let values: Vec<[f64; N]> = self.keys.iter().map(|k| value(&k.1)).collect();
        std::array::from_fn(|c| {
            let pts: Vec<(f64, f64)> = self
                .keys
                .iter()
                .zip(&values)
                .map(|(k, v)| (k.0, v[c]))
                .collect();
            interpolate(&pts, &self.methods, frame)
        })
    }
}

/// A validated `[animation]`.
#[derive(Clone, Debug)]
pub struct Animation {
    /// Frame count (≥ 1).
    pub frames: u32,
    /// Frames per second (> 0).
    pub fps: f64,
    pub position: Channel<[f64; 3]>,
    pub look_at: Channel<[f64; 3]>,
    pub up: Channel<[f64; 3]>,
    /// The field of view, as one of its keys.
    pub field: Option<(FieldKey, Channel<f64>)>,
    pub focus: Channel<FocusSource>,
    /// The aperture, as one of its keys.
    pub aperture: Option<(ApertureKey, Channel<f64>)>,
    pub tilt_deg: Channel<[f64; 2]>,
    pub shift_mm: Channel<[f64; 2]>,
    /// `dolly_zoom.subject` and its key path.
    pub dolly_subject: Option<(String, KeyPath)>,
}

/// The channel keys of a key table, for the "gives nothing" check.
fn gives_anything(k: &AnimationKeyDesc) -> bool {
    k.position.is_some()
        || k.look_at.is_some()
        || k.up.is_some()
        || k.fov.is_some()
        || k.focal_length_mm.is_some()
        || k.focus_distance.is_some()
        || k.focus_on.is_some()
        || k.f_number.is_some()
        || k.aperture_radius.is_some()
        || k.tilt_deg.is_some()
        || k.shift_mm.is_some()
}

/// A problem with `[animation]`: the key path and the message.
pub type Problem = (KeyPath, String);

/// `[animation] frames`: required, 1 … [`MAX_FRAMES`].
fn frames_of(root: &KeyPath, frames: Option<i64>) -> Result<u32, Problem> {
    match frames {
        None => Err((root.clone(), "needs `frames`, the number of frames".into())),
        Some(f) if !(1..=MAX_FRAMES).contains(&f) => Err((
            root.key("frames"),
            format!("must be between 1 and {MAX_FRAMES} (got {f})"),
        )),
        Some(f) => Ok(f as u32),
    }
}

/// `[animation] fps`: positive, at most 1e6 (default [`DEFAULT_FPS`]).
fn fps_of(root: &KeyPath, fps: Option<f64>) -> Result<f64, Problem> {
    match fps {
        None => Ok(DEFAULT_FPS),
        Some(f) if f.is_finite() && f > 0.0 && f <= 1e6 => Ok(f),
        Some(f) => Err((
            root.key("fps"),
            format!("must be a positive number of frames per second, at most 1e6 (got {f})"),
        )),
    }
}

/// An `interpolation` name at `path`, if given.
fn method(path: KeyPath, name: &Option<String>) -> Result<Option<Interpolation>, Problem> {
    match name {
        None => Ok(None),
        Some(n) => Interpolation::from_name(n).map(Some).ok_or_else(|| {
            (
                path,
                format!(
                    "unknown value '{n}'{} (expected one of: {})",
                    crate::params::did_you_mean(n, Interpolation::NAMES.iter().copied()),
                    Interpolation::NAMES.join(", ")
                ),
            )
        }),
    }
}

/// Every component of `v` finite (the error names the component of an
/// array).
fn finite(path: KeyPath, v: &[f64]) -> Result<(), Problem> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) if v.len() > 1 => Err((
            path.index(i),
            format!("must be a finite number (got {})", v[i]),
        )),
        Some(i) => Err((path, format!("must be a finite number (got {})", v[i]))),
    }
}

/// Key `kp`'s `frame`: required, in 0 … frames−1, after the previous
/// key's frame `prev` (`(frame, index)`).
fn key_frame(
    kp: &KeyPath,
    frame: Option<i64>,
    frames: u32,
    prev: Option<(i64, usize)>,
) -> Result<i64, Problem> {
    let frame = match frame {
        None => return Err((kp.clone(), "needs `frame`, the frame this key sets".into())),
        Some(f) if f < 0 || f >= i64::from(frames) => {
            return Err((
                kp.key("frame"),
                format!(
                    "is frame {f}, but the animation has frames 0 to {} (`frames = {frames}`)",
                    frames - 1
                ),
            ));
        }
        Some(f) => f,
    };
    match prev {
        Some((pf, pi)) if frame == pf => Err((
            kp.key("frame"),
            format!(
                "frame {frame} is already set by animation.keys[{pi}]; each frame may have one key"
            ),
        )),
        Some((pf, pi)) if frame < pf => Err((
            kp.key("frame"),
            format!(
                "frame {frame} comes after animation.keys[{pi}] (frame {pf}); keys must be sorted by frame"
            ),
        )),
        Some(_) | None => Ok(frame),
    }
}

/// Key `kp`'s vector `name` (`v`, if given, every component finite) onto
/// channel `c`.
fn push_vector<const N: usize>(
    c: &mut Channel<[f64; N]>,
    kp: &KeyPath,
    name: &str,
    v: Option<[f64; N]>,
    t: f64,
    m: Interpolation,
) -> Result<(), Problem> {
    if let Some(v) = v {
        finite(kp.key(name), &v)?;
        c.push(t, v, kp.key(name), m);
    }
    Ok(())
}

/// A channel with two spellings (`fov` / `focal_length_mm`, `f_number` /
/// `aperture_radius`): key `kp` gives at most one of `values` (the
/// spellings `names`, in order), and every key of the channel the same
/// one as its first.
fn push_spelled<K: Copy + PartialEq>(
    slot: &mut Option<(K, Channel<f64>)>,
    kp: &KeyPath,
    names: [(K, &str); 2],
    values: [Option<f64>; 2],
    t: f64,
    m: Interpolation,
) -> Result<(), Problem> {
    let [(ka, a), (kb, b)] = names;
    let (key, name, v) = match values {
        [Some(_), Some(_)] => {
            return Err((kp.key(b), format!("give `{a}` or `{b}`, not both")));
        }
        [Some(v), None] => (ka, a, v),
        [None, Some(v)] => (kb, b, v),
        [None, None] => return Ok(()),
    };
    finite(kp.key(name), &[v])?;
    let (owner, c) = slot.get_or_insert_with(|| (key, Channel::new()));
    if *owner != key {
        let first = &c.keys[0].2;
        return Err((
            kp.key(name),
            format!("{first} animates the other spelling; use one of {a} / {b} in every key"),
        ));
    }
    c.push(t, v, kp.key(name), m);
    Ok(())
}

impl Animation {
    /// Validates `[animation]`: `frames` an integer in 1 …
    /// [`MAX_FRAMES`], `fps` positive, interpolation names known, key
    /// frames integers in 0 … frames−1 strictly increasing (no duplicate),
    /// each key giving a value, one spelling per channel (`fov` or
    /// `focal_length_mm`, `f_number` or `aperture_radius`), not both
    /// `focus_distance` and `focus_on` in one key (its `point` known), a
    /// dolly-zoom subject, and the dolly zoom not with keys that set the
    /// field of view. Which shapes the names refer to is resolved with
    /// the built shapes, as the lens's `focus_on` is
    /// ([`crate::scene::focus`]). Numbers are checked
    /// by the scene build of each frame (the same checks as `[camera]`);
    /// here only what the interpolation needs: finite values.
    pub fn from_desc(a: &AnimationDesc) -> Result<Animation, Problem> {
        let root = KeyPath::root().key("animation");
        let frames = frames_of(&root, a.frames)?;
        let fps = fps_of(&root, a.fps)?;
        let default =
            method(root.key("interpolation"), &a.interpolation)?.unwrap_or(Interpolation::DEFAULT);
        let mut anim = Animation {
            frames,
            fps,
            position: Channel::new(),
            look_at: Channel::new(),
            up: Channel::new(),
            field: None,
            focus: Channel::new(),
            aperture: None,
            tilt_deg: Channel::new(),
            shift_mm: Channel::new(),
            dolly_subject: None,
        };
        let mut prev: Option<(i64, usize)> = None;
        for (i, k) in a.keys.iter().enumerate() {
            let kp = root.key("keys").index(i);
            let frame = key_frame(&kp, k.frame, frames, prev)?;
            prev = Some((frame, i));
            if !gives_anything(k) {
                return Err((kp, "sets no value: give at least one of position, look_at, up, fov, focal_length_mm, focus_distance, focus_on, f_number, aperture_radius, tilt_deg, shift_mm".into()));
            }
            let m = method(kp.key("interpolation"), &k.interpolation)?.unwrap_or(default);
            anim.add_key(&kp, k, frame as f64, m)?;
        }
        if let Some(dz) = &a.dolly_zoom {
            anim.dolly_subject = Some(anim.dolly_subject_of(&root.key("dolly_zoom"), dz)?);
        }
        Ok(anim)
    }

    /// Key `kp`'s values, at frame `t` with interpolation `m`, pushed onto
    /// their channels.
    fn add_key(
        &mut self,
        kp: &KeyPath,
        k: &AnimationKeyDesc,
        t: f64,
        m: Interpolation,
    ) -> Result<(), Problem> {
        push_vector(&mut self.position, kp, "position", k.position, t, m)?;
        push_vector(&mut self.look_at, kp, "look_at", k.look_at, t, m)?;
        push_vector(&mut self.up, kp, "up", k.up, t, m)?;
        push_vector(&mut self.tilt_deg, kp, "tilt_deg", k.tilt_deg, t, m)?;
        push_vector(&mut self.shift_mm, kp, "shift_mm", k.shift_mm, t, m)?;
        let fov = [
            (FieldKey::Fov, "fov"),
            (FieldKey::FocalLengthMm, "focal_length_mm"),
        ];
        push_spelled(&mut self.field, kp, fov, [k.fov, k.focal_length_mm], t, m)?;
        let aperture = [
            (ApertureKey::FNumber, "f_number"),
            (ApertureKey::ApertureRadius, "aperture_radius"),
        ];
        let values = [k.f_number, k.aperture_radius];
        push_spelled(&mut self.aperture, kp, aperture, values, t, m)?;
        self.add_focus(kp, k, t, m)
    }

    /// Key `kp`'s `focus_distance` or `focus_on`, if it gives one.
    fn add_focus(
        &mut self,
        kp: &KeyPath,
        k: &AnimationKeyDesc,
        t: f64,
        m: Interpolation,
    ) -> Result<(), Problem> {
        let source = match (&k.focus_distance, &k.focus_on) {
            (Some(_), Some(_)) => {
                return Err((
                    kp.key("focus_on"),
                    "give `focus_distance` or `focus_on`, not both".into(),
                ));
            }
            (Some(d), None) => {
                finite(kp.key("focus_distance"), &[*d])?;
                if *d <= 0.0 {
                    return Err((
                        kp.key("focus_distance"),
                        format!("must be greater than 0 (got {d})"),
                    ));
                }
                (FocusSource::Distance(*d), kp.key("focus_distance"))
            }
            (None, Some(f)) => {
                let target = crate::scene::focus::target_of(f)
                    .map_err(|m| (kp.key("focus_on").key("point"), m))?;
                (FocusSource::Shape(target), kp.key("focus_on"))
            }
            (None, None) => return Ok(()),
        };
        self.focus.push(t, source.0, source.1, m);
        Ok(())
    }

    /// `dolly_zoom`'s subject and its key path: required, and no key may
    /// set the field of view the dolly zoom sets.
    fn dolly_subject_of(
        &self,
        p: &KeyPath,
        dz: &DollyZoomDesc,
    ) -> Result<(String, KeyPath), Problem> {
        let Some(subject) = &dz.subject else {
            return Err((
                p.clone(),
                "needs `subject`, the name of the shape whose size stays constant".into(),
            ));
        };
        if let Some((_, c)) = &self.field {
            return Err((
                c.keys[0].2.clone(),
                "the dolly zoom sets the field of view of every frame; keys must not set fov or focal_length_mm".into(),
            ));
        }
        Ok((subject.clone(), p.key("subject")))
    }

    /// The time of `frame`, seconds: frame/fps.
    pub fn time_s(&self, frame: u32) -> f64 {
        f64::from(frame) / self.fps
    }

    /// Whether evaluating a frame needs the shapes' depths as seen by its
    /// camera (a `focus_on` key, or the dolly zoom).
    pub fn needs_depths(&self) -> bool {
        self.dolly_subject.is_some()
            || self
                .focus
                .keys
                .iter()
                .any(|k| matches!(k.1, FocusSource::Shape(_)))
    }

    /// The focus distance of `frame` (world units), the value of each
    /// `focus_on` key being `depth_of(shape)` (frame `frame`'s autofocus
    /// distance to that shape); `None` when no key gives the focus.
    pub fn focus_at<E>(
        &self,
        frame: f64,
        depth_of: impl Fn(&FocusTarget, &KeyPath) -> Result<f64, E>,
    ) -> Result<Option<f64>, E> {
        if self.focus.is_empty() {
            return Ok(None);
        }
        let mut resolved = Channel::<f64> {
            keys: Vec::with_capacity(self.focus.keys.len()),
            methods: self.focus.methods.clone(),
        };
        for (t, src, path) in &self.focus.keys {
            let v = match src {
                FocusSource::Distance(d) => *d,
                FocusSource::Shape(s) => depth_of(s, path)?,
            };
            resolved.keys.push((*t, v, path.clone()));
        }
        Ok(Some(resolved.at(frame, |v| [*v])[0]))
    }
}

#[cfg(test)]
mod tests;
