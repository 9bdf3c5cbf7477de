//! What a render writes besides its pixels: the checks of an output path
//! before a long render, the sidecar policy (the AOV layers of an output
//! whose format has none go to an EXR next to it), and the output metadata
//! (one place for every key written to PNG text chunks and EXR headers).

use crate::camera::Camera;
use crate::io::ImageError;
use crate::io::error::write_err;
use crate::io::image::tonemap::View;
use crate::io::image::{Format, OutputImage};
use crate::render::{Rendered, Settings};
use crate::sampling::sampler::SamplerKind;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Checks, before a long render, that `path` has a supported extension,
/// is not a folder, and that its folder exists.
pub fn check_output_path(path: &Path) -> Result<(), ImageError> {
    check_file_name(path)?;
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(write_err(
            path,
            format!("folder '{}' does not exist", dir.display()),
        ));
    }
    Ok(())
}

/// [`check_output_path`] for an output whose missing folders
/// [`create_output_folder`] makes: the folder may be missing, but the
/// nearest of its ancestors that exists must be a folder.
pub fn check_output_path_creatable(path: &Path) -> Result<(), ImageError> {
    check_file_name(path)?;
    let dir = folder_of(path);
    let existing = dir
        .ancestors()
        .find(|a| a.as_os_str().is_empty() || a.exists())
        .filter(|a| !a.as_os_str().is_empty());
    match existing {
        Some(a) if !a.is_dir() => Err(write_err(
            path,
            format!(
                "cannot create folder '{}': '{}' is a file, not a folder",
                dir.display(),
                a.display()
            ),
        )),
        _ => Ok(()),
    }
}

/// Creates the folder of `path` and its missing parents (nothing when it
/// exists).
pub fn create_output_folder(path: &Path) -> Result<(), ImageError> {
    let dir = folder_of(path);
    std::fs::create_dir_all(dir).map_err(|e| {
        write_err(
            path,
            format!("cannot create folder '{}': {e}", dir.display()),
        )
    })
}

/// Where an interrupted render to `output` leaves its image:
/// `NAME.partial.EXT` beside it (`shot.png` → `shot.partial.png`), never
/// under the final name.
pub fn partial_path(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match output.extension() {
        Some(ext) => output.with_file_name(format!("{stem}.partial.{}", ext.to_string_lossy())),
        None => output.with_file_name(format!("{stem}.partial")),
    }
}

