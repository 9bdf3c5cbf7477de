//! `[film]` and `[render]`: image size, filter, AOVs, exposure and tone
//! curve, sample counts, sampler, adaptive sampling.

use super::{
    Adaptive, AdaptiveDesc, Aov, Build, Filter, KeyPath, Kind, LensLightMode, MAX_DEPTH,
    MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE, MAX_SPP, Origin, R, SamplerKind, SceneDescription, Settings,
    did_you_mean,
};
use crate::denoise::Quality;
use crate::io::image::tonemap::{Tonemap, View};
use crate::scene::file::{DenoiseDesc, LensLightDesc};

/// Largest `[film] exposure_ev` magnitude, stops.
const MAX_EXPOSURE_EV: f32 = 40.0;

/// `[film] filter`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FilterKind {
    Box,
    Gaussian,
}

impl Kind for FilterKind {
    const NAMES: &'static [&'static str] = &["box", "gaussian"];

    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "box" => Self::Box,
            "gaussian" => Self::Gaussian,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            Self::Box => "box",
            Self::Gaussian => "gaussian",
        }
    }
}

impl Kind for Tonemap {
    const NAMES: &'static [&'static str] = Tonemap::NAMES;

    fn from_name(name: &str) -> Option<Self> {
        Tonemap::from_name(name)
    }

    fn name(self) -> &'static str {
        Tonemap::name(self)
    }
}

impl Build {
    /// `[film]` and `[render]`, checked in the order errors are reported.
    pub(super) fn settings(&self, d: &SceneDescription) -> R<Settings> {
        let render = KeyPath::root().key("render");
        let mut s = Settings::default();
        (s.width, s.height) = self.image_size(d, (s.width, s.height))?;
        s.filter = self.filter(d)?;
        s.view = self.view(d)?;
        self.counts(d, &mut s)?;
        if let Some(name) = &d.render.sampler {
            s.sampler = SamplerKind::from_name(name).ok_or_else(|| {
                self.err(
                    &render.key("sampler"),
                    format!(
                        "unknown sampler '{name}'{} (expected one of: {})",
                        did_you_mean(name, SamplerKind::NAMES.iter().copied()),
                        SamplerKind::NAMES.join(", ")
                    ),
                )
            })?;
        }
        s.aovs = self.aovs(
            &KeyPath::root().key("film").key("aovs"),
            d.film.aovs.as_deref(),
        )?;
        if let Some(v) = &d.render.lens_light_sampling {
            s.lens_light_sampling = match v {
                LensLightDesc::Bool(true) => LensLightMode::On,
                LensLightDesc::Bool(false) => LensLightMode::Off,
                LensLightDesc::Name(name) if name == "auto" => LensLightMode::Auto,
                LensLightDesc::Name(name) => {
                    return Err(self.err(
                        &render.key("lens_light_sampling"),
                        format!(
                            "unknown value '{name}'{} (expected true, false or \"auto\")",
                            did_you_mean(name, ["auto", "true", "false"].into_iter())
                        ),
                    ));
                }
            };
        }
        s.denoise = self.denoise(&render.key("denoise"), d.render.denoise.as_ref())?;
        if s.denoise.is_some() {
            // The guides the denoiser needs, added where not asked for.
            for a in [Aov::Albedo, Aov::Normal] {
                if !s.aovs.contains(&a) {
                    s.aovs.push(a);
                }
            }
        }
        (s.clamp_indirect, s.filter_glossy) = self.fireflies(d)?;
        if let Some(a) = &d.render.adaptive {
            let (spp_key, adaptive_key) = (render.key("spp"), render.key("adaptive"));
            let (spp_flag, adaptive_flag) = (
                self.given_by_flag(&spp_key),
                self.given_by_flag(&adaptive_key),
            );
            if spp_flag && !adaptive_flag {
                // `--spp N` means N samples in every pixel.
                self.note(format!(
                    "--spp {} replaces the scene's adaptive sampling (render.adaptive is ignored)",
                    s.spp
                ));
                return Ok(s);
            }
            let adaptive = self.adaptive(&adaptive_key, a)?;
            if let Some(spp) = d.render.spp {
                if adaptive_flag && !spp_flag {
                    self.note(format!(
                        "--adaptive replaces the scene's render.spp = {spp} (each pixel takes between {} and {} samples)",
                        adaptive.min_spp, adaptive.max_spp
                    ));
                } else {
                    return Err(self.err(
                        &spp_key,
                        "has no effect with render.adaptive (each pixel takes between adaptive.min_spp and adaptive.max_spp samples)",
                    ));
                }
            }
            s.spp = adaptive.max_spp;
            s.adaptive = Some(adaptive);
        }
        Ok(s)
    }

