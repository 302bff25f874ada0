//! `splash assemble DIR`: check that a render's frames are all in `DIR` and whole, then build
//! the files made of all of them (video, animated PNG, contact sheet) from the PNGs. The last
//! job of an array runs it once the parts are done.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::manifest::{self, Manifest};
use super::part::{self, Part};
use super::paths::resolve;
use super::request::Files;
use super::sinks::WholeFiles;
use super::stop::Stop;
use super::{JobError, Outcome};
use crate::output::png::Compression;
use crate::output::video;
use crate::output::{Frame, FrameSink, Tee, png};

/// What `assemble` is asked for.
#[derive(Debug, Clone, Default)]
pub struct Assemble {
    pub dir: PathBuf,
    /// Only video, APNG and contact sheet are read.
    pub files: Files,
    pub sheet_frames: u64,
    /// The rate of the video and APNG (`None`: the render's).
    pub fps: Option<f64>,
    /// How the APNG and the contact sheet are compressed (`None`: as the render's frames).
    pub level: Option<Compression>,
    pub quiet: bool,
}

/// What it did.
#[derive(Debug, Clone)]
pub struct AssembleReport {
    pub manifest: Manifest,
    /// Frames checked (all of the render's).
    pub frames: u64,
    /// Frames decoded for the files.
    pub decoded: u64,
    pub wall: Duration,
    pub interrupted: bool,
}

/// Check `a.dir`'s frames against its `render.json`, then build the files asked for.
pub fn assemble(a: &Assemble, stop: &Arc<Stop>) -> Result<AssembleReport, JobError> {
    let start = Instant::now();
    let m = manifest::read(&a.dir).map_err(JobError::Invalid)?;
    check_outputs(a)?;
    let fps = a.fps.unwrap_or(m.fps);
    if !(crate::scene::MIN_FPS..=crate::scene::MAX_FPS).contains(&fps) {
        // Name where the value came from: the flag, or the render's own record of it.
        let (what, fix) = match a.fps {
            Some(_) => ("--fps".to_string(), "give one in range"),
            None => (
                format!("{}'s fps", a.dir.join("render.json").display()),
                "give --fps in range",
            ),
        };
        return Err(JobError::Invalid(format!(
            "{what} {fps} is outside {}..={} frames/s: {fix}",
            crate::scene::MIN_FPS,
            crate::scene::MAX_FPS
        )));
    }
    if a.files.video.is_some() {
        video::check_ffmpeg(&video::ffmpeg_program())?;
    }
    let selection = m.selection();
    for i in (0..selection.count()).map(|k| selection.nth(k)) {
        check_frame(&a.dir, &m, i)?;
    }
    let written = selection.frames();
    let whole = WholeFiles {
        files: &a.files,
        width: m.width,
        height: m.height,
        fps,
        sheet_frames: a.sheet_frames,
        level: a
            .level
            .unwrap_or_else(|| super::sinks::level(m.png_compression)),
    };
    let mut tee = Tee {
        sinks: whole.open(&written)?,
    };
    let mut report = AssembleReport {
        frames: written.len() as u64,
        decoded: 0,
        wall: Duration::ZERO,
        interrupted: false,
        manifest: m.clone(),
    };
    if tee.sinks.is_empty() {
        report.wall = start.elapsed();
        return Ok(report);
    }
    let bar = super::run::progress_bar(!a.quiet, &m.scene, written.len() as u64, 0);
    for &index in &written {
        if stop.requested() {
            // The files' temporaries go with the sinks: nothing half-made is left.
            report.interrupted = true;
            return Ok(report);
        }
        if tee.wants(index) {
            tee.write(read(&a.dir, &m, index)?)?;
            report.decoded += 1;
        }
        bar.inc(1);
    }
    tee.finish()?;
    bar.finish_and_clear();
    report.wall = start.elapsed();
    Ok(report)
}

/// Frame `index` is in `dir` and whole (written by a render, it ends with PNG's end chunk).
fn check_frame(dir: &Path, m: &Manifest, index: u64) -> Result<(), JobError> {
    let path = dir.join(png::frame_name(index));
    let problem = if !path.is_file() {
        "is missing"
    } else if !png::is_complete(dir, index) {
        "is damaged (it does not end as a PNG does)"
    } else {
        return Ok(());
    };
    Err(JobError::Invalid(format!(
        "frame {index} ({}) {problem}: {}; render it again, then assemble",
        path.display(),
        whose(m, index)
    )))
}

