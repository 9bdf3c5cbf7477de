//! `[camera]` and `[camera.lens]`: frame, sensor, lens model, aperture,
//! autofocus.

use super::*;

impl Ctx {
    pub(super) fn camera(&self, d: &SceneDescription, s: &Settings) -> R<CameraPlan> {
        let path = KeyPath::root().key("camera");
        let default = Default::default();
        let c = d.camera.as_ref().unwrap_or(&default);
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
        let lp = path.key("lens");
        let l = &c.lens;
        let sensor = self.sensor(&path, c, s)?;
        let fov = sensor.fov_y().to_degrees();
        if !(MIN_FOV_DEG..180.0).contains(&fov) {
            return Err(if l.focal_length_mm.is_some() {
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
        let model = match &l.model {
            Some(m) => self.choice(&lp.key("model"), m, &["pinhole", "thin", "image-plane"])?,
            None if l.aperture_radius.is_some() || l.f_number.is_some() => "thin",
            None if l.aperture_pixels.is_some() => "image-plane",
            None => "pinhole",
        };
        if model != "image-plane" {
            self.reject_image_plane_keys(&lp, model)?;
        }
        let mut options = LensOptions::default();
        if let Some(sh) = l.shift_mm {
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
            options.shift = mm * (2.0 * (0.5 * sensor.fov_y()).tan() / sensor.film_height_mm);
        }
        let mut focus = None;
        let mut image = None;
        let lens = match model {
            "image-plane" => {
                for k in [
                    "f_number", "focus_at", "focus_on", "aspect", "cat_eye", "tilt_deg",
                ] {
                    if self.lens_key_given(&lp, k) {
                        return Err(self.err(&lp.key(k), "only applies to model = \"thin\""));
                    }
                }
                self.image_plane_lens(&lp, l, (look_at - position).length())?
            }
            "pinhole" => {
                for k in [
                    "aperture_radius",
                    "f_number",
                    "focus_distance",
                    "focus_at",
                    "focus_on",
                    "aperture",
                    "aspect",
                    "cat_eye",
                    "tilt_deg",
                ] {
                    if self.lens_key_given(&lp, k) {
                        return Err(self.err(&lp.key(k), "only applies to model = \"thin\""));
                    }
                }
                Lens::Pinhole
            }
            _ => {
                let aperture_radius = match (l.aperture_radius, l.f_number) {
                    (Some(_), Some(_)) => {
                        return Err(self.err(
                            &lp.key("f_number"),
                            "give either aperture_radius (world units) or f_number, not both",
                        ));
                    }
                    (Some(r), None) => self.non_negative(&lp.key("aperture_radius"), r)?,
                    (None, Some(n)) => {
                        let n = self.positive(&lp.key("f_number"), n)?;
                        let r = sensor.aperture_radius_for(n);
                        if !(r.is_finite() && r <= MAX_WORLD_COORD) {
                            return Err(self.err(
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
                        return Err(self.err(
                            &lp.key("aperture_radius"),
                            "missing (a thin lens needs aperture_radius or f_number)",
                        ));
                    }
                };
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
                    return Err(self.err(
                        &lp.key(k),
                        "give only one of focus_distance, focus_at and focus_on",
                    ));
                }
                let focus_distance = match l.focus_distance {
                    Some(f) => self.positive(&lp.key("focus_distance"), f)?,
                    // Default: focus on the look_at point (its depth).
                    None => (look_at - position).length(),
                };
                if let Some(p) = l.focus_at {
                    let k = lp.key("focus_at");
                    let (x, y) = (
                        self.finite(&k.index(0), p[0])?,
                        self.finite(&k.index(1), p[1])?,
                    );
                    if !(x >= 0.0 && x < s.width as f32 && y >= 0.0 && y < s.height as f32) {
                        return Err(self.err(
                            &k,
                            format!(
                                "pixel [{x}, {y}] is outside the {}×{} image",
                                s.width, s.height
                            ),
                        ));
                    }
                    focus = Some(FocusPlan::At(Vec2::new(x, y), k));
                }
                if let Some(name) = &l.focus_on {
                    focus = Some(FocusPlan::On(name.clone(), lp.key("focus_on")));
                }
                if let Some(a) = l.aspect {
                    options.aspect = self.positive(&lp.key("aspect"), a)?;
                    if !(0.05..=20.0).contains(&options.aspect) {
                        return Err(self.err(
                            &lp.key("aspect"),
                            format!("must be between 0.05 and 20 (got {a})"),
                        ));
                    }
                }
                if let Some(ce) = l.cat_eye {
                    options.cat_eye = self.non_negative(&lp.key("cat_eye"), ce)?;
                    if options.cat_eye > 2.0 {
                        return Err(self.err(
                            &lp.key("cat_eye"),
                            format!("must be between 0 and 2 (got {ce})"),
                        ));
                    }
                }
                if let Some(t) = l.tilt_deg {
                    let k = lp.key("tilt_deg");
                    for (i, &ti) in t.iter().enumerate() {
                        let v = self.finite(&k.index(i), ti)?;
                        if v.abs() >= 45.0 {
                            return Err(self.err(
                                &k.index(i),
                                format!("must be between -45 and 45 degrees (got {v})"),
                            ));
                        }
                    }
                    options.tilt =
                        Vec2::new(t[0] as f32, t[1] as f32) * (std::f32::consts::PI / 180.0);
                }
                let (aperture, img) = self.aperture(&lp.key("aperture"), l.aperture.as_ref())?;
                image = img;
                Lens::Thin {
                    aperture_radius,
                    focus_distance,
                    aperture,
                }
            }
        };
        let camera = Camera::new(frame, s.width, s.height, fov, lens).with_optics(sensor, options);
        Ok(CameraPlan {
            camera,
            focus,
            image,
        })
    }

    /// The image-plane keys belong to `model = "image-plane"` only.
    pub(super) fn reject_image_plane_keys(&self, lp: &KeyPath, model: &str) -> R<()> {
        for k in ["image_plane_distance", "aperture_pixels", "jitter"] {
            if self.lens_key_given(lp, k) {
                return Err(self.err(
                    &lp.key(k),
                    format!(
                        "only applies to model = \"image-plane\" (the lens model is \"{model}\")"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `model = "image-plane"` (docs/seed-model.md): `image_plane_distance`
    /// d > 0 (default 1), `focus_distance` f > d (default: the depth of
    /// `look_at`), `aperture_pixels` m ≥ 0 (required), `jitter` (default
    /// true).
    pub(super) fn image_plane_lens(
        &self,
        lp: &KeyPath,
        l: &scene_file::LensDesc,
        look_at_distance: f32,
    ) -> R<Lens> {
        for k in ["aperture_radius", "aperture"] {
            if self.lens_key_given(lp, k) {
                return Err(self.err(
                    &lp.key(k),
                    "does not apply to model = \"image-plane\" (its aperture is the square grid of aperture_pixels pixels on the image plane)",
                ));
            }
        }
        let d = self.positive(
            &lp.key("image_plane_distance"),
            l.image_plane_distance.unwrap_or(1.0),
        )?;
        let f = match l.focus_distance {
            Some(f) => self.positive(&lp.key("focus_distance"), f)?,
            None => look_at_distance,
        };
        if f <= d {
            return Err(if l.focus_distance.is_some() {
                self.err(
                    &lp.key("focus_distance"),
                    format!("the focal plane must lie beyond the image plane: focus_distance (f = {f}) must be greater than image_plane_distance (d = {d})"),
                )
            } else {
                self.err(
                    &lp.key("image_plane_distance"),
                    format!("the focal plane must lie beyond the image plane: without focus_distance it is at the depth of camera.look_at (f = {f}), which must be greater than image_plane_distance (d = {d}); set focus_distance or move look_at"),
                )
            });
        }
        let m = self.required(
            &lp.key("aperture_pixels"),
            &l.aperture_pixels,
            "model = \"image-plane\"",
        )?;
        let m = self.finite(&lp.key("aperture_pixels"), *m)?;
        if m < 0.0 {
            return Err(self.err(
                &lp.key("aperture_pixels"),
                format!("the grid side must not be negative (got {m} pixels)"),
            ));
        }
        if m > MAX_IMAGE_SIDE as f32 * 16.0 {
            return Err(self.err(
                &lp.key("aperture_pixels"),
                format!(
                    "the grid side must be at most {} pixels, 16 times the largest image side (got {})",
                    MAX_IMAGE_SIDE * 16,
                    show(m as f64)
                ),
            ));
        }
        Ok(Lens::image_plane(d, f, m, l.jitter.unwrap_or(true)))
    }

    /// The image-plane model takes its n grid points from the sampler's
    /// lens dimensions: `jitter = true` is the stratified pattern (one
    /// jittered point per cell of the k×l grid), `jitter = false` the
    /// uniform one (cell centres). A `[render] sampler` (or `--sampler`)
    /// that disagrees is an error, never silently replaced.
    pub(super) fn image_plane_sampler(
        &self,
        d: &SceneDescription,
        camera: &Camera,
        s: &mut Settings,
    ) -> R<()> {
        let Lens::ImagePlane { jitter, .. } = camera.lens else {
            return Ok(());
        };
        let wanted = if jitter {
            SamplerKind::Stratified
        } else {
            SamplerKind::Uniform
        };
        if d.render.sampler.is_some() && s.sampler != wanted {
            let lp = KeyPath::root().key("camera").key("lens");
            let jitter_src = if self.lens_key_given(&lp, "jitter") {
                ""
            } else {
                " (the default)"
            };
            let fix = match s.sampler {
                SamplerKind::Stratified => "set jitter = true",
                SamplerKind::Uniform => "set jitter = false",
                _ => {
                    "use \"stratified\" (jitter = true) or \"uniform\" (jitter = false), the only patterns of the image-plane model"
                }
            };
            return Err(self.err(
                &KeyPath::root().key("render").key("sampler"),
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

    pub(super) fn aperture(
        &self,
        path: &KeyPath,
        a: Option<&ApertureDesc>,
    ) -> R<(Aperture, Option<ApertureImagePlan>)> {
        Ok(match a {
            None => (Aperture::Circle, None),
            Some(ApertureDesc::Named(n)) => match self.choice(path, n, &["circle", "square"])? {
                "circle" => (Aperture::Circle, None),
                _ => (Aperture::Square, None),
            },
            Some(ApertureDesc::Polygon(p)) => {
                let keys = self.locator.keys(path);
                if let Some(img) = &p.image {
                    for k in ["blades", "rotation_deg", "roundness"] {
                        if keys.iter().any(|x| x == k) {
                            return Err(self.err(&path.key(k), "cannot be combined with image"));
                        }
                    }
                    let plan = ApertureImagePlan {
                        file: self.asset_path(img),
                        key: path.key("image"),
                        keep_exposure: p.keep_exposure.unwrap_or(false),
                    };
                    // The image is loaded with the other assets.
                    return Ok((Aperture::Circle, Some(plan)));
                }
                if keys.iter().any(|x| x == "keep_exposure") {
                    return Err(self.err(
                        &path.key("keep_exposure"),
                        "only applies to an image aperture",
                    ));
                }
                let blades = *self.required(
                    &path.key("blades"),
                    &p.blades,
                    "a polygonal aperture (or give image)",
                )?;
                if !(3..=16).contains(&blades) {
                    return Err(self.err(
                        &path.key("blades"),
                        format!("must be between 3 and 16 (got {blades})"),
                    ));
                }
                let rot = self
                    .finite(&path.key("rotation_deg"), p.rotation_deg)?
                    .to_radians();
                let k = self.finite(&path.key("roundness"), p.roundness.unwrap_or(0.0))?;
                if !(0.0..=1.0).contains(&k) {
                    return Err(self.err(
                        &path.key("roundness"),
                        format!("must be between 0 and 1 (got {k})"),
                    ));
                }
                let ap = if k == 0.0 {
                    Aperture::Polygon {
                        blades: blades as u32,
                        rotation: rot,
                    }
                } else {
                    Aperture::Rounded {
                        blades: blades as u32,
                        rotation: rot,
                        roundness: k,
                    }
                };
                (ap, None)
            }
        })
    }

    /// Resolves `focus_at` / `focus_on` against the built primitives.
    pub(super) fn autofocus(
        &self,
        camera: &mut Camera,
        focus: &FocusPlan,
        primitives: &Primitives,
        shapes: &[ShapeInfo],
        depths: &[(f32, f32)],
    ) -> R<()> {
        match focus {
            FocusPlan::At(px, key) => {
                let ray = camera.chief_ray(*px + Vec2::splat(0.5));
                let hit = primitives.intersect(&ray, f32::INFINITY).ok_or_else(|| {
                    self.err(key, format!("pixel [{}, {}] sees nothing: the ray from the lens centre through it hits no surface", px.x, px.y))
                })?;
                camera.focus_through(hit.p).map_err(|e| self.err(key, e))?;
            }
            FocusPlan::On(name, key) => {
                let ids: Vec<usize> = shapes
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.name.as_deref() == Some(name.as_str()))
                    .map(|(i, _)| i)
                    .collect();
                if ids.is_empty() {
                    let names: Vec<String> = shapes.iter().filter_map(|s| s.name.clone()).collect();
                    return Err(self.err(
                        key,
                        format!(
                            "no shape is named '{name}' (named shapes: {})",
                            list(names.iter())
                        ),
                    ));
                }
                let near = ids
                    .iter()
                    .map(|&i| depths[i].0)
                    .fold(f32::INFINITY, f32::min);
                if near.is_nan() || near <= 0.0 {
                    return Err(self.err(key, format!("shape '{name}' reaches behind the lens (nearest depth {near}); cannot focus on it")));
                }
                if let Lens::Thin { focus_distance, .. } = &mut camera.lens {
                    *focus_distance = near;
                }
            }
        }
        Ok(())
    }
}
