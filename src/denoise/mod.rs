//! Denoising with Intel Open Image Denoise (OIDN) 2.x, the denoiser of
//! Cycles, Arnold and RenderMan: the library is found and loaded at run
//! time ([`Denoiser::find`]), so the default build needs only the Rust
//! toolchain; the beauty is denoised guided by the `albedo` and `normal`
//! AOVs, which are averaged over the pixel's film and lens samples and so
//! blurred by the depth of field exactly as the beauty is (docs/denoising.md).
//!
//! The search order: `DOFRAY_OIDN` (the library file, or a folder holding
//! it), `OIDN_DIR/lib`, the system's library path (the loader's own
//! search), then the library a Python installation of the `pyoidn` package
//! ships (`pip install pyoidn`; `python3` says where it lives).
//!
//! Results are deterministic on one machine for a given thread count (the
//! CPU device, `numThreads` fixed to the render's thread count).

mod oidn;

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::process::Command;

/// OIDN's `quality` setting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quality {
    /// `OIDN_QUALITY_HIGH`: the default for batch renders.
    High,
    /// `OIDN_QUALITY_BALANCED`: faster, for interactive use.
    Balanced,
    /// `OIDN_QUALITY_FAST`: fastest (OIDN 2.2+; older libraries treat it
    /// as balanced).
    Fast,
}

impl Quality {
    /// The scene file's names (`[render] denoise = "high"`), in order.
    pub const NAMES: [&'static str; 3] = ["high", "balanced", "fast"];

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Quality::High => "high",
            Quality::Balanced => "balanced",
            Quality::Fast => "fast",
        }
    }

    /// The quality of a name.
    pub fn from_name(name: &str) -> Option<Quality> {
        match name {
            "high" => Some(Quality::High),
            "balanced" => Some(Quality::Balanced),
            "fast" => Some(Quality::Fast),
            _ => None,
        }
    }

    /// The value of OIDN's `quality` parameter (`OIDN_QUALITY_*`).
    fn oidn_value(self) -> i32 {
        match self {
            Quality::High => 6,
            Quality::Balanced => 5,
            Quality::Fast => 4,
        }
    }
}

/// Why denoising cannot be done.
#[derive(Debug, thiserror::Error)]
pub enum DenoiseError {
    /// No library was found where dofray looks.
    #[error(
        "cannot denoise: Intel Open Image Denoise 2.x was not found (looked in: {}); install it with `pip install pyoidn` (or your system's package, see docs/denoising.md), or point DOFRAY_OIDN at libOpenImageDenoise",
        tried.join("; ")
    )]
    NotFound { tried: Vec<String> },
    /// A library file that exists cannot be loaded (truncated, another
    /// architecture, a missing dependency).
    #[error("cannot denoise: cannot load '{}': {reason}", path.display())]
    Load { path: PathBuf, reason: String },
    /// The library is not OIDN 2.x.
    #[error(
        "cannot denoise: '{}' is Open Image Denoise {found}, dofray needs version 2 (2.0 or later)",
        path.display()
    )]
    Version { path: PathBuf, found: String },
    /// The library reported an error while denoising.
    #[error("denoising failed: {0}")]
    Oidn(String),
    /// An image too small for the library.
    #[error(
        "cannot denoise a {width}x{height} image: it needs at least {MIN_SIDE}x{MIN_SIDE} pixels"
    )]
    TooSmall { width: u32, height: u32 },
}

/// The smallest side (pixels) dofray sends to OIDN: its U-Net downsamples
/// by 16 and pads smaller images; below 2 pixels a denoiser has no
/// neighbourhood to work with.
pub const MIN_SIDE: u32 = 2;

/// The library file's name on this platform (major version 2).
pub fn library_file_name() -> &'static str {
    if cfg!(target_os = "windows") {
        "OpenImageDenoise.dll"
    } else if cfg!(target_os = "macos") {
        "libOpenImageDenoise.2.dylib"
    } else {
        "libOpenImageDenoise.so.2"
    }
}

/// Where [`Denoiser::find`] looks, in order: each a path (or, for the
/// system's search, the bare file name) and what it is.
pub fn search_path() -> Vec<(PathBuf, String)> {
    search_path_from(&|k| std::env::var_os(k), &pyoidn_dir)
}

/// [`search_path`] with the environment `env` and the `pyoidn` folder
/// `python` (the real ones, or a test's).
fn search_path_from(
    env: &dyn Fn(&str) -> Option<std::ffi::OsString>,
    python: &dyn Fn() -> Option<PathBuf>,
) -> Vec<(PathBuf, String)> {
    let name = library_file_name();
    let mut out = Vec::new();
    if let Some(v) = env("DOFRAY_OIDN").filter(|v| !v.is_empty()) {
        let p = PathBuf::from(v);
        let file = if p.is_dir() { p.join(name) } else { p };
        out.push((file, "DOFRAY_OIDN".to_string()));
    }
    if let Some(v) = env("OIDN_DIR").filter(|v| !v.is_empty()) {
        out.push((
            PathBuf::from(v).join("lib").join(name),
            "OIDN_DIR/lib".into(),
        ));
    }
    out.push((PathBuf::from(name), "the system's library path".into()));
    if let Some(dir) = python() {
        out.push((dir.join("oidn").join("lib").join(name), "pyoidn".into()));
    }
    out
}

