//! Helpers shared by the end-to-end tests. Each test file includes this module (`mod common;`)
//! and uses what it needs, so unused ones are allowed.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use assert_cmd::Command;

pub mod surface_line;

/// The `splash` binary with no device or ffmpeg chosen from the environment.
pub fn splash() -> Command {
    let mut c = Command::cargo_bin("splash").unwrap();
    c.env_remove("SPLASH_DEVICE").env_remove("SPLASH_FFMPEG");
    c
}

/// `splash render SCENE --frames F --width W --height H`: the small render most tests make; add
/// flags and `--out` to it.
pub fn render_small(scene: &str, frames: &str, width: &str, height: &str) -> Command {
    let mut c = splash();
    c.args([
        "render", scene, "--frames", frames, "--width", width, "--height", height,
    ]);
    c
}

/// The one line of a failed command's stderr, checked: no panic, one line, `splash: error: `.
pub fn one_line_error(output: &std::process::Output) -> String {
    let err = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one error line: {err}");
    assert!(err.starts_with("splash: error: "), "{err}");
    err
}

static GL: Mutex<()> = Mutex::new(());

/// One GL context at a time in a test binary: the tests compete for two cores with llvmpipe's
/// own threads. A test that panicked while holding it does not poison the others.
pub fn gl_lock() -> MutexGuard<'static, ()> {
    GL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The files of a folder (not subfolders), sorted by name.
pub fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// The frame files (`frame_NNNNN.png`) of `dir`, sorted: its files but the render's
/// `render.json` and the like.
pub fn frames(dir: &Path) -> Vec<PathBuf> {
    files(dir)
        .into_iter()
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("frame_") && n.ends_with(".png"))
        })
        .collect()
}

/// Whether `tool -version` runs.
pub fn have(tool: &str) -> bool {
    std::process::Command::new(tool)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether ffmpeg and ffprobe are installed; says so when not (CI installs them).
pub fn ffmpeg_present() -> bool {
    let ok = have("ffmpeg") && have("ffprobe");
    if !ok {
        eprintln!(
            "ffmpeg/ffprobe not installed: video encoding not tested here (CI installs them)"
        );
    }
    ok
}

/// A hostile run's result: `status` is `None` when it was killed at the time limit.
#[derive(Debug)]
pub struct Limited {
    pub status: Option<ExitStatus>,
    pub stdout: String,
    pub stderr: String,
    pub elapsed: Duration,
}

/// `splash args…` in `dir` with its address space capped at `mem_mib` MiB and killed after `secs`
/// seconds, so a case that would allocate without bound or hang fails the test instead of the
/// machine.
pub fn run_limited<S: AsRef<OsStr>>(dir: &Path, args: &[S], mem_mib: u64, secs: u64) -> Limited {
    let bytes = mem_mib << 20;
    let mut cmd = std::process::Command::new(assert_cmd::cargo::cargo_bin("splash"));
    cmd.current_dir(dir)
        .args(args)
        .env_remove("SPLASH_DEVICE")
        .env_remove("SPLASH_FFMPEG")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe and touches only the child before exec.
    unsafe {
        cmd.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let start = Instant::now();
    let mut child = cmd.spawn().unwrap();
    // Read both pipes as the child writes, so a chatty child never blocks on a full pipe.
    let drain = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut text = Vec::new();
            if let Some(mut p) = pipe {
                let _ = p.read_to_end(&mut text);
            }
            String::from_utf8_lossy(&text).into_owned()
        })
    };
    let stdout = drain(child.stdout.take().map(|p| Box::new(p) as _));
    let stderr = drain(child.stderr.take().map(|p| Box::new(p) as _));
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Limited {
        status,
        stdout: stdout.join().unwrap(),
        stderr: stderr.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

/// A refused hostile input: exit 1 within the limits, one `splash: error:` line that names
/// `names`, and none of the words a crash prints.
pub fn assert_refused(r: &Limited, names: &str) {
    let err = &r.stderr;
    assert!(r.status.is_some(), "hung past the time limit: {err}");
    assert_eq!(r.status.unwrap().code(), Some(1), "exit code: {err}");
    for crash in [
        "panicked",
        "overflow",
        "memory allocation",
        "RUST_BACKTRACE",
    ] {
        assert!(!err.contains(crash), "{crash}: {err}");
    }
    let lines: Vec<&str> = err.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "one error line: {err}");
    assert!(lines[0].starts_with("splash: error: "), "{err}");
    assert!(lines[0].contains(names), "the error names `{names}`: {err}");
}

/// Make a FIFO at `path` (a scene that blocks its reader, an output that is not a file).
pub fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) on a path the test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}
