//! Runs that do not start at t = 0: finding the checkpoint `--resume` continues from, loading
//! `--from-checkpoint`, cleaning what an earlier run left in the folder, restoring the state and
//! replaying the earlier frames to the sinks that rebuild a whole file.

use std::path::{Path, PathBuf};

use super::error::RunError;
use super::selection::Selection;
use crate::checkpoint::{self, Checkpoint, CheckpointError};
use crate::output::diagnostics::MetricsWriter;
use crate::output::{Frame, FrameSink, atomic, png};
use crate::scene::Output;
use crate::sim::Simulation;

/// Where a run starts when it does not start at t = 0.
#[derive(Debug, Clone)]
pub struct Resume {
    pub path: PathBuf,
    pub checkpoint: Checkpoint,
    /// The folder of the earlier run's PNG frames, handed again to the sinks that rebuild a
    /// whole file (video, animation, contact sheet); `None` replays nothing.
    pub replay_from: Option<PathBuf>,
}

/// `--from-checkpoint FILE`: its state, if it was made from this scene. The frames it logs
/// belong to another job, so none is replayed or counted as written by this one.
/// `flag` names the option that gave it (`--from-checkpoint`, or `--checkpoints` for a part).
pub fn from_file(
    path: &Path,
    fingerprint: &str,
    flag: &'static str,
) -> Result<Resume, CheckpointError> {
    // `--checkpoints DIR` names a folder: what is found there is judged as a found file.
    let mut c = match flag {
        "--from-checkpoint" => checkpoint::read(path)?,
        _ => checkpoint::read_found(path)?,
    };
    checkpoint::check_scene(path, &c, fingerprint, flag)?;
    c.written.clear();
    Ok(Resume {
        path: path.to_path_buf(),
        checkpoint: c,
        replay_from: None,
    })
}

/// `--resume`: the newest checkpoint in `out` whose frames are all done (each PNG complete and,
/// with `metrics`, its line there), or `None` to start at frame 0. Passed-over checkpoints are
/// noted on stderr.
pub fn find(
    out: &Path,
    fingerprint: &str,
    selection: Selection,
    metrics: Option<&Path>,
    scene: &str,
    quiet: bool,
) -> Result<Option<Resume>, CheckpointError> {
    let dir = checkpoint::folder(out);
    let metrics_frames = metrics.map(MetricsWriter::frames_in);
    let (found, notes) = checkpoint::newest_usable(
        &dir,
        fingerprint,
        |i| selection.contains(i),
        |i| png::is_complete(out, i) && metrics_frames.as_ref().is_none_or(|m| m.contains(&i)),
        selection.last(),
    )?;
    for n in notes {
        crate::errln!("splash: note: {n}");
    }
    let Some((path, c)) = found else {
        crate::errln!(
            "splash: note: {scene}: no usable checkpoint in {}; starting from frame 0",
            dir.display()
        );
        return Ok(None);
    };
    if !quiet {
        crate::errln!(
            "splash: {scene}: resuming after frame {} from {}",
            c.frame,
            path.display()
        );
    }
    Ok(Some(Resume {
        path,
        checkpoint: c,
        replay_from: Some(out.to_path_buf()),
    }))
}

/// Before a run writes into `out` (locked): a resume removes the temporaries a killed run left
/// (of frames, checkpoints, and the folder's probe); any other
/// run deletes the checkpoints of other scenes (it overwrites the frames they vouch for), never
/// `keep` (its `--from-checkpoint`). Frame files past the scene's end are only warned about.
pub fn clean(out: &Path, resuming: bool, fingerprint: &str, keep: Option<&Path>, frames: u64) {
    let dir = checkpoint::folder(out);
    if resuming {
        atomic::remove_temporaries(&dir, "ckpt_");
        atomic::remove_temporaries(out, "frame_");
        atomic::remove_probes(out);
    } else {
        for n in checkpoint::remove_foreign(&dir, fingerprint, keep) {
            crate::errln!("splash: note: {n}");
        }
    }
    let stale = png::stale_frames(out, frames);
    if stale > 0 {
        crate::errln!(
            "splash: warning: {} holds {stale} frame file(s) numbered {frames} or above from an earlier run; they are not part of this one",
            out.display(),
        );
    }
}

