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
//! Idle CPU of the converged window is measured with `ps` under Xvfb
//! (docs/viewer.md).

mod common;

use common::cpu_seconds;
use dofray::scene::build::Overrides;
use dofray::tools::{DEMO_SCENE, load_scene};
use dofray::view::Viewer;
use dofray::view::input::Event;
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
}
