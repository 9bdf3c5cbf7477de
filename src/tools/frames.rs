//! Which frames `dofray render` renders and where each goes: `--frame K`,
//! `--frames A-B` (inclusive), or every frame of the scene's
//! `[animation]`; the output pattern (`%d`, `%0Nd` or a run of `#`, the
//! frame number zero-padded to N or to the run's length) that names each
//! frame's file; and whether a frame's file is already complete
//! (`--resume` skips it).

use super::{Error, UsageError};
use crate::io::image as image_io;
use std::path::{Path, PathBuf};

/// Metadata key recording a frame's identity in its file: the frame, and
/// the hash of everything a resumed render checks (scene text, settings,
/// camera; see `resume_header`), so `--resume` skips only a file of this
/// very frame.
pub const FRAME_KEY: &str = "dofray:frame";

/// The frames asked for on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameSelection {
    /// Every frame of the animation.
    All,
    /// `--frame K`.
    One(u32),
    /// `--frames A-B`, both included.
    Range(u32, u32),
}

/// Parses `--frames A-B` (inclusive: `10-20` is 11 frames) or `--frames K`.
pub fn parse_range(s: &str) -> Result<(u32, u32), UsageError> {
    let bad = || {
        UsageError::Frames(format!(
            "'{s}' is not a range A-B of frame numbers (inclusive, e.g. 10-20)"
        ))
    };
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (a.trim(), b.trim()),
        None => (s.trim(), s.trim()),
    };
    let a: u32 = a.parse().map_err(|_| bad())?;
    let b: u32 = b.parse().map_err(|_| bad())?;
    if a > b {
        return Err(UsageError::Frames(format!(
            "--frames '{s}': the first frame {a} is after the last {b}"
        )));
    }
    Ok((a, b))
}

/// The frames to render, checked against the animation's `frames`
/// (`None`: the scene has no `[animation]`, and then only
/// [`FrameSelection::All`] is allowed: a still image).
pub fn frames(sel: FrameSelection, frames: Option<u32>) -> Result<Option<Vec<u32>>, UsageError> {
    let Some(n) = frames else {
        return match sel {
            FrameSelection::All => Ok(None),
            FrameSelection::One(_) => Err(UsageError::Frames(
                "--frame: the scene has no [animation] (only an animated scene has frames)".into(),
            )),
            FrameSelection::Range(..) => Err(UsageError::Frames(
                "--frames: the scene has no [animation] (only an animated scene has frames)".into(),
            )),
        };
    };
    let last = n - 1;
    let outside = |flag: &str, what: String| {
        UsageError::Frames(format!(
            "{flag} {what}: the animation has frames 0 to {last} ([animation] frames = {n})"
        ))
    };
    Ok(Some(match sel {
        FrameSelection::All => (0..n).collect(),
        FrameSelection::One(k) if k > last => return Err(outside("--frame", k.to_string())),
        FrameSelection::One(k) => vec![k],
        FrameSelection::Range(a, b) if b > last => {
            return Err(outside("--frames", format!("{a}-{b}")));
        }
        FrameSelection::Range(a, b) => (a..=b).collect(),
    }))
}

/// An output path with a frame-number placeholder: `%d`, `%0Nd` (zero-padded
/// to N digits) or a run of N `#` (zero-padded to N), once in the file name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    dir: PathBuf,
    prefix: String,
    width: usize,
    suffix: String,
}

impl Pattern {
    /// The pattern of `path`, `None` when its file name has no
    /// placeholder; more than one is an error.
    pub fn parse(path: &Path) -> Result<Option<Pattern>, UsageError> {
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            return Ok(None);
        };
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut found: Vec<(usize, usize, usize)> = Vec::new(); // (start, end, width)
        let b = name.as_bytes();
        let mut i = 0;
        while i < b.len() {
            if b[i] == b'%' {
                let mut j = i + 1;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                if j < b.len() && b[j] == b'd' {
                    let digits = &name[i + 1..j];
                    let width = if digits.is_empty() {
                        0
                    } else if digits.starts_with('0') {
                        digits.parse().unwrap_or(0)
                    } else {
                        return Err(UsageError::Frames(format!(
                            "output '{}': write %0{digits}d for zero-padded frame numbers (space padding is not supported)",
                            path.display()
                        )));
                    };
                    if width > 10 {
                        return Err(UsageError::Frames(format!(
                            "output '{}': at most 10 digits",
                            path.display()
                        )));
                    }
                    found.push((i, j + 1, width));
                    i = j + 1;
                    continue;
                }
            } else if b[i] == b'#' {
                let mut j = i;
                while j < b.len() && b[j] == b'#' {
                    j += 1;
                }
                found.push((i, j, (j - i).min(10)));
                i = j;
                continue;
            }
            i += 1;
        }
        match found[..] {
            [] => Ok(None),
            [(s, e, width)] => Ok(Some(Pattern {
                dir,
                prefix: name[..s].to_string(),
                width,
                suffix: name[e..].to_string(),
            })),
            _ => Err(UsageError::Frames(format!(
                "output '{}' has {} frame-number placeholders; give one (%04d, %d or ####)",
                path.display(),
                found.len()
            ))),
        }
    }

    /// The file of frame `k`.
    pub fn path(&self, k: u32) -> PathBuf {
        self.dir.join(format!(
            "{}{k:0w$}{}",
            self.prefix,
            self.suffix,
            w = self.width
        ))
    }
}

