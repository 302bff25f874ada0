//! Jobs: what a `render` command asks for ([`request`], plain data, no command-line types),
//! checked and planned before any work ([`plan`], with [`paths`] refusing files that clobber
//! one another and [`lock`] keeping one render per folder), its sinks built in one place ([`sinks`]),
//! resumed from a checkpoint ([`resume`]), run frame by frame ([`run`]) and reported ([`report`]).
//!
//! The command line only fills a [`Request`] and maps the [`Outcome`] or [`JobError`] to an exit
//! code; tests and benches call [`render`] (one scene into any sink) directly.

pub mod assemble;
pub mod lock;
pub mod manifest;
pub mod part;
pub mod paths;
pub mod plan;
pub mod report;
pub mod request;
pub mod resume;
pub mod run;
pub mod selection;
pub mod simulate;
pub mod sinks;
pub mod stop;
pub mod sweep;

use std::sync::Arc;

pub use part::{Part, PartSpec};
pub use report::RunReport;
pub use request::{Files, Overrides, Request, Show};
pub use run::{CheckpointPlan, RunError, RunOptions, render};
pub use selection::Selection;
pub use stop::{OnSignal, Stop};

use crate::checkpoint::{self, CheckpointError};
use crate::output::OutputError;
use crate::output::video::VideoError;
use crate::render::RenderError;
use crate::scene::SceneError;

#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// A flag combination or value that cannot work, said in one line with the fix.
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error(transparent)]
    Video(#[from] VideoError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Run(#[from] RunError),
}

impl JobError {
    fn invalid(message: impl Into<String>) -> JobError {
        JobError::Invalid(message.into())
    }
}

/// How a request ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every scene rendered.
    Done,
    /// A stop request (a signal) ended it early; what is written is complete.
    Interrupted,
}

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
    // Every variant is planned (and its folder locked) before any renders.
    let plans = requests
        .iter()
        .map(plan::plan)
        .collect::<Result<Vec<_>, _>>()?;
    for (request, plan) in requests.iter().zip(plans) {
        if run_plan(request, plan, stop)? == Outcome::Interrupted {
            return Ok(Outcome::Interrupted);
        }
    }
    Ok(Outcome::Done)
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
            eprintln!(
                "splash: interrupted before scene `{}`; the scenes before it are complete",
                job.scene.name
            );
            return Ok(Outcome::Interrupted);
        }
        let out = job.out.clone();
        let first = job.selection.nth(0);
        let report = render_job(request, device, workers, job, stop)?;
        report.print(request.show, &out);
        if let Some(frame) = report.interrupted.filter(|&f| f < first) {
            eprintln!(
                "splash: interrupted after frame {frame}, before frame {first}, the first this run writes: no frame was written"
            );
            return Ok(Outcome::Interrupted);
        }
        if let Some(frame) = report.interrupted {
            let how = if request.checkpoint_every.is_some() {
                "run the same command with --resume to finish"
            } else {
                "add --checkpoint-every K to a render to be able to --resume it"
            };
            let video = match request.files.video {
                Some(_) => " and the video holds them",
                None => "",
            };
            eprintln!(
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
        eprintln!("splash: warning: {w}");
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
    Ok(run::render_on(renderer, &job.scene, &opts, &mut tee)?)
}
