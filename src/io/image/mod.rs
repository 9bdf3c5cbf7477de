//! Image files in and out: textures, environment maps and aperture images
//! are read into linear RGB; renders are written as PNG (8-bit sRGB),
//! EXR (linear float, with extra layers and header metadata) or PFM.
//! Every output file is written whole or not at all (temporary file in the
//! same folder, then rename).
//!
//! # Colour conventions
//!
//! All in-memory images are *linear* Rec.709/sRGB-primaries RGB, in
//! arbitrary scene-referred units (1.0 is nominal diffuse white). PNG files
//! are sRGB encoded: reading applies the sRGB EOTF [`srgb_to_linear`],
//! writing the inverse [`linear_to_srgb`] (after clamping to `[0, 1]`). EXR
//! and PFM store the linear values unchanged.
//!
//! # EXR channel naming
//!
//! [`write_output`] writes a single-part scan-line EXR (lossless ZIP, 32-bit
//! float samples) with
//!
//! * the beauty image as the unprefixed channels `R`, `G`, `B`;
//! * every extra [`Layer`] as channels `NAME.CH`, e.g. `depth.Z`, `coc.Y`,
//!   `normal.X`, `normal.Y`, `normal.Z`. This is the layer/channel scheme
//!   that Nuke, OpenImageIO, Blender and the OpenEXR tools understand (Nuke
//!   shows a layer `normal` with channels X, Y, Z; `depth.Z` is Nuke's
//!   built-in depth channel). A one-channel layer whose only channel name is
//!   the empty string is written as the bare channel `NAME`;
//! * every metadata pair as a `string` header attribute named after the key
//!   (keys that would clash with standard EXR attribute names such as
//!   `channels` or `aperture` are stored as `dofray:KEY`; `owner`,
//!   `comments`, `capDate` and `software` are themselves standard string
//!   attributes and are stored as is);
//! * two private `stringvector` attributes, `dofray:layers` and
//!   `dofray:metadata`, that record the original order of layers, channels
//!   and metadata keys (EXR sorts channels alphabetically), so that
//!   [`read_exr_layers`] gives back exactly what was written.

use glam::Vec3;
use std::fmt::Display;
use std::fs::File;
use std::io::{BufWriter, Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A linear Rec.709 RGB image, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    /// `width·height` pixels, row-major, top row first.
    pub pixels: Vec<Vec3>,
}

impl RgbImage {
    /// The first pixel (row-major, top row first) for which `pred` holds:
    /// `(x, y, value)`.
    pub fn find_pixel(&self, pred: impl Fn(Vec3) -> bool) -> Option<(u32, u32, Vec3)> {
        let w = self.width.max(1) as usize;
        let i = self.pixels.iter().position(|&c| pred(c))?;
        Some(((i % w) as u32, (i / w) as u32, self.pixels[i]))
    }
}

/// An extra image layer (AOV) written into EXR files.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// Layer name, e.g. `depth`, `coc`, `normal` (EXR channels are named
    /// `NAME.CHANNEL`, or `NAME` for a one-channel layer whose single
    /// channel name is empty; see the module docs).
    pub name: String,
    /// Channel names, e.g. `["Z"]` or `["X", "Y", "Z"]`. Names must be
    /// unique within the layer and must not contain `.`; `[""]` (one empty
    /// name) writes the bare channel `NAME`.
    pub channels: Vec<String>,
    /// `width·height·channels.len()` values, pixel-interleaved, rows top to
    /// bottom.
    pub data: Vec<f32>,
}

/// A finished render: linear RGB plus optional layers and text metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputImage {
    pub rgb: RgbImage,
    pub layers: Vec<Layer>,
    /// Key–value text written to the EXR header and PNG tEXt chunks.
    pub metadata: Vec<(String, String)>,
}

#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("cannot read image '{path}': {message}")]
    Read { path: PathBuf, message: String },
    #[error("cannot write image '{path}': {message}")]
    Write { path: PathBuf, message: String },
    #[error("unsupported image format for '{path}' (expected .png, .exr or .pfm)")]
    UnsupportedFormat { path: PathBuf },
}

/// Largest image accepted for reading or writing, in pixels (`2^26`, e.g.
/// 8192 × 8192 or a 16384 × 4096 environment map; the largest render is the
/// same size). Decoded, such an image takes 0.8 GB (12 bytes per pixel);
/// the limit keeps a small compressed file from claiming tens of GB.
/// Larger sizes in a file header are refused.
pub const MAX_PIXELS: u64 = 1 << 26;

// ---------------------------------------------------------------------------
// sRGB transfer functions
// ---------------------------------------------------------------------------

/// The sRGB EOTF (IEC 61966-2-1): encoded value `c` in `[0, 1]` → linear
/// value:
///
/// `c ≤ 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055)^2.4`
///
/// Computed in `f64`. Values outside `[0, 1]` follow the same formula
/// (negative values stay on the linear segment).
pub fn srgb_to_linear(c: f32) -> f32 {
    let c = f64::from(c);
    let l = if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    };
    l as f32
}

/// The sRGB OETF (inverse of [`srgb_to_linear`]): linear value `l` →
/// encoded value:
///
/// `l ≤ 0.0031308 ? 12.92·l : 1.055·l^(1/2.4) − 0.055`
///
/// Computed in `f64`; no clamping (see [`encode_srgb8`] for that).
pub fn linear_to_srgb(l: f32) -> f32 {
    let l = f64::from(l);
    let c = if l <= 0.003_130_8 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    };
    c as f32
}

/// Linear value → 8-bit sRGB code: clamp to `[0, 1]` (NaN → 0), apply
/// [`linear_to_srgb`], scale by 255 and round to nearest.
pub fn encode_srgb8(l: f32) -> u8 {
    let l = if l.is_nan() { 0.0 } else { l.clamp(0.0, 1.0) };
    let code = (f64::from(linear_to_srgb(l)) * 255.0).round();
    code.clamp(0.0, 255.0) as u8
}

// ---------------------------------------------------------------------------
// Errors and small helpers
// ---------------------------------------------------------------------------

fn read_err(path: &Path, message: impl Into<String>) -> ImageError {
    ImageError::Read {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn write_err(path: &Path, message: impl Into<String>) -> ImageError {
    ImageError::Write {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Checks an image size read from a header or given for writing.
fn check_size(width: u64, height: u64) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!("image has zero size ({width}×{height})"));
    }
    match width.checked_mul(height) {
        Some(n) if n <= MAX_PIXELS => Ok(()),
        _ => Err(format!(
            "image size {width}×{height} exceeds the limit of 2^26 pixels (67 Mpixel)"
        )),
    }
}

/// Runs a third-party decoder, turning a panic on malformed data into an
/// error (defence in depth: the decoders are meant to return errors).
fn catch_decoder_panic<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err("decoder failed on malformed data".to_string()))
}