/// The extension and file-name checks of [`check_output_path`].
fn check_file_name(path: &Path) -> Result<(), ImageError> {
    if Format::from_path(path).is_none() {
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
    Ok(())
}

/// The folder an output goes in (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The format of AOV sidecars: the one with layers.
pub const SIDECAR_FORMAT: Format = Format::Exr;

/// Whether the AOV layers of a render to `output` go to a sidecar
/// ([`sidecar_path`]): when `output`'s format has no layers
/// ([`Format::has_layers`]).
pub fn needs_sidecar(output: &Path) -> bool {
    !Format::from_path(output).is_some_and(Format::has_layers)
}

/// Where the AOVs of an output without layers go: `NAME.aovs.exr` (the
/// [`SIDECAR_FORMAT`]) in the same folder (`shot.png` → `shot.aovs.exr`).
pub fn sidecar_path(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    output.with_file_name(format!("{stem}.aovs.{}", SIDECAR_FORMAT.extension()))
}

/// The files to write for a render to `output`: the image itself and, when
/// it has layers and `output`'s format has none ([`needs_sidecar`]), a
/// sidecar EXR ([`sidecar_path`]) holding the RGB, the layers and the
/// metadata (the main file then gets the RGB and metadata only).
///
/// A display-referred (8-bit) main file gets its pixels through `view`
/// (exposure and tone curve, [`View::display`]) and records it in its
/// metadata: `dofray:exposure_ev`, `dofray:tonemap`. Linear files (EXR,
/// PFM, the sidecar) keep the linear values untouched.
pub fn output_files(output: &Path, image: OutputImage, view: View) -> Vec<(PathBuf, OutputImage)> {
    let sidecar = !image.layers.is_empty() && needs_sidecar(output);
    let (mut main, image) = if sidecar {
        let main = OutputImage {
            rgb: image.rgb.clone(),
            layers: Vec::new(),
            metadata: image.metadata.clone(),
        };
        (main, Some(image))
    } else {
        (image, None)
    };
    let linear = Format::from_path(output).is_none_or(Format::is_linear);
    if !linear {
        // Per pixel, so the same whatever the threads.
        main.rgb
            .pixels
            .par_iter_mut()
            .for_each(|p| *p = view.display(*p));
        main.metadata
            .push(("dofray:exposure_ev".into(), view.exposure_ev.to_string()));
        main.metadata
            .push(("dofray:tonemap".into(), view.tonemap.name().into()));
    }
    match image {
        Some(image) => vec![(output.to_path_buf(), main), (sidecar_path(output), image)],
        None => vec![(output.to_path_buf(), main)],
    }
}

/// Metadata of a render, in this order: the camera's
/// ([`Camera::metadata`]), then
///
/// - `dofray:spp`, `dofray:seed`, `dofray:sampler`, `dofray:filter`,
///   `dofray:max_depth` (path segments, -1 unlimited),
///   `dofray:lens_light_sampling`;
/// - `dofray:aovs`: the layers, comma-separated, in file order (only with
///   AOVs);
/// - `dofray:aov_geometry`: how depth, distance and CoC are sampled (only
///   with one of them);
/// - `dofray:adaptive_min_spp`, `dofray:adaptive_max_spp`,
///   `dofray:adaptive_threshold`, `dofray:adaptive_confidence` (only with
///   adaptive sampling);
/// - `dofray:mean_spp`: mean camera samples per pixel of the beauty image.
pub fn render_metadata(
    camera: &Camera,
    settings: &Settings,
    rendered: &Rendered,
) -> Vec<(String, String)> {
    let mut m = camera.metadata();
    m.push(("dofray:spp".into(), settings.spp.to_string()));
    m.push(("dofray:seed".into(), settings.seed.to_string()));
    m.push(("dofray:sampler".into(), settings.sampler.name().into()));
    m.push(("dofray:filter".into(), settings.filter.name().into()));
    m.push(("dofray:max_depth".into(), settings.max_depth.to_string()));
    m.push((
        "dofray:lens_light_sampling".into(),
        settings.lens_light_sampling.name().into(),
    ));
    if let Some(x) = settings.clamp_indirect {
        m.push(("dofray:clamp_indirect".into(), x.to_string()));
    }
    if let Some(r) = settings.filter_glossy {
        m.push(("dofray:filter_glossy".into(), r.to_string()));
    }
    if !settings.aovs.is_empty() {
        let names: Vec<&str> = settings.aovs.iter().map(|a| a.name()).collect();
        m.push(("dofray:aovs".into(), names.join(",")));
    }
    if settings.aovs.iter().any(|a| a.is_geometric()) {
        m.push((
            "dofray:aov_geometry".into(),
            "depth, distance and coc: pinhole ray from the lens centre through the pixel centre; miss = inf".into(),
        ));
    }
    if let Some(a) = settings.adaptive {
        m.push(("dofray:adaptive_min_spp".into(), a.min_spp.to_string()));
        m.push(("dofray:adaptive_max_spp".into(), a.max_spp.to_string()));
        m.push(("dofray:adaptive_threshold".into(), a.threshold.to_string()));
        m.push((
            "dofray:adaptive_confidence".into(),
            a.confidence.to_string(),
        ));
    }
    m.push((
        "dofray:mean_spp".into(),
        format!("{:.3}", rendered.mean_spp()),
    ));
    m
}

/// Metadata of a reference image rendered by `converge`: the camera's
/// ([`Camera::metadata`]), `dofray:spp` and `dofray:sampler`.
pub fn reference_metadata(
    camera: &Camera,
    spp: u32,
    sampler: SamplerKind,
) -> Vec<(String, String)> {
    let mut m = camera.metadata();
    m.push(("dofray:spp".into(), spp.to_string()));
    m.push(("dofray:sampler".into(), sampler.name().into()));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::image::RgbImage;
    use crate::render::aov::{Aov, layer};
    use glam::Vec3;

    #[test]
    fn sidecar_next_to_output() {
        assert_eq!(
            sidecar_path(Path::new("out/shot.png")),
            PathBuf::from("out/shot.aovs.exr")
        );
        assert_eq!(
            sidecar_path(Path::new("a.pfm")),
            PathBuf::from("a.aovs.exr")
        );
        assert!(!needs_sidecar(Path::new("x.EXR")));
        assert!(needs_sidecar(Path::new("x.png")));
        assert!(SIDECAR_FORMAT.has_layers());
    }

    #[test]
    fn partial_images_keep_the_extension() {
        assert_eq!(
            partial_path(Path::new("frames/pull_0007.png")),
            PathBuf::from("frames/pull_0007.partial.png")
        );
        assert_eq!(
            partial_path(Path::new("shot.v2.exr")),
            PathBuf::from("shot.v2.partial.exr")
        );
    }

    #[test]
    fn missing_folders_are_creatable_unless_a_file_is_in_the_way() {
        let d = std::env::temp_dir().join(format!("dofray-out-folder-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let deep = d.join("a/b/x.png");
        assert!(check_output_path(&deep).is_err());
        check_output_path_creatable(&deep).unwrap();
        create_output_folder(&deep).unwrap();
        assert!(d.join("a/b").is_dir());
        check_output_path(&deep).unwrap();
        std::fs::write(d.join("file"), b"x").unwrap();
        let blocked = d.join("file/sub/x.png");
        let e = check_output_path_creatable(&blocked)
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file, not a folder"), "{e}");
        assert!(create_output_folder(&blocked).is_err());
        check_output_path_creatable(Path::new("bare.png")).unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn sidecar_split_for_non_exr_outputs() {
        let img = OutputImage {
            rgb: RgbImage {
                width: 1,
                height: 1,
                pixels: vec![Vec3::ONE],
            },
            layers: vec![layer(Aov::Spp, vec![4.0])],
            metadata: vec![("dofray:spp".into(), "4".into())],
        };
        let files = output_files(Path::new("d/x.png"), img.clone(), View::CLIP);
        assert_eq!(files.len(), 2);
        assert!(files[0].1.layers.is_empty());
        assert_eq!(files[0].1.metadata[..1], img.metadata[..]);
        assert_eq!(
            files[0].1.metadata[1..],
            [
                ("dofray:exposure_ev".to_string(), "0".to_string()),
                ("dofray:tonemap".to_string(), "clip".to_string())
            ]
        );
        assert_eq!(files[1].0, PathBuf::from("d/x.aovs.exr"));
        assert_eq!(files[1].1, img);
        let agx = View::default();
        assert_eq!(
            output_files(Path::new("x.exr"), img.clone(), agx),
            vec![(PathBuf::from("x.exr"), img.clone())]
        );
    }

    #[test]
    fn only_display_files_are_tone_mapped() {
        let bright = Vec3::new(4.0, 1.0, 0.25);
        let img = OutputImage {
            rgb: RgbImage {
                width: 1,
                height: 1,
                pixels: vec![bright],
            },
            layers: Vec::new(),
            metadata: Vec::new(),
        };
        let view = View {
            exposure_ev: 1.0,
            tonemap: crate::io::image::tonemap::Tonemap::Filmic,
        };
        for linear in ["x.exr", "x.pfm"] {
            let f = output_files(Path::new(linear), img.clone(), view);
            assert_eq!(f[0].1, img, "{linear}");
        }
        let f = output_files(Path::new("x.png"), img.clone(), view);
        assert_eq!(f[0].1.rgb.pixels, vec![view.display(bright)]);
        assert_eq!(f[0].1.metadata[1].1, "filmic");
    }
}
