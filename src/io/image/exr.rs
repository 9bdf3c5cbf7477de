//! OpenEXR: read the beauty (any part, any sample type) or every layer
//! and metadata as written; write single-part scan-line files with layers
//! and metadata, header attributes in a deterministic order (see the
//! channel naming in the [`super`] docs).

use super::{Layer, OutputImage, RgbImage, check_size};
use crate::io::ImageError;
use crate::io::atomic::{PendingFile, write_pending};
use crate::io::error::{read_err, write_err};
use exr::meta::attribute::AttributeValue;
use exr::meta::header::LayerAttributes;
use glam::Vec3;
use std::io::{Cursor, Write};
use std::path::Path;

/// Whether `bytes` start with the OpenEXR magic number.
pub(super) fn has_magic(bytes: &[u8]) -> bool {
    const EXR_MAGIC: &[u8] = &[0x76, 0x2f, 0x31, 0x01];
    bytes.starts_with(EXR_MAGIC)
}

// ---------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------

/// One EXR part as read by the `exr` crate.
type ExrPart = exr::image::Layer<exr::image::AnyChannels<exr::image::FlatSamples>>;

/// Reads every part of an EXR file held in memory (after checking sizes).
fn read_exr_parts(bytes: &[u8]) -> Result<Vec<ExrPart>, String> {
    use exr::prelude::traits::*;

    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| e.to_string())?;
    if meta.headers.is_empty() {
        return Err("no image parts".to_string());
    }
    let mut decoded_bytes = 0u64;
    for header in &meta.headers {
        if header.deep {
            return Err("deep EXR data is not supported".to_string());
        }
        let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
        check_size(w, h)?;
        let pixel_bytes: u64 = header
            .channels
            .list
            .iter()
            .map(|c| c.sample_type.bytes_per_sample() as u64)
            .sum();
        decoded_bytes = decoded_bytes.saturating_add(w * h * pixel_bytes);
    }
    // No EXR compression expands data by anywhere near 4096:1, so a header
    // that promises more samples than that is corrupt; refuse it before the
    // decoder allocates the channels.
    if decoded_bytes > (bytes.len() as u64).saturating_mul(4096) + (256 << 20) {
        return Err(format!(
            "truncated or corrupt: {decoded_bytes} bytes of samples cannot fit in {} bytes",
            bytes.len()
        ));
    }
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| e.to_string())?;
    let parts: Vec<ExrPart> = image.layer_data.into_vec();
    for part in &parts {
        let (w, h) = (part.size.0, part.size.1);
        check_size(w as u64, h as u64)?;
        for channel in &part.channel_data.list {
            if channel.sample_data.len() != w * h {
                return Err(format!(
                    "channel '{}' is subsampled, which is not supported",
                    text_to_string(&channel.name)
                ));
            }
        }
    }
    Ok(parts)
}

/// EXR text (bytes, conventionally UTF-8) → `String` (Latin-1 fallback).
fn text_to_string(text: &exr::meta::attribute::Text) -> String {
    let bytes = text.as_slice();
    match std::str::from_utf8(bytes) {
        Ok(s) => s.to_string(),
        Err(_) => bytes.iter().map(|&b| char::from(b)).collect(),
    }
}

/// `String` → EXR text (UTF-8 bytes).
fn string_to_text(s: &str) -> exr::meta::attribute::Text {
    exr::meta::attribute::Text::from_slice_unchecked(s.as_bytes())
}

/// The samples of the channel called `name` in `part`, as `f32`.
fn exr_channel(part: &ExrPart, name: &str) -> Option<Vec<f32>> {
    part.channel_data
        .list
        .iter()
        .find(|c| c.name.as_slice() == name.as_bytes())
        .map(|c| c.sample_data.values_as_f32().collect())
}

/// RGB (or grey `Y`) of `part` for channel prefix `prefix` (`""` or
/// `"NAME."`), if it has those channels.
fn exr_rgb_with_prefix(part: &ExrPart, prefix: &str) -> Option<RgbImage> {
    let (w, h) = (part.size.0 as u32, part.size.1 as u32);
    let pixels: Vec<Vec3> = if let (Some(r), Some(g), Some(b)) = (
        exr_channel(part, &format!("{prefix}R")),
        exr_channel(part, &format!("{prefix}G")),
        exr_channel(part, &format!("{prefix}B")),
    ) {
        r.iter()
            .zip(&g)
            .zip(&b)
            .map(|((&r, &g), &b)| Vec3::new(r, g, b))
            .collect()
    } else {
        exr_channel(part, &format!("{prefix}Y"))?
            .into_iter()
            .map(Vec3::splat)
            .collect()
    };
    Some(RgbImage {
        width: w,
        height: h,
        pixels,
    })
}

