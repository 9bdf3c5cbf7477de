//! Helpers shared by the io unit tests.

use super::image::{Layer, OutputImage, RgbImage};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// A fresh, empty directory for one test.
pub(crate) fn test_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dofray-image-io-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Files in `dir` that look like leftover temporary files.
pub(crate) fn temp_leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

/// A `width × height` image of smooth ramps and a sawtooth.
pub(crate) fn test_rgb(width: u32, height: u32) -> RgbImage {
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

/// `rgb` with no layers and no metadata.
pub(crate) fn output(rgb: RgbImage) -> OutputImage {
    OutputImage {
        rgb,
        layers: Vec::new(),
        metadata: Vec::new(),
    }
}

/// An image with every kind of layer and awkward metadata keys.
pub(crate) fn exr_test_image() -> OutputImage {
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
