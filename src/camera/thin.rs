//! The ideal thin lens at the eye with planar focus, and its options:
//! aperture shape, anamorphic squeeze, cat's eye, tilt (Scheimpflug).

use crate::camera::FilmSize;
use crate::camera::aperture::{Aperture, ImageAperture};
use crate::camera::aperture::{ApertureImagePlan, ApertureSpec};
use crate::camera::desc::{FocusCoord, LensDesc};
use crate::camera::focus::FocusPlan;
use crate::camera::{CameraFrame, Film, Sensor};
use crate::geometry::Ray;
use crate::params::{Ctx, KeyPath, MAX_WORLD_COORD, R, show};
use glam::{Vec2, Vec3};

/// Thin-lens options beyond the aperture shape. `Default` is a plain lens.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinOptions {
    /// Anamorphic squeeze of the aperture: lens x is multiplied by `aspect`
    /// (y unchanged), so the bokeh is `aspect` times as wide as it is tall
    /// (`0.5`: the tall ovals of a 2× anamorphic lens). Default 1.
    pub aspect: f32,
    /// Optical vignetting strength (cat's-eye bokeh), ≥ 0; 0 = off. A second
    /// circular stop of the aperture's radius, displaced toward the image
    /// centre by `cat_eye · ρ` aperture radii, where `ρ` is the film
    /// position's distance from the optical axis relative to the image's
    /// half-diagonal (1 in the corners). Lens points outside it are blocked
    /// (ray weight 0): light is lost toward the frame edges, as in a real
    /// lens, and the bokeh turns into the two stops' intersection.
    pub cat_eye: f32,
    /// Lens tilt, radians: `x` about the camera's horizontal axis (positive
    /// swings the plane of focus so its near part lies below the camera —
    /// a ground plane), `y` about the vertical axis (positive: near part to
    /// the right). See [`crate::camera::Camera::generate_ray_weighted`].
    pub tilt: Vec2,
    /// Radiance factor of every camera ray (the exposure of an image
    /// aperture, see [`ImageAperture::exposure`]). Default 1.
    pub exposure: f32,
}

impl Default for ThinOptions {
    fn default() -> Self {
        Self {
            aspect: 1.0,
            cat_eye: 0.0,
            tilt: Vec2::ZERO,
            exposure: 1.0,
        }
    }
}

/// Why autofocus found no focus distance ([`crate::camera::Camera::focus_through`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FocusError {
    /// The point is at or behind the lens plane (view depth `depth ≤ 0`).
    #[error("the point {p} is not in front of the camera (depth {depth})")]
    Behind { p: Vec3, depth: f32 },
    /// The tilted plane through the point never crosses the view axis in
    /// front of the lens.
    #[error(
        "with this tilt no plane of focus through {p} crosses the view axis in front of the lens"
    )]
    NoPlane { p: Vec3 },
}

/// Tilted plane of focus `g·X = 1`: `(n.x, n.y)/f` (1/world units) with
/// `n` the lens axis `ẑ` turned by `tilt.y` about y, then `tilt.x` about x,
/// and `f` the focal length (world units); zero without tilt.
fn tilt_g(tilt: Vec2, focal_length: f32) -> Vec2 {
    let t = tilt;
    let n = Vec2::new(t.x.cos() * t.y.sin(), -t.x.sin());
    if t == Vec2::ZERO {
        Vec2::ZERO
    } else {
        n / focal_length
    }
}

/// The focus distance `s` (view axis, world units) whose plane of focus
/// `g·X = 1`, `g = (tilt_g, 1/s)`, passes through the world point `p`.
pub(crate) fn focus_through(tilt_g: Vec2, frame: &CameraFrame, p: Vec3) -> Result<f32, FocusError> {
    let x = frame.to_camera_point(p);
    if x.z <= 0.0 {
        return Err(FocusError::Behind { p, depth: x.z });
    }
    let inv_s = (1.0 - tilt_g.dot(x.truncate())) / x.z;
    if inv_s.is_nan() || inv_s <= 0.0 || !(1.0 / inv_s).is_finite() {
        return Err(FocusError::NoPlane { p });
    }
    Ok(1.0 / inv_s)
}

