//! The frames of an animation, rendered by `dofray render`: each to its
//! file of the output pattern ([`frames`]), with `--resume` skipping the
//! complete ones and going on with an interrupted one ([`FramePlan`]) and
//! the overall ETA ([`FrameTally`]); or the contact sheet of some of them
//! ([`contact_sheet`]).

use super::command::{Event, OnEvent, RenderArgs, render, warn};
use super::{
    JobRequest, RenderJob, RenderProgress, cancel_on_ctrl_c, check_render_output,
    default_output_path, format_duration,
};
use crate::io::image::{self as image_io, Format};
use crate::tools::frames::{contact_sheet as assemble, frame_outputs, frame_ranges, sheet_frames};
use crate::tools::{Error, OutputRole, UsageError};
use std::time::Instant;

/// `dofray render` of frames `list` of an animated scene: each to its file
/// of the output pattern, with a progress bar per frame and the overall
/// ETA. `Ok(true)` when Ctrl-C stopped it (at a frame whose image so far
/// was written, with its resume state).
pub(super) fn frames(
    args: &RenderArgs,
    list: &[u32],
    progress: bool,
    on: OnEvent,
) -> Result<bool, Error> {
    // One frame without -o: the still image's default, SCENE.png.
    let default = (args.output.is_none() && list.len() == 1)
        .then(|| default_output_path(args.scene.as_deref()));
    if let (Some(p), false) = (&default, args.quiet) {
        on(Event::Note(&format!(
            "no -o given: writing {}",
            p.display()
        )));
    }
    let outputs = frame_outputs(args.output.as_deref().or(default.as_deref()), list)?;
    for o in &outputs {
        check_render_output(o, OutputRole::Image)?;
    }
    let cancel = cancel_on_ctrl_c()?;
    let mut tally = FrameTally::new(list.len());
    let n = list.len();
    for (i, (&k, out)) in list.iter().zip(&outputs).enumerate() {
        let mut job = RenderJob::prepare(args.job(Some(out.clone()), Some(k)))?;
        let label = format!("frame {k} ({}/{n})", i + 1);
        let plan = if args.resume {
            resume_plan(&mut job, &label, args.quiet, on)?
        } else {
            FramePlan::Render
        };
        if plan == FramePlan::Skip {
            tally.skipped.push(k);
            continue;
        }
        if !args.quiet && i == 0 {
            warn(&job, on);
        }
        let t_frame = Instant::now();
        let tail = |p: &RenderProgress| tally.overall(p, i);
        let run = render(&mut job, progress, &label, &tail, cancel, on);
        let summary = job.write(run?)?;
        tally.finished(k, plan, t_frame.elapsed().as_secs_f64());
        if summary.interrupted.is_some() {
            on(Event::Err(&summary.to_string()));
            on(Event::Err(&format!(
                "interrupted at frame {k}: run the same command with --resume to go on (complete frames are skipped, frame {k} goes on from its resume state)"
            )));
            return Ok(true);
        }
        if !args.quiet {
            on(Event::Out(&format!("{label}: {summary}{}", tally.rest(i))));
        }
    }
    if !args.quiet {
        on(Event::Out(&tally.report(args.resume)));
    }
    Ok(false)
}

/// What `--resume` does with a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FramePlan {
    /// Its file is complete: skipped.
    Skip,
    /// It goes on from its resume state.
    Complete,
    /// It is rendered from the start.
    Render,
}

/// With `--resume`, what to do with the frame `job` renders (it goes on
/// from its resume state when it has one); says so on standard error,
/// after `label`, unless `quiet`.
fn resume_plan(
    job: &mut RenderJob,
    label: &str,
    quiet: bool,
    on: OnEvent,
) -> Result<FramePlan, Error> {
    let out = job.output().to_path_buf();
    let (plan, note) = if job.output_is_complete() {
        (
            FramePlan::Skip,
            format!("{} is complete, skipped", out.display()),
        )
    } else if crate::render::resume::resume_path(&out).exists() {
        job.resume_from_file()?;
        let reached = job.resumed_spp().unwrap_or(0);
        let note = format!(
            "completing {} from its resume state ({reached} of {} spp)",
            out.display(),
            job.planned_spp()
        );
        (FramePlan::Complete, note)
    } else {
        let note = format!(
            "rendering {} (not complete, no resume state)",
            out.display()
        );
        (FramePlan::Render, note)
    };
    if !quiet {
        on(Event::Err(&format!("{label}: {note}")));
    }
    Ok(plan)
}

/// The frames of a sequence so far: what was done with each, and the time
/// the rendered ones took, for the overall ETA.
struct FrameTally {
    /// Frames in the sequence.
    n: usize,
    t0: Instant,
    /// Seconds the rendered frames took, together.
    render_s: f64,
    skipped: Vec<u32>,
    completed: Vec<u32>,
    rendered: Vec<u32>,
}

impl FrameTally {
    /// A sequence of `n` frames, starting now.
    fn new(n: usize) -> Self {
        FrameTally {
            n,
            t0: Instant::now(),
            render_s: 0.0,
            skipped: Vec::new(),
            completed: Vec::new(),
            rendered: Vec::new(),
        }
    }

    /// Frame `k`, rendered as `plan` said in `seconds`.
    fn finished(&mut self, k: u32, plan: FramePlan, seconds: f64) {
        self.render_s += seconds;
        match plan {
            FramePlan::Complete => self.completed.push(k),
            FramePlan::Render | FramePlan::Skip => self.rendered.push(k),
        }
    }

