//! The command line's types (clap): flags and their help, and their translation into the
//! library's plain [`Request`]. The library itself has no clap types.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use splash::bench::Which;
use splash::compare::Tolerance;
use splash::job::{Files, Overrides, PartSpec, Request, Show, VariantSpec};
use splash::output::diagnostics::ExportFormat;
use splash::render::DeviceChoice;
use splash::scene::PngCompression;

#[derive(Parser)]
#[command(
    name = "splash",
    version,
    about = "Particle-based fluid simulations rendered off-screen (headless EGL/OpenGL) into PNG sequences"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Simulate a scene and write its frames as OUT/frame_00000.png, frame_00001.png, …
    Render(Box<RenderArgs>),
    /// Run only the simulation of a scene (no GL context, no drawing) and write the state at
    /// the start of each of N parts into OUT/checkpoints/, for `render --part I/N --checkpoints
    /// OUT`. Give it the scene flags the render gets (they decide the frames).
    Simulate(Box<SimulateArgs>),
    /// Check that every frame of a render in DIR is there and whole (naming the first missing or
    /// damaged one, exit 1), then build the files made of all of them from the PNGs: the last
    /// job of an array, once the parts are done. Reads DIR/render.json, which every render
    /// writes.
    Assemble(AssembleArgs),
    /// Print the EGL and OpenGL implementation splash would render with, and every EGL device.
    Info {
        /// EGL device: auto, hardware, software, surfaceless or an index from this list
        /// [env: SPLASH_DEVICE]
        #[arg(long)]
        device: Option<DeviceChoice>,
    },
    /// List the built-in scenes.
    Scenes,
    /// Compare two images with tolerances; exit 0 if they match, 1 if not, 2 on error.
    Compare(CompareArgs),
    /// Run time against error: sweep the settings that trade speed for accuracy, print a table
    /// and write OUT/<simulation>.csv and OUT/<simulation>.png (error vs wall time, log-log,
    /// Pareto front ringed).
    Bench(BenchArgs),
}

