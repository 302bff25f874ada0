//! The `splash` command line: parse flags, call the library, map errors to one line and an exit
//! code (1 for errors; `compare` exits 1 when images differ and 2 when it cannot compare).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

use splash::checkpoint;
use splash::compare::{self, Tolerance};
use splash::output::apng::Apng;
use splash::output::diagnostics::{ExportFormat, MetricsWriter};
use splash::output::png::{self, PngSequence};
use splash::output::sheet::{self, ContactSheet};
use splash::output::video::{self, Video, VideoError};
use splash::output::{FrameSink, Tee};
use splash::render::{DeviceChoice, GlContext, context::DEVICE_ENV};
use splash::run::{self, CheckpointPlan, Resume, RunOptions, RunReport};
use splash::scene::{self, Scene};

#[derive(Parser)]
#[command(
    name = "splash",
    version,
    about = "Particle-based fluid simulations rendered off-screen (headless EGL/OpenGL) into PNG sequences"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a scene and write its frames as OUT/frame_00000.png, frame_00001.png, …
    Render(Box<RenderArgs>),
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
struct BenchArgs {
    /// What to study [default: all].
    simulation: Option<splash::bench::Which>,
    /// Folder for the CSV files and plots (created if missing).
    #[arg(long, short, default_value = "bench")]
    out: PathBuf,
    /// A smaller sweep (seconds instead of about a minute).
    #[arg(long)]
    quick: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Built-in scene names (see `splash scenes`) or paths to scene .toml files. With several,
    /// each renders into OUT/<scene name>/ and file flags (--video, --apng, --contact-sheet,
    /// --metrics) get "-<scene name>" before their extension (--export-particles: DIR/<name>).
    #[arg(required = true, value_name = "SCENE")]
    scenes: Vec<String>,
    /// Output folder for the PNG frames (created if missing).
    #[arg(long, short)]
    out: PathBuf,
    /// Override a scene value, checked like the file (repeatable): --set sph.spacing=0.01
    /// --set camera.eye=[0,2,5] --set sph.state=linear. Applied before the flags below.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Number of frames to write [default: the scene's output.frames].
    #[arg(long)]
    frames: Option<u32>,
    /// Frame width in pixels [default: the scene's output.width].
    #[arg(long)]
    width: Option<u32>,
    /// Frame height in pixels [default: the scene's output.height].
    #[arg(long)]
    height: Option<u32>,
    /// Random seed of the simulation [default: the scene's seed].
    #[arg(long)]
    seed: Option<u64>,
    /// MSAA samples per pixel, 1 = off [default: the scene's output.samples].
    #[arg(long)]
    samples: Option<u32>,
    /// EGL device: auto (a GPU if there is one, else llvmpipe), hardware, software,
    /// surfaceless, or an index from `splash info` [env: SPLASH_DEVICE]
    #[arg(long)]
    device: Option<DeviceChoice>,
    /// PNG encoder threads [default: the number of CPU cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Print the time per frame of each stage (simulate, draw, readback, encode) at the end.
    #[arg(long)]
    stats: bool,
    /// Write one JSON object per frame to this file (frame, time, particles, and per scene:
    /// surface energy and volume; SPH substeps, dt, max_speed, kinetic_energy,
    /// density_error_mean, density_error_max).
    #[arg(long, value_name = "FILE.jsonl")]
    metrics: Option<PathBuf>,
    /// Write the SPH particles of every frame as DIR/frame_00000.csv (x,y,vx,vy,density,pressure)
    /// and/or DIR/frame_00000.vtk (for ParaView), as --export-format says.
    #[arg(long, value_name = "DIR")]
    export_particles: Option<PathBuf>,
    /// The files --export-particles writes per frame.
    #[arg(long, value_enum, default_value_t, requires = "export_particles")]
    export_format: ExportFormat,
    /// Write only every K-th frame (frame numbers keep their place: 0, K, 2K, ...); the frames
    /// between are simulated but not drawn, read back, encoded or written to --metrics and
    /// --export-particles.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// Print the run summary as one JSON object on stdout (scene, frames, times per stage,
    /// counters, output folder, GL renderer), for scripts and CI.
    #[arg(long)]
    json: bool,
    /// First frame to write (frames before it are simulated, not drawn) [default: 0].
    #[arg(long, value_name = "N")]
    start: Option<u64>,
    /// Last frame to write, inclusive; the run stops after it [default: the scene's last].
    /// With --start, splits a render over a job array: --start 0 --end 99, --start 100 ...
    #[arg(long, value_name = "M")]
    end: Option<u64>,
    /// Also write the frames as one animated PNG (APNG, played at the scene's output.fps), for
    /// reports and browsers; pure Rust, no ffmpeg needed.
    #[arg(long, value_name = "FILE.png")]
    apng: Option<PathBuf>,
    /// Also write the frames as an H.264 MP4 (yuv420p, odd sizes padded by a pixel) through
    /// ffmpeg, which must be installed (`apt-get install ffmpeg`; checked before any work;
    /// [env: SPLASH_FFMPEG] names another executable). The PNG frames are written too.
    #[arg(long, value_name = "FILE.mp4")]
    video: Option<PathBuf>,
    /// Frame rate of --video and --apng [default: the scene's output.fps].
    #[arg(long)]
    fps: Option<f64>,
    /// Also write one image of --sheet-frames evenly spaced frames in a grid, each labelled
    /// with its frame number and simulated time, for a printed report.
    #[arg(long, value_name = "FILE.png")]
    contact_sheet: Option<PathBuf>,
    /// Frames on the contact sheet (first and last included).
    #[arg(long, value_name = "N", default_value_t = 12, requires = "contact_sheet",
          value_parser = clap::value_parser!(u64).range(1..=400))]
    sheet_frames: u64,
    /// Write the complete simulation state every K frames into OUT/checkpoints/ (versioned,
    /// checksummed, written atomically), so --resume can continue a stopped run.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    checkpoint_every: Option<u64>,
    /// Checkpoints kept (the newest); 0 keeps all.
    #[arg(long, value_name = "N", default_value_t = 2)]
    keep_checkpoints: usize,
    /// Continue the render in --out from its newest valid checkpoint (the frames are
    /// byte-identical to an uninterrupted run's; video, APNG and contact sheet are rebuilt
    /// whole). Run the same command with --resume added; without a checkpoint it starts at 0.
    #[arg(long, conflicts_with = "from_checkpoint")]
    resume: bool,
    /// Start the simulation from this checkpoint file instead of t = 0 (with --start, a job of a
    /// job array need not simulate the frames before its own) [default --start: the frame after
    /// the checkpoint's].
    #[arg(long, value_name = "FILE")]
    from_checkpoint: Option<PathBuf>,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// The reference image.
    expected: PathBuf,
    /// The image to check.
    actual: PathBuf,
    /// Largest per-channel difference (0-255) that still counts as equal.
    #[arg(long, default_value_t = Tolerance::default().channel)]
    threshold: u8,
    /// Largest fraction of pixels (0-1) allowed to differ by more than the threshold.
    #[arg(long, default_value_t = Tolerance::default().max_fraction)]
    max_fraction: f64,
    /// Write a picture of the differing pixels here.
    #[arg(long)]
    diff: Option<PathBuf>,
}