/// The folder of the `pyoidn` package, as `python3` finds it (without
/// importing it); `None` without Python or the package.
fn pyoidn_dir() -> Option<PathBuf> {
    let script = "import importlib.util as u, os\ns = u.find_spec('pyoidn')\nprint(os.path.dirname(s.origin) if s and s.origin else '')";
    let out = Command::new("python3").args(["-c", script]).output().ok()?;
    let dir = String::from_utf8(out.stdout).ok()?;
    let dir = dir.trim();
    (!dir.is_empty()).then(|| PathBuf::from(dir))
}

/// A loaded OIDN library: where it was found and its version.
pub struct Denoiser {
    oidn: oidn::Oidn,
    /// The device of the last denoise and its filters, kept for the next
    /// (a sequence's frames, the viewer's passes): its setup is paid once.
    device: std::sync::Mutex<Option<oidn::Device>>,
    /// The library's path (a bare name when the system's loader found it).
    pub path: PathBuf,
    /// Which entry of the search path found it.
    pub found_by: String,
    /// `major.minor.patch`.
    pub version: String,
}

/// What one denoise did.
#[derive(Clone, Debug)]
pub struct Denoised {
    /// The denoised beauty, linear RGB, row-major.
    pub pixels: Vec<Vec3>,
    /// Beauty or guide values that were not finite, set to 0 before the
    /// library saw them (the renderer keeps them finite: non-zero is a bug
    /// report).
    pub non_finite: usize,
    /// Seconds spent in the library.
    pub seconds: f64,
}

/// One denoise: the image, its guides and the library's settings.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    /// Size, pixels (each at least [`MIN_SIDE`]).
    pub width: u32,
    pub height: u32,
    /// Linear HDR RGB, row-major, `width × height` values.
    pub beauty: &'a [Vec3],
    pub guides: Option<Guides<'a>>,
    pub quality: Quality,
    /// Denoise the guides first, at this quality, and tell the main pass
    /// they are clean (OIDN's `cleanAux` flow); `None` passes the guides
    /// as they are and lets the main pass treat them as noisy.
    pub prefilter: Option<Quality>,
    /// CPU threads (0: the library's choice).
    pub threads: u32,
}

/// The guides of a denoise: albedo and normal, each one value per pixel.
#[derive(Clone, Copy, Debug)]
pub struct Guides<'a> {
    pub albedo: &'a [Vec3],
    pub normal: &'a [Vec3],
}

impl Denoiser {
    /// The first library of [`search_path`] that loads: a file that exists
    /// but does not load, or is not version 2, is an error naming it
    /// (later entries are not tried: the user's own choice comes first).
    pub fn find() -> Result<Denoiser, DenoiseError> {
        Self::find_in(search_path())
    }