/// The file formats known by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Png,
    Exr,
    Pfm,
}

impl Format {
    /// Format from the (case-insensitive) extension of `path`.
    fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "png" => Some(Format::Png),
            "exr" => Some(Format::Exr),
            "pfm" => Some(Format::Pfm),
            _ => None,
        }
    }

    /// Format from the file's magic bytes.
    fn sniff(bytes: &[u8]) -> Option<Format> {
        const PNG_MAGIC: &[u8] = &[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
        const EXR_MAGIC: &[u8] = &[0x76, 0x2f, 0x31, 0x01];
        if bytes.starts_with(PNG_MAGIC) {
            Some(Format::Png)
        } else if bytes.starts_with(EXR_MAGIC) {
            Some(Format::Exr)
        } else if (bytes.starts_with(b"PF") || bytes.starts_with(b"Pf"))
            && bytes.get(2).is_some_and(u8::is_ascii_whitespace)
        {
            Some(Format::Pfm)
        } else {
            None
        }
    }

    fn name(self) -> &'static str {
        match self {
            Format::Png => "PNG",
            Format::Exr => "EXR",
            Format::Pfm => "PFM",
        }
    }
}

// ---------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------

/// Reads PNG (8/16-bit grey, grey+alpha, RGB, RGBA; sRGB decoded to
/// linear), EXR (linear) or PFM (linear) into linear RGB. Alpha is dropped.
///
/// The format is recognised by the file's magic bytes (the extension only
/// matters for the error message when they are not recognised).
///
/// * PNG: palette, low bit depths and `tRNS` are expanded; every sample is
///   decoded with the exact sRGB EOTF ([`srgb_to_linear`]) from `v/255` or
///   `v/65535`; `gAMA`/`iCCP` chunks are ignored (the data is assumed to be
///   sRGB). Grey `g` becomes `(g, g, g)`.
/// * EXR: the first part (layer) that has channels `R`, `G`, `B` (or, failing
///   that, `Y`) is read, unprefixed channels first, then `PREFIX.R`, … in
///   channel order. Any sample type (half, float, uint) is converted to
///   `f32`; the data window is the pixel grid (display window ignored).
/// * PFM: `PF` (RGB) or `Pf` (grey); the sign of the scale gives the byte
///   order (negative: little-endian), its magnitude is ignored; rows are
///   stored bottom-to-top in the file and are flipped to top-first.
///
/// Errors name the file and cause (missing file, unknown or corrupt data,
/// zero size, more than [`MAX_PIXELS`] pixels). Never panics on corrupt
/// input.
pub fn load_image(path: &Path) -> Result<RgbImage, ImageError> {
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e.to_string()))?;
    if bytes.is_empty() {
        return Err(read_err(path, "file is empty"));
    }
    let format = match Format::sniff(&bytes) {
        Some(format) => format,
        None => {
            return match Format::from_extension(path) {
                Some(format) => Err(read_err(
                    path,
                    format!("not a valid {} file (unrecognised header)", format.name()),
                )),
                None => Err(ImageError::UnsupportedFormat {
                    path: path.to_path_buf(),
                }),
            };
        }
    };
    let decoded = catch_decoder_panic(|| match format {
        Format::Png => decode_png(&bytes),
        Format::Exr => decode_exr_rgb(&bytes),
        Format::Pfm => decode_pfm(&bytes),
    });
    decoded.map_err(|message| read_err(path, format!("{} data: {message}", format.name())))
}

/// Decodes a PNG file held in memory into linear RGB.
fn decode_png(bytes: &[u8]) -> Result<RgbImage, String> {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    decoder.set_ignore_text_chunk(true);
    decoder.set_ignore_iccp_chunk(true);
    let (width, height) = decoder
        .read_header_info()
        .map_err(|e| e.to_string())?
        .size();
    check_size(u64::from(width), u64::from(height))?;
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let buffer_size = reader
        .output_buffer_size()
        .ok_or_else(|| "image too large for memory".to_string())?;
    // Deflate cannot expand data by more than ~1032:1, so a header that
    // promises more pixel data than the file could hold is corrupt; refuse
    // it before allocating the output buffer.
    if buffer_size as u64 > (bytes.len() as u64).saturating_mul(1100) + 4096 {
        return Err(format!(
            "truncated or corrupt: {width}×{height} pixels cannot fit in {} bytes",
            bytes.len()
        ));
    }
    let mut buffer = vec![0u8; buffer_size];
    let info = reader.next_frame(&mut buffer).map_err(|e| e.to_string())?;
    // Read up to IEND so that a file cut after the pixel data is an error.
    reader.finish().map_err(|e| e.to_string())?;

    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => return Err("palette was not expanded".to_string()),
    };
    let bytes_per_sample = match info.bit_depth {
        png::BitDepth::Eight => 1,
        png::BitDepth::Sixteen => 2,
        other => return Err(format!("unexpected bit depth {other:?} after expansion")),
    };
    let (w, h) = (info.width as usize, info.height as usize);
    let row_bytes = w * channels * bytes_per_sample;
    if info.line_size < row_bytes || buffer.len() < info.line_size * (h - 1) + row_bytes {
        return Err("decoded buffer has an unexpected size".to_string());
    }

    let lut8: Vec<f32> = (0..=255u8)
        .map(|v| srgb_to_linear(f32::from(v) / 255.0))
        .collect();
    let sample = |row: &[u8], index: usize| -> f32 {
        if bytes_per_sample == 1 {
            lut8[usize::from(row[index])]
        } else {
            let v = u16::from_be_bytes([row[2 * index], row[2 * index + 1]]);
            srgb_to_linear(f32::from(v) / 65535.0)
        }
    };

    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &buffer[y * info.line_size..y * info.line_size + row_bytes];
        for x in 0..w {
            let base = x * channels;
            let pixel = if channels < 3 {
                Vec3::splat(sample(row, base))
            } else {
                Vec3::new(
                    sample(row, base),
                    sample(row, base + 1),
                    sample(row, base + 2),
                )
            };
            pixels.push(pixel);
        }
    }
    Ok(RgbImage {
        width: info.width,
        height: info.height,
        pixels,
    })
}

