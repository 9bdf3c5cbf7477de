//! The resume file of an interrupted render (`OUT.png.dofray-resume`, next
//! to the output): the exact running sums ([`RenderState`]) that the
//! written image alone cannot give back, and a header of what a render
//! must match to go on from them.
//!
//! Layout (all numbers little-endian):
//!
//! ```text
//! dofray-resume 1\n
//! KEY=VALUE\n …            header lines (ResumeHeader), in order
//! \n                       end of header
//! u32 rounds_done
//! u64 N, N × pixel         beauty pass
//! u64 M, M × pixel         focus AOV pass (M = 0 without it)
//! ```
//!
//! where a pixel is `sum, normal, albedo` (9 × f32), `mean, m2` (2 × f64)
//! and `n` (u32): 60 bytes, bit-exact.

use crate::io::ImageError;
use crate::io::atomic::write_atomic;
use crate::io::error::{read_err, write_err};
use crate::render::{PixelAcc, RenderState};
use glam::Vec3;
use std::io::Write;
use std::path::{Path, PathBuf};

/// First line of a resume file.
const MAGIC: &[u8] = b"dofray-resume 1\n";

/// Bytes of one pixel's state in the file.
const PIXEL_BYTES: usize = 9 * 4 + 2 * 8 + 4;

/// Where the resume file of a render to `output` goes: `OUTPUT.dofray-resume`.
pub fn resume_path(output: &Path) -> PathBuf {
    let mut name = output.as_os_str().to_os_string();
    name.push(".dofray-resume");
    PathBuf::from(name)
}

/// What a render must match to go on from a saved state: ordered
/// `(key, value)` pairs (scene hash, size, seed, sampler, camera, …;
/// built by the render command) and the samples per pixel reached.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResumeHeader {
    pub keys: Vec<(String, String)>,
}

impl ResumeHeader {
    /// The value of `key`, if recorded.
    pub fn get(&self, key: &str) -> Option<&str> {
        self.keys
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// The keys whose values differ between `self` (saved) and `now`, as
    /// `key (saved A, now B)`, in `now`'s order (keys only one side has
    /// count as different).
    pub fn differences(&self, now: &ResumeHeader) -> Vec<String> {
        let mut out = Vec::new();
        for (k, v) in &now.keys {
            match self.get(k) {
                Some(s) if s == v => {}
                Some(s) => out.push(format!("{k} (saved {s}, now {v})")),
                None => out.push(format!("{k} (not saved, now {v})")),
            }
        }
        for (k, v) in &self.keys {
            if now.get(k).is_none() {
                out.push(format!("{k} (saved {v}, now none)"));
            }
        }
        out
    }
}

/// Writes `header` and `state` to `path`, atomically.
pub fn write_resume(
    path: &Path,
    header: &ResumeHeader,
    state: &RenderState,
) -> Result<(), ImageError> {
    for (k, v) in &header.keys {
        if k.contains(['=', '\n']) || k.is_empty() || v.contains('\n') {
            return Err(write_err(path, format!("bad resume header key '{k}'")));
        }
    }
    write_atomic(path, |w| -> std::io::Result<()> {
        w.write_all(MAGIC)?;
        for (k, v) in &header.keys {
            writeln!(w, "{k}={v}")?;
        }
        w.write_all(b"\n")?;
        w.write_all(&state.rounds_done.to_le_bytes())?;
        for pass in [&state.beauty, &state.focus] {
            w.write_all(&(pass.len() as u64).to_le_bytes())?;
            let mut buf = Vec::with_capacity(pass.len() * PIXEL_BYTES);
            for p in pass {
                for v in [p.sum, p.normal, p.albedo] {
                    for c in v.to_array() {
                        buf.extend_from_slice(&c.to_le_bytes());
                    }
                }
                buf.extend_from_slice(&p.mean.to_le_bytes());
                buf.extend_from_slice(&p.m2.to_le_bytes());
                buf.extend_from_slice(&p.n.to_le_bytes());
            }
            w.write_all(&buf)?;
        }
        Ok(())
    })
}

/// Reads a resume file written by [`write_resume`]; `max_pixels` bounds
/// the pixel counts its header may claim.
pub fn read_resume(
    path: &Path,
    max_pixels: u64,
) -> Result<(ResumeHeader, RenderState), ImageError> {
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e.to_string()))?;
    parse(&bytes, max_pixels).map_err(|m| read_err(path, m))
}