/// Decodes the first RGB (or grey) layer of an EXR file (see
/// [`super::load_image`]).
pub(super) fn decode(bytes: &[u8]) -> Result<RgbImage, String> {
    let parts = read_exr_parts(bytes)?;
    for part in &parts {
        if let Some(image) = exr_rgb_with_prefix(part, "") {
            return Ok(image);
        }
        let mut prefixes: Vec<String> = Vec::new();
        for channel in &part.channel_data.list {
            let name = text_to_string(&channel.name);
            if let Some(dot) = name.rfind('.') {
                let prefix = name[..=dot].to_string();
                if !prefixes.contains(&prefix) {
                    prefixes.push(prefix);
                }
            }
        }
        for prefix in &prefixes {
            if let Some(image) = exr_rgb_with_prefix(part, prefix) {
                return Ok(image);
            }
        }
    }
    Err("no R, G, B or Y channels".to_string())
}

/// Reads back an EXR written by [`super::write_output`]: RGB, layers and metadata,
/// in the order they were written.
///
/// Works on any single-part-style EXR (only the first part is read): the
/// beauty comes from the unprefixed channels `R`, `G`, `B` (or `Y` as grey);
/// channel `NAME.CH` becomes channel `CH` of layer `NAME` (split at the last
/// `.`), any other unprefixed channel `NAME` a layer `NAME` with the single
/// channel `""`. Without the private `dofray:layers` attribute, layers and
/// channels come in EXR (alphabetical) order. Metadata are all string
/// attributes (the `dofray:` prefix removed from keys that clash with
/// standard names), in written order, then any others sorted by name.
pub fn read_exr_layers(path: &Path) -> Result<OutputImage, ImageError> {
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e.to_string()))?;
    if !has_magic(&bytes) {
        return Err(read_err(path, "not an EXR file"));
    }
    super::catch_decoder_panic(|| decode_exr_all(&bytes))
        .map_err(|message| read_err(path, format!("EXR data: {message}")))
}

/// An EXR file's image with its windows: the data window (where its pixels
/// lie) and the display window's size (the full image), pixels, origin
/// top-left. For a file whose data window is the whole display window, the
/// window is `0,0,W,H`.
#[derive(Clone, Debug)]
pub struct WindowedImage {
    pub image: OutputImage,
    pub data_window: super::window::Window,
    pub display_size: (u32, u32),
}

/// Reads an EXR file as [`read_exr_layers`] does, with its data and
/// display windows; refuses windows that do not start at the origin or
/// a data window outside the display window.
pub fn read_exr_windowed(path: &Path) -> Result<WindowedImage, ImageError> {
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e.to_string()))?;
    if !has_magic(&bytes) {
        return Err(read_err(path, "not an EXR file"));
    }
    super::catch_decoder_panic(|| {
        let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(&bytes), false)
            .map_err(|e| e.to_string())?;
        let header = meta.headers.first().ok_or("no image parts")?;
        let display = header.shared_attributes.display_window;
        let pos = header.own_attributes.layer_position;
        let size = header.layer_size;
        if display.position.0 != 0 || display.position.1 != 0 {
            return Err("the display window does not start at 0,0".to_string());
        }
        let (dw, dh) = (display.size.0 as i64, display.size.1 as i64);
        let (x0, y0) = (pos.0 as i64, pos.1 as i64);
        let (x1, y1) = (x0 + size.0 as i64, y0 + size.1 as i64);
        if x0 < 0 || y0 < 0 || x1 > dw || y1 > dh {
            return Err(format!(
                "the data window {x0},{y0},{x1},{y1} is not inside the display window 0,0,{dw},{dh}"
            ));
        }
        let image = decode_exr_all(&bytes)?;
        Ok(WindowedImage {
            image,
            data_window: super::window::Window {
                x0: x0 as u32,
                y0: y0 as u32,
                x1: x1 as u32,
                y1: y1 as u32,
            },
            display_size: (dw as u32, dh as u32),
        })
    })
    .map_err(|message| read_err(path, format!("EXR data: {message}")))
}