    /// Mean seconds per rendered frame (`None` before the first).
    fn mean_s(&self) -> Option<f64> {
        let done = self.completed.len() + self.rendered.len();
        (done > 0).then(|| self.render_s / done as f64)
    }

    /// The progress bar's text after `p` of the frame at index `i`: the
    /// frames done and the ETA of all of them (this frame's, and the mean
    /// frame's for each after it; this frame's projected time before a
    /// frame is done).
    fn overall(&self, p: &RenderProgress, i: usize) -> String {
        let after = (self.n - i - 1) as f64;
        let eta = p.eta_s.map(|eta| {
            let per_frame = self.mean_s().unwrap_or(p.elapsed_s + eta);
            format_duration(eta + per_frame * after)
        });
        format!(
            "; {i}/{} frames done, all frames ETA {}",
            self.n,
            eta.as_deref().unwrap_or("-")
        )
    }

    /// After the frame at index `i`: the ETA of the frames left.
    fn rest(&self, i: usize) -> String {
        let left = self.n - i - 1;
        match self.mean_s() {
            Some(mean) if left > 0 => format!(
                "; ETA {} for {left} more",
                format_duration(mean * left as f64)
            ),
            Some(_) | None => String::new(),
        }
    }

    /// The closing lines: the counts, and with `--resume` which frames were
    /// skipped, completed and rendered.
    fn report(&self, resume: bool) -> String {
        let mut s = format!(
            "{} frames: {} rendered, {} complete already, in {:.2} s",
            self.n,
            self.completed.len() + self.rendered.len(),
            self.skipped.len(),
            self.t0.elapsed().as_secs_f64()
        );
        if resume {
            s += &format!(
                "\n--resume: skipped (complete): {}; completed from their resume state: {}; rendered from the start: {}",
                frame_ranges(&self.skipped),
                frame_ranges(&self.completed),
                frame_ranges(&self.rendered)
            );
        }
        s
    }
}

/// `dofray render --contact-sheet`: the sheet's frames of `list` rendered
/// in memory (each exactly as `--frame K` renders it) and written as one
/// PNG. `Ok(true)` when Ctrl-C stopped it (nothing written).
pub(super) fn contact_sheet(
    args: &RenderArgs,
    list: &[u32],
    progress: bool,
    on: OnEvent,
) -> Result<bool, Error> {
    let sheet = args.contact_sheet.clone().expect("--contact-sheet");
    if Format::from_path(&sheet) != Some(Format::Png) {
        return Err(UsageError::Frames(format!(
            "--contact-sheet '{}': the sheet is a .png file",
            sheet.display()
        ))
        .into());
    }
    check_render_output(&sheet, OutputRole::Image)?;
    let picked = sheet_frames(list, args.sheet_frames as usize);
    let cancel = cancel_on_ctrl_c()?;
    let mut images = Vec::with_capacity(picked.len());
    for (i, &k) in picked.iter().enumerate() {
        // No AOVs and no region: the sheet shows the image alone.
        let mut job = RenderJob::prepare(JobRequest {
            aov: Some(String::new()),
            region: None,
            ..args.job(Some(sheet.clone()), Some(k))
        })?;
        let label = format!("sheet frame {k} ({}/{})", i + 1, picked.len());
        let run = render(&mut job, progress, &label, &|_| String::new(), cancel, on)?;
        match job.display_image(run) {
            Some(img) => images.push(img),
            None => {
                on(Event::Err("interrupted: the contact sheet was not written"));
                return Ok(true);
            }
        }
    }
    let frames: Vec<String> = picked.iter().map(|k| k.to_string()).collect();
    let image = image_io::OutputImage {
        rgb: assemble(&images, args.sheet_columns),
        layers: Vec::new(),
        metadata: vec![(
            "dofray:contact_sheet".into(),
            format!("frames {}, {} a row", frames.join(", "), args.sheet_columns),
        )],
    };
    crate::render::output::create_output_folder(&sheet).map_err(Error::Write)?;
    image_io::write_output(&sheet, &image).map_err(Error::Write)?;
    if !args.quiet {
        on(Event::Out(&format!(
            "wrote {} ({}x{}): frames {}",
            sheet.display(),
            image.rgb.width,
            image.rgb.height,
            frames.join(", ")
        )));
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tally_counts_frames_and_projects_the_rest() {
        let mut t = FrameTally::new(4);
        t.skipped.push(0);
        t.finished(1, FramePlan::Complete, 2.0);
        t.finished(2, FramePlan::Render, 4.0);
        // 3 s a frame so far.
        assert_eq!(t.rest(2), "; ETA 3 s for 1 more");
        assert_eq!(t.rest(3), "");
        let p = RenderProgress {
            spp_done: 2.0,
            spp_total: 4,
            pass: 2,
            passes: Some(3),
            adaptive: false,
            fraction: 0.5,
            eta_s: Some(1.0),
            elapsed_s: 1.0,
        };
        assert_eq!(t.overall(&p, 2), "; 2/4 frames done, all frames ETA 4 s");
        let r = t.report(true);
        assert!(
            r.starts_with("4 frames: 2 rendered, 1 complete already, in "),
            "{r}"
        );
        assert!(
            r.ends_with("\n--resume: skipped (complete): 0; completed from their resume state: 1; rendered from the start: 2"),
            "{r}"
        );
    }
}
