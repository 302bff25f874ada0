//! What a `render` command asks for, as plain data: the command line (or a test, or another
//! front end) fills it; [`super::plan`] checks it.

use std::path::PathBuf;

pub use super::files::Files;
use super::part::PartSpec;
use crate::output::diagnostics::ExportFormat;
use crate::render::DeviceChoice;
use crate::scene::PngCompression;

/// One `splash render` call: the scenes, where they go, and every flag.
#[derive(Debug, Clone, Default)]
pub struct Request {
    /// Built-in scene names or scene file paths; several render into `out/<scene name>/`.
    pub scenes: Vec<String>,
    /// The output folder of the PNG frames.
    pub out: PathBuf,
    /// `--set key.path=value` overrides, applied to the scene document before it is read.
    pub sets: Vec<String>,
    /// Flags that replace a scene value (`None`: the scene's).
    pub overrides: Overrides,
    pub device: Option<DeviceChoice>,
    /// PNG encoder threads (`None`: the number of CPU cores).
    pub jobs: Option<usize>,
    /// The files written beside the frames.
    pub files: Files,
    pub export_format: ExportFormat,
    /// Frames on the contact sheet.
    pub sheet_frames: u64,
    /// Write only every K-th frame (1: all).
    pub every: u64,
    /// First and last frame to write (`None`: the scene's first and last).
    pub start: Option<u64>,
    pub end: Option<u64>,
    /// Write a checkpoint every K frames.
    pub checkpoint_every: Option<u64>,
    /// Checkpoints kept, the newest; 0 keeps all.
    pub keep_checkpoints: usize,
    /// Continue from the newest usable checkpoint in `out`.
    pub resume: bool,
    /// Start the simulation from this checkpoint file.
    pub from_checkpoint: Option<PathBuf>,
    /// `--part I/N`: write only this part's share of the frames.
    pub part: Option<PartSpec>,
    /// `--checkpoints DIR`: a part starts from the checkpoint `splash simulate` wrote into
    /// `DIR/checkpoints` for its first frame, instead of simulating from t = 0.
    pub checkpoints: Option<PathBuf>,
    /// `--sweep key=v1,v2`: one render per value, each into `out/key=value`.
    pub sweep: Vec<String>,
    /// `--variant`: render only this variant of the sweep.
    pub variant: Option<VariantSpec>,
    pub show: Show,
}

/// Command-line values that replace the scene's `[output]` values and seeds.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    pub frames: Option<u32>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub samples: Option<u32>,
    pub fps: Option<f64>,
    pub seed: Option<u64>,
    pub png_compression: Option<PngCompression>,
}

/// What the run prints.
#[derive(Debug, Clone, Copy, Default)]
pub struct Show {
    /// The time per frame of each stage.
    pub stats: bool,
    /// The summary as one JSON object on stdout.
    pub json: bool,
    /// No progress bar and no summary line.
    pub quiet: bool,
}

/// `--variant`: which of the sweep's variants this run renders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VariantSpec {
    Index(usize),
    /// From `$SLURM_ARRAY_TASK_ID` or `$JOB_COMPLETION_INDEX`, as `--part auto` reads them.
    Auto,
}

impl std::str::FromStr for VariantSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<VariantSpec, String> {
        if s.trim().eq_ignore_ascii_case("auto") {
            return Ok(VariantSpec::Auto);
        }
        s.trim()
            .parse()
            .map(VariantSpec::Index)
            .map_err(|_| format!("`{s}` is not a variant: give its index (0, 1, …) or auto"))
    }
}