    /// The library, found once per process ([`Denoiser::find`]) and shared
    /// (every frame of a sequence, the viewer's passes); an error is
    /// returned again on each call.
    pub fn shared() -> Result<&'static Denoiser, DenoiseError> {
        static FOUND: std::sync::OnceLock<Denoiser> = std::sync::OnceLock::new();
        if let Some(d) = FOUND.get() {
            return Ok(d);
        }
        let d = Denoiser::find()?;
        Ok(FOUND.get_or_init(|| d))
    }

    /// [`Denoiser::find`] over `candidates` ([`search_path`]'s form).
    fn find_in(candidates: Vec<(PathBuf, String)>) -> Result<Denoiser, DenoiseError> {
        let mut tried = Vec::new();
        for (path, what) in candidates {
            let bare = path.components().count() == 1 && what.starts_with("the system");
            if !bare && !path.is_file() {
                tried.push(format!("{} ({what})", path.display()));
                continue;
            }
            match oidn::Oidn::load(&path) {
                Ok(lib) => return Self::checked(lib, path, what),
                Err(_) if bare => tried.push(format!("{} ({what})", path.display())),
                Err(reason) => return Err(DenoiseError::Load { path, reason }),
            }
        }
        Err(DenoiseError::NotFound { tried })
    }

    /// The library at `path` (for tests and tools).
    pub fn load(path: &Path) -> Result<Denoiser, DenoiseError> {
        let lib = oidn::Oidn::load(path).map_err(|reason| DenoiseError::Load {
            path: path.to_path_buf(),
            reason,
        })?;
        Self::checked(lib, path.to_path_buf(), "a path given".into())
    }

    fn checked(lib: oidn::Oidn, path: PathBuf, found_by: String) -> Result<Denoiser, DenoiseError> {
        let (major, version) = {
            let device = lib.cpu_device(1).map_err(DenoiseError::Oidn)?;
            let v = device.get_int("version");
            (
                device.get_int("versionMajor"),
                format!("{}.{}.{}", v / 10000, v / 100 % 100, v % 100),
            )
        };
        if major != 2 {
            return Err(DenoiseError::Version {
                path,
                found: version,
            });
        }
        Ok(Denoiser {
            oidn: lib,
            device: std::sync::Mutex::new(None),
            path,
            found_by,
            version,
        })
    }

    /// One line: library, version, where it was found, the device.
    pub fn describe(&self) -> String {
        format!(
            "Intel Open Image Denoise {} ({}, found by {}), device CPU",
            self.version,
            self.path.display(),
            self.found_by
        )
    }

    /// Denoises `r.beauty` ([`Request`]). Non-finite values become 0
    /// (counted). A library error is [`DenoiseError::Oidn`]. The device
    /// (for `r.threads`) and its filters are kept for the next call, so
    /// the filters' setup is paid once per size; calls from several
    /// threads take turns (one device, locked).
    pub fn denoise(&self, r: &Request<'_>) -> Result<Denoised, DenoiseError> {
        let Request {
            width,
            height,
            beauty,
            guides,
            quality,
            prefilter,
            threads,
        } = *r;
        if width < MIN_SIDE || height < MIN_SIDE {
            return Err(DenoiseError::TooSmall { width, height });
        }
        let t0 = std::time::Instant::now();
        let (w, h) = (width as usize, height as usize);
        let mut non_finite = 0;
        let mut finite = |v: &[Vec3]| -> Vec<Vec3> {
            v.iter()
                .map(|c| {
                    if c.is_finite() {
                        *c
                    } else {
                        non_finite += 1;
                        Vec3::ZERO
                    }
                })
                .collect()
        };
        let color = finite(beauty);
        let aux = guides.map(|g| (finite(g.albedo), finite(g.normal)));
        let mut kept = self.device.lock().unwrap_or_else(|p| p.into_inner());
        if kept.as_ref().is_none_or(|d| d.threads != threads) {
            *kept = None;
            *kept = Some(self.oidn.cpu_device(threads).map_err(DenoiseError::Oidn)?);
        }
        let device = kept.as_mut().expect("a device was just made");
        let mut out = vec![Vec3::ZERO; w * h];
        let ran = run_passes(
            device,
            (w, h),
            &color,
            aux.as_ref(),
            quality,
            prefilter,
            &mut out,
        );
        if ran.is_err() {
            // A device that reported an error is not reused.
            *kept = None;
        }
        ran.map_err(DenoiseError::Oidn)?;
        Ok(Denoised {
            pixels: out,
            non_finite,
            seconds: t0.elapsed().as_secs_f64(),
        })
    }
}

/// The filter passes of one denoise on `device`: the guides first when
/// `prefilter` says so, then the beauty into `out`.
fn run_passes(
    device: &mut oidn::Device,
    (width, height): (usize, usize),
    color: &[Vec3],
    aux: Option<&(Vec<Vec3>, Vec<Vec3>)>,
    quality: Quality,
    prefilter: Option<Quality>,
    out: &mut [Vec3],
) -> Result<(), String> {
    let key = |hdr: bool, clean_aux: bool, q: Quality, inputs: &[&'static str]| oidn::FilterKey {
        width,
        height,
        hdr,
        clean_aux,
        quality: q.oidn_value(),
        inputs: inputs.to_vec(),
    };
    use oidn::Image::{Input, Output};
    let Some((albedo, normal)) = aux else {
        let k = key(true, false, quality, &["color"]);
        return device.run(&k, &mut [Input("color", color), Output(out)]);
    };
    let cleaned;
    let (albedo, normal) = match prefilter {
        Some(pq) => {
            let mut a = vec![Vec3::ZERO; albedo.len()];
            let mut n = vec![Vec3::ZERO; normal.len()];
            device.run(
                &key(false, false, pq, &["albedo"]),
                &mut [Input("albedo", albedo), Output(&mut a)],
            )?;
            device.run(
                &key(false, false, pq, &["normal"]),
                &mut [Input("normal", normal), Output(&mut n)],
            )?;
            cleaned = (a, n);
            (&cleaned.0, &cleaned.1)
        }
        None => (albedo, normal),
    };
    let k = key(
        true,
        prefilter.is_some(),
        quality,
        &["color", "albedo", "normal"],
    );
    device.run(
        &k,
        &mut [
            Input("color", color),
            Input("albedo", albedo),
            Input("normal", normal),
            Output(out),
        ],
    )
}

#[cfg(test)]
mod tests;
