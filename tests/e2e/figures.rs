//! The documentation's pictures are what the code renders today: every
//! figure listed in `docs/figures.txt` is rendered at a quarter of its
//! width and height (same samples per pixel, image-plane grid scaled with
//! the film) and compared with the committed picture in `docs/images/`.
//!
//! The measure: both are box-averaged in linear light to blocks of 8×8
//! picture pixels (2×2 small pixels), sRGB-encoded (0..1), and the mean
//! absolute difference is taken over the blocks where neither is clipped
//! (a picture pixel at white, or a small pixel at 1 or more: clipping before
//! the average, in the picture, and after it, in the render, disagree at
//! the rims of bright lights far beyond noise); at least half the picture
//! must be compared. A small pixel covers the same film as a 4×4 block of
//! the picture, so what remains is noise (the small render has 1/16 of the
//! picture's samples per block), the filter's width (in pixels, so 4 times
//! wider in the small render) and 8-bit rounding. Measured on today's
//! pictures that is 0.004 to 0.016 (the tilted lens the most); pictures of
//! another figure of the same size differ by 0.025 (hexagonal against
//! anamorphic bokeh) to 0.10, and by 0.029 to 0.035 for a focus or tilt
//! change ([`a_wrong_picture_fails`]). [`TOLERANCE`] = 0.02 sits between.
//! Renders are deterministic, so the measure is the same on every run.
//! Not detected at this scale: blade roundness (0.009) and jittered against
//! uniform grid sampling (0.004 to 0.008).
//!
//! The pictures' metadata (the PNG text chunks: lens, sampler, samples,
//! tone curve) must also be what a render gives today, key for key
//! ([`metadata_differences`]): a picture rendered before a default
//! changed (the sampler, lens light sampling, the tone curve, the demo's
//! lens) can look the same at this scale and still state old settings.
//!
//! Refresh the pictures after an intended change of the images with
//! `docs/render-figures.sh docs/images` (and say why in the commit).

use clap::Parser;
use dofray::io::image::srgb::linear_to_srgb;
use dofray::io::image::{RgbImage, load_image, read_text_metadata};
use dofray::scene::build::Overrides;
use dofray::tools::render::{JobRequest, RenderJob};
use std::path::{Path, PathBuf};

use crate::util;

/// Width, height and sample count are divided by this.
const SCALE: u32 = 4;

/// The images are compared in blocks of `POOL`×`POOL` small pixels.
const POOL: u32 = 2;

/// The least fraction of a picture that must be compared (not clipped).
const MIN_COMPARED: f64 = 0.5;

/// Largest mean absolute difference of sRGB values (0..1) between a small
/// render and the picture, compared in blocks; see the module docs.
const TOLERANCE: f64 = 0.02;

/// `dofray render`'s arguments, parsed by the binary's own declarations
/// of the overrides.
#[derive(Parser)]
struct RenderArgs {
    scene: Option<PathBuf>,
    #[arg(long)]
    demo: bool,
    #[command(flatten)]
    overrides: Overrides,
}

/// `(file name, render arguments)` of each line of `docs/figures.txt`.
fn figures() -> Vec<(String, RenderArgs)> {
    let root = util::repo_root();
    let list = std::fs::read_to_string(root.join("docs/figures.txt")).unwrap();
    list.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let mut words = l.split_whitespace();
            let name = words.next().unwrap().to_string();
            let args = RenderArgs::try_parse_from(std::iter::once("render").chain(words))
                .unwrap_or_else(|e| panic!("docs/figures.txt: {name}: {e}"));
            (name, args)
        })
        .collect()
}

/// Renders a figure at `1/SCALE` of the size and samples of the committed
/// picture (`width`×`height` pixels) into `dir`, through the library's
/// render command, and reads the PNG back (linear values) with its
/// metadata.
fn render_small(
    name: &str,
    args: &RenderArgs,
    width: u32,
    height: u32,
    dir: &Path,
) -> (RgbImage, Vec<(String, String)>) {
    let root = util::repo_root();
    let scene = args.scene.as_ref().map(|s| root.join(s));
    assert!(args.demo != scene.is_some(), "{name}: a scene or --demo");
    let full = dofray::tools::load_scene(scene.as_deref(), &args.overrides)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(
        (full.settings.width, full.settings.height),
        (width, height),
        "{name}: the committed picture has another size than its scene"
    );
    assert!(
        width.is_multiple_of(SCALE) && height.is_multiple_of(SCALE),
        "{name}: {width}x{height} is not a multiple of {SCALE}"
    );
    let mut o = args.overrides.clone();
    o.width = Some(i64::from(width / SCALE));
    o.height = Some(i64::from(height / SCALE));
    // `aperture_pixels` is in pixels of the scene's own size, so the
    // small render has the same blur relative to the picture as is.
    let out = dir.join(name);
    let request = JobRequest {
        scene: scene.clone(),
        output: Some(out.clone()),
        overrides: o,
        ..JobRequest::default()
    };
    let mut job = RenderJob::prepare(request).unwrap_or_else(|e| panic!("{name}: {e}"));
    let run = job.render(None, None).unwrap();
    job.write(run).unwrap();
    let metadata = read_text_metadata(&out).unwrap_or_default();
    (load_image(&out).unwrap(), metadata)
}

