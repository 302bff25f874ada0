//! The render loop: simulate, draw, read back and hand frames to a sink, with timing.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::checkpoint::{self, Checkpoint, CheckpointError};

use crate::draw::DrawData;
use crate::output::diagnostics::{MetricsWriter, ParticleExport};
use crate::output::{Frame, FrameSink, OutputError, SinkStats};
use crate::render::{Camera, ContextInfo, DeviceChoice, RenderError, RenderStats, Renderer};
use crate::scene::{Scene, SceneError};
use crate::sim::{self, Counters, SimError};

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("cannot resume from {path}: {problem}; delete {path} (or its folder) to start over")]
    Resume { path: PathBuf, problem: String },
}

/// `--checkpoint-every K`: the state every K frames into `dir`, the newest `keep` kept (0: all).
#[derive(Debug, Clone)]
pub struct CheckpointPlan {
    pub dir: PathBuf,
    pub every: u64,
    pub keep: usize,
}

/// Where a run starts when it does not start at t = 0.
#[derive(Debug, Clone)]
pub struct Resume {
    pub path: PathBuf,
    pub checkpoint: Checkpoint,
    /// The folder of the earlier run's PNG frames, handed again to the sinks that rebuild a
    /// whole file (video, animation, contact sheet); `None` replays nothing.
    pub replay_from: Option<PathBuf>,
}

#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub device: DeviceChoice,
    /// Show a progress bar (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Write one JSON object per frame here.
    pub metrics: Option<std::path::PathBuf>,
    /// Write the SPH particles of every frame as CSV into this folder.
    pub export_particles: Option<std::path::PathBuf>,
    pub export_format: crate::output::diagnostics::ExportFormat,
    /// Write every K-th frame only (0 and 1: every frame). The others are simulated but neither
    /// drawn, read back, encoded nor written to the metrics or particle files.
    pub every: u64,
    /// Write only frames `first..=last` (the simulation still runs from t = 0 and stops after
    /// `last`); `None` writes all.
    pub range: Option<(u64, u64)>,
    pub checkpoints: Option<CheckpointPlan>,
    pub resume: Option<Resume>,
    /// Set (by a signal handler) to stop after the frame in flight.
    pub stop: Option<Arc<AtomicBool>>,
}

/// The frames a run writes: those of `range` (default: all `frames` of the scene) that are
/// multiples of `every`. The one rule the loop, the resume and the animations' frame counts share.
pub fn writes(range: Option<(u64, u64)>, every: u64, frames: u64) -> impl Fn(u64) -> bool + Copy {
    let (first, last) = range.unwrap_or((0, u64::MAX));
    let last = last.min(frames.saturating_sub(1));
    let every = every.max(1);
    move |i| i >= first && i <= last && i.is_multiple_of(every)
}

/// What a run did and how long each stage took.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub scene: String,
    pub frames: u64,
    pub width: u32,
    pub height: u32,
    pub samples: u32,
    pub wall: Duration,
    pub simulate: Duration,
    pub render: RenderStats,
    pub sink: SinkStats,
    pub counters: Counters,
    pub info: ContextInfo,
    pub simulated_seconds: f64,
    /// The checkpoint frame this run continued from.
    pub resumed_from: Option<u64>,
    /// The last frame done, when a stop request ended the run early.
    pub interrupted: Option<u64>,
    pub checkpoints_written: u64,
}

impl RunReport {
    pub fn fps(&self) -> f64 {
        self.frames as f64 / self.wall.as_secs_f64().max(1e-9)
    }

    /// The run as one JSON object (`--json`): what a script or CI needs to check a render.
    pub fn to_json(&self, out: &std::path::Path) -> serde_json::Value {
        let ms = |d: Duration, n: u64| 1e3 * d.as_secs_f64() / n.max(1) as f64;
        serde_json::json!({
            "scene": self.scene,
            "frames": self.frames,
            "width": self.width,
            "height": self.height,
            "samples": self.samples,
            "wall_s": self.wall.as_secs_f64(),
            "frames_per_s": self.fps(),
            "simulated_s": self.simulated_seconds,
            "ms_per_frame": {
                "simulate": ms(self.simulate, self.frames),
                "draw": ms(self.render.draw, self.render.frames_drawn),
                "readback": ms(self.render.readback, self.render.frames_read),
                "encode_cpu": ms(self.sink.encode, self.sink.frames),
                "wall": ms(self.wall, self.frames),
            },
            "counters": self.counters,
            "render": {
                "frames_drawn": self.render.frames_drawn,
                "frames_read": self.render.frames_read,
                "draw_calls": self.render.draw_calls,
            },
            "output": {
                "folder": out.display().to_string(),
                "frames_written": self.sink.frames,
                "bytes": self.sink.bytes,
                "encoder_threads": self.sink.workers,
            },
            "resumed_from": self.resumed_from,
            "interrupted_after": self.interrupted,
            "checkpoints_written": self.checkpoints_written,
            "gl": {
                "renderer": self.info.gl_renderer,
                "version": self.info.gl_version,
                "vendor": self.info.gl_vendor,
                "device": self.info.device,
            },
        })
    }

