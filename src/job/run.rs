//! The render loop: simulate, draw, read back and hand frames to a sink, with timing,
//! diagnostics, checkpoints and a stop request honoured between frames.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

pub use super::error::RunError;
use super::report::RunReport;
use super::resume::{self, Resume};
use super::selection::Selection;
use super::stop::Stop;
use crate::checkpoint::{self, Checkpoint};
use crate::draw::DrawData;
use crate::output::diagnostics::{ExportFormat, MetricsWriter, ParticleExport};
use crate::output::{Frame, FrameSink, OutputError, SinkStats};
use crate::render::{Camera, DeviceChoice, Renderer};
use crate::scene::{Scene, SceneError};
use crate::sim::{self, SimError, Simulation};

/// `--checkpoint-every K`: the state every K frames into `dir`, the newest `keep` kept (0: all).
#[derive(Debug, Clone)]
pub struct CheckpointPlan {
    pub dir: PathBuf,
    pub every: u64,
    pub keep: usize,
    /// No checkpoint before this frame: a part writes only those of its own frames, since the
    /// parts before it write theirs (with their own lists of frames written).
    pub from: u64,
}

/// How one scene runs; `Default` renders every frame with no extra files.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub device: DeviceChoice,
    /// Show a progress bar (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Write one JSON object per frame here.
    pub metrics: Option<PathBuf>,
    /// Write the SPH particles of every frame into this folder.
    pub export_particles: Option<PathBuf>,
    pub export_format: ExportFormat,
    /// Write every K-th frame only (0 and 1: every frame). The others are simulated but neither
    /// drawn, read back, encoded nor written to the metrics or particle files.
    pub every: u64,
    /// Write only frames `first..=last` (the simulation still runs from t = 0 and stops after
    /// `last`); `None` writes all.
    pub range: Option<(u64, u64)>,
    pub checkpoints: Option<CheckpointPlan>,
    pub resume: Option<Resume>,
    /// A folder holding the state of every frame written (`splash simulate --all-frames`): each
    /// frame is loaded from it and drawn, nothing is simulated.
    pub states: Option<PathBuf>,
    /// A signal handler's stop request: the run stops after the frame in flight.
    pub stop: Option<Arc<Stop>>,
}

impl RunOptions {
    pub fn selection(&self, scene: &Scene) -> Selection {
        Selection::new(self.range, self.every, scene.output.frames as u64)
    }
}

/// The `--metrics` and `--export-particles` writers of a run.
struct Diagnostics {
    metrics: Option<MetricsWriter>,
    export: Option<ParticleExport>,
}

impl Diagnostics {
    /// Opened before any GL or simulation work, so a bad path fails at once. A resumed run keeps
    /// the earlier run's metrics lines up to its checkpoint.
    fn open(scene: &Scene, opts: &RunOptions, selection: Selection) -> Result<Self, RunError> {
        if opts.export_particles.is_some() && scene.sph().is_none() {
            return Err(RunError::Scene(SceneError::Invalid {
                origin: format!("scene `{}`", scene.name),
                key: "sph".into(),
                problem: "is missing: --export-particles writes SPH particles (x,y,vx,vy,density,pressure); this scene has none".into(),
            }));
        }
        let continued = opts
            .resume
            .as_ref()
            .filter(|r| r.replay_from.is_some())
            .map(|r| r.checkpoint.frame);
        let metrics = opts
            .metrics
            .as_deref()
            .map(|p| match continued {
                Some(after) => MetricsWriter::resume(p, |i| i <= after && selection.contains(i)),
                None => MetricsWriter::create(p),
            })
            .transpose()?;
        let export = opts
            .export_particles
            .as_deref()
            .map(|dir| ParticleExport::create(dir, opts.export_format))
            .transpose()?;
        Ok(Diagnostics { metrics, export })
    }

    fn write(&mut self, index: u64, simulation: &dyn Simulation) -> Result<(), OutputError> {
        if let Some(m) = &mut self.metrics {
            m.write(index, &simulation.measure())?;
        }
        if let (Some(e), Some(fields)) = (&self.export, simulation.particle_fields()) {
            e.write(index, simulation.time(), &fields)?;
        }
        Ok(())
    }
}

/// A progress bar on stderr when it is a terminal and `show`; hidden otherwise.
pub(crate) fn progress_bar(show: bool, name: &str, len: u64, at: u64) -> indicatif::ProgressBar {
    if !(show && std::io::stderr().is_terminal()) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_position(at);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} frames, {rate}, ETA {eta}",
        )
        .expect("static template")
        // indicatif's own {per_sec} prints "72.9397/s".
        .with_key(
            "rate",
            |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let _ = write!(w, "{:.1} frames/s", s.per_sec());
            },
        )
        .progress_chars("=> "),
    );
    bar.set_prefix(name.to_string());
    bar
}

/// The simulation, drawn and read back into frames for a sink.
struct Frames<'a> {
    scene: &'a Scene,
    simulation: Box<dyn Simulation>,
    renderer: Renderer,
    camera: Camera,
    draw: DrawData,
    /// Frames written so far with their times: what a checkpoint records and a resume replays.
    log: Vec<(u64, f64)>,
    written: u64,
    simulate: Duration,
}