fn decode_exr_all(bytes: &[u8]) -> Result<OutputImage, String> {
    let parts = read_exr_parts(bytes)?;
    let part = &parts[0];
    let rgb = exr_rgb_with_prefix(part, "").ok_or("no R, G, B or Y channels")?;
    let rgb_names: &[&str] = if exr_channel(part, "R").is_some()
        && exr_channel(part, "G").is_some()
        && exr_channel(part, "B").is_some()
    {
        &["R", "G", "B"]
    } else {
        &["Y"]
    };
    let order = layer_order(part, rgb_names);
    let layers = read_layers(part, order, rgb.pixels.len());
    let metadata = read_metadata(&part.attributes);
    Ok(OutputImage {
        rgb,
        layers,
        metadata,
    })
}

/// The layers of `part` besides the beauty channels `rgb_names`, each with
/// its channel names: the recorded order (`dofray:layers`) if present and
/// consistent with the channels, else grouped in channel order.
fn layer_order(part: &ExrPart, rgb_names: &[&str]) -> Vec<(String, Vec<String>)> {
    let attrs = &part.attributes;
    let channel_names: Vec<String> = part
        .channel_data
        .list
        .iter()
        .map(|c| text_to_string(&c.name))
        .filter(|n| !rgb_names.contains(&n.as_str()))
        .collect();
    let recorded = match attrs.other.get(&string_to_text(LAYERS_ATTRIBUTE)) {
        Some(AttributeValue::TextVector(list)) => parse_layer_order(
            &list.iter().map(text_to_string).collect::<Vec<_>>(),
        )
        .filter(|order| {
            let mut listed: Vec<String> = order
                .iter()
                .flat_map(|(name, chs)| chs.iter().map(|ch| exr_channel_name(name, ch)))
                .collect();
            let mut present = channel_names.clone();
            listed.sort();
            present.sort();
            listed == present
        }),
        _ => None,
    };
    recorded.unwrap_or_else(|| {
        let mut order: Vec<(String, Vec<String>)> = Vec::new();
        for full in &channel_names {
            let (layer, ch) = match full.rfind('.') {
                Some(dot) => (&full[..dot], &full[dot + 1..]),
                None => (full.as_str(), ""),
            };
            match order.iter_mut().find(|(name, _)| name == layer) {
                Some((_, chs)) => chs.push(ch.to_string()),
                None => order.push((layer.to_string(), vec![ch.to_string()])),
            }
        }
        order
    })
}

/// The layers of `part` in `order`, pixel-interleaved (`n` pixels; a
/// missing channel reads as zeros).
fn read_layers(part: &ExrPart, order: Vec<(String, Vec<String>)>, n: usize) -> Vec<Layer> {
    let mut layers = Vec::with_capacity(order.len());
    for (name, channels) in order {
        let planes: Vec<Vec<f32>> = channels
            .iter()
            .map(|ch| exr_channel(part, &exr_channel_name(&name, ch)).unwrap_or_default())
            .collect();
        let mut data = Vec::with_capacity(n * channels.len());
        for i in 0..n {
            data.extend(planes.iter().map(|p| p.get(i).copied().unwrap_or(0.0)));
        }
        layers.push(Layer {
            name,
            channels,
            data,
        });
    }
    layers
}

/// Every string attribute of a header as metadata: in the recorded order
/// (`dofray:metadata`), then the others sorted by name ([`metadata_key`]).
fn read_metadata(attrs: &LayerAttributes) -> Vec<(String, String)> {
    let mut strings: Vec<(String, String)> = Vec::new();
    for (name, field) in [
        ("owner", &attrs.owner),
        ("comments", &attrs.comments),
        ("capDate", &attrs.capture_date),
        ("software", &attrs.software_name),
    ] {
        if let Some(text) = field {
            strings.push((name.to_string(), text_to_string(text)));
        }
    }
    for (name, value) in &attrs.other {
        let name = text_to_string(name);
        if name == LAYERS_ATTRIBUTE || name == METADATA_ATTRIBUTE {
            continue;
        }
        if let AttributeValue::Text(text) = value {
            strings.push((name, text_to_string(text)));
        }
    }
    strings.sort();
    let mut metadata = Vec::with_capacity(strings.len());
    if let Some(AttributeValue::TextVector(keys)) =
        attrs.other.get(&string_to_text(METADATA_ATTRIBUTE))
    {
        for key in keys.iter().map(text_to_string) {
            let attribute = exr_attribute_name(&key);
            if let Some(i) = strings.iter().position(|(n, _)| *n == attribute) {
                let (_, value) = strings.remove(i);
                metadata.push((key, value));
            }
        }
    }
    for (name, value) in strings {
        metadata.push((metadata_key(name), value));
    }
    metadata
}