/// A flag SIGINT and SIGTERM set, so a render stops after the frame in flight and finishes its
/// files; a second signal ends the process at once (frames and checkpoints are renamed into
/// place whole, so even that leaves nothing truncated).
fn stop_on_signal() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let installed = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nsplash: stopping after the frame in flight (again to quit at once)");
    });
    if let Err(e) = installed {
        eprintln!("splash: warning: cannot catch Ctrl-C ({e}); an interrupt stops the run at once");
    }
    stop
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(*args, stop_on_signal()),
        Command::Info { device } => info(device).map(|_| ExitCode::SUCCESS),
        Command::Bench(args) => bench(args).map(|_| ExitCode::SUCCESS),
        Command::Scenes => {
            for (name, about, _) in scene::BUILTIN {
                println!("{name:<20} {about}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare(args) => match compare_cmd(args) {
            Ok(true) => Ok(ExitCode::SUCCESS),
            Ok(false) => Ok(ExitCode::from(1)),
            Err(e) => {
                eprintln!("splash: error: {e:#}");
                return ExitCode::from(2);
            }
        },
    };
    result.unwrap_or_else(|e| {
        eprintln!("splash: error: {e:#}");
        ExitCode::from(1)
    })
}

/// One scene of a `render` call, checked and ready: every scene of the call is checked before
/// any renders.
struct Job {
    scene: Scene,
    out: PathBuf,
    range: Option<(u64, u64)>,
    /// The frames this run writes (from the range and --every).
    to_write: Vec<u64>,
    video: Option<PathBuf>,
    apng: Option<PathBuf>,
    contact_sheet: Option<PathBuf>,
    metrics: Option<PathBuf>,
    export_particles: Option<PathBuf>,
    resume: Option<Resume>,
    /// `checkpoint::fingerprint` of the scene.
    fingerprint: String,
}

