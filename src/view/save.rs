//! `P` and `W`: the shown image saved to a file whose name says the
//! settings and spp ([`save_name`], [`save_image`]), and the shown camera
//! and lens written back into a copy of the scene file, `NAME.view.toml`
//! ([`write_scene`]): the original's text with only the keys the viewer or
//! the command line changed replaced (toml_edit keeps its comments and
//! layout), so that `dofray render NAME.view.toml` renders what was seen.

use super::denoise::{Denoised, layered};
use super::schedule::{Frame, VIEW_AOVS};
use super::state::ViewState;
use crate::camera::LensModel;
use crate::io::ImageError;
use crate::io::atomic::write_atomic;
use crate::io::image::{self as image_io, OutputImage, RgbImage};
use crate::render::output::{output_files, render_metadata};
use crate::scene::file::{
    self as scene_file, AdaptiveDesc, ApertureDesc, DenoiseDesc, FocusCoord, FocusOnDesc, LensDesc,
    LensLightDesc, SceneDescription,
};
use std::path::{Path, PathBuf};
use toml_edit::{Array, DocumentMut, InlineTable, Item, TableLike, Value};

/// The file name of a saved image, e.g.
/// `demo-thin-f2.8-focus6.00-sobol-64spp.png`: scene name, lens model,
/// f-number (lens models with an aperture), focus distance (world units),
/// sampler and samples per pixel.
pub fn save_name(name: &str, state: &ViewState, f_number: f64, spp: u32, ext: &str) -> String {
    let lens = match state.model {
        LensModel::Pinhole => "pinhole".to_string(),
        LensModel::Thin | LensModel::ImagePlane | LensModel::Realistic => format!(
            "{}-f{:.1}-focus{:.2}",
            state.model.name(),
            f_number,
            state.focus_distance
        ),
    };
    format!(
        "{name}-{lens}-{}-{spp}spp.{ext}",
        state.effective_sampler().name()
    )
}