/// The differences between the metadata of a committed picture and of its
/// small render: `KEY: committed VALUE, today VALUE` for each key whose
/// value differs or that only one of them has.
fn metadata_differences(committed: &[(String, String)], today: &[(String, String)]) -> Vec<String> {
    use std::collections::BTreeMap;
    let a: BTreeMap<_, _> = committed.iter().cloned().collect();
    let b: BTreeMap<_, _> = today.iter().cloned().collect();
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    let show = |v: Option<&String>| v.map_or("(none)".to_string(), |v| format!("{v:?}"));
    keys.into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| {
            format!(
                "{k}: committed {}, today {}",
                show(a.get(k)),
                show(b.get(k))
            )
        })
        .collect()
}

/// Box-downscales `image` by `factor` in linear values (the last partial
/// rows and columns are dropped).
fn downscale(image: &RgbImage, factor: u32) -> RgbImage {
    let (w, h) = (image.width / factor, image.height / factor);
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let mut sum = glam::Vec3::ZERO;
            for dy in 0..factor {
                for dx in 0..factor {
                    sum +=
                        image.pixels[((y * factor + dy) * image.width + x * factor + dx) as usize];
                }
            }
            pixels.push(sum / (factor * factor) as f32);
        }
    }
    RgbImage {
        width: w,
        height: h,
        pixels,
    }
}

/// The largest of a pixel's channels.
fn max_channel(p: glam::Vec3) -> f32 {
    p.max_element()
}

/// Compares the small render with the committed picture (full size): the
/// mean absolute difference of their sRGB-encoded values (0..1) over the
/// blocks of `POOL`×`POOL` small pixels (`SCALE·POOL` squared picture
/// pixels) where neither image is clipped, and the fraction of blocks
/// compared. A block is left out where a pixel of the picture is white
/// (clipped at 1) or the small render is: clipping before the average
/// (the picture) and after it (the render) disagree at the rims of bright
/// lights, by far more than noise.
fn compare(small: &RgbImage, picture: &RgbImage) -> (f64, f64) {
    let factor = SCALE * POOL;
    let (w, h) = (picture.width / factor, picture.height / factor);
    let a = downscale(small, POOL);
    let b = downscale(picture, factor);
    assert_eq!((a.width, a.height), (w, h));
    let enc = |v: f32| f64::from(linear_to_srgb(v.clamp(0.0, 1.0)));
    let clipped = |img: &RgbImage, scale: u32, x: u32, y: u32| {
        (0..scale).any(|dy| {
            (0..scale).any(|dx| {
                max_channel(img.pixels[((y * scale + dy) * img.width + x * scale + dx) as usize])
                    >= 1.0
            })
        })
    };
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 0..h {
        for x in 0..w {
            if clipped(picture, factor, x, y) || clipped(small, POOL, x, y) {
                continue;
            }
            let (p, q) = (
                a.pixels[(y * w + x) as usize],
                b.pixels[(y * w + x) as usize],
            );
            sum += (0..3).map(|c| (enc(p[c]) - enc(q[c])).abs()).sum::<f64>();
            n += 1;
        }
    }
    (sum / (3 * n.max(1)) as f64, n as f64 / f64::from(w * h))
}

fn committed(name: &str) -> RgbImage {
    let p = util::repo_root().join("docs/images").join(name);
    load_image(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn committed_figures_match_todays_renders() {
    let dir = util::temp_dir("figures");
    let mut failed = Vec::new();
    let list = figures();
    assert!(list.len() >= 10, "docs/figures.txt lists {}", list.len());
    let mut stale = Vec::new();
    for (name, args) in &list {
        let picture = committed(name);
        let (small, metadata) = render_small(name, args, picture.width, picture.height, &dir);
        let (d, used) = compare(&small, &picture);
        eprintln!(
            "{name}: mean |difference| {d:.4} over {:.0} % of the picture",
            used * 100.0
        );
        if d > TOLERANCE || used < MIN_COMPARED {
            failed.push(format!("{name} ({d:.4})"));
        }
        let recorded = read_text_metadata(&util::repo_root().join("docs/images").join(name))
            .unwrap_or_default();
        assert!(!metadata.is_empty(), "{name}: the render wrote no metadata");
        for d in metadata_differences(&recorded, &metadata) {
            stale.push(format!("{name}: {d}"));
        }
    }
    assert!(
        failed.is_empty(),
        "pictures differ from today's renders by more than {TOLERANCE}: {failed:?}; \
         refresh them with docs/render-figures.sh docs/images"
    );
    assert!(
        stale.is_empty(),
        "pictures whose metadata is not today's:\n{}\nrefresh them with docs/render-figures.sh docs/images",
        stale.join("\n")
    );
}

/// The check tells pictures apart: the small render of one figure against
/// another committed picture of the same size (another bokeh shape, another
/// focus, a tilted lens, the pinhole) is outside the tolerance.
#[test]
fn a_wrong_picture_fails() {
    let dir = util::temp_dir("figures-wrong");
    let list = figures();
    let mut passed = Vec::new();
    for (rendered, wrong) in [
        ("camera-hexagon.png", "camera-anamorphic.png"),
        ("camera-hexagon.png", "camera-image.png"),
        ("camera-tilt-off.png", "camera-tilt-on.png"),
        ("seed-focal2-aperture64.png", "seed-pinhole.png"),
        ("seed-focal2-aperture64.png", "seed-focal5-aperture128.png"),
    ] {
        let args = &list.iter().find(|(n, _)| n == rendered).unwrap().1;
        let picture = committed(wrong);
        let (small, _) = render_small(rendered, args, picture.width, picture.height, &dir);
        let (d, _) = compare(&small, &picture);
        eprintln!("{rendered} against {wrong}: mean |difference| {d:.4}");
        if d <= TOLERANCE {
            passed.push(format!("{rendered} as {wrong} ({d:.4})"));
        }
    }
    assert!(passed.is_empty(), "wrong pictures pass: {passed:?}");
}