    /// One line for the end of a run.
    pub fn summary(&self) -> String {
        format!(
            "{}: {} frames {}×{} in {:.2} s ({:.1} frames/s), {:.2} s simulated, {} particles at the end",
            self.scene,
            self.frames,
            self.width,
            self.height,
            self.wall.as_secs_f64(),
            self.fps(),
            self.simulated_seconds,
            self.counters.particles
        )
    }

    /// Per-frame cost of each stage. Encoding runs on `workers` threads beside the render thread,
    /// so the wall time per frame approaches the slowest stage, not the sum.
    pub fn stage_table(&self) -> String {
        let per = |d: Duration, n: u64| 1e3 * d.as_secs_f64() / n.max(1) as f64;
        let f = self.frames;
        let mut s = String::new();
        s += &format!(
            "renderer: {} | {}\n",
            self.info.gl_renderer, self.info.device
        );
        s += &format!(
            "stage       ms/frame  (frames: {f}, MSAA {}x, {} PNG workers)\n",
            self.samples, self.sink.workers
        );
        s += &format!("simulate    {:8.3}\n", per(self.simulate, f));
        s += &format!(
            "draw        {:8.3}\n",
            per(self.render.draw, self.render.frames_drawn)
        );
        s += &format!(
            "readback    {:8.3}\n",
            per(self.render.readback, self.render.frames_read)
        );
        s += &format!(
            "encode      {:8.3}  (CPU time per frame on one worker; {:.1} MB written)\n",
            per(self.sink.encode, self.sink.frames),
            self.sink.bytes as f64 / 1e6
        );
        s += &format!(
            "wall        {:8.3}  ({:.1} frames/s end to end)\n",
            per(self.wall, f),
            self.fps()
        );
        let c = &self.counters;
        s += &format!(
            "work: {} steps, {} particle updates, {} neighbour searches, {} surface cells ({} cell updates)\n",
            c.steps, c.particle_steps, c.neighbour_searches, c.surface_cells, c.cells_updated
        );
        s += &format!(
            "      {} frames drawn, {} draw calls, {} read back, {} encoded",
            self.render.frames_drawn,
            self.render.draw_calls,
            self.render.frames_read,
            self.sink.frames
        );
        s
    }
}

