//! The classic "image-plane" depth of field of the write-up *Depth Of
//! Field Using Raytracing* (docs/seed-model.md).

use crate::camera::FilmSize;
use crate::camera::aperture::Aperture;
use crate::camera::desc::LensDesc;
use crate::camera::focus::FocusPlan;
use crate::camera::thin::{ThinLens, ThinOptions};
use crate::camera::{CameraFrame, Film};
use crate::geometry::Ray;
use crate::params::{Ctx, KeyPath, MAX_IMAGE_SIDE, R, show};
use crate::sampling::sampler::SamplerKind;
use glam::{Vec2, Vec3};

/// The image-plane model: each ray starts on a square grid of
/// `aperture_pixels` pixels centred on the pixel's point of the image
/// plane at distance `image_plane_distance` in front of the eye, and goes
/// through the focal point `P = e + (f·d'/d)·v` of the eye ray through the
/// pixel ([`ImagePlaneLens::focal_point`]).
///
/// The model equals a thin lens at the eye with a square aperture of side
/// `grid_side·f/(f − d)` focused at `f` ([`ImagePlaneLens::equivalent_thin_lens`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ImagePlaneLens {
    /// `d`: distance from the eye to the image plane along the view axis,
    /// world units (> 0; default 1).
    image_plane_distance: f32,
    /// `f`, the write-up's "focal length": view-space z of the focal plane,
    /// world units (> `image_plane_distance`).
    focus_distance: f32,
    /// `m`, the write-up's "aperture size": side of the square grid, in
    /// pixels of the scene's own resolution (≥ 0; 0 is a pinhole whose
    /// rays start on the image plane).
    aperture_pixels: f32,
    /// Derived: the grid side in pixels of the rendered film,
    /// `m·height/scene_height` (`m` at the scene's own size).
    film_pixels: f32,
    /// The write-up's jittered (`true`, default) or uniform (`false`) grid.
    /// Informational here: the sampler pattern
    /// ([`crate::sampling::sampler::SamplerKind::Stratified`] or
    /// [`crate::sampling::sampler::SamplerKind::Uniform`]) chosen by the
    /// scene builder realises it.
    jitter: bool,
    /// Derived: the grid side on the image plane, world units,
    /// `m·d·2·tan(fov_y/2)/height`.
    grid_side: f32,
}

/// Why `aperture_radius` and `aperture` are not keys of this model.
const APERTURE_NOTE: &str = "does not apply to model = \"image-plane\" (its aperture is the square grid of aperture_pixels pixels on the image plane)";

impl ImagePlaneLens {
    /// The sampler of the write-up's grid, the image-plane model's own
    /// lens samples: `stratified` (one jittered point per cell) with
    /// `jitter`, `uniform` (the cell centres) without (docs/seed-model.md).
    /// The one mapping the scene build, the viewer and `converge` use.
    pub fn grid_sampler(jitter: bool) -> SamplerKind {
        if jitter {
            SamplerKind::Stratified
        } else {
            SamplerKind::Uniform
        }
    }