/// Decodes a PFM file held in memory (see [`load_image`]).
fn decode_pfm(bytes: &[u8]) -> Result<RgbImage, String> {
    let channels = match &bytes[..2.min(bytes.len())] {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err("missing 'PF'/'Pf' magic".to_string()),
    };
    // Header: magic, width, height, scale, separated by whitespace; exactly
    // one whitespace byte follows the scale.
    let mut pos = 2;
    let mut tokens = [""; 3];
    for token in &mut tokens {
        let start_ws = pos;
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if pos == start_ws {
            return Err("malformed header".to_string());
        }
        let start = pos;
        while pos < bytes.len() && !bytes[pos].is_ascii_whitespace() && pos - start < 64 {
            pos += 1;
        }
        *token =
            std::str::from_utf8(&bytes[start..pos]).map_err(|_| "malformed header".to_string())?;
        if token.is_empty() {
            return Err("truncated header".to_string());
        }
    }
    if pos >= bytes.len() || !bytes[pos].is_ascii_whitespace() {
        return Err("truncated header".to_string());
    }
    let data = &bytes[pos + 1..];

    let width: u64 = tokens[0]
        .parse()
        .map_err(|_| format!("bad width '{}'", tokens[0]))?;
    let height: u64 = tokens[1]
        .parse()
        .map_err(|_| format!("bad height '{}'", tokens[1]))?;
    let scale: f32 = tokens[2]
        .parse()
        .map_err(|_| format!("bad scale '{}'", tokens[2]))?;
    if !scale.is_finite() || scale == 0.0 {
        return Err(format!("bad scale '{}'", tokens[2]));
    }
    check_size(width, height)?;
    let little_endian = scale < 0.0;
    let (w, h) = (width as usize, height as usize);
    let needed = w * h * channels * 4;
    if data.len() < needed {
        return Err(format!(
            "truncated: {} bytes of pixel data, {needed} expected",
            data.len()
        ));
    }

    let value = |index: usize| -> f32 {
        let b = [
            data[4 * index],
            data[4 * index + 1],
            data[4 * index + 2],
            data[4 * index + 3],
        ];
        if little_endian {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        let file_row = h - 1 - y; // bottom-to-top in the file
        for x in 0..w {
            let base = (file_row * w + x) * channels;
            pixels.push(if channels == 3 {
                Vec3::new(value(base), value(base + 1), value(base + 2))
            } else {
                Vec3::splat(value(base))
            });
        }
    }
    Ok(RgbImage {
        width: width as u32,
        height: height as u32,
        pixels,
    })
}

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
/// [`load_image`]).
fn decode_exr_rgb(bytes: &[u8]) -> Result<RgbImage, String> {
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

/// Reads back an EXR written by [`write_output`]: RGB, layers and metadata,
/// in the order they were written.
///
/// Works on any single-part-style EXR (only the first part is read): the
/// beauty comes from the unprefixed channels `R`, `G`, `B` (or `Y` as grey);
/// channel `NAME.CH` becomes channel `CH` of layer `NAME` (split at the last
/// `.`), any other unprefixed channel `NAME` a layer `NAME` with the single
/// channel `""`. Without the private `dofray:layers` attribute, layers and
/// channels come in EXR (alphabetical) order. Metadata are all string
/// attributes (`dofray:` prefix removed from clashing keys), in written
/// order, then any others sorted by name.
pub fn read_exr_layers(path: &Path) -> Result<OutputImage, ImageError> {
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e.to_string()))?;
    if Format::sniff(&bytes) != Some(Format::Exr) {
        return Err(read_err(path, "not an EXR file"));
    }
    catch_decoder_panic(|| decode_exr_all(&bytes))
        .map_err(|message| read_err(path, format!("EXR data: {message}")))
}

