//! The viewer's parameters: lens model, aperture, focus, sampler, aperture
//! shape, view mode and camera placement. They are applied to the scene
//! description ([`ViewState::apply`]) and the scene is built again by the
//! scene builder from the edited text ([`super::source`]), so every value
//! the viewer sets is validated exactly as `dofray render` validates a
//! file.

use crate::camera::{LensModel, Sensor};
use crate::denoise::Quality;
use crate::sampling::sampler::SamplerKind;
use crate::scene::Scene;
use crate::scene::file::{ApertureDesc, DenoiseDesc, PolygonDesc, SceneDescription};
use glam::DVec3;

/// One third of a photographic stop as an f-number factor: `2^(1/6)`
/// (a full stop multiplies N by √2, halving the aperture's area).
pub const THIRD_STOP: f64 = 1.122_462_048_309_373; // 2^(1/6)

/// Focus step of `,` / `.` and the mouse wheel: the focus distance is
/// multiplied or divided by this (4 %, relative so that it is a small step
/// at every distance).
pub const FOCUS_STEP: f64 = 1.04;

/// f-number of the lens the viewer opens when a pinhole scene is switched to
/// a lens model (`2`, `3`, `]`, `[`).
pub const DEFAULT_F_NUMBER: f64 = 8.0;

/// What the window shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewMode {
    /// The rendered image.
    Beauty,
    /// View-axis depth in false colour (near warm, far cool, misses black).
    Depth,
    /// Signed circle of confusion, diverging colour map: blue in front of
    /// the focus plane, white at it, red behind.
    Coc,
    /// The beauty image with pixels whose |CoC| < 1 px highlighted.
    FocusPeaking,
}

impl ViewMode {
    /// Every mode, in the order `V` cycles through them.
    pub const ALL: [ViewMode; 4] = [
        ViewMode::Beauty,
        ViewMode::Depth,
        ViewMode::Coc,
        ViewMode::FocusPeaking,
    ];

    /// Its name in the HUD.
    pub fn name(self) -> &'static str {
        match self {
            ViewMode::Beauty => "beauty",
            ViewMode::Depth => "depth",
            ViewMode::Coc => "signed CoC",
            ViewMode::FocusPeaking => "focus peaking",
        }
    }

    /// The next mode of the cycle.
    pub fn next(self) -> Self {
        cycle(&Self::ALL, self)
    }
}

/// Aperture shapes `B` cycles through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ApertureChoice {
    Circle,
    Blades5,
    Blades6,
    Blades8,
    Square,
}

impl ApertureChoice {
    /// Every shape, in the order `B` cycles through them.
    pub const ALL: [ApertureChoice; 5] = [
        ApertureChoice::Circle,
        ApertureChoice::Blades5,
        ApertureChoice::Blades6,
        ApertureChoice::Blades8,
        ApertureChoice::Square,
    ];

    /// Its name in the HUD and in saved file names.
    pub fn name(self) -> &'static str {
        match self {
            ApertureChoice::Circle => "circle",
            ApertureChoice::Blades5 => "5 blades",
            ApertureChoice::Blades6 => "6 blades",
            ApertureChoice::Blades8 => "8 blades",
            ApertureChoice::Square => "square",
        }
    }

    /// The scene file's `[camera.lens] aperture` value.
    pub fn desc(self) -> ApertureDesc {
        let blades = |n| {
            ApertureDesc::Polygon(PolygonDesc {
                blades: Some(n),
                rotation_deg: 0.0,
                roundness: None,
                image: None,
                keep_exposure: None,
            })
        };
        match self {
            ApertureChoice::Circle => ApertureDesc::Named("circle".into()),
            ApertureChoice::Blades5 => blades(5),
            ApertureChoice::Blades6 => blades(6),
            ApertureChoice::Blades8 => blades(8),
            ApertureChoice::Square => ApertureDesc::Named("square".into()),
        }
    }
}

/// The element after `x` in `all`, wrapping around (the first one when `x`
/// is not in it).
pub fn cycle<T: Copy + PartialEq>(all: &[T], x: T) -> T {
    let i = all.iter().position(|&a| a == x).map_or(0, |i| i + 1);
    all[i % all.len()]
}

/// Samplers `S` cycles through.
pub const SAMPLERS: [SamplerKind; 5] = [
    SamplerKind::Independent,
    SamplerKind::Stratified,
    SamplerKind::Uniform,
    SamplerKind::Sobol,
    SamplerKind::ZSobol,
];

/// Whether a sampler's image after `n` samples of a progressive render is
/// the image of a render with `spp = n` (its pattern does not depend on the
/// planned total). `stratified` and `uniform` lay out a k×l grid for the
/// total, and `zsobol` indexes its Sobol sequence by the Morton code of
/// the pixel times the total sample count (the total fixes which stretch of
/// the sequence each pixel gets), so these three render the target in one
/// pass.
pub fn is_progressive(s: SamplerKind) -> bool {
    match s {
        SamplerKind::Independent | SamplerKind::Sobol => true,
        SamplerKind::Stratified | SamplerKind::Uniform | SamplerKind::ZSobol => false,
    }
}

