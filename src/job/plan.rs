//! A request checked and planned before any work: each scene loaded with the flags, its output
//! folder and file names, the frames it writes and where it starts. Every scene of a call is
//! planned before any renders, so a bad last scene fails before minutes of work on the first.
//! When every check has passed, each scene's folder is created and locked against another
//! splash, and only then read for `--resume`.

use std::path::{Path, PathBuf};

use super::error::JobError;
use super::files::Files;
use super::lock::{self, Claim, FolderLock};
use super::manifest::{self, Manifest};
use super::part::{self, Part};
use super::paths::{self, Target};
use super::request::{Overrides, Request};
use super::resume::{self, Resume};
use super::selection::Selection;
use crate::checkpoint;
use crate::output::video::{self, VideoError};
use crate::render::DeviceChoice;
use crate::scene::Scene;

/// Most PNG encoder threads `--jobs` may ask for: each is a thread with its own buffers, and
/// more than the cores only wait their turn (30,000 ran out of threads and aborted).
pub const MAX_JOBS: usize = 256;

/// Most bytes of frames the PNG encoders may hold at once, one frame each (measured: ~1.0× a
/// frame's RGBA per encoder at 8192², 270 MB each): `--jobs` is bounded by it at large frames.
pub const ENCODER_BYTES: usize = 4 << 30;

/// One scene of a `render` call, checked and ready.
#[derive(Debug)]
pub struct Job {
    pub scene: Scene,
    /// The folder of this scene's frames.
    pub out: PathBuf,
    /// `--start`/`--end` (or the frame after `--from-checkpoint`), checked against the scene.
    pub range: Option<(u64, u64)>,
    /// The frames this run writes.
    pub selection: Selection,
    /// The request's files, named for this scene.
    pub files: Files,
    pub resume: Option<Resume>,
    /// `checkpoint::fingerprint` of the scene.
    pub fingerprint: String,
    /// `out` locked for this process, held until the job is dropped after its render.
    pub lock: Option<FolderLock>,
    /// `--part`: the share of the frames this run writes.
    pub part: Option<Part>,
    /// What the whole render writes (all parts), for `OUT/render.json`.
    pub manifest: Manifest,
    /// `--checkpoints DIR` holding the state of every frame this part writes: drawn from them.
    pub states: Option<PathBuf>,
}

/// Every scene of a request, and what they share.
#[derive(Debug)]
pub struct Plan {
    pub jobs: Vec<Job>,
    pub device: DeviceChoice,
    /// PNG encoder threads.
    pub workers: usize,
}

/// Check `request` and plan each of its scenes; nothing is written but, once every check has
/// passed, each scene's folder and its lock file.
pub fn plan(request: &Request) -> Result<Plan, JobError> {
    let mut plan = prepare(request)?;
    take_folders(&mut plan, request)?;
    Ok(plan)
}

