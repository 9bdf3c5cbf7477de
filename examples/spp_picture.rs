//! Renders a scene with adaptive sampling and writes its beauty image and
//! its `spp` AOV side by side as a PNG (the picture in docs/outputs.md):
//!
//! ```text
//! cargo run --release --example spp_picture -- scenes/adaptive_defocus.toml docs/images/adaptive_spp.png
//! ```
//!
//! The spp map is grey, `n / max_spp` (white = max_spp, black = 0).

use dofray::io::image::{OutputImage, RgbImage, write_output};
use dofray::render;
use dofray::scene::build::{Overrides, load_scene_file};
use glam::Vec3;
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (scene, out) = (Path::new(&args[1]), Path::new(&args[2]));
    let overrides = Overrides {
        width: Some(320),
        height: Some(240),
        aovs: Some(Vec::new()),
        ..Default::default()
    };
    let l = load_scene_file(scene, &overrides).unwrap_or_else(|e| panic!("{e}"));
    let r = render::render(&l.scene, &l.settings, None).unwrap();
    let max = l.settings.max_spp() as f32;
    let (w, h) = (r.width as usize, r.height as usize);
    let mut pixels = Vec::with_capacity(2 * w * h);
    for y in 0..h {
        pixels.extend_from_slice(&r.pixels[y * w..(y + 1) * w]);
        // Linear grey n/max, written sRGB-encoded by the PNG writer.
        pixels.extend(
            r.spp[y * w..(y + 1) * w]
                .iter()
                .map(|&n| Vec3::splat(n as f32 / max)),
        );
    }
    let image = OutputImage {
        rgb: RgbImage {
            width: 2 * w as u32,
            height: h as u32,
            pixels,
        },
        layers: Vec::new(),
        metadata: vec![("dofray:mean_spp".into(), format!("{:.2}", r.mean_spp()))],
    };
    write_output(out, &image).unwrap();
    println!(
        "wrote {} (mean {:.1} spp, max {max})",
        out.display(),
        r.mean_spp()
    );
}
