//! `[camera]` and `[camera.lens]`: frame, sensor, film and the common lens
//! keys here; each lens model reads its own keys next to its type
//! ([`LensPlan::from_desc`]). The camera is built whole at assembly
//! ([`Build::build_camera`]), once the aperture image is loaded and the
//! autofocus distance known.

use super::{
    ApertureDesc, Assets, Build, Camera, CameraFrame, CameraPlan, FULL_FRAME_HEIGHT_MM,
    FULL_FRAME_WIDTH_MM, ImageAperture, KeyPath, Lens, MIN_FOV_DEG, Pinhole, Primitives, R,
    SamplerKind, SceneDescription, Sensor, Settings, ShapeInfo, scene_file, show,
};
use crate::camera::aperture::ApertureImageError;
use crate::camera::focus::FocusPlan;
use crate::camera::realistic::RealisticPlan;
use crate::camera::{Film, ImagePlaneLens, LensModel, LensPlan, ThinLens};
use crate::scene::focus;
use glam::Vec2;

impl Build {
    pub(super) fn camera(&self, d: &SceneDescription, s: &Settings) -> R<CameraPlan> {
        let path = KeyPath::root().key("camera");
        let default = Default::default();
        let c = d.camera.as_ref().unwrap_or(&default);
        let (frame, look_at_distance) = self.camera_frame(&path, c)?;
        let lp = path.key("lens");
        let l = &c.lens;
        let sensor = self.sensor(&path, c, s)?;
        let fov = self.fov(&path, c, &sensor)?;
        let shift = self.shift(&lp, l, &sensor)?;
        let film = Film::new(s.width, s.height, fov, shift);
        let switch = self.lens_switch(&lp, l, &sensor, &film, s, look_at_distance)?;
        self.reject_foreign_lens_keys(&lp, switch.model, &switch.ignored)?;
        let lens = LensPlan::from_desc(
            switch.model,
            self,
            &lp,
            &switch.lens,
            &sensor,
            &film,
            &s.film_size(),
            look_at_distance,
        )?;
        let (sensor, film) = self.lens_focal_length(&lp, &switch.lens, s, &lens, sensor, film)?;
        Ok(CameraPlan {
            frame,
            film,
            sensor,
            lens,
            lens_switched: switch.by.is_some(),
        })
    }

    /// The lens model and the `[camera.lens]` it reads.
    ///
    /// The model is the file's (`model`, or inferred from its keys) unless
    /// a flag switches it: `--lens-model`, or a flag that sets a key of
    /// exactly one model which the file's model lacks (`--aperture-pixels`
    /// on a thin lens switches to `"image-plane"`, `--f-number` on an
    /// image-plane lens to `"thin"`). Then the file's keys of the other
    /// model are ignored, with one note naming them, and the file's lens is
    /// converted where the new model needs what it gave
    /// ([`Build::convert_lens`]). Keys of another model given by the file
    /// itself stay errors ([`Build::reject_foreign_lens_keys`]).
    fn lens_switch(
        &self,
        lp: &KeyPath,
        l: &scene_file::LensDesc,
        sensor: &Sensor,
        film: &Film,
        s: &Settings,
        look_at_distance: f32,
    ) -> R<LensSwitch> {
        let model_flag = self.given_by_flag(&lp.key("model"));
        let file_model = self.file_lens_model(lp, model_flag)?;
        let (model, by) = self.switched_model(lp, l, file_model, model_flag)?;
        let mut lens = l.clone();
        let Some(by) = by else {
            return Ok(LensSwitch {
                model,
                lens,
                ignored: Vec::new(),
                by,
            });
        };
        if !model_flag {
            lens.model = Some(model.name().to_string());
        }
        let ignored = self.ignored_lens_keys(lp, model, model_flag);
        let converted = self.convert_lens(
            lp,
            file_model,
            model,
            (l, &mut lens),
            sensor,
            film,
            s,
            look_at_distance,
        )?;
        for k in &ignored {
            lens.clear(k);
        }
        let mut note = format!(
            "{by}: lens model \"{}\" instead of the scene's \"{}\"",
            model.name(),
            file_model.name()
        );
        if !ignored.is_empty() {
            note += &format!(
                "; ignoring the scene's [camera.lens] {}",
                ignored.join(", ")
            );
        }
        if let Some(c) = converted {
            note += "; ";
            note += &c;
        }
        self.note(note);
        Ok(LensSwitch {
            model,
            lens,
            ignored,
            by: Some(by),
        })
    }