/// Private EXR attribute recording layer and channel order: a string
/// vector `[NAME, COUNT, CH1, …, CHCOUNT, NAME, COUNT, …]`.
const LAYERS_ATTRIBUTE: &str = "dofray:layers";
/// Private EXR attribute recording the metadata keys in order.
const METADATA_ATTRIBUTE: &str = "dofray:metadata";

fn parse_layer_order(list: &[String]) -> Option<Vec<(String, Vec<String>)>> {
    let mut order = Vec::new();
    let mut i = 0;
    while i < list.len() {
        let name = list[i].clone();
        let count: usize = list.get(i + 1)?.parse().ok()?;
        let channels = list.get(i + 2..i + 2 + count)?.to_vec();
        order.push((name, channels));
        i += 2 + count;
    }
    Some(order)
}

/// EXR channel name of channel `ch` of layer `layer`: `layer.ch`, or
/// `layer` when `ch` is empty.
fn exr_channel_name(layer: &str, ch: &str) -> String {
    if ch.is_empty() {
        layer.to_string()
    } else {
        format!("{layer}.{ch}")
    }
}

/// EXR attribute name used for metadata key `key` (see the module docs):
/// the key itself (`dofray:spp` stays `dofray:spp`), or `dofray:KEY` for a
/// key that is a standard EXR attribute name other than the string ones.
fn exr_attribute_name(key: &str) -> String {
    if is_reserved(key) {
        format!("dofray:{key}")
    } else {
        key.to_string()
    }
}

/// The metadata key of an attribute not in the recorded order (a file of
/// another tool, or of an earlier dofray, which wrote key `dofray:KEY` as
/// attribute `dofray:dofray:KEY`): the inverse of [`exr_attribute_name`],
/// also for those.
fn metadata_key(name: String) -> String {
    match name.strip_prefix("dofray:") {
        Some(rest) if is_reserved(rest) || rest.starts_with("dofray:") => rest.to_string(),
        _ => name,
    }
}

/// Whether `key` is a standard EXR attribute name that is not a plain
/// string attribute (`owner`, `comments`, `capDate`, `software` are).
fn is_reserved(key: &str) -> bool {
    const TEXT_FIELDS: [&str; 4] = ["owner", "comments", "capDate", "software"];
    exr::meta::header::standard_names::ALL.contains(&key.as_bytes()) && !TEXT_FIELDS.contains(&key)
}

// ---------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------

/// Writes `image` as EXR to its temporary file (see
/// [`super::write_output`]): linear `f32`, channels and attributes named as
/// in the [`super`] docs, the header sorted by [`sort_exr_header`].
pub(super) fn write(path: &Path, image: &OutputImage) -> Result<PendingFile, ImageError> {
    let exr_image = build_exr(image).map_err(|m| write_err(path, m))?;
    let mut bytes = Cursor::new(Vec::new());
    {
        use exr::prelude::traits::*;
        exr_image
            .write()
            .to_buffered(&mut bytes)
            .map_err(|e| write_err(path, e.to_string()))?;
    }
    let mut bytes = bytes.into_inner();
    sort_exr_header(&mut bytes).map_err(|m| write_err(path, m))?;
    write_pending(path, |w| w.write_all(&bytes))
}

/// One EXR image part with arbitrary channels, as written.
type ExrWriteImage =
    exr::image::Image<exr::image::Layer<exr::image::AnyChannels<exr::image::FlatSamples>>>;

/// Checks a layer, channel or attribute name: 1-255 bytes, no NUL.
fn check_name(what: &str, name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > 255 || name.contains('\0') {
        Err(format!(
            "{what} '{name}' must be 1-255 bytes without NUL characters"
        ))
    } else {
        Ok(())
    }
}

