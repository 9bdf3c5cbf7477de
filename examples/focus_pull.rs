//! A focus pull with the library: renders FRAMES images of a scene with the
//! plane of focus moving from depth FROM to depth TO (world units, along the
//! view axis) and writes them as `OUT/frame-000.png`, `frame-001.png`, ...
//!
//! ```text
//! cargo run --release --example focus_pull -- OUT [--scene SCENE.toml] [--from D] [--to D]
//!     [--frames N] [--width W --height H] [--spp N]
//! cargo run --release --example focus_pull -- /tmp/pull --width 320 --height 180 --spp 16
//! ```
//!
//! Without `--scene` it pulls focus across the built-in demo, from its red
//! sphere (2.8 units) to its far blue sphere (13 units). The focus moves
//! linearly in diopters (`1/distance`), as a lens's focusing ring does: the
//! image-side shift of the plane in focus is proportional to the change of
//! `1/distance`, so equal steps look even. Frame `i` of `n` is in focus at
//! `1 / (1/FROM + t·(1/TO − 1/FROM))`, `t = i/(n−1)`.

use dofray::scene::build::Overrides;
use dofray::tools::render::{JobRequest, RenderJob};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: focus_pull OUT [--scene SCENE.toml] [--from D] [--to D] [--frames N] \
                     [--width W --height H] [--spp N]";

struct Args {
    out: PathBuf,
    scene: Option<PathBuf>,
    /// Focus distances of the first and last frames, world units, > 0.
    from: f64,
    to: f64,
    frames: u32,
    overrides: Overrides,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        out: PathBuf::new(),
        scene: None,
        from: 2.8,
        to: 13.0,
        frames: 5,
        overrides: Overrides::default(),
    };
    let mut out = None;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        if !a.starts_with("--") {
            if out.replace(PathBuf::from(&a)).is_some() {
                return Err(format!("one output folder only (got a second: '{a}')"));
            }
            continue;
        }
        let value = it.next().ok_or_else(|| format!("{a} needs a value"))?;
        let number = |v: &str| {
            v.parse::<f64>()
                .map_err(|_| format!("{a}: expected a number (got '{v}')"))
        };
        let count = |v: &str| {
            v.parse::<i64>()
                .map_err(|_| format!("{a}: expected an integer (got '{v}')"))
        };
        match a.as_str() {
            "--scene" => args.scene = Some(PathBuf::from(value)),
            "--from" => args.from = number(&value)?,
            "--to" => args.to = number(&value)?,
            "--frames" => {
                args.frames = value
                    .parse::<u32>()
                    .ok()
                    .filter(|&n| (2..=10_000).contains(&n))
                    .ok_or_else(|| format!("--frames: expected 2 to 10000 (got '{value}')"))?
            }
            "--width" => args.overrides.width = Some(count(&value)?),
            "--height" => args.overrides.height = Some(count(&value)?),
            "--spp" => args.overrides.spp = Some(count(&value)?),
            _ => return Err(format!("unknown option {a}")),
        }
    }
    args.out = out.ok_or("the output folder is missing")?;
    for (name, d) in [("--from", args.from), ("--to", args.to)] {
        if !(d.is_finite() && d > 0.0) {
            return Err(format!(
                "{name}: the focus distance must be greater than 0 (got {d})"
            ));
        }
    }
    Ok(args)
}

/// The focus distance of frame `i` of `n`: linear in diopters.
fn focus_of_frame(from: f64, to: f64, i: u32, n: u32) -> f64 {
    let t = f64::from(i) / f64::from(n - 1);
    1.0 / (1.0 / from + t * (1.0 / to - 1.0 / from))
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("error: cannot create {}: {e}", args.out.display());
        return ExitCode::from(2);
    }
    for i in 0..args.frames {
        let focus = focus_of_frame(args.from, args.to, i, args.frames);
        let overrides = Overrides {
            focus_distance: Some(focus),
            ..args.overrides.clone()
        };
        let output = args.out.join(format!("frame-{i:03}.png"));
        let request = JobRequest {
            scene: args.scene.clone(),
            output: Some(output),
            overrides,
            ..JobRequest::default()
        };
        let frame = RenderJob::prepare(request).and_then(|mut job| {
            let run = job.render(None, None)?;
            job.write(run)
        });
        match frame {
            Ok(summary) => println!(
                "{}: focus {focus:.3} ({}x{}, {} spp)",
                summary.output.display(),
                summary.width,
                summary.height,
                summary.spp
            ),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(e.exit_code());
            }
        }
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::focus_of_frame;

    #[test]
    fn the_pull_starts_and_ends_at_the_given_depths_and_is_even_in_diopters() {
        let (a, b, n) = (4.5, 11.0, 5);
        assert!((focus_of_frame(a, b, 0, n) - a).abs() < 1e-12);
        assert!((focus_of_frame(a, b, n - 1, n) - b).abs() < 1e-12);
        let d: Vec<f64> = (0..n).map(|i| 1.0 / focus_of_frame(a, b, i, n)).collect();
        for w in d.windows(3) {
            assert!(((w[1] - w[0]) - (w[2] - w[1])).abs() < 1e-12);
        }
    }
}
