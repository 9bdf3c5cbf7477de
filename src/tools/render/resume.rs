//! The resume file's header: what a resumed render must match, and the
//! check of a saved state against it (`dofray render --resume`).

use super::super::Error;
use super::{SPP_REACHED, WINDOW_KEY, resumes_to_any_total};
use crate::render::resume::{ResumeHeader, read_resume, resume_path};
use crate::render::{RenderState, Settings};
use crate::scene::Scene;
use crate::scene::build::FrameInfo;
use std::path::Path;

/// The bytes of the scene a resume header hashes: the scene file's (read
/// again: the scene was built from it), the demo's text for `None`. A file
/// that can no longer be read is bad input naming it (a render whose
/// header hashed nothing could not tell its resume state from another
/// scene's).
pub(super) fn scene_bytes(scene: Option<&Path>) -> Result<Vec<u8>, Error> {
    match scene {
        Some(p) => std::fs::read(p).map_err(|e| {
            Error::Scene(crate::scene::build::SceneError {
                file: p.to_path_buf(),
                position: None,
                key: None,
                message: format!("cannot read scene file: {e}"),
            })
        }),
        None => Ok(crate::scene::demo::DEMO_SCENE.as_bytes().to_vec()),
    }
}

/// The identity of frame `frame` ([`super::FRAME_KEY`]): its number and
/// the hash of its resume `header` without the window (the same in each of
/// its tiles, so the merged frame carries the identity of a render of the
/// whole frame) and with the sample count asked for (a frame's file is
/// complete only at it, also for a sampler whose header leaves it out:
/// `sobol` resumes to any total, but an image of fewer samples is not this
/// frame).
pub(super) fn frame_identity(header: &ResumeHeader, s: &Settings, frame: FrameInfo) -> String {
    let mut whole = header.clone();
    whole.keys.retain(|(k, _)| k != WINDOW_KEY);
    whole.keys.push(("spp".into(), s.max_spp().to_string()));
    format!(
        "{} {:016x}",
        frame.frame,
        fnv1a(header_text(&whole).as_bytes())
    )
}

/// What a resumed render must match: the scene file's FNV-1a hash (its
/// text; assets it loads are not hashed), the image size, seed, sampler,
/// depth, filter, lens light sampling, AOVs, adaptive sampling, the
/// planned total of a sampler that needs it ([`resumes_to_any_total`]),
/// and the camera as built (its metadata: lens, focus, aperture, …).
pub(super) fn resume_header(scene_text: &[u8], scene: &Scene, s: &Settings) -> ResumeHeader {
    let h = fnv1a(scene_text);
    let aovs: Vec<&str> = s.aovs.iter().map(|a| a.name()).collect();
    let mut keys = vec![
        ("scene_hash".to_string(), format!("{h:016x}")),
        ("width".into(), s.width.to_string()),
        ("height".into(), s.height.to_string()),
        ("seed".into(), s.seed.to_string()),
        ("sampler".into(), s.sampler.name().into()),
        ("max_depth".into(), s.max_depth.to_string()),
        ("filter".into(), format!("{:?}", s.filter)),
        (
            "lens_light_sampling".into(),
            s.lens_light_sampling.name().into(),
        ),
        ("aovs".into(), aovs.join(",")),
        ("adaptive".into(), format!("{:?}", s.adaptive)),
        (
            WINDOW_KEY.into(),
            s.crop.map_or_else(|| "full".into(), |w| w.to_string()),
        ),
    ];
    if !resumes_to_any_total(s.sampler) && s.adaptive.is_none() {
        keys.push(("planned_spp".into(), s.spp.to_string()));
    }
    for (k, v) in scene.camera.metadata() {
        keys.push((format!("camera.{k}"), v.replace('\n', " ")));
    }
    ResumeHeader { keys }
}

/// The 64-bit FNV-1a hash of `bytes`.
pub(super) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The header's keys and values, one `key=value` line each.
pub(super) fn header_text(h: &ResumeHeader) -> String {
    h.keys.iter().map(|(k, v)| format!("{k}={v}\n")).collect()
}

/// Reads the resume file of `output` and checks it against `header` and
/// the requested sample count; gives the state and the samples per pixel
/// it reached.
pub(super) fn load_resume(
    output: &Path,
    header: &ResumeHeader,
    settings: &Settings,
) -> Result<(RenderState, u32), Error> {
    let path = resume_path(output);
    if !path.exists() {
        return Err(Error::Resume(format!(
            "--resume: no resume file '{}' (an interrupted render of '{}' leaves one)",
            path.display(),
            output.display()
        )));
    }
    let max = u64::from(settings.width) * u64::from(settings.height);
    let (mut saved, state) =
        read_resume(&path, max).map_err(|e| Error::Resume(format!("--resume: {e}")))?;
    let reached = saved.get(SPP_REACHED).and_then(|v| v.parse::<u32>().ok());
    saved.keys.retain(|(k, _)| k != SPP_REACHED);
    let diff = saved.differences(header);
    if !diff.is_empty() {
        let planned = diff.iter().any(|d| d.starts_with("planned_spp"));
        let why = if planned {
            format!(
                "; the {} sampler lays out its pattern for the planned total, so it resumes only to the same --spp",
                settings.sampler.name()
            )
        } else {
            String::new()
        };
        return Err(Error::Resume(format!(
            "--resume: '{}' was saved by a different render: {}{why}",
            path.display(),
            diff.join(", ")
        )));
    }
    let reached = reached.ok_or_else(|| {
        Error::Resume(format!(
            "--resume: '{}' has no {SPP_REACHED}",
            path.display()
        ))
    })?;
    if settings.adaptive.is_none() && settings.spp < reached {
        return Err(Error::Resume(format!(
            "--resume: the saved render already has {reached} spp, more than the {} asked for",
            settings.spp
        )));
    }
    Ok((state, reached))
}