#[derive(clap::Args)]
pub struct BenchArgs {
    /// What to study [default: all].
    pub simulation: Option<WhichArg>,
    /// Folder for the CSV files and plots (created if missing).
    #[arg(long, short, default_value = "bench")]
    pub out: PathBuf,
    /// Smaller sweeps: still minutes for all four subjects (about 2.5 min of CPU, nearly all of
    /// it sph and stability; fountain and surface take seconds).
    #[arg(long)]
    pub quick: bool,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Built-in scene names (see `splash scenes`) or paths to scene .toml files. With several,
    /// each renders into OUT/<scene name>/ and file flags (--video, --apng, --contact-sheet,
    /// --metrics) get "-<scene name>" before their extension (--export-particles: DIR/<name>).
    #[arg(required = true, value_name = "SCENE")]
    pub scenes: Vec<String>,
    /// Output folder for the PNG frames (created if missing).
    #[arg(long, short)]
    pub out: PathBuf,
    /// The scene flags, shared with `simulate`.
    #[command(flatten)]
    pub scene: SceneFlags,
    /// EGL device: auto (a GPU if there is one, else llvmpipe), hardware, software,
    /// surfaceless, or an index from `splash info` [env: SPLASH_DEVICE]
    #[arg(long)]
    pub device: Option<DeviceChoice>,
    /// PNG encoder threads, 1 to 256, and at most as many as hold 4 GiB of frames (16 at
    /// 8192×8192) [default: the number of CPU cores, within the same bound].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// How hard the PNG frames are compressed (the pixels are the same): fast, or zlib's
    /// default or best level, many times slower for smaller files [default: the scene's
    /// output.png_compression].
    #[arg(long, value_enum, value_name = "LEVEL")]
    pub png_compression: Option<PngCompressionArg>,
    /// Print the time per frame of each stage (simulate, draw, readback, encode) at the end.
    #[arg(long)]
    pub stats: bool,
    /// Write one JSON object per frame to this file (frame, time, particles, and per scene:
    /// surface energy and volume; SPH substeps, dt, max_speed, kinetic_energy,
    /// density_error_mean, density_error_max).
    #[arg(long, value_name = "FILE.jsonl")]
    pub metrics: Option<PathBuf>,
    /// Write the SPH particles of every frame as DIR/frame_00000.csv (x,y,vx,vy,density,pressure)
    /// and/or DIR/frame_00000.vtk (for ParaView), as --export-format says.
    #[arg(long, value_name = "DIR")]
    pub export_particles: Option<PathBuf>,
    /// The files --export-particles writes per frame.
    #[arg(long, value_enum, default_value_t, requires = "export_particles")]
    pub export_format: ExportArg,
    /// Print the run summary as one JSON object on stdout (scene, frames, times per stage,
    /// counters, output folder, GL renderer), for scripts and CI.
    #[arg(long)]
    pub json: bool,
    /// Also write the frames as one animated PNG (APNG, played at the scene's output.fps), for
    /// reports and browsers; pure Rust, no ffmpeg needed.
    #[arg(long, value_name = "FILE.png")]
    pub apng: Option<PathBuf>,
    /// Also write the frames as an H.264 MP4 (yuv420p, odd sizes padded by a pixel) through
    /// ffmpeg, which must be installed (`apt-get install ffmpeg`; checked before any work;
    /// [env: SPLASH_FFMPEG] names another executable). The PNG frames are written too.
    #[arg(long, value_name = "FILE.mp4")]
    pub video: Option<PathBuf>,
    /// Frame rate of --video and --apng, with one of them [default: the scene's output.fps].
    #[arg(long)]
    pub fps: Option<f64>,
    /// Also write one image of --sheet-frames evenly spaced frames in a grid, each labelled
    /// with its frame number and simulated time, for a printed report.
    #[arg(long, value_name = "FILE.png")]
    pub contact_sheet: Option<PathBuf>,
    /// Frames on the contact sheet (first and last included).
    #[arg(long, value_name = "N", default_value_t = 12, requires = "contact_sheet",
          value_parser = clap::value_parser!(u64).range(1..=400))]
    pub sheet_frames: u64,
    /// Write the complete simulation state every K frames into OUT/checkpoints/ (versioned,
    /// checksummed, written atomically), so --resume can continue a stopped run.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub checkpoint_every: Option<u64>,
    /// Checkpoints kept (the newest), with --checkpoint-every; 0 keeps all [default: 2].
    #[arg(long, value_name = "N", requires = "checkpoint_every")]
    pub keep_checkpoints: Option<usize>,
    /// Continue the render in --out from its newest valid checkpoint (the frames are
    /// byte-identical to an uninterrupted run's; video, APNG and contact sheet are rebuilt
    /// whole). Run the same command with --resume added; without a checkpoint it starts at 0.
    #[arg(long, conflicts_with = "from_checkpoint")]
    pub resume: bool,
    /// Start the simulation from this checkpoint file instead of t = 0 (with --start, a job of a
    /// job array need not simulate the frames before its own) [default --start: the frame after
    /// the checkpoint's].
    #[arg(long, value_name = "FILE")]
    pub from_checkpoint: Option<PathBuf>,
    /// Write only part I of N (0-based) of the frames: the written frames in N contiguous
    /// ranges as equal as possible, so the tasks of a job array share one render into one
    /// --out. `auto/N` or `auto` take I from $SLURM_ARRAY_TASK_ID (relative to the array's
    /// first index; N from $SLURM_ARRAY_TASK_COUNT) or $JOB_COMPLETION_INDEX (Kubernetes; give
    /// N). A part re-simulates from t = 0 unless --checkpoints is given; --metrics gets
    /// "-part-I-of-N"; a part keeps all its own checkpoints.
    #[arg(long, value_name = "I/N")]
    pub part: Option<PartSpec>,
    /// With --part: start from the checkpoint `splash simulate --checkpoints-for N` wrote into
    /// DIR for this part's first frame, instead of simulating the frames before it.
    #[arg(long, value_name = "DIR")]
    pub checkpoints: Option<PathBuf>,
    /// Render one variant of the scene per value (repeatable: every combination), each into
    /// OUT/KEY=VALUE/ with its --set in its render.json: --sweep sph.spacing=0.01,0.005. Values
    /// are split at commas outside brackets, braces and quotes.
    #[arg(long, value_name = "KEY=V1,V2,…")]
    pub sweep: Vec<String>,
    /// With --sweep: render only variant I (0-based, the first --sweep varying slowest), or
    /// `auto`: I from $SLURM_ARRAY_TASK_ID or $JOB_COMPLETION_INDEX, so a job array renders
    /// one variant per task.
    #[arg(long, value_name = "I")]
    pub variant: Option<VariantSpec>,
    /// No progress bar, no summary line and no "resuming after frame N" line. Still printed:
    /// what --stats and --json ask for, warnings, notes (checkpoints passed over or deleted),
    /// interruption messages and errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// A built-in scene name (see `splash scenes`) or the path to a scene .toml file.
    #[arg(value_name = "SCENE")]
    pub scene_name: String,
    /// Output folder; the checkpoints go into OUT/checkpoints/ (created if missing).
    #[arg(long, short)]
    pub out: PathBuf,
    /// The number of parts the render will be split into (`render --part I/N`, same N).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub checkpoints_for: u64,
    /// Also write the state of every frame the render writes (not only each part's start), so
    /// `render --part I/N --checkpoints OUT` only loads and draws: the simulation runs once in
    /// all. Takes a checkpoint's size per frame on disk.
    #[arg(long)]
    pub all_frames: bool,
    /// The render's scene flags: the same as the render gets.
    #[command(flatten)]
    pub scene: SceneFlags,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    pub quiet: bool,
}