impl<'a> Frames<'a> {
    /// The camera and the simulation of `scene`, drawn by `renderer` ([`open_renderer`]); the
    /// simulation honours `opts.stop` between substeps.
    fn open(
        scene: &'a Scene,
        opts: &RunOptions,
        renderer: Renderer,
    ) -> Result<Frames<'a>, RunError> {
        let out = &scene.output;
        let mut simulation = sim::build(scene)?;
        if let Some(s) = &opts.stop {
            simulation.set_interrupt(s.interrupt());
        }
        Ok(Frames {
            scene,
            renderer,
            camera: Camera::new(&scene.camera, out.width, out.height),
            simulation,
            draw: DrawData::default(),
            log: Vec::new(),
            written: 0,
            simulate: Duration::ZERO,
        })
    }

    /// What these frames did, with the sinks' figures; the run's own fields (wall time, resume,
    /// interrupt, checkpoints) are the caller's to fill.
    fn report(&self, sink: SinkStats) -> RunReport {
        let out = &self.scene.output;
        RunReport {
            scene: self.scene.name.clone(),
            frames: self.written,
            width: out.width,
            height: out.height,
            samples: self.renderer.samples(),
            wall: Duration::ZERO,
            simulate: self.simulate,
            render: self.renderer.stats,
            sink,
            counters: self.simulation.counters(),
            info: self.renderer.info().clone(),
            simulated_seconds: self.simulation.time(),
            resumed_from: None,
            interrupted: None,
            checkpoints_written: 0,
        }
    }

    /// Advance from frame `index − 1` to frame `index`; a stop request ends it between steps
    /// (and the simulation between substeps) with `SimError::Interrupted`.
    fn advance(&mut self, index: u64, stop: Option<&Stop>) -> Result<(), SimError> {
        let t0 = Instant::now();
        advance(self.simulation.as_mut(), self.scene, index, stop)?;
        self.simulate += t0.elapsed();
        Ok(())
    }

    /// Draw, read back and hand over frame `index` if the sink wants it.
    fn write(&mut self, index: u64, sink: &mut dyn FrameSink) -> Result<(), RunError> {
        if !sink.wants(index) {
            return Ok(());
        }
        let out = &self.scene.output;
        self.draw.clear();
        self.simulation.draw(&mut self.draw);
        self.renderer
            .draw(&self.draw, &self.camera, out.background)?;
        let mut rgba = sink.buffer();
        self.renderer.read(&mut rgba)?;
        let time = self.simulation.time();
        sink.write(Frame {
            index,
            time,
            width: out.width,
            height: out.height,
            rgba,
        })?;
        self.log.push((index, time));
        self.written += 1;
        Ok(())
    }

    /// The state at `index`, once every frame up to it is on disk: only finished frames may be
    /// counted as done.
    fn checkpoint(
        &self,
        index: u64,
        plan: &CheckpointPlan,
        fingerprint: &str,
        sink: &mut dyn FrameSink,
    ) -> Result<(), RunError> {
        sink.flush()?;
        let c = Checkpoint {
            frame: index,
            scene: fingerprint.to_string(),
            written: self.log.clone(),
            state: self.simulation.save_state(),
        };
        checkpoint::write(&plan.dir, &c, plan.keep)?;
        Ok(())
    }
}

/// Advance `simulation` of `scene` from frame `index − 1` to frame `index` (frame 0 is the
/// initial state); a stop request ends it between steps with `SimError::Interrupted`.
pub(crate) fn advance(
    simulation: &mut dyn Simulation,
    scene: &Scene,
    index: u64,
    stop: Option<&Stop>,
) -> Result<(), SimError> {
    if index == 0 {
        return Ok(());
    }
    for _ in 0..scene.output.steps_per_frame {
        if stop.is_some_and(|s| s.requested()) {
            let time = simulation.time();
            return Err(SimError::Interrupted { time });
        }
        simulation.step()?;
    }
    simulation.end_frame()
}

/// Marks the frame loop as running for as long as it lives, so a signal waits for the frame in
/// flight; cleared on every way out, errors included.
pub(crate) struct InLoop<'a>(Option<&'a Stop>);

impl<'a> InLoop<'a> {
    pub(crate) fn enter(stop: Option<&'a Stop>) -> InLoop<'a> {
        if let Some(s) = stop {
            s.set_in_loop(true);
        }
        InLoop(stop)
    }
}

impl Drop for InLoop<'_> {
    fn drop(&mut self) {
        if let Some(s) = self.0 {
            s.set_in_loop(false);
        }
    }
}

/// Render `scene` into `sink`. Frame `i` shows the state at `t = i · steps_per_frame · dt`.
pub fn render(
    scene: &Scene,
    opts: &RunOptions,
    sink: &mut dyn FrameSink,
) -> Result<RunReport, RunError> {
    let renderer = open_renderer(scene, opts.device)?;
    render_on(renderer, scene, opts, sink)
}

