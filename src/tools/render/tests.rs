use super::*;

#[test]
fn passes_double_then_step_by_an_eighth() {
    let pass_schedule = |start, total| pass_schedule(start, total, 1);
    assert_eq!(pass_schedule(0, 1), vec![1]);
    assert_eq!(pass_schedule(0, 16), vec![1, 2, 4, 6, 8, 10, 12, 14, 16]);
    let s = pass_schedule(0, 1024);
    assert_eq!(&s[..8], &[1, 2, 4, 8, 16, 32, 64, 128]);
    assert_eq!(&s[8..], &[256, 384, 512, 640, 768, 896, 1024]);
    // Resumed from 100: the boundaries after it, same as from 0.
    assert_eq!(pass_schedule(100, 1024)[0], 128);
    assert!(pass_schedule(1024, 1024).is_empty());
    for total in 1..300 {
        let s = pass_schedule(0, total);
        assert_eq!(*s.last().unwrap(), total);
        let cap = total.div_ceil(8).max(1);
        let mut prev = 0;
        for &b in &s {
            assert!(b > prev && b - prev <= cap.max(prev.min(cap)).max(1));
            prev = b;
        }
    }
}

#[test]
fn passes_hold_at_least_the_minimum_step() {
    // A short render: one pass after the first.
    assert_eq!(pass_schedule(1, 16, 22), vec![16]);
    // The demo at 64 spp, 85 ms a sample: steps of 11.
    let step = min_pass_step(1, 0.085);
    assert_eq!(step, 11);
    assert_eq!(pass_schedule(1, 64, step), vec![12, 23, 34, 45, 56, 64]);
    // Slow samples: the eighth-of-the-total schedule is kept.
    assert_eq!(min_pass_step(1, 5.0), 1);
    assert_eq!(pass_schedule(1, 16, 1), vec![2, 4, 6, 8, 10, 12, 14, 16]);
    // Degenerate timings fall back to single samples.
    assert_eq!(min_pass_step(1, 0.0), 1);
    assert_eq!(min_pass_step(4, f64::NAN), 1);
    assert_eq!(min_pass_step(1, 1e-12), u32::MAX);
    // Every schedule still ends at the total with growing counts.
    for step in [1, 3, 50, u32::MAX] {
        for total in 1..200 {
            let s = pass_schedule(0, total, step);
            assert_eq!(*s.last().unwrap(), total);
            assert!(s.windows(2).all(|w| w[0] < w[1]));
        }
    }
}

#[test]
fn progress_counts_samples_per_pixel_and_passes() {
    let d = std::env::temp_dir().join(format!("dofray-progress-{}", std::process::id()));
    let o = Overrides {
        width: Some(16),
        height: Some(8),
        spp: Some(40),
        threads: Some(1),
        ..Overrides::default()
    };
    let out = d.join("sub/p.png");
    let mut job = RenderJob::prepare(JobRequest {
        output: Some(out),
        overrides: o,
        ..JobRequest::default()
    })
    .unwrap();
    assert!(d.join("sub").is_dir(), "the output's folder is created");
    let seen = std::sync::Mutex::new(Vec::new());
    let record = |p: &RenderProgress| seen.lock().unwrap().push(*p);
    job.render(Some(&record), None).unwrap();
    let seen = seen.into_inner().unwrap();
    // One thread: reports in order, the samples never going back.
    assert!(seen.windows(2).all(|w| w[0].spp_done <= w[1].spp_done));
    assert!(seen.iter().all(|p| p.spp_total == 40 && !p.adaptive));
    // The first pass (1 spp) before the others are planned.
    assert!(seen.iter().any(|p| p.pass == 1 && p.passes.is_none()));
    assert!(
        seen.iter()
            .filter(|p| p.pass == 1)
            .all(|p| p.spp_done <= 1.0)
    );
    let last = seen.last().unwrap();
    assert_eq!(
        (last.spp_done, last.fraction, last.eta_s),
        (40.0, 1.0, Some(0.0))
    );
    assert_eq!(Some(last.pass), last.passes);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn progress_reads_in_samples_and_time() {
    let p = RenderProgress {
        spp_done: 12.7,
        spp_total: 4096,
        pass: 3,
        passes: Some(14),
        adaptive: false,
        fraction: 0.003,
        eta_s: Some(7.0 * 3600.0 + 190.0),
        elapsed_s: 80.0,
    };
    assert_eq!(p.to_string(), "12/4096 spp, pass 3/14, ETA 7 h 03 min");
    let first = RenderProgress {
        spp_done: 0.25,
        passes: None,
        pass: 1,
        eta_s: None,
        ..p
    };
    assert_eq!(first.to_string(), "0.2/4096 spp, pass 1, ETA -");
    let rounds = RenderProgress {
        spp_done: 64.0,
        spp_total: 256,
        adaptive: true,
        eta_s: Some(42.4),
        ..p
    };
    assert_eq!(rounds.to_string(), "up to 64/256 spp, round 3/14, ETA 42 s");
    assert_eq!(format_duration(725.0), "12 min 05 s");
    assert_eq!(format_duration(2.0 * 86400.0 + 5.0 * 3600.0), "2 d 05 h");
    assert_eq!(format_duration(-1.0), "0 s");
    assert_eq!(adaptive_targets(16, 256), vec![16, 32, 64, 128, 256]);
    assert_eq!(adaptive_targets(16, 40), vec![16, 32, 40]);
}

#[test]
fn default_output_beside_the_scene() {
    assert_eq!(
        default_output_path(Some(Path::new("scenes/cup.toml"))),
        PathBuf::from("scenes/cup.png")
    );
    assert_eq!(default_output_path(None), PathBuf::from("dofray-demo.png"));
}

#[test]
fn a_scene_file_that_cannot_be_read_again_is_refused_naming_it() {
    let missing = std::env::temp_dir().join(format!("dofray-gone-{}.toml", std::process::id()));
    let e = scene_bytes(Some(&missing)).unwrap_err();
    let text = e.to_string();
    assert!(text.starts_with(&missing.display().to_string()), "{text}");
    assert!(text.contains("cannot read scene file"), "{text}");
    assert_eq!(e.exit_code(), crate::tools::EXIT_BAD_INPUT);
    assert_eq!(
        scene_bytes(None).unwrap(),
        crate::tools::DEMO_SCENE.as_bytes()
    );
}