/// `report/video.mp4` → `report/video-<name>.mp4`: one file per scene of a several-scene call.
fn per_scene(path: &Path, name: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or("out".into(), |s| s.to_string_lossy());
    let file = match path.extension() {
        Some(ext) => format!("{stem}-{name}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{name}"),
    };
    path.with_file_name(file)
}

/// A scene name as one path component.
fn folder_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn render(args: RenderArgs, stop: Arc<AtomicBool>) -> Result<ExitCode> {
    let several = args.scenes.len() > 1;
    if several && args.from_checkpoint.is_some() {
        bail!("--from-checkpoint holds one scene's state: give it with one scene");
    }
    if let Some(v) = &args.video
        && v.extension().is_none_or(|e| !e.eq_ignore_ascii_case("mp4"))
    {
        return Err(VideoError::Extension { path: v.clone() }.into());
    }
    let mut jobs: Vec<Job> = Vec::new();
    for spec in &args.scenes {
        let job = prepare(spec, &args, several)?;
        if let Some(other) = jobs.iter().find(|j| j.out == job.out) {
            bail!(
                "scenes `{}` and `{}` would both render into {}: give one another `name` in its file",
                other.scene.name,
                job.scene.name,
                job.out.display()
            );
        }
        jobs.push(job);
    }
    if args.video.is_some() {
        video::check_ffmpeg(&video::ffmpeg_program())?;
    }
    let device = DeviceChoice::resolve(args.device)?;
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
    if workers == 0 {
        bail!("--jobs must be at least 1");
    }
    for job in jobs {
        if stop.load(Ordering::SeqCst) {
            eprintln!(
                "splash: interrupted before scene `{}`; the scenes before it are complete",
                job.scene.name
            );
            return Ok(ExitCode::from(130));
        }
        let out = job.out.clone();
        let report = render_job(&args, job, device, workers, &stop)?;
        if args.stats {
            eprintln!("{}", report.stage_table());
        }
        if !args.quiet {
            eprintln!("{} → {}", report.summary(), out.display());
        }
        if args.json {
            println!("{}", report.to_json(&out));
        }
        if let Some(frame) = report.interrupted {
            let how = if args.checkpoint_every.is_some() {
                "run the same command with --resume to finish"
            } else {
                "add --checkpoint-every K to a render to be able to --resume it"
            };
            eprintln!(
                "splash: interrupted after frame {frame}: the frames up to it are written{}; {how}",
                if args.video.is_some() {
                    " and the video holds them"
                } else {
                    ""
                }
            );
            return Ok(ExitCode::from(130));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Load a scene, apply the flags, check everything, and find where it starts.
fn prepare(spec: &str, args: &RenderArgs, several: bool) -> Result<Job> {
    // Flags go through the same checks as the file.
    let scene = Scene::load_edited(spec, &args.set, |scene| {
        let o = &mut scene.output;
        o.frames = args.frames.unwrap_or(o.frames);
        o.width = args.width.unwrap_or(o.width);
        o.height = args.height.unwrap_or(o.height);
        o.samples = args.samples.unwrap_or(o.samples);
        o.fps = args.fps.unwrap_or(o.fps);
        if let Some(seed) = args.seed {
            scene.set_seed(seed);
        }
    })?;
    let name = folder_name(&scene.name);
    if several && name.chars().all(|c| c == '.') {
        bail!(
            "scene `{spec}` is named `{}`, which cannot be its folder under --out: set another `name` in the scene",
            scene.name
        );
    }
    let file = |p: &Option<PathBuf>| {
        p.as_ref().map(|p| {
            if several {
                per_scene(p, &name)
            } else {
                p.clone()
            }
        })
    };
    let out = if several {
        args.out.join(&name)
    } else {
        args.out.clone()
    };

    let last_frame = scene.output.frames as u64 - 1;
    let fingerprint = checkpoint::fingerprint(&scene);
    let from = args
        .from_checkpoint
        .as_deref()
        .map(|path| -> Result<Resume> {
            let mut c = checkpoint::read(path)?;
            checkpoint::check_scene(path, &c, &fingerprint)?;
            // Frames before this run's start belong to another job.
            c.written.clear();
            Ok(Resume {
                path: path.to_path_buf(),
                checkpoint: c,
                replay_from: None,
            })
        })
        .transpose()?;
    let after_checkpoint = from.as_ref().map(|r| r.checkpoint.frame + 1);
    if let (Some(next), None, Some(r)) = (after_checkpoint, args.start, &from)
        && next > last_frame
    {
        bail!(
            "checkpoint {} is at frame {}, the scene's last (it has {} frames): nothing is left to render; raise --frames",
            r.path.display(),
            r.checkpoint.frame,
            last_frame + 1
        );
    }
    let range = match (args.start.or(after_checkpoint), args.end) {
        (None, None) => None,
        (start, end) => {
            let (first, last) = (start.unwrap_or(0), end.unwrap_or(last_frame));
            if last > last_frame {
                bail!(
                    "--end {last} is past the scene's last frame {last_frame} (it has {} frames; raise --frames)",
                    last_frame + 1
                );
            }
            if first > last {
                bail!("--start {first} is after --end {last}: the range would write no frame");
            }
            if let Some(r) = &from
                && first <= r.checkpoint.frame
            {
                bail!(
                    "--start {first} is not after frame {} of checkpoint {}: a run from a checkpoint writes the frames after it",
                    r.checkpoint.frame,
                    r.path.display()
                );
            }
            Some((first, last))
        }
    };
    let last = range.map_or(last_frame, |r| r.1);
    let writes = run::writes(range, args.every, last_frame + 1);
    let to_write: Vec<u64> = (0..=last).filter(|&i| writes(i)).collect();

    let mut resume = from;
    if args.resume {
        let dir = checkpoint::folder(&out);
        // A frame is done when its PNG is complete and, with --metrics, its line is there.
        let metrics_frames = file(&args.metrics).map(|p| MetricsWriter::frames_in(&p));
        let (found, notes) = checkpoint::newest_usable(
            &dir,
            &fingerprint,
            writes,
            |i| png::is_complete(&out, i) && metrics_frames.as_ref().is_none_or(|m| m.contains(&i)),
            last,
        )?;
        for n in notes {
            eprintln!("splash: note: {n}");
        }
        match found {
            Some((path, c)) => {
                if !args.quiet {
                    eprintln!(
                        "splash: {}: resuming after frame {} from {}",
                        scene.name,
                        c.frame,
                        path.display()
                    );
                }
                resume = Some(Resume {
                    path,
                    checkpoint: c,
                    replay_from: Some(out.clone()),
                });
            }
            None => eprintln!(
                "splash: note: {}: no usable checkpoint in {}; starting from frame 0",
                scene.name,
                dir.display()
            ),
        }
    }
    Ok(Job {
        range,
        to_write,
        video: file(&args.video),
        apng: file(&args.apng),
        contact_sheet: file(&args.contact_sheet),
        metrics: file(&args.metrics),
        export_particles: args
            .export_particles
            .as_ref()
            .map(|d| if several { d.join(&name) } else { d.clone() }),
        resume,
        fingerprint,
        scene,
        out,
    })
}

fn render_job(
    args: &RenderArgs,
    job: Job,
    device: DeviceChoice,
    workers: usize,
    stop: &Arc<AtomicBool>,
) -> Result<RunReport> {
    let scene = &job.scene;
    for w in scene.warnings() {
        eprintln!("splash: warning: {w}");
    }
    // The folder is checked before any simulation or GL work.
    let frame_bytes = scene.output.width as usize * scene.output.height as usize * 4;
    let mut sink = PngSequence::new(&job.out, workers, frame_bytes)?;
    let dir = checkpoint::folder(&job.out);
    if args.resume {
        checkpoint::remove_temporaries(&dir, "ckpt_");
        checkpoint::remove_temporaries(&job.out, "frame_");
    } else {
        let except = args.from_checkpoint.as_deref();
        for n in checkpoint::remove_foreign(&dir, &job.fingerprint, except) {
            eprintln!("splash: note: {n}");
        }
    }
    let stale = png::stale_frames(&job.out, scene.output.frames as u64);
    if stale > 0 {
        eprintln!(
            "splash: warning: {} holds {stale} frame file(s) numbered {} or above from an earlier run; they are not part of this one",
            job.out.display(),
            scene.output.frames
        );
    }
    let opts = RunOptions {
        device,
        progress: !args.quiet,
        metrics: job.metrics,
        export_particles: job.export_particles,
        export_format: args.export_format,
        every: args.every,
        range: job.range,
        checkpoints: args.checkpoint_every.map(|every| CheckpointPlan {
            dir: checkpoint::folder(&job.out),
            every,
            keep: args.keep_checkpoints,
        }),
        resume: job.resume,
        stop: Some(Arc::clone(stop)),
    };
    // The animation announces its frame count up front: the frames this run will write.
    let count = job.to_write.len() as u32;
    let o = &scene.output;
    let mut sheet = job
        .contact_sheet
        .as_deref()
        .map(|p| ContactSheet::new(p, sheet::pick(&job.to_write, args.sheet_frames as usize)))
        .transpose()?;
    let mut apng = job
        .apng
        .as_deref()
        .map(|p| Apng::create(p, o.width, o.height, count, o.fps))
        .transpose()?;
    let mut video = job
        .video
        .as_deref()
        .map(|p| Video::create(&video::ffmpeg_program(), p, o.width, o.height, o.fps))
        .transpose()?;
    let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut sink];
    if let Some(v) = video.as_mut() {
        sinks.push(v);
    }
    if let Some(a) = apng.as_mut() {
        sinks.push(a);
    }
    if let Some(s) = sheet.as_mut() {
        sinks.push(s);
    }
    Ok(run::render(scene, &opts, &mut Tee { sinks })?)
}

fn bench(args: BenchArgs) -> Result<()> {
    use splash::bench::{self, Which};
    // Checked before minutes of work.
    png::prepare_folder(&args.out)?;
    let which = match args.simulation {
        Some(w) => vec![w],
        None => vec![
            Which::Fountain,
            Which::Surface,
            Which::Sph,
            Which::Stability,
        ],
    };
    for w in which {
        eprintln!("splash bench: {} ...", w.name());
        if w == Which::Stability {
            for map in bench::stability::maps(args.quick) {
                println!("{}", map.table());
                let written = bench::write_map(&map, &args.out)
                    .with_context(|| format!("writing {} to {}", map.name, args.out.display()))?;
                println!(
                    "wrote {} and {}\n",
                    written.csv.display(),
                    written.plot.display()
                );
            }
            continue;
        }
        for study in w.studies(args.quick) {
            println!("{}", study.table());
            let written = bench::write(&study, &args.out).with_context(|| {
                format!("writing the {} study to {}", study.name, args.out.display())
            })?;
            println!(
                "wrote {} and {}\n",
                written.csv.display(),
                written.plot.display()
            );
        }
    }
    Ok(())
}

fn info(device: Option<DeviceChoice>) -> Result<()> {
    let choice = DeviceChoice::resolve(device)?;
    let ctx = GlContext::new(choice)?;
    let i = &ctx.info;
    println!("EGL vendor:     {}", i.egl_vendor);
    println!("EGL version:    {}", i.egl_version);
    println!("device choice:  {choice} (--device or ${DEVICE_ENV})");
    println!("chosen device:  {}", i.device);
    println!("GL version:     {}", i.gl_version);
    println!("GL renderer:    {}", i.gl_renderer);
    println!("GL vendor:      {}", i.gl_vendor);
    println!("GLSL version:   {}", i.glsl_version);
    println!("EGL devices:");
    if i.devices.is_empty() {
        println!("  (none enumerated)");
    }
    for d in &i.devices {
        println!("  {d}");
    }
    for n in &i.notes {
        println!("note: {n}");
    }
    Ok(())
}

fn compare_cmd(args: CompareArgs) -> Result<bool> {
    if !(0.0..=1.0).contains(&args.max_fraction) {
        bail!("--max-fraction must be in 0..1 (got {})", args.max_fraction);
    }
    let tol = Tolerance {
        channel: args.threshold,
        max_fraction: args.max_fraction,
    };
    let a = compare::load(&args.expected)?;
    let b = compare::load(&args.actual)?;
    let c = compare::compare(&a, &b, tol)?;
    println!("{c}");
    if let Some(path) = args.diff {
        compare::diff_image(&a, &b, tol)
            .save(&path)
            .with_context(|| format!("cannot write diff image {}", path.display()))?;
        println!("diff image: {}", path.display());
    }
    Ok(c.passed())
}