    /// The file's own lens model: its `model`, or inferred from its keys.
    /// A model `--lens-model` replaces (`model_flag`) may be misspelt: the
    /// flag decides.
    fn file_lens_model(&self, lp: &KeyPath, model_flag: bool) -> R<LensModel> {
        let model_key = lp.key("model");
        let file = &self.scene_lens;
        Ok(match (&file.model, model_flag) {
            (Some(m), false) => self.kind(&model_key, m)?,
            (Some(m), true) => self.kind(&model_key, m).unwrap_or(LensModel::infer(file)),
            (None, _) => LensModel::infer(file),
        })
    }

    /// The model to build and the flag that switched to it (`None`: the
    /// file's model `file_model` stands): `--lens-model`, or the one model
    /// that takes every model-specific key the flags give.
    fn switched_model(
        &self,
        lp: &KeyPath,
        l: &scene_file::LensDesc,
        file_model: LensModel,
        model_flag: bool,
    ) -> R<(LensModel, Option<&'static str>)> {
        if model_flag {
            let m = self.kind(&lp.key("model"), l.model.as_deref().unwrap_or_default())?;
            return Ok((m, (m != file_model).then_some("--lens-model")));
        }
        // The model-specific keys the flags give.
        let flag_keys: Vec<(&'static str, &'static str)> = LensModel::ALL
            .iter()
            .flat_map(|m| m.keys())
            .filter_map(|&k| self.flag_of(&lp.key(k)).map(|f| (k, f)))
            .collect();
        let accepting: Vec<LensModel> = LensModel::ALL
            .into_iter()
            .filter(|m| flag_keys.iter().all(|(k, _)| m.keys().contains(k)))
            .collect();
        Ok(match (&flag_keys[..], &accepting[..]) {
            ([], _) => (file_model, None),
            (_, _) if accepting.contains(&file_model) => (file_model, None),
            ([(_, flag), ..], [only]) => (*only, Some(*flag)),
            // Several take them (the thin and the realistic lens both
            // have an f-number): the thin lens, which needs nothing
            // else (the realistic one needs a prescription).
            ([(_, flag), ..], several) if several.contains(&LensModel::Thin) => {
                (LensModel::Thin, Some(*flag))
            }
            // No model or several take every flag: validation says
            // which key does not apply.
            (_, _) => (file_model, None),
        })
    }