/// Every check of [`plan`], with nothing written: no folder is made and none locked, so a call
/// of several requests (a sweep's variants) checks them all before it makes any folder.
pub fn prepare(request: &Request) -> Result<Plan, JobError> {
    check_flags(request)?;
    let several = request.scenes.len() > 1;
    let mut jobs: Vec<Job> = Vec::new();
    for spec in &request.scenes {
        let job = plan_scene(spec, request, several)?;
        if let Some(other) = jobs.iter().find(|j| j.out == job.out) {
            return Err(JobError::invalid(format!(
                "scenes `{}` and `{}` would both render into {}: give one another `name` in its file",
                other.scene.name,
                job.scene.name,
                job.out.display()
            )));
        }
        jobs.push(job);
    }
    // After the scenes: a bad --fps value is named as output.fps first.
    if request.overrides.fps.is_some()
        && request.files.video.is_none()
        && request.files.apng.is_none()
    {
        return Err(JobError::invalid(
            "--fps is the frame rate of --video and --apng: give one of them (the PNG frames have no rate)",
        ));
    }
    let targets: Vec<Target> = jobs
        .iter()
        .map(|j| Target {
            out: &j.out,
            selection: j.selection,
            files: &j.files,
        })
        .collect();
    paths::check(request, &targets)?;
    if request.files.video.is_some() {
        video::check_ffmpeg(&video::ffmpeg_program()?)?;
    }
    let device = DeviceChoice::resolve(request.device)?;
    let workers = match request.jobs {
        Some(0) => return Err(JobError::invalid("--jobs must be at least 1")),
        Some(n) if n > MAX_JOBS => {
            return Err(JobError::invalid(format!(
                "--jobs {n} is more than {MAX_JOBS} PNG encoder threads; use at most {MAX_JOBS} (the default is one per core)"
            )));
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(2, |n| n.get().min(MAX_JOBS)),
    };
    // The largest frame of the call bounds the encoders.
    let (width, height) = jobs
        .iter()
        .map(|j| (j.scene.output.width, j.scene.output.height))
        .max_by_key(|&(w, h)| w as usize * h as usize)
        .unwrap_or((1, 1));
    let frame_bytes = width as usize * height as usize * 4;
    let fit = (ENCODER_BYTES / frame_bytes).max(1);
    let workers = match request.jobs {
        Some(n) if n > fit => {
            return Err(JobError::invalid(format!(
                "--jobs {n} at {width}×{height} would hold {n} frames of {} MiB in the encoders, above their {} GiB; use --jobs {fit} or fewer",
                frame_bytes >> 20,
                ENCODER_BYTES >> 30
            )));
        }
        // The default, one per core, fits itself to the frames.
        None => workers.min(fit),
        Some(_) => workers,
    };
    Ok(Plan {
        jobs,
        device,
        workers,
    })
}

/// Create and lock each scene's folder of a [`prepare`]d plan (then read it for `--resume`).
pub fn take_folders(plan: &mut Plan, request: &Request) -> Result<(), JobError> {
    for job in &mut plan.jobs {
        claim(job, request)?;
    }
    Ok(())
}

/// The checks of flags alone, before any scene is read.
fn check_flags(request: &Request) -> Result<(), JobError> {
    if request.scenes.len() > 1 && request.from_checkpoint.is_some() {
        return Err(JobError::invalid(
            "--from-checkpoint holds one scene's state: give it with one scene",
        ));
    }
    if request.part.is_some() {
        if let Some(flag) = request.files.whole().map(|(kind, _)| kind.flag()).next() {
            return Err(JobError::invalid(format!(
                "{flag} needs every frame, and --part writes a share of them: when all parts are done, run `splash assemble OUT {flag} FILE`"
            )));
        }
        if request.resume {
            return Err(JobError::invalid(
                "--resume continues a whole render; a part that stopped is run again with the same --part (it rewrites only its own frames)",
            ));
        }
    } else if request.checkpoints.is_some() {
        return Err(JobError::invalid(
            "--checkpoints DIR is where a --part starts from (made by `splash simulate --checkpoints-for N`); give --part I/N, or --from-checkpoint FILE for one checkpoint",
        ));
    }
    if request.checkpoints.is_some() && request.from_checkpoint.is_some() {
        return Err(JobError::invalid(
            "--checkpoints and --from-checkpoint both say where the run starts: give one",
        ));
    }
    if let Some(v) = &request.files.video
        && v.extension().is_none_or(|e| !e.eq_ignore_ascii_case("mp4"))
    {
        return Err(VideoError::Extension { path: v.clone() }.into());
    }
    Ok(())
}

/// Take the job's folder: created and locked against another splash (a folder that refuses
/// the lock file fails here, before any scene renders), and only then searched for the
/// checkpoint `--resume` continues from, so no other render is writing the checkpoints and
/// frames it trusts. The folder's full check, a file put in place, comes with its PNG sink.
fn claim(job: &mut Job, request: &Request) -> Result<(), JobError> {
    let claim = match job.part {
        None => Claim::Whole,
        Some(part) => Claim::Part {
            render: render_id(&job.fingerprint),
            part: part.to_string(),
            first: job.selection.nth(0),
            last: job.selection.last(),
        },
    };
    job.lock = Some(lock::acquire(&job.out, &claim)?);
    if let Some(part) = job.part {
        same_render(job, part)?;
    }
    if request.resume {
        job.resume = resume::find(
            &job.out,
            &job.fingerprint,
            job.selection,
            job.files.metrics.as_deref(),
            &job.scene.name,
            request.show.quiet,
        )?;
    }
    Ok(())
}

/// A part joins only a folder whose `render.json` is of its own render (or that has none yet):
/// otherwise its frames would sit among another render's and `render.json` would be replaced,
/// whether or not that render's parts still run. Checked under the lock, before anything in
/// the folder changes. A whole render owns the folder and replaces what is there.
fn same_render(job: &Job, part: Part) -> Result<(), JobError> {
    let path = manifest::path(&job.out);
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(());
    }
    let there = manifest::read(&job.out).map_err(|e| {
        JobError::invalid(format!(
            "--part {part}: {e}; a part joins only a folder of its own render: choose another --out"
        ))
    })?;
    if there.same_render(&job.manifest) {
        return Ok(());
    }
    Err(JobError::invalid(format!(
        "--part {part}: {} holds another render ({}) than this one ({}): they differ in {}; render the parts into another --out, or the whole render there",
        job.out.display(),
        there.describe(),
        job.manifest.describe(),
        there.differences(&job.manifest).join(", ")
    )))
}