/// Where each frame goes: the pattern filled with each frame's number, or,
/// for a single frame, `output` itself when it has no placeholder. Several
/// frames need a pattern (a single frame without `-o` is given its
/// default path by the caller).
pub fn frame_outputs(output: Option<&Path>, frames: &[u32]) -> Result<Vec<PathBuf>, Error> {
    let Some(out) = output else {
        return Err(UsageError::Frames(format!(
            "rendering {} frames needs an output pattern: -o frames/NAME_%04d.png (%04d is the frame number)",
            frames.len()
        ))
        .into());
    };
    match Pattern::parse(out)? {
        Some(p) => Ok(frames.iter().map(|&k| p.path(k)).collect()),
        None if frames.len() == 1 => Ok(vec![out.to_path_buf()]),
        None => Err(UsageError::Frames(format!(
            "-o '{}' has no frame number, but {} frames are rendered: give a pattern such as frames/NAME_%04d.png (%04d, %d or ####)",
            out.display(),
            frames.len()
        ))
        .into()),
    }
}

/// Whether the file at `path` is a complete render of the frame whose
/// identity is `identity` ([`FRAME_KEY`]): it decodes whole, is
/// `width`×`height`, and (PNG and EXR, which carry metadata) records this
/// identity. A truncated or foreign file is not: `--resume` renders it
/// again.
pub fn frame_is_complete(path: &Path, width: u32, height: u32, identity: &str) -> bool {
    let Ok(img) = image_io::load_image(path) else {
        return false;
    };
    if (img.width, img.height) != (width, height) {
        return false;
    }
    match image_io::read_text_metadata(path) {
        Some(meta) => meta.iter().any(|(k, v)| k == FRAME_KEY && v == identity),
        // PFM has no metadata: whole and the right size.
        None => true,
    }
}

/// Frame numbers as runs: `0-2, 5, 7-9` (in the order given, consecutive
/// numbers joined); `none` for no frame.
pub fn frame_ranges(frames: &[u32]) -> String {
    let mut runs: Vec<(u32, u32)> = Vec::new();
    for &k in frames {
        match runs.last_mut() {
            Some((_, b)) if b.checked_add(1) == Some(k) => *b = k,
            _ => runs.push((k, k)),
        }
    }
    if runs.is_empty() {
        return "none".into();
    }
    let text: Vec<String> = runs
        .iter()
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    text.join(", ")
}

/// The frames of a contact sheet: `n` frames of `list` evenly spaced,
/// the first and the last included (all of them when `list` has at most
/// `n`): indices `round(i·(len−1)/(n−1))`.
pub fn sheet_frames(list: &[u32], n: usize) -> Vec<u32> {
    if list.len() <= n || n < 2 {
        return list.iter().copied().take(n.max(1)).collect();
    }
    let last = (list.len() - 1) as f64;
    let mut out: Vec<u32> = (0..n)
        .map(|i| list[(i as f64 * last / (n - 1) as f64).round() as usize])
        .collect();
    out.dedup();
    out
}

/// Gap between the frames of a contact sheet, pixels (black).
pub const SHEET_GAP_PX: u32 = 2;