impl SimulateArgs {
    /// The flags as a render request of the same frames (no files, no device).
    pub fn request(self) -> (Request, u64, bool) {
        let request = Request {
            scenes: vec![self.scene_name],
            out: self.out,
            overrides: self.scene.overrides(None),
            sets: self.scene.set,
            every: self.scene.every,
            start: self.scene.start,
            end: self.scene.end,
            show: Show {
                quiet: self.quiet,
                ..Show::default()
            },
            ..Request::default()
        };
        (request, self.checkpoints_for, self.all_frames)
    }
}

#[derive(clap::Args)]
pub struct AssembleArgs {
    /// The render's output folder (its --out).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Write the frames as an H.264 MP4 through ffmpeg.
    #[arg(long, value_name = "FILE.mp4")]
    pub video: Option<PathBuf>,
    /// Write the frames as one animated PNG.
    #[arg(long, value_name = "FILE.png")]
    pub apng: Option<PathBuf>,
    /// Write a contact sheet of --sheet-frames evenly spaced frames.
    #[arg(long, value_name = "FILE.png")]
    pub contact_sheet: Option<PathBuf>,
    /// Frames on the contact sheet (first and last included).
    #[arg(long, value_name = "N", default_value_t = 12, requires = "contact_sheet",
          value_parser = clap::value_parser!(u64).range(1..=400))]
    pub sheet_frames: u64,
    /// Frame rate of --video and --apng [default: the render's output.fps].
    #[arg(long)]
    pub fps: Option<f64>,
    /// How hard --apng and --contact-sheet are compressed (the pixels are the same): fast, or
    /// zlib's default or best level, slower for smaller files [default: the render's
    /// --png-compression, from DIR/render.json].
    #[arg(long, value_enum, value_name = "LEVEL")]
    pub png_compression: Option<PngCompressionArg>,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    pub quiet: bool,
}

impl AssembleArgs {
    pub fn request(self) -> splash::job::assemble::Assemble {
        splash::job::assemble::Assemble {
            dir: self.dir,
            files: Files {
                video: self.video,
                apng: self.apng,
                contact_sheet: self.contact_sheet,
                ..Files::default()
            },
            sheet_frames: self.sheet_frames,
            fps: self.fps,
            level: self
                .png_compression
                .map(|l| splash::job::sinks::level(l.into())),
            quiet: self.quiet,
        }
    }
}

/// The flags that decide a render's frames: `render` and `simulate` take the same, since a
/// simulation's checkpoints serve only the render of the same frames.
#[derive(clap::Args)]
pub struct SceneFlags {
    /// Override a scene value, checked like the file (repeatable): --set sph.spacing=0.01
    /// --set camera.eye=[0,2,5] --set sph.state=linear. `[i]` picks an existing array element
    /// (--set 'fountain.layers[0].speed=3'); a value may be an inline table, which replaces the
    /// whole table (--set 'surface.initial={shape="flat"}'); --set surface.initial.shape=flat
    /// alone drops the old shape's keys. Applied before the flags below.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Number of frames to write [default: the scene's output.frames].
    // Bounded here only so a huge number is not named by its Rust type; 0 and the rest are
    // the scene's checks, which name the key.
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=10_000_000))]
    pub frames: Option<u32>,
    /// Frame width in pixels [default: the scene's output.width].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=16_384))]
    pub width: Option<u32>,
    /// Frame height in pixels [default: the scene's output.height].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=16_384))]
    pub height: Option<u32>,
    /// Random seed of the simulation [default: the scene's seed].
    #[arg(long)]
    pub seed: Option<u64>,
    /// MSAA samples per pixel, 1 = off [default: the scene's output.samples].
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=64))]
    pub samples: Option<u32>,
    /// Write only every K-th frame (frame numbers keep their place: 0, K, 2K, ...); the frames
    /// between are simulated but not drawn, read back, encoded or written to --metrics and
    /// --export-particles.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub every: u64,
    /// First frame to write (frames before it are simulated, not drawn) [default: 0].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(0..=10_000_000))]
    pub start: Option<u64>,
    /// Last frame to write, inclusive; the run stops after it [default: the scene's last].
    /// With --start, splits a render over a job array: --start 0 --end 99, --start 100 ...
    #[arg(long, value_name = "M", value_parser = clap::value_parser!(u64).range(0..=10_000_000))]
    pub end: Option<u64>,
}

