//! Unit tests of the render loop: adaptive sampling, passes, cancel and
//! resume.

use super::*;
use crate::scene::build::{LoadedScene, load_scene_text};
use std::sync::atomic::Ordering;

fn load(text: &str) -> LoadedScene {
    load_scene_text(text).unwrap_or_else(|e| panic!("{e}"))
}

/// Left half: a checker wall far out of focus; right half: a checker
/// wall in focus.
const SPLIT: &str = r#"
[film]
width = 48
height = 32
[render]
max_depth = 2
adaptive = { min_spp = 8, max_spp = 64, threshold = 0.05 }
[camera]
position = [0, 0, 0]
look_at = [0, 0, -1]
fov = 40
[camera.lens]
aperture_radius = 0.3
focus_distance = 8
[textures.fine]
type = "checker"
even = 0.9
odd = 0.05
scale = 20
[textures.coarse]
type = "checker"
even = 0.9
odd = 0.05
scale = 2
[materials.near]
type = "diffuse"
albedo = "fine"
[materials.far]
type = "diffuse"
albedo = "coarse"
[[shapes]]
type = "quad"
corner = [-10, -10, -2]
edge_u = [10, 0, 0]
edge_v = [0, 20, 0]
material = "near"
[[shapes]]
type = "quad"
corner = [0, -10, -8]
edge_u = [10, 0, 0]
edge_v = [0, 20, 0]
material = "far"
[[lights]]
type = "directional"
direction = [0, 0, -1]
irradiance = 3
"#;

/// `SPLIT` without adaptive sampling, at `spp` with `sampler` and the
/// focus, normal and spp AOVs.
fn split_plain(sampler: &str, spp: u32) -> LoadedScene {
    let render_keys = format!("spp = {spp}\nsampler = \"{sampler}\"");
    load(
        &SPLIT
            .replace(
                "adaptive = { min_spp = 8, max_spp = 64, threshold = 0.05 }",
                &render_keys,
            )
            .replace(
                "height = 32",
                "height = 32\naovs = [\"focus\", \"normal\", \"spp\"]",
            ),
    )
}

#[test]
fn passes_sum_to_the_batch_render_bit_for_bit() {
    // Sequences (independent, sobol) at any pass boundary; patterns
    // laid out for the total (stratified, zsobol) once the total is
    // reached.
    for (sampler, boundaries) in [
        ("independent", vec![1, 3, 8]),
        ("sobol", vec![2, 4, 8]),
        ("stratified", vec![1, 5, 8]),
        ("zsobol", vec![4, 8]),
    ] {
        let l = split_plain(sampler, 8);
        let mut p = Progressive::new(&l.scene, &l.settings).unwrap();
        for &b in &boundaries {
            assert_eq!(p.advance(b, None, None), Advance::Done);
            assert_eq!(p.spp(), b);
            if matches!(sampler, "independent" | "sobol") {
                let mut s = l.settings.clone();
                s.spp = b;
                let batch = render(&l.scene, &s, None).unwrap();
                assert_eq!(p.pixels(), batch.pixels, "{sampler} at {b} spp");
            }
        }
        let batch = render(&l.scene, &l.settings, None).unwrap();
        let got = p.image();
        assert_eq!(got.pixels, batch.pixels, "{sampler}");
        assert_eq!(got.spp, batch.spp, "{sampler}");
        for (a, b) in got.layers.iter().zip(&batch.layers) {
            assert!(a.data == b.data, "{sampler}: layer {:?}", a.name);
        }
        assert_eq!(got.stats.samples, batch.stats.samples);
    }
}

#[test]
fn a_cancelled_pass_leaves_the_last_whole_one() {
    let l = split_plain("sobol", 8);
    let mut p = Progressive::new(&l.scene, &l.settings).unwrap();
    p.advance(2, None, None);
    let before = p.state().clone();
    let cancel = AtomicBool::new(true);
    assert_eq!(p.advance(8, Some(&cancel), None), Advance::Cancelled);
    assert_eq!(p.state(), &before);
    assert_eq!(p.spp(), 2);
    // Resumed from the saved state on another thread count, it ends
    // where an uninterrupted render does.
    let mut s = l.settings.clone();
    s.threads = Some(1);
    let mut q = Progressive::resume(&l.scene, &s, before).unwrap();
    cancel.store(false, Ordering::Relaxed);
    assert_eq!(q.advance(8, Some(&cancel), None), Advance::Done);
    let batch = render(&l.scene, &l.settings, None).unwrap();
    assert_eq!(q.image().pixels, batch.pixels);
}