/// Writes `frame` (a full-resolution pass) to `path`, atomically, with the
/// same metadata and AOV policy as `dofray render`: a PNG gets its AOV
/// layers (depth, CoC, …) in the sidecar `NAME.aovs.exr`, an EXR holds
/// them. With `denoised` (the pass denoised, `D`) the beauty is the
/// denoised one and the noisy beauty the layer `noisy`, beside the
/// `albedo` and `normal` guides, as `dofray render --denoise` writes
/// ([`layered`]); without, the guides the passes carry for `D` are left
/// out unless the scene asks for them. Returns the files written.
pub fn save_image(
    frame: &Frame,
    denoised: Option<&Denoised>,
    path: &Path,
) -> Result<Vec<PathBuf>, ImageError> {
    let mut image = frame.image.clone();
    let mut settings = (*frame.settings).clone();
    if denoised.is_none() {
        let own = &frame.scene.settings.aovs;
        let keep = |a: &crate::render::aov::Aov| VIEW_AOVS.contains(a) || own.contains(a);
        image
            .layers
            .retain(|l| crate::render::aov::Aov::from_name(&l.name).is_none_or(|a| keep(&a)));
        settings.aovs.retain(keep);
    }
    let metadata = render_metadata(&frame.scene.scene.camera, &settings, &image);
    let mut out = OutputImage {
        rgb: RgbImage {
            width: image.width,
            height: image.height,
            pixels: image.pixels,
        },
        layers: image.layers,
        metadata,
    };
    if let Some(d) = denoised {
        out = layered(out, d);
    }
    let files = output_files(path, out, frame.settings.view);
    image_io::write_outputs(&files)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// Where `W` writes: `NAME.view.toml` beside the scene file (so its
/// relative asset paths still resolve), or `dofray-demo.view.toml` in the
/// current folder for the demo.
pub fn view_scene_path(scene: Option<&Path>, name: &str) -> PathBuf {
    let file = format!("{name}.view.toml");
    match scene.and_then(Path::parent) {
        Some(dir) => dir.join(file),
        None => PathBuf::from(file),
    }
}

/// The text of `original` with the values of `shown` (the description the
/// viewer rendered: the file's, the command line's overrides and the
/// viewer's state) wherever they differ from the file's: film size,
/// samples, seed, sampler, lens light sampling, firefly controls,
/// denoising (`D`), AOVs, camera placement
/// (`from_gltf` and `fov` too: a moved glTF camera is written out as
/// explicit keys) and every `[camera.lens]` key (removed where the shown lens has none).
/// Comments, order and layout of the rest are kept, and a replaced value
/// keeps the comment after it.
pub fn edited_scene_text(original: &str, shown: &SceneDescription) -> Result<String, String> {
    let file = scene_file::parse(original).map_err(|e| e.message)?;
    let mut doc: DocumentMut = original.parse().map_err(|e| format!("{e}"))?;
    let f64v = |v: &f64| Value::from(*v);
    let i64v = |v: &i64| Value::from(*v);
    let boolv = |v: &bool| Value::from(*v);
    let strv = |v: &String| Value::from(v.as_str());
    let arr = |v: &[f64]| Value::Array(v.iter().copied().collect::<Array>());
    {
        let film = table(doc.as_table_mut(), "film");
        let (a, b) = (&file.film, &shown.film);
        set(film, "width", &a.width, &b.width, i64v);
        set(film, "height", &a.height, &b.height, i64v);
        set(film, "aovs", &a.aovs, &b.aovs, |v: &Vec<String>| {
            Value::Array(v.iter().map(String::as_str).collect())
        });
        set(film, "filter", &a.filter, &b.filter, strv);
        set(film, "filter_sigma", &a.filter_sigma, &b.filter_sigma, f64v);
        set(
            film,
            "filter_radius",
            &a.filter_radius,
            &b.filter_radius,
            f64v,
        );
        set(film, "exposure_ev", &a.exposure_ev, &b.exposure_ev, f64v);
        set(film, "tonemap", &a.tonemap, &b.tonemap, strv);
    }
    {
        let render = table(doc.as_table_mut(), "render");
        let (a, b) = (&file.render, &shown.render);
        set(render, "spp", &a.spp, &b.spp, i64v);
        set(render, "max_depth", &a.max_depth, &b.max_depth, i64v);
        set(
            render,
            "adaptive",
            &a.adaptive,
            &b.adaptive,
            |v: &AdaptiveDesc| {
                let mut t = InlineTable::new();
                let AdaptiveDesc {
                    min_spp,
                    max_spp,
                    threshold,
                    confidence,
                } = v;
                if let Some(x) = min_spp {
                    t.insert("min_spp", Value::from(*x));
                }
                if let Some(x) = max_spp {
                    t.insert("max_spp", Value::from(*x));
                }
                if let Some(x) = threshold {
                    t.insert("threshold", Value::from(*x));
                }
                if let Some(x) = confidence {
                    t.insert("confidence", Value::from(*x));
                }
                Value::InlineTable(t)
            },
        );
        set(render, "seed", &a.seed, &b.seed, i64v);
        let (ca, cb) = (&a.clamp_indirect, &b.clamp_indirect);
        set(render, "clamp_indirect", ca, cb, f64v);
        let (fa, fb) = (&a.filter_glossy, &b.filter_glossy);
        set(render, "filter_glossy", fa, fb, f64v);
        set(render, "sampler", &a.sampler, &b.sampler, strv);
        set(
            render,
            "denoise",
            &a.denoise,
            &b.denoise,
            |v: &DenoiseDesc| match v {
                DenoiseDesc::Bool(on) => Value::from(*on),
                DenoiseDesc::Name(name) => Value::from(name.as_str()),
            },
        );
        set(
            render,
            "lens_light_sampling",
            &a.lens_light_sampling,
            &b.lens_light_sampling,
            |v: &LensLightDesc| match v {
                LensLightDesc::Bool(on) => Value::from(*on),
                LensLightDesc::Name(name) => Value::from(name.as_str()),
            },
        );
    }
    let default_cam = Default::default();
    let ca = file.camera.as_ref().unwrap_or(&default_cam);
    let cb = shown.camera.as_ref().unwrap_or(&default_cam);
    let camera = table(doc.as_table_mut(), "camera");
    let arr3 = |v: &[f64; 3]| arr(v);
    set(camera, "position", &ca.position, &cb.position, arr3);
    set(camera, "look_at", &ca.look_at, &cb.look_at, arr3);
    set(camera, "up", &ca.up, &cb.up, arr3);
    set(camera, "fov", &ca.fov, &cb.fov, f64v);
    set(camera, "from_gltf", &ca.from_gltf, &cb.from_gltf, strv);
    let lens = table(camera, "lens");
    let LensDesc {
        model,
        aperture_radius,
        focus_distance,
        aperture,
        focal_length_mm,
        f_number,
        sensor_width_mm,
        sensor_height_mm,
        units_per_meter,
        aspect,
        cat_eye,
        focus_at,
        focus_on,
        tilt_deg,
        shift_mm,
        image_plane_distance,
        aperture_pixels,
        jitter,
        prescription,
        aperture_diameter_mm,
        dispersion,
        radiometry,
    } = &cb.lens;
    let a = &ca.lens;
    let arr2 = |v: &[f64; 2]| arr(v);
    set(lens, "model", &a.model, model, strv);
    set(
        lens,
        "aperture_radius",
        &a.aperture_radius,
        aperture_radius,
        f64v,
    );
    set(
        lens,
        "focus_distance",
        &a.focus_distance,
        focus_distance,
        f64v,
    );
    set(lens, "aperture", &a.aperture, aperture, aperture_value);
    set(
        lens,
        "focal_length_mm",
        &a.focal_length_mm,
        focal_length_mm,
        f64v,
    );
    set(lens, "f_number", &a.f_number, f_number, f64v);
    set(
        lens,
        "sensor_width_mm",
        &a.sensor_width_mm,
        sensor_width_mm,
        f64v,
    );
    set(
        lens,
        "sensor_height_mm",
        &a.sensor_height_mm,
        sensor_height_mm,
        f64v,
    );
    set(
        lens,
        "units_per_meter",
        &a.units_per_meter,
        units_per_meter,
        f64v,
    );
    set(lens, "aspect", &a.aspect, aspect, f64v);
    set(lens, "cat_eye", &a.cat_eye, cat_eye, f64v);
    set(
        lens,
        "focus_at",
        &a.focus_at,
        focus_at,
        |v: &[FocusCoord; 2]| {
            Value::Array(
                v.iter()
                    .map(|c| match *c {
                        FocusCoord::Pixel(p) => Value::from(p),
                        FocusCoord::Percent(p) => Value::from(format!("{p}%")),
                    })
                    .collect(),
            )
        },
    );
    set(lens, "focus_on", &a.focus_on, focus_on, focus_on_value);
    set(lens, "tilt_deg", &a.tilt_deg, tilt_deg, arr2);
    set(lens, "shift_mm", &a.shift_mm, shift_mm, arr2);
    set(
        lens,
        "image_plane_distance",
        &a.image_plane_distance,
        image_plane_distance,
        f64v,
    );
    set(
        lens,
        "aperture_pixels",
        &a.aperture_pixels,
        aperture_pixels,
        f64v,
    );
    set(lens, "jitter", &a.jitter, jitter, boolv);
    set(lens, "prescription", &a.prescription, prescription, strv);
    set(
        lens,
        "aperture_diameter_mm",
        &a.aperture_diameter_mm,
        aperture_diameter_mm,
        f64v,
    );
    set(lens, "dispersion", &a.dispersion, dispersion, boolv);
    set(lens, "radiometry", &a.radiometry, radiometry, strv);
    Ok(doc.to_string())
}

/// Writes a scene's `text` ([`super::source::Source::text_of`]) to
/// `path`, atomically.
pub fn write_scene(path: &Path, text: &str) -> Result<(), String> {
    write_atomic(path, |w| {
        use std::io::Write;
        w.write_all(text.as_bytes())
    })
    .map_err(|e| e.to_string())
}

fn focus_on_value(f: &FocusOnDesc) -> Value {
    match f {
        FocusOnDesc::Name(n) => Value::from(n.as_str()),
        FocusOnDesc::Target(t) => {
            let mut table = InlineTable::new();
            table.insert("name", Value::from(t.name.as_str()));
            if let Some(p) = &t.point {
                table.insert("point", Value::from(p.as_str()));
            }
            Value::InlineTable(table)
        }
    }
}

fn aperture_value(a: &ApertureDesc) -> Value {
    match a {
        ApertureDesc::Named(n) => Value::from(n.as_str()),
        ApertureDesc::Polygon(p) => {
            let mut t = InlineTable::new();
            if let Some(b) = p.blades {
                t.insert("blades", Value::from(b));
            }
            t.insert("rotation_deg", Value::from(p.rotation_deg));
            if let Some(r) = p.roundness {
                t.insert("roundness", Value::from(r));
            }
            if let Some(i) = &p.image {
                t.insert("image", Value::from(i.as_str()));
            }
            if let Some(k) = p.keep_exposure {
                t.insert("keep_exposure", Value::from(k));
            }
            Value::InlineTable(t)
        }
    }
}

/// The table `key` of `parent`, created (as a `[header]` table) if absent.
fn table<'a>(parent: &'a mut dyn TableLike, key: &str) -> &'a mut dyn TableLike {
    let item = parent.entry(key).or_insert_with(toml_edit::table);
    if item.is_none() {
        *item = toml_edit::table();
    }
    item.as_table_like_mut()
        .expect("a scene's table keys hold tables (the file parsed)")
}

/// Sets `key` of `t` to `new` where it differs from the file's `old`
/// (removed when `new` is `None`); a replaced value keeps its decor (the
/// comment after it).
fn set<T: PartialEq>(
    t: &mut dyn TableLike,
    key: &str,
    old: &Option<T>,
    new: &Option<T>,
    to: impl Fn(&T) -> Value,
) {
    if old == new {
        return;
    }
    match new {
        None => {
            t.remove(key);
        }
        Some(v) => {
            let mut value = to(v);
            match t.get_mut(key) {
                Some(Item::Value(old)) => {
                    let decor = old.decor().clone();
                    *value.decor_mut() = decor;
                    *old = value;
                }
                _ => {
                    t.insert(key, Item::Value(value));
                }
            }
        }
    }
}