/// Builds the EXR image (validating layers and metadata) without touching
/// the disk.
fn build_exr(image: &OutputImage) -> Result<ExrWriteImage, String> {
    use exr::image::{AnyChannel, AnyChannels, Encoding, FlatSamples};

    let rgb = &image.rgb;
    let mut planes: Vec<(String, Vec<f32>)> = vec![
        ("R".into(), rgb.pixels.iter().map(|p| p.x).collect()),
        ("G".into(), rgb.pixels.iter().map(|p| p.y).collect()),
        ("B".into(), rgb.pixels.iter().map(|p| p.z).collect()),
    ];

    let order = layer_planes(image, &mut planes)?;
    let attributes = header_attributes(image, &order)?;

    let window = super::data_window(&image.metadata, rgb.width, rgb.height)?;
    let mut attributes = attributes;
    if let Some((w, _)) = window {
        attributes.layer_position = exr::math::Vec2(w.x0 as i32, w.y0 as i32);
    }
    let layer = exr::image::Layer::new(
        (rgb.width as usize, rgb.height as usize),
        attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(
            planes
                .into_iter()
                .map(|(name, values)| {
                    AnyChannel::new(string_to_text(&name), FlatSamples::F32(values))
                })
                .collect(),
        ),
    );
    Ok(match window {
        // A crop: the data window is the crop, the display window the full
        // image (OpenEXR's convention).
        Some((_, (fw, fh))) => exr::image::Image::new(
            exr::meta::header::ImageAttributes::new(exr::meta::attribute::IntegerBounds::new(
                (0, 0),
                (fw as usize, fh as usize),
            )),
            layer,
        ),
        None => exr::image::Image::from_layer(layer),
    })
}

/// Validates the layers of `image` and appends their channel planes to
/// `planes`; returns the `dofray:layers` list `[NAME, COUNT, CH…]*`.
fn layer_planes(
    image: &OutputImage,
    planes: &mut Vec<(String, Vec<f32>)>,
) -> Result<Vec<String>, String> {
    let n = image.rgb.pixels.len();
    let mut order: Vec<String> = Vec::new();
    for (li, layer) in image.layers.iter().enumerate() {
        check_name("layer name", &layer.name)?;
        if image.layers[..li].iter().any(|l| l.name == layer.name) {
            return Err(format!("duplicate layer name '{}'", layer.name));
        }
        let nch = layer.channels.len();
        if nch == 0 {
            return Err(format!("layer '{}' has no channels", layer.name));
        }
        if layer.data.len() != n * nch {
            return Err(format!(
                "layer '{}' has {} values, expected {} ({} pixels × {nch} channels)",
                layer.name,
                layer.data.len(),
                n * nch,
                n
            ));
        }
        for (ci, ch) in layer.channels.iter().enumerate() {
            if ch.is_empty() && nch != 1 {
                return Err(format!(
                    "layer '{}': an empty channel name is only allowed for one-channel layers",
                    layer.name
                ));
            }
            if ch.contains('.') || ch.contains('\0') {
                return Err(format!(
                    "layer '{}': channel name '{ch}' must not contain '.' or NUL",
                    layer.name
                ));
            }
            if layer.channels[..ci].contains(ch) {
                return Err(format!("layer '{}': duplicate channel '{ch}'", layer.name));
            }
            let full = exr_channel_name(&layer.name, ch);
            check_name("channel name", &full)?;
            if planes.iter().any(|(name, _)| *name == full) {
                return Err(format!("channel name '{full}' is used twice"));
            }
            let values = layer.data.iter().skip(ci).step_by(nch).copied().collect();
            planes.push((full, values));
        }
        order.push(layer.name.clone());
        order.push(nch.to_string());
        order.extend(layer.channels.iter().cloned());
    }

    Ok(order)
}