/// A contact sheet: `images` (all of the same size) left to right, top to
/// bottom, `columns` a row, [`SHEET_GAP_PX`] of black between them and
/// around; the last row may be short (black after it).
pub fn contact_sheet(images: &[image_io::RgbImage], columns: u32) -> image_io::RgbImage {
    let (w, h) = (images[0].width, images[0].height);
    let cols = columns.clamp(1, images.len() as u32);
    let rows = (images.len() as u32).div_ceil(cols);
    let g = SHEET_GAP_PX;
    let (sw, sh) = (cols * (w + g) + g, rows * (h + g) + g);
    let mut pixels = vec![glam::Vec3::ZERO; (sw * sh) as usize];
    for (i, img) in images.iter().enumerate() {
        let (cx, cy) = (i as u32 % cols, i as u32 / cols);
        let (x0, y0) = (g + cx * (w + g), g + cy * (h + g));
        for y in 0..h {
            let dst = ((y0 + y) * sw + x0) as usize;
            let src = (y * w) as usize;
            pixels[dst..dst + w as usize].copy_from_slice(&img.pixels[src..src + w as usize]);
        }
    }
    image_io::RgbImage {
        width: sw,
        height: sh,
        pixels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sheets_space_frames_evenly_and_tile_them() {
        let all: Vec<u32> = (0..24).collect();
        assert_eq!(sheet_frames(&all, 8), vec![0, 3, 7, 10, 13, 16, 20, 23]);
        assert_eq!(sheet_frames(&all[..5], 8), vec![0, 1, 2, 3, 4]);
        assert_eq!(sheet_frames(&all, 2), vec![0, 23]);
        let tile = |v: f32| image_io::RgbImage {
            width: 3,
            height: 2,
            pixels: vec![glam::Vec3::splat(v); 6],
        };
        let s = contact_sheet(&[tile(0.1), tile(0.2), tile(0.3)], 2);
        let g = SHEET_GAP_PX;
        assert_eq!((s.width, s.height), (2 * (3 + g) + g, 2 * (2 + g) + g));
        let at = |x: u32, y: u32| s.pixels[(y * s.width + x) as usize].x;
        assert_eq!(at(g, g), 0.1);
        assert_eq!(at(g + 3 + g + 2, g + 1), 0.2);
        assert_eq!(at(g, g + 2 + g), 0.3);
        // Gaps and the missing fourth tile are black.
        assert_eq!(at(g + 3, g), 0.0);
        assert_eq!(at(g + 3 + g, g + 2 + g), 0.0);
    }

    #[test]
    fn frame_lists_join_consecutive_numbers() {
        assert_eq!(frame_ranges(&[]), "none");
        assert_eq!(frame_ranges(&[4]), "4");
        assert_eq!(frame_ranges(&[0, 1, 2, 5, 7, 8, 9]), "0-2, 5, 7-9");
        assert_eq!(frame_ranges(&[3, 2]), "3, 2");
        assert_eq!(
            frame_ranges(&[u32::MAX - 1, u32::MAX]),
            format!("{}-{}", u32::MAX - 1, u32::MAX)
        );
    }

    #[test]
    fn patterns_fill_in_the_frame_number() {
        let p = Pattern::parse(Path::new("out/pull_%04d.png"))
            .unwrap()
            .unwrap();
        assert_eq!(p.path(7), PathBuf::from("out/pull_0007.png"));
        assert_eq!(p.path(12345), PathBuf::from("out/pull_12345.png"));
        let p = Pattern::parse(Path::new("f%d.exr")).unwrap().unwrap();
        assert_eq!(p.path(42), PathBuf::from("f42.exr"));
        let p = Pattern::parse(Path::new("a/b_###.pfm")).unwrap().unwrap();
        assert_eq!(p.path(5), PathBuf::from("a/b_005.pfm"));
        assert_eq!(Pattern::parse(Path::new("plain.png")).unwrap(), None);
        assert!(Pattern::parse(Path::new("x_%04d_%d.png")).is_err());
        assert!(Pattern::parse(Path::new("x_%4d.png")).is_err());
    }

    #[test]
    fn ranges_are_inclusive_and_checked() {
        assert_eq!(parse_range("10-20").unwrap(), (10, 20));
        assert_eq!(parse_range("3").unwrap(), (3, 3));
        assert!(parse_range("5-2").is_err());
        assert!(parse_range("a-2").is_err());
        let f = frames(FrameSelection::Range(10, 20), Some(24))
            .unwrap()
            .unwrap();
        assert_eq!(f.len(), 11);
        assert_eq!((f[0], f[10]), (10, 20));
        assert!(frames(FrameSelection::Range(20, 24), Some(24)).is_err());
        assert!(frames(FrameSelection::One(24), Some(24)).is_err());
        assert!(frames(FrameSelection::One(0), None).is_err());
        assert_eq!(frames(FrameSelection::All, None).unwrap(), None);
        assert_eq!(
            frames(FrameSelection::All, Some(3)).unwrap(),
            Some(vec![0, 1, 2])
        );
    }

    #[test]
    fn several_frames_need_a_pattern() {
        assert!(frame_outputs(Some(Path::new("a.png")), &[0, 1]).is_err());
        assert!(frame_outputs(None, &[0, 1]).is_err());
        assert_eq!(
            frame_outputs(Some(Path::new("a.png")), &[3]).unwrap(),
            vec![PathBuf::from("a.png")]
        );
        assert_eq!(
            frame_outputs(Some(Path::new("a_%02d.png")), &[3, 4]).unwrap(),
            vec![PathBuf::from("a_03.png"), PathBuf::from("a_04.png")]
        );
    }
}
