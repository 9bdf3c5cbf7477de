//! The denoiser's figures of docs/benchmarks.md ("Denoising"): relMSE of
//! noisy and denoised renders against a high-spp reference, the noisy spp
//! that would match the denoised 16-spp error (by the 1/spp law), the
//! denoise time at two sizes against the 16-spp render time, and the bias
//! on a converged image. Needs Open Image Denoise (docs/denoising.md).
//!
//! ```text
//! cargo run --release --example denoise_error -- [SCENE.toml ...] [--ref-spp N] [--width W]
//! cargo run --release --example denoise_error -- --width 320 --ref-spp 1024
//! ```
//!
//! Without scenes it measures the built-in demo. relMSE is the mean over
//! pixels and channels of `(x − r)² / (r² + 0.01)`.

use dofray::denoise::{Denoiser, Guides, Quality, Request};
use dofray::io::denoised::layer_rgb;
use dofray::render::{self, Rendered};
use dofray::scene::build::{LoadedScene, Overrides};
use glam::Vec3;
use std::path::PathBuf;
use std::time::Instant;

fn rel_mse(a: &[Vec3], r: &[Vec3]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(r)
        .flat_map(|(a, r)| (0..3).map(move |i| (f64::from(a[i]), f64::from(r[i]))))
        .map(|(a, r)| (a - r).powi(2) / (r * r + 0.01))
        .sum();
    s / (a.len() as f64 * 3.0)
}

fn load(scene: Option<&PathBuf>, o: &Overrides) -> LoadedScene {
    dofray::tools::load_scene(scene.map(|p| p.as_path()), o).expect("scene loads")
}

fn render_at(l: &LoadedScene, spp: u32) -> (Rendered, f64) {
    let mut s = l.settings.clone();
    s.spp = spp;
    s.adaptive = None;
    for a in [
        dofray::render::aov::Aov::Albedo,
        dofray::render::aov::Aov::Normal,
    ] {
        if !s.aovs.contains(&a) {
            s.aovs.push(a);
        }
    }
    let t = Instant::now();
    let r = render::render(&l.scene, &s, None).expect("renders");
    (r, t.elapsed().as_secs_f64())
}

/// The settings compared: OIDN's quality and whether the guides are
/// prefiltered; the first is what `dofray render --denoise` uses.
type Config = (Quality, Option<Quality>);
const CONFIGS: [Config; 6] = [
    (Quality::High, Some(Quality::High)),
    (Quality::Balanced, Some(Quality::Balanced)),
    (Quality::Balanced, Some(Quality::Fast)),
    (Quality::High, None),
    (Quality::Balanced, None),
    (Quality::Fast, None),
];

fn config_name((q, pre): Config) -> String {
    match pre {
        Some(p) => format!("{}+pre:{}", q.name(), p.name()),
        None => q.name().to_string(),
    }
}

fn denoise(d: &Denoiser, r: &Rendered) -> (Vec<Vec3>, f64) {
    denoise_with(d, r, CONFIGS[0])
}

fn denoise_with(d: &Denoiser, r: &Rendered, (quality, prefilter): Config) -> (Vec<Vec3>, f64) {
    let albedo = layer_rgb(&r.layers, "albedo").expect("albedo");
    let normal = layer_rgb(&r.layers, "normal").expect("normal");
    let out = d
        .denoise(&Request {
            width: r.width,
            height: r.height,
            beauty: &r.pixels,
            guides: Some(Guides {
                albedo: &albedo,
                normal: &normal,
            }),
            quality,
            prefilter,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()) as u32,
        })
        .expect("denoises");
    (out.pixels, out.seconds)
}

/// relMSE and seconds of each of [`CONFIGS`] on each render.
fn compare_configs(d: &Denoiser, renders: &[(u32, Rendered)], reference: &Rendered) {
    println!("  relMSE denoised (seconds) by setting:");
    for (spp, r) in renders {
        let cells: Vec<String> = CONFIGS
            .iter()
            .map(|&c| {
                let (dn, td) = denoise_with(d, r, c);
                format!(
                    "{} {:.5} ({td:.2} s)",
                    config_name(c),
                    rel_mse(&dn, &reference.pixels)
                )
            })
            .collect();
        println!("  {spp:>3}  {}", cells.join("  "));
    }
}

fn mean(v: &[Vec3]) -> f64 {
    v.iter()
        .map(|c| f64::from(c.x + c.y + c.z) / 3.0)
        .sum::<f64>()
        / v.len() as f64
}

fn main() {
    let mut scenes = Vec::new();
    let (mut ref_spp, mut width) = (1024u32, 320i64);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--ref-spp" => {
                ref_spp = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("--ref-spp N")
            }
            "--width" => width = args.next().and_then(|v| v.parse().ok()).expect("--width W"),
            _ => scenes.push(PathBuf::from(a)),
        }
    }
    let d = Denoiser::find().unwrap_or_else(|e| panic!("{e}"));
    println!("{}", d.describe());
    let list: Vec<Option<PathBuf>> = if scenes.is_empty() {
        vec![None]
    } else {
        scenes.into_iter().map(Some).collect()
    };
    for scene in &list {
        let o = Overrides {
            width: Some(width),
            ..Default::default()
        };
        let l = load(scene.as_ref(), &o);
        let name = scene
            .as_ref()
            .map_or("demo".into(), |p| p.display().to_string());
        let (reference, t_ref) = render_at(&l, ref_spp);
        println!(
            "{name} {}x{}: reference {ref_spp} spp in {t_ref:.1} s",
            reference.width, reference.height
        );
        println!("  spp  relMSE noisy  relMSE denoised  render s  denoise s");
        let mut at16 = (0.0, 0.0);
        let mut renders = Vec::new();
        for spp in [4, 16, 64] {
            let (r, t) = render_at(&l, spp);
            renders.push((spp, r.clone()));
            let (dn, td) = denoise(&d, &r);
            let (en, ed) = (
                rel_mse(&r.pixels, &reference.pixels),
                rel_mse(&dn, &reference.pixels),
            );
            if spp == 16 {
                at16 = (en, ed);
            }
            println!("  {spp:>3}  {en:>12.5}  {ed:>15.5}  {t:>8.2}  {td:>9.3}");
        }
        println!(
            "  noisy spp for the denoised 16-spp error (1/spp law): {:.0}",
            16.0 * at16.0 / at16.1
        );
        compare_configs(&d, &renders, &reference);
        let (dn, _) = denoise(&d, &reference);
        println!(
            "  bias on the {ref_spp}-spp image: mean {:+.3} %, relMSE denoised vs itself {:.2e}",
            100.0 * (mean(&dn) / mean(&reference.pixels) - 1.0),
            rel_mse(&dn, &reference.pixels)
        );
    }
    for (w, h) in [(640, 360), (1920, 1080)] {
        let o = Overrides {
            width: Some(w),
            height: Some(h),
            ..Default::default()
        };
        let l = load(None, &o);
        let (r, t) = render_at(&l, 16);
        println!("demo {w}x{h}: 16 spp render {t:.2} s");
        for c in CONFIGS {
            let (_, td) = denoise_with(&d, &r, c);
            println!(
                "  {:<16} denoise {td:.3} s ({:.0} % of the render)",
                config_name(c),
                100.0 * td / t
            );
        }
    }
}
