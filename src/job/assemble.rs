//! `splash assemble DIR`: check that a render's frames are all in `DIR` and whole, then build
//! the files made of all of them (video, animated PNG, contact sheet) from the PNGs. The last
//! job of an array runs it once the parts are done.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::Outcome;
use super::error::JobError;
use super::files::{self, Files};
use super::manifest::{self, Manifest};
use super::part::{self, Part};
use super::paths;
use super::read_lock;
use super::run::progress_bar;
use super::sinks::{self, WholeFiles};
use super::stop::Stop;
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
    refuse_special_manifest(&a.dir)?;
    manifest::read(&a.dir).map_err(JobError::Invalid)?;
    // Held while the frames are read and the files written: a part that starts meanwhile is
    // refused, and a folder a part is still rendering into is refused now.
    let _lock = read_lock::acquire(&a.dir).map_err(|e| still_rendering(&a.dir, e))?;
    // Read again under the lock: a part may have rewritten it before the lock was taken.
    let m = manifest::read(&a.dir).map_err(JobError::Invalid)?;
    check_outputs(a, &m)?;
    let fps = a.fps.unwrap_or(m.fps);
    if !(crate::scene::MIN_FPS..=crate::scene::MAX_FPS).contains(&fps) {
        // Name where the value came from: the flag, or the render's own record of it.
        let (what, fix) = match a.fps {
            Some(_) => ("--fps".to_string(), "give one in range"),
            None => (
                format!("{}'s fps", manifest::path(&a.dir).display()),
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
        video::check_ffmpeg(&video::ffmpeg_program()?)?;
    }
    let selection = m.selection();
    for i in (0..selection.count()).map(|k| selection.nth(k)) {
        check_frame(&a.dir, &m, i)?;
    }
    // Every frame is there: now whether this render's parts wrote them all.
    refuse_foreign_frames(&a.dir, &m)?;
    let written = selection.frames();
    let whole = WholeFiles {
        files: &a.files,
        width: m.width,
        height: m.height,
        fps,
        sheet_frames: a.sheet_frames,
        level: a.level.unwrap_or_else(|| sinks::level(m.png_compression)),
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
    // Every frame is decoded and judged whole, files or not: a frame cut short, of another
    // size or not decodable fails here as it would while building the files.
    let bar = progress_bar(!a.quiet, &m.scene, written.len() as u64, 0);
    for &index in &written {
        if stop.requested() {
            // The files' temporaries go with the sinks: nothing half-made is left.
            report.interrupted = true;
            return Ok(report);
        }
        let frame = read(&a.dir, &m, index)?;
        report.decoded += 1;
        if tee.wants(index) {
            tee.write(frame)?;
        }
        bar.inc(1);
    }
    if !tee.sinks.is_empty() {
        tee.finish()?;
    }
    bar.finish_and_clear();
    report.wall = start.elapsed();
    Ok(report)
}

/// `render.json` is read only if it is a regular file (a FIFO there would block the read until
/// a writer came; a link or a folder is no render's record).
fn refuse_special_manifest(dir: &Path) -> Result<(), JobError> {
    let p = manifest::path(dir);
    let Ok(meta) = std::fs::symlink_metadata(&p) else {
        // Missing: `manifest::read` says so, naming the folder.
        return Ok(());
    };
    let kind = if meta.file_type().is_symlink() {
        Some("a symbolic link")
    } else {
        crate::output::atomic::special_kind(&meta)
    };
    match kind {
        None => Ok(()),
        Some(kind) => Err(JobError::Invalid(format!(
            "{} is {kind}, not the render's record splash writes: {} is not a folder splash rendered into",
            p.display(),
            dir.display()
        ))),
    }
}

/// The lock refused: a part (or a whole render) still writes into `dir`. Named by the pids in
/// the parts' claims (`.splash.part.PID.N`) or the lock file, as the lock names them.
fn still_rendering(dir: &Path, e: JobError) -> JobError {
    let JobError::Invalid(_) = e else {
        return e;
    };
    let mut pids: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let rest = name.strip_prefix(files::PART_PREFIX)?;
            (!rest.ends_with(".tmp")).then(|| rest.split('.').next().unwrap_or("").to_string())
        })
        .filter(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
        .collect();
    pids.sort();
    pids.dedup();
    if !pids.is_empty() {
        let s = if pids.len() == 1 { "" } else { "s" };
        return JobError::Invalid(format!(
            "{} has a part still rendering into it (pid{s} {}): assemble it when the part{s} end{}",
            dir.display(),
            pids.join(", "),
            if pids.len() == 1 { "s" } else { "" }
        ));
    }
    let pid = std::fs::read_to_string(dir.join(files::LOCK))
        .ok()
        .and_then(|t| t.trim().parse::<u32>().ok())
        .map_or("pid unknown".to_string(), |p| format!("pid {p}"));
    JobError::Invalid(format!(
        "{} is still being rendered by another splash ({pid}): assemble it when that render ends",
        dir.display()
    ))
}

/// Frame `index` is in `dir` as a file and ends whole (with PNG's end chunk): the quick pass
/// over every frame before any is decoded, so a missing frame is named at once.
fn check_frame(dir: &Path, m: &Manifest, index: u64) -> Result<(), JobError> {
    let path = dir.join(png::frame_name(index));
    let problem = match std::fs::symlink_metadata(&path) {
        Err(_) => "is missing".to_string(),
        Ok(meta) if meta.file_type().is_symlink() => {
            "is a symbolic link, not a frame a render wrote".to_string()
        }
        Ok(meta) => match crate::output::atomic::special_kind(&meta) {
            Some(kind) => format!("is {kind}, not a frame file"),
            None if !png::is_complete(dir, index) => {
                "is damaged (it does not end as a PNG does)".to_string()
            }
            None => return Ok(()),
        },
    };
    Err(damaged(dir, m, index, &problem))
}

/// Frame `index`'s one-line refusal: what is wrong with it, whose it is, what to do.
fn damaged(dir: &Path, m: &Manifest, index: u64, problem: &str) -> JobError {
    JobError::Invalid(format!(
        "frame {index} ({}) {problem}: {}; render it again, then assemble",
        dir.join(png::frame_name(index)).display(),
        whose(m, index)
    ))
}

/// Which run writes frame `index`, in words.
fn whose(m: &Manifest, index: u64) -> String {
    let selection = m.selection();
    // A render not split has no part to name.
    (0..m.parts)
        .filter(|_| m.parts > 1)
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

/// Frame `index`, decoded once its header says it is the render's size and a colour type a
/// render writes (8-bit RGB or RGBA): a frame of another size is refused before its pixels'
/// buffer is allocated.
fn read(dir: &Path, m: &Manifest, index: u64) -> Result<Frame, JobError> {
    let path = dir.join(png::frame_name(index));
    let (header, rgba) = png::decode_rgba(&path, |h| {
        if (h.width, h.height) != (m.width, m.height) {
            return Err(format!(
                "declares {}×{} where the render's frames are {}×{}",
                h.width, h.height, m.width, m.height
            ));
        }
        if !h.is_frame_format() {
            return Err(format!(
                "is {} where a render writes 8-bit RGB or RGBA",
                h.format()
            ));
        }
        Ok(())
    })
    .map_err(|e| {
        let problem = if e.starts_with("declares") || e.starts_with("is ") {
            e
        } else {
            format!("is damaged ({e})")
        };
        damaged(dir, m, index, &problem)
    })?;
    Ok(Frame {
        index,
        time: m.time(index),
        width: header.width,
        height: header.height,
        rgba,
    })
}

/// The files must not replace a frame, the manifest, each other or another render's files
/// (the checks `render` makes, in `paths`); a video must be an MP4.
fn check_outputs(a: &Assemble, m: &Manifest) -> Result<(), JobError> {
    if let Some(v) = &a.files.video
        && v.extension().is_none_or(|e| !e.eq_ignore_ascii_case("mp4"))
    {
        return Err(video::VideoError::Extension { path: v.clone() }.into());
    }
    paths::check_assemble(&a.dir, m.selection(), &a.files)
}

/// Refuse a folder whose frames are not all vouched for by finished runs of `m`'s render
/// (their `.splash.done.*` records): two renders run one after the other into one folder, or
/// one interrupted over another's frames, would otherwise be assembled into one video.
fn refuse_foreign_frames(dir: &Path, m: &Manifest) -> Result<(), JobError> {
    let foreign = manifest::foreign_frames(dir, m);
    let (Some(&first), Some(&last)) = (foreign.first(), foreign.last()) else {
        return Ok(());
    };
    let n = foreign.len();
    // Who wrote the first of them, if a finished run of another render says so.
    let writer = manifest::records(dir)
        .into_iter()
        .find(|r| r.render != m.render && (r.first..=r.last).contains(&first));
    Err(JobError::Invalid(match writer {
        Some(w) => format!(
            "{} holds {n} frame(s) ({first}..={last}) that {} did not write ({} did): render \
             them again with this render's settings, then assemble",
            dir.display(),
            m.describe(),
            w.writer()
        ),
        None => format!(
            "{} holds {n} frame(s) ({first}..={last}) that no finished run of {} vouches for \
             (a run was interrupted, or the frames are of a splash that kept no records): \
             render them again (the whole render, or the parts that write them), then assemble",
            dir.display(),
            m.describe()
        ),
    }))
}

/// `assemble` for the command line: the run, its summary, and how it ended.
pub fn execute(a: &Assemble, stop: &Arc<Stop>) -> Result<Outcome, JobError> {
    let r = assemble(a, stop)?;
    if r.interrupted {
        crate::errln!("splash: interrupted: no file was written");
        return Ok(Outcome::Interrupted);
    }
    if !a.quiet {
        let m = &r.manifest;
        let made: Vec<String> = a
            .files
            .whole()
            .map(|(_, p)| p.display().to_string())
            .collect();
        let made = if made.is_empty() {
            String::new()
        } else {
            format!(" → {}", made.join(", "))
        };
        // On stderr, as `render`'s and `simulate`'s summaries are: stdout is for what a
        // command is asked to print.
        let line = format!(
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
        crate::errln!("{line}");
    }
    Ok(Outcome::Done)
}
