//! Image files in and out: textures, environment maps and aperture images
//! are read into linear RGB; renders are written as PNG (8-bit sRGB),
//! EXR (linear float, with extra layers and header metadata) or PFM.
//! Every output file is written whole or not at all ([`crate::io::atomic`]).
//!
//! # Formats
//!
//! [`Format`] is the one list of file formats: its extensions, its name,
//! whether it carries layers and whether it is linear. Each format's codec
//! lives in its own file (`png.rs`, `exr.rs`, `pfm.rs`: magic bytes,
//! decoder, writer); a new format is a codec file plus a variant of
//! [`Format`] and its arms here.
//!
//! # Colour conventions
//!
//! All in-memory images are *linear* Rec.709/sRGB-primaries RGB, in
//! arbitrary scene-referred units (1.0 is nominal diffuse white). PNG files
//! are sRGB encoded: reading applies the sRGB EOTF
//! [`srgb::srgb_to_linear`], writing the inverse [`srgb::linear_to_srgb`]
//! (after clamping to `[0, 1]`). A render's PNG gets its display values
//! first through exposure and a tone curve ([`tonemap`], applied by
//! [`crate::render::output::output_files`]). EXR and PFM store the linear
//! values unchanged.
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

mod exr;
mod jpeg;
mod pfm;
mod png;
pub mod srgb;
pub mod tonemap;
pub mod window;

pub use self::exr::{WindowedImage, read_exr_layers, read_exr_windowed};
pub(crate) use self::png::write_rgb8 as write_png_rgb8;

use crate::io::ImageError;
use crate::io::atomic::{PendingFile, commit_all};
use crate::io::error::{read_err, write_err};
use glam::Vec3;
use std::path::{Path, PathBuf};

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

/// Metadata key of a crop render's window in the full image,
/// `X0,Y0,X1,Y1` (pixels, half-open, origin top-left); with
/// [`FULL_SIZE_KEY`], an EXR output's data window is the crop and its
/// display window the full image.
pub const CROP_KEY: &str = "dofray:crop";
/// Metadata key of the full image size of a crop render, `WxH` pixels.
pub const FULL_SIZE_KEY: &str = "dofray:full_size";

/// A crop window and the full image size `(width, height)`, pixels.
pub type CropWindow = (window::Window, (u32, u32));

/// The crop and full size an image's metadata record ([`CROP_KEY`],
/// [`FULL_SIZE_KEY`]), checked against its `width × height`: `None` when
/// it records neither, an error when they are malformed or disagree.
pub fn data_window(
    metadata: &[(String, String)],
    width: u32,
    height: u32,
) -> Result<Option<CropWindow>, String> {
    let get = |k: &str| metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let (crop, full) = match (get(CROP_KEY), get(FULL_SIZE_KEY)) {
        (None, None) => return Ok(None),
        (Some(c), Some(f)) => (c, f),
        _ => return Err(format!("{CROP_KEY} and {FULL_SIZE_KEY} go together")),
    };
    let w = window::Window::parse(crop).map_err(|e| format!("{CROP_KEY}: {e}"))?;
    let size = full
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .ok_or_else(|| format!("{FULL_SIZE_KEY} '{full}' is not WxH"))?;
    if w.is_empty() || !w.fits(size.0, size.1) || w.width() != width || w.height() != height {
        return Err(format!(
            "{CROP_KEY} {w} does not fit a {width}x{height} image inside {}x{}",
            size.0, size.1
        ));
    }
    Ok(Some((w, size)))
}

/// Largest image accepted for reading or writing, in pixels (`2^26`, e.g.
/// 8192 × 8192 or a 16384 × 4096 environment map; the largest render is the
/// same size). Decoded, such an image takes 0.8 GB (12 bytes per pixel);
/// the limit keeps a small compressed file from claiming tens of GB.
/// Larger sizes in a file header are refused.
pub const MAX_PIXELS: u64 = 1 << 26;

// ---------------------------------------------------------------------------
// Formats
// ---------------------------------------------------------------------------

/// The image file formats: the one list of them. Every caller that needs to
/// know the extensions, the set of formats or what a format can hold asks
/// here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// 8-bit sRGB, display-referred; metadata as text chunks.
    Png,
    /// 32-bit float, linear; extra layers and header metadata.
    Exr,
    /// 32-bit float, linear RGB only.
    Pfm,
}

impl Format {
    /// Every format, in the order of error messages (and of magic-byte
    /// sniffing).
    pub const ALL: [Format; 3] = [Format::Png, Format::Exr, Format::Pfm];

