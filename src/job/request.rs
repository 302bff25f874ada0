//! What a `render` command asks for, as plain data: the command line (or a test, or another
//! front end) fills it; [`super::plan`] checks it.

use std::path::PathBuf;

use super::part::PartSpec;
use super::sweep::VariantSpec;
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

/// Files beside the frames, as the request names them (with several scenes each gets its own
/// name: see [`super::plan`]).
#[derive(Debug, Clone, Default)]
pub struct Files {
    pub video: Option<PathBuf>,
    pub apng: Option<PathBuf>,
    pub contact_sheet: Option<PathBuf>,
    pub metrics: Option<PathBuf>,
    pub export_particles: Option<PathBuf>,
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