fn parse(bytes: &[u8], max_pixels: u64) -> Result<(ResumeHeader, RenderState), String> {
    let rest = bytes
        .strip_prefix(MAGIC)
        .ok_or("not a dofray resume file (bad first line)")?;
    let end = rest
        .windows(2)
        .position(|w| w == b"\n\n")
        .ok_or("the header does not end")?;
    let text = std::str::from_utf8(&rest[..end]).map_err(|_| "the header is not UTF-8")?;
    let mut keys = Vec::new();
    for line in text.lines() {
        let (k, v) = line
            .split_once('=')
            .ok_or_else(|| format!("bad header line '{line}'"))?;
        keys.push((k.to_string(), v.to_string()));
    }
    let mut r = Reader(&rest[end + 2..]);
    let rounds_done = u32::from_le_bytes(r.take()?);
    let mut pass = || -> Result<Vec<PixelAcc>, String> {
        let n = u64::from_le_bytes(r.take()?);
        if n > max_pixels || n as usize * PIXEL_BYTES > r.0.len() {
            return Err(format!("claims {n} pixels, more than it holds"));
        }
        let mut v = Vec::with_capacity(n as usize);
        for _ in 0..n {
            let mut vec3 = || -> Result<Vec3, String> {
                let c: [[u8; 4]; 3] = [r.take()?, r.take()?, r.take()?];
                Ok(Vec3::from_array(c.map(f32::from_le_bytes)))
            };
            let (sum, normal, albedo) = (vec3()?, vec3()?, vec3()?);
            v.push(PixelAcc {
                sum,
                normal,
                albedo,
                mean: f64::from_le_bytes(r.take()?),
                m2: f64::from_le_bytes(r.take()?),
                n: u32::from_le_bytes(r.take()?),
            });
        }
        Ok(v)
    };
    let beauty = pass()?;
    let focus = pass()?;
    if !r.0.is_empty() {
        return Err("has bytes after the state".into());
    }
    Ok((
        ResumeHeader { keys },
        RenderState {
            beauty,
            focus,
            rounds_done,
        },
    ))
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        if self.0.len() < N {
            return Err("is truncated".into());
        }
        let (a, b) = self.0.split_at(N);
        self.0 = b;
        Ok(a.try_into().expect("N bytes"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> RenderState {
        let p = |i: u32| PixelAcc {
            sum: Vec3::new(i as f32 * 0.1, f32::MIN_POSITIVE, -0.0),
            normal: Vec3::new(1.0, 2.0, 3.0),
            albedo: Vec3::splat(0.3),
            mean: 1.0 / 3.0 + i as f64,
            m2: 1e-300,
            n: 7 + i,
        };
        RenderState {
            beauty: (0..5).map(p).collect(),
            focus: (0..2).map(p).collect(),
            rounds_done: 3,
        }
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("dofray-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = resume_path(&dir.join("a.png"));
        assert!(path.ends_with("a.png.dofray-resume"));
        let header = ResumeHeader {
            keys: vec![
                ("width".into(), "5".into()),
                ("camera".into(), "x=1, y".into()),
            ],
        };
        write_resume(&path, &header, &state()).unwrap();
        let (h, s) = read_resume(&path, 100).unwrap();
        assert_eq!(h, header);
        assert_eq!(s, state());
        assert_eq!(s.beauty[0].sum.z.to_bits(), (-0.0f32).to_bits());
        assert!(read_resume(&path, 4).is_err(), "pixel limit");
        let bytes = std::fs::read(&path).unwrap();
        for cut in [3, MAGIC.len() + 4, bytes.len() - 1] {
            assert!(parse(&bytes[..cut], 100).is_err(), "cut at {cut}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn differences_name_each_key() {
        let h = |w: &str, extra: bool| ResumeHeader {
            keys: [("width", w), ("seed", "1")]
                .into_iter()
                .chain(extra.then_some(("planned_spp", "64")))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
        };
        assert!(h("4", true).differences(&h("4", true)).is_empty());
        assert_eq!(
            h("4", true).differences(&h("8", false)),
            vec!["width (saved 4, now 8)", "planned_spp (saved 64, now none)"]
        );
    }
}