/// The GL context `scene` is drawn in, with its scenery: made first, so a device or a setting
/// the driver refuses (`--samples 8` where it has 4) fails before the job touches its folder.
pub fn open_renderer(scene: &Scene, device: DeviceChoice) -> Result<Renderer, RunError> {
    let out = &scene.output;
    let mut renderer = Renderer::new(device, out.width, out.height, out.samples)?;
    renderer.set_scenery(crate::scenery::of(scene))?;
    Ok(renderer)
}

/// [`render`] in a context already made by [`open_renderer`].
pub fn render_on(
    renderer: Renderer,
    scene: &Scene,
    opts: &RunOptions,
    sink: &mut dyn FrameSink,
) -> Result<RunReport, RunError> {
    let start = Instant::now();
    let selection = opts.selection(scene);
    let last = selection.last();
    let mut diagnostics = Diagnostics::open(scene, opts, selection)?;
    let out = &scene.output;
    let mut frames = Frames::open(scene, opts, renderer)?;
    let stop = opts.stop.as_deref();
    if let Some(dir) = &opts.states {
        return draw_states(
            dir,
            selection,
            &mut frames,
            &mut diagnostics,
            opts,
            sink,
            start,
        );
    }
    let mut begin = 0;
    if let Some(r) = &opts.resume {
        (begin, frames.log) = resume::restore(r, frames.simulation.as_mut())?;
        resume::replay(r, selection, out, sink)?;
    }
    let fingerprint = opts
        .checkpoints
        .as_ref()
        .map(|_| checkpoint::fingerprint(scene));
    let mut checkpoints_written = 0;
    let mut interrupted = None;
    let bar = progress_bar(opts.progress, &scene.name, last + 1, begin);
    // From here a signal waits for the frame in flight; before, nothing was written yet.
    let _in_loop = InLoop::enter(stop);
    for index in begin..=last {
        if let Err(e) = frames.advance(index, stop) {
            let SimError::Interrupted { .. } = e else {
                return Err(e.into());
            };
            // The state is part-way to `index`: no checkpoint of it; the last one stands.
            interrupted = Some(index - 1);
            sink.stopped_early();
            break;
        }
        if selection.contains(index) {
            diagnostics.write(index, frames.simulation.as_ref())?;
            frames.write(index, sink)?;
        }
        bar.inc(1);
        // Checked after the frame in flight, so a stop request loses no finished work.
        let stopping = index < last && stop.is_some_and(|s| s.requested());
        // Also at the last frame: the next part of a split render starts from it
        // (--from-checkpoint), and a --resume of a finished run has nothing left to do.
        if let (Some(plan), Some(fingerprint)) = (&opts.checkpoints, &fingerprint)
            && index >= plan.from
            && ((index > 0 && index % plan.every == 0) || stopping || index == last)
        {
            frames.checkpoint(index, plan, fingerprint, sink)?;
            checkpoints_written += 1;
        }
        if stopping {
            interrupted = Some(index);
            sink.stopped_early();
            break;
        }
    }
    let sink = sink.finish()?;
    bar.finish_and_clear();
    Ok(RunReport {
        wall: start.elapsed(),
        resumed_from: opts.resume.as_ref().map(|r| r.checkpoint.frame),
        interrupted,
        checkpoints_written,
        ..frames.report(sink)
    })
}

/// Render the frames of `selection` from the states in `dir`, one checkpoint a frame, checked
/// against the scene: the simulation is loaded, never stepped.
fn draw_states(
    dir: &std::path::Path,
    selection: Selection,
    frames: &mut Frames,
    diagnostics: &mut Diagnostics,
    opts: &RunOptions,
    sink: &mut dyn FrameSink,
    start: Instant,
) -> Result<RunReport, RunError> {
    let fingerprint = checkpoint::fingerprint(frames.scene);
    let stop = opts.stop.as_deref();
    let bar = progress_bar(opts.progress, &frames.scene.name, selection.count(), 0);
    let _in_loop = InLoop::enter(stop);
    let mut interrupted = None;
    for k in 0..selection.count() {
        let index = selection.nth(k);
        let t0 = Instant::now();
        let path = dir.join(checkpoint::file_name(index));
        let c = checkpoint::read_found(&path)?;
        checkpoint::check_scene(&path, &c, &fingerprint, "--checkpoints")?;
        frames
            .simulation
            .load_state(&c.state)
            .map_err(|e| e.to_string())
            .and_then(|()| {
                if c.frame != index {
                    return Err(format!(
                        "it holds frame {}, not frame {index} as its name says",
                        c.frame
                    ));
                }
                resume::consistent(&c, frames.simulation.time())
            })
            .map_err(|problem| RunError::Resume {
                path: path.clone(),
                problem,
            })?;
        frames.simulate += t0.elapsed();
        diagnostics.write(index, frames.simulation.as_ref())?;
        frames.write(index, sink)?;
        bar.inc(1);
        if k + 1 < selection.count() && stop.is_some_and(|s| s.requested()) {
            interrupted = Some(index);
            sink.stopped_early();
            break;
        }
    }
    let sink = sink.finish()?;
    bar.finish_and_clear();
    Ok(RunReport {
        wall: start.elapsed(),
        interrupted,
        ..frames.report(sink)
    })
}
