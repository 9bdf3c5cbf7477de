//! The denoiser's figures of docs/benchmarks.md ("Denoising"): relMSE of
//! noisy and denoised renders against a high-spp reference, the noisy spp
//! that would match the denoised 16-spp error (by the 1/spp law), the
//! denoise time at two sizes against the 16-spp render time, and the bias
//! on a converged image. Needs Open Image Denoise (docs/denoising.md).
//!
//! ```text
//! cargo run --release --example denoise_error -- [SCENE.toml ...] [--ref-spp N] [--width W]
//!     [--pictures DIR] [--fireflies CLAMP,ROUGHNESS] [--no-timing]
//! cargo run --release --example denoise_error -- --width 320 --ref-spp 4096 --pictures docs/images
//! ```
//!
//! Without scenes it measures the built-in demo. relMSE is the mean over
//! pixels and channels of `(x − r)² / (r² + 0.01)`. The denoised figures
//! are those of `dofray render --denoise` (quality high, the guides
//! prefiltered as `tools::denoise::prefilter_for` says); a second table
//! compares OIDN's settings. `--pictures DIR` writes, per scene,
//! `DIR/denoise-NAME.png`: rows 4, 16 and 64 spp, columns noisy,
//! denoised, reference (the scene's exposure and tone curve).
//! `--fireflies C,R` renders 256 spp with `clamp_indirect = C`, with
//! `filter_glossy = R`, and with both, against the plain 256 spp: relMSE
//! noisy and denoised and the bias of the mean, and with `--pictures`
//! `DIR/fireflies-NAME.png` (the four 256-spp images, denoised, in a
//! row). `--no-timing` skips the 640×360 and 1080p timings.

use dofray::denoise::{Denoiser, Guides, Quality, Request};
use dofray::io::denoised::layer_rgb;
use dofray::io::image::tonemap::View;
use dofray::io::image::{OutputImage, RgbImage, write_output};
use dofray::render::{self, Rendered};
use dofray::scene::build::{LoadedScene, Overrides};
use dofray::tools::denoise::prefilter_for;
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
    render_with(l, spp, None, None)
}

/// [`render_at`] with the firefly controls.
fn render_with(
    l: &LoadedScene,
    spp: u32,
    clamp: Option<f32>,
    filter: Option<f32>,
) -> (Rendered, f64) {
    let mut s = l.settings.clone();
    s.spp = spp;
    s.clamp_indirect = clamp;
    s.filter_glossy = filter;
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

/// The denoise of `dofray render --denoise` for an image of `spp`.
fn denoise(d: &Denoiser, r: &Rendered, spp: u32) -> (Vec<Vec3>, f64) {
    denoise_with(d, r, (Quality::High, prefilter_for(Quality::High, spp)))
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

/// Writes `cells` (rows of equally sized images) as one PNG through `view`.
fn picture(path: &std::path::Path, cells: &[Vec<&[Vec3]>], w: usize, h: usize, view: View) {
    let cols = cells[0].len();
    let mut pixels = Vec::with_capacity(cols * w * cells.len() * h);
    for row in cells {
        for y in 0..h {
            for img in row {
                pixels.extend(img[y * w..(y + 1) * w].iter().map(|&p| view.display(p)));
            }
        }
    }
    let image = OutputImage {
        rgb: RgbImage {
            width: (cols * w) as u32,
            height: (cells.len() * h) as u32,
            pixels,
        },
        layers: Vec::new(),
        metadata: Vec::new(),
    };
    write_output(path, &image).expect("the picture is written");
    println!("  wrote {}", path.display());
}

/// The `--fireflies` figures of one scene at 256 spp.
fn fireflies(
    d: &Denoiser,
    l: &LoadedScene,
    reference: &Rendered,
    (clamp, rough): (f32, f32),
    pictures: Option<(&std::path::Path, &str)>,
) {
    println!("  256 spp, firefly controls: relMSE noisy, denoised; mean against the reference");
    let mut shown = Vec::new();
    for (what, c, f) in [
        ("none".to_string(), None, None),
        (format!("clamp_indirect = {clamp}"), Some(clamp), None),
        (format!("filter_glossy = {rough}"), None, Some(rough)),
        ("both".to_string(), Some(clamp), Some(rough)),
    ] {
        let (r, t) = render_with(l, 256, c, f);
        let (dn, _) = denoise(d, &r, 256);
        println!(
            "  {what:<24} {:.5}  {:.5}  mean {:+.2} % (denoised {:+.2} %)  {t:.1} s",
            rel_mse(&r.pixels, &reference.pixels),
            rel_mse(&dn, &reference.pixels),
            100.0 * (mean(&r.pixels) / mean(&reference.pixels) - 1.0),
            100.0 * (mean(&dn) / mean(&reference.pixels) - 1.0),
        );
        shown.push(dn);
    }
    if let Some((dir, name)) = pictures {
        let row: Vec<&[Vec3]> = shown.iter().map(|v| v.as_slice()).collect();
        let (w, h) = (reference.width as usize, reference.height as usize);
        picture(
            &dir.join(format!("fireflies-{name}.png")),
            &[row],
            w,
            h,
            l.settings.view,
        );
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
    let (mut pictures, mut fire, mut timing) = (None::<PathBuf>, None::<(f32, f32)>, true);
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
            "--pictures" => pictures = Some(PathBuf::from(args.next().expect("--pictures DIR"))),
            "--fireflies" => {
                let v = args.next().expect("--fireflies C,R");
                let (c, r) = v.split_once(',').expect("--fireflies C,R");
                fire = Some((c.parse().expect("C"), r.parse().expect("R")));
            }
            "--no-timing" => timing = false,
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
        let mut denoised = Vec::new();
        for spp in [4, 16, 64] {
            let (r, t) = render_at(&l, spp);
            renders.push((spp, r.clone()));
            let (dn, td) = denoise(&d, &r, spp);
            denoised.push(dn.clone());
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
        let stem = scene
            .as_ref()
            .and_then(|p| p.file_stem())
            .map_or("demo".into(), |s| s.to_string_lossy().into_owned());
        if let Some(dir) = &pictures {
            let rows: Vec<Vec<&[Vec3]>> = renders
                .iter()
                .zip(&denoised)
                .map(|((_, r), dn)| {
                    vec![
                        r.pixels.as_slice(),
                        dn.as_slice(),
                        reference.pixels.as_slice(),
                    ]
                })
                .collect();
            let (w, h) = (reference.width as usize, reference.height as usize);
            picture(
                &dir.join(format!("denoise-{stem}.png")),
                &rows,
                w,
                h,
                l.settings.view,
            );
        }
        if let Some(f) = fire {
            fireflies(
                &d,
                &l,
                &reference,
                f,
                pictures.as_deref().map(|p| (p, stem.as_str())),
            );
        }
        let (dn, _) = denoise(&d, &reference, ref_spp);
        println!(
            "  bias on the {ref_spp}-spp image: mean {:+.3} %, relMSE denoised vs itself {:.2e}",
            100.0 * (mean(&dn) / mean(&reference.pixels) - 1.0),
            rel_mse(&dn, &reference.pixels)
        );
    }
    let sizes: &[(i64, i64)] = if timing {
        &[(640, 360), (1920, 1080)]
    } else {
        &[]
    };
    for &(w, h) in sizes {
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