/// Load a scene with the flags, name its outputs, and find its frames and where it starts.
pub(crate) fn plan_scene(spec: &str, request: &Request, several: bool) -> Result<Job, JobError> {
    let scene = load(spec, request)?;
    let part = request
        .part
        .map(|p| p.resolve(|k| std::env::var(k).ok()))
        .transpose()
        .map_err(JobError::Invalid)?;
    let name = folder_name(&scene.name);
    if several && name.chars().all(|c| c == '.') {
        return Err(JobError::invalid(format!(
            "scene `{spec}` is named `{}`, which cannot be its folder under --out: set another `name` in the scene",
            scene.name
        )));
    }
    let (out, files) = if several {
        (request.out.join(&name), request.files.for_scene(&name))
    } else {
        (request.out.clone(), request.files.clone())
    };
    let fingerprint = checkpoint::fingerprint(&scene);
    let from = request
        .from_checkpoint
        .as_deref()
        .map(|path| resume::from_file(path, &fingerprint, "--from-checkpoint"))
        .transpose()?;
    let frames = scene.output.frames as u64;
    let mut range = range(request, frames - 1, from.as_ref())?;
    let mut selection = Selection::new(range, request.every, frames);
    if selection.count() == 0 {
        return Err(JobError::invalid(format!(
            "--every {} writes no frame in {}..={}: widen the range or lower --every",
            request.every,
            range.map_or(0, |r| r.0),
            range.map_or(frames - 1, |r| r.1)
        )));
    }
    let parts = part.map_or(1, |p| p.count);
    let mut manifest = Manifest::new(
        &scene,
        selection,
        parts,
        render_id(&fingerprint),
        &request.sets,
    );
    manifest.scene_digest = manifest::scene_digest(spec);
    let mut from = from;
    let mut files = files;
    let mut states = None;
    if let Some(part) = part {
        let share = part::range(selection, part).map_err(JobError::Invalid)?;
        range = Some(share);
        selection = Selection::new(range, request.every, frames);
        files = files.for_part(part);
        if let Some(dir) = &request.checkpoints {
            let folder = checkpoint::folder(dir);
            // Every frame's state there (`simulate --all-frames`): the part only draws.
            if (0..selection.count()).all(|k| {
                folder
                    .join(checkpoint::file_name(selection.nth(k)))
                    .is_file()
            }) {
                states = Some(folder);
            } else {
                from = part_start(dir, part, share.0, &fingerprint)?;
            }
        }
    }
    Ok(Job {
        scene,
        out,
        range,
        selection,
        files,
        // `--resume` finds its checkpoint once the folder is locked: see `claim`.
        resume: from,
        fingerprint,
        lock: None,
        part,
        manifest,
        states,
    })
}

/// The scene with `--set` and the flags applied, validated once: flags go through the same
/// checks as the file, and an error names the flag's value as `command-line flags`.
fn load(spec: &str, request: &Request) -> Result<Scene, JobError> {
    let Overrides {
        frames,
        width,
        height,
        samples,
        fps,
        seed,
        png_compression,
    } = request.overrides;
    let scene = Scene::load_edited(spec, &request.sets, |scene| {
        let o = &mut scene.output;
        o.frames = frames.unwrap_or(o.frames);
        o.width = width.unwrap_or(o.width);
        o.height = height.unwrap_or(o.height);
        o.samples = samples.unwrap_or(o.samples);
        o.fps = fps.unwrap_or(o.fps);
        o.png_compression = png_compression.unwrap_or(o.png_compression);
        if let Some(seed) = seed {
            scene.set_seed(seed);
        }
    })?;
    if let Some(seed) = seed
        && !scene.is_random()
    {
        return Err(JobError::invalid(format!(
            "--seed {seed}: scene `{}` draws no random numbers (SPH, or a surface without [rain] or random drops), so a seed would change nothing; leave --seed out",
            scene.name
        )));
    }
    Ok(scene)
}

/// The frames to write from `--start`/`--end` (a run from a checkpoint starts after it by
/// default), checked against the scene's `last_frame`; `None` writes them all.
fn range(
    request: &Request,
    last_frame: u64,
    from: Option<&Resume>,
) -> Result<Option<(u64, u64)>, JobError> {
    let after_checkpoint = from.map(|r| r.checkpoint.frame + 1);
    if let (Some(next), None, Some(r)) = (after_checkpoint, request.start, from)
        && next > last_frame
    {
        return Err(JobError::invalid(format!(
            "checkpoint {} is at frame {}, the scene's last (it has {} frames): nothing is left to render; raise --frames",
            r.path.display(),
            r.checkpoint.frame,
            last_frame + 1
        )));
    }
    let (start, end) = match (request.start.or(after_checkpoint), request.end) {
        (None, None) => return Ok(None),
        (start, end) => (start.unwrap_or(0), end.unwrap_or(last_frame)),
    };
    if end > last_frame {
        return Err(JobError::invalid(format!(
            "--end {end} is past the scene's last frame {last_frame} (it has {} frames; raise --frames)",
            last_frame + 1
        )));
    }
    if start > end {
        return Err(JobError::invalid(format!(
            "--start {start} is after --end {end}: the range would write no frame"
        )));
    }
    if let Some(r) = from
        && start <= r.checkpoint.frame
    {
        return Err(JobError::invalid(format!(
            "--start {start} is not after frame {} of checkpoint {}: a run from a checkpoint writes the frames after it",
            r.checkpoint.frame,
            r.path.display()
        )));
    }
    Ok(Some((start, end)))
}

