//! `splash simulate --checkpoints-for N`: run only the simulation (no GL context, no drawing, no
//! encoding) and write the state at the start of each of N parts, so the parts of a render
//! (`render --part I/N --checkpoints DIR`) start there instead of re-simulating from t = 0.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::Outcome;
use super::error::{JobError, RunError};
use super::lock::{self, Claim};
use super::part::{self, MAX_PARTS, Part};
use super::request::Request;
use super::run::{InLoop, advance, progress_bar};
use super::selection::Selection;
use super::stop::Stop;
use super::{paths, plan};
use crate::checkpoint::{self, Checkpoint};
use crate::sim::{self, SimError};

/// What a `simulate` run did.
#[derive(Debug, Clone)]
pub struct SimulateReport {
    pub scene: String,
    /// The checkpoints written, in frame order.
    pub checkpoints: Vec<PathBuf>,
    /// The last frame simulated: the frame before the last part's first.
    pub last_frame: u64,
    pub wall: Duration,
    /// Set when a stop request ended the run; the checkpoints listed are whole.
    pub interrupted: bool,
}

/// The frames whose state starts a part: the frame before each part's first (none for a part
/// that starts at frame 0).
pub fn starts(selection: Selection, parts: u64) -> Result<Vec<u64>, JobError> {
    let mut frames = Vec::new();
    for index in 0..parts {
        let (first, _) = part::range(
            selection,
            Part {
                index,
                count: parts,
            },
        )
        .map_err(|e| {
            JobError::Invalid(e.replace(
                &format!("--part {index}/{parts}"),
                &format!("--checkpoints-for {parts}"),
            ))
        })?;
        if first > 0 {
            frames.push(first - 1);
        }
    }
    Ok(frames)
}

/// Simulate `request`'s one scene as far as its last part's start, writing a checkpoint at
/// every part's start into `OUT/checkpoints` (a folder this run locks, like a render's); with
/// `all_frames`, to its last frame, writing the state of every frame the render writes.
pub fn simulate(
    request: &Request,
    parts: u64,
    all_frames: bool,
    stop: &Arc<Stop>,
) -> Result<SimulateReport, JobError> {
    let start = Instant::now();
    if parts == 0 || parts > MAX_PARTS {
        return Err(JobError::Invalid(format!(
            "--checkpoints-for {parts}: a render is split into 1 to {MAX_PARTS} parts"
        )));
    }
    let [spec] = &request.scenes[..] else {
        return Err(JobError::Invalid(
            "simulate takes one scene (its checkpoints go into one --out)".into(),
        ));
    };
    let job = plan::plan_scene(spec, request, false)?;
    let mut wanted = starts(job.selection, parts)?;
    if all_frames {
        // Also the state of every frame the render writes: its parts then only draw.
        let s = job.selection;
        wanted.extend((0..s.count()).map(|k| s.nth(k)));
        wanted.sort_unstable();
        wanted.dedup();
    }
    // Its folder and checkpoints judged as a render's are: not an input's place, not inside
    // another render's folder.
    let target = paths::Target {
        out: &job.out,
        selection: job.selection,
        files: &job.files,
    };
    paths::check(request, &[target])?;
    let _lock = lock::acquire(&job.out, &Claim::Whole)?;
    let dir = checkpoint::folder(&job.out);
    // Notes and warnings echo paths and values: one line each, whatever they hold.
    for n in checkpoint::remove_foreign(&dir, &job.fingerprint, None) {
        crate::errln!("splash: note: {n}");
    }
    let scene = &job.scene;
    for w in scene.warnings() {
        crate::errln!("splash: warning: {w}");
    }
    let mut simulation = sim::build(scene)?;
    simulation.set_interrupt(stop.interrupt());
    let last = wanted.last().copied().unwrap_or(0);
    let bar = progress_bar(!request.show.quiet, &scene.name, last + 1, 0);
    let mut report = SimulateReport {
        scene: scene.name.clone(),
        checkpoints: Vec::new(),
        last_frame: last,
        wall: Duration::ZERO,
        interrupted: false,
    };
    let mut next = wanted.iter().peekable();
    // A signal now stops after the frame in flight (or between substeps), so the run ends
    // through its own cleanup: checkpoints whole, the folder's lock removed.
    let _in_loop = InLoop::enter(Some(stop));
    for index in 0..=last {
        if next.peek().is_none() {
            break;
        }
        match advance(simulation.as_mut(), scene, index, Some(stop)) {
            Ok(()) => {}
            Err(SimError::Interrupted { .. }) => {
                report.interrupted = true;
                break;
            }
            Err(e) => return Err(RunError::from(e).into()),
        }
        if next.peek() == Some(&&index) {
            next.next();
            let c = Checkpoint {
                frame: index,
                scene: job.fingerprint.clone(),
                written: Vec::new(),
                state: simulation.save_state(),
            };
            report.checkpoints.push(checkpoint::write(&dir, &c, 0)?);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    report.wall = start.elapsed();
    Ok(report)
}

/// `simulate` for the command line: the run, its summary, and how it ended.
pub fn execute(
    request: &Request,
    parts: u64,
    all_frames: bool,
    stop: &Arc<Stop>,
) -> Result<Outcome, JobError> {
    let r = simulate(request, parts, all_frames, stop)?;
    if r.interrupted {
        crate::errln!(
            "splash: interrupted: {} of the checkpoints are written; run the same command again to finish",
            r.checkpoints.len()
        );
        return Ok(Outcome::Interrupted);
    }
    if !request.show.quiet {
        let dir = checkpoint::folder(&request.out);
        // On stderr like every command's summary: stdout is for what a script reads.
        let line = format!(
            "{}: simulated frames 0..={} in {:.2} s, {} checkpoint{} for {parts} part{} → {}",
            r.scene,
            r.last_frame,
            r.wall.as_secs_f64(),
            r.checkpoints.len(),
            if r.checkpoints.len() == 1 { "" } else { "s" },
            if parts == 1 { "" } else { "s" },
            dir.display()
        );
        crate::errln!("{line}");
    }
    Ok(Outcome::Done)
}