/// The camera placement: eye, target and up, world units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
}

/// The viewer's parameters. The lens is held model-independently as the
/// thin lens it is or equals (docs/seed-model.md): the image-plane model
/// is a thin lens with a square aperture of circumradius `aperture_radius`
/// focused at `focus_distance`, so switching models keeps the blur.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewState {
    pub model: LensModel,
    /// Aperture radius of the thin lens (or the circumradius of the
    /// image-plane model's equivalent square), world units, > 0. Kept while
    /// the model is the pinhole, for the way back.
    pub aperture_radius: f64,
    /// Focal length of the scene's lens, world units (the realistic lens's
    /// effective focal length): its f-number is `focal_length / (2·r)`.
    pub focal_length: f64,
    /// Focus distance along the view axis, world units, > 0.
    pub focus_distance: f64,
    /// Image-plane model: distance from the eye to the image plane, world
    /// units (the scene's, default 1).
    pub image_plane_distance: f64,
    /// Image-plane model: jittered grid.
    pub jitter: bool,
    pub sampler: SamplerKind,
    /// `None`: the scene's own aperture.
    pub aperture: Option<ApertureChoice>,
    pub view_mode: ViewMode,
    pub placement: Placement,
    /// The placement the scene itself gives (its camera keys, or the glTF
    /// camera of `from_gltf`): the scene's camera keys are written only
    /// once the placement differs from it.
    pub scene_placement: Placement,
    /// Whether the HUD is drawn.
    pub hud: bool,
    /// Whether the key map is drawn.
    pub help: bool,
    /// The animation frame shown (0 for a still scene).
    pub frame: u32,
    /// `D`: the denoised display and its quality; `None` off. Display
    /// only (the passes carry the guides either way), written by `W`.
    pub denoise: Option<Quality>,
}

/// The quality of the viewer's denoised display (`D`): "fast" for `[render]
/// denoise = true` and when the scene says nothing, else the scene's.
pub const VIEW_QUALITY: Quality = Quality::Fast;

/// The viewer's reading of `[render] denoise`: `true` is
/// [`VIEW_QUALITY`] (a batch render's is "high"), a name that quality.
pub fn view_denoise(d: Option<&DenoiseDesc>) -> Option<Quality> {
    match d {
        None | Some(DenoiseDesc::Bool(false)) => None,
        Some(DenoiseDesc::Bool(true)) => Some(VIEW_QUALITY),
        Some(DenoiseDesc::Name(n)) => Quality::from_name(n),
    }
}

impl ViewState {
    /// The state of a built scene (`scene` built from `desc`).
    pub fn of_scene(scene: &Scene, desc: &SceneDescription, sampler: SamplerKind) -> Self {
        let cam = &scene.camera;
        let lens = cam.lens();
        let model = lens.model();
        let thin = lens.thin_equivalent();
        let centre_depth = {
            let s = crate::render::aov::centre_sample(scene, cam.width() / 2, cam.height() / 2);
            if s.depth.is_finite() {
                s.depth as f64
            } else {
                10.0
            }
        };
        let (aperture_radius, focus_distance) = match &thin {
            Some(t) => (t.aperture_radius() as f64, t.focus_distance() as f64),
            None => (
                cam.sensor().aperture_radius_for(DEFAULT_F_NUMBER as f32) as f64,
                centre_depth,
            ),
        };
        let d = desc.camera.as_ref();
        let l = d.map(|c| &c.lens);
        // The file's own numbers where they are the thin lens's.
        let (aperture_radius, focus_distance) = match (model, l) {
            (LensModel::Thin, Some(l)) => (
                l.aperture_radius.unwrap_or(aperture_radius),
                l.focus_distance.unwrap_or(focus_distance),
            ),
            _ => (aperture_radius, focus_distance),
        };
        let v = |a: Option<[f64; 3]>, default: [f64; 3]| DVec3::from(a.unwrap_or(default));
        let frame = &cam.frame;
        // The file's own numbers where it has them (f64, written back as
        // they were), else the built camera's.
        let position = d
            .and_then(|c| c.position)
            .map(DVec3::from)
            .unwrap_or_else(|| frame.to_world_point(glam::Vec3::ZERO).as_dvec3());
        let forward = frame.to_world_dir(glam::Vec3::Z).as_dvec3();
        let look_at = d
            .and_then(|c| c.look_at)
            .map(DVec3::from)
            .unwrap_or(position + forward * focus_distance);
        let placement = Placement {
            position,
            look_at,
            up: v(d.and_then(|c| c.up), [0.0, 1.0, 0.0]),
        };
        ViewState {
            model,
            aperture_radius,
            focal_length: cam.sensor().focal_length() as f64,
            focus_distance,
            image_plane_distance: l.and_then(|l| l.image_plane_distance).unwrap_or(1.0),
            jitter: l.and_then(|l| l.jitter).unwrap_or(true),
            sampler,
            aperture: None,
            view_mode: ViewMode::Beauty,
            placement,
            scene_placement: placement,
            hud: true,
            help: false,
            frame: 0,
            denoise: view_denoise(desc.render.denoise.as_ref()),
        }
    }

