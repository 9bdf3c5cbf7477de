//! PNG: read 8/16-bit grey, grey+alpha, RGB, RGBA and palette files (sRGB
//! decoded to linear); write 8-bit sRGB RGB with the metadata as text
//! chunks.

use super::srgb::{encode_srgb8, srgb_to_linear};
use super::{OutputImage, RgbImage, check_size};
use crate::io::ImageError;
use crate::io::atomic::{PendingFile, write_atomic, write_pending};
use crate::io::error::write_err;
use glam::Vec3;
use rayon::prelude::*;
use std::fs::File;
use std::io::{BufWriter, Cursor};
use std::path::Path;

/// Whether `bytes` start with the PNG signature.
pub(super) fn has_magic(bytes: &[u8]) -> bool {
    const PNG_MAGIC: &[u8] = &[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    bytes.starts_with(PNG_MAGIC)
}

/// The text chunks (`tEXt`, `zTXt`, `iTXt`) of a PNG file held in memory,
/// in file order, as (keyword, text); `None` when the header does not
/// decode.
pub(super) fn text_chunks(bytes: &[u8]) -> Option<Vec<(String, String)>> {
    let decoder = png::Decoder::new(Cursor::new(bytes));
    let reader = decoder.read_info().ok()?;
    let info = reader.info();
    let mut out: Vec<(String, String)> = info
        .uncompressed_latin1_text
        .iter()
        .map(|t| (t.keyword.clone(), t.text.clone()))
        .collect();
    for t in &info.utf8_text {
        if let Ok(text) = t.get_text() {
            out.push((t.keyword.clone(), text));
        }
    }
    Some(out)
}

/// Decodes a PNG file held in memory into linear RGB.
pub(super) fn decode(bytes: &[u8]) -> Result<RgbImage, String> {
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

/// Writes `image` as 8-bit sRGB PNG to its temporary file (see
/// [`super::write_output`]): each channel [`encode_srgb8`]; an `sRGB`
/// chunk; each metadata pair as a `tEXt` chunk (`iTXt` when the value is
/// not Latin-1); layers are ignored.
pub(super) fn write(path: &Path, image: &OutputImage) -> Result<PendingFile, ImageError> {
    let texts = png_text_chunks(&image.metadata).map_err(|m| write_err(path, m))?;
    // Per pixel, so the same whatever the threads.
    let mut data = vec![0u8; 3 * image.rgb.pixels.len()];
    data.par_chunks_mut(3)
        .zip(image.rgb.pixels.par_iter())
        .for_each(|(d, p)| {
            d.copy_from_slice(&[encode_srgb8(p.x), encode_srgb8(p.y), encode_srgb8(p.z)])
        });
    write_pending(path, |w| {
        write_png(w, image.rgb.width, image.rgb.height, &data, &texts)
    })
}

/// Writes 8-bit sRGB-encoded RGB samples (`width·height·3` bytes, rows top
/// to bottom) as a PNG file, atomically, with no text chunks: for pictures
/// drawn directly in display values (plots).
pub(crate) fn write_rgb8(
    path: &Path,
    width: u32,
    height: u32,
    data: &[u8],
) -> Result<(), ImageError> {
    write_atomic(path, |w| write_png(w, width, height, data, &[]))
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

#[cfg(test)]
mod tests {
    use super::super::srgb::linear_to_srgb;
    use super::super::{Layer, load_image, write_output};
    use super::*;
    use crate::io::test_util::{output, temp_leftovers, test_dir, test_rgb};

    pub(crate) fn write_test_png(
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
    fn png_decodes_grey_and_grey_alpha() {
        use png::{BitDepth, ColorType};
        let dir = test_dir("png-decode-grey");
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

        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn png_decodes_rgb_and_rgba() {
        use png::{BitDepth, ColorType};
        let dir = test_dir("png-decode-rgb");
        let path = dir.join("in.png");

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

        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn png_decodes_palette_and_low_bit_depths() {
        use png::{BitDepth, ColorType};
        let dir = test_dir("png-decode-palette");
        let path = dir.join("in.png");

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
}