/// An ideal thin lens at the eye with planar focus (optionally tilted).
///
/// The lens point is `L = aperture_radius·(aspect·a.x, a.y)` (z = 0) for
/// the aperture point `a = aperture(u)`; the ray goes from `L` through the
/// focal point `P` of the film position ([`ThinLens::focal_point`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ThinLens {
    /// Radius of the aperture's circumscribed circle, world units (> 0).
    aperture_radius: f32,
    /// Distance from the lens to the plane in focus, along the view axis,
    /// world units (> 0).
    focus_distance: f32,
    aperture: Aperture,
    options: ThinOptions,
    /// Derived: the tilted plane's `(g.x, g.y)` ([`tilt_g`]).
    tilt_g: Vec2,
}

impl ThinLens {
    /// The `[camera.lens]` keys of `model = "thin"` beyond the camera-wide
    /// ones (sensor, focal length, shift).
    pub const KEYS: &'static [&'static str] = &[
        "aperture_radius",
        "f_number",
        "focus_distance",
        "focus_at",
        "focus_on",
        "aperture",
        "aspect",
        "cat_eye",
        "tilt_deg",
    ];

    /// A thin lens of circumradius `aperture_radius` and focus distance
    /// `focus_distance` (world units), with `options`; `focal_length`
    /// (world units) places the hinge line of a tilted lens.
    pub fn new(
        aperture_radius: f32,
        focus_distance: f32,
        aperture: Aperture,
        options: ThinOptions,
        focal_length: f32,
    ) -> Self {
        Self {
            aperture_radius,
            focus_distance,
            aperture,
            options,
            tilt_g: tilt_g(options.tilt, focal_length),
        }
    }

    /// Aperture circumradius, world units.
    pub fn aperture_radius(&self) -> f32 {
        self.aperture_radius
    }

    /// Focus distance along the view axis, world units.
    pub fn focus_distance(&self) -> f32 {
        self.focus_distance
    }

    /// The aperture shape.
    pub fn aperture(&self) -> &Aperture {
        &self.aperture
    }

    /// Aspect, cat's eye, tilt, exposure.
    pub fn options(&self) -> &ThinOptions {
        &self.options
    }

    /// Hinge line distance `J = f/sin θ` from the lens (world units);
    /// `None` without tilt.
    pub fn hinge_distance(&self) -> Option<f32> {
        let l = self.tilt_g.length();
        if l == 0.0 { None } else { Some(1.0 / l) }
    }

    /// The focus distance whose plane of focus passes through the world
    /// point `p` for this lens's tilt.
    pub fn focus_through(&self, frame: &CameraFrame, p: Vec3) -> Result<f32, FocusError> {
        focus_through(self.tilt_g, frame, p)
    }

    /// The focal point of image-plane point `q` (camera space, z = 1): where
    /// the chief ray meets the plane of focus.
    /// - Untilted: the plane is `z = s`, `P = q·s`.
    /// - Tilted (Scheimpflug, hinge rule): `g·X = 1` with
    ///   `g = (n.x/f, n.y/f, 1/s)`, `P = q/(g·q)`; `None` where `g·q ≤ 0`
    ///   (that direction is focused at infinity).
    #[inline]
    pub fn focal_point(&self, q: Vec3) -> Option<Vec3> {
        if self.tilt_g == Vec2::ZERO {
            Some(q * self.focus_distance)
        } else {
            let gq = self.tilt_g.dot(q.truncate()) + q.z / self.focus_distance;
            if gq > 1e-12 { Some(q / gq) } else { None }
        }
    }

    /// The weight of the ray through the unit lens point `a` (after the
    /// anamorphic squeeze) for image-plane point `q`: `weight × exposure`,
    /// and 0 where the cat's-eye stop (centre `−cat_eye·q/half-diagonal`,
    /// unit radius) blocks `a`.
    #[inline]
    fn stop_weight(&self, a: Vec2, q: Vec3, film: &Film, mut weight: Vec3) -> Vec3 {
        let o = &self.options;
        if o.exposure != 1.0 {
            weight *= o.exposure;
        }
        if o.cat_eye > 0.0 {
            // The second stop's centre, unit lens radii.
            let c2 = -o.cat_eye * film.inv_half_diag() * q.truncate();
            if (a - c2).length_squared() > 1.0 {
                weight = Vec3::ZERO;
            }
        }
        weight
    }

    /// The ray for image-plane point `q` and lens sample `u` ∈ [0,1)², and
    /// its RGB weight ([`ThinLens::stop_weight`] of the aperture's tint).
    /// Where the focal point is at infinity the ray is parallel to `q`.
    #[inline]
    pub(crate) fn ray(&self, frame: &CameraFrame, film: &Film, q: Vec3, u: Vec2) -> (Ray, Vec3) {
        let (a, weight) = self.aperture.sample_weighted(u);
        let a = Vec2::new(a.x * self.options.aspect, a.y);
        let weight = self.stop_weight(a, q, film, weight);
        let l = a * self.aperture_radius;
        let lens_point = Vec3::new(l.x, l.y, 0.0);
        let d = match self.focal_point(q) {
            Some(p) => p - lens_point,
            None => q,
        };
        (
            Ray {
                o: frame.to_world_point(lens_point),
                d: frame.to_world_dir(d).normalize(),
            },
            weight,
        )
    }

    /// For lens point `l` (camera space, z = 0, world units) seen from
    /// image-plane point `q`: the density per world-unit² with which
    /// [`ThinLens::ray`] picks it, `aperture_pdf(a)/(aperture_radius²·aspect)`,
    /// and its ray's weight. `None` outside the aperture.
    pub(crate) fn pdf_weight(&self, film: &Film, q: Vec3, l: Vec2) -> Option<(f32, Vec3)> {
        let r = self.aperture_radius;
        let aspect = self.options.aspect;
        // Unit lens radii, after the anamorphic squeeze (as in `ray`), then
        // the aperture's own coordinates.
        let a = l / r;
        let (pdf, weight) = self.aperture.pdf_weight(Vec2::new(a.x / aspect, a.y))?;
        let weight = self.stop_weight(a, q, film, weight);
        Some((pdf / (r * r * aspect), weight))
    }

    /// Radius of the circle around the lens centre holding the whole
    /// aperture: `aperture_radius·max(aspect, 1)·`[`Aperture::max_radius`].
    pub(crate) fn reach(&self) -> f32 {
        self.aperture_radius * self.options.aspect.max(1.0) * self.aperture.max_radius()
    }

    /// Circle-of-confusion diameter in pixels at view depth `z`:
    /// `2A·(z − f)/z` over one pixel at the focus distance (signed,
    /// negative in front of the plane of focus).
    pub(crate) fn coc_pixels(&self, film: &Film, z: f32) -> f32 {
        2.0 * self.aperture_radius * (z - self.focus_distance)
            / z
            / film.pixel_footprint(self.focus_distance)
    }

    /// Signed circle-of-confusion diameter in pixels of camera-space point
    /// `p`, exact for tilt (see [`crate::camera::Camera::coc_pixels_at`]).
    pub(crate) fn coc_pixels_at(&self, film: &Film, p: Vec3) -> f32 {
        if self.tilt_g == Vec2::ZERO || !p.is_finite() || p.z <= 0.0 {
            return self.coc_pixels(film, p.z);
        }
        let g = Vec3::new(self.tilt_g.x, self.tilt_g.y, 1.0 / self.focus_distance);
        // Film position (z = 1 plane units) where the ray from rim point
        // `l` through `p` is recorded: through the tilted plane where the
        // film position meets it, or, where it is focused at infinity
        // (g·q ≤ 0, rays parallel to q), along `p − l` itself.
        let image = |a: f32| -> Option<Vec2> {
            let l = Vec3::new(a.cos(), a.sin(), 0.0) * self.aperture_radius;
            let gd = g.dot(p - l);
            if gd.abs() > 1e-12 {
                let t = (1.0 - g.dot(l)) / gd;
                let pp = l + t * (p - l);
                if t > 0.0 && pp.z > 0.0 {
                    let q = pp / pp.z;
                    if g.dot(q) > 1e-12 {
                        return Some(q.truncate());
                    }
                }
            }
            let v = p - l;
            let q = v / v.z;
            (v.z > 0.0 && g.dot(q) <= 1e-12).then(|| q.truncate())
        };
        const N: usize = 64;
        let pts: [Option<Vec2>; N] =
            std::array::from_fn(|k| image(std::f32::consts::TAU * k as f32 / N as f32));
        // The blur's diameter: the largest distance between rim images.
        let mut d = 0.0f32;
        for (i, a) in pts.iter().enumerate() {
            for b in &pts[i + 1..] {
                if let (Some(a), Some(b)) = (a, b) {
                    d = d.max((*a - *b).length());
                }
            }
        }
        let px = d / film.plane_per_pixel();
        if g.dot(p) < 1.0 { -px } else { px }
    }

    /// `dofray:*` metadata of the lens; `focal_length` (world units) gives
    /// the f-number `f/(2·aperture_radius)`.
    pub(crate) fn metadata(&self, focal_length: f32, m: &mut Vec<(String, String)>) {
        let (aperture_radius, focus_distance, o) =
            (self.aperture_radius, self.focus_distance, &self.options);
        m.push(("dofray:lens_model".into(), "thin".into()));
        m.push((
            "dofray:aperture_radius".into(),
            format!("{aperture_radius}"),
        ));
        m.push(("dofray:focus_distance".into(), format!("{focus_distance}")));
        m.push(("dofray:aperture_shape".into(), self.aperture.describe()));
        let n = focal_length / (2.0 * aperture_radius);
        m.push(("dofray:f_number".into(), format!("{n}")));
        if o.aspect != 1.0 {
            m.push(("dofray:aperture_aspect".into(), format!("{}", o.aspect)));
        }
        if o.cat_eye != 0.0 {
            m.push(("dofray:cat_eye".into(), format!("{}", o.cat_eye)));
        }
        if o.tilt != Vec2::ZERO {
            m.push((
                "dofray:tilt_deg".into(),
                format!("{} {}", o.tilt.x.to_degrees(), o.tilt.y.to_degrees()),
            ));
        }
    }

    /// Reads `model = "thin"` from `[camera.lens]` (path `lp`): the
    /// aperture radius (`aperture_radius`, world units, or `f_number` N:
    /// `f/(2N)`), the focus (`focus_distance`, default the depth of
    /// `look_at`, or autofocus `focus_at` / `focus_on`), `aspect` in
    /// [0.05, 20], `cat_eye` in [0, 2], `tilt_deg` in (−45, 45) and the
    /// aperture shape.
    pub(crate) fn from_desc(
        cx: &Ctx,
        lp: &KeyPath,
        l: &LensDesc,
        sensor: &Sensor,
        s: &FilmSize,
        look_at_distance: f32,
    ) -> R<ThinPlan> {
        let aperture_radius = Self::read_radius(cx, lp, l, sensor)?;
        let (focus_distance, focus) = Self::read_focus(cx, lp, l, s, look_at_distance)?;
        let options = Self::read_options(cx, lp, l)?;
        let aperture = ApertureSpec::from_desc(cx, &lp.key("aperture"), l.aperture.as_ref())?;
        Ok(ThinPlan {
            aperture_radius,
            focus_distance,
            focus,
            aperture,
            options,
            focal_length: sensor.focal_length(),
        })
    }

    /// `aperture_radius` or `f_number` (exactly one).
    pub(crate) fn read_radius(cx: &Ctx, lp: &KeyPath, l: &LensDesc, sensor: &Sensor) -> R<f32> {
        Ok(match (l.aperture_radius, l.f_number) {
            (Some(_), Some(_)) => {
                return Err(cx.err(
                    &lp.key("f_number"),
                    "give either aperture_radius (world units) or f_number, not both",
                ));
            }
            (Some(r), None) => cx.non_negative(&lp.key("aperture_radius"), r)?,
            (None, Some(n)) => {
                let n = cx.positive(&lp.key("f_number"), n)?;
                let r = sensor.aperture_radius_for(n);
                if !(r.is_finite() && r <= MAX_WORLD_COORD) {
                    return Err(cx.err(
                        &lp.key("f_number"),
                        format!(
                            "gives an aperture radius (focal length / 2N) of {} world units, out of range",
                            show(r as f64)
                        ),
                    ));
                }
                r
            }
            (None, None) => {
                return Err(cx.err(
                    &lp.key("aperture_radius"),
                    "missing (a thin lens needs aperture_radius or f_number)",
                ));
            }
        })
    }

    /// `focus_distance`, `focus_at`, `focus_on` (at most one): the focus
    /// distance (given, or the depth of `look_at`) and the autofocus
    /// request that replaces it once the primitives are built.
    pub(crate) fn read_focus(
        cx: &Ctx,
        lp: &KeyPath,
        l: &LensDesc,
        s: &FilmSize,
        look_at_distance: f32,
    ) -> R<(f32, Option<FocusPlan>)> {
        let given = [
            l.focus_distance.is_some(),
            l.focus_at.is_some(),
            l.focus_on.is_some(),
        ];
        if given.iter().filter(|g| **g).count() > 1 {
            let k = if l.focus_on.is_some() {
                "focus_on"
            } else {
                "focus_at"
            };
            return Err(cx.err(
                &lp.key(k),
                "give only one of focus_distance, focus_at and focus_on",
            ));
        }
        let focus_distance = match l.focus_distance {
            Some(f) => cx.positive(&lp.key("focus_distance"), f)?,
            // Default: focus on the look_at point (its depth).
            None => look_at_distance,
        };
        let mut focus = None;
        if let Some(p) = l.focus_at {
            let k = lp.key("focus_at");
            focus = Some(FocusPlan::At(Self::focus_at_position(cx, &k, p, s)?, k));
        }
        if let Some(f) = &l.focus_on {
            let k = lp.key("focus_on");
            let target =
                crate::camera::focus::target_of(f).map_err(|m| cx.err(&k.key("point"), m))?;
            focus = Some(FocusPlan::On(target, k));
        }
        Ok((focus_distance, focus))
    }

    /// The film position (continuous pixels of the rendered image) of
    /// `focus_at = [x, y]`: pixel coordinates of the scene's own resolution
    /// (`Ws × Hs`, from the file or `--focus-at`; the pixel's centre), or
    /// percentages of the image (`0%`
    /// the left/top edge, `100%` the right/bottom one). A pixel maps to the
    /// rendered `W × H` film through the image plane (same vertical field
    /// of view): `x' = (x + ½ − Ws/2)·H/Hs + W/2`, `y' = (y + ½)·H/Hs`; at
    /// the scene's own size that is the pixel's centre.
    fn focus_at_position(cx: &Ctx, k: &KeyPath, p: [FocusCoord; 2], s: &FilmSize) -> R<Vec2> {
        let defaults = FilmSize::DEFAULT;
        let (w, h) = (s.width, s.height);
        // Pixels of the scene's own size, from the file or `--focus-at`
        // alike, whatever `--width` and `--height`.
        let (ws, hs) = cx.scene_size((defaults.width, defaults.height));
        let mut px = [0.0f32; 2];
        let mut pct = [None; 2];
        for i in 0..2 {
            match p[i] {
                FocusCoord::Pixel(v) => px[i] = cx.finite(&k.index(i), v)?,
                FocusCoord::Percent(v) => {
                    let v = cx.finite(&k.index(i), v)?;
                    if !(0.0..=100.0).contains(&v) {
                        return Err(cx.err(
                            &k.index(i),
                            format!("must be between 0% and 100% of the image (got {v}%)"),
                        ));
                    }
                    pct[i] = Some(v / 100.0);
                }
            }
        }
        let (x, y) = (px[0], px[1]);
        let x_ok = pct[0].is_some() || (x >= 0.0 && x < ws as f32);
        let y_ok = pct[1].is_some() || (y >= 0.0 && y < hs as f32);
        if !(x_ok && y_ok) {
            let of = if (ws, hs) == (w, h) {
                ""
            } else {
                " (the scene's own size; focus_at and --focus-at pixels refer to it whatever --width and --height)"
            };
            return Err(cx.err(
                k,
                format!("pixel [{x}, {y}] is outside the {ws}×{hs} image{of}"),
            ));
        }
        let pixel = Vec2::new(x, y) + Vec2::splat(0.5);
        let mapped = if (ws, hs) == (w, h) {
            pixel
        } else {
            let r = h as f32 / hs as f32;
            Vec2::new(
                (pixel.x - 0.5 * ws as f32) * r + 0.5 * w as f32,
                pixel.y * r,
            )
        };
        let pos = Vec2::new(
            pct[0].map_or(mapped.x, |f| f * w as f32),
            pct[1].map_or(mapped.y, |f| f * h as f32),
        );
        Ok(pos)
    }

    /// `aspect`, `cat_eye`, `tilt_deg` (the exposure is the aperture
    /// image's, set when it is loaded).
    fn read_options(cx: &Ctx, lp: &KeyPath, l: &LensDesc) -> R<ThinOptions> {
        let mut options = ThinOptions::default();
        if let Some(a) = l.aspect {
            options.aspect = cx.positive(&lp.key("aspect"), a)?;
            if !(0.05..=20.0).contains(&options.aspect) {
                return Err(cx.err(
                    &lp.key("aspect"),
                    format!("must be between 0.05 and 20 (got {a})"),
                ));
            }
        }
        if let Some(ce) = l.cat_eye {
            options.cat_eye = cx.non_negative(&lp.key("cat_eye"), ce)?;
            if options.cat_eye > 2.0 {
                return Err(cx.err(
                    &lp.key("cat_eye"),
                    format!("must be between 0 and 2 (got {ce})"),
                ));
            }
        }
        if let Some(t) = l.tilt_deg {
            let k = lp.key("tilt_deg");
            for (i, &ti) in t.iter().enumerate() {
                let v = cx.finite(&k.index(i), ti)?;
                if v.abs() >= 45.0 {
                    return Err(cx.err(
                        &k.index(i),
                        format!("must be between -45 and 45 degrees (got {v})"),
                    ));
                }
            }
            options.tilt = Vec2::new(t[0] as f32, t[1] as f32) * (std::f32::consts::PI / 180.0);
        }
        Ok(options)
    }
}

