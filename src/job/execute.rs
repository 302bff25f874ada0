//! `splash render` end to end: every scene of a request (every variant of a sweep) planned
//! before any renders, then each rendered in turn: its sinks built, its folder cleaned for the
//! run, its report printed, and an interrupt said in one line.

use std::path::PathBuf;
use std::sync::Arc;

use super::Outcome;
use super::error::JobError;
use super::plan;
use super::report::RunReport;
use super::request::Request;
use super::run::{self, CheckpointPlan, RunOptions};
use super::stop::Stop;
use super::{manifest, resume, sinks, sweep};
use crate::checkpoint;

/// Plan every scene of `request`, then render them one after the other, printing each report
/// as `request.show` asks. `stop` (set by a signal handler) ends the run after the frame in
/// flight.
pub fn execute(request: &Request, stop: &Arc<Stop>) -> Result<Outcome, JobError> {
    if request.variant.is_some() && request.sweep.is_empty() {
        return Err(JobError::invalid(
            "--variant picks one variant of a --sweep: give the --sweep too",
        ));
    }
    let requests = if request.sweep.is_empty() {
        vec![request.clone()]
    } else {
        sweep::expand(request).map_err(JobError::Invalid)?
    };
    // Every variant is checked before any folder is made, then every folder is taken before
    // any renders: a sweep whose last value is refused leaves nothing behind.
    let mut plans = requests
        .iter()
        .map(plan::prepare)
        .collect::<Result<Vec<_>, _>>()?;
    if !request.sweep.is_empty() {
        refuse_same_variants(request, &plans)?;
    }
    if plans.iter().map(|p| p.jobs.len()).sum::<usize>() > 1 {
        check_device_limits(&plans)?;
    }
    let made = take_folders(&requests, &mut plans)?;
    for (request, plan) in requests.iter().zip(plans) {
        match run_plan(request, plan, stop) {
            Ok(Outcome::Interrupted) => return Ok(Outcome::Interrupted),
            Ok(Outcome::Done) => {}
            Err(e) => {
                // A render refused before it wrote anything (the driver's own refusal of its
                // samples, say) leaves no empty folder of this call's making behind.
                remove_empty(made);
                return Err(e);
            }
        }
    }
    Ok(Outcome::Done)
}

/// Remove the folders in `made` (deepest first) that are empty: a folder that holds anything
/// is not removed.
fn remove_empty(made: Vec<PathBuf>) {
    for dir in made {
        let _ = std::fs::remove_dir(dir);
    }
}

/// With several scenes or variants, what only the driver knows (its most samples per pixel, its
/// largest frame) is asked once of a context on the chosen device and every scene judged by it
/// before any renders: a sweep's last value above the driver's maximum would otherwise be found
/// after the earlier variants were rendered. (One scene's render opens its context before its
/// folder changes, so it needs no extra context for this.)
fn check_device_limits(plans: &[plan::Plan]) -> Result<(), JobError> {
    let Some(first) = plans.first() else {
        return Ok(());
    };
    let ctx = crate::render::GlContext::new(first.device)?;
    let info = &ctx.info;
    for job in plans.iter().flat_map(|p| &p.jobs) {
        let out = &job.scene.output;
        let limits = crate::render::target::check_limits(
            out.width,
            out.height,
            out.samples,
            info.max_samples,
            info.max_frame_edge,
        );
        if let Err(problem) = limits {
            return Err(JobError::invalid(format!(
                "{} (into {}): {problem}; nothing was rendered",
                job.scene.name,
                job.out.display()
            )));
        }
    }
    Ok(())
}

/// Two variants of a sweep that would write the same frames: everything their render.json
/// says is alike but the `--set` that names them (a flag that sets the swept key wins over
/// every variant's `--set`, as over any; or two values that parse to one). Refused before any
/// folder is made.
fn refuse_same_variants(request: &Request, plans: &[plan::Plan]) -> Result<(), JobError> {
    let jobs: Vec<&plan::Job> = plans.iter().flat_map(|p| &p.jobs).collect();
    let unnamed = |j: &plan::Job| manifest::Manifest {
        sets: Vec::new(),
        ..j.manifest.clone()
    };
    for (i, a) in jobs.iter().enumerate() {
        if let Some(b) = jobs[..i].iter().find(|b| unnamed(b) == unnamed(a)) {
            return Err(JobError::invalid(format!(
                "--sweep {} makes {} and {} the same render: a flag (--frames, --width, --height, --samples, --fps, --seed, --png-compression) wins over a --set of what it sets, or two values are one; leave out the flag, or sweep other values",
                request.sweep.join(" --sweep "),
                b.out.display(),
                a.out.display()
            )));
        }
    }
    Ok(())
}

/// Create and lock the folders of every plan; when one is refused (another render holds it),
/// the locks taken are released and the folders this call made removed again. Returns the
/// folders it made, deepest first.
fn take_folders(requests: &[Request], plans: &mut [plan::Plan]) -> Result<Vec<PathBuf>, JobError> {
    // The folders that do not exist yet, deepest last: the variants' and their parent's.
    let mut made: Vec<PathBuf> = Vec::new();
    for (request, plan) in requests.iter().zip(plans.iter()) {
        for dir in plan
            .jobs
            .iter()
            .map(|j| j.out.as_path())
            .chain([request.out.as_path()])
        {
            let mut d = Some(dir);
            while let Some(p) = d.filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
                if !made.iter().any(|m| m == p) {
                    made.push(p.to_path_buf());
                }
                d = p.parent();
            }
        }
    }
    let result = requests
        .iter()
        .zip(plans.iter_mut())
        .try_for_each(|(request, plan)| plan::take_folders(plan, request));
    // Deepest first; a folder someone else filled meanwhile is not empty and stays.
    made.sort_by_key(|p| std::cmp::Reverse(p.components().count()));
    if let Err(e) = result {
        for plan in plans.iter_mut() {
            for job in &mut plan.jobs {
                job.lock = None;
            }
        }
        remove_empty(made);
        return Err(e);
    }
    Ok(made)
}