    /// `[render] denoise`: `true` is quality "high", `false` none.
    fn denoise(&self, key: &KeyPath, v: Option<&DenoiseDesc>) -> R<Option<Quality>> {
        match v {
            None | Some(DenoiseDesc::Bool(false)) => Ok(None),
            Some(DenoiseDesc::Bool(true)) => Ok(Some(Quality::High)),
            Some(DenoiseDesc::Name(n)) => Quality::from_name(n).map(Some).ok_or_else(|| {
                self.err(
                    key,
                    format!(
                        "unknown value '{n}'{} (expected true, false, or a quality: {})",
                        did_you_mean(n, Quality::NAMES.iter().copied()),
                        Quality::NAMES.join(", ")
                    ),
                )
            }),
        }
    }

    /// `[film] width, height`: each 1 to [`MAX_IMAGE_SIDE`], together at
    /// most [`MAX_IMAGE_PIXELS`]; `default` when absent. A `--width` (or
    /// `--height`) flag alone keeps the scene's aspect ratio: the other
    /// side is `round(given · other/this)` of the scene's own size, at
    /// least 1.
    fn image_size(&self, d: &SceneDescription, default: (u32, u32)) -> R<(u32, u32)> {
        let film = KeyPath::root().key("film");
        let side = |key: &str, v: Option<i64>, default: u32| -> R<u32> {
            match v {
                None => Ok(default),
                Some(v) if (1..=MAX_IMAGE_SIDE).contains(&v) => Ok(v as u32),
                Some(v) => Err(self.err(
                    &film.key(key),
                    format!("must be between 1 and {MAX_IMAGE_SIDE} pixels (got {v})"),
                )),
            }
        };
        let mut width = side("width", d.film.width, default.0)?;
        let mut height = side("height", d.film.height, default.1)?;
        let (ws, hs) = self.scene_size(default);
        let follow = |given: u32, this: u32, other: u32, key: &str, flag: &str| -> R<u32> {
            let v = (given as f64 * other as f64 / this as f64).round().max(1.0);
            if v > MAX_IMAGE_SIDE as f64 {
                let flag_key = if key == "height" { "width" } else { "height" };
                return Err(self.err(
                    &film.key(flag_key),
                    format!(
                        "{flag} {given} keeps the scene's aspect ratio ({ws}×{hs}), which gives a {key} of {v} pixels, more than {MAX_IMAGE_SIDE}; give --width and --height both"
                    ),
                ));
            }
            Ok(v as u32)
        };
        match (
            self.given_by_flag(&film.key("width")),
            self.given_by_flag(&film.key("height")),
        ) {
            (true, false) => height = follow(width, ws, hs, "height", "--width")?,
            (false, true) => width = follow(height, hs, ws, "width", "--height")?,
            (true, true) | (false, false) => {}
        }
        if width as i64 * height as i64 > MAX_IMAGE_PIXELS {
            return Err(self.err(
                &film.key("width"),
                format!(
                    "image of {width}×{height} pixels is larger than the limit of {MAX_IMAGE_PIXELS} pixels"
                ),
            ));
        }
        Ok((width, height))
    }