/// Render `scene` into `sink`. Frame `i` shows the state at `t = i · steps_per_frame · dt`.
pub fn render(
    scene: &Scene,
    opts: &RunOptions,
    sink: &mut dyn FrameSink,
) -> Result<RunReport, RunError> {
    let start = Instant::now();
    if opts.export_particles.is_some() && scene.sph().is_none() {
        return Err(RunError::Scene(SceneError::Invalid {
            origin: format!("scene `{}`", scene.name),
            key: "sph".into(),
            problem: "is missing: --export-particles writes SPH particles (x,y,vx,vy,density,pressure); this scene has none".into(),
        }));
    }
    // Output files are checked before any GL or simulation work.
    let frames = scene.output.frames as u64;
    let last = opts
        .range
        .map_or(u64::MAX, |r| r.1)
        .min(frames.saturating_sub(1));
    // Also what a resume keeps of the earlier run's files and replays.
    let writes = writes(opts.range, opts.every, frames);
    let continued = opts
        .resume
        .as_ref()
        .filter(|r| r.replay_from.is_some())
        .map(|r| r.checkpoint.frame);
    let mut metrics = opts
        .metrics
        .as_deref()
        .map(|p| match continued {
            Some(after) => MetricsWriter::resume(p, |i| i <= after && writes(i)),
            None => MetricsWriter::create(p),
        })
        .transpose()?;
    let export = opts
        .export_particles
        .as_deref()
        .map(|dir| ParticleExport::create(dir, opts.export_format))
        .transpose()?;
    let out = &scene.output;
    let mut renderer = Renderer::new(opts.device, out.width, out.height, out.samples)?;
    let camera = Camera::new(&scene.camera, out.width, out.height);
    let mut simulation = sim::build(scene)?;
    let mut draw = DrawData::default();

    // Frames written so far with their times: what a checkpoint records and a resume replays.
    let mut log: Vec<(u64, f64)> = Vec::new();
    let mut begin = 0;
    if let Some(r) = &opts.resume {
        let failed = |problem: String| RunError::Resume {
            path: r.path.clone(),
            problem,
        };
        let c = &r.checkpoint;
        simulation
            .load_state(&c.state)
            .map_err(|e| failed(e.to_string()))?;
        begin = c.frame + 1;
        log = c.written.clone();
        if let Some(dir) = &r.replay_from {
            for &(index, time) in &c.written {
                if !writes(index) || !sink.wants_replay(index) {
                    continue;
                }
                let (width, height, rgba) = crate::output::png::read_frame(dir, index)
                    .map_err(|e| failed(format!("the earlier run's frame {e}")))?;
                if (width, height) != (out.width, out.height) {
                    return Err(failed(format!(
                        "frame {index} of the earlier run is {width}×{height}, this run is {}×{}",
                        out.width, out.height
                    )));
                }
                sink.replay(Frame {
                    index,
                    time,
                    width,
                    height,
                    rgba,
                })?;
            }
        }
    }
    let fingerprint = opts
        .checkpoints
        .as_ref()
        .map(|_| checkpoint::fingerprint(scene));
    let mut checkpoints_written = 0;
    let mut interrupted = None;

    let bar = if opts.progress && std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(last + 1);
        bar.set_position(begin);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} frames, {per_sec}, ETA {eta}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        bar.set_prefix(scene.name.clone());
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };

    let mut simulate = Duration::ZERO;
    let mut written = 0u64;
    for index in begin..=last {
        if index > 0 {
            let t0 = Instant::now();
            for _ in 0..out.steps_per_frame {
                simulation.step()?;
            }
            simulation.end_frame()?;
            simulate += t0.elapsed();
        }
        if writes(index) {
            if let Some(m) = &mut metrics {
                m.write(index, simulation.as_ref())?;
            }
            if let Some(e) = &export {
                e.write(index, simulation.as_ref())?;
            }
            if sink.wants(index) {
                draw.clear();
                simulation.draw(&mut draw);
                renderer.draw(&draw, &camera, out.background)?;
                let mut rgba = sink.buffer();
                renderer.read(&mut rgba)?;
                let time = simulation.time();
                sink.write(Frame {
                    index,
                    time,
                    width: out.width,
                    height: out.height,
                    rgba,
                })?;
                log.push((index, time));
                written += 1;
            }
        }
        bar.inc(1);
        // Checked after the frame in flight, so a stop request loses no finished work.
        let stop = index < last && opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
        if let (Some(plan), Some(fingerprint)) = (&opts.checkpoints, &fingerprint)
            && ((index > 0 && index % plan.every == 0) || stop || index == last)
        {
            // Also at the last frame: the next part of a split render starts from it
            // (--from-checkpoint), and a --resume of a finished run has nothing left to do.
            // Only frames already on disk may be counted as done.
            sink.flush()?;
            let c = Checkpoint {
                frame: index,
                scene: fingerprint.clone(),
                written: log.clone(),
                state: simulation.save_state(),
            };
            checkpoint::write(&plan.dir, &c, plan.keep)?;
            checkpoints_written += 1;
        }
        if stop {
            interrupted = Some(index);
            sink.stopped_early();
            break;
        }
    }
    let sink_stats = sink.finish()?;
    bar.finish_and_clear();
    Ok(RunReport {
        scene: scene.name.clone(),
        frames: written,
        width: out.width,
        height: out.height,
        samples: renderer.samples(),
        wall: start.elapsed(),
        simulate,
        render: renderer.stats,
        sink: sink_stats,
        counters: simulation.counters(),
        info: renderer.info().clone(),
        simulated_seconds: simulation.time(),
        resumed_from: opts.resume.as_ref().map(|r| r.checkpoint.frame),
        interrupted,
        checkpoints_written,
    })
}
