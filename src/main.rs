//! The `splash` command line: parse flags, call the library, map errors to one line and an exit
//! code (1 for errors, 130 after an interrupt; `compare` exits 1 when images differ and 2 when it
//! cannot compare). The flags themselves are in `cli.rs`; the render job logic is the library's
//! `job` module.

mod cli;

use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Result, bail};
use clap::Parser;

use cli::{Cli, Command, CompareArgs};
use splash::compare::{self, Tolerance};
use splash::job::{self, OnSignal, Outcome, Stop};
use splash::output::stdout::one_line;
use splash::render::{DeviceChoice, GlContext, context::DEVICE_ENV};
use splash::scene;

/// Whether stdout was closed (`>&-`), asked before Rust's runtime hides it behind `/dev/null`
/// (`output::stdout::probe_closed`): an `.init_array` entry runs before `main`'s runtime setup.
#[cfg(target_os = "linux")]
#[used]
#[unsafe(link_section = ".init_array")]
static PROBE_STDOUT: extern "C" fn() = {
    extern "C" fn probe() {
        splash::output::stdout::probe_closed();
    }
    probe
};

/// What SIGINT and SIGTERM do (`job::stop`): in the frame loop the first stops the render after
/// the frame in flight and lets it finish its files; before the loop, or a second time, the
/// process exits at once, leaving no temporary behind (frames and checkpoints are renamed into
/// place whole, so nothing is truncated either way).
fn stop_on_signal() -> Arc<Stop> {
    let stop = Arc::new(Stop::default());
    let handler = Arc::clone(&stop);
    let installed = ctrlc::set_handler(move || match handler.signal() {
        OnSignal::ExitNow => {
            // Each waits for a lock or a temporary being made to be on its list, then keeps
            // the list until the exit, so nothing is made after it.
            splash::job::lock::release_held();
            splash::output::atomic::remove_live();
            splash::output::stdout::err_raw(format_args!("{}splash: interrupted", bar_end()));
            // _exit, not exit: exit runs the C libraries' exit handlers (Mesa's, LLVM's) on
            // this thread while the main thread may still be inside them, setting up a GL
            // context: SIGTERM there ended in a segfault or an abort (about 1 in 50). What
            // splash writes is flushed line by line, so nothing is lost.
            // SAFETY: _exit(2) ends the process; it touches no memory of ours.
            unsafe { libc::_exit(130) };
        }
        OnSignal::AfterFrame => splash::output::stdout::err_raw(format_args!(
            "{}splash: stopping after the frame in flight (again to quit at once)",
            bar_end()
        )),
    });
    if let Err(e) = installed {
        splash::errln!(
            "splash: warning: cannot catch Ctrl-C ({e}); an interrupt stops the run at once"
        );
    }
    stop
}

/// What ends a progress bar's line before a message: a newline where stderr is a terminal
/// (the only place a bar is drawn), nothing elsewhere (a log file gets no empty line).
fn bar_end() -> &'static str {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        "\n"
    } else {
        ""
    }
}

/// The flags, or their error in one line like every other error (clap's own runs to three
/// lines with a usage block), exit 2 as clap's; help and version print as clap prints them.
fn parse() -> Result<Cli, ExitCode> {
    use clap::error::ErrorKind;
    Cli::try_parse().map_err(|e| {
        if matches!(
            e.kind(),
            ErrorKind::DisplayHelp
                | ErrorKind::DisplayVersion
                | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
        ) {
            // As clap prints it (colours on a terminal), but a help that cannot be written
            // (`--help > /dev/full`, `>&-`) is an error, not a silent 0.
            use std::io::Write;
            let written = e.print().and_then(|()| std::io::stdout().flush());
            let closed = !e.use_stderr() && splash::output::stdout::closed_at_start();
            return match written {
                Err(w) if w.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::from(141),
                Err(w) => {
                    error(&format!(
                        "cannot write to standard output: {w}; send it to a file or a pipe that reads it"
                    ));
                    ExitCode::from(1)
                }
                Ok(()) if closed => {
                    error("cannot write to standard output: it is closed (`>&-`); send it to a file or a pipe that reads it");
                    ExitCode::from(1)
                }
                Ok(()) => ExitCode::from(e.exit_code() as u8),
            };
        }
        let mut text = e.render().to_string();
        // A value with a newline in it (`--device $'x\ny'`) is escaped before the message is
        // cut into lines, so it is shown as given, not joined with a space.
        if let Some(clap::error::ContextValue::String(v)) =
            e.get(clap::error::ContextKind::InvalidValue)
        {
            text = text.replace(v.as_str(), &one_line(v));
        }
        // The message is the first paragraph (a list of missing flags continues it indented).
        let first: Vec<&str> = text
            .lines()
            .take_while(|l| !l.trim().is_empty())
            .map(str::trim)
            .collect();
        let first = first.join(" ");
        let first = first.strip_prefix("error: ").unwrap_or(&first);
        // Rust's own words for a bad number, said as the reader would.
        let first = first
            .replace("invalid digit found in string", "not a whole number")
            .replace("number too large to fit in target type", "too large")
            .replace("invalid float literal", "not a number");
        error(&format!("{first}; see `splash --help`"));
        ExitCode::from(2)
    })
}