    /// `[film] filter` (default box) and, for the gaussian,
    /// `filter_sigma` (default 0.5 pixels) and `filter_radius` (default
    /// 3·sigma).
    ///
    /// `--filter` switches the filter: the file's gaussian keys are then
    /// ignored with a note; `--filter-sigma` / `--filter-radius` imply
    /// `gaussian`. The file's own `filter = "box"` with a gaussian key is
    /// an error.
    fn filter(&self, d: &SceneDescription) -> R<Filter> {
        let film = KeyPath::root().key("film");
        let gaussian_keys = ["filter_sigma", "filter_radius"];
        let kind_flag = self.flag_of(&film.key("filter"));
        let implied = gaussian_keys
            .iter()
            .find_map(|k| self.flag_of(&film.key(k)));
        let mut kind = match d.film.filter.as_deref() {
            Some(name) => self.kind(&film.key("filter"), name)?,
            None => FilterKind::Box,
        };
        if let (None, Some(flag), FilterKind::Box) = (kind_flag, implied, kind) {
            if d.film.filter.is_some() {
                self.note(format!(
                    "{flag} implies filter = \"gaussian\" (the scene's filter = \"box\" is ignored)"
                ));
            }
            kind = FilterKind::Gaussian;
        }
        Ok(match kind {
            FilterKind::Box => {
                let mut ignored = Vec::new();
                for k in gaussian_keys {
                    let key = film.key(k);
                    if self.given_by_flag(&key) || (self.in_file(&key) && kind_flag.is_none()) {
                        return Err(self.err(&key, "only applies to filter = \"gaussian\""));
                    }
                    if self.in_file(&key) {
                        ignored.push(k);
                    }
                }
                if let (Some(flag), false) = (kind_flag, ignored.is_empty()) {
                    self.note(format!(
                        "{flag} box: ignoring the scene's {} (gaussian filter only)",
                        ignored.join(", ")
                    ));
                }
                Filter::Box
            }
            FilterKind::Gaussian => {
                let sigma = self.positive(
                    &film.key("filter_sigma"),
                    d.film.filter_sigma.unwrap_or(0.5),
                )?;
                let radius = self.positive(
                    &film.key("filter_radius"),
                    d.film.filter_radius.unwrap_or(3.0 * sigma as f64),
                )?;
                Filter::gaussian(sigma, radius)
            }
        })
    }

    /// `[film] exposure_ev` (stops, within ±[`MAX_EXPOSURE_EV`], default 0)
    /// and `tonemap` (default [`Tonemap::DEFAULT`]).
    fn view(&self, d: &SceneDescription) -> R<View> {
        let film = KeyPath::root().key("film");
        let mut v = View::default();
        if let Some(ev) = d.film.exposure_ev {
            let path = film.key("exposure_ev");
            v.exposure_ev = self.finite(&path, ev)?;
            if v.exposure_ev.abs() > MAX_EXPOSURE_EV {
                return Err(self.err(
                    &path,
                    format!(
                        "must be between -{MAX_EXPOSURE_EV} and {MAX_EXPOSURE_EV} stops (got {ev})"
                    ),
                ));
            }
        }
        if let Some(name) = &d.film.tonemap {
            v.tonemap = self.kind(&film.key("tonemap"), name)?;
        }
        Ok(v)
    }

    /// `[render] spp`, `max_depth`, `seed`, `threads`, each within its
    /// range.
    fn counts(&self, d: &SceneDescription, s: &mut Settings) -> R<()> {
        let render = KeyPath::root().key("render");
        if let Some(spp) = d.render.spp {
            if !(1..=MAX_SPP).contains(&spp) {
                return Err(self.err(
                    &render.key("spp"),
                    format!("must be between 1 and {MAX_SPP} (got {spp})"),
                ));
            }
            s.spp = spp as u32;
        }
        if let Some(m) = d.render.max_depth {
            if !(-1..=MAX_DEPTH as i64).contains(&m) || m == 0 {
                return Err(self.err(
                    &render.key("max_depth"),
                    format!("must be -1 (unlimited) or between 1 and {MAX_DEPTH} (got {m})"),
                ));
            }
            s.max_depth = m as i32;
        }
        if let Some(seed) = d.render.seed {
            if seed < 0 {
                return Err(self.err(
                    &render.key("seed"),
                    format!("must not be negative (got {seed})"),
                ));
            }
            s.seed = seed as u64;
        }
        if let Some(t) = d.render.threads {
            if !(1..=1024).contains(&t) {
                return Err(self.err(
                    &render.key("threads"),
                    format!("must be between 1 and 1024 (got {t})"),
                ));
            }
            s.threads = Some(t as usize);
        }
        Ok(())
    }