/// Render the scenes of one planned request, one after the other.
fn run_plan(request: &Request, plan: plan::Plan, stop: &Arc<Stop>) -> Result<Outcome, JobError> {
    let plan::Plan {
        jobs,
        device,
        workers,
    } = plan;
    for job in jobs {
        if stop.requested() {
            crate::errln!(
                "splash: interrupted before scene `{}`; the scenes before it are complete",
                job.scene.name
            );
            return Ok(Outcome::Interrupted);
        }
        let out = job.out.clone();
        let first = job.selection.nth(0);
        let part = job.part;
        let report = render_job(request, device, workers, job, stop)?;
        report.print(request.show, &out);
        if let Some(frame) = report.interrupted.filter(|&f| f < first) {
            crate::errln!(
                "splash: interrupted after frame {frame}, before frame {first}, the first this run writes: no frame was written"
            );
            return Ok(Outcome::Interrupted);
        }
        if let Some(frame) = report.interrupted {
            // Parts refuse --resume: a part is run again whole, and rewrites only its frames.
            let how = if let Some(part) = part {
                format!(
                    "run the same --part {part} again to finish it (it rewrites only its own frames)"
                )
            } else if request.checkpoint_every.is_some() {
                "run the same command with --resume to finish".to_string()
            } else {
                "add --checkpoint-every K to a render to be able to --resume it".to_string()
            };
            let video = match request.files.video {
                Some(_) => " and the video holds them",
                None => "",
            };
            crate::errln!(
                "splash: interrupted after frame {frame}: the frames up to it are written{video}; {how}"
            );
            return Ok(Outcome::Interrupted);
        }
    }
    Ok(Outcome::Done)
}

/// One planned scene: its folder claimed and cleaned, its sinks built, its frames rendered.
fn render_job(
    request: &Request,
    device: crate::render::DeviceChoice,
    workers: usize,
    mut job: plan::Job,
    stop: &Arc<Stop>,
) -> Result<RunReport, JobError> {
    let scene = &job.scene;
    for w in scene.warnings() {
        crate::errln!("splash: warning: {w}");
    }
    // The folder is checked before any simulation or GL work.
    let frames = sinks::png(&job, workers)?;
    // The GL context before anything in the folder changes: a refused device or sample count
    // leaves the render there as it was.
    let renderer = run::open_renderer(scene, device)?;
    // Parts write it at once through temporaries of their own; a run that has the folder to
    // itself removes those a killed run left.
    if job.part.is_none() {
        manifest::remove_temporaries(&job.out);
    }
    manifest::write(&job.out, &job.manifest)?;
    // The frames this run writes are no longer vouched for by another render that wrote them
    // before (a whole render: no frame of the folder is).
    manifest::forget_records(
        &job.out,
        &job.manifest.render,
        job.manifest.every,
        job.part
            .map(|_| (job.selection.nth(0), job.selection.last())),
    );
    let keep = request.from_checkpoint.as_deref();
    let total = scene.output.frames as u64;
    resume::clean(&job.out, request.resume, &job.fingerprint, keep, total);
    let opts = RunOptions {
        device,
        progress: !request.show.quiet,
        metrics: job.files.metrics.clone(),
        export_particles: job.files.export_particles.clone(),
        export_format: request.export_format,
        every: request.every,
        range: job.range,
        checkpoints: request.checkpoint_every.map(|every| CheckpointPlan {
            dir: checkpoint::folder(&job.out),
            every,
            // Parts share the checkpoint folder: pruning to the newest would remove another
            // part's, so a part keeps all of its own.
            keep: match job.part {
                Some(_) => 0,
                None => request.keep_checkpoints,
            },
            from: match job.part {
                Some(_) => job.selection.nth(0),
                None => 0,
            },
        }),
        resume: job.resume.take(),
        states: job.states.clone(),
        stop: Some(Arc::clone(stop)),
    };
    let mut tee = sinks::tee(&job, frames, request.sheet_frames)?;
    let report = run::render_on(renderer, &job.scene, &opts, &mut tee)?;
    // A run that wrote every frame it writes says so, while it still holds the folder: a
    // part its share, a whole render (resumed or not) every frame of render.json.
    if report.interrupted.is_none() {
        let m = &job.manifest;
        let record = match job.part {
            Some(part) => manifest::PartRecord {
                render: m.render.clone(),
                part: part.to_string(),
                first: job.selection.nth(0),
                last: job.selection.last(),
                every: job.selection.every(),
            },
            None => manifest::PartRecord {
                render: m.render.clone(),
                part: manifest::WHOLE.to_string(),
                first: m.first,
                last: m.last,
                every: m.every,
            },
        };
        manifest::write_record(&job.out, &record)?;
    }
    Ok(report)
}