#[test]
fn a_pass_cancelled_part_way_leaves_the_state_it_started_from() {
    // Cancelled after its first tile (from the progress callback): the
    // tiles done are undone, whether the pass started from a fresh state
    // (restored by clearing, no copy) or from one with samples (restored
    // from the copy).
    let l = split_plain("sobol", 8);
    let fresh = Progressive::new(&l.scene, &l.settings)
        .unwrap()
        .state()
        .clone();
    let cancel = AtomicBool::new(false);
    let stop_after_a_tile = |done: u64, _: u64| {
        if done > 0 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let mut p = Progressive::new(&l.scene, &l.settings).unwrap();
    let r = p.advance(2, Some(&cancel), Some(&stop_after_a_tile));
    assert_eq!(r, Advance::Cancelled);
    // (`assert!`: a failure would print every pixel.)
    assert!(p.state() == &fresh, "a cancelled first pass left samples");
    assert_eq!(p.spp(), 0);
    // The render goes on from there as if nothing had happened.
    cancel.store(false, Ordering::Relaxed);
    assert_eq!(p.advance(2, Some(&cancel), None), Advance::Done);
    let before = p.state().clone();
    assert!(before.beauty.iter().all(|a| a.n == 2));
    let r = p.advance(8, Some(&cancel), Some(&stop_after_a_tile));
    assert_eq!(r, Advance::Cancelled);
    assert!(p.state() == &before, "a cancelled second pass left samples");
    cancel.store(false, Ordering::Relaxed);
    assert_eq!(p.advance(8, Some(&cancel), None), Advance::Done);
    let batch = render(&l.scene, &l.settings, None).unwrap();
    assert_eq!(p.image().pixels, batch.pixels);
}

#[test]
fn a_render_advanced_or_dropped_is_the_batch_render_or_gone() {
    let l = split_plain("sobol", 8);
    let go = AtomicBool::new(false);
    let mut p = Some(Progressive::new(&l.scene, &l.settings).unwrap());
    for n in [1, 2, 4, 8] {
        p = p.unwrap().advance_or_drop(n, &go, None);
    }
    let batch = render(&l.scene, &l.settings, None).unwrap();
    assert_eq!(p.unwrap().image().pixels, batch.pixels);
    let stop = AtomicBool::new(true);
    let q = Progressive::new(&l.scene, &l.settings).unwrap();
    assert!(q.advance_or_drop(8, &stop, None).is_none());
}

#[test]
fn adaptive_rounds_resume_where_they_stopped() {
    let l = load(&SPLIT.replace("max_depth = 2", "max_depth = 2\nsampler = \"sobol\""));
    let batch = render(&l.scene, &l.settings, None).unwrap();
    let mut p = Progressive::new(&l.scene, &l.settings).unwrap();
    p.advance(16, None, None);
    assert_eq!(p.state().rounds_done, 2);
    let state = p.state().clone();
    let mut q = Progressive::resume(&l.scene, &l.settings, state).unwrap();
    q.advance(u32::MAX, None, None);
    let got = q.image();
    assert_eq!(got.pixels, batch.pixels);
    assert_eq!(got.spp, batch.spp);
}

#[test]
fn a_state_of_another_size_is_refused() {
    let l = split_plain("sobol", 8);
    let mut s = l.settings.clone();
    s.width = 10;
    let state = Progressive::new(&l.scene, &s).unwrap().state().clone();
    let e = Progressive::resume(&l.scene, &l.settings, state)
        .err()
        .unwrap();
    assert!(
        matches!(e, ResumeError::State(StateError::Size { got: 320, .. })),
        "{e}"
    );
}

#[test]
fn normal_quantile_known_values() {
    for (p, z) in [
        (0.975, 1.959_963_985),
        (0.5, 0.0),
        (0.995, 2.575_829_304),
        (0.01, -2.326_347_874),
    ] {
        assert!(
            (normal_quantile(p) - z).abs() < 1e-7,
            "{p}: {}",
            normal_quantile(p)
        );
    }
    let a = Adaptive::default();
    assert!((a.z() - 1.96).abs() < 1e-3);
}

#[test]
fn relative_mse_definition() {
    let r = vec![Vec3::new(1.0, 0.0, 2.0)];
    assert_eq!(relative_mse(&r, &r), 0.0);
    let x = vec![Vec3::new(2.0, 0.1, 2.0)];
    let want = (1.0 / 1.01 + 0.01 / 0.01) / 3.0;
    assert!((relative_mse(&x, &r) - want).abs() < 1e-6);
}

#[test]
fn adaptive_puts_samples_where_the_blur_is() {
    let l = load(SPLIT);
    let a = l.settings.adaptive.expect("adaptive");
    assert_eq!(l.settings.spp, 64);
    let r = render(&l.scene, &l.settings, None).unwrap();
    for &n in &r.spp {
        assert!(
            (a.min_spp..=a.max_spp).contains(&n) && n % a.min_spp == 0,
            "{n}"
        );
    }
    let side = |left: bool| {
        let v: Vec<f64> = (0..r.spp.len())
            .filter(|i| ((i % 48) < 24) == left)
            .map(|i| r.spp[i] as f64)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (blurred, sharp) = (side(true), side(false));
    assert!(
        blurred > 2.0 * sharp,
        "blurred side {blurred} spp, sharp side {sharp} spp"
    );
    assert_eq!(
        r.stats.samples,
        r.spp.iter().map(|&n| n as u64).sum::<u64>()
    );
}

#[test]
fn adaptive_is_deterministic_across_thread_counts() {
    let l = load(SPLIT);
    let mut s1 = l.settings.clone();
    s1.threads = Some(1);
    let mut s3 = l.settings.clone();
    s3.threads = Some(3);
    let a = render(&l.scene, &s1, None).unwrap();
    let b = render(&l.scene, &s3, None).unwrap();
    assert_eq!(a.pixels, b.pixels);
    assert_eq!(a.spp, b.spp);
}

#[test]
fn pixels_at_max_spp_equal_the_uniform_render() {
    // Batches continue the sample indices: a pixel that ran to max_spp
    // took exactly the samples of a uniform max_spp render, summed in
    // the same order.
    // (Sequences only: `stratified` stratifies each adaptive round on
    // its own, see `Sampler::with_rounds`.)
    let l = load(
        &SPLIT
            .replace("threshold = 0.05", "threshold = 1e-4")
            .replace("max_depth = 2", "max_depth = 2\nsampler = \"sobol\""),
    );
    let adaptive = render(&l.scene, &l.settings, None).unwrap();
    let mut uniform = l.settings.clone();
    uniform.adaptive = None;
    let u = render(&l.scene, &uniform, None).unwrap();
    let at_max: Vec<usize> = (0..u.pixels.len())
        .filter(|&i| adaptive.spp[i] == 64)
        .collect();
    assert!(at_max.len() > 100, "{}", at_max.len());
    for i in at_max {
        assert_eq!(adaptive.pixels[i], u.pixels[i], "pixel {i}");
    }
}

/// A crop's pixels and layers are those of the full render, bit for bit,
/// for every sampler and with adaptive sampling (whose rounds look at 3×3
/// neighbourhoods: [`Settings::render_window`] renders the margin), and
/// the stats count the margin's samples.
#[test]
fn crops_are_the_full_renders_pixels_for_every_sampler() {
    let l = load(SPLIT);
    let crops = [
        Window {
            x0: 5,
            y0: 3,
            x1: 29,
            y1: 21,
        },
        Window {
            x0: 24,
            y0: 0,
            x1: 48,
            y1: 32,
        },
        Window {
            x0: 0,
            y0: 31,
            x1: 1,
            y1: 32,
        },
    ];
    for kind in crate::sampling::sampler::SamplerKind::NAMES {
        for adaptive in [false, true] {
            let mut s = l.settings.clone();
            s.sampler = crate::sampling::sampler::SamplerKind::from_name(kind).unwrap();
            s.aovs = vec![Aov::Spp, Aov::Depth, Aov::Focus];
            if !adaptive {
                s.adaptive = None;
                s.spp = 8;
            }
            let full = render(&l.scene, &s, None).unwrap();
            for c in crops {
                let mut sc = s.clone();
                sc.crop = Some(c);
                let part = render(&l.scene, &sc, None).unwrap();
                assert_eq!((part.width, part.height), (c.width(), c.height()));
                let at = |x: u32, y: u32| (y * s.width + x) as usize;
                let want: Vec<Vec3> = (c.y0..c.y1)
                    .flat_map(|y| (c.x0..c.x1).map(move |x| (x, y)))
                    .map(|(x, y)| full.pixels[at(x, y)])
                    .collect();
                assert!(
                    part.pixels == want,
                    "{kind}, adaptive {adaptive}, crop {c}: pixels differ"
                );
                for (lp, lf) in part.layers.iter().zip(&full.layers) {
                    let n = lf.channels.len();
                    let want: Vec<f32> = (c.y0..c.y1)
                        .flat_map(|y| (c.x0..c.x1).map(move |x| (x, y)))
                        .flat_map(|(x, y)| lf.data[at(x, y) * n..(at(x, y) + 1) * n].to_vec())
                        .collect();
                    let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                    assert!(
                        bits(&lp.data) == bits(&want),
                        "{kind}, adaptive {adaptive}, crop {c}: layer {} differs",
                        lp.name
                    );
                }
                assert!(part.stats.samples >= part.spp.iter().map(|&n| u64::from(n)).sum());
            }
        }
    }
}