/// Load the checkpoint's state into `simulation`; returns the first frame left to run and the
/// frames already written with their times.
pub fn restore(
    r: &Resume,
    simulation: &mut dyn Simulation,
) -> Result<(u64, Vec<(u64, f64)>), RunError> {
    let c = &r.checkpoint;
    simulation
        .load_state(&c.state)
        .map_err(|e| failed(r, e.to_string()))?;
    consistent(c, simulation.time()).map_err(|e| failed(r, e))?;
    Ok((c.frame + 1, c.written.clone()))
}

/// A checkpoint's frame, frame log and state must agree (its checksum only says the bytes are
/// as written): logged frames rise, none after the checkpoint's, at finite times from 0; and
/// the state's clock is the checkpoint frame's time, which any logged frame `f > 0` at `t`
/// gives as `frame · t / f` (frames are evenly spaced).
pub(crate) fn consistent(c: &Checkpoint, state_time: f64) -> Result<(), String> {
    let mut last = None;
    for &(f, t) in &c.written {
        if !(t.is_finite() && t >= 0.0) || last.is_some_and(|l| f <= l) || f > c.frame {
            return Err(format!(
                "its frame log is damaged (frame {f} at t = {t} s, checkpoint of frame {}); delete it to start over",
                c.frame
            ));
        }
        last = Some(f);
    }
    if let Some(&(f, t)) = c.written.iter().rev().find(|(f, _)| *f > 0) {
        let expected = c.frame as f64 * t / f as f64;
        if (state_time - expected).abs() > 1e-6 * expected.abs().max(1.0) {
            return Err(format!(
                "it says frame {} (t = {expected} s by its frame log) but holds the state at t = {state_time} s; delete it to start over",
                c.frame
            ));
        }
    }
    Ok(())
}

/// Hand the earlier run's frames, read back from its PNG files, to the sinks that rebuild a
/// whole file (a video, an animation, a contact sheet).
pub fn replay(
    r: &Resume,
    selection: Selection,
    output: &Output,
    sink: &mut dyn FrameSink,
) -> Result<(), RunError> {
    let Some(dir) = &r.replay_from else {
        return Ok(());
    };
    for &(index, time) in &r.checkpoint.written {
        if !selection.contains(index) || !sink.wants_replay(index) {
            continue;
        }
        let (width, height) = (output.width, output.height);
        // Its size judged from its header: a frame that declares more is never decoded.
        let rgba = png::read_frame(dir, index, width, height)
            .map_err(|e| failed(r, format!("the earlier run's frame {e}")))?;
        sink.replay(Frame {
            index,
            time,
            width,
            height,
            rgba,
        })?;
    }
    Ok(())
}

fn failed(r: &Resume, problem: String) -> RunError {
    RunError::Resume {
        path: r.path.clone(),
        problem,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checkpoint(frame: u64, written: Vec<(u64, f64)>) -> Checkpoint {
        Checkpoint {
            frame,
            scene: String::new(),
            written,
            state: Vec::new(),
        }
    }

    /// Frames every 0.04 s: a checkpoint of frame 19 holds the state at 0.76 s.
    #[test]
    fn a_checkpoint_whose_frame_log_and_state_disagree_is_refused() {
        let log = |to: u64| (0..=to).map(|f| (f, 0.04 * f as f64)).collect::<Vec<_>>();
        assert!(consistent(&checkpoint(19, log(19)), 0.76).is_ok());
        // Only frame 0 logged: nothing to tell the spacing by.
        assert!(consistent(&checkpoint(19, log(0)), 0.76).is_ok());
        // The frame number edited to 5, the log left: frames after the checkpoint's.
        let e = consistent(&checkpoint(5, log(19)), 0.76).unwrap_err();
        assert!(e.contains("frame log is damaged"), "{e}");
        // The log trimmed to match: the state is still frame 19's.
        let e = consistent(&checkpoint(5, log(5)), 0.76).unwrap_err();
        assert!(e.contains("holds the state at t = 0.76 s"), "{e}");
        let mut nan = log(19);
        nan[3].1 = f64::NAN;
        assert!(consistent(&checkpoint(19, nan), 0.76).is_err());
        let mut backwards = log(19);
        backwards.swap(2, 3);
        assert!(consistent(&checkpoint(19, backwards), 0.76).is_err());
    }
}
