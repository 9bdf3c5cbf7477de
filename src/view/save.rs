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
use crate::scene::file::{self as scene_file, CameraDesc, SceneDescription};
use serde::Serialize;
use std::path::{Path, PathBuf};
use toml_edit::{DocumentMut, InlineTable, Item, TableLike, Value};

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
/// viewer's state) wherever they differ from the file's, key by key, in
/// `[film]`, `[render]` (but `threads`, which changes no pixel),
/// `[camera]` (`from_gltf` and `fov` too: a moved glTF camera is written
/// out as explicit keys) and `[camera.lens]` (a key removed where the
/// shown lens has none). The keys come from the description structs
/// themselves (serialized, `diff_into`), so a new key is written without
/// a change here. Comments, order and layout of the rest are kept, and a
/// replaced value keeps the comment after it.
pub fn edited_scene_text(original: &str, shown: &SceneDescription) -> Result<String, String> {
    let file = scene_file::parse(original).map_err(|e| e.message)?;
    let mut doc: DocumentMut = original.parse().map_err(|e| format!("{e}"))?;
    let root = doc.as_table_mut();
    diff_into(table(root, "film"), &file.film, &shown.film, &[])?;
    diff_into(
        table(root, "render"),
        &file.render,
        &shown.render,
        &["threads"],
    )?;
    let default_cam = CameraDesc::default();
    let ca = file.camera.as_ref().unwrap_or(&default_cam);
    let cb = shown.camera.as_ref().unwrap_or(&default_cam);
    let camera = table(root, "camera");
    diff_into(camera, ca, cb, &["lens"])?;
    diff_into(table(camera, "lens"), &ca.lens, &cb.lens, &[])?;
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

/// The table `key` of `parent`, created (as a `[header]` table) if absent.
fn table<'a>(parent: &'a mut dyn TableLike, key: &str) -> &'a mut dyn TableLike {
    let item = parent.entry(key).or_insert_with(toml_edit::table);
    if item.is_none() {
        *item = toml_edit::table();
    }
    item.as_table_like_mut()
        .expect("a scene's table keys hold tables (the file parsed)")
}

/// The keys of a description (its fields that hold a value), in
/// declaration order, as TOML values.
fn keys_of<T: Serialize>(desc: &T) -> Result<InlineTable, String> {
    match desc.serialize(toml_edit::ser::ValueSerializer::new()) {
        Ok(Value::InlineTable(t)) => Ok(t),
        Ok(other) => Err(format!("a description serialized to {other}, not a table")),
        Err(e) => Err(e.to_string()),
    }
}

/// Writes into `t` each key of `new` whose value differs from the file's
/// `old` (removed where `new` has none), but the keys of `skip`; a
/// replaced value keeps its decor (the comment after it).
fn diff_into<T: Serialize>(
    t: &mut dyn TableLike,
    old: &T,
    new: &T,
    skip: &[&str],
) -> Result<(), String> {
    let (old, new) = (keys_of(old)?, keys_of(new)?);
    let shown = |v: Option<&Value>| v.map(|v| v.to_string());
    let removed = old.iter().map(|(k, _)| k).filter(|k| !new.contains_key(k));
    let keys: Vec<String> = new
        .iter()
        .map(|(k, _)| k)
        .chain(removed)
        .filter(|k| !skip.contains(k))
        .map(str::to_string)
        .collect();
    for k in keys {
        let value = new.get(&k);
        if shown(old.get(&k)) == shown(value) {
            continue;
        }
        match value {
            None => {
                t.remove(&k);
            }
            Some(v) => {
                let mut value = v.clone();
                value.decor_mut().clear();
                match t.get_mut(&k) {
                    Some(Item::Value(old)) => {
                        *value.decor_mut() = old.decor().clone();
                        *old = value;
                    }
                    _ => {
                        t.insert(&k, Item::Value(value));
                    }
                }
            }
        }
    }
    Ok(())
}