fn decode_exr_all(bytes: &[u8]) -> Result<OutputImage, String> {
    use exr::meta::attribute::AttributeValue;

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
    let attrs = &part.attributes;

    // Layers: the recorded order if present and consistent, else grouped in
    // channel order.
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
    let order = recorded.unwrap_or_else(|| {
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
    });
    let mut layers = Vec::with_capacity(order.len());
    for (name, channels) in order {
        let planes: Vec<Vec<f32>> = channels
            .iter()
            .map(|ch| exr_channel(part, &exr_channel_name(&name, ch)).unwrap_or_default())
            .collect();
        let n = rgb.pixels.len();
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

    // Metadata: every string attribute, keyed by attribute name.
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
        let key = match name.strip_prefix("dofray:") {
            Some(stripped) => stripped.to_string(),
            None => name,
        };
        metadata.push((key, value));
    }

    Ok(OutputImage {
        rgb,
        layers,
        metadata,
    })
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

/// EXR attribute name used for metadata key `key` (see the module docs).
fn exr_attribute_name(key: &str) -> String {
    const TEXT_FIELDS: [&str; 4] = ["owner", "comments", "capDate", "software"];
    let standard = exr::meta::header::standard_names::ALL.contains(&key.as_bytes());
    if (standard && !TEXT_FIELDS.contains(&key)) || key.starts_with("dofray:") {
        format!("dofray:{key}")
    } else {
        key.to_string()
    }
}

// ---------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------

/// Counter making temporary file names unique within the process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file on drop unless disarmed (covers errors and
/// panics inside the writer callback).
struct TempGuard {
    path: PathBuf,
    armed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if self.armed {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Writes a file atomically: `write` fills a new temporary file
/// `.NAME.tmp-PID-N` in the same directory as `path`, which is then flushed,
/// fsynced and renamed over `path` (the directory is fsynced too, best
/// effort). If anything fails, the temporary file is removed, an existing
/// `path` is left untouched and a [`ImageError::Write`] naming `path` is
/// returned (the callback's error is formatted with `Display`).
///
/// The writer is seekable (`&mut BufWriter<File>: Write + Seek`), so
/// encoders that need `Seek` (EXR) can use it.
///
/// ```no_run
/// use std::io::Write;
/// dofray::io::image::write_atomic(std::path::Path::new("out/plot.svg"), |w| {
///     w.write_all(b"<svg/>")
/// })?;
/// # Ok::<(), dofray::io::image::ImageError>(())
/// ```
pub fn write_atomic<E, F>(path: &Path, write: F) -> Result<(), ImageError>
where
    E: Display,
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
{
    write_pending(path, write)?.commit()
}

/// A file written whole to its temporary name, not yet renamed over its
/// target ([`write_pending`]); dropped without [`PendingFile::commit`], the
/// temporary file is removed and the target left as it was.
pub struct PendingFile {
    guard: TempGuard,
    target: PathBuf,
    dir: PathBuf,
}

impl PendingFile {
    /// Renames the temporary file over the target (atomic on one file
    /// system) and fsyncs the folder (best effort).
    pub fn commit(mut self) -> Result<(), ImageError> {
        std::fs::rename(&self.guard.path, &self.target)
            .map_err(|e| write_err(&self.target, e.to_string()))?;
        self.guard.armed = false;
        #[cfg(unix)]
        if let Ok(dir) = File::open(&self.dir) {
            let _ = dir.sync_all();
        }
        Ok(())
    }
}

/// The first half of [`write_atomic`]: fills, flushes and fsyncs the
/// temporary file, and hands it back uncommitted, so that several files can
/// all be written before any of them replaces what the user had.
pub fn write_pending<E, F>(path: &Path, write: F) -> Result<PendingFile, ImageError>
where
    E: Display,
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
{
    let file_name = path
        .file_name()
        .ok_or_else(|| write_err(path, "path has no file name"))?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };

    // Create a fresh temporary file (create_new: never reuse or clobber).
    let (temp_path, file) = {
        let mut attempt = 0;
        loop {
            let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut temp_name = std::ffi::OsString::from(".");
            temp_name.push(file_name);
            temp_name.push(format!(".tmp-{}-{n}", std::process::id()));
            let temp_path = dir.join(temp_name);
            match File::options()
                .write(true)
                .create_new(true)
                .open(&temp_path)
            {
                Ok(file) => break (temp_path, file),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                    attempt += 1;
                }
                Err(e) => {
                    return Err(write_err(
                        path,
                        format!("cannot create temporary file in '{}': {e}", dir.display()),
                    ));
                }
            }
        }
    };
    let guard = TempGuard {
        path: temp_path,
        armed: true,
    };

    let mut writer = BufWriter::new(file);
    write(&mut writer).map_err(|e| write_err(path, e.to_string()))?;
    let file = writer
        .into_inner()
        .map_err(|e| write_err(path, e.error().to_string()))?;
    file.sync_all()
        .map_err(|e| write_err(path, e.to_string()))?;
    drop(file);
    Ok(PendingFile {
        guard,
        target: path.to_path_buf(),
        dir: dir.to_path_buf(),
    })
}

/// Writes a render, format by extension (`.png`, `.exr`, `.pfm`),
/// atomically.
///
/// * `.png`: 8-bit RGB, each channel [`encode_srgb8`] (clamp, sRGB OETF,
///   round); an `sRGB` chunk; each metadata pair as a `tEXt` chunk (`iTXt`,
///   UTF-8, when the value is not Latin-1). Layers are ignored. Keys must be
///   PNG keywords: 1–79 Latin-1 characters, printable, no leading, trailing
///   or double spaces.
/// * `.exr`: linear `f32`, see the module docs for channel and attribute
///   names. Keys must be non-empty, without NUL, at most 255 bytes.
/// * `.pfm`: `PF`, little-endian (scale `-1.0`), rows bottom-to-top;
///   layers and metadata are ignored.
///
/// The extension is matched case-insensitively; anything else is
/// [`ImageError::UnsupportedFormat`]. The image (pixel and layer data
/// lengths, sizes up to [`MAX_PIXELS`], names, duplicate keys) is validated
/// before anything is created on disk; the file itself is written with
/// [`write_atomic`].
pub fn write_output(path: &Path, image: &OutputImage) -> Result<(), ImageError> {
    output_pending(path, image)?.commit()
}

/// Writes several outputs (a render and its AOV sidecar): every file is
/// encoded and written whole to its temporary name first, and only when all
/// of them are written are they renamed over their targets, the first file
/// (the main image) last. An error while encoding or writing any of them,
/// or a target that has become a folder meanwhile, leaves every target as
/// it was. (The renames are separate steps: should one fail after another
/// succeeded, e.g. on a full-disk metadata error, the sidecar may be new
/// while the main image is not.)
pub fn write_outputs(files: &[(PathBuf, OutputImage)]) -> Result<(), ImageError> {
    let pending = files
        .iter()
        .map(|(path, image)| output_pending(path, image))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(p) = pending.iter().find(|p| p.target.is_dir()) {
        return Err(write_err(&p.target, "is a folder, not a file name"));
    }
    for p in pending.into_iter().rev() {
        p.commit()?;
    }
    Ok(())
}

/// [`write_output`] up to the rename.
fn output_pending(path: &Path, image: &OutputImage) -> Result<PendingFile, ImageError> {
    let format = Format::from_extension(path).ok_or_else(|| ImageError::UnsupportedFormat {
        path: path.to_path_buf(),
    })?;
    validate_rgb(&image.rgb).map_err(|m| write_err(path, m))?;
    validate_metadata_keys(&image.metadata).map_err(|m| write_err(path, m))?;
    match format {
        Format::Png => {
            let texts = png_text_chunks(&image.metadata).map_err(|m| write_err(path, m))?;
            let data: Vec<u8> = image
                .rgb
                .pixels
                .iter()
                .flat_map(|p| [encode_srgb8(p.x), encode_srgb8(p.y), encode_srgb8(p.z)])
                .collect();
            write_pending(path, |w| {
                write_png(w, image.rgb.width, image.rgb.height, &data, &texts)
            })
        }
        Format::Exr => {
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
        Format::Pfm => write_pending(path, |w| write_pfm(w, &image.rgb)),
    }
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

fn validate_rgb(rgb: &RgbImage) -> Result<(), String> {
    check_size(u64::from(rgb.width), u64::from(rgb.height))?;
    let n = rgb.width as usize * rgb.height as usize;
    if rgb.pixels.len() != n {
        return Err(format!(
            "image is {}×{} but has {} pixels (expected {n})",
            rgb.width,
            rgb.height,
            rgb.pixels.len()
        ));
    }
    Ok(())
}

fn validate_metadata_keys(metadata: &[(String, String)]) -> Result<(), String> {
    for (i, (key, _)) in metadata.iter().enumerate() {
        if key.is_empty() {
            return Err("empty metadata key".to_string());
        }
        if metadata[..i].iter().any(|(k, _)| k == key) {
            return Err(format!("duplicate metadata key '{key}'"));
        }
    }
    Ok(())
}

/// A PNG text chunk to write.
enum PngText {
    Latin1(String, String),
    Utf8(String, String),
}

fn png_text_chunks(metadata: &[(String, String)]) -> Result<Vec<PngText>, String> {
    let is_latin1 = |s: &str| s.chars().all(|c| (c as u32) <= 0xff && c != '\0');
    metadata
        .iter()
        .map(|(key, value)| {
            let printable = key
                .chars()
                .all(|c| matches!(c as u32, 0x20..=0x7e | 0xa1..=0xff));
            if key.chars().count() > 79
                || !printable
                || key.starts_with(' ')
                || key.ends_with(' ')
                || key.contains("  ")
            {
                return Err(format!(
                    "metadata key '{key}' is not a valid PNG keyword \
                     (1-79 printable Latin-1 characters, no leading, trailing or double spaces)"
                ));
            }
            if value.contains('\0') {
                return Err(format!("metadata value for '{key}' contains NUL"));
            }
            Ok(if is_latin1(value) {
                PngText::Latin1(key.clone(), value.clone())
            } else {
                PngText::Utf8(key.clone(), value.clone())
            })
        })
        .collect()
}

fn write_png(
    w: &mut BufWriter<File>,
    width: u32,
    height: u32,
    data: &[u8],
    texts: &[PngText],
) -> Result<(), png::EncodingError> {
    let mut encoder = png::Encoder::new(&mut *w, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    for text in texts {
        match text {
            PngText::Latin1(k, v) => encoder.add_text_chunk(k.clone(), v.clone())?,
            PngText::Utf8(k, v) => encoder.add_itxt_chunk(k.clone(), v.clone())?,
        }
    }
    let mut writer = encoder.write_header()?;
    writer.write_image_data(data)?;
    writer.finish()
}

fn write_pfm(w: &mut BufWriter<File>, rgb: &RgbImage) -> std::io::Result<()> {
    write!(w, "PF\n{} {}\n-1.0\n", rgb.width, rgb.height)?;
    let width = rgb.width as usize;
    let mut row = Vec::with_capacity(width * 12);
    for y in (0..rgb.height as usize).rev() {
        row.clear();
        for p in &rgb.pixels[y * width..(y + 1) * width] {
            for v in [p.x, p.y, p.z] {
                row.extend_from_slice(&v.to_le_bytes());
            }
        }
        w.write_all(&row)?;
    }
    Ok(())
}

/// One EXR image part with arbitrary channels, as written.
type ExrWriteImage =
    exr::image::Image<exr::image::Layer<exr::image::AnyChannels<exr::image::FlatSamples>>>;

/// Builds the EXR image (validating layers and metadata) without touching
/// the disk.
fn build_exr(image: &OutputImage) -> Result<ExrWriteImage, String> {
    use exr::image::{AnyChannel, AnyChannels, Encoding, FlatSamples};
    use exr::meta::attribute::AttributeValue;
    use exr::meta::header::LayerAttributes;

    let rgb = &image.rgb;
    let n = rgb.pixels.len();
    let check_name = |what: &str, name: &str| -> Result<(), String> {
        if name.is_empty() || name.len() > 255 || name.contains('\0') {
            Err(format!(
                "{what} '{name}' must be 1-255 bytes without NUL characters"
            ))
        } else {
            Ok(())
        }
    };

    let mut planes: Vec<(String, Vec<f32>)> = vec![
        ("R".into(), rgb.pixels.iter().map(|p| p.x).collect()),
        ("G".into(), rgb.pixels.iter().map(|p| p.y).collect()),
        ("B".into(), rgb.pixels.iter().map(|p| p.z).collect()),
    ];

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
    Ok(exr::image::Image::from_layer(layer))
}

/// Checks, before a long render, that `path` has a supported extension,
/// is not a folder, and that its folder exists.
pub fn check_output_path(path: &Path) -> Result<(), ImageError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "png" | "exr" | "pfm") {
        return Err(ImageError::UnsupportedFormat {
            path: path.to_path_buf(),
        });
    }
    let text = path.as_os_str().to_string_lossy();
    if path.is_dir() {
        return Err(write_err(path, "is a folder, not a file name"));
    }
    if text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) {
        return Err(write_err(
            path,
            "ends with a path separator (a folder name, not a file name)",
        ));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(ImageError::Write {
            path: path.to_path_buf(),
            message: format!("folder '{}' does not exist", dir.display()),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, empty directory for one test.
    fn test_dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("dofray-image-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Files in `dir` that look like leftover temporary files.
    fn temp_leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect()
    }

    fn test_rgb(width: u32, height: u32) -> RgbImage {
        let pixels = (0..width * height)
            .map(|i| {
                let (x, y) = ((i % width) as f32, (i / width) as f32);
                Vec3::new(
                    x / width as f32,
                    y / height as f32,
                    ((x * 7.0 + y * 3.0) % 11.0) / 10.0,
                )
            })
            .collect();
        RgbImage {
            width,
            height,
            pixels,
        }
    }

    fn output(rgb: RgbImage) -> OutputImage {
        OutputImage {
            rgb,
            layers: Vec::new(),
            metadata: Vec::new(),
        }
    }

    /// Encodes raw samples as a PNG file with the `png` crate.
    fn write_test_png(
        path: &Path,
        width: u32,
        height: u32,
        color: png::ColorType,
        depth: png::BitDepth,
        palette: Option<&[u8]>,
        data: &[u8],
    ) {
        let file = File::create(path).unwrap();
        let mut encoder = png::Encoder::new(BufWriter::new(file), width, height);
        encoder.set_color(color);
        encoder.set_depth(depth);
        if let Some(palette) = palette {
            encoder.set_palette(palette.to_vec());
        }
        let mut writer = encoder.write_header().unwrap();
        writer.write_image_data(data).unwrap();
        writer.finish().unwrap();
    }

    fn lin8(v: u8) -> f32 {
        srgb_to_linear(f32::from(v) / 255.0)
    }

    fn lin16(v: u16) -> f32 {
        srgb_to_linear(f32::from(v) / 65535.0)
    }

    // ----- sRGB -------------------------------------------------------------

    #[test]
    fn srgb_all_8bit_codes_round_trip() {
        for code in 0..=255u8 {
            let linear = srgb_to_linear(f32::from(code) / 255.0);
            assert_eq!(encode_srgb8(linear), code, "code {code}");
            let back = linear_to_srgb(linear) * 255.0;
            assert!((back - f32::from(code)).abs() < 1e-3, "code {code}: {back}");
        }
    }

    #[test]
    fn srgb_formulas_and_clamping() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-7);
        assert!((srgb_to_linear(0.04045) - 0.04045 / 12.92).abs() < 1e-9);
        let expected = ((0.5f64 + 0.055) / 1.055).powf(2.4) as f32;
        assert_eq!(srgb_to_linear(0.5), expected);
        assert!((linear_to_srgb(0.0031308) - 0.0031308 * 12.92).abs() < 1e-7);
        assert!((linear_to_srgb(0.18) - 0.461_356).abs() < 1e-5);
        assert_eq!(encode_srgb8(-1.0), 0);
        assert_eq!(encode_srgb8(f32::NAN), 0);
        assert_eq!(encode_srgb8(7.5), 255);
        assert_eq!(encode_srgb8(f32::INFINITY), 255);
    }

    // ----- PNG --------------------------------------------------------------

    #[test]
    fn png_write_load_round_trip_within_quantization() {
        let dir = test_dir("png-round-trip");
        let path = dir.join("out.png");
        let mut image = output(test_rgb(17, 9));
        image.rgb.pixels[0] = Vec3::new(-0.5, 2.0, f32::NAN); // clamped
        image.metadata = vec![
            ("Software".into(), "dofray".into()),
            ("dofray.spp".into(), "64".into()),
            ("lens".into(), "50 mm ƒ/1.8".into()), // not Latin-1: iTXt
        ];
        image.layers.push(Layer {
            name: "depth".into(),
            channels: vec!["Z".into()],
            data: vec![1.0; 17 * 9],
        });
        write_output(&path, &image).unwrap();
        let loaded = load_image(&path).unwrap();
        assert_eq!((loaded.width, loaded.height), (17, 9));
        for (i, (got, want)) in loaded.pixels.iter().zip(&image.rgb.pixels).enumerate() {
            for c in 0..3 {
                let expected = lin8(encode_srgb8(want[c]));
                assert_eq!(got[c], expected, "pixel {i} channel {c}");
                if (0.0..=1.0).contains(&want[c]) {
                    let error = (linear_to_srgb(got[c]) - linear_to_srgb(want[c])).abs();
                    assert!(error <= 0.5 / 255.0 + 1e-6, "pixel {i}: {error}");
                }
            }
        }
        assert_eq!(loaded.pixels[0], Vec3::new(0.0, 1.0, 0.0));

        // The metadata are in text chunks.
        let bytes = std::fs::read(&path).unwrap();
        let reader = png::Decoder::new(Cursor::new(&bytes[..]))
            .read_info()
            .unwrap();
        let info = reader.info();
        let latin1: Vec<(String, String)> = info
            .uncompressed_latin1_text
            .iter()
            .map(|t| (t.keyword.clone(), t.text.clone()))
            .collect();
        assert_eq!(
            latin1,
            vec![
                ("Software".to_string(), "dofray".to_string()),
                ("dofray.spp".to_string(), "64".to_string())
            ]
        );
        assert_eq!(info.utf8_text.len(), 1);
        assert_eq!(info.utf8_text[0].keyword, "lens");
        assert_eq!(info.utf8_text[0].get_text().unwrap(), "50 mm ƒ/1.8");
        assert!(info.srgb.is_some());
        assert!(temp_leftovers(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn png_decodes_grey_alpha_16bit_and_palette() {
        use png::{BitDepth, ColorType};
        let dir = test_dir("png-decode");
        let path = dir.join("in.png");

        // 8-bit grey, 2×2.
        write_test_png(
            &path,
            2,
            2,
            ColorType::Grayscale,
            BitDepth::Eight,
            None,
            &[0, 64, 128, 255],
        );
        let img = load_image(&path).unwrap();
        assert_eq!((img.width, img.height), (2, 2));
        let expected: Vec<Vec3> = [0u8, 64, 128, 255]
            .iter()
            .map(|&v| Vec3::splat(lin8(v)))
            .collect();
        assert_eq!(img.pixels, expected);

        // 16-bit grey, 2×1 (big-endian samples).
        write_test_png(
            &path,
            2,
            1,
            ColorType::Grayscale,
            BitDepth::Sixteen,
            None,
            &[0x12, 0x34, 0xff, 0xff],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(
            img.pixels,
            vec![Vec3::splat(lin16(0x1234)), Vec3::splat(1.0)]
        );

        // 8-bit grey + alpha: alpha dropped.
        write_test_png(
            &path,
            2,
            1,
            ColorType::GrayscaleAlpha,
            BitDepth::Eight,
            None,
            &[10, 0, 200, 99],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(
            img.pixels,
            vec![Vec3::splat(lin8(10)), Vec3::splat(lin8(200))]
        );

        // 16-bit grey + alpha.
        write_test_png(
            &path,
            1,
            1,
            ColorType::GrayscaleAlpha,
            BitDepth::Sixteen,
            None,
            &[0x80, 0x00, 0x00, 0x00],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(img.pixels, vec![Vec3::splat(lin16(0x8000))]);

        // 8-bit RGB, 1×2: rows top to bottom.
        write_test_png(
            &path,
            1,
            2,
            ColorType::Rgb,
            BitDepth::Eight,
            None,
            &[255, 0, 0, 1, 2, 3],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(
            img.pixels,
            vec![
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(lin8(1), lin8(2), lin8(3))
            ]
        );

        // 16-bit RGBA.
        write_test_png(
            &path,
            1,
            1,
            ColorType::Rgba,
            BitDepth::Sixteen,
            None,
            &[0x00, 0x01, 0x40, 0x00, 0xff, 0xfe, 0x12, 0x34],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(
            img.pixels,
            vec![Vec3::new(lin16(1), lin16(0x4000), lin16(0xfffe))]
        );

        // 8-bit RGBA.
        write_test_png(
            &path,
            1,
            1,
            ColorType::Rgba,
            BitDepth::Eight,
            None,
            &[5, 6, 7, 0],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(img.pixels, vec![Vec3::new(lin8(5), lin8(6), lin8(7))]);

        // 2-bit palette, 3×1.
        let palette = [255, 0, 0, 0, 255, 0, 10, 20, 30];
        write_test_png(
            &path,
            3,
            1,
            ColorType::Indexed,
            BitDepth::Two,
            Some(&palette),
            &[0b1001_0000],
        );
        let img = load_image(&path).unwrap();
        assert_eq!(
            img.pixels,
            vec![
                Vec3::new(lin8(10), lin8(20), lin8(30)),
                Vec3::new(0.0, 1.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0)
            ]
        );

        // 1-bit grey, 9×1 (row padded to 2 bytes).
        write_test_png(
            &path,
            9,
            1,
            ColorType::Grayscale,
            BitDepth::One,
            None,
            &[0b1010_0000, 0b1000_0000],
        );
        let img = load_image(&path).unwrap();
        let bits = [1, 0, 1, 0, 0, 0, 0, 0, 1];
        let expected: Vec<Vec3> = bits.iter().map(|&b| Vec3::splat(b as f32)).collect();
        assert_eq!(img.pixels, expected);
        let _ = std::fs::remove_dir_all(&dir);
    }

    // ----- EXR --------------------------------------------------------------

    fn exr_test_image() -> OutputImage {
        let mut rgb = test_rgb(5, 3);
        rgb.pixels[1] = Vec3::new(-3.25, 65504.0 * 4.0, 1e-30);
        rgb.pixels[2] = Vec3::new(f32::INFINITY, f32::MIN_POSITIVE, -0.0);
        let n = 15;
        let ramp = |k: f32| (0..n).map(|i| i as f32 * k + 0.125).collect::<Vec<f32>>();
        OutputImage {
            rgb,
            layers: vec![
                Layer {
                    name: "depth".into(),
                    channels: vec!["Z".into()],
                    data: ramp(1.5),
                },
                Layer {
                    name: "normal".into(),
                    channels: vec!["X".into(), "Y".into(), "Z".into()],
                    data: (0..3 * n).map(|i| (i as f32).sin()).collect(),
                },
                // Non-alphabetical channel order must survive.
                Layer {
                    name: "albedo".into(),
                    channels: vec!["R".into(), "G".into(), "B".into()],
                    data: (0..3 * n).map(|i| i as f32 / 45.0).collect(),
                },
                Layer {
                    name: "coc".into(),
                    channels: vec!["Y".into()],
                    data: ramp(-0.25),
                },
                Layer {
                    name: "mask".into(),
                    channels: vec![String::new()],
                    data: ramp(0.5),
                },
            ],
            metadata: vec![
                ("dofray.version".into(), "0.1.0".into()),
                ("aperture".into(), "f/2.8".into()), // clashes with a standard name
                ("owner".into(), "render farm".into()),
                ("comments".into(), "ünïcödé ✓".into()),
                ("channels".into(), "reserved too".into()),
                (
                    "a long metadata key that exceeds thirty-one bytes".into(),
                    String::new(),
                ),
            ],
        }
    }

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

    // ----- PFM --------------------------------------------------------------

    #[test]
    fn pfm_round_trip_is_exact_and_keeps_orientation() {
        let dir = test_dir("pfm");
        let path = dir.join("out.Pfm");
        let mut rgb = test_rgb(2, 3);
        rgb.pixels[0] = Vec3::new(100.0, -2.5, f32::INFINITY); // top-left
        rgb.pixels[4] = Vec3::new(0.1, 0.2, 0.3); // bottom-left
        write_output(&path, &output(rgb.clone())).unwrap();
        assert_eq!(load_image(&path).unwrap(), rgb);

        let bytes = std::fs::read(&path).unwrap();
        let header = b"PF\n2 3\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        assert_eq!(bytes.len(), header.len() + 2 * 3 * 12);
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        assert_eq!(first, 0.1, "the file starts with the bottom row");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn pfm_reads_big_endian_and_grey() {
        let dir = test_dir("pfm-read");
        let path = dir.join("in.pfm");
        // Grey, big-endian (positive scale), 1×2: file rows bottom first.
        let mut bytes = b"Pf\n1 2\n1.0\n".to_vec();
        bytes.extend_from_slice(&0.75f32.to_be_bytes()); // bottom
        bytes.extend_from_slice(&(-4.0f32).to_be_bytes()); // top
        std::fs::write(&path, &bytes).unwrap();
        let img = load_image(&path).unwrap();
        assert_eq!(img.pixels, vec![Vec3::splat(-4.0), Vec3::splat(0.75)]);

        // Colour, big-endian, odd whitespace, scale magnitude ignored.
        let mut bytes = b"PF  1\r\n1   2.5\n".to_vec();
        for v in [1.0f32, 2.0, 3.0] {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(
            load_image(&path).unwrap().pixels,
            vec![Vec3::new(1.0, 2.0, 3.0)]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    // ----- Errors -----------------------------------------------------------

    fn assert_read_error(path: &Path, needle: &str) {
        match load_image(path) {
            Err(ImageError::Read { path: p, message }) => {
                assert_eq!(p, path);
                assert!(
                    message.contains(needle),
                    "'{message}' should mention '{needle}'"
                );
                let display = ImageError::Read { path: p, message }.to_string();
                assert!(display.contains(&path.display().to_string()));
            }
            other => panic!(
                "expected a read error for {}, got {other:?}",
                path.display()
            ),
        }
    }

    #[test]
    fn read_errors_name_file_and_cause() {
        let dir = test_dir("read-errors");
        assert_read_error(&dir.join("missing.png"), "");
        assert!(
            load_image(&dir.join("missing.png"))
                .unwrap_err()
                .to_string()
                .contains("missing.png")
        );

        let path = dir.join("empty.exr");
        std::fs::write(&path, b"").unwrap();
        assert_read_error(&path, "empty");

        let path = dir.join("garbage.png");
        std::fs::write(&path, b"definitely not a png").unwrap();
        assert_read_error(&path, "not a valid PNG");

        let path = dir.join("garbage.tga");
        std::fs::write(&path, b"definitely not an image").unwrap();
        assert!(matches!(
            load_image(&path),
            Err(ImageError::UnsupportedFormat { .. })
        ));

        let path = dir.join("zero.pfm");
        std::fs::write(&path, b"PF\n0 5\n-1.0\n").unwrap();
        assert_read_error(&path, "zero size");

        let path = dir.join("huge.pfm");
        std::fs::write(&path, b"PF\n100000 100000\n-1.0\n").unwrap();
        assert_read_error(&path, "2^26");

        let path = dir.join("short.pfm");
        std::fs::write(&path, b"PF\n2 2\n-1.0\n0123456789").unwrap();
        assert_read_error(&path, "truncated");

        let path = dir.join("badscale.pfm");
        std::fs::write(&path, b"PF\n1 1\nnan\n000000000000").unwrap();
        assert_read_error(&path, "scale");

        // PNG whose header claims 2^15 × 2^15 pixels.
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, 1 << 15, 1 << 15);
            encoder.set_color(png::ColorType::Rgb);
            let writer = encoder.write_header().unwrap();
            drop(writer);
        }
        let path = dir.join("huge.png");
        std::fs::write(&path, &bytes).unwrap();
        assert_read_error(&path, "2^26");

        // PNG whose header claims more data than the file can hold.
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, 8000, 8000);
            encoder.set_color(png::ColorType::Rgba);
            encoder.set_depth(png::BitDepth::Sixteen);
            let mut writer = encoder.write_header().unwrap();
            writer
                .write_chunk(png::chunk::IDAT, &[0x78, 0x9c, 0, 0])
                .unwrap();
            drop(writer);
        }
        let path = dir.join("bogus.png");
        std::fs::write(&path, &bytes).unwrap();
        assert_read_error(&path, "truncated");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Truncates and corrupts a valid file in many ways: loading must never
    /// panic, and truncation must be an error.
    fn mangle(path: &Path, reader: fn(&Path) -> bool) {
        let good = std::fs::read(path).unwrap();
        let mangled = path.with_file_name(format!(
            "mangled.{}",
            path.extension().unwrap().to_str().unwrap()
        ));
        let step = (good.len() / 97).max(1);
        for len in (0..good.len()).step_by(step) {
            std::fs::write(&mangled, &good[..len]).unwrap();
            assert!(
                !reader(&mangled),
                "{} truncated to {len} bytes loaded",
                path.display()
            );
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for i in 0..300 {
            let mut bytes = good.clone();
            for _ in 0..1 + i % 4 {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let at = (state as usize) % bytes.len();
                bytes[at] ^= (state >> 32) as u8 | 1;
            }
            std::fs::write(&mangled, &bytes).unwrap();
            let _ = reader(&mangled); // Ok or Err, but no panic
        }
    }

    #[test]
    fn corrupt_and_truncated_files_are_errors_not_panics() {
        let dir = test_dir("corrupt");
        let image = exr_test_image();
        let load_ok = |p: &Path| load_image(p).is_ok();
        for name in ["a.png", "a.exr", "a.pfm"] {
            let path = dir.join(name);
            write_output(&path, &image).unwrap();
            mangle(&path, load_ok);
        }
        mangle(&dir.join("a.exr"), |p| read_exr_layers(p).is_ok());
        let _ = std::fs::remove_dir_all(&dir);
    }

    // ----- Writing and atomicity --------------------------------------------

    #[test]
    fn unsupported_extension_is_rejected() {
        let dir = test_dir("unsupported");
        let image = output(test_rgb(2, 2));
        for name in ["out.jpg", "out", "out.png.bak", ".exr.txt"] {
            let path = dir.join(name);
            assert!(matches!(
                write_output(&path, &image),
                Err(ImageError::UnsupportedFormat { .. })
            ));
            assert!(!path.exists());
        }
        for name in ["UP.PNG", "up.Exr", "up.PFM"] {
            write_output(&dir.join(name), &image).unwrap();
            assert_eq!(load_image(&dir.join(name)).unwrap().width, 2);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn failed_writes_leave_existing_files_untouched() {
        let dir = test_dir("atomic");
        // Non-existent directory.
        let missing = dir.join("no-such-dir").join("out.png");
        let err = write_output(&missing, &output(test_rgb(2, 2))).unwrap_err();
        assert!(matches!(err, ImageError::Write { .. }), "{err}");
        assert!(err.to_string().contains("out.png"));

        for name in ["keep.png", "keep.exr", "keep.pfm"] {
            let path = dir.join(name);
            std::fs::write(&path, b"precious").unwrap();
            // Mismatched pixel count.
            let mut bad = output(test_rgb(4, 4));
            bad.rgb.pixels.pop();
            assert!(matches!(
                write_output(&path, &bad),
                Err(ImageError::Write { .. })
            ));
            // Zero size.
            let empty = output(RgbImage {
                width: 0,
                height: 3,
                pixels: vec![],
            });
            assert!(matches!(
                write_output(&path, &empty),
                Err(ImageError::Write { .. })
            ));
            // Invalid metadata.
            let mut bad = output(test_rgb(2, 2));
            bad.metadata = vec![("k".into(), "1".into()), ("k".into(), "2".into())];
            assert!(matches!(
                write_output(&path, &bad),
                Err(ImageError::Write { .. })
            ));
            assert_eq!(std::fs::read(&path).unwrap(), b"precious", "{name}");
        }
        // PNG keywords are restricted.
        let path = dir.join("keep.png");
        let mut bad = output(test_rgb(2, 2));
        bad.metadata = vec![("ƒ-number".into(), "1.8".into())];
        assert!(matches!(
            write_output(&path, &bad),
            Err(ImageError::Write { .. })
        ));
        bad.metadata = vec![("x".repeat(80), "1.8".into())];
        assert!(matches!(
            write_output(&path, &bad),
            Err(ImageError::Write { .. })
        ));
        assert_eq!(std::fs::read(&path).unwrap(), b"precious");

        // A failing callback leaves the target and no temporary file.
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err::<(), _>(std::io::Error::other("simulated failure"))
        })
        .unwrap_err();
        assert!(err.to_string().contains("simulated failure"));
        assert_eq!(std::fs::read(&path).unwrap(), b"precious");
        assert!(
            temp_leftovers(&dir).is_empty(),
            "{:?}",
            temp_leftovers(&dir)
        );

        // A successful write replaces the file.
        write_output(&path, &output(test_rgb(3, 1))).unwrap();
        assert_eq!(load_image(&path).unwrap().width, 3);
        write_atomic(&dir.join("plot.txt"), |w| w.write_all(b"hello")).unwrap();
        assert_eq!(std::fs::read(dir.join("plot.txt")).unwrap(), b"hello");
        assert!(temp_leftovers(&dir).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn write_outputs_writes_all_or_nothing() {
        let dir = test_dir("outputs-all-or-nothing");
        let (a, b) = (dir.join("a.png"), dir.join("a.aovs.exr"));
        std::fs::write(&a, b"precious").unwrap();
        // The second image cannot be written (an empty metadata key): the
        // first must not replace what was there.
        let mut bad = output(test_rgb(4, 3));
        bad.metadata.push((String::new(), "x".into()));
        let files = vec![(a.clone(), output(test_rgb(4, 3))), (b.clone(), bad)];
        assert!(write_outputs(&files).is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"precious");
        assert!(!b.exists());
        assert!(temp_leftovers(&dir).is_empty());
        // Both good: both written.
        let files = vec![
            (a.clone(), output(test_rgb(4, 3))),
            (b.clone(), output(test_rgb(4, 3))),
        ];
        write_outputs(&files).unwrap();
        assert_eq!(load_image(&a).unwrap().width, 4);
        assert_eq!(load_image(&b).unwrap().width, 4);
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

    #[test]
    fn write_atomic_rejects_paths_without_file_name() {
        for path in ["/", "..", "a/.."] {
            assert!(matches!(
                write_atomic(Path::new(path), |w| w.write_all(b"x")),
                Err(ImageError::Write { .. })
            ));
        }
    }
}