/// The header attributes: every metadata pair as a string attribute (see
/// [`exr_attribute_name`]), and the private order attributes.
fn header_attributes(image: &OutputImage, order: &[String]) -> Result<LayerAttributes, String> {
    let mut attributes = LayerAttributes::default();
    let mut attribute_names: Vec<String> = Vec::new();
    for (key, value) in &image.metadata {
        let name = exr_attribute_name(key);
        check_name("metadata key", &name)?;
        if attribute_names.contains(&name) {
            return Err(format!("metadata key '{key}' clashes with another key"));
        }
        let text = string_to_text(value);
        match name.as_str() {
            "owner" => attributes.owner = Some(text),
            "comments" => attributes.comments = Some(text),
            "capDate" => attributes.capture_date = Some(text),
            "software" => attributes.software_name = Some(text),
            _ => {
                attributes
                    .other
                    .insert(string_to_text(&name), AttributeValue::Text(text));
            }
        }
        attribute_names.push(name);
    }
    if !order.is_empty() {
        attributes.other.insert(
            string_to_text(LAYERS_ATTRIBUTE),
            AttributeValue::TextVector(order.iter().map(|s| string_to_text(s)).collect()),
        );
    }
    if !image.metadata.is_empty() {
        attributes.other.insert(
            string_to_text(METADATA_ATTRIBUTE),
            AttributeValue::TextVector(
                image
                    .metadata
                    .iter()
                    .map(|(k, _)| string_to_text(k))
                    .collect(),
            ),
        );
    }

    Ok(attributes)
}