    /// Short upper-case name, as in "not a valid PNG file".
    pub fn name(self) -> &'static str {
        match self {
            Format::Png => "PNG",
            Format::Exr => "EXR",
            Format::Pfm => "PFM",
        }
    }

    /// File-name extensions, lower case, without the dot (matched
    /// case-insensitively); the first is the one to write.
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            Format::Png => &["png"],
            Format::Exr => &["exr"],
            Format::Pfm => &["pfm"],
        }
    }

    /// The extension to write ([`Format::extensions`]'s first).
    pub fn extension(self) -> &'static str {
        self.extensions()[0]
    }

    /// Whether the format carries extra layers (AOVs) besides the beauty
    /// image; outputs of the other formats get a sidecar
    /// ([`crate::render::output::sidecar_path`]).
    pub fn has_layers(self) -> bool {
        match self {
            Format::Exr => true,
            Format::Png | Format::Pfm => false,
        }
    }

    /// Whether the format stores linear scene-referred values unclipped
    /// (usable as a reference image); `false`: display-referred 8-bit,
    /// tone-mapped and clipped.
    pub fn is_linear(self) -> bool {
        match self {
            Format::Exr | Format::Pfm => true,
            Format::Png => false,
        }
    }

    /// Format from the (case-insensitive) extension of `path`.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Format::ALL
            .into_iter()
            .find(|f| f.extensions().contains(&ext.as_str()))
    }

    /// Format from the file's magic bytes.
    pub fn sniff(bytes: &[u8]) -> Option<Format> {
        Format::ALL.into_iter().find(|f| f.has_magic(bytes))
    }

    /// Every extension of every format, as in error messages: ".png, .exr
    /// or .pfm".
    pub fn extension_list() -> String {
        or_list(
            Format::ALL
                .iter()
                .flat_map(|f| f.extensions())
                .map(|e| format!(".{e}"))
                .collect(),
        )
    }

    /// The names of the formats for which `pred` holds, as in error
    /// messages: `Format::names(Format::is_linear)` is "EXR or PFM".
    pub fn names(pred: impl Fn(Format) -> bool) -> String {
        or_list(
            Format::ALL
                .into_iter()
                .filter(|&f| pred(f))
                .map(|f| f.name().to_string())
                .collect(),
        )
    }

    fn has_magic(self, bytes: &[u8]) -> bool {
        match self {
            Format::Png => png::has_magic(bytes),
            Format::Exr => exr::has_magic(bytes),
            Format::Pfm => pfm::has_magic(bytes),
        }
    }

    fn decode(self, bytes: &[u8]) -> Result<RgbImage, String> {
        match self {
            Format::Png => png::decode(bytes),
            Format::Exr => exr::decode(bytes),
            Format::Pfm => pfm::decode(bytes),
        }
    }

    /// Encodes and writes `image` to its temporary file (validated first).
    fn write(self, path: &Path, image: &OutputImage) -> Result<PendingFile, ImageError> {
        match self {
            Format::Png => png::write(path, image),
            Format::Exr => exr::write(path, image),
            Format::Pfm => pfm::write(path, image),
        }
    }
}

/// `a`, `a or b`, `a, b or c`.
fn or_list(mut items: Vec<String>) -> String {
    match items.pop() {
        None => String::new(),
        Some(last) if items.is_empty() => last,
        Some(last) => format!("{} or {last}", items.join(", ")),
    }
}

// ---------------------------------------------------------------------------
// Reading and writing
// ---------------------------------------------------------------------------