    /// The file's `[camera.lens]` keys a switch to `model` ignores: its
    /// `model` (unless `--lens-model` gave one), and the keys of other
    /// models that no flag gives.
    fn ignored_lens_keys(
        &self,
        lp: &KeyPath,
        model: LensModel,
        model_flag: bool,
    ) -> Vec<&'static str> {
        let mut ignored = Vec::new();
        if !model_flag && self.in_file(&lp.key("model")) {
            ignored.push("model");
        }
        for owner in LensModel::ALL {
            for &k in owner.keys() {
                let key = lp.key(k);
                if !model.keys().contains(&k)
                    && self.in_file(&key)
                    && !self.given_by_flag(&key)
                    && !ignored.contains(&k)
                {
                    ignored.push(k);
                }
            }
        }
        ignored
    }

    /// Converts the file's lens `from` into the settings of model `to`
    /// where the flags do not give them (`l` the lens before the switch,
    /// `lens` the one `to` reads); the description of what it chose, if it
    /// chose anything.
    ///
    /// - thin → image-plane: `aperture_pixels` such that the equivalent
    ///   square aperture ([`crate::camera::ImagePlaneLens::equivalent_thin_lens`])
    ///   is the square inscribed in the thin lens's aperture circle (radius
    ///   `A`) at the focus distance `f` (given, or the depth of `look_at`):
    ///   `m = √2·A·(f − d)/(f·d·p)`, `p` the pixel side on the plane at
    ///   z = 1 of the scene's own resolution; `image_plane_distance`
    ///   `d = min(1, f/2)` unless given (it only sets the near clipping).
    /// - image-plane → thin: its equivalent thin lens, a square aperture
    ///   of circumradius `S/√2`.
    /// - pinhole or realistic → thin, without an aperture from the flags:
    ///   `f_number = 8` ([`SWITCH_F_NUMBER`]); → image-plane: the grid of a
    ///   thin lens at that f-number, as above.
    /// - anything → pinhole or realistic: nothing to convert.
    #[allow(clippy::too_many_arguments)]
    fn convert_lens(
        &self,
        lp: &KeyPath,
        from: LensModel,
        to: LensModel,
        (l, lens): (&scene_file::LensDesc, &mut scene_file::LensDesc),
        sensor: &Sensor,
        film: &Film,
        s: &Settings,
        look_at_distance: f32,
    ) -> R<Option<String>> {
        match to {
            // The realistic lens takes its focal length and stop from its
            // prescription: nothing of another model carries over.
            LensModel::Pinhole | LensModel::Realistic => Ok(None),
            LensModel::ImagePlane => {
                if from == LensModel::ImagePlane {
                    return Ok(None);
                }
                let f = match l.focus_distance {
                    Some(f) => self.positive(&lp.key("focus_distance"), f)?,
                    None => look_at_distance,
                };
                let (d, d_note) = match l.image_plane_distance {
                    Some(d) => (self.positive(&lp.key("image_plane_distance"), d)?, None),
                    None => {
                        let d = (0.5 * f).min(1.0);
                        lens.image_plane_distance = Some(d as f64);
                        (d, Some(format!("image_plane_distance = {d}")))
                    }
                };
                if l.aperture_pixels.is_some() {
                    return Ok(d_note);
                }
                // The thin lens's aperture, or (from a pinhole or a
                // realistic lens, whose stop is its own) the default f-number's.
                let (a, from_note) = if from == LensModel::Thin {
                    (ThinLens::read_radius(self, lp, l, sensor)?, "the thin lens")
                } else {
                    (
                        sensor.aperture_radius_for(SWITCH_F_NUMBER),
                        "a thin lens at the default f-number of a switch",
                    )
                };
                let pixel =
                    crate::camera::image_plane::aperture_pixel_side(self, film, &s.film_size());
                let m = std::f32::consts::SQRT_2 * a * (f - d) / (f * d * pixel);
                lens.aperture_pixels = Some(m as f64);
                let d_note = d_note.map(|n| format!(" and {n}")).unwrap_or_default();
                Ok(Some(format!(
                    "aperture_pixels = {m}{d_note} from {from_note} (its equivalent square aperture is inscribed in the aperture circle of radius {a} at focus distance {f})"
                )))
            }
            LensModel::Thin if from != LensModel::ImagePlane => {
                // A pinhole or a realistic lens switched to a thin lens
                // without an aperture from the flags: f/SWITCH_F_NUMBER.
                if lens.aperture_radius.is_some() || lens.f_number.is_some() {
                    return Ok(None);
                }
                lens.f_number = Some(SWITCH_F_NUMBER as f64);
                Ok(Some(format!(
                    "f_number = {SWITCH_F_NUMBER} (the scene's lens has no aperture of a thin lens; --f-number or --aperture-radius sets it)"
                )))
            }
            LensModel::Thin => {
                if from != LensModel::ImagePlane
                    || l.aperture_radius.is_some()
                    || l.f_number.is_some()
                {
                    return Ok(None);
                }
                let mut ip_desc = l.clone();
                ip_desc.focus_at = None;
                ip_desc.focus_on = None;
                let ip = ImagePlaneLens::from_desc(
                    self,
                    lp,
                    &ip_desc,
                    film,
                    &s.film_size(),
                    look_at_distance,
                )?;
                let eq = ip.lens().equivalent_thin_lens();
                let a = eq.aperture_radius();
                lens.aperture_radius = Some(a as f64);
                if lens.aperture.is_none() {
                    lens.aperture = Some(ApertureDesc::Named("square".into()));
                }
                Ok(Some(format!(
                    "aperture_radius = {a} with a square aperture: the image-plane lens's equivalent thin lens"
                )))
            }
        }
    }

    /// A lens with its own focal length (the realistic lens's, from its
    /// prescription) sets the sensor's, and with it the field of view and
    /// the shift in image-plane units.
    fn lens_focal_length(
        &self,
        lp: &KeyPath,
        l: &scene_file::LensDesc,
        s: &Settings,
        lens: &LensPlan,
        sensor: Sensor,
        film: Film,
    ) -> R<(Sensor, Film)> {
        let Some(focal_length_mm) = lens.focal_length_mm() else {
            return Ok((sensor, film));
        };
        let sensor = Sensor {
            focal_length_mm,
            ..sensor
        };
        let shift = self.shift(lp, l, &sensor)?;
        let fov = sensor.fov_y().to_degrees();
        Ok((sensor, Film::new(s.width, s.height, fov, shift)))
    }

    /// `position`, `look_at`, `up` (defaults `[0, 0, 5]`, the origin, +y):
    /// the frame, and the distance to `look_at` (the default focus).
    fn camera_frame(&self, path: &KeyPath, c: &scene_file::CameraDesc) -> R<(CameraFrame, f32)> {
        let position = self.vec3(&path.key("position"), c.position.unwrap_or([0.0, 0.0, 5.0]))?;
        let look_at = self.vec3(&path.key("look_at"), c.look_at.unwrap_or([0.0, 0.0, 0.0]))?;
        let up = self.vec3(&path.key("up"), c.up.unwrap_or([0.0, 1.0, 0.0]))?;
        self.in_world(&path.key("position"), [position])?;
        self.in_world(&path.key("look_at"), [look_at])?;
        let frame = CameraFrame::look_at(position, look_at, up).ok_or_else(|| {
            if (look_at - position).length() <= 1e-12 * position.length().max(1.0) {
                self.err(&path.key("look_at"), "must differ from position")
            } else {
                self.err(
                    &path.key("up"),
                    "must be a non-zero vector not parallel to the view direction (look_at − position)",
                )
            }
        })?;
        Ok((frame, (look_at - position).length()))
    }

    /// The vertical field of view of `sensor`, degrees, in
    /// [`MIN_FOV_DEG`, 180).
    fn fov(&self, path: &KeyPath, c: &scene_file::CameraDesc, sensor: &Sensor) -> R<f32> {
        let lp = path.key("lens");
        let fov = sensor.fov_y().to_degrees();
        if !(MIN_FOV_DEG..180.0).contains(&fov) {
            return Err(if c.lens.focal_length_mm.is_some() {
                self.err(
                    &lp.key("focal_length_mm"),
                    format!(
                        "gives a vertical field of view of {}° on the {} mm film height; it must be between {MIN_FOV_DEG}° and 180°",
                        show(fov as f64),
                        sensor.film_height_mm
                    ),
                )
            } else {
                self.err(
                    &path.key("fov"),
                    format!(
                        "must be between {MIN_FOV_DEG} and 180 degrees (got {})",
                        show(c.fov.unwrap_or(fov as f64))
                    ),
                )
            });
        }
        Ok(fov)
    }

    /// `shift_mm` (any model): within ±10 sensor sides, in image-plane
    /// units (the film height in mm spans `2·tan(fov/2)`); zero if absent.
    fn shift(&self, lp: &KeyPath, l: &scene_file::LensDesc, sensor: &Sensor) -> R<Vec2> {
        let Some(sh) = l.shift_mm else {
            return Ok(Vec2::ZERO);
        };
        let k = lp.key("shift_mm");
        let mm = Vec2::new(
            self.finite(&k.index(0), sh[0])?,
            self.finite(&k.index(1), sh[1])?,
        );
        // A shift moves the film within the lens's image circle: ten
        // times the sensor's larger side is far past any real lens.
        let limit = 10.0 * sensor.width_mm.max(sensor.film_height_mm);
        if let Some(i) = (0..2).find(|&i| mm[i].abs() > limit) {
            return Err(self.err(
                &k.index(i),
                format!(
                    "must be within ±{limit} mm (ten times the sensor's larger side; got {})",
                    show(mm[i] as f64)
                ),
            ));
        }
        // Image-plane units: the film height (mm) spans 2·tan(fov/2).
        Ok(mm * (2.0 * (0.5 * sensor.fov_y()).tan() / sensor.film_height_mm))
    }

    /// A key of another lens model given to `model` is an error: "only
    /// applies to" the first model (in [`LensModel::ALL`] order) whose
    /// `KEYS` hold it, except where `model` explains itself
    /// ([`LensModel::rejection_note`], checked last).
    /// Keys in `ignored` (stale keys of a model a flag switched away from)
    /// are skipped.
    fn reject_foreign_lens_keys(&self, lp: &KeyPath, model: LensModel, ignored: &[&str]) -> R<()> {
        let mut noted = None;
        for (i, owner) in LensModel::ALL.into_iter().enumerate() {
            for &k in owner.keys() {
                let earlier = LensModel::ALL[..i].iter().any(|m| m.keys().contains(&k));
                if earlier
                    || model.keys().contains(&k)
                    || ignored.contains(&k)
                    || !self.lens_key_given(lp, k)
                {
                    continue;
                }
                match model.rejection_note(k) {
                    Some(note) => {
                        noted.get_or_insert((k, note));
                    }
                    None => return Err(self.err(&lp.key(k), owner.only_applies(model))),
                }
            }
        }
        match noted {
            Some((k, note)) => Err(self.err(&lp.key(k), note)),
            None => Ok(()),
        }
    }

    /// The image-plane model takes its n grid points from the sampler's
    /// lens dimensions: `jitter = true` is the stratified pattern (one
    /// jittered point per cell of the k×l grid), `jitter = false` the
    /// uniform one (cell centres). A `[render] sampler` (or `--sampler`)
    /// that disagrees is an error, never silently replaced.
    ///
    /// Where a flag chose the lens (`--lens-model`, `--jitter`) and the
    /// file the sampler, the file's sampler is ignored with a note; where
    /// `--sampler stratified|uniform` meets the file's lens, the sampler
    /// sets `jitter` (true or false).
    pub(super) fn image_plane_sampler(
        &self,
        d: &SceneDescription,
        camera: &mut CameraPlan,
        s: &mut Settings,
    ) -> R<()> {
        let LensPlan::ImagePlane(ip) = &mut camera.lens else {
            return Ok(());
        };
        let lp = KeyPath::root().key("camera").key("lens");
        let sampler_key = KeyPath::root().key("render").key("sampler");
        let jitter = ip.jitter();
        let wanted = ImagePlaneLens::grid_sampler(jitter);
        let lens_flag = camera.lens_switched || self.given_by_flag(&lp.key("jitter"));
        let sampler_flag = self.flag_of(&sampler_key);
        if d.render.sampler.is_some() && s.sampler != wanted {
            match (sampler_flag, lens_flag, s.sampler) {
                (None, true, _) => {
                    self.note(format!(
                        "ignoring the scene's render.sampler = \"{}\": the image-plane lens with jitter = {jitter} takes sampler \"{}\"",
                        s.sampler.name(),
                        wanted.name()
                    ));
                    s.sampler = wanted;
                    return Ok(());
                }
                (Some(flag), false, SamplerKind::Stratified | SamplerKind::Uniform) => {
                    let on = s.sampler == SamplerKind::Stratified;
                    if self.lens_key_given(&lp, "jitter") {
                        self.note(format!(
                            "{flag} {}: jitter = {on} instead of the scene's jitter = {jitter}",
                            s.sampler.name()
                        ));
                    }
                    ip.set_jitter(on);
                    return Ok(());
                }
                (
                    Some(flag),
                    false,
                    SamplerKind::Independent | SamplerKind::Sobol | SamplerKind::ZSobol,
                ) => {
                    // The lens takes any pattern of lens samples: the flag
                    // asks for this one instead of the grid.
                    self.note(format!(
                        "{flag} {}: the image-plane lens takes its lens samples from the {} sampler instead of its {} grid",
                        s.sampler.name(),
                        s.sampler.name(),
                        if jitter { "jittered" } else { "uniform" }
                    ));
                    return Ok(());
                }
                _ => {}
            }
            let jitter_src = if self.lens_key_given(&lp, "jitter") {
                ""
            } else {
                " (the default)"
            };
            let fix = match s.sampler {
                SamplerKind::Stratified => "set jitter = true",
                SamplerKind::Uniform => "set jitter = false",
                SamplerKind::Independent | SamplerKind::Sobol | SamplerKind::ZSobol => {
                    "use \"stratified\" (jitter = true) or \"uniform\" (jitter = false), the only patterns of the image-plane model"
                }
            };
            return Err(self.err(
                &sampler_key,
                format!(
                    "sampler \"{}\" conflicts with the image-plane lens: jitter = {jitter}{jitter_src} needs sampler \"{}\"; remove the sampler setting (the lens chooses it) or {fix}",
                    s.sampler.name(),
                    wanted.name(),
                ),
            ));
        }
        s.sampler = wanted;
        Ok(())
    }

    /// The sensor: `camera.fov` or `camera.lens.focal_length_mm` (not
    /// both; default fov 40°), sensor size (default 36×24 mm) and
    /// `units_per_meter` (default 1).
    pub(super) fn sensor(
        &self,
        path: &KeyPath,
        c: &scene_file::CameraDesc,
        s: &Settings,
    ) -> R<Sensor> {
        let lp = path.key("lens");
        let l = &c.lens;
        let sw = self.positive(
            &lp.key("sensor_width_mm"),
            l.sensor_width_mm.unwrap_or(FULL_FRAME_WIDTH_MM as f64),
        )?;
        let sh = self.positive(
            &lp.key("sensor_height_mm"),
            l.sensor_height_mm.unwrap_or(FULL_FRAME_HEIGHT_MM as f64),
        )?;
        let upm = self.positive(&lp.key("units_per_meter"), l.units_per_meter.unwrap_or(1.0))?;
        match (c.fov, l.focal_length_mm) {
            (Some(_), Some(_)) => Err(self.err(
                &lp.key("focal_length_mm"),
                "give either camera.fov or camera.lens.focal_length_mm, not both (the fov follows from the focal length and the sensor)",
            )),
            (_, Some(f)) => {
                let f = self.positive(&lp.key("focal_length_mm"), f)?;
                Ok(Sensor {
                    focal_length_mm: f,
                    width_mm: sw,
                    height_mm: sh,
                    film_height_mm: Sensor::fit_height_mm(sw, sh, s.width, s.height),
                    units_per_meter: upm,
                })
            }
            (fov, None) => {
                let given = fov.unwrap_or(40.0);
                let fov = self.finite(&path.key("fov"), given)?;
                if !(fov > 0.0 && fov < 180.0) {
                    return Err(self.err(
                        &path.key("fov"),
                        format!(
                            "must be strictly between 0 and 180 degrees (got {}{})",
                            show(given),
                            if given < 180.0 && fov >= 180.0 { ", which is 180 in single precision" } else { "" }
                        ),
                    ));
                }
                Ok(Sensor::from_fov(fov.to_radians(), sw, sh, s.width, s.height, upm))
            }
        }
    }

    /// The aperture image the lens asks for, loaded and checked
    /// ([`ImageAperture::new`]).
    pub(super) fn aperture_image(
        &self,
        plan: &CameraPlan,
        assets: &Assets,
    ) -> R<Option<ImageAperture>> {
        let Some(a) = plan.lens.aperture_image() else {
            return Ok(None);
        };
        ImageAperture::new(&assets.images[&a.file])
            .map(Some)
            .map_err(|e: ApertureImageError| self.err(&a.key, e.to_string()))
    }

    /// The camera without its lens model (a pinhole): for the shapes'
    /// depths and autofocus, which need only the frame and the film.
    pub(super) fn provisional_camera(plan: &CameraPlan) -> Camera {
        Camera::new(plan.frame, plan.film, plan.sensor, Lens::Pinhole(Pinhole))
    }

    /// The camera, built whole from its plan, the loaded aperture image
    /// and the primitives: autofocus runs on the provisional camera (the
    /// chief ray does not depend on the lens), then the lens is built with
    /// the focus distance it found.
    pub(super) fn build_camera(
        &self,
        plan: CameraPlan,
        image: Option<ImageAperture>,
        primitives: &Primitives,
        shapes: &[ShapeInfo],
        depths: &[(f32, f32)],
    ) -> R<Camera> {
        let mut plan = plan;
        let provisional = Self::provisional_camera(&plan);
        if let LensPlan::Realistic(r) = &mut plan.lens {
            self.realistic_autofocus(&provisional, r, primitives, shapes, depths)?;
        }
        let focus = match plan.lens.autofocus() {
            Some((tilt_g, f)) => {
                let focus = self.autofocus(&provisional, tilt_g, f, primitives, shapes, depths)?;
                if let Some(d) = plan.lens.nearest_focus()
                    && focus <= d
                {
                    let key = match f {
                        FocusPlan::At(_, k) | FocusPlan::On(_, k) => k,
                    };
                    return Err(self.err(
                        key,
                        format!("focuses at depth {focus}, but the focal plane must lie beyond the image plane (image_plane_distance = {d})"),
                    ));
                }
                Some(focus)
            }
            None => None,
        };
        let lens = plan.lens.build(image, focus, &plan.film);
        Ok(Camera::new(plan.frame, plan.film, plan.sensor, lens))
    }

    /// The realistic lens's `focus_at` / `focus_on`: refocuses it (unit
    /// focusing) where the chief ray of the pixel, through the centre of
    /// the stop, meets the scene ([`RealisticPlan::focus_at`]), or at the
    /// named shapes' nearest depth from the front vertex (the camera's
    /// position, so the depths of the provisional camera are the lens's).
    fn realistic_autofocus(
        &self,
        camera: &Camera,
        lens: &mut RealisticPlan,
        primitives: &Primitives,
        shapes: &[ShapeInfo],
        depths: &[(f32, f32)],
    ) -> R<()> {
        let Some(focus) = lens.focus.take() else {
            return Ok(());
        };
        let key = match &focus {
            FocusPlan::At(_, k) | FocusPlan::On(_, k) => k.clone(),
        };
        match &focus {
            FocusPlan::At(px, _) => {
                let q = camera.film_to_plane(*px);
                lens.focus_at(&camera.frame, q, |ray| {
                    primitives.intersect(ray, f32::INFINITY).map(|h| h.p)
                })
                .map_err(|e| self.err(&key, format!("pixel [{}, {}]: {e}", px.x, px.y)))?;
            }
            FocusPlan::On(target, _) => {
                let d = self.focus_on_depth(target, &key, camera, shapes, depths)?;
                lens.refocus(d).map_err(|e| self.err(&key, e))?;
            }
        }
        Ok(())
    }

    /// The focus distance of `focus_on` ([`focus::focus_depth`]): the
    /// named shapes' nearest view depth, or their origin's as `camera`
    /// sees it.
    fn focus_on_depth(
        &self,
        target: &focus::FocusTarget,
        key: &KeyPath,
        camera: &Camera,
        shapes: &[ShapeInfo],
        depths: &[(f32, f32)],
    ) -> R<f32> {
        focus::focus_depth(shapes, depths, &|p| camera.depth(p), target)
            .map_err(|m| self.err(key, m))
    }

    /// Resolves `focus_at` / `focus_on` against the built primitives: the
    /// focus distance.
    fn autofocus(
        &self,
        camera: &Camera,
        tilt_g: Vec2,
        focus: &FocusPlan,
        primitives: &Primitives,
        shapes: &[ShapeInfo],
        depths: &[(f32, f32)],
    ) -> R<f32> {
        match focus {
            FocusPlan::At(px, key) => {
                let ray = camera.chief_ray(*px);
                let hit = primitives.intersect(&ray, f32::INFINITY).ok_or_else(|| {
                    self.err(key, format!("film position [{}, {}] sees nothing: the ray from the lens centre through it hits no surface", px.x, px.y))
                })?;
                crate::camera::thin::focus_through(tilt_g, &camera.frame, hit.p)
                    .map_err(|e| self.err(key, e.to_string()))
            }
            FocusPlan::On(target, key) => self.focus_on_depth(target, key, camera, shapes, depths),
        }
    }
}