impl SceneFlags {
    fn overrides(&self, fps: Option<f64>) -> Overrides {
        Overrides {
            frames: self.frames,
            width: self.width,
            height: self.height,
            samples: self.samples,
            fps,
            seed: self.seed,
            png_compression: None,
        }
    }
}

#[derive(clap::Args)]
pub struct CompareArgs {
    /// The reference image.
    pub expected: PathBuf,
    /// The image to check.
    pub actual: PathBuf,
    /// Largest per-channel difference (0-255) that still counts as equal.
    #[arg(long, default_value_t = Tolerance::default().channel)]
    pub threshold: u8,
    /// Largest fraction of pixels (0-1) allowed to differ by more than the threshold.
    #[arg(long, default_value_t = Tolerance::default().max_fraction)]
    pub max_fraction: f64,
    /// Write a picture of the differing pixels here.
    #[arg(long)]
    pub diff: Option<PathBuf>,
}

/// `--export-format`: the command line's names for [`ExportFormat`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ExportArg {
    /// `frame_00000.csv`: a header `x,y,vx,vy,density,pressure`, one row per particle.
    #[default]
    Csv,
    /// `frame_00000.vtk`: legacy VTK polydata (points, velocity, density, pressure) for ParaView.
    Vtk,
    /// Both files per frame.
    Both,
}

impl From<ExportArg> for ExportFormat {
    fn from(a: ExportArg) -> ExportFormat {
        match a {
            ExportArg::Csv => ExportFormat::Csv,
            ExportArg::Vtk => ExportFormat::Vtk,
            ExportArg::Both => ExportFormat::Both,
        }
    }
}

/// `--png-compression`: the command line's names for [`PngCompression`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PngCompressionArg {
    Fast,
    Default,
    Best,
}

impl From<PngCompressionArg> for PngCompression {
    fn from(a: PngCompressionArg) -> PngCompression {
        match a {
            PngCompressionArg::Fast => PngCompression::Fast,
            PngCompressionArg::Default => PngCompression::Default,
            PngCompressionArg::Best => PngCompression::Best,
        }
    }
}

/// `splash bench`'s subjects: the command line's names for [`Which`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum WhichArg {
    Fountain,
    Surface,
    Sph,
    /// Stability maps (height field: Courant × damping; SPH: stiffness × dt, mass × h).
    Stability,
}

impl From<WhichArg> for Which {
    fn from(a: WhichArg) -> Which {
        match a {
            WhichArg::Fountain => Which::Fountain,
            WhichArg::Surface => Which::Surface,
            WhichArg::Sph => Which::Sph,
            WhichArg::Stability => Which::Stability,
        }
    }
}

impl RenderArgs {
    /// The flags as the library's plain request.
    pub fn request(self) -> Request {
        Request {
            scenes: self.scenes,
            out: self.out,
            overrides: Overrides {
                png_compression: self.png_compression.map(Into::into),
                ..self.scene.overrides(self.fps)
            },
            sets: self.scene.set,
            device: self.device,
            jobs: self.jobs,
            files: Files {
                video: self.video,
                apng: self.apng,
                contact_sheet: self.contact_sheet,
                metrics: self.metrics,
                export_particles: self.export_particles,
            },
            export_format: self.export_format.into(),
            sheet_frames: self.sheet_frames,
            every: self.scene.every,
            start: self.scene.start,
            end: self.scene.end,
            checkpoint_every: self.checkpoint_every,
            keep_checkpoints: self.keep_checkpoints.unwrap_or(2),
            resume: self.resume,
            from_checkpoint: self.from_checkpoint,
            part: self.part,
            checkpoints: self.checkpoints,
            sweep: self.sweep,
            variant: self.variant,
            show: Show {
                stats: self.stats,
                json: self.json,
                quiet: self.quiet,
            },
        }
    }
}
