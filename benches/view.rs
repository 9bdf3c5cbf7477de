//! Viewer benchmark (`cargo bench --bench view`; plain `Instant`, no
//! harness), on the demo scene at 640×360:
//!
//! - latency: a focus click → the first updated frame (the preview),
//!   median of 10 clicks at alternating pixels;
//! - time to 16 spp at full resolution after a change (preview + passes
//!   1, 2, 4, 8, 16, sobol), against one batch render of 16 spp
//!   (`dofray render --spp 16 --sampler sobol` as library calls), as a
//!   ratio within the run: five alternating pairs, the median of their
//!   ratios and the ratio of the fastest of each (the least disturbed by
//!   other work on a shared machine), and the CPU seconds of each side
//!   (not inflated by other work).
//!
//! - `D` (when Open Image Denoise is found, docs/denoising.md): a focus
//!   click → the first denoised frame, median of 10 clicks; and the time
//!   to 16 spp after a change with `D` on against off, alternating pairs.
//!
//! Idle CPU of the converged window is measured with `ps` under Xvfb
//! (docs/viewer.md).

mod common;

use common::cpu_seconds;
use dofray::scene::build::Overrides;
use dofray::tools::{DEMO_SCENE, load_scene};
use dofray::view::Viewer;
use dofray::view::input::{Event, Key};
use std::time::{Duration, Instant};

fn main() {
    let o = Overrides {
        spp: Some(16),
        sampler: Some("sobol".into()),
        ..Default::default()
    };
    let mut v = Viewer::from_text(DEMO_SCENE, "demo", o.clone()).expect("demo builds");
    let (w, h) = v.size();
    println!("demo {w}x{h}, {} threads", rayon::current_num_threads());
    assert!(v.wait_converged(Duration::from_secs(600)));
    let mut lat = Vec::new();
    for i in 0..10 {
        let (x, y) = if i % 2 == 0 { (320, 250) } else { (150, 240) };
        let t = Instant::now();
        v.event(Event::Click {
            x: x as f64,
            y: y as f64,
        });
        assert!(v.wait_frame(Duration::from_secs(60)));
        lat.push(t.elapsed().as_secs_f64());
        // Let it get into the full passes before the next click.
        v.wait_frame(Duration::from_secs(60));
    }
    lat.sort_by(f64::total_cmp);
    println!(
        "click -> first frame: median {:.1} ms, min {:.1} ms, max {:.1} ms",
        lat[5] * 1e3,
        lat[0] * 1e3,
        lat[9] * 1e3
    );
    // Time to 16 spp after a change vs a batch render.
    let mut view_s = Vec::new();
    let mut batch_s = Vec::new();
    let (mut view_cpu, mut batch_cpu) = (0.0, 0.0);
    const PAIRS: usize = 5;
    for i in 0..PAIRS {
        let c = cpu_seconds();
        let t = Instant::now();
        v.event(Event::Click {
            x: if i % 2 == 0 { 320.0 } else { 150.0 },
            y: 245.0,
        });
        assert!(v.wait_converged(Duration::from_secs(600)));
        view_s.push(t.elapsed().as_secs_f64());
        view_cpu += cpu_seconds() - c;
        // The batch render of what the viewer shows (its focus after the
        // click: `lens_light_sampling = "auto"` decides per light from the
        // focus, so the scene's own focus would do other work), written
        // as `W` writes it and loaded as `dofray render` loads a file.
        let shown =
            std::env::temp_dir().join(format!("dofray-view-bench-{}.toml", std::process::id()));
        v.write_scene_to(&shown).unwrap();
        let c = cpu_seconds();
        let t = Instant::now();
        let l = load_scene(Some(&shown), &o).unwrap();
        let r = dofray::render::render(&l.scene, &l.settings, None).unwrap();
        batch_s.push(t.elapsed().as_secs_f64());
        batch_cpu += cpu_seconds() - c;
        assert_eq!(r.width, w);
        let _ = std::fs::remove_file(&shown);
    }
    let ratios: Vec<f64> = view_s.iter().zip(&batch_s).map(|(v, b)| v / b).collect();
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "to 16 spp ({PAIRS} alternating pairs): viewer (preview + 1,2,4,8,16) median {:.3} s, min {:.3} s; batch (load + render) median {:.3} s, min {:.3} s",
        median(&view_s),
        min(&view_s),
        median(&batch_s),
        min(&batch_s)
    );
    println!(
        "viewer / batch: median of the pairs' ratios {:.3}, ratio of the minimums {:.3}",
        median(&ratios),
        min(&view_s) / min(&batch_s)
    );
    println!(
        "CPU seconds (all threads, {PAIRS} runs each): viewer {view_cpu:.2}, batch {batch_cpu:.2}: ratio {:.3}",
        view_cpu / batch_cpu
    );
    denoise_figures(&mut v);
}

/// The `D` figures; skipped, saying why, without the library.
fn denoise_figures(v: &mut Viewer) {
    if let Err(e) = dofray::denoise::Denoiser::shared() {
        println!("D: not measured: {e}");
        return;
    }
    v.event(Event::Key(Key::Denoise));
    // Each click from rest: converged, and its last pass denoised.
    assert!(v.wait_denoised(Duration::from_secs(600)));
    let (mut lat, mut parts) = (Vec::new(), Vec::new());
    for i in 0..10 {
        let t = Instant::now();
        v.event(Event::Click {
            x: if i % 2 == 0 { 320.0 } else { 150.0 },
            y: 250.0,
        });
        assert!(v.wait_first_denoised(Duration::from_secs(60)));
        lat.push(t.elapsed().as_secs_f64());
        let d = v.denoised().expect("a denoised frame");
        let pass = d.source.pass_seconds;
        parts.push((
            (d.requested - t).as_secs_f64(),
            pass,
            d.seconds,
            (d.done - d.requested).as_secs_f64(),
        ));
        assert!(v.wait_denoised(Duration::from_secs(600)));
    }
    lat.sort_by(f64::total_cmp);
    println!(
        "D: click -> first denoised frame: median {:.0} ms, min {:.0} ms, max {:.0} ms",
        lat[5] * 1e3,
        lat[0] * 1e3,
        lat[9] * 1e3
    );
    let med = |f: fn(&(f64, f64, f64, f64)) -> f64| {
        let mut v: Vec<f64> = parts.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[5] * 1e3
    };
    println!(
        "   of it (medians): click -> the 1-spp pass handed to the denoiser {:.0} ms (the pass itself {:.0} ms), OIDN {:.0} ms, handed -> denoised {:.0} ms",
        med(|p| p.0),
        med(|p| p.1),
        med(|p| p.2),
        med(|p| p.3)
    );
    // Time to 16 spp after a change, D on (odd) and off (even); each
    // click moves the focus (three points in turn).
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for i in 0..8 {
        v.event(Event::Key(Key::Denoise));
        let t = Instant::now();
        v.event(Event::Click {
            x: [320.0, 150.0, 240.0][i % 3],
            y: 245.0,
        });
        assert!(v.wait_converged(Duration::from_secs(600)));
        let s = t.elapsed().as_secs_f64();
        // D was on before the first press of the loop.
        if i % 2 == 1 { on.push(s) } else { off.push(s) }
    }
    on.sort_by(f64::total_cmp);
    off.sort_by(f64::total_cmp);
    println!(
        "D: to 16 spp after a change (4 each, alternating): on median {:.3} s, off median {:.3} s, ratio {:.3}; minimums {:.3} / {:.3} = {:.3}",
        on[2],
        off[2],
        on[2] / off[2],
        on[0],
        off[0],
        on[0] / off[0]
    );
}