/// The f-number a lens switch gives a thin lens (or the image-plane model's
/// equivalent) when the scene's lens has none of its own: a pinhole or a
/// realistic lens switched by `--lens-model thin|image-plane`.
const SWITCH_F_NUMBER: f32 = 8.0;

/// The lens model a scene renders with and the `[camera.lens]` it reads
/// ([`Build::lens_switch`]).
struct LensSwitch {
    model: LensModel,
    lens: scene_file::LensDesc,
    /// The file's keys the switch ignores.
    ignored: Vec<&'static str>,
    /// The flag that switched the model, if one did.
    by: Option<&'static str>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Lens;
    use crate::scene::build::*;

    /// A thin-lens scene: a unit sphere 'ball' at depth 4 in front of a
    /// wall at depth 10, 160×90.
    const THIN: &str = "[film]\nwidth = 160\nheight = 90\n[camera]\nposition = [0, 0, 0]\nlook_at = [0, 0, -1]\nfov = 40\n[camera.lens]\nmodel = \"thin\"\naperture_radius = 0.1\nfocus_distance = 5\naperture = { blades = 6 }\n[materials.m]\ntype = \"diffuse\"\n[[shapes]]\ntype = \"sphere\"\nname = \"ball\"\ncenter = [0, 0, -5]\nradius = 1\nmaterial = \"m\"\n[[shapes]]\ntype = \"quad\"\ncorner = [-50, -50, -10]\nedge_u = [100, 0, 0]\nedge_v = [0, 100, 0]\nmaterial = \"m\"\n[[lights]]\ntype = \"environment\"\nradiance = 1\n";