    /// `[render] clamp_indirect` (finite, > 0) and `filter_glossy`
    /// (finite, in [0, 1]); each `None` when absent (off).
    fn fireflies(&self, d: &SceneDescription) -> R<(Option<f32>, Option<f32>)> {
        let render = KeyPath::root().key("render");
        let clamp = d
            .render
            .clamp_indirect
            .map(|x| self.positive(&render.key("clamp_indirect"), x))
            .transpose()?;
        let filter = match d.render.filter_glossy {
            None => None,
            Some(r) => {
                let path = render.key("filter_glossy");
                let v = self.finite(&path, r)?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(self.err(
                        &path,
                        format!("must be a roughness between 0 and 1 (got {r})"),
                    ));
                }
                Some(v)
            }
        };
        Ok((clamp, filter))
    }

    /// `[film] aovs`: known names, no repeats.
    pub(super) fn aovs(&self, path: &KeyPath, names: Option<&[String]>) -> R<Vec<Aov>> {
        // A list given by --aov has no position in the file.
        let from_cli = matches!(self.origin(path), Origin::Flag(_));
        let mut out = Vec::new();
        for (i, name) in names.unwrap_or_default().iter().enumerate() {
            let item = if from_cli {
                path.clone()
            } else {
                path.index(i)
            };
            let a = Aov::from_name(name).ok_or_else(|| {
                self.err(
                    &item,
                    format!(
                        "unknown AOV '{name}'{} (expected one of: {})",
                        did_you_mean(name, Aov::NAMES.iter().copied()),
                        Aov::NAMES.join(", ")
                    ),
                )
            })?;
            if out.contains(&a) {
                return Err(self.err(&item, format!("AOV '{name}' is listed twice")));
            }
            out.push(a);
        }
        Ok(out)
    }

    /// `[render] adaptive = { min_spp, max_spp, threshold, confidence }`.
    pub(super) fn adaptive(&self, path: &KeyPath, a: &AdaptiveDesc) -> R<Adaptive> {
        let d = Adaptive::default();
        let min_spp = a.min_spp.unwrap_or(d.min_spp as i64);
        if !(2..=MAX_SPP).contains(&min_spp) {
            return Err(self.err(
                &path.key("min_spp"),
                format!("must be between 2 and {MAX_SPP} (got {min_spp})"),
            ));
        }
        let max_spp = a.max_spp.unwrap_or((d.max_spp as i64).max(min_spp));
        if !(min_spp..=MAX_SPP).contains(&max_spp) {
            return Err(self.err(
                &path.key("max_spp"),
                format!("must be between min_spp ({min_spp}) and {MAX_SPP} (got {max_spp})"),
            ));
        }
        let threshold = self.positive(
            &path.key("threshold"),
            a.threshold.unwrap_or(d.threshold as f64),
        )?;
        let confidence = self.finite(
            &path.key("confidence"),
            a.confidence.unwrap_or(d.confidence as f64),
        )?;
        if !(confidence > 0.0 && confidence < 1.0) {
            return Err(self.err(
                &path.key("confidence"),
                format!("must be strictly between 0 and 1 (got {confidence})"),
            ));
        }
        Ok(Adaptive {
            min_spp: min_spp as u32,
            max_spp: max_spp as u32,
            threshold,
            confidence,
        })
    }
}