    /// The display-only parts of `self` ([`ViewMode`], HUD, key map,
    /// `D`) laid over `other`: a reset, a refused change and a frame step
    /// keep them.
    pub fn with_display_of(&self, other: &ViewState) -> ViewState {
        ViewState {
            view_mode: self.view_mode,
            hud: self.hud,
            help: self.help,
            denoise: self.denoise,
            ..other.clone()
        }
    }

    /// The sampler the render uses: the chosen one, except for the
    /// image-plane model, whose grid is the `stratified` pattern with
    /// jitter and the `uniform` one without (docs/seed-model.md).
    pub fn effective_sampler(&self) -> SamplerKind {
        match self.model {
            LensModel::ImagePlane => crate::camera::ImagePlaneLens::grid_sampler(self.jitter),
            LensModel::Pinhole | LensModel::Thin | LensModel::Realistic => self.sampler,
        }
    }

    /// The f-number of the current aperture for `sensor`:
    /// `N = f / (2·r)` (focal length and radius in world units).
    pub fn f_number(&self, sensor: &Sensor) -> f64 {
        sensor.focal_length() as f64 / (2.0 * self.aperture_radius)
    }

    /// Image-plane model: the grid side `m` (pixels) whose equivalent thin
    /// lens has circumradius `aperture_radius`, for a film `height` pixels
    /// high with vertical field of view `fov_y` (radians):
    /// `S = √2·r`, `s = d·2·tan(fov/2)/height`, `m = S·(f − d)/(s·f)`.
    pub fn aperture_pixels(&self, fov_y: f64, height: u32) -> f64 {
        let (d, f) = (self.image_plane_distance, self.focus_distance);
        let s = d * 2.0 * (fov_y / 2.0).tan() / height as f64;
        std::f64::consts::SQRT_2 * self.aperture_radius * (f - d) / (s * f)
    }

    /// Writes the state into the scene description: camera placement (once
    /// moved from the scene's), lens model and that model's keys (the keys
    /// the model does not accept removed, so the builder's "only applies
    /// to" checks pass), sampler. `fov_y` (radians) and `height` (pixels)
    /// are the film's: the image-plane model's grid side, and the field of
    /// view a moved `from_gltf` camera keeps.
    pub fn apply(&self, desc: &mut SceneDescription, fov_y: f64, height: u32) {
        desc.render.sampler = Some(self.effective_sampler().name().to_string());
        // `D`: the file's own value where it means the shown quality,
        // else `true` (the viewer's "fast") or the quality's name.
        let r = &mut desc.render;
        if view_denoise(r.denoise.as_ref()) != self.denoise {
            r.denoise = match self.denoise {
                None => None,
                Some(VIEW_QUALITY) => Some(DenoiseDesc::Bool(true)),
                Some(q) => Some(DenoiseDesc::Name(q.name().into())),
            };
        }
        let cam = desc.camera.get_or_insert_with(Default::default);
        if self.placement != self.scene_placement {
            // A glTF camera gives the placement and the field of view: a
            // moved one becomes explicit keys, its field of view kept.
            if cam.from_gltf.take().is_some() && cam.lens.focal_length_mm.is_none() {
                cam.fov = Some(fov_y.to_degrees());
            }
            cam.position = Some(self.placement.position.to_array());
            cam.look_at = Some(self.placement.look_at.to_array());
            cam.up = Some(self.placement.up.to_array());
        }
        let lens = &mut cam.lens;
        lens.model = Some(self.model.name().to_string());
        LensModel::retain_keys_of(lens, self.model);
        match self.model {
            LensModel::Pinhole => {}
            LensModel::Thin => {
                lens.aperture_radius = Some(self.aperture_radius);
                lens.f_number = None;
                lens.focus_distance = Some(self.focus_distance);
                lens.focus_at = None;
                lens.focus_on = None;
                if let Some(a) = self.aperture {
                    lens.aperture = Some(a.desc());
                }
            }
            // The prescription stays the file's; the stop follows the
            // aperture as an f-number (entrance pupil radius
            // `aperture_radius`, `N = f / (2·r)`), the focus by unit focusing.
            LensModel::Realistic => {
                lens.f_number = Some(self.focal_length / (2.0 * self.aperture_radius));
                lens.aperture_diameter_mm = None;
                lens.focus_distance = Some(self.focus_distance);
                lens.focus_at = None;
                lens.focus_on = None;
                if let Some(a) = self.aperture {
                    lens.aperture = Some(a.desc());
                }
            }
            LensModel::ImagePlane => {
                lens.focus_distance = Some(self.focus_distance);
                lens.image_plane_distance = Some(self.image_plane_distance);
                lens.aperture_pixels = Some(self.aperture_pixels(fov_y, height));
                lens.jitter = Some(self.jitter);
            }
        }
    }
}