    /// The `[camera.lens]` keys of `model = "image-plane"` beyond the
    /// camera-wide ones (sensor, focal length, shift).
    pub const KEYS: &'static [&'static str] = &[
        "image_plane_distance",
        "focus_distance",
        "focus_at",
        "focus_on",
        "aperture_pixels",
        "jitter",
    ];

    /// Why a key of another model does not apply here, where the plain
    /// "only applies to" would mislead.
    pub(crate) fn rejection_note(key: &str) -> Option<&'static str> {
        ["aperture_radius", "aperture"]
            .contains(&key)
            .then_some(APERTURE_NOTE)
    }

    /// Image-plane distance `d`, focal-plane distance `f` (world units,
    /// `f > d > 0`), grid side `m` pixels and jitter flag, on `film`.
    pub fn new(d: f32, f: f32, m: f32, jitter: bool, film: &Film) -> Self {
        Self::scaled(d, f, m, jitter, film, 1.0)
    }

    /// [`ImagePlaneLens::new`] for `m` in pixels of another resolution:
    /// `scale` film pixels per pixel of `m` (the rendered height over the
    /// scene's own).
    pub(crate) fn scaled(d: f32, f: f32, m: f32, jitter: bool, film: &Film, scale: f32) -> Self {
        let film_pixels = m * scale;
        Self {
            image_plane_distance: d,
            focus_distance: f,
            aperture_pixels: m,
            film_pixels,
            jitter,
            grid_side: film_pixels * d * film.plane_per_pixel(),
        }
    }

    /// `d`, world units.
    pub fn image_plane_distance(&self) -> f32 {
        self.image_plane_distance
    }

    /// `f`, world units.
    pub fn focus_distance(&self) -> f32 {
        self.focus_distance
    }

    /// `m`, pixels.
    pub fn aperture_pixels(&self) -> f32 {
        self.aperture_pixels
    }

    /// Jittered (`true`) or uniform grid.
    pub fn jitter(&self) -> bool {
        self.jitter
    }

    /// The grid side on the image plane, world units.
    pub fn grid_side(&self) -> f32 {
        self.grid_side
    }

    /// The focal point of image-plane point `q` (camera space, z = 1), by
    /// the write-up's similar triangles `P = e + (f·d'/d)·v` (`e` the eye
    /// at the origin, `v` the unit direction and `d'` the distance from the
    /// eye to the pixel's point `d·q` on the image plane). `P.z = f`.
    pub fn focal_point(&self, q: Vec3) -> Vec3 {
        let (d, f) = (self.image_plane_distance, self.focus_distance);
        let p = q * d;
        let d_prime = p.length();
        let v = p / d_prime;
        v * (f * d_prime / d)
    }

    /// The ray, built literally as the write-up does (camera space, eye
    /// `e` at the origin, image plane at `z = d`):
    ///
    /// 1. the pixel's point on the image plane `p = d·q`;
    /// 2. the focal point `P` ([`ImagePlaneLens::focal_point`]);
    /// 3. the grid point `g = p + δ`, with the grid offset
    ///    `δ = (u − ½)·m` pixels of the image plane (x right, y *up*, like
    ///    lens coordinates), one pixel being `d·2·tan(fov_y/2)/height`
    ///    world units;
    /// 4. the ray starts at `g` (on the image plane, not at the eye) and
    ///    goes through `P`. Weight 1.
    #[inline]
    pub(crate) fn ray(&self, frame: &CameraFrame, q: Vec3, u: Vec2) -> (Ray, Vec3) {
        let p = q * self.image_plane_distance;
        let focal = self.focal_point(q);
        let delta = (u - Vec2::splat(0.5)) * self.grid_side;
        let g = p + Vec3::new(delta.x, delta.y, 0.0);
        (
            Ray {
                o: frame.to_world_point(g),
                d: frame.to_world_dir(focal - g).normalize(),
            },
            Vec3::ONE,
        )
    }

    /// The thin lens the model equals: a ray from grid offset `δ` through
    /// `P` crosses the eye plane (z = 0) at `δ·f/(f − d)`, whatever the
    /// pixel, so the model is a thin lens at the eye with a square aperture
    /// of side `S = grid_side·f/(f − d)` (circumradius `S/√2`) focused at
    /// `f`; lens sample `u` maps to the same ray in both.
    pub fn equivalent_thin_lens(&self) -> ThinLens {
        let (d, f) = (self.image_plane_distance, self.focus_distance);
        ThinLens::new(
            self.grid_side * f / (f - d) * std::f32::consts::FRAC_1_SQRT_2,
            f,
            Aperture::Square,
            ThinOptions::default(),
            1.0,
        )
    }

    /// The side, in pixels, of the square blur of a point at view depth
    /// `z` (world units): `c(z) = m·d·(z − f) / (z·(f − d))` (from the
    /// equivalent thin lens: `S·|z − f|/z` on the focal plane, one pixel
    /// there being `f·2·tan(fov_y/2)/height`). Independent of fov and
    /// resolution: `c(d) = m`, `c(∞) = m·d/(f − d)`. Signed like
    /// [`crate::camera::Camera::coc_pixels`] (negative for `z < f`).
    pub fn blur_pixels(&self, z: f32) -> f32 {
        let (d, f, m) = (
            self.image_plane_distance,
            self.focus_distance,
            self.film_pixels,
        );
        m * d * (z - f) / (z * (f - d))
    }

    /// `dofray:*` metadata of the lens.
    pub(crate) fn metadata(&self, m: &mut Vec<(String, String)>) {
        let f = self.focus_distance;
        let d = self.image_plane_distance;
        let grid_side = self.grid_side;
        m.push(("dofray:lens_model".into(), "image-plane".into()));
        m.push(("dofray:image_plane_distance".into(), format!("{d}")));
        m.push(("dofray:focus_distance".into(), format!("{f}")));
        m.push((
            "dofray:aperture_pixels".into(),
            format!("{}", self.aperture_pixels),
        ));
        m.push(("dofray:jitter".into(), format!("{}", self.jitter)));
        m.push(("dofray:grid_side".into(), format!("{grid_side}")));
        m.push((
            "dofray:equivalent_thin_lens".into(),
            format!(
                "square aperture of side {} focused at {f}",
                grid_side * f / (f - d)
            ),
        ));
    }

    /// Reads `model = "image-plane"` from `[camera.lens]` (path `lp`):
    /// `image_plane_distance` d > 0 (default 1), `focus_distance` f > d
    /// (default: the depth of `look_at`), `aperture_pixels` m in
    /// [0, 16·MAX_IMAGE_SIDE] in pixels of the scene's own resolution
    /// (required), `jitter` (default true); or autofocus `focus_at` /
    /// `focus_on` instead of `focus_distance`, resolved at assembly.
    pub(crate) fn from_desc(
        cx: &Ctx,
        lp: &KeyPath,
        l: &LensDesc,
        film: &Film,
        s: &FilmSize,
        look_at_distance: f32,
    ) -> R<ImagePlanePlan> {
        let d = cx.positive(
            &lp.key("image_plane_distance"),
            l.image_plane_distance.unwrap_or(1.0),
        )?;
        let (f, focus) = ThinLens::read_focus(cx, lp, l, s, look_at_distance)?;
        if f <= d && focus.is_none() {
            return Err(if l.focus_distance.is_some() {
                cx.err(
                    &lp.key("focus_distance"),
                    format!("the focal plane must lie beyond the image plane: focus_distance (f = {f}) must be greater than image_plane_distance (d = {d})"),
                )
            } else {
                cx.err(
                    &lp.key("image_plane_distance"),
                    format!("the focal plane must lie beyond the image plane: without focus_distance it is at the depth of camera.look_at (f = {f}), which must be greater than image_plane_distance (d = {d}); set focus_distance or move look_at"),
                )
            });
        }
        let m = cx.required(
            &lp.key("aperture_pixels"),
            &l.aperture_pixels,
            "model = \"image-plane\"",
        )?;
        let m = cx.finite(&lp.key("aperture_pixels"), *m)?;
        if m < 0.0 {
            return Err(cx.err(
                &lp.key("aperture_pixels"),
                format!("the grid side must not be negative (got {m} pixels)"),
            ));
        }
        if m > MAX_IMAGE_SIDE as f32 * 16.0 {
            return Err(cx.err(
                &lp.key("aperture_pixels"),
                format!(
                    "the grid side must be at most {} pixels, 16 times the largest image side (got {})",
                    MAX_IMAGE_SIDE * 16,
                    show(m as f64)
                ),
            ));
        }
        let scale = aperture_pixel_side(cx, film, s) / film.plane_per_pixel();
        Ok(ImagePlanePlan {
            lens: Self::scaled(d, f, m, l.jitter.unwrap_or(true), film, scale),
            focus,
        })
    }
}