fn main() -> ExitCode {
    let cli = match parse() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    // A result that cannot be written is `compare`'s "cannot compare" (2), not "images differ".
    let unwritten = match cli.command {
        Command::Compare(_) => 2,
        _ => 1,
    };
    let result = match cli.command {
        Command::Render(args) => match job::execute(&args.request(), &stop_on_signal()) {
            Ok(Outcome::Done) => Ok(ExitCode::SUCCESS),
            Ok(Outcome::Interrupted) => Ok(ExitCode::from(130)),
            Err(e) => Err(e.into()),
        },
        Command::Simulate(args) => {
            let (request, parts, all_frames) = args.request();
            match job::simulate::execute(&request, parts, all_frames, &stop_on_signal()) {
                Ok(Outcome::Done) => Ok(ExitCode::SUCCESS),
                Ok(Outcome::Interrupted) => Ok(ExitCode::from(130)),
                Err(e) => Err(e.into()),
            }
        }
        Command::Assemble(args) => {
            match job::assemble::execute(&args.request(), &stop_on_signal()) {
                Ok(Outcome::Done) => Ok(ExitCode::SUCCESS),
                Ok(Outcome::Interrupted) => Ok(ExitCode::from(130)),
                Err(e) => Err(e.into()),
            }
        }
        Command::Info { device } => info(device).map(|_| ExitCode::SUCCESS),
        Command::Bench(args) => {
            let which: Vec<_> = args.simulation.into_iter().map(Into::into).collect();
            splash::bench::run(&which, &args.out, args.quick).map(|_| ExitCode::SUCCESS)
        }
        Command::Scenes => {
            for (name, about, _) in scene::BUILTIN {
                splash::outln!("{name:<20} {about}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare(args) => match compare_cmd(args) {
            Ok(true) => Ok(ExitCode::SUCCESS),
            Ok(false) => Ok(ExitCode::from(1)),
            Err(e) => {
                error(&format!("{e:#}"));
                return ExitCode::from(2);
            }
        },
    };
    let code = result.unwrap_or_else(|e| {
        error(&format!("{e:#}"));
        ExitCode::from(1)
    });
    // A message that could not be written to stderr (`2>/dev/full`): a summary or a warning
    // that was asked for is lost, so a success is not one. Nothing can say so.
    let code = match splash::output::stdout::err_failed() && code == ExitCode::SUCCESS {
        true => ExitCode::from(unwritten),
        false => code,
    };
    match splash::output::stdout::failure() {
        None => code,
        // The reader went away (`| head`): what it wanted it has; 141 as a SIGPIPE death
        // would give, without the noise.
        Some(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::from(141),
        Some(e) => {
            error(&format!(
                "cannot write to standard output: {e}; send it to a file or a pipe that reads it"
            ));
            ExitCode::from(unwritten)
        }
    }
}

/// The one `splash: error:` line: every error passes here, so a value it echoes (a path with a
/// newline, a 300-digit number) is escaped and shortened once, for all of them.
fn error(message: &str) {
    splash::errln!("splash: error: {message}");
}

fn info(device: Option<DeviceChoice>) -> Result<()> {
    let choice = DeviceChoice::resolve(device)?;
    let ctx = GlContext::new(choice)?;
    let i = &ctx.info;
    splash::outln!("EGL vendor:     {}", i.egl_vendor);
    splash::outln!("EGL version:    {}", i.egl_version);
    splash::outln!("device choice:  {choice} (--device or ${DEVICE_ENV})");
    splash::outln!("chosen device:  {}", i.device);
    splash::outln!("GL version:     {}", i.gl_version);
    splash::outln!("GL renderer:    {}", i.gl_renderer);
    splash::outln!("GL vendor:      {}", i.gl_vendor);
    splash::outln!("GLSL version:   {}", i.glsl_version);
    splash::outln!(
        "MSAA samples:   up to {} per pixel (output.samples)",
        i.max_samples
    );
    splash::outln!("largest frame:  {0}×{0}", i.max_frame_edge);
    splash::outln!("EGL devices:");
    if i.devices.is_empty() {
        splash::outln!("  (none enumerated)");
    }
    for d in &i.devices {
        splash::outln!("  {d}");
    }
    for n in &i.notes {
        splash::outln!("note: {n}");
    }
    Ok(())
}

fn compare_cmd(args: CompareArgs) -> Result<bool> {
    if !(0.0..=1.0).contains(&args.max_fraction) {
        bail!("--max-fraction must be in 0..1 (got {})", args.max_fraction);
    }
    if let Some(diff) = &args.diff {
        let inputs = [
            ("the expected image", args.expected.as_path()),
            ("the actual image", args.actual.as_path()),
        ];
        job::paths::check_files(&[("--diff", diff)], &inputs, None)?;
    }
    let tol = Tolerance {
        channel: args.threshold,
        max_fraction: args.max_fraction,
    };
    // Both headers are judged (size bound, same size) before either image is decoded.
    let (a, b) = compare::load_pair(&args.expected, &args.actual)?;
    let c = compare::compare(&a, &b, tol)?;
    splash::outln!("{c}");
    if let Some(path) = args.diff {
        // The cause alone: the render's wording of a write error speaks of frames.
        compare::save(&compare::diff_image(&a, &b, tol), &path).map_err(|e| {
            anyhow::anyhow!(
                "cannot write diff image {}: {}",
                path.display(),
                e.into_io()
            )
        })?;
        splash::outln!("diff image: {}", path.display());
    }
    Ok(c.passed())
}
