//! The render worker's pauses: a hidden window's and the denoise
//! thread's hold, alone and together.

use super::*;

/// Waits until the worker's tile count stands still for `quiet` (the
/// render threads have reached the pause), at most `timeout`; returns the
/// count, or `None` if it kept moving.
fn settled_tiles(w: &Worker, quiet: Duration, timeout: Duration) -> Option<u64> {
    let end = std::time::Instant::now() + timeout;
    let mut last = w.tiles_done();
    while std::time::Instant::now() < end {
        std::thread::sleep(quiet);
        let now = w.tiles_done();
        if now == last {
            return Some(now);
        }
        last = now;
    }
    None
}

/// The denoise thread's hold ([`Worker::hold`]) stops the render like a
/// hidden window's pause, the two reasons combine (the render runs only
/// when neither holds it), the guard releases it on drop, and a new job
/// lifts it at once.
#[test]
fn a_hold_stops_the_render_until_released_or_a_new_job() {
    let o = Overrides {
        spp: Some(100_000),
        sampler: Some("sobol".into()),
        width: Some(64),
        height: Some(48),
        ..Default::default()
    };
    let (src, loaded) = source(THIN, o);
    let state = state_of(&loaded);
    let w = Worker::start(Arc::new(src));
    let hold = w.hold();
    let quiet = Duration::from_millis(300);
    let running = |w: &Worker| {
        let t = w.tiles_done();
        let end = std::time::Instant::now() + Duration::from_secs(30);
        while w.tiles_done() == t {
            assert!(std::time::Instant::now() < end, "the render does not run");
            std::thread::sleep(Duration::from_millis(5));
        }
    };
    w.submit(1, state.clone());
    running(&w);
    {
        let _held = hold.held();
        settled_tiles(&w, quiet, Duration::from_secs(30)).expect("held: stops");
        assert!(!w.paused(), "a hold is not the window's pause");
        // Hidden as well, then shown again: still held.
        w.set_paused(true);
        w.set_paused(false);
        let t = settled_tiles(&w, quiet, Duration::from_secs(30)).expect("still held");
        std::thread::sleep(quiet);
        assert_eq!(w.tiles_done(), t, "tiles rendered while held");
    }
    running(&w);
    // Held and hidden: the guard's release leaves the window's pause.
    w.set_paused(true);
    drop(hold.held());
    settled_tiles(&w, quiet, Duration::from_secs(30)).expect("hidden: stops");
    w.set_paused(false);
    running(&w);
    // A new job lifts a hold still in place.
    let held = hold.held();
    settled_tiles(&w, quiet, Duration::from_secs(30)).expect("held: stops");
    let mut other = state;
    other.focus_distance *= 1.5;
    w.submit(2, other);
    running(&w);
    drop(held);
}

/// A paused worker renders nothing (no tile, no frame), and resumed it
/// goes on with the same job: the same passes, and at the target the
/// batch render's image bit for bit, however often it was paused.
#[test]
fn a_paused_render_stops_between_tiles_and_resumes_to_the_batch_image() {
    let target = 64u32;
    let o = Overrides {
        spp: Some(target as i64),
        sampler: Some("sobol".into()),
        width: Some(160),
        height: Some(120),
        ..Default::default()
    };
    let (src, loaded) = source(THIN, o);
    let state = state_of(&loaded);
    let w = Worker::start(Arc::new(src));

    // Paused before the job: nothing at all is rendered.
    w.set_paused(true);
    assert!(w.paused());
    w.submit(1, state);
    assert!(
        w.recv_timeout(Duration::from_millis(600)).is_none(),
        "a frame while paused"
    );
    assert_eq!(w.tiles_done(), 0, "tiles rendered while paused");
    w.set_paused(false);
    assert!(!w.paused());

    // Pause after the first full pass: the render threads stop at the
    // next tile boundary and stay there.
    let mut frames = Vec::new();
    loop {
        let m = w.recv_timeout(Duration::from_secs(120)).expect("a frame");
        let Message::Frame(f) = m else {
            panic!("the build failed")
        };
        let first_pass = matches!(f.stage, Stage::Pass { .. });
        frames.push(f);
        if first_pass {
            break;
        }
    }
    w.set_paused(true);
    let held = settled_tiles(&w, Duration::from_millis(300), Duration::from_secs(30))
        .expect("the render did not stop while paused");
    // Frames that were sent before the pause took hold.
    while let Some(Message::Frame(f)) = w.recv_timeout(Duration::ZERO) {
        frames.push(f);
    }
    std::thread::sleep(Duration::from_millis(700));
    assert_eq!(w.tiles_done(), held, "tiles rendered while paused");
    assert!(w.try_recv().is_none(), "a frame while paused");

    // Then paused and resumed every few milliseconds until converged
    // (pauses land inside passes).
    w.set_paused(false);
    let mut pauses = 0;
    let end = std::time::Instant::now() + Duration::from_secs(300);
    while !frames.last().is_some_and(|f| f.last) {
        assert!(std::time::Instant::now() < end, "not converged");
        std::thread::sleep(Duration::from_millis(15));
        w.set_paused(true);
        pauses += 1;
        std::thread::sleep(Duration::from_millis(10));
        w.set_paused(false);
        while let Some(m) = w.try_recv() {
            let Message::Frame(f) = m else {
                panic!("the build failed")
            };
            frames.push(f);
        }
    }
    assert!(pauses > 0);
    assert!(frames.iter().all(|f| f.generation == 1));
    let passes: Vec<u32> = frames
        .iter()
        .filter_map(|f| match f.stage {
            Stage::Pass { spp, .. } => Some(spp),
            Stage::Preview => None,
        })
        .collect();
    assert_eq!(passes, full_passes(target, true), "passes redone or lost");
    assert_eq!(
        frames.iter().filter(|f| f.stage == Stage::Preview).count(),
        1
    );
    let batch = render::render(&loaded.scene, &loaded.settings, None).unwrap();
    let last = frames.last().unwrap();
    assert!(
        batch.pixels == last.image.pixels,
        "the paused render differs from the batch render at {target} spp"
    );
}