/// Which run writes frame `index`, in words.
fn whose(m: &Manifest, index: u64) -> String {
    let selection = m.selection();
    (0..m.parts)
        .map(|i| Part {
            index: i,
            count: m.parts,
        })
        .find_map(|p| {
            let (a, b) = part::range(selection, p).ok()?;
            (a..=b)
                .contains(&index)
                .then(|| format!("it is part {p}'s (frames {a}..={b})"))
        })
        .unwrap_or_else(|| format!("the render of {} writes it", m.scene))
}

/// Frame `index`, decoded, checked against the render's size.
fn read(dir: &Path, m: &Manifest, index: u64) -> Result<Frame, JobError> {
    let (width, height, rgba) =
        png::read_frame(dir, index, crate::scene::MAX_EDGE).map_err(|e| {
            JobError::Invalid(format!(
                "frame {index} cannot be decoded ({e}); render it again, then assemble"
            ))
        })?;
    if (width, height) != (m.width, m.height) {
        return Err(JobError::Invalid(format!(
            "frame {index} is {width}×{height}, the render's frames are {}×{}: it is from another render; render it again",
            m.width, m.height
        )));
    }
    Ok(Frame {
        index,
        time: m.time(index),
        width,
        height,
        rgba,
    })
}

/// The files must not replace a frame, the manifest or each other.
fn check_outputs(a: &Assemble) -> Result<(), JobError> {
    if let Some(v) = &a.files.video
        && v.extension().is_none_or(|e| !e.eq_ignore_ascii_case("mp4"))
    {
        return Err(video::VideoError::Extension { path: v.clone() }.into());
    }
    let named = [
        ("--video", &a.files.video),
        ("--apng", &a.files.apng),
        ("--contact-sheet", &a.files.contact_sheet),
    ];
    let named: Vec<(&str, &Path)> = named
        .iter()
        .filter_map(|(f, p)| p.as_deref().map(|p| (*f, p)))
        .collect();
    let dir = resolve(&a.dir);
    for (k, (flag, p)) in named.iter().enumerate() {
        let real = resolve(p);
        if let Some((other, _)) = named[..k].iter().find(|(_, q)| resolve(q) == real) {
            return Err(JobError::Invalid(format!(
                "{other} and {flag} are the same file {}: give each its own",
                p.display()
            )));
        }
        let name = real.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let frame = name.starts_with("frame_") && name.ends_with(".png");
        let own = name == manifest::FILE_NAME || name.starts_with(".splash");
        if real.parent() == Some(dir.as_path()) && (frame || own) || real == dir {
            return Err(JobError::Invalid(format!(
                "{flag} {} would replace the render's own {}: write it elsewhere",
                p.display(),
                if frame { "frame" } else { "file" }
            )));
        }
        if real.starts_with(crate::checkpoint::folder(&dir)) {
            return Err(JobError::Invalid(format!(
                "{flag} {} is in the render's checkpoint folder: write it elsewhere",
                p.display()
            )));
        }
    }
    Ok(())
}

/// `assemble` for the command line: the run, its summary, and how it ended.
pub fn execute(a: &Assemble, stop: &Arc<Stop>) -> Result<Outcome, JobError> {
    let r = assemble(a, stop)?;
    if r.interrupted {
        eprintln!("splash: interrupted: no file was written");
        return Ok(Outcome::Interrupted);
    }
    if !a.quiet {
        let m = &r.manifest;
        let made: Vec<String> = [&a.files.video, &a.files.apng, &a.files.contact_sheet]
            .into_iter()
            .flatten()
            .map(|p| p.display().to_string())
            .collect();
        let made = if made.is_empty() {
            String::new()
        } else {
            format!(" → {}", made.join(", "))
        };
        crate::outln!(
            "{}: all {} frames ({}..={}, every {}) in {} are complete; {} decoded in {:.2} s{made}",
            m.scene,
            r.frames,
            m.first,
            m.last,
            m.every,
            a.dir.display(),
            r.decoded,
            r.wall.as_secs_f64()
        );
    }
    Ok(Outcome::Done)
}
