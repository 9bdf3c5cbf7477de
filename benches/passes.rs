//! Cost of rendering in passes (`dofray render`'s schedule,
//! `tools::render::pass_schedule`, with its smallest step of 1 sample:
//! the most passes it makes) against one pass of the same samples:
//! the demo at 320×180, 64 spp, sobol, with a cancel flag in both (so both
//! keep the backup copy of the sums per pass). Runs alternate, 5 each; the
//! median wall-clock seconds and their ratio are printed.
//!
//! `cargo bench --bench passes`

use dofray::render::{Advance, Progressive};
use dofray::scene::build::Overrides;
use dofray::tools::{load_scene, render::pass_schedule};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

fn main() {
    let overrides = Overrides {
        width: Some(320),
        height: Some(180),
        spp: Some(64),
        sampler: Some("sobol".into()),
        ..Overrides::default()
    };
    let loaded = load_scene(None, &overrides).expect("demo");
    let (scene, settings) = (&loaded.scene, &loaded.settings);
    let flag = AtomicBool::new(false);
    let one = || {
        let mut p = Progressive::new(scene, settings).unwrap();
        assert_eq!(p.advance(settings.spp, Some(&flag), None), Advance::Done);
        p.image()
    };
    let passes = || {
        let mut p = Progressive::new(scene, settings).unwrap();
        for t in pass_schedule(0, settings.spp, 1) {
            assert_eq!(p.advance(t, Some(&flag), None), Advance::Done);
        }
        p.image()
    };
    assert_eq!(one().pixels, passes().pixels, "same image");
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        let t = Instant::now();
        std::hint::black_box(one());
        a.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        std::hint::black_box(passes());
        b.push(t.elapsed().as_secs_f64());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (ma, mb) = (median(&mut a), median(&mut b));
    println!(
        "one pass: {ma:.3} s, {} passes: {mb:.3} s, ratio {:.3} (median of 5, {} threads)",
        pass_schedule(0, settings.spp, 1).len(),
        mb / ma,
        rayon::current_num_threads()
    );
}
