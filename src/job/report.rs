//! What a run did: the summary line, the per-stage table (`--stats`) and the JSON object
//! (`--json`).

use std::path::Path;
use std::time::Duration;

use super::request::Show;
use crate::output::SinkStats;
use crate::render::{ContextInfo, RenderStats};
use crate::sim::Counters;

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
    pub fn to_json(&self, out: &Path) -> serde_json::Value {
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
                "sync_wall": ms(self.sink.sync, self.sink.frames),
                "wall": ms(self.wall, self.frames),
            },
            "counters": self.counters,
            "render": {
                "frames_drawn": self.render.frames_drawn,
                "frames_read": self.render.frames_read,
                "draw_calls": self.render.draw_calls,
                "still_draw_calls": self.render.still_draw_calls,
                "frames_composed_in_memory": self.render.cpu_frames,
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
            "{}: {} {}×{} in {:.2} s ({:.1} frames/s), {:.2} s simulated, {} particles at the end",
            self.scene,
            match self.frames {
                1 => "1 frame".to_string(),
                n => format!("{n} frames"),
            },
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
        if !self.sink.sync.is_zero() {
            s += &format!(
                "sync        {:8.3}  (wall time per frame making the files durable, beside the encoders)\n",
                per(self.sink.sync, self.sink.frames)
            );
        }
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
            "      {} frames drawn ({} composed in memory), {} draw calls ({} of them the still layers), {} read back, {} encoded",
            self.render.frames_drawn,
            self.render.cpu_frames,
            self.render.draw_calls,
            self.render.still_draw_calls,
            self.render.frames_read,
            self.sink.frames
        );
        s
    }

    /// Print what `show` asks for: the stage table and summary on stderr, the JSON on stdout.
    pub fn print(&self, show: Show, out: &Path) {
        if show.stats {
            crate::output::stdout::err_raw(format_args!("{}", self.stage_table()));
        }
        if !show.quiet {
            // One line even when --out holds a newline.
            let line = format!("{} → {}", self.summary(), out.display());
            crate::errln!("{line}");
        }
        if show.json {
            crate::outln!("{}", self.to_json(out));
        }
    }
}