    fn load(text: &str, o: &Overrides) -> LoadedScene {
        load_scene_str(text, Path::new("s.toml"), Path::new("."), o)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    fn model(m: &str) -> Overrides {
        Overrides {
            lens_model: Some(m.into()),
            ..Default::default()
        }
    }

    #[test]
    fn thin_to_image_plane_keeps_the_aperture_radius_and_focus() {
        let l = load(THIN, &model("image-plane"));
        let Lens::ImagePlane(ip) = l.scene.camera.lens() else {
            panic!("not converted")
        };
        let eq = ip.equivalent_thin_lens();
        // The equivalent square is inscribed in the thin lens's circle.
        assert!(
            (eq.aperture_radius() - 0.1).abs() < 1e-6,
            "{}",
            eq.aperture_radius()
        );
        assert_eq!(eq.focus_distance(), 5.0);
        assert_eq!(ip.image_plane_distance(), 1.0);
        assert_eq!(l.warnings.len(), 1, "{:?}", l.warnings);
        assert!(
            l.warnings[0].contains("ignoring the scene's [camera.lens] aperture_radius, aperture")
        );
        // And back: the same radius, a square aperture.
        let ip_text = THIN.replace(
            "model = \"thin\"\naperture_radius = 0.1\nfocus_distance = 5\naperture = { blades = 6 }",
            &format!("model = \"image-plane\"\nfocus_distance = 5\naperture_pixels = {}", ip.aperture_pixels()),
        );
        let back = load(&ip_text, &model("thin"));
        let Lens::Thin(t) = back.scene.camera.lens() else {
            panic!("not converted back")
        };
        assert!((t.aperture_radius() - 0.1).abs() < 1e-6);
        assert_eq!(t.aperture().describe(), "square");
        assert_eq!(t.focus_distance(), 5.0);
    }

    #[test]
    fn a_near_focus_brings_the_image_plane_closer() {
        let text = THIN.replace("focus_distance = 5", "focus_distance = 0.5");
        let l = load(&text, &model("image-plane"));
        let Lens::ImagePlane(ip) = l.scene.camera.lens() else {
            panic!("not converted")
        };
        assert_eq!(ip.image_plane_distance(), 0.25);
        assert!((ip.equivalent_thin_lens().aperture_radius() - 0.1).abs() < 1e-6);
    }

    #[test]
    fn the_image_plane_model_autofocuses() {
        let text = THIN.replace(
            "model = \"thin\"\naperture_radius = 0.1\nfocus_distance = 5\naperture = { blades = 6 }",
            "model = \"image-plane\"\naperture_pixels = 8\nfocus_on = \"ball\"",
        );
        let Lens::ImagePlane(ip) = load(&text, &Overrides::default())
            .scene
            .camera
            .lens()
            .clone()
        else {
            panic!("image-plane")
        };
        assert_eq!(ip.focus_distance(), 4.0);
        // Through the centre pixel: the sphere's front at depth 4 (f32).
        let at = text.replace("focus_on = \"ball\"", "focus_at = [\"50%\", \"50%\"]");
        let Lens::ImagePlane(ip) = load(&at, &Overrides::default()).scene.camera.lens().clone()
        else {
            panic!("image-plane")
        };
        assert!(
            (ip.focus_distance() - 4.0).abs() < 1e-4,
            "{}",
            ip.focus_distance()
        );
        // A focus nearer than the image plane is an error at its key.
        let near = text.replace(
            "aperture_pixels = 8",
            "aperture_pixels = 8\nimage_plane_distance = 4.5",
        );
        let e = load_scene_str(
            &near,
            Path::new("s.toml"),
            Path::new("."),
            &Overrides::default(),
        )
        .err()
        .unwrap();
        assert!(
            e.to_string().contains("key 'camera.lens.focus_on': focuses at depth 4, but the focal plane must lie beyond the image plane"),
            "{e}"
        );
    }

    #[test]
    fn every_model_key_can_be_cleared() {
        for m in LensModel::ALL {
            for k in m.keys() {
                assert!(scene_file::LensDesc::default().clear(k), "{k}");
            }
        }
        assert!(!scene_file::LensDesc::default().clear("fov"));
    }
}