/// Puts the attributes of a single-part EXR header in name order, so that
/// the same image gives the same bytes (the `exr` crate keeps custom
/// attributes in a `HashMap` and writes them in its random order).
///
/// The header is `magic, version, {name\0 type\0 size:u32le value}*, \0`,
/// then the offset table; reordering attributes keeps the header's length,
/// so the absolute chunk offsets stay valid.
fn sort_exr_header(bytes: &mut [u8]) -> Result<(), String> {
    const MULTIPART: u32 = 1 << 12;
    let bad = || "internal error: unexpected EXR header layout".to_string();
    let version = u32::from_le_bytes(
        bytes
            .get(4..8)
            .ok_or_else(bad)?
            .try_into()
            .map_err(|_| bad())?,
    );
    if version & MULTIPART != 0 {
        return Ok(());
    }
    let cstr_end = |from: usize| -> Result<usize, String> {
        bytes[from..]
            .iter()
            .position(|&b| b == 0)
            .map(|i| from + i)
            .ok_or_else(bad)
    };
    let mut attrs: Vec<(Vec<u8>, std::ops::Range<usize>)> = Vec::new();
    let mut at = 8;
    loop {
        let name_end = cstr_end(at)?;
        if name_end == at {
            break;
        }
        let type_end = cstr_end(name_end + 1)?;
        let size_at = type_end + 1;
        let size = u32::from_le_bytes(
            bytes
                .get(size_at..size_at + 4)
                .ok_or_else(bad)?
                .try_into()
                .map_err(|_| bad())?,
        ) as usize;
        let end = size_at + 4 + size;
        if end > bytes.len() {
            return Err(bad());
        }
        attrs.push((bytes[at..name_end].to_vec(), at..end));
        at = end;
    }
    let header = 8..at;
    let mut sorted = Vec::with_capacity(header.len());
    let mut order: Vec<usize> = (0..attrs.len()).collect();
    order.sort_by(|&a, &b| attrs[a].0.cmp(&attrs[b].0));
    for i in order {
        sorted.extend_from_slice(&bytes[attrs[i].1.clone()]);
    }
    bytes[header].copy_from_slice(&sorted);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{load_image, write_output};
    use super::*;
    use crate::io::test_util::{exr_test_image, output, temp_leftovers, test_dir, test_rgb};
    use std::path::PathBuf;

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = test_dir("exr-round-trip");
        let path = dir.join("render.EXR");
        let image = exr_test_image();
        write_output(&path, &image).unwrap();
        let back = read_exr_layers(&path).unwrap();
        assert_eq!(back.rgb, image.rgb);
        assert_eq!(back.layers, image.layers);
        assert_eq!(back.metadata, image.metadata);
        assert_eq!(back, image);
        // load_image gives the same beauty.
        assert_eq!(load_image(&path).unwrap(), image.rgb);
        assert!(temp_leftovers(&dir).is_empty());

        // The channel names are the documented ones.
        let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
        let names: Vec<String> = meta.headers[0]
            .channels
            .list
            .iter()
            .map(|c| text_to_string(&c.name))
            .collect();
        for expected in [
            "R", "G", "B", "depth.Z", "normal.X", "normal.Y", "normal.Z", "albedo.R", "coc.Y",
            "mask",
        ] {
            assert!(
                names.contains(&expected.to_string()),
                "{expected} missing in {names:?}"
            );
        }
        assert_eq!(names.len(), 12);
        assert!(
            meta.headers[0]
                .channels
                .list
                .iter()
                .all(|c| c.sample_type == exr::prelude::SampleType::F32)
        );
        let other = &meta.headers[0].own_attributes.other;
        assert!(other.contains_key(&string_to_text("dofray.version")));
        assert!(other.contains_key(&string_to_text("dofray:aperture")));
        assert_eq!(
            meta.headers[0].own_attributes.owner,
            Some(string_to_text("render farm"))
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn dofray_keys_are_attributes_of_the_same_name() {
        let dir = test_dir("exr-key-names");
        let path = dir.join("keys.exr");
        let mut image = exr_test_image();
        image.metadata = vec![
            ("dofray:focus_distance".into(), "2.5".into()),
            ("aperture".into(), "f/2.8".into()),
        ];
        write_output(&path, &image).unwrap();
        let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
        let other = &meta.headers[0].own_attributes.other;
        assert!(other.contains_key(&string_to_text("dofray:focus_distance")));
        assert!(!other.contains_key(&string_to_text("dofray:dofray:focus_distance")));
        assert!(other.contains_key(&string_to_text("dofray:aperture")));
        assert_eq!(read_exr_layers(&path).unwrap().metadata, image.metadata);
        // Unrecorded attributes: reserved names and the doubled prefix of
        // earlier files come back as their keys, others as they are.
        for (name, key) in [
            ("dofray:aperture", "aperture"),
            ("dofray:dofray:spp", "dofray:spp"),
            ("dofray:spp", "dofray:spp"),
            ("dofray:other", "dofray:other"),
        ] {
            assert_eq!(metadata_key(name.to_string()), key);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn exr_written_by_other_tools_is_read() {
        use exr::prelude::*;
        let dir = test_dir("exr-foreign");
        let path = dir.join("foreign.exr");
        let (w, h) = (3usize, 2usize);
        let plane = |v: f32| FlatSamples::F32((0..w * h).map(|i| v + i as f32).collect());
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![
            AnyChannel::new("beauty.R", plane(1.0)),
            AnyChannel::new("beauty.G", plane(2.0)),
            AnyChannel::new("beauty.B", plane(3.0)),
            AnyChannel::new("Z", FlatSamples::F16(vec![f16::from_f32(0.5); w * h])),
            AnyChannel::new("diffuse.G", plane(20.0)),
            AnyChannel::new("diffuse.R", plane(10.0)),
        ]));
        let mut attributes = LayerAttributes::default();
        attributes
            .other
            .insert(Text::from("note"), AttributeValue::Text(Text::from("hi")));
        attributes
            .other
            .insert(Text::from("fstop"), AttributeValue::F32(2.0));
        Image::from_layer(exr::image::Layer::new(
            (w, h),
            attributes,
            Encoding::UNCOMPRESSED,
            channels,
        ))
        .write()
        .to_file(&path)
        .unwrap();

        // load_image finds the prefixed RGB.
        let img = load_image(&path).unwrap();
        assert_eq!((img.width, img.height), (3, 2));
        assert_eq!(img.pixels[4], Vec3::new(5.0, 6.0, 7.0));

        // read_exr_layers needs an unprefixed beauty.
        assert!(read_exr_layers(&path).is_err());
        let _ = std::fs::remove_dir_all(&dir);

        // A grey (Y) EXR with a bare Z channel.
        let dir = test_dir("exr-foreign-grey");
        let path = dir.join("grey.exr");
        let channels = AnyChannels::sort(SmallVec::from_vec(vec![
            AnyChannel::new("Y", plane(0.25)),
            AnyChannel::new("Z", plane(9.0)),
            AnyChannel::new("diffuse.G", plane(20.0)),
            AnyChannel::new("diffuse.R", plane(10.0)),
        ]));
        Image::from_layer(exr::image::Layer::new(
            (w, h),
            LayerAttributes::named("main"),
            Encoding::SMALL_LOSSLESS,
            channels,
        ))
        .write()
        .to_file(&path)
        .unwrap();
        let img = load_image(&path).unwrap();
        assert_eq!(img.pixels[1], Vec3::splat(1.25));
        let all = read_exr_layers(&path).unwrap();
        assert_eq!(all.rgb, img);
        let names: Vec<(&str, Vec<&str>)> = all
            .layers
            .iter()
            .map(|l| {
                (
                    l.name.as_str(),
                    l.channels.iter().map(String::as_str).collect(),
                )
            })
            .collect();
        assert_eq!(names, vec![("Z", vec![""]), ("diffuse", vec!["G", "R"])]);
        assert_eq!(all.layers[1].data[..4], [20.0, 10.0, 21.0, 11.0]);
        assert!(all.metadata.is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn exr_rejects_invalid_layers_before_writing() {
        let dir = test_dir("exr-invalid");
        let path = dir.join("out.exr");
        let base = exr_test_image();
        type Mutation = Box<dyn Fn(&mut OutputImage)>;
        let cases: Vec<Mutation> = vec![
            Box::new(|i| i.layers[0].data.pop().map(drop).unwrap()),
            Box::new(|i| i.layers[1].channels[1] = "X".into()),
            Box::new(|i| i.layers[1].channels[1] = "a.b".into()),
            Box::new(|i| i.layers[1].channels[1] = String::new()),
            Box::new(|i| i.layers[1].name = "depth".into()),
            Box::new(|i| i.layers[0].name = String::new()),
            Box::new(|i| i.layers[0].channels.clear()),
            Box::new(|i| {
                i.layers.push(Layer {
                    name: "R".into(),
                    channels: vec![String::new()],
                    data: vec![0.0; 15],
                })
            }),
            Box::new(|i| i.metadata.push(("owner".into(), "twice".into()))),
            Box::new(|i| i.metadata.push((String::new(), "x".into()))),
            Box::new(|i| i.metadata.push(("x".repeat(300), "x".into()))),
        ];
        for (k, case) in cases.iter().enumerate() {
            let mut image = base.clone();
            case(&mut image);
            let err = write_output(&path, &image).unwrap_err();
            assert!(matches!(err, ImageError::Write { .. }), "case {k}: {err}");
            assert!(!path.exists(), "case {k}");
        }
        assert!(temp_leftovers(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Attribute names of a single-part EXR header, in file order.
    fn exr_attribute_names(bytes: &[u8]) -> Vec<String> {
        let mut names = Vec::new();
        let mut at = 8;
        loop {
            let end = at + bytes[at..].iter().position(|&b| b == 0).unwrap();
            if end == at {
                return names;
            }
            names.push(String::from_utf8_lossy(&bytes[at..end]).into_owned());
            let type_end = end + 1 + bytes[end + 1..].iter().position(|&b| b == 0).unwrap();
            let size = u32::from_le_bytes(bytes[type_end + 1..type_end + 5].try_into().unwrap());
            at = type_end + 5 + size as usize;
        }
    }

    #[test]
    fn exr_bytes_are_the_same_for_the_same_image() {
        // The exr crate keeps custom attributes in a HashMap (a random
        // order per map); the header is sorted after writing.
        let dir = test_dir("exr-deterministic");
        let mut image = output(test_rgb(5, 4));
        for k in 0..12 {
            image
                .metadata
                .push((format!("dofray:key{k}"), format!("value {k}")));
        }
        image.layers.push(Layer {
            name: "depth".into(),
            channels: vec!["Z".into()],
            data: vec![1.0; 20],
        });
        let files: Vec<PathBuf> = (0..4).map(|i| dir.join(format!("{i}.exr"))).collect();
        for f in &files {
            write_output(f, &image).unwrap();
        }
        let first = std::fs::read(&files[0]).unwrap();
        for f in &files[1..] {
            assert_eq!(std::fs::read(f).unwrap(), first, "{}", f.display());
        }
        let names = exr_attribute_names(&first);
        assert!(names.len() > 12, "{names:?}");
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        // And it still reads back, layers and metadata included.
        let back = read_exr_layers(&files[0]).unwrap();
        assert_eq!(back.rgb.pixels, image.rgb.pixels);
        assert_eq!(back.layers.len(), 1);
        assert!(
            back.metadata
                .iter()
                .any(|(k, v)| k == "dofray:key7" && v == "value 7")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