/// A validated `model = "image-plane"`: the lens, and the autofocus
/// request that sets its focus distance once the primitives are built.
pub(crate) struct ImagePlanePlan {
    /// The lens at its given (or default) focus distance.
    lens: ImagePlaneLens,
    /// `focus_at` / `focus_on`.
    pub(crate) focus: Option<FocusPlan>,
}

impl ImagePlanePlan {
    /// The lens at its given (or default) focus distance.
    pub(crate) fn lens(&self) -> &ImagePlaneLens {
        &self.lens
    }

    /// Jittered (`true`) or uniform grid.
    pub(crate) fn jitter(&self) -> bool {
        self.lens.jitter
    }

    /// Chooses the grid pattern (the sampler follows it).
    pub(crate) fn set_jitter(&mut self, jitter: bool) {
        self.lens.jitter = jitter;
    }

    /// The lens, focused at `focus` (the autofocus distance, > `d`) when
    /// there is one. The grid side does not depend on the focus.
    pub(crate) fn build(self, focus: Option<f32>) -> ImagePlaneLens {
        match focus {
            Some(f) => ImagePlaneLens {
                focus_distance: f,
                ..self.lens
            },
            None => self.lens,
        }
    }
}

/// Image-plane units (on the plane z = 1) of one pixel of the scene's
/// own resolution, the unit of `aperture_pixels`: a preview at another
/// size has the same blur relative to the image.
pub(crate) fn aperture_pixel_side(cx: &Ctx, film: &Film, s: &FilmSize) -> f32 {
    let d = FilmSize::DEFAULT;
    let (_, hs) = cx.scene_size((d.width, d.height));
    film.plane_per_pixel() * (s.height as f32 / hs as f32)
}

#[cfg(test)]
mod tests {
    use crate::camera::Lens;
    use crate::scene::build::load_scene_text;

    #[test]
    fn image_plane_lens_from_a_desc_derives_its_grid_side() {
        let l = load_scene_text(
            "[camera]\nfov = 40\n[camera.lens]\nmodel = \"image-plane\"\nimage_plane_distance = 0.5\nfocus_distance = 2\naperture_pixels = 8\njitter = false\n[film]\nwidth = 40\nheight = 20\n",
        )
        .unwrap();
        let cam = &l.scene.camera;
        let Lens::ImagePlane(ip) = cam.lens() else {
            panic!("not the image-plane model")
        };
        assert_eq!(
            (
                ip.image_plane_distance(),
                ip.focus_distance(),
                ip.aperture_pixels()
            ),
            (0.5, 2.0, 8.0)
        );
        assert!(!ip.jitter());
        // m·d pixels of the image plane at z = 1: m·d·2·tan(fov/2)/height.
        let want = 8.0 * 0.5 * (2.0 * 20f32.to_radians().tan() / 20.0);
        assert!((ip.grid_side() - want).abs() < 1e-6 * want);
        // The equivalent thin lens: side grid·f/(f − d), focused at f.
        let eq = ip.equivalent_thin_lens();
        let side = ip.grid_side() * 2.0 / 1.5;
        assert!((eq.aperture_radius() * std::f32::consts::SQRT_2 - side).abs() < 1e-6);
        assert_eq!(eq.focus_distance(), 2.0);
        // The uniform grid picks the uniform sampler.
        assert_eq!(l.settings.sampler.name(), "uniform");
    }
}