/// A short, stable name of a render (scene and every setting that decides its frames), so
/// parts can tell whether they belong together without comparing whole fingerprints.
pub fn render_id(fingerprint: &str) -> String {
    format!("{:08x}", crc32fast::hash(fingerprint.as_bytes()))
}

/// Where part `part` starts with `--checkpoints DIR`: the state after the frame before its
/// first, as `splash simulate --checkpoints-for N` wrote it. The first part starts at t = 0.
fn part_start(
    dir: &Path,
    part: Part,
    first: u64,
    fingerprint: &str,
) -> Result<Option<Resume>, JobError> {
    if first == 0 {
        return Ok(None);
    }
    let path = checkpoint::folder(dir).join(checkpoint::file_name(first - 1));
    // Missing only when nothing is there: a FIFO or a folder by that name is said to be one.
    if std::fs::symlink_metadata(&path).is_err() {
        return Err(JobError::invalid(format!(
            "--part {part} starts at frame {first} and needs the checkpoint of frame {} ({}), which is missing: run `splash simulate` with the same scene, flags and --checkpoints-for {} into {} first",
            first - 1,
            path.display(),
            part.count,
            dir.display()
        )));
    }
    Ok(Some(resume::from_file(
        &path,
        fingerprint,
        "--checkpoints",
    )?))
}

/// A scene name as one path component.
fn folder_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(scenes: &[&str]) -> Request {
        Request {
            scenes: scenes.iter().map(|s| s.to_string()).collect(),
            out: PathBuf::from("out"),
            every: 1,
            ..Default::default()
        }
    }

    #[test]
    fn a_scene_name_is_one_path_component() {
        assert_eq!(folder_name("a b/c"), "a_b_c");
    }

    #[test]
    fn a_range_is_checked_against_the_scene() {
        let mut r = request(&["fountain"]);
        assert_eq!(range(&r, 99, None).unwrap(), None);
        r.start = Some(10);
        assert_eq!(range(&r, 99, None).unwrap(), Some((10, 99)));
        r.end = Some(100);
        let e = range(&r, 99, None).unwrap_err().to_string();
        assert!(
            e.contains("--end 100 is past the scene's last frame 99"),
            "{e}"
        );
        r.end = Some(5);
        let e = range(&r, 99, None).unwrap_err().to_string();
        assert!(e.contains("--start 10 is after --end 5"), "{e}");
    }

    #[test]
    fn jobs_are_bounded_before_any_thread_starts() {
        let mut r = request(&["fountain"]);
        r.jobs = Some(30_000);
        let e = plan(&r).unwrap_err().to_string();
        assert!(
            e.contains("--jobs 30000") && e.contains("at most 256"),
            "{e}"
        );
        r.jobs = Some(MAX_JOBS);
        assert_eq!(plan(&r).unwrap().workers, MAX_JOBS);
        r.jobs = None;
        assert!((1..=MAX_JOBS).contains(&plan(&r).unwrap().workers));
        // At 8192², 256 MiB a frame: 16 encoders fill the budget.
        r.overrides.width = Some(8192);
        r.overrides.height = Some(8192);
        r.jobs = Some(17);
        let e = plan(&r).unwrap_err().to_string();
        assert!(
            e.contains("--jobs 17 at 8192×8192") && e.contains("--jobs 16 or fewer"),
            "{e}"
        );
        r.jobs = Some(16);
        assert_eq!(plan(&r).unwrap().workers, 16);
    }

    #[test]
    fn flags_pass_the_scene_checks_and_name_the_flag_source() {
        let mut r = request(&["fountain"]);
        r.overrides.width = Some(0);
        let e = load("fountain", &r).unwrap_err().to_string();
        assert!(
            e.contains("command-line flags") && e.contains("output.width"),
            "{e}"
        );
        r.overrides.width = Some(64);
        r.overrides.seed = Some(9);
        let s = load("fountain", &r).unwrap();
        assert_eq!(s.output.width, 64);
    }
}