/// Reads PNG (8/16-bit grey, grey+alpha, RGB, RGBA; sRGB decoded to
/// linear), JPEG (8-bit, sRGB decoded to linear; input only), EXR (linear) or PFM (linear) into linear RGB. Alpha is dropped.
///
/// The format is recognised by the file's magic bytes (the extension only
/// matters for the error message when they are not recognised).
///
/// * PNG: palette, low bit depths and `tRNS` are expanded; every sample is
///   decoded with the exact sRGB EOTF ([`srgb::srgb_to_linear`]) from `v/255` or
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
        None if jpeg::has_magic(&bytes) => {
            let decoded = catch_decoder_panic(|| jpeg::decode(&bytes));
            return decoded.map_err(|message| read_err(path, format!("JPEG data: {message}")));
        }
        None => {
            return match Format::from_path(path) {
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
    let decoded = catch_decoder_panic(|| format.decode(&bytes));
    decoded.map_err(|message| read_err(path, format!("{} data: {message}", format.name())))
}

/// The metadata a PNG (its text chunks) or EXR (its string attributes)
/// file records; `None` for a format without metadata (PFM) or a file that
/// does not read.
pub fn read_text_metadata(path: &Path) -> Option<Vec<(String, String)>> {
    let bytes = std::fs::read(path).ok()?;
    match Format::sniff(&bytes)? {
        Format::Png => {
            catch_decoder_panic(|| png::text_chunks(&bytes).ok_or_else(String::new)).ok()
        }
        Format::Exr => exr::read_exr_layers(path).ok().map(|o| o.metadata),
        Format::Pfm => None,
    }
}

/// Decodes an image held in memory (PNG or JPEG, by its magic bytes) into
/// linear RGB, as [`load_image`] does for a file: for images embedded in
/// other files (glTF buffers and data URIs). The error says what is wrong,
/// without a file name.
pub fn decode_image_bytes(bytes: &[u8]) -> Result<RgbImage, String> {
    if jpeg::has_magic(bytes) {
        catch_decoder_panic(|| jpeg::decode(bytes)).map_err(|m| format!("JPEG data: {m}"))
    } else if png::has_magic(bytes) {
        catch_decoder_panic(|| png::decode(bytes)).map_err(|m| format!("PNG data: {m}"))
    } else {
        Err("not a PNG or JPEG image (unrecognised header)".to_string())
    }
}

/// Writes a render atomically, in the [`Format`] of its extension
/// ([`Format::from_path`]).
///
/// * `.png`: 8-bit RGB, each channel [`srgb::encode_srgb8`] (clamp, sRGB OETF,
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
/// [`crate::io::atomic::write_pending`].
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
    commit_all(pending)
}

/// [`write_output`] up to the rename.
fn output_pending(path: &Path, image: &OutputImage) -> Result<PendingFile, ImageError> {
    let format = Format::from_path(path).ok_or_else(|| ImageError::UnsupportedFormat {
        path: path.to_path_buf(),
    })?;
    validate_rgb(&image.rgb).map_err(|m| write_err(path, m))?;
    validate_metadata_keys(&image.metadata).map_err(|m| write_err(path, m))?;
    format.write(path, image)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_util::{exr_test_image, output, temp_leftovers, test_dir, test_rgb};

    #[test]
    fn formats_know_their_extensions_and_kinds() {
        assert_eq!(Format::extension_list(), ".png, .exr or .pfm");
        assert_eq!(Format::names(Format::is_linear), "EXR or PFM");
        assert_eq!(Format::names(|f| !f.is_linear()), "PNG");
        assert_eq!(
            ImageError::UnsupportedFormat {
                path: "x.tga".into()
            }
            .to_string(),
            "unsupported image format for 'x.tga' (expected .png, .exr or .pfm)"
        );
        for f in Format::ALL {
            let path = PathBuf::from(format!("a/b.{}", f.extension().to_uppercase()));
            assert_eq!(Format::from_path(&path), Some(f));
        }
        assert_eq!(Format::from_path(Path::new("x.jpg")), None);
        assert_eq!(Format::from_path(Path::new("png")), None);
        let layered: Vec<Format> = Format::ALL.into_iter().filter(|f| f.has_layers()).collect();
        assert_eq!(layered, [Format::Exr]);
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
            let mut encoder = ::png::Encoder::new(&mut bytes, 1 << 15, 1 << 15);
            encoder.set_color(::png::ColorType::Rgb);
            let writer = encoder.write_header().unwrap();
            drop(writer);
        }
        let path = dir.join("huge.png");
        std::fs::write(&path, &bytes).unwrap();
        assert_read_error(&path, "2^26");

        // PNG whose header claims more data than the file can hold.
        let mut bytes = Vec::new();
        {
            let mut encoder = ::png::Encoder::new(&mut bytes, 8000, 8000);
            encoder.set_color(::png::ColorType::Rgba);
            encoder.set_depth(::png::BitDepth::Sixteen);
            let mut writer = encoder.write_header().unwrap();
            writer
                .write_chunk(::png::chunk::IDAT, &[0x78, 0x9c, 0, 0])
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

    // ----- Writing ------------------------------------------------------------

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

        // A successful write replaces the file.
        write_output(&path, &output(test_rgb(3, 1))).unwrap();
        assert_eq!(load_image(&path).unwrap().width, 3);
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
}