/// A validated `model = "thin"`: what it still needs is its aperture image
/// (if any) and the autofocus distance (if asked).
pub(crate) struct ThinPlan {
    aperture_radius: f32,
    /// Given or default focus distance (replaced by autofocus).
    focus_distance: f32,
    /// `focus_at` / `focus_on`.
    pub(crate) focus: Option<FocusPlan>,
    aperture: ApertureSpec,
    options: ThinOptions,
    /// World units.
    focal_length: f32,
}

impl ThinPlan {
    /// The aperture image to load, if the aperture is one.
    pub(crate) fn aperture_image(&self) -> Option<&ApertureImagePlan> {
        match &self.aperture {
            ApertureSpec::Shape(_) => None,
            ApertureSpec::Image(plan) => Some(plan),
        }
    }

    /// The tilted plane's `(g.x, g.y)` ([`tilt_g`]; zero without tilt):
    /// what autofocus needs to put the plane through a point.
    pub(crate) fn tilt_g(&self) -> Vec2 {
        tilt_g(self.options.tilt, self.focal_length)
    }

    /// The lens, with the loaded aperture image (its exposure unless
    /// `keep_exposure`) and the autofocus distance if there is one.
    pub(crate) fn build(self, image: Option<ImageAperture>, focus: Option<f32>) -> ThinLens {
        let mut options = self.options;
        let aperture = match (self.aperture, image) {
            (ApertureSpec::Shape(a), _) => a,
            (ApertureSpec::Image(plan), Some(img)) => {
                if !plan.keep_exposure {
                    options.exposure = img.exposure();
                }
                Aperture::Image(std::sync::Arc::new(img))
            }
            (ApertureSpec::Image(_), None) => unreachable!("the aperture image is loaded"),
        };
        ThinLens::new(
            self.aperture_radius,
            focus.unwrap_or(self.focus_distance),
            aperture,
            options,
            self.focal_length,
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::camera::{Lens, LensModel};
    use crate::scene::build::load_scene_text;

    fn lens_scene(lens: &str) -> String {
        format!(
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 1]\n[camera.lens]\n{lens}\n[film]\nwidth = 32\nheight = 24\n"
        )
    }

    fn error(lens: &str) -> String {
        match load_scene_text(&lens_scene(lens)) {
            Ok(_) => panic!("{lens}: accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn thin_lens_from_a_desc_derives_its_constants() {
        let l = load_scene_text(&lens_scene(
            "focal_length_mm = 50\nf_number = 2\ncat_eye = 0.5\naspect = 0.5",
        ))
        .unwrap();
        let cam = &l.scene.camera;
        assert_eq!(cam.lens().model(), LensModel::Thin);
        let Lens::Thin(t) = cam.lens() else {
            unreachable!()
        };
        // f/(2N) = 50 mm / 4 in a scene in metres; focus at look_at (4).
        assert!((t.aperture_radius() - 0.0125).abs() < 1e-7);
        assert_eq!(t.focus_distance(), 4.0);
        assert_eq!(t.options().cat_eye, 0.5);
        assert_eq!(t.options().aspect, 0.5);
        assert_eq!(t.options().exposure, 1.0);
        assert_eq!(t.hinge_distance(), None);
        // Reach: radius × max(aspect, 1) × the circle's unit radius.
        assert_eq!(cam.lens_reach(), t.aperture_radius());
    }

    #[test]
    fn tilt_gives_the_hinge_line_of_the_focal_length() {
        let l = load_scene_text(&lens_scene(
            "focal_length_mm = 50\nf_number = 2\ntilt_deg = [10, 0]",
        ))
        .unwrap();
        let j = l.scene.camera.hinge_distance().unwrap();
        // J = f/sin θ.
        let want = 0.05 / 10f32.to_radians().sin();
        assert!((j - want).abs() < 1e-5 * want, "{j} vs {want}");
    }

    #[test]
    fn a_zero_aperture_is_a_pinhole() {
        let l = load_scene_text(&lens_scene("model = \"thin\"\naperture_radius = 0")).unwrap();
        assert_eq!(l.scene.camera.lens().model(), LensModel::Pinhole);
    }

    #[test]
    fn keys_of_other_models_give_the_same_errors_as_before() {
        assert_eq!(
            error("model = \"thin\"\naperture_radius = 0.1\njitter = false"),
            "<inline>:7:1: key 'camera.lens.jitter': only applies to model = \"image-plane\" (the lens model is \"thin\")"
        );
        assert_eq!(
            error("model = \"pinhole\"\nfocus_distance = 3"),
            "<inline>:6:1: key 'camera.lens.focus_distance': only applies to model = \"thin\""
        );
        assert_eq!(
            error(
                "model = \"image-plane\"\naperture_pixels = 4\nf_number = 2\naperture_radius = 1"
            ),
            "<inline>:7:1: key 'camera.lens.f_number': only applies to model = \"thin\""
        );
        assert_eq!(
            error("model = \"image-plane\"\naperture_pixels = 4\naperture_radius = 1"),
            "<inline>:7:1: key 'camera.lens.aperture_radius': does not apply to model = \"image-plane\" (its aperture is the square grid of aperture_pixels pixels on the image plane)"
        );
        assert_eq!(
            error("model = \"zoom\""),
            "<inline>:5:1: key 'camera.lens.model': unknown value 'zoom' (expected one of: pinhole, thin, image-plane, realistic)"
        );
    }

    #[test]
    fn model_names_round_trip() {
        for m in LensModel::ALL {
            assert_eq!(LensModel::from_name(m.name()), Some(m));
            assert!(LensModel::NAMES.contains(&m.name()));
        }
        assert_eq!(LensModel::NAMES.len(), LensModel::ALL.len());
        assert_eq!(LensModel::from_name("zoom"), None);
    }
}
