//! PFM (portable float map): read `PF` (RGB) and `Pf` (grey) in either
//! byte order; write `PF`, little-endian, rows bottom to top.

use super::{OutputImage, RgbImage, check_size};
use crate::io::ImageError;
use crate::io::atomic::{PendingFile, write_pending};
use glam::Vec3;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Whether `bytes` start with `PF` or `Pf` and a whitespace byte.
pub(super) fn has_magic(bytes: &[u8]) -> bool {
    (bytes.starts_with(b"PF") || bytes.starts_with(b"Pf"))
        && bytes.get(2).is_some_and(u8::is_ascii_whitespace)
}

/// The header of a PFM file.
struct Header {
    /// 3 (`PF`) or 1 (`Pf`).
    channels: usize,
    width: u64,
    height: u64,
    /// A negative scale: little-endian samples.
    little_endian: bool,
    /// Where the pixel data start.
    data_at: usize,
}

/// Parses `magic width height scale` (whitespace-separated; exactly one
/// whitespace byte follows the scale).
fn parse_header(bytes: &[u8]) -> Result<Header, String> {
    let channels = match &bytes[..2.min(bytes.len())] {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err("missing 'PF'/'Pf' magic".to_string()),
    };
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
    Ok(Header {
        channels,
        width,
        height,
        little_endian: scale < 0.0,
        data_at: pos + 1,
    })
}

/// Decodes a PFM file held in memory (see [`super::load_image`]).
pub(super) fn decode(bytes: &[u8]) -> Result<RgbImage, String> {
    let Header {
        channels,
        width,
        height,
        little_endian,
        data_at,
    } = parse_header(bytes)?;
    let data = &bytes[data_at..];
    check_size(width, height)?;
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

/// Writes `image`'s RGB as PFM to its temporary file (see
/// [`super::write_output`]); layers and metadata are ignored.
pub(super) fn write(path: &Path, image: &OutputImage) -> Result<PendingFile, ImageError> {
    write_pending(path, |w| write_pfm(w, &image.rgb))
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

#[cfg(test)]
mod tests {
    use super::super::{load_image, write_output};
    use super::*;
    use crate::io::test_util::{output, test_dir, test_rgb};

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
}
